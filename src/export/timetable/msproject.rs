//! `schedule.xml`: the timetable as Microsoft Project XML (MSPDI), the exchange format that
//! Navisworks TimeLiner, Synchro and ifc4d's `msp2ifc` import.
//!
//! Layout: one summary task per machine (outline level 1) with one task per trip under it
//! (level 2), one work resource per machine assigned to its trips. Every trip carries a
//! "must start on" constraint at its planned start, so a scheduling tool keeps our times instead
//! of moving the trips to the project start. The project calendar is a 24-hour, 7-day calendar:
//! machines move in seconds and minutes, and a working-day calendar would stretch them over
//! nights. Times are local, rounded to whole seconds (MSPDI has no fractions).

use time::PrimitiveDateTime;

use super::{MachineTimetable, local_time};
use crate::export::bcf::xml::Xml;

/// The MSPDI namespace.
const NAMESPACE: &str = "http://schemas.microsoft.com/project";
/// MSPDI constraint type 2: must start on.
const MUST_START_ON: &str = "2";

/// The MS Project XML document of `machines`, named `title`.
pub fn document(
    machines: &[MachineTimetable],
    project_start: PrimitiveDateTime,
    title: &str,
) -> String {
    let at = |seconds: f64| local_time(project_start, seconds.round());
    let finish_s = |m: &MachineTimetable| m.cells.len().saturating_sub(1) as f64 * m.step_seconds;
    let last = machines.iter().map(finish_s).fold(0.0, f64::max);
    let mut x = Xml::new();
    x.open("Project", &[("xmlns", Some(NAMESPACE))]);
    x.leaf("SaveVersion", "14")
        .leaf("Name", "schedule.xml")
        .leaf("Title", title)
        .leaf("Author", "sitefleet")
        .leaf("ScheduleFromStart", "1")
        .leaf("StartDate", &at(0.0))
        .leaf("FinishDate", &at(last))
        .leaf("CalendarUID", "1")
        .leaf("DefaultStartTime", "00:00:00")
        .leaf("MinutesPerDay", "1440")
        .leaf("MinutesPerWeek", "10080")
        .leaf("DaysPerMonth", "30");
    calendar(&mut x);

    x.open("Tasks", &[]);
    let mut uid = 0;
    // (trip task UID, machine index) for the assignments.
    let mut trips: Vec<(u32, usize)> = Vec::with_capacity(machines.len());
    for (k, m) in machines.iter().enumerate() {
        let outline = (k + 1).to_string();
        let (start, finish) = (at(0.0), at(finish_s(m)));
        uid += 1;
        task(
            &mut x,
            uid,
            &format!("{} ({})", m.id, m.kind),
            &outline,
            1,
            &start,
            &finish,
            finish_s(m),
            true,
        );
        uid += 1;
        task(
            &mut x,
            uid,
            &format!("{}: {} to {}", m.id, m.from, m.to),
            &format!("{outline}.1"),
            2,
            &start,
            &finish,
            finish_s(m),
            false,
        );
        trips.push((uid, k));
    }
    x.close();

    x.open("Resources", &[]);
    for (k, m) in machines.iter().enumerate() {
        let id = (k + 1).to_string();
        x.open("Resource", &[])
            .leaf("UID", &id)
            .leaf("ID", &id)
            .leaf("Name", &m.id)
            // 1: a work resource (0 would be material).
            .leaf("Type", "1")
            .leaf("IsNull", "0")
            .leaf("Group", &m.kind)
            .close();
    }
    x.close();

    x.open("Assignments", &[]);
    for (n, (task_uid, k)) in trips.iter().enumerate() {
        x.open("Assignment", &[])
            .leaf("UID", &(n + 1).to_string())
            .leaf("TaskUID", &task_uid.to_string())
            .leaf("ResourceUID", &(k + 1).to_string())
            .leaf("Units", "1")
            .close();
    }
    x.close();
    x.close();
    x.finish()
}

/// The project calendar: every day worked from midnight to midnight.
fn calendar(x: &mut Xml) {
    x.open("Calendars", &[]).open("Calendar", &[]);
    x.leaf("UID", "1")
        .leaf("Name", "24 Hours")
        .leaf("IsBaseCalendar", "1")
        .leaf("BaseCalendarUID", "-1");
    x.open("WeekDays", &[]);
    // DayType 1 is Sunday … 7 Saturday; 00:00 to 00:00 is MS Project's spelling of a full day.
    for day in 1..=7 {
        x.open("WeekDay", &[])
            .leaf("DayType", &day.to_string())
            .leaf("DayWorking", "1")
            .open("WorkingTimes", &[])
            .open("WorkingTime", &[])
            .leaf("FromTime", "00:00:00")
            .leaf("ToTime", "00:00:00")
            .close()
            .close()
            .close();
    }
    x.close().close().close();
}

/// One task row, its elements in the order the MSPDI schema's sequence wants them.
#[allow(clippy::too_many_arguments)]
fn task(
    x: &mut Xml,
    uid: u32,
    name: &str,
    outline: &str,
    level: u32,
    start: &str,
    finish: &str,
    seconds: f64,
    summary: bool,
) {
    let uid = uid.to_string();
    x.open("Task", &[])
        .leaf("UID", &uid)
        .leaf("ID", &uid)
        .leaf("Name", name)
        // 1: fixed duration — the plan fixes how long a trip takes.
        .leaf("Type", "1")
        .leaf("IsNull", "0")
        .leaf("WBS", outline)
        .leaf("OutlineNumber", outline)
        .leaf("OutlineLevel", &level.to_string())
        .leaf("Start", start)
        .leaf("Finish", finish)
        .leaf("Duration", &duration(seconds))
        .leaf("Milestone", if start == finish { "1" } else { "0" })
        .leaf("Summary", if summary { "1" } else { "0" });
    if !summary {
        x.leaf("ConstraintType", MUST_START_ON)
            .leaf("CalendarUID", "1")
            .leaf("ConstraintDate", start);
    }
    x.close();
}

/// `seconds` as an MSPDI duration, `PT{h}H{m}M{s}S` with whole seconds.
fn duration(seconds: f64) -> String {
    let total = seconds.round().max(0.0) as u64;
    format!("PT{}H{}M{}S", total / 3600, total / 60 % 60, total % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    const START: PrimitiveDateTime = time::macros::datetime!(2027-03-01 07:00);

    fn machine(id: &str, steps: usize, step_seconds: f64) -> MachineTimetable {
        let cells: Vec<[u32; 2]> = (0..=steps as u32).map(|i| [i, 0]).collect();
        MachineTimetable {
            id: id.into(),
            kind: "dump_truck".into(),
            priority: 1,
            step_seconds,
            from: "Parking".into(),
            to: "Lager <2> & Süd".into(),
            positions: cells.iter().map(|c| [f64::from(c[0]), 0.0]).collect(),
            cells,
            cost: 1.0,
        }
    }

    #[test]
    fn durations_are_whole_seconds_in_hours_minutes_seconds() {
        assert_eq!(duration(0.0), "PT0H0M0S");
        assert_eq!(duration(3.6 * 20.0), "PT0H1M12S");
        assert_eq!(duration(3725.4), "PT1H2M5S");
    }

    #[test]
    fn parses_back_with_summaries_trips_resources_and_assignments() {
        let machines = [machine("DT-01", 20, 3.6), machine("EX \"1\"", 0, 4.5)];
        let text = document(&machines, START, "open_site & co");
        let doc = roxmltree::Document::parse(&text).unwrap();
        let root = doc.root_element();
        assert_eq!(root.tag_name().namespace(), Some(NAMESPACE));
        let child = |node: roxmltree::Node<'_, '_>, tag: &str| {
            node.children()
                .find(|c| c.has_tag_name((NAMESPACE, tag)))
                .and_then(|c| c.text())
                .map(str::to_string)
        };
        assert_eq!(child(root, "Title").as_deref(), Some("open_site & co"));
        assert_eq!(
            child(root, "FinishDate").as_deref(),
            Some("2027-03-01T07:01:12")
        );
        let tasks: Vec<_> = root
            .descendants()
            .filter(|n| n.has_tag_name((NAMESPACE, "Task")))
            .collect();
        assert_eq!(tasks.len(), 4);
        let trip = tasks[1];
        assert_eq!(
            child(trip, "Name").as_deref(),
            Some("DT-01: Parking to Lager <2> & Süd")
        );
        assert_eq!(child(trip, "OutlineLevel").as_deref(), Some("2"));
        assert_eq!(child(trip, "Start").as_deref(), Some("2027-03-01T07:00:00"));
        assert_eq!(
            child(trip, "Finish").as_deref(),
            Some("2027-03-01T07:01:12")
        );
        assert_eq!(child(trip, "Duration").as_deref(), Some("PT0H1M12S"));
        assert_eq!(child(trip, "ConstraintType").as_deref(), Some("2"));
        assert_eq!(child(tasks[0], "Summary").as_deref(), Some("1"));
        assert_eq!(child(tasks[0], "ConstraintType"), None);
        // A machine that never moves is a milestone.
        assert_eq!(child(tasks[3], "Milestone").as_deref(), Some("1"));
        assert_eq!(
            child(tasks[2], "Name").as_deref(),
            Some("EX \"1\" (dump_truck)")
        );
        let assignments: Vec<(String, String)> = root
            .descendants()
            .filter(|n| n.has_tag_name((NAMESPACE, "Assignment")))
            .map(|a| {
                (
                    child(a, "TaskUID").unwrap(),
                    child(a, "ResourceUID").unwrap(),
                )
            })
            .collect();
        assert_eq!(
            assignments,
            [("2".into(), "1".into()), ("4".into(), "2".into())]
        );
        let weekdays = root
            .descendants()
            .filter(|n| n.has_tag_name((NAMESPACE, "WeekDay")))
            .count();
        assert_eq!(weekdays, 7);
    }
}
