//! # guidance-inference
//!
//! Computes guidance cost maps with the inference library (`vitastar-guidance`, tract running
//! an ONNX ViT or CNN) and serves them on `vitastar/guidance/<kind>` (`kind` is the model's:
//! `vit`, `cnn`). It can run on any host (the GPU box): a [`GuidanceRequest`] names the map by
//! id and revision only, and this service fetches the map from map-ingest once per revision and
//! caches the thresholded grid.
//!
//! Replies: a [`GuidanceReply`] (16-bit cost-grid steps, image order), or an [`ErrorReply`]:
//! unknown map, revision mismatch, start/goal off the map, inference failure, malformed request.
//! At most `--workers` inferences run at a time; up to `--max-pending` queries (256) wait or
//! run at once, and more are refused with `BUSY` (256). The grids of the last
//! `--grid-cache` (map, revision, grid options) are kept (least recently used evicted first,
//! fetched again when next asked for).
//!
//! Deadlines: a request's `timeout_ms` is what is left of its requester's budget. The map
//! fetch gets at most that, and a query whose budget is spent before its inference starts is
//! answered `TIMEOUT` without running the network (counted, and logged with the count).

use std::future::Future;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Context;
use tracing::{debug, info, warn};
use vitastar_core::{Grid, GridOptions};
use vitastar_guidance::{Device, GuidanceModel, GuidanceOptions};
use vitastar_proto::guidance::GridOptionsMsg;
use vitastar_proto::{ErrorCode, ErrorReply, GuidanceReply, GuidanceRequest, MapMsg, decode, keys};
use vitastar_svc::reply;
use vitastar_svc::zenoh::{Session, query::Query};

use vitastar_svc::lru::Lru;

/// Where the model runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DeviceArg {
    Cpu,
    Cuda,
}

/// guidance-inference: serves guidance cost maps of ONNX guidance models over Zenoh.
#[derive(clap::Parser, Debug, Clone)]
#[command(name = "guidance-inference", version, about)]
pub struct Args {
    #[command(flatten)]
    pub zenoh: vitastar_svc::ZenohArgs,
    /// A guidance model (`NAME.onnx` with its manifest `NAME.json` beside it). Repeatable; each
    /// is served under its kind (`vit`, `cnn`); two models of one kind are an error.
    #[arg(
        long = "model",
        value_name = "FILE.onnx",
        env = "VITASTAR_MODELS",
        value_delimiter = ',',
        required = true
    )]
    pub models: Vec<PathBuf>,
    /// Threads for tract's matrix kernels per inference.
    #[arg(long, default_value_t = 1, env = "VITASTAR_THREADS")]
    pub threads: usize,
    /// Resolution the networks run at, as the planners' `--guidance-downsample`: `auto` (full
    /// resolution up to 384 cells on the map's longer side, then coarsened by the smallest power
    /// of two that brings it there) or a factor K (1 = full resolution). Plans made from this
    /// service's guidance equal the in-process ones when both use the same setting.
    #[arg(
        long,
        default_value = "1",
        value_name = "auto|K",
        env = "VITASTAR_GUIDANCE_DOWNSAMPLE"
    )]
    pub downsample: vitastar_guidance::Downsample,
    /// Inferences run at the same time.
    #[arg(long, default_value_t = 2, env = "VITASTAR_WORKERS")]
    pub workers: usize,
    /// Device: cpu, or cuda (needs a build with the `cuda` feature).
    #[arg(long, value_enum, default_value = "cpu", env = "VITASTAR_DEVICE")]
    pub device: DeviceArg,
    /// How long to wait for map-ingest, milliseconds.
    #[arg(long, default_value_t = 3000, env = "VITASTAR_MAP_TIMEOUT_MS")]
    pub map_timeout_ms: u64,
    /// Most queries waiting or running at once; more are answered BUSY (256) at once.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..), env = "VITASTAR_MAX_PENDING")]
    pub max_pending: u32,
    /// Thresholded map grids kept (one per map, revision and grid options; least recently used
    /// evicted first, fetched again when next asked for); each 1 byte a cell (0.6 MB at 760²).
    #[arg(long, default_value_t = 8, value_name = "N",
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..),
          env = "VITASTAR_GRID_CACHE")]
    pub grid_cache: usize,
}

type GridKey = (String, u64, [u64; 3]);

struct State {
    session: Session,
    args: Args,
    /// At most `--grid-cache` grids.
    grids: Mutex<Lru<GridKey, Arc<Grid>>>,
    fetch: tokio::sync::Mutex<()>,
    slots: Arc<tokio::sync::Semaphore>,
    /// Queries received and not yet answered.
    pending: AtomicUsize,
    /// Queries dropped because their requester's budget ran out before the inference.
    expired: AtomicU64,
}

/// Loads the models named by the arguments, keyed by kind.
pub fn load_models(args: &Args) -> anyhow::Result<Vec<(String, Arc<GuidanceModel>)>> {
    let opts = GuidanceOptions {
        threads: args.threads.max(1),
        downsample: args.downsample,
        device: match args.device {
            DeviceArg::Cpu => Device::Cpu,
            DeviceArg::Cuda => Device::Cuda,
        },
        ..Default::default()
    };
    let mut out: Vec<(String, Arc<GuidanceModel>)> = Vec::new();
    for path in &args.models {
        let t = Instant::now();
        let model = GuidanceModel::load(path, &opts)
            .with_context(|| format!("cannot load model {}", path.display()))?;
        let kind = model.kind().to_string();
        keys::validate_id("model kind", &kind)?;
        if out.iter().any(|(k, _)| k == &kind) {
            anyhow::bail!(
                "two models of kind `{kind}` given (last: {})",
                path.display()
            );
        }
        info!(%kind, path = %path.display(), ms = t.elapsed().as_millis() as u64, "model loaded");
        out.push((kind, Arc::new(model)));
    }
    Ok(out)
}

/// Runs the service until SIGINT/SIGTERM.
pub async fn run(args: Args) -> anyhow::Result<()> {
    let models = load_models(&args)?;
    let Some(session) = args.zenoh.open(vitastar_svc::shutdown_signal()).await? else {
        return Ok(());
    };
    let r = serve(
        session.clone(),
        args,
        models,
        vitastar_svc::shutdown_signal(),
    )
    .await;
    vitastar_svc::close(session).await;
    r
}

/// Serves the models on `session` until `shutdown` resolves.
pub async fn serve(
    session: Session,
    args: Args,
    models: Vec<(String, Arc<GuidanceModel>)>,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<()> {
    let zerr = vitastar_svc::zerr;
    let state = Arc::new(State {
        session: session.clone(),
        slots: Arc::new(tokio::sync::Semaphore::new(args.workers.max(1))),
        grids: Mutex::new(Lru::new(args.grid_cache.max(1))),
        args,
        fetch: tokio::sync::Mutex::new(()),
        pending: AtomicUsize::new(0),
        expired: AtomicU64::new(0),
    });
    let rt = tokio::runtime::Handle::current();
    let mut queryables = Vec::new();
    for (kind, model) in &models {
        let key = keys::guidance(kind)?;
        let (state, model, rt) = (state.clone(), model.clone(), rt.clone());
        // Each query is answered in a task of its own, spawned from the queryable's callback
        // (on Zenoh's receiving thread): no hand-over through another task on its way in.
        let q = session
            .declare_queryable(key.clone())
            .callback(move |q| {
                let received = Instant::now();
                let (state, model) = (state.clone(), model.clone());
                // Queries past the bound are refused at once instead of queueing without end.
                let max = state.args.max_pending as usize;
                if state.pending.fetch_add(1, Ordering::SeqCst) >= max {
                    state.pending.fetch_sub(1, Ordering::SeqCst);
                    warn!("{max} guidance queries waiting or running, one refused");
                    rt.spawn(async move {
                        let e = ErrorReply::new(
                            ErrorCode::Busy,
                            format!(
                                "guidance-inference is busy ({max} queries waiting or running)"
                            ),
                        );
                        reply::error(&q, &e).await;
                    });
                    return;
                }
                rt.spawn(async move {
                    let _pending = Pending(&state.pending);
                    respond(&state, &model, q, received).await;
                });
            })
            .await
            .map_err(zerr)?;
        info!(%key, "serving guidance");
        queryables.push(q);
    }
    // A new revision of a map makes the grids of its older revisions stale.
    let changes = {
        let state = state.clone();
        vitastar_svc::subscribe::watch_map_changes(&session, move |c| {
            let mut grids = state.grids.lock().unwrap();
            grids.retain(|k: &GridKey, _| k.0 != c.id || k.1 == c.revision);
        })
        .await?
    };
    let _token = vitastar_svc::declare_alive(&session, keys::service::GUIDANCE_INFERENCE).await?;
    shutdown.await;
    drop(changes);
    drop(queryables);
    info!("guidance-inference stopped");
    Ok(())
}

/// Counts a query as pending until dropped (also when its task is cancelled or panics).
struct Pending<'a>(&'a AtomicUsize);

impl Drop for Pending<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Answers one guidance query: the guidance, or an error reply.
async fn respond(state: &State, model: &Arc<GuidanceModel>, q: Query, received: Instant) {
    let t0 = Instant::now();
    match answer(state, model, &q, received).await {
        Ok(rep) => {
            let t1 = Instant::now();
            reply::ok(&q, &rep).await;
            // Where an answer's time goes: the model, and the rest (request, grid, queueing)
            // before the reply; encoding and sending it.
            debug!(
                model = rep.model,
                inference_ms = rep.inference_ms,
                answer_ms = (t1 - t0).as_secs_f64() * 1e3,
                reply_ms = t1.elapsed().as_secs_f64() * 1e3,
                "guidance sent"
            );
        }
        Err(e) => reply::error(&q, &e).await,
    }
}

fn grid_key(map_id: &str, revision: u64, g: &GridOptionsMsg) -> GridKey {
    (
        map_id.to_string(),
        revision,
        [
            g.threshold.to_bits(),
            g.allow_unknown as u64,
            g.inflation_radius_m.to_bits(),
        ],
    )
}

/// The TIMEOUT answer to a query whose requester's budget ran out `step`; counted and logged.
fn expired(state: &State, budget_ms: u32, step: &str) -> ErrorReply {
    let n = state.expired.fetch_add(1, Ordering::SeqCst) + 1;
    warn!(
        budget_ms,
        dropped = n,
        "guidance query dropped: its requester's budget ran out {step} ({n} dropped so far)"
    );
    ErrorReply::new(
        ErrorCode::Timeout,
        format!(
            "the requester's budget of {budget_ms} ms ran out {step}; the guidance was not computed"
        ),
    )
}

async fn answer(
    state: &State,
    model: &Arc<GuidanceModel>,
    q: &Query,
    received: Instant,
) -> Result<GuidanceReply, ErrorReply> {
    let payload = reply::payload_of::<GuidanceRequest>(q)?.ok_or_else(|| {
        ErrorReply::new(
            ErrorCode::BadRequest,
            "a guidance query needs a GuidanceRequest payload",
        )
    })?;
    let req: GuidanceRequest = decode(&payload)?;
    // The same bounds astar-search applies: no unbounded inflation from a peer.
    vitastar_proto::limits::check_grid_options(&req.grid)?;
    vitastar_proto::limits::check_timeout_ms("timeout_ms", req.timeout_ms)?;
    let deadline = req
        .timeout_ms
        .map(|ms| (received + Duration::from_millis(ms as u64), ms));
    let left = |step: &str| match deadline {
        Some((at, ms)) => {
            let left = at.saturating_duration_since(Instant::now());
            if left.is_zero() {
                Err(expired(state, ms, step))
            } else {
                Ok(Some(left))
            }
        }
        None => Ok(None),
    };
    let grid = match get_grid(state, &req, left("before the map fetch")?).await {
        Ok(g) => g,
        // A fetch cut short by the budget is the budget's doing, whatever the transport said.
        Err(e) => return Err(left("during the map fetch").err().unwrap_or(e)),
    };
    let acquire = state.slots.clone().acquire_owned();
    let slot = match (left("before the inference")?, deadline) {
        (Some(wait), Some((_, ms))) => tokio::time::timeout(wait, acquire)
            .await
            .map_err(|_| expired(state, ms, "waiting for a worker"))?,
        _ => acquire.await,
    };
    let _slot = slot.map_err(|_| ErrorReply::new(ErrorCode::Unknown, "shutting down"))?;
    // The last check: past here the network runs to the end.
    left("before the inference")?;
    let inferring = model.clone();
    let (w, h) = (grid.width, grid.height);
    let (start, goal) = (req.start.into(), req.goal.into());
    let t = Instant::now();
    // The model returns the cost-grid steps the reply carries: no pass over the map to pack them.
    let steps = vitastar_svc::run_blocking(move || {
        inferring
            .infer_steps_with_stats(&grid, start, goal)
            .map(|(s, _)| s)
    })
    .await
    .map_err(|e| ErrorReply::new(ErrorCode::Unknown, format!("inference task failed: {e}")))?
    .map_err(|e| {
        let code = match e {
            vitastar_guidance::GuidanceError::OutsideMap { .. } => ErrorCode::BadRequest,
            _ => ErrorCode::InferenceFailed,
        };
        ErrorReply::new(code, e.to_string())
    })?;
    let inference_ms = t.elapsed().as_secs_f64() * 1e3;
    Ok(GuidanceReply::from_steps(
        req.map_id,
        req.map_revision,
        model.kind(),
        w,
        h,
        &steps,
        inference_ms,
    ))
}

/// The grid of a request, from the cache or fetched from map-ingest; `left`: what is left of
/// the requester's budget (the fetch gets at most that).
async fn get_grid(
    state: &State,
    req: &GuidanceRequest,
    left: Option<Duration>,
) -> Result<Arc<Grid>, ErrorReply> {
    let key = grid_key(&req.map_id, req.map_revision, &req.grid);
    if let Some(g) = state.grids.lock().unwrap().get(&key) {
        return Ok(g.clone());
    }
    let _guard = match left {
        Some(wait) => tokio::time::timeout(wait, state.fetch.lock())
            .await
            .map_err(|_| {
                ErrorReply::new(
                    ErrorCode::Timeout,
                    "the requester's budget ran out waiting for another map fetch",
                )
            })?,
        None => state.fetch.lock().await,
    };
    if let Some(g) = state.grids.lock().unwrap().get(&key) {
        return Ok(g.clone());
    }
    let map_key = keys::map(&req.map_id)
        .map_err(|e| ErrorReply::new(ErrorCode::BadRequest, e.to_string()))?;
    let timeout =
        Duration::from_millis(state.args.map_timeout_ms).min(left.unwrap_or(Duration::MAX));
    let replies = state
        .session
        .get(&map_key)
        .timeout(timeout)
        .await
        .map_err(|e| ErrorReply::new(ErrorCode::Unknown, format!("query {map_key} failed: {e}")))?;
    let reply = replies.recv_async().await.map_err(|_| {
        ErrorReply::new(
            ErrorCode::ServiceUnavailable,
            format!("no map-ingest answered {map_key} (is it running?)"),
        )
    })?;
    let bytes = match reply.result() {
        Ok(s) => s.payload().to_bytes().into_owned(),
        Err(e) => {
            let b = e.payload().to_bytes();
            return Err(decode::<ErrorReply>(&b).unwrap_or_else(|_| {
                ErrorReply::new(
                    ErrorCode::Timeout,
                    format!("map-ingest: {}", String::from_utf8_lossy(&b)),
                )
            }));
        }
    };
    let msg: MapMsg = decode(&bytes)?;
    if msg.revision != req.map_revision {
        return Err(ErrorReply::new(
            ErrorCode::UnknownMap,
            format!(
                "map `{}` is at revision {}, the request is for revision {}",
                msg.id, msg.revision, req.map_revision
            ),
        ));
    }
    let opts: GridOptions = req.grid.into();
    let grid = tokio::task::spawn_blocking(move || {
        let occ = msg.binary_occupancy().map_err(|e| ErrorReply::from(&e))?;
        Grid::from_occupancy(&occ, &opts).map_err(|e| ErrorReply::from(&e))
    })
    .await
    .map_err(|e| ErrorReply::new(ErrorCode::Unknown, format!("map task failed: {e}")))??;
    let grid = Arc::new(grid);
    info!(map = %req.map_id, revision = req.map_revision, "grid cached");
    let evicted = state.grids.lock().unwrap().insert(key, grid.clone()).len();
    if evicted > 0 {
        debug!(
            cache = state.args.grid_cache,
            "grid evicted (least recently used)"
        );
    }
    Ok(grid)
}
