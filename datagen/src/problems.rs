//! Start/goal problems on a map and their ground truth (Neural A*'s protocol in our metric).
//!
//! - **Connectivity** is the move rule of the search: 8-connected without corner cutting. (A
//!   diagonal move needs both orthogonal cells free, so the components are exactly the
//!   4-connected ones.) Only the largest free component is used; ties go to the component
//!   holding the lowest flat index.
//! - **Goal**: uniform among the component's cells that lie in one of the four corner squares
//!   of side `round(corner_frac · size)` (both the column and the row in an outer band); when
//!   there are none, uniform over the whole component.
//! - **Distances**: a Dijkstra distance field from the goal with octile step lengths and no
//!   corner cutting (the move graph is symmetric, so this is the distance *to* the goal).
//!   `dmax` = the largest finite distance.
//! - **Bands**: band `k` of `[0.55, 0.70)`, `[0.70, 0.85)`, `[0.85, 1.00]` × `dmax`.
//!   A map is used only when all three bands hold at least one cell.
//! - **Starts**: [`StartRule::RandomBand`] picks a band uniformly, then a cell uniformly in it,
//!   for each problem; [`StartRule::PerBand`] takes `k` distinct cells per band (all of them,
//!   repeated in order, when a band has fewer than `k`).
//! - **Ground truth**: [`vitastar_core::search`] with `Mode::Dijkstra` from start to goal gives
//!   the optimal path (start and goal both included); `opt_dist` is its octile length evaluated
//!   from its step counts as `straight + diagonal · √2` (so every optimal path gives the same
//!   bits), equal to the distance field exactly and to the search's `cost` to 1e-9 relative.
//!   `Mode::AStar` gives the plain A*
//!   expansion count (goal included) and must find the same length.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use vitastar_core::search::{Mode, NoObserver, SQRT2, SearchParams, Searcher};
use vitastar_core::{Cell, Grid};

use crate::error::DataError;
use crate::rng::Rng;

/// Distance bands as fractions of the largest finite distance to the goal.
pub const BANDS: [(f64, f64); 3] = [(0.55, 0.70), (0.70, 0.85), (0.85, 1.00)];

/// How starts are drawn for a map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StartRule {
    /// `count` problems, each in a band chosen uniformly (the training protocol).
    RandomBand { count: usize },
    /// `per_band` problems in each of the three bands, band 0 first (the test protocol).
    PerBand { per_band: usize },
}

/// Problem-sampling settings.
#[derive(Clone, Copy, Debug)]
pub struct ProblemSpec {
    pub starts: StartRule,
    /// Side of the goal corner squares as a fraction of the map side (Neural A*: 0.25).
    pub corner_frac: f64,
    /// The largest free component must hold at least this fraction of the cells.
    pub min_component_frac: f64,
}

/// One start/goal problem with its ground truth.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    pub start: Cell,
    pub goal: Cell,
    /// Band index 0..3.
    pub band: u8,
    /// Optimal octile distance from start to goal, in cells: `straight + diagonal · √2`.
    pub opt_dist: f64,
    /// Straight steps of the optimal path.
    pub straight: u32,
    /// Diagonal steps of the optimal path.
    pub diagonal: u32,
    /// Largest finite distance to the goal on this map (the band reference).
    pub max_dist: f64,
    /// An optimal path as flat indices, start first, goal last.
    pub path: Vec<u32>,
    /// Expansions of plain A* (goal included).
    pub astar_expansions: u32,
}

/// Labels of the largest component under the move rule: `true` on its cells.
pub fn largest_component(free: &[u8], w: usize, h: usize) -> (Vec<bool>, usize) {
    let mut label = vec![u32::MAX; w * h];
    let mut best = (0usize, u32::MAX);
    let mut queue = Vec::new();
    let mut next = 0u32;
    for s in 0..w * h {
        if free[s] == 0 || label[s] != u32::MAX {
            continue;
        }
        label[s] = next;
        queue.clear();
        queue.push(s);
        let mut n = 0;
        while let Some(i) = queue.pop() {
            n += 1;
            let (c, r) = (i % w, i / w);
            let mut visit = |j: usize| {
                if free[j] != 0 && label[j] == u32::MAX {
                    label[j] = next;
                    queue.push(j);
                }
            };
            if c + 1 < w {
                visit(i + 1);
            }
            if c > 0 {
                visit(i - 1);
            }
            if r + 1 < h {
                visit(i + w);
            }
            if r > 0 {
                visit(i - w);
            }
        }
        if n > best.0 {
            best = (n, next);
        }
        next += 1;
    }
    (
        label.iter().map(|&l| l == best.1 && best.0 > 0).collect(),
        best.0,
    )
}

#[derive(PartialEq)]
struct Item(f64, u32);
impl Eq for Item {}
impl Ord for Item {
    fn cmp(&self, o: &Self) -> Ordering {
        // Min-heap on distance, then on index.
        o.0.total_cmp(&self.0).then_with(|| o.1.cmp(&self.1))
    }
}
impl PartialOrd for Item {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Dijkstra distances (octile, no corner cutting) from `goal` to every cell; `f64::INFINITY`
/// where unreachable or blocked. Lengths are kept as exact counts of straight and diagonal
/// steps and evaluated as `straight + diagonal · √2`, as the exact modes of the search do.
pub fn distance_field(free: &[u8], w: usize, h: usize, goal: usize) -> Vec<f64> {
    let mut d = vec![f64::INFINITY; w * h];
    let mut steps = vec![(0u32, 0u32); w * h];
    if free[goal] == 0 {
        return d;
    }
    let ok = |c: i64, r: i64| {
        c >= 0
            && r >= 0
            && (c as usize) < w
            && (r as usize) < h
            && free[r as usize * w + c as usize] != 0
    };
    let mut heap = BinaryHeap::new();
    d[goal] = 0.0;
    heap.push(Item(0.0, goal as u32));
    while let Some(Item(du, u)) = heap.pop() {
        let u = u as usize;
        if du > d[u] {
            continue;
        }
        let (c, r) = ((u % w) as i64, (u / w) as i64);
        let (a, b) = steps[u];
        for (dc, dr) in [
            (1, 0),
            (0, 1),
            (-1, 0),
            (0, -1),
            (1, 1),
            (-1, 1),
            (-1, -1),
            (1, -1),
        ] {
            let (nc, nr) = (c + dc, r + dr);
            if !ok(nc, nr) {
                continue;
            }
            let (na, nb) = if dc != 0 && dr != 0 {
                if !ok(c + dc, r) || !ok(c, r + dr) {
                    continue;
                }
                (a, b + 1)
            } else {
                (a + 1, b)
            };
            let v = nr as usize * w + nc as usize;
            let nd = na as f64 + nb as f64 * SQRT2;
            if nd < d[v] {
                d[v] = nd;
                steps[v] = (na, nb);
                heap.push(Item(nd, v as u32));
            }
        }
    }
    d
}

/// Straight and diagonal step counts of a path of flat indices on a grid of width `width`.
pub fn step_counts(width: u32, path: &[u32]) -> (u32, u32) {
    let w = width as i64;
    let (mut s, mut d) = (0, 0);
    for pair in path.windows(2) {
        let (a, b) = (pair[0] as i64, pair[1] as i64);
        if a % w != b % w && a / w != b / w {
            d += 1;
        } else {
            s += 1;
        }
    }
    (s, d)
}

/// True when flat index `i` lies in one of the four corner squares of side `q`.
pub fn in_corner(i: usize, w: usize, h: usize, q: usize) -> bool {
    let (c, r) = (i % w, i / w);
    (c < q || c >= w.saturating_sub(q)) && (r < q || r >= h.saturating_sub(q))
}

/// The cells of each band, in increasing flat index.
pub fn band_cells(field: &[f64], dmax: f64) -> [Vec<u32>; 3] {
    let mut out: [Vec<u32>; 3] = Default::default();
    for (i, &d) in field.iter().enumerate() {
        if !d.is_finite() {
            continue;
        }
        let f = d / dmax;
        for (k, &(lo, hi)) in BANDS.iter().enumerate() {
            let inside = if k == 2 {
                f >= lo && f <= hi
            } else {
                f >= lo && f < hi
            };
            if inside {
                out[k].push(i as u32);
            }
        }
    }
    out
}

/// Draws the problems of one map, or `Ok(None)` when the map is unusable (component too small,
/// a band empty). `Err` only on an internal inconsistency of the ground truth.
pub fn sample(
    grid: &Grid,
    spec: &ProblemSpec,
    rng: &mut Rng,
) -> Result<Option<Vec<Problem>>, DataError> {
    let (w, h) = (grid.width as usize, grid.height as usize);
    let free = grid.free_cells();
    let (comp, comp_n) = largest_component(free, w, h);
    if comp_n < 2 || (comp_n as f64) < spec.min_component_frac * (w * h) as f64 {
        return Ok(None);
    }
    let q = ((spec.corner_frac * w.min(h) as f64).round() as usize).max(1);
    let mut candidates: Vec<u32> = (0..w * h)
        .filter(|&i| comp[i] && in_corner(i, w, h, q))
        .map(|i| i as u32)
        .collect();
    if candidates.is_empty() {
        candidates = (0..w * h).filter(|&i| comp[i]).map(|i| i as u32).collect();
    }
    let goal = *rng.pick(&candidates) as usize;
    let field = distance_field(free, w, h, goal);
    let dmax = field
        .iter()
        .copied()
        .filter(|d| d.is_finite())
        .fold(0.0, f64::max);
    if dmax <= 0.0 {
        return Ok(None);
    }
    let bands = band_cells(&field, dmax);
    if bands.iter().any(|b| b.is_empty()) {
        return Ok(None);
    }
    let mut picks: Vec<(u8, u32)> = Vec::new();
    match spec.starts {
        StartRule::RandomBand { count } => {
            for _ in 0..count {
                let k = rng.below(3) as usize;
                picks.push((k as u8, *rng.pick(&bands[k])));
            }
        }
        StartRule::PerBand { per_band } => {
            for (k, cells) in bands.iter().enumerate() {
                if cells.len() >= per_band {
                    // Partial Fisher-Yates: `per_band` distinct cells.
                    let mut v = cells.clone();
                    for i in 0..per_band {
                        let j = i + rng.below((v.len() - i) as u64) as usize;
                        v.swap(i, j);
                        picks.push((k as u8, v[i]));
                    }
                } else {
                    for i in 0..per_band {
                        picks.push((k as u8, cells[i % cells.len()]));
                    }
                }
            }
        }
    }
    let goal_cell = grid.cell(goal);
    let mut searcher = Searcher::new(grid);
    let params = SearchParams::default();
    let mut out = Vec::with_capacity(picks.len());
    for (band, s) in picks {
        let start = grid.cell(s as usize);
        let dj = searcher.search(start, goal_cell, Mode::Dijkstra, &params, &mut NoObserver)?;
        let expected = field[s as usize];
        if !dj.found || (dj.cost - expected).abs() > 1e-9 * expected.max(1.0) {
            return Err(DataError::Inconsistent(format!(
                "dijkstra {start} -> {goal_cell}: found {} cost {} but the distance field says {expected}",
                dj.found, dj.cost
            )));
        }
        let (straight, diagonal) = step_counts(grid.width, &dj.path);
        let opt_dist = straight as f64 + diagonal as f64 * SQRT2;
        if opt_dist != expected {
            return Err(DataError::Inconsistent(format!(
                "dijkstra {start} -> {goal_cell}: path of {straight} straight + {diagonal} diagonal steps = {opt_dist}, distance field {expected}"
            )));
        }
        let a = searcher.search(start, goal_cell, Mode::AStar, &params, &mut NoObserver)?;
        if !a.found || (a.cost - dj.cost).abs() > 1e-9 * expected.max(1.0) {
            return Err(DataError::Inconsistent(format!(
                "a* {start} -> {goal_cell}: found {} cost {} but dijkstra found {}",
                a.found, a.cost, dj.cost
            )));
        }
        out.push(Problem {
            start,
            goal: goal_cell,
            band,
            opt_dist,
            straight,
            diagonal,
            max_dist: dmax,
            path: dj.path,
            astar_expansions: a.expansions as u32,
        });
    }
    Ok(Some(out))
}
