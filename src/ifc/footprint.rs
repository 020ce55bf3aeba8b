//! Products and their world-space shapes: footprints, z-ranges, terrain triangles.
//!
//! The mesher (`step.rs`) gives world-space triangles; here they become an XY footprint, the
//! union of the projected triangles with holes kept. When the mesher fails, cruder shapes stand
//! in, best first: the hull of the representation's points (including IfcBoundingBox corners),
//! then the placement point. Every fallback is a warning naming the product; no product is
//! dropped.
//!
//! Invariant: every coordinate leaving this file is finite and within [`COORDINATE_LIMIT`] metres.

use geo::{ConvexHull, Coord, LineString, MultiPoint, MultiPolygon, Point, Polygon};

use super::EntityId;
use super::entity::Attribute;
use super::error::{IfcError, WarningKind};
use super::model::Builder;
use super::outline;
use super::parallel::map_chunks;
use super::product::{Product, Shape, ShapeSource};
use super::relations::{self, PsetCache, Relations};
use super::step::{self, ProductGeometry};

/// The largest coordinate magnitude accepted, in metres. Real files do reach 6e8 m (the corpus's
/// `450--wall--big-bounding-box-output.ifc`), so only far beyond that is refused outright.
pub const COORDINATE_LIMIT: f64 = 1.0e10;

/// Beyond this distance from the origin (metres, about the Earth's diameter) a product is
/// accepted with a warning: it cannot be on a site.
const FAR_AWAY: f64 = 1.3e7;

/// Classes whose triangles are kept as terrain surfaces.
const TERRAIN_CLASSES: [&str; 3] = ["IfcSite", "IfcGeographicElement", "IfcGeotechnicalElement"];

/// Most plan triangles unioned into one footprint; larger meshes that do not tile the plan get
/// their vertex hull.
const MAX_UNION_TRIANGLES: usize = 5_000;

/// Most outline vertices the partial unions of one footprint may hold; beyond it the footprint
/// is the vertices' hull.
const MAX_UNION_VERTICES: usize = 50_000;

/// Most nodes walked when collecting a representation's points for the fallback hull.
const FALLBACK_WALK_LIMIT: usize = 200_000;

/// Builds one [`Product`] per IfcProduct, in file order.
///
/// After meshing, each product (footprint union, psets, classifications, materials) is
/// assembled on all cores in chunks of consecutive products; every worker has its own builder
/// and pset cache, and the warnings are merged back in product order, so the result does not
/// depend on the number of threads.
pub(crate) fn build_products(
    b: &mut Builder<'_>,
    relations: &Relations,
    metres_per_unit: f64,
) -> Result<Vec<Product>, IfcError> {
    let ids = b.product_ids();
    let raw_ids: Vec<u32> = ids.iter().map(|id| id.0).collect();
    let geometries = step::mesh_products(b.bytes, b.spans(), &raw_ids, metres_per_unit);
    let shared: &Builder<'_> = b;
    let assembled = map_chunks(
        ids.len(),
        8,
        || (shared.fork(), PsetCache::default()),
        |(worker, cache), range| {
            range
                .map(|k| {
                    let product = assemble(
                        worker,
                        cache,
                        relations,
                        ids[k],
                        &geometries[k],
                        metres_per_unit,
                    );
                    (product, std::mem::take(&mut worker.warnings))
                })
                .collect()
        },
    );
    let mut products = Vec::with_capacity(ids.len());
    for (product, warnings) in assembled {
        b.warnings.extend(warnings);
        products.push(product?);
    }
    Ok(products)
}

/// One product: its attributes, relationships and shape.
fn assemble(
    b: &mut Builder<'_>,
    cache: &mut PsetCache,
    relations: &Relations,
    id: EntityId,
    geometry: &ProductGeometry,
    metres_per_unit: f64,
) -> Result<Product, IfcError> {
    let entity = b.decode_required(id)?;
    let text_of = |name: &str| {
        b.attr_index(&entity.class, name)
            .and_then(|i| entity.text(i))
            .map(str::to_string)
    };
    let long_name = text_of("LongName");
    let object_type = text_of("ObjectType");
    let predefined_type = b
        .attr_index(&entity.class, "PredefinedType")
        .and_then(|i| entity.get(i).as_enum())
        .map(str::to_string);
    let representation = b
        .attr_index(&entity.class, "Representation")
        .and_then(|i| entity.ref_at(i));
    let class_path = b.class_path(id).to_vec();
    let is_terrain = class_path
        .iter()
        .any(|c| TERRAIN_CLASSES.contains(&c.as_str()));
    let shape = shape(b, id, representation, geometry, is_terrain, metres_per_unit)?;
    Ok(Product {
        id,
        class: entity.class.clone(),
        class_path,
        global_id: entity.text(0).unwrap_or("").to_string(),
        name: entity.text(2).map(str::to_string),
        long_name,
        description: entity.text(3).map(str::to_string),
        object_type,
        predefined_type,
        property_sets: relations::property_sets(b, relations, cache, id, metres_per_unit),
        classifications: relations::classifications(b, relations, id),
        materials: relations::materials(b, relations, id),
        parent: relations.parent_of(id),
        shape,
    })
}

fn shape(
    b: &mut Builder<'_>,
    id: EntityId,
    representation: Option<EntityId>,
    geometry: &ProductGeometry,
    is_terrain: bool,
    metres_per_unit: f64,
) -> Result<Shape, IfcError> {
    let transform = match &geometry.placement {
        Some(Ok(m)) => Some(*m),
        Some(Err(reason)) => {
            b.warn(
                Some(id),
                WarningKind::Placement,
                format!("placement not resolved ({reason}); using the origin"),
            );
            None
        }
        None => None,
    };
    let origin = transform.map(|m| [m[12], m[13], m[14]]);
    if let Some(o) = origin {
        check_point(b, id, "placement origin", o)?;
        let far = o.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
        if far > FAR_AWAY {
            b.warn(Some(id), WarningKind::Placement, format!("placed {far:.3e} m from the origin, farther than any site; check units and placements"));
        }
    }
    for v in &geometry.vertices {
        check_point(b, id, "mesh vertex", *v)?;
    }
    let mut shape = Shape {
        footprint: MultiPolygon(Vec::new()),
        z_range: origin.map(|o| (o[2], o[2])),
        origin,
        triangles: Vec::new(),
        source: ShapeSource::None,
    };
    if representation.is_none() {
        return Ok(shape);
    }
    if !geometry.triangles.is_empty() {
        shape.z_range = z_range(geometry.vertices.iter());
        match union_of_triangles(&geometry.vertices, &geometry.triangles) {
            Some(union) if !union.0.is_empty() => {
                shape.footprint = union;
                shape.source = ShapeSource::Mesh;
            }
            Some(_) => {
                // Only vertical faces (a wall face, a plate standing up): its hull is the footprint.
                shape.footprint = hull(geometry.vertices.iter());
                shape.source = ShapeSource::VertexProjection;
            }
            None => {
                shape.footprint = hull(geometry.vertices.iter());
                shape.source = ShapeSource::VertexProjection;
                b.warn(
                    Some(id),
                    WarningKind::GeometryFallback,
                    format!(
                        "mesh of {} triangles too complex to outline; footprint is the hull of its vertices",
                        geometry.triangles.len()
                    ),
                );
            }
        }
        if is_terrain {
            shape.triangles = geometry
                .triangles
                .iter()
                .map(|t| t.map(|i| geometry.vertices[i as usize]))
                .collect();
        }
        return Ok(shape);
    }
    let reason = geometry
        .mesh_error
        .clone()
        .unwrap_or_else(|| "the mesher produced no triangles".into());
    let points = representation_points(
        b,
        representation.into_iter().collect(),
        transform,
        metres_per_unit,
    );
    for p in &points {
        check_point(b, id, "representation point", *p)?;
    }
    if points.is_empty() {
        let what = if origin.is_some() {
            "only the placement point is known"
        } else {
            "no position is known"
        };
        b.warn(
            Some(id),
            WarningKind::NoGeometry,
            format!("body not meshed ({reason}); {what}"),
        );
        shape.source = ShapeSource::PlacementPoint;
    } else {
        b.warn(
            Some(id),
            WarningKind::GeometryFallback,
            format!(
                "body not meshed ({reason}); footprint is the hull of its {} representation points",
                points.len()
            ),
        );
        shape.z_range = z_range(points.iter());
        shape.footprint = hull(points.iter());
        shape.source = ShapeSource::VertexProjection;
    }
    Ok(shape)
}

fn check_point(
    b: &Builder<'_>,
    id: EntityId,
    what: &'static str,
    p: [f64; 3],
) -> Result<(), IfcError> {
    match p
        .iter()
        .find(|c| !c.is_finite() || c.abs() > COORDINATE_LIMIT)
    {
        Some(&value) => Err(IfcError::AbsurdCoordinate {
            at: b.location(id),
            what,
            value,
            limit: COORDINATE_LIMIT,
        }),
        None => Ok(()),
    }
}

fn z_range<'a>(points: impl Iterator<Item = &'a [f64; 3]>) -> Option<(f64, f64)> {
    points.fold(None, |range, p| match range {
        None => Some((p[2], p[2])),
        Some((lo, hi)) => Some((lo.min(p[2]), hi.max(p[2]))),
    })
}

/// The XY union of the triangles that have area in plan (empty when all are vertical), or `None`
/// when the mesh is too large or too tangled to outline within the bounds below.
///
/// Meshes whose plan triangles tile the plane (terrain, the caps of most solids) are outlined
/// from their boundary edges in linear time ([`outline::tiling_outline`]); the others are
/// unioned.
fn union_of_triangles(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Option<MultiPolygon<f64>> {
    // Below this plan area (m²) a triangle is a vertical face seen edge-on.
    const MIN_AREA: f64 = 1e-8;
    // Plan points equal to this resolution (m) are one: the top and bottom caps of an extruded
    // solid project onto the same triangles, which halves the input, and neighbouring
    // triangles share their corners exactly, which the outline needs.
    const SAME_POINT: f64 = 1e-4;
    let key = |p: [f64; 3]| {
        (
            (p[0] / SAME_POINT).round() as i64,
            (p[1] / SAME_POINT).round() as i64,
        )
    };
    let mut index = rustc_hash::FxHashMap::default();
    let mut points: Vec<Coord<f64>> = Vec::new();
    let mut point_of = |p: [f64; 3]| {
        *index.entry(key(p)).or_insert_with(|| {
            points.push(Coord { x: p[0], y: p[1] });
            (points.len() - 1) as u32
        })
    };
    let mut seen = rustc_hash::FxHashSet::default();
    let mut plan_triangles: Vec<[u32; 3]> = Vec::new();
    for t in triangles {
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        let twice_area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        if twice_area.abs() / 2.0 <= MIN_AREA {
            continue;
        }
        // Top and bottom faces of a solid project with opposite windings; under a non-zero
        // fill rule they would cancel, so every triangle is made counter-clockwise.
        let (b, c) = if twice_area > 0.0 { (b, c) } else { (c, b) };
        let corners = [point_of(a), point_of(b), point_of(c)];
        let mut sorted = corners;
        sorted.sort_unstable();
        // Corners merged by the resolution: a sliver, not a plan triangle.
        if sorted[0] == sorted[1] || sorted[1] == sorted[2] {
            continue;
        }
        if seen.insert(sorted) {
            plan_triangles.push(corners);
        }
    }
    if plan_triangles.is_empty() {
        return Some(MultiPolygon(Vec::new()));
    }
    if let Some(outline) = outline::tiling_outline(&points, &plan_triangles) {
        return Some(outline);
    }
    // The union costs superlinear time: one 1.7 MB wall (corpus file 450) took 20 s. Beyond this
    // many distinct triangles the caller falls back to the hull of the vertices, with a warning.
    if plan_triangles.len() > MAX_UNION_TRIANGLES {
        return None;
    }
    let polygons: Vec<Polygon<f64>> = plan_triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| points[i as usize]);
            Polygon::new(LineString::from(vec![a, b, c, a]), Vec::new())
        })
        .collect();
    bounded_union(&polygons)
}

/// The union of `polygons`, merged pairwise from small groups up, or `None` (the caller then
/// falls back to the hull) as soon as the partial results hold more than
/// [`MAX_UNION_VERTICES`]. Triangles that cross each other (a scrambled TIN: the fuzzer found
/// one that took minutes in a single `unary_union`) make the outline grow with every
/// intersection, so the bound stops the work early; real meshes stay far below it, since the
/// union of triangles sharing edges keeps only the outline.
fn bounded_union(polygons: &[Polygon<f64>]) -> Option<MultiPolygon<f64>> {
    use geo::{BooleanOps, CoordsIter};
    const GROUP: usize = 32;
    let within_bound = |level: &[MultiPolygon<f64>]| {
        level.iter().map(CoordsIter::coords_count).sum::<usize>() <= MAX_UNION_VERTICES
    };
    let mut level: Vec<MultiPolygon<f64>> = polygons.chunks(GROUP).map(geo::unary_union).collect();
    while level.len() > 1 {
        if !within_bound(&level) {
            return None;
        }
        let mut merged = Vec::with_capacity(level.len().div_ceil(2));
        let mut parts = level.into_iter();
        while let Some(a) = parts.next() {
            merged.push(match parts.next() {
                Some(b) => a.union(&b),
                None => a,
            });
        }
        level = merged;
    }
    let union = level.pop()?;
    within_bound(std::slice::from_ref(&union)).then_some(union)
}

fn hull<'a>(points: impl Iterator<Item = &'a [f64; 3]>) -> MultiPolygon<f64> {
    let points: MultiPoint<f64> = points.map(|p| Point::new(p[0], p[1])).collect();
    MultiPolygon(vec![points.convex_hull()])
}

/// Every point reachable from the representation (IfcCartesianPoint, point lists, bounding box
/// corners), placed by the product's transform only: inner item placements are ignored, which
/// is why this is a fallback.
fn representation_points(
    b: &Builder<'_>,
    mut stack: Vec<EntityId>,
    transform: Option<[f64; 16]>,
    metres_per_unit: f64,
) -> Vec<[f64; 3]> {
    let mut seen = rustc_hash::FxHashSet::default();
    let mut local = Vec::new();
    while let Some(id) = stack.pop() {
        if seen.len() >= FALLBACK_WALK_LIMIT || !seen.insert(id) {
            continue;
        }
        let Some(entity) = b.decode_optional(id) else {
            continue;
        };
        match entity.class.as_str() {
            "IfcCartesianPoint" => {
                if let Some(p) = coordinates(entity.get(0)) {
                    local.push(p);
                }
            }
            "IfcCartesianPointList3D" | "IfcCartesianPointList2D" => {
                local.extend(
                    entity
                        .get(0)
                        .as_list()
                        .unwrap_or(&[])
                        .iter()
                        .filter_map(coordinates),
                );
            }
            "IfcBoundingBox" => {
                let corner = entity
                    .ref_at(0)
                    .and_then(|c| b.decode_optional(c))
                    .and_then(|c| coordinates(c.get(0)));
                let dims = [1, 2, 3].map(|i| entity.get(i).as_f64());
                if let (Some(c), [Some(dx), Some(dy), Some(dz)]) = (corner, dims) {
                    for k in 0..8 {
                        let pick = |bit: usize, d: f64| if k & bit != 0 { d } else { 0.0 };
                        local.push([c[0] + pick(1, dx), c[1] + pick(2, dy), c[2] + pick(4, dz)]);
                    }
                }
            }
            // Placements and directions hold points too, but they are not shape.
            "IfcAxis2Placement3D"
            | "IfcAxis2Placement2D"
            | "IfcLocalPlacement"
            | "IfcDirection"
            | "IfcGeometricRepresentationContext"
            | "IfcGeometricRepresentationSubContext" => {}
            _ => {
                for attr in &entity.attributes {
                    stack.extend(attr.refs());
                }
            }
        }
    }
    local
        .into_iter()
        .map(|p| {
            let p = p.map(|c| c * metres_per_unit);
            match transform {
                Some(m) => [
                    m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12],
                    m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13],
                    m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14],
                ],
                None => p,
            }
        })
        .collect()
}

fn coordinates(attr: &Attribute) -> Option<[f64; 3]> {
    let list = attr.as_list()?;
    let x = list.first()?.as_f64()?;
    let y = list.get(1)?.as_f64()?;
    let z = list.get(2).and_then(Attribute::as_f64).unwrap_or(0.0);
    Some([x, y, z])
}

#[cfg(test)]
mod tests {
    use super::*;
    use geo::Area;

    #[test]
    fn the_union_of_a_box_mesh_is_its_plan_and_vertical_faces_add_nothing() {
        // A 2 × 1 box: top and bottom as two triangles each, plus one vertical face.
        let v = [
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 3.0],
            [2.0, 0.0, 3.0],
            [2.0, 1.0, 3.0],
            [0.0, 1.0, 3.0],
        ];
        // The bottom faces wind clockwise seen from above, as in a closed solid.
        let t = [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5]];
        let footprint = union_of_triangles(&v, &t).expect("a small mesh is outlined");
        assert_eq!(footprint.0.len(), 1);
        assert!((footprint.unsigned_area() - 2.0).abs() < 1e-9);
    }

    #[test]
    fn too_many_separate_triangles_are_not_outlined() {
        // One more disjoint plan triangle than the union accepts, far more pieces than the
        // tiling outline nests: the caller falls back to the vertices' hull and warns.
        let n = MAX_UNION_TRIANGLES + 1;
        let v: Vec<[f64; 3]> = (0..n)
            .flat_map(|k| {
                let x = 2.0 * k as f64;
                [[x, 0.0, 0.0], [x + 1.0, 0.0, 0.0], [x, 1.0, 0.0]]
            })
            .collect();
        let t: Vec<[u32; 3]> = (0..n as u32)
            .map(|k| [3 * k, 3 * k + 1, 3 * k + 2])
            .collect();
        assert!(union_of_triangles(&v, &t).is_none());
        assert!(union_of_triangles(&v, &t[..10]).is_some_and(|u| u.0.len() == 10));
    }

    #[test]
    fn a_ring_of_triangles_keeps_its_hole() {
        // Four trapezoids (each two triangles) around a 1 × 1 hole in a 3 × 3 square.
        let v = [
            [0.0, 0.0, 0.0],
            [3.0, 0.0, 0.0],
            [3.0, 3.0, 0.0],
            [0.0, 3.0, 0.0],
            [1.0, 1.0, 0.0],
            [2.0, 1.0, 0.0],
            [2.0, 2.0, 0.0],
            [1.0, 2.0, 0.0],
        ];
        let t = [
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ];
        let footprint = union_of_triangles(&v, &t).expect("a small mesh is outlined");
        assert_eq!(footprint.0.len(), 1);
        assert_eq!(footprint.0[0].interiors().len(), 1);
        assert!((footprint.unsigned_area() - 8.0).abs() < 1e-9);
    }

    #[test]
    fn z_range_spans_all_points() {
        let pts = [[0.0, 0.0, -1.0], [0.0, 0.0, 4.0]];
        assert_eq!(z_range(pts.iter()), Some((-1.0, 4.0)));
    }
}
