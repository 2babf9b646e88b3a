//! Helpers shared by the guidance crate's test binaries.
#![allow(dead_code)] // each test binary uses its own subset

use std::path::Path;

use vitastar_core::search::{Mode, SearchOutput, SearchParams, search};
use vitastar_core::{Cell, Grid};

/// The guidance contract: a step of the cost grid in [1/65535, 1] (`vitastar_core::cost`).
pub fn on_cost_grid(v: f32) -> bool {
    (vitastar_core::cost::MIN..=vitastar_core::cost::MAX).contains(&v)
        && vitastar_core::cost::snap(v).to_bits() == v.to_bits()
}

/// The guided search (alpha 0.5, default parameters) on `cost`.
pub fn guided_search(grid: &Grid, start: Cell, goal: Cell, cost: &[f32]) -> SearchOutput {
    let mode = Mode::Guided { cost, alpha: 0.5 };
    search(grid, start, goal, mode, &SearchParams::default()).unwrap()
}

/// A file of little-endian f32 values.
pub fn read_f32(path: &Path) -> Vec<f32> {
    std::fs::read(path)
        .unwrap()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}
