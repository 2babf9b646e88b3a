//! Maps over Zenoh: the list, an upload of a new map, an update that changes plans (the
//! change announcement makes astar-search drop its cached copy).

use std::time::Duration;

use vitastar_core::{Cell, MapInfo, OccupancyMap, Pose2};
use vitastar_e2e::*;
use vitastar_proto::{ErrorCode, MapAck, MapList, MapMsg, Planner, PoseSpec, encode, keys};

/// A 20 x 9 room, free inside a wall border; with `wall`, a wall across the middle column with
/// a gap only in the top row of the interior.
fn room(wall: bool) -> OccupancyMap {
    let info = MapInfo::new(20, 9, 0.1, Pose2::new(0.0, 0.0, 0.0)).unwrap();
    let mut data = vec![0i8; 180];
    for r in 0..9u32 {
        for c in 0..20u32 {
            let border = r == 0 || r == 8 || c == 0 || c == 19;
            let middle = wall && c == 10 && r > 1;
            if border || middle {
                data[info.index(Cell::new(c, r))] = 100;
            }
        }
    }
    OccupancyMap::new(info, data).unwrap()
}

/// Puts `payload` as an update of map `room`; the reply.
async fn update_room(s: &zenoh::Session, payload: Vec<u8>) -> Got<MapAck> {
    let key = keys::map_update("room").unwrap();
    get_one(s, &key, Some(payload), Duration::from_secs(10))
        .await
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uploaded_maps_are_listed_planned_on_and_updates_change_plans() {
    let (_stack, s) = Stack::with_client(StackOptions::default()).await;
    let t = Duration::from_secs(10);

    let list: MapList = get_one(&s, keys::MAPS, None, t).await.unwrap().unwrap();
    assert_eq!(
        list.maps.iter().map(|m| m.id.as_str()).collect::<Vec<_>>(),
        ["office01"]
    );
    assert_eq!(
        (
            list.maps[0].info.width,
            list.maps[0].info.height,
            list.maps[0].revision
        ),
        (280, 280, 1)
    );

    let upload = |m: &OccupancyMap| encode(&MapMsg::from_occupancy("room", 0, "map", m)).unwrap();
    let ack = update_room(&s, upload(&room(false))).await.unwrap();
    assert_eq!((ack.id.as_str(), ack.revision), ("room", 1));
    let list: MapList = get_one(&s, keys::MAPS, None, t).await.unwrap().unwrap();
    assert_eq!(list.maps.len(), 2);

    // From (0.55, 0.45) to (1.55, 0.45): cells (5, 4) and (15, 4), straight across.
    let (a, b) = (
        PoseSpec::new(0.55, 0.45, None),
        PoseSpec::new(1.55, 0.45, Some(0.0)),
    );
    let p1 = query_plan(&s, "room", a, b, Planner::Astar, t)
        .await
        .unwrap()
        .unwrap();
    assert_eq!((p1.map_revision, p1.cost), (1, 10.0));

    // Put a wall in: revision 2, announced; the next plan goes around through the gap.
    let ack = update_room(&s, upload(&room(true))).await.unwrap();
    assert_eq!(ack.revision, 2);
    let p2 = wait_until_async(Duration::from_secs(10), || async {
        match query_plan(&s, "room", a, b, Planner::Astar, t).await.ok()? {
            Got::Ok(p) if p.map_revision == 2 => Some(p),
            _ => None,
        }
    })
    .await
    .expect("astar-search never planned on revision 2");
    assert!(
        p2.cost > p1.cost + 2.0,
        "the wall did not change the plan: {} vs {}",
        p2.cost,
        p1.cost
    );
    assert!(
        p2.poses.iter().any(|p| p.y > 0.7),
        "the path should pass through the gap at the top"
    );

    // A map whose data does not match its size is refused with a reason.
    let mut bad = MapMsg::from_occupancy("room", 0, "map", &room(false));
    bad.data.truncate(10);
    let e = update_room(&s, encode(&bad).unwrap()).await.unwrap_err();
    assert_eq!(e.code, ErrorCode::BadRequest, "{e}");
    assert!(e.message.contains("180"), "{e}");
    // A payload id that differs from the key is refused.
    let other = encode(&MapMsg::from_occupancy("other", 0, "map", &room(false))).unwrap();
    let e = update_room(&s, other).await.unwrap_err();
    assert_eq!(e.code, ErrorCode::BadRequest, "{e}");
}
