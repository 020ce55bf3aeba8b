//! Advice: conflict hotspots and troublemaker machines, each suggestion measured by re-planning.
//!
//! The paper's two ways to make a hard site plannable (Xiang et al. 2021, §"Experiment"):
//! change the layout where the search meets most conflicts, or take the most conflicted machine
//! out. [`advise_site`] plans the current layout once with bounded [`Settings`] (the run's
//! solver options and a budget of expanded CT nodes, no clock), builds [`ConflictStats`] from
//! that search, groups adjacent hot cells into hotspots, proposes candidate [`Change`]s around
//! each (`change.rs`), applies each to a copy of the [`crate::site::SiteGrid`], re-resolves the
//! fleet and re-plans with the same settings, and keeps the changes whose [`Gain`] reaches
//! [`Settings::min_gain`], ranked by it. [`advise_fleet`] does the machine removal alone for a
//! bare [`crate::plan::Instance`] (e.g. a MovingAI or paper instance without a layout).
//!
//! Where things live: `stats.rs` ([`ConflictStats`], the heat-map data), `measure.rs`
//! ([`Settings`], [`measure`], [`Measurement`], [`Gain`]), `change.rs` ([`Change`],
//! [`candidates`], [`hotspot_groups`]), `suggestion.rs` ([`Suggestion`] and
//! its words), `advice.rs` (the two entry points), `output.rs` (`advice.json`, `conflicts.json`).
//!
//! Invariants: deterministic — rankings use only CT nodes, low-level expansions, fleet cost and
//! conflicts; wall times are reported, never compared, so the same input gives the same
//! suggestions in the same order. Every kept suggestion was re-planned and solved within the
//! budget; its `after` numbers are what re-planning with [`Change::apply`] gives. The layer
//! never writes files and never uses `export`.
//!
//! ```
//! use sitefleet::advise::{Settings, advise_fleet};
//! use sitefleet::plan::{Agent, Cell, Grid, Instance};
//! // Three machines through one bay: taking one out makes the search easier.
//! let grid = Grid::from_ascii("#.#.#\n.....\n#.#.#")?;
//! let agents = vec![
//!     Agent::new("a", Cell::new(0, 1), Cell::new(4, 1)),
//!     Agent::new("b", Cell::new(4, 1), Cell::new(0, 1)),
//!     Agent::new("c", Cell::new(1, 0), Cell::new(3, 2)),
//! ];
//! let advice = advise_fleet(&Instance::new(grid, agents)?, &Settings::default())?;
//! assert!(advice.conflicts.initial.total() > 0);
//! assert!(advice.suggestions.iter().all(|s| s.gain.score >= 0.02));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod advice;
mod change;
mod error;
mod measure;
mod output;
mod stats;
mod suggestion;

pub use advice::{Advice, Tried, advise_fleet, advise_site};
pub use change::{Candidate, CellEdit, Change, candidates, hotspot_groups};
pub use error::AdviseError;
pub use measure::{Gain, Measurement, Settings, measure};
pub use output::{ADVICE_JSON_VERSION, advice_json, conflicts_json};
pub use stats::{CellCount, ConflictStats, MachineCount, PairCount, PhaseConflicts};
pub use suggestion::{Element, Productivity, Suggestion, SuggestionKind};
