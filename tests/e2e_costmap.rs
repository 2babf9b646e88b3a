//! Costmap plans over Zenoh (real router, map-ingest and astar-search): a request's cost model
//! and costmap parameters (selector and payload), answered exactly as the in-process costmap
//! A* answers; Dijkstra agrees; wastar runs the guided costmap search; JPS refused with a code; bad
//! parameters refused; binary plans unchanged; a map uploaded as a costmap planned on its own
//! costs.

use std::time::Duration;

use vitastar_core::costmap::{Costmap, InflationParams};
use vitastar_core::plan::{PlanOptions, plan_world};
use vitastar_core::search::StepCosts;
use vitastar_core::{Cell, GridOptions, Mode, PlanningMap, Pose2, Searcher};
use vitastar_e2e::*;
use vitastar_proto::{
    CostModel, CostmapParams, ErrorCode, MapAck, MapMsg, Plan, PlanRequest, Planner, PoseSpec,
    encode, keys,
};

const T: Duration = Duration::from_secs(20);

/// Spot's costmap radii (deploy/robots/spot.yaml): inscribed 0.25 m, inflation 0.70 m.
fn spot() -> CostmapParams {
    vitastar_svc::robots::shipped_costmap_params("spot").unwrap()
}

/// Two rooms of office01 (cells (107, 90) and (200, 82)) whose doors Spot's binary inflation
/// closes (the CLI's door test), as world poses.
fn rooms(pm: &PlanningMap) -> (PoseSpec, PoseSpec) {
    let (sx, sy) = pm.info.cell_to_world(Cell::new(107, 90));
    let (gx, gy) = pm.info.cell_to_world(Cell::new(200, 82));
    (
        PoseSpec::new(sx, sy, None),
        PoseSpec::new(gx, gy, Some(0.0)),
    )
}

async fn ask(s: &zenoh::Session, req: &PlanRequest) -> Got<Plan> {
    get_one(s, &format!("{}?{}", keys::PLAN, req.to_params()), None, T)
        .await
        .unwrap()
}

/// The in-process costmap A* plan of the same query on office01 with `params`.
fn in_process(
    occ: &vitastar_core::OccupancyMap,
    params: &CostmapParams,
    start: PoseSpec,
    goal: PoseSpec,
) -> (Costmap, vitastar_core::plan::PathPlan) {
    let inflation = InflationParams::new(
        params.inscribed_radius_m,
        params.inflation_radius_m,
        params.cost_scaling_factor,
    )
    .unwrap();
    let costmap = Costmap::from_occupancy(occ, &GridOptions::default(), &inflation).unwrap();
    let step_costs = StepCosts::new(params.neutral_cost, params.cost_factor, false).unwrap();
    let info = costmap.info;
    let grid = step_costs
        .passable_grid(info.width, info.height, costmap.costs())
        .unwrap();
    let pm = PlanningMap { info, grid };
    let mut searcher = Searcher::new(&pm.grid);
    let mode = Mode::CostmapAStar {
        costs: costmap.costs(),
        step_costs: &step_costs,
    };
    let plan = plan_world(
        &pm,
        &mut searcher,
        Pose2::new(start.x, start.y, 0.0),
        Pose2::new(goal.x, goal.y, goal.yaw.unwrap()),
        mode,
        &PlanOptions::default(),
    )
    .unwrap();
    (costmap, plan)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn costmap_plans_over_zenoh_equal_in_process_costmap_astar() {
    let (stack, s) = Stack::with_client(StackOptions::default()).await;
    let (occ, pm) = load_mrpb("office01").unwrap();
    let (a, b) = rooms(&pm);

    // Costmap A* with Spot's radii, asked by selector parameters.
    let mut req = PlanRequest::new("office01", a, b, Planner::Astar);
    req.cost_model = Some(CostModel::Costmap);
    req.costmap = Some(spot());
    let plan = ask(&s, &req).await.unwrap();
    let (costmap, want) = in_process(&occ, &spot(), a, b);
    assert_eq!(plan.cost_model, CostModel::Costmap);
    assert_eq!(plan.cost, want.cost, "the in-process costmap A* cost");
    assert_eq!(plan.length_m, want.length_m);
    assert_eq!(plan.expansions, want.expansions as u64);
    assert_eq!(plan.poses.len(), want.poses.len());
    // Neutral-cost cell units: more than the octile length (in cells) near walls.
    assert!(
        plan.cost > plan.length_m / 0.05 + 1.0,
        "{} {}",
        plan.cost,
        plan.length_m
    );

    // Dijkstra: the same optimal cost; as a payload request too.
    let mut dreq = req.clone();
    dreq.planner = Planner::Dijkstra;
    let d = get_one::<Plan>(&s, keys::PLAN, Some(encode(&dreq).unwrap()), T)
        .await
        .unwrap()
        .unwrap();
    assert!(
        (d.cost - plan.cost).abs() < 1e-9,
        "{} {}",
        d.cost,
        plan.cost
    );
    assert!(d.expansions > plan.expansions);

    // JPS: a coded refusal, before any work.
    let mut r = req.clone();
    r.planner = Planner::Jps;
    let e = ask(&s, &r).await.unwrap_err();
    assert_eq!(e.code, ErrorCode::InvalidPlanner, "{e:?}");
    assert!(
        e.message.starts_with("jps needs uniform octile step costs"),
        "{}",
        e.message
    );
    // wastar (the learned planners' search with a constant guidance, no model): core's
    // guided costmap search, a costmap plan no cheaper than the optimum and fewer expansions.
    let mut w = req.clone();
    w.planner = Planner::Wastar;
    let wa = ask(&s, &w).await.unwrap();
    assert_eq!(wa.cost_model, CostModel::Costmap);
    assert!(wa.cost >= plan.cost - 1e-9, "{} {}", wa.cost, plan.cost);
    assert!(wa.alpha.is_some());

    // Bad parameters: BAD_REQUEST naming them.
    let sel = format!(
        "{}?map=office01;start=1,1;goal=2,2;planner=astar;cost_model=costmap;inscribed_radius=0.8;inflation_radius=0.7",
        keys::PLAN
    );
    let e = get_one::<Plan>(&s, &sel, None, T)
        .await
        .unwrap()
        .unwrap_err();
    assert_eq!(e.code, ErrorCode::BadRequest);
    assert_eq!(
        e.message,
        "inscribed_radius_m (0.8 m) must not be larger than inflation_radius_m (0.7 m)"
    );
    let sel = format!(
        "{}?map=office01;start=1,1;goal=2,2;planner=astar;neutral_cost=x",
        keys::PLAN
    );
    let e = get_one::<Plan>(&s, &sel, None, T)
        .await
        .unwrap()
        .unwrap_err();
    assert_eq!(e.code, ErrorCode::BadRequest);

    // Binary, the default, is unchanged: the in-process binary plan.
    let bin = ask(&s, &PlanRequest::new("office01", a, b, Planner::Astar))
        .await
        .unwrap();
    assert_eq!(bin.cost_model, CostModel::Binary);
    let want_bin = in_process_plan(&pm, a, b, None).unwrap();
    assert_eq!(bin.cost, want_bin.cost);

    // The same costmap uploaded as a costmap: planned on its own costs with no cost model in
    // the request, the same plan.
    let msg = MapMsg::from_costmap("office01-cost", 0, "map", &costmap);
    let ack = get_one::<MapAck>(
        &s,
        &keys::map_update("office01-cost").unwrap(),
        Some(encode(&msg).unwrap()),
        T,
    )
    .await
    .unwrap()
    .unwrap();
    assert!(ack.revision > 0);
    let own = ask(&s, &PlanRequest::new("office01-cost", a, b, Planner::Astar))
        .await
        .unwrap();
    assert_eq!(own.cost_model, CostModel::Costmap);
    assert_eq!((own.cost, own.poses.len()), (plan.cost, plan.poses.len()));
    // Binary on a costmap: its cells of cost >= 253 are the obstacles (doors stay open).
    let mut b_req = PlanRequest::new("office01-cost", a, b, Planner::Jps);
    b_req.cost_model = Some(CostModel::Binary);
    let jps = ask(&s, &b_req).await.unwrap();
    assert_eq!(jps.cost_model, CostModel::Binary);
    assert!(jps.cost < own.cost);
    drop(stack);
}
