//! LaCAM with PIBT: a complete search over joint configurations (Okumura 2022, 2023).
//!
//! The high level is a depth-first search over configurations (every agent's cell); each
//! high-level node lazily enumerates a tree of constraints ("agent `i` goes to cell `v`"), and
//! PIBT (priority inheritance with backtracking) turns a constraint set into one successor
//! configuration in a single sweep. Because every constraint set is eventually tried, the search
//! is complete: it finds a plan whenever one exists, and an exhausted search proves there is none.
//!
//! Our cost model enters through PIBT's candidate order: each agent prefers the neighbour with
//! the smallest exact cost-to-go from the instance's distance tables (weighted cells and
//! priorities), and the initial agent order favours high `P × distance`.
//!
//! Invariants: consecutive configurations have no vertex or swap conflict (checked for each new
//! configuration); the search reads the clock only every few nodes and keeps the best
//! configuration reached, so a halted search can still hand back a conflict-free partial plan.

use std::collections::VecDeque;

use rustc_hash::FxHashMap;

use super::clock::Clock;
use super::rng::Rng;
use crate::plan::{CellId, Instance};

const NONE: u32 = u32::MAX;

/// What LaCAM found.
pub(super) enum Outcome {
    /// Configurations from the starts to the goals.
    Solved(Vec<Box<[CellId]>>),
    /// Halted: configurations from the starts to the configuration closest to the goals.
    Partial(Vec<Box<[CellId]>>),
    /// The search space is exhausted: no plan exists.
    Infeasible,
}

/// A constraint set: agents `who[k]` go to `cell[k]`.
#[derive(Clone, Default)]
struct Constraints {
    who: Vec<u32>,
    cell: Vec<CellId>,
}

struct HighNode {
    config: Box<[CellId]>,
    parent: u32,
    /// Steps from the starts: the time of this configuration.
    depth: u32,
    priorities: Box<[f32]>,
    order: Box<[u32]>,
    pending: VecDeque<Constraints>,
}

/// Runs LaCAM from the starts until the goals, `max_nodes` high-level nodes, or the clock.
/// Agent `i` stays at its start until time `release[i]` (empty: no waits); with waits the
/// search may miss plans (configurations are not told apart by time) but never breaks them.
pub(super) fn search(
    instance: &Instance,
    release: &[u32],
    clock: &Clock,
    max_nodes: u64,
    rng: &mut Rng,
) -> Outcome {
    let n = instance.n_agents();
    let grid = instance.grid();
    let goals: Box<[CellId]> = (0..n).map(|i| instance.goal(i)).collect();
    let starts: Box<[CellId]> = (0..n).map(|i| instance.start(i)).collect();
    let far = (0..n)
        .map(|i| instance.single_agent_cost(i))
        .max()
        .unwrap_or(0)
        .max(1) as f32;
    let priorities: Box<[f32]> = (0..n)
        .map(|i| instance.single_agent_cost(i) as f32 / far)
        .collect();
    let mut pibt = Pibt::new(grid.n_cells(), n);
    let mut nodes: Vec<HighNode> = Vec::new();
    let mut explored: FxHashMap<Box<[CellId]>, u32> = FxHashMap::default();
    let root = new_node(starts.clone(), NONE, 0, priorities, &goals);
    explored.insert(starts, 0);
    nodes.push(root);
    let mut open: Vec<u32> = vec![0];
    let (mut best, mut best_h) = (0u32, remaining(instance, &nodes[0].config));
    let mut expanded = 0u64;
    let mut scratch: Vec<CellId> = Vec::with_capacity(5);
    while let Some(&top) = open.last() {
        let node = &mut nodes[top as usize];
        if node.config == goals {
            return Outcome::Solved(backtrack(&nodes, top));
        }
        expanded += 1;
        if expanded > max_nodes || (expanded.is_multiple_of(64) && clock.out()) {
            return Outcome::Partial(backtrack(&nodes, best));
        }
        let Some(low) = node.pending.pop_front() else {
            open.pop();
            continue;
        };
        if low.who.len() < n {
            let agent = node.order[low.who.len()];
            let here = node.config[agent as usize];
            scratch.clear();
            scratch.push(here);
            scratch.extend_from_slice(grid.neighbours(here));
            rng.shuffle(&mut scratch);
            for &cell in &scratch {
                let mut child = low.clone();
                child.who.push(agent);
                child.cell.push(cell);
                node.pending.push_back(child);
            }
        }
        let node = &nodes[top as usize];
        let pinned = |a: usize| release.get(a).is_some_and(|&r| r > node.depth);
        let Some(next) = pibt.successor(instance, &node.config, &node.order, &low, pinned, rng)
        else {
            continue;
        };
        // LaCAM*'s re-insertion: a configuration met again is searched from again, which gets
        // the search out of dead ends much sooner than skipping it (completeness is unchanged).
        if let Some(&known) = explored.get(&next) {
            open.push(known);
            continue;
        }
        let priorities: Box<[f32]> = node
            .priorities
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                if next[i] == goals[i] {
                    p - p.floor()
                } else {
                    p + 1.0
                }
            })
            .collect();
        let id = nodes.len() as u32;
        let h = remaining(instance, &next);
        if h < best_h {
            (best, best_h) = (id, h);
        }
        explored.insert(next.clone(), id);
        let depth = nodes[top as usize].depth + 1;
        nodes.push(new_node(next, top, depth, priorities, &goals));
        open.push(id);
    }
    Outcome::Infeasible
}

fn new_node(
    config: Box<[CellId]>,
    parent: u32,
    depth: u32,
    priorities: Box<[f32]>,
    goals: &[CellId],
) -> HighNode {
    let mut order: Vec<u32> = (0..config.len() as u32).collect();
    // Agents away from their goals first, then by priority, highest first; stable, so ties keep
    // the input order.
    order.sort_by(|&a, &b| {
        let (a, b) = (a as usize, b as usize);
        (config[b] != goals[b])
            .cmp(&(config[a] != goals[a]))
            .then(priorities[b].total_cmp(&priorities[a]))
    });
    let mut pending = VecDeque::new();
    pending.push_back(Constraints::default());
    HighNode {
        config,
        parent,
        depth,
        priorities,
        order: order.into_boxed_slice(),
        pending,
    }
}

/// The summed cost-to-go of a configuration, to remember the one closest to the goals.
fn remaining(instance: &Instance, config: &[CellId]) -> u64 {
    config
        .iter()
        .enumerate()
        .map(|(i, &c)| instance.h(i, c).unwrap_or(u64::MAX / 4))
        .sum()
}

fn backtrack(nodes: &[HighNode], mut id: u32) -> Vec<Box<[CellId]>> {
    let mut configs = Vec::new();
    while id != NONE {
        configs.push(nodes[id as usize].config.clone());
        id = nodes[id as usize].parent;
    }
    configs.reverse();
    configs
}

/// PIBT's working state: who is where now and next, reused for every successor.
struct Pibt {
    now: Vec<u32>,
    next_at: Vec<u32>,
    next: Vec<CellId>,
    touched: Vec<CellId>,
}

const UNSET: CellId = CellId(u32::MAX);

impl Pibt {
    fn new(n_cells: usize, n_agents: usize) -> Pibt {
        Pibt {
            now: vec![NONE; n_cells],
            next_at: vec![NONE; n_cells],
            next: vec![UNSET; n_agents],
            touched: Vec::new(),
        }
    }

    /// One successor of `config` that meets `constraints` and keeps the `pinned` agents where
    /// they are, or `None`.
    fn successor(
        &mut self,
        instance: &Instance,
        config: &[CellId],
        order: &[u32],
        constraints: &Constraints,
        pinned: impl Fn(usize) -> bool,
        rng: &mut Rng,
    ) -> Option<Box<[CellId]>> {
        for (i, &c) in config.iter().enumerate() {
            self.now[c.idx()] = i as u32;
        }
        for (i, &c) in config.iter().enumerate() {
            if pinned(i) {
                self.claim(c, i as u32);
            }
        }
        let ok = self.assign(instance, config, order, constraints, rng);
        let result = ok.then(|| self.next.clone().into_boxed_slice());
        for &c in config {
            self.now[c.idx()] = NONE;
        }
        for &c in &self.touched {
            self.next_at[c.idx()] = NONE;
        }
        self.touched.clear();
        self.next.fill(UNSET);
        result.filter(|next| no_conflict(config, next, &mut self.now))
    }

    fn claim(&mut self, cell: CellId, agent: u32) {
        self.next_at[cell.idx()] = agent;
        self.next[agent as usize] = cell;
        self.touched.push(cell);
    }

    fn assign(
        &mut self,
        instance: &Instance,
        config: &[CellId],
        order: &[u32],
        constraints: &Constraints,
        rng: &mut Rng,
    ) -> bool {
        for (&agent, &cell) in constraints.who.iter().zip(&constraints.cell) {
            if self.next[agent as usize] != UNSET {
                // Pinned in place: the constraint must agree.
                if self.next[agent as usize] != cell {
                    return false;
                }
                continue;
            }
            if self.next_at[cell.idx()] != NONE {
                return false;
            }
            let before = config[agent as usize];
            let mover = self.now[cell.idx()];
            if mover != NONE && self.next_at[before.idx()] == mover {
                return false;
            }
            self.claim(cell, agent);
        }
        for &agent in order {
            if self.next[agent as usize] == UNSET && !self.push(instance, config, agent, rng) {
                return false;
            }
        }
        true
    }

    /// PIBT for `agent`: the best free candidate, pushing whoever sits there; `false` when it
    /// had to stay put because every candidate failed.
    fn push(&mut self, instance: &Instance, config: &[CellId], agent: u32, rng: &mut Rng) -> bool {
        let here = config[agent as usize];
        let neighbours = instance.grid().neighbours(here);
        let mut candidates = [(0u64, 0u8, 0u32, here); 5];
        let count = neighbours.len() + 1;
        for (slot, &cell) in candidates[1..].iter_mut().zip(neighbours) {
            *slot = (0, 0, 0, cell);
        }
        for entry in &mut candidates[..count] {
            let cell = entry.3;
            *entry = (
                instance.h(agent as usize, cell).unwrap_or(u64::MAX),
                u8::from(self.now[cell.idx()] != NONE),
                rng.next_u64() as u32,
                cell,
            );
        }
        candidates[..count].sort_unstable();
        // The swap technique (Okumura 2023, LaCAM*): when two agents must pass each other in a
        // corridor, the one in front backs off to a place where they can pass and pulls the
        // other after it, instead of both pushing head-on for ever.
        let partner = self.swap_partner(instance, config, agent, candidates[0].3);
        if partner.is_some() {
            candidates[..count].reverse();
        }
        for (k, &(cost, _, _, cell)) in candidates[..count].iter().enumerate() {
            if cost == u64::MAX || self.next_at[cell.idx()] != NONE {
                continue;
            }
            let there = self.now[cell.idx()];
            // Never swap with the agent that is coming into our cell.
            if there != NONE && self.next[there as usize] == here {
                continue;
            }
            self.claim(cell, agent);
            if there != NONE
                && there != agent
                && self.next[there as usize] == UNSET
                && !self.push(instance, config, there, rng)
            {
                continue;
            }
            if let Some(puller) = partner
                && k == 0
                && self.next[puller as usize] == UNSET
                && self.next_at[here.idx()] == NONE
            {
                self.claim(here, puller);
            }
            return true;
        }
        self.claim(here, agent);
        false
    }

    /// The agent `agent` should swap places with, if a swap is both needed and possible: the
    /// agent on its best next cell, or one behind it that it is blocking.
    fn swap_partner(
        &self,
        instance: &Instance,
        config: &[CellId],
        agent: u32,
        best: CellId,
    ) -> Option<u32> {
        let here = config[agent as usize];
        if best == here {
            return None;
        }
        let ahead = self.now[best.idx()];
        if ahead != NONE
            && self.next[ahead as usize] == UNSET
            && self.swap_required(instance, agent, ahead, here, best)
            && self.swap_possible(instance, best, here)
        {
            return Some(ahead);
        }
        instance.grid().neighbours(here).iter().find_map(|&u| {
            let behind = self.now[u.idx()];
            (behind != NONE
                && u != best
                && self.swap_required(instance, behind, agent, here, best)
                && self.swap_possible(instance, best, here))
            .then_some(behind)
        })
    }

    /// Simulates `pusher` (at `pusher_at`) pushing `puller` (at `puller_at`) down a corridor:
    /// true when the corridor never widens before the pusher is past, so they must swap.
    fn swap_required(
        &self,
        instance: &Instance,
        pusher: u32,
        puller: u32,
        pusher_at: CellId,
        puller_at: CellId,
    ) -> bool {
        let h = |a: u32, c: CellId| instance.h(a as usize, c).unwrap_or(u64::MAX / 4);
        let (mut back, mut front) = (pusher_at, puller_at);
        while h(pusher, front) < h(pusher, back) {
            match self.way_on(instance, back, front) {
                WayOn::Wide => return false,
                WayOn::DeadEnd => break,
                WayOn::Single(next) => (back, front) = (front, next),
            }
        }
        h(puller, back) < h(puller, front)
            && (h(pusher, back) == 0 || h(pusher, front) < h(pusher, back))
    }

    /// Simulates pulling from `puller_at` away from `pusher_at`: true when the corridor widens
    /// somewhere, so the two can pass there.
    fn swap_possible(&self, instance: &Instance, pusher_at: CellId, puller_at: CellId) -> bool {
        let (mut back, mut front) = (pusher_at, puller_at);
        // A corridor cannot be longer than the grid; the bound guards against rings.
        for _ in 0..instance.grid().n_cells() {
            if front == pusher_at {
                return false;
            }
            match self.way_on(instance, back, front) {
                WayOn::Wide => return true,
                WayOn::DeadEnd => return false,
                WayOn::Single(next) => (back, front) = (front, next),
            }
        }
        false
    }

    /// Where a walk from `back` through `front` can go on: the cells next to `front`, other than
    /// `back` and dead ends where a machine already sits at its goal.
    fn way_on(&self, instance: &Instance, back: CellId, front: CellId) -> WayOn {
        let grid = instance.grid();
        let mut onward = grid.neighbours(front).iter().filter(|&&u| {
            let there = self.now[u.idx()];
            let parked = grid.neighbours(u).len() == 1
                && there != NONE
                && instance.goal(there as usize) == u;
            u != back && !parked
        });
        match (onward.next(), onward.next()) {
            (None, _) => WayOn::DeadEnd,
            (Some(&next), None) => WayOn::Single(next),
            (Some(_), Some(_)) => WayOn::Wide,
        }
    }
}

/// How a corridor walk goes on from a cell.
enum WayOn {
    /// Two or more ways: agents can pass here.
    Wide,
    /// Exactly one way on.
    Single(CellId),
    /// No way on.
    DeadEnd,
}

/// True when going from `from` to `to` has no vertex or swap conflict; `scratch` is a per-cell
/// table of `NONE`s, left that way.
fn no_conflict(from: &[CellId], to: &[CellId], scratch: &mut [u32]) -> bool {
    let mut ok = true;
    for (i, &c) in to.iter().enumerate() {
        if scratch[c.idx()] != NONE {
            ok = false;
        }
        scratch[c.idx()] = i as u32;
    }
    if ok {
        for (i, (&a, &b)) in from.iter().zip(to).enumerate() {
            // The agent now in our old cell must not have come from our new cell.
            let j = scratch[a.idx()];
            if a != b && j != NONE && j as usize != i && from[j as usize] == b {
                ok = false;
                break;
            }
        }
    }
    for &c in to {
        scratch[c.idx()] = NONE;
    }
    ok
}

/// Per-agent paths from a configuration sequence: agent `i` follows `configs[t][i]` until its
/// final arrival at the last configuration's cell, where it then stays.
pub(super) fn paths(configs: &[Box<[CellId]>]) -> Vec<Vec<CellId>> {
    let Some(last) = configs.last() else {
        return Vec::new();
    };
    (0..last.len())
        .map(|i| {
            let arrival = configs
                .iter()
                .rposition(|c| c[i] != last[i])
                .map_or(0, |t| t + 1);
            configs[..=arrival].iter().map(|c| c[i]).collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Agent, Cell, Grid};

    type Trip = ((u32, u32), (u32, u32));

    fn solve(ascii: &str, agents: &[Trip]) -> (Instance, Outcome) {
        let agents = agents
            .iter()
            .enumerate()
            .map(|(i, &(s, g))| {
                Agent::new(format!("a{i}"), Cell::new(s.0, s.1), Cell::new(g.0, g.1))
            })
            .collect();
        let instance = Instance::new(Grid::from_ascii(ascii).unwrap(), agents).unwrap();
        let outcome = search(
            &instance,
            &[],
            &Clock::unlimited(),
            100_000,
            &mut Rng::new(1),
        );
        (instance, outcome)
    }

    #[test]
    fn solves_a_swap_through_a_siding() {
        let (instance, outcome) = solve("...\n#.#", &[((0, 0), (2, 0)), ((2, 0), (0, 0))]);
        let Outcome::Solved(configs) = outcome else {
            panic!("expected a plan");
        };
        let cells: Vec<Vec<Cell>> = paths(&configs)
            .iter()
            .map(|p| p.iter().map(|&c| instance.grid().cell(c)).collect())
            .collect();
        crate::plan::validate(&instance, &cells).unwrap();
    }

    #[test]
    fn proves_a_corridor_swap_infeasible() {
        let (_, outcome) = solve("...", &[((0, 0), (2, 0)), ((2, 0), (0, 0))]);
        assert!(matches!(outcome, Outcome::Infeasible));
    }

    #[test]
    fn swaps_are_conflicts() {
        let mut scratch = vec![NONE; 4];
        let a = [CellId(0), CellId(1)];
        assert!(!no_conflict(&a, &[CellId(1), CellId(0)], &mut scratch));
        assert!(no_conflict(&a, &[CellId(1), CellId(2)], &mut scratch));
        assert!(!no_conflict(&a, &[CellId(2), CellId(2)], &mut scratch));
        assert!(scratch.iter().all(|&s| s == NONE));
    }
}
