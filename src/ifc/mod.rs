//! The IFC reading layer: opens a STEP file and answers questions about it in metres.

mod product;

pub use product::{Classification, EntityId, Product, PropertyValue, Shape, ShapeSource};
