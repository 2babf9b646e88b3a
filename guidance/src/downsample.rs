//! The resolution the guidance network runs at ([`Downsample`]).
//!
//! The guidance a network returns is smooth at the scale of its 16×16-cell tokens, so on large
//! maps it can run on the map coarsened `k` times per side (`vitastar_core::Grid::coarsen`) and
//! each map cell take the value of its coarse cell: the network and the input features then cost
//! about `1/k²` as much, and the search still runs on the full map, so the plan stays a valid
//! path of the full grid whatever the guidance. [`Downsample::Auto`] picks `k` by the map's longer
//! side ([`AUTO_MAX_SIDE`]). The default is full resolution: coarsening closes passages a few
//! cells wide, and on real floor plans that costs more expansions than the inference saves
//! (`models/MODEL_CARD.md`, *Guidance at a coarse resolution*, has the figures).

use std::fmt;
use std::str::FromStr;

/// [`Downsample::Auto`] coarsens a map by the smallest power of two that brings its longer side
/// to at most this many cells (so maps up to this side run at full resolution).
pub const AUTO_MAX_SIDE: u32 = 384;

/// Largest factor accepted (a 4096-cell map at 64 is 64 cells a side).
pub const MAX_FACTOR: u32 = 64;

/// The network's input resolution as a divisor of the map's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Downsample {
    /// By map size: the smallest power of two `k` with `⌈max(width, height) / k⌉ ≤`
    /// [`AUTO_MAX_SIDE`].
    Auto,
    /// Always this factor (1: full resolution).
    Factor(u32),
}

impl Default for Downsample {
    /// `Factor(1)`, full resolution: the planners' default (the model card says why `Auto` is
    /// not).
    fn default() -> Self {
        Downsample::Factor(1)
    }
}

impl Downsample {
    /// The factor used on a `width × height` map.
    pub fn factor(self, width: u32, height: u32) -> u32 {
        match self {
            Downsample::Factor(k) => k.clamp(1, MAX_FACTOR),
            Downsample::Auto => {
                let side = width.max(height);
                let mut k = 1;
                while side.div_ceil(k) > AUTO_MAX_SIDE && k < MAX_FACTOR {
                    k *= 2;
                }
                k
            }
        }
    }
}

impl fmt::Display for Downsample {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Downsample::Auto => f.write_str("auto"),
            Downsample::Factor(k) => write!(f, "{k}"),
        }
    }
}

impl FromStr for Downsample {
    type Err = String;

    /// `auto` or an integer factor in 1..=[`MAX_FACTOR`].
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "auto" {
            return Ok(Downsample::Auto);
        }
        match s.parse::<u32>() {
            Ok(k) if (1..=MAX_FACTOR).contains(&k) => Ok(Downsample::Factor(k)),
            _ => Err(format!(
                "the guidance downsampling is `auto` or an integer factor in 1..={MAX_FACTOR}, got {s:?}"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_halves_until_the_longer_side_fits() {
        let a = Downsample::Auto;
        assert_eq!(a.factor(280, 280), 1);
        assert_eq!(a.factor(384, 100), 1);
        assert_eq!(a.factor(385, 100), 2);
        assert_eq!(a.factor(600, 600), 2);
        assert_eq!(a.factor(760, 760), 2);
        assert_eq!(a.factor(100, 769), 4);
        assert_eq!(a.factor(4096, 4096), 16);
        assert_eq!(Downsample::Factor(3).factor(10, 10), 3);
        assert_eq!(Downsample::Factor(0).factor(10, 10), 1);
    }

    #[test]
    fn parses_auto_and_factors_and_rejects_the_rest() {
        assert_eq!("auto".parse::<Downsample>(), Ok(Downsample::Auto));
        assert_eq!("2".parse::<Downsample>(), Ok(Downsample::Factor(2)));
        for bad in ["0", "65", "-1", "1.5", "half", ""] {
            let e = bad.parse::<Downsample>().unwrap_err();
            assert!(e.contains("auto` or an integer factor"), "{bad}: {e}");
        }
        assert_eq!(Downsample::Auto.to_string(), "auto");
        assert_eq!(Downsample::Factor(4).to_string(), "4");
    }
}
