//! The grid: cells, step costs and 4-connected neighbours.
//!
//! Cells are stored row-major in a flat vector and addressed by [`CellId`]; each free cell keeps
//! its precomputed neighbour list so the searches never re-check bounds or obstacles.
//!
//! Invariants: every step cost is an integer ≥ 1 (blocked cells have none); neighbour lists hold
//! only free cells, in a fixed order (up, left, right, down), which keeps every search deterministic.

use std::fmt;

use super::PlanError;

/// A cell by coordinates: `x` is the column, `y` the row (0-based, row 0 at the top, as in MovingAI).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub struct Cell {
    /// The column.
    pub x: u32,
    /// The row.
    pub y: u32,
}

impl Cell {
    /// The cell at column `x`, row `y`.
    pub fn new(x: u32, y: u32) -> Cell {
        Cell { x, y }
    }
}

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}, {})", self.x, self.y)
    }
}

/// A cell by its row-major index in a [`Grid`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CellId(pub u32);

impl CellId {
    /// The index as `usize`, for indexing per-cell tables.
    pub fn idx(self) -> usize {
        self.0 as usize
    }
}

/// A 4-connected grid with a step cost per cell: `None` is blocked, `Some(c)` with `c ≥ 1` is free.
#[derive(Clone, PartialEq, Eq)]
pub struct Grid {
    width: u32,
    height: u32,
    costs: Vec<Option<u32>>,
    /// Start of each cell's neighbours in `neighbours` (length = cells + 1).
    offsets: Vec<u32>,
    neighbours: Vec<CellId>,
    uniform: bool,
    min_cost: u32,
    max_cost: u32,
}

impl Grid {
    /// Builds a grid from row-major step costs (`costs[y * width + x]`).
    ///
    /// # Errors
    /// [`PlanError::EmptyGrid`] for a zero-sized grid or one without a free cell,
    /// [`PlanError::GridSize`] when `costs` does not hold `width × height` entries and
    /// [`PlanError::ZeroCost`] for a free cell whose cost is 0.
    pub fn new(width: u32, height: u32, costs: Vec<Option<u32>>) -> Result<Grid, PlanError> {
        let n_cells = width as usize * height as usize;
        if n_cells == 0 {
            return Err(PlanError::EmptyGrid);
        }
        if costs.len() != n_cells {
            return Err(PlanError::GridSize {
                width,
                height,
                found: costs.len(),
            });
        }
        if let Some(i) = costs.iter().position(|c| *c == Some(0)) {
            return Err(PlanError::ZeroCost {
                cell: Cell::new(i as u32 % width, i as u32 / width),
            });
        }
        if costs.iter().all(Option::is_none) {
            return Err(PlanError::EmptyGrid);
        }
        let mut offsets = Vec::with_capacity(n_cells + 1);
        let mut neighbours = Vec::new();
        for y in 0..height {
            for x in 0..width {
                offsets.push(neighbours.len() as u32);
                if costs[(y * width + x) as usize].is_none() {
                    continue;
                }
                let candidates = [
                    (y > 0).then(|| (x, y - 1)),
                    (x > 0).then(|| (x - 1, y)),
                    (x + 1 < width).then(|| (x + 1, y)),
                    (y + 1 < height).then(|| (x, y + 1)),
                ];
                for (nx, ny) in candidates.into_iter().flatten() {
                    let id = ny * width + nx;
                    if costs[id as usize].is_some() {
                        neighbours.push(CellId(id));
                    }
                }
            }
        }
        offsets.push(neighbours.len() as u32);
        let mut free = costs.iter().flatten();
        let first = free.next().copied();
        let uniform = free.all(|c| Some(*c) == first);
        let min_cost = costs.iter().flatten().copied().min().unwrap_or(1);
        let max_cost = costs.iter().flatten().copied().max().unwrap_or(1);
        Ok(Grid {
            min_cost,
            max_cost,
            width,
            height,
            costs,
            offsets,
            neighbours,
            uniform,
        })
    }

    /// Builds a unit-cost grid from ASCII rows: `.` free, `#` or `@` blocked, digits `1`–`9` a cost.
    ///
    /// # Errors
    /// [`PlanError::Ascii`] for rows of different lengths or other characters, and the errors of
    /// [`Grid::new`].
    pub fn from_ascii(text: &str) -> Result<Grid, PlanError> {
        let rows: Vec<&str> = text
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect();
        let width = rows.first().map_or(0, |r| r.chars().count());
        let mut costs = Vec::with_capacity(width * rows.len());
        for (row_idx, row) in rows.iter().enumerate() {
            if row.chars().count() != width {
                return Err(PlanError::Ascii {
                    row: row_idx,
                    message: format!("expected {width} characters, found {}", row.chars().count()),
                });
            }
            for ch in row.chars() {
                costs.push(match ch {
                    '.' => Some(1),
                    '#' | '@' => None,
                    '1'..='9' => Some(ch as u32 - '0' as u32),
                    other => {
                        return Err(PlanError::Ascii {
                            row: row_idx,
                            message: format!("unexpected character {other:?}"),
                        });
                    }
                });
            }
        }
        Grid::new(width as u32, rows.len() as u32, costs)
    }

    /// The number of columns.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// The number of rows.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The number of cells, free or blocked.
    pub fn n_cells(&self) -> usize {
        self.costs.len()
    }

    /// True when every free cell has the same step cost (rectangle and corridor reasoning need it).
    pub fn is_uniform(&self) -> bool {
        self.uniform
    }

    /// The cheapest step cost of any free cell: every step costs at least this.
    pub fn min_cost(&self) -> u32 {
        self.min_cost
    }

    /// The dearest step cost of any free cell: a path costing `c` takes at least
    /// `c / max_cost` steps.
    pub fn max_cost(&self) -> u32 {
        self.max_cost
    }

    /// The id of `cell`, or `None` outside the grid.
    pub fn id(&self, cell: Cell) -> Option<CellId> {
        (cell.x < self.width && cell.y < self.height).then(|| CellId(cell.y * self.width + cell.x))
    }

    /// The coordinates of `id`.
    pub fn cell(&self, id: CellId) -> Cell {
        Cell::new(id.0 % self.width, id.0 / self.width)
    }

    /// The step cost of entering or staying in `id`; `None` when blocked.
    pub fn cost(&self, id: CellId) -> Option<u32> {
        self.costs[id.idx()]
    }

    /// The step cost of a cell the caller knows to be free; blocked cells count as 0.
    pub(crate) fn free_cost(&self, id: CellId) -> u64 {
        u64::from(self.costs[id.idx()].unwrap_or(0))
    }

    /// The free 4-neighbours of `id` (none for a blocked cell).
    pub fn neighbours(&self, id: CellId) -> &[CellId] {
        let start = self.offsets[id.idx()] as usize;
        let end = self.offsets[id.idx() + 1] as usize;
        &self.neighbours[start..end]
    }

    /// True when `a` and `b` are 4-neighbours.
    pub fn adjacent(&self, a: CellId, b: CellId) -> bool {
        self.neighbours(a).contains(&b)
    }
}

impl fmt::Debug for Grid {
    /// Draws the grid: `#` blocked, `.` cost 1, digits for costs 2–9, `+` above.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "Grid {}x{}", self.width, self.height)?;
        for y in 0..self.height {
            for x in 0..self.width {
                let ch = match self.costs[(y * self.width + x) as usize] {
                    None => '#',
                    Some(1) => '.',
                    Some(c @ 2..=9) => char::from(b'0' + c as u8),
                    Some(_) => '+',
                };
                write!(f, "{ch}")?;
            }
            writeln!(f)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbours_skip_blocked_cells_and_edges() {
        let grid = Grid::from_ascii("..#\n.3.\n...").unwrap();
        let centre = grid.id(Cell::new(1, 1)).unwrap();
        let around: Vec<Cell> = grid
            .neighbours(centre)
            .iter()
            .map(|&c| grid.cell(c))
            .collect();
        assert_eq!(
            around,
            [
                Cell::new(1, 0),
                Cell::new(0, 1),
                Cell::new(2, 1),
                Cell::new(1, 2)
            ]
        );
        let corner = grid.id(Cell::new(1, 0)).unwrap();
        let around: Vec<Cell> = grid
            .neighbours(corner)
            .iter()
            .map(|&c| grid.cell(c))
            .collect();
        assert_eq!(around, [Cell::new(0, 0), Cell::new(1, 1)]);
        assert_eq!(grid.cost(centre), Some(3));
        assert!(!grid.is_uniform());
        assert!(
            grid.neighbours(grid.id(Cell::new(2, 0)).unwrap())
                .is_empty()
        );
    }

    #[test]
    fn bad_grids_are_errors() {
        assert!(matches!(Grid::from_ascii(""), Err(PlanError::EmptyGrid)));
        assert!(matches!(
            Grid::from_ascii("##\n##"),
            Err(PlanError::EmptyGrid)
        ));
        assert!(matches!(
            Grid::from_ascii("..\n."),
            Err(PlanError::Ascii { row: 1, .. })
        ));
        assert!(matches!(
            Grid::new(2, 1, vec![Some(0), Some(1)]),
            Err(PlanError::ZeroCost { .. })
        ));
        assert!(matches!(
            Grid::new(2, 2, vec![Some(1)]),
            Err(PlanError::GridSize { .. })
        ));
    }
}
