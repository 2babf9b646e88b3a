//! Shared helpers for the process-spawning integration tests.
