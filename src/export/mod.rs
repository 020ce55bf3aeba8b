//! Exports: everything sitefleet hands back to the coordinator.
//!
//! One file (or folder) per format: [`bcf`] writes BCF 2.1 / 3.0 issue archives. The IFC write-back
//! with a 4D schedule, the CSV/JSON timetables and the HTML report follow (issues 6 and 7).
//!
//! Invariants: every file is written atomically through [`write_atomic`] (a temporary file in
//! the target directory, then a rename), so a failed export never leaves a half-written file and
//! never touches the input model.

pub mod bcf;
mod error;
mod fs;
pub mod ifc;
pub mod report;

pub use error::ExportError;
pub use fs::write_atomic;
