//! The `sitefleet` binary: parses the command line and hands it to [`sitefleet::cli::run`].

use clap::Parser;

fn main() -> std::process::ExitCode {
    sitefleet::cli::run(sitefleet::cli::Cli::parse())
}
