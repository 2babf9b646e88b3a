//! The exact searches on costmaps: costmap A* against costmap Dijkstra on the five MRPB maps,
//! with the binary A* on the same pairs for the cost of an expansion.
//!
//! Each map is inflated as a costmap with a robot's radii (default Spot's: inscribed 0.25 m,
//! inflation 0.70 m, scaling 10; ROS global_planner's neutral cost 50 and cost factor 3), and
//! `--pairs` start/goal pairs of the paper's protocol are drawn on its passable cells (seed
//! `--seed` + the map's index). Every pair is searched by costmap A*, costmap Dijkstra (which
//! must find the same cost) and binary A* on the same passable grid, each `--repeats` times
//! (the best time counts). The report gives success, mean expansions, mean and median times,
//! expansions per second, and the mean costmap cost against the octile length of the binary
//! path. The learned planners do not plan on costmaps yet (`vitastar plan` refuses them).

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, bail};
use clap::Parser;
use serde_json::json;
use vitastar_bench::stats::{mean, median};
use vitastar_core::costmap::{Costmap, InflationParams};
use vitastar_core::mapio::load_map_yaml;
use vitastar_core::query_pairs::random_pairs;
use vitastar_core::search::{Mode, NoObserver, SearchOutput, SearchParams, Searcher, StepCosts};
use vitastar_core::{Cell, GridOptions};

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
        report.push(json!({
            "map": id,
            "pairs": pairs.len(),
            "costmap_astar": astar.json(),
            "costmap_dijkstra": dijkstra.json(),
            "binary_astar": binary.json(),
            "mean_cost_over_octile_length": mean(&ratio),
        }));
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
            "maps": report,
        });
        std::fs::write(p, serde_json::to_string_pretty(&v)? + "\n")
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}
