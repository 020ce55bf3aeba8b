//! The IFC reading layer: opens a STEP file and answers questions about it in metres.

mod product;
pub mod write;

pub use product::{Classification, EntityId, Product, PropertyValue, Shape, ShapeSource};
