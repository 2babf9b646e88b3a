//! The service: command line, Zenoh side, the ROS supervisor thread and the event loop.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use tokio::sync::mpsc;
use tracing::info;
use vitastar_proto::{MapAck, MapChanged, RobotCancel, RobotGoal, RobotPlan, keys};
use vitastar_svc::zenoh::Session;
use vitastar_svc::zenoh::sample::{Locality, SampleKind};
use vitastar_svc::{reply, subscribe};

use crate::adapter::{Adapter, Event, ZenohOut};
use crate::profile::Profile;
use crate::ros::{EventSender, RosSupervisor, SharedRos};

/// robot-adapter: bridges a robot's ROS 1 navigation stack (move_base, PhaseSpace motion
/// capture, /map) and the ViT-A* planner on Zenoh.
///
/// The ROS master comes from ROS_MASTER_URI (default http://localhost:11311/); set ROS_IP or
/// ROS_HOSTNAME to the address other nodes reach this one on. On SIGINT or SIGTERM the running
/// goal's move_base goal is cancelled (and a zero twist published where the profile allows)
/// before the adapter exits. Exit codes: 0 after SIGINT or SIGTERM, 1 on a startup error (bad
/// profile, bad Zenoh configuration), 2 on a usage error.
#[derive(clap::Parser, Debug, Clone)]
#[command(name = "robot-adapter", version, about, long_about = None)]
pub struct Args {
    #[command(flatten)]
    pub zenoh: vitastar_svc::ZenohArgs,
    /// Built-in robot profile (deploy/robots/<robot>.yaml): frames, topics, footprint radius,
    /// speed limits, waypoint spacing.
    #[arg(long, value_parser = ["spot", "go1"], default_value = "spot", env = "VITASTAR_ROBOT")]
    pub robot: String,
    /// Load the profile from this YAML file instead of the built-in one (same format).
    #[arg(long, value_name = "FILE", env = "VITASTAR_ROBOT_PROFILE")]
    pub profile: Option<PathBuf>,
    /// Zenoh robot id (`vitastar/robot/<id>/...`). Default: the profile's `robot_id`.
    #[arg(long, value_name = "ID", env = "VITASTAR_ROBOT_ID")]
    pub robot_id: Option<String>,
    /// Zenoh map id the ROS /map is uploaded under and plans are made on. Default: the
    /// profile's `map.map_id`.
    #[arg(long, value_name = "ID")]
    pub map_id: Option<String>,
    /// Occupancy threshold in percent (paper eq. 6): p >= threshold is an obstacle. Default:
    /// the profile's `map.threshold`.
    #[arg(long, value_name = "PERCENT")]
    pub threshold: Option<f64>,
    /// Distance between waypoints sent to move_base, metres. Default: the profile's
    /// `execution.waypoint_spacing_m`.
    #[arg(long, value_name = "METRES")]
    pub waypoint_spacing: Option<f64>,
    /// Motion-capture driver: phasespace-sdk (phasespace/Rigids on /phasespace_rigids, mm, y
    /// up), phasespace-msgs (phasespace_msgs/Rigids on /phasespace/rigids, stamped), pose-stamped
    /// (geometry_msgs/PoseStamped, default /vrpn_client_node/<robot>/pose) or tf (a frame pair
    /// on /tf, default odom -> robot). Topic, units and axes follow the driver unless the
    /// profile sets them. Default: the profile's `localisation.driver`.
    #[arg(long, value_name = "DRIVER", value_enum)]
    pub localisation: Option<crate::profile::Driver>,
    /// ROS topic the adapter takes goals from (geometry_msgs/PoseStamped, map frame). Never
    /// move_base_simple/goal or a move_base action topic (refused). Default: the profile's
    /// `topics.goal` (/vit_astar/goal).
    #[arg(long, value_name = "TOPIC")]
    pub goal_topic: Option<String>,
    /// Do not publish map -> odom on /tf (for labs that run their own localisation). Default:
    /// the profile's `localisation.map_odom_tf` (true).
    #[arg(long)]
    pub no_map_odom_tf: bool,
    /// ROS node name.
    #[arg(long, default_value = "vitastar_robot_adapter")]
    pub node_name: String,
    /// Highest rate at which the pose is published to Zenoh and ROS, Hz.
    #[arg(long, default_value_t = 20.0, value_name = "HZ")]
    pub pose_rate: f64,
    /// Period of the executor's timers (staleness, blocked detection, plan timeout), milliseconds.
    #[arg(long, default_value_t = 50, value_name = "MS")]
    pub tick_ms: u64,
    /// How often the ROS master is checked (and re-registered with after a restart), milliseconds.
    #[arg(long, default_value_t = 1000, value_name = "MS")]
    pub master_check_ms: u64,
    /// Time to wait for map-ingest's answer to a map upload, milliseconds.
    #[arg(long, default_value_t = 5000, value_name = "MS")]
    pub map_upload_timeout_ms: u64,
    /// Period of the planner link probe (a liveliness query for astar-search's token over the
    /// robot link; each waits at most this long), milliseconds. The link counts as lost after
    /// the profile's `execution.link_timeout_s` without an answer.
    #[arg(long, default_value_t = 500, value_name = "MS")]
    pub link_probe_ms: u64,
}

/// The profile with the command-line overrides applied.
pub fn effective_profile(args: &Args) -> anyhow::Result<Profile> {
    let mut p = match &args.profile {
        Some(path) => Profile::load(path)?,
        None => Profile::builtin(&args.robot)?,
    };
    if let Some(id) = &args.robot_id {
        p.robot_id = id.clone();
    }
    if let Some(id) = &args.map_id {
        p.map.map_id = id.clone();
    }
    if let Some(t) = args.threshold {
        p.map.threshold = t;
    }
    if let Some(s) = args.waypoint_spacing {
        p.execution.waypoint_spacing_m = s;
    }
    if let Some(d) = args.localisation {
        p.localisation.driver = d;
    }
    if let Some(t) = &args.goal_topic {
        p.topics.goal = t.clone();
    }
    if args.no_map_odom_tf {
        p.localisation.map_odom_tf = false;
    }
    // The overridden values obey the profile's own rules.
    p.validate("with the command-line overrides")?;
    Ok(p)
}

/// Time for the last ROS messages (cancel, zero twist) to leave before the node shuts down.
const SHUTDOWN_FLUSH: Duration = Duration::from_millis(300);

fn first_goal_id() -> u64 {
    // Increasing across restarts of the adapter: microseconds since the epoch.
    vitastar_proto::now_ns() / 1000
}

/// Uploads a map to map-ingest and reports the answer as an event.
async fn upload_map(
    session: Session,
    msg: vitastar_proto::MapMsg,
    timeout: Duration,
    tx: EventSender,
) {
    let result = async {
        let key = keys::map_update(&msg.id).map_err(|e| e.to_string())?;
        reply::ask::<_, MapAck>(&session, &key, &msg, timeout)
            .await?
            .ok_or_else(|| format!("no map-ingest answered on {key} (is it running?)"))
    }
    .await;
    let _ = tx.send((Event::MapStored(result), Instant::now()));
}

/// Runs the adapter until SIGINT or SIGTERM.
pub async fn run(args: Args) -> anyhow::Result<()> {
    let profile = effective_profile(&args)?;
    let robot_id = profile.robot_id.clone();
    info!(
        robot = %profile.robot,
        %robot_id,
        map = %profile.map.map_id,
        master = %crate::ros::master_uri(),
        "robot-adapter starting"
    );
    let Some(session) = args.zenoh.open(vitastar_svc::shutdown_signal()).await? else {
        return Ok(());
    };
    let r = serve(&args, &profile, &session).await;
    vitastar_svc::close(session).await;
    r
}

async fn serve(args: &Args, profile: &Profile, session: &Session) -> anyhow::Result<()> {
    let zerr = vitastar_svc::zerr;
    let robot_id = profile.robot_id.clone();
    let (tx, mut rx) = mpsc::unbounded_channel::<(Event, Instant)>();

    let goal_key = keys::robot_goal(&robot_id)?;
    let plan_key = keys::robot_plan(&robot_id)?;
    let pose_key = keys::robot_pose(&robot_id)?;
    let status_key = keys::robot_status(&robot_id)?;
    let cancel_key = keys::robot_cancel(&robot_id)?;
    let changed_key = keys::map_changed(&profile.map.map_id)?;

    // Goals published by others (our own publications are not delivered back).
    let goal_sub = session
        .declare_subscriber(&goal_key)
        .allowed_origin(Locality::Remote)
        .await
        .map_err(zerr)?;
    let plan_sub = session.declare_subscriber(&plan_key).await.map_err(zerr)?;
    let cancel_sub = session
        .declare_subscriber(&cancel_key)
        .await
        .map_err(zerr)?;
    // Map changes become events of the loop, timed when they arrive.
    let changes = {
        let tx = tx.clone();
        subscribe::subscribe(session, &changed_key, move |_, c: MapChanged| {
            let _ = tx.send((Event::MapChanged(c), Instant::now()));
        })
        .await?
    };
    let _token = vitastar_svc::declare_alive(session, keys::service::ROBOT_ADAPTER).await?;
    // map-ingest's liveliness token appearing (a start or a restart, which may have lost the
    // maps it held in memory): the map this robot last uploaded is uploaded again.
    let map_ingest_alive = session
        .liveliness()
        .declare_subscriber(keys::alive_any(keys::service::MAP_INGEST)?)
        .await
        .map_err(zerr)?;
    let mut last_map: Option<vitastar_proto::MapMsg> = None;

    // The planner link (executor docs, "Link to the planner").
    let link = crate::adapter::link::SharedLink::default();
    let link_watch = tokio::spawn(crate::adapter::link::watch(
        session.clone(),
        Duration::from_millis(args.link_probe_ms.max(50)),
        Duration::from_secs_f64(profile.execution.link_timeout_s),
        link.clone(),
        tx.clone(),
    ));

    let stop = Arc::new(AtomicBool::new(false));
    let shared = SharedRos::default();
    let supervisor = RosSupervisor {
        node_name: args.node_name.clone(),
        profile: profile.clone(),
        tx: tx.clone(),
        shared: shared.clone(),
        stop: stop.clone(),
        period: Duration::from_millis(args.master_check_ms.max(100)),
        planner: Some(crate::makeplan::zenoh_plan_fn(
            session.clone(),
            Duration::from_secs_f64(profile.execution.plan_timeout_s),
            link,
        )),
    };
    let sup_thread = std::thread::Builder::new()
        .name("ros-supervisor".into())
        .spawn(move || supervisor.run())
        .context("cannot start the ROS supervisor thread")?;

    let mut adapter = Adapter::new(profile, &robot_id, args.pose_rate, first_goal_id());
    let mut ros = shared.clone();
    let mut tick = tokio::time::interval(Duration::from_millis(args.tick_ms.max(5)));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let shutdown = vitastar_svc::shutdown_signal();
    tokio::pin!(shutdown);
    info!(%goal_key, %plan_key, %pose_key, %status_key, %cancel_key, "robot-adapter running");
    loop {
        let (ev, at) = tokio::select! {
            _ = &mut shutdown => {
                // Nothing keeps driving the robot once the adapter is gone.
                let outs = adapter.shutdown("the robot adapter is shutting down", Instant::now(), &mut ros);
                for o in outs {
                    if let ZenohOut::Status(s) = o {
                        reply::publish(session, &status_key, &s).await;
                    }
                }
                // The cancel and the zero twist are queued on TCPROS connections: give them
                // time to leave before the node goes away.
                tokio::time::sleep(SHUTDOWN_FLUSH).await;
                break;
            }
            _ = tick.tick() => (Event::Tick, Instant::now()),
            ev = rx.recv() => match ev { Some(ev) => ev, None => break },
            s = goal_sub.recv_async() => match s {
                Ok(s) => (Event::ZenohGoal(subscribe::decode_sample::<RobotGoal>(&s)), Instant::now()),
                Err(_) => break,
            },
            s = cancel_sub.recv_async() => match s {
                Ok(s) => (Event::ZenohCancel(subscribe::decode_sample::<RobotCancel>(&s)), Instant::now()),
                Err(_) => break,
            },
            s = plan_sub.recv_async() => match s {
                Ok(s) => (Event::ZenohPlan(subscribe::decode_sample::<RobotPlan>(&s)), Instant::now()),
                Err(_) => break,
            },
            s = map_ingest_alive.recv_async() => {
                let Ok(s) = s else { break };
                if s.kind() == SampleKind::Put
                    && let Some(m) = &last_map
                {
                    info!(map = %m.id, token = %s.key_expr(), "map-ingest is back: uploading the map again");
                    tokio::spawn(upload_map(
                        session.clone(),
                        m.clone(),
                        Duration::from_millis(args.map_upload_timeout_ms),
                        tx.clone(),
                    ));
                }
                continue;
            }
        };
        // Pose samples are judged by when they arrived, not by when the loop got to them.
        let outs = adapter.handle(ev, at, &mut ros);
        for o in outs {
            match o {
                ZenohOut::Pose(p) => reply::publish(session, &pose_key, &p).await,
                ZenohOut::Goal(g) => reply::publish(session, &goal_key, &g).await,
                ZenohOut::Status(s) => reply::publish(session, &status_key, &s).await,
                ZenohOut::MapUpdate(m) => {
                    last_map = Some(m.clone());
                    tokio::spawn(upload_map(
                        session.clone(),
                        m,
                        Duration::from_millis(args.map_upload_timeout_ms),
                        tx.clone(),
                    ));
                }
            }
        }
    }
    drop(changes);
    link_watch.abort();
    info!(counters = ?adapter.counters, "robot-adapter stopping");
    stop.store(true, Ordering::Relaxed);
    let _ = tokio::task::spawn_blocking(move || sup_thread.join()).await;
    info!("robot-adapter stopped");
    Ok(())
}
