//! Batched searches and the closed-form straight-through gradient (pure Rust, no Python).
//!
//! The differentiable search of Neural A* selects, at every step `t`, the open node with the
//! smallest key and lets the gradient through the softmax `p_t = softmax(−f_t / τ)` over the open
//! set (straight-through). `g`, the open set and the parents carry no gradient, and `f` depends
//! on the guidance `C(w)` of a node `w` only through `(1 − α)·C(w)` in its heuristic. With
//! `u = ∂L/∂closed_T` the gradient is therefore
//!
//! ```text
//! ∂L/∂C(w) = −((1 − α)/τ) · Σ_t p_t(w) · (u(w) − ⟨p_t, u⟩)
//! ```
//!
//! While the key of `w` is unchanged, `p_t(w) = e(w)/Z_t` with `e(w) = exp(−(f(w) − c)/τ)` fixed
//! (`c`, the key of the start, only scales every `e` alike), so the sum over the steps of one such
//! interval is `e(w)·(u(w)·ΔA − ΔB)` with the running prefix sums `A = Σ_t 1/Z_t` and
//! `B = Σ_t S_t/Z_t²`, `S_t = Σ_open e·u`. `Z` and `S` are maintained as nodes enter, change key in
//! or leave the open set, which the search reports through [`SearchObserver`]. One search gives
//! the closed set (and so `u`); a second, identical search accumulates the gradient: O(T log N)
//! time, O(H·W) memory.

use vitastar_core::search::{Mode, SearchObserver, SearchParams, Searcher};
use vitastar_core::{Cell, Grid};

/// One problem of a batch: views into the batch arrays.
pub struct Problem<'a> {
    pub width: u32,
    pub height: u32,
    /// 0 blocked, non-zero free; row-major, image order.
    pub free: &'a [u8],
    /// Guidance in (0, 1] (guided mode only).
    pub cost: Option<&'a [f32]>,
    pub start: Cell,
    pub goal: Cell,
}

/// What a forward search returns for one problem.
#[derive(Clone, Debug, Default)]
pub struct Forward {
    pub found: bool,
    pub expansions: usize,
    pub path_cost: f64,
    /// `path_cost` before any shortening (the search's own path).
    pub raw_cost: f64,
    /// Closed nodes (flat indices) in expansion order.
    pub closed: Vec<u32>,
    /// Path from start to goal (flat indices), empty when not found.
    pub path: Vec<u32>,
}

/// Which search to run (see `vitastar_core::search` for the exact keys).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    Dijkstra,
    AStar,
    Guided {
        alpha: f64,
    },
    /// Neural A*'s cost model: every one of the 8 moves costs 1 (`Mode::ChebyshevAStar`).
    ChebyshevAStar,
    /// Uniform-cost search with every move costing 1 (`Mode::ChebyshevDijkstra`).
    ChebyshevDijkstra,
}

pub(crate) fn grid_of(p: &Problem) -> Result<Grid, String> {
    Grid::from_free(p.width, p.height, p.free.to_vec()).map_err(|e| e.to_string())
}

fn mode_of<'a>(kind: Kind, cost: Option<&'a [f32]>) -> Result<Mode<'a>, String> {
    Ok(match kind {
        Kind::Dijkstra => Mode::Dijkstra,
        Kind::AStar => Mode::AStar,
        Kind::Guided { alpha } => Mode::Guided {
            cost: cost.ok_or("guided search needs a cost map")?,
            alpha,
        },
        Kind::ChebyshevAStar => Mode::ChebyshevAStar,
        Kind::ChebyshevDijkstra => Mode::ChebyshevDijkstra,
    })
}

/// Runs one search, then shortens its path with lookahead `shorten` path cells (below 2: the
/// search's path as it is; `vitastar_core::path::shorten`, as the planners run it).
pub fn forward(
    p: &Problem,
    kind: Kind,
    max_expansions: Option<usize>,
    shorten: usize,
) -> Result<Forward, String> {
    let grid = grid_of(p)?;
    let mut s = Searcher::new(&grid);
    let params = SearchParams { max_expansions };
    let mode = mode_of(kind, p.cost)?;
    let out = s
        .search(
            p.start,
            p.goal,
            mode,
            &params,
            &mut vitastar_core::search::NoObserver,
        )
        .map_err(|e| e.to_string())?;
    let short = vitastar_core::path::shorten::shorten_after(&grid, &mode, &out.path, shorten);
    // The shortening measures octile lengths; a mode with a cost of its own (Chebyshev) is
    // exact, so its path comes back as it is, with the search's cost.
    let path_cost = if mode.costs_octile_length() {
        short.cost
    } else {
        out.cost
    };
    Ok(Forward {
        found: out.found,
        expansions: out.expansions,
        path_cost,
        raw_cost: out.cost,
        closed: out.closed,
        path: short.path,
    })
}

/// Accumulates the straight-through gradient from the search's events.
struct GradObserver<'a> {
    u: &'a [f64],
    inv_tau: f64,
    /// Key of the start: the shift `c` of every `e` (set by the first event).
    c: Option<f64>,
    e: Vec<f64>,
    a0: Vec<f64>,
    b0: Vec<f64>,
    /// Position in `open` + 1 (0: not open).
    pos: Vec<u32>,
    open: Vec<u32>,
    z: f64,
    s: f64,
    z_peak: f64,
    a: f64,
    b: f64,
    /// Σ over intervals of e·(u·ΔA − ΔB), before the factor −(1−α)/τ.
    acc: &'a mut [f64],
}

impl<'a> GradObserver<'a> {
    fn new(u: &'a [f64], tau: f64, acc: &'a mut [f64]) -> Self {
        let n = u.len();
        Self {
            u,
            inv_tau: 1.0 / tau,
            c: None,
            e: vec![0.0; n],
            a0: vec![0.0; n],
            b0: vec![0.0; n],
            pos: vec![0; n],
            open: Vec::new(),
            z: 0.0,
            s: 0.0,
            z_peak: 0.0,
            a: 0.0,
            b: 0.0,
            acc,
        }
    }

    #[inline]
    fn enter(&mut self, node: u32, f: f64) {
        let c = *self.c.get_or_insert(f);
        let i = node as usize;
        let e = (-(f - c) * self.inv_tau).exp();
        self.e[i] = e;
        self.a0[i] = self.a;
        self.b0[i] = self.b;
        self.z += e;
        self.s += e * self.u[i];
        if self.z > self.z_peak {
            self.z_peak = self.z;
        }
        if self.pos[i] == 0 {
            self.open.push(node);
            self.pos[i] = self.open.len() as u32;
        }
    }

    /// Ends the open interval of `node` at the current prefix sums.
    #[inline]
    fn leave(&mut self, node: u32, remove: bool) {
        let i = node as usize;
        let e = self.e[i];
        let u = self.u[i];
        self.acc[i] += e * (u * (self.a - self.a0[i]) - (self.b - self.b0[i]));
        self.z -= e;
        self.s -= e * u;
        if remove {
            let p = self.pos[i] as usize - 1;
            let last = self.open.pop().expect("open list not empty");
            if last != node {
                self.open[p] = last;
                self.pos[last as usize] = p as u32 + 1;
            }
            self.pos[i] = 0;
        }
        // Z is kept by adding and subtracting; when it falls far below its peak, recompute it
        // exactly so that cancellation cannot build up.
        if self.z < 1e-6 * self.z_peak {
            let (mut z, mut s) = (0.0, 0.0);
            for &w in &self.open {
                let w = w as usize;
                if w == i && !remove {
                    continue;
                }
                z += self.e[w];
                s += self.e[w] * self.u[w];
            }
            self.z = z;
            self.s = s;
            self.z_peak = z;
        }
    }

    fn finish(&mut self) {
        let open = std::mem::take(&mut self.open);
        for &w in &open {
            let i = w as usize;
            self.acc[i] += self.e[i] * (self.u[i] * (self.a - self.a0[i]) - (self.b - self.b0[i]));
        }
    }
}

impl SearchObserver for GradObserver<'_> {
    fn opened(&mut self, node: u32, f: f64) {
        self.enter(node, f);
    }
    fn updated(&mut self, node: u32, _old_f: f64, new_f: f64) {
        self.leave(node, false);
        self.enter(node, new_f);
    }
    fn closed(&mut self, node: u32, _f: f64) {
        // Step t: the softmax runs over the open set that still holds the selected node.
        let z = self.z;
        self.a += 1.0 / z;
        self.b += self.s / (z * z);
        self.leave(node, true);
    }
}

/// The gradient ∂L/∂C of one problem given `u = ∂L/∂closed` (both row-major over the map).
/// Runs the guided search once more (it is deterministic: the same as the forward pass).
pub fn straight_through_grad(
    p: &Problem,
    alpha: f64,
    tau: f64,
    max_expansions: Option<usize>,
    u: &[f64],
    grad: &mut [f64],
) -> Result<usize, String> {
    let grid = grid_of(p)?;
    let mut s = Searcher::new(&grid);
    let params = SearchParams { max_expansions };
    grad.iter_mut().for_each(|g| *g = 0.0);
    let mut obs = GradObserver::new(u, tau, grad);
    let out = s
        .search(
            p.start,
            p.goal,
            mode_of(Kind::Guided { alpha }, p.cost)?,
            &params,
            &mut obs,
        )
        .map_err(|e| e.to_string())?;
    obs.finish();
    let k = -(1.0 - alpha) / tau;
    grad.iter_mut().for_each(|g| *g *= k);
    Ok(out.expansions)
}

/// Runs `f(i)` for i in 0..n on up to `threads` scoped threads, in contiguous chunks; returns the
/// first error.
pub fn parallel<T: Send, F>(n: usize, threads: usize, outputs: &mut [T], f: F) -> Result<(), String>
where
    F: Fn(usize, &mut T) -> Result<(), String> + Sync,
{
    let threads = threads.max(1).min(n.max(1));
    if threads == 1 {
        for (i, o) in outputs.iter_mut().enumerate() {
            f(i, o)?;
        }
        return Ok(());
    }
    let chunk = n.div_ceil(threads);
    let f = &f;
    std::thread::scope(|scope| {
        let handles: Vec<_> = outputs
            .chunks_mut(chunk)
            .enumerate()
            .map(|(c, outs)| {
                scope.spawn(move || -> Result<(), String> {
                    for (j, o) in outs.iter_mut().enumerate() {
                        f(c * chunk + j, o)?;
                    }
                    Ok(())
                })
            })
            .collect();
        let mut result = Ok(());
        for h in handles {
            let r = h
                .join()
                .map_err(|_| "a search thread panicked".to_string())
                .and_then(|r| r);
            if result.is_ok() {
                result = r;
            }
        }
        result
    })
}
