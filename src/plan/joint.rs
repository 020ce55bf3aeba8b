//! Joint-state A* for a few agents: exact and complete where CBS is neither quick nor sure.
//!
//! Why: CBS resolves a conflict by one constraint at a time. Where the step costs differ, and
//! one agent's goal lies in a corridor another must cross, it raises its bound by one cost
//! unit per split and may need tens of thousands of CT nodes for two agents on a 4 × 3 grid;
//! where the agents cannot get past each other at all (a swap at the end of a dead end) its
//! tree is infinite and it runs to the deadline. A search over the agents' joint states, when
//! there are two to four of them, settles both: it ends with the optimum or with the proof that
//! none exists.
//!
//! The state is every agent's cell and which agents have made their final arrival (a free,
//! timeless move for an agent on its goal; it then stays there for good), so the space is finite
//! and time-free: step costs do not depend on the time. The heuristic is the sum of the agents'
//! exact distance tables, consistent, so the first goal state popped is optimal and the `f` of
//! the node popped is a lower bound all along.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::time::Instant;

use super::grid::CellId;
use super::hash::FxMap;
use super::low_level::Path;
use super::{Halt, HaltReason, Instance, PlanError};

/// The most agents a joint search takes: each step tries every combination of their moves (up
/// to 5^4 = 625), and the reachable states grow as the number of cells to that power. Four,
/// because on tiny weighted grids CBS cannot finish some groups of four either (17 of 4 954
/// solvable random cases within 2 000 CT nodes); on a large map, where [`MAX_STATES`] can be
/// too few for four, the search gives up within a fraction of a second.
pub(crate) const MAX_AGENTS: usize = 4;

/// Joint states a search may store before it gives up (about 80 bytes each with their table
/// and queue entries, so some 40 MB): beyond this CBS, which does not store the product of the
/// agents' cells, is the better bet.
pub(crate) const MAX_STATES: usize = 1 << 19;

/// CT nodes CBS may expand on at most [`MAX_AGENTS`] agents before the joint search takes
/// them: most such searches finish within a few nodes, and CBS's paths can break ties (by the
/// other agents' paths, by focal search's count of conflicts) where the joint search cannot.
pub(crate) const CBS_NODES_FIRST: u64 = 64;

/// How often (in expansions) the deadline is read.
const CLOCK_EVERY: usize = 1 << 10;

/// The agents' cells (unused slots `u32::MAX`) and, a bit per agent, who has finished.
type Key = ([u32; MAX_AGENTS], u8);

struct Node {
    key: Key,
    g: u64,
    /// The node this one was reached from (`u32::MAX` at the start).
    parent: u32,
}

/// The optimal plan of `agents` (at most [`MAX_AGENTS`]) alone, one path each in their order;
/// `Ok(None)` when it would take more than [`MAX_STATES`] states.
///
/// # Errors
/// [`PlanError::Infeasible`] when no plan of them exists, and [`PlanError::Halted`] when `halt`'s
/// deadline passes first, with the `f` reached as the lower bound. (`halt`'s CT-node budget does
/// not apply: this search has none.)
pub(crate) fn solve(
    instance: &Instance,
    agents: &[usize],
    halt: &Halt,
) -> Result<Option<Vec<Path>>, PlanError> {
    assert!(
        !agents.is_empty() && agents.len() <= MAX_AGENTS,
        "joint search of {} agents",
        agents.len()
    );
    let n = agents.len();
    let all = (1u8 << n) - 1;
    let grid = instance.grid();
    let goals: Vec<u32> = agents.iter().map(|&a| instance.goal(a).0).collect();
    // The distance tables are exact, so an agent with no path to its goal has none here either.
    let h = |key: &Key| -> Option<u64> {
        let mut sum = 0;
        for (i, &agent) in agents.iter().enumerate() {
            if key.1 & (1 << i) == 0 {
                sum += instance.h(agent, CellId(key.0[i]))?;
            }
        }
        Some(sum)
    };
    let mut start = [u32::MAX; MAX_AGENTS];
    for (slot, &agent) in start.iter_mut().zip(agents) {
        *slot = instance.start(agent).0;
    }
    let start: Key = (start, 0);
    let Some(h0) = h(&start) else {
        return Err(PlanError::Infeasible);
    };
    let mut nodes = vec![Node {
        key: start,
        g: 0,
        parent: u32::MAX,
    }];
    let mut best: FxMap<Key, u32> = FxMap::default();
    best.insert(start, 0);
    // Least f first, then the deepest (most cost spent), then the oldest: deterministic.
    let mut open = BinaryHeap::from([Reverse((h0, Reverse(0u64), 0u32))]);
    let mut moves: Vec<Vec<u32>> = vec![Vec::with_capacity(5); n];
    let mut popped = 0usize;
    while let Some(Reverse((f, Reverse(g), id))) = open.pop() {
        let node = &nodes[id as usize];
        if node.g != g {
            continue; // reached more cheaply since it was queued
        }
        let key = node.key;
        if key.1 == all {
            return Ok(Some(paths_to(instance, agents, &nodes, id)));
        }
        popped += 1;
        if popped.is_multiple_of(CLOCK_EVERY) && halt.deadline.is_some_and(|d| Instant::now() >= d)
        {
            return Err(PlanError::Halted {
                reason: HaltReason::Deadline,
                lower_bound: f,
                upper_bound: None,
                runtime_s: 0.0,
                stats: None,
            });
        }
        let mut next: Vec<(Key, u64)> = Vec::new();
        // Finishing is free and takes no time.
        for (i, &goal) in goals.iter().enumerate() {
            if key.1 & (1 << i) == 0 && key.0[i] == goal {
                next.push(((key.0, key.1 | (1 << i)), g));
            }
        }
        // One time step: each agent that has not finished moves or waits.
        for (i, options) in moves.iter_mut().enumerate() {
            options.clear();
            options.push(key.0[i]);
            if key.1 & (1 << i) == 0 {
                options.extend(grid.neighbours(CellId(key.0[i])).iter().map(|c| c.0));
            }
        }
        let mut choice = [0usize; MAX_AGENTS];
        'combinations: loop {
            let mut to = [u32::MAX; MAX_AGENTS];
            for i in 0..n {
                to[i] = moves[i][choice[i]];
            }
            if allowed(&key.0, &to, n) {
                let mut step = 0;
                for (i, &agent) in agents.iter().enumerate() {
                    if key.1 & (1 << i) == 0 {
                        step += instance.priority(agent) * grid.free_cost(CellId(to[i]));
                    }
                }
                next.push(((to, key.1), g + step));
            }
            for i in 0..n {
                choice[i] += 1;
                if choice[i] < moves[i].len() {
                    continue 'combinations;
                }
                choice[i] = 0;
            }
            break;
        }
        for (to, cost) in next {
            let Some(h_to) = h(&to) else { continue };
            match best.get(&to) {
                Some(&old) if nodes[old as usize].g <= cost => continue,
                Some(&old) => {
                    let node = &mut nodes[old as usize];
                    (node.g, node.parent) = (cost, id);
                    open.push(Reverse((cost + h_to, Reverse(cost), old)));
                }
                None => {
                    if nodes.len() >= MAX_STATES {
                        return Ok(None);
                    }
                    let new = nodes.len() as u32;
                    nodes.push(Node {
                        key: to,
                        g: cost,
                        parent: id,
                    });
                    best.insert(to, new);
                    open.push(Reverse((cost + h_to, Reverse(cost), new)));
                }
            }
        }
    }
    Err(PlanError::Infeasible)
}

/// Whether the agents may go from `from` to `to` in one step: no two in one cell, no two
/// swapping.
fn allowed(from: &[u32; MAX_AGENTS], to: &[u32; MAX_AGENTS], n: usize) -> bool {
    for i in 0..n {
        for j in i + 1..n {
            if to[i] == to[j] || (to[i] == from[j] && to[j] == from[i]) {
                return false;
            }
        }
    }
    true
}

/// Each agent's path to the goal node `id`: its cell at every time step up to its finish.
fn paths_to(instance: &Instance, agents: &[usize], nodes: &[Node], id: u32) -> Vec<Path> {
    let mut chain = Vec::new();
    let mut at = id;
    while at != u32::MAX {
        chain.push(&nodes[at as usize]);
        at = nodes[at as usize].parent;
    }
    chain.reverse();
    let grid = instance.grid();
    let mut paths: Vec<Path> = agents
        .iter()
        .map(|&a| Path {
            cells: vec![instance.start(a)],
            cost: 0,
        })
        .collect();
    for pair in chain.windows(2) {
        let (before, after) = (&pair[0].key, &pair[1].key);
        if before.1 != after.1 {
            continue; // a finish: no time passes
        }
        for (i, path) in paths.iter_mut().enumerate() {
            if before.1 & (1 << i) == 0 {
                let cell = CellId(after.0[i]);
                path.cells.push(cell);
                path.cost += instance.priority(agents[i]) * grid.free_cost(cell);
            }
        }
    }
    paths
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::instance::fixture::instance;
    use crate::plan::{Agent, Cell, Grid};

    fn no_halt() -> Halt {
        Halt {
            deadline: None,
            max_expansions: None,
        }
    }

    /// The optimal SOC of `agents`, checked by the independent validator.
    fn soc(inst: &Instance, agents: &[usize]) -> u64 {
        let paths = solve(inst, agents, &no_halt()).unwrap().unwrap();
        let grid = inst.grid();
        let cells: Vec<Vec<Cell>> = paths
            .iter()
            .map(|p| p.cells.iter().map(|&c| grid.cell(c)).collect())
            .collect();
        let checked = crate::plan::validate(inst, &cells).unwrap();
        assert_eq!(checked.soc, paths.iter().map(|p| p.cost).sum::<u64>());
        checked.soc
    }

    #[test]
    fn two_agents_pass_at_a_side_pocket() {
        // a steps into the pocket at (1, 1) and out behind b: 3 + 2 for a, 3 for b.
        let inst = instance("....\n#.##", &[((0, 0), (3, 0)), ((3, 0), (0, 0))]);
        assert_eq!(soc(&inst, &[0, 1]), 8);
    }

    #[test]
    fn three_agents_and_a_sitter_on_a_weighted_grid() {
        // Weighted costs through `Grid::new`: the middle row is dear, so the agents queue on
        // the top row where they can.
        let costs = [1, 1, 1, 1, 5, 5, 5, 5, 1, 1, 1, 1].map(Some).to_vec();
        let agents = vec![
            Agent::new("a", Cell::new(0, 0), Cell::new(3, 0)),
            Agent::new("b", Cell::new(3, 0), Cell::new(0, 0)),
            Agent::new("c", Cell::new(1, 2), Cell::new(1, 0)),
        ];
        let inst = Instance::new(Grid::new(4, 3, costs).unwrap(), agents).unwrap();
        let joint = soc(&inst, &[0, 1, 2]);
        let cbs = crate::plan::solve(&inst, &crate::plan::Options::plain()).unwrap();
        assert_eq!(joint, cbs.soc);
    }

    #[test]
    fn a_swap_in_a_dead_end_is_infeasible() {
        let inst = instance("...", &[((0, 0), (2, 0)), ((2, 0), (0, 0))]);
        assert!(matches!(
            solve(&inst, &[0, 1], &no_halt()),
            Err(PlanError::Infeasible)
        ));
    }
}
