//! Load: 100 concurrent plan queries on the mall map (760 x 760), all answered with the
//! in-process plan. Prints the throughput.

use std::time::{Duration, Instant};

use vitastar_e2e::*;
use vitastar_proto::Planner;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hundred_concurrent_queries_on_mall() {
    let (_stack, s) = Stack::with_client(StackOptions {
        maps: vec!["mall".into()],
        // All 100 in flight at once (the default bound is 4 per core).
        astar_args: ["--max-concurrent", "100"].map(String::from).to_vec(),
        ..Default::default()
    })
    .await;
    let (_, pm) = load_mrpb("mall").unwrap();
    let pairs = world_pairs(&pm, 100, 2024);
    // Warm the map cache (the first query fetches the map), so the figure is steady-state.
    query_plan(
        &s,
        "mall",
        pairs[0].0,
        pairs[0].1,
        Planner::Astar,
        Duration::from_secs(30),
    )
    .await
    .unwrap()
    .unwrap();

    let t0 = Instant::now();
    let tasks: Vec<_> = pairs
        .iter()
        .map(|&(a, b)| {
            let s = s.clone();
            tokio::spawn(async move {
                query_plan(&s, "mall", a, b, Planner::Astar, Duration::from_secs(120)).await
            })
        })
        .collect();
    let mut replies = Vec::new();
    for t in tasks {
        replies.push(t.await.unwrap().unwrap());
    }
    let wall = t0.elapsed();
    let search_ms: f64 = replies
        .iter()
        .map(|r| match r {
            Got::Ok(p) => p.timings.search_ms,
            _ => 0.0,
        })
        .sum();
    println!(
        "load: 100 concurrent astar queries on mall (760x760) in {:.2} s = {:.1} plans/s (sum of search times {:.2} s)",
        wall.as_secs_f64(),
        100.0 / wall.as_secs_f64(),
        search_ms / 1e3
    );
    for (i, (got, &(a, b))) in replies.into_iter().zip(&pairs).enumerate() {
        let plan = match got {
            Got::Ok(p) => p,
            other => panic!("query {i}: {other:?}"),
        };
        let local = in_process_plan(&pm, a, b, None).unwrap();
        let poses: Vec<vitastar_proto::PoseMsg> = local.poses.iter().map(|&p| p.into()).collect();
        assert_eq!(plan.poses, poses, "query {i}");
        assert_eq!(plan.expansions, local.expansions as u64, "query {i}");
    }
}
