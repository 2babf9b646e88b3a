//! The mock robot (a separate process speaking the robot adapter's protocol) publishes a goal,
//! gets its plan from astar-search over Zenoh, follows it and reaches the goal.

use std::time::Duration;

use vitastar_e2e::*;
use vitastar_proto::{PlanState, PlanStatus, RobotPlan, RobotPose, keys};

/// The mock robot's arguments: robot `go1` with the Go1 profile on office01, from `start`
/// (heading 0) to `goal`, then `extra`.
fn go1_args(
    stack: &Stack,
    start: vitastar_proto::PoseSpec,
    goal: vitastar_proto::PoseSpec,
    extra: &[&str],
) -> Vec<String> {
    let mut args = client_args(&stack.router.endpoint());
    args.extend(
        [
            "--robot-id",
            "go1",
            "--map",
            "office01",
            "--profile",
            "go1",
            "--start",
            &format!("{},{},0", start.x, start.y),
            "--goal",
            &format!("{},{},{}", goal.x, goal.y, goal.yaw.unwrap()),
        ]
        .map(String::from),
    );
    args.extend(extra.iter().map(|a| a.to_string()));
    args
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mock_robot_reaches_its_goal() {
    let (stack, s) = Stack::with_client(StackOptions::default()).await;
    let (_, pm) = load_mrpb("office01").unwrap();
    let (start, goal) = world_pairs(&pm, 1, 8)[0];

    // Everything the robot says, from before it starts.
    let statuses = Inbox::<PlanStatus>::subscribe(&s, &keys::robot_status("go1").unwrap()).await;
    let plans = Inbox::<RobotPlan>::subscribe(&s, &keys::robot_plan("go1").unwrap()).await;
    let poses = Inbox::<RobotPose>::subscribe(&s, &keys::robot_pose("go1").unwrap()).await;

    let args = go1_args(
        &stack,
        start,
        goal,
        &["--time-scale", "20", "--exit-when-done"],
    );
    let mut robot = Proc::bin("mock-robot", "mock-robot", &args, stack.dir.path()).unwrap();
    let exited = wait_until(Duration::from_secs(90), || robot.try_exit().is_some());
    assert!(
        exited,
        "mock robot did not finish in 90 s\n{}\n{}",
        robot.log(),
        stack.logs()
    );
    assert_eq!(
        robot.try_exit(),
        Some(Some(0)),
        "mock robot failed\n{}",
        robot.log()
    );
    tokio::time::sleep(Duration::from_millis(300)).await;

    // The status sequence of the goal.
    let statuses = statuses.all();
    let states: Vec<PlanState> = statuses.iter().map(|s| s.state).collect();
    let mut dedup = states.clone();
    dedup.dedup();
    assert_eq!(
        dedup,
        [
            PlanState::Accepted,
            PlanState::Planning,
            PlanState::Executing,
            PlanState::Succeeded
        ],
        "{statuses:?}"
    );
    let last = statuses.last().unwrap();
    assert_eq!(last.robot_id, "go1");
    assert!(
        last.waypoints > 10 && last.waypoint == last.waypoints,
        "{last:?}"
    );

    // The plan it followed is the in-process plan from its start to its goal.
    let plans = plans.all();
    let plan = plans
        .iter()
        .find_map(|p| p.plan.clone())
        .expect("a plan was published");
    assert_eq!(plans[0].goal_id, last.goal_id);
    let local = in_process_plan(
        &pm,
        vitastar_proto::PoseSpec::new(start.x, start.y, Some(0.0)),
        goal,
        None,
    )
    .unwrap();
    let local_poses: Vec<vitastar_proto::PoseMsg> = local.poses.iter().map(|&p| p.into()).collect();
    assert_eq!(plan.poses, local_poses);

    // It walked there: poses moved from the start to exactly the goal pose.
    let poses = poses.all();
    let first = poses.first().unwrap().pose;
    let end = poses.last().unwrap().pose;
    assert!(
        (first.x - start.x).abs() < 1e-9 && (first.y - start.y).abs() < 1e-9,
        "{first:?}"
    );
    assert_eq!((end.x, end.y, end.yaw), (goal.x, goal.y, goal.yaw.unwrap()));
    let distinct = poses.windows(2).filter(|w| w[0].pose != w[1].pose).count();
    assert!(
        distinct > 5,
        "the robot jumped instead of walking ({distinct} moves)"
    );
    // At 0.5 m/s x 20 the walk takes length / 10 s of wall time, so a path of L m gives about
    // 20 Hz x L / 10 poses in motion; at least a few.
    assert!(
        poses
            .iter()
            .all(|p| p.frame_id == "map" && p.robot_id == "go1")
    );
}

/// `vitastar robot cancel` stops the mock robot mid-plan (it reports the goal cancelled and
/// stands still), and reports failure when no goal is running; the mock walks at the profile's
/// speed (deploy/robots/go1.yaml: 0.5 m/s).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mock_robot_stops_on_cancel_at_the_profile_speed() {
    let (stack, s) = Stack::with_client(StackOptions::default()).await;
    let (_, pm) = load_mrpb("office01").unwrap();
    let (start, goal) = world_pairs(&pm, 1, 8)[0];
    let statuses = Inbox::<PlanStatus>::subscribe(&s, &keys::robot_status("go1").unwrap()).await;
    let poses = Inbox::<RobotPose>::subscribe(&s, &keys::robot_pose("go1").unwrap()).await;
    let args = go1_args(&stack, start, goal, &[]);
    let robot = Proc::bin("mock-robot", "mock-robot", &args, stack.dir.path()).unwrap();
    assert!(
        wait_until(Duration::from_secs(30), || statuses
            .all()
            .iter()
            .any(|s| s.state == PlanState::Executing)),
        "{}\n{}",
        robot.log(),
        stack.logs()
    );
    // Walking: 1 s of poses covers 0.5 m (the Go1 profile's max_vel_x), within 10 %.
    let t0 = std::time::Instant::now();
    let p0 = poses.all().last().unwrap().pose;
    tokio::time::sleep(Duration::from_secs(1)).await;
    let dt = t0.elapsed().as_secs_f64();
    let p1 = poses.all().last().unwrap().pose;
    let speed = (p1.x - p0.x).hypot(p1.y - p0.y) / dt;
    assert!((speed - 0.5).abs() < 0.05, "walking at {speed:.3} m/s");

    let cancel = |extra: &[&str]| {
        let mut cmd = std::process::Command::new(bin_path("vitastar"));
        cmd.args(["robot", "cancel", "go1", "-e", &stack.router.endpoint()])
            .args(extra);
        cmd.output().unwrap()
    };
    let out = cancel(&["--reason", "e2e"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let goal_id = statuses.all()[0].goal_id;
    assert_eq!(
        text.trim(),
        format!("robot go1 stopped goal {goal_id}: stopped: stop requested on zenoh: e2e")
    );
    let last = statuses.all().last().unwrap().clone();
    assert_eq!(last.state, PlanState::Cancelled, "{last:?}");
    // Standing still.
    let p2 = poses.all().last().unwrap().pose;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let p3 = poses.all().last().unwrap().pose;
    assert!((p3.x - p2.x).hypot(p3.y - p2.y) < 1e-9, "{p2:?} -> {p3:?}");
    // Nothing to stop now: exit code 1 and a message saying so.
    let out = cancel(&["--timeout", "1"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("robot go1 reported no goal cancelled within 1 s"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    drop(robot);
}
