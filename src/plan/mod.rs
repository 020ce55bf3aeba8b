//! The planning core: optimal and bounded-suboptimal Conflict-Based Search on weighted grids.
//!
//! A [`Grid`] gives each free cell an integer step cost; [`Agent`]s have a start, a goal and a
//! priority `P ≥ 1`. Each time step an agent moves to a 4-neighbour or waits; entering or staying
//! in cell `n` costs `P × cost(n)`, and costs stop at the agent's final arrival at its goal, where
//! it then stays for good. Two agents may not share a cell at one time nor swap cells in one step,
//! and agents sitting at their goals count. [`solve`] minimises the sum of costs (optimal mode) or
//! keeps it within `w ×` a proven lower bound ([`Options::suboptimality`]).
//!
//! Where things live: `grid.rs` ([`Grid`], [`Cell`]), `instance.rs` ([`Instance`] and the
//! distance tables), `constraints.rs`, `low_level.rs` (space-time A* and its focal variant),
//! `cbs/` (the high level and one file per technique), `joint.rs` (joint-state A* for a
//! merged group of up to four agents), `bidirectional.rs` (the paper's
//! bidirectional A* for the initial paths), [`validate`] (the independent checker),
//! [`movingai`] (benchmark files), [`replan`] (emergencies: replanning from the fleet's state at a time step), `options.rs` ([`Options`], [`Halt`]), `site.rs` ([`site_instance`]: a site grid and fleet
//! as a planning problem), `solution.rs` ([`Plan`],
//! [`Stats`]).
//!
//! Invariants: the layer does no I/O except [`movingai`]; deterministic (no hash-order
//! dependence, random choices only from fixed seeds, the clock read only against a deadline);
//! every plan [`solve`] returns passes [`validate`].
//!
//! ```
//! use sitefleet::plan::{self, Agent, Cell, Grid, Instance, Options};
//! let grid = Grid::from_ascii("....\n.#..\n....")?;
//! let agents = vec![
//!     Agent::new("a", Cell::new(0, 0), Cell::new(3, 2)),
//!     Agent::new("b", Cell::new(3, 0), Cell::new(0, 2)),
//! ];
//! let instance = Instance::new(grid, agents)?;
//! let plan = plan::solve(&instance, &Options::default())?;
//! assert!(plan.is_optimal && plan.soc == 10);
//! assert_eq!(plan::validate(&instance, &plan.paths)?.soc, plan.soc);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod bidirectional;
mod cbs;
mod constraints;
mod error;
mod grid;
mod hash;
mod instance;
mod joint;
mod low_level;
pub mod movingai;
mod options;
pub mod realtime;
pub mod replan;
mod site;
mod solution;
mod validate;

use std::rc::Rc;
use std::time::Instant;

use cbs::independence::Grouped;

pub use constraints::Constraint;
pub use error::PlanError;
pub use grid::{Cell, CellId, Grid};
pub use instance::{Agent, Instance};
pub use options::{
    DEFAULT_MEMORY_LIMIT, Halt, HaltReason, HighLevelHeuristic, INCUMBENT_WORK_PER_NODE,
    InitialPaths, Options,
};
pub use site::site_instance;
pub use solution::{CellConflicts, ConflictTally, Plan, Stats};
pub use validate::{Cost, ValidationError, validate};

/// Plans conflict-free paths for every agent of `instance`.
///
/// # Errors
/// [`PlanError::Infeasible`] when no conflict-free plan exists (proved by exhausting the search),
/// [`PlanError::Halted`] with the best lower bound when `options.halt` fires first.
pub fn solve(instance: &Instance, options: &Options) -> Result<Plan, PlanError> {
    solve_constrained(instance, options, vec![Vec::new(); instance.n_agents()])
}

/// Every agent's cheapest path alone (no constraints, no other agents), found `how`: the
/// cells and the cost (priority included). The benchmark of [`InitialPaths`] times this; with
/// [`InitialPaths::Table`] the distance tables were already built by [`Instance::new`].
pub fn initial_paths(instance: &Instance, how: InitialPaths) -> Vec<(Vec<Cell>, u64)> {
    let grid = instance.grid();
    (0..instance.n_agents())
        .filter_map(|agent| {
            let (cells, cost) = match how {
                InitialPaths::Bidirectional => {
                    bidirectional::cheapest_path(grid, instance.start(agent), instance.goal(agent))
                        .map(|(cells, cost)| (cells, cost * instance.priority(agent)))?
                }
                InitialPaths::Table => {
                    let table = constraints::ConstraintTable::new(instance.goal(agent), []);
                    let cat = low_level::Cat::default();
                    let query = low_level::Query {
                        instance,
                        agent,
                        table: &table,
                        cat: &cat,
                        cat_agent: agent,
                        own: None,
                        dead_zone: None,
                    };
                    let path = low_level::find_path(&query, &mut 0)?;
                    (path.cells, path.cost)
                }
            };
            Some((cells.into_iter().map(|c| grid.cell(c)).collect(), cost))
        })
        .collect()
}

/// Focal mode's [`cbs::BoundSource`]: runs `bound`, an optimal search of the same agents, for
/// the low-level work asked, and keeps its CT nodes expanded and seconds in `stats`.
fn bound_source<'a>(
    mut bound: cbs::Cbs<'a>,
    stats: &'a std::cell::Cell<(u64, f64)>,
) -> cbs::BoundSource<'a> {
    Box::new(move |work: u64| {
        let started = Instant::now();
        let before = bound.stats.low_level_expansions;
        let shown = match bound.advance(work) {
            Ok(Some(outcome)) => (cbs::Bound::Optimal(outcome), 0),
            Ok(None) => {
                let used = bound.stats.low_level_expansions - before;
                (cbs::Bound::AtLeast(bound.lower_bound()), used)
            }
            // A halt (deadline, memory) ends the raising, not focal search; claiming the whole
            // share keeps the later calls as rare as before.
            Err(PlanError::Halted { .. }) => (cbs::Bound::AtLeast(bound.lower_bound()), work),
            Err(e) => return Err(e),
        };
        let seconds = stats.get().1 + started.elapsed().as_secs_f64();
        stats.set((bound.stats.nodes_expanded, seconds));
        Ok(shown)
    })
}

/// [`solve`] with `base[i]` binding agent `i` in every CT node (e.g. a delayed machine that may
/// not leave its cell for a few steps, see [`replan`]).
pub(crate) fn solve_constrained(
    instance: &Instance,
    options: &Options,
    base: Vec<Vec<Constraint>>,
) -> Result<Plan, PlanError> {
    let started = Instant::now();
    let unconstrained = base.iter().all(Vec::is_empty);
    let (mut grouped, mut grouped_bound, mut fleet_options) = (Stats::default(), 0, None);
    if options.independence
        && options.suboptimality.is_none()
        && unconstrained
        && instance.n_agents() > 1
    {
        match by_groups(instance, options, started)? {
            Groups::Done(plan) => return Ok(plan),
            Groups::Left {
                options,
                lower_bound,
                stats,
            } => (fleet_options, grouped_bound, grouped) = (Some(options), lower_bound, stats),
        }
    }
    let options = fleet_options.as_ref().unwrap_or(options);
    let few = (1..=joint::MAX_AGENTS).contains(&instance.n_agents());
    if few && options.suboptimality.is_some() && options.joint_search && unconstrained {
        return solve_few_focal(instance, options, started);
    }
    search_fleet(instance, options, base, (grouped, grouped_bound), started)
}

/// Focal mode on at most [`joint::MAX_AGENTS`] agents: focal CBS while it takes at most
/// [`joint::CBS_NODES_FIRST`] CT nodes, else the joint search, whose optimal plan is within any
/// `w` (on weighted corridors focal search's bound can rise a cost unit per split), and where
/// that would take too many states, focal CBS to the end.
fn solve_few_focal(
    instance: &Instance,
    options: &Options,
    started: Instant,
) -> Result<Plan, PlanError> {
    let n = instance.n_agents();
    let left = options.halt.max_expansions;
    let first = options.clone().with_halt(Halt {
        max_expansions: Some(
            left.map_or(joint::CBS_NODES_FIRST, |l| l.min(joint::CBS_NODES_FIRST)),
        ),
        ..options.halt
    });
    let none = vec![Vec::new(); n];
    let (mut stats, cbs_bound, upper_bound) =
        match search_fleet(instance, &first, none.clone(), Default::default(), started) {
            // This search's own budget ran out, not the caller's.
            Err(PlanError::Halted {
                reason: HaltReason::Expansions,
                lower_bound,
                upper_bound,
                stats,
                ..
            }) if left.is_none_or(|l| l > joint::CBS_NODES_FIRST) => (
                stats.map(|s| *s).unwrap_or_default(),
                lower_bound,
                upper_bound,
            ),
            found => return found,
        };
    let agents: Vec<usize> = (0..n).collect();
    // The joint search halts only at the deadline, and says neither how long the whole took
    // nor what CBS found before it.
    let found = joint::solve(instance, &agents, &options.halt)
        .map_err(|e| halted_whole(e, (cbs_bound, upper_bound), started, &stats))?;
    match found {
        Some(found) => {
            stats.groups_joint += 1;
            stats.total_s = started.elapsed().as_secs_f64();
            let found: Vec<Rc<low_level::Path>> = found.into_iter().map(Rc::new).collect();
            let optimum = found.iter().map(|p| p.cost).sum();
            Ok(plan_of(instance, options, &found, optimum, stats))
        }
        // The first search's work and bound count towards the whole.
        None => search_fleet(instance, options, none, (stats, cbs_bound), started),
    }
}

/// The fleet's constraint tree, after earlier searches (independence detection's groups, or
/// focal mode's first CBS on a few agents) left it `grouped`: what they did and the lower
/// bound they showed.
fn search_fleet(
    instance: &Instance,
    options: &Options,
    base: Vec<Vec<Constraint>>,
    (grouped, grouped_bound): (Stats, u64),
    started: Instant,
) -> Result<Plan, PlanError> {
    let agents: Vec<usize> = (0..instance.n_agents()).collect();
    let unconstrained = base.iter().all(Vec::is_empty);
    // Focal mode: an optimal search beside it may prove an incumbent within `w` sooner than
    // focal search's own bound does. The two share the memory limit.
    let focal = options.suboptimality.is_some()
        && options.bound_search.is_some()
        && options.incumbent_after.is_some()
        && unconstrained;
    let shared = focal.then(|| Options {
        memory_limit: options.memory_limit / 2,
        ..options.clone()
    });
    let bound_options = shared.as_ref().map(|o| Options {
        suboptimality: None,
        incumbent_after: None,
        halt: Halt {
            deadline: o.halt.deadline,
            max_expansions: None,
        },
        ..o.clone()
    });
    let bound_stats = std::cell::Cell::new((0, 0.0));
    let bound = bound_options
        .as_ref()
        .map(|o| cbs::Cbs::new(instance, o, agents.clone(), base.clone()));
    let search_options = shared.as_ref().unwrap_or(options);
    let mut search = cbs::Cbs::new(instance, search_options, agents, base);
    if unconstrained {
        let mut anytime = realtime::Anytime::new(instance);
        let source = Box::new(move |halt: &Halt, work: Option<u64>| anytime.round(halt, work));
        search = search.with_incumbent_source(source);
    }
    if let Some(bound) = bound {
        search = search.with_bound_source(bound_source(bound, &bound_stats));
    }
    let outcome = search.run();
    (search.stats.bound_nodes, search.stats.bound_s) = bound_stats.get();
    search.stats.absorb(&grouped);
    let outcome =
        outcome.map_err(|e| halted_whole(e, (grouped_bound, None), started, &search.stats))?;
    let mut found = outcome.paths;
    let proven = found.iter().map(|p| p.cost).sum::<u64>() <= outcome.lower_bound;
    if options.suboptimality.is_some() && options.polish_iterations > 0 && unconstrained && !proven
    {
        let started = Instant::now();
        let cells = found.iter().map(|p| p.cells.clone()).collect();
        let polished = realtime::polish(instance, cells, options.polish_iterations, &options.halt);
        found = polished.into_iter().map(Rc::new).collect();
        search.stats.polish_s = started.elapsed().as_secs_f64();
    }
    Ok(plan_of(
        instance,
        options,
        &found,
        outcome.lower_bound,
        search.stats,
    ))
}

/// `error`, when a halt, as the halt of the whole [`solve`]: its bounds at least as good as
/// `known` (a lower bound, a plan's cost) from an earlier search, with the time since `started`
/// and `stats`.
fn halted_whole(
    error: PlanError,
    known: (u64, Option<u64>),
    started: Instant,
    stats: &Stats,
) -> PlanError {
    match error {
        PlanError::Halted {
            reason,
            lower_bound,
            upper_bound,
            ..
        } => PlanError::Halted {
            reason,
            lower_bound: lower_bound.max(known.0),
            upper_bound: upper_bound.into_iter().chain(known.1).min(),
            runtime_s: started.elapsed().as_secs_f64(),
            stats: Some(Box::new(stats.clone())),
        },
        other => other,
    }
}

/// What independence detection leaves to the fleet's search.
enum Groups {
    /// It solved the instance.
    Done(Plan),
    /// It did not: the options for the fleet's search (the CT nodes and time left), the lower
    /// bound the groups showed, and what their searches did.
    Left {
        options: Options,
        lower_bound: u64,
        stats: Stats,
    },
}

/// The share of the time left, in percent, that independence detection may use before the
/// fleet's search takes over. den520d random-2 K=200 is solved by the groups, in 19 to 30 s
/// of a 60 s limit on this machine as its load varies: half the time left it almost nothing to
/// spare on a slow run.
/// The fleet's search solves den520d random-1 K=200 in about 26 s; the groups hand it over
/// after 10 s, when one of them would pass 24 agents.
const GROUPS_SHARE_PERCENT: u32 = 60;

/// Optimal planning by independence detection ([`Options::independence`]), given at most
/// [`GROUPS_SHARE_PERCENT`] of the time `options.halt`'s deadline leaves after `started`: where
/// the groups do not finish in it, or merge into too large a group, the fleet's search, with
/// its incumbents, gets the rest.
fn by_groups(
    instance: &Instance,
    options: &Options,
    started: Instant,
) -> Result<Groups, PlanError> {
    let now = Instant::now();
    // Divided first, so that no deadline, however far, overflows the product.
    let groups_end = |deadline: Instant| {
        now + deadline.saturating_duration_since(now) / 100 * GROUPS_SHARE_PERCENT
    };
    let halt = Halt {
        deadline: options.halt.deadline.map(groups_end),
        ..options.halt
    };
    let mut stats = Stats::default();
    let found =
        cbs::independence::solve_by_groups(instance, &options.clone().with_halt(halt), &mut stats);
    stats.total_s = started.elapsed().as_secs_f64();
    let lower_bound = match found {
        Ok(Grouped::Solved(outcome)) => {
            let (paths, bound) = (&outcome.paths, outcome.lower_bound);
            return Ok(Groups::Done(plan_of(
                instance, options, paths, bound, stats,
            )));
        }
        Ok(Grouped::Joined) => 0,
        Err(PlanError::Halted {
            reason: HaltReason::Deadline,
            lower_bound,
            ..
        }) if options.halt.deadline.is_some_and(|d| Instant::now() < d) => lower_bound,
        Err(PlanError::Halted {
            reason,
            lower_bound,
            upper_bound,
            ..
        }) => {
            return Err(PlanError::Halted {
                reason,
                lower_bound,
                upper_bound,
                runtime_s: stats.total_s,
                stats: Some(Box::new(stats)),
            });
        }
        Err(e) => return Err(e),
    };
    let halt = Halt {
        max_expansions: cbs::independence::nodes_left(options, &stats),
        ..options.halt
    };
    // A fleet no larger than a group is searched as a group would be, pairs only. Seven agents
    // at a door of room-64-64-8 (random-2's agents 3, 15, 19, 22, 26, 36 and 44), which the
    // groups of the whole scenario solve in 29 s, were still open after 60 s alone: the fleet's
    // search spent 59 s of it weighing triples and components of up to six of the seven.
    let heuristic = if instance.n_agents() <= cbs::independence::LARGEST_GROUP {
        options.heuristic.for_groups()
    } else {
        options.heuristic
    };
    Ok(Groups::Left {
        options: Options {
            heuristic,
            ..options.clone().with_halt(halt)
        },
        lower_bound,
        stats,
    })
}

/// The plan of the paths `found` (one per agent), proven to cost at least `lower_bound`.
fn plan_of(
    instance: &Instance,
    options: &Options,
    found: &[Rc<low_level::Path>],
    lower_bound: u64,
    stats: Stats,
) -> Plan {
    let grid = instance.grid();
    let paths: Vec<Vec<Cell>> = found
        .iter()
        .map(|p| p.cells.iter().map(|&c| grid.cell(c)).collect())
        .collect();
    let costs: Vec<u64> = found.iter().map(|p| p.cost).collect();
    let soc = costs.iter().sum();
    let makespan = paths.iter().map(|p| p.len() - 1).max().unwrap_or(0);
    Plan {
        paths,
        costs,
        soc,
        makespan,
        lower_bound,
        is_optimal: options.suboptimality.is_none() || lower_bound == soc,
        stats,
    }
}
