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
        }
    }
}

impl Message for GuidanceRequest {
    const NAME: &'static str = "GuidanceRequest";
}

/// The guidance cost map: `width * height` f32 values in (0, 1], image order, packed as
/// little-endian bytes (`cost.len() == 4 * width * height`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GuidanceReply {
    pub version: u16,
    pub map_id: String,
    pub map_revision: u64,
    /// Model kind that produced it (`vit`, `cnn`).
    pub model: String,
    pub width: u32,
    pub height: u32,
    #[serde(with = "serde_bytes")]
    pub cost: Vec<u8>,
    /// Time spent in the model, milliseconds.
    pub inference_ms: f64,
}

impl GuidanceReply {
    /// Packs f32 values as little-endian bytes.
    pub fn pack(values: &[f32]) -> Vec<u8> {
        let mut out = Vec::with_capacity(values.len() * 4);
        for v in values {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out
    }

    /// Unpacks the cost bytes; fails when the length is not `4 * width * height`.
    pub fn values(&self) -> Result<Vec<f32>, crate::ErrorReply> {
        let n = self.width as usize * self.height as usize;
        if self.cost.len() != n * 4 {
            return Err(crate::ErrorReply::new(
                crate::ErrorCode::MalformedPayload,
                format!(
                    "guidance has {} bytes, expected 4 x {} x {} = {}",
                    self.cost.len(),
                    self.width,
                    self.height,
                    n * 4
                ),
            ));
        }
        Ok(self
            .cost
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect())
    }

    pub fn new(
        map_id: impl Into<String>,
        map_revision: u64,
        model: impl Into<String>,
        width: u32,
        height: u32,
        values: &[f32],
        inference_ms: f64,
    ) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            map_id: map_id.into(),
            map_revision,
            model: model.into(),
            width,
            height,
            cost: Self::pack(values),
            inference_ms,
        }
    }
}

impl Message for GuidanceReply {
    const NAME: &'static str = "GuidanceReply";
}
