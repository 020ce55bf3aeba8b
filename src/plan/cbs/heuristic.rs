//! The high-level heuristics' combinatorial core: a minimum edge-weighted vertex cover.
//!
//! CG and WDG both reduce to it: give each agent a non-negative extra cost `x_i` such that every
//! edge `(i, j, w)` has `x_i + x_j ≥ w`; the least total is an admissible heuristic, because each
//! edge's pair of agents must pay at least `w` more in any solution. Each connected component is
//! solved exactly by depth-first branch and bound when it is small; a larger one is bounded by
//! the cover's linear relaxation, rounded up (costs are integers), which is still admissible.
//! WDG with triples adds groups of three agents (`x_a + x_b + x_c ≥ w`), bounded through the
//! relaxation's dual: a packing of the groups.

use std::collections::BTreeMap;

use crate::plan::hash::FxMap;

/// Components larger than this use the relaxation's bound instead of the exact search.
const EXACT_LIMIT: usize = 10;

/// A lower bound on the minimum cover of the pair `edges` and the agent `triples` (each triple's
/// agents must pay at least its weight more together). For small components without triples it
/// is the exact cover.
pub(crate) fn min_weighted_cover(
    edges: &[(usize, usize, u64)],
    triples: &[Triple],
    cache: &mut CoverCache,
) -> u64 {
    let mut links: Vec<(usize, usize)> = edges.iter().map(|&(a, b, _)| (a, b)).collect();
    for &([a, b, c], _) in triples {
        links.extend([(a, b), (b, c)]);
    }
    let component_of = components(&links);
    let mut components: BTreeMap<usize, Groups> = BTreeMap::new();
    for &edge in edges {
        let c = component_of[&edge.0];
        components.entry(c).or_default().0.push(edge);
    }
    for &triple in triples {
        let c = component_of[&triple.0[0]];
        components.entry(c).or_default().1.push(triple);
    }
    components
        .into_values()
        .map(|groups| cache.cover(groups))
        .sum()
}

/// Each vertex of the graph of `links` and the id of its connected component (one of its
/// vertices).
pub(crate) fn components(links: &[(usize, usize)]) -> BTreeMap<usize, usize> {
    let mut ids: BTreeMap<usize, usize> = BTreeMap::new();
    for &(a, b) in links {
        for v in [a, b] {
            let n = ids.len();
            ids.entry(v).or_insert(n);
        }
    }
    let mut parent: Vec<usize> = (0..ids.len()).collect();
    fn root(parent: &mut [usize], mut v: usize) -> usize {
        while parent[v] != v {
            parent[v] = parent[parent[v]];
            v = parent[v];
        }
        v
    }
    for &(a, b) in links {
        let (ra, rb) = (root(&mut parent, ids[&a]), root(&mut parent, ids[&b]));
        parent[ra] = rb;
    }
    let vertex_at: Vec<usize> = {
        let mut at = vec![0; ids.len()];
        for (&v, &i) in &ids {
            at[i] = v;
        }
        at
    };
    ids.iter()
        .map(|(&v, &i)| (v, vertex_at[root(&mut parent, i)]))
        .collect()
}

/// A component's pairs and triples.
type Groups = (Vec<(usize, usize, u64)>, Vec<Triple>);

/// Bounds of the components that are dear to bound (ten pairs or more, or with triples), by
/// their groups: a CT node's children keep most of its components as they are.
#[derive(Default)]
pub(crate) struct CoverCache {
    bounds: FxMap<Groups, u64>,
}

/// Components larger than this are bounded by their pairs alone: the packing's dense simplex
/// grows as the cube of the component (on maze-32-32-2 with 100 agents, components of about a
/// hundred agents took 70 % of the run).
pub(crate) const PACKING_LIMIT: usize = 48;

/// The agents of `edges`, sorted, each once.
fn vertices_of(edges: &[(usize, usize, u64)]) -> Vec<usize> {
    let mut vertices: Vec<usize> = edges.iter().flat_map(|&(a, b, _)| [a, b]).collect();
    vertices.sort_unstable();
    vertices.dedup();
    vertices
}

/// Components a [`CoverCache`] remembers before it starts afresh (a few MiB).
const CACHED_COMPONENTS: usize = 4096;

impl CoverCache {
    /// The bound of one component, remembered when it was dear to find.
    fn cover(&mut self, (mut edges, mut triples): Groups) -> u64 {
        let dear = !triples.is_empty() || edges.len() >= EXACT_LIMIT;
        if !dear {
            return cover_component(&edges);
        }
        edges.sort_unstable();
        triples.sort_unstable();
        let key = (edges, triples);
        if let Some(&bound) = self.bounds.get(&key) {
            return bound;
        }
        let (edges, triples) = &key;
        let pairs = cover_component(edges);
        let bound = if triples.is_empty() || vertices_of(edges).len() > PACKING_LIMIT {
            pairs
        } else {
            pairs.max(packing_bound(edges, triples))
        };
        if self.bounds.len() >= CACHED_COMPONENTS {
            self.bounds.clear();
        }
        self.bounds.insert(key, bound);
        bound
    }
}

/// Three agents and the extra cost they must pay together.
pub(crate) type Triple = ([usize; 3], u64);

fn cover_component(edges: &[(usize, usize, u64)]) -> u64 {
    if edges.is_empty() {
        return 0;
    }
    let vertices = vertices_of(edges);
    let index = |v: usize| vertices.binary_search(&v).unwrap_or(0);
    let n = vertices.len();
    let mut weight = vec![vec![0u64; n]; n];
    for &(a, b, w) in edges {
        let (i, j) = (index(a), index(b));
        weight[i][j] = weight[i][j].max(w);
        weight[j][i] = weight[i][j];
    }
    if n > EXACT_LIMIT {
        return relaxed_cover(&weight);
    }
    let mut best = greedy_cover(&weight);
    let mut x = vec![0u64; n];
    let mut budget = BRANCH_BUDGET;
    branch(&weight, 0, 0, &mut x, &mut best, &mut budget);
    if budget == 0 {
        // With weighted step costs the edge weights reach the hundreds and the exact search can
        // explode; the relaxation is a weaker but still admissible bound.
        return relaxed_cover(&weight);
    }
    best
}

/// Branch-and-bound nodes one exact cover may visit before it falls back to the relaxation.
const BRANCH_BUDGET: u32 = 20_000;

/// A feasible cover (an upper bound) to start the branch and bound from.
fn greedy_cover(weight: &[Vec<u64>]) -> u64 {
    let n = weight.len();
    let mut x = vec![0u64; n];
    for i in 0..n {
        for j in 0..i {
            x[i] = x[i].max(weight[i][j].saturating_sub(x[j]));
        }
    }
    x.iter().sum()
}

fn branch(
    weight: &[Vec<u64>],
    i: usize,
    sum: u64,
    x: &mut Vec<u64>,
    best: &mut u64,
    budget: &mut u32,
) {
    if sum >= *best || *budget == 0 {
        return;
    }
    *budget -= 1;
    if i == weight.len() {
        *best = sum;
        return;
    }
    // The least value meeting the edges to earlier vertices; larger values up to the heaviest
    // incident edge may help later ones.
    let low = (0..i)
        .map(|j| weight[i][j].saturating_sub(x[j]))
        .max()
        .unwrap_or(0);
    let high = (i + 1..weight.len())
        .map(|j| weight[i][j])
        .max()
        .unwrap_or(0)
        .max(low);
    for value in low..=high {
        x[i] = value;
        branch(weight, i + 1, sum + value, x, best, budget);
    }
    x[i] = 0;
}

/// A lower bound on the cover of pairs and triples together, by linear programming duality: any
/// packing `y ≥ 0` of the groups (each agent's groups summing to at most 1) proves that every
/// cover costs at least `Σ w · y`, since `Σ_i x_i ≥ Σ_S y_S Σ_{i∈S} x_i ≥ Σ_S y_S w_S`. The
/// packing comes from a primal simplex started at `y = 0` (feasible at every pivot, so a capped
/// run still gives a bound), scaled back into feasibility against rounding errors.
fn packing_bound(edges: &[(usize, usize, u64)], triples: &[Triple]) -> u64 {
    let mut groups: Vec<(Vec<usize>, u64)> =
        edges.iter().map(|&(a, b, w)| (vec![a, b], w)).collect();
    groups.extend(triples.iter().map(|&(t, w)| (t.to_vec(), w)));
    let mut vertices: Vec<usize> = groups.iter().flat_map(|g| g.0.iter().copied()).collect();
    vertices.sort_unstable();
    vertices.dedup();
    let (n, m) = (vertices.len(), groups.len());
    // Tableau rows: one per agent, over the m group columns, n slack columns and the right side.
    let width = m + n + 1;
    let mut tableau = vec![0.0f64; n * width];
    for (j, (members, _)) in groups.iter().enumerate() {
        for v in members {
            let i = vertices.binary_search(v).unwrap_or(0);
            tableau[i * width + j] = 1.0;
        }
    }
    for i in 0..n {
        tableau[i * width + m + i] = 1.0;
        tableau[i * width + m + n] = 1.0;
    }
    let mut reduced: Vec<f64> = groups.iter().map(|g| g.1 as f64).collect();
    reduced.resize(m + n, 0.0);
    let mut basis: Vec<usize> = (m..m + n).collect();
    const EPS: f64 = 1e-9;
    // Dantzig's rule (the largest reduced cost enters) takes few pivots; it may cycle on
    // degenerate pivots, which the cap cuts short: every pivot keeps the packing feasible.
    for _ in 0..4 * (n + m) {
        let (enter, &best) = reduced
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))
            .unwrap_or((0, &0.0));
        if best <= EPS {
            break;
        }
        let mut leave: Option<(f64, usize, usize)> = None;
        for i in 0..n {
            let a = tableau[i * width + enter];
            if a > EPS {
                let ratio = tableau[i * width + m + n] / a;
                let better = leave
                    .is_none_or(|(r, b, _)| ratio < r - EPS || (ratio <= r + EPS && basis[i] < b));
                if better {
                    leave = Some((ratio, basis[i], i));
                }
            }
        }
        // Unbounded cannot happen (every column has a 1 in a row bounded by 1).
        let Some((_, _, row)) = leave else { break };
        let pivot = tableau[row * width + enter];
        for k in 0..width {
            tableau[row * width + k] /= pivot;
        }
        for i in 0..n {
            let factor = tableau[i * width + enter];
            if i != row && factor != 0.0 {
                for k in 0..width {
                    tableau[i * width + k] -= factor * tableau[row * width + k];
                }
            }
        }
        let factor = reduced[enter];
        for k in 0..m + n {
            reduced[k] -= factor * tableau[row * width + k];
        }
        basis[row] = enter;
    }
    let mut y = vec![0.0f64; m];
    for (i, &b) in basis.iter().enumerate() {
        if b < m {
            y[b] = tableau[i * width + m + n].max(0.0);
        }
    }
    let mut load = vec![0.0f64; n];
    for (j, (members, _)) in groups.iter().enumerate() {
        for v in members {
            load[vertices.binary_search(v).unwrap_or(0)] += y[j];
        }
    }
    let scale = load.iter().fold(1.0f64, |a, &b| a.max(b));
    let value: f64 = groups
        .iter()
        .zip(&y)
        .map(|(g, &y)| g.1 as f64 * y)
        .sum::<f64>()
        / scale;
    // Rounding up is sound for integer covers; the margin keeps float noise from adding a unit.
    (value - 1e-6).ceil().max(0.0) as u64
}

/// The linear relaxation of the cover (real `x_i ≥ 0`), rounded up: a lower bound on the integer
/// cover. By Egerváry's theorem the relaxation is half the heaviest assignment of the bipartite
/// double cover (each vertex once as a row and once as a column, `weight[i][j]` between row `i`
/// and column `j`): a cover `x` gives the double cover the cover `(x, x)`, and a double cover's
/// cover `(r, c)` gives back `(r + c) / 2`. On the conflict graphs of maze-32-32-2 and
/// room-64-64-8 with 50 agents, which form components of 14 to 38 agents, it beats the greedy
/// matching this replaced at nine nodes in ten, by 1 to 7.
fn relaxed_cover(weight: &[Vec<u64>]) -> u64 {
    max_weight_assignment(weight).div_ceil(2)
}

/// The heaviest total weight of a perfect assignment of rows to columns of a square matrix,
/// by the Hungarian method with potentials, `O(n³)`.
fn max_weight_assignment(weight: &[Vec<u64>]) -> u64 {
    let n = weight.len();
    // Minimise the cost `-w`. Index 0 is a virtual column that starts each augmenting search.
    let cost = |row: usize, column: usize| -(weight[row - 1][column - 1] as i64);
    let mut row_potential = vec![0i64; n + 1];
    let mut column_potential = vec![0i64; n + 1];
    // The row each column is assigned to (0: none yet).
    let mut row_of = vec![0usize; n + 1];
    let mut previous = vec![0usize; n + 1];
    for row in 1..=n {
        row_of[0] = row;
        let mut column = 0;
        let mut slack = vec![i64::MAX; n + 1];
        let mut visited = vec![false; n + 1];
        // Grow a tree of tight edges from `row` until it reaches an unassigned column.
        while row_of[column] != 0 {
            visited[column] = true;
            let from = row_of[column];
            let mut delta = i64::MAX;
            let mut next = 0;
            for j in 1..=n {
                if visited[j] {
                    continue;
                }
                let reduced = cost(from, j) - row_potential[from] - column_potential[j];
                if reduced < slack[j] {
                    slack[j] = reduced;
                    previous[j] = column;
                }
                if slack[j] < delta {
                    delta = slack[j];
                    next = j;
                }
            }
            for j in 0..=n {
                if visited[j] {
                    row_potential[row_of[j]] += delta;
                    column_potential[j] -= delta;
                } else {
                    slack[j] -= delta;
                }
            }
            column = next;
        }
        // Flip the assignment along the path back to the virtual column.
        while column != 0 {
            let back = previous[column];
            row_of[column] = row_of[back];
            column = back;
        }
    }
    (1..=n).map(|j| weight[row_of[j] - 1][j - 1]).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cover(edges: &[(usize, usize, u64)], triples: &[Triple]) -> u64 {
        min_weighted_cover(edges, triples, &mut CoverCache::default())
    }

    #[test]
    fn cached_components_keep_their_bound_in_any_order() {
        let mut cache = CoverCache::default();
        let ring: Vec<(usize, usize, u64)> = (0..11).map(|i| (i, (i + 1) % 11, 2)).collect();
        let triples = [([0, 1, 2], 5)];
        let first = min_weighted_cover(&ring, &triples, &mut cache);
        let reversed: Vec<_> = ring.iter().rev().copied().collect();
        assert_eq!(min_weighted_cover(&reversed, &triples, &mut cache), first);
        assert_eq!(cache.bounds.len(), 1);
        assert_eq!(first, cover(&ring, &triples));
    }

    #[test]
    fn covers_are_minimal() {
        assert_eq!(cover(&[], &[]), 0);
        // A triangle of unit edges needs two vertices.
        assert_eq!(cover(&[(0, 1, 1), (1, 2, 1), (0, 2, 1)], &[]), 2);
        // A star: the centre pays the heaviest edge.
        assert_eq!(cover(&[(5, 1, 3), (5, 2, 2), (5, 3, 1)], &[]), 3);
        // A path a–b–c with weights 2 and 3: x_b = 3 covers both.
        assert_eq!(cover(&[(0, 1, 2), (1, 2, 3)], &[]), 3);
        // Two components add up.
        assert_eq!(cover(&[(0, 1, 2), (7, 8, 4)], &[]), 6);
    }

    #[test]
    fn large_components_are_bounded_by_the_relaxation() {
        // An odd ring of 11 unit edges: the relaxation is 5.5 (every x = 1/2), rounded up the
        // exact cover of 6, where a matching only proves 5.
        let ring: Vec<(usize, usize, u64)> = (0..11).map(|i| (i, (i + 1) % 11, 1)).collect();
        assert_eq!(cover(&ring, &[]), 6);
        // A star of 11 leaves: the centre pays the heaviest edge.
        let star: Vec<(usize, usize, u64)> = (1..=11).map(|i| (0, i, i as u64)).collect();
        assert_eq!(cover(&star, &[]), 11);
    }

    #[test]
    fn assignments_are_the_heaviest() {
        assert_eq!(max_weight_assignment(&[]), 0);
        // The diagonal (1 + 1) loses to the anti-diagonal (3 + 4).
        assert_eq!(max_weight_assignment(&[vec![1, 3], vec![4, 1]]), 7);
        let weight = vec![vec![7, 5, 1], vec![2, 8, 3], vec![6, 4, 9]];
        assert_eq!(max_weight_assignment(&weight), 24);
    }

    /// Every cover of a small random graph, by brute force over `x_i ∈ 0..=max w`.
    fn brute_force_cover(n: usize, edges: &[(usize, usize, u64)], triples: &[Triple]) -> u64 {
        let top = edges
            .iter()
            .map(|e| e.2)
            .chain(triples.iter().map(|t| t.1))
            .max()
            .unwrap_or(0);
        let mut x = vec![0u64; n];
        let mut best = u64::MAX;
        loop {
            let pairs_met = edges.iter().all(|&(a, b, w)| x[a] + x[b] >= w);
            if pairs_met
                && triples
                    .iter()
                    .all(|&([a, b, c], w)| x[a] + x[b] + x[c] >= w)
            {
                best = best.min(x.iter().sum());
            }
            let Some(i) = (0..n).find(|&i| x[i] < top) else {
                return best;
            };
            x[i] += 1;
            x[..i].fill(0);
        }
    }

    #[test]
    fn triples_raise_the_cover() {
        // A triangle of unit pairs costs 2; together the three must pay 3.
        let triangle = [(0, 1, 1), (1, 2, 1), (0, 2, 1)];
        assert_eq!(cover(&triangle, &[([0, 1, 2], 3)]), 3);
        // A path a–b–c whose middle agent covers both pairs with 1, while the three pay 2.
        assert_eq!(cover(&[(0, 1, 1), (1, 2, 1)], &[([0, 1, 2], 2)]), 2);
        // A triple no heavier than its pairs' cover changes nothing.
        assert_eq!(cover(&[(0, 1, 4), (1, 2, 1)], &[([0, 1, 2], 3)]), 4);
        // Triples alone link agents into one component: two disjoint triples of weight 2, joined
        // by a pair of weight 1 between them.
        let joined = [(2, 3, 1)];
        let both = [([0, 1, 2], 2), ([3, 4, 5], 2)];
        assert_eq!(cover(&joined, &both), 4);
    }

    #[test]
    fn the_relaxation_never_exceeds_the_exact_cover() {
        // A fixed xorshift stream: the same graphs on every run.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut below = |n: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n as u64) as usize
        };
        for _ in 0..300 {
            let n = 2 + below(5);
            let mut edges = Vec::new();
            for a in 0..n {
                for b in a + 1..n {
                    if below(2) == 0 {
                        edges.push((a, b, 1 + below(3) as u64));
                    }
                }
            }
            let mut weight = vec![vec![0u64; n]; n];
            for &(a, b, w) in &edges {
                weight[a][b] = w;
                weight[b][a] = w;
            }
            let exact = brute_force_cover(n, &edges, &[]);
            assert_eq!(cover(&edges, &[]), exact, "{edges:?}");
            assert!(relaxed_cover(&weight) <= exact, "{edges:?}");
            // Random triples on top: the packing bound must stay at or below the exact cover, and
            // within the factor 3 that bounds a 3-uniform cover's relaxation gap.
            let mut triples = Vec::new();
            for a in 0..n {
                for b in a + 1..n {
                    for c in b + 1..n {
                        if below(3) == 0 {
                            triples.push(([a, b, c], 1 + below(5) as u64));
                        }
                    }
                }
            }
            let exact = brute_force_cover(n, &edges, &triples);
            let bound = cover(&edges, &triples);
            assert!(bound <= exact, "{edges:?} {triples:?}: {bound} > {exact}");
            if !edges.is_empty() || !triples.is_empty() {
                assert!(
                    packing_bound(&edges, &triples) * 3 >= exact,
                    "{edges:?} {triples:?}"
                );
            }
        }
    }
}
