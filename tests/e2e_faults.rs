//! Faults: services killed with SIGKILL during a stream of queries, a router restart, malformed
//! payloads and wrong versions. Every query must end, within its timeout, with a plan or a
//! clear coded error; after a restart, queries succeed again within seconds.

use std::time::{Duration, Instant};

use vitastar_e2e::*;
use vitastar_proto::{ErrorCode, Plan, PlanRequest, Planner, PoseSpec, encode, keys};

/// Query timeout of the test client; astar-search's own timeouts are shorter (below).
const QUERY_TIMEOUT: Duration = Duration::from_secs(8);

fn fast_timeouts() -> Vec<String> {
    ["--guidance-timeout-ms", "3000", "--map-timeout-ms", "2000"]
        .map(String::from)
        .to_vec()
}

/// One query; checks it ended within the timeout; returns what it got.
async fn timed_query(
    s: &zenoh::Session,
    map: &str,
    start: PoseSpec,
    goal: PoseSpec,
    planner: Planner,
) -> Got<Plan> {
    let t0 = Instant::now();
    let got = query_plan(s, map, start, goal, planner, QUERY_TIMEOUT)
        .await
        .unwrap();
    let took = t0.elapsed();
    assert!(
        took < QUERY_TIMEOUT + Duration::from_secs(1),
        "query took {took:?}"
    );
    got
}

/// Queries until one succeeds, for `within_s` seconds at most; prints and returns the time it
/// took `restarted` to serve again. Every failure must be a coded error or (router down) no
/// reply.
async fn until_ok(
    s: &zenoh::Session,
    map: &str,
    pairs: &[(PoseSpec, PoseSpec)],
    planner: Planner,
    within_s: u64,
    restarted: &str,
) -> Duration {
    let within = Duration::from_secs(within_s);
    let t0 = Instant::now();
    let mut i = 0;
    loop {
        let (a, b) = pairs[i % pairs.len()];
        i += 1;
        match timed_query(s, map, a, b, planner).await {
            Got::Ok(_) => {
                let took = t0.elapsed();
                println!("{restarted}: first plan {took:?} after the restart");
                return took;
            }
            Got::Err(e) => assert!(
                matches!(
                    e.code,
                    ErrorCode::ServiceUnavailable | ErrorCode::Timeout | ErrorCode::UnknownMap
                ),
                "unexpected error while recovering: {e}"
            ),
            Got::NoReply => {}
        }
        assert!(t0.elapsed() < within, "no success within {within:?}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn guidance_inference_killed_and_restarted_during_a_query_stream() {
    guidance_inference_killed_and_restarted(false).await;
}

/// The same with the direct guidance link (as `vitastar up` runs it): astar-search links to the
/// restarted guidance-inference again.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn guidance_inference_killed_and_restarted_over_a_direct_link() {
    guidance_inference_killed_and_restarted(true).await;
}

async fn guidance_inference_killed_and_restarted(guidance_link: bool) {
    let (mut stack, s) = Stack::with_client(StackOptions {
        guidance: vec!["vit".into()],
        astar_args: fast_timeouts(),
        guidance_link,
        ..Default::default()
    })
    .await;
    let (_, pm) = load_mrpb("office01").unwrap();
    // Distinct pairs, so no answer comes from the guidance cache.
    let pairs = world_pairs(&pm, 60, 99);
    let mut next = pairs.iter().copied();
    for _ in 0..3 {
        let (a, b) = next.next().unwrap();
        timed_query(&s, "office01", a, b, Planner::Vit)
            .await
            .unwrap();
    }
    // Kill it while a query is in flight.
    let (a, b) = next.next().unwrap();
    let s2 = s.clone();
    let inflight =
        tokio::spawn(async move { timed_query(&s2, "office01", a, b, Planner::Vit).await });
    tokio::time::sleep(Duration::from_millis(5)).await;
    stack.kill_guidance();
    match inflight.await.unwrap() {
        Got::Ok(_) => {}
        Got::Err(e) => assert!(
            matches!(e.code, ErrorCode::ServiceUnavailable | ErrorCode::Timeout),
            "{e}"
        ),
        Got::NoReply => panic!("the in-flight query got no answer"),
    }
    let mut unavailable = 0;
    for _ in 0..5 {
        let (a, b) = next.next().unwrap();
        match timed_query(&s, "office01", a, b, Planner::Vit).await {
            Got::Err(e) => {
                assert!(
                    matches!(e.code, ErrorCode::ServiceUnavailable | ErrorCode::Timeout),
                    "{e}"
                );
                unavailable += (e.code == ErrorCode::ServiceUnavailable) as usize;
                assert!(e.message.contains("guidance-inference"), "{e}");
            }
            other => panic!("guidance-inference is dead, got {other:?}"),
        }
    }
    assert!(
        unavailable >= 4,
        "a dead service must be reported as unavailable"
    );
    // Plain A* does not need it and keeps working.
    let (a, b) = next.next().unwrap();
    timed_query(&s, "office01", a, b, Planner::Astar)
        .await
        .unwrap();

    Stack::restart(&mut stack.guidance).unwrap();
    let rest: Vec<_> = next.collect();
    // The time includes the process start and the model load.
    let what = format!("guidance-inference (direct link: {guidance_link})");
    until_ok(&s, "office01", &rest, Planner::Vit, 30, &what).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn map_ingest_killed_and_restarted_during_a_query_stream() {
    let (mut stack, s) = Stack::with_client(StackOptions {
        maps: vec!["office01".into(), "room02".into()],
        astar_args: fast_timeouts(),
        ..Default::default()
    })
    .await;
    let (_, office) = load_mrpb("office01").unwrap();
    let (_, room) = load_mrpb("room02").unwrap();
    let office_pairs = world_pairs(&office, 10, 4);
    let room_pairs = world_pairs(&room, 10, 4);
    let (a, b) = office_pairs[0];
    timed_query(&s, "office01", a, b, Planner::Astar)
        .await
        .unwrap();
    stack.kill_map_ingest();
    // office01 is cached by astar-search: still planned. room02 was never fetched: a clear error.
    for (a, b) in &office_pairs[1..4] {
        timed_query(&s, "office01", *a, *b, Planner::Astar)
            .await
            .unwrap();
    }
    for (a, b) in &room_pairs[..3] {
        let e = timed_query(&s, "room02", *a, *b, Planner::Astar)
            .await
            .unwrap_err();
        assert_eq!(e.code, ErrorCode::ServiceUnavailable, "{e}");
        assert!(e.message.contains("map-ingest"), "{e}");
    }
    Stack::restart(&mut stack.map_ingest).unwrap();
    let what = "map-ingest (an uncached map)";
    let took = until_ok(&s, "room02", &room_pairs, Planner::Astar, 20, what).await;
    assert!(took < Duration::from_secs(15), "recovery took {took:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn router_restart_is_survived() {
    let (mut stack, s) = Stack::with_client(StackOptions {
        astar_args: fast_timeouts(),
        ..Default::default()
    })
    .await;
    let (_, pm) = load_mrpb("office01").unwrap();
    let pairs = world_pairs(&pm, 10, 6);
    timed_query(&s, "office01", pairs[0].0, pairs[0].1, Planner::Astar)
        .await
        .unwrap();
    let port = stack.router.port;
    stack.router.proc.kill9();
    for (a, b) in &pairs[1..3] {
        // With the router down the client gets no reply, at once or within the timeout.
        match timed_query(&s, "office01", *a, *b, Planner::Astar).await {
            Got::Ok(p) => panic!("a plan without a router? {p:?}"),
            Got::Err(_) | Got::NoReply => {}
        }
    }
    tokio::time::sleep(Duration::from_secs(1)).await;
    stack.router = Router::start_on(stack.dir.path(), None, port).unwrap();
    let took = until_ok(&s, "office01", &pairs, Planner::Astar, 30, "router").await;
    assert!(took < Duration::from_secs(20), "recovery took {took:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn malformed_payloads_and_wrong_versions_get_errors_and_never_crash_a_service() {
    let (mut stack, s) = Stack::with_client(StackOptions {
        guidance: vec!["vit".into()],
        ..Default::default()
    })
    .await;
    let t = Duration::from_secs(10);
    let (_, pm) = load_mrpb("office01").unwrap();
    let (a, b) = world_pairs(&pm, 1, 2)[0];

    let plan_with = |payload: Vec<u8>| {
        let s = s.clone();
        async move {
            get_one::<Plan>(&s, keys::PLAN, Some(payload), t)
                .await
                .unwrap()
                .unwrap_err()
        }
    };
    let e = plan_with(b"\xff\x00garbage".to_vec()).await;
    assert_eq!(e.code, ErrorCode::MalformedPayload, "{e}");
    let mut req = PlanRequest::new("office01", a, b, Planner::Astar);
    req.version = 7;
    let e = plan_with(encode(&req).unwrap()).await;
    assert_eq!(e.code, ErrorCode::UnsupportedVersion, "{e}");
    assert!(e.message.contains("version 7"), "{e}");
    let mut bytes = encode(&PlanRequest::new("office01", a, b, Planner::Astar)).unwrap();
    bytes.push(0xc0);
    let e = plan_with(bytes).await;
    assert_eq!(e.code, ErrorCode::MalformedPayload, "{e}");
    assert!(e.message.contains("trailing"), "{e}");
    let mut bad = PlanRequest::new("office01", a, b, Planner::Astar);
    bad.start.x = f64::NAN;
    let e = plan_with(encode(&bad).unwrap()).await;
    assert_eq!(e.code, ErrorCode::BadRequest, "{e}");
    // A valid payload request works.
    get_one::<Plan>(
        &s,
        keys::PLAN,
        Some(encode(&PlanRequest::new("office01", a, b, Planner::Astar)).unwrap()),
        t,
    )
    .await
    .unwrap()
    .unwrap();

    // Guidance and map services answer garbage with errors too.
    let e = get_one::<vitastar_proto::GuidanceReply>(
        &s,
        &keys::guidance("vit").unwrap(),
        Some(b"junk".to_vec()),
        t,
    )
    .await
    .unwrap()
    .unwrap_err();
    assert_eq!(e.code, ErrorCode::MalformedPayload, "{e}");
    let e = get_one::<vitastar_proto::GuidanceReply>(&s, &keys::guidance("vit").unwrap(), None, t)
        .await
        .unwrap()
        .unwrap_err();
    assert_eq!(e.code, ErrorCode::BadRequest, "{e}");
    let e = get_one::<vitastar_proto::MapAck>(
        &s,
        &keys::map_update("office01").unwrap(),
        Some(vec![0x81, 0xa1, b'x', 0x01]),
        t,
    )
    .await
    .unwrap()
    .unwrap_err();
    assert_eq!(e.code, ErrorCode::MalformedPayload, "{e}");

    // Garbage on the subscribed topics is dropped with a log line.
    for key in [
        keys::map_update("office01").unwrap(),
        keys::robot_goal("r1").unwrap(),
        keys::robot_pose("r1").unwrap(),
        keys::map_changed("office01").unwrap(),
    ] {
        s.put(key, b"\x00\x01\x02not msgpack".to_vec())
            .await
            .unwrap();
    }
    tokio::time::sleep(Duration::from_millis(500)).await;
    // Everyone is still alive and serving.
    for p in [&mut stack.map_ingest, &mut stack.guidance, &mut stack.astar] {
        let p = p.as_mut().unwrap();
        assert_eq!(p.try_exit(), None, "{} died:\n{}", p.name, p.log());
    }
    let plan = query_plan(&s, "office01", a, b, Planner::Vit, Duration::from_secs(60))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(plan.planner, Planner::Vit);
    assert!(
        stack
            .map_ingest
            .as_ref()
            .unwrap()
            .log()
            .contains("map update refused")
    );
}

/// guidance-inference bounds the queries it holds (`--max-pending`): past the bound, a query is
/// refused at once with BUSY instead of queueing; once the queue drains, queries
/// are answered again.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn guidance_inference_refuses_queries_past_its_bound() {
    let (stack, s) = Stack::with_client(StackOptions {
        maps: vec!["office01".into()],
        guidance: vec!["vit".into()],
        astar: false,
        guidance_args: ["--max-pending", "1", "--workers", "1"]
            .map(String::from)
            .to_vec(),
        ..Default::default()
    })
    .await;
    let (_, pm) = load_mrpb("office01").unwrap();
    let key = keys::guidance("vit").unwrap();
    let rev = map_revision(&s, "office01").await;
    let request = |i: usize| {
        let (a, b) = world_pairs(&pm, 4, 40 + i as u64)[i];
        encode(&vitastar_proto::GuidanceRequest::new(
            "office01",
            rev,
            vitastar_core::GridOptions::default().into(),
            pm.info.world_to_cell(a.x, a.y).unwrap().into(),
            pm.info.world_to_cell(b.x, b.y).unwrap().into(),
        ))
        .unwrap()
    };
    // Four at once: the first holds the only place (it also fetches the map), the others arrive
    // while it is being answered.
    let mut tasks = Vec::new();
    for i in 0..4 {
        let (s, key, payload) = (s.clone(), key.clone(), request(i));
        tasks.push(tokio::spawn(async move {
            get_one::<vitastar_proto::GuidanceReply>(&s, &key, Some(payload), QUERY_TIMEOUT).await
        }));
    }
    let (mut ok, mut busy) = (0, 0);
    for t in tasks {
        match t.await.unwrap().unwrap() {
            Got::Ok(rep) => {
                assert_eq!((rep.width, rep.height), (pm.info.width, pm.info.height));
                ok += 1;
            }
            Got::Err(e) => {
                assert_eq!(e.code, ErrorCode::Busy, "{e}");
                assert_eq!(
                    e.message,
                    "guidance-inference is busy (1 queries waiting or running)"
                );
                busy += 1;
            }
            Got::NoReply => panic!("a query got no reply\n{}", stack.logs()),
        }
    }
    assert!(ok >= 1 && busy >= 1, "{ok} answered, {busy} refused");
    // The place is free again.
    let rep = get_one::<vitastar_proto::GuidanceReply>(&s, &key, Some(request(0)), QUERY_TIMEOUT)
        .await
        .unwrap();
    assert!(matches!(rep, Got::Ok(_)), "{rep:?}");
}

/// `--fallback-astar`: with no guidance-inference running, a ViT-A* query is answered by plain
/// A* (the in-process A* plan), and the plan says so and why; without the flag the same query
/// fails with SERVICE_UNAVAILABLE.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn guidance_down_falls_back_to_astar_when_asked_to() {
    let (stack, s) = Stack::with_client(StackOptions {
        astar_args: ["--fallback-astar"].map(String::from).to_vec(),
        ..Default::default()
    })
    .await;
    let (_, pm) = load_mrpb("office01").unwrap();
    let (a, b) = world_pairs(&pm, 1, 31)[0];
    let plan = match timed_query(&s, "office01", a, b, Planner::Vit).await {
        Got::Ok(p) => p,
        other => panic!("{other:?}\n{}", stack.logs()),
    };
    assert_eq!(plan.planner, Planner::Astar);
    assert_eq!(plan.alpha, None);
    let why = plan
        .fallback
        .as_deref()
        .expect("the plan says it fell back");
    assert!(
        why.starts_with(
            "vit guidance failed: SERVICE_UNAVAILABLE (252): no guidance-inference (vit) answered"
        ),
        "{why}"
    );
    let local = in_process_plan(&pm, a, b, None).unwrap();
    let poses: Vec<vitastar_proto::PoseMsg> = local.poses.iter().map(|&p| p.into()).collect();
    assert_eq!(plan.poses, poses);
    assert!(
        stack
            .astar
            .as_ref()
            .unwrap()
            .log()
            .contains("planning with plain A* instead (--fallback-astar)")
    );
    // A plain A* query carries no fallback.
    let plain = timed_query(&s, "office01", a, b, Planner::Astar)
        .await
        .unwrap();
    assert_eq!(plain.fallback, None);

    let (_plain_stack, s2) = Stack::with_client(StackOptions::default()).await;
    match timed_query(&s2, "office01", a, b, Planner::Vit).await {
        Got::Err(e) => assert_eq!(e.code, ErrorCode::ServiceUnavailable, "{e}"),
        other => panic!("{other:?}"),
    }
}

/// Deadlines: a plan query with a 1 ms budget on a map not yet fetched (mall: its transfer and
/// conversion alone take longer) is answered TIMEOUT at once, and the next query is planned;
/// guidance-inference drops a query whose budget runs out while it waits for its one worker
/// (TIMEOUT, counted in its log) and answers the one it was busy with.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn spent_budgets_are_answered_timeout() {
    let (stack, s) = Stack::with_client(StackOptions {
        maps: vec!["mall".into(), "office01".into()],
        guidance: vec!["vit".into()],
        guidance_args: ["--workers", "1"].map(String::from).to_vec(),
        ..Default::default()
    })
    .await;
    let (_, mall) = load_mrpb("mall").unwrap();
    let (a, b) = world_pairs(&mall, 1, 5)[0];
    let mut req = vitastar_proto::PlanRequest::new("mall", a, b, Planner::Astar);
    req.timeout_ms = Some(1);
    let sel = format!("{}?{}", keys::PLAN, req.to_params());
    let t0 = std::time::Instant::now();
    let e = get_one::<vitastar_proto::Plan>(&s, &sel, None, QUERY_TIMEOUT)
        .await
        .unwrap()
        .unwrap_err();
    assert_eq!(e.code, ErrorCode::Timeout, "{e}");
    assert!(t0.elapsed() < Duration::from_secs(5), "{:?}", t0.elapsed());
    req.timeout_ms = Some(30_000);
    let plan = get_one::<vitastar_proto::Plan>(
        &s,
        &format!("{}?{}", keys::PLAN, req.to_params()),
        None,
        QUERY_TIMEOUT,
    )
    .await
    .unwrap()
    .unwrap();
    assert_eq!(
        plan.expansions,
        in_process_plan(&mall, a, b, None).unwrap().expansions as u64
    );

    let (_, pm) = load_mrpb("office01").unwrap();
    let key = keys::guidance("vit").unwrap();
    let rev = map_revision(&s, "office01").await;
    let request = |i: usize, timeout_ms: Option<u32>| {
        let (a, b) = world_pairs(&pm, 2, 60)[i];
        let mut r = vitastar_proto::GuidanceRequest::new(
            "office01",
            rev,
            vitastar_core::GridOptions::default().into(),
            pm.info.world_to_cell(a.x, a.y).unwrap().into(),
            pm.info.world_to_cell(b.x, b.y).unwrap().into(),
        );
        r.timeout_ms = timeout_ms;
        encode(&r).unwrap()
    };
    // The first takes the only worker (after fetching the map); the second, with 100 ms to
    // live, cannot get it in time.
    let first = {
        let (s, key, payload) = (s.clone(), key.clone(), request(0, None));
        tokio::spawn(async move {
            get_one::<vitastar_proto::GuidanceReply>(&s, &key, Some(payload), QUERY_TIMEOUT).await
        })
    };
    tokio::time::sleep(Duration::from_millis(20)).await;
    let e = get_one::<vitastar_proto::GuidanceReply>(
        &s,
        &key,
        Some(request(1, Some(100))),
        QUERY_TIMEOUT,
    )
    .await
    .unwrap()
    .unwrap_err();
    assert_eq!(e.code, ErrorCode::Timeout, "{e}");
    assert!(
        e.message
            .starts_with("the requester's budget of 100 ms ran out"),
        "{e}"
    );
    let rep = first.await.unwrap().unwrap().unwrap();
    assert_eq!((rep.width, rep.height), (pm.info.width, pm.info.height));
    let log = stack.guidance.as_ref().unwrap().log();
    assert!(log.contains("(1 dropped so far)"), "{log}");
}
