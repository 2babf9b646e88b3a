//! End to end: plans over Zenoh (router + map-ingest + guidance-inference + astar-search, each
//! its own process) equal the in-process plans of the same queries.

use std::time::Duration;

use vitastar_e2e::*;
use vitastar_proto::{ErrorCode, Planner};

async fn assert_same(
    s: &zenoh::Session,
    map: &str,
    over: &vitastar_proto::Plan,
    local: &vitastar_core::plan::PathPlan,
) {
    let poses: Vec<vitastar_proto::PoseMsg> = local.poses.iter().map(|&p| p.into()).collect();
    assert_eq!(over.poses, poses, "{map}: poses differ");
    assert_eq!(over.cost, local.cost, "{map}: cost differs");
    assert_eq!(
        over.search_cost, local.search_cost,
        "{map}: search path cost differs"
    );
    assert!(
        over.timings.shorten_ms >= 0.0 && over.timings.shorten_ms <= over.timings.total_ms,
        "{map}: shortening time {} of {} ms",
        over.timings.shorten_ms,
        over.timings.total_ms
    );
    assert_eq!(over.length_m, local.length_m, "{map}: length differs");
    assert_eq!(
        over.expansions, local.expansions as u64,
        "{map}: expansions differ"
    );
    assert_eq!(
        over.goal_cell,
        local.goal_cell.into(),
        "{map}: goal cell differs"
    );
    assert_eq!(over.map_id, map);
    assert_eq!(over.map_revision, map_revision(s, map).await);
    assert_eq!(over.frame_id, "map");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn model_free_plans_over_zenoh_equal_in_process_plans_on_the_five_mrpb_maps() {
    let (stack, s) = Stack::with_client(StackOptions {
        maps: MRPB_MAPS.iter().map(|s| s.to_string()).collect(),
        ..Default::default()
    })
    .await;
    for map in MRPB_MAPS {
        let (_, pm) = load_mrpb(map).unwrap();
        for (i, (start, goal)) in world_pairs(&pm, 3, 11).into_iter().enumerate() {
            let local = in_process_plan(&pm, start, goal, None).unwrap();
            // One query over Zenoh, which must be answered with a plan.
            let ask = async |planner| match query_plan(
                &s,
                map,
                start,
                goal,
                planner,
                Duration::from_secs(20),
            )
            .await
            .unwrap()
            {
                Got::Ok(p) => p,
                other => panic!("{map} pair {i}, {planner}: {other:?}\n{}", stack.logs()),
            };
            let over = ask(Planner::Astar).await;
            assert_same(&s, map, &over, &local).await;
            assert_eq!(over.planner, Planner::Astar);
            assert_eq!(over.alpha, None, "{map}: A* runs no guided search");
            assert!(over.poses.len() > 10, "{map}: trivial path");
            assert_eq!(over.timings.guidance_ms, 0.0);
            // Jump point search over Zenoh: A*'s optimal length from far fewer expansions.
            let jps = ask(Planner::Jps).await;
            assert_eq!(jps.planner, Planner::Jps);
            assert!(
                (jps.cost - local.cost).abs() < 1e-9,
                "{map}: JPS {} vs A* {}",
                jps.cost,
                local.cost
            );
            assert!(
                jps.expansions < over.expansions,
                "{map}: {} jump points",
                jps.expansions
            );
            // Equally short paths may leave the start in another direction: compare positions.
            let ends = |p: &vitastar_proto::Plan| {
                let (a, b) = (p.poses[0], p.poses[p.poses.len() - 1]);
                [(a.x, a.y), (b.x, b.y)]
            };
            assert_eq!(ends(&jps), ends(&over), "{map}: JPS path ends");
            // The constant-guidance baseline: the guided search with 0.5 in every cell.
            let constant = vec![vitastar_core::cost::snap(0.5); pm.grid.len()];
            let local = in_process_plan(&pm, start, goal, Some(&constant)).unwrap();
            let wastar = ask(Planner::Wastar).await;
            assert_same(&s, map, &wastar, &local).await;
            assert_eq!(wastar.planner, Planner::Wastar);
            assert!(
                wastar.alpha.is_some(),
                "{map}: wastar runs the guided search"
            );
        }
    }
}

/// Guidance through the router, over TCP only (shared memory off in every service): how it
/// travels from a GPU box on another host.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn guided_plans_over_zenoh_equal_in_process_guided_plans() {
    guided_plans_equal_in_process_plans(false, false).await;
}

/// The same with the guidance hot path as a direct peer link and Zenoh's shared memory (as
/// `vitastar up` runs it).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn guided_plans_over_a_direct_guidance_link_equal_in_process_guided_plans() {
    guided_plans_equal_in_process_plans(true, true).await;
}

async fn guided_plans_equal_in_process_plans(guidance_link: bool, shm: bool) {
    let stack = Stack::start(StackOptions {
        maps: vec!["office01".into()],
        guidance: vec!["vit".into(), "cnn".into()],
        guidance_link,
        service_cfg: if shm {
            vec![]
        } else {
            vec!["transport/shared_memory/enabled:false".into()]
        },
        ..Default::default()
    })
    .await
    .unwrap();
    if let Some(e) = &stack.guidance_endpoint {
        // guidance-inference answers on its own listener, the one astar-search links to.
        let revision = {
            let s = stack.client().await.unwrap();
            let r = map_revision(&s, "office01").await;
            let _ = s.close().await;
            r
        };
        let direct = client(e, &[]).await.unwrap();
        let (_, pm) = load_mrpb("office01").unwrap();
        let (start, goal) = world_pairs(&pm, 1, 5)[0];
        let req = vitastar_proto::GuidanceRequest::new(
            "office01",
            revision,
            vitastar_core::GridOptions::default().into(),
            pm.info.world_to_cell(start.x, start.y).unwrap().into(),
            pm.info.world_to_cell(goal.x, goal.y).unwrap().into(),
        );
        let rep = get_one::<vitastar_proto::GuidanceReply>(
            &direct,
            &vitastar_proto::keys::guidance("vit").unwrap(),
            Some(vitastar_proto::encode(&req).unwrap()),
            Duration::from_secs(60),
        )
        .await
        .unwrap()
        .unwrap();
        assert_eq!((rep.width, rep.height), (pm.info.width, pm.info.height));
        assert_eq!(rep.values().unwrap().len(), pm.grid.len());
        let _ = direct.close().await;
    }
    let s = stack.client().await.unwrap();
    let (_, pm) = load_mrpb("office01").unwrap();
    for (kind, planner) in [("vit", Planner::Vit), ("cnn", Planner::Cnn)] {
        let model =
            vitastar_guidance::GuidanceModel::load(&model_path(kind).unwrap(), &Default::default())
                .unwrap();
        assert_eq!(model.kind(), kind);
        for (start, goal) in world_pairs(&pm, 2, 5) {
            let (over, _, _) = guided_query_equals_local(
                &stack, &s, &pm, "office01", &model, planner, start, goal,
            )
            .await;
            // 280 x 280 cells: `auto` takes the large maps' alpha.
            assert_eq!(over.alpha, Some(0.5));
            let t = &over.timings;
            assert!(
                t.inference_ms > 0.0 && t.guidance_ms >= t.inference_ms,
                "{t:?}"
            );
            // The same query again is answered from the guidance cache: no second transfer.
            let again = query_plan(
                &s,
                "office01",
                start,
                goal,
                planner,
                Duration::from_secs(60),
            )
            .await
            .unwrap()
            .unwrap();
            assert_eq!(again.poses, over.poses);
            assert_eq!(again.timings.inference_ms, 0.0);
            assert!(
                again.timings.guidance_ms < over.timings.guidance_ms,
                "{:?} vs {:?}",
                again.timings,
                over.timings
            );
        }
    }
    // Whether the guidance maps crossed in shared memory: astar-search maps guidance-inference's
    // segment when it reads a reply from it.
    let pid = |p: &Option<Proc>| p.as_ref().and_then(|p| p.pid()).unwrap();
    let (g, a) = (
        shm_segments(pid(&stack.guidance)),
        shm_segments(pid(&stack.astar)),
    );
    let shared: Vec<_> = g.intersection(&a).collect();
    // Zenoh needs a writable /dev/shm for its segments (without one it falls back to TCP).
    let dev_shm_writable = std::fs::metadata("/dev/shm")
        .map(|m| m.is_dir() && !m.permissions().readonly())
        .unwrap_or(false);
    if shm && !dev_shm_writable {
        eprintln!("no writable /dev/shm here: the shared-memory check is skipped");
    } else if shm {
        assert!(
            !shared.is_empty(),
            "no shared-memory segment in common: guidance-inference {g:?}, astar-search {a:?}"
        );
    } else {
        assert!(shared.is_empty(), "shared memory is off, yet {shared:?}");
    }
}

/// One guided query on `map` over Zenoh and the same query in-process, with the guidance
/// computed in-process by `model`: checks that both give the same plan and returns the plan
/// received, the in-process one and the guidance.
async fn guided_query_equals_local(
    stack: &Stack,
    s: &zenoh::Session,
    pm: &vitastar_core::PlanningMap,
    map: &str,
    model: &vitastar_guidance::GuidanceModel,
    planner: Planner,
    start: vitastar_proto::PoseSpec,
    goal: vitastar_proto::PoseSpec,
) -> (
    vitastar_proto::Plan,
    vitastar_core::plan::PathPlan,
    Vec<f32>,
) {
    let sc = pm.info.world_to_cell(start.x, start.y).unwrap();
    let gc = pm.info.world_to_cell(goal.x, goal.y).unwrap();
    let guidance = model.infer(&pm.grid, sc, gc).unwrap();
    let local = in_process_plan(pm, start, goal, Some(&guidance)).unwrap();
    let over = match query_plan(s, map, start, goal, planner, Duration::from_secs(60))
        .await
        .unwrap()
    {
        Got::Ok(p) => p,
        other => panic!("{map}, {planner}: {other:?}\n{}", stack.logs()),
    };
    assert_same(s, map, &over, &local).await;
    assert_eq!(over.planner, planner);
    (over, local, guidance)
}

/// Writes a 60 x 60 map_server map (0.05 m cells): rooms split by walls two cells thick, each
/// with a door, and a few pillars. Returns the YAML file.
fn small_map(dir: &std::path::Path) -> std::path::PathBuf {
    let side = 60;
    let mut data = Vec::with_capacity(side * side);
    for r in 0..side {
        for c in 0..side {
            let wall_v = (29..31).contains(&c) && !(8..13).contains(&r) && !(44..48).contains(&r);
            let wall_h = (20..22).contains(&r) && c < 29 && !(5..9).contains(&c);
            let pillar = (r % 12 == 6 && c % 12 == 9) && c > 31;
            data.push(if wall_v || wall_h || pillar { 100 } else { 0 });
        }
    }
    let info = vitastar_core::MapInfo::new(side as u32, side as u32, 0.05, Default::default());
    let map = vitastar_core::OccupancyMap::new(info.unwrap(), data).unwrap();
    std::fs::create_dir_all(dir).unwrap();
    let yaml = dir.join("small.yaml");
    vitastar_core::mapio::save_map(&map, &yaml).unwrap();
    yaml
}

/// On a small map astar-search's default `--alpha auto` takes the small maps' greedier key,
/// and the plans still equal the in-process plans with that key.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn guided_plans_on_a_small_map_use_the_small_maps_alpha() {
    let dir = std::env::temp_dir().join(format!("vitastar-e2e-small-{}", std::process::id()));
    let yaml = small_map(&dir);
    let (stack, s) = Stack::with_client(StackOptions {
        maps: vec![format!("small={}", yaml.display())],
        guidance: vec!["vit".into()],
        ..Default::default()
    })
    .await;
    let occ = vitastar_core::mapio::load_map_yaml(&yaml).unwrap();
    let pm =
        vitastar_core::PlanningMap::from_occupancy(&occ, &vitastar_core::GridOptions::default())
            .unwrap();
    let model =
        vitastar_guidance::GuidanceModel::load(&model_path("vit").unwrap(), &Default::default())
            .unwrap();
    let mut greedier = 0;
    for (start, goal) in world_pairs(&pm, 4, 3) {
        let (over, local, guidance) =
            guided_query_equals_local(&stack, &s, &pm, "small", &model, Planner::Vit, start, goal)
                .await;
        assert_eq!(over.alpha, Some(0.2));
        let sc = pm.info.world_to_cell(start.x, start.y).unwrap();
        let gc = pm.info.world_to_cell(goal.x, goal.y).unwrap();
        // The large maps' key would have searched differently at least once.
        let at_half = vitastar_core::search::search(
            &pm.grid,
            sc,
            gc,
            vitastar_core::Mode::Guided {
                cost: &guidance,
                alpha: 0.5,
            },
            &Default::default(),
        )
        .unwrap();
        greedier += usize::from(at_half.expansions != local.expansions);
    }
    assert!(
        greedier > 0,
        "alpha 0.2 and 0.5 searched alike on every pair"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_queries_get_coded_errors() {
    let (_stack, s) = Stack::with_client(StackOptions::default()).await;
    let t = Duration::from_secs(10);
    let get = |sel: String| {
        let s = s.clone();
        async move {
            get_one::<vitastar_proto::Plan>(&s, &sel, None, t)
                .await
                .unwrap()
                .unwrap_err()
        }
    };
    let e = get("vitastar/plan?start=0,0;goal=1,1".into()).await;
    assert_eq!(
        (e.code, e.message.as_str()),
        (ErrorCode::BadRequest, "missing parameter `map`")
    );
    let e = get("vitastar/plan?map=office01;start=0,0;goal=1,1;planner=rrt".into()).await;
    assert_eq!(e.code, ErrorCode::InvalidPlanner);
    let e = get("vitastar/plan?map=nowhere;start=0,0;goal=1,1;planner=astar".into()).await;
    assert_eq!(e.code, ErrorCode::UnknownMap, "{e}");
    assert!(e.message.contains("nowhere"), "{e}");
    let e = get("vitastar/plan?map=office01;start=100,0;goal=1,1;planner=astar".into()).await;
    assert_eq!(e.code, ErrorCode::StartOutsideMap, "{e}");
    let e = get("vitastar/plan?map=office01;start=0,0;goal=1,-100;planner=astar".into()).await;
    assert_eq!(e.code, ErrorCode::GoalOutsideMap, "{e}");
    // The first blocked cell of office01 (image order).
    let (_, pm) = load_mrpb("office01").unwrap();
    let wall = (0..pm.grid.len())
        .map(|i| pm.grid.cell(i))
        .find(|&c| !pm.grid.is_free(c))
        .unwrap();
    let (wx, wy) = pm.info.cell_to_world(wall);
    let (start, goal) = world_pairs(&pm, 1, 3)[0];
    let e = get(format!(
        "vitastar/plan?map=office01;start={wx},{wy};goal={},{};planner=astar",
        goal.x, goal.y
    ))
    .await;
    assert_eq!(e.code, ErrorCode::StartOccupied, "{e}");
    let e = get(format!(
        "vitastar/plan?map=office01;start={},{};goal={wx},{wy};planner=astar",
        start.x, start.y
    ))
    .await;
    assert_eq!(e.code, ErrorCode::GoalOccupied, "{e}");
    // No guidance-inference in this stack: a guided query says so, quickly.
    let t0 = std::time::Instant::now();
    let e = get(format!(
        "vitastar/plan?map=office01;start={},{};goal={},{};planner=vit",
        start.x, start.y, goal.x, goal.y
    ))
    .await;
    assert_eq!(e.code, ErrorCode::ServiceUnavailable, "{e}");
    assert!(e.message.contains("guidance-inference"), "{e}");
    assert!(t0.elapsed() < Duration::from_secs(5));
}
