//! Inverse relationship indexes, built in one pass over the IfcRel* instances.
//!
//! IFC stores relationships as separate objects pointing at both ends; questions go the other
//! way ("which psets does this wall have?"). [`Relations`] answers them by id. The decoding of
//! what the relationships point at (property values, classification codes, material names)
//! lives here too, so `footprint.rs` only assembles.

use std::collections::BTreeMap;

use rustc_hash::FxHashMap;

use super::EntityId;
use super::entity::{Attribute, Entity};
use super::error::{IfcError, WarningKind};
use super::model::Builder;
use super::product::{Classification, PropertyValue};

/// Inverse indexes over the model's relationships. Lists keep file order.
#[derive(Debug, Default)]
pub struct Relations {
    property_sets: FxHashMap<EntityId, Vec<EntityId>>,
    type_object: FxHashMap<EntityId, EntityId>,
    parent: FxHashMap<EntityId, EntityId>,
    children: FxHashMap<EntityId, Vec<EntityId>>,
    classifications: FxHashMap<EntityId, Vec<EntityId>>,
    materials: FxHashMap<EntityId, Vec<EntityId>>,
}

const NONE: &[EntityId] = &[];

impl Relations {
    /// Property and quantity set definitions attached directly (IfcRelDefinesByProperties).
    pub fn property_sets_of(&self, id: EntityId) -> &[EntityId] {
        self.property_sets.get(&id).map_or(NONE, Vec::as_slice)
    }

    /// The type object (IfcRelDefinesByType).
    pub fn type_of(&self, id: EntityId) -> Option<EntityId> {
        self.type_object.get(&id).copied()
    }

    /// The spatial element containing it, or the whole it is aggregated into.
    pub fn parent_of(&self, id: EntityId) -> Option<EntityId> {
        self.parent.get(&id).copied()
    }

    /// What it contains or aggregates.
    pub fn children_of(&self, id: EntityId) -> &[EntityId] {
        self.children.get(&id).map_or(NONE, Vec::as_slice)
    }

    /// Classification references or classifications (IfcRelAssociatesClassification).
    pub fn classifications_of(&self, id: EntityId) -> &[EntityId] {
        self.classifications.get(&id).map_or(NONE, Vec::as_slice)
    }

    /// Material selects (IfcRelAssociatesMaterial).
    pub fn materials_of(&self, id: EntityId) -> &[EntityId] {
        self.materials.get(&id).map_or(NONE, Vec::as_slice)
    }

    /// Builds every index. Relationships are read by their IfcRoot layout, which is the same in
    /// all supported schemas: attribute 4 and 5 are the two ends.
    pub(crate) fn build(b: &mut Builder<'_>) -> Result<Relations, IfcError> {
        let mut r = Relations::default();
        // Aggregation first: a part's parent is its whole, even if the whole is also contained.
        for rel in decode_all(b, "IfcRelAggregates")? {
            let Some(whole) = rel.ref_at(4) else { continue };
            for part in rel.refs_at(5) {
                r.parent.entry(part).or_insert(whole);
                r.children.entry(whole).or_default().push(part);
            }
        }
        for rel in decode_all(b, "IfcRelContainedInSpatialStructure")? {
            let Some(structure) = rel.ref_at(5) else {
                continue;
            };
            for element in rel.refs_at(4) {
                r.parent.entry(element).or_insert(structure);
                r.children.entry(structure).or_default().push(element);
            }
        }
        for rel in decode_all(b, "IfcRelDefinesByProperties")? {
            let sets = rel.refs_at(5);
            for object in rel.refs_at(4) {
                r.property_sets.entry(object).or_default().extend(&sets);
            }
        }
        for rel in decode_all(b, "IfcRelDefinesByType")? {
            let Some(type_object) = rel.ref_at(5) else {
                continue;
            };
            for object in rel.refs_at(4) {
                r.type_object.insert(object, type_object);
            }
        }
        for rel in decode_all(b, "IfcRelAssociatesClassification")? {
            let Some(reference) = rel.ref_at(5) else {
                continue;
            };
            for object in rel.refs_at(4) {
                r.classifications.entry(object).or_default().push(reference);
            }
        }
        for rel in decode_all(b, "IfcRelAssociatesMaterial")? {
            let Some(material) = rel.ref_at(5) else {
                continue;
            };
            for object in rel.refs_at(4) {
                r.materials.entry(object).or_default().push(material);
            }
        }
        Ok(r)
    }
}

fn decode_all(b: &Builder<'_>, class: &str) -> Result<Vec<Entity>, IfcError> {
    b.ids_of_type(class)
        .into_iter()
        .map(|id| b.decode_required(id))
        .collect()
}

/// Decoded property sets, cached by id because type objects share theirs with every occurrence.
pub(crate) type PsetCache = FxHashMap<EntityId, Option<(String, BTreeMap<String, PropertyValue>)>>;

/// The property and quantity sets of `object`: its type object's first, then its own (which win).
pub(crate) fn property_sets(
    b: &mut Builder<'_>,
    relations: &Relations,
    cache: &mut PsetCache,
    object: EntityId,
    metres_per_unit: f64,
) -> BTreeMap<String, BTreeMap<String, PropertyValue>> {
    let mut sets = Vec::new();
    if let Some(type_id) = relations.type_of(object)
        && let Some(type_object) = b.decode_optional(type_id)
        && let Some(i) = b.attr_index(&type_object.class, "HasPropertySets")
    {
        sets.extend(type_object.refs_at(i));
    }
    sets.extend_from_slice(relations.property_sets_of(object));
    let mut out = BTreeMap::new();
    for set in sets {
        let decoded = cache
            .entry(set)
            .or_insert_with(|| decode_set(b, set, metres_per_unit));
        if let Some((name, props)) = decoded {
            out.entry(name.clone())
                .or_insert_with(BTreeMap::new)
                .extend(props.clone());
        }
    }
    out
}

fn decode_set(
    b: &mut Builder<'_>,
    id: EntityId,
    scale: f64,
) -> Option<(String, BTreeMap<String, PropertyValue>)> {
    let set = b.decode_optional(id)?;
    let name = set.text(2).unwrap_or("").to_string();
    let members = if b.is_subtype(&set.class, "IfcPropertySet") {
        set.refs_at(4)
    } else if b.is_subtype(&set.class, "IfcElementQuantity") {
        set.refs_at(5)
    } else {
        // Predefined property sets (IfcDoorLiningProperties, …) have no name/value list.
        return None;
    };
    let mut props = BTreeMap::new();
    for member in members {
        let Some(prop) = b.decode_optional(member) else {
            continue;
        };
        let Some(prop_name) = prop.text(0) else {
            continue;
        };
        if let Some(value) = property_value(b, &prop, scale) {
            props.insert(prop_name.to_string(), value);
        }
    }
    Some((name, props))
}

/// One property's value, lengths, areas and volumes converted to metres.
fn property_value(b: &Builder<'_>, prop: &Entity, scale: f64) -> Option<PropertyValue> {
    let class = prop.class.as_str();
    if b.is_subtype(class, "IfcPropertySingleValue") {
        return value(prop.get(2), scale);
    }
    if b.is_subtype(class, "IfcPropertyEnumeratedValue")
        || b.is_subtype(class, "IfcPropertyListValue")
    {
        let items = prop.get(2).as_list()?;
        return Some(PropertyValue::List(
            items.iter().filter_map(|v| value(v, scale)).collect(),
        ));
    }
    if b.is_subtype(class, "IfcPropertyBoundedValue") {
        let bounds = [prop.get(2), prop.get(3)];
        return Some(PropertyValue::List(
            bounds.iter().filter_map(|v| value(v, scale)).collect(),
        ));
    }
    if b.is_subtype(class, "IfcPhysicalSimpleQuantity") {
        let raw = prop.get(3).as_f64()?;
        let power = if b.is_subtype(class, "IfcQuantityLength") {
            1
        } else if b.is_subtype(class, "IfcQuantityArea") {
            2
        } else if b.is_subtype(class, "IfcQuantityVolume") {
            3
        } else {
            0
        };
        return Some(PropertyValue::Real(raw * scale.powi(power)));
    }
    None
}

/// An IfcValue: the typed value's name decides the unit conversion.
fn value(attr: &Attribute, scale: f64) -> Option<PropertyValue> {
    match attr {
        Attribute::Typed(name, inner) => {
            let power = if name.contains("LENGTHMEASURE") {
                1
            } else if name.contains("AREAMEASURE") {
                2
            } else if name.contains("VOLUMEMEASURE") {
                3
            } else {
                0
            };
            match inner.as_ref() {
                Attribute::Real(x) => Some(PropertyValue::Real(x * scale.powi(power))),
                Attribute::Integer(i) if power > 0 => {
                    Some(PropertyValue::Real(*i as f64 * scale.powi(power)))
                }
                Attribute::Integer(i) => Some(PropertyValue::Integer(*i)),
                Attribute::Enum(e) if e == "T" || e == "TRUE" => Some(PropertyValue::Bool(true)),
                Attribute::Enum(e) if e == "F" || e == "FALSE" => Some(PropertyValue::Bool(false)),
                Attribute::Enum(e) if e == "U" || e == "UNKNOWN" => None,
                other => value(other, scale),
            }
        }
        Attribute::Text(s) => Some(PropertyValue::Text(s.clone())),
        Attribute::Enum(e) => Some(PropertyValue::Text(e.clone())),
        Attribute::Real(x) => Some(PropertyValue::Real(*x)),
        Attribute::Integer(i) => Some(PropertyValue::Integer(*i)),
        Attribute::List(items) => Some(PropertyValue::List(
            items.iter().filter_map(|v| value(v, scale)).collect(),
        )),
        _ => None,
    }
}

/// The classification references of `object` (or of its type object when it has none),
/// walking up nested references to the system name.
pub(crate) fn classifications(
    b: &mut Builder<'_>,
    relations: &Relations,
    object: EntityId,
) -> Vec<Classification> {
    let mut references = relations.classifications_of(object);
    if references.is_empty()
        && let Some(type_id) = relations.type_of(object)
    {
        references = relations.classifications_of(type_id);
    }
    let mut out = Vec::new();
    for &reference in references {
        let Some(entity) = b.decode_optional(reference) else {
            continue;
        };
        if b.is_subtype(&entity.class, "IfcClassification") {
            // Associating a whole system says "classified by", without a code.
            continue;
        }
        let code = entity.text(1).map(str::to_string);
        let name = entity.text(2).map(str::to_string);
        let mut system = None;
        let mut source = entity.ref_at(3);
        for _ in 0..16 {
            let Some(next) = source.and_then(|id| b.decode_optional(id)) else {
                break;
            };
            if b.is_subtype(&next.class, "IfcClassification") {
                system = next.text(3).map(str::to_string);
                break;
            }
            source = next.ref_at(3);
        }
        match code.or_else(|| name.clone()) {
            Some(code) => out.push(Classification { system, code, name }),
            None => b.warn(
                Some(reference),
                WarningKind::BadAttribute,
                "classification reference without code or name; ignored".into(),
            ),
        }
    }
    out
}

/// The material names of `object` (or of its type object when it has none), flattened.
pub(crate) fn materials(
    b: &mut Builder<'_>,
    relations: &Relations,
    object: EntityId,
) -> Vec<String> {
    let mut selects = relations.materials_of(object).to_vec();
    if selects.is_empty()
        && let Some(type_id) = relations.type_of(object)
    {
        selects = relations.materials_of(type_id).to_vec();
    }
    let mut names = Vec::new();
    for select in selects {
        collect_material_names(b, select, &mut names, 0);
    }
    names.dedup();
    names
}

fn collect_material_names(b: &Builder<'_>, id: EntityId, names: &mut Vec<String>, depth: u32) {
    if depth > 8 {
        return;
    }
    let Some(m) = b.decode_optional(id) else {
        return;
    };
    let class = m.class.as_str();
    let children: Vec<EntityId> = match class {
        "IfcMaterial" => {
            if let Some(name) = m.text(0) {
                names.push(name.to_string());
            }
            Vec::new()
        }
        "IfcMaterialLayerSetUsage"
        | "IfcMaterialProfileSetUsage"
        | "IfcMaterialLayerSet"
        | "IfcMaterialList"
        | "IfcMaterialLayer"
        | "IfcMaterialLayerWithOffsets" => m.refs_at(0),
        "IfcMaterialConstituentSet"
        | "IfcMaterialProfileSet"
        | "IfcMaterialConstituent"
        | "IfcMaterialProfile" => m.refs_at(2),
        _ => Vec::new(),
    };
    for child in children {
        collect_material_names(b, child, names, depth + 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn length_area_and_volume_measures_are_converted_to_metres() {
        let typed =
            |name: &str, x: f64| Attribute::Typed(name.into(), Box::new(Attribute::Real(x)));
        assert_eq!(
            value(&typed("IFCLENGTHMEASURE", 2500.0), 0.001),
            Some(PropertyValue::Real(2.5))
        );
        let PropertyValue::Real(area) = value(&typed("IFCAREAMEASURE", 1e6), 0.001).expect("area")
        else {
            panic!("area is not real");
        };
        assert!((area - 1.0).abs() < 1e-12);
        assert_eq!(
            value(&typed("IFCLABEL", 3.0), 0.001),
            Some(PropertyValue::Real(3.0))
        );
        let unknown = Attribute::Typed(
            "IFCLOGICAL".into(),
            Box::new(Attribute::Enum("UNKNOWN".into())),
        );
        assert_eq!(value(&unknown, 1.0), None);
    }
}
