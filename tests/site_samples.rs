//! The site grid of every shipped sample against what its generator put there.
//!
//! The expectations come from `ifc_samples/README.md`, which lists the generator's coordinates
//! (`examples/make_samples/sites.rs`) in site-local metres: roles by element name, zone
//! rectangles, crane centres and jib radii, the steep banks. Nothing here is read back from
//! sitefleet's own output. Per sample:
//! - every listed element gets its documented role;
//! - each zone's cells are the cells its rectangle covers by at least `zone_cover` (50 %, cells
//!   covered between 40 % and 60 % may go either way), its access cell is one of them, and a
//!   crane's point is the cell of its centre;
//! - the steep bank's core cells are blocked as too steep, a flat cell is not;
//! - each crane's share of the danger layer (the layer minus the layer without that crane) is
//!   g3 = C_o / (|dx| + |dy|) in cells, C_o = 10 (the crane rules of `rules/default.toml`),
//!   with distance 0 taken as 1/2, inside the jib radius and zero outside.

use std::path::{Path, PathBuf};

use sitefleet::ifc::{Model, Product};
use sitefleet::site::{Blocked, ImportOptions, Role, Rules, SiteGrid};

/// The crane rules' intensity C_o in `rules/default.toml`.
const CRANE_INTENSITY: f64 = 10.0;

/// A zone: name, role, rectangle `[x0, y0, x1, y1]` in site-local metres.
type Zone = (&'static str, Role, [f64; 4]);

/// A crane: name, centre in site-local metres, jib radius in metres.
type Crane = (&'static str, [f64; 2], f64);

struct Sample {
    file: &'static str,
    /// World position of the site's south-west corner (the IfcSite placement).
    offset: [f64; 2],
    cells: [usize; 2],
    /// Elements and their documented role (README "Expected roles" and the per-sample table).
    roles: &'static [(&'static str, Role)],
    zones: &'static [Zone],
    /// Gate name and the two fence cells it opens.
    gates: &'static [(&'static str, [[u32; 2]; 2])],
    cranes: &'static [Crane],
    /// Core cells of the steep bank (over 25 %, the default `max_slope`).
    steep: &'static [[usize; 2]],
    /// Cells that must stay passable (flat ground, the mine's ramp).
    passable: &'static [[usize; 2]],
}

const OPEN_SITE: Sample = Sample {
    file: "open_site.ifc",
    offset: [250.0, 180.0],
    cells: [20, 13],
    roles: &[
        ("Baustraße", Role::Surface),
        ("Excavation Pit", Role::Obstacle),
        ("Stockpile:Oberboden:480001", Role::Obstacle),
        ("Trafostation T1", Role::Danger),
        ("origin", Role::Ignore),
        ("geo-reference", Role::Ignore),
    ],
    zones: &[
        ("Parking", Role::Parking, [130.0, 10.0, 190.0, 60.0]),
        ("Loading Zone A", Role::Loading, [130.0, 80.0, 150.0, 100.0]),
        (
            "Unloading Zone B",
            Role::Unloading,
            [90.0, 80.0, 120.0, 100.0],
        ),
        ("Material Store 1", Role::Store, [15.0, 15.0, 45.0, 45.0]),
        ("Lager 2", Role::Store, [130.0, 100.0, 155.0, 120.0]),
    ],
    gates: &[
        ("Gate 1", [[10, 0], [11, 0]]),
        ("Gate 2 West", [[0, 6], [0, 7]]),
    ],
    cranes: &[
        ("Tower Crane:Liebherr 172 EC-B:312345", [85.0, 105.0], 55.0),
        (
            "Tower Crane:Potain MDT 219 J10:312346",
            [125.0, 112.0],
            45.0,
        ),
    ],
    steep: &[
        [16, 9],
        [17, 9],
        [18, 9],
        [16, 10],
        [17, 10],
        [18, 10],
        [16, 11],
        [17, 11],
        [18, 11],
    ],
    passable: &[[5, 5], [10, 3], [14, 4]],
};

const CORRIDOR_SITE: Sample = Sample {
    file: "corridor_site.ifc",
    offset: [0.0, 0.0],
    cells: [17, 12],
    roles: &[
        ("Baustraße", Role::Surface),
        ("Bauzaun Nord-Ost-West", Role::Fence),
        ("Stockpile:Aushub:480101", Role::Obstacle),
        ("Building Shell:Rohbau Haus A:700001", Role::Obstacle),
        ("Building Shell:Rohbau Haus B:700002", Role::Obstacle),
        ("Trafostation", Role::Danger),
        ("origin", Role::Ignore),
        ("geo-reference", Role::Ignore),
    ],
    zones: &[
        ("Parking", Role::Parking, [95.0, 10.0, 145.0, 40.0]),
        ("Ladezone A", Role::Loading, [55.0, 10.0, 90.0, 28.0]),
        ("Material Store 1", Role::Store, [145.0, 10.0, 165.0, 40.0]),
        (
            "Entladezone Nord",
            Role::Unloading,
            [15.0, 85.0, 45.0, 105.0],
        ),
        (
            "Unloading Zone B",
            Role::Unloading,
            [110.0, 80.0, 140.0, 100.0],
        ),
        ("Lager Nord", Role::Store, [140.0, 85.0, 165.0, 110.0]),
    ],
    gates: &[("Tor 1 / Gate 1", [[3, 0], [4, 0]])],
    cranes: &[
        ("Tower Crane:Liebherr 202 EC-B:312501", [60.0, 95.0], 50.0),
        ("Kran 2:Wolff 7534 clear:312502", [125.0, 107.0], 45.0),
    ],
    steep: &[[7, 9], [8, 9], [9, 9], [7, 10], [8, 10], [9, 10]],
    // The corridor (column 8, rows 4–6) is the only way north.
    passable: &[[8, 4], [8, 5], [8, 6], [3, 2]],
};

const BRIDGE_SITE: Sample = Sample {
    file: "bridge_site.ifc",
    offset: [-90.0, -65.0],
    cells: [18, 13],
    roles: &[
        ("Temporary Bridge:Behelfsbrücke 30m:720001", Role::Surface),
        ("Baustraße West", Role::Surface),
        ("Baustraße Ost", Role::Surface),
        ("Trafo West", Role::Danger),
        ("origin", Role::Ignore),
        ("geo-reference", Role::Ignore),
    ],
    zones: &[
        ("Parking", Role::Parking, [10.0, 10.0, 50.0, 40.0]),
        ("Loading Zone A", Role::Loading, [10.0, 90.0, 40.0, 115.0]),
        ("Material Store 1", Role::Store, [50.0, 90.0, 75.0, 115.0]),
        (
            "Unloading Zone A",
            Role::Unloading,
            [110.0, 20.0, 140.0, 45.0],
        ),
        (
            "Unloading Zone B",
            Role::Unloading,
            [110.0, 85.0, 135.0, 110.0],
        ),
        ("Material Store 2", Role::Store, [145.0, 10.0, 170.0, 30.0]),
    ],
    gates: &[("Gate:Schiebetor 24m:470210", [[0, 6], [0, 7]])],
    cranes: &[
        ("Tower Crane:Liebherr 172 EC-B:312601", [150.0, 45.0], 45.0),
        ("Tower Crane:Potain MDT 178:312602", [62.0, 50.0], 40.0),
    ],
    steep: &[
        [14, 9],
        [15, 9],
        [16, 9],
        [14, 10],
        [15, 10],
        [16, 10],
        [14, 11],
        [15, 11],
        [16, 11],
    ],
    // The bridge deck (row 6 over the pits in columns 8–9) is the only crossing.
    passable: &[[8, 6], [9, 6], [3, 3]],
};

const PIT_MINE: Sample = Sample {
    file: "pit_mine.ifc",
    offset: [1000.0, 500.0],
    cells: [20, 16],
    roles: &[
        ("Förderstraße / Haul Road", Role::Surface),
        ("Crusher:Brecheranlage:730001", Role::Obstacle),
        ("Trafo Brecher", Role::Danger),
        ("origin", Role::Ignore),
        ("geo-reference", Role::Ignore),
    ],
    zones: &[
        ("Parking", Role::Parking, [60.0, 8.0, 130.0, 20.0]),
        (
            "Loading Zone Sohle",
            Role::Loading,
            [80.0, 75.0, 120.0, 95.0],
        ),
        (
            "Unloading Zone Kippe",
            Role::Unloading,
            [10.0, 60.0, 30.0, 120.0],
        ),
        ("Lager Ost", Role::Store, [170.0, 60.0, 195.0, 110.0]),
    ],
    gates: &[("Gate Süd", [[2, 0], [3, 0]])],
    cranes: &[
        ("Tower Crane:Liebherr 125 K:312401", [180.0, 145.0], 35.0),
        ("Tower Crane:Wolff 6031:312402", [20.0, 140.0], 30.0),
    ],
    // The outer bench face along the north rim (y 120–130, 50 %).
    steep: &[[6, 12], [7, 12], [8, 12], [9, 12], [10, 12], [11, 12]],
    // The ramp along row 4 (6.7 %) and the pit floor.
    passable: &[[6, 4], [8, 4], [10, 4], [12, 4], [9, 8], [10, 8]],
};

fn samples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("ifc_samples")
}

fn import(file: &str) -> (Vec<Product>, SiteGrid) {
    let model = Model::open(&samples_dir().join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
    let products = model.products().to_vec();
    let grid = grid_of(&products);
    (products, grid)
}

fn grid_of(products: &[Product]) -> SiteGrid {
    SiteGrid::build(products, &Rules::builtin(), &ImportOptions::default())
        .unwrap_or_else(|e| panic!("{e}"))
}

/// How names are found in a sample: directly, or (for the IFC2X3 re-export, whose names follow
/// Revit's `Family:Type:ElementId`) through the GlobalId the open site gave the same element.
struct Names<'a> {
    products: &'a [Product],
    /// The open site's products, when `products` is its feet re-export.
    original: Option<&'a [Product]>,
}

impl Names<'_> {
    fn global_id(&self, name: &str) -> String {
        let source = self.original.unwrap_or(self.products);
        let found: Vec<&Product> = source
            .iter()
            .filter(|p| p.name.as_deref() == Some(name))
            .collect();
        assert_eq!(found.len(), 1, "exactly one product named {name:?}");
        found[0].global_id.clone()
    }
}

fn cover(rect: [f64; 4], cell: [u32; 2]) -> f64 {
    let (x0, y0) = (f64::from(cell[0]) * 10.0, f64::from(cell[1]) * 10.0);
    let w = (rect[2].min(x0 + 10.0) - rect[0].max(x0)).max(0.0);
    let h = (rect[3].min(y0 + 10.0) - rect[1].max(y0)).max(0.0);
    w * h / 100.0
}

fn check(sample: &Sample, products: &[Product], grid: &SiteGrid, original: Option<&[Product]>) {
    let file = sample.file;
    let names = Names { products, original };
    assert_eq!([grid.width, grid.height], sample.cells, "{file}: grid size");
    for (k, want) in sample.offset.iter().enumerate() {
        assert!(
            (grid.origin[k] - want).abs() < 1e-6,
            "{file}: origin {:?}",
            grid.origin
        );
    }
    let record = |name: &str| {
        let gid = names.global_id(name);
        grid.mapping
            .iter()
            .find(|m| m.global_id == gid)
            .unwrap_or_else(|| panic!("{file}: {name} is not in the mapping"))
    };
    // Roles.
    let listed = sample
        .roles
        .iter()
        .copied()
        .chain(sample.zones.iter().map(|z| (z.0, z.1)))
        .chain(sample.gates.iter().map(|g| (g.0, Role::Gate)))
        .chain(sample.cranes.iter().map(|c| (c.0, Role::Crane)));
    for (name, role) in listed {
        let m = record(name);
        assert_eq!(m.role, Some(role), "{file}: {name}: {}", m.why);
    }
    for class_role in [("IfcGeographicElement", Role::Terrain)] {
        for m in grid.mapping.iter().filter(|m| m.class == class_role.0) {
            assert_eq!(m.role, Some(class_role.1), "{file}: {}", m.name);
        }
    }
    // Zones: cells and access cells.
    for (name, _, rect) in sample.zones {
        let point = grid
            .point(&names.global_id(name))
            .unwrap_or_else(|| panic!("{file}: no logistic point {name}"));
        for i in 0..grid.width as u32 {
            for j in 0..grid.height as u32 {
                let share = cover(*rect, [i, j]);
                let has = point.cells.contains(&[i, j]);
                if share >= 0.6 {
                    assert!(
                        has,
                        "{file}: {name} lacks cell ({i}, {j}), {share:.2} covered"
                    );
                } else if share < 0.4 {
                    assert!(
                        !has,
                        "{file}: {name} has cell ({i}, {j}), {share:.2} covered"
                    );
                }
            }
        }
        assert!(
            point.cells.contains(&point.access),
            "{file}: {name}'s access cell {:?} is outside its zone {:?}",
            point.access,
            point.cells
        );
    }
    for (name, open) in sample.gates {
        let point = grid.point(&names.global_id(name)).expect("gate point");
        assert!(
            open.contains(&point.access),
            "{file}: {name}'s access cell {:?}, expected one of {open:?}",
            point.access
        );
        for [i, j] in open {
            let c = grid.index(*i as usize, *j as usize);
            assert_eq!(
                grid.layers.blocked[c], None,
                "{file}: {name} cell ({i}, {j})"
            );
        }
    }
    for (name, centre, _) in sample.cranes {
        let point = grid.point(&names.global_id(name)).expect("crane point");
        let cell = [(centre[0] / 10.0) as u32, (centre[1] / 10.0) as u32];
        assert_eq!(point.cells, vec![cell], "{file}: {name}'s cell");
    }
    // Slope.
    for [i, j] in sample.steep {
        let c = grid.index(*i, *j);
        assert_eq!(
            grid.layers.blocked[c],
            Some(Blocked::TooSteep),
            "{file}: steep cell ({i}, {j}) at {:?} %",
            grid.layers.gradient[c]
        );
    }
    for [i, j] in sample.passable {
        let c = grid.index(*i, *j);
        assert_eq!(
            grid.layers.blocked[c], None,
            "{file}: cell ({i}, {j}) at {:?} %",
            grid.layers.gradient[c]
        );
    }
    // Each crane's penalty field.
    for (name, centre, jib) in sample.cranes {
        let gid = names.global_id(name);
        let without: Vec<Product> = products
            .iter()
            .filter(|p| p.global_id != gid)
            .cloned()
            .collect();
        let other = grid_of(&without);
        let (ci, cj) = ((centre[0] / 10.0) as i64, (centre[1] / 10.0) as i64);
        let mut inside = 0;
        for j in 0..grid.height {
            for i in 0..grid.width {
                let c = grid.index(i, j);
                let share = grid.layers.danger[c] - other.layers.danger[c];
                let (x, y) = (i as f64 * 10.0 + 5.0, j as f64 * 10.0 + 5.0);
                let reached = (x - centre[0]).hypot(y - centre[1]) <= *jib;
                let d = (i as i64 - ci).abs() + (j as i64 - cj).abs();
                let want = if !reached {
                    0.0
                } else if d == 0 {
                    2.0 * CRANE_INTENSITY
                } else {
                    CRANE_INTENSITY / d as f64
                };
                inside += usize::from(reached);
                assert!(
                    (share - want).abs() < 1e-9,
                    "{file}: {name} at ({i}, {j}), {d} cells away: {share}, expected {want}"
                );
            }
        }
        // The jib's disc holds about π r² / 100 cell centres.
        let disc = std::f64::consts::PI * jib * jib / 100.0;
        assert!(
            (inside as f64) > 0.5 * disc,
            "{file}: {name} reaches only {inside} cells"
        );
    }
}

#[test]
fn open_site_grid_matches_its_generator() {
    let (products, grid) = import(OPEN_SITE.file);
    check(&OPEN_SITE, &products, &grid, None);
}

#[test]
fn corridor_site_grid_matches_its_generator() {
    let (products, grid) = import(CORRIDOR_SITE.file);
    check(&CORRIDOR_SITE, &products, &grid, None);
}

#[test]
fn bridge_site_grid_matches_its_generator() {
    let (products, grid) = import(BRIDGE_SITE.file);
    check(&BRIDGE_SITE, &products, &grid, None);
}

#[test]
fn pit_mine_grid_matches_its_generator() {
    let (products, grid) = import(PIT_MINE.file);
    check(&PIT_MINE, &products, &grid, None);
}

#[test]
fn the_feet_export_gives_the_open_sites_grid() {
    let (original, _) = import(OPEN_SITE.file);
    let (products, grid) = import("open_site_ifc2x3_feet.ifc");
    let feet = Sample {
        file: "open_site_ifc2x3_feet.ifc",
        ..OPEN_SITE
    };
    check(&feet, &products, &grid, Some(&original));
    // The IFC2X3 terrain is the IfcSite body.
    let site = grid
        .mapping
        .iter()
        .find(|m| m.class == "IfcSite")
        .expect("site record");
    assert_eq!(site.role, Some(Role::Terrain), "{}", site.why);
}
