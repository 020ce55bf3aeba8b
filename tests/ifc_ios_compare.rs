//! Our footprints' XY bounding boxes against IfcOpenShell's world bounding boxes.
//!
//! `tests/python/ios_bboxes.py` (another part of the suite) writes, per corpus file, JSON of the
//! form `{"file", "schema", "seconds", "elements": [{"id", "global_id", "class", "min", "max"}]}`
//! in metres. [`agreement`] compares one such file with our model. The corpus-wide check runs
//! when `SITEFLEET_IOS_JSON_DIR` names a directory of those JSON files (one per IFC file, named
//! `<ifc file name>.json`), and is skipped otherwise until the Python harness is wired in.

use std::path::{Path, PathBuf};

use geo::BoundingRect;
use serde_json::{Value, json};
use sitefleet::ifc::Model;

mod ifc_support;

/// Tolerance from the issue: 5 cm on every XY bound.
const TOLERANCE: f64 = 0.05;

/// How many IfcOpenShell elements we match within `tolerance`, out of how many, and the first
/// few disagreements as text.
fn agreement(model: &Model, ios: &Value, tolerance: f64) -> (usize, usize, Vec<String>) {
    let elements = ios
        .get("elements")
        .and_then(Value::as_array)
        .map_or(&[][..], Vec::as_slice);
    let mut agreed = 0;
    let mut misses = Vec::new();
    for element in elements {
        let global_id = element
            .get("global_id")
            .and_then(Value::as_str)
            .unwrap_or("");
        let point = |key: &str| -> Option<[f64; 2]> {
            let v = element.get(key)?.as_array()?;
            Some([v.first()?.as_f64()?, v.get(1)?.as_f64()?])
        };
        let ours = model
            .products()
            .iter()
            .find(|p| p.global_id == global_id)
            .and_then(|p| p.shape.footprint.bounding_rect());
        let verdict = match (ours, point("min"), point("max")) {
            (Some(r), Some(lo), Some(hi)) => {
                let deltas = [
                    r.min().x - lo[0],
                    r.min().y - lo[1],
                    r.max().x - hi[0],
                    r.max().y - hi[1],
                ];
                let worst = deltas.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
                (worst <= tolerance)
                    .then_some(())
                    .ok_or_else(|| format!("{global_id}: off by {worst:.3} m"))
            }
            (None, _, _) => Err(format!("{global_id}: no footprint of ours")),
            _ => Err(format!("{global_id}: IfcOpenShell entry without min/max")),
        };
        match verdict {
            Ok(()) => agreed += 1,
            Err(why) if misses.len() < 10 => misses.push(why),
            Err(_) => {}
        }
    }
    (agreed, elements.len(), misses)
}

#[test]
fn the_comparator_counts_only_boxes_within_five_centimetres() {
    let model = Model::from_bytes(ifc_support::VALID.as_bytes(), Path::new("box.ifc"))
        .expect("valid fixture");
    let ios = |dx: f64| {
        json!({"elements": [{"id": 13, "global_id": "1YvctVUKr0kugbFTf53O9L", "class": "IfcBuildingElementProxy",
                              "min": [-1.0 + dx, -0.5, 0.0], "max": [1.0, 0.5, 3.0]}]})
    };
    assert_eq!(agreement(&model, &ios(0.04), TOLERANCE).0, 1);
    let (agreed, total, misses) = agreement(&model, &ios(0.06), TOLERANCE);
    assert_eq!((agreed, total), (0, 1));
    assert!(misses[0].contains("off by 0.06"), "{misses:?}");
    let unknown = json!({"elements": [{"global_id": "nope", "min": [0, 0, 0], "max": [1, 1, 1]}]});
    assert_eq!(agreement(&model, &unknown, TOLERANCE).0, 0);
}

#[test]
fn corpus_bounding_boxes_agree_with_ifcopenshell() {
    let Some(dir) = std::env::var_os("SITEFLEET_IOS_JSON_DIR").map(PathBuf::from) else {
        eprintln!("skipping: set SITEFLEET_IOS_JSON_DIR to a directory of ios_bboxes.py outputs");
        return;
    };
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/ifc_samples");
    let (mut agreed, mut total) = (0, 0);
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("SITEFLEET_IOS_JSON_DIR is readable")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    entries.sort();
    for json_path in entries {
        let ios: Value = serde_json::from_slice(&std::fs::read(&json_path).expect("readable"))
            .expect("valid JSON");
        let name = ios
            .get("file")
            .and_then(Value::as_str)
            .expect("`file` field");
        let ifc = corpus.join(Path::new(name).file_name().expect("file name"));
        let model = Model::open(&ifc).unwrap_or_else(|e| panic!("{e}"));
        let (a, t, misses) = agreement(&model, &ios, TOLERANCE);
        eprintln!("{name}: {a}/{t} within 5 cm; first misses: {misses:?}");
        agreed += a;
        total += t;
    }
    assert!(
        total > 0,
        "no IfcOpenShell elements found in {}",
        dir.display()
    );
    let share = agreed as f64 / total as f64;
    assert!(
        share >= 0.99,
        "only {agreed}/{total} ({:.2} %) bounding boxes agree within 5 cm",
        share * 100.0
    );
}
