//! Pieces shared by the subcommands: logging, map loading, point parsing.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use vitastar_core::costmap::Costmap;
use vitastar_core::mapio;
use vitastar_core::search::StepCosts;
use vitastar_core::{Cell, GridOptions, PlanningMap, Pose2};
use vitastar_svc::args::GridArgs;

use crate::planners::{CostSettings, MapCosts};

/// The map used when no `--map` is given: MRPB office01 (280 x 280 cells, 0.05 m), embedded in
/// the binary so the command runs anywhere.
pub const EMBEDDED_MAP_NAME: &str = "office01 (embedded MRPB map)";
const EMBEDDED_YAML: &str = include_str!("../../maps/mrpb/office01/map.yaml");
const EMBEDDED_PGM: &[u8] = include_bytes!("../../maps/mrpb/office01/map.pgm");

/// Logs go to stderr (stdout carries results), filtered by RUST_LOG (default: warnings).
pub fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

/// A loaded map and a name to show for it.
pub struct LoadedMap {
    pub name: String,
    /// The grid the planners search: in costmap mode, the costmap's passable cells.
    pub planning: PlanningMap,
    /// The cost model and, in costmap mode, the costmap.
    pub costs: MapCosts,
}

/// Loads `--map` (a map_server YAML) or the embedded map, and builds the planning grid under
/// the cost model: the thresholded grid grown by `--inflation-radius` (binary, Chebyshev), or
/// the costmap inflated by the radii and its passable cells (costmap).
pub fn load_map(
    path: Option<&Path>,
    grid: &GridArgs,
    cost: &CostSettings,
) -> anyhow::Result<LoadedMap> {
    let (name, occupancy) = match path {
        Some(p) => (
            p.display().to_string(),
            mapio::load_map_yaml(p).with_context(|| format!("loading map {}", p.display()))?,
        ),
        None => (
            EMBEDDED_MAP_NAME.to_string(),
            mapio::load_map_bytes(EMBEDDED_YAML, EMBEDDED_PGM, "embedded office01 map.pgm")
                .context("loading the embedded map")?,
        ),
    };
    let CostSettings::Costmap {
        inflation,
        neutral_cost,
        cost_factor,
    } = cost
    else {
        let planning = PlanningMap::from_occupancy(&occupancy, &grid.options())
            .with_context(|| format!("preparing map {name}"))?;
        let costs = match cost {
            CostSettings::Chebyshev => MapCosts::Chebyshev,
            _ => MapCosts::Binary,
        };
        return Ok(LoadedMap {
            name,
            planning,
            costs,
        });
    };
    let opts = GridOptions {
        inflation_radius_m: 0.0,
        ..grid.options()
    };
    let costmap = Costmap::from_occupancy(&occupancy, &opts, inflation)
        .with_context(|| format!("preparing the costmap of map {name}"))?;
    let step_costs = StepCosts::new(*neutral_cost, *cost_factor, grid.allow_unknown)?;
    let info = costmap.info;
    let passable = step_costs.passable_grid(info.width, info.height, costmap.costs())?;
    Ok(LoadedMap {
        name,
        planning: PlanningMap {
            info,
            grid: passable,
        },
        costs: MapCosts::Costmap {
            costmap,
            step_costs: Box::new(step_costs),
        },
    })
}

/// A point given on the command line: `X,Y[,YAW]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    pub a: f64,
    pub b: f64,
    pub yaw: Option<f64>,
}

pub fn parse_point(s: &str) -> Result<Point, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() < 2 || parts.len() > 3 {
        return Err(format!("expected X,Y or X,Y,YAW, got {s:?}"));
    }
    let num = |t: &str| -> Result<f64, String> {
        let v: f64 = t.parse().map_err(|_| format!("{t:?} is not a number"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("{t:?} is not finite"))
        }
    };
    Ok(Point {
        a: num(parts[0])?,
        b: num(parts[1])?,
        yaw: parts.get(2).map(|t| num(t)).transpose()?,
    })
}

impl Point {
    /// As a world pose (metres, radians; yaw 0 when not given).
    pub fn pose(&self) -> Pose2 {
        Pose2::new(self.a, self.b, self.yaw.unwrap_or(0.0))
    }

    /// As an image cell (`col,row`); both must be non-negative integers.
    pub fn cell(&self, what: &str) -> anyhow::Result<Cell> {
        let ok = |v: f64| v >= 0.0 && v.fract() == 0.0 && v <= u32::MAX as f64;
        if !ok(self.a) || !ok(self.b) {
            bail!(
                "{what} with --cells must be non-negative integer pixel coordinates col,row, got {},{}",
                self.a,
                self.b
            );
        }
        Ok(Cell::new(self.a as u32, self.b as u32))
    }
}

/// Writes bytes to a file, creating its folder.
pub fn write_file(path: &PathBuf, bytes: &[u8]) -> anyhow::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}
