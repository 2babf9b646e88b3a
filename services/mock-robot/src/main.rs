//! `mock-robot`: see the crate docs (`mock_robot`). Exit codes: 0 on SIGINT/SIGTERM (or, with
//! `--exit-when-done`, when every goal succeeded), 1 on a startup error or, with
//! `--exit-when-done`, when a goal failed; 2 on a usage error.

use clap::Parser;

#[tokio::main]
async fn main() -> anyhow::Result<std::process::ExitCode> {
    vitastar_svc::init_tracing();
    mock_robot::run(mock_robot::Args::parse()).await
}
