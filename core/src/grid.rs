//! Binary traversability grids: what the search runs on.

use serde::{Deserialize, Serialize};

use crate::error::{Endpoint, MapError, PlanError, check_on_map};
use crate::map::{Cell, MapInfo, OccupancyMap, UNKNOWN};

/// How an occupancy map becomes a binary grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridOptions {
    /// Occupancy threshold t in percent (0..=100): a known cell with occupancy p ≥ t is an
    /// obstacle (the paper's eq. 6). Default 65, the value of map_server's `occupied_thresh`.
    pub threshold: f64,
    /// Treat unknown cells (-1) as free instead of as obstacles. Default false.
    pub allow_unknown: bool,
    /// Obstacles are grown by this radius in metres (the robot's footprint radius). A cell is
    /// blocked when the centre of any obstacle cell lies within this distance of its centre.
    /// Default 0 (no inflation).
    pub inflation_radius_m: f64,
}

impl Default for GridOptions {
    fn default() -> Self {
        Self {
            threshold: 65.0,
            allow_unknown: false,
            inflation_radius_m: 0.0,
        }
    }
}

/// A binary grid in image order: `free[row * width + col]` is 1 for a traversable cell, 0 for a
/// blocked one.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Grid {
    pub width: u32,
    pub height: u32,
    free: Vec<u8>,
}

impl Grid {
    /// A grid from a 0/1 buffer (any non-zero value counts as free).
    pub fn from_free(width: u32, height: u32, free: Vec<u8>) -> Result<Self, MapError> {
        crate::map::check_size(width as u64, height as u64)?;
        let expected = width as usize * height as usize;
        if free.len() != expected {
            return Err(MapError::DataLength {
                expected,
                actual: free.len(),
            });
        }
        let free = free.into_iter().map(|v| (v != 0) as u8).collect();
        Ok(Self {
            width,
            height,
            free,
        })
    }

    /// A grid from a predicate on cells.
    pub fn from_fn(
        width: u32,
        height: u32,
        mut is_free: impl FnMut(Cell) -> bool,
    ) -> Result<Self, MapError> {
        crate::map::check_size(width as u64, height as u64)?;
        let mut free = Vec::with_capacity(width as usize * height as usize);
        for row in 0..height {
            for col in 0..width {
                free.push(is_free(Cell::new(col, row)) as u8);
            }
        }
        Ok(Self {
            width,
            height,
            free,
        })
    }

    /// Thresholds an occupancy map (and inflates it when asked).
    pub fn from_occupancy(map: &OccupancyMap, opts: &GridOptions) -> Result<Self, MapError> {
        if !(opts.threshold.is_finite() && (0.0..=100.0).contains(&opts.threshold)) {
            return Err(MapError::BadThreshold(opts.threshold));
        }
        if !(opts.inflation_radius_m.is_finite() && opts.inflation_radius_m >= 0.0) {
            return Err(MapError::BadInflation(opts.inflation_radius_m));
        }
        let mut free = Vec::with_capacity(map.data.len());
        for (index, &p) in map.data.iter().enumerate() {
            let is_free = match p {
                UNKNOWN => opts.allow_unknown,
                0..=100 => (p as f64) < opts.threshold,
                value => return Err(MapError::BadOccupancy { index, value }),
            };
            free.push(is_free as u8);
        }
        let grid = Self {
            width: map.info.width,
            height: map.info.height,
            free,
        };
        let radius_cells = opts.inflation_radius_m / map.info.resolution;
        Ok(if radius_cells > 0.0 {
            grid.inflate(radius_cells)
        } else {
            grid
        })
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.free.len()
    }

    /// True when the grid has no cells (never for a constructed grid).
    pub fn is_empty(&self) -> bool {
        self.free.is_empty()
    }

    /// True when the cell is on the grid and traversable.
    pub fn is_free(&self, cell: Cell) -> bool {
        cell.col < self.width && cell.row < self.height && self.free[self.index(cell)] != 0
    }

    /// The endpoint check of every planner: `cell` is on the grid ([`check_on_map`]) and free
    /// ([`PlanError::Occupied`] otherwise).
    pub fn check_endpoint(&self, which: Endpoint, cell: Cell) -> Result<(), PlanError> {
        check_on_map(which, cell, self.width, self.height)?;
        if !self.is_free(cell) {
            return Err(PlanError::Occupied { which, cell });
        }
        Ok(())
    }

    /// Flat index of a cell (row-major, image order).
    pub fn index(&self, cell: Cell) -> usize {
        cell.row as usize * self.width as usize + cell.col as usize
    }

    /// Cell of a flat index.
    pub fn cell(&self, index: usize) -> Cell {
        let w = self.width as usize;
        Cell::new((index % w) as u32, (index / w) as u32)
    }

    /// The 0/1 buffer, row-major in image order.
    pub fn free_cells(&self) -> &[u8] {
        &self.free
    }

    /// Number of free cells.
    pub fn count_free(&self) -> usize {
        self.free.iter().map(|&v| v as usize).sum()
    }

    /// Marks a cell free or blocked.
    pub fn set_free(&mut self, cell: Cell, free: bool) {
        let i = self.index(cell);
        self.free[i] = free as u8;
    }

    /// Grows every obstacle by a disk of `radius_cells` (in cells, Euclidean between centres).
    pub fn inflate(&self, radius_cells: f64) -> Grid {
        // Zero, negative and NaN radii inflate nothing.
        if radius_cells.is_nan() || radius_cells <= 0.0 {
            return self.clone();
        }
        let r = radius_cells.min((self.width.max(self.height)) as f64);
        // The disk's extent with the same tolerance as its membership test below: a radius of
        // 0.3 m at 0.05 m cells is 5.999999999999999 cells and still reaches 6 cells along the
        // axes.
        let ri = (r * r + 1e-9).sqrt().floor() as i64;
        let mut disk = Vec::new();
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                if ((dx * dx + dy * dy) as f64) <= r * r + 1e-9 {
                    disk.push((dx, dy));
                }
            }
        }
        let (w, h) = (self.width as i64, self.height as i64);
        let mut out = self.free.clone();
        for row in 0..h {
            for col in 0..w {
                if self.free[(row * w + col) as usize] != 0 {
                    continue;
                }
                // Only obstacle cells with a free 8-neighbour can block cells the interior would not.
                let mut boundary = false;
                'n: for dy in -1..=1 {
                    for dx in -1..=1 {
                        let (c, r2) = (col + dx, row + dy);
                        if c >= 0
                            && c < w
                            && r2 >= 0
                            && r2 < h
                            && self.free[(r2 * w + c) as usize] != 0
                        {
                            boundary = true;
                            break 'n;
                        }
                    }
                }
                if !boundary {
                    continue;
                }
                for &(dx, dy) in &disk {
                    let (c, r2) = (col + dx, row + dy);
                    if c >= 0 && c < w && r2 >= 0 && r2 < h {
                        out[(r2 * w + c) as usize] = 0;
                    }
                }
            }
        }
        Grid {
            width: self.width,
            height: self.height,
            free: out,
        }
    }

    /// The grid at a `factor` times coarser resolution, `⌈width/factor⌉ × ⌈height/factor⌉`
    /// cells: a coarse cell is free only when every cell of its `factor × factor` block that lies
    /// on the map is free. Keeping every wall (a passage narrower than about `2·factor` cells may
    /// close) suits guidance, which steers a search on the full grid and must not lead it through
    /// walls that a free-if-any rule would erase. `factor` 0 or 1 returns a copy.
    pub fn coarsen(&self, factor: u32) -> Grid {
        if factor <= 1 {
            return self.clone();
        }
        let (w, h) = (self.width as usize, self.height as usize);
        let f = factor as usize;
        let (cw, ch) = (w.div_ceil(f), h.div_ceil(f));
        let mut free = vec![1u8; cw * ch];
        for row in 0..h {
            let line = &self.free[row * w..(row + 1) * w];
            let out = &mut free[(row / f) * cw..(row / f + 1) * cw];
            for (col, &v) in line.iter().enumerate() {
                out[col / f] &= v;
            }
        }
        Grid {
            width: cw as u32,
            height: ch as u32,
            free,
        }
    }

    /// Nearest free cell to `cell` within `radius_cells` (Euclidean between centres), the cell
    /// itself when it is free. Ties go to the lowest flat index.
    pub fn nearest_free(&self, cell: Cell, radius_cells: f64) -> Option<Cell> {
        if self.is_free(cell) {
            return Some(cell);
        }
        if !radius_cells.is_finite() || radius_cells < 0.0 {
            return None;
        }
        let ri = radius_cells
            .floor()
            .min((self.width.max(self.height)) as f64) as i64;
        let mut best: Option<(i64, usize, Cell)> = None;
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                let d2 = dx * dx + dy * dy;
                if (d2 as f64) > radius_cells * radius_cells + 1e-9 {
                    continue;
                }
                let (c, r) = (cell.col as i64 + dx, cell.row as i64 + dy);
                if c < 0 || r < 0 || c >= self.width as i64 || r >= self.height as i64 {
                    continue;
                }
                let cand = Cell::new(c as u32, r as u32);
                if !self.is_free(cand) {
                    continue;
                }
                let key = (d2, self.index(cand), cand);
                if best.is_none_or(|b| (key.0, key.1) < (b.0, b.1)) {
                    best = Some(key);
                }
            }
        }
        best.map(|b| b.2)
    }
}

/// A map ready for planning: metadata plus the binary grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanningMap {
    pub info: MapInfo,
    pub grid: Grid,
}

impl PlanningMap {
    pub fn from_occupancy(map: &OccupancyMap, opts: &GridOptions) -> Result<Self, MapError> {
        Ok(Self {
            info: map.info,
            grid: Grid::from_occupancy(map, opts)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coarsen_keeps_every_wall_and_rounds_the_size_up() {
        // 5x3, one blocked cell at (col 3, row 1) and a free bottom row.
        let g = Grid::from_fn(5, 3, |c| !(c.col == 3 && c.row == 1)).unwrap();
        let c = g.coarsen(2);
        assert_eq!((c.width, c.height), (3, 2));
        let free: Vec<bool> = (0..c.len()).map(|i| c.is_free(c.cell(i))).collect();
        assert_eq!(free, vec![true, false, true, true, true, true]);
        assert_eq!(g.coarsen(1), g);
        assert_eq!(g.coarsen(0), g);
        // A factor larger than the map: one cell, blocked because one fine cell is.
        let one = g.coarsen(8);
        assert_eq!((one.width, one.height, one.count_free()), (1, 1, 0));
    }
}
