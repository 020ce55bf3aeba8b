//! `sitefleet mapf` and `sitefleet validate` through the binary, on a MovingAI instance with a
//! known optimal sum of costs (`shared/mapf_bench/optimal_soc.tsv`: empty-32-32 random-1, k = 10,
//! SOC 238).

mod support;

use std::path::Path;
use std::process::Output;

/// `sitefleet mapf` on `map` and its random-1 scenario in `bench`, with `args`.
fn mapf(bench: &Path, map: &str, args: &[&str]) -> Output {
    assert_cmd::Command::cargo_bin("sitefleet")
        .unwrap()
        .arg("mapf")
        .arg("--map")
        .arg(bench.join(format!("{map}.map")))
        .arg("--scen")
        .arg(bench.join(format!("{map}-random-1.scen")))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn mapf_writes_optimal_paths_that_validate_accepts_and_validate_rejects_a_mismatch() {
    let Some(shared) = support::require_shared("cli_mapf") else {
        return;
    };
    let bench = shared.join("mapf_bench");
    let (map, scen) = (
        bench.join("empty-32-32.map"),
        bench.join("empty-32-32-random-1.scen"),
    );
    let dir = tempfile::tempdir().unwrap();
    let paths = dir.path().join("paths.txt");
    // `sitefleet <command> --map M --scen S --agents K --paths P [extra…]`.
    let run = |command: &str, agents: &str, extra: &[&str]| {
        assert_cmd::Command::cargo_bin("sitefleet")
            .unwrap()
            .arg(command)
            .arg("--map")
            .arg(&map)
            .arg("--scen")
            .arg(&scen)
            .args(["--agents", agents, "--paths"])
            .arg(&paths)
            .args(extra)
            .output()
            .unwrap()
    };

    let planned = run("mapf", "10", &["--json"]);
    assert!(
        planned.status.success(),
        "{}",
        String::from_utf8_lossy(&planned.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&planned.stdout).unwrap();
    assert_eq!(json["solved"], true);
    assert_eq!(json["soc"], 238);
    assert_eq!(std::fs::read_to_string(&paths).unwrap().lines().count(), 10);

    let checked = run("validate", "10", &[]);
    assert!(
        checked.status.success(),
        "{}",
        String::from_utf8_lossy(&checked.stderr)
    );
    assert!(String::from_utf8_lossy(&checked.stdout).contains("soc 238"));

    let wrong_k = run("validate", "11", &[]);
    assert_eq!(wrong_k.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&wrong_k.stderr).contains("expected 11 paths"));
}

#[test]
fn a_time_limit_too_large_for_a_deadline_exits_2_without_a_panic() {
    let Some(shared) = support::require_shared("cli_mapf") else {
        return;
    };
    let bench = shared.join("mapf_bench");
    let out = mapf(
        &bench,
        "empty-32-32",
        &["--agents", "2", "--time-limit", "1e300"],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--time-limit must be a positive number of seconds, at most"));
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn a_halted_mapf_run_reports_its_bound_and_what_the_search_did() {
    let Some(shared) = support::require_shared("cli_mapf") else {
        return;
    };
    let bench = shared.join("mapf_bench");
    // 200 agents in the maze: far beyond any optimal solver in a second.
    let args = ["--agents", "200", "--time-limit", "1", "--json"];
    let halted = mapf(&bench, "maze-32-32-2", &args);
    assert_eq!(halted.status.code(), Some(1));
    let json: serde_json::Value = serde_json::from_slice(&halted.stdout).unwrap();
    assert_eq!(json["solved"], false);
    assert_eq!(json["halted_by"], "deadline", "{json}");
    assert!(json["lower_bound"].as_u64().unwrap() > 0);
    let stderr = String::from_utf8_lossy(&halted.stderr);
    assert!(stderr.contains("within 1 s"), "{stderr}");
    assert!(
        stderr.contains("`--deadline 1` instead of `--time-limit`"),
        "no way to a plan named: {stderr}"
    );
    let stats = &json["stats"];
    assert!(stats["nodes_generated"].as_u64().unwrap() >= 1, "{json}");
    assert!(stats["low_level_calls"].as_u64().unwrap() >= 200, "{json}");
}
