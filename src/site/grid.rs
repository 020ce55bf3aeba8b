//! [`SiteGrid`]: the products of a model, mapped by [`Rules`] and rasterised into layers.
//!
//! [`SiteGrid::build`] runs the whole import: decide a role for every product (twice: the first
//! pass finds the terrain, the second measures z matchers from the ground below each product),
//! lay the grid over the IfcSite footprint (else over the mapped products plus a margin),
//! rasterise obstacles, fences, gates, surfaces and zones, fit the terrain gradient per cell,
//! compute the danger field, then place the logistic points and their access cells.
//!
//! Coordinates: the grid is aligned to the project's engineering axes (the world XY the IFC
//! layer delivers). Cell `(i, j)` covers `[ox + i·s, ox + (i+1)·s) × [oy + j·s, oy + (j+1)·s)`;
//! row 0 is the lowest y.
//!
//! Invariants: every layer has `width × height` entries; a cell with a `blocked` reason has no
//! step cost; every logistic point's access cell is free and reachable from a gate.

use std::collections::{BTreeMap, HashMap};

use geo::{Centroid, MultiPolygon};

use super::danger::{DangerObject, danger_field};
use super::error::SiteError;
use super::geometry::{Rect, Terrain, bounds, clipped_area, supercover, union_covered_area};
use super::layers::{Blocked, Layers, cell_gradient, slope_value};
use super::logistics::{self, LogisticPoint};
use super::rules::{Ground, MatchContext, Role, Rules, Weights};
use crate::ifc::Product;

/// The largest grid accepted (cells).
pub const MAX_CELLS: usize = 16_000_000;

/// Choices made outside the rules file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImportOptions {
    /// Overrides `[grid] cell_size` (`--cell-size`).
    pub cell_size: Option<f64>,
    /// Direction of true north in the engineering axes, as an angle in degrees counter-clockwise
    /// from +y (from IfcGeometricRepresentationContext.TrueNorth / IfcMapConversion); `None`
    /// when the model does not say (the picture then draws north as +y, marked "grid north").
    pub true_north_deg: Option<f64>,
}

/// What the tool understood of one product.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MappingRecord {
    /// The STEP id, `#N`.
    pub entity: String,
    /// The IFC class.
    pub class: String,
    /// `Name`, empty when missing.
    pub name: String,
    /// The GlobalId.
    pub global_id: String,
    /// The id of the rule that matched, `None` when unmapped.
    pub rule: Option<String>,
    /// Which matchers fired on which values.
    pub why: String,
    /// The role assigned, `None` when unmapped.
    pub role: Option<Role>,
    /// Cells the product affected, `[column, row]` (terrain: none listed, see the slope layer).
    pub cells: Vec<[u32; 2]>,
    /// A problem worth a coordinator's look (unmapped proxy, no footprint, …).
    pub warning: Option<String>,
    /// The matching rule says this obstacle is a movable site facility (`movable = true`).
    pub movable: bool,
}

/// The planning grid of one site.
#[derive(Clone, Debug)]
pub struct SiteGrid {
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// Cell edge in metres.
    pub cell_size: f64,
    /// World coordinates (metres) of the lower-left corner of cell (0, 0).
    pub origin: [f64; 2],
    /// True north in the engineering axes, degrees counter-clockwise from +y, when known.
    pub true_north_deg: Option<f64>,
    /// The site's reference elevation in metres (z matchers and the picture use it).
    pub reference_elevation: f64,
    /// The layers.
    pub layers: Layers,
    /// The layer weights W_L.
    pub weights: Weights,
    /// `[grid] cost_scale`: the default scale of [`SiteGrid::step_costs`].
    pub cost_scale: u32,
    /// Share of a cell an obstacle must cover to block it (reported with the grid).
    pub obstacle_cover: f64,
    /// The danger objects.
    pub danger_objects: Vec<DangerObject>,
    /// The logistic points, in product order.
    pub points: Vec<LogisticPoint>,
    /// One record per product, in input order.
    pub mapping: Vec<MappingRecord>,
    /// Soft problems: unmapped proxies, products without footprint, missing terrain.
    pub warnings: Vec<String>,
}

/// Per-cell working state while rasterising.
#[derive(Clone, Default)]
struct Work {
    /// Obstacle area summed over products, and the products touching the cell.
    obstacle_area: f64,
    obstacles: Vec<usize>,
    fence: bool,
    gate: bool,
    clears: bool,
    is_unsafe: bool,
    /// The surface covering the largest share: (area, grade).
    surface: Option<(f64, Ground)>,
}

impl SiteGrid {
    /// Maps and rasterises `products` with `rules`.
    ///
    /// # Errors
    /// [`SiteError::BadCellSize`], [`SiteError::EmptyExtent`], [`SiteError::GridTooLarge`],
    /// [`SiteError::NoFreeCells`], [`SiteError::NoGate`] (logistic points but no gate) and
    /// [`SiteError::NoAccessCell`] (a logistic point with no reachable free cell near it).
    pub fn build(
        products: &[Product],
        rules: &Rules,
        options: &ImportOptions,
    ) -> Result<SiteGrid, SiteError> {
        let cfg = &rules.grid;
        let cell_size = options.cell_size.unwrap_or(cfg.cell_size);
        if !(cell_size.is_finite() && cell_size > 0.0) {
            return Err(SiteError::BadCellSize(cell_size));
        }

        // Spatial ancestors, for `within` matchers.
        let by_id: HashMap<_, _> = products.iter().map(|p| (p.id, p)).collect();
        let ancestors: Vec<Vec<&str>> = products
            .iter()
            .map(|p| {
                let mut chain = Vec::new();
                let mut at = p.parent;
                while let Some(id) = at {
                    let Some(parent) = by_id.get(&id) else { break };
                    if chain.len() > 64 {
                        break; // a cycle in bad input; the chain so far is enough
                    }
                    chain.push(parent.class.as_str());
                    at = parent.parent;
                }
                chain
            })
            .collect();

        let reference_elevation = products
            .iter()
            .find(|p| p.is_a("IfcSite") && p.shape.origin.is_some())
            .and_then(|p| p.shape.origin.map(|o| o[2]))
            .or_else(|| {
                products
                    .iter()
                    .filter_map(|p| p.shape.z_range.map(|z| z.0))
                    .filter(|z| z.is_finite())
                    .fold(None, |m: Option<f64>, z| Some(m.map_or(z, |m| m.min(z))))
            })
            .unwrap_or(0.0);

        // Pass 1: find the terrain, measuring heights from the reference elevation.
        let decide = |idx: usize, ground: f64| {
            let cx = MatchContext {
                ancestors: &ancestors[idx],
                ground: ground + cfg.clearance_reference,
            };
            rules.decide(&products[idx], &cx)
        };
        let first: Vec<_> = (0..products.len())
            .map(|i| decide(i, reference_elevation))
            .collect();
        let role_of = |d: &super::rules::Decision| d.rule.map(|r| rules.rules[r].role);
        let terrain = Terrain::new(
            products
                .iter()
                .zip(&first)
                .filter(|(_, d)| role_of(d) == Some(Role::Terrain))
                .flat_map(|(p, _)| p.shape.triangles.iter().copied())
                .collect(),
        );
        // Pass 2: heights from the ground below each product.
        let decisions: Vec<_> = (0..products.len())
            .map(|i| {
                let ground = anchor(&products[i])
                    .and_then(|[x, y]| terrain.elevation(x, y))
                    .unwrap_or(reference_elevation);
                decide(i, ground)
            })
            .collect();
        let roles: Vec<Option<Role>> = decisions.iter().map(role_of).collect();

        // Extent.
        let site_footprints: Vec<&MultiPolygon<f64>> = products
            .iter()
            .filter(|p| p.is_a("IfcSite") && !p.shape.footprint.0.is_empty())
            .map(|p| &p.shape.footprint)
            .collect();
        let extent = if site_footprints.is_empty() {
            // Mapped products first; only when none has a shape, the unmapped ones (so a
            // model of nothing but unknown proxies still gets a grid), then the terrain.
            let extent_of = |want: &dyn Fn(Option<Role>) -> bool| {
                let mut rect: Option<Rect> = None;
                for (p, role) in products.iter().zip(&roles) {
                    if !want(*role) {
                        continue;
                    }
                    let r = bounds(&p.shape.footprint).or_else(|| {
                        p.shape.origin.map(|o| Rect {
                            x0: o[0],
                            y0: o[1],
                            x1: o[0],
                            y1: o[1],
                        })
                    });
                    if let Some(r) = r {
                        rect = Some(merge(rect, r));
                    }
                }
                rect
            };
            let mut rect = extent_of(&|r| r.is_some_and(|r| r != Role::Ignore))
                .or_else(|| extent_of(&|r| r.is_none()));
            if !terrain.is_empty() && rect.is_none() {
                rect = terrain_bounds(products, &roles);
            }
            rect.map(|r| Rect {
                x0: r.x0 - cfg.margin,
                y0: r.y0 - cfg.margin,
                x1: r.x1 + cfg.margin,
                y1: r.y1 + cfg.margin,
            })
        } else {
            site_footprints
                .iter()
                .filter_map(|f| bounds(f))
                .reduce(|a, b| merge(Some(a), b))
        };
        let extent = extent.ok_or(SiteError::EmptyExtent)?;
        let width = (((extent.x1 - extent.x0) / cell_size).ceil() as usize).max(1);
        let height = (((extent.y1 - extent.y0) / cell_size).ceil() as usize).max(1);
        if width.saturating_mul(height) > MAX_CELLS {
            return Err(SiteError::GridTooLarge {
                width,
                height,
                cell_size,
                max: MAX_CELLS,
            });
        }
        let frame = Frame {
            width,
            height,
            cell: cell_size,
            origin: [extent.x0, extent.y0],
        };
        let n = width * height;
        let cell_area = cell_size * cell_size;

        // Inside the site.
        let mut inside = vec![site_footprints.is_empty(); n];
        if !site_footprints.is_empty() {
            let mut share: BTreeMap<usize, Vec<&MultiPolygon<f64>>> = BTreeMap::new();
            for fp in &site_footprints {
                for (idx, _) in frame.coverage(fp) {
                    share.entry(idx).or_default().push(fp);
                }
            }
            for (idx, fps) in share {
                inside[idx] =
                    union_covered_area(&fps, &frame.rect(idx)) >= cfg.site_cover * cell_area - 1e-9;
            }
        }

        // Rasterise.
        let mut work = vec![Work::default(); n];
        let mut mapping = Vec::with_capacity(products.len());
        let mut warnings = Vec::new();
        let mut danger_objects = Vec::new();
        let mut point_specs = Vec::new();
        for (idx, (p, d)) in products.iter().zip(&decisions).enumerate() {
            let rule = d.rule.map(|r| &rules.rules[r]);
            let role = rule.map(|r| r.role);
            let mut warning = None;
            let mut touched: Vec<usize> = Vec::new();
            let label = display_name(p);
            if let (Some(rule), Some(role)) = (rule, role) {
                let params = &rule.params;
                let needs_shape = !matches!(
                    role,
                    Role::Ignore | Role::Terrain | Role::Danger | Role::Crane
                ) && !role.is_logistic();
                if needs_shape && p.shape.footprint.0.is_empty() {
                    warning = Some(format!(
                        "{role} '{label}' has no footprint ({:?}); nothing rasterised",
                        p.shape.source
                    ));
                }
                let cover = if matches!(role, Role::Ignore | Role::Terrain | Role::Fence) {
                    Vec::new()
                } else {
                    frame.coverage(&p.shape.footprint)
                };
                if role == Role::Obstacle || params.blocks {
                    for &(c, a) in &cover {
                        work[c].obstacle_area += a;
                        work[c].obstacles.push(idx);
                    }
                }
                if role == Role::Fence || role == Role::Gate {
                    // A gate opens the cells it overlaps; a fence closes every cell its outline
                    // crosses or touches.
                    let cells = if role == Role::Gate {
                        cover.iter().map(|(c, _)| *c).collect()
                    } else {
                        frame.outline_cells(&p.shape.footprint)
                    };
                    let cells = if cells.is_empty() {
                        p.shape
                            .origin
                            .and_then(|o| frame.cell_of([o[0], o[1]]))
                            .into_iter()
                            .collect()
                    } else {
                        cells
                    };
                    for &c in &cells {
                        if role == Role::Fence {
                            work[c].fence = true;
                        } else {
                            work[c].gate = true;
                        }
                    }
                    touched.extend(&cells);
                }
                if let Some(surface) = &params.surface {
                    let grade = rules.ground_of(surface);
                    for &(c, a) in &cover {
                        if a >= cfg.zone_cover * cell_area - 1e-9
                            && work[c].surface.is_none_or(|(best, _)| a > best)
                        {
                            work[c].surface = Some((a, grade));
                        }
                    }
                }
                if params.clears {
                    for &(c, a) in &cover {
                        if a >= cfg.zone_cover * cell_area - 1e-9 {
                            work[c].clears = true;
                        }
                    }
                }
                if params.is_unsafe {
                    for &(c, a) in &cover {
                        if a > 0.0 {
                            work[c].is_unsafe = true;
                        }
                    }
                }
                if matches!(role, Role::Danger | Role::Crane) {
                    match (position(p), rule.danger_of(p)) {
                        (Some(pos), Some((intensity, radius, _))) => {
                            danger_objects.push(DangerObject {
                                name: label.clone(),
                                global_id: p.global_id.clone(),
                                position: pos,
                                cell: frame.cell_index(pos),
                                intensity,
                                radius,
                                safety_radius: params.safety_radius,
                            })
                        }
                        _ => {
                            warning =
                                Some(format!("{role} '{label}' has no position; no danger field"))
                        }
                    }
                }
                if role.is_logistic() {
                    point_specs.push((idx, role));
                }
                if role != Role::Fence {
                    touched.extend(cover.iter().filter(|(_, a)| *a > 0.0).map(|(c, _)| *c));
                }
                if let Some(w) = &warning {
                    warnings.push(w.clone());
                }
            } else if p.is_a("IfcBuildingElementProxy") {
                let w = format!(
                    "unmapped proxy '{label}' ({}, {}): no rule matched",
                    p.id, p.global_id
                );
                warnings.push(w.clone());
                warning = Some(w);
            }
            touched.sort_unstable();
            touched.dedup();
            mapping.push(MappingRecord {
                entity: p.id.to_string(),
                class: p.class.clone(),
                name: p.name.clone().unwrap_or_default(),
                global_id: p.global_id.clone(),
                rule: rule.map(|r| r.id.clone()),
                why: match rule {
                    Some(r) if matches!(r.role, Role::Danger | Role::Crane) => match r.danger_of(p)
                    {
                        Some((_, _, note)) => format!("{}; {note}", d.why),
                        None => d.why.clone(),
                    },
                    _ => d.why.clone(),
                },
                role,
                cells: touched.iter().map(|&c| frame.ij(c)).collect(),
                warning,
                movable: rule.is_some_and(|r| r.params.movable),
            });
        }

        // Layers.
        let has_terrain = !terrain.is_empty();
        if !has_terrain {
            warnings.push("no terrain in the model: the slope layer is flat".to_string());
        }
        let values = &rules.values;
        let default_grade = rules.ground_of(&cfg.ground);
        let mut layers = Layers {
            roughness: vec![0.0; n],
            slope: vec![values.slope[0]; n],
            gradient: vec![None; n],
            elevation: vec![None; n],
            safety: vec![values.safety[0]; n],
            danger: vec![0.0; n],
            blocked: vec![None; n],
        };
        for c in 0..n {
            let w = &work[c];
            let grade = w.surface.map_or(default_grade, |(_, g)| g);
            layers.roughness[c] = values.roughness[match grade {
                Ground::Good => 0,
                Ground::Normal => 1,
                Ground::Bad => 2,
            }];
            if has_terrain {
                let r = frame.rect(c);
                if let Some((g, z)) = cell_gradient(&terrain, r.x0, r.y0, cell_size) {
                    layers.gradient[c] = Some(g);
                    layers.elevation[c] = Some(z);
                }
                layers.slope[c] = slope_value(layers.gradient[c], cfg.steep_slope, values);
            }
            let obstacle = w.obstacle_area >= cfg.obstacle_cover * cell_area - 1e-9
                && match w.obstacles.as_slice() {
                    [_] => true,
                    many => {
                        let fps: Vec<_> =
                            many.iter().map(|&k| &products[k].shape.footprint).collect();
                        union_covered_area(&fps, &frame.rect(c))
                            >= cfg.obstacle_cover * cell_area - 1e-9
                    }
                };
            let reason = if !inside[c] {
                Some(Blocked::OutsideSite)
            } else if w.clears {
                None
            } else if obstacle {
                Some(Blocked::Obstacle)
            } else if has_terrain && cfg.require_terrain && layers.gradient[c].is_none() {
                Some(Blocked::NoTerrain)
            } else if w.fence && !w.gate {
                Some(Blocked::Fence)
            } else if layers.gradient[c].is_some_and(|g| g > cfg.max_slope) {
                Some(Blocked::TooSteep)
            } else {
                None
            };
            layers.blocked[c] = reason;
            if w.is_unsafe {
                layers.safety[c] = values.safety[1];
            }
        }
        layers.danger = danger_field(
            width,
            height,
            |i, j| frame.centre(j * width + i),
            &danger_objects,
        );
        for o in danger_objects.iter().filter(|o| o.safety_radius > 0.0) {
            for c in frame.cells_within(o.position, o.safety_radius) {
                layers.safety[c] = values.safety[1];
            }
        }
        let n_free = layers.blocked.iter().filter(|b| b.is_none()).count();
        if n_free == 0 {
            return Err(SiteError::NoFreeCells { n_cells: n });
        }

        let mut grid = SiteGrid {
            width,
            height,
            cell_size,
            origin: frame.origin,
            true_north_deg: options.true_north_deg,
            reference_elevation,
            layers,
            weights: rules.weights,
            cost_scale: cfg.cost_scale,
            obstacle_cover: cfg.obstacle_cover,
            danger_objects,
            points: Vec::new(),
            mapping,
            warnings,
        };
        grid.points = logistics::place_points(
            &grid,
            products,
            &point_specs,
            cfg.zone_cover,
            cfg.max_access_distance,
        )?;
        Ok(grid)
    }

    /// The row-major index of cell `(i, j)`.
    pub fn index(&self, i: usize, j: usize) -> usize {
        j * self.width + i
    }

    /// The world centre of cell `idx`.
    pub fn centre(&self, idx: usize) -> [f64; 2] {
        self.frame().centre(idx)
    }

    /// The cell `[column, row]` holding world point `xy`, `None` outside the grid.
    pub fn cell_at(&self, xy: [f64; 2]) -> Option<[u32; 2]> {
        let f = self.frame();
        f.cell_of(xy).map(|c| f.ij(c))
    }

    /// Whether cell `idx` can be entered.
    pub fn is_free(&self, idx: usize) -> bool {
        self.layers.blocked[idx].is_none()
    }

    /// The integer step cost of every cell for the planner: `Some(max(1, round(cost × scale)))`
    /// for free cells, `None` for blocked ones. `scale` is usually [`SiteGrid::cost_scale`]
    /// (10: one decimal of the combined cost survives).
    pub fn step_costs(&self, scale: u32) -> Vec<Option<u32>> {
        (0..self.width * self.height)
            .map(|c| {
                self.layers.cost(c, &self.weights).map(|cost| {
                    ((cost * f64::from(scale))
                        .round()
                        .clamp(1.0, f64::from(u32::MAX))) as u32
                })
            })
            .collect()
    }

    /// The logistic point named `key` (case-insensitive name) or with GlobalId `key`.
    pub fn point(&self, key: &str) -> Option<&LogisticPoint> {
        let key = key.trim();
        self.points.iter().find(|p| p.global_id == key).or_else(|| {
            self.points
                .iter()
                .find(|p| p.name.eq_ignore_ascii_case(key))
        })
    }

    pub(crate) fn frame(&self) -> Frame {
        Frame {
            width: self.width,
            height: self.height,
            cell: self.cell_size,
            origin: self.origin,
        }
    }
}

/// The grid's geometry alone: dimensions, cell size, origin.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frame {
    pub width: usize,
    pub height: usize,
    pub cell: f64,
    pub origin: [f64; 2],
}

impl Frame {
    pub fn ij(&self, idx: usize) -> [u32; 2] {
        [(idx % self.width) as u32, (idx / self.width) as u32]
    }

    pub fn rect(&self, idx: usize) -> Rect {
        let [i, j] = self.ij(idx);
        let x0 = self.origin[0] + f64::from(i) * self.cell;
        let y0 = self.origin[1] + f64::from(j) * self.cell;
        Rect {
            x0,
            y0,
            x1: x0 + self.cell,
            y1: y0 + self.cell,
        }
    }

    pub fn centre(&self, idx: usize) -> [f64; 2] {
        let r = self.rect(idx);
        [(r.x0 + r.x1) / 2.0, (r.y0 + r.y1) / 2.0]
    }

    /// The (possibly out-of-grid) cell holding `xy`.
    pub fn cell_index(&self, xy: [f64; 2]) -> [i64; 2] {
        [
            ((xy[0] - self.origin[0]) / self.cell).floor() as i64,
            ((xy[1] - self.origin[1]) / self.cell).floor() as i64,
        ]
    }

    pub fn cell_of(&self, xy: [f64; 2]) -> Option<usize> {
        let [i, j] = self.cell_index(xy);
        self.checked(i, j)
    }

    pub fn checked(&self, i: i64, j: i64) -> Option<usize> {
        (i >= 0 && j >= 0 && (i as usize) < self.width && (j as usize) < self.height)
            .then(|| j as usize * self.width + i as usize)
    }

    /// Cells whose centre lies within `r` metres of `xy`.
    pub fn cells_within(&self, xy: [f64; 2], r: f64) -> Vec<usize> {
        let [ci, cj] = self.cell_index(xy);
        let k = (r / self.cell).ceil() as i64 + 1;
        let mut out = Vec::new();
        for j in cj - k..=cj + k {
            for i in ci - k..=ci + k {
                if let Some(c) = self.checked(i, j) {
                    let m = self.centre(c);
                    if (m[0] - xy[0]).hypot(m[1] - xy[1]) <= r {
                        out.push(c);
                    }
                }
            }
        }
        out
    }

    /// The area each cell of the grid shares with `footprint` (cells with area > 0, sorted).
    /// Each polygon is first clipped to the row band, so a long road costs little per cell.
    pub fn coverage(&self, footprint: &MultiPolygon<f64>) -> Vec<(usize, f64)> {
        let mut acc: Vec<(usize, f64)> = Vec::new();
        for poly in &footprint.0 {
            let Some(b) = bounds(&MultiPolygon(vec![poly.clone()])) else {
                continue;
            };
            let [i0, j0] = self.cell_index([b.x0, b.y0]);
            let [i1, j1] = self.cell_index([b.x1, b.y1]);
            let (i0, i1) = (i0.max(0), i1.min(self.width as i64 - 1));
            let (j0, j1) = (j0.max(0), j1.min(self.height as i64 - 1));
            for j in j0..=j1 {
                let row = Rect {
                    x0: b.x0.max(self.origin[0]),
                    y0: self.origin[1] + j as f64 * self.cell,
                    x1: b.x1,
                    y1: self.origin[1] + (j + 1) as f64 * self.cell,
                };
                let band = clip_polygon(poly, &row);
                if band.exterior().0.len() < 3 {
                    continue;
                }
                for i in i0..=i1 {
                    let c = j as usize * self.width + i as usize;
                    let a = clipped_area(&band, &self.rect(c));
                    if a > 1e-9 {
                        acc.push((c, a));
                    }
                }
            }
        }
        // Polygons of one footprint do not overlap, but two may share a cell: add them up.
        acc.sort_unstable_by_key(|&(c, _)| c);
        let mut out: Vec<(usize, f64)> = Vec::with_capacity(acc.len());
        for (c, a) in acc {
            match out.last_mut() {
                Some((last, sum)) if *last == c => *sum += a,
                _ => out.push((c, a)),
            }
        }
        out
    }

    /// Cells crossed by the outline of `footprint` (supercover of every ring edge).
    pub fn outline_cells(&self, footprint: &MultiPolygon<f64>) -> Vec<usize> {
        let mut cells = Vec::new();
        for poly in &footprint.0 {
            for ring in std::iter::once(poly.exterior()).chain(poly.interiors()) {
                for seg in ring.0.windows(2) {
                    for (i, j) in supercover(
                        [seg[0].x, seg[0].y],
                        [seg[1].x, seg[1].y],
                        self.origin,
                        self.cell,
                    ) {
                        cells.extend(self.checked(i, j));
                    }
                }
            }
        }
        cells.sort_unstable();
        cells.dedup();
        cells
    }
}

/// `poly` clipped to `rect`, holes kept (as clipped rings).
fn clip_polygon(poly: &geo::Polygon<f64>, rect: &Rect) -> geo::Polygon<f64> {
    use geo::LineString;
    let clip = |ring: &LineString<f64>| LineString::from(super::geometry::clip_ring(&ring.0, rect));
    geo::Polygon::new(
        clip(poly.exterior()),
        poly.interiors().iter().map(clip).collect(),
    )
}

fn merge(a: Option<Rect>, b: Rect) -> Rect {
    match a {
        None => b,
        Some(a) => Rect {
            x0: a.x0.min(b.x0),
            y0: a.y0.min(b.y0),
            x1: a.x1.max(b.x1),
            y1: a.y1.max(b.y1),
        },
    }
}

fn terrain_bounds(products: &[Product], roles: &[Option<Role>]) -> Option<Rect> {
    let mut rect = None;
    for (p, role) in products.iter().zip(roles) {
        if *role != Some(Role::Terrain) {
            continue;
        }
        for v in p.shape.triangles.iter().flatten() {
            rect = Some(merge(
                rect,
                Rect {
                    x0: v[0],
                    y0: v[1],
                    x1: v[0],
                    y1: v[1],
                },
            ));
        }
    }
    rect
}

/// Where a product stands: its placement origin, else its footprint's centroid.
pub(crate) fn position(p: &Product) -> Option<[f64; 2]> {
    p.shape
        .origin
        .map(|o| [o[0], o[1]])
        .filter(|o| o.iter().all(|v| v.is_finite()))
        .or_else(|| footprint_centroid(p))
}

/// The centroid of the footprint, else the placement origin (for zones).
pub(crate) fn footprint_centroid(p: &Product) -> Option<[f64; 2]> {
    p.shape
        .footprint
        .centroid()
        .map(|c| [c.x(), c.y()])
        .filter(|c| c.iter().all(|v| v.is_finite()))
}

/// The point the ground elevation below a product is taken at.
fn anchor(p: &Product) -> Option<[f64; 2]> {
    footprint_centroid(p).or_else(|| p.shape.origin.map(|o| [o[0], o[1]]))
}

/// Name for messages: Name, else LongName, else the class and id.
pub(crate) fn display_name(p: &Product) -> String {
    p.name
        .clone()
        .or_else(|| p.long_name.clone())
        .filter(|n| !n.trim().is_empty())
        .unwrap_or_else(|| format!("{} {}", p.class, p.id))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::ifc::PropertyValue;
    use crate::site::testutil::product;

    /// A 200 m × 130 m open site: flat terrain with a steep patch, a fence round it with a gate
    /// on the south side, a haul road, two zones, a crane, a hut and a stockpile.
    pub(crate) fn open_site() -> Vec<Product> {
        let steep = |x: f64, y: f64| {
            // 40 % ramp over x in [150, 180], y in [80, 110]; flat elsewhere.
            if (80.0..=110.0).contains(&y) {
                0.4 * (x.clamp(150.0, 180.0) - 150.0)
            } else {
                0.0
            }
        };
        vec![
            product("IfcSite")
                .name("Baustelle")
                .id(1, "SITE")
                .rect(0.0, 0.0, 200.0, 130.0)
                .origin(0.0, 0.0, 0.0)
                .build(),
            product("IfcGeographicElement")
                .name("Terrain")
                .predefined("TERRAIN")
                .surface(0.0, 0.0, 200.0, 130.0, 5.0, steep)
                .parent(1)
                .build(),
            product("IfcBuildingElementProxy")
                .name("origin")
                .origin(0.0, 0.0, 0.0)
                .build(),
            // Fence: the south edge inside the site, 0.1 m thick at y = 1..1.1 (row 0).
            product("IfcWall")
                .name("Fence:Bauzaun:1")
                .id(10, "FENCE")
                .rect(0.0, 1.0, 200.0, 1.1)
                .build(),
            product("IfcDoor")
                .name("Gate:Einfahrt:2")
                .id(11, "GATE")
                .rect(40.0, 0.9, 50.0, 1.2)
                .build(),
            product("IfcSlab")
                .name("Baustraße")
                .predefined("BASESLAB")
                .rect(40.0, 0.0, 50.0, 130.0)
                .z(0.0, 0.3)
                .build(),
            product("IfcSpatialZone")
                .name("Loading Zone A")
                .id(20, "LOADA")
                .rect(60.0, 20.0, 80.0, 40.0)
                .build(),
            product("IfcSpatialZone")
                .name("Parking")
                .id(21, "PARK")
                .rect(100.0, 10.0, 140.0, 40.0)
                .build(),
            product("IfcBuildingElementProxy")
                .name("Tower Crane:Liebherr 172 EC-B:312345")
                .object_type("Tower Crane")
                .id(30, "CRANE1")
                .classification("TE_30_10_10_89")
                .prop("Pset_CraneCommon", "JibRadius", PropertyValue::Real(30.0))
                .origin(105.0, 75.0, 0.0)
                .rect(103.0, 73.0, 107.0, 77.0)
                .build(),
            product("IfcBuildingElementProxy")
                .name("Site Hut:Container 20ft:401122")
                .rect(10.0, 100.0, 30.0, 120.0)
                .build(),
            // Covers 40 % of cell (2, 6) only: must not block it.
            product("IfcBuildingElementProxy")
                .name("Stockpile:Sand:1")
                .rect(20.0, 60.0, 24.0, 70.0)
                .build(),
            product("IfcBuildingElementProxy")
                .name("Mystery Box")
                .rect(180.0, 10.0, 181.0, 11.0)
                .build(),
        ]
    }

    fn build(products: &[Product]) -> SiteGrid {
        SiteGrid::build(products, &Rules::builtin(), &ImportOptions::default()).unwrap()
    }

    fn blocked(g: &SiteGrid, i: usize, j: usize) -> Option<Blocked> {
        g.layers.blocked[g.index(i, j)]
    }

    #[test]
    fn open_site_layers() {
        let g = build(&open_site());
        assert_eq!((g.width, g.height, g.origin), (20, 13, [0.0, 0.0]));
        // Fence row blocked except at the gate (column 4).
        for i in 0..20 {
            let want = if i == 4 { None } else { Some(Blocked::Fence) };
            assert_eq!(blocked(&g, i, 0), want, "column {i}");
        }
        // The hut covers 4 cells fully; the stockpile 40 % of one cell: free.
        for (i, j) in [(1, 10), (2, 10), (1, 11), (2, 11)] {
            assert_eq!(blocked(&g, i, j), Some(Blocked::Obstacle));
        }
        assert_eq!(blocked(&g, 2, 6), None);
        // The steep patch (40 %) is impassable; the flat ground gentle.
        let c = g.index(16, 9);
        assert!((g.layers.gradient[c].unwrap() - 40.0).abs() < 1e-6);
        assert_eq!(g.layers.blocked[c], Some(Blocked::TooSteep));
        assert!(g.layers.gradient[g.index(5, 5)].unwrap().abs() < 1e-9);
        // Roughness: road good, zones (paved / gravel) good, elsewhere normal.
        assert_eq!(g.layers.roughness[g.index(4, 6)], 1.0);
        assert_eq!(g.layers.roughness[g.index(6, 2)], 1.0);
        assert_eq!(g.layers.roughness[g.index(1, 6)], 5.0);
        // Step costs: 1 + 1 + 1 = 3 on the road, scaled by 10.
        let costs = g.step_costs(10);
        assert_eq!(costs[g.index(4, 6)], Some(30));
        assert_eq!(costs[g.index(1, 10)], None);
    }

    #[test]
    fn crane_penalty_field_has_the_formula_shape() {
        let g = build(&open_site());
        let crane = &g.danger_objects[0];
        assert_eq!(
            (crane.cell, crane.radius, crane.intensity),
            ([10, 7], 30.0, 10.0)
        );
        assert_eq!(g.layers.danger[g.index(10, 7)], 20.0);
        assert_eq!(g.layers.danger[g.index(11, 7)], 10.0);
        assert_eq!(g.layers.danger[g.index(12, 8)], 10.0 / 3.0);
        assert_eq!(g.layers.danger[g.index(10, 4)], 10.0 / 3.0);
        // Centre (105, 35) is 40 m away: outside the jib radius.
        assert_eq!(g.layers.danger[g.index(10, 3)], 0.0);
        let rec = g.mapping.iter().find(|m| m.global_id == "CRANE1").unwrap();
        assert_eq!(rec.rule.as_deref(), Some("crane-uniclass"));
        assert!(
            rec.why.contains("radius from Pset_CraneCommon.JibRadius"),
            "{}",
            rec.why
        );
    }

    #[test]
    fn logistic_points_and_access_cells() {
        let g = build(&open_site());
        let gate = g.point("gate").map(|p| p.role);
        assert_eq!(gate, None, "names match whole, not in part");
        let gate = g.point("GATE").unwrap();
        assert_eq!((gate.role, gate.access), (Role::Gate, [4, 0]));
        let load = g.point("loading zone a").unwrap();
        assert_eq!(load.role, Role::Loading);
        assert_eq!(load.cells, vec![[6, 2], [7, 2], [6, 3], [7, 3]]);
        // The centroid (70, 30) is a cell corner; ties go to the lowest index.
        assert_eq!(load.access, [6, 2]);
        let crane = g.point("CRANE1").unwrap();
        assert_eq!((crane.role, crane.access), (Role::Crane, [10, 7]));
        // Distinct cells for five machines at the loading zone: access, zone, then around.
        let reach = g.reachable();
        let cells = g.cells_for(load, 6, &HashSet::new(), &reach);
        assert_eq!(&cells[..4], &[[6, 2], [7, 2], [6, 3], [7, 3]]);
        assert_eq!(cells.len(), 6);
        let mut unique = cells.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), 6);
        let taken: HashSet<[u32; 2]> = [[6, 2]].into_iter().collect();
        assert_eq!(g.cells_for(load, 1, &taken, &reach), vec![[7, 2]]);
    }

    #[test]
    fn mapping_records_every_product() {
        let products = open_site();
        let g = build(&products);
        assert_eq!(g.mapping.len(), products.len());
        let mystery = g.mapping.iter().find(|m| m.name == "Mystery Box").unwrap();
        assert_eq!(mystery.role, None);
        assert!(
            mystery
                .warning
                .as_deref()
                .unwrap()
                .contains("unmapped proxy")
        );
        assert!(g.warnings.iter().any(|w| w.contains("Mystery Box")));
        let origin = g.mapping.iter().find(|m| m.name == "origin").unwrap();
        assert_eq!(
            (origin.role, origin.rule.as_deref()),
            (Some(Role::Ignore), Some("helper-proxy"))
        );
        let hut = g
            .mapping
            .iter()
            .find(|m| m.name.starts_with("Site Hut"))
            .unwrap();
        assert_eq!(hut.cells, vec![[1, 10], [2, 10], [1, 11], [2, 11]]);
    }

    use crate::site::layers::Blocked;
    use std::collections::HashSet;

    #[test]
    fn clear_errors_instead_of_panics() {
        let mut no_gate = open_site();
        no_gate.retain(|p| p.global_id != "GATE");
        match SiteGrid::build(&no_gate, &Rules::builtin(), &ImportOptions::default()) {
            Err(SiteError::NoGate { points }) => {
                assert!(points.contains("Loading Zone A"), "{points}")
            }
            other => panic!("expected NoGate, got {other:?}"),
        }
        // A store deep inside a big building: no free cell within reach.
        let mut walled = open_site();
        walled.push(
            product("IfcWall")
                .name("Block")
                .rect(120.0, 40.0, 200.0, 130.0)
                .build(),
        );
        walled.push(
            product("IfcSpatialZone")
                .name("Lager Nord")
                .id(40, "STORE")
                .rect(170.0, 100.0, 180.0, 110.0)
                .build(),
        );
        match SiteGrid::build(&walled, &Rules::builtin(), &ImportOptions::default()) {
            Err(SiteError::NoAccessCell { name, x, y, .. }) => {
                assert_eq!((name.as_str(), x, y), ("Lager Nord", 17, 10))
            }
            other => panic!("expected NoAccessCell, got {other:?}"),
        }
        let all_blocked = vec![
            product("IfcSite").rect(0.0, 0.0, 20.0, 20.0).build(),
            product("IfcWall").rect(-1.0, -1.0, 21.0, 21.0).build(),
        ];
        assert!(matches!(
            SiteGrid::build(&all_blocked, &Rules::builtin(), &ImportOptions::default()),
            Err(SiteError::NoFreeCells { n_cells: 4 })
        ));
        assert!(matches!(
            SiteGrid::build(&[], &Rules::builtin(), &ImportOptions::default()),
            Err(SiteError::EmptyExtent)
        ));
        // A model with only an unmapped proxy still gets a grid round it (and a warning).
        let lone = [product("IfcBuildingElementProxy")
            .name("Thing")
            .rect(0.0, 0.0, 5.0, 5.0)
            .build()];
        let g = SiteGrid::build(&lone, &Rules::builtin(), &ImportOptions::default()).unwrap();
        assert_eq!((g.width, g.height, g.warnings.len()), (3, 3, 2));
        let opts = ImportOptions {
            cell_size: Some(0.0),
            ..ImportOptions::default()
        };
        assert!(matches!(
            SiteGrid::build(&open_site(), &Rules::builtin(), &opts),
            Err(SiteError::BadCellSize(_))
        ));
    }

    #[test]
    fn overlapping_obstacles_are_counted_once_and_diagonal_fences_leave_no_gap() {
        // Two 6 m-wide boxes overlapping by 2 m inside one 10 m cell cover 40 %: not blocked,
        // although their areas sum to 60 %.
        let products = vec![
            product("IfcWall").rect(0.0, 0.0, 3.0, 10.0).build(),
            product("IfcWall").rect(1.0, 0.0, 4.0, 10.0).build(),
            product("IfcWall")
                .name("Zaun:diag")
                .polygon(&[(0.0, 20.0), (1.0, 19.0), (31.0, 49.0), (30.0, 50.0)])
                .build(),
            product("IfcSite").rect(0.0, 0.0, 50.0, 50.0).build(),
        ];
        let g = build(&products);
        assert_eq!(blocked(&g, 0, 0), None);
        for k in 0..3 {
            assert_eq!(
                blocked(&g, k, 2 + k),
                Some(Blocked::Fence),
                "cell ({k},{})",
                2 + k
            );
        }
        // 4-connected moves cannot cross the diagonal fence line.
        let free_above = (0..5)
            .flat_map(|j| (0..5).map(move |i| (i, j)))
            .filter(|&(i, j)| j > i + 2 && blocked(&g, i, j).is_none());
        assert!(free_above.count() > 0);
    }
}
