//! The site grid: rules that map IFC products to roles, and the weighted layers they rasterise into.
//!
//! Main types: [`Rules`] (the validated rules file, `rules.rs`) decides a [`Role`] for every
//! [`crate::ifc::Product`] and says why.
//!
//! Invariants: never sees STEP (only [`crate::ifc::Product`] values); deterministic; never
//! panics on input.

mod danger;
mod error;
mod fleet;
pub mod geometry;
mod grid;
mod layers;
mod logistics;
mod output;
mod picture;
mod rules;
#[cfg(test)]
mod testutil;

pub use danger::{DangerObject, cell_distance, danger_field};
pub use error::SiteError;
pub use fleet::{Fleet, Machine, Shift, Trip};
pub use grid::{ImportOptions, MAX_CELLS, MappingRecord, SiteGrid};
pub use layers::{Blocked, Layers};
pub use logistics::LogisticPoint;
pub use output::{
    GRID_JSON_VERSION, grid_json, mapping_csv, movingai_map, write_all, write_atomic,
};
pub use picture::render_png;
pub use rules::{
    DEFAULT_RULES, Decision, GridConfig, Ground, LayerValues, MatchContext, Role, Rule, RuleParams,
    Rules, Weights,
};
