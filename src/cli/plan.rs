//! `sitefleet plan DIR [--fleet F] [--deadline S]`: the planning stage on its own.
//!
//! Reads `DIR/grid.json` (written by `sitefleet import`) and the fleet file, plans every machine
//! within the deadline and writes `DIR/plan.json` (docs/formats.md, version 1) atomically. The
//! plan.json types here are shared with `sitefleet replan`, which reads plan.json and writes
//! replan.json in the same format plus the event and its outcome.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use serde::{Deserialize, Serialize};

use super::Failure;
use crate::plan::{self, Cell, Instance, PlanError, replan};
use crate::site::{self, Fleet, SiteGrid, Trip};

/// The `format` of plan.json and replan.json.
pub(super) const PLAN_FORMAT: &str = "sitefleet-plan";
/// The `version` of plan.json and replan.json this code writes and reads.
pub(super) const PLAN_VERSION: u32 = 1;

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
}

/// Runs `sitefleet plan`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let deadline = deadline(args.deadline)?;
    let fleet_path = args
        .fleet
        .clone()
        .unwrap_or_else(|| args.dir.join("fleet.toml"));
    let stage = Stage::load(&args.dir, &fleet_path)?;
    let started = Instant::now();
    let plan = replan::plan_within_deadline(&stage.instance, deadline).map_err(|error| {
        incomplete(
            error,
            &format!(
                "no complete plan for {} machines within {} s",
                stage.instance.n_agents(),
                args.deadline
            ),
        )
    })?;
    let planning_s = started.elapsed().as_secs_f64();
    let doc = PlanDoc {
        solver: solver_name(&plan),
        optimal: plan.is_optimal,
        lower_bound: plan.lower_bound,
        planning_s,
        ..stage.document(&plan.paths, &fleet_path)
    };
    let out = args.dir.join("plan.json");
    write_json(&out, &doc)?;
    println!(
        "{}: {} machines planned; sum of costs {:.1}, makespan {} steps, {} in {:.3} s",
        out.display(),
        doc.machines.len(),
        doc.sum_of_costs as f64 / f64::from(doc.cost_scale),
        doc.makespan,
        doc.solver,
        planning_s
    );
    Ok(())
}

/// `--deadline` as a duration, or exit 2.
pub(super) fn deadline(seconds: f64) -> Result<Duration, Failure> {
    if !seconds.is_finite() || seconds <= 0.0 {
        return Err(Failure::bad_input(anyhow!(
            "--deadline must be a positive number of seconds"
        )));
    }
    Ok(Duration::from_secs_f64(seconds))
}

/// A planning failure as exit 1 (halted or infeasible: the plan is incomplete) or 2.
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
    if plan.is_optimal {
        "CBS, optimal".into()
    } else {
        let bound = plan.soc as f64 / plan.lower_bound.max(1) as f64;
        format!("focal CBS, within {bound:.3} x the lower bound")
    }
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
        let grid_path = dir.join("grid.json");
        if !grid_path.is_file() {
            return Err(Failure::bad_input(anyhow!(
                "no {} (run `sitefleet import SITE.ifc --out {}` first)",
                grid_path.display(),
                dir.display()
            )));
        }
        super::run::fleet_file(Some(fleet_path), dir).map_err(Failure::bad_input)?;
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

    /// The document for `paths` (one per trip): machines, costs and makespan; the solver fields
    /// are the caller's to fill.
    pub(super) fn document(&self, paths: &[Vec<Cell>], fleet_path: &Path) -> PlanDoc {
        let machines: Vec<MachineDoc> = self
            .trips
            .iter()
            .zip(paths)
            .enumerate()
            .map(|(i, (trip, path))| {
                let machine = &self.fleet.machines[trip.machine];
                MachineDoc {
                    id: machine.id.clone(),
                    kind: machine.kind.clone(),
                    priority: machine.priority,
                    from: self.grid.points[trip.from_point].name.clone(),
                    to: self.grid.points[trip.to_point].name.clone(),
                    start: trip.start,
                    goal: trip.goal,
                    cost: path_cost(&self.instance, i, path),
                    arrival: path.len().saturating_sub(1),
                    cells: path.iter().map(|c| [c.x, c.y]).collect(),
                    status: None,
                }
            })
            .collect();
        PlanDoc {
            format: PLAN_FORMAT.into(),
            version: PLAN_VERSION,
            fleet: fleet_path.display().to_string(),
            cost_scale: self.grid.cost_scale,
            solver: String::new(),
            optimal: false,
            sum_of_costs: machines.iter().map(|m| m.cost).sum(),
            lower_bound: 0,
            makespan: machines.iter().map(|m| m.arrival).max().unwrap_or(0),
            planning_s: 0.0,
            machines,
            event: None,
            outcome: None,
        }
    }
}

/// Agent `agent`'s cost along `path`: its priority × the cost of every cell entered or stayed
/// in after time 0 (a path that does not reach the goal costs what it has driven so far).
pub(super) fn path_cost(instance: &Instance, agent: usize, path: &[Cell]) -> u64 {
    let grid = instance.grid();
    let priority = u64::from(instance.agents()[agent].priority);
    path.iter()
        .skip(1)
        .filter_map(|&c| grid.id(c).and_then(|id| grid.cost(id)))
        .map(|cost| priority * u64::from(cost))
        .sum()
}

/// Writes `doc` as pretty JSON to `path`, atomically.
pub(super) fn write_json(path: &Path, doc: &PlanDoc) -> Result<(), Failure> {
    let text = serde_json::to_string_pretty(doc)
        .context("cannot serialise the plan")
        .map_err(Failure::internal)?;
    site::write_atomic(path, text.as_bytes()).map_err(Failure::internal)
}

/// plan.json and replan.json (docs/formats.md).
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PlanDoc {
    pub(super) format: String,
    pub(super) version: u32,
    /// The fleet file planned.
    pub(super) fleet: String,
    pub(super) cost_scale: u32,
    pub(super) solver: String,
    pub(super) optimal: bool,
    /// In step-cost units: divide by `cost_scale` for the grid's cost.
    pub(super) sum_of_costs: u64,
    pub(super) lower_bound: u64,
    pub(super) makespan: usize,
    pub(super) planning_s: f64,
    pub(super) machines: Vec<MachineDoc>,
    /// replan.json only: what happened.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) event: Option<serde_json::Value>,
    /// replan.json only: how the fleet goes on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) outcome: Option<serde_json::Value>,
}

/// One machine of plan.json.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct MachineDoc {
    pub(super) id: String,
    pub(super) kind: String,
    pub(super) priority: u32,
    pub(super) from: String,
    pub(super) to: String,
    pub(super) start: [u32; 2],
    pub(super) goal: [u32; 2],
    pub(super) cost: u64,
    pub(super) arrival: usize,
    /// `cells[t]` = `[column, row]` at time step `t`, up to the final arrival.
    pub(super) cells: Vec<[u32; 2]>,
    /// replan.json only: `planned`, `rerouted`, `midway`, `held`, `broken_down`, `waiting_for_human`,
    /// `arrived`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) status: Option<String>,
}

impl PlanDoc {
    /// Reads a plan.json (or replan.json) and checks its format and version.
    pub(super) fn load(path: &Path) -> Result<PlanDoc, Failure> {
        let text = std::fs::read_to_string(path)
            .with_context(|| {
                format!(
                    "cannot read {} (run `sitefleet plan` first)",
                    path.display()
                )
            })
            .map_err(Failure::bad_input)?;
        let doc: PlanDoc = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a plan.json", path.display()))
            .map_err(Failure::bad_input)?;
        if doc.format != PLAN_FORMAT || doc.version != PLAN_VERSION {
            return Err(Failure::bad_input(anyhow!(
                "{}: format {:?} version {}, expected {PLAN_FORMAT:?} version {PLAN_VERSION}",
                path.display(),
                doc.format,
                doc.version
            )));
        }
        Ok(doc)
    }
}
