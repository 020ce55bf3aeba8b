//! The real-time planner: every answer is a valid plan for every machine when one exists,
//! held-back machines still reach their goals, the strategies differ, a CBS that halts still
//! leads to a full plan, and bad input is an error. All runs use the deterministic budgets (no
//! clock), except the command-line test, which asserts nothing about time.

use std::path::Path;

use proptest::prelude::*;
use proptest::strategy::Strategy as Strategy_;
use sitefleet::plan::realtime::{self, Method, Outcome, RealtimeOptions, Strategy};
use sitefleet::plan::{self, Agent, Cell, Grid, Halt, Instance, Options, PlanError, movingai};

/// Deterministic options that skip CBS, so the strategies, LaCAM and LNS do the work.
fn fallback_only(strategy: Option<Strategy>, iterations: u64) -> RealtimeOptions {
    RealtimeOptions {
        cbs_share: 0.0,
        strategy,
        ..RealtimeOptions::deterministic(0, iterations)
    }
}

/// Checks an answer against the independent validator and the outcome rules.
fn check(instance: &Instance, answer: &realtime::RealtimePlan) {
    assert!(answer.complete);
    let cost = plan::validate(instance, &answer.plan.paths).expect("valid plan");
    assert_eq!(cost.soc, answer.plan.soc);
    assert_eq!(answer.outcomes.len(), instance.n_agents());
    assert!(answer.plan.soc >= answer.plan.lower_bound);
    assert!(
        answer.plan.soc <= answer.first_soc,
        "LNS never makes the plan worse"
    );
    for (i, outcome) in answer.outcomes.iter().enumerate() {
        assert!(!outcome.reason.is_empty());
        if let Outcome::HeldBack { waits } = outcome.outcome {
            let path = &answer.plan.paths[i];
            assert!(
                path[..=waits]
                    .iter()
                    .all(|&c| c == instance.agents()[i].start)
            );
        }
    }
}

/// Width, height, cell costs (`None` blocked) and `(start, goal, priority)` per machine.
type Raw = (u32, u32, Vec<Option<u32>>, Vec<(u32, u32, u32)>);

fn grid_and_agents() -> impl Strategy_<Value = Raw> {
    (3u32..7, 3u32..7).prop_flat_map(|(w, h)| {
        let n = (w * h) as usize;
        (
            Just(w),
            Just(h),
            proptest::collection::vec(
                prop_oneof![1 => Just(None), 4 => (1u32..4).prop_map(Some)],
                n,
            ),
            proptest::collection::vec((0..n as u32, 0..n as u32, 1u32..3), 1..7),
        )
    })
}

fn build(w: u32, costs: Vec<Option<u32>>, picks: &[(u32, u32, u32)], h: u32) -> Option<Instance> {
    let grid = Grid::new(w, h, costs).ok()?;
    let agents = picks
        .iter()
        .enumerate()
        .map(|(i, &(s, g, p))| {
            let mut a = Agent::new(
                format!("m{i}"),
                Cell::new(s % w, s / w),
                Cell::new(g % w, g / w),
            );
            a.priority = p;
            a
        })
        .collect();
    Instance::new(grid, agents).ok()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// On random small weighted instances with priorities: whenever optimal CBS finds a plan,
    /// every strategy answers with a valid, complete plan no cheaper than the optimum; when the
    /// real-time planner proves infeasibility, CBS finds nothing either.
    #[test]
    fn every_answer_is_valid((w, h, costs, picks) in grid_and_agents()) {
        let Some(instance) = build(w, costs, &picks, h) else {
            return Ok(());
        };
        let optimum = plan::solve(&instance, &Options::default().with_halt(Halt {
            deadline: None,
            max_expansions: Some(2_000),
        }));
        for strategy in Strategy::ALL.map(Some).into_iter().chain([None]) {
            match realtime::solve(&instance, &fallback_only(strategy, 20)) {
                Ok(answer) => {
                    check(&instance, &answer);
                    if let Ok(best) = &optimum {
                        prop_assert!(answer.plan.soc >= best.soc);
                    }
                }
                Err(PlanError::Infeasible) => prop_assert!(optimum.is_err()),
                Err(e) => prop_assert!(false, "unexpected error {e}"),
            }
        }
    }
}

/// A machine's start and goal as `((x, y), (x, y))`.
type Trip = ((u32, u32), (u32, u32));

fn on_open_grid(agents: &[Trip]) -> Instance {
    let row = ".".repeat(8);
    let grid = Grid::from_ascii(&vec![row; 8].join("\n")).unwrap();
    let agents = agents
        .iter()
        .enumerate()
        .map(|(i, &(s, g))| Agent::new(format!("m{i}"), Cell::new(s.0, s.1), Cell::new(g.0, g.1)))
        .collect();
    Instance::new(grid, agents).unwrap()
}

/// A cross: four machines heading east along rows, two heading south through them.
fn crossing() -> Instance {
    on_open_grid(&[
        ((0, 2), (7, 2)),
        ((0, 3), (7, 3)),
        ((0, 4), (7, 4)),
        ((0, 5), (7, 5)),
        ((3, 0), (3, 7)),
        ((4, 0), (4, 7)),
    ])
}

#[test]
fn held_back_machines_are_still_planned_to_their_goals() {
    let instance = crossing();
    let answer =
        realtime::solve(&instance, &fallback_only(Some(Strategy::SameDirection), 0)).unwrap();
    check(&instance, &answer);
    assert_eq!(answer.method, Method::Prioritized(Strategy::SameDirection));
    let held: Vec<usize> = (0..6)
        .filter(|&i| matches!(answer.outcomes[i].outcome, Outcome::HeldBack { .. }))
        .collect();
    assert_eq!(held, vec![4, 5], "the two machines heading south wait");
    for &i in &held {
        assert_eq!(
            *answer.plan.paths[i].last().unwrap(),
            instance.agents()[i].goal
        );
        assert!(
            answer.outcomes[i].reason.contains("south"),
            "{}",
            answer.outcomes[i].reason
        );
    }
}

#[test]
fn the_strategies_hold_back_different_machines() {
    let instance = crossing();
    let held = |s| {
        let answer = realtime::solve(&instance, &fallback_only(Some(s), 0)).unwrap();
        check(&instance, &answer);
        answer
            .outcomes
            .iter()
            .map(|o| matches!(o.outcome, Outcome::HeldBack { .. }))
            .collect::<Vec<bool>>()
    };
    let sets: Vec<Vec<bool>> = Strategy::ALL.iter().map(|&s| held(s)).collect();
    // Same direction holds back the southbound pair; most conflicts holds back the machines
    // whose paths cross the most others; lower cost holds back none here (equal costs).
    assert_eq!(sets[1], vec![false, false, false, false, true, true]);
    assert!(sets[0].iter().any(|&h| h));
    assert_ne!(sets[0], sets[3]);
    assert!(
        sets[3].iter().all(|&h| !h),
        "all costs are 7, none above the median"
    );
    assert_ne!(sets[2], sets[3]);
}

#[test]
fn a_halted_cbs_still_gives_a_full_valid_plan() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/mapf_bench");
    if !dir.exists() {
        eprintln!("skipped: {} is missing", dir.display());
        return;
    }
    let instance = movingai::read_instance(
        &dir.join("random-32-32-20.map"),
        &dir.join("random-32-32-20-random-1.scen"),
        100,
    )
    .unwrap();
    // One CT node is not enough for 100 agents on this map.
    let options = RealtimeOptions::deterministic(1, 30);
    let answer = realtime::solve(&instance, &options).unwrap();
    assert_ne!(answer.method, Method::Cbs);
    check(&instance, &answer);
    // The halted CBS's work stays in the statistics: its root and the node it expanded.
    assert!(answer.plan.stats.nodes_generated >= 1);
    assert!(answer.plan.stats.initial_conflicts.total() > 0);
    let again = realtime::solve(&instance, &options).unwrap();
    assert_eq!(
        again.plan.paths, answer.plan.paths,
        "deterministic without a clock"
    );
}

#[test]
fn an_easy_instance_is_solved_optimally_by_cbs() {
    let instance = crossing();
    let answer = realtime::solve(&instance, &RealtimeOptions::deterministic(10_000, 0)).unwrap();
    check(&instance, &answer);
    assert_eq!(answer.method, Method::Cbs);
    assert!(answer.plan.is_optimal);
    assert_eq!(answer.held_back(), 0);
}

#[test]
fn a_swap_in_a_corridor_is_infeasible() {
    let grid = Grid::from_ascii("....").unwrap();
    let agents = vec![
        Agent::new("a", Cell::new(0, 0), Cell::new(3, 0)),
        Agent::new("b", Cell::new(3, 0), Cell::new(0, 0)),
    ];
    let instance = Instance::new(grid, agents).unwrap();
    for strategy in Strategy::ALL {
        assert!(matches!(
            realtime::solve(&instance, &fallback_only(Some(strategy), 5)),
            Err(PlanError::Infeasible)
        ));
    }
}

#[test]
fn strategy_names_round_trip_and_bad_names_are_errors() {
    for s in Strategy::ALL {
        assert_eq!(s.name().parse::<Strategy>().unwrap(), s);
    }
    let err = "fastest".parse::<Strategy>().unwrap_err();
    assert!(err.to_string().contains("fastest"));
}

#[test]
fn the_cli_reports_outcomes_and_rejects_a_bad_deadline() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/mapf_bench");
    if !dir.exists() {
        eprintln!("skipped: {} is missing", dir.display());
        return;
    }
    let args = |deadline: &str| {
        let mut cmd = assert_cmd::Command::cargo_bin("sitefleet").unwrap();
        cmd.arg("mapf")
            .arg("--map")
            .arg(dir.join("empty-32-32.map"))
            .arg("--scen")
            .arg(dir.join("empty-32-32-random-1.scen"))
            .args(["--agents", "20", "--json", "--deadline", deadline]);
        cmd
    };
    let out = args("2").output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["solved"], true);
    assert_eq!(json["outcomes"].as_array().unwrap().len(), 20);
    assert!(json["method"].is_string() || json["method"].is_object());
    let bad = args("-1").output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
}
