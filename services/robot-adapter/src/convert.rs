//! Between ROS messages and the adapter's own types. Pure functions (the message structs are
//! plain data; no ROS runtime is involved).

use vitastar_core::Pose2;
use vitastar_proto::{ErrorCode, ErrorReply, PoseSpec};

use crate::localisation::{Pose3, Quat, RigidSample};
use crate::msg::{
    actionlib_msgs, geometry_msgs, move_base_msgs, nav_msgs, phasespace, phasespace_msgs, std_msgs,
    tf2_msgs,
};

/// ROS time.
pub type Time = rosrust::Time;

fn quat(q: &geometry_msgs::Quaternion) -> Quat {
    Quat {
        w: q.w,
        x: q.x,
        y: q.y,
        z: q.z,
    }
}

fn ros_quat(yaw: f64) -> geometry_msgs::Quaternion {
    let q = Quat::from_yaw(yaw);
    geometry_msgs::Quaternion {
        x: q.x,
        y: q.y,
        z: q.z,
        w: q.w,
    }
}

/// A planar pose as a ROS pose (z = 0, rotation about z only).
pub fn ros_pose(p: Pose2) -> geometry_msgs::Pose {
    geometry_msgs::Pose {
        position: geometry_msgs::Point {
            x: p.x,
            y: p.y,
            z: 0.0,
        },
        orientation: ros_quat(p.yaw),
    }
}

fn header(frame: &str, stamp: Time) -> std_msgs::Header {
    std_msgs::Header {
        seq: 0,
        stamp,
        frame_id: frame.into(),
    }
}

/// A goal from the adapter's goal topic (RViz "2D Nav Goal" with the shipped RViz config;
/// default `/vit_astar/goal`). The frame must be the map frame
/// (an empty frame is taken as the map frame). A zero quaternion (an unset orientation) means
/// "no heading requested"; any other quaternion must be finite and is normalised.
pub fn goal_from_ros(
    msg: &geometry_msgs::PoseStamped,
    map_frame: &str,
) -> Result<PoseSpec, ErrorReply> {
    let frame = msg.header.frame_id.trim_start_matches('/');
    if !frame.is_empty() && frame != map_frame {
        return Err(ErrorReply::new(
            ErrorCode::TfError,
            format!(
                "goal frame `{}` is not the map frame `{map_frame}` (no transforms are applied)",
                msg.header.frame_id
            ),
        ));
    }
    let p = &msg.pose.position;
    if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
        return Err(ErrorReply::new(
            ErrorCode::BadRequest,
            format!("goal position ({}, {}, {}) is not finite", p.x, p.y, p.z),
        ));
    }
    let q = quat(&msg.pose.orientation);
    let yaw = if q.w == 0.0 && q.x == 0.0 && q.y == 0.0 && q.z == 0.0 {
        None
    } else {
        let n = q.normalized().ok_or_else(|| {
            ErrorReply::new(
                ErrorCode::BadRequest,
                format!("goal orientation {q:?} is not a valid quaternion"),
            )
        })?;
        Some(n.yaw())
    };
    Ok(PoseSpec::new(p.x, p.y, yaw))
}

/// One PhaseSpace rigid body (both packages carry the same fields).
macro_rules! rigid_sample {
    ($r:expr) => {
        RigidSample {
            id: $r.id,
            cond: $r.cond,
            position: [$r.x as f64, $r.y as f64, $r.z as f64],
            orientation: Quat {
                w: $r.qw as f64,
                x: $r.qx as f64,
                y: $r.qy as f64,
                z: $r.qz as f64,
            },
        }
    };
}

/// The rigid bodies of a `phasespace/Rigids` message (PhaseSpace's example node).
pub fn sdk_rigids(msg: &phasespace::Rigids) -> Vec<RigidSample> {
    msg.rigids.iter().map(|r| rigid_sample!(r)).collect()
}

/// The rigid bodies of a `phasespace_msgs/Rigids` message.
pub fn rigids(msg: &phasespace_msgs::Rigids) -> Vec<RigidSample> {
    msg.rigids.iter().map(|r| rigid_sample!(r)).collect()
}

/// Seconds from `stamp` to the wall-clock time `now_ns` (nanoseconds since the Unix epoch);
/// `None` for a zero stamp (not set by the sender).
pub fn stamp_age_s(stamp: Time, now_ns: u64) -> Option<f64> {
    let ns = stamp.nanos();
    (ns != 0).then_some((now_ns as f64 - ns as f64) * 1e-9)
}

/// The transform `parent → child` among the transforms of a `tf2_msgs/TFMessage` (a direct
/// transform between the two frames; chains are not composed), with its stamp. Frame names
/// compare without a leading slash.
pub fn tf_lookup(msg: &tf2_msgs::TFMessage, parent: &str, child: &str) -> Option<(Pose3, Time)> {
    let name = |f: &str| f.trim_start_matches('/').to_string();
    msg.transforms
        .iter()
        .rev()
        .find(|t| name(&t.header.frame_id) == parent && name(&t.child_frame_id) == child)
        .map(|t| {
            let v = &t.transform.translation;
            (
                Pose3 {
                    position: [v.x, v.y, v.z],
                    orientation: quat(&t.transform.rotation),
                },
                t.header.stamp,
            )
        })
}

/// One transform `parent → child` as a `tf2_msgs/TFMessage` (what amcl broadcasts for
/// `map → odom`).
pub fn tf_message(parent: &str, child: &str, t: Pose3, stamp: Time) -> tf2_msgs::TFMessage {
    let [x, y, z] = t.position;
    let q = t.orientation;
    tf2_msgs::TFMessage {
        transforms: vec![geometry_msgs::TransformStamped {
            header: header(parent.trim_start_matches('/'), stamp),
            child_frame_id: child.trim_start_matches('/').into(),
            transform: geometry_msgs::Transform {
                translation: geometry_msgs::Vector3 { x, y, z },
                rotation: geometry_msgs::Quaternion {
                    x: q.x,
                    y: q.y,
                    z: q.z,
                    w: q.w,
                },
            },
        }],
    }
}

/// The pose of a `geometry_msgs/PoseStamped` tracker message.
pub fn pose3(msg: &geometry_msgs::PoseStamped) -> Pose3 {
    let p = &msg.pose.position;
    Pose3 {
        position: [p.x, p.y, p.z],
        orientation: quat(&msg.pose.orientation),
    }
}

/// The published plan: every pose stamped and in the map frame.
pub fn path_msg(frame: &str, poses: &[Pose2], stamp: Time) -> nav_msgs::Path {
    nav_msgs::Path {
        header: header(frame, stamp),
        poses: poses
            .iter()
            .enumerate()
            .map(|(i, p)| geometry_msgs::PoseStamped {
                header: std_msgs::Header {
                    seq: i as u32,
                    stamp,
                    frame_id: frame.into(),
                },
                pose: ros_pose(*p),
            })
            .collect(),
    }
}

/// A move_base action goal for one waypoint.
pub fn action_goal(
    id: &str,
    frame: &str,
    pose: Pose2,
    stamp: Time,
) -> move_base_msgs::MoveBaseActionGoal {
    move_base_msgs::MoveBaseActionGoal {
        header: header("", stamp),
        goal_id: actionlib_msgs::GoalID {
            stamp,
            id: id.into(),
        },
        goal: move_base_msgs::MoveBaseGoal {
            target_pose: geometry_msgs::PoseStamped {
                header: header(frame, stamp),
                pose: ros_pose(pose),
            },
        },
    }
}

/// Cancels one action goal by id.
pub fn cancel(id: &str) -> actionlib_msgs::GoalID {
    actionlib_msgs::GoalID {
        stamp: Time::default(),
        id: id.into(),
    }
}

/// A zero velocity command.
pub fn zero_twist() -> geometry_msgs::Twist {
    geometry_msgs::Twist::default()
}

/// Standard deviations of a motion-capture pose: 5 mm in position, 0.01 rad in heading.
const POS_VAR: f64 = 0.005 * 0.005;
const YAW_VAR: f64 = 0.01 * 0.01;

/// The robot pose for the navigation stack (what amcl publishes on `/amcl_pose`).
pub fn pose_with_covariance(
    frame: &str,
    pose: Pose2,
    stamp: Time,
) -> geometry_msgs::PoseWithCovarianceStamped {
    let mut covariance = [0.0; 36];
    covariance[0] = POS_VAR; // x
    covariance[7] = POS_VAR; // y
    covariance[14] = POS_VAR; // z
    covariance[21] = YAW_VAR; // roll
    covariance[28] = YAW_VAR; // pitch
    covariance[35] = YAW_VAR; // yaw
    geometry_msgs::PoseWithCovarianceStamped {
        header: header(frame, stamp),
        pose: geometry_msgs::PoseWithCovariance {
            pose: ros_pose(pose),
            covariance,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tf_lookup_finds_the_frame_pair_and_stamp_ages() {
        let tf = |parent: &str, child: &str, x: f64| geometry_msgs::TransformStamped {
            header: header(parent, Time::from_nanos(5_000_000_000)),
            child_frame_id: child.into(),
            transform: geometry_msgs::Transform {
                translation: geometry_msgs::Vector3 { x, y: 0.0, z: 0.0 },
                rotation: geometry_msgs::Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                },
            },
        };
        let m = tf2_msgs::TFMessage {
            transforms: vec![tf("odom", "other", 1.0), tf("/odom", "robot", 2.0)],
        };
        let (p, stamp) = tf_lookup(&m, "odom", "robot").unwrap();
        assert_eq!(p.position, [2.0, 0.0, 0.0]);
        assert_eq!(stamp_age_s(stamp, 5_250_000_000), Some(0.25));
        assert!(tf_lookup(&m, "robot", "odom").is_none());
        // What the adapter broadcasts is what it reads back.
        let t = Pose3 {
            position: [1.0, -2.0, 0.5],
            orientation: Quat::from_yaw(0.3),
        };
        let out = tf_message("/map", "odom", t, Time::from_nanos(7));
        assert_eq!(out.transforms[0].header.frame_id, "map");
        assert_eq!(
            tf_lookup(&out, "map", "odom"),
            Some((t, Time::from_nanos(7)))
        );
        assert_eq!(stamp_age_s(Time::default(), 5), None);
    }

    fn ps(frame: &str, x: f64, y: f64, q: (f64, f64, f64, f64)) -> geometry_msgs::PoseStamped {
        let mut m = geometry_msgs::PoseStamped::default();
        m.header.frame_id = frame.into();
        m.pose.position.x = x;
        m.pose.position.y = y;
        m.pose.orientation = geometry_msgs::Quaternion {
            x: q.0,
            y: q.1,
            z: q.2,
            w: q.3,
        };
        m
    }

    #[test]
    fn rviz_goals_become_pose_specs() {
        let q = Quat::from_yaw(1.0);
        let g = goal_from_ros(&ps("map", 1.0, 2.0, (0.0, 0.0, q.z, q.w)), "map").unwrap();
        assert_eq!((g.x, g.y), (1.0, 2.0));
        assert!((g.yaw.unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(
            goal_from_ros(&ps("/map", 1.0, 2.0, (0.0, 0.0, 0.0, 0.0)), "map")
                .unwrap()
                .yaw,
            None
        );
        assert!(goal_from_ros(&ps("", 1.0, 2.0, (0.0, 0.0, 0.0, 1.0)), "map").is_ok());
    }

    #[test]
    fn malformed_goals_are_clear_errors() {
        let e = goal_from_ros(&ps("odom", 1.0, 2.0, (0.0, 0.0, 0.0, 1.0)), "map").unwrap_err();
        assert_eq!(
            e.to_string(),
            "TF_ERROR (202): goal frame `odom` is not the map frame `map` (no transforms are applied)"
        );
        let e = goal_from_ros(&ps("map", f64::NAN, 2.0, (0.0, 0.0, 0.0, 1.0)), "map").unwrap_err();
        assert_eq!(e.code, ErrorCode::BadRequest);
        let e =
            goal_from_ros(&ps("map", 1.0, 2.0, (0.0, 0.0, f64::INFINITY, 1.0)), "map").unwrap_err();
        assert!(e.message.contains("not a valid quaternion"), "{e}");
    }

    #[test]
    fn outgoing_messages_carry_frames_ids_and_headings() {
        let t = Time { sec: 5, nsec: 6 };
        let path = path_msg(
            "map",
            &[
                Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
                Pose2::new(0.0, 1.0, 0.0),
            ],
            t,
        );
        assert_eq!(path.header.frame_id, "map");
        assert_eq!(path.poses.len(), 2);
        let o = &path.poses[0].pose.orientation;
        assert!((quat(o).yaw() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(path.poses[1].header.frame_id, "map");
        let g = action_goal("g-1", "map", Pose2::new(1.0, 2.0, 0.5), t);
        assert_eq!(g.goal_id.id, "g-1");
        assert_eq!(g.goal.target_pose.header.frame_id, "map");
        assert!((quat(&g.goal.target_pose.pose.orientation).yaw() - 0.5).abs() < 1e-12);
        let p = pose_with_covariance("map", Pose2::new(1.0, 2.0, 0.0), t);
        assert_eq!(p.pose.covariance[0], POS_VAR);
        assert_eq!(cancel("g-1").id, "g-1");
    }
}
