//! `sitefleet run` end to end on the default sample: every output exists and the real BIM
//! checkers accept the BCF archive, the appended IFC and its 4D schedule.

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
}
