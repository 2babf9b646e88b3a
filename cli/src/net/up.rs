//! `vitastar up`: a Zenoh router (in this process) and the services and the mock robot as
//! separate processes, all on this machine, until Ctrl-C or SIGTERM.
//!
//! With `--secure` the router runs the deploy's access-control file
//! (`deploy/zenoh/router-acl.json5`, the compose deploy's), every session must authenticate, and
//! each service and the mock robot connects with its own identity from the state directory's
//! credentials (see [`vitastar_svc::credentials`]). Without it the stack is open (no authentication, no
//! access control) and may listen on loopback only.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use tracing::{info, warn};
use vitastar_proto::keys;
use vitastar_svc::{ZenohArgs, ZenohMode};

/// Start the whole stack locally: router, map-ingest (the bundled MRPB maps office01, room02,
/// office02, maze, mall), guidance-inference (when models are found), astar-search and a mock
/// robot. Prints `vitastar up: ready` once every service is up; stops everything on
/// Ctrl-C/SIGTERM. A service that dies is restarted (at most 5 times). Without --secure the
/// stack is open and listens on loopback only.
#[derive(clap::Args, Debug)]
pub struct UpArgs {
    /// Endpoint the router listens on (clients, the CLI and Python connect here). A non-loopback
    /// address needs --secure (or a --router-config with access control).
    #[arg(short = 'l', long, default_value = super::DEFAULT_ENDPOINT)]
    pub listen: String,
    /// Authenticate every session and enforce the deploy's per-role access control (the
    /// router's config is the --acl file); the credentials are made in --state-dir and
    /// `<state-dir>/credentials/<identity>.json5` is the client config of each identity (use
    /// `-c <state-dir>/credentials/user.json5` with `vitastar query`).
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
    /// Send guidance through the router instead of over a direct link. By default
    /// guidance-inference and astar-search run in peer mode, each listening on a free loopback
    /// port, and find each other through the router (gossip), so guidance maps (2 bytes a cell)
    /// skip the router hop; queries and everything else still go through the router. Use this
    /// when the router's access control must see the guidance traffic too.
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

pub async fn run(args: UpArgs) -> anyhow::Result<ExitCode> {
    if !args.secure && args.router_config.is_none() && !is_loopback(&args.listen) {
        eprintln!(
            "error: the open stack (no authentication) listens on loopback only, not on {}: use --secure",
            args.listen
        );
        return Ok(ExitCode::from(crate::exit::USAGE));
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
    let maps_dir = find_dir(args.maps_dir.as_deref(), "VITASTAR_MAPS_DIR", "maps/mrpb")
        .context("cannot find the maps directory (pass --maps-dir)")?;
    let models: Vec<PathBuf> = if args.no_guidance {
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
    keys::validate_id("robot id", &args.robot_id)?;

    let endpoint = connect_endpoint(&args.listen);
    let mut common = ZenohArgs::client(&endpoint);
    common.cfg = args.service_cfg.clone();
    let state_dir = match (&args.state_dir, args.secure) {
        (Some(d), _) => Some(d.clone()),
        (None, true) => Some(default_state_dir()?),
        (None, false) => None,
    };
    // --secure: the credentials, and each process's own client config.
    let secure = if let (true, Some(state)) = (args.secure, &state_dir) {
        let acl = vitastar_svc::credentials::find_acl(args.acl.as_deref())?;
        let creds = vitastar_svc::credentials::write(state, &endpoint, &acl)?;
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
        println!(
            "vitastar up: open stack on {} (no authentication, no access control): anyone who can reach it may plan, change maps and command the robot; use --secure on a network",
            args.listen
        );
        None
    };
    // The arguments of one process: its identity's config file under --secure, else the
    // common client flags.
    let zargs_of = |identity: &str| -> anyhow::Result<Vec<String>> {
        Ok(match &secure {
            Some((_, creds)) => {
                let mut z = ZenohArgs {
                    config: Some(creds.config_of(identity)?),
                    cfg: args.service_cfg.clone(),
                    ..Default::default()
                };
                z.no_multicast_scouting = true;
                z.to_cli_args()
            }
            None => common.to_cli_args(),
        })
    };
    // The guidance hot path: guidance-inference and astar-search as peers (see
    // --no-guidance-link). Under --secure every message goes through the router, where the
    // access control sees it.
    let direct_link = !args.no_guidance_link && secure.is_none();
    let hot_args = |identity: &str| -> anyhow::Result<Vec<String>> {
        if !direct_link {
            return zargs_of(identity);
        }
        let mut peer = common.clone();
        peer.mode = Some(ZenohMode::Peer);
        peer.listen = vec!["tcp/127.0.0.1:0".into()];
        Ok(peer.to_cli_args())
    };
    let mut services = vec![Service {
        name: "map-ingest",
        program: bin("map-ingest")?,
        args: [
            zargs_of(keys::service::MAP_INGEST)?,
            vec!["--maps-dir".into(), maps_dir.display().to_string()],
            state_dir
                .iter()
                .flat_map(|d| ["--state-dir".into(), d.join("maps").display().to_string()])
                .collect(),
        ]
        .concat(),
        child: None,
        restarts: 0,
    }];
    if models.is_empty() {
        if !args.no_guidance {
            warn!(
                "no guidance models found (models/vit.onnx, models/cnn.onnx): guidance-inference not started; planner=astar works"
            );
        }
    } else {
        let mut a = hot_args(keys::service::GUIDANCE_INFERENCE)?;
        for m in &models {
            a.push("--model".into());
            a.push(m.display().to_string());
        }
        services.push(Service {
            name: "guidance-inference",
            program: bin("guidance-inference")?,
            args: a,
            child: None,
            restarts: 0,
        });
    }
    services.push(Service {
        name: "astar-search",
        program: bin("astar-search")?,
        args: hot_args(keys::service::ASTAR_SEARCH)?,
        child: None,
        restarts: 0,
    });
    if !args.no_mock_robot {
        let mut a = zargs_of(&args.robot_id)?;
        a.extend([
            "--robot-id".into(),
            args.robot_id.clone(),
            "--map".into(),
            args.robot_map.clone(),
            format!("--start={}", args.robot_start),
        ]);
        services.push(Service {
            name: "mock-robot",
            program: bin("mock-robot")?,
            args: a,
            child: None,
            restarts: 0,
        });
    }

    // The router, in this process.
    let mut router_args = ZenohArgs {
        config: args.router_config.clone(),
        mode: Some(ZenohMode::Router),
        listen: vec![args.listen.clone()],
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
        .map_err(|e| anyhow::anyhow!("cannot start the router on {}: {e}", args.listen))?;
    let _router_token = vitastar_svc::declare_alive(&router, keys::service::ROUTER).await?;
    println!("vitastar up: router listening on {}", args.listen);

    for s in &mut services {
        s.start()?;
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
                if let Ok(r) = router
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
                    "vitastar up: ready ({} services, {:.1} s); try: vitastar query maps",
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
    vitastar_svc::close(router).await;
    println!("vitastar up: stopped");
    Ok(code)
}
