//! The planners the CLI offers, behind one interface: classic searches (A*, Dijkstra) and the
//! learned ones (a guidance model followed by the guided search).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;

use vitastar_core::costmap::{Costmap, InflationParams};
use vitastar_core::plan::{self, PathPlan, PlanOptions};
use vitastar_core::search::step_costs::{DEFAULT_COST_FACTOR, DEFAULT_NEUTRAL_COST};
use vitastar_core::search::{Alpha, Mode, StepCosts};
use vitastar_core::{Cell, Endpoint, Grid, PlanError, PlanningMap, Pose2, Searcher};
use vitastar_proto::Planner;
use vitastar_svc::args::{GridArgs, SearchArgs, planner_parser};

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
    #[command(flatten)]
    pub cost: CostArgs,
}

/// What a move costs: `--cost-model`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum CostModelArg {
    /// Binary grid, octile step lengths (obstacles grown by --inflation-radius).
    Binary,
    /// ROS costmap: lethal cells inflated by the radii, step costs of ROS global_planner.
    Costmap,
    /// Binary grid, every one of the 8 moves costs 1 (Neural A*'s cost model).
    Chebyshev,
}

/// A robot profile of `deploy/robots/` (`--robot-profile`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotProfile {
    Spot,
    Go1,
}

impl RobotProfile {
    /// The robot's name in `deploy/robots/`.
    fn name(self) -> &'static str {
        match self {
            RobotProfile::Spot => "spot",
            RobotProfile::Go1 => "go1",
        }
    }

    /// The shipped profile's costmap parameters (`vitastar_svc::robots::costmap_params`, the
    /// rule the robot adapter uses too).
    fn costmap(self) -> vitastar_proto::CostmapParams {
        vitastar_svc::robots::shipped_costmap_params(self.name())
            .unwrap_or_else(|| panic!("the shipped {} profile has costmap radii", self.name()))
    }

    /// Half the footprint's width (`footprint_width_m`), metres: the radius of the largest
    /// circle inside it (Spot 0.25 m, Go1 0.14 m).
    pub fn inscribed_radius_m(self) -> f64 {
        self.costmap().inscribed_radius_m
    }

    /// The profile's inflation: its circumscribed radius (`footprint_radius_m`) plus its margin
    /// (`map.inflation_margin_m`), the distance the binary grid is grown by for this robot.
    pub fn inflation_radius_m(self) -> f64 {
        self.costmap().inflation_radius_m
    }

    /// The profile's `map.cost_scaling_factor`, per metre.
    pub fn cost_scaling_factor(self) -> f64 {
        self.costmap().cost_scaling_factor
    }
}

/// The cost-model flags of `plan` and `bench`. In costmap mode `--inflation-radius` is the
/// radius up to which costs decay (costmap_2d's `inflation_radius`).
#[derive(clap::Args, Clone, Debug)]
pub struct CostArgs {
    /// What a move costs: binary (default), costmap (ROS costmap_2d values and global_planner
    /// step costs) or chebyshev (all 8 moves cost 1). Default: binary, or costmap with
    /// --robot-profile.
    #[arg(long, value_enum, value_name = "MODEL")]
    pub cost_model: Option<CostModelArg>,
    /// Costmap radii of a robot of deploy/robots/: inscribed radius half the footprint's width
    /// (spot 0.25 m, go1 0.14 m), inflation radius the profile's footprint radius plus margin
    /// (spot 0.70 m, go1 0.46 m). Implies --cost-model costmap; --inscribed-radius and a
    /// non-zero --inflation-radius override the profile's.
    #[arg(long, value_enum, value_name = "ROBOT")]
    pub robot_profile: Option<RobotProfile>,
    /// Costmap mode: the robot's inscribed radius in metres; cells this close to an obstacle
    /// cannot be entered. Default 0 (or the profile's).
    #[arg(long, value_name = "METRES")]
    pub inscribed_radius: Option<f64>,
    /// Costmap mode: decay rate of the cost beyond the inscribed radius, per metre.
    #[arg(long, value_name = "K")]
    pub cost_scaling_factor: Option<f64>,
    /// Costmap mode: global_planner's neutral_cost, an integer in 1..=255 (default 50).
    #[arg(long, value_name = "N")]
    pub neutral_cost: Option<u32>,
    /// Costmap mode: global_planner's cost_factor, in steps of 0.001 (default 3).
    #[arg(long, value_name = "F")]
    pub cost_factor: Option<f64>,
}

/// Default cost scaling factor of the costmap mode (costmap_2d's inflation layer default).
pub const DEFAULT_COST_SCALING_FACTOR: f64 = vitastar_core::costmap::DEFAULT_COST_SCALING_FACTOR;

/// The cost model of a run, checked.
#[derive(Clone, Debug, PartialEq)]
pub enum CostSettings {
    Binary,
    Chebyshev,
    Costmap {
        inflation: InflationParams,
        neutral_cost: u32,
        cost_factor: f64,
    },
}

impl CostArgs {
    /// The checked cost model of these flags and the grid flags; errors are usage errors.
    pub fn settings(&self, grid: &GridArgs) -> Result<CostSettings, String> {
        let model = match (self.cost_model, self.robot_profile) {
            (None, None) => CostModelArg::Binary,
            (None, Some(_)) | (Some(CostModelArg::Costmap), _) => CostModelArg::Costmap,
            (Some(m), Some(_)) => {
                return Err(format!(
                    "--robot-profile gives costmap radii; it needs --cost-model costmap, not {}",
                    model_name(m)
                ));
            }
            (Some(m), None) => m,
        };
        if model != CostModelArg::Costmap {
            let given = [
                ("--inscribed-radius", self.inscribed_radius.is_some()),
                ("--cost-scaling-factor", self.cost_scaling_factor.is_some()),
                ("--neutral-cost", self.neutral_cost.is_some()),
                ("--cost-factor", self.cost_factor.is_some()),
            ];
            if let Some((flag, _)) = given.iter().find(|(_, g)| *g) {
                return Err(format!(
                    "{flag} needs --cost-model costmap (the cost model is {})",
                    model_name(model)
                ));
            }
            return Ok(match model {
                CostModelArg::Chebyshev => CostSettings::Chebyshev,
                _ => CostSettings::Binary,
            });
        }
        let profile = self.robot_profile;
        let inscribed = self
            .inscribed_radius
            .or(profile.map(RobotProfile::inscribed_radius_m))
            .unwrap_or(0.0);
        let inflation = match profile {
            Some(p) if grid.inflation_radius == 0.0 => p.inflation_radius_m(),
            _ => grid.inflation_radius,
        };
        let scaling = self
            .cost_scaling_factor
            .or(profile.map(RobotProfile::cost_scaling_factor))
            .unwrap_or(DEFAULT_COST_SCALING_FACTOR);
        let inflation = InflationParams::new(inscribed, inflation, scaling)
            .map_err(|e| costmap_flag_error(&e.to_string()))?;
        let neutral_cost = self.neutral_cost.unwrap_or(DEFAULT_NEUTRAL_COST);
        let cost_factor = self.cost_factor.unwrap_or(DEFAULT_COST_FACTOR);
        StepCosts::new(neutral_cost, cost_factor, grid.allow_unknown)
            .map_err(|e| costmap_flag_error(&e.to_string()))?;
        Ok(CostSettings::Costmap {
            inflation,
            neutral_cost,
            cost_factor,
        })
    }
}

fn model_name(m: CostModelArg) -> &'static str {
    match m {
        CostModelArg::Binary => "binary",
        CostModelArg::Costmap => "costmap",
        CostModelArg::Chebyshev => "chebyshev",
    }
}

/// A core parameter error in the words of the flags.
fn costmap_flag_error(msg: &str) -> String {
    let msg = msg.strip_prefix("invalid parameter: ").unwrap_or(msg);
    [
        ("inscribed_radius_m", "--inscribed-radius"),
        ("inflation_radius_m", "--inflation-radius"),
        ("cost_scaling_factor", "--cost-scaling-factor"),
        ("neutral_cost", "--neutral-cost"),
        ("cost_factor", "--cost-factor"),
    ]
    .iter()
    .fold(msg.to_string(), |m, (name, flag)| m.replace(name, flag))
}

/// The cost layer a map is searched with.
pub enum MapCosts {
    /// Octile lengths on the binary grid.
    Binary,
    /// Every move costs 1 on the binary grid.
    Chebyshev,
    /// A costmap; the planning grid is its passable cells.
    Costmap {
        costmap: Costmap,
        step_costs: Box<StepCosts>,
    },
}

impl MapCosts {
    /// The name of the cost model (`cost_model` in the JSON).
    pub fn name(&self) -> &'static str {
        match self {
            MapCosts::Binary => "binary",
            MapCosts::Chebyshev => "chebyshev",
            MapCosts::Costmap { .. } => "costmap",
        }
    }

    /// The costmap values, in costmap mode.
    pub fn costs(&self) -> Option<&[u8]> {
        match self {
            MapCosts::Costmap { costmap, .. } => Some(costmap.costs()),
            _ => None,
        }
    }

    /// The exact search of `kind` (A* for the learned planners falling back) under this cost
    /// model.
    pub fn exact_mode(&self, kind: Planner) -> Mode<'_> {
        let dijkstra = kind == Planner::Dijkstra;
        match self {
            MapCosts::Binary => vitastar_proto::convert::exact_mode(kind),
            MapCosts::Chebyshev if dijkstra => Mode::ChebyshevDijkstra,
            MapCosts::Chebyshev => Mode::ChebyshevAStar,
            MapCosts::Costmap {
                costmap,
                step_costs,
            } => {
                let costs = costmap.costs();
                if dijkstra {
                    Mode::CostmapDijkstra { costs, step_costs }
                } else {
                    Mode::CostmapAStar { costs, step_costs }
                }
            }
        }
    }

    /// The guided search with guidance `cost` and `alpha` under this cost model: on a costmap
    /// its costmap form ([`Mode::on_costmap`]), with the costmap's step costs.
    pub fn guided_mode<'a>(&'a self, cost: &'a [f32], alpha: f64) -> Mode<'a> {
        match self {
            MapCosts::Costmap {
                costmap,
                step_costs,
            } => Mode::CostmapGuided {
                cost,
                alpha,
                costs: costmap.costs(),
                step_costs,
            },
            MapCosts::Binary | MapCosts::Chebyshev => Mode::Guided { cost, alpha },
        }
    }

    /// Why `kind` cannot plan under this cost model, if it cannot ([`refusal`]).
    pub fn refuses(&self, kind: Planner) -> Option<String> {
        refusal(kind, self.name())
    }
}

impl CostSettings {
    /// The name of the cost model.
    pub fn name(&self) -> &'static str {
        match self {
            CostSettings::Binary => "binary",
            CostSettings::Chebyshev => "chebyshev",
            CostSettings::Costmap { .. } => "costmap",
        }
    }
}

/// Why `kind` cannot plan under the cost model `model`, if it cannot. On binary grids and
/// costmaps the rule is the wire's (`vitastar_proto::Planner::refuses`: JPS needs uniform octile
/// costs); under the CLI's Chebyshev model only the exact searches run.
fn refusal(kind: Planner, model: &str) -> Option<String> {
    match model {
        "binary" => None,
        "costmap" => kind
            .refuses(vitastar_proto::CostModel::Costmap)
            .map(|e| e.message),
        _ => match kind {
            Planner::Astar | Planner::Dijkstra => None,
            Planner::Jps => Some(format!(
                "jps needs uniform octile step costs and cannot plan with --cost-model {model}; use astar or dijkstra"
            )),
            _ => Some(format!(
                "{kind} runs the guided search of binary grids and costmaps and cannot plan with --cost-model {model}; use astar or dijkstra"
            )),
        },
    }
}

impl PlannerArgs {
    /// The checked cost model, or the usage-error exit code after printing why (also when a
    /// planner of `--planner` cannot plan under it).
    pub fn usage(&self) -> Result<CostSettings, ExitCode> {
        let fail = |msg: String| {
            eprintln!("error: {msg}");
            ExitCode::from(crate::exit::USAGE)
        };
        let settings = self.cost.settings(&self.search.grid).map_err(fail)?;
        if let Some(why) = self
            .planner
            .iter()
            .find_map(|&k| refusal(k, settings.name()))
        {
            return Err(fail(why));
        }
        Ok(settings)
    }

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
    /// Resolution the guidance network runs at: `auto` (by map size: full resolution up to
    /// 384 cells on the longer side, then coarsened by the smallest power of two that brings it
    /// there; vitastar_guidance::downsample) or a factor K (1 = full resolution): the network
    /// sees the map K times coarser per side and each cell takes its coarse cell's guidance.
    #[arg(
        long,
        default_value = "1",
        value_name = "auto|K",
        env = "VITASTAR_GUIDANCE_DOWNSAMPLE"
    )]
    pub guidance_downsample: vitastar_guidance::Downsample,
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
        downsample: args.guidance_downsample,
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
        costs: &MapCosts,
    ) -> Result<Outcome, QueryError> {
        if let Some(why) = costs.refuses(self.kind) {
            return Err(QueryError::Other(anyhow::anyhow!(why)));
        }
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
            (Some(g), Some(alpha)) => costs.guided_mode(g, alpha),
            _ => costs.exact_mode(self.kind),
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
