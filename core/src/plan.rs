//! Planning queries in world coordinates: checks, goal tolerance, the search, and poses with
//! headings.
//!
//! - Start and goal are poses in the map frame (metres, radians). Off-map or blocked ends give a
//!   typed [`PlanError`].
//! - `tolerance_m` (as nav2's `tolerance`, default 0): when the goal cell is blocked, the nearest
//!   free cell within this distance (between cell centres) becomes the goal.
//! - Poses: one per path cell at the cell centre, except the last, which is the requested goal
//!   position when the goal was not moved by the tolerance. Each pose faces along the path: its
//!   yaw is the direction of the segment to the next pose. The last pose keeps the requested goal
//!   yaw. A one-cell path (start and goal in the same cell) is the goal pose alone.
//! - The search's path is shortened ([`crate::path::shorten`], lookahead
//!   [`PlanOptions::shorten_window`] path cells; 0 turns it off) before the poses are made: the
//!   guided searches' paths lose the excess length that is local; an optimal path (A*,
//!   Dijkstra) is left as it is. [`PathPlan::search_cost`] keeps the search's own length.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::error::{Endpoint, PlanError, check_on_map};
use crate::grid::PlanningMap;
use crate::map::{Cell, MapInfo, Pose2};
use crate::path::orient;
use crate::path::shorten::{DEFAULT_WINDOW, shorten_after};
use crate::search::{Mode, NoObserver, SearchParams, Searcher};

/// Options of a planning query.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanOptions {
    /// Goal tolerance in metres (see the module docs). Default 0.
    pub tolerance_m: f64,
    /// Expansion limit of the search; `None` for none.
    pub max_expansions: Option<usize>,
    /// Lookahead of the path shortening, in path cells; 0 (or 1) turns it off. Default
    /// [`DEFAULT_WINDOW`] (64).
    #[serde(default = "default_shorten_window")]
    pub shorten_window: usize,
}

fn default_shorten_window() -> usize {
    DEFAULT_WINDOW
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            tolerance_m: 0.0,
            max_expansions: None,
            shorten_window: DEFAULT_WINDOW,
        }
    }
}

/// A planned path in cells and map-frame poses (the wire form is `vitastar_proto::Plan`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathPlan {
    /// Path cells in image pixel coordinates, start first.
    pub cells: Vec<Cell>,
    /// Poses in the map frame (see the module docs for positions and headings).
    pub poses: Vec<Pose2>,
    /// Octile length of the cell path, in cells (after the shortening); in the costmap and
    /// Chebyshev modes the path's cost under their model ([`crate::search`]).
    pub cost: f64,
    /// The search's own cost of its path ([`crate::search::SearchOutput::cost`], before the
    /// shortening).
    #[serde(default)]
    pub search_cost: f64,
    /// Length of the pose sequence in metres.
    pub length_m: f64,
    /// Number of expanded cells (jump points for JPS).
    pub expansions: usize,
    /// Cells the jump scans stepped onto (JPS only; 0 otherwise).
    #[serde(default)]
    pub scanned: usize,
    /// Expanded cells as flat image-order indices, in expansion order (the search area).
    pub closed: Vec<u32>,
    /// Time spent in the search itself.
    pub search_time: Duration,
    /// Time spent shortening the path.
    #[serde(default)]
    pub shorten_time: Duration,
    /// The goal cell actually planned to (differs from the requested one after snapping).
    pub goal_cell: Cell,
    /// True when the goal was moved to a free cell by the tolerance.
    pub goal_snapped: bool,
}

/// Checks that a world position lies on the map and returns its cell.
pub fn locate(info: &MapInfo, which: Endpoint, pose: Pose2) -> Result<Cell, PlanError> {
    if !(pose.x.is_finite() && pose.y.is_finite() && pose.yaw.is_finite()) {
        return Err(PlanError::BadParameter(format!(
            "{which} pose must be finite, got ({}, {}, {})",
            pose.x, pose.y, pose.yaw
        )));
    }
    info.world_to_cell(pose.x, pose.y)
        .ok_or(PlanError::OutsideMap {
            which,
            x: pose.x,
            y: pose.y,
        })
}

/// Plans between two world poses on a map (see the module docs).
pub fn plan_world(
    map: &PlanningMap,
    searcher: &mut Searcher,
    start: Pose2,
    goal: Pose2,
    mode: Mode<'_>,
    opts: &PlanOptions,
) -> Result<PathPlan, PlanError> {
    let s = locate(&map.info, Endpoint::Start, start)?;
    let g = locate(&map.info, Endpoint::Goal, goal)?;
    plan_cells(map, searcher, s, g, Some(goal), mode, opts)
}

/// Plans between two cells. `goal_pose`, when given, sets the last pose (position unless the
/// goal was snapped, and yaw); otherwise the last pose is the goal cell centre facing along the
/// last segment.
pub fn plan_cells(
    map: &PlanningMap,
    searcher: &mut Searcher,
    start: Cell,
    goal: Cell,
    goal_pose: Option<Pose2>,
    mode: Mode<'_>,
    opts: &PlanOptions,
) -> Result<PathPlan, PlanError> {
    let info = &map.info;
    for (which, cell) in [(Endpoint::Start, start), (Endpoint::Goal, goal)] {
        check_on_map(which, cell, info.width, info.height)?;
    }
    if !(opts.tolerance_m.is_finite() && opts.tolerance_m >= 0.0) {
        return Err(PlanError::BadParameter(format!(
            "tolerance must be a finite number of metres >= 0, got {}",
            opts.tolerance_m
        )));
    }
    map.grid.check_endpoint(Endpoint::Start, start)?;
    let (goal_cell, snapped) = resolve_goal(map, goal, opts.tolerance_m)?;
    let params = SearchParams {
        max_expansions: opts.max_expansions,
    };
    let out = searcher.search(start, goal_cell, mode, &params, &mut NoObserver)?;
    if !out.found {
        return Err(match opts.max_expansions {
            Some(limit) if out.expansions >= limit => PlanError::ExpansionLimit {
                expansions: out.expansions,
                limit,
            },
            _ => PlanError::Unreachable {
                start,
                goal: goal_cell,
            },
        });
    }
    let t0 = std::time::Instant::now();
    // A window below 2, or an exact search, leaves the search's path as it is.
    let short = shorten_after(&map.grid, &mode, &out.path, opts.shorten_window);
    let shorten_time = t0.elapsed();
    let cells: Vec<Cell> = short.path.iter().map(|&i| info.cell(i as usize)).collect();
    let mut positions: Vec<(f64, f64)> = cells.iter().map(|&c| info.cell_to_world(c)).collect();
    let goal_yaw = match goal_pose {
        Some(p) => {
            if !snapped {
                *positions.last_mut().unwrap() = (p.x, p.y);
            }
            Some(p.yaw)
        }
        None => None,
    };
    let poses = orient(&positions, goal_yaw);
    let length_m = positions
        .windows(2)
        .map(|w| ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt())
        .sum();
    Ok(PathPlan {
        cells,
        poses,
        // The Chebyshev modes cost paths their own way (and are not shortened); the shortening
        // of the costmap modes costs its path as they do.
        cost: if mode.costs_octile_length() || mode.costmap().is_some() {
            short.cost
        } else {
            out.cost
        },
        search_cost: out.cost,
        length_m,
        expansions: out.expansions,
        scanned: out.scanned,
        closed: out.closed,
        search_time: out.time,
        shorten_time,
        goal_cell,
        goal_snapped: snapped,
    })
}

/// The goal cell a query plans to: the goal itself when free, else the nearest free cell within
/// `tolerance_m` (see the module docs). Returns the cell and whether it was moved.
pub fn resolve_goal(
    map: &PlanningMap,
    goal: Cell,
    tolerance_m: f64,
) -> Result<(Cell, bool), PlanError> {
    check_on_map(Endpoint::Goal, goal, map.info.width, map.info.height)?;
    if map.grid.is_free(goal) {
        return Ok((goal, false));
    }
    if !(tolerance_m.is_finite() && tolerance_m > 0.0) {
        return Err(PlanError::Occupied {
            which: Endpoint::Goal,
            cell: goal,
        });
    }
    map.grid
        .nearest_free(goal, tolerance_m / map.info.resolution)
        .map(|c| (c, true))
        .ok_or(PlanError::GoalOccupiedNoFreeWithinTolerance {
            cell: goal,
            tolerance_m,
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;

    /// An open 30 × 12 map and a guidance map that is low on diagonal bands (row + col / 4 a
    /// multiple of 4): the guided search zigzags along them and its path is longer than the
    /// straight one along row 3.
    fn setup() -> (PlanningMap, Vec<f32>) {
        let (w, h) = (30u32, 12u32);
        let info = MapInfo::new(w, h, 0.05, Pose2::new(0.0, 0.0, 0.0)).unwrap();
        let grid = Grid::from_fn(w, h, |_| true).unwrap();
        let cost = (0..w * h)
            .map(|i| {
                if (i / w + (i % w) / 4) % 4 == 0 {
                    0.02
                } else {
                    1.0
                }
            })
            .collect();
        (PlanningMap { info, grid }, cost)
    }

    #[test]
    fn plans_are_shortened_by_default_and_not_when_turned_off() {
        let (map, cost) = setup();
        let mut searcher = Searcher::new(&map.grid);
        let (s, g) = (Cell::new(0, 3), Cell::new(29, 3));
        let mode = Mode::Guided {
            cost: &cost,
            alpha: 0.5,
        };
        let on = plan_cells(
            &map,
            &mut searcher,
            s,
            g,
            None,
            mode,
            &PlanOptions::default(),
        )
        .unwrap();
        let off_opts = PlanOptions {
            shorten_window: 0,
            ..PlanOptions::default()
        };
        let off = plan_cells(&map, &mut searcher, s, g, None, mode, &off_opts).unwrap();
        // The same search either way; only the path differs.
        assert_eq!(on.expansions, off.expansions);
        assert_eq!(on.search_cost, off.search_cost);
        assert_eq!(off.cost, off.search_cost);
        assert!(
            off.cost > 29.0 + 1e-9,
            "the guided path should detour, cost {}",
            off.cost
        );
        assert!(on.cost < off.cost - 1e-9, "{} vs {}", on.cost, off.cost);
        assert!(on.cost >= 29.0 - 1e-9);
        assert_eq!(on.cells.first(), Some(&s));
        assert_eq!(on.cells.last(), Some(&g));
        assert_eq!(on.poses.len(), on.cells.len());
        let idx: Vec<u32> = on.cells.iter().map(|&c| map.grid.index(c) as u32).collect();
        crate::path::validate_path(&map.grid, &idx, s, g).unwrap();
        // A* paths are optimal and come back as they are.
        let a = plan_cells(
            &map,
            &mut searcher,
            s,
            g,
            None,
            Mode::AStar,
            &PlanOptions::default(),
        )
        .unwrap();
        assert_eq!(a.cost, a.search_cost);
        assert!((a.cost - 29.0).abs() < 1e-9);
    }
}
