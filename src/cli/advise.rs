//! `sitefleet advise MODEL.ifc|DIR [--fleet FLEET.toml] [--out DIR]`: layout and fleet advice.
//!
//! Imports the site, plans it once within a budget of CT nodes, and measures candidate layout
//! changes and machine removals by re-planning each (see [`crate::advise`]). Writes
//! `DIR/advice.json` and `DIR/conflicts.json` (docs/formats.md) and prints the suggestions.

use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow};

use super::Failure;
use crate::advise::{self, AdviseError, Settings};
use crate::plan::Options;
use crate::site::{Fleet, Rules};

/// Arguments of `sitefleet advise`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The site model, or a directory holding exactly one `.ifc` model (and its fleet file).
    pub input: PathBuf,
    /// The fleet file; defaults to `<model>.fleet.toml` beside the model.
    #[arg(long, value_name = "FILE")]
    pub fleet: Option<PathBuf>,
    /// Output directory (created if missing); defaults to the input directory, or
    /// `sitefleet-out` for a model file.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// A rules file replacing the built-in rules/default.toml.
    #[arg(long, value_name = "FILE")]
    pub rules: Option<PathBuf>,
    /// Cell edge in metres (default: the rules file's, 10 m).
    #[arg(long, value_name = "M")]
    pub cell_size: Option<f64>,
    /// CT nodes each re-planning may expand; past it a layout counts as unsolved.
    #[arg(long, value_name = "NODES", default_value_t = Settings::default().max_expansions)]
    pub budget: u64,
    /// Measure bounded-suboptimal (sum of costs at most W × the lower bound) instead of optimal.
    #[arg(long, value_name = "W")]
    pub suboptimality: Option<f64>,
    /// Conflict hotspots turned into candidate layout changes.
    #[arg(long, value_name = "N", default_value_t = Settings::default().max_hotspots)]
    pub hotspots: usize,
}

/// Runs `sitefleet advise`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let (model_path, fleet_path) = inputs(args).map_err(Failure::bad_input)?;
    if let Some(w) = args.suboptimality
        && !(w.is_finite() && w >= 1.0)
    {
        return Err(Failure::bad_input(anyhow!(
            "--suboptimality must be a number of at least 1, not {w}"
        )));
    }
    let rules = match &args.rules {
        Some(path) => Rules::load(path).map_err(Failure::bad_input)?,
        None => Rules::builtin(),
    };
    let grid = crate::pipeline::import(&model_path, &rules, args.cell_size)?.grid;
    let fleet = Fleet::load(&fleet_path).map_err(Failure::bad_input)?;
    let trips = fleet.resolve(&grid).map_err(Failure::bad_input)?;
    let mut solver = Options::default();
    if let Some(w) = args.suboptimality {
        solver = solver.with_suboptimality(w);
    }
    let settings = Settings {
        options: solver,
        max_expansions: args.budget,
        max_hotspots: args.hotspots,
        ..Settings::default()
    };
    let spinner = super::progress::stage("advising (re-planning each candidate change)");
    let advice = advise::advise_site(&grid, &fleet, &trips, &settings).map_err(|e| match e {
        e @ AdviseError::Unsolved { .. } => Failure {
            code: 1,
            error: anyhow!(e),
        },
        e => Failure::bad_input(e),
    })?;
    drop(spinner);

    let out = args.out.clone().unwrap_or_else(|| {
        if args.input.is_dir() {
            args.input.clone()
        } else {
            PathBuf::from("sitefleet-out")
        }
    });
    std::fs::create_dir_all(&out)
        .with_context(|| format!("cannot create {}", out.display()))
        .map_err(Failure::internal)?;
    let write = |name: &str, text: String| {
        let path = out.join(name);
        crate::atomic::write_atomic(&path, text.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))
            .map_err(Failure::internal)
    };
    write("advice.json", advise::advice_json(&advice))?;
    write(
        "conflicts.json",
        advise::conflicts_json(&advice.conflicts, grid.width as u32, grid.height as u32),
    )?;

    let b = &advice.baseline;
    super::progress::sayln!(
        "{}: {} machines, {}; baseline {} CT nodes, {} initial conflicts, {:.3} s; {} changes measured, {} kept",
        model_path.display(),
        b.machines,
        advice.mode,
        b.nodes_expanded,
        b.initial_conflicts.unwrap_or(0),
        b.planning_s,
        advice.tried.len(),
        advice.suggestions.len()
    );
    for (rank, s) in advice.suggestions.iter().enumerate() {
        super::progress::sayln!("{}. [{}] {}", rank + 1, s.id, s.sentence);
    }
    super::progress::sayln!("wrote {}: advice.json, conflicts.json", out.display());
    Ok(())
}

/// The model and fleet paths: the given file, or the one model in the given directory.
fn inputs(args: &Args) -> anyhow::Result<(PathBuf, PathBuf)> {
    let model = if args.input.is_dir() {
        model_in(&args.input)?
    } else {
        args.input.clone()
    };
    let fleet = crate::pipeline::fleet_file(args.fleet.as_deref(), &model)?;
    Ok((model, fleet))
}

/// The one `.ifc` model in `dir`, not counting the `.sitefleet.ifc` files a run writes.
fn model_in(dir: &Path) -> anyhow::Result<PathBuf> {
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))?;
    let mut models: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let name = p.file_name().map(|n| n.to_string_lossy().to_lowercase());
            name.is_some_and(|n| n.ends_with(".ifc") && !n.ends_with(".sitefleet.ifc"))
        })
        .collect();
    models.sort();
    match models.as_slice() {
        [one] => Ok(one.clone()),
        [] => Err(anyhow!(
            "{} holds no .ifc model (pass the model file itself)",
            dir.display()
        )),
        more => Err(anyhow!(
            "{} holds {} .ifc models; pass one of them: {}",
            dir.display(),
            more.len(),
            more.iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}
