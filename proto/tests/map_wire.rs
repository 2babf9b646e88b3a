//! Golden fixtures of the map messages' fields added within protocol version 2: the content
//! hash (`MapSummary`, `MapChanged`, `MapAck`) and deletions (`MapChanged`, `MapAck`). The
//! fixtures of `wire_format.rs` (`map_list`, `map_changed`, `map_ack`) were written before
//! these fields and must still decode, to the same messages with an empty hash and
//! `deleted: false`; a message without them still encodes to exactly those bytes. Bless as in
//! `wire_format.rs`: `VITASTAR_BLESS=1 cargo test -p vitastar-proto --test map_wire`.

use std::path::PathBuf;

use vitastar_proto::*;

const HASH: &str = "8c1a1b5b5b0a2f0c7a4c9a8f6f3e0e5d2c1b0a998877665544332211ffeeddcc";

fn fixture_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(format!("{name}.msgpack"))
}

fn golden(name: &str) -> Vec<u8> {
    let path = fixture_path(name);
    std::fs::read(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (bless with VITASTAR_BLESS=1)", path.display()))
}

fn check<T: Message + PartialEq + std::fmt::Debug>(name: &str, msg: &T) {
    let bytes = encode(msg).unwrap();
    if std::env::var_os("VITASTAR_BLESS").is_some() {
        std::fs::write(fixture_path(name), &bytes).unwrap();
    }
    assert_eq!(bytes, golden(name), "encoding of {name} changed");
    let back: T = decode(&golden(name)).unwrap();
    assert_eq!(&back, msg, "decoding of {name} changed");
}

fn summary(hash: &str) -> MapSummary {
    MapSummary {
        id: "room02".into(),
        revision: 3,
        frame_id: "map".into(),
        info: MapInfoMsg {
            width: 3,
            height: 2,
            resolution: 0.05,
            origin: PoseMsg::new(-1.5, -2.0, 0.0),
        },
        source: "maps/mrpb/room02/map.yaml".into(),
        hash: hash.into(),
        layer: MapLayer::Occupancy,
    }
}

#[test]
fn hashes_and_deletions_have_golden_encodings() {
    check("map_list_hash", &MapList::new(vec![summary(HASH)]));
    check(
        "map_changed_hash",
        &MapChanged::new("room02", 1_766_000_000_000_001).with_hash(HASH),
    );
    check(
        "map_changed_deleted",
        &MapChanged::deleted("room02", 1_766_000_000_000_002),
    );
    check(
        "map_ack_hash",
        &MapAck::new("room02", 1_766_000_000_000_001).with_hash(HASH),
    );
    check(
        "map_ack_deleted",
        &MapAck::deleted("room02", 1_766_000_000_000_002),
    );
}

#[test]
fn messages_from_before_the_hash_still_decode_and_encode_alike() {
    let list: MapList = decode(&golden("map_list")).unwrap();
    assert_eq!(list, MapList::new(vec![summary("")]));
    let changed: MapChanged = decode(&golden("map_changed")).unwrap();
    assert_eq!(changed, MapChanged::new("room02", 4));
    assert!(!changed.deleted && changed.hash.is_empty());
    let ack: MapAck = decode(&golden("map_ack")).unwrap();
    assert_eq!(ack, MapAck::new("room02", 4));
    assert!(!ack.deleted && ack.hash.is_empty());
    // Without a hash and not deleted, the bytes are those of the older field set.
    assert_eq!(
        encode(&MapChanged::new("room02", 4)).unwrap(),
        golden("map_changed")
    );
    assert_eq!(
        encode(&MapAck::new("room02", 4)).unwrap(),
        golden("map_ack")
    );
}

/// A deletion, byte by byte from the MessagePack spec: the two fields appended to the three of
/// an announcement, the hash left out.
#[test]
fn a_deletion_is_named_field_msgpack() {
    let bytes = encode(&MapChanged::deleted("m", 7)).unwrap();
    let expected: Vec<u8> = [
        &[0x84][..], // fixmap, 4 entries
        &[0xa7],
        b"version",
        &[0x02],
        &[0xa2],
        b"id",
        &[0xa1],
        b"m",
        &[0xa8],
        b"revision",
        &[0x07],
        &[0xa7],
        b"deleted",
        &[0xc3], // true
    ]
    .concat();
    assert_eq!(bytes, expected);
    // An old peer's decoder (a struct without the new fields) reads it as a change of `m`.
    #[derive(serde::Serialize, serde::Deserialize)]
    struct Old {
        version: u16,
        id: String,
        revision: u64,
    }
    impl Message for Old {
        const NAME: &'static str = "MapChanged";
    }
    let old: Old = decode(&bytes).unwrap();
    assert_eq!((old.version, old.id.as_str(), old.revision), (2, "m", 7));
}
