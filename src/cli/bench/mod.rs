//! `sitefleet bench`: benchmarks, one file each. `bench import` measures the IFC importer's
//! throughput beside IfcOpenShell; `bench mapf` runs the MovingAI benchmark through the planner;
//! `bench realtime` runs it through the real-time planner with a deadline; `bench replan` times
//! the emergency replans on the shipped samples.

use super::Failure;

mod import;
mod mapf;
mod realtime;
mod replan;

/// Arguments of `sitefleet bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Which benchmark.
    #[command(subcommand)]
    pub which: Which,
}

/// The benchmarks.
#[derive(Debug, clap::Subcommand)]
pub enum Which {
    /// Parse + index + footprints of IFC files (directories are searched for `*.ifc`).
    Import(import::ImportArgs),
    /// The MovingAI MAPF benchmark: 6 maps × 2 scenarios × 5 agent counts.
    Mapf(mapf::MapfArgs),
    /// Delay each machine of the shipped samples in turn and time the replans.
    Replan(replan::ReplanArgs),
    /// The real-time planner on the MovingAI set, one deadline per instance.
    Realtime(realtime::RealtimeArgs),
}

/// Runs `sitefleet bench`.
pub fn run(args: &Args) -> Result<(), Failure> {
    match &args.which {
        Which::Import(args) => import::run(args),
        Which::Mapf(args) => mapf::run(args),
        Which::Replan(args) => replan::run(args),
        Which::Realtime(args) => realtime::run(args),
    }
}
