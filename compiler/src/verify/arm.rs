//! What the verifier knows of the arm: where its shoulder stands, how far
//! it reaches with the camera pointing down, and the geometry of
//! `follow(feature)`.
//!
//! The compiler does not depend on the runtime, so these are copies of the
//! simulated UR5e's numbers in `runtime/src/sim/kinematics.rs` (base at
//! (`BASE_X`, 0, 0), shoulder `DH[0].d` above it); a runtime test asserts
//! that the two agree and that every point this model accepts is reachable
//! by the simulated arm's inverse kinematics.

/// The camera's height above the table while `follow` moves along a
/// feature, metres.
pub const FOLLOW_HEIGHT: f64 = 0.2;
/// The spacing of `follow`'s waypoints along each segment, metres.
pub const FOLLOW_STEP: f64 = 0.02;
/// The arm's shoulder (the axis of joint 2 over the base), in the robot
/// frame: the base stands at x = 0.15 m, the shoulder 0.1625 m above it.
pub const SHOULDER: [f64; 3] = [0.15, 0.0, 0.1625];
/// How far the tool centre point may be from the shoulder with the tool
/// pointing straight down: the UR5e's nominal reach, metres. At the follow
/// height the simulated arm reaches a little farther (0.875 m from its
/// base axis, the wrist offsets pointing outwards), so every point within
/// this distance is reachable (but see [`INNER_REACH`]).
pub const REACH: f64 = 0.85;
/// How near the base's vertical axis the tool may come, pointing down,
/// metres: closer, the arm cannot fold back far enough (the simulated arm
/// gets to 0.135 m).
pub const INNER_REACH: f64 = 0.15;

/// The distance of `p` from the shoulder.
pub fn from_shoulder(p: [f64; 3]) -> f64 {
    p.iter()
        .zip(SHOULDER)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The distance of `p` from the base's vertical axis.
pub fn from_base_axis(p: [f64; 3]) -> f64 {
    ((p[0] - SHOULDER[0]).powi(2) + (p[1] - SHOULDER[1]).powi(2)).sqrt()
}

/// Whether the arm reaches `p` with the tool pointing down.
pub fn reaches(p: [f64; 3]) -> bool {
    from_shoulder(p) <= REACH && from_base_axis(p) >= INNER_REACH
}
