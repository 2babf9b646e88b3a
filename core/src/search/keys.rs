//! The key rules of the three search modes as types: each says how the open set orders a node
//! (its key `f` and tie-breaker `h`, defined in [`super`]) and how `g` is kept. The search loop
//! is generic over them, so each mode is compiled into its own loop with no run-time branch.

use super::{STEP_BITS, STRAIGHT_STEP};
use crate::geometry::{octile_steps, steps_len};

/// How a search mode orders its open set.
pub(super) trait KeyRule {
    /// True when `g` is an `f64` accumulated from the guidance (kept beside the node states);
    /// false when it is the exact step counts packed in the node state.
    const GUIDED: bool;

    /// The rule for a search towards the padded cell `goal` (column, row) with the weight
    /// `alpha` (guided rule only).
    fn new(goal: (i64, i64), alpha: f64) -> Self;

    /// Keys `(f, h)` of the node at padded index `p`, column `c`, row `r` with `g` (step counts
    /// in the exact rules, the bits of an `f64` in the guided one); `guidance` is the padded
    /// guidance map, read by the guided rule only.
    fn keys(&self, guidance: &[f32], p: usize, c: i64, r: i64, g: u64) -> (f64, f64);
}

/// The exact length of step counts packed as in a node state (straight steps in the high
/// [`STEP_BITS`], diagonal steps in the low ones).
#[inline(always)]
pub(super) fn packed_len(g: u64) -> f64 {
    steps_len(unpack(g))
}

#[inline(always)]
fn unpack(g: u64) -> (u64, u64) {
    (g >> STEP_BITS, g & (STRAIGHT_STEP - 1))
}

/// The octile heuristic from padded `(c, r)` to the goal, as step counts.
#[inline(always)]
fn heuristic_steps(c: i64, r: i64, (gc, gr): (i64, i64)) -> (u64, u64) {
    octile_steps((c - gc).unsigned_abs(), (r - gr).unsigned_abs())
}

/// Dijkstra: `f = g`, `h = 0`.
pub(super) struct DijkstraKeys;

impl KeyRule for DijkstraKeys {
    const GUIDED: bool = false;

    fn new(_goal: (i64, i64), _alpha: f64) -> Self {
        DijkstraKeys
    }

    #[inline(always)]
    fn keys(&self, _guidance: &[f32], _p: usize, _c: i64, _r: i64, g: u64) -> (f64, f64) {
        (packed_len(g), 0.0)
    }
}

/// A*: `h = h0`, `f = g + h`, both evaluated from exact step counts.
pub(super) struct AStarKeys {
    goal: (i64, i64),
}

impl KeyRule for AStarKeys {
    const GUIDED: bool = false;

    fn new(goal: (i64, i64), _alpha: f64) -> Self {
        AStarKeys { goal }
    }

    #[inline(always)]
    fn keys(&self, _guidance: &[f32], _p: usize, c: i64, r: i64, g: u64) -> (f64, f64) {
        let (hs, hd) = heuristic_steps(c, r, self.goal);
        let (a, b) = unpack(g);
        (steps_len((a + hs, b + hd)), steps_len((hs, hd)))
    }
}

/// Guided A*: `h = (1 − α)·(h0 + C)`, `f = α·g + h`.
pub(super) struct GuidedKeys {
    goal: (i64, i64),
    alpha: f64,
    one_m_alpha: f64,
}

impl KeyRule for GuidedKeys {
    const GUIDED: bool = true;

    fn new(goal: (i64, i64), alpha: f64) -> Self {
        GuidedKeys {
            goal,
            alpha,
            one_m_alpha: 1.0 - alpha,
        }
    }

    #[inline(always)]
    fn keys(&self, guidance: &[f32], p: usize, c: i64, r: i64, g: u64) -> (f64, f64) {
        let h0 = steps_len(heuristic_steps(c, r, self.goal));
        // SAFETY: the search passes only valid padded indices, and the guidance buffer is
        // padded (sized before every guided search).
        let cv = unsafe { *guidance.get_unchecked(p) } as f64;
        let h = self.one_m_alpha * (h0 + cv);
        (self.alpha * f64::from_bits(g) + h, h)
    }
}
