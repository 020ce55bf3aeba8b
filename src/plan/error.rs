//! [`PlanError`]: everything that can go wrong in the planning layer.

use std::path::PathBuf;

use super::{Cell, HaltReason, Stats};

/// An error of the planning layer: bad grids, bad agents, bad MovingAI files, a halted search.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// The grid has no cells or no free cell.
    #[error("the grid is empty: it needs at least one free cell")]
    EmptyGrid,
    /// The cost vector does not match the grid size.
    #[error("a {width}x{height} grid needs {} costs, found {found}", *width as usize * *height as usize)]
    GridSize {
        /// Columns.
        width: u32,
        /// Rows.
        height: u32,
        /// Costs given.
        found: usize,
    },
    /// A free cell with step cost 0.
    #[error("cell {cell} has step cost 0; free cells need a cost of at least 1")]
    ZeroCost {
        /// The cell.
        cell: Cell,
    },
    /// A malformed ASCII grid.
    #[error("ascii grid row {row}: {message}")]
    Ascii {
        /// 0-based row.
        row: usize,
        /// What was wrong.
        message: String,
    },
    /// An instance without agents.
    #[error("the instance has no agents")]
    NoAgents,
    /// A start or goal outside the grid or on a blocked cell.
    #[error("agent {agent} ({name}): {what} {cell} is {problem}")]
    BadCell {
        /// Agent index.
        agent: usize,
        /// Agent name.
        name: String,
        /// `start` or `goal`.
        what: &'static str,
        /// The cell.
        cell: Cell,
        /// `outside the grid` or `blocked`.
        problem: &'static str,
    },
    /// Two agents with the same start or the same goal.
    #[error("agents {first} ({first_name}) and {second} ({second_name}) share the {what} {cell}")]
    Shared {
        /// The earlier agent.
        first: usize,
        /// Its name.
        first_name: String,
        /// The later agent.
        second: usize,
        /// Its name.
        second_name: String,
        /// `start` or `goal`.
        what: &'static str,
        /// The shared cell.
        cell: Cell,
    },
    /// A priority of 0.
    #[error("agent {agent} ({name}): priority must be at least 1, found 0")]
    ZeroPriority {
        /// Agent index.
        agent: usize,
        /// Agent name.
        name: String,
    },
    /// The goal cannot be reached from the start.
    #[error("agent {agent} ({name}): goal {goal} cannot be reached from start {start}")]
    Unreachable {
        /// Agent index.
        agent: usize,
        /// Agent name.
        name: String,
        /// Start cell.
        start: Cell,
        /// Goal cell.
        goal: Cell,
    },
    /// No conflict-free plan exists under the search's constraints (proved by exhausting them).
    #[error("no conflict-free plan exists for these agents")]
    Infeasible,
    /// The search was halted before it found a plan.
    #[error(
        "planning halted after {runtime_s:.3} s, as {reason}, with lower bound {lower_bound} \
         before a plan was found{}",
        unproven(.upper_bound)
    )]
    Halted {
        /// What stopped it.
        reason: HaltReason,
        /// The best proven lower bound on the sum of costs.
        lower_bound: u64,
        /// The sum of costs of the best complete plan found that the bound did not prove good
        /// enough (CBS's incumbent), if any.
        upper_bound: Option<u64>,
        /// Seconds spent.
        runtime_s: f64,
        /// What the CBS search did before it halted, when one ran: what `mapf --json` prints,
        /// what `bench mapf` shows in its row, and what the real-time strategies rank machines
        /// by.
        stats: Option<Box<Stats>>,
    },
    /// A file that cannot be read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A malformed line of a MovingAI `.map` or `.scen` file.
    #[error("{}:{line}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What was expected and what was found.
        message: String,
    },
    /// More agents asked for than the scenario holds.
    #[error("{}: asked for {wanted} agents, the scenario holds only {available}", path.display())]
    TooFewAgents {
        /// The scenario file.
        path: PathBuf,
        /// Agents asked for.
        wanted: usize,
        /// Agents in the file.
        available: usize,
    },
}

/// What a halted search says of its unproven incumbent.
fn unproven(upper_bound: &Option<u64>) -> String {
    upper_bound.map_or(String::new(), |soc| {
        format!(" within its bound (the best plan found costs {soc})")
    })
}
