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

#[test]
fn optimal_mode_matches_every_known_optimal_soc() {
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
