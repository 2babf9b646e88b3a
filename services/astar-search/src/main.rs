//! `astar-search`: see the crate docs (`astar_search`). Exit codes: 0 on SIGINT/SIGTERM, 1 on a
//! startup error (bad Zenoh config), 2 on a usage error.

use clap::Parser;

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    vitastar_svc::init_tracing();
    // Guidance maps and their wire form (MB each) are reused instead of page-faulted in per query.
    vitastar_svc::alloc::keep_heap_memory();
    astar_search::run(astar_search::Args::parse()).await
}
