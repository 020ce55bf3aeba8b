//! The high-level heuristics' combinatorial core: a minimum edge-weighted vertex cover.
//!
//! CG and WDG both reduce to it: give each agent a non-negative extra cost `x_i` such that every
//! edge `(i, j, w)` has `x_i + x_j ≥ w`; the least total is an admissible heuristic, because each
//! edge's pair of agents must pay at least `w` more in any solution. Each connected component is
//! solved exactly by depth-first branch and bound when it is small; a larger one is bounded by
//! the cover's linear relaxation, rounded up (costs are integers), which is still admissible.

use std::collections::BTreeMap;

/// Components larger than this use the relaxation's bound instead of the exact search.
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
    fn large_components_are_bounded_by_the_relaxation() {
        // An odd ring of 11 unit edges: the relaxation is 5.5 (every x = 1/2), rounded up the
        // exact cover of 6, where a matching only proves 5.
        let ring: Vec<(usize, usize, u64)> = (0..11).map(|i| (i, (i + 1) % 11, 1)).collect();
        assert_eq!(min_weighted_cover(&ring), 6);
        // A star of 11 leaves: the centre pays the heaviest edge.
        let star: Vec<(usize, usize, u64)> = (1..=11).map(|i| (0, i, i as u64)).collect();
        assert_eq!(min_weighted_cover(&star), 11);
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
    fn brute_force_cover(n: usize, edges: &[(usize, usize, u64)]) -> u64 {
        let top = edges.iter().map(|e| e.2).max().unwrap_or(0);
        let mut x = vec![0u64; n];
        let mut best = u64::MAX;
        loop {
            if edges.iter().all(|&(a, b, w)| x[a] + x[b] >= w) {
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
            let exact = brute_force_cover(n, &edges);
            assert_eq!(min_weighted_cover(&edges), exact, "{edges:?}");
            assert!(relaxed_cover(&weight) <= exact, "{edges:?}");
        }
    }
}
