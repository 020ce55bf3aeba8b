//! `sitefleet mapf`: plans a MovingAI benchmark instance and reports the result.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context;

use super::Failure;
use crate::plan::realtime::{self, RealtimeOptions};
use crate::plan::{self, Halt, HaltReason, Options, PlanError, movingai};

/// A MovingAI instance on the command line: `--map M.map --scen S.scen --agents K`.
#[derive(Debug, clap::Args)]
pub struct InstanceArgs {
    /// The MovingAI `.map` file.
    #[arg(long)]
    pub map: PathBuf,
    /// The MovingAI `.scen` file.
    #[arg(long)]
    pub scen: PathBuf,
    /// The instance is the first K agents of the scenario.
    #[arg(long, value_name = "K")]
    pub agents: usize,
}

impl InstanceArgs {
    /// Reads the instance; parse errors name the file and line (exit code 2).
    pub fn read(&self) -> Result<plan::Instance, Failure> {
        movingai::read_instance(&self.map, &self.scen, self.agents).map_err(Failure::bad_input)
    }
}

/// Arguments of `sitefleet mapf`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The instance to plan.
    #[command(flatten)]
    pub instance: InstanceArgs,
    /// Bounded-suboptimal search: sum of costs ≤ W × lower bound (W > 1); optimal when absent.
    #[arg(long, value_name = "W")]
    pub suboptimality: Option<f64>,
    /// Give up after this many seconds (exit code 1).
    #[arg(long, value_name = "SEC", default_value_t = 60.0)]
    pub time_limit: f64,
    /// Real-time mode: answer within SEC seconds (CBS, then the paper's strategies, LaCAM and
    /// anytime LNS), reporting which machines were held back and why.
    #[arg(long, value_name = "SEC", conflicts_with = "suboptimality")]
    pub deadline: Option<f64>,
    /// Real-time mode: only this strategy (most-conflicts, same-direction,
    /// independent-regions, lower-cost-first); all four when absent.
    #[arg(long, requires = "deadline")]
    pub strategy: Option<realtime::Strategy>,
    /// How CBS finds the first paths: `table` (A* on the distance tables) or `bidirectional`
    /// (the paper's bidirectional A*).
    #[arg(long, value_name = "HOW", default_value = "table")]
    pub initial_paths: String,
    /// Write the paths here, one line per agent in scenario order: `x,y x,y …`.
    #[arg(long, value_name = "FILE")]
    pub paths: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `sitefleet mapf`.
pub fn run(args: &Args) -> Result<(), Failure> {
    if let Some(seconds) = args.deadline {
        return run_realtime(args, super::seconds("--deadline", seconds)?);
    }
    let instance = args.instance.read()?;
    let options = Options {
        initial_paths: initial_paths(&args.initial_paths)?,
        ..options(args.suboptimality, args.time_limit)?
    };
    let started = Instant::now();
    let spinner = super::progress::stage("planning");
    let solved = plan::solve(&instance, &options);
    drop(spinner);
    match solved {
        Ok(plan) => {
            let runtime_s = started.elapsed().as_secs_f64();
            if let Some(path) = &args.paths {
                write_paths(path, &plan.paths).map_err(Failure::internal)?;
            }
            if args.json {
                let report = serde_json::json!({
                    "solved": true,
                    "soc": plan.soc,
                    "lower_bound": plan.lower_bound,
                    "is_optimal": plan.is_optimal,
                    "makespan": plan.makespan,
                    "agents": instance.n_agents(),
                    "runtime_s": runtime_s,
                    "stats": plan.stats,
                });
                println!("{report}");
            } else {
                super::progress::sayln!(
                    "solved {} agents: soc {} (lower bound {}, {}), makespan {}, {:.3} s, {} CT nodes expanded",
                    instance.n_agents(),
                    plan.soc,
                    plan.lower_bound,
                    if plan.is_optimal {
                        "optimal"
                    } else {
                        "bounded"
                    },
                    plan.makespan,
                    runtime_s,
                    plan.stats.nodes_expanded
                );
            }
            Ok(())
        }
        Err(PlanError::Halted {
            reason,
            lower_bound,
            upper_bound,
            runtime_s,
            stats,
        }) => {
            if args.json {
                let report = serde_json::json!({
                    "solved": false,
                    "halted_by": reason,
                    "soc": null,
                    "lower_bound": lower_bound,
                    "upper_bound": upper_bound,
                    "agents": instance.n_agents(),
                    "runtime_s": runtime_s,
                    "stats": stats,
                });
                println!("{report}");
            }
            // The time limit is the usual reason; say so in its own terms, and name any other.
            let stopped = match reason {
                HaltReason::Deadline => format!("within {} s", args.time_limit),
                other => format!("after {runtime_s:.1} s ({other})"),
            };
            // Optimal mode writes no plan it has not proven; real-time mode answers anyway.
            let instead = format!(
                "`--deadline {}` instead of `--time-limit` answers with the best plan found in \
                 that time",
                args.time_limit
            );
            Err(Failure {
                code: 1,
                error: match upper_bound {
                    None => {
                        anyhow::anyhow!("no plan {stopped} (lower bound {lower_bound}); {instead}")
                    }
                    Some(soc) => anyhow::anyhow!(
                        "no plan proven {stopped}; the best found costs {soc}, the lower bound \
                         is {lower_bound}; {instead}"
                    ),
                },
            })
        }
        Err(e @ PlanError::Infeasible) => Err(Failure::bad_input(e)),
        Err(e) => Err(Failure::internal(e)),
    }
}

/// `sitefleet mapf --deadline SEC`: the real-time planner; exit code 1 when the answer is
/// partial (machines sent to midway destinations).
fn run_realtime(args: &Args, deadline: Duration) -> Result<(), Failure> {
    let instance = args.instance.read()?;
    let options = RealtimeOptions {
        strategy: args.strategy,
        ..RealtimeOptions::default().with_deadline(deadline)
    };
    let started = Instant::now();
    let spinner = super::progress::stage("planning in real time");
    let answer = realtime::solve(&instance, &options).map_err(|e| match e {
        e @ PlanError::Infeasible => Failure::bad_input(e),
        e => Failure::internal(e),
    });
    drop(spinner);
    let answer = answer?;
    let runtime_s = started.elapsed().as_secs_f64();
    if let Some(path) = &args.paths {
        write_paths(path, &answer.plan.paths).map_err(Failure::internal)?;
    }
    let plan = &answer.plan;
    if args.json {
        let report = serde_json::json!({
            "solved": answer.complete,
            "soc": plan.soc,
            "lower_bound": plan.lower_bound,
            "is_optimal": plan.is_optimal,
            "makespan": plan.makespan,
            "agents": instance.n_agents(),
            "runtime_s": runtime_s,
            "deadline_s": deadline.as_secs_f64(),
            "method": answer.method,
            "first_solution_s": answer.first_solution_s,
            "first_soc": answer.first_soc,
            "iterations": answer.iterations,
            "improvements": answer.improvements,
            "held_back": answer.held_back(),
            "outcomes": answer.outcomes,
            "stats": plan.stats,
        });
        println!("{report}");
    } else {
        super::progress::sayln!(
            "{} {} agents within {:.3} s: soc {} (lower bound {}), makespan {}, first plan after {:.3} s (soc {}), {} held back",
            if answer.complete {
                "planned"
            } else {
                "partly planned"
            },
            instance.n_agents(),
            runtime_s,
            plan.soc,
            plan.lower_bound,
            plan.makespan,
            answer.first_solution_s,
            answer.first_soc,
            answer.held_back()
        );
        for (agent, outcome) in instance.agents().iter().zip(&answer.outcomes) {
            if outcome.outcome != realtime::Outcome::Planned {
                super::progress::sayln!("  {}: {}", agent.name, outcome.reason);
            }
        }
    }
    if answer.complete {
        Ok(())
    } else {
        Err(Failure {
            code: 1,
            error: anyhow::anyhow!(
                "no complete plan within {} s: machines sent to midway destinations",
                deadline.as_secs_f64()
            ),
        })
    }
}

/// `--initial-paths`: `table` or `bidirectional`.
pub(super) fn initial_paths(how: &str) -> Result<plan::InitialPaths, Failure> {
    match how {
        "table" => Ok(plan::InitialPaths::Table),
        "bidirectional" => Ok(plan::InitialPaths::Bidirectional),
        other => Err(Failure::bad_input(anyhow::anyhow!(
            "--initial-paths must be table or bidirectional, found {other:?}"
        ))),
    }
}

/// Planner options from the command line's suboptimality and time limit.
pub(super) fn options(suboptimality: Option<f64>, time_limit: f64) -> Result<Options, Failure> {
    let time_limit = super::seconds("--time-limit", time_limit)?;
    let mut options = Options::default().with_halt(Halt::after(time_limit));
    if let Some(w) = suboptimality {
        if !(w.is_finite() && w >= 1.0) {
            return Err(Failure::bad_input(anyhow::anyhow!(
                "--suboptimality must be at least 1, found {w}"
            )));
        }
        options = options.with_suboptimality(w);
    }
    Ok(options)
}

/// Writes one line per agent, `x,y x,y …`, atomically (a temporary file renamed into place).
fn write_paths(path: &Path, paths: &[Vec<plan::Cell>]) -> anyhow::Result<()> {
    let mut text = String::new();
    for cells in paths {
        let line: Vec<String> = cells.iter().map(|c| format!("{},{}", c.x, c.y)).collect();
        text.push_str(&line.join(" "));
        text.push('\n');
    }
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .context("the --paths file needs a file name")?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))
}
