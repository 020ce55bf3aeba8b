//! From the site layer to a planning problem: the grid's integer step costs, one agent per trip.

use super::{Agent, Cell, Grid, Instance, PlanError};
use crate::site::{Fleet, SiteGrid, Trip};

/// The planning instance of a site: `grid`'s step costs (scaled by its `cost_scale`) and one
/// agent per resolved trip, named after its machine and weighted by the machine's priority.
///
/// # Errors
/// Whatever [`Instance::new`] finds wrong, naming the agent (a goal that cannot be reached, two
/// trips sharing a start or a goal).
pub fn site_instance(
    grid: &SiteGrid,
    fleet: &Fleet,
    trips: &[Trip],
) -> Result<Instance, PlanError> {
    let costs = grid.step_costs(grid.cost_scale);
    let plan_grid = Grid::new(grid.width as u32, grid.height as u32, costs)?;
    let agents = trips
        .iter()
        .map(|trip| {
            let machine = &fleet.machines[trip.machine];
            let mut agent = Agent::new(
                machine.id.clone(),
                Cell::new(trip.start[0], trip.start[1]),
                Cell::new(trip.goal[0], trip.goal[1]),
            );
            agent.priority = machine.priority;
            agent
        })
        .collect();
    Instance::new(plan_grid, agents)
}
