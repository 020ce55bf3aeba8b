//! The whole job as library calls: import, plan, advise and export, each a function that reads
//! and writes the documented stage files, so any stage can be re-run on its own.
//!
//! Stages and their files (docs/formats.md):
//!
//! 1. [`import`]: the model and the rules → a [`SiteGrid`], written as `grid.json`, `grid.map`,
//!    `mapping.csv` and `grid.png` ([`crate::site::write_all`]).
//! 2. [`plan()`]: `grid.json` and the fleet file → a [`Planned`] fleet, written as `plan.json`
//!    ([`PlanFile`]).
//! 3. [`advise()`]: the grid and the fleet → an [`Advice`], written as `advice.json` and
//!    `conflicts.json`, read back as an [`AdviceFile`].
//! 4. [`export()`]: the model, `grid.json`, the fleet, `plan.json` and `advice.json` → the
//!    timetables, the IFC with the 4D schedule appended, the BCF archive and the report.
//!
//! `sitefleet run` calls the four in a row and hands each stage what the previous one wrote,
//! read back from its file, so its exports are byte for byte what `sitefleet export` writes from
//! the same directory. The CLI adds only arguments, progress, printing and exit codes.
//!
//! This module sits on top of the chain ifc → site → plan → advise → export and may use all of
//! them; nothing below uses it.

mod error;
mod export;
mod files;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use time::PrimitiveDateTime;
use time::format_description::well_known::Rfc3339;

pub use error::PipelineError;
pub use export::{ConflictSource, ExportInputs, conflicts, export};
pub use files::{
    ADVICE_FILE, AdviceFile, CONFLICTS_FILE, CellConflictCount, ChangeFile, ElementFile, GainFile,
    HeldBack, MachinePlan, MeasurementFile, PLAN_FILE, PLAN_FORMAT, PLAN_VERSION,
    PhaseConflictCounts, PlanFile, PlanStats, SuggestionFile, write_advice,
};

use crate::advise::{self, Advice, AdviseError};
use crate::ifc::Model;
use crate::plan::realtime::{self, RealtimeOptions};
use crate::plan::{self, Halt, HaltReason, Instance, Options, PlanError};
use crate::site::{Fleet, ImportOptions, Rules, SiteGrid, Trip};

/// The sample `sitefleet run` uses when no model is given.
pub const DEFAULT_SAMPLE: &str = "open_site";

/// A model read and rasterised.
pub struct Imported {
    /// The model, kept for the write-back and the BCF references.
    pub model: Model,
    /// Its site grid.
    pub grid: SiteGrid,
    /// The model's and the grid's warnings, as text.
    pub warnings: Vec<String>,
}

/// Reads `model_path` and builds its site grid under `rules`, with cells of `cell_size` metres
/// (default: the rules file's). The grid's north comes from the model's IfcMapConversion.
///
/// # Errors
/// [`PipelineError::Ifc`] when the model cannot be read, [`PipelineError::Grid`] when no grid
/// can be built.
pub fn import(
    model_path: &Path,
    rules: &Rules,
    cell_size: Option<f64>,
) -> Result<Imported, PipelineError> {
    let model = Model::open(model_path)?;
    let options = ImportOptions {
        cell_size,
        // The map's north in engineering axes: IfcMapConversion rotates the engineering X axis by
        // `rotation` counter-clockwise from east, so north lies at -rotation from +y.
        true_north_deg: model
            .georef()
            .and_then(|g| g.map_conversion.as_ref())
            .map(|m| -m.rotation.to_degrees()),
    };
    let grid = SiteGrid::build(model.products(), rules, &options).map_err(|source| {
        PipelineError::Grid {
            path: model_path.to_path_buf(),
            source,
        }
    })?;
    let warnings = model
        .warnings()
        .iter()
        .map(ToString::to_string)
        .chain(grid.warnings.iter().cloned())
        .collect();
    Ok(Imported {
        model,
        grid,
        warnings,
    })
}

/// How [`plan()`] plans.
#[derive(Clone, Copy, Debug)]
pub struct PlanSettings {
    /// The planner's wall-clock budget.
    pub deadline: Duration,
    /// `Some(W)`: bounded-suboptimal CBS (sum of costs at most W × the lower bound) for the whole
    /// deadline, deterministic when it finishes; `None`: the real-time planner.
    pub suboptimality: Option<f64>,
}

/// A complete plan and how it was found.
pub struct Planned {
    /// The paths, one per trip, and the search statistics.
    pub plan: plan::Plan,
    /// Machines the real-time planner planned after the others, with its reason for each.
    pub held_back: Vec<(usize, String)>,
    /// Wall-clock seconds of planning.
    pub planning_s: f64,
}

/// Plans `instance` within `settings.deadline`: with a suboptimality bound, focal CBS for the
/// whole deadline; otherwise the real-time planner (optimal CBS for a share of the deadline,
/// then the paper's strategies, LaCAM and anytime LNS), which always answers in time.
///
/// # Errors
/// [`PlanError::Halted`] when no complete plan is found within the deadline; the instance's own
/// errors (a goal cut off from its start) otherwise.
pub fn plan(instance: &Instance, settings: &PlanSettings) -> Result<Planned, PlanError> {
    let started = Instant::now();
    if let Some(w) = settings.suboptimality {
        let options = Options::default()
            .with_halt(Halt::after(settings.deadline))
            .with_suboptimality(w);
        let plan = plan::solve(instance, &options)?;
        return Ok(Planned {
            plan,
            held_back: Vec::new(),
            planning_s: started.elapsed().as_secs_f64(),
        });
    }
    let answer = realtime::solve(
        instance,
        &RealtimeOptions::default().with_deadline(settings.deadline),
    )?;
    if !answer.complete {
        return Err(PlanError::Halted {
            reason: HaltReason::Deadline,
            lower_bound: answer.plan.lower_bound,
            upper_bound: None,
            runtime_s: answer.runtime_s,
            stats: None,
        });
    }
    let held_back = answer
        .outcomes
        .iter()
        .enumerate()
        .filter(|(_, o)| o.outcome != realtime::Outcome::Planned)
        .map(|(i, o)| (i, o.reason.clone()))
        .collect();
    Ok(Planned {
        plan: answer.plan,
        held_back,
        planning_s: started.elapsed().as_secs_f64(),
    })
}

/// The advice on a site with the advisor's default budget, measured optimally or, with
/// `suboptimality`, bounded-suboptimal.
///
/// # Errors
/// [`AdviseError`] when the current layout cannot be planned within the budget.
pub fn advise(
    grid: &SiteGrid,
    fleet: &Fleet,
    trips: &[Trip],
    suboptimality: Option<f64>,
) -> Result<Advice, AdviseError> {
    let mut settings = advise::Settings::default();
    if let Some(w) = suboptimality {
        settings.options = settings.options.with_suboptimality(w);
    }
    advise::advise_site(grid, fleet, trips, &settings)
}

/// How a plan was found, as the outputs name it.
pub fn solver_name(is_optimal: bool, soc: u64, lower_bound: u64) -> String {
    if is_optimal {
        "CBS, optimal".into()
    } else {
        let bound = soc as f64 / lower_bound.max(1) as f64;
        format!("within {bound:.3} × the lower bound")
    }
}

/// The fleet file: the one given, else `MODEL.fleet.toml` beside the model; it must exist.
///
/// # Errors
/// [`PipelineError::Invalid`] naming the missing file.
pub fn fleet_file(given: Option<&Path>, model: &Path) -> Result<PathBuf, PipelineError> {
    let fleet = given.map_or_else(|| model.with_extension("fleet.toml"), Path::to_path_buf);
    if !fleet.is_file() {
        return Err(PipelineError::invalid(
            &fleet,
            "no such fleet file (pass one with --fleet FILE; docs/fleet.md describes the format)",
        ));
    }
    Ok(fleet)
}

/// `ifc_samples/NAME.ifc`, in the working directory or in the source tree this crate was built
/// from.
///
/// # Errors
/// [`PipelineError::Invalid`] when neither exists.
pub fn sample_path(name: &str) -> Result<PathBuf, PipelineError> {
    let file = format!("{name}.ifc");
    let here = Path::new("ifc_samples").join(&file);
    let built = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("ifc_samples")
        .join(&file);
    [here, built.clone()]
        .into_iter()
        .find(|p| p.is_file())
        .ok_or_else(|| {
            PipelineError::invalid(
                built,
                format!("no sample {name:?} (the samples are listed in ifc_samples/README.md)"),
            )
        })
}

/// The fleet's time zero as local time (the offset only says which local time it is).
///
/// # Errors
/// [`PipelineError::Invalid`] when `project_start` is missing or not RFC 3339.
pub fn project_start(fleet: &Fleet) -> Result<PrimitiveDateTime, PipelineError> {
    let text = fleet.project_start.as_deref().ok_or_else(|| {
        PipelineError::invalid(
            &fleet.path,
            "project_start is missing (RFC 3339, e.g. 2027-03-01T07:00:00+01:00)",
        )
    })?;
    let at = time::OffsetDateTime::parse(text, &Rfc3339).map_err(|e| {
        PipelineError::invalid(
            &fleet.path,
            format!("project_start {text:?} is not RFC 3339: {e}"),
        )
    })?;
    Ok(PrimitiveDateTime::new(at.date(), at.time()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solver_names_say_optimal_or_the_bound() {
        assert_eq!(solver_name(true, 10, 10), "CBS, optimal");
        assert_eq!(solver_name(false, 12, 10), "within 1.200 × the lower bound");
        // A zero bound (an empty fleet) must not divide by zero.
        assert_eq!(solver_name(false, 3, 0), "within 3.000 × the lower bound");
    }

    #[test]
    fn a_missing_fleet_file_is_named() {
        let err = fleet_file(None, Path::new("/no/such/site.ifc")).unwrap_err();
        assert!(
            err.to_string().contains("/no/such/site.fleet.toml"),
            "{err}"
        );
        assert!(!err.is_internal());
    }

    #[test]
    fn project_start_must_be_rfc3339() {
        let mut fleet = Fleet {
            path: "f.toml".into(),
            project_start: Some("2027-03-01 07:00".into()),
            machines: Vec::new(),
        };
        let err = project_start(&fleet).unwrap_err();
        assert!(
            err.to_string().starts_with("f.toml: project_start"),
            "{err}"
        );
        fleet.project_start = Some("2027-03-01T07:00:00+01:00".into());
        let start = project_start(&fleet).unwrap();
        assert_eq!(start.to_string(), "2027-03-01 7:00:00.0");
    }
}
