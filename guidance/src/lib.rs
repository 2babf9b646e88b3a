//! Guidance-map inference with tract (being written).
pub use tract;
