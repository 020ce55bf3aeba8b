//! `sitefleet run` on every sample in `ifc_samples/` with each of its fleet files: the run
//! succeeds, its `--json` summary matches the fleet and the files written, and the BIM checkers
//! accept the BCF archive, the appended IFC and (IFC4 and later) its 4D schedule.
//!
//! Each run gets `--deadline 3`: optimal search for half of it, then the bounded-suboptimal
//! fallback, so a run stays within seconds in the dev profile.

mod support;

use std::path::{Path, PathBuf};

/// Every fleet file in `ifc_samples/` and the model it belongs to.
const SAMPLES: &[(&str, &str)] = &[
    ("bridge_site.fleet.toml", "bridge_site.ifc"),
    ("corridor_site.fleet.toml", "corridor_site.ifc"),
    ("open_site.fleet.toml", "open_site.ifc"),
    ("open_site_50.fleet.toml", "open_site.ifc"),
    (
        "open_site_ifc2x3_feet.fleet.toml",
        "open_site_ifc2x3_feet.ifc",
    ),
    ("pit_mine.fleet.toml", "pit_mine.ifc"),
];

fn samples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("ifc_samples")
}

#[test]
fn the_list_covers_every_sample_and_fleet_file() {
    let mut fleets = Vec::new();
    let mut models = Vec::new();
    for entry in std::fs::read_dir(samples_dir()).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".fleet.toml") {
            fleets.push(name);
        } else if name.ends_with(".ifc") {
            models.push(name);
        }
    }
    fleets.sort();
    models.sort();
    let listed: Vec<String> = SAMPLES.iter().map(|(f, _)| f.to_string()).collect();
    assert_eq!(fleets, listed, "update SAMPLES when a fleet file is added");
    let mut run: Vec<String> = SAMPLES.iter().map(|(_, m)| m.to_string()).collect();
    run.dedup();
    assert_eq!(models, run, "every sample model is run");
}

fn run_sample(fleet_file: &str) {
    let (_, model_file) = SAMPLES
        .iter()
        .find(|(f, _)| *f == fleet_file)
        .expect("listed in SAMPLES");
    let model = samples_dir().join(model_file);
    let fleet = samples_dir().join(fleet_file);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let output = assert_cmd::Command::cargo_bin("sitefleet")
        .unwrap()
        .args(["-q", "run"])
        .arg(&model)
        .arg("--fleet")
        .arg(&fleet)
        .arg("--out")
        .arg(&out)
        .args(["--deadline", "3", "--json"])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{fleet_file}: run failed ({:?}): {}",
        output.status.code(),
        String::from_utf8_lossy(&output.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout)
        .unwrap_or_else(|e| panic!("{fleet_file}: --json is not one JSON object: {e}"));

    let fleet_text = std::fs::read_to_string(&fleet).unwrap();
    let n_machines = fleet_text
        .lines()
        .filter(|l| l.trim() == "[[machine]]")
        .count();
    assert_eq!(summary["machines"], n_machines, "{fleet_file}");
    // Real time may hold machines back at their starts, but every one of them is still planned.
    let held_back = summary["held_back"].as_array().unwrap();
    assert!(held_back.len() <= n_machines, "{fleet_file}");
    for id in held_back {
        let line = format!("id = {id}");
        assert!(
            fleet_text.contains(&line),
            "{fleet_file}: held back {id} is no machine"
        );
    }
    assert!(summary["sum_of_costs"].as_f64().unwrap() >= summary["lower_bound"].as_f64().unwrap());
    let outputs: Vec<PathBuf> = summary["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| PathBuf::from(p.as_str().unwrap()))
        .collect();
    let stem = model_file.trim_end_matches(".ifc");
    let ifc = out.join(format!("{stem}.sitefleet.ifc"));
    for want in [
        out.join("report.html"),
        out.join("suggestions.bcfzip"),
        ifc.clone(),
        out.join("schedule.csv"),
        out.join("schedule.xml"),
    ] {
        assert!(outputs.contains(&want), "{fleet_file}: {want:?} not listed");
    }
    for path in &outputs {
        assert!(path.is_file(), "{fleet_file}: {path:?} listed but missing");
    }

    let bcf = support::check_bcf(&out.join("suggestions.bcfzip"), &model);
    if bcf.skipped {
        return;
    }
    assert!(bcf.passed(), "{fleet_file} BCF: {bcf}");
    let checked = support::check_ifc(&ifc, &model);
    assert!(checked.passed(), "{fleet_file} IFC: {checked}");
    // IFC2X3 gets the property sets only (docs/formats.md): no work schedule to check.
    let model_text = std::fs::read_to_string(&model).unwrap();
    if !model_text.contains("FILE_SCHEMA(('IFC2X3'))") {
        let schedule = support::check_schedule(&ifc, &dir.path().join("4d"));
        assert!(schedule.passed(), "{fleet_file} schedule: {schedule}");
    }
}

#[test]
fn bridge_site() {
    run_sample("bridge_site.fleet.toml");
}

#[test]
fn corridor_site() {
    run_sample("corridor_site.fleet.toml");
}

#[test]
fn open_site() {
    run_sample("open_site.fleet.toml");
}

#[test]
fn open_site_50_machines() {
    run_sample("open_site_50.fleet.toml");
}

#[test]
fn open_site_ifc2x3_feet() {
    run_sample("open_site_ifc2x3_feet.fleet.toml");
}

#[test]
fn pit_mine() {
    run_sample("pit_mine.fleet.toml");
}
