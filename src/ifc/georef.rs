//! Georeferencing: how the project's engineering coordinates map to a map CRS or to the globe.
//!
//! IFC4+ files may carry IfcMapConversion (with IfcProjectedCRS); older ones only IfcSite's
//! RefLatitude/RefLongitude/RefElevation. Both are kept: BCF cameras need engineering
//! coordinates, maps need the converted ones.

use super::EntityId;
use super::error::{IfcError, WarningKind};
use super::model::Builder;
use super::units::unit_in_metres;

/// The model's georeferencing, all lengths in metres.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Georef {
    /// The IfcMapConversion, when the file has one.
    pub map_conversion: Option<MapConversion>,
    /// IfcSite's reference point, when set.
    pub site_reference: Option<SiteReference>,
}

/// IfcMapConversion: engineering (x, y, z) in metres → map (E, N, H) in metres.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MapConversion {
    /// The IfcMapConversion instance.
    pub entity: EntityId,
    /// The target CRS name, e.g. `EPSG:25832`.
    pub crs_name: Option<String>,
    /// The target CRS description.
    pub crs_description: Option<String>,
    /// False easting of the engineering origin, metres.
    pub eastings: f64,
    /// False northing of the engineering origin, metres.
    pub northings: f64,
    /// Height of the engineering origin, metres.
    pub orthogonal_height: f64,
    /// Rotation of the engineering X axis in the map, radians counter-clockwise from east.
    pub rotation: f64,
    /// Scale from engineering metres to map metres (1 when absent).
    pub scale: f64,
}

impl MapConversion {
    /// Map coordinates (metres) of an engineering point (metres).
    pub fn to_map(&self, p: [f64; 3]) -> [f64; 3] {
        let (sin, cos) = self.rotation.sin_cos();
        [
            self.eastings + self.scale * (cos * p[0] - sin * p[1]),
            self.northings + self.scale * (sin * p[0] + cos * p[1]),
            self.orthogonal_height + p[2],
        ]
    }
}

/// IfcSite's RefLatitude / RefLongitude / RefElevation.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SiteReference {
    /// The IfcSite.
    pub site: EntityId,
    /// Decimal degrees, north positive.
    pub latitude: Option<f64>,
    /// Decimal degrees, east positive.
    pub longitude: Option<f64>,
    /// Metres above the datum.
    pub elevation: Option<f64>,
}

/// Reads the georeferencing; `None` when the file has neither form.
pub(crate) fn read_georef(
    b: &mut Builder<'_>,
    metres_per_unit: f64,
) -> Result<Option<Georef>, IfcError> {
    let map_conversion = match b.first_of_type("IfcMapConversion") {
        Some(id) => read_map_conversion(b, id, metres_per_unit)?,
        None => None,
    };
    let site_reference = match b.first_of_type("IfcSite") {
        Some(id) => read_site_reference(b, id, metres_per_unit)?,
        None => None,
    };
    Ok(
        (map_conversion.is_some() || site_reference.is_some()).then_some(Georef {
            map_conversion,
            site_reference,
        }),
    )
}

fn read_map_conversion(
    b: &mut Builder<'_>,
    id: EntityId,
    metres_per_unit: f64,
) -> Result<Option<MapConversion>, IfcError> {
    let conv = b.decode_required(id)?;
    let (mut crs_name, mut crs_description, mut map_unit) = (None, None, None);
    if let Some(crs_id) = conv.ref_at(1) {
        let crs = b.follow_required(&conv, "IfcMapConversion.TargetCRS", crs_id)?;
        crs_name = crs.text(0).map(str::to_string);
        crs_description = crs.text(1).map(str::to_string);
        if let Some(unit) = crs.ref_at(6) {
            map_unit = unit_in_metres(b, unit, 0)?.map(|u| u.metres_per_unit);
        }
    }
    // Without a MapUnit the offsets are in project units (IFC4 MapConversion semantics).
    let offsets_unit = map_unit.unwrap_or(metres_per_unit);
    let num = |i: usize| conv.get(i).as_f64();
    let (Some(e), Some(n), Some(h)) = (num(2), num(3), num(4)) else {
        b.warn(
            Some(id),
            WarningKind::Units,
            "IfcMapConversion lacks Eastings/Northings/OrthogonalHeight; ignored".into(),
        );
        return Ok(None);
    };
    let abscissa = num(5).unwrap_or(1.0);
    let ordinate = num(6).unwrap_or(0.0);
    let mut scale = num(7).unwrap_or(1.0);
    // IFC4 exporters often fold the unit change into Scale (0.001 for a mm model on a metre map);
    // we already work in metres, so such a Scale is the unit change and not a true map scale.
    let unit_ratio = metres_per_unit / offsets_unit;
    if (scale - unit_ratio).abs() < 1e-9 && (unit_ratio - 1.0).abs() > 1e-9 {
        scale = 1.0;
    }
    Ok(Some(MapConversion {
        entity: id,
        crs_name,
        crs_description,
        eastings: e * offsets_unit,
        northings: n * offsets_unit,
        orthogonal_height: h * offsets_unit,
        rotation: ordinate.atan2(abscissa),
        scale,
    }))
}

fn read_site_reference(
    b: &mut Builder<'_>,
    id: EntityId,
    metres_per_unit: f64,
) -> Result<Option<SiteReference>, IfcError> {
    let site = b.decode_required(id)?;
    let at = |b: &Builder<'_>, name: &str| b.attr_index(&site.class, name);
    let (Some(lat_i), Some(lon_i), Some(elev_i)) = (
        at(b, "RefLatitude"),
        at(b, "RefLongitude"),
        at(b, "RefElevation"),
    ) else {
        return Ok(None);
    };
    let latitude = compound_angle(site.get(lat_i));
    let longitude = compound_angle(site.get(lon_i));
    let elevation = site.get(elev_i).as_f64().map(|e| e * metres_per_unit);
    if latitude.is_none() && longitude.is_none() {
        return Ok(None);
    }
    Ok(Some(SiteReference {
        site: id,
        latitude,
        longitude,
        elevation,
    }))
}

/// IfcCompoundPlaneAngleMeasure `(deg, min, sec[, millionths])` → decimal degrees.
///
/// All components carry the same sign by definition of the type.
fn compound_angle(attr: &super::entity::Attribute) -> Option<f64> {
    let parts = attr.as_list()?;
    let weights = [1.0, 1.0 / 60.0, 1.0 / 3600.0, 1.0 / 3.6e9];
    let mut degrees = 0.0;
    for (part, weight) in parts.iter().zip(weights) {
        degrees += part.as_f64()? * weight;
    }
    (degrees.is_finite() && parts.len() >= 3).then_some(degrees)
}

#[cfg(test)]
mod tests {
    use super::super::entity::Attribute;
    use super::*;

    #[test]
    fn compound_angles_sum_their_parts() {
        let attr = Attribute::List([49, 6, 0, 0].map(Attribute::Integer).to_vec());
        let deg = compound_angle(&attr).expect("valid angle");
        assert!((deg - 49.1).abs() < 1e-12);
        let negative = Attribute::List([-8, -30, -36].map(Attribute::Integer).to_vec());
        assert!((compound_angle(&negative).expect("valid") + 8.51).abs() < 1e-12);
    }

    #[test]
    fn map_conversion_rotates_then_offsets() {
        let conv = MapConversion {
            entity: EntityId(1),
            crs_name: None,
            crs_description: None,
            eastings: 1000.0,
            northings: 2000.0,
            orthogonal_height: 10.0,
            rotation: std::f64::consts::FRAC_PI_2,
            scale: 1.0,
        };
        let [e, n, h] = conv.to_map([1.0, 0.0, 2.0]);
        assert!((e - 1000.0).abs() < 1e-9 && (n - 2001.0).abs() < 1e-9 && (h - 12.0).abs() < 1e-9);
    }
}
