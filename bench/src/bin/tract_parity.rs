//! Parity benchmark of the inference engine: the same model and the same input tensors in tract
//! (through `vitastar-guidance`) and in onnxruntime (Python, `bench/ort_parity.py`). Prints the
//! largest absolute output difference and the median times side by side per map size, and
//! exits with status 1 when an output differs by more than `--tolerance`.
//!
//! Inputs: per size, a query on the MRPB map of that size (office01 280², room02 360², maze
//! 600², mall 760²; a free synthetic map for other sizes), built with the model's own features
//! and padding. The Python side needs numpy and onnxruntime: `scripts/install-train.sh` prints a
//! python that has them.
//!
//! Timing on a shared machine drifts by tens of percent over seconds, so the two engines are
//! measured in alternating rounds (`--rounds`): onnxruntime's process times every size, then
//! tract times every size, and again. The report gives each engine's median over all its runs
//! and the median and range of the per-round ratios (tract median / onnxruntime median of the
//! same round), which see the same conditions.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Parser;
use serde_json::{Value, json};
use vitastar_bench::stats::median;
use vitastar_core::mapio::load_map_yaml;
use vitastar_core::query_pairs::random_pairs;
use vitastar_core::{Grid, GridOptions, PlanningMap};
use vitastar_guidance::{GuidanceModel, GuidanceOptions};

/// tract vs onnxruntime on one guidance model: equal outputs, median times per map size.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// The ONNX model (with its .json manifest beside it).
    #[arg(long, default_value = "models/vit.onnx", value_name = "FILE")]
    model: PathBuf,
    /// Map sizes (square), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "280,360,600,760")]
    sizes: Vec<u32>,
    /// Thread counts to measure, comma-separated (both engines get the same count).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// Timed runs per size, engine and round (after 2 untimed ones).
    #[arg(long, default_value_t = 10, value_name = "N")]
    repeats: usize,
    /// Alternating rounds (onnxruntime, then tract) per thread count.
    #[arg(long, default_value_t = 3, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=100))]
    rounds: u32,
    /// Largest allowed |tract - onnxruntime| on any output value.
    #[arg(long, default_value_t = 1e-4)]
    tolerance: f32,
    /// Python with numpy and onnxruntime. Default: $VITASTAR_TRAIN_VENV/bin/python, else
    /// ~/.cache/vitastar/train-venv/bin/python (made by scripts/install-train.sh).
    #[arg(long, value_name = "PYTHON")]
    python: Option<PathBuf>,
    /// Folder holding <name>/map.yaml of the MRPB maps.
    #[arg(long, default_value = "maps/mrpb", value_name = "DIR")]
    maps_dir: PathBuf,
    /// Work folder for the exchanged tensors; also receives parity.json and parity.md.
    #[arg(long, default_value = "bench/out/parity", value_name = "DIR")]
    out: PathBuf,
}

fn map_for(size: u32, dir: &Path) -> anyhow::Result<(String, Grid)> {
    let name = match size {
        280 => Some("office01"),
        360 => Some("room02"),
        600 => Some("maze"),
        760 => Some("mall"),
        _ => None,
    };
    match name {
        Some(n) => {
            let p = dir.join(n).join("map.yaml");
            let occ = load_map_yaml(&p).with_context(|| format!("loading {}", p.display()))?;
            Ok((
                n.to_string(),
                PlanningMap::from_occupancy(&occ, &GridOptions::default())?.grid,
            ))
        }
        None => Ok((format!("free{size}"), Grid::from_fn(size, size, |_| true)?)),
    }
}

fn read_f32(p: &Path) -> anyhow::Result<Vec<f32>> {
    let b = std::fs::read(p).with_context(|| format!("reading {}", p.display()))?;
    Ok(b.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}

fn default_python() -> PathBuf {
    let venv = std::env::var_os("VITASTAR_TRAIN_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(std::env::var_os("HOME").unwrap_or_default())
                .join(".cache/vitastar/train-venv")
        });
    venv.join("bin/python")
}

struct Row {
    size: u32,
    map: String,
    padded: (u32, u32),
    threads: usize,
    tract_ms: Vec<f64>,
    ort_ms: Vec<f64>,
    /// Per round: tract's median / onnxruntime's median of that round.
    round_ratios: Vec<f64>,
    prepare_ms: f64,
    max_diff: f32,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    vitastar_svc::alloc::keep_heap_memory(); // as the CLI and guidance-inference run
    let python = args.python.clone().unwrap_or_else(default_python);
    if !python.exists() {
        bail!(
            "python {} not found: run scripts/install-train.sh (it prints the python to use) or pass --python",
            python.display()
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("ort_parity.py");

    // Inputs, built once with the model's own features (1 thread model just for that).
    let probe = GuidanceModel::load(&args.model, &GuidanceOptions::default())
        .with_context(|| format!("loading {}", args.model.display()))?;
    let mut inputs = Vec::new();
    let mut listing = Vec::new();
    for &size in &args.sizes {
        let (map, grid) = map_for(size, &args.maps_dir)?;
        let pair = random_pairs(&grid, 1, size as u64, 0.25)?[0];
        let (x, (pw, ph)) = probe.input_tensor(&grid, pair.start, pair.goal)?;
        let file = format!("in_{size}.f32");
        let bytes: Vec<u8> = x.iter().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(args.out.join(&file), bytes)?;
        listing.push(json!({"name": size.to_string(), "shape": [1, probe.manifest().in_channels(), ph, pw], "file": file}));
        inputs.push((size, map, x, (pw, ph)));
    }
    std::fs::write(
        args.out.join("inputs.json"),
        serde_json::to_string_pretty(&listing)?,
    )?;
    drop(probe);

    let mut rows = Vec::new();
    let mut ort_version = String::new();
    for &threads in &args.threads {
        let model = GuidanceModel::load(
            &args.model,
            &GuidanceOptions {
                threads,
                // The network at the sizes asked for: no coarsening of the input.
                downsample: vitastar_guidance::Downsample::Factor(1),
                ..Default::default()
            },
        )?;
        let first = rows.len();
        for (size, map, _, (pw, ph)) in &inputs {
            let prepare_ms = model.prepare(*pw, *ph)?.as_secs_f64() * 1e3;
            rows.push(Row {
                size: *size,
                map: map.clone(),
                padded: (*pw, *ph),
                threads,
                tract_ms: Vec::new(),
                ort_ms: Vec::new(),
                round_ratios: Vec::new(),
                prepare_ms,
                max_diff: 0.0,
            });
        }
        for round in 0..args.rounds {
            // onnxruntime, in its own process, then tract, on every size.
            let t = Instant::now();
            let res = Command::new(&python)
                .arg(&script)
                .arg("--model")
                .arg(&args.model)
                .arg("--dir")
                .arg(&args.out)
                .arg("--threads")
                .arg(threads.to_string())
                .arg("--repeats")
                .arg(args.repeats.to_string())
                .output()
                .with_context(|| format!("running {} {}", python.display(), script.display()))?;
            if !res.status.success() {
                bail!(
                    "onnxruntime side failed ({}): {}",
                    res.status,
                    String::from_utf8_lossy(&res.stderr)
                );
            }
            let ort: Value = serde_json::from_slice(&res.stdout)
                .context("parsing the onnxruntime side's JSON")?;
            ort_version = ort["onnxruntime"].as_str().unwrap_or("?").to_string();
            eprintln!(
                "round {}/{}: onnxruntime {ort_version}, {threads} thread(s): {:.1} s",
                round + 1,
                args.rounds,
                t.elapsed().as_secs_f64()
            );
            for (k, (size, map, x, (pw, ph))) in inputs.iter().enumerate() {
                let row = &mut rows[first + k];
                let mut out = Vec::new();
                for _ in 0..2 {
                    out = model.run_padded(x.clone(), *pw, *ph)?;
                }
                let mut times = Vec::new();
                for _ in 0..args.repeats {
                    let x = x.clone();
                    let t = Instant::now();
                    out = model.run_padded(x, *pw, *ph)?;
                    times.push(t.elapsed().as_secs_f64() * 1e3);
                }
                let theirs = read_f32(&args.out.join(format!("ort_{size}.f32")))?;
                if theirs.len() != out.len() {
                    bail!(
                        "size {size}: tract gave {} values, onnxruntime {}",
                        out.len(),
                        theirs.len()
                    );
                }
                let max_diff = out
                    .iter()
                    .zip(&theirs)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0f32, f32::max);
                let ort_ms: Vec<f64> = ort["results"][size.to_string()]["ms"]
                    .as_array()
                    .context("onnxruntime timings missing")?
                    .iter()
                    .filter_map(Value::as_f64)
                    .collect();
                eprintln!(
                    "  {size}² ({map}, padded {pw}x{ph}): tract {:.2} ms, onnxruntime {:.2} ms, max diff {max_diff:.2e}",
                    median(&times),
                    median(&ort_ms)
                );
                row.round_ratios.push(median(&times) / median(&ort_ms));
                row.tract_ms.extend(times);
                row.ort_ms.extend(ort_ms);
                row.max_diff = row.max_diff.max(max_diff);
            }
        }
    }

    let md = report(&args, &rows, &ort_version);
    print!("{md}");
    std::fs::write(args.out.join("parity.md"), &md)?;
    let js = json!({
        "model": args.model,
        "tract": vitastar_guidance::tract_version(),
        "onnxruntime": ort_version,
        "rows": rows.iter().map(|r| json!({
            "size": r.size, "map": r.map, "padded": [r.padded.0, r.padded.1], "threads": r.threads,
            "tract_median_ms": median(&r.tract_ms), "ort_median_ms": median(&r.ort_ms),
            "median_round_ratio": median(&r.round_ratios), "round_ratios": r.round_ratios,
            "tract_ms": r.tract_ms, "ort_ms": r.ort_ms, "prepare_ms": r.prepare_ms, "max_abs_diff": r.max_diff,
        })).collect::<Vec<_>>(),
    });
    std::fs::write(
        args.out.join("parity.json"),
        serde_json::to_string_pretty(&js)?,
    )?;
    let worst = rows.iter().map(|r| r.max_diff).fold(0f32, f32::max);
    if worst > args.tolerance {
        bail!(
            "outputs differ: max |tract - onnxruntime| = {worst:.3e} > {:.1e}",
            args.tolerance
        );
    }
    Ok(())
}

fn report(args: &Args, rows: &[Row], ort: &str) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "# tract vs onnxruntime: {}\n", args.model.display());
    let _ = writeln!(
        s,
        "tract {} (vitastar-guidance, one optimised plan per size), onnxruntime {ort} (CPU provider, all graph optimisations); \
         same input tensors; {} alternating rounds (onnxruntime, then tract) of {} timed runs after 2 warm-up runs per size and engine; \
         medians over all runs; `tract / ort`: the ratio of those medians; `round ratios`: the median and range of the ratios of each round's medians. Command: `{}`\n",
        vitastar_guidance::tract_version(),
        args.rounds,
        args.repeats,
        std::env::args().collect::<Vec<_>>().join(" ")
    );
    let _ = writeln!(
        s,
        "| size | map | padded | threads | tract median ms | tract min ms | onnxruntime median ms | tract / ort | round ratios: median (min–max) | plan build ms | max abs diff |"
    );
    let _ = writeln!(s, "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let (t, o) = (median(&r.tract_ms), median(&r.ort_ms));
        let _ = writeln!(
            s,
            "| {}² | {} | {}x{} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} ({:.2}–{:.2}) | {:.1} | {:.2e} |",
            r.size,
            r.map,
            r.padded.0,
            r.padded.1,
            r.threads,
            t,
            r.tract_ms.iter().cloned().fold(f64::INFINITY, f64::min),
            o,
            t / o,
            median(&r.round_ratios),
            r.round_ratios.iter().cloned().fold(f64::INFINITY, f64::min),
            r.round_ratios.iter().cloned().fold(0.0, f64::max),
            r.prepare_ms,
            r.max_diff
        );
    }
    s
}
