//! The command line of `table1`.

use std::path::PathBuf;

use clap::Parser;
use vitastar_bench::pairs::PairArgs;
use vitastar_core::search::Alpha;

/// Reproduce the paper's Table 1 (A*, N-A*, ViT-A* on the MRPB maps) and write a report.
#[derive(Parser, Debug)]
#[command(version, about)]
pub struct Args {
    /// Folder holding <name>/map.yaml for every map.
    #[arg(long, default_value = "maps/mrpb", value_name = "DIR")]
    pub maps_dir: PathBuf,
    /// Maps to run, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "office01,room02,office02,maze,mall"
    )]
    pub maps: Vec<String>,
    #[command(flatten)]
    pub pair_args: PairArgs,
    /// ViT guidance model (ONNX, with its .json manifest beside it).
    #[arg(long, default_value = "models/vit.onnx", value_name = "FILE")]
    pub vit: PathBuf,
    /// CNN guidance model (ONNX, with its .json manifest beside it).
    #[arg(long, default_value = "models/cnn.onnx", value_name = "FILE")]
    pub cnn: PathBuf,
    /// Resolution the guidance networks run at (as `vitastar plan --guidance-downsample`):
    /// `auto` or a factor K (1 = full resolution).
    #[arg(long, default_value = "1", value_name = "auto|K")]
    pub guidance_downsample: vitastar_guidance::Downsample,
    /// Threads for inference (tract's matrix kernels).
    #[arg(long, default_value_t = 2, value_name = "N")]
    pub threads: usize,
    /// Weight α of g in the guided key: `auto` (the planners' default, by map size: the rule of
    /// vitastar_core::search::alpha) or a number in [0, 1].
    #[arg(long, default_value = "auto", value_name = "auto|A")]
    pub alpha: Alpha,
    /// Guidance of the wA* row in every cell, in (0, 1] (as `vitastar plan --wastar-guidance`).
    #[arg(long, default_value_t = vitastar_core::cost::WASTAR_GUIDANCE,
          value_parser = vitastar_core::cost::parse_constant, value_name = "C")]
    pub wastar_guidance: f32,
    /// Lookahead of the path shortening after each search, in path cells (0 = off), as the
    /// planners run it (`vitastar plan --shorten-window`).
    #[arg(long, default_value_t = vitastar_core::path::shorten::DEFAULT_WINDOW, value_name = "CELLS")]
    pub shorten_window: usize,
    /// Output folder for table1.md, table1.json and table1.png.
    #[arg(long, default_value = "bench/out/table1", value_name = "DIR")]
    pub out: PathBuf,
    /// Free-form description of the machine, written into the report.
    #[arg(long, default_value = "", value_name = "TEXT")]
    pub machine: String,
}
