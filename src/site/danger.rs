//! The danger penalty g3 of the paper (Xiang et al. 2021, eq. 3):
//! g3(n) = Σ_o C_o / (|x_n − x_o| + |y_n − y_o|), in cell units, over the danger objects o whose
//! radius reaches cell n.
//!
//! Distance 0 (the cell that holds the object's position) is taken as 1/2, so the object's own
//! cell carries the finite maximum 2·C_o. It is not blocked: a crane's own cell is where it
//! loads and unloads, and an object big enough to be in the way blocks through its footprint
//! (`blocks = true` in its rule). "Reaches" means the Euclidean distance from the object's
//! position to the cell centre is at most the object's radius (a crane's jib sweeps a circle).
//! An [`rstar`] tree of the objects' reach squares finds the candidates for each cell.

use rstar::{AABB, RTree, RTreeObject};

/// A danger object: where it is, how intense, how far it reaches.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DangerObject {
    /// The product's name.
    pub name: String,
    /// The product's GlobalId.
    pub global_id: String,
    /// World position in metres (placement origin, else footprint centroid).
    pub position: [f64; 2],
    /// The cell holding the position, `[column, row]`; may lie outside the grid.
    pub cell: [i64; 2],
    /// Intensity C_o.
    pub intensity: f64,
    /// Reach of the penalty in metres.
    pub radius: f64,
    /// Cells whose centre lies within this many metres are unsafe (safety layer).
    pub safety_radius: f64,
}

struct Reach {
    idx: usize,
    envelope: AABB<[f64; 2]>,
}

impl RTreeObject for Reach {
    type Envelope = AABB<[f64; 2]>;
    fn envelope(&self) -> Self::Envelope {
        self.envelope
    }
}

/// The g3 field for a `width × height` grid whose cell `(i, j)` has its centre at
/// `centre(i, j)`; row-major (`j * width + i`).
pub fn danger_field(
    width: usize,
    height: usize,
    centre: impl Fn(usize, usize) -> [f64; 2],
    objects: &[DangerObject],
) -> Vec<f64> {
    let tree = RTree::bulk_load(
        objects
            .iter()
            .enumerate()
            .filter(|(_, o)| o.radius > 0.0 && o.intensity > 0.0)
            .map(|(idx, o)| Reach {
                idx,
                envelope: AABB::from_corners(
                    [o.position[0] - o.radius, o.position[1] - o.radius],
                    [o.position[0] + o.radius, o.position[1] + o.radius],
                ),
            })
            .collect(),
    );
    let mut field = vec![0.0; width * height];
    if tree.size() == 0 {
        return field;
    }
    for j in 0..height {
        for i in 0..width {
            let c = centre(i, j);
            let mut g = 0.0;
            for reach in tree.locate_in_envelope_intersecting(AABB::from_point(c)) {
                let o = &objects[reach.idx];
                let (dx, dy) = (c[0] - o.position[0], c[1] - o.position[1]);
                if dx * dx + dy * dy > o.radius * o.radius {
                    continue;
                }
                g += o.intensity / cell_distance([i as i64, j as i64], o.cell);
            }
            field[j * width + i] = g;
        }
    }
    field
}

/// The paper's Manhattan distance in cells, with distance 0 taken as 1/2.
pub fn cell_distance(a: [i64; 2], b: [i64; 2]) -> f64 {
    let d = (a[0] - b[0]).unsigned_abs() + (a[1] - b[1]).unsigned_abs();
    if d == 0 { 0.5 } else { d as f64 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn crane(cell: [i64; 2], intensity: f64, radius: f64) -> DangerObject {
        DangerObject {
            name: "TC".into(),
            global_id: "g".into(),
            position: [cell[0] as f64 * 10.0 + 5.0, cell[1] as f64 * 10.0 + 5.0],
            cell,
            intensity,
            radius,
            safety_radius: 0.0,
        }
    }

    #[test]
    fn field_follows_the_formula_inside_the_radius() {
        let (w, h) = (21, 15);
        let centre = |i: usize, j: usize| [i as f64 * 10.0 + 5.0, j as f64 * 10.0 + 5.0];
        let o = crane([10, 7], 12.0, 45.0);
        let f = danger_field(w, h, centre, std::slice::from_ref(&o));
        for j in 0..h {
            for i in 0..w {
                let c = centre(i, j);
                let within = (c[0] - o.position[0]).hypot(c[1] - o.position[1]) <= 45.0;
                let d = (i as i64 - 10).abs() + (j as i64 - 7).abs();
                let want = if !within {
                    0.0
                } else if d == 0 {
                    24.0
                } else {
                    12.0 / d as f64
                };
                assert!(
                    (f[j * w + i] - want).abs() < 1e-12,
                    "cell ({i},{j}): {} vs {want}",
                    f[j * w + i]
                );
            }
        }
        // Diamond-shaped level sets: equal at equal Manhattan distance.
        assert_eq!(f[7 * w + 12], f[9 * w + 10]);
        assert_eq!(f[8 * w + 11], f[7 * w + 12]);
    }

    #[test]
    fn objects_add_up() {
        let centre = |i: usize, j: usize| [i as f64 * 10.0 + 5.0, j as f64 * 10.0 + 5.0];
        let a = crane([2, 2], 10.0, 100.0);
        let b = crane([6, 2], 5.0, 100.0);
        let f = danger_field(9, 5, centre, &[a, b]);
        assert!((f[2 * 9 + 4] - (10.0 / 2.0 + 5.0 / 2.0)).abs() < 1e-12);
        assert!((f[2 * 9 + 2] - (20.0 + 5.0 / 4.0)).abs() < 1e-12);
    }
}
