//! `sitefleet bench mapf` runs the 60 MovingAI instances of the shared
//! benchmark (6 maps × random-1, random-2 × K = 10, 20, 50, 100, 200) and prints one row per
//! instance (solved, runtime, sum of costs, lower bound, CT nodes) and the totals. Every plan is
//! checked with `plan::validate` while it is timed.

use std::path::PathBuf;
use std::time::Instant;

use crate::cli::Failure;
use crate::plan::{self, HighLevelHeuristic, Options, PlanError, movingai};

/// Arguments of `sitefleet bench mapf`.
#[derive(Debug, clap::Args)]
pub struct MapfArgs {
    /// The folder with the `.map` and `.scen` files.
    #[arg(long, default_value = "../shared/mapf_bench")]
    pub dir: PathBuf,
    /// Seconds per instance.
    #[arg(long, value_name = "SEC", default_value_t = 60.0)]
    pub time_limit: f64,
    /// Bounded-suboptimal search with this W.
    #[arg(long, value_name = "W")]
    pub suboptimality: Option<f64>,
    /// Plain CBS: every improvement off.
    #[arg(long)]
    pub plain: bool,
    /// High-level heuristic: zero, cg or wdg (default: wdg, or zero with --plain).
    #[arg(long)]
    pub heuristic: Option<String>,
    /// Turn conflict prioritisation off.
    #[arg(long)]
    pub no_prioritize: bool,
    /// Turn bypass off.
    #[arg(long)]
    pub no_bypass: bool,
    /// Turn target reasoning off.
    #[arg(long)]
    pub no_target: bool,
    /// Only maps whose name contains this.
    #[arg(long)]
    pub only: Option<String>,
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

/// Runs `sitefleet bench mapf`.
pub fn run(args: &MapfArgs) -> Result<(), Failure> {
    let mut base = if args.plain {
        Options::plain()
    } else {
        Options::default()
    };
    if let Some(h) = &args.heuristic {
        base.heuristic = match h.as_str() {
            "zero" => HighLevelHeuristic::Zero,
            "cg" => HighLevelHeuristic::Cg,
            "wdg" => HighLevelHeuristic::Wdg,
            other => {
                return Err(Failure::bad_input(anyhow::anyhow!(
                    "--heuristic must be zero, cg or wdg, found {other:?}"
                )));
            }
        };
    }
    base.prioritize_conflicts &= !args.no_prioritize;
    base.bypass &= !args.no_bypass;
    base.target_reasoning &= !args.no_target;
    println!(
        "{:<24} {:<9} {:>4} {:>6} {:>9} {:>8} {:>8} {:>9}",
        "map", "scen", "k", "solved", "runtime_s", "soc", "lb", "ct_nodes"
    );
    let (mut solved, mut total, mut runtime) = (0, 0, 0.0);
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
                let mut options = crate::cli::mapf::options(args.suboptimality, args.time_limit)?;
                options = Options {
                    suboptimality: options.suboptimality,
                    halt: options.halt,
                    ..base.clone()
                };
                let started = Instant::now();
                let result = plan::solve(&instance, &options);
                let seconds = started.elapsed().as_secs_f64();
                total += 1;
                runtime += seconds;
                match result {
                    Ok(plan) => {
                        let cost = plan::validate(&instance, &plan.paths).map_err(|e| {
                            Failure::internal(anyhow::anyhow!(
                                "{map} {scen} k={k}: invalid plan: {e}"
                            ))
                        })?;
                        if cost.soc != plan.soc {
                            return Err(Failure::internal(anyhow::anyhow!(
                                "{map} {scen} k={k}: soc {} but recomputed {}",
                                plan.soc,
                                cost.soc
                            )));
                        }
                        solved += 1;
                        println!(
                            "{map:<24} {scen:<9} {k:>4} {:>6} {seconds:>9.3} {:>8} {:>8} {:>9}",
                            "yes", plan.soc, plan.lower_bound, plan.stats.nodes_expanded
                        );
                    }
                    Err(PlanError::Halted { lower_bound, .. }) => {
                        println!(
                            "{map:<24} {scen:<9} {k:>4} {:>6} {seconds:>9.3} {:>8} {lower_bound:>8} {:>9}",
                            "no", "-", "-"
                        );
                    }
                    Err(e) => {
                        return Err(Failure::internal(anyhow::anyhow!(
                            "{map} {scen} k={k}: {e}"
                        )));
                    }
                }
            }
        }
    }
    println!(
        "solved {solved} of {total} in {runtime:.1} s total (limit {} s each)",
        args.time_limit
    );
    Ok(())
}
