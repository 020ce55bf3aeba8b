//! [`ConflictStats`]: where and between whom a search met conflicts, for heat maps.
//!
//! Built from a plan's [`Stats`]: the conflicts among the initial (independent) paths and the
//! conflicts the search split on while resolving them, each by cell (vertex, edge, target), by
//! machine and by pair of machines. Machines are named, cells are `[x, y]` grid cells.

use serde::Serialize;

use crate::plan::{ConflictTally, Stats};

/// Conflicts of one phase of the search, ready to draw.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct PhaseConflicts {
    /// Vertex conflicts (two machines in one cell at one time).
    pub vertex: u64,
    /// Edge conflicts (two machines swapping cells in one step).
    pub edge: u64,
    /// Conflicts with a machine sitting at its goal.
    pub target: u64,
    /// The cells with at least one conflict, in cell order (`y`, then `x`).
    pub cells: Vec<CellCount>,
    /// Every machine's conflicts, in fleet order (zero included).
    pub machines: Vec<MachineCount>,
    /// Every pair of machines that conflicted, in index order.
    pub pairs: Vec<PairCount>,
}

/// The conflicts at one cell, by type.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct CellCount {
    /// The cell `[x, y]`.
    pub cell: [u32; 2],
    /// Vertex conflicts.
    pub vertex: u64,
    /// Edge conflicts (counted at the cell the first machine enters).
    pub edge: u64,
    /// Target conflicts (counted at the goal cell).
    pub target: u64,
}

impl CellCount {
    /// All conflicts at the cell.
    pub fn total(&self) -> u64 {
        self.vertex + self.edge + self.target
    }
}

/// The conflicts one machine took part in.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct MachineCount {
    /// The machine's index in the fleet (the planner's agent index).
    pub index: usize,
    /// The machine's id.
    pub machine: String,
    /// Conflicts it took part in.
    pub conflicts: u64,
}

/// The conflicts between two machines.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct PairCount {
    /// The first machine's id (lower index).
    pub a: String,
    /// The second machine's id.
    pub b: String,
    /// Conflicts between them.
    pub conflicts: u64,
}

/// Both phases of one search.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ConflictStats {
    /// Conflicts among the initial, independently planned paths.
    pub initial: PhaseConflicts,
    /// Conflicts the search split on while resolving (one per expanded node).
    pub resolving: PhaseConflicts,
}

impl PhaseConflicts {
    fn from_tally(tally: &ConflictTally, names: &[String]) -> PhaseConflicts {
        let name = |i: usize| names.get(i).cloned().unwrap_or_else(|| format!("agent{i}"));
        PhaseConflicts {
            vertex: tally.vertex,
            edge: tally.edge,
            target: tally.target,
            cells: tally
                .by_cell
                .iter()
                .map(|(cell, c)| CellCount {
                    cell: [cell.x, cell.y],
                    vertex: c.vertex,
                    edge: c.edge,
                    target: c.target,
                })
                .filter(|c| c.total() > 0)
                .collect(),
            machines: (0..names.len())
                .map(|i| MachineCount {
                    index: i,
                    machine: name(i),
                    conflicts: tally.by_agent.get(i).copied().unwrap_or(0),
                })
                .collect(),
            pairs: tally
                .by_pair
                .iter()
                .map(|(&(a, b), &n)| PairCount {
                    a: name(a),
                    b: name(b),
                    conflicts: n,
                })
                .collect(),
        }
    }

    /// All conflicts of the phase.
    pub fn total(&self) -> u64 {
        self.vertex + self.edge + self.target
    }
}

impl ConflictStats {
    /// The statistics of a search, naming agent `i` `names[i]`.
    pub fn new(stats: &Stats, names: &[String]) -> ConflictStats {
        ConflictStats {
            initial: PhaseConflicts::from_tally(&stats.initial_conflicts, names),
            resolving: PhaseConflicts::from_tally(&stats.resolved_conflicts, names),
        }
    }

    /// Conflicts per cell over both phases, hottest first (ties in cell order).
    pub fn hotspots(&self) -> Vec<([u32; 2], u64)> {
        let mut by_cell: std::collections::BTreeMap<[u32; 2], u64> = Default::default();
        for c in self.initial.cells.iter().chain(&self.resolving.cells) {
            *by_cell.entry([c.cell[1], c.cell[0]]).or_default() += c.total();
        }
        let mut hot: Vec<([u32; 2], u64)> =
            by_cell.into_iter().map(|([y, x], n)| ([x, y], n)).collect();
        hot.sort_by(|a, b| b.1.cmp(&a.1).then((a.0[1], a.0[0]).cmp(&(b.0[1], b.0[0]))));
        hot
    }

    /// Conflicts per machine over both phases, in fleet order.
    pub fn per_machine(&self) -> Vec<u64> {
        self.initial
            .machines
            .iter()
            .zip(&self.resolving.machines)
            .map(|(a, b)| a.conflicts + b.conflicts)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{self, Agent, Cell, Grid, Instance, Options};

    #[test]
    fn a_head_on_corridor_is_one_hotspot_between_the_two_machines() {
        // Two machines swap ends of a corridor with one passing bay.
        let grid = Grid::from_ascii("#.#\n...\n#.#").unwrap();
        let agents = vec![
            Agent::new("east", Cell::new(0, 1), Cell::new(2, 1)),
            Agent::new("west", Cell::new(2, 1), Cell::new(0, 1)),
        ];
        let instance = Instance::new(grid, agents).unwrap();
        let plan = plan::solve(&instance, &Options::default()).unwrap();
        let names = vec!["east".to_string(), "west".to_string()];
        let stats = ConflictStats::new(&plan.stats, &names);
        assert!(stats.initial.total() > 0, "{stats:?}");
        assert_eq!(stats.initial.pairs.len(), 1);
        assert_eq!(stats.initial.pairs[0].a, "east");
        assert_eq!(stats.initial.machines.len(), 2);
        let per = stats.per_machine();
        assert_eq!(per[0], per[1], "each conflict counts for both machines");
        let hot = stats.hotspots();
        assert!(!hot.is_empty());
        assert!(hot.windows(2).all(|w| w[0].1 >= w[1].1), "{hot:?}");
        let cells_total: u64 = hot.iter().map(|h| h.1).sum();
        assert_eq!(cells_total, stats.initial.total() + stats.resolving.total());
    }
}
