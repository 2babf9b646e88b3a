//! The report of `table1`: the Markdown table with its protocol and claims, the JSON with every
//! sample, and the bar chart.

use serde_json::json;
use vitastar_bench::chart::{Bar, Group, log_bar_chart};
use vitastar_bench::stats::{mean, median};
use vitastar_core::search::Alpha;

use crate::args::Args;
use crate::measure::{MapResult, PLANNERS};
use vitastar_proto::Planner;

/// The paper's Table 1 planning times in seconds: (map, ViT-A*, N-A*, A*).
const PAPER_S: [(&str, f64, f64, f64); 5] = [
    ("office01", 5.68, 4.70, 6.03),
    ("room02", 17.31, 14.73, 17.51),
    ("office02", 4.81, 5.17, 15.59),
    ("maze", 69.97, 75.20, 84.84),
    ("mall", 12.73, 16.57, 36.24),
];

/// The paper's seconds for a map and planner (the paper has A*, N-A* and ViT-A* only).
fn paper(name: &str, p: Planner) -> Option<f64> {
    let row = PAPER_S.iter().find(|r| r.0 == name)?;
    match p {
        Planner::Astar => Some(row.3),
        Planner::Cnn => Some(row.2),
        Planner::Vit => Some(row.1),
        _ => None,
    }
}

/// The mean of a part of the inference time, or "-" for a planner without inference.
fn mean_or_dash(v: &[f64]) -> String {
    if v.is_empty() {
        "-".into()
    } else {
        format!("{:.2}", mean(v))
    }
}

/// Neural A*'s metrics of one planner on one map, ×100: `opt` the share of its queries whose
/// path is optimal, `exp` the mean over its queries of max(1 − E/E_A*, 0) (E its expansions,
/// E_A* plain A*'s on the same query), `hmean` the harmonic mean of the two.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeuralAstarScores {
    pub opt: f64,
    pub exp: f64,
    pub hmean: f64,
}

/// The scores of `optimal` optimal paths out of `expansions.len()` queries, whose expansions
/// are `expansions` against A*'s `astar` (same queries, same order).
pub fn neural_astar_scores(optimal: usize, expansions: &[f64], astar: &[f64]) -> NeuralAstarScores {
    let n = expansions.len().max(1) as f64;
    let opt = optimal as f64 / n;
    let exp = expansions
        .iter()
        .zip(astar)
        .map(|(&e, &a)| (1.0 - e / a.max(1.0)).max(0.0))
        .sum::<f64>()
        / n;
    // Neural A*'s harmonic mean, with its guard against a zero term.
    let eps = 1e-10;
    let hmean = 2.0 / (1.0 / (opt + eps) + 1.0 / (exp + eps));
    NeuralAstarScores {
        opt: opt * 100.0,
        exp: exp * 100.0,
        hmean: hmean * 100.0,
    }
}

/// Neural A*'s scores of a planner on a map: the search's own paths, then the shortened ones
/// (the same Exp: the shortening expands nothing).
fn scores_of(r: &MapResult, x: &crate::measure::Series) -> (NeuralAstarScores, NeuralAstarScores) {
    let a = &r.of(Planner::Astar).expansions;
    (
        neural_astar_scores(x.search_optimal, &x.expansions, a),
        neural_astar_scores(x.optimal, &x.expansions, a),
    )
}

/// The command line of this run, as the report states it.
fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

/// `--guidance-downsample` as the protocol text states it: the setting and, with `auto`, the
/// factor each map took.
fn downsample_text(args: &Args, results: &[MapResult]) -> String {
    match args.guidance_downsample {
        vitastar_guidance::Downsample::Auto => {
            let list: Vec<String> = results
                .iter()
                .map(|r| {
                    format!(
                        "{} {}",
                        r.name,
                        args.guidance_downsample.factor(r.width, r.height)
                    )
                })
                .collect();
            format!("auto (by map size; here {})", list.join(", "))
        }
        fixed => fixed.to_string(),
    }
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

/// The report's Markdown: command, machine, protocol, the table and the claims.
pub fn markdown(args: &Args, results: &[MapResult]) -> String {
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
         unknown cells are obstacles; inference threads {}; guidance downsampling {} (the networks' input resolution divisor); alpha {}; path shortening lookahead {} path cells. Planning time = guidance inference + guided search \
         + path shortening (A*: search only, its path being optimal); the inference is split into building the input features and running the network \
         (the rest: reading and checking the output). Plans for each map size are built once before timing (listed below the table). Cost ratio: path cost / optimal (A*) cost, after the shortening; \
         `opt`: share of queries whose path is optimal; `search path`: the cost ratio and `opt` of the search's own path, before the shortening.\n",
        args.pair_args.pairs,
        args.pair_args.min_separation,
        args.pair_args.seed,
        args.threads,
        downsample_text(args, results),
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
        let a_exp = mean(&r.of(Planner::Astar).expansions);
        for (k, p) in PLANNERS.iter().enumerate() {
            let x = &r.series[k];
            let t = mean(&x.total_ms);
            let ps = paper(&r.name, *p);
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
                mean_or_dash(&x.features_ms),
                mean_or_dash(&x.network_ms),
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
        "Neural A*'s metrics on each map (x100 over its queries; Opt: optimal paths, Exp: mean of max(1 - E/E_A*, 0), \
         Hmean: their harmonic mean), on the search's own paths (Neural A*'s protocol, no shortening) beside the shortened ones \
         (the same Exp):\n"
    );
    let _ = writeln!(
        s,
        "| map | planner | Exp | search path: Opt | search path: Hmean | shortened: Opt | shortened: Hmean |"
    );
    let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|");
    for r in results {
        for (k, p) in PLANNERS.iter().enumerate() {
            let (raw, short) = scores_of(r, &r.series[k]);
            let _ = writeln!(
                s,
                "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
                r.name,
                p.label(),
                raw.exp,
                raw.opt,
                raw.hmean,
                short.opt,
                short.hmean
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
            mean(&r.of(Planner::Astar).total_ms),
            mean(&r.of(Planner::Cnn).total_ms),
            mean(&r.of(Planner::Vit).total_ms),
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
            median(&r.of(Planner::Vit).total_ms),
            median(&r.of(Planner::Astar).total_ms)
        );
    }
    if let Some(m) = results.iter().find(|r| r.name == "mall") {
        let v = mean(&m.of(Planner::Vit).total_ms);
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

/// The report's JSON: the settings, and per map and planner the summary and every sample.
pub fn to_json(args: &Args, results: &[MapResult]) -> serde_json::Value {
    json!({
        "command": command_line(),
        "machine": args.machine,
        "pairs": args.pair_args.pairs,
        "seed": args.pair_args.seed,
        "min_separation": args.pair_args.min_separation,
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
            "paper_s": paper(&r.name, Planner::Astar).map(|a| json!({
                "astar": a,
                "cnn": paper(&r.name, Planner::Cnn),
                "vit": paper(&r.name, Planner::Vit),
            })),
            "planners": PLANNERS.iter().enumerate().map(|(k, p)| {
                let x = &r.series[k];
                let (raw, short) = scores_of(r, x);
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
                    "neural_astar": {
                        "exp": raw.exp,
                        "search_path": {"opt": raw.opt, "hmean": raw.hmean},
                        "shortened": {"opt": short.opt, "hmean": short.hmean},
                    },
                    "total_ms": x.total_ms,
                    "expansions": x.expansions,
                })
            }).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    })
}

/// The chart: per map, a bar per planner of the mean planning time, with a tick at the median.
pub fn figure(results: &[MapResult]) -> Vec<u8> {
    let groups: Vec<Group> = results
        .iter()
        .map(|r| Group {
            label: r.name.clone(),
            bars: r
                .series
                .iter()
                .map(|x| Bar {
                    mean: mean(&x.total_ms),
                    median: median(&x.total_ms),
                })
                .collect(),
        })
        .collect();
    let legend = PLANNERS.map(|p| p.label());
    log_bar_chart(
        "PLANNING TIME PER QUERY (MS, LOG SCALE): MEAN BARS, MEDIAN TICKS",
        &groups,
        &legend,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neural_astar_scores_follow_the_paper_definitions() {
        // Two of four paths optimal; expansions 50, 100, 150, 25 against A*'s 100 each:
        // reductions 0.5, 0, 0 (clipped from -0.5), 0.75 -> Exp 0.3125.
        let s = neural_astar_scores(2, &[50.0, 100.0, 150.0, 25.0], &[100.0; 4]);
        assert!((s.opt - 50.0).abs() < 1e-9, "{s:?}");
        assert!((s.exp - 31.25).abs() < 1e-9, "{s:?}");
        let h = 2.0 / (1.0 / 0.5 + 1.0 / 0.3125) * 100.0;
        assert!((s.hmean - h).abs() < 1e-6, "{s:?}");
        // Plain A* itself: every path optimal, no reduction, Hmean 0.
        let a = neural_astar_scores(3, &[7.0, 9.0, 4.0], &[7.0, 9.0, 4.0]);
        assert_eq!((a.opt, a.exp), (100.0, 0.0));
        assert!(a.hmean < 1e-6, "{a:?}");
    }
}
