//! `vitastar up`: a Zenoh router (in this process) and the services and the mock robot as
//! separate processes, all on this machine, until Ctrl-C or SIGTERM.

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
/// Ctrl-C/SIGTERM. A service that dies is restarted (at most 5 times).
#[derive(clap::Args, Debug)]
pub struct UpArgs {
    /// Endpoint the router listens on (clients, the CLI and Python connect here).
    #[arg(short = 'l', long, default_value = super::DEFAULT_ENDPOINT)]
    pub listen: String,
    /// Zenoh JSON5 config of the router (e.g. deploy/zenoh/router-acl.json5). --listen still applies.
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

pub async fn run(args: UpArgs) -> anyhow::Result<ExitCode> {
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
    let zargs = common.to_cli_args();
    // The guidance hot path: guidance-inference and astar-search as peers (see --no-guidance-link).
    let hot_args = if args.no_guidance_link {
        zargs.clone()
    } else {
        let mut peer = common.clone();
        peer.mode = Some(ZenohMode::Peer);
        peer.listen = vec!["tcp/127.0.0.1:0".into()];
        peer.to_cli_args()
    };
    let mut services = vec![Service {
        name: "map-ingest",
        program: bin("map-ingest")?,
        args: [
            zargs.clone(),
            vec!["--maps-dir".into(), maps_dir.display().to_string()],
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
        let mut a = hot_args.clone();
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
        args: hot_args,
        child: None,
        restarts: 0,
    });
    if !args.no_mock_robot {
        let mut a = zargs.clone();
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
    let router_args = ZenohArgs {
        config: args.router_config.clone(),
        mode: Some(ZenohMode::Router),
        listen: vec![args.listen.clone()],
        no_multicast_scouting: true,
        ..Default::default()
    };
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
