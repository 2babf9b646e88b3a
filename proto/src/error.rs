//! Error replies. The codes mirror nav2's `ComputePathToPose` result codes (0 and 200..=208);
//! codes from 250 up are ours (transport and protocol problems nav2 has no code for).

use serde::{Deserialize, Serialize};

use crate::PROTOCOL_VERSION;
use crate::codec::Message;

/// Why a request failed. Travels as its number (`u16`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(into = "u16", try_from = "u16")]
#[repr(u16)]
pub enum ErrorCode {
    /// nav2 NONE: no error.
    None = 0,
    /// nav2 UNKNOWN: an unexpected failure.
    Unknown = 200,
    /// nav2 INVALID_PLANNER: the `planner=` is not one of vit, cnn, astar, dijkstra, or its model
    /// is not loaded.
    InvalidPlanner = 201,
    /// nav2 TF_ERROR: the pose is in a frame the map is not in.
    TfError = 202,
    /// nav2 START_OUTSIDE_MAP.
    StartOutsideMap = 203,
    /// nav2 GOAL_OUTSIDE_MAP.
    GoalOutsideMap = 204,
    /// nav2 START_OCCUPIED.
    StartOccupied = 205,
    /// nav2 GOAL_OCCUPIED.
    GoalOccupied = 206,
    /// nav2 TIMEOUT: the planner (or a service it needs) did not answer in time.
    Timeout = 207,
    /// nav2 NO_VALID_PATH: the goal is not reachable from the start.
    NoValidPath = 208,
    /// A parameter or field is missing or invalid.
    BadRequest = 250,
    /// No map with that id is served.
    UnknownMap = 251,
    /// A service this request needs is not running (no queryable answered).
    ServiceUnavailable = 252,
    /// The payload speaks another protocol version.
    UnsupportedVersion = 253,
    /// The payload is not a valid message.
    MalformedPayload = 254,
    /// The guidance model failed.
    InferenceFailed = 255,
    /// The service is at its bound of queries in flight (astar-search `--max-concurrent`,
    /// guidance-inference `--max-pending`): the query was refused at once, before any work;
    /// ask again later.
    Busy = 256,
}

impl ErrorCode {
    /// All codes, for documentation and tests.
    pub const ALL: [ErrorCode; 17] = [
        ErrorCode::None,
        ErrorCode::Unknown,
        ErrorCode::InvalidPlanner,
        ErrorCode::TfError,
        ErrorCode::StartOutsideMap,
        ErrorCode::GoalOutsideMap,
        ErrorCode::StartOccupied,
        ErrorCode::GoalOccupied,
        ErrorCode::Timeout,
        ErrorCode::NoValidPath,
        ErrorCode::BadRequest,
        ErrorCode::UnknownMap,
        ErrorCode::ServiceUnavailable,
        ErrorCode::UnsupportedVersion,
        ErrorCode::MalformedPayload,
        ErrorCode::InferenceFailed,
        ErrorCode::Busy,
    ];

    /// The number on the wire.
    pub fn as_u16(self) -> u16 {
        self as u16
    }

    /// Upper-case name, as nav2 spells its constants.
    pub fn name(self) -> &'static str {
        match self {
            ErrorCode::None => "NONE",
            ErrorCode::Unknown => "UNKNOWN",
            ErrorCode::InvalidPlanner => "INVALID_PLANNER",
            ErrorCode::TfError => "TF_ERROR",
            ErrorCode::StartOutsideMap => "START_OUTSIDE_MAP",
            ErrorCode::GoalOutsideMap => "GOAL_OUTSIDE_MAP",
            ErrorCode::StartOccupied => "START_OCCUPIED",
            ErrorCode::GoalOccupied => "GOAL_OCCUPIED",
            ErrorCode::Timeout => "TIMEOUT",
            ErrorCode::NoValidPath => "NO_VALID_PATH",
            ErrorCode::BadRequest => "BAD_REQUEST",
            ErrorCode::UnknownMap => "UNKNOWN_MAP",
            ErrorCode::ServiceUnavailable => "SERVICE_UNAVAILABLE",
            ErrorCode::UnsupportedVersion => "UNSUPPORTED_VERSION",
            ErrorCode::MalformedPayload => "MALFORMED_PAYLOAD",
            ErrorCode::InferenceFailed => "INFERENCE_FAILED",
            ErrorCode::Busy => "BUSY",
        }
    }
}

impl From<ErrorCode> for u16 {
    fn from(c: ErrorCode) -> u16 {
        c as u16
    }
}

/// A number that is not an [`ErrorCode`].
#[derive(Debug, thiserror::Error)]
#[error("unknown error code {0}")]
pub struct UnknownErrorCode(pub u16);

impl TryFrom<u16> for ErrorCode {
    type Error = UnknownErrorCode;
    fn try_from(v: u16) -> Result<Self, Self::Error> {
        ErrorCode::ALL
            .iter()
            .copied()
            .find(|c| *c as u16 == v)
            .ok_or(UnknownErrorCode(v))
    }
}

impl std::fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({})", self.name(), self.as_u16())
    }
}

/// The payload of every error reply (`reply_err`) and of failed robot plans.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorReply {
    pub version: u16,
    pub code: ErrorCode,
    /// Human-readable, lower-case, no trailing period; at most
    /// [`crate::limits::MAX_ERROR_MESSAGE_BYTES`] bytes (plus a length marker) when built with
    /// [`ErrorReply::new`].
    pub message: String,
}

impl ErrorReply {
    /// An error reply; a message longer than [`crate::limits::MAX_ERROR_MESSAGE_BYTES`] is cut
    /// (at a character boundary, marked with its full length).
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        let mut message = message.into();
        if message.len() > crate::limits::MAX_ERROR_MESSAGE_BYTES {
            message =
                crate::limits::cut(&message, crate::limits::MAX_ERROR_MESSAGE_BYTES).into_owned();
        }
        Self {
            version: PROTOCOL_VERSION,
            code,
            message,
        }
    }
}

impl std::fmt::Display for ErrorReply {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.code, self.message)
    }
}

impl std::error::Error for ErrorReply {}

impl Message for ErrorReply {
    const NAME: &'static str = "ErrorReply";
}

impl From<crate::codec::CodecError> for ErrorReply {
    fn from(e: crate::codec::CodecError) -> Self {
        use crate::codec::CodecError as C;
        let code = match e {
            C::UnsupportedVersion { .. } => ErrorCode::UnsupportedVersion,
            C::Encode { .. } => ErrorCode::Unknown,
            _ => ErrorCode::MalformedPayload,
        };
        ErrorReply::new(code, e.to_string())
    }
}
