//! The pipeline's error: a stage's own error, or a stage file that cannot be read or used.

use std::path::PathBuf;

use crate::advise::AdviseError;
use crate::export::ExportError;
use crate::ifc::IfcError;
use crate::plan::PlanError;
use crate::site::SiteError;

/// Why a pipeline stage failed. [`PipelineError::is_internal`] tells bad input (the user's to
/// fix) from an output that cannot be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// The model cannot be read.
    #[error(transparent)]
    Ifc(#[from] IfcError),
    /// The rules, the fleet file or grid.json cannot be read or used, or the grid cannot be built.
    #[error(transparent)]
    Site(#[from] SiteError),
    /// The fleet cannot be planned as given (the deadline passing is [`PlanError::Halted`]).
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The site cannot be planned within the advisor's budget.
    #[error(transparent)]
    Advise(#[from] AdviseError),
    /// The model's site grid cannot be built (nothing to rasterise, too many cells…).
    #[error("cannot build the site grid of {}: {source}", path.display())]
    Grid {
        /// The model.
        path: PathBuf,
        /// Why.
        source: SiteError,
    },
    /// The grid files cannot be written (an internal error).
    #[error("cannot write the grid files: {0}")]
    SiteOutput(#[source] SiteError),
    /// An export cannot be written (an internal error).
    #[error(transparent)]
    Export(#[from] ExportError),
    /// A stage file (plan.json, advice.json) cannot be read.
    #[error("cannot read {} ({hint}): {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Which stage writes it.
        hint: &'static str,
        /// Why.
        source: std::io::Error,
    },
    /// A stage file's content, or an input, that cannot be used; `what` says what was expected.
    #[error("{}: {what}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong and what was expected.
        what: String,
    },
}

impl PipelineError {
    /// Whether the failure is ours (an output that cannot be written) rather than the input's.
    pub fn is_internal(&self) -> bool {
        matches!(
            self,
            PipelineError::SiteOutput(_) | PipelineError::Export(_)
        )
    }

    /// Whether planning stopped at the deadline without a complete plan.
    pub fn is_incomplete(&self) -> bool {
        matches!(self, PipelineError::Plan(PlanError::Halted { .. }))
    }

    pub(super) fn invalid(path: impl Into<PathBuf>, what: impl Into<String>) -> PipelineError {
        PipelineError::Invalid {
            path: path.into(),
            what: what.into(),
        }
    }
}
