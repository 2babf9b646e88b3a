//! # vitastar-core
//!
//! The pure core of ViT-A*: it knows nothing of Zenoh, tract or ROS.
//!
//! - [`map`]: map metadata, occupancy maps, world ↔ cell conversion (conventions documented there).
//! - [`mapio`]: ROS `map_server` YAML + PGM/PNG loading and saving, with its exact semantics.
//! - [`grid`]: binary grids (thresholding, unknown cells, inflation).
//! - [`search`]: the one search definition: Dijkstra, exact A*, guided A*; distance and
//!   excess-length fields under its moves ([`search::field`], the training target).
//! - [`alloc`]: glibc allocator settings for planning processes (keep MB-sized buffers).
//! - [`cost`]: the grid of guidance values (1/65535 steps), exact over the wire.
//! - [`plan`]: world-coordinate planning queries: tolerance, orientation, typed errors.
//! - [`render`]: PNG pictures of searches (the paper's Fig. 4).
//! - [`protocol`]: the benchmark protocol (random start/goal pairs, pair files).
//! - [`features`]: the input tensor layout of the guidance models (shared with the Python training code).
//! - [`rng`]: a small deterministic random generator shared by the benchmark and the dataset generator.

pub mod alloc;
pub mod cost;
pub mod error;
pub mod features;
pub mod grid;
pub mod map;
pub mod mapio;
pub mod plan;
pub mod protocol;
pub mod render;
pub mod rng;
pub mod search;

pub use error::{Endpoint, MapError, PlanError};
pub use grid::{Grid, GridOptions, PlanningMap};
pub use map::{Cell, MapInfo, OccupancyMap, Pose2};
pub use search::{Mode, SearchObserver, SearchOutput, SearchParams, Searcher};
