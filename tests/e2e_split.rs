//! The split deploy over a real link: three hosts as network namespaces (router, GPU box,
//! robot; each with its own `/dev/shm`), each running its `vitastar up --profile` with the
//! secure deploy's credentials, the robot link shaped to 50 Mbit/s with 10 ms round trip
//! (see `tests/netns.rs` for what is emulated and how). The robot link drops for 5 s while a
//! plan is on its way and while the robot follows a plan, and for 60 s:
//!
//! - the robot never follows a plan made from where it was before the outage (the mock robot
//!   refuses a plan that starts away from it, waits, re-sends its goal and follows the fresh
//!   plan);
//! - queries made on the robot during the outage end with an error within their deadline;
//! - the GPU box keeps planning and map-ingest (on the GPU box) keeps every map and revision;
//! - after the outage the robot is back by itself (its liveliness token) and plans again.
//!
//! Root only (network namespaces); CI runs as root. Run them with `--test-threads=2`: each test
//! has its own namespaces.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use vitastar_e2e::netns::{self, Host, ROUTER_ROBOT_ADDR, Split};
use vitastar_e2e::*;
use vitastar_proto::{
    MapList, Plan, PlanState, PlanStatus, Planner, PoseSpec, RobotGoal, RobotPlan, keys,
};
use vitastar_svc::zenoh::Session;

const ROBOT: &str = "mock";
const MAP: &str = "office01";
/// The router's port on every host; robot-side sessions reach it through the relay on the
/// robot's loopback, at the same port.
const PORT: u16 = 7447;

/// The three hosts and their `vitastar up`s, and an operator session from the test process.
struct SplitStack {
    split: Split,
    router: Proc,
    gpu: Proc,
    robot: Proc,
    operator: Session,
    state: PathBuf,
    dir: TempDir,
}

impl SplitStack {
    /// Starts the router, gpu-box and onboard profiles; the mock robot stands at `start`.
    async fn start(tag: &str, start: PoseSpec) -> SplitStack {
        build_workspace().unwrap();
        let dir = TempDir::new(tag);
        let split = Split::create(&netns::WIFI, dir.path()).unwrap();
        split
            .relay(
                format!("127.0.0.1:{PORT}").parse().unwrap(),
                format!("{ROUTER_ROBOT_ADDR}:{PORT}").parse().unwrap(),
                &netns::WIFI,
            )
            .unwrap();
        let state = dir.path().join("state");
        let up = bin_path("vitastar");
        let (router, gpu) = split.up_router_and_gpu(&state, PORT).unwrap();
        let mut a = netns::up_args("onboard", &state);
        a.extend([
            "-e".into(),
            format!("tcp/127.0.0.1:{PORT}"),
            "--robot-id".into(),
            ROBOT.into(),
            "--robot-map".into(),
            MAP.into(),
            format!("--robot-start={},{},0", start.x, start.y),
        ]);
        let robot = split.spawn(Host::Robot, "up-robot", &up, &a, &[]).unwrap();
        assert!(
            wait_until(Duration::from_secs(90), || robot
                .log()
                .contains("vitastar up: ready")),
            "robot not ready:\n{}\n{}",
            robot.log(),
            router.log()
        );
        let operator = Self::session(&state, "operator", &split).await;
        SplitStack {
            split,
            router,
            gpu,
            robot,
            operator,
            state,
            dir,
        }
    }

    /// A session of `identity` from the test process, over its own link to the router.
    async fn session(state: &Path, identity: &str, split: &Split) -> Session {
        let z = vitastar_svc::ZenohArgs {
            config: Some(state.join(format!("credentials/{identity}.json5"))),
            connect: vec![format!("tcp/{}:{PORT}", split.router_host_addr())],
            no_multicast_scouting: true,
            ..Default::default()
        };
        zenoh::open(z.to_config().unwrap()).await.unwrap()
    }

    fn logs(&self) -> String {
        let mut s = String::new();
        for p in [&self.router, &self.gpu, &self.robot] {
            s.push_str(&format!("=== {} ===\n{}\n", p.name, p.log()));
        }
        for entry in std::fs::read_dir(self.dir.path()).unwrap().flatten() {
            let name = entry.file_name().to_string_lossy().to_string();
            if name.ends_with(".log") && !name.starts_with("up-") && !name.starts_with("host-") {
                s.push_str(&format!(
                    "=== {name} ===\n{}\n",
                    std::fs::read_to_string(entry.path()).unwrap_or_default()
                ));
            }
        }
        s
    }

    /// The operator sends the robot a goal (A*, no start: the planner takes the robot's pose).
    async fn goal(&self, goal_id: u64, target: PoseSpec) {
        let g = RobotGoal::new(ROBOT, goal_id, MAP, target, Planner::Astar);
        vitastar_svc::reply::publish(&self.operator, &keys::robot_goal(ROBOT).unwrap(), &g).await;
    }

    /// Whether the robot's liveliness token is seen at the router.
    async fn robot_alive(&self) -> bool {
        let Ok(r) = self
            .operator
            .liveliness()
            .get(keys::alive_any(keys::service::MOCK_ROBOT).unwrap())
            .timeout(Duration::from_millis(500))
            .await
        else {
            return false;
        };
        r.recv_async().await.is_ok_and(|x| x.result().is_ok())
    }

    /// `vitastar query plan` on the robot (its `user` identity), timed; returns its exit code,
    /// output and wall time.
    fn robot_query(&self, timeout_s: f64) -> (Option<i32>, String, Duration) {
        let args: Vec<String> = [
            "query",
            "plan",
            "-c",
            self.state.join("credentials/user.json5").to_str().unwrap(),
            "-e",
            &format!("tcp/127.0.0.1:{PORT}"),
            "--map",
            MAP,
            "--start",
            "0,0",
            "--goal",
            "1,1",
            "--json",
            "--timeout",
            &timeout_s.to_string(),
        ]
        .map(String::from)
        .to_vec();
        let t = Instant::now();
        let out = Command::new("nsenter")
            .args(
                self.split
                    .enter_args(Host::Robot, &bin_path("vitastar"), &args),
            )
            .output()
            .unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        (out.status.code(), text, t.elapsed())
    }

    /// The maps map-ingest serves (ids, revisions and content hashes), asked on the GPU box's
    /// side.
    async fn maps(&self) -> Vec<(String, u64, String)> {
        let l: MapList = get_one(&self.operator, keys::MAPS, None, Duration::from_secs(10))
            .await
            .unwrap()
            .unwrap();
        let mut v: Vec<_> = l
            .maps
            .iter()
            .map(|m| (m.id.clone(), m.revision, m.hash.clone()))
            .collect();
        v.sort();
        v
    }
}

/// A start and three goals on office01, each reachable from the one before: a short first
/// leg (3-6 m), a long second one (9-12 m: 18 s at the mock Spot's 0.5 m/s, for an outage while
/// it walks) and a short third one, from the benchmark protocol's pairs.
fn route() -> Vec<PoseSpec> {
    let (_, pm) = load_mrpb(MAP).unwrap();
    let pairs = world_pairs(&pm, 400, 24);
    let length = |a: PoseSpec, b: PoseSpec| -> f64 {
        in_process_plan(&pm, a, PoseSpec::new(b.x, b.y, Some(0.0)), None)
            .map(|p| p.length_m)
            .unwrap_or(0.0)
    };
    let legs = [3.0..6.0, 9.0..12.0, 3.0..6.0];
    let mut route = vec![pairs[0].0];
    for g in pairs.iter().flat_map(|(s, g)| [s, g]) {
        let leg = &legs[route.len() - 1];
        if leg.contains(&length(*route.last().unwrap(), *g)) {
            route.push(PoseSpec::new(g.x, g.y, Some(0.0)));
            if route.len() == 4 {
                return route;
            }
        }
    }
    panic!("no route of legs {legs:?} on {MAP}");
}

/// The states the robot reported for a goal, in order, repeats dropped.
fn states(inbox: &Inbox<PlanStatus>, goal_id: u64) -> Vec<PlanState> {
    let mut v: Vec<PlanState> = inbox
        .all()
        .iter()
        .filter(|s| s.goal_id == goal_id)
        .map(|s| s.state)
        .collect();
    v.dedup();
    v
}

async fn wait_state(
    inbox: &Inbox<PlanStatus>,
    goal_id: u64,
    state: PlanState,
    t: Duration,
) -> bool {
    wait_until_async(t, || async {
        states(inbox, goal_id).contains(&state).then_some(())
    })
    .await
    .is_some()
}

fn start_of(p: &Plan) -> (f64, f64) {
    (p.poses[0].x, p.poses[0].y)
}

/// 5 s outages: while the plan of a goal is on its way to the robot, and while the robot
/// follows a plan and a new goal arrives.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn five_second_outages_mid_plan_and_mid_execution() {
    let route = route();
    let st = SplitStack::start("split5", route[0]).await;
    let statuses =
        Inbox::<PlanStatus>::subscribe(&st.operator, &keys::robot_status(ROBOT).unwrap()).await;
    let plans =
        Inbox::<RobotPlan>::subscribe(&st.operator, &keys::robot_plan(ROBOT).unwrap()).await;
    let maps_before = st.maps().await;

    // Mid-plan: the link drops, a goal for the robot is planned on the GPU box, and goal and
    // plan wait in the link.
    st.split.link_down().unwrap();
    let down = Instant::now();
    st.goal(1, route[1]).await;
    assert!(
        wait_until_async(Duration::from_secs(5), || async {
            plans.all().iter().any(|p| p.goal_id == 1).then_some(())
        })
        .await
        .is_some(),
        "no plan for goal 1 on the GPU box side\n{}",
        st.logs()
    );
    // A query on the robot during the outage: an error within its deadline, not a hang.
    let (code, out, took) = st.robot_query(3.0);
    assert_eq!(code, Some(1), "{out}");
    assert!(took < Duration::from_secs(8), "took {took:?}: {out}");
    // The GPU box plans on while the robot is cut off.
    let (_, pm) = load_mrpb(MAP).unwrap();
    let (a, b) = world_pairs(&pm, 1, 3)[0];
    let p = query_plan(
        &st.operator,
        MAP,
        a,
        b,
        Planner::Astar,
        Duration::from_secs(10),
    )
    .await
    .unwrap();
    assert!(matches!(p, Got::Ok(_)), "{p:?}");
    tokio::time::sleep(Duration::from_secs(5).saturating_sub(down.elapsed())).await;
    st.split.link_up().unwrap();
    assert!(
        wait_state(&statuses, 1, PlanState::Succeeded, Duration::from_secs(60)).await,
        "goal 1 not reached after the outage: {:?}\n{}",
        states(&statuses, 1),
        st.logs()
    );
    assert_eq!(
        states(&statuses, 1),
        [
            PlanState::Accepted,
            PlanState::Planning,
            PlanState::Executing,
            PlanState::Succeeded
        ]
    );

    // Mid-execution: the robot follows goal 2's plan; the link drops; a new goal 3 is planned
    // from where the robot was seen last, while it walks on.
    st.goal(2, route[2]).await;
    assert!(
        wait_state(&statuses, 2, PlanState::Executing, Duration::from_secs(20)).await,
        "{:?}\n{}",
        states(&statuses, 2),
        st.logs()
    );
    tokio::time::sleep(Duration::from_secs(2)).await;
    st.split.link_down().unwrap();
    let down = Instant::now();
    st.goal(3, route[3]).await;
    assert!(
        wait_until_async(Duration::from_secs(5), || async {
            plans.all().iter().any(|p| p.goal_id == 3).then_some(())
        })
        .await
        .is_some(),
        "no plan for goal 3\n{}",
        st.logs()
    );
    let stale = plans
        .all()
        .iter()
        .find(|p| p.goal_id == 3)
        .unwrap()
        .plan
        .clone()
        .unwrap();
    tokio::time::sleep(Duration::from_secs(5).saturating_sub(down.elapsed())).await;
    st.split.link_up().unwrap();
    assert!(
        wait_state(&statuses, 3, PlanState::Succeeded, Duration::from_secs(60)).await,
        "goal 3 not reached: {:?}\n{}",
        states(&statuses, 3),
        st.logs()
    );
    // Goal 2 was preempted, and the stale plan of goal 3 (from the pose before the outage,
    // metres behind the robot) was refused: the robot followed a later plan from where it was.
    assert_eq!(
        states(&statuses, 2),
        [
            PlanState::Accepted,
            PlanState::Planning,
            PlanState::Executing,
            PlanState::Cancelled
        ]
    );
    // The plan the robot followed for goal 3 is not the stale one: its first `executing`
    // status names the plan it took ("following N poses, L m"); the stale plan starts more
    // than the robot's start tolerance (1 m) from where the robot was when goal 3 reached it,
    // so the robot refused it if it arrived (logged "plan refused") and waited for a fresh one.
    let describe = |p: &Plan| format!("following {} poses, {:.2} m", p.poses.len(), p.length_m);
    let followed = statuses
        .all()
        .into_iter()
        .find(|s| s.goal_id == 3 && s.state == PlanState::Executing)
        .unwrap()
        .message;
    let plans3: Vec<Plan> = plans
        .all()
        .into_iter()
        .filter(|p| p.goal_id == 3)
        .filter_map(|p| p.plan)
        .collect();
    assert!(plans3.len() >= 2, "{} plans for goal 3", plans3.len());
    let fresh = plans3.last().unwrap();
    assert_eq!(followed, describe(fresh), "{}", st.logs());
    assert_ne!(followed, describe(&stale), "{}", st.logs());
    let (sx, sy) = start_of(&stale);
    let (fx, fy) = start_of(fresh);
    assert!(
        (fx - sx).hypot(fy - sy) > 1.0,
        "the fresh plan starts where the stale one did: the robot had not moved"
    );
    eprintln!(
        "stale plan {}: {}",
        if st.robot.log().contains("plan refused: the plan starts") {
            "reached the robot and was refused"
        } else {
            "did not reach the robot (dropped in the link)"
        },
        describe(&stale)
    );
    // map-ingest lost nothing.
    assert_eq!(st.maps().await, maps_before);
}

/// A 60 s outage: the router drops the robot's sessions (Zenoh's lease), the robot's queries
/// fail within their deadline, the GPU box keeps planning and storing maps, and the robot
/// comes back by itself and plans again.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sixty_second_outage_and_reconnection() {
    let route = route();
    let st = SplitStack::start("split60", route[0]).await;
    let statuses =
        Inbox::<PlanStatus>::subscribe(&st.operator, &keys::robot_status(ROBOT).unwrap()).await;
    assert!(st.robot_alive().await, "{}", st.logs());
    let maps_before = st.maps().await;

    st.split.link_down().unwrap();
    let down = Instant::now();
    // The router gives up on the robot after the lease.
    assert!(
        wait_until_async(Duration::from_secs(25), || async {
            (!st.robot_alive().await).then_some(())
        })
        .await
        .is_some(),
        "the robot still looks alive after 25 s of outage"
    );
    let (code, out, took) = st.robot_query(3.0);
    assert_eq!(code, Some(1), "{out}");
    assert!(took < Duration::from_secs(8), "took {took:?}: {out}");
    // The GPU box side works on: a plan, and a map upload that map-ingest keeps.
    let (_, pm) = load_mrpb(MAP).unwrap();
    let (a, b) = world_pairs(&pm, 1, 5)[0];
    let p = query_plan(
        &st.operator,
        MAP,
        a,
        b,
        Planner::Astar,
        Duration::from_secs(10),
    )
    .await
    .unwrap();
    assert!(matches!(p, Got::Ok(_)), "{p:?}");
    let add = Command::new(bin_path("vitastar"))
        .args(["maps", "add", "-c"])
        .arg(st.state.join("credentials/operator.json5"))
        .args(["-e", &format!("tcp/{}:{PORT}", st.split.router_host_addr())])
        .args(["--id", "lab"])
        .arg(maps_dir().join("room02/map.yaml"))
        .output()
        .unwrap();
    assert!(
        add.status.success(),
        "{}",
        String::from_utf8_lossy(&add.stderr)
    );
    let maps_during = st.maps().await;
    assert!(maps_during.iter().any(|m| m.0 == "lab"), "{maps_during:?}");
    tokio::time::sleep(Duration::from_secs(60).saturating_sub(down.elapsed())).await;
    st.split.link_up().unwrap();
    let up = Instant::now();
    assert!(
        wait_until_async(Duration::from_secs(40), || async {
            st.robot_alive().await.then_some(())
        })
        .await
        .is_some(),
        "the robot did not come back within 40 s\n{}",
        st.logs()
    );
    eprintln!(
        "robot back {:.1} s after the link",
        up.elapsed().as_secs_f64()
    );
    st.goal(10, route[1]).await;
    assert!(
        wait_state(&statuses, 10, PlanState::Succeeded, Duration::from_secs(60)).await,
        "no plan after reconnecting: {:?}\n{}",
        states(&statuses, 10),
        st.logs()
    );
    let maps_after = st.maps().await;
    assert_eq!(maps_after, maps_during);
    for m in &maps_before {
        assert!(maps_after.contains(m), "{m:?} lost");
    }
}
