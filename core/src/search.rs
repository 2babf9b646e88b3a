//! Grid search: Dijkstra, exact A*, and the guided A* of Neural A* / ViT-A*.
//!
//! # The one search definition
//! This module is the only definition of the search. The planners at run time and the
//! differentiable search used in training (the PyO3 extension under `models/pyext`, which calls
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
//!   - In these two exact modes g and h are kept as integer counts of straight and diagonal
//!     steps, and a key `a + b·√2` is evaluated once as `a + b * SQRT2` in `f64`: equal lengths
//!     give bit-identical keys, so ties are real ties and the tie-breaking below applies.
//!   - [`Mode::Guided`] (Neural A* semantics in the octile metric, `α` = `alpha`, default 0.5):
//!     `g(v) = g(u) + len(u, v) · C(u)`, `h = (1 − α) · (h0(v) + C(v))`, `f = α · g(v) + h`.
//!     The guidance lowers the cost of moving out of cells it believes are on the path and is
//!     added to the heuristic, as in Neural A*. The step is evaluated as `g(u) + C(u)` for a
//!     straight move and `g(u) + √2 · C(u)` for a diagonal one (f64, C widened from f32).
//!     `C` must lie in (0, 1]; with `C ≡ 1` the keys are an affine function of the A* keys, so
//!     the expansion order equals A*'s up to floating-point rounding of near-ties. It is not
//!     guaranteed optimal.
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

use crate::error::{Endpoint, PlanError};
use crate::grid::Grid;
use crate::map::Cell;

/// √2, the length of a diagonal move in cells.
pub const SQRT2: f64 = std::f64::consts::SQRT_2;
/// Default weight α of `g` in the guided key (Neural A*'s `g_ratio`).
pub const DEFAULT_ALPHA: f64 = 0.5;

/// Octile distance between two cells, in cells (the heuristic `h0`).
#[inline]
pub fn octile(a: Cell, b: Cell) -> f64 {
    let dx = (a.col as f64 - b.col as f64).abs();
    let dy = (a.row as f64 - b.row as f64).abs();
    octile_dxdy(dx, dy)
}

#[inline]
fn octile_dxdy(dx: f64, dy: f64) -> f64 {
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    (hi - lo) + SQRT2 * lo
}

/// What orders the search (see the module docs for the exact keys).
#[derive(Clone, Copy, Debug)]
pub enum Mode<'a> {
    /// Uniform-cost search: exactly optimal, no heuristic.
    Dijkstra,
    /// A* with the octile heuristic: exactly optimal.
    AStar,
    /// Guided A*: `cost` is the guidance map C, row-major in image order, values in (0, 1].
    Guided { cost: &'a [f32], alpha: f64 },
}

impl Mode<'_> {
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Dijkstra => "dijkstra",
            Mode::AStar => "astar",
            Mode::Guided { .. } => "guided",
        }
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
}

/// A heap entry: `f` bits (high 64), the tie-breaker `h` as `f32` bits (32), the padded node
/// index (low 32). Keys are never negative, so the IEEE bit patterns order like the numbers and
/// one `u128` comparison orders entries by (f, h, node).
type Entry = u128;

#[inline(always)]
fn entry(f: f64, h: f64, node: u32) -> Entry {
    ((f.to_bits() as u128) << 64) | (((h as f32).to_bits() as u128) << 32) | node as u128
}

#[inline(always)]
fn entry_node(e: Entry) -> usize {
    (e as u32) as usize
}

#[inline(always)]
fn entry_f(e: Entry) -> f64 {
    f64::from_bits((e >> 64) as u64)
}

/// A 4-ary min-heap with lazy deletion (stale entries are skipped when popped). Four 16-byte
/// children fill one cache line. A one-entry "hot slot" in front of it holds the entry to be
/// popped next when that entry was the last one pushed and is smaller than everything in the
/// heap: the common case of a search walking towards its goal costs no heap operation. The pop
/// order is exactly the order of the keys either way.
#[derive(Default)]
struct Heap {
    v: Vec<Entry>,
    slot: Option<Entry>,
}

impl Heap {
    #[inline(always)]
    fn push(&mut self, e: Entry) {
        match self.slot {
            None => {
                if self.v.first().is_none_or(|&top| e < top) {
                    self.slot = Some(e);
                    return;
                }
            }
            Some(s) => {
                if e < s {
                    self.slot = Some(e);
                    self.push_heap(s);
                    return;
                }
            }
        }
        self.push_heap(e);
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<Entry> {
        match self.slot.take() {
            Some(s) => Some(s),
            None => self.pop_heap(),
        }
    }

    #[inline(always)]
    fn push_heap(&mut self, e: Entry) {
        let v = &mut self.v;
        let mut i = v.len();
        v.push(e);
        // SAFETY: all indices are < v.len().
        unsafe {
            while i > 0 {
                let p = (i - 1) >> 2;
                let pe = *v.get_unchecked(p);
                if pe <= e {
                    break;
                }
                *v.get_unchecked_mut(i) = pe;
                i = p;
            }
            *v.get_unchecked_mut(i) = e;
        }
    }

    #[inline(always)]
    fn pop_heap(&mut self) -> Option<Entry> {
        let v = &mut self.v;
        let last = v.pop()?;
        let n = v.len();
        if n == 0 {
            return Some(last);
        }
        // SAFETY: all indices are checked against n.
        unsafe {
            let top = *v.get_unchecked(0);
            let mut i = 0;
            loop {
                let c0 = 4 * i + 1;
                if c0 >= n {
                    break;
                }
                let mut c = c0;
                let mut ce = *v.get_unchecked(c0);
                let end = (c0 + 4).min(n);
                for j in c0 + 1..end {
                    let je = *v.get_unchecked(j);
                    if je < ce {
                        ce = je;
                        c = j;
                    }
                }
                if ce >= last {
                    break;
                }
                *v.get_unchecked_mut(i) = ce;
                i = c;
            }
            *v.get_unchecked_mut(i) = last;
            Some(top)
        }
    }

    fn clear(&mut self) {
        self.v.clear();
        self.slot = None;
    }
}

/// Per-node search state, 16 bytes: one cache line access per node visit.
#[derive(Clone, Copy, Default)]
#[repr(C)]
struct NodeState {
    /// `generation << 1 | closed`: the node belongs to the current query when the generation
    /// matches (buffers are never cleared between queries).
    mark: u32,
    parent: u32,
    /// Exact modes: straight steps (high 32 bits) and diagonal steps (low 32 bits) of g.
    /// Guided mode: the bits of g as f64.
    g: u64,
}

/// A reusable search over one grid: holds the grid padded with a blocked border, the allowed
/// moves of every cell (corner rule applied once) and per-query state that is reset lazily
/// with a generation stamp, so repeated queries cost nothing per map cell.
pub struct Searcher {
    width: u32,
    height: u32,
    /// Padded width (width + 2).
    pw: usize,
    /// Allowed moves per padded cell: bit k set = move k allowed (see `DIRS`). 0 for blocked cells.
    moves: Vec<u8>,
    /// The padded grid: 1 free, 0 blocked (the border is blocked).
    free: Vec<u8>,
    offsets: [isize; 8],
    nodes: Vec<NodeState>,
    generation: u32,
    heap: Heap,
    guidance: Vec<f32>,
}

/// The 8 moves as (dcol, drow); 0..4 straight, 4..8 diagonal.
const DIRS: [(i32, i32); 8] = [
    (1, 0),
    (0, 1),
    (-1, 0),
    (0, -1),
    (1, 1),
    (-1, 1),
    (-1, -1),
    (1, -1),
];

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
        let offsets: [isize; 8] = DIRS.map(|(dc, dr)| dr as isize * pw as isize + dc as isize);
        let mut moves = vec![0u8; pw * ph];
        for r in 1..=h {
            for c in 1..=w {
                let i = r * pw + c;
                if padded[i] == 0 {
                    continue;
                }
                let mut m = 0u8;
                for (k, &(dc, dr)) in DIRS.iter().enumerate() {
                    let j = (i as isize + offsets[k]) as usize;
                    if padded[j] == 0 {
                        continue;
                    }
                    if k >= 4 {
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
            nodes: vec![NodeState::default(); n],
            generation: 0,
            heap: Heap::default(),
            guidance: Vec::new(),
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

    /// Checks start and goal and runs one search. See the module docs for the definition.
    pub fn search<O: SearchObserver>(
        &mut self,
        start: Cell,
        goal: Cell,
        mode: Mode<'_>,
        params: &SearchParams,
        observer: &mut O,
    ) -> Result<SearchOutput, PlanError> {
        for (which, cell) in [(Endpoint::Start, start), (Endpoint::Goal, goal)] {
            if cell.col >= self.width || cell.row >= self.height {
                return Err(PlanError::CellOutsideMap {
                    which,
                    cell,
                    width: self.width,
                    height: self.height,
                });
            }
            if !self.is_free(cell) {
                return Err(PlanError::Occupied { which, cell });
            }
        }
        let n = self.width as usize * self.height as usize;
        let alpha = match mode {
            Mode::Guided { cost, alpha } => {
                if cost.len() != n {
                    return Err(PlanError::GuidanceSize {
                        expected: n,
                        actual: cost.len(),
                    });
                }
                if !(alpha.is_finite() && (0.0..=1.0).contains(&alpha)) {
                    return Err(PlanError::BadParameter(format!(
                        "alpha must be in [0, 1], got {alpha}"
                    )));
                }
                if let Some((index, &value)) = cost
                    .iter()
                    .enumerate()
                    .find(|(_, v)| !(v.is_finite() && **v > 0.0 && **v <= 1.0))
                {
                    return Err(PlanError::GuidanceValue { index, value });
                }
                // Lay the guidance out in padded order once per query.
                let pw = self.pw;
                self.guidance.clear();
                self.guidance.resize(pw * (self.height as usize + 2), 1.0);
                let w = self.width as usize;
                for r in 0..self.height as usize {
                    self.guidance[(r + 1) * pw + 1..(r + 1) * pw + 1 + w]
                        .copy_from_slice(&cost[r * w..(r + 1) * w]);
                }
                alpha
            }
            _ => 1.0,
        };
        Ok(match mode {
            Mode::Dijkstra => self.run::<0, O>(start, goal, alpha, params, observer),
            Mode::AStar => self.run::<1, O>(start, goal, alpha, params, observer),
            Mode::Guided { .. } => self.run::<2, O>(start, goal, alpha, params, observer),
        })
    }

    /// The search loop. `KIND`: 0 Dijkstra, 1 A*, 2 guided. Start and goal are free cells.
    fn run<const KIND: u8, O: SearchObserver>(
        &mut self,
        start: Cell,
        goal: Cell,
        alpha: f64,
        params: &SearchParams,
        obs: &mut O,
    ) -> SearchOutput {
        let t0 = Instant::now();
        self.generation += 1;
        if self.generation >= 1 << 31 {
            self.nodes.iter_mut().for_each(|s| s.mark = 0);
            self.generation = 1;
        }
        let open_mark = self.generation << 1;
        let closed_mark = open_mark | 1;
        self.heap.clear();
        let limit = params.max_expansions.unwrap_or(usize::MAX);
        let pw = self.pw;
        let sp = self.pad(start);
        let gp = self.pad(goal);
        let (gc, gr) = (goal.col as i64 + 1, goal.row as i64 + 1); // padded coordinates
        let one_m_alpha = 1.0 - alpha;
        let offsets = self.offsets;
        let moves = &self.moves[..];
        let guidance = &self.guidance[..];
        let nodes = &mut self.nodes[..];
        let heap = &mut self.heap;

        // Octile heuristic as exact integer parts: h0 = straight + diagonal * sqrt(2).
        #[inline(always)]
        fn octile_parts(c: i64, r: i64, gc: i64, gr: i64) -> (u64, u64) {
            let (dx, dy) = ((c - gc).unsigned_abs(), (r - gr).unsigned_abs());
            let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
            (hi - lo, lo)
        }
        // Keys (f, h) of the node at padded (c, r) / index p with stored g.
        let keys = |p: usize, c: i64, r: i64, g: u64| -> (f64, f64) {
            match KIND {
                0 => ((g >> 32) as f64 + (g & 0xffff_ffff) as f64 * SQRT2, 0.0),
                1 => {
                    let (hs, hd) = octile_parts(c, r, gc, gr);
                    let (a, b) = (g >> 32, g & 0xffff_ffff);
                    let h = hs as f64 + hd as f64 * SQRT2;
                    ((a + hs) as f64 + (b + hd) as f64 * SQRT2, h)
                }
                _ => {
                    let (hs, hd) = octile_parts(c, r, gc, gr);
                    // SAFETY: p is a valid padded index.
                    let cv = unsafe { *guidance.get_unchecked(p) } as f64;
                    let h = one_m_alpha * ((hs as f64 + hd as f64 * SQRT2) + cv);
                    (alpha * f64::from_bits(g) + h, h)
                }
            }
        };
        let unpad = |p: usize| -> u32 { ((p / pw - 1) * (pw - 2) + p % pw - 1) as u32 };

        let mut out = SearchOutput::default();
        let mut closed_padded: Vec<u32> = Vec::new();
        nodes[sp] = NodeState {
            mark: open_mark,
            parent: sp as u32,
            g: if KIND == 2 { 0f64.to_bits() } else { 0 },
        };
        let (f0, h0) = keys(sp, start.col as i64 + 1, start.row as i64 + 1, nodes[sp].g);
        obs.opened(unpad(sp), f0);
        heap.push(entry(f0, h0, sp as u32));

        while let Some(e) = heap.pop() {
            let u = entry_node(e);
            // SAFETY: every index pushed is a valid padded index.
            let su = unsafe { nodes.get_unchecked_mut(u) };
            if su.mark == closed_mark {
                continue;
            }
            su.mark = closed_mark;
            let gu = su.g;
            out.expansions += 1;
            closed_padded.push(u as u32);
            obs.closed(unpad(u), entry_f(e));
            if u == gp {
                out.found = true;
                break;
            }
            if out.expansions >= limit {
                break;
            }
            let (uc, ur) = ((u % pw) as i64, (u / pw) as i64);
            let cu = if KIND == 2 {
                unsafe { *guidance.get_unchecked(u) as f64 }
            } else {
                1.0
            };
            let gu_f = f64::from_bits(gu);
            let mut m = unsafe { *moves.get_unchecked(u) };
            while m != 0 {
                let k = m.trailing_zeros() as usize;
                m &= m - 1;
                let v = (u as isize + offsets[k]) as usize;
                let sv = unsafe { nodes.get_unchecked_mut(v) };
                if sv.mark == closed_mark {
                    continue;
                }
                // Exact modes count straight (high 32 bits) and diagonal (low 32 bits) steps, so
                // equal path lengths give bit-identical keys; the guided mode accumulates floats.
                let gv = if KIND == 2 {
                    (gu_f + if k < 4 { cu } else { SQRT2 * cu }).to_bits()
                } else if k < 4 {
                    gu + (1 << 32)
                } else {
                    gu + 1
                };
                let fresh = sv.mark != open_mark;
                if !fresh {
                    let better = if KIND == 2 {
                        f64::from_bits(gv) < f64::from_bits(sv.g)
                    } else {
                        let val = |s: u64| (s >> 32) as f64 + (s & 0xffff_ffff) as f64 * SQRT2;
                        val(gv) < val(sv.g)
                    };
                    if !better {
                        continue;
                    }
                }
                let old_g = sv.g;
                *sv = NodeState {
                    mark: open_mark,
                    parent: u as u32,
                    g: gv,
                };
                let (dc, dr) = DIRS[k];
                let (vc, vr) = (uc + dc as i64, ur + dr as i64);
                let (f, h) = keys(v, vc, vr, gv);
                if fresh {
                    obs.opened(unpad(v), f);
                } else {
                    let (old_f, _) = keys(v, vc, vr, old_g);
                    obs.updated(unpad(v), old_f, f);
                }
                heap.push(entry(f, h, v as u32));
            }
        }

        out.closed = closed_padded.iter().map(|&p| unpad(p as usize)).collect();
        if out.found {
            let mut p = gp;
            let mut path = vec![unpad(p)];
            while p != sp {
                p = nodes[p].parent as usize;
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

/// Octile length in cells of a path of flat indices.
pub fn path_cost(width: u32, path: &[u32]) -> f64 {
    let w = width as i64;
    let mut cost = 0.0;
    for pair in path.windows(2) {
        let (a, b) = (pair[0] as i64, pair[1] as i64);
        let (dc, dr) = ((a % w - b % w).abs(), (a / w - b / w).abs());
        cost += if dc + dr == 2 {
            SQRT2
        } else {
            (dc + dr) as f64
        };
    }
    cost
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The heap with its hot slot pops exactly the order of a reference binary heap.
    #[test]
    fn heap_pops_in_key_order() {
        let mut rng = crate::rng::SplitMix64::new(42);
        let mut heap = Heap::default();
        let mut reference = std::collections::BinaryHeap::new();
        for step in 0..20_000u32 {
            if rng.chance(0.55) {
                let e = entry((rng.below(50) as f64) * 0.5, rng.below(5) as f64, step);
                heap.push(e);
                reference.push(std::cmp::Reverse(e));
            } else {
                assert_eq!(heap.pop(), reference.pop().map(|r| r.0));
            }
        }
        while let Some(std::cmp::Reverse(e)) = reference.pop() {
            assert_eq!(heap.pop(), Some(e));
        }
        assert_eq!(heap.pop(), None);
    }
}
