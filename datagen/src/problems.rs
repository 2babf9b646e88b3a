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

use vitastar_core::geometry::{path_steps, steps_len};
use vitastar_core::search::{Mode, NoObserver, SearchParams, Searcher};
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

/// Shortest-path lengths from `goal` to every cell, in cells; `f64::INFINITY` where unreachable
/// or blocked: the core's distance field under the search's moves
/// ([`Searcher::distance_steps`]), each length evaluated once from its exact step counts.
pub fn distance_field(searcher: &Searcher, goal: Cell) -> Result<Vec<f64>, DataError> {
    Ok(searcher
        .distance_steps(goal)?
        .into_iter()
        .map(|d| d.map_or(f64::INFINITY, steps_len))
        .collect())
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
    let goal_cell = grid.cell(goal);
    let mut searcher = Searcher::new(grid);
    let field = distance_field(&searcher, goal_cell)?;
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
        let (straight, diagonal) = path_steps(grid.width, &dj.path);
        let opt_dist = steps_len((straight, diagonal));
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
            // Step counts of a path are at most the map's cells (below 2^26).
            straight: straight as u32,
            diagonal: diagonal as u32,
            max_dist: dmax,
            path: dj.path,
            astar_expansions: a.expansions as u32,
        });
    }
    Ok(Some(out))
}
