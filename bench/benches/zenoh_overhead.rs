//! Overhead benchmark: per-query time of a plan over Zenoh (client → router → astar-search,
//! map cached, guidance from guidance-inference) against the same plan computed in-process
//! (map loaded, searcher built, guidance inferred in this process), on the five MRPB maps.
//! Prints medians and the added time; the target is ≤ 5 ms added at 760 × 760. Columns: the
//! services' own search, guidance (round trip) and inference times, the in-process inference,
//! `messaging`: per query, the client's wall time less the services' inference and search
//! (what Zenoh and the codecs cost, whatever the spread of the inference time), and
//! `client-leg`: the client's wall time less astar-search's own total (the query and the plan
//! through the router; the rest of `messaging` is the guidance leg), and `added-x-inf`: per
//! query, the time over Zenoh less the service's inference against the in-process time less its
//! inference (what distribution adds, without the spread of the inference time between the two
//! processes; the search and the rest of the planning are in both). First it prints the floor:
//! the round trip of a query that astar-search refuses at once.
//!
//! Usage: `cargo bench -p vitastar-bench --bench zenoh_overhead -- [--queries N]
//! [--planners astar,vit] [--guidance-link] [--service-cfg KEY:VALUE]...` (the end-to-end
//! harness first runs `cargo build --release --workspace --bins`, so that the services are built
//! as the benchmark is). `--guidance-link`: guidance-inference and
//! astar-search as peers with a direct link, as `vitastar up` runs them.
//! Exit codes: 0 figures printed, 1 a failure (a query failed, a plan differed).

use std::time::{Duration, Instant};

use vitastar_bench::stats::median;
use vitastar_e2e::*;
use vitastar_proto::Planner;

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    // The in-process side runs the model as the CLI and guidance-inference do.
    vitastar_svc::alloc::keep_heap_memory();
    let mut queries = 25usize;
    let mut planners = vec![Planner::Astar, Planner::Vit];
    let mut guidance_link = false;
    let mut service_cfg = Vec::new();
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--bench" => {} // passed by cargo bench
            "--queries" => {
                queries = it
                    .next()
                    .and_then(|v| v.parse().ok())
                    .ok_or_else(|| anyhow::anyhow!("--queries N"))?
            }
            "--planners" => {
                planners = it
                    .next()
                    .ok_or_else(|| anyhow::anyhow!("--planners LIST"))?
                    .split(',')
                    .map(|p| p.parse::<Planner>().map_err(|e| anyhow::anyhow!("{e}")))
                    .collect::<Result<_, _>>()?
            }
            "--guidance-link" => guidance_link = true,
            "--service-cfg" => service_cfg.push(
                it.next()
                    .ok_or_else(|| anyhow::anyhow!("--service-cfg KEY:VALUE"))?,
            ),
            "-h" | "--help" => {
                println!(
                    "zenoh_overhead [--queries N (default 25, the paper's pairs per map)] [--planners astar,vit,cnn (default astar,vit)] [--guidance-link] [--service-cfg KEY:VALUE]...\n  --guidance-link: guidance-inference and astar-search as peers with a direct link (as `vitastar up` runs them)\n  --service-cfg: a Zenoh config entry for every service and the client (repeatable)"
                );
                return Ok(());
            }
            other => anyhow::bail!("unknown argument {other} (see --help)"),
        }
    }
    let kinds: Vec<String> = planners
        .iter()
        .filter(|p| p.is_guided())
        .map(|p| p.to_string())
        .collect();
    let stack = Stack::start(StackOptions {
        maps: MRPB_MAPS.iter().map(|s| s.to_string()).collect(),
        guidance: kinds.clone(),
        guidance_link,
        service_cfg,
        ..Default::default()
    })
    .await?;
    let s = stack.client().await?;
    let mut models = Vec::new();
    for k in &kinds {
        let path = model_path(k)?;
        println!("model {k}: {}", path.display());
        models.push((
            k.clone(),
            vitastar_guidance::GuidanceModel::load(&path, &Default::default())?,
        ));
    }
    // The floor: a query astar-search refuses at once (a bad parameter), through the router and
    // back, with no map, guidance or search; on an idle stack.
    let mut floor = Vec::new();
    for _ in 0..30 {
        let t = Instant::now();
        match get_one::<vitastar_proto::Plan>(
            &s,
            "vitastar/plan?start=none",
            None,
            Duration::from_secs(10),
        )
        .await?
        {
            Got::Err(e) if e.code == vitastar_proto::ErrorCode::BadRequest => {}
            other => anyhow::bail!("the refused query got {other:?}"),
        }
        floor.push(t.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "floor: a query refused at once, through the router and back: median {:.2} ms (of 30)",
        median(&floor)
    );
    println!(
        "profile: {}, {} queries per map and planner (medians, ms)",
        profile(),
        queries
    );
    println!(
        "{:<9} {:>9} {:<6} {:>11} {:>11} {:>8} {:>10} {:>10} {:>9} {:>8} {:>10} {:>10} {:>11}",
        "map",
        "cells",
        "plnr",
        "in-process",
        "over-zenoh",
        "added",
        "svc-search",
        "svc-guid",
        "local-inf",
        "svc-inf",
        "messaging",
        "client-leg",
        "added-x-inf"
    );
    for map in MRPB_MAPS {
        let (_, pm) = load_mrpb(map)?;
        let pairs = world_pairs(&pm, queries + 2, 77);
        for &planner in &planners {
            let model = models
                .iter()
                .find(|(k, _)| k == planner.as_str())
                .map(|(_, m)| m);
            let mut searcher = vitastar_core::Searcher::new(&pm.grid);
            let (mut local_ms, mut zenoh_ms, mut search_ms, mut guid_ms) =
                (vec![], vec![], vec![], vec![]);
            let (mut local_inf_ms, mut svc_inf_ms, mut messaging_ms) = (vec![], vec![], vec![]);
            let (mut client_leg_ms, mut added_x_inf_ms) = (vec![], vec![]);
            for (i, &(a, b)) in pairs.iter().enumerate() {
                // In-process: guidance (when guided) + search, with a reused searcher (as the service does).
                let t = Instant::now();
                let sc = pm.info.world_to_cell(a.x, a.y).unwrap();
                let gc = pm.info.world_to_cell(b.x, b.y).unwrap();
                let guidance = match model {
                    Some(m) => Some(m.infer(&pm.grid, sc, gc)?),
                    None => None,
                };
                // The in-process inference (0 for plain A*).
                let li = if model.is_some() {
                    t.elapsed().as_secs_f64() * 1e3
                } else {
                    0.0
                };
                let mode = match &guidance {
                    Some(c) => vitastar_core::Mode::Guided {
                        cost: c,
                        alpha: vitastar_core::search::DEFAULT_ALPHA,
                    },
                    None => vitastar_core::Mode::AStar,
                };
                let local = vitastar_core::plan::plan_world(
                    &pm,
                    &mut searcher,
                    vitastar_core::Pose2::new(a.x, a.y, 0.0),
                    vitastar_core::Pose2::new(b.x, b.y, b.yaw.unwrap()),
                    mode,
                    &Default::default(),
                )?;
                let lt = t.elapsed().as_secs_f64() * 1e3;
                // Over Zenoh.
                let t = Instant::now();
                let got = query_plan(&s, map, a, b, planner, Duration::from_secs(120)).await?;
                let zt = t.elapsed().as_secs_f64() * 1e3;
                let plan = match got {
                    Got::Ok(p) => p,
                    other => anyhow::bail!("{map} {planner}: {other:?}"),
                };
                let poses: Vec<vitastar_proto::PoseMsg> =
                    local.poses.iter().map(|&p| p.into()).collect();
                anyhow::ensure!(
                    plan.poses == poses,
                    "{map} {planner}: the plan over Zenoh differs from the in-process plan"
                );
                if i < 2 {
                    continue; // warm-up: the first query fetches the map, the model builds its plan
                }
                local_ms.push(lt);
                zenoh_ms.push(zt);
                search_ms.push(plan.timings.search_ms);
                guid_ms.push(plan.timings.guidance_ms);
                local_inf_ms.push(li);
                svc_inf_ms.push(plan.timings.inference_ms);
                // What the distribution costs on this query: the client's wall time less the
                // services' own compute (model inference and search).
                messaging_ms.push(zt - plan.timings.inference_ms - plan.timings.search_ms);
                client_leg_ms.push(zt - plan.timings.total_ms);
                // The added time with each side's own inference taken out (the same model and
                // code in both processes; its spread between them is not distribution cost).
                added_x_inf_ms.push((zt - plan.timings.inference_ms) - (lt - li));
            }
            let (l, z) = (median(&local_ms), median(&zenoh_ms));
            println!(
                "{:<9} {:>9} {:<6} {:>11.2} {:>11.2} {:>8.2} {:>10.2} {:>10.2} {:>9.2} {:>8.2} {:>10.2} {:>10.2} {:>11.2}",
                map,
                format!("{}x{}", pm.info.width, pm.info.height),
                planner.as_str(),
                l,
                z,
                z - l,
                median(&search_ms),
                median(&guid_ms),
                median(&local_inf_ms),
                median(&svc_inf_ms),
                median(&messaging_ms),
                median(&client_leg_ms),
                median(&added_x_inf_ms)
            );
        }
    }
    Ok(())
}
