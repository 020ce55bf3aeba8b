//! Symmetry reasoning: rectangle and corridor conflicts, each split by one pair of constraint
//! sets instead of the many vertex splits the plain conflict would take.
//!
//! Both splits are *mutually disjunctive*: every pair of conflict-free paths satisfies at least
//! one child, so no solution is lost. The arguments only use time (one step per move, starts at
//! time 0) and the grid's shape, never the step costs, so both are sound for any cell weights and
//! priorities; weights only decide whether a split raises a child's cost, which the caller reads
//! off the MDDs (docs/planning.md, "Symmetry reasoning", has the proofs).
//!
//! - **Rectangle** (after Li et al. 2019, RM-CBS): a vertex conflict at `(v, t)` where both agents
//!   reached `v` in exactly `t` = Manhattan-distance steps from their starts, heading the same
//!   quadrant. Then the starts lie on one anti-diagonal and *every* monotone path of either agent
//!   is at cell `c` at the same time `τ(c)`. A rectangle `R` between the starts' corner `Rs` and a
//!   far corner `Rg` is crossed west→east by one agent's monotone prefix and north→south by the
//!   other's. Barrier `B_h` (the east side of `R`, each cell `c` at `τ(c)`) forbids the first,
//!   `B_v` (the south side) the second: an agent at a barrier cell at `τ(c)` went there
//!   monotonically (it cannot be there sooner), a west–east and a north–south crossing of `R`
//!   share a cell, and both are there at the same `τ`: a collision.
//! - **Corridor** (after Li et al. 2020): a conflict in a chain of cells with exactly two free
//!   neighbours each, between end cells `e1`, `e2` (`k` steps apart), neither agent starting
//!   inside. Agent `a` "not in `e2` during `0 ..= min(T'_a − 1, T_b + k)`", agent `b` "not in `e1`
//!   during `0 ..= min(T'_b − 1, T_a + k)`", where `T_a` is the earliest time `a` can be in `e2`
//!   and `T'_a` the earliest without using the corridor. Reaching the far end before `T'` means
//!   crossing the corridor, two opposite crossings cannot overlap in time, so the later one ends
//!   after the earlier one's end + 1 + `k`.

use super::conflict::{Conflict, Kind};
use crate::plan::constraints::Constraint;
use crate::plan::hash::FxMap;
use crate::plan::instance::UNREACHABLE;
use crate::plan::low_level::Path;
use crate::plan::{CellId, Grid, Instance};

/// Which symmetry a split breaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Symmetry {
    Rectangle,
    Corridor,
}

/// A symmetric split: the constraints each child adds, per local agent.
#[derive(Clone, Debug)]
pub(crate) struct Split {
    pub(crate) symmetry: Symmetry,
    pub(crate) children: [Vec<(usize, Constraint)>; 2],
}

impl Split {
    /// The `(cell, from, to)` states child `i` forbids its agent (for the MDD test).
    pub(crate) fn forbidden(&self, i: usize) -> (usize, Vec<(CellId, u32, u32)>) {
        let agent = self.children[i].first().map_or(0, |&(a, _)| a);
        let states = self.children[i]
            .iter()
            .filter_map(|&(_, c)| match c {
                Constraint::Vertex { cell, t } => Some((cell, t, t)),
                Constraint::Range { cell, from, to } => Some((cell, from, to)),
                _ => None,
            })
            .collect();
        (agent, states)
    }
}

/// Earliest arrivals avoiding a corridor, memoised per search: `(instance agent, target cell,
/// a corridor cell)` → the earliest time found, or a lower bound when the bounded search stopped.
#[derive(Default)]
pub(crate) struct CorridorTimes(FxMap<(usize, CellId, CellId), (u32, bool)>);

/// The rectangle split of `c`, if its agents' paths make one; local agents `c.a`, `c.b` have
/// instance agents `agents`.
pub(crate) fn rectangle(
    c: &Conflict,
    paths: [&Path; 2],
    agents: [usize; 2],
    instance: &Instance,
) -> Option<Split> {
    let Kind::Vertex { cell: v, t } = c.kind else {
        return None;
    };
    let grid = instance.grid();
    let xy = |id: CellId| {
        let cell = grid.cell(id);
        (i64::from(cell.x), i64::from(cell.y))
    };
    let v_xy = xy(v);
    let starts = [xy(instance.start(agents[0])), xy(instance.start(agents[1]))];
    // Both must have made only progress towards `v`.
    for s in starts {
        if (v_xy.0 - s.0).abs() + (v_xy.1 - s.1).abs() != i64::from(t) {
            return None;
        }
    }
    let sign = |d: i64| d.signum();
    let orient = |d0: i64, d1: i64| match (sign(d0), sign(d1)) {
        (0, 0) => None,
        (0, s) | (s, 0) => Some(s),
        (s0, s1) if s0 == s1 => Some(s0),
        _ => None,
    };
    let dx = orient(v_xy.0 - starts[0].0, v_xy.0 - starts[1].0)?;
    let dy = orient(v_xy.1 - starts[0].1, v_xy.1 - starts[1].1)?;
    // Normalised coordinates: both agents head towards larger X and Y.
    let norm = |id: CellId| {
        let (x, y) = xy(id);
        (dx * x, dy * y)
    };
    let back = |x: i64, y: i64| -> Option<CellId> {
        let (x, y) = (dx * x, dy * y);
        if x < 0 || y < 0 {
            return None;
        }
        grid.id(crate::plan::Cell::new(
            u32::try_from(x).ok()?,
            u32::try_from(y).ok()?,
        ))
    };
    let s = [
        norm(instance.start(agents[0])),
        norm(instance.start(agents[1])),
    ];
    // The horizontal agent starts west of the other (and so south of it, on one anti-diagonal).
    let (h, w) = if s[0].0 < s[1].0 { (0, 1) } else { (1, 0) };
    let (sh, sw) = (s[h], s[w]);
    let rs = (sw.0, sh.1);
    let prefix = |p: &Path| -> Vec<(i64, i64)> {
        let mut out = vec![norm(p.cells[0])];
        for &cell in &p.cells[1..] {
            let (x, y) = norm(cell);
            let &(px, py) = out.last().expect("starts with the start");
            if (x, y) == (px + 1, py) || (x, y) == (px, py + 1) {
                out.push((x, y));
            } else {
                break;
            }
        }
        out
    };
    let (ph, pw) = (prefix(paths[h]), prefix(paths[w]));
    let end_h = *ph.last().expect("non-empty");
    let end_w = *pw.last().expect("non-empty");
    // Row of the horizontal agent when it first reaches column `x`, column of the vertical
    // agent when it first reaches row `y`.
    let row_at = |x: i64| ph.iter().find(|p| p.0 == x).map(|p| p.1);
    let col_at = |y: i64| pw.iter().find(|p| p.1 == y).map(|p| p.0);
    let (mut gx, mut gy) = (end_h.0, end_w.1);
    loop {
        let ok_h = row_at(gx).is_some_and(|r| r <= gy);
        let ok_w = col_at(gy).is_some_and(|c| c <= gx);
        if ok_h && ok_w {
            break;
        }
        if !ok_h {
            gx -= 1;
        }
        if !ok_w {
            gy -= 1;
        }
        if gx < rs.0 || gy < rs.1 {
            return None;
        }
    }
    if gx == rs.0 && gy == rs.1 {
        return None;
    }
    let level = sh.0 + sh.1;
    let barrier = |cells: &mut dyn Iterator<Item = (i64, i64)>| -> Vec<Constraint> {
        cells
            .filter_map(|(x, y)| {
                let cell = back(x, y)?;
                grid.cost(cell)?;
                Some(Constraint::Vertex {
                    cell,
                    t: u32::try_from(x + y - level).ok()?,
                })
            })
            .collect()
    };
    let east = barrier(&mut (rs.1..=gy).map(|y| (gx, y)));
    let south = barrier(&mut (rs.0..=gx).map(|x| (x, gy)));
    let local = [c.a, c.b];
    Some(Split {
        symmetry: Symmetry::Rectangle,
        children: [
            east.into_iter().map(|k| (local[h], k)).collect(),
            south.into_iter().map(|k| (local[w], k)).collect(),
        ],
    })
}

/// The corridor split of `c`, if it lies in a corridor both agents cross in opposite directions.
pub(crate) fn corridor(
    c: &Conflict,
    paths: [&Path; 2],
    agents: [usize; 2],
    instance: &Instance,
    memo: &mut CorridorTimes,
) -> Option<Split> {
    let grid = instance.grid();
    let cell = match c.kind {
        Kind::Vertex { cell, .. } => cell,
        Kind::Edge { to, .. } if grid.neighbours(to).len() == 2 => to,
        Kind::Edge { from, .. } => from,
        Kind::Target { .. } => return None,
    };
    let (ends, inner) = chain(grid, cell)?;
    let k = inner.len() as u32 + 1;
    let starts = [instance.start(agents[0]), instance.start(agents[1])];
    if starts.iter().any(|s| inner.contains(s)) {
        return None;
    }
    let local = [c.a, c.b];
    for (x, y) in [(0, 1), (1, 0)] {
        // Agent `x` heads for `ends[1]`, agent `y` for `ends[0]`.
        let (exit_x, exit_y) = (ends[1], ends[0]);
        let (tx, ty) = (
            instance.earliest(agents[x], exit_x),
            instance.earliest(agents[y], exit_y),
        );
        if tx == UNREACHABLE || ty == UNREACHABLE {
            continue;
        }
        let limit_x = ty + k;
        let limit_y = tx + k;
        let bypass_x = memo.bypass(instance, agents[x], exit_x, &inner, limit_x + 1);
        let bypass_y = memo.bypass(instance, agents[y], exit_y, &inner, limit_y + 1);
        let (Some(lx), Some(ly)) = (
            limit_x
                .min(bypass_x)
                .checked_sub(u32::from(bypass_x <= limit_x)),
            limit_y
                .min(bypass_y)
                .checked_sub(u32::from(bypass_y <= limit_y)),
        ) else {
            continue;
        };
        let visits = |p: &Path, at: CellId, until: u32| (0..=until).any(|t| p.at(t) == at);
        if visits(paths[x], exit_x, lx) && visits(paths[y], exit_y, ly) {
            let range = |cell, to| Constraint::Range { cell, from: 0, to };
            return Some(Split {
                symmetry: Symmetry::Corridor,
                children: [
                    vec![(local[x], range(exit_x, lx))],
                    vec![(local[y], range(exit_y, ly))],
                ],
            });
        }
    }
    None
}

/// The corridor through `cell`: its two end cells and the cells between them, each with exactly
/// two free neighbours; `None` when `cell` is not such a cell or the chain closes into a loop.
fn chain(grid: &Grid, cell: CellId) -> Option<([CellId; 2], Vec<CellId>)> {
    if grid.neighbours(cell).len() != 2 {
        return None;
    }
    let mut inner = vec![cell];
    let mut ends = [cell; 2];
    for (side, &first) in grid.neighbours(cell).iter().enumerate() {
        let (mut prev, mut at) = (cell, first);
        while grid.neighbours(at).len() == 2 {
            if at == cell || inner.len() > grid.n_cells() {
                return None;
            }
            inner.push(at);
            let next = grid.neighbours(at).iter().copied().find(|&n| n != prev)?;
            (prev, at) = (at, next);
        }
        ends[side] = at;
    }
    (ends[0] != ends[1]).then_some((ends, inner))
}

impl CorridorTimes {
    /// The earliest time `agent` can be in `target` without entering `inner`, or `cap` when that
    /// is `cap` or later (a bounded search: only whether it comes before `cap` matters).
    fn bypass(
        &mut self,
        instance: &Instance,
        agent: usize,
        target: CellId,
        inner: &[CellId],
        cap: u32,
    ) -> u32 {
        let key = (agent, target, inner[0]);
        if let Some(&(time, exact)) = self.0.get(&key)
            && (exact || time >= cap)
        {
            return time.min(cap);
        }
        let grid = instance.grid();
        let start = instance.start(agent);
        let mut seen = vec![false; grid.n_cells()];
        seen[start.idx()] = true;
        for &c in inner {
            seen[c.idx()] = true;
        }
        let mut frontier = vec![start];
        let mut time = 0;
        let found = loop {
            if frontier.contains(&target) {
                break Some(time);
            }
            if frontier.is_empty() || time >= cap {
                break None;
            }
            let mut next = Vec::new();
            for cell in frontier {
                for &to in grid.neighbours(cell) {
                    if !seen[to.idx()] {
                        seen[to.idx()] = true;
                        next.push(to);
                    }
                }
            }
            frontier = next;
            time += 1;
        };
        let entry = match found {
            Some(t) => (t, true),
            // An exhausted search proves there is no bypass at all.
            None if time < cap => (UNREACHABLE, true),
            None => (cap, false),
        };
        self.0.insert(key, entry);
        entry.0.min(cap)
    }
}
