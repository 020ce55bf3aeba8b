//! `sitefleet inspect SITE.ifc`: what an IFC file holds.
//!
//! Prints schema, units, georeferencing, counts per class, the spatial tree and the warnings;
//! `--json` prints the same as one JSON object.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

use geo::BoundingRect;
use serde_json::{Value, json};

use super::Failure;
use crate::ifc::{EntityId, Model, Product};

/// Arguments of `sitefleet inspect`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The IFC file to read.
    pub file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `sitefleet inspect`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let started = std::time::Instant::now();
    let spinner = super::progress::stage("reading the model");
    let model = Model::open(&args.file).map_err(Failure::bad_input)?;
    drop(spinner);
    let seconds = started.elapsed().as_secs_f64();
    let out = if args.json {
        let mut text = serde_json::to_string_pretty(&summary_json(&model, seconds))
            .map_err(Failure::internal)?;
        text.push('\n');
        text
    } else {
        summary_text(&model, seconds)
    };
    if args.json || super::progress::verbosity() >= super::progress::Verbosity::Normal {
        print!("{out}");
    }
    Ok(())
}

/// The spatial tree: spatial products, nesting by containment/aggregation, in file order.
struct Tree<'a> {
    roots: Vec<&'a Product>,
    children: BTreeMap<EntityId, Vec<&'a Product>>,
}

fn is_spatial(p: &Product) -> bool {
    p.is_a("IfcSpatialStructureElement") || p.is_a("IfcSpatialElement") || p.is_a("IfcFacility")
}

fn tree(model: &Model) -> Tree<'_> {
    let mut roots = Vec::new();
    let mut children: BTreeMap<EntityId, Vec<&Product>> = BTreeMap::new();
    for p in model.products() {
        match p.parent.filter(|parent| model.product(*parent).is_some()) {
            Some(parent) => children.entry(parent).or_default().push(p),
            None if is_spatial(p) => roots.push(p),
            None => {}
        }
    }
    Tree { roots, children }
}

fn extent(model: &Model) -> Option<([f64; 2], [f64; 2])> {
    let mut out: Option<([f64; 2], [f64; 2])> = None;
    for rect in model
        .products()
        .iter()
        .filter_map(|p| p.shape.footprint.bounding_rect())
    {
        let (lo, hi) = (rect.min(), rect.max());
        out = Some(match out {
            None => ([lo.x, lo.y], [hi.x, hi.y]),
            Some((a, b)) => (
                [a[0].min(lo.x), a[1].min(lo.y)],
                [b[0].max(hi.x), b[1].max(hi.y)],
            ),
        });
    }
    out
}

fn label(p: &Product) -> String {
    let name = p.name.as_deref().or(p.long_name.as_deref()).unwrap_or("");
    format!("{} {} {name:?}", p.id, p.class)
}

fn product_counts(model: &Model) -> BTreeMap<&str, usize> {
    let mut counts = BTreeMap::new();
    for p in model.products() {
        *counts.entry(p.class.as_str()).or_insert(0) += 1;
    }
    counts
}

fn summary_text(model: &Model, seconds: f64) -> String {
    let mut s = String::new();
    let unit = model.length_unit();
    // Writing to a String cannot fail.
    let _ = writeln!(s, "file:         {}", model.path().display());
    let _ = writeln!(
        s,
        "schema:       {:?} ({})",
        model.schema(),
        model.schema_name()
    );
    let _ = writeln!(
        s,
        "length unit:  {} ({} m)",
        unit.name, unit.metres_per_unit
    );
    match model.georef() {
        None => {
            let _ = writeln!(s, "georef:       none");
        }
        Some(g) => {
            if let Some(m) = &g.map_conversion {
                let _ = writeln!(
                    s,
                    "georef:       IfcMapConversion {} to {}: E {:.3} N {:.3} H {:.3} m, rotation {:.6}°, scale {}",
                    m.entity,
                    m.crs_name.as_deref().unwrap_or("unnamed CRS"),
                    m.eastings,
                    m.northings,
                    m.orthogonal_height,
                    m.rotation.to_degrees(),
                    m.scale
                );
            }
            if let Some(r) = &g.site_reference {
                let _ = writeln!(
                    s,
                    "site ref:     {} lat {:?}° lon {:?}° elevation {:?} m",
                    r.site, r.latitude, r.longitude, r.elevation
                );
            }
        }
    }
    let _ = writeln!(
        s,
        "entities:     {} ({} products), opened in {:.3} s",
        model.entity_count(),
        model.products().len(),
        seconds
    );
    if let Some((lo, hi)) = extent(model) {
        let _ = writeln!(
            s,
            "extent:       x {:.2}..{:.2}, y {:.2}..{:.2} m ({:.2} × {:.2} m)",
            lo[0],
            hi[0],
            lo[1],
            hi[1],
            hi[0] - lo[0],
            hi[1] - lo[1]
        );
    }
    let _ = writeln!(s, "\nproducts per class:");
    for (class, n) in product_counts(model) {
        let _ = writeln!(s, "  {n:6}  {class}");
    }
    let _ = writeln!(s, "\nspatial tree:");
    let t = tree(model);
    for root in &t.roots {
        write_node(&mut s, &t, root, 1);
    }
    let _ = writeln!(s, "\nwarnings: {}", model.warnings().len());
    for w in model.warnings() {
        let _ = writeln!(s, "  {w}");
    }
    s
}

fn write_node(s: &mut String, t: &Tree<'_>, node: &Product, depth: usize) {
    let indent = "  ".repeat(depth);
    let _ = writeln!(s, "{indent}{}", label(node));
    let children = t.children.get(&node.id).map_or(&[][..], Vec::as_slice);
    let mut elements: BTreeMap<&str, usize> = BTreeMap::new();
    for child in children {
        if is_spatial(child) {
            write_node(s, t, child, depth + 1);
        } else {
            *elements.entry(child.class.as_str()).or_insert(0) += 1;
        }
    }
    for (class, n) in elements {
        let _ = writeln!(s, "{indent}  {n} × {class}");
    }
}

fn node_json(t: &Tree<'_>, node: &Product) -> Value {
    let children = t.children.get(&node.id).map_or(&[][..], Vec::as_slice);
    let spatial: Vec<Value> = children
        .iter()
        .filter(|c| is_spatial(c))
        .map(|c| node_json(t, c))
        .collect();
    let elements: Vec<u32> = children
        .iter()
        .filter(|c| !is_spatial(c))
        .map(|c| c.id.0)
        .collect();
    json!({"id": node.id.0, "class": node.class, "name": node.name, "long_name": node.long_name,
           "children": spatial, "elements": elements})
}

fn summary_json(model: &Model, seconds: f64) -> Value {
    let t = tree(model);
    let products: Vec<Value> = model
        .products()
        .iter()
        .map(|p| {
            let bbox = p.shape.footprint.bounding_rect().map(|r| [r.min().x, r.min().y, r.max().x, r.max().y]);
            json!({"id": p.id.0, "class": p.class, "global_id": p.global_id, "name": p.name,
                   "predefined_type": p.predefined_type, "object_type": p.object_type,
                   "parent": p.parent.map(|e| e.0), "shape_source": p.shape.source,
                   "xy_bbox": bbox, "z_range": p.shape.z_range, "origin": p.shape.origin,
                   "n_property_sets": p.property_sets.len(), "materials": p.materials,
                   "classifications": p.classifications.iter().map(|c| json!({"system": c.system, "code": c.code, "name": c.name})).collect::<Vec<_>>()})
        })
        .collect();
    json!({
        "file": model.path(),
        "schema": model.schema(),
        "schema_name": model.schema_name(),
        "length_unit": model.length_unit(),
        "georef": model.georef(),
        "seconds": seconds,
        "n_entities": model.entity_count(),
        "extent": extent(model).map(|(lo, hi)| json!({"min": lo, "max": hi})),
        "product_counts": product_counts(model),
        "spatial_tree": t.roots.iter().map(|r| node_json(&t, r)).collect::<Vec<_>>(),
        "products": products,
        "warnings": model.warnings(),
    })
}
