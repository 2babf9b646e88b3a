//! The guidance cost grid.
//!
//! Guidance values are multiples of 1/65535 in [1/65535, 1]: every value a model returns is
//! snapped to that grid ([`snap`]), so it travels exactly as one 16-bit integer per cell
//! ([`to_u16`]; [`from_u16`]: step k is k × the f32 nearest to 1/65535, in f32) and a plan computed from guidance received over the network is the
//! plan computed in-process. The step (1.5 × 10⁻⁵) is far below what the models resolve.

/// Number of steps between 0 and 1.
pub const STEPS: u16 = u16::MAX;

/// Smallest guidance value (one step; the guided search needs C > 0).
pub const MIN: f32 = STEP;

/// Largest guidance value.
pub const MAX: f32 = 1.0;

/// The value of one step (f32 nearest to 1/65535).
const STEP: f32 = 1.0 / STEPS as f32;

/// The nearest grid step of `v` (halves round up), clamped to [1, 65535] (NaN gives 1).
#[inline]
pub fn to_u16(v: f32) -> u16 {
    // `max` picks 1 over NaN; the clamped value is in [1, 65535.5), so truncating it gives a
    // step. No branch on the value, and no saturating cast (which does not vectorise on x86-64
    // SSE2: 4.5x slower over a 760 x 760 map).
    let x = (v * STEPS as f32 + 0.5).max(1.0).min(STEPS as f32);
    // SAFETY: `x` is finite and in [1, 65535], which an i32 holds exactly.
    unsafe { x.to_int_unchecked::<i32>() as u16 }
}

/// The value of grid step `k`: `k` times the f32 step (0 gives 0, which is not a valid
/// guidance value). A multiplication, so that decoding a whole map vectorises.
#[inline]
pub fn from_u16(k: u16) -> f32 {
    k as f32 * STEP
}

/// Default guidance of the `wastar` planner: the guided search with the same guidance in every
/// cell, which makes it a weighted A* (keys `α·C·g + (1 − α)·h0` plus a constant), with the
/// learned planners' α and path shortening. It is the baseline the learned guidance must beat.
/// The validation sweep behind the value: `training/eval/wastar_val.txt`.
pub const WASTAR_GUIDANCE: f32 = 0.5;

/// Parses a constant guidance value: a number in (0, 1], snapped to the grid ([`snap`]) so the
/// planners in-process and over the network search with the same value.
pub fn parse_constant(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v > 0.0 && v <= 1.0 => Ok(snap(v)),
        Ok(v) => Err(format!("constant guidance must be in (0, 1], got {v}")),
        Err(e) => Err(format!("constant guidance must be a number in (0, 1]: {e}")),
    }
}

/// `v` snapped to the nearest grid value in [[`MIN`], [`MAX`]].
#[inline]
pub fn snap(v: f32) -> f32 {
    from_u16(to_u16(v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_step_round_trips() {
        assert_eq!(from_u16(STEPS), 1.0);
        for k in 1..=STEPS {
            let v = from_u16(k);
            assert_eq!(to_u16(v), k, "step {k}");
            assert_eq!(snap(v).to_bits(), v.to_bits(), "step {k}");
            assert!(v > 0.0 && v <= 1.0);
        }
    }

    #[test]
    fn to_u16_equals_the_saturating_cast_on_every_kind_of_f32() {
        // A sweep over the f32 bit patterns (NaNs, infinities, subnormals, huge values, both
        // signs) every 4099th, plus the values around each step's halfway point.
        let reference = |v: f32| (v * STEPS as f32 + 0.5).max(1.0).min(STEPS as f32) as u16;
        for bits in (0..=u32::MAX).step_by(4099) {
            let v = f32::from_bits(bits);
            assert_eq!(to_u16(v), reference(v), "bits {bits:#x}");
        }
        for k in 0..STEPS {
            let half = (k as f32 + 0.5) / STEPS as f32;
            for v in [
                half,
                f32::from_bits(half.to_bits() - 1),
                f32::from_bits(half.to_bits() + 1),
            ] {
                assert_eq!(to_u16(v), reference(v), "near step {k}");
            }
        }
    }

    #[test]
    fn snapping_clamps_and_rounds() {
        assert_eq!(snap(0.0), MIN);
        assert_eq!(snap(-3.0), MIN);
        assert_eq!(snap(f32::NAN), MIN);
        assert_eq!(snap(1e-9), MIN);
        assert_eq!(snap(1.0), MAX);
        assert_eq!(snap(7.0), MAX);
        assert_eq!(snap(f32::INFINITY), MAX);
        assert_eq!(snap(f32::NEG_INFINITY), MIN);
        assert_eq!(to_u16(0.5), 32768);
        for v in [2e-5f32, 0.1, 0.3333, 0.5, 0.987654, 1.0 - f32::EPSILON] {
            assert!((snap(v) - v).abs() <= 0.5 / STEPS as f32 + 1e-7, "{v}");
        }
    }

    #[test]
    fn constant_guidance_parses_snapped_and_refuses_out_of_range() {
        assert_eq!(parse_constant("0.5"), Ok(snap(0.5)));
        assert_eq!(parse_constant("1"), Ok(1.0));
        for bad in ["0", "-0.1", "1.01", "NaN", "x"] {
            let e = parse_constant(bad).unwrap_err();
            assert!(e.contains("(0, 1]"), "{bad}: {e}");
        }
    }
}
