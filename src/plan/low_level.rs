//! The low level: space-time A* for one agent under its constraints.
//!
//! States are `(cell, t)`. The heuristic is the agent's exact distance table (admissible and
//! consistent), so the first goal state popped that may end the path is cost-optimal. Ties on `f`
//! are broken by fewer conflicts with the other agents' current paths (the [`Cat`]), then by
//! larger `g`, then by insertion order: deterministic. After the latest constrained time step the
//! search stops telling time steps apart (a state `(cell, t > latest)` is keyed as
//! `(cell, latest + 1)`), which keeps the state space finite, so the search always terminates and
//! `None` means the constraints cannot be met.
//!
//! [`find_path_focal`] is the bounded-suboptimal variant (ECBS's low level): among the states
//! with `f ≤ w · f_min` it expands the one with the fewest conflicts first, and returns a path of
//! cost ≤ w × the agent's optimal cost together with the lower bound `f_min`.

use std::cell::RefCell;
use std::cmp::Reverse;
use std::collections::{BTreeSet, BinaryHeap};
use std::rc::Rc;

use super::constraints::ConstraintTable;
use super::hash::FxMap;
use super::instance::{UNREACHABLE, bfs_steps};
use super::{CellId, Grid, Instance};

/// One agent's path: `cells[t]` for `t = 0 ..= arrival`, and its cost.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Path {
    pub(crate) cells: Vec<CellId>,
    pub(crate) cost: u64,
}

impl Path {
    /// The final arrival time.
    pub(crate) fn arrival(&self) -> u32 {
        (self.cells.len() - 1) as u32
    }

    /// Where the agent is at `t`; after its arrival it sits at its goal.
    pub(crate) fn at(&self, t: u32) -> CellId {
        self.cells
            .get(t as usize)
            .copied()
            .unwrap_or(self.cells[self.cells.len() - 1])
    }
}

/// The conflict-avoidance table: where the other agents are, for tie-breaking.
///
/// The low level asks it about every successor it generates, so it is laid out for lookups by
/// cell: each cell's visits `(t, previous cell)` sit together in one flat vector (CSR), sorted by
/// time, which answers both the vertex count at `(cell, t)` and the swap count of `from → to` at
/// `t` by scanning the few visits of one cell, with no hashing. CBS keeps one table and
/// [`Cat::follow`]s the nodes it expands, correcting lookups for a few changed paths.
#[derive(Default)]
pub(crate) struct Cat {
    /// `visits[start[c] .. start[c + 1]]` are the visits to cell `c`; empty when no path is known.
    start: Vec<u32>,
    /// `(t, where the agent was at t - 1)` per path step, by cell then time; a wait or `t = 0`
    /// records the cell itself, which no swap lookup asks for.
    visits: Vec<(u32, CellId)>,
    /// Per cell, bit `t % 64` set for each visit at `t`: most lookups find the bit clear and
    /// skip the search of the cell's visits.
    times: Vec<u64>,
    /// Per cell, `(arrival time, agent)` of the agent sitting there for good (`NOBODY` if none).
    sitting: Vec<(u32, u32)>,
    /// The paths the table above was built from, per agent, when built by [`Cat::follow`].
    recorded: Vec<Rc<Path>>,
    /// `(agent, recorded path, current path)` for each agent whose path has changed since:
    /// lookups correct for them, so that a few changed paths need no rebuild.
    changed: Vec<(usize, Rc<Path>, Rc<Path>)>,
    /// One bit per cell, set where a path of `changed` goes: only lookups there correct.
    touched: Vec<u64>,
}

const NOBODY: u32 = u32::MAX;

/// How many changed paths [`Cat::follow`] lets lookups correct for before it rebuilds: each
/// one costs every lookup a few comparisons, a rebuild costs a pass over every path and cell.
const MAX_CHANGED: usize = 4;

impl Cat {
    /// Records every path on a grid of `n_cells` cells; [`Cat::conflicts`] later discounts the
    /// planning agent's own path.
    pub(crate) fn new<'a>(n_cells: usize, paths: impl IntoIterator<Item = &'a Path>) -> Cat {
        let paths: Vec<&Path> = paths.into_iter().collect();
        let mut cat = Cat::default();
        if paths.is_empty() {
            return cat;
        }
        // Counting sort by cell. Filling time-major keeps each cell's visits sorted by time.
        let mut start = vec![0u32; n_cells + 1];
        let mut horizon = 0;
        for path in &paths {
            horizon = horizon.max(path.cells.len());
            for &cell in &path.cells {
                start[cell.idx() + 1] += 1;
            }
        }
        for c in 0..n_cells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut times = vec![0u64; n_cells];
        let mut visits = vec![(0, CellId(0)); start[n_cells] as usize];
        for t in 0..horizon {
            for path in &paths {
                let Some(&cell) = path.cells.get(t) else {
                    continue;
                };
                let previous = if t > 0 { path.cells[t - 1] } else { cell };
                let slot = &mut fill[cell.idx()];
                visits[*slot as usize] = (t as u32, previous);
                times[cell.idx()] |= 1 << (t % 64);
                *slot += 1;
            }
        }
        let mut sitting = vec![(0, NOBODY); n_cells];
        for (agent, path) in paths.iter().enumerate() {
            sitting[path.cells[path.cells.len() - 1].idx()] = (path.arrival(), agent as u32);
        }
        cat.start = start;
        cat.visits = visits;
        cat.times = times;
        cat.sitting = sitting;
        cat
    }

    /// Makes the table describe `paths` (indexed by agent), rebuilding it only when more than
    /// [`MAX_CHANGED`] of them differ from the ones it was built from. CBS calls it at every
    /// expansion, where consecutive nodes often differ in one or two paths (a bypass adopts
    /// one and expands the same node again); on large maps a rebuild costs more than the
    /// low-level searches it serves.
    pub(crate) fn follow(&mut self, n_cells: usize, paths: &[Rc<Path>]) {
        if self.recorded.len() == paths.len() {
            let changed = paths.iter().zip(&self.recorded).enumerate();
            let changed = changed.filter(|(_, (now, then))| !Rc::ptr_eq(now, then));
            if changed.clone().count() <= MAX_CHANGED {
                let changed = changed
                    .map(|(agent, (now, then))| (agent, then.clone(), now.clone()))
                    .collect();
                self.mark(false);
                self.changed = changed;
                self.mark(true);
                return;
            }
        }
        *self = Cat::new(n_cells, paths.iter().map(|p| &**p));
        self.recorded = paths.to_vec();
        self.touched = vec![0; n_cells.div_ceil(64)];
    }

    /// Sets or clears the `touched` bits of the cells of the changed paths.
    fn mark(&mut self, on: bool) {
        for (_, then, now) in &self.changed {
            for cell in then.cells.iter().chain(&now.cells) {
                let (word, bit) = (cell.idx() / 64, 1 << (cell.idx() % 64));
                if on {
                    self.touched[word] |= bit;
                } else {
                    self.touched[word] &= !bit;
                }
            }
        }
    }

    /// Whether a changed path goes through `cell`.
    fn touched(&self, cell: CellId) -> bool {
        self.touched
            .get(cell.idx() / 64)
            .is_some_and(|word| word & (1 << (cell.idx() % 64)) != 0)
    }

    /// The visits to `cell` at time `t`.
    fn at(&self, cell: CellId, t: u32) -> &[(u32, CellId)] {
        if self.times[cell.idx()] & (1 << (t % 64)) == 0 {
            return &[];
        }
        let (from, to) = (self.start[cell.idx()], self.start[cell.idx() + 1]);
        let visits = &self.visits[from as usize..to as usize];
        let first = visits.partition_point(|&(time, _)| time < t);
        let len = visits[first..].partition_point(|&(time, _)| time == t);
        &visits[first..first + len]
    }

    /// Conflicts of the move `from → to` arriving at `t` with every path but `own` (agent `agent`).
    fn conflicts(&self, agent: usize, own: Option<&Path>, from: CellId, to: CellId, t: u32) -> u32 {
        if self.visits.is_empty() {
            return 0;
        }
        let at = |path: &Path, time: u32| path.cells.get(time as usize).copied();
        // A path that moved `to → from` arriving at `t`: at `from` at `t`, coming from `to`.
        let swaps =
            |path: &Path| from != to && at(path, t) == Some(from) && at(path, t - 1) == Some(to);
        // A changed path's visits, a swap and its goal are all in the cells it goes through.
        let touched = self.touched(to);
        let (since, other) = self.sitting[to.idx()];
        let mut sits = other != NOBODY
            && other as usize != agent
            && t > since
            && !(touched && self.changed.iter().any(|c| c.0 == other as usize));
        let mut count = self.at(to, t).len() as u32;
        if from != to {
            count += self
                .at(from, t)
                .iter()
                .filter(|&&(_, previous)| previous == to)
                .count() as u32;
        }
        let mut outdated = 0;
        for (changed, then, now) in self.changed.iter().filter(|_| touched) {
            count += u32::from(at(now, t) == Some(to)) + u32::from(swaps(now));
            outdated += u32::from(at(then, t) == Some(to)) + u32::from(swaps(then));
            sits |= *changed != agent && now.cells.last() == Some(&to) && t > now.arrival();
        }
        let own = own.map_or(0, |p| u32::from(at(p, t) == Some(to)) + u32::from(swaps(p)));
        count - outdated - own + u32::from(sits)
    }
}

/// What the planner knows about the agent it replans.
pub(crate) struct Query<'a> {
    pub(crate) instance: &'a Instance,
    pub(crate) agent: usize,
    pub(crate) table: &'a ConstraintTable,
    pub(crate) cat: &'a Cat,
    /// The agent's index in the CAT and its current path there, discounted from the counts.
    pub(crate) cat_agent: usize,
    pub(crate) own: Option<&'a Path>,
    /// Barriers the agent's way to its goal must cross (see [`DeadZone`]).
    pub(crate) dead_zone: Option<&'a DeadZone>,
}

/// The agent's barriers (target splits' "not in this cell from `from` on": another agent, the
/// owner, sits there) when they cut it off from its goal: every path from the cells `behind`
/// them to the goal passes one of the barrier cells. An agent behind them that can reach none
/// of them before its time can never reach its goal. Without this, in a maze, a search under
/// such barriers explored every state it could reach before their times (maze-32-32-2 random-2
/// K=50: 1 661 such searches in 10 s, 98 % of the heavy searches' states).
pub(crate) struct DeadZone {
    /// A bit per cell: set when every path from the cell to the goal passes a barrier cell.
    behind: Rc<Vec<u64>>,
    /// Each barrier's owner (its distance table gives each cell's cost to the barrier cell) and
    /// first forbidden time.
    barriers: Vec<(usize, u32)>,
}

impl DeadZone {
    /// The dead zone of `agent`'s barriers in `table` on other agents' goals, when they cut its
    /// start off from its goal. `behind` gives [`DeadZone::cells_behind`] for the sorted barrier
    /// cells (the caller may cache it).
    pub(crate) fn of(
        instance: &Instance,
        agent: usize,
        table: &ConstraintTable,
        behind: impl FnOnce(&[CellId]) -> Rc<Vec<u64>>,
    ) -> Option<DeadZone> {
        let mut owned: Vec<(CellId, usize, u32)> = table
            .barriers()
            .filter_map(|(cell, from)| Some((cell, instance.goal_owner(cell)?, from)))
            .collect();
        if owned.is_empty() {
            return None;
        }
        owned.sort_unstable();
        let cuts: Vec<CellId> = owned.iter().map(|&(cell, _, _)| cell).collect();
        let behind = behind(&cuts);
        // Barriers the start is not behind cannot trap the agent: it never needs to pass them.
        is_set(&behind, instance.start(agent)).then(|| DeadZone {
            behind,
            barriers: owned
                .iter()
                .map(|&(_, owner, from)| (owner, from))
                .collect(),
        })
    }

    /// The bits of the cells from which every path to `goal` passes one of `cuts` (`cuts`
    /// included).
    pub(crate) fn cells_behind(grid: &Grid, goal: CellId, cuts: &[CellId]) -> Vec<u64> {
        let mut behind = vec![u64::MAX; grid.n_cells().div_ceil(64)];
        if !cuts.contains(&goal) {
            let steps = bfs_steps(grid, goal, |c| !cuts.contains(&c));
            for (i, _) in steps.iter().enumerate().filter(|(_, s)| **s != UNREACHABLE) {
                behind[i / 64] &= !(1 << (i % 64));
            }
        }
        behind
    }

    /// True when an agent in `cell` at `t` must pass a barrier cell but can reach none before
    /// its time: an owner's cost from `cell` to its goal takes at least cost / (P × max cost)
    /// steps.
    fn traps(&self, instance: &Instance, cell: CellId, t: u32) -> bool {
        if !is_set(&self.behind, cell) {
            return false;
        }
        self.barriers.iter().all(|&(owner, from)| {
            let per_step = instance.priority(owner) * u64::from(instance.grid().max_cost());
            instance
                .h(owner, cell)
                .is_none_or(|cost| u64::from(t) + cost.div_ceil(per_step) >= u64::from(from))
        })
    }
}

/// Whether `cell`'s bit is set in a bit-per-cell set.
fn is_set(bits: &[u64], cell: CellId) -> bool {
    let i = cell.idx();
    bits[i / 64] & (1 << (i % 64)) != 0
}

struct Node {
    cell: CellId,
    t: u32,
    g: u64,
    conflicts: u32,
    parent: u32,
}

const ROOT: u32 = u32::MAX;

impl Query<'_> {
    fn key(&self, cell: CellId, t: u32) -> (CellId, u32) {
        (cell, t.min(self.table.latest() + 1))
    }

    /// The heuristic at `(cell, t)`: the distance table, raised when the goal is constrained
    /// later than that (each remaining step costs at least `P × min cost`). Consistent, as the
    /// maximum of two consistent heuristics; it spares the search the vast plateau of states
    /// below a late goal constraint. `None` for a dead state: the goal unreachable, due
    /// (`FinishBy`) sooner than the agent can be there for good, or behind a barrier it can no
    /// longer pass in time (a [`DeadZone`]).
    pub(crate) fn h(&self, cell: CellId, t: u32) -> Option<u64> {
        let h = self.instance.h(self.agent, cell)?;
        if self
            .dead_zone
            .is_some_and(|zone| zone.traps(self.instance, cell, t))
        {
            return None;
        }
        let earliest = self.table.earliest_finish();
        if let Some(by) = self.table.finish_by() {
            // Each step costs at most `P × max cost`, so `h` needs at least this many steps.
            // Without this check a contradictory pair (finish by 52, after 61: a target split
            // inside a WDG pair search) explored every state up to t = 52, 72 k on den520d.
            let step =
                self.instance.priority(self.agent) * u64::from(self.instance.grid().max_cost());
            let steps_left = by.checked_sub(t).map(u64::from);
            if by < earliest || steps_left.is_none_or(|left| left < h.div_ceil(step)) {
                return None;
            }
        }
        if earliest <= t {
            // Nothing to wait for (the common case): the raise below would be 0.
            return Some(h);
        }
        let wait = u64::from(earliest - t);
        Some(h.max(
            wait * self.instance.priority(self.agent) * u64::from(self.instance.grid().min_cost()),
        ))
    }

    fn is_final(&self, cell: CellId, t: u32) -> bool {
        cell == self.instance.goal(self.agent) && self.table.can_finish(t)
    }

    /// Calls `visit(cell, t, g, conflicts)` for each allowed successor of `node`.
    fn successors(&self, node: &Node, mut visit: impl FnMut(CellId, u32, u64, u32)) {
        let t = node.t + 1;
        if self.table.finish_by().is_some_and(|f| t > f) {
            return;
        }
        let grid = self.instance.grid();
        let priority = self.instance.priority(self.agent);
        let mut step = |to: CellId| {
            if !self.table.vertex_ok(to, t) || !self.table.edge_ok(node.cell, to, t) {
                return;
            }
            let g = node.g + priority * grid.free_cost(to);
            let conflicts = node.conflicts
                + self
                    .cat
                    .conflicts(self.cat_agent, self.own, node.cell, to, t);
            visit(to, t, g, conflicts);
        };
        for &to in grid.neighbours(node.cell) {
            step(to);
        }
        step(node.cell);
    }

    fn path(&self, nodes: &[Node], mut idx: u32) -> Path {
        let cost = nodes[idx as usize].g;
        let mut cells = Vec::with_capacity(nodes[idx as usize].t as usize + 1);
        while idx != ROOT {
            cells.push(nodes[idx as usize].cell);
            idx = nodes[idx as usize].parent;
        }
        cells.reverse();
        Path { cells, cost }
    }

    fn root(&self) -> Option<Node> {
        let start = self.instance.start(self.agent);
        self.table.vertex_ok(start, 0).then_some(Node {
            cell: start,
            t: 0,
            g: 0,
            conflicts: 0,
            parent: ROOT,
        })
    }
}

/// An open-list entry of [`find_path`], popped in the order `(f, conflicts, larger g, id)`.
trait OpenKey: Ord + Copy {
    /// The entry; `None` when a value does not fit the representation.
    fn new(f: u64, conflicts: u32, g: u64, id: u32) -> Option<Self>;
    /// The node the entry names.
    fn id(self) -> u32;
}

/// The four fields in one `u128`, 32 bits each with `g` inverted: a heap step compares one
/// integer instead of a four-field tuple, and an entry takes half the space.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Packed(Reverse<u128>);

impl OpenKey for Packed {
    fn new(f: u64, conflicts: u32, g: u64, id: u32) -> Option<Packed> {
        // `g ≤ f`, so a fitting `f` makes `g` fit too.
        let (f, g) = (u32::try_from(f).ok()?, u32::try_from(g).ok()?);
        let word = (u128::from(f) << 96)
            | (u128::from(conflicts) << 64)
            | (u128::from(u32::MAX - g) << 32)
            | u128::from(id);
        Some(Packed(Reverse(word)))
    }

    fn id(self) -> u32 {
        self.0.0 as u32
    }
}

/// The same order as a tuple, for costs beyond 32 bits.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Wide(Reverse<(u64, u32, Reverse<u64>, u32)>);

impl OpenKey for Wide {
    fn new(f: u64, conflicts: u32, g: u64, id: u32) -> Option<Wide> {
        Some(Wide(Reverse((f, conflicts, Reverse(g), id))))
    }

    fn id(self) -> u32 {
        self.0.0.3
    }
}

/// The closed map of [`find_path`]: a state's key → the node holding its best `(g, conflicts)`.
trait Closed {
    fn get(&self, key: (CellId, u32)) -> Option<u32>;
    fn insert(&mut self, key: (CellId, u32), node: u32);
}

/// Slots a dense closed map may use (8 bytes each, kept per thread: at most 128 MiB, grown only
/// as far as a search needs). Enough for den520d (256 × 257 cells) with constraints up to t = 253,
/// where the hash map took 1.5× as long per expanded state.
const DENSE_SLOTS: usize = 1 << 24;

/// A closed map for small state spaces: one slot per `(cell, t ≤ latest + 1)`, valid only when it
/// bears the current search's stamp, so nothing needs clearing between searches.
struct Dense<'a> {
    slots: &'a mut [(u32, u32)],
    width: usize,
    stamp: u32,
}

impl Closed for Dense<'_> {
    fn get(&self, (cell, t): (CellId, u32)) -> Option<u32> {
        let (stamp, node) = self.slots[cell.idx() * self.width + t as usize];
        (stamp == self.stamp).then_some(node)
    }

    fn insert(&mut self, (cell, t): (CellId, u32), node: u32) {
        self.slots[cell.idx() * self.width + t as usize] = (self.stamp, node);
    }
}

/// A hash map, when the state space is too large for [`Dense`].
struct Sparse<'a>(&'a mut FxMap<(CellId, u32), u32>);

impl Closed for Sparse<'_> {
    fn get(&self, key: (CellId, u32)) -> Option<u32> {
        self.0.get(&key).copied()
    }

    fn insert(&mut self, key: (CellId, u32), node: u32) {
        self.0.insert(key, node);
    }
}

/// The buffers of [`find_path`], kept per thread between calls: CBS makes thousands of
/// low-level searches, and growing these anew each time cost more than the search on small ones.
#[derive(Default)]
struct Scratch {
    nodes: Vec<Node>,
    best: FxMap<(CellId, u32), u32>,
    dense: Vec<(u32, u32)>,
    /// The stamp of the last search that used `dense`.
    stamp: u32,
    packed: BinaryHeap<Packed>,
    wide: BinaryHeap<Wide>,
    children: Vec<(CellId, u32, u64, u32)>,
}

impl Scratch {
    fn reset(&mut self) {
        self.nodes.clear();
        self.packed.clear();
        self.wide.clear();
        // Clearing a hash map writes all of its control bytes: after a search that used a
        // small part of a large map, starting afresh is cheaper than clearing it each time.
        if self.best.capacity() > 1 << 16 && self.best.len() * 8 < self.best.capacity() {
            self.best = FxMap::default();
        } else if !self.best.is_empty() {
            self.best.clear();
        }
    }

    /// One search with open-list entries `K`, on the dense closed map when the state space
    /// (`n_cells` × the time steps told apart) fits its `dense_slots`.
    fn search<K: OpenKey>(
        &mut self,
        query: &Query<'_>,
        open: &mut BinaryHeap<K>,
        expansions: &mut u64,
        dense_slots: usize,
    ) -> Option<Option<Path>> {
        // Normally left empty by the last call's reset; not after a panic in it, nor on the
        // second attempt.
        self.nodes.clear();
        open.clear();
        if !self.best.is_empty() {
            self.best.clear();
        }
        let width = query.table.latest() as usize + 2;
        let slots = query
            .instance
            .grid()
            .n_cells()
            .checked_mul(width)
            .filter(|&n| n <= dense_slots);
        let Some(slots) = slots else {
            let closed = &mut Sparse(&mut self.best);
            return search(
                query,
                &mut self.nodes,
                &mut self.children,
                open,
                closed,
                expansions,
            );
        };
        if self.dense.len() < slots {
            self.dense.resize(slots, (0, 0));
        }
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            // Every slot bears an old stamp; after 2³² searches one could match again.
            self.dense.fill((0, 0));
            self.stamp = 1;
        }
        let closed = &mut Dense {
            slots: &mut self.dense[..slots],
            width,
            stamp: self.stamp,
        };
        search(
            query,
            &mut self.nodes,
            &mut self.children,
            open,
            closed,
            expansions,
        )
    }
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// The cost-optimal path under `query`'s constraints with the fewest CAT conflicts among them;
/// `None` when the constraints cannot be met. `expansions` counts expanded states.
pub(crate) fn find_path(query: &Query<'_>, expansions: &mut u64) -> Option<Path> {
    find_path_within(query, expansions, DENSE_SLOTS)
}

/// [`find_path`] with a dense closed map of at most `dense_slots` slots.
fn find_path_within(query: &Query<'_>, expansions: &mut u64, dense_slots: usize) -> Option<Path> {
    SCRATCH.with_borrow_mut(|scratch| {
        let mut expanded = 0;
        let mut open = std::mem::take(&mut scratch.packed);
        let found = scratch.search(query, &mut open, &mut expanded, dense_slots);
        scratch.packed = open;
        let found = found.unwrap_or_else(|| {
            // A cost beyond 32 bits: search again with the wide entries (same order).
            expanded = 0;
            let mut open = std::mem::take(&mut scratch.wide);
            let found = scratch.search(query, &mut open, &mut expanded, dense_slots);
            scratch.wide = open;
            found.flatten()
        });
        *expansions += expanded;
        scratch.reset();
        found
    })
}

/// [`find_path`] with open-list entries `K` and closed map `C`; `None` when a value does not
/// fit `K`.
fn search<K: OpenKey, C: Closed>(
    query: &Query<'_>,
    nodes: &mut Vec<Node>,
    children: &mut Vec<(CellId, u32, u64, u32)>,
    open: &mut BinaryHeap<K>,
    best: &mut C,
    expansions: &mut u64,
) -> Option<Option<Path>> {
    let Some(root) = query.root() else {
        return Some(None);
    };
    let Some(h0) = query.h(root.cell, 0) else {
        return Some(None);
    };
    best.insert(query.key(root.cell, 0), 0);
    nodes.push(root);
    open.push(K::new(h0, 0, 0, 0)?);
    while let Some(entry) = open.pop() {
        let idx = entry.id();
        let node = &nodes[idx as usize];
        if best.get(query.key(node.cell, node.t)) != Some(idx) {
            continue;
        }
        if query.is_final(node.cell, node.t) {
            return Some(Some(query.path(nodes, idx)));
        }
        *expansions += 1;
        children.clear();
        query.successors(node, |cell, t, g, conflicts| {
            children.push((cell, t, g, conflicts))
        });
        for &(cell, t, g, conflicts) in children.iter() {
            let Some(h) = query.h(cell, t) else { continue };
            let key = query.key(cell, t);
            if let Some(old) = best.get(key) {
                let old = &nodes[old as usize];
                if (old.g, old.conflicts) <= (g, conflicts) {
                    continue;
                }
            }
            let child = nodes.len() as u32;
            nodes.push(Node {
                cell,
                t,
                g,
                conflicts,
                parent: idx,
            });
            best.insert(key, child);
            open.push(K::new(g + h, conflicts, g, child)?);
        }
    }
    Some(None)
}

/// A path of cost ≤ `w` × the optimal cost under `query`'s constraints, found by focal search
/// (fewest CAT conflicts first), and the proven lower bound on that optimal cost; `None` when the
/// constraints cannot be met.
pub(crate) fn find_path_focal(
    query: &Query<'_>,
    w: f64,
    expansions: &mut u64,
) -> Option<(Path, u64)> {
    let mut nodes = vec![query.root()?];
    let mut f_of = vec![query.h(nodes[0].cell, 0)?];
    let mut best: FxMap<(CellId, u32), u32> = FxMap::default();
    best.insert(query.key(nodes[0].cell, 0), 0);
    // Open by (f, conflicts, id); focal by (conflicts, f, id) over the states with f ≤ w·f_min.
    let mut open: BTreeSet<(u64, u32, u32)> = BTreeSet::from([(f_of[0], 0, 0)]);
    let mut focal: BTreeSet<(u32, u64, u32)> = BTreeSet::from([(0, f_of[0], 0)]);
    let bound_of = |f_min: u64| (f_min as f64 * w).floor() as u64;
    let mut f_min = f_of[0];
    let mut children = Vec::with_capacity(5);
    while let Some(&(conflicts, f, idx)) = focal.first() {
        focal.remove(&(conflicts, f, idx));
        open.remove(&(f, conflicts, idx));
        let node = &nodes[idx as usize];
        if query.is_final(node.cell, node.t) {
            // Every cheaper path passes through an open state, so the cheapest open `f` bounds it.
            let lower = open.first().map_or(f, |&(min, _, _)| min.min(f));
            return Some((query.path(&nodes, idx), lower));
        }
        *expansions += 1;
        children.clear();
        query.successors(node, |cell, t, g, conflicts| {
            children.push((cell, t, g, conflicts))
        });
        let bound = bound_of(f_min);
        for &(cell, t, g, conflicts) in &children {
            let Some(h) = query.h(cell, t) else { continue };
            let key = query.key(cell, t);
            if let Some(&old_idx) = best.get(&key) {
                let old = &nodes[old_idx as usize];
                if (old.g, old.conflicts) <= (g, conflicts) {
                    continue;
                }
                let old_f = f_of[old_idx as usize];
                open.remove(&(old_f, old.conflicts, old_idx));
                focal.remove(&(old.conflicts, old_f, old_idx));
            }
            let child = nodes.len() as u32;
            nodes.push(Node {
                cell,
                t,
                g,
                conflicts,
                parent: idx,
            });
            f_of.push(g + h);
            best.insert(key, child);
            open.insert((g + h, conflicts, child));
            if g + h <= bound {
                focal.insert((conflicts, g + h, child));
            }
        }
        // When the cheapest open state gets dearer, the focal bound grows: admit the states
        // that now fall under it.
        if let Some(&(new_min, _, _)) = open.first()
            && new_min > f_min
        {
            let (old_bound, new_bound) = (bound_of(f_min), bound_of(new_min));
            for &(f, conflicts, idx) in open.range((old_bound + 1, 0, 0)..) {
                if f > new_bound {
                    break;
                }
                focal.insert((conflicts, f, idx));
            }
            f_min = new_min;
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::constraints::Constraint;
    use crate::plan::{Agent, Cell, Grid};

    /// A table that follows changing paths must count what a table built afresh from them
    /// counts, whether it corrects for the changes or rebuilds (past `MAX_CHANGED`).
    #[test]
    fn a_followed_table_counts_like_a_fresh_one() {
        let grid = Grid::from_ascii("....\n.#..\n....\n..#.").unwrap();
        let cells: Vec<CellId> = (0..grid.n_cells() as u32)
            .map(CellId)
            .filter(|&c| grid.cost(c).is_some())
            .collect();
        let seed = std::cell::Cell::new(7u64);
        let random = |n: usize| {
            let next = seed.get().wrapping_mul(6364136223846793005);
            seed.set(next.wrapping_add(1442695040888963407));
            (seed.get() >> 33) as usize % n
        };
        // A random walk that jumps to agent `i`'s own goal at its end (goals differ, as in CBS).
        let walk = |i: usize| {
            let mut path = vec![cells[random(cells.len())]];
            for _ in 0..random(8) {
                let here = *path.last().unwrap();
                let options = grid.neighbours(here);
                path.push(if random(4) == 0 {
                    here
                } else {
                    options[random(options.len())]
                });
            }
            path.push(cells[i]);
            Rc::new(Path {
                cells: path,
                cost: 0,
            })
        };
        let n_agents = 6;
        let mut paths: Vec<Rc<Path>> = (0..n_agents).map(walk).collect();
        let mut followed = Cat::default();
        for round in 0..40 {
            for _ in 0..round % 7 {
                let agent = random(n_agents);
                paths[agent] = walk(agent);
            }
            followed.follow(grid.n_cells(), &paths);
            let fresh = Cat::new(grid.n_cells(), paths.iter().map(|p| &**p));
            for (agent, from, t) in (0..n_agents).flat_map(|a| {
                cells
                    .iter()
                    .flat_map(move |&c| (1..12).map(move |t| (a, c, t)))
            }) {
                for &to in grid.neighbours(from).iter().chain([&from]) {
                    let own = Some(&*paths[agent]);
                    assert_eq!(
                        followed.conflicts(agent, own, from, to, t),
                        fresh.conflicts(agent, own, from, to, t),
                        "round {round}, agent {agent}, {from:?} → {to:?} at {t}"
                    );
                }
            }
        }
    }

    /// Large maps and late constraints use the hash map, which the small instances of the
    /// other tests never reach: both closed maps must give the same search.
    #[test]
    fn the_hash_map_and_the_dense_map_search_alike() {
        let grid = Grid::from_ascii("......\n.##.#.\n......\n.#.##.\n......").unwrap();
        let agents = vec![
            Agent::new("a", Cell::new(0, 0), Cell::new(5, 4)),
            Agent::new("b", Cell::new(5, 0), Cell::new(0, 4)),
        ];
        let instance = Instance::new(grid.clone(), agents).unwrap();
        let id = |x, y| grid.id(Cell::new(x, y)).unwrap();
        let others = [Path {
            cells: vec![id(5, 0), id(4, 0), id(3, 0), id(3, 1), id(3, 2), id(2, 2)],
            cost: 5,
        }];
        let cat = Cat::new(grid.n_cells(), &others);
        let cases = [
            vec![],
            vec![Constraint::Vertex {
                cell: id(1, 0),
                t: 1,
            }],
            vec![
                Constraint::Vertex {
                    cell: id(2, 2),
                    t: 4,
                },
                Constraint::Edge {
                    from: id(0, 0),
                    to: id(0, 1),
                    t: 1,
                },
            ],
            vec![Constraint::FinishAfter { t: 14 }],
            vec![
                Constraint::FinishAfter { t: 9 },
                Constraint::Vertex {
                    cell: id(5, 3),
                    t: 7,
                },
            ],
        ];
        for constraints in cases {
            let table = ConstraintTable::new(instance.goal(0), constraints.iter().copied());
            let query = Query {
                instance: &instance,
                agent: 0,
                table: &table,
                cat: &cat,
                cat_agent: 1,
                own: None,
                dead_zone: None,
            };
            let (mut dense, mut hashed) = (0, 0);
            let with_dense = find_path_within(&query, &mut dense, DENSE_SLOTS);
            let with_hash = find_path_within(&query, &mut hashed, 0);
            assert!(with_dense.is_some(), "{constraints:?}");
            assert_eq!(with_dense, with_hash, "{constraints:?}");
            assert_eq!(dense, hashed, "{constraints:?}");
        }
    }

    /// Agent 0's search under `constraints` (and the dead zone of their barriers): the cost
    /// found, after checking that a search finding nothing expanded no state.
    fn cost_under(instance: &Instance, constraints: &[Constraint]) -> Option<u64> {
        let table = ConstraintTable::new(instance.goal(0), constraints.iter().copied());
        let zone = DeadZone::of(instance, 0, &table, |cuts| {
            Rc::new(DeadZone::cells_behind(
                instance.grid(),
                instance.goal(0),
                cuts,
            ))
        });
        let cat = Cat::default();
        let query = Query {
            instance,
            agent: 0,
            table: &table,
            cat: &cat,
            cat_agent: 0,
            own: None,
            dead_zone: zone.as_ref(),
        };
        let mut expanded = 0;
        let cost = find_path(&query, &mut expanded).map(|p| p.cost);
        if cost.is_none() {
            assert_eq!(expanded, 0, "{constraints:?}");
        }
        cost
    }

    #[test]
    fn a_goal_due_too_soon_is_dead_before_any_expansion() {
        // From (0, 0) to (5, 4): 9 steps on the open grid; on the dear one, every path crosses a
        // column of cost-2 cells: still 9 steps, cost 10.
        let open = Grid::from_ascii("......\n......\n......\n......\n......").unwrap();
        let dear = Grid::from_ascii("..2...\n..2...\n..2...\n..2...\n..2...").unwrap();
        let finish_by = |t| Constraint::FinishBy { t };
        let cases = [
            // A target split's "after 12" under an earlier "by 10": contradictory.
            (
                &open,
                vec![Constraint::FinishAfter { t: 12 }, finish_by(10)],
                None,
            ),
            // Due one step before the goal can be reached.
            (&open, vec![finish_by(8)], None),
            (&open, vec![finish_by(9)], Some(9)),
            // Dear cells cost more but take no more steps: "by 9" still leaves the path.
            (&dear, vec![finish_by(9)], Some(10)),
        ];
        for (grid, constraints, cost) in cases {
            let agents = vec![Agent::new("a", Cell::new(0, 0), Cell::new(5, 4))];
            let instance = Instance::new(grid.clone(), agents).unwrap();
            assert_eq!(cost_under(&instance, &constraints), cost, "{constraints:?}");
        }
    }

    #[test]
    fn barriers_that_cut_the_goal_off_too_soon_are_dead_before_any_expansion() {
        // Agent a goes from (0, 1) to (4, 1), round the wall by the top or the bottom row;
        // agents t and b sit at (2, 0) and (2, 2), each barring a from its cell from some time.
        let grid = Grid::from_ascii(".....\n.###.\n.....").unwrap();
        let agents = vec![
            Agent::new("a", Cell::new(0, 1), Cell::new(4, 1)),
            Agent::new("t", Cell::new(0, 0), Cell::new(2, 0)),
            Agent::new("b", Cell::new(0, 2), Cell::new(2, 2)),
        ];
        let instance = Instance::new(grid, agents).unwrap();
        let (top, bottom) = (instance.goal(1), instance.goal(2));
        let barrier = |cell, t| Constraint::Barrier { cell, t };
        // a reaches either barrier cell at t = 3 at the earliest.
        let cases = [
            (vec![barrier(top, 3), barrier(bottom, 3)], None),
            (vec![barrier(top, 3)], Some(6)),
            (vec![barrier(top, 3), barrier(bottom, 4)], Some(6)),
        ];
        for (constraints, cost) in cases {
            assert_eq!(cost_under(&instance, &constraints), cost, "{constraints:?}");
        }
    }
}
