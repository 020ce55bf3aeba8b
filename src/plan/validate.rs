//! [`validate`]: an independent checker for a plan, sharing no code with the searches.
//!
//! It checks the paths exactly against the problem statement: each path starts at the agent's
//! start and ends at its goal; every move goes to a 4-neighbour or waits; no path touches a
//! blocked cell or leaves the grid; no two agents are in one cell at one time or swap cells in one
//! step, where an agent counts as sitting at its goal forever after its path ends. It then
//! recomputes each agent's cost (`P × Σ cost(path[t])` for `t = 1 ..= final arrival`).

use std::collections::HashMap;

use super::{Cell, Instance};

/// The costs of a valid plan, recomputed from its paths.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Cost {
    /// Each agent's cost, in input order.
    pub per_agent: Vec<u64>,
    /// Each agent's final arrival time.
    pub arrivals: Vec<usize>,
    /// The sum of costs.
    pub soc: u64,
    /// The latest final arrival.
    pub makespan: usize,
}

/// Why a plan is invalid; every variant names the agent(s) and the time step.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ValidationError {
    /// Not one path per agent.
    #[error("expected {expected} paths, one per agent, found {found}")]
    PathCount {
        /// Agents.
        expected: usize,
        /// Paths.
        found: usize,
    },
    /// An empty path.
    #[error("agent {agent}: the path is empty")]
    EmptyPath {
        /// Agent index.
        agent: usize,
    },
    /// The path does not start at the start.
    #[error("agent {agent}: the path starts at {found}, expected the start {expected}")]
    WrongStart {
        /// Agent index.
        agent: usize,
        /// The start.
        expected: Cell,
        /// `path[0]`.
        found: Cell,
    },
    /// The path does not end at the goal.
    #[error("agent {agent}: the path ends at {found}, expected the goal {expected}")]
    WrongGoal {
        /// Agent index.
        agent: usize,
        /// The goal.
        expected: Cell,
        /// The last cell.
        found: Cell,
    },
    /// A cell outside the grid or blocked.
    #[error("agent {agent}: at time {time} it is on {cell}, which is blocked or outside the grid")]
    Blocked {
        /// Agent index.
        agent: usize,
        /// Time step.
        time: usize,
        /// The cell.
        cell: Cell,
    },
    /// A jump between cells that are not neighbours.
    #[error("agent {agent}: moves from {from} to {to} at time {time}, which are not neighbours")]
    Jump {
        /// Agent index.
        agent: usize,
        /// Arrival time of the move.
        time: usize,
        /// From.
        from: Cell,
        /// To.
        to: Cell,
    },
    /// Two agents in one cell at one time.
    #[error("agents {first} and {second} are both on {cell} at time {time}")]
    VertexConflict {
        /// The lower agent index.
        first: usize,
        /// The higher agent index.
        second: usize,
        /// The cell.
        cell: Cell,
        /// Time step.
        time: usize,
    },
    /// Two agents swapping cells in one step.
    #[error("agents {first} and {second} swap {from} and {to} arriving at time {time}")]
    SwapConflict {
        /// One agent.
        first: usize,
        /// The other agent.
        second: usize,
        /// Where `first` comes from.
        from: Cell,
        /// Where `first` goes.
        to: Cell,
        /// Arrival time.
        time: usize,
    },
}

/// Checks `paths` (one per agent, `path[t]` for `t = 0 ..= arrival`) against `instance`.
///
/// # Errors
/// The first [`ValidationError`] found, agents checked in order, then conflicts in time order.
pub fn validate(instance: &Instance, paths: &[Vec<Cell>]) -> Result<Cost, ValidationError> {
    let agents = instance.agents();
    let grid = instance.grid();
    if paths.len() != agents.len() {
        return Err(ValidationError::PathCount {
            expected: agents.len(),
            found: paths.len(),
        });
    }
    let free =
        |c: Cell| c.x < grid.width() && c.y < grid.height() && grid_cost(instance, c).is_some();
    let mut per_agent = Vec::with_capacity(paths.len());
    let mut arrivals = Vec::with_capacity(paths.len());
    for (agent, (path, spec)) in paths.iter().zip(agents).enumerate() {
        let (Some(&first), Some(&last)) = (path.first(), path.last()) else {
            return Err(ValidationError::EmptyPath { agent });
        };
        if first != spec.start {
            return Err(ValidationError::WrongStart {
                agent,
                expected: spec.start,
                found: first,
            });
        }
        if last != spec.goal {
            return Err(ValidationError::WrongGoal {
                agent,
                expected: spec.goal,
                found: last,
            });
        }
        for (time, &cell) in path.iter().enumerate() {
            if !free(cell) {
                return Err(ValidationError::Blocked { agent, time, cell });
            }
            if time > 0 {
                let from = path[time - 1];
                if from.x.abs_diff(cell.x) + from.y.abs_diff(cell.y) > 1 {
                    return Err(ValidationError::Jump {
                        agent,
                        time,
                        from,
                        to: cell,
                    });
                }
            }
        }
        // Trailing waits at the goal are not part of the cost: the final arrival is the first
        // time from which the agent never leaves its goal.
        let arrival = path
            .iter()
            .rposition(|&c| c != spec.goal)
            .map_or(0, |t| t + 1);
        let cost: u64 = path[1..=arrival]
            .iter()
            .map(|&c| u64::from(grid_cost(instance, c).unwrap_or(0)))
            .sum::<u64>()
            * u64::from(spec.priority);
        per_agent.push(cost);
        arrivals.push(arrival);
    }
    let horizon = paths.iter().map(Vec::len).max().unwrap_or(0);
    let at = |agent: usize, t: usize| paths[agent].get(t).copied().unwrap_or(agents[agent].goal);
    let mut occupied: HashMap<Cell, usize> = HashMap::new();
    for time in 0..horizon {
        occupied.clear();
        for agent in 0..paths.len() {
            let cell = at(agent, time);
            if let Some(&other) = occupied.get(&cell) {
                return Err(ValidationError::VertexConflict {
                    first: other,
                    second: agent,
                    cell,
                    time,
                });
            }
            occupied.insert(cell, agent);
        }
        if time == 0 {
            continue;
        }
        for agent in 0..paths.len() {
            let (from, to) = (at(agent, time - 1), at(agent, time));
            if from == to {
                continue;
            }
            // A swap: the agent now on `from` came from `to`.
            if let Some(&other) = occupied.get(&from)
                && at(other, time - 1) == to
            {
                return Err(ValidationError::SwapConflict {
                    first: agent.min(other),
                    second: agent.max(other),
                    from,
                    to,
                    time,
                });
            }
        }
    }
    let soc = per_agent.iter().sum();
    let makespan = arrivals.iter().copied().max().unwrap_or(0);
    Ok(Cost {
        per_agent,
        arrivals,
        soc,
        makespan,
    })
}

fn grid_cost(instance: &Instance, cell: Cell) -> Option<u32> {
    instance
        .grid()
        .id(cell)
        .and_then(|id| instance.grid().cost(id))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Agent, Grid};

    fn c(x: u32, y: u32) -> Cell {
        Cell::new(x, y)
    }

    fn instance() -> Instance {
        let grid = Grid::from_ascii("...\n.#.\n.2.").unwrap();
        let mut b = Agent::new("b", c(2, 0), c(0, 0));
        b.priority = 3;
        Instance::new(grid, vec![Agent::new("a", c(0, 0), c(0, 2)), b]).unwrap()
    }

    #[test]
    fn a_valid_plan_has_its_cost_recomputed() {
        let paths = vec![
            vec![c(0, 0), c(0, 1), c(0, 2), c(0, 2)],
            vec![c(2, 0), c(1, 0), c(1, 0), c(0, 0)],
        ];
        let cost = validate(&instance(), &paths).unwrap();
        assert_eq!(cost.per_agent, [2, 9]);
        assert_eq!(cost.arrivals, [2, 3]);
        assert_eq!((cost.soc, cost.makespan), (11, 3));
    }

    #[test]
    fn conflicts_and_bad_moves_are_found() {
        let inst = instance();
        let swap = vec![
            vec![c(0, 0), c(1, 0), c(0, 0), c(0, 1), c(0, 2)],
            vec![c(2, 0), c(1, 0), c(0, 0)],
        ];
        assert!(matches!(
            validate(&inst, &swap),
            Err(ValidationError::VertexConflict { time: 1, .. })
        ));
        let swap = vec![
            vec![
                c(0, 0),
                c(1, 0),
                c(2, 0),
                c(2, 1),
                c(2, 2),
                c(1, 2),
                c(0, 2),
            ],
            vec![c(2, 0), c(1, 0), c(0, 0)],
        ];
        assert!(matches!(
            validate(&inst, &swap),
            Err(ValidationError::VertexConflict { .. })
        ));
        let jump = vec![vec![c(0, 0), c(0, 2)], vec![c(2, 0), c(1, 0), c(0, 0)]];
        assert!(matches!(
            validate(&inst, &jump),
            Err(ValidationError::Jump { agent: 0, .. })
        ));
        let wall = vec![
            vec![c(0, 0), c(1, 0), c(1, 1), c(1, 2), c(0, 2)],
            vec![c(2, 0), c(1, 0), c(0, 0)],
        ];
        assert!(matches!(
            validate(&inst, &wall),
            Err(ValidationError::Blocked { .. })
        ));
        let short = vec![vec![c(0, 0), c(0, 1)], vec![c(2, 0), c(1, 0), c(0, 0)]];
        assert!(matches!(
            validate(&inst, &short),
            Err(ValidationError::WrongGoal { agent: 0, .. })
        ));
        assert!(matches!(
            validate(&inst, &short[..1]),
            Err(ValidationError::PathCount { .. })
        ));
    }

    #[test]
    fn a_swap_is_a_conflict() {
        let grid = Grid::from_ascii("...").unwrap();
        let inst = Instance::new(
            grid,
            vec![
                Agent::new("a", c(0, 0), c(1, 0)),
                Agent::new("b", c(1, 0), c(0, 0)),
            ],
        )
        .unwrap();
        let paths = vec![vec![c(0, 0), c(1, 0)], vec![c(1, 0), c(0, 0)]];
        assert!(matches!(
            validate(&inst, &paths),
            Err(ValidationError::SwapConflict { time: 1, .. })
        ));
    }
}
