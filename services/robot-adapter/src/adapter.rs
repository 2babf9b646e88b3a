//! The adapter's logic between its two sides, testable without ROS or Zenoh: events in
//! (ROS messages already converted, Zenoh messages already decoded, ticks), ROS actions out
//! through the small [`RosLink`] trait, Zenoh messages out as [`ZenohOut`]. [`link`] watches
//! the planner link (the only part here that speaks Zenoh).

pub mod link;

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
    /// Publishes a zero `geometry_msgs/Twist` on the profile's `topics.cmd_vel`.
    fn publish_zero_twist(&mut self) -> Result<(), String>;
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
    /// move_base's `<ns>/status`: the goals it knows (id, status code).
    MoveBaseStatus(Vec<(String, u8)>),
    /// A stop from ROS (`/vit_astar/cancel`): the running goal is cancelled.
    RosCancel,
    /// A stop published on `vitastar/robot/<id>/cancel`.
    ZenohCancel(Result<vitastar_proto::RobotCancel, String>),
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
    /// The planner became unreachable over the robot link, or reachable again ([`link`]).
    PlannerLink { up: bool, why: String },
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
    /// ROS maps merged into a later upload (`map.min_upload_interval_s`).
    pub maps_held_back: u64,
    pub bad_zenoh_messages: u64,
    /// `map → odom` transforms published on `/tf`.
    pub map_odom_published: u64,
    /// Zero twists published on `topics.cmd_vel`.
    pub zero_twists: u64,
}

/// The adapter state.
pub struct Adapter {
    robot_id: String,
    map_id: String,
    map_frame: String,
    /// How a ROS map becomes the map uploaded (occupancy or costmap, from the profile).
    map_prep: mapconv::MapPrep,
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
    /// Shortest time between two uploads (`map.min_upload_interval_s`), the last upload, and
    /// whether `map_sent` holds a newer map than the one uploaded then.
    min_upload_interval: Duration,
    last_upload: Option<Instant>,
    upload_pending: bool,
    /// Publish a zero twist when the robot is stopped (`execution.zero_twist_on_stop`).
    zero_twist_on_stop: bool,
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
            lookahead_m: e.lookahead_m(),
            status_timeout: Duration::from_secs_f64(e.status_timeout_s),
            resume_within: Duration::from_secs_f64(e.resume_within_s),
            link_timeout: Duration::from_secs_f64(e.link_timeout_s),
            link_resume_within: Duration::from_secs_f64(e.link_resume_within_s),
        };
        Self {
            robot_id: robot_id.into(),
            map_id: profile.map.map_id.clone(),
            map_frame: profile.frames.map.clone(),
            map_prep: mapconv::MapPrep::from_profile(profile),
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
            min_upload_interval: Duration::from_secs_f64(profile.map.min_upload_interval_s),
            last_upload: None,
            upload_pending: false,
            zero_twist_on_stop: e.zero_twist_on_stop,
            counters: Counters::default(),
        }
    }

    pub fn executor(&self) -> &Executor {
        &self.executor
    }

    pub fn tracker(&self) -> &PoseTracker {
        &self.tracker
    }

    /// Stops before the adapter exits: the running goal's move_base goal is cancelled, the
    /// robot stopped and the goal reported `cancelled` with `reason`.
    pub fn shutdown(&mut self, reason: &str, now: Instant, ros: &mut dyn RosLink) -> Vec<ZenohOut> {
        let mut out = Vec::new();
        let input = Input::Cancel {
            goal_id: None,
            reason: reason.into(),
        };
        self.run_executor(input, now, ros, &mut out);
        out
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
            Event::MoveBaseStatus(goals) => Some(Input::MoveBaseStatus { goals }),
            Event::RosCancel => {
                info!("stop requested on ROS");
                Some(Input::Cancel {
                    goal_id: None,
                    reason: "stop requested on ROS".into(),
                })
            }
            Event::ZenohCancel(Ok(c)) => {
                if c.robot_id != self.robot_id {
                    warn!(robot = %c.robot_id, "stop for another robot on our key, ignored");
                    None
                } else {
                    info!(goal_id = ?c.goal_id, reason = %c.reason, "stop requested on zenoh");
                    Some(Input::Cancel {
                        goal_id: c.goal_id,
                        reason: c.describe(),
                    })
                }
            }
            Event::RosMap(map) => {
                self.ros_map(map, now, &mut out);
                None
            }
            Event::ZenohGoal(Ok(g)) => self.zenoh_goal(g, &mut out),
            Event::ZenohGoal(Err(e)) | Event::ZenohPlan(Err(e)) | Event::ZenohCancel(Err(e)) => {
                self.counters.bad_zenoh_messages += 1;
                warn!("undecodable robot message on zenoh: {e}");
                None
            }
            Event::ZenohPlan(Ok(p)) => {
                if p.robot_id != self.robot_id {
                    warn!(robot = %p.robot_id, "plan for another robot on our key, ignored");
                    None
                } else {
                    if self.executor.phase_name() == "waiting-for-link"
                        && self.executor.active_goal() == Some(p.goal_id)
                    {
                        info!(
                            goal_id = p.goal_id,
                            "plan dropped: it was asked for before the planner link was lost"
                        );
                    }
                    Some(Input::Plan(Box::new(p)))
                }
            }
            Event::MapChanged(c) => (c.id == self.map_id).then(|| {
                info!(map = %c.id, revision = c.revision, "map changed");
                Input::MapChanged {
                    revision: c.revision,
                }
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
            Event::PlannerLink { up, why } => {
                if up {
                    info!("the planner is reachable again: {why}");
                } else {
                    warn!("the planner is unreachable: {why}");
                }
                Some(Input::PlannerLink { up, why })
            }
            Event::Tick => {
                // A map held back by the upload interval goes up once the interval is over.
                if self.upload_pending && self.upload_allowed(now) {
                    self.upload_map(now, &mut out);
                }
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

    /// Whether `map.min_upload_interval_s` has passed since the last upload.
    fn upload_allowed(&self, now: Instant) -> bool {
        self.last_upload
            .is_none_or(|t| now.saturating_duration_since(t) >= self.min_upload_interval)
    }

    /// Uploads the latest ROS map (`map_sent`) now.
    fn upload_map(&mut self, now: Instant, out: &mut Vec<ZenohOut>) {
        if let Some(m) = &self.map_sent {
            self.counters.maps_forwarded += 1;
            self.last_upload = Some(now);
            self.upload_pending = false;
            out.push(ZenohOut::MapUpdate(m.clone()));
        }
    }

    fn ros_map(
        &mut self,
        map: Result<OccupancyMap, MapConvError>,
        now: Instant,
        out: &mut Vec<ZenohOut>,
    ) {
        let prepared = map
            .map_err(|e| e.to_string())
            .and_then(|m| self.map_prep.to_msg(&m, &self.map_id, &self.map_frame));
        match prepared {
            Ok(msg) => {
                info!(
                    map = %self.map_id,
                    width = msg.info.width,
                    height = msg.info.height,
                    resolution = msg.info.resolution,
                    layer = msg.layer.as_str(),
                    "ROS map for map-ingest"
                );
                self.map_sent = Some(msg);
                if self.upload_allowed(now) {
                    self.upload_map(now, out);
                } else {
                    // Merged: the latest map goes up when the interval is over (on a tick).
                    self.counters.maps_held_back += 1;
                    self.upload_pending = true;
                }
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
                    Output::StopMotion { reason } => {
                        if !self.zero_twist_on_stop {
                            continue;
                        }
                        match ros.publish_zero_twist() {
                            Ok(()) => {
                                self.counters.zero_twists += 1;
                                info!("zero twist published ({reason})");
                            }
                            Err(e) => warn!("cannot publish the zero twist ({reason}): {e}"),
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
mod tests;
