//! Optimality against `../shared/mapf_bench/optimal_soc.tsv`: 39 MovingAI instances whose optimal
//! sum of costs two independent optimal solvers agree on. Every plan must also pass `validate`.

use std::path::PathBuf;

use sitefleet::plan::{self, Options, movingai};

fn bench_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/mapf_bench");
    if dir.join("optimal_soc.tsv").is_file() {
        return Some(dir);
    }
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "{} is missing; CI needs the shared benchmark",
        dir.display()
    );
    eprintln!("skipping: {} not found", dir.display());
    None
}

/// All 39, in about 90 s in the dev profile (70 s in release); most of it goes to
/// room-64-64-8 random-1 K=50 and random-32-32-20 random-1 K=50.
#[test]
fn optimal_mode_matches_every_known_optimal_soc() {
    check();
}

fn check() {
    let Some(dir) = bench_dir() else { return };
    let table = std::fs::read_to_string(dir.join("optimal_soc.tsv")).unwrap();
    let filter = std::env::var("MAPF_FILTER").unwrap_or_default();
    let mut checked = 0;
    for line in table.lines().skip(1) {
        let fields: Vec<&str> = line.split('\t').collect();
        let [map, scen, k, soc] = fields[..] else {
            panic!("bad line {line:?}")
        };
        if !line.contains(filter.as_str()) {
            continue;
        }
        let (k, expected): (usize, u64) = (k.parse().unwrap(), soc.parse().unwrap());
        let instance = movingai::read_instance(
            &dir.join(format!("{map}.map")),
            &dir.join(format!("{map}-{scen}.scen")),
            k,
        )
        .unwrap();
        let started = std::time::Instant::now();
        let plan = plan::solve(&instance, &Options::default()).unwrap();
        eprintln!(
            "{map} {scen} k={k}: soc {} (expected {expected}) in {:.2} s, {} CT nodes",
            plan.soc,
            started.elapsed().as_secs_f64(),
            plan.stats.nodes_expanded
        );
        assert_eq!(plan.soc, expected, "{map} {scen} k={k}");
        assert!(plan.is_optimal);
        let cost = plan::validate(&instance, &plan.paths).unwrap();
        assert_eq!(cost.soc, plan.soc, "{map} {scen} k={k}: recomputed cost");
        checked += 1;
    }
    assert!(checked > 0, "no instance matched MAPF_FILTER={filter:?}");
}

/// Focal search at w = 1.2 with and without the LNS polish on the instances of up to 20 agents:
/// both plans valid and within the bound, the polished one never dearer and never below the known
/// optimum, and cheaper in total (focal search alone spends its slack: +2.8 % on average on the
/// benchmark's instances of up to 50 agents, against +0.03 % polished).
#[test]
fn lns_polish_makes_focal_plans_cheaper_within_the_bound() {
    let Some(dir) = bench_dir() else { return };
    let table = std::fs::read_to_string(dir.join("optimal_soc.tsv")).unwrap();
    let (mut raw_total, mut polished_total) = (0, 0);
    for line in table.lines().skip(1) {
        let fields: Vec<&str> = line.split('\t').collect();
        let [map, scen, k, soc] = fields[..] else {
            panic!("bad line {line:?}")
        };
        let (k, optimum): (usize, u64) = (k.parse().unwrap(), soc.parse().unwrap());
        if k > 20 {
            continue;
        }
        let instance = movingai::read_instance(
            &dir.join(format!("{map}.map")),
            &dir.join(format!("{map}-{scen}.scen")),
            k,
        )
        .unwrap();
        let polished_options = Options::default().with_suboptimality(1.2);
        let raw_options = Options {
            polish_iterations: 0,
            ..polished_options.clone()
        };
        let raw = plan::solve(&instance, &raw_options).unwrap();
        let polished = plan::solve(&instance, &polished_options).unwrap();
        for plan in [&raw, &polished] {
            assert_eq!(
                plan::validate(&instance, &plan.paths).unwrap().soc,
                plan.soc
            );
            assert!(plan.soc as f64 <= 1.2 * plan.lower_bound as f64);
            assert!(plan.lower_bound <= optimum && plan.soc >= optimum);
        }
        assert!(polished.soc <= raw.soc, "{map} {scen} k={k}");
        raw_total += raw.soc;
        polished_total += polished.soc;
    }
    assert!(
        polished_total < raw_total,
        "polish gained nothing: {polished_total} vs {raw_total}"
    );
}
