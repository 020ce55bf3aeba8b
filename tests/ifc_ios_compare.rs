//! Our footprints' XY bounding boxes against IfcOpenShell's world bounding boxes (issue #2): over
//! the corpus in `../shared/ifc_samples/`, at least 99 % of the elements IfcOpenShell meshes must
//! have a footprint of ours whose XY box lies within 5 cm of IfcOpenShell's on all four bounds.
//!
//! IfcOpenShell's boxes come from `tests/python/ios_bboxes.py` through `support::ios_bboxes`,
//! cached per file in `<target>/ios-cache/`, so only the first run pays for IfcOpenShell.
//!
//! Excluded from the corpus run (a cold CI run must stay within its time budget):
//! - `STN01_ACCA.ifc`: IfcOpenShell never finishes its 25 IfcLinearPlacement alignment items (it
//!   hit the 300 s limit in every run), so there is no reference to compare with.
//! - `tested_sample_project.ifc`: 76 k triangles of furniture take IfcOpenShell 100–190 s on a
//!   loaded 2-core machine, more than all other included files together; its 103 elements would
//!   add under 2 % to the count.
//! - `test2.ifc`: IfcOpenShell needs 60–105 s for its 42 road elements (IFC4X3_RC4, renamed).
//!
//! Run `SITEFLEET_IOS_ALL=1 cargo test --test ifc_ios_compare` to include the last two.

mod support;

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use geo::BoundingRect;
use sitefleet::ifc::Model;
use support::{BboxAgreement, IosBboxes};

/// Tolerance from the issue: 5 cm on every XY bound.
const TOLERANCE: f64 = 0.05;

/// Corpus files left out of CI, with the reason (also in docs/testing.md).
const EXCLUDED: [(&str, &str); 3] = [
    (
        "STN01_ACCA.ifc",
        "IfcOpenShell never finishes its IfcLinearPlacement alignment",
    ),
    (
        "tested_sample_project.ifc",
        "IfcOpenShell needs 100-190 s for its 76 k triangles",
    ),
    (
        "test2.ifc",
        "IfcOpenShell needs 60-105 s for its road elements",
    ),
];

/// Files that stay excluded even with `SITEFLEET_IOS_ALL`: there is no reference at all.
const NEVER: [&str; 1] = ["STN01_ACCA.ifc"];

/// Our boxes as (GlobalId, min, max); z comes from the shape's z-range (unused by the XY score).
fn our_boxes(model: &Model) -> Vec<(&str, [f64; 3], [f64; 3])> {
    model
        .products()
        .iter()
        .filter_map(|p| {
            let rect = p.shape.footprint.bounding_rect()?;
            let (z0, z1) = p.shape.z_range.unwrap_or((0.0, 0.0));
            Some((
                p.global_id.as_str(),
                [rect.min().x, rect.min().y, z0],
                [rect.max().x, rect.max().y, z1],
            ))
        })
        .collect()
}

fn compare(model: &Model, ios: &IosBboxes) -> BboxAgreement {
    support::bbox_agreement(ios, our_boxes(model), TOLERANCE)
}

#[test]
fn the_comparator_counts_only_boxes_within_five_centimetres() {
    let model = Model::from_bytes(support::VALID_BOX_IFC.as_bytes(), Path::new("box.ifc"))
        .expect("valid fixture");
    // The fixture's box is 2 × 1 m centred on the origin (worked out from its STEP text).
    let ios = |dx: f64, global_id: &str| IosBboxes {
        file: "box.ifc".into(),
        schema: Some("IFC4".into()),
        schema_renamed_from: None,
        seconds: 0.0,
        cpu_seconds: None,
        n_products: 1,
        timed_out: false,
        elements: vec![support::IosElement {
            id: 13,
            global_id: global_id.into(),
            class: "IfcBuildingElementProxy".into(),
            min: [-1.0 + dx, -0.5, 0.0],
            max: [1.0, 0.5, 3.0],
        }],
        failed: Vec::new(),
    };
    let near = compare(&model, &ios(0.04, "1YvctVUKr0kugbFTf53O9L"));
    assert_eq!((near.n_within, near.n_compared), (1, 1), "{near}");
    let off = compare(&model, &ios(0.06, "1YvctVUKr0kugbFTf53O9L"));
    assert_eq!((off.n_within, off.n_compared), (0, 1), "{off}");
    assert!((off.outliers[0].1 - 0.06).abs() < 1e-9, "{off}");
    let unknown = compare(&model, &ios(0.0, "nope"));
    assert_eq!(unknown.missing, ["nope"]);
    assert_eq!(unknown.extra, ["1YvctVUKr0kugbFTf53O9L"]);
}

/// One file's line of the corpus table.
struct FileResult {
    name: String,
    agreement: BboxAgreement,
    ios_failed: usize,
}

#[test]
fn corpus_bounding_boxes_agree_with_ifcopenshell() {
    let test = "corpus_bounding_boxes_agree_with_ifcopenshell";
    let Some(shared) = support::require_shared(test) else {
        return;
    };
    if support::require_python(test).is_none() {
        return;
    }
    let all = std::env::var_os("SITEFLEET_IOS_ALL").is_some();
    let excluded = |name: &str| {
        if all {
            NEVER.contains(&name)
        } else {
            EXCLUDED.iter().any(|(n, _)| *n == name)
        }
    };
    let dir = shared.join("ifc_samples");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("ifc")))
        .filter(|p| !excluded(&p.file_name().unwrap_or_default().to_string_lossy()))
        .collect();
    files.sort();
    assert!(files.len() >= 18, "only {} corpus files found", files.len());

    // IfcOpenShell is the slow side; two workers keep both cores of a CI machine busy.
    let queue = Mutex::new(files.into_iter());
    let results = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| {
                loop {
                    let next = queue.lock().expect("no worker panicked holding it").next();
                    let Some(path) = next else { break };
                    let name = path.file_name().unwrap_or_default().to_string_lossy();
                    let ios = support::ios_bboxes(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
                    assert!(!ios.timed_out, "{name}: IfcOpenShell timed out");
                    let model = Model::open(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
                    let result = FileResult {
                        name: name.into_owned(),
                        agreement: compare(&model, &ios),
                        ios_failed: ios.failed.len(),
                    };
                    results
                        .lock()
                        .expect("no worker panicked holding it")
                        .push(result);
                }
            });
        }
    });
    let mut results = results.into_inner().expect("all workers finished");
    results.sort_by(|a, b| a.name.cmp(&b.name));

    let (mut within, mut total) = (0, 0);
    let mut table = String::new();
    for r in &results {
        within += r.agreement.n_within;
        total += r.agreement.n_compared + r.agreement.missing.len();
        table += &format!(
            "{}: {}; IfcOpenShell failed on {}\n",
            r.name, r.agreement, r.ios_failed
        );
    }
    eprintln!("{table}");
    assert!(
        total >= 4500,
        "only {total} IfcOpenShell elements:\n{table}"
    );
    assert!(
        within as f64 >= 0.99 * total as f64,
        "only {within}/{total} ({:.2} %) XY boxes agree within {TOLERANCE} m:\n{table}",
        100.0 * within as f64 / total as f64
    );
}
