//! [`AdviseError`]: why no advice could be measured.

use crate::plan::PlanError;

/// An error of the advice layer: the baseline itself cannot be planned.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AdviseError {
    /// The current layout is not a valid planning problem, or has no plan at all.
    #[error("cannot plan the current layout: {0}")]
    Plan(#[from] PlanError),
    /// The baseline needs more CT nodes than the budget, even bounded-suboptimal.
    #[error(
        "the current layout is not planned within {budget} CT nodes, even within {w} × the lower bound; raise the budget (--budget)"
    )]
    Unsolved {
        /// The budget of expanded CT nodes.
        budget: u64,
        /// The fallback suboptimality tried.
        w: f64,
    },
}
