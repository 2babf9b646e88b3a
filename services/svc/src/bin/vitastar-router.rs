//! A Zenoh router: a session in router mode, configured with the services' flags (and a JSON5
//! file for ACL or TLS). Runs until SIGINT/SIGTERM.
//!
//! Exit codes: 0 after a signal, 1 when the router cannot start (bad config, port in use).

use clap::Parser;
use vitastar_svc::{ZenohArgs, ZenohMode};

/// Zenoh router for a ViT-A* deployment.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    #[command(flatten)]
    zenoh: ZenohArgs,
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    vitastar_svc::init_tracing();
    let mut args = Args::parse();
    args.zenoh.mode.get_or_insert(ZenohMode::Router);
    vitastar_svc::router::run(&args.zenoh, vitastar_svc::shutdown_signal()).await
}
