//! # astar-search
//!
//! The queryable `vitastar/plan` that users and robots ask, and the planner of robot goals.
//!
//! A query is `vitastar/plan?map=<id>;start=x,y[,yaw];goal=x,y[,yaw]
//! [;planner=vit|cnn|astar|dijkstra][;tolerance=<m>][;frame=<frame>]` (metres and radians in
//! the map frame), or a get on `vitastar/plan` whose payload is a [`PlanRequest`]. The reply is
//! a [`Plan`], or an error reply carrying an [`ErrorReply`] with a nav2-style code: bad
//! parameter, unknown map, start or goal outside the map or occupied, no valid path, a service
//! down, a timeout.
//!
//! - Cost models (`vitastar_proto::cost`): a request's `cost_model` (default: the map's own,
//!   binary on an occupancy map, costmap on a map stored as a costmap) and costmap parameters.
//!   Under the costmap model A* and Dijkstra search the costmap exactly
//!   (`vitastar_core::search::step_costs`), the guided planners (vit, cnn, wastar) run core's
//!   guided costmap search (`Mode::CostmapGuidedSteps`: their guidance, the costmap's step
//!   costs), and JPS is refused with `INVALID_PLANNER`. The costmap
//!   of each parameter set is built once per map revision and kept with the map (the last
//!   [`COSTMAPS_PER_MAP`]).
//! - Maps are fetched from map-ingest once per id and revision and cached (the `--map-cache`
//!   least recently used ones; an evicted map is fetched again when next asked for); a
//!   `vitastar/map/<id>/changed` announcement drops the cached copy and fetches the new one.
//! - Guided planners (`vit`, `cnn`) get their guidance from guidance-inference
//!   (`vitastar/guidance/<model>`); the map itself is never sent there (it travels by id and
//!   revision). The last `--guidance-cache` guidance maps are kept, so a repeated query costs
//!   no transfer. With `--fallback-astar`, a query whose guidance cannot be had is planned with
//!   plain A* and its plan says why (`Plan::fallback`).
//! - Bounded work: at most `--max-concurrent` queries and goals are in flight; more are
//!   answered `BUSY` at once. The planning work (map conversion and inflation, the goal
//!   tolerance search, the search) runs on the blocking pool, at most `--search-threads` at a
//!   time, each search with a [`Searcher`] from a per-map pool of at most that many. Once a
//!   burst is over (`--trim-after-ms` idle) the freed heap goes back to the system.
//! - Deadlines: a query has `--plan-timeout-ms`, or its own `timeout_ms` when shorter; the map
//!   fetch and the guidance get what is left of it (guidance-inference is told it too), and a
//!   query that runs out is answered `TIMEOUT` (`vitastar_proto::limits`, "Deadlines").
//! - Robots: the latest `vitastar/robot/<id>/pose` of every robot (at most [`MAX_ROBOTS`]) is
//!   kept, under the `<id>` of its key; a `vitastar/robot/<id>/goal` is planned from the
//!   goal's start (or that pose) and answered with a [`RobotPlan`] on
//!   `vitastar/robot/<id>/plan`. A pose or goal whose payload names another robot than its key
//!   is logged and dropped.

use std::collections::HashMap;
use std::future::Future;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tracing::{debug, info, warn};
use vitastar_core::costmap::Costmap;
use vitastar_core::plan::{PlanOptions, locate, plan_cells, resolve_goal};
use vitastar_core::search::StepCosts;
use vitastar_core::{Cell, Endpoint, GridOptions, Mode, PlanningMap, Pose2, Searcher};
use vitastar_proto::convert::plan_to_msg;
use vitastar_proto::limits::{
    DEFAULT_GUIDANCE_TIMEOUT_MS, DEFAULT_MAP_TIMEOUT_MS, DEFAULT_PLAN_BUDGET_MS, MAX_TIMEOUT_MS,
};
use vitastar_proto::{
    CellMsg, CostmapParams, ErrorCode, ErrorReply, GuidanceReplyRef, GuidanceRequest, MapChanged,
    MapLayer, MapMsg, Plan, PlanRequest, PlanTimings, Planner, PoseSpec, RobotGoal, RobotPlan,
    RobotPose, decode, encode, keys,
};
use vitastar_svc::args::SearchArgs;
use vitastar_svc::zenoh::{Session, bytes::ZBytes, query::Query};
use vitastar_svc::{reply, subscribe};

use vitastar_svc::lru::Lru;

/// Cores of this machine (1 when unknown): the default of `--search-threads`.
pub fn default_search_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The default of `--max-concurrent`: four queries in flight per core (a query waits for its
/// map and guidance most of its time), at least 8 and at most 256.
pub fn default_max_concurrent() -> usize {
    (4 * default_search_threads()).clamp(8, 256)
}

/// Most robots whose last pose is kept; the least recently heard one is forgotten first.
pub const MAX_ROBOTS: usize = 1024;

/// Costmaps (one per parameter set asked for) kept with each cached map; the least recently
/// used one is dropped first.
pub const COSTMAPS_PER_MAP: usize = 4;

/// astar-search: answers `vitastar/plan` queries and plans for robots' goals.
#[derive(clap::Parser, Debug, Clone)]
#[command(name = "astar-search", version, about)]
pub struct Args {
    #[command(flatten)]
    pub zenoh: vitastar_svc::ZenohArgs,
    #[command(flatten)]
    pub search: SearchArgs,
    /// Longest wait for map-ingest, milliseconds (also bounded by what is left of the plan's
    /// budget, --plan-timeout-ms).
    #[arg(long, default_value_t = DEFAULT_MAP_TIMEOUT_MS as u64, value_name = "MS", env = "VITASTAR_MAP_TIMEOUT_MS")]
    pub map_timeout_ms: u64,
    /// Longest wait for guidance-inference, milliseconds (also bounded by what is left of the
    /// plan's budget, --plan-timeout-ms).
    #[arg(long, default_value_t = DEFAULT_GUIDANCE_TIMEOUT_MS as u64, value_name = "MS", env = "VITASTAR_GUIDANCE_TIMEOUT_MS")]
    pub guidance_timeout_ms: u64,
    /// Budget of one plan query, milliseconds: map, guidance and search together; a query
    /// still unanswered then gets TIMEOUT. A request's own `timeout_ms` (or a robot goal's)
    /// lowers it. Robots must wait longer (vitastar_proto::limits, "Deadlines").
    #[arg(long, default_value_t = DEFAULT_PLAN_BUDGET_MS, value_name = "MS",
          value_parser = clap::value_parser!(u32).range(1..=MAX_TIMEOUT_MS as i64),
          env = "VITASTAR_PLAN_TIMEOUT_MS")]
    pub plan_timeout_ms: u32,
    /// Most plan queries and robot goals in flight at once (received, not yet answered); more
    /// are answered BUSY (256) at once, before any work. Default: 4 per core, 8..=256.
    #[arg(long, default_value_t = default_max_concurrent(), value_name = "N",
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..),
          env = "VITASTAR_MAX_CONCURRENT")]
    pub max_concurrent: usize,
    /// Threads for the planning work (map conversion and inflation, goal tolerance, search),
    /// off the async workers; also the most searchers kept per cached map. Default: the cores.
    #[arg(long, default_value_t = default_search_threads(), value_name = "N",
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..),
          env = "VITASTAR_SEARCH_THREADS")]
    pub search_threads: usize,
    /// Maps kept ready for planning (least recently used evicted first, fetched again when
    /// next asked for); each costs about 10 bytes a cell with its searchers (6 MB at 760²).
    #[arg(long, default_value_t = 8, value_name = "N",
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..),
          env = "VITASTAR_MAP_CACHE")]
    pub map_cache: usize,
    /// Number of guidance maps kept for repeated queries (least recently used evicted first;
    /// each 2 bytes a cell: 1.2 MB at 760²; 0 = none).
    #[arg(
        long,
        default_value_t = 8,
        value_name = "N",
        env = "VITASTAR_GUIDANCE_CACHE"
    )]
    pub guidance_cache: usize,
    /// When the guidance of a learned planner (vit, cnn) cannot be had (guidance-inference
    /// down, timed out, failed), plan with plain A* instead of failing: the plan's `planner`
    /// is then `astar` and its `fallback` says why. Off by default: such queries fail.
    #[arg(long, env = "VITASTAR_FALLBACK_ASTAR")]
    pub fallback_astar: bool,
    /// Give freed heap memory back to the system once no query has been in flight for this
    /// long after a burst, milliseconds (glibc `malloc_trim`; 0 = never).
    #[arg(
        long,
        default_value_t = 1000,
        value_name = "MS",
        env = "VITASTAR_TRIM_AFTER_MS"
    )]
    pub trim_after_ms: u64,
}

impl Default for Args {
    fn default() -> Self {
        use clap::Parser;
        Args::parse_from(["astar-search"])
    }
}

/// A map ready for planning, with a pool of searchers over it.
struct CachedMap {
    id: String,
    revision: u64,
    frame_id: String,
    /// What the map's cells hold.
    layer: MapLayer,
    /// The binary grid (thresholded, grown by `--inflation-radius`).
    map: PlanningMap,
    /// At most `--search-threads` searchers, reused across queries.
    searchers: Mutex<Vec<Searcher>>,
    /// The map as map-ingest sent it, for the costmaps of the costmap model.
    msg: Arc<MapMsg>,
    /// The costmaps of the last [`COSTMAPS_PER_MAP`] parameter sets, most recent last.
    costmaps: Mutex<Vec<(CostmapParams, Arc<CostmapReady>)>>,
}

/// A map's costmap under one parameter set, ready for planning.
struct CostmapReady {
    costmap: Costmap,
    step_costs: StepCosts,
    /// The cells the step costs can enter.
    planning: PlanningMap,
    searchers: Mutex<Vec<Searcher>>,
}

type GuidanceKey = (String, u64, Planner, CellMsg, CellMsg);

struct State {
    session: Session,
    args: Args,
    grid: GridOptions,
    /// At most `--map-cache` maps.
    maps: Mutex<Lru<String, Arc<CachedMap>>>,
    /// One fetch at a time per map id; an entry lives while a fetch of its map is running or
    /// waited for, so there are at most `--max-concurrent` (plus map changes being fetched).
    fetch_locks: Mutex<HashMap<String, Arc<tokio::sync::Mutex<()>>>>,
    /// At most `--guidance-cache` guidance maps.
    guidance: Mutex<Lru<GuidanceKey, Arc<Vec<u16>>>>,
    /// The last pose of at most [`MAX_ROBOTS`] robots.
    poses: Mutex<Lru<String, RobotPose>>,
    /// Queries and goals admitted and not yet answered (at most `--max-concurrent`).
    in_flight: AtomicUsize,
    /// Counts admissions, so an idle trim knows whether a query came in meanwhile.
    admitted: AtomicU64,
    /// One permit per `--search-threads`: planning work holds one while it runs.
    cpu: Arc<tokio::sync::Semaphore>,
}

/// Runs the service until SIGINT/SIGTERM.
pub async fn run(args: Args) -> anyhow::Result<()> {
    let Some(session) = args.zenoh.open(vitastar_svc::shutdown_signal()).await? else {
        return Ok(());
    };
    let r = serve(session.clone(), args, vitastar_svc::shutdown_signal()).await;
    vitastar_svc::close(session).await;
    r
}

/// Serves on `session` until `shutdown` resolves.
pub async fn serve(
    session: Session,
    args: Args,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<()> {
    let zerr = vitastar_svc::zerr;
    args.search.validate()?;
    // The same bounds as a request's (proto::limits).
    if !vitastar_proto::limits::tolerance_ok(args.search.tolerance) {
        anyhow::bail!(
            "--tolerance must be metres in 0..={}",
            vitastar_proto::limits::MAX_TOLERANCE_M
        );
    }
    vitastar_proto::limits::check_grid_options(&args.search.grid.options().into())
        .map_err(|e| anyhow::anyhow!("{}", e.message))?;
    let state = Arc::new(State {
        session: session.clone(),
        grid: args.search.grid.options(),
        maps: Mutex::new(Lru::new(args.map_cache.max(1))),
        fetch_locks: Mutex::default(),
        guidance: Mutex::new(Lru::new(args.guidance_cache)),
        poses: Mutex::new(Lru::new(MAX_ROBOTS)),
        in_flight: AtomicUsize::new(0),
        admitted: AtomicU64::new(0),
        cpu: Arc::new(tokio::sync::Semaphore::new(args.search_threads.max(1))),
        args,
    });
    info!(
        max_concurrent = state.args.max_concurrent,
        search_threads = state.args.search_threads,
        map_cache = state.args.map_cache,
        plan_timeout_ms = state.args.plan_timeout_ms,
        fallback_astar = state.args.fallback_astar,
        "astar-search limits"
    );
    // Queries, map changes and goals are each handled in a task of their own, spawned from the
    // callback (on Zenoh's receiving thread): no hand-over through a loop on their way in.
    let rt = tokio::runtime::Handle::current();
    let plan_q = {
        let (state, rt) = (state.clone(), rt.clone());
        session
            .declare_queryable(keys::PLAN)
            .callback(move |q| {
                let received = Instant::now();
                let state = state.clone();
                // Past the bound a query is answered BUSY at once: no work, no queueing.
                let Some(admitted) = admit(&state) else {
                    let e = busy(&state);
                    rt.spawn(async move { reply::error(&q, &e).await });
                    return;
                };
                rt.spawn(async move {
                    answer(&state, q, received).await;
                    drop(admitted);
                });
            })
            .await
            .map_err(zerr)?
    };
    let changes = {
        let (state, rt) = (state.clone(), rt.clone());
        subscribe::watch_map_changes(&session, move |c| {
            let state = state.clone();
            rt.spawn(async move { on_map_changed(&state, c).await });
        })
        .await?
    };
    let poses = {
        let state = state.clone();
        subscribe::subscribe(&session, keys::ROBOT_POSE_ANY, move |key, p: RobotPose| {
            if let Some(robot) = pose_robot(key, &p) {
                state.poses.lock().unwrap().insert(robot, p);
            }
        })
        .await?
    };
    let goals = {
        let state = state.clone();
        subscribe::subscribe(&session, keys::ROBOT_GOAL_ANY, move |key, g: RobotGoal| {
            let received = Instant::now();
            let (state, key) = (state.clone(), key.to_string());
            rt.spawn(async move { on_goal(&state, &key, g, received).await });
        })
        .await?
    };
    let _token = vitastar_svc::declare_alive(&session, keys::service::ASTAR_SEARCH).await?;
    info!("astar-search serving {}", keys::PLAN);
    shutdown.await;
    drop((plan_q, changes, poses, goals));
    info!("astar-search stopped");
    Ok(())
}

/// A query counted as in flight until dropped; the last one out of a burst schedules the
/// idle trim.
struct Admitted(Arc<State>);

/// Admits one more query, or `None` when `--max-concurrent` are in flight.
fn admit(state: &Arc<State>) -> Option<Admitted> {
    let max = state.args.max_concurrent;
    if state.in_flight.fetch_add(1, Ordering::SeqCst) >= max {
        state.in_flight.fetch_sub(1, Ordering::SeqCst);
        return None;
    }
    state.admitted.fetch_add(1, Ordering::SeqCst);
    Some(Admitted(state.clone()))
}

impl Drop for Admitted {
    fn drop(&mut self) {
        if self.0.in_flight.fetch_sub(1, Ordering::SeqCst) == 1 {
            schedule_trim(&self.0);
        }
    }
}

fn busy(state: &State) -> ErrorReply {
    let max = state.args.max_concurrent;
    warn!("{max} queries in flight, one refused BUSY");
    ErrorReply::new(
        ErrorCode::Busy,
        format!(
            "astar-search is busy: {max} queries in flight (--max-concurrent), try again later"
        ),
    )
}

/// After `--trim-after-ms` with no query in flight and none admitted meanwhile, hands the
/// heap memory freed by the burst back to the system (the memory policy of main.rs keeps it
/// otherwise: `vitastar_svc::alloc::keep_heap_memory`).
fn schedule_trim(state: &Arc<State>) {
    let after = state.args.trim_after_ms;
    let Ok(rt) = tokio::runtime::Handle::try_current() else {
        return;
    };
    if after == 0 {
        return;
    }
    let (state, seen) = (state.clone(), state.admitted.load(Ordering::SeqCst));
    rt.spawn(async move {
        tokio::time::sleep(Duration::from_millis(after)).await;
        if state.in_flight.load(Ordering::SeqCst) == 0
            && state.admitted.load(Ordering::SeqCst) == seen
        {
            let t = Instant::now();
            let released = tokio::task::spawn_blocking(trim_heap)
                .await
                .unwrap_or(false);
            debug!(
                released,
                ms = t.elapsed().as_secs_f64() * 1e3,
                "idle: heap trimmed"
            );
        }
    });
}

/// glibc `malloc_trim(0)`: frees the unused memory of every arena; false where there is no
/// glibc or nothing was released.
fn trim_heap() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: malloc_trim only returns free heap pages to the system; it takes no pointers.
        unsafe { libc::malloc_trim(0) == 1 }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

/// When a plan must be answered by: its budget from the moment it was received.
#[derive(Clone, Copy, Debug)]
struct Deadline {
    at: Instant,
    budget_ms: u32,
}

impl Deadline {
    /// `--plan-timeout-ms`, or the request's own budget when that is shorter.
    fn new(state: &State, received: Instant, requested_ms: Option<u32>) -> Self {
        let budget_ms = requested_ms.map_or(state.args.plan_timeout_ms, |r| {
            r.min(state.args.plan_timeout_ms)
        });
        Self {
            at: received + Duration::from_millis(budget_ms as u64),
            budget_ms,
        }
    }

    /// What is left, or TIMEOUT naming the step that found it spent.
    fn left(&self, step: &str) -> Result<Duration, ErrorReply> {
        let left = self.at.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(ErrorReply::new(
                ErrorCode::Timeout,
                format!("the plan's budget of {} ms ran out {step}", self.budget_ms),
            ));
        }
        Ok(left)
    }
}

/// Runs planning work on the blocking pool, holding one of the `--search-threads` permits
/// (waited for until the deadline): never on the async workers.
async fn cpu<R: Send + 'static>(
    state: &State,
    deadline: Deadline,
    what: &str,
    work: impl FnOnce() -> R + Send + 'static,
) -> Result<R, ErrorReply> {
    let wait = deadline.left(&format!("before the {what}"))?;
    let permit = tokio::time::timeout(wait, state.cpu.clone().acquire_owned())
        .await
        .map_err(|_| {
            ErrorReply::new(
                ErrorCode::Timeout,
                format!(
                    "the plan's budget of {} ms ran out waiting for a search thread",
                    deadline.budget_ms
                ),
            )
        })?
        .map_err(|_| ErrorReply::new(ErrorCode::Unknown, "shutting down"))?;
    tokio::task::spawn_blocking(move || {
        let _permit = permit;
        work()
    })
    .await
    .map_err(|e| ErrorReply::new(ErrorCode::Unknown, format!("{what} task failed: {e}")))
}

async fn answer(state: &State, q: Query, received: Instant) {
    let req = match reply::payload_of::<PlanRequest>(&q) {
        Err(e) => Err(e),
        Ok(Some(p)) if !p.is_empty() => decode::<PlanRequest>(&p)
            .map_err(ErrorReply::from)
            .and_then(|r| {
                r.validate()?;
                Ok(r)
            }),
        Ok(_) => PlanRequest::from_params(q.parameters().as_str()).map_err(ErrorReply::from),
    };
    let result = match req {
        Ok(req) => {
            let deadline = Deadline::new(state, received, req.timeout_ms);
            plan(state, &req, deadline).await
        }
        Err(e) => Err(e),
    };
    reply::result(&q, &result).await;
}

/// Plans one request: map (cached), guidance (for guided planners), search, within `deadline`.
async fn plan(state: &State, req: &PlanRequest, deadline: Deadline) -> Result<Plan, ErrorReply> {
    let t0 = Instant::now();
    let map = get_map(state, &req.map_id, deadline).await?;
    let map_ms = ms(t0.elapsed());
    if let Some(frame) = &req.frame_id
        && frame != &map.frame_id
    {
        return Err(ErrorReply::new(
            ErrorCode::TfError,
            format!(
                "poses are in frame `{frame}` but map `{}` is in `{}`",
                map.id, map.frame_id
            ),
        ));
    }
    let (cost_model, params) = req.resolve_cost(map.layer.own_cost_model());
    if let Some(e) = req.planner.refuses(cost_model) {
        return Err(e);
    }
    let costmap = match params {
        Some(p) => Some(get_costmap(state, &map, p, deadline).await?),
        None => None,
    };
    let start_pose = Pose2::new(req.start.x, req.start.y, req.start.yaw.unwrap_or(0.0));
    let goal_pose = Pose2::new(req.goal.x, req.goal.y, req.goal.yaw.unwrap_or(0.0));
    let info = &map.map.info;
    let start = locate(info, Endpoint::Start, start_pose).map_err(ErrorReply::from)?;
    let goal = locate(info, Endpoint::Goal, goal_pose).map_err(ErrorReply::from)?;
    let opts = PlanOptions {
        tolerance_m: req.tolerance_m.unwrap_or(state.args.search.tolerance),
        ..state.args.search.plan_options()
    };
    // Check the ends before asking for guidance: a blocked start or goal costs no inference.
    // The goal's tolerance search (up to 5 m of cells) runs off the async workers too.
    let (checked, checked_costmap) = (map.clone(), costmap.clone());
    let goal_cell = cpu(state, deadline, "end check", move || {
        let planning = checked_costmap
            .as_ref()
            .map_or(&checked.map, |c| &c.planning);
        planning.grid.check_endpoint(Endpoint::Start, start)?;
        resolve_goal(planning, goal, opts.tolerance_m).map(|(c, _)| c)
    })
    .await?
    .map_err(ErrorReply::from)?;
    let t1 = Instant::now();
    let mut planner = req.planner;
    let mut fallback = None;
    let (guidance, inference_ms) = if req.planner.is_guided() {
        match get_guidance(state, &map, req.planner, start, goal_cell, deadline).await {
            Ok((g, inference_ms)) => (Some(g), inference_ms),
            // The requester's budget is spent: no plan of any kind is still wanted.
            Err(e) if state.args.fallback_astar && deadline.left("").is_ok() => {
                warn!(
                    map = %map.id,
                    "{} guidance failed: {e}; planning with plain A* instead (--fallback-astar)",
                    req.planner
                );
                fallback = Some(format!("{} guidance failed: {e}", req.planner));
                planner = Planner::Astar;
                (None, 0.0)
            }
            Err(e) => return Err(e),
        }
    } else {
        (None, 0.0)
    };
    let guidance_ms = if guidance.is_some() || fallback.is_some() {
        ms(t1.elapsed())
    } else {
        0.0
    };
    let alpha = state
        .args
        .search
        .alpha
        .resolve(map.map.grid.width, map.map.grid.height);
    let guided = guidance.is_some() || planner == Planner::Wastar;
    let guided_alpha = guided.then_some(alpha);
    let wastar_step = vitastar_core::cost::to_u16(state.args.search.wastar_guidance);
    let pool_max = state.args.search_threads.max(1);
    let goal_spec = req.goal;
    let searched = map.clone();
    let out = cpu(state, deadline, "search", move || {
        let (planning, searchers) = match &costmap {
            Some(c) => (&c.planning, &c.searchers),
            None => (&searched.map, &searched.searchers),
        };
        let mut searcher = searchers
            .lock()
            .unwrap()
            .pop()
            .unwrap_or_else(|| Searcher::new(&planning.grid));
        let constant;
        let mode = match (&guidance, planner, costmap.as_deref()) {
            // The learned planners and wastar on a costmap: core's guided costmap search.
            (Some(g), _, Some(c)) => Mode::CostmapGuidedSteps {
                steps: g.as_slice(),
                alpha,
                costs: c.costmap.costs(),
                step_costs: &c.step_costs,
            },
            (None, Planner::Wastar, Some(c)) => {
                constant = vec![wastar_step; planning.grid.len()];
                Mode::CostmapGuidedSteps {
                    steps: constant.as_slice(),
                    alpha,
                    costs: c.costmap.costs(),
                    step_costs: &c.step_costs,
                }
            }
            (None, _, Some(c)) => {
                let (costs, step_costs) = (c.costmap.costs(), &c.step_costs);
                if planner == Planner::Dijkstra {
                    Mode::CostmapDijkstra { costs, step_costs }
                } else {
                    Mode::CostmapAStar { costs, step_costs }
                }
            }
            (Some(c), _, None) => Mode::GuidedSteps {
                steps: c.as_slice(),
                alpha,
            },
            (None, Planner::Wastar, None) => {
                constant = vec![wastar_step; searched.map.grid.len()];
                Mode::GuidedSteps {
                    steps: constant.as_slice(),
                    alpha,
                }
            }
            (None, _, None) => vitastar_proto::convert::exact_mode(planner),
        };
        let gp = goal_spec.yaw.map(|_| goal_pose);
        let r = plan_cells(planning, &mut searcher, start, goal, gp, mode, &opts);
        let mut pool = searchers.lock().unwrap();
        if pool.len() < pool_max {
            pool.push(searcher);
        }
        r
    })
    .await?
    .map_err(ErrorReply::from)?;
    let timings = PlanTimings {
        total_ms: ms(t0.elapsed()),
        map_ms,
        guidance_ms,
        inference_ms,
        search_ms: ms(out.search_time),
        shorten_ms: ms(out.shorten_time),
    };
    debug!(map = %map.id, %planner, alpha = guided_alpha, expansions = out.expansions, ?timings, "planned");
    let mut plan = plan_to_msg(
        &out,
        &map.id,
        map.revision,
        &map.frame_id,
        planner,
        start,
        timings,
        guided_alpha,
    );
    plan.fallback = fallback;
    plan.cost_model = cost_model;
    Ok(plan)
}

/// The costmap of `map` under `params`: kept with the map, or built (off the async workers)
/// and kept.
async fn get_costmap(
    state: &State,
    map: &Arc<CachedMap>,
    params: CostmapParams,
    deadline: Deadline,
) -> Result<Arc<CostmapReady>, ErrorReply> {
    {
        let mut kept = map.costmaps.lock().unwrap();
        if let Some(i) = kept.iter().position(|(p, _)| *p == params) {
            let entry = kept.remove(i);
            let ready = entry.1.clone();
            kept.push(entry);
            return Ok(ready);
        }
    }
    let (msg, grid) = (map.msg.clone(), state.grid);
    let ready = cpu(state, deadline, "costmap", move || {
        let (costmap, step_costs, planning) =
            vitastar_proto::convert::planning_costmap(&msg, &grid, &params)?;
        let searcher = Searcher::new(&planning.grid);
        Ok::<_, ErrorReply>(CostmapReady {
            costmap,
            step_costs,
            planning,
            searchers: Mutex::new(vec![searcher]),
        })
    })
    .await??;
    let ready = Arc::new(ready);
    info!(map = %map.id, revision = map.revision, ?params, "costmap built");
    let mut kept = map.costmaps.lock().unwrap();
    kept.retain(|(p, _)| *p != params);
    if kept.len() >= COSTMAPS_PER_MAP {
        kept.remove(0);
    }
    kept.push((params, ready.clone()));
    Ok(ready)
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Holds a map's fetch lock; when dropped, removes the lock from the table if no other query
/// holds or waits for it (so the table never grows with the distinct ids asked for).
struct FetchLock<'a> {
    state: &'a State,
    id: &'a str,
    lock: Option<Arc<tokio::sync::Mutex<()>>>,
}

impl Drop for FetchLock<'_> {
    fn drop(&mut self) {
        drop(self.lock.take());
        let mut locks = self.state.fetch_locks.lock().unwrap();
        if locks
            .get(self.id)
            .is_some_and(|l| Arc::strong_count(l) == 1)
        {
            locks.remove(self.id);
        }
    }
}

/// The map `id`, from the cache or fetched from map-ingest within `deadline`.
async fn get_map(
    state: &State,
    id: &str,
    deadline: Deadline,
) -> Result<Arc<CachedMap>, ErrorReply> {
    if let Some(m) = state.maps.lock().unwrap().get(&id.to_string()) {
        return Ok(m.clone());
    }
    let lock = state
        .fetch_locks
        .lock()
        .unwrap()
        .entry(id.to_string())
        .or_default()
        .clone();
    let held = FetchLock {
        state,
        id,
        lock: Some(lock.clone()),
    };
    let wait = deadline.left("before the map fetch")?;
    let guard = tokio::time::timeout(wait, lock.lock_owned())
        .await
        .map_err(|_| {
            ErrorReply::new(
                ErrorCode::Timeout,
                format!(
                    "the plan's budget of {} ms ran out waiting for map `{id}` to be fetched",
                    deadline.budget_ms
                ),
            )
        })?;
    if let Some(m) = state.maps.lock().unwrap().get(&id.to_string()) {
        return Ok(m.clone());
    }
    let m = Arc::new(fetch_map(state, id, deadline).await?);
    info!(map = %id, revision = m.revision, width = m.map.info.width, height = m.map.info.height, "map cached");
    let evicted = state.maps.lock().unwrap().insert(id.to_string(), m.clone());
    for e in evicted {
        if e.id != id {
            info!(map = %e.id, cache = state.args.map_cache, "map evicted from the cache (least recently used)");
        }
    }
    drop(guard);
    drop(held);
    Ok(m)
}

async fn fetch_map(state: &State, id: &str, deadline: Deadline) -> Result<CachedMap, ErrorReply> {
    let key = keys::map(id).map_err(|e| ErrorReply::new(ErrorCode::BadRequest, e.to_string()))?;
    let timeout = Duration::from_millis(state.args.map_timeout_ms)
        .min(deadline.left("before the map fetch")?);
    let bytes = query_once(&state.session, &key, None, timeout, "map-ingest").await?;
    let msg: MapMsg = decode(&bytes.to_bytes()).map_err(ErrorReply::from)?;
    let grid_opts = state.grid;
    // Thresholding, inflation (up to 5 m) and the searcher's tables: off the async workers.
    let (map, searcher, msg) = cpu(state, deadline, "map conversion", move || {
        let occ = msg.binary_occupancy().map_err(|e| ErrorReply::from(&e))?;
        let pm = PlanningMap::from_occupancy(&occ, &grid_opts).map_err(|e| ErrorReply::from(&e))?;
        let searcher = Searcher::new(&pm.grid);
        Ok::<_, ErrorReply>((pm, searcher, msg))
    })
    .await??;
    Ok(CachedMap {
        id: id.to_string(),
        revision: msg.revision,
        frame_id: msg.frame_id.clone(),
        layer: msg.layer,
        map,
        searchers: Mutex::new(vec![searcher]),
        msg: Arc::new(msg),
        costmaps: Mutex::default(),
    })
}
/// One get with one expected reply. No reply at all means the service is down; that is retried
/// once after a short pause (a just-reconnected queryable can miss the first query).
async fn query_once(
    session: &Session,
    key: &str,
    payload: Option<Vec<u8>>,
    timeout: Duration,
    service: &str,
) -> Result<ZBytes, ErrorReply> {
    let deadline = Instant::now() + timeout;
    for attempt in 0..2 {
        // One answer is expected: no consolidation, so the reply is handed over as it arrives
        // instead of being held until the query's final message.
        let mut get = session
            .get(key)
            .consolidation(vitastar_svc::zenoh::query::ConsolidationMode::None)
            .timeout(deadline.saturating_duration_since(Instant::now()));
        if let Some(p) = &payload {
            get = get.payload(p.clone()).encoding(reply::msgpack());
        }
        let replies = get
            .await
            .map_err(|e| ErrorReply::new(ErrorCode::Unknown, format!("query {key} failed: {e}")))?;
        if let Ok(r) = replies.recv_async().await {
            return match r.result() {
                // The payload itself (shared, not copied): a large reply is decoded in place.
                Ok(sample) => Ok(sample.payload().clone()),
                Err(err) => {
                    let bytes = err.payload().to_bytes();
                    Err(match decode::<ErrorReply>(&bytes) {
                        Ok(e) => e,
                        Err(_) => {
                            let text = String::from_utf8_lossy(&bytes).to_string();
                            if text.contains("Timeout") {
                                ErrorReply::new(
                                    ErrorCode::Timeout,
                                    format!("{service} did not answer {key} within {timeout:?}"),
                                )
                            } else {
                                ErrorReply::new(
                                    ErrorCode::Unknown,
                                    format!("{service} failed on {key}: {text}"),
                                )
                            }
                        }
                    })
                }
            };
        }
        if attempt == 0 && Instant::now() + Duration::from_millis(300) < deadline {
            tokio::time::sleep(Duration::from_millis(250)).await;
        }
    }
    if Instant::now() >= deadline {
        return Err(ErrorReply::new(
            ErrorCode::Timeout,
            format!("{service} did not answer {key} within {timeout:?}"),
        ));
    }
    Err(ErrorReply::new(
        ErrorCode::ServiceUnavailable,
        format!("no {service} answered {key} (is it running?)"),
    ))
}

async fn get_guidance(
    state: &State,
    map: &CachedMap,
    planner: Planner,
    start: Cell,
    goal: Cell,
    deadline: Deadline,
) -> Result<(Arc<Vec<u16>>, f64), ErrorReply> {
    let k: GuidanceKey = (
        map.id.clone(),
        map.revision,
        planner,
        start.into(),
        goal.into(),
    );
    if let Some(v) = state.guidance.lock().unwrap().get(&k) {
        return Ok((v.clone(), 0.0));
    }
    let key = keys::guidance(planner.as_str())
        .map_err(|e| ErrorReply::new(ErrorCode::InvalidPlanner, e.to_string()))?;
    let left = deadline.left("before asking for guidance")?;
    let mut req = GuidanceRequest::new(
        map.id.clone(),
        map.revision,
        state.grid.into(),
        start.into(),
        goal.into(),
    );
    // guidance-inference gets what is left of the budget, and drops the work past it.
    req.timeout_ms = Some((left.as_millis() as u32).clamp(1, MAX_TIMEOUT_MS));
    let payload = encode(&req).map_err(ErrorReply::from)?;
    let timeout = Duration::from_millis(state.args.guidance_timeout_ms).min(left);
    let t0 = std::time::Instant::now();
    let bytes = query_once(
        &state.session,
        &key,
        Some(payload),
        timeout,
        &format!("guidance-inference ({planner})"),
    )
    .await?;
    // Read in place: the cost steps are unpacked straight from the received payload.
    let payload = bytes.to_bytes();
    let rep = GuidanceReplyRef::decode(&payload).map_err(ErrorReply::from)?;
    if rep.map_id != map.id
        || rep.map_revision != map.revision
        || rep.width != map.map.info.width
        || rep.height != map.map.info.height
    {
        return Err(ErrorReply::new(
            ErrorCode::InferenceFailed,
            format!(
                "guidance is for map {} rev {} ({}x{}), expected {} rev {} ({}x{})",
                rep.map_id,
                rep.map_revision,
                rep.width,
                rep.height,
                map.id,
                map.revision,
                map.map.info.width,
                map.map.info.height
            ),
        ));
    }
    // Kept as cost-grid steps: the search reads them straight into its buffer.
    let values = Arc::new(rep.steps()?);
    // Where a guided query's time goes: the service's inference against the whole round trip
    // (request, inference, reply through the router, decoding).
    debug!(
        planner = %planner,
        inference_ms = rep.inference_ms,
        round_trip_ms = t0.elapsed().as_secs_f64() * 1e3,
        "guidance received"
    );
    state.guidance.lock().unwrap().insert(k, values.clone());
    Ok((values, rep.inference_ms))
}

async fn on_map_changed(state: &State, c: MapChanged) {
    let stale = state
        .maps
        .lock()
        .unwrap()
        .peek(&c.id)
        .is_some_and(|m| m.revision != c.revision);
    if !stale {
        return;
    }
    info!(map = %c.id, revision = c.revision, "map changed, fetching the new revision");
    state.maps.lock().unwrap().remove(&c.id);
    state.guidance.lock().unwrap().retain(|k, _| k.0 != c.id);
    let deadline = Deadline::new(state, Instant::now(), None);
    if let Err(e) = get_map(state, &c.id, deadline).await {
        warn!(map = %c.id, "cannot fetch the changed map: {e}");
    }
}

/// The robot a pose sample belongs to: the id in its key `vitastar/robot/<id>/pose`, never
/// the payload's. A pose whose payload names another robot, or that is not finite, is logged
/// and dropped (`None`).
fn pose_robot(key: &str, p: &RobotPose) -> Option<String> {
    let robot = keys::parse_robot_key(key)
        .inspect_err(|e| warn!("pose refused: {e}"))
        .ok()?
        .0;
    if p.robot_id != robot {
        warn!(
            %robot,
            claimed = %vitastar_proto::limits::quote(&p.robot_id),
            "pose refused: its payload names another robot than its key"
        );
        return None;
    }
    let q = p.pose;
    if !(q.x.is_finite() && q.y.is_finite() && q.yaw.is_finite()) {
        warn!(%robot, pose = ?q, "pose refused: not finite");
        return None;
    }
    Some(robot.to_string())
}

async fn on_goal(state: &Arc<State>, key: &str, g: RobotGoal, received: Instant) {
    let robot = match keys::parse_robot_key(key) {
        Ok((id, _)) => id.to_string(),
        Err(e) => {
            warn!("goal refused: {e}");
            return;
        }
    };
    // A goal is planned for the robot of its key only: one whose payload names another robot
    // is dropped (no plan is published for either).
    if g.robot_id != robot {
        warn!(
            %robot,
            claimed = %vitastar_proto::limits::quote(&g.robot_id),
            goal_id = g.goal_id,
            "goal refused: its payload names another robot than its key"
        );
        return;
    }
    info!(%robot, goal_id = g.goal_id, map = %g.map_id, "robot goal");
    let admitted = admit(state);
    let result = async {
        if admitted.is_none() {
            return Err(busy(state));
        }
        let start = match g.start {
            Some(s) => s,
            None => {
                let pose = state.poses.lock().unwrap().get(&robot).map(|p| p.pose);
                let p = pose.ok_or_else(|| {
                    ErrorReply::new(
                        ErrorCode::TfError,
                        format!("no pose of robot `{robot}` known and the goal gives no start"),
                    )
                })?;
                PoseSpec::new(p.x, p.y, Some(p.yaw))
            }
        };
        let mut req = PlanRequest::new(g.map_id.clone(), start, g.goal, g.planner);
        req.tolerance_m = g.tolerance_m;
        req.frame_id = Some(g.frame_id.clone());
        req.timeout_ms = g.timeout_ms;
        req.cost_model = g.cost_model;
        req.costmap = g.costmap;
        req.validate()?;
        plan(state, &req, Deadline::new(state, received, g.timeout_ms)).await
    }
    .await;
    let msg = match result {
        Ok(p) => RobotPlan::ok(&robot, g.goal_id, p),
        Err(e) => {
            warn!(%robot, goal_id = g.goal_id, "robot goal failed: {e}");
            RobotPlan::err(&robot, g.goal_id, e)
        }
    };
    if let Ok(key) = keys::robot_plan(&robot) {
        reply::publish(&state.session, &key, &msg).await;
    }
    drop(admitted);
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    /// The deployment configures the service by environment: every variable its file sets must
    /// be the variable of a flag.
    #[test]
    fn every_variable_of_the_deployment_file_is_a_flag() {
        let file = include_str!("../../../deploy/config/astar-search.env");
        let cmd = super::Args::command();
        let flags: Vec<String> = cmd
            .get_arguments()
            .filter_map(|a| a.get_env())
            .map(|e| e.to_string_lossy().into_owned())
            .collect();
        let set: Vec<&str> = file
            .lines()
            .filter_map(|l| l.split_once('=').map(|(k, _)| k.trim()))
            .filter(|k| k.starts_with("VITASTAR_"))
            .collect();
        assert!(set.len() >= 7, "{set:?}");
        for var in set {
            assert!(
                flags.iter().any(|f| f == var),
                "{var} is no flag's variable"
            );
        }
    }
}
