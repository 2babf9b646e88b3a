//! The input tensor of the guidance models: the one definition of its layout.
//!
//! A guidance model takes a `1 × C × H' × W'` float32 tensor built from a [`Grid`], a start and a
//! goal, and returns a `1 × 1 × H' × W'` guidance map in (0, 1]. `H'` and `W'` are the map's
//! height and width rounded **up** to the model's size multiple (its manifest's
//! `size_multiple`): the map occupies rows `0..H` and columns `0..W` (top-left), and the padding is
//! added at the bottom and on the right. The caller crops the output back to `H × W`
//! ([`crop`]). The Python training code (`training/vitastar_train/features.py`) computes exactly the
//! same values; a test compares the two element by element.
//!
//! Conventions: channel-major (`data[(c * H' + row) * W' + col]`), cells in image order (row 0 at
//! the top), `oct(a, b)` the octile distance in cells (`(max(dx, dy) − min(dx, dy)) + √2·min(dx, dy)`, as in
//! the search),
//! `euclid(a, b)` the Euclidean one, all computed in `f64` and rounded to `f32` at the end.
//!
//! # Spec `nastar-v1` (2 channels; Neural A*'s `m+` input, used by the CNN baseline)
//! | channel | value on the map | padding |
//! |---|---|---|
//! | 0 | 1 free, 0 blocked | 0 |
//! | 1 | 1 on the start and on the goal, else 0 | 0 |
//!
//! # Spec `vitastar-v1` (7 channels; the ViT)
//! With `s` the start, `g` the goal, `v` the cell and `D = oct(s, g) + 1`:
//! | channel | value | padding |
//! |---|---|---|
//! | 0 | 1 free, 0 blocked | 0 |
//! | 1 | 1 on the start, else 0 | 0 |
//! | 2 | 1 on the goal, else 0 | 0 |
//! | 3 | ellipse: `max(0, 1 − (oct(v, s) + oct(v, g) − oct(s, g)) / D)` | same formula |
//! | 4 | `(g.col − v.col) / max(euclid(v, g), 1)` (unit direction to the goal, x) | same formula |
//! | 5 | `(g.row − v.row) / max(euclid(v, g), 1)` (unit direction to the goal, y) | same formula |
//! | 6 | `min(oct(v, g) / D, 2) / 2` (relative distance to the goal) | same formula |
//!
//! The geometric channels 3–6 are scale-free (ratios of distances), so a model trained on small
//! maps sees the same value ranges on large ones; in the padding they continue the same formula.
//!
//! # Spec `vitastar-v2` (9 channels; the ViT)
//! Channels 0–6 exactly as `vitastar-v1`, then two channels from the coarse geodesic distances of
//! [`coarse`] (blocks of `B = 4` cells): with `b` the block of the cell `v`, `Ds`, `Dg` the
//! coarse lengths from the start's and the goal's blocks, `L = Ds(goal's block)` and
//! `N = L + B` (`oct(s, g) + B` when `L` does not exist: start and goal disconnected):
//! | channel | value on the map | padding |
//! |---|---|---|
//! | 7 | coarse corridor: `max(0, 1 − (Ds(b) + Dg(b) − L) / N)`; 0 when any of the three does not exist | 0 |
//! | 8 | coarse relative distance to the goal: `min(Dg(b) / N, 2) / 2`; 1 when `Dg(b)` does not exist | 1 |
//!
//! Both are constant over each block and scale-free like channels 3–6. They cost two Dijkstras
//! over `⌈H/4⌉·⌈W/4⌉` blocks (part of the inference time the planners report).

pub mod coarse;

use thiserror::Error;

use crate::geometry::octile_len;
use crate::grid::Grid;
use crate::map::Cell;

/// A feature layout (named by its manifest's `features` field).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FeatureSpec {
    /// `nastar-v1`: map and start+goal (2 channels).
    NeuralAStar,
    /// `vitastar-v1`: map, start, goal, ellipse, direction to goal, relative goal distance
    /// (7 channels).
    VitAStar,
    /// `vitastar-v2`: `vitastar-v1` and the coarse geodesic corridor and goal distance
    /// (9 channels).
    VitAStarCoarse,
}

/// Errors building an input tensor.
#[derive(Debug, Error, PartialEq)]
pub enum FeatureError {
    #[error("unknown feature spec {0:?} (known: nastar-v1, vitastar-v1, vitastar-v2)")]
    UnknownSpec(String),
    #[error("the size multiple must be at least 1, got {0}")]
    BadMultiple(u32),
    #[error("{which} cell {cell} is outside the {width}x{height} map")]
    OutsideMap {
        which: &'static str,
        cell: Cell,
        width: u32,
        height: u32,
    },
    #[error("output has {actual} values, expected {expected} ({padded_width}x{padded_height})")]
    OutputSize {
        expected: usize,
        actual: usize,
        padded_width: u32,
        padded_height: u32,
    },
}

impl FeatureSpec {
    /// All specs, for listings and tests.
    pub const ALL: [FeatureSpec; 3] = [
        FeatureSpec::NeuralAStar,
        FeatureSpec::VitAStar,
        FeatureSpec::VitAStarCoarse,
    ];

    /// The name used in model manifests.
    pub fn name(self) -> &'static str {
        match self {
            FeatureSpec::NeuralAStar => "nastar-v1",
            FeatureSpec::VitAStar => "vitastar-v1",
            FeatureSpec::VitAStarCoarse => "vitastar-v2",
        }
    }

    /// The spec of a manifest name.
    pub fn from_name(name: &str) -> Result<Self, FeatureError> {
        Self::ALL
            .into_iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| FeatureError::UnknownSpec(name.to_string()))
    }

    /// Number of channels C.
    pub fn channels(self) -> usize {
        match self {
            FeatureSpec::NeuralAStar => 2,
            FeatureSpec::VitAStar => 7,
            FeatureSpec::VitAStarCoarse => 9,
        }
    }
}

/// From this many cells a plane (a 256² padded map), the geometric channels are filled on two
/// threads.
const PARALLEL_CELLS: usize = 256 * 256;

/// `n` rounded up to a multiple of `m` (m ≥ 1).
pub fn round_up(n: u32, m: u32) -> u32 {
    n.div_ceil(m) * m
}

/// A built input tensor, `1 × channels × height × width` (padded sizes), channel-major.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelInput {
    pub channels: usize,
    /// Padded height H'.
    pub height: u32,
    /// Padded width W'.
    pub width: u32,
    /// The map's own height H (rows `0..H` of the tensor).
    pub map_height: u32,
    /// The map's own width W.
    pub map_width: u32,
    pub data: Vec<f32>,
}

impl ModelInput {
    /// The tensor shape `[1, C, H', W']`.
    pub fn shape(&self) -> [usize; 4] {
        [1, self.channels, self.height as usize, self.width as usize]
    }
}

/// Builds the input of a model with feature layout `spec` and size multiple `multiple` for a
/// search from `start` to `goal` on `grid`. Start and goal must be on the map (they may be
/// blocked: the search reports that, not the features).
pub fn build_input(
    spec: FeatureSpec,
    grid: &Grid,
    start: Cell,
    goal: Cell,
    multiple: u32,
) -> Result<ModelInput, FeatureError> {
    if multiple == 0 {
        return Err(FeatureError::BadMultiple(multiple));
    }
    let (w, h) = (grid.width, grid.height);
    for (which, cell) in [("start", start), ("goal", goal)] {
        if cell.col >= w || cell.row >= h {
            return Err(FeatureError::OutsideMap {
                which,
                cell,
                width: w,
                height: h,
            });
        }
    }
    let (pw, ph) = (
        round_up(w, multiple) as usize,
        round_up(h, multiple) as usize,
    );
    let plane = pw * ph;
    let c = spec.channels();
    let mut data = vec![0f32; c * plane];
    let free = grid.free_cells();
    for r in 0..h as usize {
        for col in 0..w as usize {
            data[r * pw + col] = free[r * w as usize + col] as f32;
        }
    }
    let (si, gi) = (
        start.row as usize * pw + start.col as usize,
        goal.row as usize * pw + goal.col as usize,
    );
    match spec {
        FeatureSpec::NeuralAStar => {
            data[plane + si] = 1.0;
            data[plane + gi] = 1.0;
        }
        FeatureSpec::VitAStar | FeatureSpec::VitAStarCoarse => {
            data[plane + si] = 1.0;
            data[2 * plane + gi] = 1.0;
            let (sc, sr) = (start.col as f64, start.row as f64);
            let (gc, gr) = (goal.col as f64, goal.row as f64);
            let dsg = octile_len((sc - gc).abs(), (sr - gr).abs());
            let d = dsg + 1.0;
            // Per-column terms once; the per-cell expressions are exactly those of the docs (and
            // of the Python mirror), laid out as row slices so that the loop vectorises.
            let cols: Vec<f64> = (0..pw).map(|c| c as f64).collect();
            let (ellipse, rest) = data[3 * plane..7 * plane].split_at_mut(plane);
            let (dir_x, rest) = rest.split_at_mut(plane);
            let (dir_y, rel) = rest.split_at_mut(plane);
            // Rows `r0..` of the four planes (each slice starts at row r0).
            let fill = |r0: usize, e: &mut [f32], x: &mut [f32], y: &mut [f32], q: &mut [f32]| {
                for (k, (((e, x), y), q)) in e
                    .chunks_exact_mut(pw)
                    .zip(x.chunks_exact_mut(pw))
                    .zip(y.chunks_exact_mut(pw))
                    .zip(q.chunks_exact_mut(pw))
                    .enumerate()
                {
                    let vr = (r0 + k) as f64;
                    let (dys, dyg, ey) = ((vr - sr).abs(), (vr - gr).abs(), gr - vr);
                    for ((((&vc, e), x), y), q) in
                        cols.iter().zip(e).zip(x).zip(y).zip(q.iter_mut())
                    {
                        let dvs = octile_len((vc - sc).abs(), dys);
                        let dvg = octile_len((vc - gc).abs(), dyg);
                        *e = (1.0 - (dvs + dvg - dsg) / d).max(0.0) as f32;
                        let ex = gc - vc;
                        let norm = (ex * ex + ey * ey).sqrt().max(1.0);
                        *x = (ex / norm) as f32;
                        *y = (ey / norm) as f32;
                        *q = ((dvg / d).min(2.0) / 2.0) as f32;
                    }
                }
            };
            if plane >= PARALLEL_CELLS {
                // Two halves of the rows on two threads: every value is computed by the same
                // expression either way.
                let half = ph / 2 * pw;
                let (e0, e1) = ellipse.split_at_mut(half);
                let (x0, x1) = dir_x.split_at_mut(half);
                let (y0, y1) = dir_y.split_at_mut(half);
                let (q0, q1) = rel.split_at_mut(half);
                std::thread::scope(|scope| {
                    scope.spawn(|| fill(ph / 2, e1, x1, y1, q1));
                    fill(0, e0, x0, y0, q0);
                });
            } else {
                fill(0, ellipse, dir_x, dir_y, rel);
            }
            if spec == FeatureSpec::VitAStarCoarse {
                coarse_channels(&mut data[7 * plane..], (pw, ph), grid, start, goal, dsg);
            }
        }
    }
    Ok(ModelInput {
        channels: c,
        height: ph as u32,
        width: pw as u32,
        map_height: h,
        map_width: w,
        data,
    })
}

/// Channels 7 and 8 of `vitastar-v2` into `out` (two planes of `pw × ph`); `dsg` = oct(s, g).
fn coarse_channels(
    out: &mut [f32],
    (pw, ph): (usize, usize),
    grid: &Grid,
    start: Cell,
    goal: Cell,
    dsg: f64,
) {
    let b = coarse::BLOCK;
    let f = coarse::coarse_fields(grid, start, goal, b);
    let l = f.start_to_goal();
    let n = l.unwrap_or(dsg) + b as f64;
    let nb = f.from_start.len();
    let mut corridor = vec![0f32; nb];
    let mut rel = vec![1f32; nb];
    for k in 0..nb {
        if let (Some(ds), Some(dg), Some(l)) = (f.from_start[k], f.from_goal[k], l) {
            corridor[k] = (1.0 - (ds + dg - l) / n).max(0.0) as f32;
        }
        if let Some(dg) = f.from_goal[k] {
            rel[k] = ((dg / n).min(2.0) / 2.0) as f32;
        }
    }
    let plane = pw * ph;
    let (w, h) = (grid.width as usize, grid.height as usize);
    let (b, bw) = (b as usize, f.blocks_wide as usize);
    let (out_corridor, out_rel) = out[..2 * plane].split_at_mut(plane);
    // One row of each channel per row of blocks, copied to the rows of that block row.
    let (mut row_c, mut row_q) = (vec![0f32; pw], vec![1f32; pw]);
    for (r0, (oc, or)) in out_corridor
        .chunks_mut(b * pw)
        .zip(out_rel.chunks_mut(b * pw))
        .enumerate()
        .map(|(k, rows)| (k * b, rows))
    {
        if r0 < h {
            let k0 = (r0 / b) * bw;
            for (j, (c, q)) in row_c[..w]
                .chunks_mut(b)
                .zip(row_q[..w].chunks_mut(b))
                .enumerate()
            {
                c.fill(corridor[k0 + j]);
                q.fill(rel[k0 + j]);
            }
        }
        for (r, (dc, dq)) in oc
            .chunks_exact_mut(pw)
            .zip(or.chunks_exact_mut(pw))
            .enumerate()
        {
            if r0 + r < h {
                dc.copy_from_slice(&row_c);
                dq.copy_from_slice(&row_q);
            } else {
                dc.fill(0.0);
                dq.fill(1.0);
            }
        }
    }
}

/// Crops a model output of the padded size (`padded_width × padded_height`, one channel) back to
/// the map's `width × height`, row-major.
pub fn crop(
    output: &[f32],
    padded_width: u32,
    padded_height: u32,
    width: u32,
    height: u32,
) -> Result<Vec<f32>, FeatureError> {
    let expected = padded_width as usize * padded_height as usize;
    if output.len() != expected || width > padded_width || height > padded_height {
        return Err(FeatureError::OutputSize {
            expected,
            actual: output.len(),
            padded_width,
            padded_height,
        });
    }
    let mut out = Vec::with_capacity(width as usize * height as usize);
    for r in 0..height as usize {
        let row = r * padded_width as usize;
        out.extend_from_slice(&output[row..row + width as usize]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        // 5 wide, 3 high; (1, 1) blocked.
        Grid::from_fn(5, 3, |c| c != Cell::new(1, 1)).unwrap()
    }

    #[test]
    fn names_round_trip_and_unknown_is_an_error() {
        for s in FeatureSpec::ALL {
            assert_eq!(FeatureSpec::from_name(s.name()).unwrap(), s);
        }
        assert_eq!(
            FeatureSpec::from_name("rgb"),
            Err(FeatureError::UnknownSpec("rgb".into()))
        );
    }

    #[test]
    fn nastar_layout_and_padding() {
        let g = grid();
        let x = build_input(
            FeatureSpec::NeuralAStar,
            &g,
            Cell::new(0, 0),
            Cell::new(4, 2),
            4,
        )
        .unwrap();
        assert_eq!(x.shape(), [1, 2, 4, 8]);
        // Map channel: free cells 1, the blocked one 0, padding 0.
        assert_eq!(&x.data[0..8], &[1., 1., 1., 1., 1., 0., 0., 0.]);
        assert_eq!(&x.data[8..16], &[1., 0., 1., 1., 1., 0., 0., 0.]);
        assert!(
            x.data[24..32].iter().all(|&v| v == 0.0),
            "padding row is blocked"
        );
        let sg = &x.data[32..];
        assert_eq!(sg[0], 1.0);
        assert_eq!(sg[2 * 8 + 4], 1.0);
        assert_eq!(sg.iter().sum::<f32>(), 2.0);
    }

    #[test]
    fn vitastar_geometric_channels() {
        let g = grid();
        let (s, goal) = (Cell::new(0, 0), Cell::new(4, 2));
        let x = build_input(FeatureSpec::VitAStar, &g, s, goal, 1).unwrap();
        assert_eq!(x.shape(), [1, 7, 3, 5]);
        let plane = 15;
        let at = |c: usize, col: usize, row: usize| x.data[c * plane + row * 5 + col];
        assert_eq!(at(1, 0, 0), 1.0);
        assert_eq!(at(2, 4, 2), 1.0);
        // On the segment from start to goal the ellipse is 1, at the goal the direction is 0.
        assert_eq!(at(3, 0, 0), 1.0);
        assert_eq!(at(3, 4, 2), 1.0);
        assert_eq!((at(4, 4, 2), at(5, 4, 2)), (0.0, 0.0));
        // At the start the direction points right and down, unit length.
        let (ex, ey) = (at(4, 0, 0) as f64, at(5, 0, 0) as f64);
        assert!((ex * ex + ey * ey - 1.0).abs() < 1e-6 && ex > ey && ey > 0.0);
        // Relative distance: 0 at the goal, oct(s,g)/(oct(s,g)+1)/2 at the start.
        let dsg = (4.0 - 2.0) + std::f64::consts::SQRT_2 * 2.0;
        assert_eq!(at(6, 4, 2), 0.0);
        assert_eq!(at(6, 0, 0), ((dsg / (dsg + 1.0)) / 2.0) as f32);
    }

    #[test]
    fn vitastar_v2_coarse_channels() {
        // 12 × 8 with blocks of 4 (3 × 2 blocks); columns 3 and 4 walled except in row 6, so
        // the coarse path from the top-left block to the top-right one goes down and through
        // the gap: L = 4 + 4 + 4·√2.
        let g = Grid::from_fn(12, 8, |c| (c.col != 3 && c.col != 4) || c.row == 6).unwrap();
        let (s, goal) = (Cell::new(0, 0), Cell::new(11, 0));
        let x = build_input(FeatureSpec::VitAStarCoarse, &g, s, goal, 16).unwrap();
        assert_eq!(x.shape(), [1, 9, 16, 16]);
        let v1 = build_input(FeatureSpec::VitAStar, &g, s, goal, 16).unwrap();
        assert_eq!(
            &x.data[..7 * 256],
            &v1.data[..],
            "channels 0-6 are vitastar-v1"
        );
        let at = |c: usize, col: usize, row: usize| x.data[c * 256 + row * 16 + col];
        let l = 8.0 + 4.0 * std::f64::consts::SQRT_2;
        let n = l + 4.0;
        // On the coarse path (start block, the two lower-left blocks, goal block) the corridor
        // is 1; the block above the gap, (0, 1), is off the path by Ds 12 + Dg 4 − L.
        for (col, row) in [(0, 0), (1, 5), (6, 6), (11, 3)] {
            assert_eq!(at(7, col, row), 1.0, "cell ({col}, {row})");
        }
        let off = (12.0 + 4.0 - l) / n;
        assert_eq!(at(7, 5, 1), (1.0 - off) as f32);
        // Constant over a block; the goal distance is 0 in the goal's block, Ds/N/2 at the start.
        assert_eq!(at(7, 4, 0), at(7, 7, 3));
        assert_eq!(at(8, 8, 0), 0.0);
        assert_eq!(at(8, 0, 0), ((l / n) / 2.0) as f32);
        // Padding: corridor 0, goal distance 1.
        assert_eq!((at(7, 12, 0), at(8, 12, 0)), (0.0, 1.0));
        assert_eq!((at(7, 0, 8), at(8, 0, 8)), (0.0, 1.0));
        // Disconnected: no corridor anywhere, unreachable blocks at goal distance 1.
        let wall = Grid::from_fn(12, 8, |c| c.col != 3 && c.col != 4).unwrap();
        let x = build_input(FeatureSpec::VitAStarCoarse, &wall, s, goal, 1).unwrap();
        let plane = 96;
        assert!(x.data[7 * plane..8 * plane].iter().all(|&v| v == 0.0));
        assert_eq!(
            x.data[8 * plane],
            1.0,
            "the start's block cannot reach the goal"
        );
        assert_eq!(x.data[8 * plane + 11], 0.0);
    }

    #[test]
    fn vitastar_v2_on_a_large_map_matches_its_coarse_fields() {
        // 300 × 270 (75 × 68 blocks, past the size at which the two coarse searches run on two
        // threads); a wall of one block column with a gap, and a blocked block.
        let g = Grid::from_fn(300, 270, |c| {
            let wall = (128..132).contains(&c.col) && !(200..204).contains(&c.row);
            let blocked = (40..44).contains(&c.col) && (40..44).contains(&c.row);
            !wall && !blocked
        })
        .unwrap();
        let (s, goal) = (Cell::new(3, 5), Cell::new(290, 11));
        let x = build_input(FeatureSpec::VitAStarCoarse, &g, s, goal, 64).unwrap();
        let v1 = build_input(FeatureSpec::VitAStar, &g, s, goal, 64).unwrap();
        let plane = 320 * 320;
        assert_eq!(&x.data[..7 * plane], &v1.data[..]);
        let f = coarse::coarse_fields(&g, s, goal, coarse::BLOCK);
        let l = f.start_to_goal().expect("connected through the gap");
        let n = l + 4.0;
        for row in 0..270u32 {
            for col in 0..300u32 {
                let k = f.block_of(Cell::new(col, row));
                let i = row as usize * 320 + col as usize;
                let corridor = match (f.from_start[k], f.from_goal[k]) {
                    (Some(ds), Some(dg)) => (1.0 - (ds + dg - l) / n).max(0.0) as f32,
                    _ => 0.0,
                };
                let rel = f.from_goal[k].map_or(1.0, |dg| ((dg / n).min(2.0) / 2.0) as f32);
                assert_eq!(x.data[7 * plane + i], corridor, "({col}, {row})");
                assert_eq!(x.data[8 * plane + i], rel, "({col}, {row})");
            }
        }
        // The blocked block is unreachable: no corridor, goal distance 1.
        let i = 41 * 320 + 41;
        assert_eq!((x.data[7 * plane + i], x.data[8 * plane + i]), (0.0, 1.0));
        assert_eq!(
            x.data[7 * plane + 5 * 320 + 3],
            1.0,
            "the start's block is on the path"
        );
    }

    #[test]
    fn errors() {
        let g = grid();
        assert_eq!(
            build_input(
                FeatureSpec::VitAStar,
                &g,
                Cell::new(0, 0),
                Cell::new(0, 0),
                0
            ),
            Err(FeatureError::BadMultiple(0))
        );
        assert!(matches!(
            build_input(
                FeatureSpec::VitAStar,
                &g,
                Cell::new(5, 0),
                Cell::new(0, 0),
                1
            ),
            Err(FeatureError::OutsideMap { which: "start", .. })
        ));
        assert!(crop(&[0.0; 10], 4, 4, 2, 2).is_err());
        assert_eq!(
            crop(&[0., 1., 2., 3., 4., 5.], 3, 2, 2, 2).unwrap(),
            vec![0., 1., 3., 4.]
        );
    }
}
