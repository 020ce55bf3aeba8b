//! [`advise_site`] and [`advise_fleet`]: measure the baseline, propose changes, re-plan each
//! one and keep those that measurably help, ranked by [`Gain::score`].

use std::collections::BTreeSet;

use serde::Serialize;

use super::change::{Change, candidates, hotspot_groups};
use super::error::AdviseError;
use super::measure::{Gain, Measurement, Settings, measure};
use super::stats::ConflictStats;
use super::suggestion::{
    Element, Productivity, Suggestion, SuggestionKind, cell_text, cells_text, effect_text,
};
use crate::plan::{self, Agent, Instance, Options, Plan};
use crate::site::{Fleet, Role, SiteGrid, Trip};

/// Everything the advisor measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Advice {
    /// The solver options every measurement used (the budget included), to re-plan a
    /// suggestion exactly as it was measured.
    #[serde(skip)]
    pub options: Options,
    /// How every measurement planned, e.g. `optimal` or `bounded suboptimal (w = 1.5)`.
    pub mode: String,
    /// The budget of expanded CT nodes per measurement.
    pub max_expansions: u64,
    /// The current layout's numbers.
    pub baseline: Measurement,
    /// Where and between whom the baseline search met conflicts.
    pub conflicts: ConflictStats,
    /// The changes that measurably help, best first.
    pub suggestions: Vec<Suggestion>,
    /// Every change measured, in the order tried, with its score (`None`: unsolved or invalid).
    pub tried: Vec<Tried>,
}

/// One measured candidate, kept or not.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Tried {
    /// The candidate's id (as a suggestion's).
    pub id: String,
    /// Its title.
    pub title: String,
    /// Its score, `None` when it could not be planned within the budget or made the site invalid.
    pub score: Option<f64>,
}

/// One machine of the fleet as the advisor describes it.
struct MachineInfo {
    name: String,
    trip: String,
    elements: Vec<Element>,
    cells: Vec<[u32; 2]>,
}

/// Plans the baseline with the bounded options, falling back to bounded-suboptimal search when
/// the optimal search does not finish within the budget.
fn baseline(
    instance: &Instance,
    settings: &Settings,
) -> Result<(Options, String, Measurement, Plan), AdviseError> {
    let mut options = settings.bounded();
    let mut mode = match options.suboptimality {
        Some(w) => format!("bounded suboptimal (w = {w})"),
        None => "optimal".to_string(),
    };
    let (mut measured, mut plan) = measure(instance, &options)?;
    if plan.is_none() && options.suboptimality.is_none() {
        let w = settings.fallback_suboptimality;
        options = options.with_suboptimality(w);
        mode = format!(
            "bounded suboptimal (w = {w}): the optimal search needs more than {} CT nodes",
            settings.max_expansions
        );
        (measured, plan) = measure(instance, &options)?;
    }
    let plan = plan.ok_or(AdviseError::Unsolved {
        budget: settings.max_expansions,
        w: settings.fallback_suboptimality,
    })?;
    Ok((options, mode, measured, plan))
}

/// Advice for a site: layout changes around the conflict hotspots and the one machine whose
/// removal helps most, each re-planned with the same options and budget.
///
/// # Errors
/// [`AdviseError`] when the current layout itself cannot be planned.
pub fn advise_site(
    grid: &SiteGrid,
    fleet: &Fleet,
    trips: &[Trip],
    settings: &Settings,
) -> Result<Advice, AdviseError> {
    let instance = plan::site_instance(grid, fleet, trips)?;
    let (options, mode, before, plan) = baseline(&instance, settings)?;
    let machines: Vec<MachineInfo> = trips
        .iter()
        .map(|t| {
            let (from, to) = (&grid.points[t.from_point], &grid.points[t.to_point]);
            MachineInfo {
                name: fleet.machines[t.machine].id.clone(),
                trip: format!("{} → {}", from.name, to.name),
                elements: [from, to]
                    .iter()
                    .filter(|p| p.global_id.len() == 22)
                    .map(|p| Element {
                        global_id: p.global_id.clone(),
                        class: p.role.as_str().into(),
                        name: p.name.clone(),
                    })
                    .collect(),
                cells: vec![t.start, t.goal],
            }
        })
        .collect();
    let names: Vec<String> = machines.iter().map(|m| m.name.clone()).collect();
    let conflicts = ConflictStats::new(&plan.stats, &names);
    let scale = f64::from(grid.cost_scale);
    let kept = before.soc.unwrap_or(0);

    let mut suggestions = Vec::new();
    let mut tried = Vec::new();
    let mut seen: BTreeSet<String> = BTreeSet::new();
    let groups = hotspot_groups(
        &conflicts.hotspots(),
        settings.max_hotspots,
        settings.max_cells,
    );
    for (group, heat) in &groups {
        for candidate in candidates(grid, group, *heat, settings.max_cells) {
            let kind = SuggestionKind::of(&candidate.change);
            let cells = candidate.change.cells();
            let id = layout_id(kind, &candidate.change);
            if !seen.insert(id.clone()) {
                continue;
            }
            let title = layout_title(grid, &candidate.change);
            let changed = candidate.change.apply(grid);
            let after = fleet
                .resolve(&changed)
                .ok()
                .and_then(|t| plan::site_instance(&changed, fleet, &t).ok())
                .and_then(|i| measure(&i, &options).ok())
                .map(|(m, _)| m);
            let gain = after.as_ref().and_then(|a| Gain::between(&before, a, kept));
            tried.push(Tried {
                id: id.clone(),
                title: title.clone(),
                score: gain.map(|g| g.score),
            });
            let (Some(after), Some(gain)) = (after, gain) else {
                continue;
            };
            if gain.score < settings.min_gain {
                continue;
            }
            let sentence = format!(
                "{title}: {}; {}",
                candidate.why,
                effect_text(&before, &after, kept, scale)
            );
            suggestions.push(Suggestion {
                id,
                kind,
                title,
                sentence,
                why: candidate.why,
                elements: elements_near(grid, &cells),
                cells,
                hotspot: candidate.hotspot,
                hotspot_conflicts: candidate.hotspot_conflicts,
                change: Some(candidate.change),
                remove_machine: None,
                productivity: None,
                before: before.clone(),
                after,
                gain,
                kept_cost_before: kept,
            });
        }
    }
    let fleet_suggestion = removal(
        &instance, &options, &before, &plan, &conflicts, &machines, settings, scale, &mut tried,
    );
    suggestions.extend(fleet_suggestion);
    rank(&mut suggestions);
    Ok(Advice {
        options,
        mode,
        max_expansions: settings.max_expansions,
        baseline: before,
        conflicts,
        suggestions,
        tried,
    })
}

/// Advice for a bare planning problem (no site layout to change): the conflict statistics and
/// the one machine whose removal helps most.
///
/// # Errors
/// [`AdviseError`] when the instance itself cannot be planned.
pub fn advise_fleet(instance: &Instance, settings: &Settings) -> Result<Advice, AdviseError> {
    let (options, mode, before, plan) = baseline(instance, settings)?;
    let machines: Vec<MachineInfo> = instance
        .agents()
        .iter()
        .map(|a| MachineInfo {
            name: a.name.clone(),
            trip: format!("{} → {}", a.start, a.goal),
            elements: Vec::new(),
            cells: vec![[a.start.x, a.start.y], [a.goal.x, a.goal.y]],
        })
        .collect();
    let names: Vec<String> = machines.iter().map(|m| m.name.clone()).collect();
    let conflicts = ConflictStats::new(&plan.stats, &names);
    let mut tried = Vec::new();
    let mut suggestions: Vec<Suggestion> = removal(
        instance, &options, &before, &plan, &conflicts, &machines, settings, 1.0, &mut tried,
    )
    .into_iter()
    .collect();
    rank(&mut suggestions);
    Ok(Advice {
        options,
        mode,
        max_expansions: settings.max_expansions,
        baseline: before,
        conflicts,
        suggestions,
        tried,
    })
}

/// Best first by score; ties by id, so the order never depends on anything else.
fn rank(suggestions: &mut [Suggestion]) {
    suggestions.sort_by(|a, b| b.gain.score.total_cmp(&a.gain.score).then(a.id.cmp(&b.id)));
}

/// The most conflicted machines, each re-planned without it; the best removal that
/// measurably helps, if any.
#[allow(clippy::too_many_arguments)]
fn removal(
    instance: &Instance,
    options: &Options,
    before: &Measurement,
    plan: &Plan,
    conflicts: &ConflictStats,
    machines: &[MachineInfo],
    settings: &Settings,
    scale: f64,
    tried: &mut Vec<Tried>,
) -> Option<Suggestion> {
    if instance.n_agents() < 2 {
        return None;
    }
    let per = conflicts.per_machine();
    let mut order: Vec<usize> = (0..per.len()).filter(|&k| per[k] > 0).collect();
    order.sort_by(|&a, &b| per[b].cmp(&per[a]).then(a.cmp(&b)));
    order.truncate(settings.max_machines);
    let mut best: Option<Suggestion> = None;
    for k in order {
        let m = &machines[k];
        let id = format!("{}-{}", SuggestionKind::RemoveMachine.as_str(), m.name);
        let title = format!(
            "Take machine {} off the shared schedule: most conflicted machine",
            m.name
        );
        let agents: Vec<Agent> = instance
            .agents()
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != k)
            .map(|(_, a)| a.clone())
            .collect();
        let after = Instance::new(instance.grid().clone(), agents)
            .ok()
            .and_then(|i| measure(&i, options).ok())
            .map(|(m, _)| m);
        let kept = plan.soc - plan.costs[k];
        let gain = after.as_ref().and_then(|a| Gain::between(before, a, kept));
        tried.push(Tried {
            id: id.clone(),
            title: title.clone(),
            score: gain.map(|g| g.score),
        });
        let (Some(after), Some(gain)) = (after, gain) else {
            continue;
        };
        if gain.score < settings.min_gain
            || best.as_ref().is_some_and(|b| b.gain.score >= gain.score)
        {
            continue;
        }
        let why = format!(
            "{} took part in {} conflicts, the most of any machine; without it {} of {} machines are served ({} no longer done)",
            m.name,
            per[k],
            machines.len() - 1,
            machines.len(),
            m.trip
        );
        best = Some(Suggestion {
            sentence: format!(
                "{title}: {why}; {}",
                effect_text(before, &after, kept, scale)
            ),
            id,
            kind: SuggestionKind::RemoveMachine,
            title,
            why,
            cells: m.cells.clone(),
            hotspot: Vec::new(),
            hotspot_conflicts: per[k],
            elements: m.elements.clone(),
            change: None,
            remove_machine: Some(k),
            productivity: Some(Productivity {
                machine: m.name.clone(),
                trip: m.trip.clone(),
                machines_before: machines.len(),
                machines_after: machines.len() - 1,
                trip_cost: plan.costs[k] as f64 / scale,
            }),
            before: before.clone(),
            after,
            gain,
            kept_cost_before: kept,
        });
    }
    best
}

/// A stable id: the kind and the first cell, or the point and its new access cell.
fn layout_id(kind: SuggestionKind, change: &Change) -> String {
    match change {
        Change::MoveAccess { point, to, .. } => {
            format!("{}-{point}-{}-{}", kind.as_str(), to[0], to[1])
        }
        _ => {
            let cells = change.cells();
            let first = cells.first().copied().unwrap_or([0, 0]);
            format!(
                "{}-{}-{}-{}",
                kind.as_str(),
                first[0],
                first[1],
                cells.len()
            )
        }
    }
}

/// What to do and where, in the coordinator's words.
fn layout_title(grid: &SiteGrid, change: &Change) -> String {
    match change {
        Change::ImproveGround { edits } => format!(
            "Improve ground at cells {}: conflict hotspot",
            cells_text(&edits.iter().map(|e| e.cell).collect::<Vec<_>>())
        ),
        Change::OpenObstacle { edits, products } => {
            let names: BTreeSet<&str> = grid
                .mapping
                .iter()
                .filter(|m| products.contains(&m.global_id))
                .map(|m| {
                    if m.name.is_empty() {
                        m.class.as_str()
                    } else {
                        m.name.as_str()
                    }
                })
                .collect();
            format!(
                "Move {} off cells {}: conflict hotspot",
                names.into_iter().collect::<Vec<_>>().join(", "),
                cells_text(&edits.iter().map(|e| e.cell).collect::<Vec<_>>())
            )
        }
        Change::MoveAccess { point, from, to } => format!(
            "Move the access of '{}' from {} to {}: conflict hotspot",
            grid.points.get(*point).map_or("?", |p| p.name.as_str()),
            cell_text(*from),
            cell_text(*to)
        ),
    }
}

/// The products covering `cells`, else those nearest them, else the site itself.
fn elements_near(grid: &SiteGrid, cells: &[[u32; 2]]) -> Vec<Element> {
    let relevant: Vec<_> = grid
        .mapping
        .iter()
        .filter(|m| m.global_id.len() == 22)
        .filter(|m| {
            m.role
                .is_some_and(|r| !matches!(r, Role::Terrain | Role::Ignore))
        })
        .collect();
    let element = |m: &crate::site::MappingRecord| Element {
        global_id: m.global_id.clone(),
        class: m.class.clone(),
        name: m.name.clone(),
    };
    let distance = |m: &crate::site::MappingRecord| {
        m.cells
            .iter()
            .flat_map(|a| {
                cells
                    .iter()
                    .map(move |b| a[0].abs_diff(b[0]) + a[1].abs_diff(b[1]))
            })
            .min()
    };
    let mut near: Vec<(u32, usize)> = relevant
        .iter()
        .enumerate()
        .filter_map(|(k, m)| distance(m).map(|d| (d, k)))
        .collect();
    near.sort_unstable();
    let Some(&(closest, _)) = near.first() else {
        return grid
            .mapping
            .iter()
            .filter(|m| m.class == "IfcSite" && m.global_id.len() == 22)
            .map(element)
            .collect();
    };
    // Every product covering the cells; else the (up to three) nearest ones.
    let mut out: Vec<Element> = near
        .iter()
        .take_while(|(d, _)| *d == closest)
        .take(if closest == 0 { usize::MAX } else { 3 })
        .map(|&(_, k)| element(relevant[k]))
        .collect();
    let mut ids = BTreeSet::new();
    out.retain(|e| ids.insert(e.global_id.clone()));
    out
}
