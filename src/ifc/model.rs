//! [`Model`]: one IFC file, parsed, indexed and turned into [`Product`]s in one pass.
//!
//! Opening runs these stages, each in its own file: syntax check and record index (here),
//! units (`units.rs`), georeferencing (`georef.rs`), relationships (`relations.rs`), geometry
//! (`footprint.rs`, meshing in `step.rs`). Afterwards the model is read-only.
//!
//! Invariants: `bytes()` is the file exactly as read; every record in the index tokenized; no
//! two records share an id; the IfcLocalPlacement graph has no cycle.

use std::path::{Path, PathBuf};

use rustc_hash::FxHashMap;

use super::entity::Entity;
use super::error::{IfcError, Location, Warning, WarningKind};
use super::georef::{Georef, read_georef};
use super::parallel::map_chunks;
use super::product::Product;
use super::relations::Relations;
use super::step::{self, SchemaFacts};
use super::units::{LengthUnit, assigned_length_unit};
use super::{EntityId, footprint};

/// The schema family a file declares.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Schema {
    /// IFC2X3 (including TC1).
    Ifc2x3,
    /// IFC4 (ADD1, ADD2, TC1).
    Ifc4,
    /// IFC4X3 and its pre-release names (RC2, RC4, ADD1, ADD2); also IFC4X1/IFC4X2.
    Ifc4x3,
}

impl Schema {
    /// The family of a header `FILE_SCHEMA` name, `None` if unsupported.
    pub fn from_header(name: &str) -> Option<Schema> {
        let upper = name.trim().to_ascii_uppercase();
        if upper.starts_with("IFC4X") {
            Some(Schema::Ifc4x3)
        } else if upper.starts_with("IFC4") {
            Some(Schema::Ifc4)
        } else if upper.starts_with("IFC2X3") {
            Some(Schema::Ifc2x3)
        } else {
            None
        }
    }
}

/// One interned class: canonical name and supertypes.
#[derive(Clone, Debug)]
struct Class {
    /// Class and supertypes, nearest first, canonically spelled (`IfcWall`, `IfcBuildingElement`, …).
    path: Vec<String>,
    /// Whether it is an IfcProduct.
    is_product: bool,
}

/// One record of the index.
#[derive(Clone, Copy, Debug)]
struct Record {
    id: u32,
    class: u16,
    start: usize,
    end: usize,
}

/// The record index: every instance by id and by class.
#[derive(Debug, Default)]
pub(crate) struct Index {
    classes: Vec<Class>,
    class_by_name: FxHashMap<String, u16>,
    records: Vec<Record>,
    by_id: FxHashMap<u32, u32>,
    by_class: Vec<Vec<u32>>,
}

/// One IFC file, opened. See the module docs for what opening does.
#[derive(Debug)]
pub struct Model {
    path: PathBuf,
    bytes: Vec<u8>,
    schema: Schema,
    schema_name: String,
    facts: SchemaFacts,
    index: Index,
    length_unit: LengthUnit,
    georef: Option<Georef>,
    relations: Relations,
    products: Vec<Product>,
    product_by_id: FxHashMap<u32, usize>,
    warnings: Vec<Warning>,
}

impl Model {
    /// Reads, parses, indexes and meshes the file at `path`.
    ///
    /// # Errors
    /// Any [`IfcError`]: unreadable file, a directory, not STEP, bad syntax, unsupported schema,
    /// duplicate ids, a placement cycle, absurd coordinates.
    pub fn open(path: &Path) -> Result<Model, IfcError> {
        if path.is_dir() {
            return Err(IfcError::IsDirectory {
                path: path.to_path_buf(),
            });
        }
        let bytes = std::fs::read(path).map_err(|source| IfcError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Model::from_owned_bytes(bytes, path)
    }

    /// Like [`Model::open`] on bytes already in memory; `path_for_errors` only labels messages.
    ///
    /// # Errors
    /// As [`Model::open`].
    pub fn from_bytes(bytes: &[u8], path_for_errors: &Path) -> Result<Model, IfcError> {
        Model::from_owned_bytes(bytes.to_vec(), path_for_errors)
    }

    fn from_owned_bytes(bytes: Vec<u8>, path: &Path) -> Result<Model, IfcError> {
        let data_start = check_envelope(&bytes, path)?;
        let schema_name = step::declared_schema(&bytes).unwrap_or_default();
        let (schema, facts) = match (
            Schema::from_header(&schema_name),
            SchemaFacts::for_header(&schema_name),
        ) {
            (Some(schema), Some(facts)) => (schema, facts),
            _ => {
                return Err(IfcError::UnsupportedSchema {
                    path: path.to_path_buf(),
                    schema: schema_name,
                });
            }
        };
        let mut warnings = Vec::new();
        let index = build_index(&bytes, data_start, path, facts, &mut warnings)?;
        let mut b = Builder {
            path,
            bytes: &bytes,
            index: &index,
            facts,
            warnings,
        };
        let length_unit = assigned_length_unit(&mut b)?;
        let georef = read_georef(&mut b, length_unit.metres_per_unit)?;
        let relations = Relations::build(&mut b)?;
        let products = footprint::build_products(&mut b, &relations, length_unit.metres_per_unit)?;
        let warnings = b.warnings;
        let product_by_id = products
            .iter()
            .enumerate()
            .map(|(i, p)| (p.id.0, i))
            .collect();
        Ok(Model {
            path: path.to_path_buf(),
            bytes,
            schema,
            schema_name,
            facts,
            index,
            length_unit,
            georef,
            relations,
            products,
            product_by_id,
            warnings,
        })
    }

    /// The schema family.
    pub fn schema(&self) -> Schema {
        self.schema.clone()
    }

    /// The header's exact `FILE_SCHEMA` name, e.g. `IFC4X3_RC4`.
    pub fn schema_name(&self) -> &str {
        &self.schema_name
    }

    /// The path the model was opened from (or labelled with).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The length unit assigned through IfcProject → IfcUnitAssignment.
    pub fn length_unit(&self) -> LengthUnit {
        self.length_unit.clone()
    }

    /// The georeferencing, if the file has any.
    pub fn georef(&self) -> Option<&Georef> {
        self.georef.as_ref()
    }

    /// Every IfcProduct, in file order.
    pub fn products(&self) -> &[Product] {
        &self.products
    }

    /// The product with this id.
    pub fn product(&self, id: EntityId) -> Option<&Product> {
        self.product_by_id.get(&id.0).map(|&i| &self.products[i])
    }

    /// Soft problems found while opening, each naming its entity.
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }

    /// The largest instance id, so an appender can number new instances after it.
    pub fn max_entity_id(&self) -> u32 {
        self.index.records.iter().map(|r| r.id).max().unwrap_or(0)
    }

    /// The file's bytes, untouched.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// The number of instances in the DATA section.
    pub fn entity_count(&self) -> usize {
        self.index.records.len()
    }

    /// Decodes the instance `id`; `None` if undefined (every indexed record tokenizes).
    pub fn entity(&self, id: EntityId) -> Option<Entity> {
        self.index.decode(&self.bytes, id).ok()
    }

    /// The ids of every instance whose class is `class` or a subtype (case-insensitive), in file order.
    pub fn entities_of_type(&self, class: &str) -> Vec<EntityId> {
        self.index.ids_of_type(class)
    }

    /// The class of instance `id`, canonically spelled.
    pub fn class_of(&self, id: EntityId) -> Option<&str> {
        self.index.class_of(id)
    }

    /// Counts of instances per class, sorted by class name.
    pub fn class_counts(&self) -> Vec<(&str, usize)> {
        let mut counts: Vec<(&str, usize)> = self
            .index
            .classes
            .iter()
            .zip(&self.index.by_class)
            .map(|(class, ids)| (class.path[0].as_str(), ids.len()))
            .collect();
        counts.sort_unstable();
        counts
    }

    /// The position of attribute `name` in `class`'s STEP order, per the file's schema.
    pub fn attribute_index(&self, class: &str, name: &str) -> Option<usize> {
        attribute_index(self.facts, class, name)
    }

    /// The 1-based line on which instance `id` starts.
    pub fn line_of(&self, id: EntityId) -> Option<u32> {
        self.index.record(id).map(|r| line_at(&self.bytes, r.start))
    }

    /// Inverse relationships: psets, containment, aggregation, classification, materials.
    pub fn relations(&self) -> &Relations {
        &self.relations
    }
}

pub(crate) fn attribute_index(facts: SchemaFacts, class: &str, name: &str) -> Option<usize> {
    facts
        .attribute_names(class)?
        .iter()
        .position(|n| n.eq_ignore_ascii_case(name))
}

impl Index {
    fn record(&self, id: EntityId) -> Option<&Record> {
        self.by_id.get(&id.0).map(|&i| &self.records[i as usize])
    }

    fn class_of(&self, id: EntityId) -> Option<&str> {
        self.record(id)
            .map(|r| self.classes[r.class as usize].path[0].as_str())
    }

    fn decode(&self, bytes: &[u8], id: EntityId) -> Result<Entity, String> {
        let record = self
            .record(id)
            .ok_or_else(|| format!("{id} is not defined"))?;
        let class = &self.classes[record.class as usize].path[0];
        step::decode(bytes, record.start, record.end, class)
    }

    fn ids_of_type(&self, class: &str) -> Vec<EntityId> {
        let mut rows: Vec<u32> = self
            .classes
            .iter()
            .zip(&self.by_class)
            .filter(|(c, _)| c.path.iter().any(|p| p.eq_ignore_ascii_case(class)))
            .flat_map(|(_, rows)| rows.iter().copied())
            .collect();
        rows.sort_unstable();
        rows.into_iter()
            .map(|row| EntityId(self.records[row as usize].id))
            .collect()
    }
}

/// The state of opening one file, handed to each stage.
pub(crate) struct Builder<'a> {
    pub path: &'a Path,
    pub bytes: &'a [u8],
    index: &'a Index,
    pub facts: SchemaFacts,
    pub warnings: Vec<Warning>,
}

impl Builder<'_> {
    /// Records a soft problem.
    pub fn warn(&mut self, entity: Option<EntityId>, kind: WarningKind, message: String) {
        self.warnings.push(Warning {
            entity,
            message,
            kind,
        });
    }

    /// Where `id` sits in the file.
    pub fn location(&self, id: EntityId) -> Location {
        Location {
            path: self.path.to_path_buf(),
            line: self
                .index
                .record(id)
                .map_or(0, |r| line_at(self.bytes, r.start)),
            entity: Some(id),
        }
    }

    /// Decodes `id`, which the caller found in the index.
    ///
    /// # Errors
    /// [`IfcError::Syntax`] if the record does not decode (the index pass tokenized it, so this
    /// means the record is missing).
    pub fn decode_required(&self, id: EntityId) -> Result<Entity, IfcError> {
        self.index
            .decode(self.bytes, id)
            .map_err(|found| IfcError::Syntax {
                at: self.location(id),
                expected: "a decodable entity instance",
                found,
            })
    }

    /// Decodes `target`, referenced by `from` through attribute `what`; it must exist.
    ///
    /// # Errors
    /// [`IfcError::DanglingReference`] when `target` is undefined.
    pub fn follow_required(
        &self,
        from: &Entity,
        what: &str,
        target: EntityId,
    ) -> Result<Entity, IfcError> {
        if self.index.record(target).is_none() {
            return Err(IfcError::DanglingReference {
                at: self.location(from.id),
                what: what.into(),
                target: target.0,
            });
        }
        self.decode_required(target)
    }

    /// Decodes `id` if defined; a missing target is `None` (the index pass already warned).
    pub fn decode_optional(&self, id: EntityId) -> Option<Entity> {
        self.index.decode(self.bytes, id).ok()
    }

    /// The first instance of exactly or a subtype of `class`, in file order.
    pub fn first_of_type(&self, class: &str) -> Option<EntityId> {
        self.index.ids_of_type(class).into_iter().next()
    }

    /// All instances of `class` or its subtypes, in file order.
    pub fn ids_of_type(&self, class: &str) -> Vec<EntityId> {
        self.index.ids_of_type(class)
    }

    /// The position of attribute `name` in `class`.
    pub fn attr_index(&self, class: &str, name: &str) -> Option<usize> {
        attribute_index(self.facts, class, name)
    }

    /// Whether `class` is `parent` or one of its subtypes.
    pub fn is_subtype(&self, class: &str, parent: &str) -> bool {
        self.facts.is_subtype(class, parent)
    }

    /// A builder over the same file with no warnings of its own, for one worker thread; its
    /// warnings are appended to this one's by the caller, in product order.
    pub fn fork(&self) -> Builder<'_> {
        Builder {
            path: self.path,
            bytes: self.bytes,
            index: self.index,
            facts: self.facts,
            warnings: Vec::new(),
        }
    }

    /// The class and supertypes of instance `id`.
    pub fn class_path(&self, id: EntityId) -> &[String] {
        self.index
            .record(id)
            .map_or(&[], |r| &self.index.classes[r.class as usize].path)
    }

    /// Every product's id, in file order.
    pub fn product_ids(&self) -> Vec<EntityId> {
        self.index
            .records
            .iter()
            .filter(|r| self.index.classes[r.class as usize].is_product)
            .map(|r| EntityId(r.id))
            .collect()
    }

    /// `(id, start, end)` for every record, for the mesher's own index.
    pub fn spans(&self) -> impl Iterator<Item = (u32, usize, usize)> + '_ {
        self.index.records.iter().map(|r| (r.id, r.start, r.end))
    }
}

/// The 1-based line holding byte `offset`.
pub(crate) fn line_at(bytes: &[u8], offset: usize) -> u32 {
    let end = offset.min(bytes.len());
    let newlines = bytes[..end].iter().filter(|&&b| b == b'\n').count();
    u32::try_from(newlines + 1).unwrap_or(u32::MAX)
}

fn shorten(bytes: &[u8]) -> String {
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(40)]);
    text.chars()
        .map(|c| if c.is_control() { '·' } else { c })
        .collect()
}

/// Checks the file is non-empty STEP text and returns the offset just past `DATA;`.
fn check_envelope(bytes: &[u8], path: &Path) -> Result<usize, IfcError> {
    let start = skip_blank(bytes, 0);
    if start >= bytes.len() {
        return Err(IfcError::Empty {
            path: path.to_path_buf(),
        });
    }
    if !bytes[start..].starts_with(b"ISO-10303-21;") {
        return Err(IfcError::NotStep {
            path: path.to_path_buf(),
            found: shorten(&bytes[start..]),
        });
    }
    if let Err(e) = std::str::from_utf8(bytes) {
        let offset = e.valid_up_to();
        return Err(IfcError::Syntax {
            at: Location {
                path: path.to_path_buf(),
                line: line_at(bytes, offset),
                entity: None,
            },
            expected: "UTF-8 text (non-ASCII characters belong in \\X2\\ escapes)",
            found: format!("byte 0x{:02X}", bytes[offset]),
        });
    }
    let Some(data) = find(bytes, b"DATA;", start) else {
        return Err(IfcError::Syntax {
            at: Location {
                path: path.to_path_buf(),
                line: line_at(bytes, bytes.len()),
                entity: None,
            },
            expected: "a `DATA;` section after the header",
            found: "end of file".into(),
        });
    };
    Ok(data + b"DATA;".len())
}

fn find(bytes: &[u8], needle: &[u8], from: usize) -> Option<usize> {
    bytes
        .get(from..)?
        .windows(needle.len())
        .position(|w| w == needle)
        .map(|p| p + from)
}

/// Skips STEP whitespace and `/* */` comments from `at`.
fn skip_blank(bytes: &[u8], mut at: usize) -> usize {
    loop {
        while at < bytes.len() && bytes[at].is_ascii_whitespace() {
            at += 1;
        }
        if bytes[at..].starts_with(b"/*") {
            match find(bytes, b"*/", at + 2) {
                Some(close) => at = close + 2,
                None => return bytes.len(),
            }
        } else {
            return at;
        }
    }
}

/// Where the text between two records stands in the section grammar.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Section {
    Data,
    /// After `ENDSEC;` of a DATA section: another `DATA;` or the end marker may follow.
    BetweenData,
    Done,
}

/// Checks the text between records (`from..to`) holds only blanks and section keywords.
fn check_gap(
    bytes: &[u8],
    from: usize,
    to: usize,
    section: &mut Section,
    path: &Path,
) -> Result<(), IfcError> {
    let mut at = from;
    loop {
        at = skip_blank(&bytes[..to], at);
        if at >= to {
            return Ok(());
        }
        let rest = &bytes[at..to];
        let (next, expected) = match *section {
            Section::Data if rest.starts_with(b"ENDSEC;") => (Section::BetweenData, ""),
            Section::Data => (
                Section::Data,
                "an entity instance `#id=IFCCLASS(…);` or `ENDSEC;`",
            ),
            Section::BetweenData if rest.starts_with(b"DATA;") => (Section::Data, ""),
            Section::BetweenData if rest.starts_with(b"END-ISO-10303-21;") => (Section::Done, ""),
            Section::BetweenData => (Section::BetweenData, "`DATA;` or `END-ISO-10303-21;`"),
            Section::Done => (Section::Done, "nothing after `END-ISO-10303-21;`"),
        };
        if !expected.is_empty() {
            let found = if rest.first() == Some(&b'#') {
                format!("an unterminated or malformed instance: {}", shorten(rest))
            } else {
                shorten(rest)
            };
            return Err(IfcError::Syntax {
                at: Location {
                    path: path.to_path_buf(),
                    line: line_at(bytes, at),
                    entity: None,
                },
                expected,
                found,
            });
        }
        at += match next {
            Section::BetweenData => b"ENDSEC;".len(),
            Section::Data => b"DATA;".len(),
            Section::Done => b"END-ISO-10303-21;".len(),
        };
        *section = next;
    }
}

/// Scans, syntax-checks and indexes every record; detects duplicates, dangling references
/// (warned) and placement cycles (refused).
fn build_index(
    bytes: &[u8],
    data_start: usize,
    path: &Path,
    facts: SchemaFacts,
    warnings: &mut Vec<Warning>,
) -> Result<Index, IfcError> {
    let mut index = Index::default();
    let mut section = Section::Data;
    let mut previous_end = data_start;
    let mut local_placement_class = None;
    for raw in step::scan(bytes, data_start) {
        check_gap(bytes, previous_end, raw.start, &mut section, path)?;
        if section != Section::Data {
            return Err(IfcError::Syntax {
                at: Location {
                    path: path.to_path_buf(),
                    line: line_at(bytes, raw.start),
                    entity: Some(EntityId(raw.id)),
                },
                expected: "instances only inside a DATA section",
                found: shorten(&bytes[raw.start..raw.end]),
            });
        }
        previous_end = raw.end;
        let class = intern_class(&mut index, raw.keyword, facts);
        if local_placement_class.is_none()
            && index.classes[class as usize].path[0] == "IfcLocalPlacement"
        {
            local_placement_class = Some(class);
        }
        let row = u32::try_from(index.records.len()).map_err(|_| IfcError::Syntax {
            at: Location {
                path: path.to_path_buf(),
                line: line_at(bytes, raw.start),
                entity: Some(EntityId(raw.id)),
            },
            expected: "fewer than 4 294 967 296 instances",
            found: "more".into(),
        })?;
        if let Some(&first) = index.by_id.get(&raw.id) {
            let first_line = line_at(bytes, index.records[first as usize].start);
            return Err(IfcError::DuplicateId {
                at: Location {
                    path: path.to_path_buf(),
                    line: line_at(bytes, raw.start),
                    entity: Some(EntityId(raw.id)),
                },
                id: EntityId(raw.id),
                first_line,
            });
        }
        index.by_id.insert(raw.id, row);
        index.by_class[class as usize].push(row);
        index.records.push(Record {
            id: raw.id,
            class,
            start: raw.start,
            end: raw.end,
        });
    }
    check_gap(bytes, previous_end, bytes.len(), &mut section, path)?;
    if section != Section::Done {
        let expected = if section == Section::Data {
            "`ENDSEC;` closing the DATA section"
        } else {
            "`END-ISO-10303-21;`"
        };
        return Err(IfcError::Syntax {
            at: Location {
                path: path.to_path_buf(),
                line: line_at(bytes, bytes.len()),
                entity: None,
            },
            expected,
            found: "end of file (truncated?)".into(),
        });
    }
    check_references(bytes, &index, local_placement_class, path, warnings)?;
    Ok(index)
}

fn intern_class(index: &mut Index, keyword: &str, facts: SchemaFacts) -> u16 {
    if let Some(&class) = index.class_by_name.get(keyword) {
        return class;
    }
    let path: Vec<String> = match facts.class_path(keyword) {
        Some(path) => path,
        None => vec![keyword.to_string()],
    };
    let is_product = path.iter().any(|c| c == "IfcProduct");
    // More than 65 535 distinct classes cannot come from any IFC schema; fold the rest into the last.
    let class = u16::try_from(index.classes.len()).unwrap_or(u16::MAX);
    if usize::from(class) == index.classes.len() {
        index.classes.push(Class { path, is_product });
        index.by_class.push(Vec::new());
    }
    index.class_by_name.insert(keyword.to_string(), class);
    class
}

/// Tokenizes every record: syntax errors are fatal, dangling references are warnings, and a
/// cycle in IfcLocalPlacement.PlacementRelTo is fatal (placements could never resolve).
fn check_references(
    bytes: &[u8],
    index: &Index,
    local_placement_class: Option<u16>,
    path: &Path,
    warnings: &mut Vec<Warning>,
) -> Result<(), IfcError> {
    let records = &index.records;
    let checks = map_chunks(records.len(), 4096, Vec::new, |refs, range| {
        records[range]
            .iter()
            .map(|record| {
                refs.clear();
                let first =
                    step::record_refs(bytes, record.start, record.end, refs).map_err(|found| {
                        IfcError::Syntax {
                            at: Location {
                                path: path.to_path_buf(),
                                line: line_at(bytes, record.start),
                                entity: Some(EntityId(record.id)),
                            },
                            expected: "a well-formed entity instance",
                            found,
                        }
                    })?;
                let dangling: Vec<u32> = refs
                    .iter()
                    .copied()
                    .filter(|t| !index.by_id.contains_key(t))
                    .collect();
                let parent = first.filter(|_| Some(record.class) == local_placement_class);
                Ok((dangling, parent))
            })
            .collect::<Vec<Result<_, IfcError>>>()
    });
    let mut relative_to: FxHashMap<u32, u32> = FxHashMap::default();
    for (record, check) in records.iter().zip(checks) {
        let (dangling, parent) = check?;
        for target in dangling {
            warnings.push(Warning {
                entity: Some(EntityId(record.id)),
                message: format!(
                    "refers to #{target}, which is not defined (line {}); the reference is ignored",
                    line_at(bytes, record.start)
                ),
                kind: WarningKind::DanglingReference,
            });
        }
        if let Some(parent) = parent {
            relative_to.insert(record.id, parent);
        }
    }
    // Each chain is walked once: nodes proven acyclic are remembered.
    let mut acyclic: rustc_hash::FxHashSet<u32> = rustc_hash::FxHashSet::default();
    let mut ids: Vec<u32> = relative_to.keys().copied().collect();
    ids.sort_unstable();
    for start in ids {
        let mut chain = Vec::new();
        let mut current = start;
        while let Some(&parent) = relative_to.get(&current) {
            if acyclic.contains(&current) {
                break;
            }
            if chain.contains(&current) {
                let line = index
                    .record(EntityId(current))
                    .map_or(0, |r| line_at(bytes, r.start));
                return Err(IfcError::PlacementCycle {
                    at: Location {
                        path: path.to_path_buf(),
                        line,
                        entity: Some(EntityId(current)),
                    },
                    chain: chain.iter().map(|&id| EntityId(id)).collect(),
                });
            }
            chain.push(current);
            current = parent;
        }
        acyclic.extend(chain);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pre_release_schema_names_map_to_their_family() {
        assert_eq!(Schema::from_header("IFC4X3_RC4"), Some(Schema::Ifc4x3));
        assert_eq!(Schema::from_header("IFC4X3_ADD2"), Some(Schema::Ifc4x3));
        assert_eq!(Schema::from_header("IFC4"), Some(Schema::Ifc4));
        assert_eq!(Schema::from_header("IFC2X3"), Some(Schema::Ifc2x3));
        assert_eq!(Schema::from_header("CONFIG_CONTROL_DESIGN"), None);
    }

    #[test]
    fn lines_count_from_one() {
        assert_eq!(line_at(b"a\nb\nc", 0), 1);
        assert_eq!(line_at(b"a\nb\nc", 4), 3);
    }
}
