//! The reservation table of planned paths and a space-time A* that plans one agent around them.
//!
//! [`Reservations`] records where every planned agent is at every time step (a hash of
//! `(time, cell)`), the times each cell is visited (for the goal test and for finding the agents
//! near a path), and the cells where an agent sits at its goal for good. [`SpaceTimeAstar`] plans
//! one agent so that it meets none of them: no shared cell at one time, no swap, never through a
//! parked agent, and it may only end at its goal once nobody passes there any more.
//!
//! Invariants: after the latest reserved time step (`horizon`) the world is static, so states
//! `(cell, t > horizon)` are keyed as `(cell, horizon + 1)`; the state space is finite and the
//! search terminates. The search keeps its buffers between calls (no allocation per step).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use rustc_hash::FxHashMap;

use super::clock::Clock;
use crate::plan::{CellId, Instance};

/// No agent.
const NONE: u32 = u32::MAX;

/// Where the planned agents are: by time and cell, by cell, and parked at their goals.
pub(super) struct Reservations {
    n_cells: u64,
    /// `time × n_cells + cell` → the agent there.
    occupied: FxHashMap<u64, u32>,
    /// Per cell: `(time, agent)` of every visit before the agent's final arrival.
    visits: Vec<Vec<(u32, u32)>>,
    /// Per cell: the time from which an agent sits there for good, or `u32::MAX`.
    parked_from: Vec<u32>,
    /// Per cell: the agent parked there, or `NONE`.
    parked_by: Vec<u32>,
    /// An upper bound on the latest reserved time step.
    horizon: u32,
}

impl Reservations {
    /// An empty table for `n_cells` cells.
    pub(super) fn new(n_cells: usize) -> Reservations {
        Reservations {
            n_cells: n_cells as u64,
            occupied: FxHashMap::default(),
            visits: vec![Vec::new(); n_cells],
            parked_from: vec![u32::MAX; n_cells],
            parked_by: vec![NONE; n_cells],
            horizon: 0,
        }
    }

    fn key(&self, t: u32, cell: CellId) -> u64 {
        u64::from(t) * self.n_cells + u64::from(cell.0)
    }

    /// Records `agent`'s path; it sits at the last cell for good.
    pub(super) fn add(&mut self, agent: usize, path: &[CellId]) {
        let last = path.len() - 1;
        for (t, &cell) in path.iter().enumerate() {
            let key = self.key(t as u32, cell);
            self.occupied.insert(key, agent as u32);
            if t < last {
                self.visits[cell.idx()].push((t as u32, agent as u32));
            }
        }
        let goal = path[last].idx();
        self.parked_from[goal] = last as u32;
        self.parked_by[goal] = agent as u32;
        self.horizon = self.horizon.max(last as u32);
    }

    /// Forgets `agent`'s path (which must be the one recorded).
    pub(super) fn remove(&mut self, agent: usize, path: &[CellId]) {
        let last = path.len() - 1;
        for (t, &cell) in path.iter().enumerate() {
            let key = self.key(t as u32, cell);
            self.occupied.remove(&key);
            if t < last {
                let list = &mut self.visits[cell.idx()];
                if let Some(i) = list.iter().position(|&v| v == (t as u32, agent as u32)) {
                    list.swap_remove(i);
                }
            }
        }
        let goal = path[last].idx();
        self.parked_from[goal] = u32::MAX;
        self.parked_by[goal] = NONE;
    }

    /// Tightens the horizon to the longest of `paths` (after removals it may only overestimate).
    pub(super) fn set_horizon<'a>(&mut self, paths: impl Iterator<Item = &'a Vec<CellId>>) {
        self.horizon = paths.map(|p| p.len() as u32 - 1).max().unwrap_or(0);
    }

    /// The agent in `cell` at `t`, moving or parked.
    fn at(&self, t: u32, cell: CellId) -> u32 {
        if self.parked_from[cell.idx()] <= t {
            return self.parked_by[cell.idx()];
        }
        self.occupied
            .get(&self.key(t, cell))
            .copied()
            .unwrap_or(NONE)
    }

    /// The last time anybody passes through `cell` (before parking elsewhere), if ever.
    fn last_visit(&self, cell: CellId) -> Option<u32> {
        self.visits[cell.idx()].iter().map(|&(t, _)| t).max()
    }

    /// The agents that pass through or park in `cell`.
    pub(super) fn agents_in(&self, cell: CellId, out: &mut Vec<usize>) {
        out.extend(self.visits[cell.idx()].iter().map(|&(_, a)| a as usize));
        if self.parked_by[cell.idx()] != NONE {
            out.push(self.parked_by[cell.idx()] as usize);
        }
    }
}

#[derive(Clone, Copy)]
struct Node {
    cell: CellId,
    t: u32,
    g: u64,
    parent: u32,
}

/// Space-time A* around a [`Reservations`] table, keeping its buffers between calls.
#[derive(Default)]
pub(super) struct SpaceTimeAstar {
    nodes: Vec<Node>,
    /// `(f, larger g first, insertion order)`.
    open: BinaryHeap<Reverse<(u64, Reverse<u64>, u32)>>,
    seen: FxHashMap<u64, u32>,
    /// States expanded over all calls.
    pub(super) expansions: u64,
    /// Searches run.
    pub(super) calls: u64,
    /// Per agent, the time steps it must wait at its start before it may move (empty: none).
    pub(super) release: Vec<u32>,
}

impl SpaceTimeAstar {
    /// The cheapest path of `agent` from its start to its goal that meets no reserved agent and
    /// never enters a cell flagged in `avoid` (empty: none), or `None` when there is none within
    /// `max_expansions` states or before the clock runs out.
    pub(super) fn plan(
        &mut self,
        instance: &Instance,
        agent: usize,
        table: &Reservations,
        avoid: &[bool],
        max_expansions: u64,
        clock: &Clock,
    ) -> Option<Vec<CellId>> {
        self.calls += 1;
        self.nodes.clear();
        self.open.clear();
        self.seen.clear();
        let grid = instance.grid();
        let n_cells = grid.n_cells() as u64;
        let goal = instance.goal(agent);
        let weight = instance.priority(agent);
        // The goal may end the path only after everybody else has passed it.
        let earliest_end = table.last_visit(goal).map_or(0, |t| t + 1);
        let release = self.release.get(agent).copied().unwrap_or(0);
        // Every step until `earliest_end` costs at least this: the bound keeps the search from
        // sweeping the whole space-time of cheap waits when a goal is passed late.
        let step_floor = weight * u64::from(grid.min_cost());
        let bound = |h: u64, t: u32| h.max(step_floor * u64::from(earliest_end.saturating_sub(t)));
        // Past the horizon (and the release) the world is static; see the module invariants.
        let cap = table.horizon.max(release) + 1;
        let key = |cell: CellId, t: u32| u64::from(t.min(cap)) * n_cells + u64::from(cell.0);
        let start = instance.start(agent);
        let h0 = instance.h(agent, start)?;
        self.nodes.push(Node {
            cell: start,
            t: 0,
            g: 0,
            parent: NONE,
        });
        self.seen.insert(key(start, 0), 0);
        self.open.push(Reverse((bound(h0, 0), Reverse(0), 0)));
        let mut expanded = 0u64;
        while let Some(Reverse((_, _, idx))) = self.open.pop() {
            let node = self.nodes[idx as usize];
            if node.cell == goal && node.t >= earliest_end {
                self.expansions += expanded;
                return Some(self.path_to(idx));
            }
            expanded += 1;
            if expanded > max_expansions || (expanded.is_multiple_of(1024) && clock.out()) {
                break;
            }
            let t1 = node.t + 1;
            let stay = std::iter::once(node.cell);
            // A machine released only at `release` may not leave its start before then.
            let moves = if node.t < release {
                &[][..]
            } else {
                grid.neighbours(node.cell)
            };
            for next in stay.chain(moves.iter().copied()) {
                if !avoid.is_empty() && avoid[next.idx()] {
                    continue;
                }
                if table.at(t1, next) != NONE {
                    continue;
                }
                if next != node.cell {
                    let there = table.at(node.t, next);
                    if there != NONE && table.at(t1, node.cell) == there {
                        continue;
                    }
                }
                let Some(h) = instance.h(agent, next) else {
                    continue;
                };
                let g = node.g + weight * grid.free_cost(next);
                let k = key(next, t1);
                if let Some(&old) = self.seen.get(&k)
                    && self.nodes[old as usize].g <= g
                {
                    continue;
                }
                let id = self.nodes.len() as u32;
                self.nodes.push(Node {
                    cell: next,
                    t: t1,
                    g,
                    parent: idx,
                });
                self.seen.insert(k, id);
                self.open.push(Reverse((g + bound(h, t1), Reverse(g), id)));
            }
        }
        self.expansions += expanded;
        None
    }

    fn path_to(&mut self, mut idx: u32) -> Vec<CellId> {
        let mut path = Vec::with_capacity(self.nodes[idx as usize].t as usize + 1);
        while idx != NONE {
            let node = self.nodes[idx as usize];
            path.push(node.cell);
            idx = node.parent;
        }
        path.reverse();
        path
    }
}

/// The cost of `agent` following `path`: its priority times the step cost of every cell entered
/// or stayed in after time 0.
pub(super) fn path_cost(instance: &Instance, agent: usize, path: &[CellId]) -> u64 {
    let grid = instance.grid();
    let steps: u64 = path.iter().skip(1).map(|&c| grid.free_cost(c)).sum();
    steps * instance.priority(agent)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::Cell;
    use crate::plan::instance::fixture::instance;

    #[test]
    fn waits_for_a_reserved_agent_and_never_swaps() {
        // A corridor with one siding: a0 goes left to right, a1 right to left.
        let inst = instance("....\n.#.#", &[((0, 0), (3, 0)), ((3, 0), (0, 0))]);
        let mut table = Reservations::new(inst.grid().n_cells());
        let mut astar = SpaceTimeAstar::default();
        let clock = Clock::unlimited();
        let first = astar.plan(&inst, 0, &table, &[], u64::MAX, &clock).unwrap();
        assert_eq!(first.len(), 4);
        // A search that succeeds counts its states too: the start and the two cells after it.
        assert_eq!(astar.expansions, 3);
        table.add(0, &first);
        let second = astar.plan(&inst, 1, &table, &[], u64::MAX, &clock).unwrap();
        // a1 must step into the siding at (2, 1) and let a0 pass.
        assert!(second.contains(&inst.grid().id(Cell::new(2, 1)).unwrap()));
        let paths = [first, second];
        let cells: Vec<Vec<Cell>> = paths
            .iter()
            .map(|p| p.iter().map(|&c| inst.grid().cell(c)).collect())
            .collect();
        crate::plan::validate(&inst, &cells).unwrap();
        table.remove(0, &paths[0]);
        table.set_horizon(std::iter::empty());
        assert_eq!(table.at(1, paths[0][1]), NONE);
    }

    #[test]
    fn a_parked_agent_on_the_only_way_makes_the_search_fail() {
        let inst = instance("...", &[((1, 0), (1, 0)), ((0, 0), (2, 0))]);
        let mut table = Reservations::new(inst.grid().n_cells());
        table.add(0, &[inst.start(0)]);
        let mut astar = SpaceTimeAstar::default();
        assert!(
            astar
                .plan(&inst, 1, &table, &[], u64::MAX, &Clock::unlimited())
                .is_none()
        );
    }
}
