//! Unit tests of the store, the state directory and the revisions.

use std::path::{Path, PathBuf};

use super::*;
use vitastar_proto::{MapInfoMsg, PoseMsg};

/// A directory removed on drop.
struct Tmp(PathBuf);

impl Tmp {
    fn new(tag: &str) -> Tmp {
        static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let p =
            std::env::temp_dir().join(format!("map-ingest-test-{}-{tag}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Tmp(p)
    }
    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A 4 x 3 map with one occupied cell at `hole` (flat index).
fn map(id: &str, hole: usize) -> MapMsg {
    let mut data = vec![0u8; 12];
    data[hole] = 100;
    MapMsg {
        version: PROTOCOL_VERSION,
        id: id.into(),
        revision: 0,
        frame_id: "map".into(),
        info: MapInfoMsg {
            width: 4,
            height: 3,
            resolution: 0.05,
            origin: PoseMsg::new(-1.0, 2.0, 0.0),
        },
        data,
        layer: MapLayer::Occupancy,
    }
}

fn args_with(state: Option<&Path>, maps: &[String]) -> Args {
    Args {
        state_dir: state.map(Path::to_path_buf),
        maps: maps.to_vec(),
        ..Args::default()
    }
}

/// Loads the store of a state dir as a (re)start does.
fn start(state: &Path) -> Store {
    load_store(&args_with(Some(state), &[])).unwrap()
}

fn upload(store: &mut Store, m: MapMsg) -> MapAck {
    store.insert(m, "put".into(), false).unwrap()
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Writes a ROS map_server map (a 4 x 3 PGM, free but for one black pixel at `hole`) and its
/// YAML; returns the YAML's path.
fn map_file(dir: &Path, name: &str, hole: usize) -> PathBuf {
    let mut pgm = b"P5\n4 3\n255\n".to_vec();
    let mut px = vec![254u8; 12];
    px[hole] = 0;
    pgm.extend(px);
    std::fs::write(dir.join(format!("{name}.pgm")), pgm).unwrap();
    let yaml = dir.join(format!("{name}.yaml"));
    std::fs::write(
        &yaml,
        format!(
            "image: {name}.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
        ),
    )
    .unwrap();
    yaml
}

#[test]
fn the_hash_follows_the_documented_layout_and_changes_with_the_content() {
    // The hash crate itself: the FIPS 202 value of the empty message.
    let empty: String = Sha3_256::digest(b"")
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(
        empty,
        "a7ffc6f8bf1ed76651c14756a061d662f580ff4de43b49fa82d80a4b80f8434a"
    );
    // The layout of vitastar_proto::map's docs, byte by byte.
    let m = map("a", 5);
    let mut bytes = vec![];
    bytes.extend(3u64.to_le_bytes());
    bytes.extend(b"map");
    bytes.extend(4u32.to_le_bytes());
    bytes.extend(3u32.to_le_bytes());
    for v in [0.05f64, -1.0, 2.0, 0.0] {
        bytes.extend(v.to_le_bytes());
    }
    bytes.extend(&m.data);
    let want: String = Sha3_256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(content_hash(&m), want);
    assert_eq!(want.len(), 64);
    // Id and revision are not content; every part of the content is.
    let mut same = map("b", 5);
    same.revision = 9;
    assert_eq!(content_hash(&same), want);
    let mut changed = vec![map("a", 6), map("a", 5), map("a", 5), map("a", 5)];
    changed[1].frame_id = "odom".into();
    changed[2].info.origin.x = -1.05;
    changed[3].info.resolution = 0.1;
    for c in &changed {
        assert_ne!(content_hash(c), want, "{c:?}");
    }
}

#[test]
fn revisions_start_at_the_clock_and_above_every_earlier_one() {
    let mut r = Revisions::start(1_766_000_000_123, 0, None);
    assert_eq!(r.give().unwrap(), 1_766_000_000_123_001);
    assert_eq!(r.give().unwrap(), 1_766_000_000_123_002);
    // A clock set back does not go below the floor.
    let mut r = Revisions::start(5, 1_766_000_000_123_003, None);
    assert_eq!(r.give().unwrap(), 1_766_000_000_123_003);
}

#[test]
fn a_store_without_a_state_dir_writes_nothing_and_answers_in_memory() {
    let mut s = Store::default();
    assert!(s.state().is_none());
    let a = upload(&mut s, map("a", 1));
    let b = upload(&mut s, map("a", 2));
    assert!(b.revision > a.revision);
    assert_ne!(a.hash, b.hash);
    assert_eq!(s.summary("a").unwrap().revision, b.revision);
    assert_eq!(s.summary("a").unwrap().hash, b.hash);
    let served: MapMsg = decode(&s.bytes("a").unwrap().to_bytes()).unwrap();
    assert_eq!((served.revision, served.data[2]), (b.revision, 100));
}

#[test]
fn stored_maps_come_back_after_a_restart_with_their_revision_and_hash() {
    let dir = Tmp::new("reload");
    let mut s = start(dir.path());
    let a = upload(&mut s, map("a", 1));
    let b = upload(&mut s, map("b", 2));
    let a2 = upload(&mut s, map("a", 3));
    assert!(a.revision < b.revision && b.revision < a2.revision);
    assert_eq!(files_in(dir.path()), ["a.map", "b.map", "lock", "revision"]);
    let before = s.list();
    let bytes_a = s.bytes("a").unwrap().to_bytes().into_owned();
    drop(s);

    let mut s = start(dir.path());
    assert_eq!(s.list(), before);
    assert_eq!(s.bytes("a").unwrap().to_bytes().into_owned(), bytes_a);
    assert_eq!(s.summary("a").unwrap().revision, a2.revision);
    assert_eq!(s.summary("a").unwrap().hash, a2.hash);
    assert_eq!(s.summary("a").unwrap().source, "put");
    // Maps reloaded unchanged are not announced again.
    assert!(s.take_announcements().is_empty());
    // The next revision is above all of them, also when the clock was set back.
    let c = upload(&mut s, map("c", 0));
    assert!(c.revision > a2.revision);
    drop(s);
    let mut args = args_with(Some(dir.path()), &[]);
    args.max_maps = 8;
    let mut s = load_store_at(&args, 1).unwrap();
    let d = upload(&mut s, map("d", 0));
    assert!(d.revision > c.revision, "{} <= {}", d.revision, c.revision);
}

#[test]
fn a_deletion_removes_the_file_and_its_revision_is_never_given_again() {
    let dir = Tmp::new("delete");
    let mut s = start(dir.path());
    let a = upload(&mut s, map("a", 1));
    upload(&mut s, map("b", 1));
    let del = s.delete("a").unwrap();
    assert!(del.deleted && del.hash.is_empty() && del.revision > a.revision);
    assert!(s.summary("a").is_none() && s.bytes("a").is_none());
    assert_eq!(files_in(dir.path()), ["b.map", "lock", "revision"]);
    let e = s.delete("a").unwrap_err();
    assert_eq!(e.code, ErrorCode::UnknownMap, "{e}");
    assert_eq!(e.message, "no map `a` is served");
    drop(s);
    // After a restart (its clock set back, so only the reservation file knows the deletion's
    // revision) `a` stays deleted and no revision repeats.
    let mut s = load_store_at(&args_with(Some(dir.path()), &[]), 1).unwrap();
    assert!(s.summary("a").is_none());
    let again = upload(&mut s, map("a", 1));
    assert!(again.revision > del.revision);
    assert_eq!(again.hash, a.hash, "the same content, the same hash");
}

#[test]
fn damaged_and_half_written_files_are_skipped_and_temp_files_removed() {
    let dir = Tmp::new("corrupt");
    let mut s = start(dir.path());
    for id in [
        "good", "cut", "flip", "magic", "renamed", "badmap", "badhash",
    ] {
        upload(&mut s, map(id, 1));
    }
    drop(s);
    let p = |id: &str| dir.path().join(format!("{id}.map"));
    let good = std::fs::read(p("good")).unwrap();
    // Cut short (what a write without rename would leave), one bit flipped, not ours.
    std::fs::write(p("cut"), &good[..good.len() / 2]).unwrap();
    let mut flip = std::fs::read(p("flip")).unwrap();
    let n = flip.len();
    flip[n - 3] ^= 1;
    std::fs::write(p("flip"), flip).unwrap();
    std::fs::write(p("magic"), [b'x'; 100]).unwrap();
    std::fs::write(p("tiny"), b"not a map").unwrap();
    // A whole file under another map's name.
    std::fs::copy(p("good"), p("renamed")).unwrap();
    // Valid files (checksum right) whose map fails an upload's checks, or its hash.
    let mut bad = state::decode_file(&std::fs::read(p("badmap")).unwrap(), "badmap").unwrap();
    bad.data.truncate(5);
    std::fs::write(p("badmap"), state::encode_file(&bad).unwrap()).unwrap();
    let mut bad = state::decode_file(&std::fs::read(p("badhash")).unwrap(), "badhash").unwrap();
    bad.data[0] = 50;
    std::fs::write(p("badhash"), state::encode_file(&bad).unwrap()).unwrap();
    // Interrupted writes: a temporary file of a new map and one of an update.
    std::fs::write(dir.path().join("new.map.77.0.tmp"), &good[..100]).unwrap();
    std::fs::write(dir.path().join("good.map.77.1.tmp"), &good).unwrap();

    let s = start(dir.path());
    assert_eq!(
        s.list()
            .maps
            .iter()
            .map(|m| m.id.as_str())
            .collect::<Vec<_>>(),
        ["good"]
    );
    let files = files_in(dir.path());
    assert!(files.iter().all(|f| !f.ends_with(".tmp")), "{files:?}");
    assert!(
        files.contains(&"cut.map".to_string()),
        "left for inspection"
    );
    // The directory is this store's while it lives.
    let Err(e) = load_store(&args_with(Some(dir.path()), &[])) else {
        panic!("a second store opened the locked state dir");
    };
    assert!(
        format!("{e:#}").ends_with("another map-ingest uses this state dir"),
        "{e:#}"
    );
    drop(s);
    // Each reason, as the warning says it.
    let (st, _) = StateDir::open(dir.path()).unwrap();
    let skipped = st.load_maps().unwrap().skipped;
    let why = |id: &str| {
        skipped
            .iter()
            .find(|(f, _)| f.ends_with(format!("{id}.map")))
            .map(|(_, w)| w.clone())
            .unwrap_or_default()
    };
    assert_eq!(why("cut"), "checksum mismatch (cut short or damaged)");
    assert_eq!(why("flip"), "checksum mismatch (cut short or damaged)");
    assert_eq!(why("magic"), "not a map-ingest map file (bad magic)");
    assert_eq!(why("tiny"), "9 bytes, shorter than the header");
    assert_eq!(why("renamed"), "holds map `good`, its name says `renamed`");
    let mut s2 = Store::default();
    let m = state::decode_file(&std::fs::read(p("badmap")).unwrap(), "badmap").unwrap();
    assert!(
        s2.restore(m).unwrap_err().contains("5"),
        "data length refused"
    );
    let m = state::decode_file(&std::fs::read(p("badhash")).unwrap(), "badhash").unwrap();
    assert!(s2.restore(m).unwrap_err().starts_with("content hash "));
    assert!(s2.is_empty());
}

#[test]
fn an_atomic_write_replaces_the_whole_file_and_leaves_no_temp_file() {
    let dir = Tmp::new("atomic");
    let f = dir.path().join("x");
    state::write_atomic(&f, b"first").unwrap();
    state::write_atomic(&f, b"second, longer").unwrap();
    assert_eq!(std::fs::read(&f).unwrap(), b"second, longer");
    assert_eq!(files_in(dir.path()), ["x"]);
    // A write that cannot finish (the target is a directory) leaves the old state alone.
    std::fs::create_dir(dir.path().join("d")).unwrap();
    std::fs::write(dir.path().join("d/keep"), b"k").unwrap();
    assert!(state::write_atomic(&dir.path().join("d"), b"new").is_err());
    assert_eq!(files_in(dir.path()), ["d", "x"]);
}

#[test]
fn the_quota_refuses_new_ids_only() {
    let mut s = Store::new(Revisions::start(now_ms(), 0, None), None, 2);
    upload(&mut s, map("a", 1));
    upload(&mut s, map("b", 1));
    let e = s.insert(map("c", 1), "put".into(), false).unwrap_err();
    assert_eq!(e.code, ErrorCode::BadRequest);
    assert_eq!(
        e.message,
        "map `c` refused: map-ingest serves 2 maps, its quota (--max-maps 2); delete one first"
    );
    assert_eq!(s.check_quota("c").unwrap_err(), e);
    // Updates of served maps, and map files, are not refused.
    upload(&mut s, map("a", 2));
    s.insert(map("f", 1), "f.yaml".into(), true).unwrap();
    assert_eq!(s.len(), 3);
    s.delete("f").unwrap();
    s.delete("b").unwrap();
    upload(&mut s, map("c", 1));
}

#[test]
fn bad_uploads_are_refused_with_a_code_and_burn_nothing() {
    let mut s = Store::default();
    let mut m = map("a", 1);
    m.data.truncate(7);
    let e = s.insert(m, "put".into(), false).unwrap_err();
    assert_eq!(e.code, ErrorCode::BadRequest, "{e}");
    assert!(e.message.contains("12"), "{e}");
    let e = s.insert(map("a/b", 1), "put".into(), false).unwrap_err();
    assert_eq!(e.code, ErrorCode::BadRequest, "{e}");
    assert!(s.is_empty());
}

#[test]
fn file_maps_keep_their_revision_while_unchanged_and_uploads_override_them() {
    let dir = Tmp::new("files");
    let state = dir.path().join("state");
    let f = map_file(dir.path(), "f", 1);
    let g = map_file(dir.path(), "g", 2);
    let spec = |id: &str, p: &Path| format!("{id}={}", p.display());
    let files = [spec("f", &f), spec("g", &g)];
    let mut s = load_store(&args_with(Some(&state), &files)).unwrap();
    let first = s.list();
    let ann = s.take_announcements();
    assert_eq!(
        ann.iter()
            .map(|c| (c.id.as_str(), c.revision))
            .collect::<Vec<_>>(),
        first
            .maps
            .iter()
            .map(|m| (m.id.as_str(), m.revision))
            .collect::<Vec<_>>()
    );
    assert_eq!(ann[0].hash, first.maps[0].hash);
    // An upload over `g`.
    let up = upload(&mut s, map("g", 7));
    drop(s);

    // Restart: f unchanged keeps its revision; the upload is served instead of g's file.
    let mut s = load_store(&args_with(Some(&state), &files)).unwrap();
    assert_eq!(s.summary("f"), first.summary_of("f"));
    assert_eq!(s.summary("g").unwrap().revision, up.revision);
    assert_eq!(s.summary("g").unwrap().source, "put");
    assert!(s.take_announcements().is_empty());
    drop(s);

    // f's file changes: a new revision, announced. Without g on the command line, the upload
    // of g is still served.
    map_file(dir.path(), "f", 3);
    let mut s = load_store(&args_with(Some(&state), &files[..1])).unwrap();
    let f2 = s.summary("f").unwrap().clone();
    assert!(f2.revision > up.revision);
    assert_ne!(f2.hash, first.summary_of("f").unwrap().hash);
    assert_eq!(s.summary("g").unwrap().revision, up.revision);
    let ann = s.take_announcements();
    assert_eq!((ann.len(), ann[0].revision), (1, f2.revision));
    drop(s);

    // f no longer named: its stored copy is dropped, announced as a deletion.
    let mut s = load_store(&args_with(Some(&state), &[])).unwrap();
    assert!(s.summary("f").is_none());
    let ann = s.take_announcements();
    assert_eq!(ann.len(), 1);
    assert!(ann[0].deleted && ann[0].id == "f" && ann[0].revision > f2.revision);
    assert!(!state.join("f.map").exists());
}

#[test]
fn without_a_state_dir_file_maps_get_a_new_revision_at_every_start() {
    let dir = Tmp::new("nostate");
    let f = map_file(dir.path(), "f", 1);
    let files = [format!("f={}", f.display())];
    let a = load_store(&args_with(None, &files)).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(2));
    let b = load_store(&args_with(None, &files)).unwrap();
    let (ra, rb) = (
        a.summary("f").unwrap().revision,
        b.summary("f").unwrap().revision,
    );
    assert!(rb > ra, "{rb} <= {ra}");
    assert_eq!(a.summary("f").unwrap().hash, b.summary("f").unwrap().hash);
    assert!(ra > 1_700_000_000_000_000, "an epoch-based revision: {ra}");
}

trait SummaryOf {
    fn summary_of(&self, id: &str) -> Option<&MapSummary>;
}

impl SummaryOf for MapList {
    fn summary_of(&self, id: &str) -> Option<&MapSummary> {
        self.maps.iter().find(|m| m.id == id)
    }
}

/// A costmap upload keeps its cost layer byte for byte, under a hash of its own (the same
/// bytes as an occupancy map hash differently), and comes back as a costmap after a restart.
#[test]
fn costmaps_keep_their_cost_layer_across_restarts() {
    let dir = Tmp::new("costmap");
    let mut costmap = map("lab", 5);
    costmap.layer = MapLayer::Costmap;
    costmap.data = vec![0, 10, 128, 252, 253, 254, 255, 0, 0, 0, 99, 100];
    let occupancy_hash = content_hash(&MapMsg {
        layer: MapLayer::Occupancy,
        ..costmap.clone()
    });
    let ack = {
        let mut store = start(&dir.0);
        let ack = upload(&mut store, costmap.clone());
        assert_ne!(ack.hash, occupancy_hash, "the layer is part of the content");
        assert_eq!(store.summary("lab").unwrap().layer, MapLayer::Costmap);
        ack
    };
    let store = start(&dir.0);
    let s = store.summary("lab").unwrap();
    assert_eq!(
        (s.revision, s.hash.as_str(), s.layer),
        (ack.revision, ack.hash.as_str(), MapLayer::Costmap)
    );
    let served: MapMsg = decode(&store.bytes("lab").unwrap().to_bytes()).unwrap();
    assert_eq!(served.layer, MapLayer::Costmap);
    assert_eq!(served.data, costmap.data);
    assert_eq!(served.revision, ack.revision);
    drop(store);
    // An occupancy map with costs above 100 is refused, as before.
    let mut store = start(&dir.0);
    let mut bad = costmap.clone();
    bad.layer = MapLayer::Occupancy;
    let e = store.insert(bad, "put".into(), false).unwrap_err();
    assert_eq!(e.code, ErrorCode::BadRequest);
    assert!(e.message.contains("outside -1..=100"), "{}", e.message);
}

/// `--costmap ID=FILE.yaml`: a raw-mode image served as a costmap, its pixels the costs; a
/// YAML in another mode is refused with the reason.
#[test]
fn costmap_files_are_served_with_their_costs() {
    let dir = Tmp::new("costmap-file");
    let mut pgm = b"P5\n4 3\n255\n".to_vec();
    let px: Vec<u8> = vec![0, 1, 128, 252, 253, 254, 255, 0, 0, 0, 10, 20];
    pgm.extend(&px);
    std::fs::write(dir.path().join("c.pgm"), pgm).unwrap();
    let yaml = dir.path().join("c.yaml");
    let text = "image: c.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: raw\n";
    std::fs::write(&yaml, text).unwrap();
    let args = Args {
        costmaps: vec![format!("lab={}", yaml.display())],
        ..Args::default()
    };
    let store = load_store(&args).unwrap();
    assert_eq!(store.summary("lab").unwrap().layer, MapLayer::Costmap);
    let served: MapMsg = decode(&store.bytes("lab").unwrap().to_bytes()).unwrap();
    assert_eq!((served.layer, served.data), (MapLayer::Costmap, px));
    std::fs::write(&yaml, text.replace("mode: raw\n", "")).unwrap();
    let e = format!("{:#}", load_store(&args).err().unwrap());
    assert!(
        e.contains("is in trinary mode; a costmap image is read in raw mode"),
        "{e}"
    );
}
