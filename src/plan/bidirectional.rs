//! Bidirectional A* (the paper's search for the initial, unconstrained paths): one cheapest path
//! from an agent's start to its goal, ignoring time and the other agents, without a distance
//! table.
//!
//! A forward A* from the start and a backward A* from the goal (both guided by the Manhattan
//! distance × the cheapest step cost, admissible and consistent) take turns, the side with the
//! smaller open list first. Each time a node is reached from both sides the meeting cost `μ` may
//! improve. The search stops once the least `f` of either open list is at least `μ`: every
//! cheaper path would still have a node on both lists with `f` below its cost, so none exists.
//! Moving into a cell costs that cell, so the backward search pays a cell's cost when it steps
//! *out* of it towards the start.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::instance::UNREACHABLE;
use super::{CellId, Grid};

/// The cheapest path from `start` to `goal` (cells, and its cost without priority), or `None`
/// when the goal cannot be reached.
pub(crate) fn cheapest_path(
    grid: &Grid,
    start: CellId,
    goal: CellId,
) -> Option<(Vec<CellId>, u64)> {
    if start == goal {
        return Some((vec![start], 0));
    }
    let width = grid.width();
    let min_cost = u64::from(grid.min_cost());
    let manhattan = |a: CellId, b: CellId| {
        let (ax, ay) = (a.0 % width, a.0 / width);
        let (bx, by) = (b.0 % width, b.0 / width);
        u64::from(ax.abs_diff(bx) + ay.abs_diff(by)) * min_cost
    };
    let n = grid.n_cells();
    // Side 0 searches from the start (g = cost of the cells entered after the start), side 1
    // from the goal (g = cost of the cells entered after this one, the goal's included).
    let mut g = [vec![u64::MAX; n], vec![u64::MAX; n]];
    let mut parent = [vec![UNREACHABLE; n], vec![UNREACHABLE; n]];
    let mut closed = [vec![false; n], vec![false; n]];
    // (f, larger g first, cell): ties on f go deeper.
    type Entry = Reverse<(u64, Reverse<u64>, u32)>;
    let mut open: [BinaryHeap<Entry>; 2] = [BinaryHeap::new(), BinaryHeap::new()];
    let target = [goal, start];
    for (side, from) in [(0, start), (1, goal)] {
        g[side][from.idx()] = 0;
        open[side].push(Reverse((manhattan(from, target[side]), Reverse(0), from.0)));
    }
    let mut best: Option<(u64, CellId)> = None;
    loop {
        // Drop stale entries so the tops are the true least f of each side.
        for side in 0..2 {
            while let Some(&Reverse((_, _, cell))) = open[side].peek() {
                if closed[side][cell as usize] {
                    open[side].pop();
                } else {
                    break;
                }
            }
        }
        let top = |side: usize| open[side].peek().map(|&Reverse((f, _, _))| f);
        let (Some(f0), Some(f1)) = (top(0), top(1)) else {
            break;
        };
        if best.is_some_and(|(mu, _)| f0.max(f1) >= mu) {
            break;
        }
        let side = usize::from(open[1].len() < open[0].len());
        let Some(Reverse((_, _, raw))) = open[side].pop() else {
            break;
        };
        let cell = CellId(raw);
        closed[side][cell.idx()] = true;
        let here = g[side][cell.idx()];
        for &next in grid.neighbours(cell) {
            // Forward: entering `next` costs `next`; backward: leaving `next` for `cell` costs
            // `cell`.
            let step = if side == 0 {
                grid.free_cost(next)
            } else {
                grid.free_cost(cell)
            };
            let ng = here + step;
            if ng < g[side][next.idx()] {
                g[side][next.idx()] = ng;
                parent[side][next.idx()] = cell.0;
                open[side].push(Reverse((
                    ng + manhattan(next, target[side]),
                    Reverse(ng),
                    next.0,
                )));
                let other = g[1 - side][next.idx()];
                if other != u64::MAX && best.is_none_or(|(mu, _)| ng + other < mu) {
                    best = Some((ng + other, next));
                }
            }
        }
    }
    let (cost, meet) = best?;
    let mut cells = vec![meet];
    let mut at = meet;
    while at != start {
        at = CellId(parent[0][at.idx()]);
        cells.push(at);
    }
    cells.reverse();
    let mut at = meet;
    while at != goal {
        at = CellId(parent[1][at.idx()]);
        cells.push(at);
    }
    Some((cells, cost))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Agent, Cell, Instance};

    #[test]
    fn paths_are_as_cheap_as_the_distance_tables_say() {
        let grid = Grid::from_ascii("..#...\n.9#.3.\n...#..\n.#....\n..4..#").unwrap();
        let free: Vec<CellId> = (0..grid.n_cells() as u32)
            .map(CellId)
            .filter(|&c| grid.cost(c).is_some())
            .collect();
        for &s in &free {
            for &t in &free {
                let agent = Agent::new("a", grid.cell(s), grid.cell(t));
                let instance = Instance::new(grid.clone(), vec![agent]).unwrap();
                let (cells, cost) = cheapest_path(&grid, s, t).unwrap();
                assert_eq!(cost, instance.single_agent_cost(0), "{s:?} → {t:?}");
                assert_eq!((cells[0], *cells.last().unwrap()), (s, t));
                let walked: u64 = cells[1..].iter().map(|&c| grid.free_cost(c)).sum();
                assert_eq!(walked, cost);
                assert!(cells.windows(2).all(|w| grid.adjacent(w[0], w[1])));
            }
        }
        let walled = Grid::from_ascii(".#.").unwrap();
        let id = |x| walled.id(Cell::new(x, 0)).unwrap();
        assert!(cheapest_path(&walled, id(0), id(2)).is_none());
    }
}
