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

    /// About how many bytes the encoded message takes: the encoder's first allocation (a
    /// message with a large buffer says so, and is written without regrowing).
    fn encoded_size_hint(&self) -> usize {
        256
    }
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
    #[error("{message} nests arrays or maps more than {limit} deep")]
    TooDeep { message: &'static str, limit: usize },
    #[error("cannot encode {message}: {detail}")]
    Encode {
        message: &'static str,
        detail: String,
    },
}

/// Encodes a message as MessagePack with named fields.
pub fn encode<T: Message>(msg: &T) -> Result<Vec<u8>, CodecError> {
    let mut out = Vec::with_capacity(msg.encoded_size_hint());
    rmp_serde::encode::write_named(&mut out, msg).map_err(|e| CodecError::Encode {
        message: T::NAME,
        detail: e.to_string(),
    })?;
    Ok(out)
}

/// Deepest nesting of arrays and maps a payload may have. The deepest message of the protocol
/// nests a few levels; the limit is checked by a scan without recursion before any decoding,
/// so a small payload of deeply nested arrays cannot exhaust the decoder's stack.
pub const MAX_DEPTH: usize = 32;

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
    decode_borrowed(bytes, T::NAME)
}

/// [`decode`] for a message type that borrows from the payload (its byte buffers are slices
/// of `bytes`, not copies), e.g. [`crate::guidance::GuidanceReplyRef`]. `name` names it in
/// errors.
pub fn decode_borrowed<'a, T: Deserialize<'a>>(
    bytes: &'a [u8],
    name: &'static str,
) -> Result<T, CodecError> {
    if bytes.is_empty() {
        return Err(CodecError::Empty { message: name });
    }
    if !is_map_marker(bytes[0]) {
        return Err(CodecError::NoVersion {
            detail: format!("first byte 0x{:02x} does not start a msgpack map", bytes[0]),
        });
    }
    // 0. The shape: one complete msgpack value, nested at most MAX_DEPTH deep, and its length.
    let used = match value_len(bytes) {
        Ok(used) => used,
        Err(Scan::TooDeep) => {
            return Err(CodecError::TooDeep {
                message: name,
                limit: MAX_DEPTH,
            });
        }
        Err(Scan::Truncated) => {
            return Err(CodecError::Malformed {
                message: name,
                detail: "truncated msgpack value".into(),
            });
        }
    };
    // 1. The version, read on its own so a peer of another version gets a clear answer. Both
    // passes read the payload in place (byte buffers are borrowed, or skipped, not copied).
    let probe = {
        let mut de = rmp_serde::Deserializer::from_read_ref(bytes);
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
    let msg = {
        let mut de = rmp_serde::Deserializer::from_read_ref(bytes);
        T::deserialize(&mut de).map_err(|e| CodecError::Malformed {
            message: name,
            detail: e.to_string(),
        })?
    };
    // 3. Nothing after it.
    if used < bytes.len() {
        return Err(CodecError::TrailingBytes {
            message: name,
            count: bytes.len() - used,
        });
    }
    Ok(msg)
}

/// Why [`value_len`] found no complete value.
#[derive(Debug, PartialEq)]
enum Scan {
    /// The value is cut short (or uses the never-used marker 0xc1).
    Truncated,
    /// Arrays or maps nest deeper than [`MAX_DEPTH`].
    TooDeep,
}

/// The length in bytes of the first msgpack value of `bytes`. A walk over the markers without
/// recursion or copies: strings, binaries and extensions are skipped by their lengths; each open
/// array or map keeps the count of its items still to skip on a stack of at most [`MAX_DEPTH`].
fn value_len(bytes: &[u8]) -> Result<usize, Scan> {
    let mut at = 0usize;
    // Items still to skip, per open container; the bottom entry is the top-level value.
    let mut open: Vec<u64> = vec![1];
    let be = |at: usize, n: usize| -> Result<u64, Scan> {
        let b = bytes
            .get(at..at.checked_add(n).ok_or(Scan::Truncated)?)
            .ok_or(Scan::Truncated)?;
        Ok(b.iter().fold(0u64, |v, &x| (v << 8) | x as u64))
    };
    while let Some(left) = open.last_mut() {
        if *left == 0 {
            open.pop();
            continue;
        }
        *left -= 1;
        let m = *bytes.get(at).ok_or(Scan::Truncated)?;
        at += 1;
        // (bytes after the marker, payload length, items added)
        let (head, body, items): (usize, u64, u64) = match m {
            0x00..=0x7f | 0xe0..=0xff | 0xc0 | 0xc2 | 0xc3 => (0, 0, 0),
            0x80..=0x8f => (0, 0, 2 * (m & 0x0f) as u64),
            0x90..=0x9f => (0, 0, (m & 0x0f) as u64),
            0xa0..=0xbf => (0, (m & 0x1f) as u64, 0),
            0xc4 | 0xd9 => (1, be(at, 1)?, 0),
            0xc5 | 0xda => (2, be(at, 2)?, 0),
            0xc6 | 0xdb => (4, be(at, 4)?, 0),
            0xc7 => (2, be(at, 1)?, 0),
            0xc8 => (3, be(at, 2)?, 0),
            0xc9 => (5, be(at, 4)?, 0),
            0xca => (4, 0, 0),
            0xcb => (8, 0, 0),
            0xcc | 0xd0 => (1, 0, 0),
            0xcd | 0xd1 => (2, 0, 0),
            0xce | 0xd2 => (4, 0, 0),
            0xcf | 0xd3 => (8, 0, 0),
            0xd4 => (2, 0, 0),
            0xd5 => (3, 0, 0),
            0xd6 => (5, 0, 0),
            0xd7 => (9, 0, 0),
            0xd8 => (17, 0, 0),
            0xdc => (2, 0, be(at, 2)?),
            0xdd => (4, 0, be(at, 4)?),
            0xde => (2, 0, 2 * be(at, 2)?),
            0xdf => (4, 0, 2 * be(at, 4)?),
            0xc1 => return Err(Scan::Truncated), // never used
        };
        at = at
            .checked_add(head)
            .and_then(|a| a.checked_add(usize::try_from(body).ok()?))
            .ok_or(Scan::Truncated)?;
        if at > bytes.len() {
            return Err(Scan::Truncated);
        }
        if matches!(m, 0x80..=0x9f | 0xdc..=0xdf) {
            // `open` holds the top-level slot plus one entry per enclosing container; an empty
            // container counts as a level too, and is closed at the next turn.
            if open.len() > MAX_DEPTH {
                return Err(Scan::TooDeep);
            }
            open.push(items);
        }
    }
    Ok(at)
}

#[cfg(test)]
mod tests {
    use super::{MAX_DEPTH, Scan, value_len};
    use serde::Serialize;
    use std::collections::BTreeMap;

    #[derive(Serialize)]
    struct Sample {
        small: u8,
        ints: Vec<i64>,
        floats: (f32, f64),
        flags: (bool, Option<u8>),
        text: Vec<String>,
        #[serde(with = "serde_bytes")]
        bin: Vec<u8>,
        nested: Vec<Vec<BTreeMap<String, u16>>>,
    }

    fn sample(n: usize) -> Sample {
        let ints = [
            0,
            1,
            -1,
            -32,
            -33,
            127,
            128,
            255,
            256,
            65535,
            65536,
            -129,
            -32769,
            i32::MIN as i64,
            u32::MAX as i64,
            i64::MIN,
            i64::MAX,
        ];
        Sample {
            small: n as u8,
            ints: ints.iter().cycle().take(n % 40).copied().collect(),
            floats: (1.5, -2.25),
            flags: (
                n.is_multiple_of(2),
                if n.is_multiple_of(3) { None } else { Some(3) },
            ),
            text: [0usize, 5, 31, 32, 255, 256, 70_000]
                .iter()
                .map(|&l| "x".repeat((l + n) % 70_001))
                .collect(),
            bin: vec![7; [0, 1, 255, 256, 65_535, 65_536, 100_000][n % 7]],
            nested: (0..n % 5)
                .map(|i| {
                    (0..i)
                        .map(|j| (0..j * 7).map(|k| (k.to_string(), k as u16)).collect())
                        .collect()
                })
                .collect(),
        }
    }

    #[test]
    fn value_len_is_the_encoded_length_and_refuses_cut_values() {
        for n in 0..30 {
            for named in [true, false] {
                let s = sample(n);
                let b = if named {
                    rmp_serde::to_vec_named(&s).unwrap()
                } else {
                    rmp_serde::to_vec(&s).unwrap()
                };
                assert_eq!(value_len(&b), Ok(b.len()), "sample {n}");
                let mut longer = b.clone();
                longer.extend_from_slice(&[0xc0, 0x01]);
                assert_eq!(value_len(&longer), Ok(b.len()));
                for cut in [0, 1, b.len() / 2, b.len() - 1] {
                    assert_eq!(
                        value_len(&b[..cut]),
                        Err(Scan::Truncated),
                        "sample {n} cut at {cut}"
                    );
                }
            }
        }
        // Extension types (fixext 1..16, ext 8/16/32) and the unused marker.
        for (b, len) in [
            (vec![0xd4, 1, 9], 3),
            (
                vec![0xd8, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
                18,
            ),
            (vec![0xc7, 2, 1, 9, 9], 5),
            (vec![0xc8, 0, 1, 1, 9], 5),
            (vec![0xc9, 0, 0, 0, 1, 1, 9], 7),
        ] {
            assert_eq!(value_len(&b), Ok(len));
        }
        assert_eq!(value_len(&[0xc1]), Err(Scan::Truncated));
        // A header claiming more items than there are bytes ends, refused.
        assert_eq!(
            value_len(&[0xdd, 0xff, 0xff, 0xff, 0xff, 0x01]),
            Err(Scan::Truncated)
        );
    }

    /// A one-field map whose value is arrays nested so that the payload is `depth` levels deep
    /// (the map included), as an attacker would send them.
    fn nested(depth: usize) -> Vec<u8> {
        let mut b = vec![0x81, 0xa7];
        b.extend_from_slice(b"version");
        b.extend(std::iter::repeat_n(0x91, depth - 2));
        b.push(0x90);
        b
    }

    #[test]
    fn nesting_is_refused_past_the_limit_without_recursion() {
        let ok = nested(MAX_DEPTH);
        assert_eq!(value_len(&ok), Ok(ok.len()));
        assert_eq!(value_len(&nested(MAX_DEPTH + 1)), Err(Scan::TooDeep));
        for depth in [1000, 100_000] {
            assert_eq!(
                value_len(&nested(depth)),
                Err(Scan::TooDeep),
                "depth {depth}"
            );
        }
    }

    #[test]
    fn decode_refuses_deep_payloads_with_a_coded_error() {
        for depth in [MAX_DEPTH + 1, 1000, 100_000] {
            let err = crate::decode::<crate::PlanStatus>(&nested(depth)).unwrap_err();
            assert!(
                matches!(
                    err,
                    crate::CodecError::TooDeep {
                        limit: MAX_DEPTH,
                        ..
                    }
                ),
                "depth {depth}: {err}"
            );
        }
        // Within the limit the payload reaches the decoder, which names what is wrong with it.
        let err = crate::decode::<crate::PlanStatus>(&nested(3)).unwrap_err();
        assert!(
            matches!(
                err,
                crate::CodecError::UnsupportedVersion { .. } | crate::CodecError::NoVersion { .. }
            ),
            "{err}"
        );
    }
}
