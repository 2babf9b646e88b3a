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
//! - [`adapter`]: the logic between ROS and Zenoh, behind the [`adapter::RosLink`] trait.
//! - [`convert`]: ROS messages ↔ the adapter's types.
//! - [`makeplan`]: `nav_msgs/GetPlan` on `/vit_astar/make_plan`, answered by astar-search.
//! - [`ros`]: the rosrust node and its supervisor (reconnection after a master restart).
//! - [`run`]: the service (command line, Zenoh, event loop).
pub mod adapter;
pub mod convert;
pub mod executor;
pub mod localisation;
pub mod makeplan;
pub mod mapconv;
pub mod msg;
pub mod profile;
pub mod ros;
pub mod run;
pub mod waypoints;
