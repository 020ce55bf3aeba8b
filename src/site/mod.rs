//! The site grid: rules that map IFC products to roles, and the weighted layers they rasterise into.
//!
//! Not built yet (issue 3); this module is the place for it.
