//! What sitefleet exports, checked by the outside world: the official BCF XSDs and bcf-client
//! (through `shared/tools/bimcheck/check_bcf.py`).

mod support;

use std::path::Path;

use sitefleet::export::bcf::{BcfDocument, BcfVersion, ModelReference, Rect, Topic, write_bcf};

/// The GlobalIds of the sample's building element proxies, read straight from the STEP text so
/// the test does not depend on our own reader.
fn proxy_global_ids(ifc: &str) -> Vec<String> {
    ifc.lines()
        .filter_map(|line| line.split_once("=IFCBUILDINGELEMENTPROXY('"))
        .map(|(_, rest)| rest[..22].to_string())
        .collect()
}

fn snapshot() -> Vec<u8> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, 40, 30);
    encoder.set_color(png::ColorType::Rgb);
    let mut writer = encoder.write_header().unwrap();
    writer.write_image_data(&[200; 40 * 30 * 3]).unwrap();
    writer.finish().unwrap();
    bytes
}

fn document(ifc_name: &str, guids: &[String]) -> BcfDocument {
    let topic = |title: &str, guids: &[String]| Topic {
        title: title.into(),
        description: "Maschinen \"warten\" hier: 37 conflicts <initial> & 12 while resolving — 🚧"
            .into(),
        topic_type: "Layout change".into(),
        status: "Open".into(),
        priority: Some("High".into()),
        labels: vec!["Logistics".into(), "Site layout".into()],
        stage: Some("Site setup".into()),
        comments: vec!["planning time 6.8 s → 0.31 s".into()],
        focus: vec![Rect {
            min: [160.0, 90.0],
            max: [170.0, 100.0],
        }],
        ground_z: 0.0,
        components: guids.to_vec(),
        snapshot_png: snapshot(),
    };
    BcfDocument {
        project_name: "Open site".into(),
        model: ModelReference {
            filename: ifc_name.into(),
            ifc_project: None,
            ifc_spatial_element: None,
        },
        author: "sitefleet".into(),
        created: time::macros::datetime!(2027-03-01 07:00 +01:00),
        topics: vec![
            topic(
                "Improve ground at cells (16,9)–(17,9): conflict hotspot",
                &guids[..1],
            ),
            topic("Summary: 20 machines planned", &guids[..2]),
        ],
    }
}

#[test]
fn bcf_archives_pass_the_official_schemas_and_bcf_client_in_both_versions() {
    let ifc = Path::new(env!("CARGO_MANIFEST_DIR")).join("ifc_samples/open_site.ifc");
    let guids = proxy_global_ids(&std::fs::read_to_string(&ifc).unwrap());
    assert!(
        guids.len() >= 2,
        "the open site sample has proxies to select"
    );
    let dir = tempfile::tempdir().unwrap();
    for version in [BcfVersion::V2_1, BcfVersion::V3_0] {
        let path = dir
            .path()
            .join(format!("suggestions-{}.bcfzip", version.id()));
        write_bcf(&path, &document("open_site.ifc", &guids), version).unwrap();
        let outcome = support::check_bcf(&path, &ifc);
        if outcome.skipped {
            return;
        }
        assert!(outcome.passed(), "BCF {}: {outcome}", version.id());
        assert!(
            outcome.stdout.contains("PASS (0 warning(s))"),
            "BCF {} has warnings: {outcome}",
            version.id()
        );
    }
}
