//! The import's files: `grid.json`, `grid.map` (MovingAI), `mapping.csv` and `grid.png`.
//!
//! `docs/formats.md` documents `grid.json` (version 1). Matrices are arrays of rows, row 0 at
//! the lowest y, so `layers.roughness[j][i]` is cell `(i, j)`. `grid.map` is written top row
//! first (highest y), as MovingAI readers expect. Every file is written atomically (a temp
//! file in the same directory, then a rename).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::danger::DangerObject;
use super::error::SiteError;
use super::grid::{MappingRecord, SiteGrid};
use super::layers::{Blocked, Layers};
use super::logistics::LogisticPoint;
use super::picture;
use super::rules::{Role, Weights};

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

/// Reads a `grid.json` written by [`grid_json`] back into the [`SiteGrid`] it describes: the
/// same size, layers, logistic points, danger objects and mapping records, so the planning
/// stages (`sitefleet plan`, `sitefleet replan`) can run on an import's output alone.
///
/// `path` only names the file in messages. The file's `step_costs` are checked against the
/// costs recomputed from its layers and weights, so a hand-edited layer that no longer matches
/// is caught here rather than planned on silently.
///
/// # Errors
/// [`SiteError::Read`] naming `path` and what is wrong: malformed JSON (with its line and
/// column), another format or version, matrices of the wrong size, an unknown blocked reason,
/// or step costs that disagree with the layers.
pub fn read_grid_json(text: &str, path: &Path) -> Result<SiteGrid, SiteError> {
    let bad = |message: String| SiteError::Read {
        path: path.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, message),
    };
    let doc: GridJsonIn = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
    if doc.format != "sitefleet-grid" {
        return Err(bad(format!(
            "format is {:?}, expected \"sitefleet-grid\"",
            doc.format
        )));
    }
    if doc.version != GRID_JSON_VERSION {
        return Err(bad(format!(
            "version {} is not supported (this build reads version {GRID_JSON_VERSION})",
            doc.version
        )));
    }
    let (w, h) = (doc.width, doc.height);
    if w == 0 || h == 0 {
        return Err(bad(format!(
            "the grid is {w} x {h} cells; it needs at least one"
        )));
    }
    let l = doc.layers;
    let blocked = flatten("layers.blocked_reason", l.blocked_reason, w, h)
        .map_err(&bad)?
        .into_iter()
        .enumerate()
        .map(|(idx, reason)| match reason {
            None => Ok(None),
            Some(name) => blocked_from_name(&name).map(Some).ok_or_else(|| {
                bad(format!(
                    "layers.blocked_reason at cell ({}, {}): unknown reason {name:?} (expected outside_site, obstacle, no_terrain, fence or too_steep)",
                    idx % w,
                    idx / w
                ))
            }),
        })
        .collect::<Result<Vec<_>, _>>()?;
    let layers = Layers {
        roughness: flatten("layers.roughness", l.roughness, w, h).map_err(&bad)?,
        slope: flatten("layers.slope", l.slope, w, h).map_err(&bad)?,
        gradient: flatten("layers.gradient_pct", l.gradient_pct, w, h).map_err(&bad)?,
        elevation: flatten("layers.elevation", l.elevation, w, h).map_err(&bad)?,
        safety: flatten("layers.safety", l.safety, w, h).map_err(&bad)?,
        danger: flatten("layers.danger", l.danger, w, h).map_err(&bad)?,
        blocked,
    };
    let step_costs = flatten("step_costs", doc.step_costs, w, h).map_err(&bad)?;
    let grid = SiteGrid {
        width: w,
        height: h,
        cell_size: doc.cell_size,
        origin: doc.origin,
        true_north_deg: doc.true_north_deg,
        reference_elevation: doc.reference_elevation,
        layers,
        weights: Weights {
            roughness: doc.weights.roughness,
            slope: doc.weights.slope,
            safety: doc.weights.safety,
            danger: doc.weights.danger,
        },
        cost_scale: doc.cost_scale,
        obstacle_cover: doc.obstacle_cover,
        danger_objects: doc
            .danger_objects
            .into_iter()
            .map(|o| DangerObject {
                name: o.name,
                global_id: o.global_id,
                position: o.position,
                cell: o.cell,
                intensity: o.intensity,
                radius: o.radius,
                safety_radius: o.safety_radius,
            })
            .collect(),
        points: doc
            .logistic_points
            .into_iter()
            .map(|p| LogisticPoint {
                name: p.name,
                global_id: p.global_id,
                role: p.role,
                centroid: p.centroid,
                cells: p.cells,
                access: p.access,
            })
            .collect(),
        mapping: doc
            .mapping
            .into_iter()
            .map(|m| MappingRecord {
                entity: m.entity,
                class: m.class,
                name: m.name,
                global_id: m.global_id,
                rule: m.rule,
                why: m.why,
                role: m.role,
                cells: m.cells,
                warning: m.warning,
                movable: m.movable,
            })
            .collect(),
        warnings: doc.warnings,
    };
    let in_grid = |c: [u32; 2]| (c[0] as usize) < w && (c[1] as usize) < h;
    if let Some(p) = grid
        .points
        .iter()
        .find(|p| !in_grid(p.access) || p.cells.iter().any(|&c| !in_grid(c)))
    {
        return Err(bad(format!(
            "logistic point {:?} has a cell outside the {w} x {h} grid",
            p.name
        )));
    }
    let recomputed = grid.step_costs(grid.cost_scale);
    if let Some(idx) = (0..w * h).find(|&i| recomputed[i] != step_costs[i]) {
        return Err(bad(format!(
            "step_costs at cell ({}, {}) is {:?} but the layers and weights give {:?}",
            idx % w,
            idx / w,
            step_costs[idx],
            recomputed[idx]
        )));
    }
    Ok(grid)
}

/// Reads and parses the `grid.json` at `path` (see [`read_grid_json`]).
///
/// # Errors
/// [`SiteError::Read`] when the file cannot be read or is not a valid `grid.json`.
pub fn load_grid_json(path: &Path) -> Result<SiteGrid, SiteError> {
    let text = std::fs::read_to_string(path).map_err(|source| SiteError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    read_grid_json(&text, path)
}

/// A `[row][column]` matrix as a row-major vector, checking it is `height` rows of `width`.
fn flatten<T>(what: &str, m: Vec<Vec<T>>, width: usize, height: usize) -> Result<Vec<T>, String> {
    if m.len() != height {
        return Err(format!("{what} has {} rows, expected {height}", m.len()));
    }
    if let Some((j, row)) = m.iter().enumerate().find(|(_, r)| r.len() != width) {
        return Err(format!(
            "{what} row {j} has {} values, expected {width}",
            row.len()
        ));
    }
    Ok(m.into_iter().flatten().collect())
}

/// The [`Blocked`] reason written as `name` (its snake_case serialisation).
fn blocked_from_name(name: &str) -> Option<Blocked> {
    Blocked::ALL.into_iter().find(|b| b.as_str() == name)
}

/// `grid.json` as read back: the written document's fields, owned.
#[derive(Deserialize)]
struct GridJsonIn {
    format: String,
    version: u32,
    width: usize,
    height: usize,
    cell_size: f64,
    origin: [f64; 2],
    true_north_deg: Option<f64>,
    reference_elevation: f64,
    obstacle_cover: f64,
    weights: WeightsIn,
    cost_scale: u32,
    layers: LayersIn,
    step_costs: Vec<Vec<Option<u32>>>,
    logistic_points: Vec<PointIn>,
    danger_objects: Vec<DangerIn>,
    mapping: Vec<MappingIn>,
    warnings: Vec<String>,
}

#[derive(Deserialize)]
struct WeightsIn {
    roughness: f64,
    slope: f64,
    safety: f64,
    danger: f64,
}

#[derive(Deserialize)]
struct LayersIn {
    roughness: Vec<Vec<f64>>,
    slope: Vec<Vec<f64>>,
    gradient_pct: Vec<Vec<Option<f64>>>,
    elevation: Vec<Vec<Option<f64>>>,
    safety: Vec<Vec<f64>>,
    danger: Vec<Vec<f64>>,
    blocked_reason: Vec<Vec<Option<String>>>,
}

#[derive(Deserialize)]
struct PointIn {
    name: String,
    global_id: String,
    role: Role,
    centroid: [f64; 2],
    cells: Vec<[u32; 2]>,
    access: [u32; 2],
}

#[derive(Deserialize)]
struct DangerIn {
    name: String,
    global_id: String,
    position: [f64; 2],
    cell: [i64; 2],
    intensity: f64,
    radius: f64,
    safety_radius: f64,
}

#[derive(Deserialize)]
struct MappingIn {
    entity: String,
    class: String,
    name: String,
    global_id: String,
    rule: Option<String>,
    why: String,
    role: Option<Role>,
    cells: Vec<[u32; 2]>,
    warning: Option<String>,
    /// Absent in grid.json files written before the `movable` rule flag.
    #[serde(default)]
    movable: bool,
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
    fn grid_json_reads_back_the_same_grid() {
        let g = grid();
        let text = grid_json(&g, Path::new("rules.toml"));
        let back = read_grid_json(&text, Path::new("grid.json")).unwrap();
        assert_eq!((back.width, back.height), (g.width, g.height));
        assert_eq!((back.cell_size, back.origin), (g.cell_size, g.origin));
        assert_eq!(back.layers.blocked, g.layers.blocked);
        assert_eq!(back.layers.roughness, g.layers.roughness);
        assert_eq!(back.points, g.points);
        assert_eq!(back.mapping, g.mapping);
        assert_eq!(back.danger_objects, g.danger_objects);
        assert_eq!(back.step_costs(back.cost_scale), g.step_costs(g.cost_scale));
        // Writing the read grid again gives the same bytes: nothing was lost or reinterpreted.
        assert_eq!(grid_json(&back, Path::new("rules.toml")), text);
    }

    #[test]
    fn grid_json_reader_names_what_is_wrong() {
        let text = grid_json(&grid(), Path::new("rules.toml"));
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let message = |v: &serde_json::Value| {
            read_grid_json(&v.to_string(), Path::new("g.json"))
                .unwrap_err()
                .to_string()
        };
        let mut other = v.clone();
        other["version"] = 2.into();
        assert!(message(&other).contains("version 2"), "{}", message(&other));
        let mut short = v.clone();
        short["layers"]["safety"].as_array_mut().unwrap().pop();
        assert!(message(&short).contains("layers.safety has 12 rows"));
        let mut reason = v.clone();
        reason["layers"]["blocked_reason"][0][0] = "lava".into();
        assert!(message(&reason).contains("unknown reason \"lava\""));
        v["step_costs"][6][4] = 31.into();
        assert!(message(&v).contains("step_costs at cell (4, 6) is Some(31)"));
        let err = read_grid_json("{", Path::new("g.json")).unwrap_err();
        assert!(err.to_string().starts_with("cannot read g.json"), "{err}");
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
