//! Maps as ROS sees them: metadata (resolution, origin), occupancy values, and the conversion
//! between world coordinates (metres, map frame) and cells.
//!
//! # Conventions (used everywhere in the project)
//! - A [`Cell`] is an **image pixel coordinate**: `col` grows to the right, `row` grows downwards,
//!   and row 0 is the **top** row of the map image. All grids in this crate are stored row-major
//!   in that order (flat index `row * width + col`).
//! - The map frame follows ROS `map_server`: `origin` is the pose of the **bottom-left corner** of
//!   the bottom-left cell (image row `height - 1`, column 0); `origin.yaw` rotates the map about
//!   that corner (counter-clockwise, radians). World x grows with `col`, world y grows as `row`
//!   decreases.
//! - ROS `nav_msgs/OccupancyGrid.data` is stored bottom row first; [`OccupancyMap::from_ros_grid`]
//!   and [`OccupancyMap::to_ros_grid`] convert between the two orders.

use serde::{Deserialize, Serialize};

use crate::error::MapError;
pub use crate::geometry::{Cell, MAX_CELLS, MAX_SIDE};

/// A planar pose: position in metres, heading in radians (counter-clockwise from +x).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

impl Pose2 {
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }
}

/// Size and placement of a map: what `nav_msgs/MapMetaData` carries.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapInfo {
    /// Width in cells (image columns).
    pub width: u32,
    /// Height in cells (image rows).
    pub height: u32,
    /// Cell edge length in metres per cell.
    pub resolution: f64,
    /// Pose of the bottom-left corner of the map in the map frame (metres, radians).
    pub origin: Pose2,
}

impl MapInfo {
    /// Checks the size limits and that resolution and origin are finite and sensible.
    pub fn new(width: u32, height: u32, resolution: f64, origin: Pose2) -> Result<Self, MapError> {
        let info = Self {
            width,
            height,
            resolution,
            origin,
        };
        info.validate()?;
        Ok(info)
    }

    /// Validates an info that was built by hand or decoded from the wire.
    pub fn validate(&self) -> Result<(), MapError> {
        check_size(self.width as u64, self.height as u64)?;
        if !(self.resolution.is_finite() && self.resolution > 0.0) {
            return Err(MapError::BadResolution(self.resolution));
        }
        if !(self.origin.x.is_finite() && self.origin.y.is_finite() && self.origin.yaw.is_finite())
        {
            return Err(MapError::BadOrigin(format!("{:?}", self.origin)));
        }
        Ok(())
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// True for a map with no cells (never true for a validated map).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Flat row-major index of a cell (image order).
    pub fn index(&self, cell: Cell) -> usize {
        cell.row as usize * self.width as usize + cell.col as usize
    }

    /// Cell of a flat index.
    pub fn cell(&self, index: usize) -> Cell {
        let w = self.width as usize;
        Cell::new((index % w) as u32, (index / w) as u32)
    }

    /// True when the cell lies on the map.
    pub fn contains(&self, cell: Cell) -> bool {
        cell.col < self.width && cell.row < self.height
    }

    /// Centre of a cell in the map frame, metres.
    pub fn cell_to_world(&self, cell: Cell) -> (f64, f64) {
        let mx = (cell.col as f64 + 0.5) * self.resolution;
        let my = ((self.height - 1 - cell.row) as f64 + 0.5) * self.resolution;
        let (s, c) = self.origin.yaw.sin_cos();
        (
            self.origin.x + c * mx - s * my,
            self.origin.y + s * mx + c * my,
        )
    }

    /// The cell containing a world point (metres, map frame), or `None` when it is off the map
    /// or not finite.
    pub fn world_to_cell(&self, x: f64, y: f64) -> Option<Cell> {
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        let (dx, dy) = (x - self.origin.x, y - self.origin.y);
        let (s, c) = self.origin.yaw.sin_cos();
        let mx = (c * dx + s * dy) / self.resolution;
        let my = (-s * dx + c * dy) / self.resolution;
        if mx < 0.0 || my < 0.0 {
            return None;
        }
        let (mx, my) = (mx.floor(), my.floor());
        if mx >= self.width as f64 || my >= self.height as f64 {
            return None;
        }
        Some(Cell::new(mx as u32, self.height - 1 - my as u32))
    }

    /// Heading in the map frame of the step from cell `a` to cell `b` (radians).
    pub fn step_yaw(&self, a: Cell, b: Cell) -> f64 {
        let dx = b.col as f64 - a.col as f64;
        let dy = a.row as f64 - b.row as f64; // rows grow downwards, y grows upwards
        dy.atan2(dx) + self.origin.yaw
    }
}

pub(crate) fn check_size(width: u64, height: u64) -> Result<(), MapError> {
    if width == 0 || height == 0 {
        return Err(MapError::Empty { width, height });
    }
    if width > MAX_SIDE as u64 || height > MAX_SIDE as u64 || width * height > MAX_CELLS {
        return Err(MapError::TooLarge { width, height });
    }
    Ok(())
}

/// Unknown occupancy (as in `nav_msgs/OccupancyGrid`).
pub const UNKNOWN: i8 = -1;

/// An occupancy map: per-cell occupancy probability in percent (0..=100) or [`UNKNOWN`] (-1),
/// stored in image order (row 0 = top). This is what ROS `map_server` produces and what
/// `nav_msgs/OccupancyGrid` carries (in the other row order).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OccupancyMap {
    pub info: MapInfo,
    pub data: Vec<i8>,
}

impl OccupancyMap {
    /// Builds a map from image-order data; checks that the length matches the size.
    pub fn new(info: MapInfo, data: Vec<i8>) -> Result<Self, MapError> {
        info.validate()?;
        if data.len() != info.len() {
            return Err(MapError::DataLength {
                expected: info.len(),
                actual: data.len(),
            });
        }
        Ok(Self { info, data })
    }

    /// Builds a map from `nav_msgs/OccupancyGrid` data (row 0 = bottom row of the map).
    pub fn from_ros_grid(info: MapInfo, data_bottom_up: &[i8]) -> Result<Self, MapError> {
        info.validate()?;
        if data_bottom_up.len() != info.len() {
            return Err(MapError::DataLength {
                expected: info.len(),
                actual: data_bottom_up.len(),
            });
        }
        let w = info.width as usize;
        let mut data = Vec::with_capacity(info.len());
        for row in data_bottom_up.chunks_exact(w).rev() {
            data.extend_from_slice(row);
        }
        Ok(Self { info, data })
    }

    /// Data in `nav_msgs/OccupancyGrid` order (row 0 = bottom row).
    pub fn to_ros_grid(&self) -> Vec<i8> {
        let w = self.info.width as usize;
        let mut out = Vec::with_capacity(self.data.len());
        for row in self.data.chunks_exact(w).rev() {
            out.extend_from_slice(row);
        }
        out
    }

    /// Occupancy of a cell.
    pub fn get(&self, cell: Cell) -> i8 {
        self.data[self.info.index(cell)]
    }
}
