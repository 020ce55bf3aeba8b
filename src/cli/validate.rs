//! `sitefleet validate`: checks a paths file against a MovingAI instance, independently of the
//! planner.

use std::path::{Path, PathBuf};

use anyhow::Context;

use super::Failure;
use crate::plan::{self, Cell};

/// Arguments of `sitefleet validate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The instance the paths are for.
    #[command(flatten)]
    pub instance: super::mapf::InstanceArgs,
    /// The paths, one line per agent in scenario order: `x,y x,y …`.
    #[arg(long, value_name = "FILE")]
    pub paths: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `sitefleet validate`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let instance = args.instance.read()?;
    let paths = read_paths(&args.paths).map_err(Failure::bad_input)?;
    let cost = plan::validate(&instance, &paths)
        .with_context(|| format!("{} is not a valid plan", args.paths.display()))
        .map_err(Failure::bad_input)?;
    if args.json {
        let report = serde_json::json!({
            "valid": true,
            "soc": cost.soc,
            "makespan": cost.makespan,
            "costs": cost.per_agent,
        });
        println!("{report}");
    } else {
        super::progress::sayln!(
            "valid: {} agents, soc {}, makespan {}",
            paths.len(),
            cost.soc,
            cost.makespan
        );
    }
    Ok(())
}

/// Parses a paths file; errors name the line and the bad token.
fn read_paths(path: &Path) -> anyhow::Result<Vec<Vec<Cell>>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut paths = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let mut cells = Vec::new();
        for token in line.split_whitespace() {
            let parsed = token
                .split_once(',')
                .and_then(|(x, y)| Some(Cell::new(x.parse().ok()?, y.parse().ok()?)));
            let cell = parsed.with_context(|| {
                format!(
                    "{}:{}: expected `x,y`, found {token:?}",
                    path.display(),
                    i + 1
                )
            })?;
            cells.push(cell);
        }
        paths.push(cells);
    }
    Ok(paths)
}
