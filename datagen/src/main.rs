//! `vitastar-datagen`: writes the training, validation and test sets of the guidance models.
//!
//! Exit codes: 0 success, 1 generation or I/O error, 2 invalid command line.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Parser;
use vitastar_datagen::dataset::{self, SetSpec, Split};
use vitastar_datagen::npz::{self, Compression};
use vitastar_datagen::{Family, ProblemSpec, Shape, preview};

/// The default output directory: `data/` at the repository root.
const DEFAULT_OUT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../data");

#[derive(Parser, Debug)]
#[command(
    name = "vitastar-datagen",
    version,
    about = "Generate the ViT-A* guidance datasets: MP-like maps, indoor floor plans and robot sites with start/goal problems and optimal paths, as .npz files",
    long_about = "Generate the ViT-A* guidance datasets: MP-like maps (the eight Neural A* classes) and indoor \
floor plans (the classic families, square), and the sites robots are run in (warehouses, open halls, long \
corridors, small arenas, scanned maps; drawn in metres at 0.025-0.1 m a cell, square or rectangular), with \
start/goal problems in Neural A*'s distance bands and ground truth from the project's own search (Dijkstra \
optimal paths, plain A* expansion counts). One .npz per (family, shape, split) is written to --out as \
<family>_<shape>_<split>.npz (shape 064 or 064x192, height x width), plus manifest.json. Output is \
bit-identical for a given seed and parameters, whatever the thread count. The format is documented in \
datagen/README.md.\n\n\
Exit codes: 0 success, 1 generation or I/O error, 2 invalid command line."
)]
struct Args {
    /// Output directory (created if missing). Default: data/ at the repository root.
    #[arg(long, default_value = DEFAULT_OUT)]
    out: PathBuf,
    /// Base seed; every map gets its own stream derived from (seed, split, family, shape, index).
    #[arg(long, default_value_t = 1993)]
    seed: u64,
    /// Families to generate, comma-separated, or the groups `classic` (alternating_gaps,
    /// bugtrap_forest, forest, gaps_and_forest, mazes, multiple_bugtraps, shifting_gaps,
    /// single_bugtrap, indoor), `mp` (the eight MP classes), `sites` (warehouse, open_hall,
    /// corridors, arena, scanned) or `all` (both).
    #[arg(long, default_value = "classic", value_delimiter = ',')]
    families: Vec<String>,
    /// Map shapes in cells, comma-separated: SIDE for a square, HEIGHTxWIDTH otherwise (each side
    /// ≥ 16, aspect ratio up to 1:3). The classic families draw squares only and are skipped for
    /// the other shapes.
    #[arg(long, default_value = "32,64,128,256", value_delimiter = ',')]
    sizes: Vec<String>,
    /// Maps per family for each shape as SHAPE=TRAIN/VAL/TEST, comma-separated; every shape in
    /// --sizes needs an entry.
    #[arg(
        long,
        default_value = "32=800/100/100,64=400/50/50,128=100/25/25,256=25/10/10",
        value_delimiter = ','
    )]
    counts: Vec<String>,
    /// Splits to write, comma-separated (train, val, test).
    #[arg(long, default_value = "train,val,test", value_delimiter = ',')]
    splits: Vec<String>,
    /// Problems per training map, each with its start in a band drawn uniformly.
    #[arg(long, default_value_t = 4)]
    train_problems_per_map: usize,
    /// Problems per band per validation/test map (3 bands, so 3x this many per map).
    #[arg(long, default_value_t = 5)]
    eval_starts_per_band: usize,
    /// Side of the goal corner squares as a fraction of the map side, in (0, 0.5].
    #[arg(long, default_value_t = 0.25)]
    corner_frac: f64,
    /// A map is redrawn unless its largest free component holds at least this fraction of its
    /// cells, in [0, 1].
    #[arg(long, default_value_t = 0.15)]
    min_component_frac: f64,
    /// Worker threads (default: the number of CPUs). The output does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Storage of the .npy entries in each .npz.
    #[arg(long, value_enum, default_value_t = Compression::Deflate)]
    compression: Compression,
    /// File name of the manifest in --out (another name lets two runs with different families
    /// or shapes share one output directory).
    #[arg(long, default_value = "manifest.json")]
    manifest: String,
    /// Also write PNG mosaics of the first 16 maps of each file to <out>/preview/ (free white,
    /// blocked black, optimal path red, start green, goal blue).
    #[arg(long)]
    preview: bool,
}

fn parse_counts(entries: &[String]) -> Result<BTreeMap<Shape, [usize; 3]>> {
    let mut out = BTreeMap::new();
    for e in entries {
        let (size, rest) = e
            .split_once('=')
            .with_context(|| format!("--counts entry {e:?} is not SIZE=TRAIN/VAL/TEST"))?;
        let size =
            Shape::parse(size).with_context(|| format!("--counts entry {e:?}: bad shape"))?;
        let parts: Vec<&str> = rest.split('/').collect();
        if parts.len() != 3 {
            bail!("--counts entry {e:?} is not SIZE=TRAIN/VAL/TEST");
        }
        let mut c = [0usize; 3];
        for (k, p) in parts.iter().enumerate() {
            c[k] = p
                .trim()
                .parse()
                .with_context(|| format!("--counts entry {e:?}: bad count {p:?}"))?;
        }
        out.insert(size, c);
    }
    Ok(out)
}

fn parse_families(names: &[String]) -> Result<Vec<Family>> {
    let mut out = Vec::new();
    for n in names {
        let n = n.trim();
        match n {
            "all" => out.extend(Family::ALL),
            "classic" => out.extend(Family::CLASSIC),
            "mp" => out.extend(Family::MP),
            "sites" => out.extend(Family::SITES),
            _ => out.push(
                Family::from_name(n)
                    .ok_or_else(|| vitastar_datagen::DataError::UnknownFamily(n.to_string()))?,
            ),
        }
    }
    out.sort();
    out.dedup();
    Ok(out)
}

fn parse_splits(names: &[String]) -> Result<Vec<Split>> {
    let mut out = Vec::new();
    for n in names {
        out.push(match n.trim() {
            "train" => Split::Train,
            "val" => Split::Val,
            "test" => Split::Test,
            other => bail!("unknown split {other:?} (known: train, val, test)"),
        });
    }
    out.sort();
    out.dedup();
    Ok(out)
}

#[derive(serde::Serialize)]
struct FileEntry {
    file: String,
    family: &'static str,
    /// The shape's label (`064`, `064x192`).
    shape: String,
    height: u32,
    width: u32,
    split: &'static str,
    bytes: u64,
    seconds: f64,
    #[serde(flatten)]
    stats: dataset::SetStats,
}

#[derive(serde::Serialize)]
struct Manifest {
    generator: &'static str,
    version: &'static str,
    seed: u64,
    corner_frac: f64,
    min_component_frac: f64,
    train_problems_per_map: usize,
    eval_starts_per_band: usize,
    bands: [(f64, f64); 3],
    compression: Compression,
    files: Vec<FileEntry>,
}

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let args = Args::parse();
    match run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(1)
        }
    }
}

fn run(args: Args) -> Result<()> {
    if args.manifest.is_empty()
        || args.manifest.contains(['/', '\\'])
        || !args.manifest.ends_with(".json")
    {
        bail!(
            "--manifest must be a file name ending in .json, got {:?}",
            args.manifest
        );
    }
    let families = parse_families(&args.families)?;
    let splits = parse_splits(&args.splits)?;
    let counts = parse_counts(&args.counts)?;
    let mut sizes = Vec::new();
    for s in &args.sizes {
        sizes.push(Shape::parse(s)?);
    }
    sizes.sort_unstable_by_key(|s| (s.cells(), *s));
    sizes.dedup();
    for s in &sizes {
        if !counts.contains_key(s) {
            bail!("--counts has no entry for size {s}");
        }
    }
    if args.train_problems_per_map == 0 || args.eval_starts_per_band == 0 {
        bail!("--train-problems-per-map and --eval-starts-per-band must be at least 1");
    }
    let threads = args.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if threads == 0 {
        bail!("--threads must be at least 1");
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let out = args.out.canonicalize().unwrap_or(args.out.clone());
    if args.preview {
        std::fs::create_dir_all(out.join("preview"))
            .context("cannot create the preview directory")?;
    }
    println!(
        "writing to {} ({threads} threads, seed {})",
        out.display(),
        args.seed
    );
    let t_all = Instant::now();
    let mut files = Vec::new();
    let mut total_bytes = 0u64;
    let mut total_problems = 0usize;
    for &size in &sizes {
        for &family in &families {
            if family.square_only() && !size.is_square() {
                println!("{family}: draws square maps only, skipped for {size}");
                continue;
            }
            for &split in &splits {
                let maps = counts[&size][match split {
                    Split::Train => 0,
                    Split::Val => 1,
                    Split::Test => 2,
                }];
                if maps == 0 {
                    continue;
                }
                let spec = SetSpec {
                    family,
                    shape: size,
                    split,
                    maps,
                    problems: ProblemSpec {
                        starts: dataset::start_rule(
                            split,
                            args.train_problems_per_map,
                            args.eval_starts_per_band,
                        ),
                        corner_frac: args.corner_frac,
                        min_component_frac: args.min_component_frac,
                    },
                    seed: args.seed,
                };
                let t0 = Instant::now();
                let records = dataset::generate_set(&spec, threads)
                    .with_context(|| format!("generating {}", spec.file_name()))?;
                let arrays = dataset::arrays(&spec, &records);
                let path = out.join(spec.file_name());
                let bytes = npz::write_file(&path, &arrays, args.compression)?;
                if args.preview {
                    let p = out
                        .join("preview")
                        .join(spec.file_name().replace(".npz", ".png"));
                    let scale = (256 / size.long_side() as usize).clamp(1, 4);
                    preview::write_mosaic(&p, &records, 4, scale)?;
                }
                let secs = t0.elapsed().as_secs_f64();
                let st = dataset::stats(&records);
                let res = match (st.min_resolution, st.max_resolution) {
                    (Some(lo), Some(hi)) => format!("  {lo:.3}-{hi:.3} m/cell"),
                    _ => String::new(),
                };
                println!(
                    "{:<36} {:>5} maps {:>6} problems  free {:.2} [{:.2}, {:.2}]  d* {:>6.1}  A* exp {:>7.0}  {:>9} bytes  {:>6.2} s{res}",
                    spec.file_name(),
                    st.maps,
                    st.problems,
                    st.mean_free_fraction,
                    st.min_free_fraction,
                    st.max_free_fraction,
                    st.mean_opt_dist,
                    st.mean_astar_expansions,
                    bytes,
                    secs
                );
                total_bytes += bytes;
                total_problems += st.problems;
                files.push(FileEntry {
                    file: spec.file_name(),
                    family: family.name(),
                    shape: size.label(),
                    height: size.height,
                    width: size.width,
                    split: split.name(),
                    bytes,
                    seconds: secs,
                    stats: st,
                });
            }
        }
    }
    let manifest = Manifest {
        generator: "vitastar-datagen",
        version: env!("CARGO_PKG_VERSION"),
        seed: args.seed,
        corner_frac: args.corner_frac,
        min_component_frac: args.min_component_frac,
        train_problems_per_map: args.train_problems_per_map,
        eval_starts_per_band: args.eval_starts_per_band,
        bands: vitastar_datagen::problems::BANDS,
        compression: args.compression,
        files,
    };
    let mpath = out.join(&args.manifest);
    std::fs::write(&mpath, serde_json::to_string_pretty(&manifest)? + "\n")
        .with_context(|| format!("cannot write {}", mpath.display()))?;
    println!(
        "wrote {} files, {} problems, {:.1} MB in {:.1} s; manifest {}",
        manifest.files.len(),
        total_problems,
        total_bytes as f64 / 1e6,
        t_all.elapsed().as_secs_f64(),
        mpath.display()
    );
    Ok(())
}
