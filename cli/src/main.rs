//! `vitastar`: plan on map files offline, benchmark planners, and talk to a running stack.
use std::process::ExitCode;

use clap::Parser;

mod bench;
mod common;
mod net;
mod plan;
mod planners;

/// Exit codes, also listed in `vitastar --help`.
pub mod exit {
    /// Success.
    pub const OK: u8 = 0;
    /// A runtime failure: unreadable map or model, I/O error, service error.
    pub const FAILURE: u8 = 1;
    /// A usage error: bad flags or arguments (clap's own code).
    pub const USAGE: u8 = 2;
    /// No plan: start or goal outside the map or blocked, goal unreachable, expansion limit.
    pub const NO_PLAN: u8 = 3;
}

const EXIT_CODES: &str = "Exit codes: 0 success; 1 runtime failure (unreadable map or model, I/O, service error); \
2 usage error; 3 no plan (start/goal off the map or blocked, goal unreachable, expansion limit).";

/// ViT-A*: learned global path planning for legged robots.
#[derive(Parser)]
#[command(name = "vitastar", version, about, after_help = EXIT_CODES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand)]
enum Command {
    /// Plan one path on a map file (no network). Without --map, plans on the embedded MRPB office01 map.
    Plan(plan::PlanArgs),
    /// Benchmark planners on a map: random start/goal pairs (the paper's protocol) or a pairs file.
    Bench(bench::BenchArgs),
    /// Query a running stack over Zenoh: plans, maps, live services.
    Query(net::QueryArgs),
    /// Manage the maps of a running stack (upload with `maps add`).
    Maps(net::MapsArgs),
    /// Command the robots of a running stack (stop one with `robot cancel`).
    Robot(net::RobotArgs),
    /// Start the whole stack locally (router, services, mock robot) until Ctrl-C or SIGTERM.
    Up(net::UpArgs),
    /// Make the secure deploy's passwords and per-identity Zenoh client configurations.
    Credentials(net::CredentialsArgs),
}

fn main() -> ExitCode {
    // Behave like other Unix tools when the reader of stdout goes away (`vitastar … | head`):
    // end quietly instead of panicking on a broken pipe.
    // SAFETY: restoring the default disposition of SIGPIPE before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    common::init_tracing();
    // Inference buffers are reused instead of page-faulted in again on every query.
    vitastar_svc::alloc::keep_heap_memory();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan(args) => plan::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Query(args) => net::query(args),
        Command::Maps(args) => net::maps(args),
        Command::Robot(args) => net::robot(args),
        Command::Up(args) => net::up(args),
        Command::Credentials(args) => net::credentials(args),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(exit::FAILURE)
        }
    }
}
