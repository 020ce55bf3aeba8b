//! Errors and warnings of the IFC layer, each saying where in the file it happened.

use std::fmt;
use std::path::PathBuf;

use super::EntityId;

/// Where a problem sits in a STEP file; displays as `site.ifc:412 (#1207)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The file as the caller named it.
    pub path: PathBuf,
    /// 1-based line number, 0 when unknown.
    pub line: u32,
    /// The entity instance involved, when there is one.
    pub entity: Option<EntityId>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if self.line > 0 {
            write!(f, ":{}", self.line)?;
        }
        if let Some(id) = self.entity {
            write!(f, " ({id})")?;
        }
        Ok(())
    }
}

/// Why an IFC file could not be read. Every variant says where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IfcError {
    /// The file could not be read from disk.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The path names a directory.
    #[error("{} is a directory, expected an IFC (STEP) file", path.display())]
    IsDirectory {
        /// The directory.
        path: PathBuf,
    },
    /// The file holds no bytes, or only whitespace.
    #[error("{} is empty, expected an IFC (STEP) file starting with `ISO-10303-21;`", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The file does not start like a STEP physical file at all.
    #[error("{}:1: not an IFC (STEP) file: expected `ISO-10303-21;`, found {found:?}", path.display())]
    NotStep {
        /// The file.
        path: PathBuf,
        /// The first bytes, printable characters only.
        found: String,
    },
    /// The STEP text breaks the grammar.
    #[error("{at}: expected {expected}, found {found:?}")]
    Syntax {
        /// Where.
        at: Location,
        /// What the grammar wants here.
        expected: &'static str,
        /// What the file holds instead (shortened).
        found: String,
    },
    /// The header names no schema or one this tool cannot read.
    #[error("{}: schema {schema:?} is not supported (use IFC2X3, IFC4 or IFC4X3)", path.display())]
    UnsupportedSchema {
        /// The file.
        path: PathBuf,
        /// The `FILE_SCHEMA` entry, empty if absent.
        schema: String,
    },
    /// Two instances share one `#id`.
    #[error(
        "{at}: {id} is defined twice (first on line {first_line}); instance names must be unique"
    )]
    DuplicateId {
        /// The second definition.
        at: Location,
        /// The repeated id.
        id: EntityId,
        /// Line of the first definition.
        first_line: u32,
    },
    /// A reference the model cannot do without points at nothing.
    #[error("{at}: {what} refers to #{target}, which is not defined in this file")]
    DanglingReference {
        /// The referring entity.
        at: Location,
        /// The attribute that refers, e.g. `IfcProject.UnitsInContext`.
        what: String,
        /// The missing id.
        target: u32,
    },
    /// An attribute holds a value of the wrong kind.
    #[error("{at}: {what}: expected {expected}")]
    BadAttribute {
        /// The entity.
        at: Location,
        /// The attribute, e.g. `IfcSIUnit.UnitType`.
        what: String,
        /// What a valid file holds there.
        expected: &'static str,
    },
    /// IfcLocalPlacement.PlacementRelTo loops back on itself.
    #[error("{at}: placement cycle: {} leads back to {}", chain_text(chain), at.entity.map_or_else(String::new, |e| e.to_string()))]
    PlacementCycle {
        /// The placement where the loop closes.
        at: Location,
        /// The placements walked before the loop closed, in order.
        chain: Vec<EntityId>,
    },
    /// Coordinates outside any plausible site (not finite, or farther than the Earth is wide).
    #[error("{at}: {what} is {value:e} m, expected a finite coordinate within {limit:e} m")]
    AbsurdCoordinate {
        /// The product.
        at: Location,
        /// Which coordinate.
        what: &'static str,
        /// The value in metres.
        value: f64,
        /// The largest magnitude accepted.
        limit: f64,
    },
}

fn chain_text(chain: &[EntityId]) -> String {
    chain
        .iter()
        .map(EntityId::to_string)
        .collect::<Vec<_>>()
        .join(" → ")
}

/// What kind of soft problem a [`Warning`] reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum WarningKind {
    /// The mesher could not build the product's body; a cruder shape stands in.
    GeometryFallback,
    /// Nothing but the placement point (or nothing at all) is known for a product with a representation.
    NoGeometry,
    /// A reference points at an undefined instance; the attribute was ignored.
    DanglingReference,
    /// An attribute had an unexpected value kind; it was ignored.
    BadAttribute,
    /// A string held bytes that are not UTF-8; they were replaced.
    Encoding,
    /// The placement chain could not be resolved; the product sits at the origin.
    Placement,
    /// Units or georeferencing were incomplete; a default was used.
    Units,
}

/// A soft problem: the model still opened, but this part of it is degraded.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Warning {
    /// The entity concerned, when there is one.
    pub entity: Option<EntityId>,
    /// What happened and what was done instead, lowercase, no trailing period.
    pub message: String,
    /// The category, for filtering and counting.
    pub kind: WarningKind,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.entity {
            Some(id) => write!(f, "{id}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}
