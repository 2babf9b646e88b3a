//! Memory after a burst: starts a router, map-ingest with the bundled mall map (760 x 760) and
//! astar-search as real processes, fires a burst of concurrent plan queries on mall (200 A*
//! queries by default, each a distinct start/goal pair), and prints astar-search's resident set
//! (`VmRSS` of `/proc/<pid>/status`) before the burst (at start, and with the map cached), at
//! its peak (sampled every 5 ms during the burst), right after it and once it has settled,
//! against the target: under 300 MB after the burst. Also prints how the queries ended (plans,
//! BUSY, other errors). Not a timing benchmark.
//!
//! Usage: `cargo bench -p vitastar-bench --bench burst_rss -- [--queries N] [--planner P]
//! [--max-concurrent N] [--settle-ms MS] [--astar-arg ARG]...` (`--max-concurrent` and
//! `--astar-arg` go to astar-search; without them it runs with its defaults). It starts the
//! binaries of its own profile and builds nothing: build them first (`cargo build --workspace
//! --bins --release`, or without `--release` and with `cargo bench --profile dev` for the
//! debug build the tests use).
//! Linux only (`/proc`). Exit codes: 0 under the target, 1 over it or a failure.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use vitastar_e2e::*;
use vitastar_proto::{ErrorCode, Planner, keys};

/// The target for the resident set after a burst, bytes.
const TARGET_AFTER: u64 = 300 << 20;

/// `VmRSS` of process `pid`, bytes.
fn rss(pid: u32) -> anyhow::Result<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status"))?;
    let kb = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .ok_or_else(|| anyhow::anyhow!("no VmRSS in /proc/{pid}/status"))?;
    Ok(kb * 1024)
}

fn mb(b: u64) -> f64 {
    b as f64 / (1 << 20) as f64
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    let mut queries = 200usize;
    let mut planner = Planner::Astar;
    let mut settle_ms = 3000u64;
    let mut astar_args: Vec<String> = Vec::new();
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = |name: &str| {
            it.next()
                .ok_or_else(|| anyhow::anyhow!("{name} needs a value"))
        };
        match a.as_str() {
            "--bench" => {} // passed by cargo bench
            "--queries" => queries = value("--queries")?.parse()?,
            "--planner" => {
                planner = value("--planner")?
                    .parse()
                    .map_err(|e| anyhow::anyhow!("{e}"))?
            }
            "--settle-ms" => settle_ms = value("--settle-ms")?.parse()?,
            "--max-concurrent" => {
                astar_args.push("--max-concurrent".into());
                astar_args.push(value("--max-concurrent")?);
            }
            "--astar-arg" => astar_args.push(value("--astar-arg")?),
            "-h" | "--help" => {
                println!(
                    "burst_rss [--queries N (200)] [--planner P (astar)] [--max-concurrent N] [--settle-ms MS (3000)] [--astar-arg ARG]...\n  prints astar-search's VmRSS before, at the peak of and after a burst of N concurrent plan queries on mall"
                );
                return Ok(());
            }
            other => anyhow::bail!("unknown argument {other} (see --help)"),
        }
    }
    // The processes are started from the built binaries of this profile (no build here: build
    // them first, `cargo build --workspace --bins [--release]`).
    let dir = TempDir::new("burst_rss");
    let router = Router::start(dir.path(), None)?;
    let mut ingest_args = client_args(&router.endpoint());
    ingest_args.push("--map".into());
    ingest_args.push(format!(
        "mall={}",
        maps_dir().join("mall/map.yaml").display()
    ));
    let _ingest = Proc::bin("map-ingest", "map-ingest", &ingest_args, dir.path())?;
    let mut guidance = None;
    if planner.is_guided() {
        let mut a = client_args(&router.endpoint());
        a.push("--model".into());
        a.push(model_path(planner.as_str())?.display().to_string());
        guidance = Some(Proc::bin(
            "guidance-inference",
            "guidance-inference",
            &a,
            dir.path(),
        )?);
    }
    let mut a = client_args(&router.endpoint());
    a.extend(astar_args.iter().cloned());
    let astar = Proc::bin("astar-search", "astar-search", &a, dir.path())?;
    let s = client(&router.endpoint(), &[]).await?;
    for svc in [keys::service::MAP_INGEST, keys::service::ASTAR_SEARCH]
        .into_iter()
        .chain(guidance.as_ref().map(|_| keys::service::GUIDANCE_INFERENCE))
    {
        wait_alive(&s, svc, Duration::from_secs(60))
            .await
            .map_err(|e| anyhow::anyhow!("{e}\n{}", astar.log()))?;
    }
    let pid = astar
        .pid()
        .ok_or_else(|| anyhow::anyhow!("astar-search is not running"))?;
    let at_start = rss(pid)?;
    let (_, pm) = load_mrpb("mall")?;
    let pairs = world_pairs(&pm, queries + 1, 4242);
    let t = Duration::from_secs(300);
    // The map is fetched and converted once; "before" is the service ready with it cached.
    query_plan(&s, "mall", pairs[0].0, pairs[0].1, planner, t)
        .await?
        .unwrap();
    tokio::time::sleep(Duration::from_millis(500)).await;
    let before = rss(pid)?;

    let peak = Arc::new(AtomicU64::new(before));
    let stop = Arc::new(AtomicBool::new(false));
    let sampler = {
        let (peak, stop) = (peak.clone(), stop.clone());
        std::thread::spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                if let Ok(r) = rss(pid) {
                    peak.fetch_max(r, Ordering::Relaxed);
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        })
    };
    let t0 = Instant::now();
    let tasks: Vec<_> = pairs[1..]
        .iter()
        .map(|&(a, b)| {
            let s = s.clone();
            tokio::spawn(async move { query_plan(&s, "mall", a, b, planner, t).await })
        })
        .collect();
    let (mut plans, mut busy, mut other) = (0usize, 0usize, Vec::new());
    for task in tasks {
        match task.await? {
            Ok(Got::Ok(_)) => plans += 1,
            Ok(Got::Err(e)) if e.code == ErrorCode::Busy => busy += 1,
            Ok(got) => other.push(format!("{got:?}")),
            Err(e) => other.push(e.to_string()),
        }
    }
    let burst_s = t0.elapsed().as_secs_f64();
    let right_after = rss(pid)?;
    stop.store(true, Ordering::Relaxed);
    sampler
        .join()
        .map_err(|_| anyhow::anyhow!("sampler panicked"))?;
    let peak = peak.load(Ordering::Relaxed).max(right_after);
    tokio::time::sleep(Duration::from_millis(settle_ms)).await;
    let after = rss(pid)?;
    // Still serving.
    let alive = query_plan(&s, "mall", pairs[1].0, pairs[1].1, planner, t)
        .await?
        .unwrap();

    let profile = vitastar_e2e::profile();
    println!(
        "burst_rss: {queries} concurrent {planner} queries on mall (760x760), astar-search {} build, args {:?}",
        profile, astar_args
    );
    println!(
        "  answers: {plans} plans, {busy} BUSY, {} other, in {burst_s:.2} s",
        other.len()
    );
    for o in other.iter().take(5) {
        println!("    other: {o}");
    }
    println!("  astar-search VmRSS, MB:");
    println!("    at start (no map)       {:8.1}", mb(at_start));
    println!("    before (mall cached)    {:8.1}", mb(before));
    println!("    peak during the burst   {:8.1}", mb(peak));
    println!("    right after the burst   {:8.1}", mb(right_after));
    println!(
        "    after {:.1} s settled      {:8.1}   (target < {:.0})",
        settle_ms as f64 / 1e3,
        mb(after),
        mb(TARGET_AFTER)
    );
    println!("  a plan after the burst: {} poses", alive.poses.len());
    let ok = after < TARGET_AFTER && other.is_empty();
    println!("  {}", if ok { "PASS" } else { "FAIL" });
    drop((astar, guidance, router));
    if !ok {
        std::process::exit(1);
    }
    Ok(())
}
