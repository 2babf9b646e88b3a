//! Unit tests of the adapter: ROS events in, Zenoh and ROS outputs out, against a recording link.

use super::*;
use crate::localisation::Quat;
use vitastar_proto::Planner;

#[derive(Default)]
struct FakeRos {
    calls: Vec<String>,
    refuse_goals: bool,
}

impl RosLink for FakeRos {
    fn publish_path(&mut self, path: &[Pose2]) -> Result<(), String> {
        self.calls.push(format!("path {}", path.len()));
        Ok(())
    }
    fn send_goal(&mut self, id: &str, pose: Pose2) -> Result<(), String> {
        if self.refuse_goals {
            return Err("no move_base action server is connected to /move_base/goal".into());
        }
        self.calls
            .push(format!("goal {id} {:.1} {:.1}", pose.x, pose.y));
        Ok(())
    }
    fn cancel_goal(&mut self, id: &str) -> Result<(), String> {
        self.calls.push(format!("cancel {id}"));
        Ok(())
    }
    fn publish_pose(&mut self, pose: Pose2) -> Result<(), String> {
        self.calls.push(format!("pose {:.1} {:.1}", pose.x, pose.y));
        Ok(())
    }
    fn publish_zero_twist(&mut self) -> Result<(), String> {
        self.calls.push("zero_twist".into());
        Ok(())
    }
    fn publish_map_odom(&mut self, t: Pose3) -> Result<(), String> {
        let p = t.position;
        self.calls.push(format!(
            "map_odom {:.2} {:.2} {:.2}",
            p[0],
            p[1],
            t.orientation.yaw()
        ));
        Ok(())
    }
}

fn profile() -> Profile {
    let mut p = Profile::builtin("go1").unwrap();
    p.map.map_id = "m".into();
    p.execution.waypoint_spacing_m = 1.0;
    p.footprint_radius_m = 0.0;
    p.map.inflation_margin_m = 0.0;
    // The binary maps these tests check (the costmap uploads: mapconv's tests).
    p.map.cost_model = vitastar_proto::CostModel::Binary;
    p
}

/// A PhaseSpace SDK sample (millimetres, y up) of the body at map (x, 0), heading 0.
fn rigid(id: u32, x: f64, cond: f32) -> Event {
    Event::Rigids {
        rigids: vec![RigidSample {
            id,
            cond,
            position: [x * 1000.0, 0.0, 0.0],
            orientation: Quat::IDENTITY,
        }],
        stamp_age_s: None,
    }
}

fn plan(goal_id: u64) -> RobotPlan {
    let pts: Vec<(f64, f64)> = (0..=4).map(|i| (i as f64 * 0.5, 0.0)).collect();
    crate::executor::tests::plan_for("go1", goal_id, &pts)
}

/// A stamped sample counts from its stamp: one older than `stale_after_s` gives no pose, one
/// too far in the future is refused, a fresh one is reported.
#[test]
fn stamped_samples_are_judged_by_their_stamp() {
    let t = Instant::now();
    let mut ros = FakeRos::default();
    let mut p = profile();
    p.localisation.driver = crate::profile::Driver::PoseStamped;
    let mut a = Adapter::new(&p, "go1", 10.0, 1);
    let ev = |age| Event::TrackerPose {
        pose: Pose3 {
            position: [1.5, 2.0, 0.3],
            orientation: Quat::from_yaw(0.5),
        },
        stamp_age_s: Some(age),
    };
    assert!(a.handle(ev(0.8), t, &mut ros).is_empty());
    assert!(matches!(
        a.tracker().last_error,
        Some(crate::localisation::SampleError::StampTooOld { .. })
    ));
    assert!(a.handle(ev(-0.3), t, &mut ros).is_empty());
    assert!(matches!(
        a.tracker().last_error,
        Some(crate::localisation::SampleError::StampInFuture { .. })
    ));
    let out = a.handle(ev(0.1), t, &mut ros);
    assert!(
        matches!(&out[0], ZenohOut::Pose(r) if r.pose.x == 1.5 && r.pose.y == 2.0 && (r.pose.yaw - 0.5).abs() < 1e-9),
        "{out:?}"
    );
    // 0.1 s old on arrival: stale 0.45 s later (limit 0.5 s), not 0.55 s later.
    assert!(a.tracker().current(t + Duration::from_millis(350)).is_ok());
    assert!(a.tracker().current(t + Duration::from_millis(450)).is_err());
}

#[test]
fn rigid_poses_drive_the_pose_output_and_goals_flow_to_move_base() {
    let t = Instant::now();
    let mut ros = FakeRos::default();
    let mut a = Adapter::new(&profile(), "go1", 10.0, 1);
    // Rigid 2 is the Go1's; rigid 1 is some other body.
    let out = a.handle(rigid(1, 5.0, 1.0), t, &mut ros);
    assert!(out.is_empty());
    let out = a.handle(rigid(2, 0.0, 1.0), t, &mut ros);
    assert!(matches!(&out[0], ZenohOut::Pose(p) if p.robot_id == "go1" && p.pose.x == 0.0));
    // Throttled to 10 Hz.
    assert!(
        a.handle(rigid(2, 0.0, 1.0), t + Duration::from_millis(50), &mut ros)
            .is_empty()
    );
    let out = a.handle(
        Event::RosGoal(Ok(PoseSpec::new(2.0, 0.0, None))),
        t,
        &mut ros,
    );
    let goal = out
        .iter()
        .find_map(|o| {
            if let ZenohOut::Goal(g) = o {
                Some(g.clone())
            } else {
                None
            }
        })
        .unwrap();
    assert_eq!((goal.goal_id, goal.map_id.as_str()), (1, "m"));
    a.handle(Event::ZenohPlan(Ok(plan(1))), t, &mut ros);
    a.handle(
        Event::MoveBaseResult {
            id: "vitastar-go1-1-0-0".into(),
            status: 3,
            text: String::new(),
        },
        t,
        &mut ros,
    );
    let out = a.handle(
        Event::MoveBaseResult {
            id: "vitastar-go1-1-0-1".into(),
            status: 3,
            text: String::new(),
        },
        t,
        &mut ros,
    );
    assert!(matches!(&out[0], ZenohOut::Status(s) if s.state == PlanState::Succeeded));
    assert_eq!(
        ros.calls,
        vec![
            "pose 0.0 0.0",
            "path 5",
            "goal vitastar-go1-1-0-0 1.0 0.0",
            "goal vitastar-go1-1-0-1 2.0 0.0"
        ]
    );
}

/// map → odom goes out with each pose once the odometry is known; with `map_odom_tf: false`
/// it never does.
#[test]
fn map_odom_follows_the_pose_and_the_odometry_and_can_be_off() {
    let t = Instant::now();
    let odom = Event::OdomBase(Pose3 {
        position: [0.5, 0.0, 0.0],
        orientation: Quat::IDENTITY,
    });
    let mut ros = FakeRos::default();
    let mut a = Adapter::new(&profile(), "go1", 10.0, 1);
    a.handle(rigid(2, 1.0, 1.0), t, &mut ros);
    assert_eq!(ros.calls, vec!["pose 1.0 0.0"], "no odometry yet");
    a.handle(odom, t, &mut ros);
    a.handle(rigid(2, 2.0, 1.0), t + Duration::from_millis(200), &mut ros);
    assert_eq!(ros.calls[1..], ["pose 2.0 0.0", "map_odom 1.50 0.00 0.00"]);
    assert_eq!(a.counters.map_odom_published, 1);
    // Odometry older than stale_after_s (0.5 s): no map → odom until it is fresh again.
    a.handle(rigid(2, 2.5, 1.0), t + Duration::from_millis(800), &mut ros);
    assert_eq!(ros.calls[3..], ["pose 2.5 0.0"]);
    assert_eq!(a.counters.map_odom_published, 1);

    let mut p = profile();
    p.localisation.map_odom_tf = false;
    let mut ros = FakeRos::default();
    let mut a = Adapter::new(&p, "go1", 10.0, 1);
    a.handle(
        Event::OdomBase(Pose3 {
            position: [0.5, 0.0, 0.0],
            orientation: Quat::IDENTITY,
        }),
        t,
        &mut ros,
    );
    a.handle(rigid(2, 2.0, 1.0), t, &mut ros);
    assert_eq!(ros.calls, vec!["pose 2.0 0.0"]);
    assert_eq!(a.counters.map_odom_published, 0);
}

#[test]
fn dropouts_make_the_pose_stale_and_hold_goals_back() {
    let t = Instant::now();
    let mut ros = FakeRos::default();
    let mut a = Adapter::new(&profile(), "go1", 100.0, 1);
    a.handle(rigid(2, 0.0, 1.0), t, &mut ros);
    let later = t + Duration::from_millis(600);
    assert!(a.handle(rigid(2, 0.0, -1.0), later, &mut ros).is_empty());
    let out = a.handle(
        Event::RosGoal(Ok(PoseSpec::new(2.0, 0.0, None))),
        later,
        &mut ros,
    );
    assert!(
        !out.iter().any(|o| matches!(o, ZenohOut::Goal(_))),
        "{out:?}"
    );
    let out = a.handle(rigid(2, 0.1, 1.0), later, &mut ros);
    assert!(matches!(&out[0], ZenohOut::Pose(_)));
    let out = a.handle(Event::Tick, later, &mut ros);
    assert!(matches!(&out[0], ZenohOut::Goal(g) if g.start.unwrap().x == 0.1));
}

#[test]
fn a_missing_action_server_is_a_clear_failure_not_a_hang() {
    let t = Instant::now();
    let mut ros = FakeRos {
        refuse_goals: true,
        ..Default::default()
    };
    let mut a = Adapter::new(&profile(), "go1", 10.0, 1);
    a.handle(rigid(2, 0.0, 1.0), t, &mut ros);
    a.handle(
        Event::RosGoal(Ok(PoseSpec::new(2.0, 0.0, None))),
        t,
        &mut ros,
    );
    let mut last = None;
    for _ in 0..=profile().execution.max_replans {
        for o in a.handle(Event::ZenohPlan(Ok(plan(1))), t, &mut ros) {
            if let ZenohOut::Status(s) = o {
                last = Some(s);
            }
        }
    }
    let s = last.unwrap();
    assert_eq!(s.state, PlanState::Failed);
    assert!(
        s.message
            .contains("no move_base action server is connected"),
        "{}",
        s.message
    );
    assert_eq!(a.counters.goal_send_failures, 4);
}

#[test]
fn ros_maps_are_thresholded_and_bad_ones_counted() {
    let t = Instant::now();
    let mut ros = FakeRos::default();
    let mut a = Adapter::new(&profile(), "go1", 10.0, 1);
    let info = vitastar_core::MapInfo::new(2, 1, 0.1, Pose2::default()).unwrap();
    let map = OccupancyMap::new(info, vec![-1, 70]).unwrap();
    let out = a.handle(Event::RosMap(Ok(map)), t, &mut ros);
    let ZenohOut::MapUpdate(m) = &out[0] else {
        panic!()
    };
    assert_eq!((m.id.as_str(), m.data.clone()), ("m", vec![100u8, 100]));
    let bad = mapconv::from_ros(&crate::msg::nav_msgs::OccupancyGrid::default(), "map");
    assert!(a.handle(Event::RosMap(bad), t, &mut ros).is_empty());
    assert_eq!((a.counters.maps_forwarded, a.counters.maps_refused), (1, 1));
    // Not stored (map-ingest down): offered again after the retry delay, once.
    a.handle(
        Event::MapStored(Err("no map-ingest answered".into())),
        t,
        &mut ros,
    );
    assert!(
        !a.handle(Event::Tick, t + Duration::from_secs(1), &mut ros)
            .iter()
            .any(|o| matches!(o, ZenohOut::MapUpdate(_)))
    );
    let out = a.handle(Event::Tick, t + MAP_RETRY, &mut ros);
    assert!(matches!(&out[0], ZenohOut::MapUpdate(m) if m.data == vec![100u8, 100]));
    assert!(
        a.handle(Event::Tick, t + MAP_RETRY * 2, &mut ros)
            .is_empty()
    );
    // Once stored, goals off the map fail at once.
    a.handle(Event::MapStored(Ok(MapAck::new("m", 1))), t, &mut ros);
    a.handle(rigid(2, 0.0, 1.0), t, &mut ros);
    let out = a.handle(
        Event::RosGoal(Ok(PoseSpec::new(5.0, 0.0, None))),
        t,
        &mut ros,
    );
    assert!(
        matches!(&out[0], ZenohOut::Status(s) if s.state == PlanState::Failed && s.message.starts_with("GOAL_OUTSIDE_MAP"))
    );
}

#[test]
fn zenoh_goals_for_other_maps_are_refused() {
    let t = Instant::now();
    let mut ros = FakeRos::default();
    let mut a = Adapter::new(&profile(), "go1", 10.0, 1);
    let g = RobotGoal::new(
        "go1",
        9,
        "other",
        PoseSpec::new(1.0, 1.0, None),
        Planner::Vit,
    );
    let out = a.handle(Event::ZenohGoal(Ok(g)), t, &mut ros);
    assert!(
        matches!(&out[0], ZenohOut::Status(s) if s.goal_id == 9 && s.state == PlanState::Failed
        && s.message == "UNKNOWN_MAP (251): goal is for map `other` but this robot navigates on map `m`")
    );
    a.handle(
        Event::ZenohGoal(Err("malformed RobotGoal".into())),
        t,
        &mut ros,
    );
    assert_eq!(a.counters.bad_zenoh_messages, 1);
}

/// Stops from Zenoh (for this robot only), from ROS and at shutdown cancel the move_base goal
/// and publish a zero twist where the profile allows it.
#[test]
fn stops_cancel_move_base_and_zero_the_twist() {
    let t = Instant::now();
    let start = |p: &Profile, ros: &mut FakeRos| {
        let mut a = Adapter::new(p, "go1", 10.0, 1);
        a.handle(rigid(2, 0.0, 1.0), t, ros);
        a.handle(Event::RosGoal(Ok(PoseSpec::new(2.0, 0.0, None))), t, ros);
        a.handle(Event::ZenohPlan(Ok(plan(1))), t, ros);
        assert_eq!(a.executor().phase_name(), "executing");
        a
    };
    let cancelled = |out: &[ZenohOut]| {
        out.iter().find_map(|o| match o {
            ZenohOut::Status(s) if s.state == PlanState::Cancelled => Some(s.message.clone()),
            _ => None,
        })
    };

    let mut ros = FakeRos::default();
    let mut a = start(&profile(), &mut ros);
    let other = vitastar_proto::RobotCancel::new("spot", None, "not you");
    assert!(
        a.handle(Event::ZenohCancel(Ok(other)), t, &mut ros)
            .is_empty()
    );
    assert_eq!(a.executor().phase_name(), "executing");
    ros.calls.clear();
    let stop = vitastar_proto::RobotCancel::new("go1", Some(1), "fire drill");
    let out = a.handle(Event::ZenohCancel(Ok(stop)), t, &mut ros);
    assert_eq!(
        cancelled(&out).as_deref(),
        Some("stopped: stop requested on zenoh: fire drill")
    );
    assert_eq!(ros.calls, vec!["cancel vitastar-go1-1-0-0", "zero_twist"]);
    assert_eq!(a.counters.zero_twists, 1);

    let mut ros = FakeRos::default();
    let mut a = start(&profile(), &mut ros);
    let out = a.handle(Event::RosCancel, t, &mut ros);
    assert_eq!(
        cancelled(&out).as_deref(),
        Some("stopped: stop requested on ROS")
    );

    // Shutdown, with zero twists turned off in the profile: the cancel only.
    let mut p = profile();
    p.execution.zero_twist_on_stop = false;
    let mut ros = FakeRos::default();
    let mut a = start(&p, &mut ros);
    ros.calls.clear();
    let out = a.shutdown("SIGINT", t, &mut ros);
    assert_eq!(cancelled(&out).as_deref(), Some("stopped: SIGINT"));
    assert_eq!(ros.calls, vec!["cancel vitastar-go1-1-0-0"]);
    // Nothing running: a shutdown sends nothing.
    ros.calls.clear();
    assert!(a.shutdown("SIGINT", t, &mut ros).is_empty());
    assert!(ros.calls.is_empty());
}

#[test]
fn ros_maps_faster_than_the_upload_interval_are_merged_into_one_upload() {
    let t = Instant::now();
    let mut ros = FakeRos::default();
    let mut p = profile();
    p.map.min_upload_interval_s = 2.0;
    let mut a = Adapter::new(&p, "go1", 10.0, 1);
    let info = vitastar_core::MapInfo::new(2, 1, 0.1, Pose2::default()).unwrap();
    let map = |cells: Vec<i8>| Event::RosMap(Ok(OccupancyMap::new(info, cells).unwrap()));
    let uploads = |out: &[ZenohOut]| -> Vec<Vec<u8>> {
        out.iter()
            .filter_map(|o| match o {
                ZenohOut::MapUpdate(m) => Some(m.data.clone()),
                _ => None,
            })
            .collect()
    };
    // The first map goes up at once.
    assert_eq!(
        uploads(&a.handle(map(vec![0, 0]), t, &mut ros)),
        vec![vec![0u8, 0]]
    );
    // Two more within the interval: held back, nothing uploaded, not on a tick either.
    let s = Duration::from_millis(500);
    assert!(uploads(&a.handle(map(vec![100, 0]), t + s, &mut ros)).is_empty());
    assert!(uploads(&a.handle(map(vec![0, 100]), t + 2 * s, &mut ros)).is_empty());
    assert!(uploads(&a.handle(Event::Tick, t + 3 * s, &mut ros)).is_empty());
    assert_eq!(a.counters.maps_held_back, 2);
    // The interval over: the latest of them goes up on the next tick, once.
    assert_eq!(
        uploads(&a.handle(Event::Tick, t + 4 * s, &mut ros)),
        vec![vec![0u8, 100]]
    );
    assert!(uploads(&a.handle(Event::Tick, t + 5 * s, &mut ros)).is_empty());
    assert_eq!(a.counters.maps_forwarded, 2);
    // A map after a quiet interval goes up at once again.
    assert_eq!(
        uploads(&a.handle(map(vec![100, 100]), t + 9 * s, &mut ros)),
        vec![vec![100u8, 100]]
    );
}

#[test]
fn a_negative_upload_interval_is_a_profile_error() {
    let mut p = profile();
    p.map.min_upload_interval_s = -1.0;
    let e = p.validate("test").unwrap_err().to_string();
    assert!(e.contains("map.min_upload_interval_s"), "{e}");
    assert!(e.contains("must be a finite number >= 0, got -1"), "{e}");
}
