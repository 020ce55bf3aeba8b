//! The report's input: plain, serialisable values, independent of the planner's own types.
//!
//! Coordinates are grid cells `[x, y]` with `x` to the east (columns) and `y` to the north (rows,
//! "y up"); cell `[0, 0]` is the south-west corner. Layer values are row-major from that corner:
//! index `y * width + x`.

use serde::{Deserialize, Serialize};

/// Everything the report shows, ready to draw.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReportData {
    /// The page's heading, e.g. `open_site.ifc — 20 machines`.
    pub title: String,
    /// The site grid and its layers.
    pub grid: GridView,
    /// The logistic points (stores, gates, cranes' pick-up areas …), labelled on the map.
    pub points: Vec<PointView>,
    /// The machines and their planned paths.
    pub machines: Vec<MachineView>,
    /// The local time of step 0, ISO 8601 without offset, e.g. `2027-03-01T07:00:00`.
    pub project_start: String,
    /// Where and between whom the planner met conflicts.
    pub conflicts: ConflictView,
    /// The layout changes the advisor measured.
    pub suggestions: Vec<SuggestionView>,
    /// Per-machine results, shown in the timetable.
    pub kpis: Vec<MachineKpi>,
    /// Headline figures as label and value, e.g. `("Sum of costs", "412.5 s")`, in display order.
    pub summary: Vec<(String, String)>,
}

/// The site grid: its size, where it sits in the world, and its weighted layers.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GridView {
    /// Number of columns (cells along x, east).
    pub width: u32,
    /// Number of rows (cells along y, north).
    pub height: u32,
    /// Edge length of one square cell, metres.
    pub cell_size_m: f64,
    /// World coordinates (engineering XY, metres) of the south-west corner of cell `[0, 0]`.
    pub origin: [f64; 2],
    /// The angle from the grid's +y axis to true north, degrees counter-clockwise (0: +y is north).
    pub north_deg: f64,
    /// The weighted layers, each drawn as a colour ramp on the map.
    pub layers: Vec<Layer>,
    /// `width × height` flags, row-major from the south-west corner: `true` where no machine may go.
    pub blocked: Vec<bool>,
    /// Why each blocked cell is blocked (`obstacle`, `fence`, `outside_site`, `no_terrain`,
    /// `too_steep`), in the same order; empty where free. May be empty as a whole (no reasons
    /// known): the map then draws every blocked cell alike.
    #[serde(default)]
    pub blocked_reason: Vec<String>,
    /// How cells come to be blocked, shown under the map: the obstacle cover share and the fence
    /// rule the import used.
    #[serde(default)]
    pub blocking_rules: String,
}

/// One weighted grid layer, e.g. roughness or danger.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Layer {
    /// Its name: `roughness`, `slope`, `safety`, `danger` or any other.
    pub name: String,
    /// The unit shown in the legend, e.g. `°` for slope; empty for dimensionless factors.
    pub unit: String,
    /// `width × height` values, row-major from the south-west corner; non-finite means "no data".
    pub values: Vec<f64>,
}

/// A logistic point: a named area machines start from or drive to.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointView {
    /// Its name, e.g. `Gate north`.
    pub name: String,
    /// What it is for, e.g. `gate`, `store`, `crane`.
    pub role: String,
    /// The cells it covers.
    pub cells: Vec<[u32; 2]>,
    /// The cell where machines enter and leave it.
    pub access: [u32; 2],
}

/// A machine and its plan.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MachineView {
    /// Its id from the fleet file, e.g. `EX-01`.
    pub id: String,
    /// Its kind, e.g. `excavator`.
    pub kind: String,
    /// Its priority from the fleet file (higher goes first).
    pub priority: i32,
    /// The cell it occupies at each plan step: `path[t]` is its cell at step `t`. After its last
    /// step it stays in its last cell.
    pub path: Vec<[u32; 2]>,
    /// The duration of one plan step for this machine, seconds.
    pub step_seconds: f64,
}

/// Conflict counts per cell and per machine.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ConflictView {
    /// Which search the counts come from, in a sentence (shown above the heat map; may be empty).
    #[serde(default)]
    pub source: String,
    /// The cells where at least one conflict was found (others count zero).
    pub cells: Vec<CellConflicts>,
    /// The conflicts each machine took part in.
    pub machines: Vec<MachineConflicts>,
}

/// The conflicts found at one cell.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CellConflicts {
    /// The cell.
    pub cell: [u32; 2],
    /// How many conflicts of each kind.
    pub counts: ConflictCounts,
}

/// The conflicts one machine took part in, by phase (the planner counts them per pair of
/// machines, without the type, so the per-machine figures carry no vertex/edge split).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MachineConflicts {
    /// The machine's id, as in [`MachineView::id`].
    pub machine: String,
    /// Conflicts among the initial, independently planned paths.
    pub initial: u32,
    /// Conflicts the search split on while resolving them.
    pub search: u32,
}

/// Conflict counts split by phase (the independent initial paths, or the whole search) and by
/// type (two machines in one cell, or two machines swapping cells).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ConflictCounts {
    /// Vertex conflicts among the initial, independently planned paths.
    pub initial_vertex: u32,
    /// Edge (swap) conflicts among the initial paths.
    pub initial_edge: u32,
    /// Vertex conflicts met while the search resolved them (all nodes expanded).
    pub search_vertex: u32,
    /// Edge conflicts met during the search.
    pub search_edge: u32,
}

/// One layout change the advisor measured by re-planning.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SuggestionView {
    /// What to do and where, e.g. `Improve ground at (16,9)–(17,9)`.
    pub title: String,
    /// Why, in one sentence a coordinator reads aloud at the site meeting.
    pub sentence: String,
    /// The cells the change is about; highlighted on the map on request.
    pub cells: Vec<[u32; 2]>,
    /// The measured effects.
    pub effects: Vec<Effect>,
    /// The GUID of the BCF topic carrying this suggestion in `suggestions.bcfzip`.
    pub bcf_topic_guid: String,
}

/// One measured effect of a suggestion, e.g. makespan before and after.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Effect {
    /// What was measured, e.g. `Makespan`.
    pub label: String,
    /// The value with the current layout.
    pub before: f64,
    /// The value with the change applied.
    pub after: f64,
    /// Its unit, e.g. `s`.
    pub unit: String,
    /// Whether a decrease is an improvement (true for times, costs and conflicts).
    pub lower_is_better: bool,
}

/// The results of one machine's plan.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MachineKpi {
    /// The machine's id, as in [`MachineView::id`].
    pub machine: String,
    /// The distance driven, metres.
    pub distance_m: f64,
    /// The time spent moving, seconds.
    pub travel_s: f64,
    /// The time spent waiting for others, seconds.
    pub waiting_s: f64,
    /// The path's cost in the planner's weights.
    pub cost: f64,
    /// The local arrival time at its goal, ISO 8601 without offset.
    pub arrival: String,
}

impl ReportData {
    /// Checks that the data is consistent: layer sizes match the grid, every cell lies on the
    /// grid, step durations are positive and KPIs and conflicts name known machines.
    ///
    /// # Errors
    /// A sentence naming the first inconsistency (which layer, machine, step or suggestion).
    pub fn check(&self) -> Result<(), String> {
        let grid = &self.grid;
        let n_cells = grid.width as usize * grid.height as usize;
        if n_cells == 0 {
            return Err(format!(
                "the grid is empty ({} × {})",
                grid.width, grid.height
            ));
        }
        if !(grid.cell_size_m.is_finite() && grid.cell_size_m > 0.0) {
            return Err(format!("cell size {} m is not positive", grid.cell_size_m));
        }
        if grid.blocked.len() != n_cells {
            return Err(format!(
                "the blocked layer has {} cells, the grid {n_cells}",
                grid.blocked.len()
            ));
        }
        if !grid.blocked_reason.is_empty() && grid.blocked_reason.len() != n_cells {
            return Err(format!(
                "the blocked reasons cover {} cells, the grid {n_cells}",
                grid.blocked_reason.len()
            ));
        }
        if let Some(layer) = grid.layers.iter().find(|l| l.values.len() != n_cells) {
            return Err(format!(
                "layer {:?} has {} values, the grid {n_cells} cells",
                layer.name,
                layer.values.len()
            ));
        }
        let off_grid = |what: String, cells: &mut dyn Iterator<Item = &[u32; 2]>| {
            for c in cells {
                if c[0] >= grid.width || c[1] >= grid.height {
                    return Err(format!(
                        "{what}: cell ({}, {}) lies outside the {} × {} grid",
                        c[0], c[1], grid.width, grid.height
                    ));
                }
            }
            Ok(())
        };
        for point in &self.points {
            off_grid(
                format!("logistic point {:?}", point.name),
                &mut point.cells.iter().chain([&point.access]),
            )?;
        }
        for (index, machine) in self.machines.iter().enumerate() {
            if self.machines[..index].iter().any(|m| m.id == machine.id) {
                return Err(format!("machine id {:?} appears twice", machine.id));
            }
            off_grid(
                format!("machine {:?}", machine.id),
                &mut machine.path.iter(),
            )?;
            if !(machine.step_seconds.is_finite() && machine.step_seconds > 0.0) {
                return Err(format!(
                    "machine {:?}: step duration {} s is not positive",
                    machine.id, machine.step_seconds
                ));
            }
        }
        off_grid(
            "conflict heat map".into(),
            &mut self.conflicts.cells.iter().map(|c| &c.cell),
        )?;
        for suggestion in &self.suggestions {
            off_grid(
                format!("suggestion {:?}", suggestion.title),
                &mut suggestion.cells.iter(),
            )?;
        }
        let known = |id: &str| self.machines.iter().any(|m| m.id == id);
        let named = self.kpis.iter().map(|k| (&k.machine, "KPI row")).chain(
            self.conflicts
                .machines
                .iter()
                .map(|c| (&c.machine, "conflict count")),
        );
        for (id, what) in named {
            if !known(id) {
                return Err(format!("{what} for unknown machine {id:?}"));
            }
        }
        Ok(())
    }
}
