//! Multi-valued decision diagrams: where an agent can be, at each time, on its cost-optimal paths.
//!
//! With weighted cells an optimal path may take longer than the shortest one, so the MDD is built
//! over `(cell, t)` states: a forward sweep computes the cheapest cost `g` of each state reachable
//! under the constraints with `g + h ≤ c*` (`t ≤ c* / P`, as every step costs at least `P`), a
//! backward sweep keeps the states from which an optimal final arrival is reachable at exactly the
//! remaining cost. A state is on some optimal path iff both hold (a path through a state at more
//! than its cheapest `g` would not be optimal).
//!
//! The MDD answers the cardinality questions of conflict prioritisation: does *every* optimal path
//! put the agent in `cell` at `t`, or on the move `from → to` at `t`?

use crate::plan::constraints::ConstraintTable;
use crate::plan::{CellId, Grid, Instance};

/// States an MDD may hold before it gives up (keeps memory and time bounded when a late goal
/// constraint lets an agent wait anywhere).
const STATE_LIMIT: usize = 200_000;

/// The state index, in a joint search of two MDDs, of an agent that has made its final arrival.
const SITTING: usize = (1 << 24) - 1;

/// One state of an MDD: a cell at a time step, its cheapest cost, and whether an optimal path
/// may make its final arrival here.
#[derive(Clone, Copy, Debug)]
struct State {
    cell: CellId,
    g: u64,
    ends: bool,
}

/// The cells at each time step that some optimal path of one agent uses.
#[derive(Debug)]
pub(crate) struct Mdd {
    /// `levels[t]`: the states at time `t`, before or at the path's final arrival, by cell.
    levels: Vec<Vec<State>>,
    priority: u64,
    /// The earliest final arrival among optimal paths (after it the goal is occupied by some).
    first_arrival: u32,
    goal: CellId,
    /// False when the MDD was too large to build.
    complete: bool,
}

impl Mdd {
    /// Bytes it holds, for the search's memory estimate.
    pub(crate) fn bytes(&self) -> usize {
        size_of::<Mdd>()
            + self.levels.capacity() * size_of::<Vec<State>>()
            + self
                .levels
                .iter()
                .map(|l| l.capacity() * size_of::<State>())
                .sum::<usize>()
    }

    /// Builds the MDD of `agent` under `table`, whose optimal cost is `cost`.
    pub(crate) fn build(
        instance: &Instance,
        agent: usize,
        table: &ConstraintTable,
        cost: u64,
    ) -> Mdd {
        let grid = instance.grid();
        let priority = instance.priority(agent);
        let goal = instance.goal(agent);
        let horizon = (cost / priority) as usize;
        let start = instance.start(agent);
        // Each remaining step costs at least P × min cost, and the final arrival cannot come
        // before the goal's last vertex constraint.
        let step = priority * u64::from(grid.min_cost());
        let bound = |to: CellId, t: u32| {
            instance
                .h(agent, to)
                .map(|h| h.max(u64::from(table.earliest_finish().saturating_sub(t)) * step))
        };
        // `forward[t]`: the reachable states at `t` by cell, each at its cheapest cost. A layer
        // is a sorted vector, deduplicated through `slot` (cell → index in the layer being
        // built), which costs far less than a hash map per layer.
        let mut forward: Vec<Vec<(CellId, u64)>> = vec![Vec::new(); horizon + 1];
        forward[0].push((start, 0));
        let mut slot = vec![u32::MAX; grid.n_cells()];
        let mut n_states = 1;
        for t in 0..horizon {
            if n_states > STATE_LIMIT {
                return Mdd::unknown(goal);
            }
            let (done, rest) = forward.split_at_mut(t + 1);
            let (layer, next) = (&done[t], &mut rest[0]);
            let nt = t as u32 + 1;
            if table.finish_by().is_some_and(|f| nt > f) {
                continue;
            }
            next.reserve(layer.len() + 4);
            for &(cell, g) in layer.iter() {
                for &to in grid.neighbours(cell).iter().chain(std::iter::once(&cell)) {
                    if !table.vertex_ok(to, nt) || !table.edge_ok(cell, to, nt) {
                        continue;
                    }
                    let ng = g + priority * grid.free_cost(to);
                    if bound(to, nt).is_none_or(|h| ng + h > cost) {
                        continue;
                    }
                    match slot[to.idx()] {
                        u32::MAX => {
                            slot[to.idx()] = next.len() as u32;
                            next.push((to, ng));
                            n_states += 1;
                        }
                        at => {
                            let entry = &mut next[at as usize].1;
                            *entry = (*entry).min(ng);
                        }
                    }
                }
            }
            for &(cell, _) in next.iter() {
                slot[cell.idx()] = u32::MAX;
            }
            next.sort_unstable_by_key(|&(cell, _)| cell);
        }
        // Backward: a state is kept if it ends an optimal path or steps into a kept state at
        // exactly the kept state's cheapest cost (kept states carry their forward cost).
        let mut levels: Vec<Vec<State>> = vec![Vec::new(); horizon + 1];
        let mut first_arrival = u32::MAX;
        for t in (0..=horizon).rev() {
            let mut kept = Vec::new();
            for &(cell, g) in &forward[t] {
                let ends = cell == goal && g == cost && table.can_finish(t as u32);
                let continues = t < horizon
                    && grid
                        .neighbours(cell)
                        .iter()
                        .chain(std::iter::once(&cell))
                        .any(|&to| {
                            table.edge_ok(cell, to, t as u32 + 1)
                                && levels[t + 1]
                                    .binary_search_by_key(&to, |s| s.cell)
                                    .is_ok_and(|i| {
                                        levels[t + 1][i].g == g + priority * grid.free_cost(to)
                                    })
                        });
                if ends {
                    first_arrival = t as u32;
                }
                if ends || continues {
                    kept.push(State { cell, g, ends });
                }
            }
            // `forward[t]` is sorted by cell, so `kept` is too.
            levels[t] = kept;
        }
        while levels.last().is_some_and(Vec::is_empty) {
            levels.pop();
        }
        Mdd {
            levels,
            priority,
            first_arrival,
            goal,
            complete: true,
        }
    }

    /// An MDD too large to build: it claims no cardinality, which is always safe (conflicts
    /// look non-cardinal, CG sees fewer edges).
    fn unknown(goal: CellId) -> Mdd {
        Mdd {
            levels: Vec::new(),
            priority: 0,
            first_arrival: 0,
            goal,
            complete: false,
        }
    }

    /// The one cell every optimal path occupies at `t`, if there is one.
    pub(crate) fn singleton(&self, t: u32) -> Option<CellId> {
        if !self.complete {
            return None;
        }
        let Some(level) = self.levels.get(t as usize) else {
            return Some(self.goal);
        };
        match level.as_slice() {
            [state] if t <= self.first_arrival || state.cell == self.goal => Some(state.cell),
            _ => None,
        }
    }

    /// True when some optimal path stays out of every `(cell, from ..= to)` of `forbidden`
    /// (staying at the goal after its final arrival included), i.e. a child adding those vertex
    /// or range constraints keeps the agent's cost. Edge constraints are not re-checked, which
    /// can only make this answer `true` more often: safe, as it then claims no cardinality. An
    /// MDD too large to build answers `true` too.
    pub(crate) fn avoids(&self, grid: &Grid, forbidden: &[(CellId, u32, u32)]) -> bool {
        if !self.complete || self.levels.is_empty() {
            return true;
        }
        // Bit `cell % 64` of each forbidden cell: most states are in none, and skip the scan.
        let mask = forbidden
            .iter()
            .fold(0u64, |m, &(c, _, _)| m | 1 << (c.0 % 64));
        let banned = |cell: CellId, t: u32| {
            mask & (1 << (cell.0 % 64)) != 0
                && forbidden
                    .iter()
                    .any(|&(c, from, to)| c == cell && (from..=to).contains(&t))
        };
        // Sitting at the goal from the final arrival `t` on must stay clear too.
        let may_end = |t: u32| forbidden.iter().all(|&(c, _, to)| c != self.goal || to < t);
        // The states reached at the current level: a subset of the level, so sorted by cell
        // (a binary search finds a cell, where a hash map per level cost a third of a run).
        let mut reached: Vec<State> = self.levels[0]
            .iter()
            .filter(|s| !banned(s.cell, 0))
            .copied()
            .collect();
        for t in 0..self.levels.len() {
            if reached.iter().any(|s| s.ends) && may_end(t as u32) {
                return true;
            }
            let Some(next) = self.levels.get(t + 1) else {
                break;
            };
            let nt = t as u32 + 1;
            let step = |cell: CellId| self.priority * grid.free_cost(cell);
            reached = next
                .iter()
                .filter(|n| {
                    !banned(n.cell, nt)
                        && grid
                            .neighbours(n.cell)
                            .iter()
                            .chain(std::iter::once(&n.cell))
                            .any(|from| {
                                reached
                                    .binary_search_by_key(from, |s| s.cell)
                                    .is_ok_and(|i| reached[i].g + step(n.cell) == n.g)
                            })
                })
                .copied()
                .collect();
            if reached.is_empty() {
                return false;
            }
        }
        false
    }

    /// True when some optimal path is in `cell` at `t` (sitting at the goal after every optimal
    /// path has arrived included). False for an MDD too large to build.
    pub(crate) fn contains(&self, cell: CellId, t: u32) -> bool {
        if !self.complete {
            return false;
        }
        match self.levels.get(t as usize) {
            Some(level) => level.binary_search_by_key(&cell, |s| s.cell).is_ok(),
            None => cell == self.goal && !self.levels.is_empty(),
        }
    }

    /// The states at `t + 1` that optimal paths step to from state `i` at `t`.
    fn children<'m>(
        &'m self,
        grid: &'m Grid,
        t: usize,
        i: usize,
    ) -> impl Iterator<Item = usize> + 'm {
        let state = &self.levels[t][i];
        let next = self.levels.get(t + 1).map_or(&[][..], Vec::as_slice);
        grid.neighbours(state.cell)
            .iter()
            .chain(std::iter::once(&state.cell))
            .filter_map(move |&to| {
                let j = next.binary_search_by_key(&to, |s| s.cell).ok()?;
                (next[j].g == state.g + self.priority * grid.free_cost(to)).then_some(j)
            })
    }

    /// The cells some optimal path occupies at `t`, the goal included once an optimal path may
    /// have made its final arrival before `t` (and sits there).
    fn cells_at(&self, t: usize) -> impl Iterator<Item = CellId> + '_ {
        let level = self.levels.get(t).map_or(&[][..], Vec::as_slice);
        // The goal may then be listed twice; the callers only ask whether a cell is there.
        let sitting = (self.first_arrival as usize) < t;
        level
            .iter()
            .map(|s| s.cell)
            .chain(sitting.then_some(self.goal))
    }

    /// The state indices an agent may be in at `t`: the level's states, and [`SITTING`] once an
    /// optimal path may have made its final arrival before `t`.
    fn states_at(&self, t: usize) -> Vec<usize> {
        let n = self.levels.get(t).map_or(0, Vec::len);
        let sitting = (self.first_arrival as usize) < t;
        (0..n).chain(sitting.then_some(SITTING)).collect()
    }

    /// The cell of state `i` at `t`.
    fn cell_of(&self, t: usize, i: usize) -> CellId {
        if i == SITTING {
            self.goal
        } else {
            self.levels[t][i].cell
        }
    }

    /// The states at `t + 1` that state `i` at `t` may go on to.
    fn moves(&self, grid: &Grid, t: usize, i: usize) -> Vec<usize> {
        if i == SITTING {
            return vec![SITTING];
        }
        let mut out: Vec<usize> = self.children(grid, t, i).collect();
        if self.levels[t][i].ends {
            out.push(SITTING);
        }
        out
    }

    /// Whether some optimal path of each of two agents lets them go without a vertex or a swap
    /// conflict (one sitting at its goal after its final arrival included). `Some(false)` proves
    /// that the two together cost more than apart: the DG heuristic's edge, and a split that
    /// raises one of them in each child. `None` when either MDD is too large, or the joint
    /// search passes `limit` states.
    ///
    /// Only the time steps where the two can meet (some of their cells equal or adjacent) need a
    /// joint search: before the first, every pair of states is reachable together; after the
    /// last, every pair goes on without conflict.
    pub(crate) fn compatible(a: &Mdd, b: &Mdd, grid: &Grid, limit: usize) -> Option<bool> {
        if !a.complete || !b.complete || a.levels.is_empty() || b.levels.is_empty() {
            return None;
        }
        let horizon = a.levels.len().max(b.levels.len());
        let meet = |t: usize| {
            let cells_b: Vec<CellId> = {
                let mut v: Vec<CellId> = b.cells_at(t).collect();
                v.sort_unstable();
                v
            };
            a.cells_at(t).any(|c| {
                std::iter::once(&c)
                    .chain(grid.neighbours(c))
                    .any(|n| cells_b.binary_search(n).is_ok())
            })
        };
        let Some(first) = (0..horizon).find(|&t| meet(t)) else {
            return Some(true);
        };
        let last = (first..horizon).rev().find(|&t| meet(t)).unwrap_or(first);
        // A bit per joint state from `first` to `last + 1`: a level's states, then the sitting
        // one, for each agent.
        let width = |m: &Mdd, t: usize| m.levels.get(t).map_or(0, Vec::len) + 1;
        let mut offsets = Vec::with_capacity(last + 2 - first);
        let mut n_bits = 0;
        for t in first..=last + 1 {
            offsets.push(n_bits);
            n_bits += width(a, t) * width(b, t);
            if n_bits > 64 * limit {
                return None;
            }
        }
        let slot = |t: usize, i: usize, j: usize| {
            let (wa, wb) = (width(a, t), width(b, t));
            let i = if i == SITTING { wa - 1 } else { i };
            let j = if j == SITTING { wb - 1 } else { j };
            offsets[t - first] + i * wb + j
        };
        let mut seen = vec![0u64; n_bits.div_ceil(64)];
        let mut visit = |t: usize, i: usize, j: usize| {
            let bit = slot(t, i, j);
            let fresh = seen[bit / 64] & (1 << (bit % 64)) == 0;
            seen[bit / 64] |= 1 << (bit % 64);
            fresh
        };
        let mut visited = 0;
        let mut stack = Vec::new();
        let states_b = b.states_at(first);
        for i in a.states_at(first) {
            for &j in &states_b {
                if a.cell_of(first, i) != b.cell_of(first, j) && visit(first, i, j) {
                    stack.push((first, i, j));
                }
            }
        }
        while let Some((t, i, j)) = stack.pop() {
            if t > last {
                return Some(true);
            }
            visited += 1;
            if visited > limit {
                return None;
            }
            let (from_a, from_b) = (a.cell_of(t, i), b.cell_of(t, j));
            let next_b = b.moves(grid, t, j);
            for ni in a.moves(grid, t, i) {
                let to_a = a.cell_of(t + 1, ni);
                for &nj in &next_b {
                    let to_b = b.cell_of(t + 1, nj);
                    let clash = to_a == to_b || (to_a == from_b && to_b == from_a);
                    if !clash && visit(t + 1, ni, nj) {
                        stack.push((t + 1, ni, nj));
                    }
                }
            }
        }
        Some(false)
    }

    /// True when every optimal path makes its final arrival at or before `t`.
    pub(crate) fn all_arrive_by(&self, t: u32) -> bool {
        self.complete && self.levels.len() as u32 <= t + 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Agent, Cell, Grid};

    #[test]
    fn a_corridor_is_a_chain_and_an_open_room_is_not() {
        let grid = Grid::from_ascii("...\n.#.\n...").unwrap();
        let agent = Agent::new("a", Cell::new(0, 0), Cell::new(2, 2));
        let instance = Instance::new(grid.clone(), vec![agent]).unwrap();
        let table = ConstraintTable::new(instance.goal(0), []);
        let mdd = Mdd::build(&instance, 0, &table, 4);
        let id = |x, y| grid.id(Cell::new(x, y)).unwrap();
        assert_eq!(mdd.singleton(0), Some(id(0, 0)));
        assert_eq!(mdd.singleton(1), None, "two ways round the wall");
        assert_eq!(mdd.singleton(4), Some(id(2, 2)));
        assert_eq!(mdd.singleton(9), Some(id(2, 2)));
        assert!(mdd.all_arrive_by(4) && !mdd.all_arrive_by(3));
    }

    #[test]
    fn weighted_cells_make_the_cheap_detour_the_only_optimal_path() {
        let grid = Grid::from_ascii("...\n.9.\n...").unwrap();
        let agent = Agent::new("a", Cell::new(0, 1), Cell::new(2, 1));
        let instance = Instance::new(grid.clone(), vec![agent]).unwrap();
        let table = ConstraintTable::new(instance.goal(0), []);
        let cost = instance.single_agent_cost(0);
        assert_eq!(cost, 4);
        let mdd = Mdd::build(&instance, 0, &table, cost);
        assert_eq!(mdd.singleton(2), None, "over the top or under the bottom");
        assert_eq!(mdd.singleton(4), Some(grid.id(Cell::new(2, 1)).unwrap()));
    }
}
