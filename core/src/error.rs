//! Typed errors of the core library. Messages are lower-case, without a trailing period.

use crate::geometry::Cell;

/// Errors while reading, validating or converting a map.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("invalid map yaml {path}: {message}")]
    Yaml { path: String, message: String },
    #[error("map yaml {path} is missing the required field `{field}`")]
    MissingField { path: String, field: &'static str },
    #[error("invalid value for `{field}` in {path}: {message}")]
    BadField {
        path: String,
        field: &'static str,
        message: String,
    },
    #[error("invalid image {path}: {message}")]
    Image { path: String, message: String },
    #[error("unsupported image format for {path}: {message}")]
    UnsupportedImage { path: String, message: String },
    #[error("map has no cells ({width} x {height})")]
    Empty { width: u64, height: u64 },
    #[error(
        "map of {width} x {height} cells is too large (limits: {max_side} cells a side, {max_cells} cells in all)",
        max_side = crate::geometry::MAX_SIDE,
        max_cells = crate::geometry::MAX_CELLS
    )]
    TooLarge { width: u64, height: u64 },
    #[error("resolution must be a finite number of metres per cell > 0, got {0}")]
    BadResolution(f64),
    #[error("origin must be finite, got {0}")]
    BadOrigin(String),
    #[error("occupancy data has {actual} cells but the map is {expected} cells")]
    DataLength { expected: usize, actual: usize },
    #[error("occupancy value {value} at index {index} is outside -1..=100")]
    BadOccupancy { index: usize, value: i8 },
    #[error("threshold must be in 0..=100 percent, got {0}")]
    BadThreshold(f64),
    #[error("inflation radius must be a finite number of metres >= 0, got {0}")]
    BadInflation(f64),
}

/// Which end of a query a [`PlanError`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Endpoint {
    Start,
    Goal,
}

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Endpoint::Start => "start",
            Endpoint::Goal => "goal",
        })
    }
}

/// Checks that an endpoint of a query lies on a `width` × `height` map
/// ([`PlanError::CellOutsideMap`] otherwise). [`crate::Grid::check_endpoint`] adds the free-cell
/// check; every planner checks its ends with these two.
pub fn check_on_map(which: Endpoint, cell: Cell, width: u32, height: u32) -> Result<(), PlanError> {
    if cell.col >= width || cell.row >= height {
        return Err(PlanError::CellOutsideMap {
            which,
            cell,
            width,
            height,
        });
    }
    Ok(())
}

/// Errors of a planning query. The variants mirror nav2's planner failure taxonomy.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("{which} ({x:.3}, {y:.3}) m is outside the map")]
    OutsideMap { which: Endpoint, x: f64, y: f64 },
    #[error("{which} cell {cell} is outside the {width} x {height} map")]
    CellOutsideMap {
        which: Endpoint,
        cell: Cell,
        width: u32,
        height: u32,
    },
    #[error("{which} cell {cell} is inside an obstacle")]
    Occupied { which: Endpoint, cell: Cell },
    #[error(
        "goal cell {cell} is inside an obstacle and no free cell lies within the tolerance of {tolerance_m} m"
    )]
    GoalOccupiedNoFreeWithinTolerance { cell: Cell, tolerance_m: f64 },
    #[error("no path from {start} to {goal}: the goal is not reachable from the start")]
    Unreachable { start: Cell, goal: Cell },
    #[error(
        "search stopped after {expansions} expansions (limit {limit}) without reaching the goal"
    )]
    ExpansionLimit { expansions: usize, limit: usize },
    #[error("guidance map has {actual} cells but the map has {expected}")]
    GuidanceSize { expected: usize, actual: usize },
    #[error("guidance value {value} at cell index {index} is not a finite number in (0, 1]")]
    GuidanceValue { index: usize, value: f32 },
    #[error("invalid parameter: {0}")]
    BadParameter(String),
}
