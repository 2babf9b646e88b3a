//! What a robot (its ROS adapter, or the mock robot) and the planner say to each other:
//! `vitastar/robot/<id>/{pose,goal,plan,status,cancel}`.
//!
//! The exchange: the adapter publishes its pose continuously; when a goal arrives on the robot
//! side (RViz, a mission) the adapter publishes a [`RobotGoal`] and a [`PlanStatus`]
//! `accepted`; astar-search plans from the goal's `start` (or the last pose it saw) and
//! publishes a [`RobotPlan`]; the adapter executes it and reports `executing`, then
//! `succeeded`, `failed` or `cancelled`, with waypoint progress. A [`RobotCancel`] stops the
//! robot: the adapter cancels its move_base goal and reports the goal `cancelled`.

use serde::{Deserialize, Serialize};

use crate::PROTOCOL_VERSION;
use crate::codec::Message;
use crate::error::ErrorReply;
use crate::plan::{Plan, Planner, PoseMsg, PoseSpec};

/// A robot's pose, stamped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotPose {
    pub version: u16,
    pub robot_id: String,
    /// Frame of the pose (normally `map`).
    pub frame_id: String,
    /// Nanoseconds since the Unix epoch.
    pub stamp_ns: u64,
    pub pose: PoseMsg,
}

impl RobotPose {
    pub fn new(
        robot_id: impl Into<String>,
        frame_id: impl Into<String>,
        stamp_ns: u64,
        pose: PoseMsg,
    ) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            robot_id: robot_id.into(),
            frame_id: frame_id.into(),
            stamp_ns,
            pose,
        }
    }
}

impl Message for RobotPose {
    const NAME: &'static str = "RobotPose";
}

/// A navigation goal for one robot. Only the robot's adapter may publish it (ACL).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotGoal {
    pub version: u16,
    pub robot_id: String,
    /// Chosen by the publisher, increasing; plans and statuses refer to it.
    pub goal_id: u64,
    pub map_id: String,
    pub frame_id: String,
    pub stamp_ns: u64,
    /// Where to plan from; `None`: the robot's last published pose.
    pub start: Option<PoseSpec>,
    pub goal: PoseSpec,
    pub planner: Planner,
    /// Goal tolerance in metres; `None`: the planner's default.
    pub tolerance_m: Option<f64>,
    /// How long the robot waits for the plan, less the time the answer needs to travel back
    /// (milliseconds, 1..=[`crate::limits::MAX_TIMEOUT_MS`]): astar-search plans within it (or
    /// its own `--plan-timeout-ms`, whichever is less) and answers `TIMEOUT` otherwise. `None`:
    /// the planner's budget. Absent in goals from versions before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timeout_ms: Option<u32>,
    /// The cost model to plan with, as [`crate::PlanRequest::cost_model`] (`None`: the map's
    /// own). Absent in goals from versions before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost_model: Option<crate::CostModel>,
    /// The costmap parameters, as [`crate::PlanRequest::costmap`]. Absent in goals from
    /// versions before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub costmap: Option<crate::CostmapParams>,
}

impl RobotGoal {
    pub fn new(
        robot_id: impl Into<String>,
        goal_id: u64,
        map_id: impl Into<String>,
        goal: PoseSpec,
        planner: Planner,
    ) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            robot_id: robot_id.into(),
            goal_id,
            map_id: map_id.into(),
            frame_id: "map".into(),
            stamp_ns: crate::now_ns(),
            start: None,
            goal,
            planner,
            tolerance_m: None,
            timeout_ms: None,
            cost_model: None,
            costmap: None,
        }
    }
}

impl Message for RobotGoal {
    const NAME: &'static str = "RobotGoal";
}

/// The planner's answer to a [`RobotGoal`]: exactly one of `plan` and `error` is set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotPlan {
    pub version: u16,
    pub robot_id: String,
    pub goal_id: u64,
    pub plan: Option<Plan>,
    pub error: Option<ErrorReply>,
}

impl RobotPlan {
    pub fn ok(robot_id: impl Into<String>, goal_id: u64, plan: Plan) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            robot_id: robot_id.into(),
            goal_id,
            plan: Some(plan),
            error: None,
        }
    }
    pub fn err(robot_id: impl Into<String>, goal_id: u64, error: ErrorReply) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            robot_id: robot_id.into(),
            goal_id,
            plan: None,
            error: Some(error),
        }
    }
}

impl Message for RobotPlan {
    const NAME: &'static str = "RobotPlan";
}

/// A stop for one robot, on `vitastar/robot/<id>/cancel` (operators, by the ACL): the robot
/// adapter cancels the goal it executes (its move_base goal too) and stops the robot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotCancel {
    pub version: u16,
    pub robot_id: String,
    /// The goal to stop; `None`: whatever goal the robot is working on.
    pub goal_id: Option<u64>,
    /// Why, for the robot's log and the goal's final status.
    pub reason: String,
    pub stamp_ns: u64,
}

impl RobotCancel {
    pub fn new(
        robot_id: impl Into<String>,
        goal_id: Option<u64>,
        reason: impl Into<String>,
    ) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            robot_id: robot_id.into(),
            goal_id,
            reason: reason.into(),
            stamp_ns: crate::now_ns(),
        }
    }
}

impl RobotCancel {
    /// What the robot reports as the cause of the stop: `stop requested on zenoh`, and the
    /// reason after a colon when there is one.
    pub fn describe(&self) -> String {
        if self.reason.is_empty() {
            "stop requested on zenoh".to_string()
        } else {
            format!("stop requested on zenoh: {}", self.reason)
        }
    }
}

impl Message for RobotCancel {
    const NAME: &'static str = "RobotCancel";
}

/// Where a goal stands. Travels as a lower-case string.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlanState {
    Accepted,
    Planning,
    Executing,
    Succeeded,
    Failed,
    Cancelled,
}

impl PlanState {
    /// True for the states a goal does not leave.
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            PlanState::Succeeded | PlanState::Failed | PlanState::Cancelled
        )
    }
}

/// Published by the robot adapter on `vitastar/robot/<id>/status`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanStatus {
    pub version: u16,
    pub robot_id: String,
    pub goal_id: u64,
    pub state: PlanState,
    /// Human-readable detail (the error for `failed`).
    pub message: String,
    /// Index of the next waypoint of the plan being followed.
    pub waypoint: u32,
    /// Number of waypoints of that plan (0 before a plan arrived).
    pub waypoints: u32,
    pub stamp_ns: u64,
}

impl PlanStatus {
    pub fn new(
        robot_id: impl Into<String>,
        goal_id: u64,
        state: PlanState,
        message: impl Into<String>,
    ) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            robot_id: robot_id.into(),
            goal_id,
            state,
            message: message.into(),
            waypoint: 0,
            waypoints: 0,
            stamp_ns: crate::now_ns(),
        }
    }

    pub fn with_progress(mut self, waypoint: u32, waypoints: u32) -> Self {
        self.waypoint = waypoint;
        self.waypoints = waypoints;
        self
    }
}

impl Message for PlanStatus {
    const NAME: &'static str = "PlanStatus";
}
