//! `sitefleet bench replan`: how fast an emergency is answered (issue 5's target: every replan
//! within 0.5 s).
//!
//! On the 50-machine open site and the paper-like samples (corridor, bridge, pit mine, each with
//! its fleet file) it plans the fleet, then delays each machine in turn — at time step `--at`
//! (or one step before its arrival, if sooner) by 3, 4 or 5 steps (machine index mod 3) — and
//! replans with [`crate::plan::replan`]. Every repaired plan's suffix is checked with
//! `plan::validate` while it is timed. One row per sample: the distribution of replan times
//! (min / median / p95 / max), how many took over 0.5 s, and how the fleet went on.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};

use crate::cli::Failure;
use crate::ifc::Model;
use crate::plan::replan::{self, Event, Outcome};
use crate::plan::{self, validate};
use crate::site::{Fleet, ImportOptions, Rules, SiteGrid};

/// Arguments of `sitefleet bench replan`.
#[derive(Debug, clap::Args)]
pub struct ReplanArgs {
    /// The folder with the sample models and fleet files.
    #[arg(long, default_value = "ifc_samples")]
    pub dir: PathBuf,
    /// Seconds each replan may take.
    #[arg(long, value_name = "SEC", default_value_t = 5.0)]
    pub deadline: f64,
    /// Seconds the initial plan of each sample may take (not timed).
    #[arg(long, value_name = "SEC", default_value_t = 30.0)]
    pub plan_deadline: f64,
    /// The time step at which each machine is delayed.
    #[arg(long, value_name = "T", default_value_t = 3)]
    pub at: usize,
    /// Only samples whose fleet name contains this.
    #[arg(long)]
    pub only: Option<String>,
}

/// (model, fleet) stems in `--dir`.
const SAMPLES: [(&str, &str); 4] = [
    ("open_site", "open_site_50"),
    ("corridor_site", "corridor_site"),
    ("bridge_site", "bridge_site"),
    ("pit_mine", "pit_mine"),
];
/// The target for one replan.
const TARGET_S: f64 = 0.5;

/// Runs `sitefleet bench replan`.
pub fn run(args: &ReplanArgs) -> Result<(), Failure> {
    let deadlines = Deadlines {
        replan: crate::cli::seconds("--deadline", args.deadline)?,
        plan: crate::cli::seconds("--plan-deadline", args.plan_deadline)?,
    };
    println!(
        "{:<14} {:>4} {:>7} {:>8} {:>8} {:>8} {:>8} {:>6}  outcomes",
        "sample", "n", "replans", "min_s", "med_s", "p95_s", "max_s", ">0.5s"
    );
    let mut all = Vec::new();
    for (model, fleet) in SAMPLES {
        if args.only.as_deref().is_some_and(|o| !fleet.contains(o)) {
            continue;
        }
        let times = bench_sample(args, model, fleet, deadlines)?;
        all.extend(times);
    }
    if all.is_empty() {
        return Err(Failure::bad_input(anyhow!("no sample matched --only")));
    }
    let over = all.iter().filter(|&&t| t > TARGET_S).count();
    all.sort_by(f64::total_cmp);
    println!(
        "all: {} replans, median {:.4} s, max {:.4} s, {over} over {TARGET_S} s",
        all.len(),
        quantile(&all, 0.5),
        all[all.len() - 1]
    );
    Ok(())
}

/// The command line's two deadlines.
#[derive(Clone, Copy)]
struct Deadlines {
    /// Each replan's (`--deadline`).
    replan: Duration,
    /// The sample's first plan's (`--plan-deadline`).
    plan: Duration,
}

/// Plans one sample and replans a delay of each machine; returns the replan times.
fn bench_sample(
    args: &ReplanArgs,
    model_stem: &str,
    fleet_stem: &str,
    deadlines: Deadlines,
) -> Result<Vec<f64>, Failure> {
    let model_path = args.dir.join(format!("{model_stem}.ifc"));
    let fleet_path = args.dir.join(format!("{fleet_stem}.fleet.toml"));
    let model = Model::open(&model_path).map_err(Failure::bad_input)?;
    let options = ImportOptions {
        cell_size: None,
        true_north_deg: None,
    };
    let grid = SiteGrid::build(model.products(), &Rules::builtin(), &options)
        .with_context(|| format!("cannot build the site grid of {}", model_path.display()))
        .map_err(Failure::bad_input)?;
    let fleet = Fleet::load(&fleet_path).map_err(Failure::bad_input)?;
    let trips = fleet.resolve(&grid).map_err(Failure::bad_input)?;
    let instance = plan::site_instance(&grid, &fleet, &trips).map_err(Failure::bad_input)?;
    let planned = replan::plan_within_deadline(&instance, deadlines.plan)
        .with_context(|| format!("cannot plan {}", fleet_path.display()))
        .map_err(|e| Failure { code: 1, error: e })?;
    let mut times = Vec::new();
    let (mut replanned, mut midway, mut held, mut invalid) = (0, 0, 0, 0);
    for agent in 0..instance.n_agents() {
        let arrival = planned.paths[agent].len() - 1;
        if arrival == 0 {
            continue;
        }
        let event = Event::Delay {
            agent,
            at: args.at.min(arrival - 1),
            steps: 3 + agent % 3,
        };
        let started = Instant::now();
        let result = replan::replan(&instance, &planned.paths, &event, deadlines.replan);
        times.push(started.elapsed().as_secs_f64());
        match result {
            Ok(r) => {
                let valid = r
                    .suffix
                    .as_ref()
                    .is_none_or(|s| validate(&s.instance, &s.plan.paths).is_ok());
                if !valid {
                    invalid += 1;
                }
                match r.outcome {
                    Outcome::Midway { .. } => midway += 1,
                    Outcome::HoldAndResume { .. } => held += 1,
                    _ => replanned += 1,
                }
            }
            Err(error) => {
                eprintln!("{fleet_stem}: delay of {agent}: {error}");
                invalid += 1;
            }
        }
    }
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let over = sorted.iter().filter(|&&t| t > TARGET_S).count();
    if sorted.is_empty() {
        println!("{fleet_stem:<14} no machine moves");
        return Ok(times);
    }
    println!(
        "{:<14} {:>4} {:>7} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>6}  replanned {replanned}, midway {midway}, hold {held}, invalid {invalid}",
        fleet_stem,
        instance.n_agents(),
        sorted.len(),
        sorted[0],
        quantile(&sorted, 0.5),
        quantile(&sorted, 0.95),
        sorted[sorted.len() - 1],
        over
    );
    Ok(times)
}

/// The `q` quantile of sorted, non-empty `xs` (nearest rank).
fn quantile(xs: &[f64], q: f64) -> f64 {
    let rank = ((q * xs.len() as f64).ceil() as usize).clamp(1, xs.len());
    xs[rank - 1]
}
