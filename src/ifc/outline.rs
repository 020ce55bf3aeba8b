//! The plan outline of triangles that tile the plane, without a polygon union.
//!
//! Most meshes project onto the plan as a tiling: a terrain TIN, the caps of an extruded solid
//! once its bottom cap is dropped as a duplicate of its top. Then the outline is just the
//! boundary edges (those no neighbouring triangle shares) chained into rings, which is linear in
//! the mesh, where a union of the triangles is superlinear. [`tiling_outline`] proves the tiling
//! before it trusts the edges and returns `None` otherwise, so the caller can union instead.
//!
//! Why the checks are enough: with every triangle counter-clockwise, the number of triangles
//! covering a point equals the winding number of the boundary edges around it (interior edges
//! come in opposite pairs and cancel). When the rings are simple, touch nowhere, and alternate
//! orientation with nesting depth (outer rings counter-clockwise, holes clockwise, islands in
//! holes counter-clockwise …), that winding number is 0 or 1 everywhere: the triangles do not
//! overlap, and the rings are exactly the outline of their union.

use geo::line_intersection::{LineIntersection, line_intersection};
use geo::{Coord, Line, LineString, MultiPolygon, Polygon};

use rustc_hash::{FxHashMap as FxMap, FxHashSet as FxSet};

/// Most rings an outline may have; nesting them is quadratic in their number.
const MAX_RINGS: usize = 256;

/// Most grid cells one boundary edge may be entered in by the crossing test, on average over the
/// edges; beyond it the edges are too unevenly spread for the grid and the caller unions instead.
const MAX_CELLS_PER_EDGE: usize = 64;

/// The outline of `triangles` (indices into `points`, each counter-clockwise in plan, at least
/// one) when they tile the plan without overlapping, else `None`.
pub(super) fn tiling_outline(
    points: &[Coord<f64>],
    triangles: &[[u32; 3]],
) -> Option<MultiPolygon<f64>> {
    let edges = |t: &[u32; 3]| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])];
    let mut directed = FxSet::default();
    for edge in triangles.iter().flat_map(edges) {
        // The same directed edge twice: two triangles overlap along it.
        if !directed.insert(edge) {
            return None;
        }
    }
    let mut next: FxMap<u32, u32> = FxMap::default();
    let mut starts = Vec::new();
    for (a, b) in triangles.iter().flat_map(edges) {
        if !directed.contains(&(b, a)) {
            // Two boundary edges leaving one vertex: the outline pinches there.
            if next.insert(a, b).is_some() {
                return None;
            }
            starts.push(a);
        }
    }
    let rings = chain_rings(points, &next, &starts)?;
    if rings.len() > MAX_RINGS || !rings_are_simple_and_apart(&rings) {
        return None;
    }
    nest(rings)
}

/// A closed ring of plan points (first point not repeated) with its signed area.
struct Ring {
    points: Vec<Coord<f64>>,
    area: f64,
}

/// Follows the boundary edges from each start into closed rings.
fn chain_rings(points: &[Coord<f64>], next: &FxMap<u32, u32>, starts: &[u32]) -> Option<Vec<Ring>> {
    let mut used = FxSet::default();
    let mut rings = Vec::new();
    for &start in starts {
        if used.contains(&start) {
            continue;
        }
        let mut ring = Vec::new();
        let mut at = start;
        loop {
            used.insert(at);
            ring.push(points[at as usize]);
            // Every vertex on the boundary has as many boundary edges in as out, so the walk
            // returns to its start; a missing edge would mean a broken mesh, not a tiling.
            at = *next.get(&at)?;
            if at == start {
                break;
            }
            if ring.len() > next.len() {
                return None;
            }
        }
        let area = signed_area(&ring);
        rings.push(Ring { points: ring, area });
    }
    Some(rings)
}

fn signed_area(ring: &[Coord<f64>]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|i| {
            let (p, q) = (ring[i], ring[(i + 1) % n]);
            p.x * q.y - q.x * p.y
        })
        .sum::<f64>()
        / 2.0
}

/// Whether no two boundary edges meet except consecutive edges of one ring at their shared
/// corner (and those do not fold back onto each other). Edges are bucketed in a uniform grid so
/// that only nearby pairs are tested.
fn rings_are_simple_and_apart(rings: &[Ring]) -> bool {
    let segments: Vec<(usize, usize, Line<f64>)> = rings
        .iter()
        .enumerate()
        .flat_map(|(r, ring)| {
            let n = ring.points.len();
            (0..n).map(move |i| (r, i, Line::new(ring.points[i], ring.points[(i + 1) % n])))
        })
        .collect();
    // Whether `b` is the edge right after `a` on the same ring.
    let followed_by = |a: &(usize, usize, Line<f64>), b: &(usize, usize, Line<f64>)| {
        a.0 == b.0 && (a.1 + 1) % rings[a.0].points.len() == b.1
    };
    let Some(grid) = Grid::new(&segments) else {
        return false;
    };
    let mut cells: FxMap<(u32, u32), Vec<usize>> = FxMap::default();
    let mut entries = 0;
    for (s, (_, _, line)) in segments.iter().enumerate() {
        let (lo, hi) = grid.cell_range(line);
        entries += (hi.0 - lo.0 + 1) as usize * (hi.1 - lo.1 + 1) as usize;
        if entries > MAX_CELLS_PER_EDGE * segments.len() {
            return false;
        }
        for cx in lo.0..=hi.0 {
            for cy in lo.1..=hi.1 {
                cells.entry((cx, cy)).or_default().push(s);
            }
        }
    }
    cells.values().all(|bucket| {
        bucket.iter().enumerate().all(|(k, &s)| {
            bucket[k + 1..].iter().all(|&u| {
                let (a, b) = (&segments[s], &segments[u]);
                match line_intersection(a.2, b.2) {
                    None => true,
                    // Consecutive edges meet at their shared corner only, never along a stretch.
                    Some(LineIntersection::SinglePoint { .. }) => {
                        followed_by(a, b) || followed_by(b, a)
                    }
                    Some(LineIntersection::Collinear { .. }) => false,
                }
            })
        })
    })
}

/// A uniform grid over the segments' bounding box, about √n cells a side.
struct Grid {
    min: Coord<f64>,
    cell: Coord<f64>,
    side: u32,
}

impl Grid {
    fn new(segments: &[(usize, usize, Line<f64>)]) -> Option<Grid> {
        let mut min = Coord {
            x: f64::INFINITY,
            y: f64::INFINITY,
        };
        let mut max = Coord {
            x: f64::NEG_INFINITY,
            y: f64::NEG_INFINITY,
        };
        for (_, _, line) in segments {
            for p in [line.start, line.end] {
                min = Coord {
                    x: min.x.min(p.x),
                    y: min.y.min(p.y),
                };
                max = Coord {
                    x: max.x.max(p.x),
                    y: max.y.max(p.y),
                };
            }
        }
        let side = ((segments.len() as f64).sqrt().ceil() as u32).clamp(1, 1024);
        let extent = |lo: f64, hi: f64| ((hi - lo) / f64::from(side)).max(f64::MIN_POSITIVE);
        let cell = Coord {
            x: extent(min.x, max.x),
            y: extent(min.y, max.y),
        };
        (min.x.is_finite() && max.x.is_finite()).then_some(Grid { min, cell, side })
    }

    /// The first and last grid cell, per axis, that the segment's bounding box touches.
    fn cell_range(&self, line: &Line<f64>) -> ((u32, u32), (u32, u32)) {
        let index = |v: f64, lo: f64, size: f64| {
            (((v - lo) / size).floor().max(0.0) as u32).min(self.side - 1)
        };
        let (x0, x1) = (line.start.x.min(line.end.x), line.start.x.max(line.end.x));
        let (y0, y1) = (line.start.y.min(line.end.y), line.start.y.max(line.end.y));
        (
            (
                index(x0, self.min.x, self.cell.x),
                index(y0, self.min.y, self.cell.y),
            ),
            (
                index(x1, self.min.x, self.cell.x),
                index(y1, self.min.y, self.cell.y),
            ),
        )
    }
}

/// Assembles the rings into polygons, or `None` unless orientation alternates with depth.
fn nest(mut rings: Vec<Ring>) -> Option<MultiPolygon<f64>> {
    // Larger rings first, so a ring's enclosing rings all come before it.
    rings.sort_by(|a, b| b.area.abs().total_cmp(&a.area.abs()));
    let mut parent: Vec<Option<usize>> = Vec::with_capacity(rings.len());
    for (i, ring) in rings.iter().enumerate() {
        // The rings do not touch, so one corner tells inside from outside; the innermost
        // enclosing ring is the last (smallest) one containing it.
        let corner = ring.points[0];
        let enclosing = (0..i).rev().find(|&j| contains(&rings[j].points, corner));
        let counter_clockwise = ring.area > 0.0;
        let must_be_ccw = enclosing.is_none_or(|j| rings[j].area < 0.0);
        if counter_clockwise != must_be_ccw {
            return None;
        }
        parent.push(enclosing);
    }
    let mut polygon_of = vec![usize::MAX; rings.len()];
    let mut polygons: Vec<(LineString<f64>, Vec<LineString<f64>>)> = Vec::new();
    for (i, ring) in rings.into_iter().enumerate() {
        let mut line = LineString::from(ring.points);
        line.close();
        if ring.area > 0.0 {
            polygon_of[i] = polygons.len();
            polygons.push((line, Vec::new()));
        } else {
            // A hole's parent is counter-clockwise, hence an exterior already placed.
            let outer = parent[i].map(|j| polygon_of[j])?;
            polygons[outer].1.push(line);
        }
    }
    Some(MultiPolygon(
        polygons
            .into_iter()
            .map(|(exterior, holes)| Polygon::new(exterior, holes))
            .collect(),
    ))
}

/// Even-odd point-in-ring test; `point` is never on the ring here.
fn contains(ring: &[Coord<f64>], point: Coord<f64>) -> bool {
    let n = ring.len();
    let mut inside = false;
    for i in 0..n {
        let (p, q) = (ring[i], ring[(i + 1) % n]);
        if (p.y > point.y) != (q.y > point.y) {
            let x = p.x + (point.y - p.y) / (q.y - p.y) * (q.x - p.x);
            if point.x < x {
                inside = !inside;
            }
        }
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;
    use geo::{Area, BooleanOps};

    fn pt(x: f64, y: f64) -> Coord<f64> {
        Coord { x, y }
    }

    /// An n × n grid of unit squares, two counter-clockwise triangles each, leaving out the
    /// squares `skip` says.
    fn grid(n: u32, skip: impl Fn(u32, u32) -> bool) -> (Vec<Coord<f64>>, Vec<[u32; 3]>) {
        let points = (0..=n)
            .flat_map(|y| (0..=n).map(move |x| pt(f64::from(x), f64::from(y))))
            .collect();
        let at = |x: u32, y: u32| y * (n + 1) + x;
        let triangles = (0..n)
            .flat_map(|y| (0..n).map(move |x| (x, y)))
            .filter(|&(x, y)| !skip(x, y))
            .flat_map(|(x, y)| {
                [
                    [at(x, y), at(x + 1, y), at(x + 1, y + 1)],
                    [at(x, y), at(x + 1, y + 1), at(x, y + 1)],
                ]
            })
            .collect();
        (points, triangles)
    }

    #[test]
    fn a_large_tiling_is_outlined_as_one_polygon() {
        let (points, triangles) = grid(100, |_, _| false);
        let outline = tiling_outline(&points, &triangles).expect("a grid tiles the plane");
        assert_eq!(outline.0.len(), 1);
        assert!(outline.0[0].interiors().is_empty());
        assert!((outline.unsigned_area() - 10_000.0).abs() < 1e-6);
    }

    #[test]
    fn holes_and_islands_in_holes_are_kept() {
        // A 5 × 5 square with the ring of squares around its centre removed: the outer polygon
        // has a hole, and the centre square is an island inside it.
        let removed =
            |x: u32, y: u32| (1..=3).contains(&x) && (1..=3).contains(&y) && (x, y) != (2, 2);
        let (points, triangles) = grid(5, removed);
        let outline = tiling_outline(&points, &triangles).expect("a grid with holes tiles");
        assert_eq!(outline.0.len(), 2);
        assert_eq!(
            outline.0.iter().map(|p| p.interiors().len()).sum::<usize>(),
            1
        );
        assert!((outline.unsigned_area() - 17.0).abs() < 1e-9);
    }

    #[test]
    fn overlapping_triangles_are_refused() {
        // Two plates stacked at different sizes: rings nest counter-clockwise in
        // counter-clockwise, so the small plate's area is covered twice.
        let (mut points, mut triangles) = grid(2, |_, _| false);
        let base = points.len() as u32;
        points.extend([pt(0.5, 0.5), pt(1.5, 0.5), pt(1.5, 1.5), pt(0.5, 1.5)]);
        triangles.extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
        assert!(tiling_outline(&points, &triangles).is_none());
        // Crossing edges.
        let points = [
            pt(0.0, 0.0),
            pt(2.0, 0.0),
            pt(0.0, 2.0),
            pt(0.5, 0.5),
            pt(3.0, 0.5),
            pt(0.5, 3.0),
        ];
        assert!(tiling_outline(&points, &[[0, 1, 2], [3, 4, 5]]).is_none());
        // The same directed edge twice.
        let points = [pt(0.0, 0.0), pt(1.0, 0.0), pt(0.0, 1.0), pt(0.5, 2.0)];
        assert!(tiling_outline(&points, &[[0, 1, 2], [0, 1, 3]]).is_none());
        // Two triangles touching at one corner: the outline pinches.
        let points = [
            pt(0.0, 0.0),
            pt(1.0, 0.0),
            pt(1.0, 1.0),
            pt(2.0, 1.0),
            pt(2.0, 2.0),
        ];
        assert!(tiling_outline(&points, &[[0, 1, 2], [2, 3, 4]]).is_none());
    }

    #[test]
    fn whenever_an_outline_is_given_it_equals_the_union() {
        // Random triangles on a coarse lattice, so they share corners, edges and cross: the
        // outline, when it is given, must cover exactly what a polygon union covers.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = |m: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state % m
        };
        let points: Vec<Coord<f64>> = (0..16)
            .flat_map(|y| (0..16).map(move |x| pt(f64::from(x), f64::from(y))))
            .collect();
        let mut given = 0;
        for _ in 0..400 {
            let count = 1 + next(4) as usize;
            let triangles: Vec<[u32; 3]> = (0..count)
                .map(|_| {
                    let (x, y) = (next(12) as u32, next(12) as u32);
                    let (w, h) = (1 + next(3) as u32, 1 + next(3) as u32);
                    let at = |dx: u32, dy: u32| (y + dy) * 16 + x + dx;
                    match next(2) {
                        0 => [at(0, 0), at(w, 0), at(0, h)],
                        _ => [at(w, 0), at(w, h), at(0, h)],
                    }
                })
                .collect();
            let Some(outline) = tiling_outline(&points, &triangles) else {
                continue;
            };
            given += 1;
            let union = triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| points[i as usize]);
                    MultiPolygon(vec![Polygon::new(
                        LineString::from(vec![a, b, c, a]),
                        vec![],
                    )])
                })
                .reduce(|u, p| u.union(&p))
                .expect("at least one triangle");
            let difference = outline.xor(&union).unsigned_area();
            assert!(
                difference < 1e-9,
                "{triangles:?}: outline and union differ by {difference}"
            );
        }
        assert!(given > 100, "only {given} of 400 random sets were outlined");
    }
}
