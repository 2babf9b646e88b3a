//! The paper's Table 1 on our implementation: the five MRPB maps, random start/goal pairs at the
//! paper's protocol (free cells, Euclidean separation ≥ 0.25 × map diagonal), for A*, N-A* (the
//! CNN guidance model + guided A*) and ViT-A* (the ViT guidance model + guided A*), and for the
//! two planners a user would pick instead: JPS (exact) and wA* (the guided search with a
//! constant guidance, no model).
//!
//! Per map and planner it measures the planning time per query (inference + search, mean and
//! median), the inference and search parts, expansions, path cost against the optimal (A*) cost
//! and the success rate, and prints the paper's seconds beside ours. It writes `table1.md`,
//! `table1.json` and `table1.png` (bar chart) to `--out`.
//!
//! Timing rules: each map's plans are built once before timing (a service does this at start);
//! the planners run one after the other on each pair; the search time is the wall time of the
//! whole `Searcher::search` call (guidance checks and layout included); A* is the project's heap A*, JPS its jump point search.
//!
//! Modules: [`args`] (the command line), [`measure`] (the runs), [`report`] (Markdown, JSON and
//! the chart); the statistics and the chart drawing are the bench library's.

mod args;
mod measure;
mod report;

use std::path::Path;

use anyhow::Context;
use clap::Parser;
use vitastar_guidance::{GuidanceModel, GuidanceOptions};

use crate::args::Args;

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    vitastar_svc::alloc::keep_heap_memory(); // as the CLI and guidance-inference run
    let opts = GuidanceOptions {
        threads: args.threads,
        downsample: args.guidance_downsample,
        ..Default::default()
    };
    let vit = GuidanceModel::load(&args.vit, &opts)
        .with_context(|| format!("loading {}", args.vit.display()))?;
    let cnn = GuidanceModel::load(&args.cnn, &opts)
        .with_context(|| format!("loading {}", args.cnn.display()))?;
    let mut results = Vec::new();
    for (i, name) in args.maps.iter().enumerate() {
        results.push(measure::run_map(&args, i, name, &vit, &cnn)?);
    }
    let md = report::markdown(&args, &results);
    print!("{md}");
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    write(&args.out.join("table1.md"), md.as_bytes())?;
    write(
        &args.out.join("table1.json"),
        serde_json::to_string_pretty(&report::to_json(&args, &results))?.as_bytes(),
    )?;
    write(&args.out.join("table1.png"), &report::figure(&results))?;
    eprintln!("wrote {}/table1.{{md,json,png}}", args.out.display());
    Ok(())
}

fn write(p: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    std::fs::write(p, bytes).with_context(|| format!("writing {}", p.display()))
}
