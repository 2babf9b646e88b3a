//! # astar-search
//!
//! The queryable `vitastar/plan` that users and robots ask, and the planner of robot goals.
//!
//! A query is `vitastar/plan?map=<id>;start=x,y[,yaw];goal=x,y[,yaw][;planner=vit|cnn|astar]
//! [;tolerance=<m>][;frame=<frame>]` (metres and radians in the map frame), or a get on
//! `vitastar/plan` whose payload is a [`PlanRequest`]. The reply is a [`Plan`], or an error
//! reply carrying an [`ErrorReply`] with a nav2-style code: bad parameter, unknown map, start or
//! goal outside the map or occupied, no valid path, a service down, a timeout.
//!
//! - Maps are fetched from map-ingest once per id and revision and cached; a
//!   `vitastar/map/<id>/changed` announcement drops the cached copy and fetches the new one.
//! - Guided planners (`vit`, `cnn`) get their guidance from guidance-inference
//!   (`vitastar/guidance/<model>`); the map itself is never sent there (it travels by id and
//!   revision). The last guidance maps are cached, so a repeated query costs no transfer.
//! - Searches run on the blocking thread pool, each with a [`Searcher`] taken from a per-map
//!   pool, so concurrent queries run in parallel.
//! - Robots: the latest `vitastar/robot/<id>/pose` of every robot is kept; a
//!   `vitastar/robot/<id>/goal` is planned from the goal's start (or that pose) and answered
//!   with a [`RobotPlan`] on `vitastar/robot/<id>/plan`.

use std::collections::{HashMap, VecDeque};
use std::future::Future;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tracing::{debug, info, warn};
use vitastar_core::plan::{PlanOptions, locate, plan_cells, resolve_goal};
use vitastar_core::search::Alpha;
use vitastar_core::{Cell, Endpoint, GridOptions, Mode, PlanningMap, Pose2, Searcher};
use vitastar_proto::convert::plan_to_msg;
use vitastar_proto::{
    CellMsg, ErrorCode, ErrorReply, GuidanceReplyRef, GuidanceRequest, MapChanged, MapMsg, Plan,
    PlanRequest, PlanTimings, Planner, PoseSpec, RobotGoal, RobotPlan, RobotPose, decode, encode,
    keys,
};
use vitastar_svc::reply;
use vitastar_svc::zenoh::{Session, bytes::ZBytes, qos::CongestionControl, query::Query};

/// astar-search: answers `vitastar/plan` queries and plans for robots' goals.
#[derive(clap::Parser, Debug, Clone)]
#[command(name = "astar-search", version, about)]
pub struct Args {
    #[command(flatten)]
    pub zenoh: vitastar_svc::ZenohArgs,
    /// Goal tolerance in metres used when a query gives none: an occupied goal moves to the
    /// nearest free cell within it (nav2's `tolerance`).
    #[arg(long, default_value_t = 0.0, env = "VITASTAR_TOLERANCE")]
    pub tolerance: f64,
    /// Occupancy threshold in percent: a known cell with occupancy >= threshold is an obstacle.
    #[arg(long, default_value_t = 65.0, env = "VITASTAR_THRESHOLD")]
    pub threshold: f64,
    /// Treat unknown cells as free.
    #[arg(long, env = "VITASTAR_ALLOW_UNKNOWN")]
    pub allow_unknown: bool,
    /// Grow obstacles by this radius, metres (the robot's footprint radius).
    #[arg(long, default_value_t = 0.0, env = "VITASTAR_INFLATION_RADIUS")]
    pub inflation_radius: f64,
    /// Weight α of g in the guided search key (Neural A*'s g_ratio): `auto` or a number in
    /// [0, 1]. `auto` takes 0.2 on maps whose larger side is at most 112 cells, 0.5 from 128
    /// cells on, log-linear in between (vitastar_core::search::alpha).
    #[arg(
        long,
        default_value = "auto",
        value_name = "auto|A",
        env = "VITASTAR_ALPHA"
    )]
    pub alpha: Alpha,
    /// Stop a search after this many expansions (answered with TIMEOUT). Default: no limit.
    #[arg(long, env = "VITASTAR_MAX_EXPANSIONS")]
    pub max_expansions: Option<usize>,
    /// Lookahead of the path shortening after the search, in path cells (0 = off): stretches of
    /// the found path are replaced by octile-shortest ones through free cells; optimal A* paths
    /// are left as they are.
    #[arg(long, default_value_t = vitastar_core::search::shorten::DEFAULT_WINDOW, env = "VITASTAR_SHORTEN_WINDOW")]
    pub shorten_window: usize,
    /// How long to wait for map-ingest, milliseconds.
    #[arg(long, default_value_t = 3000, env = "VITASTAR_MAP_TIMEOUT_MS")]
    pub map_timeout_ms: u64,
    /// How long to wait for guidance-inference, milliseconds.
    #[arg(long, default_value_t = 10000, env = "VITASTAR_GUIDANCE_TIMEOUT_MS")]
    pub guidance_timeout_ms: u64,
    /// Number of guidance maps kept for repeated queries (each 2 bytes a cell: 1.2 MB at 760²).
    #[arg(long, default_value_t = 8, env = "VITASTAR_GUIDANCE_CACHE")]
    pub guidance_cache: usize,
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
    map: PlanningMap,
    searchers: Mutex<Vec<Searcher>>,
}

type GuidanceKey = (String, u64, Planner, CellMsg, CellMsg);

struct State {
    session: Session,
    args: Args,
    grid: GridOptions,
    maps: Mutex<HashMap<String, Arc<CachedMap>>>,
    /// One fetch at a time per map id.
    fetch_locks: Mutex<HashMap<String, Arc<tokio::sync::Mutex<()>>>>,
    guidance: Mutex<VecDeque<(GuidanceKey, Arc<Vec<u16>>)>>,
    poses: Mutex<HashMap<String, RobotPose>>,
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
    let grid = GridOptions {
        threshold: args.threshold,
        allow_unknown: args.allow_unknown,
        inflation_radius_m: args.inflation_radius,
    };
    if let Alpha::Fixed(a) = args.alpha {
        Alpha::fixed(a).map_err(|e| anyhow::anyhow!("--alpha: {e}"))?;
    }
    if !(args.tolerance.is_finite() && args.tolerance >= 0.0) {
        anyhow::bail!("--tolerance must be metres >= 0, got {}", args.tolerance);
    }
    let state = Arc::new(State {
        session: session.clone(),
        args,
        grid,
        maps: Mutex::default(),
        fetch_locks: Mutex::default(),
        guidance: Mutex::default(),
        poses: Mutex::default(),
    });
    // Each query is answered in a task of its own, spawned from the queryable's callback (on
    // Zenoh's receiving thread): no hand-over through this loop on a query's way in.
    let plan_q = {
        let st = state.clone();
        let rt = tokio::runtime::Handle::current();
        session
            .declare_queryable(keys::PLAN)
            .callback(move |q| {
                let st = st.clone();
                rt.spawn(async move { answer(&st, q).await });
            })
            .await
            .map_err(zerr)?
    };
    let changed = session
        .declare_subscriber(keys::MAP_CHANGED_ANY)
        .await
        .map_err(zerr)?;
    let poses = session
        .declare_subscriber(keys::ROBOT_POSE_ANY)
        .await
        .map_err(zerr)?;
    let goals = session
        .declare_subscriber(keys::ROBOT_GOAL_ANY)
        .await
        .map_err(zerr)?;
    let _token = vitastar_svc::declare_alive(&session, keys::service::ASTAR_SEARCH).await?;
    info!("astar-search serving {}", keys::PLAN);
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            s = changed.recv_async() => {
                let Ok(s) = s else { break };
                match decode::<MapChanged>(&s.payload().to_bytes()) {
                    Ok(c) => {
                        let st = state.clone();
                        tokio::spawn(async move { on_map_changed(&st, c).await });
                    }
                    Err(e) => warn!(key = %s.key_expr(), "bad map change announcement: {e}"),
                }
            }
            s = poses.recv_async() => {
                let Ok(s) = s else { break };
                match decode::<RobotPose>(&s.payload().to_bytes()) {
                    Ok(p) => { state.poses.lock().unwrap().insert(p.robot_id.clone(), p); }
                    Err(e) => warn!(key = %s.key_expr(), "bad robot pose: {e}"),
                }
            }
            s = goals.recv_async() => {
                let Ok(s) = s else { break };
                let key = s.key_expr().to_string();
                match decode::<RobotGoal>(&s.payload().to_bytes()) {
                    Ok(g) => {
                        let st = state.clone();
                        tokio::spawn(async move { on_goal(&st, &key, g).await });
                    }
                    Err(e) => warn!(%key, "bad robot goal: {e}"),
                }
            }
        }
    }
    drop(plan_q);
    info!("astar-search stopped");
    Ok(())
}

async fn answer(st: &State, q: Query) {
    let req = match reply::payload(&q) {
        Some(p) if !p.is_empty() => decode::<PlanRequest>(&p)
            .map_err(ErrorReply::from)
            .and_then(|r| {
                r.validate()?;
                Ok(r)
            }),
        _ => PlanRequest::from_params(q.parameters().as_str()).map_err(ErrorReply::from),
    };
    let result = match req {
        Ok(req) => plan(st, &req).await,
        Err(e) => Err(e),
    };
    match result {
        Ok(plan) => reply::ok(&q, &plan).await,
        Err(e) => reply::err(&q, &e).await,
    }
}

/// Plans one request: map (cached), guidance (for guided planners), search.
async fn plan(st: &State, req: &PlanRequest) -> Result<Plan, ErrorReply> {
    let t0 = Instant::now();
    let map = get_map(st, &req.map_id).await?;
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
    let start_pose = Pose2::new(req.start.x, req.start.y, req.start.yaw.unwrap_or(0.0));
    let goal_pose = Pose2::new(req.goal.x, req.goal.y, req.goal.yaw.unwrap_or(0.0));
    let info = &map.map.info;
    let start = locate(info, Endpoint::Start, start_pose).map_err(ErrorReply::from)?;
    let goal = locate(info, Endpoint::Goal, goal_pose).map_err(ErrorReply::from)?;
    let tolerance_m = req.tolerance_m.unwrap_or(st.args.tolerance);
    let opts = PlanOptions {
        tolerance_m,
        max_expansions: st.args.max_expansions,
        shorten_window: st.args.shorten_window,
    };
    // Check the ends before asking for guidance: a blocked start or goal costs no inference.
    if !map.map.grid.is_free(start) {
        return Err(ErrorReply::from(vitastar_core::PlanError::Occupied {
            which: Endpoint::Start,
            cell: start,
        }));
    }
    let (goal_cell, _) = resolve_goal(&map.map, goal, tolerance_m).map_err(ErrorReply::from)?;
    let t1 = Instant::now();
    let (guidance, inference_ms) = if req.planner.is_guided() {
        let (g, inference_ms) = get_guidance(st, &map, req.planner, start, goal_cell).await?;
        (Some(g), inference_ms)
    } else {
        (None, 0.0)
    };
    let guidance_ms = if guidance.is_some() {
        ms(t1.elapsed())
    } else {
        0.0
    };
    let alpha = st
        .args
        .alpha
        .resolve(map.map.grid.width, map.map.grid.height);
    let guided_alpha = guidance.as_ref().map(|_| alpha);
    let goal_spec = req.goal;
    let map2 = map.clone();
    let out = vitastar_svc::run_blocking(move || {
        let mut searcher = map2
            .searchers
            .lock()
            .unwrap()
            .pop()
            .unwrap_or_else(|| Searcher::new(&map2.map.grid));
        let mode = match &guidance {
            Some(c) => Mode::GuidedSteps {
                steps: c.as_slice(),
                alpha,
            },
            None => Mode::AStar,
        };
        let gp = goal_spec.yaw.map(|_| goal_pose);
        let r = plan_cells(&map2.map, &mut searcher, start, goal, gp, mode, &opts);
        map2.searchers.lock().unwrap().push(searcher);
        r
    })
    .await
    .map_err(|e| ErrorReply::new(ErrorCode::Unknown, format!("search task failed: {e}")))?
    .map_err(ErrorReply::from)?;
    let timings = PlanTimings {
        total_ms: ms(t0.elapsed()),
        map_ms,
        guidance_ms,
        inference_ms,
        search_ms: ms(out.search_time),
        shorten_ms: ms(out.shorten_time),
    };
    debug!(map = %map.id, planner = %req.planner, alpha = guided_alpha, expansions = out.expansions, ?timings, "planned");
    Ok(plan_to_msg(
        &out,
        &map.id,
        map.revision,
        &map.frame_id,
        req.planner,
        start,
        timings,
        guided_alpha,
    ))
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// The map `id`, from the cache or fetched from map-ingest.
async fn get_map(st: &State, id: &str) -> Result<Arc<CachedMap>, ErrorReply> {
    if let Some(m) = st.maps.lock().unwrap().get(id) {
        return Ok(m.clone());
    }
    let lock = st
        .fetch_locks
        .lock()
        .unwrap()
        .entry(id.to_string())
        .or_default()
        .clone();
    let _guard = lock.lock().await;
    if let Some(m) = st.maps.lock().unwrap().get(id) {
        return Ok(m.clone());
    }
    let m = Arc::new(fetch_map(st, id).await?);
    info!(map = %id, revision = m.revision, width = m.map.info.width, height = m.map.info.height, "map cached");
    st.maps.lock().unwrap().insert(id.to_string(), m.clone());
    Ok(m)
}

async fn fetch_map(st: &State, id: &str) -> Result<CachedMap, ErrorReply> {
    let key = keys::map(id).map_err(|e| ErrorReply::new(ErrorCode::BadRequest, e.to_string()))?;
    let timeout = Duration::from_millis(st.args.map_timeout_ms);
    let bytes = query_once(&st.session, &key, None, timeout, "map-ingest").await?;
    let msg: MapMsg = decode(&bytes.to_bytes()).map_err(ErrorReply::from)?;
    let grid_opts = st.grid;
    let (map, msg) = tokio::task::spawn_blocking(move || {
        let occ = msg.to_occupancy().map_err(|e| ErrorReply::from(&e))?;
        let pm = PlanningMap::from_occupancy(&occ, &grid_opts).map_err(|e| ErrorReply::from(&e))?;
        Ok::<_, ErrorReply>((pm, msg))
    })
    .await
    .map_err(|e| ErrorReply::new(ErrorCode::Unknown, format!("map task failed: {e}")))??;
    let searcher = Searcher::new(&map.grid);
    Ok(CachedMap {
        id: id.to_string(),
        revision: msg.revision,
        frame_id: msg.frame_id,
        map,
        searchers: Mutex::new(vec![searcher]),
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
    Err(ErrorReply::new(
        ErrorCode::ServiceUnavailable,
        format!("no {service} answered {key} (is it running?)"),
    ))
}

async fn get_guidance(
    st: &State,
    map: &CachedMap,
    planner: Planner,
    start: Cell,
    goal: Cell,
) -> Result<(Arc<Vec<u16>>, f64), ErrorReply> {
    let k: GuidanceKey = (
        map.id.clone(),
        map.revision,
        planner,
        start.into(),
        goal.into(),
    );
    if let Some((_, v)) = st
        .guidance
        .lock()
        .unwrap()
        .iter()
        .find(|(key, _)| key == &k)
    {
        return Ok((v.clone(), 0.0));
    }
    let key = keys::guidance(planner.as_str())
        .map_err(|e| ErrorReply::new(ErrorCode::InvalidPlanner, e.to_string()))?;
    let req = GuidanceRequest::new(
        map.id.clone(),
        map.revision,
        st.grid.into(),
        start.into(),
        goal.into(),
    );
    let payload = encode(&req).map_err(ErrorReply::from)?;
    let timeout = Duration::from_millis(st.args.guidance_timeout_ms);
    let t0 = std::time::Instant::now();
    let bytes = query_once(
        &st.session,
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
    if st.args.guidance_cache > 0 {
        let mut cache = st.guidance.lock().unwrap();
        cache.push_front((k, values.clone()));
        cache.truncate(st.args.guidance_cache);
    }
    Ok((values, rep.inference_ms))
}

async fn on_map_changed(st: &State, c: MapChanged) {
    let stale = st
        .maps
        .lock()
        .unwrap()
        .get(&c.id)
        .is_some_and(|m| m.revision != c.revision);
    if !stale {
        return;
    }
    info!(map = %c.id, revision = c.revision, "map changed, fetching the new revision");
    st.maps.lock().unwrap().remove(&c.id);
    st.guidance.lock().unwrap().retain(|(k, _)| k.0 != c.id);
    if let Err(e) = get_map(st, &c.id).await {
        warn!(map = %c.id, "cannot fetch the changed map: {e}");
    }
}

async fn on_goal(st: &State, key: &str, g: RobotGoal) {
    let robot = match keys::parse_robot_key(key) {
        Ok((id, _)) => id.to_string(),
        Err(e) => {
            warn!("{e}");
            return;
        }
    };
    info!(%robot, goal_id = g.goal_id, map = %g.map_id, "robot goal");
    let result = async {
        if g.robot_id != robot {
            return Err(ErrorReply::new(
                ErrorCode::BadRequest,
                format!(
                    "goal for robot `{}` published on the key of `{robot}`",
                    g.robot_id
                ),
            ));
        }
        let start = match g.start {
            Some(s) => s,
            None => {
                let pose = st.poses.lock().unwrap().get(&robot).map(|p| p.pose);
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
        req.validate()?;
        plan(st, &req).await
    }
    .await;
    let msg = match result {
        Ok(p) => RobotPlan::ok(&robot, g.goal_id, p),
        Err(e) => {
            warn!(%robot, goal_id = g.goal_id, "robot goal failed: {e}");
            RobotPlan::err(&robot, g.goal_id, e)
        }
    };
    let Ok(key) = keys::robot_plan(&robot) else {
        return;
    };
    match encode(&msg) {
        Ok(bytes) => {
            if let Err(e) = st
                .session
                .put(key, bytes)
                .encoding(reply::msgpack())
                .congestion_control(CongestionControl::Block)
                .await
            {
                warn!("cannot publish robot plan: {e}");
            }
        }
        Err(e) => warn!("cannot encode robot plan: {e}"),
    }
}
