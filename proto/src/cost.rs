//! Cost models of a plan request: what a move costs, and the costmap parameters.
//!
//! | model | what a move costs | cells that cannot be entered |
//! |---|---|---|
//! | [`CostModel::Binary`] | its octile length (1 or √2 cells) | obstacles of the thresholded map, grown by astar-search's `--inflation-radius` |
//! | [`CostModel::Costmap`] | `L · (neutral_cost + cost_factor · c(v)) / neutral_cost`, `c(v)` the `costmap_2d` cost of the cell entered | cost ≥ 253 (inscribed, lethal; unknown unless `--allow-unknown`) |
//!
//! Both are defined once in `vitastar_core` (`search::step_costs` and `costmap`); every planner
//! but JPS plans under both (the guided ones with core's guided costmap search). This module
//! only carries their parameters. A request without a model plans with the map's own: binary on
//! an occupancy map, costmap on a map published as a costmap ([`crate::map::MapLayer`]).
//!
//! On an occupancy map, the costmap model builds the costmap as `costmap_2d`'s inflation layer
//! does from the lethal cells (occupancy ≥ the service's threshold) with the request's radii. On
//! a map that is a costmap already, its costs are kept, and the request's radii inflate its
//! lethal cells further where they give a higher cost (zero radii: the costmap as it is).
//!
//! Parameters, units and defaults ([`CostmapParams`], selector names in brackets):
//!
//! | field | selector | unit | default | bounds |
//! |---|---|---|---|---|
//! | `inscribed_radius_m` | `inscribed_radius` | metres | 0 | 0..=`inflation_radius_m` |
//! | `inflation_radius_m` | `inflation_radius` | metres | 0 | 0..=[`crate::limits::MAX_INFLATION_RADIUS_M`] |
//! | `cost_scaling_factor` | `cost_scaling_factor` | 1/metre | 10 | finite, > 0 |
//! | `neutral_cost` | `neutral_cost` | cost units | 50 | integer 1..=255 |
//! | `cost_factor` | `cost_factor` | — | 3 | 0..=100, steps of 0.001 |
//!
//! The defaults are `costmap_2d`'s `cost_scaling_factor` and ROS `global_planner`'s
//! `neutral_cost` and `cost_factor`, the same as the `vitastar plan` flags'.

use serde::{Deserialize, Serialize};

use vitastar_core::costmap::{DEFAULT_COST_SCALING_FACTOR, InflationParams};
use vitastar_core::search::StepCosts;
use vitastar_core::search::step_costs::{DEFAULT_COST_FACTOR, DEFAULT_NEUTRAL_COST};

use crate::error::{ErrorCode, ErrorReply};
use crate::plan::Planner;

/// What a move costs (see the module docs). Travels as its lower-case name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CostModel {
    /// Octile lengths on the binary grid.
    #[default]
    Binary,
    /// ROS `costmap_2d` costs and `global_planner`'s step costs.
    Costmap,
}

impl CostModel {
    /// The name on the wire and in selectors.
    pub fn as_str(self) -> &'static str {
        match self {
            CostModel::Binary => "binary",
            CostModel::Costmap => "costmap",
        }
    }

    /// True for [`CostModel::Binary`] (serde's `skip_serializing_if`).
    pub fn is_binary(&self) -> bool {
        *self == CostModel::Binary
    }
}

impl std::fmt::Display for CostModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for CostModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "binary" => Ok(CostModel::Binary),
            "costmap" => Ok(CostModel::Costmap),
            _ => Err(format!(
                "parameter `cost_model`: expected binary or costmap, got `{}`",
                crate::limits::quote(s)
            )),
        }
    }
}

/// The parameters of the costmap model (units, defaults and bounds in the module docs). A
/// field absent on the wire takes its default.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CostmapParams {
    /// Radius of the largest circle inside the robot's footprint, metres: cells this close to a
    /// lethal cell cannot be entered (cost 253).
    pub inscribed_radius_m: f64,
    /// Distance from a lethal cell up to which costs decay, metres.
    pub inflation_radius_m: f64,
    /// Decay rate of the cost beyond the inscribed radius, per metre:
    /// `252 · exp(−k · (d − inscribed_radius_m))`.
    pub cost_scaling_factor: f64,
    /// `global_planner`'s `neutral_cost`: the cost of a free cell, 1..=255.
    pub neutral_cost: u32,
    /// `global_planner`'s `cost_factor`: weight of a cell's cost in its step cost.
    pub cost_factor: f64,
}

impl Default for CostmapParams {
    fn default() -> Self {
        Self {
            inscribed_radius_m: 0.0,
            inflation_radius_m: 0.0,
            cost_scaling_factor: DEFAULT_COST_SCALING_FACTOR,
            neutral_cost: DEFAULT_NEUTRAL_COST,
            cost_factor: DEFAULT_COST_FACTOR,
        }
    }
}

impl CostmapParams {
    /// The inflation layer's parameters, checked (radii, their order, the scaling, and the
    /// bound on the inflation radius).
    pub fn inflation(&self) -> Result<InflationParams, ErrorReply> {
        let bad = |m: String| ErrorReply::new(ErrorCode::BadRequest, m);
        let p = InflationParams::new(
            self.inscribed_radius_m,
            self.inflation_radius_m,
            self.cost_scaling_factor,
        )
        .map_err(|e| bad(e.to_string()))?;
        let max = crate::limits::MAX_INFLATION_RADIUS_M;
        if p.inflation_radius_m > max {
            return Err(bad(format!(
                "inflation_radius_m must be at most {max} m, got {}",
                p.inflation_radius_m
            )));
        }
        Ok(p)
    }

    /// The step costs of these parameters (`allow_unknown`: unknown cells are entered as free).
    pub fn step_costs(&self, allow_unknown: bool) -> Result<StepCosts, ErrorReply> {
        StepCosts::new(self.neutral_cost, self.cost_factor, allow_unknown).map_err(|e| {
            let m = e.to_string();
            let m = m.strip_prefix("invalid parameter: ").unwrap_or(&m);
            ErrorReply::new(ErrorCode::BadRequest, m.to_string())
        })
    }

    /// Checks every parameter ([`Self::inflation`], [`Self::step_costs`]).
    pub fn validate(&self) -> Result<(), ErrorReply> {
        self.inflation()?;
        self.step_costs(false)?;
        Ok(())
    }
}

impl Planner {
    /// Why this planner cannot plan under `model`, if it cannot: jump point search needs
    /// uniform octile step costs. (A* and Dijkstra search costmaps exactly; the learned
    /// planners and wastar run the guided costmap search of `vitastar_core::search`.)
    /// Answered with `INVALID_PLANNER`.
    pub fn refuses(self, model: CostModel) -> Option<ErrorReply> {
        match (self, model) {
            (Planner::Jps, CostModel::Costmap) => Some(ErrorReply::new(
                ErrorCode::InvalidPlanner,
                format!(
                    "jps needs uniform octile step costs and cannot plan with cost model {model}; use astar, dijkstra, wastar, vit or cnn"
                ),
            )),
            _ => None,
        }
    }
}
