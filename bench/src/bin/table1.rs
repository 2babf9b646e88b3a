//! The paper's Table 1 on our implementation: the five MRPB maps, random start/goal pairs at the
//! paper's protocol (free cells, Euclidean separation ≥ 0.25 × map diagonal), for A*, N-A* (the
//! CNN guidance model + guided A*) and ViT-A* (the ViT guidance model + guided A*).
//!
//! Per map and planner it measures the planning time per query (inference + search, mean and
//! median), the inference and search parts, expansions, path cost against the optimal (A*) cost
//! and the success rate, and prints the paper's seconds beside ours. It writes `table1.md`,
//! `table1.json` and `table1.png` (bar chart) to `--out`.
//!
//! Timing rules: each map's plans are built once before timing (a service does this at start);
//! the planners run one after the other on each pair; the search time is the wall time of the
//! whole `Searcher::search` call (guidance checks and layout included); A* is the project's heap A*.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Parser;
use serde_json::json;
use vitastar_core::mapio::load_map_yaml;
use vitastar_core::protocol::random_pairs;
use vitastar_core::search::shorten::shorten_after;
use vitastar_core::search::{Alpha, Mode, NoObserver, SearchOutput, SearchParams, validate_path};
use vitastar_core::{Grid, GridOptions, PlanningMap, Searcher};
use vitastar_guidance::{GuidanceModel, GuidanceOptions};

/// The paper's Table 1 planning times in seconds: (map, ViT-A*, N-A*, A*).
const PAPER_S: [(&str, f64, f64, f64); 5] = [
    ("office01", 5.68, 4.70, 6.03),
    ("room02", 17.31, 14.73, 17.51),
    ("office02", 4.81, 5.17, 15.59),
    ("maze", 69.97, 75.20, 84.84),
    ("mall", 12.73, 16.57, 36.24),
];

/// Reproduce the paper's Table 1 (A*, N-A*, ViT-A* on the MRPB maps) and write a report.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// Folder holding <name>/map.yaml for every map.
    #[arg(long, default_value = "maps/mrpb", value_name = "DIR")]
    maps_dir: PathBuf,
    /// Maps to run, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "office01,room02,office02,maze,mall"
    )]
    maps: Vec<String>,
    /// Random start/goal pairs per map.
    #[arg(long, default_value_t = 25, value_name = "N")]
    pairs: usize,
    /// Seed of the pairs (map i uses seed + i).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Minimum start-goal distance as a fraction of the map diagonal.
    #[arg(long, default_value_t = 0.25, value_name = "FRACTION")]
    min_separation: f64,
    /// ViT guidance model (ONNX, with its .json manifest beside it).
    #[arg(long, default_value = "models/vit.onnx", value_name = "FILE")]
    vit: PathBuf,
    /// CNN guidance model (ONNX, with its .json manifest beside it).
    #[arg(long, default_value = "models/cnn.onnx", value_name = "FILE")]
    cnn: PathBuf,
    /// Threads for inference (tract's matrix kernels).
    #[arg(long, default_value_t = 2, value_name = "N")]
    threads: usize,
    /// Weight α of g in the guided key: `auto` (the planners' default: by map size, 0.5 on maps
    /// of 128 cells a side or more, as all five MRPB maps are) or a number in [0, 1].
    #[arg(long, default_value = "auto", value_name = "auto|A")]
    alpha: Alpha,
    /// Lookahead of the path shortening after each search, in path cells (0 = off), as the
    /// planners run it (`vitastar plan --shorten-window`).
    #[arg(long, default_value_t = vitastar_core::search::shorten::DEFAULT_WINDOW, value_name = "CELLS")]
    shorten_window: usize,
    /// Output folder for table1.md, table1.json and table1.png.
    #[arg(long, default_value = "bench/out/table1", value_name = "DIR")]
    out: PathBuf,
    /// Free-form description of the machine, written into the report.
    #[arg(long, default_value = "", value_name = "TEXT")]
    machine: String,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum P {
    AStar,
    Cnn,
    Vit,
}
const PLANNERS: [P; 3] = [P::AStar, P::Cnn, P::Vit];
impl P {
    fn label(self) -> &'static str {
        match self {
            P::AStar => "A*",
            P::Cnn => "N-A*",
            P::Vit => "ViT-A*",
        }
    }
}

#[derive(Default, Clone)]
struct Series {
    total_ms: Vec<f64>,
    infer_ms: Vec<f64>,
    /// Parts of `infer_ms`: building the input features, running the network.
    features_ms: Vec<f64>,
    network_ms: Vec<f64>,
    search_ms: Vec<f64>,
    shorten_ms: Vec<f64>,
    expansions: Vec<f64>,
    cost_ratio: Vec<f64>,
    /// Cost ratio of the search's own path (before the shortening).
    search_cost_ratio: Vec<f64>,
    optimal: usize,
    /// Queries whose search path (before the shortening) is optimal.
    search_optimal: usize,
    ok: usize,
    n: usize,
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// The mean of a part of the inference time, or "-" for a planner without inference.
fn part(v: &[f64]) -> String {
    if v.is_empty() {
        "-".into()
    } else {
        format!("{:.2}", mean(v))
    }
}

fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

struct MapResult {
    name: String,
    width: u32,
    height: u32,
    /// The α of the guided searches on this map (`--alpha` resolved for its size).
    alpha: f64,
    free: usize,
    prepare_ms: [f64; 2],
    series: [Series; 3],
}

fn timed_search(
    s: &mut Searcher,
    grid: &Grid,
    p: vitastar_core::protocol::Pair,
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

fn run_map(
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
    let pairs = random_pairs(
        grid,
        args.pairs,
        args.seed + idx as u64,
        args.min_separation,
    )?;
    let mut searcher = Searcher::new(grid);
    let alpha = args.alpha.resolve(grid.width, grid.height);
    // Build each model's plan for this size before timing.
    let prepare_ms = [
        cnn.prepare(grid.width, grid.height)?.as_secs_f64() * 1e3,
        vit.prepare(grid.width, grid.height)?.as_secs_f64() * 1e3,
    ];
    let mut series: [Series; 3] = Default::default();
    for (i, &pair) in pairs.iter().enumerate() {
        let (exact, astar_ms) = timed_search(&mut searcher, grid, pair, Mode::AStar)?;
        if !exact.found {
            bail!("{name}: pair {i} has no path (the protocol draws connected pairs only)");
        }
        for (k, &p) in PLANNERS.iter().enumerate() {
            let s = &mut series[k];
            s.n += 1;
            let (guidance, infer_ms) = match p {
                P::AStar => (None, 0.0),
                P::Cnn | P::Vit => {
                    let model = if p == P::Cnn { cnn } else { vit };
                    let t = Instant::now();
                    let (cost, stats) = model.infer_with_stats(grid, pair.start, pair.goal)?;
                    let infer_ms = t.elapsed().as_secs_f64() * 1e3;
                    s.features_ms.push(stats.features.as_secs_f64() * 1e3);
                    s.network_ms.push(stats.run.as_secs_f64() * 1e3);
                    (Some(cost), infer_ms)
                }
            };
            let mode = match &guidance {
                Some(cost) => Mode::Guided { cost, alpha },
                None => Mode::AStar,
            };
            let (out, search_ms) = if mode.is_exact() {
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

fn paper(name: &str) -> Option<[f64; 3]> {
    PAPER_S
        .iter()
        .find(|r| r.0 == name)
        .map(|r| [r.3, r.2, r.1]) // A*, N-A*, ViT-A*
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    vitastar_core::alloc::keep_heap_memory(); // as the CLI and guidance-inference run
    let opts = GuidanceOptions {
        threads: args.threads,
        ..Default::default()
    };
    let vit = GuidanceModel::load(&args.vit, &opts)
        .with_context(|| format!("loading {}", args.vit.display()))?;
    let cnn = GuidanceModel::load(&args.cnn, &opts)
        .with_context(|| format!("loading {}", args.cnn.display()))?;
    let mut results = Vec::new();
    for (i, name) in args.maps.iter().enumerate() {
        results.push(run_map(&args, i, name, &vit, &cnn)?);
    }
    let md = markdown(&args, &results);
    print!("{md}");
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    write(&args.out.join("table1.md"), md.as_bytes())?;
    write(
        &args.out.join("table1.json"),
        serde_json::to_string_pretty(&to_json(&args, &results))?.as_bytes(),
    )?;
    write(&args.out.join("table1.png"), &figure(&results))?;
    eprintln!("wrote {}/table1.{{md,json,png}}", args.out.display());
    Ok(())
}

fn write(p: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    std::fs::write(p, bytes).with_context(|| format!("writing {}", p.display()))
}

fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

/// `--alpha` as the protocol text states it: the setting, and with `auto` the α it took.
fn alpha_text(args: &Args, results: &[MapResult]) -> String {
    let mut taken: Vec<f64> = results.iter().map(|r| r.alpha).collect();
    taken.sort_by(f64::total_cmp);
    taken.dedup();
    match args.alpha {
        Alpha::BySize => {
            let list: Vec<String> = taken.iter().map(|a| a.to_string()).collect();
            format!("auto (by map size; here {})", list.join(", "))
        }
        Alpha::Fixed(a) => a.to_string(),
    }
}

fn markdown(args: &Args, results: &[MapResult]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "# Table 1: planning time on the MRPB maps\n");
    let _ = writeln!(s, "Command: `{}`\n", command_line());
    if !args.machine.is_empty() {
        let _ = writeln!(s, "Machine: {}\n", args.machine);
    }
    let _ = writeln!(
        s,
        "Protocol: {} random start/goal pairs per map (free cells in one component, Euclidean separation >= {} x diagonal, seed {} + map index); \
         unknown cells are obstacles; inference threads {}; alpha {}; path shortening lookahead {} path cells. Planning time = guidance inference + guided search \
         + path shortening (A*: search only, its path being optimal); the inference is split into building the input features and running the network \
         (the rest: reading and checking the output). Plans for each map size are built once before timing (listed below the table). Cost ratio: path cost / optimal (A*) cost, after the shortening; \
         `opt`: share of queries whose path is optimal; `search path`: the cost ratio and `opt` of the search's own path, before the shortening.\n",
        args.pairs,
        args.min_separation,
        args.seed,
        args.threads,
        alpha_text(args, results),
        args.shorten_window
    );
    let _ = writeln!(
        s,
        "| map | size | planner | ok | time mean ms | time median ms | inference ms | (features ms | network ms) | search ms | shorten ms | expansions | exp. vs A* | cost ratio | opt | search path: cost ratio, opt | paper s | paper / ours |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for r in results {
        let paper = paper(&r.name);
        let a_exp = mean(&r.series[0].expansions);
        for (k, p) in PLANNERS.iter().enumerate() {
            let x = &r.series[k];
            let t = mean(&x.total_ms);
            let ps = paper.map(|v| v[k]);
            let _ = writeln!(
                s,
                "| {} | {}² | {} | {}/{} | {:.2} | {:.2} | {:.2} | {} | {} | {:.2} | {:.3} | {:.0} | {:.3} | {:.4} | {}/{} | {:.4}, {}/{} | {} | {} |",
                r.name,
                r.width,
                p.label(),
                x.ok,
                x.n,
                t,
                median(&x.total_ms),
                mean(&x.infer_ms),
                part(&x.features_ms),
                part(&x.network_ms),
                mean(&x.search_ms),
                mean(&x.shorten_ms),
                mean(&x.expansions),
                mean(&x.expansions) / a_exp,
                mean(&x.cost_ratio),
                x.optimal,
                x.n,
                mean(&x.search_cost_ratio),
                x.search_optimal,
                x.n,
                ps.map(|v| format!("{v:.2}")).unwrap_or_else(|| "-".into()),
                ps.map(|v| format!("{:.0}x", v * 1e3 / t))
                    .unwrap_or_else(|| "-".into()),
            );
        }
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Plan preparation per map (once per size, not in the times above): {}\n",
        {
            results
                .iter()
                .map(|r| {
                    format!(
                        "{} N-A* {:.0} ms, ViT-A* {:.0} ms",
                        r.name, r.prepare_ms[0], r.prepare_ms[1]
                    )
                })
                .collect::<Vec<_>>()
                .join("; ")
        }
    );
    let _ = writeln!(s, "## Claims\n");
    for r in results {
        let (a, c, v) = (
            mean(&r.series[0].total_ms),
            mean(&r.series[1].total_ms),
            mean(&r.series[2].total_ms),
        );
        let _ = writeln!(
            s,
            "- {}: ViT-A* mean {:.2} ms vs A* {:.2} ms ({}), vs N-A* {:.2} ms; median ViT-A* {:.2} ms vs A* {:.2} ms.",
            r.name,
            v,
            a,
            if v < a {
                format!("ViT-A* faster, {:.2}x", a / v)
            } else {
                format!("ViT-A* slower, {:.2}x", v / a)
            },
            c,
            median(&r.series[2].total_ms),
            median(&r.series[0].total_ms)
        );
    }
    if let Some(m) = results.iter().find(|r| r.name == "mall") {
        let v = mean(&m.series[2].total_ms);
        let _ = writeln!(
            s,
            "- mall: the paper's ViT-A* took 12.73 s per query; ours takes {:.2} ms: {:.0}x less (ratio ours / paper = {:.2e}).",
            v,
            12.73e3 / v,
            v / 12.73e3
        );
    }
    s
}

fn to_json(args: &Args, results: &[MapResult]) -> serde_json::Value {
    json!({
        "command": command_line(),
        "machine": args.machine,
        "pairs": args.pairs,
        "seed": args.seed,
        "min_separation": args.min_separation,
        "threads": args.threads,
        "alpha": args.alpha.to_string(),
        "shorten_window": args.shorten_window,
        "maps": results.iter().map(|r| json!({
            "name": r.name,
            "width": r.width,
            "height": r.height,
            "alpha": r.alpha,
            "free_cells": r.free,
            "prepare_ms": {"cnn": r.prepare_ms[0], "vit": r.prepare_ms[1]},
            "paper_s": paper(&r.name).map(|v| json!({"astar": v[0], "cnn": v[1], "vit": v[2]})),
            "planners": PLANNERS.iter().enumerate().map(|(k, p)| {
                let x = &r.series[k];
                json!({
                    "planner": p.label(),
                    "queries": x.n,
                    "succeeded": x.ok,
                    "optimal": x.optimal,
                    "search_optimal": x.search_optimal,
                    "mean_total_ms": mean(&x.total_ms),
                    "median_total_ms": median(&x.total_ms),
                    "mean_inference_ms": mean(&x.infer_ms),
                    "mean_features_ms": mean(&x.features_ms),
                    "mean_network_ms": mean(&x.network_ms),
                    "mean_search_ms": mean(&x.search_ms),
                    "mean_shorten_ms": mean(&x.shorten_ms),
                    "mean_expansions": mean(&x.expansions),
                    "mean_cost_ratio": mean(&x.cost_ratio),
                    "mean_search_cost_ratio": mean(&x.search_cost_ratio),
                    "total_ms": x.total_ms,
                    "expansions": x.expansions,
                })
            }).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    })
}

// ----------------------------------------------------------------------------------------------
// The figure: per map, three bars (A*, N-A*, ViT-A*) of mean planning time in ms on a log scale,
// with median ticks; drawn with a small built-in bitmap font so no font files are needed.

const COLORS: [[u8; 3]; 3] = [[90, 90, 90], [230, 140, 20], [30, 110, 220]];

struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            px: vec![255; w * h * 3],
        }
    }
    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let i = (y as usize * self.w + x as usize) * 3;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }
    fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: [u8; 3]) {
        for y in y0.min(y1)..y0.max(y1) {
            for x in x0.min(x1)..x0.max(x1) {
                self.set(x, y, c);
            }
        }
    }
    fn text(&mut self, x: i64, y: i64, s: &str, scale: i64, c: [u8; 3]) {
        let mut cx = x;
        for ch in s.chars() {
            let g = glyph(ch);
            for (row, bits) in g.iter().enumerate() {
                for col in 0..5 {
                    if bits & (0x10 >> col) != 0 {
                        self.rect(
                            cx + col * scale,
                            y + row as i64 * scale,
                            cx + (col + 1) * scale,
                            y + (row as i64 + 1) * scale,
                            c,
                        );
                    }
                }
            }
            cx += 6 * scale;
        }
    }
    fn png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.w as u32, self.h as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut wr = enc.write_header().expect("png header");
            wr.write_image_data(&self.px).expect("png data");
        }
        out
    }
}

fn figure(results: &[MapResult]) -> Vec<u8> {
    let (w, h) = (200 + 230 * results.len().max(1), 520);
    let mut cv = Canvas::new(w, h);
    let (left, top, bottom) = (110i64, 60i64, 440i64);
    let right = w as i64 - 30;
    // Log scale from 0.1 ms to 10^5 ms.
    let (lo, hi) = (-1.0f64, 5.0f64);
    let y_of = |ms: f64| -> i64 {
        let l = ms.max(1e-3).log10().clamp(lo, hi);
        bottom - ((l - lo) / (hi - lo) * (bottom - top) as f64) as i64
    };
    cv.text(
        left,
        15,
        "PLANNING TIME PER QUERY (MS, LOG SCALE): MEAN BARS, MEDIAN TICKS",
        2,
        [0, 0, 0],
    );
    for e in -1..=5 {
        let y = y_of(10f64.powi(e));
        cv.rect(left, y, right, y + 1, [215, 215, 215]);
        let label = if e < 0 {
            "0.1".to_string()
        } else {
            format!("{}", 10u64.pow(e as u32))
        };
        cv.text(
            left - 10 - 12 * label.len() as i64,
            y - 7,
            &label,
            2,
            [0, 0, 0],
        );
    }
    cv.rect(left, top, left + 2, bottom, [0, 0, 0]);
    cv.rect(left, bottom, right, bottom + 2, [0, 0, 0]);
    for (i, r) in results.iter().enumerate() {
        let x0 = left + 30 + i as i64 * 230;
        for (k, (series, color)) in r.series.iter().zip(COLORS).enumerate() {
            let x = x0 + k as i64 * 60;
            let m = mean(&series.total_ms);
            if m.is_finite() {
                cv.rect(x, y_of(m), x + 50, bottom, color);
                let md = y_of(median(&series.total_ms));
                cv.rect(x - 4, md - 1, x + 54, md + 2, [0, 0, 0]);
                let label = if m >= 100.0 {
                    format!("{m:.0}")
                } else {
                    format!("{m:.1}")
                };
                cv.text(
                    x + 25 - 6 * label.len() as i64,
                    y_of(m) - 20,
                    &label,
                    2,
                    [0, 0, 0],
                );
            }
        }
        cv.text(x0 + 10, bottom + 15, &r.name.to_uppercase(), 3, [0, 0, 0]);
    }
    // Legend.
    for (k, p) in PLANNERS.iter().enumerate() {
        let x = left + 20 + k as i64 * 200;
        cv.rect(x, h as i64 - 35, x + 24, h as i64 - 15, COLORS[k]);
        cv.text(
            x + 32,
            h as i64 - 32,
            &p.label().to_uppercase(),
            2,
            [0, 0, 0],
        );
    }
    cv.png()
}

/// A 5×7 bitmap font for the characters the figure uses (upper case, digits, a few signs).
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        '.' => [0, 0, 0, 0, 0, 0x0C, 0x0C],
        ',' => [0, 0, 0, 0, 0x0C, 0x04, 0x08],
        ':' => [0, 0x0C, 0x0C, 0, 0x0C, 0x0C, 0],
        '-' => [0, 0, 0, 0x1F, 0, 0, 0],
        '*' => [0, 0x04, 0x15, 0x0E, 0x15, 0x04, 0],
        '(' => [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02],
        ')' => [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
        '/' => [0x01, 0x01, 0x02, 0x04, 0x08, 0x10, 0x10],
        _ => [0; 7],
    }
}
