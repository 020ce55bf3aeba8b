//! Logistic points: the zones machines start from and drive to, with their access cells.
//!
//! Each product whose role is logistic (`gate`, `loading`, `unloading`, `store`, `crane`,
//! `parking`) becomes a [`LogisticPoint`]: its zone cells (the cells its footprint covers by at
//! least `zone_cover`; else the cell it covers most; else the cell of its placement) and one
//! access cell: the free cell nearest the zone's centroid that is reachable (4-connected) from
//! the site gate(s). A gate's zone is every cell it overlaps; its access cell is its free cell
//! nearest its centroid (else the nearest free cell).
//!
//! When several machines share a point, [`SiteGrid::cells_for`] hands out distinct cells:
//! first the access cell, then the zone's other free reachable cells (nearest the access cell
//! first), then reachable free cells around the zone in breadth-first order.

use std::collections::{HashSet, VecDeque};

use super::error::SiteError;
use super::grid::{SiteGrid, display_name, footprint_centroid, position};
use super::rules::Role;
use crate::ifc::Product;

/// A named place on the site that a fleet file can refer to.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LogisticPoint {
    /// The product's name.
    pub name: String,
    /// The product's GlobalId.
    pub global_id: String,
    /// The role.
    pub role: Role,
    /// World centroid of the zone (a crane's position), metres.
    pub centroid: [f64; 2],
    /// The zone's cells, `[column, row]`.
    pub cells: Vec<[u32; 2]>,
    /// The free, gate-reachable cell used as start or goal.
    pub access: [u32; 2],
}

/// Places every logistic point. `specs` lists (product index, role) in product order.
pub(crate) fn place_points(
    grid: &SiteGrid,
    products: &[Product],
    specs: &[(usize, Role)],
    zone_cover: f64,
    max_distance: usize,
) -> Result<Vec<LogisticPoint>, SiteError> {
    let frame = grid.frame();
    let cell_area = grid.cell_size * grid.cell_size;
    let mut zones = Vec::with_capacity(specs.len());
    for &(idx, role) in specs {
        let p = &products[idx];
        let centroid = if role == Role::Crane {
            position(p)
        } else {
            footprint_centroid(p).or_else(|| position(p))
        };
        let Some(centroid) = centroid else { continue };
        let cover = if role == Role::Crane {
            Vec::new()
        } else {
            frame.coverage(&p.shape.footprint)
        };
        let mut cells: Vec<usize> = if role == Role::Gate {
            cover.iter().map(|(c, _)| *c).collect()
        } else {
            cover
                .iter()
                .filter(|(_, a)| *a >= zone_cover * cell_area - 1e-9)
                .map(|(c, _)| *c)
                .collect()
        };
        if cells.is_empty() {
            let best = cover
                .iter()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(c, _)| *c);
            cells.extend(best.or_else(|| frame.cell_of(centroid)));
        }
        zones.push((p, role, centroid, cells));
    }

    let nearest = |centroid: [f64; 2], ok: &dyn Fn(usize) -> bool| -> Option<usize> {
        let [ci, cj] = frame.cell_index(centroid);
        let k = max_distance as i64;
        let mut best: Option<(f64, usize)> = None;
        for j in cj - k..=cj + k {
            for i in ci - k..=ci + k {
                let Some(c) = frame.checked(i, j) else {
                    continue;
                };
                if !grid.is_free(c) || !ok(c) {
                    continue;
                }
                let m = frame.centre(c);
                let d = (m[0] - centroid[0]).hypot(m[1] - centroid[1]);
                // Ties go to the lower index (row, then column): deterministic.
                if best.is_none_or(|(bd, _)| d < bd - 1e-9) {
                    best = Some((d, c));
                }
            }
        }
        best.map(|(_, c)| c)
    };
    let no_access = |p: &Product, centroid: [f64; 2]| {
        let [x, y] = frame.cell_index(centroid);
        SiteError::NoAccessCell {
            name: display_name(p),
            global_id: p.global_id.clone(),
            x,
            y,
            max_distance,
        }
    };

    let gates: Vec<_> = zones.iter().filter(|z| z.1 == Role::Gate).collect();
    if gates.is_empty() {
        if zones.is_empty() {
            return Ok(Vec::new());
        }
        let names: Vec<_> = zones.iter().map(|z| display_name(z.0)).collect();
        return Err(SiteError::NoGate {
            points: names.join(", "),
        });
    }
    let mut seeds = Vec::new();
    for (p, _, centroid, cells) in &gates {
        // A gate's access is its own free cell nearest the centroid, else the nearest free cell.
        let own = cells
            .iter()
            .copied()
            .filter(|&c| grid.is_free(c))
            .min_by(|&a, &b| {
                dist(frame.centre(a), *centroid).total_cmp(&dist(frame.centre(b), *centroid))
            });
        let seed = own
            .or_else(|| nearest(*centroid, &|_| true))
            .ok_or_else(|| no_access(p, *centroid))?;
        seeds.push(seed);
    }
    let reachable = flood(grid, &seeds);

    let mut points = Vec::with_capacity(zones.len());
    let mut gate_k = 0;
    for (p, role, centroid, cells) in &zones {
        let access = if *role == Role::Gate {
            gate_k += 1;
            seeds[gate_k - 1]
        } else {
            nearest(*centroid, &|c| reachable[c]).ok_or_else(|| no_access(p, *centroid))?
        };
        points.push(LogisticPoint {
            name: display_name(p),
            global_id: p.global_id.clone(),
            role: *role,
            centroid: *centroid,
            cells: cells.iter().map(|&c| frame.ij(c)).collect(),
            access: frame.ij(access),
        });
    }
    Ok(points)
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Free cells reachable from `seeds` by 4-connected moves.
pub(super) fn flood(grid: &SiteGrid, seeds: &[usize]) -> Vec<bool> {
    let mut seen = vec![false; grid.width * grid.height];
    let mut queue: VecDeque<usize> = VecDeque::new();
    for &s in seeds {
        if grid.is_free(s) && !seen[s] {
            seen[s] = true;
            queue.push_back(s);
        }
    }
    while let Some(c) = queue.pop_front() {
        for n in neighbours(grid, c) {
            if grid.is_free(n) && !seen[n] {
                seen[n] = true;
                queue.push_back(n);
            }
        }
    }
    seen
}

/// The 4-neighbours of `c` inside the grid, in a fixed order (left, right, down, up).
fn neighbours(grid: &SiteGrid, c: usize) -> impl Iterator<Item = usize> {
    let (w, h) = (grid.width, grid.height);
    let (i, j) = (c % w, c / w);
    [
        (i > 0).then(|| c - 1),
        (i + 1 < w).then(|| c + 1),
        (j > 0).then(|| c - w),
        (j + 1 < h).then(|| c + w),
    ]
    .into_iter()
    .flatten()
}

impl SiteGrid {
    /// Free cells reachable from the gates (all free cells when the site has no gate).
    pub fn reachable(&self) -> Vec<bool> {
        let f = self.frame();
        let seeds: Vec<usize> = self
            .points
            .iter()
            .filter(|p| p.role == Role::Gate)
            .filter_map(|p| f.checked(i64::from(p.access[0]), i64::from(p.access[1])))
            .collect();
        if seeds.is_empty() {
            return self.layers.blocked.iter().map(Option::is_none).collect();
        }
        flood(self, &seeds)
    }

    /// Up to `n` distinct free reachable cells at logistic point `point` that are not in
    /// `taken`, in the order of the module docs (access cell first). Returns fewer when the
    /// reachable area around the point runs out.
    pub fn cells_for(
        &self,
        point: &LogisticPoint,
        n: usize,
        taken: &HashSet<[u32; 2]>,
        reachable: &[bool],
    ) -> Vec<[u32; 2]> {
        let f = self.frame();
        let idx = |c: [u32; 2]| f.checked(i64::from(c[0]), i64::from(c[1]));
        let ok = |c: usize| self.is_free(c) && reachable.get(c).copied().unwrap_or(false);
        let mut out: Vec<[u32; 2]> = Vec::with_capacity(n);
        let mut seen: HashSet<usize> = HashSet::new();
        let mut push = |c: usize, out: &mut Vec<[u32; 2]>| {
            let ij = f.ij(c);
            if seen.insert(c) && ok(c) && !taken.contains(&ij) {
                out.push(ij);
            }
        };
        let Some(access) = idx(point.access) else {
            return out;
        };
        push(access, &mut out);
        let a = f.centre(access);
        let mut zone: Vec<usize> = point.cells.iter().filter_map(|&c| idx(c)).collect();
        zone.sort_by(|&x, &y| {
            dist(f.centre(x), a)
                .total_cmp(&dist(f.centre(y), a))
                .then(x.cmp(&y))
        });
        for &c in &zone {
            if out.len() >= n {
                return out;
            }
            push(c, &mut out);
        }
        // Breadth-first outwards from the zone (and the access cell) over free reachable cells.
        let mut visited: HashSet<usize> = zone.iter().copied().chain([access]).collect();
        let mut start: Vec<usize> = visited.iter().copied().collect();
        start.sort_unstable();
        let mut queue: VecDeque<usize> = start.into();
        while let Some(c) = queue.pop_front() {
            if out.len() >= n {
                break;
            }
            for nb in neighbours(self, c) {
                if ok(nb) && visited.insert(nb) {
                    push(nb, &mut out);
                    queue.push_back(nb);
                }
            }
        }
        out.truncate(n);
        out
    }
}
