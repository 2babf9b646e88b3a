//! Maps: the occupancy map itself, the list of served maps, change announcements.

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

/// An occupancy map with its id and revision.
///
/// `data` holds one byte per cell, **image order** (row 0 = top row, as in the PGM), each the
/// two's-complement of the ROS occupancy value: 0..=100 percent, 255 (= -1) unknown.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapMsg {
    pub version: u16,
    /// Map id (one key chunk, see [`crate::keys::validate_id`]).
    pub id: String,
    /// Revision, chosen by map-ingest: 1 for the first version, +1 on every update. A sender of
    /// an update may leave it 0.
    pub revision: u64,
    /// Frame of the origin, normally `map`.
    pub frame_id: String,
    pub info: MapInfoMsg,
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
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

/// Published by map-ingest on `vitastar/map/<id>/changed` when a map is added or replaced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapChanged {
    pub version: u16,
    pub id: String,
    pub revision: u64,
}

impl MapChanged {
    pub fn new(id: impl Into<String>, revision: u64) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            id: id.into(),
            revision,
        }
    }
}

impl Message for MapChanged {
    const NAME: &'static str = "MapChanged";
}

/// Reply to an upload (a get on `vitastar/map/<id>/update` with a [`MapMsg`] payload).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapAck {
    pub version: u16,
    pub id: String,
    /// The revision the map was stored under.
    pub revision: u64,
}

impl MapAck {
    pub fn new(id: impl Into<String>, revision: u64) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            id: id.into(),
            revision,
        }
    }
}

impl Message for MapAck {
    const NAME: &'static str = "MapAck";
}
