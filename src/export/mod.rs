//! Exports: BCF issues, the IFC with a 4D schedule appended, CSV/JSON timetables and the report.
//!
//! Not built yet (issue 6); this module is the place for it.
