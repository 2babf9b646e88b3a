//! The executor's tests: one scenario of the state machine each, named by what it shows.

use super::*;
use vitastar_proto::{CellMsg, Plan, PlanTimings, PoseMsg};

fn cfg() -> ExecConfig {
    ExecConfig {
        robot_id: "r1".into(),
        map_id: "m".into(),
        map_frame: "map".into(),
        planner: Planner::Astar,
        goal_tolerance_m: 0.2,
        waypoint_spacing_m: 1.0,
        blocked_progress_m: 0.2,
        blocked_after: Duration::from_secs(5),
        max_replans: 2,
        plan_timeout: Duration::from_secs(3),
        start_tolerance_m: 0.5,
        lookahead_m: 0.4,
        // Longer than any of the scenarios below that send no move_base status.
        status_timeout: Duration::from_secs(60),
        resume_within: Duration::from_secs(30),
        link_timeout: Duration::from_secs(2),
        link_resume_within: Duration::from_secs(20),
    }
}

fn plan(goal_id: u64, pts: &[(f64, f64)]) -> RobotPlan {
    plan_for("r1", goal_id, pts)
}

/// A successful plan for `robot` through `pts` on map `m` (the adapter's tests use it too).
pub(crate) fn plan_for(robot: &str, goal_id: u64, pts: &[(f64, f64)]) -> RobotPlan {
    RobotPlan::ok(
        robot,
        goal_id,
        Plan {
            version: 1,
            map_id: "m".into(),
            map_revision: 1,
            frame_id: "map".into(),
            planner: Planner::Astar,
            poses: pts.iter().map(|&(x, y)| PoseMsg::new(x, y, 0.0)).collect(),
            cost: 0.0,
            length_m: 3.0,
            expansions: 10,
            start_cell: CellMsg::default(),
            goal_cell: CellMsg::default(),
            timings: PlanTimings::default(),
            search_cost: 0.0,
            alpha: None,
            fallback: None,
            cost_model: Default::default(),
        },
    )
}

fn line() -> Vec<(f64, f64)> {
    (0..=6).map(|i| (i as f64 * 0.5, 0.0)).collect()
}

fn fresh() -> Result<Pose2, LocalisationError> {
    Ok(Pose2::new(0.0, 0.0, 0.0))
}

fn stale() -> Result<Pose2, LocalisationError> {
    Err(LocalisationError::Stale {
        age_s: 1.0,
        limit_s: 0.5,
    })
}

fn goal(x: f64, y: f64) -> Input {
    Input::Goal {
        goal: Ok(PoseSpec::new(x, y, None)),
        origin: GoalOrigin::Ros,
    }
}

fn states(out: &[Output]) -> Vec<PlanState> {
    out.iter()
        .filter_map(|o| match o {
            Output::Status(s) => Some(s.state),
            _ => None,
        })
        .collect()
}

fn sent(out: &[Output]) -> Vec<(String, f64, f64, f64)> {
    out.iter()
        .filter_map(|o| match o {
            Output::SendWaypoint { id, pose } => Some((id.clone(), pose.x, pose.y, pose.yaw)),
            _ => None,
        })
        .collect()
}

fn result(id: &str, status: u8) -> Input {
    Input::MoveBaseResult {
        id: id.into(),
        status,
        text: "t".into(),
    }
}

#[test]
fn goal_to_plan_to_waypoints_in_order_to_success() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 7);
    let out = ex.handle(goal(3.0, 0.0), fresh(), t);
    assert_eq!(states(&out), vec![PlanState::Accepted, PlanState::Planning]);
    let Output::RequestPlan(g) = &out[1] else {
        panic!("{out:?}")
    };
    assert_eq!(
        (g.goal_id, g.map_id.as_str(), g.robot_id.as_str()),
        (7, "m", "r1")
    );
    assert_eq!(g.start, Some(PoseSpec::new(0.0, 0.0, Some(0.0))));
    assert_eq!(g.tolerance_m, Some(0.2));
    // The planner is told the robot's budget: its 3 s plan timeout less the reply margin.
    assert_eq!(g.timeout_ms, Some(2000));

    let out = ex.handle(Input::Plan(Box::new(plan(7, &line()))), fresh(), t);
    let Output::PublishPath(path) = &out[0] else {
        panic!("{out:?}")
    };
    assert_eq!(path.len(), 7);
    assert_eq!(
        sent(&out),
        vec![("vitastar-r1-7-0-0".to_string(), 1.0, 0.0, 0.0)]
    );
    assert_eq!(states(&out), vec![PlanState::Executing]);

    let out = ex.handle(
        result("vitastar-r1-7-0-0", goal_status::SUCCEEDED),
        fresh(),
        t,
    );
    assert_eq!(sent(&out)[0].0, "vitastar-r1-7-0-1");
    let out = ex.handle(
        result("vitastar-r1-7-0-1", goal_status::SUCCEEDED),
        fresh(),
        t,
    );
    assert_eq!(
        sent(&out),
        vec![("vitastar-r1-7-0-2".to_string(), 3.0, 0.0, 0.0)]
    );
    // A result for some other goal id changes nothing.
    assert!(
        ex.handle(result("other", goal_status::SUCCEEDED), fresh(), t)
            .is_empty()
    );
    let out = ex.handle(
        result("vitastar-r1-7-0-2", goal_status::SUCCEEDED),
        fresh(),
        t,
    );
    let Output::Status(s) = &out[0] else { panic!() };
    assert_eq!(
        (s.state, s.waypoint, s.waypoints),
        (PlanState::Succeeded, 3, 3)
    );
    assert_eq!(ex.phase_name(), "idle");
    // The next goal from ROS gets the next id.
    let out = ex.handle(goal(1.0, 0.0), fresh(), t);
    let Output::RequestPlan(g) = &out[1] else {
        panic!()
    };
    assert_eq!(g.goal_id, 8);
}

#[test]
fn a_new_goal_cancels_the_running_one() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    let out = ex.handle(goal(0.0, 3.0), fresh(), t);
    assert_eq!(
        out[0],
        Output::Cancel {
            id: "vitastar-r1-1-0-0".into()
        }
    );
    let Output::Status(s) = &out[1] else { panic!() };
    assert_eq!((s.goal_id, s.state), (1, PlanState::Cancelled));
    assert_eq!(
        states(&out[2..]),
        vec![PlanState::Accepted, PlanState::Planning]
    );
    // A late plan for the old goal is ignored.
    assert!(
        ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t)
            .is_empty()
    );
    assert_eq!(ex.active_goal(), Some(2));
}

#[test]
fn nothing_is_sent_from_a_stale_pose() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 1);
    let out = ex.handle(goal(3.0, 0.0), stale(), t);
    assert!(
        !out.iter()
            .any(|o| matches!(o, Output::RequestPlan(_) | Output::SendWaypoint { .. }))
    );
    let Output::Status(s) = &out[1] else { panic!() };
    assert!(
        s.message
            .contains("waiting for localisation: localisation is stale"),
        "{}",
        s.message
    );
    assert!(ex.handle(Input::Tick, stale(), t).is_empty());
    // Localisation back: the plan is requested from the fresh pose.
    let out = ex.handle(Input::Tick, fresh(), t);
    assert!(matches!(out[0], Output::RequestPlan(_)));
    // The plan arrives but the pose went stale meanwhile: no waypoint.
    let out = ex.handle(Input::Plan(Box::new(plan(1, &line()))), stale(), t);
    assert!(sent(&out).is_empty(), "{out:?}");
    assert_eq!(ex.phase_name(), "waiting-for-pose");
    ex.handle(Input::Tick, fresh(), t);
    let out = ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    assert_eq!(sent(&out).len(), 1);
    // Stale while executing: the move_base goal is cancelled; after a waypoint succeeds
    // while stale the next one is held back.
    let out = ex.handle(Input::Tick, stale(), t);
    assert_eq!(
        out[0],
        Output::Cancel {
            id: "vitastar-r1-1-0-0".into()
        }
    );
    assert!(ex.handle(Input::Tick, stale(), t).is_empty());
    let out = ex.handle(Input::Tick, fresh(), t);
    assert!(matches!(out[0], Output::RequestPlan(_)));
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    let out = ex.handle(
        result("vitastar-r1-1-1-0", goal_status::SUCCEEDED),
        stale(),
        t,
    );
    assert!(sent(&out).is_empty() && out.len() == 1, "{out:?}");
}

#[test]
fn invalid_plans_are_never_executed() {
    let t = Instant::now();
    let cases: Vec<(RobotPlan, &str)> = vec![
        (plan(1, &[]), "invalid plan: the plan has no poses"),
        (
            plan(1, &[(0.0, 0.0), (f64::NAN, 0.0), (3.0, 0.0)]),
            "invalid plan: pose 1 is not finite",
        ),
        (
            plan(1, &[(2.0, 0.0), (3.0, 0.0)]),
            "invalid plan: the plan starts 2.000 m from the robot",
        ),
        (
            plan(1, &[(0.0, 0.0), (1.0, 0.0)]),
            "invalid plan: the plan ends 2.000 m from the goal",
        ),
        (
            RobotPlan::err(
                "r1",
                1,
                ErrorReply::new(
                    ErrorCode::GoalOccupied,
                    "goal cell (3, 4) is inside an obstacle",
                ),
            ),
            "planner: GOAL_OCCUPIED (206): goal cell (3, 4) is inside an obstacle",
        ),
        (
            RobotPlan {
                version: 1,
                robot_id: "r1".into(),
                goal_id: 1,
                plan: None,
                error: None,
            },
            "invalid plan: the reply has neither a plan nor an error",
        ),
    ];
    for (p, want) in cases {
        let mut ex = Executor::new(cfg(), 1);
        ex.handle(goal(3.0, 0.0), fresh(), t);
        let out = ex.handle(Input::Plan(Box::new(p)), fresh(), t);
        assert!(sent(&out).is_empty(), "{out:?}");
        let Output::Status(s) = &out[0] else {
            panic!("{out:?}")
        };
        assert_eq!(s.state, PlanState::Failed);
        assert!(s.message.starts_with(want), "{} vs {want}", s.message);
        assert_eq!(ex.phase_name(), "idle");
    }
    let mut ex = Executor::new(cfg(), 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    let mut p = plan(1, &line());
    p.plan.as_mut().unwrap().frame_id = "odom".into();
    let out = ex.handle(Input::Plan(Box::new(p)), fresh(), t);
    assert!(
        matches!(&out[0], Output::Status(s) if s.message == "invalid plan: the plan is in frame `odom`, not `map`")
    );
}

#[test]
fn malformed_and_off_map_goals_fail_before_planning() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 1);
    let bad = ErrorReply::new(
        ErrorCode::TfError,
        "goal frame `odom` is not the map frame `map`",
    );
    let out = ex.handle(
        Input::Goal {
            goal: Err(bad),
            origin: GoalOrigin::Ros,
        },
        fresh(),
        t,
    );
    assert_eq!(states(&out), vec![PlanState::Failed]);
    let out = ex.handle(goal(f64::INFINITY, 0.0), fresh(), t);
    assert!(
        matches!(&out[0], Output::Status(s) if s.message.starts_with("BAD_REQUEST (250): goal must be finite"))
    );
    ex.handle(
        Input::MapInfo(MapInfo::new(10, 10, 0.1, Pose2::new(0.0, 0.0, 0.0)).unwrap()),
        fresh(),
        t,
    );
    let out = ex.handle(goal(1.5, 0.5), fresh(), t);
    let Output::Status(s) = &out[0] else { panic!() };
    assert_eq!(
        s.message,
        "GOAL_OUTSIDE_MAP (204): goal (1.500, 0.500) m is outside the map `m` (10 x 10 cells of 0.1 m)"
    );
    assert!(!out.iter().any(|o| matches!(o, Output::RequestPlan(_))));
    assert_eq!(ex.active_goal(), None);
}

#[test]
fn aborted_or_blocked_goals_are_replanned_then_fail() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    let out = ex.handle(
        result("vitastar-r1-1-0-0", goal_status::ABORTED),
        fresh(),
        t,
    );
    assert!(matches!(out[0], Output::RequestPlan(_)), "{out:?}");
    assert!(!out.iter().any(|o| matches!(o, Output::Cancel { .. })));
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    // No progress for longer than blocked_after: cancel and re-plan (second re-plan).
    assert!(
        ex.handle(Input::Tick, fresh(), t + Duration::from_secs(4))
            .is_empty()
    );
    let out = ex.handle(Input::Tick, fresh(), t + Duration::from_secs(6));
    assert_eq!(
        out[0],
        Output::Cancel {
            id: "vitastar-r1-1-1-0".into()
        }
    );
    assert!(matches!(out[1], Output::RequestPlan(_)));
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    // Progress resets the clock.
    let moved = || Ok(Pose2::new(0.5, 0.0, 0.0));
    assert!(
        ex.handle(Input::Tick, moved(), t + Duration::from_secs(4))
            .is_empty()
    );
    assert!(
        ex.handle(Input::Tick, moved(), t + Duration::from_secs(8))
            .is_empty()
    );
    // Third failure exceeds max_replans = 2.
    let out = ex.handle(
        result("vitastar-r1-1-2-0", goal_status::REJECTED),
        moved(),
        t,
    );
    let Output::Status(s) = &out[0] else {
        panic!("{out:?}")
    };
    assert_eq!(s.state, PlanState::Failed);
    assert_eq!(
        s.message,
        "move_base REJECTED waypoint 0: t; gave up after 2 re-plans"
    );
}

#[test]
fn map_change_replans_and_planner_silence_times_out() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    let out = ex.handle(Input::MapChanged { revision: 2 }, fresh(), t);
    assert_eq!(
        out[0],
        Output::Cancel {
            id: "vitastar-r1-1-0-0".into()
        }
    );
    assert!(matches!(out[1], Output::RequestPlan(_)));
    let out = ex.handle(Input::Tick, fresh(), t + Duration::from_secs(4));
    let Output::Status(s) = &out[0] else { panic!() };
    assert_eq!(s.state, PlanState::Failed);
    assert!(
        s.message.starts_with("TIMEOUT (207): no plan within 3.0 s"),
        "{}",
        s.message
    );
}

#[test]
fn zenoh_goals_are_not_requested_twice_and_preemption_cancels() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 1);
    let z = Input::Goal {
        goal: Ok(PoseSpec::new(3.0, 0.0, Some(1.0))),
        origin: GoalOrigin::Zenoh { goal_id: 40 },
    };
    let out = ex.handle(z.clone(), fresh(), t);
    assert!(!out.iter().any(|o| matches!(o, Output::RequestPlan(_))));
    assert!(ex.handle(z, fresh(), t).is_empty());
    let out = ex.handle(Input::Plan(Box::new(plan(40, &line()))), fresh(), t);
    let Output::PublishPath(path) = &out[0] else {
        panic!()
    };
    assert_eq!(path.last().unwrap().yaw, 1.0);
    let out = ex.handle(
        result("vitastar-r1-40-0-0", goal_status::PREEMPTED),
        fresh(),
        t,
    );
    assert_eq!(states(&out), vec![PlanState::Cancelled]);
    // Later ROS goals are numbered after the Zenoh one.
    let out = ex.handle(goal(1.0, 0.0), fresh(), t);
    assert!(matches!(&out[1], Output::RequestPlan(g) if g.goal_id == 41));
}

/// A plan made on a map revision older than the newest announced is refused (the goal fails
/// with the reason); one on that revision is followed.
#[test]
fn plans_on_an_older_map_revision_are_refused() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 1);
    ex.handle(Input::MapChanged { revision: 3 }, fresh(), t);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    // `plan` makes plans on revision 1.
    let out = ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    let Output::Status(s) = &out[0] else {
        panic!("{out:?}")
    };
    assert_eq!(s.state, PlanState::Failed);
    assert_eq!(
        s.message,
        "invalid plan: the plan is on revision 1 of map `m`, revision 3 is out"
    );
    // An older announcement arriving late does not lower the bar.
    ex.handle(Input::MapChanged { revision: 2 }, fresh(), t);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    let mut fresh_plan = plan(2, &line());
    fresh_plan.plan.as_mut().unwrap().map_revision = 3;
    let out = ex.handle(Input::Plan(Box::new(fresh_plan)), fresh(), t);
    assert_eq!(states(&out), vec![PlanState::Executing], "{out:?}");
}

/// The robot's plan timeout exceeds the planner's whole chain (vitastar_proto::limits,
/// "Deadlines") in every built-in profile, and a profile waiting less is refused.
#[test]
fn robots_wait_longer_than_the_planner_may_take() {
    use vitastar_proto::limits::{DEFAULT_PLAN_BUDGET_MS, MIN_ROBOT_PLAN_TIMEOUT_MS};
    for robot in ["spot", "go1"] {
        let p = crate::profile::Profile::builtin(robot).unwrap();
        let ms = p.execution.plan_timeout_s * 1e3;
        assert!(ms >= MIN_ROBOT_PLAN_TIMEOUT_MS as f64, "{robot}: {ms} ms");
        // What it tells the planner still covers the planner's default budget.
        let budget = (ms as u32).saturating_sub(vitastar_proto::limits::PLAN_REPLY_MARGIN_MS);
        assert!(budget >= DEFAULT_PLAN_BUDGET_MS, "{robot}: {budget} ms");
    }
    let text = include_str!("../../../../deploy/robots/go1.yaml")
        .replace("plan_timeout_s: 10.0", "plan_timeout_s: 5.0");
    let e = crate::profile::Profile::parse(&text, "short").unwrap_err();
    assert!(e.to_string().contains("execution.plan_timeout_s"), "{e}");
}

fn at(x: f64, y: f64) -> Result<Pose2, LocalisationError> {
    Ok(Pose2::new(x, y, 0.0))
}

fn mb_status(id: &str, status: u8) -> Input {
    Input::MoveBaseStatus {
        goals: vec![
            ("someone-else".into(), goal_status::ACTIVE),
            (id.into(), status),
        ],
    }
}

/// Within the lookahead of a waypoint the next one goes out (move_base preempts the old goal
/// by itself: no cancel), jumping over waypoints already within it; the last waypoint is
/// never skipped, and only its SUCCEEDED ends the goal.
#[test]
fn waypoints_are_sent_ahead_and_only_the_last_succeeds() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    let pts: Vec<(f64, f64)> = (0..=12).map(|i| (i as f64 * 0.25, 0.0)).collect();
    let out = ex.handle(Input::Plan(Box::new(plan(1, &pts))), fresh(), t);
    assert_eq!(
        sent(&out),
        vec![("vitastar-r1-1-0-0".to_string(), 1.0, 0.0, 0.0)]
    );
    // 0.7 m from waypoint 0 (at 1.0): outside the 0.4 m lookahead.
    assert!(ex.handle(Input::Tick, at(0.3, 0.0), t).is_empty());
    let out = ex.handle(Input::Tick, at(0.65, 0.0), t);
    assert_eq!(
        sent(&out),
        vec![("vitastar-r1-1-0-1".to_string(), 2.0, 0.0, 0.0)]
    );
    assert!(
        !out.iter().any(|o| matches!(o, Output::Cancel { .. })),
        "{out:?}"
    );
    // move_base's PREEMPTED for the replaced goal is not someone else taking over.
    assert!(
        ex.handle(
            result("vitastar-r1-1-0-0", goal_status::PREEMPTED),
            fresh(),
            t
        )
        .is_empty()
    );
    let out = ex.handle(Input::Tick, at(1.8, 0.0), t);
    assert_eq!(
        sent(&out),
        vec![("vitastar-r1-1-0-2".to_string(), 3.0, 0.0, 0.0)]
    );
    // Within the lookahead of the last waypoint nothing more goes out.
    assert!(ex.handle(Input::Tick, at(2.95, 0.0), t).is_empty());
    let out = ex.handle(
        result("vitastar-r1-1-0-2", goal_status::SUCCEEDED),
        at(3.0, 0.0),
        t,
    );
    assert_eq!(states(&out), vec![PlanState::Succeeded]);

    // With a lookahead longer than the spacing, waypoints within it are skipped: from 0.6 m,
    // waypoint 1 (1.4 m away) is inside 1.5 m, so the last one goes out.
    let mut c = cfg();
    c.lookahead_m = 1.5;
    let mut ex = Executor::new(c, 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    ex.handle(Input::Plan(Box::new(plan(1, &pts))), fresh(), t);
    let out = ex.handle(Input::Tick, at(0.6, 0.0), t);
    assert_eq!(
        sent(&out),
        vec![("vitastar-r1-1-0-2".to_string(), 3.0, 0.0, 0.0)]
    );
}

#[test]
fn move_base_lost_or_silent_fails_the_goal_and_stops_the_robot() {
    let mut c = cfg();
    c.status_timeout = Duration::from_secs(2);
    let t = Instant::now();
    // LOST for the current waypoint.
    let mut ex = Executor::new(c.clone(), 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    assert!(
        ex.handle(
            mb_status("vitastar-r1-1-0-0", goal_status::ACTIVE),
            fresh(),
            t
        )
        .is_empty()
    );
    let out = ex.handle(
        mb_status("vitastar-r1-1-0-0", goal_status::LOST),
        fresh(),
        t,
    );
    assert_eq!(
        out[0],
        Output::Cancel {
            id: "vitastar-r1-1-0-0".into()
        }
    );
    assert!(matches!(out[1], Output::StopMotion { .. }), "{out:?}");
    let Output::Status(s) = &out[2] else {
        panic!("{out:?}")
    };
    assert_eq!(
        (s.state, s.message.as_str()),
        (
            PlanState::Failed,
            "move_base lost waypoint 0 (goal `vitastar-r1-1-0-0` reported LOST)"
        )
    );

    // Status stops arriving: the action server is gone.
    let mut ex = Executor::new(c.clone(), 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    let t1 = t + Duration::from_millis(200);
    ex.handle(
        mb_status("vitastar-r1-1-0-0", goal_status::ACTIVE),
        fresh(),
        t1,
    );
    assert!(
        ex.handle(Input::Tick, fresh(), t1 + Duration::from_millis(1900))
            .is_empty()
    );
    let out = ex.handle(Input::Tick, fresh(), t1 + Duration::from_millis(2100));
    assert!(matches!(out[1], Output::StopMotion { .. }), "{out:?}");
    let Output::Status(s) = &out[2] else {
        panic!("{out:?}")
    };
    assert_eq!(s.state, PlanState::Failed);
    assert_eq!(
        s.message,
        "no move_base status for 2.0 s while driving to waypoint 0: the action server is gone"
    );

    // Status arrives but never lists the waypoint: re-planned as blocked.
    let mut ex = Executor::new(c, 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    let mut out = Vec::new();
    for ms in (100..=2100).step_by(100) {
        let now = t + Duration::from_millis(ms);
        ex.handle(mb_status("other", goal_status::ACTIVE), fresh(), now);
        out = ex.handle(Input::Tick, fresh(), now);
        if !out.is_empty() {
            break;
        }
    }
    assert!(matches!(out[1], Output::RequestPlan(_)), "{out:?}");
    let Output::Status(s) = &out[2] else {
        panic!("{out:?}")
    };
    assert_eq!(
        s.message,
        "re-planning (move_base never listed goal `vitastar-r1-1-0-0` in 2.0 s): planning from (0.000, 0.000) m"
    );
}

#[test]
fn a_stop_cancels_the_goal_whatever_its_phase() {
    let t = Instant::now();
    let stop = |goal_id| Input::Cancel {
        goal_id,
        reason: "operator".into(),
    };
    // Executing: move_base goal cancelled, robot stopped, goal cancelled.
    let mut ex = Executor::new(cfg(), 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    // A stop for another goal changes nothing.
    assert!(ex.handle(stop(Some(2)), fresh(), t).is_empty());
    let out = ex.handle(stop(Some(1)), fresh(), t);
    assert_eq!(
        out[0],
        Output::Cancel {
            id: "vitastar-r1-1-0-0".into()
        }
    );
    assert_eq!(
        out[1],
        Output::StopMotion {
            reason: "operator".into()
        }
    );
    let Output::Status(s) = &out[2] else {
        panic!("{out:?}")
    };
    assert_eq!(
        (s.goal_id, s.state, s.message.as_str()),
        (1, PlanState::Cancelled, "stopped: operator")
    );
    assert_eq!(ex.phase_name(), "idle");
    // Idle: nothing to do.
    assert!(ex.handle(stop(None), fresh(), t).is_empty());
    // Planning: the goal ends, the late plan is not executed.
    ex.handle(goal(3.0, 0.0), fresh(), t);
    let out = ex.handle(stop(None), fresh(), t);
    assert_eq!(states(&out), vec![PlanState::Cancelled]);
    assert!(
        ex.handle(Input::Plan(Box::new(plan(2, &line()))), fresh(), t)
            .is_empty()
    );
}

#[test]
fn a_pose_that_does_not_come_back_fails_the_goal() {
    let mut c = cfg();
    c.resume_within = Duration::from_secs(5);
    let t = Instant::now();
    let mut ex = Executor::new(c, 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    let t1 = t + Duration::from_secs(1);
    let out = ex.handle(Input::Tick, stale(), t1);
    assert!(matches!(out[0], Output::Cancel { .. }), "{out:?}");
    assert_eq!(ex.phase_name(), "waiting-for-pose");
    assert!(
        ex.handle(Input::Tick, stale(), t1 + Duration::from_millis(4900))
            .is_empty()
    );
    let out = ex.handle(Input::Tick, stale(), t1 + Duration::from_millis(5100));
    let Output::Status(s) = &out[0] else {
        panic!("{out:?}")
    };
    assert_eq!(s.state, PlanState::Failed);
    assert_eq!(
        s.message,
        "localisation did not come back within 5.0 s: localisation is stale: last good pose 1.00 s ago (limit 0.50 s)"
    );
    // Coming back later starts nothing.
    assert!(
        ex.handle(Input::Tick, fresh(), t1 + Duration::from_secs(6))
            .is_empty()
    );
    assert_eq!(ex.phase_name(), "idle");
}

#[test]
fn map_changes_count_against_the_replan_limit() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    for revision in 2..=3 {
        let mut p = plan(1, &line());
        if let Some(pl) = p.plan.as_mut() {
            pl.map_revision = revision - 1;
        }
        let out = ex.handle(Input::Plan(Box::new(p)), fresh(), t);
        assert_eq!(states(&out), vec![PlanState::Executing], "{out:?}");
        let out = ex.handle(Input::MapChanged { revision }, fresh(), t);
        assert!(matches!(out[1], Output::RequestPlan(_)), "{out:?}");
    }
    let out = ex.handle(Input::MapChanged { revision: 4 }, fresh(), t);
    let Output::Status(s) = &out[0] else {
        panic!("{out:?}")
    };
    assert_eq!(s.state, PlanState::Failed);
    assert_eq!(
        s.message,
        "the map changed to revision 4; gave up after 2 re-plans"
    );
}

fn link(up: bool) -> Input {
    Input::PlannerLink {
        up,
        why: if up { "back".into() } else { "silent".into() },
    }
}

fn cancels(out: &[Output]) -> Vec<String> {
    out.iter()
        .filter_map(|o| match o {
            Output::Cancel { id } => Some(id.clone()),
            _ => None,
        })
        .collect()
}

fn stops(out: &[Output]) -> usize {
    out.iter()
        .filter(|o| matches!(o, Output::StopMotion { .. }))
        .count()
}

fn requests(out: &[Output]) -> Vec<RobotGoal> {
    out.iter()
        .filter_map(|o| match o {
            Output::RequestPlan(g) => Some(g.clone()),
            _ => None,
        })
        .collect()
}

fn messages(out: &[Output]) -> Vec<String> {
    out.iter()
        .filter_map(|o| match o {
            Output::Status(s) => Some(s.message.clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn a_lost_link_mid_execution_stops_the_robot_and_replans_when_back() {
    let t = Instant::now();
    let s = |n| t + Duration::from_secs(n);
    let mut ex = Executor::new(cfg(), 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    assert_eq!(ex.phase_name(), "executing");
    let out = ex.handle(link(false), at(0.8, 0.0), s(1));
    assert_eq!(cancels(&out), vec!["vitastar-r1-1-0-0".to_string()]);
    assert_eq!(stops(&out), 1);
    assert_eq!(states(&out), vec![PlanState::Executing]);
    let m = &messages(&out)[0];
    assert!(
        m.starts_with("paused")
            && m.contains("SERVICE_UNAVAILABLE (252): the planner is unreachable: silent"),
        "{m}"
    );
    assert_eq!(ex.phase_name(), "waiting-for-link");
    // The cancelled waypoint's PREEMPTED, a repeated "down", ticks: nothing more.
    for input in [
        result("vitastar-r1-1-0-0", goal_status::PREEMPTED),
        link(false),
        Input::Tick,
    ] {
        assert_eq!(ex.handle(input, at(0.8, 0.0), s(5)), vec![]);
    }
    // A plan that was on its way (asked for before the loss) is dropped.
    let late = plan(1, &line());
    assert_eq!(
        ex.handle(Input::Plan(Box::new(late)), at(0.8, 0.0), s(6)),
        vec![]
    );
    // The link is back: planned again from where the robot is now, not counted as a re-plan.
    let out = ex.handle(link(true), at(0.8, 0.0), s(8));
    let r = requests(&out);
    assert_eq!(r.len(), 1);
    assert_eq!(r[0].start, Some(PoseSpec::new(0.8, 0.0, Some(0.0))));
    assert_eq!(states(&out), vec![PlanState::Planning]);
    let pts: Vec<(f64, f64)> = (0..=4).map(|i| (0.8 + i as f64 * 0.55, 0.0)).collect();
    let out = ex.handle(Input::Plan(Box::new(plan(1, &pts))), at(0.8, 0.0), s(8));
    // A new attempt: fresh move_base ids.
    assert_eq!(sent(&out)[0].0, "vitastar-r1-1-1-0");
    assert_eq!(states(&out), vec![PlanState::Executing]);
}

#[test]
fn a_link_not_back_in_time_fails_the_goal() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    ex.handle(link(false), fresh(), t);
    assert_eq!(
        ex.handle(Input::Tick, fresh(), t + Duration::from_secs(19)),
        vec![]
    );
    let out = ex.handle(Input::Tick, fresh(), t + Duration::from_secs(21));
    assert_eq!(states(&out), vec![PlanState::Failed]);
    assert!(
        messages(&out)[0].starts_with(
            "the planner link did not come back within 20.0 s: SERVICE_UNAVAILABLE (252)"
        ),
        "{out:?}"
    );
    assert_eq!(ex.active_goal(), None);
    // Back later: nothing resumes by itself.
    assert_eq!(
        ex.handle(link(true), fresh(), t + Duration::from_secs(30)),
        vec![]
    );
}

#[test]
fn a_goal_waiting_for_its_plan_gets_a_coded_error_and_asks_again_when_back() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 1);
    let out = ex.handle(goal(3.0, 0.0), fresh(), t);
    assert_eq!(requests(&out).len(), 1);
    let out = ex.handle(link(false), fresh(), t + Duration::from_secs(2));
    assert_eq!(states(&out), vec![PlanState::Planning]);
    assert!(
        messages(&out)[0].contains("SERVICE_UNAVAILABLE (252)"),
        "{out:?}"
    );
    // Nothing to cancel or stop: the robot was not moving.
    assert!(cancels(&out).is_empty() && stops(&out) == 0);
    // The plan timeout does not fail it while the link is down; the link limit does.
    assert_eq!(
        ex.handle(Input::Tick, fresh(), t + Duration::from_secs(10)),
        vec![]
    );
    // The answer to the first request arrives: dropped.
    let out = ex.handle(
        Input::Plan(Box::new(plan(1, &line()))),
        fresh(),
        t + Duration::from_secs(11),
    );
    assert!(sent(&out).is_empty());
    let out = ex.handle(link(true), fresh(), t + Duration::from_secs(12));
    assert_eq!(requests(&out).len(), 1);
    let out = ex.handle(
        Input::Plan(Box::new(plan(1, &line()))),
        fresh(),
        t + Duration::from_secs(12),
    );
    assert_eq!(sent(&out).len(), 1);
}

#[test]
fn no_plan_is_asked_for_while_the_link_is_down() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 1);
    assert_eq!(ex.handle(link(false), fresh(), t), vec![]);
    let out = ex.handle(goal(3.0, 0.0), fresh(), t);
    assert!(requests(&out).is_empty(), "{out:?}");
    assert_eq!(states(&out), vec![PlanState::Accepted, PlanState::Accepted]);
    assert!(messages(&out)[1].starts_with("waiting for the planner: SERVICE_UNAVAILABLE"));
    assert_eq!(ex.phase_name(), "waiting-for-link");
    // A Zenoh goal (the planner got it, but its answer cannot come): asked for again when back.
    let z = Input::Goal {
        goal: Ok(PoseSpec::new(2.0, 0.0, None)),
        origin: GoalOrigin::Zenoh { goal_id: 50 },
    };
    let out = ex.handle(z, fresh(), t);
    assert!(requests(&out).is_empty());
    let out = ex.handle(link(true), fresh(), t + Duration::from_secs(1));
    let r = requests(&out);
    assert_eq!(r.len(), 1);
    assert_eq!(r[0].goal_id, 50);
    // A pose that turned stale meanwhile: it waits for the pose first.
    ex.handle(link(false), fresh(), t + Duration::from_secs(2));
    let out = ex.handle(link(true), stale(), t + Duration::from_secs(3));
    assert!(requests(&out).is_empty());
    assert_eq!(ex.phase_name(), "waiting-for-pose");
    let out = ex.handle(Input::Tick, fresh(), t + Duration::from_secs(4));
    assert_eq!(requests(&out).len(), 1);
}

#[test]
fn a_stop_while_the_link_is_down_cancels_the_goal() {
    let t = Instant::now();
    let mut ex = Executor::new(cfg(), 1);
    ex.handle(goal(3.0, 0.0), fresh(), t);
    ex.handle(Input::Plan(Box::new(plan(1, &line()))), fresh(), t);
    ex.handle(link(false), fresh(), t);
    let out = ex.handle(
        Input::Cancel {
            goal_id: None,
            reason: "operator".into(),
        },
        fresh(),
        t,
    );
    assert_eq!(states(&out), vec![PlanState::Cancelled]);
    assert_eq!(ex.active_goal(), None);
}
