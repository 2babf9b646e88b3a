//! ROS `nav_msgs/OccupancyGrid` → the map map-ingest gets.
//!
//! The grid is checked (size, resolution, origin, data length, values), turned from ROS row
//! order (bottom row first) into image order, thresholded (the paper's eq. 6: a known cell with
//! occupancy p ≥ t is an obstacle, t a parameter), unknown cells are resolved as the profile
//! says, and obstacles are inflated by the robot's footprint radius. The result carries only
//! 0 (free), 100 (obstacle) and, when unknown cells are kept, -1.

use vitastar_core::{GridOptions, MapError, MapInfo, OccupancyMap, Pose2, map::UNKNOWN};

use crate::localisation::Quat;
use crate::msg::nav_msgs::OccupancyGrid;
use crate::profile::UnknownCells;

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
}
