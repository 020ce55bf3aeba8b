//! The IFC write-back judged by the outside world and read back (issue #6), through the public
//! API only: import → grid → a small hand-made plan → `export::ifc::write_back`, then
//! - `check_ifc.py --original` (every original instance untouched, no new validation errors with
//!   EXPRESS rules) and, for IFC4 and IFC4X3, `check_schedule.py` (tasks and times read back by
//!   `ifcopenshell.util.sequence`, exported by ifc4d);
//! - the round trip: the exported file imports to the same grid and the same logistic points, and
//!   IfcOpenShell reads our property sets with the values we wrote.
//!
//! Files: every shipped sample in `ifc_samples/`, and six corpus files of three schemas and six
//! tools (`CORPUS`). Corpus files whose schema header IfcOpenShell 0.9 refuses (IFC4X3_RC2, _RC4,
//! _ADD1) cannot be judged by the checkers and are not among them.

mod support;

use std::path::{Path, PathBuf};

use serde_json::Value;
use sitefleet::export::ifc::{
    LogisticUse, MachineRun, PlanFacts, Schedule, TargetModel, Trip, write_back,
};
use sitefleet::ifc::{EntityId, Model, PropertyValue, Schema};
use sitefleet::site::{ImportOptions, Rules, SiteGrid};

/// Corpus files written back onto: (file, schema, tool).
const CORPUS: [(&str, &str, &str); 6] = [
    ("building-architecture.ifc", "IFC4", "SketchUp 2024"),
    (
        "ISSUE_171_IfcSurfaceCurveSweptAreaSolid.ifc",
        "IFC4",
        "BlenderBIM",
    ),
    (
        "576--buildingElementProxy--wrong-geometry--augmented.ifc",
        "IFC4",
        "Revit 18.3",
    ),
    ("580--wall--wrong-geometry.ifc", "IFC2X3", "Tekla 21"),
    (
        "acad2010_objects.ifc",
        "IFC2X3",
        "AutoCAD Architecture 2010",
    ),
    (
        "construction-scheduling-task.ifc",
        "IFC4X3_ADD2",
        "hand-made buildingSMART reference",
    ),
];

/// Cell edge used on the corpus files, whose buildings are a few cells of the default 10 m.
const CORPUS_CELL: f64 = 2.0;

/// Cell size written to `SiteFleet_Plan` and read back.
const PLANNED_CELL: f64 = 10.0;
/// Sum of costs written to `SiteFleet_Plan` (an arbitrary but recognisable value).
const SUM_OF_COSTS: f64 = 1234.5;

fn grid_of(model: &Model, cell_size: Option<f64>) -> Result<SiteGrid, String> {
    let options = ImportOptions {
        cell_size,
        ..ImportOptions::default()
    };
    SiteGrid::build(model.products(), &Rules::builtin(), &options).map_err(|e| e.to_string())
}

/// What the write-back needs, found through the public model API.
fn target(model: &Model) -> TargetModel<'_> {
    let project = *model
        .entities_of_type("IfcProject")
        .first()
        .expect("every corpus file and sample has an IfcProject");
    TargetModel {
        bytes: model.bytes(),
        schema: model.schema(),
        max_id: model.max_entity_id(),
        metres_per_unit: model.length_unit().metres_per_unit,
        project,
        owner_history: model.entity(project).and_then(|e| e.ref_at(1)),
        site: model
            .products()
            .iter()
            .find(|p| p.is_a("IfcSite"))
            .map(|p| p.id),
    }
}

/// The elements the plan serves: the grid's logistic points when there are any (the samples), else
/// the first two products with a footprint (the corpus has no logistics).
fn served(model: &Model, grid: Option<&SiteGrid>) -> Vec<EntityId> {
    let by_global_id = |g: &str| model.products().iter().find(|p| p.global_id == g);
    let points: Vec<EntityId> = grid
        .map_or(&[][..], |g| g.points.as_slice())
        .iter()
        .filter_map(|p| by_global_id(&p.global_id).map(|p| p.id))
        .collect();
    if !points.is_empty() {
        return points;
    }
    model
        .products()
        .iter()
        .filter(|p| !p.shape.footprint.0.is_empty() && !p.is_a("IfcSite"))
        .take(2)
        .map(|p| p.id)
        .collect()
}

/// Two machines, two trips each, between the served elements.
fn tiny_plan(serves: &[EntityId]) -> Schedule {
    let trip = |k: usize, start_s: f64, finish_s: f64| Trip {
        from: format!("point {k}"),
        to: format!("point {}", k + 1),
        start_s,
        finish_s,
        serves: vec![serves[k % serves.len()], serves[(k + 1) % serves.len()]],
    };
    let machine = |id: &str, kind: &str, offset: f64| MachineRun {
        id: id.into(),
        kind: kind.into(),
        trips: vec![
            trip(0, offset, offset + 36.0),
            trip(1, offset + 72.0, offset + 150.0),
        ],
    };
    Schedule {
        name: "sitefleet machine plan".into(),
        project_start: time::macros::datetime!(2027-03-01 07:00),
        facts: PlanFacts {
            cell_size_m: PLANNED_CELL,
            machines_planned: 2,
            machines_held_back: 0,
            sum_of_costs: SUM_OF_COSTS,
            makespan_steps: 15,
            solver: "CBS (optimal)".into(),
            optimal: true,
            planning_seconds: 0.25,
        },
        machines: vec![
            machine("EX-01", "excavator", 0.0),
            machine("TR-02", "truck", 18.0),
        ],
        logistics: serves
            .iter()
            .enumerate()
            .map(|(k, &element)| LogisticUse {
                element,
                visits: 2 + k as u32,
                waiting_s: 3.6 * k as f64,
                peak_queue: 1,
            })
            .collect(),
    }
}

/// The checker's `ERROR` lines that concern what we appended: not those on an original instance
/// (`#N` with N ≤ `max_id`, which check_ifc.py has just verified to be byte-for-byte unchanged)
/// and not those the original file already gets (`before`).
///
/// Why the first filter: check_ifc.py reports an original's EXPRESS-rule violation as new when
/// IfcOpenShell's message holds an object address (`<indeterminate_type object at 0x…>`), which
/// differs between its two validation runs. Its cost: an inverse-attribute error that our
/// appended relations would cause on an original instance would pass unseen.
fn new_errors<'a>(
    outcome: &'a support::CheckOutcome,
    max_id: u32,
    before: &[&str],
) -> Vec<&'a str> {
    let on_original = |line: &str| {
        // check_ifc.py: `… | #N=IfcClass(…)`; check_schedule.py: `ERROR #N IfcTask …`.
        let instance = line
            .rsplit_once(" | #")
            .map(|(_, rest)| rest)
            .or_else(|| line.strip_prefix("ERROR #"));
        instance
            .and_then(|rest| {
                let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
                digits.parse::<u32>().ok()
            })
            .is_some_and(|id| id <= max_id)
    };
    outcome
        .errors()
        .into_iter()
        .filter(|line| !on_original(line) && !before.contains(line))
        .collect()
}

/// One file through write-back, checkers and round trip; `Err` lists what failed.
fn check_file(original: &Path, cell_size: Option<f64>, work: &Path) -> Result<(), String> {
    let name = original.file_name().unwrap_or_default().to_string_lossy();
    let model = Model::open(original).map_err(|e| format!("{name}: {e}"))?;
    let grid = grid_of(&model, cell_size);
    // A corpus file may be too small for a grid with a free cell; the plan then serves products.
    let serves = served(&model, grid.as_ref().ok());
    if serves.is_empty() {
        return Err(format!("{name}: no product to serve"));
    }
    let target = target(&model);
    let plan = tiny_plan(&serves);
    let out = work.join(format!("{name}.sitefleet.ifc"));
    write_back(&out, &target, &plan).map_err(|e| format!("{name}: {e}"))?;
    let mut problems = Vec::new();

    let checked = support::check_ifc(&out, original);
    if checked.skipped {
        return Ok(());
    }
    let untouched = checked.stdout.contains(" 0 missing, 0 changed;");
    let ours = new_errors(&checked, target.max_id, &[]);
    if !untouched || !ours.is_empty() || checked.code == Some(2) {
        problems.push(format!("check_ifc.py: {ours:?}\n{checked}"));
    }
    if model.schema() != Schema::Ifc2x3 {
        let schedule = support::check_schedule(&out, &work.join(format!("{name}-4d")));
        if !schedule.passed() {
            // The corpus's 4D reference file has tasks of its own; judge only what we added.
            let before = support::check_schedule(original, &work.join(format!("{name}-4d-orig")));
            let ours = new_errors(&schedule, target.max_id, &before.errors());
            if !ours.is_empty() || schedule.code == Some(2) {
                problems.push(format!("check_schedule.py: {ours:?}\n{schedule}"));
            }
        }
    }

    // Round trip through our own importer: same grid, same logistic points, same mapping.
    let again = Model::open(&out).map_err(|e| format!("{name}: re-import: {e}"))?;
    let regrid = grid_of(&again, cell_size);
    match (&grid, &regrid) {
        (Ok(a), Ok(b)) => {
            let same = a.width == b.width
                && a.height == b.height
                && a.origin == b.origin
                && a.cell_size == b.cell_size
                && a.layers == b.layers
                && a.points == b.points
                && a.mapping == b.mapping;
            if !same {
                problems.push("re-import gives another grid or other logistic points".into());
            }
        }
        (Err(a), Err(b)) if a == b => {}
        (a, b) => problems.push(format!(
            "grid before {:?}, after {:?}",
            a.as_ref().err(),
            b.as_ref().err()
        )),
    }

    // Our own reader and IfcOpenShell both read the psets we wrote.
    let plan_holder = target.site.unwrap_or(target.project);
    let global_id = |id: EntityId| {
        again
            .entity(id)
            .and_then(|e| e.text(0).map(str::to_owned))
            .unwrap_or_default()
    };
    if let Some(site) = target.site.and_then(|id| again.product(id)) {
        let ours = site.property_sets.get("SiteFleet_Plan");
        let cell = ours.and_then(|p| p.get("CellSize"));
        let near = matches!(cell, Some(PropertyValue::Real(m)) if (m - PLANNED_CELL).abs() < 1e-9);
        if !near {
            problems.push(format!("our reader: SiteFleet_Plan.CellSize = {cell:?}"));
        }
    }
    let mut ids = vec![global_id(plan_holder)];
    ids.extend(plan.logistics.iter().map(|u| global_id(u.element)));
    let id_refs: Vec<&str> = ids.iter().map(String::as_str).collect();
    let ios = support::ios_psets(&out, &id_refs).map_err(|e| format!("{name}: {e}"))?;
    let pset = |gid: &str, pset: &str, prop: &str| ios[gid][pset][prop].clone();
    let unit = target.metres_per_unit;
    let expect = |what: String, got: Value, want: Value, problems: &mut Vec<String>| {
        let same = match (got.as_f64(), want.as_f64()) {
            (Some(g), Some(w)) => (g - w).abs() <= 1e-9 * w.abs().max(1.0),
            _ => got == want,
        };
        if !same {
            problems.push(format!(
                "IfcOpenShell reads {what} = {got}, we wrote {want}"
            ));
        }
    };
    let holder = ids[0].as_str();
    let facts = &plan.facts;
    for (prop, want) in [
        ("CellSize", Value::from(facts.cell_size_m / unit)),
        ("MachinesPlanned", Value::from(facts.machines_planned)),
        ("SumOfCosts", Value::from(facts.sum_of_costs)),
        ("MakespanSteps", Value::from(facts.makespan_steps)),
        ("Solver", Value::from(facts.solver.clone())),
        ("Optimal", Value::from(facts.optimal)),
        ("PlanningTime", Value::from(facts.planning_seconds)),
    ] {
        let got = pset(holder, "SiteFleet_Plan", prop);
        expect(format!("SiteFleet_Plan.{prop}"), got, want, &mut problems);
    }
    for (usage, gid) in plan.logistics.iter().zip(&ids[1..]) {
        for (prop, want) in [
            ("Visits", Value::from(usage.visits)),
            ("WaitingTime", Value::from(usage.waiting_s)),
            ("PeakQueue", Value::from(usage.peak_queue)),
        ] {
            let got = pset(gid, "SiteFleet_Logistics", prop);
            expect(
                format!("{gid} SiteFleet_Logistics.{prop}"),
                got,
                want,
                &mut problems,
            );
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!("{name}:\n  {}", problems.join("\n  ")))
    }
}

/// Runs `check_file` over `files` on two workers (the checkers are the slow side) and fails with
/// every file's problems at once.
fn check_all(files: Vec<(PathBuf, Option<f64>)>) {
    let work = tempfile::tempdir().expect("a temp dir");
    let queue = std::sync::Mutex::new(files.into_iter());
    let failures = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| {
                loop {
                    let next = queue.lock().expect("no worker panicked holding it").next();
                    let Some((path, cell)) = next else { break };
                    if let Err(why) = check_file(&path, cell, work.path()) {
                        failures
                            .lock()
                            .expect("no worker panicked holding it")
                            .push(why);
                    }
                }
            });
        }
    });
    let failures = failures.into_inner().expect("all workers finished");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn write_back_onto_the_samples_passes_the_checkers_and_round_trips() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("ifc_samples");
    let mut files: Vec<(PathBuf, Option<f64>)> = std::fs::read_dir(&dir)
        .expect("ifc_samples/ is readable")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "ifc"))
        .map(|p| (p, None))
        .collect();
    files.sort_by(|a, b| a.0.cmp(&b.0));
    assert!(
        files.len() >= 5,
        "expected the five samples, found {files:?}"
    );
    check_all(files);
}

#[test]
fn write_back_onto_corpus_files_passes_the_checkers_and_round_trips() {
    let Some(shared) = support::require_shared("write_back_onto_corpus_files") else {
        return;
    };
    let files = CORPUS
        .iter()
        .map(|(name, _, _)| (shared.join("ifc_samples").join(name), Some(CORPUS_CELL)))
        .collect();
    check_all(files);
}
