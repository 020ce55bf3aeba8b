//! Independence detection (Standley 2010): optimal planning as groups of agents that do not
//! meet.
//!
//! Why: on a large map the conflicts come in small clusters far apart. One constraint tree
//! over every agent explores the product of the clusters' alternatives: while one cluster's
//! cost is still open, the same-cost resolutions of all the others are redone below each of
//! its nodes (den520d random-1 with 200 agents: ten pairs' target conflicts split about 2 930
//! times each in 60 s).
//!
//! How: each agent starts as a group of its own with its cheapest path. When two groups'
//! paths conflict, one is replanned at its cost clear of the other's paths, or the other
//! clear of the first's; failing that, they merge and the merged group is solved optimally by
//! CBS over its agents alone. Every group's search holds the other groups' paths in its
//! conflict-avoidance table, so that a tie goes to the path that keeps clear of them.
//!
//! Why it is exact: a group's optimal cost without the other agents is at most what its agents
//! pay in any plan of the whole fleet, so the groups' costs sum to a lower bound on the
//! optimum. Once no two groups conflict, their paths together are a plan of that cost.

use std::cell::RefCell;
use std::rc::Rc;

use super::conflict;
use super::{Cbs, Outcome, record, tally};
use crate::plan::constraints::Constraint;
use crate::plan::hash::FxSet;
use crate::plan::joint;
use crate::plan::low_level::Path;
use crate::plan::realtime::Anytime;
use crate::plan::solution::ConflictTally;
use crate::plan::{Halt, HaltReason, Instance, Options, PlanError, Stats};

/// CT nodes a group's search for other paths of the same cost, clear of another group's, may
/// expand before the two groups merge instead.
const AVOID_NODE_LIMIT: u64 = 64;

/// Merged groups of more agents than this are left to the fleet's search, as are those of more
/// than half the fleet. The group searches weigh pairs only, and the fleet's search weighs
/// triples and the conflict graph's components too. On den520d random-1 K=200 a merge made a
/// group of 25 agents at 9.9 s, whose search then ran for the other 20 s of the groups' share
/// without finishing; the fleet's search alone solves that instance in 26 s. Of nine solved
/// benchmark instances traced, the largest group searched is 21 agents (random-32-32-20
/// random-1 K=50); with this limit the benchmark solves the same 41 instances. A fleet of at most
/// this many agents is searched as a group is, pairs only (see `plan::by_groups`).
pub(crate) const LARGEST_GROUP: usize = 24;

/// What [`solve_by_groups`] found.
pub(crate) enum Grouped {
    /// No two groups conflict: an optimal plan, one path per instance agent.
    Solved(Outcome),
    /// The conflicts joined more than half the agents, or more than [`LARGEST_GROUP`], into one
    /// group: the search over all of them is the caller's to run (with its incumbents).
    Joined,
}

/// A group: its agents (instance indices, ascending), their optimal cost without the other
/// agents, and an id no other group ever has (merging makes a new one).
struct Group {
    agents: Vec<usize>,
    cost: u64,
    id: usize,
}

/// Plans `instance` by independence detection in optimal mode, adding what the group searches
/// did to `stats` (and the conflicts of the agents' cheapest paths as its initial conflicts).
///
/// Standley's rules: when two groups conflict for the first time, one is replanned at the same
/// cost clear of the other's paths, or else the other clear of the first's; when that fails, or
/// when they conflict again, they merge and the merged group is solved optimally.
///
/// # Errors
/// [`PlanError::Infeasible`] when a group has no plan (then the fleet has none);
/// [`PlanError::Halted`] when `options.halt` fires during a group's search, with the groups'
/// costs (the halted one's bound) summed as the lower bound.
pub(crate) fn solve_by_groups(
    instance: &Instance,
    options: &Options,
    stats: &mut Stats,
) -> Result<Grouped, PlanError> {
    let anytime = RefCell::new(Anytime::new(instance));
    let grouped = detect(instance, options, &anytime, stats, LARGEST_GROUP);
    // The groups' searches saw their share of it only.
    stats.incumbent_soc = anytime.borrow().best_soc();
    grouped
}

/// [`solve_by_groups`] with the fleet's anytime planner, which the groups' searches ask for
/// their incumbents, and groups of at most `largest` agents.
fn detect<'a>(
    instance: &'a Instance,
    options: &Options,
    anytime: &RefCell<Anytime<'a>>,
    stats: &mut Stats,
    largest: usize,
) -> Result<Grouped, PlanError> {
    let n = instance.n_agents();
    let fleet = Fleet {
        instance,
        options,
        anytime,
    };
    stats.initial_conflicts = tally(n);
    let mut paths: Vec<Rc<Path>> = Vec::with_capacity(n);
    let mut groups: Vec<Group> = Vec::with_capacity(n);
    for agent in 0..n {
        let outcome = fleet
            .solve_group(&[agent], None, None, &paths, stats)
            .map_err(|e| halted_with(e, paths.iter().map(|p| p.cost).sum(), None))?;
        groups.push(Group {
            agents: vec![agent],
            cost: outcome.lower_bound,
            id: agent,
        });
        paths.extend(outcome.paths);
    }
    stats.largest_group = 1;
    let mut meets = Meetings::new(instance, &paths, &mut stats.initial_conflicts);
    let mut next_id = n;
    let mut tried: FxSet<(usize, usize)> = FxSet::default();
    loop {
        let mut group_of = vec![0; n];
        for (g, group) in groups.iter().enumerate() {
            for &agent in &group.agents {
                group_of[agent] = g;
            }
        }
        let Some((a, b)) = meets.first(|a, b| group_of[a] != group_of[b]) else {
            let lower_bound = groups.iter().map(|g| g.cost).sum();
            return Ok(Grouped::Solved(Outcome { paths, lower_bound }));
        };
        let (ga, gb) = (group_of[a], group_of[b]);
        let others = |excluded: &[usize]| -> u64 {
            let mut sum = 0;
            for (g, group) in groups.iter().enumerate() {
                if !excluded.contains(&g) {
                    sum += group.cost;
                }
            }
            sum
        };
        let pair = (
            groups[ga].id.min(groups[gb].id),
            groups[ga].id.max(groups[gb].id),
        );
        if tried.insert(pair) {
            // The smaller group first: its search is the cheaper one.
            let order = if groups[ga].agents.len() <= groups[gb].agents.len() {
                [(ga, gb), (gb, ga)]
            } else {
                [(gb, ga), (ga, gb)]
            };
            let mut cleared = false;
            for (moved, kept) in order {
                let group = &groups[moved];
                let clear = Clear {
                    constraints: clear_of(instance, &groups[kept].agents, &paths),
                    cost: group.cost,
                };
                let left = nodes_left(options, stats);
                let found = fleet.solve_group(
                    &group.agents,
                    Some(clear),
                    Some(AVOID_NODE_LIMIT),
                    &paths,
                    stats,
                );
                match found {
                    Ok(outcome) if outcome.lower_bound <= group.cost => {
                        for (&agent, path) in group.agents.iter().zip(outcome.paths) {
                            paths[agent] = path;
                            meets.update(agent, &paths);
                        }
                        cleared = true;
                        stats.groups_cleared += 1;
                        break;
                    }
                    // The fleet's halt, not this search's budget: the groups' costs bound it.
                    Err(PlanError::Halted { reason, .. })
                        if reason != HaltReason::Expansions
                            || left.is_some_and(|l| l <= AVOID_NODE_LIMIT) =>
                    {
                        return Err(PlanError::Halted {
                            reason,
                            lower_bound: others(&[]),
                            upper_bound: anytime.borrow().best_soc(),
                            runtime_s: 0.0,
                            stats: None,
                        });
                    }
                    // Unsolved within its budget, or no plan at this cost: not clear.
                    _ => {}
                }
            }
            if cleared {
                continue;
            }
        }
        let mut agents = [groups[ga].agents.as_slice(), groups[gb].agents.as_slice()].concat();
        agents.sort_unstable();
        let halted = |e| halted_with(e, others(&[ga, gb]), anytime.borrow().best_soc());
        let few = options.joint_search && agents.len() <= joint::MAX_AGENTS;
        // Past half the fleet, or past `largest` agents, the fleet's own search (with triples
        // and components) costs about as much as the group's and spares the next merges'
        // searches from scratch.
        if !few && (2 * agents.len() > n || agents.len() > largest) {
            return Ok(Grouped::Joined);
        }
        let bound = groups[ga].cost + groups[gb].cost;
        stats.groups_merged += 1;
        stats.largest_group = stats.largest_group.max(agents.len());
        let outcome = if few {
            fleet.solve_few(&agents, &paths, stats).map_err(halted)?
        } else {
            fleet
                .solve_group(&agents, None, None, &paths, stats)
                .map_err(halted)?
        };
        debug_assert!(outcome.lower_bound >= bound);
        for (&agent, path) in agents.iter().zip(outcome.paths) {
            paths[agent] = path;
            meets.update(agent, &paths);
        }
        let merged = Group {
            agents,
            cost: outcome.lower_bound,
            id: next_id,
        };
        next_id += 1;
        let (first, second) = (ga.min(gb), ga.max(gb));
        groups.swap_remove(second);
        groups[first] = merged;
    }
}

/// Which pairs of agents' paths conflict, kept up to date as paths change.
struct Meetings<'a> {
    instance: &'a Instance,
    /// Per agent, a bit per other agent: set when their paths conflict.
    rows: Vec<Vec<u64>>,
    found: Vec<conflict::Conflict>,
}

impl<'a> Meetings<'a> {
    /// The conflicts among `paths`, each also recorded in `tally`.
    fn new(instance: &'a Instance, paths: &[Rc<Path>], tally: &mut ConflictTally) -> Meetings<'a> {
        let n = paths.len();
        let mut meets = Meetings {
            instance,
            rows: vec![vec![0; n.div_ceil(64)]; n],
            found: Vec::new(),
        };
        let identity: Vec<usize> = (0..n).collect();
        for a in 0..n {
            for b in a + 1..n {
                if meets.check(a, b, paths) {
                    for c in &meets.found {
                        record(tally, c, &identity, instance);
                    }
                }
            }
        }
        meets
    }

    /// Whether `a`'s and `b`'s paths conflict, with the bits set to say so.
    fn check(&mut self, a: usize, b: usize, paths: &[Rc<Path>]) -> bool {
        self.found.clear();
        let (goal_a, goal_b) = (self.instance.goal(a), self.instance.goal(b));
        conflict::find(a, &paths[a], goal_a, b, &paths[b], goal_b, &mut self.found);
        let meet = !self.found.is_empty();
        for (x, y) in [(a, b), (b, a)] {
            let (word, bit) = (y / 64, 1u64 << (y % 64));
            if meet {
                self.rows[x][word] |= bit;
            } else {
                self.rows[x][word] &= !bit;
            }
        }
        meet
    }

    /// `agent`'s path changed: its conflicts with everyone else, again.
    fn update(&mut self, agent: usize, paths: &[Rc<Path>]) {
        for other in (0..paths.len()).filter(|&o| o != agent) {
            self.check(agent, other, paths);
        }
    }

    /// The first conflicting pair `(a, b)`, `a < b`, that `counts`.
    fn first(&self, counts: impl Fn(usize, usize) -> bool) -> Option<(usize, usize)> {
        for (a, row) in self.rows.iter().enumerate() {
            for (w, &word) in row.iter().enumerate() {
                let mut bits = word;
                while bits != 0 {
                    let b = w * 64 + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    if a < b && counts(a, b) {
                        return Some((a, b));
                    }
                }
            }
        }
        None
    }
}

/// What a group's other plan must be: clear of another group's paths, and no dearer than the
/// group's plan so far (a dearer one is of no use: the groups merge instead).
struct Clear {
    /// From [`clear_of`].
    constraints: Vec<Constraint>,
    cost: u64,
}

/// Constraints that keep an agent clear of the paths of `agents`: never where one of them is
/// at the same time, never swapping with one, never on a goal one of them sits at.
fn clear_of(instance: &Instance, agents: &[usize], paths: &[Rc<Path>]) -> Vec<Constraint> {
    let mut constraints = Vec::new();
    for &other in agents {
        let cells = &paths[other].cells;
        for t in 1..cells.len() {
            let t32 = t as u32;
            constraints.push(Constraint::Vertex {
                cell: cells[t],
                t: t32,
            });
            if cells[t] != cells[t - 1] {
                constraints.push(Constraint::Edge {
                    from: cells[t],
                    to: cells[t - 1],
                    t: t32,
                });
            }
        }
        constraints.push(Constraint::Barrier {
            cell: instance.goal(other),
            t: paths[other].arrival(),
        });
    }
    constraints
}

/// The fleet the groups belong to, and its anytime planner.
struct Fleet<'s, 'a> {
    instance: &'a Instance,
    options: &'s Options,
    anytime: &'s RefCell<Anytime<'a>>,
}

impl Fleet<'_, '_> {
    /// A merged group of at most [`joint::MAX_AGENTS`] agents, solved optimally alone: by CBS
    /// while it takes at most [`joint::CBS_NODES_FIRST`] CT nodes (its paths avoid the other
    /// groups' where a tie allows, which the joint search cannot do), else by the joint
    /// search, and where that would take too many states, by CBS to the end.
    fn solve_few(
        &self,
        agents: &[usize],
        paths: &[Rc<Path>],
        stats: &mut Stats,
    ) -> Result<Outcome, PlanError> {
        let left = nodes_left(self.options, stats);
        match self.solve_group(agents, None, Some(joint::CBS_NODES_FIRST), paths, stats) {
            // This search's own budget ran out, not the fleet's.
            Err(PlanError::Halted {
                reason: HaltReason::Expansions,
                ..
            }) if left.is_none_or(|l| l > joint::CBS_NODES_FIRST) => {}
            found => return found,
        }
        match joint::solve(self.instance, agents, &self.options.halt)? {
            Some(found) => {
                stats.groups_joint += 1;
                Ok(Outcome {
                    lower_bound: found.iter().map(|p| p.cost).sum(),
                    paths: found.into_iter().map(Rc::new).collect(),
                })
            }
            None => self.solve_group(agents, None, None, paths, stats),
        }
    }

    /// Solves `agents` optimally alone, avoiding where a tie allows the paths in `paths` of
    /// everyone else, within `budget` CT nodes (and what the fleet's budget leaves); adds its
    /// statistics to `stats`. With `clear`, kept clear of another group, at no more than its
    /// cost ([`PlanError::Infeasible`] when there is no such plan); without, asking the fleet's
    /// anytime plan, restricted to `agents`, for incumbents.
    fn solve_group(
        &self,
        agents: &[usize],
        clear: Option<Clear>,
        budget: Option<u64>,
        paths: &[Rc<Path>],
        stats: &mut Stats,
    ) -> Result<Outcome, PlanError> {
        let left = nodes_left(self.options, stats);
        let max_expansions = match (left, budget) {
            (Some(l), Some(b)) => Some(l.min(b)),
            (l, b) => l.or(b),
        };
        let options = Options {
            halt: Halt {
                max_expansions,
                ..self.options.halt
            },
            heuristic: self.options.heuristic.for_groups(),
            ..self.options.clone()
        };
        let (constraints, cap) = match clear {
            Some(Clear { constraints, cost }) => (constraints, Some(cost)),
            None => (Vec::new(), None),
        };
        let base = vec![constraints; agents.len()];
        let avoid = (0..paths.len())
            .filter(|a| !agents.contains(a))
            .map(|a| Rc::clone(&paths[a]))
            .collect();
        let mut search = Cbs::new(self.instance, &options, agents.to_vec(), base).avoiding(avoid);
        if let Some(cap) = cap {
            search = search.at_most(cap);
        } else {
            // The fleet's anytime plan, restricted to the group: a plan of the group alone.
            let anytime = self.anytime;
            let source = Box::new(move |halt: &Halt, work: Option<u64>| {
                let mut anytime = anytime.borrow_mut();
                anytime.round(halt, work)?;
                let best = anytime.best();
                Ok(best.map(|paths| agents.iter().map(|&a| paths[a].clone()).collect()))
            });
            search = search.with_incumbent_source(source);
        }
        let result = search.run();
        stats.absorb(&search.stats);
        let mut outcome = result?;
        outcome.lower_bound = outcome.paths.iter().map(|p| p.cost).sum();
        Ok(outcome)
    }
}

/// The CT nodes `options.halt` leaves after the searches counted in `stats`.
pub(crate) fn nodes_left(options: &Options, stats: &Stats) -> Option<u64> {
    let max = options.halt.max_expansions?;
    Some(max.saturating_sub(stats.nodes_expanded))
}

/// A group search's halt as the whole search's: its lower bound plus `others`, the other
/// groups' bounds, since the groups partition the agents.
fn halted_with(error: PlanError, others: u64, upper_bound: Option<u64>) -> PlanError {
    match error {
        PlanError::Halted {
            reason,
            lower_bound,
            ..
        } => PlanError::Halted {
            reason,
            lower_bound: lower_bound + others,
            upper_bound,
            runtime_s: 0.0,
            stats: None,
        },
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use std::cell::RefCell;

    use super::{Grouped, LARGEST_GROUP, detect};
    use crate::plan::instance::fixture::instance;
    use crate::plan::realtime::Anytime;
    use crate::plan::{self, Instance, Options, PlanError, Stats};

    /// Two head-on pairs in rooms joined by a long corridor: each pair must give way inside its
    /// own room, and neither pair comes near the other.
    fn two_rooms() -> Instance {
        let rows = "....#########....\n.................\n....#########....";
        let trips = [
            ((0, 1), (3, 1)),
            ((3, 1), (0, 1)),
            ((13, 1), (16, 1)),
            ((16, 1), (13, 1)),
        ];
        instance(rows, &trips)
    }

    #[test]
    fn far_apart_clusters_are_solved_alone_and_their_costs_summed() {
        let instance = two_rooms();
        let plan = plan::solve(&instance, &Options::default()).unwrap();
        let whole_fleet = Options {
            independence: false,
            ..Options::default()
        };
        let alone = plan::solve(&instance, &whole_fleet).unwrap();
        assert!(plan.is_optimal);
        assert_eq!(plan.soc, alone.soc);
        assert_eq!(
            plan::validate(&instance, &plan.paths).unwrap().soc,
            plan.soc
        );
        assert_eq!(plan.stats.groups_merged, 2, "one merge per pair");
        assert_eq!(plan.stats.largest_group, 2);
        assert!(plan.stats.initial_conflicts.total() >= 2);
    }

    /// Two rooms of 5 × 3 joined by a corridor. In each, a pair along the middle row and a pair
    /// down the middle column cross head-on: the four merge into one group.
    fn two_crossings() -> Instance {
        let rows = ".....#########.....\n...................\n.....#########.....";
        let crossing = |x: u32| {
            let (row, column) = (((x, 1), (x + 4, 1)), ((x + 2, 0), (x + 2, 2)));
            [row, (row.1, row.0), column, (column.1, column.0)]
        };
        instance(rows, &[crossing(0), crossing(14)].concat())
    }

    /// What detection makes of `instance`, with merged groups of at most `largest` agents.
    fn grouped(
        instance: &Instance,
        options: &Options,
        largest: usize,
    ) -> Result<Grouped, PlanError> {
        let anytime = RefCell::new(Anytime::new(instance));
        detect(instance, options, &anytime, &mut Stats::default(), largest)
    }

    #[test]
    fn merged_groups_weigh_pairs_only() {
        let instance = two_crossings();
        let plan = plan::solve(&instance, &Options::default()).unwrap();
        let whole_fleet = Options {
            independence: false,
            ..Options::default()
        };
        let alone = plan::solve(&instance, &whole_fleet).unwrap();
        assert!(
            alone.stats.wdg_triples > 0,
            "the fleet's search weighs no triples: the case tests nothing"
        );
        assert_eq!(plan.stats.largest_group, 4);
        assert_eq!(plan.stats.wdg_triples, 0);
        assert!(plan.is_optimal);
        assert_eq!(plan.soc, alone.soc);
    }

    #[test]
    fn a_fleet_no_larger_than_a_group_weighs_pairs_only_after_the_groups() {
        // One room of two_crossings: its merges pass half of the four agents.
        let rows = ".....\n.....\n.....";
        let (row, column) = (((0, 1), (4, 1)), ((2, 0), (2, 2)));
        let instance = instance(rows, &[row, (row.1, row.0), column, (column.1, column.0)]);
        // Without the joint search, which takes fleets of up to four agents.
        let options = Options {
            joint_search: false,
            ..Options::default()
        };
        let whole_fleet = Options {
            independence: false,
            ..options.clone()
        };
        // Four agents in an open room always have a plan: an `unwrap` that fails here is this
        // test failing, as it should.
        let alone = plan::solve(&instance, &whole_fleet).unwrap();
        assert!(
            alone.stats.wdg_triples > 0,
            "the fleet's search weighs no triples: the case tests nothing"
        );
        assert!(
            matches!(
                grouped(&instance, &options, LARGEST_GROUP),
                Ok(Grouped::Joined)
            ),
            "the groups do not hand over: the case tests nothing"
        );
        let plan = plan::solve(&instance, &options).unwrap();
        assert_eq!(plan.stats.wdg_triples + plan.stats.wdg_components, 0);
        assert!(plan.is_optimal);
        assert_eq!(plan.soc, alone.soc);
    }

    #[test]
    fn a_merge_past_the_largest_group_is_left_to_the_fleets_search() {
        let instance = two_crossings();
        // Without the joint search, which takes merged groups of up to four agents past the rule.
        let options = Options {
            joint_search: false,
            ..Options::default()
        };
        assert!(matches!(
            grouped(&instance, &options, 4),
            Ok(Grouped::Solved(_))
        ));
        assert!(matches!(
            grouped(&instance, &options, 3),
            Ok(Grouped::Joined)
        ));
    }

    #[test]
    fn a_group_that_can_keep_clear_at_the_same_cost_is_not_merged() {
        // a0's first cheapest path goes through (2, 1) at the step a1 passes it; its others,
        // down the right edge, are as cheap and keep clear.
        let instance = instance(".#..\n....\n....", &[((2, 2), (3, 0)), ((3, 1), (1, 1))]);
        let plan = plan::solve(&instance, &Options::default()).unwrap();
        assert!(
            plan.stats.initial_conflicts.total() > 0,
            "the cheapest paths no longer meet: the case tests nothing"
        );
        assert_eq!(
            (plan.stats.groups_cleared, plan.stats.groups_merged),
            (1, 0)
        );
        assert_eq!(plan.stats.largest_group, 1);
        assert_eq!(plan.soc, 5);
        assert_eq!(plan::validate(&instance, &plan.paths).unwrap().soc, 5);
    }

    #[test]
    fn a_budget_of_nodes_halts_the_groups_with_a_sound_bound() {
        let instance = two_rooms();
        let optimum = plan::solve(&instance, &Options::default()).unwrap().soc;
        let halt = plan::Halt {
            deadline: None,
            max_expansions: Some(1),
        };
        match plan::solve(&instance, &Options::default().with_halt(halt)) {
            Err(plan::PlanError::Halted {
                lower_bound, stats, ..
            }) => {
                assert!(lower_bound <= optimum, "{lower_bound} > {optimum}");
                assert!(stats.is_some_and(|s| s.nodes_expanded <= 1));
            }
            other => panic!("expected a halt, got {other:?}"),
        }
    }
}
