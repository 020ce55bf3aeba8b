//! Conflicts between two paths: detection, cardinality and the split into two constraint sets.

use super::mdd::Mdd;
use crate::plan::constraints::Constraint;
use crate::plan::low_level::Path;
use crate::plan::{CellId, Grid};

/// What kind of conflict, with the data its split needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    /// Both agents in `cell` at `t`, neither sitting at its goal for good.
    Vertex { cell: CellId, t: u32 },
    /// Agent `a` moves `from → to` while `b` moves `to → from`, arriving at `t`.
    Edge { from: CellId, to: CellId, t: u32 },
    /// Agent `b` is at agent `a`'s goal at `t`, after `a`'s final arrival.
    Target { t: u32 },
}

/// Cardinal: both children cost more; semi: one does; non: neither (by the MDDs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Class {
    Cardinal = 0,
    Semi = 1,
    Non = 2,
}

/// A conflict between local agents `a` and `b`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Conflict {
    pub(crate) a: usize,
    pub(crate) b: usize,
    pub(crate) kind: Kind,
}

impl Conflict {
    pub(crate) fn time(&self) -> u32 {
        match self.kind {
            Kind::Vertex { t, .. } | Kind::Edge { t, .. } | Kind::Target { t } => t,
        }
    }

    pub(crate) fn involves(&self, agent: usize) -> bool {
        self.a == agent || self.b == agent
    }

    /// Cardinality from both agents' MDDs. For a target conflict `b`'s child is the barrier on
    /// `a`'s goal from `t` on (with target reasoning), which costs `b` more when every optimal
    /// path of it enters that goal at `t` or later, not only when all are there at `t`.
    pub(crate) fn classify(
        &self,
        mdd_a: &Mdd,
        mdd_b: &Mdd,
        goal_a: CellId,
        barrier: Option<&Grid>,
    ) -> Class {
        let (hard_a, hard_b) = match self.kind {
            Kind::Vertex { cell, t } => (
                mdd_a.singleton(t) == Some(cell),
                mdd_b.singleton(t) == Some(cell),
            ),
            Kind::Edge { from, to, t } => (
                mdd_a.singleton(t - 1) == Some(from) && mdd_a.singleton(t) == Some(to),
                mdd_b.singleton(t - 1) == Some(to) && mdd_b.singleton(t) == Some(from),
            ),
            Kind::Target { t } => (
                mdd_a.all_arrive_by(t),
                match barrier {
                    Some(grid) => !mdd_b.avoids(grid, &[(goal_a, t, u32::MAX)]),
                    None => mdd_b.singleton(t) == Some(goal_a),
                },
            ),
        };
        match (hard_a, hard_b) {
            (true, true) => Class::Cardinal,
            (false, false) => Class::Non,
            _ => Class::Semi,
        }
    }

    /// The two children: for each, the constraints it adds, per local agent. The agents named in
    /// a child are replanned in it, except the sitter's [`Constraint::FinishBy`], which its
    /// current path already meets.
    pub(crate) fn split(
        &self,
        goal_a: CellId,
        target_reasoning: bool,
    ) -> [Vec<(usize, Constraint)>; 2] {
        let (a, b) = (self.a, self.b);
        match self.kind {
            Kind::Vertex { cell, t } => [
                vec![(a, Constraint::Vertex { cell, t })],
                vec![(b, Constraint::Vertex { cell, t })],
            ],
            Kind::Edge { from, to, t } => [
                vec![(a, Constraint::Edge { from, to, t })],
                vec![(
                    b,
                    Constraint::Edge {
                        from: to,
                        to: from,
                        t,
                    },
                )],
            ],
            // "a arrives after t" must not forbid a from passing its goal at t: that would lose
            // the plans where a leaves its goal to make way and comes back.
            Kind::Target { t } if target_reasoning => [
                vec![(a, Constraint::FinishAfter { t })],
                vec![
                    (a, Constraint::FinishBy { t }),
                    (b, Constraint::Barrier { cell: goal_a, t }),
                ],
            ],
            Kind::Target { t } => [
                vec![(a, Constraint::Vertex { cell: goal_a, t })],
                vec![(b, Constraint::Vertex { cell: goal_a, t })],
            ],
        }
    }
}

/// Every conflict between the paths of local agents `a` and `b` (goals `goal_a`, `goal_b`).
pub(crate) fn find(
    a: usize,
    pa: &Path,
    goal_a: CellId,
    b: usize,
    pb: &Path,
    goal_b: CellId,
    out: &mut Vec<Conflict>,
) {
    let (arr_a, arr_b) = (pa.arrival(), pb.arrival());
    let horizon = arr_a.max(arr_b);
    for t in 0..=horizon {
        let (ca, cb) = (pa.at(t), pb.at(t));
        if ca == cb {
            let kind = Kind::Target { t };
            if t >= arr_a && ca == goal_a {
                out.push(Conflict { a, b, kind });
            } else if t >= arr_b && cb == goal_b {
                out.push(Conflict { a: b, b: a, kind });
            } else {
                out.push(Conflict {
                    a,
                    b,
                    kind: Kind::Vertex { cell: ca, t },
                });
            }
        } else if t > 0 && pa.at(t - 1) == cb && pb.at(t - 1) == ca {
            out.push(Conflict {
                a,
                b,
                kind: Kind::Edge {
                    from: cb,
                    to: ca,
                    t,
                },
            });
        }
        if t >= arr_a && t >= arr_b {
            break;
        }
    }
}
