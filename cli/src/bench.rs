//! `vitastar bench`: the paper's protocol on one map for several planners.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use serde_json::json;
use vitastar_bench::pairs::PairArgs;
use vitastar_bench::stats::{mean, median};
use vitastar_core::query_pairs::{self, Pair};
use vitastar_core::search::{NoObserver, SearchParams};
use vitastar_core::{Pose2, Searcher};
use vitastar_proto::Planner;

use crate::common;
use crate::plan::{error_json, outcome_json};
use crate::planners::{PlannerArgs, QueryError};

#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Map to benchmark on: a ROS map_server YAML file. Default: the embedded MRPB office01 map.
    #[arg(long, value_name = "MAP.yaml")]
    pub map: Option<PathBuf>,
    #[command(flatten)]
    pub planners: PlannerArgs,
    #[command(flatten)]
    pub pair_args: PairArgs,
    /// Read pairs from a file instead: lines `sx sy gx gy` in image pixel coordinates (col row,
    /// row 0 = top); `#` starts a comment.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["pairs", "seed"])]
    pub pairs_file: Option<PathBuf>,
    /// Write the pairs used to this file (same format as --pairs-file).
    #[arg(long, value_name = "FILE")]
    pub save_pairs: Option<PathBuf>,
    /// Print one JSON object per query (the fields of `plan --json`) and then one summary object
    /// per planner, instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Summary statistics of one planner.
#[derive(Default)]
struct Stats {
    search_ms: Vec<f64>,
    total_ms: Vec<f64>,
    expansions: Vec<f64>,
    cost: Vec<f64>,
    cost_ratio: Vec<f64>,
    failures: usize,
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    let settings = match args.planners.usage() {
        Ok(s) => s,
        Err(code) => return Ok(code),
    };
    let map = common::load_map(args.map.as_deref(), &args.planners.search.grid, &settings)?;
    let grid = &map.planning.grid;
    let pairs: Vec<Pair> = match &args.pairs_file {
        Some(p) => query_pairs::read_pairs(p)?,
        None => args
            .pair_args
            .draw(grid, 0)
            .context("drawing start/goal pairs")?,
    };
    if let Some(p) = &args.save_pairs {
        common::write_file(p, query_pairs::format_pairs(&pairs).as_bytes())?;
    }
    let planners = args.planners.load()?;
    let mut searcher = Searcher::new(grid);
    // Optimal costs (A* under the cost model) for the cost ratios.
    let optimal: Vec<Option<f64>> = pairs
        .iter()
        .map(|p| {
            searcher
                .search(
                    p.start,
                    p.goal,
                    map.costs.exact_mode(Planner::Astar),
                    &SearchParams::default(),
                    &mut NoObserver,
                )
                .ok()
                .filter(|o| o.found)
                .map(|o| o.cost)
        })
        .collect();
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new((pairs.len() * planners.len()) as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} queries {elapsed_precise}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(b)
    } else {
        None
    };
    let mut stats: Vec<Stats> = planners.iter().map(|_| Stats::default()).collect();
    for (i, pair) in pairs.iter().enumerate() {
        for (pi, planner) in planners.iter().enumerate() {
            let (gx, gy) = map.planning.info.cell_to_world(pair.goal);
            let res = planner.plan(
                &map.planning,
                &mut searcher,
                pair.start,
                pair.goal,
                Some(Pose2::new(gx, gy, 0.0)),
                &args.planners.search.plan_options(),
                &map.costs,
            );
            let st = &mut stats[pi];
            match res {
                Ok(o) => {
                    if args.json {
                        let mut v =
                            outcome_json(planner.kind, pair.start, pair.goal, &o, &map.costs);
                        v["pair"] = json!(i);
                        println!("{v}");
                    }
                    st.search_ms.push(o.plan.search_time.as_secs_f64() * 1e3);
                    st.total_ms.push(o.total_ms);
                    st.expansions.push(o.plan.expansions as f64);
                    st.cost.push(o.plan.cost);
                    if let Some(opt) = optimal[i].filter(|&c| c > 0.0) {
                        st.cost_ratio.push(o.plan.cost / opt);
                    }
                }
                Err(QueryError::Other(e)) => return Err(e),
                Err(e) => {
                    st.failures += 1;
                    if args.json {
                        let mut v = error_json(planner.kind, pair.start, pair.goal, &e);
                        v["pair"] = json!(i);
                        println!("{v}");
                    }
                }
            }
            if let Some(b) = &bar {
                b.inc(1);
            }
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if args.json {
        for (planner, st) in planners.iter().zip(&stats) {
            println!(
                "{}",
                json!({
                    "summary": true,
                    "planner": planner.kind.as_str(),
                    "cost_model": map.costs.name(),
                    "map": map.name,
                    "queries": pairs.len(),
                    "succeeded": pairs.len() - st.failures,
                    "mean_time_ms": mean(&st.search_ms),
                    "median_time_ms": median(&st.search_ms),
                    "mean_total_ms": mean(&st.total_ms),
                    "median_total_ms": median(&st.total_ms),
                    "mean_expansions": mean(&st.expansions),
                    "mean_cost": mean(&st.cost),
                    "mean_cost_ratio": mean(&st.cost_ratio),
                    "expansions_per_s": st.expansions.iter().sum::<f64>() / (st.search_ms.iter().sum::<f64>() / 1e3),
                })
            );
        }
    } else {
        println!(
            "map {} ({} x {} cells, {} free), {} pairs, {} cost model",
            map.name,
            grid.width,
            grid.height,
            grid.count_free(),
            pairs.len(),
            map.costs.name()
        );
        println!(
            "{:<9} {:>7} {:>11} {:>11} {:>11} {:>11} {:>11} {:>11} {:>9} {:>10}",
            "planner",
            "ok",
            "search mean",
            "search med",
            "total mean",
            "total med",
            "expansions",
            "cost",
            "cost/opt",
            "Mexp/s"
        );
        for (planner, st) in planners.iter().zip(&stats) {
            let mexps =
                st.expansions.iter().sum::<f64>() / (st.search_ms.iter().sum::<f64>() / 1e3) / 1e6;
            println!(
                "{:<9} {:>7} {:>8.3} ms {:>8.3} ms {:>8.3} ms {:>8.3} ms {:>11.0} {:>11.2} {:>9.4} {:>10.2}",
                planner.kind.as_str(),
                format!("{}/{}", pairs.len() - st.failures, pairs.len()),
                mean(&st.search_ms),
                median(&st.search_ms),
                mean(&st.total_ms),
                median(&st.total_ms),
                mean(&st.expansions),
                mean(&st.cost),
                mean(&st.cost_ratio),
                mexps
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
