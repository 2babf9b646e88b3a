//! The sidecar manifest of a guidance model (`models/<name>.json` beside `models/<name>.onnx`).
//!
//! It states what the ONNX graph must look like so that a model that does not fit is refused at
//! load time with a clear error instead of producing garbage at run time.

use serde::{Deserialize, Serialize};
use vitastar_core::features::FeatureSpec;

/// What a guidance model promises about its inputs and outputs. Unknown fields (training
/// metadata, checksums, ...) are ignored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Short model kind: `"vit"` or `"cnn"`.
    pub kind: String,
    /// Input feature layout, a `vitastar_core::features::FeatureSpec` name (`"vitastar-v2"`,
    /// `"vitastar-v1"`, `"nastar-v1"`); it fixes the number of input channels.
    pub features: String,
    /// H and W given to the model must be multiples of this (patch × window for the ViT, 1 for a
    /// fully convolutional CNN). The caller pads up to it and crops the output back.
    #[serde(alias = "multiple")]
    pub size_multiple: u32,
    /// Name of the single input tensor, shaped `(1, C, H, W)`, `f32`. Default `"map"`.
    #[serde(default = "default_input")]
    pub input_name: String,
    /// Number of input channels, when stated: must agree with `features`.
    #[serde(default)]
    pub channels: Option<usize>,
    /// Largest padded side (height and width) the model accepts; `None`: unbounded.
    #[serde(default)]
    pub max_side: Option<u32>,
    /// Largest padded height (a positional-table bound), when tighter than `max_side`.
    #[serde(default)]
    pub max_height: Option<u32>,
    /// Largest padded width, when tighter than `max_side`.
    #[serde(default)]
    pub max_width: Option<u32>,
}

fn default_input() -> String {
    "map".into()
}

impl Manifest {
    /// Parses the JSON text of a manifest and checks its values.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let m: Manifest = serde_json::from_str(text).map_err(|e| e.to_string())?;
        m.check()?;
        Ok(m)
    }

    /// The feature layout.
    pub fn spec(&self) -> Result<FeatureSpec, String> {
        FeatureSpec::from_name(&self.features).map_err(|e| e.to_string())
    }

    /// Number of input channels of the feature layout.
    pub fn in_channels(&self) -> usize {
        self.spec().map(|s| s.channels()).unwrap_or(0)
    }

    fn check(&self) -> Result<(), String> {
        if self.kind.is_empty() {
            return Err("`kind` is empty".into());
        }
        self.spec()?;
        let m = self.size_multiple;
        if m == 0 || m > 1024 {
            return Err(format!("`size_multiple` must be in 1..=1024, got {m}"));
        }
        for (name, v) in [
            ("max_side", self.max_side),
            ("max_height", self.max_height),
            ("max_width", self.max_width),
        ] {
            if let Some(v) = v
                && v < m
            {
                return Err(format!(
                    "`{name}` = {v} is smaller than `size_multiple` = {m}"
                ));
            }
        }
        if let Some(c) = self.channels
            && c != self.in_channels()
        {
            return Err(format!(
                "`channels` = {c} but features {:?} have {} channels",
                self.features,
                self.in_channels()
            ));
        }
        Ok(())
    }

    /// Largest padded (width, height) the model accepts.
    pub fn bounds(&self) -> (u32, u32) {
        let side = self.max_side.unwrap_or(u32::MAX);
        (
            self.max_width.unwrap_or(side).min(side),
            self.max_height.unwrap_or(side).min(side),
        )
    }
}
