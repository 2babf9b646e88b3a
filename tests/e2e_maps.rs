//! Maps over Zenoh: the list, an upload of a new map, an update that changes plans (the
//! change announcement makes astar-search drop its cached copy); persistence in a state
//! directory (a restart serves the same maps under the same revisions and hashes, a `kill -9`
//! during an upload leaves no half-written map); deletion; the map quota.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use vitastar_core::{Cell, MapInfo, OccupancyMap, Pose2};
use vitastar_e2e::*;
use vitastar_proto::{
    ErrorCode, MapAck, MapChanged, MapList, MapMsg, Plan, PlanTimings, Planner, PoseSpec, encode,
    keys,
};

const T: Duration = Duration::from_secs(10);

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

fn upload(id: &str, m: &OccupancyMap) -> Vec<u8> {
    encode(&MapMsg::from_occupancy(id, 0, "map", m)).unwrap()
}

/// Uploads `payload` as map `id` (a get on its update key); the reply.
async fn update(s: &zenoh::Session, id: &str, payload: Vec<u8>) -> Got<MapAck> {
    let key = keys::map_update(id).unwrap();
    get_one(s, &key, Some(payload), T).await.unwrap()
}

/// [`update`] of map `room`.
async fn update_room(s: &zenoh::Session, payload: Vec<u8>) -> Got<MapAck> {
    update(s, "room", payload).await
}

/// The map list, waiting up to a minute for map-ingest to answer (after a restart it answers
/// once it has reloaded and checked its state directory).
async fn list(s: &zenoh::Session) -> MapList {
    wait_until_async(Duration::from_secs(60), || async {
        match get_one(s, keys::MAPS, None, T).await.ok()? {
            Got::Ok(l) => Some(l),
            _ => None,
        }
    })
    .await
    .expect("map-ingest did not answer the map list within 60 s")
}

async fn fetch(s: &zenoh::Session, id: &str) -> Got<MapMsg> {
    get_one(s, &keys::map(id).unwrap(), None, T).await.unwrap()
}

/// From (0.55, 0.45) to (1.55, 0.45) in the room: cells (5, 4) and (15, 4).
fn room_query() -> (PoseSpec, PoseSpec) {
    (
        PoseSpec::new(0.55, 0.45, None),
        PoseSpec::new(1.55, 0.45, Some(0.0)),
    )
}

/// An A* plan on `map` (the room query), once astar-search plans on revision `revision`.
async fn plan_on(s: &zenoh::Session, map: &str, revision: u64) -> Plan {
    let (a, b) = room_query();
    wait_until_async(Duration::from_secs(20), || async {
        match query_plan(s, map, a, b, Planner::Astar, T).await.ok()? {
            Got::Ok(p) if p.map_revision == revision => Some(p),
            _ => None,
        }
    })
    .await
    .unwrap_or_else(|| panic!("astar-search never planned on {map} revision {revision}"))
}

/// A plan without its timings (what must be equal between two runs).
fn untimed(mut p: Plan) -> Plan {
    p.timings = PlanTimings::default();
    p
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uploaded_maps_are_listed_planned_on_and_updates_change_plans() {
    let (_stack, s) = Stack::with_client(StackOptions::default()).await;
    let changes = Inbox::<MapChanged>::subscribe(&s, keys::MAP_CHANGED_ANY).await;

    let l = list(&s).await;
    assert_eq!(
        l.maps.iter().map(|m| m.id.as_str()).collect::<Vec<_>>(),
        ["office01"]
    );
    let office = &l.maps[0];
    assert_eq!((office.info.width, office.info.height), (280, 280));
    // Revisions are epoch-based (see vitastar_proto::map): far above any small count.
    assert!(office.revision > 1_700_000_000_000_000, "{office:?}");
    assert_eq!(office.hash.len(), 64, "{office:?}");

    let ack = update_room(&s, upload("room", &room(false))).await.unwrap();
    assert_eq!(ack.id, "room");
    assert!(ack.revision > office.revision && !ack.deleted);
    assert_eq!(ack.hash.len(), 64);
    let l = list(&s).await;
    assert_eq!(l.maps.len(), 2);
    assert_eq!(
        (l.maps[1].revision, &l.maps[1].hash),
        (ack.revision, &ack.hash)
    );
    assert_eq!(l.maps[1].source, "put");

    let p1 = plan_on(&s, "room", ack.revision).await;
    assert_eq!(p1.cost, 10.0);

    // Put a wall in: a new revision, announced; the next plan goes around through the gap.
    let ack2 = update_room(&s, upload("room", &room(true))).await.unwrap();
    assert!(ack2.revision > ack.revision);
    assert_ne!(ack2.hash, ack.hash);
    let p2 = plan_on(&s, "room", ack2.revision).await;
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
    // The same content again: a new revision, the same hash.
    let ack3 = update_room(&s, upload("room", &room(false))).await.unwrap();
    assert!(ack3.revision > ack2.revision);
    assert_eq!(ack3.hash, ack.hash);
    let announced = wait_until_async(T, || async {
        let got: Vec<_> = changes
            .all()
            .into_iter()
            .filter(|c| c.id == "room")
            .map(|c| (c.revision, c.hash, c.deleted))
            .collect();
        (got.len() >= 3).then_some(got)
    })
    .await
    .expect("three announcements of room");
    assert_eq!(
        announced,
        [
            (ack.revision, ack.hash.clone(), false),
            (ack2.revision, ack2.hash.clone(), false),
            (ack3.revision, ack3.hash.clone(), false)
        ]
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

/// map-ingest run by the test itself (the stack's has no flags for a state dir or a quota).
fn map_ingest(stack: &Stack, extra: &[String]) -> Proc {
    let mut args = client_args(&stack.router.endpoint());
    args.extend(extra.iter().cloned());
    Proc::bin("map-ingest", "map-ingest", &args, stack.dir.path()).unwrap()
}

/// A stack with astar-search only, and a client.
async fn astar_only() -> (Stack, zenoh::Session) {
    Stack::with_client(StackOptions {
        maps: vec![],
        ..Default::default()
    })
    .await
}

async fn up(s: &zenoh::Session, p: &Proc) {
    wait_alive(s, keys::service::MAP_INGEST, Duration::from_secs(30))
        .await
        .unwrap_or_else(|e| panic!("{e}\n{}", p.log()));
}

fn office01_spec() -> String {
    format!(
        "office01={}",
        maps_dir().join("office01/map.yaml").display()
    )
}

fn state_args(state: &Path) -> Vec<String> {
    vec![
        "--state-dir".into(),
        state.display().to_string(),
        "--map".into(),
        office01_spec(),
    ]
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The list as (revision, hash, source) by id.
fn by_id(l: &MapList) -> BTreeMap<String, (u64, String, String)> {
    l.maps
        .iter()
        .map(|m| (m.id.clone(), (m.revision, m.hash.clone(), m.source.clone())))
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_restart_with_the_state_dir_serves_the_same_maps_and_plans() {
    let (mut stack, s) = astar_only().await;
    let state = stack.dir.path().join("state");
    let mut mi = map_ingest(&stack, &state_args(&state));
    up(&s, &mi).await;
    assert!(
        mi.log()
            .contains("state dir: every stored map is written here")
    );

    let ack = update_room(&s, upload("room", &room(true))).await.unwrap();
    let before = list(&s).await;
    let map_before = fetch(&s, "room").await.unwrap();
    assert_eq!(map_before.revision, ack.revision);
    let p1 = plan_on(&s, "room", ack.revision).await;

    // Both map-ingest and astar-search start afresh: the plan comes from the reloaded map.
    mi.kill9();
    Stack::restart(&mut stack.astar).unwrap();
    mi.restart().unwrap();
    up(&s, &mi).await;
    stack.wait_all(Duration::from_secs(30)).await.unwrap();
    let after = list(&s).await;
    assert_eq!(after, before, "{}", mi.log());
    assert_eq!(fetch(&s, "room").await.unwrap(), map_before);
    let p2 = plan_on(&s, "room", ack.revision).await;
    assert_eq!(untimed(p2), untimed(p1));
    // The office file map kept its revision too.
    let office = by_id(&after)["office01"].clone();
    assert_eq!(office, by_id(&before)["office01"]);
    assert!(office.2.ends_with("office01/map.yaml"), "{office:?}");

    // A new upload gets a revision above all of them.
    let next = update_room(&s, upload("room", &room(false))).await.unwrap();
    assert!(next.revision > ack.revision && next.revision > office.0);
}

/// A map of `w` x `h` cells of pseudo-random occupancy (so nothing compresses it away).
fn big_map(id: &str, w: u32, h: u32, seed: u32) -> MapMsg {
    let mut m = MapMsg::from_occupancy(id, 0, "map", &room(false));
    m.info.width = w;
    m.info.height = h;
    let mut x = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
    m.data = (0..w as usize * h as usize)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x % 101) as u8
        })
        .collect();
    m
}

fn tmp_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".tmp"))
                .collect()
        })
        .unwrap_or_default()
}

/// Polls `dir` every millisecond for a temporary file of map `id` (its write in progress) for
/// up to `timeout`; its name.
async fn write_in_progress(dir: &Path, id: &str, timeout: Duration) -> Option<String> {
    let deadline = Instant::now() + timeout;
    let prefix = format!("{id}.map.");
    while Instant::now() < deadline {
        if let Some(f) = tmp_files(dir).into_iter().find(|f| f.starts_with(&prefix)) {
            return Some(f);
        }
        tokio::time::sleep(Duration::from_millis(1)).await;
    }
    None
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn kill_9_during_an_upload_leaves_no_half_written_map_and_revisions_never_repeat() {
    let (mut stack, s) = astar_only().await;
    let state: PathBuf = stack.dir.path().join("state");
    let mut mi = map_ingest(&stack, &state_args(&state));
    up(&s, &mi).await;
    let ack = update_room(&s, upload("room", &room(true))).await.unwrap();
    let first = fetch(&s, "room").await.unwrap();
    let before = by_id(&list(&s).await);
    let p1 = plan_on(&s, "room", ack.revision).await;
    // Every (revision, hash) seen, to check that no revision ever names two contents.
    let mut seen: BTreeMap<u64, String> = before.values().map(|v| (v.0, v.1.clone())).collect();

    // A second, large upload; map-ingest is killed while it writes it to disk (its temporary
    // file exists, and is still there after the kill). Up to three tries, in case a write
    // finishes between the poll and the kill.
    let mut caught = None;
    let mut sent = BTreeMap::new();
    for attempt in 0..3u32 {
        let id = format!("big{attempt}");
        let big = big_map(&id, 5000, 5000, attempt);
        let payload = encode(&big).unwrap();
        sent.insert(id.clone(), big);
        let (s2, key) = (s.clone(), keys::map_update(&id).unwrap());
        let task = tokio::spawn(async move {
            get_one::<MapAck>(&s2, &key, Some(payload), Duration::from_secs(120)).await
        });
        let seen_tmp = write_in_progress(&state, &id, Duration::from_secs(90)).await;
        mi.kill9();
        task.abort();
        let left = tmp_files(&state);
        if seen_tmp.is_some() && !left.is_empty() {
            caught = Some(left);
            break;
        }
        mi.restart().unwrap();
        up(&s, &mi).await;
    }
    let caught = caught.expect("map-ingest was never killed in the middle of a write");
    eprintln!("killed while writing {caught:?}");

    // Plant what a broken disk could leave: a map file cut short.
    let room_file = std::fs::read(state.join("room.map")).unwrap();
    std::fs::write(state.join("cut.map"), &room_file[..room_file.len() - 100]).unwrap();

    Stack::restart(&mut stack.astar).unwrap();
    mi.restart().unwrap();
    up(&s, &mi).await;
    stack.wait_all(Duration::from_secs(30)).await.unwrap();
    assert!(
        wait_until(T, || mi.log().contains("removed an interrupted write")),
        "{}",
        mi.log()
    );
    assert!(tmp_files(&state).is_empty(), "{:?}", files_in(&state));
    assert!(
        mi.log()
            .contains("stored map skipped, not served: checksum mismatch"),
        "{}",
        mi.log()
    );

    // The first map is served unchanged and plans exactly as before.
    let after = by_id(&list(&s).await);
    assert_eq!(after["room"], before["room"]);
    assert_eq!(after["office01"], before["office01"]);
    assert_eq!(fetch(&s, "room").await.unwrap(), first);
    assert_eq!(
        untimed(plan_on(&s, "room", ack.revision).await),
        untimed(p1)
    );
    // Nothing half-written loads: the cut file is not served, and a big map is either absent
    // or whole (stored before the kill, acknowledged or not).
    let e = fetch(&s, "cut").await.unwrap_err();
    assert_eq!(e.code, ErrorCode::UnknownMap, "{e}");
    for (id, big) in &sent {
        match fetch(&s, id).await {
            Got::Err(e) => {
                assert_eq!(e.code, ErrorCode::UnknownMap, "{e}");
                assert!(!after.contains_key(id));
            }
            Got::Ok(m) => {
                assert_eq!((&m.info, &m.data), (&big.info, &big.data), "{id} differs");
                assert!(after.contains_key(id));
            }
            Got::NoReply => panic!("no reply for {id}"),
        }
    }
    for (rev, hash, _) in after.values() {
        assert!(
            seen.insert(*rev, hash.clone()).is_none_or(|h| &h == hash),
            "revision {rev} names two contents"
        );
    }

    // The next revision is new, and above every revision served before.
    let next = update_room(&s, upload("room", &room(false))).await.unwrap();
    assert!(
        !seen.contains_key(&next.revision),
        "revision {} repeats",
        next.revision
    );
    assert!(seen.keys().all(|r| *r < next.revision));
    assert_ne!(next.hash, ack.hash);
}

fn vitastar(args: &[&str]) -> std::process::Output {
    Command::new(bin_path("vitastar"))
        .args(args)
        .output()
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn maps_are_deleted_by_id_and_the_quota_refuses_new_ids_with_a_code() {
    let (stack, s) = astar_only().await;
    let ep = stack.router.endpoint();
    let state = stack.dir.path().join("state");
    let mut extra = state_args(&state);
    extra.extend(["--max-maps".into(), "2".into()]);
    let mi = map_ingest(&stack, &extra);
    up(&s, &mi).await;
    let changes = Inbox::<MapChanged>::subscribe(&s, keys::MAP_CHANGED_ANY).await;

    // office01 and room fill the quota; a third id is refused, an update of room is not.
    let ack = update_room(&s, upload("room", &room(false))).await.unwrap();
    let e = update(&s, "lab", upload("lab", &room(true)))
        .await
        .unwrap_err();
    assert_eq!(e.code, ErrorCode::BadRequest, "{e}");
    assert_eq!(
        e.message,
        "map `lab` refused: map-ingest serves 2 maps, its quota (--max-maps 2); delete one first"
    );
    // The CLI says so and exits 1.
    let yaml = maps_dir().join("room02/map.yaml");
    let out = vitastar(&[
        "maps",
        "add",
        "--id",
        "lab",
        yaml.to_str().unwrap(),
        "-e",
        &ep,
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("BAD_REQUEST (250): map `lab` refused"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ack2 = update_room(&s, upload("room", &room(true))).await.unwrap();
    assert!(ack2.revision > ack.revision);
    let p = plan_on(&s, "room", ack2.revision).await;
    assert!(p.cost > 10.0);

    // Delete room with the CLI: acknowledged, announced, its file gone, no longer served or
    // planned on (astar-search drops its cached copy).
    let out = vitastar(&["maps", "delete", "room", "-e", &ep, "--json"]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let del: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (del["id"].as_str(), del["deleted"].as_bool()),
        (Some("room"), Some(true))
    );
    let del_rev = del["revision"].as_u64().unwrap();
    assert!(del_rev > ack2.revision);
    let deleted = wait_until_async(T, || async {
        changes
            .all()
            .into_iter()
            .find(|c| c.id == "room" && c.deleted)
    })
    .await
    .expect("the deletion was not announced");
    assert_eq!((deleted.revision, deleted.hash.as_str()), (del_rev, ""));
    assert!(!state.join("room.map").exists(), "{:?}", files_in(&state));
    let e = fetch(&s, "room").await.unwrap_err();
    assert_eq!(e.code, ErrorCode::UnknownMap, "{e}");
    let (a, b) = room_query();
    let e = wait_until_async(T, || async {
        match query_plan(&s, "room", a, b, Planner::Astar, T).await.ok()? {
            Got::Err(e) => Some(e),
            _ => None,
        }
    })
    .await
    .expect("astar-search kept planning on the deleted map");
    assert_eq!(e.code, ErrorCode::UnknownMap, "{e}");
    // Deleting it again: UNKNOWN_MAP, exit code 1.
    let e = get_one::<MapAck>(&s, &keys::map_delete("room").unwrap(), None, T)
        .await
        .unwrap()
        .unwrap_err();
    assert_eq!(e.code, ErrorCode::UnknownMap, "{e}");
    assert_eq!(e.message, "no map `room` is served");
    let out = vitastar(&["maps", "delete", "room", "-e", &ep]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("UNKNOWN_MAP (251)"));

    // Room for lab now, with a revision above the deletion's.
    let out = vitastar(&[
        "maps",
        "add",
        "--id",
        "lab",
        yaml.to_str().unwrap(),
        "-e",
        &ep,
    ]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let l = list(&s).await;
    let lab = l.maps.iter().find(|m| m.id == "lab").expect("lab listed");
    assert!(lab.revision > del_rev);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        text.trim(),
        format!(
            "map lab stored as revision {} (360x360 cells), hash {}",
            lab.revision, lab.hash
        )
    );
}
