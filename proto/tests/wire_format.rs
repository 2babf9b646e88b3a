//! Golden wire-format fixtures: every message type, encoded once and committed under
//! `tests/fixtures/*.msgpack`. The test checks that today's encoder writes exactly those bytes and
//! that the decoder reads them back to the same value, so any change of the wire format shows up
//! here. After an intended change, rewrite the fixtures with
//! `VITASTAR_BLESS=1 cargo test -p vitastar-proto --test wire_format` and bump
//! `PROTOCOL_VERSION` if old peers cannot read the new bytes.

use std::path::PathBuf;

use vitastar_proto::guidance::GridOptionsMsg;
use vitastar_proto::*;

fn fixture_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(format!("{name}.msgpack"))
}

fn check<T: Message + PartialEq + std::fmt::Debug>(name: &str, msg: &T) {
    let bytes = encode(msg).unwrap();
    let path = fixture_path(name);
    if std::env::var_os("VITASTAR_BLESS").is_some() {
        std::fs::write(&path, &bytes).unwrap();
    }
    let golden = std::fs::read(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (bless with VITASTAR_BLESS=1)", path.display()));
    assert_eq!(bytes, golden, "encoding of {name} changed");
    let back: T = decode(&golden).unwrap();
    assert_eq!(&back, msg, "decoding of {name} changed");
}

fn info() -> MapInfoMsg {
    MapInfoMsg {
        width: 3,
        height: 2,
        resolution: 0.05,
        origin: PoseMsg::new(-1.5, -2.0, 0.0),
    }
}

fn plan() -> Plan {
    Plan {
        version: PROTOCOL_VERSION,
        map_id: "office01".into(),
        map_revision: 1,
        frame_id: "map".into(),
        planner: Planner::Vit,
        poses: vec![
            PoseMsg::new(0.025, 0.075, 0.0),
            PoseMsg::new(0.075, 0.075, std::f64::consts::FRAC_PI_4),
        ],
        cost: 1.0,
        length_m: 0.05,
        expansions: 2,
        start_cell: CellMsg { col: 0, row: 1 },
        goal_cell: CellMsg { col: 1, row: 1 },
        timings: PlanTimings {
            total_ms: 1.5,
            map_ms: 0.25,
            guidance_ms: 0.5,
            inference_ms: 0.375,
            search_ms: 0.125,
            shorten_ms: 0.0625,
        },
        search_cost: 1.25,
        alpha: Some(0.5),
        fallback: None,
        cost_model: CostModel::Binary,
    }
}

#[test]
fn map_messages() {
    check(
        "map",
        &MapMsg {
            version: PROTOCOL_VERSION,
            id: "room02".into(),
            revision: 3,
            frame_id: "map".into(),
            info: info(),
            data: vec![0, 100, 255, 0, 0, 50],
            layer: MapLayer::Occupancy,
        },
    );
    // A costmap: its cost layer as is (0 free, 128 a cost, 253 inscribed, 254 lethal, 255
    // unknown); `map` (written before layers existed) is the same message without the field.
    check(
        "map_costmap",
        &MapMsg {
            version: PROTOCOL_VERSION,
            id: "room02".into(),
            revision: 3,
            frame_id: "map".into(),
            info: info(),
            data: vec![0, 128, 253, 254, 255, 0],
            layer: MapLayer::Costmap,
        },
    );
    check(
        "map_list",
        &MapList::new(vec![MapSummary {
            id: "room02".into(),
            revision: 3,
            frame_id: "map".into(),
            info: info(),
            source: "maps/mrpb/room02/map.yaml".into(),
            hash: String::new(),
            layer: MapLayer::Occupancy,
        }]),
    );
    check("map_changed", &MapChanged::new("room02", 4));
    check("map_ack", &MapAck::new("room02", 4));
}

#[test]
fn guidance_messages() {
    let grid = GridOptionsMsg {
        threshold: 65.0,
        allow_unknown: false,
        inflation_radius_m: 0.0,
    };
    let greq = GuidanceRequest::new(
        "maze",
        1,
        grid,
        CellMsg { col: 1, row: 2 },
        CellMsg { col: 30, row: 40 },
    );
    check("guidance_request", &greq);
    let mut timed = greq.clone();
    timed.timeout_ms = Some(7000);
    check("guidance_request_timeout", &timed);
    let (half, one) = (vitastar_core::cost::from_u16(0x8000), 1.0);
    let reply = GuidanceReply::from_steps("maze", 1, "vit", 2, 1, &[0x8000, 0xffff], 12.5);
    check("guidance_reply", &reply);
    assert_eq!(
        reply.cost,
        vec![0x00, 0x80, 0xff, 0xff],
        "u16 little-endian grid steps"
    );
    assert_eq!(reply.values().unwrap(), vec![half, one]);
    // Values pack to the same bytes; the golden reply reads in place (no copy of the cost bytes).
    assert_eq!(GuidanceReply::pack(&[half, one]), reply.cost);
    assert_eq!(reply.steps().unwrap(), vec![0x8000, 0xffff]);
    let golden = std::fs::read(fixture_path("guidance_reply")).unwrap();
    let view = GuidanceReplyRef::decode(&golden).unwrap();
    assert_eq!(view.cost.as_ptr_range(), {
        let at = golden.len() - 4 - 9 - "inference_ms".len() - 1;
        golden[at..at + 4].as_ptr_range()
    });
    assert_eq!(
        (view.map_id.as_str(), view.map_revision, view.model.as_str()),
        ("maze", 1, "vit")
    );
    assert_eq!((view.width, view.height, view.inference_ms), (2, 1, 12.5));
    assert_eq!(view.values().unwrap(), vec![half, one]);
    assert_eq!(view.steps().unwrap(), vec![0x8000, 0xffff]);
    // Read in place, it is checked as strictly as `decode` checks a message.
    let mut trailing = golden.clone();
    trailing.push(0xc0);
    assert_eq!(
        GuidanceReplyRef::decode(&trailing).unwrap_err().to_string(),
        "1 trailing bytes after a GuidanceReply"
    );
    let other = encode(&GuidanceRequest::new(
        "maze",
        1,
        grid,
        CellMsg { col: 1, row: 2 },
        CellMsg { col: 3, row: 4 },
    ))
    .unwrap();
    assert!(
        GuidanceReplyRef::decode(&other)
            .unwrap_err()
            .to_string()
            .starts_with("malformed GuidanceReply: "),
    );
    // Off-grid and out-of-range values go to the nearest step.
    assert_eq!(
        GuidanceReply::pack(&[0.5, 0.0, 2.0, f32::NAN]),
        vec![0x00, 0x80, 0x01, 0x00, 0xff, 0xff, 0x01, 0x00]
    );
    // A wrong length or a zero step is a malformed payload.
    let mut bad = reply.clone();
    bad.cost.pop();
    let e = bad.values().unwrap_err();
    assert_eq!(e.code, vitastar_proto::ErrorCode::MalformedPayload);
    assert_eq!(e.message, "guidance has 3 bytes, expected 2 x 2 x 1 = 4");
    // Absurd dimensions from the wire are a length error, not an overflow.
    let mut huge = reply.clone();
    (huge.width, huge.height) = (u32::MAX, u32::MAX);
    let e = huge.values().unwrap_err();
    assert_eq!(e.code, vitastar_proto::ErrorCode::MalformedPayload);
    assert_eq!(
        e.message,
        format!(
            "guidance has 4 bytes, expected 2 x {0} x {0} = {1}",
            u32::MAX,
            2 * (u32::MAX as u128).pow(2)
        )
    );
    bad.cost = vec![0x00, 0x80, 0x00, 0x00];
    let e = bad.values().unwrap_err();
    assert_eq!(e.code, vitastar_proto::ErrorCode::MalformedPayload);
    assert_eq!(
        e.message,
        "guidance value 0 at cell 1 (steps are 1..=65535)"
    );
    assert_eq!(bad.steps().unwrap_err(), e);
    let bytes = encode(&bad).unwrap();
    assert_eq!(
        GuidanceReplyRef::decode(&bytes)
            .unwrap()
            .steps()
            .unwrap_err(),
        e
    );
}

#[test]
fn plan_messages() {
    let mut req = PlanRequest::new(
        "mall",
        PoseSpec::new(1.0, 2.0, None),
        PoseSpec::new(-3.5, 4.25, Some(1.5)),
        Planner::Cnn,
    );
    req.tolerance_m = Some(0.5);
    check("plan_request", &req);
    // With its budget; `plan_request` (written before `timeout_ms` existed) is the same
    // request without one, byte for byte.
    let mut timed = req.clone();
    timed.timeout_ms = Some(2500);
    check("plan_request_timeout", &timed);
    // A costmap request with its parameters; the requests above (written before cost models
    // existed) are the same without them, and decode with the map's own model.
    let mut costed = req.clone();
    costed.planner = Planner::Astar;
    costed.cost_model = Some(CostModel::Costmap);
    costed.costmap = Some(CostmapParams {
        inscribed_radius_m: 0.25,
        inflation_radius_m: 0.7,
        cost_scaling_factor: 10.0,
        neutral_cost: 50,
        cost_factor: 3.0,
    });
    check("plan_request_costmap", &costed);
    let old: PlanRequest = decode(&std::fs::read(fixture_path("plan_request")).unwrap()).unwrap();
    assert_eq!((old.cost_model, old.costmap), (None, None));
    assert_eq!(
        old.resolve_cost(MapLayer::Occupancy.own_cost_model()),
        (CostModel::Binary, None)
    );
    assert_eq!(
        old.resolve_cost(MapLayer::Costmap.own_cost_model()),
        (CostModel::Costmap, Some(CostmapParams::default()))
    );
    // Parameters absent on the wire take their defaults.
    let mut partial = costed.clone();
    partial.costmap = Some(CostmapParams {
        inscribed_radius_m: 0.25,
        ..CostmapParams::default()
    });
    assert_eq!(
        decode::<PlanRequest>(&encode(&partial).unwrap()).unwrap(),
        partial
    );
    check("plan", &plan());
    // A costmap plan: `cost` in neutral-cost cell units, `length_m` the geometric length.
    let mut cplan = plan();
    cplan.planner = Planner::Astar;
    cplan.alpha = None;
    cplan.cost = 1.06;
    cplan.search_cost = 1.06;
    cplan.cost_model = CostModel::Costmap;
    check("plan_costmap", &cplan);
    let old: Plan = decode(&std::fs::read(fixture_path("plan")).unwrap()).unwrap();
    assert_eq!(old.cost_model, CostModel::Binary);
    // A learned planner's query answered by plain A* (`--fallback-astar`).
    let mut fell = plan();
    fell.planner = Planner::Astar;
    fell.alpha = None;
    fell.fallback = Some(
        "vit guidance failed: SERVICE_UNAVAILABLE (252): no guidance-inference (vit) answered"
            .into(),
    );
    check("plan_fallback", &fell);
    // A plan as encoded before `search_cost` and `timings.shorten_ms` existed (the golden file
    // of that version) still decodes, with both at 0.
    let old = std::fs::read(fixture_path("plan_without_search_cost")).unwrap();
    let back: Plan = decode(&old).unwrap();
    let mut want = plan();
    want.search_cost = 0.0;
    want.timings.shorten_ms = 0.0;
    want.alpha = None;
    assert_eq!(back, want);
    // ... and one encoded before `alpha` existed, with alpha absent.
    let old = std::fs::read(fixture_path("plan_without_alpha")).unwrap();
    let back: Plan = decode(&old).unwrap();
    let mut want = plan();
    want.alpha = None;
    assert_eq!(back, want);
    check(
        "error_reply",
        &ErrorReply::new(ErrorCode::NoValidPath, "no path from (1, 2) to (3, 4)"),
    );
}

#[test]
fn robot_messages() {
    check(
        "robot_pose",
        &RobotPose::new(
            "go1",
            "map",
            1_700_000_000_000_000_000,
            PoseMsg::new(1.0, -2.0, 0.5),
        ),
    );
    let mut goal = RobotGoal::new(
        "go1",
        7,
        "office02",
        PoseSpec::new(3.0, 4.0, Some(0.0)),
        Planner::Vit,
    );
    goal.stamp_ns = 1_700_000_000_000_000_001;
    goal.start = Some(PoseSpec::new(1.0, -2.0, None));
    check("robot_goal", &goal);
    let mut timed = goal.clone();
    timed.timeout_ms = Some(9000);
    check("robot_goal_timeout", &timed);
    // A goal that asks for the costmap model with a robot's radii; the goals above (written
    // before cost models existed) are the same without them.
    let mut costed = goal.clone();
    costed.planner = Planner::Astar;
    costed.cost_model = Some(CostModel::Costmap);
    costed.costmap = Some(CostmapParams {
        inscribed_radius_m: 0.14,
        inflation_radius_m: 0.46,
        ..CostmapParams::default()
    });
    check("robot_goal_costmap", &costed);
    check("robot_plan_ok", &RobotPlan::ok("go1", 7, plan()));
    check(
        "robot_plan_err",
        &RobotPlan::err(
            "go1",
            8,
            ErrorReply::new(
                ErrorCode::GoalOccupied,
                "goal cell (3, 4) is inside an obstacle",
            ),
        ),
    );
    let mut status =
        PlanStatus::new("go1", 7, PlanState::Executing, "following").with_progress(3, 10);
    status.stamp_ns = 1_700_000_000_000_000_002;
    check("plan_status", &status);
    let mut cancel = RobotCancel::new("go1", Some(7), "operator stop");
    cancel.stamp_ns = 1_700_000_000_000_000_003;
    check("robot_cancel", &cancel);
    let mut cancel_any = RobotCancel::new("go1", None, "");
    cancel_any.stamp_ns = 1_700_000_000_000_000_004;
    check("robot_cancel_any", &cancel_any);
}

/// The exact bytes of a small message, written out by hand from the MessagePack spec, so the
/// fixtures are not only self-consistent but in the format other languages expect.
#[test]
fn map_changed_bytes_are_named_field_msgpack() {
    let bytes = encode(&MapChanged::new("m", 2)).unwrap();
    let expected: Vec<u8> = [
        &[0x83][..], // fixmap, 3 entries
        &[0xa7],
        b"version",
        &[0x02], // "version": 2
        &[0xa2],
        b"id",
        &[0xa1],
        b"m", // "id": "m"
        &[0xa8],
        b"revision",
        &[0x02], // "revision": 2
    ]
    .concat();
    assert_eq!(bytes, expected);
}

#[test]
fn byte_buffers_are_msgpack_bin() {
    let m = MapMsg {
        version: PROTOCOL_VERSION,
        id: "x".into(),
        revision: 0,
        frame_id: "map".into(),
        info: info(),
        data: vec![7; 6],
        layer: MapLayer::Occupancy,
    };
    let bytes = encode(&m).unwrap();
    // bin8 marker, length 6, then the raw bytes: not an array of integers.
    let needle = [0xc4, 6, 7, 7, 7, 7, 7, 7];
    assert!(
        bytes.windows(needle.len()).any(|w| w == needle),
        "data is not bin8"
    );
}
