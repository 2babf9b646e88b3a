//! The measurement of `table1`: per map, every planner on every start/goal pair, timed part by
//! part (inference, search, shortening), with the path checked and its cost set against A*'s.

use std::time::Instant;

use anyhow::{Context, bail};
use vitastar_core::mapio::load_map_yaml;
use vitastar_core::path::shorten::shorten_after;
use vitastar_core::path::validate_path;
use vitastar_core::search::{Mode, NoObserver, SearchOutput, SearchParams};
use vitastar_core::{Grid, GridOptions, PlanningMap, Searcher};
use vitastar_guidance::GuidanceModel;
use vitastar_proto::Planner;

use crate::args::Args;

/// The planners of the table, in its row order: the paper's three (A*, N-A*, ViT-A*) and the
/// two a user would pick instead of a learned planner (JPS for exact paths, the constant-guidance
/// wA* for the same guided search without a model).
pub const PLANNERS: [Planner; 5] = [
    Planner::Astar,
    Planner::Jps,
    Planner::Wastar,
    Planner::Cnn,
    Planner::Vit,
];

/// The samples of one planner on one map, one value per query.
#[derive(Default, Clone)]
pub struct Series {
    pub total_ms: Vec<f64>,
    pub infer_ms: Vec<f64>,
    /// Parts of `infer_ms`: building the input features, running the network.
    pub features_ms: Vec<f64>,
    pub network_ms: Vec<f64>,
    pub search_ms: Vec<f64>,
    pub shorten_ms: Vec<f64>,
    pub expansions: Vec<f64>,
    pub cost_ratio: Vec<f64>,
    /// Cost ratio of the search's own path (before the shortening).
    pub search_cost_ratio: Vec<f64>,
    pub optimal: usize,
    /// Queries whose search path (before the shortening) is optimal.
    pub search_optimal: usize,
    pub ok: usize,
    pub n: usize,
}

/// One map's results: its size, the α taken, the plan preparation times and a [`Series`] per
/// planner (in [`PLANNERS`] order).
pub struct MapResult {
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// The α of the guided searches on this map (`--alpha` resolved for its size).
    pub alpha: f64,
    pub free: usize,
    /// Building the CNN's and the ViT's plan for this map's size, before timing.
    pub prepare_ms: [f64; 2],
    pub series: [Series; 5],
}

impl MapResult {
    /// The samples of planner `p`.
    pub fn of(&self, p: Planner) -> &Series {
        &self.series[PLANNERS
            .iter()
            .position(|&q| q == p)
            .expect("a planner of the table")]
    }
}

/// One search, timed as a whole; a found path is checked.
fn timed_search(
    s: &mut Searcher,
    grid: &Grid,
    p: vitastar_core::query_pairs::Pair,
    mode: Mode<'_>,
) -> anyhow::Result<(SearchOutput, f64)> {
    let t = Instant::now();
    let out = s.search(
        p.start,
        p.goal,
        mode,
        &SearchParams::default(),
        &mut NoObserver,
    )?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    if out.found {
        validate_path(grid, &out.path, p.start, p.goal)
            .map_err(|e| anyhow::anyhow!("invalid path: {e}"))?;
    }
    Ok((out, ms))
}

/// Runs every planner on every pair of map `name` (the `idx`-th of `--maps`, which picks its seed).
pub fn run_map(
    args: &Args,
    idx: usize,
    name: &str,
    vit: &GuidanceModel,
    cnn: &GuidanceModel,
) -> anyhow::Result<MapResult> {
    let yaml = args.maps_dir.join(name).join("map.yaml");
    let occ = load_map_yaml(&yaml).with_context(|| format!("loading {}", yaml.display()))?;
    let map = PlanningMap::from_occupancy(&occ, &GridOptions::default())?;
    let grid = &map.grid;
    let pairs = args.pair_args.draw(grid, idx as u64)?;
    let mut searcher = Searcher::new(grid);
    let alpha = args.alpha.resolve(grid.width, grid.height);
    // Build each model's plan for this size before timing.
    let prepare_ms = [
        cnn.prepare(grid.width, grid.height)?.as_secs_f64() * 1e3,
        vit.prepare(grid.width, grid.height)?.as_secs_f64() * 1e3,
    ];
    let mut series: [Series; 5] = Default::default();
    let constant = vec![args.wastar_guidance; grid.len()];
    for (i, &pair) in pairs.iter().enumerate() {
        let (exact, astar_ms) = timed_search(&mut searcher, grid, pair, Mode::AStar)?;
        if !exact.found {
            bail!("{name}: pair {i} has no path (the protocol draws connected pairs only)");
        }
        for (k, &p) in PLANNERS.iter().enumerate() {
            let s = &mut series[k];
            s.n += 1;
            let mut inferred = None;
            let infer_ms = match p {
                Planner::Cnn | Planner::Vit => {
                    let model = if p == Planner::Cnn { cnn } else { vit };
                    let t = Instant::now();
                    let (cost, stats) = model.infer_with_stats(grid, pair.start, pair.goal)?;
                    let infer_ms = t.elapsed().as_secs_f64() * 1e3;
                    s.features_ms.push(stats.features.as_secs_f64() * 1e3);
                    s.network_ms.push(stats.run.as_secs_f64() * 1e3);
                    inferred = Some(cost);
                    infer_ms
                }
                _ => 0.0,
            };
            let guidance = match p {
                Planner::Wastar => Some(&constant[..]),
                _ => inferred.as_deref(),
            };
            let mode = match guidance {
                Some(cost) => Mode::Guided { cost, alpha },
                None => vitastar_proto::convert::exact_mode(p),
            };
            let (out, search_ms) = if p == Planner::Astar {
                (exact.clone(), astar_ms)
            } else {
                timed_search(&mut searcher, grid, pair, mode)?
            };
            // The planners' path shortening (none after A*, whose path is optimal).
            let t = Instant::now();
            let sh = shorten_after(grid, &mode, &out.path, args.shorten_window);
            let shorten_ms = t.elapsed().as_secs_f64() * 1e3;
            if out.found {
                validate_path(grid, &sh.path, pair.start, pair.goal)
                    .map_err(|e| anyhow::anyhow!("invalid shortened path: {e}"))?;
            }
            let cost = sh.cost;
            s.infer_ms.push(infer_ms);
            s.search_ms.push(search_ms);
            s.shorten_ms.push(shorten_ms);
            s.total_ms.push(infer_ms + search_ms + shorten_ms);
            s.expansions.push(out.expansions as f64);
            if out.found {
                s.ok += 1;
                let r = cost / exact.cost;
                s.cost_ratio.push(r);
                if r <= 1.0 + 1e-9 {
                    s.optimal += 1;
                }
                let r = out.cost / exact.cost;
                s.search_cost_ratio.push(r);
                if r <= 1.0 + 1e-9 {
                    s.search_optimal += 1;
                }
            }
        }
        eprint!("\r{name}: {}/{} pairs", i + 1, pairs.len());
    }
    eprintln!();
    Ok(MapResult {
        name: name.to_string(),
        width: grid.width,
        height: grid.height,
        alpha,
        free: grid.count_free(),
        prepare_ms,
        series,
    })
}
