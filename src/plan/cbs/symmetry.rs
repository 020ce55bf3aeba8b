//! Symmetry reasoning: rectangle and corridor conflicts, each split by one pair of constraint
//! sets instead of the many vertex splits the plain conflict would take; and the split of two
//! dependent agents.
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
//!   On a uniform grid, with the MDDs, an agent's rectangle may start at an *entry*: an MDD
//!   singleton `(e, t_e)` on its path from which it went straight to `v`. Its barrier then keeps
//!   only the MDD's states: a path in such a state at `τ(c)`, continued by an optimal path, is
//!   optimal (uniform costs), so it passed the singleton and went monotonically from `e` to `c`.
//!   An entry behind the other's in both directions still makes a rectangle, cornered at the
//!   other's entry, where a wall closes the side the agent behind could otherwise cross by
//!   ([`Wall`]).
//! - **Dependency** (not a symmetry, but split the same way): two agents whose MDDs hold no
//!   conflict-free pair of paths each arrive later in one child (see [`Split::dependency`]).
//! - **Corridor** (after Li et al. 2020): a conflict in a chain of cells with exactly two free
//!   neighbours each, between end cells `e1`, `e2` (`k` steps apart), neither agent starting
//!   inside. Agent `a` "not in `e2` during `0 ..= min(T'_a − 1, T_b + k)`", agent `b` "not in `e1`
//!   during `0 ..= min(T'_b − 1, T_a + k)`", where `T_a` is the earliest time `a` can be in `e2`
//!   and `T'_a` the earliest without using the corridor. Reaching the far end before `T'` means
//!   crossing the corridor, two opposite crossings cannot overlap in time, so the later one ends
//!   after the earlier one's end + 1 + `k`.

use super::conflict::{Conflict, Kind};
use super::mdd::Mdd;
use crate::plan::constraints::Constraint;
use crate::plan::hash::FxMap;
use crate::plan::instance::UNREACHABLE;
use crate::plan::low_level::Path;
use crate::plan::{CellId, Grid, Instance};

/// Which reasoning a split comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Symmetry {
    Rectangle,
    Corridor,
    /// Not a symmetry: two agents no pair of whose optimal paths avoids each other.
    Dependency,
}

/// A symmetric split: the constraints each child adds, per local agent.
#[derive(Clone, Debug)]
pub(crate) struct Split {
    pub(crate) symmetry: Symmetry,
    pub(crate) children: [Vec<(usize, Constraint)>; 2],
}

impl Split {
    /// The split of two dependent agents (no pair of their optimal paths is conflict-free, see
    /// `Mdd::compatible`) on a uniform grid, where an agent costs more exactly when it arrives
    /// later: child 1 makes `agents[0]` arrive after `arrivals[0]`, child 2 `agents[1]` after
    /// `arrivals[1]`. Every conflict-free pair of paths has one agent off its optimal cost, so
    /// it meets a child, and each child raises its agent's cost: a cardinal split.
    pub(crate) fn dependency(agents: [usize; 2], arrivals: [u32; 2]) -> Split {
        let child = |i: usize| vec![(agents[i], Constraint::FinishAfter { t: arrivals[i] })];
        Split {
            symmetry: Symmetry::Dependency,
            children: [child(0), child(1)],
        }
    }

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

/// The rectangle split of `c`, if its agents' paths make one. With `mdds` (the agents' MDDs, for
/// optimal paths) on a grid of uniform cost, an agent's rectangle may start at an MDD singleton
/// on its path, not only at its start.
pub(crate) fn rectangle(
    c: &Conflict,
    paths: [&Path; 2],
    instance: &Instance,
    mdds: Option<[&Mdd; 2]>,
) -> Option<Split> {
    let Kind::Vertex { cell: v, t } = c.kind else {
        return None;
    };
    let grid = instance.grid();
    let xy = |id: CellId| coordinates(grid, id);
    let v_xy = xy(v);
    let manhattan = |a: (i64, i64), b: (i64, i64)| (a.0 - b.0).abs() + (a.1 - b.1).abs();
    // Entries: the times an agent's rectangle may start at, earliest (largest rectangle) first.
    // The start always qualifies when the path went straight from it to `v`; a later cell needs
    // its MDD to make it a singleton (see the module docs for why, and why costs must be uniform).
    let singletons = mdds.filter(|_| grid.is_uniform());
    let entries = |i: usize| -> Vec<u32> {
        let path = paths[i];
        let mut out = Vec::new();
        for e in (0..=t).rev() {
            if manhattan(xy(path.at(e)), v_xy) != i64::from(t - e) {
                break;
            }
            if e == 0 || singletons.is_some_and(|m| m[i].singleton(e) == Some(path.at(e))) {
                out.push(e);
            }
        }
        out.reverse();
        out.truncate(MAX_ENTRIES);
        out
    };
    let (entries_0, entries_1) = (entries(0), entries(1));
    entries_0.iter().find_map(|&e0| {
        entries_1
            .iter()
            .find_map(|&e1| rectangle_from([e0, e1], c, v_xy, paths, instance, singletons))
    })
}

/// The side of a rectangle that walls close, when one agent's entry is behind the other's in
/// both directions (west and north of it, heading south-east). The rectangle's corner is then
/// the ahead agent's entry, and the agent behind must cross the rectangle by the side left open:
/// with a [`Wall::North`] (blocked cells along the outside of the north side, past the corner) it
/// can only come in from the west, so it is the horizontal agent; with a [`Wall::West`], the
/// vertical one. Coming in at the corner itself meets the ahead agent there at its entry time.
#[derive(Clone, Copy)]
enum Wall {
    North,
    West,
}

/// The column and row of `id`, signed (rectangles mirror them).
fn coordinates(grid: &Grid, id: CellId) -> (i64, i64) {
    let cell = grid.cell(id);
    (i64::from(cell.x), i64::from(cell.y))
}

/// Entries per agent a rectangle search tries (the earliest ones, which give the largest).
const MAX_ENTRIES: usize = 8;

/// The rectangle split of vertex conflict `c` (at `v_xy`) whose agents enter at times `entries`
/// (each one a start or an MDD singleton of `mdds`), if the entries and paths make one.
fn rectangle_from(
    entries: [u32; 2],
    c: &Conflict,
    v_xy: (i64, i64),
    paths: [&Path; 2],
    instance: &Instance,
    mdds: Option<[&Mdd; 2]>,
) -> Option<Split> {
    let grid = instance.grid();
    let xy = |id: CellId| coordinates(grid, id);
    let entry_cells = [paths[0].at(entries[0]), paths[1].at(entries[1])];
    let e = [xy(entry_cells[0]), xy(entry_cells[1])];
    let sign = |d: i64| d.signum();
    let orient = |d0: i64, d1: i64| match (sign(d0), sign(d1)) {
        (0, 0) => None,
        (0, s) | (s, 0) => Some(s),
        (s0, s1) if s0 == s1 => Some(s0),
        _ => None,
    };
    let dx = orient(v_xy.0 - e[0].0, v_xy.0 - e[1].0)?;
    let dy = orient(v_xy.1 - e[0].1, v_xy.1 - e[1].1)?;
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
    let s = [norm(entry_cells[0]), norm(entry_cells[1])];
    let open = |x: i64, y: i64| back(x, y).is_some_and(|cell| grid.cost(cell).is_some());
    // The horizontal agent enters west of (or level with) the other and south of (or level
    // with) it. An entry behind the other's in both directions leaves a rectangle only where
    // walls close a side of it: see `Wall`.
    let (h, w, wall) = if s[0].0 <= s[1].0 && s[0].1 >= s[1].1 {
        (0, 1, None)
    } else if s[1].0 <= s[0].0 && s[1].1 >= s[0].1 {
        (1, 0, None)
    } else {
        let (back_agent, ahead) = if s[0].0 < s[1].0 { (0, 1) } else { (1, 0) };
        let q = s[ahead];
        // The ahead agent crosses from its entry, the rectangle's corner: down if it goes
        // straight on that way, else across.
        let down = paths[ahead]
            .cells
            .get(entries[ahead] as usize + 1)
            .is_some_and(|&next| norm(next) == (q.0, q.1 + 1));
        // Only a wall right beside the corner: an open cell there leaves a strip one cell wide.
        if down && !open(q.0 + 1, q.1 - 1) {
            (back_agent, ahead, Some(Wall::North))
        } else if !down && !open(q.0 - 1, q.1 + 1) {
            (ahead, back_agent, Some(Wall::West))
        } else {
            return None;
        }
    };
    let (sh, sw) = (s[h], s[w]);
    if sh == sw {
        return None;
    }
    let rs = match wall {
        None => (sw.0, sh.1),
        Some(Wall::North) => sw,
        Some(Wall::West) => sh,
    };
    // Each path's monotone stretch from its entry on.
    let stretch = |i: usize| -> Vec<(i64, i64)> {
        let cells = &paths[i].cells;
        let (mut at, mut out) = (s[i], vec![s[i]]);
        for &cell in cells.iter().skip(entries[i] as usize + 1) {
            let next = norm(cell);
            if next != (at.0 + 1, at.1) && next != (at.0, at.1 + 1) {
                break;
            }
            out.push(next);
            at = next;
        }
        out
    };
    let (ph, pw) = (stretch(h), stretch(w));
    let end_h = *ph.last().expect("non-empty");
    let end_w = *pw.last().expect("non-empty");
    // Row of the horizontal agent when it first reaches column `x`, column of the vertical
    // agent when it first reaches row `y`.
    let row_at = |x: i64| ph.iter().find(|p| p.0 == x).map(|p| p.1);
    let col_at = |y: i64| pw.iter().find(|p| p.1 == y).map(|p| p.0);
    let (mut gx, mut gy) = (end_h.0, end_w.1);
    // How far the wall runs along the side it closes, from the corner on.
    match wall {
        None => {}
        Some(Wall::North) => {
            let mut x = rs.0;
            while x < gx && !open(x + 1, rs.1 - 1) {
                x += 1;
            }
            gx = x;
        }
        Some(Wall::West) => {
            let mut y = rs.1;
            while y < gy && !open(rs.0 - 1, y + 1) {
                y += 1;
            }
            gy = y;
        }
    }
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
    // Both agents are in cell (x, y) at `x + y - level` on their monotone stretches: the entries
    // are synchronised, as both stretches reach `v` at the conflict's time.
    let level = sh.0 + sh.1 - i64::from(entries[h]);
    debug_assert_eq!(level, sw.0 + sw.1 - i64::from(entries[w]));
    // An agent entering after its start is only barred from the MDD's states on the barrier:
    // being there is what proves it came through its entry.
    let barrier = |agent: usize, cells: &mut dyn Iterator<Item = (i64, i64)>| -> Vec<Constraint> {
        let mdd = mdds.filter(|_| entries[agent] > 0).map(|m| m[agent]);
        cells
            .filter_map(|(x, y)| {
                let cell = back(x, y)?;
                grid.cost(cell)?;
                let t = u32::try_from(x + y - level).ok()?;
                if mdd.is_some_and(|m| !m.contains(cell, t)) {
                    return None;
                }
                Some(Constraint::Vertex { cell, t })
            })
            .collect()
    };
    let east = barrier(h, &mut (rs.1..=gy).map(|y| (gx, y)));
    let south = barrier(w, &mut (rs.0..=gx).map(|x| (x, gy)));
    // Each child must exclude its agent's current path, or the split would not progress.
    let crosses = |agent: usize, barrier: &[Constraint]| {
        barrier.iter().any(|k| match *k {
            Constraint::Vertex { cell, t } => paths[agent].at(t) == cell,
            _ => false,
        })
    };
    if !crosses(h, &east) || !crosses(w, &south) {
        return None;
    }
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
