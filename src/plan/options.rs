//! [`Options`]: how [`crate::plan::solve`] searches, one switch per technique, and [`Halt`].

use std::time::{Duration, Instant};

/// The admissible high-level heuristic of CBS.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum HighLevelHeuristic {
    /// No heuristic: best-first on the sum of costs (plain CBS).
    Zero,
    /// CG: a minimum vertex cover of the graph of cardinal conflicts (Felner et al. 2018).
    Cg,
    /// WDG: a minimum edge-weighted vertex cover of the graph of conflicting pairs, weighted by
    /// the exact extra cost of each pair, found by a small 2-agent CBS (Li et al. 2019).
    Wdg,
    /// WDG that also weighs triples of agents (each agent with two of its neighbours in the
    /// weighted graph) by a 3-agent CBS, and covers pairs and triples together. Optimal mode
    /// with more than three agents, in the search over the whole fleet; otherwise WDG
    /// (independence detection's group searches weigh pairs only, and so does the fleet's search
    /// after them where the fleet is no larger than a group).
    WdgTriples,
    /// WDG with triples that also weighs each small connected component of the conflict graph
    /// (3 to 10 agents, fewer than the search's) by a CBS of its agents alone, and takes the
    /// larger of that and the component's cover: the agents of a component may pay more
    /// together than any of their pairs and triples shows. Where triples apply, on uniform grids;
    /// otherwise as `WdgTriples`.
    WdgComponents,
}

impl HighLevelHeuristic {
    /// The heuristic of independence detection's group searches: WDG without triples. On
    /// room-64-64-8 random-1 K=50, which the groups solve, the triples saved 3 % of the CT nodes
    /// and took 2.5 times as long (12.2 s against 4.6 s, side by side). The fleet's search,
    /// whose bound is what a halted run reports, keeps them where the fleet has more agents than
    /// a group may.
    pub(crate) fn for_groups(self) -> HighLevelHeuristic {
        match self {
            HighLevelHeuristic::WdgTriples | HighLevelHeuristic::WdgComponents => {
                HighLevelHeuristic::Wdg
            }
            other => other,
        }
    }

    /// Whether triples of agents are weighed too (optimal mode with more than three agents).
    pub(crate) fn weighs_triples(self) -> bool {
        matches!(
            self,
            HighLevelHeuristic::WdgTriples | HighLevelHeuristic::WdgComponents
        )
    }

    /// Whether conflicting pairs are weighed by 2-agent sub-searches (WDG, with or without
    /// triples).
    pub fn weighs_pairs(self) -> bool {
        matches!(
            self,
            HighLevelHeuristic::Wdg
                | HighLevelHeuristic::WdgTriples
                | HighLevelHeuristic::WdgComponents
        )
    }
}

/// How the root of CBS finds each agent's first, unconstrained path.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum InitialPaths {
    /// Space-time A* guided by the agent's exact distance table (the low level, with
    /// conflict-avoidance tie-breaking).
    Table,
    /// The paper's bidirectional A* on the grid, guided by the Manhattan distance: no table
    /// needed, no conflict-avoidance tie-breaking.
    Bidirectional,
}

/// When a search gives up: a deadline, a budget of expanded CT nodes, or both.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Halt {
    /// Stop at this instant.
    pub deadline: Option<Instant>,
    /// Stop after this many expanded CT nodes.
    pub max_expansions: Option<u64>,
}

impl Halt {
    /// Never halts.
    pub fn never() -> Halt {
        Halt::default()
    }

    /// Halts `limit` after now.
    pub fn after(limit: Duration) -> Halt {
        Halt {
            deadline: Instant::now().checked_add(limit),
            max_expansions: None,
        }
    }

    /// Why the search must stop after `expanded` CT nodes, if it must.
    pub(crate) fn reached(&self, expanded: u64) -> Option<HaltReason> {
        if self.max_expansions.is_some_and(|m| expanded >= m) {
            Some(HaltReason::Expansions)
        } else if self.deadline.is_some_and(|d| Instant::now() >= d) {
            Some(HaltReason::Deadline)
        } else {
            None
        }
    }
}

/// Why a search stopped before it had a plan it could return.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum HaltReason {
    /// The time limit ([`Halt::deadline`]) passed.
    Deadline,
    /// The budget of CT nodes ([`Halt::max_expansions`]) was spent.
    Expansions,
    /// The constraint tree outgrew [`Options::memory_limit`].
    Memory,
    /// A search that cannot prove infeasibility ran out of options (machines held at their
    /// starts make the real-time planner incomplete).
    Incomplete,
}

impl std::fmt::Display for HaltReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            HaltReason::Deadline => "the time limit passed",
            HaltReason::Expansions => "the budget of CT nodes was spent",
            HaltReason::Memory => "the constraint tree reached the memory limit",
            HaltReason::Incomplete => "the incomplete search ran out of options",
        })
    }
}

/// How [`crate::plan::solve`] searches. `Options::default()`: optimal, every improvement on.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// `None`: optimal. `Some(w)` with `w ≥ 1`: focal search at both levels (ECBS), sum of costs
    /// ≤ w × the reported lower bound.
    pub suboptimality: Option<f64>,
    /// When to give up.
    pub halt: Halt,
    /// The high-level heuristic (optimal mode only; the focal mode orders by conflicts).
    pub heuristic: HighLevelHeuristic,
    /// Split cardinal conflicts first, then semi-cardinal ones, found with MDDs (Boyarski 2015).
    /// Off, the splits ignore the classes even where the heuristic finds them.
    pub prioritize_conflicts: bool,
    /// Adopt a child's path when it costs no more and has fewer conflicts (Boyarski 2015).
    pub bypass: bool,
    /// Split conflicts with an agent at its goal by its arrival time (Li et al. 2019).
    pub target_reasoning: bool,
    /// Break low-level ties by fewer conflicts with the other agents' paths.
    pub conflict_avoidance: bool,
    /// Split rectangle conflicts with barrier constraints (Li et al. 2019, RM-CBS).
    pub rectangle_reasoning: bool,
    /// Split corridor conflicts with range constraints on the corridor's ends (Li et al. 2020).
    pub corridor_reasoning: bool,
    /// On a uniform grid, split a non-cardinal conflict of two agents whose MDDs hold no
    /// conflict-free pair of paths by making one or the other arrive later (a cardinal split).
    pub dependency_splitting: bool,
    /// Optimal mode: split first the conflict whose last split raised both children's `f` the
    /// most (each child's rise over its parent, remembered per conflict: its two agents, kind
    /// and time), before the order by cardinality; as MIP solvers branch by pseudo-costs. A
    /// conflict that failed in one branch of the tree is then split first in the others, where
    /// the same failure would otherwise wait behind every split that costs nothing.
    pub conflict_gains: bool,
    /// Optimal mode: plan the groups of agents whose paths do not meet one by one, merging two
    /// when they do (independence detection, Standley 2010), instead of one constraint tree over
    /// the fleet, which explores the product of far-apart clusters' alternatives. The groups get
    /// 60 % of the time; when they do not finish in it, or a merge passes half the fleet or 24
    /// agents, the constraint tree over the fleet gets the rest. Ignored with `suboptimality`
    /// and when agents carry base constraints.
    pub independence: bool,
    /// With `independence`: a merged group of at most four agents that CBS does not solve
    /// within 64 CT nodes goes to joint-state A*, which is exact and proves it when they have
    /// no plan (where CBS's tree may be infinite); CBS takes it back past half a million joint
    /// states. With `suboptimality`, the same for an instance of at most four agents: the
    /// joint search's optimal plan is within any `w`.
    pub joint_search: bool,
    /// How the root finds the first paths (agents with base constraints always use the table).
    pub initial_paths: InitialPaths,
    /// `Some(n)`: once CBS has expanded `n` CT nodes without finishing, or has spent
    /// `n ×` [`INCUMBENT_WORK_PER_NODE`] low-level states (its WDG sub-searches included)
    /// before that, it asks the anytime planner of [`crate::plan::realtime`] (prioritised
    /// planning or LaCAM, then LNS) for a complete plan, its *incumbent*, and again at twice
    /// those counts each time. CBS then prunes every node whose `f` reaches the
    /// incumbent's sum of costs and stops as soon as its lower bound proves the incumbent optimal
    /// (within `w` with `suboptimality`): the returned plan is then the incumbent. `None`: CBS
    /// alone. Ignored when agents carry base constraints the anytime planner cannot honour.
    pub incumbent_after: Option<u64>,
    /// Focal mode, `Some(n)`: once an incumbent waits for its proof (`SOC ≤ w × LB`), an
    /// optimal search of the same agents runs beside focal search, given as much low-level work
    /// as focal search does since then, in chunks of at least `n` states. Its lower bound,
    /// when higher than focal search's own (the least `f`, with the heuristic computed at the
    /// root only), proves the incumbent sooner and widens the focal list. `None`: focal search
    /// alone. Ignored in optimal mode, and wherever `incumbent_after` is.
    pub bound_search: Option<u64>,
    /// Focal mode: LNS iterations that improve the plan CBS returns when its bound does not
    /// prove it optimal (LNS only ever lowers the sum of costs, so `SOC ≤ w × LB` still holds).
    /// 0: the plan as CBS found it. Ignored with base constraints, as `incumbent_after` is.
    pub polish_iterations: u64,
    /// Bytes the constraint tree and its caches (MDDs, constraint sets, WDG pair and triple
    /// weights, dependencies) may hold (estimated) before the search halts with
    /// [`crate::plan::PlanError::Halted`], so a long search fails cleanly instead of exhausting
    /// the machine's memory. Default [`DEFAULT_MEMORY_LIMIT`]. Not counted: the distance tables
    /// (one per goal, made before the search), the low level's per-thread scratch (at most
    /// 128 MiB, kept between searches), the conflict graph's cover cache (4 096 components)
    /// and the conflict-avoidance table each search keeps (one entry per cell and path step).
    pub memory_limit: usize,
}

/// The default [`Options::memory_limit`]: 4 GiB, a sixth of this project's reference machine
/// (24 GiB), leaving room for the distance tables and a second search.
pub const DEFAULT_MEMORY_LIMIT: usize = 4 << 30;

impl Default for Options {
    fn default() -> Options {
        Options {
            suboptimality: None,
            halt: Halt::never(),
            heuristic: HighLevelHeuristic::WdgComponents,
            prioritize_conflicts: true,
            bypass: true,
            target_reasoning: true,
            conflict_avoidance: true,
            rectangle_reasoning: true,
            corridor_reasoning: true,
            dependency_splitting: true,
            conflict_gains: true,
            independence: true,
            joint_search: true,
            initial_paths: InitialPaths::Table,
            incumbent_after: Some(DEFAULT_INCUMBENT_AFTER),
            bound_search: Some(DEFAULT_BOUND_SEARCH_CHUNK),
            polish_iterations: DEFAULT_POLISH_ITERATIONS,
            memory_limit: DEFAULT_MEMORY_LIMIT,
        }
    }
}

/// The default [`Options::polish_iterations`].
pub const DEFAULT_POLISH_ITERATIONS: u64 = 300;

/// The default [`Options::bound_search`] chunk, in low-level states: a few milliseconds, so
/// the calls stay few and the shares even.
pub const DEFAULT_BOUND_SEARCH_CHUNK: u64 = 20_000;

/// The default [`Options::incumbent_after`]: searches that finish within this many CT nodes
/// (most of the benchmark's small instances, the paper's 50 machines) never pay for an
/// incumbent.
pub const DEFAULT_INCUMBENT_AFTER: u64 = 64;

/// Low-level states that count as one CT node for [`Options::incumbent_after`]: a search whose
/// first nodes are slow still gets its incumbent early (64 nodes' worth is one to two seconds
/// on the MovingAI maps; on a weighted 100 × 100 grid with 100 machines each node's WDG
/// sub-searches took half a second, and 64 nodes never came in 30 s).
/// Counted in states, not seconds, so the rounds stay deterministic.
pub const INCUMBENT_WORK_PER_NODE: u64 = 50_000;

impl Options {
    /// Plain CBS (Sharon et al. 2015), every improvement off: the baseline benchmark row.
    pub fn plain() -> Options {
        Options {
            suboptimality: None,
            halt: Halt::never(),
            heuristic: HighLevelHeuristic::Zero,
            prioritize_conflicts: false,
            bypass: false,
            target_reasoning: false,
            conflict_avoidance: false,
            rectangle_reasoning: false,
            corridor_reasoning: false,
            dependency_splitting: false,
            conflict_gains: false,
            independence: false,
            joint_search: false,
            initial_paths: InitialPaths::Table,
            incumbent_after: None,
            bound_search: None,
            polish_iterations: 0,
            memory_limit: DEFAULT_MEMORY_LIMIT,
        }
    }

    /// The same options with suboptimality `w` (`w ≤ 1` means optimal).
    pub fn with_suboptimality(mut self, w: f64) -> Options {
        self.suboptimality = (w > 1.0).then_some(w);
        self
    }

    /// The same options halting as `halt` says.
    pub fn with_halt(mut self, halt: Halt) -> Options {
        self.halt = halt;
        self
    }
}
