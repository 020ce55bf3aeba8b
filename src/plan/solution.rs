//! [`Plan`] and [`Stats`]: what [`crate::plan::solve`] returns.

use std::collections::BTreeMap;

use super::Cell;

/// Conflicts counted by type, by cell and by agent.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct ConflictTally {
    /// Vertex conflicts (two agents in one cell at one time, neither at its goal for good).
    pub vertex: u64,
    /// Edge (swap) conflicts.
    pub edge: u64,
    /// Conflicts with an agent that sits at its goal for good.
    pub target: u64,
    /// Conflicts per cell (for an edge conflict, the cell the first agent enters).
    #[serde(serialize_with = "cells_as_list")]
    pub by_cell: BTreeMap<Cell, u64>,
    /// Conflicts per agent, in input order (each conflict counts for both agents).
    pub by_agent: Vec<u64>,
}

fn cells_as_list<S: serde::Serializer>(map: &BTreeMap<Cell, u64>, s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(map.len()))?;
    for (cell, count) in map {
        seq.serialize_element(&(cell.x, cell.y, count))?;
    }
    seq.end()
}

impl ConflictTally {
    /// Total conflicts.
    pub fn total(&self) -> u64 {
        self.vertex + self.edge + self.target
    }
}

/// What a search did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stats {
    /// CT nodes generated.
    pub nodes_generated: u64,
    /// CT nodes expanded.
    pub nodes_expanded: u64,
    /// Low-level searches run.
    pub low_level_calls: u64,
    /// States expanded by the low level.
    pub low_level_expansions: u64,
    /// Conflicts among the initial (root) paths.
    pub initial_conflicts: ConflictTally,
    /// The conflicts the search split on while resolving.
    pub resolved_conflicts: ConflictTally,
    /// Conflicts split on, by cardinality: cardinal, semi-cardinal, non-cardinal.
    pub split_by_cardinality: [u64; 3],
    /// Children adopted by bypass instead of splitting.
    pub bypasses: u64,
    /// MDDs built (cached per agent and constraint set).
    pub mdds_built: u64,
    /// 2-agent sub-searches run for WDG edge weights.
    pub wdg_subproblems: u64,
    /// Seconds planning the root's paths.
    pub root_s: f64,
    /// Seconds in the low level after the root.
    pub low_level_s: f64,
    /// Seconds classifying conflicts (MDDs).
    pub classify_s: f64,
    /// Seconds computing the high-level heuristic.
    pub heuristic_s: f64,
    /// Seconds in total.
    pub total_s: f64,
}

/// A conflict-free plan.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Plan {
    /// Each agent's path, in input order: `paths[i][t]` for `t = 0 ..= final arrival`.
    pub paths: Vec<Vec<Cell>>,
    /// Each agent's cost.
    pub costs: Vec<u64>,
    /// The sum of costs.
    pub soc: u64,
    /// The latest final arrival.
    pub makespan: usize,
    /// A proven lower bound on the optimal sum of costs (equal to `soc` when optimal).
    pub lower_bound: u64,
    /// True when `soc` is proven optimal.
    pub is_optimal: bool,
    /// What the search did.
    pub stats: Stats,
}
