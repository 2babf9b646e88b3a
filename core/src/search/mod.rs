//! Grid search: Dijkstra, exact A*, and the guided A* of Neural A* / ViT-A*.
//!
//! # The one search definition
//! This module is the only definition of the search. The planners at run time and the
//! differentiable search used in training (the PyO3 extension under `training/pyext`, which calls
//! [`Searcher::search`] with a [`SearchObserver`]) both run this code, so the two cannot drift.
//!
//! - **Moves.** 8-connected. A straight move has length 1, a diagonal move length √2 (octile
//!   metric, in cells). A move is allowed only onto a free cell; a diagonal move additionally
//!   needs **both** orthogonal cells it passes between to be free (no corner cutting).
//! - **Heuristic.** Octile distance to the goal, computed as
//!   `h0(v) = (max(dx, dy) − min(dx, dy)) + √2 · min(dx, dy)` with `dx = |col − goal.col|`,
//!   `dy = |row − goal.row|` (integers), in `f64` (the Python references compute the same
//!   expression).
//! - **Keys.** With `len(u, v)` the move length and `C` the guidance cost map:
//!   - [`Mode::Dijkstra`]: `g(v) = g(u) + len(u, v)`, `f = g`, `h = 0`.
//!   - [`Mode::AStar`]: `g(v) = g(u) + len(u, v)`, `h = h0(v)`, `f = g + h`. Exactly optimal.
//!   - [`Mode::Jps`]: jump point search over the same grid and keys as A* ([`jps`]): the same
//!     optimal lengths, with `expansions` counting jump points; it reports no observer events.
//!   - In these exact modes g and h are kept as integer counts of straight and diagonal
//!     steps, and a key `a + b·√2` is evaluated once as `a + b * SQRT2` in `f64`: equal lengths
//!     give bit-identical keys, so ties are real ties and the tie-breaking below applies.
//!   - [`Mode::Guided`] (Neural A* semantics in the octile metric, `α` = `alpha`; the planners'
//!     choice of it: [`alpha`]): `g(v) = g(u) + len(u, v) · C(u)`,
//!     `h = (1 − α) · (h0(v) + C(v))`, `f = α · g(v) + h`.
//!     The guidance lowers the cost of moving out of cells it believes are on the path and is
//!     added to the heuristic, as in Neural A*. The step is evaluated as `g(u) + C(u)` for a
//!     straight move and `g(u) + √2 · C(u)` for a diagonal one (f64, C widened from f32).
//!     `C` must lie in (0, 1]; with `C ≡ 1` the keys are an affine function of the A* keys, so
//!     the expansion order equals A*'s up to floating-point rounding of near-ties. It is not
//!     guaranteed optimal. [`Mode::GuidedSteps`] is the same search with `C` given as steps of
//!     the cost grid (`crate::cost`), the form guidance travels in.
//! - **Order.** The open node with the smallest `f` is expanded next; ties go to the smaller `h`
//!   (compared at `f32` precision; in the exact modes the node nearer the goal), then to the
//!   **lowest flat index** (`row * width + col`, image order).
//! - **Updates.** A neighbour is (re)opened when it is not closed and its new `g` is strictly
//!   smaller than its current one. Closed nodes are never re-opened.
//! - **Termination.** The search stops when the goal is selected for expansion (it counts as an
//!   expansion and is in the closed set), when the open set is empty (unreachable), or after
//!   `max_expansions` expansions.
//! - **Path.** Parents are followed from the goal back to the start. The reported `cost` is the
//!   octile length of the path in cells whatever the mode.

use std::time::{Duration, Instant};

use crate::error::{Endpoint, PlanError, check_on_map};
use crate::geometry::{MOVES, SQRT2, is_diagonal};
use crate::grid::Grid;
use crate::map::{Cell, MAX_CELLS};
use crate::path::path_cost;

pub mod alpha;
pub mod field;
pub mod jps;
mod keys;
mod open;

pub use alpha::Alpha;

use keys::{AStarKeys, DijkstraKeys, GuidedKeys, KeyRule, packed_len};
use open::{Open, entry, entry_f, entry_node};

/// Weight α of `g` in the guided key (Neural A*'s `g_ratio`) of the training searches, and the
/// planners' α on maps of 128 cells a side or more; smaller maps take a greedier one by default
/// ([`Alpha::BySize`]; `--alpha` of the planners fixes one).
pub const DEFAULT_ALPHA: f64 = 0.5;

/// What orders the search (see the module docs for the exact keys).
#[derive(Clone, Copy, Debug)]
pub enum Mode<'a> {
    /// Uniform-cost search: exactly optimal, no heuristic.
    Dijkstra,
    /// A* with the octile heuristic: exactly optimal.
    AStar,
    /// Jump point search ([`jps`]): A*'s optimal lengths, far fewer expansions.
    Jps,
    /// Guided A*: `cost` is the guidance map C, row-major in image order, values in (0, 1].
    Guided { cost: &'a [f32], alpha: f64 },
    /// [`Mode::Guided`] with the guidance as steps of the cost grid (`crate::cost`): the very
    /// same search as `Guided` with `cost[i] = cost::from_u16(steps[i])`, for guidance received
    /// in its wire form (16-bit steps), which is then read once, straight into the searcher's
    /// buffer. Steps are in 1..=65535 (step 0, the value 0, is an error).
    GuidedSteps { steps: &'a [u16], alpha: f64 },
}

impl Mode<'_> {
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Dijkstra => "dijkstra",
            Mode::AStar => "astar",
            Mode::Jps => "jps",
            Mode::Guided { .. } | Mode::GuidedSteps { .. } => "guided",
        }
    }

    /// True for the exactly optimal modes (Dijkstra, A*, JPS): their paths are shortest paths.
    pub fn is_exact(&self) -> bool {
        matches!(self, Mode::Dijkstra | Mode::AStar | Mode::Jps)
    }
}

/// Limits of one search.
#[derive(Clone, Copy, Debug, Default)]
pub struct SearchParams {
    /// Stop after this many expansions (training caps the search at a fraction of H·W).
    /// `None`: no limit.
    pub max_expansions: Option<usize>,
}

/// Events of a search, in the order they happen. Used by the training extension to compute the
/// straight-through gradient in closed form. Node ids are flat image-order indices.
pub trait SearchObserver {
    /// `node` entered the open set with key `f`.
    fn opened(&mut self, _node: u32, _f: f64) {}
    /// `node`, already open, got the smaller key `new_f` (was `old_f`).
    fn updated(&mut self, _node: u32, _old_f: f64, _new_f: f64) {}
    /// `node` was selected (it had the smallest key `f`), left the open set and was closed.
    fn closed(&mut self, _node: u32, _f: f64) {}
}

/// An observer that ignores every event.
pub struct NoObserver;
impl SearchObserver for NoObserver {}

/// What one search did.
#[derive(Clone, Debug, Default)]
pub struct SearchOutput {
    /// True when the goal was reached.
    pub found: bool,
    /// Flat indices from start to goal (empty when not found).
    pub path: Vec<u32>,
    /// Octile length of the path in cells (0 when not found).
    pub cost: f64,
    /// Number of expanded (closed) nodes, the goal included.
    pub expansions: usize,
    /// Flat indices of the closed nodes in expansion order (the "search area").
    pub closed: Vec<u32>,
    /// Wall time of the search itself (no validation, no set-up of the map).
    pub time: Duration,
    /// Cells the jump scans stepped onto ([`Mode::Jps`]; 0 in the other modes).
    pub scanned: usize,
}

/// Per-node search state, one `u64` word (8 bytes: a cache line holds the states of 8 cells):
///
/// - bits 0..26: diagonal steps of g, bits 26..52: straight steps of g (exact modes; in guided
///   mode these bits are 0 and g lives in `Searcher::guided_g`);
/// - bits 52..55: the move (index into [`MOVES`]) from the parent to the node;
/// - bits 55..64: the tag `generation << 1 | closed`. The node belongs to the current query when
///   the generation matches (the words are not cleared between queries).
///
/// A step count never exceeds the number of cells (g is the length of a path in the search tree),
/// which [`MAX_CELLS`] bounds by 2^26.
type NodeState = u64;

/// Bits of each step count in a [`NodeState`].
const STEP_BITS: u32 = 26;
const _: () = assert!(MAX_CELLS <= 1 << STEP_BITS);
/// The two step counts of a [`NodeState`], the bits of g in the exact modes.
const STEPS: u64 = (1 << (2 * STEP_BITS)) - 1;
/// One straight step, one diagonal step, in the [`STEPS`] bits.
const STRAIGHT_STEP: u64 = 1 << STEP_BITS;
const DIAGONAL_STEP: u64 = 1;
const DIR_SHIFT: u32 = 2 * STEP_BITS;
const TAG_SHIFT: u32 = DIR_SHIFT + 3;
/// Generations run from 1 to this; then every word is cleared and they restart at 1.
const MAX_GENERATION: u32 = (1 << (64 - TAG_SHIFT - 1)) - 1;

/// A reusable search over one grid: holds the grid padded with a blocked border, the allowed
/// moves of every cell (corner rule applied once) and per-query state that is reset lazily
/// with a generation stamp, so repeated queries cost nothing per map cell (the stamp has 8 bits:
/// the states are cleared once every 255 queries).
pub struct Searcher {
    width: u32,
    height: u32,
    /// Padded width (width + 2).
    pw: usize,
    /// Allowed moves per padded cell: bit k set = move k allowed (see [`MOVES`]). 0 for blocked cells.
    moves: Vec<u8>,
    /// The padded grid: 1 free, 0 blocked (the border is blocked).
    free: Vec<u8>,
    offsets: [isize; 8],
    nodes: Vec<NodeState>,
    /// Guided mode: g of each padded cell (valid where the node's tag is current).
    guided_g: Vec<f64>,
    generation: u32,
    open: Open,
    guidance: Vec<f32>,
    jps: jps::JpsState,
}

impl Searcher {
    /// Prepares a grid for searching: O(cells), done once per map.
    pub fn new(grid: &Grid) -> Self {
        let (w, h) = (grid.width as usize, grid.height as usize);
        let pw = w + 2;
        let ph = h + 2;
        let mut padded = vec![0u8; pw * ph];
        let free = grid.free_cells();
        for r in 0..h {
            padded[(r + 1) * pw + 1..(r + 1) * pw + 1 + w]
                .copy_from_slice(&free[r * w..(r + 1) * w]);
        }
        let offsets: [isize; 8] = MOVES.map(|(dc, dr)| dr as isize * pw as isize + dc as isize);
        let mut moves = vec![0u8; pw * ph];
        for r in 1..=h {
            for c in 1..=w {
                let i = r * pw + c;
                if padded[i] == 0 {
                    continue;
                }
                let mut m = 0u8;
                for (k, &(dc, dr)) in MOVES.iter().enumerate() {
                    let j = (i as isize + offsets[k]) as usize;
                    if padded[j] == 0 {
                        continue;
                    }
                    if is_diagonal(k) {
                        let a = (i as isize + dc as isize) as usize;
                        let b = (i as isize + dr as isize * pw as isize) as usize;
                        if padded[a] == 0 || padded[b] == 0 {
                            continue;
                        }
                    }
                    m |= 1 << k;
                }
                moves[i] = m;
            }
        }
        let n = pw * ph;
        Self {
            width: grid.width,
            height: grid.height,
            pw,
            moves,
            free: padded,
            offsets,
            nodes: vec![0; n],
            guided_g: Vec::new(),
            generation: 0,
            open: Open::default(),
            guidance: Vec::new(),
            jps: jps::JpsState::default(),
        }
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    #[inline(always)]
    fn pad(&self, cell: Cell) -> usize {
        (cell.row as usize + 1) * self.pw + cell.col as usize + 1
    }

    /// True when the cell is on the grid and free.
    pub fn is_free(&self, cell: Cell) -> bool {
        cell.col < self.width && cell.row < self.height && self.free[self.pad(cell)] != 0
    }

    /// An endpoint must be on the grid and free (as [`Grid::check_endpoint`]).
    fn check_endpoint(&self, which: Endpoint, cell: Cell) -> Result<(), PlanError> {
        check_on_map(which, cell, self.width, self.height)?;
        if !self.is_free(cell) {
            return Err(PlanError::Occupied { which, cell });
        }
        Ok(())
    }

    /// Checks start and goal and runs one search. See the module docs for the definition.
    pub fn search<O: SearchObserver>(
        &mut self,
        start: Cell,
        goal: Cell,
        mode: Mode<'_>,
        params: &SearchParams,
        observer: &mut O,
    ) -> Result<SearchOutput, PlanError> {
        self.check_endpoint(Endpoint::Start, start)?;
        self.check_endpoint(Endpoint::Goal, goal)?;
        let alpha = match mode {
            Mode::GuidedSteps { steps, alpha } => {
                self.begin_guided(steps.len(), alpha)?;
                // Steps 1..=65535 are values in (0, 1]; only step 0 is out. Checked as the
                // values are checked in `Guided`.
                if !steps
                    .chunks(4096)
                    .all(|b| b.iter().fold(true, |ok, &k| ok & (k != 0)))
                    && let Some(index) = steps.iter().position(|&k| k == 0)
                {
                    return Err(PlanError::GuidanceValue { index, value: 0.0 });
                }
                let w = self.width as usize;
                for (r, dst) in self.guidance_rows().enumerate() {
                    for (d, &k) in dst.iter_mut().zip(&steps[r * w..(r + 1) * w]) {
                        *d = crate::cost::from_u16(k);
                    }
                }
                alpha
            }
            Mode::Guided { cost, alpha } => {
                self.begin_guided(cost.len(), alpha)?;
                // Every value in (0, 1] (NaN fails both comparisons, ±inf one), checked a block
                // at a time without early exits so that the check vectorises; the first bad
                // value is looked for only when there is one.
                let valid = |v: f32| v > 0.0 && v <= 1.0;
                if !cost
                    .chunks(4096)
                    .all(|b| b.iter().fold(true, |ok, &v| ok & valid(v)))
                    && let Some((index, &value)) =
                        cost.iter().enumerate().find(|(_, v)| !valid(**v))
                {
                    return Err(PlanError::GuidanceValue { index, value });
                }
                let w = self.width as usize;
                for (r, dst) in self.guidance_rows().enumerate() {
                    dst.copy_from_slice(&cost[r * w..(r + 1) * w]);
                }
                alpha
            }
            _ => 1.0,
        };
        Ok(match mode {
            Mode::Dijkstra => self.run::<DijkstraKeys, O>(start, goal, alpha, params, observer),
            Mode::AStar => self.run::<AStarKeys, O>(start, goal, alpha, params, observer),
            Mode::Jps => self.jump_point_search(start, goal, params),
            Mode::Guided { .. } | Mode::GuidedSteps { .. } => {
                self.run::<GuidedKeys, O>(start, goal, alpha, params, observer)
            }
        })
    }

    /// What both guided modes check and size first: `len` guidance entries (one a cell), alpha
    /// in [0, 1], and the guided g buffer.
    fn begin_guided(&mut self, len: usize, alpha: f64) -> Result<(), PlanError> {
        let n = self.width as usize * self.height as usize;
        if len != n {
            return Err(PlanError::GuidanceSize {
                expected: n,
                actual: len,
            });
        }
        if !(alpha.is_finite() && (0.0..=1.0).contains(&alpha)) {
            return Err(PlanError::BadParameter(format!(
                "alpha must be in [0, 1], got {alpha}"
            )));
        }
        self.guided_g.resize(self.nodes.len(), 0.0);
        Ok(())
    }

    /// The rows of the padded guidance buffer that hold the map's cells, in image order (one
    /// slice of `width` values per row), for a query's guidance to be laid out in padded
    /// order once. The border (1.0) is never written after the buffer is sized.
    fn guidance_rows(&mut self) -> impl Iterator<Item = &mut [f32]> {
        let pw = self.pw;
        let padded_len = pw * (self.height as usize + 2);
        if self.guidance.len() != padded_len {
            self.guidance.clear();
            self.guidance.resize(padded_len, 1.0);
        }
        let w = self.width as usize;
        self.guidance[pw..pw * (self.height as usize + 1)]
            .chunks_exact_mut(pw)
            .map(move |row| &mut row[1..1 + w])
    }

    /// The search loop under the key rule `K`. Start and goal are free cells.
    fn run<K: KeyRule, O: SearchObserver>(
        &mut self,
        start: Cell,
        goal: Cell,
        alpha: f64,
        params: &SearchParams,
        obs: &mut O,
    ) -> SearchOutput {
        let t0 = Instant::now();
        self.generation += 1;
        if self.generation > MAX_GENERATION {
            self.nodes.fill(0);
            self.generation = 1;
        }
        let open_tag = (self.generation as u64) << 1;
        let closed_tag = open_tag | 1;
        let limit = params.max_expansions.unwrap_or(usize::MAX);
        let pw = self.pw;
        let w = self.width as usize;
        let sp = self.pad(start);
        let gp = self.pad(goal);
        let (gc, gr) = (goal.col as i64 + 1, goal.row as i64 + 1); // padded coordinates
        let offsets = self.offsets;
        let moves = &self.moves[..];
        let guidance = &self.guidance[..];
        let nodes = &mut self.nodes[..];
        let guided_g = &mut self.guided_g[..];
        let open = &mut self.open;

        let rule = K::new((gc, gr), alpha);
        let keys = |p: usize, c: i64, r: i64, g: u64| rule.keys(guidance, p, c, r, g);
        let unpad = |p: usize| -> u32 { ((p / pw - 1) * w + p % pw - 1) as u32 };

        let mut out = SearchOutput::default();
        nodes[sp] = open_tag << TAG_SHIFT;
        if K::GUIDED {
            guided_g[sp] = 0.0;
        }
        let (f0, h0) = keys(sp, start.col as i64 + 1, start.row as i64 + 1, 0);
        obs.opened(unpad(sp), f0);
        open.reset(f0);
        open.push(entry(f0, h0, sp as u32), f0);

        while let Some(e) = open.pop(|v| {
            // SAFETY: every index pushed is a valid padded index.
            unsafe { *nodes.get_unchecked(v) >> TAG_SHIFT == closed_tag }
        }) {
            let u = entry_node(e);
            // SAFETY: every index pushed is a valid padded index.
            let su = unsafe { nodes.get_unchecked_mut(u) };
            if *su >> TAG_SHIFT == closed_tag {
                continue;
            }
            *su |= 1 << TAG_SHIFT;
            let gu = *su & STEPS;
            out.expansions += 1;
            let (uc, ur) = (u % pw, u / pw);
            let flat = ((ur - 1) * w + uc - 1) as u32;
            out.closed.push(flat);
            obs.closed(flat, entry_f(e));
            if u == gp {
                out.found = true;
                break;
            }
            if out.expansions >= limit {
                break;
            }
            let (uc, ur) = (uc as i64, ur as i64);
            let (cu, gu_f) = if K::GUIDED {
                // SAFETY: u is a valid padded index.
                unsafe {
                    (
                        *guidance.get_unchecked(u) as f64,
                        *guided_g.get_unchecked(u),
                    )
                }
            } else {
                (1.0, 0.0)
            };
            // SAFETY: u is a valid padded index.
            let mut m = unsafe { *moves.get_unchecked(u) };
            while m != 0 {
                let k = m.trailing_zeros() as usize;
                m &= m - 1;
                // The moves of a cell only lead to free cells inside the padded grid.
                let v = (u as isize + offsets[k]) as usize;
                // SAFETY: v is a valid padded index (see above).
                let sv = unsafe { nodes.get_unchecked_mut(v) };
                let tag = *sv >> TAG_SHIFT;
                if tag == closed_tag {
                    continue;
                }
                // Exact modes count straight and diagonal steps, so equal path lengths give
                // bit-identical keys; the guided mode accumulates floats.
                let gv = if K::GUIDED {
                    (gu_f + if is_diagonal(k) { SQRT2 * cu } else { cu }).to_bits()
                } else if !is_diagonal(k) {
                    gu + STRAIGHT_STEP
                } else {
                    gu + DIAGONAL_STEP
                };
                let fresh = tag != open_tag;
                // g of the node before this update, when it is open.
                let old_g = if fresh {
                    0
                } else if K::GUIDED {
                    // SAFETY: v is a valid padded index.
                    unsafe { *guided_g.get_unchecked(v) }.to_bits()
                } else {
                    *sv & STEPS
                };
                if !fresh {
                    let better = if K::GUIDED {
                        f64::from_bits(gv) < f64::from_bits(old_g)
                    } else {
                        packed_len(gv) < packed_len(old_g)
                    };
                    if !better {
                        continue;
                    }
                }
                *sv = open_tag << TAG_SHIFT | (k as u64) << DIR_SHIFT;
                if K::GUIDED {
                    // SAFETY: v is a valid padded index.
                    unsafe { *guided_g.get_unchecked_mut(v) = f64::from_bits(gv) };
                } else {
                    *sv |= gv;
                }
                let (dc, dr) = MOVES[k];
                let (vc, vr) = (uc + dc as i64, ur + dr as i64);
                let (f, h) = keys(v, vc, vr, gv);
                if fresh {
                    obs.opened(unpad(v), f);
                } else {
                    let (old_f, _) = keys(v, vc, vr, old_g);
                    obs.updated(unpad(v), old_f, f);
                }
                open.push(entry(f, h, v as u32), f);
            }
        }

        if out.found {
            let mut p = gp;
            let mut path = vec![unpad(p)];
            while p != sp {
                let k = (nodes[p] >> DIR_SHIFT) as usize & 7;
                p = (p as isize - offsets[k]) as usize;
                path.push(unpad(p));
            }
            path.reverse();
            out.cost = path_cost(self.width, &path);
            out.path = path;
        }
        out.time = t0.elapsed();
        out
    }
}

/// One search on a grid (prepares a [`Searcher`]; use one directly for repeated queries).
pub fn search(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    mode: Mode<'_>,
    params: &SearchParams,
) -> Result<SearchOutput, PlanError> {
    Searcher::new(grid).search(start, goal, mode, params, &mut NoObserver)
}

#[cfg(test)]
mod tests;
