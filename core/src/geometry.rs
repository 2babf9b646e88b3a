//! Grid geometry shared by every search, field and path routine: cells and the size limits of a
//! grid, the 8 moves, their lengths, the octile distance and exact step counts.
//!
//! - **Moves.** [`MOVES`] lists the 8-connected moves as `(dcol, drow)`: indices 0..4 straight,
//!   4..8 diagonal. A straight move has length 1 and a diagonal one √2 (octile metric, cells).
//!   Whether a move is allowed (free target, no corner cutting) is the grid's business
//!   ([`crate::search`] states the rule).
//! - **Octile distance.** Between cells `dx` and `dy` apart:
//!   `oct = (max(dx, dy) − min(dx, dy)) + √2 · min(dx, dy)`, the length of the shortest
//!   obstacle-free path and the exact modes' heuristic.
//! - **Step counts.** Exact lengths are kept as [`Steps`], counts of straight and diagonal steps,
//!   and evaluated once as `straight + diagonal · √2` ([`steps_len`]): two lengths compare equal
//!   exactly when their counts are equal, so ties are real ties.

use serde::{Deserialize, Serialize};

/// Largest width or height accepted for a map, in cells. Larger maps are refused before any
/// allocation (a header claiming 10⁶ × 10⁶ cells must not allocate a terabyte).
pub const MAX_SIDE: u32 = 16_384;
/// Largest number of cells accepted for a map (`width * height`): 2²⁶ ≈ 67 M cells.
pub const MAX_CELLS: u64 = 1 << 26;

/// A cell in image pixel coordinates (row 0 = top image row).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Cell {
    pub col: u32,
    pub row: u32,
}

impl Cell {
    pub const fn new(col: u32, row: u32) -> Self {
        Self { col, row }
    }
}

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({}, {})", self.col, self.row)
    }
}

/// √2, the length of a diagonal move in cells.
pub const SQRT2: f64 = std::f64::consts::SQRT_2;

/// The 8 moves as `(dcol, drow)`: 0..4 straight, 4..8 diagonal.
pub const MOVES: [(i32, i32); 8] = [
    (1, 0),
    (0, 1),
    (-1, 0),
    (0, -1),
    (1, 1),
    (-1, 1),
    (-1, -1),
    (1, -1),
];

/// True for the diagonal moves of [`MOVES`] (indices 4..8).
#[inline(always)]
pub const fn is_diagonal(k: usize) -> bool {
    k >= 4
}

/// An exact length as (straight steps, diagonal steps).
pub type Steps = (u64, u64);

/// The length `straight + diagonal · √2` of step counts, in cells.
#[inline(always)]
pub fn steps_len((straight, diagonal): Steps) -> f64 {
    straight as f64 + diagonal as f64 * SQRT2
}

/// `s` plus one move `k` of [`MOVES`].
#[inline(always)]
pub fn add_move((straight, diagonal): Steps, k: usize) -> Steps {
    if is_diagonal(k) {
        (straight, diagonal + 1)
    } else {
        (straight + 1, diagonal)
    }
}

/// The octile distance of an offset of `dx` columns and `dy` rows, as step counts.
#[inline(always)]
pub fn octile_steps(dx: u64, dy: u64) -> Steps {
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    (hi - lo, lo)
}

/// The octile distance of an offset of `dx` columns and `dy` rows (non-negative), in cells.
#[inline(always)]
pub fn octile_len(dx: f64, dy: f64) -> f64 {
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    (hi - lo) + SQRT2 * lo
}

/// Octile distance between two cells, in cells (the heuristic `h0` of the search).
#[inline]
pub fn octile(a: Cell, b: Cell) -> f64 {
    let dx = (a.col as f64 - b.col as f64).abs();
    let dy = (a.row as f64 - b.row as f64).abs();
    octile_len(dx, dy)
}

/// The step counts of the step between flat indices `a` and `b` of a grid `width` cells wide: a
/// diagonal neighbour is one diagonal step; anything else counts its Manhattan length as
/// straight steps (so a path with a gap still gets a length).
#[inline]
pub fn step_between(width: u32, a: u32, b: u32) -> Steps {
    let w = i64::from(width);
    let (a, b) = (i64::from(a), i64::from(b));
    let (dc, dr) = ((a % w - b % w).abs(), (a / w - b / w).abs());
    if dc == 1 && dr == 1 {
        (0, 1)
    } else {
        ((dc + dr) as u64, 0)
    }
}

/// Straight and diagonal step counts of a path of flat indices (see [`step_between`]).
pub fn path_steps(width: u32, path: &[u32]) -> Steps {
    path.windows(2).fold((0, 0), |(s, d), p| {
        let (a, b) = step_between(width, p[0], p[1]);
        (s + a, d + b)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn octile_agrees_with_its_step_counts() {
        for dx in 0..9u64 {
            for dy in 0..9u64 {
                let want = octile_len(dx as f64, dy as f64);
                assert_eq!(steps_len(octile_steps(dx, dy)), want);
                let c = Cell::new(dx as u32, 0);
                assert_eq!(octile(Cell::new(0, dy as u32), c), want);
            }
        }
        assert_eq!(octile_len(3.0, 1.0), 2.0 + SQRT2);
    }

    #[test]
    fn moves_are_four_straight_then_four_diagonal() {
        for (k, &(dc, dr)) in MOVES.iter().enumerate() {
            assert_eq!(is_diagonal(k), dc != 0 && dr != 0, "move {k}");
            assert_eq!(
                add_move((0, 0), k),
                octile_steps(dc.unsigned_abs().into(), dr.unsigned_abs().into())
            );
        }
    }

    #[test]
    fn path_steps_count_diagonals_and_gaps() {
        // Width 10: 0 -> 11 diagonal, 11 -> 12 straight, 12 -> 14 a gap of two straight steps.
        assert_eq!(path_steps(10, &[0, 11, 12, 14]), (3, 1));
        assert_eq!(path_steps(10, &[5]), (0, 0));
    }
}
