use std::io::Read;

use super::*;

fn tiny_png() -> Vec<u8> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, 2, 2);
    encoder.set_color(png::ColorType::Rgb);
    let mut writer = encoder.write_header().unwrap();
    writer.write_image_data(&[255; 12]).unwrap();
    writer.finish().unwrap();
    bytes
}

fn document() -> BcfDocument {
    let topic = |title: &str| Topic {
        title: title.to_string(),
        description: "planning time 6.8 s → 0.31 s; \"37\" conflicts <here> & there".into(),
        topic_type: "Layout change".into(),
        status: "Open".into(),
        priority: Some("High".into()),
        labels: vec!["Logistics".into(), "Baustraße".into()],
        stage: Some("Site setup".into()),
        comments: vec!["fleet cost −4 %".into(), "Ünloading zone 🚧".into()],
        focus: vec![
            Rect {
                min: [160.0, 90.0],
                max: [170.0, 100.0],
            },
            Rect {
                min: [170.0, 90.0],
                max: [180.0, 100.0],
            },
        ],
        ground_z: 12.5,
        components: vec!["2O2Fr$t4X7Zf8NOew3FLOH".into()],
        snapshot_png: tiny_png(),
    };
    BcfDocument {
        project_name: "Baustelle \"Nord\" & Süd".into(),
        model: ModelReference {
            filename: "open_site.ifc".into(),
            ifc_project: Some("0YvctVUKr0kugbFTf53O9L".into()),
            ifc_spatial_element: None,
        },
        author: "sitefleet".into(),
        created: time::macros::datetime!(2027-03-01 07:00 +01:00),
        topics: vec![
            topic("Improve ground at cells (16,9)–(17,9): conflict hotspot"),
            topic("Remove <DT-07>"),
        ],
    }
}

fn entries(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    (0..zip.len())
        .map(|i| {
            let mut file = zip.by_index(i).unwrap();
            let mut content = Vec::new();
            file.read_to_end(&mut content).unwrap();
            (file.name().unwrap().to_string(), content)
        })
        .collect()
}

fn written(version: BcfVersion) -> Vec<(String, Vec<u8>)> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("suggestions.bcfzip");
    write_bcf(&path, &document(), version).unwrap();
    entries(&std::fs::read(&path).unwrap())
}

#[test]
fn archive_layout_follows_the_bcf_encoding_guide() {
    for version in [BcfVersion::V2_1, BcfVersion::V3_0] {
        let names: Vec<String> = written(version).into_iter().map(|(name, _)| name).collect();
        assert_eq!(names[0], "bcf.version");
        assert!(names.contains(&"project.bcfp".to_string()));
        assert_eq!(
            names.contains(&"extensions.xml".to_string()),
            version == BcfVersion::V3_0
        );
        let folders: Vec<&String> = names.iter().filter(|n| n.ends_with('/')).collect();
        assert_eq!(folders.len(), 2, "one directory entry per topic: {names:?}");
        for folder in folders {
            for part in [
                "markup.bcf",
                "viewpoint.bcfv",
                "perspective.bcfv",
                "snapshot.png",
            ] {
                assert!(
                    names.contains(&format!("{folder}{part}")),
                    "{folder}{part} missing in {names:?}"
                );
            }
        }
    }
}

#[test]
fn every_xml_part_is_well_formed_and_keeps_special_characters() {
    for version in [BcfVersion::V2_1, BcfVersion::V3_0] {
        for (name, bytes) in written(version) {
            if name.ends_with('/') || name.ends_with(".png") {
                continue;
            }
            let text = String::from_utf8(bytes).unwrap();
            let doc =
                roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
            if name.ends_with("markup.bcf") {
                let title = doc
                    .descendants()
                    .find(|n| n.has_tag_name("Title"))
                    .unwrap()
                    .text()
                    .unwrap();
                assert!(
                    title.starts_with("Improve ground") || title == "Remove <DT-07>",
                    "{title}"
                );
                let description = doc
                    .descendants()
                    .find(|n| n.has_tag_name("Description"))
                    .unwrap();
                assert_eq!(
                    description.text().unwrap(),
                    document().topics[0].description
                );
                let comments: Vec<_> = doc
                    .descendants()
                    .filter(|n| {
                        n.has_tag_name("Comment")
                            && n.parent().is_some_and(|p| !p.has_tag_name("Comment"))
                    })
                    .filter_map(|n| {
                        n.children()
                            .find(|c| c.has_tag_name("Comment"))
                            .and_then(|c| c.text())
                    })
                    .collect();
                assert_eq!(comments, ["fleet cost −4 %", "Ünloading zone 🚧"]);
            }
        }
    }
}

#[test]
fn topic_folders_match_topic_guids_and_viewpoints_match_their_files() {
    for version in [BcfVersion::V2_1, BcfVersion::V3_0] {
        let files = written(version);
        let read = |name: &str| {
            let bytes = &files
                .iter()
                .find(|(n, _)| n == name)
                .unwrap_or_else(|| panic!("{name}"))
                .1;
            String::from_utf8(bytes.clone()).unwrap()
        };
        for (folder, _) in files.iter().filter(|(n, _)| n.ends_with('/')) {
            let guid = folder.trim_end_matches('/');
            assert_eq!(guid, guid.to_lowercase(), "BCF 3.0 wants lowercase GUIDs");
            let markup = read(&format!("{guid}/markup.bcf"));
            let doc = roxmltree::Document::parse(&markup).unwrap();
            let topic = doc.descendants().find(|n| n.has_tag_name("Topic")).unwrap();
            assert_eq!(topic.attribute("Guid"), Some(guid));
            let viewpoint_tag = if version == BcfVersion::V2_1 {
                "Viewpoints"
            } else {
                "ViewPoint"
            };
            for vp in doc.descendants().filter(|n| n.has_tag_name(viewpoint_tag)) {
                let file = vp
                    .children()
                    .find(|c| c.has_tag_name("Viewpoint"))
                    .unwrap()
                    .text()
                    .unwrap();
                let visinfo = read(&format!("{guid}/{file}"));
                let vis = roxmltree::Document::parse(&visinfo).unwrap();
                assert_eq!(vis.root_element().attribute("Guid"), vp.attribute("Guid"));
                let selected: Vec<_> = vis
                    .descendants()
                    .filter(|n| {
                        n.has_tag_name("Component")
                            && n.ancestors().any(|a| a.has_tag_name("Selection"))
                    })
                    .filter_map(|n| n.attribute("IfcGuid"))
                    .collect();
                assert_eq!(selected, ["2O2Fr$t4X7Zf8NOew3FLOH"]);
                // Two cells, four outline segments each.
                assert_eq!(
                    vis.descendants().filter(|n| n.has_tag_name("Line")).count(),
                    8
                );
            }
        }
    }
}

#[test]
fn extensions_declare_every_value_used_in_3_0() {
    let files = written(BcfVersion::V3_0);
    let extensions = &files.iter().find(|(n, _)| n == "extensions.xml").unwrap().1;
    let text = String::from_utf8(extensions.clone()).unwrap();
    for value in [
        "Layout change",
        "Open",
        "High",
        "Logistics",
        "Baustraße",
        "sitefleet",
        "Site setup",
    ] {
        assert!(
            text.contains(&format!(">{value}<")),
            "{value} not declared in {text}"
        );
    }
}

#[test]
fn output_is_reproducible() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.bcfzip"), dir.path().join("b.bcfzip"));
    write_bcf(&a, &document(), BcfVersion::V2_1).unwrap();
    write_bcf(&b, &document(), BcfVersion::V2_1).unwrap();
    assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
}

#[test]
fn invalid_topics_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.bcfzip");
    let mut no_component = document();
    no_component.topics[1].components.clear();
    let mut bad_guid = document();
    bad_guid.topics[0].components = vec!["not-a-guid".into()];
    let mut no_focus = document();
    no_focus.topics[0].focus.clear();
    let mut nan = document();
    nan.topics[0].ground_z = f64::NAN;
    let mut jpeg = document();
    jpeg.topics[0].snapshot_png = vec![0xff, 0xd8, 0xff];
    for (doc, expected) in [
        (no_component, "topic 2"),
        (bad_guid, "not-a-guid"),
        (no_focus, "no focus"),
        (nan, "finite"),
        (jpeg, "not a PNG"),
    ] {
        let err = write_bcf(&path, &doc, BcfVersion::V2_1)
            .unwrap_err()
            .to_string();
        assert!(err.contains(expected) && err.contains("s.bcfzip"), "{err}");
        assert!(!path.exists());
    }
}

#[test]
fn versions_parse_from_the_command_line_spelling() {
    assert_eq!("2.1".parse::<BcfVersion>(), Ok(BcfVersion::V2_1));
    assert_eq!("3.0".parse::<BcfVersion>(), Ok(BcfVersion::V3_0));
    assert!(
        "2.0"
            .parse::<BcfVersion>()
            .unwrap_err()
            .contains("2.1 or 3.0")
    );
}
