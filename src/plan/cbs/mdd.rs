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
