//! A synthetic 5 km × 5 km site for `bench import --site`: 500 × 500 cells of 10 m, 2,000
//! products and a 20,000-triangle terrain, built in memory (there is no IFC file to parse) from
//! a fixed seed, so every run rasterises the same products.

use std::collections::BTreeMap;

use geo::{LineString, MultiPolygon, Polygon};

use crate::ifc::{EntityId, Product, PropertyValue, Shape, ShapeSource};

/// A small deterministic generator (64-bit LCG, Knuth's constants).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn product(
    n: u32,
    class: &str,
    supers: &[&str],
    name: &str,
    footprint: Vec<Polygon<f64>>,
    origin: Option<[f64; 3]>,
) -> Product {
    Product {
        id: EntityId(n),
        class: class.to_string(),
        class_path: std::iter::once(class)
            .chain(supers.iter().copied())
            .chain(["IfcProduct", "IfcObject", "IfcObjectDefinition", "IfcRoot"])
            .map(str::to_string)
            .collect(),
        global_id: format!("SYN{n:0>19}"),
        name: Some(name.to_string()),
        long_name: None,
        description: None,
        object_type: None,
        predefined_type: None,
        property_sets: BTreeMap::new(),
        classifications: Vec::new(),
        materials: Vec::new(),
        parent: Some(EntityId(1)),
        shape: Shape {
            footprint: MultiPolygon(footprint),
            z_range: Some((0.0, 3.0)),
            origin,
            triangles: Vec::new(),
            source: ShapeSource::Mesh,
        },
    }
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Polygon<f64> {
    Polygon::new(
        LineString::from(vec![(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]),
        vec![],
    )
}

/// A rectangle of `w × h` centred at `(cx, cy)`, rotated by `a` radians.
fn rotated(cx: f64, cy: f64, w: f64, h: f64, a: f64) -> Polygon<f64> {
    let (s, c) = a.sin_cos();
    let pts: Vec<(f64, f64)> = [(-w, -h), (w, -h), (w, h), (-w, h), (-w, -h)]
        .iter()
        .map(|&(x, y)| (cx + (x * c - y * s) / 2.0, cy + (x * s + y * c) / 2.0))
        .collect();
    Polygon::new(LineString::from(pts), vec![])
}

/// The synthetic 5 km × 5 km site: an IfcSite, a 20,000-triangle terrain with a 35 % ridge,
/// 1,990 blocks' buildings, haul roads, zones, cranes and fences, a gate and 8 unmapped proxies.
pub(super) fn synthetic_site() -> Vec<Product> {
    const SIZE: f64 = 5000.0;
    const BUILT: &[&str] = &["IfcBuiltElement", "IfcBuildingElement", "IfcElement"];
    let mut rng = Lcg(20270301);
    let mut out = Vec::with_capacity(2001);
    let mut n = 1u32;
    let mut site = product(
        n,
        "IfcSite",
        &["IfcSpatialStructureElement", "IfcSpatialElement"],
        "Site",
        vec![rect(0.0, 0.0, SIZE, SIZE)],
        Some([0.0, 0.0, 0.0]),
    );
    site.parent = None;
    out.push(site);
    // Terrain: rolling hills on a 50 m lattice, with one steep embankment.
    n += 1;
    let mut terrain = product(
        n,
        "IfcGeographicElement",
        &["IfcElement"],
        "Terrain",
        vec![rect(0.0, 0.0, SIZE, SIZE)],
        None,
    );
    terrain.predefined_type = Some("TERRAIN".into());
    // A 35 % ridge across the middle third (y 1500..3500) that machines must drive round.
    let embankment = |x: f64, y: f64| {
        if !(1500.0..3500.0).contains(&y) {
            0.0
        } else {
            (52.5 - (x - 2150.0).abs() * 0.35).max(0.0)
        }
    };
    let z = |x: f64, y: f64| 6.0 * (x / 310.0).sin() * (y / 420.0).cos() + embankment(x, y);
    let step = 50.0;
    let k = (SIZE / step) as usize;
    for j in 0..k {
        for i in 0..k {
            let p = |a: usize, b: usize| {
                let (x, y) = (a as f64 * step, b as f64 * step);
                [x, y, z(x, y)]
            };
            terrain
                .shape
                .triangles
                .push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
            terrain
                .shape
                .triangles
                .push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
        }
    }
    out.push(terrain);
    // City blocks of 100 m: a building in the lower-left part of most blocks, a zone or a
    // hut in the rest, streets between.
    let blocks = (SIZE / 100.0) as usize; // 50 × 50
    let mut count = 0;
    'blocks: for bj in 0..blocks {
        for bi in 0..blocks {
            let (x0, y0) = (bi as f64 * 100.0, bj as f64 * 100.0);
            if count >= 1990 {
                break 'blocks;
            }
            // Nothing stands on the ridge.
            if (1900.0..2400.0).contains(&x0) && (1400.0..3500.0).contains(&y0) {
                continue;
            }
            n += 1;
            count += 1;
            let kind = (bi * 7 + bj * 3) % 10;
            let p = match kind {
                0..=5 => product(
                    n,
                    "IfcWall",
                    BUILT,
                    "Basic Wall",
                    vec![rotated(
                        x0 + 40.0,
                        y0 + 40.0,
                        rng.range(20.0, 55.0),
                        rng.range(20.0, 55.0),
                        rng.range(0.0, 1.5),
                    )],
                    None,
                ),
                6 => product(
                    n,
                    "IfcSlab",
                    BUILT,
                    "Baustraße",
                    vec![rect(x0, y0 + 88.0, x0 + 100.0, y0 + 98.0)],
                    None,
                ),
                7 => {
                    let names = [
                        "Loading Zone",
                        "Unloading Zone",
                        "Material Store",
                        "Parking",
                    ];
                    product(
                        n,
                        "IfcSpatialZone",
                        &["IfcSpatialElement"],
                        &format!("{} {n}", names[(bi + bj) % 4]),
                        vec![rect(x0 + 65.0, y0 + 65.0, x0 + 95.0, y0 + 95.0)],
                        None,
                    )
                }
                8 => {
                    let mut c = product(
                        n,
                        "IfcBuildingElementProxy",
                        BUILT,
                        &format!("Tower Crane:Liebherr 172 EC-B:{n}"),
                        vec![rect(x0 + 60.0, y0 + 60.0, x0 + 64.0, y0 + 64.0)],
                        Some([x0 + 62.0, y0 + 62.0, 0.0]),
                    );
                    c.classifications.push(crate::ifc::Classification {
                        system: None,
                        code: "TE_30_10_10_89".into(),
                        name: None,
                    });
                    c.property_sets
                        .entry("Pset_Crane".into())
                        .or_default()
                        .insert(
                            "JibRadius".into(),
                            PropertyValue::Real(rng.range(30.0, 60.0)),
                        );
                    c
                }
                _ => product(
                    n,
                    "IfcWall",
                    BUILT,
                    &format!("Fence:Bauzaun:{n}"),
                    vec![rect(x0 + 5.0, y0 + 2.0, x0 + 90.0, y0 + 2.2)],
                    None,
                ),
            };
            out.push(p);
        }
    }
    n += 1;
    out.push(product(
        n,
        "IfcDoor",
        BUILT,
        "Gate:Main",
        vec![rect(100.0, 0.0, 110.0, 5.0)],
        None,
    ));
    for k in 0..8 {
        n += 1;
        out.push(product(
            n,
            "IfcBuildingElementProxy",
            BUILT,
            &format!("Mystery {k}"),
            vec![rect(10.0, 10.0 + k as f64, 11.0, 11.0 + k as f64)],
            None,
        ));
    }
    out
}
