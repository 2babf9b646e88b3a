//! Robot profiles: frames, topic names, footprint, speed limits and execution parameters of one
//! robot. The shipped profiles live in `deploy/robots/<robot>.yaml` and are built into the
//! binary; an edited copy can be loaded from a file.

use serde::Deserialize;

use crate::localisation::{Axes, MocapTransform};

/// The profile files shipped in `deploy/robots/`, by robot name.
pub const BUILTIN: &[(&str, &str)] = &[
    ("spot", include_str!("../../../deploy/robots/spot.yaml")),
    ("go1", include_str!("../../../deploy/robots/go1.yaml")),
];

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
    pub simple_goal: String,
    pub move_base: String,
    pub plan: String,
    pub map: String,
    /// Empty: the pose is not published to ROS.
    pub pose_out: String,
    pub cmd_vel: String,
}

/// Which ROS message carries the motion-capture pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseSource {
    /// `phasespace_msgs/Rigids` (all rigid bodies in one message, no header).
    Rigids,
    /// `geometry_msgs/PoseStamped` (one tracker per topic).
    PoseStamped,
}

#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Offset {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub yaw: f64,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Localisation {
    pub source: PoseSource,
    pub topic: String,
    pub rigid_id: u32,
    pub scale: f64,
    pub axes: Axes,
    pub offset: Offset,
    pub stale_after_s: f64,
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

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapSettings {
    pub map_id: String,
    pub threshold: f64,
    pub unknown: UnknownCells,
    pub inflation_margin_m: f64,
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
        let positive: [(&'static str, f64); 8] = [
            ("localisation.scale", self.localisation.scale),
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
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(field, format!("must be a finite number > 0, got {v}")));
            }
        }
        let non_negative: [(&'static str, f64); 4] = [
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
        for (field, topic) in [
            ("topics.simple_goal", &self.topics.simple_goal),
            ("topics.move_base", &self.topics.move_base),
            ("topics.plan", &self.topics.plan),
            ("topics.map", &self.topics.map),
            ("localisation.topic", &self.localisation.topic),
        ] {
            if !topic.starts_with('/') || topic.len() < 2 || topic.contains(char::is_whitespace) {
                return Err(bad(
                    field,
                    format!("must be an absolute ROS name, got `{topic}`"),
                ));
            }
        }
        if !self.topics.pose_out.is_empty() && !self.topics.pose_out.starts_with('/') {
            return Err(bad(
                "topics.pose_out",
                format!(
                    "must be an absolute ROS name or empty, got `{}`",
                    self.topics.pose_out
                ),
            ));
        }
        Ok(())
    }

    /// The transform from the tracking frame to the map frame.
    pub fn mocap_transform(&self) -> MocapTransform {
        let l = &self.localisation;
        MocapTransform {
            axes: l.axes,
            scale: l.scale,
            offset: [l.offset.x, l.offset.y, l.offset.z],
            offset_yaw: l.offset.yaw,
        }
    }

    /// Radius the map is inflated by before planning: footprint plus margin, metres.
    pub fn inflation_radius_m(&self) -> f64 {
        self.footprint_radius_m + self.map.inflation_margin_m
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
        assert_eq!(spot.topics.cmd_vel, "/spot/cmd_vel");
        assert!((spot.footprint_radius_m - 0.60).abs() < 1e-9);
        assert!((spot.speed.max_vel_x - 0.5).abs() < 1e-9);
        let go1 = Profile::builtin("go1").unwrap();
        assert_eq!(go1.frames.base, "base");
        assert_eq!(go1.topics.cmd_vel, "/cmd_vel");
        assert!((go1.footprint_radius_m - 0.36).abs() < 1e-9);
        assert!((go1.inflation_radius_m() - 0.46).abs() < 1e-9);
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
        let text = BUILTIN[0].1.replace("  axes: z_up", "  axes: x_up");
        assert!(matches!(
            Profile::parse(&text, "t").unwrap_err(),
            ProfileError::Parse { .. }
        ));
        let text = format!("{}\nextra_field: 1\n", BUILTIN[0].1);
        let e = Profile::parse(&text, "t").unwrap_err();
        assert!(e.to_string().contains("extra_field"), "{e}");
    }
}
