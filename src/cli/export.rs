//! `sitefleet export DIR [--ifc MODEL] [--fleet F] [--bcf 2.1|3.0]`: the export stage alone.
//!
//! Reads what the earlier stages wrote to DIR — `grid.json` (`sitefleet import`), `plan.json`
//! (`sitefleet plan`) and, when present, `advice.json` (`sitefleet advise`) — plus the original
//! model and the fleet file, and writes the exports into DIR exactly as `sitefleet run` does
//! ([`crate::pipeline::export`]): `schedule.csv`, `schedule.json`, `schedule.xml`,
//! `<model>.sitefleet.ifc`, `suggestions.bcfzip` and `report.html`.
//!
//! The model is `--ifc`, else the one plan.json names (`sitefleet run` and `plan --ifc` record
//! it), else `MODEL.ifc` beside a fleet file named `MODEL.fleet.toml`. The fleet is `--fleet`,
//! else the one plan.json names.

use std::path::{Path, PathBuf};

use anyhow::anyhow;

use super::run::failure;
use super::{Failure, progress};
use crate::export::bcf::BcfVersion;
use crate::ifc::Model;
use crate::pipeline::{self, ADVICE_FILE, AdviceFile, ExportInputs, PLAN_FILE, PlanFile};
use crate::site::{self, Fleet};

/// Arguments of `sitefleet export`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The stage directory: holds grid.json and plan.json (and advice.json); the exports are
    /// written there.
    pub dir: PathBuf,
    /// The original model (default: the one plan.json names, else the model beside the fleet
    /// file).
    #[arg(long, value_name = "FILE")]
    pub ifc: Option<PathBuf>,
    /// The fleet file (default: the one plan.json names).
    #[arg(long, value_name = "FILE")]
    pub fleet: Option<PathBuf>,
    /// BCF version of suggestions.bcfzip: 2.1 or 3.0.
    #[arg(long, value_name = "VERSION", default_value = "2.1")]
    pub bcf: BcfVersion,
    /// Print one JSON object (`model`, `fleet`, `outputs`) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// What `sitefleet export --json` prints.
#[derive(Debug, serde::Serialize)]
struct ExportSummary {
    model: PathBuf,
    fleet: PathBuf,
    /// Whether advice.json was found (else the BCF and the report carry no suggestions).
    advice: bool,
    outputs: Vec<PathBuf>,
}

/// Runs `sitefleet export`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let dir = &args.dir;
    let grid_path = super::grid_file(dir)?;
    let plan = PlanFile::load(&dir.join(PLAN_FILE)).map_err(failure)?;
    let fleet_path = args
        .fleet
        .clone()
        .unwrap_or_else(|| PathBuf::from(&plan.fleet));
    let model_path = model_path(args.ifc.as_deref(), &plan, &fleet_path)?;
    let advice_path = dir.join(ADVICE_FILE);
    let advice = if advice_path.is_file() {
        Some(AdviceFile::load(&advice_path).map_err(failure)?)
    } else {
        progress::warn(format_args!(
            "no {} (run `sitefleet advise`): the exports carry no suggestions",
            advice_path.display()
        ));
        None
    };

    let stage = progress::stage("reading the model");
    let model = Model::open(&model_path).map_err(Failure::bad_input)?;
    drop(stage);
    let grid = site::load_grid_json(&grid_path).map_err(Failure::bad_input)?;
    let fleet = Fleet::load(&fleet_path).map_err(Failure::bad_input)?;
    let trips = fleet.resolve(&grid).map_err(Failure::bad_input)?;
    let stage = progress::stage("writing the exports");
    let inputs = ExportInputs {
        model: &model,
        grid: &grid,
        fleet: &fleet,
        trips: &trips,
        plan: &plan,
        advice: advice.as_ref(),
        bcf: args.bcf,
    };
    let outputs = pipeline::export(&inputs, dir).map_err(failure)?;
    drop(stage);

    if args.json {
        let summary = ExportSummary {
            model: model_path,
            fleet: fleet_path,
            advice: advice.is_some(),
            outputs,
        };
        progress::print_json(&summary).map_err(Failure::internal)?;
        return Ok(());
    }
    let names: Vec<String> = outputs
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    progress::say(
        false,
        format_args!(
            "{}: {} machines; wrote {} (BCF {}): {}",
            model_path.display(),
            plan.machines.len(),
            dir.display(),
            args.bcf.id(),
            names.join(", ")
        ),
    );
    Ok(())
}

/// The model: given, named by plan.json, or `MODEL.ifc` beside `MODEL.fleet.toml`.
fn model_path(given: Option<&Path>, plan: &PlanFile, fleet: &Path) -> Result<PathBuf, Failure> {
    let beside_fleet = fleet
        .to_str()
        .and_then(|f| f.strip_suffix(".fleet.toml"))
        .map(|stem| PathBuf::from(format!("{stem}.ifc")));
    let found = given
        .map(Path::to_path_buf)
        .or_else(|| plan.model.as_ref().map(PathBuf::from))
        .or(beside_fleet.filter(|p| p.is_file()));
    found.ok_or_else(|| {
        Failure::bad_input(anyhow!(
            "which model? plan.json names none and {} has no model beside it; pass --ifc MODEL.ifc",
            fleet.display()
        ))
    })
}
