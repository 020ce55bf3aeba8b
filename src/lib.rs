//! sitefleet: from a construction-site IFC model to conflict-free machine schedules.
//!
//! The pipeline runs one way, and the modules follow it:
//!
//! 1. [`ifc`] opens an IFC file (IFC2X3, IFC4, IFC4X3) and answers questions about it in metres,
//!    in world coordinates.
//! 2. [`site`] maps the products through an editable rules file and rasterises them into a grid of
//!    weighted layers (roughness, slope, safety, danger) with logistic points.
//! 3. [`plan`] plans conflict-free paths for a fleet of machines with Conflict-Based Search.
//! 4. [`advise`] measures which layout changes and which machines matter, by re-planning.
//! 5. [`export`] writes BCF issues, the IFC with a 4D schedule appended, timetables and a report.
//! 6. [`pipeline`] runs those as stages that read and write the documented stage files
//!    (grid.json, plan.json, advice.json), so each can be re-run alone.
//!
//! A module uses only modules above it in this list; [`cli`] sits on top of all of them, and
//! [`atomic`] (atomic file writes) serves every layer that writes files.
#![deny(missing_docs)]

pub mod advise;
pub mod atomic;
pub mod cli;
pub mod export;
pub mod ifc;
pub mod pipeline;
pub mod plan;
pub mod site;
