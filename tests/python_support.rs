//! Tests of the Python-backed test support (`tests/support/`): the venv really holds the pinned
//! packages, IfcOpenShell's boxes agree with what is known about two corpus files independently of
//! IfcOpenShell, the blocked mask covers exactly the cells a hand-made box covers, and the
//! buildingSMART checkers pass good input and fail broken input through the wrappers.
//!
//! Outside CI each test skips (saying so) when `../shared` or Python is missing; under `CI=true` it
//! fails instead.

mod support;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use support::{IosBboxes, IosGrid};

/// A corpus file, or `None` (skipping `test`) when `shared/` is absent.
fn corpus_file(test: &str, name: &str) -> Option<PathBuf> {
    support::require_shared(test).map(|shared| shared.join("ifc_samples").join(name))
}

/// IfcOpenShell's boxes for a corpus file, or `None` when the test must skip.
fn corpus_bboxes(test: &str, name: &str) -> Option<IosBboxes> {
    let path = corpus_file(test, name)?;
    support::require_python(test)?;
    Some(support::ios_bboxes(&path).unwrap_or_else(|e| panic!("ios_bboxes {name}: {e}")))
}

fn assert_near(what: &str, got: f64, want: f64, tolerance: f64) {
    assert!(
        (got - want).abs() <= tolerance,
        "{what}: got {got}, want {want} ± {tolerance}"
    );
}

/// `name==version` pins of a pip requirements file, names lowercased (pip ignores their case).
fn pins_in(path: &Path) -> Vec<(String, String)> {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .map(|line| line.split('#').next().unwrap_or("").trim())
        .filter(|line| !line.is_empty())
        .map(|line| {
            let (name, version) = line
                .split_once("==")
                .unwrap_or_else(|| panic!("requirement {line:?} is not pinned with =="));
            (name.trim().to_lowercase(), version.trim().to_owned())
        })
        .collect()
}

/// `name==version` pins of `tests/python/requirements.txt`.
fn pinned_requirements() -> Vec<(String, String)> {
    pins_in(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/requirements.txt"))
}

/// Our requirements must agree with our constraints (or pip fails on a fresh machine), and must
/// hold every pin the checkers in shared/tools/bimcheck/ were tested with.
#[test]
fn pins_agree_with_the_constraints_and_the_checkers() {
    let constraints =
        pins_in(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/constraints.txt"));
    let ours = pinned_requirements();
    for pin in &ours {
        assert!(
            constraints.contains(pin),
            "{pin:?} of requirements.txt is not in constraints.txt"
        );
    }
    let Some(shared) = support::require_shared("pins_agree_with_the_constraints_and_the_checkers")
    else {
        return;
    };
    for pin in pins_in(&shared.join("tools/bimcheck/requirements.txt")) {
        assert!(
            ours.contains(&pin),
            "the checkers need {pin:?}; tests/python/requirements.txt lacks it"
        );
    }
}

#[test]
fn venv_holds_every_pinned_requirement() {
    let Some(python) = support::require_python("venv_holds_every_pinned_requirement") else {
        return;
    };
    let pins = pinned_requirements();
    assert!(
        pins.iter().any(|(name, _)| name == "ifcopenshell"),
        "ifcopenshell must be pinned"
    );
    let names: Vec<&str> = pins.iter().map(|(name, _)| name.as_str()).collect();
    let script = "import sys, importlib.metadata as m\n\
                  for name in sys.argv[1:]: print(name, m.version(name))\n\
                  import ifcopenshell.geom, shapely, bcf.bcfxml, ifc4d.ifc2msp, ifctester.ids, lxml.etree";
    let output = Command::new(&python)
        .args(["-c", script])
        .args(&names)
        .output()
        .expect("the venv's python starts");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    for (name, version) in &pins {
        let line = format!("{name} {version}");
        assert!(
            stdout.lines().any(|l| l == line),
            "want {line:?} installed, venv has:\n{stdout}"
        );
    }
}

/// AC20-FZK-Haus.ifc, in metres. The corpus README gives 107 elements (ios), 13 walls, 4 slabs,
/// 7 spaces and a terrain box on IfcSite 'Gelaende'; the KIT FZK-Haus is a 12 m × 10 m house.
#[test]
fn fzk_haus_boxes_match_the_corpus_readme() {
    let Some(fzk) = corpus_bboxes(
        "fzk_haus_boxes_match_the_corpus_readme",
        "AC20-FZK-Haus.ifc",
    ) else {
        return;
    };
    assert_eq!(fzk.schema.as_deref(), Some("IFC4"));
    assert_eq!(fzk.schema_renamed_from, None);
    assert!(!fzk.timed_out);
    assert!(fzk.failed.is_empty(), "failures: {:?}", fzk.failed);
    assert_eq!(fzk.elements.len(), 107);
    assert_eq!(fzk.n_products, 107);
    let is_wall =
        |e: &support::IosElement| e.class == "IfcWall" || e.class == "IfcWallStandardCase";
    assert_eq!(fzk.elements.iter().filter(|e| is_wall(e)).count(), 13);
    assert_eq!(fzk.of_class("IfcSlab").count(), 4);
    assert_eq!(fzk.of_class("IfcSpace").count(), 7);
    assert!(fzk.seconds > 0.0 && fzk.cpu_seconds.is_some_and(|cpu| cpu > 0.0));

    let (lo, hi) = fzk.extent(is_wall).expect("walls have boxes");
    assert_near("wall footprint x", hi[0] - lo[0], 12.0, 0.05);
    assert_near("wall footprint y", hi[1] - lo[1], 10.0, 0.05);
    let site = fzk
        .of_class("IfcSite")
        .next()
        .expect("IfcSite 'Gelaende' has a body");
    for axis in 0..2 {
        assert!(
            site.min[axis] < lo[axis] && hi[axis] < site.max[axis],
            "terrain box {site:?} holds the walls"
        );
    }
}

/// SampleHouse.ifc is in millimetres. Wall #4705 ('3cUkl32yn9qRSPvBJVyWXt'), read by hand from the
/// file: placed at (1620.15, 4408.58, 0) mm with its x axis along -Y, an IfcRectangleProfileDef of
/// 5510 × 95 mm centred at x = 2755 and extruded 2335 mm. So in metres its box is x 1.62015 ± 0.0475,
/// y from 4.40858 - 5.51 to 4.40858, z from 0 to 2.335.
#[test]
fn sample_house_boxes_come_out_in_metres() {
    let test = "sample_house_boxes_come_out_in_metres";
    let Some(house) = corpus_bboxes(test, "SampleHouse.ifc") else {
        return;
    };
    let wall = house
        .element("3cUkl32yn9qRSPvBJVyWXt")
        .expect("wall #4705 has a box");
    assert_eq!(
        (wall.id, wall.class.as_str()),
        (4705, "IfcWallStandardCase")
    );
    let (x, y) = (1.620_151_506_528_16, 4.408_582_333_482_8);
    let want_min = [x - 0.0475, y - 5.51, 0.0];
    let want_max = [x + 0.0475, y, 2.335];
    for axis in 0..3 {
        assert_near("wall #4705 min", wall.min[axis], want_min[axis], 1e-6);
        assert_near("wall #4705 max", wall.max[axis], want_max[axis], 1e-6);
    }
    // Every wall in the file, counted in its text, has a box.
    let text = fs::read_to_string(corpus_file(test, "SampleHouse.ifc").expect("checked above"))
        .expect("SampleHouse.ifc is readable");
    let walls_in_text =
        text.matches("= IFCWALL(").count() + text.matches("= IFCWALLSTANDARDCASE(").count();
    let walls_boxed =
        house.of_class("IfcWall").count() + house.of_class("IfcWallStandardCase").count();
    assert_eq!(walls_boxed, walls_in_text);
    assert_eq!(house.n_products, house.elements.len() + house.failed.len());
}

/// The README: KIT-Simple-Road is schema IFC4X3_RC2 (which IfcOpenShell 0.9 refuses unless the
/// header is renamed), in mm, with 39 IfcPavement and 27 IfcKerb, all FacetedBrep.
#[test]
fn pre_release_schema_is_renamed_and_read() {
    let Some(road) = corpus_bboxes(
        "pre_release_schema_is_renamed_and_read",
        "KIT-Simple-Road-Test-Web-IFC4x3_RC2.ifc",
    ) else {
        return;
    };
    assert_eq!(road.schema_renamed_from.as_deref(), Some("IFC4X3_RC2"));
    assert_eq!(road.schema.as_deref(), Some("IFC4X3_ADD2"));
    assert!(road.failed.is_empty(), "failures: {:?}", road.failed);
    assert_eq!(road.of_class("IfcPavement").count(), 39);
    assert_eq!(road.of_class("IfcKerb").count(), 27);
}

/// The README: Sogelink's terrain (IFC4X3_ADD1) is one IfcGeographicElement 'TN' of about
/// 524 × 282 m, an IfcTriangulatedIrregularNetwork. Whether or not IfcOpenShell can mesh it, it
/// must be accounted for: a box of that size, or a failure that names it.
#[test]
fn a_product_ifcopenshell_cannot_mesh_is_reported_as_failed() {
    let Some(terrain) = corpus_bboxes(
        "a_product_ifcopenshell_cannot_mesh_is_reported_as_failed",
        "Sogelink_Terrain_IfcGeographicElement_IfcTriangulatedIrregularNetwork.ifc",
    ) else {
        return;
    };
    assert_eq!(terrain.schema_renamed_from.as_deref(), Some("IFC4X3_ADD1"));
    assert_eq!(terrain.n_products, 1);
    match (
        terrain.of_class("IfcGeographicElement").next(),
        terrain.failed.first(),
    ) {
        (Some(tn), None) => {
            assert_near(
                "terrain x extent",
                tn.max[0] - tn.min[0],
                524.0,
                524.0 * 0.05,
            );
            assert_near(
                "terrain y extent",
                tn.max[1] - tn.min[1],
                282.0,
                282.0 * 0.05,
            );
        }
        (None, Some(failure)) => {
            assert_eq!(failure.class, "IfcGeographicElement");
            assert!(
                failure.error.contains("'TN'"),
                "the error names the product: {failure:?}"
            );
        }
        other => panic!("want one box or one failure, got {other:?}"),
    }
}

/// Pure Rust: the agreement score counts matches, outliers (worst first), missing and extra ids.
#[test]
fn bbox_agreement_scores_matches_outliers_missing_and_extra() {
    let element = |global_id: &str, min: [f64; 3], max: [f64; 3]| support::IosElement {
        id: 0,
        global_id: global_id.to_owned(),
        class: "IfcWall".to_owned(),
        min,
        max,
    };
    let ios = IosBboxes {
        file: "model.ifc".to_owned(),
        schema: Some("IFC4".to_owned()),
        schema_renamed_from: None,
        seconds: 1.0,
        cpu_seconds: Some(1.0),
        n_products: 4,
        timed_out: false,
        elements: vec![
            element("exact", [0.0, 0.0, 0.0], [1.0, 1.0, 3.0]),
            element("near", [5.0, 5.0, 0.0], [6.0, 6.0, 3.0]),
            element("far", [10.0, 0.0, 0.0], [12.0, 2.0, 3.0]),
            element("farther", [20.0, 0.0, 0.0], [22.0, 2.0, 3.0]),
            element("absent", [30.0, 0.0, 0.0], [31.0, 1.0, 3.0]),
        ],
        failed: Vec::new(),
    };
    let ours = [
        ("exact", [0.0, 0.0, -5.0], [1.0, 1.0, 9.0]), // z differences do not count
        ("near", [5.04, 4.97, 0.0], [6.0, 6.02, 3.0]),
        ("far", [10.0, 0.0, 0.0], [12.2, 2.0, 3.0]),
        ("farther", [19.5, 0.0, 0.0], [22.0, 2.0, 3.0]),
        ("ours only", [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
    ];
    let agreement = support::bbox_agreement(&ios, ours, 0.05);
    assert_eq!(
        (agreement.n_compared, agreement.n_within),
        (4, 2),
        "{agreement}"
    );
    assert_eq!(agreement.missing, ["absent"]);
    assert_eq!(agreement.extra, ["ours only"]);
    let outliers: Vec<&str> = agreement
        .outliers
        .iter()
        .map(|(id, _)| id.as_str())
        .collect();
    assert_eq!(outliers, ["farther", "far"]);
    assert_near("worst deviation", agreement.outliers[0].1, 0.5, 1e-12);
    assert!(!agreement.is_complete());
    assert!(
        agreement
            .to_string()
            .starts_with("2/5 within 0.05 m, 1 missing, 1 extra; worst: farther 0.500 m")
    );
}

/// An axis-aligned box `[x0, x1] × [y0, y1]` (metres) for the synthetic model.
#[derive(Clone, Copy)]
struct Rect {
    global_id: &'static str,
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

/// The site's placement (metres): the boxes are placed relative to it, so world coordinates
/// only come out right if placements are chained.
const SITE_ORIGIN: (f64, f64) = (10.0, 20.0);

/// A minimal IFC4 model in millimetres: one IfcSite placed at [`SITE_ORIGIN`] holding one
/// IfcBuildingElementProxy per rect, each a 3 m extrusion of an IfcRectangleProfileDef.
fn synthetic_ifc(rects: &[Rect]) -> String {
    let mut data = String::from(
        "#1=IFCPROJECT('0sitefleetGridProject1',$,'grid test',$,$,$,$,(#10),#5);\n\
         #2=IFCSIUNIT(*,.LENGTHUNIT.,.MILLI.,.METRE.);\n\
         #3=IFCSIUNIT(*,.PLANEANGLEUNIT.,$,.RADIAN.);\n\
         #5=IFCUNITASSIGNMENT((#2,#3));\n\
         #6=IFCCARTESIANPOINT((0.,0.,0.));\n\
         #7=IFCAXIS2PLACEMENT3D(#6,$,$);\n\
         #8=IFCDIRECTION((0.,0.,1.));\n\
         #10=IFCGEOMETRICREPRESENTATIONCONTEXT($,'Model',3,1.E-05,#7,$);\n\
         #11=IFCGEOMETRICREPRESENTATIONSUBCONTEXT('Body','Model',*,*,*,*,#10,$,.MODEL_VIEW.,$);\n",
    );
    let mm = |m: f64| format!("{:.1}", m * 1000.0);
    data += &format!(
        "#20=IFCCARTESIANPOINT(({},{},0.));\n#21=IFCAXIS2PLACEMENT3D(#20,$,$);\n\
         #22=IFCLOCALPLACEMENT($,#21);\n\
         #23=IFCSITE('0sitefleetGridSite0001',$,'site',$,$,#22,$,$,.ELEMENT.,$,$,$,$,$);\n\
         #24=IFCRELAGGREGATES('0sitefleetGridAggr0001',$,$,$,#1,(#23));\n",
        mm(SITE_ORIGIN.0),
        mm(SITE_ORIGIN.1)
    );
    let mut proxies = Vec::new();
    for (k, r) in rects.iter().enumerate() {
        let id = 100 + 10 * k;
        let (w, h) = (r.x1 - r.x0, r.y1 - r.y0);
        data += &format!(
            "#{p}=IFCCARTESIANPOINT(({x},{y},0.));\n#{a}=IFCAXIS2PLACEMENT3D(#{p},$,$);\n\
             #{l}=IFCLOCALPLACEMENT(#22,#{a});\n#{c}=IFCCARTESIANPOINT(({cx},{cy}));\n\
             #{a2}=IFCAXIS2PLACEMENT2D(#{c},$);\n#{pr}=IFCRECTANGLEPROFILEDEF(.AREA.,$,#{a2},{w},{h});\n\
             #{s}=IFCEXTRUDEDAREASOLID(#{pr},#7,#8,3000.);\n\
             #{sr}=IFCSHAPEREPRESENTATION(#11,'Body','SweptSolid',(#{s}));\n\
             #{ps}=IFCPRODUCTDEFINITIONSHAPE($,$,(#{sr}));\n\
             #{e}=IFCBUILDINGELEMENTPROXY('{gid}',$,'box {k}',$,$,#{l},#{ps},$,$);\n",
            p = id,
            a = id + 1,
            l = id + 2,
            c = id + 3,
            a2 = id + 4,
            pr = id + 5,
            s = id + 6,
            sr = id + 7,
            ps = id + 8,
            e = id + 9,
            x = mm(r.x0 - SITE_ORIGIN.0),
            y = mm(r.y0 - SITE_ORIGIN.1),
            cx = mm(w / 2.0),
            cy = mm(h / 2.0),
            w = mm(w),
            h = mm(h),
            gid = r.global_id,
        );
        proxies.push(format!("#{}", id + 9));
    }
    data += &format!(
        "#90=IFCRELCONTAINEDINSPATIALSTRUCTURE('0sitefleetGridCont0001',$,$,$,({}),#23);\n",
        proxies.join(",")
    );
    format!(
        "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('ViewDefinition [DesignTransferView]'),'2;1');\n\
         FILE_NAME('synthetic.ifc','2026-12-14T00:00:00',(''),(''),'sitefleet tests','sitefleet tests','');\n\
         FILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n{data}ENDSEC;\nEND-ISO-10303-21;\n"
    )
}

/// The share of cell (i, j) of `grid` that `r` covers, by rectangle intersection.
fn covered_share(grid: &IosGrid, r: &Rect, i: usize, j: usize) -> f64 {
    let (cx0, cy0) = (
        grid.origin[0] + i as f64 * grid.cell_size,
        grid.origin[1] + j as f64 * grid.cell_size,
    );
    let overlap = |a0: f64, a1: f64, b0: f64, b1: f64| (a1.min(b1) - a0.max(b0)).max(0.0);
    overlap(r.x0, r.x1, cx0, cx0 + grid.cell_size) * overlap(r.y0, r.y1, cy0, cy0 + grid.cell_size)
        / (grid.cell_size * grid.cell_size)
}

#[test]
fn blocked_mask_covers_exactly_the_cells_a_box_covers() {
    let test = "blocked_mask_covers_exactly_the_cells_a_box_covers";
    if support::require_python(test).is_none() {
        return;
    }
    // A 20 m × 20 m box whose x edges fall on cell middles, so its edge columns are covered to
    // exactly one half; and a small box elsewhere that is not listed and must not count.
    let big = Rect {
        global_id: "0sitefleetGridBoxA0001",
        x0: 12.5,
        y0: 20.0,
        x1: 32.5,
        y1: 40.0,
    };
    let small = Rect {
        global_id: "0sitefleetGridBoxB0001",
        x0: 0.0,
        y0: 0.0,
        x1: 5.0,
        y1: 5.0,
    };
    let dir = tempfile::tempdir().expect("temp dir");
    let ifc = dir.path().join("synthetic.ifc");
    fs::write(&ifc, synthetic_ifc(&[big, small])).expect("write the synthetic model");

    for (share, want_blocked) in [(0.5, 5 * 4), (0.75, 3 * 4)] {
        let grid = IosGrid {
            origin: [0.0, 0.0],
            cell_size: 5.0,
            width: 10,
            height: 10,
            share,
        };
        let mask = support::ios_blocked_mask(&ifc, &grid, &[big.global_id])
            .unwrap_or_else(|e| panic!("ios_grid: {e}"));
        assert_eq!((mask.width, mask.height, mask.n_elements), (10, 10, 1));
        assert!(mask.no_geometry.is_empty());
        assert_eq!(mask.n_blocked(), want_blocked, "share {share}:\n{mask}");
        for j in 0..grid.height {
            for i in 0..grid.width {
                let want = covered_share(&grid, &big, i, j) >= share;
                assert_eq!(
                    mask.is_blocked(i, j),
                    want,
                    "cell ({i}, {j}) at share {share}:\n{mask}"
                );
            }
        }
    }

    let grid = IosGrid {
        origin: [0.0, 0.0],
        cell_size: 5.0,
        width: 10,
        height: 10,
        share: 0.5,
    };
    let both = support::ios_blocked_mask(&ifc, &grid, &[big.global_id, small.global_id])
        .unwrap_or_else(|e| panic!("ios_grid: {e}"));
    assert_eq!(both.n_blocked(), 5 * 4 + 1, "\n{both}");
    assert!(both.is_blocked(0, 0));

    let unknown = support::ios_blocked_mask(&ifc, &grid, &["3NotAProductOfTheFile0"]);
    assert!(unknown.is_err_and(|e| e.contains("not an IfcProduct")));
}

/// The checkers' own fixtures (shared/tools/bimcheck/fixtures, written by make_fixtures.py).
fn fixture(test: &str, name: &str) -> Option<PathBuf> {
    support::require_shared(test).map(|shared| shared.join("tools/bimcheck/fixtures").join(name))
}

#[test]
fn check_ifc_passes_an_unmodified_file_and_fails_a_modified_one() {
    let test = "check_ifc_passes_an_unmodified_file_and_fails_a_modified_one";
    let Some(original) = corpus_file(test, "construction-scheduling-task.ifc") else {
        return;
    };
    let same = support::check_ifc(&original, &original);
    if same.skipped {
        return;
    }
    assert!(same.passed(), "{same}");
    assert!(same.stdout.contains("0 missing, 0 changed"), "{same}");

    let (Some(modified), Some(fixture_original)) = (
        fixture(test, "bad_modified.ifc"),
        fixture(test, "original.ifc"),
    ) else {
        return;
    };
    // The instance comparison is what fails here; the EXPRESS rules would only add 20 s.
    let args = [
        modified.as_os_str(),
        "--original".as_ref(),
        fixture_original.as_os_str(),
        "--no-rules".as_ref(),
    ];
    let changed = support::bimcheck("check_ifc.py", &args);
    assert_eq!(changed.code, Some(1), "{changed}");
    assert!(
        changed
            .errors()
            .iter()
            .any(|e| e.contains("original instance")),
        "{changed}"
    );
}

/// A run that hits `--timeout` still prints valid JSON: what had arrived, marked `timed_out`.
/// ISSUE_021 takes IfcOpenShell half a minute, so a 1 s limit always cuts it short.
#[test]
fn ios_bboxes_timeout_gives_a_partial_result() {
    let test = "ios_bboxes_timeout_gives_a_partial_result";
    let (Some(ifc), Some(python)) = (
        corpus_file(test, "ISSUE_021_Mini Project.ifc"),
        support::require_python(test),
    ) else {
        return;
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/ios_bboxes.py");
    let output = Command::new(python)
        .arg(script)
        .arg(&ifc)
        .args(["--timeout", "1"])
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .expect("the venv's python starts");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let partial: IosBboxes = serde_json::from_slice(&output.stdout).expect("valid JSON");
    assert!(partial.timed_out);
    assert!(
        partial.elements.len() < 2636,
        "README: 2636 products; got all {}",
        partial.elements.len()
    );
    assert!(partial.seconds >= 1.0);
    assert_eq!(
        partial.cpu_seconds, None,
        "no CPU time for an unfinished run"
    );
}

#[test]
fn check_bcf_and_check_schedule_tell_good_from_broken() {
    let test = "check_bcf_and_check_schedule_tell_good_from_broken";
    let Some(dir) = support::require_shared(test).map(|s| s.join("tools/bimcheck/fixtures")) else {
        return;
    };
    let original = dir.join("original.ifc");
    let good = support::check_bcf(&dir.join("good_3.0.bcfzip"), &original);
    if good.skipped {
        return;
    }
    assert!(good.passed(), "{good}");
    let bad = support::check_bcf(&dir.join("bad_3.0.bcfzip"), &original);
    assert_eq!(bad.code, Some(1), "{bad}");
    assert!(!bad.errors().is_empty(), "{bad}");

    let exports = tempfile::tempdir().expect("temp dir");
    let schedule = support::check_schedule(&dir.join("good_out.ifc"), exports.path());
    assert!(schedule.passed(), "{schedule}");
    let kept = fs::read_dir(exports.path()).expect("export dir").count();
    assert!(kept > 0, "ifc4d exports were kept in --export-dir");
    let broken = support::check_schedule(&dir.join("bad_schedule.ifc"), exports.path());
    assert_eq!(broken.code, Some(1), "{broken}");
}
