//! `vitastar plan`: one query on a map file, printed as text or JSON, optionally drawn as PNG.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use serde_json::json;
use vitastar_core::query_pairs;
use vitastar_core::render::{self, Panel};
use vitastar_core::{Cell, Endpoint, PlanError, Pose2, Searcher, check_on_map};
use vitastar_proto::Planner;

use crate::common::{self, Point, parse_point};
use crate::exit;
use crate::planners::{LoadedPlanner, MapCosts, Outcome, PlannerArgs, QueryError};

#[derive(clap::Args, Debug)]
pub struct PlanArgs {
    /// Map to plan on: a ROS map_server YAML file (PGM or PNG image). Default: the embedded MRPB
    /// office01 map.
    #[arg(long, value_name = "MAP.yaml")]
    pub map: Option<PathBuf>,
    /// Start as X,Y[,YAW]: metres and radians in the map frame (or col,row pixels with --cells).
    /// Default: the first pair of the benchmark protocol (seed 1) on the map.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub start: Option<Point>,
    /// Goal as X,Y[,YAW]: metres and radians in the map frame (or col,row pixels with --cells).
    /// The last pose of the path keeps this yaw (default 0).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub goal: Option<Point>,
    /// Read --start and --goal as image pixel coordinates col,row (row 0 = top image row).
    #[arg(long)]
    pub cells: bool,
    #[command(flatten)]
    pub planners: PlannerArgs,
    /// Write a PNG of the map with the explored cells (green), the path (red), start (blue) and
    /// goal (magenta); one panel per planner, side by side.
    #[arg(long, value_name = "FILE")]
    pub png: Option<PathBuf>,
    /// Print one JSON object per planner instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The JSON object of one query (shared with `vitastar bench --json`). `cost` is in the units
/// of the cost model (octile cells; neutral-cost cells in costmap mode, moves in Chebyshev
/// mode), which is named as `cost_model` when it is not the binary one.
pub fn outcome_json(
    kind: Planner,
    start: Cell,
    goal: Cell,
    o: &Outcome,
    costs: &MapCosts,
) -> serde_json::Value {
    let p = &o.plan;
    let mut v = json!({
        "planner": kind.as_str(),
        "ok": true,
        "start_cell": [start.col, start.row],
        "requested_goal_cell": [goal.col, goal.row],
        "goal_cell": [p.goal_cell.col, p.goal_cell.row],
        "goal_snapped": p.goal_snapped,
        "cost": p.cost,
        "search_cost": p.search_cost,
        "length_m": p.length_m,
        "expansions": p.expansions,
        "scanned": p.scanned,
        "time_ms": p.search_time.as_secs_f64() * 1e3,
        "shorten_ms": p.shorten_time.as_secs_f64() * 1e3,
        "inference_ms": o.inference_ms,
        "total_ms": o.total_ms,
        "path_cells": p.cells.iter().map(|c| [c.col, c.row]).collect::<Vec<_>>(),
        "path": p.poses.iter().map(|q| [q.x, q.y, q.yaw]).collect::<Vec<_>>(),
    });
    if let Some(reason) = &o.fallback {
        v["fallback"] = json!(reason);
    }
    if let Some(alpha) = o.alpha {
        v["alpha"] = json!(alpha);
    }
    if !matches!(costs, MapCosts::Binary) {
        v["cost_model"] = json!(costs.name());
    }
    v
}

/// The JSON object of a failed query.
pub fn error_json(kind: Planner, start: Cell, goal: Cell, e: &QueryError) -> serde_json::Value {
    json!({
        "planner": kind.as_str(),
        "ok": false,
        "start_cell": [start.col, start.row],
        "goal_cell": [goal.col, goal.row],
        "error": e.to_string(),
    })
}

pub fn run(args: PlanArgs) -> anyhow::Result<ExitCode> {
    let settings = match args.planners.usage() {
        Ok(s) => s,
        Err(code) => return Ok(code),
    };
    let map = common::load_map(args.map.as_deref(), &args.planners.search.grid, &settings)?;
    let info = map.planning.info;
    // Resolve start and goal to cells (and the goal pose for the last heading).
    let (start, goal, goal_pose) = match (args.start, args.goal) {
        (Some(s), Some(g)) => {
            if args.cells {
                let (s, g) = (s.cell("start")?, g.cell("goal")?);
                for (which, c) in [(Endpoint::Start, s), (Endpoint::Goal, g)] {
                    if let Err(e) = check_on_map(which, c, info.width, info.height) {
                        return Ok(no_plan(args.json, e));
                    }
                }
                let (gx, gy) = info.cell_to_world(g);
                (
                    s,
                    g,
                    Pose2::new(gx, gy, args.goal.and_then(|p| p.yaw).unwrap_or(0.0)),
                )
            } else {
                let (sp, gp) = (s.pose(), g.pose());
                let sc = match vitastar_core::plan::locate(&info, Endpoint::Start, sp) {
                    Ok(c) => c,
                    Err(e) => return Ok(no_plan(args.json, e)),
                };
                let gc = match vitastar_core::plan::locate(&info, Endpoint::Goal, gp) {
                    Ok(c) => c,
                    Err(e) => return Ok(no_plan(args.json, e)),
                };
                (sc, gc, gp)
            }
        }
        (None, None) => {
            let pair = query_pairs::random_pairs(&map.planning.grid, 1, 1, 0.25)
                .context("drawing a default start/goal pair")?[0];
            let (gx, gy) = info.cell_to_world(pair.goal);
            (pair.start, pair.goal, Pose2::new(gx, gy, 0.0))
        }
        _ => {
            anyhow::bail!("give both --start and --goal, or neither (a default pair is then drawn)")
        }
    };
    let opts = args.planners.search.plan_options();
    let mut searcher = Searcher::new(&map.planning.grid);
    let mut outcomes = Vec::new();
    let mut failed = false;
    // Planners are loaded one after the other: the earlier ones report before a later model
    // fails to load.
    for &kind in &args.planners.planner {
        let planner = LoadedPlanner::load(kind, &args.planners)?;
        match planner.plan(
            &map.planning,
            &mut searcher,
            start,
            goal,
            Some(goal_pose),
            &opts,
            &map.costs,
        ) {
            Ok(o) => {
                if args.json {
                    println!("{}", outcome_json(kind, start, goal, &o, &map.costs));
                } else {
                    let p = &o.plan;
                    println!(
                        "{:<9} map {}: start {} goal {}{}: cost {:.3} cells{}, {:.3} m, {} poses, {} expansions{}, search {:.3} ms, inference {:.3} ms, total {:.3} ms",
                        kind.as_str(),
                        map.name,
                        start,
                        p.goal_cell,
                        if p.goal_snapped { " (snapped)" } else { "" },
                        p.cost,
                        match map.costs {
                            MapCosts::Binary => "",
                            MapCosts::Chebyshev => " (chebyshev)",
                            MapCosts::Costmap { .. } => " (costmap)",
                        },
                        p.length_m,
                        p.poses.len(),
                        p.expansions,
                        o.alpha.map(|a| format!(" (alpha {a})")).unwrap_or_default(),
                        p.search_time.as_secs_f64() * 1e3,
                        o.inference_ms,
                        o.total_ms
                    );
                }
                outcomes.push((kind, o));
            }
            Err(QueryError::Plan(e)) => {
                failed = true;
                if args.json {
                    println!("{}", error_json(kind, start, goal, &QueryError::Plan(e)));
                } else {
                    eprintln!("{kind}: no plan: {e}");
                }
            }
            Err(QueryError::Other(e)) => return Err(e),
        }
    }
    if let Some(path) = &args.png {
        let grid = &map.planning.grid;
        let paths: Vec<Vec<u32>> = outcomes
            .iter()
            .map(|(_, o)| o.plan.cells.iter().map(|&c| grid.index(c) as u32).collect())
            .collect();
        let panels: Vec<Panel> = outcomes
            .iter()
            .zip(&paths)
            .map(|((_, o), path)| Panel {
                grid,
                explored: &o.plan.closed,
                path,
                start,
                goal: o.plan.goal_cell,
                guidance: o.guidance.as_deref(),
                costs: map.costs.costs(),
            })
            .collect();
        if !panels.is_empty() {
            let refs: Vec<&Panel> = panels.iter().collect();
            common::write_file(path, &render::render_side_by_side(&refs).to_png())?;
            if !args.json {
                println!("wrote {}", path.display());
            }
        }
    }
    Ok(ExitCode::from(if failed {
        exit::NO_PLAN
    } else {
        exit::OK
    }))
}

fn no_plan(json: bool, e: PlanError) -> ExitCode {
    if json {
        println!("{}", json!({"ok": false, "error": e.to_string()}));
    } else {
        eprintln!("no plan: {e}");
    }
    ExitCode::from(exit::NO_PLAN)
}
