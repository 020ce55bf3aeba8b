//! The slope layer on the corpus's terrain files against slopes worked out by hand (issue #3).
//!
//! For each file one grid cell lies wholly inside one terrain triangle, so the terrain over the
//! cell is that triangle's plane and the cell's gradient is the plane's: with `u = p1 − p0`,
//! `v = p2 − p0` and the normal `n = u × v`, gradient = 100 · √(nx² + ny²) / |nz| percent. The
//! triangles are the files' own (world metres, as the importer places them; the test first checks
//! that the model really holds each one), and the arithmetic is written out at each case.

mod support;

use sitefleet::ifc::Model;
use sitefleet::site::{ImportOptions, Rules, SiteGrid};

/// One hand-checked cell.
struct Case {
    file: &'static str,
    /// Cell edge of the grid, metres: small enough for a cell to fit inside one triangle.
    cell_size: f64,
    /// The cell `(i, j)`.
    cell: (usize, usize),
    /// The triangle's corners `p0, p1, p2` (x, y, z in metres).
    triangle: [[f64; 3]; 3],
    /// The gradient in percent, by hand (see each case).
    gradient_pct: f64,
}

const CASES: [Case; 3] = [
    // Sogelink IfcTriangulatedIrregularNetwork on IfcGeographicElement 'TN':
    //   u = p1 − p0 = (3.0160, −14.4615, −1.1700), v = p2 − p0 = (25.3439, −2.0694, 0.1500)
    //   n = u × v = (−14.4615·0.15 − (−1.17)(−2.0694), −1.17·25.3439 − 3.0160·0.15,
    //                3.0160·(−2.0694) − (−14.4615)·25.3439) = (−4.5904, −30.1048, 360.2700)
    //   √(4.5904² + 30.1048²) = √(21.0718 + 906.2990) = 30.4528; 30.4528 / 360.2700 = 8.4528 %
    Case {
        file: "Sogelink_Terrain_IfcGeographicElement_IfcTriangulatedIrregularNetwork.ifc",
        cell_size: 2.0,
        cell: (50, 50),
        triangle: [
            [826.929016430664, 4853.969496728516, 76.98999977111816],
            [829.9449923828124, 4839.508002282715, 75.81999969482422],
            [852.2729495361327, 4851.900145532227, 77.14000034332275],
        ],
        gradient_pct: 8.4528,
    },
    // Bentley 'Survey Terrain' (IfcTriangulatedFaceSet, georeferenced coordinates):
    //   u = (4.1442, 0.1048, −0.3946), v = (−2.7121, 7.7412, −0.5105)
    //   n = (0.1048·(−0.5105) − (−0.3946)·7.7412, −0.3946·(−2.7121) − 4.1442·(−0.5105),
    //        4.1442·7.7412 − 0.1048·(−2.7121)) = (3.0011, 3.1857, 32.3651)
    //   √(3.0011² + 3.1857²) = √(9.0066 + 10.1487) = 4.3767; 4.3767 / 32.3651 = 13.5227 %
    Case {
        file: "Bentley_Terrain.ifc",
        cell_size: 1.0,
        cell: (14, 533),
        triangle: [
            [492975.16856260254, 149393.37090108302, 374.70167568040404],
            [492979.3127429004, 149393.47566792872, 374.3070949585489],
            [492972.4564196582, 149401.11211202052, 374.19119456124815],
        ],
        gradient_pct: 13.5227,
    },
    // FZK-Haus: the IfcSite 'Gelaende' body is a terrain slab whose top face lies at z = 0:
    //   u = (−3, −13, 0), v = (0, −16, 0), n = (0, 0, 48): flat, 0 %
    Case {
        file: "AC20-FZK-Haus.ifc",
        cell_size: 1.0,
        cell: (17, 6),
        triangle: [[15.0, 13.0, 0.0], [12.0, 0.0, 0.0], [15.0, -3.0, 0.0]],
        gradient_pct: 0.0,
    },
];

/// The gradient of the plane through `t`, percent (the formula the hand arithmetic follows).
fn plane_gradient(t: &[[f64; 3]; 3]) -> f64 {
    let u = [0, 1, 2].map(|k| t[1][k] - t[0][k]);
    let v = [0, 1, 2].map(|k| t[2][k] - t[0][k]);
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    100.0 * n[0].hypot(n[1]) / n[2].abs()
}

/// Whether `(x, y)` lies inside the plan projection of `t` (edges included).
fn inside(t: &[[f64; 3]; 3], x: f64, y: f64) -> bool {
    let side = |a: [f64; 3], b: [f64; 3]| (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]);
    let s = [side(t[0], t[1]), side(t[1], t[2]), side(t[2], t[0])];
    s.iter().all(|&d| d >= 0.0) || s.iter().all(|&d| d <= 0.0)
}

#[test]
fn slope_cells_match_the_hand_computed_triangle_gradients() {
    let Some(shared) = support::require_shared("slope_cells_match_hand_computed_gradients") else {
        return;
    };
    for case in &CASES {
        let file = case.file;
        let model = Model::open(&shared.join("ifc_samples").join(file))
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        let holds = model.products().iter().any(|p| {
            p.shape.triangles.iter().any(|t| {
                t.iter()
                    .flatten()
                    .zip(case.triangle.iter().flatten())
                    .all(|(a, b)| (a - b).abs() < 1e-6)
            })
        });
        assert!(holds, "{file}: no terrain triangle {:?}", case.triangle);
        let hand = plane_gradient(&case.triangle);
        assert!(
            (hand - case.gradient_pct).abs() < 1e-4,
            "{file}: the written arithmetic gives {} %, the formula {hand} %",
            case.gradient_pct
        );

        let options = ImportOptions {
            cell_size: Some(case.cell_size),
            ..ImportOptions::default()
        };
        let grid = SiteGrid::build(model.products(), &Rules::builtin(), &options)
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        let (i, j) = case.cell;
        let x0 = grid.origin[0] + i as f64 * grid.cell_size;
        let y0 = grid.origin[1] + j as f64 * grid.cell_size;
        let s = grid.cell_size;
        for (x, y) in [(x0, y0), (x0 + s, y0), (x0, y0 + s), (x0 + s, y0 + s)] {
            assert!(
                inside(&case.triangle, x, y),
                "{file}: corner ({x}, {y}) of cell ({i}, {j}) is off the triangle"
            );
        }
        let ours = grid.layers.gradient[grid.index(i, j)]
            .unwrap_or_else(|| panic!("{file}: cell ({i}, {j}) has no gradient"));
        assert!(
            (ours - case.gradient_pct).abs() < 1e-3,
            "{file}: cell ({i}, {j}) gradient {ours} %, by hand {} %",
            case.gradient_pct
        );
    }
}
