//! The HTML report in a real browser: headless Chromium loads a rendered report at several plan
//! steps, and the dumped DOM must show every machine drawn in its planned cell.
//!
//! Needs `/usr/bin/chromium` (or `SITEFLEET_CHROMIUM`). Without it the tests skip with a message,
//! except under `CI=true`, where they fail: `.ci/run` installs Debian's `chromium`.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use sitefleet::export::report::{
    CellConflicts, ConflictCounts, ConflictView, Effect, GridView, Layer, MachineConflicts,
    MachineKpi, MachineView, PointView, ReportData, SuggestionView, write_report,
};

const WIDTH: u32 = 12;
const HEIGHT: u32 = 8;
/// A machine id that would end the data element if the page did not escape it.
const TRICKY_ID: &str = "crane \"C\" </script><b>";

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

/// The Chromium binary, or `None` (after saying why) when the test should skip.
fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("SITEFLEET_CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    if path.exists() {
        return Some(path);
    }
    assert!(
        !in_ci(),
        "{} is missing: CI must install chromium (see .ci/run)",
        path.display()
    );
    eprintln!(
        "skipping the browser test: {} is missing (apt-get install chromium)",
        path.display()
    );
    None
}

/// A path from `start` following `moves`: `E`/`W`/`N`/`S` move one cell, `.` waits.
fn walk(start: [u32; 2], moves: &str) -> Vec<[u32; 2]> {
    let mut path = vec![start];
    let mut at = start;
    for m in moves.chars() {
        match m {
            'E' => at[0] += 1,
            'W' => at[0] -= 1,
            'N' => at[1] += 1,
            'S' => at[1] -= 1,
            '.' => {}
            other => panic!("unknown move {other:?}"),
        }
        path.push(at);
    }
    path
}

fn machine(id: &str, kind: &str, path: Vec<[u32; 2]>, step_seconds: f64) -> MachineView {
    MachineView {
        id: id.into(),
        kind: kind.into(),
        priority: 1,
        path,
        step_seconds,
    }
}

/// Three machines on a 12 × 8 site with a wall (gap at y = 4) down column 6.
fn report() -> ReportData {
    let n = (WIDTH * HEIGHT) as usize;
    let xy = |i: usize| ((i % WIDTH as usize) as f64, (i / WIDTH as usize) as f64);
    let layer = |name: &str, unit: &str, f: &dyn Fn(f64, f64) -> f64| Layer {
        name: name.into(),
        unit: unit.into(),
        values: (0..n).map(|i| f(xy(i).0, xy(i).1)).collect(),
    };
    let machines = vec![
        machine("EX-01", "excavator", walk([0, 4], "...EEEEEEEEEE"), 5.0),
        machine("TR-02", "truck", walk([7, 5], "SWWSSS"), 5.0),
        machine(TRICKY_ID, "mobile crane", walk([2, 0], "NNN.EE"), 7.5),
    ];
    let counts = |initial_vertex, search_edge| ConflictCounts {
        initial_vertex,
        initial_edge: 1,
        search_vertex: 2,
        search_edge,
    };
    ReportData {
        title: "browser_site.ifc — 3 machines".into(),
        grid: GridView {
            width: WIDTH,
            height: HEIGHT,
            cell_size_m: 2.5,
            origin: [1000.0, 2000.0],
            north_deg: 15.0,
            layers: vec![
                layer("roughness", "", &|x, y| {
                    1.0 + (x * 0.7 + y * 1.3).sin().abs()
                }),
                layer("slope", "°", &|x, _| x * 0.8),
                layer("safety", "", &|_, y| y / 7.0),
                layer("danger", "", &|x, y| {
                    if (x - 9.0).abs() + (y - 6.0).abs() < 3.0 {
                        5.0
                    } else {
                        0.0
                    }
                }),
            ],
            blocked: (0..n).map(|i| xy(i).0 == 6.0 && xy(i).1 != 4.0).collect(),
            // No reasons: the map draws every blocked cell alike.
            blocked_reason: Vec::new(),
            blocking_rules: String::new(),
        },
        points: vec![
            PointView {
                name: "Gate west".into(),
                role: "gate".into(),
                cells: vec![[0, 3], [0, 4], [0, 5]],
                access: [1, 4],
            },
            PointView {
                name: "Store east".into(),
                role: "store".into(),
                cells: vec![[10, 0], [11, 0], [10, 1], [11, 1]],
                access: [9, 1],
            },
        ],
        machines,
        project_start: "2027-03-01T07:00:00".into(),
        conflicts: ConflictView {
            source: "Counted in the test's own search.".into(),
            cells: vec![
                CellConflicts {
                    cell: [6, 4],
                    counts: counts(3, 1),
                },
                CellConflicts {
                    cell: [5, 4],
                    counts: counts(1, 0),
                },
                CellConflicts {
                    cell: [4, 3],
                    counts: counts(0, 2),
                },
            ],
            machines: vec![
                MachineConflicts {
                    machine: "EX-01".into(),
                    initial: 4,
                    search: 4,
                },
                MachineConflicts {
                    machine: "TR-02".into(),
                    initial: 3,
                    search: 3,
                },
                MachineConflicts {
                    machine: TRICKY_ID.into(),
                    initial: 2,
                    search: 2,
                },
            ],
        },
        suggestions: vec![SuggestionView {
            title: "Open a second gap in the wall at (6, 2)".into(),
            sentence: "A second crossing lets EX-01 start without waiting for TR-02.".into(),
            cells: vec![[6, 2]],
            effects: vec![
                Effect {
                    label: "Makespan".into(),
                    before: 50.0,
                    after: 40.0,
                    unit: "s".into(),
                    lower_is_better: true,
                },
                Effect {
                    label: "Conflicts".into(),
                    before: 7.0,
                    after: 2.0,
                    unit: String::new(),
                    lower_is_better: true,
                },
            ],
            bcf_topic_guid: "3f2504e0-4f89-41d3-9a0c-0305e82c3301".into(),
        }],
        kpis: vec![
            kpi("EX-01", 25.0, 50.0, 0.0, "2027-03-01T07:00:50"),
            kpi("TR-02", 20.0, 40.0, 10.0, "2027-03-01T07:00:50"),
            kpi(TRICKY_ID, 12.5, 37.5, 7.5, "2027-03-01T07:00:45"),
        ],
        summary: vec![
            ("Solver".into(), "CBS (optimal)".into()),
            ("Sum of costs".into(), "137.5 s".into()),
            ("Makespan".into(), "50 s".into()),
        ],
    }
}

fn kpi(id: &str, distance_m: f64, travel_s: f64, waiting_s: f64, arrival: &str) -> MachineKpi {
    MachineKpi {
        machine: id.into(),
        distance_m,
        travel_s,
        waiting_s,
        cost: travel_s + waiting_s,
        arrival: arrival.into(),
    }
}

/// Writes the report into a fresh directory and returns both.
fn written_report() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("report.html");
    write_report(&path, &report()).unwrap();
    (dir, path)
}

/// Runs headless Chromium on `url` with `extra` arguments; returns stdout, panics on failure.
fn run_chromium(chromium: &Path, url: &str, extra: &[&str]) -> String {
    let profile = tempfile::tempdir().unwrap();
    let mut child = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(extra)
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("chromium starts");
    // Read both pipes on threads so a chatty browser cannot fill one and stall.
    let mut stdout = child.stdout.take().unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let out = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stdout, &mut s).map(|_| s)
    });
    let err = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut s).map(|_| s)
    });
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            child.kill().unwrap();
            panic!("chromium did not finish loading {url} within two minutes");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let out = out.join().unwrap().unwrap();
    let err = err.join().unwrap().unwrap();
    assert!(
        status.success(),
        "chromium failed on {url}: {status}\n{err}"
    );
    assert!(
        !err.contains("Uncaught"),
        "the page's script threw on {url}:\n{err}"
    );
    out
}

fn dump_dom(chromium: &Path, page: &Path, fragment: &str) -> String {
    let url = format!("file://{}#{fragment}", page.display());
    run_chromium(chromium, &url, &["--dump-dom"])
}

/// The attributes of every `<tag …>` start tag carrying `marker`, as (name, value) lists.
fn tags_with(dom: &str, tag: &str, marker: &str) -> Vec<Vec<(String, String)>> {
    let open = format!("<{tag} ");
    dom.match_indices(&open)
        .filter_map(|(start, _)| {
            let end = start + dom[start..].find('>')?;
            let text = &dom[start + open.len()..end];
            text.contains(marker).then(|| attributes(text))
        })
        .collect()
}

/// Parses `name="value"` pairs as Chromium serialises them (values quoted and entity-escaped).
fn attributes(text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(eq) = rest.find("=\"") {
        let name = rest[..eq].trim().to_string();
        let value_start = eq + 2;
        let value_end = value_start + rest[value_start..].find('"').expect("closing quote");
        let value = rest[value_start..value_end]
            .replace("&quot;", "\"")
            .replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&nbsp;", "\u{a0}")
            .replace("&amp;", "&");
        out.push((name, value));
        rest = &rest[value_end + 1..];
    }
    out
}

fn attr<'a>(attrs: &'a [(String, String)], name: &str) -> &'a str {
    attrs
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, v)| v.as_str())
        .unwrap_or_else(|| panic!("no attribute {name} in {attrs:?}"))
}

/// Checks that the DOM shows step `t`: every marker in its planned cell, drawn at that cell's
/// centre, and the step and clock of the timeline.
fn assert_drawn_at(dom: &str, t: usize) {
    let data = report();
    let markers = tags_with(dom, "circle", "machine-marker");
    assert_eq!(markers.len(), data.machines.len(), "one marker per machine");
    for machine in &data.machines {
        let marker = markers
            .iter()
            .find(|m| attr(m, "data-machine") == machine.id)
            .unwrap_or_else(|| panic!("no marker for {:?}", machine.id));
        let planned = machine.path[t.min(machine.path.len() - 1)];
        let drawn = [attr(marker, "data-cell-x"), attr(marker, "data-cell-y")];
        assert_eq!(
            drawn,
            [planned[0].to_string(), planned[1].to_string()],
            "{} at step {t}",
            machine.id
        );
        // The circle's centre, in SVG units with rows counted from the top, is the cell's centre.
        let cx: f64 = attr(marker, "cx").parse().unwrap();
        let cy: f64 = attr(marker, "cy").parse().unwrap();
        assert_eq!(
            cx,
            f64::from(planned[0]) + 0.5,
            "{} cx at step {t}",
            machine.id
        );
        assert_eq!(
            cy,
            f64::from(HEIGHT - 1 - planned[1]) + 0.5,
            "{} cy at step {t}",
            machine.id
        );
    }
    let timeline = &tags_with(dom, "div", "id=\"timeline\"")[0];
    assert_eq!(attr(timeline, "data-step"), t.to_string());
    // The headline clock is the latest machine clock: the crane's 7.5 s steps.
    let seconds = (t as f64 * 7.5).floor() as u32;
    let expected = format!("2027-03-01 07:{:02}:{:02}", seconds / 60, seconds % 60);
    assert_eq!(attr(timeline, "data-clock"), expected, "clock at step {t}");
}

fn max_step() -> usize {
    report()
        .machines
        .iter()
        .map(|m| m.path.len() - 1)
        .max()
        .unwrap()
}

#[test]
fn every_machine_is_drawn_in_its_planned_cell() {
    let Some(chromium) = chromium() else { return };
    let (_dir, page) = written_report();
    for t in [0, 1, 3, 6, max_step()] {
        let dom = dump_dom(&chromium, &page, &format!("t={t}"));
        assert_drawn_at(&dom, t);
    }
    // Past the end the slider stops at the last step, where every machine has arrived.
    let dom = dump_dom(&chromium, &page, "t=99");
    assert_drawn_at(&dom, max_step());
}

#[test]
fn stepping_the_animation_lands_where_seeking_does() {
    let Some(chromium) = chromium() else { return };
    let (_dir, page) = written_report();
    let dom = dump_dom(&chromium, &page, "t=2&steps=5");
    assert_drawn_at(&dom, 7);
}

#[test]
fn the_rest_of_the_page_is_drawn() {
    let Some(chromium) = chromium() else { return };
    let (_dir, page) = written_report();
    let dom = dump_dom(&chromium, &page, "t=0");
    let data = report();
    // Heat map, initial phase, all types: each listed cell has initial conflicts.
    let heat = tags_with(&dom, "rect", "data-count");
    let counts: Vec<u32> = heat
        .iter()
        .map(|r| attr(r, "data-count").parse().unwrap())
        .collect();
    assert_eq!(counts, vec![4, 2, 1], "initial vertex + edge per cell");
    // The timetable has one row per machine, and the fleet list too.
    assert_eq!(
        tags_with(&dom, "tr", "data-machine").len(),
        2 * data.machines.len()
    );
    assert!(
        dom.contains("3f2504e0-4f89-41d3-9a0c-0305e82c3301"),
        "BCF topic GUID shown"
    );
    assert!(
        dom.contains("Gate west") && dom.contains("Store east"),
        "points labelled"
    );
    assert!(
        dom.contains("Counted in the test's own search."),
        "the heat map says which search it counts"
    );
}

/// The heat map's counts, in data order, after the link picked `phase` and `kind`.
fn heat_counts(chromium: &Path, page: &Path, phase: &str, kind: &str) -> Vec<u32> {
    let dom = dump_dom(chromium, page, &format!("t=0&heat={phase}&conflict={kind}"));
    tags_with(&dom, "rect", "data-count")
        .iter()
        .map(|r| attr(r, "data-count").parse().unwrap())
        .collect()
}

#[test]
fn the_heat_map_toggles_phase_and_type() {
    let Some(chromium) = chromium() else { return };
    let (_dir, page) = written_report();
    let data = report();
    // Expected counts from the data: the chosen keys summed per cell, zero cells not drawn.
    let expected = |keys: &[fn(&ConflictCounts) -> u32]| -> Vec<u32> {
        data.conflicts
            .cells
            .iter()
            .map(|c| keys.iter().map(|k| k(&c.counts)).sum())
            .filter(|&n| n > 0)
            .collect()
    };
    let iv: fn(&ConflictCounts) -> u32 = |c| c.initial_vertex;
    let ie: fn(&ConflictCounts) -> u32 = |c| c.initial_edge;
    let sv: fn(&ConflictCounts) -> u32 = |c| c.search_vertex;
    let se: fn(&ConflictCounts) -> u32 = |c| c.search_edge;
    for (phase, kind, keys) in [
        ("initial", "all", vec![iv, ie]),
        ("initial", "vertex", vec![iv]),
        ("initial", "edge", vec![ie]),
        ("search", "all", vec![sv, se]),
        ("search", "vertex", vec![sv]),
        ("search", "edge", vec![se]),
    ] {
        assert_eq!(
            heat_counts(&chromium, &page, phase, kind),
            expected(&keys),
            "{phase} / {kind}"
        );
    }
    // Spot-check against hand-worked numbers so a wrong `expected` cannot hide a wrong page.
    assert_eq!(heat_counts(&chromium, &page, "search", "edge"), vec![1, 2]);
    assert_eq!(
        heat_counts(&chromium, &page, "initial", "vertex"),
        vec![3, 1]
    );
}

#[test]
fn the_troublemakers_chart_ranks_machines_by_conflicts() {
    let Some(chromium) = chromium() else { return };
    let (_dir, page) = written_report();
    let dom = dump_dom(&chromium, &page, "t=0");
    let rows: Vec<(String, u32)> = tags_with(&dom, "g", "troublemaker")
        .iter()
        .map(|g| {
            (
                attr(g, "data-machine").to_string(),
                attr(g, "data-total").parse().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        rows,
        vec![
            ("EX-01".to_string(), 8),
            ("TR-02".to_string(), 6),
            (TRICKY_ID.to_string(), 4)
        ]
    );
    let bars: Vec<u32> = tags_with(&dom, "rect", "data-phase")
        .iter()
        .map(|r| attr(r, "data-n").parse().unwrap())
        .collect();
    assert_eq!(
        bars,
        vec![4, 4, 3, 3, 2, 2],
        "initial and search bar per machine"
    );
}

#[test]
fn the_layer_and_show_toggles_follow_the_link() {
    let Some(chromium) = chromium() else { return };
    let (_dir, page) = written_report();
    let image = |dom: &str| tags_with(dom, "image", "data-layer").remove(0);
    // Roughness by default; any layer by name; none.
    let dom = dump_dom(&chromium, &page, "t=0");
    assert_eq!(attr(&image(&dom), "data-layer"), "roughness");
    for name in ["slope", "safety", "danger"] {
        let dom = dump_dom(&chromium, &page, &format!("t=0&layer={name}"));
        let drawn = image(&dom);
        assert_eq!(attr(&drawn, "data-layer"), name);
        assert!(!drawn.iter().any(|(n, _)| n == "display"), "{name} shown");
        assert!(attr(&drawn, "href").starts_with("data:image/png;base64,"));
    }
    let dom = dump_dom(&chromium, &page, "t=0&layer=none");
    assert_eq!(attr(&image(&dom), "display"), "none");
    // Blocked cells and paths switched off; the points stay.
    let dom = dump_dom(&chromium, &page, "t=0&hide=blocked,paths");
    let display = |tag: &str, class: &str| {
        let found = tags_with(&dom, tag, &format!("class=\"{class}\""));
        assert_eq!(found.len(), 1, "one {tag}.{class}");
        found[0]
            .iter()
            .find(|(n, _)| n == "display")
            .map(|(_, v)| v.clone())
    };
    assert_eq!(display("g", "blocked").as_deref(), Some("none"));
    assert_eq!(display("g", "paths").as_deref(), Some("none"));
    assert_eq!(display("g", "points"), None);
}

#[test]
fn a_screenshot_is_saved_as_an_artifact() {
    let Some(chromium) = chromium() else { return };
    let (_dir, page) = written_report();
    // Integration tests get `target/tmp`; the artifact goes beside it, in `target/report-artifacts`.
    let target = Path::new(env!("CARGO_TARGET_TMPDIR")).parent().unwrap();
    let artifacts = target.join("report-artifacts");
    std::fs::create_dir_all(&artifacts).unwrap();
    let shot = artifacts.join("report.png");
    let _ = std::fs::remove_file(&shot);
    let url = format!("file://{}#t=4", page.display());
    let screenshot = format!("--screenshot={}", shot.display());
    run_chromium(
        &chromium,
        &url,
        &[&screenshot, "--window-size=1400,1000", "--hide-scrollbars"],
    );
    let bytes = std::fs::read(&shot).expect("chromium wrote the screenshot");
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "the screenshot is a PNG"
    );
    // Width and height from the IHDR chunk.
    let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert_eq!((width, height), (1400, 1000));
    std::fs::copy(&page, artifacts.join("report.html")).unwrap();
}

#[test]
fn a_report_without_machines_or_conflicts_still_renders() {
    let Some(chromium) = chromium() else { return };
    let mut data = report();
    data.machines.clear();
    data.kpis.clear();
    data.conflicts = ConflictView::default();
    data.suggestions.clear();
    data.grid.layers.clear();
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("report.html");
    write_report(&page, &data).unwrap();
    // `run_chromium` fails if the script throws; the empty states must be said, not left blank.
    let dom = dump_dom(&chromium, &page, "t=3");
    assert!(tags_with(&dom, "circle", "machine-marker").is_empty());
    assert_eq!(
        attr(&tags_with(&dom, "div", "id=\"timeline\"")[0], "data-step"),
        "0"
    );
    assert!(dom.contains("No machine took part in a conflict."));
    assert!(dom.contains("No layout change improved the plan."));
}

#[test]
fn a_machine_named_in_the_link_is_focused() {
    let Some(chromium) = chromium() else { return };
    let (_dir, page) = written_report();
    let dom = dump_dom(&chromium, &page, "t=0&machine=TR-02");
    let focused = tags_with(&dom, "tr", "focused");
    assert_eq!(
        focused.len(),
        2,
        "its row in the fleet list and in the timetable"
    );
    assert!(
        focused
            .iter()
            .all(|row| attr(row, "data-machine") == "TR-02")
    );
    // The two other machines' path and marker groups are faded.
    assert_eq!(tags_with(&dom, "g", "opacity=\"0.18\"").len(), 4);
    assert_eq!(tags_with(&dom, "g", "opacity=\"1\"").len(), 2);
}

/// The report `sitefleet run` writes for the default sample, with the plan.json it drew from.
fn pipeline_report() -> (tempfile::TempDir, serde_json::Value, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let output = assert_cmd::Command::cargo_bin("sitefleet")
        .unwrap()
        .args(["-q", "run", "--deadline", "1", "--out"])
        .arg(dir.path())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let read = |name: &str| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(dir.path().join(name)).unwrap()).unwrap()
    };
    let (plan, grid) = (read("plan.json"), read("grid.json"));
    (dir, plan, grid)
}

/// The JSON the page carries in its data element.
fn page_data(page: &Path) -> serde_json::Value {
    let html = std::fs::read_to_string(page).unwrap();
    let start = html.find(r#"id="report-data">"#).unwrap() + r#"id="report-data">"#.len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).unwrap()
}

#[test]
fn the_pipelines_report_draws_every_machine_where_plan_json_puts_it() {
    let Some(chromium) = chromium() else { return };
    let (dir, plan, grid) = pipeline_report();
    let page = dir.path().join("report.html");
    let height = grid["height"].as_u64().unwrap() as f64;
    let machines = plan["machines"].as_array().unwrap();
    let makespan = plan["makespan"].as_u64().unwrap() as usize;
    let steps: Vec<f64> = page_data(&page)["machines"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["step_seconds"].as_f64().unwrap())
        .collect();
    // Blocked cells are drawn by reason, as many as grid.json lists, and the legend states the
    // import's blocking rules (the obstacle cover share, fences).
    let dom = dump_dom(&chromium, &page, "t=0");
    let mut listed: std::collections::BTreeMap<String, usize> = Default::default();
    for row in grid["layers"]["blocked_reason"].as_array().unwrap() {
        for why in row.as_array().unwrap().iter().filter_map(|v| v.as_str()) {
            *listed.entry(why.to_string()).or_default() += 1;
        }
    }
    assert!(
        listed.contains_key("fence") && listed.contains_key("obstacle"),
        "{listed:?}"
    );
    for (why, n) in &listed {
        let drawn = tags_with(&dom, "path", &format!("data-reason=\"{why}\""));
        assert_eq!(drawn.len(), 1, "one path for {why}");
        assert_eq!(attr(&drawn[0], "data-cells"), n.to_string(), "{why} cells");
    }
    let legend = dom
        .split("id=\"blocked-legend\"")
        .nth(1)
        .and_then(|rest| rest.split("</p>").next())
        .expect("the blocked-cells legend");
    for needle in [
        format!("{} fence", listed["fence"]),
        format!("{} obstacle", listed["obstacle"]),
        "covers at least 50 % of it; a fence blocks every cell its line crosses".to_string(),
    ] {
        assert!(legend.contains(&needle), "{needle:?} in {legend}");
    }
    for t in [0, 1, makespan / 2, makespan] {
        let dom = dump_dom(&chromium, &page, &format!("t={t}"));
        let markers = tags_with(&dom, "circle", "machine-marker");
        assert_eq!(markers.len(), machines.len(), "one marker per machine");
        for machine in machines {
            let id = machine["id"].as_str().unwrap();
            let cells = machine["cells"].as_array().unwrap();
            let planned = &cells[t.min(cells.len() - 1)];
            let (x, y) = (planned[0].as_u64().unwrap(), planned[1].as_u64().unwrap());
            let marker = markers
                .iter()
                .find(|m| attr(m, "data-machine") == id)
                .unwrap_or_else(|| panic!("no marker for {id}"));
            assert_eq!(
                [attr(marker, "data-cell-x"), attr(marker, "data-cell-y")],
                [x.to_string(), y.to_string()],
                "{id} at step {t}"
            );
            let cy: f64 = attr(marker, "cy").parse().unwrap();
            assert_eq!(cy, height - 1.0 - y as f64 + 0.5, "{id} drawn in row {y}");
        }
        // The 4D clock: the project start plus t steps of the slowest machine.
        let latest = steps.iter().map(|s| t as f64 * s).fold(0.0, f64::max);
        let seconds = ((latest * 1000.0).round() as u64 / 1000) + 7 * 3600;
        let expected = format!(
            "2027-03-01 {:02}:{:02}:{:02}",
            seconds / 3600,
            seconds / 60 % 60,
            seconds % 60
        );
        let timeline = &tags_with(&dom, "div", "id=\"timeline\"")[0];
        assert_eq!(attr(timeline, "data-clock"), expected, "clock at step {t}");
    }
    // The pipeline's page as a picture beside the hand-made one's (see the screenshot test).
    let artifacts = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .unwrap()
        .join("report-artifacts");
    std::fs::create_dir_all(&artifacts).unwrap();
    let shot = artifacts.join("report-open_site.png");
    let _ = std::fs::remove_file(&shot);
    let url = format!("file://{}#t={}", page.display(), makespan / 2);
    let screenshot = format!("--screenshot={}", shot.display());
    run_chromium(
        &chromium,
        &url,
        &[&screenshot, "--window-size=1400,1900", "--hide-scrollbars"],
    );
    let bytes = std::fs::read(&shot).expect("chromium wrote the screenshot");
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "the screenshot is a PNG"
    );
}

#[test]
fn the_pipelines_report_links_each_suggestion_to_a_topic_of_the_bcf() {
    let (dir, _, _) = pipeline_report();
    let data = page_data(&dir.path().join("report.html"));
    let archive =
        zip::ZipArchive::new(std::fs::File::open(dir.path().join("suggestions.bcfzip")).unwrap())
            .unwrap();
    let topics: std::collections::BTreeSet<String> = archive
        .file_names()
        .filter_map(|n| Some(n.ok()?.strip_suffix("/markup.bcf")?.to_string()))
        .collect();
    let suggestions = data["suggestions"].as_array().unwrap();
    assert!(!suggestions.is_empty(), "the default sample gets advice");
    // The summary topic plus one per suggestion.
    assert_eq!(topics.len(), suggestions.len() + 1);
    for s in suggestions {
        let guid = s["bcf_topic_guid"].as_str().unwrap();
        assert!(
            topics.contains(guid),
            "{guid} is not a topic of the archive"
        );
    }
}
