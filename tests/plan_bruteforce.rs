//! Property test: on tiny random weighted instances with priorities, CBS finds exactly the optimal
//! sum of costs of a brute-force joint-state search, and every plan passes `validate`.
//!
//! The brute force searches joint states (every agent's cell, and which agents have made their
//! final arrival) with Dijkstra; an agent on its goal may "finish" at no cost and then stays there
//! for good, exactly the cost model of `plan::solve`.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use proptest::prelude::*;
use sitefleet::plan::{
    self, Agent, Cell, Grid, Halt, HaltReason, HighLevelHeuristic, InitialPaths, Instance, Options,
    PlanError,
};

type Joint = (Vec<u32>, u32);

/// The optimal sum of costs by joint-state Dijkstra, or `None` when no plan exists.
fn brute_force(width: u32, height: u32, costs: &[Option<u32>], agents: &[Agent]) -> Option<u64> {
    let idx = |c: Cell| c.y * width + c.x;
    let neighbours = |cell: u32| -> Vec<u32> {
        let (x, y) = (cell % width, cell / width);
        let mut out = vec![cell];
        if y > 0 {
            out.push(cell - width);
        }
        if x > 0 {
            out.push(cell - 1);
        }
        if x + 1 < width {
            out.push(cell + 1);
        }
        if y + 1 < height {
            out.push(cell + width);
        }
        out.retain(|&c| costs[c as usize].is_some());
        out
    };
    let n = agents.len();
    let goals: Vec<u32> = agents.iter().map(|a| idx(a.goal)).collect();
    let start: Joint = (agents.iter().map(|a| idx(a.start)).collect(), 0);
    let all = (1u32 << n) - 1;
    let mut best: HashMap<Joint, u64> = HashMap::from([(start.clone(), 0)]);
    let mut heap = BinaryHeap::from([Reverse((0u64, start))]);
    while let Some(Reverse((g, (cells, done)))) = heap.pop() {
        if best.get(&(cells.clone(), done)) != Some(&g) {
            continue;
        }
        if done == all {
            return Some(g);
        }
        let mut next: Vec<(Joint, u64)> = Vec::new();
        // Finishing is free and takes no time.
        for i in 0..n {
            if done & (1 << i) == 0 && cells[i] == goals[i] {
                next.push(((cells.clone(), done | (1 << i)), g));
            }
        }
        // One time step: every unfinished agent moves or waits.
        let options: Vec<Vec<u32>> = (0..n)
            .map(|i| {
                if done & (1 << i) != 0 {
                    vec![cells[i]]
                } else {
                    neighbours(cells[i])
                }
            })
            .collect();
        let mut choice = vec![0usize; n];
        'outer: loop {
            let moved: Vec<u32> = (0..n).map(|i| options[i][choice[i]]).collect();
            let vertex_ok = (0..n).all(|i| (i + 1..n).all(|j| moved[i] != moved[j]));
            let swap_ok = (0..n)
                .all(|i| (0..n).all(|j| i == j || !(moved[i] == cells[j] && moved[j] == cells[i])));
            if vertex_ok && swap_ok {
                let step: u64 = (0..n)
                    .filter(|&i| done & (1 << i) == 0)
                    .map(|i| {
                        u64::from(agents[i].priority)
                            * u64::from(costs[moved[i] as usize].unwrap_or(0))
                    })
                    .sum();
                next.push(((moved, done), g + step));
            }
            for i in 0..n {
                choice[i] += 1;
                if choice[i] < options[i].len() {
                    continue 'outer;
                }
                choice[i] = 0;
            }
            break;
        }
        for (state, ng) in next {
            if best.get(&state).is_none_or(|&old| ng < old) {
                best.insert(state.clone(), ng);
                heap.push(Reverse((ng, state)));
            }
        }
    }
    None
}

#[derive(Debug, Clone)]
struct Case {
    width: u32,
    height: u32,
    costs: Vec<Option<u32>>,
    agents: Vec<Agent>,
}

fn case() -> impl Strategy<Value = Case> {
    case_of(2..=4, 2..=4, 2..=3)
}

/// Random cases of `agents` agents on grids of `widths` × `heights` cells.
fn case_of(
    widths: std::ops::RangeInclusive<u32>,
    heights: std::ops::RangeInclusive<u32>,
    agents: std::ops::RangeInclusive<usize>,
) -> impl Strategy<Value = Case> {
    (widths, heights, agents, any::<bool>()).prop_flat_map(|(width, height, n_agents, uniform)| {
        let cells = (width * height) as usize;
        let cell = prop_oneof![1 => Just(None), 4 => (1u32..=5).prop_map(Some)];
        let costs = proptest::collection::vec(cell, cells);
        let picks = proptest::sample::subsequence(
            (0..cells as u32).collect::<Vec<_>>(),
            (2 * n_agents).min(cells),
        );
        let priorities = proptest::collection::vec(1u32..=3, n_agents);
        (
            costs,
            picks,
            proptest::sample::select(vec![0usize, 1]).prop_map(move |_| uniform),
            priorities,
        )
            .prop_map(move |(mut costs, picks, uniform, priorities)| {
                if uniform {
                    costs.iter_mut().flatten().for_each(|c| *c = 1);
                }
                let cell = |i: u32| Cell::new(i % width, i / width);
                let mut agents = Vec::new();
                let half = picks.len() / 2;
                // Starts are the first half of the picked cells, goals the second half, shuffled
                // by reversing so that agents cross.
                for i in 0..half {
                    let mut agent = Agent::new(
                        format!("a{i}"),
                        cell(picks[i]),
                        cell(picks[picks.len() - 1 - i]),
                    );
                    // Uniform grids get priorities too in every other agent: there an
                    // agent costs more exactly when it arrives later, whatever its priority.
                    agent.priority = if uniform && i % 2 == 0 {
                        1
                    } else {
                        priorities[i]
                    };
                    agents.push(agent);
                }
                Case {
                    width,
                    height,
                    costs,
                    agents,
                }
            })
    })
}

/// The case with its agents' start and goal cells open (cost 1 where they were blocked), so
/// that most four-agent cases make an instance.
fn with_open_ends(mut case: Case) -> Case {
    for agent in &case.agents {
        for cell in [agent.start, agent.goal] {
            let cost = &mut case.costs[(cell.y * case.width + cell.x) as usize];
            cost.get_or_insert(1);
        }
    }
    case
}

/// Maps where rectangle and corridor conflicts happen: an open room (3–5 × 3–5) or two end
/// columns joined by one-cell-wide corridors (5–7 × 3), with a few random cells opened or
/// closed, random costs 1–5 or uniform, and 2–3 agents placed to cross.
fn shaped_case() -> impl Strategy<Value = Case> {
    (
        any::<bool>(),
        3u32..=5,
        3u32..=5,
        5u32..=7,
        2usize..=3,
        any::<bool>(),
    )
        .prop_flat_map(|(open, w_open, h_open, w_corr, n_agents, uniform)| {
            let (width, height) = if open { (w_open, h_open) } else { (w_corr, 3) };
            let cells = (width * height) as usize;
            let base: Vec<bool> = (0..cells as u32)
                .map(|i| {
                    let (x, y) = (i % width, i / width);
                    open || x == 0 || x == width - 1 || y == 1
                })
                .collect();
            let flips =
                proptest::collection::vec(prop_oneof![9 => Just(false), 1 => Just(true)], cells);
            let weights = proptest::collection::vec(1u32..=5, cells);
            let order = Just((0..cells as u32).collect::<Vec<_>>()).prop_shuffle();
            let priorities = proptest::collection::vec(1u32..=3, n_agents);
            (flips, weights, order, priorities).prop_map(
                move |(flips, weights, order, priorities)| {
                    let costs: Vec<Option<u32>> = (0..cells)
                        .map(|i| {
                            (base[i] != flips[i]).then_some(if uniform { 1 } else { weights[i] })
                        })
                        .collect();
                    let free: Vec<u32> = order
                        .into_iter()
                        .filter(|&i| costs[i as usize].is_some())
                        .collect();
                    let cell = |i: u32| Cell::new(i % width, i / width);
                    let n = n_agents.min(free.len() / 2);
                    let agents = (0..n)
                        .map(|i| {
                            let mut agent = Agent::new(
                                format!("a{i}"),
                                cell(free[i]),
                                cell(free[2 * n - 1 - i]),
                            );
                            agent.priority = if uniform { 1 } else { priorities[i] };
                            agent
                        })
                        .collect();
                    Case {
                        width,
                        height,
                        costs,
                        agents,
                    }
                },
            )
        })
}

/// Rooms entered through doors, where rectangles start at an MDD singleton (the door) rather
/// than at the start: a room (3–5 × 3–5) with a west and a north door, each reached by a corridor
/// along the wall (when it runs away from the way the agent then goes, no path is monotone from
/// its start), lengths chosen so both agents reach their doors in step, the two agents' goals on
/// the far walls or inside, a few random cells flipped (closed in the room, opened in the walls),
/// a third agent inside the smaller rooms, and uniform costs in three cases of four.
fn door_case() -> impl Strategy<Value = Case> {
    (
        3u32..=5,
        3u32..=5,
        0u32..5,
        0u32..5,
        0u32..=2,
        any::<[bool; 4]>(),
        0u32..4,
    )
        .prop_flat_map(|(w, h, da, db, base, sides, weighted)| {
            let (da, db) = (da % h, db % w);
            // Corridor lengths that bring both agents to their doors on one anti-diagonal
            // (mostly: a corridor cut short by the grid's edge breaks it), so that they meet.
            let (la, lb) = (base + da.saturating_sub(db), base + db.saturating_sub(da));
            let (width, height) = (w + 5, h + 5);
            let cells = (width * height) as usize;
            let mut open = vec![false; cells];
            let mut set = |x: u32, y: u32| open[(y * width + x) as usize] = true;
            for y in 3..3 + h {
                for x in 3..3 + w {
                    set(x, y);
                }
            }
            // West door and its corridor up or down column 1; north door and its corridor left
            // or right along row 1.
            let (ya, xb) = (3 + da, 3 + db);
            set(2, ya);
            set(xb, 2);
            // `len + 1` cells from `from` on, towards 0 or away from it, kept within `1 ..= last`.
            let run = |from: u32, len: u32, towards_zero: bool, last: u32| -> Vec<u32> {
                (0..=len)
                    .map(|i| {
                        if towards_zero {
                            from.saturating_sub(i).max(1)
                        } else {
                            (from + i).min(last)
                        }
                    })
                    .collect()
            };
            let run_a = run(ya, la, sides[0], height - 2);
            let run_b = run(xb, lb, sides[1], width - 2);
            run_a.iter().for_each(|&y| set(1, y));
            run_b.iter().for_each(|&x| set(x, 1));
            let start_a = Cell::new(1, *run_a.last().unwrap());
            let start_b = Cell::new(*run_b.last().unwrap(), 1);
            let flips =
                proptest::collection::vec(prop_oneof![9 => Just(false), 1 => Just(true)], cells);
            let weights = proptest::collection::vec(1u32..=5, cells);
            let goals = (0..h, 0..w, 0..w * h, 0..w * h);
            let priorities = proptest::collection::vec(1u32..=3, 3);
            (Just(open), flips, weights, goals, priorities).prop_map(
                move |(open, flips, weights, (ga, gb, inside, third), priorities)| {
                    let room = |i: u32| Cell::new(3 + i % w, 3 + i / w);
                    let goal_a = if sides[2] {
                        Cell::new(3 + w, 3 + ga)
                    } else {
                        room(inside)
                    };
                    let goal_b = if sides[3] {
                        Cell::new(3 + gb, 3 + h)
                    } else {
                        room(inside ^ 1)
                    };
                    let mut agents = vec![
                        Agent::new("a0", start_a, goal_a),
                        Agent::new("a1", start_b, goal_b),
                    ];
                    if w * h <= 12 {
                        agents.push(Agent::new("a2", room(third), room(w * h - 1 - third)));
                    }
                    let idx = |c: Cell| (c.y * width + c.x) as usize;
                    let keep: Vec<usize> = agents
                        .iter()
                        .flat_map(|a| [idx(a.start), idx(a.goal)])
                        .collect();
                    let costs = (0..cells)
                        .map(|i| {
                            // A flip closes a room cell or opens a wall cell: another
                            // way in, which an agent's barrier must not forbid.
                            let free = keep.contains(&i) || open[i] != flips[i];
                            free.then_some(if weighted == 0 { weights[i] } else { 1 })
                        })
                        .collect();
                    for (agent, &p) in agents.iter_mut().zip(&priorities) {
                        agent.priority = p;
                    }
                    Case {
                        width,
                        height,
                        costs,
                        agents,
                    }
                },
            )
        })
}

/// The default options, optimal at `w = 1` and focal search above it.
fn default_options_at(w: f64) -> Options {
    if w > 1.0 {
        Options::default().with_suboptimality(w)
    } else {
        Options::default()
    }
}

/// The default options with CBS solving every merged group: the joint search would solve these
/// tiny cases whole, and the CBS techniques under test would not run.
fn cbs_defaults() -> Options {
    Options {
        joint_search: false,
        ..Options::default()
    }
}

/// Plain CBS with only rectangle reasoning, only corridor reasoning, each with conflict
/// prioritisation (the MDD-classified path), or every technique on (with bidirectional A*
/// initial paths, or the table's).
fn symmetry_options(which: usize) -> Options {
    let mut options = Options::plain();
    match which {
        0 => options.rectangle_reasoning = true,
        1 => options.corridor_reasoning = true,
        2 => {
            options.rectangle_reasoning = true;
            options.prioritize_conflicts = true;
        }
        3 => {
            options.corridor_reasoning = true;
            options.prioritize_conflicts = true;
            options.heuristic = HighLevelHeuristic::Cg;
        }
        4 => {
            options = Options {
                initial_paths: InitialPaths::Bidirectional,
                ..cbs_defaults()
            }
        }
        _ => options = cbs_defaults(),
    }
    options
}

fn instance(case: &Case) -> Option<Instance> {
    let grid = Grid::new(case.width, case.height, case.costs.clone()).ok()?;
    Instance::new(grid, case.agents.clone()).ok()
}

/// Whether a run out of CT-node budget fails the case or only has to report a sound bound.
#[derive(Clone, Copy, PartialEq)]
enum Budget {
    /// Must solve within the budget.
    MustSolve,
    /// Must solve within the budget, and prove an unsolvable instance unsolvable.
    Exact,
    /// A few weighted corridor-like cases need more than the budget of CBS (one 4 × 3 case with
    /// weights 1 and 4 is still open after 20 000 CT nodes with every CBS technique on: corridor
    /// reasoning is missing; the joint search solves it); the search must then halt with a
    /// lower bound at most the optimum.
    MayHalt,
}

/// Focal search must solve every case with a loose `w`; with a tight one it may run out of CT
/// nodes (then its bound is checked).
fn focal_budget(w: f64) -> Budget {
    if w >= 1.5 {
        Budget::MustSolve
    } else {
        Budget::MayHalt
    }
}

fn check(case: &Case, options: &Options, w: f64, budget: Budget) -> Result<(), TestCaseError> {
    let Some(instance) = instance(case) else {
        return Ok(());
    };
    let optimum = brute_force(case.width, case.height, &case.costs, &case.agents);
    // CBS cannot prove most unsolvable instances unsolvable (its tree is infinite); a small
    // budget is enough to check that it never returns a plan for them.
    let max_expansions = if optimum.is_some() || budget == Budget::Exact {
        2_000
    } else {
        50
    };
    let options = options.clone().with_halt(Halt {
        deadline: None,
        max_expansions: Some(max_expansions),
    });
    match (optimum, plan::solve(&instance, &options)) {
        (Some(opt), Ok(plan)) => {
            let cost = plan::validate(&instance, &plan.paths)
                .map_err(|e| TestCaseError::fail(format!("invalid plan: {e}")))?;
            prop_assert_eq!(cost.soc, plan.soc);
            if w <= 1.0 {
                prop_assert_eq!(plan.soc, opt);
            } else {
                prop_assert!(
                    plan.soc as f64 <= w * opt as f64,
                    "soc {} above {w} x {opt}",
                    plan.soc
                );
            }
            prop_assert!(
                plan.lower_bound <= opt && plan.soc as f64 <= w * plan.lower_bound as f64 + 1e-9
            );
        }
        (None, Ok(plan)) => prop_assert!(
            false,
            "found a plan {:?} for an unsolvable instance",
            plan.paths
        ),
        (Some(opt), Err(PlanError::Halted { lower_bound, .. })) if budget == Budget::MayHalt => {
            prop_assert!(lower_bound <= opt, "lower bound {lower_bound} above {opt}");
        }
        (Some(opt), Err(e)) => prop_assert!(false, "optimum {opt} exists but solve failed: {e}"),
        (None, Err(PlanError::Infeasible)) => {}
        (None, Err(PlanError::Halted { .. })) if budget != Budget::Exact => {}
        (None, Err(e)) => prop_assert!(false, "unexpected error {e}"),
    }
    Ok(())
}

proptest! {
    // A fixed seed keeps the run deterministic; raise `cases` locally for a long soak.
    #![proptest_config(ProptestConfig {
        cases: 2000,
        rng_seed: proptest::test_runner::RngSeed::Fixed(4),
        ..ProptestConfig::default()
    })]

    #[test]
    fn default_options_are_optimal(case in case()) {
        // Two or three agents: a conflict CBS does not settle quickly ends in a merged group of
        // at most three, which the joint search solves exactly or proves unsolvable.
        check(&case, &Options::default(), 1.0, Budget::Exact)?;
    }

    #[test]
    fn default_options_without_the_joint_search_are_optimal(case in case()) {
        check(&case, &cbs_defaults(), 1.0, Budget::MayHalt)?;
    }

    #[test]
    fn plain_cbs_is_optimal(case in case()) {
        check(&case, &Options::plain(), 1.0, Budget::MayHalt)?;
    }

    #[test]
    fn every_single_technique_is_optimal(case in case(), which in 0usize..11) {
        let mut options = Options::plain();
        match which {
            0 => options.prioritize_conflicts = true,
            1 => options.bypass = true,
            2 => options.target_reasoning = true,
            3 => options.heuristic = HighLevelHeuristic::Cg,
            4 => {
                options.target_reasoning = true;
                options.bypass = true;
            }
            5 => {
                options.dependency_splitting = true;
                options.prioritize_conflicts = true;
            }
            6 => options.heuristic = HighLevelHeuristic::Wdg,
            7 => options.independence = true,
            8 => options.heuristic = HighLevelHeuristic::WdgTriples,
            9 => options.conflict_gains = true,
            _ => options.heuristic = HighLevelHeuristic::WdgComponents,
        }
        check(&case, &options, 1.0, Budget::MayHalt)?;
    }

    // A tight `w` also checks the plans found in nodes taken from the open list while the
    // focal list is empty (a bypass once let them cost more than `w` × the bound). It may
    // spend the budget on weighted cases, where the bound rises a unit at a time.
    #[test]
    fn focal_search_stays_within_its_bound(case in case(), w in prop_oneof![Just(1.05), Just(1.5)]) {
        check(&case, &cbs_defaults().with_suboptimality(w), w, focal_budget(w))?;
    }

    // These cases have two or three agents: where focal search does not finish, the joint
    // search does, so the default options must solve every case or prove it unsolvable.
    #[test]
    fn default_focal_options_are_exact_on_three_agents(
        case in case(),
        w in prop_oneof![Just(1.05), Just(1.5)],
    ) {
        check(&case, &Options::default().with_suboptimality(w), w, Budget::Exact)?;
    }

    // The incumbent taken before the first expansion: CBS may only return it once its lower
    // bound proves it optimal (plain CBS, whose bound rises slowest, too), or within the bound.
    #[test]
    fn an_incumbent_from_the_start_keeps_the_search_optimal(case in case(), plain in any::<bool>()) {
        let base = if plain { Options::plain() } else { cbs_defaults() };
        let options = Options { incumbent_after: Some(0), ..base };
        check(&case, &options, 1.0, Budget::MayHalt)?;
    }

    #[test]
    fn an_incumbent_from_the_start_keeps_focal_search_within_its_bound(
        case in case(),
        w in prop_oneof![Just(1.05), Just(1.5)],
    ) {
        let options = Options { incumbent_after: Some(0), ..cbs_defaults() };
        check(&case, &options.with_suboptimality(w), w, focal_budget(w))?;
    }

    // The bound search called at every focal expansion (chunks of 1 state): its bound proves
    // the incumbent or widens the focal list, and a plan it finishes with is optimal. A tight
    // `w` makes the proof the bound search's more often.
    #[test]
    fn a_bound_search_beside_focal_search_keeps_it_within_its_bound(
        case in case(),
        w in prop_oneof![Just(1.05), Just(1.5)],
    ) {
        let options = Options {
            incumbent_after: Some(0),
            bound_search: Some(1),
            ..cbs_defaults()
        };
        check(&case, &options.with_suboptimality(w), w, focal_budget(w))?;
    }
}

proptest! {
    // Four agents: the first size where WDG weighs triples of agents (a search of three would
    // weigh itself). The brute force's joint states grow as cells⁴, so the grids stay small.
    #![proptest_config(ProptestConfig {
        cases: 300,
        rng_seed: proptest::test_runner::RngSeed::Fixed(6),
        ..ProptestConfig::default()
    })]

    // The joint search off, so that CBS with triples runs to the end (a merged group of four
    // would go to the joint search after 64 CT nodes), and independence detection off: after
    // it, a fleet this small is searched as its groups are, pairs only.
    #[test]
    fn four_agents_are_optimal_with_triples(
        case in case_of(3..=4, 2..=3, 4..=4).prop_map(with_open_ends)
    ) {
        let options = Options {
            independence: false,
            heuristic: HighLevelHeuristic::WdgTriples,
            ..cbs_defaults()
        };
        check(&case, &options, 1.0, Budget::MayHalt)?;
    }

    // Without independence detection the search over all four agents weighs the conflict
    // graph's components of three by a CBS of their own.
    #[test]
    fn four_agents_are_optimal_with_components(
        case in case_of(3..=4, 2..=3, 4..=4).prop_map(with_open_ends)
    ) {
        let options = Options { independence: false, ..cbs_defaults() };
        check(&case, &options, 1.0, Budget::MayHalt)?;
    }

    // Four agents are few enough for the joint search, in both modes: the default options must
    // solve every case or prove it unsolvable.
    #[test]
    fn default_options_are_exact_on_four_agents(
        case in case_of(3..=4, 2..=3, 4..=4).prop_map(with_open_ends),
        w in prop_oneof![Just(1.0), Just(1.5)],
    ) {
        check(&case, &default_options_at(w), w, Budget::Exact)?;
    }
}

proptest! {
    // The joint-state brute force is dearer on these maps (up to 25 cells, 3 agents).
    #![proptest_config(ProptestConfig {
        cases: 600,
        rng_seed: proptest::test_runner::RngSeed::Fixed(5),
        ..ProptestConfig::default()
    })]

    #[test]
    fn symmetry_reasoning_is_optimal_on_random_maps(case in case(), which in 0usize..6) {
        check(&case, &symmetry_options(which), 1.0, Budget::MayHalt)?;
    }

    #[test]
    fn symmetry_reasoning_is_optimal_on_rooms_and_corridors(case in shaped_case(), which in 0usize..6) {
        check(&case, &symmetry_options(which), 1.0, Budget::MayHalt)?;
    }

    #[test]
    fn symmetry_reasoning_is_optimal_in_rooms_behind_doors(case in door_case(), which in 0usize..6) {
        check(&case, &symmetry_options(which), 1.0, Budget::MayHalt)?;
    }

    // Agents starting inside a corridor (no corridor split applies there) can still exhaust
    // focal search's budget; it must then report a sound lower bound.
    #[test]
    fn focal_search_with_symmetry_stays_within_its_bound(case in shaped_case()) {
        check(
            &case,
            &cbs_defaults().with_suboptimality(1.5),
            1.5,
            Budget::MayHalt,
        )?;
    }
}

/// Two agents that must pass each other through one side pocket, and a third one apart (so that
/// WDG weighs the pair exactly): the root's bound is the optimum, so an incumbent asked for at
/// once ends the search before any expansion, and the returned plan, which `solve_hand_made`
/// checks against the brute force, is that incumbent.
#[test]
fn an_optimal_incumbent_ends_the_search_at_the_root() {
    let map = ".#..#.\n....#.";
    let agents = [((0, 1), (3, 1)), ((3, 1), (0, 1)), ((5, 0), (5, 1))];
    let options = Options {
        incumbent_after: Some(0),
        ..cbs_defaults()
    };
    let stats = solve_hand_made(map, &agents, &options);
    assert_eq!(stats.nodes_expanded, 0);
    let plain = solve_hand_made(map, &agents, &cbs_defaults());
    assert_eq!(plain.incumbent_soc, None, "finished before asking for one");
    assert!(plain.nodes_expanded > 0);
    assert!(stats.incumbent_soc.is_some(), "an incumbent was asked for");
}

/// A start and a goal as `(x, y)` pairs.
type Task = ((u32, u32), (u32, u32));

/// Solves `map` with `options`, checks the brute-force optimum and the validator, and returns
/// the plan's statistics.
fn solve_hand_made(map: &str, agents: &[Task], options: &Options) -> plan::Stats {
    let grid = Grid::from_ascii(map).unwrap();
    let agents = hand_made_agents(agents);
    let (width, height) = (grid.width(), grid.height());
    let costs: Vec<Option<u32>> = (0..height)
        .flat_map(|y| (0..width).map(move |x| Cell::new(x, y)))
        .map(|c| grid.id(c).and_then(|id| grid.cost(id)))
        .collect();
    let optimum = brute_force(width, height, &costs, &agents).unwrap();
    let instance = Instance::new(grid, agents).unwrap();
    let plan = plan::solve(&instance, options).unwrap();
    assert_eq!(plan.soc, optimum);
    assert_eq!(plan::validate(&instance, &plan.paths).unwrap().soc, optimum);
    plan.stats
}

/// Agents `a0`, `a1`, … with these starts and goals.
fn hand_made_agents(tasks: &[Task]) -> Vec<Agent> {
    tasks
        .iter()
        .enumerate()
        .map(|(i, &((sx, sy), (gx, gy)))| {
            Agent::new(format!("a{i}"), Cell::new(sx, sy), Cell::new(gx, gy))
        })
        .collect()
}

#[test]
fn rectangle_reasoning_fires_in_an_open_room() {
    // Both start on one anti-diagonal and head south-east; their cost-optimal paths cross
    // inside the 3 x 3 rectangle between (2, 2) and (4, 4) in many symmetric ways.
    let map = ".....\n.....\n.....\n.....\n.....";
    let agents = [((0, 2), (4, 3)), ((2, 0), (3, 4))];
    for options in [symmetry_options(0), symmetry_options(2), cbs_defaults()] {
        let stats = solve_hand_made(map, &agents, &options);
        assert!(stats.rectangle_splits > 0, "{options:?}: {stats:?}");
    }
    let plain = solve_hand_made(map, &agents, &Options::plain());
    assert_eq!(plain.rectangle_splits, 0);
}

#[test]
fn rectangles_start_at_the_doors_of_a_room() {
    // Each agent first runs along a corridor away from the room, then enters it through a door
    // (an MDD singleton) at t = 4 and crosses it heading south-east: their paths cross in many
    // symmetric ways, but neither is monotone from its start, so only a rectangle anchored at
    // the doors applies. With one far cell dearer the grid is no longer uniform, the doors no
    // longer anchor rectangles (see docs/planning.md).
    let room = "\
        @@@@@@@@@@@@@
        @@@@....@@@@@
        @@@@.@@@@@@@@
        @@@........@@
        @..........@@
        @.@........@@
        @.@........@@
        @.@........@@
        @@@........@@
        @@@.........@
        @@@........@@
        @@@@@@@@@.@@@
        @@@@@@@@@@@@@";
    let agents = [((1, 7), (11, 9)), ((7, 1), (9, 11))];
    let stats = solve_hand_made(room, &agents, &symmetry_options(2));
    assert!(stats.rectangle_splits > 0, "{stats:?}");
    assert!(stats.nodes_expanded <= 3, "{stats:?}");
    // The same room with one cell dearer (the second agent's start, which it never waits on):
    // no door anchors, and 200 CT nodes of vertex splits do not finish what three did.
    let weighted = room.replacen("@@@@....@@@@@", "@@@@...2@@@@@", 1);
    let grid = Grid::from_ascii(&weighted).unwrap();
    let instance = Instance::new(grid, hand_made_agents(&agents)).unwrap();
    let halt = Halt {
        deadline: None,
        max_expansions: Some(200),
    };
    let result = plan::solve(&instance, &symmetry_options(2).with_halt(halt));
    assert!(
        matches!(
            result,
            Err(PlanError::Halted {
                reason: HaltReason::Expansions,
                ..
            })
        ),
        "{result:?}"
    );
}

#[test]
fn rectangles_start_at_a_wall_the_agent_behind_cannot_cross() {
    // The first agent enters the room through a west-facing door at (4, 2), t = 4, and goes
    // south. The second starts at (1, 1), behind it both ways: without the wall along row 1 it
    // could pass east of the first one, and no rectangle would hold. With the wall it must come
    // down west of column 4 and cross that column at the very time the first is there.
    let room = "\
        ....@@@@@
        ....@@@@@
        .........
        .....@@@@
        .........
        .........";
    let agents = [((8, 2), (4, 5)), ((1, 1), (8, 4))];
    let stats = solve_hand_made(room, &agents, &symmetry_options(2));
    assert!(stats.rectangle_splits > 0, "{stats:?}");
    // Mirrored along the diagonal, the wall closes the west side instead.
    let transposed = transpose(room);
    let flipped: Vec<Task> = agents
        .iter()
        .map(|&((sx, sy), (gx, gy))| ((sy, sx), (gy, gx)))
        .collect();
    let stats = solve_hand_made(&transposed, &flipped, &symmetry_options(2));
    assert!(stats.rectangle_splits > 0, "{stats:?}");
}

#[test]
fn a_target_split_bars_every_later_crosser_of_the_goal() {
    // The first agent reaches its goal (3, 0) at t = 1; the other two then cross it along row 0,
    // at t = 2 and t = 3. Split at the first crossing, the child where the sitter arrives by
    // t = 2 keeps both crossers out of its goal, not only the one of the conflict.
    let map = ".......\n.......";
    let agents = [((3, 1), (3, 0)), ((0, 0), (6, 0)), ((1, 0), (5, 0))];
    let targets_only = Options {
        target_reasoning: true,
        ..Options::plain()
    };
    for options in [targets_only, cbs_defaults()] {
        let stats = solve_hand_made(map, &agents, &options);
        assert!(stats.target_barriers > 0, "{stats:?}");
    }
}

/// `map` with rows and columns swapped.
fn transpose(map: &str) -> String {
    let rows: Vec<Vec<char>> = map.lines().map(|l| l.trim().chars().collect()).collect();
    (0..rows[0].len())
        .map(|x| rows.iter().map(|r| r[x]).collect::<String>())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn corridor_reasoning_fires_in_a_corridor() {
    // Two agents cross a five-cell corridor in opposite directions: one must let the other
    // through, which plain CBS learns one vertex constraint at a time.
    let map = "..#####..\n.........\n..#####..";
    let agents = [((0, 0), (8, 2)), ((8, 0), (0, 2))];
    for options in [symmetry_options(1), symmetry_options(3), cbs_defaults()] {
        let stats = solve_hand_made(map, &agents, &options);
        assert!(stats.corridor_splits > 0, "{options:?}: {stats:?}");
    }
    let plain = solve_hand_made(map, &agents, &Options::plain());
    assert_eq!(plain.corridor_splits, 0);
}

/// One agent's goal lies in the dear corridor the other must leave through, with weights 1 and
/// 4 and priorities 2 and 1: CBS alone raises its bound by one cost unit per split and is still
/// open after 20 000 CT nodes; the merged pair goes to the joint search, which solves it.
#[test]
fn a_weighted_pair_cbs_cannot_finish_is_solved_jointly() {
    let costs = [1, 0, 0, 0, 1, 0, 4, 0, 1, 1, 4, 1]
        .map(|c| (c > 0).then_some(c))
        .to_vec();
    let agents = vec![
        Agent {
            priority: 2,
            ..Agent::new("a0", Cell::new(0, 0), Cell::new(2, 2))
        },
        Agent::new("a1", Cell::new(2, 1), Cell::new(1, 2)),
    ];
    assert_solved_jointly(4, 3, costs, agents, 1.0);
}

/// Solves the case within 2 000 CT nodes with [`default_options_at`] `w` and checks the plan
/// against the brute force, and that the joint search made it.
fn assert_solved_jointly(
    width: u32,
    height: u32,
    costs: Vec<Option<u32>>,
    agents: Vec<Agent>,
    w: f64,
) {
    let optimum = brute_force(width, height, &costs, &agents).unwrap();
    let instance = Instance::new(Grid::new(width, height, costs).unwrap(), agents).unwrap();
    let options = default_options_at(w).with_halt(Halt {
        deadline: None,
        max_expansions: Some(2_000),
    });
    let plan = plan::solve(&instance, &options).unwrap();
    assert_eq!(
        plan::validate(&instance, &plan.paths).unwrap().soc,
        plan.soc
    );
    assert!(
        plan.soc as f64 <= w * optimum as f64,
        "{} against {optimum}",
        plan.soc
    );
    assert!(plan.lower_bound <= optimum && plan.soc as f64 <= w * plan.lower_bound as f64);
    // Optimal mode must say so; its soc ≤ 1 × the optimum above makes it the optimum.
    assert!(plan.is_optimal || w > 1.0);
    assert!(plan.stats.groups_joint >= 1, "{:?}", plan.stats);
}

/// Two agents that must swap ends of a dead-end corridor: no plan exists, and CBS's tree is
/// infinite; the joint search proves it at once instead of running to the deadline.
#[test]
fn a_swap_in_a_dead_end_is_proved_infeasible() {
    let instance = Instance::new(
        Grid::from_ascii("#####\n.....\n#####").unwrap(),
        hand_made_agents(&[((0, 1), (4, 1)), ((4, 1), (0, 1))]),
    )
    .unwrap();
    let options = Options::default().with_halt(Halt {
        deadline: None,
        max_expansions: Some(10_000),
    });
    let found = plan::solve(&instance, &options);
    assert!(matches!(found, Err(PlanError::Infeasible)), "{found:?}");
}

/// The middle agent's goal lies in the corridor the two others cross in opposite directions,
/// with weights 1 to 5: focal search at `w = 1.5` raises its bound a cost unit at a time and
/// was still open after 2 000 CT nodes (bound 35, optimum 42; found by a soak of the property
/// tests above with seed 23). Three agents are few enough for the joint search.
#[test]
fn focal_search_hands_three_agents_it_cannot_finish_to_the_joint_search() {
    let costs = [1, 3, 0, 1, 2, 5, 1, 1]
        .map(|c| (c > 0).then_some(c))
        .to_vec();
    let agents = hand_made_agents(&[((0, 0), (3, 1)), ((1, 0), (2, 1)), ((3, 0), (1, 1))]);
    assert_solved_jointly(4, 2, costs, agents, 1.5);
}

/// Four agents on a 4 × 2 grid with weights 1 to 5 and priorities 1 to 3, crossing in pairs:
/// the fleet's CBS, after independence detection merged three of them, was still open after
/// 2 000 CT nodes (bound 80, plan 88, optimum 84; found by counting halts over 5 000 random
/// four-agent cases, 17 of the 4 954 solvable ones). Four agents are few enough for the joint
/// search.
#[test]
fn a_weighted_group_of_four_cbs_cannot_finish_is_solved_jointly() {
    let costs = [1, 5, 2, 5, 4, 5, 4, 1].map(Some).to_vec();
    let agents: Vec<Agent> = hand_made_agents(&[
        ((0, 0), (3, 1)),
        ((1, 0), (2, 1)),
        ((2, 0), (1, 1)),
        ((3, 0), (0, 1)),
    ])
    .into_iter()
    .zip([1, 3, 2, 1])
    .map(|(agent, priority)| Agent { priority, ..agent })
    .collect();
    assert_solved_jointly(4, 2, costs, agents, 1.0);
}

/// Four agents with uniform costs on a 4 × 3 grid with two walls: two come down the right-hand
/// column and go west along the bottom row while a third goes east along it, and the fourth's
/// goal, (1, 1), lies beside that row. Focal search at `w = 1.5` was still open after 2 000 CT
/// nodes (bound 26, LNS's plan at 60, optimum 28; found by the same count, 14 of 4 954 cases
/// at `w = 1.5`).
#[test]
fn focal_search_hands_four_agents_it_cannot_finish_to_the_joint_search() {
    let costs = [1, 0, 1, 1, 1, 1, 0, 1, 1, 1, 1, 1]
        .map(|c| (c > 0).then_some(c))
        .to_vec();
    let agents = hand_made_agents(&[
        ((0, 0), (3, 2)),
        ((2, 0), (1, 2)),
        ((3, 0), (0, 2)),
        ((0, 1), (1, 1)),
    ]);
    assert_solved_jointly(4, 3, costs, agents, 1.5);
}
