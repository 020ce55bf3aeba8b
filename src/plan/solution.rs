//! [`Plan`] and [`Stats`]: what [`crate::plan::solve`] returns.

use std::collections::BTreeMap;

use super::Cell;

/// Conflicts counted by type, by cell, by agent and by pair of agents.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct ConflictTally {
    /// Vertex conflicts (two agents in one cell at one time, neither at its goal for good).
    pub vertex: u64,
    /// Edge (swap) conflicts.
    pub edge: u64,
    /// Conflicts with an agent that sits at its goal for good.
    pub target: u64,
    /// Conflicts per cell, split by type (for an edge conflict, the cell the first agent enters;
    /// for a target conflict, the goal cell). Serialised as a list of `{x, y, vertex, edge, target}`.
    #[serde(serialize_with = "cells_as_list")]
    pub by_cell: BTreeMap<Cell, CellConflicts>,
    /// Conflicts per agent, in input order (each conflict counts for both agents).
    pub by_agent: Vec<u64>,
    /// Conflicts per pair of agents `(a, b)` with `a < b`, in input order. Serialised as a list
    /// of `[a, b, count]`.
    #[serde(serialize_with = "pairs_as_list")]
    pub by_pair: BTreeMap<(usize, usize), u64>,
}

/// The conflicts met in one cell, by type.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct CellConflicts {
    /// Vertex conflicts.
    pub vertex: u64,
    /// Edge (swap) conflicts.
    pub edge: u64,
    /// Conflicts with an agent sitting at its goal.
    pub target: u64,
}

impl CellConflicts {
    /// All conflicts in the cell.
    pub fn total(&self) -> u64 {
        self.vertex + self.edge + self.target
    }
}

fn cells_as_list<S: serde::Serializer>(
    map: &BTreeMap<Cell, CellConflicts>,
    s: S,
) -> Result<S::Ok, S::Error> {
    #[derive(serde::Serialize)]
    struct Row {
        x: u32,
        y: u32,
        vertex: u64,
        edge: u64,
        target: u64,
    }
    s.collect_seq(map.iter().map(|(cell, c)| Row {
        x: cell.x,
        y: cell.y,
        vertex: c.vertex,
        edge: c.edge,
        target: c.target,
    }))
}

fn pairs_as_list<S: serde::Serializer>(
    map: &BTreeMap<(usize, usize), u64>,
    s: S,
) -> Result<S::Ok, S::Error> {
    s.collect_seq(map.iter().map(|(&(a, b), &n)| (a, b, n)))
}

impl ConflictTally {
    /// Total conflicts.
    pub fn total(&self) -> u64 {
        self.vertex + self.edge + self.target
    }

    /// Adds `other`'s counts (of the same agents) to these.
    fn add(&mut self, other: &ConflictTally) {
        self.vertex += other.vertex;
        self.edge += other.edge;
        self.target += other.target;
        for (cell, c) in &other.by_cell {
            let here = self.by_cell.entry(*cell).or_default();
            here.vertex += c.vertex;
            here.edge += c.edge;
            here.target += c.target;
        }
        if self.by_agent.len() < other.by_agent.len() {
            self.by_agent.resize(other.by_agent.len(), 0);
        }
        for (mine, theirs) in self.by_agent.iter_mut().zip(&other.by_agent) {
            *mine += theirs;
        }
        for (pair, n) in &other.by_pair {
            *self.by_pair.entry(*pair).or_default() += n;
        }
    }
}

/// What a search did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stats {
    /// CT nodes generated.
    pub nodes_generated: u64,
    /// CT nodes expanded.
    pub nodes_expanded: u64,
    /// Low-level searches run, the WDG pair sub-searches' included.
    pub low_level_calls: u64,
    /// States expanded by the low level, the WDG pair sub-searches' included.
    pub low_level_expansions: u64,
    /// Conflicts among the initial (root) paths.
    pub initial_conflicts: ConflictTally,
    /// The conflicts the search split on while resolving.
    pub resolved_conflicts: ConflictTally,
    /// Conflicts split on, by cardinality: cardinal, semi-cardinal, non-cardinal.
    pub split_by_cardinality: [u64; 3],
    /// Children adopted by bypass instead of splitting.
    pub bypasses: u64,
    /// Conflicts split as rectangles (barrier constraints).
    pub rectangle_splits: u64,
    /// Conflicts split as corridors (range constraints on the corridor's ends).
    pub corridor_splits: u64,
    /// Barriers a target split gave agents beside the conflict's own: every other agent that
    /// enters the sitter's goal at the conflict's time or later is kept out in the child where
    /// the sitter arrives by then.
    pub target_barriers: u64,
    /// MDDs built (cached per agent and constraint set).
    pub mdds_built: u64,
    /// 2-agent sub-searches run for WDG edge weights.
    pub wdg_subproblems: u64,
    /// 3-agent sub-searches run for WDG's triples.
    pub wdg_triples: u64,
    /// Sub-searches run for the conflict graph's small components (WDG with components).
    pub wdg_components: u64,
    /// Pairs whose MDDs were searched together for a conflict-free pair of optimal paths.
    pub dependency_checks: u64,
    /// Conflicts split as dependent pairs (each child makes one of the two arrive later).
    pub dependency_splits: u64,
    /// Independence detection: groups merged (and the merged group solved), groups replanned
    /// at the same cost clear of another's paths instead, and the most agents one group held
    /// (0 when it did not run).
    pub groups_merged: u64,
    /// See `groups_merged`.
    pub groups_cleared: u64,
    /// Merged groups, or in focal mode a whole instance of up to four agents, solved by
    /// joint-state search ([`crate::plan::Options::joint_search`]).
    pub groups_joint: u64,
    /// See `groups_merged`.
    pub largest_group: usize,
    /// Seconds planning the root's paths.
    pub root_s: f64,
    /// Seconds in the low level after the root. The phases' times do not overlap: the low level
    /// of the WDG pair sub-searches counts in `heuristic_s`.
    pub low_level_s: f64,
    /// Seconds classifying conflicts (MDDs).
    pub classify_s: f64,
    /// Seconds computing the high-level heuristic, WDG's pair sub-searches included.
    pub heuristic_s: f64,
    /// The sum of costs of the last incumbent CBS was given (see
    /// [`crate::plan::Options::incumbent_after`]).
    pub incumbent_soc: Option<u64>,
    /// Seconds finding and improving incumbents.
    pub incumbent_s: f64,
    /// Seconds improving the returned plan by LNS ([`crate::plan::Options::polish_iterations`]).
    pub polish_s: f64,
    /// Focal mode: CT nodes expanded by the optimal search that raises the lower bound while
    /// an incumbent waits for its proof (not counted in `nodes_expanded`).
    pub bound_nodes: u64,
    /// Seconds in that search.
    pub bound_s: f64,
    /// Seconds in total.
    pub total_s: f64,
}

impl Stats {
    /// Adds what another search of some of the same agents did (independence detection's group
    /// searches): counts and seconds add up, the conflicts it resolved join these. Its initial
    /// conflicts and its incumbent do not: they are its own, not the fleet's.
    pub(crate) fn absorb(&mut self, other: &Stats) {
        self.nodes_generated += other.nodes_generated;
        self.nodes_expanded += other.nodes_expanded;
        self.low_level_calls += other.low_level_calls;
        self.low_level_expansions += other.low_level_expansions;
        self.resolved_conflicts.add(&other.resolved_conflicts);
        for (mine, theirs) in self
            .split_by_cardinality
            .iter_mut()
            .zip(other.split_by_cardinality)
        {
            *mine += theirs;
        }
        self.bypasses += other.bypasses;
        self.rectangle_splits += other.rectangle_splits;
        self.corridor_splits += other.corridor_splits;
        self.target_barriers += other.target_barriers;
        self.mdds_built += other.mdds_built;
        self.wdg_subproblems += other.wdg_subproblems;
        self.wdg_triples += other.wdg_triples;
        self.wdg_components += other.wdg_components;
        self.dependency_checks += other.dependency_checks;
        self.dependency_splits += other.dependency_splits;
        self.groups_merged += other.groups_merged;
        self.groups_cleared += other.groups_cleared;
        self.groups_joint += other.groups_joint;
        self.largest_group = self.largest_group.max(other.largest_group);
        self.root_s += other.root_s;
        self.low_level_s += other.low_level_s;
        self.classify_s += other.classify_s;
        self.heuristic_s += other.heuristic_s;
        self.incumbent_s += other.incumbent_s;
        self.polish_s += other.polish_s;
        self.bound_nodes += other.bound_nodes;
        self.bound_s += other.bound_s;
        self.total_s += other.total_s;
    }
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
