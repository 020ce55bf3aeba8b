//! `sitefleet bench realtime` runs the real-time planner on the 60 MovingAI instances of the
//! shared benchmark (6 maps × random-1, random-2 × K = 10, 20, 50, 100, 200) with one deadline
//! each, and prints one row per instance: answered, valid, wall time, sum of costs, the known
//! optimum (`optimal_soc.tsv`) and the gap to it, the method and the held-back machines. Every
//! answer is checked with `plan::validate` outside the timed part.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::cli::Failure;
use crate::plan::realtime::{self, Method, RealtimeOptions, Strategy};
use crate::plan::{self, movingai};

/// Arguments of `sitefleet bench realtime`.
#[derive(Debug, clap::Args)]
pub struct RealtimeArgs {
    /// The folder with the `.map` and `.scen` files and `optimal_soc.tsv`.
    #[arg(long, default_value = "../shared/mapf_bench")]
    pub dir: PathBuf,
    /// The deadline per instance, in seconds.
    #[arg(long, value_name = "SEC", default_value_t = 5.0)]
    pub deadline: f64,
    /// Only this strategy (most-conflicts, same-direction, independent-regions,
    /// lower-cost-first); all four when absent.
    #[arg(long)]
    pub strategy: Option<Strategy>,
    /// Skip optimal CBS and start from the strategies.
    #[arg(long)]
    pub no_cbs: bool,
    /// Only maps whose name contains this.
    #[arg(long)]
    pub only: Option<String>,
    /// Instead of the 60 instances: 1,000 machines on den520d (random-1) and on a 500 × 500
    /// open grid with random cell weights 1, 5 and 9 and random starts and goals (seeded).
    #[arg(long)]
    pub large: bool,
    /// Agent counts to run (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "10,20,50,100,200")]
    pub k: Vec<usize>,
}

const MAPS: [&str; 6] = [
    "empty-32-32",
    "random-32-32-20",
    "maze-32-32-2",
    "room-64-64-8",
    "warehouse-10-20-10-2-1",
    "den520d",
];

/// `(map, scenario, k)` → optimal sum of costs, from `optimal_soc.tsv` (absent file: empty).
fn known_optima(dir: &Path) -> HashMap<(String, String, usize), u64> {
    let Ok(text) = std::fs::read_to_string(dir.join("optimal_soc.tsv")) else {
        return HashMap::new();
    };
    let mut optima = HashMap::new();
    for line in text.lines() {
        let fields: Vec<&str> = line.split('\t').collect();
        // A header or comment line has no numeric k.
        let [map, scen, k, soc, ..] = fields[..] else {
            continue;
        };
        let (Ok(k), Ok(soc)) = (k.trim().parse::<usize>(), soc.trim().parse::<u64>()) else {
            continue;
        };
        let scen = scen.trim().trim_end_matches(".scen");
        let scen = scen.strip_prefix(&format!("{map}-")).unwrap_or(scen);
        optima.insert((map.trim().to_string(), scen.to_string(), k), soc);
    }
    optima
}

/// Runs `sitefleet bench realtime`.
pub fn run(args: &RealtimeArgs) -> Result<(), Failure> {
    let deadline = crate::cli::seconds("--deadline", args.deadline)?;
    let mut options = RealtimeOptions::default().with_deadline(deadline);
    options.strategy = args.strategy;
    if args.no_cbs {
        options.cbs_share = 0.0;
    }
    if args.large {
        return large(args, &options);
    }
    let optima = known_optima(&args.dir);
    println!(
        "{:<24} {:<9} {:>4} {:>6} {:>5} {:>7} {:>7} {:>8} {:>8} {:>6} {:<20} {:>4} {:>6}",
        "map",
        "scen",
        "k",
        "solved",
        "valid",
        "wall_s",
        "first_s",
        "soc",
        "opt",
        "gap%",
        "method",
        "held",
        "iters"
    );
    let (mut total, mut answered, mut valid) = (0, 0, 0);
    let mut worst = 0.0f64;
    let mut gaps = Vec::new();
    for map in MAPS
        .iter()
        .filter(|m| args.only.as_ref().is_none_or(|o| m.contains(o.as_str())))
    {
        for scen in ["random-1", "random-2"] {
            for &k in &args.k {
                let instance = movingai::read_instance(
                    &args.dir.join(format!("{map}.map")),
                    &args.dir.join(format!("{map}-{scen}.scen")),
                    k,
                )
                .map_err(Failure::bad_input)?;
                total += 1;
                let started = Instant::now();
                let result = realtime::solve(&instance, &options);
                let wall = started.elapsed().as_secs_f64();
                worst = worst.max(wall);
                let answer = match result {
                    Ok(answer) => answer,
                    Err(e) => {
                        println!("{map:<24} {scen:<9} {k:>4} {:>6} {e}", "no");
                        continue;
                    }
                };
                answered += 1;
                let checked = answer
                    .complete
                    .then(|| plan::validate(&instance, &answer.plan.paths));
                let ok = matches!(&checked, Some(Ok(cost)) if cost.soc == answer.plan.soc);
                valid += usize::from(ok);
                let optimum = optima.get(&(map.to_string(), scen.to_string(), k)).copied();
                let gap = optimum.map(|o| 100.0 * (answer.plan.soc as f64 - o as f64) / o as f64);
                if let (true, Some(g)) = (ok, gap) {
                    gaps.push(g);
                }
                let method = method_name(answer.method);
                println!(
                    "{map:<24} {scen:<9} {k:>4} {:>6} {:>5} {wall:>7.3} {:>7.3} {:>8} {:>8} {:>6} {method:<20} {:>4} {:>6}",
                    if answer.complete { "yes" } else { "part" },
                    if ok { "yes" } else { "NO" },
                    answer.first_solution_s,
                    answer.plan.soc,
                    optimum.map_or("-".to_string(), |o| o.to_string()),
                    gap.map_or("-".to_string(), |g| format!("{g:.2}")),
                    answer.held_back(),
                    answer.iterations,
                );
                if let Some(Err(e)) = checked {
                    eprintln!("{map} {scen} k={k}: invalid plan: {e}");
                }
            }
        }
    }
    let mean_gap = if gaps.is_empty() {
        0.0
    } else {
        gaps.iter().sum::<f64>() / gaps.len() as f64
    };
    println!(
        "answered {answered} of {total}, valid {valid}, worst wall time {worst:.3} s (deadline {} s), \
         mean gap to the known optimum {mean_gap:.2} % over {} instances",
        args.deadline,
        gaps.len()
    );
    Ok(())
}

/// The 1,000-machine runs: den520d and a 500 × 500 weighted open grid.
fn large(args: &RealtimeArgs, options: &RealtimeOptions) -> Result<(), Failure> {
    let den = movingai::read_instance(
        &args.dir.join("den520d.map"),
        &args.dir.join("den520d-random-1.scen"),
        1000,
    )
    .map_err(Failure::bad_input)?;
    let open = weighted_open_grid(500, 1000).map_err(Failure::internal)?;
    println!(
        "{:<28} {:>5} {:>6} {:>5} {:>7} {:>7} {:>9} {:>9} {:>9} {:<20} {:>4} {:>6}",
        "instance",
        "k",
        "solved",
        "valid",
        "wall_s",
        "first_s",
        "first_soc",
        "soc",
        "lb",
        "method",
        "held",
        "iters"
    );
    for (name, instance) in [
        ("den520d random-1", den),
        ("open 500x500 weights 1/5/9", open),
    ] {
        let started = Instant::now();
        let answer = realtime::solve(&instance, options).map_err(Failure::internal)?;
        let wall = started.elapsed().as_secs_f64();
        let ok = answer.complete
            && plan::validate(&instance, &answer.plan.paths)
                .is_ok_and(|c| c.soc == answer.plan.soc);
        println!(
            "{name:<28} {:>5} {:>6} {:>5} {wall:>7.3} {:>7.3} {:>9} {:>9} {:>9} {:<20} {:>4} {:>6}",
            instance.n_agents(),
            if answer.complete { "yes" } else { "part" },
            if ok { "yes" } else { "NO" },
            answer.first_solution_s,
            answer.first_soc,
            answer.plan.soc,
            answer.plan.lower_bound,
            method_name(answer.method),
            answer.held_back(),
            answer.iterations,
        );
    }
    Ok(())
}

fn method_name(method: Method) -> String {
    match method {
        Method::Cbs => "cbs".to_string(),
        Method::Prioritized(s) => format!("pp:{s}"),
        Method::Lacam => "lacam".to_string(),
    }
}

/// A `side × side` grid without obstacles whose cells cost 1 (70 %), 5 (20 %) or 9 (10 %), with
/// `n` machines on distinct random starts and goals; a fixed seed, so every run plans the same.
fn weighted_open_grid(side: u32, n: usize) -> Result<plan::Instance, plan::PlanError> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let cells = side as usize * side as usize;
    let costs = (0..cells)
        .map(|_| match next() % 10 {
            0 => Some(9),
            1 | 2 => Some(5),
            _ => Some(1),
        })
        .collect();
    let grid = plan::Grid::new(side, side, costs)?;
    let mut used_start = std::collections::HashSet::new();
    let mut used_goal = std::collections::HashSet::new();
    let mut agents = Vec::with_capacity(n);
    while agents.len() < n {
        let s = (next() % cells as u64) as u32;
        let g = (next() % cells as u64) as u32;
        if used_start.insert(s) {
            if !used_goal.insert(g) {
                used_start.remove(&s);
                continue;
            }
            agents.push(plan::Agent::new(
                format!("m{}", agents.len()),
                plan::Cell::new(s % side, s / side),
                plan::Cell::new(g % side, g / side),
            ));
        }
    }
    plan::Instance::new(grid, agents)
}
