//! Shared helpers for the process-spawning integration tests (`tests/*.rs`).
//!
//! Every helper is built so a test cannot hang or collide with another:
//!
//! - [`free_port`]: a loopback TCP port nobody in this process got before;
//! - [`build_bins`]: builds the named workspace binaries once per test process (`cargo build`,
//!   honouring `CARGO_TARGET_DIR` and the test's own profile) and [`bin_path`] locates them;
//! - [`Proc`]: a child process whose output goes to a log file and which is killed (SIGKILL)
//!   and reaped when dropped; [`Proc::kill9`], [`Proc::terminate`] and [`Proc::log`] for fault
//!   tests and failure messages;
//! - [`wait_until`] / [`wait_until_async`]: poll a condition until a deadline, never sleep blindly;
//! - [`Router`]: a `vitastar-router` on a free loopback port, multicast scouting off, optionally
//!   with a JSON5 config (ACL, TLS);
//! - [`client`]: a Zenoh client session to a router, multicast off;
//! - [`wait_alive`]: wait for a service's liveliness token;
//! - [`get_one`]: one query, one decoded reply (a message or an [`ErrorReply`]), with a timeout;
//! - [`Inbox`]: every message published on a key, decoded, for checks after the fact;
//! - [`run_ok`]: a helper command run to completion, its failure shown with its output.
//!
//! Paths: [`workspace_root`], [`maps_dir`] (the bundled MRPB maps), [`model_path`].

/// Hosts as network namespaces, a shaped robot link and its relay (the split deploy's tests
/// and benchmark).
pub mod netns;

use std::collections::HashSet;
use std::fs::File;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use vitastar_proto::{ErrorReply, Message, decode, keys};
pub use vitastar_svc::zenoh;
use vitastar_svc::zenoh::Session;

/// The workspace root (the directory holding the root `Cargo.toml`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// The bundled MRPB maps: `maps/mrpb/<id>/map.yaml`.
pub fn maps_dir() -> PathBuf {
    workspace_root().join("maps/mrpb")
}

/// The five MRPB map ids, smallest first.
pub const MRPB_MAPS: [&str; 5] = ["office01", "room02", "office02", "maze", "mall"];

/// The guidance model of a kind (`vit`, `cnn`) used by tests: `$VITASTAR_TEST_<KIND>_MODEL`
/// if set, else the shipped `models/<kind>.onnx`, else the tiny test model of the inference
/// crate (`guidance/tests/fixtures/tiny_<kind>.onnx`). Errors when none exists (never skips).
pub fn model_path(kind: &str) -> anyhow::Result<PathBuf> {
    let var = format!("VITASTAR_TEST_{}_MODEL", kind.to_uppercase());
    if let Some(p) = std::env::var_os(&var) {
        return Ok(PathBuf::from(p));
    }
    let root = workspace_root();
    for p in [
        root.join(format!("models/{kind}.onnx")),
        root.join(format!("guidance/tests/fixtures/tiny_{kind}.onnx")),
    ] {
        if p.is_file() {
            return Ok(p);
        }
    }
    bail!("no {kind} guidance model: set {var} or add models/{kind}.onnx")
}

/// A loopback TCP port that was free a moment ago and was not handed out before in this process.
pub fn free_port() -> u16 {
    static TAKEN: OnceLock<Mutex<HashSet<u16>>> = OnceLock::new();
    let taken = TAKEN.get_or_init(Default::default);
    loop {
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        if taken.lock().unwrap().insert(port) {
            return port;
        }
    }
}

/// The cargo target directory the test binaries live in.
pub fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("target"))
}

/// `debug` or `release`: the profile this test binary was built with (binaries are built alike).
pub fn profile() -> &'static str {
    if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    }
}

/// Where a workspace binary is.
pub fn bin_path(name: &str) -> PathBuf {
    target_dir()
        .join(profile())
        .join(format!("{name}{}", std::env::consts::EXE_SUFFIX))
}

/// Builds the whole workspace once per test process, with the selection `cargo test --workspace`
/// and `scripts/test.sh` use (`--workspace --all-targets`; release builds, the benchmarks,
/// use `--workspace --bins`): every package of the workspace is
/// then built with the same unified features, so this finds the artifacts of the test build and
/// only checks them. (Building single packages with `-p` would unify features differently and
/// rebuild Zenoh and tract in another configuration.)
///
/// With `VITASTAR_E2E_PREBUILT=1` nothing is built: the binaries already in the target folder
/// are used as they are (for running one test while other parts of the tree do not build).
pub fn build_workspace() -> anyhow::Result<()> {
    static BUILT: OnceLock<Result<(), String>> = OnceLock::new();
    BUILT
        .get_or_init(|| {
            if std::env::var_os("VITASTAR_E2E_PREBUILT").is_some_and(|v| v == "1") {
                return Ok(());
            }
            let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
            let mut cmd = Command::new(cargo);
            cmd.current_dir(workspace_root())
                .args(["build", "--quiet", "--workspace"]);
            if profile() == "release" {
                // The benchmarks: `cargo build --release --workspace --bins` (see the README).
                cmd.args(["--release", "--bins"]);
            } else {
                cmd.arg("--all-targets");
            }
            match cmd.status() {
                Ok(s) if s.success() => Ok(()),
                Ok(s) => Err(format!("cargo build of the workspace failed: {s}")),
                Err(e) => Err(format!("cannot run cargo: {e}")),
            }
        })
        .clone()
        .map_err(anyhow::Error::msg)
}

/// A directory for one test's logs and files, removed on drop unless `VITASTAR_KEEP_LOGS` is set.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let p = std::env::temp_dir().join(format!("vitastar-e2e-{}-{tag}-{n}", std::process::id()));
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if std::env::var_os("VITASTAR_KEEP_LOGS").is_none() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A child process, killed and reaped on drop. Its stdout and stderr go to `<dir>/<name>.log`.
pub struct Proc {
    pub name: String,
    child: Option<Child>,
    log: PathBuf,
    program: PathBuf,
    args: Vec<String>,
    envs: Vec<(String, String)>,
}

impl Proc {
    /// Starts `program args...` with extra environment variables; logs go to `dir`.
    pub fn spawn(
        name: &str,
        program: &Path,
        args: &[String],
        envs: &[(&str, &str)],
        dir: &Path,
    ) -> anyhow::Result<Proc> {
        let mut p = Proc {
            name: name.to_string(),
            child: None,
            log: dir.join(format!("{name}.log")),
            program: program.to_path_buf(),
            args: args.to_vec(),
            envs: envs
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
        };
        p.start()?;
        Ok(p)
    }

    /// Starts a workspace binary (see [`bin_path`]).
    pub fn bin(name: &str, bin: &str, args: &[String], dir: &Path) -> anyhow::Result<Proc> {
        Self::spawn(name, &bin_path(bin), args, &[], dir)
    }

    fn start(&mut self) -> anyhow::Result<()> {
        let log = File::options().create(true).append(true).open(&self.log)?;
        let mut cmd = Command::new(&self.program);
        cmd.args(&self.args)
            .stdin(Stdio::null())
            .stdout(log.try_clone()?)
            .stderr(log);
        if std::env::var_os("RUST_LOG").is_none() {
            cmd.env("RUST_LOG", "info");
        }
        for (k, v) in &self.envs {
            cmd.env(k, v);
        }
        let child = cmd
            .spawn()
            .with_context(|| format!("cannot start {}", self.program.display()))?;
        self.child = Some(child);
        Ok(())
    }

    /// The process id (None once it was killed).
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(|c| c.id())
    }

    /// SIGKILL and reap.
    pub fn kill9(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// SIGTERM; waits up to `timeout` for the exit, then SIGKILL. Returns the exit status code
    /// (None when it had to be killed or died of a signal).
    pub fn terminate(&mut self, timeout: Duration) -> Option<i32> {
        let mut c = self.child.take()?;
        let _ = Command::new("kill")
            .args(["-TERM", &c.id().to_string()])
            .status();
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if let Ok(Some(s)) = c.try_wait() {
                return s.code();
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = c.kill();
        let _ = c.wait();
        None
    }

    /// Starts the same command again (after a kill), appending to the same log.
    pub fn restart(&mut self) -> anyhow::Result<()> {
        self.kill9();
        self.start()
    }

    /// The exit code if the process has exited.
    pub fn try_exit(&mut self) -> Option<Option<i32>> {
        self.child
            .as_mut()
            .and_then(|c| c.try_wait().ok().flatten())
            .map(|s| s.code())
    }

    /// Everything the process wrote so far.
    pub fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill9();
    }
}

/// The move_base cancels `tests/ros/mock_move_base.py` (run as `mb`) printed for goal `goal` of
/// robot `robot`, from its `CANCEL <move_base goal id> <unix time>` lines: (id, time of arrival).
pub fn move_base_cancels(mb: &Proc, robot: &str, goal: u64) -> Vec<(String, f64)> {
    let prefix = format!("vitastar-{robot}-{goal}-");
    mb.log()
        .lines()
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w.len() == 3 && w[0] == "CANCEL" && w[1].starts_with(&prefix))
                .then(|| (w[1].to_string(), w[2].parse().unwrap()))
        })
        .collect()
}

/// Twists a `rostopic echo` of a velocity topic (run as `echo`) printed.
pub fn twists_echoed(echo: &Proc) -> usize {
    echo.log().matches("linear:").count()
}

/// Polls `cond` every 20 ms until it holds or `timeout` passes; returns whether it held.
pub fn wait_until(timeout: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let deadline = Instant::now() + timeout;
    loop {
        if cond() {
            return true;
        }
        if Instant::now() >= deadline {
            return false;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Async [`wait_until`]: polls `cond` every 50 ms until it returns `Some` or `timeout` passes.
pub async fn wait_until_async<T, F, Fut>(timeout: Duration, mut cond: F) -> Option<T>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = Option<T>>,
{
    let deadline = Instant::now() + timeout;
    loop {
        let remaining = deadline.saturating_duration_since(Instant::now());
        if let Ok(Some(v)) =
            tokio::time::timeout(remaining.max(Duration::from_millis(1)), cond()).await
        {
            return Some(v);
        }
        if Instant::now() >= deadline {
            return None;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The Zenoh flags of a client of the router at `endpoint` (multicast off).
pub fn client_args(endpoint: &str) -> Vec<String> {
    vitastar_svc::ZenohArgs::client(endpoint).to_cli_args()
}

/// A `vitastar-router` on a free loopback port.
pub struct Router {
    pub proc: Proc,
    pub port: u16,
}

impl Router {
    /// Starts a router listening on `tcp/127.0.0.1:<free port>`, with `config` (a JSON5 file)
    /// when given; waits until it accepts TCP connections.
    pub fn start(dir: &Path, config: Option<&Path>) -> anyhow::Result<Router> {
        let port = free_port();
        Self::start_on(dir, config, port)
    }

    /// Same, on a given port (to restart a router where its clients expect it).
    pub fn start_on(dir: &Path, config: Option<&Path>, port: u16) -> anyhow::Result<Router> {
        Self::start_with(dir, config, port, &[])
    }

    /// Same, with extra router arguments (e.g. `--cfg KEY:VALUE` overrides of the config file).
    pub fn start_with(
        dir: &Path,
        config: Option<&Path>,
        port: u16,
        extra: &[String],
    ) -> anyhow::Result<Router> {
        let mut args = vec![
            "--listen".to_string(),
            format!("tcp/127.0.0.1:{port}"),
            "--no-multicast-scouting".into(),
        ];
        if let Some(c) = config {
            args.push("--config".into());
            args.push(c.display().to_string());
        }
        args.extend(extra.iter().cloned());
        let proc = Proc::bin("router", "vitastar-router", &args, dir)?;
        let r = Router { proc, port };
        if !wait_until(Duration::from_secs(20), || {
            std::net::TcpStream::connect(("127.0.0.1", port)).is_ok()
        }) {
            bail!(
                "router did not listen on {port} within 20 s:\n{}",
                r.proc.log()
            );
        }
        Ok(r)
    }

    /// `tcp/127.0.0.1:<port>`.
    pub fn endpoint(&self) -> String {
        format!("tcp/127.0.0.1:{}", self.port)
    }
}

/// A Zenoh client session to `endpoint` (multicast off), with extra `--cfg`-style entries.
pub async fn client(endpoint: &str, extra: &[(&str, &str)]) -> anyhow::Result<Session> {
    let mut args = vitastar_svc::ZenohArgs::client(endpoint);
    for (k, v) in extra {
        args.cfg.push(format!("{k}:{v}"));
    }
    let cfg = args.to_config()?;
    zenoh::open(cfg)
        .await
        .map_err(|e| anyhow::anyhow!("cannot open a client session to {endpoint}: {e}"))
}

/// Waits until `service` holds a liveliness token (`vitastar/alive/<service>/*`).
pub async fn wait_alive(session: &Session, service: &str, timeout: Duration) -> anyhow::Result<()> {
    let key = keys::alive_any(service)?;
    let found = wait_until_async(timeout, || async {
        let replies = session
            .liveliness()
            .get(&key)
            .timeout(Duration::from_millis(500))
            .await
            .ok()?;
        replies
            .recv_async()
            .await
            .ok()
            .and_then(|r| r.result().ok().map(|_| ()))
    })
    .await;
    found.with_context(|| format!("{service} did not come up within {timeout:?}"))
}

/// What one query got back.
#[derive(Debug)]
pub enum Got<T> {
    Ok(T),
    /// An error reply.
    Err(ErrorReply),
    /// No reply at all within the timeout (no queryable matched).
    NoReply,
}

impl<T: std::fmt::Debug> Got<T> {
    pub fn unwrap(self) -> T {
        match self {
            Got::Ok(t) => t,
            other => panic!("expected a reply, got {other:?}"),
        }
    }
    pub fn unwrap_err(self) -> ErrorReply {
        match self {
            Got::Err(e) => e,
            other => panic!("expected an error reply, got {other:?}"),
        }
    }
}

/// One get on `selector` (with an optional payload); decodes the first reply. An error reply
/// that is not an [`ErrorReply`] (e.g. Zenoh's own "Timeout") becomes one with code TIMEOUT
/// and its text.
pub async fn get_one<T: Message>(
    session: &Session,
    selector: &str,
    payload: Option<Vec<u8>>,
    timeout: Duration,
) -> anyhow::Result<Got<T>> {
    let mut get = session.get(selector).timeout(timeout);
    if let Some(p) = payload {
        get = get.payload(p);
    }
    let replies = get
        .await
        .map_err(|e| anyhow::anyhow!("get {selector}: {e}"))?;
    let Ok(reply) = replies.recv_async().await else {
        return Ok(Got::NoReply);
    };
    Ok(match reply.result() {
        Ok(sample) => Got::Ok(
            decode::<T>(&sample.payload().to_bytes())
                .with_context(|| format!("reply of {selector}"))?,
        ),
        Err(err) => Got::Err(vitastar_svc::reply::error_reply(&err.payload().to_bytes())),
    })
}

/// Every message of type `T` published on one key since [`Inbox::subscribe`] (a sample that
/// does not decode as a `T` is logged and dropped). Dropping it ends the subscription.
pub struct Inbox<T> {
    received: std::sync::Arc<Mutex<Vec<T>>>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
}

impl<T: Message + Clone + Send + 'static> Inbox<T> {
    /// Subscribes to `key`; panics when the subscription fails.
    pub async fn subscribe(session: &Session, key: &str) -> Inbox<T> {
        let received = std::sync::Arc::new(Mutex::new(Vec::new()));
        let sink = received.clone();
        let _subscriber = vitastar_svc::subscribe::subscribe(session, key, move |_, msg: T| {
            sink.lock().unwrap().push(msg)
        })
        .await
        .unwrap_or_else(|e| panic!("cannot subscribe to {key}: {e}"));
        Inbox {
            received,
            _subscriber,
        }
    }

    /// The messages received so far, in arrival order.
    pub fn all(&self) -> Vec<T> {
        self.received.lock().unwrap().clone()
    }
}

/// Runs `cmd` to completion and returns its output; panics with `missing` when it cannot be
/// started and with `failed`, its stdout and its stderr when it exits unsuccessfully.
#[track_caller]
pub fn run_ok(cmd: &mut Command, missing: &str, failed: &str) -> std::process::Output {
    let out = cmd.output().expect(missing);
    assert!(
        out.status.success(),
        "{failed}\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// What [`Stack::start`] starts.
#[derive(Clone, Debug)]
pub struct StackOptions {
    /// Maps map-ingest serves: MRPB map ids (from [`maps_dir`]) or `ID=FILE.yaml`.
    pub maps: Vec<String>,
    /// Guidance model kinds guidance-inference serves (none: it is not started).
    pub guidance: Vec<String>,
    /// Start astar-search.
    pub astar: bool,
    /// Extra arguments of astar-search.
    pub astar_args: Vec<String>,
    /// Extra arguments of guidance-inference.
    pub guidance_args: Vec<String>,
    /// A JSON5 config for the router (ACL, TLS).
    pub router_config: Option<PathBuf>,
    /// Extra `--cfg KEY:VALUE` entries for every service (e.g. credentials).
    pub service_cfg: Vec<String>,
    /// The guidance hot path as a direct link: guidance-inference and astar-search run in peer
    /// mode, guidance-inference listens on its own loopback port and astar-search connects to it
    /// as well as to the router, so guidance replies skip the router hop.
    pub guidance_link: bool,
}

impl Default for StackOptions {
    fn default() -> Self {
        Self {
            maps: vec!["office01".into()],
            guidance: vec![],
            astar: true,
            astar_args: vec![],
            guidance_args: vec![],
            router_config: None,
            service_cfg: vec![],
            guidance_link: false,
        }
    }
}

/// A router and the services, as separate processes connected to it in client mode. Dropping
/// it kills everything (services first, the router last).
pub struct Stack {
    pub map_ingest: Option<Proc>,
    pub guidance: Option<Proc>,
    pub astar: Option<Proc>,
    pub router: Router,
    pub opts: StackOptions,
    pub dir: TempDir,
    /// The endpoint guidance-inference listens on when `opts.guidance_link` is set.
    pub guidance_endpoint: Option<String>,
}

impl Stack {
    /// Builds the binaries (once), starts the router and the services, and waits for every
    /// service's liveliness token (60 s at most: the first start of guidance-inference loads
    /// the models).
    pub async fn start(opts: StackOptions) -> anyhow::Result<Stack> {
        build_workspace()?;
        let dir = TempDir::new("stack");
        let router = Router::start(dir.path(), opts.router_config.as_deref())?;
        let mut stack = Stack {
            map_ingest: None,
            guidance: None,
            astar: None,
            router,
            guidance_endpoint: opts
                .guidance_link
                .then(|| format!("tcp/127.0.0.1:{}", free_port())),
            opts,
            dir,
        };
        if !stack.opts.maps.is_empty() {
            stack.map_ingest = Some(stack.spawn_map_ingest()?);
        }
        if !stack.opts.guidance.is_empty() {
            stack.guidance = Some(stack.spawn_guidance()?);
        }
        if stack.opts.astar {
            stack.astar = Some(stack.spawn_astar()?);
        }
        stack.wait_all(Duration::from_secs(60)).await?;
        Ok(stack)
    }

    /// [`Stack::start`], and a client session to its router; panics when either fails.
    pub async fn with_client(opts: StackOptions) -> (Stack, Session) {
        let stack = Stack::start(opts).await.unwrap();
        let session = stack.client().await.unwrap();
        (stack, session)
    }

    fn service_args(&self) -> Vec<String> {
        self.service_args_with(client_args(&self.router.endpoint()))
    }

    /// Peer-mode arguments: connected to the router and to `connect`, listening on `listen`.
    fn peer_args(&self, listen: &str, connect: &[&str]) -> Vec<String> {
        let mut z = vitastar_svc::ZenohArgs::client(self.router.endpoint());
        z.mode = Some(vitastar_svc::ZenohMode::Peer);
        z.connect.extend(connect.iter().map(|c| c.to_string()));
        z.listen = vec![listen.to_string()];
        self.service_args_with(z.to_cli_args())
    }

    fn service_args_with(&self, mut a: Vec<String>) -> Vec<String> {
        for c in &self.opts.service_cfg {
            a.push("--cfg".into());
            a.push(c.clone());
        }
        a
    }

    fn spawn_map_ingest(&self) -> anyhow::Result<Proc> {
        let mut a = self.service_args();
        for id in &self.opts.maps {
            a.push("--map".into());
            if id.contains('=') {
                a.push(id.clone());
            } else {
                a.push(format!(
                    "{id}={}",
                    maps_dir().join(id).join("map.yaml").display()
                ));
            }
        }
        Proc::bin("map-ingest", "map-ingest", &a, self.dir.path())
    }

    fn spawn_guidance(&self) -> anyhow::Result<Proc> {
        let mut a = match &self.guidance_endpoint {
            Some(e) => self.peer_args(e, &[]),
            None => self.service_args(),
        };
        for kind in &self.opts.guidance {
            a.push("--model".into());
            a.push(model_path(kind)?.display().to_string());
        }
        a.extend(self.opts.guidance_args.iter().cloned());
        Proc::bin(
            "guidance-inference",
            "guidance-inference",
            &a,
            self.dir.path(),
        )
    }

    fn spawn_astar(&self) -> anyhow::Result<Proc> {
        let mut a = match &self.guidance_endpoint {
            Some(e) => self.peer_args("tcp/127.0.0.1:0", &[e]),
            None => self.service_args(),
        };
        a.extend(self.opts.astar_args.iter().cloned());
        Proc::bin("astar-search", "astar-search", &a, self.dir.path())
    }

    /// Waits for the liveliness token of every running service.
    pub async fn wait_all(&self, timeout: Duration) -> anyhow::Result<()> {
        let s = self.client().await?;
        let r = async {
            for (p, svc) in [
                (&self.map_ingest, keys::service::MAP_INGEST),
                (&self.guidance, keys::service::GUIDANCE_INFERENCE),
                (&self.astar, keys::service::ASTAR_SEARCH),
            ] {
                if p.is_some() {
                    wait_alive(&s, svc, timeout)
                        .await
                        .map_err(|e| anyhow::anyhow!("{e}\n--- logs ---\n{}", self.logs()))?;
                }
            }
            Ok(())
        }
        .await;
        let _ = s.close().await;
        r
    }

    /// A client session to the router (with the services' extra config).
    pub async fn client(&self) -> anyhow::Result<Session> {
        let extra: Vec<(&str, &str)> = self
            .opts
            .service_cfg
            .iter()
            .filter_map(|c| c.split_once(':'))
            .collect();
        client(&self.router.endpoint(), &extra).await
    }

    /// Kills map-ingest (SIGKILL).
    pub fn kill_map_ingest(&mut self) {
        if let Some(p) = &mut self.map_ingest {
            p.kill9();
        }
    }

    /// Kills guidance-inference (SIGKILL).
    pub fn kill_guidance(&mut self) {
        if let Some(p) = &mut self.guidance {
            p.kill9();
        }
    }

    /// Restarts a killed service with the same arguments.
    pub fn restart(proc: &mut Option<Proc>) -> anyhow::Result<()> {
        proc.as_mut()
            .context("service not part of this stack")?
            .restart()
    }

    /// Every process's log, for failure messages.
    pub fn logs(&self) -> String {
        let mut s = String::new();
        for p in [&self.map_ingest, &self.guidance, &self.astar]
            .into_iter()
            .flatten()
        {
            s.push_str(&format!("=== {} ===\n{}\n", p.name, p.log()));
        }
        s.push_str(&format!("=== router ===\n{}\n", self.router.proc.log()));
        s
    }
}

/// Loads a bundled MRPB map and its planning grid with the services' default grid options.
pub fn load_mrpb(
    id: &str,
) -> anyhow::Result<(vitastar_core::OccupancyMap, vitastar_core::PlanningMap)> {
    let occ = vitastar_core::mapio::load_map_yaml(maps_dir().join(id).join("map.yaml"))?;
    let pm =
        vitastar_core::PlanningMap::from_occupancy(&occ, &vitastar_core::GridOptions::default())?;
    Ok((occ, pm))
}

/// `n` deterministic start/goal pairs on a map as world poses (cell centres, yaw 0 at the
/// start and `goal_yaw` at the goal), from the benchmark protocol (min separation 0.3 of the
/// diagonal, so every pair has a path).
pub fn world_pairs(
    pm: &vitastar_core::PlanningMap,
    n: usize,
    seed: u64,
) -> Vec<(vitastar_proto::PoseSpec, vitastar_proto::PoseSpec)> {
    let pairs = vitastar_core::query_pairs::random_pairs(&pm.grid, n, seed, 0.3).expect("pairs");
    pairs
        .iter()
        .map(|p| {
            let (sx, sy) = pm.info.cell_to_world(p.start);
            let (gx, gy) = pm.info.cell_to_world(p.goal);
            (
                vitastar_proto::PoseSpec::new(sx, sy, Some(0.0)),
                vitastar_proto::PoseSpec::new(gx, gy, Some(1.0)),
            )
        })
        .collect()
}

/// The in-process plan for the same query the services answer (`guidance`: the guidance map
/// for guided planners, computed in-process by the caller), with the services' defaults
/// (tolerance 0, alpha `auto` for the map's size, path shortening on). Goals must carry a yaw.
pub fn in_process_plan(
    pm: &vitastar_core::PlanningMap,
    start: vitastar_proto::PoseSpec,
    goal: vitastar_proto::PoseSpec,
    guidance: Option<&[f32]>,
) -> Result<vitastar_core::plan::PathPlan, vitastar_core::PlanError> {
    use vitastar_core::Pose2;
    let mut searcher = vitastar_core::Searcher::new(&pm.grid);
    let mode = match guidance {
        Some(cost) => vitastar_core::Mode::Guided {
            cost,
            alpha: vitastar_core::search::alpha::alpha_for_size(pm.grid.width, pm.grid.height),
        },
        None => vitastar_core::Mode::AStar,
    };
    vitastar_core::plan::plan_world(
        pm,
        &mut searcher,
        Pose2::new(start.x, start.y, start.yaw.unwrap_or(0.0)),
        Pose2::new(goal.x, goal.y, goal.yaw.expect("goal yaw")),
        mode,
        &vitastar_core::plan::PlanOptions::default(),
    )
}

/// The Zenoh shared-memory segments (`/dev/shm/*.zenoh`) process `pid` has mapped, from
/// `/proc/PID/maps` (Linux): a receiver maps the sender's segment when a message reaches it in
/// shared memory, so two processes that share one have exchanged data that way.
pub fn shm_segments(pid: u32) -> std::collections::BTreeSet<String> {
    std::fs::read_to_string(format!("/proc/{pid}/maps"))
        .unwrap_or_default()
        .lines()
        .filter_map(|l| l.split_whitespace().nth(5))
        .filter(|p| p.starts_with("/dev/shm/") && p.ends_with(".zenoh"))
        .map(str::to_string)
        .collect()
}

/// Queries `vitastar/plan` with selector parameters.
pub async fn query_plan(
    session: &Session,
    map: &str,
    start: vitastar_proto::PoseSpec,
    goal: vitastar_proto::PoseSpec,
    planner: vitastar_proto::Planner,
    timeout: Duration,
) -> anyhow::Result<Got<vitastar_proto::Plan>> {
    let req = vitastar_proto::PlanRequest::new(map, start, goal, planner);
    get_one(
        session,
        &format!("{}?{}", keys::PLAN, req.to_params()),
        None,
        timeout,
    )
    .await
}

/// An A* plan on office01 that must come back (20 s deadline).
pub async fn office01_astar_plan(
    session: &Session,
    start: vitastar_proto::PoseSpec,
    goal: vitastar_proto::PoseSpec,
) -> vitastar_proto::Plan {
    let got = query_plan(
        session,
        "office01",
        start,
        goal,
        vitastar_proto::Planner::Astar,
        Duration::from_secs(20),
    )
    .await
    .expect("plan query");
    got.unwrap()
}

/// Starts the mock robot `mock` on office01 at 20x speed, connected to `endpoint`, with
/// `extra` flags, in `dir`.
pub fn mock_robot(endpoint: &str, extra: &[&str], dir: &std::path::Path) -> anyhow::Result<Proc> {
    let mut args = client_args(endpoint);
    args.extend(
        [
            "--robot-id",
            "mock",
            "--map",
            "office01",
            "--time-scale",
            "20",
        ]
        .map(String::from),
    );
    args.extend(extra.iter().map(|a| a.to_string()));
    Proc::bin("mock-robot", "mock-robot", &args, dir)
}

/// The revision map-ingest serves map `id` at (revisions are unique across restarts, not
/// numbered from 1: see map-ingest).
pub async fn map_revision(s: &Session, id: &str) -> u64 {
    get_one::<vitastar_proto::MapMsg>(s, &keys::map(id).unwrap(), None, Duration::from_secs(20))
        .await
        .unwrap()
        .unwrap()
        .revision
}

/// The bytes of a hex string (two digits a byte), as the Python test clients print payloads.
pub fn from_hex(hex: &str) -> Vec<u8> {
    (0..hex.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap())
        .collect()
}
