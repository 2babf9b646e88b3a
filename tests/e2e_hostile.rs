//! Hostile input over the wire, against the real services: a third-party Zenoh session (the
//! attacker, with no more than an anonymous client's rights on the open stack) forges robot
//! poses and plans, and sends oversized or out-of-range plan requests.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use vitastar_e2e::*;
use vitastar_proto::{
    CellMsg, ErrorCode, GridOptionsMsg, GuidanceReply, GuidanceRequest, Plan, PlanState,
    PlanStatus, PlanTimings, Planner, PoseMsg, RobotGoal, RobotPlan, RobotPose, keys,
};
use vitastar_svc::reply::publish;

/// Waits until `inbox` holds a message for which `f` gives `Some`.
async fn wait_for<T: vitastar_proto::Message + Clone + Send + 'static, U>(
    inbox: &Inbox<T>,
    timeout: Duration,
    f: impl Fn(&T) -> Option<U>,
) -> Option<U> {
    wait_until_async(timeout, || async { inbox.all().iter().find_map(&f) }).await
}

/// Poses put on `vitastar/robot/evil/pose` claiming to be robot `mock`, and on
/// `vitastar/robot/mock/pose` claiming to be robot `other`, do not become either robot's
/// start: astar-search keys poses by the key expression and drops the mismatched ones.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn forged_poses_are_not_used_as_a_robots_start() {
    let (stack, s) = Stack::with_client(StackOptions::default()).await;
    let attacker = stack.client().await.unwrap();
    let (_, pm) = load_mrpb("office01").unwrap();
    let pairs = world_pairs(&pm, 2, 11);
    let ((start, goal), (forged, _)) = (pairs[0], pairs[1]);
    let true_cell: CellMsg = pm.info.world_to_cell(start.x, start.y).unwrap().into();
    let forged_cell: CellMsg = pm.info.world_to_cell(forged.x, forged.y).unwrap().into();
    assert_ne!(true_cell, forged_cell);

    let mock_poses = Inbox::<RobotPose>::subscribe(&s, &keys::robot_pose("mock").unwrap()).await;
    let mock_plans = Inbox::<RobotPlan>::subscribe(&s, &keys::robot_plan("mock").unwrap()).await;
    let other_plans = Inbox::<RobotPlan>::subscribe(&s, &keys::robot_plan("other").unwrap()).await;

    // The real robot, idle at `start`, publishing its pose at 20 Hz.
    let robot = mock_robot(
        &stack.router.endpoint(),
        &["--start", &format!("{},{},0", start.x, start.y)],
        stack.dir.path(),
    )
    .unwrap();
    let seen = wait_for(&mock_poses, Duration::from_secs(20), |p| {
        (p.robot_id == "mock").then_some(())
    })
    .await;
    assert!(seen.is_some(), "no pose of the mock robot\n{}", robot.log());

    // The attacker floods both forgeries, far more often than the robot publishes.
    let stop = Arc::new(AtomicBool::new(false));
    let flood = {
        let (attacker, stop) = (attacker.clone(), stop.clone());
        let pose = PoseMsg::new(forged.x, forged.y, 0.0);
        tokio::spawn(async move {
            let evil = keys::robot_pose("evil").unwrap();
            let mock = keys::robot_pose("mock").unwrap();
            while !stop.load(Ordering::Relaxed) {
                let now = vitastar_proto::now_ns();
                publish(&attacker, &evil, &RobotPose::new("mock", "map", now, pose)).await;
                publish(&attacker, &mock, &RobotPose::new("other", "map", now, pose)).await;
                tokio::time::sleep(Duration::from_millis(2)).await;
            }
        })
    };
    tokio::time::sleep(Duration::from_millis(500)).await;

    // Goals with no start: planned from the pose astar-search holds for the robot.
    let goal_id = vitastar_proto::now_ns() / 1_000_000 + 1_000_000;
    let g = RobotGoal::new("mock", goal_id, "office01", goal, Planner::Astar);
    publish(&s, &keys::robot_goal("mock").unwrap(), &g).await;
    let g_other = RobotGoal::new("other", 7, "office01", goal, Planner::Astar);
    publish(&s, &keys::robot_goal("other").unwrap(), &g_other).await;

    let plan = wait_for(&mock_plans, Duration::from_secs(30), |p| {
        (p.goal_id == goal_id).then(|| p.clone())
    })
    .await;
    let other = wait_for(&other_plans, Duration::from_secs(10), |p| {
        (p.goal_id == 7).then(|| p.clone())
    })
    .await;
    stop.store(true, Ordering::Relaxed);
    flood.await.unwrap();

    let plan = plan.unwrap_or_else(|| panic!("no plan for the goal\n{}", stack.logs()));
    let plan = match plan.plan {
        Some(p) => p,
        None => panic!("error plan {:?}", plan.error),
    };
    assert_eq!(plan.start_cell, true_cell, "planned from a forged pose");
    let first = plan.poses[0];
    assert!(
        (first.x - start.x).abs() < 1e-9 && (first.y - start.y).abs() < 1e-9,
        "{first:?} is not the true start {start:?}"
    );
    // Robot `other` never published a pose: the forged one on mock's key is not its pose.
    let other = other.unwrap_or_else(|| panic!("no answer for robot other\n{}", stack.logs()));
    let err = other.error.expect("an error plan for robot other");
    assert_eq!(err.code, ErrorCode::TfError, "{err}");
    assert!(err.message.contains("no pose of robot `other`"), "{err}");

    let log = stack.astar.as_ref().unwrap().log();
    assert!(
        log.contains("pose refused: its payload names another robot than its key"),
        "{log}"
    );
}

/// A plan with the fields of a good one (robot `mock`, the goal being planned, map frame).
fn plan_for(robot: &str, goal_id: u64, poses: Vec<PoseMsg>) -> RobotPlan {
    let plan = Plan {
        version: vitastar_proto::PROTOCOL_VERSION,
        map_id: "office01".into(),
        map_revision: 1,
        frame_id: "map".into(),
        planner: Planner::Astar,
        cost: 1.0,
        length_m: 1.0,
        expansions: 1,
        start_cell: CellMsg::default(),
        goal_cell: CellMsg::default(),
        timings: PlanTimings::default(),
        search_cost: 1.0,
        alpha: None,
        fallback: None,
        cost_model: Default::default(),
        poses,
    };
    RobotPlan::ok(robot, goal_id, plan)
}

/// Forged plans on `vitastar/robot/mock/plan` (for another robot id, with a NaN pose, in
/// another frame, with no poses, starting far from the robot, on a map revision older than the
/// newest announced) are not followed: the robot stays `planning`, then a valid
/// plan for it is followed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn forged_plans_are_not_followed() {
    let opts = StackOptions {
        maps: vec![],
        astar: false,
        ..StackOptions::default()
    };
    let (stack, s) = Stack::with_client(opts).await;
    let attacker = stack.client().await.unwrap();
    let statuses = Inbox::<PlanStatus>::subscribe(&s, &keys::robot_status("mock").unwrap()).await;
    let poses = Inbox::<RobotPose>::subscribe(&s, &keys::robot_pose("mock").unwrap()).await;
    let robot = mock_robot(
        &stack.router.endpoint(),
        &[
            "--plan-timeout-ms",
            "120000",
            "--start",
            "1,1,0",
            "--goal",
            "2,1,0",
        ],
        stack.dir.path(),
    )
    .unwrap();
    let goal_id = wait_for(&statuses, Duration::from_secs(20), |st| {
        (st.state == PlanState::Planning).then_some(st.goal_id)
    })
    .await
    .unwrap_or_else(|| panic!("the robot is not planning\n{}", robot.log()));

    let key = keys::robot_plan("mock").unwrap();
    let good = vec![PoseMsg::new(1.0, 1.0, 0.0), PoseMsg::new(2.0, 1.0, 0.0)];
    let far = vec![
        PoseMsg::new(1.0, 1.0, 0.0),
        PoseMsg::new(1000.0, 1000.0, 0.0),
    ];
    let mut wrong_frame = plan_for("mock", goal_id, good.clone());
    wrong_frame.plan.as_mut().unwrap().frame_id = "odom".into();
    let mut wrong_map = plan_for("mock", goal_id, good.clone());
    wrong_map.plan.as_mut().unwrap().map_id = "room02".into();
    // Starts 3 m from the robot (at 1,1): past its 1 m start tolerance (on the newest revision,
    // announced below).
    let mut far_start = plan_for(
        "mock",
        goal_id,
        vec![PoseMsg::new(4.0, 1.0, 0.0), PoseMsg::new(2.0, 1.0, 0.0)],
    );
    far_start.plan.as_mut().unwrap().map_revision = 5;
    // Revision 5 of office01 is announced below: a plan on revision 1 is stale.
    publish(
        &attacker,
        &keys::map_changed("office01").unwrap(),
        &vitastar_proto::MapChanged::new("office01", 5),
    )
    .await;
    wait_until(Duration::from_secs(10), || {
        robot.log().contains("map changed")
    });
    let stale = plan_for("mock", goal_id, good.clone());
    let forged = [
        plan_for("other", goal_id, far),
        plan_for(
            "mock",
            goal_id,
            vec![
                PoseMsg::new(1.0, 1.0, 0.0),
                PoseMsg::new(f64::NAN, 1.0, 0.0),
            ],
        ),
        wrong_frame,
        wrong_map,
        plan_for("mock", goal_id, vec![]),
        far_start,
        stale,
    ];
    for p in &forged {
        publish(&attacker, &key, p).await;
    }
    tokio::time::sleep(Duration::from_secs(2)).await;

    let states: Vec<PlanState> = statuses
        .all()
        .iter()
        .filter(|st| st.goal_id == goal_id)
        .map(|st| st.state)
        .collect();
    assert_eq!(
        states,
        [PlanState::Accepted, PlanState::Planning],
        "{}",
        robot.log()
    );
    assert!(
        poses
            .all()
            .iter()
            .all(|p| p.pose.x.is_finite() && p.pose.x < 10.0),
        "the robot moved on a forged plan"
    );
    let log = robot.log();
    for why in [
        "plan for another robot on my key, ignored",
        "plan refused: pose 1 is not finite",
        "plan refused: the plan is in frame `odom`, not `map`",
        "plan refused: the plan is on map `room02`, not `office01`",
        "plan refused: the plan has no poses",
        "plan refused: the plan starts 3.000 m from the robot (limit 1.000 m)",
        "plan refused: the plan is on revision 1 of map `office01`, revision 5 is out",
    ] {
        assert!(log.contains(why), "no `{why}` in\n{log}");
    }

    // The robot was listening all along: a valid plan for it (on the newest revision) is
    // followed to its end.
    let mut valid = plan_for("mock", goal_id, good);
    valid.plan.as_mut().unwrap().map_revision = 5;
    publish(&attacker, &key, &valid).await;
    let done = wait_for(&statuses, Duration::from_secs(20), |st| {
        (st.goal_id == goal_id && st.state.is_terminal()).then_some(st.state)
    })
    .await;
    assert_eq!(done, Some(PlanState::Succeeded), "{}", robot.log());
}

/// Oversized and out-of-range plan requests get small coded errors, and astar-search goes on
/// answering: a 5 MB `frame_id` in a payload (refused by its size) and in a selector, `tolerance=1e308`, NaN and
/// negative tolerances, a 1 MB unknown parameter name.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn oversized_and_out_of_range_requests_get_small_coded_errors() {
    let (stack, s) = Stack::with_client(StackOptions::default()).await;
    let (_, pm) = load_mrpb("office01").unwrap();
    let (start, goal) = world_pairs(&pm, 1, 5)[0];
    let t = Duration::from_secs(20);
    let huge = "f".repeat(5 << 20);

    let mut req = vitastar_proto::PlanRequest::new("office01", start, goal, Planner::Astar);
    req.frame_id = Some(huge.clone());
    let payload = vitastar_proto::encode(&req).unwrap();
    assert!(payload.len() > 5 << 20);
    let e = get_one::<Plan>(&s, keys::PLAN, Some(payload.clone()), t)
        .await
        .unwrap()
        .unwrap_err();
    assert_eq!(e.code, ErrorCode::BadRequest, "{e}");
    assert!(e.message.len() <= 250, "{} bytes", e.message.len());
    // Refused by its size, before it is decoded.
    assert_eq!(
        e.message,
        format!(
            "a PlanRequest payload is {} bytes, at most 65536 are accepted",
            payload.len()
        )
    );

    let base =
        vitastar_proto::PlanRequest::new("office01", start, goal, Planner::Astar).to_params();
    let long_name = "n".repeat(1 << 20);
    for (extra, starts) in [
        (
            format!("frame={huge}"),
            "parameter `frame` is 5242880 bytes long",
        ),
        (
            "tolerance=1e308".into(),
            "parameter `tolerance`: expected metres in 0..=5, got `1e308`",
        ),
        (
            "tolerance=NaN".into(),
            "parameter `tolerance`: expected metres in 0..=5, got `NaN`",
        ),
        (
            "tolerance=-1".into(),
            "parameter `tolerance`: expected metres in 0..=5, got `-1`",
        ),
        (format!("{long_name}=1"), "unknown parameter `nnnn"),
    ] {
        let sel = format!("{}?{base};{extra}", keys::PLAN);
        let e = get_one::<Plan>(&s, &sel, None, t)
            .await
            .unwrap()
            .unwrap_err();
        assert_eq!(e.code, ErrorCode::BadRequest, "{e}");
        assert!(e.message.len() <= 250, "{} bytes", e.message.len());
        assert!(e.message.starts_with(starts), "{e}");
    }

    // Still serving: the normal plan, equal to the in-process one.
    let plan = query_plan(&s, "office01", start, goal, Planner::Astar, t)
        .await
        .unwrap()
        .unwrap();
    let local = in_process_plan(&pm, start, goal, None).unwrap();
    assert_eq!(plan.poses.len(), local.poses.len());
    assert!((plan.length_m - local.length_m).abs() < 1e-9, "{plan:?}");
    assert!(
        stack
            .astar
            .as_ref()
            .unwrap()
            .log()
            .contains("astar-search serving")
    );
}

/// Puts larger than their message type's payload limit are dropped, with a log, before they
/// are decoded, and the service keeps serving: a well-formed 1 MB pose of robot `big` is not
/// taken as its pose (its goal with no start fails with TF_ERROR), a 1 MB goal is not planned.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn oversized_puts_are_dropped_and_the_service_keeps_serving() {
    let (stack, s) = Stack::with_client(StackOptions::default()).await;
    let attacker = stack.client().await.unwrap();
    let (_, pm) = load_mrpb("office01").unwrap();
    let (start, goal) = world_pairs(&pm, 1, 3)[0];
    let plans = Inbox::<RobotPlan>::subscribe(&s, &keys::robot_plan("big").unwrap()).await;

    let big_frame = "m".repeat(1 << 20);
    let pose = RobotPose::new(
        "big",
        big_frame.clone(),
        1,
        PoseMsg::new(start.x, start.y, 0.0),
    );
    let bytes = vitastar_proto::encode(&pose).unwrap();
    assert!(bytes.len() > 1 << 20);
    publish(&attacker, &keys::robot_pose("big").unwrap(), &pose).await;
    let mut huge_goal = RobotGoal::new("big", 1, "office01", goal, Planner::Astar);
    huge_goal.start = Some(start);
    huge_goal.frame_id = big_frame;
    publish(&attacker, &keys::robot_goal("big").unwrap(), &huge_goal).await;

    let astar = stack.astar.as_ref().unwrap();
    let dropped = |what: &str, len: usize| {
        format!("dropped: a {what} payload is {len} bytes, at most 65536 are accepted")
    };
    let pose_line = dropped("RobotPose", bytes.len());
    let goal_line = dropped(
        "RobotGoal",
        vitastar_proto::encode(&huge_goal).unwrap().len(),
    );
    let logged = wait_until(Duration::from_secs(10), || {
        let log = astar.log();
        log.contains(&pose_line) && log.contains(&goal_line)
    });
    assert!(
        logged,
        "no `{pose_line}` / `{goal_line}` in\n{}",
        astar.log()
    );

    // The dropped pose is not robot big's pose; the dropped goal got no plan.
    let g = RobotGoal::new("big", 2, "office01", goal, Planner::Astar);
    publish(&s, &keys::robot_goal("big").unwrap(), &g).await;
    let answer = wait_for(&plans, Duration::from_secs(20), |p| {
        (p.goal_id == 2).then(|| p.clone())
    })
    .await
    .unwrap_or_else(|| panic!("no answer to goal 2\n{}", stack.logs()));
    let err = answer.error.expect("goal 2 fails: no pose of big known");
    assert_eq!(err.code, ErrorCode::TfError, "{err}");
    assert!(
        plans.all().iter().all(|p| p.goal_id != 1),
        "the 1 MB goal was planned"
    );

    // Still serving.
    let plan = office01_astar_plan(&s, start, goal).await;
    assert_eq!(
        plan.start_cell,
        pm.info.world_to_cell(start.x, start.y).unwrap().into()
    );
}

/// guidance-inference bounds what a peer asks of it: an inflation radius past the limit and a
/// payload larger than a `GuidanceRequest` may be get coded errors, and a well-formed request
/// is still answered.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn guidance_requests_out_of_bounds_get_coded_errors() {
    let (_stack, s) = Stack::with_client(StackOptions {
        guidance: vec!["vit".into()],
        ..Default::default()
    })
    .await;
    let key = keys::guidance("vit").unwrap();
    let t = Duration::from_secs(60);
    let (start, goal) = (
        CellMsg { col: 27, row: 264 },
        CellMsg { col: 136, row: 166 },
    );
    let ask = async |req: &GuidanceRequest, extra: usize| {
        let mut payload = vitastar_proto::encode(req).unwrap();
        payload.resize(payload.len() + extra, 0);
        get_one::<GuidanceReply>(&s, &key, Some(payload), t)
            .await
            .unwrap()
    };
    let grid = GridOptionsMsg::from(vitastar_core::GridOptions::default());
    let rev = map_revision(&s, "office01").await;
    let ok = GuidanceRequest::new("office01", rev, grid, start, goal);
    let mut wide = ok.clone();
    wide.grid.inflation_radius_m = 1e308;
    let e = ask(&wide, 0).await.unwrap_err();
    assert_eq!(e.code, ErrorCode::BadRequest, "{e}");
    assert!(e.message.contains("inflation radius"), "{e}");
    let e = ask(&ok, 1 << 20).await.unwrap_err();
    assert_eq!(e.code, ErrorCode::BadRequest, "{e}");
    assert!(e.message.contains("GuidanceRequest"), "{e}");
    let reply = ask(&ok, 0).await.unwrap();
    assert_eq!((reply.width, reply.height), (280, 280));
}

/// A payload of `depth` nested one-element arrays under one key of a map, then nil.
fn nested(depth: usize) -> Vec<u8> {
    let mut p = vec![0x81, 0xa7];
    p.extend_from_slice(b"version");
    p.extend(std::iter::repeat_n(0x91, depth));
    p.push(0xc0);
    p
}

/// Deeply nested payloads (1000 and 100000 levels) get coded errors from astar-search and
/// guidance-inference (debug builds: a recursive decoder would overflow its stack), and both
/// answer a well-formed query afterwards. 1000 levels are refused by the depth scan
/// (`MALFORMED_PAYLOAD`); 100000 levels (100 KB) already by the 64 KiB request size bound
/// (`BAD_REQUEST`).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deeply_nested_payloads_get_coded_errors() {
    let (stack, s) = Stack::with_client(StackOptions {
        guidance: vec!["vit".into()],
        ..Default::default()
    })
    .await;
    let t = Duration::from_secs(60);
    let gkey = keys::guidance("vit").unwrap();
    for (depth, code, says) in [
        (
            1000,
            ErrorCode::MalformedPayload,
            "nests arrays or maps more than 32 deep",
        ),
        (100_000, ErrorCode::BadRequest, "at most 65536 are accepted"),
    ] {
        let e = get_one::<Plan>(&s, keys::PLAN, Some(nested(depth)), t)
            .await
            .unwrap()
            .unwrap_err();
        assert_eq!(e.code, code, "plan, depth {depth}: {e}");
        assert!(e.message.contains(says), "plan, depth {depth}: {e}");
        let e = get_one::<GuidanceReply>(&s, &gkey, Some(nested(depth)), t)
            .await
            .unwrap()
            .unwrap_err();
        assert_eq!(e.code, code, "guidance, depth {depth}: {e}");
        assert!(e.message.contains(says), "guidance, depth {depth}: {e}");
    }
    // Both still alive and answering.
    let (_, pm) = load_mrpb("office01").unwrap();
    let (start, goal) = world_pairs(&pm, 1, 11)[0];
    let plan = office01_astar_plan(&s, start, goal).await;
    assert_eq!(
        plan.start_cell,
        pm.info.world_to_cell(start.x, start.y).unwrap().into()
    );
    let grid = GridOptionsMsg::from(vitastar_core::GridOptions::default());
    let req = GuidanceRequest::new(
        "office01",
        map_revision(&s, "office01").await,
        grid,
        CellMsg { col: 27, row: 264 },
        CellMsg { col: 136, row: 166 },
    );
    let reply = get_one::<GuidanceReply>(&s, &gkey, Some(vitastar_proto::encode(&req).unwrap()), t)
        .await
        .unwrap()
        .unwrap();
    assert_eq!((reply.width, reply.height), (280, 280));
    for p in [&stack.astar, &stack.guidance] {
        let p = p.as_ref().unwrap();
        assert!(!p.log().contains("overflow"), "{}", p.log());
    }
}

/// 200 concurrent plan queries on mall against `--max-concurrent 4`: each gets a plan or a
/// coded `BUSY` at once (no timeouts, no lost queries), some of each, and astar-search answers
/// normally afterwards.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_burst_past_the_concurrency_bound_gets_plans_or_busy() {
    let (stack, s) = Stack::with_client(StackOptions {
        maps: vec!["mall".into()],
        astar_args: ["--max-concurrent", "4", "--search-threads", "1"]
            .map(String::from)
            .to_vec(),
        ..Default::default()
    })
    .await;
    let (_, pm) = load_mrpb("mall").unwrap();
    let pairs = world_pairs(&pm, 200, 77);
    let t = Duration::from_secs(120);
    // The map is fetched once first, so the burst is about the searches.
    query_plan(&s, "mall", pairs[0].0, pairs[0].1, Planner::Astar, t)
        .await
        .unwrap()
        .unwrap();
    let tasks: Vec<_> = pairs
        .iter()
        .map(|&(a, b)| {
            let s = s.clone();
            tokio::spawn(async move { query_plan(&s, "mall", a, b, Planner::Astar, t).await })
        })
        .collect();
    let (mut plans, mut busy) = (0, 0);
    for (i, task) in tasks.into_iter().enumerate() {
        match task.await.unwrap().unwrap() {
            Got::Ok(p) => {
                assert!(p.poses.len() >= 2, "query {i}: {p:?}");
                plans += 1;
            }
            Got::Err(e) if e.code == ErrorCode::Busy => {
                assert!(
                    e.message
                        .starts_with("astar-search is busy: 4 queries in flight"),
                    "{e}"
                );
                busy += 1;
            }
            other => panic!("query {i}: {other:?}\n{}", stack.logs()),
        }
    }
    println!("burst of 200 on mall, --max-concurrent 4: {plans} plans, {busy} busy");
    assert_eq!(plans + busy, 200);
    assert!(plans >= 4, "{plans} plans");
    assert!(busy > 0, "no query was refused BUSY");
    // Alive and answering.
    let (a, b) = pairs[1];
    let plan = query_plan(&s, "mall", a, b, Planner::Astar, t)
        .await
        .unwrap()
        .unwrap();
    let local = in_process_plan(&pm, a, b, None).unwrap();
    assert_eq!(plan.expansions, local.expansions as u64);
    assert!(
        stack
            .astar
            .as_ref()
            .unwrap()
            .log()
            .contains("one refused BUSY")
    );
}
