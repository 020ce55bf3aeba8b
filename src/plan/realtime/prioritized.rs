//! Prioritised planning: one machine at a time, each around the paths of those before it.
//!
//! The machines that move first treat the starts of the held-back machines as occupied (they
//! are parked there), unless that leaves a machine no way at all; the held-back machines are then
//! planned after them and wait at their starts until their way is clear.

use super::clock::Clock;
use super::space_time::{Reservations, SpaceTimeAstar};
use super::strategy::Order;
use crate::plan::{CellId, Instance};

/// States one space-time search may expand per free cell of the grid (a search that needs
/// more is stuck behind a parked machine, and the next method is tried instead).
pub(super) const EXPANSIONS_PER_CELL: u64 = 8;

/// Plans every agent in `order`; `None` when one of them finds no path (prioritised planning
/// is incomplete) or the clock runs out.
pub(super) fn plan(
    instance: &Instance,
    order: &Order,
    astar: &mut SpaceTimeAstar,
    clock: &Clock,
) -> Option<Vec<Vec<CellId>>> {
    let n_cells = instance.grid().n_cells();
    let budget = EXPANSIONS_PER_CELL * n_cells as u64 + 4096;
    let mut table = Reservations::new(n_cells);
    let mut parked = vec![false; n_cells];
    for &agent in &order.held {
        parked[instance.start(agent).idx()] = true;
    }
    let mut paths: Vec<Vec<CellId>> = vec![Vec::new(); instance.n_agents()];
    for &agent in &order.first {
        let path = match astar.plan(instance, agent, &table, &parked, budget, clock) {
            Some(path) => path,
            None => astar.plan(instance, agent, &table, &[], budget, clock)?,
        };
        table.add(agent, &path);
        paths[agent] = path;
    }
    for &agent in &order.held {
        let path = astar.plan(instance, agent, &table, &[], budget, clock)?;
        table.add(agent, &path);
        paths[agent] = path;
    }
    Some(paths)
}
