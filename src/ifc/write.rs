//! A small ISO 10303-21 (STEP physical file) writer: attribute values, entity lines, string
//! encoding, IFC GlobalIds and a file builder.
//!
//! Main types:
//! - [`Value`]: one attribute value (`$`, `*`, integer, real, string, enum, `#n`, typed value, list,
//!   boolean) and its STEP text.
//! - [`GlobalId`]: the 22-character IFC compression of a 128-bit id, made from a seed (deterministic)
//!   or from caller-supplied random bits.
//! - [`DataWriter`]: hands out increasing ids above a given one and collects `#n=IFCNAME(...);` lines,
//!   both for whole new files and for appending to an existing file's DATA section.
//! - [`Header`] and [`write_file`]: the HEADER section and the complete file text.
//! - [`append_to_data_section`]: an existing file's bytes, unchanged, with new entity lines
//!   inserted before the `ENDSEC;` that closes its DATA section.
//!
//! Invariants: everything written is 7-bit ASCII (strings use `\X2\` escapes); reals are finite and
//! always carry a decimal point; ids handed out by one [`DataWriter`] strictly increase and never repeat.
//! Output is deterministic: the same calls give the same bytes.
//!
//! ```
//! use sitefleet::ifc::write::{DataWriter, GlobalId, Header, Value, write_file};
//! let mut data = DataWriter::starting_after(0);
//! let point = data.add("IFCCARTESIANPOINT", vec![Value::List(vec![Value::Real(0.0), Value::Real(1.5)])])?;
//! assert_eq!(point.0, 1);
//! assert_eq!(data.text(), "#1=IFCCARTESIANPOINT((0.,1.5));\n");
//! let header = Header::new("IFC4", "ReferenceView_V1.2", "site.ifc", "2027-03-01T07:00:00");
//! let file = write_file(&header, &data)?;
//! assert!(file.starts_with("ISO-10303-21;\n") && file.ends_with("END-ISO-10303-21;\n"));
//! assert_eq!(GlobalId::from_seed(b"crane 1").as_str().len(), 22);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt::Write as _;

use super::EntityId;

/// Why a value, an entity line or a file could not be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    /// A real attribute was NaN or infinite; STEP has no spelling for those.
    #[error("#{entity} {keyword}: real value {value} is not finite")]
    NonFiniteReal {
        /// The id the entity would have had.
        entity: u32,
        /// The entity keyword, e.g. `IFCCARTESIANPOINT`.
        keyword: String,
        /// The offending value.
        value: f64,
    },
    /// An entity, enum or typed-value keyword is not a STEP keyword (`[A-Z_][A-Z0-9_]*`).
    #[error(
        "#{entity}: {what} {keyword:?} is not a STEP keyword (expected upper-case letters, digits, '_')"
    )]
    BadKeyword {
        /// The id the entity would have had.
        entity: u32,
        /// Which kind of keyword: `entity name`, `enum value` or `type name`.
        what: &'static str,
        /// The rejected text.
        keyword: String,
    },
    /// The id space above the starting id is exhausted.
    #[error("no entity id left above #{last}")]
    IdOverflow {
        /// The last id handed out.
        last: u32,
    },
    /// The file to append to has no `DATA;` section.
    #[error("no DATA section to append to")]
    NoDataSection,
    /// The last `DATA;` section of the file to append to is never closed by `ENDSEC;`.
    #[error("line {line}: DATA section is not closed by ENDSEC")]
    UnterminatedDataSection {
        /// 1-based line of the `DATA;` keyword.
        line: usize,
    },
    /// The new entities' ids do not start above every id already in the file.
    #[error(
        "new entities start at #{first_new}, but the file already uses #{highest_existing}; start the writer after it"
    )]
    IdClash {
        /// The first id the writer handed out.
        first_new: u32,
        /// The highest id in the original DATA section.
        highest_existing: u32,
    },
    /// The FILE_NAME time stamp is not ISO 8601 `YYYY-MM-DDThh:mm:ss` (optionally with offset).
    #[error("header time stamp {0:?} is not ISO 8601 (expected YYYY-MM-DDThh:mm:ss[offset])")]
    BadTimeStamp(String),
}

/// One attribute value of an entity instance, as ISO 10303-21 spells it.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `$`: an unset optional attribute.
    Null,
    /// `*`: an attribute re-declared as derived in a subtype.
    Derived,
    /// An INTEGER, e.g. `42`.
    Integer(i64),
    /// A REAL, written with a decimal point or exponent, e.g. `0.`, `1.5`, `1.E-7`. Must be finite.
    Real(f64),
    /// A STRING, encoded by [`encode_string`].
    String(String),
    /// An ENUMERATION value without the dots, e.g. `ELEMENT` for `.ELEMENT.`.
    Enum(String),
    /// An entity instance reference `#n`.
    Ref(EntityId),
    /// A BOOLEAN `.T.` / `.F.`.
    Bool(bool),
    /// A typed value of a SELECT, e.g. `IFCLABEL('x')` is `Typed("IFCLABEL", String("x"))`.
    Typed(String, Box<Value>),
    /// A LIST, SET or ARRAY `(a,b,...)`.
    List(Vec<Value>),
}

impl Value {
    /// A string value.
    pub fn str(text: impl Into<String>) -> Value {
        Value::String(text.into())
    }

    /// An enumeration value, `e("ELEMENT")` for `.ELEMENT.`.
    pub fn e(text: impl Into<String>) -> Value {
        Value::Enum(text.into())
    }

    /// A typed value, `typed("IFCLABEL", Value::str("x"))` for `IFCLABEL('x')`.
    pub fn typed(type_name: impl Into<String>, inner: Value) -> Value {
        Value::Typed(type_name.into(), Box::new(inner))
    }

    /// A list of references.
    pub fn refs(ids: impl IntoIterator<Item = EntityId>) -> Value {
        Value::List(ids.into_iter().map(Value::Ref).collect())
    }

    /// A list of reals.
    pub fn reals(values: impl IntoIterator<Item = f64>) -> Value {
        Value::List(values.into_iter().map(Value::Real).collect())
    }

    /// Either `Null` or the string.
    pub fn opt_str(text: Option<&str>) -> Value {
        text.map_or(Value::Null, Value::str)
    }

    /// Appends the STEP spelling to `out`; `entity` and `keyword` only label errors.
    fn write_to(&self, out: &mut String, entity: u32, keyword: &str) -> Result<(), WriteError> {
        match self {
            Value::Null => out.push('$'),
            Value::Derived => out.push('*'),
            Value::Integer(i) => {
                let _ = write!(out, "{i}");
            }
            Value::Real(r) => match format_real(*r) {
                Some(text) => out.push_str(&text),
                None => {
                    return Err(WriteError::NonFiniteReal {
                        entity,
                        keyword: keyword.to_owned(),
                        value: *r,
                    });
                }
            },
            Value::String(s) => encode_string_into(s, out),
            Value::Enum(e) => {
                check_keyword(e, entity, "enum value")?;
                out.push('.');
                out.push_str(e);
                out.push('.');
            }
            Value::Ref(id) => {
                let _ = write!(out, "#{}", id.0);
            }
            Value::Bool(b) => out.push_str(if *b { ".T." } else { ".F." }),
            Value::Typed(name, inner) => {
                check_keyword(name, entity, "type name")?;
                out.push_str(name);
                out.push('(');
                inner.write_to(out, entity, keyword)?;
                out.push(')');
            }
            Value::List(items) => {
                out.push('(');
                for (i, item) in items.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    item.write_to(out, entity, keyword)?;
                }
                out.push(')');
            }
        }
        Ok(())
    }
}

/// Formats a finite real the way STEP requires: always a decimal point (`1.`, `0.25`), exponent
/// as `E` with the point in the mantissa (`1.E-7`). The shortest text that reads back to the same
/// `f64` is used, so writing is lossless. Negative zero is written as `0.`. `None` for NaN and ±inf.
pub fn format_real(value: f64) -> Option<String> {
    if !value.is_finite() {
        return None;
    }
    let value = if value == 0.0 { 0.0 } else { value };
    // `{:?}` is Rust's shortest round-trip form; it switches to exponent notation for very large
    // and very small magnitudes, which keeps coordinates like 1e-12 short.
    let text = format!("{value:?}");
    let (mantissa, exponent) = match text.split_once('e') {
        Some((m, e)) => (m, Some(e)),
        None => (text.as_str(), None),
    };
    let mut out = String::with_capacity(text.len() + 2);
    match mantissa.strip_suffix(".0") {
        Some(integral) => {
            out.push_str(integral);
            out.push('.');
        }
        None if mantissa.contains('.') => out.push_str(mantissa),
        None => {
            out.push_str(mantissa);
            out.push('.');
        }
    }
    if let Some(e) = exponent {
        out.push('E');
        out.push_str(e);
    }
    Some(out)
}

/// Encodes `text` as a STEP string literal including the surrounding quotes.
///
/// ISO 10303-21: `'` is doubled, `\` is doubled, printable ASCII (0x20–0x7E) stays as is, other
/// characters of the Basic Multilingual Plane (umlauts, `ß`, CJK, control characters) go into a
/// `\X2\hhhh…\X0\` run of 4-digit upper-case hex, as Revit and ArchiCAD write them, and characters
/// beyond it (emoji) into a `\X4\hhhhhhhh…\X0\` run of 8-digit code points.
///
/// Why not surrogate pairs inside `\X2\`: measured, IfcOpenShell 0.9.0 silently drops characters
/// written that way, while it reads the `\X4\0001F3D7\X0\` form of ISO 10303-21:2002.
pub fn encode_string(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    encode_string_into(text, &mut out);
    out
}

fn encode_string_into(text: &str, out: &mut String) {
    /// The escape run currently open.
    #[derive(PartialEq)]
    enum Run {
        None,
        X2,
        X4,
    }
    out.push('\'');
    let mut run = Run::None;
    for c in text.chars() {
        let printable = (' '..='~').contains(&c);
        let wanted = if printable {
            Run::None
        } else if (c as u32) <= 0xFFFF {
            Run::X2
        } else {
            Run::X4
        };
        if wanted != run {
            if run != Run::None {
                out.push_str("\\X0\\");
            }
            match wanted {
                Run::X2 => out.push_str("\\X2\\"),
                Run::X4 => out.push_str("\\X4\\"),
                Run::None => {}
            }
            run = wanted;
        }
        match c {
            '\'' => out.push_str("''"),
            '\\' => out.push_str("\\\\"),
            _ if printable => out.push(c),
            _ if run == Run::X2 => {
                let _ = write!(out, "{:04X}", c as u32);
            }
            _ => {
                let _ = write!(out, "{:08X}", c as u32);
            }
        }
    }
    if run != Run::None {
        out.push_str("\\X0\\");
    }
    out.push('\'');
}

fn is_keyword(text: &str) -> bool {
    let mut chars = text.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_uppercase() || c == '_')
        && chars.all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
}

fn check_keyword(text: &str, entity: u32, what: &'static str) -> Result<(), WriteError> {
    if is_keyword(text) {
        Ok(())
    } else {
        Err(WriteError::BadKeyword {
            entity,
            what,
            keyword: text.to_owned(),
        })
    }
}

/// Formats one entity instance line `#n=IFCNAME(a,b,...);` (without a line break).
///
/// # Errors
/// [`WriteError::BadKeyword`] for a keyword that is not upper-case STEP, [`WriteError::NonFiniteReal`]
/// for a NaN or infinite real anywhere in `attributes`.
pub fn format_entity(
    id: EntityId,
    keyword: &str,
    attributes: &[Value],
) -> Result<String, WriteError> {
    let mut out = String::with_capacity(32 + 16 * attributes.len());
    write_entity_into(&mut out, id, keyword, attributes)?;
    Ok(out)
}

fn write_entity_into(
    out: &mut String,
    id: EntityId,
    keyword: &str,
    attributes: &[Value],
) -> Result<(), WriteError> {
    check_keyword(keyword, id.0, "entity name")?;
    let start = out.len();
    let _ = write!(out, "#{}={keyword}(", id.0);
    for (i, value) in attributes.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        if let Err(e) = value.write_to(out, id.0, keyword) {
            // Leave `out` as it was so a failed entity never leaves half a line behind.
            out.truncate(start);
            return Err(e);
        }
    }
    out.push_str(");");
    Ok(())
}

/// The alphabet of IFC GlobalIds, in digit order: `0-9`, `A-Z`, `a-z`, `_`, `$`.
pub const GLOBAL_ID_ALPHABET: &[u8; 64] =
    b"0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$";

/// An IFC GlobalId: a 128-bit value compressed to 22 base-64 characters (the first carries the
/// top 2 bits, so it is one of `0`–`3`; each further one carries 6 bits).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct GlobalId([u8; 22]);

impl GlobalId {
    /// The compression of `value`, most significant bits first.
    pub fn from_u128(value: u128) -> GlobalId {
        let mut chars = [0u8; 22];
        for (i, c) in chars.iter_mut().enumerate() {
            let shift = 6 * (21 - i);
            *c = GLOBAL_ID_ALPHABET[((value >> shift) & 0x3f) as usize];
        }
        GlobalId(chars)
    }

    /// A GlobalId from 128 random bits supplied by the caller, marked as a version-4 UUID (the 6
    /// version and variant bits are overwritten), as IfcOpenShell and Revit generate them.
    pub fn from_random(bits: u128) -> GlobalId {
        const VERSION_MASK: u128 = 0xf << 76;
        const VARIANT_MASK: u128 = 0x3 << 62;
        let uuid = (bits & !VERSION_MASK & !VARIANT_MASK) | (0x4 << 76) | (0x2 << 62);
        GlobalId::from_u128(uuid)
    }

    /// A deterministic GlobalId from a seed (e.g. a sample name plus an element name): the same
    /// seed always gives the same id, different seeds give different ids with overwhelming
    /// probability (122 hashed bits, FNV-1a 128 with a final mix).
    pub fn from_seed(seed: &[u8]) -> GlobalId {
        GlobalId::from_random(hash128(seed))
    }

    /// Decodes a 22-character GlobalId; `None` if the length, alphabet or first character is wrong.
    pub fn parse(text: &str) -> Option<GlobalId> {
        let bytes: [u8; 22] = text.as_bytes().try_into().ok()?;
        let mut value: u128 = 0;
        for (i, b) in bytes.iter().enumerate() {
            let digit = GLOBAL_ID_ALPHABET.iter().position(|a| a == b)? as u128;
            if i == 0 && digit > 3 {
                return None;
            }
            value = (value << 6) | digit;
        }
        Some(GlobalId::from_u128(value))
    }

    /// The 128-bit value this id compresses.
    pub fn to_u128(&self) -> u128 {
        self.0.iter().fold(0u128, |acc, b| {
            // Every byte came from the alphabet, so the position exists.
            let digit = GLOBAL_ID_ALPHABET.iter().position(|a| a == b).unwrap_or(0) as u128;
            (acc << 6) | digit
        })
    }

    /// The 22 characters.
    pub fn as_str(&self) -> &str {
        // Every byte is from the ASCII alphabet, so this is valid UTF-8.
        std::str::from_utf8(&self.0).unwrap_or_default()
    }
}

impl std::fmt::Display for GlobalId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl From<GlobalId> for Value {
    fn from(id: GlobalId) -> Value {
        Value::String(id.as_str().to_owned())
    }
}

/// FNV-1a over 128 bits followed by a xor-shift-multiply finaliser on both halves, so seeds that
/// differ in one byte differ in about half the output bits.
fn hash128(bytes: &[u8]) -> u128 {
    const OFFSET: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013b;
    let mut h = OFFSET;
    for &b in bytes {
        h ^= u128::from(b);
        h = h.wrapping_mul(PRIME);
    }
    let mix = |mut x: u64| {
        x ^= x >> 30;
        x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
        x ^= x >> 27;
        x = x.wrapping_mul(0x94d0_49bb_1331_11eb);
        x ^ (x >> 31)
    };
    let hi = mix((h >> 64) as u64 ^ (h as u64).rotate_left(17));
    let lo = mix(h as u64 ^ hi);
    (u128::from(hi) << 64) | u128::from(lo)
}

/// Collects entity lines with ids handed out in increasing order, starting above a given id.
///
/// For a new file start after 0; to append to an existing file start after its highest id, then
/// insert [`DataWriter::text`] before the DATA section's `ENDSEC;`.
#[derive(Debug, Clone)]
pub struct DataWriter {
    after: u32,
    last: u32,
    text: String,
    n_entities: usize,
}

impl DataWriter {
    /// A writer whose first entity gets id `after + 1`.
    pub fn starting_after(after: u32) -> DataWriter {
        DataWriter {
            after,
            last: after,
            text: String::new(),
            n_entities: 0,
        }
    }

    /// Writes `#n=KEYWORD(attributes);` with the next id and returns that id.
    ///
    /// # Errors
    /// As [`format_entity`], plus [`WriteError::IdOverflow`] when `u32` ids run out. On error
    /// nothing is written and no id is used.
    pub fn add(&mut self, keyword: &str, attributes: Vec<Value>) -> Result<EntityId, WriteError> {
        let next = self
            .last
            .checked_add(1)
            .ok_or(WriteError::IdOverflow { last: self.last })?;
        let id = EntityId(next);
        write_entity_into(&mut self.text, id, keyword, &attributes)?;
        self.text.push('\n');
        self.last = next;
        self.n_entities += 1;
        Ok(id)
    }

    /// The id of the last entity written, or the starting id when none was.
    pub fn last_id(&self) -> u32 {
        self.last
    }

    /// How many entities were written.
    pub fn len(&self) -> usize {
        self.n_entities
    }

    /// Whether no entity was written.
    pub fn is_empty(&self) -> bool {
        self.n_entities == 0
    }

    /// The entity lines written so far, each ending in `\n`.
    pub fn text(&self) -> &str {
        &self.text
    }
}

/// The HEADER section of a STEP file.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// FILE_SCHEMA, e.g. `IFC4` or `IFC2X3`.
    pub schema: String,
    /// The model view written as `ViewDefinition [<view>]`, e.g. `ReferenceView_V1.2`,
    /// `CoordinationView_V2.0`.
    pub view_definition: String,
    /// FILE_NAME's name, usually the file name.
    pub file_name: String,
    /// FILE_NAME's ISO 8601 time stamp, passed in so that output can be reproducible.
    pub time_stamp: String,
    /// FILE_NAME's author list.
    pub author: Vec<String>,
    /// FILE_NAME's organization list.
    pub organization: Vec<String>,
    /// FILE_NAME's preprocessor version.
    pub preprocessor_version: String,
    /// FILE_NAME's originating system.
    pub originating_system: String,
    /// FILE_NAME's authorization.
    pub authorization: String,
}

impl Header {
    /// A header with sitefleet as preprocessor and originating system and empty author fields.
    pub fn new(schema: &str, view_definition: &str, file_name: &str, time_stamp: &str) -> Header {
        let system = concat!("sitefleet ", env!("CARGO_PKG_VERSION"));
        Header {
            schema: schema.to_owned(),
            view_definition: view_definition.to_owned(),
            file_name: file_name.to_owned(),
            time_stamp: time_stamp.to_owned(),
            author: vec![String::new()],
            organization: vec![String::new()],
            preprocessor_version: system.to_owned(),
            originating_system: system.to_owned(),
            authorization: String::new(),
        }
    }

    /// The HEADER section from `HEADER;` to `ENDSEC;`, one line per entry.
    ///
    /// # Errors
    /// [`WriteError::BadTimeStamp`] when the time stamp is not ISO 8601.
    pub fn to_text(&self) -> Result<String, WriteError> {
        if !is_iso8601(&self.time_stamp) {
            return Err(WriteError::BadTimeStamp(self.time_stamp.clone()));
        }
        let list = |items: &[String]| {
            let parts: Vec<String> = items.iter().map(|s| encode_string(s)).collect();
            format!("({})", parts.join(","))
        };
        let view = format!("ViewDefinition [{}]", self.view_definition);
        Ok(format!(
            "HEADER;\nFILE_DESCRIPTION(({}),'2;1');\nFILE_NAME({},{},{},{},{},{},{});\nFILE_SCHEMA(({}));\nENDSEC;\n",
            encode_string(&view),
            encode_string(&self.file_name),
            encode_string(&self.time_stamp),
            list(&self.author),
            list(&self.organization),
            encode_string(&self.preprocessor_version),
            encode_string(&self.originating_system),
            encode_string(&self.authorization),
            encode_string(&self.schema),
        ))
    }
}

/// `YYYY-MM-DDThh:mm:ss`, optionally followed by fractional seconds and `Z` or `±hh:mm`.
fn is_iso8601(text: &str) -> bool {
    let b = text.as_bytes();
    let digits = |range: std::ops::Range<usize>| {
        range
            .into_iter()
            .all(|i| b.get(i).is_some_and(u8::is_ascii_digit))
    };
    let at = |i: usize, c: u8| b.get(i) == Some(&c);
    if !(digits(0..4)
        && at(4, b'-')
        && digits(5..7)
        && at(7, b'-')
        && digits(8..10)
        && at(10, b'T'))
        || !(digits(11..13) && at(13, b':') && digits(14..16) && at(16, b':') && digits(17..19))
    {
        return false;
    }
    let mut rest = &text[19..];
    if let Some(frac) = rest.strip_prefix('.') {
        let n = frac.bytes().take_while(u8::is_ascii_digit).count();
        if n == 0 {
            return false;
        }
        rest = &frac[n..];
    }
    match rest.as_bytes() {
        [] | [b'Z'] => true,
        [b'+' | b'-', h1, h2, b':', m1, m2] => [h1, h2, m1, m2].iter().all(|d| d.is_ascii_digit()),
        _ => false,
    }
}

/// The whole file: `ISO-10303-21;`, the header, `DATA;`, the entity lines, `ENDSEC;`,
/// `END-ISO-10303-21;`, with `\n` line ends.
///
/// # Errors
/// [`WriteError::BadTimeStamp`] when the header's time stamp is not ISO 8601.
pub fn write_file(header: &Header, data: &DataWriter) -> Result<String, WriteError> {
    let header = header.to_text()?;
    let mut out = String::with_capacity(header.len() + data.text().len() + 64);
    out.push_str("ISO-10303-21;\n");
    out.push_str(&header);
    out.push_str("DATA;\n");
    out.push_str(data.text());
    out.push_str("ENDSEC;\nEND-ISO-10303-21;\n");
    Ok(out)
}

/// `original` (a STEP file) with `data`'s entity lines inserted just before the `ENDSEC;` that
/// closes its last DATA section. Every original byte stays where it was: the output is
/// `original[..at]`, the new lines, `original[at..]`. `ENDSEC;` inside strings and comments is not
/// mistaken for the keyword. The new lines use the file's line ending (`\r\n` or `\n`) and start
/// on a line of their own.
///
/// # Errors
/// [`WriteError::NoDataSection`] and [`WriteError::UnterminatedDataSection`] for files without a
/// closed DATA section, [`WriteError::IdClash`] when `data` did not start after the highest id
/// in the file.
pub fn append_to_data_section(original: &[u8], data: &DataWriter) -> Result<Vec<u8>, WriteError> {
    let scan = scan_data_sections(original);
    let at = match (scan.last_data_end, scan.open_data_line) {
        (_, Some(line)) => return Err(WriteError::UnterminatedDataSection { line }),
        (Some(at), None) => at,
        (None, None) => return Err(WriteError::NoDataSection),
    };
    if !data.is_empty() && data.after < scan.highest_id {
        return Err(WriteError::IdClash {
            first_new: data.after.saturating_add(1),
            highest_existing: scan.highest_id,
        });
    }
    let crlf = original[..at].ends_with(b"\r\n");
    let mut out = Vec::with_capacity(original.len() + data.text().len() + data.len() + 2);
    out.extend_from_slice(&original[..at]);
    if at > 0 && !matches!(original[at - 1], b'\n') && !data.is_empty() {
        out.extend_from_slice(if crlf { b"\r\n" } else { b"\n" });
    }
    for line in data.text().lines() {
        out.extend_from_slice(line.as_bytes());
        out.extend_from_slice(if crlf { b"\r\n" } else { b"\n" });
    }
    out.extend_from_slice(&original[at..]);
    Ok(out)
}

/// What [`append_to_data_section`] needs to know about a file.
struct DataScan {
    /// Byte offset of the `ENDSEC` closing the last DATA section.
    last_data_end: Option<usize>,
    /// Line of a `DATA` keyword whose section is still open at the end of the file.
    open_data_line: Option<usize>,
    /// The highest `#n` defined in any DATA section.
    highest_id: u32,
}

/// One pass over the statements of a STEP file, skipping strings (`'...'` with `''`) and
/// comments (`/* */`), noting where DATA sections open and close and the highest instance id.
fn scan_data_sections(bytes: &[u8]) -> DataScan {
    let mut scan = DataScan {
        last_data_end: None,
        open_data_line: None,
        highest_id: 0,
    };
    let (mut i, mut line) = (0, 1);
    // Start of the current statement's first significant byte, and its line.
    let mut start: Option<(usize, usize)> = None;
    while i < bytes.len() {
        match bytes[i] {
            b'\n' => line += 1,
            b'\'' => {
                start.get_or_insert((i, line));
                i += 1;
                while i < bytes.len() {
                    match bytes[i] {
                        b'\'' if bytes.get(i + 1) == Some(&b'\'') => i += 1,
                        b'\'' => break,
                        b'\n' => line += 1,
                        _ => {}
                    }
                    i += 1;
                }
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                i += 2;
                while i < bytes.len() && !(bytes[i] == b'*' && bytes.get(i + 1) == Some(&b'/')) {
                    if bytes[i] == b'\n' {
                        line += 1;
                    }
                    i += 1;
                }
                i += 1;
            }
            b';' => {
                if let Some((s, s_line)) = start.take() {
                    let statement = &bytes[s..i];
                    let keyword_end = statement
                        .iter()
                        .position(|b| !(b.is_ascii_alphanumeric() || *b == b'_' || *b == b'-'))
                        .unwrap_or(statement.len());
                    match &statement[..keyword_end] {
                        b"DATA" => scan.open_data_line = Some(s_line),
                        b"ENDSEC" if scan.open_data_line.is_some() => {
                            scan.open_data_line = None;
                            scan.last_data_end = Some(s);
                        }
                        _ if scan.open_data_line.is_some() && statement.first() == Some(&b'#') => {
                            let digits = statement[1..]
                                .iter()
                                .take_while(|b| b.is_ascii_digit())
                                .count();
                            let id = std::str::from_utf8(&statement[1..1 + digits])
                                .ok()
                                .and_then(|d| d.parse().ok());
                            scan.highest_id = scan.highest_id.max(id.unwrap_or(u32::MAX));
                        }
                        _ => {}
                    }
                }
            }
            b if b.is_ascii_whitespace() => {}
            _ => {
                start.get_or_insert((i, line));
            }
        }
        i += 1;
    }
    scan
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An independent decoder of STEP string literals (quotes, `''`, `\\`, `\X2\…\X0\`,
    /// `\X4\…\X0\`, `\X\hh`), written from the standard to check the encoder against.
    fn decode(literal: &str) -> String {
        let inner = literal
            .strip_prefix('\'')
            .and_then(|s| s.strip_suffix('\''))
            .expect("test literal is quoted");
        let chars: Vec<char> = inner.chars().collect();
        let mut units: Vec<u16> = Vec::new();
        let mut i = 0;
        let hex = |s: &[char]| u32::from_str_radix(&s.iter().collect::<String>(), 16).expect("hex");
        while i < chars.len() {
            match chars[i] {
                '\'' => {
                    assert_eq!(chars[i + 1], '\'', "lone quote inside literal");
                    units.push(u16::from(b'\''));
                    i += 2;
                }
                '\\' if chars[i + 1] == '\\' => {
                    units.push(u16::from(b'\\'));
                    i += 2;
                }
                '\\' if chars[i..].starts_with(&['\\', 'X', '2', '\\']) => {
                    i += 4;
                    while !chars[i..].starts_with(&['\\', 'X', '0', '\\']) {
                        units.push(hex(&chars[i..i + 4]) as u16);
                        i += 4;
                    }
                    i += 4;
                }
                '\\' if chars[i..].starts_with(&['\\', 'X', '4', '\\']) => {
                    i += 4;
                    while !chars[i..].starts_with(&['\\', 'X', '0', '\\']) {
                        let c = char::from_u32(hex(&chars[i..i + 8])).expect("scalar");
                        let mut buf = [0u16; 2];
                        units.extend_from_slice(c.encode_utf16(&mut buf));
                        i += 8;
                    }
                    i += 4;
                }
                '\\' if chars[i..].starts_with(&['\\', 'X', '\\']) => {
                    units.push(hex(&chars[i + 3..i + 5]) as u16);
                    i += 5;
                }
                c => {
                    assert!((' '..='~').contains(&c), "unescaped non-printable {c:?}");
                    units.push(c as u16);
                    i += 1;
                }
            }
        }
        String::from_utf16(&units).expect("valid UTF-16")
    }

    #[test]
    fn strings_round_trip_through_an_independent_decoder() {
        for text in [
            "",
            "plain ASCII 0-9 ~!",
            "it's",
            "''",
            "C:\\temp\\x",
            "\\X2\\ looks like an escape",
            "Baustraße",
            "Größe Ü",
            "Kran 🏗 crane",
            "🚧🚜",
            "tab\there\nnewline",
            "mixed é and 'quote' and \\ and 😀!",
        ] {
            let literal = encode_string(text);
            assert!(literal.is_ascii(), "{literal} is not ASCII");
            assert_eq!(decode(&literal), text, "literal {literal}");
        }
    }

    #[test]
    fn random_strings_round_trip() {
        // A fixed-seed xorshift, so the cases are the same on every run.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let pool: Vec<char> = "aZ09 '\\\\/*;,()$#."
            .chars()
            .chain(['ä', 'ß', 'Ω', '中', '\u{7f}', '\u{0}', '\u{ffff}', '🏗', '𝄞'])
            .collect();
        for _ in 0..2000 {
            let len = (next() % 12) as usize;
            let text: String = (0..len)
                .map(|_| pool[(next() % pool.len() as u64) as usize])
                .collect();
            let literal = encode_string(&text);
            assert!(literal.is_ascii());
            assert_eq!(decode(&literal), text, "literal {literal}");
        }
    }

    #[test]
    fn strings_encode_as_revit_does() {
        assert_eq!(encode_string("it's"), "'it''s'");
        assert_eq!(encode_string("a\\b"), "'a\\\\b'");
        assert_eq!(encode_string("Baustraße"), "'Baustra\\X2\\00DF\\X0\\e'");
        assert_eq!(encode_string("Größe"), "'Gr\\X2\\00F600DF\\X0\\e'");
        // U+1F3D7 BUILDING CONSTRUCTION goes into an \X4\ run; switching runs closes the old one.
        assert_eq!(encode_string("🏗"), "'\\X4\\0001F3D7\\X0\\'");
        assert_eq!(
            encode_string("ü🏗a"),
            "'\\X2\\00FC\\X0\\\\X4\\0001F3D7\\X0\\a'"
        );
    }

    #[test]
    fn reals_always_have_a_decimal_point_and_read_back_exactly() {
        let cases = [
            (0.0, "0."),
            (-0.0, "0."),
            (1.0, "1."),
            (-2.5, "-2.5"),
            (0.3048, "0.3048"),
            (1e-7, "1.E-7"),
            (1.5e300, "1.5E300"),
            (123456.789, "123456.789"),
        ];
        for (value, text) in cases {
            let written = format_real(value).expect("finite");
            assert_eq!(written, text);
            let read: f64 = written.parse().expect("Rust parses STEP reals");
            assert_eq!(read, value);
        }
        for value in [
            0.1 + 0.2,
            std::f64::consts::PI,
            -1e-300,
            6.02e23,
            f64::MAX,
            f64::MIN_POSITIVE,
        ] {
            let written = format_real(value).expect("finite");
            assert!(written.contains('.'), "{written}");
            assert_eq!(written.parse::<f64>().expect("parses"), value);
        }
    }

    #[test]
    fn non_finite_reals_are_refused_and_leave_nothing_behind() {
        let mut data = DataWriter::starting_after(10);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let err = data
                .add("IFCCARTESIANPOINT", vec![Value::reals([0.0, bad])])
                .expect_err("non-finite real must fail");
            assert!(
                matches!(err, WriteError::NonFiniteReal { entity: 11, .. }),
                "{err}"
            );
        }
        assert!(data.is_empty());
        assert_eq!(data.text(), "");
        assert_eq!(
            data.add("IFCDIRECTION", vec![Value::reals([1.0, 0.0])]),
            Ok(EntityId(11))
        );
    }

    #[test]
    fn entity_lines_spell_every_value_kind() {
        let attrs = vec![
            Value::Null,
            Value::Derived,
            Value::Integer(-3),
            Value::Real(2.0),
            Value::str("Kran"),
            Value::e("ELEMENT"),
            Value::Ref(EntityId(7)),
            Value::Bool(true),
            Value::Bool(false),
            Value::typed("IFCPOSITIVELENGTHMEASURE", Value::Real(50.0)),
            Value::List(vec![
                Value::refs([EntityId(1), EntityId(2)]),
                Value::List(vec![]),
            ]),
        ];
        assert_eq!(
            format_entity(EntityId(42), "IFCTEST", &attrs),
            Ok("#42=IFCTEST($,*,-3,2.,'Kran',.ELEMENT.,#7,.T.,.F.,IFCPOSITIVELENGTHMEASURE(50.),((#1,#2),()));".to_owned())
        );
    }

    #[test]
    fn bad_keywords_are_refused() {
        for (keyword, attrs) in [
            ("IfcWall", vec![]),
            ("IFC WALL", vec![]),
            ("", vec![]),
            ("IFCWALL", vec![Value::e("not.ok")]),
            ("IFCWALL", vec![Value::typed("ifclabel", Value::str("x"))]),
        ] {
            let err = format_entity(EntityId(1), keyword, &attrs).expect_err("bad keyword");
            assert!(
                matches!(err, WriteError::BadKeyword { entity: 1, .. }),
                "{err}"
            );
        }
    }

    #[test]
    fn ids_increase_from_the_starting_id_and_overflow_is_an_error() {
        let mut data = DataWriter::starting_after(1000);
        let a = data.add("IFCOWNERHISTORY", vec![]).expect("ok");
        let b = data
            .add("IFCOWNERHISTORY", vec![Value::Ref(a)])
            .expect("ok");
        assert_eq!(
            (a, b, data.last_id(), data.len()),
            (EntityId(1001), EntityId(1002), 1002, 2)
        );
        assert_eq!(
            data.text(),
            "#1001=IFCOWNERHISTORY();\n#1002=IFCOWNERHISTORY(#1001);\n"
        );
        let mut full = DataWriter::starting_after(u32::MAX);
        assert_eq!(
            full.add("IFCWALL", vec![]),
            Err(WriteError::IdOverflow { last: u32::MAX })
        );
    }

    #[test]
    fn global_ids_use_the_alphabet_and_decode_back() {
        let mut seen = std::collections::HashSet::new();
        for i in 0..5000u32 {
            let id = GlobalId::from_seed(format!("sample/element {i}").as_bytes());
            let text = id.as_str();
            assert_eq!(text.len(), 22);
            assert!(matches!(text.as_bytes()[0], b'0'..=b'3'), "{text}");
            assert!(
                text.bytes().all(|b| GLOBAL_ID_ALPHABET.contains(&b)),
                "{text}"
            );
            assert_eq!(GlobalId::parse(text), Some(id));
            assert!(seen.insert(id), "duplicate GlobalId {text} for seed {i}");
        }
        assert_eq!(GlobalId::from_seed(b"x"), GlobalId::from_seed(b"x"));
    }

    #[test]
    fn global_id_compression_matches_known_values() {
        assert_eq!(GlobalId::from_u128(0).as_str(), "0000000000000000000000");
        assert_eq!(
            GlobalId::from_u128(u128::MAX).as_str(),
            "3$$$$$$$$$$$$$$$$$$$$$"
        );
        assert_eq!(GlobalId::from_u128(63).as_str(), "000000000000000000000$");
        assert_eq!(
            GlobalId::from_u128(1 << 126).as_str(),
            "1000000000000000000000"
        );
        let v = 0x0123_4567_89ab_cdef_fedc_ba98_7654_3210;
        assert_eq!(GlobalId::from_u128(v).to_u128(), v);
        for bad in [
            "",
            "4000000000000000000000",
            "000000000000000000000",
            "00000000000000000000-0",
        ] {
            assert_eq!(GlobalId::parse(bad), None, "{bad}");
        }
    }

    #[test]
    fn random_global_ids_carry_the_uuid_v4_marks() {
        for bits in [0u128, u128::MAX, 0x5555_5555_5555_5555_5555_5555_5555_5555] {
            let v = GlobalId::from_random(bits).to_u128();
            assert_eq!((v >> 76) & 0xf, 4);
            assert_eq!((v >> 62) & 0x3, 2);
        }
        assert_ne!(GlobalId::from_random(1), GlobalId::from_random(2));
    }

    #[test]
    fn a_whole_file_has_header_data_and_trailer() {
        let mut data = DataWriter::starting_after(0);
        data.add("IFCPERSON", vec![Value::Null, Value::str("Müller")])
            .expect("ok");
        let mut header = Header::new(
            "IFC2X3",
            "CoordinationView_V2.0",
            "a.ifc",
            "2027-03-01T07:00:00",
        );
        header.author = vec!["Anna".into(), "Ömer".into()];
        let text = write_file(&header, &data).expect("ok");
        assert!(text.is_ascii());
        let expected_start = "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('ViewDefinition [CoordinationView_V2.0]'),'2;1');\nFILE_NAME('a.ifc','2027-03-01T07:00:00',('Anna','\\X2\\00D6\\X0\\mer'),(''),";
        assert!(text.starts_with(expected_start), "{text}");
        assert!(text.contains("FILE_SCHEMA(('IFC2X3'));\nENDSEC;\nDATA;\n#1=IFCPERSON($,'M\\X2\\00FC\\X0\\ller');\nENDSEC;\nEND-ISO-10303-21;\n"));
    }

    fn two_new_entities_after(after: u32) -> DataWriter {
        let mut data = DataWriter::starting_after(after);
        data.add("IFCCARTESIANPOINT", vec![Value::reals([1.0, 2.0, 3.0])])
            .expect("ok");
        data.add("IFCDIRECTION", vec![Value::reals([0.0, 0.0, 1.0])])
            .expect("ok");
        data
    }

    #[test]
    fn appending_keeps_every_original_byte_and_inserts_before_endsec() {
        let original = "ISO-10303-21;\nHEADER;\nFILE_NAME('ENDSEC;',$);\nENDSEC;\nDATA;\n#1=IFCLABEL('a;ENDSEC;b');\n/* ENDSEC; */\n#7=IFCX(#1);\nENDSEC;\nEND-ISO-10303-21;\n";
        let data = two_new_entities_after(7);
        let out =
            String::from_utf8(append_to_data_section(original.as_bytes(), &data).expect("ok"))
                .expect("utf8");
        let at = original.rfind("ENDSEC;").expect("endsec");
        assert_eq!(&out[..at], &original[..at]);
        assert_eq!(&out[at..at + data.text().len()], data.text());
        assert_eq!(&out[at + data.text().len()..], &original[at..]);
    }

    #[test]
    fn appending_follows_the_files_line_ends_and_starts_a_new_line() {
        let crlf = "ISO-10303-21;\r\nDATA;\r\n#1=IFCX();\r\nENDSEC;\r\nEND-ISO-10303-21;\r\n";
        let out = append_to_data_section(crlf.as_bytes(), &two_new_entities_after(1)).expect("ok");
        let text = String::from_utf8(out).expect("utf8");
        assert!(text.contains("#1=IFCX();\r\n#2=IFCCARTESIANPOINT((1.,2.,3.));\r\n#3=IFCDIRECTION((0.,0.,1.));\r\nENDSEC;"), "{text}");
        let one_line = "ISO-10303-21;DATA;#1=IFCX();ENDSEC;END-ISO-10303-21;";
        let text = String::from_utf8(
            append_to_data_section(one_line.as_bytes(), &two_new_entities_after(1)).expect("ok"),
        )
        .expect("utf8");
        assert_eq!(
            text,
            "ISO-10303-21;DATA;#1=IFCX();\n#2=IFCCARTESIANPOINT((1.,2.,3.));\n#3=IFCDIRECTION((0.,0.,1.));\nENDSEC;END-ISO-10303-21;"
        );
    }

    #[test]
    fn appending_goes_into_the_last_data_section() {
        let two = "ISO-10303-21;\nDATA;\n#1=IFCX();\nENDSEC;\nDATA;\n#2=IFCX();\nENDSEC;\nEND-ISO-10303-21;\n";
        let text = String::from_utf8(
            append_to_data_section(two.as_bytes(), &two_new_entities_after(2)).expect("ok"),
        )
        .expect("utf8");
        assert!(text.ends_with("#2=IFCX();\n#3=IFCCARTESIANPOINT((1.,2.,3.));\n#4=IFCDIRECTION((0.,0.,1.));\nENDSEC;\nEND-ISO-10303-21;\n"), "{text}");
    }

    #[test]
    fn appending_refuses_files_without_a_closed_data_section_and_clashing_ids() {
        let data = two_new_entities_after(5);
        assert_eq!(
            append_to_data_section(b"ISO-10303-21;\nHEADER;\nENDSEC;\n", &data),
            Err(WriteError::NoDataSection)
        );
        assert_eq!(
            append_to_data_section(
                b"ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n#1=IFCX('ENDSEC;');\n",
                &data
            ),
            Err(WriteError::UnterminatedDataSection { line: 4 })
        );
        assert_eq!(
            append_to_data_section(b"DATA;\n#9=IFCX();\nENDSEC;\n", &data),
            Err(WriteError::IdClash {
                first_new: 6,
                highest_existing: 9
            })
        );
    }

    #[test]
    fn appending_to_a_committed_sample_keeps_it_as_a_prefix() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/ifc_samples/pit_mine.ifc");
        let original = std::fs::read(path).expect("sample is committed");
        let highest = scan_data_sections(&original).highest_id;
        assert!(highest > 300, "found #{highest}");
        let data = two_new_entities_after(highest);
        let out = append_to_data_section(&original, &data).expect("ok");
        let tail = b"ENDSEC;\nEND-ISO-10303-21;\n";
        assert_eq!(
            &out[..original.len() - tail.len()],
            &original[..original.len() - tail.len()]
        );
        assert!(out.ends_with(tail));
        assert_eq!(out.len(), original.len() + data.text().len());
    }

    #[test]
    fn time_stamps_must_be_iso8601() {
        for good in [
            "2027-03-01T07:00:00",
            "2027-03-01T07:00:00Z",
            "2027-03-01T07:00:00.25+01:00",
        ] {
            assert!(is_iso8601(good), "{good}");
        }
        for bad in [
            "",
            "2027-03-01",
            "2027-03-01 07:00:00",
            "2027-03-01T07:00:00+1",
            "2027-03-01T07:00:00.",
        ] {
            let header = Header::new("IFC4", "ReferenceView_V1.2", "a.ifc", bad);
            assert_eq!(
                header.to_text(),
                Err(WriteError::BadTimeStamp(bad.to_owned()))
            );
        }
    }
}
