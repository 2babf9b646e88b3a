//! # vitastar-svc
//!
//! What every ViT-A* service (and the `vitastar` command) shares:
//!
//! - [`ZenohArgs`]: the same Zenoh flags for every binary (`-c/--config`, `-m/--mode`,
//!   `-e/--connect`, `-l/--listen`, `--no-multicast-scouting`, `--cfg KEY:VALUE`), honouring
//!   `ZENOH_CONFIG`; [`ZenohArgs::open`] opens the session (retrying while a router is not up yet).
//! - [`args`]: the planning flags (grid, α, tolerance, expansion limit, shortening), declared
//!   once for the `vitastar` command and astar-search.
//! - [`init_tracing`]: `tracing` logs to stderr, `RUST_LOG` honoured, `zenoh=warn` unless said
//!   otherwise.
//! - [`shutdown_signal`]: resolves on SIGINT or SIGTERM (`docker stop` sends SIGTERM).
//! - [`declare_alive`]: the liveliness token `vitastar/alive/<service>/<instance>`.
//! - [`reply`]: encode-and-reply and encode-and-put, so every service answers and publishes in
//!   the same way (msgpack with the `application/octet-stream;msgpack` encoding; errors as
//!   [`vitastar_proto::ErrorReply`]).
//! - [`subscribe`]: subscriptions handing decoded messages to a handler, and the map-changed
//!   watch of the services that cache maps.
//! - [`alloc`]: the process memory policy of the binaries that plan.
//! - [`credentials`]: the secure deploy's passwords and per-identity client configurations.
//! - [`lru`]: the small least-recently-used cache that bounds the services' caches.
//!
//! The crate also ships the binary `vitastar-router` (`src/bin/vitastar-router.rs`, its loop in
//! [`router`]): a Zenoh router, that is a session in router mode configured with the services'
//! flags. Tests, `vitastar up` and the compose file use it instead of `zenohd`.

use std::future::Future;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, bail};
use tracing::{info, warn};
use zenoh::Session;

pub mod alloc;
pub mod args;
pub mod credentials;
pub mod lru;
pub mod reply;
pub mod robots;
pub mod router;
pub mod subscribe;

pub use zenoh;

/// Environment variable naming a Zenoh JSON5 configuration file (Zenoh's own convention).
pub const ZENOH_CONFIG_ENV: &str = "ZENOH_CONFIG";

/// Zenoh session mode (`-m/--mode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ZenohMode {
    Peer,
    Client,
    Router,
}

impl ZenohMode {
    pub fn as_str(self) -> &'static str {
        match self {
            ZenohMode::Peer => "peer",
            ZenohMode::Client => "client",
            ZenohMode::Router => "router",
        }
    }
}

/// The Zenoh flags of every ViT-A* binary.
///
/// Precedence: Zenoh's defaults < the config file (`-c`, else `$ZENOH_CONFIG`) < `--cfg` <
/// the dedicated flags (`-m`, `-e`, `-l`, `--no-multicast-scouting`).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct ZenohArgs {
    /// Zenoh configuration file (JSON5). Default: the file named by $ZENOH_CONFIG, if set;
    /// otherwise Zenoh's built-in defaults.
    #[arg(short = 'c', long = "config", value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Session mode. Default: the config file's, else `peer` (services in a deployment use
    /// `client` and connect to their router).
    #[arg(short = 'm', long = "mode", value_enum)]
    pub mode: Option<ZenohMode>,
    /// Endpoint to connect to, e.g. `tcp/127.0.0.1:7447`. Repeatable. Replaces the config file's
    /// list when given.
    #[arg(short = 'e', long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Endpoint to listen on, e.g. `tcp/127.0.0.1:7447` (port 0 picks a free port). Repeatable.
    /// Replaces the config file's list when given.
    #[arg(short = 'l', long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Turn multicast scouting off (always do so in containers, CI and tests; connect explicitly).
    #[arg(long = "no-multicast-scouting")]
    pub no_multicast_scouting: bool,
    /// Any Zenoh config entry as KEY:VALUE, VALUE in JSON5, e.g.
    /// `--cfg 'transport/auth/usrpwd/user:"robot"'`. Repeatable; applied after the file.
    #[arg(long = "cfg", value_name = "KEY:VALUE")]
    pub cfg: Vec<String>,
}

impl ZenohArgs {
    /// Client-mode flags for a given router endpoint, multicast off (used by tests and tools).
    pub fn client(endpoint: impl Into<String>) -> Self {
        Self {
            mode: Some(ZenohMode::Client),
            connect: vec![endpoint.into()],
            no_multicast_scouting: true,
            ..Default::default()
        }
    }

    /// The same flags as command-line arguments (to pass them on to child processes).
    pub fn to_cli_args(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(c) = &self.config {
            v.push("--config".into());
            v.push(c.display().to_string());
        }
        if let Some(m) = self.mode {
            v.push("--mode".into());
            v.push(m.as_str().into());
        }
        for e in &self.connect {
            v.push("--connect".into());
            v.push(e.clone());
        }
        for l in &self.listen {
            v.push("--listen".into());
            v.push(l.clone());
        }
        if self.no_multicast_scouting {
            v.push("--no-multicast-scouting".into());
        }
        for c in &self.cfg {
            v.push("--cfg".into());
            v.push(c.clone());
        }
        v
    }

    /// Builds the Zenoh configuration (see the precedence above).
    pub fn to_config(&self) -> anyhow::Result<zenoh::Config> {
        let file = self
            .config
            .clone()
            .or_else(|| std::env::var_os(ZENOH_CONFIG_ENV).map(PathBuf::from));
        let mut cfg = match &file {
            Some(path) => zenoh::Config::from_file(path)
                .map_err(|e| anyhow::anyhow!("{e}"))
                .with_context(|| format!("cannot load zenoh config {}", path.display()))?,
            None => zenoh::Config::default(),
        };
        for entry in &self.cfg {
            let (key, value) = entry
                .split_once(':')
                .with_context(|| format!("--cfg `{entry}`: expected KEY:VALUE"))?;
            cfg.insert_json5(key, value)
                .map_err(|e| anyhow::anyhow!("{e}"))
                .with_context(|| format!("--cfg `{entry}`"))?;
        }
        let set = |cfg: &mut zenoh::Config, key: &str, value: String| -> anyhow::Result<()> {
            cfg.insert_json5(key, &value)
                .map_err(|e| anyhow::anyhow!("{e}"))
                .with_context(|| format!("cannot set zenoh config {key} = {value}"))
        };
        if let Some(m) = self.mode {
            set(&mut cfg, "mode", format!("\"{}\"", m.as_str()))?;
        }
        let list = |v: &[String]| {
            format!(
                "[{}]",
                v.iter()
                    .map(|e| format!("{e:?}"))
                    .collect::<Vec<_>>()
                    .join(",")
            )
        };
        if !self.connect.is_empty() {
            set(&mut cfg, "connect/endpoints", list(&self.connect))?;
        }
        if !self.listen.is_empty() {
            set(&mut cfg, "listen/endpoints", list(&self.listen))?;
        }
        if self.no_multicast_scouting {
            set(&mut cfg, "scouting/multicast/enabled", "false".into())?;
        }
        Ok(cfg)
    }

    /// Opens the session. A client whose router is not reachable yet retries (1 s, then every
    /// 2 s, logging each failure) until it connects or `shutdown` resolves (then `Ok(None)`).
    pub async fn open(
        &self,
        shutdown: impl Future<Output = ()>,
    ) -> anyhow::Result<Option<Session>> {
        let cfg = self.to_config()?;
        tokio::pin!(shutdown);
        let mut delay = Duration::from_millis(500);
        loop {
            match zenoh::open(cfg.clone()).await {
                Ok(s) => {
                    info!(zid = %s.zid(), "zenoh session open");
                    return Ok(Some(s));
                }
                Err(e) => {
                    let msg = e.to_string();
                    if !msg.contains("Unable to connect") {
                        bail!("cannot open zenoh session: {msg}");
                    }
                    warn!("cannot reach the router yet ({msg}); retrying in {delay:?}");
                }
            }
            tokio::select! {
                _ = &mut shutdown => return Ok(None),
                _ = tokio::time::sleep(delay) => {}
            }
            delay = (delay * 2).min(Duration::from_secs(2));
        }
    }
}

/// Initialises `tracing` logs on stderr. `RUST_LOG` is honoured; without it the level is `info`.
/// `zenoh=warn` is added unless `RUST_LOG` names zenoh itself. Safe to call twice.
pub fn init_tracing() {
    use tracing_subscriber::EnvFilter;
    let env = std::env::var("RUST_LOG").unwrap_or_default();
    let mut spec = if env.trim().is_empty() {
        "info".to_string()
    } else {
        env
    };
    if !spec.contains("zenoh") {
        spec.push_str(",zenoh=warn");
    }
    let filter = EnvFilter::try_new(&spec).unwrap_or_else(|_| EnvFilter::new("info,zenoh=warn"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

/// Resolves on the first SIGINT (Ctrl-C) or SIGTERM.
pub async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        let mut term = match signal(SignalKind::terminate()) {
            Ok(s) => s,
            Err(e) => {
                warn!("cannot listen for SIGTERM: {e}");
                let _ = tokio::signal::ctrl_c().await;
                return;
            }
        };
        tokio::select! {
            _ = tokio::signal::ctrl_c() => info!("SIGINT received, shutting down"),
            _ = term.recv() => info!("SIGTERM received, shutting down"),
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

/// The instance name of this process in liveliness keys: the session's Zenoh id.
pub fn instance_name(session: &Session) -> String {
    session.zid().to_string()
}

/// Declares the liveliness token `vitastar/alive/<service>/<zid>` (held until dropped or
/// undeclared).
pub async fn declare_alive(
    session: &Session,
    service: &str,
) -> anyhow::Result<zenoh::liveliness::LivelinessToken> {
    let key = vitastar_proto::keys::alive(service, &instance_name(session))?;
    let token = session
        .liveliness()
        .declare_token(key.clone())
        .await
        .map_err(|e| anyhow::anyhow!("cannot declare liveliness token {key}: {e}"))?;
    info!(%key, "alive");
    Ok(token)
}

/// Closes a session, logging (not failing) on error.
pub async fn close(session: Session) {
    if let Err(e) = session.close().await {
        warn!("closing the zenoh session: {e}");
    }
}

/// Converts a Zenoh error (a boxed `dyn Error`) into `anyhow`.
pub fn zerr(e: zenoh::Error) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// Runs CPU-bound work (a model inference, a search) from a task and returns its result.
///
/// On a multi-threaded runtime the work runs on the calling thread
/// ([`tokio::task::block_in_place`]): the runtime moves this worker's other tasks to another
/// thread, and the query's own path waits for no thread wake-up to start the work and none to
/// resume after it (two hand-overs of `spawn_blocking`, each a wake-up of a sleeping thread,
/// which on a loaded 2-core machine costs tens to hundreds of microseconds). On a
/// current-thread runtime, where that is not allowed, it goes to the blocking pool. `Err` only
/// when the work panicked.
pub async fn run_blocking<R: Send + 'static>(
    work: impl FnOnce() -> R + Send + 'static,
) -> Result<R, String> {
    use tokio::runtime::{Handle, RuntimeFlavor};
    if Handle::current().runtime_flavor() == RuntimeFlavor::MultiThread {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            tokio::task::block_in_place(work)
        }))
        .map_err(|p| panic_text(&p))
    } else {
        tokio::task::spawn_blocking(work)
            .await
            .map_err(|e| e.to_string())
    }
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    match (p.downcast_ref::<&str>(), p.downcast_ref::<String>()) {
        (Some(s), _) => format!("panicked: {s}"),
        (_, Some(s)) => format!("panicked: {s}"),
        _ => "panicked".into(),
    }
}

#[cfg(test)]
mod run_blocking_tests {
    use super::run_blocking;

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn runs_on_the_calling_thread_of_a_multi_threaded_runtime() {
        let caller = std::thread::current().id();
        let ran_on = run_blocking(|| std::thread::current().id()).await.unwrap();
        assert_eq!(ran_on, caller);
        let e = run_blocking(|| -> u8 { panic!("boom") }).await.unwrap_err();
        assert_eq!(e, "panicked: boom");
        // The runtime still serves tasks afterwards.
        assert_eq!(tokio::spawn(async { 7 }).await.unwrap(), 7);
    }

    #[tokio::test(flavor = "current_thread")]
    async fn goes_to_the_blocking_pool_on_a_current_thread_runtime() {
        let caller = std::thread::current().id();
        let ran_on = run_blocking(|| std::thread::current().id()).await.unwrap();
        assert_ne!(ran_on, caller);
        let e = run_blocking(|| -> u8 { panic!("boom") }).await.unwrap_err();
        assert!(e.contains("panicked"), "{e}");
    }
}
