//! A CT node's high-level heuristic: the conflict graph's edges weighed by sub-searches of
//! this same search (pairs, then triples and the graph's small components), then covered by
//! `heuristic.rs`'s minimum vertex cover.
//!
//! Every weight is what the agents must pay together beyond their own paths under the node's
//! constraints, or a lower bound on it where a sub-search halts, so the cover never
//! overestimates. Weights are cached by the agents and their constraint sets.

use std::collections::{BTreeMap, BTreeSet};
use std::rc::Rc;
use std::time::Instant;

use super::conflict::Class;
use super::mdd::Mdd;
use super::{Cbs, NodeId, SetId, State, entry_bytes, heuristic};
use crate::plan::hash::FxMap;
use crate::plan::{Halt, HighLevelHeuristic, Options, PlanError};

/// CT nodes a WDG 2-agent sub-search may expand before its lower bound is taken instead.
const WDG_NODE_LIMIT: u64 = 64;
/// New 3-agent sub-searches one node's heuristic may start. On room-64-64-8 with 200 agents the
/// root alone holds thousands of candidate triples.
const TRIPLE_SEARCHES_PER_NODE: u32 = 16;
/// The largest component of the conflict graph [`HighLevelHeuristic::WdgComponents`] weighs by a
/// sub-search of its agents (6, 10 and 16 all solved den520d random-1 K=200, in 51 to 55 s).
const COMPONENT_MAX_AGENTS: usize = 10;
/// New component sub-searches one node's heuristic may start.
const COMPONENT_SEARCHES_PER_NODE: u32 = 4;
/// Joint states a dependency check (two MDDs searched together) may visit before it gives up.
const DEPENDENCY_STATE_LIMIT: usize = 200_000;

impl Cbs<'_> {
    /// The node's heuristic; `None` when some pair of agents cannot be solved (a dead node).
    pub(super) fn heuristic(
        &mut self,
        id: NodeId,
        state: &State,
        classes: &[Class],
    ) -> Option<u64> {
        let conflicts = self.nodes[id as usize].conflicts.clone();
        let mut pairs: Vec<(usize, usize, Class)> = conflicts
            .iter()
            .zip(classes)
            .map(|(c, &class)| (c.a.min(c.b), c.a.max(c.b), class))
            .collect();
        pairs.sort_unstable();
        let mut edges = Vec::new();
        for group in pairs.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
            let (a, b) = (group[0].0, group[0].1);
            // Unclassified (focal mode): any pair may cost extra, so WDG weighs each one.
            let best = if !self.optimal() {
                Class::Cardinal
            } else {
                group.iter().map(|p| p.2).min().unwrap_or(Class::Non)
            };
            // A pair with only non-cardinal conflicts rarely costs extra; leaving it out (weight
            // 0) keeps the cover admissible and saves its sub-search.
            // In a search of two agents (a WDG sub-search, or a two-agent instance) the pair's
            // sub-search would repeat this very search at every node: CG's weight instead.
            let cg = self.options.heuristic == HighLevelHeuristic::Cg || self.agents.len() <= 2;
            let weight = match best {
                Class::Non if self.optimal() => {
                    u64::from(self.dependent(a, b, state) == Some(true))
                }
                Class::Non => 0,
                // Unclassified, CG has no cardinal conflict to count.
                _ if cg && !self.optimal() => 0,
                class if cg => u64::from(class == Class::Cardinal),
                // Optimal paths that avoid each other: the pair pays nothing extra.
                Class::Semi if self.optimal() && self.dependent(a, b, state) == Some(false) => 0,
                _ => self.pair_weight(a, b, state)?,
            };
            if weight > 0 {
                edges.push((a, b, weight));
            }
        }
        let triples = if self.triples_on() {
            self.triples(&edges, state)
        } else {
            Vec::new()
        };
        if self.components_on() {
            let links: Vec<(usize, usize)> = pairs.iter().map(|&(a, b, _)| (a, b)).collect();
            return Some(self.components_cover(&links, &edges, &triples, state));
        }
        Some(heuristic::min_weighted_cover(
            &edges,
            &triples,
            &mut self.covers,
        ))
    }

    /// [`HighLevelHeuristic::WdgComponents`]: each connected component of the conflict graph
    /// (`links`, every conflicting pair) bounded by the larger of its pairs' and triples' cover
    /// and, for 3 to [`COMPONENT_MAX_AGENTS`] agents (fewer than the search's), what a CBS of its
    /// agents alone shows they pay over their paths. Admissible: the components share no agent,
    /// and below this node their agents' paths are a conflict-free plan of that CBS's problem.
    fn components_cover(
        &mut self,
        links: &[(usize, usize)],
        edges: &[(usize, usize, u64)],
        triples: &[heuristic::Triple],
        state: &State,
    ) -> u64 {
        let component_of = heuristic::components(links);
        let mut members: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
        for (&agent, &component) in &component_of {
            members.entry(component).or_default().push(agent);
        }
        let mut budget = COMPONENT_SEARCHES_PER_NODE;
        let mut total = 0;
        for (component, agents) in &members {
            let inside = |agent: &usize| component_of[agent] == *component;
            let edges: Vec<_> = edges.iter().filter(|e| inside(&e.0)).copied().collect();
            let triples: Vec<_> = triples
                .iter()
                .filter(|t| inside(&t.0[0]))
                .copied()
                .collect();
            let cover = heuristic::min_weighted_cover(&edges, &triples, &mut self.covers);
            let searched = (3..=COMPONENT_MAX_AGENTS).contains(&agents.len())
                && agents.len() < self.agents.len();
            let alone = if searched {
                self.component_weight(agents, state, &mut budget)
            } else {
                None
            };
            total += cover.max(alone.unwrap_or(0));
        }
        total
    }

    /// The extra cost the agents of one component (sorted) must pay together: remembered, or
    /// searched (WDG inside, [`WDG_NODE_LIMIT`] CT nodes) when `budget` allows one more search.
    fn component_weight(
        &mut self,
        agents: &[usize],
        state: &State,
        budget: &mut u32,
    ) -> Option<u64> {
        let key: Vec<(usize, SetId)> = agents.iter().map(|&a| (a, self.set_of(a, state))).collect();
        if let Some(&w) = self.component_weights.get(&key) {
            return w;
        }
        if *budget == 0 {
            return None;
        }
        *budget -= 1;
        self.stats.wdg_components += 1;
        let weight = self.group_weight(agents, state, HighLevelHeuristic::Wdg);
        self.memory +=
            entry_bytes(&self.component_weights) + key.len() * size_of::<(usize, SetId)>();
        self.component_weights.insert(key, weight);
        weight
    }

    /// [`HighLevelHeuristic::WdgComponents`]' components: where triples are weighed, on a uniform
    /// grid. On weighted site grids each sub-search runs to its budget slowly: the advice on
    /// `pit_mine` (searches of 300 CT nodes without a clock) took 228 s with them, 12 s without.
    fn components_on(&self) -> bool {
        self.options.heuristic == HighLevelHeuristic::WdgComponents
            && self.triples_on()
            && self.instance.grid().is_uniform()
    }

    /// WDG's triples: optimal mode with more than three agents (a search of three would weigh
    /// itself).
    fn triples_on(&self) -> bool {
        self.options.heuristic.weighs_triples() && self.optimal() && self.agents.len() > 3
    }

    /// Triples of agents that pay more together than their pairs' cover says: each agent with
    /// two of its neighbours in the weighted conflict graph (in a component of at most
    /// `heuristic::PACKING_LIMIT` agents), weighed by a 3-agent sub-search
    /// (at most [`TRIPLE_SEARCHES_PER_NODE`] new ones per node; the cache fills across nodes).
    /// Only those that can raise the cover are kept: a weight above the pairs' exact cover, or
    /// equal to it on a triangle (whose relaxation is below its exact cover).
    fn triples(&mut self, edges: &[(usize, usize, u64)], state: &State) -> Vec<heuristic::Triple> {
        let mut weight_of: FxMap<(usize, usize), u64> = FxMap::default();
        let mut neighbours: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
        for &(a, b, w) in edges {
            weight_of.insert((a.min(b), a.max(b)), w);
            neighbours.entry(a).or_default().push(b);
            neighbours.entry(b).or_default().push(a);
        }
        // Only components the packing bound takes (see `heuristic::PACKING_LIMIT`).
        let links: Vec<(usize, usize)> = edges.iter().map(|&(a, b, _)| (a, b)).collect();
        let component_of = heuristic::components(&links);
        let mut sizes: BTreeMap<usize, usize> = BTreeMap::new();
        for &c in component_of.values() {
            *sizes.entry(c).or_default() += 1;
        }
        let mut seen = BTreeSet::new();
        let mut triples = Vec::new();
        let mut budget = TRIPLE_SEARCHES_PER_NODE;
        for (&middle, around) in &neighbours {
            if sizes[&component_of[&middle]] > heuristic::PACKING_LIMIT {
                continue;
            }
            for (i, &x) in around.iter().enumerate() {
                for &y in &around[i + 1..] {
                    let mut group = [middle, x, y];
                    group.sort_unstable();
                    if !seen.insert(group) {
                        continue;
                    }
                    let [a, b, c] = group;
                    let pairs: Vec<(usize, usize, u64)> = [(a, b), (a, c), (b, c)]
                        .into_iter()
                        .filter_map(|(p, q)| weight_of.get(&(p, q)).map(|&w| (p, q, w)))
                        .collect();
                    let cover = heuristic::min_weighted_cover(&pairs, &[], &mut self.covers);
                    let Some(weight) = self.triple_weight(group, state, &mut budget) else {
                        continue;
                    };
                    if weight > cover || (pairs.len() == 3 && weight == cover) {
                        triples.push((group, weight));
                    }
                }
            }
        }
        triples
    }

    /// The extra cost the three agents of `group` must pay to avoid each other: remembered, or
    /// searched when `budget` allows one more search (`None` when it does not).
    fn triple_weight(&mut self, group: [usize; 3], state: &State, budget: &mut u32) -> Option<u64> {
        let key = group.map(|g| (g, self.set_of(g, state)));
        if let Some(&w) = self.triple_weights.get(&key) {
            return w;
        }
        if *budget == 0 {
            return None;
        }
        *budget -= 1;
        self.stats.wdg_triples += 1;
        let weight = self.group_weight(&group, state, HighLevelHeuristic::Cg);
        self.triple_weights.insert(key, weight);
        self.memory += entry_bytes(&self.triple_weights);
        weight
    }

    /// Whether no optimal paths of `a` and `b` avoid each other (by their MDDs): `Some(true)`
    /// means the pair pays at least 1 extra (the DG heuristic's edge), `Some(false)` that it
    /// pays nothing extra, `None` that the joint search gave up.
    pub(super) fn dependent(&mut self, a: usize, b: usize, state: &State) -> Option<bool> {
        let (a, b) = (a.min(b), a.max(b));
        let key = (a, self.set_of(a, state), b, self.set_of(b, state));
        if let Some(&d) = self.dependencies.get(&key) {
            return d;
        }
        // Past the deadline a node's many checks would delay the halt (real-time mode's CBS
        // share must stop on time): claim nothing, and do not remember it.
        if self
            .options
            .halt
            .deadline
            .is_some_and(|d| Instant::now() >= d)
        {
            return None;
        }
        let (mdd_a, mdd_b) = (self.mdd(a, state), self.mdd(b, state));
        self.stats.dependency_checks += 1;
        let grid = self.instance.grid();
        let d = Mdd::compatible(&mdd_a, &mdd_b, grid, DEPENDENCY_STATE_LIMIT).map(|c| !c);
        self.dependencies.insert(key, d);
        self.memory += entry_bytes(&self.dependencies);
        d
    }

    /// The extra cost agents `a` and `b` must pay to avoid each other, by a 2-agent CBS.
    fn pair_weight(&mut self, a: usize, b: usize, state: &State) -> Option<u64> {
        let key = (a, self.set_of(a, state), b, self.set_of(b, state));
        if let Some(&w) = self.pair_weights.get(&key) {
            return w;
        }
        self.stats.wdg_subproblems += 1;
        let weight = self.group_weight(&[a, b], state, HighLevelHeuristic::Zero);
        self.pair_weights.insert(key, weight);
        self.memory += entry_bytes(&self.pair_weights);
        weight
    }

    /// The extra cost the agents of `group` must pay together over their own paths, by a CBS of
    /// only them under their constraints, halted after [`WDG_NODE_LIMIT`] CT nodes (then its
    /// lower bound). `None`: the sub-search failed.
    fn group_weight(
        &mut self,
        group: &[usize],
        state: &State,
        heuristic: HighLevelHeuristic,
    ) -> Option<u64> {
        let options = Options {
            suboptimality: None,
            halt: Halt {
                deadline: self.options.halt.deadline,
                max_expansions: Some(WDG_NODE_LIMIT),
            },
            heuristic,
            ..self.options.clone()
        };
        let agents = group.iter().map(|&g| self.agents[g]).collect();
        let base = group
            .iter()
            .map(|&g| state.constraints[g].clone())
            .collect();
        let mut sub = Cbs::new(self.instance, &options, agents, base);
        // Optimal mode: the node's paths are optimal under these constraints, so the sub-search
        // starts from them and their MDDs instead of planning them again.
        if self.optimal() {
            let paths = group.iter().map(|&g| Rc::clone(&state.paths[g])).collect();
            let mdds = group.iter().map(|&g| self.mdd(g, state)).collect();
            sub = sub.starting_from(paths, mdds);
        }
        // The agents' own bounds: in focal mode their paths may cost more than that.
        let separate: u64 = group.iter().map(|&g| state.lbs[g]).sum();
        let weight = match sub.run() {
            Ok(outcome) => Some(
                outcome
                    .paths
                    .iter()
                    .map(|p| p.cost)
                    .sum::<u64>()
                    .saturating_sub(separate),
            ),
            Err(PlanError::Halted { lower_bound, .. }) => {
                Some(lower_bound.saturating_sub(separate))
            }
            Err(_) => None,
        };
        self.stats.low_level_expansions += sub.stats.low_level_expansions;
        self.stats.low_level_calls += sub.stats.low_level_calls;
        weight
    }
}
