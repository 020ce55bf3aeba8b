//! Constraints on one agent, and the table the low level checks them against.
//!
//! A CBS node constrains each agent with the constraints on the path from the root to the node.
//! [`ConstraintTable`] answers "may the agent be in `cell` at `t`", "may it move `from → to`
//! arriving at `t`" and "may it end its path at `t`" in O(1), and knows the latest constrained time
//! step, after which the search may forget about time.

use super::CellId;
use super::hash::{FxMap, FxSet};

/// One constraint on one agent.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Constraint {
    /// The agent is not in `cell` at time `t`. On its own goal this forces a later final arrival.
    Vertex {
        /// The cell.
        cell: CellId,
        /// The time step.
        t: u32,
    },
    /// The agent does not move from `from` to `to` arriving at time `t`.
    Edge {
        /// Where the move starts.
        from: CellId,
        /// Where it ends.
        to: CellId,
        /// The arrival time.
        t: u32,
    },
    /// The agent's final arrival at its goal is after time `t` (target reasoning). Unlike a
    /// vertex constraint on the goal, the agent may still pass through its goal at `t`.
    FinishAfter {
        /// The latest time the final arrival may not happen at.
        t: u32,
    },
    /// The agent's final arrival at its goal is at time `t` or earlier (target reasoning).
    FinishBy {
        /// The latest final arrival.
        t: u32,
    },
    /// The agent is not in `cell` at any time `≥ t` (target reasoning: another agent sits there).
    Barrier {
        /// The cell.
        cell: CellId,
        /// The first forbidden time.
        t: u32,
    },
    /// The agent is not in `cell` at any time in `from ..= to` (corridor reasoning). On its own
    /// goal this forces a final arrival after `to`.
    Range {
        /// The cell.
        cell: CellId,
        /// The first forbidden time.
        from: u32,
        /// The last forbidden time.
        to: u32,
    },
}

/// The constraints of one agent, indexed for the low level.
#[derive(Clone, Debug, Default)]
pub(crate) struct ConstraintTable {
    vertex: FxSet<(CellId, u32)>,
    edge: FxSet<(CellId, CellId, u32)>,
    barrier: FxMap<CellId, u32>,
    /// Forbidden time ranges per cell (few per cell: a linear scan is fastest).
    ranges: FxMap<CellId, Vec<(u32, u32)>>,
    finish_by: Option<u32>,
    /// Latest time of a vertex constraint on the agent's goal or of a [`Constraint::FinishAfter`]:
    /// the final arrival comes after it.
    goal_blocked_until: Option<u32>,
    /// The latest time any constraint mentions; after it, only barriers remain, and they no
    /// longer change with time.
    latest: u32,
    goal: Option<CellId>,
    /// Cells with a vertex, barrier or range constraint: most cells the search meets have none,
    /// and one bit test spares it the three set lookups.
    cells: CellFilter,
    /// The arrival cells of the edge constraints, likewise.
    edge_cells: CellFilter,
}

/// A set of cells that may answer "maybe" for a cell not in it (1 024 bits, by cell index).
#[derive(Clone, Debug, Default)]
struct CellFilter([u64; 16]);

impl CellFilter {
    fn bit(cell: CellId) -> (usize, u64) {
        let i = cell.idx() % 1024;
        (i / 64, 1 << (i % 64))
    }

    fn insert(&mut self, cell: CellId) {
        let (word, bit) = CellFilter::bit(cell);
        self.0[word] |= bit;
    }

    fn may_contain(&self, cell: CellId) -> bool {
        let (word, bit) = CellFilter::bit(cell);
        self.0[word] & bit != 0
    }
}

impl ConstraintTable {
    /// Indexes `constraints` for an agent whose goal is `goal`.
    pub(crate) fn new(
        goal: CellId,
        constraints: impl IntoIterator<Item = Constraint>,
    ) -> ConstraintTable {
        let mut table = ConstraintTable {
            goal: Some(goal),
            ..ConstraintTable::default()
        };
        for constraint in constraints {
            table.add(constraint);
        }
        table
    }

    fn add(&mut self, constraint: Constraint) {
        match constraint {
            Constraint::Vertex { cell, t } => {
                self.vertex.insert((cell, t));
                self.cells.insert(cell);
                if Some(cell) == self.goal {
                    self.goal_blocked_until = Some(self.goal_blocked_until.map_or(t, |g| g.max(t)));
                }
                self.latest = self.latest.max(t);
            }
            Constraint::Edge { from, to, t } => {
                self.edge.insert((from, to, t));
                self.edge_cells.insert(to);
                self.latest = self.latest.max(t);
            }
            Constraint::FinishAfter { t } => {
                self.goal_blocked_until = Some(self.goal_blocked_until.map_or(t, |g| g.max(t)));
                self.latest = self.latest.max(t);
            }
            Constraint::FinishBy { t } => {
                self.finish_by = Some(self.finish_by.map_or(t, |f| f.min(t)));
                self.latest = self.latest.max(t);
            }
            Constraint::Barrier { cell, t } => {
                self.cells.insert(cell);
                let entry = self.barrier.entry(cell).or_insert(t);
                *entry = (*entry).min(t);
                self.latest = self.latest.max(t);
            }
            Constraint::Range { cell, from, to } => {
                self.cells.insert(cell);
                self.ranges.entry(cell).or_default().push((from, to));
                if Some(cell) == self.goal {
                    self.goal_blocked_until =
                        Some(self.goal_blocked_until.map_or(to, |g| g.max(to)));
                }
                self.latest = self.latest.max(to);
            }
        }
    }

    /// May the agent be in `cell` at time `t`?
    pub(crate) fn vertex_ok(&self, cell: CellId, t: u32) -> bool {
        if !self.cells.may_contain(cell) {
            return true;
        }
        if self.barrier.get(&cell).is_some_and(|&from| t >= from) {
            return false;
        }
        if !self.ranges.is_empty()
            && self
                .ranges
                .get(&cell)
                .is_some_and(|r| r.iter().any(|&(from, to)| (from..=to).contains(&t)))
        {
            return false;
        }
        self.vertex.is_empty() || !self.vertex.contains(&(cell, t))
    }

    /// May the agent move from `from` to `to` arriving at time `t`?
    pub(crate) fn edge_ok(&self, from: CellId, to: CellId, t: u32) -> bool {
        !self.edge_cells.may_contain(to) || !self.edge.contains(&(from, to, t))
    }

    /// May the agent, at its goal at time `t`, stay there for good (its final arrival)?
    pub(crate) fn can_finish(&self, t: u32) -> bool {
        self.goal_blocked_until.is_none_or(|g| t > g)
            && self.finish_by.is_none_or(|f| t <= f)
            && self.goal.and_then(|goal| self.barrier.get(&goal)).is_none()
    }

    /// The earliest final arrival allowed (after the last vertex constraint on the goal).
    pub(crate) fn earliest_finish(&self) -> u32 {
        self.goal_blocked_until.map_or(0, |g| g + 1)
    }

    /// The latest final arrival allowed, if any.
    pub(crate) fn finish_by(&self) -> Option<u32> {
        self.finish_by
    }

    /// Each barrier: the cell, and the first time the agent may not be there.
    pub(crate) fn barriers(&self) -> impl Iterator<Item = (CellId, u32)> + '_ {
        self.barrier.iter().map(|(&cell, &from)| (cell, from))
    }

    /// After this time step nothing depends on time any more.
    pub(crate) fn latest(&self) -> u32 {
        self.latest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_answers_each_kind_of_constraint() {
        let (goal, a, b) = (CellId(0), CellId(1), CellId(2));
        let table = ConstraintTable::new(
            goal,
            [
                Constraint::Vertex { cell: a, t: 3 },
                Constraint::Vertex { cell: goal, t: 5 },
                Constraint::Edge {
                    from: a,
                    to: b,
                    t: 2,
                },
                Constraint::Barrier { cell: b, t: 7 },
            ],
        );
        assert!(!table.vertex_ok(a, 3) && table.vertex_ok(a, 4));
        assert!(table.vertex_ok(b, 6) && !table.vertex_ok(b, 7) && !table.vertex_ok(b, 100));
        assert!(!table.edge_ok(a, b, 2) && table.edge_ok(b, a, 2));
        assert!(!table.can_finish(5) && table.can_finish(6));
        assert_eq!(table.latest(), 7);
        let bounded = ConstraintTable::new(goal, [Constraint::FinishBy { t: 4 }]);
        assert!(bounded.can_finish(4) && !bounded.can_finish(5));
        let late = ConstraintTable::new(goal, [Constraint::FinishAfter { t: 4 }]);
        assert!(late.vertex_ok(goal, 4) && !late.can_finish(4) && late.can_finish(5));
        assert_eq!(late.earliest_finish(), 5);
        let walled = ConstraintTable::new(goal, [Constraint::Barrier { cell: goal, t: 9 }]);
        assert!(!walled.can_finish(1));
        let ranged = ConstraintTable::new(
            goal,
            [
                Constraint::Range {
                    cell: a,
                    from: 2,
                    to: 4,
                },
                Constraint::Range {
                    cell: goal,
                    from: 0,
                    to: 6,
                },
            ],
        );
        assert!(ranged.vertex_ok(a, 1) && !ranged.vertex_ok(a, 2) && !ranged.vertex_ok(a, 4));
        assert!(ranged.vertex_ok(a, 5) && !ranged.vertex_ok(goal, 6) && ranged.can_finish(7));
        assert!(!ranged.can_finish(6) && ranged.latest() == 6);
    }
}
