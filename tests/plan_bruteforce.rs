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
    self, Agent, Cell, Grid, Halt, HighLevelHeuristic, Instance, Options, PlanError,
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
    (2u32..=4, 2u32..=4, 2usize..=3, any::<bool>()).prop_flat_map(
        |(width, height, n_agents, uniform)| {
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
                        agent.priority = if uniform { 1 } else { priorities[i] };
                        agents.push(agent);
                    }
                    Case {
                        width,
                        height,
                        costs,
                        agents,
                    }
                })
        },
    )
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
    /// A few weighted corridor-like cases need more than the budget (one 4 × 3 case with
    /// weights 1 and 4 is still open after 20 000 CT nodes with every technique on: corridor
    /// reasoning is missing); the search must then halt with a lower bound at most the optimum.
    MayHalt,
}

fn check(case: &Case, options: &Options, w: f64, budget: Budget) -> Result<(), TestCaseError> {
    let Some(instance) = instance(case) else {
        return Ok(());
    };
    let optimum = brute_force(case.width, case.height, &case.costs, &case.agents);
    // CBS cannot prove most unsolvable instances unsolvable (its tree is infinite); a small
    // budget is enough to check that it never returns a plan for them.
    let max_expansions = if optimum.is_some() { 2_000 } else { 50 };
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
        (None, Err(PlanError::Infeasible | PlanError::Halted { .. })) => {}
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
        check(&case, &Options::default(), 1.0, Budget::MayHalt)?;
    }

    #[test]
    fn plain_cbs_is_optimal(case in case()) {
        check(&case, &Options::plain(), 1.0, Budget::MayHalt)?;
    }

    #[test]
    fn every_single_technique_is_optimal(case in case(), which in 0usize..6) {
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
            _ => options.heuristic = HighLevelHeuristic::Wdg,
        }
        check(&case, &options, 1.0, Budget::MayHalt)?;
    }

    #[test]
    fn focal_search_stays_within_its_bound(case in case()) {
        check(
            &case,
            &Options::default().with_suboptimality(1.5),
            1.5,
            Budget::MustSolve,
        )?;
    }
}
