//! Helpers shared by the costmap test files.
#![allow(dead_code)]

use vitastar_core::rng::SplitMix64;
use vitastar_core::search::{Mode, NoObserver, SearchOutput, SearchParams, Searcher};
use vitastar_core::{Cell, PlanError};

/// A random costmap: mostly free, some inflated costs, some impassable cells of each kind.
pub fn random_costs(w: u32, h: u32, seed: u64) -> Vec<u8> {
    let mut rng = SplitMix64::new(seed);
    (0..w * h)
        .map(|_| match rng.below(20) {
            0..=9 => 0,
            10..=14 => 1 + rng.below(252) as u8,
            15 => 252,
            16 => 253,
            17 => 254,
            _ => 255,
        })
        .collect()
}

pub fn search(s: &mut Searcher, a: Cell, b: Cell, mode: Mode) -> Result<SearchOutput, PlanError> {
    s.search(a, b, mode, &SearchParams::default(), &mut NoObserver)
}

pub fn pick(cells: &[Cell], r: u64) -> Cell {
    cells[(r % cells.len() as u64) as usize]
}
