//! The geometry of `follow(feature)`, which the verifier and the executor
//! share. The arm itself (its base, facing, reach and rest pose) is a
//! declaration of the world: [`crate::resolve::RobotInfo`], read from the
//! `robot` of `std::tabletop` or `std::longvil` (or the user's own), so the
//! verifier's reach check, the executor, the simulated arm and its pictures
//! read one copy of it. A runtime test checks that every point the
//! declared reach accepts is reachable by the simulated arm's inverse
//! kinematics, in both worlds.

/// The camera's height above the table while `follow` moves along a
/// feature, metres.
pub const FOLLOW_HEIGHT: f64 = 0.2;
/// The spacing of `follow`'s waypoints along each segment, metres.
pub const FOLLOW_STEP: f64 = 0.02;
