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
//! - Maps are fetched from map-ingest once per id and revision and cached; a
//!   `vitastar/map/<id>/changed` announcement drops the cached copy and fetches the new one.
//! - Guided planners (`vit`, `cnn`) get their guidance from guidance-inference
//!   (`vitastar/guidance/<model>`); the map itself is never sent there (it travels by id and
//!   revision). The last guidance maps are cached, so a repeated query costs no transfer.
//! - Searches run on the blocking thread pool, each with a [`Searcher`] taken from a per-map
//!   pool, so concurrent queries run in parallel.
//! - Robots: the latest `vitastar/robot/<id>/pose` of every robot is kept, under the `<id>`
//!   of its key; a `vitastar/robot/<id>/goal` is planned from the goal's start (or that pose)
//!   and answered with a [`RobotPlan`] on `vitastar/robot/<id>/plan`. A pose or goal whose
//!   payload names another robot than its key is logged and dropped.

use std::collections::{HashMap, VecDeque};
use std::future::Future;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tracing::{debug, info, warn};
use vitastar_core::plan::{PlanOptions, locate, plan_cells, resolve_goal};
use vitastar_core::{Cell, Endpoint, GridOptions, Mode, PlanningMap, Pose2, Searcher};
use vitastar_proto::convert::plan_to_msg;
use vitastar_proto::{
    CellMsg, ErrorCode, ErrorReply, GuidanceReplyRef, GuidanceRequest, MapChanged, MapMsg, Plan,
    PlanRequest, PlanTimings, Planner, PoseSpec, RobotGoal, RobotPlan, RobotPose, decode, encode,
    keys,
};
use vitastar_svc::args::SearchArgs;
use vitastar_svc::zenoh::{Session, bytes::ZBytes, query::Query};
use vitastar_svc::{reply, subscribe};

/// astar-search: answers `vitastar/plan` queries and plans for robots' goals.
#[derive(clap::Parser, Debug, Clone)]
#[command(name = "astar-search", version, about)]
pub struct Args {
    #[command(flatten)]
    pub zenoh: vitastar_svc::ZenohArgs,
    #[command(flatten)]
    pub search: SearchArgs,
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
        args,
        maps: Mutex::default(),
        fetch_locks: Mutex::default(),
        guidance: Mutex::default(),
        poses: Mutex::default(),
    });
    // Queries, map changes and goals are each handled in a task of their own, spawned from the
    // callback (on Zenoh's receiving thread): no hand-over through a loop on their way in.
    let rt = tokio::runtime::Handle::current();
    let plan_q = {
        let (state, rt) = (state.clone(), rt.clone());
        session
            .declare_queryable(keys::PLAN)
            .callback(move |q| {
                let state = state.clone();
                rt.spawn(async move { answer(&state, q).await });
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
            let (state, key) = (state.clone(), key.to_string());
            rt.spawn(async move { on_goal(&state, &key, g).await });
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

async fn answer(state: &State, q: Query) {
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
        Ok(req) => plan(state, &req).await,
        Err(e) => Err(e),
    };
    reply::result(&q, &result).await;
}

/// Plans one request: map (cached), guidance (for guided planners), search.
async fn plan(state: &State, req: &PlanRequest) -> Result<Plan, ErrorReply> {
    let t0 = Instant::now();
    let map = get_map(state, &req.map_id).await?;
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
    let opts = PlanOptions {
        tolerance_m: req.tolerance_m.unwrap_or(state.args.search.tolerance),
        ..state.args.search.plan_options()
    };
    // Check the ends before asking for guidance: a blocked start or goal costs no inference.
    map.map
        .grid
        .check_endpoint(Endpoint::Start, start)
        .map_err(ErrorReply::from)?;
    let (goal_cell, _) =
        resolve_goal(&map.map, goal, opts.tolerance_m).map_err(ErrorReply::from)?;
    let t1 = Instant::now();
    let (guidance, inference_ms) = if req.planner.is_guided() {
        let (g, inference_ms) = get_guidance(state, &map, req.planner, start, goal_cell).await?;
        (Some(g), inference_ms)
    } else if req.planner == Planner::Wastar {
        let step = vitastar_core::cost::to_u16(state.args.search.wastar_guidance);
        (Some(Arc::new(vec![step; map.map.grid.len()])), 0.0)
    } else {
        (None, 0.0)
    };
    let guidance_ms = if guidance.is_some() {
        ms(t1.elapsed())
    } else {
        0.0
    };
    let alpha = state
        .args
        .search
        .alpha
        .resolve(map.map.grid.width, map.map.grid.height);
    let guided_alpha = guidance.as_ref().map(|_| alpha);
    let (goal_spec, planner) = (req.goal, req.planner);
    let searched = map.clone();
    let out = vitastar_svc::run_blocking(move || {
        let mut searcher = searched
            .searchers
            .lock()
            .unwrap()
            .pop()
            .unwrap_or_else(|| Searcher::new(&searched.map.grid));
        let mode = match (&guidance, planner) {
            (Some(c), _) => Mode::GuidedSteps {
                steps: c.as_slice(),
                alpha,
            },
            (None, _) => vitastar_proto::convert::exact_mode(planner),
        };
        let gp = goal_spec.yaw.map(|_| goal_pose);
        let r = plan_cells(&searched.map, &mut searcher, start, goal, gp, mode, &opts);
        searched.searchers.lock().unwrap().push(searcher);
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
async fn get_map(state: &State, id: &str) -> Result<Arc<CachedMap>, ErrorReply> {
    if let Some(m) = state.maps.lock().unwrap().get(id) {
        return Ok(m.clone());
    }
    let lock = state
        .fetch_locks
        .lock()
        .unwrap()
        .entry(id.to_string())
        .or_default()
        .clone();
    let _guard = lock.lock().await;
    if let Some(m) = state.maps.lock().unwrap().get(id) {
        return Ok(m.clone());
    }
    let m = Arc::new(fetch_map(state, id).await?);
    info!(map = %id, revision = m.revision, width = m.map.info.width, height = m.map.info.height, "map cached");
    state.maps.lock().unwrap().insert(id.to_string(), m.clone());
    Ok(m)
}

async fn fetch_map(state: &State, id: &str) -> Result<CachedMap, ErrorReply> {
    let key = keys::map(id).map_err(|e| ErrorReply::new(ErrorCode::BadRequest, e.to_string()))?;
    let timeout = Duration::from_millis(state.args.map_timeout_ms);
    let bytes = query_once(&state.session, &key, None, timeout, "map-ingest").await?;
    let msg: MapMsg = decode(&bytes.to_bytes()).map_err(ErrorReply::from)?;
    let grid_opts = state.grid;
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
    state: &State,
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
    if let Some((_, v)) = state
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
        state.grid.into(),
        start.into(),
        goal.into(),
    );
    let payload = encode(&req).map_err(ErrorReply::from)?;
    let timeout = Duration::from_millis(state.args.guidance_timeout_ms);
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
    if state.args.guidance_cache > 0 {
        let mut cache = state.guidance.lock().unwrap();
        cache.push_front((k, values.clone()));
        cache.truncate(state.args.guidance_cache);
    }
    Ok((values, rep.inference_ms))
}

async fn on_map_changed(state: &State, c: MapChanged) {
    let stale = state
        .maps
        .lock()
        .unwrap()
        .get(&c.id)
        .is_some_and(|m| m.revision != c.revision);
    if !stale {
        return;
    }
    info!(map = %c.id, revision = c.revision, "map changed, fetching the new revision");
    state.maps.lock().unwrap().remove(&c.id);
    state.guidance.lock().unwrap().retain(|(k, _)| k.0 != c.id);
    if let Err(e) = get_map(state, &c.id).await {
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

async fn on_goal(state: &State, key: &str, g: RobotGoal) {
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
    let result = async {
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
        req.validate()?;
        plan(state, &req).await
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
