//! grasp runtime: symbolic executor, trajectories and metrics.

pub mod exec;
pub mod metrics;
pub mod sim;
