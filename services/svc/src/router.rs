//! The router's run loop (shared by `vitastar-router` and `vitastar up`).

use std::future::Future;

use anyhow::Context;
use tracing::info;

use crate::ZenohArgs;

/// Runs a router until `shutdown` resolves. `args.mode` should be `router` (set by the caller).
pub async fn run(args: &ZenohArgs, shutdown: impl Future<Output = ()>) -> anyhow::Result<()> {
    let cfg = args.to_config()?;
    let listen = cfg
        .get_json("listen/endpoints")
        .unwrap_or_else(|_| "the configured endpoints".into());
    let session = zenoh::open(cfg)
        .await
        .map_err(crate::zerr)
        .context("cannot start the router")?;
    let token = crate::declare_alive(&session, vitastar_proto::keys::service::ROUTER).await?;
    // One line on stdout that tools (and tests) can wait for.
    println!(
        "vitastar-router {} up, listening on {listen}",
        session.zid()
    );
    info!(zid = %session.zid(), %listen, "router up");
    shutdown.await;
    drop(token);
    crate::close(session).await;
    Ok(())
}
