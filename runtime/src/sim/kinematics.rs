//! UR5e kinematics: forward kinematics from the published DH parameters,
//! damped-least-squares inverse kinematics, joint limits.
//!
//! Frames (all in the program's world frame, metres): the arm's base stands
//! where the world's `robot` declaration puts it (`base`), turned so that
//! its links reach along the declared `facing` at home (standard UR DH: at
//! zero angles the links extend along the base's −x, so the base is turned
//! by the facing's angle + π). `std::tabletop` stands it at (0.15, 0, 0)
//! facing +x, `std::longvil` at the origin facing −y. The tool centre point (TCP) is
//! [`TOOL_LENGTH`] along the flange's z axis: the fingertip centre of a
//! parallel gripper such as a Robotiq 2F-85. "Tool down" is the TCP
//! orientation with its z axis along world −z and its x axis along world +x
//! (the rotation by π about x).
//!
//! IK is damped least squares (Levenberg–Marquardt on the 6-D pose error)
//! seeded with the current joint angles; [`Arm::ik`] also tries a few
//! elbow-up, wrist-down seeds and returns the solution nearest to the
//! current angles. A solution must reach the pose within [`IK_POS_TOL`] and
//! [`IK_ROT_TOL`] and respect [`JOINT_LIMITS`]; otherwise there is none.

use grasp_compiler::resolve::RobotInfo;
use nalgebra::{Isometry3, Matrix6, Translation3, UnitQuaternion, Vector3, Vector6};
use std::f64::consts::{FRAC_PI_2, PI};

/// Joint angles in radians, base to wrist 3.
pub type Joints = [f64; 6];

/// UR5e standard DH parameters `(d, a, alpha)` per joint, from Universal
/// Robots' published table.
pub const DH: [(f64, f64, f64); 6] = [
    (0.1625, 0.0, FRAC_PI_2),
    (0.0, -0.425, 0.0),
    (0.0, -0.3922, 0.0),
    (0.1333, 0.0, FRAC_PI_2),
    (0.0997, 0.0, -FRAC_PI_2),
    (0.0996, 0.0, 0.0),
];

/// Flange to TCP along the flange's z axis (a parallel gripper), metres.
pub const TOOL_LENGTH: f64 = 0.15;
/// Joint limits (radians): ±2π for every joint but the elbow, ±π there.
pub const JOINT_LIMITS: [(f64, f64); 6] = [
    (-2.0 * PI, 2.0 * PI),
    (-2.0 * PI, 2.0 * PI),
    (-PI, PI),
    (-2.0 * PI, 2.0 * PI),
    (-2.0 * PI, 2.0 * PI),
    (-2.0 * PI, 2.0 * PI),
];
/// Position tolerance of an IK solution, metres.
pub const IK_POS_TOL: f64 = 1e-5;
/// Orientation tolerance of an IK solution, radians.
pub const IK_ROT_TOL: f64 = 1e-4;

/// The home configuration, relative to the base: elbow up, tool down, the
/// links along the facing (a seed for the start pose's IK).
pub const HOME: Joints = [0.0, -1.9, 1.9, -FRAC_PI_2, -FRAC_PI_2, 0.0];

/// The UR5e on its base with its tool.
#[derive(Debug, Clone, Copy)]
pub struct Arm {
    /// The base's pose in the world frame (turned by the facing's angle + π).
    pub base: Isometry3<f64>,
    /// Flange to TCP along the flange's z axis, metres.
    pub tool_length: f64,
}

/// The TCP pose at `p` with the tool pointing down (z along world −z, x
/// along world +x).
pub fn tool_down(p: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI),
    )
}

fn dh_transform(theta: f64, (d, a, alpha): (f64, f64, f64)) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.0, 0.0, d),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta),
    ) * Isometry3::from_parts(
        Translation3::new(a, 0.0, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha),
    )
}

/// The rotation error `target · current⁻¹` as a scaled axis (world frame).
fn rot_error(target: &UnitQuaternion<f64>, current: &UnitQuaternion<f64>) -> Vector3<f64> {
    (target * current.inverse()).scaled_axis()
}

/// Wrap `v` into the joint range by whole turns, if it can be.
fn wrap_into(v: f64, (lo, hi): (f64, f64)) -> Option<f64> {
    let mut v = v;
    while v > hi {
        v -= 2.0 * PI;
    }
    while v < lo {
        v += 2.0 * PI;
    }
    (v <= hi).then_some(v)
}

impl Arm {
    /// The UR5e as the world's `robot` declares it: its base at `base`,
    /// turned to reach along `facing`, with a tool of [`TOOL_LENGTH`].
    pub fn on(robot: &RobotInfo) -> Arm {
        let [x, y, z] = robot.base;
        Arm {
            base: Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), robot.yaw() + PI),
            ),
            tool_length: TOOL_LENGTH,
        }
    }

    /// The frames of the chain in world coordinates: the base, the frame
    /// after each joint (the last is the flange), and the TCP.
    pub fn frames(&self, q: &Joints) -> [Isometry3<f64>; 8] {
        let mut out = [self.base; 8];
        let mut t = self.base;
        for (i, (theta, dh)) in q.iter().zip(DH).enumerate() {
            t *= dh_transform(*theta, dh);
            if let Some(slot) = out.get_mut(i + 1) {
                *slot = t;
            }
        }
        out[7] = t * Translation3::new(0.0, 0.0, self.tool_length);
        out
    }

    /// The TCP pose for joint angles `q`.
    pub fn fk(&self, q: &Joints) -> Isometry3<f64> {
        self.frames(q)[7]
    }

    /// The geometric Jacobian of the TCP (rows: linear, then angular).
    fn jacobian(&self, q: &Joints) -> Matrix6<f64> {
        let f = self.frames(q);
        let p = f[7].translation.vector;
        let mut j = Matrix6::zeros();
        for (i, fr) in f.iter().take(6).enumerate() {
            let z = fr.rotation * Vector3::z();
            let lin = z.cross(&(p - fr.translation.vector));
            j.set_column(i, &Vector6::new(lin.x, lin.y, lin.z, z.x, z.y, z.z));
        }
        j
    }

    /// Damped least squares from `seed`; `None` when it does not converge
    /// within the tolerances (or leaves the joint limits).
    pub fn ik_from(
        &self,
        target: &Isometry3<f64>,
        seed: &Joints,
        iterations: usize,
    ) -> Option<Joints> {
        let mut q = *seed;
        let lambda2 = 1e-4;
        for _ in 0..iterations {
            let cur = self.fk(&q);
            let ep = target.translation.vector - cur.translation.vector;
            let eo = rot_error(&target.rotation, &cur.rotation);
            if ep.norm() < IK_POS_TOL && eo.norm() < IK_ROT_TOL {
                let mut out = q;
                for (v, lim) in out.iter_mut().zip(JOINT_LIMITS) {
                    *v = wrap_into(*v, lim)?;
                }
                return Some(out);
            }
            let e = Vector6::new(ep.x, ep.y, ep.z, eo.x, eo.y, eo.z);
            let j = self.jacobian(&q);
            let jjt = j * j.transpose() + Matrix6::identity() * lambda2;
            let x = jjt.lu().solve(&e)?;
            let mut dq = j.transpose() * x;
            let n = dq.amax();
            if n > 0.5 {
                dq *= 0.5 / n;
            }
            for (v, d) in q.iter_mut().zip(dq.iter()) {
                *v += d;
            }
            if q.iter().any(|v| !v.is_finite()) {
                return None;
            }
        }
        None
    }

    /// A solution for `target` nearest to `current`: DLS from `current`,
    /// then from elbow-up wrist-down seeds turned towards the target.
    pub fn ik(&self, target: &Isometry3<f64>, current: &Joints) -> Option<Joints> {
        if let Some(q) = self.ik_from(target, current, 100) {
            return Some(q);
        }
        let mut best: Option<(f64, Joints)> = None;
        let mut consider = |q: Joints| {
            let d: f64 = q.iter().zip(current).map(|(a, b)| (a - b).abs()).sum();
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, q));
            }
        };
        // The target's azimuth as the arm sees it.
        let local = self.base.inverse() * target.translation.vector;
        // At q1 = 0 the links extend along the base's −x.
        let mut az = local.y.atan2(local.x) - PI;
        if az < -PI {
            az += 2.0 * PI;
        }
        for (s2, s3) in [(-1.9, 1.9), (-1.2, 1.2), (-2.4, 2.2), (-0.8, 0.6)] {
            let seed = [az, s2, s3, -FRAC_PI_2 - (s2 + s3), -FRAC_PI_2, 0.0];
            if let Some(q) = self.ik_from(target, &seed, 200) {
                consider(q);
            }
        }
        best.map(|(_, q)| q)
    }
}
