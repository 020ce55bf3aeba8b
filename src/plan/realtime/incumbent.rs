//! [`Anytime`]: the incumbents optimal and focal CBS ask for (see
//! [`crate::plan::Options::incumbent_after`]), in rounds.

use std::time::{Duration, Instant};

use super::clock::Clock;
use super::lns::Lns;
use super::space_time::SpaceTimeAstar;
use super::{RealtimeOptions, solve};
use crate::plan::low_level::Path;
use crate::plan::{CellId, Halt, Instance, PlanError};

/// LNS iterations of the first round per agent (each iteration replans 8 agents, so every agent
/// is replanned about 40 times); each later round runs twice as many as the one before, as CBS
/// asks again each time its expanded nodes double. For optimal CBS a round also stops once its
/// low level has expanded as many states as CBS's did since it last asked, so the two share the
/// work about evenly even where an LNS iteration costs far more than a CT node
/// (warehouse-10-20-10-2-1 random-1 K=100: 1.3 s of LNS for 0.1 s of CBS before). Focal search
/// sets no such cap: on large fleets its plans come from the incumbent.
const FIRST_ROUND_ITERATIONS_PER_AGENT: u64 = 5;
/// The share of the time a halting CBS has left that one round may take.
const ROUND_SHARE: f64 = 0.25;

/// `paths`, a complete conflict-free plan, after up to `iterations` LNS iterations within the
/// time `halt` leaves: never dearer, path by path as CBS holds them.
pub(crate) fn polish(
    instance: &Instance,
    paths: Vec<Vec<CellId>>,
    iterations: u64,
    halt: &Halt,
) -> Vec<Path> {
    let mut lns = lns_over(instance, paths);
    let clock = Clock::new(Instant::now(), share_left(halt, 1.0));
    lns.run(Some(iterations), None, &clock);
    lns.cbs_paths()
}

/// LNS over `paths` with real-time mode's neighbourhood size and seed.
fn lns_over(instance: &Instance, paths: Vec<Vec<CellId>>) -> Lns<'_> {
    let defaults = RealtimeOptions::default();
    let astar = SpaceTimeAstar::default();
    Lns::new(
        instance,
        paths,
        defaults.neighbourhood,
        astar,
        defaults.seed,
    )
}

/// `share` of the time `halt` leaves (`None`: no deadline, no clock).
fn share_left(halt: &Halt, share: f64) -> Option<Duration> {
    halt.deadline
        .map(|d| d.saturating_duration_since(Instant::now()).mul_f64(share))
}

/// A complete plan that gets cheaper round by round: the first round finds one the way
/// [`solve`] does without its CBS share (prioritised planning in the four strategies' orders, or
/// LaCAM), every round improves it by LNS, [`FIRST_ROUND_ITERATIONS_PER_AGENT`] iterations per
/// agent in the first round and twice as many in each next one. Without a deadline it
/// never reads the clock, so the rounds, like CBS, give the same plans on every run.
pub(crate) struct Anytime<'a> {
    instance: &'a Instance,
    lns: Option<Lns<'a>>,
    /// Rounds of LNS run so far.
    rounds: u32,
    /// False once a round found no plan or no improvement: later rounds would add nothing.
    /// Even a round the work cap cut short ends them: going on anyway (larger rounds as CBS's
    /// work grows) found the same optima later and slowed the searches CBS ends by itself
    /// (room-64-64-8 random-1 K=50: 8.5 → 15.1 s, the same CT nodes).
    promising: bool,
}

impl<'a> Anytime<'a> {
    /// Nothing planned yet.
    pub(crate) fn new(instance: &'a Instance) -> Anytime<'a> {
        Anytime {
            instance,
            lns: None,
            rounds: 0,
            promising: true,
        }
    }

    /// One round within [`ROUND_SHARE`] of the time `halt` leaves and, with `work`, about that
    /// many low-level states of LNS: the paths and their costs when the plan got cheaper, `None`
    /// when it did not (or no complete plan was found).
    ///
    /// # Errors
    /// [`PlanError::Infeasible`] when LaCAM proves that no plan exists.
    pub(crate) fn round(
        &mut self,
        halt: &Halt,
        work: Option<u64>,
    ) -> Result<Option<Vec<Path>>, PlanError> {
        if !self.promising {
            return Ok(None);
        }
        let budget = share_left(halt, ROUND_SHARE);
        let clock = Clock::new(Instant::now(), budget);
        let before = match &self.lns {
            Some(lns) => lns.soc(),
            None => {
                let options = RealtimeOptions {
                    deadline: budget,
                    margin: Duration::ZERO,
                    cbs_share: 0.0,
                    max_iterations: Some(0),
                    ..RealtimeOptions::default()
                };
                let found = match solve(self.instance, &options) {
                    Ok(found) if found.complete => found,
                    Ok(_) | Err(PlanError::Halted { .. }) => {
                        self.promising = false;
                        return Ok(None);
                    }
                    Err(e) => return Err(e),
                };
                let grid = self.instance.grid();
                let paths = found.plan.paths.iter();
                let paths = paths.map(|cells| cells.iter().map(|&c| grid.id(c)).collect());
                // Always some: the plan's cells are the grid's.
                let Some(paths) = paths.collect::<Option<Vec<Vec<CellId>>>>() else {
                    self.promising = false;
                    return Ok(None);
                };
                self.lns = Some(lns_over(self.instance, paths));
                u64::MAX
            }
        };
        let Some(lns) = &mut self.lns else {
            return Ok(None);
        };
        let first = FIRST_ROUND_ITERATIONS_PER_AGENT * self.instance.n_agents() as u64;
        lns.run(Some(first << self.rounds.min(20)), work, &clock);
        self.rounds += 1;
        if lns.soc() >= before {
            self.promising = false;
            return Ok(None);
        }
        Ok(Some(lns.cbs_paths()))
    }

    /// The cheapest plan so far, if a round found one.
    pub(crate) fn best(&self) -> Option<Vec<Path>> {
        self.lns.as_ref().map(|lns| lns.cbs_paths())
    }

    /// Its sum of costs.
    pub(crate) fn best_soc(&self) -> Option<u64> {
        self.lns.as_ref().map(|lns| lns.soc())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::realtime::RealtimeOptions;
    use crate::plan::{Agent, Cell, Grid};

    #[test]
    fn lns_stops_at_its_work_budget() {
        // Six agents criss-crossing an open 8 × 8 grid, from a prioritised plan.
        let grid = Grid::from_ascii(&["........"; 8].join("\n")).unwrap();
        let trips = [
            (0, 0, 7, 7),
            (7, 0, 0, 7),
            (0, 7, 7, 0),
            (7, 7, 0, 0),
            (3, 0, 4, 7),
            (0, 4, 7, 3),
        ];
        let agents = trips
            .iter()
            .enumerate()
            .map(|(i, &(sx, sy, gx, gy))| {
                Agent::new(format!("a{i}"), Cell::new(sx, sy), Cell::new(gx, gy))
            })
            .collect();
        let instance = Instance::new(grid, agents).unwrap();
        let plan = solve(&instance, &RealtimeOptions::deterministic(0, 0))
            .unwrap()
            .plan;
        let grid = instance.grid();
        let paths: Vec<Vec<CellId>> = plan
            .paths
            .iter()
            .map(|p| p.iter().map(|&c| grid.id(c).unwrap()).collect())
            .collect();
        let clock = Clock::unlimited();
        let mut lns = lns_over(&instance, paths.clone());
        assert_eq!(lns.run(Some(5), None, &clock).0, 5);
        // The first iteration replans agents, which expands states: the budget of 1 is spent.
        let mut lns = lns_over(&instance, paths);
        assert_eq!(lns.run(Some(5), Some(1), &clock).0, 1);
        assert!(lns.low_level().0 >= 1);
    }

    #[test]
    fn a_round_without_gain_ends_the_rounds() {
        // Two agents on separate rows: the first plan is optimal, no round can improve it.
        let grid = Grid::from_ascii("......\n......\n......").unwrap();
        let agents = vec![
            Agent::new("a", Cell::new(0, 0), Cell::new(5, 0)),
            Agent::new("b", Cell::new(0, 2), Cell::new(5, 2)),
        ];
        let instance = Instance::new(grid, agents).unwrap();
        for work in [Some(1), None] {
            let mut anytime = Anytime::new(&instance);
            let first = anytime.round(&Halt::never(), work).unwrap();
            assert_eq!(
                first.map(|p| p.iter().map(|p| p.cost).sum::<u64>()),
                Some(10)
            );
            assert!(anytime.round(&Halt::never(), work).unwrap().is_none());
            assert!(!anytime.promising, "{work:?}");
        }
    }
}
