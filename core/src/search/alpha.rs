//! How the planners choose α, the weight of `g` in the guided key (see the module docs of
//! [`crate::search`]).
//!
//! This module is the one statement of that rule; the CLI, the services, the deploy
//! configuration and the training evaluation link here instead of restating it.
//!
//! The guided search is followed by the path shortening ([`crate::path::shorten`]), which gives
//! back most of the optimality a greedier key (a smaller α) gives up when the path is short
//! against the shortening's lookahead, and less of it on long paths, so the best α grows with the
//! map. The break points below were chosen on generated validation maps only (the sweep and its
//! figures: `models/MODEL_CARD.md`, *A greedier key*).
//!
//! [`Alpha::BySize`], the planners' default:
//!
//! - larger map side ≤ [`SMALL_SIDE`] (112 cells): α = [`SMALL_ALPHA`] (0.2);
//! - larger map side ≥ [`LARGE_SIDE`] (128 cells): α = [`DEFAULT_ALPHA`] (0.5), the α of the
//!   training searches;
//! - in between, linear in log₂ of the side (120 cells: 0.355).
//!
//! The side is the larger of the grid's width and height in cells, whatever the resolution.

use std::fmt;
use std::str::FromStr;

use super::DEFAULT_ALPHA;

/// α on maps whose larger side is at most [`SMALL_SIDE`] cells.
pub const SMALL_ALPHA: f64 = 0.2;
/// Up to this larger side (cells) a map takes [`SMALL_ALPHA`].
pub const SMALL_SIDE: u32 = 112;
/// From this larger side (cells) on a map takes [`DEFAULT_ALPHA`].
pub const LARGE_SIDE: u32 = 128;

/// α of [`Alpha::BySize`] for a `width` × `height` grid (cells).
pub fn alpha_for_size(width: u32, height: u32) -> f64 {
    let side = width.max(height);
    if side <= SMALL_SIDE {
        SMALL_ALPHA
    } else if side >= LARGE_SIDE {
        DEFAULT_ALPHA
    } else {
        let t = (side as f64 / SMALL_SIDE as f64).log2()
            / (LARGE_SIDE as f64 / SMALL_SIDE as f64).log2();
        SMALL_ALPHA + t * (DEFAULT_ALPHA - SMALL_ALPHA)
    }
}

/// The planners' choice of α: by map size (`auto`, the default) or one fixed value.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Alpha {
    /// [`alpha_for_size`] of the map planned on.
    #[default]
    BySize,
    /// This α on every map, in [0, 1].
    Fixed(f64),
}

impl Alpha {
    /// The α a search on a `width` × `height` grid (cells) uses.
    pub fn resolve(self, width: u32, height: u32) -> f64 {
        match self {
            Alpha::BySize => alpha_for_size(width, height),
            Alpha::Fixed(a) => a,
        }
    }

    /// A fixed α, checked to lie in [0, 1].
    pub fn fixed(a: f64) -> Result<Self, AlphaError> {
        if a.is_finite() && (0.0..=1.0).contains(&a) {
            Ok(Alpha::Fixed(a))
        } else {
            Err(AlphaError::OutOfRange(a))
        }
    }
}

/// Why an α setting was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AlphaError {
    #[error("alpha must be \"auto\" or a number in [0, 1], got {0:?}")]
    NotANumber(String),
    #[error("alpha must be in [0, 1], got {0}")]
    OutOfRange(f64),
}

impl FromStr for Alpha {
    type Err = AlphaError;

    /// `auto` (any case) or a number in [0, 1].
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        if s.eq_ignore_ascii_case("auto") {
            return Ok(Alpha::BySize);
        }
        let a: f64 = s
            .parse()
            .map_err(|_| AlphaError::NotANumber(s.to_string()))?;
        Alpha::fixed(a)
    }
}

impl fmt::Display for Alpha {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Alpha::BySize => f.write_str("auto"),
            Alpha::Fixed(a) => write!(f, "{a}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn by_size_follows_the_larger_side() {
        assert_eq!(alpha_for_size(32, 32), 0.2);
        assert_eq!(alpha_for_size(64, 64), 0.2);
        assert_eq!(alpha_for_size(112, 100), 0.2);
        assert_eq!(alpha_for_size(1, 1), 0.2);
        assert_eq!(alpha_for_size(128, 128), 0.5);
        assert_eq!(alpha_for_size(760, 760), 0.5);
        assert_eq!(alpha_for_size(4096, 16), 0.5);
        assert_eq!(alpha_for_size(16, 200), 0.5);
        // log-linear in between: 120 cells → 0.2 + 0.3 · log2(120/112) / log2(128/112)
        let a = alpha_for_size(120, 40);
        let want = 0.2 + 0.3 * (120f64 / 112.0).log2() / (128f64 / 112.0).log2();
        assert!((a - want).abs() < 1e-12 && (a - 0.355).abs() < 0.001, "{a}");
        // monotone, and continuous at both ends
        let mut last = 0.0;
        for side in 1..=300 {
            let a = alpha_for_size(side, 1);
            assert!(a >= last && (0.2..=0.5).contains(&a), "side {side}: {a}");
            last = a;
        }
        assert!((alpha_for_size(113, 1) - 0.2) < 0.03);
        assert!((0.5 - alpha_for_size(127, 1)) < 0.03);
    }

    #[test]
    fn parses_auto_and_numbers_and_refuses_the_rest() {
        assert_eq!("auto".parse::<Alpha>(), Ok(Alpha::BySize));
        assert_eq!(" AUTO ".parse::<Alpha>(), Ok(Alpha::BySize));
        assert_eq!("0.3".parse::<Alpha>(), Ok(Alpha::Fixed(0.3)));
        assert_eq!("1".parse::<Alpha>(), Ok(Alpha::Fixed(1.0)));
        assert_eq!("0".parse::<Alpha>(), Ok(Alpha::Fixed(0.0)));
        assert_eq!("1.5".parse::<Alpha>(), Err(AlphaError::OutOfRange(1.5)));
        assert_eq!("-0.1".parse::<Alpha>(), Err(AlphaError::OutOfRange(-0.1)));
        assert!(matches!("NaN".parse::<Alpha>(), Err(AlphaError::OutOfRange(a)) if a.is_nan()));
        assert_eq!(
            "x".parse::<Alpha>(),
            Err(AlphaError::NotANumber("x".into()))
        );
        assert_eq!(
            AlphaError::OutOfRange(1.5).to_string(),
            "alpha must be in [0, 1], got 1.5"
        );
        for a in [Alpha::BySize, Alpha::Fixed(0.35)] {
            assert_eq!(a.to_string().parse::<Alpha>(), Ok(a));
        }
    }

    #[test]
    fn resolve_applies_the_choice() {
        assert_eq!(Alpha::BySize.resolve(32, 32), 0.2);
        assert_eq!(Alpha::BySize.resolve(280, 280), DEFAULT_ALPHA);
        assert_eq!(Alpha::Fixed(0.7).resolve(32, 32), 0.7);
        assert_eq!(Alpha::default(), Alpha::BySize);
    }
}
