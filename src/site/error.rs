//! [`SiteError`]: everything that can go wrong between products and a planning grid.

use std::path::PathBuf;

/// An error of the site layer. Each variant says where (rules or fleet file and line, product
/// GlobalId, cell) and what was expected.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SiteError {
    /// A rules or fleet file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A rules file is not valid: TOML syntax, unknown key or role, bad regex, bad number.
    #[error("{}:{line}: {message}", path.display())]
    Rules {
        /// The rules file (`<built-in>` for the defaults).
        path: PathBuf,
        /// 1-based line of the offending value.
        line: usize,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A fleet file is not valid.
    #[error("{}:{line}: {message}", path.display())]
    Fleet {
        /// The fleet file.
        path: PathBuf,
        /// 1-based line of the offending value.
        line: usize,
        /// What is wrong and what was expected.
        message: String,
    },
    /// Nothing in the model has a footprint the grid could be laid over.
    #[error("nothing to rasterise: no IfcSite footprint and no mapped product with a footprint")]
    EmptyExtent,
    /// The grid would be unreasonably large for the chosen cell size.
    #[error(
        "the grid would be {width} x {height} cells at {cell_size} m; use a larger --cell-size (at most {max} cells)"
    )]
    GridTooLarge {
        /// Cells along x.
        width: usize,
        /// Cells along y.
        height: usize,
        /// The cell size in metres.
        cell_size: f64,
        /// The largest number of cells accepted.
        max: usize,
    },
    /// The cell size is not a positive finite length.
    #[error("cell size must be a positive number of metres, got {0}")]
    BadCellSize(f64),
    /// Every cell of the grid is blocked or unknown.
    #[error("the grid has no free cell: every one of the {n_cells} cells is blocked or unknown")]
    NoFreeCells {
        /// Number of cells in the grid.
        n_cells: usize,
    },
    /// The model has logistic points but no gate to reach them from.
    #[error(
        "the site has logistic points ({points}) but no gate; map a gate (IfcDoor or proxy named 'Gate…', role `gate`) so access cells can be found"
    )]
    NoGate {
        /// The logistic points' names, comma separated.
        points: String,
    },
    /// A logistic point has no free cell reachable from the gates near it.
    #[error(
        "logistic point '{name}' ({global_id}) at cell ({x}, {y}) has no free cell reachable from the gate(s) within {max_distance} cells; it sits inside an obstacle or a closed area"
    )]
    NoAccessCell {
        /// The point's name.
        name: String,
        /// The point's GlobalId.
        global_id: String,
        /// Column of the point's centroid cell.
        x: i64,
        /// Row of the point's centroid cell.
        y: i64,
        /// How far (in cells) the search looked.
        max_distance: usize,
    },
    /// An output file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// The 1-based line of byte offset `offset` in `text`.
pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}
