//! # vitastar-proto
//!
//! Everything the ViT-A* services say to each other on Zenoh, and nothing else:
//!
//! - the messages, one module per domain: [`map`], [`guidance`], [`plan`] (and its [`cost`]
//!   models), [`robot`], [`error`];
//! - every key expression, built in one place: [`keys`];
//! - the one codec: [`encode`] and [`decode`] are the only entry points (MessagePack via
//!   `rmp-serde`, **named fields**, byte buffers as msgpack `bin` through `serde_bytes`);
//! - conversions between wire types and `vitastar_core` types ([`convert`]).
//!
//! The crate is plain serde: it does not depend on Zenoh or an async runtime, so any tool
//! (a ROS node, a test, a script) can speak the protocol.
//!
//! ## Versioning
//! Every message carries a `version` field, stamped with [`PROTOCOL_VERSION`] by every
//! constructor. [`decode`] reads the version first and rejects any other value with
//! [`CodecError::UnsupportedVersion`] before it looks at the rest of the message, so a peer
//! speaking another version gets a clear error rather than a confusing field error. Within one
//! version, fields may be added with `#[serde(default)]`: a reader ignores fields it does not know.
//!
//! ## Strictness
//! [`decode`] fails on: bytes that are not MessagePack, a missing `version`, an unknown version,
//! a message of the wrong shape, and **trailing bytes** after the message (a longer frame means a
//! desynchronised or incompatible peer).

pub mod convert;
pub mod cost;
pub mod error;
pub mod guidance;
pub mod keys;
pub mod limits;
pub mod map;
pub mod plan;
pub mod robot;

mod codec;

pub use codec::{CodecError, ENCODING_SCHEMA, Message, decode, encode};
pub use cost::{CostModel, CostmapParams};
pub use error::{ErrorCode, ErrorReply};
pub use guidance::GridOptionsMsg;
pub use guidance::{GuidanceReply, GuidanceReplyRef, GuidanceRequest};
pub use keys::KeyError;
pub use map::{MapAck, MapChanged, MapInfoMsg, MapLayer, MapList, MapMsg, MapSummary};
pub use plan::{CellMsg, ParamError, Plan, PlanRequest, PlanTimings, Planner, PoseMsg, PoseSpec};
pub use robot::{PlanState, PlanStatus, RobotCancel, RobotGoal, RobotPlan, RobotPose};

/// The protocol version every message of this crate carries in its `version` field.
/// Version 2: guidance travels as 16-bit steps of the cost grid ([`GuidanceReply`]).
pub const PROTOCOL_VERSION: u16 = 2;

/// Nanoseconds since the Unix epoch, now (0 if the clock is before 1970).
pub fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}
