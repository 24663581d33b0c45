//! grasp runtime: symbolic executor, physics, trajectories and metrics, and
//! `eval` (scoring predicted programs against references, file by file).

#![warn(missing_docs)]

pub mod eval;
pub mod exec;
pub mod metrics;
pub mod sim;
