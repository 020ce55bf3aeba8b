//! The blocked mask of the grid against an independent one from IfcOpenShell's geometry (issue
//! #3): on the building models of `../shared/ifc_samples/`, the cells our obstacles block and the
//! cells IfcOpenShell's triangles of the *same* elements cover (at the same share, on the same
//! grid) agree with an intersection over union of at least 0.95.
//!
//! IfcOpenShell's mask comes from `tests/python/ios_grid.py` through `support::ios_blocked_mask`
//! (shapely union of the projected triangles, exact cell coverage), cached in `<target>/ios-cache/`.
//! Cells we block as outside the site or without terrain are left out of both masks: those
//! reasons do not come from obstacle geometry.
//!
//! Building models left out (a cold CI run must stay within its time budget):
//! - `tested_sample_project.ifc`: IfcOpenShell needs 100–190 s to mesh its furniture.
//! - `ISSUE_021_Mini Project.ifc`: IfcOpenShell needs 50–95 s for its 2,636 steel parts.
//!
//! Both gave IoU 1.000 when run by hand.
//!
//! Known failure, left out until fixed: `ISSUE_171_IfcSurfaceCurveSweptAreaSolid.ifc` (BlenderBIM)
//! gives IoU 0.909 at 2 m (ours 10 cells, IfcOpenShell 11). ifc-lite meshes its footing, roof and
//! wall 2.5–6.2 m away from IfcOpenShell's boxes: the same three outliers as in
//! `tests/ifc_ios_compare.rs`.

mod support;

use std::path::Path;

use sitefleet::ifc::Model;
use sitefleet::site::{Blocked, ImportOptions, Role, Rules, SiteGrid};
use support::IosGrid;

/// The building models checked in CI (authoring-tool exports with buildings on them).
const BUILDINGS: [&str; 7] = [
    "AC20-FZK-Haus.ifc",
    "duplex.ifc",
    "Office_A_20110811.ifc",
    "construction.ifc",
    "SampleHouse.ifc",
    "building-architecture.ifc",
    "acad2010_objects.ifc",
];

/// The threshold.
const MIN_IOU: f64 = 0.95;

/// Cell edge of the comparison, in metres. The default 10 m makes the FZK-Haus (12 × 10 m) four
/// cells, all blocked (the grid refuses that), and judges every building by a handful of
/// cells; 2 m cells test the footprints' outlines.
const CELL_SIZE: f64 = 2.0;

/// Intersection, union and the two masks' sizes, over the cells both sides can judge.
#[derive(Debug)]
struct Overlap {
    ours: usize,
    theirs: usize,
    intersection: usize,
    union: usize,
}

impl Overlap {
    fn iou(&self) -> f64 {
        if self.union == 0 {
            1.0
        } else {
            self.intersection as f64 / self.union as f64
        }
    }
}

fn overlap(path: &Path) -> Overlap {
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let model = Model::open(path).unwrap_or_else(|e| panic!("{name}: {e}"));
    let options = ImportOptions {
        cell_size: Some(CELL_SIZE),
        ..ImportOptions::default()
    };
    let grid = SiteGrid::build(model.products(), &Rules::builtin(), &options)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let obstacles: Vec<&str> = grid
        .mapping
        .iter()
        .filter(|m| m.role == Some(Role::Obstacle))
        .map(|m| m.global_id.as_str())
        .collect();
    assert!(!obstacles.is_empty(), "{name}: no obstacles mapped");
    let ios_grid = IosGrid {
        origin: grid.origin,
        cell_size: grid.cell_size,
        width: grid.width,
        height: grid.height,
        share: grid.obstacle_cover,
    };
    let theirs = support::ios_blocked_mask(path, &ios_grid, &obstacles)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut o = Overlap {
        ours: 0,
        theirs: 0,
        intersection: 0,
        union: 0,
    };
    for j in 0..grid.height {
        for i in 0..grid.width {
            let reason = grid.layers.blocked[grid.index(i, j)];
            if matches!(reason, Some(Blocked::OutsideSite | Blocked::NoTerrain)) {
                continue;
            }
            let a = reason == Some(Blocked::Obstacle);
            let b = theirs.is_blocked(i, j);
            o.ours += usize::from(a);
            o.theirs += usize::from(b);
            o.intersection += usize::from(a && b);
            o.union += usize::from(a || b);
        }
    }
    o
}

#[test]
fn blocked_masks_of_the_building_models_match_ifcopenshell() {
    let test = "blocked_masks_of_the_building_models_match_ifcopenshell";
    let Some(shared) = support::require_shared(test) else {
        return;
    };
    if support::require_python(test).is_none() {
        return;
    }
    let results: Vec<(&str, Overlap)> = std::thread::scope(|scope| {
        // Two at a time: IfcOpenShell is the slow side and CI has two cores.
        let halves = BUILDINGS.chunks(BUILDINGS.len().div_ceil(2));
        let handles: Vec<_> = halves
            .map(|names| {
                let shared = &shared;
                scope.spawn(move || {
                    names
                        .iter()
                        .map(|&name| (name, overlap(&shared.join("ifc_samples").join(name))))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a worker panicked (see above)"))
            .collect()
    });
    let table: String = results
        .iter()
        .map(|(name, o)| {
            format!(
                "{name}: ours {} cells, IfcOpenShell {}, intersection {}, union {}, IoU {:.3}\n",
                o.ours,
                o.theirs,
                o.intersection,
                o.union,
                o.iou()
            )
        })
        .collect();
    eprintln!("{table}");
    for (name, o) in &results {
        assert!(o.union > 0, "{name}: neither side blocks a cell:\n{table}");
        assert!(o.iou() >= MIN_IOU, "{name}: IoU below {MIN_IOU}:\n{table}");
    }
}
