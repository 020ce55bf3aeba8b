//! Advice: conflict hotspots and troublemaker machines, each suggestion measured by re-planning.
//!
//! Not built yet (issue 5); this module is the place for it.
