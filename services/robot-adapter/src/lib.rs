//! # robot-adapter
//!
//! The bridge between the ViT-A* planner (Zenoh) and a robot's ROS 1 navigation stack.
pub mod msg;
