//! Emergencies: replanning a fleet from its state at time `T` after an [`Event`].
//!
//! [`replan`] takes an instance, the paths of a valid plan and an event at `T` — a machine
//! delayed by `d` steps, a machine broken down, a cell blocked from `T` on — and builds the
//! fleet's state at `T`: each machine's cell at `T` becomes its new start; machines that have
//! already made their final arrival stay at their goals and count as obstacles, as do a broken
//! machine's cell and a blocked cell. That problem (the *suffix*) is planned within the deadline
//! and its paths are appended to the unchanged paths before `T`.
//!
//! - A delay is a set of base constraints on CBS (a `Constraint::Edge` out of the machine's cell
//!   for each of its `d` steps), so the delayed machine waits exactly where it is and everyone
//!   else is planned around it. When that does not finish in time (or is infeasible), the delayed
//!   machine gets a *midway destination* — the free cell nearest to it that lies on no other
//!   machine's remaining path — where it parks so the others get through (the paper's agent 16
//!   → (15, 7)): [`Outcome::Midway`]. Failing that, the delayed machine and every machine it
//!   would run into hold for `d` steps and resume their old plans (grown until conflict-free;
//!   with every machine held it is the old plan shifted, so it always ends):
//!   [`Outcome::HoldAndResume`].
//! - A breakdown or a blocked cell may cut machines off their goals. Those machines stop where
//!   they are and wait for a human ([`Outcome::WaitForHuman`], listed by agent index), becoming
//!   obstacles themselves; this repeats until every remaining machine can reach its goal, and the
//!   rest are replanned.
//!
//! Invariants: the paths before `T` are never changed; [`Replan::suffix`] is the problem the
//! new paths solve and passes [`crate::plan::validate`]; deterministic (candidates are tried in
//! breadth-first order from the machine's cell, neighbours in grid order).
//!
//! Planning within the deadline goes through the real-time planner ([`crate::plan::realtime`]):
//! a delay is a release time of the delayed machine (it may not leave its cell before then),
//! which every method of that planner honours. A replan gives optimal CBS at most 50 ms and
//! improves the first plan for a bounded number of LNS iterations: a fleet standing still waits
//! for the answer.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use super::realtime::{self, RealtimeOptions};
use super::{
    Agent, Cell, CellId, Grid, HaltReason, Instance, Plan, PlanError, ValidationError, validate,
};

/// Midway destinations tried, nearest first, before every machine is told to hold and resume.
const MIDWAY_CANDIDATES: usize = 6;
/// How long a replan lets optimal CBS try: issue 5 asks for every replan within 0.5 s, and the
/// fallback answers the paper-like sites in milliseconds.
const REPLAN_OPTIMAL: Duration = Duration::from_millis(50);
/// LNS iterations a replan spends improving its first plan.
const REPLAN_IMPROVEMENTS: u64 = 200;
/// The share of the deadline the first attempt (the delayed machine waits in place) may use.
const FIRST_ATTEMPT_SHARE: f64 = 0.5;

/// What happened, and when (`at`, a time step of the plan being repaired).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Event {
    /// Agent `agent` stays in its cell at `at` for `steps` more steps before it can move.
    Delay {
        /// The delayed agent (instance index).
        agent: usize,
        /// When the delay starts.
        at: usize,
        /// How many steps it loses (≥ 1).
        steps: usize,
    },
    /// Agent `agent` stops for good at `at`: its cell becomes an obstacle.
    Breakdown {
        /// The broken agent (instance index).
        agent: usize,
        /// When it breaks down.
        at: usize,
    },
    /// `cell` cannot be entered from `at` on.
    Block {
        /// The blocked cell.
        cell: Cell,
        /// From when.
        at: usize,
    },
}

impl Event {
    /// The time step the event happens at.
    pub fn at(&self) -> usize {
        match *self {
            Event::Delay { at, .. } | Event::Breakdown { at, .. } | Event::Block { at, .. } => at,
        }
    }
}

/// How the fleet goes on after the event.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Outcome {
    /// Every remaining machine still reaches its goal on its new path.
    Replanned,
    /// The delayed machine parks at `cell` instead of driving on to its goal, so that the others
    /// get through within the deadline; it has to be dispatched again later.
    Midway {
        /// The delayed agent.
        agent: usize,
        /// Its midway destination.
        cell: Cell,
    },
    /// Nothing better was found in time: these agents (the delayed one and those it would run
    /// into) hold their cells for the delay, then resume their old plans; the others keep theirs.
    HoldAndResume {
        /// The held agents, in instance order.
        agents: Vec<usize>,
    },
    /// The event cut these agents off their goals: they stop where they are and wait for a human.
    /// Every other remaining machine was replanned.
    WaitForHuman {
        /// The stopped agents, in instance order.
        agents: Vec<usize>,
    },
}

/// The planning problem from `T` on, and its solution.
#[derive(Clone, Debug)]
pub struct Suffix {
    /// The remaining agents at their cells at `T`, on the grid with the new obstacles.
    pub instance: Instance,
    /// Suffix agent `i` is instance agent `active[i]`.
    pub active: Vec<usize>,
    /// Suffix agent `i`'s path, time 0 = `T`.
    pub plan: Plan,
}

/// A repaired plan.
#[derive(Clone, Debug)]
pub struct Replan {
    /// The event it answers.
    pub event: Event,
    /// How the fleet goes on.
    pub outcome: Outcome,
    /// Every instance agent's whole path: the old one up to `T`, then the new one. Broken and
    /// stopped machines end at their cell at `T` (they stay there); finished ones are unchanged.
    pub paths: Vec<Vec<Cell>>,
    /// The problem planned from `T` on; `None` when no machine is left to move.
    pub suffix: Option<Suffix>,
    /// Agents still moving whose path after `T` differs from the old plan, in instance order
    /// (broken and stopped machines are not counted).
    pub rerouted: Vec<usize>,
    /// Seconds spent, from the call to the answer.
    pub runtime_s: f64,
}

/// Why an event cannot be replanned; each variant names the agent, cell or time.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplanError {
    /// The plan to repair is not a valid plan of the instance.
    #[error("the plan to repair is not valid: {0}")]
    InvalidPlan(#[source] ValidationError),
    /// The event names an agent the instance does not have.
    #[error("agent {agent} does not exist: the instance has {n_agents} agents")]
    UnknownAgent {
        /// The index given.
        agent: usize,
        /// Agents in the instance.
        n_agents: usize,
    },
    /// The event happens when every machine has already arrived.
    #[error("time {at} is not before the plan's makespan {makespan}: nothing moves any more")]
    TimeBeyondMakespan {
        /// The event's time.
        at: usize,
        /// The plan's makespan.
        makespan: usize,
    },
    /// The event's machine has already made its final arrival at that time.
    #[error("agent {agent} ({name}) has already arrived at its goal at time {arrival} <= {at}")]
    AlreadyArrived {
        /// The agent.
        agent: usize,
        /// Its name.
        name: String,
        /// Its final arrival.
        arrival: usize,
        /// The event's time.
        at: usize,
    },
    /// A delay of zero steps.
    #[error("a delay must be at least 1 step")]
    ZeroDelay,
    /// A blocked cell outside the grid.
    #[error("cell {cell} is outside the {width} x {height} grid")]
    CellOutside {
        /// The cell.
        cell: Cell,
        /// Grid columns.
        width: u32,
        /// Grid rows.
        height: u32,
    },
    /// A blocked cell that is already blocked.
    #[error("cell {cell} is already blocked")]
    AlreadyBlocked {
        /// The cell.
        cell: Cell,
    },
    /// A blocked cell with a machine standing on it at `T`.
    #[error(
        "cell {cell} holds agent {agent} ({name}) at time {at}; report that machine's breakdown instead"
    )]
    CellOccupied {
        /// The cell.
        cell: Cell,
        /// The agent on it.
        agent: usize,
        /// Its name.
        name: String,
        /// The event's time.
        at: usize,
    },
    /// The remaining problem could not be planned (halted or infeasible).
    #[error(transparent)]
    Plan(#[from] PlanError),
}

/// Plans `instance` within `deadline` with the real-time planner at its default settings.
///
/// # Errors
/// [`PlanError::Halted`] when no complete plan was found in time, [`PlanError::Infeasible`].
pub fn plan_within_deadline(instance: &Instance, deadline: Duration) -> Result<Plan, PlanError> {
    complete(realtime::solve(
        instance,
        &RealtimeOptions::default().with_deadline(deadline),
    )?)
}

/// A replan of `instance` within `budget`, agent `i` kept at its start for `release[i]` steps:
/// optimal CBS for at most [`REPLAN_OPTIMAL`], then the real-time fallback and
/// [`REPLAN_IMPROVEMENTS`] LNS iterations.
fn replan_within(
    instance: &Instance,
    release: &[u32],
    budget: Duration,
) -> Result<Plan, PlanError> {
    let seconds = budget.as_secs_f64();
    // The real-time planner answers small problems even past its deadline; a replan with no
    // time left must not, so the next fallback (midway, then hold and resume) takes over.
    if budget.is_zero() {
        return Err(PlanError::Halted {
            reason: HaltReason::Deadline,
            lower_bound: (0..instance.n_agents())
                .map(|a| instance.single_agent_cost(a))
                .sum(),
            upper_bound: None,
            runtime_s: 0.0,
            stats: None,
        });
    }
    let options = RealtimeOptions {
        deadline: Some(budget),
        margin: budget.mul_f64(0.05).min(Duration::from_millis(20)),
        cbs_share: if seconds > 0.0 {
            (REPLAN_OPTIMAL.as_secs_f64() / seconds).min(0.25)
        } else {
            0.0
        },
        max_iterations: Some(REPLAN_IMPROVEMENTS),
        ..RealtimeOptions::default()
    };
    complete(realtime::solve_released(instance, release, &options)?)
}

/// The plan of a complete answer; a partial one is a halt.
fn complete(answer: realtime::RealtimePlan) -> Result<Plan, PlanError> {
    if answer.complete {
        Ok(answer.plan)
    } else {
        Err(PlanError::Halted {
            reason: HaltReason::Deadline,
            lower_bound: answer.plan.lower_bound,
            upper_bound: None,
            runtime_s: answer.runtime_s,
            stats: None,
        })
    }
}

/// Where agent `i` is at time `t` (at its goal for good after its path ends).
fn at(path: &[Cell], t: usize) -> Cell {
    path[t.min(path.len() - 1)]
}

/// The fleet at `T`: each agent's cell, and which agents have made their final arrival.
#[derive(Clone, Debug, PartialEq, Eq)]
struct State {
    cells: Vec<Cell>,
    finished: Vec<bool>,
}

impl State {
    fn at(paths: &[Vec<Cell>], t: usize) -> State {
        State {
            cells: paths.iter().map(|p| at(p, t)).collect(),
            finished: paths.iter().map(|p| t + 1 >= p.len()).collect(),
        }
    }
}

/// Repairs `paths` (a valid plan of `instance`) after `event`, planning within `deadline`.
///
/// # Errors
/// A [`ReplanError`] naming what is wrong with the event, or [`ReplanError::Plan`] when the
/// remaining machines cannot be planned in time (a breakdown or block; a delay always has the
/// hold-and-resume answer).
pub fn replan(
    instance: &Instance,
    paths: &[Vec<Cell>],
    event: &Event,
    deadline: Duration,
) -> Result<Replan, ReplanError> {
    replan_closed(instance, paths, &[], event, deadline)
}

/// [`replan`] on a plan that was itself a replan: the `closed` cells were blocked by earlier
/// events (the plan avoids them from then on, and they stay shut for the new suffix).
///
/// # Errors
/// As [`replan`].
pub fn replan_closed(
    instance: &Instance,
    paths: &[Vec<Cell>],
    closed: &[Cell],
    event: &Event,
    deadline: Duration,
) -> Result<Replan, ReplanError> {
    let started = Instant::now();
    let n = instance.n_agents();
    let old = validate(instance, paths).map_err(ReplanError::InvalidPlan)?;
    let t = event.at();
    let makespan = old.makespan;
    if t >= makespan {
        return Err(ReplanError::TimeBeyondMakespan { at: t, makespan });
    }
    let state = State::at(paths, t);
    let grid = instance.grid();
    let mut blocked: Vec<Cell> = (0..n)
        .filter(|&i| state.finished[i])
        .map(|i| state.cells[i])
        .collect();
    blocked.extend_from_slice(closed);
    let mut out: Vec<bool> = state.finished.clone();
    match *event {
        Event::Delay { agent, steps, .. } => {
            check_moving(instance, paths, agent, t)?;
            if steps == 0 {
                return Err(ReplanError::ZeroDelay);
            }
        }
        Event::Breakdown { agent, .. } => {
            check_moving(instance, paths, agent, t)?;
            blocked.push(state.cells[agent]);
            out[agent] = true;
        }
        Event::Block { cell, .. } => {
            let id = grid.id(cell).ok_or(ReplanError::CellOutside {
                cell,
                width: grid.width(),
                height: grid.height(),
            })?;
            if grid.cost(id).is_none() {
                return Err(ReplanError::AlreadyBlocked { cell });
            }
            if let Some(agent) = state.cells.iter().position(|&c| c == cell) {
                return Err(ReplanError::CellOccupied {
                    cell,
                    agent,
                    name: instance.agents()[agent].name.clone(),
                    at: t,
                });
            }
            blocked.push(cell);
        }
    }
    let waiting = cut_off(instance, &state, &mut blocked, &mut out);
    let active: Vec<usize> = (0..n).filter(|&i| !out[i]).collect();
    let suffix_grid = with_obstacles(grid, &blocked)?;

    let mut outcome = if waiting.is_empty() {
        Outcome::Replanned
    } else {
        Outcome::WaitForHuman {
            agents: waiting.clone(),
        }
    };
    let suffix = if active.is_empty() {
        None
    } else {
        let goals: Vec<Cell> = active.iter().map(|&i| instance.agents()[i].goal).collect();
        let problem = suffix_instance(instance, &suffix_grid, &active, &state, &goals)?;
        let (problem, plan) = match *event {
            Event::Delay { agent, steps, .. } => {
                // In a valid plan every goal stays reachable around the finished machines, so
                // the delayed machine is active; if not, there is nothing it could be planned on.
                let local = active
                    .iter()
                    .position(|&i| i == agent)
                    .ok_or(PlanError::Infeasible)?;
                let delay = SuffixDelay {
                    local,
                    steps,
                    started,
                    first: deadline.mul_f64(FIRST_ATTEMPT_SHARE),
                    deadline,
                };
                let (problem, plan, how) =
                    plan_delay(instance, paths, t, &active, &state, problem, delay)?;
                outcome = how;
                (problem, plan)
            }
            _ => {
                let budget = deadline.saturating_sub(started.elapsed());
                let plan = replan_within(&problem, &[], budget)?;
                (problem, plan)
            }
        };
        Some(Suffix {
            instance: problem,
            active,
            plan,
        })
    };

    let mut new_paths: Vec<Vec<Cell>> = paths.to_vec();
    for (i, path) in new_paths.iter_mut().enumerate() {
        if !state.finished[i] && out[i] {
            // Broken or stopped: it stays where it is at `T`.
            path.truncate(t + 1);
        }
    }
    if let Some(s) = &suffix {
        for (local, &i) in s.active.iter().enumerate() {
            let path = &mut new_paths[i];
            path.truncate(t);
            path.extend_from_slice(&s.plan.paths[local]);
        }
    }
    let rerouted = (0..n)
        .filter(|&i| !out[i])
        .filter(|&i| {
            let (old, new) = (&paths[i], &new_paths[i]);
            let horizon = old.len().max(new.len());
            (t..horizon).any(|k| at(old, k) != at(new, k)) || old.len() != new.len()
        })
        .collect();
    Ok(Replan {
        event: event.clone(),
        outcome,
        paths: new_paths,
        suffix,
        rerouted,
        runtime_s: started.elapsed().as_secs_f64(),
    })
}

/// Checks that `agent` exists and is still on its way at `t`.
fn check_moving(
    instance: &Instance,
    paths: &[Vec<Cell>],
    agent: usize,
    t: usize,
) -> Result<(), ReplanError> {
    let n_agents = instance.n_agents();
    if agent >= n_agents {
        return Err(ReplanError::UnknownAgent { agent, n_agents });
    }
    let arrival = paths[agent].len() - 1;
    if arrival <= t {
        return Err(ReplanError::AlreadyArrived {
            agent,
            name: instance.agents()[agent].name.clone(),
            arrival,
            at: t,
        });
    }
    Ok(())
}

/// Stops every remaining agent whose goal cannot be reached from its cell at `T` once `blocked`
/// cells are obstacles, adding its cell to `blocked` (it stands there now) until no more are cut
/// off. Returns the stopped agents in instance order.
fn cut_off(
    instance: &Instance,
    state: &State,
    blocked: &mut Vec<Cell>,
    out: &mut [bool],
) -> Vec<usize> {
    let grid = instance.grid();
    let mut waiting = Vec::new();
    loop {
        let mut free: Vec<bool> = (0..grid.n_cells())
            .map(|c| grid.cost(CellId(c as u32)).is_some())
            .collect();
        for &c in blocked.iter() {
            if let Some(id) = grid.id(c) {
                free[id.idx()] = false;
            }
        }
        let stuck: Vec<usize> = (0..instance.n_agents())
            .filter(|&i| !out[i])
            .filter(|&i| {
                let (from, goal) = (state.cells[i], instance.agents()[i].goal);
                !reaches(grid, &free, from, goal)
            })
            .collect();
        if stuck.is_empty() {
            waiting.sort_unstable();
            return waiting;
        }
        for i in stuck {
            out[i] = true;
            blocked.push(state.cells[i]);
            waiting.push(i);
        }
    }
}

/// Whether `goal` can be reached from `from` over `free` cells (both must be free).
fn reaches(grid: &Grid, free: &[bool], from: Cell, goal: Cell) -> bool {
    let (Some(from), Some(goal)) = (grid.id(from), grid.id(goal)) else {
        return false;
    };
    if !free[from.idx()] || !free[goal.idx()] {
        return false;
    }
    let mut seen = vec![false; grid.n_cells()];
    let mut queue = VecDeque::from([from]);
    seen[from.idx()] = true;
    while let Some(c) = queue.pop_front() {
        if c == goal {
            return true;
        }
        for &nb in grid.neighbours(c) {
            if free[nb.idx()] && !seen[nb.idx()] {
                seen[nb.idx()] = true;
                queue.push_back(nb);
            }
        }
    }
    false
}

/// `grid` with `cells` blocked.
fn with_obstacles(grid: &Grid, cells: &[Cell]) -> Result<Grid, PlanError> {
    let mut costs: Vec<Option<u32>> = (0..grid.n_cells())
        .map(|c| grid.cost(CellId(c as u32)))
        .collect();
    for &c in cells {
        if let Some(id) = grid.id(c) {
            costs[id.idx()] = None;
        }
    }
    Grid::new(grid.width(), grid.height(), costs)
}

/// The remaining agents `active`, from their cells at `T` to `goals`, on `grid`.
fn suffix_instance(
    instance: &Instance,
    grid: &Grid,
    active: &[usize],
    state: &State,
    goals: &[Cell],
) -> Result<Instance, PlanError> {
    let agents = active
        .iter()
        .zip(goals)
        .map(|(&i, &goal)| Agent {
            start: state.cells[i],
            goal,
            ..instance.agents()[i].clone()
        })
        .collect();
    Instance::new(grid.clone(), agents)
}

/// The delayed agent of a suffix problem and the time it has.
struct SuffixDelay {
    /// Its index among the suffix's agents.
    local: usize,
    steps: usize,
    started: Instant,
    /// Until when (after `started`) the first attempt, waiting in place, may search.
    first: Duration,
    deadline: Duration,
}

/// Plans a delay: in place; else with a midway destination; else everyone holds and resumes.
fn plan_delay(
    instance: &Instance,
    paths: &[Vec<Cell>],
    t: usize,
    active: &[usize],
    state: &State,
    problem: Instance,
    delay: SuffixDelay,
) -> Result<(Instance, Plan, Outcome), ReplanError> {
    let SuffixDelay {
        local,
        steps,
        started,
        first,
        deadline,
    } = delay;
    let mut release = vec![0; problem.n_agents()];
    release[local] = u32::try_from(steps).unwrap_or(u32::MAX);
    match replan_within(&problem, &release, first.saturating_sub(started.elapsed())) {
        Ok(plan) => return Ok((problem, plan, Outcome::Replanned)),
        Err(PlanError::Halted { .. } | PlanError::Infeasible) => {}
        Err(other) => return Err(other.into()),
    }
    let agent = active[local];
    for (k, cell) in midway_candidates(instance, paths, t, active, &problem, local)
        .into_iter()
        .enumerate()
    {
        let left = deadline.saturating_sub(started.elapsed());
        if left.is_zero() {
            break;
        }
        let budget = left / (MIDWAY_CANDIDATES - k + 1) as u32;
        let mut goals: Vec<Cell> = problem.agents().iter().map(|a| a.goal).collect();
        goals[local] = cell;
        let Ok(detour) = suffix_instance(instance, problem.grid(), active, state, &goals) else {
            continue;
        };
        if let Ok(plan) = replan_within(&detour, &release, budget) {
            return Ok((detour, plan, Outcome::Midway { agent, cell }));
        }
    }
    let (plan, held) = hold_and_resume(&problem, paths, t, active, local, steps)?;
    let agents = held.into_iter().map(|k| active[k]).collect();
    Ok((problem, plan, Outcome::HoldAndResume { agents }))
}

/// Free cells of the suffix grid on no other remaining agent's path from `T` on (nor at its
/// goal), nearest the delayed agent first (breadth-first from its cell), at most
/// [`MIDWAY_CANDIDATES`].
fn midway_candidates(
    instance: &Instance,
    paths: &[Vec<Cell>],
    t: usize,
    active: &[usize],
    problem: &Instance,
    local: usize,
) -> Vec<Cell> {
    let grid = problem.grid();
    let mut taken = vec![false; grid.n_cells()];
    for (k, &i) in active.iter().enumerate() {
        if k == local {
            continue;
        }
        for &c in paths[i].iter().skip(t) {
            if let Some(id) = grid.id(c) {
                taken[id.idx()] = true;
            }
        }
        // The goal, even if the old path never reached it (a midway goal of an earlier event).
        if let Some(id) = grid.id(instance.agents()[i].goal) {
            taken[id.idx()] = true;
        }
    }
    let own_goal = problem.goal(local);
    let start = problem.start(local);
    let mut seen = vec![false; grid.n_cells()];
    let mut queue = VecDeque::from([start]);
    seen[start.idx()] = true;
    let mut found = Vec::new();
    while let Some(c) = queue.pop_front() {
        if !taken[c.idx()] && c != own_goal {
            found.push(grid.cell(c));
            if found.len() == MIDWAY_CANDIDATES {
                break;
            }
        }
        for &nb in grid.neighbours(c) {
            if grid.cost(nb).is_some() && !seen[nb.idx()] {
                seen[nb.idx()] = true;
                queue.push_back(nb);
            }
        }
    }
    found
}

/// The delayed agent (`local`) waits `steps` steps in its cell at `T`, then follows its old path;
/// every agent it (or another held agent) then runs into is held the same way, until the plan is
/// conflict-free. Agents held together keep their old relative timing, so with every agent held
/// this is the old plan shifted by `steps`: the loop always ends with a valid plan. Returns it and
/// the held suffix agents in order.
fn hold_and_resume(
    problem: &Instance,
    paths: &[Vec<Cell>],
    t: usize,
    active: &[usize],
    local: usize,
    steps: usize,
) -> Result<(Plan, Vec<usize>), PlanError> {
    let mut held = vec![false; active.len()];
    held[local] = true;
    loop {
        let shifted: Vec<Vec<Cell>> = active
            .iter()
            .zip(&held)
            .map(|(&i, &hold)| {
                let mut path = if hold {
                    vec![paths[i][t]; steps]
                } else {
                    Vec::new()
                };
                path.extend_from_slice(&paths[i][t..]);
                path
            })
            .collect();
        let (first, second) = match validate(problem, &shifted) {
            Ok(cost) => {
                let plan = Plan {
                    paths: shifted,
                    costs: cost.per_agent,
                    soc: cost.soc,
                    makespan: cost.makespan,
                    lower_bound: (0..problem.n_agents())
                        .map(|a| problem.single_agent_cost(a))
                        .sum(),
                    is_optimal: false,
                    stats: super::Stats::default(),
                };
                let held = (0..active.len()).filter(|&k| held[k]).collect();
                return Ok((plan, held));
            }
            Err(
                ValidationError::VertexConflict { first, second, .. }
                | ValidationError::SwapConflict { first, second, .. },
            ) => (first, second),
            // Anything else means the old plan was not valid from `T` on.
            Err(_) => return Err(PlanError::Infeasible),
        };
        if held[first] && held[second] {
            // Two held agents keep their old relative timing, so they cannot meet unless the
            // old plan was invalid.
            return Err(PlanError::Infeasible);
        }
        held[first] = true;
        held[second] = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{self, Halt, Options};
    use proptest::prelude::*;

    use crate::plan::instance::fixture::instance;

    fn solved(instance: &Instance) -> Vec<Vec<Cell>> {
        plan::solve(instance, &Options::default()).unwrap().paths
    }

    const SECOND: Duration = Duration::from_secs(1);

    /// The repaired plan keeps the old paths up to `T`, and its suffix validates.
    fn check(old: &[Vec<Cell>], r: &Replan) {
        let t = r.event.at();
        for (o, n) in old.iter().zip(&r.paths) {
            assert_eq!(&n[..t.min(n.len())], &o[..t.min(o.len())]);
        }
        if let Some(s) = &r.suffix {
            let cost = validate(&s.instance, &s.plan.paths).unwrap();
            assert_eq!(cost.soc, s.plan.soc);
            for (local, &i) in s.active.iter().enumerate() {
                assert_eq!(r.paths[i][t..], s.plan.paths[local][..]);
            }
        }
    }

    #[test]
    fn the_state_at_t_puts_finished_agents_at_their_goals() {
        let paths = vec![
            vec![Cell::new(0, 0), Cell::new(1, 0)],
            vec![
                Cell::new(3, 0),
                Cell::new(3, 1),
                Cell::new(3, 2),
                Cell::new(2, 2),
            ],
        ];
        let state = State::at(&paths, 2);
        assert_eq!(state.cells, [Cell::new(1, 0), Cell::new(3, 2)]);
        assert_eq!(state.finished, [true, false]);
        assert_eq!(State::at(&paths, 0).finished, [false, false]);
    }

    #[test]
    fn a_delayed_machine_waits_in_place_and_the_plan_stays_valid() {
        let inst = instance(
            ".....\n.....\n.....",
            &[((0, 1), (4, 1)), ((4, 0), (0, 2)), ((2, 2), (2, 0))],
        );
        let old = solved(&inst);
        let event = Event::Delay {
            agent: 0,
            at: 1,
            steps: 3,
        };
        let r = replan(&inst, &old, &event, SECOND).unwrap();
        assert_eq!(r.outcome, Outcome::Replanned);
        check(&old, &r);
        // Times 1..=4 in the same cell: it lost exactly its 3 steps there.
        let here = old[0][1];
        assert!(
            r.paths[0][1..=4].iter().all(|&c| c == here),
            "{:?}",
            r.paths[0]
        );
        assert!(r.rerouted.contains(&0));
        // No goal changed, so the whole repaired plan solves the original instance.
        validate(&inst, &r.paths).unwrap();
    }

    #[test]
    fn a_breakdown_becomes_an_obstacle_the_others_drive_around() {
        let inst = instance(
            "......\n......\n......",
            &[((0, 1), (5, 1)), ((5, 0), (0, 0))],
        );
        let old = solved(&inst);
        let event = Event::Breakdown { agent: 0, at: 2 };
        let r = replan(&inst, &old, &event, SECOND).unwrap();
        assert_eq!(r.outcome, Outcome::Replanned);
        check(&old, &r);
        let broken = old[0][2];
        assert_eq!(r.paths[0], old[0][..=2]);
        let suffix = r.suffix.as_ref().unwrap();
        assert_eq!(suffix.active, [1]);
        let id = suffix.instance.grid().id(broken).unwrap();
        assert!(suffix.instance.grid().cost(id).is_none());
    }

    #[test]
    fn a_breakdown_on_the_only_lane_stops_the_machines_behind_it() {
        // A one-lane bridge (row 1, columns 2..=4) joins the west and east sides.
        let inst = instance(
            "..###..\n.......\n..###..",
            &[((1, 1), (6, 1)), ((0, 1), (5, 1)), ((6, 0), (5, 2))],
        );
        let old = solved(&inst);
        assert_eq!(
            old[0][2],
            Cell::new(3, 1),
            "agent 0 drives straight onto the bridge"
        );
        let r = replan(&inst, &old, &Event::Breakdown { agent: 0, at: 2 }, SECOND).unwrap();
        check(&old, &r);
        // Agent 1 follows it across and is cut off; agent 2 stays on the east side.
        assert_eq!(r.outcome, Outcome::WaitForHuman { agents: vec![1] });
        assert_eq!(r.paths[1], old[1][..=2], "agent 1 stops at T");
        assert_eq!(r.suffix.as_ref().unwrap().active, [2]);
        let suffix = r.suffix.as_ref().unwrap();
        validate(&suffix.instance, &suffix.plan.paths).unwrap();
    }

    #[test]
    fn a_blocked_cell_reroutes_and_bad_events_are_named() {
        let inst = instance("....\n....\n....", &[((0, 1), (3, 1)), ((3, 0), (0, 0))]);
        let old = solved(&inst);
        let ahead = old[0][2];
        let r = replan(&inst, &old, &Event::Block { cell: ahead, at: 1 }, SECOND).unwrap();
        check(&old, &r);
        assert!(r.paths[0][1..].iter().all(|&c| c != ahead));
        assert!(r.rerouted.contains(&0));
        let bad = |e: Event| replan(&inst, &old, &e, SECOND).unwrap_err();
        assert!(matches!(
            bad(Event::Block {
                cell: Cell::new(9, 9),
                at: 1
            }),
            ReplanError::CellOutside { .. }
        ));
        assert!(matches!(
            bad(Event::Block {
                cell: old[1][1],
                at: 1
            }),
            ReplanError::CellOccupied { agent: 1, .. }
        ));
        assert!(matches!(
            bad(Event::Delay {
                agent: 7,
                at: 1,
                steps: 2
            }),
            ReplanError::UnknownAgent { agent: 7, .. }
        ));
        assert!(matches!(
            bad(Event::Delay {
                agent: 0,
                at: 99,
                steps: 2
            }),
            ReplanError::TimeBeyondMakespan { at: 99, .. }
        ));
        assert!(matches!(
            bad(Event::Delay {
                agent: 0,
                at: 1,
                steps: 0
            }),
            ReplanError::ZeroDelay
        ));
    }

    #[test]
    fn midway_candidates_avoid_the_others_and_no_time_at_all_holds_and_resumes() {
        // Two machines passing on a two-row strip.
        let inst = instance(".....\n.....", &[((1, 0), (4, 0)), ((4, 1), (0, 1))]);
        let old = solved(&inst);
        let event = Event::Delay {
            agent: 0,
            at: 1,
            steps: 2,
        };
        let problem = {
            let state = State::at(&old, 1);
            suffix_instance(
                &inst,
                inst.grid(),
                &[0, 1],
                &state,
                &[Cell::new(4, 0), Cell::new(0, 1)],
            )
            .unwrap()
        };
        let cands = midway_candidates(&inst, &old, 1, &[0, 1], &problem, 0);
        assert!(!cands.is_empty());
        for c in &cands {
            assert!(!old[1][1..].contains(c), "{c} is on agent 1's path");
            assert_ne!(*c, Cell::new(4, 0));
        }
        // Zero deadline: nothing can be searched, so everyone holds and resumes.
        let r = replan(&inst, &old, &event, Duration::ZERO).unwrap();
        assert!(
            matches!(&r.outcome, Outcome::HoldAndResume { agents } if agents.contains(&0)),
            "{:?}",
            r.outcome
        );
        check(&old, &r);
        validate(&inst, &r.paths).unwrap();
    }

    #[test]
    fn a_first_attempt_out_of_time_sends_the_delayed_machine_midway() {
        let inst = instance(".....\n.....", &[((1, 0), (4, 0)), ((4, 1), (0, 1))]);
        let old = solved(&inst);
        let state = State::at(&old, 1);
        let goals = [Cell::new(4, 0), Cell::new(0, 1)];
        let problem = suffix_instance(&inst, inst.grid(), &[0, 1], &state, &goals).unwrap();
        let delay = SuffixDelay {
            local: 0,
            steps: 2,
            started: Instant::now(),
            // No time for waiting in place: the midway candidates get the whole second.
            first: Duration::ZERO,
            deadline: SECOND,
        };
        let (detour, plan, outcome) =
            plan_delay(&inst, &old, 1, &[0, 1], &state, problem.clone(), delay).unwrap();
        let Outcome::Midway { agent: 0, cell } = outcome else {
            panic!("expected a midway destination, got {outcome:?}");
        };
        assert_eq!(
            cell,
            midway_candidates(&inst, &old, 1, &[0, 1], &problem, 0)[0]
        );
        assert!(!old[1][1..].contains(&cell), "off the other machine's path");
        assert_eq!(detour.agents()[0].goal, cell);
        assert_eq!(*plan.paths[0].last().unwrap(), cell);
        assert!(
            (0..=2).all(|t| at(&plan.paths[0], t) == old[0][1]),
            "it still waits out its delay"
        );
        validate(&detour, &plan.paths).unwrap();
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn replanned_plans_validate(
            walls in proptest::collection::vec(any::<bool>(), 30),
            seeds in proptest::collection::vec((0usize..30, 0usize..30), 2..5),
            kind in 0u8..3,
            who in 0usize..4,
            when in 0usize..4,
            steps in 1usize..5,
            cell in 0usize..30,
        ) {
            let (w, h) = (6u32, 5u32);
            let map: String = (0..h)
                .map(|y| (0..w).map(|x| if walls[(y * w + x) as usize] && (x + y) % 3 == 0 { '#' } else { '.' }).collect::<String>())
                .collect::<Vec<_>>()
                .join("\n");
            let grid = Grid::from_ascii(&map).unwrap();
            let free: Vec<Cell> = (0..grid.n_cells()).map(|c| grid.cell(CellId(c as u32))).filter(|&c| grid.cost(grid.id(c).unwrap()).is_some()).collect();
            let mut used_s = std::collections::HashSet::new();
            let mut used_g = std::collections::HashSet::new();
            let mut agents = Vec::new();
            for (k, &(s, g)) in seeds.iter().enumerate() {
                let (s, g) = (free[s % free.len()], free[g % free.len()]);
                if used_s.insert(s) && used_g.insert(g) {
                    agents.push(Agent::new(format!("m{k}"), s, g));
                }
            }
            let Ok(inst) = Instance::new(grid, agents) else { return Ok(()) };
            let Ok(plan) = plan::solve(&inst, &Options::default().with_halt(Halt::after(SECOND))) else { return Ok(()) };
            if plan.makespan == 0 { return Ok(()) }
            let t = when % plan.makespan;
            let agent = who % inst.n_agents();
            let event = match kind {
                0 => Event::Delay { agent, at: t, steps },
                1 => Event::Breakdown { agent, at: t },
                _ => Event::Block { cell: free[cell % free.len()], at: t },
            };
            match replan(&inst, &plan.paths, &event, SECOND) {
                Ok(r) => {
                    check(&plan.paths, &r);
                    if matches!(event, Event::Delay { .. }) && r.outcome != Outcome::Replanned {
                        let fallback = matches!(r.outcome, Outcome::Midway { .. } | Outcome::HoldAndResume { .. });
                        prop_assert!(fallback, "a delay gave {:?}", r.outcome);
                    }
                    if matches!(event, Event::Delay { .. }) && matches!(r.outcome, Outcome::Replanned | Outcome::HoldAndResume { .. }) {
                        prop_assert!(validate(&inst, &r.paths).is_ok());
                    }
                }
                Err(ReplanError::AlreadyArrived { .. } | ReplanError::CellOccupied { .. } | ReplanError::AlreadyBlocked { .. }) => {}
                Err(ReplanError::Plan(PlanError::Infeasible | PlanError::Halted { .. }))
                    if !matches!(event, Event::Delay { .. }) => {}
                Err(e) => prop_assert!(false, "unexpected error {e}"),
            }
        }
    }
}
