//! `guidance-inference`: see the crate docs (`guidance_inference`). Exit codes: 0 on
//! SIGINT/SIGTERM, 1 on a startup error (a model that cannot be loaded, a bad Zenoh config),
//! 2 on a usage error.

use clap::Parser;

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    vitastar_svc::init_tracing();
    vitastar_svc::alloc::keep_heap_memory();
    guidance_inference::run(guidance_inference::Args::parse()).await
}
