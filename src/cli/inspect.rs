//! `sitefleet inspect SITE.ifc`: what an IFC file holds.

use std::path::PathBuf;

use super::Failure;

/// Arguments of `sitefleet inspect`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The IFC file to read.
    pub file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `sitefleet inspect`.
pub fn run(args: &Args) -> Result<(), Failure> {
    Err(Failure::internal(anyhow::anyhow!(
        "inspect is not built yet (issue 2); cannot read {}",
        args.file.display()
    )))
}
