//! # mock-robot
//!
//! A simulated robot that speaks exactly what the ROS robot adapter speaks on Zenoh:
//!
//! - publishes its [`RobotPose`] on `vitastar/robot/<id>/pose` at `--rate` Hz;
//! - publishes each goal as a [`RobotGoal`] on `vitastar/robot/<id>/goal` (the goals of
//!   `--goal`, one after the other), and also adopts goals that others with the robot's
//!   credentials publish there (as the adapter adopts goals from RViz);
//! - reports [`PlanStatus`] on `vitastar/robot/<id>/status`: `accepted`, `planning`,
//!   `executing` (with waypoint progress), then `succeeded`, `failed` (the planner's error) or
//!   `cancelled` (preempted by a newer goal, or stopped by a [`RobotCancel`] on
//!   `vitastar/robot/<id>/cancel`, as the adapter is);
//! - follows the [`RobotPlan`] received on `vitastar/robot/<id>/plan` at the profile's speed
//!   (`speed.max_vel_x` of `deploy/robots/<robot>.yaml`, or `--speed` m/s, times
//!   `--time-scale` to run faster than real time in tests). A plan
//!   whose `robot_id` is not the robot's is ignored; one with no poses, a pose that is not
//!   finite, another frame or map than the robot's, a map revision older than the newest
//!   `vitastar/map/<map>/changed` the robot has seen, or a start farther than
//!   `--start-tolerance` (1 m) from the robot's pose is refused with a logged reason.
//!
//! While planning, the goal is re-published every `--replan-ms` until a plan arrives or
//! `--plan-timeout-ms` passes (then `failed`), so a planner that starts later still gets it.
//! Each goal tells the planner that timeout (less the reply margin) as its `timeout_ms`; the
//! timeout must be at least `vitastar_proto::limits::MIN_ROBOT_PLAN_TIMEOUT_MS` (9 s).

use std::collections::VecDeque;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use tracing::{info, warn};
use vitastar_proto::{
    MapChanged, PlanState, PlanStatus, Planner, PoseMsg, PoseSpec, RobotCancel, RobotGoal,
    RobotPlan, RobotPose, keys,
};
use vitastar_svc::reply;
use vitastar_svc::subscribe::decode_sample;
use vitastar_svc::zenoh::Session;

/// The robot profiles of `deploy/robots/` (the robot adapter's): the mock walks at their
/// forward speed limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Profile {
    /// Boston Dynamics Spot (`deploy/robots/spot.yaml`).
    Spot,
    /// Unitree Go1 (`deploy/robots/go1.yaml`).
    Go1,
}

impl Profile {
    /// The profile's `speed.max_vel_x`, m/s.
    pub fn speed(self) -> f64 {
        let robot = match self {
            Profile::Spot => "spot",
            Profile::Go1 => "go1",
        };
        vitastar_svc::robots::number(robot, &["speed", "max_vel_x"])
            .expect("the shipped robot profiles have speed.max_vel_x")
    }
}

fn parse_pose(s: &str) -> Result<PoseSpec, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<f64>()
                .map_err(|_| format!("`{s}`: expected x,y[,yaw] in metres/radians"))
        })
        .collect::<Result<_, _>>()?;
    match v[..] {
        [x, y] if x.is_finite() && y.is_finite() => Ok(PoseSpec::new(x, y, None)),
        [x, y, yaw] if x.is_finite() && y.is_finite() && yaw.is_finite() => {
            Ok(PoseSpec::new(x, y, Some(yaw)))
        }
        _ => Err(format!("`{s}`: expected x,y[,yaw] in metres/radians")),
    }
}

/// mock-robot: a simulated robot adapter that publishes poses, goals and plan status and
/// follows the plans astar-search publishes for it.
#[derive(clap::Parser, Debug, Clone)]
#[command(name = "mock-robot", version, about)]
pub struct Args {
    #[command(flatten)]
    pub zenoh: vitastar_svc::ZenohArgs,
    /// Robot id (one key chunk).
    #[arg(long = "robot-id", default_value = "mock", env = "VITASTAR_ROBOT_ID")]
    pub robot_id: String,
    /// Map the robot is on (its goals are planned on it).
    #[arg(long, default_value = "office01", env = "VITASTAR_ROBOT_MAP")]
    pub map: String,
    /// Frame of poses and goals.
    #[arg(long = "frame-id", default_value = "map")]
    pub frame_id: String,
    /// Initial pose x,y[,yaw] (metres, radians, map frame).
    #[arg(long, value_parser = parse_pose, default_value = "0,0,0", allow_hyphen_values = true)]
    pub start: PoseSpec,
    /// A goal x,y[,yaw] to go to (metres, radians). Repeatable: goals are taken in order.
    #[arg(long = "goal", value_parser = parse_pose, allow_hyphen_values = true)]
    pub goals: Vec<PoseSpec>,
    /// Planner asked for the goals.
    #[arg(long, value_parser = vitastar_svc::args::planner_parser(), default_value = "astar")]
    pub planner: Planner,
    /// Robot profile: sets the speed unless --speed is given.
    #[arg(long, value_enum, default_value = "spot")]
    pub profile: Profile,
    /// Walking speed along the plan, m/s. Default: the profile's.
    #[arg(long)]
    pub speed: Option<f64>,
    /// Simulated seconds per real second (10 = ten times faster than real time).
    #[arg(long = "time-scale", default_value_t = 1.0)]
    pub time_scale: f64,
    /// Pose publication (and simulation) rate, Hz.
    #[arg(long, default_value_t = 20.0)]
    pub rate: f64,
    /// Re-publish a goal that has no plan yet this often, milliseconds.
    #[arg(long = "replan-ms", default_value_t = 1000)]
    pub replan_ms: u64,
    /// Give up on a goal with no plan after this long, milliseconds (status `failed`); at
    /// least 9000 (the planner's budget and the reply margin, vitastar_proto::limits).
    #[arg(long = "plan-timeout-ms", default_value_t = 30000)]
    pub plan_timeout_ms: u64,
    /// A plan must start within this distance of the robot's pose when it arrives, metres
    /// (the planner starts it in the cell of the pose the goal gave: within a cell of it).
    #[arg(long = "start-tolerance", default_value_t = 1.0, value_name = "METRES")]
    pub start_tolerance_m: f64,
    /// Exit once every --goal is finished: code 0 if all succeeded, 1 otherwise.
    #[arg(long = "exit-when-done")]
    pub exit_when_done: bool,
}

/// What the robot is doing.
enum Task {
    Idle,
    Planning {
        goal: RobotGoal,
        since: Instant,
        last_sent: Instant,
    },
    Executing {
        goal: RobotGoal,
        poses: Vec<PoseMsg>,
        travelled: f64,
        cum: Vec<f64>,
    },
}

struct Robot {
    session: Session,
    args: Args,
    pose: PoseMsg,
    task: Task,
    next_goal_id: u64,
    pending: VecDeque<PoseSpec>,
    failures: usize,
    /// The newest revision of the robot's map announced on `vitastar/map/<map>/changed`.
    newest_revision: Option<u64>,
    /// Walking speed, m/s: `--speed`, else the profile's (read once, not every step).
    speed: f64,
}

impl Robot {
    fn key(&self, f: fn(&str) -> Result<String, keys::KeyError>) -> String {
        f(&self.args.robot_id).expect("robot id validated at start")
    }

    async fn status(&self, goal_id: u64, state: PlanState, message: &str, progress: (u32, u32)) {
        info!(robot = %self.args.robot_id, goal_id, ?state, "{message}");
        let s = PlanStatus::new(&self.args.robot_id, goal_id, state, message)
            .with_progress(progress.0, progress.1);
        reply::publish(&self.session, &self.key(keys::robot_status), &s).await;
    }

    async fn publish_pose(&self) {
        let p = RobotPose::new(
            &self.args.robot_id,
            &self.args.frame_id,
            vitastar_proto::now_ns(),
            self.pose,
        );
        reply::publish(&self.session, &self.key(keys::robot_pose), &p).await;
    }

    /// Starts working on a goal (preempting the current one).
    async fn adopt(&mut self, goal: RobotGoal) {
        if let Task::Planning { goal: g, .. } | Task::Executing { goal: g, .. } = &self.task {
            if g.goal_id == goal.goal_id {
                return;
            }
            let id = g.goal_id;
            self.status(id, PlanState::Cancelled, "preempted by a new goal", (0, 0))
                .await;
        }
        self.next_goal_id = self.next_goal_id.max(goal.goal_id + 1);
        self.status(goal.goal_id, PlanState::Accepted, "goal accepted", (0, 0))
            .await;
        self.status(
            goal.goal_id,
            PlanState::Planning,
            "waiting for a plan",
            (0, 0),
        )
        .await;
        let now = Instant::now();
        self.task = Task::Planning {
            goal,
            since: now,
            last_sent: now,
        };
    }

    /// Publishes the next goal of the list.
    async fn next_own_goal(&mut self) {
        let Some(target) = self.pending.pop_front() else {
            return;
        };
        let mut goal = RobotGoal::new(
            &self.args.robot_id,
            self.next_goal_id,
            &self.args.map,
            target,
            self.args.planner,
        );
        goal.frame_id = self.args.frame_id.clone();
        goal.start = Some(PoseSpec::new(self.pose.x, self.pose.y, Some(self.pose.yaw)));
        goal.timeout_ms = Some(self.planner_budget_ms());
        reply::publish(&self.session, &self.key(keys::robot_goal), &goal).await;
        self.adopt(goal).await;
    }

    /// What the goals tell the planner: `--plan-timeout-ms` less the reply margin.
    fn planner_budget_ms(&self) -> u32 {
        let ms = self.args.plan_timeout_ms.min(u32::MAX as u64) as u32;
        ms.saturating_sub(vitastar_proto::limits::PLAN_REPLY_MARGIN_MS)
            .clamp(1, vitastar_proto::limits::MAX_TIMEOUT_MS)
    }

    /// Why the robot will not follow `plan`, beyond [`vitastar_proto::Plan::check_followable`]:
    /// made on an older revision of the map than the newest announced, or starting too far
    /// from where the robot is.
    fn check_plan(&self, plan: &vitastar_proto::Plan) -> Result<(), String> {
        plan.check_followable(&self.args.frame_id, &self.args.map)?;
        if let Some(newest) = self.newest_revision
            && plan.map_revision < newest
        {
            return Err(format!(
                "the plan is on revision {} of map `{}`, revision {newest} is out",
                plan.map_revision, self.args.map
            ));
        }
        let first = plan.poses[0];
        let d = (first.x - self.pose.x).hypot(first.y - self.pose.y);
        if d > self.args.start_tolerance_m {
            return Err(format!(
                "the plan starts {d:.3} m from the robot (limit {:.3} m)",
                self.args.start_tolerance_m
            ));
        }
        Ok(())
    }

    /// Takes a plan for the goal being planned. A plan for another robot or another goal is
    /// ignored, and one that [`vitastar_proto::Plan::check_followable`] refuses is logged and ignored too: the robot keeps
    /// waiting for a plan it can follow (and fails the goal at `--plan-timeout-ms`).
    async fn on_plan(&mut self, rp: RobotPlan) {
        if rp.robot_id != self.args.robot_id {
            warn!(
                robot = %self.args.robot_id,
                claimed = %vitastar_proto::limits::quote(&rp.robot_id),
                "plan for another robot on my key, ignored"
            );
            return;
        }
        let Task::Planning { goal, .. } = &self.task else {
            return;
        };
        if rp.goal_id != goal.goal_id {
            return;
        }
        if let Some(plan) = &rp.plan
            && let Err(why) = self.check_plan(plan)
        {
            warn!(robot = %self.args.robot_id, goal_id = rp.goal_id, "plan refused: {why}");
            return;
        }
        let goal = goal.clone();
        match (rp.plan, rp.error) {
            (Some(plan), _) => {
                let mut cum = vec![0.0];
                for w in plan.poses.windows(2) {
                    let d = ((w[1].x - w[0].x).powi(2) + (w[1].y - w[0].y).powi(2)).sqrt();
                    cum.push(cum.last().unwrap() + d);
                }
                let n = plan.poses.len() as u32;
                self.status(
                    goal.goal_id,
                    PlanState::Executing,
                    &format!("following {n} poses, {:.2} m", plan.length_m),
                    (0, n),
                )
                .await;
                self.task = Task::Executing {
                    goal,
                    poses: plan.poses,
                    travelled: 0.0,
                    cum,
                };
            }
            (_, Some(err)) => {
                self.failures += 1;
                self.status(goal.goal_id, PlanState::Failed, &err.to_string(), (0, 0))
                    .await;
                self.task = Task::Idle;
            }
            (None, None) => {
                self.failures += 1;
                self.status(
                    goal.goal_id,
                    PlanState::Failed,
                    "the planner sent neither a plan nor an error",
                    (0, 0),
                )
                .await;
                self.task = Task::Idle;
            }
        }
    }

    /// A stop: the goal being planned or followed (the one named, or any) is cancelled and the
    /// robot stands still; the goals still queued from `--goal` are dropped.
    async fn on_cancel(&mut self, c: RobotCancel) {
        let goal_id = match &self.task {
            Task::Planning { goal, .. } | Task::Executing { goal, .. } => goal.goal_id,
            Task::Idle => return,
        };
        if c.goal_id.is_some_and(|g| g != goal_id) {
            return;
        }
        self.task = Task::Idle;
        self.pending.clear();
        let why = format!("stopped: {}", c.describe());
        self.status(goal_id, PlanState::Cancelled, &why, (0, 0))
            .await;
    }

    /// Advances the simulation by `dt` seconds of real time.
    async fn step(&mut self, dt: f64) {
        let speed = self.speed;
        let replan = Duration::from_millis(self.args.replan_ms);
        let plan_timeout = Duration::from_millis(self.args.plan_timeout_ms);
        match &mut self.task {
            Task::Idle => {}
            Task::Planning {
                goal,
                since,
                last_sent,
            } => {
                if since.elapsed() > plan_timeout {
                    let id = goal.goal_id;
                    self.failures += 1;
                    self.task = Task::Idle;
                    self.status(id, PlanState::Failed, "no plan received in time", (0, 0))
                        .await;
                } else if last_sent.elapsed() > replan {
                    *last_sent = Instant::now();
                    let g = goal.clone();
                    reply::publish(&self.session, &self.key(keys::robot_goal), &g).await;
                }
            }
            Task::Executing {
                goal,
                poses,
                travelled,
                cum,
            } => {
                *travelled += speed * dt * self.args.time_scale;
                let total = *cum.last().unwrap();
                let i = cum.partition_point(|&c| c <= *travelled).min(poses.len());
                let (id, n) = (goal.goal_id, poses.len() as u32);
                if *travelled >= total || i >= poses.len() {
                    self.pose = *poses.last().unwrap();
                    self.task = Task::Idle;
                    self.publish_pose().await;
                    self.status(id, PlanState::Succeeded, "goal reached", (n, n))
                        .await;
                    return;
                }
                // Between pose i-1 and pose i.
                let (a, b) = (poses[i - 1], poses[i]);
                let seg = cum[i] - cum[i - 1];
                let t = if seg > 0.0 {
                    (*travelled - cum[i - 1]) / seg
                } else {
                    1.0
                };
                self.pose = PoseMsg::new(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), a.yaw);
                if (i as u32).is_multiple_of(10) {
                    self.status(id, PlanState::Executing, "following", (i as u32, n))
                        .await;
                }
            }
        }
    }
}

/// Runs the mock robot until SIGINT/SIGTERM (or, with `--exit-when-done`, until its goals are done).
pub async fn run(args: Args) -> anyhow::Result<ExitCode> {
    keys::validate_id("robot id", &args.robot_id)?;
    keys::validate_id("map id", &args.map)?;
    if !(args.rate > 0.0 && args.rate.is_finite()) {
        anyhow::bail!("--rate must be > 0 Hz");
    }
    if !(args.time_scale > 0.0 && args.time_scale.is_finite()) {
        anyhow::bail!("--time-scale must be > 0");
    }
    if args.speed.is_some_and(|s| !(s > 0.0 && s.is_finite())) {
        anyhow::bail!("--speed must be > 0 m/s");
    }
    if !(args.start_tolerance_m >= 0.0 && args.start_tolerance_m.is_finite()) {
        anyhow::bail!("--start-tolerance must be metres >= 0");
    }
    let min = vitastar_proto::limits::MIN_ROBOT_PLAN_TIMEOUT_MS as u64;
    if args.plan_timeout_ms < min {
        anyhow::bail!(
            "--plan-timeout-ms must be at least {min} (the planner's budget and the reply margin)"
        );
    }
    let Some(session) = args.zenoh.open(vitastar_svc::shutdown_signal()).await? else {
        return Ok(ExitCode::SUCCESS);
    };
    let r = serve(session.clone(), args, vitastar_svc::shutdown_signal()).await;
    vitastar_svc::close(session).await;
    r
}

/// Runs on `session` until `shutdown` resolves.
pub async fn serve(
    session: Session,
    args: Args,
    shutdown: impl std::future::Future<Output = ()>,
) -> anyhow::Result<ExitCode> {
    let zerr = vitastar_svc::zerr;
    let plans = session
        .declare_subscriber(keys::robot_plan(&args.robot_id)?)
        .await
        .map_err(zerr)?;
    let goals = session
        .declare_subscriber(keys::robot_goal(&args.robot_id)?)
        .await
        .map_err(zerr)?;
    let changes = session
        .declare_subscriber(keys::map_changed(&args.map)?)
        .await
        .map_err(zerr)?;
    let cancels = session
        .declare_subscriber(keys::robot_cancel(&args.robot_id)?)
        .await
        .map_err(zerr)?;
    let _token = vitastar_svc::declare_alive(&session, keys::service::MOCK_ROBOT).await?;
    let start = args.start;
    let mut robot = Robot {
        session: session.clone(),
        pose: PoseMsg::new(start.x, start.y, start.yaw.unwrap_or(0.0)),
        task: Task::Idle,
        // Goal ids grow across restarts: start from the clock.
        next_goal_id: vitastar_proto::now_ns() / 1_000_000,
        pending: args.goals.iter().copied().collect(),
        failures: 0,
        newest_revision: None,
        speed: args.speed.unwrap_or_else(|| args.profile.speed()),
        args,
    };
    let period = Duration::from_secs_f64(1.0 / robot.args.rate);
    let mut tick = tokio::time::interval(period);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut last = Instant::now();
    let exit_when_done = robot.args.exit_when_done;
    info!(robot = %robot.args.robot_id, map = %robot.args.map, goals = robot.pending.len(), "mock robot up");
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            _ = tick.tick() => {
                let now = Instant::now();
                let dt = (now - last).as_secs_f64();
                last = now;
                robot.step(dt).await;
                robot.publish_pose().await;
                if matches!(robot.task, Task::Idle) {
                    if robot.pending.is_empty() {
                        if exit_when_done {
                            break;
                        }
                    } else {
                        robot.next_own_goal().await;
                    }
                }
            }
            s = plans.recv_async() => {
                let Ok(s) = s else { break };
                match decode_sample::<RobotPlan>(&s) {
                    Ok(p) => robot.on_plan(p).await,
                    Err(e) => warn!("bad robot plan: {e}"),
                }
            }
            s = changes.recv_async() => {
                let Ok(s) = s else { break };
                match decode_sample::<MapChanged>(&s) {
                    Ok(c) if c.id == robot.args.map => {
                        info!(map = %c.id, revision = c.revision, "map changed");
                        robot.newest_revision =
                            Some(robot.newest_revision.map_or(c.revision, |r| r.max(c.revision)));
                    }
                    Ok(c) => warn!(map = %vitastar_proto::limits::quote(&c.id), "change of another map on my map's key, ignored"),
                    Err(e) => warn!("bad map change: {e}"),
                }
            }
            s = cancels.recv_async() => {
                let Ok(s) = s else { break };
                match decode_sample::<RobotCancel>(&s) {
                    Ok(c) if c.robot_id == robot.args.robot_id => robot.on_cancel(c).await,
                    Ok(c) => warn!(robot = %c.robot_id, "stop for another robot on my key, ignored"),
                    Err(e) => warn!("bad robot stop: {e}"),
                }
            }
            s = goals.recv_async() => {
                let Ok(s) = s else { break };
                match decode_sample::<RobotGoal>(&s) {
                    Ok(g) if g.robot_id == robot.args.robot_id => robot.adopt(g).await,
                    Ok(g) => warn!(robot = %g.robot_id, "goal for another robot on my key, ignored"),
                    Err(e) => warn!("bad robot goal: {e}"),
                }
            }
        }
    }
    Ok(if robot.failures == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
