//! Every Zenoh key expression of the project, built here and nowhere else.
//!
//! | key | kind | who serves / publishes | payload |
//! |---|---|---|---|
//! | `vitastar/plan` | queryable | astar-search | [`crate::PlanRequest`] (selector parameters or payload) → [`crate::Plan`] / [`crate::ErrorReply`] |
//! | `vitastar/maps` | queryable | map-ingest | → [`crate::MapList`] |
//! | `vitastar/map/<id>` | queryable | map-ingest | → [`crate::MapMsg`] |
//! | `vitastar/map/<id>/update` | subscriber + queryable | map-ingest | [`crate::MapMsg`] (put, or get with payload → [`crate::MapAck`]) |
//! | `vitastar/map/<id>/changed` | publication | map-ingest | [`crate::MapChanged`] |
//! | `vitastar/map/<id>/delete` | queryable | map-ingest | no payload → [`crate::MapAck`] (`deleted: true`) / [`crate::ErrorReply`] |
//! | `vitastar/guidance/<model>` | queryable | guidance-inference | [`crate::GuidanceRequest`] → [`crate::GuidanceReply`] |
//! | `vitastar/robot/<id>/pose` | publication | robot adapter / mock robot | [`crate::RobotPose`] |
//! | `vitastar/robot/<id>/goal` | publication | robot adapter / mock robot | [`crate::RobotGoal`] |
//! | `vitastar/robot/<id>/plan` | publication | astar-search | [`crate::RobotPlan`] |
//! | `vitastar/robot/<id>/status` | publication | robot adapter / mock robot | [`crate::PlanStatus`] |
//! | `vitastar/robot/<id>/cancel` | publication | operators (`vitastar robot cancel`) | [`crate::RobotCancel`] |
//! | `vitastar/alive/<service>/<instance>` | liveliness token | every service | — |
//!
//! Ids (map ids, robot ids, model names, service and instance names) must be one key chunk:
//! 1 to 64 characters from `A-Z a-z 0-9 _ - .`, see [`validate_id`].

/// The prefix of every key.
pub const PREFIX: &str = "vitastar";

/// The plan queryable.
pub const PLAN: &str = "vitastar/plan";
/// The map list queryable.
pub const MAPS: &str = "vitastar/maps";
/// Every map (for the map queryable of map-ingest).
pub const MAP_ANY: &str = "vitastar/map/*";
/// Every map update key.
pub const MAP_UPDATE_ANY: &str = "vitastar/map/*/update";
/// Every map change announcement.
pub const MAP_CHANGED_ANY: &str = "vitastar/map/*/changed";
/// Every map delete key.
pub const MAP_DELETE_ANY: &str = "vitastar/map/*/delete";
/// Every guidance model.
pub const GUIDANCE_ANY: &str = "vitastar/guidance/*";
/// Every robot's poses.
pub const ROBOT_POSE_ANY: &str = "vitastar/robot/*/pose";
/// Every robot's goals.
pub const ROBOT_GOAL_ANY: &str = "vitastar/robot/*/goal";
/// Everything about every robot.
pub const ROBOT_ALL: &str = "vitastar/robot/**";
/// Every liveliness token.
pub const ALIVE_ALL: &str = "vitastar/alive/**";

/// Longest id accepted, in bytes.
pub const MAX_ID_LEN: usize = 64;

/// An id that cannot be one key chunk, or a key that is not ours.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KeyError {
    #[error("{what} must not be empty")]
    Empty { what: &'static str },
    #[error("{what} `{}` is longer than {max} bytes", crate::limits::quote(.id), max = MAX_ID_LEN)]
    TooLong { what: &'static str, id: String },
    #[error("{what} `{}` has the character {ch:?}; use only A-Z a-z 0-9 _ - .", crate::limits::quote(.id))]
    BadChar {
        what: &'static str,
        id: String,
        ch: char,
    },
    #[error("key `{}` is not a vitastar robot key", crate::limits::quote(.0))]
    NotRobotKey(String),
    #[error("key `{}` is not a vitastar map key", crate::limits::quote(.0))]
    NotMapKey(String),
}

/// Checks that `id` can be used as one key chunk (`what` names it in the error).
pub fn validate_id(what: &'static str, id: &str) -> Result<(), KeyError> {
    if id.is_empty() {
        return Err(KeyError::Empty { what });
    }
    if id.len() > MAX_ID_LEN {
        return Err(KeyError::TooLong {
            what,
            id: id.into(),
        });
    }
    if let Some(ch) = id
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')))
    {
        return Err(KeyError::BadChar {
            what,
            id: id.into(),
            ch,
        });
    }
    if id == "." || id == ".." {
        return Err(KeyError::BadChar {
            what,
            id: id.into(),
            ch: '.',
        });
    }
    Ok(())
}

/// `vitastar/map/<id>`: one map.
pub fn map(id: &str) -> Result<String, KeyError> {
    validate_id("map id", id)?;
    Ok(format!("{PREFIX}/map/{id}"))
}

/// `vitastar/map/<id>/update`: where new or updated maps are put.
pub fn map_update(id: &str) -> Result<String, KeyError> {
    validate_id("map id", id)?;
    Ok(format!("{PREFIX}/map/{id}/update"))
}

/// `vitastar/map/<id>/changed`: map-ingest announces a new revision here.
pub fn map_changed(id: &str) -> Result<String, KeyError> {
    validate_id("map id", id)?;
    Ok(format!("{PREFIX}/map/{id}/changed"))
}

/// `vitastar/map/<id>/delete`: a get here deletes the map (answered with a [`crate::MapAck`]).
pub fn map_delete(id: &str) -> Result<String, KeyError> {
    validate_id("map id", id)?;
    Ok(format!("{PREFIX}/map/{id}/delete"))
}

/// The map id of a key `vitastar/map/<id>` or `vitastar/map/<id>/<anything>`.
pub fn parse_map_key(key: &str) -> Result<&str, KeyError> {
    let rest = key
        .strip_prefix("vitastar/map/")
        .ok_or_else(|| KeyError::NotMapKey(key.into()))?;
    let id = rest.split('/').next().unwrap_or("");
    validate_id("map id", id).map_err(|_| KeyError::NotMapKey(key.into()))?;
    Ok(id)
}

/// `vitastar/guidance/<model>`: the guidance queryable of one model kind (`vit`, `cnn`).
pub fn guidance(model: &str) -> Result<String, KeyError> {
    validate_id("model", model)?;
    Ok(format!("{PREFIX}/guidance/{model}"))
}

/// The per-robot topics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotTopic {
    Pose,
    Goal,
    Plan,
    Status,
    Cancel,
}

impl RobotTopic {
    pub fn as_str(self) -> &'static str {
        match self {
            RobotTopic::Pose => "pose",
            RobotTopic::Goal => "goal",
            RobotTopic::Plan => "plan",
            RobotTopic::Status => "status",
            RobotTopic::Cancel => "cancel",
        }
    }
}

/// `vitastar/robot/<id>/<topic>`.
pub fn robot(id: &str, topic: RobotTopic) -> Result<String, KeyError> {
    validate_id("robot id", id)?;
    Ok(format!("{PREFIX}/robot/{id}/{}", topic.as_str()))
}

/// `vitastar/robot/<id>/pose`.
pub fn robot_pose(id: &str) -> Result<String, KeyError> {
    robot(id, RobotTopic::Pose)
}
/// `vitastar/robot/<id>/goal`.
pub fn robot_goal(id: &str) -> Result<String, KeyError> {
    robot(id, RobotTopic::Goal)
}
/// `vitastar/robot/<id>/plan`.
pub fn robot_plan(id: &str) -> Result<String, KeyError> {
    robot(id, RobotTopic::Plan)
}
/// `vitastar/robot/<id>/status`.
pub fn robot_status(id: &str) -> Result<String, KeyError> {
    robot(id, RobotTopic::Status)
}

/// `vitastar/robot/<id>/cancel`.
pub fn robot_cancel(id: &str) -> Result<String, KeyError> {
    robot(id, RobotTopic::Cancel)
}

/// Splits `vitastar/robot/<id>/<topic>` into the robot id and the topic.
pub fn parse_robot_key(key: &str) -> Result<(&str, RobotTopic), KeyError> {
    let bad = || KeyError::NotRobotKey(key.into());
    let rest = key.strip_prefix("vitastar/robot/").ok_or_else(bad)?;
    let (id, topic) = rest.split_once('/').ok_or_else(bad)?;
    validate_id("robot id", id).map_err(|_| bad())?;
    let topic = match topic {
        "pose" => RobotTopic::Pose,
        "goal" => RobotTopic::Goal,
        "plan" => RobotTopic::Plan,
        "status" => RobotTopic::Status,
        "cancel" => RobotTopic::Cancel,
        _ => return Err(bad()),
    };
    Ok((id, topic))
}

/// `vitastar/alive/<service>/<instance>`: the liveliness token of a running service.
pub fn alive(service: &str, instance: &str) -> Result<String, KeyError> {
    validate_id("service name", service)?;
    validate_id("instance name", instance)?;
    Ok(format!("{PREFIX}/alive/{service}/{instance}"))
}

/// `vitastar/alive/<service>/*`: every instance of one service.
pub fn alive_any(service: &str) -> Result<String, KeyError> {
    validate_id("service name", service)?;
    Ok(format!("{PREFIX}/alive/{service}/*"))
}

/// Service names used in liveliness keys.
pub mod service {
    pub const MAP_INGEST: &str = "map-ingest";
    pub const GUIDANCE_INFERENCE: &str = "guidance-inference";
    pub const ASTAR_SEARCH: &str = "astar-search";
    pub const ROBOT_ADAPTER: &str = "robot-adapter";
    pub const MOCK_ROBOT: &str = "mock-robot";
    pub const ROUTER: &str = "router";
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_built_under_the_prefix() {
        assert_eq!(map("mall").unwrap(), "vitastar/map/mall");
        assert_eq!(map_update("mall").unwrap(), "vitastar/map/mall/update");
        assert_eq!(map_changed("mall").unwrap(), "vitastar/map/mall/changed");
        assert_eq!(map_delete("mall").unwrap(), "vitastar/map/mall/delete");
        assert_eq!(parse_map_key("vitastar/map/mall/delete").unwrap(), "mall");
        assert!(map_delete("a/b").is_err());
        assert_eq!(guidance("vit").unwrap(), "vitastar/guidance/vit");
        assert_eq!(robot_pose("spot-1").unwrap(), "vitastar/robot/spot-1/pose");
        assert_eq!(robot_goal("spot-1").unwrap(), "vitastar/robot/spot-1/goal");
        assert_eq!(
            robot_cancel("spot-1").unwrap(),
            "vitastar/robot/spot-1/cancel"
        );
        assert_eq!(
            parse_robot_key("vitastar/robot/spot-1/cancel").unwrap(),
            ("spot-1", RobotTopic::Cancel)
        );
        assert_eq!(robot_plan("spot-1").unwrap(), "vitastar/robot/spot-1/plan");
        assert_eq!(
            robot_status("spot-1").unwrap(),
            "vitastar/robot/spot-1/status"
        );
        assert_eq!(
            alive("astar-search", "a1").unwrap(),
            "vitastar/alive/astar-search/a1"
        );
        assert_eq!(
            alive_any("map-ingest").unwrap(),
            "vitastar/alive/map-ingest/*"
        );
    }

    #[test]
    fn ids_that_are_not_one_chunk_are_refused() {
        for bad in [
            "",
            "a/b",
            "*",
            "**",
            "a$b",
            "a?b",
            "a#b",
            "..",
            "é",
            &"x".repeat(65),
        ] {
            assert!(map(bad).is_err(), "{bad:?} accepted");
            assert!(robot_goal(bad).is_err(), "{bad:?} accepted");
        }
        assert_eq!(
            map("a/b").unwrap_err(),
            KeyError::BadChar {
                what: "map id",
                id: "a/b".into(),
                ch: '/'
            }
        );
        assert!(map(&"x".repeat(64)).is_ok());
    }

    #[test]
    fn robot_and_map_keys_parse_back() {
        assert_eq!(
            parse_robot_key("vitastar/robot/go1/goal").unwrap(),
            ("go1", RobotTopic::Goal)
        );
        assert_eq!(
            parse_robot_key("vitastar/robot/go1/status").unwrap(),
            ("go1", RobotTopic::Status)
        );
        assert!(parse_robot_key("vitastar/robot/go1/other").is_err());
        assert!(parse_robot_key("vitastar/robot/go1").is_err());
        assert!(parse_robot_key("other/robot/go1/goal").is_err());
        assert_eq!(parse_map_key("vitastar/map/maze/changed").unwrap(), "maze");
        assert_eq!(parse_map_key("vitastar/map/maze").unwrap(), "maze");
        assert!(parse_map_key("vitastar/maps").is_err());
    }
}
