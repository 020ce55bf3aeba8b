//! The sample-site generator: site descriptions in metres (`sites.rs`) written as IFC the way
//! real exporters write them, plus one fleet file per fleet.
//!
//! Everything is deterministic: a fixed time stamp, GlobalIds seeded from the file and element
//! names, fixed iteration order. `tests/samples_regenerate.rs` includes this module and checks
//! that the committed `ifc_samples/` are byte-identical to what it writes.

use std::collections::BTreeMap;
use std::path::Path;

use sitefleet::ifc::EntityId;
use sitefleet::ifc::write::{DataWriter, GlobalId, Header, Value, write_file};

#[path = "sites.rs"]
mod sites;

/// Errors of the generator: writer errors, I/O, and site descriptions that contradict themselves.
pub type Error = Box<dyn std::error::Error>;

/// The FILE_NAME time stamp of every sample, fixed so that regeneration is byte-identical.
pub const TIME_STAMP: &str = "2027-02-15T09:00:00+01:00";
/// The same instant as seconds since 1970 (IfcTimeStamp of the owner history).
const CREATION_EPOCH: i64 = 1_802_678_400;
/// One metre in feet units.
const FEET_PER_METRE: f64 = 1.0 / 0.3048;

/// The IFC schema a sample is written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Schema {
    /// IFC4 ADD2 TC1, ReferenceView.
    Ifc4,
    /// IFC2X3 TC1, CoordinationView 2.0 (as Revit exports it).
    Ifc2x3,
}

/// A whole sample: the site, its terrain and its elements, in site-local metres
/// (x east, y north, origin at the site's south-west corner).
pub struct Site {
    /// The IFC file name, e.g. `open_site.ifc`.
    pub file: &'static str,
    /// The model this file exports; seeds every GlobalId, so two exports of one model (the open
    /// site in IFC4 and in IFC2X3 feet) share their GlobalIds, as Revit's re-exports do.
    pub model: &'static str,
    /// Schema to write.
    pub schema: Schema,
    /// Whether lengths are written in feet (IfcConversionBasedUnit FOOT).
    pub feet: bool,
    /// IfcProject name and long name.
    pub project: (&'static str, &'static str),
    /// IfcSite name and long name.
    pub site_name: (&'static str, &'static str),
    /// Site extent in metres: the footprint is `[0, size[0]] × [0, size[1]]`.
    pub size: [f64; 2],
    /// Where the site placement puts the site's local origin, in project coordinates (metres).
    pub origin: [f64; 3],
    /// Map conversion of the project coordinates (IFC4 only).
    pub georef: Option<MapConversion>,
    /// Ground height in metres at a site-local point.
    pub terrain: fn(f64, f64) -> f64,
    /// Spacing of the terrain TIN vertices in metres.
    pub terrain_step: f64,
    /// The site facilities building that contains the huts: name and local origin.
    pub building: Option<(&'static str, [f64; 2])>,
    /// Every element, in writing order.
    pub elements: Vec<Element>,
    /// The fleets that go with this sample.
    pub fleets: Vec<Fleet>,
}

/// IfcMapConversion to an IfcProjectedCRS.
pub struct MapConversion {
    /// EPSG name, e.g. `EPSG:25832`.
    pub crs: &'static str,
    /// Map eastings of the project origin.
    pub eastings: f64,
    /// Map northings of the project origin.
    pub northings: f64,
    /// Orthogonal height of the project origin.
    pub height: f64,
    /// Angle of the project x axis, counter-clockwise from map east, in degrees.
    pub rotation_deg: f64,
}

/// The IFC class of an element and its class-specific attributes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Class {
    /// IfcBuildingElementProxy.
    Proxy,
    /// IfcSpatialZone with this PredefinedType (IFC4; a proxy in IFC2X3).
    Zone(&'static str),
    /// IfcSlab USERDEFINED with the element's ObjectType (IFC4 has no PAVING).
    Slab,
    /// IfcRailing USERDEFINED.
    Railing,
    /// IfcWall MOVABLE (site hoarding).
    Wall,
    /// IfcDoor GATE.
    Gate,
    /// IfcTransformer VOLTAGE.
    Transformer,
    /// IfcTransportElement USERDEFINED.
    Transport,
}

/// An element's shape in site-local metres (or building-local when in the building).
#[derive(Clone, Debug)]
pub enum Geom {
    /// A box of `size` centred on `center`, rotated counter-clockwise by `rotation_deg`.
    Box {
        /// Centre of the footprint.
        center: [f64; 2],
        /// Extent along the element's own x and y axes.
        size: [f64; 2],
        /// Extrusion height.
        height: f64,
        /// Rotation about z in degrees.
        rotation_deg: f64,
    },
    /// An extruded polygon (counter-clockwise, not closed).
    Area {
        /// Outline.
        points: Vec<[f64; 2]>,
        /// Extrusion height.
        height: f64,
    },
    /// A line element (fence) with an 'Axis' polyline and a body of thin boxes, one per segment.
    Line {
        /// Polyline vertices.
        points: Vec<[f64; 2]>,
        /// Body height.
        height: f64,
        /// Body thickness.
        thickness: f64,
    },
}

impl Geom {
    /// The footprint centroid of the shape's vertices (good enough for heights and reports).
    fn center(&self) -> [f64; 2] {
        match self {
            Geom::Box { center, .. } => *center,
            Geom::Area { points, .. } | Geom::Line { points, .. } => {
                let n = points.len().max(1) as f64;
                let sx: f64 = points.iter().map(|p| p[0]).sum();
                let sy: f64 = points.iter().map(|p| p[1]).sum();
                [sx / n, sy / n]
            }
        }
    }
}

/// One property value; lengths are given in metres and written in the file's unit.
#[derive(Clone, Debug)]
pub enum Prop {
    /// IfcPositiveLengthMeasure.
    Length(f64),
    /// IfcLabel.
    Label(&'static str),
    /// IfcText.
    Text(&'static str),
    /// IfcIdentifier.
    Identifier(&'static str),
    /// IfcBoolean.
    Bool(bool),
    /// IfcMassMeasure in kilograms.
    Mass(f64),
    /// IfcElectricVoltageMeasure in volts.
    Voltage(f64),
}

/// What a logistic element is for (used for fleet checks and the README).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Logistic {
    /// Loading zone.
    Loading,
    /// Unloading zone.
    Unloading,
    /// Material store.
    Store,
    /// Tower crane.
    Crane,
    /// Site gate.
    Gate,
    /// Machine parking and staging.
    Parking,
}

/// One element of a site.
#[derive(Clone, Debug)]
pub struct Element {
    /// IFC class.
    pub class: Class,
    /// Name (unique within the site; seeds the GlobalId).
    pub name: String,
    /// ObjectType.
    pub object_type: Option<&'static str>,
    /// LongName of zones (IFC4), Description elsewhere.
    pub long_name: Option<&'static str>,
    /// Tag (Revit writes its element id here).
    pub tag: Option<&'static str>,
    /// Shape.
    pub geom: Geom,
    /// Base height above the terrain at the shape's centre (negative: sunk into it).
    pub z_offset: f64,
    /// Whether it sits in the site facilities building (placed relative to it).
    pub in_building: bool,
    /// Property sets.
    pub psets: Vec<(&'static str, Vec<(&'static str, Prop)>)>,
    /// Uniclass 2015 code and title.
    pub uniclass: Option<(&'static str, &'static str)>,
    /// Material name.
    pub material: Option<&'static str>,
    /// Logistic role, when fleets may start or end here.
    pub logistic: Option<Logistic>,
    /// Keep the name as authored even in the Revit-style IFC2X3 export (helper proxies).
    pub keep_name: bool,
}

impl Element {
    /// An element with only class, name and shape.
    pub fn new(class: Class, name: impl Into<String>, geom: Geom) -> Element {
        Element {
            class,
            name: name.into(),
            object_type: None,
            long_name: None,
            tag: None,
            geom,
            z_offset: 0.0,
            in_building: false,
            psets: Vec::new(),
            uniclass: None,
            material: None,
            logistic: None,
            keep_name: false,
        }
    }
}

/// One machine of a fleet file; `from`/`to` are logistic point names or GlobalIds.
pub struct Machine {
    /// Unique id.
    pub id: String,
    /// Free-text kind.
    pub kind: &'static str,
    /// Speed on site.
    pub speed_kmh: f64,
    /// Priority ≥ 1.
    pub priority: u32,
    /// Start point.
    pub from: String,
    /// Goal point.
    pub to: String,
    /// Optional working shifts `(start, end)` as `hh:mm`.
    pub shifts: Vec<(&'static str, &'static str)>,
}

/// A fleet file.
pub struct Fleet {
    /// File name, e.g. `open_site.fleet.toml`.
    pub file: &'static str,
    /// The machines.
    pub machines: Vec<Machine>,
}

/// The GlobalId the generator gives the element called `name` in `model`: stable across runs,
/// distinct per model and name.
pub fn element_global_id(model: &str, name: &str) -> GlobalId {
    GlobalId::from_seed(format!("{model}/element/{name}").as_bytes())
}

/// Every sample site, in a fixed order.
pub fn all_sites() -> Vec<Site> {
    sites::all()
}

/// Writes every sample (`*.ifc`) and fleet file (`*.fleet.toml`) into `dir` and returns the file
/// names written, in order. Each file is written atomically (temp file, then rename).
pub fn write_all(dir: &Path) -> Result<Vec<String>, Error> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    for site in all_sites() {
        check_fleets(&site)?;
        write_atomically(&dir.join(site.file), ifc_text(&site)?.as_bytes())?;
        written.push(site.file.to_owned());
        for fleet in &site.fleets {
            write_atomically(&dir.join(fleet.file), fleet_text(&site, fleet).as_bytes())?;
            written.push(fleet.file.to_owned());
        }
    }
    Ok(written)
}

fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let file_name = path
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| format!("{} has no file name", path.display()))?;
    let tmp = path.with_file_name(format!(".{file_name}.tmp"));
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)?;
    Ok(())
}

/// Checks that every fleet endpoint names a logistic element and that no point receives more
/// starts (or more goals) than it has cells plus a ring around it, so distinct cells exist.
fn check_fleets(site: &Site) -> Result<(), Error> {
    // Names match case-insensitively, GlobalIds exactly (they are case-sensitive).
    let mut by_name: BTreeMap<String, usize> = BTreeMap::new();
    let mut by_global_id: BTreeMap<String, usize> = BTreeMap::new();
    for (index, e) in site.elements.iter().enumerate() {
        if e.logistic.is_some() {
            by_name.insert(written_name(site, e, index).to_lowercase(), index);
            by_global_id.insert(element_global_id(site.model, &e.name).to_string(), index);
        }
    }
    for fleet in &site.fleets {
        let mut ids = std::collections::BTreeSet::new();
        let mut starts: BTreeMap<usize, usize> = BTreeMap::new();
        let mut goals: BTreeMap<usize, usize> = BTreeMap::new();
        for m in &fleet.machines {
            if !ids.insert(&m.id) {
                return Err(format!("{}: duplicate machine id {}", fleet.file, m.id).into());
            }
            for (end, counts) in [(&m.from, &mut starts), (&m.to, &mut goals)] {
                let index = by_global_id
                    .get(end.as_str())
                    .or_else(|| by_name.get(&end.to_lowercase()))
                    .ok_or_else(|| {
                        format!(
                            "{}: {end} is not a logistic point of {}",
                            fleet.file, site.file
                        )
                    })?;
                *counts.entry(*index).or_default() += 1;
            }
        }
        for (what, counts) in [("starts", &starts), ("goals", &goals)] {
            for (&index, &n) in counts {
                let e = &site.elements[index];
                let room = capacity_cells(e);
                if n > room {
                    return Err(format!(
                        "{}: {n} {what} at {}, which has room for {room}",
                        fleet.file, e.name
                    )
                    .into());
                }
            }
        }
    }
    Ok(())
}

/// Roughly how many 10 m cells an endpoint offers: its area in cells, at least 2 (the access
/// cell and one neighbour), cranes and gates at most 2 and 3.
fn capacity_cells(e: &Element) -> usize {
    let area = match &e.geom {
        Geom::Box { size, .. } => size[0] * size[1],
        Geom::Area { points, .. } => polygon_area(points),
        Geom::Line { .. } => 0.0,
    };
    match e.logistic {
        Some(Logistic::Crane) => 2,
        Some(Logistic::Gate) => 3,
        _ => ((area / 100.0).floor() as usize).max(2),
    }
}

fn polygon_area(points: &[[f64; 2]]) -> f64 {
    let n = points.len();
    (0..n)
        .map(|i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        .abs()
        / 2.0
}

/// The fleet file text.
fn fleet_text(site: &Site, fleet: &Fleet) -> String {
    let mut out = String::new();
    out.push_str(&format!(
        "# sitefleet fleet file for {}: {} machines (written by examples/make_samples; see docs/fleet.md)\n",
        site.file,
        fleet.machines.len()
    ));
    out.push_str("version = 1\nproject_start = \"2027-03-01T07:00:00+01:00\"\n");
    for m in &fleet.machines {
        out.push_str(&format!(
            "\n[[machine]]\nid = {}\nkind = {}\nspeed_kmh = {:.1}\npriority = {}\nfrom = {}\nto = {}\n",
            toml_string(&m.id),
            toml_string(m.kind),
            m.speed_kmh,
            m.priority,
            toml_string(&m.from),
            toml_string(&m.to)
        ));
        if !m.shifts.is_empty() {
            let shifts: Vec<String> = m
                .shifts
                .iter()
                .map(|(s, e)| format!("{{ start = \"{s}\", end = \"{e}\" }}"))
                .collect();
            out.push_str(&format!("shifts = [{}]\n", shifts.join(", ")));
        }
    }
    out
}

/// A TOML basic string: quoted, with `"` and `\\` escaped (names are otherwise plain UTF-8).
fn toml_string(text: &str) -> String {
    format!("\"{}\"", text.replace('\\', "\\\\").replace('"', "\\\""))
}

/// Writes one site as STEP text.
pub fn ifc_text(site: &Site) -> Result<String, Error> {
    let mut w = Emitter::new(site)?;
    w.write_site()?;
    let (schema, view) = match site.schema {
        Schema::Ifc4 => ("IFC4", "ReferenceView_V1.2"),
        Schema::Ifc2x3 => ("IFC2X3", "CoordinationView_V2.0"),
    };
    let mut header = Header::new(schema, view, site.file, TIME_STAMP);
    header.author = vec!["sitefleet samples".to_owned()];
    header.organization = vec!["sitefleet".to_owned()];
    header.preprocessor_version = "sitefleet STEP writer".to_owned();
    header.originating_system = "sitefleet make_samples".to_owned();
    header.authorization = "none".to_owned();
    Ok(write_file(&header, &w.data)?)
}

/// Writes the entities of one site into a [`DataWriter`], keeping the shared ones at hand.
struct Emitter<'a> {
    site: &'a Site,
    data: DataWriter,
    /// File length units per metre.
    scale: f64,
    owner: EntityId,
    origin3: EntityId,
    origin2: EntityId,
    identity3: EntityId,
    identity2: EntityId,
    z_dir: EntityId,
    model: EntityId,
    body: EntityId,
    footprint: EntityId,
    axis: EntityId,
    metre: EntityId,
    project: EntityId,
    /// (relating structure, related elements) for IfcRelContainedInSpatialStructure.
    contained: BTreeMap<u32, Vec<EntityId>>,
    /// Classification code → (title, elements).
    classified: BTreeMap<&'static str, (&'static str, Vec<EntityId>)>,
    /// Material → elements.
    materials: BTreeMap<&'static str, Vec<EntityId>>,
}

fn r(id: EntityId) -> Value {
    Value::Ref(id)
}

impl<'a> Emitter<'a> {
    fn new(site: &'a Site) -> Result<Emitter<'a>, Error> {
        let placeholder = EntityId(0);
        let mut w = Emitter {
            site,
            data: DataWriter::starting_after(0),
            scale: if site.feet { FEET_PER_METRE } else { 1.0 },
            owner: placeholder,
            origin3: placeholder,
            origin2: placeholder,
            identity3: placeholder,
            identity2: placeholder,
            z_dir: placeholder,
            model: placeholder,
            body: placeholder,
            footprint: placeholder,
            axis: placeholder,
            metre: placeholder,
            project: placeholder,
            contained: BTreeMap::new(),
            classified: BTreeMap::new(),
            materials: BTreeMap::new(),
        };
        w.write_preamble()?;
        Ok(w)
    }

    fn ifc4(&self) -> bool {
        self.site.schema == Schema::Ifc4
    }

    fn add(&mut self, keyword: &str, attributes: Vec<Value>) -> Result<EntityId, Error> {
        Ok(self.data.add(keyword, attributes)?)
    }

    fn gid(&self, label: &str) -> Value {
        GlobalId::from_seed(format!("{}/{label}", self.site.model).as_bytes()).into()
    }

    /// A length in metres as a real in file units, rounded to a micro-unit so that feet values
    /// stay short and metres keep their decimal look.
    fn len(&self, metres: f64) -> f64 {
        (metres * self.scale * 1e6).round() / 1e6
    }

    fn point3(&mut self, p: [f64; 3]) -> Result<EntityId, Error> {
        let coords = Value::reals(p.map(|c| self.len(c)));
        self.add("IFCCARTESIANPOINT", vec![coords])
    }

    fn point2(&mut self, p: [f64; 2]) -> Result<EntityId, Error> {
        let coords = Value::reals(p.map(|c| self.len(c)));
        self.add("IFCCARTESIANPOINT", vec![coords])
    }

    fn direction(&mut self, d: &[f64]) -> Result<EntityId, Error> {
        self.add("IFCDIRECTION", vec![Value::reals(d.iter().copied())])
    }

    /// An IfcLocalPlacement at `loc` (metres) rotated by `rotation_deg` about z.
    fn placement(
        &mut self,
        rel: Option<EntityId>,
        loc: [f64; 3],
        rotation_deg: f64,
    ) -> Result<EntityId, Error> {
        let axis = if loc == [0.0; 3] && rotation_deg == 0.0 {
            self.identity3
        } else {
            let location = if loc == [0.0; 3] {
                self.origin3
            } else {
                self.point3(loc)?
            };
            let (axis, ref_dir) = if rotation_deg == 0.0 {
                (Value::Null, Value::Null)
            } else {
                let a = rotation_deg.to_radians();
                let (s, c) = (
                    (a.sin() * 1e12).round() / 1e12,
                    (a.cos() * 1e12).round() / 1e12,
                );
                (r(self.z_dir), r(self.direction(&[c, s, 0.0])?))
            };
            self.add("IFCAXIS2PLACEMENT3D", vec![r(location), axis, ref_dir])?
        };
        self.add(
            "IFCLOCALPLACEMENT",
            vec![rel.map_or(Value::Null, r), r(axis)],
        )
    }

    fn representation(
        &mut self,
        ctx: EntityId,
        ident: &str,
        kind: &str,
        items: Vec<EntityId>,
    ) -> Result<EntityId, Error> {
        self.add(
            "IFCSHAPEREPRESENTATION",
            vec![
                r(ctx),
                Value::str(ident),
                Value::str(kind),
                Value::refs(items),
            ],
        )
    }

    fn product_shape(&mut self, reps: Vec<EntityId>) -> Result<EntityId, Error> {
        self.add(
            "IFCPRODUCTDEFINITIONSHAPE",
            vec![Value::Null, Value::Null, Value::refs(reps)],
        )
    }

    fn closed_polyline(&mut self, points: &[[f64; 2]]) -> Result<EntityId, Error> {
        let mut ids = Vec::with_capacity(points.len() + 1);
        for p in points {
            ids.push(self.point2(*p)?);
        }
        if let Some(&first) = ids.first() {
            ids.push(first);
        }
        self.add("IFCPOLYLINE", vec![Value::refs(ids)])
    }

    fn write_preamble(&mut self) -> Result<(), Error> {
        let ifc4 = self.ifc4();
        let person = self.add(
            "IFCPERSON",
            vec![
                Value::str("planner"),
                Value::str("Baumann"),
                Value::str("Jörg"),
                Value::Null,
                Value::Null,
                Value::Null,
                Value::Null,
                Value::Null,
            ],
        )?;
        let org = self.add(
            "IFCORGANIZATION",
            vec![
                Value::Null,
                Value::str("sitefleet"),
                Value::str("sample sites"),
                Value::Null,
                Value::Null,
            ],
        )?;
        let pao = self.add(
            "IFCPERSONANDORGANIZATION",
            vec![r(person), r(org), Value::Null],
        )?;
        let app = self.add(
            "IFCAPPLICATION",
            vec![
                r(org),
                // Fixed rather than the crate version, so a version bump leaves the samples as they are.
                Value::str("1.0"),
                Value::str("sitefleet sample generator"),
                Value::str("sitefleet-make-samples"),
            ],
        )?;
        self.owner = self.add(
            "IFCOWNERHISTORY",
            vec![
                r(pao),
                r(app),
                Value::e("READWRITE"),
                Value::e("NOCHANGE"),
                Value::Integer(CREATION_EPOCH),
                r(pao),
                r(app),
                Value::Integer(CREATION_EPOCH),
            ],
        )?;
        self.origin3 = self.point3([0.0; 3])?;
        self.origin2 = self.point2([0.0; 2])?;
        self.z_dir = self.direction(&[0.0, 0.0, 1.0])?;
        let x_dir = self.direction(&[1.0, 0.0, 0.0])?;
        self.identity3 = self.add(
            "IFCAXIS2PLACEMENT3D",
            vec![r(self.origin3), r(self.z_dir), r(x_dir)],
        )?;
        self.identity2 = self.add("IFCAXIS2PLACEMENT2D", vec![r(self.origin2), Value::Null])?;

        // Units.
        let si = |kind: &str, prefix: Option<&str>, name: &str| {
            vec![
                Value::Derived,
                Value::e(kind),
                prefix.map_or(Value::Null, Value::e),
                Value::e(name),
            ]
        };
        self.metre = self.add("IFCSIUNIT", si("LENGTHUNIT", None, "METRE"))?;
        let square_metre = self.add("IFCSIUNIT", si("AREAUNIT", None, "SQUARE_METRE"))?;
        let cubic_metre = self.add("IFCSIUNIT", si("VOLUMEUNIT", None, "CUBIC_METRE"))?;
        let radian = self.add("IFCSIUNIT", si("PLANEANGLEUNIT", None, "RADIAN"))?;
        let kilogram = self.add("IFCSIUNIT", si("MASSUNIT", Some("KILO"), "GRAM"))?;
        let second = self.add("IFCSIUNIT", si("TIMEUNIT", None, "SECOND"))?;
        let volt = self.add("IFCSIUNIT", si("ELECTRICVOLTAGEUNIT", None, "VOLT"))?;
        let mut units = vec![kilogram, second, volt];
        if self.site.feet {
            let conversion = |w: &mut Emitter,
                              exps: [i64; 7],
                              kind: &str,
                              name: &str,
                              measure: &str,
                              factor: f64,
                              base: EntityId| {
                let dims = w.add(
                    "IFCDIMENSIONALEXPONENTS",
                    exps.iter().map(|&e| Value::Integer(e)).collect(),
                )?;
                let m = w.add(
                    "IFCMEASUREWITHUNIT",
                    vec![Value::typed(measure, Value::Real(factor)), r(base)],
                )?;
                w.add(
                    "IFCCONVERSIONBASEDUNIT",
                    vec![r(dims), Value::e(kind), Value::str(name), r(m)],
                )
            };
            let foot = conversion(
                self,
                [1, 0, 0, 0, 0, 0, 0],
                "LENGTHUNIT",
                "FOOT",
                "IFCLENGTHMEASURE",
                0.3048,
                self.metre,
            )?;
            let sq_ft = conversion(
                self,
                [2, 0, 0, 0, 0, 0, 0],
                "AREAUNIT",
                "SQUARE_FOOT",
                "IFCAREAMEASURE",
                0.09290304,
                square_metre,
            )?;
            let cu_ft = conversion(
                self,
                [3, 0, 0, 0, 0, 0, 0],
                "VOLUMEUNIT",
                "CUBIC_FOOT",
                "IFCVOLUMEMEASURE",
                0.028316846592,
                cubic_metre,
            )?;
            let degree = conversion(
                self,
                [0; 7],
                "PLANEANGLEUNIT",
                "DEGREE",
                "IFCPLANEANGLEMEASURE",
                0.017453292519943295,
                radian,
            )?;
            units.splice(0..0, [foot, sq_ft, cu_ft, degree]);
        } else {
            units.splice(0..0, [self.metre, square_metre, cubic_metre, radian]);
        }
        let unit_assignment = self.add("IFCUNITASSIGNMENT", vec![Value::refs(units)])?;

        // Representation contexts: Model with Body, FootPrint and Axis sub-contexts.
        let north = self.direction(&[0.0, 1.0])?;
        self.model = self.add(
            "IFCGEOMETRICREPRESENTATIONCONTEXT",
            vec![
                Value::Null,
                Value::str("Model"),
                Value::Integer(3),
                Value::Real(1e-5),
                r(self.identity3),
                r(north),
            ],
        )?;
        let sub = |w: &mut Emitter, ident: &str, view: &str| {
            let model = w.model;
            w.add(
                "IFCGEOMETRICREPRESENTATIONSUBCONTEXT",
                vec![
                    Value::str(ident),
                    Value::str("Model"),
                    Value::Derived,
                    Value::Derived,
                    Value::Derived,
                    Value::Derived,
                    r(model),
                    Value::Null,
                    Value::e(view),
                    Value::Null,
                ],
            )
        };
        self.axis = sub(self, "Axis", "GRAPH_VIEW")?;
        self.body = sub(self, "Body", "MODEL_VIEW")?;
        self.footprint = sub(self, "FootPrint", "MODEL_VIEW")?;
        if let (true, Some(g)) = (ifc4, &self.site.georef) {
            let crs = self.add(
                "IFCPROJECTEDCRS",
                vec![
                    Value::str(g.crs),
                    Value::str("ETRS89 / UTM zone 32N"),
                    Value::str("ETRS89"),
                    Value::str("DHHN2016"),
                    Value::str("UTM"),
                    Value::str("32N"),
                    r(self.metre),
                ],
            )?;
            let a = g.rotation_deg.to_radians();
            let model = self.model;
            self.add(
                "IFCMAPCONVERSION",
                vec![
                    r(model),
                    r(crs),
                    Value::Real(g.eastings),
                    Value::Real(g.northings),
                    Value::Real(g.height),
                    Value::Real((a.cos() * 1e12).round() / 1e12),
                    Value::Real((a.sin() * 1e12).round() / 1e12),
                    Value::Real(1.0),
                ],
            )?;
        }
        let project = self.add(
            "IFCPROJECT",
            vec![
                self.gid("project"),
                r(self.owner),
                Value::str(self.site.project.0),
                Value::Null,
                Value::Null,
                Value::str(self.site.project.1),
                Value::str("Baustelleneinrichtung"),
                Value::refs([self.model]),
                r(unit_assignment),
            ],
        )?;
        self.project = project;
        Ok(())
    }

    fn write_site(&mut self) -> Result<(), Error> {
        let site = self.site;
        let [width, depth] = site.size;
        let site_placement = self.placement(None, site.origin, 0.0)?;
        let outline = [[0.0, 0.0], [width, 0.0], [width, depth], [0.0, depth]];
        let curve = self.closed_polyline(&outline)?;
        let mut reps =
            vec![self.representation(self.footprint, "FootPrint", "Curve2D", vec![curve])?];
        if !self.ifc4() {
            // Revit's IFC2X3 export puts the toposurface on the IfcSite itself.
            let surface = self.terrain_surface_model()?;
            reps.push(self.representation(self.body, "Body", "SurfaceModel", vec![surface])?);
        }
        let shape = self.product_shape(reps)?;
        let elevation = site.georef.as_ref().map_or(115.0, |g| g.height);
        let site_id = self.add(
            "IFCSITE",
            vec![
                self.gid("site"),
                r(self.owner),
                Value::str(site.site_name.0),
                Value::Null,
                Value::Null,
                r(site_placement),
                r(shape),
                Value::str(site.site_name.1),
                Value::e("ELEMENT"),
                Value::List([49, 0, 24, 840_000].map(Value::Integer).to_vec()),
                Value::List([8, 24, 13, 320_000].map(Value::Integer).to_vec()),
                Value::Real(self.len(elevation)),
                Value::Null,
                Value::Null,
            ],
        )?;
        let project = self.project;
        self.aggregate("project/site", project, vec![site_id])?;

        if self.ifc4() {
            let placement = self.placement(Some(site_placement), [0.0; 3], 0.0)?;
            let tin = self.terrain_face_set()?;
            let rep = self.representation(self.body, "Body", "Tessellation", vec![tin])?;
            let shape = self.product_shape(vec![rep])?;
            let terrain = self.add(
                "IFCGEOGRAPHICELEMENT",
                vec![
                    self.gid("terrain"),
                    r(self.owner),
                    Value::str("Gelände / Terrain"),
                    Value::str("existing ground, triangulated"),
                    Value::Null,
                    r(placement),
                    r(shape),
                    Value::Null,
                    Value::e("TERRAIN"),
                ],
            )?;
            self.contained.entry(site_id.0).or_default().push(terrain);
        }

        let building = match site.building {
            Some((name, origin)) => {
                let z = (site.terrain)(origin[0], origin[1]);
                let placement =
                    self.placement(Some(site_placement), [origin[0], origin[1], z], 0.0)?;
                let id = self.add(
                    "IFCBUILDING",
                    vec![
                        self.gid("building"),
                        r(self.owner),
                        Value::str(name),
                        Value::str("site huts and containers"),
                        Value::Null,
                        r(placement),
                        Value::Null,
                        Value::Null,
                        Value::e("ELEMENT"),
                        Value::Null,
                        Value::Null,
                        Value::Null,
                    ],
                )?;
                self.aggregate("site/building", site_id, vec![id])?;
                Some((id, placement, origin, z))
            }
            None => None,
        };

        for (index, e) in site.elements.iter().enumerate() {
            let (structure, rel_to, offset, base_z) = match (e.in_building, building) {
                (true, Some((id, placement, origin, z))) => (id, placement, origin, z),
                (true, None) => {
                    return Err(format!(
                        "{}: {} is in a building, but there is none",
                        site.file, e.name
                    )
                    .into());
                }
                (false, _) => (site_id, site_placement, [0.0, 0.0], 0.0),
            };
            let c = e.geom.center();
            let ground = (site.terrain)(c[0] + offset[0], c[1] + offset[1]);
            let id = self.write_element(e, index, rel_to, ground - base_z + e.z_offset)?;
            self.contained.entry(structure.0).or_default().push(id);
            for (pset, props) in &e.psets {
                if !self.ifc4() && *pset == "Pset_SpatialZoneCommon" {
                    // IFC2X3 has no spatial zones: the zone is a proxy, and so is its common set.
                    let reference: Vec<_> = props
                        .iter()
                        .filter(|(n, _)| *n == "Reference")
                        .cloned()
                        .collect();
                    self.write_pset(&e.name, id, "Pset_BuildingElementProxyCommon", &reference)?;
                } else {
                    self.write_pset(&e.name, id, pset, props)?;
                }
            }
            if let Some((code, title)) = e.uniclass {
                self.classified
                    .entry(code)
                    .or_insert((title, Vec::new()))
                    .1
                    .push(id);
            }
            if let Some(material) = e.material {
                self.materials.entry(material).or_default().push(id);
            }
        }
        self.write_relations()
    }

    fn aggregate(
        &mut self,
        label: &str,
        whole: EntityId,
        parts: Vec<EntityId>,
    ) -> Result<EntityId, Error> {
        self.add(
            "IFCRELAGGREGATES",
            vec![
                self.gid(&format!("rel/aggregates/{label}")),
                r(self.owner),
                Value::Null,
                Value::Null,
                r(whole),
                Value::refs(parts),
            ],
        )
    }

    /// The terrain vertex grid in site-local metres, row by row from the south.
    fn terrain_grid(&self) -> Result<(usize, usize, Vec<[f64; 3]>), Error> {
        let step = self.site.terrain_step;
        let [width, depth] = self.site.size;
        let (nx, ny) = (
            (width / step).round() as usize,
            (depth / step).round() as usize,
        );
        if (nx as f64 * step - width).abs() > 1e-9 || (ny as f64 * step - depth).abs() > 1e-9 {
            return Err(format!(
                "{}: terrain step {step} does not divide the site size",
                self.site.file
            )
            .into());
        }
        let mut points = Vec::with_capacity((nx + 1) * (ny + 1));
        for j in 0..=ny {
            for i in 0..=nx {
                let (x, y) = (i as f64 * step, j as f64 * step);
                let z = ((self.site.terrain)(x, y) * 1000.0).round() / 1000.0;
                points.push([x, y, z]);
            }
        }
        Ok((nx, ny, points))
    }

    /// Triangles (0-based vertex indices, counter-clockwise seen from above) of the grid.
    fn terrain_triangles(nx: usize, ny: usize) -> Vec<[usize; 3]> {
        let mut triangles = Vec::with_capacity(2 * nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let a = j * (nx + 1) + i;
                let (b, c, d) = (a + 1, a + nx + 2, a + nx + 1);
                triangles.push([a, b, c]);
                triangles.push([a, c, d]);
            }
        }
        triangles
    }

    fn terrain_face_set(&mut self) -> Result<EntityId, Error> {
        let (nx, ny, points) = self.terrain_grid()?;
        let coords = points
            .iter()
            .map(|p| Value::reals(p.map(|c| self.len(c))))
            .collect();
        let list = self.add("IFCCARTESIANPOINTLIST3D", vec![Value::List(coords)])?;
        let index = Emitter::terrain_triangles(nx, ny)
            .iter()
            .map(|t| Value::List(t.iter().map(|&v| Value::Integer(v as i64 + 1)).collect()))
            .collect();
        self.add(
            "IFCTRIANGULATEDFACESET",
            vec![
                r(list),
                Value::Null,
                Value::Bool(false),
                Value::List(index),
                Value::Null,
            ],
        )
    }

    fn terrain_surface_model(&mut self) -> Result<EntityId, Error> {
        let (nx, ny, points) = self.terrain_grid()?;
        let mut ids = Vec::with_capacity(points.len());
        for p in &points {
            ids.push(self.point3(*p)?);
        }
        let mut faces = Vec::new();
        for t in Emitter::terrain_triangles(nx, ny) {
            let lp = self.add("IFCPOLYLOOP", vec![Value::refs(t.map(|v| ids[v]))])?;
            let bound = self.add("IFCFACEOUTERBOUND", vec![r(lp), Value::Bool(true)])?;
            faces.push(self.add("IFCFACE", vec![Value::refs([bound])])?);
        }
        let shell = self.add("IFCOPENSHELL", vec![Value::refs(faces)])?;
        self.add("IFCSHELLBASEDSURFACEMODEL", vec![Value::refs([shell])])
    }

    fn extrusion(&mut self, profile: EntityId, height: f64) -> Result<EntityId, Error> {
        let h = self.len(height);
        self.add(
            "IFCEXTRUDEDAREASOLID",
            vec![r(profile), r(self.identity3), r(self.z_dir), Value::Real(h)],
        )
    }

    fn rectangle(&mut self, position: EntityId, size: [f64; 2]) -> Result<EntityId, Error> {
        let (x, y) = (self.len(size[0]), self.len(size[1]));
        self.add(
            "IFCRECTANGLEPROFILEDEF",
            vec![
                Value::e("AREA"),
                Value::Null,
                r(position),
                Value::Real(x),
                Value::Real(y),
            ],
        )
    }

    fn write_element(
        &mut self,
        e: &Element,
        index: usize,
        rel_to: EntityId,
        z: f64,
    ) -> Result<EntityId, Error> {
        let (placement, reps) = match &e.geom {
            Geom::Box {
                center,
                size,
                height,
                rotation_deg,
            } => {
                let placement =
                    self.placement(Some(rel_to), [center[0], center[1], z], *rotation_deg)?;
                let identity2 = self.identity2;
                let profile = self.rectangle(identity2, *size)?;
                let solid = self.extrusion(profile, *height)?;
                (
                    placement,
                    vec![self.representation(self.body, "Body", "SweptSolid", vec![solid])?],
                )
            }
            Geom::Area { points, height } => {
                let placement = self.placement(Some(rel_to), [0.0, 0.0, z], 0.0)?;
                let outline = self.closed_polyline(points)?;
                let profile = self.add(
                    "IFCARBITRARYCLOSEDPROFILEDEF",
                    vec![Value::e("AREA"), Value::Null, r(outline)],
                )?;
                let solid = self.extrusion(profile, *height)?;
                let body = self.representation(self.body, "Body", "SweptSolid", vec![solid])?;
                let mut reps = vec![body];
                if matches!(e.class, Class::Zone(_)) {
                    let curve = self.closed_polyline(points)?;
                    reps.push(self.representation(
                        self.footprint,
                        "FootPrint",
                        "Curve2D",
                        vec![curve],
                    )?);
                }
                (placement, reps)
            }
            Geom::Line {
                points,
                height,
                thickness,
            } => {
                let placement = self.placement(Some(rel_to), [0.0, 0.0, z], 0.0)?;
                let mut vertices = Vec::with_capacity(points.len());
                for p in points {
                    vertices.push(self.point2(*p)?);
                }
                let line = self.add("IFCPOLYLINE", vec![Value::refs(vertices)])?;
                let axis = self.representation(self.axis, "Axis", "Curve2D", vec![line])?;
                let mut solids = Vec::with_capacity(points.len());
                for pair in points.windows(2) {
                    let (a, b) = (pair[0], pair[1]);
                    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                    let length = dx.hypot(dy);
                    let mid = self.point2([(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0])?;
                    let dir = self.direction(&[dx / length, dy / length])?;
                    let position = self.add("IFCAXIS2PLACEMENT2D", vec![r(mid), r(dir)])?;
                    let profile = self.rectangle(position, [length, *thickness])?;
                    solids.push(self.extrusion(profile, *height)?);
                }
                let body = self.representation(self.body, "Body", "SweptSolid", solids)?;
                (placement, vec![axis, body])
            }
        };
        let shape = self.product_shape(reps)?;
        let name = written_name(self.site, e, index);
        let tag = Value::str(element_tag(e, index));
        let object_type = e
            .object_type
            .map_or_else(|| Value::str(family(e.class)), Value::str);
        let mut attrs = vec![
            Value::from(element_global_id(self.site.model, &e.name)),
            r(self.owner),
            Value::str(name),
            Value::Null,
            object_type,
            r(placement),
            r(shape),
        ];
        if !self.ifc4() {
            attrs[3] = Value::opt_str(e.long_name);
            attrs.extend([tag, Value::e("ELEMENT")]);
            return self.add("IFCBUILDINGELEMENTPROXY", attrs);
        }
        let (keyword, tail) = match e.class {
            Class::Proxy => (
                "IFCBUILDINGELEMENTPROXY",
                vec![tag, Value::e("USERDEFINED")],
            ),
            Class::Zone(kind) => (
                "IFCSPATIALZONE",
                vec![Value::opt_str(e.long_name), Value::e(kind)],
            ),
            Class::Slab => ("IFCSLAB", vec![tag, Value::e("USERDEFINED")]),
            Class::Railing => ("IFCRAILING", vec![tag, Value::e("USERDEFINED")]),
            Class::Wall => ("IFCWALL", vec![tag, Value::e("MOVABLE")]),
            Class::Gate => {
                let (height, width) = match &e.geom {
                    Geom::Box { size, height, .. } => (*height, size[0]),
                    _ => {
                        return Err(
                            format!("{}: gate {} must be a box", self.site.file, e.name).into()
                        );
                    }
                };
                let tail = vec![
                    tag,
                    Value::Real(self.len(height)),
                    Value::Real(self.len(width)),
                    Value::e("GATE"),
                    Value::e("SLIDING_TO_LEFT"),
                    Value::Null,
                ];
                ("IFCDOOR", tail)
            }
            Class::Transformer => ("IFCTRANSFORMER", vec![tag, Value::e("VOLTAGE")]),
            Class::Transport => ("IFCTRANSPORTELEMENT", vec![tag, Value::e("USERDEFINED")]),
        };
        if !matches!(e.class, Class::Zone(_)) {
            attrs[3] = Value::opt_str(e.long_name);
        }
        attrs.extend(tail);
        self.add(keyword, attrs)
    }

    fn write_pset(
        &mut self,
        element: &str,
        id: EntityId,
        pset: &str,
        props: &[(&str, Prop)],
    ) -> Result<(), Error> {
        if props.is_empty() {
            return Err(format!(
                "{}: property set {pset} of {element} is empty",
                self.site.file
            )
            .into());
        }
        let mut ids = Vec::with_capacity(props.len());
        for (name, prop) in props {
            let value = match prop {
                Prop::Length(m) => {
                    Value::typed("IFCPOSITIVELENGTHMEASURE", Value::Real(self.len(*m)))
                }
                Prop::Label(s) => Value::typed("IFCLABEL", Value::str(*s)),
                Prop::Text(s) => Value::typed("IFCTEXT", Value::str(*s)),
                Prop::Identifier(s) => Value::typed("IFCIDENTIFIER", Value::str(*s)),
                Prop::Bool(b) => Value::typed("IFCBOOLEAN", Value::Bool(*b)),
                Prop::Mass(kg) => Value::typed("IFCMASSMEASURE", Value::Real(*kg)),
                Prop::Voltage(v) => Value::typed("IFCELECTRICVOLTAGEMEASURE", Value::Real(*v)),
            };
            ids.push(self.add(
                "IFCPROPERTYSINGLEVALUE",
                vec![Value::str(*name), Value::Null, value, Value::Null],
            )?);
        }
        let set = self.add(
            "IFCPROPERTYSET",
            vec![
                self.gid(&format!("pset/{element}/{pset}")),
                r(self.owner),
                Value::str(pset),
                Value::Null,
                Value::refs(ids),
            ],
        )?;
        self.add(
            "IFCRELDEFINESBYPROPERTIES",
            vec![
                self.gid(&format!("rel/pset/{element}/{pset}")),
                r(self.owner),
                Value::Null,
                Value::Null,
                Value::refs([id]),
                r(set),
            ],
        )?;
        Ok(())
    }

    fn write_relations(&mut self) -> Result<(), Error> {
        for (structure, elements) in std::mem::take(&mut self.contained) {
            self.add(
                "IFCRELCONTAINEDINSPATIALSTRUCTURE",
                vec![
                    self.gid(&format!("rel/contained/{structure}")),
                    r(self.owner),
                    Value::Null,
                    Value::Null,
                    Value::refs(elements),
                    Value::Ref(EntityId(structure)),
                ],
            )?;
        }
        let classified = std::mem::take(&mut self.classified);
        if !classified.is_empty() {
            let attrs = if self.ifc4() {
                vec![
                    Value::str("NBS"),
                    Value::str("2015"),
                    Value::Null,
                    Value::str("Uniclass 2015"),
                    Value::Null,
                    Value::str("https://www.thenbs.com/our-tools/uniclass"),
                    Value::Null,
                ]
            } else {
                vec![
                    Value::str("NBS"),
                    Value::str("2015"),
                    Value::Null,
                    Value::str("Uniclass 2015"),
                ]
            };
            let system = self.add("IFCCLASSIFICATION", attrs)?;
            for (code, (title, elements)) in classified {
                let mut attrs = vec![Value::Null, Value::str(code), Value::str(title), r(system)];
                if self.ifc4() {
                    attrs.extend([Value::Null, Value::Null]);
                }
                let reference = self.add("IFCCLASSIFICATIONREFERENCE", attrs)?;
                self.add(
                    "IFCRELASSOCIATESCLASSIFICATION",
                    vec![
                        self.gid(&format!("rel/classification/{code}")),
                        r(self.owner),
                        Value::str("Uniclass 2015"),
                        Value::Null,
                        Value::refs(elements),
                        r(reference),
                    ],
                )?;
            }
        }
        for (name, elements) in std::mem::take(&mut self.materials) {
            let attrs = if self.ifc4() {
                vec![Value::str(name), Value::Null, Value::Null]
            } else {
                vec![Value::str(name)]
            };
            let material = self.add("IFCMATERIAL", attrs)?;
            self.add(
                "IFCRELASSOCIATESMATERIAL",
                vec![
                    self.gid(&format!("rel/material/{name}")),
                    r(self.owner),
                    Value::Null,
                    Value::Null,
                    Value::refs(elements),
                    r(material),
                ],
            )?;
        }
        Ok(())
    }
}

/// The Revit family an element of this class would come from in the IFC2X3 export.
fn family(class: Class) -> &'static str {
    match class {
        Class::Proxy => "Site Element",
        Class::Zone(_) => "Site Zone",
        Class::Slab => "Road",
        Class::Railing | Class::Wall => "Fence",
        Class::Gate => "Gate",
        Class::Transformer => "Transformer",
        Class::Transport => "Tower Crane",
    }
}

/// The element's tag: its authored one, else a Revit-like element id from its position.
fn element_tag(e: &Element, index: usize) -> String {
    e.tag
        .map_or_else(|| (401_000 + index).to_string(), str::to_owned)
}

/// The Revit-style name of element `index` of `site`: IFC4 samples keep the authored name; the
/// IFC2X3 export names every proxy `Family:Type:ElementId` unless it already has that form.
pub fn written_name(site: &Site, e: &Element, index: usize) -> String {
    if site.schema == Schema::Ifc4 || e.keep_name || e.name.contains(':') {
        return e.name.clone();
    }
    let family = e.object_type.unwrap_or_else(|| family(e.class));
    format!("{family}:{}:{}", e.name, element_tag(e, index))
}
