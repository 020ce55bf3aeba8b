//! The site grid: rules that map IFC products to roles, and the weighted layers they rasterise into.
//!
//! Main types:
//! - [`Rules`] (`rules.rs`): the validated rules file (`rules/default.toml` built in), which
//!   decides a [`Role`] for every [`crate::ifc::Product`] and records why.
//! - [`SiteGrid`] (`grid.rs`): [`SiteGrid::build`] maps and rasterises the products into
//!   [`Layers`] (`layers.rs`: roughness, slope, safety, danger, blocked), places the
//!   [`LogisticPoint`]s (`logistics.rs`) and keeps one [`MappingRecord`] per product.
//!   [`SiteGrid::step_costs`] gives the planner its integer costs.
//! - `danger.rs`: the paper's g3 penalty around [`DangerObject`]s, found with an `rstar` tree.
//! - [`geometry`]: exact polygon/cell overlap, supercover lines, the triangulated [`geometry::Terrain`].
//! - [`Fleet`] (`fleet.rs`): the fleet file and its resolution to distinct start/goal cells.
//! - `output.rs` and `picture.rs`: `grid.json`, `grid.map`, `mapping.csv`, `grid.png`.
//!
//! Invariants: never sees STEP (only [`crate::ifc::Product`] values) and never uses `plan`,
//! `advise` or `export`; deterministic (no randomness, ties broken by cell index); never panics
//! on input: bad rules, fleet files and impossible sites are [`SiteError`]s naming the line,
//! product or cell.
//!
//! ```
//! use sitefleet::site::{ImportOptions, Rules, SiteGrid};
//! let rules = Rules::builtin();
//! // No products: nothing to lay a grid over.
//! assert!(SiteGrid::build(&[], &rules, &ImportOptions::default()).is_err());
//! ```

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
    GRID_JSON_VERSION, grid_json, load_grid_json, mapping_csv, movingai_map, read_grid_json,
    write_all, write_atomic,
};
pub use picture::{render_png, render_png_highlighting};
pub use rules::{
    DEFAULT_RULES, Decision, GridConfig, Ground, LayerValues, MatchContext, Role, Rule, RuleParams,
    Rules, Weights,
};
