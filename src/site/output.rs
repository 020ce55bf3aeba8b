//! The import's files: `grid.json`, `grid.map` (MovingAI), `mapping.csv` and `grid.png`.
//!
//! `docs/formats.md` documents `grid.json` (version 1). Matrices are arrays of rows, row 0 at
//! the lowest y, so `layers.roughness[j][i]` is cell `(i, j)`. `grid.map` is written top row
//! first (highest y), as MovingAI readers expect. Every file is written atomically (a temp
//! file in the same directory, then a rename).

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::danger::DangerObject;
use super::error::SiteError;
use super::grid::{MappingRecord, SiteGrid};
use super::layers::Blocked;
use super::logistics::LogisticPoint;
use super::picture;
use super::rules::Weights;

/// The `version` of the `grid.json` format this code writes.
pub const GRID_JSON_VERSION: u32 = 1;

#[derive(Serialize)]
struct GridJson<'a> {
    format: &'static str,
    version: u32,
    rules: String,
    width: usize,
    height: usize,
    cell_size: f64,
    origin: [f64; 2],
    axes: Axes,
    true_north_deg: Option<f64>,
    reference_elevation: f64,
    obstacle_cover: f64,
    weights: Weights,
    cost_scale: u32,
    layers: LayersJson,
    step_costs: Vec<Vec<Option<u32>>>,
    logistic_points: &'a [LogisticPoint],
    danger_objects: &'a [DangerObject],
    mapping: &'a [MappingRecord],
    warnings: &'a [String],
}

#[derive(Serialize)]
struct Axes {
    x: [f64; 2],
    y: [f64; 2],
    row_order: &'static str,
}

#[derive(Serialize)]
struct LayersJson {
    roughness: Vec<Vec<f64>>,
    slope: Vec<Vec<f64>>,
    gradient_pct: Vec<Vec<Option<f64>>>,
    elevation: Vec<Vec<Option<f64>>>,
    safety: Vec<Vec<f64>>,
    danger: Vec<Vec<f64>>,
    blocked: Vec<Vec<bool>>,
    blocked_reason: Vec<Vec<Option<Blocked>>>,
}

fn rows<T: Clone>(v: &[T], width: usize) -> Vec<Vec<T>> {
    v.chunks(width).map(<[T]>::to_vec).collect()
}

/// Rounds to 4 decimals so the JSON stays readable and byte-stable across platforms.
fn r4(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}

/// `grid.json` as a string. `rules` names the rules file used.
pub fn grid_json(grid: &SiteGrid, rules: &Path) -> String {
    let w = grid.width;
    let l = &grid.layers;
    let doc = GridJson {
        format: "sitefleet-grid",
        version: GRID_JSON_VERSION,
        rules: rules.display().to_string(),
        width: w,
        height: grid.height,
        cell_size: grid.cell_size,
        origin: grid.origin,
        axes: Axes {
            x: [1.0, 0.0],
            y: [0.0, 1.0],
            row_order: "row 0 is the lowest y; matrices are [row][column]",
        },
        true_north_deg: grid.true_north_deg,
        reference_elevation: grid.reference_elevation,
        obstacle_cover: grid.obstacle_cover,
        weights: grid.weights,
        cost_scale: grid.cost_scale,
        layers: LayersJson {
            roughness: rows(&l.roughness, w),
            slope: rows(&l.slope, w),
            gradient_pct: rows(&l.gradient.iter().map(|g| g.map(r4)).collect::<Vec<_>>(), w),
            elevation: rows(
                &l.elevation.iter().map(|z| z.map(r4)).collect::<Vec<_>>(),
                w,
            ),
            safety: rows(&l.safety, w),
            danger: rows(&l.danger.iter().map(|&d| r4(d)).collect::<Vec<_>>(), w),
            blocked: rows(
                &l.blocked.iter().map(Option::is_some).collect::<Vec<_>>(),
                w,
            ),
            blocked_reason: rows(&l.blocked, w),
        },
        step_costs: rows(&grid.step_costs(grid.cost_scale), w),
        logistic_points: &grid.points,
        danger_objects: &grid.danger_objects,
        mapping: &grid.mapping,
        warnings: &grid.warnings,
    };
    // Serialising plain data with string keys cannot fail.
    serde_json::to_string_pretty(&doc).expect("grid.json holds only serialisable plain data")
}

/// The blocked mask as a MovingAI `.map` (`.` free, `@` blocked), top row = highest y.
pub fn movingai_map(grid: &SiteGrid) -> String {
    let mut s = format!(
        "type octile\nheight {}\nwidth {}\nmap\n",
        grid.height, grid.width
    );
    for j in (0..grid.height).rev() {
        for i in 0..grid.width {
            s.push(if grid.is_free(grid.index(i, j)) {
                '.'
            } else {
                '@'
            });
        }
        s.push('\n');
    }
    s
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `mapping.csv`: one row per product.
pub fn mapping_csv(grid: &SiteGrid) -> String {
    let mut s = String::from("entity,class,name,global_id,rule,role,why,n_cells,cells,warning\n");
    for m in &grid.mapping {
        let cells: Vec<String> = m
            .cells
            .iter()
            .map(|c| format!("{}:{}", c[0], c[1]))
            .collect();
        let fields = [
            m.entity.clone(),
            m.class.clone(),
            m.name.clone(),
            m.global_id.clone(),
            m.rule.clone().unwrap_or_else(|| "unmapped".into()),
            m.role.map_or_else(String::new, |r| r.to_string()),
            m.why.clone(),
            m.cells.len().to_string(),
            cells.join(" "),
            m.warning.clone().unwrap_or_default(),
        ];
        let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    s
}

/// Writes `bytes` to `path` atomically (see [`crate::atomic::write_atomic`]).
///
/// # Errors
/// [`SiteError::Write`] naming `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SiteError> {
    crate::atomic::write_atomic(path, bytes).map_err(|source| SiteError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes `grid.json`, `grid.map`, `mapping.csv` and `grid.png` into `dir` (created if
/// missing) and returns their paths.
///
/// # Errors
/// [`SiteError::Write`] naming the file that could not be written.
pub fn write_all(grid: &SiteGrid, rules: &Path, dir: &Path) -> Result<Vec<PathBuf>, SiteError> {
    std::fs::create_dir_all(dir).map_err(|source| SiteError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    let files = [
        ("grid.json", grid_json(grid, rules).into_bytes()),
        ("grid.map", movingai_map(grid).into_bytes()),
        ("mapping.csv", mapping_csv(grid).into_bytes()),
        ("grid.png", picture::render_png(grid)),
    ];
    let mut written = Vec::with_capacity(files.len());
    for (name, bytes) in files {
        let path = dir.join(name);
        write_atomic(&path, &bytes)?;
        written.push(path);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::site::grid::tests::open_site;
    use crate::site::{ImportOptions, Rules};

    fn grid() -> SiteGrid {
        SiteGrid::build(&open_site(), &Rules::builtin(), &ImportOptions::default()).unwrap()
    }

    #[test]
    fn movingai_map_is_top_row_first() {
        let g = grid();
        let map = movingai_map(&g);
        let lines: Vec<&str> = map.lines().collect();
        assert_eq!(
            &lines[..4],
            &["type octile", "height 13", "width 20", "map"]
        );
        assert_eq!(lines.len(), 4 + 13);
        // The fence is row 0 (lowest y), so the last line; the gate at column 4 is open.
        assert_eq!(lines[16], "@@@@.@@@@@@@@@@@@@@@");
        // The hut at rows 10-11, columns 1-2: map lines 2 and 1 from the top.
        assert_eq!(&lines[4 + 1][1..3], "@@");
        assert_eq!(&lines[4 + 2][1..3], "@@");
        let n_free = map
            .lines()
            .skip(4)
            .flat_map(str::chars)
            .filter(|&c| c == '.')
            .count();
        assert_eq!(
            n_free,
            g.layers.blocked.iter().filter(|b| b.is_none()).count()
        );
    }

    #[test]
    fn grid_json_has_every_layer_and_point() {
        let g = grid();
        let v: serde_json::Value =
            serde_json::from_str(&grid_json(&g, Path::new("rules.toml"))).unwrap();
        assert_eq!(v["version"], 1);
        assert_eq!(
            (v["width"].as_u64(), v["height"].as_u64()),
            (Some(20), Some(13))
        );
        for layer in [
            "roughness",
            "slope",
            "gradient_pct",
            "safety",
            "danger",
            "blocked",
            "blocked_reason",
        ] {
            let m = v["layers"][layer].as_array().unwrap();
            assert_eq!(m.len(), 13, "{layer}");
            assert!(
                m.iter().all(|r| r.as_array().unwrap().len() == 20),
                "{layer}"
            );
        }
        assert_eq!(v["layers"]["blocked_reason"][0][0], "fence");
        assert_eq!(v["step_costs"][6][4], 30);
        assert!(v["step_costs"][10][1].is_null());
        let points = v["logistic_points"].as_array().unwrap();
        let load = points
            .iter()
            .find(|p| p["name"] == "Loading Zone A")
            .unwrap();
        assert_eq!(load["global_id"], "LOADA");
        assert_eq!(load["role"], "loading");
        assert_eq!(load["access"], serde_json::json!([6, 2]));
        assert_eq!(v["mapping"].as_array().unwrap().len(), open_site().len());
    }

    #[test]
    fn mapping_csv_quotes_and_lists_cells() {
        let csv = mapping_csv(&grid());
        let hut = csv.lines().find(|l| l.contains("Site Hut")).unwrap();
        assert!(hut.contains(",obstacle,"), "{hut}");
        assert!(hut.contains(",4,1:10 2:10 1:11 2:11,"), "{hut}");
        let mystery = csv.lines().find(|l| l.contains("Mystery Box")).unwrap();
        assert!(mystery.contains(",unmapped,"), "{mystery}");
        assert_eq!(csv_field("a,\"b\""), "\"a,\"\"b\"\"\"");
    }

    #[test]
    fn write_all_writes_four_files_atomically() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let files = write_all(&grid(), Path::new("rules.toml"), &out).unwrap();
        assert_eq!(files.len(), 4);
        let mut names: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert_eq!(names, ["grid.json", "grid.map", "grid.png", "mapping.csv"]);
        let png = std::fs::read(out.join("grid.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}
