//! `sitefleet bench import FILES…`: parse + index + footprints throughput per file.
//!
//! Each file is opened `--repeat` times from memory and the fastest run is reported in MB/s.
//! With `--python`, IfcOpenShell runs on the same files in the same run through
//! `tests/python/ios_bboxes.py FILE` (which prints JSON with a `seconds` field), and the table
//! gains its time and the speed-up.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;

use crate::cli::Failure;
use crate::ifc::Model;

/// Arguments of `sitefleet bench import`.
#[derive(Debug, clap::Args)]
pub struct ImportArgs {
    /// Files or directories.
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Runs per file; the fastest counts.
    #[arg(long, default_value_t = 3)]
    pub repeat: u32,
    /// A Python with IfcOpenShell, to time `tests/python/ios_bboxes.py` on the same files.
    #[arg(long)]
    pub python: Option<PathBuf>,
}

/// Runs `sitefleet bench import`.
pub fn run(args: &ImportArgs) -> Result<(), Failure> {
    let ImportArgs {
        paths,
        repeat,
        python,
    } = args;
    let files = collect(paths).map_err(Failure::bad_input)?;
    let mut table = String::from(
        "| file | MB | products | sitefleet s | MB/s | IfcOpenShell s | speed-up |\n|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for file in files {
        let bytes = std::fs::read(&file)
            .with_context(|| format!("cannot read {}", file.display()))
            .map_err(Failure::bad_input)?;
        let mut best = f64::INFINITY;
        let mut n_products = 0;
        for _ in 0..(*repeat).max(1) {
            let started = Instant::now();
            let model = Model::from_bytes(&bytes, &file).map_err(Failure::bad_input)?;
            best = best.min(started.elapsed().as_secs_f64());
            n_products = model.products().len();
        }
        let mb = bytes.len() as f64 / 1e6;
        let ios = match python {
            Some(python) => Some(ios_seconds(python, &file).map_err(Failure::internal)?),
            None => None,
        };
        let (ios_text, ratio) = match ios {
            Some(s) => (format!("{s:.3}"), format!("{:.0}×", s / best)),
            None => ("–".into(), "–".into()),
        };
        let name = file.file_name().map_or_else(
            || file.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        // Writing to a String cannot fail.
        let _ = writeln!(
            table,
            "| {name} | {mb:.2} | {n_products} | {best:.3} | {:.1} | {ios_text} | {ratio} |",
            mb / best
        );
        eprint!(".");
    }
    eprintln!();
    print!("{table}");
    Ok(())
}

fn collect(paths: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for path in paths {
        if path.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(path)
                .with_context(|| format!("cannot list {}", path.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("ifc")))
                .collect();
            found.sort();
            files.extend(found);
        } else {
            files.push(path.clone());
        }
    }
    Ok(files)
}

fn ios_seconds(python: &Path, file: &Path) -> anyhow::Result<f64> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/ios_bboxes.py");
    let output = std::process::Command::new(python)
        .arg(&script)
        .arg(file)
        .output()
        .with_context(|| format!("cannot run {} {}", python.display(), script.display()))?;
    anyhow::ensure!(
        output.status.success(),
        "{} failed on {}: {}",
        script.display(),
        file.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_slice(&output.stdout).context("ios_bboxes.py printed invalid JSON")?;
    json.get("seconds")
        .and_then(serde_json::Value::as_f64)
        .context("ios_bboxes.py output lacks `seconds`")
}
