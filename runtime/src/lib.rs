//! grasp runtime: symbolic executor, trajectories and metrics.

pub mod metrics;
