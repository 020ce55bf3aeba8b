//! Large neighbourhood search: anytime improvement of a conflict-free plan (Li et al. 2021,
//! "Anytime multi-agent path finding via large neighborhood search").
//!
//! Each iteration destroys a neighbourhood of a few agents, replans them one by one in a random
//! order with space-time A* around everybody else's paths, and keeps the result only if the sum
//! of costs drops. Three neighbourhoods, chosen adaptively by the gains they brought:
//! agent-based (the agent delayed most, with the agents in the way of its ideal path),
//! map-based (the agents passing a crossing of the map) and uniformly random.
//!
//! Invariant: the plan stays conflict-free after every iteration (a failed or worse repair is
//! rolled back), so the search can stop at any moment.

use super::clock::Clock;
use super::prioritized::EXPANSIONS_PER_CELL;
use super::rng::Rng;
use super::space_time::{Reservations, SpaceTimeAstar, path_cost};
use crate::plan::{CellId, Instance};

/// A better plan found during the search.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Improvement {
    /// Seconds since the planner started.
    pub at_s: f64,
    /// The iteration that found it.
    pub iteration: u64,
    /// The sum of costs after it.
    pub soc: u64,
}

const KINDS: usize = 3;
/// How fast the neighbourhood weights follow recent gains (Li et al. use 0.01).
const REACTION: f64 = 0.1;

/// The state of the search: the paths, their costs and the reservation table of them all.
pub(super) struct Lns<'a> {
    instance: &'a Instance,
    paths: Vec<Vec<CellId>>,
    costs: Vec<u64>,
    table: Reservations,
    astar: SpaceTimeAstar,
    rng: Rng,
    weights: [f64; KINDS],
    /// Agents already used as the seed of an agent-based neighbourhood since the last reset.
    tabu: Vec<bool>,
    /// Cells with three or more free neighbours.
    crossings: Vec<CellId>,
    size: usize,
}

impl<'a> Lns<'a> {
    /// Starts from the conflict-free `paths`, destroying `size` agents per iteration.
    pub(super) fn new(
        instance: &'a Instance,
        paths: Vec<Vec<CellId>>,
        size: usize,
        astar: SpaceTimeAstar,
        seed: u64,
    ) -> Lns<'a> {
        let grid = instance.grid();
        let mut table = Reservations::new(grid.n_cells());
        for (agent, path) in paths.iter().enumerate() {
            table.add(agent, path);
        }
        let costs = paths
            .iter()
            .enumerate()
            .map(|(i, p)| path_cost(instance, i, p))
            .collect();
        let crossings = (0..grid.n_cells() as u32)
            .map(CellId)
            .filter(|&c| grid.neighbours(c).len() >= 3)
            .collect();
        Lns {
            instance,
            paths,
            costs,
            table,
            astar,
            rng: Rng::new(seed),
            weights: [1.0; KINDS],
            tabu: vec![false; instance.n_agents()],
            crossings,
            size: size.clamp(2, instance.n_agents().max(2)),
        }
    }

    /// The sum of costs.
    pub(super) fn soc(&self) -> u64 {
        self.costs.iter().sum()
    }

    /// The current paths.
    pub(super) fn into_paths(self) -> (Vec<Vec<CellId>>, SpaceTimeAstar) {
        (self.paths, self.astar)
    }

    /// The current paths with their costs, as CBS holds them.
    pub(super) fn cbs_paths(&self) -> Vec<crate::plan::low_level::Path> {
        let paths = self.paths.iter().zip(&self.costs);
        paths
            .map(|(cells, &cost)| crate::plan::low_level::Path {
                cells: cells.clone(),
                cost,
            })
            .collect()
    }

    /// States expanded and searches run by the low level so far.
    pub(super) fn low_level(&self) -> (u64, u64) {
        (self.astar.expansions, self.astar.calls)
    }

    /// Runs up to `max_iterations` iterations (unbounded when `None`), until the clock runs out
    /// or, with `max_expansions`, until its low level has expanded that many states in this run
    /// (a budget in work, not time, keeps the run deterministic); returns the iterations run and
    /// the improvements found.
    pub(super) fn run(
        &mut self,
        max_iterations: Option<u64>,
        max_expansions: Option<u64>,
        clock: &Clock,
    ) -> (u64, Vec<Improvement>) {
        let mut improvements = Vec::new();
        let mut iteration = 0;
        if self.instance.n_agents() < 2 {
            return (0, improvements);
        }
        let mut neighbourhood = Vec::with_capacity(self.size);
        let work_until = max_expansions.map(|m| self.astar.expansions.saturating_add(m));
        while max_iterations.is_none_or(|m| iteration < m)
            && work_until.is_none_or(|w| self.astar.expansions < w)
            && !clock.out()
        {
            iteration += 1;
            let kind = self.pick_kind();
            neighbourhood.clear();
            match kind {
                0 => self.agent_based(&mut neighbourhood),
                1 => self.map_based(&mut neighbourhood),
                _ => self.random(&mut neighbourhood),
            }
            if neighbourhood.len() < 2 {
                self.random(&mut neighbourhood);
            }
            let gain = self.repair(&neighbourhood, clock);
            let reward = gain as f64 / neighbourhood.len() as f64;
            self.weights[kind] = (1.0 - REACTION) * self.weights[kind] + REACTION * reward;
            self.weights[kind] = self.weights[kind].max(0.01);
            if gain > 0 {
                improvements.push(Improvement {
                    at_s: clock.elapsed_s(),
                    iteration,
                    soc: self.soc(),
                });
            }
        }
        (iteration, improvements)
    }

    fn pick_kind(&mut self) -> usize {
        let total: f64 = self.weights.iter().sum();
        let mut r = (self.rng.next_u64() as f64 / u64::MAX as f64) * total;
        for (kind, &w) in self.weights.iter().enumerate() {
            if r < w {
                return kind;
            }
            r -= w;
        }
        KINDS - 1
    }

    /// The agent with the largest delay (not used since the last reset), and agents that sit on
    /// cells of its ideal path.
    fn agent_based(&mut self, out: &mut Vec<usize>) {
        let n = self.instance.n_agents();
        let delay =
            |i: usize| self.costs[i] - self.instance.single_agent_cost(i).min(self.costs[i]);
        let seed = (0..n)
            .filter(|&i| !self.tabu[i] && delay(i) > 0)
            .max_by_key(|&i| (delay(i), std::cmp::Reverse(i)));
        let Some(seed) = seed else {
            self.tabu.fill(false);
            return;
        };
        self.tabu[seed] = true;
        out.push(seed);
        // Walk the agent's ideal path (steepest descent of its distance table) and collect who
        // is on it.
        let grid = self.instance.grid();
        let mut cell = self.instance.start(seed);
        let goal = self.instance.goal(seed);
        let mut found = Vec::new();
        while cell != goal {
            self.table.agents_in(cell, &mut found);
            let next = grid
                .neighbours(cell)
                .iter()
                .copied()
                .filter_map(|c| self.instance.h(seed, c).map(|h| (h, c)))
                .min();
            match next {
                Some((_, c)) => cell = c,
                None => break,
            }
        }
        self.table.agents_in(goal, &mut found);
        found.sort_unstable();
        found.dedup();
        found.retain(|&a| a != seed);
        self.rng.shuffle(&mut found);
        out.extend(found.into_iter().take(self.size - 1));
    }

    /// The agents passing a random crossing and the cells around it, found breadth-first.
    fn map_based(&mut self, out: &mut Vec<usize>) {
        if self.crossings.is_empty() {
            return;
        }
        let grid = self.instance.grid();
        let start = self.crossings[self.rng.below(self.crossings.len())];
        let mut queue = std::collections::VecDeque::from([start]);
        let mut seen = rustc_hash::FxHashSet::default();
        seen.insert(start);
        let mut found = Vec::new();
        while let Some(cell) = queue.pop_front() {
            if out.len() >= self.size || seen.len() > 256 {
                break;
            }
            found.clear();
            self.table.agents_in(cell, &mut found);
            found.sort_unstable();
            for &a in &found {
                if out.len() < self.size && !out.contains(&a) {
                    out.push(a);
                }
            }
            for &next in grid.neighbours(cell) {
                if seen.insert(next) {
                    queue.push_back(next);
                }
            }
        }
    }

    fn random(&mut self, out: &mut Vec<usize>) {
        let n = self.instance.n_agents();
        while out.len() < self.size.min(n) {
            let a = self.rng.below(n);
            if !out.contains(&a) {
                out.push(a);
            }
        }
    }

    /// Replans `agents` around the others; keeps the new paths when cheaper. Returns the gain.
    fn repair(&mut self, agents: &[usize], clock: &Clock) -> u64 {
        let old_cost: u64 = agents.iter().map(|&a| self.costs[a]).sum();
        let mut old = Vec::with_capacity(agents.len());
        for &a in agents {
            self.table.remove(a, &self.paths[a]);
            old.push(std::mem::take(&mut self.paths[a]));
        }
        self.table
            .set_horizon(self.paths.iter().filter(|p| !p.is_empty()));
        let mut order = agents.to_vec();
        self.rng.shuffle(&mut order);
        let budget = EXPANSIONS_PER_CELL * self.instance.grid().n_cells() as u64 + 4096;
        let mut new_cost = 0;
        let mut planned = 0;
        for &a in &order {
            let Some(path) = self
                .astar
                .plan(self.instance, a, &self.table, &[], budget, clock)
            else {
                break;
            };
            new_cost += path_cost(self.instance, a, &path);
            self.table.add(a, &path);
            self.paths[a] = path;
            planned += 1;
            if new_cost >= old_cost {
                break;
            }
        }
        if planned == order.len() && new_cost < old_cost {
            for &a in agents {
                self.costs[a] = path_cost(self.instance, a, &self.paths[a]);
            }
            return old_cost - new_cost;
        }
        for &a in &order[..planned] {
            self.table.remove(a, &self.paths[a]);
        }
        for (&a, path) in agents.iter().zip(old) {
            self.table.add(a, &path);
            self.paths[a] = path;
        }
        0
    }
}
