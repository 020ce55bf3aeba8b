//! Layout changes: what the advisor may do to a copy of the [`SiteGrid`], and where it looks.
//!
//! A [`Change`] is plain data (cells and values), so a suggestion can be re-applied and
//! re-planned by anyone: [`Change::apply`] returns the changed copy, never touching the input.
//! [`candidates`] proposes, around each conflict hotspot (a group of up to `max_cells` adjacent
//! hot cells), at most one change of each kind:
//! - [`Change::ImproveGround`]: give the hot cells and their neighbours the ground of their
//!   surroundings (the median roughness and slope of their free neighbours, where that is
//!   lower), the paper's "road condition changed into good condition";
//! - [`Change::OpenObstacle`]: clear blocked cells beside the hotspot, only where every product
//!   blocking them was mapped by a rule marked `movable = true` (in the built-in rules:
//!   containers, huts, stockpiles, scaffolding, formwork), never a building, pit or fence;
//! - [`Change::MoveAccess`]: move a logistic point's access cell out of the hotspot to the
//!   nearest free, reachable, cool cell of its zone or next to it.
//!
//! Invariants: deterministic (cells in grid order, ties by cell index); a change never touches
//! the outside of the site, fences, terrain gaps or steep cells.

use std::collections::BTreeSet;

use serde::Serialize;

use crate::site::{Blocked, Role, SiteGrid};

/// One cell's new layer values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CellEdit {
    /// The cell `[x, y]`.
    pub cell: [u32; 2],
    /// Its new roughness value.
    pub roughness: f64,
    /// Its new slope value.
    pub slope: f64,
}

/// A change to the site layout.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Change {
    /// Improve the ground of some cells (lower roughness and slope values).
    ImproveGround {
        /// The cells and their new values.
        edits: Vec<CellEdit>,
    },
    /// Clear obstacle cells, giving them the given ground.
    OpenObstacle {
        /// The cells and the ground they get.
        edits: Vec<CellEdit>,
        /// GlobalIds of the movable products that block them.
        products: Vec<String>,
    },
    /// Move a logistic point's access cell.
    MoveAccess {
        /// The point's index in [`SiteGrid::points`].
        point: usize,
        /// Its current access cell.
        from: [u32; 2],
        /// The new access cell.
        to: [u32; 2],
    },
}

impl Change {
    /// The cells the change is about.
    pub fn cells(&self) -> Vec<[u32; 2]> {
        match self {
            Change::ImproveGround { edits } | Change::OpenObstacle { edits, .. } => {
                edits.iter().map(|e| e.cell).collect()
            }
            Change::MoveAccess { from, to, .. } => vec![*from, *to],
        }
    }

    /// A copy of `grid` with the change applied. Cells outside the grid are ignored.
    pub fn apply(&self, grid: &SiteGrid) -> SiteGrid {
        let mut out = grid.clone();
        let idx = |c: [u32; 2]| {
            ((c[0] as usize) < grid.width && (c[1] as usize) < grid.height)
                .then(|| grid.index(c[0] as usize, c[1] as usize))
        };
        match self {
            Change::ImproveGround { edits } | Change::OpenObstacle { edits, .. } => {
                let open = matches!(self, Change::OpenObstacle { .. });
                for e in edits {
                    let Some(c) = idx(e.cell) else { continue };
                    out.layers.roughness[c] = e.roughness;
                    out.layers.slope[c] = e.slope;
                    if open && out.layers.blocked[c] == Some(Blocked::Obstacle) {
                        out.layers.blocked[c] = None;
                    }
                }
            }
            Change::MoveAccess { point, to, .. } => {
                if let Some(p) = out.points.get_mut(*point) {
                    p.access = *to;
                }
            }
        }
        out
    }
}

/// The free 4-neighbours of cell `c`, in a fixed order.
fn neighbours(grid: &SiteGrid, c: [u32; 2]) -> Vec<[u32; 2]> {
    let (x, y) = (c[0] as i64, c[1] as i64);
    [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)]
        .into_iter()
        .filter(|&(i, j)| {
            i >= 0 && j >= 0 && (i as usize) < grid.width && (j as usize) < grid.height
        })
        .map(|(i, j)| [i as u32, j as u32])
        .collect()
}

fn index(grid: &SiteGrid, c: [u32; 2]) -> usize {
    grid.index(c[0] as usize, c[1] as usize)
}

fn median(mut values: Vec<f64>) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied()
}

/// The ground of `c`'s surroundings: the median roughness and slope of its free neighbours
/// other than `skip`, `None` without free neighbours.
fn surrounding_ground(
    grid: &SiteGrid,
    c: [u32; 2],
    skip: &BTreeSet<[u32; 2]>,
) -> Option<(f64, f64)> {
    let free: Vec<usize> = neighbours(grid, c)
        .into_iter()
        .filter(|n| !skip.contains(n))
        .map(|n| index(grid, n))
        .filter(|&n| grid.is_free(n))
        .collect();
    let l = &grid.layers;
    Some((
        median(free.iter().map(|&n| l.roughness[n]).collect())?,
        median(free.iter().map(|&n| l.slope[n]).collect())?,
    ))
}

/// Groups of adjacent hot cells: from the hottest cell not yet taken, its hot 4-neighbours
/// (hottest first), up to `max_cells` cells per group and `max_groups` groups.
pub fn hotspot_groups(
    hot: &[([u32; 2], u64)],
    max_groups: usize,
    max_cells: usize,
) -> Vec<(Vec<[u32; 2]>, u64)> {
    let heat: std::collections::BTreeMap<[u32; 2], u64> = hot.iter().copied().collect();
    let mut taken: BTreeSet<[u32; 2]> = BTreeSet::new();
    let mut groups = Vec::new();
    for &(seed, _) in hot {
        if groups.len() >= max_groups {
            break;
        }
        if taken.contains(&seed) {
            continue;
        }
        let mut group = vec![seed];
        taken.insert(seed);
        let mut k = 0;
        while k < group.len() && group.len() < max_cells {
            let c = group[k];
            let (x, y) = (c[0] as i64, c[1] as i64);
            let mut next: Vec<([u32; 2], u64)> = [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)]
                .into_iter()
                .filter(|&(i, j)| i >= 0 && j >= 0)
                .map(|(i, j)| [i as u32, j as u32])
                .filter_map(|n| heat.get(&n).map(|&h| (n, h)))
                .filter(|(n, _)| !taken.contains(n))
                .collect();
            next.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
            for (n, _) in next {
                if group.len() < max_cells {
                    taken.insert(n);
                    group.push(n);
                }
            }
            k += 1;
        }
        let total = group.iter().filter_map(|c| heat.get(c)).sum();
        group.sort_by_key(|c| (c[1], c[0]));
        groups.push((group, total));
    }
    groups
}

/// A candidate change and why it was proposed.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// The change.
    pub change: Change,
    /// Why this change, in words (which products, which cells, what is wrong there).
    pub why: String,
    /// The hotspot's cells.
    pub hotspot: Vec<[u32; 2]>,
    /// Conflicts counted in the hotspot.
    pub hotspot_conflicts: u64,
}

/// Every candidate change around the hotspot `group` (see the module docs).
pub fn candidates(
    grid: &SiteGrid,
    group: &[[u32; 2]],
    conflicts: u64,
    max_cells: usize,
) -> Vec<Candidate> {
    let mut out = Vec::new();
    let candidate = |change: Change, why: String| Candidate {
        change,
        why,
        hotspot: group.to_vec(),
        hotspot_conflicts: conflicts,
    };
    let in_group: BTreeSet<[u32; 2]> = group.iter().copied().collect();
    // The hot cells and their free neighbours, in grid order.
    let mut around: BTreeSet<(u32, u32)> = BTreeSet::new();
    for &c in group {
        around.insert((c[1], c[0]));
        for n in neighbours(grid, c) {
            around.insert((n[1], n[0]));
        }
    }
    let around: Vec<[u32; 2]> = around.into_iter().map(|(y, x)| [x, y]).collect();

    // Improve ground: where the surroundings are better than the cell itself.
    let w = &grid.weights;
    let mut better: Vec<(f64, CellEdit)> = around
        .iter()
        .filter(|&&c| grid.is_free(index(grid, c)))
        .filter_map(|&c| {
            let i = index(grid, c);
            let (r, s) = surrounding_ground(grid, c, &BTreeSet::new())?;
            let (r, s) = (r.min(grid.layers.roughness[i]), s.min(grid.layers.slope[i]));
            let saving =
                w.roughness * (grid.layers.roughness[i] - r) + w.slope * (grid.layers.slope[i] - s);
            (saving > 0.0).then_some((
                saving,
                CellEdit {
                    cell: c,
                    roughness: r,
                    slope: s,
                },
            ))
        })
        .collect();
    better.sort_by(|a, b| {
        b.0.total_cmp(&a.0)
            .then((a.1.cell[1], a.1.cell[0]).cmp(&(b.1.cell[1], b.1.cell[0])))
    });
    better.truncate(max_cells);
    if !better.is_empty() {
        let mut edits: Vec<CellEdit> = better.into_iter().map(|(_, e)| e).collect();
        edits.sort_by_key(|e| (e.cell[1], e.cell[0]));
        let n_hot = edits.iter().filter(|e| in_group.contains(&e.cell)).count();
        out.push(candidate(
            Change::ImproveGround { edits },
            format!(
                "{conflicts} conflicts at this spot; {n_hot} of the changed cells are hot, the others are the rougher or steeper cells beside them that machines avoid"
            ),
        ));
    }

    // Open obstacles: blocked cells beside the hotspot whose blockers are all movable.
    let mut opened = Vec::new();
    let mut products: BTreeSet<String> = BTreeSet::new();
    let mut names: BTreeSet<String> = BTreeSet::new();
    let mut rules: BTreeSet<String> = BTreeSet::new();
    for &c in &around {
        if opened.len() >= max_cells {
            break;
        }
        if grid.layers.blocked[index(grid, c)] != Some(Blocked::Obstacle) {
            continue;
        }
        let blockers: Vec<_> = grid
            .mapping
            .iter()
            .filter(|m| m.role == Some(Role::Obstacle) && m.cells.contains(&c))
            .collect();
        if blockers.is_empty() || !blockers.iter().all(|m| m.movable) {
            continue;
        }
        let Some((r, s)) = surrounding_ground(grid, c, &BTreeSet::new()) else {
            continue;
        };
        for b in &blockers {
            products.insert(b.global_id.clone());
            rules.extend(b.rule.clone());
            names.insert(if b.name.is_empty() {
                b.class.clone()
            } else {
                b.name.clone()
            });
        }
        opened.push(CellEdit {
            cell: c,
            roughness: r,
            slope: s,
        });
    }
    if !opened.is_empty() {
        out.push(candidate(
            Change::OpenObstacle {
                edits: opened,
                products: products.into_iter().collect(),
            },
            format!(
                "{conflicts} conflicts at this spot, hemmed in by {} (a movable site facility: rule {})",
                names.into_iter().collect::<Vec<_>>().join(", "),
                rules.into_iter().collect::<Vec<_>>().join(", ")
            ),
        ));
    }

    // Move access cells out of the hotspot.
    let reachable = grid.reachable();
    let accesses: BTreeSet<[u32; 2]> = grid.points.iter().map(|p| p.access).collect();
    for (k, p) in grid.points.iter().enumerate() {
        if !in_group.contains(&p.access) {
            continue;
        }
        let mut options: BTreeSet<(u32, u32)> = BTreeSet::new();
        for &z in &p.cells {
            options.insert((z[1], z[0]));
            for n in neighbours(grid, z) {
                options.insert((n[1], n[0]));
            }
        }
        for n in neighbours(grid, p.access) {
            options.insert((n[1], n[0]));
        }
        let d = |c: [u32; 2]| c[0].abs_diff(p.access[0]) + c[1].abs_diff(p.access[1]);
        let best = options
            .into_iter()
            .map(|(y, x)| [x, y])
            .filter(|&c| {
                let i = index(grid, c);
                grid.is_free(i)
                    && reachable.get(i).copied().unwrap_or(false)
                    && !in_group.contains(&c)
                    && !accesses.contains(&c)
            })
            .min_by_key(|&c| (d(c), c[1], c[0]));
        if let Some(to) = best {
            out.push(candidate(
                Change::MoveAccess {
                    point: k,
                    from: p.access,
                    to,
                },
                format!(
                    "{conflicts} conflicts at this spot, where machines enter and leave {} '{}'",
                    p.role, p.name
                ),
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hot_cells_group_with_their_hot_neighbours() {
        let hot = vec![
            ([5, 5], 9),
            ([6, 5], 7),
            ([0, 0], 5),
            ([5, 6], 3),
            ([9, 9], 1),
        ];
        let groups = hotspot_groups(&hot, 2, 3);
        assert_eq!(groups.len(), 2);
        assert_eq!(groups[0].0, vec![[5, 5], [6, 5], [5, 6]]);
        assert_eq!(groups[0].1, 19);
        assert_eq!(groups[1], (vec![[0, 0]], 5));
        let singles = hotspot_groups(&hot, 10, 1);
        assert_eq!(singles.len(), hot.len());
    }

    #[test]
    fn medians_pick_the_middle_value() {
        assert_eq!(median(vec![9.0, 1.0, 1.0]), Some(1.0));
        assert_eq!(median(vec![]), None);
    }
}
