//! From a plan to what the navigation stack gets: forward-facing path poses (for the published
//! `nav_msgs/Path`) and the waypoints sent to move_base one after the other.
//!
//! Heading of pose i is the direction of travel `atan2(y[i+1] - y[i], x[i+1] - x[i])` (what
//! ROS global_planner's orientation filter does in its FORWARD mode); the last pose keeps the
//! plan's final heading (the goal's yaw when the goal had one). Repeated points are merged so
//! that no heading comes from a zero-length step.

use vitastar_core::Pose2;

/// Two points closer than this (metres) are the same point.
const SAME_POINT_M: f64 = 1e-9;

/// The plan's points with forward-facing headings. `final_yaw` is the heading of the last pose.
pub fn forward_headings(points: &[Pose2], final_yaw: f64) -> Vec<Pose2> {
    let mut pts: Vec<Pose2> = Vec::with_capacity(points.len());
    for p in points {
        if pts
            .last()
            .is_none_or(|q| (p.x - q.x).hypot(p.y - q.y) > SAME_POINT_M)
        {
            pts.push(*p);
        }
    }
    let n = pts.len();
    for i in 0..n {
        pts[i].yaw = if i + 1 < n {
            (pts[i + 1].y - pts[i].y).atan2(pts[i + 1].x - pts[i].x)
        } else {
            final_yaw
        };
    }
    pts
}

/// The waypoints along a forward-headed path: the first path vertex at least `spacing_m` of
/// arc length past the previous waypoint (the first one measured from the start), and always
/// the last vertex. Waypoints are path vertices (cell centres the planner found free), never
/// interpolated points; each keeps that vertex's heading. The start itself is not a waypoint
/// unless the path has a single point.
pub fn waypoints(path: &[Pose2], spacing_m: f64) -> Vec<Pose2> {
    let mut out = Vec::new();
    let Some(last) = path.last() else {
        return out;
    };
    let mut since = 0.0;
    for i in 1..path.len() {
        since += (path[i].x - path[i - 1].x).hypot(path[i].y - path[i - 1].y);
        if i + 1 == path.len() {
            break;
        }
        if since >= spacing_m - 1e-9 {
            out.push(path[i]);
            since = 0.0;
        }
    }
    out.push(*last);
    out
}

/// Length of a polyline, metres.
pub fn length(path: &[Pose2]) -> f64 {
    path.windows(2)
        .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    fn p(x: f64, y: f64) -> Pose2 {
        Pose2::new(x, y, 0.0)
    }

    #[test]
    fn headings_follow_the_direction_of_travel() {
        // The example of the notes: the paper's acos formula gives 45°, 45°, 0° here.
        let path = forward_headings(&[p(1.0, 0.0), p(1.0, 1.0), p(0.0, 1.0), p(0.0, 2.0)], 0.25);
        let yaws: Vec<f64> = path.iter().map(|q| q.yaw).collect();
        assert_eq!(yaws, vec![FRAC_PI_2, PI, FRAC_PI_2, 0.25]);
        let diag = forward_headings(&[p(0.0, 0.0), p(1.0, -1.0)], 0.0);
        assert!((diag[0].yaw + FRAC_PI_4).abs() < 1e-12);
    }

    #[test]
    fn duplicate_points_are_merged_before_headings() {
        let path = forward_headings(&[p(0.0, 0.0), p(0.0, 0.0), p(0.0, 1.0), p(0.0, 1.0)], 1.0);
        assert_eq!(path.len(), 2);
        assert_eq!(path[0].yaw, FRAC_PI_2);
        assert_eq!(path[1].yaw, 1.0);
    }

    #[test]
    fn waypoints_are_spaced_vertices_and_end_at_the_goal() {
        // 0.1 m steps along x, 2.05 m long.
        let pts: Vec<Pose2> = (0..=20)
            .map(|i| p(i as f64 * 0.1, 0.0))
            .chain([p(2.05, 0.0)])
            .collect();
        let path = forward_headings(&pts, FRAC_PI_2);
        let wps = waypoints(&path, 0.5);
        let xs: Vec<f64> = wps.iter().map(|w| (w.x * 100.0).round() / 100.0).collect();
        assert_eq!(xs, vec![0.5, 1.0, 1.5, 2.0, 2.05]);
        assert!(wps[..4].iter().all(|w| w.yaw == 0.0));
        assert_eq!(wps[4].yaw, FRAC_PI_2);
        // A spacing longer than the path gives the goal alone; one point gives itself.
        assert_eq!(waypoints(&path, 10.0).len(), 1);
        assert_eq!(waypoints(&[p(3.0, 4.0)], 1.0), vec![p(3.0, 4.0)]);
        assert!(waypoints(&[], 1.0).is_empty());
    }

    #[test]
    fn waypoint_headings_face_forward_around_corners() {
        let pts = [
            p(0.0, 0.0),
            p(1.0, 0.0),
            p(2.0, 0.0),
            p(2.0, 1.0),
            p(2.0, 2.0),
        ];
        let wps = waypoints(&forward_headings(&pts, 0.0), 1.0);
        let got: Vec<(f64, f64, f64)> = wps.iter().map(|w| (w.x, w.y, w.yaw)).collect();
        assert_eq!(
            got,
            vec![
                (1.0, 0.0, 0.0),
                (2.0, 0.0, FRAC_PI_2),
                (2.0, 1.0, FRAC_PI_2),
                (2.0, 2.0, 0.0)
            ]
        );
        assert_eq!(length(&pts), 4.0);
    }
}
