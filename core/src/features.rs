//! Guidance-model input tensor layout (being written).
