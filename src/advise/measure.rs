//! Measuring a planning problem: one bounded, deterministic search and the numbers it yields.
//!
//! [`Settings`] fix the solver (the run's options) and a budget of expanded CT nodes, so that
//! every candidate is re-planned the same way and the advice stays bounded on big fleets. The
//! deterministic measures ([`Measurement::nodes_expanded`], low-level expansions, fleet cost,
//! conflicts) decide; the wall time is reported beside them but never ranks anything.

use std::time::Instant;

use serde::Serialize;

use crate::plan::{self, Halt, Instance, Options, Plan, PlanError};

/// How the advisor plans and what counts as a measurable gain.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// The solver options of the run (their `halt` is replaced by the budget below).
    pub options: Options,
    /// Expanded CT nodes each search may use; a search that needs more counts as unsolved.
    pub max_expansions: u64,
    /// The suboptimality used for every measurement when the optimal baseline does not finish
    /// within the budget (the run's fallback, 1.5).
    pub fallback_suboptimality: f64,
    /// Conflict hotspots (groups of adjacent hot cells) turned into candidate changes.
    pub max_hotspots: usize,
    /// Cells one layout change may touch (the paper changed 4).
    pub max_cells: usize,
    /// Machines tried for removal, the most conflicted first.
    pub max_machines: usize,
    /// The least [`Gain::score`] a change needs to be suggested (0.02: two percent).
    pub min_gain: f64,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            options: Options::default(),
            max_expansions: 300,
            fallback_suboptimality: 1.5,
            max_hotspots: 6,
            max_cells: 4,
            max_machines: 3,
            min_gain: 0.02,
        }
    }
}

impl Settings {
    /// The options every measurement uses: the run's, bounded by the budget and no clock.
    pub(crate) fn bounded(&self) -> Options {
        self.options.clone().with_halt(Halt {
            deadline: None,
            max_expansions: Some(self.max_expansions),
        })
    }
}

/// The numbers of one bounded search.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Measurement {
    /// Whether the search found a plan within the budget.
    pub solved: bool,
    /// Machines planned.
    pub machines: usize,
    /// CT nodes expanded (the budget when unsolved).
    pub nodes_expanded: u64,
    /// States expanded by the low level (`None` when unsolved: the search reports no statistics).
    pub low_level_expansions: Option<u64>,
    /// Sum of costs in planner units (`cost × cost_scale`), `None` when unsolved.
    pub soc: Option<u64>,
    /// Each machine's cost in planner units, empty when unsolved.
    #[serde(skip)]
    pub costs: Vec<u64>,
    /// Conflicts among the initial paths, `None` when unsolved.
    pub initial_conflicts: Option<u64>,
    /// Conflicts split on while resolving, `None` when unsolved.
    pub resolved_conflicts: Option<u64>,
    /// Wall-clock seconds of the search: reported, never compared.
    pub planning_s: f64,
}

/// Plans `instance` as `options` say and measures the search.
///
/// # Errors
/// Whatever [`plan::solve`] reports except [`PlanError::Halted`], which is an unsolved
/// measurement.
pub fn measure(
    instance: &Instance,
    options: &Options,
) -> Result<(Measurement, Option<Plan>), PlanError> {
    let started = Instant::now();
    let result = plan::solve(instance, options);
    let planning_s = started.elapsed().as_secs_f64();
    match result {
        Ok(plan) => Ok((
            Measurement {
                solved: true,
                machines: instance.n_agents(),
                nodes_expanded: plan.stats.nodes_expanded,
                low_level_expansions: Some(plan.stats.low_level_expansions),
                soc: Some(plan.soc),
                costs: plan.costs.clone(),
                initial_conflicts: Some(plan.stats.initial_conflicts.total()),
                resolved_conflicts: Some(plan.stats.resolved_conflicts.total()),
                planning_s,
            },
            Some(plan),
        )),
        Err(PlanError::Halted { .. }) => Ok((
            Measurement {
                solved: false,
                machines: instance.n_agents(),
                nodes_expanded: options.halt.max_expansions.unwrap_or(0),
                low_level_expansions: None,
                soc: None,
                costs: Vec::new(),
                initial_conflicts: None,
                resolved_conflicts: None,
                planning_s,
            },
            None,
        )),
        Err(other) => Err(other),
    }
}

/// What a change bought, as relative drops (0.25: a quarter less; negative: worse).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Gain {
    /// Drop in CT nodes expanded (an unsolved baseline counts its whole budget).
    pub nodes: f64,
    /// Drop in low-level expansions (0 when the baseline is unsolved).
    pub low_level: f64,
    /// Drop in the fleet cost of the machines both plans serve (0 when the baseline is unsolved).
    pub fleet_cost: f64,
    /// Drop in initial conflicts (0 when the baseline is unsolved).
    pub conflicts: f64,
    /// The ranking score: `nodes + low_level + fleet_cost` (conflicts inform, the search effort
    /// and the cost decide).
    pub score: f64,
}

/// The relative drop from `before` to `after`; 0 when both are 0.
fn drop(before: u64, after: u64) -> f64 {
    if before == 0 {
        if after == 0 { 0.0 } else { -1.0 }
    } else {
        (before as f64 - after as f64) / before as f64
    }
}

impl Gain {
    /// The gain from `before` to `after`; `kept_cost_before` is the baseline's cost of the
    /// machines `after` plans (the whole SOC unless machines were removed). `None` when `after`
    /// is unsolved.
    pub fn between(
        before: &Measurement,
        after: &Measurement,
        kept_cost_before: u64,
    ) -> Option<Gain> {
        if !after.solved {
            return None;
        }
        let nodes = drop(before.nodes_expanded, after.nodes_expanded);
        let (low_level, fleet_cost, conflicts) = match (
            before.low_level_expansions,
            after.low_level_expansions,
            after.soc,
        ) {
            (Some(b), Some(a), Some(soc)) if before.solved => (
                drop(b, a),
                drop(kept_cost_before, soc),
                drop(
                    before.initial_conflicts.unwrap_or(0),
                    after.initial_conflicts.unwrap_or(0),
                ),
            ),
            _ => (0.0, 0.0, 0.0),
        };
        // Solving what the baseline could not within the budget is worth a full point.
        let solved_bonus = if before.solved { 0.0 } else { 1.0 };
        Some(Gain {
            nodes,
            low_level,
            fleet_cost,
            conflicts,
            score: nodes + low_level + fleet_cost + solved_bonus,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Agent, Cell, Grid};

    fn m(solved: bool, nodes: u64, ll: u64, soc: u64) -> Measurement {
        Measurement {
            solved,
            machines: 2,
            nodes_expanded: nodes,
            low_level_expansions: solved.then_some(ll),
            soc: solved.then_some(soc),
            costs: Vec::new(),
            initial_conflicts: solved.then_some(3),
            resolved_conflicts: solved.then_some(1),
            planning_s: 0.0,
        }
    }

    #[test]
    fn gains_are_relative_drops_and_unsolved_changes_gain_nothing() {
        let g = Gain::between(&m(true, 10, 100, 200), &m(true, 5, 50, 190), 200).unwrap();
        assert_eq!((g.nodes, g.low_level), (0.5, 0.5));
        assert!((g.fleet_cost - 0.05).abs() < 1e-12);
        assert!((g.score - 1.05).abs() < 1e-12);
        assert_eq!(
            Gain::between(&m(true, 10, 1, 1), &m(false, 300, 0, 0), 1),
            None
        );
        let solved_now = Gain::between(&m(false, 300, 0, 0), &m(true, 30, 9, 9), 0).unwrap();
        assert!((solved_now.score - 1.9).abs() < 1e-12, "{solved_now:?}");
        assert_eq!(drop(0, 0), 0.0);
    }

    #[test]
    fn a_budget_of_zero_nodes_is_an_unsolved_measurement() {
        let grid = Grid::from_ascii("#.#\n...\n#.#").unwrap();
        let agents = vec![
            Agent::new("a", Cell::new(0, 1), Cell::new(2, 1)),
            Agent::new("b", Cell::new(2, 1), Cell::new(0, 1)),
        ];
        let instance = Instance::new(grid, agents).unwrap();
        let settings = Settings {
            max_expansions: 0,
            ..Settings::default()
        };
        let (measured, plan) = measure(&instance, &settings.bounded()).unwrap();
        assert!(!measured.solved && plan.is_none());
        let settings = Settings::default();
        let (measured, plan) = measure(&instance, &settings.bounded()).unwrap();
        assert!(measured.solved);
        assert_eq!(measured.soc, plan.map(|p| p.soc));
    }
}
