//! The searches on costmaps: costmap A* against costmap Dijkstra on the five MRPB maps, with
//! the binary A* on the same pairs for the cost of an expansion, and, side by side in the same
//! run, the guided planners on the same costmaps and pairs: ViT-A*, N-A* and the
//! constant-guidance wA* (the guided costmap search, `Mode::CostmapGuided`, then the cost-aware
//! path shortening).
//!
//! Each map is inflated as a costmap with a robot's radii (default Spot's: inscribed 0.25 m,
//! inflation 0.70 m, scaling 10; ROS global_planner's neutral cost 50 and cost factor 3), and
//! `--pairs` start/goal pairs of the paper's protocol are drawn on its passable cells (seed
//! `--seed` + the map's index). Every pair is searched by costmap A*, costmap Dijkstra (which
//! must find the same cost) and binary A* on the same passable grid, each `--repeats` times
//! (the best time counts). The report gives success, mean expansions, mean and median times,
//! expansions per second, and the mean costmap cost against the octile length of the binary
//! path.
//!
//! The guided planners run as `vitastar plan --cost-model costmap` runs them: the models
//! (trained on binary maps) see the costmap's passable cells (cost < 253) as their map channel,
//! α is the planners' `auto` (0.5 on these maps), the shortening lookahead the default. Per
//! planner and map: success, the mean and largest cost ratio to the exact optimum (costmap A*)
//! after the shortening and of the search's own path, expansions against costmap A*'s (ratio
//! of the means), and the time against costmap A*'s: search plus shortening, and inference plus
//! search plus shortening (ratios of the means; the search timed best of `--repeats`, the
//! inference once).

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, bail};
use clap::Parser;
use serde_json::json;
use vitastar_bench::stats::{mean, median};
use vitastar_core::costmap::{Costmap, InflationParams};
use vitastar_core::mapio::load_map_yaml;
use vitastar_core::path::shorten::shorten_after;
use vitastar_core::path::validate_path;
use vitastar_core::query_pairs::random_pairs;
use vitastar_core::search::{
    Alpha, Mode, NoObserver, SearchOutput, SearchParams, Searcher, StepCosts,
};
use vitastar_core::{Cell, GridOptions};
use vitastar_guidance::{GuidanceModel, GuidanceOptions};

/// Costmap A* vs costmap Dijkstra (and binary A*) on the MRPB maps.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// MRPB map ids under maps/mrpb/, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "office01,room02,office02,maze,mall"
    )]
    maps: Vec<String>,
    /// Start/goal pairs per map.
    #[arg(long, default_value_t = 25)]
    pairs: usize,
    /// Seed of the pairs (map i uses seed + i).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Runs of each search; the best time counts.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Inscribed radius, metres (Spot: half its 0.5 m width).
    #[arg(long, default_value_t = 0.25)]
    inscribed_radius: f64,
    /// Inflation radius, metres (Spot's profile: 0.60 m footprint radius + 0.10 m margin).
    #[arg(long, default_value_t = 0.70)]
    inflation_radius: f64,
    /// Cost scaling factor, per metre.
    #[arg(long, default_value_t = 10.0)]
    cost_scaling_factor: f64,
    /// Write the report as JSON to this file as well.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// The ViT guidance model (ViT-A*).
    #[arg(long, default_value = "models/vit.onnx", value_name = "FILE")]
    vit: PathBuf,
    /// The CNN guidance model (N-A*).
    #[arg(long, default_value = "models/cnn.onnx", value_name = "FILE")]
    cnn: PathBuf,
    /// Threads of the guidance inference.
    #[arg(long, default_value_t = 2, value_name = "N")]
    threads: usize,
    /// Weight α of g in the guided key: `auto` (by map size) or a number in [0, 1].
    #[arg(long, default_value = "auto", value_name = "auto|A")]
    alpha: Alpha,
    /// Guidance of the wA* planner in every cell, in (0, 1].
    #[arg(long, default_value_t = vitastar_core::cost::WASTAR_GUIDANCE, value_name = "C")]
    wastar_guidance: f32,
    /// Lookahead of the path shortening after the guided searches, path cells (0 = off).
    #[arg(long, default_value_t = vitastar_core::path::shorten::DEFAULT_WINDOW, value_name = "CELLS")]
    shorten_window: usize,
    /// Only the exact searches (no models loaded).
    #[arg(long)]
    exact_only: bool,
    /// The guided planners to run, comma-separated, of wastar, cnn (N-A*), vit (ViT-A*).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "wastar,cnn,vit",
        value_name = "LIST"
    )]
    guided: Vec<String>,
}

/// The guided planners of the side-by-side table, in its row order.
const GUIDED: [&str; 3] = ["wA*", "N-A*", "ViT-A*"];
/// Their names in `--guided`.
const GUIDED_FLAGS: [&str; 3] = ["wastar", "cnn", "vit"];

/// The figures of one guided planner on one map, one value per query.
#[derive(Default)]
struct Guided {
    found: usize,
    n: usize,
    /// Cost over the exact optimum after the shortening, and of the search's own path.
    ratio: Vec<f64>,
    search_ratio: Vec<f64>,
    expansions: Vec<f64>,
    /// The costmap A* expansions and time of the pairs solved (for the ratios).
    astar_expansions: Vec<f64>,
    astar_ms: Vec<f64>,
    infer_ms: Vec<f64>,
    search_ms: Vec<f64>,
    shorten_ms: Vec<f64>,
    /// Passes and grid cells read by the shortening.
    passes: Vec<f64>,
    cells_read: Vec<f64>,
}

impl Guided {
    fn plan_ms(&self) -> f64 {
        mean(&self.search_ms) + mean(&self.shorten_ms)
    }

    fn total_ms(&self) -> f64 {
        self.plan_ms() + mean(&self.infer_ms)
    }

    fn max_ratio(&self) -> f64 {
        self.ratio.iter().copied().fold(f64::NAN, f64::max)
    }

    fn json(&self) -> serde_json::Value {
        json!({
            "found": self.found,
            "pairs": self.n,
            "mean_cost_ratio": mean(&self.ratio),
            "max_cost_ratio": self.max_ratio(),
            "mean_search_cost_ratio": mean(&self.search_ratio),
            "mean_expansions": mean(&self.expansions),
            "expansions_vs_astar": mean(&self.expansions) / mean(&self.astar_expansions),
            "mean_inference_ms": mean(&self.infer_ms),
            "mean_search_ms": mean(&self.search_ms),
            "mean_shorten_ms": mean(&self.shorten_ms),
            "mean_shorten_passes": mean(&self.passes),
            "mean_shorten_cells_read": mean(&self.cells_read),
            "mean_total_ms": self.total_ms(),
            "search_and_shorten_time_vs_astar": self.plan_ms() / mean(&self.astar_ms),
            "total_time_vs_astar": self.total_ms() / mean(&self.astar_ms),
        })
    }
}

/// The figures of one search kind on one map.
#[derive(Default)]
struct Runs {
    found: usize,
    expansions: Vec<f64>,
    ms: Vec<f64>,
    cost: Vec<f64>,
}

impl Runs {
    fn add(&mut self, out: &SearchOutput, best: Duration) {
        if out.found {
            self.found += 1;
            self.expansions.push(out.expansions as f64);
            self.ms.push(best.as_secs_f64() * 1e3);
            self.cost.push(out.cost);
        }
    }

    fn mexp_s(&self) -> f64 {
        self.expansions.iter().sum::<f64>() / self.ms.iter().sum::<f64>() / 1e3
    }

    fn json(&self) -> serde_json::Value {
        json!({
            "found": self.found,
            "mean_expansions": mean(&self.expansions),
            "mean_ms": mean(&self.ms),
            "median_ms": median(&self.ms),
            "mexp_per_s": self.mexp_s(),
            "mean_cost": mean(&self.cost),
        })
    }
}

fn best_of(
    repeats: usize,
    s: &mut Searcher,
    a: Cell,
    b: Cell,
    mode: Mode,
) -> anyhow::Result<(SearchOutput, Duration)> {
    let p = SearchParams::default();
    let mut best = Duration::MAX;
    let mut out = SearchOutput::default();
    for _ in 0..repeats.max(1) {
        out = s.search(a, b, mode, &p, &mut NoObserver)?;
        best = best.min(out.time);
    }
    Ok((out, best))
}

fn main() -> anyhow::Result<()> {
    vitastar_svc::alloc::keep_heap_memory();
    let args = Args::parse();
    let inflation = InflationParams::new(
        args.inscribed_radius,
        args.inflation_radius,
        args.cost_scaling_factor,
    )?;
    let step_costs = StepCosts::ros_default(false);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let models = if args.exact_only {
        None
    } else {
        let opts = GuidanceOptions {
            threads: args.threads,
            ..Default::default()
        };
        let load = |p: &PathBuf| {
            let p = if p.is_relative() {
                root.join(p)
            } else {
                p.clone()
            };
            GuidanceModel::load(&p, &opts).with_context(|| format!("loading {}", p.display()))
        };
        Some((load(&args.cnn)?, load(&args.vit)?))
    };
    println!(
        "costmap: inscribed {} m, inflation {} m, scaling {}, neutral cost {}, cost factor {}; {} pairs per map, best of {}",
        args.inscribed_radius,
        args.inflation_radius,
        args.cost_scaling_factor,
        step_costs.neutral_cost(),
        step_costs.cost_factor(),
        args.pairs,
        args.repeats
    );
    println!(
        "{:<9} {:>7} | {:>11} {:>9} {:>7} | {:>11} {:>9} {:>7} | {:>7} {:>7} | {:>11} {:>7} | {:>9}",
        "map",
        "ok",
        "A* exp",
        "A* ms",
        "Mexp/s",
        "Dijk exp",
        "Dijk ms",
        "Mexp/s",
        "exp A/D",
        "ms A/D",
        "binA* exp",
        "Mexp/s",
        "cost/oct"
    );
    let mut report = Vec::new();
    let mut guided_rows = Vec::new();
    for (i, id) in args.maps.iter().enumerate() {
        let path = root.join("maps/mrpb").join(id).join("map.yaml");
        let occ = load_map_yaml(&path).with_context(|| format!("loading {}", path.display()))?;
        let costmap = Costmap::from_occupancy(&occ, &GridOptions::default(), &inflation)?;
        let costs = costmap.costs();
        let grid = step_costs.passable_grid(occ.info.width, occ.info.height, costs)?;
        let pairs = random_pairs(&grid, args.pairs, args.seed + i as u64, 0.25)?;
        let mut s = Searcher::new(&grid);
        let (mut astar, mut dijkstra, mut binary) =
            (Runs::default(), Runs::default(), Runs::default());
        let mut ratio = Vec::new();
        let alpha = args.alpha.resolve(grid.width, grid.height);
        let constant = vec![args.wastar_guidance; grid.len()];
        let mut guided: [Guided; 3] = Default::default();
        if let Some((cnn, vit)) = &models {
            cnn.prepare(grid.width, grid.height)?;
            vit.prepare(grid.width, grid.height)?;
        }
        for q in &pairs {
            let sc = &step_costs;
            let (a, ta) = best_of(
                args.repeats,
                &mut s,
                q.start,
                q.goal,
                Mode::CostmapAStar {
                    costs,
                    step_costs: sc,
                },
            )?;
            let (d, td) = best_of(
                args.repeats,
                &mut s,
                q.start,
                q.goal,
                Mode::CostmapDijkstra {
                    costs,
                    step_costs: sc,
                },
            )?;
            let (b, tb) = best_of(args.repeats, &mut s, q.start, q.goal, Mode::AStar)?;
            if a.found != d.found || (a.found && a.cost.to_bits() != d.cost.to_bits()) {
                bail!(
                    "{id}: costmap A* ({}) and Dijkstra ({}) disagree on {:?}",
                    a.cost,
                    d.cost,
                    q
                );
            }
            if a.found && b.found {
                ratio.push(a.cost / b.cost);
            }
            astar.add(&a, ta);
            dijkstra.add(&d, td);
            binary.add(&b, tb);
            let Some((cnn, vit)) = &models else {
                continue;
            };
            for (k, g) in guided.iter_mut().enumerate() {
                if !args.guided.iter().any(|n| n == GUIDED_FLAGS[k]) {
                    continue;
                }
                g.n += 1;
                let t = std::time::Instant::now();
                let inferred = match k {
                    1 => Some(cnn.infer(&grid, q.start, q.goal)?),
                    2 => Some(vit.infer(&grid, q.start, q.goal)?),
                    _ => None,
                };
                let infer_ms = t.elapsed().as_secs_f64() * 1e3;
                let cost = inferred.as_deref().unwrap_or(&constant);
                let mode = Mode::CostmapGuided {
                    cost,
                    alpha,
                    costs,
                    step_costs: sc,
                };
                let (out, ts) = best_of(args.repeats, &mut s, q.start, q.goal, mode)?;
                if !out.found || !a.found {
                    continue;
                }
                let t = std::time::Instant::now();
                let short = shorten_after(&grid, &mode, &out.path, args.shorten_window);
                let shorten_ms = t.elapsed().as_secs_f64() * 1e3;
                validate_path(&grid, &short.path, q.start, q.goal)
                    .map_err(|e| anyhow::anyhow!("{id}: {} path invalid: {e}", GUIDED[k]))?;
                if short.cost > out.cost {
                    bail!("{id}: the shortening made a {} path costlier", GUIDED[k]);
                }
                g.found += 1;
                g.ratio.push(short.cost / a.cost);
                g.search_ratio.push(out.cost / a.cost);
                g.expansions.push(out.expansions as f64);
                g.astar_expansions.push(a.expansions as f64);
                g.astar_ms.push(ta.as_secs_f64() * 1e3);
                g.infer_ms.push(infer_ms);
                g.search_ms.push(ts.as_secs_f64() * 1e3);
                g.shorten_ms.push(shorten_ms);
                g.passes.push(short.passes as f64);
                g.cells_read.push(short.cells_read as f64);
            }
        }
        println!(
            "{:<9} {:>7} | {:>11.0} {:>9.3} {:>7.2} | {:>11.0} {:>9.3} {:>7.2} | {:>7.3} {:>7.3} | {:>11.0} {:>7.2} | {:>9.4}",
            id,
            format!("{}/{}", astar.found, pairs.len()),
            mean(&astar.expansions),
            mean(&astar.ms),
            astar.mexp_s(),
            mean(&dijkstra.expansions),
            mean(&dijkstra.ms),
            dijkstra.mexp_s(),
            mean(&astar.expansions) / mean(&dijkstra.expansions),
            mean(&astar.ms) / mean(&dijkstra.ms),
            mean(&binary.expansions),
            binary.mexp_s(),
            mean(&ratio)
        );
        let mut entry = json!({
            "map": id,
            "pairs": pairs.len(),
            "costmap_astar": astar.json(),
            "costmap_dijkstra": dijkstra.json(),
            "binary_astar": binary.json(),
            "mean_cost_over_octile_length": mean(&ratio),
        });
        if models.is_some() {
            entry["alpha"] = json!(alpha);
            for (name, g) in GUIDED.iter().zip(&guided) {
                entry[*name] = g.json();
            }
            guided_rows.push((id.clone(), mean(&astar.ms), guided));
        }
        report.push(entry);
    }
    if !guided_rows.is_empty() {
        println!();
        println!(
            "guided planners on the same costmaps and pairs (alpha {}, shortening {} cells); ratios against costmap A*",
            args.alpha, args.shorten_window
        );
        println!(
            "{:<9} {:<7} {:>7} | {:>8} {:>8} {:>8} | {:>9} {:>7} | {:>8} {:>8} {:>8} {:>8} | {:>7} {:>7}",
            "map",
            "planner",
            "ok",
            "cost",
            "max",
            "search",
            "exp",
            "exp/A*",
            "infer ms",
            "srch ms",
            "shrt ms",
            "A* ms",
            "t/A*",
            "all/A*"
        );
        for (id, astar_ms, guided) in &guided_rows {
            for (name, g) in GUIDED.iter().zip(guided).filter(|(_, g)| g.n > 0) {
                println!(
                    "{:<9} {:<7} {:>7} | {:>8.4} {:>8.4} {:>8.4} | {:>9.0} {:>7.3} | {:>8.2} {:>8.3} {:>8.3} {:>8.3} | {:>7.3} {:>7.2}",
                    id,
                    name,
                    format!("{}/{}", g.found, g.n),
                    mean(&g.ratio),
                    g.max_ratio(),
                    mean(&g.search_ratio),
                    mean(&g.expansions),
                    mean(&g.expansions) / mean(&g.astar_expansions),
                    mean(&g.infer_ms),
                    mean(&g.search_ms),
                    mean(&g.shorten_ms),
                    astar_ms,
                    g.plan_ms() / mean(&g.astar_ms),
                    g.total_ms() / mean(&g.astar_ms),
                );
            }
        }
    }
    if let Some(p) = &args.json {
        let v = json!({
            "inscribed_radius_m": args.inscribed_radius,
            "inflation_radius_m": args.inflation_radius,
            "cost_scaling_factor": args.cost_scaling_factor,
            "neutral_cost": step_costs.neutral_cost(),
            "cost_factor": step_costs.cost_factor(),
            "seed": args.seed,
            "repeats": args.repeats,
            "vit": args.vit,
            "cnn": args.cnn,
            "inference_threads": args.threads,
            "shorten_window": args.shorten_window,
            "wastar_guidance": args.wastar_guidance,
            "maps": report,
        });
        std::fs::write(p, serde_json::to_string_pretty(&v)? + "\n")
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}
