//! The fleet file (`<sample>.fleet.toml`, documented in `docs/fleet.md`): the machines and
//! their trips between logistic points, and its resolution to start and goal cells.
//!
//! [`Fleet::parse`] checks the file on its own (unique non-empty ids, speed > 0, priority ≥ 1,
//! well-formed times, no unknown keys); [`Fleet::resolve`] finds each `from` / `to` among the
//! grid's logistic points (by GlobalId, else by name, case-insensitive) and hands machines
//! that share a point distinct cells (see [`SiteGrid::cells_for`]) and checks that blocked
//! cells do not cut any goal off from its start. Every error names the fleet file's line.

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use super::error::{SiteError, line_of};
use super::grid::SiteGrid;

/// A working shift of a machine, minutes after midnight local time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Shift {
    /// Start, minutes after midnight.
    pub start_min: u32,
    /// End, minutes after midnight (after `start_min`).
    pub end_min: u32,
}

/// One machine of the fleet.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Machine {
    /// Unique id, e.g. `EX-01`.
    pub id: String,
    /// Free text: excavator, dump_truck, …
    pub kind: String,
    /// Travel speed in km/h (> 0); one grid step takes `cell_size / speed`.
    pub speed_kmh: f64,
    /// Priority ≥ 1; multiplies the machine's step costs.
    pub priority: u32,
    /// Logistic point it starts at (name or GlobalId, as written).
    pub from: String,
    /// Logistic point it drives to.
    pub to: String,
    /// Working shifts; empty means always available.
    pub shifts: Vec<Shift>,
    /// Line of the machine's `[[machine]]` header.
    pub line: usize,
    #[serde(skip)]
    from_line: usize,
    #[serde(skip)]
    to_line: usize,
}

/// A parsed, validated fleet file.
#[derive(Clone, Debug, PartialEq)]
pub struct Fleet {
    /// The file, for messages.
    pub path: PathBuf,
    /// RFC 3339 time zero of the schedule, when given.
    pub project_start: Option<String>,
    /// The machines in file order.
    pub machines: Vec<Machine>,
}

/// Where one machine starts and ends on the grid.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Trip {
    /// Index into [`Fleet::machines`].
    pub machine: usize,
    /// Index of the start point in [`SiteGrid::points`].
    pub from_point: usize,
    /// Index of the goal point in [`SiteGrid::points`].
    pub to_point: usize,
    /// Start cell `[column, row]`, distinct across machines.
    pub start: [u32; 2],
    /// Goal cell `[column, row]`, distinct across machines.
    pub goal: [u32; 2],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFleet {
    version: Spanned<u32>,
    project_start: Option<Spanned<String>>,
    #[serde(default)]
    machine: Vec<Spanned<RawMachine>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMachine {
    id: Spanned<String>,
    kind: String,
    speed_kmh: Spanned<f64>,
    priority: Spanned<i64>,
    from: Spanned<String>,
    to: Spanned<String>,
    #[serde(default)]
    shifts: Vec<Spanned<RawShift>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShift {
    start: String,
    end: String,
}

/// `HH:MM` → minutes after midnight.
fn parse_hhmm(s: &str) -> Option<u32> {
    let (h, m) = s.trim().split_once(':')?;
    let (h, m): (u32, u32) = (h.parse().ok()?, m.parse().ok()?);
    (h <= 24 && m < 60 && h * 60 + m <= 24 * 60).then_some(h * 60 + m)
}

/// Whether `s` is an RFC 3339 date-time with an offset, e.g. `2027-03-01T07:00:00+01:00`.
fn is_rfc3339(s: &str) -> bool {
    let b = s.as_bytes();
    if b.len() < 20 {
        return false;
    }
    let digits = |r: std::ops::Range<usize>| b[r].iter().all(u8::is_ascii_digit);
    let head = digits(0..4)
        && b[4] == b'-'
        && digits(5..7)
        && b[7] == b'-'
        && digits(8..10)
        && matches!(b[10], b'T' | b't' | b' ')
        && digits(11..13)
        && b[13] == b':'
        && digits(14..16)
        && b[16] == b':'
        && digits(17..19);
    if !head {
        return false;
    }
    let mut k = 19;
    if b.get(k) == Some(&b'.') {
        k += 1;
        let start = k;
        while b.get(k).is_some_and(u8::is_ascii_digit) {
            k += 1;
        }
        if k == start {
            return false;
        }
    }
    let rest = &b[k..];
    let num = |a: usize, z: usize| s[a..z].parse::<u32>().ok();
    let (month, day, hour, min, sec) =
        (num(5, 7), num(8, 10), num(11, 13), num(14, 16), num(17, 19));
    let fields_ok = month.is_some_and(|m| (1..=12).contains(&m))
        && day.is_some_and(|d| (1..=31).contains(&d))
        && hour.is_some_and(|h| h < 24)
        && min.is_some_and(|m| m < 60)
        && sec.is_some_and(|s| s <= 60);
    fields_ok
        && (rest == b"Z"
            || rest == b"z"
            || (rest.len() == 6
                && matches!(rest[0], b'+' | b'-')
                && rest[1..3].iter().all(u8::is_ascii_digit)
                && rest[3] == b':'
                && rest[4..6].iter().all(u8::is_ascii_digit)))
}

impl Fleet {
    /// Reads and validates a fleet file.
    ///
    /// # Errors
    /// [`SiteError::Read`], or [`SiteError::Fleet`] with the line of the problem.
    pub fn load(path: &Path) -> Result<Fleet, SiteError> {
        let text = std::fs::read_to_string(path).map_err(|source| SiteError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Fleet::parse(&text, path)
    }

    /// Validates a fleet file given as text; `path` names it in errors.
    ///
    /// # Errors
    /// [`SiteError::Fleet`]: TOML syntax, unknown key, missing field, empty or duplicate id,
    /// speed not > 0, priority < 1, bad time.
    pub fn parse(text: &str, path: &Path) -> Result<Fleet, SiteError> {
        let err = |offset: usize, message: String| SiteError::Fleet {
            path: path.to_path_buf(),
            line: line_of(text, offset),
            message,
        };
        let raw: RawFleet = toml::from_str(text).map_err(|e| {
            err(
                e.span().map_or(0, |s| s.start),
                e.message().trim().to_string(),
            )
        })?;
        if *raw.version.get_ref() != 1 {
            return Err(err(
                raw.version.span().start,
                format!(
                    "unsupported fleet file version {}, expected 1",
                    raw.version.get_ref()
                ),
            ));
        }
        if let Some(ps) = &raw.project_start
            && !is_rfc3339(ps.get_ref())
        {
            return Err(err(
                ps.span().start,
                format!(
                    "project_start {:?} is not an RFC 3339 date-time such as 2027-03-01T07:00:00+01:00",
                    ps.get_ref()
                ),
            ));
        }
        let mut machines: Vec<Machine> = Vec::with_capacity(raw.machine.len());
        let mut seen: BTreeMap<String, usize> = BTreeMap::new();
        for m in raw.machine {
            let at = m.span().start;
            let m = m.into_inner();
            let id = m.id.get_ref().trim().to_string();
            if id.is_empty() {
                return Err(err(
                    m.id.span().start,
                    "machine id must not be empty".into(),
                ));
            }
            if let Some(first) = seen.insert(id.clone(), line_of(text, at)) {
                return Err(err(
                    m.id.span().start,
                    format!("duplicate machine id '{id}' (first on line {first})"),
                ));
            }
            let speed = *m.speed_kmh.get_ref();
            if !(speed.is_finite() && speed > 0.0) {
                return Err(err(
                    m.speed_kmh.span().start,
                    format!("machine '{id}': speed_kmh must be > 0, got {speed}"),
                ));
            }
            let priority = *m.priority.get_ref();
            if priority < 1 || priority > i64::from(u32::MAX) {
                return Err(err(
                    m.priority.span().start,
                    format!("machine '{id}': priority must be an integer >= 1, got {priority}"),
                ));
            }
            let mut shifts = Vec::with_capacity(m.shifts.len());
            for s in m.shifts {
                let s_at = s.span().start;
                let s = s.into_inner();
                match (parse_hhmm(&s.start), parse_hhmm(&s.end)) {
                    (Some(a), Some(b)) if a < b => shifts.push(Shift {
                        start_min: a,
                        end_min: b,
                    }),
                    _ => {
                        return Err(err(
                            s_at,
                            format!(
                                "machine '{id}': shift {:?}-{:?} must be HH:MM times with start before end",
                                s.start, s.end
                            ),
                        ));
                    }
                }
            }
            shifts.sort_by_key(|s| s.start_min);
            if let Some(w) = shifts.windows(2).find(|w| w[1].start_min < w[0].end_min) {
                return Err(err(
                    at,
                    format!(
                        "machine '{id}': shifts {:02}:{:02}-{:02}:{:02} and {:02}:{:02}-{:02}:{:02} overlap",
                        w[0].start_min / 60,
                        w[0].start_min % 60,
                        w[0].end_min / 60,
                        w[0].end_min % 60,
                        w[1].start_min / 60,
                        w[1].start_min % 60,
                        w[1].end_min / 60,
                        w[1].end_min % 60
                    ),
                ));
            }
            for key in [&m.from, &m.to] {
                if key.get_ref().trim().is_empty() {
                    return Err(err(
                        key.span().start,
                        format!("machine '{id}': logistic point must not be empty"),
                    ));
                }
            }
            machines.push(Machine {
                id,
                kind: m.kind,
                speed_kmh: speed,
                priority: priority as u32,
                from: m.from.get_ref().trim().to_string(),
                to: m.to.get_ref().trim().to_string(),
                shifts,
                line: line_of(text, at),
                from_line: line_of(text, m.from.span().start),
                to_line: line_of(text, m.to.span().start),
            });
        }
        Ok(Fleet {
            path: path.to_path_buf(),
            project_start: raw.project_start.map(Spanned::into_inner),
            machines,
        })
    }

    /// Resolves every machine's `from` / `to` to logistic points of `grid` and distinct cells.
    ///
    /// Machines sharing a start point get distinct start cells (first the access cell, then
    /// the zone, then around it); likewise for goals. Start cells are distinct across all
    /// machines, and so are goal cells.
    ///
    /// # Errors
    /// [`SiteError::Fleet`] naming the line of an unknown point (listing the known ones), of
    /// the first machine that no free cell is left for, or of the `to` of a machine whose goal
    /// blocked cells cut off from its start.
    pub fn resolve(&self, grid: &SiteGrid) -> Result<Vec<Trip>, SiteError> {
        let err = |line: usize, message: String| SiteError::Fleet {
            path: self.path.clone(),
            line,
            message,
        };
        let known = || {
            let names: Vec<String> = grid
                .points
                .iter()
                .map(|p| format!("'{}' ({})", p.name, p.global_id))
                .collect();
            if names.is_empty() {
                "none: the site has no logistic points".to_string()
            } else {
                names.join(", ")
            }
        };
        let find = |key: &str, line: usize| -> Result<usize, SiteError> {
            let by_gid = grid.points.iter().position(|p| p.global_id == key);
            if let Some(k) = by_gid {
                return Ok(k);
            }
            let named: Vec<usize> = (0..grid.points.len())
                .filter(|&k| grid.points[k].name.eq_ignore_ascii_case(key))
                .collect();
            if named.len() > 1 {
                let ids: Vec<&str> = named
                    .iter()
                    .map(|&k| grid.points[k].global_id.as_str())
                    .collect();
                return Err(err(
                    line,
                    format!(
                        "logistic point name '{key}' matches {} points; name one by GlobalId: {}",
                        named.len(),
                        ids.join(", ")
                    ),
                ));
            }
            named.first().copied().ok_or_else(|| {
                err(
                    line,
                    format!("unknown logistic point '{key}'; known: {}", known()),
                )
            })
        };
        let mut ends = Vec::with_capacity(self.machines.len());
        for m in &self.machines {
            ends.push((find(&m.from, m.from_line)?, find(&m.to, m.to_line)?));
        }
        let reachable = grid.reachable();
        let allocate = |pick: &dyn Fn(&(usize, usize)) -> usize,
                        line_of: &dyn Fn(&Machine) -> usize|
         -> Result<Vec<[u32; 2]>, SiteError> {
            let mut taken: HashSet<[u32; 2]> = HashSet::new();
            let mut cells = vec![[0u32; 2]; self.machines.len()];
            let mut by_point: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
            for (k, e) in ends.iter().enumerate() {
                by_point.entry(pick(e)).or_default().push(k);
            }
            // Points in order of their first machine, so the file order decides who gets the
            // access cell.
            let mut order: Vec<(usize, Vec<usize>)> = by_point.into_iter().collect();
            order.sort_by_key(|(_, ms)| ms[0]);
            for (point, ms) in order {
                let p = &grid.points[point];
                let got = grid.cells_for(p, ms.len(), &taken, &reachable);
                if got.len() < ms.len() {
                    let m = &self.machines[ms[got.len()]];
                    return Err(err(
                        line_of(m),
                        format!(
                            "logistic point '{}' has only {} free reachable cells left for the {} machines that use it (machine '{}')",
                            p.name,
                            got.len(),
                            ms.len(),
                            m.id
                        ),
                    ));
                }
                for (&k, cell) in ms.iter().zip(got) {
                    taken.insert(cell);
                    cells[k] = cell;
                }
            }
            Ok(cells)
        };
        let starts = allocate(&|e| e.0, &|m| m.from_line)?;
        let goals = allocate(&|e| e.1, &|m| m.to_line)?;
        self.check_connected(grid, &ends, &starts, &goals)?;
        Ok(ends
            .iter()
            .enumerate()
            .map(|(k, &(from_point, to_point))| Trip {
                machine: k,
                from_point,
                to_point,
                start: starts[k],
                goal: goals[k],
            })
            .collect())
    }
}

impl Fleet {
    /// Checks that every machine's goal lies in the same free area as its start: one flood per
    /// area that holds a start, so a site in one piece costs one pass over the grid.
    fn check_connected(
        &self,
        grid: &SiteGrid,
        ends: &[(usize, usize)],
        starts: &[[u32; 2]],
        goals: &[[u32; 2]],
    ) -> Result<(), SiteError> {
        let index = |c: [u32; 2]| c[1] as usize * grid.width + c[0] as usize;
        let mut checked = vec![false; starts.len()];
        for k in 0..starts.len() {
            if checked[k] {
                continue;
            }
            let area = super::logistics::flood(grid, &[index(starts[k])]);
            for j in k..starts.len() {
                if checked[j] || !area[index(starts[j])] {
                    continue;
                }
                checked[j] = true;
                if !area[index(goals[j])] {
                    let m = &self.machines[j];
                    let (from, to) = (&grid.points[ends[j].0], &grid.points[ends[j].1]);
                    return Err(SiteError::Fleet {
                        path: self.path.clone(),
                        line: m.to_line,
                        message: format!(
                            "machine '{}': goal '{}' (cell ({}, {})) cannot be reached from its start '{}' (cell ({}, {})): blocked cells separate them",
                            m.id,
                            to.name,
                            goals[j][0],
                            goals[j][1],
                            from.name,
                            starts[j][0],
                            starts[j][1]
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::site::grid::tests::open_site;
    use crate::site::{ImportOptions, Rules};

    const FLEET: &str = r#"# sitefleet fleet file
version = 1
project_start = "2027-03-01T07:00:00+01:00"

[[machine]]
id = "EX-01"
kind = "excavator"
speed_kmh = 8.0
priority = 3
from = "Parking"
to = "loading zone a"
shifts = [{ start = "07:00", end = "12:00" }, { start = "13:00", end = "16:00" }]

[[machine]]
id = "DT-01"
kind = "dump_truck"
speed_kmh = 25
priority = 1
from = "PARK"
to = "Loading Zone A"

[[machine]]
id = "DT-02"
kind = "dump_truck"
speed_kmh = 25.0
priority = 1
from = "Parking"
to = "CRANE1"
"#;

    fn parse(text: &str) -> Result<Fleet, SiteError> {
        Fleet::parse(text, Path::new("f.toml"))
    }

    #[test]
    fn parses_and_resolves_to_distinct_cells() {
        let fleet = parse(FLEET).unwrap();
        assert_eq!(fleet.machines.len(), 3);
        assert_eq!(
            fleet.machines[0].shifts,
            vec![
                Shift {
                    start_min: 420,
                    end_min: 720
                },
                Shift {
                    start_min: 780,
                    end_min: 960
                }
            ]
        );
        assert_eq!(fleet.machines[1].speed_kmh, 25.0);
        assert_eq!(fleet.machines[1].line, 14);
        let grid =
            SiteGrid::build(&open_site(), &Rules::builtin(), &ImportOptions::default()).unwrap();
        let trips = fleet.resolve(&grid).unwrap();
        let park = grid.point("Parking").unwrap();
        let load = grid.point("Loading Zone A").unwrap();
        // Three machines leave the parking: the access cell first, then distinct zone cells.
        assert_eq!(trips[0].start, park.access);
        let starts: HashSet<_> = trips.iter().map(|t| t.start).collect();
        assert_eq!(starts.len(), 3);
        assert!(trips.iter().all(|t| park.cells.contains(&t.start)));
        assert_eq!(trips[0].goal, load.access);
        assert_ne!(trips[1].goal, load.access);
        assert!(load.cells.contains(&trips[1].goal));
        assert_eq!(trips[2].goal, grid.point("CRANE1").unwrap().access);
    }

    fn fleet_err(text: &str) -> (usize, String) {
        match parse(text) {
            Err(SiteError::Fleet { line, message, .. }) => (line, message),
            other => panic!("expected a fleet error, got {other:?}"),
        }
    }

    #[test]
    fn errors_name_the_line() {
        let m = |body: &str| format!("version = 1\n[[machine]]\nid = \"A\"\nkind = \"x\"\n{body}");
        let ok = "speed_kmh = 5.0\npriority = 1\nfrom = \"Parking\"\nto = \"Parking\"\n";
        assert!(parse(&m(ok)).is_ok());
        let (line, msg) = fleet_err(&m(
            "speed_kmh = 0.0\npriority = 1\nfrom = \"P\"\nto = \"P\"\n",
        ));
        assert_eq!(line, 5, "{msg}");
        let (line, msg) = fleet_err(&m(
            "speed_kmh = 5.0\npriority = 0\nfrom = \"P\"\nto = \"P\"\n",
        ));
        assert_eq!(line, 6, "{msg}");
        let (line, msg) = fleet_err(&m(&format!("{ok}colour = \"red\"\n")));
        assert_eq!(line, 9, "{msg}");
        assert!(msg.contains("colour"), "{msg}");
        let dup = format!("{}[[machine]]\nid = \"A\"\nkind = \"x\"\n{ok}", m(ok));
        let (line, msg) = fleet_err(&dup);
        assert_eq!(line, 10, "{msg}");
        assert!(
            msg.contains("duplicate machine id 'A' (first on line 2)"),
            "{msg}"
        );
        let (line, _) = fleet_err("version = 1\nproject_start = \"next monday\"\n");
        assert_eq!(line, 2);
        let (line, _) = fleet_err(&m(&format!(
            "{ok}shifts = [{{ start = \"12:00\", end = \"07:00\" }}]\n"
        )));
        assert_eq!(line, 9);
        let (line, msg) = fleet_err(&m(&format!(
            "{ok}shifts = [{{ start = \"07:00\", end = \"12:00\" }}, {{ start = \"11:00\", end = \"15:00\" }}]\n"
        )));
        assert_eq!(line, 2, "{msg}");
        assert!(msg.contains("07:00-12:00 and 11:00-15:00 overlap"), "{msg}");
    }

    #[test]
    fn unknown_points_list_the_known_ones() {
        let text = FLEET.replace("to = \"CRANE1\"", "to = \"Crane 9\"");
        let fleet = parse(&text).unwrap();
        let grid =
            SiteGrid::build(&open_site(), &Rules::builtin(), &ImportOptions::default()).unwrap();
        match fleet.resolve(&grid) {
            Err(SiteError::Fleet { line, message, .. }) => {
                assert_eq!(line, 28);
                assert!(
                    message.contains("unknown logistic point 'Crane 9'"),
                    "{message}"
                );
                assert!(message.contains("'Loading Zone A' (LOADA)"), "{message}");
            }
            other => panic!("expected an unknown point error, got {other:?}"),
        }
    }

    #[test]
    fn an_ambiguous_point_name_asks_for_the_global_id() {
        let fleet = parse(FLEET).unwrap();
        let mut grid =
            SiteGrid::build(&open_site(), &Rules::builtin(), &ImportOptions::default()).unwrap();
        let mut twin = grid.point("CRANE1").unwrap().clone();
        twin.name = "Parking".into();
        twin.global_id = "TWIN".into();
        grid.points.push(twin);
        match fleet.resolve(&grid) {
            Err(SiteError::Fleet { line, message, .. }) => {
                assert_eq!(line, 10, "{message}");
                assert!(
                    message.contains("matches 2 points") && message.contains("TWIN"),
                    "{message}"
                );
            }
            other => panic!("expected an ambiguous name error, got {other:?}"),
        }
    }

    #[test]
    fn a_goal_cut_off_from_its_start_names_the_to_line() {
        let fleet = parse(FLEET).unwrap();
        let mut grid =
            SiteGrid::build(&open_site(), &Rules::builtin(), &ImportOptions::default()).unwrap();
        // Without gates every free cell counts as reachable, so only the connectivity check
        // can see that the crane's area is walled in.
        for p in &mut grid.points {
            p.role = crate::site::Role::Store;
        }
        let crane = grid.point("CRANE1").unwrap().clone();
        let mut inside: HashSet<[u32; 2]> = crane.cells.iter().copied().collect();
        inside.insert(crane.access);
        for &[i, j] in &inside {
            let around = [
                [i.wrapping_sub(1), j],
                [i + 1, j],
                [i, j.wrapping_sub(1)],
                [i, j + 1],
            ];
            for [x, y] in around {
                if (x as usize) < grid.width
                    && (y as usize) < grid.height
                    && !inside.contains(&[x, y])
                {
                    let c = grid.index(x as usize, y as usize);
                    grid.layers.blocked[c] = Some(crate::site::Blocked::Obstacle);
                }
            }
        }
        match fleet.resolve(&grid) {
            Err(SiteError::Fleet { line, message, .. }) => {
                assert_eq!(line, 28, "{message}");
                assert!(
                    message.contains("machine 'DT-02': goal '")
                        && message.contains("cannot be reached from its start"),
                    "{message}"
                );
            }
            other => panic!("expected an unreachable goal error, got {other:?}"),
        }
    }

    #[test]
    fn rfc3339_check() {
        assert!(is_rfc3339("2027-03-01T07:00:00+01:00"));
        assert!(is_rfc3339("2027-03-01T07:00:00.5Z"));
        assert!(!is_rfc3339("2027-03-01T07:00:00"));
        assert!(!is_rfc3339("2027-13-01T07:00:00Z"));
    }
}
