//! The planners the CLI offers, behind one interface: classic searches (A*, Dijkstra) and the
//! learned ones (a guidance model followed by the guided search).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;

use vitastar_core::plan::{self, PathPlan, PlanOptions};
use vitastar_core::search::{Alpha, Mode};
use vitastar_core::{Cell, Endpoint, Grid, PlanError, PlanningMap, Pose2, Searcher};
use vitastar_proto::Planner;
use vitastar_svc::args::{SearchArgs, planner_parser};

/// A source of guidance cost maps (a learned model).
pub trait GuidanceSource {
    /// Guidance for a query: `width * height` values in (0, 1], image order.
    fn infer(&self, grid: &Grid, start: Cell, goal: Cell) -> anyhow::Result<Vec<f32>>;
}

/// The wastar planner's guidance: the same value in every cell (no model).
struct ConstantGuidance(f32);

impl GuidanceSource for ConstantGuidance {
    fn infer(&self, grid: &Grid, _start: Cell, _goal: Cell) -> anyhow::Result<Vec<f32>> {
        Ok(vec![self.0; grid.len()])
    }
}

/// The default model file of a learned planner, relative to the repository's `models/` folder.
pub fn default_model_path(kind: Planner) -> Option<PathBuf> {
    let file = match kind {
        Planner::Vit => "vit.onnx",
        Planner::Cnn => "cnn.onnx",
        Planner::Astar | Planner::Dijkstra | Planner::Jps | Planner::Wastar => return None,
    };
    Some(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../models")
            .join(file),
    )
}

/// The planner flags of `plan` and `bench`: which planners, their models, and how they search.
#[derive(clap::Args, Clone, Debug)]
pub struct PlannerArgs {
    /// Planners to run, comma-separated (`plan` reports each and draws them side by side with
    /// --png; `bench` compares them).
    #[arg(long, value_parser = planner_parser(), value_delimiter = ',', default_value = "astar")]
    pub planner: Vec<Planner>,
    /// Guidance model file (ONNX) for vit/cnn. Default: models/vit.onnx or models/cnn.onnx.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    #[command(flatten)]
    pub guidance: GuidanceArgs,
    #[command(flatten)]
    pub search: SearchArgs,
}

impl PlannerArgs {
    /// Every planner of `--planner`, loaded.
    pub fn load(&self) -> anyhow::Result<Vec<LoadedPlanner>> {
        self.planner
            .iter()
            .map(|&kind| LoadedPlanner::load(kind, self))
            .collect()
    }
}

/// Options of the learned planners' inference.
#[derive(clap::Args, Clone, Debug)]
pub struct GuidanceArgs {
    /// Threads for the guidance inference (tract's matrix kernels); 1 runs on the calling thread.
    #[arg(
        long,
        default_value_t = 1,
        value_name = "N",
        env = "VITASTAR_INFERENCE_THREADS"
    )]
    pub inference_threads: usize,
    /// When the guidance model cannot be loaded or run (missing or mismatched file, map over the
    /// model's size bound, NaN output), plan with plain A* instead of failing; the JSON output
    /// then carries `"fallback"` with the reason. Off by default: such errors exit with code 1.
    #[arg(long)]
    pub fallback_astar: bool,
}

impl GuidanceSource for vitastar_guidance::GuidanceModel {
    fn infer(&self, grid: &Grid, start: Cell, goal: Cell) -> anyhow::Result<Vec<f32>> {
        Ok(vitastar_guidance::GuidanceModel::infer(
            self, grid, start, goal,
        )?)
    }
}

/// Loads the guidance model of a learned planner and checks that it is of the planner's kind.
fn load_guidance(
    kind: Planner,
    model: Option<&Path>,
    args: &GuidanceArgs,
) -> anyhow::Result<Box<dyn GuidanceSource>> {
    let path = model
        .map(Path::to_path_buf)
        .or_else(|| default_model_path(kind))
        .unwrap_or_default();
    let opts = vitastar_guidance::GuidanceOptions {
        threads: args.inference_threads,
        ..Default::default()
    };
    let m = vitastar_guidance::GuidanceModel::load(&path, &opts)
        .with_context(|| format!("loading the {} guidance model {}", kind, path.display()))?;
    if m.kind() != kind.as_str() {
        anyhow::bail!(
            "model {} is a {:?} model, the {kind} planner needs a {:?} one",
            path.display(),
            m.kind(),
            kind.as_str()
        );
    }
    Ok(Box::new(m))
}

/// A planner with its guidance model loaded (learned planners) and its α.
pub struct LoadedPlanner {
    pub kind: Planner,
    guidance: Option<Box<dyn GuidanceSource>>,
    /// Fall back to plain A* when the guidance fails (`--fallback-astar`).
    fallback: bool,
    /// Why the model could not be loaded, when the planner fell back at load time.
    load_error: Option<String>,
    /// Weight of g in the guided key (`--alpha`).
    alpha: Alpha,
}

/// The result of one query.
pub struct Outcome {
    pub plan: PathPlan,
    /// Time of the guidance inference in milliseconds (0 for classic planners).
    pub inference_ms: f64,
    /// Inference plus search, milliseconds.
    pub total_ms: f64,
    /// The guidance map used, if any.
    pub guidance: Option<Vec<f32>>,
    /// Why a learned planner fell back to plain A* (`--fallback-astar`), if it did.
    pub fallback: Option<String>,
    /// The α of the guided search (`--alpha` resolved for the map); `None` when no guided
    /// search ran.
    pub alpha: Option<f64>,
}

/// Why a query failed: a planning failure (exit code 3) or anything else (exit code 1).
pub enum QueryError {
    Plan(PlanError),
    Other(anyhow::Error),
}

impl std::fmt::Display for QueryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            QueryError::Plan(e) => write!(f, "{e}"),
            QueryError::Other(e) => write!(f, "{e:#}"),
        }
    }
}

impl LoadedPlanner {
    /// Prepares a planner; learned planners load their model (`--model` or the default file)
    /// with the inference options of `args`.
    pub fn load(kind: Planner, args: &PlannerArgs) -> anyhow::Result<Self> {
        let (mut guidance, mut load_error) = (None, None);
        let fallback = args.guidance.fallback_astar;
        if kind == Planner::Wastar {
            guidance = Some(Box::new(ConstantGuidance(args.search.wastar_guidance)) as Box<_>);
        } else if kind.is_guided() {
            match load_guidance(kind, args.model.as_deref(), &args.guidance) {
                Ok(g) => guidance = Some(g),
                Err(e) if fallback => {
                    tracing::warn!("{e:#}; planning with plain A* instead (--fallback-astar)");
                    load_error = Some(format!("{e:#}"));
                }
                Err(e) => return Err(e),
            }
        }
        Ok(Self {
            kind,
            guidance,
            fallback,
            load_error,
            alpha: args.search.alpha,
        })
    }

    /// Plans one query between two cells (`goal_pose` as in [`plan::plan_cells`]).
    pub fn plan(
        &self,
        map: &PlanningMap,
        searcher: &mut Searcher,
        start: Cell,
        goal: Cell,
        goal_pose: Option<Pose2>,
        opts: &PlanOptions,
    ) -> Result<Outcome, QueryError> {
        let t0 = Instant::now();
        let mut fallback = self.load_error.clone();
        let (guidance, inference_ms) = match &self.guidance {
            Some(model) => {
                // Check the start before the inference: a blocked start costs no model run.
                map.grid
                    .check_endpoint(Endpoint::Start, start)
                    .map_err(QueryError::Plan)?;
                let (goal_cell, _) =
                    plan::resolve_goal(map, goal, opts.tolerance_m).map_err(QueryError::Plan)?;
                let t = Instant::now();
                match model.infer(&map.grid, start, goal_cell) {
                    Ok(g) => (Some(g), t.elapsed().as_secs_f64() * 1e3),
                    Err(e) if self.fallback => {
                        tracing::warn!(
                            "{} guidance failed: {e:#}; planning with plain A* instead (--fallback-astar)",
                            self.kind
                        );
                        fallback = Some(format!("{e:#}"));
                        (None, t.elapsed().as_secs_f64() * 1e3)
                    }
                    Err(e) => return Err(QueryError::Other(e)),
                }
            }
            None => (None, 0.0),
        };
        let alpha = guidance
            .as_ref()
            .map(|_| self.alpha.resolve(map.grid.width, map.grid.height));
        let mode = match (&guidance, alpha) {
            (Some(g), Some(alpha)) => Mode::Guided { cost: g, alpha },
            _ => vitastar_proto::convert::exact_mode(self.kind),
        };
        let plan = plan::plan_cells(map, searcher, start, goal, goal_pose, mode, opts)
            .map_err(QueryError::Plan)?;
        let total_ms = if self.guidance.is_some() {
            t0.elapsed().as_secs_f64() * 1e3
        } else {
            (plan.search_time + plan.shorten_time).as_secs_f64() * 1e3
        };
        Ok(Outcome {
            plan,
            inference_ms,
            total_ms,
            guidance,
            fallback,
            alpha,
        })
    }
}
