//! The one file that names `ifc_lite_core` and `ifc_lite_geometry` types.
//!
//! Everything the rest of `ifc` needs from those crates goes through the functions here, in our
//! own types: the record scan ([`scan`]), attribute decoding ([`decode`]), schema facts
//! ([`SchemaFacts`]) and meshing ([`mesh_products`]). Their releases break often; when they do,
//! only this file changes.
//!
//! Invariants: no function here panics on input; spans handed to [`decode`] come from [`scan`]
//! over the same bytes.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;

use ifc_lite_core::{
    AttributeValue, EntityDecoder, EntityIndex, EntityScanner, RtcVerdict, SchemaVersion,
};
use ifc_lite_geometry::{GeometryRouter, RouterConfig};

use super::EntityId;
use super::entity::{Attribute, Entity};
use super::parallel::map_chunks;

/// One instance found by the scan: its id, raw keyword and byte span (`#` to `;` inclusive).
#[derive(Clone, Copy, Debug)]
pub(crate) struct RawRecord<'a> {
    pub id: u32,
    pub keyword: &'a str,
    pub start: usize,
    pub end: usize,
}

/// Scans the DATA section from `from`, yielding every well-formed record in file order.
///
/// Records the scanner cannot close are skipped here; the caller sees them as non-blank gaps
/// between consecutive records and reports them.
pub(crate) fn scan(bytes: &[u8], from: usize) -> impl Iterator<Item = RawRecord<'_>> {
    let mut scanner = EntityScanner::new_at(bytes, from);
    std::iter::from_fn(move || {
        scanner
            .next_entity()
            .map(|(id, keyword, start, end)| RawRecord {
                id,
                keyword,
                start,
                end,
            })
    })
}

/// Decodes the record at `start..end` into an [`Entity`]; `class` is the caller's canonical name.
///
/// # Errors
/// The parser's message when the record does not tokenize.
pub(crate) fn decode(
    bytes: &[u8],
    start: usize,
    end: usize,
    class: &str,
) -> Result<Entity, String> {
    let span = bytes
        .get(start..end)
        .ok_or_else(|| "record span outside the file".to_string())?;
    let (id, _, tokens) = ifc_lite_core::parse_entity(span).map_err(|e| e.to_string())?;
    let attributes = tokens
        .iter()
        .map(|token| convert(&AttributeValue::from_token(token)))
        .collect();
    Ok(Entity {
        id: EntityId(id),
        class: class.to_string(),
        attributes,
    })
}

fn convert(value: &AttributeValue) -> Attribute {
    match value {
        AttributeValue::EntityRef(id) => Attribute::Ref(EntityId(*id)),
        AttributeValue::String(s) => Attribute::Text(s.clone()),
        AttributeValue::Integer(i) => Attribute::Integer(*i),
        AttributeValue::Float(x) => Attribute::Real(*x),
        AttributeValue::Binary(hex) => Attribute::Binary(hex.clone()),
        AttributeValue::Enum(e) => Attribute::Enum(e.clone()),
        AttributeValue::List(items) => Attribute::List(items.iter().map(convert).collect()),
        AttributeValue::Typed { name, value } => {
            Attribute::Typed(name.to_string(), Box::new(convert(value)))
        }
        AttributeValue::Null => Attribute::Null,
        AttributeValue::Derived => Attribute::Derived,
    }
}

/// The first `FILE_SCHEMA` identifier of the header, as written.
pub(crate) fn declared_schema(bytes: &[u8]) -> Option<String> {
    ifc_lite_core::declared_schema_bounded(bytes)
}

/// Class names, supertypes and attribute order from the bundled EXPRESS schemas.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SchemaFacts(SchemaVersion);

impl SchemaFacts {
    /// The facts for a header schema name (`IFC4X3_RC4` → the IFC4X3 family), if bundled.
    pub fn for_header(name: &str) -> Option<SchemaFacts> {
        SchemaVersion::from_file_schema(name).map(SchemaFacts)
    }

    /// The class and its supertypes, nearest first, canonically spelled; `None` if unknown.
    pub fn class_path(self, keyword: &str) -> Option<Vec<String>> {
        let mut info = self.0.entity_info(keyword)?;
        let mut path = vec![pascal_case(info.name)];
        // The EXPRESS graph is a tree; the bound only guards against a corrupt registry.
        for _ in 0..64 {
            let Some(parent) = info.parent.and_then(|p| self.0.entity_info(p)) else {
                break;
            };
            path.push(pascal_case(parent.name));
            info = parent;
        }
        Some(path)
    }

    /// Whether `class` is `parent` or one of its subtypes (case-insensitive); allocates nothing,
    /// because the per-property unit checks ask it several times per property.
    pub fn is_subtype(self, class: &str, parent: &str) -> bool {
        self.0.is_subtype_of(class, parent)
    }

    /// The attribute names of `class` in STEP order (inherited first).
    pub fn attribute_names(self, class: &str) -> Option<&'static [&'static str]> {
        self.0.attribute_names(class)
    }
}

/// `IFCWALLSTANDARDCASE` → `IfcWallStandardCase`, as the schema spells it.
fn pascal_case(upper: &str) -> String {
    ifc_lite_core::IfcType::from_str(upper).name().to_string()
}

/// What the mesher produced for one product, in world coordinates and metres.
#[derive(Debug, Default)]
pub(crate) struct ProductGeometry {
    /// The world transform of the product's placement (column-major 4×4), or why it failed.
    pub placement: Option<Result<[f64; 16], String>>,
    /// Vertices in world metres.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
    /// Why the body could not be meshed, if it could not.
    pub mesh_error: Option<String>,
}

/// Meshes and places `products` (ids with their spans) with `ifc-lite-geometry`.
///
/// `spans` indexes every record of the file; `unit_scale` is metres per file length unit, as
/// resolved by our own unit code (the mesher is told, not asked). A product whose mesher call
/// panics gets a `mesh_error` instead of bringing the process down.
pub(crate) fn mesh_products(
    bytes: &[u8],
    spans: impl Iterator<Item = (u32, usize, usize)>,
    products: &[u32],
    unit_scale: f64,
) -> Vec<ProductGeometry> {
    let mut spans: Vec<(u32, usize, usize)> = spans.collect();
    let patched = mesher_view(bytes, &mut spans, products);
    let bytes = patched.as_deref().unwrap_or(bytes);
    let mut index = EntityIndex::default();
    index.extend(spans.into_iter().map(|(id, start, end)| (id, (start, end))));
    let index = Arc::new(index);
    // Byte-identical items (repeated beams, mapped families) are meshed once, across threads.
    let dedup = GeometryRouter::new_dedup_cache();
    let mapped = GeometryRouter::new_mapped_item_cache();
    let new_decoder = || {
        let mut decoder = EntityDecoder::with_arc_index(bytes, Arc::clone(&index));
        // The decoder would resolve the length unit itself; seed ours so both agree by construction.
        let plane_angle = decoder.plane_angle_to_radians();
        decoder.seed_unit_scales(unit_scale, plane_angle);
        decoder
    };
    let config = |rtc_offset| RouterConfig {
        unit_scale,
        rtc_offset,
        ..RouterConfig::default()
    };
    // Mesh positions are f32: at georeferenced coordinates (4.5e6 m) that is 0.5 m steps, so
    // meshes are built relative to an anchor near the model and shifted back in f64.
    let rtc = match GeometryRouter::from_config(config((0.0, 0.0, 0.0)))
        .detect_rtc_offset_for_file(bytes, &mut new_decoder())
    {
        Some(RtcVerdict::Large { anchor }) => anchor,
        _ => (0.0, 0.0, 0.0),
    };
    let init = || {
        let decoder = new_decoder();
        let mut router = GeometryRouter::from_config(config(rtc));
        router.enable_content_dedup_shared(Arc::clone(&dedup));
        router.enable_shared_mapped_item_cache(Arc::clone(&mapped));
        (decoder, router)
    };
    map_chunks(products.len(), 16, init, |(decoder, router), range| {
        products[range]
            .iter()
            .map(|&id| {
                catch_unwind(AssertUnwindSafe(|| mesh_one(router, decoder, id, rtc)))
                    .unwrap_or_else(|_| ProductGeometry {
                        mesh_error: Some("the mesher panicked on this product".into()),
                        ..ProductGeometry::default()
                    })
            })
            .collect()
    })
}

/// The keyword of the records [`mesher_view`] re-keywords, and what it becomes.
const BARE_REPRESENTATION: (&[u8], &[u8]) =
    (b"IFCPRODUCTREPRESENTATION", b"IFCPRODUCTDEFINITIONSHAPE");

/// IfcProduct.ObjectPlacement: the sixth attribute of every product class.
const OBJECT_PLACEMENT: usize = 5;

/// The file as `ifc-lite-geometry` should see it, when that differs from the bytes: a copy with
/// rewritten records appended and their spans in `spans` pointed there; `None` (and `spans` left
/// alone) when no record needs it. Two rewrites, both keeping what IfcOpenShell makes of the file:
/// - the mesher meshes a product only through an IfcProductDefinitionShape, but IFC2X3 types
///   IfcProduct.Representation as its supertype IfcProductRepresentation, and some exporters
///   write that bare supertype (AutoCAD Architecture 2010: every product of the corpus's
///   `acad2010_objects.ifc`). Both have the same three attributes, so the record is re-keyworded;
/// - the mesher gives up on a whole product whose ObjectPlacement is a dangling reference (the
///   corpus's `580--wall--wrong-geometry.ifc`); the placement becomes `$`, i.e. the world origin,
///   which is also where the model's own placement code puts it (with a warning).
///
/// A third rewrite departs from IfcOpenShell on purpose: a boolean DIFFERENCE whose cutter is
/// bounded (a solid, an IfcPolygonalBoundedHalfSpace, an IfcBoxedHalfSpace) becomes its first
/// operand, so the footprint is the host's, uncut. The mesher subtracts those with exact
/// predicates, its slowest operation (the corpus's 580 wall: 0.2 s for 15 cuts; construction.ifc:
/// 19 bounded half-spaces, 40 % of its import), and a cut can only shrink the footprint where it
/// goes through the host's whole height; openings (IfcRelVoidsElement) are not cut either, so
/// footprints are the bodies before subtractions: never smaller than the real ones (on the
/// corpus, 2 of 4,833 bounding boxes grow past IfcOpenShell's by more than 5 cm: 5.7 cm, two
/// duplex.ifc walls). Unbounded IfcHalfSpaceSolid clips are cheap plane cuts and stay.
fn mesher_view(
    bytes: &[u8],
    spans: &mut [(u32, usize, usize)],
    products: &[u32],
) -> Option<Vec<u8>> {
    let records: rustc_hash::FxHashMap<u32, (usize, usize)> = spans
        .iter()
        .map(|&(id, start, end)| (id, (start, end)))
        .collect();
    let record_of = |id: u32| {
        let &(start, end) = records.get(&id)?;
        bytes.get(start..end)
    };
    let products: rustc_hash::FxHashSet<u32> = products.iter().copied().collect();
    let mut uncut = UncutHosts::new(record_of);
    let mut copy: Option<Vec<u8>> = None;
    for (id, start, end) in spans.iter_mut() {
        let Some(record) = bytes.get(*start..*end) else {
            continue;
        };
        let rewritten = uncut
            .rewrite(*id)
            .or_else(|| rewrite(record, products.contains(id), &|r| records.contains_key(&r)));
        let Some(rewritten) = rewritten else {
            continue;
        };
        let copy = copy.get_or_insert_with(|| {
            let mut c = bytes.to_vec();
            c.push(b'\n');
            c
        });
        let new_start = copy.len();
        copy.extend_from_slice(&rewritten);
        (*start, *end) = (new_start, copy.len());
        copy.push(b'\n');
    }
    copy
}

/// Keywords of the cutters [`UncutHosts`] keeps: unbounded half-spaces, which the mesher clips
/// as planes.
const HALF_SPACES: [&[u8]; 1] = [b"IFCHALFSPACESOLID"];

/// For each boolean DIFFERENCE with a bounded cutter, its host: the first operand, followed
/// through nested such differences. Memoised, so that long chains cost linear time in all.
struct UncutHosts<'a, F: Fn(u32) -> Option<&'a [u8]>> {
    record_of: F,
    known: rustc_hash::FxHashMap<u32, Resolved>,
}

#[derive(Clone, Copy)]
enum Resolved {
    /// A bounded cut, with the id of its host.
    Host(u32),
    /// Not a bounded cut: the host of the cuts above it.
    NotCut,
    /// A cut without a host (a cycle, a dangling operand), or one on the walk in progress.
    NoHost,
}

impl<'a, F: Fn(u32) -> Option<&'a [u8]>> UncutHosts<'a, F> {
    fn new(record_of: F) -> Self {
        UncutHosts {
            record_of,
            known: rustc_hash::FxHashMap::default(),
        }
    }

    /// `#id`'s record rewritten as its host's record under the id `#id`, or `None` when `#id` is
    /// not a bounded cut with a host.
    fn rewrite(&mut self, id: u32) -> Option<Vec<u8>> {
        let host = self.host_of(id)?;
        let record = (self.record_of)(host)?;
        let body = &record[record.iter().position(|&b| b == b'=')?..];
        Some([format!("#{id}").as_bytes(), body].concat())
    }

    fn host_of(&mut self, id: u32) -> Option<u32> {
        if let Some(&resolved) = self.known.get(&id) {
            return match resolved {
                Resolved::Host(host) => Some(host),
                Resolved::NotCut | Resolved::NoHost => None,
            };
        }
        let mut chain = Vec::new();
        let mut at = id;
        let host = loop {
            match self.known.get(&at) {
                Some(Resolved::Host(host)) => break Some(*host),
                Some(Resolved::NotCut) => break Some(at),
                Some(Resolved::NoHost) => break None,
                None => {}
            }
            let Some(record) = (self.record_of)(at) else {
                break None;
            };
            match bounded_cut_host(record, &self.record_of) {
                Some(next) => {
                    // Marked until the walk ends, so that meeting it again is a cycle.
                    self.known.insert(at, Resolved::NoHost);
                    chain.push(at);
                    at = next;
                }
                None => {
                    self.known.insert(at, Resolved::NotCut);
                    break Some(at);
                }
            }
        };
        let resolved = host.map_or(Resolved::NoHost, Resolved::Host);
        for &link in &chain {
            self.known.insert(link, resolved);
        }
        host.filter(|_| !chain.is_empty())
    }
}

/// The host id of `record` when it is a DIFFERENCE whose cutter is not an unbounded half-space.
fn bounded_cut_host<'a>(
    record: &[u8],
    record_of: &impl Fn(u32) -> Option<&'a [u8]>,
) -> Option<u32> {
    let keyword = record_keyword(record)?;
    let is_boolean = [b"IFCBOOLEANRESULT".as_slice(), b"IFCBOOLEANCLIPPINGRESULT"]
        .iter()
        .any(|k| keyword.eq_ignore_ascii_case(k));
    let attribute = |k| {
        let (lo, hi) = top_level_attribute(record, k)?;
        std::str::from_utf8(&record[lo..hi]).ok().map(str::trim)
    };
    if !is_boolean || !attribute(0)?.eq_ignore_ascii_case(".DIFFERENCE.") {
        return None;
    }
    let reference = |k| attribute(k)?.strip_prefix('#')?.parse::<u32>().ok();
    let cutter = record_keyword(record_of(reference(2)?)?)?;
    if HALF_SPACES.iter().any(|k| cutter.eq_ignore_ascii_case(k)) {
        return None;
    }
    reference(1)
}

/// The keyword of `#id=KEYWORD(…);`, and the offset where it starts.
fn keyword_at(record: &[u8]) -> Option<(usize, &[u8])> {
    // The keyword starts after the `=` and any blanks and ends at `(` or a blank.
    let eq = record.iter().position(|&b| b == b'=')?;
    let at = eq
        + 1
        + record[eq + 1..]
            .iter()
            .take_while(|b| b.is_ascii_whitespace())
            .count();
    let len = record[at..]
        .iter()
        .take_while(|&&b| b != b'(' && !b.is_ascii_whitespace())
        .count();
    Some((at, &record[at..at + len]))
}

fn record_keyword(record: &[u8]) -> Option<&[u8]> {
    keyword_at(record).map(|(_, keyword)| keyword)
}

/// One record as [`mesher_view`] rewrites it, or `None` when it stays as it is.
fn rewrite(record: &[u8], is_product: bool, defined: &dyn Fn(u32) -> bool) -> Option<Vec<u8>> {
    let (at, keyword) = keyword_at(record)?;
    let (from, to) = BARE_REPRESENTATION;
    if keyword.eq_ignore_ascii_case(from) {
        return Some([&record[..at], to, &record[at + from.len()..]].concat());
    }
    if !is_product {
        return None;
    }
    let (lo, hi) = top_level_attribute(record, OBJECT_PLACEMENT)?;
    let text = std::str::from_utf8(&record[lo..hi]).ok()?.trim();
    let target: u32 = text.strip_prefix('#')?.parse().ok()?;
    if defined(target) {
        return None;
    }
    Some([&record[..lo], b"$".as_slice(), &record[hi..]].concat())
}

/// Byte range of the `index`-th top-level attribute of a record `#id=KEYWORD(a0,a1,…);`.
fn top_level_attribute(record: &[u8], index: usize) -> Option<(usize, usize)> {
    let open = record.iter().position(|&b| b == b'(')?;
    let (mut depth, mut in_string, mut n, mut from) = (0_usize, false, 0, open + 1);
    for (k, &b) in record.iter().enumerate().skip(open) {
        match b {
            // A quote inside a string is written twice, which toggles twice.
            b'\'' => in_string = !in_string,
            _ if in_string => {}
            b'(' => depth += 1,
            b')' if depth == 1 => return (n == index).then_some((from, k)),
            b')' => depth -= 1,
            b',' if depth == 1 => {
                if n == index {
                    return Some((from, k));
                }
                n += 1;
                from = k + 1;
            }
            _ => {}
        }
    }
    None
}

fn mesh_one(
    router: &GeometryRouter,
    decoder: &mut EntityDecoder,
    id: u32,
    rtc: (f64, f64, f64),
) -> ProductGeometry {
    let mut out = ProductGeometry::default();
    let entity = match decoder.decode_by_id(id) {
        Ok(entity) => entity,
        Err(e) => {
            out.mesh_error = Some(e.to_string());
            return out;
        }
    };
    out.placement = Some(
        router
            .resolve_scaled_placement(&entity, decoder)
            .map_err(|e| e.to_string()),
    );
    match router.process_element_parts(&entity, decoder) {
        Ok(parts) => {
            for mesh in parts {
                let base = out.vertices.len() as u32;
                let [ox, oy, oz] = [
                    mesh.origin[0] + rtc.0,
                    mesh.origin[1] + rtc.1,
                    mesh.origin[2] + rtc.2,
                ];
                out.vertices.extend(mesh.positions.chunks_exact(3).map(|p| {
                    [
                        ox + f64::from(p[0]),
                        oy + f64::from(p[1]),
                        oz + f64::from(p[2]),
                    ]
                }));
                let n_vertices = out.vertices.len() as u32 - base;
                out.triangles.extend(
                    mesh.indices
                        .chunks_exact(3)
                        .filter(|t| t.iter().all(|&i| i < n_vertices))
                        .map(|t| [base + t[0], base + t[1], base + t[2]]),
                );
            }
        }
        Err(e) => out.mesh_error = Some(e.to_string()),
    }
    out
}

/// Tokenizes the record at `start..end`, pushing every reference it holds onto `refs`.
///
/// Returns the reference held by the first attribute, if any (IfcLocalPlacement's
/// PlacementRelTo, used for cycle detection).
///
/// # Errors
/// The parser's message when the record does not tokenize.
pub(crate) fn record_refs(
    bytes: &[u8],
    start: usize,
    end: usize,
    refs: &mut Vec<u32>,
) -> Result<Option<u32>, String> {
    let span = bytes
        .get(start..end)
        .ok_or_else(|| "record span outside the file".to_string())?;
    let (_, _, tokens) = ifc_lite_core::parse_entity(span).map_err(|e| e.to_string())?;
    fn walk(token: &ifc_lite_core::Token<'_>, refs: &mut Vec<u32>) {
        match token {
            ifc_lite_core::Token::EntityRef(id) => refs.push(*id),
            ifc_lite_core::Token::List(items) | ifc_lite_core::Token::TypedValue(_, items) => {
                items.iter().for_each(|t| walk(t, refs));
            }
            _ => {}
        }
    }
    tokens.iter().for_each(|t| walk(t, refs));
    Ok(match tokens.first() {
        Some(ifc_lite_core::Token::EntityRef(id)) => Some(*id),
        _ => None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bare_product_representations_are_rekeyworded_in_a_copy() {
        let text = b"#1=IFCPRODUCTREPRESENTATION($,$,(#2));\n#3= IfcProductRepresentation ($,$,());\n#4=IFCPRODUCTREPRESENTATIONX($,$,());\n";
        let mut spans = vec![(1, 0, 38), (3, 39, 77), (4, 78, 115)];
        assert_eq!(
            &text[78..115],
            b"#4=IFCPRODUCTREPRESENTATIONX($,$,());".as_slice()
        );
        let copy = mesher_view(text, &mut spans, &[]).expect("two bare records");
        assert_eq!(
            &copy[..text.len()],
            text.as_slice(),
            "the original bytes stay in front"
        );
        let record = |k: usize| std::str::from_utf8(&copy[spans[k].1..spans[k].2]).unwrap();
        assert_eq!(record(0), "#1=IFCPRODUCTDEFINITIONSHAPE($,$,(#2));");
        assert_eq!(record(1), "#3= IFCPRODUCTDEFINITIONSHAPE ($,$,());");
        assert_eq!(spans[2], (4, 78, 115), "another keyword is left alone");
        let mut none = vec![(4, 78, 115)];
        assert!(mesher_view(text, &mut none, &[]).is_none());
    }

    #[test]
    fn a_dangling_object_placement_of_a_product_becomes_unset() {
        let text = b"#7=IFCBEAM('g',#8,'V,(x)','it''s',$,#2714,#13,$);\n#8=IFCOWNERHISTORY($);\n#9=IFCBEAM('h',#8,$,$,$,#8,#13,$);\n";
        let line = |k: usize| {
            let start: usize = text
                .split(|&b| b == b'\n')
                .take(k)
                .map(|l| l.len() + 1)
                .sum();
            let len = text.split(|&b| b == b'\n').nth(k).unwrap().len();
            (start, start + len)
        };
        let ((s0, e0), (s1, e1), (s2, e2)) = (line(0), line(1), line(2));
        let mut spans = vec![(7, s0, e0), (8, s1, e1), (9, s2, e2)];
        let copy = mesher_view(text, &mut spans, &[7, 9]).expect("#7 needs it");
        let record = std::str::from_utf8(&copy[spans[0].1..spans[0].2]).unwrap();
        assert_eq!(record, "#7=IFCBEAM('g',#8,'V,(x)','it''s',$,$,#13,$);");
        assert_eq!(spans[2], (9, s2, e2), "a defined placement stays");
        let mut not_product = vec![(7, s0, e0), (8, s1, e1)];
        assert!(mesher_view(text, &mut not_product, &[]).is_none());
    }

    #[test]
    fn bounded_cuts_leave_their_host_and_plane_clips_stay() {
        let lines = [
            "#1=IFCBOOLEANRESULT(.DIFFERENCE.,#2,#5);",
            "#2 = IfcBooleanResult (.DIFFERENCE., #3, #6);",
            "#3=IFCBOOLEANCLIPPINGRESULT(.DIFFERENCE.,#4,#7);",
            "#4=IFCEXTRUDEDAREASOLID(#9,#9,#9,3.);",
            "#5=IFCEXTRUDEDAREASOLID(#9,#9,#9,1.);",
            "#6=IFCFACETEDBREP(#9);",
            "#7=IFCHALFSPACESOLID(#9,.F.);",
            "#8=IFCBOOLEANRESULT(.UNION.,#4,#5);",
            "#9=IFCBOOLEANCLIPPINGRESULT(.DIFFERENCE.,#4,#10);",
            "#10=IFCPOLYGONALBOUNDEDHALFSPACE(#9,.F.,#9,#9);",
            "#11=IFCBOOLEANRESULT(.DIFFERENCE.,#12,#5);",
            "#12=IFCBOOLEANRESULT(.DIFFERENCE.,#11,#5);",
            "#13=IFCBOOLEANRESULT(.DIFFERENCE.,#99,#5);",
        ];
        let text = lines.join("\n");
        let mut at = 0;
        let mut spans: Vec<(u32, usize, usize)> = lines
            .iter()
            .enumerate()
            .map(|(k, line)| {
                let span = (k as u32 + 1, at, at + line.len());
                at += line.len() + 1;
                span
            })
            .collect();
        let copy = mesher_view(text.as_bytes(), &mut spans, &[]).expect("three bounded cuts");
        let record = |k: usize| std::str::from_utf8(&copy[spans[k].1..spans[k].2]).unwrap();
        // Both solid cuts become the half-space clip under their own ids, the bounded half-space
        // cut its host; the plane clip, the solids, the union, a cycle of cuts and a cut of a
        // missing host stay as written.
        assert_eq!(
            record(0),
            "#1=IFCBOOLEANCLIPPINGRESULT(.DIFFERENCE.,#4,#7);"
        );
        assert_eq!(
            record(1),
            "#2=IFCBOOLEANCLIPPINGRESULT(.DIFFERENCE.,#4,#7);"
        );
        assert_eq!(record(8), "#9=IFCEXTRUDEDAREASOLID(#9,#9,#9,3.);");
        for (k, line) in lines.iter().enumerate() {
            if ![0, 1, 8].contains(&k) {
                assert_eq!(record(k), *line);
            }
        }
    }

    #[test]
    fn a_long_chain_of_cuts_resolves_every_link_to_the_host() {
        // #1 is the host; #k cuts #k-1 with the solid #1, so every #k ≥ 2 is the host uncut.
        let n = 20_000;
        let mut text = String::from("#1=IFCEXTRUDEDAREASOLID($,$,$,1.);");
        let mut spans = vec![(1, 0, text.len())];
        for k in 2..=n {
            text.push('\n');
            let start = text.len();
            text.push_str(&format!(
                "#{k}=IFCBOOLEANRESULT(.DIFFERENCE.,#{},#1);",
                k - 1
            ));
            spans.push((k, start, text.len()));
        }
        let copy = mesher_view(text.as_bytes(), &mut spans, &[]).expect("every link is a cut");
        for &(k, start, end) in &spans[1..] {
            let record = std::str::from_utf8(&copy[start..end]).unwrap();
            assert_eq!(record, format!("#{k}=IFCEXTRUDEDAREASOLID($,$,$,1.);"));
        }
    }
}
