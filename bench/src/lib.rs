//! Shared parts of the benchmarks: the summary statistics every benchmark prints and the flags
//! of the query protocol (both also used by `vitastar bench`), and the bar chart of the Table 1
//! report.
//!
//! The benchmarks themselves: `src/bin/` (`table1`, `tract_parity`, `tract_profile`, run with
//! `cargo run --release -p vitastar-bench --bin NAME`), `benches/` (`astar_vs_cxx`,
//! `zenoh_overhead`, run with `cargo bench -p vitastar-bench --bench NAME`), and in Python
//! `ort_parity.py` (the onnxruntime side of `tract_parity`) and `training_speed.py`. The reports
//! of their runs are in `bench/reports/`.

pub mod chart;
pub mod pairs;
pub mod stats;
