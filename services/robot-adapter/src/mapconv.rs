//! ROS `nav_msgs/OccupancyGrid` → the map map-ingest gets.
//!
//! The grid is checked (size, resolution, origin, data length, values), turned from ROS row
//! order (bottom row first) into image order, thresholded (the paper's eq. 6: a known cell with
//! occupancy p ≥ t is an obstacle, t a parameter), unknown cells are resolved as the profile
//! says, and obstacles are inflated by the robot's footprint radius. The result carries only
//! 0 (free), 100 (obstacle) and, when unknown cells are kept, -1.
//!
//! What goes to map-ingest follows the profile ([`MapPrep`]):
//!
//! | `map.source` | `map.cost_model` | uploaded |
//! |---|---|---|
//! | `map` | `binary` | the occupancy map above, obstacles grown by footprint radius + margin |
//! | `map` | `costmap` | a costmap: the thresholded map's lethal cells (unknown cells as `map.unknown` says) inflated as `costmap_2d` does with the profile's radii ([`crate::profile::Profile::costmap_params`]) |
//! | `costmap` | either | move_base's global costmap as it is: its OccupancyGrid values translated back to `costmap_2d` costs (`vitastar_core::costmap::occupancy_to_cost`: 0 → 0, 1..=98 → 1..=252, 99 → 253, 100 → 254, −1 → 255), partial updates ([`apply_update`]) merged in |

use vitastar_core::costmap::{Costmap, occupancy_to_cost};
use vitastar_core::{GridOptions, MapError, MapInfo, OccupancyMap, Pose2, map::UNKNOWN};
use vitastar_proto::{CostModel, CostmapParams, MapMsg};

use crate::localisation::Quat;
use crate::msg::map_msgs::OccupancyGridUpdate;
use crate::msg::nav_msgs::OccupancyGrid;
use crate::profile::{MapSource, Profile, UnknownCells};

/// Why a ROS map was not forwarded.
#[derive(Debug, thiserror::Error)]
pub enum MapConvError {
    #[error("map origin orientation is not a valid quaternion ({0:?})")]
    BadOrigin([f64; 4]),
    #[error("map frame `{got}` is not the map frame `{want}`")]
    WrongFrame { got: String, want: String },
    #[error("invalid OccupancyGrid: {0}")]
    Map(#[from] MapError),
}

/// The shortest decimal that reads back as the same f32 (0.05f32 → 0.05, not 0.0500000007).
fn f32_to_f64(v: f32) -> f64 {
    format!("{v}").parse().unwrap_or(v as f64)
}

/// A checked occupancy map (image order) from a ROS OccupancyGrid. An empty `frame_id` is taken
/// as the map frame (map_server always sets it, hand-made grids often do not).
pub fn from_ros(grid: &OccupancyGrid, map_frame: &str) -> Result<OccupancyMap, MapConvError> {
    if !grid.header.frame_id.is_empty() && grid.header.frame_id.trim_start_matches('/') != map_frame
    {
        return Err(MapConvError::WrongFrame {
            got: grid.header.frame_id.clone(),
            want: map_frame.into(),
        });
    }
    let o = &grid.info.origin;
    let q = Quat {
        w: o.orientation.w,
        x: o.orientation.x,
        y: o.orientation.y,
        z: o.orientation.z,
    };
    let all_zero = q.w == 0.0 && q.x == 0.0 && q.y == 0.0 && q.z == 0.0;
    let yaw = if all_zero {
        // An all-zero quaternion is what an unset field holds: the identity is meant.
        0.0
    } else {
        q.normalized()
            .ok_or(MapConvError::BadOrigin([q.w, q.x, q.y, q.z]))?
            .yaw()
    };
    let info = MapInfo::new(
        grid.info.width,
        grid.info.height,
        f32_to_f64(grid.info.resolution),
        Pose2::new(o.position.x, o.position.y, yaw),
    )?;
    let map = OccupancyMap::from_ros_grid(info, &grid.data)?;
    if let Some((index, &value)) = map
        .data
        .iter()
        .enumerate()
        .find(|&(_, &v)| !(-1..=100).contains(&v))
    {
        return Err(MapError::BadOccupancy { index, value }.into());
    }
    Ok(map)
}

/// Thresholds, resolves unknown cells and inflates obstacles (see the module docs).
pub fn prepare(
    map: &OccupancyMap,
    threshold: f64,
    unknown: UnknownCells,
    inflation_radius_m: f64,
) -> Result<OccupancyMap, MapError> {
    let opts = GridOptions {
        threshold,
        allow_unknown: unknown != UnknownCells::Occupied,
        inflation_radius_m,
    };
    let grid = vitastar_core::Grid::from_occupancy(map, &opts)?;
    let data = map
        .data
        .iter()
        .zip(grid.free_cells())
        .map(|(&orig, &free)| {
            match (
                orig == UNKNOWN && unknown == UnknownCells::Unknown,
                free != 0,
            ) {
                (true, _) => UNKNOWN,
                (false, true) => 0,
                (false, false) => 100,
            }
        })
        .collect();
    OccupancyMap::new(map.info, data)
}

/// How a ROS map becomes the map uploaded to map-ingest (module docs), from the profile.
#[derive(Clone, Debug, PartialEq)]
pub struct MapPrep {
    pub threshold: f64,
    pub unknown: UnknownCells,
    /// The binary model's inflation radius, metres.
    pub inflation_radius_m: f64,
    /// The costmap model's radii (`None`: the binary model, or a costmap source).
    pub costmap: Option<CostmapParams>,
    pub source: MapSource,
}

impl MapPrep {
    /// The preparation a profile asks for ([`Profile::validate`] has checked its radii: a
    /// profile whose costmap radii are bad gets the binary model here).
    pub fn from_profile(p: &Profile) -> Self {
        let costmap = match (p.map.source, p.map.cost_model) {
            (MapSource::Map, CostModel::Costmap) => p.costmap_params().ok(),
            _ => None,
        };
        Self {
            threshold: p.map.threshold,
            unknown: p.map.unknown,
            inflation_radius_m: p.inflation_radius_m(),
            costmap,
            source: p.map.source,
        }
    }

    /// The map to upload as `id` in frame `frame` for a converted ROS map ([`from_ros`]).
    pub fn to_msg(&self, map: &OccupancyMap, id: &str, frame: &str) -> Result<MapMsg, String> {
        if self.source == MapSource::Costmap {
            return costmap_from_grid_values(map).map(|c| MapMsg::from_costmap(id, 0, frame, &c));
        }
        let Some(params) = &self.costmap else {
            let m = prepare(map, self.threshold, self.unknown, self.inflation_radius_m)
                .map_err(|e| e.to_string())?;
            return Ok(MapMsg::from_occupancy(id, 0, frame, &m));
        };
        // Unknown cells resolved as the profile says (kept ones become NO_INFORMATION), then
        // the lethal cells inflated with the robot's radii.
        let resolved =
            prepare(map, self.threshold, self.unknown, 0.0).map_err(|e| e.to_string())?;
        let opts = GridOptions {
            threshold: 100.0,
            allow_unknown: false,
            inflation_radius_m: 0.0,
        };
        let inflation = params.inflation().map_err(|e| e.message)?;
        let c = Costmap::from_occupancy(&resolved, &opts, &inflation).map_err(|e| e.to_string())?;
        Ok(MapMsg::from_costmap(id, 0, frame, &c))
    }
}

/// The costmap of an OccupancyGrid that `costmap_2d` published (converted to image order by
/// [`from_ros`]): each value translated back to its cost.
pub fn costmap_from_grid_values(map: &OccupancyMap) -> Result<Costmap, String> {
    let costs = map
        .data
        .iter()
        .enumerate()
        .map(|(index, &value)| {
            occupancy_to_cost(value)
                .ok_or_else(|| MapError::BadOccupancy { index, value }.to_string())
        })
        .collect::<Result<Vec<u8>, String>>()?;
    Costmap::new(map.info, costs).map_err(|e| e.to_string())
}

/// Why a costmap update was not applied.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum UpdateError {
    #[error("costmap update before any full costmap")]
    NoCostmap,
    #[error("costmap update frame `{got}` is not the costmap's `{want}`")]
    WrongFrame { got: String, want: String },
    #[error(
        "costmap update of {width} x {height} cells at ({x}, {y}) does not fit the {map_width} x {map_height} costmap"
    )]
    OutOfBounds {
        x: i32,
        y: i32,
        width: u32,
        height: u32,
        map_width: u32,
        map_height: u32,
    },
    #[error("costmap update has {actual} cells, its {width} x {height} window needs {expected}")]
    DataLength {
        width: u32,
        height: u32,
        expected: u64,
        actual: usize,
    },
}

/// Writes a `map_msgs/OccupancyGridUpdate` (costmap_2d's `<costmap>_updates`: a window of
/// `width` × `height` cells whose bottom-left cell is (`x`, `y`) in the grid, data in ROS row
/// order) into the full grid it updates, in place. A window outside the grid, data of the
/// wrong length or another frame is refused, and the grid is left as it was. True when a cell
/// changed (costmap_2d sends windows whose values are often those already there).
pub fn apply_update(
    grid: &mut OccupancyGrid,
    u: &OccupancyGridUpdate,
) -> Result<bool, UpdateError> {
    let (gw, gh) = (grid.info.width, grid.info.height);
    let frame = |f: &str| f.trim_start_matches('/').to_string();
    if !u.header.frame_id.is_empty()
        && !grid.header.frame_id.is_empty()
        && frame(&u.header.frame_id) != frame(&grid.header.frame_id)
    {
        return Err(UpdateError::WrongFrame {
            got: u.header.frame_id.clone(),
            want: grid.header.frame_id.clone(),
        });
    }
    let fits = u.x >= 0
        && u.y >= 0
        && u64::from(u.x as u32) + u64::from(u.width) <= u64::from(gw)
        && u64::from(u.y as u32) + u64::from(u.height) <= u64::from(gh);
    if !fits {
        return Err(UpdateError::OutOfBounds {
            x: u.x,
            y: u.y,
            width: u.width,
            height: u.height,
            map_width: gw,
            map_height: gh,
        });
    }
    let expected = u64::from(u.width) * u64::from(u.height);
    if u.data.len() as u64 != expected || grid.data.len() as u64 != u64::from(gw) * u64::from(gh) {
        return Err(UpdateError::DataLength {
            width: u.width,
            height: u.height,
            expected,
            actual: u.data.len(),
        });
    }
    let (x, y, w) = (u.x as usize, u.y as usize, u.width as usize);
    let mut changed = false;
    for (r, row) in u
        .data
        .chunks_exact(w.max(1))
        .enumerate()
        .take(u.height as usize)
    {
        let at = (y + r) * gw as usize + x;
        let cells = &mut grid.data[at..at + w];
        changed |= cells != row;
        cells.copy_from_slice(row);
    }
    Ok(changed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::geometry_msgs::{Point, Pose, Quaternion};
    use crate::msg::nav_msgs::MapMetaData;

    fn ros_grid(width: u32, height: u32, data: Vec<i8>) -> OccupancyGrid {
        let mut g = OccupancyGrid::default();
        g.header.frame_id = "map".into();
        g.info = MapMetaData {
            resolution: 0.05,
            width,
            height,
            origin: Pose {
                position: Point {
                    x: -1.0,
                    y: 2.0,
                    z: 0.0,
                },
                orientation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                },
            },
            ..Default::default()
        };
        g.data = data;
        g
    }

    #[test]
    fn ros_rows_become_image_rows_and_metadata_carries_over() {
        // ROS order: bottom row first. Bottom row [0, 100, -1], top row [50, 70, 0].
        let g = ros_grid(3, 2, vec![0, 100, -1, 50, 70, 0]);
        let m = from_ros(&g, "map").unwrap();
        assert_eq!(m.data, vec![50, 70, 0, 0, 100, -1]);
        assert_eq!(m.info.resolution, 0.05);
        assert_eq!(
            (m.info.origin.x, m.info.origin.y, m.info.origin.yaw),
            (-1.0, 2.0, 0.0)
        );
        // The bottom-left cell centre is half a cell from the origin.
        let (x, y) = m.info.cell_to_world(vitastar_core::Cell::new(0, 1));
        assert!((x + 0.975).abs() < 1e-12 && (y - 2.025).abs() < 1e-12);
    }

    #[test]
    fn threshold_is_eq6_and_unknown_cells_follow_the_profile() {
        let m = from_ros(&ros_grid(3, 2, vec![0, 100, -1, 64, 65, 0]), "map").unwrap();
        // image order: [64, 65, 0, 0, 100, -1]
        let occ = prepare(&m, 65.0, UnknownCells::Occupied, 0.0).unwrap();
        assert_eq!(occ.data, vec![0, 100, 0, 0, 100, 100]);
        let free = prepare(&m, 65.0, UnknownCells::Free, 0.0).unwrap();
        assert_eq!(free.data, vec![0, 100, 0, 0, 100, 0]);
        let keep = prepare(&m, 65.0, UnknownCells::Unknown, 0.0).unwrap();
        assert_eq!(keep.data, vec![0, 100, 0, 0, 100, -1]);
        let low = prepare(&m, 50.0, UnknownCells::Free, 0.0).unwrap();
        assert_eq!(low.data, vec![100, 100, 0, 0, 100, 0]);
    }

    #[test]
    fn inflation_grows_obstacles_by_the_footprint() {
        let mut data = vec![0i8; 7 * 7];
        data[3 * 7 + 3] = 100;
        let m = from_ros(&ros_grid(7, 7, data), "map").unwrap();
        // 0.1 m at 0.05 m per cell: a disk of radius 2 cells (13 cells).
        let inflated = prepare(&m, 65.0, UnknownCells::Occupied, 0.1).unwrap();
        assert_eq!(inflated.data.iter().filter(|&&v| v == 100).count(), 13);
    }

    #[test]
    fn wrong_data_length_and_bad_values_are_clear_errors() {
        let e = from_ros(&ros_grid(3, 2, vec![0; 5]), "map").unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid OccupancyGrid: occupancy data has 5 cells but the map is 6 cells"
        );
        let e = from_ros(&ros_grid(3, 2, vec![0, 0, 0, 0, 0, 101]), "map").unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid OccupancyGrid: occupancy value 101 at index 2 is outside -1..=100"
        );
        let e = from_ros(&ros_grid(0, 2, vec![]), "map").unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid OccupancyGrid: map has no cells (0 x 2)"
        );
        let mut g = ros_grid(1, 1, vec![0]);
        g.info.resolution = 0.0;
        assert!(matches!(
            from_ros(&g, "map"),
            Err(MapConvError::Map(MapError::BadResolution(_)))
        ));
        g = ros_grid(1, 1, vec![0]);
        g.header.frame_id = "odom".into();
        assert_eq!(
            from_ros(&g, "map").unwrap_err().to_string(),
            "map frame `odom` is not the map frame `map`"
        );
        g = ros_grid(1, 1, vec![0]);
        g.info.origin.orientation.w = f64::NAN;
        assert!(matches!(
            from_ros(&g, "map"),
            Err(MapConvError::BadOrigin(_))
        ));
        // A claimed size of 10^5 x 10^5 is refused before anything is allocated.
        let e = from_ros(&ros_grid(100_000, 100_000, vec![]), "map").unwrap_err();
        assert!(e.to_string().contains("too large"), "{e}");
    }

    #[test]
    fn origin_yaw_comes_from_the_quaternion() {
        let mut g = ros_grid(1, 1, vec![0]);
        let q = Quat::from_yaw(0.5);
        g.info.origin.orientation = Quaternion {
            x: q.x,
            y: q.y,
            z: q.z,
            w: q.w,
        };
        assert!((from_ros(&g, "map").unwrap().info.origin.yaw - 0.5).abs() < 1e-12);
        g.info.origin.orientation = Quaternion::default();
        assert_eq!(from_ros(&g, "map").unwrap().info.origin.yaw, 0.0);
    }

    /// office01 as a ROS map and the cells of two of its rooms: the doors between them are
    /// narrower than 1.4 m (see the CLI's door test), so Spot's binary inflation (0.70 m)
    /// closes them.
    fn office01() -> OccupancyMap {
        let yaml = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../maps/mrpb/office01/map.yaml"
        );
        vitastar_core::mapio::load_map_yaml(yaml).unwrap()
    }
    const ROOMS: (vitastar_core::Cell, vitastar_core::Cell) = (
        vitastar_core::Cell { col: 107, row: 90 },
        vitastar_core::Cell { col: 200, row: 82 },
    );

    /// Plans between the rooms on what the adapter uploads for `robot` (as astar-search does:
    /// the map's own cost model, default parameters).
    fn plan_rooms(msg: &MapMsg) -> Result<vitastar_core::plan::PathPlan, vitastar_core::PlanError> {
        use vitastar_core::{Mode, PlanningMap, Searcher};
        let opts = vitastar_core::plan::PlanOptions::default();
        let grid = GridOptions::default();
        if msg.layer == vitastar_proto::MapLayer::Occupancy {
            let pm = PlanningMap::from_occupancy(&msg.to_occupancy().unwrap(), &grid).unwrap();
            let mut s = Searcher::new(&pm.grid);
            return vitastar_core::plan::plan_cells(
                &pm,
                &mut s,
                ROOMS.0,
                ROOMS.1,
                None,
                Mode::AStar,
                &opts,
            );
        }
        let (costmap, step_costs, pm) =
            vitastar_proto::convert::planning_costmap(msg, &grid, &CostmapParams::default())
                .unwrap();
        let mut s = Searcher::new(&pm.grid);
        let mode = Mode::CostmapAStar {
            costs: costmap.costs(),
            step_costs: &step_costs,
        };
        vitastar_core::plan::plan_cells(&pm, &mut s, ROOMS.0, ROOMS.1, None, mode, &opts)
    }

    #[test]
    fn spot_and_go1_pass_office01_doors_under_their_costmap_profiles() {
        let map = office01();
        for robot in ["spot", "go1"] {
            let profile = Profile::builtin(robot).unwrap();
            assert_eq!(profile.map.cost_model, CostModel::Costmap, "{robot}");
            let prep = MapPrep::from_profile(&profile);
            let params = prep.costmap.unwrap();
            assert_eq!(
                params.inscribed_radius_m,
                profile.footprint_width_m.unwrap() / 2.0
            );
            assert_eq!(params.inflation_radius_m, profile.inflation_radius_m());
            let msg = prep.to_msg(&map, "office01", "map").unwrap();
            assert_eq!(msg.layer, vitastar_proto::MapLayer::Costmap);
            let plan = plan_rooms(&msg).unwrap_or_else(|e| panic!("{robot}: {e}"));
            // Costs near walls make the plan cost more than its octile length.
            assert!(
                plan.cost * 0.05 > plan.length_m,
                "{robot}: {} {}",
                plan.cost,
                plan.length_m
            );
            // The old binary semantics of the same profile close the doors.
            let binary = MapPrep {
                costmap: None,
                ..prep.clone()
            };
            if robot == "spot" {
                let e = plan_rooms(&binary.to_msg(&map, "office01", "map").unwrap()).unwrap_err();
                assert!(
                    matches!(e, vitastar_core::PlanError::Unreachable { .. }),
                    "{e}"
                );
            }
        }
        // A profile asking for the costmap model without a footprint width is refused.
        let text = BUILTIN_SPOT.replace("footprint_width_m: 0.50", "");
        let e = Profile::parse(&text, "t").unwrap_err().to_string();
        assert!(
            e.contains("`map.cost_model` costmap: footprint_width_m is missing"),
            "{e}"
        );
        let text = BUILTIN_SPOT.replace("footprint_width_m: 0.50", "footprint_width_m: 2.0");
        let e = Profile::parse(&text, "t").unwrap_err().to_string();
        assert!(
            e.contains("must not be larger than inflation_radius_m"),
            "{e}"
        );
        // A profile from before cost models keeps the binary semantics.
        let old: String = BUILTIN_SPOT
            .lines()
            .filter(|l| !l.contains("cost_model:") && !l.contains("footprint_width_m"))
            .map(|l| format!("{l}\n"))
            .collect();
        let p = Profile::parse(&old, "old").unwrap();
        assert_eq!(MapPrep::from_profile(&p).costmap, None);
    }

    const BUILTIN_SPOT: &str = vitastar_svc::robots::BUILTIN[0].1;

    #[test]
    fn a_move_base_costmap_is_uploaded_with_its_own_costs_and_updates() {
        // costmap_2d values, ROS order (bottom row first): free, a cost, inscribed, lethal,
        // unknown.
        let mut g = ros_grid(3, 2, vec![0, 50, 99, 100, -1, 0]);
        let mut p = Profile::builtin("go1").unwrap();
        p.map.source = MapSource::Costmap;
        let prep = MapPrep::from_profile(&p);
        assert_eq!(prep.costmap, None);
        let msg = prep
            .to_msg(&from_ros(&g, "map").unwrap(), "go1-map", "map")
            .unwrap();
        assert_eq!(msg.layer, vitastar_proto::MapLayer::Costmap);
        // Image order: top row [100, -1, 0] then bottom row [0, 50, 99], translated back.
        let c50 = occupancy_to_cost(50).unwrap();
        assert_eq!(msg.data, vec![254, 255, 0, 0, c50, 253]);
        // An update of the top-right 2 x 1 window (ROS row 1, from column 1).
        let mut u = OccupancyGridUpdate::default();
        u.header.frame_id = "map".into();
        (u.x, u.y, u.width, u.height, u.data) = (1, 1, 2, 1, vec![0, 100]);
        assert!(apply_update(&mut g, &u).unwrap());
        assert_eq!(g.data, vec![0, 50, 99, 100, 0, 100]);
        assert!(
            !apply_update(&mut g, &u).unwrap(),
            "the same values again change nothing"
        );
        let msg = prep
            .to_msg(&from_ros(&g, "map").unwrap(), "go1-map", "map")
            .unwrap();
        assert_eq!(msg.data, vec![254, 0, 254, 0, c50, 253]);
        // Bad updates are refused and leave the grid as it was.
        let before = g.data.clone();
        u.x = 2;
        assert_eq!(
            apply_update(&mut g, &u).unwrap_err().to_string(),
            "costmap update of 2 x 1 cells at (2, 1) does not fit the 3 x 2 costmap"
        );
        (u.x, u.data) = (1, vec![0]);
        assert_eq!(
            apply_update(&mut g, &u).unwrap_err().to_string(),
            "costmap update has 1 cells, its 2 x 1 window needs 2"
        );
        (u.x, u.y, u.data) = (-1, 0, vec![0, 0]);
        assert!(matches!(
            apply_update(&mut g, &u),
            Err(UpdateError::OutOfBounds { .. })
        ));
        (u.x, u.header.frame_id) = (0, "odom".into());
        assert!(matches!(
            apply_update(&mut g, &u),
            Err(UpdateError::WrongFrame { .. })
        ));
        assert_eq!(g.data, before);
        // A value outside -1..=100 cannot come from costmap_2d.
        let bad = OccupancyMap {
            info: from_ros(&g, "map").unwrap().info,
            data: vec![0, 0, 0, 0, 0, -5],
        };
        assert!(
            costmap_from_grid_values(&bad)
                .unwrap_err()
                .contains("outside -1..=100")
        );
    }
}
