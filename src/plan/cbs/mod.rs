//! Conflict-Based Search: the high level of [`crate::plan`].
//!
//! Best-first search of the constraint tree (CT). Expanding a node picks one conflict
//! (`conflict.rs`), splits it into two constraint sets and replans the constrained agent in each
//! child with [`crate::plan::low_level`]. Each improvement has a switch in [`Options`]:
//! conflict prioritisation by cardinality (`mdd.rs`), bypass (in [`Cbs::expand`]), the CG and WDG
//! heuristics (`weights.rs` weighs the conflicts, `heuristic.rs` covers them; the WDG's edge
//! weights by 2-agent sub-searches of this same search, plus a weight of 1 for pairs whose
//! MDDs admit no conflict-free pair of paths; triples and the conflict graph's small
//! components by sub-searches too), conflict gains (the conflict
//! whose last split raised both children's `f` split first, in [`Cbs::choose`]), target
//! reasoning (`conflict.rs`), rectangle, corridor and dependency splits (`symmetry.rs`), the
//! incumbent (an upper bound from outside, see
//! [`Options::incumbent_after`]: pruning and an early proof) and, with `suboptimality`, focal
//! search at both levels (ECBS).
//!
//! CT nodes live in an arena and store only what they change: the constraints they add and the
//! paths they replan; a node's full state is rebuilt by walking to the root. MDDs, dependency
//! checks and WDG pair weights are cached per agent (or pair) and constraint set, and equal sets
//! share one id in whatever order a branch added them, since other branches keep meeting the
//! same sets (`docs/planning.md` has the numbers).
//!
//! Invariants: deterministic (ties broken by `f`, then fewer conflicts, then node id; no RNG);
//! in optimal mode every node's paths are cost-optimal under its constraints, so MDDs and
//! cardinality are exact, and `f = cost + h` never overestimates the optimal sum of costs below it.

mod conflict;
mod heuristic;
pub(crate) mod independence;
mod mdd;
mod symmetry;
mod weights;

use std::cmp::Reverse;
use std::collections::BTreeSet;
use std::rc::Rc;
use std::time::Instant;

use conflict::{Class, Conflict, Kind};
use mdd::Mdd;
use symmetry::{CorridorTimes, Split, Symmetry};

use super::constraints::{Constraint, ConstraintTable};
use super::hash::FxMap;
use super::low_level::{self, Cat, DeadZone, Path, Query};
use super::solution::ConflictTally;
use super::{
    CellId, HaltReason, HighLevelHeuristic, INCUMBENT_WORK_PER_NODE, InitialPaths, Instance,
    Options, PlanError, Stats, bidirectional,
};

type NodeId = u32;
const NO_PARENT: NodeId = NodeId::MAX;
/// An agent's set of added constraints, interned (see [`Cbs::sets`]).
type SetId = u32;
/// The set of an agent no CT node has constrained (only its base constraints bind it).
const UNCONSTRAINED: SetId = SetId::MAX;

struct Node {
    parent: NodeId,
    /// Constraints this node adds, per local agent.
    added: Vec<(usize, Constraint)>,
    /// Paths this node replans (later entries win: bypass appends), with each agent's lower bound.
    paths: Vec<(usize, Rc<Path>, u64)>,
    cost: u64,
    /// Σ of the agents' lower bounds (equal to `cost` in optimal mode).
    lb: u64,
    h: u64,
    h_done: bool,
    conflicts: Vec<Conflict>,
    /// What [`Cbs::classify`] found for each conflict, where known (empty: nothing). A child
    /// inherits the entries of the conflicts whose two agents it leaves alone (same paths, same
    /// constraints, so the same answer); the first classification fills in the rest, which the
    /// node's second pop (after its lazy heuristic) reuses.
    known: Vec<Option<Known>>,
    /// The split that made this node, for [`Options::conflict_gains`]; `None` at the root.
    born: Option<Born>,
}

/// A conflict as [`Options::conflict_gains`] remembers it across nodes: its two agents (instance
/// indices, in the conflict's order), its kind and its time.
type ConflictKey = (usize, usize, u8, u32);

/// Which split made a node: the conflict, which of its children the node is, and the parent's
/// `f` then.
#[derive(Clone, Copy)]
struct Born {
    conflict: ConflictKey,
    side: usize,
    parent_f: u64,
}

/// How far a child's `f` rises over its parent's when the child has no plan at all (its
/// constraints leave none, or its heuristic finds a pair that cannot be solved): more than any
/// real rise, so such a conflict is split first.
const DEAD_CHILD_GAIN: u64 = u64::MAX / 4;

/// One conflict's classification: its cardinality and the symmetric split to use instead
/// (shared by the nodes that inherit it).
type Known = (Class, Option<Rc<Split>>);

impl Node {
    fn f(&self) -> u64 {
        self.lb + self.h
    }

    /// What the node holds on the heap and in the arena, with its open-list entries.
    fn bytes(&self) -> usize {
        const OPEN_ENTRIES: usize = 2 * 48;
        size_of::<Node>()
            + OPEN_ENTRIES
            + self.added.capacity() * size_of::<(usize, Constraint)>()
            + self.paths.capacity() * size_of::<(usize, Rc<Path>, u64)>()
            + self
                .paths
                .iter()
                .map(|(_, p, _)| size_of::<Path>() + p.cells.capacity() * size_of::<CellId>())
                .sum::<usize>()
            + conflict_bytes(&self.conflicts)
            + known_bytes(&self.known)
    }
}

fn conflict_bytes(conflicts: &Vec<Conflict>) -> usize {
    conflicts.capacity() * size_of::<Conflict>()
}

/// The entries only: a split is counted once, when classification makes it ([`Cbs::forget`]).
fn known_bytes(known: &Vec<Option<Known>>) -> usize {
    known.capacity() * size_of::<Option<Known>>()
}

fn split_bytes(split: &Split) -> usize {
    size_of::<Split>()
        + split.children.iter().map(Vec::capacity).sum::<usize>() * size_of::<(usize, Constraint)>()
}

/// A node's full state, rebuilt from the arena.
struct State {
    paths: Vec<Rc<Path>>,
    lbs: Vec<u64>,
    constraints: Vec<Vec<Constraint>>,
    /// Per agent, the id of its constraint set, what the MDD, dependency and pair-weight caches
    /// are keyed by; found when first asked for ([`Cbs::set_of`]), as plain CBS never asks.
    sets: Vec<std::cell::Cell<Option<SetId>>>,
}

/// Where the search gets its incumbents: each call, given the halt and, in optimal mode, the
/// low-level states CBS expanded since it last asked (the work the call may match), returns a
/// complete conflict-free plan (one path per local agent) cheaper than the last one, or `None`;
/// an error ends the search. Focal search sets no such cap: on large fleets its plans come from
/// the incumbent far more than from its own nodes.
pub(crate) type IncumbentSource<'a> =
    Box<dyn FnMut(&super::Halt, Option<u64>) -> Result<Option<Vec<Path>>, PlanError> + 'a>;

/// Where focal search gets a stronger lower bound while an incumbent waits for its proof
/// (`SOC ≤ w × LB`): each call runs an optimal search of the same agents for about the given
/// low-level work and returns what it has shown, and the work it took.
pub(crate) type BoundSource<'a> = Box<dyn FnMut(u64) -> Result<(Bound, u64), PlanError> + 'a>;

/// What a [`BoundSource`] call has shown.
pub(crate) enum Bound {
    /// The optimal sum of costs is at least this.
    AtLeast(u64),
    /// The search finished: an optimal plan.
    Optimal(Outcome),
}

/// A complete plan found outside the search, and its sum of costs: an upper bound.
struct Incumbent {
    paths: Vec<Rc<Path>>,
    soc: u64,
}

/// A finished search: one path per local agent.
pub(crate) struct Outcome {
    pub(crate) paths: Vec<Rc<Path>>,
    pub(crate) lower_bound: u64,
}

/// One CBS search over a subset of the instance's agents (all of them, or a WDG pair).
pub(crate) struct Cbs<'a> {
    instance: &'a Instance,
    options: &'a Options,
    /// Local agent index → instance agent index.
    agents: Vec<usize>,
    base: Vec<Vec<Constraint>>,
    nodes: Vec<Node>,
    open: BTreeSet<(u64, usize, NodeId)>,
    /// Focal mode: the open nodes with cost ≤ w × the least lower bound, by conflicts then cost.
    focal: BTreeSet<(usize, u64, NodeId)>,
    focal_lb: u64,
    /// Each local agent's sets of constraints added by CT nodes, sorted, and their ids. Different
    /// branches of the tree often add the same constraints in different orders; with one id
    /// for equal sets, what was computed for the set in one branch serves the others.
    sets: FxMap<(usize, Vec<Constraint>), SetId>,
    mdds: FxMap<(usize, SetId), Rc<Mdd>>,
    pair_weights: FxMap<(usize, SetId, usize, SetId), Option<u64>>,
    /// [`Cbs::triple_weight`]'s answers, by the three agents and their sets (agents sorted).
    triple_weights: FxMap<[(usize, SetId); 3], Option<u64>>,
    /// The bounds of the conflict graph's large components, by their pairs and triples.
    covers: heuristic::CoverCache,
    /// [`Cbs::dependent`]'s answers, by the same key as `pair_weights`.
    dependencies: FxMap<(usize, SetId, usize, SetId), Option<bool>>,
    corridor_times: CorridorTimes,
    /// [`DeadZone::cells_behind`], by instance agent and barrier cells (sorted).
    behind: FxMap<(usize, Vec<CellId>), Rc<Vec<u64>>>,
    incumbent: Option<Incumbent>,
    /// The dearest plan the caller has a use for (see [`Cbs::at_most`]): CT nodes above it are
    /// dropped.
    cost_cap: Option<u64>,
    /// Asked once `next_incumbent_at` CT nodes are expanded or
    /// `next_incumbent_at × INCUMBENT_WORK_PER_NODE` low-level states spent, whichever comes
    /// first; `next_incumbent_at` starts at `options.incumbent_after` and doubles at each ask.
    incumbent_source: Option<IncumbentSource<'a>>,
    next_incumbent_at: u64,
    /// `stats.low_level_expansions` when CBS last asked for an incumbent.
    work_at_incumbent: u64,
    /// Focal mode: the optimal search that raises the lower bound, once an incumbent exists.
    bound_source: Option<BoundSource<'a>>,
    /// The best bound it has shown (0 before).
    outside_bound: u64,
    /// Low-level states it has used, and this search's own count when the incumbent came.
    bound_work: u64,
    work_at_first_incumbent: Option<u64>,
    /// [`Cbs::advance`]: the low-level count at which the search pauses.
    pause_at_work: Option<u64>,
    /// Bytes held by the CT nodes and the caches (MDDs, constraint sets, pair and triple
    /// weights, dependencies), estimated as they are stored; the search halts past
    /// `options.memory_limit` instead of exhausting the machine.
    memory: usize,
    /// Paths the root takes instead of planning (a WDG pair search starts from the node's).
    root_paths: Option<Vec<Rc<Path>>>,
    /// The conflict-avoidance table of the last expanded node, kept to be updated, not rebuilt.
    cat: Cat,
    /// Paths of agents outside this search that its low level steers clear of where that
    /// costs nothing (see [`Cbs::avoiding`]); in the CAT after the local agents' paths.
    avoid: Vec<Rc<Path>>,
    pub(crate) stats: Stats,
    /// [`Options::conflict_gains`]: per conflict split so far, how far each child's `f` rose
    /// over its parent's (its latest split; 0 until a child is generated or evaluated).
    gains: FxMap<ConflictKey, [u64; 2]>,
    /// [`HighLevelHeuristic::WdgComponents`]' answers, by the component's agents (sorted) and
    /// their constraint sets.
    component_weights: FxMap<Vec<(usize, SetId)>, Option<u64>>,
}

/// A node's conflicts classified: the cardinality of each and, where symmetry reasoning found one
/// at least as cardinal, the symmetric split to use instead of the conflict's own.
struct Classified {
    classes: Vec<Class>,
    splits: Vec<Option<Rc<Split>>>,
    /// False when nothing was classified (no MDDs were wanted): symmetric splits not looked for.
    done: bool,
}

impl<'a> Cbs<'a> {
    /// A search over `agents` (instance indices), each also bound by its `base` constraints.
    pub(crate) fn new(
        instance: &'a Instance,
        options: &'a Options,
        agents: Vec<usize>,
        base: Vec<Vec<Constraint>>,
    ) -> Cbs<'a> {
        let stats = Stats {
            initial_conflicts: tally(instance.n_agents()),
            resolved_conflicts: tally(instance.n_agents()),
            ..Stats::default()
        };
        Cbs {
            instance,
            options,
            agents,
            base,
            nodes: Vec::new(),
            open: BTreeSet::new(),
            focal: BTreeSet::new(),
            focal_lb: 0,
            sets: FxMap::default(),
            mdds: FxMap::default(),
            pair_weights: FxMap::default(),
            triple_weights: FxMap::default(),
            covers: heuristic::CoverCache::default(),
            dependencies: FxMap::default(),
            corridor_times: CorridorTimes::default(),
            behind: FxMap::default(),
            incumbent: None,
            cost_cap: None,
            incumbent_source: None,
            next_incumbent_at: 0,
            work_at_incumbent: 0,
            bound_source: None,
            outside_bound: 0,
            bound_work: 0,
            work_at_first_incumbent: None,
            pause_at_work: None,
            root_paths: None,
            memory: 0,
            cat: Cat::default(),
            avoid: Vec::new(),
            stats,
            gains: FxMap::default(),
            component_weights: FxMap::default(),
        }
    }

    /// The search with its conflict-avoidance table also holding `paths`, other agents' plans
    /// it should keep clear of when a tie allows: independence detection solves a group with
    /// the other groups' paths here, so that it rarely has to merge them.
    pub(crate) fn avoiding(mut self, paths: Vec<Rc<Path>>) -> Cbs<'a> {
        self.avoid = paths;
        self
    }

    /// The search for a plan of sum of costs at most `cap` only: CT nodes whose `f` is above it
    /// are dropped, so where there is none the search ends with [`PlanError::Infeasible`] as
    /// soon as its bound passes `cap`, instead of going on to the dearer optimum. Independence
    /// detection wants another plan of a group at the cost it has (`bench mapf --weighted`,
    /// 100 × 100, 50 agents: one such search for four agents spent 0.9 s finding a plan 2
    /// dearer).
    pub(crate) fn at_most(mut self, cap: u64) -> Cbs<'a> {
        self.cost_cap = Some(cap);
        self
    }

    /// The search starting from `paths`, each optimal for its agent under its base constraints,
    /// with their MDDs: a WDG pair search under a node's constraints reuses the node's.
    fn starting_from(mut self, paths: Vec<Rc<Path>>, mdds: Vec<Rc<Mdd>>) -> Cbs<'a> {
        for (local, mdd) in mdds.into_iter().enumerate() {
            self.mdds.insert((local, UNCONSTRAINED), mdd);
        }
        self.root_paths = Some(paths);
        self
    }

    /// The search with `source` to ask for an incumbent (see [`Options::incumbent_after`]).
    pub(crate) fn with_incumbent_source(mut self, source: IncumbentSource<'a>) -> Cbs<'a> {
        if let Some(after) = self.options.incumbent_after {
            self.incumbent_source = Some(source);
            self.next_incumbent_at = after;
        }
        self
    }

    /// Focal mode: the search with `source` to raise its lower bound (see [`BoundSource`]).
    pub(crate) fn with_bound_source(mut self, source: BoundSource<'a>) -> Cbs<'a> {
        if !self.optimal() {
            self.bound_source = Some(source);
        }
        self
    }

    /// Runs the search (first its root) until its low level has expanded about `work` more
    /// states: `Some` with the outcome if it ends, `None` if it pauses; then
    /// [`Cbs::lower_bound`] is what it has shown. A later call goes on where it paused.
    ///
    /// # Errors
    /// As [`Cbs::run`].
    pub(crate) fn advance(&mut self, work: u64) -> Result<Option<Outcome>, PlanError> {
        let pause = self.stats.low_level_expansions.saturating_add(work);
        self.pause_at_work = Some(pause);
        let result = if self.nodes.is_empty() {
            self.run()
        } else {
            self.search()
        };
        self.pause_at_work = None;
        match result {
            Err(PlanError::Halted {
                reason: HaltReason::Expansions,
                ..
            }) if self.stats.low_level_expansions >= pause => Ok(None),
            other => other.map(Some),
        }
    }

    fn goal(&self, local: usize) -> CellId {
        self.instance.goal(self.agents[local])
    }

    fn optimal(&self) -> bool {
        self.options.suboptimality.is_none()
    }

    /// Runs the search to a conflict-free plan.
    ///
    /// # Errors
    /// [`PlanError::Infeasible`] when the constraints leave no plan, [`PlanError::Halted`] with
    /// the best lower bound when `options.halt` fires first.
    pub(crate) fn run(&mut self) -> Result<Outcome, PlanError> {
        let started = Instant::now();
        let root = self.root()?;
        self.stats.root_s = started.elapsed().as_secs_f64();
        for c in &root.conflicts {
            let (agents, instance) = (&self.agents, self.instance);
            record(&mut self.stats.initial_conflicts, c, agents, instance);
        }
        self.memory += root.bytes();
        self.nodes.push(root);
        self.stats.nodes_generated = 1;
        self.push(0);
        let result = self.search();
        self.stats.total_s = started.elapsed().as_secs_f64();
        result
    }

    fn search(&mut self) -> Result<Outcome, PlanError> {
        loop {
            let reason = if self.memory > self.options.memory_limit {
                Some(HaltReason::Memory)
            } else {
                self.options.halt.reached(self.stats.nodes_expanded)
            };
            let paused = self
                .pause_at_work
                .is_some_and(|w| self.stats.low_level_expansions >= w);
            let reason = reason.or(paused.then_some(HaltReason::Expansions));
            if let Some(reason) = reason {
                return Err(PlanError::Halted {
                    reason,
                    lower_bound: self.lower_bound(),
                    upper_bound: self.incumbent.as_ref().map(|i| i.soc),
                    runtime_s: 0.0,
                    stats: None,
                });
            }
            if self.incumbent_due() {
                self.next_incumbent_at = 2 * self.next_incumbent_at.max(1);
                self.take_incumbent()?;
            }
            if let Some(optimal) = self.raise_bound()? {
                return Ok(optimal);
            }
            if let Some(incumbent) = &self.incumbent
                && self.proves(incumbent.soc)
            {
                return Ok(Outcome {
                    paths: incumbent.paths.clone(),
                    lower_bound: self.lower_bound(),
                });
            }
            let Some(id) = self.pop() else {
                return Err(PlanError::Infeasible);
            };
            if self.nodes[id as usize].conflicts.is_empty() {
                let node = &self.nodes[id as usize];
                let lower_bound = if self.optimal() {
                    node.cost
                } else {
                    // The popped node has left the open list: its own bound counts too.
                    self.open
                        .first()
                        .map_or(node.f(), |&(f, _, _)| f.min(node.f()))
                        .min(self.incumbent.as_ref().map_or(u64::MAX, |i| i.soc))
                        .max(self.outside_bound)
                };
                // Focal mode: the incumbent, when cheaper, is within the bound as well.
                if let Some(incumbent) = &self.incumbent
                    && incumbent.soc < node.cost
                {
                    return Ok(Outcome {
                        paths: incumbent.paths.clone(),
                        lower_bound,
                    });
                }
                let state = self.state(id);
                let paths = state
                    .paths
                    .into_iter()
                    .enumerate()
                    .map(|(local, path)| self.settled(local, path))
                    .collect();
                return Ok(Outcome { paths, lower_bound });
            }
            let mut state = self.state(id);
            let classified = self.classify(id, &state);
            let classes = &classified.classes;
            // Focal mode computes the heuristic at the root only: path-max hands its bound down
            // to every node, which raises the proven lower bound and widens the focal list.
            let wanted = if self.optimal() {
                self.options.heuristic != HighLevelHeuristic::Zero
            } else {
                id == 0 && self.options.heuristic.weighs_pairs()
            };
            if wanted && !self.nodes[id as usize].h_done {
                let started = Instant::now();
                let h = self.heuristic(id, &state, classes);
                self.stats.heuristic_s += started.elapsed().as_secs_f64();
                let node = &mut self.nodes[id as usize];
                node.h_done = true;
                let Some(h) = h else {
                    self.note_gain(id, Some(DEAD_CHILD_GAIN));
                    continue;
                };
                node.h = node.h.max(h);
                self.note_gain(id, None);
                let node = &self.nodes[id as usize];
                let key = (node.f(), node.conflicts.len(), id);
                if self.beaten(key.0) {
                    continue;
                }
                if self.open.first().is_some_and(|&first| first < key) {
                    self.open.insert(key);
                    continue;
                }
            }
            self.expand(id, &mut state, classified);
        }
    }

    /// `path` without the waits at its goal that end it. A [`Constraint::FinishAfter`] may leave
    /// them (the agent is at its goal before its counted arrival); the agent then really arrived
    /// earlier and pays less. Only focal search returns such paths: in optimal mode the cheaper
    /// reading would have been found first.
    fn settled(&self, local: usize, path: Rc<Path>) -> Rc<Path> {
        let goal = self.goal(local);
        let cells = &path.cells;
        let mut end = cells.len();
        while end >= 2 && cells[end - 1] == goal && cells[end - 2] == goal {
            end -= 1;
        }
        if end == cells.len() {
            return path;
        }
        let agent = self.agents[local];
        let wait = self.instance.priority(agent) * self.instance.grid().free_cost(goal);
        Rc::new(Path {
            cells: cells[..end].to_vec(),
            cost: path.cost - wait * (cells.len() - end) as u64,
        })
    }

    /// The least `f` of the open nodes; the nodes pruned by the incumbent are bounded by its cost.
    /// Focal mode: the bound source's bound when higher.
    pub(crate) fn lower_bound(&self) -> u64 {
        let open = self.open.first().map(|&(f, _, _)| f);
        let own = match (open, self.incumbent.as_ref().map(|i| i.soc)) {
            (Some(f), Some(soc)) => f.min(soc),
            (open, soc) => open.or(soc).unwrap_or(0),
        };
        own.max(self.outside_bound)
    }

    /// Focal mode with an incumbent not yet proven: gives the bound source as much low-level
    /// work as this search has done since the incumbent came (in chunks). `Some`: the source
    /// finished with an optimal plan.
    fn raise_bound(&mut self) -> Result<Option<Outcome>, PlanError> {
        // Checked first: optimal mode, which has no source, pays nothing more per node.
        if self.bound_source.is_none() || self.incumbent.as_ref().is_none_or(|i| self.proves(i.soc))
        {
            return Ok(None);
        }
        let Some(source) = &mut self.bound_source else {
            return Ok(None);
        };
        let own = self.stats.low_level_expansions;
        let since = own - *self.work_at_first_incumbent.get_or_insert(own);
        let owed = since.saturating_sub(self.bound_work);
        if owed < self.options.bound_search.unwrap_or(u64::MAX) {
            return Ok(None);
        }
        let (bound, work) = source(owed)?;
        self.bound_work += work.max(1);
        match bound {
            Bound::AtLeast(b) => {
                self.outside_bound = self.outside_bound.max(b);
                Ok(None)
            }
            Bound::Optimal(outcome) => Ok(Some(outcome)),
        }
    }

    /// True when the search should ask for an incumbent now (see [`Options::incumbent_after`]).
    fn incumbent_due(&self) -> bool {
        let work_due = self
            .next_incumbent_at
            .saturating_mul(INCUMBENT_WORK_PER_NODE);
        self.incumbent_source.is_some()
            && (self.stats.nodes_expanded >= self.next_incumbent_at
                || self.stats.low_level_expansions >= work_due)
    }

    /// True when a node with this `f` cannot lead to a plan cheaper than the incumbent, or to
    /// one within the cost cap.
    fn beaten(&self, f: u64) -> bool {
        self.incumbent.as_ref().is_some_and(|i| f >= i.soc)
            || self.cost_cap.is_some_and(|cap| f > cap)
    }

    /// True when the lower bound shows a plan of sum of costs `soc` optimal (within `w`).
    fn proves(&self, soc: u64) -> bool {
        let lower_bound = self.lower_bound();
        match self.options.suboptimality {
            None => lower_bound >= soc,
            Some(w) => soc as f64 <= w * lower_bound as f64,
        }
    }

    /// Asks the source for a cheaper incumbent and keeps it, with its cost and the time taken in
    /// the statistics.
    fn take_incumbent(&mut self) -> Result<(), PlanError> {
        let Some(source) = &mut self.incumbent_source else {
            return Ok(());
        };
        let started = Instant::now();
        let work = self.stats.low_level_expansions - self.work_at_incumbent;
        self.work_at_incumbent = self.stats.low_level_expansions;
        let cap = self.options.suboptimality.is_none().then_some(work);
        let found = source(&self.options.halt, cap);
        self.stats.incumbent_s += started.elapsed().as_secs_f64();
        let Some(paths) = found? else { return Ok(()) };
        let soc = paths.iter().map(|p| p.cost).sum();
        if self.incumbent.as_ref().is_some_and(|i| i.soc <= soc) {
            return Ok(());
        }
        self.stats.incumbent_soc = Some(soc);
        self.incumbent = Some(Incumbent {
            paths: paths.into_iter().map(Rc::new).collect(),
            soc,
        });
        Ok(())
    }

    fn push(&mut self, id: NodeId) {
        let node = &self.nodes[id as usize];
        if self.beaten(node.f()) {
            return;
        }
        self.open.insert((node.f(), node.conflicts.len(), id));
        if let Some(w) = self.options.suboptimality
            && node.cost as f64 <= w * self.focal_lb as f64
        {
            self.focal.insert((node.conflicts.len(), node.cost, id));
        }
    }

    fn pop(&mut self) -> Option<NodeId> {
        let Some(w) = self.options.suboptimality else {
            return self.open.pop_first().map(|(_, _, id)| id);
        };
        // Keep the focal list equal to the open nodes with cost ≤ w × the lower bound: the
        // least f, or the bound source's when higher.
        let &(min_f, _, _) = self.open.first()?;
        let min_f = min_f.max(self.outside_bound);
        if min_f > self.focal_lb {
            let (old, new) = (w * self.focal_lb as f64, w * min_f as f64);
            for &(f, n, id) in &self.open {
                if f as f64 > new {
                    break;
                }
                let cost = self.nodes[id as usize].cost;
                if cost as f64 > old && cost as f64 <= new {
                    self.focal.insert((n, cost, id));
                }
            }
            self.focal_lb = min_f;
        }
        match self.focal.pop_first() {
            Some((n, _, id)) => {
                self.open.remove(&(self.nodes[id as usize].f(), n, id));
                Some(id)
            }
            // No open node is within the bound: expand the least `f`, which raises the bound
            // (its cost is within `w` of its own `f` too, see `Cbs::expand`'s bypass).
            None => self.open.pop_first().map(|(_, _, id)| id),
        }
    }

    fn state(&self, id: NodeId) -> State {
        let n = self.agents.len();
        let mut paths: Vec<Option<Rc<Path>>> = vec![None; n];
        let mut lbs = vec![0; n];
        let mut constraints = self.base.clone();
        let mut at = id;
        while at != NO_PARENT {
            let node = &self.nodes[at as usize];
            for (agent, path, lb) in node.paths.iter().rev() {
                if paths[*agent].is_none() {
                    paths[*agent] = Some(Rc::clone(path));
                    lbs[*agent] = *lb;
                }
            }
            for &(agent, constraint) in &node.added {
                constraints[agent].push(constraint);
            }
            at = node.parent;
        }
        State {
            // The root plans every agent, so each has a path on the way up.
            paths: paths
                .into_iter()
                .map(|p| {
                    p.unwrap_or_else(|| {
                        Rc::new(Path {
                            cells: Vec::new(),
                            cost: 0,
                        })
                    })
                })
                .collect(),
            lbs,
            constraints,
            sets: vec![std::cell::Cell::new(None); n],
        }
    }

    /// The id of `local`'s constraint set in `state`.
    fn set_of(&mut self, local: usize, state: &State) -> SetId {
        if let Some(id) = state.sets[local].get() {
            return id;
        }
        let added = &state.constraints[local][self.base[local].len()..];
        let id = self.set_id(local, added);
        state.sets[local].set(Some(id));
        id
    }

    /// The id of `local`'s set of `added` constraints (in any order), new if the set is.
    fn set_id(&mut self, local: usize, added: &[Constraint]) -> SetId {
        if added.is_empty() {
            return UNCONSTRAINED;
        }
        let mut sorted = added.to_vec();
        sorted.sort_unstable();
        let next = self.sets.len() as SetId;
        let bytes = size_of::<(usize, Vec<Constraint>, SetId)>() + size_of_val(&sorted[..]);
        let memory = &mut self.memory;
        *self.sets.entry((local, sorted)).or_insert_with(|| {
            *memory += bytes;
            next
        })
    }

    /// Plans one agent under `constraints`, against the CAT; returns the path and its lower bound.
    fn plan(
        &mut self,
        local: usize,
        constraints: &[Constraint],
        cat: &Cat,
        own: Option<&Path>,
    ) -> Option<(Path, u64)> {
        let agent = self.agents[local];
        let table = ConstraintTable::new(self.instance.goal(agent), constraints.iter().copied());
        let dead_zone = self.dead_zone(agent, &table);
        let query = Query {
            instance: self.instance,
            agent,
            table: &table,
            cat,
            // Without its own path the agent is not in the table, where index `local` may be
            // another's (at the root, the first of the avoided paths).
            cat_agent: if own.is_some() { local } else { usize::MAX },
            own,
            dead_zone: dead_zone.as_ref(),
        };
        self.stats.low_level_calls += 1;
        let expansions = &mut self.stats.low_level_expansions;
        match self.options.suboptimality {
            None => low_level::find_path(&query, expansions).map(|p| {
                let cost = p.cost;
                (p, cost)
            }),
            Some(w) => low_level::find_path_focal(&query, w, expansions),
        }
    }

    /// The [`DeadZone`] of `agent`'s barriers, the cells behind them cached per agent and
    /// barrier cells (and counted in the memory estimate: a long search meets many sets).
    fn dead_zone(&mut self, agent: usize, table: &ConstraintTable) -> Option<DeadZone> {
        let (instance, cache, memory) = (self.instance, &mut self.behind, &mut self.memory);
        DeadZone::of(instance, agent, table, |cuts| {
            let behind = cache.entry((agent, cuts.to_vec())).or_insert_with(|| {
                let grid = instance.grid();
                let cells = DeadZone::cells_behind(grid, instance.goal(agent), cuts);
                *memory += cells.capacity() * size_of::<u64>() + size_of_val(cuts);
                Rc::new(cells)
            });
            Rc::clone(behind)
        })
    }

    fn root(&mut self) -> Result<Node, PlanError> {
        let mut planned: Vec<Rc<Path>> = Vec::with_capacity(self.agents.len());
        let mut lbs = Vec::with_capacity(self.agents.len());
        if let Some(paths) = self.root_paths.take() {
            lbs = paths.iter().map(|p| p.cost).collect();
            planned = paths;
        }
        for local in planned.len()..self.agents.len() {
            let cat = if self.options.conflict_avoidance {
                let paths = planned.iter().chain(&self.avoid).map(|p| &**p);
                Cat::new(self.instance.grid().n_cells(), paths)
            } else {
                Cat::default()
            };
            let base = self.base[local].clone();
            let (path, lb) = match self.options.initial_paths {
                InitialPaths::Bidirectional if base.is_empty() => {
                    let agent = self.agents[local];
                    let (cells, cost) = bidirectional::cheapest_path(
                        self.instance.grid(),
                        self.instance.start(agent),
                        self.instance.goal(agent),
                    )
                    .ok_or(PlanError::Infeasible)?;
                    let cost = cost * self.instance.priority(agent);
                    (Path { cells, cost }, cost)
                }
                _ => self
                    .plan(local, &base, &cat, None)
                    .ok_or(PlanError::Infeasible)?,
            };
            planned.push(Rc::new(path));
            lbs.push(lb);
        }
        let mut conflicts = Vec::new();
        for a in 0..planned.len() {
            for b in a + 1..planned.len() {
                conflict::find(
                    a,
                    &planned[a],
                    self.goal(a),
                    b,
                    &planned[b],
                    self.goal(b),
                    &mut conflicts,
                );
            }
        }
        let cost = planned.iter().map(|p| p.cost).sum();
        let lb = lbs.iter().sum();
        Ok(Node {
            parent: NO_PARENT,
            added: Vec::new(),
            paths: planned
                .into_iter()
                .zip(lbs)
                .enumerate()
                .map(|(a, (p, lb))| (a, p, lb))
                .collect(),
            cost,
            lb,
            h: 0,
            h_done: false,
            conflicts,
            known: Vec::new(),
            born: None,
        })
    }

    fn mdd(&mut self, local: usize, state: &State) -> Rc<Mdd> {
        let key = (local, self.set_of(local, state));
        if let Some(mdd) = self.mdds.get(&key) {
            return Rc::clone(mdd);
        }
        let agent = self.agents[local];
        let table = ConstraintTable::new(
            self.instance.goal(agent),
            state.constraints[local].iter().copied(),
        );
        let mdd = Rc::new(Mdd::build(
            self.instance,
            agent,
            &table,
            state.paths[local].cost,
        ));
        self.stats.mdds_built += 1;
        self.mdds.insert(key, Rc::clone(&mdd));
        self.memory += mdd.bytes() + entry_bytes(&self.mdds);
        mdd
    }

    /// The cardinality of each of the node's conflicts (all non-cardinal when not prioritising),
    /// and the symmetric splits that replace them.
    fn classify(&mut self, id: NodeId, state: &State) -> Classified {
        let n = self.nodes[id as usize].conflicts.len();
        let wanted = self.optimal()
            && (self.options.prioritize_conflicts
                || self.options.heuristic != HighLevelHeuristic::Zero);
        if !wanted {
            return Classified {
                classes: vec![Class::Non; n],
                splits: (0..n).map(|_| None).collect(),
                done: false,
            };
        }
        let started = Instant::now();
        let mut known = std::mem::take(&mut self.nodes[id as usize].known);
        // The entries the node held are already in the estimate: only the growth is new.
        let held = known_bytes(&known);
        known.resize(n, None);
        for (i, slot) in known.iter_mut().enumerate() {
            if slot.is_none() {
                let c = self.nodes[id as usize].conflicts[i];
                let (class, split) = self.classify_one(c, state);
                self.memory += split.as_ref().map_or(0, split_bytes);
                *slot = Some((class, split.map(Rc::new)));
            }
        }
        let (classes, splits) = known.iter().flatten().cloned().unzip();
        self.memory = (self.memory + known_bytes(&known)).saturating_sub(held);
        self.nodes[id as usize].known = known;
        self.stats.classify_s += started.elapsed().as_secs_f64();
        Classified {
            classes,
            splits,
            done: true,
        }
    }

    /// The cardinality of conflict `c` under the node's `state`, and the symmetric split to use
    /// instead of its own.
    fn classify_one(&mut self, c: Conflict, state: &State) -> (Class, Option<Split>) {
        let (mdd_a, mdd_b) = (self.mdd(c.a, state), self.mdd(c.b, state));
        let barrier = self
            .options
            .target_reasoning
            .then_some(self.instance.grid());
        let class = c.classify(&mdd_a, &mdd_b, self.goal(c.a), barrier);
        let symmetric = if !self.symmetry_on() {
            None
        } else {
            self.symmetric_split(&c, state, Some([&*mdd_a, &*mdd_b]))
                .and_then(|split| {
                    let grid = self.instance.grid();
                    let raises = |i: usize| {
                        let (agent, states) = split.forbidden(i);
                        let mdd = if agent == c.a { &mdd_a } else { &mdd_b };
                        !mdd.avoids(grid, &states)
                    };
                    let sym_class = match (raises(0), raises(1)) {
                        (true, true) => Class::Cardinal,
                        (false, false) => Class::Non,
                        _ => Class::Semi,
                    };
                    (sym_class <= class).then_some((sym_class, split))
                })
        };
        let (class, split) = match symmetric {
            Some((sym_class, split)) => (sym_class, Some(split)),
            None => (class, None),
        };
        // Non-cardinal only: a semi-cardinal split already raises one child, and forbids the
        // conflict's own cell, where "arrive later" leaves the two free to meet there again
        // (room-64-64-8 random-1 K=50: 35 k CT nodes against 93 k).
        let dependent = class == Class::Non
            && self.dependency_splits_on()
            && self.dependent(c.a, c.b, state) == Some(true);
        if dependent {
            let arrivals = [state.paths[c.a].arrival(), state.paths[c.b].arrival()];
            (
                Class::Cardinal,
                Some(Split::dependency([c.a, c.b], arrivals)),
            )
        } else {
            (class, split)
        }
    }

    /// Dependency splits need optimal paths and a uniform grid, where costing more is arriving
    /// later (see [`Split::dependency`]).
    fn dependency_splits_on(&self) -> bool {
        self.options.dependency_splitting && self.optimal() && self.instance.grid().is_uniform()
    }

    fn symmetry_on(&self) -> bool {
        self.options.rectangle_reasoning || self.options.corridor_reasoning
    }

    /// A rectangle or corridor split of `c` under the node's paths, when the options allow one;
    /// `mdds` are the agents' MDDs when the paths are optimal (they widen the rectangles).
    fn symmetric_split(
        &mut self,
        c: &Conflict,
        state: &State,
        mdds: Option<[&Mdd; 2]>,
    ) -> Option<Split> {
        let paths = [&*state.paths[c.a], &*state.paths[c.b]];
        let agents = [self.agents[c.a], self.agents[c.b]];
        let rectangle = self
            .options
            .rectangle_reasoning
            .then(|| symmetry::rectangle(c, paths, self.instance, mdds))
            .flatten();
        rectangle.or_else(|| {
            self.options
                .corridor_reasoning
                .then(|| {
                    symmetry::corridor(c, paths, agents, self.instance, &mut self.corridor_times)
                })
                .flatten()
        })
    }

    fn choose(&self, id: NodeId, classes: &[Class]) -> (usize, Conflict, Class) {
        let conflicts = &self.nodes[id as usize].conflicts;
        let rank = |c: &Conflict| match c.kind {
            Kind::Target { .. } => 0,
            Kind::Vertex { .. } | Kind::Edge { .. } => 1,
        };
        let gains = self.gains_on();
        let gain = |c: &Conflict| {
            let g = self.gains.get(&self.key_of(c));
            g.filter(|_| gains).map_or(0, |g| g[0].min(g[1]))
        };
        // The heuristic classifies the conflicts too; without prioritisation the classes it
        // found must not order the splits, or `prioritize_conflicts: false` would change nothing.
        let prioritize = self.options.prioritize_conflicts;
        let best = (0..conflicts.len())
            .min_by_key(|&i| {
                let c = &conflicts[i];
                (
                    Reverse(gain(c)),
                    if prioritize { classes[i] } else { Class::Non },
                    rank(c),
                    c.time(),
                    c.a.min(c.b),
                    c.a.max(c.b),
                )
            })
            .unwrap_or(0);
        (best, conflicts[best], classes[best])
    }

    /// Whether [`Options::conflict_gains`] applies (optimal mode only).
    fn gains_on(&self) -> bool {
        self.options.conflict_gains && self.optimal()
    }

    /// `c` as [`Options::conflict_gains`] remembers it.
    fn key_of(&self, c: &Conflict) -> ConflictKey {
        let kind = match c.kind {
            Kind::Vertex { .. } => 0,
            Kind::Edge { .. } => 1,
            Kind::Target { .. } => 2,
        };
        (self.agents[c.a], self.agents[c.b], kind, c.time())
    }

    /// [`Options::conflict_gains`]: remembers how far node `id`'s `f` (or `dead`'s gain) rose
    /// over its parent's, for the conflict whose split made it.
    fn note_gain(&mut self, id: NodeId, dead: Option<u64>) {
        let node = &self.nodes[id as usize];
        let Some(born) = node.born else { return };
        let gain = dead.unwrap_or_else(|| node.f().saturating_sub(born.parent_f));
        if let Some(gains) = self.gains.get_mut(&born.conflict) {
            gains[born.side] = gain;
        }
    }

    fn expand(&mut self, id: NodeId, state: &mut State, classified: Classified) {
        self.stats.nodes_expanded += 1;
        let (best, chosen, class) = self.choose(id, &classified.classes);
        // The chosen conflict's split, owned; the other entries stay with the node alone, so
        // that `forget` sees which splits no node shares.
        let known = classified.splits.into_iter().nth(best).flatten();
        let split = match known.map(Rc::unwrap_or_clone) {
            Some(split) => Some(split),
            // Unclassified (no MDDs): a symmetric split is still sound, so use one when it exists.
            None if !classified.done => self.symmetric_split(&chosen, state, None),
            None => None,
        };
        self.stats.split_by_cardinality[class as usize] += 1;
        let (agents, instance) = (&self.agents, self.instance);
        record(
            &mut self.stats.resolved_conflicts,
            &chosen,
            agents,
            instance,
        );
        // Taken out for the children's searches, which borrow the search mutably, and put back.
        let mut cat = std::mem::take(&mut self.cat);
        if self.options.conflict_avoidance {
            let n_cells = self.instance.grid().n_cells();
            if self.avoid.is_empty() {
                cat.follow(n_cells, &state.paths);
            } else {
                let paths: Vec<Rc<Path>> = state.paths.iter().chain(&self.avoid).cloned().collect();
                cat.follow(n_cells, &paths);
            }
        }
        let parent_cost = self.nodes[id as usize].cost;
        let parent_f = self.nodes[id as usize].f();
        let parent_conflicts = self.nodes[id as usize].conflicts.len();
        let mut children = Vec::with_capacity(2);
        let children_constraints = match split {
            Some(split) => {
                match split.symmetry {
                    Symmetry::Rectangle => self.stats.rectangle_splits += 1,
                    Symmetry::Corridor => self.stats.corridor_splits += 1,
                    Symmetry::Dependency => self.stats.dependency_splits += 1,
                }
                split.children
            }
            None => {
                let goal = self.goal(chosen.a);
                let mut children = chosen.split(goal, self.options.target_reasoning);
                if let Kind::Target { t } = chosen.kind
                    && self.options.target_reasoning
                {
                    let crossers = self.crossers(&chosen, goal, t, state);
                    self.stats.target_barriers += crossers.len() as u64;
                    children[1].extend(crossers);
                }
                children
            }
        };
        let conflict = self.key_of(&chosen);
        if self.gains_on() && !self.gains.contains_key(&conflict) {
            self.gains.insert(conflict, [0, 0]);
            self.memory += entry_bytes(&self.gains);
        }
        for (side, added) in children_constraints.into_iter().enumerate() {
            let Some(mut child) = self.child(id, state, &cat, added) else {
                if let Some(gains) = self.gains.get_mut(&conflict) {
                    gains[side] = DEAD_CHILD_GAIN;
                }
                continue;
            };
            child.born = Some(Born {
                conflict,
                side,
                parent_f,
            });
            // Focal mode: every path costs at most `w` × its agent's bound, so every node (a
            // conflict-free one taken at the least `f` too) costs at most `w` × its own bound.
            // The adopted path keeps the parent's bound for its agent, so it must meet that.
            let bypass_ok = child.paths.len() == 1
                && match self.options.suboptimality {
                    None => child.cost == parent_cost,
                    Some(w) => {
                        let (agent, path, _) = &child.paths[0];
                        child.cost as f64 <= w * self.focal_lb as f64
                            && path.cost as f64 <= w * state.lbs[*agent] as f64
                    }
                };
            if self.options.bypass && bypass_ok && child.conflicts.len() < parent_conflicts {
                // Bypass: the child's path also meets the parent's constraints; adopt it and
                // look at the parent again instead of splitting.
                let (agent, path, _) = child.paths[0].clone();
                let old = &state.paths[agent];
                let node = &mut self.nodes[id as usize];
                let before = node.bytes();
                node.cost = node.cost - old.cost + path.cost;
                node.paths.push((agent, path, state.lbs[agent]));
                node.conflicts = child.conflicts;
                let old = std::mem::replace(&mut node.known, child.known);
                self.memory = (self.memory + node.bytes()).saturating_sub(before);
                self.forget(old);
                self.stats.bypasses += 1;
                self.push(id);
                self.cat = cat;
                return;
            }
            children.push(child);
        }
        self.cat = cat;
        for mut child in children {
            // Path-max: a child's subtree lies inside its parent's, so the parent's f bounds it.
            child.h = parent_f.saturating_sub(child.lb);
            let child_id = self.nodes.len() as NodeId;
            self.memory += child.bytes();
            self.nodes.push(child);
            self.stats.nodes_generated += 1;
            self.note_gain(child_id, None);
            self.push(child_id);
        }
        // The node's conflicts are copied into its children; keep the memory small.
        let node = &mut self.nodes[id as usize];
        let freed = conflict_bytes(&node.conflicts) + known_bytes(&node.known);
        let known = std::mem::take(&mut node.known);
        node.conflicts = Vec::new();
        self.memory = self.memory.saturating_sub(freed);
        self.forget(known);
    }

    /// Drops a node's classification entries, taking from the memory estimate the splits no
    /// other node shares.
    fn forget(&mut self, known: Vec<Option<Known>>) {
        let freed: usize = known
            .iter()
            .flatten()
            .filter_map(|(_, split)| split.as_ref())
            .filter(|split| Rc::strong_count(split) == 1)
            .map(|split| split_bytes(split))
            .sum();
        self.memory = self.memory.saturating_sub(freed);
    }

    /// A sitter that arrives by `t` keeps *every* agent out of its goal from `t` on, not only
    /// the one it conflicts with: the barriers of the other agents whose paths enter the goal
    /// at `t` or later, for the target split's second child. Each would otherwise take a
    /// split of its own below that child, doubling the subtree each time (on the weighted
    /// 20 × 13 grid with 100 machines every split is a target conflict, up to 5 464 of them
    /// between one sitter and one crosser).
    fn crossers(
        &self,
        c: &Conflict,
        goal: CellId,
        t: u32,
        state: &State,
    ) -> Vec<(usize, Constraint)> {
        (0..self.agents.len())
            .filter(|&other| other != c.a && other != c.b)
            .filter(|&other| {
                let cells = &state.paths[other].cells;
                cells.iter().skip(t as usize).any(|&cell| cell == goal)
            })
            .map(|other| (other, Constraint::Barrier { cell: goal, t }))
            .collect()
    }

    /// The child of `id` that adds `added`; `None` when a replanned agent has no path.
    fn child(
        &mut self,
        id: NodeId,
        state: &State,
        cat: &Cat,
        added: Vec<(usize, Constraint)>,
    ) -> Option<Node> {
        let mut replanned: Vec<(usize, Rc<Path>, u64)> = Vec::new();
        // Each agent a constraint other than `FinishBy` names is replanned once, under all of
        // the child's constraints on it.
        let mut to_plan: Vec<usize> = Vec::new();
        for &(agent, constraint) in &added {
            if !matches!(constraint, Constraint::FinishBy { .. }) && !to_plan.contains(&agent) {
                to_plan.push(agent);
            }
        }
        for agent in to_plan {
            let mut constraints = state.constraints[agent].clone();
            constraints.extend(added.iter().filter(|(a, _)| *a == agent).map(|(_, c)| *c));
            let started = Instant::now();
            let found = self.plan(agent, &constraints, cat, Some(&state.paths[agent]));
            self.stats.low_level_s += started.elapsed().as_secs_f64();
            let (path, lb) = found?;
            replanned.push((agent, Rc::new(path), lb));
        }
        let parent = &self.nodes[id as usize];
        let mut cost = parent.cost;
        let mut lb = parent.lb;
        let mut conflicts = Vec::new();
        let mut known = Vec::new();
        for (i, c) in parent.conflicts.iter().enumerate() {
            if replanned.iter().any(|(a, _, _)| c.involves(*a)) {
                continue;
            }
            conflicts.push(*c);
            // A `FinishBy` changes its agent's constraints without replanning it.
            let untouched = added.iter().all(|(a, _)| !c.involves(*a));
            known.push(parent.known.get(i).cloned().flatten().filter(|_| untouched));
        }
        for (k, (agent, path, agent_lb)) in replanned.iter().enumerate() {
            cost = cost - state.paths[*agent].cost + path.cost;
            lb = lb - state.lbs[*agent] + agent_lb;
            for other in 0..self.agents.len() {
                // Two agents replanned here: their conflicts were found with the first.
                if other == *agent || replanned[..k].iter().any(|(a, _, _)| *a == other) {
                    continue;
                }
                let other_path = replanned
                    .iter()
                    .find(|(a, _, _)| *a == other)
                    .map_or(&state.paths[other], |(_, p, _)| p);
                conflict::find(
                    *agent,
                    path,
                    self.goal(*agent),
                    other,
                    other_path,
                    self.goal(other),
                    &mut conflicts,
                );
            }
        }
        Some(Node {
            parent: id,
            added,
            paths: replanned,
            cost,
            lb,
            h: 0,
            h_done: false,
            conflicts,
            known,
            born: None,
        })
    }
}

/// Bytes one more entry of `map` holds, for the memory estimate: the entry, its control byte,
/// and the share of the free slots a hash table keeps (up to one in eight).
fn entry_bytes<K, V>(_map: &FxMap<K, V>) -> usize {
    (size_of::<(K, V)>() + 1) * 8 / 7
}

fn tally(n_agents: usize) -> ConflictTally {
    ConflictTally {
        by_agent: vec![0; n_agents],
        ..ConflictTally::default()
    }
}

fn record(tally: &mut ConflictTally, c: &Conflict, agents: &[usize], instance: &Instance) {
    let grid = instance.grid();
    let (cell, kind) = match c.kind {
        Kind::Vertex { cell, .. } => (cell, 0),
        Kind::Edge { to, .. } => (to, 1),
        Kind::Target { .. } => (instance.goal(agents[c.a]), 2),
    };
    let here = tally.by_cell.entry(grid.cell(cell)).or_default();
    let (total, in_cell) = match kind {
        0 => (&mut tally.vertex, &mut here.vertex),
        1 => (&mut tally.edge, &mut here.edge),
        _ => (&mut tally.target, &mut here.target),
    };
    *total += 1;
    *in_cell += 1;
    let (a, b) = (agents[c.a], agents[c.b]);
    tally.by_agent[a] += 1;
    tally.by_agent[b] += 1;
    *tally.by_pair.entry((a.min(b), a.max(b))).or_default() += 1;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Agent, Cell, CellId, Grid};

    #[test]
    fn equal_constraint_sets_share_an_id_whatever_their_order() {
        let grid = Grid::from_ascii("....").unwrap();
        let agents = vec![
            Agent::new("a", Cell::new(0, 0), Cell::new(3, 0)),
            Agent::new("b", Cell::new(3, 0), Cell::new(0, 0)),
        ];
        let instance = Instance::new(grid, agents).unwrap();
        let options = Options::default();
        let mut cbs = Cbs::new(&instance, &options, vec![0, 1], vec![Vec::new(); 2]);
        let x = Constraint::Vertex {
            cell: CellId(1),
            t: 1,
        };
        let y = Constraint::FinishAfter { t: 4 };
        let both = cbs.set_id(0, &[x, y]);
        assert_eq!(cbs.set_id(0, &[y, x]), both);
        assert_ne!(cbs.set_id(0, &[x]), both);
        assert_ne!(cbs.set_id(1, &[x, y]), both, "another agent, another set");
        assert_eq!(cbs.set_id(0, &[]), UNCONSTRAINED);
        assert_eq!(cbs.sets.len(), 3);
    }

    #[test]
    fn an_incumbent_is_due_after_its_nodes_or_their_work_whichever_comes_first() {
        let grid = Grid::from_ascii("..").unwrap();
        let agents = vec![Agent::new("a", Cell::new(0, 0), Cell::new(1, 0))];
        let instance = Instance::new(grid, agents).unwrap();
        let options = Options {
            incumbent_after: Some(4),
            ..Options::default()
        };
        let never: IncumbentSource = Box::new(|_, _| Ok(None));
        let mut cbs =
            Cbs::new(&instance, &options, vec![0], vec![Vec::new()]).with_incumbent_source(never);
        cbs.stats.nodes_expanded = 3;
        cbs.stats.low_level_expansions = 4 * INCUMBENT_WORK_PER_NODE - 1;
        assert!(!cbs.incumbent_due());
        cbs.stats.nodes_expanded = 4;
        assert!(cbs.incumbent_due(), "by nodes");
        cbs.stats.nodes_expanded = 0;
        cbs.stats.low_level_expansions += 1;
        assert!(cbs.incumbent_due(), "by work");
        let without = Cbs::new(&instance, &options, vec![0], vec![Vec::new()]);
        assert!(!without.incumbent_due(), "no source, never due");
    }

    /// Four agents crossing the centre of a 3 × 3 room.
    fn crossing_room() -> Instance {
        let grid = Grid::from_ascii("...\n...\n...").unwrap();
        let agents = vec![
            Agent::new("w", Cell::new(0, 1), Cell::new(2, 1)),
            Agent::new("e", Cell::new(2, 1), Cell::new(0, 1)),
            Agent::new("n", Cell::new(1, 0), Cell::new(1, 2)),
            Agent::new("s", Cell::new(1, 2), Cell::new(1, 0)),
        ];
        Instance::new(grid, agents).unwrap()
    }

    /// The sum of costs of a search's plan.
    fn soc(outcome: &Outcome) -> u64 {
        outcome.paths.iter().map(|p| p.cost).sum()
    }

    /// A search of all of `instance`'s agents holding its root, and nothing expanded yet.
    fn with_root<'a>(instance: &'a Instance, options: &'a Options) -> Cbs<'a> {
        let n = instance.n_agents();
        let mut cbs = Cbs::new(instance, options, (0..n).collect(), vec![Vec::new(); n]);
        // An `unwrap` that fails here is this test failing.
        let root = cbs.root().unwrap();
        cbs.nodes.push(root);
        cbs
    }

    #[test]
    fn a_paused_search_goes_on_to_the_plan_it_finds_in_one_run() {
        // Several CT nodes.
        let instance = crossing_room();
        let options = Options::default();
        let all = vec![0, 1, 2, 3];
        let mut whole = Cbs::new(&instance, &options, all.clone(), vec![Vec::new(); 4]);
        let expected = soc(&whole.run().unwrap());
        let mut paused = Cbs::new(&instance, &options, all, vec![Vec::new(); 4]);
        let (mut pauses, mut bound) = (0, 0);
        let outcome = loop {
            match paused.advance(1).unwrap() {
                Some(outcome) => break outcome,
                None => {
                    pauses += 1;
                    assert!(paused.lower_bound() >= bound, "the bound never falls");
                    bound = paused.lower_bound();
                }
            }
        };
        assert!(pauses > 0, "a budget of one state pauses the search");
        assert_eq!(soc(&outcome), expected);
        assert!(bound <= expected);
        assert_eq!(paused.stats.nodes_expanded, whole.stats.nodes_expanded);
    }

    #[test]
    fn a_capped_search_finds_a_plan_within_its_cap_or_ends_once_its_bound_passes_it() {
        let instance = crossing_room();
        let options = Options::default();
        let search = || Cbs::new(&instance, &options, vec![0, 1, 2, 3], vec![Vec::new(); 4]);
        let mut whole = search();
        // The room has a plan, and one within the optimum's cap: an `unwrap` that fails here is
        // this test failing, as it should.
        let optimum = soc(&whole.run().unwrap());
        let (lowest, _) = root_bound(&instance, HighLevelHeuristic::Zero);
        assert!(
            optimum > lowest,
            "the paths do not meet: the case tests nothing"
        );
        let mut at_optimum = search().at_most(optimum);
        assert_eq!(soc(&at_optimum.run().unwrap()), optimum);
        for cap in lowest..optimum {
            let mut below = search().at_most(cap);
            assert!(
                matches!(below.run(), Err(PlanError::Infeasible)),
                "cap {cap}, optimum {optimum}"
            );
            assert!(below.stats.nodes_expanded <= whole.stats.nodes_expanded);
        }
        let mut under_every_path = search().at_most(lowest - 1);
        assert!(matches!(under_every_path.run(), Err(PlanError::Infeasible)));
        assert_eq!(
            under_every_path.stats.nodes_expanded, 0,
            "the root is dropped"
        );
    }

    #[test]
    fn a_conflict_whose_split_raised_both_children_is_split_first() {
        // Several conflicts at the root.
        let instance = crossing_room();
        let on = Options::default();
        let off = Options {
            conflict_gains: false,
            ..Options::default()
        };
        let (mut with, mut without) = (with_root(&instance, &on), with_root(&instance, &off));
        let conflicts = with.nodes[0].conflicts.clone();
        // Every conflict of one class, so that only the gains can reorder them.
        let classes = vec![Class::Semi; conflicts.len()];
        let (first, _, _) = with.choose(0, &classes);
        let later = (0..conflicts.len())
            .find(|&i| with.key_of(&conflicts[i]) != with.key_of(&conflicts[first]))
            .expect("two distinct conflicts at the root");
        let key = with.key_of(&conflicts[later]);
        with.gains.insert(key, [3, 0]);
        assert_eq!(with.choose(0, &classes).0, first, "one child did not rise");
        with.gains.insert(key, [3, 1]);
        assert_eq!(with.choose(0, &classes).0, later, "both children rose");
        without.gains.insert(key, [3, 1]);
        assert_eq!(without.choose(0, &classes).0, first, "gains off");
    }

    #[test]
    fn without_prioritisation_the_classes_found_for_the_heuristic_do_not_order_the_splits() {
        // Several conflicts at the root; the default heuristic classifies them either way.
        let instance = crossing_room();
        let on = Options::default();
        let off = Options {
            prioritize_conflicts: false,
            ..Options::default()
        };
        assert_ne!(off.heuristic, HighLevelHeuristic::Zero);
        let (with, without) = (with_root(&instance, &on), with_root(&instance, &off));
        let conflicts = with.nodes[0].conflicts.clone();
        let mut classes = vec![Class::Non; conflicts.len()];
        let (first, _, _) = with.choose(0, &classes);
        let later = (0..conflicts.len())
            .find(|&i| i != first)
            .expect("two conflicts at the root");
        classes[later] = Class::Cardinal;
        assert_eq!(with.choose(0, &classes).0, later, "cardinal first");
        assert_eq!(without.choose(0, &classes).0, first, "prioritisation off");
    }

    /// The root's cost and heuristic with `heuristic`.
    fn root_bound(instance: &Instance, heuristic: HighLevelHeuristic) -> (u64, u64) {
        let options = Options {
            heuristic,
            ..Options::default()
        };
        let mut cbs = with_root(instance, &options);
        let cost = cbs.nodes[0].cost;
        let state = cbs.state(0);
        let classified = cbs.classify(0, &state);
        (cost, cbs.heuristic(0, &state, &classified.classes).unwrap())
    }

    #[test]
    fn a_component_of_three_agents_pays_more_than_its_pairs_and_triples_show() {
        // Found by a search over random 4 × 2 rooms. Three of the agents form a component of the
        // conflict graph; no pair or triple weight raises the root's bound, but the three
        // together pay more than their own paths.
        let grid = Grid::from_ascii("....\n....").unwrap();
        let agents = vec![
            Agent::new("a", Cell::new(1, 1), Cell::new(2, 0)),
            Agent::new("b", Cell::new(3, 1), Cell::new(0, 1)),
            Agent::new("c", Cell::new(2, 1), Cell::new(0, 0)),
            Agent::new("d", Cell::new(3, 0), Cell::new(1, 0)),
        ];
        let instance = Instance::new(grid, agents).unwrap();
        let (cost, triples) = root_bound(&instance, HighLevelHeuristic::WdgTriples);
        let (_, components) = root_bound(&instance, HighLevelHeuristic::WdgComponents);
        assert!(components > triples, "{components} against {triples}");
        let optimum = crate::plan::solve(&instance, &Options::plain())
            .unwrap()
            .soc;
        assert!(cost + components <= optimum, "admissible");
        let options = Options {
            independence: false,
            ..Options::default()
        };
        let plan = crate::plan::solve(&instance, &options).unwrap();
        assert_eq!(plan.soc, optimum);
        assert!(plan.stats.wdg_components > 0);
    }
}
