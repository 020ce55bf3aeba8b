//! `sitefleet plan DIR [--fleet F] [--deadline S] [--suboptimality W]`: the planning stage alone.
//!
//! Reads `DIR/grid.json` (written by `sitefleet import`) and the fleet file, plans every machine
//! within the deadline with [`crate::pipeline::plan`] (the planner `sitefleet run` uses) and
//! writes `DIR/plan.json` (docs/formats.md, version 1) atomically. [`Stage`] and the plan.json
//! helpers here are shared with `sitefleet replan` and `sitefleet export`.

use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow};

use super::run::{failure, incomplete as incomplete_within};
use super::{Failure, progress};
use crate::pipeline::{self, PLAN_FILE, PipelineError, PlanFile, PlanSettings};
use crate::plan::{self, Cell, Instance, PlanError};
use crate::site::{self, Fleet, SiteGrid, Trip};

/// plan.json and replan.json, as `sitefleet replan` names them.
pub(super) type PlanDoc = PlanFile;

/// Arguments of `sitefleet plan`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The import's output directory: holds grid.json; plan.json is written there.
    pub dir: PathBuf,
    /// The fleet file (default: DIR/fleet.toml).
    #[arg(long, value_name = "FILE")]
    pub fleet: Option<PathBuf>,
    /// Seconds the planner may take; past it the command ends with exit code 1.
    #[arg(long, value_name = "SEC", default_value_t = 5.0)]
    pub deadline: f64,
    /// Bounded-suboptimal planning: sum of costs at most W × the lower bound (default: the
    /// real-time planner, as `sitefleet run`).
    #[arg(long, value_name = "W")]
    pub suboptimality: Option<f64>,
    /// The model the grid came from, recorded in plan.json for `sitefleet export`.
    #[arg(long, value_name = "FILE")]
    pub ifc: Option<PathBuf>,
    /// Print plan.json's summary fields as one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// What `sitefleet plan --json` prints.
#[derive(Debug, serde::Serialize)]
struct PlanSummary<'a> {
    plan: &'a Path,
    machines: usize,
    held_back: Vec<&'a str>,
    sum_of_costs: f64,
    lower_bound: f64,
    makespan_steps: usize,
    solver: &'a str,
    optimal: bool,
    planning_s: f64,
}

/// Runs `sitefleet plan`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let deadline = super::seconds("--deadline", args.deadline)?;
    let fleet_path = args
        .fleet
        .clone()
        .unwrap_or_else(|| args.dir.join("fleet.toml"));
    let stage = Stage::load(&args.dir, &fleet_path)?;
    let spinner = progress::stage("planning");
    let settings = PlanSettings {
        deadline,
        suboptimality: args.suboptimality,
    };
    let planned = pipeline::plan(&stage.instance, &settings)
        .map_err(|e| incomplete_within(e.into(), stage.instance.n_agents(), args.deadline))?;
    drop(spinner);
    let mut doc = PlanFile::planned(
        &stage.grid,
        &stage.fleet,
        &stage.trips,
        &stage.instance,
        &planned,
    );
    doc.model = args.ifc.as_ref().map(|p| p.display().to_string());
    let out = args.dir.join(PLAN_FILE);
    write_json(&out, &doc)?;
    let scale = f64::from(doc.cost_scale);
    if args.json {
        let summary = PlanSummary {
            plan: &out,
            machines: doc.machines.len(),
            held_back: doc.held_back.iter().map(|h| h.machine.as_str()).collect(),
            sum_of_costs: doc.sum_of_costs as f64 / scale,
            lower_bound: doc.lower_bound as f64 / scale,
            makespan_steps: doc.makespan,
            solver: &doc.solver,
            optimal: doc.optimal,
            planning_s: doc.planning_s,
        };
        progress::print_json(&summary).map_err(Failure::internal)?;
    }
    progress::say(
        args.json,
        format_args!(
            "{}: {} machines planned; sum of costs {:.1}, makespan {} steps, {} in {:.3} s",
            out.display(),
            doc.machines.len(),
            doc.sum_of_costs as f64 / scale,
            doc.makespan,
            doc.solver,
            doc.planning_s
        ),
    );
    super::run::held_back(args.json, &doc);
    Ok(())
}

/// A replanning failure as exit 1 (halted or infeasible: the plan is incomplete) or 2.
pub(super) fn incomplete(error: PlanError, context: &str) -> Failure {
    match error {
        error @ (PlanError::Halted { .. } | PlanError::Infeasible) => Failure {
            code: 1,
            error: anyhow!(error).context(context.to_string()),
        },
        error => Failure::bad_input(error),
    }
}

/// How a plan was found, for the outputs.
pub(super) fn solver_name(plan: &plan::Plan) -> String {
    pipeline::solver_name(plan.is_optimal, plan.soc, plan.lower_bound)
}

/// The inputs every planning stage shares: the grid, the fleet, its trips and the instance.
pub(super) struct Stage {
    pub(super) grid: SiteGrid,
    pub(super) fleet: Fleet,
    pub(super) trips: Vec<Trip>,
    pub(super) instance: Instance,
}

impl Stage {
    /// Reads `dir/grid.json` and the fleet at `fleet_path`, and builds the planning instance.
    pub(super) fn load(dir: &Path, fleet_path: &Path) -> Result<Stage, Failure> {
        let grid_path = super::grid_file(dir)?;
        pipeline::fleet_file(Some(fleet_path), dir).map_err(failure)?;
        let grid = site::load_grid_json(&grid_path).map_err(Failure::bad_input)?;
        let fleet = Fleet::load(fleet_path).map_err(Failure::bad_input)?;
        let trips = fleet.resolve(&grid).map_err(Failure::bad_input)?;
        let instance = plan::site_instance(&grid, &fleet, &trips)
            .with_context(|| format!("cannot plan {}", fleet_path.display()))
            .map_err(Failure::bad_input)?;
        Ok(Stage {
            grid,
            fleet,
            trips,
            instance,
        })
    }

    /// The document for `paths` (one per trip) planned for the fleet at `fleet_path`: machines,
    /// costs and makespan; the solver fields are the caller's to fill.
    pub(super) fn document(&self, paths: &[Vec<Cell>], fleet_path: &Path) -> PlanDoc {
        let mut doc = PlanFile::new(&self.grid, &self.fleet, &self.trips, &self.instance, paths);
        doc.fleet = fleet_path.display().to_string();
        doc
    }
}

/// Writes `doc` as pretty JSON to `path`, atomically.
pub(super) fn write_json(path: &Path, doc: &PlanDoc) -> Result<(), Failure> {
    site::write_atomic(path, doc.to_json().as_bytes()).map_err(Failure::internal)
}

impl From<PipelineError> for Failure {
    fn from(error: PipelineError) -> Failure {
        failure(error)
    }
}
