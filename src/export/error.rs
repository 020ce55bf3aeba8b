//! The error type of the export layer.

use std::path::PathBuf;

/// Why an export failed. Every variant names the file it was writing.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExportError {
    /// The output file (or its temporary sibling) could not be written or renamed.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file we were writing.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The content to export is not valid for the format, e.g. a topic without a snapshot.
    #[error("cannot export {}: {reason}", path.display())]
    Invalid {
        /// The file we were writing.
        path: PathBuf,
        /// What is wrong with the content.
        reason: String,
    },
}
