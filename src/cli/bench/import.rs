//! `sitefleet bench import FILES… [--python PY] [--site]`: the importers' speed and memory.
//!
//! Two tables, each case measured in a child process of this same binary (so every row has
//! its own peak memory, `VmHWM` of `/proc/self/status`):
//! - **IFC layer** (issue #2), one row per file: parse + index + footprints from bytes already
//!   in memory, fastest of `--repeat` runs, in MB/s. With `--python`, IfcOpenShell meshes the
//!   same file in the same run through `tests/python/ios_bboxes.py` (open + iterate, with as
//!   many threads as our importer uses unless `--python-threads` says otherwise) and the row
//!   gains its time and the speed-up. A second pair of columns times both
//!   sides as whole processes, as a user would run them (start-up, reading the file, imports).
//! - **Site grid** (issue #3, `--site`): `sitefleet import` of the largest file given (IFC
//!   layer + rules + grid + the four output files) and of a synthetic 5 km × 5 km site
//!   (500 × 500 cells, 2,000 products built in memory, see `import/synthetic.rs`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::Context as _;

use crate::cli::Failure;
use crate::ifc::Model;
use crate::site::{ImportOptions, Rules, SiteGrid, write_all};

mod synthetic;

/// Arguments of `sitefleet bench import`.
#[derive(Debug, clap::Args)]
pub struct ImportArgs {
    /// Files or directories.
    #[arg(required_unless_present = "measure")]
    pub paths: Vec<PathBuf>,
    /// Runs per case; the fastest counts.
    #[arg(long, default_value_t = 3)]
    pub repeat: u32,
    /// A Python with IfcOpenShell, to time `tests/python/ios_bboxes.py` on the same files.
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// Seconds IfcOpenShell may take per file; a file it does not finish is reported as a lower
    /// bound of the speed-up.
    #[arg(long, default_value_t = 300.0)]
    pub python_timeout: f64,
    /// Threads IfcOpenShell's geometry iterator may use (default: as many as our importer uses,
    /// one per core).
    #[arg(long, value_name = "N")]
    pub python_threads: Option<usize>,
    /// Also time the site import of the largest file and of the synthetic 5 km site.
    #[arg(long)]
    pub site: bool,
    /// Internal: measure one case in this process and print it as JSON (`ifc=FILE`,
    /// `site=FILE` or `synthetic`).
    #[arg(long, hide = true, value_name = "CASE")]
    pub measure: Option<String>,
}

/// What one child process measured.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Measured {
    /// Fastest run, seconds.
    seconds: f64,
    /// Of which: the IFC layer (zero for the synthetic site).
    model_seconds: f64,
    /// Of which: rules, rasterisation and layers.
    grid_seconds: f64,
    /// Of which: writing grid.json, grid.map, mapping.csv and grid.png.
    write_seconds: f64,
    products: usize,
    cells: [usize; 2],
    peak_mib: f64,
}

/// Runs `sitefleet bench import`.
pub fn run(args: &ImportArgs) -> Result<(), Failure> {
    if let Some(case) = &args.measure {
        let measured = measure(case, args.repeat.max(1)).map_err(Failure::bad_input)?;
        println!(
            "{}",
            serde_json::to_string(&measured).map_err(Failure::internal)?
        );
        return Ok(());
    }
    let files = collect(&args.paths).map_err(Failure::bad_input)?;
    let python_threads = args
        .python_threads
        .unwrap_or_else(crate::ifc::worker_threads);
    let mut table = String::from(
        "| file | MB | products | sitefleet s | MB/s | peak MiB | IfcOpenShell s | speed-up | sitefleet process s | IfcOpenShell process s | process speed-up |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for file in &files {
        let ours = child(&format!("ifc={}", file.display()), args.repeat)?;
        let started = Instant::now();
        child(&format!("ifc={}", file.display()), 1)?;
        let our_process = started.elapsed().as_secs_f64();
        let mb = std::fs::metadata(file).map_or(0.0, |m| m.len() as f64 / 1e6);
        let name = file.file_name().map_or_else(
            || file.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let ios = match &args.python {
            Some(python) => Some(
                ios_seconds(python, file, args.python_timeout, python_threads)
                    .map_err(Failure::internal)?,
            ),
            None => None,
        };
        let ios_columns = match ios {
            None => "– | – | – | –".to_string(),
            Some(Ios::Finished { seconds, process }) => format!(
                "{seconds:.3} | {:.0}× | {our_process:.3} | {process:.3} | {:.0}×",
                seconds / ours.seconds,
                process / our_process
            ),
            Some(Ios::TimedOut { after }) => format!(
                "did not finish in {after:.0} s | > {:.0}× | {our_process:.3} | > {after:.0} | > {:.0}×",
                after / ours.seconds,
                after / our_process
            ),
        };
        // Writing to a String cannot fail.
        let _ = writeln!(
            table,
            "| {name} | {mb:.2} | {} | {:.3} | {:.1} | {:.0} | {ios_columns} |",
            ours.products,
            ours.seconds,
            mb / ours.seconds,
            ours.peak_mib
        );
        eprint!(".");
    }
    eprintln!();
    print!("{table}");
    if args.python.is_some() {
        println!(
            "\nsitefleet uses {} thread(s), IfcOpenShell {python_threads}.",
            crate::ifc::worker_threads()
        );
    }
    if args.site {
        print!("\n{}", site_table(&files, args.repeat)?);
    }
    Ok(())
}

/// The site-grid table: the largest of `files` and the synthetic 5 km site.
fn site_table(files: &[PathBuf], repeat: u32) -> Result<String, Failure> {
    let mut cases = Vec::new();
    if let Some(largest) = files
        .iter()
        .max_by_key(|f| std::fs::metadata(f).map_or(0, |m| m.len()))
    {
        let name = largest
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        cases.push((name, format!("site={}", largest.display())));
    }
    cases.push((
        "synthetic 5 km × 5 km site".to_string(),
        "synthetic".to_string(),
    ));
    let mut table = String::from(
        "| site | products | cells | IFC layer s | grid s | write s | total s | peak MiB |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for (name, case) in cases {
        let m = child(&case, repeat)?;
        // Writing to a String cannot fail.
        let _ = writeln!(
            table,
            "| {name} | {} | {} × {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.0} |",
            m.products,
            m.cells[0],
            m.cells[1],
            m.model_seconds,
            m.grid_seconds,
            m.write_seconds,
            m.seconds,
            m.peak_mib
        );
    }
    Ok(table)
}

/// Runs `case` in a child process of this binary and reads back what it measured.
fn child(case: &str, repeat: u32) -> Result<Measured, Failure> {
    let exe = std::env::current_exe()
        .context("cannot find this program's own executable")
        .map_err(Failure::internal)?;
    let output = Command::new(exe)
        .args([
            "bench",
            "import",
            "--repeat",
            &repeat.to_string(),
            "--measure",
            case,
        ])
        .output()
        .with_context(|| format!("cannot start the measurement of {case}"))
        .map_err(Failure::internal)?;
    if !output.status.success() {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "measuring {case} failed: {}",
            String::from_utf8_lossy(&output.stderr).trim()
        )));
    }
    serde_json::from_slice(&output.stdout)
        .with_context(|| format!("the measurement of {case} printed no result"))
        .map_err(Failure::internal)
}

/// Measures one case in this process: the fastest of `repeat` runs, then the peak memory.
fn measure(case: &str, repeat: u32) -> anyhow::Result<Measured> {
    let mut best: Option<Measured> = None;
    let synthetic = (case == "synthetic").then(synthetic::synthetic_site);
    for _ in 0..repeat {
        let m = if let Some(path) = case.strip_prefix("ifc=") {
            let path = Path::new(path);
            let bytes =
                std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
            let started = Instant::now();
            let model = Model::from_bytes(&bytes, path)?;
            let seconds = started.elapsed().as_secs_f64();
            Measured {
                seconds,
                model_seconds: seconds,
                grid_seconds: 0.0,
                write_seconds: 0.0,
                products: model.products().len(),
                cells: [0, 0],
                peak_mib: 0.0,
            }
        } else if let Some(path) = case.strip_prefix("site=") {
            let started = Instant::now();
            let model = Model::open(Path::new(path))?;
            let model_seconds = started.elapsed().as_secs_f64();
            site_import(model.products(), model_seconds, started)?
        } else if let Some(products) = &synthetic {
            site_import(products, 0.0, Instant::now())?
        } else {
            anyhow::bail!(
                "unknown measurement {case:?} (expected ifc=FILE, site=FILE or synthetic)"
            );
        };
        if best.as_ref().is_none_or(|b| m.seconds < b.seconds) {
            best = Some(m);
        }
    }
    let mut best = best.context("no run was made")?;
    best.peak_mib = peak_rss_mib().unwrap_or(f64::NAN);
    Ok(best)
}

/// `sitefleet import` after the IFC layer: rules, grid and the four output files (into a
/// temporary directory, removed afterwards).
fn site_import(
    products: &[crate::ifc::Product],
    model_seconds: f64,
    started: Instant,
) -> anyhow::Result<Measured> {
    let rules = Rules::builtin();
    let t_grid = Instant::now();
    let grid = SiteGrid::build(products, &rules, &ImportOptions::default())?;
    let grid_seconds = t_grid.elapsed().as_secs_f64();
    let out = std::env::temp_dir().join(format!("sitefleet-bench-site-{}", std::process::id()));
    let t_write = Instant::now();
    write_all(&grid, &rules.source, &out)?;
    let write_seconds = t_write.elapsed().as_secs_f64();
    let seconds = started.elapsed().as_secs_f64();
    // Best effort: a leftover temporary directory is harmless.
    let _ = std::fs::remove_dir_all(&out);
    Ok(Measured {
        seconds,
        model_seconds,
        grid_seconds,
        write_seconds,
        products: products.len(),
        cells: [grid.width, grid.height],
        peak_mib: 0.0,
    })
}

/// This process's peak resident memory, MiB.
fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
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

/// IfcOpenShell's time on one file.
enum Ios {
    /// `seconds`: open + iterate as the script times it; `process`: the whole Python process.
    Finished { seconds: f64, process: f64 },
    /// Stopped by the script's time limit.
    TimedOut { after: f64 },
}

fn ios_seconds(python: &Path, file: &Path, timeout: f64, threads: usize) -> anyhow::Result<Ios> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/ios_bboxes.py");
    let started = Instant::now();
    let output = Command::new(python)
        .arg(&script)
        .arg(file)
        .args(["--timeout", &timeout.to_string()])
        .args(["--threads", &threads.to_string()])
        .output()
        .with_context(|| format!("cannot run {} {}", python.display(), script.display()))?;
    let process = started.elapsed().as_secs_f64();
    anyhow::ensure!(
        output.status.success(),
        "{} failed on {}: {}",
        script.display(),
        file.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_slice(&output.stdout).context("ios_bboxes.py printed invalid JSON")?;
    if json.get("timed_out").and_then(serde_json::Value::as_bool) == Some(true) {
        return Ok(Ios::TimedOut { after: timeout });
    }
    let seconds = json
        .get("seconds")
        .and_then(serde_json::Value::as_f64)
        .context("ios_bboxes.py output lacks `seconds`")?;
    Ok(Ios::Finished { seconds, process })
}
