//! The committed samples hold what `ifc_samples/README.md` and `docs/fleet.md` promise, checked
//! from the files' text alone (not from the generator): schema and units, unique valid GlobalIds,
//! the cranes' jib radii, the steep terrain patches and the mine's passable ramp, and fleets whose
//! points all exist in their model.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use sitefleet::ifc::write::GlobalId;

fn samples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("ifc_samples")
}

/// One `#n=KEYWORD(args);` line of a committed sample (the writer puts one entity per line).
struct Entity {
    keyword: String,
    args: String,
}

struct Model {
    schema: String,
    entities: BTreeMap<u32, Entity>,
}

fn open(name: &str) -> Model {
    let text = std::fs::read_to_string(samples_dir().join(name)).expect("sample is committed");
    assert!(text.is_ascii(), "{name} must be 7-bit ASCII");
    let schema = text
        .lines()
        .find_map(|l| l.strip_prefix("FILE_SCHEMA(('"))
        .and_then(|rest| rest.split('\'').next())
        .expect("FILE_SCHEMA")
        .to_owned();
    let mut entities = BTreeMap::new();
    for line in text.lines().filter(|l| l.starts_with('#')) {
        let (id, rest) = line.split_once('=').expect("#n=");
        let (keyword, args) = rest.split_once('(').expect("KEYWORD(");
        let args = args.strip_suffix(");").expect("ends in );").to_owned();
        let id: u32 = id[1..].parse().expect("numeric id");
        let previous = entities.insert(
            id,
            Entity {
                keyword: keyword.to_owned(),
                args,
            },
        );
        assert!(previous.is_none(), "{name}: #{id} defined twice");
    }
    Model { schema, entities }
}

impl Model {
    fn of_type<'a>(&'a self, keyword: &'a str) -> impl Iterator<Item = (&'a u32, &'a Entity)> + 'a {
        self.entities
            .iter()
            .filter(move |(_, e)| e.keyword == keyword)
    }

    /// The quoted first argument (GlobalId) and third argument (Name) of rooted entities.
    fn rooted(&self) -> impl Iterator<Item = (&Entity, String, Option<String>)> {
        self.entities.values().filter_map(|e| {
            let gid = e.args.strip_prefix('\'')?.split('\'').next()?.to_owned();
            (gid.len() == 22).then_some(())?;
            let after_owner = e.args.splitn(3, ',').nth(2)?;
            let name = after_owner
                .strip_prefix('\'')
                .and_then(|s| s.split('\'').next())
                .map(str::to_owned);
            Some((e, gid, name))
        })
    }
}

const SAMPLES: [&str; 5] = [
    "open_site.ifc",
    "corridor_site.ifc",
    "bridge_site.ifc",
    "pit_mine.ifc",
    "open_site_ifc2x3_feet.ifc",
];

#[test]
fn schemas_units_and_spatial_structure_are_as_documented() {
    for name in SAMPLES {
        let model = open(name);
        let feet = name.contains("feet");
        assert_eq!(model.schema, if feet { "IFC2X3" } else { "IFC4" }, "{name}");
        assert_eq!(
            model.of_type("IFCPROJECT").count(),
            1,
            "{name}: one project"
        );
        assert_eq!(model.of_type("IFCSITE").count(), 1, "{name}: one site");
        let assignment = model
            .of_type("IFCUNITASSIGNMENT")
            .next()
            .expect("unit assignment")
            .1;
        let length_unit = assignment
            .args
            .trim_matches(|c| c == '(' || c == ')')
            .split(',')
            .filter_map(|r| {
                model
                    .entities
                    .get(&r.trim_start_matches('#').parse::<u32>().ok()?)
            })
            .find(|u| u.args.contains(".LENGTHUNIT."))
            .expect("a length unit is assigned");
        if feet {
            assert_eq!(length_unit.keyword, "IFCCONVERSIONBASEDUNIT", "{name}");
            assert!(
                length_unit.args.contains("'FOOT'"),
                "{name}: {}",
                length_unit.args
            );
            assert_eq!(
                model.of_type("IFCSPATIALZONE").count(),
                0,
                "{name}: no zones in IFC2X3"
            );
            assert!(model.of_type("IFCOWNERHISTORY").count() == 1);
        } else {
            assert_eq!(length_unit.args, "*,.LENGTHUNIT.,$,.METRE.", "{name}");
            assert_eq!(
                model.of_type("IFCGEOGRAPHICELEMENT").count(),
                1,
                "{name}: one terrain"
            );
            assert!(
                model.of_type("IFCSPATIALZONE").count() >= 4,
                "{name}: loading, unloading, store, parking"
            );
        }
    }
    let georeferenced: Vec<_> = SAMPLES
        .iter()
        .filter(|n| open(n).of_type("IFCMAPCONVERSION").count() == 1)
        .collect();
    assert_eq!(
        georeferenced,
        [&"open_site.ifc", &"corridor_site.ifc", &"bridge_site.ifc"]
    );
}

#[test]
fn global_ids_are_valid_and_unique_within_each_file() {
    for name in SAMPLES {
        let model = open(name);
        let mut seen = BTreeSet::new();
        let mut n_rooted = 0;
        for (e, gid, _) in model.rooted() {
            assert!(
                GlobalId::parse(&gid).is_some(),
                "{name}: {} has bad GlobalId {gid}",
                e.keyword
            );
            assert!(
                seen.insert(gid.clone()),
                "{name}: GlobalId {gid} used twice"
            );
            n_rooted += 1;
        }
        assert!(
            n_rooted > 40,
            "{name}: only {n_rooted} rooted entities found"
        );
    }
}

fn jib_radii(model: &Model) -> Vec<f64> {
    let mut radii: Vec<f64> = model
        .of_type("IFCPROPERTYSINGLEVALUE")
        .filter_map(|(_, e)| {
            let value = e
                .args
                .strip_prefix("'JibRadius',$,IFCPOSITIVELENGTHMEASURE(")?;
            value.split(')').next()?.parse().ok()
        })
        .collect();
    radii.sort_by(f64::total_cmp);
    radii
}

#[test]
fn cranes_have_the_documented_jib_radii() {
    let expected: [(&str, [f64; 2]); 4] = [
        ("open_site.ifc", [45.0, 55.0]),
        ("corridor_site.ifc", [45.0, 50.0]),
        ("bridge_site.ifc", [40.0, 45.0]),
        ("pit_mine.ifc", [30.0, 35.0]),
    ];
    for (name, radii) in expected {
        assert_eq!(jib_radii(&open(name)), radii, "{name}");
    }
    let feet = jib_radii(&open("open_site_ifc2x3_feet.ifc"));
    assert_eq!(feet.len(), 2);
    for (ft, m) in feet.iter().zip([45.0, 55.0]) {
        assert!((ft * 0.3048 - m).abs() < 1e-5, "{ft} ft is not {m} m");
    }
}

/// The TIN of an IFC4 sample as a height lookup on its 5 m vertex grid (site-local metres).
fn terrain(name: &str) -> BTreeMap<(i64, i64), f64> {
    let model = open(name);
    let (_, list) = model
        .of_type("IFCCARTESIANPOINTLIST3D")
        .next()
        .expect("terrain points");
    list.args
        .trim_start_matches("((")
        .trim_end_matches("))")
        .split("),(")
        .map(|p| {
            let c: Vec<f64> = p.split(',').map(|v| v.parse().expect("real")).collect();
            ((c[0].round() as i64, c[1].round() as i64), c[2])
        })
        .collect()
}

/// Gradient in % of the least-squares plane through the 3 × 3 vertices of 10 m cell (col, row).
fn cell_gradient(heights: &BTreeMap<(i64, i64), f64>, col: i64, row: i64) -> f64 {
    let (mut sxz, mut syz, mut sxx, mut syy) = (0.0, 0.0, 0.0, 0.0);
    for dx in [0, 5, 10] {
        for dy in [0, 5, 10] {
            let z = heights[&(10 * col + dx, 10 * row + dy)];
            // Centred coordinates make the normal equations diagonal.
            let (x, y) = ((dx - 5) as f64, (dy - 5) as f64);
            sxz += x * z;
            syz += y * z;
            sxx += x * x;
            syy += y * y;
        }
    }
    100.0 * (sxz / sxx).hypot(syz / syy)
}

#[test]
fn each_site_has_its_documented_steep_bank_and_is_gentle_elsewhere() {
    // (file, cells, bank rise / run, base gradient (x, y) in %, columns × rows of the whole site)
    let banks = [
        (
            "open_site.ifc",
            (16..=18, 9..=11),
            9.0 / 30.0,
            (1.5, 0.8),
            (15..=19, 9..=12),
            (20, 13),
        ),
        (
            "corridor_site.ifc",
            (7..=9, 9..=10),
            7.5 / 25.0,
            (1.0, 1.2),
            (6..=10, 9..=11),
            (17, 12),
        ),
        (
            "bridge_site.ifc",
            (14..=16, 9..=11),
            8.0 / 30.0,
            (2.0, -0.5),
            (13..=17, 9..=12),
            (18, 13),
        ),
    ];
    for (name, (cols, rows), rise, (bx, by), (near_cols, near_rows), (width, height)) in banks {
        let heights = terrain(name);
        let expected = f64::hypot(bx, by + 100.0 * rise);
        for col in cols.clone() {
            for row in rows.clone() {
                let g = cell_gradient(&heights, col, row);
                assert!(
                    (g - expected).abs() < 0.2,
                    "{name} cell ({col}, {row}): {g:.1} %, expected {expected:.1} %"
                );
            }
        }
        for col in 0..width {
            for row in 0..height {
                if !(near_cols.contains(&col) && near_rows.contains(&row)) {
                    let g = cell_gradient(&heights, col, row);
                    assert!(
                        g < 8.0,
                        "{name} cell ({col}, {row}) is {g:.1} %, outside the documented bank"
                    );
                }
            }
        }
    }
}

#[test]
fn the_mine_ramp_is_passable_and_the_bench_faces_are_steep() {
    let heights = terrain("pit_mine.ifc");
    let ramp = (4..=16)
        .map(|c| (c, 4))
        .chain((6..=8).map(|r| (4, r)))
        .chain((5..=6).map(|c| (c, 8)));
    for (col, row) in ramp {
        let g = cell_gradient(&heights, col, row);
        assert!(g < 8.0, "ramp cell ({col}, {row}) is {g:.1} %");
    }
    for col in 7..=12 {
        for row in 7..=9 {
            let g = cell_gradient(&heights, col, row);
            assert!(g < 2.0, "pit floor cell ({col}, {row}) is {g:.1} %");
        }
    }
    // The first bench face along the north rim and the second one south of the floor.
    for (col, row) in (5..=14).map(|c| (c, 12)).chain((7..=12).map(|c| (c, 6))) {
        let g = cell_gradient(&heights, col, row);
        assert!(g > 40.0, "bench face cell ({col}, {row}) is only {g:.1} %");
    }
    let floor = heights[&(100, 85)];
    let rim = heights[&(100, 135)];
    assert!(
        (rim - floor - 10.0).abs() < 0.5,
        "pit depth {:.2} m",
        rim - floor
    );
}

/// Fleet file → the IFC it belongs to, and how many machines it must have.
const FLEETS: [(&str, &str, usize); 6] = [
    ("open_site.fleet.toml", "open_site.ifc", 20),
    ("open_site_50.fleet.toml", "open_site.ifc", 50),
    ("corridor_site.fleet.toml", "corridor_site.ifc", 15),
    ("bridge_site.fleet.toml", "bridge_site.ifc", 12),
    ("pit_mine.fleet.toml", "pit_mine.ifc", 10),
    (
        "open_site_ifc2x3_feet.fleet.toml",
        "open_site_ifc2x3_feet.ifc",
        20,
    ),
];

#[test]
fn fleets_follow_docs_fleet_md_and_name_points_of_their_model() {
    const KEYS: [&str; 7] = [
        "id",
        "kind",
        "speed_kmh",
        "priority",
        "from",
        "to",
        "shifts",
    ];
    for (fleet, ifc, n_machines) in FLEETS {
        let text = std::fs::read_to_string(samples_dir().join(fleet)).expect("fleet is committed");
        let doc: toml::Table = toml::from_str(&text).unwrap_or_else(|e| panic!("{fleet}: {e}"));
        assert_eq!(doc["version"].as_integer(), Some(1), "{fleet}");
        assert!(
            doc["project_start"].as_str().is_some_and(|s| s.len() == 25),
            "{fleet}"
        );
        let machines = doc["machine"].as_array().expect("[[machine]]");
        assert_eq!(machines.len(), n_machines, "{fleet}");

        let model = open(ifc);
        let mut points: BTreeMap<String, String> = BTreeMap::new();
        for (e, gid, name) in model.rooted() {
            let logistic = matches!(
                e.keyword.as_str(),
                "IFCSPATIALZONE" | "IFCDOOR" | "IFCTRANSPORTELEMENT"
            ) || name.as_deref().is_some_and(|n| {
                ["Crane", "Kran", "Gate", "Zone", "Parking", "Store", "Lager"]
                    .iter()
                    .any(|w| n.contains(w))
            });
            if let (true, Some(name)) = (logistic, name) {
                points.insert(gid, name.clone());
                points.insert(name.to_lowercase(), name);
            }
        }
        let mut ids = BTreeSet::new();
        for m in machines {
            let m = m.as_table().expect("machine table");
            assert!(
                m.keys().all(|k| KEYS.contains(&k.as_str())),
                "{fleet}: unknown key in {m:?}"
            );
            let id = m["id"].as_str().expect("id");
            assert!(
                !id.is_empty() && ids.insert(id.to_owned()),
                "{fleet}: id {id:?}"
            );
            let speed = m["speed_kmh"].as_float().expect("speed");
            let range = match m["kind"].as_str().expect("kind") {
                "excavator" => 3.0..=8.0,
                "dump_truck" | "haul_truck" => 15.0..=25.0,
                "wheel_loader" => 10.0..=20.0,
                _ => 5.0..=25.0,
            };
            assert!(range.contains(&speed), "{fleet} {id}: {speed} km/h");
            assert!(
                (1..=3).contains(&m["priority"].as_integer().expect("priority")),
                "{fleet} {id}"
            );
            for end in ["from", "to"] {
                let point = m[end].as_str().expect("point");
                let found = points
                    .get(point)
                    .or_else(|| points.get(&point.to_lowercase()));
                assert!(
                    found.is_some(),
                    "{fleet} {id}: {end} = {point:?} is not a logistic point of {ifc}"
                );
            }
        }
    }
}

#[test]
fn the_feet_export_keeps_the_open_sites_global_ids() {
    const PRODUCTS: [&str; 10] = [
        "IFCBUILDINGELEMENTPROXY",
        "IFCSPATIALZONE",
        "IFCSLAB",
        "IFCRAILING",
        "IFCDOOR",
        "IFCTRANSFORMER",
        "IFCGEOGRAPHICELEMENT",
        "IFCSITE",
        "IFCBUILDING",
        "IFCPROJECT",
    ];
    let products = |name: &str| -> BTreeMap<String, String> {
        open(name)
            .rooted()
            .filter(|(e, _, _)| PRODUCTS.contains(&e.keyword.as_str()))
            .map(|(e, gid, _)| (gid, e.keyword.clone()))
            .collect()
    };
    let (metres, feet) = (
        products("open_site.ifc"),
        products("open_site_ifc2x3_feet.ifc"),
    );
    assert!(feet.len() > 20, "{} products in the feet file", feet.len());
    for (gid, keyword) in &feet {
        assert!(
            metres.contains_key(gid),
            "feet {keyword} {gid} has no counterpart in open_site.ifc"
        );
    }
    let only_metres: Vec<&String> = metres
        .iter()
        .filter(|(g, _)| !feet.contains_key(*g))
        .map(|(_, k)| k)
        .collect();
    assert_eq!(
        only_metres,
        ["IFCGEOGRAPHICELEMENT"],
        "only the terrain changes kind"
    );
}
