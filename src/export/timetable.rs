//! Timetables: `schedule.csv` (one row per machine step), `schedule.json` (steps and KPIs) and
//! `schedule.xml` (MS Project XML, one task per trip: see [`msproject`]).
//!
//! A machine's path is one cell per plan step; step `t` happens at
//! `project_start + t × step_seconds`, where `step_seconds` = cell size ÷ machine speed (10 m at
//! 10 km/h = 3.6 s). Rows say whether the machine moved into the cell, waited in it, or arrived
//! for good. KPIs per machine: distance (moves × cell size), travel time (until final arrival),
//! waiting time (wait steps before arrival × step time), cost, arrival time.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;
use time::PrimitiveDateTime;

use super::{ExportError, write_atomic};

pub mod msproject;

/// One machine's planned movement.
#[derive(Clone, Debug)]
pub struct MachineTimetable {
    /// The fleet file's machine id.
    pub id: String,
    /// The machine kind.
    pub kind: String,
    /// The fleet file's priority.
    pub priority: u32,
    /// Seconds one plan step takes for this machine.
    pub step_seconds: f64,
    /// Where it starts and ends, e.g. `Parking` → `Unloading Zone A`.
    pub from: String,
    /// Its destination.
    pub to: String,
    /// The cell at each step, `(column, row)`, from step 0 to the final arrival.
    pub cells: Vec<[u32; 2]>,
    /// The world (engineering) coordinates of each cell's centre, metres, same length as `cells`.
    pub positions: Vec<[f64; 2]>,
    /// The path's cost as the planner counts it.
    pub cost: f64,
}

/// Per-machine key figures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MachineKpi {
    /// Machine id.
    pub id: String,
    /// Metres driven: moves × cell size.
    pub distance_m: f64,
    /// Seconds from the start to the final arrival.
    pub travel_s: f64,
    /// Seconds spent waiting before the final arrival.
    pub waiting_s: f64,
    /// The planner's cost of the path.
    pub cost: f64,
    /// Local time of the final arrival, ISO 8601.
    pub arrival: String,
}

/// The key figures of `machine`; `cell_size_m` converts moves to metres.
pub fn kpi(
    machine: &MachineTimetable,
    cell_size_m: f64,
    project_start: PrimitiveDateTime,
) -> MachineKpi {
    let steps = machine.cells.len().saturating_sub(1);
    let moves = machine.cells.windows(2).filter(|w| w[0] != w[1]).count();
    MachineKpi {
        id: machine.id.clone(),
        distance_m: moves as f64 * cell_size_m,
        travel_s: steps as f64 * machine.step_seconds,
        waiting_s: (steps - moves) as f64 * machine.step_seconds,
        cost: machine.cost,
        arrival: local_time(project_start, steps as f64 * machine.step_seconds),
    }
}

/// Writes `schedule.csv`, `schedule.json` and `schedule.xml` (MS Project, named `title`) into
/// `dir`, atomically each, and returns their paths.
///
/// # Errors
/// [`ExportError::Invalid`] when a machine's positions do not match its cells or its step time is
/// not positive; [`ExportError::Io`] when a file cannot be written.
pub fn write_timetables(
    dir: &Path,
    machines: &[MachineTimetable],
    cell_size_m: f64,
    project_start: PrimitiveDateTime,
    title: &str,
) -> Result<Vec<PathBuf>, ExportError> {
    let csv_path = dir.join("schedule.csv");
    for m in machines {
        let reason = if m.cells.len() != m.positions.len() {
            Some(format!(
                "machine {}: {} cells but {} positions",
                m.id,
                m.cells.len(),
                m.positions.len()
            ))
        } else if !(m.step_seconds.is_finite() && m.step_seconds > 0.0) {
            Some(format!(
                "machine {}: step time {} s is not positive",
                m.id, m.step_seconds
            ))
        } else {
            None
        };
        if let Some(reason) = reason {
            return Err(ExportError::Invalid {
                path: csv_path,
                reason,
            });
        }
    }
    write_atomic(&csv_path, csv(machines, project_start).as_bytes())?;
    let json_path = dir.join("schedule.json");
    let text = json(machines, cell_size_m, project_start);
    write_atomic(&json_path, text.as_bytes())?;
    let xml_path = dir.join("schedule.xml");
    let text = msproject::document(machines, project_start, title);
    write_atomic(&xml_path, text.as_bytes())?;
    Ok(vec![csv_path, json_path, xml_path])
}

/// What a row says the machine did at its step.
fn action(cells: &[[u32; 2]], t: usize) -> &'static str {
    match t {
        0 => "start",
        t if t + 1 == cells.len() => "arrive",
        t if cells[t] == cells[t - 1] => "wait",
        _ => "move",
    }
}

fn csv(machines: &[MachineTimetable], project_start: PrimitiveDateTime) -> String {
    let mut out = String::from("machine,kind,step,time,seconds,column,row,x_m,y_m,action\n");
    for m in machines {
        for (t, (cell, pos)) in m.cells.iter().zip(&m.positions).enumerate() {
            let seconds = t as f64 * m.step_seconds;
            let _ = writeln!(
                out,
                "{},{},{t},{},{seconds:.1},{},{},{:.3},{:.3},{}",
                csv_field(&m.id),
                csv_field(&m.kind),
                local_time(project_start, seconds),
                cell[0],
                cell[1],
                pos[0],
                pos[1],
                action(&m.cells, t)
            );
        }
    }
    out
}

/// Quotes a CSV field when it holds a comma, quote or line break (RFC 4180).
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

#[derive(Serialize)]
struct JsonTimetable<'a> {
    version: u32,
    project_start: String,
    cell_size_m: f64,
    machines: Vec<JsonMachine<'a>>,
}

#[derive(Serialize)]
struct JsonMachine<'a> {
    id: &'a str,
    kind: &'a str,
    priority: u32,
    from: &'a str,
    to: &'a str,
    step_seconds: f64,
    kpi: MachineKpi,
    steps: Vec<JsonStep>,
}

#[derive(Serialize)]
struct JsonStep {
    step: usize,
    time: String,
    cell: [u32; 2],
    position_m: [f64; 2],
    action: &'static str,
}

fn json(
    machines: &[MachineTimetable],
    cell_size_m: f64,
    project_start: PrimitiveDateTime,
) -> String {
    let doc = JsonTimetable {
        version: 1,
        project_start: local_time(project_start, 0.0),
        cell_size_m,
        machines: machines
            .iter()
            .map(|m| JsonMachine {
                id: &m.id,
                kind: &m.kind,
                priority: m.priority,
                from: &m.from,
                to: &m.to,
                step_seconds: m.step_seconds,
                kpi: kpi(m, cell_size_m, project_start),
                steps: m
                    .cells
                    .iter()
                    .zip(&m.positions)
                    .enumerate()
                    .map(|(t, (&cell, &position_m))| JsonStep {
                        step: t,
                        time: local_time(project_start, t as f64 * m.step_seconds),
                        cell,
                        position_m,
                        action: action(&m.cells, t),
                    })
                    .collect(),
            })
            .collect(),
    };
    // Serialising plain structs of strings and finite numbers cannot fail.
    serde_json::to_string_pretty(&doc).expect("timetable JSON") + "\n"
}

/// `start + seconds` as local ISO 8601 with tenths of a second when they are not zero.
pub fn local_time(start: PrimitiveDateTime, seconds: f64) -> String {
    let tenths = (seconds * 10.0).round() as i64;
    let t = start + time::Duration::milliseconds(tenths * 100);
    let base = format!(
        "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}",
        t.year(),
        u8::from(t.month()),
        t.day(),
        t.hour(),
        t.minute(),
        t.second()
    );
    match t.millisecond() / 100 {
        0 => base,
        d => format!("{base}.{d}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn machine() -> MachineTimetable {
        MachineTimetable {
            id: "DT-01, \"Süd\"".into(),
            kind: "dump_truck".into(),
            priority: 2,
            step_seconds: 3.6,
            from: "Parking".into(),
            to: "Lager 2".into(),
            cells: vec![[0, 0], [1, 0], [1, 0], [1, 1]],
            positions: vec![[5.0, 5.0], [15.0, 5.0], [15.0, 5.0], [15.0, 15.0]],
            cost: 40.0,
        }
    }

    const START: PrimitiveDateTime = time::macros::datetime!(2027-03-01 07:00);

    #[test]
    fn kpis_count_moves_waits_and_arrival() {
        let k = kpi(&machine(), 10.0, START);
        assert_eq!(k.distance_m, 20.0);
        assert!((k.travel_s - 10.8).abs() < 1e-9);
        assert!((k.waiting_s - 3.6).abs() < 1e-9);
        assert_eq!(k.arrival, "2027-03-01T07:00:10.8");
    }

    #[test]
    fn csv_has_one_row_per_step_with_actions_and_quoted_names() {
        let text = csv(&[machine()], START);
        let rows: Vec<&str> = text.lines().collect();
        assert_eq!(rows.len(), 1 + 4);
        assert_eq!(
            rows[1],
            "\"DT-01, \"\"Süd\"\"\",dump_truck,0,2027-03-01T07:00:00,0.0,0,0,5.000,5.000,start"
        );
        assert!(
            rows[3].ends_with(",wait") && rows[3].contains("07:00:07.2"),
            "{}",
            rows[3]
        );
        assert!(rows[4].ends_with(",arrive"));
    }

    #[test]
    fn json_carries_steps_and_kpis() {
        let value: serde_json::Value =
            serde_json::from_str(&json(&[machine()], 10.0, START)).unwrap();
        assert_eq!(value["version"], 1);
        let m = &value["machines"][0];
        assert_eq!(m["steps"].as_array().unwrap().len(), 4);
        assert_eq!(m["steps"][1]["action"], "move");
        assert_eq!(m["kpi"]["distance_m"], 20.0);
    }

    #[test]
    fn inconsistent_input_is_refused_before_writing() {
        let dir = tempfile::tempdir().unwrap();
        let mut bad = machine();
        bad.positions.pop();
        let err = write_timetables(dir.path(), &[bad], 10.0, START, "t")
            .unwrap_err()
            .to_string();
        assert!(err.contains("4 cells but 3 positions"), "{err}");
        assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none());
        let written = write_timetables(dir.path(), &[machine()], 10.0, START, "t").unwrap();
        assert_eq!(written.len(), 3);
        assert!(written.iter().all(|p| p.exists()), "{written:?}");
    }
}
