//! Conversions between wire types and `vitastar_core` types.

use vitastar_core::{
    Cell, Endpoint, GridOptions, MapError, MapInfo, OccupancyMap, PlanError, Pose2,
};

use vitastar_core::costmap::Costmap;
use vitastar_core::search::StepCosts;

use crate::PROTOCOL_VERSION;
use crate::cost::{CostModel, CostmapParams};
use crate::error::{ErrorCode, ErrorReply};
use crate::guidance::GridOptionsMsg;
use crate::map::{MapInfoMsg, MapLayer, MapMsg};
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
        let data = map.data.iter().map(|&v| v as u8).collect();
        Self::of_layer(id, revision, frame_id, map.info, data, MapLayer::Occupancy)
    }

    /// The wire form of a costmap ([`MapLayer::Costmap`]: the costs as they are).
    pub fn from_costmap(
        id: impl Into<String>,
        revision: u64,
        frame_id: impl Into<String>,
        map: &Costmap,
    ) -> Self {
        let data = map.costs().to_vec();
        Self::of_layer(id, revision, frame_id, map.info, data, MapLayer::Costmap)
    }

    fn of_layer(
        id: impl Into<String>,
        revision: u64,
        frame_id: impl Into<String>,
        info: MapInfo,
        data: Vec<u8>,
        layer: MapLayer,
    ) -> Self {
        MapMsg {
            version: PROTOCOL_VERSION,
            id: id.into(),
            revision,
            frame_id: frame_id.into(),
            info: info.into(),
            data,
            layer,
        }
    }

    /// Validates the map whatever its layer: an occupancy map as [`MapMsg::to_occupancy`], a
    /// costmap as [`MapMsg::to_costmap`].
    pub fn validate_cells(&self) -> Result<(), MapError> {
        match self.layer {
            MapLayer::Occupancy => self.to_occupancy().map(drop),
            MapLayer::Costmap => self.to_costmap().map(drop),
        }
    }

    /// Validates and converts a costmap (size, resolution, origin and data length; every byte
    /// is a cost). An occupancy map is refused.
    pub fn to_costmap(&self) -> Result<Costmap, MapError> {
        self.check_layer(MapLayer::Costmap)?;
        let info = MapInfo::try_from(self.info)?;
        if self.data.len() != info.len() {
            return Err(MapError::DataLength {
                expected: info.len(),
                actual: self.data.len(),
            });
        }
        Costmap::new(info, self.data.clone()).map_err(|e| match e {
            vitastar_core::costmap::CostmapError::Map(m) => m,
            other => MapError::BadField {
                path: format!("map `{}`", crate::limits::quote(&self.id)),
                field: "data",
                message: other.to_string(),
            },
        })
    }

    /// The occupancy map a binary plan searches on this map: an occupancy map as it is; a
    /// costmap's cells of cost ≥ 253 (inscribed, lethal) as obstacles (100), unknown (255) as
    /// unknown (−1), every other cell free (0).
    pub fn binary_occupancy(&self) -> Result<OccupancyMap, MapError> {
        match self.layer {
            MapLayer::Occupancy => self.to_occupancy(),
            MapLayer::Costmap => {
                let c = self.to_costmap()?;
                let data = c
                    .costs()
                    .iter()
                    .map(|&v| match v {
                        vitastar_core::costmap::NO_INFORMATION => vitastar_core::map::UNKNOWN,
                        v if v >= vitastar_core::costmap::INSCRIBED_INFLATED_OBSTACLE => 100,
                        _ => 0,
                    })
                    .collect();
                OccupancyMap::new(c.info, data)
            }
        }
    }

    fn check_layer(&self, want: MapLayer) -> Result<(), MapError> {
        let what = |l: MapLayer| match l {
            MapLayer::Occupancy => "an occupancy map",
            MapLayer::Costmap => "a costmap",
        };
        if self.layer == want {
            return Ok(());
        }
        Err(MapError::BadField {
            path: format!("map `{}`", crate::limits::quote(&self.id)),
            field: "layer",
            message: format!("the map is {}, not {}", what(self.layer), what(want)),
        })
    }

    /// Validates and converts to an occupancy map (size, resolution, origin, data length and
    /// values are all checked). A costmap is refused.
    pub fn to_occupancy(&self) -> Result<OccupancyMap, MapError> {
        self.check_layer(MapLayer::Occupancy)?;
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
        cost_model: CostModel::Binary,
    }
}

/// The costmap a costmap plan searches on map `msg`: an occupancy map's lethal cells (occupancy
/// ≥ `grid.threshold`; unknown cells lethal unless `grid.allow_unknown`, `grid`'s own inflation
/// plays no part) inflated with `params`' radii, or a costmap's own costs, its lethal cells
/// inflated further by `params`' radii (`vitastar_core::costmap`, "Inflation": the higher cost
/// wins). With the step costs of `params` and the grid of the cells they can enter.
pub fn planning_costmap(
    msg: &MapMsg,
    grid: &GridOptions,
    params: &CostmapParams,
) -> Result<(Costmap, StepCosts, vitastar_core::PlanningMap), ErrorReply> {
    let inflation = params.inflation()?;
    let step_costs = params.step_costs(grid.allow_unknown)?;
    let bad = |e: vitastar_core::costmap::CostmapError| {
        ErrorReply::new(ErrorCode::BadRequest, format!("invalid map: {e}"))
    };
    let costmap = match msg.layer {
        MapLayer::Occupancy => {
            let occ = msg.to_occupancy().map_err(|e| ErrorReply::from(&e))?;
            Costmap::from_occupancy(&occ, grid, &inflation).map_err(bad)?
        }
        MapLayer::Costmap => {
            let own = msg.to_costmap().map_err(|e| ErrorReply::from(&e))?;
            own.inflate(&inflation).map_err(bad)?
        }
    };
    let info = costmap.info;
    let passable = step_costs
        .passable_grid(info.width, info.height, costmap.costs())
        .map_err(ErrorReply::from)?;
    Ok((
        costmap,
        step_costs,
        vitastar_core::PlanningMap {
            info,
            grid: passable,
        },
    ))
}
