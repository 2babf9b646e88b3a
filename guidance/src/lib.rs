//! # vitastar-guidance
//!
//! Runs a guidance model (the ViT of ViT-A* or the CNN of Neural A*) exported to ONNX with
//! [tract](https://github.com/sonos/tract), and returns the per-cell guidance cost map that the
//! guided search of `vitastar_core::search` follows (`Mode::Guided { cost, alpha }`).
//!
//! - **Load once.** [`GuidanceModel::load`] reads `<name>.onnx` and its sidecar manifest
//!   `<name>.json` ([`Manifest`]), checks the graph against the manifest (one input
//!   `(1, C, H, W)`, one output `(1, 1, H, W)`, H and W symbolic multiples of the model's
//!   `multiple`), and keeps the decluttered symbolic model.
//! - **One plan per map size.** The first query on an H×W map specialises the symbolic model to
//!   the padded size and optimises it (tens of ms); the plan is cached, so later queries on the
//!   same size only run it. Convolutions are much faster specialised than symbolic.
//! - **Input.** The input tensor is built by `vitastar_core::features` (the one definition shared
//!   with the Python training code), zero-padded at the bottom and right to the model's multiple;
//!   the output is cropped back to H×W.
//! - **Output.** `w·h` values in image order, each snapped to the cost grid of
//!   `vitastar_core::cost` (multiples of 1/65535 in [[`MIN_COST`], [`MAX_COST`]]): the guided
//!   search needs C in (0, 1], and values on that grid travel exactly as 16-bit integers, so a
//!   plan made from guidance received over Zenoh equals the in-process plan. A NaN or infinite
//!   value is an error ([`GuidanceError::NonFinite`]).
//! - **Resolution.** [`GuidanceOptions::downsample`] may run the network on a coarsened map
//!   on large maps ([`downsample`]).
//! - **Threads.** tract splits its matrix kernels over a private thread pool of
//!   [`GuidanceOptions::threads`] threads (1: the calling thread only).
//! - **GPU.** With the `cuda` cargo feature and [`Device::Cuda`], plans are prepared for tract's
//!   CUDA runtime (see the crate README for what that needs at run time).

pub mod downsample;
mod manifest;
mod model;

pub use downsample::Downsample;

pub use manifest::Manifest;
pub use model::{
    Device, GuidanceModel, GuidanceOptions, InferStats, MAX_COST, MIN_COST, manifest_path,
};

use std::path::PathBuf;

/// Errors of loading and running a guidance model.
#[derive(Debug, thiserror::Error)]
pub enum GuidanceError {
    /// The model or manifest file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The manifest is not valid JSON or has bad values.
    #[error("bad model manifest {path}: {reason}")]
    Manifest { path: String, reason: String },
    /// The bytes are not an ONNX model tract can read.
    #[error("{origin} is not a valid ONNX model: {reason}")]
    Corrupt { origin: String, reason: String },
    /// The ONNX graph does not match its manifest or the guidance-model contract.
    #[error("model {origin} does not fit its manifest: {reason}")]
    Mismatch { origin: String, reason: String },
    /// The (padded) map is larger than the model's positional bound.
    #[error(
        "map {width}x{height} (padded {padded_width}x{padded_height}) exceeds the model's bound of {max_width}x{max_height} cells"
    )]
    MapTooLarge {
        width: u32,
        height: u32,
        padded_width: u32,
        padded_height: u32,
        max_width: u32,
        max_height: u32,
    },
    /// Start or goal is outside the map.
    #[error("{which} {col},{row} is outside the {width}x{height} map")]
    OutsideMap {
        which: &'static str,
        col: u32,
        row: u32,
        width: u32,
        height: u32,
    },
    /// The model produced a NaN or an infinite value.
    #[error("model output is not finite at cell {index} (col {col}, row {row}): {value}")]
    NonFinite {
        index: usize,
        col: u32,
        row: u32,
        value: f32,
    },
    /// Building a plan for a map size or running it failed inside tract.
    #[error("inference failed ({stage}): {reason}")]
    Inference { stage: &'static str, reason: String },
    /// The requested device cannot be used.
    #[error("device {device} is unavailable: {reason}")]
    Device {
        device: &'static str,
        reason: String,
    },
    /// A bad option value.
    #[error("bad option: {0}")]
    BadOption(String),
}

/// Formats a tract (anyhow) error with its whole chain of causes.
pub(crate) fn chain(e: impl std::fmt::Display) -> String {
    format!("{e:#}")
}

#[doc(hidden)]
pub fn tract_version() -> &'static str {
    tract::version()
}

// Keep the public facade reachable for the benchmarks (profiling) without a second dependency.
#[doc(hidden)]
pub use tract;
