//! The codec is strict: wrong versions, trailing bytes and malformed payloads are errors with
//! clear messages, never panics.

use vitastar_proto::*;

#[test]
fn round_trip() {
    let m = MapChanged::new("mall", 9);
    let back: MapChanged = decode(&encode(&m).unwrap()).unwrap();
    assert_eq!(back, m);
}

#[test]
fn trailing_bytes_are_refused() {
    let mut bytes = encode(&MapChanged::new("mall", 9)).unwrap();
    bytes.extend_from_slice(&[0xc0, 0xc0]);
    let err = decode::<MapChanged>(&bytes).unwrap_err();
    assert!(
        matches!(err, CodecError::TrailingBytes { count: 2, .. }),
        "{err:?}"
    );
    assert_eq!(err.to_string(), "2 trailing bytes after a MapChanged");
}

#[test]
fn other_versions_are_refused_before_the_shape_is_checked() {
    let mut m = MapChanged::new("mall", 9);
    m.version = 1; // the version before guidance travelled as 16-bit steps
    let err = decode::<MapChanged>(&encode(&m).unwrap()).unwrap_err();
    assert!(
        matches!(
            err,
            CodecError::UnsupportedVersion {
                got: 1,
                expected: 2
            }
        ),
        "{err:?}"
    );
    // Even a message of a quite different shape gets the version error first.
    let mut goal = RobotGoal::new("r", 1, "m", PoseSpec::new(0.0, 0.0, None), Planner::Astar);
    goal.version = 99;
    let err = decode::<Plan>(&encode(&goal).unwrap()).unwrap_err();
    assert!(
        matches!(err, CodecError::UnsupportedVersion { got: 99, .. }),
        "{err:?}"
    );
    let reply = ErrorReply::from(err);
    assert_eq!(reply.code, ErrorCode::UnsupportedVersion);
    assert_eq!(
        reply.message,
        "unsupported protocol version 99 (this peer speaks version 2)"
    );
}

#[test]
fn missing_version_empty_and_garbage_are_refused() {
    assert!(matches!(
        decode::<MapChanged>(&[]).unwrap_err(),
        CodecError::Empty { .. }
    ));
    // {"id": "m", "revision": 1}: no version.
    let no_version: Vec<u8> = [
        &[0x82, 0xa2][..],
        b"id",
        &[0xa1],
        b"m",
        &[0xa8],
        b"revision",
        &[0x01],
    ]
    .concat();
    let err = decode::<MapChanged>(&no_version).unwrap_err();
    assert!(matches!(err, CodecError::NoVersion { .. }), "{err:?}");
    assert!(
        err.to_string().contains("`version` field is missing"),
        "{err}"
    );
    // Positional (array) encoding is not our format.
    let err = decode::<MapChanged>(&[0x93, 0x01, 0xa1, b'm', 0x01]).unwrap_err();
    assert!(matches!(err, CodecError::NoVersion { .. }), "{err:?}");
    // Random bytes, JSON text, a truncated message.
    for junk in [
        &b"\xff\xfe\xfd"[..],
        b"{\"version\":1}",
        &encode(&MapChanged::new("m", 1)).unwrap()[..5],
    ] {
        let err = decode::<MapChanged>(junk).unwrap_err();
        assert!(ErrorReply::from(err).code == ErrorCode::MalformedPayload);
    }
}

#[test]
fn wrong_message_type_is_malformed() {
    let bytes = encode(&MapChanged::new("m", 1)).unwrap();
    let err = decode::<Plan>(&bytes).unwrap_err();
    assert!(
        matches!(
            err,
            CodecError::Malformed {
                message: "Plan",
                ..
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().starts_with("malformed Plan: "), "{err}");
}

#[test]
fn unknown_fields_of_the_same_version_are_ignored() {
    // {"version":2,"id":"m","revision":1,"extra":true}: a newer writer added a field.
    let bytes: Vec<u8> = [
        &[0x84, 0xa7][..],
        b"version",
        &[0x02, 0xa2],
        b"id",
        &[0xa1],
        b"m",
        &[0xa8],
        b"revision",
        &[0x01, 0xa5],
        b"extra",
        &[0xc3],
    ]
    .concat();
    assert_eq!(
        decode::<MapChanged>(&bytes).unwrap(),
        MapChanged::new("m", 1)
    );
}

#[test]
fn error_codes_are_nav2_numbers_on_the_wire() {
    assert_eq!(ErrorCode::NoValidPath.as_u16(), 208);
    assert_eq!(ErrorCode::StartOutsideMap.as_u16(), 203);
    for c in ErrorCode::ALL {
        assert_eq!(ErrorCode::try_from(c.as_u16()).unwrap(), c);
    }
    // An unknown code in an error reply is a decode error, not a silent default.
    let mut bytes = encode(&ErrorReply::new(ErrorCode::Timeout, "x")).unwrap();
    let pos = bytes.iter().position(|&b| b == 207).unwrap();
    bytes[pos] = 99;
    assert!(decode::<ErrorReply>(&bytes).is_err());
}

#[test]
fn plan_request_parameters() {
    let r = PlanRequest::from_params(
        "map=mall;start=1.5,-2;goal=3,4,1.57;planner=astar;tolerance=0.25",
    )
    .unwrap();
    assert_eq!(r.map_id, "mall");
    assert_eq!(r.start, PoseSpec::new(1.5, -2.0, None));
    assert_eq!(r.goal, PoseSpec::new(3.0, 4.0, Some(1.57)));
    assert_eq!(r.planner, Planner::Astar);
    assert_eq!(r.tolerance_m, Some(0.25));
    assert_eq!(PlanRequest::from_params(&r.to_params()).unwrap(), r);
    // Zenoh's own parameters are ignored; the planner defaults to vit.
    let r = PlanRequest::from_params("map=maze;start=0,0;goal=1,1;_time=[now(-1s)..]").unwrap();
    assert_eq!(r.planner, Planner::Vit);

    let err = |p: &str| PlanRequest::from_params(p).unwrap_err();
    assert_eq!(err("start=0,0;goal=1,1"), ParamError::Missing("map"));
    assert_eq!(err("map=m;goal=1,1"), ParamError::Missing("start"));
    assert_eq!(err("map=m;start=0,0"), ParamError::Missing("goal"));
    assert_eq!(
        err("map=m;start=0;goal=1,1"),
        ParamError::BadPose {
            name: "start",
            value: "0".into()
        }
    );
    assert_eq!(
        err("map=m;start=0,0;goal=1,x"),
        ParamError::BadPose {
            name: "goal",
            value: "1,x".into()
        }
    );
    assert_eq!(
        err("map=m;start=0,NaN;goal=1,1"),
        ParamError::BadPose {
            name: "start",
            value: "0,NaN".into()
        }
    );
    assert_eq!(
        err("map=m;start=0,0;goal=1,1;planner=rrt"),
        ParamError::BadPlanner("rrt".into())
    );
    assert_eq!(
        err("map=m;start=0,0;goal=1,1;planner=rrt").code(),
        ErrorCode::InvalidPlanner
    );
    assert_eq!(
        err("map=m;start=0,0;goal=1,1;tolerance=-1"),
        ParamError::BadTolerance("-1".into())
    );
    assert_eq!(
        err("map=m;start=0,0;goal=1,1;colour=red"),
        ParamError::Unknown("colour".into())
    );
    assert_eq!(
        err("map=m;map=n;start=0,0;goal=1,1"),
        ParamError::Duplicate("map".into())
    );
    assert!(matches!(
        err("map=a*b;start=0,0;goal=1,1"),
        ParamError::BadMapId(_)
    ));
}

#[test]
fn every_planner_travels_by_its_name() {
    for p in Planner::ALL {
        let r = PlanRequest::from_params(&format!("map=m;start=0,0;goal=1,1;planner={p}")).unwrap();
        assert_eq!(r.planner, p);
        let back: PlanRequest = decode(&encode(&r).unwrap()).unwrap();
        assert_eq!(back.planner, p);
        assert_eq!(p.as_str().parse::<Planner>(), Ok(p));
    }
    assert_eq!(Planner::Dijkstra.to_string(), "dijkstra");
    assert!(!Planner::Dijkstra.is_guided() && Planner::Cnn.is_guided());
}

#[test]
fn map_conversion_checks_the_payload() {
    use vitastar_core::{MapInfo, OccupancyMap, Pose2};
    let info = MapInfo::new(3, 2, 0.05, Pose2::new(-1.0, -1.0, 0.0)).unwrap();
    let occ = OccupancyMap::new(info, vec![0, 100, -1, 0, 0, 50]).unwrap();
    let msg = MapMsg::from_occupancy("x", 1, "map", &occ);
    assert_eq!(msg.data, vec![0, 100, 255, 0, 0, 50]);
    assert_eq!(msg.to_occupancy().unwrap(), occ);
    let mut short = msg.clone();
    short.data.pop();
    assert!(short.to_occupancy().is_err());
    let mut bad_value = msg.clone();
    bad_value.data[0] = 101;
    assert!(bad_value.to_occupancy().is_err());
    let mut huge = msg;
    huge.info.width = 1_000_000;
    huge.info.height = 1_000_000;
    assert!(huge.to_occupancy().is_err());
}
