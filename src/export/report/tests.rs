use super::*;

/// A 4 × 3 site with one layer, one point and two machines crossing it.
fn small() -> ReportData {
    let n = 12;
    ReportData {
        title: "small.ifc — 2 machines".into(),
        grid: GridView {
            width: 4,
            height: 3,
            cell_size_m: 2.0,
            origin: [100.0, 200.0],
            north_deg: 0.0,
            layers: vec![Layer {
                name: "roughness".into(),
                unit: String::new(),
                values: (0..n).map(f64::from).collect(),
            }],
            blocked: (0..n).map(|i| i == 5).collect(),
            blocked_reason: (0..n)
                .map(|i| {
                    if i == 5 {
                        "fence".into()
                    } else {
                        String::new()
                    }
                })
                .collect(),
            blocking_rules: "A fence blocks every cell its line crosses.".into(),
        },
        points: vec![PointView {
            name: "Gate".into(),
            role: "gate".into(),
            cells: vec![[0, 0], [0, 1]],
            access: [1, 0],
        }],
        machines: vec![
            MachineView {
                id: "EX-01".into(),
                kind: "excavator".into(),
                priority: 1,
                path: vec![[0, 0], [1, 0], [2, 0], [3, 0]],
                step_seconds: 5.0,
            },
            MachineView {
                id: "TR-02".into(),
                kind: "truck".into(),
                priority: 0,
                path: vec![[3, 2], [3, 2], [2, 2]],
                step_seconds: 2.5,
            },
        ],
        project_start: "2027-03-01T07:00:00".into(),
        conflicts: ConflictView {
            source: "a test search".into(),
            cells: vec![CellConflicts {
                cell: [2, 1],
                counts: ConflictCounts {
                    initial_vertex: 1,
                    ..ConflictCounts::default()
                },
            }],
            machines: vec![MachineConflicts {
                machine: "TR-02".into(),
                initial: 1,
                search: 0,
            }],
        },
        suggestions: vec![SuggestionView {
            title: "Gravel the crossing".into(),
            sentence: "Saves 5 s.".into(),
            cells: vec![[2, 1]],
            effects: vec![Effect {
                label: "Makespan".into(),
                before: 20.0,
                after: 15.0,
                unit: "s".into(),
                lower_is_better: true,
            }],
            bcf_topic_guid: "6f1c2d4e-0000-4000-8000-000000000001".into(),
        }],
        kpis: vec![MachineKpi {
            machine: "EX-01".into(),
            distance_m: 6.0,
            travel_s: 15.0,
            waiting_s: 0.0,
            cost: 15.0,
            arrival: "2027-03-01T07:00:15".into(),
        }],
        summary: vec![("Sum of costs".into(), "20 s".into())],
    }
}

/// The text of the page's JSON data element.
fn embedded_json(page: &str) -> &str {
    let open = r#"<script type="application/json" id="report-data">"#;
    let start = page.find(open).expect("the page has a data element") + open.len();
    let end = start
        + page[start..]
            .find("</script>")
            .expect("the data element is closed");
    &page[start..end]
}

#[test]
fn the_page_carries_the_data_as_json_that_reads_back_equal() {
    let data = small();
    let page = render_html(&data);
    let back: ReportData = serde_json::from_str(embedded_json(&page)).unwrap();
    assert_eq!(back, data);
    assert!(page.starts_with("<!DOCTYPE html>"));
    assert!(page.contains("<h1>small.ifc — 2 machines</h1>"));
}

#[test]
fn names_with_markup_cannot_break_out_of_the_data_element() {
    let mut data = small();
    let evil = "</script><script>alert(1)</script><!--";
    data.machines[0].id = evil.into();
    data.kpis[0].machine = evil.into();
    data.title = "<b>site</b> & \"co\"".into();
    let page = render_html(&data);
    let clean = render_html(&small());
    // Exactly the template's own closing tags, however many the data holds.
    assert_eq!(
        page.matches("</script>").count(),
        clean.matches("</script>").count()
    );
    assert!(!page.contains("<b>site</b>"));
    assert!(page.contains("&lt;b&gt;site&lt;/b&gt; &amp; &quot;co&quot;"));
    let back: ReportData = serde_json::from_str(embedded_json(&page)).unwrap();
    assert_eq!(back.machines[0].id, evil);
}

#[test]
fn rendering_is_deterministic_and_self_contained() {
    let page = render_html(&small());
    assert_eq!(page, render_html(&small()));
    // The only URL is the SVG namespace: no scripts, styles, fonts or images from elsewhere.
    let urls: Vec<_> = page
        .match_indices("http")
        .map(|(i, _)| &page[i..i + 30])
        .collect();
    assert!(
        urls.iter()
            .all(|u| u.starts_with("http://www.w3.org/2000/svg")),
        "{urls:?}"
    );
    for needle in ["<link", "@import", "src=\"", "url(//"] {
        assert!(!page.contains(needle), "the page contains {needle:?}");
    }
}

#[test]
fn consistent_data_passes_the_check() {
    assert_eq!(small().check(), Ok(()));
}

#[test]
fn the_check_names_each_inconsistency() {
    type Spoil = fn(&mut ReportData);
    let cases: Vec<(Spoil, &str)> = vec![
        (
            |d| d.grid.layers[0].values.pop().map(drop).unwrap_or(()),
            "layer \"roughness\" has 11 values",
        ),
        (|d| d.grid.blocked.push(false), "blocked layer has 13 cells"),
        (
            |d| d.machines[1].path.push([4, 2]),
            "machine \"TR-02\": cell (4, 2) lies outside",
        ),
        (
            |d| d.points[0].access = [0, 3],
            "logistic point \"Gate\": cell (0, 3)",
        ),
        (|d| d.machines[0].step_seconds = 0.0, "step duration 0 s"),
        (
            |d| d.machines[1].id = "EX-01".into(),
            "\"EX-01\" appears twice",
        ),
        (
            |d| d.kpis[0].machine = "XX".into(),
            "KPI row for unknown machine \"XX\"",
        ),
        (
            |d| d.conflicts.cells[0].cell = [9, 9],
            "conflict heat map: cell (9, 9)",
        ),
        (
            |d| d.suggestions[0].cells.push([0, 7]),
            "suggestion \"Gravel the crossing\"",
        ),
        (|d| d.grid.cell_size_m = f64::NAN, "cell size NaN m"),
    ];
    for (spoil, expected) in cases {
        let mut data = small();
        spoil(&mut data);
        let err = data.check().unwrap_err();
        assert!(
            err.contains(expected),
            "{err:?} should contain {expected:?}"
        );
    }
}

#[test]
fn write_report_writes_the_page_or_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("report.html");
    write_report(&path, &small()).unwrap();
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        render_html(&small())
    );

    let bad_path = dir.path().join("bad.html");
    let mut bad = small();
    bad.machines[0].path.push([7, 7]);
    let err = write_report(&bad_path, &bad).unwrap_err();
    assert!(matches!(err, ExportError::Invalid { .. }), "{err}");
    assert!(err.to_string().contains("bad.html"), "{err}");
    assert!(!bad_path.exists());
}
