//! Issue 5, "Advice": on the paper-like samples the top suggestion measurably improves a
//! deterministic measure, and re-planning with the change applied reproduces its numbers;
//! advice is deterministic; the CLI writes advice.json and conflicts.json; the run's BCF carries
//! one valid topic per suggestion.

mod support;

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use sitefleet::advise::{Advice, Settings, Suggestion, advise_fleet, advise_site};
use sitefleet::ifc::Model;
use sitefleet::plan::{self, Agent, Cell, Grid, Instance};
use sitefleet::site::{Fleet, ImportOptions, Rules, SiteGrid, Trip};

fn samples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("ifc_samples")
}

/// The grid, fleet and trips of sample `model` with fleet file `fleet`.
fn site(model: &str, fleet: &str) -> (SiteGrid, Fleet, Vec<Trip>) {
    let model = Model::open(&samples().join(model)).unwrap();
    let grid = SiteGrid::build(
        model.products(),
        &Rules::builtin(),
        &ImportOptions::default(),
    )
    .unwrap();
    let fleet = Fleet::load(&samples().join(fleet)).unwrap();
    let trips = fleet.resolve(&grid).unwrap();
    (grid, fleet, trips)
}

/// The instance a suggestion describes: the layout change applied (fleet re-resolved), or the
/// machine taken out.
fn changed_instance(grid: &SiteGrid, fleet: &Fleet, trips: &[Trip], s: &Suggestion) -> Instance {
    match (&s.change, s.remove_machine) {
        (Some(change), _) => {
            let changed = change.apply(grid);
            let trips = fleet.resolve(&changed).unwrap();
            plan::site_instance(&changed, fleet, &trips).unwrap()
        }
        (None, Some(k)) => without(&plan::site_instance(grid, fleet, trips).unwrap(), k),
        (None, None) => panic!("suggestion {} changes nothing", s.id),
    }
}

fn without(instance: &Instance, k: usize) -> Instance {
    let agents: Vec<Agent> = instance
        .agents()
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != k)
        .map(|(_, a)| a.clone())
        .collect();
    Instance::new(instance.grid().clone(), agents).unwrap()
}

/// Re-plans the suggestion's instance with the advice's own options and checks that the
/// numbers are the ones reported and that they beat the baseline.
fn check_reproduced(instance: &Instance, advice: &Advice, s: &Suggestion) {
    let plan = plan::solve(instance, &advice.options).unwrap();
    plan::validate(instance, &plan.paths).unwrap();
    assert_eq!(
        plan.stats.nodes_expanded, s.after.nodes_expanded,
        "{}",
        s.id
    );
    assert_eq!(
        Some(plan.stats.low_level_expansions),
        s.after.low_level_expansions,
        "{}",
        s.id
    );
    assert_eq!(Some(plan.soc), s.after.soc, "{}", s.id);
    let b = &s.before;
    let better_nodes = plan.stats.nodes_expanded < b.nodes_expanded;
    let better_low_level = b
        .low_level_expansions
        .is_some_and(|x| plan.stats.low_level_expansions < x);
    let better_cost = b.solved && plan.soc < s.kept_cost_before;
    assert!(
        better_nodes || better_low_level || better_cost,
        "{}: no measure improved: {:?} → {:?}",
        s.id,
        b,
        s.after
    );
    assert!(s.gain.score >= Settings::default().min_gain, "{}", s.id);
}

/// A suggestion's deterministic content (everything but wall times).
fn key(s: &Suggestion) -> String {
    format!(
        "{} {:?} {:?} {} {:?} {:?} {:.12} {:?}",
        s.id,
        s.cells,
        s.change,
        s.after.nodes_expanded,
        s.after.low_level_expansions,
        s.after.soc,
        s.gain.score,
        s.elements
    )
}

const PAPER_LIKE: &[(&str, &str)] = &[
    ("open_site.ifc", "open_site.fleet.toml"),
    ("open_site.ifc", "open_site_50.fleet.toml"),
    (
        "open_site_ifc2x3_feet.ifc",
        "open_site_ifc2x3_feet.fleet.toml",
    ),
    ("corridor_site.ifc", "corridor_site.fleet.toml"),
    ("bridge_site.ifc", "bridge_site.fleet.toml"),
    ("pit_mine.ifc", "pit_mine.fleet.toml"),
];

#[test]
fn the_top_suggestion_on_each_paper_like_sample_is_reproduced_by_replanning() {
    let mut layout_changes = 0;
    for &(model, fleet_file) in PAPER_LIKE {
        let (grid, fleet, trips) = site(model, fleet_file);
        let advice = advise_site(&grid, &fleet, &trips, &Settings::default()).unwrap();
        assert!(
            !advice.suggestions.is_empty(),
            "{model} + {fleet_file}: no suggestion; tried {:?}",
            advice.tried
        );
        let scores: Vec<f64> = advice.suggestions.iter().map(|s| s.gain.score).collect();
        assert!(scores.windows(2).all(|w| w[0] >= w[1]), "{scores:?}");
        let top = &advice.suggestions[0];
        check_reproduced(&changed_instance(&grid, &fleet, &trips, top), &advice, top);
        layout_changes += advice
            .suggestions
            .iter()
            .filter(|s| s.change.is_some())
            .count();
        for s in &advice.suggestions {
            assert!(!s.cells.is_empty() && !s.sentence.is_empty(), "{}", s.id);
            assert!(
                s.elements.iter().all(|e| e.global_id.len() == 22),
                "{}: {:?}",
                s.id,
                s.elements
            );
            if s.change.is_some() {
                assert!(!s.elements.is_empty(), "{}: no nearby IFC element", s.id);
            }
        }
        let heat: u64 = advice.conflicts.hotspots().iter().map(|h| h.1).sum();
        assert_eq!(
            heat,
            advice.conflicts.initial.total() + advice.conflicts.resolving.total()
        );
    }
    assert!(layout_changes > 0, "only machine removals were suggested");
}

#[test]
fn advice_is_deterministic() {
    for &(model, fleet_file) in &[PAPER_LIKE[3], PAPER_LIKE[0]] {
        let (grid, fleet, trips) = site(model, fleet_file);
        let once = advise_site(&grid, &fleet, &trips, &Settings::default()).unwrap();
        let twice = advise_site(&grid, &fleet, &trips, &Settings::default()).unwrap();
        let keys = |a: &Advice| a.suggestions.iter().map(key).collect::<Vec<_>>();
        assert_eq!(keys(&once), keys(&twice), "{model}");
        assert_eq!(once.conflicts, twice.conflicts, "{model}");
        assert_eq!(once.tried.len(), twice.tried.len(), "{model}");
    }
}

#[test]
fn the_papers_map_2_gets_a_machine_removal_that_reproduces() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/paper/map2-50-agents.json");
    let Ok(text) = std::fs::read_to_string(&file) else {
        assert!(!support::in_ci(), "{} is missing", file.display());
        eprintln!("skipping: {} not found", file.display());
        return;
    };
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let width = json["grid"]["width"].as_u64().unwrap() as u32;
    let height = json["grid"]["height"].as_u64().unwrap() as u32;
    let cell = |v: &serde_json::Value| {
        Cell::new(v[0].as_u64().unwrap() as u32, v[1].as_u64().unwrap() as u32)
    };
    let agents: Vec<Agent> = json["agents"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            Agent::new(
                a["name"].as_str().unwrap(),
                cell(&a["start"]),
                cell(&a["goal"]),
            )
        })
        .collect();
    // The paper's weights are unknown: a uniform grid.
    let grid = Grid::new(width, height, vec![Some(1); (width * height) as usize]).unwrap();
    let instance = Instance::new(grid, agents).unwrap();
    let advice = advise_fleet(&instance, &Settings::default()).unwrap();
    assert!(advice.conflicts.initial.total() > 0);
    let Some(top) = advice.suggestions.first() else {
        panic!("no machine removal helps; tried {:?}", advice.tried);
    };
    let k = top.remove_machine.unwrap();
    check_reproduced(&without(&instance, k), &advice, top);
    let per = advice.conflicts.per_machine();
    assert!(per[k] > 0, "the removed machine had no conflicts");
}

#[test]
fn the_cli_writes_advice_and_conflicts() {
    let dir = tempfile::tempdir().unwrap();
    Command::cargo_bin("sitefleet")
        .unwrap()
        .args(["advise"])
        .arg(samples().join("corridor_site.ifc"))
        .arg("--out")
        .arg(dir.path())
        .assert()
        .success()
        .stdout(predicates::str::contains("1. ["));
    let read = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(name)).unwrap()).unwrap()
    };
    let advice = read("advice.json");
    assert_eq!(advice["version"], 1);
    let suggestions = advice["suggestions"].as_array().unwrap();
    assert!(!suggestions.is_empty());
    assert!(
        suggestions[0]["sentence"]
            .as_str()
            .unwrap()
            .contains("CT nodes")
    );
    let conflicts = read("conflicts.json");
    assert_eq!(
        (conflicts["width"].as_u64(), conflicts["height"].as_u64()),
        (Some(17), Some(12))
    );
    let total = |phase: &serde_json::Value| {
        ["vertex", "edge", "target"]
            .iter()
            .map(|k| phase[k].as_u64().unwrap())
            .sum::<u64>()
    };
    let by_cell: u64 = conflicts["initial"]["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(total)
        .sum();
    assert_eq!(by_cell, total(&conflicts["initial"]));
    assert!(by_cell > 0);

    // A directory with several models is refused, naming them.
    Command::cargo_bin("sitefleet")
        .unwrap()
        .arg("advise")
        .arg(samples())
        .assert()
        .code(2)
        .stderr(predicates::str::contains("pass one of them"));
}

#[test]
fn the_runs_bcf_has_one_valid_topic_per_suggestion() {
    let dir = tempfile::tempdir().unwrap();
    Command::cargo_bin("sitefleet")
        .unwrap()
        .args(["run", "--sample", "corridor_site", "--out"])
        .arg(dir.path())
        .assert()
        .success();
    let bcf = dir.path().join("suggestions.bcfzip");
    let archive = zip::ZipArchive::new(std::fs::File::open(&bcf).unwrap()).unwrap();
    let topics = archive
        .file_names()
        .filter(|n| n.as_ref().is_ok_and(|n| n.ends_with("/markup.bcf")))
        .count();
    let (grid, fleet, trips) = site("corridor_site.ifc", "corridor_site.fleet.toml");
    let advice = advise_site(&grid, &fleet, &trips, &Settings::default()).unwrap();
    assert_eq!(topics, 1 + advice.suggestions.len());
    // The report links each suggestion to its BCF topic: the GUIDs it names are the archive's
    // suggestion topic folders (the summary topic is not a suggestion).
    let folders: std::collections::BTreeSet<String> = archive
        .file_names()
        .filter_map(|n| n.ok()?.strip_suffix("/markup.bcf").map(str::to_string))
        .collect();
    let html = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    let linked: std::collections::BTreeSet<String> = html
        .split("\"bcf_topic_guid\":\"")
        .skip(1)
        .map(|rest| rest.split('"').next().unwrap().to_string())
        .collect();
    assert_eq!(linked.len(), advice.suggestions.len(), "{linked:?}");
    assert!(linked.is_subset(&folders), "{linked:?} not in {folders:?}");
    let outcome = support::check_bcf(&bcf, &samples().join("corridor_site.ifc"));
    if outcome.skipped {
        return;
    }
    assert!(outcome.passed(), "{outcome}");
}

#[test]
fn only_movable_facilities_are_opened_and_changes_touch_only_their_cells() {
    use sitefleet::advise::{Change, candidates};
    let (grid, _, _) = site("open_site.ifc", "open_site.fleet.toml");
    // A free cell beside one of the cells the product blocks.
    let free_beside = |cells: &[[u32; 2]]| -> Option<[u32; 2]> {
        cells
            .iter()
            .filter(|&&[x, y]| !grid.is_free(grid.index(x as usize, y as usize)))
            .flat_map(|&[x, y]| {
                [
                    [x + 1, y],
                    [x, y + 1],
                    [x.wrapping_sub(1), y],
                    [x, y.wrapping_sub(1)],
                ]
            })
            .find(|&[x, y]| {
                (x as usize) < grid.width
                    && (y as usize) < grid.height
                    && grid.is_free(grid.index(x as usize, y as usize))
            })
    };
    // The first product mapped by `rule` that blocks a cell with a free cell beside it.
    let blocking = |rule: &str| -> (String, Vec<[u32; 2]>, [u32; 2]) {
        grid.mapping
            .iter()
            .filter(|m| m.rule.as_deref() == Some(rule))
            .find_map(|m| Some((m.global_id.clone(), m.cells.clone(), free_beside(&m.cells)?)))
            .unwrap_or_else(|| panic!("no {rule} product blocks a cell beside a free one"))
    };
    let costs = grid.step_costs(grid.cost_scale);

    let (facility, facility_cells, hot) = blocking("facility-named");
    let found = candidates(&grid, &[hot], 7, 4);
    let opened = found
        .iter()
        .find_map(|c| match &c.change {
            Change::OpenObstacle { edits, products } => Some((edits, products, c)),
            _ => None,
        })
        .unwrap_or_else(|| {
            let blockers: Vec<_> = grid
                .mapping
                .iter()
                .filter(|m| m.cells.iter().any(|c| facility_cells.contains(c)))
                .map(|m| (&m.name, &m.rule, &m.role))
                .collect();
            panic!("facility beside {hot:?} not proposed: {found:?}; products there {blockers:?}")
        });
    assert!(opened.1.contains(&facility), "{:?}", opened.1);
    assert!(opened.2.why.contains("facility-named"), "{}", opened.2.why);
    let changed = opened.2.change.apply(&grid);
    let after = changed.step_costs(changed.cost_scale);
    for (idx, (b, a)) in costs.iter().zip(&after).enumerate() {
        let cell = [(idx % grid.width) as u32, (idx / grid.width) as u32];
        if opened.0.iter().any(|e| e.cell == cell) {
            assert!(b.is_none() && a.is_some(), "{cell:?} was not opened");
        } else {
            assert_eq!(b, a, "{cell:?} changed");
        }
    }
    for c in &found {
        if let Change::ImproveGround { edits } = &c.change {
            let improved = c.change.apply(&grid).step_costs(grid.cost_scale);
            for e in edits {
                let i = grid.index(e.cell[0] as usize, e.cell[1] as usize);
                assert!(improved[i] < costs[i], "{:?} not cheaper", e.cell);
            }
        }
    }

    let (pit, pit_cells, hot) = blocking("pit-named");
    for c in candidates(&grid, &[hot], 7, 4) {
        if let Change::OpenObstacle { edits, products } = &c.change {
            assert!(!products.contains(&pit), "the pit was proposed for opening");
            assert!(edits.iter().all(|e| !pit_cells.contains(&e.cell)));
        }
    }
}
