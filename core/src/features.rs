//! The input tensor of the guidance models: the one definition of its layout.
//!
//! A guidance model takes a `1 × C × H' × W'` float32 tensor built from a [`Grid`], a start and a
//! goal, and returns a `1 × 1 × H' × W'` guidance map in (0, 1]. `H'` and `W'` are the map's
//! height and width rounded **up** to the model's size multiple (its manifest's
//! `size_multiple`): the map occupies rows `0..H` and columns `0..W` (top-left), and the padding is
//! added at the bottom and on the right. The caller crops the output back to `H × W`
//! ([`crop`]). The Python training code (`models/vitastar_train/features.py`) computes exactly the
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

use thiserror::Error;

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
}

/// Errors building an input tensor.
#[derive(Debug, Error, PartialEq)]
pub enum FeatureError {
    #[error("unknown feature spec {0:?} (known: nastar-v1, vitastar-v1)")]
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
    pub const ALL: [FeatureSpec; 2] = [FeatureSpec::NeuralAStar, FeatureSpec::VitAStar];

    /// The name used in model manifests.
    pub fn name(self) -> &'static str {
        match self {
            FeatureSpec::NeuralAStar => "nastar-v1",
            FeatureSpec::VitAStar => "vitastar-v1",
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
        }
    }
}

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

#[inline]
fn octile(dx: f64, dy: f64) -> f64 {
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    (hi - lo) + std::f64::consts::SQRT_2 * lo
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
        FeatureSpec::VitAStar => {
            data[plane + si] = 1.0;
            data[2 * plane + gi] = 1.0;
            let (sc, sr) = (start.col as f64, start.row as f64);
            let (gc, gr) = (goal.col as f64, goal.row as f64);
            let dsg = octile((sc - gc).abs(), (sr - gr).abs());
            let d = dsg + 1.0;
            for r in 0..ph {
                let vr = r as f64;
                for col in 0..pw {
                    let vc = col as f64;
                    let dvs = octile((vc - sc).abs(), (vr - sr).abs());
                    let dvg = octile((vc - gc).abs(), (vr - gr).abs());
                    let ellipse = (1.0 - (dvs + dvg - dsg) / d).max(0.0);
                    let (ex, ey) = (gc - vc, gr - vr);
                    let norm = (ex * ex + ey * ey).sqrt().max(1.0);
                    let rel = (dvg / d).min(2.0) / 2.0;
                    let i = r * pw + col;
                    data[3 * plane + i] = ellipse as f32;
                    data[4 * plane + i] = (ex / norm) as f32;
                    data[5 * plane + i] = (ey / norm) as f32;
                    data[6 * plane + i] = rel as f32;
                }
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
