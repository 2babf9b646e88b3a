//! Path shortening: replaces stretches of a found path by octile-shortest ones through free cells.
//!
//! The guided search is not optimal: its paths often run one cell beside an optimal one, or take
//! a diagonal step too early, and end up 1–4 % longer. Most of that excess is local. This pass
//! removes it without a second search: it never opens a heap, never expands a node, and reads
//! only the grid cells between points of the path.
//!
//! # Definition
//! Between two cells `a` and `b` an *octile-shortest* path is one of octile length
//! `oct(a, b) = (max(dx, dy) − min(dx, dy)) + √2·min(dx, dy)`: it uses only the diagonal move
//! towards `b` and the straight move along the longer axis towards `b`. Such a path is *free*
//! when all its cells are free and its diagonal steps cut no blocked corner (the search's moves).
//!
//! One pass over a path `p0 … pn`:
//! 1. A *shortcut* `(i, j)`, `i + 2 ≤ j ≤ i + window`, is a pair of path points whose own
//!    stretch of path is longer than `oct(pi, pj)` (by more than 1e-9 cells) and between which a
//!    free octile-shortest path exists. Every step `(i, i + 1)` of the path is kept available
//!    too, with its own length, even when it is not a move of the search.
//! 2. The pass picks the chain of points `0 = v0 < v1 < … < vt = n` that minimises the summed
//!    octile lengths of its shortcuts (dynamic programming over the points in path order, lengths
//!    kept as exact counts of straight and diagonal steps; ties go to the earliest previous point).
//! 3. Each link `(vk, vk+1)` whose own stretch of path is longer than its octile length (by more
//!    than 1e-9 cells) is replaced by the free octile-shortest path that stays closest to the
//!    straight segment between its ends (traced back from `vk+1`: at each step the predecessor
//!    nearer the segment, a tie to the diagonal move). The other links keep their own stretch.
//!    A link that returns to the cell it left (a loop) is cut out.
//!
//! [`shorten`] repeats passes while a pass makes the path shorter, at most `max_passes` times.
//! The result starts and ends where the input does, is a valid path under the search's moves, and
//! is never longer; an already optimal path (A*'s, Dijkstra's) comes back unchanged. The work is
//! at most `passes · n · 8 · window · (window + 1) / 2` cell reads (a reachability sweep over a
//! cone of `window · (window + 1) / 2` cells per path point and per direction octant it needs).
//! In practice far less: only points with candidate shortcuts sweep, a sweep covers only the
//! cells that can lie on a path to a candidate, and it stops where nothing is reachable.
//!
//! # On a costmap
//! [`shorten_on_costmap`] runs the same passes with costmap costs in place of octile lengths
//! (the step costs of the costmap searches, [`crate::search::step_costs`]): a stretch's cost is
//! the sum of its steps' costs, a shortcut `(i, j)` is the *least-cost* free octile-shortest path
//! between the two points (dynamic programming over the cone, exact integer weight sums), and it
//! is a candidate only when it costs less than its own stretch of path; the chain minimises the
//! summed costs, and each replaced link is traced along a least-cost path (ties as above, closest
//! to the straight segment). A shortcut that is shorter but runs nearer the walls is therefore
//! not taken, and the result never costs more than the input. An optimal costmap path comes back
//! unchanged. On a costmap nearly every stretch is a candidate (it costs more than its octile
//! floor wherever it runs within the inflation radius), so a pass sweeps whole cones; a later
//! pass skips the anchors whose stretch of path is unchanged and had no cheaper shortcut (the
//! same cells give the same costs), and so sweeps only where the path changed.
//!
//! The search's closed set and expansion count are those of the search: shortening changes only
//! the path.

use std::collections::HashMap;

use crate::geometry::{Steps, octile_steps, step_between, steps_len};
use crate::grid::Grid;
use crate::map::Cell;
use crate::path::path_cost;
use crate::search::{Mode, StepCosts};

/// Default lookahead of the shortening, in path cells: the planners' one statement of it. Chosen
/// on the validation split for most of the optimality gain at a fraction of the time of longer
/// windows (the sweep: `models/MODEL_CARD.md`, *Path shortening*).
pub const DEFAULT_WINDOW: usize = 64;
/// Largest accepted lookahead: bounds the cone of one anchor (`window²/2` cells).
pub const MAX_WINDOW: usize = 1024;
/// Default most passes.
pub const DEFAULT_PASSES: usize = 4;

/// What [`shorten`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Shortened {
    /// The shortened path, flat image-order indices from start to goal.
    pub path: Vec<u32>,
    /// Octile length of the input path, in cells ([`shorten_on_costmap`]: its costmap cost).
    pub cost_before: f64,
    /// Octile length of the output path, in cells ([`shorten_on_costmap`]: its costmap cost).
    pub cost: f64,
    /// Passes run (the last one may have changed nothing).
    pub passes: usize,
    /// Grid cells read by the reachability sweeps (the pass's work).
    pub cells_read: usize,
}

/// A direction octant as seen from an anchor: the major axis moves by `major` each step, the
/// minor axis by 0 (straight move) or `minor` (diagonal move).
#[derive(Clone, Copy, PartialEq, Eq)]
struct Octant {
    rows_major: bool,
    sr: i32,
    sc: i32,
}

impl Octant {
    /// The octant of the offset (dr, dc) (not both 0): rows are the major axis when
    /// |dr| ≥ |dc|. A zero minor offset takes the positive sign (the cone's edge m = 0 is
    /// reached by straight moves only, whatever the sign).
    fn of(dr: i32, dc: i32) -> Self {
        let sign = |v: i32| if v < 0 { -1 } else { 1 };
        Octant {
            rows_major: dr.abs() >= dc.abs(),
            sr: sign(dr),
            sc: sign(dc),
        }
    }

    /// The cone coordinates (k along the major axis, m along the minor) of an offset in this
    /// octant.
    fn coords(&self, dr: i32, dc: i32) -> (usize, usize) {
        if self.rows_major {
            (dr.unsigned_abs() as usize, dc.unsigned_abs() as usize)
        } else {
            (dc.unsigned_abs() as usize, dr.unsigned_abs() as usize)
        }
    }

    /// The (row, col) offset of cone coordinates (k, m).
    fn offset(&self, k: usize, m: usize) -> (i64, i64) {
        let (k, m) = (k as i64, m as i64);
        if self.rows_major {
            (k * self.sr as i64, m * self.sc as i64)
        } else {
            (m * self.sr as i64, k * self.sc as i64)
        }
    }
}

/// Reachability over the cone of one anchor in one octant: cell (k, m), 0 ≤ m ≤ k ≤ depth, is
/// reachable when a free octile-shortest path from the anchor ends there.
struct Cone {
    octant: Octant,
    depth: usize,
    /// Row k holds m = 0..=k at offset k(k+1)/2.
    reach: Vec<bool>,
}

impl Cone {
    fn at(&self, k: usize, m: usize) -> bool {
        k <= self.depth && m <= k && self.reach[k * (k + 1) / 2 + m]
    }
}

/// The grid as seen by the sweep: free test with bounds.
struct View<'a> {
    grid: &'a Grid,
    w: i64,
    h: i64,
}

impl View<'_> {
    #[inline]
    fn free(&self, row: i64, col: i64) -> bool {
        row >= 0
            && col >= 0
            && row < self.h
            && col < self.w
            && self.grid.free_cells()[(row * self.w + col) as usize] != 0
    }
}

/// Sweeps the cone of `anchor` in `octant` up to `depth`, over the cells that can lie on a free
/// octile-shortest path to a target (k, m) with m ≤ `m_hi` and m − k ≥ `c_min`: at row k the
/// columns `max(0, k + c_min) ..= min(k, m_hi)` (the union of the targets' backward cones).
fn sweep(
    view: &View,
    anchor: Cell,
    octant: Octant,
    depth: usize,
    c_min: i64,
    m_hi: usize,
    reads: &mut usize,
) -> Cone {
    let (ar, ac) = (anchor.row as i64, anchor.col as i64);
    let mut reach = vec![false; (depth + 1) * (depth + 2) / 2];
    reach[0] = true;
    for k in 1..=depth {
        let base = k * (k + 1) / 2;
        let prev = (k - 1) * k / 2;
        let mut any = false;
        let lo = (k as i64 + c_min).max(0) as usize;
        for m in lo..=k.min(m_hi) {
            let straight = m < k && reach[prev + m];
            let diag = m > 0 && reach[prev + m - 1];
            if !straight && !diag {
                continue;
            }
            let (dr, dc) = octant.offset(k, m);
            *reads += 1;
            if !view.free(ar + dr, ac + dc) {
                continue;
            }
            let mut ok = straight;
            if !ok {
                // Diagonal from (k-1, m-1): both cells it passes between must be free.
                let (pr, pc) = octant.offset(k - 1, m - 1);
                *reads += 2;
                ok = view.free(ar + dr, ac + pc) && view.free(ar + pr, ac + dc);
            }
            if ok {
                reach[base + m] = true;
                any = true;
            }
        }
        if !any {
            // Nothing further out can be reached: the rest of the cone stays false.
            break;
        }
    }
    Cone {
        octant,
        depth,
        reach,
    }
}

/// The free octile-shortest path from the anchor to cone cell (k, m) (reachable), closest to the
/// straight segment, as flat indices from the anchor.
fn trace(view: &View, anchor: Cell, cone: &Cone, k: usize, m: usize) -> Vec<u32> {
    let (ar, ac) = (anchor.row as i64, anchor.col as i64);
    let o = cone.octant;
    walk_back(o, anchor, view.w, k, m, |kk, mm| {
        let straight = mm < kk && cone.at(kk - 1, mm);
        // Diagonal step (kk-1, mm-1) → (kk, mm): the corner cells.
        let diag = mm > 0 && cone.at(kk - 1, mm - 1) && {
            let (dr, dc) = o.offset(kk, mm);
            let (pr, pc) = o.offset(kk - 1, mm - 1);
            view.free(ar + dr, ac + pc) && view.free(ar + pr, ac + dc)
        };
        (straight, diag)
    })
}

/// The path from the anchor to cone cell (k, m) walked back one step at a time: `preds(kk, mm)`
/// says whether the straight predecessor (kk-1, mm) and the diagonal one (kk-1, mm-1) lie on a
/// best path to (kk, mm); between two, the one closer to the straight segment (0, 0) → (k, m)
/// is taken, the diagonal on a tie. Flat indices of a map `w` cells wide, from the anchor.
fn walk_back(
    o: Octant,
    anchor: Cell,
    w: i64,
    k: usize,
    m: usize,
    mut preds: impl FnMut(usize, usize) -> (bool, bool),
) -> Vec<u32> {
    let (ar, ac) = (anchor.row as i64, anchor.col as i64);
    // Distance of (k', m') from the segment (0, 0) → (k, m), up to a common factor.
    let off = |kk: usize, mm: usize| ((kk * m) as i64 - (mm * k) as i64).abs();
    let mut cells = vec![(k, m)];
    let (mut kk, mut mm) = (k, m);
    while kk > 0 {
        let take_diag = match preds(kk, mm) {
            (true, true) => off(kk - 1, mm - 1) <= off(kk - 1, mm),
            (false, true) => true,
            (true, false) => false,
            (false, false) => unreachable!("a reached cone cell has a predecessor on a best path"),
        };
        kk -= 1;
        if take_diag {
            mm -= 1;
        }
        cells.push((kk, mm));
    }
    cells.reverse();
    cells
        .into_iter()
        .map(|(kk, mm)| {
            let (dr, dc) = o.offset(kk, mm);
            ((ar + dr) * w + (ac + dc)) as u32
        })
        .collect()
}

/// What the pass measures paths by: octile lengths on the binary grid ([`View`]) or costmap
/// costs ([`CostView`]). A cost is a pair `(A, B)` of exact integer sums, its value `A + B·√2`:
/// step counts on the binary grid, the weights of the cells entered by straight and by diagonal
/// moves on a costmap.
trait Metric {
    type Cone;
    /// Width of the grid in cells.
    fn width(&self) -> u32;
    /// The cost of the path's step from flat index `a` to `b` (a step that is not a move counts
    /// as in [`step_between`]).
    fn step(&self, a: u32, b: u32) -> Steps;
    /// The least cost an octile-shortest path of step counts `steps` can have.
    fn floor(&self, steps: Steps) -> Steps;
    /// Cost differences at most this are no gain (rounding of the `f64` values).
    fn eps(&self) -> f64;
    /// The cone of `anchor` in `octant` over the cells of [`sweep`].
    fn sweep(
        &self,
        anchor: Cell,
        octant: Octant,
        depth: usize,
        c_min: i64,
        m_hi: usize,
        reads: &mut usize,
    ) -> Self::Cone;
    /// The least cost of a free octile-shortest path from the anchor to cone cell `(k, m)`, of
    /// step counts `steps`; `None` when there is none.
    fn cost_at(&self, cone: &Self::Cone, k: usize, m: usize, steps: Steps) -> Option<Steps>;
    /// A least-cost free octile-shortest path to cone cell `(k, m)` (which has one), closest to
    /// the straight segment, as flat indices from the anchor.
    fn trace(&self, anchor: Cell, cone: &Self::Cone, k: usize, m: usize) -> Vec<u32>;
}

impl Metric for View<'_> {
    type Cone = Cone;

    fn width(&self) -> u32 {
        self.w as u32
    }

    #[inline]
    fn step(&self, a: u32, b: u32) -> Steps {
        step_between(self.w as u32, a, b)
    }

    #[inline]
    fn floor(&self, steps: Steps) -> Steps {
        steps
    }

    fn eps(&self) -> f64 {
        1e-9
    }

    fn sweep(
        &self,
        anchor: Cell,
        octant: Octant,
        depth: usize,
        c_min: i64,
        m_hi: usize,
        reads: &mut usize,
    ) -> Cone {
        sweep(self, anchor, octant, depth, c_min, m_hi, reads)
    }

    #[inline]
    fn cost_at(&self, cone: &Cone, k: usize, m: usize, steps: Steps) -> Option<Steps> {
        cone.at(k, m).then_some(steps)
    }

    fn trace(&self, anchor: Cell, cone: &Cone, k: usize, m: usize) -> Vec<u32> {
        trace(self, anchor, cone, k, m)
    }
}

/// The costmap as seen by the cost-aware pass: the weight `W(c)` of every cell
/// ([`StepCosts::weight`], 0 where it cannot be entered), with bounds.
struct CostView<'a> {
    costs: &'a [u8],
    step_costs: &'a StepCosts,
    w: i64,
    h: i64,
}

/// No least cost yet (a cone cell no free octile-shortest path reaches).
const NO_COST: Steps = (u64::MAX, u64::MAX);

/// The least costs over one anchor's cone in one octant: row k holds m = 0..=k at offset
/// k(k+1)/2, [`NO_COST`] where nothing reaches.
struct CostCone {
    octant: Octant,
    depth: usize,
    cost: Vec<Steps>,
}

impl CostCone {
    fn at(&self, k: usize, m: usize) -> Option<Steps> {
        if k > self.depth || m > k {
            return None;
        }
        Some(self.cost[k * (k + 1) / 2 + m]).filter(|&c| c != NO_COST)
    }
}

impl CostView<'_> {
    /// `W(c)` of the cell at (row, col); 0 off the map and where it cannot be entered.
    #[inline]
    fn weight(&self, row: i64, col: i64) -> u64 {
        if row >= 0 && col >= 0 && row < self.h && col < self.w {
            u64::from(
                self.step_costs
                    .weight(self.costs[(row * self.w + col) as usize]),
            )
        } else {
            0
        }
    }

    /// The weight of the cell at flat index `i` (0 off the map).
    fn weight_at(&self, i: u32) -> u64 {
        let i = i64::from(i);
        self.weight(i / self.w, i % self.w)
    }

    /// Is the diagonal step (k − 1, m − 1) → (k, m) of the cone of `anchor` clear of corners?
    fn corners_free(&self, anchor: Cell, octant: Octant, k: usize, m: usize) -> bool {
        let (ar, ac) = (anchor.row as i64, anchor.col as i64);
        let (dr, dc) = octant.offset(k, m);
        let (pr, pc) = octant.offset(k - 1, m - 1);
        self.weight(ar + dr, ac + pc) != 0 && self.weight(ar + pr, ac + dc) != 0
    }
}

impl Metric for CostView<'_> {
    type Cone = CostCone;

    fn width(&self) -> u32 {
        self.w as u32
    }

    #[inline]
    fn step(&self, a: u32, b: u32) -> Steps {
        // A cell that cannot be entered (never on a search's path) counts as free space.
        let weight = self.weight_at(b).max(self.step_costs.unit());
        let (s, d) = step_between(self.w as u32, a, b);
        (s * weight, d * weight)
    }

    #[inline]
    fn floor(&self, (s, d): Steps) -> Steps {
        let unit = self.step_costs.unit();
        (s * unit, d * unit)
    }

    fn eps(&self) -> f64 {
        1e-9 * self.step_costs.unit() as f64
    }

    /// The least costs by dynamic programming over the cone rows: a cell is reached from
    /// (k − 1, m) by a straight move or from (k − 1, m − 1) by a diagonal one (corners free),
    /// and costs the cheaper of the two plus its weight on that move.
    fn sweep(
        &self,
        anchor: Cell,
        octant: Octant,
        depth: usize,
        c_min: i64,
        m_hi: usize,
        reads: &mut usize,
    ) -> CostCone {
        let (ar, ac) = (anchor.row as i64, anchor.col as i64);
        let mut cost = vec![NO_COST; (depth + 1) * (depth + 2) / 2];
        cost[0] = (0, 0);
        for k in 1..=depth {
            let base = k * (k + 1) / 2;
            let prev = (k - 1) * k / 2;
            let mut any = false;
            let lo = (k as i64 + c_min).max(0) as usize;
            for m in lo..=k.min(m_hi) {
                let straight = if m < k { cost[prev + m] } else { NO_COST };
                let diag = if m > 0 { cost[prev + m - 1] } else { NO_COST };
                if straight == NO_COST && diag == NO_COST {
                    continue;
                }
                let (dr, dc) = octant.offset(k, m);
                *reads += 1;
                let weight = self.weight(ar + dr, ac + dc);
                if weight == 0 {
                    continue;
                }
                let mut best = NO_COST;
                if straight != NO_COST {
                    best = (straight.0 + weight, straight.1);
                }
                if diag != NO_COST {
                    *reads += 2;
                    if self.corners_free(anchor, octant, k, m) {
                        let d = (diag.0, diag.1 + weight);
                        if best == NO_COST || steps_len(d) < steps_len(best) {
                            best = d;
                        }
                    }
                }
                if best != NO_COST {
                    cost[base + m] = best;
                    any = true;
                }
            }
            if !any {
                break;
            }
        }
        CostCone {
            octant,
            depth,
            cost,
        }
    }

    #[inline]
    fn cost_at(&self, cone: &CostCone, k: usize, m: usize, _steps: Steps) -> Option<Steps> {
        cone.at(k, m)
    }

    fn trace(&self, anchor: Cell, cone: &CostCone, k: usize, m: usize) -> Vec<u32> {
        let (ar, ac) = (anchor.row as i64, anchor.col as i64);
        let o = cone.octant;
        walk_back(o, anchor, self.w, k, m, |kk, mm| {
            let here = cone.at(kk, mm).expect("the traced cells are reached");
            let (dr, dc) = o.offset(kk, mm);
            let weight = self.weight(ar + dr, ac + dc);
            // The predecessors through which the least cost is reached.
            let straight = mm < kk
                && cone
                    .at(kk - 1, mm)
                    .is_some_and(|p| (p.0 + weight, p.1) == here);
            let diag = mm > 0
                && cone
                    .at(kk - 1, mm - 1)
                    .is_some_and(|p| (p.0, p.1 + weight) == here)
                && self.corners_free(anchor, o, kk, mm);
            (straight, diag)
        })
    }
}

type Best = Option<(Steps, usize)>;

/// A hash of a stretch of path (its cells in order), for the pass's memo.
fn stretch_hash(cells: &[u32]) -> u64 {
    cells.iter().fold(cells.len() as u64, |h, &c| {
        (h ^ u64::from(c))
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .rotate_left(29)
    })
}

/// Keeps `best[j]` the cheaper of itself and `total` reached from point `i`.
fn relax(best: &mut [Best], j: usize, total: Steps, i: usize) {
    if best[j].is_none_or(|(t, _)| steps_len(total) < steps_len(t)) {
        best[j] = Some((total, i));
    }
}

/// A shortcut candidate of one pass: path point `j`, its octant and cone coordinates `(k, m)` as
/// seen from the point being expanded, and the octile length between the two as step counts.
#[derive(Clone, Copy)]
struct Target {
    j: usize,
    oct: Octant,
    k: usize,
    m: usize,
    steps: Steps,
}

/// One pass (see the module docs) under `metric`. Returns the new path and whether it got
/// shorter (cheaper).
///
/// `memo` (the costmap passes): anchors of earlier passes that had no cheaper shortcut, keyed by
/// the anchor's cell, with a hash of the stretch of path they looked ahead over. An anchor whose
/// stretch is the same again has the same shortcuts and the same costs, so its sweeps are
/// skipped (a later pass sweeps only where the path changed).
fn pass<M: Metric>(
    metric: &M,
    path: &[u32],
    window: usize,
    reads: &mut usize,
    mut memo: Option<&mut HashMap<u32, u64>>,
) -> (Vec<u32>, bool) {
    let w = metric.width();
    let eps = metric.eps();
    let cell = |i: u32| Cell::new(i % w, i / w);
    let n = path.len() - 1;
    // best[j]: the shortest chain from p0 to pj (exact step counts or weight sums) and its point
    // before j.
    let mut best: Vec<Best> = vec![None; n + 1];
    best[0] = Some(((0, 0), 0));
    // Prefix costs of the path: the own stretch (i, j) is pre[j] − pre[i].
    let mut pre = vec![(0u64, 0u64); n + 1];
    for i in 0..n {
        let s = metric.step(path[i], path[i + 1]);
        pre[i + 1] = (pre[i].0 + s.0, pre[i].1 + s.1);
    }
    let own = |i: usize, j: usize| (pre[j].0 - pre[i].0, pre[j].1 - pre[i].1);
    let mut targets: Vec<Target> = Vec::new();
    for i in 0..n {
        let Some((here, _)) = best[i] else {
            continue;
        };
        let add = |s: Steps| (here.0 + s.0, here.1 + s.1);
        let a = cell(path[i]);
        relax(&mut best, i + 1, add(own(i, i + 1)), i);
        // Shortcut candidates: the points whose own stretch from i costs more than the least an
        // octile-shortest path can (the others are reached as cheaply along the path itself).
        targets.clear();
        let last = n.min(i + window);
        for (j, &pj) in path.iter().enumerate().take(last + 1).skip(i + 2) {
            let b = cell(pj);
            let (dr, dc) = (b.row as i32 - a.row as i32, b.col as i32 - a.col as i32);
            if dr == 0 && dc == 0 {
                relax(&mut best, j, here, i);
                continue;
            }
            let steps = octile_steps(u64::from(dr.unsigned_abs()), u64::from(dc.unsigned_abs()));
            if steps_len(own(i, j)) <= steps_len(metric.floor(steps)) + eps {
                continue;
            }
            let oct = Octant::of(dr, dc);
            let (k, m) = oct.coords(dr, dc);
            if k <= window {
                targets.push(Target {
                    j,
                    oct,
                    k,
                    m,
                    steps,
                });
            }
        }
        let stretch = match (&memo, targets.is_empty()) {
            (Some(memo), false) => {
                let h = stretch_hash(&path[i..=last]);
                if memo.get(&path[i]) == Some(&h) {
                    targets.clear();
                }
                Some(h)
            }
            _ => None,
        };
        let mut useful = false;
        while let Some(&Target { oct, .. }) = targets.first() {
            let group = targets.iter().filter(|t| t.oct == oct);
            let depth = group.clone().map(|t| t.k).max().unwrap_or(0);
            let m_hi = group.clone().map(|t| t.m).max().unwrap_or(0);
            let c_min = group.map(|t| t.m as i64 - t.k as i64).min().unwrap_or(0);
            let cone = metric.sweep(a, oct, depth, c_min, m_hi, reads);
            for t in targets.iter().filter(|t| t.oct == oct) {
                // Taken only when cheaper than the own stretch it replaces.
                match metric.cost_at(&cone, t.k, t.m, t.steps) {
                    Some(c) if steps_len(c) < steps_len(own(i, t.j)) - eps => {
                        relax(&mut best, t.j, add(c), i);
                        useful = true;
                    }
                    _ => {}
                }
            }
            targets.retain(|t| t.oct != oct);
        }
        if let (Some(memo), Some(h)) = (memo.as_deref_mut(), stretch) {
            if useful {
                memo.remove(&path[i]);
            } else {
                memo.insert(path[i], h);
            }
        }
    }
    // The chosen chain, from the goal back to the start.
    let mut cuts = vec![n];
    while let Some(&j) = cuts.last().filter(|&&j| j > 0) {
        // Every point is reached at least through the path's own steps.
        cuts.push(best[j].map_or(j - 1, |(_, i)| i));
    }
    cuts.reverse();
    let mut out = vec![path[0]];
    let mut changed = false;
    for pair in cuts.windows(2) {
        let (i, j) = (pair[0], pair[1]);
        let (a, b) = (cell(path[i]), cell(path[j]));
        let (dr, dc) = (b.row as i32 - a.row as i32, b.col as i32 - a.col as i32);
        if j == i + 1 {
            out.push(path[j]);
        } else if (dr, dc) == (0, 0) {
            // The path came back to the cell it had left: the loop is cut out.
            changed = true;
        } else if steps_len(own(i, j))
            > steps_len(metric.floor(octile_steps(
                u64::from(dr.unsigned_abs()),
                u64::from(dc.unsigned_abs()),
            ))) + eps
        {
            let oct = Octant::of(dr, dc);
            let (k, m) = oct.coords(dr, dc);
            let cone = metric.sweep(a, oct, k, m as i64 - k as i64, m, reads);
            out.extend_from_slice(&metric.trace(a, &cone, k, m)[1..]);
            changed = true;
        } else {
            out.extend_from_slice(&path[i + 1..=j]);
        }
    }
    (out, changed)
}

/// Shortens a path on `grid` (see the module docs): `window` is the lookahead in path cells
/// (below 2 returns the path unchanged; above [`MAX_WINDOW`] counts as [`MAX_WINDOW`]),
/// `max_passes` the most passes (0 returns the path unchanged). `path` should be a valid path of
/// the search's moves (a [`crate::SearchOutput`] path); a step that is not one is kept as it is
/// (never a panic). Paths of fewer than 3 cells come back as they are.
pub fn shorten(grid: &Grid, path: &[u32], window: usize, max_passes: usize) -> Shortened {
    let w = grid.width;
    let cost_before = path_cost(w, path);
    let mut out = Shortened {
        path: path.to_vec(),
        cost_before,
        cost: cost_before,
        passes: 0,
        cells_read: 0,
    };
    if path.len() < 3 || window < 2 {
        return out;
    }
    let window = window.min(MAX_WINDOW);
    let view = View {
        grid,
        w: w as i64,
        h: grid.height as i64,
    };
    while out.passes < max_passes {
        out.passes += 1;
        let (next, changed) = pass(&view, &out.path, window, &mut out.cells_read, None);
        if !changed {
            break;
        }
        out.path = next;
    }
    out.cost = path_cost(w, &out.path);
    debug_assert!(out.cost <= cost_before + 1e-9);
    out
}

/// Shortens a path on a costmap (see the module docs, *On a costmap*): as [`shorten`], with
/// every cost a costmap cost under `step_costs` (the search's step costs, [`crate::search::step_costs`])
/// and [`Shortened::cost_before`] and [`Shortened::cost`] in neutral-cost cell units. `costs`
/// holds one `costmap_2d` value per cell of `grid` (its passable cells); a costmap of another
/// size returns the path unchanged, as a window below 2 does.
pub fn shorten_on_costmap(
    grid: &Grid,
    costs: &[u8],
    step_costs: &StepCosts,
    path: &[u32],
    window: usize,
    max_passes: usize,
) -> Shortened {
    let view = CostView {
        costs,
        step_costs,
        w: i64::from(grid.width),
        h: i64::from(grid.height),
    };
    let cost_of = |p: &[u32]| {
        let sums = p.windows(2).fold((0, 0), |t: Steps, s| {
            let c = view.step(s[0], s[1]);
            (t.0 + c.0, t.1 + c.1)
        });
        step_costs.cost_of(sums)
    };
    let sized = costs.len() == grid.len();
    let cost_before = if sized {
        cost_of(path)
    } else {
        path_cost(grid.width, path)
    };
    let mut out = Shortened {
        path: path.to_vec(),
        cost_before,
        cost: cost_before,
        passes: 0,
        cells_read: 0,
    };
    if path.len() < 3 || window < 2 || !sized {
        return out;
    }
    let window = window.min(MAX_WINDOW);
    let mut memo = HashMap::new();
    while out.passes < max_passes {
        out.passes += 1;
        let (next, changed) = pass(
            &view,
            &out.path,
            window,
            &mut out.cells_read,
            Some(&mut memo),
        );
        if !changed {
            break;
        }
        out.path = next;
    }
    out.cost = cost_of(&out.path);
    debug_assert!(out.cost <= cost_before * (1.0 + 1e-12));
    out
}

/// The planners' shortening of the path of a search in `mode`: [`shorten`] with lookahead
/// `window` and [`DEFAULT_PASSES`] passes, or [`shorten_on_costmap`] with the mode's costmap in
/// the costmap modes ([`Mode::costmap`]; its costs are then costmap costs). The path of an exact
/// search ([`Mode::is_exact`]) is already least-cost, so a pass would return it unchanged: it
/// comes back as it is, without one.
pub fn shorten_after(grid: &Grid, mode: &Mode, path: &[u32], window: usize) -> Shortened {
    let window = if mode.is_exact() { 0 } else { window };
    match mode.costmap() {
        Some((costs, step_costs)) => {
            shorten_on_costmap(grid, costs, step_costs, path, window, DEFAULT_PASSES)
        }
        None => shorten(grid, path, window, DEFAULT_PASSES),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::SQRT2;
    use crate::path::validate_path;
    use crate::search::{SearchParams, search};

    /// A* between two cells of `g`, which must find a path.
    fn astar(g: &Grid, a: Cell, b: Cell) -> crate::search::SearchOutput {
        search(g, a, b, Mode::AStar, &SearchParams::default()).unwrap()
    }

    fn grid(rows: &[&str]) -> Grid {
        let h = rows.len() as u32;
        let w = rows[0].len() as u32;
        let free = rows
            .iter()
            .flat_map(|r| r.bytes().map(|b| u8::from(b != b'#')))
            .collect();
        Grid::from_free(w, h, free).unwrap()
    }

    fn idx(g: &Grid, col: u32, row: u32) -> u32 {
        g.index(Cell::new(col, row)) as u32
    }

    /// The flat indices of (col, row) cells.
    fn at(g: &Grid, cells: &[(u32, u32)]) -> Vec<u32> {
        cells.iter().map(|&(c, r)| idx(g, c, r)).collect()
    }

    #[test]
    fn a_detour_on_an_open_map_becomes_straight() {
        let g = grid(&["........", "........", "........"]);
        // (0,1) → (1,0) → … → (6,0) → (7,1): two needless diagonals, 2√2 + 5 against 7.
        let mut p = vec![idx(&g, 0, 1)];
        p.extend((1..7).map(|c| idx(&g, c, 0)));
        p.push(idx(&g, 7, 1));
        let s = shorten(&g, &p, DEFAULT_WINDOW, DEFAULT_PASSES);
        assert!((s.cost_before - (5.0 + 2.0 * SQRT2)).abs() < 1e-12);
        assert!((s.cost - 7.0).abs() < 1e-12, "cost {}", s.cost);
        assert_eq!(s.path, (0..8).map(|c| idx(&g, c, 1)).collect::<Vec<_>>());
        validate_path(&g, &s.path, Cell::new(0, 1), Cell::new(7, 1)).unwrap();
    }

    #[test]
    fn walls_keep_the_detour_that_is_needed() {
        // The wall forces the path over row 0: nothing shorter is free.
        let g = grid(&["....", ".##.", "...."]);
        let p = at(&g, &[(0, 1), (0, 0), (1, 0), (2, 0), (3, 0), (3, 1)]);
        let s = shorten(&g, &p, DEFAULT_WINDOW, DEFAULT_PASSES);
        // (0,1) → (1,0) would cut the corner of (1,1): only the straight start is allowed.
        let opt = astar(&g, Cell::new(0, 1), Cell::new(3, 1));
        assert!(
            (s.cost - opt.cost).abs() < 1e-9,
            "{} vs {}",
            s.cost,
            opt.cost
        );
        assert!((s.cost - s.cost_before).abs() < 1e-12);
        assert_eq!(s.path, p);
    }

    #[test]
    fn no_corner_cutting_in_the_replacement() {
        // (2,0) is blocked: the row is cut, and so are the diagonals (1,0)-(2,1) and (2,1)-(3,0).
        // The path below dips through row 1 with a diagonal at each end and is already optimal.
        let mut g = grid(&[".....", "....."]);
        g.set_free(Cell::new(2, 0), false);
        let p = at(&g, &[(0, 0), (1, 1), (2, 1), (3, 1), (4, 0)]);
        validate_path(&g, &p, Cell::new(0, 0), Cell::new(4, 0)).unwrap();
        let s = shorten(&g, &p, DEFAULT_WINDOW, DEFAULT_PASSES);
        validate_path(&g, &s.path, Cell::new(0, 0), Cell::new(4, 0)).unwrap();
        assert_eq!(s.path, p);
        // The same detour with its diagonals replaced by straight steps gets them back.
        let long = at(
            &g,
            &[(0, 0), (0, 1), (1, 1), (2, 1), (3, 1), (4, 1), (4, 0)],
        );
        let s = shorten(&g, &long, DEFAULT_WINDOW, DEFAULT_PASSES);
        validate_path(&g, &s.path, Cell::new(0, 0), Cell::new(4, 0)).unwrap();
        assert!((s.cost_before - 6.0).abs() < 1e-12);
        assert!(
            (s.cost - (2.0 + 2.0 * SQRT2)).abs() < 1e-12,
            "cost {}",
            s.cost
        );
        // On the open grid the same path becomes the straight row.
        let open = grid(&[".....", "....."]);
        let s = shorten(&open, &long, DEFAULT_WINDOW, DEFAULT_PASSES);
        assert_eq!(s.path, (0..5).map(|c| idx(&open, c, 0)).collect::<Vec<_>>());
    }

    #[test]
    fn an_invalid_step_is_kept_not_a_panic() {
        // A jump of two cells is no move of the search: the pass keeps it and goes on.
        let g = grid(&["......", "......"]);
        let p = at(&g, &[(0, 0), (2, 0), (3, 1), (4, 1), (5, 0)]);
        let s = shorten(&g, &p, DEFAULT_WINDOW, DEFAULT_PASSES);
        assert_eq!(s.path.first(), p.first());
        assert_eq!(s.path.last(), p.last());
        assert!(s.cost <= s.cost_before + 1e-12);
    }

    #[test]
    fn the_planners_pass_shortens_guided_paths_only() {
        let g = grid(&["....", "....", "...."]);
        // A detour over row 0 between (0, 1) and (3, 1).
        let p = at(&g, &[(0, 1), (1, 0), (2, 0), (3, 1)]);
        let cost = vec![1.0f32; g.len()];
        let guided = Mode::Guided {
            cost: &cost,
            alpha: 0.5,
        };
        let s = shorten_after(&g, &guided, &p, DEFAULT_WINDOW);
        assert!(
            s.cost < s.cost_before - 1e-9,
            "{} vs {}",
            s.cost,
            s.cost_before
        );
        for exact in [Mode::AStar, Mode::Dijkstra] {
            let s = shorten_after(&g, &exact, &p, DEFAULT_WINDOW);
            assert_eq!((s.path.as_slice(), s.passes), (p.as_slice(), 0));
        }
    }

    #[test]
    fn optimal_paths_are_left_alone_and_bad_input_is_returned_as_is() {
        let g = grid(&["..........", "...####...", "..........", ".........."]);
        let opt = astar(&g, Cell::new(0, 0), Cell::new(9, 3));
        let s = shorten(&g, &opt.path, DEFAULT_WINDOW, DEFAULT_PASSES);
        assert_eq!(s.path, opt.path);
        assert_eq!(s.passes, 1);
        for short in [
            vec![],
            vec![idx(&g, 0, 0)],
            vec![idx(&g, 0, 0), idx(&g, 1, 0)],
        ] {
            let s = shorten(&g, &short, DEFAULT_WINDOW, DEFAULT_PASSES);
            assert_eq!(s.path, short);
            assert_eq!(s.passes, 0);
        }
        let s = shorten(&g, &opt.path, DEFAULT_WINDOW, 0);
        assert_eq!((s.passes, s.cells_read), (0, 0));
    }

    #[test]
    fn the_replacement_follows_the_straight_segment() {
        // From (0,0) to (6,2) on an open map: 4 straight and 2 diagonal steps; the traced path
        // spreads the diagonals along the segment instead of bunching them at one end.
        let g = grid(&[".......", ".......", "......."]);
        let mut p = vec![idx(&g, 0, 0), idx(&g, 0, 1), idx(&g, 0, 2)];
        p.extend((1..7).map(|c| idx(&g, c, 2)));
        let s = shorten(&g, &p, DEFAULT_WINDOW, DEFAULT_PASSES);
        let steps = s.path.windows(2).map(|p| step_between(g.width, p[0], p[1]));
        assert_eq!(steps.fold((0, 0), |t, s| (t.0 + s.0, t.1 + s.1)), (4, 2));
        let rows: Vec<u32> = s.path.iter().map(|&i| i / g.width).collect();
        assert_eq!(rows, vec![0, 0, 1, 1, 1, 2, 2], "path {:?}", s.path);
    }

    /// The costmap passes' memo only skips sweeps that would find nothing: with and without it
    /// every pass gives the same path, on random costmaps and guided paths.
    #[test]
    fn the_costmap_memo_changes_no_pass() {
        let mut rng = crate::rng::SplitMix64::new(17);
        let sc = StepCosts::ros_default(false);
        let (w, h) = (40u32, 30u32);
        let mut compared = 0;
        for _ in 0..40 {
            let costs: Vec<u8> = (0..w * h)
                .map(|_| match rng.below(10) {
                    0..=4 => 0,
                    5..=7 => rng.below(253) as u8,
                    _ => 254,
                })
                .collect();
            let g = sc.passable_grid(w, h, &costs).unwrap();
            let guidance: Vec<f32> = (0..w * h)
                .map(|_| (0.02 + 0.98 * rng.next_f64()) as f32)
                .collect();
            let (s, t) = (Cell::new(0, 0), Cell::new(w - 1, h - 1));
            if !g.is_free(s) || !g.is_free(t) {
                continue;
            }
            let mode = Mode::CostmapGuided {
                cost: &guidance,
                alpha: 0.3,
                costs: &costs,
                step_costs: &sc,
            };
            let out = search(&g, s, t, mode, &SearchParams::default()).unwrap();
            if !out.found {
                continue;
            }
            let view = CostView {
                costs: &costs,
                step_costs: &sc,
                w: i64::from(w),
                h: i64::from(h),
            };
            let (mut a, mut b) = (out.path.clone(), out.path.clone());
            let mut memo = HashMap::new();
            let mut reads = 0;
            for _ in 0..DEFAULT_PASSES {
                a = pass(&view, &a, 24, &mut reads, None).0;
                b = pass(&view, &b, 24, &mut reads, Some(&mut memo)).0;
                assert_eq!(a, b);
            }
            compared += 1;
        }
        assert!(compared >= 10, "only {compared} solvable maps");
    }

    #[test]
    fn guided_paths_get_shorter_never_longer_and_stay_valid() {
        // Random maps with a poor guidance map (low along a wrong band): the guided paths are
        // suboptimal; the pass must keep them valid, never longer, and reach the optimum on
        // some of them.
        let mut rng = crate::rng::SplitMix64::new(7);
        let (w, h) = (48u32, 40u32);
        let (mut improved, mut optimal, mut total) = (0, 0, 0);
        for _ in 0..60 {
            let free: Vec<u8> = (0..w * h).map(|_| u8::from(rng.next_f64() > 0.2)).collect();
            let g = Grid::from_free(w, h, free).unwrap();
            let cost: Vec<f32> = (0..w * h)
                .map(|i| if (i / w) % 7 == 3 { 0.05 } else { 0.9 })
                .collect();
            let (s, t) = (Cell::new(1, 1), Cell::new(w - 2, h - 2));
            if !g.is_free(s) || !g.is_free(t) {
                continue;
            }
            let Ok(out) = search(
                &g,
                s,
                t,
                Mode::Guided {
                    cost: &cost,
                    alpha: 0.5,
                },
                &SearchParams::default(),
            ) else {
                continue;
            };
            if !out.found {
                continue;
            }
            let best = search(&g, s, t, Mode::AStar, &SearchParams::default())
                .unwrap()
                .cost;
            total += 1;
            let r = shorten(&g, &out.path, DEFAULT_WINDOW, DEFAULT_PASSES);
            validate_path(&g, &r.path, s, t).unwrap();
            assert!(r.cost <= out.cost + 1e-9);
            assert!(r.cost >= best - 1e-9);
            assert!((r.cost - path_cost(w, &r.path)).abs() < 1e-12);
            improved += usize::from(r.cost < out.cost - 1e-9);
            optimal += usize::from((r.cost - best).abs() < 1e-9);
            // Deterministic.
            assert_eq!(shorten(&g, &out.path, DEFAULT_WINDOW, DEFAULT_PASSES), r);
        }
        assert!(total >= 30, "only {total} solvable maps");
        assert!(improved * 2 > total, "improved {improved} of {total}");
        assert!(optimal > 0);
    }
}
