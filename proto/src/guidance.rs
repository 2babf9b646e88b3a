//! Guidance: the per-cell cost map a model computes for (map, start, goal).

use serde::{Deserialize, Serialize};

use crate::PROTOCOL_VERSION;
use crate::codec::Message;
use crate::plan::CellMsg;

/// Asks guidance-inference (`vitastar/guidance/<model>`) for the guidance of one query. The map
/// travels by id and revision only: guidance-inference fetches and caches it itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GuidanceRequest {
    pub version: u16,
    pub map_id: String,
    /// The revision the caller plans on; guidance-inference refuses to answer for another one.
    pub map_revision: u64,
    /// Grid options the map must be thresholded with (the caller's, so both sides agree).
    pub grid: GridOptionsMsg,
    pub start: CellMsg,
    pub goal: CellMsg,
    /// What is left of the requester's budget, milliseconds from when guidance-inference
    /// receives the request, in 1..=[`crate::limits::MAX_TIMEOUT_MS`]: once it is spent the
    /// work is dropped (`TIMEOUT`) instead of run for a requester that has given up. `None`:
    /// no deadline. Absent in requests from versions before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timeout_ms: Option<u32>,
}

/// The wire form of `vitastar_core::GridOptions`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridOptionsMsg {
    /// Occupancy threshold in percent: a known cell with occupancy ≥ threshold is an obstacle.
    pub threshold: f64,
    /// Unknown cells are free when true.
    pub allow_unknown: bool,
    /// Obstacle inflation radius in metres.
    pub inflation_radius_m: f64,
}

impl GuidanceRequest {
    pub fn new(
        map_id: impl Into<String>,
        map_revision: u64,
        grid: GridOptionsMsg,
        start: CellMsg,
        goal: CellMsg,
    ) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            map_id: map_id.into(),
            map_revision,
            grid,
            start,
            goal,
            timeout_ms: None,
        }
    }
}

impl Message for GuidanceRequest {
    const NAME: &'static str = "GuidanceRequest";
}

/// The guidance cost map: `width * height` values in (0, 1], image order, each sent as its step
/// on the cost grid of `vitastar_core::cost` (k in 1..=65535; value = k × the f32 nearest to
/// 1/65535, computed in f32) in a little-endian u16 (`cost.len() == 2 * width * height`). Models return values on that grid,
/// so the values decoded are bit for bit the values computed.
pub type GuidanceReply = GuidanceReplyOf<Vec<u8>>;

/// A [`GuidanceReply`] read in place: `cost` is a slice of the received payload, so a reply of
/// several MB is unpacked into values with no copy of its bytes first. Decode it with
/// [`GuidanceReplyRef::decode`] (the same strict checks as [`crate::decode`]).
pub type GuidanceReplyRef<'a> = GuidanceReplyOf<&'a [u8]>;

/// The fields of a guidance reply, with its cost bytes held as `B`: owned ([`GuidanceReply`])
/// or borrowed from the payload ([`GuidanceReplyRef`]). Both encode and decode alike.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound(
    serialize = "B: serde_bytes::Serialize",
    deserialize = "B: serde_bytes::Deserialize<'de>"
))]
pub struct GuidanceReplyOf<B> {
    pub version: u16,
    pub map_id: String,
    pub map_revision: u64,
    /// Model kind that produced it (`vit`, `cnn`).
    pub model: String,
    pub width: u32,
    pub height: u32,
    #[serde(with = "serde_bytes")]
    pub cost: B,
    /// Time spent in the model, milliseconds.
    pub inference_ms: f64,
}

impl<B: AsRef<[u8]>> GuidanceReplyOf<B> {
    /// Unpacks the cost bytes; fails when the length is not `2 * width * height` or a step is 0.
    pub fn values(&self) -> Result<Vec<f32>, crate::ErrorReply> {
        unpack(self.cost.as_ref(), self.width, self.height)
    }

    /// The cost-grid steps (what `vitastar_core::Mode::GuidedSteps` searches on); fails as
    /// [`Self::values`] does.
    pub fn steps(&self) -> Result<Vec<u16>, crate::ErrorReply> {
        unpack_steps(self.cost.as_ref(), self.width, self.height)
    }
}

impl GuidanceReply {
    /// Packs values as little-endian u16 grid steps (values off the grid go to the nearest
    /// step, values outside (0, 1] to the nearest end).
    pub fn pack(values: &[f32]) -> Vec<u8> {
        let mut out = vec![0u8; values.len() * 2];
        // SAFETY: every bit pattern is a valid u16; `align_to_mut` puts the bytes before the
        // first 2-aligned address in `head`, so `steps` covers whole, aligned u16s.
        let (head, steps, _) = unsafe { out.align_to_mut::<u16>() };
        if head.is_empty() {
            // One plain loop over u16s: it vectorises (0.1 ms at 760 x 760).
            for (k, &v) in steps.iter_mut().zip(values) {
                *k = vitastar_core::cost::to_u16(v).to_le();
            }
        } else {
            for (b, &v) in out.chunks_exact_mut(2).zip(values) {
                b.copy_from_slice(&vitastar_core::cost::to_u16(v).to_le_bytes());
            }
        }
        out
    }

    /// A reply carrying `steps`, the guidance as cost-grid steps (e.g. straight from
    /// `GuidanceModel::infer_steps_with_stats`): the bytes are the steps' little-endian
    /// form, with no conversion of values.
    pub fn from_steps(
        map_id: impl Into<String>,
        map_revision: u64,
        model: impl Into<String>,
        width: u32,
        height: u32,
        steps: &[u16],
        inference_ms: f64,
    ) -> Self {
        #[cfg(target_endian = "little")]
        // SAFETY: any u16 slice is a valid byte slice of twice its length (u8 has alignment 1),
        // and on a little-endian target its bytes are the steps' little-endian form.
        let cost =
            unsafe { std::slice::from_raw_parts(steps.as_ptr().cast::<u8>(), steps.len() * 2) }
                .to_vec();
        #[cfg(not(target_endian = "little"))]
        let cost = steps.iter().flat_map(|k| k.to_le_bytes()).collect();
        Self {
            version: PROTOCOL_VERSION,
            map_id: map_id.into(),
            map_revision,
            model: model.into(),
            width,
            height,
            cost,
            inference_ms,
        }
    }
}

impl Message for GuidanceReply {
    const NAME: &'static str = "GuidanceReply";

    fn encoded_size_hint(&self) -> usize {
        self.cost.len() + self.map_id.len() + self.model.len() + 128
    }
}

impl<'a> GuidanceReplyRef<'a> {
    /// Decodes a [`GuidanceReply`] payload without copying its cost bytes.
    pub fn decode(bytes: &'a [u8]) -> Result<Self, crate::CodecError> {
        crate::codec::decode_borrowed(bytes, GuidanceReply::NAME)
    }
}

/// The `width * height` little-endian u16 grid steps of `cost`; fails when the length is not
/// `2 * width * height` or a step is 0.
fn unpack_steps(cost: &[u8], width: u32, height: u32) -> Result<Vec<u16>, crate::ErrorReply> {
    let malformed = |m: String| crate::ErrorReply::new(crate::ErrorCode::MalformedPayload, m);
    // u128 arithmetic: any width and height from the wire fit (no overflow).
    let n = width as u128 * height as u128;
    if cost.len() as u128 != n * 2 {
        return Err(malformed(format!(
            "guidance has {} bytes, expected 2 x {} x {} = {}",
            cost.len(),
            width,
            height,
            n * 2
        )));
    }
    // Written once, by an exact-size iterator (no zeroing first); it vectorises.
    let steps: Vec<u16> = cost
        .chunks_exact(2)
        .map(|b| u16::from_le_bytes([b[0], b[1]]))
        .collect();
    // Step 0 (value 0) is not a guidance value. Checked a block at a time without early
    // exits, so that it vectorises; the cell is looked for only when there is one.
    if steps
        .chunks(4096)
        .any(|b| b.iter().fold(false, |zero, &k| zero | (k == 0)))
        && let Some(i) = steps.iter().position(|&k| k == 0)
    {
        return Err(malformed(format!(
            "guidance value 0 at cell {i} (steps are 1..=65535)"
        )));
    }
    Ok(steps)
}

/// The values of `width * height` little-endian u16 grid steps (see [`unpack_steps`]).
fn unpack(cost: &[u8], width: u32, height: u32) -> Result<Vec<f32>, crate::ErrorReply> {
    Ok(unpack_steps(cost, width, height)?
        .into_iter()
        .map(vitastar_core::cost::from_u16)
        .collect())
}
