//! Bad input to the site layer through the CLI: broken rules files and sites the grid cannot
//! serve. Each gives exit code 2 and a message that says where (the rules file's line, the
//! logistic point) and what, never a panic.

use std::path::{Path, PathBuf};

use assert_cmd::Command;

const DEFAULT_RULES: &str = include_str!("../rules/default.toml");

/// Runs `sitefleet import MODEL [--rules RULES] --out DIR` and returns its stderr, after
/// checking the exit code is 2 and nothing panicked.
fn refused(model: &Path, rules: Option<&Path>) -> String {
    let out = tempfile::tempdir().expect("temp dir");
    let mut cmd = Command::cargo_bin("sitefleet").expect("binary");
    cmd.arg("import").arg(model);
    if let Some(rules) = rules {
        cmd.arg("--rules").arg(rules);
    }
    let output = cmd.arg("--out").arg(out.path()).output().expect("runs");
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert_eq!(output.status.code(), Some(2), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "stderr: {stderr}");
    stderr
}

fn open_site() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("ifc_samples/open_site.ifc")
}

/// The default rules with `from` replaced by `to` (once), written as `name` in `dir`.
fn edited_rules(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    assert!(DEFAULT_RULES.contains(from), "default rules lack {from:?}");
    let path = dir.join(name);
    std::fs::write(&path, DEFAULT_RULES.replacen(from, to, 1)).expect("write rules");
    path
}

/// The 1-based line of the first occurrence of `text` in the default rules.
fn line_of(text: &str) -> usize {
    let at = DEFAULT_RULES.find(text).expect("text in the default rules");
    DEFAULT_RULES[..at].matches('\n').count() + 1
}

#[test]
fn broken_rules_files_name_their_line() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cases = [
        // A TOML syntax error.
        (
            "syntax.toml",
            "cell_size = 10.0",
            "cell_size = = 10.0",
            "cell_size = 10.0",
        ),
        // An unknown role.
        (
            "role.toml",
            "role = \"gate\"",
            "role = \"portal\"",
            "role = \"gate\"",
        ),
        // A regex that does not compile.
        (
            "regex.toml",
            "text = '(\\bgate\\b",
            "text = '((\\bgate\\b",
            "text = '(\\bgate\\b",
        ),
        // A negative layer weight.
        (
            "weight.toml",
            "danger = 1.0",
            "danger = -1.0",
            "danger = 1.0",
        ),
    ];
    for (name, from, to, locate) in cases {
        let rules = edited_rules(dir.path(), name, from, to);
        let stderr = refused(&open_site(), Some(&rules));
        let want = format!("{name}:{}", line_of(locate));
        assert!(
            stderr.contains(&want),
            "{name}: expected {want:?} in {stderr}"
        );
    }
}

/// A metre-unit IFC4 model of axis-aligned proxies, each `(name, [x0, y0, x1, y1])`, 3 m tall,
/// with no IfcSite (the grid's extent is then the products plus the rules' margin).
fn proxies_ifc(proxies: &[(&str, [f64; 4])]) -> String {
    let mut data = String::from(
        "#1=IFCPROJECT('0YvctVUKr0kugbFTf53O9L',$,'project',$,$,$,$,(#30),#2);\n\
         #2=IFCUNITASSIGNMENT((#3));\n\
         #3=IFCSIUNIT(*,.LENGTHUNIT.,$,.METRE.);\n\
         #10=IFCCARTESIANPOINT((0.,0.,0.));\n\
         #11=IFCAXIS2PLACEMENT3D(#10,$,$);\n\
         #25=IFCDIRECTION((0.,0.,1.));\n\
         #30=IFCGEOMETRICREPRESENTATIONCONTEXT($,'Model',3,1.E-05,#11,$);\n",
    );
    for (k, (name, [x0, y0, x1, y1])) in proxies.iter().enumerate() {
        let n = 100 + 10 * k;
        let (w, h) = (x1 - x0, y1 - y0);
        data.push_str(&format!(
            "#{n}=IFCCARTESIANPOINT(({x0:.3},{y0:.3},0.));\n\
             #{}=IFCAXIS2PLACEMENT3D(#{n},$,$);\n\
             #{}=IFCLOCALPLACEMENT($,#{});\n\
             #{}=IFCBUILDINGELEMENTPROXY('{:0>22}',$,'{name}',$,$,#{},#{},$,$);\n\
             #{}=IFCPRODUCTDEFINITIONSHAPE($,$,(#{}));\n\
             #{}=IFCSHAPEREPRESENTATION(#30,'Body','SweptSolid',(#{}));\n\
             #{}=IFCEXTRUDEDAREASOLID(#{},#11,#25,3.);\n\
             #{}=IFCRECTANGLEPROFILEDEF(.AREA.,$,#{},{w:.3},{h:.3});\n\
             #{}=IFCAXIS2PLACEMENT2D(#{},$);\n\
             #{}=IFCCARTESIANPOINT(({:.3},{:.3}));\n",
            n + 1,
            n + 2,
            n + 1,
            n + 3,
            k + 1,
            n + 2,
            n + 4,
            n + 4,
            n + 5,
            n + 5,
            n + 6,
            n + 6,
            n + 7,
            n + 7,
            n + 8,
            n + 8,
            n + 9,
            n + 9,
            w / 2.0,
            h / 2.0,
        ));
    }
    format!(
        "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('ViewDefinition [test]'),'2;1');\n\
         FILE_NAME('site.ifc','2026-01-01T00:00:00',(''),(''),'','','');\n\
         FILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n{data}ENDSEC;\nEND-ISO-10303-21;\n"
    )
}

fn write_model(dir: &Path, name: &str, proxies: &[(&str, [f64; 4])]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, proxies_ifc(proxies)).expect("write model");
    path
}

/// A 150 m container yard (an obstacle) with a material store in its middle, 7 cells from the
/// nearest free cell (the default rules allow 5), and a gate outside it.
const WALLED_IN: [(&str, [f64; 4]); 3] = [
    ("Gate 1", [0.0, -20.0, 20.0, -18.0]),
    ("Container Yard", [0.0, 0.0, 150.0, 150.0]),
    ("Material Store 1", [70.0, 70.0, 80.0, 80.0]),
];

#[test]
fn the_walled_in_fixture_is_otherwise_a_valid_site() {
    // The same yard with the store moved out in front of it imports fine, so the refusals below
    // are about the store's position and the gate, nothing else.
    let dir = tempfile::tempdir().expect("temp dir");
    let mut moved = WALLED_IN;
    moved[2].1 = [30.0, -20.0, 40.0, -10.0];
    let model = write_model(dir.path(), "fine.ifc", &moved);
    let out = dir.path().join("out");
    Command::cargo_bin("sitefleet")
        .expect("binary")
        .arg("import")
        .arg(&model)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    assert!(out.join("grid.json").is_file());
}

#[test]
fn a_logistic_point_inside_an_obstacle_is_named() {
    let dir = tempfile::tempdir().expect("temp dir");
    let model = write_model(dir.path(), "walled.ifc", &WALLED_IN);
    let stderr = refused(&model, None);
    assert!(
        stderr.contains("Material Store 1") && stderr.contains("walled.ifc"),
        "{stderr}"
    );
}

#[test]
fn a_site_without_a_gate_says_so() {
    let dir = tempfile::tempdir().expect("temp dir");
    let model = write_model(dir.path(), "gateless.ifc", &WALLED_IN[1..]);
    let stderr = refused(&model, None);
    assert!(
        stderr.contains("gate") && stderr.contains("Material Store 1"),
        "{stderr}"
    );
}

#[test]
fn a_site_with_no_free_cell_says_so() {
    let dir = tempfile::tempdir().expect("temp dir");
    let model = write_model(dir.path(), "full.ifc", &WALLED_IN[1..2]);
    // Without a margin round the products the yard covers every cell.
    let rules = edited_rules(dir.path(), "tight.toml", "margin = 10.0", "margin = 0.0");
    let stderr = refused(&model, Some(&rules));
    assert!(stderr.contains("free cell"), "{stderr}");
}
