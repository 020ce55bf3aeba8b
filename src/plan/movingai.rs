//! MovingAI benchmark files: `.map` grids and `.scen` scenarios.
//!
//! `.map`: `type octile`, `height H`, `width W`, `map`, then H rows of W characters; `.` and `G`
//! are free (cost 1), everything else (`@`, `O`, `T`, `S`, `W`) is blocked, as most MAPF solvers
//! treat them. `.scen`: `version 1`, then one tab-separated agent per line: bucket, map, width,
//! height, start x, start y, goal x, goal y, optimal length (the 8-connected distance, unused here).
//! Every parse error names the file and the 1-based line.

use std::path::{Path, PathBuf};

use super::{Agent, Cell, Grid, Instance, PlanError};

/// Reads a `.map` file into a unit-cost grid.
///
/// # Errors
/// [`PlanError::Io`] or [`PlanError::Parse`] naming the line.
pub fn read_map(path: &Path) -> Result<Grid, PlanError> {
    parse_map(&read(path)?, path)
}

/// Reads a `.scen` file: one agent per line (named after its 0-based line index), priority 1.
///
/// # Errors
/// [`PlanError::Io`] or [`PlanError::Parse`] naming the line.
pub fn read_scen(path: &Path) -> Result<Vec<Agent>, PlanError> {
    parse_scen(&read(path)?, path)
}

/// Reads a map and the first `k` agents of a scenario into an [`Instance`].
///
/// # Errors
/// The errors of [`read_map`], [`read_scen`] and [`Instance::new`], and
/// [`PlanError::TooFewAgents`] when the scenario has fewer than `k` agents.
pub fn read_instance(map: &Path, scen: &Path, k: usize) -> Result<Instance, PlanError> {
    let grid = read_map(map)?;
    let mut agents = read_scen(scen)?;
    if agents.len() < k {
        return Err(PlanError::TooFewAgents {
            path: scen.to_path_buf(),
            wanted: k,
            available: agents.len(),
        });
    }
    agents.truncate(k);
    Instance::new(grid, agents)
}

fn read(path: &Path) -> Result<String, PlanError> {
    std::fs::read_to_string(path).map_err(|source| PlanError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn parse_error(path: &Path, line: usize, message: impl Into<String>) -> PlanError {
    PlanError::Parse {
        path: PathBuf::from(path),
        line,
        message: message.into(),
    }
}

/// Parses the text of a `.map` file; `path` only labels errors.
///
/// # Errors
/// [`PlanError::Parse`] naming the line.
pub fn parse_map(text: &str, path: &Path) -> Result<Grid, PlanError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
    let mut header = |key: &str| -> Result<String, PlanError> {
        let (no, line) = lines
            .next()
            .ok_or_else(|| parse_error(path, 0, format!("file ends before the `{key}` line")))?;
        let mut words = line.split_whitespace();
        if words.next() != Some(key) {
            return Err(parse_error(
                path,
                no,
                format!("expected `{key} …`, found {line:?}"),
            ));
        }
        Ok(words.collect::<Vec<_>>().join(" "))
    };
    header("type")?;
    let number = |value: String, key: &str, no: usize| {
        value.parse::<u32>().map_err(|_| {
            parse_error(
                path,
                no,
                format!("expected `{key} N` with a whole number, found {value:?}"),
            )
        })
    };
    let height = number(header("height")?, "height", 2)?;
    let width = number(header("width")?, "width", 3)?;
    header("map")?;
    let mut costs = Vec::with_capacity(width as usize * height as usize);
    for row in 0..height as usize {
        let no = row + 5;
        let (_, line) = lines.next().ok_or_else(|| {
            parse_error(path, no, format!("expected {height} map rows, found {row}"))
        })?;
        if line.chars().count() != width as usize {
            return Err(parse_error(
                path,
                no,
                format!(
                    "expected a row of {width} characters, found {}",
                    line.chars().count()
                ),
            ));
        }
        costs.extend(line.chars().map(|ch| matches!(ch, '.' | 'G').then_some(1)));
    }
    Grid::new(width, height, costs).map_err(|e| parse_error(path, 1, e.to_string()))
}

/// Parses the text of a `.scen` file; `path` only labels errors.
///
/// # Errors
/// [`PlanError::Parse`] naming the line.
pub fn parse_scen(text: &str, path: &Path) -> Result<Vec<Agent>, PlanError> {
    let mut agents = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let no = i + 1;
        let line = line.trim_end_matches('\r');
        if i == 0 {
            if !line.starts_with("version") {
                return Err(parse_error(
                    path,
                    no,
                    format!("expected `version 1`, found {line:?}"),
                ));
            }
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split('\t').collect();
        if fields.len() < 8 {
            return Err(parse_error(
                path,
                no,
                format!(
                    "expected 9 tab-separated fields (bucket, map, width, height, start x, start y, goal x, goal y, length), found {}",
                    fields.len()
                ),
            ));
        }
        let coord = |idx: usize, what: &str| {
            fields[idx].trim().parse::<u32>().map_err(|_| {
                parse_error(
                    path,
                    no,
                    format!("{what}: expected a whole number, found {:?}", fields[idx]),
                )
            })
        };
        let start = Cell::new(coord(4, "start x")?, coord(5, "start y")?);
        let goal = Cell::new(coord(6, "goal x")?, coord(7, "goal y")?);
        agents.push(Agent::new(format!("agent{}", agents.len()), start, goal));
    }
    Ok(agents)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAP: &str = "type octile\nheight 2\nwidth 3\nmap\n.@.\n..T\n";

    #[test]
    fn a_map_parses_with_blocked_cells() {
        let grid = parse_map(MAP, Path::new("m.map")).unwrap();
        assert_eq!((grid.width(), grid.height()), (3, 2));
        assert_eq!(grid.cost(grid.id(Cell::new(1, 0)).unwrap()), None);
        assert_eq!(grid.cost(grid.id(Cell::new(1, 1)).unwrap()), Some(1));
        assert_eq!(grid.cost(grid.id(Cell::new(2, 1)).unwrap()), None);
    }

    #[test]
    fn malformed_maps_name_the_line() {
        let short = "type octile\nheight 2\nwidth 3\nmap\n.@.\n..\n";
        let err = parse_map(short, Path::new("m.map")).unwrap_err();
        assert!(matches!(err, PlanError::Parse { line: 6, .. }), "{err}");
        assert!(err.to_string().starts_with("m.map:6:"));
        let bad = "type octile\nheight x\nwidth 3\nmap\n";
        assert!(matches!(
            parse_map(bad, Path::new("m")),
            Err(PlanError::Parse { line: 2, .. })
        ));
        let missing = "type octile\nheight 2\n";
        assert!(matches!(
            parse_map(missing, Path::new("m")),
            Err(PlanError::Parse { .. })
        ));
    }

    #[test]
    fn a_scenario_parses_and_bad_lines_are_named() {
        let scen = "version 1\n0\tm.map\t3\t2\t0\t0\t2\t0\t2\n0\tm.map\t3\t2\t0\t1\t1\t1\t1\n";
        let agents = parse_scen(scen, Path::new("s.scen")).unwrap();
        assert_eq!(agents.len(), 2);
        assert_eq!(
            (agents[1].start, agents[1].goal),
            (Cell::new(0, 1), Cell::new(1, 1))
        );
        let bad = "version 1\n0\tm.map\t3\t2\t0\tzero\t2\t0\t2\n";
        let err = parse_scen(bad, Path::new("s.scen")).unwrap_err();
        assert!(matches!(err, PlanError::Parse { line: 2, .. }), "{err}");
        assert!(matches!(
            parse_scen("0\t1\n", Path::new("s")),
            Err(PlanError::Parse { line: 1, .. })
        ));
        assert!(matches!(
            parse_scen("version 1\n1\t2\t3\n", Path::new("s")),
            Err(PlanError::Parse { line: 2, .. })
        ));
    }
}
