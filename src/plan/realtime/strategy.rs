//! The paper's four real-time strategies (Xiang et al. 2021, section "real-time"), each turned
//! into a planning order: the machines that move first, and the machines held back at their
//! starts and planned after them, with a sentence per machine that says why.
//!
//! Every strategy starts from the machines' independent cheapest paths (no other machine around),
//! the paper's initial paths.

use std::collections::BTreeMap;

use rustc_hash::FxHashMap;

use super::Strategy;
use super::rng::Rng;
use crate::plan::{CellId, Instance};

/// A planning order: `first` in order, then `held` (held back at their starts) in order.
pub(super) struct Order {
    /// The machines that move first, in planning order.
    pub(super) first: Vec<usize>,
    /// The machines held back, in planning order.
    pub(super) held: Vec<usize>,
    /// Why each machine (by index) moves first or is held back.
    pub(super) reasons: Vec<String>,
}

/// Each agent's cheapest path ignoring the others (the paper's initial paths), read off its
/// distance table: from each cell, the first neighbour (in the grid's fixed order) whose step
/// cost plus cost-to-go equals the cell's own cost-to-go. No search, so it costs only the paths'
/// lengths even for a thousand machines.
pub(super) fn independent_paths(instance: &Instance) -> Vec<Vec<CellId>> {
    let grid = instance.grid();
    (0..instance.n_agents())
        .map(|i| {
            let goal = instance.goal(i);
            let weight = instance.priority(i);
            let mut cell = instance.start(i);
            let mut path = vec![cell];
            while cell != goal {
                let here = instance.h(i, cell).unwrap_or(0);
                let next = grid.neighbours(cell).iter().copied().find(|&c| {
                    instance
                        .h(i, c)
                        .is_some_and(|h| h + weight * grid.free_cost(c) == here)
                });
                // A validated instance reaches every goal, so the table always has a way down.
                let Some(next) = next else { break };
                path.push(next);
                cell = next;
            }
            path
        })
        .collect()
}

/// The order `strategy` gives, from the independent paths `initial`; strategy 1 ranks by the
/// conflicts CBS `counted` per pair of agents (initial and updated) when it has them, else by
/// the conflicts among the independent paths.
pub(super) fn order(
    strategy: Strategy,
    instance: &Instance,
    initial: &[Vec<CellId>],
    counted: Option<&BTreeMap<(usize, usize), u64>>,
    rng: &mut Rng,
) -> Order {
    match strategy {
        Strategy::MostConflicts => match counted {
            Some(pairs) => most_conflicts(instance, pairs.clone(), "CBS met"),
            None => {
                let pairs = pair_conflicts(initial).into_iter().collect();
                most_conflicts(instance, pairs, "its initial path had")
            }
        },
        Strategy::SameDirection => same_direction(instance),
        Strategy::IndependentRegions => independent_regions(instance, initial, rng),
        Strategy::LowerCostFirst => lower_cost_first(instance),
    }
}

/// Conflicts between every pair of independent paths: `(a, b)` with `a < b` → count. An agent
/// past its path's end sits at its goal.
fn pair_conflicts(paths: &[Vec<CellId>]) -> FxHashMap<(usize, usize), u64> {
    let makespan = paths.iter().map(Vec::len).max().unwrap_or(0);
    let at = |p: &Vec<CellId>, t: usize| p[t.min(p.len() - 1)];
    let mut pairs: FxHashMap<(usize, usize), u64> = FxHashMap::default();
    let mut here: FxHashMap<CellId, usize> = FxHashMap::default();
    let mut add = |a: usize, b: usize| *pairs.entry((a.min(b), a.max(b))).or_default() += 1;
    for t in 0..makespan {
        here.clear();
        for (i, p) in paths.iter().enumerate() {
            if let Some(&j) = here.get(&at(p, t)) {
                add(i, j);
            } else {
                here.insert(at(p, t), i);
            }
        }
        if t + 1 < makespan {
            for (i, p) in paths.iter().enumerate() {
                let (from, to) = (at(p, t), at(p, t + 1));
                if from == to {
                    continue;
                }
                // A swap: whoever was in our next cell is in our old cell next.
                if let Some(&j) = here.get(&to)
                    && j > i
                    && at(&paths[j], t + 1) == from
                {
                    add(i, j);
                }
            }
        }
    }
    pairs
}

/// Strategy 1: hold back the machines with the most conflicts, one by one, counting again after
/// each removal, until the rest have conflict-free initial paths.
fn most_conflicts(
    instance: &Instance,
    pairs: BTreeMap<(usize, usize), u64>,
    counted: &str,
) -> Order {
    let n = instance.n_agents();
    let mut partners: Vec<Vec<(usize, u64)>> = vec![Vec::new(); n];
    let mut count = vec![0u64; n];
    // A sorted map, so the removal order does not depend on the hash order.
    for ((a, b), c) in pairs {
        partners[a].push((b, c));
        partners[b].push((a, c));
        count[a] += c;
        count[b] += c;
    }
    let initial_count = count.clone();
    let mut held_flag = vec![false; n];
    let mut held = Vec::new();
    let mut at_removal = vec![0u64; n];
    loop {
        let worst = (0..n)
            .filter(|&i| !held_flag[i])
            .max_by_key(|&i| (count[i], std::cmp::Reverse(i)));
        let Some(worst) = worst.filter(|&i| count[i] > 0) else {
            break;
        };
        held_flag[worst] = true;
        at_removal[worst] = count[worst];
        held.push(worst);
        for &(b, c) in &partners[worst] {
            if !held_flag[b] {
                count[b] -= c;
            }
        }
    }
    // The least troublesome of the held-back machines go first among them.
    held.reverse();
    let first: Vec<usize> = (0..n).filter(|&i| !held_flag[i]).collect();
    let reasons = (0..n)
        .map(|i| {
            if held_flag[i] {
                format!(
                    "planned after the others: {counted} {} conflicts with the others, \
                     {} still when it was removed",
                    initial_count[i], at_removal[i]
                )
            } else if initial_count[i] == 0 {
                "moves first: its initial path meets no other machine".to_string()
            } else {
                format!(
                    "moves first: its {} initial conflicts were all with machines held back",
                    initial_count[i]
                )
            }
        })
        .collect();
    Order {
        first,
        held,
        reasons,
    }
}

const DIRECTIONS: [&str; 4] = ["north", "west", "east", "south"];

/// The main direction from start to goal (row 0 is north), as an index into [`DIRECTIONS`].
fn direction(instance: &Instance, agent: usize) -> usize {
    let a = &instance.agents()[agent];
    let dx = i64::from(a.goal.x) - i64::from(a.start.x);
    let dy = i64::from(a.goal.y) - i64::from(a.start.y);
    match (dx.abs() >= dy.abs(), dx >= 0, dy >= 0) {
        (true, false, _) => 1,
        (true, true, _) => 2,
        (false, _, false) => 0,
        (false, _, true) => 3,
    }
}

/// Strategy 2: the largest group of machines with the same main direction moves first; the
/// other groups, largest first, are held back.
fn same_direction(instance: &Instance) -> Order {
    let n = instance.n_agents();
    let dirs: Vec<usize> = (0..n).map(|i| direction(instance, i)).collect();
    let mut size = [0usize; 4];
    for &d in &dirs {
        size[d] += 1;
    }
    let mut groups: Vec<usize> = (0..4).filter(|&d| size[d] > 0).collect();
    groups.sort_by_key(|&d| (std::cmp::Reverse(size[d]), d));
    let lead = groups[0];
    let mut first = Vec::new();
    let mut held = Vec::new();
    for &d in &groups {
        let mut members: Vec<usize> = (0..n).filter(|&i| dirs[i] == d).collect();
        members.sort_by_key(|&i| (instance.single_agent_cost(i), i));
        if d == lead {
            first = members;
        } else {
            held.extend(members);
        }
    }
    let reasons = (0..n)
        .map(|i| {
            if dirs[i] == lead {
                format!(
                    "moves first: it heads {} with {} other machines, the largest group",
                    DIRECTIONS[lead],
                    size[lead] - 1
                )
            } else {
                format!(
                    "planned after the others: it heads {}, not {} like the {} machines that move first",
                    DIRECTIONS[dirs[i]], DIRECTIONS[lead], size[lead]
                )
            }
        })
        .collect();
    Order {
        first,
        held,
        reasons,
    }
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Strategy 3: machines whose initial paths share a cell form a sub-region; one machine chosen
/// at random from each sub-region moves first (they cannot meet), the others are held back.
fn independent_regions(instance: &Instance, initial: &[Vec<CellId>], rng: &mut Rng) -> Order {
    let n = instance.n_agents();
    let mut parent: Vec<usize> = (0..n).collect();
    let mut owner: FxHashMap<CellId, usize> = FxHashMap::default();
    for (i, path) in initial.iter().enumerate() {
        for &cell in path {
            match owner.get(&cell) {
                Some(&j) => {
                    let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                    parent[a.max(b)] = a.min(b);
                }
                None => {
                    owner.insert(cell, i);
                }
            }
        }
    }
    let root: Vec<usize> = (0..n).map(|i| find(&mut parent, i)).collect();
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        members[root[i]].push(i);
    }
    let mut first = Vec::new();
    let mut held = Vec::new();
    for group in members.iter().filter(|g| !g.is_empty()) {
        let pick = group[rng.below(group.len())];
        first.push(pick);
        let mut rest: Vec<usize> = group.iter().copied().filter(|&i| i != pick).collect();
        rest.sort_by_key(|&i| (instance.single_agent_cost(i), i));
        held.extend(rest);
    }
    let reasons = (0..n)
        .map(|i| {
            let size = members[root[i]].len();
            if size == 1 {
                "moves first: its initial path shares no cell with any other machine".to_string()
            } else if first.contains(&i) {
                format!("moves first: drawn at random from its sub-region of {size} machines whose paths cross")
            } else {
                format!(
                    "planned after the others: its sub-region of {size} machines whose paths cross lets one go first"
                )
            }
        })
        .collect();
    Order {
        first,
        held,
        reasons,
    }
}

/// Strategy 4: the machines with the lower estimated cost (alone on the site) move first; those
/// above the median are held back, cheapest first.
fn lower_cost_first(instance: &Instance) -> Order {
    let n = instance.n_agents();
    let mut by_cost: Vec<usize> = (0..n).collect();
    by_cost.sort_by_key(|&i| (instance.single_agent_cost(i), i));
    let median = instance.single_agent_cost(by_cost[(n - 1) / 2]);
    let (first, held): (Vec<usize>, Vec<usize>) = by_cost
        .iter()
        .partition(|&&i| instance.single_agent_cost(i) <= median);
    let reasons = (0..n)
        .map(|i| {
            let cost = instance.single_agent_cost(i);
            if cost <= median {
                format!("moves first: its estimated cost {cost} is at most the median {median}")
            } else {
                format!(
                    "planned after the others: its estimated cost {cost} is above the median {median}"
                )
            }
        })
        .collect();
    Order {
        first,
        held,
        reasons,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::instance::fixture::{self, Trip};

    /// The trips on an open 5 × 5 grid.
    fn instance(agents: &[Trip]) -> Instance {
        fixture::instance(".....\n.....\n.....\n.....\n.....", agents)
    }

    #[test]
    fn strategy_one_ranks_by_the_conflicts_cbs_counted() {
        // The independent paths say a0 is the trouble maker; CBS's tally says a2 and a1 are.
        let inst = instance(&[((2, 0), (2, 4)), ((0, 2), (4, 2)), ((0, 3), (4, 3))]);
        let initial = independent_paths(&inst);
        let counted = BTreeMap::from([((1, 2), 5)]);
        let order = order(
            Strategy::MostConflicts,
            &inst,
            &initial,
            Some(&counted),
            &mut Rng::new(1),
        );
        assert_eq!(order.held, vec![1], "ties go to the lower index");
        assert_eq!(order.first, vec![0, 2]);
        assert!(
            order.reasons[1].contains("CBS met 5"),
            "{}",
            order.reasons[1]
        );
    }

    #[test]
    fn the_worst_trouble_maker_is_held_back() {
        // a0 meets a1 at (2, 2) at time 2; a2 meets nobody.
        let inst = instance(&[((2, 0), (2, 4)), ((0, 2), (4, 2)), ((0, 3), (4, 3))]);
        let initial = independent_paths(&inst);
        let order = most_conflicts(
            &inst,
            pair_conflicts(&initial).into_iter().collect(),
            "its initial path had",
        );
        let pairs = pair_conflicts(&initial);
        assert!(pairs.keys().all(|&(a, _)| a == 0), "{pairs:?}");
        assert_eq!(order.held, vec![0]);
        assert_eq!(order.first, vec![1, 2]);
    }

    #[test]
    fn the_largest_direction_group_goes_first() {
        let inst = instance(&[((0, 0), (4, 0)), ((0, 1), (3, 1)), ((4, 4), (0, 4))]);
        let order = same_direction(&inst);
        assert_eq!(order.first, vec![1, 0]);
        assert_eq!(order.held, vec![2]);
        assert!(order.reasons[2].contains("west"), "{}", order.reasons[2]);
    }

    #[test]
    fn cheaper_machines_go_first() {
        let inst = instance(&[((0, 0), (4, 4)), ((0, 1), (1, 1)), ((4, 0), (4, 2))]);
        let order = lower_cost_first(&inst);
        assert_eq!(order.first, vec![1, 2]);
        assert_eq!(order.held, vec![0]);
    }

    #[test]
    fn one_machine_per_sub_region_goes_first() {
        let inst = instance(&[((0, 0), (4, 0)), ((1, 0), (3, 0)), ((0, 4), (4, 4))]);
        let initial = independent_paths(&inst);
        let order = independent_regions(&inst, &initial, &mut Rng::new(3));
        assert_eq!(order.first.len(), 2);
        assert!(order.first.contains(&2));
        assert_eq!(order.held.len(), 1);
    }
}
