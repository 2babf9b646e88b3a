//! `map-ingest`: see the crate docs (`map_ingest`). Exit codes: 0 on SIGINT/SIGTERM, 1 on a
//! startup error (a map that cannot be loaded, a bad Zenoh config), 2 on a usage error.

use clap::Parser;

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    vitastar_svc::init_tracing();
    map_ingest::run(map_ingest::Args::parse()).await
}
