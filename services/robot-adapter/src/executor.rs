//! The goal state machine: from a goal to a plan request, from a plan to move_base waypoints,
//! and back to the planner as plan status. Pure: it gets inputs, the current localisation and
//! the time, and returns what to do; the ROS and Zenoh sides carry it out.
//!
//! Rules:
//! - A new goal cancels the current one (its move_base goal too) and reports it `cancelled`.
//! - No plan is requested and no waypoint is sent while the pose is stale: the goal waits and
//!   continues (re-planned from the fresh pose) when localisation is back, or fails when it is
//!   not back within [`ExecConfig::resume_within`]. A running goal whose pose turns stale is
//!   paused: its move_base goal is cancelled.
//! - A plan is checked before anything is sent: an error reply, no poses, non-finite poses, the
//!   wrong frame or map, a map revision older than the newest `vitastar/map/<id>/changed` seen,
//!   a start farther than [`ExecConfig::start_tolerance_m`] from the robot (the adapter sets
//!   twice the waypoint spacing, at least 0.5 m) or an end far from the goal fail the goal.
//!   Plans for another robot id never reach the executor (the adapter drops them).
//! - Waypoints are sent ahead: once the robot is within [`ExecConfig::lookahead_m`] of the
//!   waypoint being driven to, the next waypoint farther than that goes to move_base as a new
//!   goal, which preempts the current one (move_base takes a new goal without stopping). So
//!   move_base reaches SUCCEEDED only at the last waypoint, the goal itself with its yaw;
//!   the intermediate ones face along the path. A SUCCEEDED of an intermediate waypoint (the
//!   robot got there before the lookahead was seen) sends the next one too.
//! - move_base ABORTED or REJECTED, no progress towards the current waypoint for a while, or
//!   a waypoint move_base never lists in its status, means blocked: the goal is re-planned from
//!   where the robot is. A change of the map re-plans a running goal too. Both count against
//!   [`ExecConfig::max_replans`].
//! - move_base is watched through its status topic (`<ns>/status`, published at 5 Hz by
//!   actionlib's default `status_frequency`): the goal being driven to reported LOST, or no
//!   status at all for [`ExecConfig::status_timeout`] while a goal runs (a dead action server),
//!   fails the goal and stops the robot ([`Output::StopMotion`]).
//! - A stop (`vitastar/robot/<id>/cancel`, `/vit_astar/cancel`, or the adapter shutting down)
//!   cancels the move_base goal, stops the robot and reports the goal `cancelled`.
//!
//! Link to the planner (the robot's Wi-Fi to the router and the GPU box):
//! - The adapter asks the router for astar-search's liveliness token every `--link-probe-ms`
//!   (default 500 ms) on its own Zenoh session, a query that crosses the robot link both ways
//!   ([`crate::adapter::link`]). No answer for `execution.link_timeout_s` (default 2 s) means
//!   the planner is unreachable ([`Input::PlannerLink`] down); the first answer after that
//!   means it is back. Until the loss is seen (`link_timeout_s` after the last answer, so
//!   1.5-2.5 s after a drop with the defaults) the robot goes on with the plan it follows.
//!   A 5 s outage is seen this way while Zenoh's session still stands (its lease is 10 s); a
//!   longer one also closes the session, which reconnects by itself.
//! - No stale plan is executed: a map change, a re-plan or a stop can only reach the robot over
//!   that link, so a plan is followed only while the planner is reachable. When the link is
//!   lost while a goal runs, its move_base goal is cancelled and the robot stopped
//!   ([`Output::StopMotion`], the zero twist); the goal is reported paused with a
//!   `SERVICE_UNAVAILABLE (252)` error.
//! - A goal waiting for its plan when the link is lost gets that coded error at once (never
//!   later than the plan timeout) and waits; any plan that arrives while the link is down is
//!   dropped. No plan is requested while the link is down: a new goal waits the same way.
//! - When the link is back within [`ExecConfig::link_resume_within`]
//!   (`execution.link_resume_within_s`, default 20 s) of the loss, the goal is planned again
//!   from the robot's current pose (a new request; it does not count against `max_replans`)
//!   and the new plan is checked as every plan is (it must start where the robot is);
//!   otherwise the goal fails (`SERVICE_UNAVAILABLE`) and the robot stays stopped. Nothing
//!   resumes by itself later: a failed goal must be sent again.

use std::time::{Duration, Instant};

use vitastar_core::{MapInfo, Pose2};
use vitastar_proto::{
    ErrorCode, ErrorReply, PlanState, PlanStatus, Planner, PoseSpec, RobotGoal, RobotPlan,
};

use crate::localisation::LocalisationError;
use crate::waypoints;

/// actionlib_msgs/GoalStatus codes.
pub mod goal_status {
    pub const PENDING: u8 = 0;
    pub const ACTIVE: u8 = 1;
    pub const PREEMPTED: u8 = 2;
    pub const SUCCEEDED: u8 = 3;
    pub const ABORTED: u8 = 4;
    pub const REJECTED: u8 = 5;
    pub const PREEMPTING: u8 = 6;
    pub const RECALLING: u8 = 7;
    pub const RECALLED: u8 = 8;
    pub const LOST: u8 = 9;

    pub fn name(s: u8) -> &'static str {
        match s {
            PENDING => "PENDING",
            ACTIVE => "ACTIVE",
            PREEMPTED => "PREEMPTED",
            SUCCEEDED => "SUCCEEDED",
            ABORTED => "ABORTED",
            REJECTED => "REJECTED",
            PREEMPTING => "PREEMPTING",
            RECALLING => "RECALLING",
            RECALLED => "RECALLED",
            LOST => "LOST",
            _ => "UNKNOWN",
        }
    }
}

/// Parameters of goal execution (from the robot profile).
#[derive(Clone, Debug, PartialEq)]
pub struct ExecConfig {
    pub robot_id: String,
    pub map_id: String,
    pub map_frame: String,
    pub planner: Planner,
    pub goal_tolerance_m: f64,
    pub waypoint_spacing_m: f64,
    pub blocked_progress_m: f64,
    pub blocked_after: Duration,
    pub max_replans: u32,
    pub plan_timeout: Duration,
    /// A plan must start within this distance of the robot, metres.
    pub start_tolerance_m: f64,
    /// The next waypoint is sent once the robot is this close to the current one, metres.
    pub lookahead_m: f64,
    /// No move_base status for this long while a goal runs: the action server is gone.
    pub status_timeout: Duration,
    /// A goal waiting for a fresh pose fails after this long.
    pub resume_within: Duration,
    /// No answer from the planner side for this long means the link is lost (for messages:
    /// the adapter's link watch decides).
    pub link_timeout: Duration,
    /// A goal paused for a lost planner link fails when the link is not back within this long.
    pub link_resume_within: Duration,
}

impl ExecConfig {
    /// What the robot tells the planner its budget is (`RobotGoal::timeout_ms`): its own plan
    /// timeout less the time the answer needs to travel back
    /// (`vitastar_proto::limits::PLAN_REPLY_MARGIN_MS`), at least 1 ms.
    pub fn planner_budget_ms(&self) -> u32 {
        let ms = self.plan_timeout.as_millis().min(u32::MAX as u128) as u32;
        ms.saturating_sub(vitastar_proto::limits::PLAN_REPLY_MARGIN_MS)
            .clamp(1, vitastar_proto::limits::MAX_TIMEOUT_MS)
    }
}

/// Where a goal came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GoalOrigin {
    /// The adapter's ROS goal topic (RViz): the adapter publishes it to the planner.
    Ros,
    /// A [`RobotGoal`] someone else published on Zenoh: the planner answers it already.
    Zenoh { goal_id: u64 },
}

/// What the state machine reacts to.
#[derive(Clone, Debug, PartialEq)]
pub enum Input {
    /// A goal, or why the goal message could not be read.
    Goal {
        goal: Result<PoseSpec, ErrorReply>,
        origin: GoalOrigin,
    },
    /// The planner's answer on `vitastar/robot/<id>/plan`.
    Plan(Box<RobotPlan>),
    /// A move_base action result.
    MoveBaseResult {
        id: String,
        status: u8,
        text: String,
    },
    /// The geometry of the current map (to refuse goals off the map before planning).
    MapInfo(MapInfo),
    /// move_base's status (`actionlib_msgs/GoalStatusArray` on `<ns>/status`): the goals it
    /// knows, by id, with their status codes.
    MoveBaseStatus { goals: Vec<(String, u8)> },
    /// The map was replaced: map-ingest announced this revision.
    MapChanged { revision: u64 },
    /// Stop: cancel the goal `goal_id` (any goal: `None`) and stop the robot.
    Cancel {
        goal_id: Option<u64>,
        reason: String,
    },
    /// The planner became unreachable (`up` false: no answer over the robot link for
    /// [`ExecConfig::link_timeout`]) or reachable again; `why` says what was seen.
    PlannerLink { up: bool, why: String },
    /// Time passes.
    Tick,
}

/// What the ROS and Zenoh sides must do.
#[derive(Clone, Debug, PartialEq)]
pub enum Output {
    /// Publish on `vitastar/robot/<id>/goal`.
    RequestPlan(RobotGoal),
    /// Publish as nav_msgs/Path (forward-facing poses, map frame).
    PublishPath(Vec<Pose2>),
    /// Send as a move_base action goal.
    SendWaypoint { id: String, pose: Pose2 },
    /// Cancel a move_base action goal.
    Cancel { id: String },
    /// Publish on `vitastar/robot/<id>/status`.
    Status(PlanStatus),
    /// Command zero velocity where the profile allows the adapter to (move_base may be gone).
    StopMotion { reason: String },
}

#[derive(Clone, Debug)]
struct Active {
    goal_id: u64,
    target: PoseSpec,
    replans: u32,
    /// Number of the plan being executed (part of the move_base goal ids).
    attempt: u32,
    /// Plans executed so far.
    plans: u32,
    /// The planner has been asked already (a goal from Zenoh is its own request).
    requested: bool,
}

#[derive(Clone, Debug)]
enum Phase {
    Idle,
    WaitingForPose {
        since: Instant,
    },
    Planning {
        since: Instant,
    },
    /// Paused (or not yet planned) because the planner is unreachable: since when, and why.
    WaitingForLink {
        since: Instant,
        why: String,
    },
    Executing {
        waypoints: Vec<Pose2>,
        index: usize,
        /// The move_base goal id of the waypoint being driven to.
        move_base_id: String,
        best_dist: f64,
        best_at: Instant,
        /// When the current waypoint went to move_base.
        sent_at: Instant,
        /// move_base listed the current waypoint's goal in its status.
        acknowledged: bool,
    },
}

/// The state machine of one robot.
#[derive(Debug)]
pub struct Executor {
    cfg: ExecConfig,
    next_goal_id: u64,
    active: Option<Active>,
    phase: Phase,
    map_info: Option<MapInfo>,
    /// The newest revision of the map announced (`vitastar/map/<id>/changed`): plans on an
    /// older one are refused.
    newest_revision: Option<u64>,
    /// When move_base's status last arrived.
    last_status: Option<Instant>,
    /// Why the planner is unreachable (`None`: it is reachable, as assumed at start).
    link_down: Option<String>,
}

/// The coded error of a lost planner link: `SERVICE_UNAVAILABLE (252): the planner is
/// unreachable: <why>`.
pub fn link_error(why: &str) -> String {
    ErrorReply::new(
        ErrorCode::ServiceUnavailable,
        format!("the planner is unreachable: {why}"),
    )
    .to_string()
}

fn dist(a: Pose2, x: f64, y: f64) -> f64 {
    (a.x - x).hypot(a.y - y)
}

impl Executor {
    /// `first_goal_id` numbers the first goal from ROS (later ones count up).
    pub fn new(cfg: ExecConfig, first_goal_id: u64) -> Self {
        Self {
            cfg,
            next_goal_id: first_goal_id,
            active: None,
            phase: Phase::Idle,
            map_info: None,
            newest_revision: None,
            last_status: None,
            link_down: None,
        }
    }

    /// The goal being worked on, if any.
    pub fn active_goal(&self) -> Option<u64> {
        self.active.as_ref().map(|a| a.goal_id)
    }

    /// A short name of the current phase, for logs and tests.
    pub fn phase_name(&self) -> &'static str {
        match self.phase {
            Phase::Idle => "idle",
            Phase::WaitingForPose { .. } => "waiting-for-pose",
            Phase::Planning { .. } => "planning",
            Phase::WaitingForLink { .. } => "waiting-for-link",
            Phase::Executing { .. } => "executing",
        }
    }

    /// Handles one input given the localisation at `now`.
    pub fn handle(
        &mut self,
        input: Input,
        pose: Result<Pose2, LocalisationError>,
        now: Instant,
    ) -> Vec<Output> {
        let mut out = Vec::new();
        match input {
            Input::Goal { goal, origin } => self.on_goal(goal, origin, &pose, now, &mut out),
            Input::Plan(plan) => self.on_plan(*plan, &pose, now, &mut out),
            Input::MoveBaseResult { id, status, text } => {
                self.on_result(&id, status, &text, &pose, now, &mut out)
            }
            Input::MoveBaseStatus { goals } => self.on_status(&goals, now, &mut out),
            Input::MapInfo(info) => self.map_info = Some(info),
            Input::MapChanged { revision } => {
                self.newest_revision =
                    Some(self.newest_revision.map_or(revision, |r| r.max(revision)));
                if matches!(self.phase, Phase::Planning { .. } | Phase::Executing { .. }) {
                    let why = format!("the map changed to revision {revision}");
                    self.replan(&why, true, &pose, now, &mut out);
                }
            }
            Input::Cancel { goal_id, reason } => self.on_cancel(goal_id, &reason, &mut out),
            Input::PlannerLink { up, why } => self.on_link(up, why, &pose, now, &mut out),
            Input::Tick => self.on_tick(&pose, now, &mut out),
        }
        out
    }

    fn status(&self, goal_id: u64, state: PlanState, message: impl Into<String>) -> Output {
        let (index, n) = match &self.phase {
            Phase::Executing {
                waypoints, index, ..
            } => (*index as u32, waypoints.len() as u32),
            _ => (0, 0),
        };
        Output::Status(
            PlanStatus::new(self.cfg.robot_id.clone(), goal_id, state, message)
                .with_progress(index, n),
        )
    }

    /// Ends the active goal in a terminal state.
    fn finish(&mut self, state: PlanState, message: String, out: &mut Vec<Output>) {
        if let Some(a) = &self.active {
            out.push(self.status(a.goal_id, state, message));
        }
        self.active = None;
        self.phase = Phase::Idle;
    }

    fn cancel_running(&mut self, out: &mut Vec<Output>) {
        if let Phase::Executing { move_base_id, .. } = &self.phase {
            out.push(Output::Cancel {
                id: move_base_id.clone(),
            });
        }
    }

    fn on_goal(
        &mut self,
        goal: Result<PoseSpec, ErrorReply>,
        origin: GoalOrigin,
        pose: &Result<Pose2, LocalisationError>,
        now: Instant,
        out: &mut Vec<Output>,
    ) {
        let goal_id = match origin {
            GoalOrigin::Ros => self.next_goal_id,
            GoalOrigin::Zenoh { goal_id } => goal_id,
        };
        if self.active.as_ref().is_some_and(|a| a.goal_id == goal_id) {
            // Our own goal coming back, or a repeated publication: nothing new.
            return;
        }
        self.next_goal_id = self.next_goal_id.max(goal_id.saturating_add(1));
        if self.active.is_some() {
            self.cancel_running(out);
            self.finish(
                PlanState::Cancelled,
                format!("replaced by goal {goal_id}"),
                out,
            );
        }
        let target = match goal {
            Ok(t) => t,
            Err(e) => {
                out.push(self.status(goal_id, PlanState::Failed, e.to_string()));
                return;
            }
        };
        if !(target.x.is_finite() && target.y.is_finite() && target.yaw.is_none_or(f64::is_finite))
        {
            let e = ErrorReply::new(
                ErrorCode::BadRequest,
                format!("goal must be finite, got {target:?}"),
            );
            out.push(self.status(goal_id, PlanState::Failed, e.to_string()));
            return;
        }
        if let Some(info) = &self.map_info
            && info.world_to_cell(target.x, target.y).is_none()
        {
            let e = ErrorReply::new(
                ErrorCode::GoalOutsideMap,
                format!(
                    "goal ({:.3}, {:.3}) m is outside the map `{}` ({} x {} cells of {} m)",
                    target.x, target.y, self.cfg.map_id, info.width, info.height, info.resolution
                ),
            );
            out.push(self.status(goal_id, PlanState::Failed, e.to_string()));
            return;
        }
        self.active = Some(Active {
            goal_id,
            target,
            replans: 0,
            attempt: 0,
            plans: 0,
            requested: matches!(origin, GoalOrigin::Zenoh { .. }),
        });
        out.push(self.status(
            goal_id,
            PlanState::Accepted,
            format!("goal ({:.3}, {:.3}) m", target.x, target.y),
        ));
        self.start_planning(pose, now, "", out);
    }

    /// Asks the planner (or waits for a fresh pose first).
    fn start_planning(
        &mut self,
        pose: &Result<Pose2, LocalisationError>,
        now: Instant,
        why: &str,
        out: &mut Vec<Output>,
    ) {
        let Some(a) = self.active.as_mut() else {
            return;
        };
        let goal_id = a.goal_id;
        match pose {
            Err(e) => {
                let since = match self.phase {
                    Phase::WaitingForPose { since } => since,
                    _ => now,
                };
                self.phase = Phase::WaitingForPose { since };
                let msg = format!("{why}waiting for localisation: {e}");
                out.push(self.status(goal_id, PlanState::Accepted, msg));
            }
            Ok(_) if self.link_down.is_some() => {
                // The planner cannot be asked: the request is made when the link is back.
                a.requested = false;
                let lost = self.link_down.clone().unwrap_or_default();
                let since = match &self.phase {
                    Phase::WaitingForLink { since, .. } => *since,
                    _ => now,
                };
                let msg = format!("{why}waiting for the planner: {}", link_error(&lost));
                self.phase = Phase::WaitingForLink { since, why: lost };
                out.push(self.status(goal_id, PlanState::Accepted, msg));
            }
            Ok(p) => {
                if !a.requested {
                    let mut g = RobotGoal::new(
                        self.cfg.robot_id.clone(),
                        goal_id,
                        self.cfg.map_id.clone(),
                        a.target,
                        self.cfg.planner,
                    );
                    g.frame_id = self.cfg.map_frame.clone();
                    g.start = Some(PoseSpec::new(p.x, p.y, Some(p.yaw)));
                    g.tolerance_m = Some(self.cfg.goal_tolerance_m);
                    g.timeout_ms = Some(self.cfg.planner_budget_ms());
                    out.push(Output::RequestPlan(g));
                }
                a.requested = false;
                self.phase = Phase::Planning { since: now };
                let msg = format!("{why}planning from ({:.3}, {:.3}) m", p.x, p.y);
                out.push(self.status(goal_id, PlanState::Planning, msg));
            }
        }
    }

    /// Re-plans the active goal from the current pose; `counts` makes it count against the limit.
    fn replan(
        &mut self,
        reason: &str,
        counts: bool,
        pose: &Result<Pose2, LocalisationError>,
        now: Instant,
        out: &mut Vec<Output>,
    ) {
        let Some(a) = self.active.as_mut() else {
            return;
        };
        if counts {
            a.replans += 1;
            if a.replans > self.cfg.max_replans {
                let msg = format!("{reason}; gave up after {} re-plans", self.cfg.max_replans);
                self.cancel_running(out);
                self.finish(PlanState::Failed, msg, out);
                return;
            }
        }
        a.requested = false;
        self.cancel_running(out);
        self.start_planning(pose, now, &format!("re-planning ({reason}): "), out);
    }

    fn check_plan(
        &self,
        plan: &vitastar_proto::Plan,
        robot: Pose2,
        target: PoseSpec,
    ) -> Result<(), String> {
        plan.check_followable(&self.cfg.map_frame, &self.cfg.map_id)?;
        if let Some(newest) = self.newest_revision
            && plan.map_revision < newest
        {
            return Err(format!(
                "the plan is on revision {} of map `{}`, revision {newest} is out",
                plan.map_revision, self.cfg.map_id
            ));
        }
        let (first, last) = (&plan.poses[0], &plan.poses[plan.poses.len() - 1]);
        let d0 = dist(robot, first.x, first.y);
        if d0 > self.cfg.start_tolerance_m {
            return Err(format!(
                "the plan starts {d0:.3} m from the robot (limit {:.3} m)",
                self.cfg.start_tolerance_m
            ));
        }
        let d1 = (last.x - target.x).hypot(last.y - target.y);
        let limit = self.cfg.goal_tolerance_m + 0.25;
        if d1 > limit {
            return Err(format!(
                "the plan ends {d1:.3} m from the goal (limit {limit:.3} m)"
            ));
        }
        Ok(())
    }

    fn on_plan(
        &mut self,
        rp: RobotPlan,
        pose: &Result<Pose2, LocalisationError>,
        now: Instant,
        out: &mut Vec<Output>,
    ) {
        let Some(mut a) = self.active.clone() else {
            return;
        };
        if rp.goal_id != a.goal_id || !matches!(self.phase, Phase::Planning { .. }) {
            return;
        }
        if let Some(e) = rp.error {
            self.finish(PlanState::Failed, format!("planner: {e}"), out);
            return;
        }
        let Some(plan) = rp.plan else {
            self.finish(
                PlanState::Failed,
                "invalid plan: the reply has neither a plan nor an error".into(),
                out,
            );
            return;
        };
        let robot = match pose {
            Ok(p) => *p,
            Err(_) => {
                // The plan may be fine but the robot is not where we know: plan again later.
                self.start_planning(pose, now, "plan dropped: ", out);
                return;
            }
        };
        if let Err(why) = self.check_plan(&plan, robot, a.target) {
            self.finish(PlanState::Failed, format!("invalid plan: {why}"), out);
            return;
        }
        let pts: Vec<Pose2> = plan
            .poses
            .iter()
            .map(|p| Pose2::new(p.x, p.y, p.yaw))
            .collect();
        let final_yaw = a.target.yaw.unwrap_or(pts[pts.len() - 1].yaw);
        let path = waypoints::forward_headings(&pts, final_yaw);
        let wps = waypoints::waypoints(&path, self.cfg.waypoint_spacing_m);
        out.push(Output::PublishPath(path));
        // Every executed plan numbers its move_base goals afresh: ids are never reused.
        a.attempt = a.plans;
        if let Some(active) = self.active.as_mut() {
            active.attempt = a.plans;
            active.plans += 1;
        }
        let move_base_id = self.move_base_id(&a, 0);
        out.push(Output::SendWaypoint {
            id: move_base_id.clone(),
            pose: wps[0],
        });
        let n = wps.len();
        self.phase = Phase::Executing {
            best_dist: dist(robot, wps[0].x, wps[0].y),
            waypoints: wps,
            index: 0,
            move_base_id,
            best_at: now,
            sent_at: now,
            acknowledged: false,
        };
        let msg = format!("following {n} waypoints, {:.2} m", plan.length_m);
        out.push(self.status(a.goal_id, PlanState::Executing, msg));
    }

    /// The move_base goal id of waypoint `index` of an attempt at a goal.
    fn move_base_id(&self, a: &Active, index: usize) -> String {
        format!(
            "vitastar-{}-{}-{}-{}",
            self.cfg.robot_id, a.goal_id, a.attempt, index
        )
    }

    fn on_result(
        &mut self,
        id: &str,
        status: u8,
        text: &str,
        pose: &Result<Pose2, LocalisationError>,
        now: Instant,
        out: &mut Vec<Output>,
    ) {
        let Some(a) = self.active.clone() else { return };
        let Phase::Executing {
            waypoints,
            index,
            move_base_id,
            ..
        } = &self.phase
        else {
            return;
        };
        if move_base_id != id {
            return;
        }
        let (index, n) = (*index, waypoints.len());
        match status {
            goal_status::SUCCEEDED => {
                let next = index + 1;
                if next == n {
                    if let Phase::Executing { index, .. } = &mut self.phase {
                        *index = next;
                    }
                    self.finish(
                        PlanState::Succeeded,
                        format!("reached the goal after {n} waypoints"),
                        out,
                    );
                    return;
                }
                match pose {
                    Err(e) => {
                        self.phase = Phase::WaitingForPose { since: now };
                        out.push(self.status(
                            a.goal_id,
                            PlanState::Executing,
                            format!("paused: {e}"),
                        ));
                    }
                    Ok(p) => self.advance(&a, next, *p, now, out),
                }
            }
            goal_status::ABORTED | goal_status::REJECTED => {
                let reason = format!(
                    "move_base {} waypoint {index}: {text}",
                    goal_status::name(status)
                );
                // The goal is over on the move_base side: nothing to cancel.
                self.phase = Phase::Idle;
                self.replan(&reason, true, pose, now, out);
            }
            goal_status::PREEMPTED | goal_status::RECALLED => {
                let msg = format!(
                    "move_base {} waypoint {index} (another client took over): {text}",
                    goal_status::name(status)
                );
                self.finish(PlanState::Cancelled, msg, out);
            }
            _ => {}
        }
    }

    /// Sends waypoint `next` of the running plan (the robot is at `robot`): a new move_base
    /// goal, which preempts the one before.
    fn advance(
        &mut self,
        a: &Active,
        next: usize,
        robot: Pose2,
        now: Instant,
        out: &mut Vec<Output>,
    ) {
        let Phase::Executing { waypoints, .. } = &self.phase else {
            return;
        };
        let (wp, n) = (waypoints[next], waypoints.len());
        let move_base_id = self.move_base_id(a, next);
        out.push(Output::SendWaypoint {
            id: move_base_id.clone(),
            pose: wp,
        });
        if let Phase::Executing {
            index,
            move_base_id: m,
            best_dist,
            best_at,
            sent_at,
            acknowledged,
            ..
        } = &mut self.phase
        {
            *index = next;
            *m = move_base_id;
            *best_dist = dist(robot, wp.x, wp.y);
            *best_at = now;
            *sent_at = now;
            *acknowledged = false;
        }
        out.push(self.status(
            a.goal_id,
            PlanState::Executing,
            format!("waypoint {next} of {n}"),
        ));
    }

    /// Ends the running goal because move_base cannot drive it (lost, or the server is gone).
    fn move_base_failed(&mut self, why: String, out: &mut Vec<Output>) {
        self.cancel_running(out);
        out.push(Output::StopMotion {
            reason: why.clone(),
        });
        self.finish(PlanState::Failed, why, out);
    }

    fn on_status(&mut self, goals: &[(String, u8)], now: Instant, out: &mut Vec<Output>) {
        self.last_status = Some(now);
        let Phase::Executing {
            move_base_id,
            acknowledged,
            index,
            ..
        } = &mut self.phase
        else {
            return;
        };
        let Some(&(_, status)) = goals.iter().find(|(id, _)| id == move_base_id) else {
            return;
        };
        *acknowledged = true;
        if status == goal_status::LOST {
            let why =
                format!("move_base lost waypoint {index} (goal `{move_base_id}` reported LOST)");
            self.move_base_failed(why, out);
        }
    }

    fn on_cancel(&mut self, goal_id: Option<u64>, reason: &str, out: &mut Vec<Output>) {
        let Some(a) = &self.active else { return };
        if goal_id.is_some_and(|g| g != a.goal_id) {
            return;
        }
        if matches!(self.phase, Phase::Executing { .. }) {
            self.cancel_running(out);
            out.push(Output::StopMotion {
                reason: reason.to_string(),
            });
        }
        self.finish(PlanState::Cancelled, format!("stopped: {reason}"), out);
    }

    fn on_link(
        &mut self,
        up: bool,
        why: String,
        pose: &Result<Pose2, LocalisationError>,
        now: Instant,
        out: &mut Vec<Output>,
    ) {
        if up {
            if self.link_down.take().is_none() {
                return;
            }
            if let Phase::WaitingForLink { .. } = self.phase {
                // Planned afresh from where the robot is now; never the plan from before.
                if let Some(a) = self.active.as_mut() {
                    a.requested = false;
                }
                self.start_planning(pose, now, &format!("the planner is back ({why}): "), out);
            }
            return;
        }
        let first = self.link_down.is_none();
        self.link_down = Some(why.clone());
        if !first {
            return;
        }
        let Some(a) = self.active.clone() else { return };
        let state = match self.phase {
            Phase::Executing { .. } => {
                self.cancel_running(out);
                out.push(Output::StopMotion {
                    reason: format!("the planner is unreachable: {why}"),
                });
                PlanState::Executing
            }
            Phase::Planning { .. } => PlanState::Planning,
            // Waiting for a pose: the link is checked when planning starts.
            Phase::Idle | Phase::WaitingForPose { .. } | Phase::WaitingForLink { .. } => return,
        };
        let msg = format!(
            "paused, the robot is stopped until the planner is back (at most {:.1} s): {}",
            self.cfg.link_resume_within.as_secs_f64(),
            link_error(&why)
        );
        self.phase = Phase::WaitingForLink { since: now, why };
        out.push(self.status(a.goal_id, state, msg));
    }

    fn on_tick(
        &mut self,
        pose: &Result<Pose2, LocalisationError>,
        now: Instant,
        out: &mut Vec<Output>,
    ) {
        let Some(a) = self.active.clone() else { return };
        enum Then {
            Nothing,
            Plan,
            Timeout,
            NotResumed,
            LinkNotBack(String),
            Pause(String),
            Blocked(String),
            Advance(usize, Pose2),
            MoveBaseGone(String),
        }
        let status_timeout = self.cfg.status_timeout;
        let silent_since = |sent_at: Instant, last: Option<Instant>| {
            let from = last.map_or(sent_at, |t| t.max(sent_at));
            now.saturating_duration_since(from) > status_timeout
        };
        let then = match &mut self.phase {
            Phase::Idle => Then::Nothing,
            Phase::WaitingForPose { since } => {
                if pose.is_ok() {
                    Then::Plan
                } else if now.saturating_duration_since(*since) > self.cfg.resume_within {
                    Then::NotResumed
                } else {
                    Then::Nothing
                }
            }
            Phase::WaitingForLink { since, why } => {
                if now.saturating_duration_since(*since) > self.cfg.link_resume_within {
                    Then::LinkNotBack(why.clone())
                } else {
                    Then::Nothing
                }
            }
            Phase::Planning { since } => {
                if now.saturating_duration_since(*since) > self.cfg.plan_timeout {
                    Then::Timeout
                } else {
                    Then::Nothing
                }
            }
            Phase::Executing {
                waypoints,
                index,
                best_dist,
                best_at,
                sent_at,
                acknowledged,
                move_base_id,
            } => {
                if silent_since(*sent_at, self.last_status) {
                    Then::MoveBaseGone(format!(
                        "no move_base status for {:.1} s while driving to waypoint {index}: \
                         the action server is gone",
                        status_timeout.as_secs_f64()
                    ))
                } else if !*acknowledged && now.saturating_duration_since(*sent_at) > status_timeout
                {
                    Then::Blocked(format!(
                        "move_base never listed goal `{move_base_id}` in {:.1} s",
                        status_timeout.as_secs_f64()
                    ))
                } else {
                    match pose {
                        Err(e) => Then::Pause(format!("paused: {e}")),
                        Ok(p) => {
                            let wp = waypoints[*index];
                            let d = dist(*p, wp.x, wp.y);
                            let last = waypoints.len() - 1;
                            if *index < last && d <= self.cfg.lookahead_m {
                                // The first waypoint beyond the lookahead, or the last one.
                                let next = (*index + 1..last)
                                    .find(|&j| {
                                        dist(*p, waypoints[j].x, waypoints[j].y)
                                            > self.cfg.lookahead_m
                                    })
                                    .unwrap_or(last);
                                Then::Advance(next, *p)
                            } else if d <= *best_dist - self.cfg.blocked_progress_m {
                                *best_dist = d;
                                *best_at = now;
                                Then::Nothing
                            } else if now.saturating_duration_since(*best_at)
                                > self.cfg.blocked_after
                            {
                                Then::Blocked(format!(
                                    "blocked: less than {:.2} m of progress in {:.1} s",
                                    self.cfg.blocked_progress_m,
                                    self.cfg.blocked_after.as_secs_f64()
                                ))
                            } else {
                                Then::Nothing
                            }
                        }
                    }
                }
            }
        };
        match then {
            Then::Nothing => {}
            Then::Plan => self.start_planning(pose, now, "localisation is back: ", out),
            Then::Timeout => {
                let e = ErrorReply::new(
                    ErrorCode::Timeout,
                    format!(
                        "no plan within {:.1} s (is astar-search running and does it serve map `{}`?)",
                        self.cfg.plan_timeout.as_secs_f64(),
                        self.cfg.map_id
                    ),
                );
                self.finish(PlanState::Failed, e.to_string(), out);
            }
            Then::NotResumed => {
                let why = match pose {
                    Err(e) => format!(": {e}"),
                    Ok(_) => String::new(),
                };
                let msg = format!(
                    "localisation did not come back within {:.1} s{why}",
                    self.cfg.resume_within.as_secs_f64()
                );
                self.finish(PlanState::Failed, msg, out);
            }
            Then::LinkNotBack(why) => {
                let msg = format!(
                    "the planner link did not come back within {:.1} s: {}",
                    self.cfg.link_resume_within.as_secs_f64(),
                    link_error(&why)
                );
                self.finish(PlanState::Failed, msg, out);
            }
            Then::Pause(msg) => {
                self.cancel_running(out);
                self.phase = Phase::WaitingForPose { since: now };
                out.push(self.status(a.goal_id, PlanState::Executing, msg));
            }
            Then::Advance(next, p) => self.advance(&a, next, p, now, out),
            Then::Blocked(reason) => self.replan(&reason, true, pose, now, out),
            Then::MoveBaseGone(why) => self.move_base_failed(why, out),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests;
