//! `vitastar robot cancel`: stops a robot. Publishes a [`RobotCancel`] on
//! `vitastar/robot/<id>/cancel` (the ACL lets operators do it) and waits for the robot's
//! `cancelled` status.

use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::bail;
use vitastar_proto::{PlanState, PlanStatus, RobotCancel, encode, keys};
use vitastar_svc::{ZenohArgs, zenoh};

use crate::exit;

/// Commands for the robots of a running stack.
#[derive(clap::Args, Debug)]
pub struct RobotArgs {
    #[command(subcommand)]
    pub what: RobotCommand,
}

#[derive(clap::Subcommand, Debug)]
pub enum RobotCommand {
    /// Stop a robot: its adapter cancels the goal it works on (and its move_base goal) and
    /// stops the robot. Exit code 0 when the robot reported a goal cancelled, 1 when none did
    /// within --timeout (the robot was idle, is not running, or this identity may not stop it).
    Cancel(CancelArgs),
}

#[derive(clap::Args, Debug)]
pub struct CancelArgs {
    /// Robot id (`vitastar/robot/<id>/...`).
    pub robot: String,
    /// Stop only this goal; default: whatever goal the robot works on.
    #[arg(long, value_name = "GOAL_ID")]
    pub goal: Option<u64>,
    /// Why, for the robot's log and the goal's final status.
    #[arg(long, default_value = "")]
    pub reason: String,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// Print the robot's `cancelled` status as JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// How long to wait for the robot's `cancelled` status, seconds.
    #[arg(long, default_value_t = 3.0)]
    pub timeout: f64,
}

pub async fn run(args: RobotArgs) -> anyhow::Result<ExitCode> {
    match args.what {
        RobotCommand::Cancel(c) => cancel(c).await,
    }
}

async fn cancel(c: CancelArgs) -> anyhow::Result<ExitCode> {
    if !(c.timeout.is_finite() && c.timeout > 0.0) {
        bail!("--timeout must be > 0 seconds");
    }
    let cancel_key = keys::robot_cancel(&c.robot)?;
    let status_key = keys::robot_status(&c.robot)?;
    let s = super::query::open(&c.zenoh).await?;
    let seen: Arc<Mutex<Option<PlanStatus>>> = Arc::default();
    let sink = seen.clone();
    let goal = c.goal;
    let sub = vitastar_svc::subscribe::subscribe(&s, &status_key, move |_, st: PlanStatus| {
        if st.state == PlanState::Cancelled && goal.is_none_or(|g| g == st.goal_id) {
            sink.lock().unwrap().get_or_insert(st);
        }
    })
    .await?;
    let msg = RobotCancel::new(&c.robot, c.goal, &c.reason);
    s.put(&cancel_key, encode(&msg)?)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await
        .map_err(|e| anyhow::anyhow!("cannot publish on {cancel_key}: {e}"))?;
    let deadline = Instant::now() + Duration::from_secs_f64(c.timeout);
    let got = loop {
        if let Some(st) = seen.lock().unwrap().clone() {
            break Some(st);
        }
        if Instant::now() >= deadline {
            break None;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    drop(sub);
    let _ = s.close().await;
    match got {
        Some(st) if c.json => println!("{}", serde_json::to_string(&st)?),
        Some(st) => println!(
            "robot {} stopped goal {}: {}",
            st.robot_id, st.goal_id, st.message
        ),
        None => {
            eprintln!(
                "error: robot {} reported no goal cancelled within {} s (idle, not running, or \
                 this identity may not stop it)",
                c.robot, c.timeout
            );
            return Ok(ExitCode::from(exit::FAILURE));
        }
    }
    Ok(ExitCode::SUCCESS)
}
