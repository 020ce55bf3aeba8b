//! Exports: everything sitefleet hands back to the coordinator.
//!
//! One file (or folder) per format: [`bcf`] writes BCF 2.1 / 3.0 issue archives, [`ifc`] appends
//! property sets and a 4D schedule to the original model, [`timetable`] writes the CSV/JSON
//! timetables with per-machine KPIs, [`report`] the self-contained HTML report.
//!
//! Invariants: every file is written atomically through [`write_atomic`] (a temporary file in
//! the target directory, then a rename), so a failed export never leaves a half-written file and
//! never touches the input model.

pub mod bcf;
mod error;
mod fs;
pub mod ifc;
pub mod report;
pub mod timetable;

pub use error::ExportError;
pub use fs::write_atomic;
