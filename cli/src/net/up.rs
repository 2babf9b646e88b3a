//! `vitastar up`: the stack as local processes, all of it or one host's part of a split
//! deploy, until Ctrl-C or SIGTERM.
//!
//! `--profile` picks the part (the profiles of `deploy/docker-compose.yml`, the same services):
//! `standalone` (the default) runs the router (in this process), the services and the mock
//! robot on this machine; `router`, `gpu-box` and `onboard` are the three hosts of a lab
//! deploy, where the GPU box and the robots reach one router over the network. The search runs
//! on the GPU box next to guidance-inference, so the robot's link carries goals, poses, status
//! and plans, never guidance (`docs/deployment.md`, "The split over a real link").
//!
//! With `--secure` the router runs the deploy's access-control file
//! (`deploy/zenoh/router-acl.json5`, the compose deploy's), every session must authenticate, and
//! each service and the mock robot connects with its own identity from the state directory's
//! credentials (see [`vitastar_svc::credentials`]). Without it the stack is open (no authentication, no
//! access control) and the router may listen on loopback only.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use tracing::{info, warn};
use vitastar_proto::keys;
use vitastar_svc::credentials::Credentials;
use vitastar_svc::{ZenohArgs, ZenohMode};

use crate::exit;

/// The part of the deploy that runs on this host: the compose profiles of
/// `deploy/docker-compose.yml`, with the same services.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Profile {
    /// Everything on this host: router, map-ingest, guidance-inference, astar-search, mock robot.
    Standalone,
    /// The router alone: the host the GPU box and the robots connect to (listens on --listen).
    Router,
    /// The offboard machine: map-ingest, guidance-inference and astar-search, connected to the
    /// router at -e. Guidance (2 bytes a cell) stays on this host.
    GpuBox,
    /// The robot's computer: the mock robot, connected to the router at -e (on a real robot the
    /// ROS robot adapter takes its place: deploy/ros/vit_astar.launch).
    Onboard,
}

// Process names of the stack, their liveliness names (the router is this process; the others
// are service binaries of the same names).
const ROUTER: &str = keys::service::ROUTER;
const MAP_INGEST: &str = keys::service::MAP_INGEST;
const GUIDANCE: &str = keys::service::GUIDANCE_INFERENCE;
const ASTAR: &str = keys::service::ASTAR_SEARCH;
const MOCK_ROBOT: &str = keys::service::MOCK_ROBOT;

impl Profile {
    /// The processes of the profile, in start order (the compose profile's services; the
    /// compose file names guidance-inference `guidance-cpu` or `guidance-gpu`).
    pub fn processes(self) -> &'static [&'static str] {
        match self {
            Profile::Standalone => &[ROUTER, MAP_INGEST, GUIDANCE, ASTAR, MOCK_ROBOT],
            Profile::Router => &[ROUTER],
            Profile::GpuBox => &[MAP_INGEST, GUIDANCE, ASTAR],
            Profile::Onboard => &[MOCK_ROBOT],
        }
    }

    fn has(self, process: &str) -> bool {
        self.processes().contains(&process)
    }

    fn name(self) -> &'static str {
        match self {
            Profile::Standalone => "standalone",
            Profile::Router => "router",
            Profile::GpuBox => "gpu-box",
            Profile::Onboard => "onboard",
        }
    }
}

const UP_HELP: &str = "\
Profiles (the compose profiles of deploy/docker-compose.yml):
  standalone  router, map-ingest, guidance-inference, astar-search, mock-robot (one machine)
  router      the router alone (listens on --listen)
  gpu-box     map-ingest, guidance-inference, astar-search (connect to the router at -e)
  onboard     mock-robot (connects to the router at -e)

A lab split (the secure deploy; the router host makes the credentials):
  router$  vitastar up --profile router --secure -l tcp/0.0.0.0:7447 --state-dir /srv/vitastar
           # copy /srv/vitastar/credentials to the same --state-dir on the other two hosts
  gpu$     vitastar up --profile gpu-box --secure -e tcp/ROUTER:7447 --state-dir /srv/vitastar
  robot$   vitastar up --profile onboard --secure -e tcp/ROUTER:7447 --state-dir /srv/vitastar

Exit codes: 0 stopped by SIGINT/SIGTERM (or --dry-run); 1 runtime failure (a service binary,
the maps or the credentials missing, the router cannot listen); 2 usage error (bad flags, an
open stack on a non-loopback address, -e with a profile that has the router, --listen with one
that has none).";

/// Start the stack locally, all of it (`--profile standalone`, the default) or one host's part
/// of a split deploy (`router`, `gpu-box`, `onboard`): the router (in this process),
/// map-ingest (the bundled MRPB maps office01, room02, office02, maze, mall), guidance-inference
/// (when models are found), astar-search and a mock robot, as the profile says. Prints
/// `vitastar up: ready` once every process of the profile is up; stops everything on
/// Ctrl-C/SIGTERM. A service that dies is restarted (at most 5 times). Without --secure the
/// stack is open and its router listens on loopback only.
#[derive(clap::Args, Debug)]
#[command(after_help = UP_HELP)]
pub struct UpArgs {
    /// Which part of the deploy runs on this host (see below).
    #[arg(long, value_enum, default_value_t = Profile::Standalone)]
    pub profile: Profile,
    /// Endpoint of the router to connect to (profiles gpu-box and onboard), e.g.
    /// `tcp/10.0.0.1:7447`. Default: tcp/127.0.0.1:7447 (a router on this host).
    #[arg(short = 'e', long = "connect", value_name = "ENDPOINT")]
    pub connect: Option<String>,
    /// Endpoint the router listens on (profiles standalone and router; clients, the CLI and
    /// Python connect here). A non-loopback address needs --secure (or a --router-config with
    /// access control). Default: tcp/127.0.0.1:7447.
    #[arg(short = 'l', long, value_name = "ENDPOINT")]
    pub listen: Option<String>,
    /// Authenticate every session and enforce the deploy's per-role access control (the
    /// router's config is the --acl file); the credentials are made in --state-dir and
    /// `<state-dir>/credentials/<identity>.json5` is the client config of each identity (use
    /// `-c <state-dir>/credentials/user.json5` with `vitastar query`). Profiles gpu-box and
    /// onboard use the credentials already there (copied from the router's host).
    #[arg(long, conflicts_with = "router_config")]
    pub secure: bool,
    /// State directory: the credentials of --secure (`<DIR>/credentials`) and the maps
    /// map-ingest keeps across restarts (`<DIR>/maps`). Default with --secure:
    /// $XDG_STATE_HOME/vitastar, else ~/.local/state/vitastar; without it, no state is kept
    /// unless this is given.
    #[arg(long, value_name = "DIR")]
    pub state_dir: Option<PathBuf>,
    /// Access-control file of --secure. Default: deploy/zenoh/router-acl.json5 (found via
    /// $VITASTAR_ACL, ./deploy/zenoh, or the source tree).
    #[arg(long, value_name = "FILE")]
    pub acl: Option<PathBuf>,
    /// Zenoh JSON5 config of the router (e.g. your own access control). --listen still applies.
    #[arg(long, value_name = "FILE")]
    pub router_config: Option<PathBuf>,
    /// Extra Zenoh config of the services and the mock robot as KEY:VALUE (e.g. credentials). Repeatable.
    #[arg(long = "service-cfg", value_name = "KEY:VALUE")]
    pub service_cfg: Vec<String>,
    /// Directory of maps, served as `<dir>/<id>/map.yaml` under id `<id>`. Default: the bundled
    /// maps/mrpb (found via $VITASTAR_MAPS_DIR, ./maps/mrpb, or the source tree).
    #[arg(long, value_name = "DIR")]
    pub maps_dir: Option<PathBuf>,
    /// Guidance model(s) for guidance-inference. Default: models/vit.onnx and models/cnn.onnx
    /// when present. Without any, guidance-inference is not started (vit/cnn queries are then
    /// answered SERVICE_UNAVAILABLE; astar works).
    #[arg(long = "model", value_name = "FILE.onnx")]
    pub models: Vec<PathBuf>,
    /// Do not start guidance-inference.
    #[arg(long)]
    pub no_guidance: bool,
    /// Send guidance through the router instead of over a direct link. By default (open stack)
    /// guidance-inference and astar-search run in peer mode, each listening on a free loopback
    /// port, and find each other through the router (gossip), so guidance maps (2 bytes a cell)
    /// skip the router hop; queries and everything else still go through the router. Use this
    /// when the router's access control must see the guidance traffic too (--secure always does).
    #[arg(long)]
    pub no_guidance_link: bool,
    /// Do not start the mock robot.
    #[arg(long)]
    pub no_mock_robot: bool,
    /// Robot id of the mock robot.
    #[arg(long, default_value = "mock")]
    pub robot_id: String,
    /// Map the mock robot stands on.
    #[arg(long, default_value = "office01")]
    pub robot_map: String,
    /// Initial pose of the mock robot, X,Y[,YAW] (metres, radians).
    #[arg(long, default_value = "0,0,0", allow_hyphen_values = true)]
    pub robot_start: String,
    /// Directory of the service binaries. Default: the directory of this `vitastar` binary.
    #[arg(long, value_name = "DIR")]
    pub bin_dir: Option<PathBuf>,
    /// Print the processes the profile starts on this host (one name a line: router,
    /// map-ingest, guidance-inference, astar-search, mock-robot) and exit without starting any.
    #[arg(long)]
    pub dry_run: bool,
}

fn source_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap_or(Path::new("."))
        .to_path_buf()
}

fn find_dir(explicit: Option<&Path>, env: &str, rel: &str) -> Option<PathBuf> {
    if let Some(p) = explicit {
        return Some(p.to_path_buf());
    }
    if let Some(p) = std::env::var_os(env) {
        return Some(PathBuf::from(p));
    }
    [PathBuf::from(rel), source_root().join(rel)]
        .into_iter()
        .find(|p| p.is_dir())
}

struct Service {
    name: &'static str,
    program: PathBuf,
    args: Vec<String>,
    child: Option<Child>,
    restarts: u32,
}

impl Service {
    fn start(&mut self) -> anyhow::Result<()> {
        let child = Command::new(&self.program)
            .args(&self.args)
            .stdin(Stdio::null())
            .spawn()
            .with_context(|| format!("cannot start {}", self.program.display()))?;
        info!(service = self.name, pid = child.id(), "started");
        println!("vitastar up: {} pid {}", self.name, child.id());
        self.child = Some(child);
        Ok(())
    }

    fn stop(&mut self, grace: Duration) {
        let Some(mut c) = self.child.take() else {
            return;
        };
        // SAFETY: kill(2) on the pid of our own child.
        unsafe {
            libc::kill(c.id() as libc::pid_t, libc::SIGTERM);
        }
        let deadline = Instant::now() + grace;
        while Instant::now() < deadline {
            if let Ok(Some(_)) = c.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        warn!(service = self.name, "did not stop in {grace:?}, killing it");
        let _ = c.kill();
        let _ = c.wait();
    }
}

/// The endpoint local clients use to reach a listen endpoint (`0.0.0.0` becomes `127.0.0.1`).
fn connect_endpoint(listen: &str) -> String {
    listen
        .replace("0.0.0.0", "127.0.0.1")
        .replace("[::]", "[::1]")
}

/// Whether a listen endpoint is on a loopback address (`tcp/127.0.0.1:7447`, `tcp/[::1]:7447`,
/// `tcp/localhost:7447`).
fn is_loopback(endpoint: &str) -> bool {
    let addr = endpoint.split_once('/').map_or(endpoint, |(_, a)| a);
    let host = addr.rsplit_once(':').map_or(addr, |(h, _)| h);
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost"
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// `$XDG_STATE_HOME/vitastar`, else `~/.local/state/vitastar`.
fn default_state_dir() -> anyhow::Result<PathBuf> {
    if let Some(d) = std::env::var_os("XDG_STATE_HOME").filter(|d| !d.is_empty()) {
        return Ok(PathBuf::from(d).join("vitastar"));
    }
    let home = std::env::var_os("HOME")
        .context("neither XDG_STATE_HOME nor HOME is set (pass --state-dir)")?;
    Ok(PathBuf::from(home).join(".local/state/vitastar"))
}

/// A usage error: printed, and exit code 2.
fn usage(msg: &str) -> anyhow::Result<ExitCode> {
    eprintln!("error: {msg}");
    Ok(ExitCode::from(exit::USAGE))
}

/// The credentials of a host without the router (gpu-box, onboard): made on the router's host,
/// copied here; nothing is written.
fn existing_credentials(state: &Path, acl: &Path, needed: &[&str]) -> anyhow::Result<Credentials> {
    let creds = Credentials {
        dir: state.join("credentials"),
        identities: vitastar_svc::credentials::identities(acl)?,
    };
    for id in needed {
        let f = creds.config_of(id)?;
        if !f.is_file() {
            bail!(
                "no credentials for `{id}` ({} is missing): copy the credentials directory of the router's host \
                 (written by `vitastar up --secure --profile router` or `vitastar credentials`) to {}",
                f.display(),
                creds.dir.display()
            );
        }
    }
    Ok(creds)
}

pub async fn run(args: UpArgs) -> anyhow::Result<ExitCode> {
    let profile = args.profile;
    let has_router = profile.has(ROUTER);
    if has_router && args.connect.is_some() {
        return usage(&format!(
            "-e/--connect is for the profiles without a router (gpu-box, onboard); the {} profile runs the router (use --listen)",
            profile.name()
        ));
    }
    if !has_router && (args.listen.is_some() || args.router_config.is_some()) {
        return usage(&format!(
            "the {} profile runs no router: --listen and --router-config are for standalone and router (connect with -e)",
            profile.name()
        ));
    }
    let listen = args
        .listen
        .clone()
        .unwrap_or_else(|| super::DEFAULT_ENDPOINT.into());
    if has_router && !args.secure && args.router_config.is_none() && !is_loopback(&listen) {
        return usage(&format!(
            "the open stack (no authentication) listens on loopback only, not on {listen}: use --secure"
        ));
    }
    // The processes of this host.
    let want_guidance = profile.has(GUIDANCE) && !args.no_guidance;
    let want_robot = profile.has(MOCK_ROBOT) && !args.no_mock_robot;
    let mut plan: Vec<&'static str> = profile
        .processes()
        .iter()
        .copied()
        .filter(|p| (*p != GUIDANCE || want_guidance) && (*p != MOCK_ROBOT || want_robot))
        .collect();
    if plan.is_empty() {
        return usage(&format!(
            "nothing to start: the {} profile is the mock robot alone and --no-mock-robot leaves it out (the ROS robot adapter runs under roslaunch: deploy/ros/vit_astar.launch)",
            profile.name()
        ));
    }
    let bin_dir = match &args.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()?
            .parent()
            .context("no directory of the vitastar binary")?
            .to_path_buf(),
    };
    let bin = |name: &str| -> anyhow::Result<PathBuf> {
        let p = bin_dir.join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
        if !p.is_file() {
            bail!(
                "cannot find {} (build the services: cargo build -p map-ingest -p astar-search -p guidance-inference -p mock-robot, or pass --bin-dir)",
                p.display()
            );
        }
        Ok(p)
    };
    let maps_dir = if profile.has(MAP_INGEST) {
        Some(
            find_dir(args.maps_dir.as_deref(), "VITASTAR_MAPS_DIR", "maps/mrpb")
                .context("cannot find the maps directory (pass --maps-dir)")?,
        )
    } else {
        None
    };
    let models: Vec<PathBuf> = if !want_guidance {
        vec![]
    } else if !args.models.is_empty() {
        args.models.clone()
    } else {
        let dir = find_dir(None, "VITASTAR_MODELS_DIR", "models");
        dir.map(|d| {
            ["vit.onnx", "cnn.onnx"]
                .iter()
                .map(|m| d.join(m))
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default()
    };
    if want_guidance && models.is_empty() {
        warn!(
            "no guidance models found (models/vit.onnx, models/cnn.onnx): guidance-inference not started; planner=astar works"
        );
        plan.retain(|p| *p != GUIDANCE);
    }
    keys::validate_id("robot id", &args.robot_id)?;
    if args.dry_run {
        for p in &plan {
            println!("{p}");
        }
        return Ok(ExitCode::SUCCESS);
    }

    // Where the processes of this host find the router.
    let endpoint = match &args.connect {
        Some(e) => e.clone(),
        None if has_router => connect_endpoint(&listen),
        None => super::DEFAULT_ENDPOINT.into(),
    };
    let mut common = ZenohArgs::client(&endpoint);
    common.cfg = args.service_cfg.clone();
    let state_dir = match (&args.state_dir, args.secure) {
        (Some(d), _) => Some(d.clone()),
        (None, true) => Some(default_state_dir()?),
        (None, false) => None,
    };
    // The identities this host's processes connect as (and `user`, who watches for readiness
    // where there is no router here).
    let mut identities: Vec<&str> = plan
        .iter()
        .filter_map(|p| match *p {
            MAP_INGEST => Some(keys::service::MAP_INGEST),
            GUIDANCE => Some(keys::service::GUIDANCE_INFERENCE),
            ASTAR => Some(keys::service::ASTAR_SEARCH),
            MOCK_ROBOT => Some(args.robot_id.as_str()),
            _ => None,
        })
        .collect();
    if !has_router {
        identities.push("user");
    }
    // --secure: the credentials, and each process's own client config.
    let secure = if let (true, Some(state)) = (args.secure, &state_dir) {
        let acl = vitastar_svc::credentials::find_acl(args.acl.as_deref())?;
        let creds = if has_router {
            vitastar_svc::credentials::write(state, &endpoint, &acl)?
        } else {
            existing_credentials(state, &acl, &identities)?
        };
        println!(
            "vitastar up: secure: access control {}; client configs in {} ({})",
            acl.display(),
            creds.dir.display(),
            creds
                .identities
                .iter()
                .map(|i| format!("{i}.json5"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        Some((acl, creds))
    } else {
        if has_router {
            println!(
                "vitastar up: open stack on {listen} (no authentication, no access control): anyone who can reach it may plan, change maps and command the robot; use --secure on a network"
            );
        }
        None
    };
    // The Zenoh flags of one process: its identity's config file under --secure (with the
    // router's endpoint of -e), else the common client flags.
    let zargs_of = |identity: &str| -> anyhow::Result<ZenohArgs> {
        Ok(match &secure {
            Some((_, creds)) => ZenohArgs {
                config: Some(creds.config_of(identity)?),
                connect: args.connect.iter().cloned().collect(),
                cfg: args.service_cfg.clone(),
                no_multicast_scouting: true,
                ..Default::default()
            },
            None => common.clone(),
        })
    };
    // The guidance hot path: guidance-inference and astar-search as peers (see
    // --no-guidance-link). Under --secure every message goes through the router, where the
    // access control sees it.
    let direct_link = !args.no_guidance_link && secure.is_none();
    let hot_args = |identity: &str| -> anyhow::Result<Vec<String>> {
        if !direct_link {
            return Ok(zargs_of(identity)?.to_cli_args());
        }
        let mut peer = common.clone();
        peer.mode = Some(ZenohMode::Peer);
        peer.listen = vec!["tcp/127.0.0.1:0".into()];
        Ok(peer.to_cli_args())
    };
    let mut services = Vec::new();
    for p in &plan {
        let (program, a) = match *p {
            ROUTER => continue,
            MAP_INGEST => (
                bin("map-ingest")?,
                [
                    zargs_of(keys::service::MAP_INGEST)?.to_cli_args(),
                    vec![
                        "--maps-dir".into(),
                        maps_dir
                            .as_ref()
                            .expect("map-ingest's maps")
                            .display()
                            .to_string(),
                    ],
                    state_dir
                        .iter()
                        .flat_map(|d| ["--state-dir".into(), d.join("maps").display().to_string()])
                        .collect(),
                ]
                .concat(),
            ),
            GUIDANCE => {
                let mut a = hot_args(keys::service::GUIDANCE_INFERENCE)?;
                for m in &models {
                    a.push("--model".into());
                    a.push(m.display().to_string());
                }
                (bin("guidance-inference")?, a)
            }
            ASTAR => (bin("astar-search")?, hot_args(keys::service::ASTAR_SEARCH)?),
            MOCK_ROBOT => {
                let mut a = zargs_of(&args.robot_id)?.to_cli_args();
                a.extend([
                    "--robot-id".into(),
                    args.robot_id.clone(),
                    "--map".into(),
                    args.robot_map.clone(),
                    format!("--start={}", args.robot_start),
                ]);
                (bin("mock-robot")?, a)
            }
            other => bail!("unknown process {other}"),
        };
        services.push(Service {
            name: p,
            program,
            args: a,
            child: None,
            restarts: 0,
        });
    }

    // The router, in this process; elsewhere a client session that watches the services come up.
    let observer = if has_router {
        let mut router_args = ZenohArgs {
            config: args.router_config.clone(),
            mode: Some(ZenohMode::Router),
            listen: vec![listen.clone()],
            no_multicast_scouting: true,
            ..Default::default()
        };
        if let Some((acl, creds)) = &secure {
            router_args.config = Some(acl.clone());
            router_args.cfg.push(format!(
                "transport/auth/usrpwd/dictionary_file:{:?}",
                creds.users_file().display().to_string()
            ));
        }
        let router = vitastar_svc::zenoh::open(router_args.to_config()?)
            .await
            .map_err(|e| anyhow::anyhow!("cannot start the router on {listen}: {e}"))?;
        let token = vitastar_svc::declare_alive(&router, keys::service::ROUTER).await?;
        println!("vitastar up: router listening on {listen}");
        (router, Some(token))
    } else {
        println!(
            "vitastar up: {} profile, connecting to the router at {endpoint}",
            profile.name()
        );
        // The services start at once and retry until the router answers; so does this watcher.
        for s in &mut services {
            s.start()?;
        }
        let watcher = zargs_of("user")?;
        match watcher.open(vitastar_svc::shutdown_signal()).await? {
            Some(session) => (session, None),
            None => {
                for s in services.iter_mut().rev() {
                    s.stop(Duration::from_secs(5));
                }
                return Ok(ExitCode::SUCCESS);
            }
        }
    };
    let (session, _router_token) = observer;

    for s in &mut services {
        if s.child.is_none() {
            s.start()?;
        }
    }
    let shutdown = vitastar_svc::shutdown_signal();
    tokio::pin!(shutdown);
    let names: Vec<&'static str> = services.iter().map(|s| s.name).collect();
    let mut ready = false;
    let started = Instant::now();
    let mut tick = tokio::time::interval(Duration::from_millis(500));
    let code = loop {
        tokio::select! {
            _ = &mut shutdown => break ExitCode::SUCCESS,
            _ = tick.tick() => {}
        }
        for s in &mut services {
            let exited = s.child.as_mut().and_then(|c| c.try_wait().ok().flatten());
            if let Some(status) = exited {
                s.child = None;
                if s.restarts >= 5 {
                    warn!(service = s.name, %status, "exited too often, not restarting");
                    continue;
                }
                s.restarts += 1;
                warn!(service = s.name, %status, restart = s.restarts, "exited, restarting");
                if let Err(e) = s.start() {
                    warn!("{e:#}");
                }
            }
        }
        if !ready {
            let mut up = 0;
            for n in &names {
                let key = keys::alive_any(n)?;
                if let Ok(r) = session
                    .liveliness()
                    .get(&key)
                    .timeout(Duration::from_millis(300))
                    .await
                    && r.recv_async().await.is_ok_and(|x| x.result().is_ok())
                {
                    up += 1;
                }
            }
            if up == names.len() {
                ready = true;
                println!(
                    "vitastar up: ready ({} profile, {} services, {:.1} s); try: vitastar query maps",
                    profile.name(),
                    names.len(),
                    started.elapsed().as_secs_f64()
                );
            }
        }
    };
    println!("vitastar up: stopping");
    for s in services.iter_mut().rev() {
        s.stop(Duration::from_secs(5));
    }
    vitastar_svc::close(session).await;
    println!("vitastar up: stopped");
    Ok(code)
}
