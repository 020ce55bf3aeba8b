//! IFC write-back: the plan as property sets and a 4D schedule, appended to the original model.
//!
//! [`write_back`] appends, inside the DATA section of the original file (whose bytes all stay as
//! they were, see [`crate::ifc::write::append_to_data_section`]):
//! - `SiteFleet_Plan` on the IfcSite (or the IfcProject when there is no site): cell size, machines
//!   planned and held back, sum of costs, makespan, solver, optimality, planning time;
//! - `SiteFleet_Logistics` on each logistic element: visits, waiting time, peak queue;
//! - for IFC4 and IFC4X3, the 4D schedule: an IfcWorkSchedule declared to the project
//!   (IfcRelDeclares), one IfcConstructionEquipmentResource per machine, a summary IfcTask per
//!   machine nesting (IfcRelNests) one MOVE task per trip, IfcTaskTime with ScheduleStart,
//!   ScheduleFinish, ScheduleDuration and DataOrigin SIMULATED, IfcRelAssignsToControl (schedule →
//!   summary tasks), IfcRelAssignsToProcess (machine → its trips) and IfcRelAssignsToProduct
//!   (trip → the logistic elements it serves), and an IfcWorkCalendar (round the clock) that
//!   controls the tasks, which schedule exporters such as ifc4d's P6 need.
//!
//! IFC2X3 gets the property sets only: its schedule entities (IfcScheduleTimeControl with
//! IfcDateTimeSelect entities, IfcRelAssignsTasks) are not written yet, and the output says so in
//! `SiteFleet_Plan.ScheduleNote`.
//!
//! Times: a task starts at `project_start + start_s` and finishes at `project_start + finish_s`,
//! both rounded to whole seconds (site machines are not scheduled below a second), written as
//! local IfcDateTime `YYYY-MM-DDThh:mm:ss`; ScheduleDuration is the ISO 8601 duration between them.
//!
//! Invariants: the same inputs give the same bytes (GlobalIds are derived from the original file's
//! content and each entity's role); new ids start above the original's highest id; every length
//! is written in the model's own length unit.

use std::path::Path;

use time::PrimitiveDateTime;

use super::{ExportError, write_atomic};
use crate::ifc::write::{DataWriter, GlobalId, Value, WriteError, append_to_data_section};
use crate::ifc::{EntityId, Schema};

/// What the write-back needs to know about the original model.
#[derive(Clone, Debug)]
pub struct TargetModel<'a> {
    /// The original file's bytes, copied unchanged into the output.
    pub bytes: &'a [u8],
    /// The schema family of FILE_SCHEMA.
    pub schema: Schema,
    /// The highest `#id` in the original; new entities start above it.
    pub max_id: u32,
    /// Metres per model length unit (0.001 for a millimetre model, 0.3048 for feet).
    pub metres_per_unit: f64,
    /// The IfcProject.
    pub project: EntityId,
    /// The IfcOwnerHistory to reuse (mandatory on every IfcRoot in IFC2X3).
    pub owner_history: Option<EntityId>,
    /// The IfcSite that receives `SiteFleet_Plan`; the project does when there is none.
    pub site: Option<EntityId>,
}

/// The plan and its timetable, in the terms the write-back needs.
#[derive(Clone, Debug)]
pub struct Schedule {
    /// The work schedule's name, e.g. `sitefleet machine plan`.
    pub name: String,
    /// Local time zero of the schedule (the fleet file's `project_start`).
    pub project_start: PrimitiveDateTime,
    /// The numbers for `SiteFleet_Plan`.
    pub facts: PlanFacts,
    /// Every planned machine with its trips.
    pub machines: Vec<MachineRun>,
    /// Every logistic element with its use, for `SiteFleet_Logistics`.
    pub logistics: Vec<LogisticUse>,
}

/// Plan-level numbers written to `SiteFleet_Plan`.
#[derive(Clone, Debug)]
pub struct PlanFacts {
    /// Grid cell size, metres.
    pub cell_size_m: f64,
    /// Machines with a planned path.
    pub machines_planned: u32,
    /// Machines held back (real-time mode) or left out.
    pub machines_held_back: u32,
    /// Sum of the machines' path costs.
    pub sum_of_costs: f64,
    /// Steps until the last machine arrives.
    pub makespan_steps: u32,
    /// The solver and its settings, e.g. `CBS (optimal)`.
    pub solver: String,
    /// Whether the plan is proven optimal.
    pub optimal: bool,
    /// Wall-clock planning time, seconds.
    pub planning_seconds: f64,
}

/// One machine and its trips.
#[derive(Clone, Debug)]
pub struct MachineRun {
    /// The fleet file's machine id, e.g. `EX-01`.
    pub id: String,
    /// The machine kind, e.g. `excavator`.
    pub kind: String,
    /// The trips in time order.
    pub trips: Vec<Trip>,
}

/// One trip of a machine between two logistic points.
#[derive(Clone, Debug)]
pub struct Trip {
    /// Where the trip starts, e.g. `Parking`.
    pub from: String,
    /// Where it ends, e.g. `Unloading Zone A`.
    pub to: String,
    /// Start, seconds after the project start.
    pub start_s: f64,
    /// Finish (final arrival), seconds after the project start.
    pub finish_s: f64,
    /// The logistic elements the trip serves (its origin and destination elements).
    pub serves: Vec<EntityId>,
}

/// How a logistic element was used by the plan.
#[derive(Clone, Debug)]
pub struct LogisticUse {
    /// The element (zone, store, crane, gate).
    pub element: EntityId,
    /// Trips that start or end there.
    pub visits: u32,
    /// Total time machines spent waiting in its cells, seconds.
    pub waiting_s: f64,
    /// Most machines in its cells at one time.
    pub peak_queue: u32,
}

/// Appends the plan to `model` and writes the result to `out` atomically. Returns how many
/// entities were appended.
///
/// # Errors
/// [`ExportError::Invalid`] when a time is negative or not finite, a trip finishes before it
/// starts, or the original has no DATA section; [`ExportError::Io`] when `out` cannot be written.
pub fn write_back(
    out: &Path,
    model: &TargetModel<'_>,
    schedule: &Schedule,
) -> Result<usize, ExportError> {
    let invalid = |reason: String| ExportError::Invalid {
        path: out.to_path_buf(),
        reason,
    };
    check_schedule(schedule).map_err(invalid)?;
    let mut writer = Writer::new(model);
    writer
        .plan_pset(schedule)
        .map_err(|e| invalid(e.to_string()))?;
    writer
        .logistics_psets(schedule)
        .map_err(|e| invalid(e.to_string()))?;
    if model.schema != Schema::Ifc2x3 {
        writer
            .work_schedule(schedule)
            .map_err(|e| invalid(e.to_string()))?;
    }
    let bytes =
        append_to_data_section(model.bytes, &writer.data).map_err(|e| invalid(e.to_string()))?;
    write_atomic(out, &bytes)?;
    Ok(writer.data.len())
}

fn check_schedule(schedule: &Schedule) -> Result<(), String> {
    for machine in &schedule.machines {
        for trip in &machine.trips {
            let ok = trip.start_s.is_finite() && trip.finish_s.is_finite() && trip.start_s >= 0.0;
            if !ok || trip.finish_s < trip.start_s {
                return Err(format!(
                    "machine {} trip {} → {}: times {} s → {} s are not a forward, finite interval",
                    machine.id, trip.from, trip.to, trip.start_s, trip.finish_s
                ));
            }
        }
    }
    Ok(())
}

/// Appends entities with GlobalIds derived from the original file and a running role counter.
struct Writer<'a> {
    model: &'a TargetModel<'a>,
    data: DataWriter,
    seed: u64,
    n_roots: u64,
}

impl<'a> Writer<'a> {
    fn new(model: &'a TargetModel<'a>) -> Writer<'a> {
        // FNV-1a of the original: different models never share our GlobalIds.
        let seed = model.bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
        });
        Writer {
            model,
            data: DataWriter::starting_after(model.max_id),
            seed,
            n_roots: 0,
        }
    }

    /// The first attributes of every IfcRoot: GlobalId, OwnerHistory, Name, Description.
    fn root(&mut self, name: &str, description: Option<&str>) -> Vec<Value> {
        self.n_roots += 1;
        let seed = format!("sitefleet {:016x} {}", self.seed, self.n_roots);
        vec![
            GlobalId::from_seed(seed.as_bytes()).into(),
            self.model.owner_history.map_or(Value::Null, Value::Ref),
            Value::str(name),
            Value::opt_str(description),
        ]
    }

    fn add(&mut self, keyword: &str, attributes: Vec<Value>) -> Result<EntityId, WriteError> {
        self.data.add(keyword, attributes)
    }

    fn property(&mut self, name: &str, value: Value) -> Result<EntityId, WriteError> {
        self.add(
            "IFCPROPERTYSINGLEVALUE",
            vec![Value::str(name), Value::Null, value, Value::Null],
        )
    }

    fn pset(
        &mut self,
        name: &str,
        on: &[EntityId],
        properties: Vec<(&str, Value)>,
    ) -> Result<(), WriteError> {
        let mut ids = Vec::with_capacity(properties.len());
        for (property, value) in properties {
            ids.push(self.property(property, value)?);
        }
        let mut attributes = self.root(name, None);
        attributes.push(Value::refs(ids));
        let pset = self.add("IFCPROPERTYSET", attributes)?;
        let mut rel = self.root(&format!("{name} assignment"), None);
        rel.push(Value::refs(on.iter().copied()));
        rel.push(Value::Ref(pset));
        self.add("IFCRELDEFINESBYPROPERTIES", rel)?;
        Ok(())
    }

    fn plan_pset(&mut self, schedule: &Schedule) -> Result<(), WriteError> {
        let facts = &schedule.facts;
        let length = |metres: f64| {
            Value::typed(
                "IFCPOSITIVELENGTHMEASURE",
                Value::Real(metres / self.model.metres_per_unit),
            )
        };
        let mut properties = vec![
            ("CellSize", length(facts.cell_size_m)),
            ("MachinesPlanned", integer(facts.machines_planned)),
            ("MachinesHeldBack", integer(facts.machines_held_back)),
            (
                "SumOfCosts",
                Value::typed("IFCREAL", Value::Real(facts.sum_of_costs)),
            ),
            ("MakespanSteps", integer(facts.makespan_steps)),
            ("Solver", label(&facts.solver)),
            (
                "Optimal",
                Value::typed("IFCBOOLEAN", Value::Bool(facts.optimal)),
            ),
            (
                "PlanningTime",
                Value::typed("IFCTIMEMEASURE", Value::Real(facts.planning_seconds)),
            ),
            (
                "ProjectStart",
                label(&ifc_date_time(schedule.project_start, 0.0)),
            ),
        ];
        if self.model.schema == Schema::Ifc2x3 {
            properties.push((
                "ScheduleNote",
                Value::typed(
                    "IFCTEXT",
                    Value::str("IFC2X3 model: the 4D schedule is in schedule.csv/.json/.xml, not in this file"),
                ),
            ));
        }
        let target = self.model.site.unwrap_or(self.model.project);
        self.pset("SiteFleet_Plan", &[target], properties)
    }

    fn logistics_psets(&mut self, schedule: &Schedule) -> Result<(), WriteError> {
        for usage in &schedule.logistics {
            self.pset(
                "SiteFleet_Logistics",
                &[usage.element],
                vec![
                    ("Visits", integer(usage.visits)),
                    (
                        "WaitingTime",
                        Value::typed("IFCTIMEMEASURE", Value::Real(usage.waiting_s)),
                    ),
                    ("PeakQueue", integer(usage.peak_queue)),
                ],
            )?;
        }
        Ok(())
    }

    fn work_schedule(&mut self, schedule: &Schedule) -> Result<(), WriteError> {
        let start = schedule.project_start;
        let last_finish = schedule
            .machines
            .iter()
            .flat_map(|m| &m.trips)
            .map(|t| t.finish_s)
            .fold(0.0, f64::max);
        // IfcWorkSchedule: IfcControl (Identification) + IfcWorkControl + PredefinedType.
        let mut attributes = self.root(
            &schedule.name,
            Some("Machine movements planned by sitefleet"),
        );
        attributes.extend([
            Value::Null,                                   // ObjectType
            Value::str("SF-PLAN"),                         // Identification
            Value::str(ifc_date_time(start, 0.0)),         // CreationDate
            Value::Null,                                   // Creators
            Value::str("Conflict-free machine movements"), // Purpose
            Value::Null,                                   // Duration
            Value::Null,                                   // TotalFloat
            Value::str(ifc_date_time(start, 0.0)),         // StartTime
            Value::str(ifc_date_time(start, last_finish)), // FinishTime
            Value::e("PLANNED"),
        ]);
        let work_schedule = self.add("IFCWORKSCHEDULE", attributes)?;
        let calendar = self.calendar(start, last_finish)?;
        let mut declares = self.root("sitefleet schedule", None);
        declares.extend([
            Value::Ref(self.model.project),
            Value::refs([work_schedule, calendar]),
        ]);
        self.add("IFCRELDECLARES", declares)?;

        let mut summaries = Vec::new();
        let mut resources = Vec::new();
        for machine in &schedule.machines {
            let resource = self.resource(machine)?;
            resources.push(resource);
            let first = machine
                .trips
                .iter()
                .map(|t| t.start_s)
                .fold(f64::INFINITY, f64::min);
            let first = if first.is_finite() { first } else { 0.0 };
            let last = machine
                .trips
                .iter()
                .map(|t| t.finish_s)
                .fold(first, f64::max);
            let summary = self.task(
                &format!("{} ({})", machine.id, machine.kind),
                &machine.id,
                "LOGISTIC",
                start,
                (first, last),
            )?;
            summaries.push(summary);
            let mut trips = Vec::new();
            for (index, trip) in machine.trips.iter().enumerate() {
                let name = format!("{}: {} → {}", machine.id, trip.from, trip.to);
                let id = format!("{}.{}", machine.id, index + 1);
                let task = self.task(&name, &id, "MOVE", start, (trip.start_s, trip.finish_s))?;
                trips.push(task);
                if !trip.serves.is_empty() {
                    for &element in &trip.serves {
                        let mut rel = self.root(&format!("{id} serves"), None);
                        rel.extend([Value::refs([task]), Value::Null, Value::Ref(element)]);
                        self.add("IFCRELASSIGNSTOPRODUCT", rel)?;
                    }
                }
                let mut uses = self.root(&format!("{id} machine"), None);
                uses.extend([
                    Value::refs([resource]),
                    Value::Null,
                    Value::Ref(task),
                    Value::Null,
                ]);
                self.add("IFCRELASSIGNSTOPROCESS", uses)?;
            }
            if !trips.is_empty() {
                let mut nests = self.root(&format!("{} trips", machine.id), None);
                nests.extend([Value::Ref(summary), Value::refs(trips)]);
                self.add("IFCRELNESTS", nests)?;
            }
        }
        if !summaries.is_empty() {
            for (name, control) in [
                ("sitefleet schedule tasks", work_schedule),
                ("sitefleet calendar tasks", calendar),
            ] {
                let mut rel = self.root(name, None);
                rel.extend([
                    Value::refs(summaries.iter().copied()),
                    Value::Null,
                    Value::Ref(control),
                ]);
                self.add("IFCRELASSIGNSTOCONTROL", rel)?;
            }
        }
        if !resources.is_empty() {
            let mut declares = self.root("sitefleet machines", None);
            declares.extend([Value::Ref(self.model.project), Value::refs(resources)]);
            self.add("IFCRELDECLARES", declares)?;
        }
        Ok(())
    }

    /// The machines work around the clock in the simulation: one weekly pattern, every day,
    /// 00:00–23:59:59, valid over the schedule's dates. Exporters such as ifc4d's P6 need one.
    fn calendar(
        &mut self,
        start: PrimitiveDateTime,
        last_finish_s: f64,
    ) -> Result<EntityId, WriteError> {
        let period = self.add(
            "IFCTIMEPERIOD",
            vec![Value::str("00:00:00"), Value::str("23:59:59")],
        )?;
        let pattern = self.add(
            "IFCRECURRENCEPATTERN",
            vec![
                Value::e("WEEKLY"),
                Value::Null,
                Value::List((1..=7).map(Value::Integer).collect()),
                Value::Null,
                Value::Null,
                Value::Null,
                Value::Null,
                Value::refs([period]),
            ],
        )?;
        let first_day = ifc_date_time(start, 0.0)[..10].to_string();
        let last_day = ifc_date_time(start, last_finish_s)[..10].to_string();
        let work_time = self.add(
            "IFCWORKTIME",
            vec![
                Value::str("Around the clock"),
                Value::Null,
                Value::Null,
                Value::Ref(pattern),
                Value::str(first_day),
                Value::str(last_day),
            ],
        )?;
        let mut attributes = self.root("sitefleet machine hours", None);
        attributes.extend([
            Value::Null,              // ObjectType
            Value::str("SF-CAL"),     // Identification
            Value::refs([work_time]), // WorkingTimes
            Value::Null,              // ExceptionTimes
            Value::e("NOTDEFINED"),
        ]);
        self.add("IFCWORKCALENDAR", attributes)
    }

    fn resource(&mut self, machine: &MachineRun) -> Result<EntityId, WriteError> {
        let (predefined, object_type) = equipment_type(&machine.kind);
        let mut attributes = self.root(&machine.id, Some(&machine.kind));
        attributes.extend([
            object_type.map_or(Value::Null, Value::str), // ObjectType
            Value::str(&machine.id),                     // Identification
            Value::Null,                                 // LongDescription
            Value::Null,                                 // Usage
            Value::Null,                                 // BaseCosts
            Value::Null,                                 // BaseQuantity
            Value::e(predefined),
        ]);
        self.add("IFCCONSTRUCTIONEQUIPMENTRESOURCE", attributes)
    }

    fn task(
        &mut self,
        name: &str,
        identification: &str,
        predefined: &str,
        start: PrimitiveDateTime,
        (from_s, to_s): (f64, f64),
    ) -> Result<EntityId, WriteError> {
        let (from_s, to_s) = (from_s.round(), to_s.round());
        let time = self.add(
            "IFCTASKTIME",
            vec![
                Value::Null,                              // Name
                Value::e("SIMULATED"),                    // DataOrigin
                Value::Null,                              // UserDefinedDataOrigin
                Value::e("ELAPSEDTIME"),                  // DurationType
                Value::str(iso_duration(to_s - from_s)),  // ScheduleDuration
                Value::str(ifc_date_time(start, from_s)), // ScheduleStart
                Value::str(ifc_date_time(start, to_s)),   // ScheduleFinish
            ]
            .into_iter()
            .chain(std::iter::repeat_n(Value::Null, 13)) // EarlyStart … Completion
            .collect(),
        )?;
        let mut attributes = self.root(name, None);
        attributes.extend([
            Value::Null,                // ObjectType
            Value::str(identification), // Identification
            Value::Null,                // LongDescription
            Value::Null,                // Status
            Value::Null,                // WorkMethod
            Value::Bool(false),         // IsMilestone
            Value::Null,                // Priority
            Value::Ref(time),           // TaskTime
            Value::e(predefined),
        ]);
        self.add("IFCTASK", attributes)
    }
}

fn integer(value: u32) -> Value {
    Value::typed("IFCINTEGER", Value::Integer(i64::from(value)))
}

fn label(text: &str) -> Value {
    Value::typed("IFCLABEL", Value::str(text))
}

/// IfcConstructionEquipmentResourceTypeEnum for a fleet-file machine kind, and the ObjectType
/// that USERDEFINED requires.
fn equipment_type(kind: &str) -> (&'static str, Option<&str>) {
    let k = kind.to_ascii_lowercase();
    let has = |words: &[&str]| words.iter().any(|w| k.contains(w));
    if has(&["excavator", "loader", "dozer", "grader", "scraper"]) {
        ("EARTHMOVING", None)
    } else if has(&["truck", "dumper", "mixer", "transport", "lorry", "trailer"]) {
        ("TRANSPORTING", None)
    } else if has(&["crane", "telehandler", "lift"]) {
        ("ERECTING", None)
    } else if has(&["paver", "roller", "compactor"]) {
        ("PAVING", None)
    } else if has(&["pump"]) {
        ("PUMPING", None)
    } else {
        ("USERDEFINED", Some(kind))
    }
}

/// `start + seconds` as a local IfcDateTime, `YYYY-MM-DDThh:mm:ss` (whole seconds).
fn ifc_date_time(start: PrimitiveDateTime, seconds: f64) -> String {
    // Whole seconds carry no fraction, so the timetable's clock gives exactly this form.
    super::timetable::local_time(start, seconds.round())
}

/// Whole seconds as an ISO 8601 duration with day, hour, minute and second parts, e.g. `PT1H2M3S`.
fn iso_duration(seconds: f64) -> String {
    let total = seconds.round().max(0.0) as u64;
    let (days, rest) = (total / 86_400, total % 86_400);
    let (hours, minutes, secs) = (rest / 3600, rest % 3600 / 60, rest % 60);
    let mut out = String::from("P");
    if days > 0 {
        out.push_str(&format!("{days}D"));
    }
    if rest > 0 || days == 0 {
        out.push('T');
        if hours > 0 {
            out.push_str(&format!("{hours}H"));
        }
        if minutes > 0 {
            out.push_str(&format!("{minutes}M"));
        }
        if secs > 0 || rest == 0 {
            out.push_str(&format!("{secs}S"));
        }
    }
    out
}

#[cfg(test)]
mod tests;
