//! Cost models on the wire: selector parameters, validation, which planners plan under which
//! model, and the costmap a costmap plan searches.

use vitastar_core::costmap::{Costmap, InflationParams, LETHAL_OBSTACLE};
use vitastar_core::{GridOptions, MapInfo, OccupancyMap, Pose2};
use vitastar_proto::convert::planning_costmap;
use vitastar_proto::*;

const BASE: &str = "map=office01;start=1,1;goal=2,2,0;planner=astar";

#[test]
fn cost_parameters_parse_round_trip_and_default() {
    let r = PlanRequest::from_params(BASE).unwrap();
    assert_eq!((r.cost_model, r.costmap), (None, None));
    let r = PlanRequest::from_params(&format!("{BASE};cost_model=costmap")).unwrap();
    assert_eq!((r.cost_model, r.costmap), (Some(CostModel::Costmap), None));
    assert_eq!(
        r.resolve_cost(CostModel::Binary),
        (CostModel::Costmap, Some(CostmapParams::default()))
    );
    let r = PlanRequest::from_params(&format!(
        "{BASE};cost_model=costmap;inscribed_radius=0.25;inflation_radius=0.7;cost_scaling_factor=5;neutral_cost=66;cost_factor=0.55"
    ))
    .unwrap();
    assert_eq!(
        r.costmap,
        Some(CostmapParams {
            inscribed_radius_m: 0.25,
            inflation_radius_m: 0.7,
            cost_scaling_factor: 5.0,
            neutral_cost: 66,
            cost_factor: 0.55,
        })
    );
    r.validate().unwrap();
    assert_eq!(PlanRequest::from_params(&r.to_params()).unwrap(), r);
    // One parameter: the others take their defaults, the model is the map's own.
    let r = PlanRequest::from_params(&format!("{BASE};inscribed_radius=0.3")).unwrap();
    assert_eq!(r.cost_model, None);
    assert_eq!(
        r.costmap,
        Some(CostmapParams {
            inscribed_radius_m: 0.3,
            ..CostmapParams::default()
        })
    );
    assert_eq!(CostmapParams::default().cost_scaling_factor, 10.0);
    assert_eq!(CostmapParams::default().neutral_cost, 50);
    assert_eq!(CostmapParams::default().cost_factor, 3.0);
}

#[test]
fn bad_cost_parameters_are_coded_errors() {
    let err = |p: &str| PlanRequest::from_params(&format!("{BASE};{p}")).unwrap_err();
    assert_eq!(
        err("cost_model=weighted").to_string(),
        "parameter `cost_model`: expected binary or costmap, got `weighted`"
    );
    assert_eq!(err("cost_model=weighted").code(), ErrorCode::BadRequest);
    assert_eq!(
        err("inscribed_radius=NaN").to_string(),
        "parameter `inscribed_radius`: expected metres, got `NaN`"
    );
    assert_eq!(
        err("neutral_cost=1.5").to_string(),
        "parameter `neutral_cost`: expected an integer in 1..=255, got `1.5`"
    );
    assert_eq!(
        err("cost_factor=1;cost_factor=2"),
        ParamError::Duplicate("cost_factor".into())
    );
    // Parsed, then checked as a whole.
    let invalid = |p: &str| {
        PlanRequest::from_params(&format!("{BASE};{p}"))
            .unwrap()
            .validate()
            .unwrap_err()
    };
    let e = invalid("inscribed_radius=0.5;inflation_radius=0.2");
    assert_eq!(e.code, ErrorCode::BadRequest);
    assert_eq!(
        e.message,
        "inscribed_radius_m (0.5 m) must not be larger than inflation_radius_m (0.2 m)"
    );
    assert_eq!(
        invalid("inscribed_radius=-1").message,
        "inscribed_radius_m must be a finite number of metres >= 0, got -1"
    );
    assert_eq!(
        invalid("cost_scaling_factor=0").message,
        "cost_scaling_factor must be a finite number > 0 (per metre), got 0"
    );
    assert_eq!(
        invalid("inflation_radius=6").message,
        "inflation_radius_m must be at most 5 m, got 6"
    );
    assert_eq!(
        invalid("neutral_cost=0").message,
        "neutral_cost must be an integer in 1..=255, got 0"
    );
    assert_eq!(
        invalid("cost_factor=0.0001").message,
        "cost_factor must be a multiple of 0.001, got 0.0001"
    );
    assert_eq!(
        invalid("cost_model=binary;cost_factor=2").message,
        "costmap parameters need cost_model costmap (the request asks for binary)"
    );
    // The same checks on a payload's fields.
    let mut req = PlanRequest::from_params(BASE).unwrap();
    req.costmap = Some(CostmapParams {
        inflation_radius_m: f64::INFINITY,
        ..CostmapParams::default()
    });
    assert_eq!(req.validate().unwrap_err().code, ErrorCode::BadRequest);
}

#[test]
fn jps_alone_refuses_costmaps_with_a_code() {
    for p in Planner::ALL {
        assert!(p.refuses(CostModel::Binary).is_none(), "{p}");
        if p != Planner::Jps {
            assert!(p.refuses(CostModel::Costmap).is_none(), "{p}");
        }
    }
    let e = Planner::Jps.refuses(CostModel::Costmap).unwrap();
    assert_eq!(e.code, ErrorCode::InvalidPlanner);
    assert!(
        e.message.starts_with("jps needs uniform octile step costs"),
        "{}",
        e.message
    );
}

fn info(w: u32, h: u32) -> MapInfo {
    MapInfo::new(w, h, 0.05, Pose2::new(0.0, 0.0, 0.0)).unwrap()
}

#[test]
fn the_planning_costmap_of_both_layers_is_the_core_costmap() {
    // 9 x 5, one obstacle in the middle.
    let mut data = vec![0i8; 45];
    data[2 * 9 + 4] = 100;
    let occ = OccupancyMap::new(info(9, 5), data).unwrap();
    let grid = GridOptions::default();
    let params = CostmapParams {
        inscribed_radius_m: 0.05,
        inflation_radius_m: 0.15,
        ..CostmapParams::default()
    };
    let inflation = InflationParams::new(0.05, 0.15, 10.0).unwrap();
    let want = Costmap::from_occupancy(&occ, &grid, &inflation).unwrap();
    let msg = MapMsg::from_occupancy("m", 1, "map", &occ);
    let (costmap, step_costs, planning) = planning_costmap(&msg, &grid, &params).unwrap();
    assert_eq!(costmap, want);
    assert_eq!(step_costs.neutral_cost(), 50);
    // Cells of cost >= 253 (the obstacle and its 4 neighbours at 0.05 m) are blocked.
    assert_eq!(
        planning
            .grid
            .free_cells()
            .iter()
            .filter(|&&f| f == 0)
            .count(),
        5
    );
    // Published as a costmap, it comes back as it is with zero radii, and the same with its
    // own radii again (inflation keeps the higher cost).
    let cmsg = MapMsg::from_costmap("m", 1, "map", &costmap);
    assert_eq!(cmsg.layer, MapLayer::Costmap);
    assert_eq!(cmsg.to_costmap().unwrap(), costmap);
    let zero = CostmapParams::default();
    assert_eq!(planning_costmap(&cmsg, &grid, &zero).unwrap().0, costmap);
    assert_eq!(planning_costmap(&cmsg, &grid, &params).unwrap().0, costmap);
    let back: MapMsg = decode(&encode(&cmsg).unwrap()).unwrap();
    assert_eq!(back, cmsg);
    // Each layer refuses to be read as the other, with a clear error.
    assert_eq!(
        cmsg.to_occupancy().unwrap_err().to_string(),
        "invalid value for `layer` in map `m`: the map is a costmap, not an occupancy map"
    );
    assert_eq!(
        msg.to_costmap().unwrap_err().to_string(),
        "invalid value for `layer` in map `m`: the map is an occupancy map, not a costmap"
    );
    cmsg.validate_cells().unwrap();
    msg.validate_cells().unwrap();
    let mut short = cmsg.clone();
    short.data.pop();
    assert_eq!(
        short.validate_cells().unwrap_err().to_string(),
        "occupancy data has 44 cells but the map is 45 cells"
    );
    // Bad parameters are coded errors, before any work.
    let bad = CostmapParams {
        inscribed_radius_m: f64::NAN,
        ..CostmapParams::default()
    };
    assert_eq!(
        planning_costmap(&msg, &grid, &bad).unwrap_err().code,
        ErrorCode::BadRequest
    );
    assert_eq!(costmap.get(vitastar_core::Cell::new(4, 2)), LETHAL_OBSTACLE);
}
