//! The ROS 1 robot adapter against real ROS software: Debian's rosmaster, rospy (an actionlib
//! move_base mock, a PhaseSpace mock, a latched /map publisher) and rostopic as a client; and on
//! the Zenoh side the real router, map-ingest and astar-search binaries.
//!
//! Needs the ROS 1 tools installed by `scripts/install-ros.sh` (the test command runs it first);
//! without them the tests fail with a message saying so.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::time::Duration;

use vitastar_e2e::*;
use vitastar_proto::{MapMsg, PlanState, PlanStatus, RobotPose, decode, keys};

const ROBOT: &str = "go1";
const MAP_ID: &str = "lab";
const RIGID_ID: u32 = 2;

// ---------------------------------------------------------------------------------------------
// ROS helpers

fn require_ros() {
    for tool in ["rosmaster", "rostopic", "rosmsg"] {
        let found = std::env::var_os("PATH")
            .map(|p| std::env::split_paths(&p).any(|d| d.join(tool).is_file()))
            .unwrap_or(false);
        assert!(
            found,
            "`{tool}` not found: run scripts/install-ros.sh (ROS 1 from Debian) first"
        );
    }
}

fn ros_script(name: &str) -> String {
    workspace_root()
        .join("tests/ros")
        .join(name)
        .display()
        .to_string()
}

/// A ROS master on a free loopback port, with the environment its clients need.
struct Ros {
    master: Option<Proc>,
    port: u16,
    home: PathBuf,
}

impl Ros {
    fn start(dir: &Path) -> Ros {
        require_ros();
        let port = free_port();
        let home = dir.join("ros_home");
        std::fs::create_dir_all(&home).unwrap();
        let mut r = Ros {
            master: None,
            port,
            home,
        };
        r.start_master();
        r
    }

    fn start_master(&mut self) {
        let dir = self.home.parent().unwrap().to_path_buf();
        let envs = self.env();
        let envs: Vec<(&str, &str)> = envs.iter().map(|(k, v)| (*k, v.as_str())).collect();
        let p = Proc::spawn(
            "rosmaster",
            Path::new("rosmaster"),
            &["--core".into(), "-p".into(), self.port.to_string()],
            &envs,
            &dir,
        )
        .unwrap();
        let port = self.port;
        assert!(
            wait_until(Duration::from_secs(15), || std::net::TcpStream::connect((
                "127.0.0.1",
                port
            ))
            .is_ok()),
            "rosmaster did not open port {port}:\n{}",
            p.log()
        );
        self.master = Some(p);
    }

    fn env(&self) -> Vec<(&'static str, String)> {
        vec![
            ("ROS_MASTER_URI", format!("http://127.0.0.1:{}", self.port)),
            ("ROS_IP", "127.0.0.1".into()),
            ("ROS_HOME", self.home.display().to_string()),
            ("PYTHONUNBUFFERED", "1".into()),
        ]
    }

    /// Starts a ROS program (a rospy script or a ROS tool) with this master's environment.
    fn spawn(&self, name: &str, program: &str, args: &[&str], dir: &Path) -> Proc {
        let envs = self.env();
        let envs: Vec<(&str, &str)> = envs.iter().map(|(k, v)| (*k, v.as_str())).collect();
        let (prog, mut all): (&str, Vec<String>) = if program.ends_with(".py") {
            ("/usr/bin/python3", vec![program.to_string()])
        } else {
            (program, vec![])
        };
        all.extend(args.iter().map(|s| s.to_string()));
        Proc::spawn(name, Path::new(prog), &all, &envs, dir).unwrap()
    }

    /// Runs a ROS tool to completion (bounded by `timeout`) and returns its output.
    fn run(
        &self,
        name: &str,
        program: &str,
        args: &[&str],
        dir: &Path,
        timeout: Duration,
    ) -> String {
        let mut p = self.spawn(name, program, args, dir);
        let done = wait_until(timeout, || p.try_exit().is_some());
        let log = p.log();
        assert!(done, "{name} did not finish within {timeout:?}:\n{log}");
        log
    }
}

/// Waits for a line of a process's output.
/// Waits until a mock prints its `READY` line (it is registered with the master).
fn wait_ready(p: &Proc) {
    assert!(
        wait_line(p, Duration::from_secs(30), |l| l.starts_with("READY")),
        "{} not ready:\n{}",
        p.name,
        p.log()
    );
}

fn wait_line(p: &Proc, timeout: Duration, pred: impl Fn(&str) -> bool) -> bool {
    wait_until(timeout, || p.log().lines().any(&pred))
}

/// Waits up to `secs` seconds for a line of `p`'s output containing `text`; fails with its log.
fn expect_line(p: &Proc, secs: u64, text: &str) {
    assert!(
        wait_line(p, Duration::from_secs(secs), |l| l.contains(text)),
        "{} printed no `{text}`:\n{}",
        p.name,
        p.log()
    );
}

fn goal_lines(mb: &Proc) -> Vec<(String, f64, f64, f64)> {
    mb.log()
        .lines()
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w.len() == 6 && w[0] == "GOAL").then(|| {
                (
                    w[1].to_string(),
                    w[2].parse().unwrap(),
                    w[3].parse().unwrap(),
                    w[4].parse().unwrap(),
                )
            })
        })
        .collect()
}

/// The move_base goals of `goal` (the first plan of it), checked to be a smooth drive: its
/// waypoints in order (some may be skipped within the lookahead), each preempted by the next
/// (move_base never stopped at one: no SUCCEEDED, no cancel), the last one SUCCEEDED and the
/// last of the plan. Returns their ids.
fn driven_without_stops(mb: &Proc, goal: u64, done: &PlanStatus) -> Vec<String> {
    let prefix = format!("vitastar-{ROBOT}-{goal}-0-");
    let ids: Vec<String> = goal_lines(mb)
        .into_iter()
        .map(|g| g.0)
        .filter(|id| id.starts_with(&prefix))
        .collect();
    let index: Vec<u32> = ids
        .iter()
        .map(|id| id[prefix.len()..].parse().unwrap())
        .collect();
    assert!(
        index.first() == Some(&0)
            && index.windows(2).all(|w| w[0] < w[1])
            && index.last().map(|i| i + 1) == Some(done.waypoints),
        "waypoints out of order or missing ({} in the plan): {ids:?}",
        done.waypoints
    );
    let of_goal = |what| -> Vec<String> {
        results(mb, what)
            .into_iter()
            .filter(|id| id.starts_with(&prefix))
            .collect()
    };
    assert_eq!(of_goal("SUCCEEDED"), ids[ids.len() - 1..], "{}", mb.log());
    assert_eq!(of_goal("PREEMPTED"), ids[..ids.len() - 1], "{}", mb.log());
    assert!(
        !mb.log().lines().any(|l| l.starts_with("CANCEL")),
        "a waypoint was cancelled on the way:\n{}",
        mb.log()
    );
    ids
}

fn results(mb: &Proc, what: &str) -> Vec<String> {
    mb.log()
        .lines()
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w.len() == 3 && w[0] == "RESULT" && w[2] == what).then(|| w[1].to_string())
        })
        .collect()
}

/// The adapter's goal topic (RViz's "2D Nav Goal" with deploy/rviz/vit_astar.rviz).
const GOAL_TOPIC: &str = "/vit_astar/goal";

/// A goal as RViz's "2D Nav Goal" publishes it, on the adapter's goal topic.
fn rviz_goal(ros: &Ros, dir: &Path, frame: &str, x: f64, y: f64) {
    pose_stamped_pub(ros, dir, GOAL_TOPIC, frame, x, y);
}

/// One geometry_msgs/PoseStamped on `topic`, published by `rostopic pub` (a rospy publisher).
fn pose_stamped_pub(ros: &Ros, dir: &Path, topic: &str, frame: &str, x: f64, y: f64) {
    let msg = format!(
        "{{header: {{frame_id: {frame}}}, pose: {{position: {{x: {x:?}, y: {y:?}}}, orientation: {{w: 1.0}}}}}}"
    );
    // `rostopic pub -1` latches the message for 3 s, which is enough for the subscribers to connect.
    ros.run(
        "rostopic-pub",
        "rostopic",
        &["pub", "-1", topic, "geometry_msgs/PoseStamped", &msg],
        dir,
        Duration::from_secs(20),
    );
}

// ---------------------------------------------------------------------------------------------
// The robot side: profile, adapter, Zenoh status watcher

/// Forward speed of the test profiles, m/s (the mock move_base drives at the profile's speed;
/// twice the shipped 0.5 m/s keeps the scenarios short).
const TEST_SPEED: f64 = 1.0;

/// The Go1 profile of deploy/robots with test values: plain A*, map `lab`, a 0.1 m footprint,
/// no goal tolerance (so a goal in a wall stays in the wall) and [`TEST_SPEED`].
fn write_profile(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(workspace_root().join("deploy/robots/go1.yaml")).unwrap();
    let t = text
        .replace("  map_id: go1-map", &format!("  map_id: {MAP_ID}"))
        .replace("  planner: vit", "  planner: astar")
        .replace("footprint_radius_m: 0.36", "footprint_radius_m: 0.1")
        .replace("  inflation_margin_m: 0.10", "  inflation_margin_m: 0.0")
        .replace("  cost_model: costmap", "  cost_model: binary")
        .replace("  goal_tolerance_m: 0.2", "  goal_tolerance_m: 0.0")
        .replace("  waypoint_spacing_m: 0.75", "  waypoint_spacing_m: 1.0")
        .replace("  max_vel_x: 0.5", &format!("  max_vel_x: {TEST_SPEED:?}"));
    assert!(
        t.contains(&format!("  rigid_id: {RIGID_ID}")),
        "the Go1 profile's rigid id changed"
    );
    for needle in [
        "map_id: lab",
        "planner: astar",
        "footprint_radius_m: 0.1",
        "goal_tolerance_m: 0.0",
        "max_vel_x: 1.0",
    ] {
        assert!(t.contains(needle), "profile edit `{needle}` did not apply");
    }
    let p = dir.join("go1-test.yaml");
    std::fs::write(&p, t).unwrap();
    p
}

/// The Spot profile of deploy/robots (frames `map`, `vision`, `body`) with the same test values
/// as [`write_profile`], and the test's robot id and rigid body, so that the same mocks drive it.
fn write_spot_profile(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(workspace_root().join("deploy/robots/spot.yaml")).unwrap();
    let edits = [
        ("robot_id: spot", format!("robot_id: {ROBOT}")),
        ("  rigid_id: 1", format!("  rigid_id: {RIGID_ID}")),
        ("  map_id: spot-map", format!("  map_id: {MAP_ID}")),
        ("  planner: vit", "  planner: astar".into()),
        ("footprint_radius_m: 0.60", "footprint_radius_m: 0.1".into()),
        (
            "  inflation_margin_m: 0.10",
            "  inflation_margin_m: 0.0".into(),
        ),
        ("  goal_tolerance_m: 0.3", "  goal_tolerance_m: 0.0".into()),
        ("  cost_model: costmap", "  cost_model: binary".into()),
        ("  max_vel_x: 0.5", format!("  max_vel_x: {TEST_SPEED:?}")),
    ];
    let mut t = text;
    for (from, to) in edits {
        assert!(t.contains(from), "the Spot profile has no `{from}`");
        t = t.replacen(from, &to, 1);
    }
    assert!(t.contains("  waypoint_spacing_m: 1.0"));
    let p = dir.join("spot-test.yaml");
    std::fs::write(&p, t).unwrap();
    p
}

fn start_adapter(ros: &Ros, router: &Router, dir: &Path) -> Proc {
    let profile = write_profile(dir);
    start_adapter_with(ros, router, dir, &profile, &[])
}

/// The adapter with the profile file `profile` and `extra` arguments.
fn start_adapter_with(
    ros: &Ros,
    router: &Router,
    dir: &Path,
    profile: &Path,
    extra: &[&str],
) -> Proc {
    build_workspace().unwrap();
    let mut args = client_args(&router.endpoint());
    args.extend([
        "--profile".into(),
        profile.display().to_string(),
        "--master-check-ms".into(),
        "300".into(),
    ]);
    args.extend(extra.iter().map(|s| s.to_string()));
    let envs = ros.env();
    let mut envs: Vec<(&str, &str)> = envs.iter().map(|(k, v)| (*k, v.as_str())).collect();
    envs.push(("RUST_LOG", "info,robot_adapter=debug"));
    let p = Proc::spawn(
        "robot-adapter",
        &bin_path("robot-adapter"),
        &args,
        &envs,
        dir,
    )
    .unwrap();
    expect_line(&p, 30, "connected to the ROS master");
    p
}

/// Every PlanStatus the adapter publishes.
struct Statuses(Inbox<PlanStatus>);

impl Statuses {
    async fn watch(session: &vitastar_svc::zenoh::Session) -> Statuses {
        Statuses(Inbox::subscribe(session, &keys::robot_status(ROBOT).unwrap()).await)
    }

    fn all(&self) -> Vec<PlanStatus> {
        self.0.all()
    }

    fn goal_ids(&self) -> Vec<u64> {
        let mut seen = HashSet::new();
        self.all()
            .into_iter()
            .map(|s| s.goal_id)
            .filter(|g| seen.insert(*g))
            .collect()
    }

    /// Waits for a new goal (one not in `known`) and returns its id.
    fn new_goal(&self, known: &[u64], timeout: Duration) -> u64 {
        let mut id = None;
        wait_until(timeout, || {
            id = self.goal_ids().into_iter().find(|g| !known.contains(g));
            id.is_some()
        });
        id.unwrap_or_else(|| panic!("no new goal status within {timeout:?}: {:?}", self.all()))
    }

    /// Waits for a terminal state of `goal_id`.
    fn terminal(&self, goal_id: u64, timeout: Duration) -> PlanStatus {
        let mut found = None;
        wait_until(timeout, || {
            found = self
                .all()
                .into_iter()
                .find(|s| s.goal_id == goal_id && s.state.is_terminal());
            found.is_some()
        });
        found.unwrap_or_else(|| {
            panic!(
                "goal {goal_id} did not finish within {timeout:?}: {:?}",
                self.all()
            )
        })
    }

    fn of(&self, goal_id: u64) -> Vec<PlanStatus> {
        self.all()
            .into_iter()
            .filter(|s| s.goal_id == goal_id)
            .collect()
    }
}

/// Map-ingest's copy of a map, once it has a revision >= `min_revision`.
async fn fetched_map(session: &vitastar_svc::zenoh::Session, min_revision: u64) -> Option<MapMsg> {
    wait_until_async(Duration::from_secs(20), || async {
        match get_one::<MapMsg>(
            session,
            &keys::map(MAP_ID).unwrap(),
            None,
            Duration::from_secs(2),
        )
        .await
        {
            Ok(Got::Ok(m)) if m.revision >= min_revision => Some(m),
            _ => None,
        }
    })
    .await
}

/// Router, map-ingest (no maps: the ROS /map arrives over Zenoh) and astar-search.
struct Planner {
    router: Router,
    /// Restarted by a test (behind a lock: the rig is shared by reference).
    map_ingest: std::sync::Mutex<Proc>,
    _astar: Proc,
}

impl Planner {
    async fn start(dir: &Path) -> Planner {
        build_workspace().unwrap();
        let router = Router::start(dir, None).unwrap();
        let args = client_args(&router.endpoint());
        let map_ingest = Proc::bin("map-ingest", "map-ingest", &args, dir).unwrap();
        let astar = Proc::bin("astar-search", "astar-search", &args, dir).unwrap();
        let s = client(&router.endpoint(), &[]).await.unwrap();
        wait_alive(&s, keys::service::MAP_INGEST, Duration::from_secs(30))
            .await
            .unwrap();
        wait_alive(&s, keys::service::ASTAR_SEARCH, Duration::from_secs(30))
            .await
            .unwrap();
        let _ = s.close().await;
        Planner {
            router,
            map_ingest: std::sync::Mutex::new(map_ingest),
            _astar: astar,
        }
    }
}

/// What every test here runs: the Zenoh planner, a ROS master, and a client session of the
/// router that watches the robot's statuses. Fields drop in order, the folder last.
struct Rig {
    session: vitastar_svc::zenoh::Session,
    statuses: Statuses,
    ros: Ros,
    planner: Planner,
    dir: TempDir,
}

impl Rig {
    async fn start(tag: &str) -> Rig {
        let dir = TempDir::new(tag);
        let planner = Planner::start(dir.path()).await;
        let ros = Ros::start(dir.path());
        let session = client(&planner.router.endpoint(), &[]).await.unwrap();
        let statuses = Statuses::watch(&session).await;
        Rig {
            session,
            statuses,
            ros,
            planner,
            dir,
        }
    }

    /// The mock move_base action server: the robot at (1, 1), driving at the speed of the Go1
    /// test profile ([`write_profile`]).
    fn move_base(&self, extra: &[&str]) -> Proc {
        self.move_base_for(&write_profile(self.dir.path()), extra)
    }

    /// The mock move_base driving at the speed of `profile`, `extra` arguments after those.
    fn move_base_for(&self, profile: &Path, extra: &[&str]) -> Proc {
        let profile = profile.display().to_string();
        let args = [&["--start", "1.0,1.0", "--profile", &profile], extra].concat();
        self.ros_script("mock_move_base", "mock_move_base.py", &args)
    }

    /// The mock PhaseSpace: the robot's rigid body at (1, 1), `extra` arguments after those.
    fn phasespace(&self, extra: &[&str]) -> Proc {
        let id = RIGID_ID.to_string();
        let args = [&["--id", &id, "--start", "1.0,1.0"], extra].concat();
        self.ros_script("mock_phasespace", "mock_phasespace.py", &args)
    }

    /// A latched /map publisher (`publish_map.py ARGS`) named `name`.
    fn map_publisher(&self, name: &str, args: &[&str]) -> Proc {
        self.ros_script(name, "publish_map.py", args)
    }

    /// Starts `tests/ros/SCRIPT ARGS` as process `name`.
    fn ros_script(&self, name: &str, script: &str, args: &[&str]) -> Proc {
        self.ros
            .spawn(name, &ros_script(script), args, self.dir.path())
    }

    fn adapter(&self) -> Proc {
        start_adapter(&self.ros, &self.planner.router, self.dir.path())
    }

    /// Sends an RViz goal at (`x`, `y`) in `frame`; returns the id of the goal it became (one
    /// not in `known`), within 20 s.
    fn send_goal(&self, known: &[u64], frame: &str, x: f64, y: f64) -> u64 {
        rviz_goal(&self.ros, self.dir.path(), frame, x, y);
        self.statuses.new_goal(known, Duration::from_secs(20))
    }

    /// Waits up to `within` for `goal` to end, checks that it succeeded and returns its last
    /// status.
    fn succeeded(&self, goal: u64, within: Duration, adapter: &Proc) -> PlanStatus {
        let ended = wait_until(within, || {
            self.statuses.of(goal).iter().any(|s| s.state.is_terminal())
        });
        if !ended {
            let log = adapter.log();
            let tail: Vec<&str> = log.lines().rev().take(80).collect();
            let tail: Vec<&str> = tail.into_iter().rev().collect();
            panic!(
                "goal {goal} did not finish within {within:?}: {:?}\nadapter (last lines):\n{}",
                self.statuses.of(goal),
                tail.join("\n")
            );
        }
        let s = self.statuses.terminal(goal, within);
        assert_eq!(s.state, PlanState::Succeeded, "{s:?}\n{}", adapter.log());
        s
    }

    async fn close(&self) {
        let _ = self.session.close().await;
    }
}

/// The map the mocks publish: 6 m x 4 m at 0.1 m, a wall at x = 3.0..3.1 m from y = 0 to 3 m,
/// unknown cells in the top-right 3 x 3 corner.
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

fn expected_map() -> Vec<u8> {
    use vitastar_core::{GridOptions, MapInfo, OccupancyMap, Pose2};
    let (w, h) = (60usize, 40usize);
    let mut ros = vec![0i8; w * h];
    for row in 0..30 {
        ros[row * w + 30] = 100;
    }
    for row in h - 3..h {
        for col in w - 3..w {
            ros[row * w + col] = -1;
        }
    }
    let info = MapInfo::new(60, 40, 0.1, Pose2::new(0.0, 0.0, 0.0)).unwrap();
    let occ = OccupancyMap::from_ros_grid(info, &ros).unwrap();
    let opts = GridOptions {
        threshold: 65.0,
        allow_unknown: false,
        inflation_radius_m: 0.1,
    };
    let grid = vitastar_core::Grid::from_occupancy(&occ, &opts).unwrap();
    grid.free_cells()
        .iter()
        .map(|&f| if f != 0 { 0 } else { 100 })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Parsing `rostopic echo` of a nav_msgs/Path

fn yaw_of(q: &serde_yaml::Value) -> f64 {
    let f = |k: &str| q[k].as_f64().unwrap();
    (2.0 * (f("w") * f("z") + f("x") * f("y")))
        .atan2(1.0 - 2.0 * (f("y") * f("y") + f("z") * f("z")))
}

fn path_from_echo(out: &str) -> (String, Vec<(f64, f64, f64)>) {
    let doc = out.split("\n---").next().unwrap();
    let start = doc
        .find("header:")
        .unwrap_or_else(|| panic!("no Path in rostopic output:\n{out}"));
    let v: serde_yaml::Value = serde_yaml::from_str(&doc[start..]).unwrap();
    let frame = v["header"]["frame_id"].as_str().unwrap().to_string();
    let poses = v["poses"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|p| {
            assert_eq!(p["header"]["frame_id"].as_str(), Some("map"));
            let pos = &p["pose"]["position"];
            (
                pos["x"].as_f64().unwrap(),
                pos["y"].as_f64().unwrap(),
                yaw_of(&p["pose"]["orientation"]),
            )
        })
        .collect();
    (frame, poses)
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

// ---------------------------------------------------------------------------------------------

/// The vendored message definitions have the md5 sums of the real ROS ones (`rosmsg md5`).
#[test]
fn ros_vendored_messages_have_the_md5_sums_of_debian_ros() {
    require_ros();
    let dir = TempDir::new("ros-md5");
    for (ty, md5) in robot_adapter::msg::md5_table() {
        let out = std::process::Command::new("rosmsg")
            .args(["md5", ty])
            .env("ROS_HOME", dir.path())
            .output()
            .unwrap();
        let got = String::from_utf8_lossy(&out.stdout).trim().to_string();
        assert_eq!(
            got, md5,
            "{ty}: rosmsg md5 says {got}, the vendored definition gives {md5}"
        );
    }
}

/// The whole chain: RViz-style goal → adapter → Zenoh planner (map-ingest + astar-search) →
/// waypoints to a rospy move_base action server in order → SUCCEEDED, with the pose from the
/// mock PhaseSpace; the latched /map reaches map-ingest thresholded and inflated, unknown cells
/// as obstacles; the Path (seen by rostopic) has forward headings; during a PhaseSpace dropout
/// no goal is sent, and the goal goes on once the pose is back.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_rviz_goal_through_zenoh_planner_to_move_base_succeeds() {
    let rig = Rig::start("ros-chain").await;
    let d = rig.dir.path();
    let mb = rig.move_base(&[]);
    let dropout = d.join("dropout");
    let dropout_s = dropout.display().to_string();
    let ps = rig.phasespace(&["--dropout-file", &dropout_s]);
    let mut map_args: Vec<&str> = MAP_ARGS.to_vec();
    map_args.extend(["--unknown", "3"]);
    let map_pub = rig.map_publisher("publish_map", &map_args);
    for p in [&mb, &ps, &map_pub] {
        wait_ready(p);
    }
    let (ros, session, statuses) = (&rig.ros, &rig.session, &rig.statuses);
    let adapter = rig.adapter();
    // A real ROS client records the action goals the adapter sends, in order.
    let echo = ros.spawn(
        "rostopic-echo-goals",
        "rostopic",
        &["echo", "/move_base/goal/goal_id/id"],
        d,
    );

    // The latched /map reached map-ingest: thresholded, unknown cells occupied, inflated.
    let m = fetched_map(session, 1)
        .await
        .unwrap_or_else(|| panic!("map never reached map-ingest:\n{}", adapter.log()));
    assert_eq!(
        (m.info.width, m.info.height, m.info.resolution),
        (60, 40, 0.1)
    );
    assert_eq!(
        m.data,
        expected_map(),
        "map-ingest's map differs from the thresholded, inflated /map"
    );
    assert_eq!(
        m.data[2 * 60 - 1],
        100,
        "an unknown cell is not an obstacle"
    );

    // Wait for the pose to be fresh in the adapter before the goal.
    let pose_sub = session
        .declare_subscriber(keys::robot_pose(ROBOT).unwrap())
        .await
        .unwrap();
    let pose = tokio::time::timeout(Duration::from_secs(20), pose_sub.recv_async())
        .await
        .expect("no pose on zenoh")
        .unwrap();
    let pose: vitastar_proto::RobotPose = decode(&pose.payload().to_bytes()).unwrap();
    // Unread samples would fill the subscriber's bounded queue (20 poses a second) and stall
    // the session's other subscriptions.
    drop(pose_sub);
    assert!(
        (pose.pose.x - 1.0).abs() < 1e-6 && (pose.pose.y - 1.0).abs() < 1e-6,
        "{pose:?}"
    );

    // rostopic must be subscribed to the action goals before the first one goes out (a Python
    // process starts slowly): wait until the master lists it, then give TCPROS a moment.
    let mut attempt = 0;
    let subscribed = wait_until(Duration::from_secs(30), || {
        attempt += 1;
        ros.run(
            &format!("rostopic-info-goal-{attempt}"),
            "rostopic",
            &["info", "/move_base/goal"],
            d,
            Duration::from_secs(15),
        )
        .lines()
        .skip_while(|l| !l.starts_with("Subscribers"))
        .any(|l| l.contains("/rostopic_"))
    });
    assert!(
        subscribed,
        "rostopic echo never subscribed to /move_base/goal:\n{}",
        echo.log()
    );
    tokio::time::sleep(Duration::from_millis(500)).await;

    // An RViz "2D Nav Goal" on the far side of the wall.
    let g1 = rig.send_goal(&[], "map", 5.0, 1.0);
    let done = rig.succeeded(g1, Duration::from_secs(60), &adapter);
    let states: Vec<PlanState> = statuses.of(g1).iter().map(|s| s.state).collect();
    assert_eq!(
        &states[..3],
        &[
            PlanState::Accepted,
            PlanState::Planning,
            PlanState::Executing
        ],
        "{states:?}"
    );

    // move_base got the waypoints in order, each preempted by the next, only the last one
    // SUCCEEDED, at the goal.
    let goals = goal_lines(&mb);
    assert!(
        goals.len() >= 5,
        "only {} waypoints for a ~8 m detour: {goals:?}",
        goals.len()
    );
    let ids = driven_without_stops(&mb, g1, &done);
    let last = goals.last().unwrap();
    // The last waypoint is the requested goal itself (not its cell centre), with its yaw.
    assert!(
        (last.1 - 5.0).abs() < 1e-6 && (last.2 - 1.0).abs() < 1e-6 && last.3.abs() < 1e-6,
        "{last:?}"
    );
    // rostopic saw the same goal ids in the same order.
    assert!(wait_until(Duration::from_secs(5), || echo
        .log()
        .lines()
        .filter(|l| l.contains("vitastar-"))
        .count()
        >= ids.len()));
    let echoed: Vec<String> = echo
        .log()
        .lines()
        .filter(|l| l.contains("vitastar-"))
        .map(|l| l.trim().trim_matches('"').to_string())
        .collect();
    assert_eq!(echoed, ids);

    // The latched Path, read by rostopic: map frame, forward headings, the goal's heading last.
    let out = ros.run(
        "rostopic-echo-path",
        "rostopic",
        &["echo", "-n", "1", "/vit_astar/global_plan"],
        d,
        Duration::from_secs(20),
    );
    let (frame, path) = path_from_echo(&out);
    assert_eq!(frame, "map");
    assert!(path.len() > 40, "{path:?}");
    assert_faces_along(&path, 1e-6);
    assert!(path.last().unwrap().2.abs() < 1e-6);
    // The detour crosses the wall's column (x = 3.0..3.1 m) only in the gap above it (y > 3 m).
    let crossing: Vec<_> = path.iter().filter(|p| (3.0..3.1).contains(&p.0)).collect();
    assert!(
        !crossing.is_empty() && crossing.iter().all(|p| p.1 > 3.0),
        "{crossing:?}"
    );
    // Each waypoint is a path vertex with that vertex's heading; consecutive ones >= 1 m apart.
    for g in &goals {
        let v = path
            .iter()
            .find(|p| (p.0 - g.1).abs() < 1e-6 && (p.1 - g.2).abs() < 1e-6)
            .unwrap_or_else(|| panic!("{g:?} not on the path"));
        assert!(
            angle_diff(v.2, g.3) < 1e-6,
            "{g:?} heading differs from its path vertex {v:?}"
        );
    }

    // PhaseSpace dropout: the body is reported with cond = -1, the pose turns stale, a new goal
    // waits and nothing reaches move_base; when the body is seen again within the profile's
    // resume_within_s (5 s) the goal goes on.
    std::fs::write(&dropout, b"").unwrap();
    tokio::time::sleep(Duration::from_millis(1200)).await;
    let sent_before = goal_lines(&mb).len();
    let g2 = rig.send_goal(&[g1], "map", 1.0, 1.0);
    tokio::time::sleep(Duration::from_millis(300)).await;
    assert_eq!(
        goal_lines(&mb).len(),
        sent_before,
        "a goal was sent from a stale pose"
    );
    let waiting = statuses.of(g2);
    assert!(
        waiting.iter().any(|s| s.state == PlanState::Accepted
            && s.message
                .contains("waiting for localisation: localisation is stale")),
        "{waiting:?}"
    );
    assert!(
        !waiting.iter().any(|s| s.state == PlanState::Planning),
        "{waiting:?}"
    );
    std::fs::remove_file(&dropout).unwrap();
    rig.succeeded(g2, Duration::from_secs(60), &adapter);
    assert!(goal_lines(&mb).len() > sent_before);
    assert!(
        adapter
            .log()
            .contains("pose sample rejected: rigid body 2 dropped out (condition -1)")
    );
    rig.close().await;
}

/// Bad input: a goal in another frame, a goal off the map, a goal in a wall, an OccupancyGrid
/// whose data length does not match its size, garbage on the goal key — each a clear error,
/// the adapter keeps running and the next good goal succeeds.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_bad_goals_and_bad_maps_are_clear_errors_and_nothing_crashes() {
    let rig = Rig::start("ros-bad").await;
    let mb = rig.move_base(&[]);
    let ps = rig.phasespace(&[]);
    let map_pub = rig.map_publisher("publish_map", &MAP_ARGS);
    for p in [&mb, &ps, &map_pub] {
        wait_ready(p);
    }
    let session = &rig.session;
    let mut adapter = rig.adapter();
    let first = fetched_map(session, 1)
        .await
        .expect("map never reached map-ingest")
        .revision;
    expect_line(&adapter, 10, "map stored by map-ingest");

    let mut known = vec![];
    let mut expect_failure = |frame: &str, x: f64, y: f64, want: &str| {
        let g = rig.send_goal(&known, frame, x, y);
        known.push(g);
        let s = rig.statuses.terminal(g, Duration::from_secs(20));
        assert_eq!(s.state, PlanState::Failed, "{s:?}");
        assert!(
            s.message.contains(want),
            "goal ({x}, {y}) in `{frame}`: `{}` does not say `{want}`",
            s.message
        );
    };
    expect_failure(
        "odom",
        2.0,
        1.0,
        "TF_ERROR (202): goal frame `odom` is not the map frame `map`",
    );
    expect_failure(
        "map",
        20.0,
        1.0,
        "GOAL_OUTSIDE_MAP (204): goal (20.000, 1.000) m is outside the map `lab`",
    );
    expect_failure("map", 3.05, 1.0, "planner: GOAL_OCCUPIED (206)");
    assert!(
        goal_lines(&mb).is_empty(),
        "a bad goal reached move_base: {:?}",
        goal_lines(&mb)
    );

    // A second /map publisher sends a grid claiming 60 x 40 cells with 100 cells of data.
    let mut bad_args = MAP_ARGS.to_vec();
    bad_args.extend(["--bad-length", "100", "--node", "bad_map_server"]);
    let bad = rig.map_publisher("publish_bad_map", &bad_args);
    wait_ready(&bad);
    expect_line(
        &adapter,
        20,
        "OccupancyGrid refused, not forwarded: invalid OccupancyGrid: occupancy data has 100 cells but the map is 2400 cells",
    );
    // Garbage and a wrong protocol version on the goal key.
    let goal_key = keys::robot_goal(ROBOT).unwrap();
    session.put(&goal_key, vec![1u8, 2, 3]).await.unwrap();
    session
        .put(
            &goal_key,
            vec![0x81, 0xa7, b'v', b'e', b'r', b's', b'i', b'o', b'n', 0x09],
        )
        .await
        .unwrap();
    expect_line(&adapter, 10, "unsupported protocol version 9");
    assert!(adapter.log().contains("undecodable robot message on zenoh"));

    // Still alive, still the first map, and a good goal still works.
    assert_eq!(
        adapter.try_exit(),
        None,
        "the adapter exited:\n{}",
        adapter.log()
    );
    let m = fetched_map(session, 1).await.unwrap();
    assert_eq!(m.revision, first, "the malformed grid replaced the map");
    // map-ingest restarts and has lost the map (no state directory): when its liveliness
    // token reappears, the adapter uploads the map again.
    rig.planner.map_ingest.lock().unwrap().restart().unwrap();
    let again = fetched_map(session, first + 1)
        .await
        .expect("the adapter did not upload its map again after map-ingest came back");
    assert_eq!(again.data, m.data);
    assert_eq!(again.info, m.info);
    expect_line(&adapter, 20, "map-ingest is back: uploading the map again");
    let g = rig.send_goal(&known, "map", 2.0, 1.0);
    let s = rig.succeeded(g, Duration::from_secs(30), &adapter);
    assert_eq!(goal_lines(&mb).len(), s.waypoints as usize);
    rig.close().await;
}

/// The master goes away and comes back: the adapter reports it, keeps running, registers again
/// with the new master, and a new move_base and PhaseSpace (as after a robot restart) work with
/// it: the goal of a fresh rostopic client reaches the planner and the robot.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_master_restart_is_survived_and_registrations_are_renewed() {
    let mut rig = Rig::start("ros-restart").await;
    let d = rig.dir.path();
    let map_pub = rig.map_publisher("publish_map", &MAP_ARGS);
    wait_ready(&map_pub);
    let mut adapter = rig.adapter();
    assert!(
        fetched_map(&rig.session, 1).await.is_some(),
        "{}",
        adapter.log()
    );

    // The master dies (and with it, for the test, every other node).
    drop(map_pub);
    rig.ros.master.take().unwrap().kill9();
    expect_line(&adapter, 10, "ROS master unreachable");
    tokio::time::sleep(Duration::from_secs(1)).await;
    assert_eq!(
        adapter.try_exit(),
        None,
        "the adapter exited when the master went away:\n{}",
        adapter.log()
    );

    // A new master on the same port; the adapter registers again.
    rig.ros.start_master();
    expect_line(&adapter, 15, "registered again with the ROS master");
    let info = rig.ros.run(
        "rostopic-info",
        "rostopic",
        &["info", "/vit_astar/global_plan"],
        d,
        Duration::from_secs(20),
    );
    assert!(
        info.contains("/vitastar_robot_adapter"),
        "the new master does not list the adapter:\n{info}"
    );
    let info = topic_info(&rig, "rostopic-info-goal", GOAL_TOPIC, d);
    assert!(info.contains("/vitastar_robot_adapter"), "{info}");

    // The robot's nodes come back too; the whole loop works again.
    let mb = rig.move_base(&[]);
    let ps = rig.phasespace(&[]);
    for p in [&mb, &ps] {
        wait_ready(p);
    }
    tokio::time::sleep(Duration::from_secs(1)).await;
    let g = rig.send_goal(&[], "map", 2.0, 2.0);
    rig.succeeded(g, Duration::from_secs(30), &adapter);
    assert!(!goal_lines(&mb).is_empty());
    rig.close().await;
}

// ---------------------------------------------------------------------------------------------
// Localisation drivers

/// The tracker → base mount offset of the localisation test: x, y, z (m), roll, pitch, yaw (rad).
const MOUNT: [f64; 6] = [0.25, -0.1, 0.4, 0.05, -0.1, 0.6];

/// The test profile with `MOUNT` as the mount offset.
fn write_mount_profile(dir: &Path) -> PathBuf {
    let base = write_profile(dir);
    let text = std::fs::read_to_string(&base).unwrap();
    let old = "  mount: { x: 0.0, y: 0.0, z: 0.0, roll: 0.0, pitch: 0.0, yaw: 0.0 }";
    assert!(text.contains(old), "the Go1 profile's mount line changed");
    let [x, y, z, roll, pitch, yaw] = MOUNT;
    let t = text.replace(
        old,
        &format!("  mount: {{ x: {x}, y: {y}, z: {z}, roll: {roll}, pitch: {pitch}, yaw: {yaw} }}"),
    );
    let p = dir.join("go1-mount.yaml");
    std::fs::write(&p, t).unwrap();
    p
}

/// Every localisation driver against a rospy publisher of the real driver's message (built from
/// the vendor's field list; PhaseSpace's example node in millimetres and y up), with a mount
/// offset in the profile: the pose the adapter publishes on Zenoh is the simulated robot
/// base's to 1 cm and 1 degree. A stamped pose older than `stale_after_s` gives no pose.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_localisation_drivers_report_the_robot_base_pose() {
    let rig = Rig::start("ros-localisation").await;
    let d = rig.dir.path();
    let profile = write_mount_profile(d);
    let poses: Inbox<RobotPose> =
        Inbox::subscribe(&rig.session, &keys::robot_pose(ROBOT).unwrap()).await;
    let mount = MOUNT.map(|v| v.to_string()).join(",");
    let id = RIGID_ID.to_string();
    let cases = [
        ("phasespace-sdk", "phasespace/Rigids", [2.3, 1.7, 0.8]),
        (
            "phasespace-msgs",
            "phasespace_msgs/Rigids",
            [0.6, 3.1, -2.4],
        ),
        ("pose-stamped", "geometry_msgs/PoseStamped", [4.2, 0.9, 3.0]),
        ("tf", "tf2_msgs/TFMessage", [1.1, 2.2, -0.3]),
    ];
    for (driver, ty, base) in cases {
        let pose = base.map(|v| v.to_string()).join(",");
        let args = [
            "--driver", driver, "--id", &id, "--body", ROBOT, "--pose", &pose, "--mount", &mount,
        ];
        let mut mock = rig.ros_script(driver, "mock_mocap.py", &args);
        wait_ready(&mock);
        // genpy's md5 (rospy) and rosrust's agree, and the type names are the driver's.
        let ready = mock
            .log()
            .lines()
            .find(|l| l.starts_with("READY"))
            .unwrap()
            .to_string();
        assert_eq!(
            ready,
            format!("READY {ty} {}", robot_adapter::msg::md5_of(ty).unwrap()),
            "{driver}"
        );
        let seen = poses.all().len();
        let mut adapter = start_adapter_with(
            &rig.ros,
            &rig.planner.router,
            d,
            &profile,
            &["--localisation", driver],
        );
        let got = wait_until(Duration::from_secs(15), || poses.all().len() > seen + 3);
        assert!(got, "{driver}: no pose on Zenoh:\n{}", adapter.log());
        let last = poses.all().last().unwrap().clone();
        assert_eq!(
            (last.robot_id.as_str(), last.frame_id.as_str()),
            (ROBOT, "map")
        );
        let p = last.pose;
        let (dx, dy) = (p.x - base[0], p.y - base[1]);
        assert!(
            dx.hypot(dy) < 0.01 && angle_diff(p.yaw, base[2]) < 1f64.to_radians(),
            "{driver}: adapter pose {p:?}, robot base {base:?}\n{}",
            adapter.log()
        );
        adapter.terminate(Duration::from_secs(10));
        mock.terminate(Duration::from_secs(10));
    }

    // Stamped 2 s in the past (stale_after_s 0.5): refused, so no pose is reported.
    let args = [
        "--driver",
        "pose-stamped",
        "--id",
        &id,
        "--body",
        ROBOT,
        "--pose",
        "1,1,0",
        "--stamp-age",
        "2.0",
    ];
    let mut mock = rig.ros_script("pose-stamped-old", "mock_mocap.py", &args);
    wait_ready(&mock);
    let seen = poses.all().len();
    let mut adapter = start_adapter_with(
        &rig.ros,
        &rig.planner.router,
        d,
        &profile,
        &["--localisation", "pose-stamped"],
    );
    expect_line(&adapter, 15, "pose sample rejected: message stamp is 2.0");
    tokio::time::sleep(Duration::from_secs(1)).await;
    assert_eq!(poses.all().len(), seen, "{}", adapter.log());
    adapter.terminate(Duration::from_secs(10));
    mock.terminate(Duration::from_secs(10));
    rig.close().await;
}

// ---------------------------------------------------------------------------------------------
// The navigation stack's side: goal topic, move_base_simple/goal, map → odom

/// The robot's own odometry in the navigation test, `odom → base`: x, y, z (m), yaw (rad).
const ODOM_BASE: &str = "0.4,-0.3,0.05,0.7";

/// The last `MAP_BASE x y yaw n` line of the nav peer after line `after` of its log.
fn map_base_after(peer: &Proc, after: usize) -> Option<(f64, f64, f64, u64)> {
    peer.log()
        .lines()
        .skip(after)
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w.len() == 5 && w[0] == "MAP_BASE").then(|| {
                (
                    w[1].parse().unwrap(),
                    w[2].parse().unwrap(),
                    w[3].parse().unwrap(),
                    w[4].parse().unwrap(),
                )
            })
        })
        .last()
}

/// `map → base` as the nav peer composes it (the adapter's `map → odom` on /tf with the robot's
/// `odom → base`), printed after line `after`, equals `want` (x, y, yaw) to 1 cm and 1 degree.
fn expect_map_base(peer: &Proc, after: usize, want: (f64, f64, f64), adapter: &Proc) {
    let mut got = None;
    wait_until(Duration::from_secs(10), || {
        got = map_base_after(peer, after);
        got.is_some()
    });
    let (x, y, yaw, n) = got.unwrap_or_else(|| {
        panic!(
            "no map -> odom reached the tf reader:\n{}\n{}",
            peer.log(),
            adapter.log()
        )
    });
    assert!(n > 0);
    assert!(
        (x - want.0).hypot(y - want.1) < 0.01 && angle_diff(yaw, want.2) < 1f64.to_radians(),
        "map -> odom · odom -> base = ({x}, {y}, {yaw}), the mocap pose is {want:?}"
    );
}

/// Every pose of a path `(x, y, yaw)` faces the next one, to `tol` radians.
fn assert_faces_along(path: &[(f64, f64, f64)], tol: f64) {
    for (i, w) in path.windows(2).enumerate() {
        let ((x0, y0, yaw), (x1, y1, _)) = (w[0], w[1]);
        assert!(
            angle_diff(yaw, (y1 - y0).atan2(x1 - x0)) < tol,
            "pose {i}: yaw {yaw} does not face the next pose: {path:?}"
        );
    }
}

/// What `rostopic info TOPIC` prints (run as `name`, 20 s at most).
fn topic_info(rig: &Rig, name: &str, topic: &str, dir: &Path) -> String {
    rig.ros.run(
        name,
        "rostopic",
        &["info", topic],
        dir,
        Duration::from_secs(20),
    )
}

/// The lines of `rostopic info` under `section` (`Publishers:` or `Subscribers:`).
fn info_section(info: &str, section: &str) -> String {
    let mut lines = info.lines().skip_while(|l| !l.starts_with(section));
    let head = lines.next().unwrap_or_default().to_string();
    let rest: Vec<&str> = lines.take_while(|l| l.starts_with(" *")).collect();
    format!("{head}\n{}", rest.join("\n"))
}

/// The navigation stack's view: a goal published on `/vit_astar/goal` by a rospy publisher
/// (rostopic) reaches the mock move_base as action goals and succeeds; a rospy subscriber of
/// move_base's own `/move_base_simple/goal`, listed by the master, receives nothing from the
/// adapter during the whole scenario (and the one message the test itself publishes there
/// does not become a goal); the adapter's `map → odom` on `/tf`, composed with the robot's
/// `odom → base`, is the mocap pose to 1 cm and 1 degree, standing and after the goal.
/// A goal topic move_base consumes is refused at start.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_goal_topic_and_map_odom_tf_for_the_navigation_stack() {
    let rig = nav_scenario("ros-nav", write_profile, ("odom", "base")).await;
    let d = rig.dir.path();
    // A goal topic move_base consumes: refused before anything starts, exit code 1.
    let profile = write_profile(d);
    let mut args = client_args(&rig.planner.router.endpoint());
    args.extend([
        "--profile".to_string(),
        profile.display().to_string(),
        "--goal-topic".into(),
        "/move_base_simple/goal".into(),
    ]);
    let envs = rig.ros.env();
    let envs: Vec<(&str, &str)> = envs.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let mut refused = Proc::spawn(
        "robot-adapter-refused",
        &bin_path("robot-adapter"),
        &args,
        &envs,
        d,
    )
    .unwrap();
    let mut code = None;
    wait_until(Duration::from_secs(20), || {
        code = refused.try_exit();
        code.is_some()
    });
    assert_eq!(code, Some(Some(1)), "{}", refused.log());
    assert!(
        refused.log().contains(
            "`topics.goal` must not be a topic move_base consumes: `/move_base_simple/goal` is \
             move_base's own goal topic"
        ),
        "{}",
        refused.log()
    );
    rig.close().await;
}

/// The scenario of [`ros_goal_topic_and_map_odom_tf_for_the_navigation_stack`] with the profile
/// `profile` writes, whose odometry frames are `frames` (odom, base); returns the rig.
async fn nav_scenario(tag: &str, profile: fn(&Path) -> PathBuf, frames: (&str, &str)) -> Rig {
    let rig = Rig::start(tag).await;
    let d = rig.dir.path();
    let profile = profile(d);
    let mb = rig.move_base_for(&profile, &[]);
    let ps = rig.phasespace(&[]);
    let map_pub = rig.map_publisher("publish_map", &MAP_ARGS);
    let peer_args = [
        "--odom",
        frames.0,
        "--base",
        frames.1,
        "--odom-base",
        ODOM_BASE,
    ];
    let peer = rig.ros_script("nav_peer", "nav_peer.py", &peer_args);
    for p in [&mb, &ps, &map_pub, &peer] {
        wait_ready(p);
    }
    let adapter = start_adapter_with(&rig.ros, &rig.planner.router, d, &profile, &[]);
    assert!(
        fetched_map(&rig.session, 1).await.is_some(),
        "{}",
        adapter.log()
    );
    expect_line(&adapter, 10, "map stored by map-ingest");

    // The master lists the watcher of move_base_simple/goal and no publisher of it; the adapter
    // subscribes to its own goal topic.
    let info = topic_info(&rig, "rostopic-info-simple", "/move_base_simple/goal", d);
    assert!(
        info_section(&info, "Subscribers:").contains("/nav_peer"),
        "{info}"
    );
    assert_eq!(
        info_section(&info, "Publishers:").trim(),
        "Publishers: None",
        "{info}"
    );
    let info = topic_info(&rig, "rostopic-info-goal", GOAL_TOPIC, d);
    assert!(
        info_section(&info, "Subscribers:").contains("/vitastar_robot_adapter"),
        "{info}"
    );
    let info = topic_info(&rig, "rostopic-info-tf", "/tf", d);
    assert!(
        info_section(&info, "Publishers:").contains("/vitastar_robot_adapter"),
        "{info}"
    );

    // Standing at the mock PhaseSpace's (1, 1), heading 0.
    expect_map_base(&peer, 0, (1.0, 1.0, 0.0), &adapter);

    // A goal on /vit_astar/goal drives the robot through move_base's action interface.
    let g = rig.send_goal(&[], "map", 2.0, 2.5);
    let done = rig.succeeded(g, Duration::from_secs(60), &adapter);
    let goals = goal_lines(&mb);
    driven_without_stops(&mb, g, &done);
    let last = goals.last().unwrap();
    assert!(
        (last.1 - 2.0).abs() < 1e-6 && (last.2 - 2.5).abs() < 1e-6,
        "{last:?}"
    );
    // The mock robot stands at the goal with the goal's heading (move_base turns to it last).
    let heading = last.3;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let after = peer.log().lines().count();
    expect_map_base(&peer, after, (2.0, 2.5, heading), &adapter);

    // Nothing reached move_base_simple/goal: the watcher, alive and counting, saw 0 messages.
    let after = peer.log().lines().count();
    expect_line_after(&peer, after, "WATCH_COUNT");
    assert!(
        peer.log().lines().skip(after).any(|l| l == "WATCH_COUNT 0")
            && !peer.log().contains("WATCHED"),
        "something was published on /move_base_simple/goal:\n{}",
        peer.log()
    );
    // The watcher does receive what is published there, and the adapter does not take it.
    let sent = goals.len();
    pose_stamped_pub(&rig.ros, d, "/move_base_simple/goal", "map", 1.0, 1.0);
    expect_line(&peer, 10, "WATCHED 1.0 1.0");
    tokio::time::sleep(Duration::from_secs(2)).await;
    assert_eq!(rig.statuses.goal_ids(), vec![g], "{:?}", rig.statuses.all());
    assert_eq!(goal_lines(&mb).len(), sent);

    rig
}

/// The same scenario with the Spot profile: its odometry is `vision → body`, so the adapter
/// publishes `map → vision`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_goal_topic_and_map_odom_tf_with_the_spot_profile() {
    let rig = nav_scenario("ros-nav-spot", write_spot_profile, ("vision", "body")).await;
    rig.close().await;
}

/// Waits up to 10 s for a line containing `text` after line `after` of `p`'s output.
fn expect_line_after(p: &Proc, after: usize, text: &str) {
    assert!(
        wait_until(Duration::from_secs(10), || p
            .log()
            .lines()
            .skip(after)
            .any(|l| l.contains(text))),
        "{} printed no `{text}`:\n{}",
        p.name,
        p.log()
    );
}

/// The shipped RViz config's "2D Nav Goal" publishes on the profiles' goal topic, and nothing in
/// it publishes on move_base's own goal topic; the roslaunch file resolves (roslaunch --args) to
/// the adapter with the profile, and its node wrapper hands the adapter its flags without
/// roslaunch's own `__name:=`/`__log:=` arguments (a refused goal topic exits 1 with the error).
#[test]
fn ros_rviz_config_and_launch_file_drive_the_adapter() {
    require_ros();
    build_workspace().unwrap();
    let root = workspace_root();
    let text = std::fs::read_to_string(root.join("deploy/rviz/vit_astar.rviz")).unwrap();
    let v: serde_yaml::Value = serde_yaml::from_str(&text).unwrap();
    let tools = v["Visualization Manager"]["Tools"].as_sequence().unwrap();
    let goals: Vec<&serde_yaml::Value> = tools
        .iter()
        .filter(|t| t["Class"].as_str() == Some("rviz/SetGoal"))
        .collect();
    assert_eq!(goals.len(), 1, "{tools:?}");
    for robot in ["spot", "go1"] {
        let p = robot_adapter::profile::Profile::builtin(robot).unwrap();
        assert_eq!(goals[0]["Topic"].as_str(), Some(p.topics.goal.as_str()));
    }
    let values = serde_yaml::to_string(&v).unwrap();
    assert!(!values.contains("move_base_simple"), "{values}");
    assert_eq!(
        v["Visualization Manager"]["Global Options"]["Fixed Frame"].as_str(),
        Some("map")
    );

    let dir = TempDir::new("ros-launch");
    let d = dir.path();
    let launch = root.join("deploy/ros/vit_astar.launch");
    let envs = [
        (
            "ROS_PACKAGE_PATH",
            root.join("deploy").display().to_string(),
        ),
        ("ROS_HOME", d.display().to_string()),
        (
            "VITASTAR_ROBOT_ADAPTER",
            bin_path("robot-adapter").display().to_string(),
        ),
    ];
    let roslaunch = |args: &[&str]| {
        let out = std::process::Command::new("roslaunch")
            .arg("--args")
            .arg("/vitastar_robot_adapter")
            .arg(&launch)
            .args(args)
            .envs(envs.iter().map(|(k, v)| (*k, v.as_str())))
            .output()
            .unwrap();
        assert!(out.status.success(), "{out:?}");
        String::from_utf8(out.stdout).unwrap().trim().to_string()
    };
    let cmd = roslaunch(&["robot:=go1", "router:=tcp/127.0.0.1:7447"]);
    assert!(
        cmd.ends_with(
            "deploy/ros/robot_adapter --robot go1 --mode client --connect tcp/127.0.0.1:7447 \
             __name:=vitastar_robot_adapter"
        ),
        "{cmd}"
    );
    let profile = write_profile(d);
    let goal_flag = "extra_args:=--goal-topic /move_base_simple/goal";
    let cmd = roslaunch(&[&format!("profile:={}", profile.display()), goal_flag]);
    assert!(
        cmd.contains(&format!("--profile {}", profile.display())),
        "{cmd}"
    );
    // Run the node's command line as roslaunch would, with its `__log:=` argument too.
    let out = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!("{cmd} __log:={}/adapter.log", d.display()))
        .envs(envs.iter().map(|(k, v)| (*k, v.as_str())))
        .output()
        .unwrap();
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(out.status.code(), Some(1), "{log}");
    assert!(
        log.contains("`topics.goal` must not be a topic move_base consumes"),
        "{log}"
    );
}

/// roslaunch of deploy/ros/vit_astar.launch; on drop it gets SIGTERM, on which roslaunch stops
/// its nodes (SIGINT) before it exits.
struct Launched(Proc);

impl Drop for Launched {
    fn drop(&mut self) {
        self.0.terminate(Duration::from_secs(30));
    }
}

/// The adapter started by `roslaunch deploy/ros/vit_astar.launch profile:=PROFILE` on the rig's
/// master and router, once it is connected to the master.
fn roslaunch_adapter(rig: &Rig, profile: &Path) -> Launched {
    build_workspace().unwrap();
    let root = workspace_root();
    let mut envs = rig.ros.env();
    envs.extend([
        (
            "ROS_PACKAGE_PATH",
            root.join("deploy").display().to_string(),
        ),
        (
            "VITASTAR_ROBOT_ADAPTER",
            bin_path("robot-adapter").display().to_string(),
        ),
        ("RUST_LOG", "info".into()),
    ]);
    let envs: Vec<(&str, &str)> = envs.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let args = [
        root.join("deploy/ros/vit_astar.launch")
            .display()
            .to_string(),
        format!("profile:={}", profile.display()),
        format!("router:={}", rig.planner.router.endpoint()),
        "extra_args:=--no-multicast-scouting --master-check-ms 300".into(),
    ];
    let p = Proc::spawn(
        "roslaunch",
        Path::new("roslaunch"),
        &args,
        &envs,
        rig.dir.path(),
    )
    .unwrap();
    let launched = Launched(p);
    expect_line(&launched.0, 40, "connected to the ROS master");
    launched
}

/// `nav_msgs/GetPlan` on `/vit_astar/make_plan`, asked by a rospy ServiceProxy: a path around
/// the wall planned by astar-search on the ROS /map, in the map frame, from the start to the
/// goal with forward headings and the goal's heading last; a goal in the wall and a start in
/// another frame are service errors that say why. The vendored srv has `rossrv md5`'s sum. The
/// adapter runs under roslaunch (deploy/ros/vit_astar.launch with the test profile).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_make_plan_service_answers_with_a_vit_astar_path() {
    let rig = Rig::start("ros-make-plan").await;
    let map_pub = rig.map_publisher("publish_map", &MAP_ARGS);
    wait_ready(&map_pub);
    let launched = roslaunch_adapter(&rig, &write_profile(rig.dir.path()));
    let adapter = &launched.0;
    assert!(
        fetched_map(&rig.session, 1).await.is_some(),
        "{}",
        adapter.log()
    );
    expect_line(adapter, 10, "map stored by map-ingest");
    for (ty, md5) in robot_adapter::msg::srv_md5_table() {
        let out = std::process::Command::new("rossrv")
            .args(["md5", ty])
            .env("ROS_HOME", rig.ros.home.as_os_str())
            .output()
            .unwrap();
        assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), md5, "{ty}");
    }
    let args = [
        "--request",
        "1,1,5,1,0.5",
        "--request",
        "1,1,3.05,1,0",
        "--request",
        "1,1,5,1,0,odom",
    ];
    let client = rig.ros_script("make_plan", "make_plan.py", &args);
    expect_line(&client, 60, "DONE");
    let log = client.log();
    let md5 = robot_adapter::msg::srv_md5_table()[0].1.clone();
    assert!(log.contains(&format!("READY {md5}")), "{log}");
    // One block per request: `PLAN n frame` and its poses, or `ERROR ...`.
    let mut blocks: Vec<Vec<&str>> = vec![];
    for l in log.lines() {
        if l.starts_with("PLAN") || l.starts_with("ERROR") {
            blocks.push(vec![l]);
        } else if l.starts_with("POSE") {
            blocks.last_mut().unwrap().push(l);
        }
    }
    assert_eq!(blocks.len(), 3, "{log}\n{}", adapter.log());
    let head: Vec<&str> = blocks[0][0].split_whitespace().collect();
    assert_eq!(
        (head[0], head[2]),
        ("PLAN", "map"),
        "{log}\n{}",
        adapter.log()
    );
    let path: Vec<(f64, f64, f64)> = blocks[0][1..]
        .iter()
        .map(|l| {
            let w: Vec<f64> = l
                .split_whitespace()
                .skip(1)
                .map(|v| v.parse().unwrap())
                .collect();
            (w[0], w[1], w[2])
        })
        .collect();
    assert_eq!(path.len(), head[1].parse::<usize>().unwrap());
    assert!(path.len() > 10, "{path:?}");
    let (first, last) = (path[0], *path.last().unwrap());
    assert!((first.0 - 1.0).hypot(first.1 - 1.0) < 0.1, "{first:?}");
    assert!((last.0 - 5.0).hypot(last.1 - 1.0) < 0.1, "{last:?}");
    assert!(angle_diff(last.2, 0.5) < 1e-4, "{last:?}");
    assert_faces_along(&path, 1e-4);
    let crossing: Vec<_> = path.iter().filter(|p| (3.0..3.1).contains(&p.0)).collect();
    assert!(
        !crossing.is_empty() && crossing.iter().all(|p| p.1 > 3.0),
        "{crossing:?}"
    );
    assert!(
        blocks[1][0].starts_with("ERROR") && blocks[1][0].contains("GOAL_OCCUPIED (206)"),
        "{:?}",
        blocks[1]
    );
    assert!(
        blocks[2][0].starts_with("ERROR")
            && blocks[2][0]
                .contains("start: TF_ERROR (202): goal frame `odom` is not the map frame"),
        "{:?}",
        blocks[2]
    );
    expect_line(adapter, 5, "GetPlan answered");
    drop(launched);
    rig.close().await;
}

/// `--no-map-odom-tf` (labs with their own localisation): with a fresh mocap pose and the
/// robot's odometry on /tf, the adapter reports the pose on Zenoh but is no publisher of /tf and
/// no `map → odom` reaches a tf reader.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_no_map_odom_tf_leaves_tf_alone() {
    let rig = Rig::start("ros-no-tf").await;
    let d = rig.dir.path();
    let ps = rig.phasespace(&[]);
    let peer_args = ["--odom-base", ODOM_BASE];
    let peer = rig.ros_script("nav_peer", "nav_peer.py", &peer_args);
    for p in [&ps, &peer] {
        wait_ready(p);
    }
    let poses: Inbox<RobotPose> =
        Inbox::subscribe(&rig.session, &keys::robot_pose(ROBOT).unwrap()).await;
    let profile = write_profile(d);
    let adapter = start_adapter_with(
        &rig.ros,
        &rig.planner.router,
        d,
        &profile,
        &["--no-map-odom-tf"],
    );
    assert!(
        wait_until(Duration::from_secs(15), || poses.all().len() > 20),
        "no pose on Zenoh:\n{}",
        adapter.log()
    );
    let info = topic_info(&rig, "rostopic-info-tf", "/tf", d);
    let publishers = info_section(&info, "Publishers:");
    assert!(publishers.contains("/nav_peer"), "{info}");
    assert!(!publishers.contains("/vitastar_robot_adapter"), "{info}");
    let after = peer.log().lines().count();
    expect_line_after(&peer, after, "WATCH_COUNT");
    assert!(!peer.log().contains("MAP_BASE"), "{}", peer.log());
    rig.close().await;
}

// ---------------------------------------------------------------------------------------------
// Operator safety: stops, faults and shutdown mid-goal

/// Waits until `goal` follows a plan (its `executing` status), then a little more so the robot
/// is under way; fails with the adapter's log.
async fn wait_executing(rig: &Rig, goal: u64, adapter: &Proc) {
    let ok = wait_until(Duration::from_secs(20), || {
        rig.statuses
            .of(goal)
            .iter()
            .any(|s| s.state == PlanState::Executing)
    });
    assert!(
        ok,
        "goal {goal} never executed: {:?}\n{}",
        rig.statuses.of(goal),
        adapter.log()
    );
    tokio::time::sleep(Duration::from_millis(700)).await;
}

/// Waits for the end of `goal` and checks its state and that its message starts with `text`.
fn ended(rig: &Rig, goal: u64, state: PlanState, text: &str, adapter: &Proc) -> PlanStatus {
    let s = rig.statuses.terminal(goal, Duration::from_secs(30));
    assert!(
        s.state == state && s.message.starts_with(text),
        "goal {goal}: want {state:?} `{text}…`, got {s:?}\n{}",
        adapter.log()
    );
    s
}

/// Waits for one more zero twist than `before` on the echo of `topics.cmd_vel`.
fn expect_zero_twist(echo: &Proc, before: usize, adapter: &Proc) {
    assert!(
        wait_until(Duration::from_secs(10), || twists_echoed(echo) > before),
        "no zero twist on /cmd_vel:\n{}\nadapter:\n{}",
        echo.log(),
        adapter.log()
    );
    let log = echo.log();
    let last = log.rsplit("linear:").next().unwrap();
    assert!(last.matches("0.0").count() >= 6, "not a zero twist: {last}");
}

/// Goals far enough apart (the wall's detour, ~8 m at 1 m/s) to stop them on the way.
const FAR: [(f64, f64); 2] = [(5.0, 1.0), (1.0, 1.0)];

/// Every stop and fault of a running goal, one after the other, with the given profile: the
/// ROS stop topic, a Zenoh stop, a new goal, another action client, move_base ABORTED, a map
/// change, a pose that goes stale and stays so, a dead move_base, and SIGINT.
async fn safety_scenario(tag: &str, profile: fn(&Path) -> PathBuf) {
    let rig = Rig::start(tag).await;
    let d = rig.dir.path();
    let profile = profile(d);
    let abort = d.join("abort");
    let dropout = d.join("dropout");
    let (abort_s, dropout_s) = (abort.display().to_string(), dropout.display().to_string());
    let mut mb = rig.move_base_for(&profile, &["--abort-file", &abort_s]);
    let ps = rig.phasespace(&["--dropout-file", &dropout_s]);
    let map_pub = rig.map_publisher("publish_map", &MAP_ARGS);
    let twist = rig.ros.spawn(
        "rostopic-echo-cmd-vel",
        "rostopic",
        &["echo", "/cmd_vel"],
        d,
    );
    for p in [&mb, &ps, &map_pub] {
        wait_ready(p);
    }
    let mut adapter = start_adapter_with(&rig.ros, &rig.planner.router, d, &profile, &[]);
    assert!(
        fetched_map(&rig.session, 1).await.is_some(),
        "{}",
        adapter.log()
    );
    expect_line(&adapter, 10, "map stored by map-ingest");
    let info = topic_info(&rig, "rostopic-info-cmd-vel", "/cmd_vel", d);
    assert!(
        info_section(&info, "Subscribers:").contains("/rostopic_"),
        "{info}"
    );
    let poses: Inbox<RobotPose> =
        Inbox::subscribe(&rig.session, &keys::robot_pose(ROBOT).unwrap()).await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let mut known = Vec::new();
    // The far point farther from where the robot is.
    let next_goal = |known: &mut Vec<u64>| {
        let p = poses
            .all()
            .last()
            .cloned()
            .expect("no robot pose on zenoh")
            .pose;
        let &(x, y) = FAR
            .iter()
            .max_by(|a, b| {
                let d = |q: &(f64, f64)| (q.0 - p.x).hypot(q.1 - p.y);
                d(a).total_cmp(&d(b))
            })
            .unwrap();
        let g = rig.send_goal(known, "map", x, y);
        known.push(g);
        g
    };

    // 1. The ROS stop topic: move_base's goal cancelled, a zero twist, the goal cancelled.
    let g = next_goal(&mut known);
    wait_executing(&rig, g, &adapter).await;
    let twists = twists_echoed(&twist);
    rig.ros.run(
        "rostopic-pub-cancel",
        "rostopic",
        &["pub", "-1", "/vit_astar/cancel", "std_msgs/Empty", "{}"],
        d,
        Duration::from_secs(20),
    );
    ended(
        &rig,
        g,
        PlanState::Cancelled,
        "stopped: stop requested on ROS",
        &adapter,
    );
    assert!(
        wait_until(Duration::from_secs(5), || !move_base_cancels(&mb, ROBOT, g)
            .is_empty()),
        "move_base got no cancel:\n{}",
        mb.log()
    );
    expect_zero_twist(&twist, twists, &adapter);

    // 2. A stop on Zenoh, as an operator publishes it.
    let g = next_goal(&mut known);
    wait_executing(&rig, g, &adapter).await;
    let stop = vitastar_proto::RobotCancel::new(ROBOT, Some(g), "test stop");
    rig.session
        .put(
            keys::robot_cancel(ROBOT).unwrap(),
            vitastar_proto::encode(&stop).unwrap(),
        )
        .await
        .unwrap();
    ended(
        &rig,
        g,
        PlanState::Cancelled,
        "stopped: stop requested on zenoh: test stop",
        &adapter,
    );
    assert!(wait_until(Duration::from_secs(5), || !move_base_cancels(
        &mb, ROBOT, g
    )
    .is_empty()));

    // 3. A new goal mid-goal replaces it; the new one is driven to the end.
    let g = next_goal(&mut known);
    wait_executing(&rig, g, &adapter).await;
    let g2 = next_goal(&mut known);
    ended(
        &rig,
        g,
        PlanState::Cancelled,
        &format!("replaced by goal {g2}"),
        &adapter,
    );
    rig.succeeded(g2, Duration::from_secs(60), &adapter);

    // 4. Another action client takes move_base over: our goal is PREEMPTED, reported cancelled.
    let g = next_goal(&mut known);
    wait_executing(&rig, g, &adapter).await;
    let other = "{goal_id: {id: other-client}, goal: {target_pose: {header: {frame_id: map}, \
                 pose: {position: {x: 1.0, y: 1.0}, orientation: {w: 1.0}}}}}";
    rig.ros.run(
        "rostopic-pub-other-goal",
        "rostopic",
        &[
            "pub",
            "-1",
            "/move_base/goal",
            "move_base_msgs/MoveBaseActionGoal",
            other,
        ],
        d,
        Duration::from_secs(20),
    );
    ended(
        &rig,
        g,
        PlanState::Cancelled,
        "move_base PREEMPTED waypoint",
        &adapter,
    );
    expect_line(&mb, 30, "RESULT other-client SUCCEEDED");

    // 5. move_base ABORTED (blocked): re-planned from where the robot is, then reached.
    let g = next_goal(&mut known);
    wait_executing(&rig, g, &adapter).await;
    std::fs::write(&abort, b"").unwrap();
    rig.succeeded(g, Duration::from_secs(60), &adapter);
    assert!(
        rig.statuses.of(g).iter().any(|s| s
            .message
            .starts_with("re-planning (move_base ABORTED waypoint")),
        "{:?}",
        rig.statuses.of(g)
    );

    // 6. The map changes mid-goal: re-planned on the new revision, then reached.
    let g = next_goal(&mut known);
    wait_executing(&rig, g, &adapter).await;
    let mut args: Vec<&str> = MAP_ARGS.to_vec();
    let n = args.len();
    args[n - 1] = "25";
    args.extend(["--node", "map_server_2"]);
    let map2 = rig.map_publisher("publish_map_2", &args);
    wait_ready(&map2);
    rig.succeeded(g, Duration::from_secs(60), &adapter);
    assert!(
        rig.statuses.of(g).iter().any(|s| s
            .message
            .starts_with("re-planning (the map changed to revision")),
        "{:?}\n{}",
        rig.statuses.of(g),
        adapter.log()
    );

    // 7. The pose goes stale and stays so: paused, then failed after resume_within_s (5 s);
    // nothing resumes when it comes back.
    let g = next_goal(&mut known);
    wait_executing(&rig, g, &adapter).await;
    std::fs::write(&dropout, b"").unwrap();
    ended(
        &rig,
        g,
        PlanState::Failed,
        "localisation did not come back within 5.0 s",
        &adapter,
    );
    let paused = rig.statuses.of(g);
    assert!(
        paused.iter().any(|s| s.message.starts_with("paused: ")),
        "{paused:?}"
    );
    let sent = goal_lines(&mb).len();
    std::fs::remove_file(&dropout).unwrap();
    tokio::time::sleep(Duration::from_secs(2)).await;
    assert_eq!(goal_lines(&mb).len(), sent, "a failed goal resumed");

    // 8. move_base dies mid-goal: no status for 2 s, the goal fails, the robot gets a zero
    // twist.
    let g = next_goal(&mut known);
    wait_executing(&rig, g, &adapter).await;
    let twists = twists_echoed(&twist);
    mb.kill9();
    ended(
        &rig,
        g,
        PlanState::Failed,
        "no move_base status for 2.0 s",
        &adapter,
    );
    expect_zero_twist(&twist, twists, &adapter);

    // 9. SIGINT mid-goal: move_base receives the cancel within 1 s, the adapter exits 0.
    let mb = rig.move_base_for(&profile, &[]);
    wait_ready(&mb);
    tokio::time::sleep(Duration::from_secs(1)).await;
    let g = next_goal(&mut known);
    wait_executing(&rig, g, &adapter).await;
    let twists = twists_echoed(&twist);
    let t0 = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let pid = adapter.pid().unwrap().to_string();
    std::process::Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap();
    assert!(
        wait_until(Duration::from_secs(5), || !move_base_cancels(&mb, ROBOT, g)
            .is_empty()),
        "move_base got no cancel after SIGINT:\n{}\n{}",
        mb.log(),
        adapter.log()
    );
    let (_, at) = move_base_cancels(&mb, ROBOT, g)[0].clone();
    assert!(at - t0 < 1.0, "the cancel took {:.3} s", at - t0);
    let mut code = None;
    wait_until(Duration::from_secs(10), || {
        code = adapter.try_exit();
        code.is_some()
    });
    assert_eq!(code, Some(Some(0)), "{}", adapter.log());
    ended(
        &rig,
        g,
        PlanState::Cancelled,
        "stopped: the robot adapter is shutting down",
        &adapter,
    );
    expect_zero_twist(&twist, twists, &adapter);
    rig.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_stops_and_faults_mid_goal_with_the_go1_profile() {
    safety_scenario("ros-safety-go1", write_profile).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_stops_and_faults_mid_goal_with_the_spot_profile() {
    safety_scenario("ros-safety-spot", write_spot_profile).await;
}

/// Only the master restarts; move_base and the motion capture keep running (and, like rospy
/// and roscpp nodes, never register again): the adapter renews its own registrations without
/// dropping their links, so the next goal still reaches move_base and poses still arrive.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_master_only_restart_keeps_the_links_to_move_base() {
    let mut rig = Rig::start("ros-master-only").await;
    let d = rig.dir.path().to_path_buf();
    let mb = rig.move_base(&[]);
    let ps = rig.phasespace(&[]);
    let map_pub = rig.map_publisher("publish_map", &MAP_ARGS);
    for p in [&mb, &ps, &map_pub] {
        wait_ready(p);
    }
    let adapter = rig.adapter();
    assert!(
        fetched_map(&rig.session, 1).await.is_some(),
        "{}",
        adapter.log()
    );
    let g = rig.send_goal(&[], "map", 2.0, 2.5);
    rig.succeeded(g, Duration::from_secs(60), &adapter);

    rig.ros.master.take().unwrap().kill9();
    expect_line(&adapter, 10, "ROS master unreachable");
    rig.ros.start_master();
    expect_line(&adapter, 15, "registered again with the ROS master");
    let info = topic_info(&rig, "rostopic-info-mb-goal", "/move_base/goal", &d);
    assert!(
        info_section(&info, "Publishers:").contains("/vitastar_robot_adapter"),
        "{info}"
    );
    // move_base never registered with the new master.
    assert!(!info.contains("/move_base\n"), "{info}");
    let before = goal_lines(&mb).len();
    // Poses still flow from the mock PhaseSpace (its link was kept): the goal is planned.
    let g2 = rig.send_goal(&[g], "map", 1.0, 1.0);
    let done = rig.succeeded(g2, Duration::from_secs(60), &adapter);
    assert!(goal_lines(&mb).len() > before, "{}", mb.log());
    driven_without_stops(&mb, g2, &done);
    assert!(
        !adapter.log().contains("cannot send the move_base goal"),
        "{}",
        adapter.log()
    );
    drop((mb, ps, map_pub));
    rig.close().await;
}

// ---------------------------------------------------------------------------------------------
// Planning on move_base's global costmap

/// The Go1 test profile ([`write_profile`]) planning on move_base's global costmap
/// (`map.source: costmap`) instead of /map.
fn write_costmap_profile(dir: &Path) -> PathBuf {
    let p = write_profile(dir);
    let t = std::fs::read_to_string(&p).unwrap();
    assert!(
        t.contains("  source: map\n"),
        "the Go1 profile has no map.source"
    );
    let t = t.replace("  source: map\n", "  source: costmap\n");
    let p = dir.join("go1-costmap.yaml");
    std::fs::write(&p, t).unwrap();
    p
}

/// Where a ROS path crosses the wall's column (x = 3.0..3.1 m): the y of its points there.
fn crossing_ys(path: &[(f64, f64, f64)]) -> Vec<f64> {
    path.iter()
        .filter(|p| (3.0..3.1).contains(&p.0))
        .map(|p| p.1)
        .collect()
}

/// The latched Path the adapter published last (read by rostopic), after `goal` succeeded.
fn last_path(rig: &Rig, tag: &str) -> Vec<(f64, f64, f64)> {
    let out = rig.ros.run(
        tag,
        "rostopic",
        &["echo", "-n", "1", "/vit_astar/global_plan"],
        rig.dir.path(),
        Duration::from_secs(20),
    );
    let (frame, path) = path_from_echo(&out);
    assert_eq!(frame, "map");
    path
}

/// move_base's global costmap (costmap_2d's OccupancyGrid: 0..100, 99 inscribed, 100 lethal)
/// published by a rospy node on `/move_base/global_costmap/costmap`, and one
/// `map_msgs/OccupancyGridUpdate` on its `_updates` topic by `rostopic pub`: the adapter uploads
/// the costmap to map-ingest with its costs, astar-search plans on them (costmap A*, the map's
/// own model), and move_base gets waypoints of a path that keeps out of a costly band the
/// binary search would cut through; after the update closes the free passage, the next plan
/// goes through the band.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ros_plans_on_move_base_global_costmap_and_its_updates() {
    let rig = Rig::start("ros-costmap").await;
    let d = rig.dir.path();
    let profile = write_costmap_profile(d);
    let mb = rig.move_base_for(&profile, &[]);
    let ps = rig.phasespace(&[]);
    // A wall at x = 3.0..3.1 m from y = 0 to 3 m (ROS rows 0..30), and above it, over
    // x = 2.7..3.5 m and y = 3.0..3.5 m, a band of cost 98 (costmap cost 252): cheaper to walk
    // around (the free rows y = 3.5..4 m) than through.
    let costmap_pub = rig.ros_script(
        "publish_costmap",
        "publish_costmap.py",
        &[
            "--wall-col",
            "30",
            "--wall-rows",
            "30",
            "--band-cols",
            "27,34",
            "--band-rows",
            "30,34",
        ],
    );
    for p in [&mb, &ps, &costmap_pub] {
        wait_ready(p);
    }
    let (session, statuses) = (&rig.session, &rig.statuses);
    let adapter = start_adapter_with(&rig.ros, &rig.planner.router, d, &profile, &[]);
    expect_line(&adapter, 20, "planning on move_base's global costmap");

    // map-ingest holds the costmap with costmap_2d's costs (image order: row 0 is the top).
    let m = fetched_map(session, 1)
        .await
        .unwrap_or_else(|| panic!("costmap never reached map-ingest:\n{}", adapter.log()));
    assert_eq!(m.layer, vitastar_proto::MapLayer::Costmap, "{m:?}");
    let at = |m: &MapMsg, col: usize, ros_row: usize| m.data[(39 - ros_row) * 60 + col];
    assert_eq!((at(&m, 30, 0), at(&m, 30, 29)), (254, 254));
    assert_eq!(
        (at(&m, 30, 32), at(&m, 27, 30), at(&m, 30, 36)),
        (252, 252, 0)
    );
    assert_eq!(m.data.iter().filter(|&&c| c == 254).count(), 30);

    // The pose is fresh in the adapter before the goal.
    let pose = Inbox::<RobotPose>::subscribe(session, &keys::robot_pose(ROBOT).unwrap()).await;
    assert!(
        wait_until(Duration::from_secs(20), || !pose.all().is_empty()),
        "no pose on zenoh:\n{}",
        adapter.log()
    );
    drop(pose);

    // Around the band: the path crosses the wall's column only above it (y > 3.5 m).
    let plans =
        Inbox::<vitastar_proto::RobotPlan>::subscribe(session, &keys::robot_plan(ROBOT).unwrap())
            .await;
    let g1 = rig.send_goal(&[], "map", 5.0, 1.0);
    rig.succeeded(g1, Duration::from_secs(60), &adapter);
    let path = last_path(&rig, "rostopic-echo-path-1");
    let ys = crossing_ys(&path);
    assert!(!ys.is_empty() && ys.iter().all(|&y| y > 3.5), "{ys:?}");
    // Every waypoint move_base got is a vertex of that path; the last is the goal.
    let goals = goal_lines(&mb);
    assert!(goals.len() >= 5, "{goals:?}");
    for g in &goals {
        assert!(
            path.iter()
                .any(|p| (p.0 - g.1).abs() < 1e-6 && (p.1 - g.2).abs() < 1e-6),
            "{g:?} not on the path"
        );
    }
    let last = goals.last().unwrap();
    assert!(
        (last.1 - 5.0).abs() < 1e-6 && (last.2 - 1.0).abs() < 1e-6,
        "{last:?}"
    );
    // The plan astar-search sent the robot is a costmap plan (the map's own model); around the
    // band it enters no costly cell, so it costs its octile length (about 10 cells a metre).
    let got: Vec<vitastar_proto::Plan> = plans.all().into_iter().filter_map(|p| p.plan).collect();
    let p = got
        .iter()
        .find(|p| p.cost_model == vitastar_proto::CostModel::Costmap)
        .unwrap_or_else(|| panic!("no costmap plan for the robot: {got:?}"));
    assert!(
        (p.cost - p.length_m / 0.1).abs() < 2.0,
        "{} {}",
        p.cost,
        p.length_m
    );

    // costmap_2d's partial update: the free rows above the band at the wall's column become
    // lethal (x = 3.0..3.1 m, y = 3.5..4.0 m).
    rig.ros.run(
        "rostopic-pub-update",
        "rostopic",
        &[
            "pub",
            "-1",
            "/move_base/global_costmap/costmap_updates",
            "map_msgs/OccupancyGridUpdate",
            "{header: {frame_id: map}, x: 30, y: 35, width: 1, height: 5, data: [100, 100, 100, 100, 100]}",
        ],
        d,
        Duration::from_secs(20),
    );
    let updated = fetched_map(session, m.revision + 1)
        .await
        .unwrap_or_else(|| panic!("the update never reached map-ingest:\n{}", adapter.log()));
    assert_eq!(updated.data.iter().filter(|&&c| c == 254).count(), 35);
    assert_eq!(at(&updated, 30, 36), 254);
    // Back to the start: now through the band, the only passage left (3.0 < y < 3.5 m).
    let known = statuses.goal_ids();
    let g2 = rig.send_goal(&known, "map", 1.0, 1.0);
    rig.succeeded(g2, Duration::from_secs(60), &adapter);
    let path = last_path(&rig, "rostopic-echo-path-2");
    let ys = crossing_ys(&path);
    assert!(
        !ys.is_empty() && ys.iter().all(|&y| y > 3.0 && y < 3.5),
        "{ys:?}"
    );
    rig.close().await;
}
