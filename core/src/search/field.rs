//! Distance fields under the search's move rules, and the excess-length field of a problem.
//!
//! [`Searcher::distance_steps`] is a Dijkstra from one cell over its whole connected component
//! with the moves of the search (8-connected, no corner cutting). Lengths are kept, as in the
//! exact search modes, as counts of straight and diagonal steps, so that a length `a + b·√2` is
//! exact and two lengths are equal exactly when their counts are.
//!
//! [`Searcher::excess_field`] is, for every cell `v`, how much longer the shortest start → goal
//! path through `v` is than the shortest path: `δ(v) = d(s, v) + d(v, g) − d(s, g)` (the grid's
//! moves are symmetric, so `d(v, g)` is the field from the goal). `δ(v) = 0` exactly on the
//! cells of *some* optimal path; it is the supervised training target of the guidance models.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::Searcher;
use crate::error::{Endpoint, PlanError};
use crate::geometry::{SQRT2, add_move, steps_len};
use crate::map::Cell;

/// An unreachable or blocked cell in [`Searcher::excess_field`].
pub const UNREACHABLE: f32 = f32::INFINITY;

pub use crate::geometry::Steps;

#[derive(PartialEq)]
struct Item {
    key: f64,
    steps: Steps,
    cell: usize,
}

impl Eq for Item {}

impl Ord for Item {
    fn cmp(&self, o: &Self) -> Ordering {
        // A max-heap: the smallest key first, then the lowest index (deterministic pops).
        o.key.total_cmp(&self.key).then(o.cell.cmp(&self.cell))
    }
}

impl PartialOrd for Item {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

impl Searcher {
    /// Shortest-path lengths from `source` to every cell, row-major in image order, as step
    /// counts; `None` for blocked cells and cells not connected to `source`. O(n log n).
    pub fn distance_steps(&self, source: Cell) -> Result<Vec<Option<Steps>>, PlanError> {
        self.check_endpoint(Endpoint::Start, source)?;
        let (w, h) = (self.width as usize, self.height as usize);
        let mut dist: Vec<Option<Steps>> = vec![None; self.free.len()];
        let mut done = vec![false; self.free.len()];
        let mut heap = BinaryHeap::new();
        let s = self.pad(source);
        dist[s] = Some((0, 0));
        heap.push(Item {
            key: 0.0,
            steps: (0, 0),
            cell: s,
        });
        while let Some(Item { steps, cell, .. }) = heap.pop() {
            if done[cell] {
                continue;
            }
            done[cell] = true;
            let m = self.moves[cell];
            for k in 0..8 {
                if m & (1 << k) == 0 {
                    continue;
                }
                let j = (cell as isize + self.offsets[k]) as usize;
                if done[j] {
                    continue;
                }
                let next = add_move(steps, k);
                let key = steps_len(next);
                if dist[j].is_none_or(|d| key < steps_len(d)) {
                    dist[j] = Some(next);
                    heap.push(Item {
                        key,
                        steps: next,
                        cell: j,
                    });
                }
            }
        }
        let mut out = Vec::with_capacity(w * h);
        for r in 0..h {
            let row = (r + 1) * self.pw + 1;
            out.extend_from_slice(&dist[row..row + w]);
        }
        Ok(out)
    }

    /// Shortest-path lengths from `source` in cells (octile), [`UNREACHABLE`] where there is none.
    pub fn distance_field(&self, source: Cell) -> Result<Vec<f32>, PlanError> {
        Ok(self
            .distance_steps(source)?
            .into_iter()
            .map(|d| d.map_or(UNREACHABLE, |d| steps_len(d) as f32))
            .collect())
    }

    /// The excess length `δ(v) = d(s, v) + d(v, g) − d(s, g)` of every cell in cells, row-major:
    /// exactly 0 on the cells of an optimal path, positive elsewhere, [`UNREACHABLE`] on blocked
    /// cells and cells outside the start's component. Errors as the search for a start or goal
    /// outside the map or blocked, and [`PlanError::Unreachable`] when the goal cannot be reached.
    pub fn excess_field(&self, start: Cell, goal: Cell) -> Result<Vec<f32>, PlanError> {
        self.check_endpoint(Endpoint::Goal, goal)?;
        let ds = self.distance_steps(start)?;
        let goal_index = goal.row as usize * self.width as usize + goal.col as usize;
        let Some(total) = ds[goal_index] else {
            return Err(PlanError::Unreachable { start, goal });
        };
        let dg = self.distance_steps(goal)?;
        Ok(ds
            .iter()
            .zip(&dg)
            .map(|(s, g)| match (s, g) {
                (Some(s), Some(g)) => {
                    // Integer step differences first: the excess is exactly 0 on optimal cells.
                    let a = s.0 as i64 + g.0 as i64 - total.0 as i64;
                    let b = s.1 as i64 + g.1 as i64 - total.1 as i64;
                    (a as f64 + b as f64 * SQRT2).max(0.0) as f32
                }
                _ => UNREACHABLE,
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use crate::search::{Mode, SearchParams, search};

    fn grid(rows: &[&str]) -> Grid {
        let h = rows.len() as u32;
        let w = rows[0].len() as u32;
        let cells: Vec<u8> = rows
            .iter()
            .flat_map(|r| r.bytes().map(|b| u8::from(b == b'.')))
            .collect();
        Grid::from_free(w, h, cells).unwrap()
    }

    #[test]
    fn open_field_is_octile_distance() {
        let g = grid(&["......", "......", "......", "......"]);
        let s = Searcher::new(&g);
        let d = s.distance_field(Cell::new(1, 1)).unwrap();
        for r in 0..4u32 {
            for c in 0..6u32 {
                let want = crate::geometry::octile(Cell::new(1, 1), Cell::new(c, r)) as f32;
                assert_eq!(d[(r * 6 + c) as usize], want, "cell ({c}, {r})");
            }
        }
    }

    #[test]
    fn walls_and_corners_lengthen_the_field_and_islands_are_unreachable() {
        // Column 2 is a wall except its bottom row; (5, 0) is walled off by (4, 0), (4, 1), (5, 1).
        let g = grid(&["..#.#.", "..#.##", "......"]);
        let s = Searcher::new(&g);
        let d = s.distance_field(Cell::new(0, 0)).unwrap();
        // (3, 0): round the wall through row 2, and the corner rule forbids the diagonal
        // (2, 2) -> (3, 1) past the wall at (2, 1): √2 + 5.
        let at = |c: u32, r: u32| d[(r * 6 + c) as usize];
        assert_eq!(at(3, 0), (SQRT2 + 5.0) as f32);
        assert_eq!(at(2, 0), UNREACHABLE, "a wall");
        assert_eq!(at(5, 0), UNREACHABLE, "an island");
        // The search agrees with the field on every reachable cell.
        for r in 0..3u32 {
            for c in 0..6u32 {
                if at(c, r).is_finite() {
                    let out = search(
                        &g,
                        Cell::new(0, 0),
                        Cell::new(c, r),
                        Mode::Dijkstra,
                        &SearchParams::default(),
                    )
                    .unwrap();
                    assert_eq!(out.cost as f32, at(c, r), "cell ({c}, {r})");
                }
            }
        }
    }

    #[test]
    fn excess_is_zero_exactly_on_optimal_cells() {
        let g = grid(&[".........", "...###...", ".........", "........."]);
        let s = Searcher::new(&g);
        let (start, goal) = (Cell::new(0, 1), Cell::new(8, 1));
        let e = s.excess_field(start, goal).unwrap();
        let out = search(&g, start, goal, Mode::Dijkstra, &SearchParams::default()).unwrap();
        for &i in &out.path {
            assert_eq!(e[i as usize], 0.0, "path cell {i}");
        }
        let zero = e.iter().filter(|&&v| v == 0.0).count();
        assert!(
            zero > out.path.len(),
            "the wall can be passed above or below: {zero} optimal cells"
        );
        // Above and below the wall are symmetric; the wall is unreachable.
        assert_eq!(e[9 + 3], UNREACHABLE);
        for (i, &v) in e.iter().enumerate() {
            if v.is_finite() {
                let c = Cell::new(i as u32 % 9, i as u32 / 9);
                let via = search(&g, start, c, Mode::Dijkstra, &SearchParams::default())
                    .unwrap()
                    .cost
                    + search(&g, c, goal, Mode::Dijkstra, &SearchParams::default())
                        .unwrap()
                        .cost;
                assert!(
                    (f64::from(v) - (via - out.cost)).abs() < 1e-5,
                    "cell {c}: {v} vs {}",
                    via - out.cost
                );
            }
        }
    }

    #[test]
    fn bad_endpoints_are_errors() {
        let g = grid(&["..#", "..#", "###"]);
        let s = Searcher::new(&g);
        assert!(matches!(
            s.distance_field(Cell::new(3, 0)),
            Err(PlanError::CellOutsideMap { .. })
        ));
        assert!(matches!(
            s.excess_field(Cell::new(0, 0), Cell::new(2, 0)),
            Err(PlanError::Occupied {
                which: Endpoint::Goal,
                ..
            })
        ));
        let g = grid(&["..#.", "..#."]);
        let s = Searcher::new(&g);
        assert!(matches!(
            s.excess_field(Cell::new(0, 0), Cell::new(3, 0)),
            Err(PlanError::Unreachable { .. })
        ));
    }
}
