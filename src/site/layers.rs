//! The grid's layers: width × height matrices, row-major (`j * width + i`, row 0 at the lowest y).
//!
//! `roughness` (1/5/9), `slope` (1/5, from the terrain's per-cell gradient), `safety` (1/15),
//! `danger` (g3, see [`crate::site::danger`]) and `blocked` with the reason each cell is
//! blocked. The combined step cost of a free cell is
//! `W_roughness·roughness + W_slope·slope + W_safety·safety + W_danger·g3`.

use super::geometry::{Terrain, fit_gradient};
use super::rules::{LayerValues, Weights};

/// Why a cell cannot be entered. Listed from the strongest reason: a cell keeps the first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Blocked {
    /// Outside the IfcSite footprint.
    OutsideSite,
    /// An obstacle covers at least the configured share of the cell.
    Obstacle,
    /// Terrain is required but none covers the cell (the paper's NaN).
    NoTerrain,
    /// A fence's line crosses the cell.
    Fence,
    /// The terrain gradient exceeds the impassable threshold.
    TooSteep,
}

impl Blocked {
    /// Every reason, strongest first.
    pub const ALL: [Blocked; 5] = [
        Blocked::OutsideSite,
        Blocked::Obstacle,
        Blocked::NoTerrain,
        Blocked::Fence,
        Blocked::TooSteep,
    ];

    /// The name grid.json uses (snake_case), e.g. `outside_site`.
    pub fn as_str(self) -> &'static str {
        match self {
            Blocked::OutsideSite => "outside_site",
            Blocked::Obstacle => "obstacle",
            Blocked::NoTerrain => "no_terrain",
            Blocked::Fence => "fence",
            Blocked::TooSteep => "too_steep",
        }
    }
}

/// All layers of a grid.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Layers {
    /// Roughness value per cell (good/normal/bad ground).
    pub roughness: Vec<f64>,
    /// Slope layer value per cell (gentle/steep).
    pub slope: Vec<f64>,
    /// Terrain gradient in percent, `None` where no terrain covers the cell.
    pub gradient: Vec<Option<f64>>,
    /// Mean ground elevation in metres, `None` where no terrain covers the cell.
    pub elevation: Vec<Option<f64>>,
    /// Safety layer value per cell (safe/unsafe).
    pub safety: Vec<f64>,
    /// Danger penalty g3 per cell.
    pub danger: Vec<f64>,
    /// Why each cell is blocked, `None` for free cells.
    pub blocked: Vec<Option<Blocked>>,
}

impl Layers {
    /// The combined cost of entering cell `idx`, `None` when blocked.
    pub fn cost(&self, idx: usize, w: &Weights) -> Option<f64> {
        if self.blocked[idx].is_some() {
            return None;
        }
        Some(
            w.roughness * self.roughness[idx]
                + w.slope * self.slope[idx]
                + w.safety * self.safety[idx]
                + w.danger * self.danger[idx],
        )
    }
}

/// Samples per cell edge when fitting the terrain gradient.
const SAMPLES: usize = 4;

/// The gradient (percent) and mean elevation of the terrain over a square cell, by a
/// least-squares plane through `SAMPLES²` interpolated points. `None` when fewer than a quarter
/// of the samples fall on the terrain (the cell is essentially off the surface); a partly
/// covered cell, such as one beside a building cut out of the site body, keeps its gradient.
pub fn cell_gradient(terrain: &Terrain, x0: f64, y0: f64, size: f64) -> Option<(f64, f64)> {
    let mut samples = Vec::with_capacity(SAMPLES * SAMPLES);
    for b in 0..SAMPLES {
        for a in 0..SAMPLES {
            let x = x0 + (a as f64 + 0.5) * size / SAMPLES as f64;
            let y = y0 + (b as f64 + 0.5) * size / SAMPLES as f64;
            if let Some(z) = terrain.elevation(x, y) {
                samples.push([x, y, z]);
            }
        }
    }
    if samples.len() * 4 < SAMPLES * SAMPLES {
        return None;
    }
    let (gx, gy) = fit_gradient(&samples)?;
    let mean = samples.iter().map(|s| s[2]).sum::<f64>() / samples.len() as f64;
    Some((100.0 * gx.hypot(gy), mean))
}

/// The slope layer value for a gradient: gentle up to `steep`, steep above.
pub fn slope_value(gradient: Option<f64>, steep: f64, values: &LayerValues) -> f64 {
    match gradient {
        Some(g) if g > steep => values.slope[1],
        _ => values.slope[0],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocked_names_are_their_serialisation() {
        for b in Blocked::ALL {
            assert_eq!(serde_json::to_value(b).unwrap(), b.as_str());
        }
    }

    #[test]
    fn cell_gradient_matches_a_plane() {
        // z = 0.3 x + 0.4 y: a 50 % gradient.
        let f = |x: f64, y: f64| 0.3 * x + 0.4 * y;
        let mut tris = Vec::new();
        for j in 0..4 {
            for i in 0..4 {
                let p = |a: usize, b: usize| {
                    let (x, y) = (a as f64 * 7.0, b as f64 * 7.0);
                    [x, y, f(x, y)]
                };
                tris.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
                tris.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
            }
        }
        let t = Terrain::new(tris);
        let (g, mean) = cell_gradient(&t, 3.0, 3.0, 10.0).unwrap();
        assert!((g - 50.0).abs() < 1e-9, "{g}");
        assert!((mean - f(8.0, 8.0)).abs() < 1e-9);
        // A cell mostly off the surface has no gradient.
        assert_eq!(cell_gradient(&t, 25.0, 25.0, 10.0), None);
    }

    #[test]
    fn cost_is_the_weighted_sum() {
        let layers = Layers {
            roughness: vec![5.0, 1.0],
            slope: vec![1.0, 5.0],
            gradient: vec![None, None],
            elevation: vec![None, None],
            safety: vec![15.0, 1.0],
            danger: vec![2.5, 0.0],
            blocked: vec![None, Some(Blocked::Obstacle)],
        };
        let w = Weights {
            roughness: 2.0,
            slope: 1.0,
            safety: 0.5,
            danger: 4.0,
        };
        assert_eq!(layers.cost(0, &w), Some(10.0 + 1.0 + 7.5 + 10.0));
        assert_eq!(layers.cost(1, &w), None);
    }
}
