//! The visual report: one self-contained HTML page a coordinator opens or attaches to an e-mail.
//!
//! [`render_html`] turns a [`ReportData`] into the page; [`write_report`] checks the data and
//! writes it atomically. The page carries the data as JSON in a
//! `<script type="application/json">` element and draws it with inline JavaScript into SVG: the
//! site grid with its layers, logistic points, scale bar and north arrow; the machines animated
//! step by step; the conflict heat map and the troublemakers chart; the suggestions with their
//! measured effects and BCF topic GUIDs; and the sortable timetable. The page, its style sheet
//! and its script live beside this file (`page.html`, `report.css`, `report.js`) and are compiled
//! in, so the output needs no network, no CDN and no font download.
//!
//! Time convention: the slider moves in plan steps. At step `t` every machine is drawn in
//! `path[t]` (its last cell once its path has ended) and its clock reads
//! `project_start + t × step_seconds` of its own; the headline clock shows the latest of those,
//! the time of the machine with the longest step. `report.html#t=5` opens at step 5.
//!
//! For tests and tools the page exposes what it drew: every machine marker is an SVG `circle`
//! with `data-machine`, `data-cell-x` and `data-cell-y`, the element `#timeline` carries
//! `data-step` and `data-clock`, and `window.sitefleetReport.seek(t)` moves the animation.
//!
//! ```
//! use sitefleet::export::report::{GridView, MachineView, ReportData, render_html};
//!
//! let data = ReportData {
//!     title: "yard.ifc — 1 machine".into(),
//!     grid: GridView {
//!         width: 3,
//!         height: 2,
//!         cell_size_m: 5.0,
//!         blocked: vec![false; 6],
//!         ..GridView::default()
//!     },
//!     machines: vec![MachineView {
//!         id: "</script>".into(),
//!         kind: "dumper".into(),
//!         path: vec![[0, 0], [1, 0], [2, 1]],
//!         step_seconds: 4.0,
//!         ..MachineView::default()
//!     }],
//!     project_start: "2027-03-01T07:00:00".into(),
//!     ..ReportData::default()
//! };
//! assert_eq!(data.check(), Ok(()));
//! let page = render_html(&data);
//! assert!(page.contains(r#"\u003c/script\u003e"#), "the id is escaped inside the JSON");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Invariants: rendering is pure and deterministic (same data, same bytes); no text from the
//! data can end the JSON script element or inject markup, because `<`, `>` and `&` are written
//! as JSON `\u` escapes and the title is HTML-escaped.

mod data;
mod render;

use std::path::Path;

pub use data::{
    CellConflicts, ConflictCounts, ConflictView, Effect, GridView, Layer, MachineConflicts,
    MachineKpi, MachineView, PointView, ReportData, SuggestionView,
};
pub use render::render_html;

use super::{ExportError, write_atomic};

/// Checks `data` ([`ReportData::check`]) and writes its report to `path`, atomically.
///
/// # Errors
/// [`ExportError::Invalid`] naming the first inconsistency in `data`; [`ExportError::Io`] when
/// the file cannot be written (nothing is left behind then).
pub fn write_report(path: &Path, data: &ReportData) -> Result<(), ExportError> {
    data.check().map_err(|reason| ExportError::Invalid {
        path: path.to_path_buf(),
        reason,
    })?;
    write_atomic(path, render_html(data).as_bytes())
}

#[cfg(test)]
mod tests;
