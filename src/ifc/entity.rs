//! Decoded STEP instances: [`Entity`] and its [`Attribute`] values, in our own types.
//!
//! An entity is decoded on demand from its byte span; nothing here names the parser crate.
//! Attribute access by name goes through the schema's attribute order (see
//! [`crate::ifc::Model::attribute_index`]).

use super::EntityId;

/// One attribute value of a STEP instance, as written (no unit conversion).
#[derive(Clone, Debug, PartialEq)]
pub enum Attribute {
    /// `$`: not set.
    Null,
    /// `*`: derived, redeclared by a subtype.
    Derived,
    /// `#N`.
    Ref(EntityId),
    /// `'text'`, with `''` and the `\X\`, `\X2\`, `\X4\`, `\S\` escapes decoded.
    Text(String),
    /// An integer literal.
    Integer(i64),
    /// A real literal. Infinite when the literal overflowed `f64`.
    Real(f64),
    /// `.ENUM.` without the dots, e.g. `LENGTHUNIT`, `T`.
    Enum(String),
    /// A binary literal, its hex digits undecoded.
    Binary(String),
    /// `(a, b, …)`.
    List(Vec<Attribute>),
    /// A typed value such as `IFCLABEL('x')`: the upper-case type name and its value.
    Typed(String, Box<Attribute>),
}

impl Attribute {
    /// The reference, if this is one.
    pub fn as_ref_id(&self) -> Option<EntityId> {
        match self {
            Attribute::Ref(id) => Some(*id),
            _ => None,
        }
    }

    /// The text, seeing through a typed value.
    pub fn as_text(&self) -> Option<&str> {
        match self {
            Attribute::Text(s) => Some(s),
            Attribute::Typed(_, v) => v.as_text(),
            _ => None,
        }
    }

    /// A number (real or integer), seeing through a typed value.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Attribute::Real(x) => Some(*x),
            Attribute::Integer(i) => Some(*i as f64),
            Attribute::Typed(_, v) => v.as_f64(),
            _ => None,
        }
    }

    /// An integer, seeing through a typed value.
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            Attribute::Integer(i) => Some(*i),
            Attribute::Typed(_, v) => v.as_i64(),
            _ => None,
        }
    }

    /// The enum text without dots, seeing through a typed value.
    pub fn as_enum(&self) -> Option<&str> {
        match self {
            Attribute::Enum(s) => Some(s),
            Attribute::Typed(_, v) => v.as_enum(),
            _ => None,
        }
    }

    /// The list items; a non-list is not a list.
    pub fn as_list(&self) -> Option<&[Attribute]> {
        match self {
            Attribute::List(items) => Some(items),
            Attribute::Typed(_, v) => v.as_list(),
            _ => None,
        }
    }

    /// Every reference in this value, depth first (a list of refs, a nested list, a single ref).
    pub fn refs(&self) -> Vec<EntityId> {
        let mut out = Vec::new();
        self.collect_refs(&mut out);
        out
    }

    fn collect_refs(&self, out: &mut Vec<EntityId>) {
        match self {
            Attribute::Ref(id) => out.push(*id),
            Attribute::List(items) => items.iter().for_each(|item| item.collect_refs(out)),
            Attribute::Typed(_, v) => v.collect_refs(out),
            _ => {}
        }
    }
}

/// A decoded STEP instance `#id = CLASS(attributes…)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Entity {
    /// The instance name.
    pub id: EntityId,
    /// The class as the schema spells it (`IfcWall`), or the file's keyword if the schema does not know it.
    pub class: String,
    /// The attributes in schema order.
    pub attributes: Vec<Attribute>,
}

impl Entity {
    /// Attribute `index`, `Null` when the file wrote fewer.
    pub fn get(&self, index: usize) -> &Attribute {
        self.attributes.get(index).unwrap_or(&Attribute::Null)
    }

    /// Text attribute `index` (`None` for `$` or another kind).
    pub fn text(&self, index: usize) -> Option<&str> {
        self.get(index).as_text()
    }

    /// Reference attribute `index`.
    pub fn ref_at(&self, index: usize) -> Option<EntityId> {
        self.get(index).as_ref_id()
    }

    /// All references held by attribute `index` (one, a list, nested lists).
    pub fn refs_at(&self, index: usize) -> Vec<EntityId> {
        self.get(index).refs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refs_are_found_in_nested_lists_and_typed_values() {
        let attr = Attribute::List(vec![
            Attribute::Ref(EntityId(3)),
            Attribute::List(vec![Attribute::Ref(EntityId(5)), Attribute::Null]),
            Attribute::Typed("X".into(), Box::new(Attribute::Ref(EntityId(7)))),
        ]);
        assert_eq!(attr.refs(), vec![EntityId(3), EntityId(5), EntityId(7)]);
    }

    #[test]
    fn accessors_see_through_typed_values_and_refuse_other_kinds() {
        let typed = Attribute::Typed("IFCLENGTHMEASURE".into(), Box::new(Attribute::Real(2.5)));
        assert_eq!(typed.as_f64(), Some(2.5));
        assert_eq!(typed.as_text(), None);
        let entity = Entity {
            id: EntityId(1),
            class: "IfcWall".into(),
            attributes: vec![Attribute::Text("g".into())],
        };
        assert_eq!(entity.text(0), Some("g"));
        assert_eq!(entity.get(9), &Attribute::Null);
    }
}
