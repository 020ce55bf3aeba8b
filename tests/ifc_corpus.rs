//! The importer over every real file of the shared corpus (`../shared/ifc_samples/`).
//!
//! Skips with a message when the corpus is absent, but fails when `CI=true`. Expected values
//! come from the corpus README (IfcOpenShell's reading) or were derived by hand from the file
//! text, as noted at each check, never from this importer's output.

use std::collections::BTreeMap;
use std::path::PathBuf;

use geo::BoundingRect;
use sitefleet::ifc::{Model, Product, ShapeSource, WarningKind};

mod support;

fn corpus_dir() -> Option<PathBuf> {
    support::require_shared("ifc_corpus").map(|shared| shared.join("ifc_samples"))
}

fn open(name: &str) -> Option<Model> {
    let path = corpus_dir()?.join(name);
    Some(Model::open(&path).unwrap_or_else(|e| panic!("{name}: {e}")))
}

/// XY bounding box (min x, min y, max x, max y) of the footprints of products matching `keep`.
fn bbox(model: &Model, keep: impl Fn(&Product) -> bool) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for rect in model
        .products()
        .iter()
        .filter(|p| keep(p))
        .filter_map(|p| p.shape.footprint.bounding_rect())
    {
        b = [
            b[0].min(rect.min().x),
            b[1].min(rect.min().y),
            b[2].max(rect.max().x),
            b[3].max(rect.max().y),
        ];
    }
    b
}

fn sorted_size(b: [f64; 4]) -> (f64, f64) {
    let (w, h) = (b[2] - b[0], b[3] - b[1]);
    (w.max(h), w.min(h))
}

fn product_named<'a>(model: &'a Model, class: &str, name: &str) -> &'a Product {
    model
        .products()
        .iter()
        .find(|p| p.is_a(class) && p.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no {class} named {name:?}"))
}

/// Every file opens; every product with a representation has a footprint or a warning naming it.
#[test]
fn every_corpus_file_opens_and_no_product_is_dropped_silently() {
    let Some(dir) = corpus_dir() else { return };
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("corpus directory is readable")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("ifc")))
        .collect();
    files.sort();
    assert!(
        files.len() >= 21,
        "expected the 21 corpus files, found {}",
        files.len()
    );
    let mut totals: BTreeMap<&str, usize> = BTreeMap::new();
    for path in &files {
        let model = Model::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            !model.products().is_empty(),
            "{}: no products",
            path.display()
        );
        for p in model.products() {
            let warned = model.warnings().iter().any(|w| {
                w.entity == Some(p.id)
                    && matches!(
                        w.kind,
                        WarningKind::GeometryFallback | WarningKind::NoGeometry
                    )
            });
            match p.shape.source {
                ShapeSource::Mesh | ShapeSource::BoundingBox | ShapeSource::VertexProjection => {
                    assert!(
                        !p.shape.footprint.0.is_empty(),
                        "{}: {} has an empty footprint",
                        path.display(),
                        p.id
                    );
                }
                ShapeSource::PlacementPoint => assert!(
                    warned,
                    "{}: {} lost its geometry silently",
                    path.display(),
                    p.id
                ),
                ShapeSource::None => {}
            }
            let key = match p.shape.source {
                ShapeSource::Mesh => "mesh",
                ShapeSource::BoundingBox => "bounding box",
                ShapeSource::VertexProjection => "vertex projection",
                ShapeSource::PlacementPoint => "placement point",
                ShapeSource::None => "no representation",
            };
            *totals.entry(key).or_insert(0) += 1;
            assert_eq!(
                p.global_id.len(),
                22,
                "{}: {} GlobalId {:?}",
                path.display(),
                p.id,
                p.global_id
            );
        }
    }
    eprintln!("footprint sources over the corpus: {totals:?}");
}

/// Length units as the README lists them (IfcOpenShell's reading of the *assigned* unit).
#[test]
fn assigned_length_units_match_the_readme() {
    let expected = [
        ("AC20-FZK-Haus.ifc", 1.0),
        ("duplex.ifc", 1.0),
        ("Office_A_20110811.ifc", 1.0),
        // Tekla defines a FOOT unit that the project does not assign.
        ("ISSUE_021_Mini Project.ifc", 0.001),
        ("construction.ifc", 0.001),
        ("SampleHouse.ifc", 0.001),
        ("building-architecture.ifc", 0.001),
        ("Bentley_Terrain.ifc", 1.0),
        ("KIT-Simple-Road-Test-Web-IFC4x3_RC2.ifc", 0.001),
        ("STN01_ACCA.ifc", 1.0),
        ("construction-scheduling-task.ifc", 0.0254),
    ];
    for (name, metres) in expected {
        let Some(model) = open(name) else { return };
        let unit = model.length_unit();
        assert!(
            (unit.metres_per_unit - metres).abs() < 1e-12,
            "{name}: {unit:?}, expected {metres} m"
        );
    }
}

/// README: "Footprint ≈ 50 × 36 m" (metre file).
#[test]
fn office_a_building_is_about_50_by_36_metres() {
    let Some(model) = open("Office_A_20110811.ifc") else {
        return;
    };
    let (long, short) = sorted_size(bbox(&model, |p| p.is_a("IfcWall") || p.is_a("IfcSlab")));
    assert!(
        (long - 50.0).abs() < 3.0 && (short - 36.0).abs() < 3.0,
        "walls and slabs span {long:.2} × {short:.2} m"
    );
}

/// The FZK-Haus is a 12 × 10 m house (KIT's published plan); its walls span that.
#[test]
fn fzk_haus_walls_span_about_12_by_10_metres() {
    let Some(model) = open("AC20-FZK-Haus.ifc") else {
        return;
    };
    let (long, short) = sorted_size(bbox(&model, |p| p.is_a("IfcWall")));
    assert!(
        (long - 12.0).abs() < 1.0 && (short - 10.0).abs() < 1.0,
        "walls span {long:.2} × {short:.2} m"
    );
}

/// construction.ifc (mm): column #82 is an IfcCircleProfileDef of radius 150 extruded 3405.83
/// (lines 66-68 of the file), so 0.30 × 0.30 m in plan and 3.406 m tall. Its name also tests
/// the `\X\FC` (ü) escape.
#[test]
fn millimetre_column_comes_out_in_metres() {
    let Some(model) = open("construction.ifc") else {
        return;
    };
    let column = model
        .product(sitefleet::ifc::EntityId(82))
        .expect("column #82");
    assert!(
        column
            .name
            .as_deref()
            .is_some_and(|n| n.starts_with("STB Stütze - rund")),
        "{:?}",
        column.name
    );
    let (long, short) = sorted_size(bbox(&model, |p| p.id == column.id));
    assert!(
        (long - 0.30).abs() < 0.01 && (short - 0.30).abs() < 0.01,
        "column plan {long} × {short}"
    );
    let (lo, hi) = column.shape.z_range.expect("z range");
    assert!(
        (hi - lo - 3.405828).abs() < 0.005,
        "column height {}",
        hi - lo
    );
}

/// construction-scheduling-task.ifc (inch): Wall #1's profile runs x = -3..195, its extrusion
/// depth is 120 (lines 173-180), so 198 in = 5.029 m long and 120 in = 3.048 m tall.
#[test]
fn inch_wall_comes_out_in_metres() {
    let Some(model) = open("construction-scheduling-task.ifc") else {
        return;
    };
    let wall = product_named(&model, "IfcWall", "Wall #1");
    let (long, _) = sorted_size(bbox(&model, |p| p.id == wall.id));
    assert!((long - 5.0292).abs() < 0.01, "wall length {long}");
    let (lo, hi) = wall.shape.z_range.expect("z range");
    assert!((hi - lo - 3.048).abs() < 0.01, "wall height {}", hi - lo);
    assert_eq!(wall.materials, vec!["Block (Nominal)".to_string()]);
}

/// FZK-Haus: German umlauts through `\X2\` in pset names, and the containment tree.
#[test]
fn fzk_haus_psets_and_spatial_tree() {
    let Some(model) = open("AC20-FZK-Haus.ifc") else {
        return;
    };
    let wall = model
        .products()
        .iter()
        .find(|p| p.is_a("IfcWall"))
        .expect("a wall");
    assert!(!wall.property_sets.is_empty(), "walls carry psets");
    let storey = wall
        .parent
        .and_then(|id| model.product(id))
        .expect("wall has a parent");
    assert!(
        storey.is_a("IfcBuildingStorey"),
        "wall parent is {}",
        storey.class
    );
    let any_umlaut = model
        .products()
        .iter()
        .flat_map(|p| p.property_sets.keys())
        .any(|k| k.contains('ü'));
    assert!(any_umlaut, "expected a pset name with ü (AC_Pset_IFC_Tür…)");
    let site = model
        .products()
        .iter()
        .find(|p| p.is_a("IfcSite"))
        .expect("site");
    assert!(
        !site.shape.triangles.is_empty(),
        "README: IfcSite 'Gelaende' has a terrain body"
    );
}

/// Bentley terrain: README says 12,761 triangles over about 424 × 564 m at E ≈ 492 970,
/// N ≈ 148 872, with an IfcMapConversion.
#[test]
fn bentley_terrain_triangles_and_georef() {
    let Some(model) = open("Bentley_Terrain.ifc") else {
        return;
    };
    let terrain = product_named(&model, "IfcGeographicElement", "Survey Terrain");
    assert!(
        terrain.shape.triangles.len() >= 12_000,
        "{} triangles",
        terrain.shape.triangles.len()
    );
    let (long, short) = sorted_size(bbox(&model, |p| p.id == terrain.id));
    assert!(
        (long - 564.0).abs() < 15.0 && (short - 424.0).abs() < 15.0,
        "terrain spans {long:.1} × {short:.1} m"
    );
    assert!(
        model
            .georef()
            .and_then(|g| g.map_conversion.as_ref())
            .is_some(),
        "IfcMapConversion expected"
    );
}

/// SampleHouse.ifc line 33951: #59990 = IfcClassificationReference(…, 'E2020200', 'Furniture &
/// Accessories', #1450) in #1450 = IfcClassification(…, 'Uniformat'), associated with the couch
/// #60014 by #60020 (line 33965).
#[test]
fn sample_house_couch_carries_its_uniformat_classification() {
    let Some(model) = open("SampleHouse.ifc") else {
        return;
    };
    let couch = model
        .product(sitefleet::ifc::EntityId(60014))
        .expect("couch #60014");
    let expected = sitefleet::ifc::Classification {
        system: Some("Uniformat".into()),
        code: "E2020200".into(),
        name: Some("Furniture & Accessories".into()),
    };
    assert_eq!(couch.classifications, vec![expected]);
    assert_eq!(
        model.relations().type_of(couch.id),
        Some(sitefleet::ifc::EntityId(59964))
    );
}

/// README: ifc-lite meshes all 1083 Office_A products and all 2636 ISSUE_021 products that
/// IfcOpenShell has geometry for, so (nearly) every footprint there must be a mesh union.
#[test]
fn meshable_files_get_mesh_footprints() {
    for (name, at_least) in [
        ("Office_A_20110811.ifc", 1083),
        ("ISSUE_021_Mini Project.ifc", 2636),
    ] {
        let Some(model) = open(name) else { return };
        let meshed = model
            .products()
            .iter()
            .filter(|p| p.shape.source == ShapeSource::Mesh)
            .count();
        assert!(
            meshed >= at_least,
            "{name}: {meshed} mesh footprints, expected at least {at_least}"
        );
    }
}
