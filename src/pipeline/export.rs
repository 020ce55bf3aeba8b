//! The export stage: from the model, the grid, the fleet, `plan.json` and `advice.json` to the
//! coordinator's files, and the adapters between the layers' types (a plan → timetables, the IFC
//! schedule, BCF topics, the report's data).
//!
//! Invariant: the output depends only on the inputs, so the same stage files give the same
//! bytes; the BCF topics are dated with the plan's `planned_at`, and every GUID is derived from
//! content.

use std::path::{Path, PathBuf};

use time::PrimitiveDateTime;
use time::format_description::well_known::Rfc3339;

use super::files::{AdviceFile, PhaseConflictCounts, PlanFile, PlanStats, SuggestionFile};
use super::{PipelineError, project_start};
use crate::export::bcf::{self, BcfDocument, BcfVersion, ModelReference, Rect, Topic};
use crate::export::ifc::{
    LogisticUse, MachineRun, PlanFacts, Schedule, TargetModel, Trip, write_back,
};
use crate::export::report::{self, ReportData};
use crate::export::timetable::{self, MachineTimetable};
use crate::ifc::{EntityId, Model};
use crate::site::{self, Fleet, SiteGrid};

/// What the export stage reads.
pub struct ExportInputs<'a> {
    /// The original model (never modified: the IFC export is a copy with the plan appended).
    pub model: &'a Model,
    /// The grid, as grid.json holds it.
    pub grid: &'a SiteGrid,
    /// The fleet file.
    pub fleet: &'a Fleet,
    /// The fleet's trips on the grid, in fleet order.
    pub trips: &'a [site::Trip],
    /// plan.json.
    pub plan: &'a PlanFile,
    /// advice.json, when the advisor could plan the site.
    pub advice: Option<&'a AdviceFile>,
    /// The BCF version of `suggestions.bcfzip`.
    pub bcf: BcfVersion,
}

/// Writes `schedule.csv`, `schedule.json`, `schedule.xml`, `<model>.sitefleet.ifc`,
/// `suggestions.bcfzip` (a summary topic, then one topic per suggestion) and `report.html` into
/// `out`, atomically, and returns their paths in that order.
///
/// # Errors
/// [`PipelineError::Invalid`] when the inputs do not fit together (a plan for another fleet, a
/// model without IfcProject or without a GlobalId to attach the BCF topic to, a bad
/// `project_start`); [`PipelineError::Export`] when a file cannot be written.
pub fn export(inputs: &ExportInputs<'_>, out: &Path) -> Result<Vec<PathBuf>, PipelineError> {
    let ExportInputs {
        model,
        grid,
        fleet,
        trips,
        plan,
        advice,
        bcf: version,
    } = *inputs;
    let plan_path = out.join(super::PLAN_FILE);
    plan.check_against(&plan_path, grid, fleet, trips)?;
    let project_start = project_start(fleet)?;
    let no_stats = PlanStats::default();
    let stats = plan.stats.as_ref().unwrap_or(&no_stats);
    let model_path = model.path();
    let stem = model_path
        .file_stem()
        .map_or("model".into(), |s| s.to_string_lossy().into_owned());

    let machines = timetables(grid, fleet, trips, plan);
    let title = format!("{stem}: sitefleet machine plan");
    let mut written =
        timetable::write_timetables(out, &machines, grid.cell_size, project_start, &title)?;
    let ifc_out = out.join(format!("{stem}.sitefleet.ifc"));
    let facts = PlanFacts {
        cell_size_m: grid.cell_size,
        machines_planned: plan.machines.len() as u32,
        machines_held_back: plan.held_back.len() as u32,
        sum_of_costs: plan.sum_of_costs as f64 / f64::from(grid.cost_scale),
        makespan_steps: plan.makespan as u32,
        solver: plan.solver.clone(),
        optimal: plan.optimal,
        planning_seconds: plan.planning_s,
    };
    let schedule = schedule(model, grid, fleet, trips, &machines, facts, project_start);
    write_back(&ifc_out, &target_model(model)?, &schedule)?;
    written.push(ifc_out);

    let bcf_path = out.join("suggestions.bcfzip");
    let conflicts = conflicts(plan, advice);
    let document = summary_document(model, grid, plan, stats, &conflicts, advice)?;
    bcf::write_bcf(&bcf_path, &document, version)?;
    // The summary topic comes first, then one topic per suggestion.
    let guids = bcf::topic_guids(&document);
    written.push(bcf_path);

    let data = report_data(
        &stem,
        grid,
        &machines,
        plan,
        &conflicts,
        project_start,
        advice.map(|a| (a, guids.get(1..).unwrap_or(&[]))),
    );
    let report_path = out.join("report.html");
    report::write_report(&report_path, &data)?;
    written.push(report_path);
    Ok(written)
}

/// The conflicts the report's heat map and troublemakers chart, its KPIs and the BCF summary
/// quote, and the search they were counted in.
#[derive(Clone, Debug, PartialEq)]
pub struct ConflictSource {
    /// Among the initial, independently planned paths.
    pub initial: PhaseConflictCounts,
    /// Split on while resolving them.
    pub resolving: PhaseConflictCounts,
    /// Which search counted them, as a sentence.
    pub source: String,
}

/// The advisor's baseline search when there is advice: its hotspots are the ones the
/// suggestions name, and the real-time planner's anytime search records no conflict counts.
/// Without advice, the plan's own search (plan.json's `stats`).
pub fn conflicts(plan: &PlanFile, advice: Option<&AdviceFile>) -> ConflictSource {
    match advice {
        Some(a) => ConflictSource {
            initial: a.conflicts.initial.counts(),
            resolving: a.conflicts.resolving.counts(),
            source: format!(
                "Counted by the advisor's search of the current layout ({}).",
                a.mode
            ),
        },
        None => {
            let stats = plan.stats.clone().unwrap_or_default();
            ConflictSource {
                initial: stats.initial,
                resolving: stats.resolving,
                source: "Counted by the planner's search.".into(),
            }
        }
    }
}

/// The sum of costs in grid units, as the outputs print it.
fn cost_text(plan: &PlanFile) -> String {
    format!(
        "{:.1}",
        plan.sum_of_costs as f64 / f64::from(plan.cost_scale)
    )
}
/// One timetable per machine: its cells, their centres and its step time.
fn timetables(
    grid: &SiteGrid,
    fleet: &Fleet,
    trips: &[site::Trip],
    plan: &PlanFile,
) -> Vec<MachineTimetable> {
    trips
        .iter()
        .zip(&plan.machines)
        .map(|(trip, planned)| {
            let machine = &fleet.machines[trip.machine];
            let cells = planned.cells.clone();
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
                cost: planned.cost as f64 / f64::from(grid.cost_scale),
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
fn target_model(model: &Model) -> Result<TargetModel<'_>, PipelineError> {
    let project = model
        .entities_of_type("IfcProject")
        .first()
        .copied()
        .ok_or_else(|| PipelineError::invalid(model.path(), "the model has no IfcProject"))?;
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

/// One BCF topic per suggestion: what and where in the title, why and the measured effect in
/// the description, the numbers as comments, the cells framed, the nearby elements selected
/// (the site's when none is near), the changed layout with the cells framed as snapshot.
fn suggestion_topics(grid: &SiteGrid, advice: &AdviceFile, fallback: &[String]) -> Vec<Topic> {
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
                Some(change) => {
                    site::render_png_highlighting(&change.to_change().apply(grid), &s.cells)
                }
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
                topic_type: if s.change.is_none() {
                    "Fleet change".into()
                } else {
                    "Layout change".into()
                },
                status: "Open".into(),
                priority: Some(if rank == 0 { "High" } else { "Normal" }.into()),
                labels: vec!["sitefleet".into(), "Advice".into(), s.kind.clone()],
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
    grid: &SiteGrid,
    plan: &PlanFile,
    stats: &PlanStats,
    conflicts: &ConflictSource,
    advice: Option<&AdviceFile>,
) -> Result<BcfDocument, PipelineError> {
    let model_path = model.path();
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
        return Err(PipelineError::invalid(
            model_path,
            "no logistic point or site has a GlobalId to attach the BCF topic to",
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
    let initial = conflicts.initial.total();
    let topic = Topic {
        title: format!(
            "Machine plan: {} machines, conflict-free",
            plan.machines.len()
        ),
        description: format!(
            "sitefleet planned {} machines on {} x {} cells of {} m: sum of costs {}, makespan {} steps, {} (lower bound {}), planned in {:.3} s. The machines' independent shortest paths had {} conflicts, all resolved in the plan.",
            plan.machines.len(),
            grid.width,
            grid.height,
            grid.cell_size,
            cost_text(plan),
            plan.makespan,
            if plan.optimal {
                "proven optimal"
            } else {
                "bounded suboptimal"
            },
            plan.lower_bound as f64 / f64::from(grid.cost_scale),
            plan.planning_s,
            initial
        ),
        topic_type: "Information".into(),
        status: "Open".into(),
        priority: Some("Normal".into()),
        labels: vec!["sitefleet".into(), "Logistics".into()],
        stage: None,
        comments: vec![format!(
            "CT nodes expanded {}, generated {}; low-level expansions {}",
            stats.nodes_expanded, stats.nodes_generated, stats.low_level_expansions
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
        created: plan
            .planned_at
            .as_deref()
            .and_then(|t| time::OffsetDateTime::parse(t, &Rfc3339).ok())
            .unwrap_or_else(time::OffsetDateTime::now_utc),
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
    plan: &PlanFile,
    conflicts: &ConflictSource,
    project_start: PrimitiveDateTime,
    // The advice and the BCF topic GUIDs of its suggestions, in the same order.
    advice: Option<(&AdviceFile, &[String])>,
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
            blocked_reason: layers
                .blocked
                .iter()
                .map(|b| b.map_or_else(String::new, |b| b.as_str().to_string()))
                .collect(),
            blocking_rules: format!(
                "An obstacle blocks a cell when its footprint covers at least {} % of it; a fence blocks every cell its line crosses or touches.",
                grid.obstacle_cover * 100.0
            ),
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
        conflicts: conflict_view(conflicts, machines),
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
            ("Solver".into(), plan.solver.clone()),
            ("Sum of costs".into(), cost_text(plan)),
            ("Makespan".into(), format!("{} steps", plan.makespan)),
            ("Planning time".into(), format!("{:.3} s", plan.planning_s)),
            (
                "Initial conflicts".into(),
                conflicts.initial.total().to_string(),
            ),
        ],
    }
}

/// The heat map and troublemaker counts: the root's conflicts as "initial", the ones the search
/// split on as "search". A target conflict (a machine driving through one parked at its goal)
/// is two machines in one cell, so it counts as a vertex conflict.
fn conflict_view(
    conflicts: &ConflictSource,
    machines: &[MachineTimetable],
) -> report::ConflictView {
    use crate::export::report::{CellConflicts, ConflictCounts, MachineConflicts};
    let mut cells: std::collections::BTreeMap<[u32; 2], ConflictCounts> = Default::default();
    // (initial, search) per machine, in fleet order.
    let mut per_machine = vec![(0u32, 0u32); machines.len()];
    let count = |n: u64| u32::try_from(n).unwrap_or(u32::MAX);
    for (tally, initial) in [(&conflicts.initial, true), (&conflicts.resolving, false)] {
        for c in &tally.cells {
            let here = cells.entry(c.cell).or_default();
            let (vertex, edge) = if initial {
                (&mut here.initial_vertex, &mut here.initial_edge)
            } else {
                (&mut here.search_vertex, &mut here.search_edge)
            };
            *vertex += count(c.vertex + c.target);
            *edge += count(c.edge);
        }
        for (agent, &n) in tally.machines.iter().enumerate() {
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
        source: conflicts.source.clone(),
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
    s: &SuggestionFile,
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
