//! Costmaps as ROS `costmap_2d` defines them: one byte of cost per cell, the inflation of lethal
//! cells by the robot's radii, and the two forms costmaps travel in (a `map_server` image in
//! `raw` mode, a `nav_msgs/OccupancyGrid` published by `costmap_2d`).
//!
//! # Cost values (`costmap_2d/cost_values.h`)
//! | cost | name | meaning |
//! |---|---|---|
//! | 0 | [`FREE_SPACE`] | traversable, no penalty |
//! | 1..=252 | up to [`MAX_TRAVERSABLE`] | traversable, the higher the closer to an obstacle |
//! | 253 | [`INSCRIBED_INFLATED_OBSTACLE`] | the robot's centre here puts the robot in collision |
//! | 254 | [`LETHAL_OBSTACLE`] | an obstacle |
//! | 255 | [`NO_INFORMATION`] | unknown |
//!
//! A [`Costmap`] is stored in image order like every grid of the core (row 0 = top row, see
//! [`crate::map`]), with the [`MapInfo`] of the occupancy maps.
//!
//! # Inflation (`costmap_2d` inflation layer, `InflationLayer::computeCost`)
//! Let `d` be the Euclidean distance in metres between a cell's centre and the centre of the
//! nearest lethal cell (`d = resolution · √(Δcol² + Δrow²)`, computed exactly by
//! [`DistanceField`]), `r_i` the inscribed radius (m), `r` the inflation radius (m) and `k` the
//! cost scaling factor (1/m). The inflation cost of the cell is
//! - `d = 0` (the cell is lethal): 254;
//! - `0 < d ≤ r_i`: 253;
//! - `r_i < d ≤ r`: `⌊252 · exp(−k · (d − r_i))⌋` (in 0..=251);
//! - `d > r`, or no lethal cell on the map: 0.
//!
//! "`d ≤ radius`" is decided in cell units as `Δcol² + Δrow² ≤ (radius / resolution)² + 10⁻⁹`,
//! the comparison of [`crate::grid::Grid::inflate`], so that a radius of a whole number of cells
//! takes in the cells at exactly that distance despite rounding (`0.15 / 0.05` is
//! `2.9999999999999996` in floating point) and so that the cells of cost ≥ 253 are exactly the
//! cells the planner's grid blocks when inflated by the inscribed radius.
//!
//! The inflation cost `c` is merged into the cell's own cost `o` as the inflation layer does
//! (with `inflate_unknown` false): an unknown cell (`o = 255`) takes `c` only when `c ≥ 253`
//! and stays 255 otherwise; any other cell takes `max(o, c)`.
//!
//! Two differences from `costmap_2d`, both deliberate: `costmap_2d` propagates distances by a
//! wavefront that keeps, for each cell, the obstacle it was reached from (not always the nearest
//! one) and stops at `⌈r / resolution⌉` cells; here `d` is the exact nearest distance and the
//! cut-off is `r` itself.
//!
//! # `nav_msgs/OccupancyGrid` (`costmap_2d_publisher.cpp`, `cost_translation_table_`)
//! `costmap_2d` publishes a costmap as an occupancy grid (bottom row first) translating
//! 0 → 0, 1..=252 → `1 + ⌊97 · (cost − 1) / 251⌋` (1..=98), 253 → 99, 254 → 100, 255 → −1.
//! The middle of that table is not one to one (each value 1..=98 has two or three costs), so
//! [`occupancy_to_cost`] returns the **smallest** cost of each value's preimage:
//! `1 + ⌈251 · (value − 1) / 97⌉` for 1..=98, and 0, 253, 254, 255 for 0, 99, 100, −1. Hence
//! OccupancyGrid → cost → OccupancyGrid is the identity, and cost → OccupancyGrid → cost
//! rounds a cost down to the smallest cost of its group.
//!
//! # Images in `raw` mode (`map_server` `image_loader.cpp`)
//! In `raw` mode `map_server` stores the pixel value itself (the mean of the colour channels,
//! truncated; `255 −` it when `negate` is 1, as `map_server` applies `negate` before its mode
//! switch) with no thresholds, so a costmap saved as a grey image reads back as its costs
//! ([`Costmap::load_raw_map_yaml`], which reuses [`crate::mapio`]).

use serde::{Deserialize, Serialize};

use crate::error::MapError;
use crate::grid::{Grid, GridOptions};
use crate::map::{Cell, MapInfo, OccupancyMap, UNKNOWN};
use crate::mapio::{self, MapMode};

/// Free space: traversable at no extra cost.
pub const FREE_SPACE: u8 = 0;
/// The highest cost of a traversable cell.
pub const MAX_TRAVERSABLE: u8 = 252;
/// The cell is within the robot's inscribed radius of an obstacle.
pub const INSCRIBED_INFLATED_OBSTACLE: u8 = 253;
/// The cell is an obstacle.
pub const LETHAL_OBSTACLE: u8 = 254;
/// Nothing is known about the cell.
pub const NO_INFORMATION: u8 = 255;

/// `costmap_2d`'s default `cost_scaling_factor` of the inflation layer, per metre.
pub const DEFAULT_COST_SCALING_FACTOR: f64 = 10.0;

/// The OccupancyGrid value `costmap_2d` publishes for [`INSCRIBED_INFLATED_OBSTACLE`].
pub const OCCUPANCY_INSCRIBED: i8 = 99;
/// The OccupancyGrid value `costmap_2d` publishes for [`LETHAL_OBSTACLE`].
pub const OCCUPANCY_LETHAL: i8 = 100;

/// Tolerance of the radius comparisons, in cells² (the one of [`Grid::inflate`]).
const RADIUS_TOLERANCE_CELLS2: f64 = 1e-9;

/// Errors of costmap parameters and conversions. Messages are lower-case, without a trailing
/// period, and name the parameter and the value.
#[derive(Debug, thiserror::Error)]
pub enum CostmapError {
    #[error("{name} must be a finite number of metres >= 0, got {value}")]
    BadRadius { name: &'static str, value: f64 },
    #[error(
        "inscribed_radius_m ({inscribed} m) must not be larger than inflation_radius_m ({inflation} m)"
    )]
    InscribedAboveInflation { inscribed: f64, inflation: f64 },
    #[error("cost_scaling_factor must be a finite number > 0 (per metre), got {0}")]
    BadScaling(f64),
    #[error("costmap data has {actual} cells but the map is {expected} cells")]
    DataLength { expected: usize, actual: usize },
    #[error("map {path} is in {mode} mode; a costmap image is read in raw mode (`mode: raw`)")]
    NotRaw { path: String, mode: &'static str },
    #[error(transparent)]
    Map(#[from] MapError),
}

/// The inflation layer's parameters (see the module docs for the formula).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct InflationParams {
    /// Radius of the largest circle inside the robot's footprint, metres (≥ 0).
    pub inscribed_radius_m: f64,
    /// Distance in metres up to which costs are spread around lethal cells (≥ inscribed).
    pub inflation_radius_m: f64,
    /// Decay rate of the cost beyond the inscribed radius, per metre (> 0).
    pub cost_scaling_factor: f64,
}

impl InflationParams {
    /// Checked parameters.
    pub fn new(
        inscribed_radius_m: f64,
        inflation_radius_m: f64,
        cost_scaling_factor: f64,
    ) -> Result<Self, CostmapError> {
        let p = Self {
            inscribed_radius_m,
            inflation_radius_m,
            cost_scaling_factor,
        };
        p.validate()?;
        Ok(p)
    }

    /// Radii finite and ≥ 0, inscribed ≤ inflation, scaling finite and > 0.
    pub fn validate(&self) -> Result<(), CostmapError> {
        for (name, value) in [
            ("inscribed_radius_m", self.inscribed_radius_m),
            ("inflation_radius_m", self.inflation_radius_m),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(CostmapError::BadRadius { name, value });
            }
        }
        if self.inscribed_radius_m > self.inflation_radius_m {
            return Err(CostmapError::InscribedAboveInflation {
                inscribed: self.inscribed_radius_m,
                inflation: self.inflation_radius_m,
            });
        }
        if !(self.cost_scaling_factor.is_finite() && self.cost_scaling_factor > 0.0) {
            return Err(CostmapError::BadScaling(self.cost_scaling_factor));
        }
        Ok(())
    }

    /// The inflation cost of a cell whose nearest lethal cell lies `squared_cells`
    /// (`Δcol² + Δrow²`) away on a map of `resolution` m/cell; `None` (no lethal cell) gives 0.
    /// The parameters are assumed valid.
    pub fn cost(&self, squared_cells: Option<u32>, resolution: f64) -> u8 {
        Inflater::new(self, resolution).cost(squared_cells)
    }
}

/// The radii in cells², computed once per map.
struct Inflater {
    inscribed2: f64,
    inflation2: f64,
    inscribed_m: f64,
    scaling: f64,
    resolution: f64,
}

impl Inflater {
    fn new(p: &InflationParams, resolution: f64) -> Self {
        let cells = |r: f64| {
            let c = r / resolution;
            c * c + RADIUS_TOLERANCE_CELLS2
        };
        Self {
            inscribed2: cells(p.inscribed_radius_m),
            inflation2: cells(p.inflation_radius_m),
            inscribed_m: p.inscribed_radius_m,
            scaling: p.cost_scaling_factor,
            resolution,
        }
    }

    fn cost(&self, squared_cells: Option<u32>) -> u8 {
        let Some(d2) = squared_cells else {
            return FREE_SPACE;
        };
        if d2 == 0 {
            return LETHAL_OBSTACLE;
        }
        let d2 = d2 as f64;
        if d2 <= self.inscribed2 {
            return INSCRIBED_INFLATED_OBSTACLE;
        }
        if d2 > self.inflation2 {
            return FREE_SPACE;
        }
        let d = d2.sqrt() * self.resolution;
        let factor = (-self.scaling * (d - self.inscribed_m).max(0.0)).exp();
        // factor is in (0, 1]; the cast truncates, as costmap_2d's `(unsigned char)` does.
        (MAX_TRAVERSABLE as f64 * factor) as u8
    }
}

/// The exact squared Euclidean distance, in cells², from every cell centre to the nearest
/// lethal cell centre (Meijster, Roerdink and Hesselink's two-pass algorithm, the integer form
/// of Felzenszwalb and Huttenlocher's lower envelope of parabolas: O(cells), exact in integers).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DistanceField {
    pub width: u32,
    pub height: u32,
    /// Row-major, image order; [`DistanceField::NONE`] where the map has no lethal cell.
    squared: Vec<u32>,
}

impl DistanceField {
    /// Stored value of a cell when the map has no lethal cell at all.
    pub const NONE: u32 = u32::MAX;

    /// The field of a `width` × `height` map whose lethal cells are `lethal` (row-major, image
    /// order). Panics when `lethal.len() != width · height`.
    pub fn from_lethal(width: u32, height: u32, lethal: &[bool]) -> Self {
        let (m, n) = (width as usize, height as usize);
        assert_eq!(lethal.len(), m * n, "lethal mask of the wrong size");
        Self {
            width,
            height,
            squared: squared_edt(m, n, lethal),
        }
    }

    /// `Δcol² + Δrow²` to the nearest lethal cell, `None` when there is none.
    pub fn squared_cells(&self, cell: Cell) -> Option<u32> {
        self.squared_at(cell.row as usize * self.width as usize + cell.col as usize)
    }

    /// [`DistanceField::squared_cells`] by flat index.
    pub fn squared_at(&self, index: usize) -> Option<u32> {
        let d = self.squared[index];
        (d != Self::NONE).then_some(d)
    }

    /// Distance in metres to the nearest lethal cell on a map of `resolution` m/cell.
    pub fn metres(&self, cell: Cell, resolution: f64) -> Option<f64> {
        self.squared_cells(cell)
            .map(|d2| (d2 as f64).sqrt() * resolution)
    }

    /// The raw values (row-major, [`DistanceField::NONE`] for no lethal cell).
    pub fn as_slice(&self) -> &[u32] {
        &self.squared
    }
}

fn squared_edt(m: usize, n: usize, lethal: &[bool]) -> Vec<u32> {
    // Phase 1: per column, the distance in rows to the nearest lethal cell of the column
    // (`inf` when the column has none; `inf` exceeds every distance on the map).
    let inf = (m + n) as u32;
    let mut g = vec![0u32; m * n];
    for x in 0..m {
        g[x] = if lethal[x] { 0 } else { inf };
    }
    for y in 1..n {
        for x in 0..m {
            let i = y * m + x;
            g[i] = if lethal[i] {
                0
            } else {
                (g[i - m] + 1).min(inf)
            };
        }
    }
    for y in (0..n.saturating_sub(1)).rev() {
        for x in 0..m {
            let i = y * m + x;
            if g[i + m] + 1 < g[i] {
                g[i] = g[i + m] + 1;
            }
        }
    }
    // Phase 2: per row, the lower envelope of the parabolas (x − i)² + g(i)².
    let inf2 = (inf as i64) * (inf as i64);
    let mut out = vec![DistanceField::NONE; m * n];
    let mut s = vec![0usize; m];
    let mut t = vec![0i64; m];
    for y in 0..n {
        let row = &g[y * m..(y + 1) * m];
        let gi = |i: usize| row[i] as i64;
        let f = |x: i64, i: usize| {
            let d = x - i as i64;
            d * d + gi(i) * gi(i)
        };
        // The last x at which the parabola of i is at most that of u (i < u), floored.
        let sep = |i: usize, u: usize| {
            let (a, b) = (i as i64, u as i64);
            (b * b - a * a + gi(u) * gi(u) - gi(i) * gi(i)).div_euclid(2 * (b - a))
        };
        let mut q: isize = 0;
        s[0] = 0;
        t[0] = 0;
        for u in 1..m {
            while q >= 0 && f(t[q as usize], s[q as usize]) > f(t[q as usize], u) {
                q -= 1;
            }
            if q < 0 {
                q = 0;
                s[0] = u;
            } else {
                let w = 1 + sep(s[q as usize], u);
                if w < m as i64 {
                    q += 1;
                    s[q as usize] = u;
                    t[q as usize] = w;
                }
            }
        }
        for u in (0..m).rev() {
            let d = f(u as i64, s[q as usize]);
            if d < inf2 {
                out[y * m + u] = d as u32;
            }
            if u as i64 == t[q as usize] {
                q -= 1;
            }
        }
    }
    out
}

/// A costmap: one `costmap_2d` cost per cell (see the module docs), image order.
#[derive(Clone, Debug, PartialEq)]
pub struct Costmap {
    pub info: MapInfo,
    costs: Vec<u8>,
}

impl Costmap {
    /// A costmap from image-order costs; checks the info and the length.
    pub fn new(info: MapInfo, costs: Vec<u8>) -> Result<Self, CostmapError> {
        info.validate()?;
        if costs.len() != info.len() {
            return Err(CostmapError::DataLength {
                expected: info.len(),
                actual: costs.len(),
            });
        }
        Ok(Self { info, costs })
    }

    /// The costs, row-major in image order.
    pub fn costs(&self) -> &[u8] {
        &self.costs
    }

    /// The costs, consumed.
    pub fn into_costs(self) -> Vec<u8> {
        self.costs
    }

    /// Cost of a cell (panics off the map).
    pub fn get(&self, cell: Cell) -> u8 {
        self.costs[self.info.index(cell)]
    }

    /// The exact distance field to this map's lethal cells (cost 254).
    pub fn distance_field(&self) -> DistanceField {
        let lethal: Vec<bool> = self.costs.iter().map(|&c| c == LETHAL_OBSTACLE).collect();
        DistanceField::from_lethal(self.info.width, self.info.height, &lethal)
    }

    /// This costmap with its lethal cells inflated (module docs: the formula and how it merges
    /// with the costs already there, unknown cells included).
    pub fn inflate(&self, params: &InflationParams) -> Result<Self, CostmapError> {
        params.validate()?;
        let field = self.distance_field();
        let inflater = Inflater::new(params, self.info.resolution);
        let costs = self
            .costs
            .iter()
            .enumerate()
            .map(|(i, &own)| {
                let c = inflater.cost(field.squared_at(i));
                if own == NO_INFORMATION {
                    if c >= INSCRIBED_INFLATED_OBSTACLE {
                        c
                    } else {
                        NO_INFORMATION
                    }
                } else {
                    own.max(c)
                }
            })
            .collect();
        Ok(Self {
            info: self.info,
            costs,
        })
    }

    /// The inflated costmap of a binary grid: its blocked cells are lethal, the others free.
    pub fn from_grid(
        info: MapInfo,
        grid: &Grid,
        params: &InflationParams,
    ) -> Result<Self, CostmapError> {
        if (grid.width, grid.height) != (info.width, info.height) {
            return Err(CostmapError::DataLength {
                expected: info.len(),
                actual: grid.len(),
            });
        }
        let costs = grid
            .free_cells()
            .iter()
            .map(|&f| if f != 0 { FREE_SPACE } else { LETHAL_OBSTACLE })
            .collect();
        Self::new(info, costs)?.inflate(params)
    }

    /// The inflated costmap of an occupancy map. Cells are classified with the planner's rule
    /// ([`GridOptions`]): a known cell of occupancy ≥ `opts.threshold` is lethal, a known cell
    /// below it free; an unknown cell (−1) is free when `opts.allow_unknown`, otherwise
    /// [`NO_INFORMATION`] (what `costmap_2d`'s static layer does with `track_unknown_space`).
    /// `opts.inflation_radius_m` plays no part: `params` gives the radii.
    pub fn from_occupancy(
        map: &OccupancyMap,
        opts: &GridOptions,
        params: &InflationParams,
    ) -> Result<Self, CostmapError> {
        // The planner's grid with no inflation decides lethal and free, so the rule has one copy.
        let plain = GridOptions {
            inflation_radius_m: 0.0,
            ..*opts
        };
        let grid = Grid::from_occupancy(map, &plain)?;
        let costs = map
            .data
            .iter()
            .zip(grid.free_cells())
            .map(|(&p, &free)| match (p, free != 0) {
                (_, true) => FREE_SPACE,
                (UNKNOWN, false) => NO_INFORMATION,
                (_, false) => LETHAL_OBSTACLE,
            })
            .collect();
        Self::new(map.info, costs)?.inflate(params)
    }

    /// A costmap from `nav_msgs/OccupancyGrid` data as `costmap_2d` publishes it (bottom row
    /// first; values translated back with [`occupancy_to_cost`]).
    pub fn from_occupancy_grid_values(
        info: MapInfo,
        data_bottom_up: &[i8],
    ) -> Result<Self, CostmapError> {
        info.validate()?;
        if data_bottom_up.len() != info.len() {
            return Err(CostmapError::DataLength {
                expected: info.len(),
                actual: data_bottom_up.len(),
            });
        }
        let w = info.width as usize;
        let mut costs = Vec::with_capacity(info.len());
        for (r, row) in data_bottom_up.chunks_exact(w).enumerate().rev() {
            for (c, &value) in row.iter().enumerate() {
                let cost = occupancy_to_cost(value).ok_or(MapError::BadOccupancy {
                    index: r * w + c,
                    value,
                })?;
                costs.push(cost);
            }
        }
        Ok(Self { info, costs })
    }

    /// The `nav_msgs/OccupancyGrid` data `costmap_2d` would publish for this costmap (bottom
    /// row first; values from [`cost_to_occupancy`]).
    pub fn to_occupancy_grid_values(&self) -> Vec<i8> {
        let w = self.info.width as usize;
        let mut out = Vec::with_capacity(self.costs.len());
        for row in self.costs.chunks_exact(w).rev() {
            out.extend(row.iter().map(|&c| cost_to_occupancy(c)));
        }
        out
    }

    /// The costmap of an occupancy map that `map_server` loaded in `raw` mode: each value is
    /// the pixel value, stored as a signed byte (so 255 came as −1), and is the cost as is.
    pub fn from_raw_occupancy(map: &OccupancyMap) -> Result<Self, CostmapError> {
        Self::new(map.info, map.data.iter().map(|&v| v as u8).collect())
    }

    /// Reads a costmap saved as a `map_server` map in `raw` mode (YAML + PGM/PNG), with the
    /// core's map_server loader. A YAML in another mode is refused ([`CostmapError::NotRaw`]).
    pub fn load_raw_map_yaml(path: impl AsRef<std::path::Path>) -> Result<Self, CostmapError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| MapError::Io {
            path: name.clone(),
            source,
        })?;
        let dir = path.parent().unwrap_or(std::path::Path::new("."));
        let yaml = mapio::parse_map_yaml(&text, dir, &name)?;
        check_raw(&yaml, &name)?;
        let image_name = yaml.image.display().to_string();
        let bytes = std::fs::read(&yaml.image).map_err(|source| MapError::Io {
            path: image_name.clone(),
            source,
        })?;
        let image = mapio::decode_image(&bytes, &image_name)?;
        Self::from_raw_occupancy(&mapio::occupancy_from_image(&image, &yaml)?)
    }

    /// [`Costmap::load_raw_map_yaml`] from the YAML text and the image bytes.
    pub fn load_raw_map_bytes(
        yaml_text: &str,
        image_bytes: &[u8],
        image_name: &str,
    ) -> Result<Self, CostmapError> {
        let yaml = mapio::parse_map_yaml(yaml_text, std::path::Path::new(""), "<yaml>")?;
        check_raw(&yaml, "<yaml>")?;
        let image = mapio::decode_image(image_bytes, image_name)?;
        Self::from_raw_occupancy(&mapio::occupancy_from_image(&image, &yaml)?)
    }
}

fn check_raw(yaml: &mapio::MapYaml, path: &str) -> Result<(), CostmapError> {
    let mode = match yaml.mode {
        MapMode::Raw => return Ok(()),
        MapMode::Trinary => "trinary",
        MapMode::Scale => "scale",
    };
    Err(CostmapError::NotRaw {
        path: path.to_string(),
        mode,
    })
}

/// The OccupancyGrid value `costmap_2d` publishes for a cost (its `cost_translation_table_`).
pub const fn cost_to_occupancy(cost: u8) -> i8 {
    match cost {
        FREE_SPACE => 0,
        INSCRIBED_INFLATED_OBSTACLE => OCCUPANCY_INSCRIBED,
        LETHAL_OBSTACLE => OCCUPANCY_LETHAL,
        NO_INFORMATION => UNKNOWN,
        c => (1 + (97 * (c as u32 - 1)) / 251) as i8,
    }
}

/// The smallest cost that `costmap_2d` publishes as `value`, `None` for a value outside
/// −1..=100 (see the module docs for the table).
pub const fn occupancy_to_cost(value: i8) -> Option<u8> {
    match value {
        UNKNOWN => Some(NO_INFORMATION),
        0 => Some(FREE_SPACE),
        OCCUPANCY_INSCRIBED => Some(INSCRIBED_INFLATED_OBSTACLE),
        OCCUPANCY_LETHAL => Some(LETHAL_OBSTACLE),
        // 1 + ⌈251 · (v − 1) / 97⌉
        1..=98 => Some((1 + (251 * (value as u32 - 1)).div_ceil(97)) as u8),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::Pose2;
    use proptest::prelude::*;

    fn info(width: u32, height: u32, resolution: f64) -> MapInfo {
        MapInfo::new(width, height, resolution, Pose2::new(-1.0, 2.0, 0.0)).unwrap()
    }

    /// Nearest-lethal squared distance of every cell, by trying every lethal cell.
    fn brute_force(width: u32, lethal: &[bool]) -> Vec<Option<u32>> {
        let w = width as i64;
        let sources: Vec<(i64, i64)> = (0..lethal.len())
            .filter(|&i| lethal[i])
            .map(|i| (i as i64 % w, i as i64 / w))
            .collect();
        (0..lethal.len() as i64)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                sources
                    .iter()
                    .map(|&(sx, sy)| ((x - sx).pow(2) + (y - sy).pow(2)) as u32)
                    .min()
            })
            .collect()
    }

    /// The documented formula, written out again from a distance in metres.
    fn reference_cost(d2: Option<u32>, resolution: f64, p: &InflationParams) -> u8 {
        let Some(d2) = d2 else { return 0 };
        let within = |r: f64| d2 as f64 <= (r / resolution).powi(2) + 1e-9;
        let d = (d2 as f64).sqrt() * resolution;
        if d2 == 0 {
            254
        } else if within(p.inscribed_radius_m) {
            253
        } else if within(p.inflation_radius_m) {
            (252.0 * (-p.cost_scaling_factor * (d - p.inscribed_radius_m)).exp()).floor() as u8
        } else {
            0
        }
    }

    fn check_against_brute_force(grid: &Grid, resolution: f64, p: &InflationParams) {
        let lethal: Vec<bool> = grid.free_cells().iter().map(|&f| f == 0).collect();
        let field = DistanceField::from_lethal(grid.width, grid.height, &lethal);
        let reference = brute_force(grid.width, &lethal);
        let cm = Costmap::from_grid(info(grid.width, grid.height, resolution), grid, p).unwrap();
        for (i, &want) in reference.iter().enumerate() {
            assert_eq!(
                field.squared_at(i),
                want,
                "distance of cell {}",
                grid.cell(i)
            );
            assert_eq!(
                cm.costs()[i],
                reference_cost(want, resolution, p),
                "cost of cell {} (d² = {want:?} cells², {p:?})",
                grid.cell(i)
            );
        }
        assert_eq!(cm.distance_field(), field);
    }

    fn office01() -> OccupancyMap {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../maps/mrpb/office01/map.yaml");
        mapio::load_map_yaml(path).unwrap()
    }

    fn lethal_of(map: &OccupancyMap) -> Vec<bool> {
        let grid = Grid::from_occupancy(map, &GridOptions::default()).unwrap();
        grid.free_cells().iter().map(|&f| f == 0).collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

        #[test]
        fn costmap_edt_and_inflation_equal_brute_force_on_random_maps(
            width in 1u32..=28,
            height in 1u32..=28,
            density in 0.0f64..0.4,
            seed in any::<u64>(),
            inscribed in 0.0f64..0.4,
            extra in 0.0f64..0.8,
            scaling in 0.1f64..20.0,
            resolution in prop::sample::select(vec![0.05, 0.1, 0.025, 0.3]),
        ) {
            let mut rng = crate::rng::SplitMix64::new(seed);
            let grid = Grid::from_fn(width, height, |_| rng.next_f64() >= density).unwrap();
            let p = InflationParams::new(inscribed, inscribed + extra, scaling).unwrap();
            check_against_brute_force(&grid, resolution, &p);
        }
    }

    #[test]
    fn costmap_edt_equals_brute_force_on_mrpb_office01() {
        let occ = office01();
        let (w, h) = (occ.info.width, occ.info.height);
        let lethal = lethal_of(&occ);
        let field = DistanceField::from_lethal(w, h, &lethal);
        // A crop, cell by cell (its own lethal cells only)...
        let (c0, r0, side) = (90u32, 100u32, 96u32);
        let crop = Grid::from_fn(side, side, |c| {
            !lethal[((c.row + r0) * w + c.col + c0) as usize]
        })
        .unwrap();
        assert!(crop.count_free() < crop.len(), "the crop has obstacles");
        let p = InflationParams::new(0.25, 0.8, 3.0).unwrap();
        check_against_brute_force(&crop, occ.info.resolution, &p);
        // ...and every 37th cell of the whole map against all its lethal cells.
        let sources: Vec<(i64, i64)> = (0..lethal.len())
            .filter(|&i| lethal[i])
            .map(|i| ((i % w as usize) as i64, (i / w as usize) as i64))
            .collect();
        for i in (0..lethal.len()).step_by(37) {
            let (x, y) = ((i % w as usize) as i64, (i / w as usize) as i64);
            let want = sources
                .iter()
                .map(|&(sx, sy)| ((x - sx).pow(2) + (y - sy).pow(2)) as u32)
                .min();
            assert_eq!(field.squared_at(i), want, "cell {i}");
        }
    }

    #[test]
    fn costmap_inflation_of_mrpb_office01_matches_the_formula_and_the_planner_grid() {
        let occ = office01();
        let p = InflationParams::new(0.3, 0.9, 5.0).unwrap();
        let cm = Costmap::from_occupancy(&occ, &GridOptions::default(), &p).unwrap();
        let field = cm.distance_field();
        let res = occ.info.resolution;
        let mut seen = [false; 256];
        for (i, &c) in cm.costs().iter().enumerate() {
            let own = occ.data[i];
            let want = reference_cost(field.squared_at(i), res, &p);
            let want = if own == UNKNOWN && want < 253 {
                255
            } else {
                want
            };
            assert_eq!(c, want, "cell {}", occ.info.cell(i));
            seen[c as usize] = true;
        }
        assert!(
            seen[0] && seen[253] && seen[254],
            "free, inscribed and lethal cells"
        );
        let graded = seen[1..=251].iter().filter(|&&s| s).count();
        assert!(graded > 50, "only {graded} graded costs");
        // The cells of cost >= 253 are the cells the planner's grid blocks when inflated by the
        // inscribed radius. (Radii of a whole number of cells whose quotient by the resolution
        // rounds below it, such as 0.3 / 0.05 = 5.999999999999999, are left out: `Grid::inflate`
        // floors that quotient for the extent of its disk and misses the cells at exactly the
        // radius along the axes.)
        for inscribed in [0.25, 0.4, 0.33] {
            let p = InflationParams::new(inscribed, 0.9, 5.0).unwrap();
            let cm = Costmap::from_occupancy(&occ, &GridOptions::default(), &p).unwrap();
            let opts = GridOptions {
                inflation_radius_m: inscribed,
                ..GridOptions::default()
            };
            let blocked = Grid::from_occupancy(&occ, &opts).unwrap();
            for (i, (&c, &f)) in cm.costs().iter().zip(blocked.free_cells()).enumerate() {
                assert_eq!(
                    c >= INSCRIBED_INFLATED_OBSTACLE,
                    f == 0,
                    "inscribed {inscribed} m, cell {i}: cost {c}, occupancy {}, d² {:?}",
                    occ.data[i],
                    field.squared_at(i)
                );
            }
        }
    }

    #[test]
    fn costmap_with_no_lethal_cell_is_free_everywhere() {
        let grid = Grid::from_fn(13, 7, |_| true).unwrap();
        let p = InflationParams::new(0.2, 1.0, 10.0).unwrap();
        let cm = Costmap::from_grid(info(13, 7, 0.05), &grid, &p).unwrap();
        assert!(cm.costs().iter().all(|&c| c == FREE_SPACE));
        let field = cm.distance_field();
        assert!(field.as_slice().iter().all(|&d| d == DistanceField::NONE));
        assert_eq!(field.squared_cells(Cell::new(3, 3)), None);
        assert_eq!(field.metres(Cell::new(3, 3), 0.05), None);
    }

    #[test]
    fn costmap_around_a_lone_lethal_cell_at_the_exact_radii() {
        // 0.05 m cells, inscribed 0.15 m = 3 cells, inflation 0.5 m = 10 cells (neither is exact
        // in floating point: 0.15 / 0.05 = 2.9999999999999996).
        let (w, h) = (31, 31);
        let centre = Cell::new(15, 15);
        let grid = Grid::from_fn(w, h, |c| c != centre).unwrap();
        let p = InflationParams::new(0.15, 0.5, 10.0).unwrap();
        let cm = Costmap::from_grid(info(w, h, 0.05), &grid, &p).unwrap();
        let at = |dc: i32, dr: i32| {
            cm.get(Cell::new(
                (centre.col as i32 + dc) as u32,
                (centre.row as i32 + dr) as u32,
            ))
        };
        assert_eq!(at(0, 0), LETHAL_OBSTACLE);
        assert_eq!(at(1, 0), INSCRIBED_INFLATED_OBSTACLE);
        assert_eq!(at(2, 2), INSCRIBED_INFLATED_OBSTACLE); // 2.83 cells
        assert_eq!(at(3, 0), INSCRIBED_INFLATED_OBSTACLE); // exactly the inscribed radius
        assert_eq!(at(0, -3), INSCRIBED_INFLATED_OBSTACLE);
        // √10 cells = 0.1581 m: ⌊252 · e^(−10 · 0.0081139)⌋ = ⌊232.36⌋.
        assert_eq!(at(3, 1), 232);
        // 4 cells = 0.2 m: ⌊252 · e^(−0.5)⌋ = ⌊152.85⌋.
        assert_eq!(at(4, 0), 152);
        // Exactly the inflation radius (10 cells, also as 6² + 8²): ⌊252 · e^(−3.5)⌋ = ⌊7.61⌋.
        assert_eq!(at(10, 0), 7);
        assert_eq!(at(-6, 8), 7);
        assert_eq!(at(0, -10), 7);
        // Just beyond.
        assert_eq!(at(10, 1), FREE_SPACE);
        assert_eq!(at(11, 0), FREE_SPACE);
        let field = cm.distance_field();
        assert_eq!(field.squared_cells(Cell::new(21, 23)), Some(36 + 64));
        assert_eq!(field.metres(Cell::new(25, 15), 0.05), Some(10.0 * 0.05));
        // Inscribed = inflation: 253 up to the radius, 0 beyond.
        let p = InflationParams::new(0.15, 0.15, 1.0).unwrap();
        let cm = Costmap::from_grid(info(w, h, 0.05), &grid, &p).unwrap();
        assert_eq!(cm.get(Cell::new(18, 15)), INSCRIBED_INFLATED_OBSTACLE);
        assert_eq!(cm.get(Cell::new(18, 16)), FREE_SPACE);
        // Zero radii: the lethal cell alone.
        let p = InflationParams::new(0.0, 0.0, 1.0).unwrap();
        let cm = Costmap::from_grid(info(w, h, 0.05), &grid, &p).unwrap();
        assert_eq!(cm.get(centre), LETHAL_OBSTACLE);
        assert_eq!(cm.costs().iter().filter(|&&c| c != 0).count(), 1);
        assert_eq!(p.cost(Some(1), 0.05), 0);
        assert_eq!(p.cost(None, 0.05), 0);
    }

    #[test]
    fn costmap_unknown_cells_take_only_inscribed_and_lethal_costs() {
        // Row 0: lethal, unknown, unknown, unknown, unknown, free (0.1 m cells).
        let occ = OccupancyMap::new(info(6, 1, 0.1), vec![100, -1, -1, -1, -1, 0]).unwrap();
        let p = InflationParams::new(0.1, 1.0, 1.0).unwrap();
        let cm = Costmap::from_occupancy(&occ, &GridOptions::default(), &p).unwrap();
        let far = reference_cost(Some(25), 0.1, &p);
        assert_eq!(cm.costs(), &[254, 253, 255, 255, 255, far]);
        // Unknown as free (the planner's allow_unknown): inflated like free space.
        let opts = GridOptions {
            allow_unknown: true,
            ..GridOptions::default()
        };
        let cm = Costmap::from_occupancy(&occ, &opts, &p).unwrap();
        let want: Vec<u8> = (0..6)
            .map(|d| reference_cost(Some(d * d), 0.1, &p))
            .collect();
        assert_eq!(cm.costs(), &want[..]);
        // The planner's threshold decides what is lethal: 64 is free, 65 lethal.
        let occ = OccupancyMap::new(info(3, 1, 0.1), vec![64, 65, 0]).unwrap();
        let cm = Costmap::from_occupancy(&occ, &GridOptions::default(), &p).unwrap();
        assert_eq!(cm.costs(), &[253, 254, 253]);
    }

    #[test]
    fn costmap_occupancy_grid_table_matches_costmap_2d() {
        for cost in 0..=255u8 {
            let want: i8 = match cost {
                0 => 0,
                253 => 99,
                254 => 100,
                255 => -1,
                i => (1 + (97 * (i as i32 - 1)) / 251) as i8,
            };
            assert_eq!(cost_to_occupancy(cost), want, "cost {cost}");
        }
        assert_eq!(cost_to_occupancy(1), 1);
        assert_eq!(cost_to_occupancy(252), 98);
    }

    #[test]
    fn costmap_occupancy_grid_round_trip_is_the_identity_and_returns_the_smallest_cost() {
        for value in -1..=100i8 {
            let cost = occupancy_to_cost(value).unwrap();
            assert_eq!(cost_to_occupancy(cost), value, "value {value}");
            // The smallest cost of the preimage: the cost below it publishes another value.
            if (1..=252).contains(&cost) && cost > 1 {
                assert_ne!(cost_to_occupancy(cost - 1), value, "value {value}");
            }
        }
        assert_eq!(occupancy_to_cost(1), Some(1));
        assert_eq!(occupancy_to_cost(2), Some(4)); // 1, 2, 3 → 1; 4 → 2
        assert_eq!(occupancy_to_cost(98), Some(252));
        for bad in [-128i8, -2, 101, 127] {
            assert_eq!(occupancy_to_cost(bad), None, "{bad}");
        }
        // Cost → value → cost rounds down to the smallest cost of the group.
        for cost in 0..=255u8 {
            let back = occupancy_to_cost(cost_to_occupancy(cost)).unwrap();
            assert!(back <= cost && cost_to_occupancy(back) == cost_to_occupancy(cost));
        }
    }

    #[test]
    fn costmap_occupancy_grid_messages_round_trip_in_ros_row_order() {
        let i = info(4, 3, 0.05);
        // Every OccupancyGrid value in some cell of a 4 x 3 map, 102 values over 9 maps.
        let values: Vec<i8> = (-1..=100).collect();
        for chunk in values.chunks(12) {
            let mut data = chunk.to_vec();
            data.resize(12, 0);
            let cm = Costmap::from_occupancy_grid_values(i, &data).unwrap();
            assert_eq!(cm.to_occupancy_grid_values(), data);
            // Row 0 of the message is the bottom image row.
            assert_eq!(cm.get(Cell::new(0, 2)), occupancy_to_cost(data[0]).unwrap());
            assert_eq!(
                cm.get(Cell::new(3, 0)),
                occupancy_to_cost(data[11]).unwrap()
            );
        }
        let mut data = vec![0i8; 12];
        data[5] = 101;
        let e = Costmap::from_occupancy_grid_values(i, &data).unwrap_err();
        assert_eq!(
            e.to_string(),
            "occupancy value 101 at index 5 is outside -1..=100"
        );
        let e = Costmap::from_occupancy_grid_values(i, &data[..11]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "costmap data has 11 cells but the map is 12 cells"
        );
    }

    #[test]
    fn costmap_bad_parameters_give_clear_errors() {
        let msg = |a: f64, b: f64, k: f64| InflationParams::new(a, b, k).unwrap_err().to_string();
        assert_eq!(
            msg(-0.1, 1.0, 1.0),
            "inscribed_radius_m must be a finite number of metres >= 0, got -0.1"
        );
        assert_eq!(
            msg(f64::NAN, 1.0, 1.0),
            "inscribed_radius_m must be a finite number of metres >= 0, got NaN"
        );
        assert_eq!(
            msg(0.1, -1.0, 1.0),
            "inflation_radius_m must be a finite number of metres >= 0, got -1"
        );
        assert_eq!(
            msg(0.1, f64::NAN, 1.0),
            "inflation_radius_m must be a finite number of metres >= 0, got NaN"
        );
        assert_eq!(
            msg(0.1, f64::INFINITY, 1.0),
            "inflation_radius_m must be a finite number of metres >= 0, got inf"
        );
        assert_eq!(
            msg(0.5, 0.3, 1.0),
            "inscribed_radius_m (0.5 m) must not be larger than inflation_radius_m (0.3 m)"
        );
        for (k, shown) in [
            (0.0, "0"),
            (-2.0, "-2"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(
                msg(0.1, 0.3, k),
                format!("cost_scaling_factor must be a finite number > 0 (per metre), got {shown}")
            );
        }
        // Parameters built by hand are checked where they are used.
        let bad = InflationParams {
            inscribed_radius_m: 1.0,
            inflation_radius_m: 0.5,
            cost_scaling_factor: 1.0,
        };
        let grid = Grid::from_fn(2, 2, |_| true).unwrap();
        let e = Costmap::from_grid(info(2, 2, 0.05), &grid, &bad).unwrap_err();
        assert!(
            matches!(e, CostmapError::InscribedAboveInflation { .. }),
            "{e}"
        );
    }

    fn raw_pgm(width: u32, height: u32, pixels: &[u8]) -> Vec<u8> {
        let mut pgm = format!("P5\n{width} {height}\n255\n").into_bytes();
        pgm.extend_from_slice(pixels);
        pgm
    }

    const RAW_YAML: &str = "image: costs.pgm\nresolution: 0.05\norigin: [-1.0, -2.0, 0.0]\n\
        negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: raw\n";

    #[test]
    fn costmap_reads_raw_map_server_images_as_they_are() {
        let pixels: Vec<u8> = (0..=255).collect();
        let pgm = raw_pgm(16, 16, &pixels);
        let cm = Costmap::load_raw_map_bytes(RAW_YAML, &pgm, "costs.pgm").unwrap();
        assert_eq!(cm.costs(), &pixels[..]);
        assert_eq!(
            (cm.info.width, cm.info.height, cm.info.resolution),
            (16, 16, 0.05)
        );
        assert_eq!(cm.info.origin, Pose2::new(-1.0, -2.0, 0.0));
        // map_server applies `negate` before its raw mode.
        let negated = RAW_YAML.replace("negate: 0", "negate: 1");
        let cm = Costmap::load_raw_map_bytes(&negated, &pgm, "costs.pgm").unwrap();
        let want: Vec<u8> = pixels.iter().map(|&v| 255 - v).collect();
        assert_eq!(cm.costs(), &want[..]);
        // From files, through the same loader.
        let dir = std::env::temp_dir().join(format!("vitastar-costmap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("costs.pgm"), &pgm).unwrap();
        std::fs::write(dir.join("costs.yaml"), RAW_YAML).unwrap();
        let from_file = Costmap::load_raw_map_yaml(dir.join("costs.yaml")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(from_file.costs(), &pixels[..]);
    }

    #[test]
    fn costmap_refuses_map_yaml_that_is_not_raw() {
        let pgm = raw_pgm(2, 1, &[0, 254]);
        for (mode, line) in [
            ("trinary", ""),
            ("trinary", "mode: trinary\n"),
            ("scale", "mode: scale\n"),
        ] {
            let yaml = RAW_YAML.replace("mode: raw\n", line);
            let e = Costmap::load_raw_map_bytes(&yaml, &pgm, "costs.pgm").unwrap_err();
            assert_eq!(
                e.to_string(),
                format!(
                    "map <yaml> is in {mode} mode; a costmap image is read in raw mode (`mode: raw`)"
                )
            );
        }
    }

    #[test]
    fn costmap_new_checks_the_length() {
        let e = Costmap::new(info(3, 2, 0.05), vec![0; 5]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "costmap data has 5 cells but the map is 6 cells"
        );
        let cm = Costmap::new(info(3, 2, 0.05), vec![7; 6]).unwrap();
        assert_eq!(cm.clone().into_costs(), vec![7; 6]);
    }
}
