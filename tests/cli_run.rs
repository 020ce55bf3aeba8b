//! `sitefleet run` end to end on the default sample: every output exists, the real BIM
//! checkers accept the BCF archive, the appended IFC and its 4D schedule, and ifc4d reads the
//! MS Project timetable. Bad fleet files fail with exit code 2 and the line of the problem.

mod support;

use std::path::Path;

#[test]
fn run_on_the_default_sample_writes_outputs_that_the_checkers_accept() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let output = assert_cmd::Command::cargo_bin("sitefleet")
        .unwrap()
        .args(["run", "--out"])
        .arg(&out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "run failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    for file in [
        "report.html",
        "suggestions.bcfzip",
        "open_site.sitefleet.ifc",
        "schedule.csv",
        "schedule.json",
        "schedule.xml",
        "grid.json",
        "grid.map",
        "mapping.csv",
        "grid.png",
    ] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    // Every machine of the fleet file has one row per step, the first at step 0.
    let fleet = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("ifc_samples/open_site.fleet.toml"),
    )
    .unwrap();
    let n_machines = fleet.lines().filter(|l| l.trim() == "[[machine]]").count();
    let csv = std::fs::read_to_string(out.join("schedule.csv")).unwrap();
    assert_eq!(
        csv.lines()
            .filter(|l| l.contains(",0,") && l.ends_with(",start"))
            .count(),
        n_machines
    );

    let original = Path::new(env!("CARGO_MANIFEST_DIR")).join("ifc_samples/open_site.ifc");
    let bcf = support::check_bcf(&out.join("suggestions.bcfzip"), &original);
    if bcf.skipped {
        return;
    }
    assert!(
        bcf.passed() && bcf.stdout.contains("PASS (0 warning(s))"),
        "{bcf}"
    );
    let ifc = out.join("open_site.sitefleet.ifc");
    let checked = support::check_ifc(&ifc, &original);
    assert!(
        checked.passed() && checked.stdout.contains("PASS (0 warning(s))"),
        "{checked}"
    );
    let schedule = support::check_schedule(&ifc, &dir.path().join("4d"));
    assert!(schedule.passed(), "{schedule}");
    check_msproject_reads_back(&out.join("schedule.xml"), n_machines, dir.path());
}

/// ifc4d's MS Project importer turns `schedule.xml` into an IFC work schedule: one summary task
/// per machine and one timed trip under each, starting at the project start.
fn check_msproject_reads_back(xml: &Path, n_machines: usize, scratch: &Path) {
    const READ: &str = r#"
import sys, ifcopenshell
from ifc4d.msp2ifc import MSP2Ifc
c = MSP2Ifc()
c.xml, c.output = sys.argv[1], sys.argv[2]
c.execute()
f = ifcopenshell.open(sys.argv[2])
for t in f.by_type("IfcTask"):
    tt = t.TaskTime
    print("TASK", t.Name, "|", tt.ScheduleStart if tt else "-", "|", tt.ScheduleFinish if tt else "-")
"#;
    let Some(python) = support::require_python("the MS Project read-back") else {
        return;
    };
    let output = std::process::Command::new(python)
        .args(["-c", READ])
        .arg(xml)
        .arg(scratch.join("from_msp.ifc"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "msp2ifc failed: {stdout}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let tasks: Vec<Vec<&str>> = stdout
        .lines()
        .filter_map(|l| l.strip_prefix("TASK "))
        .map(|l| l.split(" | ").collect())
        .collect();
    assert_eq!(tasks.len(), 2 * n_machines, "{stdout}");
    let trips: Vec<&Vec<&str>> = tasks.iter().filter(|t| t[1] != "-").collect();
    assert_eq!(trips.len(), n_machines, "{stdout}");
    for trip in trips {
        assert!(trip[0].contains(" to "), "{trip:?}");
        assert_eq!(trip[1], "2027-03-01T07:00:00", "{trip:?}");
        assert!(trip[2] > trip[1], "{trip:?} finishes after it starts");
    }
}

/// `sitefleet run` on the open site with `fleet` as its fleet file.
fn run_with_fleet(fleet: &str) -> std::process::Output {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.fleet.toml");
    std::fs::write(&path, fleet).unwrap();
    assert_cmd::Command::cargo_bin("sitefleet")
        .unwrap()
        .arg("run")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("ifc_samples/open_site.ifc"))
        .arg("--fleet")
        .arg(&path)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap()
}

#[test]
fn bad_fleet_files_exit_2_naming_the_line() {
    let good = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("ifc_samples/open_site.fleet.toml"),
    )
    .unwrap();
    // (what to change, the line it is on, what the message says)
    let line_of = |needle: &str| {
        good.lines()
            .position(|l| l == needle)
            .unwrap_or_else(|| panic!("{needle:?} not in the sample fleet"))
            + 1
    };
    let cases = [
        (
            good.replacen("to = \"Loading Zone A\"", "to = \"Loading Zone Q\"", 1),
            line_of("to = \"Loading Zone A\""),
            "unknown logistic point 'Loading Zone Q'",
        ),
        (
            good.replacen("id = \"WL-01\"", "id = \"DT-01\"", 1),
            line_of("id = \"WL-01\""),
            "duplicate machine id 'DT-01'",
        ),
        (
            good.replacen("speed_kmh = 18.0", "speed_kmh = 0.0", 1),
            line_of("speed_kmh = 18.0"),
            "speed_kmh must be > 0",
        ),
    ];
    for (fleet, line, message) in cases {
        let output = run_with_fleet(&fleet);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains(&format!("bad.fleet.toml:{line}: ")) && stderr.contains(message),
            "expected line {line} and {message:?}: {stderr}"
        );
    }
}

#[test]
fn json_and_quiet_print_one_object_and_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let output = assert_cmd::Command::cargo_bin("sitefleet")
        .unwrap()
        .args(["-q", "run", "--json", "--out"])
        .arg(dir.path())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(output.status.success());
    assert!(
        output.stderr.is_empty(),
        "quiet, and no progress off a terminal"
    );
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let csv = std::fs::read_to_string(dir.path().join("schedule.csv")).unwrap();
    let ids: std::collections::BTreeSet<&str> = csv
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').next())
        .collect();
    assert_eq!(summary["machines"], ids.len());
    // The makespan is the longest timetable: its last step number.
    let last_step = csv
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(2)?.parse::<u64>().ok())
        .max()
        .unwrap();
    assert_eq!(summary["makespan_steps"], last_step);
    assert_eq!(summary["outputs"].as_array().unwrap().len(), 10);
}
