//! Trajectory and action metrics for evaluating robot policies.
//!
//! * [`d_dtw`]: D_DTW, the dynamic-time-warping distance between two pose trajectories of
//!   the VLA feature-following inspection paper (cell cost (w_t‖Δp‖ + w_r θ)², D =
//!   sqrt(DTW/m)), with its building blocks [`geodesic_angle`], [`slerp`] and [`resample`];
//! * [`action_similarity`]: the paper's action similarity S̄ of 6-D actions;
//! * [`tcp_pi`], [`tcp_vi`], [`tcp_ai`], [`tcp_pi_windowed_episode`]: the TCP smoothness
//!   metrics of Valle et al. 2025;
//! * [`programs`]: LongVIL's program metrics EMA, FSA and SMS;
//! * [`longvil`]: the same metrics exactly as LongVIL's own `evaluate.py` computes them;
//! * [`demos`]: Video2Demo's action accuracy and state recall.
//!
//! Conventions: positions in metres, quaternions `[x, y, z, w]` (normalised by the metrics;
//! `q` and `−q` are the same rotation), weights w_t = 1, w_r = 0.25 by default
//! ([`Weights::PAPER`]).
//!
//! Every function is pure (no IO) and total: bad input (empty, NaN/inf, zero quaternion,
//! mismatched lengths, wrong dimension, too short) is a [`MetricError`], never a panic or a
//! NaN result.

mod action;
pub mod demos;
mod dtw;
mod error;
pub mod longvil;
mod pose;
pub mod programs;
mod smoothness;

pub use action::{
    action_angle, action_similarity, parse_action_vectors, ActionWeights, SimilarityResult,
};
pub use dtw::{d_dtw, d_dtw_windowed, resample, DtwResult, DtwWeights, Weights};
pub use error::MetricError;
pub use pose::{geodesic_angle, slerp, Pose, TimedPose, Trajectory};
pub use smoothness::{
    tcp_ai, tcp_pi, tcp_pi_per_axis, tcp_pi_windowed_episode, tcp_vi, TCP_PI_TIME_RANGE,
    TCP_PI_WINDOW_SAMPLES,
};
