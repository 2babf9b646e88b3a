//! Conversions between wire types and `vitastar_core` types.

use vitastar_core::{
    Cell, Endpoint, GridOptions, MapError, MapInfo, OccupancyMap, PlanError, Pose2,
};

use crate::PROTOCOL_VERSION;
use crate::error::{ErrorCode, ErrorReply};
use crate::guidance::GridOptionsMsg;
use crate::map::{MapInfoMsg, MapMsg};
use crate::plan::{CellMsg, PoseMsg};

impl From<Pose2> for PoseMsg {
    fn from(p: Pose2) -> Self {
        PoseMsg::new(p.x, p.y, p.yaw)
    }
}

impl From<PoseMsg> for Pose2 {
    fn from(p: PoseMsg) -> Self {
        Pose2::new(p.x, p.y, p.yaw)
    }
}

impl From<Cell> for CellMsg {
    fn from(c: Cell) -> Self {
        CellMsg {
            col: c.col,
            row: c.row,
        }
    }
}

impl From<CellMsg> for Cell {
    fn from(c: CellMsg) -> Self {
        Cell::new(c.col, c.row)
    }
}

impl From<MapInfo> for MapInfoMsg {
    fn from(i: MapInfo) -> Self {
        MapInfoMsg {
            width: i.width,
            height: i.height,
            resolution: i.resolution,
            origin: i.origin.into(),
        }
    }
}

impl TryFrom<MapInfoMsg> for MapInfo {
    type Error = MapError;
    fn try_from(i: MapInfoMsg) -> Result<Self, MapError> {
        MapInfo::new(i.width, i.height, i.resolution, i.origin.into())
    }
}

impl From<GridOptions> for GridOptionsMsg {
    fn from(o: GridOptions) -> Self {
        GridOptionsMsg {
            threshold: o.threshold,
            allow_unknown: o.allow_unknown,
            inflation_radius_m: o.inflation_radius_m,
        }
    }
}

impl From<GridOptionsMsg> for GridOptions {
    fn from(o: GridOptionsMsg) -> Self {
        GridOptions {
            threshold: o.threshold,
            allow_unknown: o.allow_unknown,
            inflation_radius_m: o.inflation_radius_m,
        }
    }
}

impl MapMsg {
    /// The wire form of an occupancy map.
    pub fn from_occupancy(
        id: impl Into<String>,
        revision: u64,
        frame_id: impl Into<String>,
        map: &OccupancyMap,
    ) -> Self {
        MapMsg {
            version: PROTOCOL_VERSION,
            id: id.into(),
            revision,
            frame_id: frame_id.into(),
            info: map.info.into(),
            data: map.data.iter().map(|&v| v as u8).collect(),
        }
    }

    /// Validates and converts to an occupancy map (size, resolution, origin, data length and
    /// values are all checked).
    pub fn to_occupancy(&self) -> Result<OccupancyMap, MapError> {
        let info = MapInfo::try_from(self.info)?;
        let data: Vec<i8> = self.data.iter().map(|&v| v as i8).collect();
        if let Some((index, &value)) = data
            .iter()
            .enumerate()
            .find(|&(_, &v)| !(-1..=100).contains(&v))
        {
            return Err(MapError::BadOccupancy { index, value });
        }
        OccupancyMap::new(info, data)
    }
}

/// The error code of a planning error (nav2's codes).
pub fn plan_error_code(e: &PlanError) -> ErrorCode {
    match e {
        PlanError::OutsideMap { which, .. } | PlanError::CellOutsideMap { which, .. } => {
            match which {
                Endpoint::Start => ErrorCode::StartOutsideMap,
                Endpoint::Goal => ErrorCode::GoalOutsideMap,
            }
        }
        PlanError::Occupied { which, .. } => match which {
            Endpoint::Start => ErrorCode::StartOccupied,
            Endpoint::Goal => ErrorCode::GoalOccupied,
        },
        PlanError::GoalOccupiedNoFreeWithinTolerance { .. } => ErrorCode::GoalOccupied,
        PlanError::Unreachable { .. } => ErrorCode::NoValidPath,
        PlanError::ExpansionLimit { .. } => ErrorCode::Timeout,
        PlanError::GuidanceSize { .. } | PlanError::GuidanceValue { .. } => {
            ErrorCode::InferenceFailed
        }
        PlanError::BadParameter(_) => ErrorCode::BadRequest,
        #[allow(unreachable_patterns)]
        _ => ErrorCode::Unknown,
    }
}

impl From<&PlanError> for ErrorReply {
    fn from(e: &PlanError) -> Self {
        ErrorReply::new(plan_error_code(e), e.to_string())
    }
}

impl From<PlanError> for ErrorReply {
    fn from(e: PlanError) -> Self {
        (&e).into()
    }
}

impl From<&MapError> for ErrorReply {
    fn from(e: &MapError) -> Self {
        ErrorReply::new(ErrorCode::BadRequest, format!("invalid map: {e}"))
    }
}

/// The core's search mode of a planner when it runs without guidance: its own exact search for
/// Dijkstra and JPS, A* for the others (A* itself, and the learned planners falling back).
pub fn exact_mode(planner: crate::Planner) -> vitastar_core::Mode<'static> {
    match planner {
        crate::Planner::Dijkstra => vitastar_core::Mode::Dijkstra,
        crate::Planner::Jps => vitastar_core::Mode::Jps,
        _ => vitastar_core::Mode::AStar,
    }
}

/// The wire form of a core plan.
pub fn plan_to_msg(
    plan: &vitastar_core::plan::PathPlan,
    map_id: &str,
    map_revision: u64,
    frame_id: &str,
    planner: crate::plan::Planner,
    start_cell: Cell,
    timings: crate::plan::PlanTimings,
    alpha: Option<f64>,
) -> crate::plan::Plan {
    crate::plan::Plan {
        version: PROTOCOL_VERSION,
        map_id: map_id.into(),
        map_revision,
        frame_id: frame_id.into(),
        planner,
        poses: plan.poses.iter().map(|&p| p.into()).collect(),
        cost: plan.cost,
        length_m: plan.length_m,
        expansions: plan.expansions as u64,
        start_cell: start_cell.into(),
        goal_cell: plan.goal_cell.into(),
        timings,
        search_cost: plan.search_cost,
        alpha,
        fallback: None,
    }
}
