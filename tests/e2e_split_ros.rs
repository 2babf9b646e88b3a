//! The real ROS robot adapter on the split deploy's real link: three hosts as network
//! namespaces (router, GPU box, robot; `tests/netns.rs`), the robot link shaped to 50 Mbit/s
//! with 10 ms round trip. The router and the GPU box run their `vitastar up --profile`s with
//! the secure deploy's credentials (map-ingest and astar-search on the GPU box); the robot
//! namespace runs a ROS 1 robot: Debian's `rosmaster`, the rospy move_base stand-in
//! (`tests/ros/mock_move_base.py`), the mock PhaseSpace, a latched `/map`, `rostopic echo
//! /cmd_vel`, and `robot-adapter` with the `go1` identity. The link drops:
//!
//! - for 5 s while the robot follows a plan: within `execution.link_timeout_s` the adapter
//!   cancels the move_base goal (the mock prints `CANCEL`) and publishes a zero twist (read by
//!   `rostopic echo`); nothing goes to move_base during the outage; when the link is back the
//!   goal is planned again from where the robot stopped (a new move_base goal of a new attempt)
//!   and reached;
//! - for 5 s while the robot waits for its own plan: the coded error `SERVICE_UNAVAILABLE`
//!   within the plan timeout, no move_base goal during the outage, a plan after it; a
//!   `GetPlan` call on the adapter's long-lived Zenoh session during the outage gets a coded
//!   error within its deadline and a plan after the link is back;
//! - for 60 s while the robot follows a plan: stopped as above, the goal fails once the link is
//!   not back within `execution.link_resume_within_s`; `GetPlan` calls made at the start of
//!   the outage and later get coded errors within the deadline; after the link is back the
//!   session is back by itself, `GetPlan` answers and a new goal is reached.
//!
//! Root only (network namespaces) and the ROS 1 tools (`scripts/install-ros.sh`). Run with
//! `--test-threads=1`.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use vitastar_e2e::netns::{self, Host, ROUTER_ROBOT_ADDR, Split};
use vitastar_e2e::*;
use vitastar_proto::{MapMsg, PlanState, PlanStatus, keys};
use vitastar_svc::zenoh::Session;

/// The secure deploy's `go1` identity: robot id and map id of the ACL.
const ROBOT: &str = "go1";
const MAP_ID: &str = "go1-map";
/// The router's port; robot-side sessions reach it through the relay on the robot's loopback.
const PORT: u16 = 7447;
/// The ROS master on the robot's loopback.
const ROS_PORT: u16 = 11311;
/// The test profile's planner link timeout and resume limit, seconds (the shipped defaults).
const LINK_TIMEOUT_S: f64 = 2.0;
const LINK_RESUME_S: f64 = 20.0;
/// The test profile's plan timeout (the deadline of a plan and of `GetPlan`), seconds.
const PLAN_TIMEOUT_S: f64 = 10.0;

/// The map the mocks publish (as in `tests/ros_adapter.rs`): 6 m x 4 m at 0.1 m, a wall at
/// x = 3.0..3.1 m from y = 0 to 3 m.
const MAP_ARGS: [&str; 10] = [
    "--width",
    "60",
    "--height",
    "40",
    "--resolution",
    "0.1",
    "--wall-col",
    "30",
    "--wall-rows",
    "30",
];
/// Two goals on either side of the wall, an ~8 m detour apart (8 s at the test speed).
const FAR: [(f64, f64); 2] = [(5.0, 1.0), (1.0, 1.0)];

fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

fn ros_script(name: &str) -> String {
    workspace_root()
        .join("tests/ros")
        .join(name)
        .display()
        .to_string()
}

/// The Go1 profile of deploy/robots with test values: plain A*, a 0.1 m footprint, no goal
/// tolerance, 1 m waypoints, 1 m/s; robot id, map id and the link parameters as shipped.
fn write_profile(dir: &Path) -> PathBuf {
    let mut t = std::fs::read_to_string(workspace_root().join("deploy/robots/go1.yaml")).unwrap();
    for (from, to) in [
        ("  planner: vit", "  planner: astar"),
        ("footprint_radius_m: 0.36", "footprint_radius_m: 0.1"),
        ("  inflation_margin_m: 0.10", "  inflation_margin_m: 0.0"),
        // The binary map the mocks' /map gives (as tests/ros_adapter.rs does).
        ("  cost_model: costmap", "  cost_model: binary"),
        ("  goal_tolerance_m: 0.2", "  goal_tolerance_m: 0.0"),
        ("  waypoint_spacing_m: 0.75", "  waypoint_spacing_m: 1.0"),
        ("  max_vel_x: 0.5", "  max_vel_x: 1.0"),
    ] {
        assert!(t.contains(from), "the Go1 profile has no `{from}`");
        t = t.replacen(from, to, 1);
    }
    for needle in [
        format!("robot_id: {ROBOT}"),
        format!("  map_id: {MAP_ID}"),
        "  rigid_id: 2".into(),
        format!("  plan_timeout_s: {PLAN_TIMEOUT_S:?}"),
        format!("  link_timeout_s: {LINK_TIMEOUT_S:?}"),
        format!("  link_resume_within_s: {LINK_RESUME_S:?}"),
    ] {
        assert!(t.contains(&needle), "the Go1 profile has no `{needle}`");
    }
    let p = dir.join("go1-split.yaml");
    std::fs::write(&p, t).unwrap();
    p
}

/// `GOAL <id> <x> <y> <yaw> <frame>` lines of the mock move_base: the ids.
fn goal_ids(mb: &Proc) -> Vec<String> {
    mb.log()
        .lines()
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w.len() == 6 && w[0] == "GOAL").then(|| w[1].to_string())
        })
        .collect()
}

/// The hosts, the ROS robot on the robot host and an operator session from the test process.
/// Fields drop in order: processes first, the namespaces, the folder last.
struct RosSplit {
    adapter: Proc,
    move_base: Proc,
    twist: Proc,
    goals: Proc,
    _phasespace: Proc,
    _map_pub: Proc,
    _master: Proc,
    router: Proc,
    gpu: Proc,
    statuses: Inbox<PlanStatus>,
    operator: Session,
    split: Split,
    trigger: PathBuf,
    known: Vec<u64>,
    dir: TempDir,
}

impl RosSplit {
    async fn start(tag: &str) -> RosSplit {
        build_workspace().unwrap();
        let dir = TempDir::new(tag);
        let d = dir.path().to_path_buf();
        let split = Split::create(&netns::WIFI, &d).unwrap();
        split
            .relay(
                format!("127.0.0.1:{PORT}").parse().unwrap(),
                format!("{ROUTER_ROBOT_ADDR}:{PORT}").parse().unwrap(),
                &netns::WIFI,
            )
            .unwrap();
        let state = d.join("state");
        let (router, gpu) = split.up_router_and_gpu(&state, PORT).unwrap();

        // The robot: a ROS master and the robot's nodes on its own loopback.
        let ros_home = d.join("ros_home");
        std::fs::create_dir_all(&ros_home).unwrap();
        let ros_home = ros_home.display().to_string();
        let master_uri = format!("http://127.0.0.1:{ROS_PORT}");
        let env: Vec<(&str, &str)> = vec![
            ("ROS_MASTER_URI", &master_uri),
            ("ROS_IP", "127.0.0.1"),
            ("ROS_HOME", &ros_home),
            ("PYTHONUNBUFFERED", "1"),
        ];
        let py = Path::new("/usr/bin/python3");
        let ros = |name: &str, script: &str, args: &[&str]| -> Proc {
            let mut all = vec![ros_script(script)];
            all.extend(args.iter().map(|s| s.to_string()));
            split.spawn(Host::Robot, name, py, &all, &env).unwrap()
        };
        let master = split
            .spawn(
                Host::Robot,
                "rosmaster",
                Path::new("rosmaster"),
                &["--core".into(), "-p".into(), ROS_PORT.to_string()],
                &env,
            )
            .unwrap();
        let profile = write_profile(&d);
        let profile_s = profile.display().to_string();
        let move_base = ros(
            "mock_move_base",
            "mock_move_base.py",
            &["--start", "1.0,1.0", "--profile", &profile_s],
        );
        let phasespace = ros(
            "mock_phasespace",
            "mock_phasespace.py",
            &["--id", "2", "--start", "1.0,1.0"],
        );
        let map_pub = ros("publish_map", "publish_map.py", &MAP_ARGS);
        let trigger = d.join("goal-trigger");
        let trigger_s = trigger.display().to_string();
        let goals = ros(
            "goal_on_file",
            "goal_on_file.py",
            &["--trigger", &trigger_s],
        );
        for p in [&move_base, &phasespace, &map_pub, &goals] {
            assert!(
                wait_until(Duration::from_secs(60), || p
                    .log()
                    .lines()
                    .any(|l| l.starts_with("READY"))),
                "{} not ready:\n{}\n{}",
                p.name,
                p.log(),
                master.log()
            );
        }
        // rostopic exits when the master is not up yet: started once the mocks are registered.
        let twist = split
            .spawn(
                Host::Robot,
                "rostopic-echo-cmd-vel",
                Path::new("rostopic"),
                &["echo".into(), "/cmd_vel".into()],
                &env,
            )
            .unwrap();
        let creds = state.join(format!("credentials/{ROBOT}.json5"));
        let args: Vec<String> = vec![
            "-c".into(),
            creds.display().to_string(),
            "-e".into(),
            format!("tcp/127.0.0.1:{PORT}"),
            "--no-multicast-scouting".into(),
            "--profile".into(),
            profile_s.clone(),
            "--master-check-ms".into(),
            "300".into(),
        ];
        let adapter = split
            .spawn(
                Host::Robot,
                "robot-adapter",
                &bin_path("robot-adapter"),
                &args,
                &env,
            )
            .unwrap();
        let z = vitastar_svc::ZenohArgs {
            config: Some(state.join("credentials/operator.json5")),
            connect: vec![format!("tcp/{}:{PORT}", split.router_host_addr())],
            no_multicast_scouting: true,
            ..Default::default()
        };
        let operator = zenoh::open(z.to_config().unwrap()).await.unwrap();
        let statuses = Inbox::subscribe(&operator, &keys::robot_status(ROBOT).unwrap()).await;
        let st = RosSplit {
            adapter,
            move_base,
            twist,
            goals,
            _phasespace: phasespace,
            _map_pub: map_pub,
            _master: master,
            router,
            gpu,
            statuses,
            operator,
            split,
            trigger,
            known: Vec::new(),
            dir,
        };
        // The ROS /map crossed the robot link to map-ingest on the GPU box.
        let stored = wait_until_async(Duration::from_secs(60), || async {
            match get_one::<MapMsg>(
                &st.operator,
                &keys::map(MAP_ID).unwrap(),
                None,
                Duration::from_secs(2),
            )
            .await
            {
                Ok(Got::Ok(m)) => Some(m),
                _ => None,
            }
        })
        .await;
        assert!(
            stored.is_some(),
            "the map never reached map-ingest\n{}",
            st.logs()
        );
        assert!(
            wait_until(Duration::from_secs(30), || st
                .adapter
                .log()
                .contains("map stored by map-ingest")),
            "{}",
            st.logs()
        );
        st
    }

    fn logs(&self) -> String {
        let mut s = String::new();
        for p in [
            &self.router,
            &self.gpu,
            &self.adapter,
            &self.move_base,
            &self.goals,
        ] {
            let log = p.log();
            let tail: Vec<&str> = log.lines().rev().take(120).collect();
            let tail: Vec<&str> = tail.into_iter().rev().collect();
            s.push_str(&format!("=== {} ===\n{}\n", p.name, tail.join("\n")));
        }
        s
    }

    fn goal_ids_seen(&self) -> Vec<u64> {
        let mut v: Vec<u64> = Vec::new();
        for s in self.statuses.all() {
            if !v.contains(&s.goal_id) {
                v.push(s.goal_id);
            }
        }
        v
    }

    /// Publishes a goal on ROS now (the trigger script) and returns the unix time it went out.
    fn publish_goal(&self, x: f64, y: f64) -> f64 {
        let sent = self.goals.log().matches("SENT").count();
        std::fs::write(&self.trigger, format!("{x} {y}")).unwrap();
        assert!(
            wait_until(Duration::from_secs(15), || self
                .goals
                .log()
                .matches("SENT")
                .count()
                > sent),
            "goal not published:\n{}",
            self.goals.log()
        );
        let log = self.goals.log();
        let line = log.lines().rfind(|l| l.starts_with("SENT")).unwrap();
        line.split_whitespace().nth(3).unwrap().parse().unwrap()
    }

    /// Sends a goal on ROS and returns its id (a goal status not seen before, on Zenoh).
    fn send_goal(&mut self, x: f64, y: f64) -> u64 {
        self.publish_goal(x, y);
        let mut id = None;
        wait_until(Duration::from_secs(20), || {
            id = self
                .goal_ids_seen()
                .into_iter()
                .find(|g| !self.known.contains(g));
            id.is_some()
        });
        let id = id.unwrap_or_else(|| panic!("no status of a new goal\n{}", self.logs()));
        self.known.push(id);
        id
    }

    /// The far goal farther from the robot's last reported position.
    fn far_goal(&self) -> (f64, f64) {
        let log = self.move_base.log();
        let last = log
            .lines()
            .rev()
            .find_map(|l| {
                let w: Vec<&str> = l.split_whitespace().collect();
                (w.len() == 6 && w[0] == "GOAL")
                    .then(|| (w[2].parse::<f64>().unwrap(), w[3].parse::<f64>().unwrap()))
            })
            .unwrap_or((1.0, 1.0));
        let d = |q: &(f64, f64)| (q.0 - last.0).hypot(q.1 - last.1);
        *FAR.iter().max_by(|a, b| d(a).total_cmp(&d(b))).unwrap()
    }

    fn states(&self, goal: u64) -> Vec<PlanState> {
        let mut v: Vec<PlanState> = self
            .statuses
            .all()
            .iter()
            .filter(|s| s.goal_id == goal)
            .map(|s| s.state)
            .collect();
        v.dedup();
        v
    }

    fn wait_state(&self, goal: u64, state: PlanState, within: Duration) {
        assert!(
            wait_until(within, || self.states(goal).contains(&state)),
            "goal {goal} never {state:?}: {:?}\n{}",
            self.states(goal),
            self.logs()
        );
    }

    /// Waits for a line of the adapter's log containing all of `parts`, after the first
    /// `skip` lines; returns when it was seen.
    fn wait_adapter_line(&self, skip: usize, parts: &[&str], within: Duration) -> Instant {
        let found = wait_until(within, || {
            self.adapter
                .log()
                .lines()
                .skip(skip)
                .any(|l| parts.iter().all(|p| l.contains(p)))
        });
        assert!(
            found,
            "no adapter line with {parts:?} within {within:?}\n{}",
            self.logs()
        );
        Instant::now()
    }

    fn adapter_lines(&self) -> usize {
        self.adapter.log().lines().count()
    }

    /// Checks that nothing drove the robot once the loss was seen: the adapter sent no
    /// move_base goal after its line `paused_at`, and the last goal move_base got was cancelled
    /// and ended PREEMPTED. Goals move_base got after the first `before_drop` (the drop) are
    /// waypoints of the plan being followed before the loss was seen, in the first
    /// `link_timeout_s`.
    fn assert_nothing_driven(&self, g: u64, paused_at: usize, before_drop: usize) {
        let sent: Vec<String> = self
            .adapter
            .log()
            .lines()
            .skip(paused_at)
            .filter(|l| l.contains("move_base goal sent"))
            .map(String::from)
            .collect();
        assert!(
            sent.is_empty(),
            "move_base goals sent while the link was known down: {sent:?}\n{}",
            self.logs()
        );
        let ids = goal_ids(&self.move_base);
        let last = ids.last().expect("no move_base goal at all");
        let cancelled: Vec<String> = move_base_cancels(&self.move_base, ROBOT, g)
            .into_iter()
            .map(|c| c.0)
            .collect();
        assert!(
            cancelled.contains(last)
                && self
                    .move_base
                    .log()
                    .contains(&format!("RESULT {last} PREEMPTED")),
            "the last move_base goal {last} was not cancelled\n{}",
            self.logs()
        );
        let attempt0 = format!("vitastar-{ROBOT}-{g}-0-");
        assert!(
            ids[before_drop..]
                .iter()
                .all(|id| id.starts_with(&attempt0)),
            "{ids:?}"
        );
    }

    /// One `GetPlan` call on the adapter's `/vit_astar/make_plan` (a rospy client on the
    /// robot): its `PLAN`/`ERROR` line and the call's wall time (rospy's start excluded).
    fn get_plan(&self, name: &str) -> (String, Duration) {
        let ros_home = self.dir.path().join("ros_home").display().to_string();
        let master_uri = format!("http://127.0.0.1:{ROS_PORT}");
        let env: Vec<(&str, &str)> = vec![
            ("ROS_MASTER_URI", &master_uri),
            ("ROS_IP", "127.0.0.1"),
            ("ROS_HOME", &ros_home),
            ("PYTHONUNBUFFERED", "1"),
        ];
        let args = vec![
            ros_script("make_plan.py"),
            "--request".into(),
            "1.0,1.0,2.0,1.0,0.0".into(),
        ];
        let mut p = self
            .split
            .spawn(
                Host::Robot,
                name,
                Path::new("/usr/bin/python3"),
                &args,
                &env,
            )
            .unwrap();
        assert!(
            wait_until(Duration::from_secs(30), || p
                .log()
                .lines()
                .any(|l| l.starts_with("READY"))),
            "{name} not ready:\n{}",
            p.log()
        );
        let t = Instant::now();
        let done = wait_until(Duration::from_secs(60), || {
            p.log()
                .lines()
                .any(|l| l.starts_with("PLAN") || l.starts_with("ERROR"))
        });
        let took = t.elapsed();
        assert!(done, "{name}: no answer in 60 s:\n{}", p.log());
        let line = p
            .log()
            .lines()
            .find(|l| l.starts_with("PLAN") || l.starts_with("ERROR"))
            .unwrap()
            .to_string();
        p.terminate(Duration::from_secs(5));
        (line, took)
    }

    /// The link goes down; returns the unix time.
    fn link_down(&self) -> (f64, Instant) {
        self.split.link_down().unwrap();
        (unix_now(), Instant::now())
    }

    /// Checks that goal `g`'s move_base goal was cancelled and a zero twist published within
    /// the link timeout (plus the probe period and slack) of `down`; returns the delay.
    fn expect_stop(&self, g: u64, down: f64, twists_before: usize) -> f64 {
        assert!(
            wait_until(Duration::from_secs(10), || !move_base_cancels(
                &self.move_base,
                ROBOT,
                g
            )
            .is_empty()),
            "move_base got no cancel for goal {g}\n{}",
            self.logs()
        );
        let (id, at) = move_base_cancels(&self.move_base, ROBOT, g)[0].clone();
        let delay = at - down;
        assert!(
            delay > 0.0 && delay < LINK_TIMEOUT_S + 1.5,
            "{id} cancelled {delay:.2} s after the link went down\n{}",
            self.logs()
        );
        assert!(
            wait_until(Duration::from_secs(10), || twists_echoed(&self.twist)
                > twists_before),
            "no zero twist on /cmd_vel\n{}\n{}",
            self.twist.log(),
            self.logs()
        );
        let log = self.twist.log();
        let last = log.rsplit("linear:").next().unwrap();
        assert!(last.matches("0.0").count() >= 6, "not a zero twist: {last}");
        delay
    }
}

/// 5 s outages while the robot follows a plan and while it waits for its own plan; `GetPlan`
/// during an outage.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_split_five_second_outages() {
    let mut st = RosSplit::start("split-ros5").await;

    // 1. Mid-execution.
    let (x, y) = st.far_goal();
    let g1 = st.send_goal(x, y);
    st.wait_state(g1, PlanState::Executing, Duration::from_secs(30));
    tokio::time::sleep(Duration::from_millis(500)).await;
    let lines = st.adapter_lines();
    let twists_before = twists_echoed(&st.twist);
    let before_drop = goal_ids(&st.move_base).len();
    let (down, down_at) = st.link_down();
    let stop = st.expect_stop(g1, down, twists_before);
    st.wait_adapter_line(
        lines,
        &["paused, the robot is stopped", "SERVICE_UNAVAILABLE (252)"],
        Duration::from_secs(5),
    );
    let paused_at = st.adapter_lines();
    tokio::time::sleep(Duration::from_secs(5).saturating_sub(down_at.elapsed())).await;
    st.assert_nothing_driven(g1, paused_at, before_drop);
    let sent_during = goal_ids(&st.move_base).len();
    st.split.link_up().unwrap();
    let up_at = Instant::now();
    st.wait_adapter_line(
        lines,
        &["the planner is reachable again"],
        Duration::from_secs(30),
    );
    let back = up_at.elapsed();
    st.wait_state(g1, PlanState::Succeeded, Duration::from_secs(60));
    // Planned again after the outage: the second attempt's move_base goals.
    let attempt1 = format!("vitastar-{ROBOT}-{g1}-1-");
    assert!(
        goal_ids(&st.move_base)[sent_during..]
            .iter()
            .all(|id| id.starts_with(&attempt1)),
        "{:?}",
        goal_ids(&st.move_base)
    );
    assert!(
        st.statuses
            .all()
            .iter()
            .any(|s| s.goal_id == g1 && s.message.contains("the planner is back")),
        "{:?}",
        st.statuses.all()
    );
    eprintln!(
        "mid-execution: cancel and zero twist {stop:.2} s after the link went down; link seen back {:.2} s after it came up",
        back.as_secs_f64()
    );

    // 2. Waiting for its own plan: the link drops, the goal comes before the loss is seen.
    let lines = st.adapter_lines();
    let before = goal_ids(&st.move_base).len();
    let (_, down_at) = st.link_down();
    let (x, y) = st.far_goal();
    let goal_at = st.publish_goal(x, y);
    let asked = st.wait_adapter_line(lines, &["planning from"], Duration::from_secs(5));
    let coded = st.wait_adapter_line(
        lines,
        &["SERVICE_UNAVAILABLE (252)", "paused"],
        Duration::from_secs_f64(PLAN_TIMEOUT_S),
    );
    let waited = coded.saturating_duration_since(asked);
    // GetPlan on the adapter's long-lived session while the link is down.
    let (during, took) = st.get_plan("make-plan-during");
    assert!(
        during.starts_with("ERROR") && during.contains("SERVICE_UNAVAILABLE (252)"),
        "{during}"
    );
    assert!(took < Duration::from_secs_f64(PLAN_TIMEOUT_S), "{took:?}");
    assert_eq!(
        goal_ids(&st.move_base).len(),
        before,
        "a move_base goal was sent while the link was down\n{}",
        st.logs()
    );
    tokio::time::sleep(Duration::from_secs(5).saturating_sub(down_at.elapsed())).await;
    st.split.link_up().unwrap();
    let up = unix_now();
    // Its statuses of the outage come over the link once it is back.
    let mut g2 = None;
    wait_until(Duration::from_secs(30), || {
        g2 = st
            .goal_ids_seen()
            .into_iter()
            .find(|g| !st.known.contains(g));
        g2.is_some()
    });
    let g2 =
        g2.unwrap_or_else(|| panic!("no status of the goal sent in the outage\n{}", st.logs()));
    st.known.push(g2);
    st.wait_state(g2, PlanState::Succeeded, Duration::from_secs(60));
    assert!(
        st.statuses
            .all()
            .iter()
            .any(|s| s.goal_id == g2 && s.message.contains("SERVICE_UNAVAILABLE (252)")),
        "{:?}",
        st.statuses.all()
    );
    let (after, _) = st.get_plan("make-plan-after");
    assert!(after.starts_with("PLAN"), "{after}");
    eprintln!(
        "waiting for its plan: goal at {goal_at:.3}, coded error {:.2} s after it asked (deadline {PLAN_TIMEOUT_S} s); GetPlan during the outage: `{during}` in {:.3} s; link up at {up:.3}",
        waited.as_secs_f64(),
        took.as_secs_f64()
    );
    let _ = st.operator.close().await;
}

/// A 60 s outage while the robot follows a plan: stopped, the goal fails after
/// `link_resume_within_s`, `GetPlan` errors within its deadline; after the link is back the
/// adapter's session is back by itself, `GetPlan` answers and a new goal is reached.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_split_sixty_second_outage() {
    let mut st = RosSplit::start("split-ros60").await;
    let (x, y) = st.far_goal();
    let g1 = st.send_goal(x, y);
    st.wait_state(g1, PlanState::Executing, Duration::from_secs(30));
    tokio::time::sleep(Duration::from_millis(500)).await;
    let lines = st.adapter_lines();
    let twists_before = twists_echoed(&st.twist);
    let before_drop = goal_ids(&st.move_base).len();
    let (down, down_at) = st.link_down();
    // GetPlan at once: the get on the session opened before the outage ends in a coded error
    // within the deadline (TIMEOUT when it went out before the loss was seen).
    let (first, took_first) = st.get_plan("make-plan-early");
    assert!(
        first.starts_with("ERROR")
            && (first.contains("TIMEOUT (207)") || first.contains("SERVICE_UNAVAILABLE (252)")),
        "{first}"
    );
    assert!(
        took_first < Duration::from_secs_f64(PLAN_TIMEOUT_S + 1.0),
        "{took_first:?}"
    );
    let stop = st.expect_stop(g1, down, twists_before);
    st.wait_adapter_line(
        lines,
        &["paused, the robot is stopped", "SERVICE_UNAVAILABLE (252)"],
        Duration::from_secs(5),
    );
    let paused_at = st.adapter_lines();
    // The goal fails once the link is not back in time (reported in the adapter's log; its
    // Zenoh status cannot cross the link).
    st.wait_adapter_line(
        lines,
        &[
            "goal failed: the planner link did not come back within 20.0 s",
            "SERVICE_UNAVAILABLE (252)",
        ],
        Duration::from_secs_f64(LINK_RESUME_S + LINK_TIMEOUT_S + 10.0),
    );
    let failed_after = down_at.elapsed();
    // Past Zenoh's lease the session is closed; GetPlan still answers at once.
    let (late, took_late) = st.get_plan("make-plan-late");
    assert!(
        late.starts_with("ERROR") && late.contains("SERVICE_UNAVAILABLE (252)"),
        "{late}"
    );
    assert!(took_late < Duration::from_secs(2), "{took_late:?}");
    tokio::time::sleep(Duration::from_secs(60).saturating_sub(down_at.elapsed())).await;
    st.assert_nothing_driven(g1, paused_at, before_drop);
    let sent_during = goal_ids(&st.move_base).len();
    st.split.link_up().unwrap();
    let up_at = Instant::now();
    st.wait_adapter_line(
        lines,
        &["the planner is reachable again"],
        Duration::from_secs(60),
    );
    let back = up_at.elapsed();
    // Nothing resumed by itself.
    tokio::time::sleep(Duration::from_secs(2)).await;
    assert_eq!(goal_ids(&st.move_base).len(), sent_during);
    let (after, _) = st.get_plan("make-plan-after");
    assert!(after.starts_with("PLAN"), "{after}");
    let (x, y) = st.far_goal();
    let g2 = st.send_goal(x, y);
    st.wait_state(g2, PlanState::Succeeded, Duration::from_secs(60));
    eprintln!(
        "60 s outage: cancel and zero twist {stop:.2} s after the loss; goal failed {:.1} s after it; \
         GetPlan at the start `{first}` in {:.2} s, later `{late}` in {:.3} s; planner seen back {:.1} s after the link",
        failed_after.as_secs_f64(),
        took_first.as_secs_f64(),
        took_late.as_secs_f64(),
        back.as_secs_f64()
    );
    let _ = st.operator.close().await;
}
