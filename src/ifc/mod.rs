//! The IFC reading layer: opens a STEP file and answers questions about it in metres.
//!
//! Main types: [`Model`] (one opened file: schema, units, georeferencing, products, warnings,
//! entity access), [`Product`] (what `site` consumes), [`Entity`]/[`Attribute`] (raw decoded
//! instances), [`Relations`] (inverse indexes), [`IfcError`] and [`Warning`].
//!
//! Where things live: `model.rs` (syntax check, record index, entity access), `units.rs`,
//! `georef.rs`, `relations.rs` (psets, containment, classification, materials), `footprint.rs`
//! (products and their shapes), `step.rs` (the only file naming the `ifc-lite` crates).
//!
//! Invariants: every length leaving this module is in metres, in world (project engineering)
//! coordinates; opening never panics on input; soft problems are [`Warning`]s naming their entity.
//!
//! ```no_run
//! use sitefleet::ifc::Model;
//! let model = Model::open(std::path::Path::new("ifc_samples/site.ifc"))?;
//! println!("{:?} in {}", model.schema(), model.length_unit().name);
//! for product in model.products() {
//!     println!("{} {} {:?}", product.id, product.class, product.shape.z_range);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod entity;
mod error;
mod footprint;
mod georef;
mod model;
mod outline;
mod parallel;
mod product;
mod relations;
mod step;
mod units;
pub mod write;

pub use entity::{Attribute, Entity};
pub use error::{IfcError, Location, Warning, WarningKind};
pub use footprint::COORDINATE_LIMIT;
pub use georef::{Georef, MapConversion, SiteReference};
pub use model::{Model, Schema};
pub use parallel::worker_threads;
pub use product::{Classification, EntityId, Product, PropertyValue, Shape, ShapeSource};
pub use relations::Relations;
pub use units::LengthUnit;
