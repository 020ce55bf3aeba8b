//! The command line: argument definitions (clap derive) and one file per subcommand.
//!
//! Only this module prints, shows progress or decides exit codes; the layers below return values
//! and typed errors. Exit codes: 0 ok, 1 planning incomplete within the deadline, 2 bad input,
//! 3 internal error (see [`Failure`]).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod advise;
mod bench;
mod export;
mod import;
mod inspect;
mod mapf;
mod plan;
mod progress;
mod replan;
mod run;
mod validate;

/// `sitefleet`: plans construction-site machine fleets from IFC models.
#[derive(Debug, Parser)]
#[command(name = "sitefleet", version, about, long_about = None, after_help = EXIT_CODES)]
pub struct Cli {
    /// Say more: search statistics, every warning, each stage's time (on stderr).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// Print errors only (and the JSON object of `--json`).
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// The stage to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The exit codes, as `--help` shows them (README.md repeats them).
const EXIT_CODES: &str = "Exit codes:
  0  ok
  1  planning incomplete within the deadline (--deadline)
  2  bad input: a model, fleet, rules or instance file that cannot be read or used; bad arguments
  3  internal error: an output that cannot be written, or a bug";

/// One stage of the pipeline, runnable on its own.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print what an IFC file holds: schema, units, georeferencing, classes, spatial tree, warnings.
    Inspect(inspect::Args),
    /// Plan a MovingAI benchmark instance with CBS and report sum of costs, bound and statistics.
    Mapf(mapf::Args),
    /// Check a paths file against a MovingAI instance: moves, obstacles, conflicts, sum of costs.
    Validate(validate::Args),
    /// Map the products through the rules and rasterise the site grid into DIR.
    Import(import::Args),
    /// Plan the fleet on DIR/grid.json within the deadline and write DIR/plan.json.
    Plan(plan::Args),
    /// Replan DIR/plan.json after a delay, breakdown or blocked cell; write DIR/replan.json.
    Replan(replan::Args),
    /// Import, plan and export in one go (with no model: a shipped sample).
    Run(run::Args),
    /// Measure layout changes and machine removals by re-planning; write advice.json, conflicts.json.
    Advise(advise::Args),
    /// Write the timetables, the 4D IFC, the BCF archive and the report from DIR's stage files.
    Export(export::Args),
    /// Benchmarks: `bench import FILES…` (IFC throughput), `bench mapf` / `bench realtime` (the
    /// MovingAI set), `bench replan` (emergency replans on the samples).
    Bench(bench::Args),
}

/// Why a command failed, and so which exit code it ends with.
#[derive(Debug)]
pub struct Failure {
    /// The process exit code: 1 incomplete plan, 2 bad input, 3 internal error.
    pub code: u8,
    /// What went wrong, with the context each layer added.
    pub error: anyhow::Error,
}

impl Failure {
    /// Bad input from the user: a file that cannot be read or parsed, bad arguments (exit code 2).
    pub fn bad_input(error: impl Into<anyhow::Error>) -> Failure {
        Failure {
            code: 2,
            error: error.into(),
        }
    }

    /// A failure that is our fault, such as an output that cannot be written (exit code 3).
    pub fn internal(error: impl Into<anyhow::Error>) -> Failure {
        Failure {
            code: 3,
            error: error.into(),
        }
    }
}

/// The most seconds a flag may give, about 31 years: more is a typo, and far more would overflow
/// the deadline's `Instant` (or `Duration` itself) and panic.
const MAX_SECONDS: f64 = 1e9;

/// The command line's `flag` of `value` seconds as a duration; a bad-input failure unless it is
/// a positive number of at most [`MAX_SECONDS`].
fn seconds(flag: &str, value: f64) -> Result<std::time::Duration, Failure> {
    if value.is_finite() && value > 0.0 && value <= MAX_SECONDS {
        return Ok(std::time::Duration::from_secs_f64(value));
    }
    Err(Failure::bad_input(anyhow::anyhow!(
        "{flag} must be a positive number of seconds, at most {MAX_SECONDS:e}, found {value:?}"
    )))
}

/// `dir/grid.json`, the import stage's output that every later stage reads; a bad-input failure
/// saying how to make it when it is missing.
fn grid_file(dir: &std::path::Path) -> Result<std::path::PathBuf, Failure> {
    let path = dir.join("grid.json");
    if path.is_file() {
        return Ok(path);
    }
    Err(Failure::bad_input(anyhow::anyhow!(
        "no {} (run `sitefleet import SITE.ifc --out {}` first)",
        path.display(),
        dir.display()
    )))
}

/// Runs the parsed command line and returns the process exit code; errors are printed to stderr.
pub fn run(cli: Cli) -> ExitCode {
    progress::set_verbosity(cli.verbose, cli.quiet);
    let result = match cli.command {
        Command::Inspect(args) => inspect::run(&args),
        Command::Mapf(args) => mapf::run(&args),
        Command::Validate(args) => validate::run(&args),
        Command::Import(args) => import::run(&args),
        Command::Plan(args) => plan::run(&args),
        Command::Replan(args) => replan::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Advise(args) => advise::run(&args),
        Command::Export(args) => export::run(&args),
        Command::Bench(args) => bench::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("error: {}", render(&failure.error));
            ExitCode::from(failure.code)
        }
    }
}

/// The error and the causes its message does not already give: the library's errors name their
/// cause in the message (`cannot read F: No such file…`) and also return it as their source, which
/// anyhow's `{:#}` would print a second time.
fn render(error: &anyhow::Error) -> String {
    let mut message = error.to_string();
    for cause in error.chain().skip(1) {
        let cause = cause.to_string();
        if !message.contains(&cause) {
            message.push_str(": ");
            message.push_str(&cause);
        }
    }
    message
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn an_error_names_each_cause_once() {
        let missing = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let error = anyhow::Error::new(crate::plan::PlanError::Io {
            path: "a.map".into(),
            source: missing,
        });
        assert_eq!(render(&error), "cannot read a.map: no such file");
        let wrapped = error.context("loading the benchmark");
        assert_eq!(
            render(&wrapped),
            "loading the benchmark: cannot read a.map: no such file"
        );
    }

    #[test]
    fn seconds_are_positive_and_at_most_about_thirty_years() {
        // Both inputs are valid: an `unwrap` that fails here is this test failing, as it should.
        assert_eq!(seconds("--deadline", 5.0).unwrap().as_secs(), 5);
        assert_eq!(
            seconds("--deadline", MAX_SECONDS).unwrap().as_secs(),
            1_000_000_000
        );
        // 1e300 used to reach `Duration::from_secs_f64`, which panics past u64 seconds.
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e300, MAX_SECONDS * 1.5] {
            let failure = seconds("--time-limit", bad).unwrap_err();
            assert_eq!(failure.code, 2);
            let message = failure.error.to_string();
            assert!(
                message.starts_with("--time-limit must be a positive"),
                "{message}"
            );
        }
    }

    #[test]
    fn clap_definitions_are_consistent() {
        Cli::command().debug_assert();
    }
}
