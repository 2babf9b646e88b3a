//! `vitastar_search`: the project's search (`vitastar_core::search`, the one definition used at
//! run time) for Python training code, batched, with the GIL released.
//!
//! - `search(free, starts, goals, mode, cost=None, alpha=0.5, max_expansions=None, threads=1,
//!   shorten=0)` runs one search per batch element (modes `dijkstra`, `astar`, `guided`, and
//!   Neural A*'s cost model, all 8 moves costing 1: `chebyshev-astar`, `chebyshev-dijkstra`)
//!   and returns `(closed, paths, expansions, found, costs)`; with `shorten=K > 0` the paths are shortened afterwards
//!   (`vitastar_core::path::shorten`, lookahead K path cells, the run-time pass), `paths` and
//!   `costs` are the shortened ones and a sixth array holds the costs before shortening.
//! - `guided_grad(free, starts, goals, cost, upstream, alpha=0.5, tau=..., max_expansions=None,
//!   threads=1)` returns `∂L/∂cost` of Neural A*'s straight-through search given
//!   `upstream = ∂L/∂closed` (see `grad.rs` for the closed form).
//! - `excess(free, starts, goals, threads=1)` returns the excess-length field of every problem
//!   (`vitastar_core::search::field`): float32 (B, H, W), `d(s,v) + d(v,g) − d(s,g)` in cells,
//!   0 exactly on the cells of optimal paths, `inf` on blocked and unreachable cells.
//!
//! - `snap_guidance(cost)` maps model outputs as the planners do (the run-time cost grid);
//!   `alpha_for_size(width, height)` is the planners' default α (`--alpha auto`).
//!
//! Arrays: `free` uint8 (B, H, W), non-zero = free; `cost` float32 (B, H, W) in (0, 1];
//! `starts`/`goals` int64 (B, 2) as (row, col); `upstream` float64 (B, H, W). Every array must be
//! C-contiguous. Errors (bad shapes, a blocked start, guidance out of range) raise `ValueError`.

pub mod grad;

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use vitastar_core::Cell;

use grad::{Forward, Kind, Problem, parallel};

struct Batch<'a> {
    b: usize,
    h: usize,
    w: usize,
    free: &'a [u8],
    cost: Option<&'a [f32]>,
    starts: &'a [i64],
    goals: &'a [i64],
}

impl<'a> Batch<'a> {
    /// `f(i, problem)` for every problem of the batch, on up to `threads` threads with the GIL
    /// released; the first error, prefixed with the problem's index, becomes a `ValueError`.
    fn each<T, F>(&self, py: Python<'_>, threads: usize, f: F) -> PyResult<Vec<T>>
    where
        T: Clone + Default + Send,
        F: Fn(usize, &Problem<'a>) -> Result<T, String> + Sync,
    {
        let mut outs = vec![T::default(); self.b];
        py.allow_threads(|| {
            parallel(self.b, threads, &mut outs, |i, o| {
                let p = self.problem(i)?;
                *o = f(i, &p).map_err(|e| format!("problem {i}: {e}"))?;
                Ok(())
            })
        })
        .map_err(value_err)?;
        Ok(outs)
    }

    /// One (H, W) field per problem, as a (B, H, W) array.
    fn stack<'py, T: numpy::Element>(
        &self,
        py: Python<'py>,
        fields: Vec<Vec<T>>,
    ) -> PyResult<Bound<'py, numpy::PyArray3<T>>> {
        let flat: Vec<T> = fields.into_iter().flatten().collect();
        let arr = Array3::from_shape_vec((self.b, self.h, self.w), flat).map_err(value_err)?;
        Ok(arr.into_pyarray(py))
    }

    fn problem(&self, i: usize) -> Result<Problem<'a>, String> {
        let n = self.h * self.w;
        let cell = |v: &[i64], what: &str| -> Result<Cell, String> {
            let (r, c) = (v[2 * i], v[2 * i + 1]);
            if r < 0 || c < 0 || r as usize >= self.h || c as usize >= self.w {
                return Err(format!(
                    "{what} {i} = (row {r}, col {c}) is outside the {}x{} map",
                    self.w, self.h
                ));
            }
            Ok(Cell::new(c as u32, r as u32))
        };
        Ok(Problem {
            width: self.w as u32,
            height: self.h as u32,
            free: &self.free[i * n..(i + 1) * n],
            cost: self.cost.map(|c| &c[i * n..(i + 1) * n]),
            start: cell(self.starts, "start")?,
            goal: cell(self.goals, "goal")?,
        })
    }
}

fn value_err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn batch<'a>(
    free: &'a PyReadonlyArray3<'_, u8>,
    starts: &'a PyReadonlyArray2<'_, i64>,
    goals: &'a PyReadonlyArray2<'_, i64>,
    cost: Option<&'a PyReadonlyArray3<'_, f32>>,
) -> PyResult<Batch<'a>> {
    let shape = free.shape();
    let (b, h, w) = (shape[0], shape[1], shape[2]);
    if h == 0 || w == 0 {
        return Err(value_err("maps must not be empty"));
    }
    for (name, s) in [("starts", starts.shape()), ("goals", goals.shape())] {
        if s != [b, 2] {
            return Err(value_err(format!(
                "{name} must have shape ({b}, 2), got {s:?}"
            )));
        }
    }
    if let Some(c) = cost
        && c.shape() != shape
    {
        return Err(value_err(format!(
            "cost must have shape {shape:?}, got {:?}",
            c.shape()
        )));
    }
    Ok(Batch {
        b,
        h,
        w,
        free: free.as_slice().map_err(value_err)?,
        cost: match cost {
            Some(c) => Some(c.as_slice().map_err(value_err)?),
            None => None,
        },
        starts: starts.as_slice().map_err(value_err)?,
        goals: goals.as_slice().map_err(value_err)?,
    })
}

/// Runs one search per batch element. `mode`: "dijkstra", "astar", "guided" (needs `cost`), or
/// Neural A*'s cost model, every one of the 8 moves costing 1: "chebyshev-astar",
/// "chebyshev-dijkstra" (`vitastar_core::search`, `Mode::ChebyshevAStar`/`ChebyshevDijkstra`).
/// Returns `(closed, paths, expansions, found, costs)`: float32 (B,H,W) 0/1 maps of the closed
/// set and of the path, int64 (B,) expansions, bool (B,) goal reached, float64 (B,) the path's
/// cost (0 when not found): its octile length in cells, or in the Chebyshev modes its number
/// of moves. `shorten` > 0: the found paths are shortened with that
/// lookahead (in path cells) and a sixth array, float64 (B,), holds the costs before.
#[pyfunction]
#[pyo3(signature = (free, starts, goals, mode, cost=None, alpha=0.5, max_expansions=None, threads=1, shorten=0))]
#[allow(clippy::too_many_arguments)]
fn search<'py>(
    py: Python<'py>,
    free: PyReadonlyArray3<'py, u8>,
    starts: PyReadonlyArray2<'py, i64>,
    goals: PyReadonlyArray2<'py, i64>,
    mode: &str,
    cost: Option<PyReadonlyArray3<'py, f32>>,
    alpha: f64,
    max_expansions: Option<usize>,
    threads: usize,
    shorten: usize,
) -> PyResult<Bound<'py, PyTuple>> {
    let kind = match mode {
        "dijkstra" => Kind::Dijkstra,
        "astar" => Kind::AStar,
        "guided" => Kind::Guided { alpha },
        "chebyshev-astar" => Kind::ChebyshevAStar,
        "chebyshev-dijkstra" => Kind::ChebyshevDijkstra,
        other => {
            return Err(value_err(format!(
                "unknown mode {other:?}: use dijkstra, astar, guided, chebyshev-astar or chebyshev-dijkstra"
            )));
        }
    };
    if matches!(kind, Kind::Guided { .. }) && cost.is_none() {
        return Err(value_err("mode \"guided\" needs a cost array"));
    }
    let bt = batch(&free, &starts, &goals, cost.as_ref())?;
    let (b, h, w) = (bt.b, bt.h, bt.w);
    let outs: Vec<Forward> = bt.each(py, threads, |_, p| {
        grad::forward(p, kind, max_expansions, shorten)
    })?;
    let n = h * w;
    let mut closed = vec![0f32; b * n];
    let mut paths = vec![0f32; b * n];
    for (i, o) in outs.iter().enumerate() {
        for &c in &o.closed {
            closed[i * n + c as usize] = 1.0;
        }
        for &c in &o.path {
            paths[i * n + c as usize] = 1.0;
        }
    }
    let exps: Array1<i64> = outs.iter().map(|o| o.expansions as i64).collect();
    let found: Array1<bool> = outs.iter().map(|o| o.found).collect();
    let costs: Array1<f64> = outs.iter().map(|o| o.path_cost).collect();
    let closed = Array3::from_shape_vec((b, h, w), closed).map_err(value_err)?;
    let paths = Array3::from_shape_vec((b, h, w), paths).map_err(value_err)?;
    let mut items = vec![
        closed.into_pyarray(py).into_any(),
        paths.into_pyarray(py).into_any(),
        exps.into_pyarray(py).into_any(),
        found.into_pyarray(py).into_any(),
        costs.into_pyarray(py).into_any(),
    ];
    if shorten > 0 {
        let raw: Array1<f64> = outs.iter().map(|o| o.raw_cost).collect();
        items.push(raw.into_pyarray(py).into_any());
    }
    PyTuple::new(py, items)
}

/// `∂L/∂cost` (float64, (B,H,W)) of the straight-through guided search given
/// `upstream = ∂L/∂closed`, with softmax temperature `tau` and the same `alpha` and
/// `max_expansions` as the forward search.
#[pyfunction]
#[pyo3(signature = (free, starts, goals, cost, upstream, alpha=0.5, tau=1.0, max_expansions=None, threads=1))]
#[allow(clippy::too_many_arguments)]
fn guided_grad<'py>(
    py: Python<'py>,
    free: PyReadonlyArray3<'py, u8>,
    starts: PyReadonlyArray2<'py, i64>,
    goals: PyReadonlyArray2<'py, i64>,
    cost: PyReadonlyArray3<'py, f32>,
    upstream: PyReadonlyArray3<'py, f64>,
    alpha: f64,
    tau: f64,
    max_expansions: Option<usize>,
    threads: usize,
) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
    if !(tau.is_finite() && tau > 0.0) {
        return Err(value_err(format!("tau must be positive, got {tau}")));
    }
    let bt = batch(&free, &starts, &goals, Some(&cost))?;
    if upstream.shape() != free.shape() {
        return Err(value_err(format!(
            "upstream must have shape {:?}, got {:?}",
            free.shape(),
            upstream.shape()
        )));
    }
    let up = upstream.as_slice().map_err(value_err)?;
    let n = bt.h * bt.w;
    let grads = bt.each(py, threads, |i, p| {
        let mut g = vec![0.0; n];
        grad::straight_through_grad(
            p,
            alpha,
            tau,
            max_expansions,
            &up[i * n..(i + 1) * n],
            &mut g,
        )?;
        Ok(g)
    })?;
    bt.stack(py, grads)
}

/// The excess-length field of every problem (`Searcher::excess_field`): float32 (B, H, W) in
/// cells, 0 on the cells of optimal paths, `inf` on blocked cells and cells the start cannot
/// reach. A goal the start cannot reach is an error.
#[pyfunction]
#[pyo3(signature = (free, starts, goals, threads=1))]
fn excess<'py>(
    py: Python<'py>,
    free: PyReadonlyArray3<'py, u8>,
    starts: PyReadonlyArray2<'py, i64>,
    goals: PyReadonlyArray2<'py, i64>,
    threads: usize,
) -> PyResult<Bound<'py, numpy::PyArray3<f32>>> {
    let bt = batch(&free, &starts, &goals, None)?;
    let fields = bt.each(py, threads, |_, p| {
        let grid = grad::grid_of(p)?;
        vitastar_core::Searcher::new(&grid)
            .excess_field(p.start, p.goal)
            .map_err(|e| e.to_string())
    })?;
    bt.stack(py, fields)
}

/// The guidance-model input (float32, (C, H', W')) of `vitastar_core::features::build_input`
/// for a map `free` (uint8 (H, W), non-zero = free), `start`/`goal` as (row, col), feature spec
/// name `spec` and size multiple `multiple`. Used to test the Python mirror against the Rust
/// definition.
#[pyfunction]
fn features<'py>(
    py: Python<'py>,
    free: PyReadonlyArray2<'py, u8>,
    start: (u32, u32),
    goal: (u32, u32),
    spec: &str,
    multiple: u32,
) -> PyResult<Bound<'py, numpy::PyArray3<f32>>> {
    use vitastar_core::features::{FeatureSpec, build_input};
    let shape = free.shape();
    let grid = vitastar_core::Grid::from_free(
        shape[1] as u32,
        shape[0] as u32,
        free.as_slice().map_err(value_err)?.to_vec(),
    )
    .map_err(value_err)?;
    let spec = FeatureSpec::from_name(spec).map_err(value_err)?;
    let x = build_input(
        spec,
        &grid,
        Cell::new(start.1, start.0),
        Cell::new(goal.1, goal.0),
        multiple,
    )
    .map_err(value_err)?;
    let arr = Array3::from_shape_vec((x.channels, x.height as usize, x.width as usize), x.data)
        .map_err(value_err)?;
    Ok(arr.into_pyarray(py))
}

/// `vitastar_core::Grid::coarsen`: the map `free` (uint8 (H, W), non-zero = free) `factor` times
/// coarser per side (uint8 (⌈H/factor⌉, ⌈W/factor⌉), 1 where the whole block is free). Used to
/// test the Python mirror (`features.coarsen`) against the Rust definition.
#[pyfunction]
fn coarsen<'py>(
    py: Python<'py>,
    free: PyReadonlyArray2<'py, u8>,
    factor: u32,
) -> PyResult<Bound<'py, numpy::PyArray2<u8>>> {
    let shape = free.shape();
    let grid = vitastar_core::Grid::from_free(
        shape[1] as u32,
        shape[0] as u32,
        free.as_slice().map_err(value_err)?.to_vec(),
    )
    .map_err(value_err)?
    .coarsen(factor);
    let arr = Array2::from_shape_vec(
        (grid.height as usize, grid.width as usize),
        grid.free_cells().to_vec(),
    )
    .map_err(value_err)?;
    Ok(arr.into_pyarray(py))
}

/// Model outputs as the planners read them (`vitastar_core::cost::snap`, what
/// `vitastar_guidance` applies to every output): each value snapped to the run-time cost grid,
/// multiples of 1/65535 in [1/65535, 1]. `cost`: float32 (B, H, W), C-contiguous; a value that
/// is not finite raises `ValueError` (the planners refuse such an output too).
#[pyfunction]
fn snap_guidance<'py>(
    py: Python<'py>,
    cost: PyReadonlyArray3<'py, f32>,
) -> PyResult<Bound<'py, numpy::PyArray3<f32>>> {
    let shape = cost.shape();
    let (b, h, w) = (shape[0], shape[1], shape[2]);
    let values = cost
        .as_slice()
        .map_err(|_| value_err("cost must be C-contiguous"))?;
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(value_err(format!(
            "guidance value {} at (batch {}, row {}, col {}) is not finite",
            values[i],
            i / (h * w),
            i / w % h,
            i % w
        )));
    }
    let out: Vec<f32> = values
        .iter()
        .map(|&v| vitastar_core::cost::snap(v))
        .collect();
    Ok(Array3::from_shape_vec((b, h, w), out)
        .map_err(value_err)?
        .into_pyarray(py))
}

/// The planners' default α for a `width` x `height` map, cells (`--alpha auto`:
/// `vitastar_core::search::alpha::alpha_for_size`).
#[pyfunction]
fn alpha_for_size(width: u32, height: u32) -> f64 {
    vitastar_core::search::alpha::alpha_for_size(width, height)
}

#[pymodule]
fn vitastar_search(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(search, m)?)?;
    m.add_function(wrap_pyfunction!(alpha_for_size, m)?)?;
    m.add_function(wrap_pyfunction!(snap_guidance, m)?)?;
    m.add_function(wrap_pyfunction!(guided_grad, m)?)?;
    m.add_function(wrap_pyfunction!(features, m)?)?;
    m.add_function(wrap_pyfunction!(coarsen, m)?)?;
    m.add_function(wrap_pyfunction!(excess, m)?)?;
    m.add(
        "__doc__",
        "ViT-A* training extension: the project's search and its straight-through gradient.",
    )?;
    Ok(())
}
