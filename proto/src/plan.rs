//! Plan requests and plans.

use serde::{Deserialize, Serialize};

use crate::PROTOCOL_VERSION;
use crate::codec::Message;
use crate::cost::{CostModel, CostmapParams};
use crate::error::{ErrorCode, ErrorReply};
use crate::limits::quote;

/// A planar pose in the map frame: metres and radians (counter-clockwise from +x).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseMsg {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

impl PoseMsg {
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }
}

/// A position with an optional heading, as a request gives it (metres, radians).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseSpec {
    pub x: f64,
    pub y: f64,
    /// Heading; `None` leaves it to the planner (start: unused; goal: the approach heading).
    pub yaw: Option<f64>,
}

impl PoseSpec {
    pub const fn new(x: f64, y: f64, yaw: Option<f64>) -> Self {
        Self { x, y, yaw }
    }
}

/// A cell in image pixel coordinates (col to the right, row 0 = top).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct CellMsg {
    pub col: u32,
    pub row: u32,
}

/// Which planner answers: the guided A* with a ViT or CNN guidance model, or an exact search
/// (A*, jump point search, Dijkstra). The one list of planners: the services, the `vitastar` command and the
/// benchmarks all name planners with it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Planner {
    /// Guided A* with the Vision Transformer guidance (ViT-A*).
    #[default]
    Vit,
    /// Guided A* with the CNN guidance (Neural A*).
    Cnn,
    /// Plain A* with the octile heuristic (exactly optimal).
    Astar,
    /// Dijkstra: no heuristic (exactly optimal).
    Dijkstra,
    /// Jump point search: A*'s optimal lengths over jump points (exactly optimal).
    Jps,
    /// The guided search with a constant guidance (a weighted A*, no model): the baseline of
    /// the learned planners, with their α and path shortening.
    Wastar,
}

impl Planner {
    /// Every planner, the exact searches first.
    pub const ALL: [Planner; 6] = [
        Planner::Astar,
        Planner::Jps,
        Planner::Dijkstra,
        Planner::Wastar,
        Planner::Vit,
        Planner::Cnn,
    ];

    /// The name on the wire, in selectors and on command lines.
    pub fn as_str(self) -> &'static str {
        match self {
            Planner::Vit => "vit",
            Planner::Cnn => "cnn",
            Planner::Astar => "astar",
            Planner::Dijkstra => "dijkstra",
            Planner::Jps => "jps",
            Planner::Wastar => "wastar",
        }
    }

    /// The planner's name in tables and figures (the paper's).
    pub fn label(self) -> &'static str {
        match self {
            Planner::Vit => "ViT-A*",
            Planner::Cnn => "N-A*",
            Planner::Astar => "A*",
            Planner::Dijkstra => "Dijkstra",
            Planner::Jps => "JPS",
            Planner::Wastar => "wA*",
        }
    }

    /// One line on what the planner is (command-line help).
    pub fn description(self) -> &'static str {
        match self {
            Planner::Vit => "ViT-A*: the Vision Transformer guidance model + guided A*",
            Planner::Cnn => "N-A*: Neural A*'s CNN guidance model + guided A*",
            Planner::Astar => "A* with the octile heuristic (exactly optimal)",
            Planner::Dijkstra => "Dijkstra (exactly optimal, no heuristic)",
            Planner::Jps => {
                "jump point search (exactly optimal, A*'s lengths, far fewer expansions)"
            }
            Planner::Wastar => {
                "weighted A*: the guided search with a constant guidance (--wastar-guidance), no model"
            }
        }
    }

    /// True for the planners that need a guidance model ([`Planner::Wastar`] guides with a
    /// constant and needs none).
    pub fn is_guided(self) -> bool {
        matches!(self, Planner::Vit | Planner::Cnn)
    }
}

impl std::fmt::Display for Planner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Planner {
    type Err = ParamError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Planner::ALL
            .into_iter()
            .find(|p| p.as_str() == s)
            .ok_or_else(|| ParamError::BadPlanner(quote(s).into_owned()))
    }
}

/// A bad selector parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("missing parameter `{0}`")]
    Missing(&'static str),
    #[error("parameter `{name}`: expected x,y or x,y,yaw (metres, radians), got `{}`", quote(.value))]
    BadPose { name: &'static str, value: String },
    #[error("unknown planner `{0}`: expected vit, cnn, astar or dijkstra")]
    BadPlanner(String),
    #[error("parameter `tolerance`: expected metres in 0..={}, got `{}`", crate::limits::MAX_TOLERANCE_M, quote(.0))]
    BadTolerance(String),
    #[error("parameter `timeout`: expected milliseconds in 1..={}, got `{}`", crate::limits::MAX_TIMEOUT_MS, quote(.0))]
    BadTimeout(String),
    #[error("unknown parameter `{}` (known: map, start, goal, planner, tolerance, frame, timeout, cost_model, …)", quote(.0))]
    Unknown(String),
    /// A bad `cost_model` or costmap parameter (its message names it).
    #[error("{0}")]
    BadCost(String),
    #[error("parameter `{}` given twice", quote(.0))]
    Duplicate(String),
    #[error("parameter `map`: {0}")]
    BadMapId(String),
    /// A value longer than its limit in [`crate::limits`].
    #[error("parameter `{name}` is {len} bytes long, at most {max} are accepted")]
    TooLong {
        name: &'static str,
        len: usize,
        max: usize,
    },
}

impl ParamError {
    pub fn code(&self) -> ErrorCode {
        match self {
            ParamError::BadPlanner(_) => ErrorCode::InvalidPlanner,
            _ => ErrorCode::BadRequest,
        }
    }
}

impl From<ParamError> for ErrorReply {
    fn from(e: ParamError) -> Self {
        ErrorReply::new(e.code(), e.to_string())
    }
}

/// A plan query: what `get vitastar/plan?map=..;start=..;goal=..` asks, or what a client sends
/// as the query payload.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanRequest {
    pub version: u16,
    pub map_id: String,
    pub start: PoseSpec,
    pub goal: PoseSpec,
    pub planner: Planner,
    /// Goal tolerance in metres: an occupied goal is moved to the nearest free cell within it.
    /// `None`: the service's default. At most [`crate::limits::MAX_TOLERANCE_M`].
    pub tolerance_m: Option<f64>,
    /// Frame of start and goal; `None` means the map's frame. At most
    /// [`crate::limits::MAX_FRAME_ID_LEN`] bytes.
    pub frame_id: Option<String>,
    /// The requester's budget, milliseconds from when the service receives the request, in
    /// 1..=[`crate::limits::MAX_TIMEOUT_MS`]: the service answers `TIMEOUT` once it is spent
    /// and gives the services it asks only what is left. `None`: the service's own budget
    /// (astar-search `--plan-timeout-ms`). Absent in requests from versions before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timeout_ms: Option<u32>,
    /// What a move costs ([`crate::cost`]); `None`: the map's own model (binary on an
    /// occupancy map, costmap on a costmap). Absent in requests from versions before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost_model: Option<CostModel>,
    /// The costmap model's parameters; `None`: their defaults ([`CostmapParams::default`]).
    /// Only with a cost model other than binary. Absent in requests from versions before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub costmap: Option<CostmapParams>,
}

impl Message for PlanRequest {
    const NAME: &'static str = "PlanRequest";
}

fn parse_pose(name: &'static str, value: &str) -> Result<PoseSpec, ParamError> {
    let bad = || ParamError::BadPose {
        name,
        value: value.into(),
    };
    let parts: Vec<&str> = value.split(',').map(str::trim).collect();
    if !(parts.len() == 2 || parts.len() == 3) {
        return Err(bad());
    }
    let mut nums = [0.0f64; 3];
    for (i, p) in parts.iter().enumerate() {
        let v: f64 = p.parse().map_err(|_| bad())?;
        if !v.is_finite() {
            return Err(bad());
        }
        nums[i] = v;
    }
    Ok(PoseSpec::new(
        nums[0],
        nums[1],
        (parts.len() == 3).then_some(nums[2]),
    ))
}

impl PlanRequest {
    pub fn new(
        map_id: impl Into<String>,
        start: PoseSpec,
        goal: PoseSpec,
        planner: Planner,
    ) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            map_id: map_id.into(),
            start,
            goal,
            planner,
            tolerance_m: None,
            frame_id: None,
            timeout_ms: None,
            cost_model: None,
            costmap: None,
        }
    }

    /// The cost model this request plans with on a map whose own model is `map_model`, and the
    /// costmap parameters of a costmap plan (the defaults where the request gives none).
    pub fn resolve_cost(&self, map_model: CostModel) -> (CostModel, Option<CostmapParams>) {
        let model = self.cost_model.unwrap_or(map_model);
        let params = (model == CostModel::Costmap).then(|| self.costmap.unwrap_or_default());
        (model, params)
    }

    /// Parses selector parameters: `map=<id>;start=x,y[,yaw];goal=x,y[,yaw]` and optionally
    /// `planner=vit|cnn|astar|dijkstra` (default vit), `tolerance=<metres>`, `frame=<frame id>`,
    /// `timeout=<milliseconds>` (the request's budget, [`PlanRequest::timeout_ms`]),
    /// `cost_model=binary|costmap` and the costmap parameters `inscribed_radius=<m>`,
    /// `inflation_radius=<m>`, `cost_scaling_factor=<1/m>`, `neutral_cost=<n>`,
    /// `cost_factor=<f>` ([`crate::cost`]; any of them makes the costmap parameters the
    /// defaults with those set).
    /// Parameters starting with `_` are Zenoh's own and ignored. Unknown ones are an error.
    pub fn from_params(params: &str) -> Result<Self, ParamError> {
        let (mut map, mut start, mut goal, mut planner, mut tol, mut frame, mut timeout) =
            (None, None, None, None, None, None, None);
        let mut cost_model = None;
        let mut costmap: Option<CostmapParams> = None;
        let mut seen_cost: Vec<&str> = Vec::new();
        for kv in params.split(';').filter(|s| !s.is_empty()) {
            let (k, v) = kv.split_once('=').unwrap_or((kv, ""));
            if k.starts_with('_') {
                continue;
            }
            fn set<T>(slot: &mut Option<T>, k: &str, v: T) -> Result<(), ParamError> {
                if slot.is_some() {
                    return Err(ParamError::Duplicate(k.into()));
                }
                *slot = Some(v);
                Ok(())
            }
            match k {
                "map" => {
                    crate::keys::validate_id("map id", v)
                        .map_err(|e| ParamError::BadMapId(e.to_string()))?;
                    set(&mut map, k, v.to_string())?
                }
                "start" => set(&mut start, k, parse_pose("start", v)?)?,
                "goal" => set(&mut goal, k, parse_pose("goal", v)?)?,
                "planner" => set(&mut planner, k, v.parse::<Planner>()?)?,
                "tolerance" => {
                    let t: f64 = v.parse().map_err(|_| ParamError::BadTolerance(v.into()))?;
                    if !crate::limits::tolerance_ok(t) {
                        return Err(ParamError::BadTolerance(v.into()));
                    }
                    set(&mut tol, k, t)?
                }
                "frame" if v.len() > crate::limits::MAX_FRAME_ID_LEN => {
                    return Err(ParamError::TooLong {
                        name: "frame",
                        len: v.len(),
                        max: crate::limits::MAX_FRAME_ID_LEN,
                    });
                }
                "frame" => set(&mut frame, k, v.to_string())?,
                "timeout" => {
                    let t: u32 = v
                        .parse()
                        .ok()
                        .filter(|t| (1..=crate::limits::MAX_TIMEOUT_MS).contains(t))
                        .ok_or_else(|| ParamError::BadTimeout(v.into()))?;
                    set(&mut timeout, k, t)?
                }
                "cost_model" => set(
                    &mut cost_model,
                    k,
                    v.parse::<CostModel>().map_err(ParamError::BadCost)?,
                )?,
                "inscribed_radius"
                | "inflation_radius"
                | "cost_scaling_factor"
                | "neutral_cost"
                | "cost_factor" => {
                    if seen_cost.contains(&k) {
                        return Err(ParamError::Duplicate(k.into()));
                    }
                    seen_cost.push(k);
                    let p = costmap.get_or_insert_with(CostmapParams::default);
                    set_cost_param(p, k, v)?;
                }
                other => return Err(ParamError::Unknown(other.into())),
            }
        }
        Ok(Self {
            version: PROTOCOL_VERSION,
            map_id: map.ok_or(ParamError::Missing("map"))?,
            start: start.ok_or(ParamError::Missing("start"))?,
            goal: goal.ok_or(ParamError::Missing("goal"))?,
            planner: planner.unwrap_or_default(),
            tolerance_m: tol,
            frame_id: frame,
            timeout_ms: timeout,
            cost_model,
            costmap,
        })
    }

    /// The selector parameters that [`PlanRequest::from_params`] parses back to this request.
    pub fn to_params(&self) -> String {
        fn pose(p: &PoseSpec) -> String {
            match p.yaw {
                Some(yaw) => format!("{},{},{}", p.x, p.y, yaw),
                None => format!("{},{}", p.x, p.y),
            }
        }
        let mut s = format!(
            "map={};start={};goal={};planner={}",
            self.map_id,
            pose(&self.start),
            pose(&self.goal),
            self.planner
        );
        if let Some(t) = self.tolerance_m {
            s.push_str(&format!(";tolerance={t}"));
        }
        if let Some(f) = &self.frame_id {
            s.push_str(&format!(";frame={f}"));
        }
        if let Some(t) = self.timeout_ms {
            s.push_str(&format!(";timeout={t}"));
        }
        if let Some(m) = self.cost_model {
            s.push_str(&format!(";cost_model={m}"));
        }
        if let Some(p) = &self.costmap {
            s.push_str(&format!(
                ";inscribed_radius={};inflation_radius={};cost_scaling_factor={};neutral_cost={};cost_factor={}",
                p.inscribed_radius_m,
                p.inflation_radius_m,
                p.cost_scaling_factor,
                p.neutral_cost,
                p.cost_factor
            ));
        }
        s
    }

    /// Checks the fields a payload may carry wrong (a parsed request is already valid).
    pub fn validate(&self) -> Result<(), ErrorReply> {
        crate::keys::validate_id("map id", &self.map_id)
            .map_err(|e| ErrorReply::new(ErrorCode::BadRequest, e.to_string()))?;
        for (name, p) in [("start", &self.start), ("goal", &self.goal)] {
            if !(p.x.is_finite() && p.y.is_finite() && p.yaw.is_none_or(f64::is_finite)) {
                return Err(ErrorReply::new(
                    ErrorCode::BadRequest,
                    format!("{name} pose must be finite, got {p:?}"),
                ));
            }
        }
        if let Some(t) = self.tolerance_m
            && !crate::limits::tolerance_ok(t)
        {
            return Err(ParamError::BadTolerance(t.to_string()).into());
        }
        if let Some(f) = &self.frame_id {
            crate::limits::check_frame_id("frame_id", f)?;
        }
        crate::limits::check_timeout_ms("timeout_ms", self.timeout_ms)?;
        if let Some(p) = &self.costmap {
            if self.cost_model == Some(CostModel::Binary) {
                return Err(ErrorReply::new(
                    ErrorCode::BadRequest,
                    "costmap parameters need cost_model costmap (the request asks for binary)",
                ));
            }
            p.validate()?;
        }
        Ok(())
    }
}

/// Sets the costmap parameter of selector name `k` from `v`; the values are checked as a whole
/// by [`PlanRequest::validate`] ([`CostmapParams::validate`]).
fn set_cost_param(p: &mut CostmapParams, k: &str, v: &str) -> Result<(), ParamError> {
    let bad = |what: &str| {
        ParamError::BadCost(format!(
            "parameter `{k}`: expected {what}, got `{}`",
            quote(v)
        ))
    };
    let num = |what: &str| -> Result<f64, ParamError> {
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(what))
    };
    match k {
        "inscribed_radius" => p.inscribed_radius_m = num("metres")?,
        "inflation_radius" => p.inflation_radius_m = num("metres")?,
        "cost_scaling_factor" => p.cost_scaling_factor = num("a number per metre")?,
        "neutral_cost" => p.neutral_cost = v.parse().map_err(|_| bad("an integer in 1..=255"))?,
        "cost_factor" => p.cost_factor = num("a number")?,
        other => return Err(ParamError::Unknown(other.into())),
    }
    Ok(())
}

/// Where the time of one plan query went, milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanTimings {
    /// From receiving the query to sending the reply.
    pub total_ms: f64,
    /// Getting the map (0 when it was cached).
    pub map_ms: f64,
    /// Getting the guidance (0 for plain A*): the request to guidance-inference, the inference
    /// and the reply, or 0 when the guidance was cached.
    pub guidance_ms: f64,
    /// Of `guidance_ms`, the model's inference as guidance-inference measured it (0 when the
    /// guidance was cached or the planner is plain A*). `guidance_ms - inference_ms` is the
    /// cost of getting it over Zenoh.
    pub inference_ms: f64,
    /// The search itself.
    pub search_ms: f64,
    /// Shortening the search's path after it (`astar-search --shorten-window`; 0 when off).
    /// Absent (0) in plans from versions before it was reported.
    #[serde(default)]
    pub shorten_ms: f64,
}

/// A plan: the reply of `vitastar/plan`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub version: u16,
    pub map_id: String,
    pub map_revision: u64,
    /// Frame of the poses (the map's frame).
    pub frame_id: String,
    pub planner: Planner,
    /// Cell centres from start to goal, metres; yaw is the heading of travel (the last pose
    /// takes the goal's yaw when one was given).
    pub poses: Vec<PoseMsg>,
    /// The path's cost: under the binary model its octile length in cells; under the costmap
    /// model its cost in neutral-cost cell units (a path through free space costs its octile
    /// length), see [`Plan::cost_model`].
    pub cost: f64,
    /// Geometric path length in metres (under every cost model).
    pub length_m: f64,
    /// Cells the search expanded.
    pub expansions: u64,
    pub start_cell: CellMsg,
    /// The goal cell the path ends in (differs from the requested one when the tolerance moved it).
    pub goal_cell: CellMsg,
    pub timings: PlanTimings,
    /// The cost (as `cost`) of the search's own path, before the shortening; equal to `cost`
    /// when the shortening is off or found nothing shorter. Absent (0) in plans from versions
    /// before it was reported.
    #[serde(default)]
    pub search_cost: f64,
    /// The weight α of g the guided search used (`--alpha` of astar-search resolved for the
    /// map's size); absent for A*, and in plans from versions before it was reported.
    #[serde(default)]
    pub alpha: Option<f64>,
    /// Set when a learned planner was asked for and the plan was made with plain A* instead
    /// (astar-search `--fallback-astar`): why the guidance was not had (the guidance service's
    /// error). `planner` is then `astar`. Absent otherwise, and in plans from versions before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fallback: Option<String>,
    /// The cost model the plan was searched and costed with ([`crate::cost`]). Absent for
    /// binary, and in plans from versions before it.
    #[serde(default, skip_serializing_if = "CostModel::is_binary")]
    pub cost_model: CostModel,
}

impl Plan {
    /// Why a robot cannot follow this plan in frame `frame_id` on map `map_id`: it has no poses,
    /// a pose that is not finite, another frame (an empty one is taken as the map frame) or
    /// another map. Every consumer of plans checks this before it moves a robot.
    pub fn check_followable(&self, frame_id: &str, map_id: &str) -> Result<(), String> {
        if self.poses.is_empty() {
            return Err("the plan has no poses".into());
        }
        if let Some((i, p)) = self
            .poses
            .iter()
            .enumerate()
            .find(|(_, p)| !(p.x.is_finite() && p.y.is_finite() && p.yaw.is_finite()))
        {
            return Err(format!("pose {i} is not finite ({p:?})"));
        }
        if !self.frame_id.is_empty() && self.frame_id != frame_id {
            return Err(format!(
                "the plan is in frame `{}`, not `{frame_id}`",
                quote(&self.frame_id)
            ));
        }
        if self.map_id != map_id {
            return Err(format!(
                "the plan is on map `{}`, not `{map_id}`",
                quote(&self.map_id)
            ));
        }
        Ok(())
    }
}

impl Message for Plan {
    const NAME: &'static str = "Plan";
}
