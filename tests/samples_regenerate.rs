//! The committed samples in `ifc_samples/` are exactly what `examples/make_samples` writes.
//!
//! Regenerate them with `cargo run --example make_samples -- ifc_samples/` after changing the
//! generator; this test then passes again.

use std::path::Path;

#[path = "../examples/make_samples/samples.rs"]
mod samples;

/// The first line where two texts differ, for a readable failure.
fn first_difference(a: &str, b: &str) -> String {
    match a
        .lines()
        .zip(b.lines())
        .enumerate()
        .find(|(_, (x, y))| x != y)
    {
        Some((i, (x, y))) => format!("line {}:\n  committed: {x}\n  generated: {y}", i + 1),
        None => format!(
            "one file is a prefix of the other ({} vs {} lines)",
            a.lines().count(),
            b.lines().count()
        ),
    }
}

#[test]
fn committed_samples_are_byte_identical_to_the_generator_output() {
    let out = tempfile::tempdir().expect("temp dir");
    let written = samples::write_all(out.path()).expect("generator runs");
    assert!(
        written.len() >= 10,
        "expected 5 samples and their fleets, got {written:?}"
    );
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("ifc_samples");
    for name in &written {
        let generated = std::fs::read(out.path().join(name)).expect("generated file");
        let on_disk = std::fs::read(committed.join(name)).unwrap_or_else(|e| {
            panic!("ifc_samples/{name} is not committed ({e}); run the generator")
        });
        if generated != on_disk {
            panic!(
                "ifc_samples/{name} differs from the generator output; rerun `cargo run --example make_samples -- ifc_samples/`\n{}",
                first_difference(
                    &String::from_utf8_lossy(&on_disk),
                    &String::from_utf8_lossy(&generated)
                )
            );
        }
    }
    // Every committed sample or fleet file comes from the generator (no stale leftovers).
    for entry in std::fs::read_dir(&committed).expect("ifc_samples exists") {
        let name = entry
            .expect("dir entry")
            .file_name()
            .to_string_lossy()
            .into_owned();
        if name.ends_with(".ifc") || name.ends_with(".fleet.toml") {
            assert!(
                written.contains(&name),
                "ifc_samples/{name} is not written by the generator"
            );
        }
    }
}

#[test]
fn generation_is_deterministic_across_runs() {
    let (a, b) = (
        tempfile::tempdir().expect("temp dir"),
        tempfile::tempdir().expect("temp dir"),
    );
    let names = samples::write_all(a.path()).expect("first run");
    assert_eq!(samples::write_all(b.path()).expect("second run"), names);
    for name in &names {
        let (x, y) = (
            std::fs::read(a.path().join(name)),
            std::fs::read(b.path().join(name)),
        );
        assert_eq!(
            x.expect("first"),
            y.expect("second"),
            "{name} differs between runs"
        );
    }
}
