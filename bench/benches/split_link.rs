//! The split deploy over a real link: time from a robot's goal to its plan on the robot, and
//! the bytes on the robot's link per plan, for two placements of the search and three robot
//! links, with A* and ViT-A* on office01 and mall.
//!
//! Hosts are network namespaces with private `/dev/shm`s (`tests/netns.rs`: veth pairs,
//! `tc tbf` for the rate, a user-space relay for the round trip and loss). Placements:
//!
//! - `gpu-box` (the deploy's): map-ingest, guidance-inference and astar-search on the GPU box,
//!   the router on its own host, the robot's sessions through its link to the router;
//! - `onboard` (the earlier compose file's): the router, map-ingest and astar-search on the
//!   robot, guidance-inference on the GPU box, connected to the robot's router over the
//!   robot's link, so every guided plan pulls its guidance map (2 bytes a cell) across it.
//!
//! Links: `unshaped` (veth and relay, no shaping), `50mbit-10ms` (0.5 % loss), `10mbit-40ms`
//! (2 % loss). The robot is a process in the robot namespace: it publishes a `RobotGoal` (with
//! its start) and times the `RobotPlan` that comes back; the bytes are the robot link device's
//! counters (both ways, TCP/IP headers included) from the goal to 50 ms after the plan. The
//! first query of each map and planner is a warm-up (the map crosses, caches fill): its bytes
//! are reported as `cold`, its time is left out. `ex-inf` is the median of each query's time less
//! the model's inference as guidance-inference measured it (in the plan's timings): the link,
//! the messaging and the search, without the spread of the inference time between runs.
//!
//! Usage (root): `cargo bench -p vitastar-bench --bench split_link -- [--queries N]
//! [--maps office01,mall] [--planners astar,vit] [--placements gpu-box,onboard]
//! [--links unshaped,50mbit-10ms,10mbit-40ms] [--report DIR]`. Defaults: 20 queries, all of
//! them; the report (README.md, results.json) goes to bench/reports/split_link/.
//! Exit codes: 0 figures printed, 1 a failure (no namespaces, a plan failed or timed out).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde_json::json;
use vitastar_e2e::netns::{
    self, BAD_WIFI, Host, LinkProfile, ROBOT_ADDR, ROBOT_DEV, ROUTER_GPU_ADDR, ROUTER_ROBOT_ADDR,
    Split, UNSHAPED, WIFI,
};
use vitastar_e2e::*;
use vitastar_proto::{Planner, PoseSpec, RobotGoal, RobotPlan, keys};

/// Set in the robot process (the same binary, started in the robot namespace).
const ROBOT_ROLE: &str = "VITASTAR_SPLIT_ROBOT";
const PORT: u16 = 7447;
const RELAY_PORT: u16 = 7448;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Placement {
    GpuBox,
    Onboard,
}

impl Placement {
    fn name(self) -> &'static str {
        match self {
            Placement::GpuBox => "gpu-box",
            Placement::Onboard => "onboard",
        }
    }
}

fn main() -> anyhow::Result<()> {
    if let Ok(job) = std::env::var(ROBOT_ROLE) {
        return robot(&job);
    }
    let mut queries = 20usize;
    let mut maps = vec!["office01".to_string(), "mall".to_string()];
    let mut planners = vec![Planner::Astar, Planner::Vit];
    let mut placements = vec![Placement::GpuBox, Placement::Onboard];
    let mut links = vec![UNSHAPED, WIFI, BAD_WIFI];
    let mut report = workspace_root().join("bench/reports/split_link");
    let mut it = std::env::args().skip(1);
    let list = |v: Option<String>, what: &str| -> anyhow::Result<Vec<String>> {
        Ok(v.ok_or_else(|| anyhow::anyhow!("{what} LIST"))?
            .split(',')
            .map(str::to_string)
            .collect())
    };
    while let Some(a) = it.next() {
        match a.as_str() {
            "--bench" => {}
            "--queries" => {
                queries = it
                    .next()
                    .and_then(|v| v.parse().ok())
                    .filter(|&n| n >= 2)
                    .ok_or_else(|| anyhow::anyhow!("--queries N (at least 2)"))?
            }
            "--maps" => maps = list(it.next(), "--maps")?,
            "--planners" => {
                planners = list(it.next(), "--planners")?
                    .iter()
                    .map(|p| p.parse::<Planner>().map_err(|e| anyhow::anyhow!("{e}")))
                    .collect::<Result<_, _>>()?
            }
            "--placements" => {
                placements = list(it.next(), "--placements")?
                    .iter()
                    .map(|p| match p.as_str() {
                        "gpu-box" => Ok(Placement::GpuBox),
                        "onboard" => Ok(Placement::Onboard),
                        _ => Err(anyhow::anyhow!("placement {p}: gpu-box or onboard")),
                    })
                    .collect::<Result<_, _>>()?
            }
            "--links" => {
                links = list(it.next(), "--links")?
                    .iter()
                    .map(|l| {
                        [UNSHAPED, WIFI, BAD_WIFI]
                            .into_iter()
                            .find(|p| p.name == l)
                            .ok_or_else(|| anyhow::anyhow!("link {l}"))
                    })
                    .collect::<Result<_, _>>()?
            }
            "--report" => {
                report = PathBuf::from(it.next().ok_or_else(|| anyhow::anyhow!("--report DIR"))?)
            }
            "-h" | "--help" => {
                println!(
                    "split_link [--queries N] [--maps LIST] [--planners LIST] [--placements gpu-box,onboard] [--links unshaped,50mbit-10ms,10mbit-40ms] [--report DIR]"
                );
                return Ok(());
            }
            other => anyhow::bail!("unknown argument {other}"),
        }
    }
    netns::check_support()?;
    build_workspace()?;
    // The queries: distinct pairs per map (the guidance cache never answers), the same for
    // every placement and link.
    let mut jobs = Vec::new();
    for m in &maps {
        let (_, pm) = load_mrpb(m)?;
        let pairs = world_pairs(&pm, queries, 11);
        for p in &planners {
            jobs.push(json!({
                "map": m,
                "planner": p.as_str(),
                "pairs": pairs.iter().map(|(s, g)| [s.x, s.y, g.x, g.y]).collect::<Vec<_>>(),
            }));
        }
    }
    let mut rows = Vec::new();
    println!(
        "{:<9} {:<12} {:<9} {:<7} {:>9} {:>9} {:>10} {:>12} {:>12} {:>11}",
        "placement",
        "link",
        "map",
        "planner",
        "median-ms",
        "p95-ms",
        "ex-inf-ms",
        "KB/plan-med",
        "KB/plan-max",
        "KB-cold"
    );
    for &placement in &placements {
        for link in &links {
            let results = run_one(placement, link, &jobs)?;
            for r in results {
                let row = summarise(placement, link, &r);
                println!(
                    "{:<9} {:<12} {:<9} {:<7} {:>9.1} {:>9.1} {:>10.1} {:>12.1} {:>12.1} {:>11.1}",
                    placement.name(),
                    link.name,
                    row["map"].as_str().unwrap(),
                    row["planner"].as_str().unwrap(),
                    row["median_ms"].as_f64().unwrap(),
                    row["p95_ms"].as_f64().unwrap(),
                    row["median_ex_inference_ms"].as_f64().unwrap(),
                    row["kb_per_plan_median"].as_f64().unwrap(),
                    row["kb_per_plan_max"].as_f64().unwrap(),
                    row["kb_cold"].as_f64().unwrap(),
                );
                rows.push(row);
            }
        }
    }
    let machine = format!(
        "{} cores, kernel {}, load average at the end {}",
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        std::fs::read_to_string("/proc/sys/kernel/osrelease")
            .unwrap_or_default()
            .trim(),
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!("machine: {machine}");
    write_report(&report, &rows, queries, &machine)?;
    println!("report: {}", report.display());
    Ok(())
}

/// One placement on one link: the namespaces, the services, the robot process and its
/// results (one object per job).
fn run_one(
    placement: Placement,
    link: &LinkProfile,
    jobs: &[serde_json::Value],
) -> anyhow::Result<Vec<serde_json::Value>> {
    let dir = TempDir::new(&format!("split-{}-{}", placement.name(), link.name));
    let split = Split::create(link, dir.path())?;
    let router = bin_path("vitastar-router");
    let listen = |addr: &str| {
        vec![
            "--listen".to_string(),
            format!("tcp/{addr}:{PORT}"),
            "--no-multicast-scouting".into(),
        ]
    };
    let client = |ep: &str| client_args(ep);
    let maps_arg = |a: &mut Vec<String>| {
        for m in MRPB_MAPS {
            a.push("--map".into());
            a.push(format!(
                "{m}={}",
                maps_dir().join(m).join("map.yaml").display()
            ));
        }
    };
    let model = model_path("vit")?;
    let mut procs = Vec::new();
    // Where the robot process finds its router.
    let robot_endpoint = format!("tcp/127.0.0.1:{PORT}");
    match placement {
        Placement::GpuBox => {
            split.relay(
                format!("127.0.0.1:{PORT}").parse()?,
                format!("{ROUTER_ROBOT_ADDR}:{PORT}").parse()?,
                link,
            )?;
            procs.push(split.spawn(Host::Router, "router", &router, &listen("0.0.0.0"), &[])?);
            let gpu = format!("tcp/{ROUTER_GPU_ADDR}:{PORT}");
            let mut a = client(&gpu);
            maps_arg(&mut a);
            procs.push(split.spawn(Host::Gpu, "map-ingest", &bin_path("map-ingest"), &a, &[])?);
            let mut a = client(&gpu);
            a.extend(["--model".into(), model.display().to_string()]);
            procs.push(split.spawn(
                Host::Gpu,
                "guidance-inference",
                &bin_path("guidance-inference"),
                &a,
                &[],
            )?);
            procs.push(split.spawn(
                Host::Gpu,
                "astar-search",
                &bin_path("astar-search"),
                &client(&gpu),
                &[],
            )?);
        }
        Placement::Onboard => {
            // The robot's own router; the GPU box reaches it through the relay on the robot.
            procs.push(split.spawn(Host::Robot, "router", &router, &listen("0.0.0.0"), &[])?);
            split.relay(
                format!("{ROBOT_ADDR}:{RELAY_PORT}").parse()?,
                format!("127.0.0.1:{PORT}").parse()?,
                link,
            )?;
            let mut a = client(&robot_endpoint);
            maps_arg(&mut a);
            procs.push(split.spawn(Host::Robot, "map-ingest", &bin_path("map-ingest"), &a, &[])?);
            procs.push(split.spawn(
                Host::Robot,
                "astar-search",
                &bin_path("astar-search"),
                &client(&robot_endpoint),
                &[],
            )?);
            let mut a = client(&format!("tcp/{ROBOT_ADDR}:{RELAY_PORT}"));
            a.extend(["--model".into(), model.display().to_string()]);
            procs.push(split.spawn(
                Host::Gpu,
                "guidance-inference",
                &bin_path("guidance-inference"),
                &a,
                &[],
            )?);
        }
    }
    let job = json!({ "endpoint": robot_endpoint, "jobs": jobs }).to_string();
    let me = std::env::current_exe()?;
    let mut robot = split.spawn(Host::Robot, "robot", &me, &[], &[(ROBOT_ROLE, &job)])?;
    let budget = Duration::from_secs(600);
    if !wait_until(budget, || robot.try_exit().is_some()) {
        anyhow::bail!("the robot did not finish in {budget:?}:\n{}", robot.log());
    }
    let log = robot.log();
    if robot.try_exit() != Some(Some(0)) {
        let mut all = log.clone();
        for p in &procs {
            all.push_str(&format!("=== {} ===\n{}\n", p.name, p.log()));
        }
        anyhow::bail!(
            "the robot failed ({}, {}):\n{all}",
            placement.name(),
            link.name
        );
    }
    drop(procs);
    log.lines()
        .filter_map(|l| l.strip_prefix("RESULT "))
        .map(|l| Ok(serde_json::from_str(l)?))
        .collect()
}

/// Median, p95 (nearest rank) and byte figures of one job's results.
fn summarise(placement: Placement, link: &LinkProfile, r: &serde_json::Value) -> serde_json::Value {
    let f = |k: &str| -> Vec<f64> {
        r[k].as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let (ms, bytes, inf) = (f("ms"), f("bytes"), f("inference_ms"));
    // Per query, the time less the model's inference as guidance-inference measured it: what
    // the link, the messaging and the search cost, without the spread of the inference time.
    let ex_inf: Vec<f64> = ms.iter().zip(&inf).map(|(m, i)| m - i).collect();
    let sorted = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v
    };
    let ms_s = sorted(ms.clone());
    let p95 = ms_s[((ms_s.len() as f64 * 0.95).ceil() as usize).clamp(1, ms_s.len()) - 1];
    let bytes_s = sorted(bytes.clone());
    json!({
        "placement": placement.name(),
        "link": link.name,
        "rate_mbit": link.rate_mbit,
        "rtt_ms": link.rtt_ms,
        "loss": link.loss,
        "map": r["map"],
        "planner": r["planner"],
        "queries": ms.len(),
        "median_ms": vitastar_bench::stats::median(&ms),
        "p95_ms": p95,
        "min_ms": ms_s[0],
        "median_ex_inference_ms": vitastar_bench::stats::median(&ex_inf),
        "median_inference_ms": vitastar_bench::stats::median(&inf),
        "kb_per_plan_median": vitastar_bench::stats::median(&bytes) / 1000.0,
        "kb_per_plan_max": bytes_s[bytes_s.len() - 1] / 1000.0,
        "kb_cold": r["cold_bytes"].as_f64().unwrap() / 1000.0,
        "ms": ms,
        "inference_ms": inf,
        "bytes": bytes,
    })
}

fn write_report(
    dir: &Path,
    rows: &[serde_json::Value],
    queries: usize,
    machine: &str,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(
        dir.join("results.json"),
        serde_json::to_string_pretty(
            &json!({ "queries": queries, "machine": machine, "rows": rows }),
        )?,
    )?;
    let mut md = format!(
        "# split_link: goal to plan on the robot, and bytes on the robot's link\n\n\
         Machine: {machine}; {queries} queries per map and planner (the first is the warm-up).\n\n\
         `cargo bench -p vitastar-bench --bench split_link` (root). Hosts are network namespaces \
         with private /dev/shm (tests/netns.rs); the rate is tc tbf on both ends of the robot \
         link, the round trip and loss (as stalls) come from a user-space relay. Time: from the \
         robot publishing its goal to its plan arriving on the robot. Bytes: the robot link \
         device, both ways, headers included, from the goal to 50 ms after the plan. `cold`: \
         the first query of a map and planner (map fetched, caches filled), left out of the \
         times. `ex-inf`: the median of each query's time less the model's inference as \
         guidance-inference measured it (the link, the messaging and the search, without the \
         spread of the inference time). Raw figures: results.json.\n\n\
         | placement | link | map | planner | median ms | p95 ms | ex-inf median ms | KB/plan median | KB/plan max | KB cold |\n\
         |---|---|---|---|---:|---:|---:|---:|---:|---:|\n"
    );
    for r in rows {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |\n",
            r["placement"].as_str().unwrap(),
            r["link"].as_str().unwrap(),
            r["map"].as_str().unwrap(),
            r["planner"].as_str().unwrap(),
            r["median_ms"].as_f64().unwrap(),
            r["p95_ms"].as_f64().unwrap(),
            r["median_ex_inference_ms"].as_f64().unwrap(),
            r["kb_per_plan_median"].as_f64().unwrap(),
            r["kb_per_plan_max"].as_f64().unwrap(),
            r["kb_cold"].as_f64().unwrap(),
        ));
    }
    std::fs::write(dir.join("README.md"), md)?;
    Ok(())
}

/// The robot link device's bytes, both ways (this process runs in the robot namespace).
fn link_bytes() -> u64 {
    ["tx_bytes", "rx_bytes"]
        .iter()
        .map(|k| {
            std::fs::read_to_string(format!("/sys/class/net/{ROBOT_DEV}/statistics/{k}"))
                .ok()
                .and_then(|s| s.trim().parse::<u64>().ok())
                .unwrap_or(0)
        })
        .sum()
}

/// The robot: waits for the services, then for each job and pair publishes a goal and times
/// its plan. Prints one `RESULT {json}` line per job.
fn robot(job: &str) -> anyhow::Result<()> {
    let job: serde_json::Value = serde_json::from_str(job)?;
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?
        .block_on(async move {
            // The router may still be starting: retry for up to 2 minutes.
            let s = vitastar_svc::ZenohArgs::client(job["endpoint"].as_str().unwrap())
                .open(tokio::time::sleep(Duration::from_secs(120)))
                .await?
                .ok_or_else(|| anyhow::anyhow!("no router within 120 s"))?;
            for svc in [
                keys::service::MAP_INGEST,
                keys::service::GUIDANCE_INFERENCE,
                keys::service::ASTAR_SEARCH,
            ] {
                wait_alive(&s, svc, Duration::from_secs(120)).await?;
            }
            let id = "bench";
            let sub = s
                .declare_subscriber(keys::robot_plan(id)?)
                .await
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            let mut goal_id = vitastar_proto::now_ns() / 1_000_000;
            for j in job["jobs"].as_array().unwrap() {
                let map = j["map"].as_str().unwrap();
                let planner: Planner = j["planner"].as_str().unwrap().parse()?;
                let (mut ms, mut inf, mut bytes, mut cold) =
                    (Vec::new(), Vec::new(), Vec::new(), 0u64);
                for (i, p) in j["pairs"].as_array().unwrap().iter().enumerate() {
                    let v: Vec<f64> = p
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|x| x.as_f64().unwrap())
                        .collect();
                    goal_id += 1;
                    let mut g = RobotGoal::new(id, goal_id, map, PoseSpec::new(v[2], v[3], Some(1.0)), planner);
                    g.start = Some(PoseSpec::new(v[0], v[1], Some(0.0)));
                    g.timeout_ms = Some(20_000);
                    let b0 = link_bytes();
                    let t0 = Instant::now();
                    vitastar_svc::reply::publish(&s, &keys::robot_goal(id)?, &g).await;
                    let deadline = t0 + Duration::from_secs(30);
                    let (took, inference_ms) = loop {
                        let left = deadline.saturating_duration_since(Instant::now());
                        let sample = tokio::time::timeout(left, sub.recv_async())
                            .await
                            .map_err(|_| anyhow::anyhow!("{map} {planner:?}: no plan for goal {goal_id} in 30 s"))?
                            .map_err(|e| anyhow::anyhow!("{e}"))?;
                        let rp: RobotPlan = vitastar_svc::subscribe::decode_sample(&sample).map_err(anyhow::Error::msg)?;
                        if rp.goal_id != goal_id {
                            continue;
                        }
                        if let Some(e) = rp.error {
                            anyhow::bail!("{map} {planner:?}: goal {goal_id}: {e}");
                        }
                        let inf = rp.plan.map_or(0.0, |p| p.timings.inference_ms);
                        break (t0.elapsed(), inf);
                    };
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    let b = link_bytes() - b0;
                    if i == 0 {
                        cold = b;
                    } else {
                        ms.push(took.as_secs_f64() * 1e3);
                        inf.push(inference_ms);
                        bytes.push(b as f64);
                    }
                }
                println!(
                    "RESULT {}",
                    json!({ "map": map, "planner": planner.as_str(), "ms": ms, "inference_ms": inf, "bytes": bytes, "cold_bytes": cold })
                );
            }
            let _ = s.close().await;
            Ok(())
        })
}
