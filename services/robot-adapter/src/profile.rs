//! Robot profiles: frames, topic names, footprint, speed limits and execution parameters of one
//! robot. The shipped profiles live in `deploy/robots/<robot>.yaml` and are built into the
//! binary; an edited copy can be loaded from a file.

use serde::Deserialize;

use crate::localisation::{Axes, MocapTransform, Mount, Quat};

/// The profile files shipped in `deploy/robots/`, by robot name.
pub const BUILTIN: &[(&str, &str)] = vitastar_svc::robots::BUILTIN;

/// Why a profile cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    #[error("unknown robot `{0}` (built-in profiles: spot, go1)")]
    UnknownRobot(String),
    #[error("cannot read profile {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("invalid profile {origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("invalid profile {origin}: `{field}` {message}")]
    Invalid {
        origin: String,
        field: &'static str,
        message: String,
    },
}

/// ROS frame names.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Frames {
    pub map: String,
    pub odom: String,
    pub base: String,
}

/// ROS topic names.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Topics {
    /// Where the adapter takes goals from (geometry_msgs/PoseStamped in the map frame, RViz's
    /// "2D Nav Goal" with `deploy/rviz/vit_astar.rviz`). Never a topic move_base consumes
    /// (`move_base_simple/goal`, the action topics): move_base's own planner would drive the
    /// robot as well. Default `/vit_astar/goal`.
    #[serde(default = "default_goal_topic", alias = "simple_goal")]
    pub goal: String,
    pub move_base: String,
    pub plan: String,
    pub map: String,
    /// move_base's global costmap (`nav_msgs/OccupancyGrid` from `costmap_2d`), planned on
    /// instead of `map` with `map.source: costmap`; its partial updates
    /// (`map_msgs/OccupancyGridUpdate`) come on `<costmap>_updates`. Default
    /// `/move_base/global_costmap/costmap`.
    #[serde(default = "default_costmap_topic")]
    pub costmap: String,
    /// Empty: the pose is not published to ROS.
    pub pose_out: String,
    /// The `nav_msgs/GetPlan` service answered with ViT-A* plans (the standard global-planner
    /// service). Default `/vit_astar/make_plan`; empty: not served.
    #[serde(default = "default_make_plan")]
    pub make_plan: String,
    /// A stop (`std_msgs/Empty`): the running goal is cancelled, its move_base goal too, and
    /// the robot stopped. Default `/vit_astar/cancel`; empty: not subscribed.
    #[serde(default = "default_cancel_topic")]
    pub cancel: String,
    /// Where move_base's velocity commands go (geometry_msgs/Twist): for Spot, twist_mux's
    /// lowest-priority `external` input, so a joystick always overrides navigation. The adapter
    /// publishes a zero twist here when it stops the robot (`execution.zero_twist_on_stop`);
    /// empty: never.
    pub cmd_vel: String,
}

/// The adapter's goal topic unless the profile or `--goal-topic` names another.
pub const DEFAULT_GOAL_TOPIC: &str = "/vit_astar/goal";

fn default_goal_topic() -> String {
    DEFAULT_GOAL_TOPIC.into()
}

/// Why `topic` must not be the adapter's goal topic, where move_base (action namespace
/// `move_base`) consumes it: its `move_base_simple/goal` subscription (in any namespace) or a
/// topic of its action interface.
pub fn consumed_by_move_base(topic: &str, move_base: &str) -> Option<String> {
    let mb = move_base.trim_end_matches('/');
    let t = topic.trim_end_matches('/');
    if t == "/move_base_simple/goal" || t.ends_with("/move_base_simple/goal") {
        Some(format!(
            "`{topic}` is move_base's own goal topic: its planner would drive the robot as well \
             (use `{DEFAULT_GOAL_TOPIC}`)"
        ))
    } else if t == mb || t.starts_with(&format!("{mb}/")) {
        Some(format!(
            "`{topic}` is in move_base's action namespace `{mb}` (use `{DEFAULT_GOAL_TOPIC}`)"
        ))
    } else {
        None
    }
}

/// move_base's global costmap topic (`costmap_2d` in move_base's `global_costmap` namespace).
pub const DEFAULT_COSTMAP_TOPIC: &str = "/move_base/global_costmap/costmap";

fn default_costmap_topic() -> String {
    DEFAULT_COSTMAP_TOPIC.into()
}

fn default_cost_scaling_factor() -> f64 {
    vitastar_core::costmap::DEFAULT_COST_SCALING_FACTOR
}

fn default_cancel_topic() -> String {
    "/vit_astar/cancel".into()
}

fn default_make_plan() -> String {
    "/vit_astar/make_plan".into()
}

fn default_true() -> bool {
    true
}

/// Which motion-capture driver the pose comes from (`localisation.driver`, `--localisation`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Driver {
    /// PhaseSpace's example node (the OWL SDK's psnode): `phasespace/Rigids` on
    /// `/phasespace_rigids`, no header, raw OWL millimetres in the y-up tracking frame.
    PhasespaceSdk,
    /// The `phasespace_msgs` drivers: `phasespace_msgs/Rigids` (with a `std_msgs/Header`) on
    /// `/phasespace/rigids`, already in metres and z up.
    PhasespaceMsgs,
    /// `geometry_msgs/PoseStamped`, one tracker per topic (vrpn_client_ros, mocap_optitrack);
    /// default topic `/vrpn_client_node/<robot>/pose`.
    PoseStamped,
    /// A transform between a named frame pair on `/tf` (`tf2_msgs/TFMessage`), default
    /// `odom → robot` as PhaseSpace's node broadcasts it.
    Tf,
}

impl Driver {
    /// The driver's name as in profiles and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Driver::PhasespaceSdk => "phasespace-sdk",
            Driver::PhasespaceMsgs => "phasespace-msgs",
            Driver::PoseStamped => "pose-stamped",
            Driver::Tf => "tf",
        }
    }

    /// The ROS message type the driver subscribes to.
    pub fn ros_type(self) -> &'static str {
        match self {
            Driver::PhasespaceSdk => "phasespace/Rigids",
            Driver::PhasespaceMsgs => "phasespace_msgs/Rigids",
            Driver::PoseStamped => "geometry_msgs/PoseStamped",
            Driver::Tf => "tf2_msgs/TFMessage",
        }
    }

    /// Metres per tracking unit the driver publishes (0.001: millimetres).
    pub fn default_scale(self) -> f64 {
        match self {
            Driver::PhasespaceSdk => 0.001,
            _ => 1.0,
        }
    }

    /// Axis convention the driver publishes in.
    pub fn default_axes(self) -> Axes {
        match self {
            Driver::PhasespaceSdk => Axes::YUp,
            _ => Axes::ZUp,
        }
    }
}

/// Pose of the tracking origin in the map frame, after the axis change.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Offset {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub yaw: f64,
}

/// Tracker → base mount offset: the pose of the robot base in the tracked rigid body's frame
/// (after the axis change, so x forward, z up for a tracker mounted level). Metres and
/// radians; all zero when absent.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MountOffset {
    #[serde(default)]
    pub x: f64,
    #[serde(default)]
    pub y: f64,
    #[serde(default)]
    pub z: f64,
    #[serde(default)]
    pub roll: f64,
    #[serde(default)]
    pub pitch: f64,
    #[serde(default)]
    pub yaw: f64,
}

fn default_max_clock_skew_s() -> f64 {
    0.1
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Localisation {
    pub driver: Driver,
    /// ROS topic; absent: the driver's default.
    #[serde(default)]
    pub topic: Option<String>,
    /// Rigid body id (the two PhaseSpace drivers).
    pub rigid_id: u32,
    /// Frame pair of the `tf` driver; absent: `odom` and `robot`.
    #[serde(default)]
    pub tf_parent: Option<String>,
    #[serde(default)]
    pub tf_child: Option<String>,
    /// Metres per tracking unit; absent: the driver's default (0.001 for phasespace-sdk, else 1).
    #[serde(default)]
    pub scale: Option<f64>,
    /// Tracking-frame axes; absent: the driver's default (`y_up` for phasespace-sdk, else `z_up`).
    #[serde(default)]
    pub axes: Option<Axes>,
    pub offset: Offset,
    #[serde(default)]
    pub mount: MountOffset,
    pub stale_after_s: f64,
    /// How far a message stamp may lie in the future (clock skew between the tracking host and
    /// this one) before the sample is refused, seconds. Default 0.1.
    #[serde(default = "default_max_clock_skew_s")]
    pub max_clock_skew_s: f64,
    /// Publish `map → odom` on `/tf` (as amcl does) so that `map → base` is the motion-capture
    /// pose, given the robot's `odom → base` from `/tf`. Default true; false (or
    /// `--no-map-odom-tf`) for labs that run their own localisation.
    #[serde(default = "default_true")]
    pub map_odom_tf: bool,
}

impl Localisation {
    /// The topic subscribed to (`robot` names the default pose-stamped topic).
    pub fn topic(&self, robot: &str) -> String {
        match &self.topic {
            Some(t) => t.clone(),
            None => match self.driver {
                Driver::PhasespaceSdk => "/phasespace_rigids".into(),
                Driver::PhasespaceMsgs => "/phasespace/rigids".into(),
                Driver::PoseStamped => format!("/vrpn_client_node/{robot}/pose"),
                Driver::Tf => "/tf".into(),
            },
        }
    }

    pub fn scale(&self) -> f64 {
        self.scale.unwrap_or(self.driver.default_scale())
    }

    pub fn axes(&self) -> Axes {
        self.axes.unwrap_or(self.driver.default_axes())
    }

    /// The `tf` driver's (parent, child) frames, without leading slashes.
    pub fn tf_frames(&self) -> (String, String) {
        let f = |v: &Option<String>, d: &str| {
            v.as_deref()
                .unwrap_or(d)
                .trim_start_matches('/')
                .to_string()
        };
        (f(&self.tf_parent, "odom"), f(&self.tf_child, "robot"))
    }
}

/// What unknown (-1) cells of the ROS map become before the map goes to map-ingest.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UnknownCells {
    Occupied,
    Free,
    /// Kept as unknown: the planner's own rule decides.
    Unknown,
}

/// Which ROS map the robot plans on (`map.source`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MapSource {
    /// The occupancy map on `topics.map` (map_server), thresholded and inflated by the
    /// profile.
    #[default]
    Map,
    /// move_base's global costmap on `topics.costmap` (and its `_updates`), with its own costs.
    Costmap,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapSettings {
    pub map_id: String,
    pub threshold: f64,
    pub unknown: UnknownCells,
    pub inflation_margin_m: f64,
    /// How plans cost the map: `costmap` (the shipped profiles: the map goes to map-ingest as a
    /// costmap, [`Profile::costmap_params`]) or `binary` (obstacles grown by
    /// [`Profile::inflation_radius_m`]). Absent: binary, so a profile written before cost models
    /// behaves as it did.
    #[serde(default)]
    pub cost_model: vitastar_proto::CostModel,
    /// Decay rate of the costs beyond the inscribed radius, per metre. Default 10
    /// (costmap_2d's).
    #[serde(default = "default_cost_scaling_factor")]
    pub cost_scaling_factor: f64,
    /// Which ROS map is planned on. Default `map`.
    #[serde(default)]
    pub source: MapSource,
    /// Shortest time between two uploads of the ROS map, seconds: changes that arrive sooner
    /// (a global costmap's updates) are merged and the latest goes up when the time is over.
    /// Every upload is a new map revision, which re-plans a running goal and counts against
    /// `execution.max_replans`. Default 2.
    #[serde(default = "default_min_upload_interval_s")]
    pub min_upload_interval_s: f64,
}

fn default_min_upload_interval_s() -> f64 {
    2.0
}

#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Speed {
    pub max_vel_x: f64,
    pub max_vel_y: f64,
    pub max_vel_theta: f64,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Execution {
    pub waypoint_spacing_m: f64,
    pub planner: vitastar_proto::Planner,
    pub goal_tolerance_m: f64,
    pub blocked_progress_m: f64,
    pub blocked_after_s: f64,
    pub max_replans: u32,
    pub plan_timeout_s: f64,
    /// The next waypoint goes to move_base (preempting the current goal) once the robot is
    /// this close to the current one, metres; absent: the waypoint spacing.
    #[serde(default)]
    pub lookahead_m: Option<f64>,
    /// No move_base status (`<ns>/status`, 5 Hz) for this long while a goal runs: move_base is
    /// gone, the goal fails and the robot is stopped. Seconds, default 2.
    #[serde(default = "default_status_timeout_s")]
    pub status_timeout_s: f64,
    /// A goal paused for a stale pose (or waiting for the first one) fails after this long
    /// instead of resuming later. Seconds, default 5.
    #[serde(default = "default_resume_within_s")]
    pub resume_within_s: f64,
    /// Publish a zero twist on `topics.cmd_vel` when the adapter stops the robot (a stop
    /// command, shutdown, move_base gone), for drivers that repeat the last command (the Go1's
    /// twist_sub). Default true.
    #[serde(default = "default_true")]
    pub zero_twist_on_stop: bool,
    /// The planner is unreachable once no liveliness query for astar-search's token has been
    /// answered for this long (the robot link or the planner is down): a running goal is
    /// paused, its move_base goal cancelled and the robot stopped (executor docs, "Link to
    /// the planner"). Seconds, default 2.
    #[serde(default = "default_link_timeout_s")]
    pub link_timeout_s: f64,
    /// A goal paused for a lost planner link is planned again from the current pose when the
    /// link is back within this long, else it fails. Seconds, default 20.
    #[serde(default = "default_link_resume_within_s")]
    pub link_resume_within_s: f64,
}

fn default_link_timeout_s() -> f64 {
    2.0
}

fn default_link_resume_within_s() -> f64 {
    20.0
}

fn default_status_timeout_s() -> f64 {
    2.0
}

fn default_resume_within_s() -> f64 {
    5.0
}

impl Execution {
    /// The lookahead distance, metres (the waypoint spacing unless set).
    pub fn lookahead_m(&self) -> f64 {
        self.lookahead_m.unwrap_or(self.waypoint_spacing_m)
    }
}

/// One robot's profile.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    pub robot: String,
    pub robot_id: String,
    pub frames: Frames,
    pub topics: Topics,
    pub localisation: Localisation,
    pub map: MapSettings,
    /// Circumscribed radius of the footprint, metres (the map is inflated by it plus the margin).
    pub footprint_radius_m: f64,
    /// Width of the footprint, metres: twice the inscribed radius of the costmap model. Needed
    /// by `map.cost_model: costmap`.
    #[serde(default)]
    pub footprint_width_m: Option<f64>,
    pub speed: Speed,
    pub execution: Execution,
}

impl Profile {
    /// A built-in profile by robot name (`spot`, `go1`).
    pub fn builtin(robot: &str) -> Result<Self, ProfileError> {
        let (_, text) = BUILTIN
            .iter()
            .find(|(name, _)| *name == robot)
            .ok_or_else(|| ProfileError::UnknownRobot(robot.into()))?;
        Self::parse(text, &format!("built-in `{robot}`"))
    }

    /// A profile from a YAML file.
    pub fn load(path: &std::path::Path) -> Result<Self, ProfileError> {
        let text = std::fs::read_to_string(path).map_err(|source| ProfileError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses and validates a profile; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, ProfileError> {
        let p: Profile = serde_yaml::from_str(text).map_err(|e| ProfileError::Parse {
            origin: origin.into(),
            message: e.to_string(),
        })?;
        p.validate(origin)?;
        Ok(p)
    }

    /// Checks every value (`origin` names the profile in errors).
    pub fn validate(&self, origin: &str) -> Result<(), ProfileError> {
        let bad = |field: &'static str, message: String| ProfileError::Invalid {
            origin: origin.into(),
            field,
            message,
        };
        vitastar_proto::keys::validate_id("robot id", &self.robot_id)
            .map_err(|e| bad("robot_id", e.to_string()))?;
        vitastar_proto::keys::validate_id("map id", &self.map.map_id)
            .map_err(|e| bad("map.map_id", e.to_string()))?;
        let positive: [(&'static str, f64); 13] = [
            ("localisation.scale", self.localisation.scale()),
            (
                "localisation.stale_after_s",
                self.localisation.stale_after_s,
            ),
            ("speed.max_vel_x", self.speed.max_vel_x),
            ("speed.max_vel_theta", self.speed.max_vel_theta),
            (
                "execution.waypoint_spacing_m",
                self.execution.waypoint_spacing_m,
            ),
            (
                "execution.blocked_progress_m",
                self.execution.blocked_progress_m,
            ),
            ("execution.blocked_after_s", self.execution.blocked_after_s),
            ("execution.plan_timeout_s", self.execution.plan_timeout_s),
            ("execution.lookahead_m", self.execution.lookahead_m()),
            (
                "execution.status_timeout_s",
                self.execution.status_timeout_s,
            ),
            ("execution.resume_within_s", self.execution.resume_within_s),
            ("execution.link_timeout_s", self.execution.link_timeout_s),
            (
                "execution.link_resume_within_s",
                self.execution.link_resume_within_s,
            ),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(field, format!("must be a finite number > 0, got {v}")));
            }
        }
        // The robot waits for a plan longer than the planner may take (proto::limits,
        // "Deadlines"), so it never gives up on a plan still on its way.
        let min_s = vitastar_proto::limits::MIN_ROBOT_PLAN_TIMEOUT_MS as f64 / 1e3;
        if self.execution.plan_timeout_s < min_s {
            return Err(bad(
                "execution.plan_timeout_s",
                format!(
                    "must be at least {min_s} s (astar-search's plan budget of {} s and {} s for the answer to come back), got {}",
                    vitastar_proto::limits::DEFAULT_PLAN_BUDGET_MS as f64 / 1e3,
                    vitastar_proto::limits::PLAN_REPLY_MARGIN_MS as f64 / 1e3,
                    self.execution.plan_timeout_s
                ),
            ));
        }
        let non_negative: [(&'static str, f64); 6] = [
            (
                "localisation.max_clock_skew_s",
                self.localisation.max_clock_skew_s,
            ),
            ("map.min_upload_interval_s", self.map.min_upload_interval_s),
            ("footprint_radius_m", self.footprint_radius_m),
            ("map.inflation_margin_m", self.map.inflation_margin_m),
            (
                "execution.goal_tolerance_m",
                self.execution.goal_tolerance_m,
            ),
            ("speed.max_vel_y", self.speed.max_vel_y),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, format!("must be a finite number >= 0, got {v}")));
            }
        }
        if self.map.cost_model == vitastar_proto::CostModel::Costmap
            && self.map.source == MapSource::Map
        {
            self.costmap_params()
                .map_err(|m| bad("map.cost_model", format!("costmap: {m}")))?;
        }
        if self.map.source == MapSource::Costmap
            && (!self.topics.costmap.starts_with('/') || self.topics.costmap.len() < 2)
        {
            return Err(bad(
                "topics.costmap",
                format!(
                    "must be an absolute ROS name with map.source costmap, got `{}`",
                    self.topics.costmap
                ),
            ));
        }
        if !(self.map.threshold.is_finite() && (0.0..=100.0).contains(&self.map.threshold)) {
            return Err(bad(
                "map.threshold",
                format!("must be in 0..=100 percent, got {}", self.map.threshold),
            ));
        }
        let o = self.localisation.offset;
        if ![o.x, o.y, o.z, o.yaw].iter().all(|v| v.is_finite()) {
            return Err(bad(
                "localisation.offset",
                format!("must be finite, got {o:?}"),
            ));
        }
        let m = self.localisation.mount;
        if ![m.x, m.y, m.z, m.roll, m.pitch, m.yaw]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(bad(
                "localisation.mount",
                format!("must be finite, got {m:?}"),
            ));
        }
        let (parent, child) = self.localisation.tf_frames();
        if parent.is_empty() || child.is_empty() || parent == child {
            return Err(bad(
                "localisation.tf_parent",
                format!("the tf frames must be two different names, got `{parent}` and `{child}`"),
            ));
        }
        let pose_topic = self.localisation.topic(&self.robot);
        for (field, topic) in [
            ("topics.goal", &self.topics.goal),
            ("topics.move_base", &self.topics.move_base),
            ("topics.plan", &self.topics.plan),
            ("topics.map", &self.topics.map),
            ("localisation.topic", &pose_topic),
        ] {
            if !topic.starts_with('/') || topic.len() < 2 || topic.contains(char::is_whitespace) {
                return Err(bad(
                    field,
                    format!("must be an absolute ROS name, got `{topic}`"),
                ));
            }
        }
        if let Some(why) = consumed_by_move_base(&self.topics.goal, &self.topics.move_base) {
            return Err(bad(
                "topics.goal",
                format!("must not be a topic move_base consumes: {why}"),
            ));
        }
        let frames = [&self.frames.map, &self.frames.odom, &self.frames.base];
        if frames.iter().any(|f| {
            let f = f.trim_start_matches('/');
            f.is_empty() || f.contains(char::is_whitespace)
        }) || frames[0] == frames[1]
            || frames[1] == frames[2]
            || frames[0] == frames[2]
        {
            return Err(bad(
                "frames",
                format!(
                    "map, odom and base must be three different frame names, got `{}`, `{}`, `{}`",
                    self.frames.map, self.frames.odom, self.frames.base
                ),
            ));
        }
        if self.execution.zero_twist_on_stop
            && (!self.topics.cmd_vel.starts_with('/') || self.topics.cmd_vel.len() < 2)
        {
            return Err(bad(
                "topics.cmd_vel",
                format!(
                    "must be an absolute ROS name when execution.zero_twist_on_stop is set, got `{}`",
                    self.topics.cmd_vel
                ),
            ));
        }
        for (field, topic) in [
            ("topics.make_plan", &self.topics.make_plan),
            ("topics.pose_out", &self.topics.pose_out),
            ("topics.cancel", &self.topics.cancel),
        ] {
            if !topic.is_empty() && !topic.starts_with('/') {
                return Err(bad(
                    field,
                    format!("must be an absolute ROS name or empty, got `{topic}`"),
                ));
            }
        }
        Ok(())
    }

    /// The transform from the tracking frame to the map frame.
    pub fn mocap_transform(&self) -> MocapTransform {
        let l = &self.localisation;
        let m = l.mount;
        MocapTransform {
            axes: l.axes(),
            scale: l.scale(),
            offset: [l.offset.x, l.offset.y, l.offset.z],
            offset_yaw: l.offset.yaw,
            mount: Mount {
                position: [m.x, m.y, m.z],
                orientation: Quat::from_rpy(m.roll, m.pitch, m.yaw),
            },
        }
    }

    /// Radius the map is inflated by before planning: footprint plus margin, metres (the
    /// binary model's inflation, the costmap model's inflation radius).
    pub fn inflation_radius_m(&self) -> f64 {
        self.footprint_radius_m + self.map.inflation_margin_m
    }

    /// The costmap parameters of this robot (`vitastar_svc::robots::costmap_params`: inscribed
    /// radius half the footprint width, inflation radius footprint radius plus margin, the
    /// profile's scaling); an error when `footprint_width_m` is missing or the numbers are bad.
    pub fn costmap_params(&self) -> Result<vitastar_proto::CostmapParams, String> {
        let width = self
            .footprint_width_m
            .ok_or("footprint_width_m is missing (the costmap model needs it)")?;
        vitastar_svc::robots::costmap_params(
            width,
            self.footprint_radius_m,
            self.map.inflation_margin_m,
            self.map.cost_scaling_factor,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_profiles_parse_and_carry_their_robot_facts() {
        let spot = Profile::builtin("spot").unwrap();
        assert_eq!(spot.frames.base, "body");
        assert_eq!(spot.frames.odom, "vision");
        // twist_mux's `external` input (priority 1, below the joysticks), not its output.
        assert_eq!(spot.topics.cmd_vel, "/cmd_vel");
        assert!((spot.execution.lookahead_m() - 1.0).abs() < 1e-9);
        assert!((spot.execution.status_timeout_s - 2.0).abs() < 1e-9);
        assert!((spot.execution.resume_within_s - 5.0).abs() < 1e-9);
        assert!(spot.execution.zero_twist_on_stop);
        assert!((spot.footprint_radius_m - 0.60).abs() < 1e-9);
        assert!((spot.speed.max_vel_x - 0.5).abs() < 1e-9);
        let go1 = Profile::builtin("go1").unwrap();
        assert_eq!(go1.frames.base, "base");
        assert_eq!(go1.topics.cmd_vel, "/cmd_vel");
        assert!((go1.footprint_radius_m - 0.36).abs() < 1e-9);
        assert!((go1.inflation_radius_m() - 0.46).abs() < 1e-9);
    }

    #[test]
    fn localisation_drivers_have_their_topics_units_and_axes() {
        let mut p = Profile::builtin("go1").unwrap();
        let l = &mut p.localisation;
        assert_eq!(l.driver, Driver::PhasespaceSdk);
        assert_eq!(l.topic("go1"), "/phasespace_rigids");
        assert_eq!((l.scale(), l.axes()), (0.001, Axes::YUp));
        assert!((l.max_clock_skew_s - 0.1).abs() < 1e-12);
        l.driver = Driver::PhasespaceMsgs;
        assert_eq!(l.topic("go1"), "/phasespace/rigids");
        assert_eq!((l.scale(), l.axes()), (1.0, Axes::ZUp));
        l.driver = Driver::PoseStamped;
        assert_eq!(l.topic("go1"), "/vrpn_client_node/go1/pose");
        l.driver = Driver::Tf;
        assert_eq!(l.topic("go1"), "/tf");
        assert_eq!(l.tf_frames(), ("odom".to_string(), "robot".to_string()));
        l.tf_child = Some("odom".into());
        assert_eq!(
            p.validate("t").unwrap_err().to_string(),
            "invalid profile t: `localisation.tf_parent` the tf frames must be two different names, got `odom` and `odom`"
        );
    }

    /// The goal topic is `/vit_astar/goal` unless set; a topic move_base consumes is refused
    /// (its planner would drive the robot too), in any namespace.
    #[test]
    fn goal_topics_move_base_consumes_are_refused() {
        for (robot, text) in BUILTIN {
            let p = Profile::builtin(robot).unwrap();
            assert_eq!(p.topics.goal, "/vit_astar/goal");
            assert!(p.localisation.map_odom_tf);
            assert_eq!(p.topics.make_plan, "/vit_astar/make_plan");
            assert!(text.contains("  goal: /vit_astar/goal\n"), "{robot}");
        }
        let mut p = Profile::builtin("go1").unwrap();
        for (topic, why) in [
            (
                "/move_base_simple/goal",
                "`/move_base_simple/goal` is move_base's own goal topic: its planner would drive \
                 the robot as well (use `/vit_astar/goal`)",
            ),
            (
                "/go1/move_base_simple/goal",
                "`/go1/move_base_simple/goal` is move_base's own goal topic: its planner would \
                 drive the robot as well (use `/vit_astar/goal`)",
            ),
            (
                "/move_base/goal",
                "`/move_base/goal` is in move_base's action namespace `/move_base` (use \
                 `/vit_astar/goal`)",
            ),
        ] {
            p.topics.goal = topic.into();
            assert_eq!(
                p.validate("t").unwrap_err().to_string(),
                format!(
                    "invalid profile t: `topics.goal` must not be a topic move_base consumes: {why}"
                )
            );
        }
        p.topics.goal = "/lab/goal".into();
        p.validate("t").unwrap();
        // A profile with the former `simple_goal` field gets the same refusal.
        let text = BUILTIN[1].1.replace(
            "  goal: /vit_astar/goal",
            "  simple_goal: /move_base_simple/goal",
        );
        let e = Profile::parse(&text, "old.yaml").unwrap_err();
        assert!(e.to_string().contains("`topics.goal` must not be"), "{e}");
        let text = BUILTIN[1]
            .1
            .replace("  map_odom_tf: true", "  map_odom_tf: false");
        assert!(!Profile::parse(&text, "t").unwrap().localisation.map_odom_tf);
    }

    #[test]
    fn unknown_robot_and_bad_fields_are_clear_errors() {
        let e = Profile::builtin("atlas").unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown robot `atlas` (built-in profiles: spot, go1)"
        );
        let text = BUILTIN[0]
            .1
            .replace("waypoint_spacing_m: 1.0", "waypoint_spacing_m: -1.0");
        let e = Profile::parse(&text, "t.yaml").unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid profile t.yaml: `execution.waypoint_spacing_m` must be a finite number > 0, got -1"
        );
        let text = BUILTIN[0].1.replace("robot_id: spot", "robot_id: sp/ot");
        assert!(matches!(
            Profile::parse(&text, "t").unwrap_err(),
            ProfileError::Invalid {
                field: "robot_id",
                ..
            }
        ));
        let text = BUILTIN[0]
            .1
            .replace("  driver: phasespace-sdk", "  driver: optitrack");
        let e = Profile::parse(&text, "t").unwrap_err();
        assert!(matches!(e, ProfileError::Parse { .. }), "{e}");
        assert!(e.to_string().contains("unknown variant `optitrack`"), "{e}");
        let text = BUILTIN[0].1.replace("pitch: 0.0, yaw", "pitch: .nan, yaw");
        let e = Profile::parse(&text, "t").unwrap_err();
        assert!(
            e.to_string()
                .contains("`localisation.mount` must be finite"),
            "{e}"
        );
        let text = BUILTIN[0].1.replace("  odom: vision", "  odom: body");
        let e = Profile::parse(&text, "t").unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid profile t: `frames` map, odom and base must be three different frame names, got `map`, `body`, `body`"
        );
        let text = BUILTIN[0]
            .1
            .replace("  resume_within_s: 5.0", "  resume_within_s: 0.0");
        let e = Profile::parse(&text, "t").unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid profile t: `execution.resume_within_s` must be a finite number > 0, got 0"
        );
        let text = BUILTIN[1]
            .1
            .replace("  cmd_vel: /cmd_vel", "  cmd_vel: \"\"");
        let e = Profile::parse(&text, "t").unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid profile t: `topics.cmd_vel` must be an absolute ROS name when execution.zero_twist_on_stop is set, got ``"
        );
        let text = text.replace("  zero_twist_on_stop: true", "  zero_twist_on_stop: false");
        Profile::parse(&text, "t").unwrap();
        // Older profiles without the lookahead and the stop settings get the defaults.
        let text: String = BUILTIN[1]
            .1
            .lines()
            .filter(|l| {
                ![
                    "lookahead_m",
                    "status_timeout_s",
                    "resume_within_s",
                    "zero_twist_on_stop",
                ]
                .iter()
                .any(|k| l.contains(k))
            })
            .map(|l| format!("{l}\n"))
            .collect();
        let p = Profile::parse(&text, "old").unwrap();
        assert!((p.execution.lookahead_m() - 0.75).abs() < 1e-9);
        assert!(p.execution.zero_twist_on_stop);
        let text = format!("{}\nextra_field: 1\n", BUILTIN[0].1);
        let e = Profile::parse(&text, "t").unwrap_err();
        assert!(e.to_string().contains("extra_field"), "{e}");
    }
}
