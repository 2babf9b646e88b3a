//! Maps: the occupancy map itself, the list of served maps, change announcements.
//!
//! ## Revisions and content hashes
//!
//! map-ingest gives every stored version of a map a **revision** that is unique for the life of
//! its state (see the `map_ingest` crate docs): revisions only grow, also across restarts, and a
//! revision is never given twice, so a consumer that cached `(id, revision)` can never hold other
//! content under that name. A revision reads as `E * 1000 + n`: `E` is the start time of the
//! map-ingest run that gave it (milliseconds since the Unix epoch, raised above every revision
//! it gave before when it keeps a state directory) and `n` counts the revisions of that run from
//! 1. Compare revisions for equality (or order); do not compute with them.
//!
//! Next to it, [`MapSummary::hash`], [`MapChanged::hash`] and [`MapAck::hash`] carry the
//! **content hash** of the map: lower-case hex SHA3-256 (FIPS 202) of
//!
//! | bytes | what |
//! |---|---|
//! | 8 | length of `frame_id` in bytes, u64 little-endian |
//! | n | `frame_id`, UTF-8 |
//! | 4 + 4 | `info.width`, `info.height`, u32 little-endian |
//! | 8 x 4 | `info.resolution`, `origin.x`, `origin.y`, `origin.yaw`, f64 little-endian (IEEE 754 bits) |
//! | w x h | `data` as in [`MapMsg`] |
//! | 7 | `costmap` (ASCII), only for a map whose [`MapMsg::layer`] is [`MapLayer::Costmap`] |
//!
//! The id and the revision are not part of it: the same content stored twice has the same hash
//! under two revisions. The hash is absent (empty) in messages of peers that predate it and in
//! [`MapChanged`] and [`MapAck`] of a deletion.

use serde::{Deserialize, Serialize};

use crate::PROTOCOL_VERSION;
use crate::codec::Message;
use crate::plan::PoseMsg;

/// Size and placement of a map (what `nav_msgs/MapMetaData` carries).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapInfoMsg {
    /// Width in cells.
    pub width: u32,
    /// Height in cells.
    pub height: u32,
    /// Metres per cell.
    pub resolution: f64,
    /// Pose of the bottom-left corner of the map in the map frame (metres, radians).
    pub origin: PoseMsg,
}

/// What the bytes of a [`MapMsg`] are. Travels as its lower-case name; absent means
/// [`MapLayer::Occupancy`] (maps of versions before costmaps).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MapLayer {
    /// ROS occupancy values: 0..=100 percent, 255 (= -1) unknown; searched by threshold.
    #[default]
    Occupancy,
    /// A costmap's cost layer: `costmap_2d` costs 0..=255 (0..=252 traversable, 253 inscribed,
    /// 254 lethal, 255 unknown; `vitastar_core::costmap`), as a costmap published by
    /// `costmap_2d` or saved as a `map_server` image in `raw` mode carries them. Its own cost
    /// model is [`crate::CostModel::Costmap`].
    Costmap,
}

impl MapLayer {
    /// True for [`MapLayer::Occupancy`] (serde's `skip_serializing_if`).
    pub fn is_occupancy(&self) -> bool {
        *self == MapLayer::Occupancy
    }

    /// The cost model a plan on a map of this layer uses unless its request names one.
    pub fn own_cost_model(self) -> crate::CostModel {
        match self {
            MapLayer::Occupancy => crate::CostModel::Binary,
            MapLayer::Costmap => crate::CostModel::Costmap,
        }
    }

    /// The name on the wire.
    pub fn as_str(self) -> &'static str {
        match self {
            MapLayer::Occupancy => "occupancy",
            MapLayer::Costmap => "costmap",
        }
    }
}

/// A map with its id and revision: an occupancy map, or a costmap ([`MapMsg::layer`]).
///
/// `data` holds one byte per cell, **image order** (row 0 = top row, as in the PGM): for an
/// occupancy map each the two's-complement of the ROS occupancy value (0..=100 percent, 255
/// (= -1) unknown), for a costmap the `costmap_2d` cost (0..=255).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapMsg {
    pub version: u16,
    /// Map id (one key chunk, see [`crate::keys::validate_id`]).
    pub id: String,
    /// Revision, chosen by map-ingest (unique and growing, see the module docs). A sender of an
    /// update may leave it 0; map-ingest ignores it.
    pub revision: u64,
    /// Frame of the origin, normally `map`.
    pub frame_id: String,
    pub info: MapInfoMsg,
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
    /// What `data` holds; absent (occupancy) in maps from versions before costmaps. A peer of
    /// such a version reads a costmap's costs above 100 as invalid occupancy and refuses it.
    #[serde(default, skip_serializing_if = "MapLayer::is_occupancy")]
    pub layer: MapLayer,
}

impl Message for MapMsg {
    const NAME: &'static str = "MapMsg";
}

/// What the map list says of one map.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapSummary {
    pub id: String,
    pub revision: u64,
    pub frame_id: String,
    pub info: MapInfoMsg,
    /// Where the map came from: a file path, or `put` for maps received over Zenoh.
    pub source: String,
    /// Content hash (see the module docs); empty from a peer that predates it.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub hash: String,
    /// What the map's cells hold; absent (occupancy) from a peer that predates costmaps.
    #[serde(default, skip_serializing_if = "MapLayer::is_occupancy")]
    pub layer: MapLayer,
}

/// Reply of the `vitastar/maps` queryable, sorted by id.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapList {
    pub version: u16,
    pub maps: Vec<MapSummary>,
}

impl MapList {
    pub fn new(maps: Vec<MapSummary>) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            maps,
        }
    }
}

impl Message for MapList {
    const NAME: &'static str = "MapList";
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// Published by map-ingest on `vitastar/map/<id>/changed` when a map is added, replaced or
/// deleted. A deletion carries a new revision of its own, `deleted: true` and no hash: a cache
/// drops the map, and a later map under the same id has a higher revision still.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapChanged {
    pub version: u16,
    pub id: String,
    pub revision: u64,
    /// Content hash of this revision (see the module docs); empty for a deletion and from a
    /// peer that predates it.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub hash: String,
    /// The map was deleted (absent, i.e. false, in older messages).
    #[serde(default, skip_serializing_if = "is_false")]
    pub deleted: bool,
}

impl MapChanged {
    /// A new or replaced map (no hash: add it with [`MapChanged::with_hash`]).
    pub fn new(id: impl Into<String>, revision: u64) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            id: id.into(),
            revision,
            hash: String::new(),
            deleted: false,
        }
    }

    /// The deletion of map `id`, as revision `revision`.
    pub fn deleted(id: impl Into<String>, revision: u64) -> Self {
        Self {
            deleted: true,
            ..Self::new(id, revision)
        }
    }

    /// The same announcement with the content hash `hash`.
    pub fn with_hash(mut self, hash: impl Into<String>) -> Self {
        self.hash = hash.into();
        self
    }
}

impl Message for MapChanged {
    const NAME: &'static str = "MapChanged";
}

/// Reply to an upload (a get on `vitastar/map/<id>/update` with a [`MapMsg`] payload) and to a
/// deletion (a get on `vitastar/map/<id>/delete`). map-ingest sends it only once the map (or
/// its removal) is on disk, when it keeps a state directory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapAck {
    pub version: u16,
    pub id: String,
    /// The revision the map was stored under (for a deletion: the revision of the deletion).
    pub revision: u64,
    /// Content hash of the stored map (see the module docs); empty for a deletion and from a
    /// peer that predates it.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub hash: String,
    /// The map was deleted (absent, i.e. false, in older messages).
    #[serde(default, skip_serializing_if = "is_false")]
    pub deleted: bool,
}

impl MapAck {
    /// A stored map (no hash: add it with [`MapAck::with_hash`]).
    pub fn new(id: impl Into<String>, revision: u64) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            id: id.into(),
            revision,
            hash: String::new(),
            deleted: false,
        }
    }

    /// The deletion of map `id`, as revision `revision`.
    pub fn deleted(id: impl Into<String>, revision: u64) -> Self {
        Self {
            deleted: true,
            ..Self::new(id, revision)
        }
    }

    /// The same reply with the content hash `hash`.
    pub fn with_hash(mut self, hash: impl Into<String>) -> Self {
        self.hash = hash.into();
        self
    }
}

impl Message for MapAck {
    const NAME: &'static str = "MapAck";
}
