//! The stage files between the pipeline's stages: `plan.json` ([`PlanFile`], written and read)
//! and `advice.json` ([`AdviceFile`], read back for the exports). docs/formats.md documents both.
//!
//! Invariant: a [`PlanFile`] lists one machine per trip of its fleet, in fleet order, with its
//! full path; [`PlanFile::check_against`] refuses a plan.json that does not match the fleet.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::PipelineError;
use crate::advise::{self, Advice, CellEdit, Change};
use crate::plan::{self, Cell, ConflictTally, Instance};
use crate::site::{Fleet, SiteGrid, Trip};

/// The name of the plan file in a stage directory.
pub const PLAN_FILE: &str = "plan.json";
/// The name of the advice file in a stage directory.
pub const ADVICE_FILE: &str = "advice.json";
/// The name of the heat-map file in a stage directory.
pub const CONFLICTS_FILE: &str = "conflicts.json";
/// The `format` of plan.json and replan.json.
pub const PLAN_FORMAT: &str = "sitefleet-plan";
/// The `version` of plan.json and replan.json this code writes and reads.
pub const PLAN_VERSION: u32 = 1;

/// `plan.json` (and `replan.json`, which adds `event` and `outcome`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanFile {
    /// [`PLAN_FORMAT`].
    pub format: String,
    /// [`PLAN_VERSION`].
    pub version: u32,
    /// The model the grid came from, when the planner knew it (`sitefleet run` does).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// The fleet file planned.
    pub fleet: String,
    /// grid.json's `cost_scale`.
    pub cost_scale: u32,
    /// How the plan was found ([`super::solver_name`], or `hold and resume` for a replan).
    pub solver: String,
    /// Whether the sum of costs is proven optimal.
    pub optimal: bool,
    /// In step-cost units: divide by `cost_scale` for the grid's cost.
    pub sum_of_costs: u64,
    /// A proven lower bound on the optimal sum of costs, step-cost units.
    pub lower_bound: u64,
    /// The latest arrival, in steps.
    pub makespan: usize,
    /// Seconds the planner took.
    pub planning_s: f64,
    /// When the plan was made (RFC 3339, UTC); the BCF topics are dated with it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planned_at: Option<String>,
    /// Machines the real-time planner planned after the others, with the reason.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub held_back: Vec<HeldBack>,
    /// The search's statistics and conflict counts (the report's heat map).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stats: Option<PlanStats>,
    /// One per machine, in fleet order.
    pub machines: Vec<MachinePlan>,
    /// replan.json only: what happened.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub event: Option<serde_json::Value>,
    /// replan.json only: how the fleet goes on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outcome: Option<serde_json::Value>,
}

/// One machine of plan.json.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MachinePlan {
    /// The fleet file's id.
    pub id: String,
    /// Its kind.
    pub kind: String,
    /// Its priority (the weight of its cost).
    pub priority: u32,
    /// The logistic point it leaves.
    pub from: String,
    /// The logistic point it goes to.
    pub to: String,
    /// Its start cell.
    pub start: [u32; 2],
    /// Its goal cell.
    pub goal: [u32; 2],
    /// `priority × Σ step_cost(cells[t])` for `t = 1 ..= arrival`.
    pub cost: u64,
    /// The step it arrives (`cells.len() - 1`).
    pub arrival: usize,
    /// `cells[t]` = `[column, row]` at time step `t`, up to the final arrival.
    pub cells: Vec<[u32; 2]>,
    /// replan.json only: `planned`, `rerouted`, `midway`, `held`, `broken_down`,
    /// `waiting_for_human`, `arrived`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub status: Option<String>,
}

/// A machine planned after the others.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeldBack {
    /// Its id.
    pub machine: String,
    /// Why, in a sentence.
    pub reason: String,
}

/// What the search did: its effort and the conflicts it met.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanStats {
    /// CT nodes expanded.
    pub nodes_expanded: u64,
    /// CT nodes generated.
    pub nodes_generated: u64,
    /// Low-level searches.
    pub low_level_calls: u64,
    /// States the low level expanded.
    pub low_level_expansions: u64,
    /// Conflicts among the initial, independently planned paths.
    pub initial: PhaseConflictCounts,
    /// Conflicts the search split on while resolving them.
    pub resolving: PhaseConflictCounts,
}

/// The conflicts of one phase of the search.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseConflictCounts {
    /// Two machines in one cell at one time.
    pub vertex: u64,
    /// Two machines swapping cells in one step.
    pub edge: u64,
    /// A machine driving through one parked at its goal.
    pub target: u64,
    /// Every cell with a conflict, in row order.
    pub cells: Vec<CellConflictCount>,
    /// Conflicts per machine, in fleet order (each conflict counts for both machines).
    pub machines: Vec<u64>,
}

/// The conflicts at one cell.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellConflictCount {
    /// The cell `[x, y]`.
    pub cell: [u32; 2],
    /// Vertex conflicts here.
    pub vertex: u64,
    /// Edge conflicts counted here.
    pub edge: u64,
    /// Target conflicts here.
    pub target: u64,
}

impl PhaseConflictCounts {
    fn new(tally: &ConflictTally) -> PhaseConflictCounts {
        PhaseConflictCounts {
            vertex: tally.vertex,
            edge: tally.edge,
            target: tally.target,
            cells: tally
                .by_cell
                .iter()
                .map(|(c, n)| CellConflictCount {
                    cell: [c.x, c.y],
                    vertex: n.vertex,
                    edge: n.edge,
                    target: n.target,
                })
                .collect(),
            machines: tally.by_agent.clone(),
        }
    }

    /// All conflicts of the phase.
    pub fn total(&self) -> u64 {
        self.vertex + self.edge + self.target
    }
}

impl PlanStats {
    /// The statistics of a search.
    pub fn new(stats: &plan::Stats) -> PlanStats {
        PlanStats {
            nodes_expanded: stats.nodes_expanded,
            nodes_generated: stats.nodes_generated,
            low_level_calls: stats.low_level_calls,
            low_level_expansions: stats.low_level_expansions,
            initial: PhaseConflictCounts::new(&stats.initial_conflicts),
            resolving: PhaseConflictCounts::new(&stats.resolved_conflicts),
        }
    }
}

impl PlanFile {
    /// The document for `paths` (one per trip of `fleet` on `grid`, as `instance` plans them):
    /// machines, costs and makespan. The solver fields are left for the caller: `solver` empty,
    /// `optimal` false, `lower_bound` and `planning_s` 0, no statistics; `planned_at` is now.
    pub fn new(
        grid: &SiteGrid,
        fleet: &Fleet,
        trips: &[Trip],
        instance: &Instance,
        paths: &[Vec<Cell>],
    ) -> PlanFile {
        let machines: Vec<MachinePlan> = trips
            .iter()
            .zip(paths)
            .enumerate()
            .map(|(i, (trip, path))| {
                let machine = &fleet.machines[trip.machine];
                MachinePlan {
                    id: machine.id.clone(),
                    kind: machine.kind.clone(),
                    priority: machine.priority,
                    from: grid.points[trip.from_point].name.clone(),
                    to: grid.points[trip.to_point].name.clone(),
                    start: trip.start,
                    goal: trip.goal,
                    cost: path_cost(instance, i, path),
                    arrival: path.len().saturating_sub(1),
                    cells: path.iter().map(|c| [c.x, c.y]).collect(),
                    status: None,
                }
            })
            .collect();
        PlanFile {
            format: PLAN_FORMAT.into(),
            version: PLAN_VERSION,
            model: None,
            fleet: fleet.path.display().to_string(),
            cost_scale: grid.cost_scale,
            solver: String::new(),
            optimal: false,
            sum_of_costs: machines.iter().map(|m| m.cost).sum(),
            lower_bound: 0,
            makespan: machines.iter().map(|m| m.arrival).max().unwrap_or(0),
            planning_s: 0.0,
            planned_at: time::OffsetDateTime::now_utc()
                .replace_nanosecond(0)
                .ok()
                .and_then(|t| {
                    t.format(&time::format_description::well_known::Rfc3339)
                        .ok()
                }),
            held_back: Vec::new(),
            stats: None,
            machines,
            event: None,
            outcome: None,
        }
    }

    /// The document of a finished plan: [`PlanFile::new`] plus the solver, bound, time, held-back
    /// machines and statistics.
    pub fn planned(
        grid: &SiteGrid,
        fleet: &Fleet,
        trips: &[Trip],
        instance: &Instance,
        planned: &super::Planned,
    ) -> PlanFile {
        let plan = &planned.plan;
        let mut file = PlanFile::new(grid, fleet, trips, instance, &plan.paths);
        file.solver = super::solver_name(plan.is_optimal, file.sum_of_costs, plan.lower_bound);
        file.optimal = plan.is_optimal;
        file.lower_bound = plan.lower_bound;
        file.planning_s = planned.planning_s;
        file.held_back = planned
            .held_back
            .iter()
            .map(|(agent, reason)| HeldBack {
                machine: file.machines[*agent].id.clone(),
                reason: reason.clone(),
            })
            .collect();
        file.stats = Some(PlanStats::new(&plan.stats));
        file
    }

    /// The file as pretty JSON.
    pub fn to_json(&self) -> String {
        // Plain data (strings, integers, finite floats) always serialises.
        serde_json::to_string_pretty(self).expect("a plan file is plain serialisable data")
    }

    /// Reads a plan.json (or replan.json) from text, checking its format and version; `path`
    /// names it in errors.
    ///
    /// # Errors
    /// [`PipelineError::Invalid`] when it is not a plan file of this version.
    pub fn parse(text: &str, path: &Path) -> Result<PlanFile, PipelineError> {
        let file: PlanFile = serde_json::from_str(text)
            .map_err(|e| PipelineError::invalid(path, format!("not a {PLAN_FORMAT} file: {e}")))?;
        if file.format != PLAN_FORMAT || file.version != PLAN_VERSION {
            return Err(PipelineError::invalid(
                path,
                format!(
                    "format {:?} version {}, expected {PLAN_FORMAT:?} version {PLAN_VERSION}",
                    file.format, file.version
                ),
            ));
        }
        Ok(file)
    }

    /// Reads a plan.json (or replan.json) file.
    ///
    /// # Errors
    /// [`PipelineError::Read`] when it cannot be read, else as [`PlanFile::parse`].
    pub fn load(path: &Path) -> Result<PlanFile, PipelineError> {
        let text = std::fs::read_to_string(path).map_err(|source| PipelineError::Read {
            path: path.to_path_buf(),
            hint: "run `sitefleet plan` first",
            source,
        })?;
        PlanFile::parse(&text, path)
    }

    /// Checks that the file plans exactly `trips` of `fleet` on `grid`: the same machines in the
    /// same order, each path from its start to its goal inside the grid.
    ///
    /// # Errors
    /// [`PipelineError::Invalid`] naming the first mismatch and how to fix it.
    pub fn check_against(
        &self,
        path: &Path,
        grid: &SiteGrid,
        fleet: &Fleet,
        trips: &[Trip],
    ) -> Result<(), PipelineError> {
        let again = "; re-run `sitefleet plan`";
        if self.machines.len() != trips.len() {
            return Err(PipelineError::invalid(
                path,
                format!(
                    "{} machines, but the fleet {} has {}{again}",
                    self.machines.len(),
                    fleet.path.display(),
                    trips.len()
                ),
            ));
        }
        if self.cost_scale != grid.cost_scale {
            return Err(PipelineError::invalid(
                path,
                format!(
                    "cost_scale {}, but grid.json has {}{again}",
                    self.cost_scale, grid.cost_scale
                ),
            ));
        }
        for (m, trip) in self.machines.iter().zip(trips) {
            let id = &fleet.machines[trip.machine].id;
            if &m.id != id {
                return Err(PipelineError::invalid(
                    path,
                    format!("lists machine {:?} where the fleet has {id:?}{again}", m.id),
                ));
            }
            let inside = m
                .cells
                .iter()
                .all(|&[x, y]| (x as usize) < grid.width && (y as usize) < grid.height);
            if m.cells.first() != Some(&trip.start) || m.cells.last() != Some(&trip.goal) || !inside
            {
                return Err(PipelineError::invalid(
                    path,
                    format!(
                        "machine {id}'s cells do not lead from its start {:?} to its goal {:?} inside the {} x {} grid{again}",
                        trip.start, trip.goal, grid.width, grid.height
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Agent `agent`'s cost along `path`: its priority × the cost of every cell entered or stayed
/// in after time 0 (a path that does not reach the goal costs what it has driven so far).
pub fn path_cost(instance: &Instance, agent: usize, path: &[Cell]) -> u64 {
    let grid = instance.grid();
    let priority = u64::from(instance.agents()[agent].priority);
    path.iter()
        .skip(1)
        .filter_map(|&c| grid.id(c).and_then(|id| grid.cost(id)))
        .map(|cost| priority * u64::from(cost))
        .sum()
}

/// Writes `advice.json` and `conflicts.json` for `advice` on `grid` into `dir`, atomically, and
/// returns the advice as read back from the text written (what the exports use).
///
/// # Errors
/// [`PipelineError::Export`] when a file cannot be written.
pub fn write_advice(
    dir: &Path,
    advice: &Advice,
    grid: &SiteGrid,
) -> Result<(AdviceFile, Vec<std::path::PathBuf>), PipelineError> {
    let text = advise::advice_json(advice);
    let path = dir.join(ADVICE_FILE);
    crate::export::write_atomic(&path, text.as_bytes())?;
    let conflicts = dir.join(CONFLICTS_FILE);
    crate::export::write_atomic(
        &conflicts,
        advise::conflicts_json(&advice.conflicts, grid.width as u32, grid.height as u32).as_bytes(),
    )?;
    Ok((AdviceFile::parse(&text, &path)?, vec![path, conflicts]))
}

/// What the exports read of `advice.json`: the mode, the budget and the suggestions (the
/// advisor's other keys are ignored here).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct AdviceFile {
    /// `1`.
    pub version: u32,
    /// How every measurement planned.
    pub mode: String,
    /// The budget of expanded CT nodes per measurement.
    pub max_expansions: u64,
    /// The kept changes, best first.
    pub suggestions: Vec<SuggestionFile>,
    /// Where and between whom the advisor's baseline search met conflicts.
    pub conflicts: AdviceConflicts,
}

/// advice.json's `conflicts`: the baseline search's conflicts by phase.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct AdviceConflicts {
    /// Among the initial, independently planned paths.
    pub initial: AdvicePhase,
    /// Split on while resolving.
    pub resolving: AdvicePhase,
}

/// One phase of advice.json's `conflicts`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct AdvicePhase {
    /// Vertex conflicts.
    pub vertex: u64,
    /// Edge conflicts.
    pub edge: u64,
    /// Target conflicts.
    pub target: u64,
    /// Per cell.
    pub cells: Vec<CellConflictCount>,
    /// Per machine.
    pub machines: Vec<AdviceMachineCount>,
}

/// One machine's conflicts in advice.json.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct AdviceMachineCount {
    /// Its index in the fleet.
    pub index: usize,
    /// The conflicts it took part in.
    pub conflicts: u64,
}

impl AdvicePhase {
    /// The phase as plan.json counts one.
    pub fn counts(&self) -> PhaseConflictCounts {
        let n = self.machines.iter().map(|m| m.index + 1).max().unwrap_or(0);
        let mut machines = vec![0; n];
        for m in &self.machines {
            machines[m.index] += m.conflicts;
        }
        PhaseConflictCounts {
            vertex: self.vertex,
            edge: self.edge,
            target: self.target,
            cells: self.cells.clone(),
            machines,
        }
    }
}

/// One suggestion of advice.json.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct SuggestionFile {
    /// Its stable id.
    pub id: String,
    /// `improve_ground`, `open_obstacle`, `move_access` or `remove_machine`.
    pub kind: String,
    /// What to do and where.
    pub title: String,
    /// Why and what it buys, one sentence.
    pub sentence: String,
    /// The cells it is about.
    pub cells: Vec<[u32; 2]>,
    /// The IFC products covering or nearest the cells.
    pub elements: Vec<ElementFile>,
    /// The layout change (`None` for a machine removal).
    pub change: Option<ChangeFile>,
    /// The baseline's numbers.
    pub before: MeasurementFile,
    /// The numbers with the change.
    pub after: MeasurementFile,
    /// The measured gain.
    pub gain: GainFile,
    /// The baseline's fleet cost of the machines both plans serve, planner units.
    pub kept_cost_before: u64,
}

/// An IFC product of a suggestion.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct ElementFile {
    /// Its GlobalId.
    pub global_id: String,
}

/// A measurement of advice.json.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct MeasurementFile {
    /// CT nodes expanded.
    pub nodes_expanded: u64,
    /// Low-level expansions (`None`: unsolved).
    pub low_level_expansions: Option<u64>,
    /// Sum of costs in planner units (`None`: unsolved).
    pub soc: Option<u64>,
    /// Initial conflicts (`None`: unsolved).
    pub initial_conflicts: Option<u64>,
    /// Wall-clock seconds.
    pub planning_s: f64,
}

/// A suggestion's gain.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub struct GainFile {
    /// The ranking score.
    pub score: f64,
}

/// A suggestion's layout change as advice.json writes it (`kind`-tagged), to re-apply.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ChangeFile {
    /// Better ground in some cells.
    ImproveGround {
        /// `{cell, roughness, slope}` per cell.
        edits: Vec<EditFile>,
    },
    /// Obstacle cells opened.
    OpenObstacle {
        /// `{cell, roughness, slope}` per cell.
        edits: Vec<EditFile>,
        /// The movable products' GlobalIds.
        products: Vec<String>,
    },
    /// A logistic point's access cell moved.
    MoveAccess {
        /// The point's index in grid.json's `logistic_points`.
        point: usize,
        /// The old access cell.
        from: [u32; 2],
        /// The new one.
        to: [u32; 2],
    },
}

/// One cell's new ground.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub struct EditFile {
    /// The cell.
    pub cell: [u32; 2],
    /// Its new roughness.
    pub roughness: f64,
    /// Its new slope.
    pub slope: f64,
}

impl ChangeFile {
    /// The advisor's change, to apply to the grid.
    pub fn to_change(&self) -> Change {
        let edits = |e: &[EditFile]| {
            e.iter()
                .map(|e| CellEdit {
                    cell: e.cell,
                    roughness: e.roughness,
                    slope: e.slope,
                })
                .collect()
        };
        match self {
            ChangeFile::ImproveGround { edits: e } => Change::ImproveGround { edits: edits(e) },
            ChangeFile::OpenObstacle { edits: e, products } => Change::OpenObstacle {
                edits: edits(e),
                products: products.clone(),
            },
            ChangeFile::MoveAccess { point, from, to } => Change::MoveAccess {
                point: *point,
                from: *from,
                to: *to,
            },
        }
    }
}

impl AdviceFile {
    /// Reads advice.json from text; `path` names it in errors.
    ///
    /// # Errors
    /// [`PipelineError::Invalid`] when it is not an advice file of version 1.
    pub fn parse(text: &str, path: &Path) -> Result<AdviceFile, PipelineError> {
        let file: AdviceFile = serde_json::from_str(text)
            .map_err(|e| PipelineError::invalid(path, format!("not an advice.json: {e}")))?;
        if file.version != advise::ADVICE_JSON_VERSION {
            return Err(PipelineError::invalid(
                path,
                format!(
                    "version {}, expected {}",
                    file.version,
                    advise::ADVICE_JSON_VERSION
                ),
            ));
        }
        Ok(file)
    }

    /// Reads an advice.json file.
    ///
    /// # Errors
    /// [`PipelineError::Read`] when it cannot be read, else as [`AdviceFile::parse`].
    pub fn load(path: &Path) -> Result<AdviceFile, PipelineError> {
        let text = std::fs::read_to_string(path).map_err(|source| PipelineError::Read {
            path: path.to_path_buf(),
            hint: "run `sitefleet advise` first",
            source,
        })?;
        AdviceFile::parse(&text, path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_files_round_trip_and_check_their_version() {
        let file = PlanFile {
            format: PLAN_FORMAT.into(),
            version: PLAN_VERSION,
            model: Some("site.ifc".into()),
            fleet: "site.fleet.toml".into(),
            cost_scale: 10,
            solver: "CBS, optimal".into(),
            optimal: true,
            sum_of_costs: 30,
            lower_bound: 30,
            makespan: 2,
            planning_s: 0.123_456_789,
            planned_at: Some("2027-03-01T06:00:00Z".into()),
            held_back: vec![HeldBack {
                machine: "DT-01".into(),
                reason: "planned after the others".into(),
            }],
            stats: Some(PlanStats {
                nodes_expanded: 3,
                initial: PhaseConflictCounts {
                    vertex: 1,
                    cells: vec![CellConflictCount {
                        cell: [1, 0],
                        vertex: 1,
                        ..CellConflictCount::default()
                    }],
                    machines: vec![1],
                    ..PhaseConflictCounts::default()
                },
                ..PlanStats::default()
            }),
            machines: vec![MachinePlan {
                id: "DT-01".into(),
                kind: "dump_truck".into(),
                priority: 1,
                from: "Gate".into(),
                to: "Store".into(),
                start: [0, 0],
                goal: [2, 0],
                cost: 30,
                arrival: 2,
                cells: vec![[0, 0], [1, 0], [2, 0]],
                status: None,
            }],
            event: None,
            outcome: None,
        };
        let path = Path::new("plan.json");
        assert_eq!(PlanFile::parse(&file.to_json(), path).unwrap(), file);
        let old = file.to_json().replace("\"version\": 1", "\"version\": 2");
        let err = PlanFile::parse(&old, path).unwrap_err();
        assert!(err.to_string().contains("version 2, expected"), "{err}");
    }

    #[test]
    fn advice_changes_read_back_as_the_advisors() {
        let text = r#"{"kind": "move_access", "point": 2, "from": [1, 2], "to": [3, 4]}"#;
        let change: ChangeFile = serde_json::from_str(text).unwrap();
        assert_eq!(
            change.to_change(),
            Change::MoveAccess {
                point: 2,
                from: [1, 2],
                to: [3, 4]
            }
        );
        let ground = Change::ImproveGround {
            edits: vec![CellEdit {
                cell: [5, 6],
                roughness: 1.0,
                slope: 5.0,
            }],
        };
        let written = serde_json::to_string(&ground).unwrap();
        let back: ChangeFile = serde_json::from_str(&written).unwrap();
        assert_eq!(back.to_change(), ground);
    }
}
