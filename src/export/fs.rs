//! Atomic file writes for the exports, with the export layer's error.

use std::path::Path;

use super::ExportError;

/// Writes `bytes` to `path` atomically (see [`crate::atomic::write_atomic`]).
///
/// # Errors
/// [`ExportError::Io`] naming `path` when the directory is missing or unwritable, the disk is full,
/// or the rename fails; nothing is left behind then.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    crate::atomic::write_atomic(path, bytes).map_err(|source| ExportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/dir/out.bcfzip");
        let err = super::write_atomic(&path, b"x").unwrap_err();
        assert!(err.to_string().contains("out.bcfzip"), "{err}");
    }
}
