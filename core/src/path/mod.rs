//! Post-processing of a found path: its length, its validity under the search's moves,
//! headings along it ([`heading`]) and shortening ([`shorten`]).

pub mod heading;
pub mod shorten;

pub use heading::{normalize_angle, orient};

use crate::geometry::{step_between, steps_len};
use crate::grid::Grid;
use crate::map::Cell;

/// Octile length in cells of a path of flat indices, summed step by step in path order (a step
/// that is not a move of the search counts as in [`crate::geometry::step_between`]).
pub fn path_cost(width: u32, path: &[u32]) -> f64 {
    path.windows(2).fold(0.0, |cost, p| {
        cost + steps_len(step_between(width, p[0], p[1]))
    })
}

/// Checks that a path is valid on a grid: starts and ends where asked, every cell free, every
/// step one of the 8 moves, no diagonal step cuts a blocked corner. Returns the first problem.
pub fn validate_path(grid: &Grid, path: &[u32], start: Cell, goal: Cell) -> Result<(), String> {
    let first = *path.first().ok_or("empty path")?;
    let last = *path.last().unwrap();
    if grid.cell(first as usize) != start {
        return Err(format!(
            "path starts at {} not {}",
            grid.cell(first as usize),
            start
        ));
    }
    if grid.cell(last as usize) != goal {
        return Err(format!(
            "path ends at {} not {}",
            grid.cell(last as usize),
            goal
        ));
    }
    for (i, &p) in path.iter().enumerate() {
        if p as usize >= grid.len() || !grid.is_free(grid.cell(p as usize)) {
            return Err(format!("path cell {i} ({}) is not free", p));
        }
    }
    for pair in path.windows(2) {
        let (a, b) = (grid.cell(pair[0] as usize), grid.cell(pair[1] as usize));
        let dc = b.col as i64 - a.col as i64;
        let dr = b.row as i64 - a.row as i64;
        if dc.abs() > 1 || dr.abs() > 1 || (dc == 0 && dr == 0) {
            return Err(format!("step {a} -> {b} is not an 8-connected move"));
        }
        if dc != 0 && dr != 0 {
            let c1 = Cell::new(b.col, a.row);
            let c2 = Cell::new(a.col, b.row);
            if !grid.is_free(c1) || !grid.is_free(c2) {
                return Err(format!("diagonal step {a} -> {b} cuts a blocked corner"));
            }
        }
    }
    Ok(())
}
