//! The networked subcommands: `vitastar query plan|maps|alive`, `vitastar maps add`,
//! `vitastar robot cancel` (stop a robot),
//! `vitastar up` (the whole stack as local processes) and `vitastar credentials` (the secure
//! deploy's passwords and client configurations). They talk Zenoh to a running stack; the
//! Zenoh flags are the services' (`-c`, `-m`, `-e`, `-l`, `--no-multicast-scouting`, `--cfg`),
//! and with none given they connect as a client to `tcp/127.0.0.1:7447`, multicast off.

pub mod credentials;
mod query;
mod robot;
mod up;

use std::process::ExitCode;

pub use credentials::CredentialsArgs;
pub use query::{MapsArgs, QueryArgs};
pub use robot::RobotArgs;
pub use up::UpArgs;
use vitastar_svc::{ZenohArgs, ZenohMode};

/// Default router endpoint of the networked subcommands (and of `vitastar up`).
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// The flags, with the client defaults filled in when neither a config file nor a mode is given.
pub(crate) fn client_args(z: &ZenohArgs) -> ZenohArgs {
    let mut z = z.clone();
    let has_file = z.config.is_some() || std::env::var_os(vitastar_svc::ZENOH_CONFIG_ENV).is_some();
    if !has_file {
        z.mode.get_or_insert(ZenohMode::Client);
        if z.connect.is_empty() {
            z.connect.push(DEFAULT_ENDPOINT.into());
        }
        z.no_multicast_scouting = true;
    }
    z
}

/// Runs an async entry point on a multi-thread runtime (Zenoh needs one).
pub(crate) fn block_on<F: std::future::Future<Output = anyhow::Result<ExitCode>>>(
    f: F,
) -> anyhow::Result<ExitCode> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?
        .block_on(f)
}

/// `vitastar query ...`.
pub fn query(args: QueryArgs) -> anyhow::Result<ExitCode> {
    block_on(query::run(args))
}

/// `vitastar maps ...`.
pub fn maps(args: MapsArgs) -> anyhow::Result<ExitCode> {
    block_on(query::run_maps(args))
}

/// `vitastar robot ...`.
pub fn robot(args: RobotArgs) -> anyhow::Result<ExitCode> {
    block_on(robot::run(args))
}

/// `vitastar up`.
pub fn up(args: UpArgs) -> anyhow::Result<ExitCode> {
    block_on(up::run(args))
}

/// `vitastar credentials`.
pub fn credentials(args: CredentialsArgs) -> anyhow::Result<ExitCode> {
    credentials::run(args)
}
