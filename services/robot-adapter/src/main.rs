//! `robot-adapter`: see the crate docs (`robot_adapter`). Exit codes: 0 after SIGINT or
//! SIGTERM, 1 on a startup error (a bad profile, a bad Zenoh configuration), 2 on a usage error.

use clap::Parser;

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    vitastar_svc::init_tracing();
    robot_adapter::run::run(robot_adapter::run::Args::parse()).await
}
