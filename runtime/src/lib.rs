//! grasp runtime: symbolic executor, physics, trajectories and metrics, and
//! `eval` (scoring predicted programs against references, file by file).

pub mod eval;
pub mod exec;
pub mod metrics;
pub mod sim;
