//! # vitastar-datagen
//!
//! Procedural datasets for training and testing the ViT-A* guidance models:
//!
//! - [`maps`]: the eight MP classes of Neural A* (alternating gaps, bugtrap forest, forest,
//!   gaps and forest, mazes, multiple bugtraps, shifting gaps, single bugtrap) and indoor floor
//!   plans ([`indoor`]), at any size ≥ 16, from fixed seeds; and the places robots are run in
//!   ([`sites`]: warehouses, open halls, long corridors, small arenas, scanned maps), drawn in
//!   metres at 0.025–0.1 m a cell on square or rectangular maps ([`shape`], up to 1:3).
//! - [`problems`]: Neural A*'s start/goal protocol (goal in a corner square of the largest free
//!   component, starts in distance bands) and the ground truth from the project's own search
//!   (`vitastar_core::search`, Dijkstra for the optimal path, A* for the expansion baseline).
//! - [`dataset`]: one (family, size, split) set, generated on several threads, bit-identical for
//!   any thread count.
//! - [`npy`], [`npz`]: the NumPy file formats, written (and read back) without numpy.
//!
//! The on-disk format is documented in `datagen/README.md`.

pub mod canvas;
pub mod dataset;
pub mod error;
pub mod indoor;
pub mod maps;
pub mod npy;
pub mod npz;
pub mod preview;
pub mod problems;
pub mod rng;
pub mod shape;
pub mod sites;

pub use dataset::{MapRecord, SetSpec, Split};
pub use error::DataError;
pub use maps::Family;
pub use problems::{Problem, ProblemSpec, StartRule};
pub use shape::Shape;
