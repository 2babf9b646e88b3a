//! `nav_msgs/GetPlan` on `topics.make_plan` (default `/vit_astar/make_plan`), the standard
//! global-planner service: other ROS tools ask for a ViT-A* path between two poses without
//! driving the robot. The request becomes a `PlanRequest` to astar-search on Zenoh (the
//! profile's map and planner); the answer is a `nav_msgs/Path` in the map frame with
//! forward-facing headings, as the adapter's own plans.

use std::sync::Arc;
use std::time::Duration;

use vitastar_core::Pose2;
use vitastar_proto::{ErrorCode, ErrorReply, Plan, PlanRequest, keys};
use vitastar_svc::reply;
use vitastar_svc::zenoh::Session;

use crate::adapter::link::SharedLink;
use crate::convert::{self, Time};
use crate::msg::nav_msgs;
use crate::profile::Profile;
use crate::waypoints;

/// Asks the planner for one plan (blocking; called from rosrust's service threads).
pub type PlanFn = Arc<dyn Fn(PlanRequest) -> Result<Plan, String> + Send + Sync>;

/// A [`PlanFn`] that asks astar-search on `session` (`vitastar/plan`), waiting at most
/// `timeout` (then a `TIMEOUT` error); while `link` says the planner is unreachable it
/// answers a `SERVICE_UNAVAILABLE` error at once. Must be called outside the tokio runtime
/// (rosrust's threads are).
pub fn zenoh_plan_fn(session: Session, timeout: Duration, link: SharedLink) -> PlanFn {
    let handle = tokio::runtime::Handle::current();
    Arc::new(move |req| {
        if let Some(why) = link.down() {
            return Err(crate::executor::link_error(&why));
        }
        handle.block_on(ask_plan(&session, &req, timeout))
    })
}

async fn ask_plan(session: &Session, req: &PlanRequest, timeout: Duration) -> Result<Plan, String> {
    reply::ask(session, keys::PLAN, req, timeout)
        .await?
        .ok_or_else(|| {
            ErrorReply::new(
                ErrorCode::Timeout,
                format!(
                    "no planner answered on {} within {:.1} s (is astar-search running and reachable?)",
                    keys::PLAN,
                    timeout.as_secs_f64()
                ),
            )
            .to_string()
        })
}

/// The planner request for a `GetPlan` request: start and goal in the map frame (an empty
/// frame counts as the map frame), the profile's map and planner; a tolerance > 0 (metres)
/// is the goal tolerance, else the profile's `execution.goal_tolerance_m`.
pub fn plan_request(req: &nav_msgs::GetPlanReq, profile: &Profile) -> Result<PlanRequest, String> {
    let frame = &profile.frames.map;
    let start = convert::goal_from_ros(&req.start, frame).map_err(|e| format!("start: {e}"))?;
    let goal = convert::goal_from_ros(&req.goal, frame).map_err(|e| format!("goal: {e}"))?;
    let mut r = PlanRequest::new(
        profile.map.map_id.clone(),
        start,
        goal,
        profile.execution.planner,
    );
    let tol = f64::from(req.tolerance);
    r.tolerance_m = Some(if tol.is_finite() && tol > 0.0 {
        tol
    } else {
        profile.execution.goal_tolerance_m
    });
    r.frame_id = Some(frame.clone());
    r.validate().map_err(|e| e.to_string())?;
    Ok(r)
}

/// The `GetPlan` response for a plan: its poses with forward headings, the last one with the
/// goal's heading where the request gave one.
pub fn plan_response(
    plan: &Plan,
    goal_yaw: Option<f64>,
    frame: &str,
    stamp: Time,
) -> nav_msgs::GetPlanRes {
    let pts: Vec<Pose2> = plan
        .poses
        .iter()
        .map(|p| Pose2::new(p.x, p.y, p.yaw))
        .collect();
    let path = match pts.last() {
        Some(last) => waypoints::forward_headings(&pts, goal_yaw.unwrap_or(last.yaw)),
        None => vec![],
    };
    nav_msgs::GetPlanRes {
        plan: convert::path_msg(frame, &path, stamp),
    }
}

/// Answers one `GetPlan` request with `planner`.
pub fn serve(
    req: nav_msgs::GetPlanReq,
    profile: &Profile,
    planner: &PlanFn,
    stamp: Time,
) -> Result<nav_msgs::GetPlanRes, String> {
    let r = plan_request(&req, profile)?;
    let goal_yaw = r.goal.yaw;
    let plan = planner(r)?;
    Ok(plan_response(&plan, goal_yaw, &profile.frames.map, stamp))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::geometry_msgs;
    use vitastar_proto::{CellMsg, PlanTimings, Planner, PoseMsg};

    fn ps(frame: &str, x: f64, y: f64, yaw: f64) -> geometry_msgs::PoseStamped {
        let mut m = geometry_msgs::PoseStamped::default();
        m.header.frame_id = frame.into();
        m.pose = convert::ros_pose(Pose2::new(x, y, yaw));
        m
    }

    fn req(start_frame: &str, tol: f32) -> nav_msgs::GetPlanReq {
        nav_msgs::GetPlanReq {
            start: ps(start_frame, 1.0, 1.0, 0.0),
            goal: ps("map", 4.0, 1.0, 0.5),
            tolerance: tol,
        }
    }

    fn plan() -> Plan {
        Plan {
            version: 1,
            map_id: "go1-map".into(),
            map_revision: 1,
            frame_id: "map".into(),
            planner: Planner::Vit,
            poses: [(1.0, 1.0), (2.0, 1.0), (2.0, 2.0)]
                .iter()
                .map(|&(x, y)| PoseMsg::new(x, y, 0.0))
                .collect(),
            cost: 2.0,
            length_m: 2.0,
            expansions: 3,
            start_cell: CellMsg::default(),
            goal_cell: CellMsg::default(),
            timings: PlanTimings::default(),
            search_cost: 2.0,
            alpha: None,
            fallback: None,
            cost_model: Default::default(),
        }
    }

    #[test]
    fn requests_take_the_profiles_map_planner_and_tolerance() {
        let p = Profile::builtin("go1").unwrap();
        let r = plan_request(&req("map", 0.0), &p).unwrap();
        assert_eq!((r.map_id.as_str(), r.planner), ("go1-map", Planner::Vit));
        assert_eq!((r.start.x, r.goal.x), (1.0, 4.0));
        assert!((r.goal.yaw.unwrap() - 0.5).abs() < 1e-9);
        assert_eq!(r.tolerance_m, Some(p.execution.goal_tolerance_m));
        let r = plan_request(&req("", 0.5), &p).unwrap();
        assert_eq!(r.tolerance_m, Some(0.5));
        let e = plan_request(&req("odom", 0.0), &p).unwrap_err();
        assert_eq!(
            e,
            "start: TF_ERROR (202): goal frame `odom` is not the map frame `map` (no transforms \
             are applied)"
        );
        let e = plan_request(&req("map", 1e9), &p).unwrap_err();
        assert!(e.contains("tolerance"), "{e}");
    }

    #[test]
    fn responses_are_paths_with_forward_headings_and_the_goal_heading_last() {
        let planner: PlanFn = Arc::new(|_| Ok(plan()));
        let p = Profile::builtin("go1").unwrap();
        let res = serve(req("map", 0.0), &p, &planner, Time::from_nanos(9)).unwrap();
        let poses = &res.plan.poses;
        assert_eq!(res.plan.header.frame_id, "map");
        assert_eq!(poses.len(), 3);
        let yaw = |i: usize| {
            let o = &poses[i].pose.orientation;
            crate::localisation::Quat {
                w: o.w,
                x: o.x,
                y: o.y,
                z: o.z,
            }
            .yaw()
        };
        assert!(yaw(0).abs() < 1e-9);
        assert!((yaw(1) - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert!((yaw(2) - 0.5).abs() < 1e-9);
        let failing: PlanFn = Arc::new(|_| Err("planner: GOAL_OCCUPIED (206): x".into()));
        assert_eq!(
            serve(req("map", 0.0), &p, &failing, Time::from_nanos(9)).unwrap_err(),
            "planner: GOAL_OCCUPIED (206): x"
        );
    }
}
