//! Plane geometry the grid needs: exact polygon/cell overlap, supercover lines, and a
//! triangulated terrain that answers "how high is the ground here".
//!
//! All functions work in world metres. A cell is an axis-aligned square [`Rect`]; clipping a
//! polygon to it uses Sutherland–Hodgman, which is exact for a convex clip window (a concave
//! subject can leave zero-width slivers along the window's edges, which add no area).

use geo::{Area, BooleanOps, BoundingRect, Coord, MultiPolygon, Polygon};

/// An axis-aligned rectangle `[x0, x1] × [y0, y1]` in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Lowest x.
    pub x0: f64,
    /// Lowest y.
    pub y0: f64,
    /// Highest x.
    pub x1: f64,
    /// Highest y.
    pub y1: f64,
}

impl Rect {
    /// The area.
    pub fn area(&self) -> f64 {
        (self.x1 - self.x0) * (self.y1 - self.y0)
    }

    /// The rectangle as a `geo` polygon.
    pub fn to_polygon(self) -> Polygon<f64> {
        geo::Rect::new(
            Coord {
                x: self.x0,
                y: self.y0,
            },
            Coord {
                x: self.x1,
                y: self.y1,
            },
        )
        .to_polygon()
    }
}

/// The bounding rectangle of a footprint, `None` when it is empty or not finite.
pub fn bounds(mp: &MultiPolygon<f64>) -> Option<Rect> {
    let r = mp.bounding_rect()?;
    let rect = Rect {
        x0: r.min().x,
        y0: r.min().y,
        x1: r.max().x,
        y1: r.max().y,
    };
    [rect.x0, rect.y0, rect.x1, rect.y1]
        .iter()
        .all(|v| v.is_finite())
        .then_some(rect)
}

/// Clips one ring to `rect` (Sutherland–Hodgman) and returns the clipped ring's vertices.
pub(crate) fn clip_ring(ring: &[Coord<f64>], rect: &Rect) -> Vec<Coord<f64>> {
    // Drop the closing duplicate: the algorithm works on implicit closure.
    let mut pts: Vec<Coord<f64>> = ring.to_vec();
    if pts.len() > 1 && pts.first() == pts.last() {
        pts.pop();
    }
    type Inside = fn(&Coord<f64>, f64) -> bool;
    type Cross = fn(&Coord<f64>, &Coord<f64>, f64) -> Coord<f64>;
    let at_x = |a: &Coord<f64>, b: &Coord<f64>, x: f64| {
        let t = (x - a.x) / (b.x - a.x);
        Coord {
            x,
            y: a.y + t * (b.y - a.y),
        }
    };
    let at_y = |a: &Coord<f64>, b: &Coord<f64>, y: f64| {
        let t = (y - a.y) / (b.y - a.y);
        Coord {
            x: a.x + t * (b.x - a.x),
            y,
        }
    };
    let edges: [(Inside, Cross, f64); 4] = [
        (|p, v| p.x >= v, at_x, rect.x0),
        (|p, v| p.x <= v, at_x, rect.x1),
        (|p, v| p.y >= v, at_y, rect.y0),
        (|p, v| p.y <= v, at_y, rect.y1),
    ];
    for (inside, cross, v) in edges {
        if pts.is_empty() {
            break;
        }
        let mut out = Vec::with_capacity(pts.len() + 4);
        for k in 0..pts.len() {
            let cur = pts[k];
            let prev = pts[(k + pts.len() - 1) % pts.len()];
            match (inside(&prev, v), inside(&cur, v)) {
                (true, true) => out.push(cur),
                (true, false) => out.push(cross(&prev, &cur, v)),
                (false, true) => {
                    out.push(cross(&prev, &cur, v));
                    out.push(cur);
                }
                (false, false) => {}
            }
        }
        pts = out;
    }
    pts
}

fn ring_area(pts: &[Coord<f64>]) -> f64 {
    let n = pts.len();
    if n < 3 {
        return 0.0;
    }
    let twice: f64 = (0..n)
        .map(|k| {
            let (a, b) = (pts[k], pts[(k + 1) % n]);
            a.x * b.y - b.x * a.y
        })
        .sum();
    (twice / 2.0).abs()
}

/// The area of `polygon ∩ rect`, exactly (holes subtracted).
pub fn clipped_area(polygon: &Polygon<f64>, rect: &Rect) -> f64 {
    let outer = ring_area(&clip_ring(&polygon.exterior().0, rect));
    let holes: f64 = polygon
        .interiors()
        .iter()
        .map(|h| ring_area(&clip_ring(&h.0, rect)))
        .sum();
    (outer - holes).max(0.0)
}

/// The area of `footprint ∩ rect`, for a footprint whose polygons do not overlap each other
/// (the IFC layer delivers unions).
pub fn covered_area(footprint: &MultiPolygon<f64>, rect: &Rect) -> f64 {
    footprint.0.iter().map(|p| clipped_area(p, rect)).sum()
}

/// The area of `(a ∪ b ∪ …) ∩ rect` for footprints that may overlap each other, with `geo`'s
/// boolean operations (used only for cells that several obstacles touch).
pub fn union_covered_area(footprints: &[&MultiPolygon<f64>], rect: &Rect) -> f64 {
    match footprints {
        [] => 0.0,
        [one] => covered_area(one, rect),
        _ => {
            let cell = MultiPolygon(vec![rect.to_polygon()]);
            let mut acc = MultiPolygon(Vec::new());
            for fp in footprints {
                let piece = fp.intersection(&cell);
                acc = acc.union(&piece);
            }
            acc.unsigned_area()
        }
    }
}

/// The cells `(i, j)` a segment passes through or touches, in a grid of square cells of size
/// `cell` whose cell (0, 0) starts at `origin`. Where the segment passes exactly through a
/// cell corner, both cells beside the corner are included (a supercover line), so a fence
/// that runs diagonally leaves no gap a machine could slip through.
pub fn supercover(a: [f64; 2], b: [f64; 2], origin: [f64; 2], cell: f64) -> Vec<(i64, i64)> {
    let (x0, y0) = ((a[0] - origin[0]) / cell, (a[1] - origin[1]) / cell);
    let (x1, y1) = ((b[0] - origin[0]) / cell, (b[1] - origin[1]) / cell);
    if ![x0, y0, x1, y1].iter().all(|v| v.is_finite()) {
        return Vec::new();
    }
    let (mut i, mut j) = (x0.floor() as i64, y0.floor() as i64);
    let (end_i, end_j) = (x1.floor() as i64, y1.floor() as i64);
    let (dx, dy) = (x1 - x0, y1 - y0);
    let step_i: i64 = if dx > 0.0 { 1 } else { -1 };
    let step_j: i64 = if dy > 0.0 { 1 } else { -1 };
    let delta = |d: f64| {
        if d == 0.0 {
            f64::INFINITY
        } else {
            1.0 / d.abs()
        }
    };
    let first = |p: f64, c: i64, d: f64| {
        if d > 0.0 {
            ((c + 1) as f64 - p) / d
        } else if d < 0.0 {
            (p - c as f64) / -d
        } else {
            f64::INFINITY
        }
    };
    let (dt_i, dt_j) = (delta(dx), delta(dy));
    let (mut t_i, mut t_j) = (first(x0, i, dx), first(y0, j, dy));
    let mut cells = vec![(i, j)];
    let budget = (end_i - i).unsigned_abs() + (end_j - j).unsigned_abs() + 2;
    const EPS: f64 = 1e-12;
    for _ in 0..budget {
        if t_i.min(t_j) > 1.0 || (i == end_i && j == end_j) {
            break;
        }
        if (t_i - t_j).abs() < EPS {
            cells.push((i + step_i, j));
            cells.push((i, j + step_j));
            i += step_i;
            j += step_j;
            t_i += dt_i;
            t_j += dt_j;
        } else if t_i < t_j {
            i += step_i;
            t_i += dt_i;
        } else {
            j += step_j;
            t_j += dt_j;
        }
        cells.push((i, j));
    }
    cells
}

/// A triangulated ground surface: answers the elevation at a point (the highest triangle
/// above it, so a stratum's top wins over its bottom and vertical faces are skipped).
#[derive(Clone, Debug)]
pub struct Terrain {
    triangles: Vec<[[f64; 3]; 3]>,
    origin: [f64; 2],
    bucket: f64,
    nx: usize,
    ny: usize,
    buckets: Vec<Vec<u32>>,
}

impl Terrain {
    /// Indexes `triangles` (world metres). Triangles with no area in plan are dropped.
    pub fn new(triangles: Vec<[[f64; 3]; 3]>) -> Terrain {
        let triangles: Vec<_> = triangles
            .into_iter()
            .filter(|t| t.iter().flatten().all(|v| v.is_finite()) && plan_area(t) > 1e-9)
            .collect();
        let (mut x0, mut y0, mut x1, mut y1) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for p in triangles.iter().flatten() {
            x0 = x0.min(p[0]);
            y0 = y0.min(p[1]);
            x1 = x1.max(p[0]);
            y1 = y1.max(p[1]);
        }
        if triangles.is_empty() {
            return Terrain {
                triangles,
                origin: [0.0, 0.0],
                bucket: 1.0,
                nx: 0,
                ny: 0,
                buckets: Vec::new(),
            };
        }
        // About two triangles per bucket, and at most ~4 M buckets.
        let area = ((x1 - x0) * (y1 - y0)).max(1e-6);
        let bucket = (area / triangles.len() as f64 * 2.0)
            .sqrt()
            .max(((x1 - x0).max(y1 - y0)) / 2048.0)
            .max(1e-3);
        let nx = ((x1 - x0) / bucket).floor() as usize + 1;
        let ny = ((y1 - y0) / bucket).floor() as usize + 1;
        let mut buckets = vec![Vec::new(); nx * ny];
        for (k, t) in triangles.iter().enumerate() {
            let (tx0, tx1) = min_max(t.iter().map(|p| p[0]));
            let (ty0, ty1) = min_max(t.iter().map(|p| p[1]));
            let bi0 = ((tx0 - x0) / bucket).floor() as usize;
            let bi1 = (((tx1 - x0) / bucket).floor() as usize).min(nx - 1);
            let bj0 = ((ty0 - y0) / bucket).floor() as usize;
            let bj1 = (((ty1 - y0) / bucket).floor() as usize).min(ny - 1);
            for bj in bj0..=bj1 {
                for bi in bi0..=bi1 {
                    buckets[bj * nx + bi].push(k as u32);
                }
            }
        }
        Terrain {
            triangles,
            origin: [x0, y0],
            bucket,
            nx,
            ny,
            buckets,
        }
    }

    /// Whether there are no usable triangles.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The ground elevation at `(x, y)`, `None` where no triangle covers the point.
    pub fn elevation(&self, x: f64, y: f64) -> Option<f64> {
        let fi = (x - self.origin[0]) / self.bucket;
        let fj = (y - self.origin[1]) / self.bucket;
        if !(fi >= 0.0 && fj >= 0.0) {
            return None;
        }
        let (bi, bj) = (fi as usize, fj as usize);
        if bi >= self.nx || bj >= self.ny {
            return None;
        }
        self.buckets[bj * self.nx + bi]
            .iter()
            .filter_map(|&k| z_at(&self.triangles[k as usize], x, y))
            .fold(None, |best: Option<f64>, z| {
                Some(best.map_or(z, |b| b.max(z)))
            })
    }
}

fn min_max(xs: impl Iterator<Item = f64>) -> (f64, f64) {
    xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

fn plan_area(t: &[[f64; 3]; 3]) -> f64 {
    ((t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[2][0] - t[0][0]) * (t[1][1] - t[0][1])).abs()
        / 2.0
}

/// The z of triangle `t` above `(x, y)` by barycentric interpolation, `None` when outside.
fn z_at(t: &[[f64; 3]; 3], x: f64, y: f64) -> Option<f64> {
    let [a, b, c] = t;
    let det = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1]);
    if det.abs() < 1e-12 {
        return None;
    }
    let l1 = ((b[1] - c[1]) * (x - c[0]) + (c[0] - b[0]) * (y - c[1])) / det;
    let l2 = ((c[1] - a[1]) * (x - c[0]) + (a[0] - c[0]) * (y - c[1])) / det;
    let l3 = 1.0 - l1 - l2;
    const TOL: f64 = -1e-9;
    (l1 >= TOL && l2 >= TOL && l3 >= TOL).then(|| l1 * a[2] + l2 * b[2] + l3 * c[2])
}

/// The least-squares plane `z = c + gx·x + gy·y` through `samples` (x, y, z); returns
/// `(gx, gy)`, or `None` with fewer than three samples or when they are collinear.
pub fn fit_gradient(samples: &[[f64; 3]]) -> Option<(f64, f64)> {
    if samples.len() < 3 {
        return None;
    }
    let n = samples.len() as f64;
    let (mx, my, mz) = samples.iter().fold((0.0, 0.0, 0.0), |(a, b, c), s| {
        (a + s[0], b + s[1], c + s[2])
    });
    let (mx, my, mz) = (mx / n, my / n, mz / n);
    let (mut sxx, mut sxy, mut syy, mut sxz, mut syz) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for s in samples {
        let (dx, dy, dz) = (s[0] - mx, s[1] - my, s[2] - mz);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
        sxz += dx * dz;
        syz += dy * dz;
    }
    let det = sxx * syy - sxy * sxy;
    if det.abs() <= 1e-12 * (sxx * syy).max(1e-300) {
        return None;
    }
    Some(((sxz * syy - syz * sxy) / det, (syz * sxx - sxz * sxy) / det))
}

#[cfg(test)]
mod tests {
    use super::*;
    use geo::LineString;

    fn square(x0: f64, y0: f64, x1: f64, y1: f64) -> Rect {
        Rect { x0, y0, x1, y1 }
    }

    #[test]
    fn clipped_area_is_exact_for_concave_polygons_with_holes() {
        // An L shape: 10×10 minus the top-right 5×5, with a 1×1 hole at (1,1).
        let l = Polygon::new(
            LineString::from(vec![
                (0.0, 0.0),
                (10.0, 0.0),
                (10.0, 5.0),
                (5.0, 5.0),
                (5.0, 10.0),
                (0.0, 10.0),
                (0.0, 0.0),
            ]),
            vec![LineString::from(vec![
                (1.0, 1.0),
                (2.0, 1.0),
                (2.0, 2.0),
                (1.0, 2.0),
                (1.0, 1.0),
            ])],
        );
        assert!((clipped_area(&l, &square(0.0, 0.0, 10.0, 10.0)) - 74.0).abs() < 1e-9);
        assert!((clipped_area(&l, &square(4.0, 4.0, 6.0, 6.0)) - 3.0).abs() < 1e-9);
        assert!((clipped_area(&l, &square(6.0, 6.0, 9.0, 9.0))).abs() < 1e-9);
        assert!((clipped_area(&l, &square(0.0, 0.0, 1.5, 1.5)) - (2.25 - 0.25)).abs() < 1e-9);
        // A clockwise ring gives the same area.
        let cw = Polygon::new(
            LineString::from(vec![
                (0.0, 0.0),
                (0.0, 4.0),
                (4.0, 4.0),
                (4.0, 0.0),
                (0.0, 0.0),
            ]),
            vec![],
        );
        assert!((clipped_area(&cw, &square(2.0, 2.0, 10.0, 10.0)) - 4.0).abs() < 1e-9);
    }

    #[test]
    fn union_area_counts_overlaps_once() {
        let a = MultiPolygon(vec![square(0.0, 0.0, 6.0, 10.0).to_polygon()]);
        let b = MultiPolygon(vec![square(4.0, 0.0, 10.0, 10.0).to_polygon()]);
        let cell = square(0.0, 0.0, 10.0, 10.0);
        assert!((covered_area(&a, &cell) + covered_area(&b, &cell) - 120.0).abs() < 1e-9);
        assert!((union_covered_area(&[&a, &b], &cell) - 100.0).abs() < 1e-6);
    }

    #[test]
    fn supercover_includes_both_cells_at_corners() {
        let cells = supercover([0.5, 0.5], [2.5, 2.5], [0.0, 0.0], 1.0);
        for c in [(0, 0), (1, 0), (0, 1), (1, 1), (2, 1), (1, 2), (2, 2)] {
            assert!(cells.contains(&c), "{c:?} missing from {cells:?}");
        }
        assert_eq!(cells.len(), 7);
        // A shallow line: every cell it crosses, nothing else.
        let cells = supercover([0.2, 0.2], [3.8, 1.4], [0.0, 0.0], 1.0);
        assert_eq!(cells, vec![(0, 0), (1, 0), (2, 0), (2, 1), (3, 1)]);
        // Backwards and in metres with an offset origin.
        let cells = supercover([35.0, 5.0], [5.0, 5.0], [0.0, 0.0], 10.0);
        assert_eq!(cells, vec![(3, 0), (2, 0), (1, 0), (0, 0)]);
    }

    #[test]
    fn terrain_elevation_interpolates_and_takes_the_top() {
        let plane = |x: f64, y: f64| 2.0 + 0.1 * x - 0.05 * y;
        let tri = |a: [f64; 2], b: [f64; 2], c: [f64; 2], f: &dyn Fn(f64, f64) -> f64| {
            [
                [a[0], a[1], f(a[0], a[1])],
                [b[0], b[1], f(b[0], b[1])],
                [c[0], c[1], f(c[0], c[1])],
            ]
        };
        let low = |_: f64, _: f64| -10.0;
        let t = Terrain::new(vec![
            tri([0.0, 0.0], [20.0, 0.0], [20.0, 20.0], &plane),
            tri([0.0, 0.0], [20.0, 20.0], [0.0, 20.0], &plane),
            tri([0.0, 0.0], [20.0, 0.0], [20.0, 20.0], &low),
        ]);
        let z = t.elevation(13.0, 7.0).unwrap();
        assert!((z - plane(13.0, 7.0)).abs() < 1e-9);
        assert!((t.elevation(3.0, 17.0).unwrap() - plane(3.0, 17.0)).abs() < 1e-9);
        assert_eq!(t.elevation(25.0, 5.0), None);
        let samples: Vec<[f64; 3]> = [(1.0, 1.0), (9.0, 2.0), (4.0, 8.0), (15.0, 15.0)]
            .iter()
            .map(|&(x, y)| [x, y, t.elevation(x, y).unwrap()])
            .collect();
        let (gx, gy) = fit_gradient(&samples).unwrap();
        assert!((gx - 0.1).abs() < 1e-9 && (gy + 0.05).abs() < 1e-9);
        assert_eq!(fit_gradient(&samples[..2]), None);
    }
}
