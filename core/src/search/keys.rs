//! The key rules of the search modes as types: each says how `g` is kept and grown by a move,
//! and how the open set orders a node (its key `f` and tie-breaker `h`, defined in [`super`]).
//! The search loop is generic over them, so each mode is compiled into its own loop with no
//! run-time branch.

use super::{STEP_BITS, STEPS, STRAIGHT_STEP};
use crate::geometry::{Steps, octile_steps, steps_len};
use crate::path::path_cost;

use super::step_costs::{StepCosts, chebyshev_cost};

/// The buffers of a search beside the node states, padded like them: the rules that keep `g`
/// outside the node state (guided, costmap) read and write theirs here.
pub(super) struct Side<'s> {
    /// Guidance C of each padded cell (guided rules).
    pub guidance: &'s [f32],
    /// g of each padded cell (guided rules).
    pub guided_g: &'s mut [f64],
    /// Weight W(c) of each padded cell (costmap rules; [`super::step_costs`]).
    pub weights: &'s [u32],
    /// g of each padded cell as weight sums `(A, B)` (costmap rules).
    pub weighted_g: &'s mut [Steps],
}

/// What a key rule is made from: the goal (padded column, row), the guided rules' α and the
/// costmap rules' cost model.
pub(super) struct RuleSetup<'a> {
    pub goal: (i64, i64),
    pub alpha: f64,
    pub step_costs: Option<&'a StepCosts>,
}

/// How a search mode keeps `g` and orders its open set.
pub(super) trait KeyRule {
    /// `g` of a node.
    type G: Copy;
    /// What the expansion of a node hands to each of its moves.
    type From: Copy;

    fn new(setup: &RuleSetup<'_>) -> Self;

    /// `g` of the start.
    fn zero() -> Self::G;

    /// `g` of the current node at padded index `p` with state word `state`.
    fn g(side: &Side<'_>, state: u64, p: usize) -> Self::G;

    /// Stores `g` of the node at `p` whose state word `state` has just been set (g bits 0).
    fn set_g(side: &mut Side<'_>, state: &mut u64, p: usize, g: Self::G);

    /// What the moves out of node `u`, of `g` = `gu`, start from.
    fn from(side: &Side<'_>, u: usize, gu: Self::G) -> Self::From;

    /// `g` of the padded cell `v` reached by move `k` from `from`.
    fn step(side: &Side<'_>, from: Self::From, v: usize, k: usize) -> Self::G;

    /// True when `new` is strictly smaller than `old`.
    fn better(new: Self::G, old: Self::G) -> bool;

    /// Keys `(f, h)` of the node at padded index `p`, column `c`, row `r` with `g`.
    fn keys(&self, side: &Side<'_>, p: usize, c: i64, r: i64, g: Self::G) -> (f64, f64);

    /// The reported cost of the found path (flat indices on a grid `width` wide) whose goal has
    /// `g` = `g_goal`.
    fn cost(&self, side: &Side<'_>, width: u32, path: &[u32], g_goal: Self::G) -> f64;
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

/// `g` of the guided rules: an `f64` per cell in the side's `guided_g` buffer.
macro_rules! guided_buffer_g {
    () => {
        type G = f64;

        #[inline(always)]
        fn zero() -> f64 {
            0.0
        }

        #[inline(always)]
        fn g(side: &Side<'_>, _state: u64, p: usize) -> f64 {
            // SAFETY: the search passes only valid padded indices; the buffer is sized before
            // every guided search.
            unsafe { *side.guided_g.get_unchecked(p) }
        }

        #[inline(always)]
        fn set_g(side: &mut Side<'_>, _state: &mut u64, p: usize, g: f64) {
            // SAFETY: as in `g`.
            unsafe { *side.guided_g.get_unchecked_mut(p) = g };
        }
    };
}

/// `g` kept in the node state (`state & STEPS`), handed on unchanged to the successors: the
/// storage of the binary exact rules and of the Chebyshev rules.
macro_rules! packed_state_g {
    () => {
        type G = u64;
        type From = u64;

        #[inline(always)]
        fn zero() -> u64 {
            0
        }

        #[inline(always)]
        fn g(_side: &Side<'_>, state: u64, _p: usize) -> u64 {
            state & STEPS
        }

        #[inline(always)]
        fn set_g(_side: &mut Side<'_>, state: &mut u64, _p: usize, g: u64) {
            *state |= g;
        }

        #[inline(always)]
        fn from(_side: &Side<'_>, _u: usize, gu: u64) -> u64 {
            gu
        }
    };
}

/// `g` of the binary exact rules: step counts packed in the node state.
macro_rules! packed_steps_g {
    () => {
        packed_state_g!();

        #[inline(always)]
        fn step(_side: &Side<'_>, gu: u64, _v: usize, k: usize) -> u64 {
            if crate::geometry::is_diagonal(k) {
                gu + super::DIAGONAL_STEP
            } else {
                gu + STRAIGHT_STEP
            }
        }

        #[inline(always)]
        fn better(new: u64, old: u64) -> bool {
            packed_len(new) < packed_len(old)
        }

        fn cost(&self, _side: &Side<'_>, width: u32, path: &[u32], _g_goal: u64) -> f64 {
            path_cost(width, path)
        }
    };
}

/// Dijkstra: `f = g`, `h = 0`.
pub(super) struct DijkstraKeys;

impl KeyRule for DijkstraKeys {
    packed_steps_g!();

    fn new(_setup: &RuleSetup<'_>) -> Self {
        DijkstraKeys
    }

    #[inline(always)]
    fn keys(&self, _side: &Side<'_>, _p: usize, _c: i64, _r: i64, g: u64) -> (f64, f64) {
        (packed_len(g), 0.0)
    }
}

/// A*: `h = h0`, `f = g + h`, both evaluated from exact step counts.
pub(super) struct AStarKeys {
    goal: (i64, i64),
}

impl KeyRule for AStarKeys {
    packed_steps_g!();

    fn new(setup: &RuleSetup<'_>) -> Self {
        AStarKeys { goal: setup.goal }
    }

    #[inline(always)]
    fn keys(&self, _side: &Side<'_>, _p: usize, c: i64, r: i64, g: u64) -> (f64, f64) {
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
    /// g and C of the expanded node.
    type From = (f64, f64);

    fn new(setup: &RuleSetup<'_>) -> Self {
        GuidedKeys {
            goal: setup.goal,
            alpha: setup.alpha,
            one_m_alpha: 1.0 - setup.alpha,
        }
    }

    guided_buffer_g!();

    #[inline(always)]
    fn from(side: &Side<'_>, u: usize, gu: f64) -> (f64, f64) {
        // SAFETY: as in `g`; the guidance buffer is padded too.
        (gu, unsafe { *side.guidance.get_unchecked(u) } as f64)
    }

    #[inline(always)]
    fn step(_side: &Side<'_>, (gu, cu): (f64, f64), _v: usize, k: usize) -> f64 {
        gu + if crate::geometry::is_diagonal(k) {
            crate::geometry::SQRT2 * cu
        } else {
            cu
        }
    }

    #[inline(always)]
    fn better(new: f64, old: f64) -> bool {
        new < old
    }

    #[inline(always)]
    fn keys(&self, side: &Side<'_>, p: usize, c: i64, r: i64, g: f64) -> (f64, f64) {
        let h0 = steps_len(heuristic_steps(c, r, self.goal));
        // SAFETY: the search passes only valid padded indices, and the guidance buffer is
        // padded (sized before every guided search).
        let cv = unsafe { *side.guidance.get_unchecked(p) } as f64;
        let h = self.one_m_alpha * (h0 + cv);
        (self.alpha * g + h, h)
    }

    fn cost(&self, _side: &Side<'_>, width: u32, path: &[u32], _g_goal: f64) -> f64 {
        path_cost(width, path)
    }
}

/// `s = max(1, (max W / W(0) + 1) / 2)`, in cells of cost: the costmap rules count their keys in
/// units of `s`, so that a push exceeds the key being expanded by a few units at most, as in the
/// binary modes (the reach of the open set's bucket ring).
fn key_unit(step_costs: &StepCosts) -> f64 {
    ((step_costs.max_weight() as f64 / step_costs.unit() as f64 + 1.0) / 2.0).max(1.0)
}

/// The costmap rules' keys (module docs of [`super`]): `g` as the weight sums `(A, B)`, keys
/// `(A + hA + (B + hB)·√2) · scale` with `(hA, hB)` the octile step counts to the goal times
/// `W(0)` (A*; 0 for Dijkstra), and `scale = 1 / (W(0) · s)`: keys are costs in units of `s`
/// cells ([`key_unit`]), so that a push exceeds the key being expanded by at most 2√2 units.
pub(super) struct WeightedKeys<const HEURISTIC: bool> {
    goal: (i64, i64),
    unit: u64,
    scale: f64,
    step_costs: StepCosts,
}

impl<const HEURISTIC: bool> KeyRule for WeightedKeys<HEURISTIC> {
    type G = Steps;
    type From = Steps;

    fn new(setup: &RuleSetup<'_>) -> Self {
        let step_costs = setup
            .step_costs
            .expect("a costmap search has a cost model")
            .clone();
        let unit = step_costs.unit();
        WeightedKeys {
            goal: setup.goal,
            unit,
            scale: 1.0 / (unit as f64 * key_unit(&step_costs)),
            step_costs,
        }
    }

    #[inline(always)]
    fn zero() -> Steps {
        (0, 0)
    }

    #[inline(always)]
    fn g(side: &Side<'_>, _state: u64, p: usize) -> Steps {
        // SAFETY: the search passes only valid padded indices; the buffer is sized before every
        // costmap search.
        unsafe { *side.weighted_g.get_unchecked(p) }
    }

    #[inline(always)]
    fn set_g(side: &mut Side<'_>, _state: &mut u64, p: usize, g: Steps) {
        // SAFETY: as in `g`.
        unsafe { *side.weighted_g.get_unchecked_mut(p) = g };
    }

    #[inline(always)]
    fn from(_side: &Side<'_>, _u: usize, gu: Steps) -> Steps {
        gu
    }

    #[inline(always)]
    fn step(side: &Side<'_>, gu: Steps, v: usize, k: usize) -> Steps {
        // SAFETY: as in `g`; the weights buffer is padded too.
        let w = unsafe { *side.weights.get_unchecked(v) };
        StepCosts::add_step(gu, k, u64::from(w))
    }

    #[inline(always)]
    fn better(new: Steps, old: Steps) -> bool {
        steps_len(new) < steps_len(old)
    }

    #[inline(always)]
    fn keys(&self, _side: &Side<'_>, _p: usize, c: i64, r: i64, (a, b): Steps) -> (f64, f64) {
        if HEURISTIC {
            let (hs, hd) = heuristic_steps(c, r, self.goal);
            let (ha, hb) = (hs * self.unit, hd * self.unit);
            (
                steps_len((a + ha, b + hb)) * self.scale,
                steps_len((ha, hb)) * self.scale,
            )
        } else {
            (steps_len((a, b)) * self.scale, 0.0)
        }
    }

    fn cost(&self, _side: &Side<'_>, _width: u32, _path: &[u32], g_goal: Steps) -> f64 {
        self.step_costs.cost_of(g_goal)
    }
}

/// The Chebyshev rules' keys: `g` the number of moves (packed in the node state), `h` =
/// `max(dx, dy)` (A*; 0 for Dijkstra), `f = g + h`: integers, exact in `f64`.
pub(super) struct ChebyshevKeys<const HEURISTIC: bool> {
    goal: (i64, i64),
}

impl<const HEURISTIC: bool> KeyRule for ChebyshevKeys<HEURISTIC> {
    packed_state_g!();

    fn new(setup: &RuleSetup<'_>) -> Self {
        ChebyshevKeys { goal: setup.goal }
    }

    #[inline(always)]
    fn step(_side: &Side<'_>, gu: u64, _v: usize, _k: usize) -> u64 {
        gu + 1
    }

    #[inline(always)]
    fn better(new: u64, old: u64) -> bool {
        new < old
    }

    #[inline(always)]
    fn keys(&self, _side: &Side<'_>, _p: usize, c: i64, r: i64, g: u64) -> (f64, f64) {
        let h = if HEURISTIC {
            (c - self.goal.0)
                .unsigned_abs()
                .max((r - self.goal.1).unsigned_abs())
        } else {
            0
        };
        ((g + h) as f64, h as f64)
    }

    fn cost(&self, _side: &Side<'_>, _width: u32, path: &[u32], _g_goal: u64) -> f64 {
        chebyshev_cost(path)
    }
}

/// Guided A* on a costmap (module docs of [`super`]): `g(v) = g(u) + len(u, v) · C(u) · W(c(v)) /
/// W(0)`, `h = (1 − α)·(h0(v) + C(v))`, `f = α·g + h`, both keys divided by `s` ([`key_unit`]:
/// the guided keys spread with the step costs as the exact costmap keys do). g is kept in weight
/// units (`W(0) · g`, the division folded into α), and the expansion hands its moves `g(u)` and
/// `C(u)` for a straight move, `√2 · C(u)` for a diagonal one, so a step is one multiply-add
/// with the weight of the cell entered.
pub(super) struct CostmapGuidedKeys {
    goal: (i64, i64),
    /// α / (s · W(0)) (g is in weight units) and (1 − α) / s.
    alpha: f64,
    one_m_alpha: f64,
    step_costs: StepCosts,
}

impl KeyRule for CostmapGuidedKeys {
    /// g of the expanded node, and its straight and diagonal step factors.
    type From = (f64, f64, f64);

    fn new(setup: &RuleSetup<'_>) -> Self {
        let step_costs = setup
            .step_costs
            .expect("a costmap search has a cost model")
            .clone();
        let s = key_unit(&step_costs);
        CostmapGuidedKeys {
            goal: setup.goal,
            alpha: setup.alpha / (s * step_costs.unit() as f64),
            one_m_alpha: (1.0 - setup.alpha) / s,
            step_costs,
        }
    }

    guided_buffer_g!();

    #[inline(always)]
    fn from(side: &Side<'_>, u: usize, gu: f64) -> (f64, f64, f64) {
        // SAFETY: as in `g`; the guidance buffer is padded too.
        let c = unsafe { *side.guidance.get_unchecked(u) } as f64;
        (gu, c, crate::geometry::SQRT2 * c)
    }

    #[inline(always)]
    fn step(side: &Side<'_>, (gu, a, b): (f64, f64, f64), v: usize, k: usize) -> f64 {
        // SAFETY: as in `g`; the weights buffer is padded too.
        let w = unsafe { *side.weights.get_unchecked(v) } as f64;
        gu + if crate::geometry::is_diagonal(k) {
            b
        } else {
            a
        } * w
    }

    #[inline(always)]
    fn better(new: f64, old: f64) -> bool {
        new < old
    }

    #[inline(always)]
    fn keys(&self, side: &Side<'_>, p: usize, c: i64, r: i64, g: f64) -> (f64, f64) {
        let h0 = steps_len(heuristic_steps(c, r, self.goal));
        // SAFETY: as in `GuidedKeys::keys`.
        let cv = unsafe { *side.guidance.get_unchecked(p) } as f64;
        let h = self.one_m_alpha * (h0 + cv);
        (self.alpha * g + h, h)
    }

    fn cost(&self, side: &Side<'_>, width: u32, path: &[u32], _g_goal: f64) -> f64 {
        let pw = width as usize + 2;
        let w = width as usize;
        let mut sums = (0u64, 0u64);
        for p in path.windows(2) {
            let b = p[1] as usize;
            let weight = u64::from(side.weights[(b / w + 1) * pw + b % w + 1]);
            let (s, d) = crate::geometry::step_between(width, p[0], p[1]);
            sums = (sums.0 + s * weight, sums.1 + d * weight);
        }
        self.step_costs.cost_of(sums)
    }
}
