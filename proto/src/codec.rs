//! The one codec of the protocol. Call sites never name `rmp_serde`.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::PROTOCOL_VERSION;

/// Schema suffix of the Zenoh encoding used for every message:
/// `application/octet-stream;msgpack` (the services set it on every put and reply).
pub const ENCODING_SCHEMA: &str = "msgpack";

/// A protocol message: it can be encoded, decoded and names itself in errors.
pub trait Message: Serialize + DeserializeOwned {
    /// Name of the message type, for error messages.
    const NAME: &'static str;
}

/// Why a payload could not be encoded or decoded.
#[derive(Debug, thiserror::Error)]
pub enum CodecError {
    #[error("empty payload, expected a msgpack {message}")]
    Empty { message: &'static str },
    #[error("payload is not a msgpack map with a `version` field: {detail}")]
    NoVersion { detail: String },
    #[error("unsupported protocol version {got} (this peer speaks version {expected})")]
    UnsupportedVersion { got: u64, expected: u16 },
    #[error("malformed {message}: {detail}")]
    Malformed {
        message: &'static str,
        detail: String,
    },
    #[error("{count} trailing bytes after a {message}")]
    TrailingBytes { message: &'static str, count: usize },
    #[error("cannot encode {message}: {detail}")]
    Encode {
        message: &'static str,
        detail: String,
    },
}

/// Encodes a message as MessagePack with named fields.
pub fn encode<T: Message>(msg: &T) -> Result<Vec<u8>, CodecError> {
    rmp_serde::to_vec_named(msg).map_err(|e| CodecError::Encode {
        message: T::NAME,
        detail: e.to_string(),
    })
}

/// Only the version of a message; every other field is skipped.
#[derive(Deserialize)]
struct VersionProbe {
    #[serde(default)]
    version: Option<u64>,
}

/// True when the first byte starts a msgpack map (fixmap, map16, map32).
fn is_map_marker(b: u8) -> bool {
    (0x80..=0x8f).contains(&b) || b == 0xde || b == 0xdf
}

/// Decodes a message strictly: version first, then the whole message, then no trailing bytes.
pub fn decode<T: Message>(bytes: &[u8]) -> Result<T, CodecError> {
    if bytes.is_empty() {
        return Err(CodecError::Empty { message: T::NAME });
    }
    if !is_map_marker(bytes[0]) {
        return Err(CodecError::NoVersion {
            detail: format!("first byte 0x{:02x} does not start a msgpack map", bytes[0]),
        });
    }
    // 1. The version, read on its own so a peer of another version gets a clear answer.
    let mut rd: &[u8] = bytes;
    let probe = {
        let mut de = rmp_serde::Deserializer::new(&mut rd);
        VersionProbe::deserialize(&mut de).map_err(|e| CodecError::NoVersion {
            detail: e.to_string(),
        })?
    };
    match probe.version {
        None => {
            return Err(CodecError::NoVersion {
                detail: "the `version` field is missing".into(),
            });
        }
        Some(v) if v != PROTOCOL_VERSION as u64 => {
            return Err(CodecError::UnsupportedVersion {
                got: v,
                expected: PROTOCOL_VERSION,
            });
        }
        Some(_) => {}
    }
    // 2. The message itself.
    let mut rd: &[u8] = bytes;
    let msg = {
        let mut de = rmp_serde::Deserializer::new(&mut rd);
        T::deserialize(&mut de).map_err(|e| CodecError::Malformed {
            message: T::NAME,
            detail: e.to_string(),
        })?
    };
    // 3. Nothing after it.
    if !rd.is_empty() {
        return Err(CodecError::TrailingBytes {
            message: T::NAME,
            count: rd.len(),
        });
    }
    Ok(msg)
}
