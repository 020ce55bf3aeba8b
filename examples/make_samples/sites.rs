//! The five sample sites and their fleets, in site-local metres (x east, y north, origin at the
//! site's south-west corner). `ifc_samples/README.md` describes each one; keep the two in step.

use super::{
    Class, Element, Fleet, Geom, Logistic, Machine, MapConversion, Prop, Schema, Site,
    element_global_id, written_name,
};

/// All samples, in writing order.
pub fn all() -> Vec<Site> {
    vec![
        open_site(Schema::Ifc4),
        corridor_site(),
        bridge_site(),
        pit_mine(),
        open_site(Schema::Ifc2x3),
    ]
}

const FENCE_HEIGHT: f64 = 2.0;
const UNICLASS_CRANE: (&str, &str) = ("TE_30_10_10_89", "Tower cranes");
const UNICLASS_LOADING: (&str, &str) = ("SL_30_90_48", "Loading docks");
const UNICLASS_STORE: (&str, &str) = ("SL_30_90_84", "Storage yards");
const UNICLASS_HOARDING: (&str, &str) = ("TE_20_80_80", "Hoardings");

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f64; 2]> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
}

fn clamp01(t: f64) -> f64 {
    t.clamp(0.0, 1.0)
}

/// An earth bank: rises by `h` from `y0` to `y1` (the steep patch, gradient h / (y1 - y0)),
/// full height between `x0` and `x1`, tapering to nothing over `side` metres beyond them.
fn bank(x: f64, y: f64, [x0, x1, y0, y1]: [f64; 4], h: f64, side: f64) -> f64 {
    let across = clamp01((x - (x0 - side)) / side).min(clamp01((x1 + side - x) / side));
    h * clamp01((y - y0) / (y1 - y0)) * across
}

fn zone(
    kind: &'static str,
    name: &str,
    long: &'static str,
    role: Logistic,
    r: [f64; 4],
) -> Element {
    let mut e = Element::new(
        Class::Zone(kind),
        name,
        Geom::Area {
            points: rect(r[0], r[1], r[2], r[3]),
            height: 2.0,
        },
    );
    e.long_name = Some(long);
    e.logistic = Some(role);
    e.uniclass = match role {
        Logistic::Loading | Logistic::Unloading => Some(UNICLASS_LOADING),
        Logistic::Store => Some(UNICLASS_STORE),
        _ => None,
    };
    e.object_type = Some(match role {
        Logistic::Loading => "Loading Zone",
        Logistic::Unloading => "Unloading Zone",
        Logistic::Store => "Material Store",
        _ => "Parking",
    });
    e.psets.push((
        "Pset_SpatialZoneCommon",
        vec![
            ("Reference", Prop::Identifier("Site Zone")),
            ("IsExternal", Prop::Bool(true)),
        ],
    ));
    e
}

fn crane(
    class: Class,
    name: &str,
    center: [f64; 2],
    jib: f64,
    hook: f64,
    max_load_kg: f64,
    maker: &'static str,
) -> Element {
    let mut e = Element::new(
        class,
        name,
        Geom::Box {
            center,
            size: [6.0, 6.0],
            height: hook + 6.0,
            rotation_deg: 0.0,
        },
    );
    e.object_type = Some("Tower Crane");
    e.uniclass = Some(UNICLASS_CRANE);
    e.material = Some("Stahl S355 / Steel S355");
    e.logistic = Some(Logistic::Crane);
    e.psets.push((
        "SiteLogistics_TowerCrane",
        vec![
            ("JibRadius", Prop::Length(jib)),
            ("HookHeight", Prop::Length(hook)),
            ("MaxLoad", Prop::Mass(max_load_kg)),
            ("Manufacturer", Prop::Label(maker)),
        ],
    ));
    e.psets.push((
        "Pset_BuildingElementProxyCommon",
        vec![("Reference", Prop::Identifier("Tower Crane"))],
    ));
    e
}

fn fence(class: Class, name: &str, points: Vec<[f64; 2]>) -> Element {
    let mut e = Element::new(
        class,
        name,
        Geom::Line {
            points,
            height: FENCE_HEIGHT,
            thickness: 0.1,
        },
    );
    e.object_type = Some("Fence:Bauzaun");
    e.uniclass = Some(UNICLASS_HOARDING);
    e.material = Some("Stahlgitter / Steel mesh");
    e.psets.push((
        "Pset_RailingCommon",
        vec![
            ("Height", Prop::Length(FENCE_HEIGHT)),
            ("IsExternal", Prop::Bool(true)),
        ],
    ));
    e
}

fn gate(class: Class, name: &str, center: [f64; 2], width: f64, rotation_deg: f64) -> Element {
    let mut e = Element::new(
        class,
        name,
        Geom::Box {
            center,
            size: [width, 0.2],
            height: FENCE_HEIGHT,
            rotation_deg,
        },
    );
    e.object_type = Some("Gate");
    e.logistic = Some(Logistic::Gate);
    e.psets
        .push(("Pset_DoorCommon", vec![("IsExternal", Prop::Bool(true))]));
    e
}

fn road(
    name: &str,
    long: &'static str,
    points: Vec<[f64; 2]>,
    object_type: &'static str,
) -> Element {
    let mut e = Element::new(
        Class::Slab,
        name,
        Geom::Area {
            points,
            height: 0.3,
        },
    );
    e.object_type = Some(object_type);
    e.long_name = Some(long);
    e.z_offset = -0.3;
    e.material = Some("Asphalt");
    e
}

fn block(name: &str, object_type: &'static str, r: [f64; 4], height: f64) -> Element {
    let center = [(r[0] + r[2]) / 2.0, (r[1] + r[3]) / 2.0];
    let size = [r[2] - r[0], r[3] - r[1]];
    let mut e = Element::new(
        Class::Proxy,
        name,
        Geom::Box {
            center,
            size,
            height,
            rotation_deg: 0.0,
        },
    );
    e.object_type = Some(object_type);
    e
}

fn pit(name: &str, long: &'static str, r: [f64; 4], depth: f64) -> Element {
    let mut e = block(name, "Excavation Pit", r, depth);
    e.long_name = Some(long);
    e.z_offset = -depth;
    e
}

fn hut(name: &str, center: [f64; 2], size: [f64; 2], rotation_deg: f64) -> Element {
    let mut e = Element::new(
        Class::Proxy,
        name,
        Geom::Box {
            center,
            size,
            height: 2.6,
            rotation_deg,
        },
    );
    e.object_type = Some("Site Hut");
    e.in_building = true;
    e.material = Some("Stahl / Steel");
    e.psets.push((
        "Pset_BuildingElementProxyCommon",
        vec![("Reference", Prop::Identifier("Container"))],
    ));
    e
}

/// A group of huts in the site facilities building, in building-local metres.
fn huts(prefix: u32) -> Vec<Element> {
    const TWENTY_FT: [f64; 2] = [6.06, 2.44];
    vec![
        hut(
            &format!("Site Hut:Container 20ft:{}", prefix + 1),
            [4.0, 3.0],
            TWENTY_FT,
            0.0,
        ),
        hut(
            &format!("Site Hut:Container 20ft:{}", prefix + 2),
            [4.0, 7.0],
            TWENTY_FT,
            0.0,
        ),
        hut(
            &format!("Site Hut:Container 20ft:{}", prefix + 3),
            [4.0, 11.0],
            TWENTY_FT,
            0.0,
        ),
        hut(
            &format!("Site Hut:Sanitärcontainer 10ft:{}", prefix + 4),
            [13.0, 4.0],
            [2.99, 2.44],
            0.0,
        ),
        // Set at an angle on purpose: the one rotated placement of each sample.
        hut(
            &format!("Site Hut:Container 20ft:{}", prefix + 5),
            [16.0, 14.0],
            TWENTY_FT,
            30.0,
        ),
    ]
}

fn transformer(class: Class, name: &str, center: [f64; 2]) -> Element {
    let mut e = Element::new(
        class,
        name,
        Geom::Box {
            center,
            size: [3.0, 2.5],
            height: 2.5,
            rotation_deg: 0.0,
        },
    );
    e.object_type = Some("Transformer");
    e.long_name = Some("Baustromverteiler mit Trafo 20 kV / 400 V");
    e.psets.push((
        "Pset_Risk",
        vec![
            ("NatureOfRisk", Prop::Label("Electrocution")),
            ("AssessmentOfRisk", Prop::Label("HIGH")),
            ("AffectsSurroundings", Prop::Bool(true)),
            (
                "PreventiveMeassures",
                Prop::Text("Keep 10 m clear; Abstand halten"),
            ),
        ],
    ));
    e.psets.push((
        "Pset_TransformerTypeCommon",
        vec![
            ("PrimaryVoltage", Prop::Voltage(20_000.0)),
            ("SecondaryVoltage", Prop::Voltage(400.0)),
        ],
    ));
    e.psets.push((
        "SiteLogistics_Hazard",
        vec![("HazardRadius", Prop::Length(10.0))],
    ));
    e
}

/// SketchUp-style helper proxies that the site rules must ignore.
fn helpers() -> Vec<Element> {
    ["origin", "geo-reference"]
        .into_iter()
        .enumerate()
        .map(|(i, name)| {
            let mut e = Element::new(
                Class::Proxy,
                name,
                Geom::Box {
                    center: [i as f64, i as f64],
                    size: [0.1, 0.1],
                    height: 0.1,
                    rotation_deg: 0.0,
                },
            );
            e.keep_name = true;
            e
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Open site (paper maps 1-2): 200 m x 130 m.

fn open_site_terrain(x: f64, y: f64) -> f64 {
    0.015 * x + 0.008 * y + bank(x, y, [160.0, 190.0, 90.0, 120.0], 9.0, 5.0)
}

fn open_site(schema: Schema) -> Site {
    let feet = schema == Schema::Ifc2x3;
    let fence_class = if feet { Class::Proxy } else { Class::Railing };
    let mut elements = vec![
        fence(
            fence_class,
            "Fence:Bauzaun 2.0m:470001",
            vec![
                [122.0, 5.0],
                [195.0, 5.0],
                [195.0, 125.0],
                [5.0, 125.0],
                [5.0, 82.0],
            ],
        ),
        fence(
            fence_class,
            "Fence:Bauzaun 2.0m:470002",
            vec![[5.0, 58.0], [5.0, 5.0], [98.0, 5.0]],
        ),
        gate(Class::Gate, "Gate 1", [110.0, 5.0], 24.0, 0.0),
        gate(Class::Gate, "Gate 2 West", [5.0, 70.0], 24.0, 90.0),
        road(
            "Baustraße",
            "Haul road, asphalt",
            vec![
                [100.0, 0.0],
                [120.0, 0.0],
                [120.0, 60.0],
                [195.0, 60.0],
                [195.0, 80.0],
                [0.0, 80.0],
                [0.0, 60.0],
                [100.0, 60.0],
            ],
            "PAVING",
        ),
        zone(
            "TRANSPORT",
            "Parking",
            "Parkplatz Maschinen / machine staging",
            Logistic::Parking,
            [130.0, 10.0, 190.0, 60.0],
        ),
        zone(
            "TRANSPORT",
            "Loading Zone A",
            "Ladezone A",
            Logistic::Loading,
            [130.0, 80.0, 150.0, 100.0],
        ),
        zone(
            "TRANSPORT",
            "Unloading Zone B",
            "Entladezone B",
            Logistic::Unloading,
            [90.0, 80.0, 120.0, 100.0],
        ),
        zone(
            "CONSTRUCTION",
            "Material Store 1",
            "Lager 1 (Schalung / formwork)",
            Logistic::Store,
            [15.0, 15.0, 45.0, 45.0],
        ),
        zone(
            "CONSTRUCTION",
            "Lager 2",
            "Material Store 2 (Bewehrung / rebar)",
            Logistic::Store,
            [130.0, 100.0, 155.0, 120.0],
        ),
        pit(
            "Excavation Pit",
            "Baugrube Haus A",
            [40.0, 90.0, 80.0, 118.0],
            6.0,
        ),
        block(
            "Stockpile:Oberboden:480001",
            "Stockpile",
            [10.0, 95.0, 30.0, 118.0],
            3.0,
        ),
        crane(
            Class::Proxy,
            "Tower Crane:Liebherr 172 EC-B:312345",
            [85.0, 105.0],
            55.0,
            40.0,
            8_000.0,
            "Liebherr",
        ),
        crane(
            Class::Proxy,
            "Tower Crane:Potain MDT 219 J10:312346",
            [125.0, 112.0],
            45.0,
            35.0,
            10_000.0,
            "Potain",
        ),
        transformer(
            if feet {
                Class::Proxy
            } else {
                Class::Transformer
            },
            "Trafostation T1",
            [90.0, 50.0],
        ),
    ];
    elements.extend(huts(501_000));
    elements.extend(helpers());
    let mut site = Site {
        file: if feet {
            "open_site_ifc2x3_feet.ifc"
        } else {
            "open_site.ifc"
        },
        model: "open_site.ifc",
        schema,
        feet,
        project: (
            "Open Site",
            "Neubau Wohnanlage Rheinstetten, Baustelleneinrichtung Phase 1",
        ),
        site_name: (
            "Baustelle Rheinstetten",
            "open construction site, 200 m x 130 m",
        ),
        size: [200.0, 130.0],
        origin: [250.0, 180.0, 0.0],
        georef: (!feet).then_some(MapConversion {
            crs: "EPSG:25832",
            eastings: 456_100.0,
            northings: 5_428_700.0,
            height: 115.0,
            rotation_deg: 8.0,
        }),
        terrain: open_site_terrain,
        terrain_step: 5.0,
        building: Some(("Baustelleneinrichtung", [55.0, 15.0])),
        elements,
        fleets: Vec::new(),
    };
    let points = [
        "Parking",
        "Loading Zone A",
        "Unloading Zone B",
        "Material Store 1",
        "Lager 2",
        "Gate 1",
        "Gate 2 West",
        "Tower Crane:Liebherr 172 EC-B:312345",
        "Tower Crane:Potain MDT 219 J10:312346",
    ];
    let [
        parking,
        loading,
        unloading,
        store1,
        store2,
        gate1,
        gate2,
        crane1,
        crane2,
    ] = points;
    if feet {
        site.fleets.push(fleet(
            &site,
            "open_site_ifc2x3_feet.fleet.toml",
            &[(parking, 12), (store1, 3), (gate1, 2), (store2, 3)],
            &[
                (loading, 3),
                (unloading, 5),
                (store1, 3),
                (store2, 3),
                (crane1, 2),
                (crane2, 1),
                (gate1, 1),
                (parking, 2),
            ],
            &CONSTRUCTION_KINDS,
            false,
        ));
    } else {
        site.fleets.push(fleet(
            &site,
            "open_site.fleet.toml",
            &[(parking, 12), (store1, 3), (gate1, 2), (store2, 3)],
            &[
                (loading, 3),
                (unloading, 5),
                (store1, 3),
                (store2, 3),
                (crane1, 2),
                (crane2, 1),
                (gate1, 1),
                (parking, 2),
            ],
            &CONSTRUCTION_KINDS,
            true,
        ));
        site.fleets.push(fleet(
            &site,
            "open_site_50.fleet.toml",
            &[
                (parking, 26),
                (store1, 8),
                (store2, 5),
                (unloading, 5),
                (loading, 3),
                (gate1, 3),
            ],
            &[
                (loading, 4),
                (unloading, 6),
                (store1, 9),
                (store2, 5),
                (crane1, 2),
                (crane2, 2),
                (gate1, 3),
                (gate2, 3),
                (parking, 16),
            ],
            &CONSTRUCTION_KINDS,
            false,
        ));
    }
    site
}

// ---------------------------------------------------------------------------------------------
// Corridor site (paper map 3): 170 m x 120 m, a later stage with one narrow passage.

fn corridor_terrain(x: f64, y: f64) -> f64 {
    0.01 * x + 0.012 * y + bank(x, y, [70.0, 100.0, 90.0, 115.0], 7.5, 5.0)
}

fn corridor_site() -> Site {
    let mut elements = vec![
        fence(
            Class::Wall,
            "Bauzaun Nord-Ost-West",
            vec![
                [52.0, 5.0],
                [165.0, 5.0],
                [165.0, 115.0],
                [5.0, 115.0],
                [5.0, 5.0],
                [28.0, 5.0],
            ],
        ),
        gate(Class::Gate, "Tor 1 / Gate 1", [40.0, 5.0], 24.0, 0.0),
        road(
            "Baustraße",
            "Haul road through the corridor",
            vec![
                [30.0, 0.0],
                [50.0, 0.0],
                [50.0, 30.0],
                [90.0, 30.0],
                [90.0, 70.0],
                [165.0, 70.0],
                [165.0, 80.0],
                [5.0, 80.0],
                [5.0, 70.0],
                [80.0, 70.0],
                [80.0, 40.0],
                [30.0, 40.0],
            ],
            "PAVING",
        ),
        block(
            "Stockpile:Aushub:480101",
            "Stockpile",
            [5.0, 40.0, 45.0, 70.0],
            4.0,
        ),
        block(
            "Building Shell:Rohbau Haus A:700001",
            "Building Shell",
            [45.0, 40.0, 80.0, 70.0],
            12.0,
        ),
        block(
            "Building Shell:Rohbau Haus B:700002",
            "Building Shell",
            [90.0, 40.0, 165.0, 70.0],
            15.0,
        ),
        zone(
            "TRANSPORT",
            "Parking",
            "Parkplatz / staging",
            Logistic::Parking,
            [95.0, 10.0, 145.0, 40.0],
        ),
        zone(
            "TRANSPORT",
            "Ladezone A",
            "Loading Zone A",
            Logistic::Loading,
            [55.0, 10.0, 90.0, 28.0],
        ),
        zone(
            "CONSTRUCTION",
            "Material Store 1",
            "Lager Süd",
            Logistic::Store,
            [145.0, 10.0, 165.0, 40.0],
        ),
        zone(
            "TRANSPORT",
            "Entladezone Nord",
            "Unloading Zone North",
            Logistic::Unloading,
            [15.0, 85.0, 45.0, 105.0],
        ),
        zone(
            "TRANSPORT",
            "Unloading Zone B",
            "Entladezone B",
            Logistic::Unloading,
            [110.0, 80.0, 140.0, 100.0],
        ),
        zone(
            "CONSTRUCTION",
            "Lager Nord",
            "Material Store North",
            Logistic::Store,
            [140.0, 85.0, 165.0, 110.0],
        ),
        crane(
            Class::Proxy,
            "Tower Crane:Liebherr 202 EC-B:312501",
            [60.0, 95.0],
            50.0,
            45.0,
            10_000.0,
            "Liebherr",
        ),
        crane(
            Class::Proxy,
            "Kran 2:Wolff 7534 clear:312502",
            [125.0, 107.0],
            45.0,
            40.0,
            12_000.0,
            "Wolffkran",
        ),
        transformer(Class::Transformer, "Trafostation", [27.0, 38.0]),
    ];
    elements.extend(huts(502_000));
    elements.extend(helpers());
    let mut site = Site {
        file: "corridor_site.ifc",
        model: "corridor_site.ifc",
        schema: Schema::Ifc4,
        feet: false,
        project: (
            "Corridor Site",
            "Neubau Wohnanlage Rheinstetten, Baustelleneinrichtung Phase 3",
        ),
        site_name: (
            "Baustelle Rheinstetten Phase 3",
            "later stage, 170 m x 120 m, narrow corridor",
        ),
        size: [170.0, 120.0],
        origin: [0.0, 0.0, 0.0],
        georef: Some(MapConversion {
            crs: "EPSG:25832",
            eastings: 456_350.0,
            northings: 5_428_880.0,
            height: 115.0,
            rotation_deg: 0.0,
        }),
        terrain: corridor_terrain,
        terrain_step: 5.0,
        building: Some(("Baustelleneinrichtung", [5.0, 10.0])),
        elements,
        fleets: Vec::new(),
    };
    site.fleets.push(fleet(
        &site,
        "corridor_site.fleet.toml",
        &[("Parking", 9), ("Material Store 1", 3), ("Ladezone A", 3)],
        &[
            ("Entladezone Nord", 4),
            ("Unloading Zone B", 5),
            ("Lager Nord", 3),
            ("Tower Crane:Liebherr 202 EC-B:312501", 1),
            ("Kran 2:Wolff 7534 clear:312502", 2),
        ],
        &CONSTRUCTION_KINDS,
        false,
    ));
    site
}

// ---------------------------------------------------------------------------------------------
// Bridge site (paper map 4): 180 m x 130 m, two halves joined by a bridge over a pit.

fn bridge_terrain(x: f64, y: f64) -> f64 {
    0.02 * x - 0.005 * y + bank(x, y, [140.0, 170.0, 90.0, 120.0], 8.0, 5.0)
}

fn bridge_site() -> Site {
    let mut bridge = road(
        "Temporary Bridge:Behelfsbrücke 30m:720001",
        "Behelfsbrücke zwischen den Baufeldern",
        rect(75.0, 60.0, 105.0, 70.0),
        "BRIDGE DECK",
    );
    bridge.material = Some("Stahl / Steel");
    let mut elements = vec![
        fence(
            Class::Proxy,
            "Fence:Bauzaun 2.0m:470201",
            vec![
                [5.0, 82.0],
                [5.0, 125.0],
                [175.0, 125.0],
                [175.0, 5.0],
                [5.0, 5.0],
                [5.0, 58.0],
            ],
        ),
        gate(
            Class::Proxy,
            "Gate:Schiebetor 24m:470210",
            [5.0, 70.0],
            24.0,
            90.0,
        ),
        pit(
            "Excavation Pit:Baugrube Süd:720101",
            "Baugrube Süd",
            [80.0, 5.0, 100.0, 60.0],
            8.0,
        ),
        pit(
            "Excavation Pit:Baugrube Nord:720102",
            "Baugrube Nord",
            [80.0, 70.0, 100.0, 125.0],
            8.0,
        ),
        road(
            "Baustraße West",
            "Haul road west",
            rect(0.0, 60.0, 75.0, 75.0),
            "PAVING",
        ),
        bridge,
        road(
            "Baustraße Ost",
            "Haul road east",
            rect(105.0, 60.0, 175.0, 75.0),
            "PAVING",
        ),
        zone(
            "TRANSPORT",
            "Parking",
            "Parkplatz West",
            Logistic::Parking,
            [10.0, 10.0, 50.0, 40.0],
        ),
        zone(
            "TRANSPORT",
            "Loading Zone A",
            "Ladezone West",
            Logistic::Loading,
            [10.0, 90.0, 40.0, 115.0],
        ),
        zone(
            "CONSTRUCTION",
            "Material Store 1",
            "Lager West",
            Logistic::Store,
            [50.0, 90.0, 75.0, 115.0],
        ),
        zone(
            "TRANSPORT",
            "Unloading Zone A",
            "Entladezone Ost-Süd",
            Logistic::Unloading,
            [110.0, 20.0, 140.0, 45.0],
        ),
        zone(
            "TRANSPORT",
            "Unloading Zone B",
            "Entladezone Ost-Nord",
            Logistic::Unloading,
            [110.0, 85.0, 135.0, 110.0],
        ),
        zone(
            "CONSTRUCTION",
            "Material Store 2",
            "Lager Ost",
            Logistic::Store,
            [145.0, 10.0, 170.0, 30.0],
        ),
        crane(
            Class::Proxy,
            "Tower Crane:Liebherr 172 EC-B:312601",
            [150.0, 45.0],
            45.0,
            40.0,
            8_000.0,
            "Liebherr",
        ),
        // IFC4X3 models cranes as IfcTransportElement; the IFC4 spelling is USERDEFINED.
        crane(
            Class::Transport,
            "Tower Crane:Potain MDT 178:312602",
            [62.0, 50.0],
            40.0,
            35.0,
            8_000.0,
            "Potain",
        ),
        transformer(Class::Transformer, "Trafo West", [45.0, 50.0]),
    ];
    elements.extend(huts(503_000));
    elements.extend(helpers());
    let mut site = Site {
        file: "bridge_site.ifc",
        model: "bridge_site.ifc",
        schema: Schema::Ifc4,
        feet: false,
        project: (
            "Bridge Site",
            "Erschließung Gewerbegebiet Ost, zwei Baufelder mit Behelfsbrücke",
        ),
        site_name: (
            "Baufeld West + Ost",
            "two halves joined by a bridge, 180 m x 130 m",
        ),
        size: [180.0, 130.0],
        origin: [-90.0, -65.0, 0.0],
        georef: Some(MapConversion {
            crs: "EPSG:25832",
            eastings: 457_020.0,
            northings: 5_429_400.0,
            height: 118.0,
            rotation_deg: -15.0,
        }),
        terrain: bridge_terrain,
        terrain_step: 5.0,
        building: Some(("Baustelleneinrichtung West", [50.0, 10.0])),
        elements,
        fleets: Vec::new(),
    };
    site.fleets.push(fleet(
        &site,
        "bridge_site.fleet.toml",
        &[
            ("Parking", 8),
            ("Loading Zone A", 2),
            ("Material Store 1", 2),
        ],
        &[
            ("Unloading Zone A", 4),
            ("Unloading Zone B", 4),
            ("Material Store 2", 2),
            ("Tower Crane:Liebherr 172 EC-B:312601", 2),
        ],
        &CONSTRUCTION_KINDS,
        false,
    ));
    site
}

// ---------------------------------------------------------------------------------------------
// Open-pit mine (paper map 5): 200 m x 160 m, two benches and a ramp to the pit floor.

/// Pit rim (x0, y0, x1, y1); benches step down 5 m per 20 m inwards, faces at 50 %.
const PIT_RIM: [f64; 4] = [40.0, 40.0, 160.0, 130.0];
/// Ramp centre line from the rim (east end of the south side) down to the pit floor.
const RAMP: [[f64; 2]; 4] = [[165.0, 45.0], [45.0, 45.0], [45.0, 85.0], [75.0, 85.0]];
const RAMP_HALF_WIDTH: f64 = 5.0;
const PIT_DEPTH: f64 = 10.0;
/// Distance along the ramp over which it descends the full pit depth (6.7 % grade).
const RAMP_DESCENT: f64 = 150.0;

fn bench_depth(s: f64) -> f64 {
    if s <= 0.0 {
        0.0
    } else if s < 10.0 {
        -s / 2.0
    } else if s < 20.0 {
        -5.0
    } else if s < 30.0 {
        -5.0 - (s - 20.0) / 2.0
    } else {
        -PIT_DEPTH
    }
}

/// Distance along the ramp of the nearest centre-line point, if (x, y) is on the ramp.
fn ramp_station(x: f64, y: f64) -> Option<f64> {
    let mut start = 0.0;
    let mut best: Option<(f64, f64)> = None;
    for pair in RAMP.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let length = dx.hypot(dy);
        let t = (((x - a[0]) * dx + (y - a[1]) * dy) / (length * length)).clamp(0.0, 1.0);
        let (px, py) = (a[0] + t * dx, a[1] + t * dy);
        // Chebyshev distance: the ramp is a square-edged 10 m corridor along the cell grid.
        let d = (x - px).abs().max((y - py).abs());
        if d <= RAMP_HALF_WIDTH + 1e-9 && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, start + t * length));
        }
        start += length;
    }
    best.map(|(_, station)| station)
}

fn mine_terrain(x: f64, y: f64) -> f64 {
    let base = 0.005 * x + 0.003 * y;
    if let Some(station) = ramp_station(x, y) {
        return base - PIT_DEPTH * (station / RAMP_DESCENT).min(1.0);
    }
    let [x0, y0, x1, y1] = PIT_RIM;
    let inset = (x - x0).min(x1 - x).min(y - y0).min(y1 - y);
    base + bench_depth(inset)
}

fn pit_mine() -> Site {
    let mut elements = vec![
        fence(
            Class::Railing,
            "Fence:Bauzaun 2.0m:470301",
            vec![
                [42.0, 5.0],
                [195.0, 5.0],
                [195.0, 155.0],
                [5.0, 155.0],
                [5.0, 5.0],
                [18.0, 5.0],
            ],
        ),
        gate(Class::Gate, "Gate Süd", [30.0, 5.0], 24.0, 0.0),
        road(
            "Förderstraße / Haul Road",
            "haul road from the gate to the ramp",
            vec![
                [20.0, 0.0],
                [40.0, 0.0],
                [40.0, 20.0],
                [175.0, 20.0],
                [175.0, 40.0],
                [160.0, 40.0],
                [160.0, 30.0],
                [20.0, 30.0],
            ],
            "PAVING",
        ),
        zone(
            "TRANSPORT",
            "Parking",
            "Parkplatz / staging",
            Logistic::Parking,
            [60.0, 8.0, 130.0, 20.0],
        ),
        zone(
            "TRANSPORT",
            "Loading Zone Sohle",
            "Ladestelle auf der Grubensohle",
            Logistic::Loading,
            [80.0, 75.0, 120.0, 95.0],
        ),
        zone(
            "TRANSPORT",
            "Unloading Zone Kippe",
            "Kippe West / waste dump",
            Logistic::Unloading,
            [10.0, 60.0, 30.0, 120.0],
        ),
        zone(
            "CONSTRUCTION",
            "Lager Ost",
            "Material Store East (Zuschlagstoffe / aggregates)",
            Logistic::Store,
            [170.0, 60.0, 195.0, 110.0],
        ),
        block(
            "Crusher:Brecheranlage:730001",
            "Crusher",
            [170.0, 120.0, 190.0, 140.0],
            8.0,
        ),
        crane(
            Class::Proxy,
            "Tower Crane:Liebherr 125 K:312401",
            [180.0, 145.0],
            35.0,
            30.0,
            6_000.0,
            "Liebherr",
        ),
        crane(
            Class::Proxy,
            "Tower Crane:Wolff 6031:312402",
            [20.0, 140.0],
            30.0,
            28.0,
            5_000.0,
            "Wolffkran",
        ),
        transformer(Class::Transformer, "Trafo Brecher", [160.0, 145.0]),
    ];
    elements.extend(huts(504_000));
    elements.extend(helpers());
    let mut site = Site {
        file: "pit_mine.ifc",
        model: "pit_mine.ifc",
        schema: Schema::Ifc4,
        feet: false,
        project: ("Pit Mine", "Kiesgrube Hardt, Abbauphase 2"),
        site_name: (
            "Kiesgrube Hardt",
            "open-pit gravel mine, 200 m x 160 m, two benches and a ramp",
        ),
        size: [200.0, 160.0],
        origin: [1000.0, 500.0, 0.0],
        georef: None,
        terrain: mine_terrain,
        terrain_step: 5.0,
        building: Some(("Betriebsgebäude / site office", [40.0, 135.0])),
        elements,
        fleets: Vec::new(),
    };
    site.fleets.push(fleet(
        &site,
        "pit_mine.fleet.toml",
        &[("Parking", 6), ("Loading Zone Sohle", 2), ("Lager Ost", 2)],
        &[
            ("Loading Zone Sohle", 4),
            ("Unloading Zone Kippe", 4),
            ("Lager Ost", 2),
        ],
        &MINE_KINDS,
        false,
    ));
    site
}

// ---------------------------------------------------------------------------------------------
// Fleets.

/// Machine kinds: (kind, id prefix, speeds in km/h to cycle through, priority).
type Kind = (&'static str, &'static str, &'static [f64], u32);

const CONSTRUCTION_KINDS: [Kind; 7] = [
    ("dump_truck", "DT", &[18.0, 20.0, 22.0, 25.0, 15.0], 2),
    ("wheel_loader", "WL", &[12.0, 15.0, 18.0], 2),
    ("excavator", "EX", &[5.0], 3),
    ("concrete_mixer", "CM", &[20.0, 18.0], 1),
    ("flatbed_truck", "FT", &[25.0, 20.0], 1),
    ("telehandler", "TH", &[15.0, 12.0], 2),
    ("mobile_crane", "MC", &[12.0], 3),
];

const MINE_KINDS: [Kind; 4] = [
    ("haul_truck", "HT", &[20.0, 25.0, 22.0], 2),
    ("wheel_loader", "WL", &[15.0, 18.0], 2),
    ("excavator", "EX", &[5.0], 3),
    ("grader", "GR", &[10.0], 1),
];

/// How a fleet file names a point: its written name, or (every few machines) its GlobalId.
fn refer(site: &Site, name: &str, by_global_id: bool) -> String {
    if by_global_id {
        return element_global_id(site.model, name).to_string();
    }
    site.elements
        .iter()
        .enumerate()
        .find(|(_, e)| e.name == name)
        .map_or_else(|| name.to_owned(), |(i, e)| written_name(site, e, i))
}

/// A fleet whose machines start at `starts` and end at `goals` (point, count; equal totals),
/// paired by the smallest rotation that sends no machine to its own start point.
fn fleet(
    site: &Site,
    file: &'static str,
    starts: &[(&str, usize)],
    goals: &[(&str, usize)],
    kinds: &[Kind],
    shifts: bool,
) -> Fleet {
    let expand = |points: &[(&str, usize)]| -> Vec<String> {
        points
            .iter()
            .flat_map(|(p, n)| std::iter::repeat_n((*p).to_owned(), *n))
            .collect()
    };
    let (from, to) = (expand(starts), expand(goals));
    let n = from.len().min(to.len());
    let rotation = (0..n.max(1))
        .find(|k| (0..n).all(|i| from[i] != to[(i + k) % n]))
        .unwrap_or(0);
    let mut counts = vec![0usize; kinds.len()];
    let mut machines = Vec::with_capacity(n);
    for i in 0..n {
        // Mostly trucks, then loaders and the rest, in a fixed pattern.
        let k = [0, 1, 0, 2, 0, 3, 1, 4, 0, 5, 6][i % 11] % kinds.len();
        let (kind, prefix, speeds, priority) = kinds[k];
        counts[k] += 1;
        let machine_shifts = if shifts && i < 2 {
            vec![("07:00", "12:00"), ("13:00", "16:30")]
        } else {
            Vec::new()
        };
        machines.push(Machine {
            id: format!("{prefix}-{:02}", counts[k]),
            kind,
            speed_kmh: speeds[(counts[k] - 1) % speeds.len()],
            priority,
            from: refer(site, &from[i], i % 7 == 3),
            to: refer(site, &to[(i + rotation) % n], i % 5 == 4),
            shifts: machine_shifts,
        });
    }
    Fleet { file, machines }
}
