//! What the IFC layer hands to the rest of sitefleet: one [`Product`] per IfcProduct, in metres.
//!
//! These are plain data types. The reading code fills them; `site` consumes them without ever
//! seeing STEP. Coordinates are world (project engineering) coordinates in metres: every
//! placement chain has been applied and the length unit converted.

use std::collections::BTreeMap;

use geo::MultiPolygon;

/// A STEP instance name, the `N` of `#N`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
pub struct EntityId(pub u32);

impl std::fmt::Display for EntityId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "#{}", self.0)
    }
}

/// One IfcProduct (element, spatial element, zone, …) with everything the site rules may match on.
#[derive(Clone, Debug)]
pub struct Product {
    /// The STEP id.
    pub id: EntityId,
    /// The entity class as the schema spells it, e.g. `IfcBuildingElementProxy`.
    pub class: String,
    /// The class followed by all its supertypes, nearest first, ending in `IfcRoot`.
    pub class_path: Vec<String>,
    /// The 22-character IFC GlobalId.
    pub global_id: String,
    /// `Name`, decoded from STEP string escapes.
    pub name: Option<String>,
    /// `LongName` of spatial elements.
    pub long_name: Option<String>,
    /// `Description`.
    pub description: Option<String>,
    /// `ObjectType`.
    pub object_type: Option<String>,
    /// `PredefinedType` as its enum text without dots, e.g. `PAVING`; `None` for `$`.
    pub predefined_type: Option<String>,
    /// Property and quantity sets by name, including those inherited from the type object.
    pub property_sets: BTreeMap<String, BTreeMap<String, PropertyValue>>,
    /// Classification references (IfcRelAssociatesClassification).
    pub classifications: Vec<Classification>,
    /// Material names (IfcRelAssociatesMaterial, layer sets and constituents flattened).
    pub materials: Vec<String>,
    /// The spatial element that contains or aggregates this one, if any.
    pub parent: Option<EntityId>,
    /// Where the footprint came from and how much to trust it.
    pub shape: Shape,
}

impl Product {
    /// Whether the product's class is `class` or one of its subtypes (case-insensitive).
    pub fn is_a(&self, class: &str) -> bool {
        self.class_path
            .iter()
            .any(|c| c.eq_ignore_ascii_case(class))
    }
}

/// A single property value, decoded from its IfcValue select.
#[derive(Clone, Debug, PartialEq)]
pub enum PropertyValue {
    /// IfcLabel, IfcText, IfcIdentifier and the like.
    Text(String),
    /// Any real-valued measure. Length measures are converted to metres.
    Real(f64),
    /// IfcInteger, IfcCountMeasure.
    Integer(i64),
    /// IfcBoolean, IfcLogical (`UNKNOWN` becomes `None` at the list level).
    Bool(bool),
    /// An IfcPropertyEnumeratedValue or list value.
    List(Vec<PropertyValue>),
}

/// One classification reference, e.g. Uniclass 2015 `TE_30_10_10_89`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Classification {
    /// The classification system's name, e.g. `Uniclass 2015`, when the file says.
    pub system: Option<String>,
    /// The code (`Identification` in IFC4, `ItemReference` in IFC2X3).
    pub code: String,
    /// The reference's name, e.g. `Tower cranes`.
    pub name: Option<String>,
}

/// The product's extent in world XY and Z, in metres.
#[derive(Clone, Debug)]
pub struct Shape {
    /// The XY footprint: the union of the projected mesh triangles (holes kept), or a cruder
    /// polygon when [`Shape::source`] says so. Empty when nothing at all could be found.
    pub footprint: MultiPolygon<f64>,
    /// Lowest and highest Z of the geometry, or of the placement point.
    pub z_range: Option<(f64, f64)>,
    /// The world position of the product's placement origin.
    pub origin: Option<[f64; 3]>,
    /// Triangles of surface-like geometry (terrain), world coordinates in metres.
    pub triangles: Vec<[[f64; 3]; 3]>,
    /// How the footprint was obtained.
    pub source: ShapeSource,
}

/// How a product's footprint was obtained, from best to crudest.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeSource {
    /// Projected triangles of the full mesh.
    Mesh,
    /// An IfcBoundingBox representation or the mesh of a simpler representation.
    BoundingBox,
    /// The XY hull of the vertices reachable from the representation.
    VertexProjection,
    /// Only the placement point is known; the footprint is empty.
    PlacementPoint,
    /// The product has no representation at all (spatial containers, abstract zones).
    None,
}
