//! Helpers shared by sitefleet's integration tests: the `shared/` material beside the repository,
//! a Python venv with IfcOpenShell and the buildingSMART checkers, and cached IfcOpenShell reference
//! results to compare the importer and the grid against.
//!
//! Include it from an integration test with `mod support;`. It knows nothing about sitefleet's own
//! types, so every test binary (and bench) can include it.
//!
//! - [`shared_dir`] / [`require_shared`]: `../shared` (the corpus, the checkers, the BCF schemas).
//! - [`python`] / [`require_python`]: the venv's interpreter, built on first use under
//!   `<target>/bimcheck-venv` from `tests/python/requirements.txt` + `constraints.txt`.
//! - [`bimcheck`] and its wrappers [`check_ifc`], [`check_bcf`], [`check_schedule`]: run a checker
//!   from `shared/tools/bimcheck/` and return its [`CheckOutcome`].
//! - [`ios_bboxes`] and [`ios_blocked_mask`]: IfcOpenShell's element boxes and an independent
//!   blocked-cell mask, cached in `<target>/ios-cache/` by the SHA-256 of input and script bytes;
//!   [`bbox_agreement`] scores another set of boxes against IfcOpenShell's.
//! - [`VALID_BOX_IFC`]: a minimal valid IFC4 file, the base of the hand-made fixtures.
//!
//! Invariants: outside CI a missing `shared/` or Python makes these helpers report "skipping …" and
//! return `None` (or a skipped outcome); with `CI=true` they panic instead, so corpus and cross-tool
//! tests can never pass in CI by silently skipping. Nothing here writes into the source tree: the
//! venv and the caches live in the target directory, and Python never writes bytecode.
//!
//! Progress and skip notes go straight to the process's stderr rather than through `eprintln!`,
//! which the test harness would swallow: a first `pip install` takes a minute and should be seen.

// Each test binary uses its own subset of these helpers.
#![allow(dead_code)]

use std::ffi::{OsStr, OsString};
use std::fmt;
use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::Instant;

use serde::Deserialize;
use serde::de::DeserializeOwned;
use sha2::{Digest, Sha256};

const MANIFEST_DIR: &str = env!("CARGO_MANIFEST_DIR");

/// A 2 × 1 × 3 m box (millimetres) on an IfcBuildingElementProxy, placed at the origin.
pub const VALID_BOX_IFC: &str = "ISO-10303-21;
HEADER;
FILE_DESCRIPTION(('ViewDefinition [test]'),'2;1');
FILE_NAME('box.ifc','2026-01-01T00:00:00',(''),(''),'','','');
FILE_SCHEMA(('IFC4'));
ENDSEC;
DATA;
#1=IFCPROJECT('0YvctVUKr0kugbFTf53O9L',$,'project',$,$,$,$,(#30),#2);
#2=IFCUNITASSIGNMENT((#3));
#3=IFCSIUNIT(*,.LENGTHUNIT.,.MILLI.,.METRE.);
#10=IFCCARTESIANPOINT((0.,0.,0.));
#11=IFCAXIS2PLACEMENT3D(#10,$,$);
#12=IFCLOCALPLACEMENT($,#11);
#13=IFCBUILDINGELEMENTPROXY('1YvctVUKr0kugbFTf53O9L',$,'box',$,$,#12,#20,$,$);
#20=IFCPRODUCTDEFINITIONSHAPE($,$,(#21));
#21=IFCSHAPEREPRESENTATION(#30,'Body','SweptSolid',(#22));
#22=IFCEXTRUDEDAREASOLID(#23,#11,#25,3000.);
#23=IFCRECTANGLEPROFILEDEF(.AREA.,$,#24,2000.,1000.);
#24=IFCAXIS2PLACEMENT2D(#26,$);
#25=IFCDIRECTION((0.,0.,1.));
#26=IFCCARTESIANPOINT((0.,0.));
#30=IFCGEOMETRICREPRESENTATIONCONTEXT($,'Model',3,1.E-05,#11,$);
ENDSEC;
END-ISO-10303-21;
";

/// Where the Python side of the tests lives: the reference scripts and the pin lists.
fn python_dir() -> PathBuf {
    Path::new(MANIFEST_DIR).join("tests").join("python")
}

/// True when running under CI (`CI=true`, as CI systems set it), where skipping is not allowed.
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v.eq_ignore_ascii_case("true") || v == "1")
}

/// Writes one line to the real stderr, past the test harness's output capture.
fn note(message: fmt::Arguments<'_>) {
    // Nothing sensible can be done if stderr itself is gone.
    let _ = writeln!(std::io::stderr(), "{message}");
}

/// `../shared` beside the repository (the corpus, the checkers, the BCF schemas), if it exists.
///
/// # Panics
/// Under CI (`CI=true`) when it does not exist: corpus tests must not silently skip there.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = Path::new(MANIFEST_DIR).join("..").join("shared");
    if dir.is_dir() {
        return Some(dir.canonicalize().unwrap_or(dir));
    }
    assert!(
        !in_ci(),
        "CI=true but {} does not exist: CI must provide shared/ beside the repository",
        dir.display()
    );
    None
}

/// [`shared_dir`], printing "skipping `test`: ../shared not found" when it is absent.
pub fn require_shared(test: &str) -> Option<PathBuf> {
    let dir = shared_dir();
    if dir.is_none() {
        note(format_args!("skipping {test}: ../shared not found"));
    }
    dir
}

/// Cargo's target directory: where the venv and the caches live.
///
/// Taken from `CARGO_TARGET_TMPDIR` (set by cargo when it builds integration tests, so it follows
/// any configured target dir), else `CARGO_TARGET_DIR`, else `CARGO_MANIFEST_DIR/target`.
pub fn target_dir() -> PathBuf {
    if let Some(parent) = option_env!("CARGO_TARGET_TMPDIR").and_then(|tmp| Path::new(tmp).parent())
    {
        return parent.to_path_buf();
    }
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(dir) => Path::new(MANIFEST_DIR).join(dir), // join keeps an absolute dir as it is
        None => Path::new(MANIFEST_DIR).join("target"),
    }
}

/// The Python interpreter of the test venv, with IfcOpenShell and the checkers installed.
///
/// Env `SITEFLEET_PYTHON` names an existing interpreter to use instead. Otherwise the venv
/// `<target>/bimcheck-venv` is created on first use (`python3 -m venv`, or `$PYTHON -m venv`), and
/// `pip install -r tests/python/requirements.txt -c tests/python/constraints.txt` fills it; a marker
/// holding the SHA-256 of both files makes a changed pin list rebuild it. An exclusive lock on
/// `<target>/bimcheck-venv.lock` makes parallel test threads and processes wait for one build.
/// Returns `None` (after saying why, once) when that fails outside CI.
///
/// # Panics
/// Under CI when the venv cannot be built, with pip's output.
pub fn python() -> Option<PathBuf> {
    static PYTHON: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    PYTHON
        .get_or_init(|| {
            let found = find_or_build_python();
            match &found {
                Err(why) if in_ci() => panic!("CI=true and the test venv is unavailable: {why}"),
                Err(why) => note(format_args!("no Python venv for the tests: {why}")),
                Ok(_) => {}
            }
            found
        })
        .as_ref()
        .ok()
        .cloned()
}

/// [`python`], printing "skipping `test`: …" when there is none.
pub fn require_python(test: &str) -> Option<PathBuf> {
    let found = python();
    if found.is_none() {
        note(format_args!("skipping {test}: no Python venv (see above)"));
    }
    found
}

fn find_or_build_python() -> Result<PathBuf, String> {
    if let Some(given) = std::env::var_os("SITEFLEET_PYTHON") {
        let given = PathBuf::from(given);
        return if given.exists() {
            Ok(given)
        } else {
            Err(format!(
                "SITEFLEET_PYTHON={} does not exist",
                given.display()
            ))
        };
    }
    build_venv(&target_dir())
}

fn venv_python(venv: &Path) -> PathBuf {
    if cfg!(windows) {
        venv.join("Scripts").join("python.exe")
    } else {
        venv.join("bin").join("python")
    }
}

/// SHA-256 (hex) of the pin lists: the venv is rebuilt whenever this changes.
fn pins_hash() -> Result<String, String> {
    let mut hasher = Sha256::new();
    for name in ["requirements.txt", "constraints.txt"] {
        let path = python_dir().join(name);
        let bytes = fs::read(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        hasher.update(name.as_bytes());
        hasher.update([0]);
        hasher.update(&bytes);
    }
    Ok(hex(&hasher.finalize()))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn build_venv(target: &Path) -> Result<PathBuf, String> {
    let venv = target.join("bimcheck-venv");
    let marker = venv.join("sitefleet-pins.sha256");
    let python = venv_python(&venv);
    fs::create_dir_all(target).map_err(|e| format!("cannot create {}: {e}", target.display()))?;
    let lock_path = target.join("bimcheck-venv.lock");
    let lock = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&lock_path)
        .map_err(|e| format!("cannot open {}: {e}", lock_path.display()))?;
    // Held until `lock` drops at the end of this function.
    lock.lock()
        .map_err(|e| format!("cannot lock {}: {e}", lock_path.display()))?;

    let wanted = pins_hash()?;
    let built = fs::read_to_string(&marker).is_ok_and(|h| h.trim() == wanted);
    // A venv whose base interpreter was removed or upgraded no longer imports: rebuild that too.
    if built && run(Command::new(&python).args(["-c", "import ifcopenshell, shapely"])).is_ok() {
        return Ok(python);
    }

    let started = Instant::now();
    note(format_args!(
        "building the test venv {} (pip installs IfcOpenShell and the checkers: about a minute the \
         first time; later runs reuse it)",
        venv.display()
    ));
    let base = std::env::var_os("PYTHON").unwrap_or_else(|| OsString::from("python3"));
    let version_check = "import sys; sys.exit(0 if sys.version_info >= (3, 10) else 1)";
    run(Command::new(&base).args(["-c", version_check]))
        .map_err(|e| format!("{} is not Python >= 3.10 ({e})", base.to_string_lossy()))?;
    run(Command::new(&base)
        .args(["-m", "venv", "--clear"])
        .arg(&venv))?;
    run(Command::new(&python)
        .args([
            "-m",
            "pip",
            "install",
            "--disable-pip-version-check",
            "--no-input",
            "-r",
        ])
        .arg(python_dir().join("requirements.txt"))
        .arg("-c")
        .arg(python_dir().join("constraints.txt")))?;
    write_atomically(&marker, wanted.as_bytes())?;
    note(format_args!(
        "test venv ready in {:.0} s: {}",
        started.elapsed().as_secs_f64(),
        python.display()
    ));
    Ok(python)
}

/// Runs a command to completion; a failure carries the command line and everything it printed.
fn run(command: &mut Command) -> Result<Output, String> {
    command.env("PYTHONDONTWRITEBYTECODE", "1");
    let shown = format!("{command:?}");
    let output = command
        .output()
        .map_err(|e| format!("cannot run {shown}: {e}"))?;
    if output.status.success() {
        Ok(output)
    } else {
        Err(format!(
            "{shown} failed ({})\n--- stdout\n{}--- stderr\n{}",
            output.status,
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        ))
    }
}

/// Writes a temp file beside `path`, then renames it over `path`, so readers never see half a file.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .map_err(|e| format!("cannot create a temp file in {}: {e}", dir.display()))?;
    tmp.write_all(bytes)
        .map_err(|e| format!("cannot write {}: {e}", tmp.path().display()))?;
    tmp.persist(path)
        .map_err(|e| format!("cannot rename onto {}: {e}", path.display()))?;
    Ok(())
}

/// What a checker from `shared/tools/bimcheck/` said.
#[derive(Clone, Debug)]
pub struct CheckOutcome {
    /// The check did not run: no `shared/` or no Python venv outside CI (the reason was printed).
    pub skipped: bool,
    /// The exit code: 0 pass, 1 check failed, 2 setup or usage problem; `None` if killed by a signal.
    pub code: Option<i32>,
    /// Everything the checker printed on stdout (`ERROR where: what` lines, `RESULT: …`).
    pub stdout: String,
    /// Everything the checker printed on stderr.
    pub stderr: String,
}

impl CheckOutcome {
    fn skipped() -> CheckOutcome {
        CheckOutcome {
            skipped: true,
            code: None,
            stdout: String::new(),
            stderr: String::new(),
        }
    }

    /// True when the checker ran and exited 0.
    pub fn passed(&self) -> bool {
        !self.skipped && self.code == Some(0)
    }

    /// The `ERROR …` lines of the output, for asserting on a particular complaint.
    pub fn errors(&self) -> Vec<&str> {
        self.stdout
            .lines()
            .filter(|l| l.starts_with("ERROR"))
            .collect()
    }
}

impl fmt::Display for CheckOutcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.skipped {
            return write!(f, "skipped");
        }
        match self.code {
            Some(code) => writeln!(f, "exit code {code}")?,
            None => writeln!(f, "killed by a signal")?,
        }
        write!(f, "--- stdout\n{}--- stderr\n{}", self.stdout, self.stderr)
    }
}

/// Runs `shared/tools/bimcheck/<script>` with the test venv's Python and `args`.
///
/// Returns a skipped outcome (after printing why) outside CI when `shared/` or Python is missing.
///
/// # Panics
/// When the interpreter cannot be started at all, and under CI whenever the check cannot run.
pub fn bimcheck(script: &str, args: &[&OsStr]) -> CheckOutcome {
    let test = format!("bimcheck {script}");
    let (Some(shared), Some(python)) = (require_shared(&test), require_python(&test)) else {
        return CheckOutcome::skipped();
    };
    let script = shared.join("tools").join("bimcheck").join(script);
    let output = Command::new(&python)
        .arg(&script)
        .args(args)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .unwrap_or_else(|e| panic!("cannot run {} {}: {e}", python.display(), script.display()));
    CheckOutcome {
        skipped: false,
        code: output.status.code(),
        stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
    }
}

/// `check_ifc.py OUT --original ORIGINAL`: the original instances are untouched and the output
/// passes `ifcopenshell.validate` (schema and EXPRESS rules; errors the original had are warnings).
pub fn check_ifc(out: &Path, original: &Path) -> CheckOutcome {
    bimcheck(
        "check_ifc.py",
        &[out.as_os_str(), "--original".as_ref(), original.as_os_str()],
    )
}

/// `check_bcf.py BCFZIP --ifc IFC`: XSD validity, cross references into the IFC, bcf-client load.
pub fn check_bcf(bcfzip: &Path, ifc: &Path) -> CheckOutcome {
    bimcheck(
        "check_bcf.py",
        &[bcfzip.as_os_str(), "--ifc".as_ref(), ifc.as_os_str()],
    )
}

/// `check_schedule.py IFC --export-dir DIR`: 4D consistency, and the ifc4d MS Project / P6 exports
/// kept in `export_dir`.
pub fn check_schedule(ifc: &Path, export_dir: &Path) -> CheckOutcome {
    bimcheck(
        "check_schedule.py",
        &[
            ifc.as_os_str(),
            "--export-dir".as_ref(),
            export_dir.as_os_str(),
        ],
    )
}

/// IfcOpenShell's reading of one IFC file (see `tests/python/ios_bboxes.py`).
#[derive(Clone, Debug, Deserialize)]
pub struct IosBboxes {
    /// The file asked for.
    pub file: String,
    /// The schema IfcOpenShell opened it as (`IFC2X3`, `IFC4`, `IFC4X3_ADD2`).
    pub schema: Option<String>,
    /// The pre-release schema name (`IFC4X3_RC2` …) that was renamed to `IFC4X3_ADD2` to open it.
    #[serde(default)]
    pub schema_renamed_from: Option<String>,
    /// Wall time of open + geometry iteration, single-threaded, on the machine that made the cache.
    pub seconds: f64,
    /// CPU time of the same, less sensitive to a loaded machine; `None` when timed out.
    #[serde(default)]
    pub cpu_seconds: Option<f64>,
    /// IfcProducts that have a body representation: `elements` + `failed`, unless timed out.
    pub n_products: usize,
    /// True when the iteration hit the time limit: `elements` is then partial (never cached).
    #[serde(default)]
    pub timed_out: bool,
    /// One world-coordinate box per product with geometry, sorted by `id`.
    pub elements: Vec<IosElement>,
    /// Products with a body representation that IfcOpenShell could not triangulate.
    pub failed: Vec<IosFailure>,
}

/// One product's world axis-aligned bounding box, in metres.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct IosElement {
    /// STEP instance id (`#id`).
    pub id: u64,
    /// The IfcRoot GlobalId.
    pub global_id: String,
    /// The IFC class, as IfcOpenShell spells it (`IfcWallStandardCase`).
    pub class: String,
    /// Minimum corner (x, y, z).
    pub min: [f64; 3],
    /// Maximum corner (x, y, z).
    pub max: [f64; 3],
}

/// A product with a body that IfcOpenShell produced no geometry for, and why.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct IosFailure {
    /// STEP instance id (`#id`).
    pub id: u64,
    /// The IfcRoot GlobalId, if it has one.
    pub global_id: Option<String>,
    /// The IFC class.
    pub class: String,
    /// IfcOpenShell's error for this product alone.
    pub error: String,
}

impl IosBboxes {
    /// The element with this GlobalId.
    pub fn element(&self, global_id: &str) -> Option<&IosElement> {
        self.elements.iter().find(|e| e.global_id == global_id)
    }

    /// Elements of one IFC class (exact name, e.g. `IfcSlab`).
    pub fn of_class<'a>(&'a self, class: &'a str) -> impl Iterator<Item = &'a IosElement> + 'a {
        self.elements.iter().filter(move |e| e.class == class)
    }

    /// The box around all `elements` chosen by `keep`, or `None` if none is kept.
    pub fn extent(&self, keep: impl Fn(&IosElement) -> bool) -> Option<([f64; 3], [f64; 3])> {
        self.elements
            .iter()
            .filter(|e| keep(e))
            .fold(None, |acc, e| {
                let (mut lo, mut hi) = acc.unwrap_or((e.min, e.max));
                for axis in 0..3 {
                    lo[axis] = lo[axis].min(e.min[axis]);
                    hi[axis] = hi[axis].max(e.max[axis]);
                }
                Some((lo, hi))
            })
    }
}

/// How a set of element boxes agrees with IfcOpenShell's in XY, the corpus README's figure
/// ("lite = ios 107/107": each element's XY box within 5 cm of IfcOpenShell's).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BboxAgreement {
    /// The tolerance used, in metres.
    pub tolerance: f64,
    /// Elements that both sides have a box for.
    pub n_compared: usize,
    /// Of those, the ones whose four XY bounds all lie within `tolerance` of IfcOpenShell's.
    pub n_within: usize,
    /// GlobalIds IfcOpenShell has a box for and the other side has not, sorted.
    pub missing: Vec<String>,
    /// GlobalIds the other side has a box for and IfcOpenShell has not, sorted.
    pub extra: Vec<String>,
    /// Compared elements beyond `tolerance`: (GlobalId, largest XY bound deviation in metres),
    /// worst first.
    pub outliers: Vec<(String, f64)>,
}

impl BboxAgreement {
    /// True when every IfcOpenShell box has a counterpart within the tolerance and nothing is extra.
    pub fn is_complete(&self) -> bool {
        self.missing.is_empty() && self.extra.is_empty() && self.n_within == self.n_compared
    }
}

/// Prints `105/107 within 0.05 m, 2 missing, 0 extra; worst: 2Ab… 0.31 m, …` (at most 5 named).
impl fmt::Display for BboxAgreement {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}/{} within {} m, {} missing, {} extra",
            self.n_within,
            self.n_compared + self.missing.len(),
            self.tolerance,
            self.missing.len(),
            self.extra.len()
        )?;
        for (k, (global_id, deviation)) in self.outliers.iter().take(5).enumerate() {
            let lead = if k == 0 { "; worst: " } else { ", " };
            write!(f, "{lead}{global_id} {deviation:.3} m")?;
        }
        Ok(())
    }
}

/// Compares `ours` (GlobalId, min, max in metres, world) with IfcOpenShell's boxes in XY.
///
/// An element's deviation is the largest of |Δ min x|, |Δ min y|, |Δ max x|, |Δ max y|. GlobalIds
/// are matched exactly; a GlobalId given twice keeps its last box.
pub fn bbox_agreement<'a>(
    ios: &IosBboxes,
    ours: impl IntoIterator<Item = (&'a str, [f64; 3], [f64; 3])>,
    tolerance: f64,
) -> BboxAgreement {
    use std::collections::BTreeMap;
    let mut ours: BTreeMap<&str, ([f64; 3], [f64; 3])> = ours
        .into_iter()
        .map(|(id, lo, hi)| (id, (lo, hi)))
        .collect();
    let mut agreement = BboxAgreement {
        tolerance,
        ..BboxAgreement::default()
    };
    for element in &ios.elements {
        let Some((lo, hi)) = ours.remove(element.global_id.as_str()) else {
            agreement.missing.push(element.global_id.clone());
            continue;
        };
        agreement.n_compared += 1;
        let deviation = [
            lo[0] - element.min[0],
            lo[1] - element.min[1],
            hi[0] - element.max[0],
            hi[1] - element.max[1],
        ]
        .iter()
        .fold(0.0_f64, |worst, d| worst.max(d.abs()));
        if deviation <= tolerance {
            agreement.n_within += 1;
        } else {
            agreement
                .outliers
                .push((element.global_id.clone(), deviation));
        }
    }
    agreement.missing.sort();
    agreement.extra = ours.into_keys().map(str::to_owned).collect();
    agreement
        .outliers
        .sort_by(|a, b| b.1.total_cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
    agreement
}

/// IfcOpenShell's element boxes for `ifc`, from `tests/python/ios_bboxes.py` (300 s limit).
///
/// Cached in `<target>/ios-cache/` under the SHA-256 of the file's and the scripts' bytes, so a
/// rerun costs nothing and a changed script recomputes. Timed-out results are not cached.
///
/// # Errors
/// When the script fails (the message is its stderr), or there is no Python venv outside CI: check
/// [`require_python`] first to skip instead.
pub fn ios_bboxes(ifc: &Path) -> Result<IosBboxes, String> {
    let mut found: IosBboxes =
        reference_json("ios_bboxes.py", ifc, &[], &[], |r: &IosBboxes| !r.timed_out)?;
    found.file = ifc.display().to_string();
    Ok(found)
}

/// An axis-aligned grid for [`ios_blocked_mask`]: cell (i, j) spans
/// `[x + i·cell_size, x + (i+1)·cell_size] × [y + j·cell_size, y + (j+1)·cell_size]`, in metres.
#[derive(Clone, Debug, PartialEq)]
pub struct IosGrid {
    /// World (x, y) of the corner of cell (0, 0).
    pub origin: [f64; 2],
    /// Side of a square cell.
    pub cell_size: f64,
    /// Number of cells along x.
    pub width: usize,
    /// Number of cells along y.
    pub height: usize,
    /// A cell is blocked when the elements cover at least this share of its area (0 < share ≤ 1).
    pub share: f64,
}

/// IfcOpenShell's blocked-cell mask (see `tests/python/ios_grid.py`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct IosMask {
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// `blocked[j][i]` is 1 when cell (i, j) is blocked; row j is y index j.
    pub blocked: Vec<Vec<u8>>,
    /// Listed elements that gave triangles.
    pub n_elements: usize,
    /// Listed GlobalIds that gave no geometry.
    pub no_geometry: Vec<String>,
}

impl IosMask {
    /// True when cell (i, j) is blocked; cells outside the grid are not.
    pub fn is_blocked(&self, i: usize, j: usize) -> bool {
        self.blocked
            .get(j)
            .and_then(|row| row.get(i))
            .is_some_and(|&c| c != 0)
    }

    /// Number of blocked cells.
    pub fn n_blocked(&self) -> usize {
        self.blocked.iter().flatten().filter(|&&c| c != 0).count()
    }
}

/// Draws the mask with `#` blocked and `.` free, the highest y row first (as on a map).
impl fmt::Display for IosMask {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for row in self.blocked.iter().rev() {
            let line: String = row
                .iter()
                .map(|&c| if c != 0 { '#' } else { '.' })
                .collect();
            writeln!(f, "{line}")?;
        }
        Ok(())
    }
}

/// IfcOpenShell's blocked mask of the elements `global_ids` of `ifc` on `grid`, from
/// `tests/python/ios_grid.py`: the union of the XY projections of their triangles, and a cell is
/// blocked when that union covers at least `grid.share` of it. Cached like [`ios_bboxes`], keyed
/// also by the grid and the ids.
///
/// # Errors
/// When the script fails (e.g. a GlobalId that is not an IfcProduct of the file), or there is no
/// Python venv outside CI.
pub fn ios_blocked_mask(
    ifc: &Path,
    grid: &IosGrid,
    global_ids: &[&str],
) -> Result<IosMask, String> {
    let ids_file = tempfile::NamedTempFile::new()
        .map_err(|e| format!("cannot create a temp file for the ids: {e}"))?;
    fs::write(ids_file.path(), global_ids.join("\n"))
        .map_err(|e| format!("cannot write {}: {e}", ids_file.path().display()))?;
    let mut args: Vec<OsString> = [
        "--origin".to_owned(),
        grid.origin[0].to_string(),
        grid.origin[1].to_string(),
        "--cell-size".to_owned(),
        grid.cell_size.to_string(),
        "--width".to_owned(),
        grid.width.to_string(),
        "--height".to_owned(),
        grid.height.to_string(),
        "--share".to_owned(),
        grid.share.to_string(),
        "--ids-file".to_owned(),
    ]
    .map(OsString::from)
    .into();
    args.push(ids_file.path().into());
    // The key holds the grid and the ids themselves, not the temp file's random name.
    let key = format!("{grid:?}\n{}", global_ids.join("\n"));
    reference_json("ios_grid.py", ifc, &args, key.as_bytes(), |_: &IosMask| {
        true
    })
}

/// Runs `tests/python/<script> IFC ARGS…` and parses its JSON, through the cache.
///
/// The cache key is the SHA-256 of the IFC bytes, the script's bytes, the scripts' shared module
/// `ios_common.py` and `extra_key` (whatever else the result depends on). Only results for which
/// `cacheable` holds are stored.
fn reference_json<T: DeserializeOwned>(
    script: &str,
    ifc: &Path,
    args: &[OsString],
    extra_key: &[u8],
    cacheable: impl Fn(&T) -> bool,
) -> Result<T, String> {
    let script_path = python_dir().join(script);
    let mut hasher = Sha256::new();
    for path in [ifc, &script_path, &python_dir().join("ios_common.py")] {
        let bytes = fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        hasher.update((bytes.len() as u64).to_le_bytes());
        hasher.update(&bytes);
    }
    hasher.update(extra_key);
    let cache_dir = target_dir().join("ios-cache");
    let cached = cache_dir.join(format!("{}.json", hex(&hasher.finalize())));
    if let Ok(text) = fs::read_to_string(&cached) {
        // A cache entry that no longer parses (e.g. the struct grew a field) is recomputed.
        if let Ok(found) = serde_json::from_str(&text) {
            return Ok(found);
        }
    }

    let Some(python) = python() else {
        return Err(format!(
            "no Python venv to run {script} on {}",
            ifc.display()
        ));
    };
    let output = run(Command::new(&python).arg(&script_path).arg(ifc).args(args))?;
    let text = String::from_utf8_lossy(&output.stdout);
    let found: T = serde_json::from_str(&text).map_err(|e| {
        format!(
            "{script} {}: unexpected output ({e}): {text:.300}",
            ifc.display()
        )
    })?;
    if cacheable(&found) {
        fs::create_dir_all(&cache_dir)
            .map_err(|e| format!("cannot create {}: {e}", cache_dir.display()))?;
        write_atomically(&cached, text.as_bytes())?;
    }
    Ok(found)
}

/// The property sets IfcOpenShell reads on the elements `global_ids` of `ifc`
/// (`tests/python/ios_psets.py`, `ifcopenshell.util.element.get_psets`), as
/// `{GlobalId: {pset: {property: value}}}`, values in the file's own units. Not cached: the files
/// asked about are the tests' own fresh outputs.
///
/// # Errors
/// When the script fails (e.g. an unknown GlobalId), or there is no Python venv outside CI.
pub fn ios_psets(ifc: &Path, global_ids: &[&str]) -> Result<serde_json::Value, String> {
    let Some(python) = python() else {
        return Err(format!(
            "no Python venv to read the psets of {}",
            ifc.display()
        ));
    };
    let output = run(Command::new(&python)
        .arg(python_dir().join("ios_psets.py"))
        .arg(ifc)
        .args(global_ids))?;
    serde_json::from_slice(&output.stdout)
        .map_err(|e| format!("ios_psets.py {}: unexpected output ({e})", ifc.display()))
}
