//! # vitastar-core
//!
//! The pure core of ViT-A*: it knows nothing of Zenoh, tract or ROS.
//!
//! - [`map`]: map metadata, occupancy maps, world ↔ cell conversion (conventions documented there).
//! - [`mapio`]: ROS `map_server` YAML + PGM/PNG loading and saving, with its exact semantics.
//! - [`grid`]: binary grids (thresholding, unknown cells, inflation).
//! - [`costmap`]: ROS costmap_2d cost values, exact inflation of a binary map, OccupancyGrid and
//!   raw-image costmaps, searched by the costmap modes of [`search`].
//! - [`geometry`]: the 8 moves, step lengths, octile distance and exact step counts (the one copy).
//! - [`search`]: the one search definition: Dijkstra, exact A*, guided A*, exact A* and Dijkstra
//!   on costmaps (ROS global_planner's step costs, [`search::step_costs`]) and under Neural A*'s
//!   Chebyshev costs; distance and excess-length fields under its moves ([`search::field`], the
//!   training target).
//! - [`path`]: post-processing of a found path: length, validation, headings, shortening.
//! - [`cost`]: the grid of guidance values (1/65535 steps), exact over the wire.
//! - [`plan`]: world-coordinate planning queries: tolerance, orientation, typed errors.
//! - [`render`]: PNG pictures of searches (the paper's Fig. 4).
//! - [`query_pairs`]: the benchmark protocol (random start/goal pairs, pair files).
//! - [`features`]: the input tensor layout of the guidance models (shared with the Python training code).
//! - [`rng`]: a small deterministic random generator shared by the benchmark and the dataset generator.

pub mod cost;
pub mod costmap;
pub mod error;
pub mod features;
pub mod geometry;
pub mod grid;
pub mod map;
pub mod mapio;
pub mod path;
pub mod plan;
pub mod query_pairs;
pub mod render;
pub mod rng;
pub mod search;

pub use error::{Endpoint, MapError, PlanError, check_on_map};
pub use grid::{Grid, GridOptions, PlanningMap};
pub use map::{Cell, MapInfo, OccupancyMap, Pose2};
pub use search::{Mode, SearchObserver, SearchOutput, SearchParams, Searcher};
