//! Test fixtures: a small builder for [`Product`] values, so the site layer can be tested
//! without an IFC reader.

use std::collections::BTreeMap;

use geo::{LineString, MultiPolygon, Polygon};

use crate::ifc::{Classification, EntityId, Product, PropertyValue, Shape, ShapeSource};

/// Builds a [`Product`] with a fluent API: `product("IfcWall").name("W1").rect(0., 0., 10., 1.)`.
pub struct ProductBuilder(Product);

/// The supertypes the tests need, nearest first; unknown classes get `IfcProduct, IfcRoot`.
fn class_path(class: &str) -> Vec<String> {
    let chain: &[&str] = match class {
        "IfcWall" | "IfcSlab" | "IfcColumn" | "IfcDoor" | "IfcRailing" | "IfcBeam"
        | "IfcCourse" | "IfcPavement" | "IfcKerb" => {
            &["IfcBuiltElement", "IfcBuildingElement", "IfcElement"]
        }
        "IfcBuildingElementProxy" => &["IfcBuiltElement", "IfcBuildingElement", "IfcElement"],
        "IfcTransportElement" => &["IfcElement"],
        "IfcGeographicElement" => &["IfcElement"],
        "IfcGeotechnicalStratum" => &["IfcGeotechnicalElement", "IfcElement"],
        "IfcEarthworksCut" => &[
            "IfcFeatureElementSubtraction",
            "IfcFeatureElement",
            "IfcElement",
        ],
        "IfcOpeningElement" => &[
            "IfcFeatureElementSubtraction",
            "IfcFeatureElement",
            "IfcElement",
        ],
        "IfcVirtualElement" => &["IfcElement"],
        "IfcSite" | "IfcBuilding" | "IfcBuildingStorey" => {
            &["IfcSpatialStructureElement", "IfcSpatialElement"]
        }
        "IfcRoad" => &[
            "IfcFacility",
            "IfcSpatialStructureElement",
            "IfcSpatialElement",
        ],
        "IfcSpatialZone" | "IfcSpace" => &["IfcSpatialElement"],
        _ => &[],
    };
    std::iter::once(class)
        .chain(chain.iter().copied())
        .chain(["IfcProduct", "IfcObject", "IfcObjectDefinition", "IfcRoot"])
        .map(str::to_string)
        .collect()
}

/// Starts a product of `class` with an empty shape and a GlobalId derived from a counter.
pub fn product(class: &str) -> ProductBuilder {
    use std::sync::atomic::{AtomicU32, Ordering};
    static NEXT: AtomicU32 = AtomicU32::new(100);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    ProductBuilder(Product {
        id: EntityId(n),
        class: class.to_string(),
        class_path: class_path(class),
        global_id: format!("{n:0>22}"),
        name: None,
        long_name: None,
        description: None,
        object_type: None,
        predefined_type: None,
        property_sets: BTreeMap::new(),
        classifications: Vec::new(),
        materials: Vec::new(),
        parent: None,
        shape: Shape {
            footprint: MultiPolygon(Vec::new()),
            z_range: None,
            origin: None,
            triangles: Vec::new(),
            source: ShapeSource::None,
        },
    })
}

impl ProductBuilder {
    /// Sets `Name`.
    pub fn name(mut self, name: &str) -> Self {
        self.0.name = Some(name.to_string());
        self
    }
    /// Sets the STEP id and GlobalId.
    pub fn id(mut self, id: u32, global_id: &str) -> Self {
        self.0.id = EntityId(id);
        self.0.global_id = global_id.to_string();
        self
    }
    /// Sets `ObjectType`.
    pub fn object_type(mut self, t: &str) -> Self {
        self.0.object_type = Some(t.to_string());
        self
    }
    /// Sets `PredefinedType`.
    pub fn predefined(mut self, t: &str) -> Self {
        self.0.predefined_type = Some(t.to_string());
        self
    }
    /// Adds a property.
    pub fn prop(mut self, pset: &str, name: &str, value: PropertyValue) -> Self {
        self.0
            .property_sets
            .entry(pset.to_string())
            .or_default()
            .insert(name.to_string(), value);
        self
    }
    /// Adds a classification reference.
    pub fn classification(mut self, code: &str) -> Self {
        self.0.classifications.push(Classification {
            system: Some("Uniclass 2015".to_string()),
            code: code.to_string(),
            name: None,
        });
        self
    }
    /// Sets the z range.
    pub fn z(mut self, lo: f64, hi: f64) -> Self {
        self.0.shape.z_range = Some((lo, hi));
        self
    }
    /// Sets the placement origin.
    pub fn origin(mut self, x: f64, y: f64, z: f64) -> Self {
        self.0.shape.origin = Some([x, y, z]);
        if self.0.shape.source == ShapeSource::None {
            self.0.shape.source = ShapeSource::PlacementPoint;
        }
        self
    }
    /// Adds an axis-aligned rectangle to the footprint.
    pub fn rect(self, x0: f64, y0: f64, x1: f64, y1: f64) -> Self {
        self.polygon(&[(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
    }
    /// Adds a polygon (exterior ring, counter-clockwise) to the footprint.
    pub fn polygon(mut self, ring: &[(f64, f64)]) -> Self {
        let mut coords: Vec<(f64, f64)> = ring.to_vec();
        coords.push(ring[0]);
        self.0
            .shape
            .footprint
            .0
            .push(Polygon::new(LineString::from(coords), Vec::new()));
        self.0.shape.source = ShapeSource::Mesh;
        if self.0.shape.z_range.is_none() {
            self.0.shape.z_range = Some((0.0, 3.0));
        }
        self
    }
    /// A terrain surface z = f(x, y) triangulated on a regular lattice of `step` metres over
    /// the rectangle; the footprint becomes the rectangle.
    pub fn surface(
        mut self,
        x0: f64,
        y0: f64,
        x1: f64,
        y1: f64,
        step: f64,
        f: impl Fn(f64, f64) -> f64,
    ) -> Self {
        let nx = ((x1 - x0) / step).round() as usize;
        let ny = ((y1 - y0) / step).round() as usize;
        let pt = |i: usize, j: usize| {
            let (x, y) = (x0 + i as f64 * step, y0 + j as f64 * step);
            [x, y, f(x, y)]
        };
        for j in 0..ny {
            for i in 0..nx {
                let (a, b, c, d) = (pt(i, j), pt(i + 1, j), pt(i + 1, j + 1), pt(i, j + 1));
                self.0.shape.triangles.push([a, b, c]);
                self.0.shape.triangles.push([a, c, d]);
            }
        }
        let zs: Vec<f64> = self
            .0
            .shape
            .triangles
            .iter()
            .flatten()
            .map(|p| p[2])
            .collect();
        let lo = zs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = zs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        self = self.rect(x0, y0, x1, y1);
        self.0.shape.z_range = Some((lo, hi));
        self
    }
    /// Sets the parent spatial element.
    pub fn parent(mut self, id: u32) -> Self {
        self.0.parent = Some(EntityId(id));
        self
    }
    /// The product.
    pub fn build(self) -> Product {
        self.0
    }
}
