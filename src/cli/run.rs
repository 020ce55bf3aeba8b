//! `sitefleet run [SITE.ifc --fleet FLEET.toml] [--sample NAME] --out DIR`: the whole pipeline.
//!
//! Import (IFC → products → site grid), plan (fleet → CBS), advise (layout changes and machine
//! removals measured by re-planning, [`crate::advise`]), export (grid files, timetables, the IFC
//! with the plan appended, a BCF summary topic plus one topic per suggestion, the HTML report).
//! With no model given it runs on a sample shipped in `ifc_samples/`, so the README's first
//! command works on a fresh clone.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use time::PrimitiveDateTime;
use time::format_description::well_known::Rfc3339;

use super::{Failure, progress};
use crate::advise::{self, Advice, Suggestion, SuggestionKind};
use crate::export::bcf::{self, BcfDocument, BcfVersion, ModelReference, Rect, Topic};
use crate::export::ifc::{
    LogisticUse, MachineRun, PlanFacts, Schedule, TargetModel, Trip, write_back,
};
use crate::export::report::{self, ReportData};
use crate::export::timetable::{self, MachineTimetable};
use crate::ifc::{EntityId, Model};
use crate::plan::realtime::{self, RealtimeOptions};
use crate::plan::{self, Halt, Instance, Options, PlanError};
use crate::site::{self, Fleet, ImportOptions, Rules, SiteGrid};

/// The sample `sitefleet run` uses when no model is given.
const DEFAULT_SAMPLE: &str = "open_site";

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
    if !args.deadline.is_finite() || args.deadline <= 0.0 {
        return Err(Failure::bad_input(anyhow!(
            "--deadline must be a positive number of seconds"
        )));
    }
    let (model_path, fleet_path) = inputs(args).map_err(Failure::bad_input)?;
    let rules = match &args.rules {
        Some(path) => Rules::load(path).map_err(Failure::bad_input)?,
        None => Rules::builtin(),
    };
    let stage = progress::stage("importing the model");
    stage.message("reading the model");
    let model = Model::open(&model_path).map_err(Failure::bad_input)?;
    stage.message("rasterising the site grid");
    let options = ImportOptions {
        cell_size: args.cell_size,
        true_north_deg: None,
    };
    let grid = SiteGrid::build(model.products(), &rules, &options)
        .with_context(|| format!("cannot build the site grid of {}", model_path.display()))
        .map_err(Failure::bad_input)?;
    drop(stage);
    let warnings: Vec<String> = model
        .warnings()
        .iter()
        .map(ToString::to_string)
        .chain(grid.warnings.iter().cloned())
        .collect();
    for w in &warnings {
        progress::detail(format_args!("warning: {w}"));
    }
    let fleet = Fleet::load(&fleet_path).map_err(Failure::bad_input)?;
    let project_start = project_start(&fleet).map_err(Failure::bad_input)?;
    let trips = fleet.resolve(&grid).map_err(Failure::bad_input)?;
    let instance = plan::site_instance(&grid, &fleet, &trips).map_err(Failure::bad_input)?;
    let stage = progress::stage("planning");
    let started = Instant::now();
    let (plan, held_back) = plan_within(&instance, args).map_err(|error| match error {
        error @ PlanError::Halted { .. } => Failure {
            code: 1,
            error: anyhow!(error).context(format!(
                "no complete plan for {} machines within {} s",
                instance.n_agents(),
                args.deadline
            )),
        },
        error => Failure::bad_input(error),
    })?;
    let planning_s = started.elapsed().as_secs_f64();
    drop(stage);
    let stats = &plan.stats;
    progress::detail(format_args!(
        "search: {} CT nodes expanded, {} generated; {} low-level searches, {} expansions; {} initial conflicts, {} split on",
        stats.nodes_expanded,
        stats.nodes_generated,
        stats.low_level_calls,
        stats.low_level_expansions,
        stats.initial_conflicts.total(),
        stats.resolved_conflicts.total()
    ));
    let stage = progress::stage("advising (re-planning each candidate change)");
    let advice = advice(&grid, &fleet, &trips, args);
    drop(stage);

    let stage = progress::stage("writing the outputs");
    let out = &args.out;
    let mut written = site::write_all(&grid, &rules.source, out).map_err(Failure::internal)?;
    let machines = timetables(&grid, &fleet, &trips, &plan);
    let stem = model_path
        .file_stem()
        .map_or("model".into(), |s| s.to_string_lossy().into_owned());
    let title = format!("{stem}: sitefleet machine plan");
    written.extend(
        timetable::write_timetables(out, &machines, grid.cell_size, project_start, &title)
            .map_err(Failure::internal)?,
    );
    let ifc_out = out.join(format!("{stem}.sitefleet.ifc"));
    let facts = PlanFacts {
        cell_size_m: grid.cell_size,
        machines_planned: plan.paths.len() as u32,
        machines_held_back: held_back.len() as u32,
        sum_of_costs: plan.soc as f64 / f64::from(grid.cost_scale),
        makespan_steps: plan.makespan as u32,
        solver: solver_name(&plan),
        optimal: plan.is_optimal,
        planning_seconds: planning_s,
    };
    let schedule = schedule(
        &model,
        &grid,
        &fleet,
        &trips,
        &machines,
        facts,
        project_start,
    );
    let target = target_model(&model).map_err(Failure::bad_input)?;
    write_back(&ifc_out, &target, &schedule).map_err(Failure::internal)?;
    written.push(ifc_out);

    let bcf_path = out.join("suggestions.bcfzip");
    let document = summary_document(
        &model,
        &model_path,
        &grid,
        &plan,
        planning_s,
        advice.as_ref(),
    )
    .map_err(Failure::bad_input)?;
    bcf::write_bcf(&bcf_path, &document, args.bcf).map_err(Failure::internal)?;
    // The summary topic comes first, then one topic per suggestion.
    let guids = bcf::topic_guids(&document);
    written.push(bcf_path);

    let data = report_data(
        &stem,
        &grid,
        &machines,
        &plan,
        project_start,
        planning_s,
        advice.as_ref().map(|a| (a, guids.get(1..).unwrap_or(&[]))),
    );
    let report_path = out.join("report.html");
    report::write_report(&report_path, &data).map_err(Failure::internal)?;
    written.push(report_path);
    drop(stage);

    let summary = RunSummary {
        model: model_path.clone(),
        fleet: fleet_path,
        out: out.clone(),
        outputs: written,
        grid: [grid.width, grid.height],
        cell_size_m: grid.cell_size,
        machines: plan.paths.len(),
        held_back: held_back
            .iter()
            .map(|(machine, _)| instance.agents()[*machine].name.clone())
            .collect(),
        sum_of_costs: plan.soc as f64 / f64::from(grid.cost_scale),
        lower_bound: plan.lower_bound as f64 / f64::from(grid.cost_scale),
        makespan_steps: plan.makespan,
        solver: solver_name(&plan),
        optimal: plan.is_optimal,
        planning_s,
        initial_conflicts: plan.stats.initial_conflicts.total(),
        warnings: warnings.len(),
    };
    if args.json {
        progress::print_json(&summary).map_err(Failure::internal)?;
    }
    progress::say(
        args.json,
        format_args!(
            "{}: {} machines planned on {} x {} cells of {} m; sum of costs {}, makespan {} steps, {} in {:.3} s",
            model_path.display(),
            plan.paths.len(),
            grid.width,
            grid.height,
            grid.cell_size,
            facts_cost(&plan, &grid),
            plan.makespan,
            if plan.is_optimal {
                "optimal"
            } else {
                "bounded suboptimal"
            },
            planning_s
        ),
    );
    for (machine, reason) in &held_back {
        progress::say(
            args.json,
            format_args!("  {}: {reason}", instance.agents()[*machine].name),
        );
    }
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
    if !warnings.is_empty() && progress::verbosity() < progress::Verbosity::Verbose {
        progress::say(
            args.json,
            format_args!(
                "{} warning(s) about the model and its grid (-v lists them)",
                warnings.len()
            ),
        );
    }
    Ok(())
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
    /// Ids of the machines the real-time planner held back at their starts (planned after the
    /// others).
    held_back: Vec<String>,
    sum_of_costs: f64,
    lower_bound: f64,
    makespan_steps: usize,
    solver: String,
    optimal: bool,
    planning_s: f64,
    initial_conflicts: u64,
    /// Warnings about the model and the grid (`-v` prints them).
    warnings: usize,
}

/// Plans within `--deadline`: with `--suboptimality W`, bounded CBS for the whole deadline;
/// otherwise the real-time planner (optimal CBS for a share of the deadline, then the paper's
/// strategies, LaCAM and anytime LNS), which always answers in time. Returns the plan and the
/// machines held back at their starts, each with the reason.
fn plan_within(
    instance: &Instance,
    args: &Args,
) -> Result<(plan::Plan, Vec<(usize, String)>), PlanError> {
    let deadline = Duration::from_secs_f64(args.deadline);
    if let Some(w) = args.suboptimality {
        let options = Options::default()
            .with_halt(Halt::after(deadline))
            .with_suboptimality(w);
        return plan::solve(instance, &options).map(|plan| (plan, Vec::new()));
    }
    let answer = realtime::solve(
        instance,
        &RealtimeOptions::default().with_deadline(deadline),
    )?;
    if !answer.complete {
        return Err(PlanError::Halted {
            lower_bound: answer.plan.lower_bound,
            runtime_s: answer.runtime_s,
        });
    }
    let held = answer
        .outcomes
        .iter()
        .enumerate()
        .filter(|(_, o)| o.outcome != realtime::Outcome::Planned)
        .map(|(i, o)| (i, o.reason.clone()))
        .collect();
    Ok((answer.plan, held))
}

/// How the plan was found, for the outputs.
fn solver_name(plan: &plan::Plan) -> String {
    if plan.is_optimal {
        "CBS, optimal".into()
    } else {
        let bound = plan.soc as f64 / plan.lower_bound.max(1) as f64;
        format!("within {bound:.3} × the lower bound")
    }
}

fn facts_cost(plan: &plan::Plan, grid: &SiteGrid) -> String {
    format!("{:.1}", plan.soc as f64 / f64::from(grid.cost_scale))
}

/// The model and fleet paths: given, or the default/named sample.
fn inputs(args: &Args) -> anyhow::Result<(PathBuf, PathBuf)> {
    let model = match (&args.file, &args.sample) {
        (Some(file), _) => file.clone(),
        (None, sample) => sample_path(sample.as_deref().unwrap_or(DEFAULT_SAMPLE))?,
    };
    let fleet = fleet_file(args.fleet.as_deref(), &model)?;
    Ok((model, fleet))
}

/// The fleet file: the one given, else `MODEL.fleet.toml` beside the model; it must exist.
pub(super) fn fleet_file(given: Option<&Path>, model: &Path) -> anyhow::Result<PathBuf> {
    let fleet = given.map_or_else(|| model.with_extension("fleet.toml"), Path::to_path_buf);
    if !fleet.is_file() {
        return Err(anyhow!(
            "no fleet file {} (pass one with --fleet FILE; docs/fleet.md describes the format)",
            fleet.display()
        ));
    }
    Ok(fleet)
}

/// `ifc_samples/NAME.ifc`, in the working directory or in the source tree this binary was built from.
fn sample_path(name: &str) -> anyhow::Result<PathBuf> {
    let file = format!("{name}.ifc");
    let here = Path::new("ifc_samples").join(&file);
    let built = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("ifc_samples")
        .join(&file);
    [here, built].into_iter().find(|p| p.is_file()).ok_or_else(|| {
        anyhow!("no sample {name:?}: expected ifc_samples/{file} (the samples are listed in ifc_samples/README.md)")
    })
}

/// The fleet's time zero as local time (the offset only says which local time it is).
fn project_start(fleet: &Fleet) -> anyhow::Result<PrimitiveDateTime> {
    let text = fleet.project_start.as_deref().ok_or_else(|| {
        anyhow!(
            "{}: project_start is missing (RFC 3339, e.g. 2027-03-01T07:00:00+01:00)",
            fleet.path.display()
        )
    })?;
    let at = time::OffsetDateTime::parse(text, &Rfc3339).with_context(|| {
        format!(
            "{}: project_start {text:?} is not RFC 3339",
            fleet.path.display()
        )
    })?;
    Ok(PrimitiveDateTime::new(at.date(), at.time()))
}

/// One timetable per machine: its cells, their centres and its step time.
fn timetables(
    grid: &SiteGrid,
    fleet: &Fleet,
    trips: &[site::Trip],
    plan: &plan::Plan,
) -> Vec<MachineTimetable> {
    trips
        .iter()
        .zip(&plan.paths)
        .zip(&plan.costs)
        .map(|((trip, path), &cost)| {
            let machine = &fleet.machines[trip.machine];
            let cells: Vec<[u32; 2]> = path.iter().map(|c| [c.x, c.y]).collect();
            let positions = cells
                .iter()
                .map(|&[i, j]| grid.centre(grid.index(i as usize, j as usize)))
                .collect();
            MachineTimetable {
                id: machine.id.clone(),
                kind: machine.kind.clone(),
                priority: machine.priority,
                // speed in km/h → m/s is ÷ 3.6.
                step_seconds: grid.cell_size / (machine.speed_kmh / 3.6),
                from: grid.points[trip.from_point].name.clone(),
                to: grid.points[trip.to_point].name.clone(),
                cells,
                positions,
                cost: cost as f64 / f64::from(grid.cost_scale),
            }
        })
        .collect()
}

/// The IFC element of each logistic point, by GlobalId.
fn point_elements(model: &Model, grid: &SiteGrid) -> Vec<Option<EntityId>> {
    grid.points
        .iter()
        .map(|p| {
            model
                .products()
                .iter()
                .find(|prod| prod.global_id == p.global_id)
                .map(|prod| prod.id)
        })
        .collect()
}

fn schedule(
    model: &Model,
    grid: &SiteGrid,
    fleet: &Fleet,
    trips: &[site::Trip],
    machines: &[MachineTimetable],
    facts: PlanFacts,
    project_start: PrimitiveDateTime,
) -> Schedule {
    let elements = point_elements(model, grid);
    let runs = trips
        .iter()
        .zip(machines)
        .map(|(trip, m)| MachineRun {
            id: m.id.clone(),
            kind: fleet.machines[trip.machine].kind.clone(),
            trips: vec![Trip {
                from: m.from.clone(),
                to: m.to.clone(),
                start_s: 0.0,
                finish_s: m.cells.len().saturating_sub(1) as f64 * m.step_seconds,
                serves: [elements[trip.from_point], elements[trip.to_point]]
                    .into_iter()
                    .flatten()
                    .collect(),
            }],
        })
        .collect();
    let makespan = machines.iter().map(|m| m.cells.len()).max().unwrap_or(0);
    let logistics = grid
        .points
        .iter()
        .enumerate()
        .filter_map(|(p, point)| {
            let element = elements[p]?;
            let visits = trips
                .iter()
                .filter(|t| t.from_point == p || t.to_point == p)
                .count() as u32;
            let inside = |cell: &[u32; 2]| point.cells.contains(cell);
            let waiting_s = machines
                .iter()
                .map(|m| {
                    m.cells
                        .windows(2)
                        .filter(|w| w[0] == w[1] && inside(&w[1]))
                        .count() as f64
                        * m.step_seconds
                })
                .sum();
            // Machines stay at their goal after arriving, so they keep occupying the zone.
            let at = |m: &MachineTimetable, t: usize| m.cells[t.min(m.cells.len() - 1)];
            let peak_queue = (0..makespan)
                .map(|t| {
                    machines
                        .iter()
                        .filter(|m| !m.cells.is_empty() && inside(&at(m, t)))
                        .count() as u32
                })
                .max()
                .unwrap_or(0);
            Some(LogisticUse {
                element,
                visits,
                waiting_s,
                peak_queue,
            })
        })
        .collect();
    Schedule {
        name: "sitefleet machine plan".into(),
        project_start,
        facts,
        machines: runs,
        logistics,
    }
}

/// What the write-back needs from the original model.
fn target_model(model: &Model) -> anyhow::Result<TargetModel<'_>> {
    let project = model
        .entities_of_type("IfcProject")
        .first()
        .copied()
        .ok_or_else(|| anyhow!("{}: the model has no IfcProject", model.path().display()))?;
    // IfcRoot's second attribute is the OwnerHistory, reused for everything we append.
    let owner_history = model.entity(project).and_then(|e| e.ref_at(1));
    let site = model
        .products()
        .iter()
        .find(|p| p.is_a("IfcSite"))
        .map(|p| p.id);
    Ok(TargetModel {
        bytes: model.bytes(),
        schema: model.schema(),
        max_id: model.max_entity_id(),
        metres_per_unit: model.length_unit().metres_per_unit,
        project,
        owner_history,
        site,
    })
}

/// The cell `[i, j]` as a world rectangle.
fn cell_rect(grid: &SiteGrid, [i, j]: [u32; 2]) -> Rect {
    let min = [
        grid.origin[0] + f64::from(i) * grid.cell_size,
        grid.origin[1] + f64::from(j) * grid.cell_size,
    ];
    Rect {
        min,
        max: [min[0] + grid.cell_size, min[1] + grid.cell_size],
    }
}

/// The advice on the planned site, measured with the run's solver mode; `None` (with a note on
/// stderr) when the advisor cannot plan the site within its budget, which never fails the run.
fn advice(grid: &SiteGrid, fleet: &Fleet, trips: &[site::Trip], args: &Args) -> Option<Advice> {
    let mut settings = advise::Settings::default();
    if let Some(w) = args.suboptimality {
        settings.options = settings.options.with_suboptimality(w);
    }
    match advise::advise_site(grid, fleet, trips, &settings) {
        Ok(advice) => Some(advice),
        Err(error) => {
            eprintln!("note: no layout advice: {error}");
            None
        }
    }
}

/// One BCF topic per suggestion: what and where in the title, why and the measured effect in
/// the description, the numbers as comments, the cells framed, the nearby elements selected
/// (the site's when none is near), the changed layout with the cells framed as snapshot.
fn suggestion_topics(grid: &SiteGrid, advice: &Advice, fallback: &[String]) -> Vec<Topic> {
    let scale = f64::from(grid.cost_scale);
    advice
        .suggestions
        .iter()
        .enumerate()
        .map(|(rank, s)| {
            let mut components: Vec<String> =
                s.elements.iter().map(|e| e.global_id.clone()).collect();
            if components.is_empty() {
                components = fallback.to_vec();
            }
            let snapshot = match &s.change {
                Some(change) => site::render_png_highlighting(&change.apply(grid), &s.cells),
                None => site::render_png_highlighting(grid, &s.cells),
            };
            let b = &s.before;
            let a = &s.after;
            let mut comments = vec![format!(
                "CT nodes expanded {} → {}; score {:.3} (ranked {} of {}); measured {}, budget {} CT nodes",
                b.nodes_expanded,
                a.nodes_expanded,
                s.gain.score,
                rank + 1,
                advice.suggestions.len(),
                advice.mode,
                advice.max_expansions
            )];
            if let (Some(before), Some(after)) = (b.soc, a.soc) {
                comments.push(format!(
                    "fleet cost of the machines served {:.1} → {:.1}; whole fleet before {:.1}",
                    s.kept_cost_before as f64 / scale,
                    after as f64 / scale,
                    before as f64 / scale
                ));
            }
            comments.push(format!(
                "planning time {:.3} s → {:.3} s (wall clock, this machine)",
                b.planning_s, a.planning_s
            ));
            Topic {
                title: s.title.clone(),
                description: s.sentence.clone(),
                topic_type: match s.kind {
                    SuggestionKind::RemoveMachine => "Fleet change".into(),
                    _ => "Layout change".into(),
                },
                status: "Open".into(),
                priority: Some(if rank == 0 { "High" } else { "Normal" }.into()),
                labels: vec!["sitefleet".into(), "Advice".into(), s.kind.as_str().into()],
                stage: Some("Site setup".into()),
                comments,
                focus: s.cells.iter().map(|&c| cell_rect(grid, c)).collect(),
                ground_z: grid.reference_elevation,
                components,
                snapshot_png: snapshot,
            }
        })
        // Some BCF tools drop topics without a selection; a site without GlobalIds gets none.
        .filter(|t| !t.components.is_empty())
        .collect()
}

/// The BCF archive: one summary topic framing the logistic points and selecting their elements,
/// then one topic per suggestion of `advice`.
fn summary_document(
    model: &Model,
    model_path: &Path,
    grid: &SiteGrid,
    plan: &plan::Plan,
    planning_s: f64,
    advice: Option<&Advice>,
) -> anyhow::Result<BcfDocument> {
    let site = model.products().iter().find(|p| p.is_a("IfcSite"));
    let site_ids: Vec<String> = site
        .iter()
        .map(|s| s.global_id.clone())
        .filter(|g| g.len() == 22)
        .collect();
    let mut components: Vec<String> = grid.points.iter().map(|p| p.global_id.clone()).collect();
    components.extend(site.map(|s| s.global_id.clone()));
    components.retain(|g| g.len() == 22);
    components.dedup();
    if components.is_empty() {
        return Err(anyhow!(
            "{}: no logistic point or site has a GlobalId to attach the BCF topic to",
            model_path.display()
        ));
    }
    let mut focus: Vec<Rect> = grid
        .points
        .iter()
        .flat_map(|p| p.cells.iter().map(|&c| cell_rect(grid, c)))
        .collect();
    if focus.is_empty() {
        focus.push(Rect {
            min: grid.origin,
            max: [
                grid.origin[0] + grid.width as f64 * grid.cell_size,
                grid.origin[1] + grid.height as f64 * grid.cell_size,
            ],
        });
    }
    let initial = plan.stats.initial_conflicts.total();
    let topic = Topic {
        title: format!("Machine plan: {} machines, conflict-free", plan.paths.len()),
        description: format!(
            "sitefleet planned {} machines on {} x {} cells of {} m: sum of costs {}, makespan {} steps, {} (lower bound {}), planned in {:.3} s. The initial shortest paths had {} conflicts, all resolved.",
            plan.paths.len(),
            grid.width,
            grid.height,
            grid.cell_size,
            facts_cost(plan, grid),
            plan.makespan,
            if plan.is_optimal {
                "proven optimal"
            } else {
                "bounded suboptimal"
            },
            plan.lower_bound as f64 / f64::from(grid.cost_scale),
            planning_s,
            initial
        ),
        topic_type: "Information".into(),
        status: "Open".into(),
        priority: Some("Normal".into()),
        labels: vec!["sitefleet".into(), "Logistics".into()],
        stage: None,
        comments: vec![format!(
            "CT nodes expanded {}, generated {}; low-level expansions {}",
            plan.stats.nodes_expanded, plan.stats.nodes_generated, plan.stats.low_level_expansions
        )],
        focus,
        ground_z: grid.reference_elevation,
        components,
        snapshot_png: site::render_png(grid),
    };
    let project = model
        .entities_of_type("IfcProject")
        .first()
        .copied()
        .and_then(|id| model.entity(id));
    let ifc_project = project.as_ref().and_then(|e| e.text(0)).map(str::to_string);
    Ok(BcfDocument {
        project_name: model_path
            .file_name()
            .map_or("site".into(), |n| n.to_string_lossy().into_owned()),
        model: ModelReference {
            filename: model_path
                .file_name()
                .map_or("model.ifc".into(), |n| n.to_string_lossy().into_owned()),
            ifc_project,
            ifc_spatial_element: site.map(|s| s.global_id.clone()),
        },
        author: "sitefleet".into(),
        created: time::OffsetDateTime::now_utc(),
        topics: std::iter::once(topic)
            .chain(advice.map_or_else(Vec::new, |a| suggestion_topics(grid, a, &site_ids)))
            .collect(),
    })
}

/// The report's input: the grid, the points, the animated paths, conflicts and KPIs.
fn report_data(
    stem: &str,
    grid: &SiteGrid,
    machines: &[MachineTimetable],
    plan: &plan::Plan,
    project_start: PrimitiveDateTime,
    planning_s: f64,
    // The advice and the BCF topic GUIDs of its suggestions, in the same order.
    advice: Option<(&Advice, &[String])>,
) -> ReportData {
    use crate::export::report::{GridView, Layer, MachineView, PointView};
    let layers = &grid.layers;
    let layer = |name: &str, unit: &str, values: &[f64]| Layer {
        name: name.into(),
        unit: unit.into(),
        // Four significant digits keep big sites' reports small.
        values: values.iter().map(|v| (v * 1e4).round() / 1e4).collect(),
    };
    let start = timetable::local_time(project_start, 0.0);
    ReportData {
        title: format!("{stem} — {} machines", machines.len()),
        grid: GridView {
            width: grid.width as u32,
            height: grid.height as u32,
            cell_size_m: grid.cell_size,
            origin: grid.origin,
            north_deg: grid.true_north_deg.unwrap_or(0.0),
            layers: vec![
                layer("roughness", "", &layers.roughness),
                layer("slope", "", &layers.slope),
                layer("safety", "", &layers.safety),
                layer("danger", "", &layers.danger),
            ],
            blocked: layers.blocked.iter().map(Option::is_some).collect(),
        },
        points: grid
            .points
            .iter()
            .map(|p| PointView {
                name: p.name.clone(),
                role: p.role.as_str().into(),
                cells: p.cells.clone(),
                access: p.access,
            })
            .collect(),
        machines: machines
            .iter()
            .map(|m| MachineView {
                id: m.id.clone(),
                kind: m.kind.clone(),
                priority: m.priority as i32,
                path: m.cells.clone(),
                step_seconds: m.step_seconds,
            })
            .collect(),
        project_start: start,
        conflicts: conflict_view(&plan.stats, machines),
        suggestions: advice
            .map(|(a, suggestion_guids)| {
                a.suggestions
                    .iter()
                    .zip(suggestion_guids)
                    .map(|(s, guid)| suggestion_view(s, grid, guid))
                    .collect()
            })
            .unwrap_or_default(),
        kpis: machines
            .iter()
            .map(|m| {
                let k = timetable::kpi(m, grid.cell_size, project_start);
                report::MachineKpi {
                    machine: k.id,
                    distance_m: k.distance_m,
                    travel_s: k.travel_s,
                    waiting_s: k.waiting_s,
                    cost: k.cost,
                    arrival: k.arrival,
                }
            })
            .collect(),
        summary: vec![
            ("Solver".into(), solver_name(plan)),
            ("Sum of costs".into(), facts_cost(plan, grid)),
            ("Makespan".into(), format!("{} steps", plan.makespan)),
            ("Planning time".into(), format!("{planning_s:.3} s")),
            (
                "Initial conflicts".into(),
                plan.stats.initial_conflicts.total().to_string(),
            ),
        ],
    }
}

/// The heat map and troublemaker counts: the root's conflicts as "initial", the ones the search
/// split on as "search". A target conflict (a machine driving through one parked at its goal)
/// is two machines in one cell, so it counts as a vertex conflict.
fn conflict_view(stats: &plan::Stats, machines: &[MachineTimetable]) -> report::ConflictView {
    use crate::export::report::{CellConflicts, ConflictCounts, MachineConflicts};
    let mut cells: std::collections::BTreeMap<[u32; 2], ConflictCounts> = Default::default();
    // (initial, search) per machine, in fleet order.
    let mut per_machine = vec![(0u32, 0u32); machines.len()];
    let count = |n: u64| u32::try_from(n).unwrap_or(u32::MAX);
    for (tally, initial) in [
        (&stats.initial_conflicts, true),
        (&stats.resolved_conflicts, false),
    ] {
        for (cell, c) in &tally.by_cell {
            let here = cells.entry([cell.x, cell.y]).or_default();
            let (vertex, edge) = if initial {
                (&mut here.initial_vertex, &mut here.initial_edge)
            } else {
                (&mut here.search_vertex, &mut here.search_edge)
            };
            *vertex += count(c.vertex + c.target);
            *edge += count(c.edge);
        }
        for (agent, &n) in tally.by_agent.iter().enumerate() {
            if let Some(counts) = per_machine.get_mut(agent) {
                let phase = if initial {
                    &mut counts.0
                } else {
                    &mut counts.1
                };
                *phase += count(n);
            }
        }
    }
    report::ConflictView {
        cells: cells
            .into_iter()
            .map(|(cell, counts)| CellConflicts { cell, counts })
            .collect(),
        machines: machines
            .iter()
            .zip(per_machine)
            .map(|(m, (initial, search))| MachineConflicts {
                machine: m.id.clone(),
                initial,
                search,
            })
            .collect(),
    }
}

/// One suggestion as the report shows it: title, sentence, cells and the measured effects.
fn suggestion_view(
    s: &Suggestion,
    grid: &SiteGrid,
    bcf_topic_guid: &str,
) -> crate::export::report::SuggestionView {
    use crate::export::report::{Effect, SuggestionView};
    let scale = f64::from(grid.cost_scale);
    let effect = |label: &str, before: f64, after: f64, unit: &str| Effect {
        label: label.into(),
        before,
        after,
        unit: unit.into(),
        lower_is_better: true,
    };
    let (b, a) = (&s.before, &s.after);
    let mut effects = vec![effect(
        "CT nodes expanded",
        b.nodes_expanded as f64,
        a.nodes_expanded as f64,
        "",
    )];
    if let (Some(x), Some(y)) = (b.low_level_expansions, a.low_level_expansions) {
        effects.push(effect("Low-level expansions", x as f64, y as f64, ""));
    }
    if let (Some(_), Some(y)) = (b.soc, a.soc) {
        effects.push(effect(
            "Fleet cost",
            s.kept_cost_before as f64 / scale,
            y as f64 / scale,
            "",
        ));
    }
    if let (Some(x), Some(y)) = (b.initial_conflicts, a.initial_conflicts) {
        effects.push(effect("Initial conflicts", x as f64, y as f64, ""));
    }
    effects.push(effect("Planning time", b.planning_s, a.planning_s, "s"));
    SuggestionView {
        title: s.title.clone(),
        sentence: s.sentence.clone(),
        cells: s.cells.clone(),
        effects,
        bcf_topic_guid: bcf_topic_guid.to_string(),
    }
}
