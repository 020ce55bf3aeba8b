//! The length unit a file actually uses: IfcProject → UnitsInContext → IfcUnitAssignment.
//!
//! Files often *define* more units than they assign (Tekla and Bentley define a FOOT unit they
//! never use), so only the units listed by the project's unit assignment count.

use super::EntityId;
use super::error::{IfcError, WarningKind};
use super::model::Builder;

/// A length unit: its name and how many metres one unit is.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LengthUnit {
    /// Lowercase name, e.g. `millimetre`, `metre`, `foot`, `inch`.
    pub name: String,
    /// Metres per unit: 0.001 for millimetres, 0.3048 for feet.
    pub metres_per_unit: f64,
}

impl LengthUnit {
    /// The SI metre, the default when a file assigns no length unit.
    pub fn metre() -> LengthUnit {
        LengthUnit {
            name: "metre".into(),
            metres_per_unit: 1.0,
        }
    }
}

/// Resolves the assigned length unit; falls back to metres with a warning when the file has none.
///
/// # Errors
/// [`IfcError::DanglingReference`] when the project's unit assignment points at nothing.
pub(crate) fn assigned_length_unit(b: &mut Builder<'_>) -> Result<LengthUnit, IfcError> {
    let Some(project) = b.first_of_type("IfcProject") else {
        b.warn(
            None,
            WarningKind::Units,
            "no IfcProject; assuming lengths in metres".into(),
        );
        return Ok(LengthUnit::metre());
    };
    let project = b.decode_required(project)?;
    let index = b.attr_index(&project.class, "UnitsInContext").unwrap_or(8);
    let Some(assignment) = project.ref_at(index) else {
        b.warn(
            Some(project.id),
            WarningKind::Units,
            "IfcProject has no UnitsInContext; assuming metres".into(),
        );
        return Ok(LengthUnit::metre());
    };
    let assignment = b.follow_required(&project, "IfcProject.UnitsInContext", assignment)?;
    for unit_id in assignment.refs_at(0) {
        let unit = b.follow_required(&assignment, "IfcUnitAssignment.Units", unit_id)?;
        if unit.get(1).as_enum() == Some("LENGTHUNIT")
            && let Some(found) = unit_in_metres(b, unit_id, 0)?
        {
            return Ok(found);
        }
    }
    b.warn(
        Some(assignment.id),
        WarningKind::Units,
        "the unit assignment holds no length unit; assuming metres".into(),
    );
    Ok(LengthUnit::metre())
}

/// The length in metres of one `unit` (IfcSIUnit, IfcConversionBasedUnit, possibly with offset).
///
/// `depth` bounds conversion chains so a reference cycle cannot loop.
pub(crate) fn unit_in_metres(
    b: &mut Builder<'_>,
    unit: EntityId,
    depth: u32,
) -> Result<Option<LengthUnit>, IfcError> {
    if depth > 8 {
        b.warn(
            Some(unit),
            WarningKind::Units,
            "unit conversion chain deeper than 8; ignored".into(),
        );
        return Ok(None);
    }
    let entity = b.decode_required(unit)?;
    if entity.class.eq_ignore_ascii_case("IfcSIUnit") {
        let prefix = entity.get(2).as_enum().unwrap_or("");
        let name = entity.get(3).as_enum().unwrap_or("");
        if name != "METRE" {
            return Ok(None);
        }
        let Some(factor) = si_prefix(prefix) else {
            b.warn(
                Some(unit),
                WarningKind::Units,
                format!("unknown SI prefix .{prefix}.; unit ignored"),
            );
            return Ok(None);
        };
        let name = format!("{}metre", prefix.to_ascii_lowercase());
        return Ok(Some(LengthUnit {
            name,
            metres_per_unit: factor,
        }));
    }
    if b.is_subtype(&entity.class, "IfcConversionBasedUnit") {
        let name = entity.text(2).unwrap_or("unnamed").to_ascii_lowercase();
        let Some(measure_id) = entity.ref_at(3) else {
            return Ok(None);
        };
        let measure = b.follow_required(
            &entity,
            "IfcConversionBasedUnit.ConversionFactor",
            measure_id,
        )?;
        let value = measure.get(0).as_f64();
        let base = match measure.ref_at(1) {
            Some(base) => unit_in_metres(b, base, depth + 1)?,
            None => None,
        };
        return Ok(match (value, base) {
            (Some(v), Some(base)) if v.is_finite() && v > 0.0 => Some(LengthUnit {
                name,
                metres_per_unit: v * base.metres_per_unit,
            }),
            _ => {
                b.warn(
                    Some(unit),
                    WarningKind::Units,
                    format!("conversion factor of unit {name:?} is unusable; unit ignored"),
                );
                None
            }
        });
    }
    Ok(None)
}

fn si_prefix(prefix: &str) -> Option<f64> {
    Some(match prefix {
        "" => 1.0,
        "EXA" => 1e18,
        "PETA" => 1e15,
        "TERA" => 1e12,
        "GIGA" => 1e9,
        "MEGA" => 1e6,
        "KILO" => 1e3,
        "HECTO" => 1e2,
        "DECA" => 1e1,
        "DECI" => 1e-1,
        "CENTI" => 1e-2,
        "MILLI" => 1e-3,
        "MICRO" => 1e-6,
        "NANO" => 1e-9,
        "PICO" => 1e-12,
        "FEMTO" => 1e-15,
        "ATTO" => 1e-18,
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn si_prefixes_scale_the_metre() {
        assert_eq!(si_prefix("MILLI"), Some(1e-3));
        assert_eq!(si_prefix(""), Some(1.0));
        assert_eq!(si_prefix("BOGUS"), None);
    }
}
