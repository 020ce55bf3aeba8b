//! [`Suggestion`]: one measured change, with the words and numbers a coordinator needs.

use serde::Serialize;

use super::change::Change;
use super::measure::{Gain, Measurement};

/// What kind of change a suggestion asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SuggestionKind {
    /// Improve the ground of some cells to match their surroundings.
    ImproveGround,
    /// Move a movable site facility off some cells.
    OpenObstacle,
    /// Move a logistic point's access cell.
    MoveAccess,
    /// Take one machine out of the fleet.
    RemoveMachine,
}

impl SuggestionKind {
    /// The id prefix and the kind in words.
    pub fn as_str(self) -> &'static str {
        match self {
            SuggestionKind::ImproveGround => "improve_ground",
            SuggestionKind::OpenObstacle => "open_obstacle",
            SuggestionKind::MoveAccess => "move_access",
            SuggestionKind::RemoveMachine => "remove_machine",
        }
    }

    /// The kind of a layout change.
    pub fn of(change: &Change) -> SuggestionKind {
        match change {
            Change::ImproveGround { .. } => SuggestionKind::ImproveGround,
            Change::OpenObstacle { .. } => SuggestionKind::OpenObstacle,
            Change::MoveAccess { .. } => SuggestionKind::MoveAccess,
        }
    }
}

/// An IFC product near a suggestion's cells.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Element {
    /// Its GlobalId.
    pub global_id: String,
    /// Its IFC class.
    pub class: String,
    /// Its name, empty when it has none.
    pub name: String,
}

/// What taking a machine out costs in productivity.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Productivity {
    /// The machine's id.
    pub machine: String,
    /// Its trip, `from → to`.
    pub trip: String,
    /// Machines served before and after.
    pub machines_before: usize,
    /// Machines served after.
    pub machines_after: usize,
    /// Its cost in the baseline plan, in cost units (`cost_scale` divided out).
    pub trip_cost: f64,
}

/// One change the advisor measured and recommends.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Suggestion {
    /// A stable id from the kind and the first cell (or machine), e.g. `improve_ground-16-9`.
    pub id: String,
    /// What kind of change.
    pub kind: SuggestionKind,
    /// What to do and where, e.g. `Improve ground at cells (16,9)–(17,9): conflict hotspot`.
    pub title: String,
    /// Why and what it measurably buys, one sentence.
    pub sentence: String,
    /// Why this change was proposed (the hotspot, the products involved).
    pub why: String,
    /// The cells the suggestion is about, `[x, y]`.
    pub cells: Vec<[u32; 2]>,
    /// The hotspot that prompted it (empty for machine removals).
    pub hotspot: Vec<[u32; 2]>,
    /// Conflicts counted in the hotspot (for a machine: the conflicts it took part in).
    pub hotspot_conflicts: u64,
    /// The IFC products covering or nearest the cells.
    pub elements: Vec<Element>,
    /// The layout change, to re-apply with [`Change::apply`] (`None` for machine removals).
    pub change: Option<Change>,
    /// The machine to remove, by fleet index (`None` for layout changes).
    pub remove_machine: Option<usize>,
    /// The productivity cost of a machine removal.
    pub productivity: Option<Productivity>,
    /// The baseline's numbers.
    pub before: Measurement,
    /// The numbers with the change applied.
    pub after: Measurement,
    /// The measured gain, which ranks the suggestions.
    pub gain: Gain,
    /// The baseline's fleet cost of the machines both plans serve, planner units.
    pub kept_cost_before: u64,
}

/// `(x,y)`.
pub(crate) fn cell_text(c: [u32; 2]) -> String {
    format!("({},{})", c[0], c[1])
}

/// Cells as `(16,9)–(17,9)` for two, listed for more.
pub(crate) fn cells_text(cells: &[[u32; 2]]) -> String {
    match cells {
        [] => String::new(),
        [a] => cell_text(*a),
        [a, b] => format!("{}–{}", cell_text(*a), cell_text(*b)),
        more => more
            .iter()
            .map(|&c| cell_text(c))
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// The measured effect in words: CT nodes, low-level expansions, planning time and fleet cost.
pub(crate) fn effect_text(
    before: &Measurement,
    after: &Measurement,
    kept_cost_before: u64,
    scale: f64,
) -> String {
    let nodes = if before.solved {
        format!(
            "CT nodes {} → {}",
            before.nodes_expanded, after.nodes_expanded
        )
    } else {
        format!(
            "CT nodes > {} (unsolved within the budget) → {}",
            before.nodes_expanded, after.nodes_expanded
        )
    };
    let mut parts = vec![nodes];
    if let (Some(b), Some(a)) = (before.low_level_expansions, after.low_level_expansions) {
        parts.push(format!("low-level expansions {b} → {a}"));
    }
    parts.push(format!(
        "planning {:.3} s → {:.3} s",
        before.planning_s, after.planning_s
    ));
    if let (true, Some(soc)) = (before.solved && kept_cost_before > 0, after.soc) {
        let pct = 100.0 * (soc as f64 - kept_cost_before as f64) / kept_cost_before as f64;
        parts.push(format!(
            "fleet cost {:.1} → {:.1} ({pct:+.1} %)",
            kept_cost_before as f64 / scale,
            soc as f64 / scale
        ));
    }
    if let (Some(b), Some(a)) = (before.initial_conflicts, after.initial_conflicts) {
        parts.push(format!("initial conflicts {b} → {a}"));
    }
    parts.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_read_like_the_paper() {
        assert_eq!(cells_text(&[[16, 9], [17, 9]]), "(16,9)–(17,9)");
        assert_eq!(cells_text(&[[1, 2]]), "(1,2)");
        assert_eq!(cells_text(&[[1, 2], [3, 4], [5, 6]]), "(1,2), (3,4), (5,6)");
    }
}
