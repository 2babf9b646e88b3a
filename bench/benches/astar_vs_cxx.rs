//! A* speed against a plain C++ binary-heap A* (bench/benches/astar_baseline.cpp, built here
//! with the system compiler), on the same maps and start/goal pairs, in the same run.
//!
//! Prints per map: mean expansions, mean and median per-query time of both, the speed-up (C++
//! time / ours), expansions per second, and checks that every cost is identical. A second table
//! sets jump point search (`Mode::Jps`) against our A* on the same pairs: per-query wall time,
//! jump points, scanned cells, the one-off bit-line preparation and its memory, the speed-up,
//! and checks that every JPS path has A*'s length (the same straight and diagonal step counts).
//!
//! `cargo bench -p vitastar-bench --bench astar_vs_cxx [-- OPTIONS]` with options
//! `--maps a.yaml,b.yaml` (default: the five bundled MRPB maps), `--pairs N` (25), `--seed S` (0),
//! `--min-separation F` (0.25 × diagonal), `--repeats R` (5; the per-query median is kept for
//! both), `--cxx COMPILER` (g++), `--cxx-flags FLAGS` (-O2).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use vitastar_bench::stats::{geometric_mean, mean, median};
use vitastar_core::geometry::path_steps;
use vitastar_core::search::{Mode, NoObserver, SearchParams, Searcher};
use vitastar_core::{GridOptions, PlanningMap, mapio, query_pairs};

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

macro_rules! ensure {
    ($cond:expr, $($msg:tt)+) => {
        if !$cond {
            return Err(format!($($msg)+).into());
        }
    };
}

struct Args {
    maps: Vec<PathBuf>,
    pairs: usize,
    seed: u64,
    min_separation: f64,
    repeats: usize,
    cxx: String,
    cxx_flags: String,
}

impl Args {
    fn parse() -> Result<Self> {
        let mut a = Args {
            maps: Vec::new(),
            pairs: 25,
            seed: 0,
            min_separation: 0.25,
            repeats: 5,
            cxx: "g++".into(),
            cxx_flags: "-O2".into(),
        };
        let mut it = std::env::args().skip(1);
        while let Some(flag) = it.next() {
            if flag == "--bench" {
                continue; // passed by cargo bench
            }
            let mut value = || it.next().ok_or_else(|| format!("{flag} needs a value"));
            match flag.as_str() {
                "--maps" => a.maps = value()?.split(',').map(PathBuf::from).collect(),
                "--pairs" => a.pairs = value()?.parse()?,
                "--seed" => a.seed = value()?.parse()?,
                "--min-separation" => a.min_separation = value()?.parse()?,
                "--repeats" => a.repeats = value()?.parse::<usize>()?.max(1),
                "--cxx" => a.cxx = value()?,
                "--cxx-flags" => a.cxx_flags = value()?,
                other => return Err(format!("unknown option {other}").into()),
            }
        }
        Ok(a)
    }
}

fn build_baseline(cxx: &str, flags: &str, dir: &Path) -> Result<PathBuf> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/astar_baseline.cpp");
    let exe = dir.join("astar_baseline");
    let status = Command::new(cxx)
        .args(flags.split_whitespace())
        .arg("-o")
        .arg(&exe)
        .arg(&src)
        .status()
        .map_err(|e| format!("running the C++ compiler {cxx}: {e}"))?;
    ensure!(status.success(), "building {} failed", src.display());
    Ok(exe)
}

struct CxxResult {
    cost: f64,
    expansions: u64,
    micros: f64,
}

fn run_baseline(exe: &Path, input: &[u8]) -> Result<Vec<CxxResult>> {
    let mut child = Command::new(exe)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()?;
    child.stdin.take().unwrap().write_all(input)?;
    let out = child.wait_with_output()?;
    ensure!(out.status.success(), "baseline failed");
    let text = String::from_utf8(out.stdout)?;
    text.lines()
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            ensure!(f.len() == 3, "bad baseline line {l:?}");
            Ok(CxxResult {
                cost: f[0].parse()?,
                expansions: f[1].parse()?,
                micros: f[2].parse()?,
            })
        })
        .collect()
}

fn main() -> Result<()> {
    let args = Args::parse()?;
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let maps = if args.maps.is_empty() {
        ["office01", "room02", "office02", "maze", "mall"]
            .iter()
            .map(|m| root.join("maps/mrpb").join(m).join("map.yaml"))
            .collect()
    } else {
        args.maps.clone()
    };
    let dir = std::env::temp_dir().join(format!("vitastar-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let exe = build_baseline(&args.cxx, &args.cxx_flags, &dir)?;
    println!(
        "A* per query, {} pairs per map (seed {}, separation >= {} x diagonal), median of {} runs per query; C++: {} {}",
        args.pairs, args.seed, args.min_separation, args.repeats, args.cxx, args.cxx_flags
    );
    println!(
        "{:<10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>8} {:>9} {:>9} {:>6}",
        "map",
        "exp ours",
        "exp C++",
        "ours mean",
        "ours med",
        "C++ mean",
        "C++ med",
        "speedup",
        "Mexp/s us",
        "Mexp/s C",
        "costs"
    );
    let mut speedups = Vec::new();
    let mut jps_rows = Vec::new();
    for map_path in &maps {
        let occ = mapio::load_map_yaml(map_path)?;
        let map = PlanningMap::from_occupancy(&occ, &GridOptions::default())?;
        let grid = &map.grid;
        let pairs = query_pairs::random_pairs(grid, args.pairs, args.seed, args.min_separation)?;
        let mut input = format!("{} {}\n", grid.width, grid.height).into_bytes();
        for r in 0..grid.height as usize {
            let row = &grid.free_cells()[r * grid.width as usize..(r + 1) * grid.width as usize];
            input.extend(row.iter().map(|&f| if f != 0 { b'.' } else { b'#' }));
            input.push(b'\n');
        }
        input.extend(format!("{}\n", pairs.len()).bytes());
        for p in &pairs {
            input.extend(
                format!(
                    "{} {} {} {}\n",
                    p.start.col, p.start.row, p.goal.col, p.goal.row
                )
                .bytes(),
            );
        }
        // C++: repeated runs, per-query median.
        let mut cxx_times = vec![Vec::new(); pairs.len()];
        let mut cxx_first = Vec::new();
        for rep in 0..args.repeats {
            let res = run_baseline(&exe, &input)?;
            ensure!(
                res.len() == pairs.len(),
                "baseline answered {} of {} queries",
                res.len(),
                pairs.len()
            );
            for (i, r) in res.iter().enumerate() {
                cxx_times[i].push(r.micros);
            }
            if rep == 0 {
                cxx_first = res;
            }
        }
        // Ours: one Searcher per map, reused across queries (as the services do).
        let mut searcher = Searcher::new(grid);
        let mut our_times = vec![Vec::new(); pairs.len()];
        let mut our_exp = vec![0u64; pairs.len()];
        let mut costs_equal = true;
        for _ in 0..args.repeats {
            for (i, p) in pairs.iter().enumerate() {
                let out = searcher.search(
                    p.start,
                    p.goal,
                    Mode::AStar,
                    &SearchParams::default(),
                    &mut NoObserver,
                )?;
                if !out.found {
                    return Err(format!("{}: pair {i} unreachable", map_path.display()).into());
                }
                our_times[i].push(out.time.as_secs_f64() * 1e6);
                our_exp[i] = out.expansions as u64;
                if (out.cost - cxx_first[i].cost).abs() > 1e-6 {
                    costs_equal = false;
                    eprintln!(
                        "cost differs on pair {i}: ours {} C++ {}",
                        out.cost, cxx_first[i].cost
                    );
                }
            }
        }
        let ours: Vec<f64> = our_times.iter().map(|t| median(t)).collect();
        let cxx: Vec<f64> = cxx_times.iter().map(|t| median(t)).collect();
        let exp_ours: Vec<f64> = our_exp.iter().map(|&e| e as f64).collect();
        let exp_cxx: Vec<f64> = cxx_first.iter().map(|r| r.expansions as f64).collect();
        let speedup = mean(&cxx) / mean(&ours);
        speedups.push(speedup);
        let name = map_path
            .parent()
            .and_then(|p| p.file_name())
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        println!(
            "{:<10} {:>10.0} {:>10.0} {:>7.3} ms {:>7.3} ms {:>7.3} ms {:>7.3} ms {:>7.2}x {:>9.2} {:>9.2} {:>6}",
            name,
            mean(&exp_ours),
            mean(&exp_cxx),
            mean(&ours) / 1e3,
            median(&ours) / 1e3,
            mean(&cxx) / 1e3,
            median(&cxx) / 1e3,
            speedup,
            exp_ours.iter().sum::<f64>() / ours.iter().sum::<f64>(),
            exp_cxx.iter().sum::<f64>() / cxx.iter().sum::<f64>(),
            if costs_equal { "same" } else { "DIFFER" }
        );
        ensure!(costs_equal, "costs differ on {}", map_path.display());
        jps_rows.push((name, jps_vs_astar(grid, &pairs, args.repeats)?));
    }
    println!(
        "geometric-mean speed-up over the C++ baseline: {:.2}x",
        geometric_mean(&speedups)
    );
    println!();
    println!(
        "JPS against our A*, wall time of the whole query call (checks, search, path), median of {} runs per query; prep: the first JPS query's bit lines, once per map",
        args.repeats
    );
    println!(
        "{:<10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9} {:>8} {:>6}",
        "map",
        "A* mean",
        "JPS mean",
        "JPS med",
        "jump pts",
        "scanned",
        "prep ms",
        "lines KB",
        "speedup",
        "costs"
    );
    let mut jps_speedups = Vec::new();
    for (name, r) in &jps_rows {
        jps_speedups.push(r.speedup());
        println!(
            "{:<10} {:>7.3} ms {:>7.3} ms {:>7.3} ms {:>10.0} {:>10.0} {:>9.3} {:>9.1} {:>7.2}x {:>6}",
            name,
            mean(&r.astar_us) / 1e3,
            mean(&r.jps_us) / 1e3,
            median(&r.jps_us) / 1e3,
            mean(&r.jump_points),
            mean(&r.scanned),
            r.prep_us / 1e3,
            r.lines_bytes as f64 / 1024.0,
            r.speedup(),
            "same"
        );
    }
    println!(
        "geometric-mean speed-up of JPS over our A*: {:.2}x",
        geometric_mean(&jps_speedups)
    );
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

/// JPS and A* on the same pairs, per-query medians of wall times.
struct JpsRow {
    astar_us: Vec<f64>,
    jps_us: Vec<f64>,
    jump_points: Vec<f64>,
    scanned: Vec<f64>,
    prep_us: f64,
    lines_bytes: usize,
}

impl JpsRow {
    fn speedup(&self) -> f64 {
        mean(&self.astar_us) / mean(&self.jps_us)
    }
}

/// Times A* and JPS query by query (alternating, one searcher each, wall time around the call)
/// and checks that JPS's paths have A*'s straight and diagonal step counts.
fn jps_vs_astar(
    grid: &vitastar_core::Grid,
    pairs: &[query_pairs::Pair],
    repeats: usize,
) -> Result<JpsRow> {
    let p = SearchParams::default();
    let mut astar = Searcher::new(grid);
    let mut jps = Searcher::new(grid);
    // The bit lines are built by the first JPS query of a searcher: time that on its own.
    let t0 = Instant::now();
    jps.search(
        pairs[0].start,
        pairs[0].start,
        Mode::Jps,
        &p,
        &mut NoObserver,
    )?;
    let prep_us = t0.elapsed().as_secs_f64() * 1e6;
    let (mut a_t, mut j_t) = (vec![Vec::new(); pairs.len()], vec![Vec::new(); pairs.len()]);
    let (mut jump_points, mut scanned) = (Vec::new(), Vec::new());
    for rep in 0..repeats {
        for (i, q) in pairs.iter().enumerate() {
            let t = Instant::now();
            let a = astar.search(q.start, q.goal, Mode::AStar, &p, &mut NoObserver)?;
            a_t[i].push(t.elapsed().as_secs_f64() * 1e6);
            let t = Instant::now();
            let j = jps.search(q.start, q.goal, Mode::Jps, &p, &mut NoObserver)?;
            j_t[i].push(t.elapsed().as_secs_f64() * 1e6);
            ensure!(
                path_steps(grid.width, &j.path) == path_steps(grid.width, &a.path),
                "pair {i}: JPS length {} differs from A*'s {}",
                j.cost,
                a.cost
            );
            if rep == 0 {
                jump_points.push(j.expansions as f64);
                scanned.push(j.scanned as f64);
            }
        }
    }
    Ok(JpsRow {
        astar_us: a_t.iter().map(|t| median(t)).collect(),
        jps_us: j_t.iter().map(|t| median(t)).collect(),
        jump_points,
        scanned,
        prep_us,
        // One bit a padded cell, once by rows and once by columns.
        lines_bytes: 2 * ((grid.width as usize + 2) * (grid.height as usize + 2)).div_ceil(8),
    })
}
