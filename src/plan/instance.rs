//! [`Agent`] and [`Instance`]: a validated planning problem with its distance tables.
//!
//! Invariants of an [`Instance`]: at least one agent; every start and goal is a free cell; no two
//! agents share a start or a goal; every priority is ≥ 1; every goal is reachable from its start.
//! The distance table of each agent (exact cost-to-goal, ignoring other agents) is computed once,
//! here, and serves as the admissible heuristic of every search.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap, VecDeque};
use std::sync::OnceLock;

use super::{Cell, CellId, Grid, PlanError};

/// A machine: where it starts, where it must go, and how much each of its steps weighs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Agent {
    /// A name for messages and output.
    pub name: String,
    /// The start cell.
    pub start: Cell,
    /// The goal cell; the agent stays there after its final arrival.
    pub goal: Cell,
    /// The priority `P ≥ 1`: each step costs `P × cost(cell entered or stayed in)`.
    pub priority: u32,
}

impl Agent {
    /// An agent with priority 1.
    pub fn new(name: impl Into<String>, start: Cell, goal: Cell) -> Agent {
        Agent {
            name: name.into(),
            start,
            goal,
            priority: 1,
        }
    }
}

/// A validated planning problem: a grid, its agents, and per-agent distance tables.
#[derive(Clone, Debug)]
pub struct Instance {
    grid: Grid,
    agents: Vec<Agent>,
    starts: Vec<CellId>,
    goals: Vec<CellId>,
    /// The agent whose goal each goal cell is (goals are distinct).
    goal_of: HashMap<CellId, usize>,
    /// `dist[i][c]`: the cheapest cost (unweighted by priority) from cell `c` to agent `i`'s goal.
    dist: Vec<Vec<u32>>,
    /// `times[i][c]`: the fewest steps from agent `i`'s start to cell `c`, built when first asked
    /// (symmetry reasoning needs the earliest time an agent can be somewhere).
    times: Vec<OnceLock<Vec<u32>>>,
}

/// Marks cells from which the goal cannot be reached.
pub(crate) const UNREACHABLE: u32 = u32::MAX;

impl Instance {
    /// Validates `agents` on `grid` and computes their distance tables.
    ///
    /// # Errors
    /// [`PlanError::NoAgents`], [`PlanError::BadCell`], [`PlanError::Shared`],
    /// [`PlanError::ZeroPriority`] or [`PlanError::Unreachable`], naming the agent.
    pub fn new(grid: Grid, agents: Vec<Agent>) -> Result<Instance, PlanError> {
        if agents.is_empty() {
            return Err(PlanError::NoAgents);
        }
        let mut starts = Vec::with_capacity(agents.len());
        let mut goals = Vec::with_capacity(agents.len());
        let mut start_of: HashMap<CellId, usize> = HashMap::new();
        let mut goal_of: HashMap<CellId, usize> = HashMap::new();
        for (i, agent) in agents.iter().enumerate() {
            if agent.priority == 0 {
                return Err(PlanError::ZeroPriority {
                    agent: i,
                    name: agent.name.clone(),
                });
            }
            for (what, cell, seen) in [
                ("start", agent.start, &mut start_of),
                ("goal", agent.goal, &mut goal_of),
            ] {
                let bad = |problem| PlanError::BadCell {
                    agent: i,
                    name: agent.name.clone(),
                    what,
                    cell,
                    problem,
                };
                let id = grid.id(cell).ok_or_else(|| bad("outside the grid"))?;
                if grid.cost(id).is_none() {
                    return Err(bad("blocked"));
                }
                if let Some(&first) = seen.get(&id) {
                    return Err(PlanError::Shared {
                        first,
                        first_name: agents[first].name.clone(),
                        second: i,
                        second_name: agent.name.clone(),
                        what,
                        cell,
                    });
                }
                seen.insert(id, i);
                if what == "start" {
                    starts.push(id);
                } else {
                    goals.push(id);
                }
            }
        }
        let mut tables: HashMap<CellId, usize> = HashMap::new();
        let mut dist: Vec<Vec<u32>> = Vec::with_capacity(agents.len());
        for (i, agent) in agents.iter().enumerate() {
            let table = match tables.get(&goals[i]) {
                Some(&j) => dist[j].clone(),
                None => reverse_dijkstra(&grid, goals[i]),
            };
            tables.insert(goals[i], i);
            if table[starts[i].idx()] == UNREACHABLE {
                return Err(PlanError::Unreachable {
                    agent: i,
                    name: agent.name.clone(),
                    start: agent.start,
                    goal: agent.goal,
                });
            }
            dist.push(table);
        }
        Ok(Instance {
            times: (0..agents.len()).map(|_| OnceLock::new()).collect(),
            grid,
            agents,
            starts,
            goals,
            goal_of,
            dist,
        })
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The agents, in input order.
    pub fn agents(&self) -> &[Agent] {
        &self.agents
    }

    /// The number of agents.
    pub fn n_agents(&self) -> usize {
        self.agents.len()
    }

    pub(crate) fn start(&self, agent: usize) -> CellId {
        self.starts[agent]
    }

    pub(crate) fn goal(&self, agent: usize) -> CellId {
        self.goals[agent]
    }

    /// The agent whose goal `cell` is, if any.
    pub(crate) fn goal_owner(&self, cell: CellId) -> Option<usize> {
        self.goal_of.get(&cell).copied()
    }

    pub(crate) fn priority(&self, agent: usize) -> u64 {
        u64::from(self.agents[agent].priority)
    }

    /// The exact cost from `cell` to the agent's goal, weighted by its priority, ignoring others;
    /// `None` when the goal cannot be reached from `cell`.
    pub(crate) fn h(&self, agent: usize, cell: CellId) -> Option<u64> {
        let d = self.dist[agent][cell.idx()];
        (d != UNREACHABLE).then(|| u64::from(d) * self.priority(agent))
    }

    /// The earliest time step the agent can be in `cell` (fewest steps from its start, ignoring
    /// costs and other agents); [`UNREACHABLE`] when it cannot get there.
    pub(crate) fn earliest(&self, agent: usize, cell: CellId) -> u32 {
        self.times[agent].get_or_init(|| bfs_steps(&self.grid, self.starts[agent], |_| true))
            [cell.idx()]
    }

    /// The agent's cost with no other agent around: a lower bound on its cost in any plan.
    pub fn single_agent_cost(&self, agent: usize) -> u64 {
        u64::from(self.dist[agent][self.starts[agent].idx()]) * self.priority(agent)
    }
}

/// The fewest steps from `from` to every cell, through free cells `passable` accepts
/// ([`UNREACHABLE`] elsewhere).
pub(crate) fn bfs_steps(grid: &Grid, from: CellId, passable: impl Fn(CellId) -> bool) -> Vec<u32> {
    let mut steps = vec![UNREACHABLE; grid.n_cells()];
    steps[from.idx()] = 0;
    let mut queue = VecDeque::from([from]);
    while let Some(cell) = queue.pop_front() {
        let next = steps[cell.idx()] + 1;
        for &to in grid.neighbours(cell) {
            if steps[to.idx()] == UNREACHABLE && passable(to) {
                steps[to.idx()] = next;
                queue.push_back(to);
            }
        }
    }
    steps
}

/// The cheapest cost from every cell to `goal`, where each step costs the cell it enters.
fn reverse_dijkstra(grid: &Grid, goal: CellId) -> Vec<u32> {
    let mut dist = vec![UNREACHABLE; grid.n_cells()];
    let mut heap = BinaryHeap::new();
    dist[goal.idx()] = 0;
    heap.push(Reverse((0u32, goal)));
    while let Some(Reverse((d, cell))) = heap.pop() {
        if d > dist[cell.idx()] {
            continue;
        }
        // Stepping from a neighbour into `cell` costs `cell`'s step cost.
        let step = grid.cost(cell).unwrap_or(0);
        for &from in grid.neighbours(cell) {
            let nd = d.saturating_add(step);
            if nd < dist[from.idx()] {
                dist[from.idx()] = nd;
                heap.push(Reverse((nd, from)));
            }
        }
    }
    dist
}

/// A fixture the planning modules' unit tests share.
#[cfg(test)]
pub(crate) mod fixture {
    use super::{Agent, Instance};
    use crate::plan::{Cell, Grid};

    /// A trip: start and goal, each `(x, y)`.
    pub(crate) type Trip = ((u32, u32), (u32, u32));

    /// Agents `a0`, `a1`, … on these trips, on the grid drawn by `rows` (a test's own map, so
    /// a bad one is the test's bug: it panics).
    pub(crate) fn instance(rows: &str, trips: &[Trip]) -> Instance {
        let agents = trips
            .iter()
            .enumerate()
            .map(|(i, &((sx, sy), (gx, gy)))| {
                Agent::new(format!("a{i}"), Cell::new(sx, sy), Cell::new(gx, gy))
            })
            .collect();
        Instance::new(Grid::from_ascii(rows).unwrap(), agents).unwrap()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid::from_ascii("..#.\n.9..\n....").unwrap()
    }

    #[test]
    fn distances_are_weighted_by_cell_and_priority() {
        let mut agent = Agent::new("a", Cell::new(0, 0), Cell::new(3, 0));
        agent.priority = 2;
        let instance = Instance::new(grid(), vec![agent]).unwrap();
        // (0,0) → (0,1) → (0,2) → (1,2) → (2,2) → (2,1) → (3,1) → (3,0): 7 unit steps.
        assert_eq!(instance.single_agent_cost(0), 14);
    }

    #[test]
    fn bad_agents_are_named() {
        let a = Agent::new("a", Cell::new(0, 0), Cell::new(3, 0));
        let on_wall = Agent::new("w", Cell::new(2, 0), Cell::new(3, 2));
        let err = Instance::new(grid(), vec![a.clone(), on_wall]).unwrap_err();
        assert!(
            matches!(
                err,
                PlanError::BadCell {
                    agent: 1,
                    what: "start",
                    ..
                }
            ),
            "{err}"
        );
        let twin = Agent::new("b", Cell::new(1, 0), Cell::new(3, 0));
        let err = Instance::new(grid(), vec![a.clone(), twin]).unwrap_err();
        assert!(matches!(
            err,
            PlanError::Shared {
                first: 0,
                second: 1,
                what: "goal",
                ..
            }
        ));
        let outside = Agent::new("o", Cell::new(9, 0), Cell::new(3, 2));
        assert!(matches!(
            Instance::new(grid(), vec![outside]),
            Err(PlanError::BadCell {
                problem: "outside the grid",
                ..
            })
        ));
        let walled = Grid::from_ascii(".#.").unwrap();
        let far = Agent::new("f", Cell::new(0, 0), Cell::new(2, 0));
        assert!(matches!(
            Instance::new(walled, vec![far]),
            Err(PlanError::Unreachable { .. })
        ));
        let mut lazy = a;
        lazy.priority = 0;
        assert!(matches!(
            Instance::new(grid(), vec![lazy]),
            Err(PlanError::ZeroPriority { .. })
        ));
        assert!(matches!(
            Instance::new(grid(), vec![]),
            Err(PlanError::NoAgents)
        ));
    }
}
