//! Hand-made cases for `plan::solve`: ASCII maps with known optimal costs, every technique switch,
//! focal bounds, the paper's 50-machine instance, and bad input.

use std::path::PathBuf;

use sitefleet::plan::{
    self, Agent, Cell, Grid, HaltReason, HighLevelHeuristic, InitialPaths, Instance, Options,
    PlanError, movingai,
};

fn c(x: u32, y: u32) -> Cell {
    Cell::new(x, y)
}

/// Focal search itself at `w`: the default options would hand a case of up to four agents
/// it does not finish within 64 CT nodes to the joint search.
fn focal_cbs(w: f64) -> Options {
    Options {
        joint_search: false,
        ..Options::default()
    }
    .with_suboptimality(w)
}

fn every_option() -> Vec<(&'static str, Options)> {
    let mut list = vec![("default", Options::default()), ("plain", Options::plain())];
    for (name, h) in [
        ("cg", HighLevelHeuristic::Cg),
        ("wdg", HighLevelHeuristic::Wdg),
        ("wdg-triples", HighLevelHeuristic::WdgTriples),
        ("wdg-components", HighLevelHeuristic::WdgComponents),
    ] {
        let mut o = Options::plain();
        o.heuristic = h;
        list.push((name, o));
    }
    let mut o = Options::plain();
    o.prioritize_conflicts = true;
    list.push(("prioritize", o));
    let mut o = Options::plain();
    o.bypass = true;
    list.push(("bypass", o));
    let mut o = Options::plain();
    o.target_reasoning = true;
    list.push(("target", o));
    let mut o = Options::plain();
    o.rectangle_reasoning = true;
    list.push(("rectangle", o));
    let mut o = Options::plain();
    o.corridor_reasoning = true;
    list.push(("corridor", o));
    let mut o = Options::plain();
    o.conflict_gains = true;
    list.push(("gains", o));
    let o = Options {
        initial_paths: InitialPaths::Bidirectional,
        ..Options::default()
    };
    list.push(("bidirectional", o));
    list
}

/// Solves with every option set and checks the optimal SOC and the validator.
/// A start and a goal as `(x, y)` pairs.
type Task = ((u32, u32), (u32, u32));

fn check(map: &str, agents: &[Task], expected_soc: u64) {
    let grid = Grid::from_ascii(map).unwrap();
    let agents = agents
        .iter()
        .enumerate()
        .map(|(i, &((sx, sy), (gx, gy)))| Agent::new(format!("a{i}"), c(sx, sy), c(gx, gy)))
        .collect();
    let instance = Instance::new(grid, agents).unwrap();
    for (name, options) in every_option() {
        let plan = plan::solve(&instance, &options).unwrap();
        assert_eq!(plan.soc, expected_soc, "{name}");
        assert!(plan.is_optimal && plan.lower_bound == plan.soc, "{name}");
        assert_eq!(
            plan::validate(&instance, &plan.paths).unwrap().soc,
            plan.soc,
            "{name}"
        );
    }
    let plan = plan::solve(&instance, &focal_cbs(1.3)).unwrap();
    assert!(plan.soc as f64 <= 1.3 * plan.lower_bound as f64 && plan.lower_bound <= expected_soc);
    plan::validate(&instance, &plan.paths).unwrap();
}

#[test]
fn two_agents_swap_through_a_pocket() {
    // A corridor with one side pocket: one agent must step aside.
    check("#.##\n....", &[((0, 1), (3, 1)), ((3, 1), (0, 1))], 3 + 5);
}

#[test]
fn an_agent_sitting_on_its_goal_must_make_way() {
    // b's goal is in the middle of a's corridor; b must let a pass, waiting once in its pocket.
    check("....\n#.##", &[((0, 0), (3, 0)), ((1, 1), (1, 0))], 3 + 2);
}

#[test]
fn agents_cross_an_open_room_without_waiting() {
    check(
        "....\n....\n....",
        &[((0, 0), (3, 2)), ((3, 0), (0, 2)), ((0, 2), (3, 0))],
        15,
    );
}

#[test]
fn weights_and_priorities_decide_who_waits() {
    // Both want the middle cell; the high-priority agent goes first, the other pays for waiting.
    let grid = Grid::from_ascii("#.#\n...\n#.#").unwrap();
    let mut urgent = Agent::new("urgent", c(0, 1), c(2, 1));
    urgent.priority = 3;
    let calm = Agent::new("calm", c(1, 0), c(1, 2));
    let instance = Instance::new(grid, vec![urgent, calm]).unwrap();
    for (name, options) in every_option() {
        let plan = plan::solve(&instance, &options).unwrap();
        // urgent: 2 steps × 3; calm: waits once then 2 steps (3 steps × 1).
        assert_eq!(plan.costs, [6, 3], "{name}");
        plan::validate(&instance, &plan.paths).unwrap();
    }
}

#[test]
fn the_papers_fifty_machines_are_solved_optimally() {
    let file =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/paper/map2-50-agents.json");
    let Ok(text) = std::fs::read_to_string(&file) else {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "{} is missing",
            file.display()
        );
        eprintln!("skipping: {} not found", file.display());
        return;
    };
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let (width, height) = (
        json["grid"]["width"].as_u64().unwrap() as u32,
        json["grid"]["height"].as_u64().unwrap() as u32,
    );
    // The paper's origin is the bottom-left cell; ours is the top-left.
    let cell = |v: &serde_json::Value| {
        c(
            v[0].as_u64().unwrap() as u32,
            height - 1 - v[1].as_u64().unwrap() as u32,
        )
    };
    let agents: Vec<Agent> = json["agents"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            Agent::new(
                a["name"].as_str().unwrap(),
                cell(&a["start"]),
                cell(&a["goal"]),
            )
        })
        .collect();
    let manhattan: u64 = agents
        .iter()
        .map(|a| u64::from(a.start.x.abs_diff(a.goal.x) + a.start.y.abs_diff(a.goal.y)))
        .sum();
    assert_eq!(manhattan, 178);
    let grid = Grid::new(width, height, vec![Some(1); (width * height) as usize]).unwrap();
    let instance = Instance::new(grid, agents).unwrap();
    let plan = plan::solve(&instance, &Options::default()).unwrap();
    assert!(plan.is_optimal);
    assert!((178..=192).contains(&plan.soc), "soc {}", plan.soc);
    assert_eq!(
        plan::validate(&instance, &plan.paths).unwrap().soc,
        plan.soc
    );
}

#[test]
fn bad_scenarios_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("m.map");
    std::fs::write(&map, "type octile\nheight 2\nwidth 3\nmap\n...\n.@.\n").unwrap();
    let scen = dir.path().join("s.scen");
    std::fs::write(
        &scen,
        "version 1\n0\tm.map\t3\t2\t0\t0\t2\t0\t2\n0\tm.map\t3\t2\t2\t0\t1\t1\t2\n",
    )
    .unwrap();
    let err = movingai::read_instance(&map, &scen, 3).unwrap_err();
    assert!(
        matches!(
            err,
            PlanError::TooFewAgents {
                wanted: 3,
                available: 2,
                ..
            }
        ),
        "{err}"
    );
    let err = movingai::read_instance(&map, &scen, 2).unwrap_err();
    assert!(
        matches!(
            err,
            PlanError::BadCell {
                agent: 1,
                what: "goal",
                problem: "blocked",
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("agent1"));
    let err = movingai::read_instance(&dir.path().join("missing.map"), &scen, 1).unwrap_err();
    assert!(matches!(err, PlanError::Io { .. }));
}

#[test]
fn an_agent_may_leave_its_goal_to_make_way() {
    // b's goal is the hub a must cross: b arrives, steps into the pocket and comes back. Target
    // reasoning once split "b arrives after t" as "b is not at its goal at t", which loses this
    // plan: optimal modes found 10 and focal search lost every node below its bound.
    let map = ".#.\n...\n#.#";
    check(map, &[((0, 0), (2, 1)), ((2, 0), (1, 1))], 8);
    let grid = Grid::from_ascii(map).unwrap();
    let agents = vec![
        Agent::new("a", c(0, 0), c(2, 1)),
        Agent::new("b", c(2, 0), c(1, 1)),
    ];
    let instance = Instance::new(grid, agents).unwrap();
    for w in [1.1, 1.5, 2.0] {
        let plan = plan::solve(&instance, &focal_cbs(w)).unwrap();
        assert!(plan.lower_bound <= 8 && plan.soc as f64 <= w * plan.lower_bound as f64);
        assert_eq!(
            plan::validate(&instance, &plan.paths).unwrap().soc,
            plan.soc
        );
    }
}

#[test]
fn a_search_past_its_memory_limit_halts_cleanly() {
    // The pocket swap needs a few CT nodes; a limit below one node's size stops the search at
    // once with a sound lower bound, and a generous one lets it finish.
    let grid = Grid::from_ascii("#.##\n....").unwrap();
    let agents = vec![
        Agent::new("a0", c(0, 1), c(3, 1)),
        Agent::new("a1", c(3, 1), c(0, 1)),
    ];
    let instance = Instance::new(grid, agents).unwrap();
    let tight = Options {
        memory_limit: 1,
        ..Options::plain()
    };
    match plan::solve(&instance, &tight) {
        Err(
            error @ PlanError::Halted {
                reason,
                lower_bound,
                ..
            },
        ) => {
            assert!(lower_bound <= 8);
            // The user is told it was memory, not time.
            assert_eq!(reason, HaltReason::Memory);
            assert!(error.to_string().contains("memory limit"), "{error}");
        }
        other => panic!("expected a halt, got {other:?}"),
    }
    let roomy = Options {
        memory_limit: 1 << 20,
        ..Options::plain()
    };
    assert_eq!(plan::solve(&instance, &roomy).unwrap().soc, 8);
}
