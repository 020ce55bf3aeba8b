//! The site layer's file inputs through the public API: rules files and fleet files on disk.

use std::path::Path;

use sitefleet::site::{Fleet, Rules, SiteError};

#[test]
fn the_repository_rules_file_is_the_built_in_one() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("rules/default.toml");
    let from_disk = Rules::load(&path).unwrap();
    let builtin = Rules::builtin();
    let ids = |r: &Rules| r.rules.iter().map(|x| x.id.clone()).collect::<Vec<_>>();
    assert_eq!(ids(&from_disk), ids(&builtin));
    assert_eq!(from_disk.grid, builtin.grid);
}

#[test]
fn a_bad_rules_file_on_disk_names_its_path_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("site-rules.toml");
    std::fs::write(
        &path,
        "version = 1\n\n[[rule]]\nid = \"x\"\nrole = \"obstacle\"\nname = \"[unclosed\"\n",
    )
    .unwrap();
    let err = Rules::load(&path).unwrap_err();
    assert!(matches!(err, SiteError::Rules { line: 6, .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("site-rules.toml:6: bad regex"), "{msg}");

    let missing = dir.path().join("nope.toml");
    assert!(matches!(Rules::load(&missing), Err(SiteError::Read { .. })));
}

#[test]
fn a_bad_fleet_file_on_disk_names_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("site.fleet.toml");
    std::fs::write(
        &path,
        "version = 1\n[[machine]]\nid = \"EX-01\"\nkind = \"excavator\"\nspeed_kmh = -3.0\npriority = 1\nfrom = \"Parking\"\nto = \"Store\"\n",
    )
    .unwrap();
    let msg = Fleet::load(&path).unwrap_err().to_string();
    assert!(
        msg.contains("site.fleet.toml:5: machine 'EX-01': speed_kmh must be > 0"),
        "{msg}"
    );
}
