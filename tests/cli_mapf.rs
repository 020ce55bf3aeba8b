//! `sitefleet mapf` and `sitefleet validate` through the binary, on a MovingAI instance with a
//! known optimal sum of costs (`shared/mapf_bench/optimal_soc.tsv`: empty-32-32 random-1, k = 10,
//! SOC 238).

mod support;

#[test]
fn mapf_writes_optimal_paths_that_validate_accepts_and_validate_rejects_a_mismatch() {
    let Some(shared) = support::require_shared("cli_mapf") else {
        return;
    };
    let bench = shared.join("mapf_bench");
    let (map, scen) = (
        bench.join("empty-32-32.map"),
        bench.join("empty-32-32-random-1.scen"),
    );
    let dir = tempfile::tempdir().unwrap();
    let paths = dir.path().join("paths.txt");
    let run = |args: &[&std::ffi::OsStr]| {
        assert_cmd::Command::cargo_bin("sitefleet")
            .unwrap()
            .args(args)
            .output()
            .unwrap()
    };

    let planned = run(&[
        "mapf".as_ref(),
        "--map".as_ref(),
        map.as_os_str(),
        "--scen".as_ref(),
        scen.as_os_str(),
        "--agents".as_ref(),
        "10".as_ref(),
        "--paths".as_ref(),
        paths.as_os_str(),
        "--json".as_ref(),
    ]);
    assert!(
        planned.status.success(),
        "{}",
        String::from_utf8_lossy(&planned.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&planned.stdout).unwrap();
    assert_eq!(json["solved"], true);
    assert_eq!(json["soc"], 238);
    assert_eq!(std::fs::read_to_string(&paths).unwrap().lines().count(), 10);

    let checked = run(&[
        "validate".as_ref(),
        "--map".as_ref(),
        map.as_os_str(),
        "--scen".as_ref(),
        scen.as_os_str(),
        "--agents".as_ref(),
        "10".as_ref(),
        "--paths".as_ref(),
        paths.as_os_str(),
    ]);
    assert!(
        checked.status.success(),
        "{}",
        String::from_utf8_lossy(&checked.stderr)
    );
    assert!(String::from_utf8_lossy(&checked.stdout).contains("soc 238"));

    let wrong_k = run(&[
        "validate".as_ref(),
        "--map".as_ref(),
        map.as_os_str(),
        "--scen".as_ref(),
        scen.as_os_str(),
        "--agents".as_ref(),
        "11".as_ref(),
        "--paths".as_ref(),
        paths.as_os_str(),
    ]);
    assert_eq!(wrong_k.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&wrong_k.stderr).contains("expected 11 paths"));
}
