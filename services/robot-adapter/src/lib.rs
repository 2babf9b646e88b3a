//! # robot-adapter
//!
//! The bridge between the ViT-A* planner (Zenoh) and a robot's ROS 1 navigation stack
//! (move_base), localised by a PhaseSpace motion-capture system.
//!
//! - [`msg`]: the ROS message types (generated from the vendored field-only definitions).
//! - [`profile`]: robot profiles (Spot, Go1) from `deploy/robots/`.
//! - [`localisation`]: PhaseSpace rigid bodies, tracking frame → map frame, dropouts, staleness.
//! - [`waypoints`]: forward-facing path headings and waypoint spacing.
//! - [`mapconv`]: `nav_msgs/OccupancyGrid` → thresholded, inflated map for map-ingest.
//! - [`executor`]: the goal state machine (pure).
pub mod executor;
pub mod localisation;
pub mod mapconv;
pub mod msg;
pub mod profile;
pub mod waypoints;
