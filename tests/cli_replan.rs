//! `sitefleet import` → `plan` → `replan` through the binary on the shipped one-lane bridge
//! sample: a delay gives a plan that still solves the original problem, a breakdown on the
//! bridge stops exactly the machines it cuts off (named in replan.json and in the summary), and
//! bad events exit 2 naming the problem. The checks use the library's grid reader, instance and
//! validator, plus a breadth-first search of their own.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use serde_json::Value;
use sitefleet::plan::{self, Agent, Cell, Grid, Instance};
use sitefleet::site::{Fleet, load_grid_json};

fn sample(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("ifc_samples")
        .join(name)
}

fn sitefleet(args: &[&str]) -> std::process::Output {
    assert_cmd::Command::cargo_bin("sitefleet")
        .unwrap()
        .args(args)
        .output()
        .unwrap()
}

fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn read(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn cells(machine: &Value) -> Vec<Cell> {
    machine["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| Cell::new(c[0].as_u64().unwrap() as u32, c[1].as_u64().unwrap() as u32))
        .collect()
}

fn at(path: &[Cell], t: usize) -> Cell {
    path[t.min(path.len() - 1)]
}

/// Whether `goal` can be reached from `from` on `grid` with `closed` cells shut.
fn reachable(grid: &Grid, closed: &[Cell], from: Cell, goal: Cell) -> bool {
    let open = |c: Cell| !closed.contains(&c) && grid.id(c).and_then(|id| grid.cost(id)).is_some();
    if !open(from) || !open(goal) {
        return false;
    }
    let mut seen = vec![from];
    let mut queue = VecDeque::from([from]);
    while let Some(c) = queue.pop_front() {
        if c == goal {
            return true;
        }
        let (x, y) = (c.x as i64, c.y as i64);
        for (nx, ny) in [(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)] {
            if nx < 0 || ny < 0 {
                continue;
            }
            let n = Cell::new(nx as u32, ny as u32);
            if open(n) && !seen.contains(&n) {
                seen.push(n);
                queue.push_back(n);
            }
        }
    }
    false
}

#[test]
fn import_plan_replan_on_the_bridge_site() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let fleet_path = sample("bridge_site.fleet.toml");
    let fleet_arg = fleet_path.to_str().unwrap();
    ok(&sitefleet(&[
        "import",
        sample("bridge_site.ifc").to_str().unwrap(),
        "--out",
        out,
    ]));
    ok(&sitefleet(&[
        "plan",
        out,
        "--fleet",
        fleet_arg,
        "--deadline",
        "2",
    ]));

    let grid = load_grid_json(&dir.path().join("grid.json")).unwrap();
    let fleet = Fleet::load(&fleet_path).unwrap();
    let trips = fleet.resolve(&grid).unwrap();
    let instance = plan::site_instance(&grid, &fleet, &trips).unwrap();
    let planned = read(&dir.path().join("plan.json"));
    assert_eq!(planned["format"], "sitefleet-plan");
    assert_eq!(planned["version"], 1);
    let old: Vec<Vec<Cell>> = planned["machines"]
        .as_array()
        .unwrap()
        .iter()
        .map(cells)
        .collect();
    let cost = plan::validate(&instance, &old).unwrap();
    assert_eq!(planned["sum_of_costs"].as_u64(), Some(cost.soc));
    assert_eq!(planned["makespan"].as_u64(), Some(cost.makespan as u64));
    let names: Vec<String> = instance.agents().iter().map(|a| a.name.clone()).collect();

    // A delay: the delayed machine waits in place, and every machine still reaches its goal.
    let delayed = (0..old.len()).find(|&i| old[i].len() > 4).unwrap();
    let event = format!("delay:{}:2:3", names[delayed]);
    ok(&sitefleet(&["replan", out, "--event", &event]));
    let replanned = read(&dir.path().join("replan.json"));
    assert_eq!(replanned["event"]["kind"], "delay");
    let new: Vec<Vec<Cell>> = replanned["machines"]
        .as_array()
        .unwrap()
        .iter()
        .map(cells)
        .collect();
    for (o, n) in old.iter().zip(&new) {
        assert_eq!(n[..2.min(n.len())], o[..2.min(o.len())], "the past is kept");
    }
    match replanned["outcome"]["kind"].as_str().unwrap() {
        "replanned" | "hold_and_resume" => {
            let cost = plan::validate(&instance, &new).unwrap();
            assert_eq!(replanned["sum_of_costs"].as_u64(), Some(cost.soc));
            assert!(new[delayed][2..=5].iter().all(|&c| c == old[delayed][2]));
        }
        "midway" => assert_eq!(replanned["outcome"]["midway"]["machine"], names[delayed]),
        other => panic!("a delay gave outcome {other}"),
    }

    // A breakdown: the first machine and time at which a breakdown cuts another machine off.
    let n = old.len();
    let finished = |t: usize| -> Vec<Cell> {
        (0..n)
            .filter(|&j| old[j].len() <= t + 1)
            .map(|j| at(&old[j], t))
            .collect()
    };
    let cut = |m: usize, t: usize| -> Vec<usize> {
        let mut closed = finished(t);
        closed.push(old[m][t]);
        (0..n)
            .filter(|&j| j != m && old[j].len() > t + 1)
            .filter(|&j| {
                !reachable(
                    instance.grid(),
                    &closed,
                    old[j][t],
                    instance.agents()[j].goal,
                )
            })
            .collect()
    };
    let (m, t, direct) = (1..cost.makespan)
        .flat_map(|t| (0..n).map(move |m| (m, t)))
        .filter(|&(m, t)| old[m].len() > t + 1)
        .map(|(m, t)| (m, t, cut(m, t)))
        .find(|(_, _, direct)| !direct.is_empty())
        .expect("the one-lane bridge: a machine on it cuts off the machines behind it");
    let event = format!("breakdown:{}:{t}", names[m]);
    let summary = ok(&sitefleet(&["replan", out, "--event", &event]));
    let replanned = read(&dir.path().join("replan.json"));
    let outcome = &replanned["outcome"];
    assert_eq!(outcome["kind"], "wait_for_human", "{outcome}");
    assert_eq!(outcome["broken_down"], names[m]);
    let waiting: Vec<usize> = outcome["waiting_for_human"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| names.iter().position(|n| n == v.as_str().unwrap()).unwrap())
        .collect();
    for j in &direct {
        assert!(
            waiting.contains(j),
            "{} is cut off but not stopped",
            names[*j]
        );
        assert!(summary.contains(&names[*j]), "{summary}");
    }
    assert!(summary.contains("wait for a human"), "{summary}");
    let machines = replanned["machines"].as_array().unwrap();
    let new: Vec<Vec<Cell>> = machines.iter().map(cells).collect();
    assert_eq!(machines[m]["status"], "broken_down");
    assert_eq!(new[m], old[m][..=t]);
    // The stopped machines end where they were at T, and every one of them is truly cut off
    // once the broken machine, the finished ones and the other stopped ones stand still.
    let mut closed = finished(t);
    closed.push(old[m][t]);
    closed.extend(waiting.iter().map(|&j| old[j][t]));
    for &j in &waiting {
        assert_eq!(machines[j]["status"], "waiting_for_human");
        assert_eq!(new[j], old[j][..=t]);
        let others: Vec<Cell> = closed.iter().copied().filter(|&c| c != old[j][t]).collect();
        assert!(!reachable(
            instance.grid(),
            &others,
            old[j][t],
            instance.agents()[j].goal
        ));
    }
    // The machines still moving: an independent instance from their cells at T, on the grid
    // with the stopped cells shut, accepts their paths after T.
    let moving: Vec<usize> = (0..n)
        .filter(|&j| j != m && !waiting.contains(&j) && old[j].len() > t + 1)
        .collect();
    if !moving.is_empty() {
        let g = instance.grid();
        let costs = (0..g.height())
            .flat_map(|y| (0..g.width()).map(move |x| Cell::new(x, y)))
            .map(|c| {
                if closed.contains(&c) {
                    None
                } else {
                    g.id(c).and_then(|id| g.cost(id))
                }
            })
            .collect();
        let shut = Grid::new(g.width(), g.height(), costs).unwrap();
        let agents = moving
            .iter()
            .map(|&j| Agent {
                start: old[j][t],
                ..instance.agents()[j].clone()
            })
            .collect();
        let rest = Instance::new(shut, agents).unwrap();
        let after: Vec<Vec<Cell>> = moving.iter().map(|&j| new[j][t..].to_vec()).collect();
        plan::validate(&rest, &after).unwrap();
        for &j in &moving {
            assert_eq!(new[j][..t], old[j][..t]);
        }
    }

    // Bad events exit 2 and say what is wrong.
    for (event, expected) in [
        ("delay:NOPE:2:3", "unknown machine \"NOPE\""),
        ("delay:DT-01:999:3", "not before the plan's makespan"),
        ("block:999,1:2", "outside the"),
        ("explode:DT-01:2", "unknown event kind"),
    ] {
        let out = sitefleet(&["replan", out, "--event", event]);
        assert_eq!(out.status.code(), Some(2), "{event}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(expected), "{event}: {stderr}");
    }
}

#[test]
fn a_replan_chains_on_its_own_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let fleet_path = sample("bridge_site.fleet.toml");
    ok(&sitefleet(&[
        "import",
        sample("bridge_site.ifc").to_str().unwrap(),
        "--out",
        out,
    ]));
    ok(&sitefleet(&[
        "plan",
        out,
        "--fleet",
        fleet_path.to_str().unwrap(),
        "--deadline",
        "2",
    ]));
    let grid = load_grid_json(&dir.path().join("grid.json")).unwrap();
    let fleet = Fleet::load(&fleet_path).unwrap();
    let trips = fleet.resolve(&grid).unwrap();
    let instance = plan::site_instance(&grid, &fleet, &trips).unwrap();
    let names: Vec<String> = instance.agents().iter().map(|a| a.name.clone()).collect();
    let paths_of = |doc: &Value| -> Vec<Vec<Cell>> {
        doc["machines"]
            .as_array()
            .unwrap()
            .iter()
            .map(cells)
            .collect()
    };
    let old = paths_of(&read(&dir.path().join("plan.json")));

    // First event: the machine with the longest way breaks down at t = 1.
    let broken = (0..old.len()).max_by_key(|&i| old[i].len()).unwrap();
    let first = format!("breakdown:{}:1", names[broken]);
    ok(&sitefleet(&["replan", out, "--event", &first]));
    let replan1 = dir.path().join("replan.json");
    let after_first = paths_of(&read(&replan1));

    // Second event, on replan.json: a machine still moving at t = 2 is delayed by 2 steps.
    let t2 = 2;
    let Some(delayed) = (0..old.len()).find(|&i| i != broken && after_first[i].len() > t2 + 1)
    else {
        panic!("no machine is still moving at t = {t2} after the breakdown");
    };
    let second = format!("delay:{}:{t2}:2", names[delayed]);
    let replan1_arg = replan1.to_str().unwrap();
    let replan2 = dir.path().join("replan2.json");
    ok(&sitefleet(&[
        "replan",
        out,
        "--plan",
        replan1_arg,
        "--out",
        replan2.to_str().unwrap(),
        "--event",
        &second,
    ]));
    let doc = read(&replan2);
    assert_eq!(doc["event"]["kind"], "delay");
    assert_eq!(
        doc["event"]["after"]["kind"], "breakdown",
        "the chain is kept"
    );
    let machines = doc["machines"].as_array().unwrap();
    assert_eq!(machines[broken]["status"], "broken_down");
    let new = paths_of(&doc);
    assert_eq!(
        new[broken], after_first[broken],
        "the broken machine stays put"
    );
    for (a, b) in after_first.iter().zip(&new) {
        assert_eq!(at(a, t2), at(b, t2), "the past is kept");
        assert_eq!(a[..t2.min(a.len())], b[..t2.min(b.len())]);
    }
    // Every machine ends where the chain says: stopped ones where they stopped, the machine
    // sent midway at its midway cell, every other one at its goal; and the plan is valid.
    let midway = doc["outcome"]["midway"]["machine"].as_str();
    let agents = instance
        .agents()
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let stopped = matches!(
                machines[i]["status"].as_str(),
                Some("broken_down" | "waiting_for_human")
            );
            if stopped || midway == Some(a.name.as_str()) {
                Agent {
                    goal: *new[i].last().unwrap(),
                    ..a.clone()
                }
            } else {
                a.clone()
            }
        })
        .collect();
    let chained = Instance::new(instance.grid().clone(), agents).unwrap();
    let cost = plan::validate(&chained, &new).unwrap();
    for (i, machine) in machines.iter().enumerate() {
        // A stopped machine's trailing waits are its cost (it never arrives); elsewhere the
        // costs agree with the validator's.
        if new[i].last() == Some(&instance.agents()[i].goal) {
            assert_eq!(
                machine["cost"].as_u64(),
                Some(cost.per_agent[i]),
                "{}",
                names[i]
            );
        }
    }

    // The input is never overwritten, and a chained event may not go back in time.
    let same = sitefleet(&[
        "replan",
        out,
        "--plan",
        replan1_arg,
        "--out",
        replan1_arg,
        "--event",
        &second,
    ]);
    assert_eq!(same.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&same.stderr).contains("never overwritten"));
    let earlier = sitefleet(&[
        "replan",
        out,
        "--plan",
        replan2.to_str().unwrap(),
        "--out",
        dir.path().join("replan3.json").to_str().unwrap(),
        "--event",
        &format!("delay:{}:1:2", names[delayed]),
    ]);
    assert_eq!(earlier.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&earlier.stderr).contains("comes before"));
}
