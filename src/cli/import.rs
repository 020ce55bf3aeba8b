//! `sitefleet import SITE.ifc [--rules F] [--cell-size M] --out DIR`: the site grid of a model.
//!
//! Reads the IFC, maps every product through the rules, rasterises the grid and writes
//! `grid.json`, `grid.map`, `mapping.csv` and `grid.png` into DIR, then prints what it
//! understood: the grid, the blocking choices, roles found, logistic points and warnings
//! (`--json`: one object with the grid, the points, the files written and the warnings count).

use std::collections::BTreeMap;
use std::path::PathBuf;

use super::{Failure, progress};
use crate::pipeline::{self, Imported};
use crate::site::{Rules, write_all};

/// Arguments of `sitefleet import`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The IFC file of the site (IFC2X3, IFC4 or IFC4X3).
    pub file: PathBuf,
    /// A rules file replacing the built-in rules/default.toml.
    #[arg(long, value_name = "FILE")]
    pub rules: Option<PathBuf>,
    /// Cell edge in metres (default: the rules file's [grid] cell_size, 10 m).
    #[arg(long, value_name = "M")]
    pub cell_size: Option<f64>,
    /// Directory for grid.json, grid.map, mapping.csv and grid.png (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Print one JSON object (grid, logistic points, files written, warnings) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// What `sitefleet import --json` prints.
#[derive(Debug, serde::Serialize)]
struct ImportSummary {
    model: PathBuf,
    outputs: Vec<PathBuf>,
    /// Columns and rows.
    grid: [usize; 2],
    cell_size_m: f64,
    origin: [f64; 2],
    products: usize,
    free_cells: usize,
    /// Blocked cells by reason, e.g. `{"Obstacle": 4}`.
    blocked: BTreeMap<String, usize>,
    points: Vec<PointSummary>,
    warnings: usize,
}

#[derive(Debug, serde::Serialize)]
struct PointSummary {
    name: String,
    role: String,
    global_id: String,
    cells: usize,
    access: [u32; 2],
}

/// Runs `sitefleet import`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let rules = match &args.rules {
        Some(path) => Rules::load(path).map_err(Failure::bad_input)?,
        None => Rules::builtin(),
    };
    let stage = progress::stage("importing the model");
    let Imported { grid, warnings, .. } =
        pipeline::import(&args.file, &rules, args.cell_size).map_err(super::run::failure)?;
    stage.message("writing the grid files");
    let files = write_all(&grid, &rules.source, &args.out).map_err(Failure::internal)?;
    drop(stage);

    let json = args.json;
    let say = |line: std::fmt::Arguments<'_>| progress::say(json, line);
    say(format_args!(
        "{}: {} x {} cells of {} m, origin ({:.2}, {:.2}), {} products",
        args.file.display(),
        grid.width,
        grid.height,
        grid.cell_size,
        grid.origin[0],
        grid.origin[1],
        grid.mapping.len()
    ));
    say(format_args!(
        "blocking: an obstacle blocks a cell it covers by >= {:.0} %; a fence blocks every cell its outline crosses (supercover), except where a gate overlaps",
        grid.obstacle_cover * 100.0
    ));
    let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
    for b in grid.layers.blocked.iter().flatten() {
        *reasons.entry(format!("{b:?}")).or_default() += 1;
    }
    let n_free = grid.layers.blocked.iter().filter(|b| b.is_none()).count();
    let listed: Vec<String> = reasons.iter().map(|(r, n)| format!("{n} {r}")).collect();
    say(format_args!(
        "cells: {n_free} free; blocked: {}",
        if listed.is_empty() {
            "none".to_string()
        } else {
            listed.join(", ")
        }
    ));
    let mut roles: BTreeMap<String, usize> = BTreeMap::new();
    for m in &grid.mapping {
        *roles
            .entry(
                m.role
                    .map_or_else(|| "unmapped".to_string(), |r| r.to_string()),
            )
            .or_default() += 1;
    }
    let roles: Vec<String> = roles.iter().map(|(r, n)| format!("{r} {n}")).collect();
    say(format_args!("roles: {}", roles.join(", ")));
    for p in &grid.points {
        say(format_args!(
            "  {:<9} {:<32} {}  {} cells, access ({}, {})",
            p.role.to_string(),
            p.name,
            p.global_id,
            p.cells.len(),
            p.access[0],
            p.access[1]
        ));
    }
    for o in &grid.danger_objects {
        say(format_args!(
            "  danger    {:<32} C_o {} radius {} m",
            o.name, o.intensity, o.radius
        ));
    }
    for w in &warnings {
        progress::warn(w);
    }
    for f in &files {
        say(format_args!("wrote {}", f.display()));
    }
    if json {
        let summary = ImportSummary {
            model: args.file.clone(),
            outputs: files,
            grid: [grid.width, grid.height],
            cell_size_m: grid.cell_size,
            origin: grid.origin,
            products: grid.mapping.len(),
            free_cells: n_free,
            blocked: reasons,
            points: grid
                .points
                .iter()
                .map(|p| PointSummary {
                    name: p.name.clone(),
                    role: p.role.to_string(),
                    global_id: p.global_id.clone(),
                    cells: p.cells.len(),
                    access: p.access,
                })
                .collect(),
            warnings: warnings.len(),
        };
        progress::print_json(&summary).map_err(Failure::internal)?;
    }
    Ok(())
}
