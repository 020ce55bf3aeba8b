//! `sitefleet run [SITE.ifc --fleet FLEET.toml] [--sample NAME] --out DIR`: the whole pipeline.
//!
//! The four stages of [`crate::pipeline`] in a row, each handed what the previous one wrote to
//! DIR: import (grid.json, grid.map, mapping.csv, grid.png), plan (plan.json), advise
//! (advice.json, conflicts.json; a site the advisor cannot plan gets no advice and a note) and
//! export (timetables, the IFC with the plan appended, the BCF archive, the report). So
//! `sitefleet export DIR` re-writes the same exports from DIR. With no model given it runs on a
//! sample shipped in `ifc_samples/`, so the README's first command works on a fresh clone.

use std::path::PathBuf;

use anyhow::anyhow;

use super::{Failure, progress};
use crate::export::bcf::BcfVersion;
use crate::pipeline::{
    self, DEFAULT_SAMPLE, ExportInputs, PLAN_FILE, PipelineError, PlanFile, PlanSettings,
};
use crate::plan;
use crate::site::{self, Fleet, Rules};

/// Arguments of `sitefleet run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The site model (IFC2X3, IFC4 or IFC4X3); leave out to run a shipped sample.
    pub file: Option<PathBuf>,
    /// The fleet file; defaults to `<model>.fleet.toml` beside the model.
    #[arg(long, value_name = "FILE")]
    pub fleet: Option<PathBuf>,
    /// Run the shipped sample `ifc_samples/NAME.ifc` with its fleet file.
    #[arg(long, value_name = "NAME", conflicts_with = "file")]
    pub sample: Option<String>,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR", default_value = "sitefleet-out")]
    pub out: PathBuf,
    /// A rules file replacing the built-in rules/default.toml.
    #[arg(long, value_name = "FILE")]
    pub rules: Option<PathBuf>,
    /// Cell edge in metres (default: the rules file's, 10 m).
    #[arg(long, value_name = "M")]
    pub cell_size: Option<f64>,
    /// Seconds the planner may take; past it the run ends with exit code 1.
    #[arg(long, value_name = "SEC", default_value_t = 5.0)]
    pub deadline: f64,
    /// Bounded-suboptimal planning: sum of costs at most W × the lower bound (default: optimal).
    #[arg(long, value_name = "W")]
    pub suboptimality: Option<f64>,
    /// BCF version of suggestions.bcfzip: 2.1 or 3.0.
    #[arg(long, value_name = "VERSION", default_value = "2.1")]
    pub bcf: BcfVersion,
    /// Print one JSON object (outputs, machines, sum of costs, makespan, solver…) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `sitefleet run`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let deadline = super::seconds("--deadline", args.deadline)?;
    if let Some(w) = args.suboptimality
        && !(w.is_finite() && w >= 1.0)
    {
        return Err(Failure::bad_input(anyhow!(
            "--suboptimality must be a number of at least 1, not {w}"
        )));
    }
    let model_path = match (&args.file, &args.sample) {
        (Some(file), _) => file.clone(),
        (None, sample) => {
            pipeline::sample_path(sample.as_deref().unwrap_or(DEFAULT_SAMPLE)).map_err(failure)?
        }
    };
    let fleet_path = pipeline::fleet_file(args.fleet.as_deref(), &model_path).map_err(failure)?;
    let rules = match &args.rules {
        Some(path) => Rules::load(path).map_err(Failure::bad_input)?,
        None => Rules::builtin(),
    };
    let out = &args.out;

    let stage = progress::stage("importing the model");
    let imported = pipeline::import(&model_path, &rules, args.cell_size).map_err(failure)?;
    stage.message("writing the grid files");
    let mut written = site::write_all(&imported.grid, &rules.source, out)
        .map_err(|e| failure(PipelineError::SiteOutput(e)))?;
    // The later stages read the grid as `sitefleet plan` and `export` do: from grid.json.
    let grid = site::load_grid_json(&out.join("grid.json")).map_err(Failure::internal)?;
    drop(stage);
    for w in &imported.warnings {
        progress::detail(format_args!("warning: {w}"));
    }

    let fleet = Fleet::load(&fleet_path).map_err(Failure::bad_input)?;
    pipeline::project_start(&fleet).map_err(failure)?;
    let trips = fleet.resolve(&grid).map_err(Failure::bad_input)?;
    let instance = plan::site_instance(&grid, &fleet, &trips).map_err(Failure::bad_input)?;
    let stage = progress::stage("planning");
    let settings = PlanSettings {
        deadline,
        suboptimality: args.suboptimality,
    };
    let planned = pipeline::plan(&instance, &settings)
        .map_err(|e| incomplete(e.into(), instance.n_agents(), args.deadline))?;
    drop(stage);
    let stats = &planned.plan.stats;
    progress::detail(format_args!(
        "search: {} CT nodes expanded, {} generated; {} low-level searches, {} expansions; {} initial conflicts, {} split on",
        stats.nodes_expanded,
        stats.nodes_generated,
        stats.low_level_calls,
        stats.low_level_expansions,
        stats.initial_conflicts.total(),
        stats.resolved_conflicts.total()
    ));
    let mut plan_file = PlanFile::planned(&grid, &fleet, &trips, &instance, &planned);
    plan_file.model = Some(model_path.display().to_string());
    let plan_path = out.join(PLAN_FILE);
    let text = plan_file.to_json();
    crate::atomic::write_atomic(&plan_path, text.as_bytes()).map_err(Failure::internal)?;
    let plan_file = PlanFile::parse(&text, &plan_path).map_err(Failure::internal)?;
    written.push(plan_path);

    let stage = progress::stage("advising (re-planning each candidate change)");
    // Measured on the grid as built, as `sitefleet advise MODEL` measures it.
    let advice = match pipeline::advise(&imported.grid, &fleet, &trips, args.suboptimality) {
        Ok(advice) => {
            let (file, paths) =
                pipeline::write_advice(out, &advice, &imported.grid).map_err(failure)?;
            written.extend(paths);
            Some(file)
        }
        Err(error) => {
            progress::warn(format_args!("no layout advice: {error}"));
            None
        }
    };
    drop(stage);

    let stage = progress::stage("writing the exports");
    let inputs = ExportInputs {
        model: &imported.model,
        grid: &grid,
        fleet: &fleet,
        trips: &trips,
        plan: &plan_file,
        advice: advice.as_ref(),
        bcf: args.bcf,
    };
    written.extend(pipeline::export(&inputs, out).map_err(failure)?);
    drop(stage);

    let summary = RunSummary {
        model: model_path.clone(),
        fleet: fleet_path,
        out: out.clone(),
        outputs: written,
        grid: [grid.width, grid.height],
        cell_size_m: grid.cell_size,
        machines: plan_file.machines.len(),
        held_back: plan_file
            .held_back
            .iter()
            .map(|h| h.machine.clone())
            .collect(),
        sum_of_costs: plan_file.sum_of_costs as f64 / f64::from(grid.cost_scale),
        lower_bound: plan_file.lower_bound as f64 / f64::from(grid.cost_scale),
        makespan_steps: plan_file.makespan,
        solver: plan_file.solver.clone(),
        optimal: plan_file.optimal,
        planning_s: plan_file.planning_s,
        initial_conflicts: pipeline::conflicts(&plan_file, advice.as_ref())
            .initial
            .total(),
        warnings: imported.warnings.len(),
    };
    if args.json {
        progress::print_json(&summary).map_err(Failure::internal)?;
    }
    progress::say(
        args.json,
        format_args!(
            "{}: {} machines planned on {} x {} cells of {} m; sum of costs {:.1}, makespan {} steps, {} in {:.3} s",
            model_path.display(),
            summary.machines,
            grid.width,
            grid.height,
            grid.cell_size,
            summary.sum_of_costs,
            summary.makespan_steps,
            if summary.optimal {
                "optimal"
            } else {
                "bounded suboptimal"
            },
            summary.planning_s
        ),
    );
    held_back(args.json, &plan_file);
    let names: Vec<String> = summary
        .outputs
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    progress::say(
        args.json,
        format_args!(
            "wrote {} (BCF {}): {}",
            out.display(),
            args.bcf.id(),
            names.join(", ")
        ),
    );
    if !imported.warnings.is_empty() && progress::verbosity() < progress::Verbosity::Verbose {
        progress::say(
            args.json,
            format_args!(
                "{} warning(s) about the model and its grid (-v lists them)",
                imported.warnings.len()
            ),
        );
    }
    Ok(())
}

/// How many machines the real-time planner held back (planned after the others) and how many
/// of those wait at their starts, and with `-v` each one's reason.
pub(super) fn held_back(json: bool, plan: &PlanFile) {
    if plan.held_back.is_empty() {
        return;
    }
    let waiting = plan
        .held_back
        .iter()
        .filter(|held| {
            plan.machines
                .iter()
                .find(|m| m.id == held.machine)
                .is_some_and(|m| m.cells.len() > 1 && m.cells[1] == m.cells[0])
        })
        .count();
    progress::say(
        json,
        format_args!(
            "{} of {} machines held back (planned after the others), {waiting} of them waiting at their starts (-v gives the reasons)",
            plan.held_back.len(),
            plan.machines.len()
        ),
    );
    for held in &plan.held_back {
        progress::detail(format_args!("  {}: {}", held.machine, held.reason));
    }
}

/// A pipeline error as the exit code it means: 3 for an output that cannot be written, 1 for
/// planning stopped at the deadline, 2 for anything wrong with the input.
pub(super) fn failure(error: PipelineError) -> Failure {
    let code = if error.is_internal() {
        3
    } else if error.is_incomplete() {
        1
    } else {
        2
    };
    Failure {
        code,
        error: error.into(),
    }
}

/// A planning failure, saying how many machines and which deadline when it is the deadline.
pub(super) fn incomplete(error: PipelineError, machines: usize, deadline_s: f64) -> Failure {
    let mut failure = failure(error);
    if failure.code == 1 {
        failure.error = failure.error.context(format!(
            "no complete plan for {machines} machines within {deadline_s} s"
        ));
    }
    failure
}

/// What `sitefleet run --json` prints: one object, its fields documented in README.md.
#[derive(Debug, serde::Serialize)]
struct RunSummary {
    model: PathBuf,
    fleet: PathBuf,
    out: PathBuf,
    /// Every file written, in the order written.
    outputs: Vec<PathBuf>,
    /// Columns and rows.
    grid: [usize; 2],
    cell_size_m: f64,
    /// Machines with a planned path.
    machines: usize,
    /// Ids of the machines the real-time planner held back (planned after the others).
    held_back: Vec<String>,
    sum_of_costs: f64,
    lower_bound: f64,
    makespan_steps: usize,
    solver: String,
    optimal: bool,
    planning_s: f64,
    /// Conflicts among the independent shortest paths, as the report counts them.
    initial_conflicts: u64,
    /// Warnings about the model and the grid (`-v` prints them).
    warnings: usize,
}
