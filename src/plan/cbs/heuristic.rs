//! The high-level heuristics' combinatorial core: a minimum edge-weighted vertex cover.
//!
//! CG and WDG both reduce to it: give each agent a non-negative extra cost `x_i` such that every
//! edge `(i, j, w)` has `x_i + x_j ≥ w`; the least total is an admissible heuristic, because each
//! edge's pair of agents must pay at least `w` more in any solution. Each connected component is
//! solved exactly by depth-first branch and bound when it is small; a larger one falls back to a
//! greedy matching (disjoint edges each force their own weight), which is still admissible.

use std::collections::BTreeMap;

/// Components larger than this use the matching bound instead of the exact search.
const EXACT_LIMIT: usize = 10;

/// A lower bound on (for small components, exactly) the minimum edge-weighted vertex cover.
pub(crate) fn min_weighted_cover(edges: &[(usize, usize, u64)]) -> u64 {
    let mut ids: BTreeMap<usize, usize> = BTreeMap::new();
    for &(a, b, _) in edges {
        let n = ids.len();
        ids.entry(a).or_insert(n);
        let n = ids.len();
        ids.entry(b).or_insert(n);
    }
    let n = ids.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut v: usize) -> usize {
        while parent[v] != v {
            parent[v] = parent[parent[v]];
            v = parent[v];
        }
        v
    }
    let local: Vec<(usize, usize, u64)> = edges
        .iter()
        .map(|&(a, b, w)| (ids[&a], ids[&b], w))
        .collect();
    for &(a, b, _) in &local {
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        parent[ra] = rb;
    }
    let mut components: BTreeMap<usize, Vec<(usize, usize, u64)>> = BTreeMap::new();
    for &(a, b, w) in &local {
        let r = root(&mut parent, a);
        components.entry(r).or_default().push((a, b, w));
    }
    components
        .values()
        .map(|component| cover_component(component))
        .sum()
}

fn cover_component(edges: &[(usize, usize, u64)]) -> u64 {
    let mut vertices: Vec<usize> = edges.iter().flat_map(|&(a, b, _)| [a, b]).collect();
    vertices.sort_unstable();
    vertices.dedup();
    if vertices.len() > EXACT_LIMIT {
        return greedy_matching(edges);
    }
    let index = |v: usize| vertices.binary_search(&v).unwrap_or(0);
    let n = vertices.len();
    let mut weight = vec![vec![0u64; n]; n];
    for &(a, b, w) in edges {
        let (i, j) = (index(a), index(b));
        weight[i][j] = weight[i][j].max(w);
        weight[j][i] = weight[i][j];
    }
    let mut best = greedy_cover(&weight);
    let mut x = vec![0u64; n];
    let mut budget = BRANCH_BUDGET;
    branch(&weight, 0, 0, &mut x, &mut best, &mut budget);
    if budget == 0 {
        // With weighted step costs the edge weights reach the hundreds and the exact search can
        // explode; a greedy matching is a weaker but still admissible bound.
        return greedy_matching(edges);
    }
    best
}

/// Branch-and-bound nodes one exact cover may visit before it falls back to the matching bound.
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

fn greedy_matching(edges: &[(usize, usize, u64)]) -> u64 {
    let mut sorted: Vec<(u64, usize, usize)> = edges.iter().map(|&(a, b, w)| (w, a, b)).collect();
    sorted.sort_unstable_by(|x, y| y.cmp(x));
    let mut used = std::collections::BTreeSet::new();
    let mut total = 0;
    for (w, a, b) in sorted {
        if !used.contains(&a) && !used.contains(&b) {
            used.insert(a);
            used.insert(b);
            total += w;
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn covers_are_minimal() {
        assert_eq!(min_weighted_cover(&[]), 0);
        // A triangle of unit edges needs two vertices.
        assert_eq!(min_weighted_cover(&[(0, 1, 1), (1, 2, 1), (0, 2, 1)]), 2);
        // A star: the centre pays the heaviest edge.
        assert_eq!(min_weighted_cover(&[(5, 1, 3), (5, 2, 2), (5, 3, 1)]), 3);
        // A path a–b–c with weights 2 and 3: x_b = 3 covers both.
        assert_eq!(min_weighted_cover(&[(0, 1, 2), (1, 2, 3)]), 3);
        // Two components add up.
        assert_eq!(min_weighted_cover(&[(0, 1, 2), (7, 8, 4)]), 6);
    }

    #[test]
    fn large_components_fall_back_to_an_admissible_matching() {
        let ring: Vec<(usize, usize, u64)> = (0..12).map(|i| (i, (i + 1) % 12, 1)).collect();
        let bound = min_weighted_cover(&ring);
        assert!((1..=6).contains(&bound));
    }
}
