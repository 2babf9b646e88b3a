//! The step costs of the costmap searches ([`super::Mode::CostmapAStar`],
//! [`super::Mode::CostmapDijkstra`]): ROS `global_planner`'s cost model on `costmap_2d` costs.
//!
//! # The one definition
//! A move from `u` to `v` of length `L` (1 straight, √2 diagonal, in cells) costs
//!
//! `L · (neutral_cost + cost_factor · c(v)) / neutral_cost`
//!
//! cells, where `c(v)` is the costmap value of the cell entered (`costmap_2d` values, see
//! [`crate::costmap`]). A cell of cost ≥ 253 (inscribed, lethal, unknown) cannot be entered;
//! with `allow_unknown` an unknown cell (255) is entered as free space (cost 0). The moves and the
//! corner rule are the search's: a diagonal move needs both orthogonal cells it passes between
//! to be passable. Every step costs at least its length `L` (`c ≥ 0`, `cost_factor ≥ 0`), so
//! the octile distance is an admissible and consistent heuristic, and A* is exactly optimal.
//! The cost of a path is the sum of its steps, in *neutral-cost cell units* (a path through
//! free space costs its octile length).
//!
//! # Exact arithmetic
//! `cost_factor` is taken in thousandths ([`StepCosts::new`] refuses a finer value), so every
//! cell has an integer *weight* `W(c) = 1000 · neutral_cost + (1000 · cost_factor) · c` and a
//! path's cost is `(A + B · √2) / W(0)` with `A` the sum of the weights of the cells entered by
//! straight moves and `B` that of the cells entered by diagonal moves. The searches keep `(A, B)`
//! as integers, as the binary searches keep step counts: equal costs give bit-identical keys.
//! `neutral_cost` is an integer in 1..=255 (ROS `global_planner`'s range) and `cost_factor` is
//! at most [`MAX_COST_FACTOR`], so a weight is below 2²⁵ and the sums of a path of at most 2²⁶
//! steps stay below 2⁵¹, exact in `u64` and in `f64`.

use crate::costmap::{INSCRIBED_INFLATED_OBSTACLE, NO_INFORMATION};
use crate::error::PlanError;
use crate::geometry::{Steps, is_diagonal, steps_len};
use crate::grid::Grid;

/// ROS `global_planner`'s default `neutral_cost`.
pub const DEFAULT_NEUTRAL_COST: u32 = 50;
/// ROS `global_planner`'s default `cost_factor`.
pub const DEFAULT_COST_FACTOR: f64 = 3.0;
/// Largest `neutral_cost` (ROS `global_planner`'s dynamic-reconfigure bound).
pub const MAX_NEUTRAL_COST: u32 = 255;
/// Largest `cost_factor` accepted (ROS `global_planner` allows up to 5).
pub const MAX_COST_FACTOR: f64 = 100.0;
/// Weights are in thousandths of a cost unit.
const MILLI: u64 = 1000;

/// Checked cost-model parameters and the weight of every cost value (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct StepCosts {
    neutral_cost: u32,
    cost_factor: f64,
    allow_unknown: bool,
    /// `W(c)` for each cost value; 0 for a cell that cannot be entered.
    weights: [u32; 256],
}

impl StepCosts {
    /// The cost model of `neutral_cost` (an integer in 1..=255), `cost_factor` (a finite number
    /// in [0, [`MAX_COST_FACTOR`]], in steps of 0.001) and `allow_unknown` (unknown cells are
    /// entered as free space).
    pub fn new(
        neutral_cost: u32,
        cost_factor: f64,
        allow_unknown: bool,
    ) -> Result<Self, PlanError> {
        if !(1..=MAX_NEUTRAL_COST).contains(&neutral_cost) {
            return Err(PlanError::BadParameter(format!(
                "neutral_cost must be an integer in 1..={MAX_NEUTRAL_COST}, got {neutral_cost}"
            )));
        }
        if !(cost_factor.is_finite() && (0.0..=MAX_COST_FACTOR).contains(&cost_factor)) {
            return Err(PlanError::BadParameter(format!(
                "cost_factor must be a finite number in [0, {MAX_COST_FACTOR}], got {cost_factor}"
            )));
        }
        let milli = (cost_factor * MILLI as f64).round();
        if (cost_factor * MILLI as f64 - milli).abs() > 1e-6 {
            return Err(PlanError::BadParameter(format!(
                "cost_factor must be a multiple of 0.001, got {cost_factor}"
            )));
        }
        let (neutral, factor) = (u64::from(neutral_cost) * MILLI, milli as u64);
        let mut weights = [0u32; 256];
        for (c, w) in weights.iter_mut().enumerate() {
            let c = match c as u8 {
                NO_INFORMATION if allow_unknown => 0,
                c if c >= INSCRIBED_INFLATED_OBSTACLE => continue,
                c => u64::from(c),
            };
            // At most 255 000 + 100 000 · 252 < 2^25.
            *w = (neutral + factor * c) as u32;
        }
        Ok(Self {
            neutral_cost,
            cost_factor,
            allow_unknown,
            weights,
        })
    }

    /// ROS `global_planner`'s defaults (neutral cost 50, cost factor 3).
    pub fn ros_default(allow_unknown: bool) -> Self {
        Self::new(DEFAULT_NEUTRAL_COST, DEFAULT_COST_FACTOR, allow_unknown)
            .expect("the defaults are valid")
    }

    pub fn neutral_cost(&self) -> u32 {
        self.neutral_cost
    }

    pub fn cost_factor(&self) -> f64 {
        self.cost_factor
    }

    pub fn allow_unknown(&self) -> bool {
        self.allow_unknown
    }

    /// `W(c)`, the integer weight of entering a cell of cost `c`; 0 when it cannot be entered.
    #[inline(always)]
    pub fn weight(&self, cost: u8) -> u32 {
        self.weights[cost as usize]
    }

    /// True when a cell of cost `c` can be entered.
    #[inline]
    pub fn passable(&self, cost: u8) -> bool {
        self.weight(cost) != 0
    }

    /// `W(0)`, the weight of a free cell: the unit of the costs.
    pub fn unit(&self) -> u64 {
        u64::from(self.weights[0])
    }

    /// The largest weight of a cell that can be entered.
    pub fn max_weight(&self) -> u64 {
        self.weights.iter().copied().max().map_or(0, u64::from)
    }

    /// The cost in neutral-cost cell units of weight sums `(A, B)` (module docs).
    #[inline]
    pub fn cost_of(&self, sums: Steps) -> f64 {
        steps_len(sums) / self.unit() as f64
    }

    /// The binary grid the costmap searches run on: a cell is free when it can be entered.
    /// `costs` is row-major in image order, `width × height` values.
    pub fn passable_grid(&self, width: u32, height: u32, costs: &[u8]) -> Result<Grid, PlanError> {
        let free = costs.iter().map(|&c| u8::from(self.passable(c))).collect();
        Grid::from_free(width, height, free).map_err(|e| PlanError::BadParameter(e.to_string()))
    }

    /// The weight sums `(A, B)` of a path of flat indices on a grid `width` cells wide: its
    /// cells after the first entered by straight and diagonal moves. `None` when a cell of the
    /// path cannot be entered or two consecutive cells are not neighbours.
    pub fn path_sums(&self, costs: &[u8], width: u32, path: &[u32]) -> Option<Steps> {
        let w = i64::from(width);
        let mut sums = (0u64, 0u64);
        for p in path.windows(2) {
            let (a, b) = (i64::from(p[0]), i64::from(p[1]));
            let (dc, dr) = ((a % w - b % w).abs(), (a / w - b / w).abs());
            let weight = u64::from(self.weight(*costs.get(b as usize)?));
            if weight == 0 {
                return None;
            }
            match (dc, dr) {
                (1, 0) | (0, 1) => sums.0 += weight,
                (1, 1) => sums.1 += weight,
                _ => return None,
            }
        }
        Some(sums)
    }

    /// The cost of a path in neutral-cost cell units ([`StepCosts::path_sums`]).
    pub fn path_cost(&self, costs: &[u8], width: u32, path: &[u32]) -> Option<f64> {
        self.path_sums(costs, width, path).map(|s| self.cost_of(s))
    }

    /// `sums` plus the step of move `k` (index into [`crate::geometry::MOVES`]) into a cell of
    /// weight `weight`.
    #[inline(always)]
    pub fn add_step((a, b): Steps, k: usize, weight: u64) -> Steps {
        if is_diagonal(k) {
            (a, b + weight)
        } else {
            (a + weight, b)
        }
    }
}

/// Chebyshev cost model (Neural A*'s: every one of the 8 moves costs 1) of
/// [`super::Mode::ChebyshevAStar`] and [`super::Mode::ChebyshevDijkstra`]: the cost of a path is
/// its number of moves, and the heuristic `max(dx, dy)` is consistent. The moves and the corner
/// rule are the search's.
pub fn chebyshev_cost(path: &[u32]) -> f64 {
    path.len().saturating_sub(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::SQRT2;

    #[test]
    fn weights_follow_the_global_planner_formula() {
        let s = StepCosts::ros_default(false);
        assert_eq!(s.unit(), 50_000);
        assert_eq!(s.weight(0), 50_000);
        assert_eq!(s.weight(10), 50_000 + 3_000 * 10);
        assert_eq!(s.weight(252), 50_000 + 3_000 * 252);
        for c in [253u8, 254, 255] {
            assert_eq!(s.weight(c), 0, "cost {c}");
        }
        assert_eq!(StepCosts::ros_default(true).weight(255), 50_000);
        // A straight step into cost 100 and a diagonal one into free space.
        let cost = s.cost_of((s.weight(100).into(), s.weight(0).into()));
        assert_eq!(cost, (50.0 + 300.0) / 50.0 + SQRT2);
        let t = StepCosts::new(66, 0.55, false).unwrap();
        assert_eq!(t.weight(1), 66_000 + 550);
    }

    #[test]
    fn path_sums_add_the_cells_entered() {
        let s = StepCosts::ros_default(false);
        // 3 wide: 0 -> 1 straight into cost 5, 1 -> 5 diagonal into cost 0.
        let costs = [0u8, 5, 0, 0, 0, 0];
        assert_eq!(s.path_sums(&costs, 3, &[0, 1, 5]), Some((65_000, 50_000)));
        assert_eq!(s.path_sums(&costs, 3, &[0, 2]), None, "not neighbours");
        let blocked = [0u8, 254, 0];
        assert_eq!(s.path_sums(&blocked, 3, &[0, 1]), None, "lethal");
        assert_eq!(chebyshev_cost(&[0, 4, 8]), 2.0);
        assert_eq!(chebyshev_cost(&[]), 0.0);
    }

    #[test]
    fn bad_parameters_give_clear_errors() {
        let msg = |r: Result<StepCosts, PlanError>| r.unwrap_err().to_string();
        assert!(
            msg(StepCosts::new(0, 3.0, false))
                .contains("neutral_cost must be an integer in 1..=255, got 0")
        );
        assert!(msg(StepCosts::new(256, 3.0, false)).contains("got 256"));
        for bad in [-1.0, f64::NAN, f64::INFINITY, 101.0] {
            assert!(
                msg(StepCosts::new(50, bad, false))
                    .contains("cost_factor must be a finite number in [0, 100]"),
                "{bad}"
            );
        }
        assert!(msg(StepCosts::new(50, 0.0001, false)).contains("multiple of 0.001"));
    }
}
