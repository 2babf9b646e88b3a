//! The flags of the paper's query protocol, shared by `table1` and `vitastar bench`: how many
//! random start/goal pairs, from which seed, how far apart (drawn by
//! [`vitastar_core::query_pairs::random_pairs`]).

use vitastar_core::Grid;
use vitastar_core::query_pairs::{Pair, ProtocolError, random_pairs};

/// `--pairs`, `--seed` and `--min-separation`.
#[derive(clap::Args, Debug, Clone)]
pub struct PairArgs {
    /// Random start/goal pairs per map.
    #[arg(long, default_value_t = 25, value_name = "N")]
    pub pairs: usize,
    /// Seed of the random pairs (map i of a run of several maps uses seed + i).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Minimum start-goal distance as a fraction of the map diagonal.
    #[arg(long, default_value_t = 0.25, value_name = "FRACTION")]
    pub min_separation: f64,
}

impl PairArgs {
    /// The pairs of the `map_index`-th map of a run (seed + `map_index`).
    pub fn draw(&self, grid: &Grid, map_index: u64) -> Result<Vec<Pair>, ProtocolError> {
        random_pairs(grid, self.pairs, self.seed + map_index, self.min_separation)
    }
}
