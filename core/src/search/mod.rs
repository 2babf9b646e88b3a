//! Grid search: Dijkstra, exact A*, and the guided A* of Neural A* / ViT-A*.
//!
//! # The one search definition
//! This module is the only definition of the search. The planners at run time and the
//! differentiable search used in training (the PyO3 extension under `training/pyext`, which calls
//! [`Searcher::search`] with a [`SearchObserver`]) both run this code, so the two cannot drift.
//!
//! - **Moves.** 8-connected. A straight move has length 1, a diagonal move length √2 (octile
//!   metric, in cells). A move is allowed only onto a free cell; a diagonal move additionally
//!   needs **both** orthogonal cells it passes between to be free (no corner cutting).
//! - **Heuristic.** Octile distance to the goal, computed as
//!   `h0(v) = (max(dx, dy) − min(dx, dy)) + √2 · min(dx, dy)` with `dx = |col − goal.col|`,
//!   `dy = |row − goal.row|` (integers), in `f64` (the Python references compute the same
//!   expression).
//! - **Keys.** With `len(u, v)` the move length and `C` the guidance cost map:
//!   - [`Mode::Dijkstra`]: `g(v) = g(u) + len(u, v)`, `f = g`, `h = 0`.
//!   - [`Mode::AStar`]: `g(v) = g(u) + len(u, v)`, `h = h0(v)`, `f = g + h`. Exactly optimal.
//!   - [`Mode::Jps`]: jump point search over the same grid and keys as A* ([`jps`]): the same
//!     optimal lengths, with `expansions` counting jump points; it reports no observer events.
//!   - In these exact modes g and h are kept as integer counts of straight and diagonal
//!     steps, and a key `a + b·√2` is evaluated once as `a + b * SQRT2` in `f64`: equal lengths
//!     give bit-identical keys, so ties are real ties and the tie-breaking below applies.
//!   - [`Mode::CostmapAStar`], [`Mode::CostmapDijkstra`]: the same moves on a costmap, each
//!     move costing `len(u, v) · (neutral_cost + cost_factor · c(v)) / neutral_cost` (ROS
//!     `global_planner`; the one definition, cells that cannot be entered and the exact integer
//!     sums are in [`step_costs`]). A* uses the octile heuristic, admissible because every step
//!     costs at least its length; both are exactly optimal. g is kept as the exact weight sums
//!     `(A, B)` of the straight and diagonal steps, the keys are `(A + B·√2)`-style sums scaled
//!     once ([`step_costs`]), so equal costs give bit-identical keys. The searched grid must be
//!     the costmap's passable cells ([`StepCosts::passable_grid`]); the search checks it.
//!   - [`Mode::ChebyshevAStar`], [`Mode::ChebyshevDijkstra`]: Neural A*'s cost model, every
//!     one of the 8 moves costs 1 (same moves and corner rule), A*'s heuristic `max(dx, dy)`;
//!     g is the integer number of moves. Exactly optimal under that cost.
//!   - Jump point search applies to the octile binary grid only: its pruning assumes uniform
//!     octile costs, so there is no costmap or Chebyshev JPS.
//!   - [`Mode::CostmapGuided`], [`Mode::CostmapGuidedSteps`]: the guided search below on a
//!     costmap, with the costmap modes' moves, impassable cells and corner rule, each step's
//!     length weighted by the cell entered as in the exact costmap modes:
//!     `g(v) = g(u) + len(u, v) · C(u) · (neutral_cost + cost_factor · c(v)) / neutral_cost`,
//!     `h = (1 − α) · (h0(v) + C(v))`, `f = α · g(v) + h` (keys in units of the costmap modes'
//!     `s`, [`step_costs`]). With `C ≡ 1` the keys are an affine function of the costmap A* keys;
//!     with a constant `C` and `α = 1` it is the costmap Dijkstra (exactly optimal up to the
//!     rounding of near-ties). The reported cost is the path's costmap cost.
//!   - [`Mode::Guided`] (Neural A* semantics in the octile metric, `α` = `alpha`; the planners'
//!     choice of it: [`alpha`]): `g(v) = g(u) + len(u, v) · C(u)`,
//!     `h = (1 − α) · (h0(v) + C(v))`, `f = α · g(v) + h`.
//!     The guidance lowers the cost of moving out of cells it believes are on the path and is
//!     added to the heuristic, as in Neural A*. The step is evaluated as `g(u) + C(u)` for a
//!     straight move and `g(u) + √2 · C(u)` for a diagonal one (f64, C widened from f32).
//!     `C` must lie in (0, 1]; with `C ≡ 1` the keys are an affine function of the A* keys, so
//!     the expansion order equals A*'s up to floating-point rounding of near-ties. It is not
//!     guaranteed optimal. [`Mode::GuidedSteps`] is the same search with `C` given as steps of
//!     the cost grid (`crate::cost`), the form guidance travels in.
//! - **Order.** The open node with the smallest `f` is expanded next; ties go to the smaller `h`
//!   (compared at `f32` precision; in the exact modes the node nearer the goal), then to the
//!   **lowest flat index** (`row * width + col`, image order).
//! - **Updates.** A neighbour is (re)opened when it is not closed and its new `g` is strictly
//!   smaller than its current one. Closed nodes are never re-opened.
//! - **Termination.** The search stops when the goal is selected for expansion (it counts as an
//!   expansion and is in the closed set), when the open set is empty (unreachable), or after
//!   `max_expansions` expansions.
//! - **Path.** Parents are followed from the goal back to the start. The reported `cost` is the
//!   octile length of the path in cells, except in the costmap modes (the path's cost in
//!   neutral-cost cell units) and the Chebyshev modes (its number of moves).

use std::time::{Duration, Instant};

use crate::error::{Endpoint, PlanError, check_on_map};
use crate::geometry::{MOVES, is_diagonal};
use crate::grid::Grid;
use crate::map::{Cell, MAX_CELLS};

pub mod alpha;
pub mod field;
pub mod jps;
mod keys;
mod open;
pub mod step_costs;

pub use alpha::Alpha;
pub use step_costs::StepCosts;

use keys::{
    AStarKeys, ChebyshevKeys, CostmapGuidedKeys, DijkstraKeys, GuidedKeys, KeyRule, RuleSetup,
    Side, WeightedKeys,
};
use open::{Open, entry, entry_f, entry_node};

/// Weight α of `g` in the guided key (Neural A*'s `g_ratio`) of the training searches, and the
/// planners' α on maps of 128 cells a side or more; smaller maps take a greedier one by default
/// ([`Alpha::BySize`]; `--alpha` of the planners fixes one).
pub const DEFAULT_ALPHA: f64 = 0.5;

/// What orders the search (see the module docs for the exact keys).
#[derive(Clone, Copy, Debug)]
pub enum Mode<'a> {
    /// Uniform-cost search: exactly optimal, no heuristic.
    Dijkstra,
    /// A* with the octile heuristic: exactly optimal.
    AStar,
    /// Jump point search ([`jps`]): A*'s optimal lengths, far fewer expansions.
    Jps,
    /// Guided A*: `cost` is the guidance map C, row-major in image order, values in (0, 1].
    Guided { cost: &'a [f32], alpha: f64 },
    /// [`Mode::Guided`] with the guidance as steps of the cost grid (`crate::cost`): the very
    /// same search as `Guided` with `cost[i] = cost::from_u16(steps[i])`, for guidance received
    /// in its wire form (16-bit steps), which is then read once, straight into the searcher's
    /// buffer. Steps are in 1..=65535 (step 0, the value 0, is an error).
    GuidedSteps { steps: &'a [u16], alpha: f64 },
    /// A* on a costmap: `costs` are `costmap_2d` values, row-major in image order, and
    /// `step_costs` the cost model ([`step_costs`]). Exactly optimal under that cost.
    CostmapAStar {
        costs: &'a [u8],
        step_costs: &'a StepCosts,
    },
    /// Uniform-cost search on a costmap (as [`Mode::CostmapAStar`], no heuristic).
    CostmapDijkstra {
        costs: &'a [u8],
        step_costs: &'a StepCosts,
    },
    /// [`Mode::Guided`] on a costmap (module docs): the guidance `cost` and α of `Guided`, the
    /// `costs` and `step_costs` of [`Mode::CostmapAStar`].
    CostmapGuided {
        cost: &'a [f32],
        alpha: f64,
        costs: &'a [u8],
        step_costs: &'a StepCosts,
    },
    /// [`Mode::CostmapGuided`] with the guidance as steps of the cost grid, as
    /// [`Mode::GuidedSteps`].
    CostmapGuidedSteps {
        steps: &'a [u16],
        alpha: f64,
        costs: &'a [u8],
        step_costs: &'a StepCosts,
    },
    /// A* with every move costing 1 and the heuristic `max(dx, dy)`: exactly optimal under
    /// that cost (Neural A*'s cost model).
    ChebyshevAStar,
    /// Uniform-cost search with every move costing 1.
    ChebyshevDijkstra,
}

impl Mode<'_> {
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Dijkstra => "dijkstra",
            Mode::AStar => "astar",
            Mode::Jps => "jps",
            Mode::Guided { .. } | Mode::GuidedSteps { .. } => "guided",
            Mode::CostmapAStar { .. } => "costmap-astar",
            Mode::CostmapDijkstra { .. } => "costmap-dijkstra",
            Mode::CostmapGuided { .. } | Mode::CostmapGuidedSteps { .. } => "costmap-guided",
            Mode::ChebyshevAStar => "chebyshev-astar",
            Mode::ChebyshevDijkstra => "chebyshev-dijkstra",
        }
    }

    /// True for the exactly optimal modes (every mode but the guided ones): their paths are
    /// least-cost paths under their cost model.
    pub fn is_exact(&self) -> bool {
        !matches!(
            self,
            Mode::Guided { .. }
                | Mode::GuidedSteps { .. }
                | Mode::CostmapGuided { .. }
                | Mode::CostmapGuidedSteps { .. }
        )
    }

    /// The costmap and cost model of the costmap modes (`None` in the others).
    pub fn costmap(&self) -> Option<(&[u8], &StepCosts)> {
        match *self {
            Mode::CostmapAStar { costs, step_costs }
            | Mode::CostmapDijkstra { costs, step_costs }
            | Mode::CostmapGuided {
                costs, step_costs, ..
            }
            | Mode::CostmapGuidedSteps {
                costs, step_costs, ..
            } => Some((costs, step_costs)),
            _ => None,
        }
    }

    /// True when the reported cost is the octile length of the path (binary and guided modes);
    /// false for the costmap and Chebyshev modes, whose costs are their own.
    pub fn costs_octile_length(&self) -> bool {
        !matches!(
            self,
            Mode::CostmapAStar { .. }
                | Mode::CostmapDijkstra { .. }
                | Mode::CostmapGuided { .. }
                | Mode::CostmapGuidedSteps { .. }
                | Mode::ChebyshevAStar
                | Mode::ChebyshevDijkstra
        )
    }
}

impl<'a> Mode<'a> {
    /// This mode's search on a costmap: the guided modes become [`Mode::CostmapGuided`] /
    /// [`Mode::CostmapGuidedSteps`] (same guidance and α), A* and Dijkstra the costmap A* and
    /// Dijkstra; a costmap mode takes the new costmap. JPS and the Chebyshev modes have no
    /// costmap form (an error). `costs` are `costmap_2d` values, one a cell in image order, and
    /// the searched grid must be their passable cells ([`StepCosts::passable_grid`]).
    pub fn on_costmap(
        self,
        costs: &'a [u8],
        step_costs: &'a StepCosts,
    ) -> Result<Mode<'a>, PlanError> {
        Ok(match self {
            Mode::Guided { cost, alpha } | Mode::CostmapGuided { cost, alpha, .. } => {
                Mode::CostmapGuided {
                    cost,
                    alpha,
                    costs,
                    step_costs,
                }
            }
            Mode::GuidedSteps { steps, alpha } | Mode::CostmapGuidedSteps { steps, alpha, .. } => {
                Mode::CostmapGuidedSteps {
                    steps,
                    alpha,
                    costs,
                    step_costs,
                }
            }
            Mode::AStar | Mode::CostmapAStar { .. } => Mode::CostmapAStar { costs, step_costs },
            Mode::Dijkstra | Mode::CostmapDijkstra { .. } => {
                Mode::CostmapDijkstra { costs, step_costs }
            }
            Mode::Jps | Mode::ChebyshevAStar | Mode::ChebyshevDijkstra => {
                return Err(PlanError::BadParameter(format!(
                    "the {} search has no costmap form (jump point search and the Chebyshev model need uniform step costs)",
                    self.name()
                )));
            }
        })
    }
}

/// Limits of one search.
#[derive(Clone, Copy, Debug, Default)]
pub struct SearchParams {
    /// Stop after this many expansions (training caps the search at a fraction of H·W).
    /// `None`: no limit.
    pub max_expansions: Option<usize>,
}

/// Events of a search, in the order they happen. Used by the training extension to compute the
/// straight-through gradient in closed form. Node ids are flat image-order indices.
pub trait SearchObserver {
    /// `node` entered the open set with key `f`.
    fn opened(&mut self, _node: u32, _f: f64) {}
    /// `node`, already open, got the smaller key `new_f` (was `old_f`).
    fn updated(&mut self, _node: u32, _old_f: f64, _new_f: f64) {}
    /// `node` was selected (it had the smallest key `f`), left the open set and was closed.
    fn closed(&mut self, _node: u32, _f: f64) {}
}

/// An observer that ignores every event.
pub struct NoObserver;
impl SearchObserver for NoObserver {}

/// What one search did.
#[derive(Clone, Debug, Default)]
pub struct SearchOutput {
    /// True when the goal was reached.
    pub found: bool,
    /// Flat indices from start to goal (empty when not found).
    pub path: Vec<u32>,
    /// Cost of the path (0 when not found): its octile length in cells, or in the costmap and
    /// Chebyshev modes their cost (module docs).
    pub cost: f64,
    /// Number of expanded (closed) nodes, the goal included.
    pub expansions: usize,
    /// Flat indices of the closed nodes in expansion order (the "search area").
    pub closed: Vec<u32>,
    /// Wall time of the search itself (no validation, no set-up of the map).
    pub time: Duration,
    /// Cells the jump scans stepped onto ([`Mode::Jps`]; 0 in the other modes).
    pub scanned: usize,
}

/// Per-node search state, one `u64` word (8 bytes: a cache line holds the states of 8 cells):
///
/// - bits 0..26: diagonal steps of g, bits 26..52: straight steps of g (exact modes; in guided
///   mode these bits are 0 and g lives in `Searcher::guided_g`);
/// - bits 52..55: the move (index into [`MOVES`]) from the parent to the node;
/// - bits 55..64: the tag `generation << 1 | closed`. The node belongs to the current query when
///   the generation matches (the words are not cleared between queries).
///
/// A step count never exceeds the number of cells (g is the length of a path in the search tree),
/// which [`MAX_CELLS`] bounds by 2^26.
type NodeState = u64;

/// Bits of each step count in a [`NodeState`].
const STEP_BITS: u32 = 26;
const _: () = assert!(MAX_CELLS <= 1 << STEP_BITS);
/// The two step counts of a [`NodeState`], the bits of g in the exact modes.
const STEPS: u64 = (1 << (2 * STEP_BITS)) - 1;
/// One straight step, one diagonal step, in the [`STEPS`] bits.
const STRAIGHT_STEP: u64 = 1 << STEP_BITS;
const DIAGONAL_STEP: u64 = 1;
const DIR_SHIFT: u32 = 2 * STEP_BITS;
const TAG_SHIFT: u32 = DIR_SHIFT + 3;
/// Generations run from 1 to this; then every word is cleared and they restart at 1.
const MAX_GENERATION: u32 = (1 << (64 - TAG_SHIFT - 1)) - 1;

/// A reusable search over one grid: holds the grid padded with a blocked border, the allowed
/// moves of every cell (corner rule applied once) and per-query state that is reset lazily
/// with a generation stamp, so repeated queries cost nothing per map cell (the stamp has 8 bits:
/// the states are cleared once every 255 queries).
pub struct Searcher {
    width: u32,
    height: u32,
    /// Padded width (width + 2).
    pw: usize,
    /// Allowed moves per padded cell: bit k set = move k allowed (see [`MOVES`]). 0 for blocked cells.
    moves: Vec<u8>,
    /// The padded grid: 1 free, 0 blocked (the border is blocked).
    free: Vec<u8>,
    offsets: [isize; 8],
    nodes: Vec<NodeState>,
    /// Guided mode: g of each padded cell (valid where the node's tag is current).
    guided_g: Vec<f64>,
    /// Costmap modes: the weight of each padded cell (0 for the border and blocked cells).
    weights: Vec<u32>,
    /// Costmap modes: g of each padded cell as weight sums (valid where the tag is current).
    weighted_g: Vec<(u64, u64)>,
    generation: u32,
    open: Open,
    guidance: Vec<f32>,
    jps: jps::JpsState,
}

impl Searcher {
    /// Prepares a grid for searching: O(cells), done once per map.
    pub fn new(grid: &Grid) -> Self {
        let (w, h) = (grid.width as usize, grid.height as usize);
        let pw = w + 2;
        let ph = h + 2;
        let mut padded = vec![0u8; pw * ph];
        let free = grid.free_cells();
        for r in 0..h {
            padded[(r + 1) * pw + 1..(r + 1) * pw + 1 + w]
                .copy_from_slice(&free[r * w..(r + 1) * w]);
        }
        let offsets: [isize; 8] = MOVES.map(|(dc, dr)| dr as isize * pw as isize + dc as isize);
        let mut moves = vec![0u8; pw * ph];
        for r in 1..=h {
            for c in 1..=w {
                let i = r * pw + c;
                if padded[i] == 0 {
                    continue;
                }
                let mut m = 0u8;
                for (k, &(dc, dr)) in MOVES.iter().enumerate() {
                    let j = (i as isize + offsets[k]) as usize;
                    if padded[j] == 0 {
                        continue;
                    }
                    if is_diagonal(k) {
                        let a = (i as isize + dc as isize) as usize;
                        let b = (i as isize + dr as isize * pw as isize) as usize;
                        if padded[a] == 0 || padded[b] == 0 {
                            continue;
                        }
                    }
                    m |= 1 << k;
                }
                moves[i] = m;
            }
        }
        let n = pw * ph;
        Self {
            width: grid.width,
            height: grid.height,
            pw,
            moves,
            free: padded,
            offsets,
            nodes: vec![0; n],
            guided_g: Vec::new(),
            weights: Vec::new(),
            weighted_g: Vec::new(),
            generation: 0,
            open: Open::default(),
            guidance: Vec::new(),
            jps: jps::JpsState::default(),
        }
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    #[inline(always)]
    fn pad(&self, cell: Cell) -> usize {
        (cell.row as usize + 1) * self.pw + cell.col as usize + 1
    }

    /// True when the cell is on the grid and free.
    pub fn is_free(&self, cell: Cell) -> bool {
        cell.col < self.width && cell.row < self.height && self.free[self.pad(cell)] != 0
    }

    /// An endpoint must be on the grid and free (as [`Grid::check_endpoint`]).
    fn check_endpoint(&self, which: Endpoint, cell: Cell) -> Result<(), PlanError> {
        check_on_map(which, cell, self.width, self.height)?;
        if !self.is_free(cell) {
            return Err(PlanError::Occupied { which, cell });
        }
        Ok(())
    }

    /// Checks start and goal and runs one search. See the module docs for the definition.
    pub fn search<O: SearchObserver>(
        &mut self,
        start: Cell,
        goal: Cell,
        mode: Mode<'_>,
        params: &SearchParams,
        observer: &mut O,
    ) -> Result<SearchOutput, PlanError> {
        self.check_endpoint(Endpoint::Start, start)?;
        self.check_endpoint(Endpoint::Goal, goal)?;
        let alpha = match mode {
            Mode::GuidedSteps { steps, alpha } => {
                self.load_guidance_steps(steps, alpha)?;
                alpha
            }
            Mode::Guided { cost, alpha } => {
                self.load_guidance(cost, alpha)?;
                alpha
            }
            Mode::CostmapGuided {
                cost,
                alpha,
                costs,
                step_costs,
            } => {
                self.load_guidance(cost, alpha)?;
                self.begin_costmap(costs, step_costs)?;
                alpha
            }
            Mode::CostmapGuidedSteps {
                steps,
                alpha,
                costs,
                step_costs,
            } => {
                self.load_guidance_steps(steps, alpha)?;
                self.begin_costmap(costs, step_costs)?;
                alpha
            }
            Mode::CostmapAStar { costs, step_costs }
            | Mode::CostmapDijkstra { costs, step_costs } => {
                self.begin_costmap(costs, step_costs)?;
                1.0
            }
            _ => 1.0,
        };
        let step_costs = mode.costmap().map(|(_, sc)| sc);
        let rule = |goal: Cell| RuleSetup {
            goal: (goal.col as i64 + 1, goal.row as i64 + 1),
            alpha,
            step_costs,
        };
        let (s, g, p, o) = (start, goal, params, observer);
        Ok(match mode {
            Mode::Dijkstra => self.run::<DijkstraKeys, O>(s, g, &rule(g), p, o),
            Mode::AStar => self.run::<AStarKeys, O>(s, g, &rule(g), p, o),
            Mode::Jps => self.jump_point_search(s, g, p),
            Mode::Guided { .. } | Mode::GuidedSteps { .. } => {
                self.run::<GuidedKeys, O>(s, g, &rule(g), p, o)
            }
            Mode::CostmapAStar { .. } => self.run::<WeightedKeys<true>, O>(s, g, &rule(g), p, o),
            Mode::CostmapDijkstra { .. } => {
                self.run::<WeightedKeys<false>, O>(s, g, &rule(g), p, o)
            }
            Mode::CostmapGuided { .. } | Mode::CostmapGuidedSteps { .. } => {
                self.run::<CostmapGuidedKeys, O>(s, g, &rule(g), p, o)
            }
            Mode::ChebyshevAStar => self.run::<ChebyshevKeys<true>, O>(s, g, &rule(g), p, o),
            Mode::ChebyshevDijkstra => self.run::<ChebyshevKeys<false>, O>(s, g, &rule(g), p, o),
        })
    }

    /// What both costmap modes check and lay out first: one cost a cell, the cells that can be
    /// entered exactly the free cells of the searched grid (so the precomputed moves and the
    /// corner rule are the costmap's), and the padded weights.
    fn begin_costmap(&mut self, costs: &[u8], step_costs: &StepCosts) -> Result<(), PlanError> {
        let (w, h) = (self.width as usize, self.height as usize);
        if costs.len() != w * h {
            return Err(PlanError::BadParameter(format!(
                "the costmap has {} cells but the searched grid {w} x {h} has {}",
                costs.len(),
                w * h
            )));
        }
        let pw = self.pw;
        self.weights.clear();
        self.weights.resize(self.free.len(), 0);
        let mut mismatch = false;
        for r in 0..h {
            let row = (r + 1) * pw + 1;
            let dst = &mut self.weights[row..row + w];
            for ((d, &c), &f) in dst
                .iter_mut()
                .zip(&costs[r * w..(r + 1) * w])
                .zip(&self.free[row..row + w])
            {
                *d = step_costs.weight(c);
                mismatch |= (*d != 0) != (f != 0);
            }
        }
        if mismatch {
            let i = (0..w * h)
                .find(|&i| {
                    let p = (i / w + 1) * pw + i % w + 1;
                    (self.weights[p] != 0) != (self.free[p] != 0)
                })
                .expect("a mismatching cell");
            let cell = Cell::new((i % w) as u32, (i / w) as u32);
            return Err(PlanError::BadParameter(format!(
                "the searched grid does not match the costmap at cell {cell}: cost {} is {} but the grid has the cell {}",
                costs[i],
                if step_costs.passable(costs[i]) {
                    "passable"
                } else {
                    "impassable"
                },
                if self.free[(i / w + 1) * pw + i % w + 1] != 0 {
                    "free"
                } else {
                    "blocked"
                },
            )));
        }
        self.weighted_g.resize(self.nodes.len(), (0, 0));
        Ok(())
    }

    /// Checks guidance values and lays them out for a guided search ([`Mode::Guided`]).
    #[inline]
    fn load_guidance(&mut self, cost: &[f32], alpha: f64) -> Result<(), PlanError> {
        self.begin_guided(cost.len(), alpha)?;
        // Every value in (0, 1] (NaN fails both comparisons, ±inf one), checked a block at a
        // time without early exits so that the check vectorises; the first bad value is looked
        // for only when there is one.
        let valid = |v: f32| v > 0.0 && v <= 1.0;
        if !cost
            .chunks(4096)
            .all(|b| b.iter().fold(true, |ok, &v| ok & valid(v)))
            && let Some((index, &value)) = cost.iter().enumerate().find(|(_, v)| !valid(**v))
        {
            return Err(PlanError::GuidanceValue { index, value });
        }
        let w = self.width as usize;
        for (r, dst) in self.guidance_rows().enumerate() {
            dst.copy_from_slice(&cost[r * w..(r + 1) * w]);
        }
        Ok(())
    }

    /// Checks guidance steps and lays out their values for a guided search
    /// ([`Mode::GuidedSteps`]).
    #[inline]
    fn load_guidance_steps(&mut self, steps: &[u16], alpha: f64) -> Result<(), PlanError> {
        self.begin_guided(steps.len(), alpha)?;
        // Steps 1..=65535 are values in (0, 1]; only step 0 is out. Checked as the values are.
        if !steps
            .chunks(4096)
            .all(|b| b.iter().fold(true, |ok, &k| ok & (k != 0)))
            && let Some(index) = steps.iter().position(|&k| k == 0)
        {
            return Err(PlanError::GuidanceValue { index, value: 0.0 });
        }
        let w = self.width as usize;
        for (r, dst) in self.guidance_rows().enumerate() {
            for (d, &k) in dst.iter_mut().zip(&steps[r * w..(r + 1) * w]) {
                *d = crate::cost::from_u16(k);
            }
        }
        Ok(())
    }

    /// What both guided modes check and size first: `len` guidance entries (one a cell), alpha
    /// in [0, 1], and the guided g buffer.
    fn begin_guided(&mut self, len: usize, alpha: f64) -> Result<(), PlanError> {
        let n = self.width as usize * self.height as usize;
        if len != n {
            return Err(PlanError::GuidanceSize {
                expected: n,
                actual: len,
            });
        }
        if !(alpha.is_finite() && (0.0..=1.0).contains(&alpha)) {
            return Err(PlanError::BadParameter(format!(
                "alpha must be in [0, 1], got {alpha}"
            )));
        }
        self.guided_g.resize(self.nodes.len(), 0.0);
        Ok(())
    }

    /// The rows of the padded guidance buffer that hold the map's cells, in image order (one
    /// slice of `width` values per row), for a query's guidance to be laid out in padded
    /// order once. The border (1.0) is never written after the buffer is sized.
    fn guidance_rows(&mut self) -> impl Iterator<Item = &mut [f32]> {
        let pw = self.pw;
        let padded_len = pw * (self.height as usize + 2);
        if self.guidance.len() != padded_len {
            self.guidance.clear();
            self.guidance.resize(padded_len, 1.0);
        }
        let w = self.width as usize;
        self.guidance[pw..pw * (self.height as usize + 1)]
            .chunks_exact_mut(pw)
            .map(move |row| &mut row[1..1 + w])
    }

    /// The search loop under the key rule `K`. Start and goal are free cells.
    fn run<K: KeyRule, O: SearchObserver>(
        &mut self,
        start: Cell,
        goal: Cell,
        setup: &RuleSetup<'_>,
        params: &SearchParams,
        obs: &mut O,
    ) -> SearchOutput {
        let t0 = Instant::now();
        self.generation += 1;
        if self.generation > MAX_GENERATION {
            self.nodes.fill(0);
            self.generation = 1;
        }
        let open_tag = (self.generation as u64) << 1;
        let closed_tag = open_tag | 1;
        let limit = params.max_expansions.unwrap_or(usize::MAX);
        let pw = self.pw;
        let w = self.width as usize;
        let sp = self.pad(start);
        let gp = self.pad(goal);
        let offsets = self.offsets;
        let moves = &self.moves[..];
        let nodes = &mut self.nodes[..];
        let mut side = Side {
            guidance: &self.guidance[..],
            guided_g: &mut self.guided_g[..],
            weights: &self.weights[..],
            weighted_g: &mut self.weighted_g[..],
        };
        let open = &mut self.open;

        let rule = K::new(setup);
        let unpad = |p: usize| -> u32 { ((p / pw - 1) * w + p % pw - 1) as u32 };

        let mut out = SearchOutput::default();
        nodes[sp] = open_tag << TAG_SHIFT;
        K::set_g(&mut side, &mut nodes[sp], sp, K::zero());
        let (f0, h0) = rule.keys(
            &side,
            sp,
            start.col as i64 + 1,
            start.row as i64 + 1,
            K::zero(),
        );
        obs.opened(unpad(sp), f0);
        open.reset(f0);
        open.push(entry(f0, h0, sp as u32), f0);

        while let Some(e) = open.pop(|v| {
            // SAFETY: every index pushed is a valid padded index.
            unsafe { *nodes.get_unchecked(v) >> TAG_SHIFT == closed_tag }
        }) {
            let u = entry_node(e);
            // SAFETY: every index pushed is a valid padded index.
            let su = unsafe { nodes.get_unchecked_mut(u) };
            if *su >> TAG_SHIFT == closed_tag {
                continue;
            }
            *su |= 1 << TAG_SHIFT;
            let gu = K::g(&side, *su, u);
            out.expansions += 1;
            let (uc, ur) = (u % pw, u / pw);
            let flat = ((ur - 1) * w + uc - 1) as u32;
            out.closed.push(flat);
            obs.closed(flat, entry_f(e));
            if u == gp {
                out.found = true;
                break;
            }
            if out.expansions >= limit {
                break;
            }
            let (uc, ur) = (uc as i64, ur as i64);
            let from = K::from(&side, u, gu);
            // SAFETY: u is a valid padded index.
            let mut m = unsafe { *moves.get_unchecked(u) };
            while m != 0 {
                let k = m.trailing_zeros() as usize;
                m &= m - 1;
                // The moves of a cell only lead to free cells inside the padded grid.
                let v = (u as isize + offsets[k]) as usize;
                // SAFETY: v is a valid padded index (see above).
                let sv = unsafe { nodes.get_unchecked_mut(v) };
                let tag = *sv >> TAG_SHIFT;
                if tag == closed_tag {
                    continue;
                }
                // The exact modes keep integer counts or sums, so equal path costs give
                // bit-identical keys; the guided mode accumulates floats.
                let gv = K::step(&side, from, v, k);
                let fresh = tag != open_tag;
                // g of the node before this update, when it is open.
                let old_g = if fresh {
                    K::zero()
                } else {
                    K::g(&side, *sv, v)
                };
                if !fresh && !K::better(gv, old_g) {
                    continue;
                }
                *sv = open_tag << TAG_SHIFT | (k as u64) << DIR_SHIFT;
                K::set_g(&mut side, sv, v, gv);
                let (dc, dr) = MOVES[k];
                let (vc, vr) = (uc + dc as i64, ur + dr as i64);
                let (f, h) = rule.keys(&side, v, vc, vr, gv);
                if fresh {
                    obs.opened(unpad(v), f);
                } else {
                    let (old_f, _) = rule.keys(&side, v, vc, vr, old_g);
                    obs.updated(unpad(v), old_f, f);
                }
                open.push(entry(f, h, v as u32), f);
            }
        }

        if out.found {
            let mut p = gp;
            let mut path = vec![unpad(p)];
            while p != sp {
                let k = (nodes[p] >> DIR_SHIFT) as usize & 7;
                p = (p as isize - offsets[k]) as usize;
                path.push(unpad(p));
            }
            path.reverse();
            out.cost = rule.cost(&side, self.width, &path, K::g(&side, nodes[gp], gp));
            out.path = path;
        }
        out.time = t0.elapsed();
        out
    }
}

/// One search on a grid (prepares a [`Searcher`]; use one directly for repeated queries).
pub fn search(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    mode: Mode<'_>,
    params: &SearchParams,
) -> Result<SearchOutput, PlanError> {
    Searcher::new(grid).search(start, goal, mode, params, &mut NoObserver)
}

#[cfg(test)]
mod tests;
