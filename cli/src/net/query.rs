//! `vitastar query plan|maps|alive` and `vitastar maps add|delete`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use vitastar_proto::{
    CostModel, CostmapParams, ErrorCode, ErrorReply, MapAck, MapList, MapMsg, Message, Plan,
    PlanRequest, Planner, PoseSpec, decode, encode, keys,
};
use vitastar_svc::args::planner_parser;
use vitastar_svc::{ZenohArgs, zenoh};

use crate::exit;

fn parse_pose(s: &str) -> Result<PoseSpec, String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
    match v.as_deref() {
        Ok([x, y]) if x.is_finite() && y.is_finite() => Ok(PoseSpec::new(*x, *y, None)),
        Ok([x, y, yaw]) if [x, y, yaw].iter().all(|v| v.is_finite()) => {
            Ok(PoseSpec::new(*x, *y, Some(*yaw)))
        }
        _ => Err(format!("`{s}`: expected X,Y or X,Y,YAW (metres, radians)")),
    }
}

/// Query a running ViT-A* stack over Zenoh.
#[derive(clap::Args, Debug)]
pub struct QueryArgs {
    #[command(subcommand)]
    pub what: QueryCommand,
}

#[derive(clap::Subcommand, Debug)]
pub enum QueryCommand {
    /// Ask astar-search for a plan (`vitastar/plan`). Exit code 3 when there is no plan
    /// (start/goal off the map or blocked, goal unreachable).
    Plan(PlanQuery),
    /// List the maps map-ingest serves (`vitastar/maps`).
    Maps(CommonArgs),
    /// List running services (liveliness tokens); with SERVICE, exit 0 only if it runs
    /// (a healthcheck).
    Alive(AliveArgs),
}

/// Flags every networked subcommand has.
#[derive(clap::Args, Debug, Clone)]
pub struct CommonArgs {
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// Print the reply as JSON (one object) instead of text.
    #[arg(long)]
    pub json: bool,
    /// How long to wait for the reply, seconds.
    #[arg(long, default_value_t = 10.0)]
    pub timeout: f64,
}

impl CommonArgs {
    fn timeout(&self) -> anyhow::Result<Duration> {
        if !(self.timeout.is_finite() && self.timeout > 0.0) {
            bail!("--timeout must be > 0 seconds");
        }
        Ok(Duration::from_secs_f64(self.timeout))
    }
}

#[derive(clap::Args, Debug)]
pub struct PlanQuery {
    /// Map id (see `vitastar query maps`).
    #[arg(long)]
    pub map: String,
    /// Start as X,Y[,YAW]: metres and radians in the map frame.
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
    pub start: PoseSpec,
    /// Goal as X,Y[,YAW]: metres and radians in the map frame; the last pose takes YAW.
    #[arg(long, value_parser = parse_pose, allow_hyphen_values = true)]
    pub goal: PoseSpec,
    /// Planner.
    #[arg(long, value_parser = planner_parser(), default_value = "vit")]
    pub planner: Planner,
    /// Goal tolerance in metres. Default: the service's (0 unless configured).
    #[arg(long)]
    pub tolerance: Option<f64>,
    /// What a move costs: binary (octile lengths on the thresholded map) or costmap (ROS
    /// costmap_2d costs, global_planner's step costs; every planner but jps). Default: the
    /// map's own (binary for an occupancy map, costmap for a costmap).
    #[arg(long, value_name = "MODEL", value_parser = ["binary", "costmap"])]
    pub cost_model: Option<String>,
    /// Costmap model: the robot's inscribed radius, metres (cells this close to an obstacle
    /// cannot be entered). Default 0.
    #[arg(long, value_name = "METRES")]
    pub inscribed_radius: Option<f64>,
    /// Costmap model: the radius up to which costs decay around obstacles, metres. Default 0.
    #[arg(long, value_name = "METRES")]
    pub inflation_radius: Option<f64>,
    /// Costmap model: decay rate of the cost beyond the inscribed radius, per metre. Default 10.
    #[arg(long, value_name = "K")]
    pub cost_scaling_factor: Option<f64>,
    /// Costmap model: global_planner's neutral_cost, an integer in 1..=255. Default 50.
    #[arg(long, value_name = "N")]
    pub neutral_cost: Option<u32>,
    /// Costmap model: global_planner's cost_factor, in steps of 0.001. Default 3.
    #[arg(long, value_name = "F")]
    pub cost_factor: Option<f64>,
    /// Print every pose (text output).
    #[arg(long)]
    pub poses: bool,
    #[command(flatten)]
    pub common: CommonArgs,
}

#[derive(clap::Args, Debug)]
pub struct AliveArgs {
    /// A service name (router, map-ingest, guidance-inference, astar-search, mock-robot,
    /// robot-adapter). Without it, every live token is listed.
    pub service: Option<String>,
    #[command(flatten)]
    pub common: CommonArgs,
}

/// Manage the maps of a running stack.
#[derive(clap::Args, Debug)]
pub struct MapsArgs {
    #[command(subcommand)]
    pub what: MapsCommand,
}

#[derive(clap::Subcommand, Debug)]
pub enum MapsCommand {
    /// Upload a ROS map_server YAML map to map-ingest under an id (a new map, or a new revision
    /// of an existing one). Prints the stored revision and content hash. Exit code 1 when
    /// map-ingest refuses it (e.g. its --max-maps quota is full) or does not answer.
    Add(AddArgs),
    /// Delete a map from map-ingest (and from its state directory). Services that cached it
    /// drop it. Exit code 1 when no such map is served (UNKNOWN_MAP) or map-ingest does not
    /// answer.
    Delete(DeleteArgs),
}

#[derive(clap::Args, Debug)]
pub struct DeleteArgs {
    /// Map id (see `vitastar query maps`).
    pub id: String,
    #[command(flatten)]
    pub common: CommonArgs,
}

#[derive(clap::Args, Debug)]
pub struct AddArgs {
    /// Map id (1-64 characters from A-Z a-z 0-9 _ - .).
    #[arg(long)]
    pub id: String,
    /// The map: a ROS map_server YAML file (PGM or PNG image beside it).
    pub map: PathBuf,
    /// Upload it as a costmap: the YAML is in `mode: raw` and each pixel is a costmap_2d cost
    /// (0..=252 traversable, 253 inscribed, 254 lethal, 255 unknown), kept as it is.
    #[arg(long)]
    pub costmap: bool,
    /// Frame id of the map's origin.
    #[arg(long, default_value = "map")]
    pub frame_id: String,
    #[command(flatten)]
    pub common: CommonArgs,
}

/// The outcome of one get.
enum Reply<T> {
    Ok(T),
    Err(ErrorReply),
}

pub(super) async fn open(z: &ZenohArgs) -> anyhow::Result<zenoh::Session> {
    let cfg = super::client_args(z).to_config()?;
    zenoh::open(cfg)
        .await
        .map_err(|e| anyhow::anyhow!("cannot connect to the stack: {e}"))
}

async fn get<T: Message>(
    s: &zenoh::Session,
    selector: &str,
    payload: Option<Vec<u8>>,
    timeout: Duration,
    what: &str,
) -> anyhow::Result<Reply<T>> {
    let mut g = s.get(selector).timeout(timeout);
    if let Some(p) = payload {
        g = g.payload(p).encoding(vitastar_svc::reply::msgpack());
    }
    let replies = g
        .await
        .map_err(|e| anyhow::anyhow!("get {selector}: {e}"))?;
    let Ok(reply) = replies.recv_async().await else {
        bail!("no {what} answered {selector} (is the stack running? see `vitastar query alive`)");
    };
    Ok(match reply.result() {
        Ok(sample) => Reply::Ok(
            decode(&sample.payload().to_bytes())
                .with_context(|| format!("bad reply from {what}"))?,
        ),
        Err(e) => Reply::Err(vitastar_svc::reply::error_reply(&e.payload().to_bytes())),
    })
}

/// One get on the stack: opens a session, asks `selector`, closes the session.
async fn ask<T: Message>(
    common: &CommonArgs,
    selector: &str,
    payload: Option<Vec<u8>>,
    what: &str,
) -> anyhow::Result<Reply<T>> {
    let timeout = common.timeout()?;
    let s = open(&common.zenoh).await?;
    let r = get::<T>(&s, selector, payload, timeout, what).await;
    let _ = s.close().await;
    r
}

/// Prints a reply: the message as JSON with `--json`, else as `text` prints it; an error reply
/// as [`report_error`] does.
fn print_reply<T: Message>(
    reply: Reply<T>,
    json: bool,
    text: impl FnOnce(&T),
) -> anyhow::Result<ExitCode> {
    match reply {
        Reply::Ok(msg) => {
            if json {
                println!("{}", serde_json::to_string(&msg)?);
            } else {
                text(&msg);
            }
            Ok(ExitCode::SUCCESS)
        }
        Reply::Err(e) => Ok(report_error(&e, json)),
    }
}

fn no_plan(code: ErrorCode) -> bool {
    matches!(
        code,
        ErrorCode::StartOutsideMap
            | ErrorCode::GoalOutsideMap
            | ErrorCode::StartOccupied
            | ErrorCode::GoalOccupied
            | ErrorCode::NoValidPath
    )
}

fn report_error(e: &ErrorReply, json: bool) -> ExitCode {
    if json {
        println!(
            "{}",
            serde_json::json!({ "error": { "code": e.code.as_u16(), "name": e.code.name(), "message": e.message } })
        );
    } else {
        eprintln!("error: {e}");
    }
    ExitCode::from(if no_plan(e.code) {
        exit::NO_PLAN
    } else {
        exit::FAILURE
    })
}

pub async fn run(args: QueryArgs) -> anyhow::Result<ExitCode> {
    match args.what {
        QueryCommand::Plan(q) => plan(q).await,
        QueryCommand::Maps(c) => list_maps(c).await,
        QueryCommand::Alive(a) => alive(a).await,
    }
}

async fn plan(q: PlanQuery) -> anyhow::Result<ExitCode> {
    keys::validate_id("map id", &q.map)?;
    let mut req = PlanRequest::new(&q.map, q.start, q.goal, q.planner);
    req.tolerance_m = q.tolerance;
    req.cost_model = q
        .cost_model
        .as_deref()
        .map(str::parse::<CostModel>)
        .transpose()
        .map_err(|e| anyhow::anyhow!(e))?;
    let given = [
        q.inscribed_radius,
        q.inflation_radius,
        q.cost_scaling_factor,
        q.neutral_cost.map(f64::from),
        q.cost_factor,
    ];
    if given.iter().any(Option::is_some) {
        let d = CostmapParams::default();
        req.costmap = Some(CostmapParams {
            inscribed_radius_m: q.inscribed_radius.unwrap_or(d.inscribed_radius_m),
            inflation_radius_m: q.inflation_radius.unwrap_or(d.inflation_radius_m),
            cost_scaling_factor: q.cost_scaling_factor.unwrap_or(d.cost_scaling_factor),
            neutral_cost: q.neutral_cost.unwrap_or(d.neutral_cost),
            cost_factor: q.cost_factor.unwrap_or(d.cost_factor),
        });
    }
    req.validate()
        .map_err(|e| anyhow::anyhow!("{}", e.message))?;
    let selector = format!("{}?{}", keys::PLAN, req.to_params());
    let reply = ask::<Plan>(&q.common, &selector, None, "astar-search").await?;
    print_reply(reply, q.common.json, |p| {
        println!(
            "plan on {} (revision {}) by {}: {} poses, {:.3} m, cost {:.3} cells{} (search's path {:.3}), {} expansions{}",
            p.map_id,
            p.map_revision,
            p.planner,
            p.poses.len(),
            p.length_m,
            p.cost,
            if p.cost_model.is_binary() {
                ""
            } else {
                " (costmap, neutral-cost units)"
            },
            p.search_cost,
            p.expansions,
            p.alpha.map(|a| format!(" (alpha {a})")).unwrap_or_default()
        );
        if let Some(why) = &p.fallback {
            println!("fallback: planned with plain A* instead (--fallback-astar): {why}");
        }
        println!(
            "time: total {:.2} ms (map {:.2}, guidance {:.2} of which inference {:.2}, search {:.2}, shortening {:.2})",
            p.timings.total_ms,
            p.timings.map_ms,
            p.timings.guidance_ms,
            p.timings.inference_ms,
            p.timings.search_ms,
            p.timings.shorten_ms
        );
        if q.poses {
            for pose in &p.poses {
                println!("{:.4} {:.4} {:.4}", pose.x, pose.y, pose.yaw);
            }
        }
    })
}

async fn list_maps(c: CommonArgs) -> anyhow::Result<ExitCode> {
    let reply = ask::<MapList>(&c, keys::MAPS, None, "map-ingest").await?;
    print_reply(reply, c.json, |list| {
        println!(
            "{:<16} {:>16} {:>11} {:>8}  {:<18} source",
            "id", "rev", "cells", "m/cell", "origin (m)"
        );
        for m in &list.maps {
            println!(
                "{:<16} {:>16} {:>11} {:>8.3}  {:<18} {}{}",
                m.id,
                m.revision,
                format!("{}x{}", m.info.width, m.info.height),
                m.info.resolution,
                format!("({:.2}, {:.2})", m.info.origin.x, m.info.origin.y),
                m.source,
                if m.layer == vitastar_proto::MapLayer::Costmap {
                    " [costmap]"
                } else {
                    ""
                }
            );
        }
    })
}

async fn alive(a: AliveArgs) -> anyhow::Result<ExitCode> {
    let timeout = a.common.timeout()?;
    let key = match &a.service {
        Some(svc) => keys::alive_any(svc)?,
        None => keys::ALIVE_ALL.to_string(),
    };
    let s = open(&a.common.zenoh).await?;
    let replies = s
        .liveliness()
        .get(&key)
        .timeout(timeout.min(Duration::from_secs(3)))
        .await
        .map_err(|e| anyhow::anyhow!("liveliness query: {e}"))?;
    let mut found: Vec<String> = Vec::new();
    while let Ok(r) = replies.recv_async().await {
        if let Ok(sample) = r.result() {
            found.push(sample.key_expr().to_string());
        }
    }
    let _ = s.close().await;
    found.sort();
    if a.common.json {
        println!("{}", serde_json::json!({ "alive": found }));
    } else {
        for k in &found {
            println!("{}", k.strip_prefix("vitastar/alive/").unwrap_or(k));
        }
    }
    Ok(match &a.service {
        Some(service) if found.is_empty() => {
            if !a.common.json {
                eprintln!("{service} is not running");
            }
            ExitCode::from(exit::FAILURE)
        }
        _ => ExitCode::SUCCESS,
    })
}

pub async fn run_maps(args: MapsArgs) -> anyhow::Result<ExitCode> {
    match args.what {
        MapsCommand::Add(a) => add_map(a).await,
        MapsCommand::Delete(d) => delete_map(d).await,
    }
}

async fn delete_map(d: DeleteArgs) -> anyhow::Result<ExitCode> {
    let key = keys::map_delete(&d.id)?;
    let reply = ask::<MapAck>(&d.common, &key, None, "map-ingest").await?;
    print_reply(reply, d.common.json, |ack| {
        println!("map {} deleted (revision {})", ack.id, ack.revision);
    })
}

async fn add_map(a: AddArgs) -> anyhow::Result<ExitCode> {
    keys::validate_id("map id", &a.id)?;
    let msg = if a.costmap {
        let c = vitastar_core::costmap::Costmap::load_raw_map_yaml(&a.map)
            .with_context(|| format!("cannot load the costmap {}", a.map.display()))?;
        MapMsg::from_costmap(&a.id, 0, &a.frame_id, &c)
    } else {
        let occ = vitastar_core::mapio::load_map_yaml(&a.map)
            .with_context(|| format!("cannot load {}", a.map.display()))?;
        MapMsg::from_occupancy(&a.id, 0, &a.frame_id, &occ)
    };
    let (width, height) = (msg.info.width, msg.info.height);
    let payload = encode(&msg)?;
    let key = keys::map_update(&a.id)?;
    let reply = ask::<MapAck>(&a.common, &key, Some(payload), "map-ingest").await?;
    print_reply(reply, a.common.json, |ack| {
        println!(
            "map {} stored as revision {} ({}x{} cells){}",
            ack.id,
            ack.revision,
            width,
            height,
            if ack.hash.is_empty() {
                String::new()
            } else {
                format!(", hash {}", ack.hash)
            }
        );
    })
}
