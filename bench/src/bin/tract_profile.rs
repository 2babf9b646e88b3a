//! Where tract's time goes in a guidance model: runs the ONNX model at one map size on one
//! thread, timing every node of the optimised plan, and prints the median total, the time per
//! operator type and the slowest nodes (means over the timed runs). The input is a fixed
//! pseudo-random tensor of the model's shape: the models have no data-dependent control flow,
//! so their cost does not depend on the values. For tract against onnxruntime on real inputs,
//! see `tract_parity`.
//!
//! Usage: `tract_profile [--model models/vit.onnx] [--size 760] [--repeats 10] [--top 25]`.
//! Exit codes: 0 profile printed; 1 the model could not be read or run; 2 bad arguments.

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Parser;
use tract_onnx::prelude::*;
use vitastar_guidance::Manifest;

/// Per-node profile of a guidance model in tract.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// The ONNX model (with its .json manifest beside it: channels and size multiple).
    #[arg(long, default_value = "models/vit.onnx", value_name = "FILE")]
    model: PathBuf,
    /// Map side in cells (square); padded up to the model's size multiple as at run time.
    #[arg(long, default_value_t = 760, value_name = "CELLS")]
    size: u32,
    /// Timed runs (after 2 untimed ones).
    #[arg(long, default_value_t = 10, value_name = "N")]
    repeats: usize,
    /// Slowest nodes listed.
    #[arg(long, default_value_t = 25, value_name = "N")]
    top: usize,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    if args.repeats == 0 || args.size == 0 {
        eprintln!("error: --repeats and --size must be at least 1");
        std::process::exit(2);
    }
    let manifest_path = vitastar_guidance::manifest_path(&args.model);
    let text = std::fs::read_to_string(&manifest_path)
        .with_context(|| format!("cannot read {}", manifest_path.display()))?;
    let manifest = Manifest::from_json(&text).map_err(|e| anyhow::anyhow!("{e}"))?;
    let c = manifest.in_channels();
    let m = manifest.size_multiple.max(1) as usize;
    let side = (args.size as usize).div_ceil(m) * m;
    let t = Instant::now();
    let plan = tract_onnx::onnx()
        .model_for_path(&args.model)
        .with_context(|| format!("cannot read {}", args.model.display()))?
        .with_input_fact(0, f32::fact([1, c, side, side]).into())?
        .into_optimized()?
        .into_runnable()?;
    println!(
        "{}: {} nodes optimised for 1x{c}x{side}x{side} in {:.0} ms; 1 thread, {} timed runs",
        args.model.display(),
        plan.model().nodes().len(),
        ms(t.elapsed()),
        args.repeats
    );
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let data: Vec<f32> = (0..c * side * side)
        .map(|_| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 40) as f32 / (1u64 << 24) as f32
        })
        .collect();
    let input = Tensor::from_shape(&[1, c, side, side], &data)?;
    let mut totals = Vec::new();
    let mut by_op: HashMap<String, (Duration, usize)> = HashMap::new();
    let mut by_node: HashMap<usize, (String, String, Duration)> = HashMap::new();
    for run in 0..args.repeats + 2 {
        let mut state = tract_core::plan::SimpleState::new(&plan)?;
        let mut times: Vec<(usize, Duration)> = Vec::new();
        let t0 = Instant::now();
        state.run_plan_with_eval(
            tvec!(input.clone().into_tvalue()),
            |ctx, st, node, inputs| {
                let t = Instant::now();
                let out = tract_core::plan::eval(ctx, st, node, inputs);
                times.push((node.id, t.elapsed()));
                out
            },
        )?;
        let total = t0.elapsed();
        if run < 2 {
            continue;
        }
        totals.push(total);
        for (id, d) in times {
            let node = plan.model().node(id);
            let op = node.op().name().to_string();
            let e = by_op.entry(op.clone()).or_default();
            e.0 += d;
            e.1 += 1;
            by_node
                .entry(id)
                .or_insert_with(|| (op, node.name.clone(), Duration::ZERO))
                .2 += d;
        }
    }
    totals.sort();
    let n = args.repeats as f64;
    let median = totals[totals.len() / 2];
    let timed: Duration = by_node.values().map(|v| v.2).sum();
    println!(
        "total: median {:.2} ms (min {:.2}, max {:.2}); nodes account for {:.2} ms a run",
        ms(median),
        ms(totals[0]),
        ms(*totals.last().unwrap()),
        ms(timed) / n
    );
    let mut ops: Vec<_> = by_op.into_iter().collect();
    ops.sort_by_key(|o| std::cmp::Reverse(o.1.0));
    println!("\nby operator (mean ms a run, nodes, share):");
    for (op, (d, count)) in &ops {
        println!(
            "  {:>8.2}  {:>4}  {:>5.1} %  {op}",
            ms(*d) / n,
            *count as f64 / n,
            100.0 * d.as_secs_f64() / timed.as_secs_f64()
        );
    }
    let mut nodes: Vec<_> = by_node.into_iter().collect();
    nodes.sort_by_key(|n| std::cmp::Reverse(n.1.2));
    println!("\nslowest nodes (mean ms a run):");
    for (id, (op, name, d)) in nodes.iter().take(args.top) {
        println!("  {:>8.2}  #{id:<4} {name}  [{op}]", ms(*d) / n);
    }
    Ok(())
}
