//! `sitefleet inspect` on a generated file: text and `--json`.

use assert_cmd::Command;
use serde_json::Value;

mod support;

fn fixture() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("box.ifc");
    std::fs::write(&path, support::VALID_BOX_IFC).expect("writable");
    (dir, path)
}

#[test]
fn text_names_schema_unit_classes_and_extent() {
    let (_dir, path) = fixture();
    let output = Command::cargo_bin("sitefleet")
        .expect("binary")
        .arg("inspect")
        .arg(&path)
        .output()
        .expect("runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let text = String::from_utf8_lossy(&output.stdout);
    for needle in [
        "Ifc4 (IFC4)",
        "millimetre (0.001 m)",
        "1  IfcBuildingElementProxy",
        "(2.00 × 1.00 m)",
        "warnings: 0",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in:\n{text}");
    }
}

#[test]
fn json_carries_products_with_metre_bounding_boxes() {
    let (_dir, path) = fixture();
    let output = Command::cargo_bin("sitefleet")
        .expect("binary")
        .args(["inspect", "--json"])
        .arg(&path)
        .output()
        .expect("runs");
    assert!(output.status.success());
    let json: Value = serde_json::from_slice(&output.stdout).expect("valid JSON");
    assert_eq!(json["schema_name"], "IFC4");
    assert_eq!(json["length_unit"]["metres_per_unit"], 0.001);
    assert_eq!(json["product_counts"]["IfcBuildingElementProxy"], 1);
    let bbox: Vec<f64> = json["products"][0]["xy_bbox"]
        .as_array()
        .expect("bbox")
        .iter()
        .map(|v| v.as_f64().expect("number"))
        .collect();
    let expected = [-1.0, -0.5, 1.0, 0.5];
    assert!(
        bbox.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-6),
        "{bbox:?}"
    );
}
