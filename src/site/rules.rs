//! The rules file: which role each product plays, and the grid's parameters.
//!
//! A rules file (`rules/default.toml` is built in; `--rules FILE` replaces it) holds `[grid]`,
//! `[weights]`, `[values]` and `[surfaces]` tables and an ordered list of `[[rule]]`s. The first
//! rule whose matchers *all* hold decides the product's [`Role`]; within one matcher a list
//! means "any of". Every decision is kept as a [`Decision`] that names the rule and the matcher
//! values that fired, so a coordinator can check what the tool understood. `docs/rules.md`
//! documents every key.
//!
//! Invariants: a [`Rules`] value is fully validated (regexes compiled, numbers in range, roles
//! and surface classes known); matching is deterministic and never fails.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use regex::{Regex, RegexBuilder};
use serde::Deserialize;
use toml::Spanned;

use super::error::{SiteError, line_of};
use crate::ifc::{Product, PropertyValue};

/// The rules built into the binary, `rules/default.toml`.
pub const DEFAULT_RULES: &str = include_str!("../../rules/default.toml");

/// What a product means for the site grid.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Deserialize, serde::Serialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// Elevation source for the slope layer.
    Terrain,
    /// Blocks the cells its footprint covers (at least the configured share of a cell).
    Obstacle,
    /// A line obstacle: blocks every cell its outline crosses, except at gates.
    Fence,
    /// An opening in a fence and the place machines enter the site; a logistic point.
    Gate,
    /// A ground surface (road, gravel, mats, soft ground) that sets the roughness layer.
    Surface,
    /// A danger object: adds the g3 penalty around its position.
    Danger,
    /// A loading zone; a logistic point.
    Loading,
    /// An unloading zone; a logistic point.
    Unloading,
    /// A material store; a logistic point.
    Store,
    /// A crane: a danger object whose position is also a logistic point.
    Crane,
    /// A parking or staging area for machines; a logistic point.
    Parking,
    /// Not relevant for the ground grid.
    Ignore,
}

impl Role {
    /// Whether products of this role are logistic points that fleet files can name.
    pub fn is_logistic(self) -> bool {
        matches!(
            self,
            Role::Gate
                | Role::Loading
                | Role::Unloading
                | Role::Store
                | Role::Crane
                | Role::Parking
        )
    }

    /// The role as written in rules files.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Terrain => "terrain",
            Role::Obstacle => "obstacle",
            Role::Fence => "fence",
            Role::Gate => "gate",
            Role::Surface => "surface",
            Role::Danger => "danger",
            Role::Loading => "loading",
            Role::Unloading => "unloading",
            Role::Store => "store",
            Role::Crane => "crane",
            Role::Parking => "parking",
            Role::Ignore => "ignore",
        }
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Ground quality, the three grades of the roughness layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Ground {
    /// Paved or otherwise prepared: the lowest roughness value.
    Good,
    /// Ordinary ground.
    Normal,
    /// Soft, muddy or broken ground: the highest roughness value.
    Bad,
}

/// The `[grid]` table: how products are rasterised.
#[derive(Clone, Debug, PartialEq)]
pub struct GridConfig {
    /// Cell edge length in metres (`--cell-size` overrides it).
    pub cell_size: f64,
    /// Margin in metres around the mapped products when no IfcSite footprint gives the extent.
    pub margin: f64,
    /// Share of a cell an obstacle footprint must cover to block it, in (0, 1].
    pub obstacle_cover: f64,
    /// Share of a cell the IfcSite footprint must cover for the cell to be inside the site.
    pub site_cover: f64,
    /// Share of a cell a surface or zone must cover to claim it.
    pub zone_cover: f64,
    /// Gradient in percent above which the slope layer takes its high value.
    pub steep_slope: f64,
    /// Gradient in percent above which a cell is impassable.
    pub max_slope: f64,
    /// When the model has terrain, cells the terrain does not cover are unknown (blocked).
    pub require_terrain: bool,
    /// The surface class of ground no surface product covers.
    pub ground: String,
    /// Step costs for the planner are `round(cost × cost_scale)`.
    pub cost_scale: u32,
    /// How far (cells) an access cell may be from its logistic point's centroid.
    pub max_access_distance: usize,
    /// Heights of the z matchers are measured from the ground below the product; this is the
    /// ground when no terrain covers it, relative to the site's reference elevation.
    pub clearance_reference: f64,
}

/// The `[weights]` table: W_L of each layer in the step cost.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Weights {
    /// Weight of the roughness layer.
    pub roughness: f64,
    /// Weight of the slope layer.
    pub slope: f64,
    /// Weight of the safety layer.
    pub safety: f64,
    /// Weight of the danger penalty g3.
    pub danger: f64,
}

/// The `[values]` table: the value each layer takes per grade (the paper's weight table).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LayerValues {
    /// Roughness for good, normal and bad ground.
    pub roughness: [f64; 3],
    /// Slope for gentle and steep cells.
    pub slope: [f64; 2],
    /// Safety for safe and unsafe cells.
    pub safety: [f64; 2],
}

/// A validated rules file.
#[derive(Clone, Debug)]
pub struct Rules {
    /// Where the rules came from (`<built-in>/rules/default.toml` for the defaults).
    pub source: PathBuf,
    /// Rasterisation parameters.
    pub grid: GridConfig,
    /// Layer weights.
    pub weights: Weights,
    /// Layer values per grade.
    pub values: LayerValues,
    /// Surface class name (lowercase) → ground grade.
    pub surfaces: BTreeMap<String, Ground>,
    /// The ordered rules.
    pub rules: Vec<Rule>,
}

/// One `[[rule]]`: matchers, a role and the role's parameters.
#[derive(Clone, Debug)]
pub struct Rule {
    /// The rule's `id`, unique in the file.
    pub id: String,
    /// Line of the rule's `[[rule]]` header.
    pub line: usize,
    /// The role it assigns.
    pub role: Role,
    /// All must hold.
    matchers: Vec<Matcher>,
    /// Parameters of the role.
    pub params: RuleParams,
}

/// Parameters a rule gives its role.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RuleParams {
    /// Surface class (a key of `[surfaces]`), for `surface` rules and zones that pave.
    pub surface: Option<String>,
    /// Danger intensity C_o when no property gives it.
    pub intensity: Option<f64>,
    /// Properties (`Pset.Property`, `*` for any pset) to read C_o from, first found wins.
    pub intensity_from: Vec<String>,
    /// Multiplies a property-read intensity (e.g. 0.001 to turn volts into kV).
    pub intensity_factor: f64,
    /// Danger radius in metres when no property gives it.
    pub radius: Option<f64>,
    /// Properties to read the radius from (lengths in metres), e.g. `*.JibRadius`.
    pub radius_from: Vec<String>,
    /// Cells within this many metres of the object are unsafe (safety layer high value).
    pub safety_radius: f64,
    /// The cells the footprint covers are unsafe.
    pub is_unsafe: bool,
    /// The footprint also blocks, like an obstacle (for danger and logistic roles).
    pub blocks: bool,
    /// The footprint makes its cells passable whatever lies below (bridges, ramps).
    pub clears: bool,
    /// Obstacle rules only: a temporary site facility (container, hut, stockpile) that can be
    /// moved, so the advisor may suggest opening its cells.
    pub movable: bool,
}

/// What a product may be matched on, besides itself: the context of the whole model.
#[derive(Clone, Copy, Debug)]
pub struct MatchContext<'a> {
    /// Classes of the product's spatial ancestors (parent first).
    pub ancestors: &'a [&'a str],
    /// Elevation of the ground below the product, for z matchers.
    pub ground: f64,
}

/// The outcome of matching one product.
#[derive(Clone, Debug, PartialEq)]
pub struct Decision {
    /// The index of the matched rule in [`Rules::rules`], `None` when unmapped.
    pub rule: Option<usize>,
    /// Which matcher fired on which value, `; `-separated, or why nothing matched.
    pub why: String,
}

#[derive(Clone, Debug)]
enum Attr {
    Name,
    LongName,
    Description,
    ObjectType,
}

#[derive(Clone, Debug)]
enum PropertyTest {
    Exists,
    Equals(toml::Value),
    Regex(Regex),
    Range(Option<f64>, Option<f64>),
}

#[derive(Clone, Debug)]
enum Matcher {
    Class(Vec<String>),
    NotClass(Vec<String>),
    Within(Vec<String>),
    PredefinedType(Vec<String>),
    Attr(Attr, Regex),
    Text(Regex),
    Pset(Vec<String>),
    Property(String, PropertyTest),
    ClassificationPrefix(Vec<String>),
    ClassificationRegex(Regex),
    UndersideAbove(f64),
    TopBelow(f64),
    HasTriangles(bool),
}

impl Rules {
    /// The built-in default rules.
    pub fn builtin() -> Rules {
        // The defaults are checked by a unit test, so a failure here is a build defect.
        Rules::parse(DEFAULT_RULES, Path::new("<built-in>/rules/default.toml"))
            .expect("the built-in rules/default.toml is valid (tested)")
    }

    /// Reads and validates a rules file.
    ///
    /// # Errors
    /// [`SiteError::Read`] when the file cannot be read, [`SiteError::Rules`] with the line of the
    /// problem otherwise.
    pub fn load(path: &Path) -> Result<Rules, SiteError> {
        let text = std::fs::read_to_string(path).map_err(|source| SiteError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Rules::parse(&text, path)
    }

    /// Validates rules given as TOML text; `path` names them in errors.
    ///
    /// # Errors
    /// [`SiteError::Rules`] naming the line: TOML syntax, unknown key, unknown role or surface
    /// class, bad regex, negative or out-of-range number, duplicate rule id.
    pub fn parse(text: &str, path: &Path) -> Result<Rules, SiteError> {
        let err = |offset: usize, message: String| SiteError::Rules {
            path: path.to_path_buf(),
            line: line_of(text, offset),
            message,
        };
        let raw: RawFile = toml::from_str(text).map_err(|e| {
            let offset = e.span().map_or(0, |s| s.start);
            err(offset, e.message().trim().to_string())
        })?;
        if *raw.version.get_ref() != 1 {
            return Err(err(
                raw.version.span().start,
                format!(
                    "unsupported rules version {}, expected 1",
                    raw.version.get_ref()
                ),
            ));
        }

        let mut surfaces = BTreeMap::new();
        for (name, grade) in raw.surfaces {
            surfaces.insert(name.to_lowercase(), grade.into_inner());
        }
        let known_surface = |s: &Spanned<String>| -> Result<String, SiteError> {
            let name = s.get_ref().to_lowercase();
            if surfaces.contains_key(&name) {
                Ok(name)
            } else {
                Err(err(
                    s.span().start,
                    format!(
                        "unknown surface class '{}', expected one of: {}",
                        s.get_ref(),
                        surfaces.keys().cloned().collect::<Vec<_>>().join(", ")
                    ),
                ))
            }
        };

        let g = raw.grid;
        let positive = |v: &Spanned<f64>, what: &str| -> Result<f64, SiteError> {
            let x = *v.get_ref();
            if x.is_finite() && x > 0.0 {
                Ok(x)
            } else {
                Err(err(
                    v.span().start,
                    format!("{what} must be a positive number, got {x}"),
                ))
            }
        };
        let non_negative = |v: &Spanned<f64>, what: &str| -> Result<f64, SiteError> {
            let x = *v.get_ref();
            if x.is_finite() && x >= 0.0 {
                Ok(x)
            } else {
                Err(err(
                    v.span().start,
                    format!("{what} must not be negative, got {x}"),
                ))
            }
        };
        let share = |v: &Spanned<f64>, what: &str| -> Result<f64, SiteError> {
            let x = *v.get_ref();
            if x > 0.0 && x <= 1.0 {
                Ok(x)
            } else {
                Err(err(
                    v.span().start,
                    format!("{what} must be a share in (0, 1], got {x}"),
                ))
            }
        };
        let grid = GridConfig {
            cell_size: positive(&g.cell_size, "cell_size")?,
            margin: non_negative(&g.margin, "margin")?,
            obstacle_cover: share(&g.obstacle_cover, "obstacle_cover")?,
            site_cover: share(&g.site_cover, "site_cover")?,
            zone_cover: share(&g.zone_cover, "zone_cover")?,
            steep_slope: positive(&g.steep_slope, "steep_slope")?,
            max_slope: positive(&g.max_slope, "max_slope")?,
            require_terrain: g.require_terrain,
            ground: known_surface(&g.ground)?,
            cost_scale: {
                let s = *g.cost_scale.get_ref();
                if s == 0 {
                    return Err(err(
                        g.cost_scale.span().start,
                        "cost_scale must be at least 1".into(),
                    ));
                }
                s
            },
            max_access_distance: g.max_access_distance,
            clearance_reference: g.clearance_reference,
        };
        if grid.max_slope < grid.steep_slope {
            return Err(err(
                g.max_slope.span().start,
                format!(
                    "max_slope ({}) must not be below steep_slope ({})",
                    grid.max_slope, grid.steep_slope
                ),
            ));
        }

        let w = raw.weights;
        let weights = Weights {
            roughness: non_negative(&w.roughness, "weight roughness")?,
            slope: non_negative(&w.slope, "weight slope")?,
            safety: non_negative(&w.safety, "weight safety")?,
            danger: non_negative(&w.danger, "weight danger")?,
        };
        let v = raw.values;
        let vals =
            |list: &Spanned<Vec<f64>>, n: usize, what: &str| -> Result<Vec<f64>, SiteError> {
                let xs = list.get_ref();
                if xs.len() != n {
                    return Err(err(
                        list.span().start,
                        format!("values.{what} needs {n} numbers, got {}", xs.len()),
                    ));
                }
                if let Some(bad) = xs.iter().find(|x| !x.is_finite() || **x < 0.0) {
                    return Err(err(
                        list.span().start,
                        format!("values.{what} must not be negative, got {bad}"),
                    ));
                }
                Ok(xs.clone())
            };
        let r = vals(&v.roughness, 3, "roughness")?;
        let s = vals(&v.slope, 2, "slope")?;
        let sa = vals(&v.safety, 2, "safety")?;
        let values = LayerValues {
            roughness: [r[0], r[1], r[2]],
            slope: [s[0], s[1]],
            safety: [sa[0], sa[1]],
        };

        let mut rules: Vec<Rule> = Vec::with_capacity(raw.rule.len());
        for spanned in raw.rule {
            let at = spanned.span().start;
            let line = line_of(text, at);
            let rr = spanned.into_inner();
            if rules.iter().any(|r| r.id == rr.id) {
                return Err(err(at, format!("duplicate rule id '{}'", rr.id)));
            }
            let regex = |s: &Spanned<String>| -> Result<Regex, SiteError> {
                RegexBuilder::new(s.get_ref())
                    .case_insensitive(true)
                    .build()
                    .map_err(|e| {
                        err(
                            s.span().start,
                            format!(
                                "bad regex {:?}: {}",
                                s.get_ref(),
                                first_line(&e.to_string())
                            ),
                        )
                    })
            };
            let mut matchers = Vec::new();
            if !rr.class.is_empty() {
                matchers.push(Matcher::Class(rr.class));
            }
            if !rr.not_class.is_empty() {
                matchers.push(Matcher::NotClass(rr.not_class));
            }
            if !rr.within.is_empty() {
                matchers.push(Matcher::Within(rr.within));
            }
            if !rr.predefined_type.is_empty() {
                matchers.push(Matcher::PredefinedType(rr.predefined_type));
            }
            for (attr, re) in [
                (Attr::Name, &rr.name),
                (Attr::LongName, &rr.long_name),
                (Attr::Description, &rr.description),
                (Attr::ObjectType, &rr.object_type),
            ] {
                if let Some(re) = re {
                    matchers.push(Matcher::Attr(attr, regex(re)?));
                }
            }
            if let Some(re) = &rr.text {
                matchers.push(Matcher::Text(regex(re)?));
            }
            if !rr.pset.is_empty() {
                matchers.push(Matcher::Pset(rr.pset));
            }
            for p in rr.property {
                let p_at = p.span().start;
                let p = p.into_inner();
                if !p.key.contains('.') {
                    return Err(err(
                        p_at,
                        format!(
                            "property key '{}' must be 'Pset.Property' ('*' for any pset)",
                            p.key
                        ),
                    ));
                }
                let n_tests = usize::from(p.equals.is_some())
                    + usize::from(p.regex.is_some())
                    + usize::from(p.min.is_some() || p.max.is_some());
                if n_tests > 1 {
                    return Err(err(
                        p_at,
                        "a property matcher takes one of equals, regex or min/max".into(),
                    ));
                }
                let test = if let Some(v) = p.equals {
                    PropertyTest::Equals(v)
                } else if let Some(re) = &p.regex {
                    PropertyTest::Regex(regex(re)?)
                } else if p.min.is_some() || p.max.is_some() {
                    PropertyTest::Range(p.min, p.max)
                } else {
                    PropertyTest::Exists
                };
                matchers.push(Matcher::Property(p.key, test));
            }
            if !rr.classification.is_empty() {
                matchers.push(Matcher::ClassificationPrefix(rr.classification));
            }
            if let Some(re) = &rr.classification_regex {
                matchers.push(Matcher::ClassificationRegex(regex(re)?));
            }
            if let Some(z) = rr.underside_above {
                matchers.push(Matcher::UndersideAbove(z));
            }
            if let Some(z) = rr.top_below {
                matchers.push(Matcher::TopBelow(z));
            }
            if let Some(t) = rr.has_triangles {
                matchers.push(Matcher::HasTriangles(t));
            }
            if matchers.is_empty() {
                return Err(err(
                    at,
                    format!("rule '{}' has no matcher and would match everything", rr.id),
                ));
            }

            let role = rr.role.into_inner();
            let surface = rr.surface.as_ref().map(known_surface).transpose()?;
            if rr.movable && role != Role::Obstacle {
                return Err(err(
                    at,
                    format!(
                        "rule '{}': `movable` applies to obstacle rules only, this one is {role}",
                        rr.id
                    ),
                ));
            }
            if role == Role::Surface && surface.is_none() {
                return Err(err(
                    at,
                    format!("surface rule '{}' needs `surface = \"…\"`", rr.id),
                ));
            }
            let opt_non_negative =
                |v: &Option<Spanned<f64>>, what: &str| -> Result<Option<f64>, SiteError> {
                    v.as_ref().map(|v| non_negative(v, what)).transpose()
                };
            let intensity = opt_non_negative(&rr.intensity, "intensity")?;
            let radius = opt_non_negative(&rr.radius, "radius")?;
            if matches!(role, Role::Danger | Role::Crane)
                && (intensity.is_none() || radius.is_none())
            {
                return Err(err(
                    at,
                    format!(
                        "{role} rule '{}' needs default `intensity` and `radius` (used when no property gives them)",
                        rr.id
                    ),
                ));
            }
            let params = RuleParams {
                surface,
                intensity,
                intensity_from: rr.intensity_from,
                intensity_factor: match &rr.intensity_factor {
                    Some(f) => positive(f, "intensity_factor")?,
                    None => 1.0,
                },
                radius,
                radius_from: rr.radius_from,
                safety_radius: opt_non_negative(&rr.safety_radius, "safety_radius")?.unwrap_or(0.0),
                is_unsafe: rr.is_unsafe,
                blocks: rr.blocks,
                clears: rr.clears,
                movable: rr.movable,
            };
            rules.push(Rule {
                id: rr.id,
                line,
                role,
                matchers,
                params,
            });
        }

        Ok(Rules {
            source: path.to_path_buf(),
            grid,
            weights,
            values,
            surfaces,
            rules,
        })
    }

    /// The first rule that matches `product`, and why.
    pub fn decide(&self, product: &Product, cx: &MatchContext<'_>) -> Decision {
        for (idx, rule) in self.rules.iter().enumerate() {
            if let Some(why) = rule.matches(product, cx) {
                return Decision {
                    rule: Some(idx),
                    why: why.join("; "),
                };
            }
        }
        Decision {
            rule: None,
            why: "no rule matched".to_string(),
        }
    }

    /// The ground grade of a surface class (lowercase).
    pub fn ground_of(&self, surface: &str) -> Ground {
        self.surfaces
            .get(surface)
            .copied()
            .unwrap_or(Ground::Normal)
    }
}

impl Rule {
    /// When every matcher holds, the reasons (one per matcher).
    fn matches(&self, p: &Product, cx: &MatchContext<'_>) -> Option<Vec<String>> {
        self.matchers.iter().map(|m| m.test(p, cx)).collect()
    }

    /// The danger intensity and radius for `product`, from its properties when present.
    /// Returns the values and a note on where they came from.
    pub fn danger_of(&self, product: &Product) -> Option<(f64, f64, String)> {
        let p = &self.params;
        let (intensity, i_note) = match find_number(product, &p.intensity_from) {
            Some((key, v)) if v >= 0.0 => (v * p.intensity_factor, format!("C_o from {key}")),
            _ => (p.intensity?, "C_o default".to_string()),
        };
        let (radius, r_note) = match find_number(product, &p.radius_from) {
            Some((key, v)) if v > 0.0 => (v, format!("radius from {key}")),
            _ => (p.radius?, "radius default".to_string()),
        };
        Some((
            intensity,
            radius,
            format!("{i_note} = {intensity}, {r_note} = {radius} m"),
        ))
    }
}

/// The first numeric property among `keys` (`Pset.Prop`, `*` as pset), with the key found.
fn find_number(product: &Product, keys: &[String]) -> Option<(String, f64)> {
    keys.iter().find_map(|key| {
        lookup(product, key).find_map(|(found, v)| match v {
            PropertyValue::Real(x) => Some((found, *x)),
            PropertyValue::Integer(i) => Some((found, *i as f64)),
            PropertyValue::Text(t) => t.trim().parse::<f64>().ok().map(|x| (found, x)),
            _ => None,
        })
    })
}

/// Properties of `product` named by `key` (`Pset.Prop`, `*` for any pset), case-insensitive.
fn lookup<'p>(
    product: &'p Product,
    key: &str,
) -> impl Iterator<Item = (String, &'p PropertyValue)> {
    let (pset, prop) = key.split_once('.').unwrap_or(("*", key));
    let (pset, prop) = (pset.to_string(), prop.to_string());
    product
        .property_sets
        .iter()
        .filter(move |(name, _)| pset == "*" || name.eq_ignore_ascii_case(&pset))
        .flat_map(move |(name, props)| {
            let prop = prop.clone();
            props
                .iter()
                .filter(move |(p, _)| p.eq_ignore_ascii_case(&prop))
                .map(move |(p, v)| (format!("{name}.{p}"), v))
        })
}

fn value_text(v: &PropertyValue) -> String {
    match v {
        PropertyValue::Text(t) => t.clone(),
        PropertyValue::Real(x) => x.to_string(),
        PropertyValue::Integer(i) => i.to_string(),
        PropertyValue::Bool(b) => b.to_string(),
        PropertyValue::List(xs) => xs.iter().map(value_text).collect::<Vec<_>>().join(", "),
    }
}

fn value_number(v: &PropertyValue) -> Option<f64> {
    match v {
        PropertyValue::Real(x) => Some(*x),
        PropertyValue::Integer(i) => Some(*i as f64),
        PropertyValue::Text(t) => t.trim().parse().ok(),
        _ => None,
    }
}

fn value_equals(v: &PropertyValue, want: &toml::Value) -> bool {
    match (v, want) {
        (PropertyValue::List(xs), _) => xs.iter().any(|x| value_equals(x, want)),
        (PropertyValue::Text(t), toml::Value::String(s)) => t.trim().eq_ignore_ascii_case(s.trim()),
        (PropertyValue::Bool(b), toml::Value::Boolean(w)) => b == w,
        (_, toml::Value::Integer(w)) => {
            value_number(v).is_some_and(|x| (x - *w as f64).abs() < 1e-9)
        }
        (_, toml::Value::Float(w)) => {
            value_number(v).is_some_and(|x| (x - w).abs() <= 1e-9 * w.abs().max(1.0))
        }
        _ => false,
    }
}

impl Matcher {
    fn test(&self, p: &Product, cx: &MatchContext<'_>) -> Option<String> {
        match self {
            Matcher::Class(classes) => classes
                .iter()
                .find(|c| p.is_a(c))
                .map(|c| format!("class {} is a {c}", p.class)),
            Matcher::NotClass(classes) => match classes.iter().find(|c| p.is_a(c)) {
                Some(_) => None,
                None => Some(format!(
                    "class {} is none of {}",
                    p.class,
                    classes.join(", ")
                )),
            },
            Matcher::Within(classes) => cx.ancestors.iter().find_map(|a| {
                classes
                    .iter()
                    .find(|c| a.eq_ignore_ascii_case(c))
                    .map(|c| format!("inside an {c}"))
            }),
            Matcher::PredefinedType(types) => {
                let t = p.predefined_type.as_deref()?;
                types
                    .iter()
                    .find(|w| w.eq_ignore_ascii_case(t))
                    .map(|_| format!("PredefinedType {t}"))
            }
            Matcher::Attr(attr, re) => {
                let (label, value) = match attr {
                    Attr::Name => ("Name", p.name.as_deref()),
                    Attr::LongName => ("LongName", p.long_name.as_deref()),
                    Attr::Description => ("Description", p.description.as_deref()),
                    Attr::ObjectType => ("ObjectType", p.object_type.as_deref()),
                };
                let value = value?;
                re.is_match(value)
                    .then(|| format!("{label} '{value}' matches /{}/", re.as_str()))
            }
            Matcher::Text(re) => [
                ("Name", &p.name),
                ("LongName", &p.long_name),
                ("ObjectType", &p.object_type),
                ("Description", &p.description),
            ]
            .into_iter()
            .find_map(|(label, v)| {
                let v = v.as_deref()?;
                re.is_match(v)
                    .then(|| format!("{label} '{v}' matches /{}/", re.as_str()))
            }),
            Matcher::Pset(names) => names.iter().find_map(|n| {
                p.property_sets
                    .keys()
                    .find(|k| k.eq_ignore_ascii_case(n))
                    .map(|k| format!("has {k}"))
            }),
            Matcher::Property(key, test) => lookup(p, key).find_map(|(found, v)| {
                let ok = match test {
                    PropertyTest::Exists => true,
                    PropertyTest::Equals(w) => value_equals(v, w),
                    PropertyTest::Regex(re) => re.is_match(&value_text(v)),
                    PropertyTest::Range(lo, hi) => value_number(v).is_some_and(|x| {
                        lo.is_none_or(|lo| x >= lo) && hi.is_none_or(|hi| x <= hi)
                    }),
                };
                ok.then(|| format!("{found} = {}", value_text(v)))
            }),
            Matcher::ClassificationPrefix(prefixes) => p.classifications.iter().find_map(|c| {
                prefixes
                    .iter()
                    .find(|pre| {
                        c.code.len() >= pre.len()
                            && c.code.is_char_boundary(pre.len())
                            && c.code[..pre.len()].eq_ignore_ascii_case(pre)
                    })
                    .map(|pre| format!("classification {} starts with {pre}", c.code))
            }),
            Matcher::ClassificationRegex(re) => p
                .classifications
                .iter()
                .find(|c| re.is_match(&c.code))
                .map(|c| format!("classification {} matches /{}/", c.code, re.as_str())),
            Matcher::UndersideAbove(h) => {
                let (lo, _) = p.shape.z_range?;
                (lo - cx.ground > *h)
                    .then(|| format!("underside {:.2} m above ground > {h} m", lo - cx.ground))
            }
            Matcher::TopBelow(h) => {
                let (_, hi) = p.shape.z_range?;
                (hi - cx.ground < *h)
                    .then(|| format!("top {:.2} m above ground < {h} m", hi - cx.ground))
            }
            Matcher::HasTriangles(want) => {
                let has = !p.shape.triangles.is_empty();
                (has == *want).then(|| {
                    if has {
                        format!("{} surface triangles", p.shape.triangles.len())
                    } else {
                        "no surface triangles".to_string()
                    }
                })
            }
        }
    }
}

fn first_line(s: &str) -> String {
    s.lines().last().unwrap_or(s).trim().to_string()
}

// ---- The file as written, before validation ----

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    version: Spanned<u32>,
    #[serde(default)]
    grid: RawGrid,
    #[serde(default)]
    weights: RawWeights,
    #[serde(default)]
    values: RawValues,
    #[serde(default = "default_surfaces")]
    surfaces: BTreeMap<String, Spanned<Ground>>,
    #[serde(default)]
    rule: Vec<Spanned<RawRule>>,
}

fn sp<T>(v: T) -> Spanned<T> {
    Spanned::new(0..0, v)
}

fn default_surfaces() -> BTreeMap<String, Spanned<Ground>> {
    [
        ("paved", Ground::Good),
        ("gravel", Ground::Good),
        ("mats", Ground::Normal),
        ("unprepared", Ground::Normal),
        ("soft", Ground::Bad),
    ]
    .into_iter()
    .map(|(k, g)| (k.to_string(), sp(g)))
    .collect()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawGrid {
    cell_size: Spanned<f64>,
    margin: Spanned<f64>,
    obstacle_cover: Spanned<f64>,
    site_cover: Spanned<f64>,
    zone_cover: Spanned<f64>,
    steep_slope: Spanned<f64>,
    max_slope: Spanned<f64>,
    require_terrain: bool,
    ground: Spanned<String>,
    cost_scale: Spanned<u32>,
    max_access_distance: usize,
    clearance_reference: f64,
}

impl Default for RawGrid {
    fn default() -> Self {
        RawGrid {
            cell_size: sp(10.0),
            margin: sp(10.0),
            obstacle_cover: sp(0.5),
            site_cover: sp(0.5),
            zone_cover: sp(0.5),
            steep_slope: sp(8.0),
            max_slope: sp(25.0),
            require_terrain: true,
            ground: sp("unprepared".to_string()),
            cost_scale: sp(10),
            max_access_distance: 5,
            clearance_reference: 0.0,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawWeights {
    roughness: Spanned<f64>,
    slope: Spanned<f64>,
    safety: Spanned<f64>,
    danger: Spanned<f64>,
}

impl Default for RawWeights {
    fn default() -> Self {
        RawWeights {
            roughness: sp(1.0),
            slope: sp(1.0),
            safety: sp(1.0),
            danger: sp(1.0),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawValues {
    roughness: Spanned<Vec<f64>>,
    slope: Spanned<Vec<f64>>,
    safety: Spanned<Vec<f64>>,
}

impl Default for RawValues {
    fn default() -> Self {
        RawValues {
            roughness: sp(vec![1.0, 5.0, 9.0]),
            slope: sp(vec![1.0, 5.0]),
            safety: sp(vec![1.0, 15.0]),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProperty {
    key: String,
    equals: Option<toml::Value>,
    regex: Option<Spanned<String>>,
    min: Option<f64>,
    max: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRule {
    id: String,
    role: Spanned<Role>,
    #[serde(default)]
    class: Vec<String>,
    #[serde(default)]
    not_class: Vec<String>,
    #[serde(default)]
    within: Vec<String>,
    #[serde(default)]
    predefined_type: Vec<String>,
    name: Option<Spanned<String>>,
    long_name: Option<Spanned<String>>,
    description: Option<Spanned<String>>,
    object_type: Option<Spanned<String>>,
    text: Option<Spanned<String>>,
    #[serde(default)]
    pset: Vec<String>,
    #[serde(default)]
    property: Vec<Spanned<RawProperty>>,
    #[serde(default)]
    classification: Vec<String>,
    classification_regex: Option<Spanned<String>>,
    underside_above: Option<f64>,
    top_below: Option<f64>,
    has_triangles: Option<bool>,
    surface: Option<Spanned<String>>,
    intensity: Option<Spanned<f64>>,
    #[serde(default)]
    intensity_from: Vec<String>,
    intensity_factor: Option<Spanned<f64>>,
    radius: Option<Spanned<f64>>,
    #[serde(default)]
    radius_from: Vec<String>,
    safety_radius: Option<Spanned<f64>>,
    #[serde(default, rename = "unsafe")]
    is_unsafe: bool,
    #[serde(default)]
    blocks: bool,
    #[serde(default)]
    clears: bool,
    #[serde(default)]
    movable: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::site::testutil::product;

    fn role_of(rules: &Rules, p: &Product) -> (Option<Role>, String) {
        let cx = MatchContext {
            ancestors: &[],
            ground: 0.0,
        };
        let d = rules.decide(p, &cx);
        (d.rule.map(|i| rules.rules[i].role), d.why)
    }

    #[test]
    fn builtin_rules_are_valid() {
        let rules = Rules::builtin();
        assert!(rules.rules.len() > 20);
        assert_eq!(rules.grid.cell_size, 10.0);
        assert_eq!(rules.values.roughness, [1.0, 5.0, 9.0]);
        assert_eq!(rules.ground_of("paved"), Ground::Good);
    }

    #[test]
    fn revit_style_proxies_are_caught() {
        let rules = Rules::builtin();
        let cases = [
            ("Tower Crane:Liebherr 172 EC-B:312345", Role::Crane),
            ("Kran 2", Role::Crane),
            ("Grue à tour", Role::Crane),
            ("Site Hut:Container 20ft:401122", Role::Obstacle),
            ("Bürocontainer", Role::Obstacle),
            ("Fence:Bauzaun 3.5m:88001", Role::Fence),
            ("Gate:Einfahrt Nord:88002", Role::Gate),
            ("Loading Zone A", Role::Loading),
            ("Unloading Zone B", Role::Unloading),
            ("Zona de descarga", Role::Unloading),
            ("Material Store 1", Role::Store),
            ("Lager Bewehrung", Role::Store),
            ("Parking", Role::Parking),
            ("Baustraße Ost", Role::Surface),
            ("Excavation Pit", Role::Obstacle),
            ("Stockpile:Topsoil:5511", Role::Obstacle),
            ("Transformer Station", Role::Danger),
            ("origin", Role::Ignore),
            ("geo-reference", Role::Ignore),
            ("Generator:Diesel 100kVA:7", Role::Danger),
        ];
        for (name, want) in cases {
            let p = product("IfcBuildingElementProxy").name(name).build();
            let (role, why) = role_of(&rules, &p);
            assert_eq!(role, Some(want), "{name}: {why}");
        }
        let unknown = product("IfcBuildingElementProxy")
            .name("sand bedding")
            .build();
        assert_eq!(role_of(&rules, &unknown).0, None);
    }

    #[test]
    fn classes_and_predefined_types_are_caught() {
        let rules = Rules::builtin();
        let terrain_site = product("IfcSite")
            .surface(0.0, 0.0, 10.0, 10.0, 5.0, |_, _| 0.0)
            .build();
        let cases = [
            (
                product("IfcSpace").name("Kitchen").build(),
                Some(Role::Ignore),
            ),
            (product("IfcOpeningElement").build(), Some(Role::Ignore)),
            (
                product("IfcSite").name("Gelaende").build(),
                Some(Role::Ignore),
            ),
            (terrain_site, Some(Role::Terrain)),
            (
                product("IfcGeographicElement")
                    .predefined("TERRAIN")
                    .build(),
                Some(Role::Terrain),
            ),
            (
                product("IfcGeotechnicalStratum").build(),
                Some(Role::Terrain),
            ),
            (
                product("IfcSlab").predefined("PAVING").build(),
                Some(Role::Surface),
            ),
            (
                product("IfcSlab").predefined("FLOOR").build(),
                Some(Role::Obstacle),
            ),
            (product("IfcCourse").build(), Some(Role::Surface)),
            (product("IfcRoad").build(), Some(Role::Surface)),
            (
                product("IfcWall").name("Basic Wall:Generic 200mm").build(),
                Some(Role::Obstacle),
            ),
            (product("IfcEarthworksCut").build(), Some(Role::Obstacle)),
            (
                product("IfcVirtualElement").predefined("CLEARANCE").build(),
                Some(Role::Danger),
            ),
            (
                product("IfcTransportElement").name("Mobilkran LTM").build(),
                Some(Role::Crane),
            ),
        ];
        for (p, want) in cases {
            let (role, why) = role_of(&rules, &p);
            assert_eq!(role, want, "{} {:?}: {why}", p.class, p.name);
        }
    }

    #[test]
    fn why_names_the_matcher_and_value() {
        let rules = Rules::builtin();
        let p = product("IfcBuildingElementProxy")
            .name("TC1")
            .classification("TE_30_10_10_89")
            .prop("Pset_Crane", "JibRadius", PropertyValue::Real(55.0))
            .build();
        let cx = MatchContext {
            ancestors: &[],
            ground: 0.0,
        };
        let d = rules.decide(&p, &cx);
        let rule = &rules.rules[d.rule.unwrap()];
        assert_eq!(rule.id, "crane-uniclass");
        assert!(
            d.why.contains("TE_30_10_10_89 starts with TE_30_10"),
            "{}",
            d.why
        );
        let (c, r, note) = rule.danger_of(&p).unwrap();
        assert_eq!((c, r), (10.0, 55.0));
        assert!(note.contains("Pset_Crane.JibRadius"), "{note}");
    }

    #[test]
    fn elevated_elements_do_not_block() {
        let rules = Rules::builtin();
        let high = product("IfcBeam")
            .rect(0.0, 0.0, 5.0, 1.0)
            .z(6.0, 6.5)
            .build();
        let low = product("IfcBeam")
            .rect(0.0, 0.0, 5.0, 1.0)
            .z(0.0, 0.5)
            .build();
        assert_eq!(role_of(&rules, &high).0, Some(Role::Ignore));
        assert_eq!(role_of(&rules, &low).0, Some(Role::Obstacle));
        // Measured from the ground below, not from zero.
        let cx = MatchContext {
            ancestors: &[],
            ground: 5.0,
        };
        assert_eq!(
            rules.rules[rules.decide(&high, &cx).rule.unwrap()].role,
            Role::Obstacle
        );
    }

    fn parse(text: &str) -> Result<Rules, SiteError> {
        Rules::parse(text, Path::new("r.toml"))
    }

    #[test]
    fn property_matchers() {
        let text = r#"
version = 1
[[rule]]
id = "eq"
role = "obstacle"
property = [{ key = "Pset_A.Kind", equals = "box" }]
[[rule]]
id = "range"
role = "danger"
property = [{ key = "*.Voltage", min = 1000.0, max = 50000 }]
intensity = 1.0
radius = 2.0
[[rule]]
id = "re"
role = "store"
property = [{ key = "Pset_A.Use", regex = "^lager" }]
"#;
        let rules = parse(text).unwrap();
        let role = |p: &Product| role_of(&rules, p).0;
        let p = |k: &str, v: PropertyValue| {
            product("IfcBuildingElementProxy")
                .prop("Pset_A", k, v)
                .build()
        };
        assert_eq!(
            role(&p("Kind", PropertyValue::Text("BOX".into()))),
            Some(Role::Obstacle)
        );
        assert_eq!(role(&p("Kind", PropertyValue::Text("crate".into()))), None);
        assert_eq!(
            role(&p("Voltage", PropertyValue::Real(20000.0))),
            Some(Role::Danger)
        );
        assert_eq!(role(&p("Voltage", PropertyValue::Integer(230))), None);
        assert_eq!(
            role(&p("Use", PropertyValue::Text("Lagerfläche".into()))),
            Some(Role::Store)
        );
    }

    fn err_line(text: &str) -> (usize, String) {
        match parse(text) {
            Err(SiteError::Rules { line, message, .. }) => (line, message),
            other => panic!("expected a rules error, got {other:?}"),
        }
    }

    #[test]
    fn bad_rules_name_the_line() {
        let (line, msg) = err_line("version = 1\n[grid]\ncell_size = = 3\n");
        assert_eq!(line, 3, "{msg}");

        let (line, msg) = err_line(
            "version = 1\n\n[[rule]]\nid = \"a\"\nrole = \"flying\"\nclass = [\"IfcWall\"]\n",
        );
        assert_eq!(line, 5, "{msg}");
        assert!(msg.contains("flying"), "{msg}");

        let (line, msg) =
            err_line("version = 1\n[[rule]]\nid = \"a\"\nrole = \"obstacle\"\nname = \"(crane\"\n");
        assert_eq!(line, 5, "{msg}");
        assert!(msg.contains("bad regex"), "{msg}");

        let (line, msg) = err_line("version = 1\n[weights]\nroughness = 1.0\nslope = -2.0\n");
        assert_eq!(line, 4, "{msg}");
        assert!(msg.contains("negative"), "{msg}");

        let (line, msg) = err_line(
            "version = 1\n[[rule]]\nid = \"a\"\nrole = \"obstacle\"\nclas = [\"IfcWall\"]\n",
        );
        assert_eq!(line, 5, "{msg}");
        assert!(msg.contains("clas"), "{msg}");

        let (line, msg) = err_line(
            "version = 1\n[[rule]]\nid = \"a\"\nrole = \"surface\"\nclass = [\"IfcSlab\"]\nsurface = \"lava\"\n",
        );
        assert_eq!(line, 6, "{msg}");

        let (line, _) = err_line(
            "version = 1\n[[rule]]\nid = \"a\"\nrole = \"danger\"\nclass = [\"IfcWall\"]\n",
        );
        assert_eq!(line, 2);
        let (line, msg) = err_line(
            "version = 1\n[[rule]]\nid = \"a\"\nrole = \"loading\"\nclass = [\"IfcSpace\"]\nmovable = true\n",
        );
        assert_eq!(line, 2, "{msg}");
        assert!(msg.contains("movable"), "{msg}");
    }

    #[test]
    fn only_the_built_in_facility_rule_is_movable() {
        let rules = Rules::builtin();
        let movable: Vec<&str> = rules
            .rules
            .iter()
            .filter(|r| r.params.movable)
            .map(|r| r.id.as_str())
            .collect();
        assert_eq!(movable, ["facility-named"]);
    }

    #[test]
    fn the_error_message_names_the_file() {
        let e = parse("version = 2\n").unwrap_err().to_string();
        assert!(
            e.starts_with("r.toml:1: unsupported rules version 2"),
            "{e}"
        );
    }
}
