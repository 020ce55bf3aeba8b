//! Bad input: each broken file gives a clear error naming the file and a line or `#id`, the CLI
//! exits with code 2, and nothing panics. Inputs are generated here from one small valid file.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use geo::BoundingRect;
use sitefleet::ifc::{EntityId, IfcError, Model, WarningKind};

mod support;
use support::VALID_BOX_IFC as VALID;

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("temp file is writable");
    path
}

/// Opens `bytes` as `name` through both the library and the CLI; returns the library error.
fn reject(name: &str, bytes: &[u8]) -> (IfcError, String) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = write(dir.path(), name, bytes);
    let error = Model::open(&path).expect_err("the broken file must be refused");
    let message = error.to_string();
    assert!(
        message.contains(name),
        "message does not name the file: {message}"
    );
    let output = Command::cargo_bin("sitefleet")
        .expect("binary")
        .arg("inspect")
        .arg(&path)
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(
        output.status.code(),
        Some(2),
        "exit code for {name}: {stderr}"
    );
    assert!(
        stderr.contains(name) && !stderr.contains("panicked"),
        "stderr: {stderr}"
    );
    (error, message)
}

fn edited(from: &str, to: &str) -> String {
    assert!(VALID.contains(from), "fixture lacks {from:?}");
    VALID.replacen(from, to, 1)
}

#[test]
fn the_valid_fixture_opens_as_a_two_by_one_metre_box() {
    let model = Model::from_bytes(VALID.as_bytes(), Path::new("box.ifc")).expect("valid");
    let proxy = model.product(EntityId(13)).expect("proxy");
    let rect = proxy.shape.footprint.bounding_rect().expect("footprint");
    assert!(
        (rect.width() - 2.0).abs() < 1e-6 && (rect.height() - 1.0).abs() < 1e-6,
        "{rect:?}"
    );
    let (lo, hi) = proxy.shape.z_range.expect("z range");
    assert!(lo.abs() < 1e-6 && (hi - 3.0).abs() < 1e-6);
    assert!(model.warnings().is_empty(), "{:?}", model.warnings());
    assert_eq!(model.max_entity_id(), 30);
    assert_eq!(model.bytes(), VALID.as_bytes());
}

#[test]
fn truncated_file() {
    let (error, message) = reject("truncated.ifc", &VALID.as_bytes()[..VALID.len() / 2]);
    assert!(matches!(error, IfcError::Syntax { .. }), "{message}");
}

#[test]
fn missing_endsec() {
    let text = VALID.replace("ENDSEC;\nEND-ISO-10303-21;\n", "");
    let (_, message) = reject("no-endsec.ifc", text.as_bytes());
    assert!(message.contains("ENDSEC"), "{message}");
}

#[test]
fn garbage_in_data() {
    let text = edited("#10=", "this is not STEP %%%\n#10=");
    let (error, message) = reject("garbage.ifc", text.as_bytes());
    let IfcError::Syntax { at, .. } = error else {
        panic!("{message}")
    };
    assert_eq!(at.line, 11, "{message}");
}

#[test]
fn duplicate_ids() {
    let text = edited("#10=", "#3=IFCSIUNIT(*,.LENGTHUNIT.,$,.METRE.);\n#10=");
    let (error, message) = reject("duplicate.ifc", text.as_bytes());
    assert!(
        matches!(
            error,
            IfcError::DuplicateId {
                id: EntityId(3),
                first_line: 10,
                ..
            }
        ),
        "{message}"
    );
}

#[test]
fn dangling_required_reference_is_an_error() {
    let text = edited("(#30),#2);", "(#30),#99);");
    let (error, message) = reject("dangling.ifc", text.as_bytes());
    assert!(
        matches!(error, IfcError::DanglingReference { target: 99, .. }),
        "{message}"
    );
    assert!(
        message.contains("#1") && message.contains("#99"),
        "{message}"
    );
}

#[test]
fn dangling_geometry_reference_is_a_warning_naming_the_product() {
    let text = edited("(#23,#11,#25,3000.)", "(#98,#11,#25,3000.)");
    let model =
        Model::from_bytes(text.as_bytes(), Path::new("dangling-geometry.ifc")).expect("opens");
    let warned = |id, kind| {
        model
            .warnings()
            .iter()
            .any(|w| w.entity == Some(EntityId(id)) && w.kind == kind)
    };
    assert!(
        warned(22, WarningKind::DanglingReference),
        "{:?}",
        model.warnings()
    );
    assert!(
        warned(13, WarningKind::GeometryFallback) || warned(13, WarningKind::NoGeometry),
        "{:?}",
        model.warnings()
    );
}

#[test]
fn placement_cycle() {
    let text = edited(
        "#12=IFCLOCALPLACEMENT($,#11);",
        "#12=IFCLOCALPLACEMENT(#40,#11);\n#40=IFCLOCALPLACEMENT(#12,#11);",
    );
    let (error, message) = reject("cycle.ifc", text.as_bytes());
    assert!(
        matches!(error, IfcError::PlacementCycle { .. }),
        "{message}"
    );
    assert!(
        message.contains("#12") && message.contains("#40"),
        "{message}"
    );
}

#[test]
fn non_utf8_bytes() {
    let mut bytes = edited("'box'", "'b\u{1}x'").into_bytes();
    let at = bytes.iter().position(|&b| b == 1).expect("marker");
    bytes[at] = 0xFF;
    let (error, message) = reject("latin.ifc", &bytes);
    let IfcError::Syntax { at, .. } = error else {
        panic!("{message}")
    };
    assert_eq!(at.line, 14, "{message}");
}

#[test]
fn absurd_coordinate() {
    let text = edited(
        "#10=IFCCARTESIANPOINT((0.,0.,0.));",
        "#10=IFCCARTESIANPOINT((1.E300,0.,0.));",
    );
    let (error, message) = reject("huge.ifc", text.as_bytes());
    assert!(
        matches!(error, IfcError::AbsurdCoordinate { .. }),
        "{message}"
    );
    assert!(message.contains("#13"), "{message}");
}

#[test]
fn nan_coordinate() {
    let text = edited(
        "#10=IFCCARTESIANPOINT((0.,0.,0.));",
        "#10=IFCCARTESIANPOINT((NaN,0.,0.));",
    );
    let (error, message) = reject("nan.ifc", text.as_bytes());
    assert!(matches!(error, IfcError::Syntax { .. }), "{message}");
    assert!(
        message.contains("#10") && message.contains(":11"),
        "{message}"
    );
}

#[test]
fn empty_and_blank_files() {
    let (error, _) = reject("empty.ifc", b"");
    assert!(matches!(error, IfcError::Empty { .. }));
    let (error, _) = reject("blank.ifc", b"  \n\t\n");
    assert!(matches!(error, IfcError::Empty { .. }));
}

#[test]
fn png_renamed_to_ifc() {
    let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x01\0\0\0\x01\x08\x06\0\0\0\x1f\x15\xc4\x89";
    let (error, message) = reject("picture.ifc", png);
    assert!(matches!(error, IfcError::NotStep { .. }), "{message}");
}

#[test]
fn unsupported_schema() {
    let text = edited("FILE_SCHEMA(('IFC4'))", "FILE_SCHEMA(('AP214'))");
    let (error, message) = reject("ap214.ifc", text.as_bytes());
    assert!(
        matches!(error, IfcError::UnsupportedSchema { .. }),
        "{message}"
    );
}

#[test]
fn a_directory_and_a_missing_file() {
    let dir = tempfile::tempdir().expect("temp dir");
    let sub = dir.path().join("folder.ifc");
    std::fs::create_dir(&sub).expect("mkdir");
    assert!(matches!(
        Model::open(&sub),
        Err(IfcError::IsDirectory { .. })
    ));
    let missing = dir.path().join("missing.ifc");
    assert!(matches!(Model::open(&missing), Err(IfcError::Io { .. })));
    for path in [sub, missing] {
        let output = Command::cargo_bin("sitefleet")
            .expect("binary")
            .arg("inspect")
            .arg(&path)
            .output()
            .expect("runs");
        assert_eq!(output.status.code(), Some(2));
    }
}

/// A terrain whose triangles all cross each other (as in a TIN whose point list was scrambled).
/// The fuzzer found such a file that spent minutes in one footprint union; the union now stops
/// once its outline outgrows any real mesh's and the footprint falls back to the vertices' hull.
#[test]
fn a_scrambled_tin_opens_with_its_hull_as_footprint() {
    // A fixed-seed LCG scatters 1,500 vertices over 600 m × 300 m; triangle k joins three of
    // them far apart in the list, so nearly every triangle overlaps hundreds of others.
    let mut state = 0x5eed_u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let n = 1500;
    let points: Vec<String> = (0..n)
        .map(|_| {
            format!(
                "({:.3},{:.3},{:.3})",
                600.0 * next(),
                300.0 * next(),
                5.0 * next()
            )
        })
        .collect();
    let triangles: Vec<String> = (0..n)
        .map(|k| format!("({},{},{})", k + 1, (k + 500) % n + 1, (k + 1000) % n + 1))
        .collect();
    let terrain = format!(
        "#40=IFCCARTESIANPOINTLIST3D(({}),$);\n\
         #41=IFCTRIANGULATEDFACESET(#40,$,$,({}),$);\n\
         #42=IFCSHAPEREPRESENTATION(#30,'Body','Tessellation',(#41));\n\
         #43=IFCPRODUCTDEFINITIONSHAPE($,$,(#42));\n\
         #44=IFCGEOGRAPHICELEMENT('2YvctVUKr0kugbFTf53O9L',$,'terrain',$,$,#12,#43,$,.TERRAIN.);\n",
        points.join(","),
        triangles.join(",")
    );
    let text = edited(
        "#30=IFCGEOMETRICREPRESENTATIONCONTEXT",
        &format!("{terrain}#30=IFCGEOMETRICREPRESENTATIONCONTEXT"),
    )
    .replace(".MILLI.,", "$,");
    let model = Model::from_bytes(text.as_bytes(), Path::new("scrambled.ifc")).expect("opens");
    let terrain = model.product(EntityId(44)).expect("terrain product");
    let rect = terrain
        .shape
        .footprint
        .bounding_rect()
        .expect("a footprint");
    assert!(rect.width() > 500.0 && rect.height() > 250.0, "{rect:?}");
    assert_eq!(
        terrain.shape.footprint.0.len(),
        1,
        "the hull is one polygon"
    );
    assert_eq!(
        terrain.shape.triangles.len(),
        n,
        "the terrain keeps its triangles"
    );
}
