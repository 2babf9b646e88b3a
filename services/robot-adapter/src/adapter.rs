//! The adapter's logic between its two sides, testable without ROS or Zenoh: events in
//! (ROS messages already converted, Zenoh messages already decoded, ticks), ROS actions out
//! through the small [`RosLink`] trait, Zenoh messages out as [`ZenohOut`].

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use tracing::{debug, info, warn};
use vitastar_core::{OccupancyMap, Pose2};
use vitastar_proto::{
    ErrorCode, ErrorReply, MapAck, MapChanged, MapMsg, PlanState, PlanStatus, PoseMsg, PoseSpec,
    RobotGoal, RobotPlan, RobotPose,
};

use crate::executor::{ExecConfig, Executor, GoalOrigin, Input, Output, goal_status};
use crate::localisation::{
    MocapTransform, Pose3, PoseTracker, RigidSample, sample_time, select_rigid,
};
use crate::mapconv::{self, MapConvError};
use crate::profile::Profile;

/// Delay before a ROS map that map-ingest did not store is uploaded again.
pub const MAP_RETRY: Duration = Duration::from_secs(2);

/// What the adapter does on the ROS side. Errors are human-readable.
pub trait RosLink {
    /// Publishes the plan as nav_msgs/Path (latched).
    fn publish_path(&mut self, path: &[Pose2]) -> Result<(), String>;
    /// Sends one move_base action goal.
    fn send_goal(&mut self, id: &str, pose: Pose2) -> Result<(), String>;
    /// Cancels one move_base action goal.
    fn cancel_goal(&mut self, id: &str) -> Result<(), String>;
    /// Publishes the robot pose for the navigation stack.
    fn publish_pose(&mut self, pose: Pose2) -> Result<(), String>;
    /// Publishes the `map → odom` transform on `/tf`.
    fn publish_map_odom(&mut self, map_odom: Pose3) -> Result<(), String>;
}

/// Everything the adapter reacts to.
#[derive(Debug)]
pub enum Event {
    /// A goal on the adapter's ROS goal topic (`topics.goal`, default `/vit_astar/goal`),
    /// converted.
    RosGoal(Result<PoseSpec, ErrorReply>),
    /// A PhaseSpace `Rigids` message (either package). `stamp_age_s`: arrival wall-clock time
    /// minus the message stamp, seconds (`None`: no stamp, the arrival time counts).
    Rigids {
        rigids: Vec<RigidSample>,
        stamp_age_s: Option<f64>,
    },
    /// One tracker pose in the tracking frame (`geometry_msgs/PoseStamped` or a `/tf`
    /// transform), with its stamp's age as for `Rigids`.
    TrackerPose {
        pose: Pose3,
        stamp_age_s: Option<f64>,
    },
    /// The robot's own `odom → base` transform from `/tf` (its odometry), metres, z up.
    OdomBase(Pose3),
    /// A move_base action result.
    MoveBaseResult {
        id: String,
        status: u8,
        text: String,
    },
    /// `/map`, converted (or why it was refused).
    RosMap(Result<OccupancyMap, MapConvError>),
    /// A goal published by someone else on `vitastar/robot/<id>/goal`.
    ZenohGoal(Result<RobotGoal, String>),
    /// The planner's answer on `vitastar/robot/<id>/plan`.
    ZenohPlan(Result<RobotPlan, String>),
    /// map-ingest announced a new revision of a map.
    MapChanged(MapChanged),
    /// map-ingest's answer to our upload.
    MapStored(Result<MapAck, String>),
    /// Time passes.
    Tick,
}

/// What the adapter publishes on Zenoh.
#[derive(Clone, Debug, PartialEq)]
pub enum ZenohOut {
    Pose(RobotPose),
    Goal(RobotGoal),
    Status(PlanStatus),
    /// Upload to map-ingest (a get on `vitastar/map/<id>/update` with the map as payload).
    MapUpdate(MapMsg),
}

/// Counters for logs and tests.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    pub goals_sent: u64,
    pub goal_send_failures: u64,
    pub maps_forwarded: u64,
    pub maps_refused: u64,
    pub bad_zenoh_messages: u64,
    /// `map → odom` transforms published on `/tf`.
    pub map_odom_published: u64,
}

/// The adapter state.
pub struct Adapter {
    robot_id: String,
    map_id: String,
    map_frame: String,
    threshold: f64,
    unknown: crate::profile::UnknownCells,
    inflation_radius_m: f64,
    rigid_id: u32,
    transform: MocapTransform,
    /// Bound on how far a message stamp may lie in the future, seconds.
    max_clock_skew_s: f64,
    tracker: PoseTracker,
    /// Publish `map → odom` (the profile's `localisation.map_odom_tf`).
    map_odom_tf: bool,
    /// The latest `odom → base` from `/tf` and when it arrived.
    odom_base: Option<(Pose3, Instant)>,
    /// A missing `odom → base` has been logged.
    odom_missing_logged: bool,
    executor: Executor,
    pose_period: Duration,
    last_pose_out: Option<Instant>,
    map_sent: Option<MapMsg>,
    /// When to upload the last ROS map again (map-ingest did not store it yet).
    map_retry_at: Option<Instant>,
    pub counters: Counters,
}

impl Adapter {
    /// `pose_rate_hz`: the pose goes to Zenoh and ROS at most this often.
    pub fn new(profile: &Profile, robot_id: &str, pose_rate_hz: f64, first_goal_id: u64) -> Self {
        let e = &profile.execution;
        let cfg = ExecConfig {
            robot_id: robot_id.into(),
            map_id: profile.map.map_id.clone(),
            map_frame: profile.frames.map.clone(),
            planner: e.planner,
            goal_tolerance_m: e.goal_tolerance_m,
            waypoint_spacing_m: e.waypoint_spacing_m,
            blocked_progress_m: e.blocked_progress_m,
            blocked_after: Duration::from_secs_f64(e.blocked_after_s),
            max_replans: e.max_replans,
            plan_timeout: Duration::from_secs_f64(e.plan_timeout_s),
            start_tolerance_m: (2.0 * e.waypoint_spacing_m).max(0.5),
        };
        Self {
            robot_id: robot_id.into(),
            map_id: profile.map.map_id.clone(),
            map_frame: profile.frames.map.clone(),
            threshold: profile.map.threshold,
            unknown: profile.map.unknown,
            inflation_radius_m: profile.inflation_radius_m(),
            rigid_id: profile.localisation.rigid_id,
            transform: profile.mocap_transform(),
            max_clock_skew_s: profile.localisation.max_clock_skew_s,
            tracker: PoseTracker::new(Duration::from_secs_f64(profile.localisation.stale_after_s)),
            map_odom_tf: profile.localisation.map_odom_tf,
            odom_base: None,
            odom_missing_logged: false,
            executor: Executor::new(cfg, first_goal_id),
            pose_period: Duration::from_secs_f64(1.0 / pose_rate_hz.max(0.1)),
            last_pose_out: None,
            map_sent: None,
            map_retry_at: None,
            counters: Counters::default(),
        }
    }

    pub fn executor(&self) -> &Executor {
        &self.executor
    }

    pub fn tracker(&self) -> &PoseTracker {
        &self.tracker
    }

    /// Handles one event received at `now`.
    pub fn handle(&mut self, ev: Event, now: Instant, ros: &mut dyn RosLink) -> Vec<ZenohOut> {
        let mut out = Vec::new();
        let input = match ev {
            Event::RosGoal(goal) => {
                match &goal {
                    Ok(g) => info!(x = g.x, y = g.y, yaw = ?g.yaw, "goal from ROS"),
                    Err(e) => warn!("goal from ROS refused: {e}"),
                }
                Some(Input::Goal {
                    goal,
                    origin: GoalOrigin::Ros,
                })
            }
            Event::Rigids {
                rigids,
                stamp_age_s,
            } => {
                let sample = select_rigid(&rigids, self.rigid_id)
                    .and_then(|p| self.transform.to_map_pose2(p));
                self.pose_sample(sample, stamp_age_s, now, ros, &mut out);
                None
            }
            Event::TrackerPose { pose, stamp_age_s } => {
                let sample = self.transform.to_map_pose2(pose);
                self.pose_sample(sample, stamp_age_s, now, ros, &mut out);
                None
            }
            Event::OdomBase(p) => {
                if self.map_odom_tf {
                    self.odom_base = Some((p, now));
                }
                None
            }
            Event::MoveBaseResult { id, status, text } => {
                debug!(%id, status = goal_status::name(status), %text, "move_base result");
                Some(Input::MoveBaseResult { id, status, text })
            }
            Event::RosMap(map) => {
                self.ros_map(map, &mut out);
                None
            }
            Event::ZenohGoal(Ok(g)) => self.zenoh_goal(g, &mut out),
            Event::ZenohGoal(Err(e)) | Event::ZenohPlan(Err(e)) => {
                self.counters.bad_zenoh_messages += 1;
                warn!("undecodable robot message on zenoh: {e}");
                None
            }
            Event::ZenohPlan(Ok(p)) => {
                if p.robot_id != self.robot_id {
                    warn!(robot = %p.robot_id, "plan for another robot on our key, ignored");
                    None
                } else {
                    Some(Input::Plan(Box::new(p)))
                }
            }
            Event::MapChanged(c) => (c.id == self.map_id).then(|| {
                info!(map = %c.id, revision = c.revision, "map changed");
                Input::MapChanged
            }),
            Event::MapStored(Ok(ack)) => {
                self.map_retry_at = None;
                info!(map = %ack.id, revision = ack.revision, "map stored by map-ingest");
                self.map_sent
                    .as_ref()
                    .and_then(|m| vitastar_core::MapInfo::try_from(m.info).ok())
                    .map(Input::MapInfo)
            }
            Event::MapStored(Err(e)) => {
                warn!("map-ingest did not store the ROS map (retrying in {MAP_RETRY:?}): {e}");
                self.map_retry_at = Some(now + MAP_RETRY);
                None
            }
            Event::Tick => {
                // /map is latched and arrives once: keep offering it until map-ingest stores it.
                if self.map_retry_at.is_some_and(|t| now >= t) {
                    self.map_retry_at = None;
                    if let Some(m) = &self.map_sent {
                        out.push(ZenohOut::MapUpdate(m.clone()));
                    }
                }
                Some(Input::Tick)
            }
        };
        if let Some(input) = input {
            self.run_executor(input, now, ros, &mut out);
        }
        out
    }

    /// One pose sample that arrived at `now`; it counts from its stamp where it has one.
    fn pose_sample(
        &mut self,
        sample: Result<Pose2, crate::localisation::SampleError>,
        stamp_age_s: Option<f64>,
        now: Instant,
        ros: &mut dyn RosLink,
        out: &mut Vec<ZenohOut>,
    ) {
        let (sample, at) = match sample_time(
            now,
            stamp_age_s,
            self.max_clock_skew_s,
            self.tracker.stale_after(),
        ) {
            Ok(at) => (sample, at),
            Err(e) => (Err(e), now),
        };
        if let Err(e) = &sample {
            debug!("pose sample rejected: {e}");
        }
        self.tracker.update(sample, at);
        let Ok(pose) = self.tracker.current(now) else {
            return;
        };
        if self
            .last_pose_out
            .is_some_and(|t| now.saturating_duration_since(t) < self.pose_period)
        {
            return;
        }
        self.last_pose_out = Some(now);
        out.push(ZenohOut::Pose(RobotPose::new(
            self.robot_id.clone(),
            self.map_frame.clone(),
            vitastar_proto::now_ns(),
            PoseMsg::from(pose),
        )));
        if let Err(e) = ros.publish_pose(pose) {
            debug!("cannot publish the pose to ROS: {e}");
        }
        if self.map_odom_tf {
            self.publish_map_odom(pose, now, ros);
        }
    }

    /// `map → odom` from the fresh mocap pose and the latest odometry; nothing (so the
    /// navigation stack's transform goes stale) while either is missing or older than
    /// `localisation.stale_after_s`.
    fn publish_map_odom(&mut self, pose: Pose2, now: Instant, ros: &mut dyn RosLink) {
        let fresh = self
            .odom_base
            .filter(|(_, at)| now.saturating_duration_since(*at) <= self.tracker.stale_after());
        let Some((odom_base, _)) = fresh else {
            if !self.odom_missing_logged {
                self.odom_missing_logged = true;
                warn!(
                    "no fresh odom → base transform on /tf: map → odom is not published until one arrives"
                );
            }
            return;
        };
        self.odom_missing_logged = false;
        match crate::localisation::map_to_odom(pose, odom_base) {
            Some(t) => match ros.publish_map_odom(t) {
                Ok(()) => self.counters.map_odom_published += 1,
                Err(e) => debug!("cannot publish map → odom: {e}"),
            },
            None => debug!("odom → base is not a valid transform: map → odom not published"),
        }
    }

    fn ros_map(&mut self, map: Result<OccupancyMap, MapConvError>, out: &mut Vec<ZenohOut>) {
        let prepared = map.map_err(|e| e.to_string()).and_then(|m| {
            mapconv::prepare(&m, self.threshold, self.unknown, self.inflation_radius_m)
                .map_err(|e| e.to_string())
        });
        match prepared {
            Ok(m) => {
                let msg =
                    MapMsg::from_occupancy(self.map_id.clone(), 0, self.map_frame.clone(), &m);
                info!(
                    map = %self.map_id,
                    width = m.info.width,
                    height = m.info.height,
                    resolution = m.info.resolution,
                    "forwarding the ROS map to map-ingest"
                );
                self.counters.maps_forwarded += 1;
                self.map_sent = Some(msg.clone());
                out.push(ZenohOut::MapUpdate(msg));
            }
            Err(e) => {
                self.counters.maps_refused += 1;
                warn!("OccupancyGrid refused, not forwarded: {e}");
            }
        }
    }

    fn zenoh_goal(&mut self, g: RobotGoal, out: &mut Vec<ZenohOut>) -> Option<Input> {
        if g.robot_id != self.robot_id {
            warn!(robot = %g.robot_id, "goal for another robot on our key, ignored");
            return None;
        }
        let origin = GoalOrigin::Zenoh { goal_id: g.goal_id };
        let refuse = |code, msg: String| {
            Some(Input::Goal {
                goal: Err(ErrorReply::new(code, msg)),
                origin,
            })
        };
        if g.map_id != self.map_id {
            let msg = format!(
                "goal is for map `{}` but this robot navigates on map `{}`",
                g.map_id, self.map_id
            );
            let _ = out;
            return refuse(ErrorCode::UnknownMap, msg);
        }
        if !g.frame_id.is_empty() && g.frame_id != self.map_frame {
            return refuse(
                ErrorCode::TfError,
                format!("goal frame `{}` is not `{}`", g.frame_id, self.map_frame),
            );
        }
        info!(
            goal_id = g.goal_id,
            x = g.goal.x,
            y = g.goal.y,
            "goal from zenoh"
        );
        Some(Input::Goal {
            goal: Ok(g.goal),
            origin,
        })
    }

    fn run_executor(
        &mut self,
        input: Input,
        now: Instant,
        ros: &mut dyn RosLink,
        out: &mut Vec<ZenohOut>,
    ) {
        let mut queue = VecDeque::from([input]);
        while let Some(input) = queue.pop_front() {
            let pose = self.tracker.current(now);
            for o in self.executor.handle(input, pose, now) {
                match o {
                    Output::RequestPlan(g) => out.push(ZenohOut::Goal(g)),
                    Output::PublishPath(path) => {
                        if let Err(e) = ros.publish_path(&path) {
                            warn!("cannot publish the plan to ROS: {e}");
                        }
                    }
                    Output::SendWaypoint { id, pose } => match ros.send_goal(&id, pose) {
                        Ok(()) => {
                            self.counters.goals_sent += 1;
                            info!(%id, x = pose.x, y = pose.y, yaw = pose.yaw, "move_base goal sent");
                        }
                        Err(e) => {
                            self.counters.goal_send_failures += 1;
                            warn!(%id, "cannot send the move_base goal: {e}");
                            queue.push_back(Input::MoveBaseResult {
                                id,
                                status: goal_status::REJECTED,
                                text: format!("not delivered: {e}"),
                            });
                        }
                    },
                    Output::Cancel { id } => {
                        info!(%id, "cancelling move_base goal");
                        if let Err(e) = ros.cancel_goal(&id) {
                            warn!(%id, "cannot cancel the move_base goal: {e}");
                        }
                    }
                    Output::Status(s) => {
                        match s.state {
                            PlanState::Failed => {
                                warn!(goal_id = s.goal_id, "goal failed: {}", s.message)
                            }
                            _ => info!(goal_id = s.goal_id, state = ?s.state, "{}", s.message),
                        }
                        out.push(ZenohOut::Status(s));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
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
}
