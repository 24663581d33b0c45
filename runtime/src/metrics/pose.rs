//! Poses, the trajectory file format and the SO(3) helpers (geodesic angle, slerp).

use serde::{Deserialize, Serialize};

use super::error::MetricError;

/// A rigid pose: position `p ∈ R³` (metres) and orientation as a quaternion in the order
/// `[x, y, z, w]` (scipy order).
///
/// The quaternion need not be unit: every metric normalises it first (`q / ‖q‖`); an exactly
/// zero quaternion is rejected with [`MetricError::ZeroQuaternion`]. `q` and `−q` are the
/// same rotation and every metric treats them as equal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position `[x, y, z]` in metres.
    pub position: [f64; 3],
    /// Orientation quaternion `[x, y, z, w]`.
    pub quaternion: [f64; 4],
}

impl Pose {
    /// The identity pose: origin, quaternion `[0, 0, 0, 1]`.
    pub const IDENTITY: Self = Self {
        position: [0.0; 3],
        quaternion: [0.0, 0.0, 0.0, 1.0],
    };

    /// A pose from a position and an `[x, y, z, w]` quaternion (stored as given; the metrics
    /// validate and normalise it).
    #[must_use]
    pub const fn new(position: [f64; 3], quaternion: [f64; 4]) -> Self {
        Self {
            position,
            quaternion,
        }
    }
}

/// One sample of a trajectory file: time `t` (seconds), position `[x, y, z]` and quaternion
/// `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimedPose {
    /// Time stamp in seconds.
    pub t: f64,
    /// Position `[x, y, z]` in metres.
    pub position: [f64; 3],
    /// Orientation quaternion `[x, y, z, w]`.
    pub quaternion: [f64; 4],
}

impl TimedPose {
    /// The pose without its time stamp.
    #[must_use]
    pub const fn pose(&self) -> Pose {
        Pose::new(self.position, self.quaternion)
    }
}

/// A trajectory in the file format
/// `{"poses": [{"t": s, "position": [x, y, z], "quaternion": [x, y, z, w]}, ...]}`.
///
/// The metrics use only the sample order, not the time stamps (D_DTW resamples uniformly in
/// sample index).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Trajectory {
    /// The samples, in order.
    pub poses: Vec<TimedPose>,
}

/// The file format before validation: each pose is kept as a JSON value so that an error can
/// name the pose index.
#[derive(Deserialize)]
struct RawTrajectory {
    poses: Vec<serde_json::Value>,
}

/// One pose before validation, with vectors of any length so that a wrong length can be
/// reported with its index.
#[derive(Deserialize)]
struct RawPose {
    t: f64,
    position: Vec<f64>,
    quaternion: Vec<f64>,
}

impl Trajectory {
    /// Reads and validates a trajectory from the JSON file format
    /// `{"poses": [{"t": s, "position": [x, y, z], "quaternion": [x, y, z, w]}, ...]}`.
    ///
    /// Quaternions are normalised. Errors name the 0-based pose index: a malformed pose
    /// ([`MetricError::Json`] with `index`), a position that is not 3-D or a quaternion that
    /// is not 4-D ([`MetricError::WrongDimension`]), a non-finite value
    /// ([`MetricError::NonFinite`]), a zero quaternion ([`MetricError::ZeroQuaternion`]).
    /// An empty `poses` list is [`MetricError::Empty`].
    ///
    /// # Errors
    /// As listed above; never panics.
    pub fn from_json_str(json: &str) -> Result<Self, MetricError> {
        const INPUT: &str = "poses";
        let raw: RawTrajectory = serde_json::from_str(json).map_err(|e| MetricError::Json {
            index: None,
            message: e.to_string(),
        })?;
        if raw.poses.is_empty() {
            return Err(MetricError::Empty { input: INPUT });
        }
        let mut poses = Vec::with_capacity(raw.poses.len());
        for (index, value) in raw.poses.into_iter().enumerate() {
            let pose: RawPose = serde_json::from_value(value).map_err(|e| MetricError::Json {
                index: Some(index),
                message: e.to_string(),
            })?;
            let position: [f64; 3] =
                pose.position
                    .as_slice()
                    .try_into()
                    .map_err(|_| MetricError::WrongDimension {
                        input: "position",
                        index,
                        expected: "3 ([x, y, z])",
                        found: pose.position.len(),
                    })?;
            let quaternion: [f64; 4] =
                pose.quaternion
                    .as_slice()
                    .try_into()
                    .map_err(|_| MetricError::WrongDimension {
                        input: "quaternion",
                        index,
                        expected: "4 ([x, y, z, w])",
                        found: pose.quaternion.len(),
                    })?;
            if !pose.t.is_finite() {
                return Err(MetricError::NonFinite {
                    input: INPUT,
                    index,
                });
            }
            let valid = validate_pose(&Pose::new(position, quaternion), INPUT, index)?;
            poses.push(TimedPose {
                t: pose.t,
                position: valid.position,
                quaternion: valid.quaternion,
            });
        }
        Ok(Self { poses })
    }

    /// The poses without their time stamps, in order.
    #[must_use]
    pub fn to_poses(&self) -> Vec<Pose> {
        self.poses.iter().map(TimedPose::pose).collect()
    }

    /// The positions `[x, y, z]`, in order (the input of the TCP smoothness metrics).
    #[must_use]
    pub fn positions(&self) -> Vec<[f64; 3]> {
        self.poses.iter().map(|p| p.position).collect()
    }
}

/// The largest absolute component (0 for the zero vector; NaN components are ignored by
/// `f64::max`, so callers check finiteness first where it matters).
pub(crate) fn max_abs<const N: usize>(v: &[f64; N]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// `v / ‖v‖`, computed as `(v/s) / ‖v/s‖` with `s = max |v_i|` so that it neither overflows
/// nor loses precision for very large or very small vectors. `None` for the zero vector or a
/// non-finite one.
pub(crate) fn unit_vector<const N: usize>(v: &[f64; N]) -> Option<[f64; N]> {
    let scale = max_abs(v);
    if scale == 0.0 || !scale.is_finite() || v.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let scaled = v.map(|x| x / scale);
    let norm = scaled.iter().map(|x| x * x).sum::<f64>().sqrt();
    Some(scaled.map(|x| x / norm))
}

/// Checks one pose (finite, non-zero quaternion) and returns it with a unit quaternion.
pub(crate) fn validate_pose(
    pose: &Pose,
    input: &'static str,
    index: usize,
) -> Result<Pose, MetricError> {
    if pose
        .position
        .iter()
        .chain(&pose.quaternion)
        .any(|x| !x.is_finite())
    {
        return Err(MetricError::NonFinite { input, index });
    }
    let quaternion =
        unit_vector(&pose.quaternion).ok_or(MetricError::ZeroQuaternion { input, index })?;
    Ok(Pose::new(pose.position, quaternion))
}

/// Validates a whole trajectory (non-empty, finite, non-zero quaternions) and normalises
/// its quaternions.
pub(crate) fn validate_poses(
    poses: &[Pose],
    input: &'static str,
) -> Result<Vec<Pose>, MetricError> {
    if poses.is_empty() {
        return Err(MetricError::Empty { input });
    }
    poses
        .iter()
        .enumerate()
        .map(|(index, pose)| validate_pose(pose, input, index))
        .collect()
}

/// The geodesic angle between two unit quaternions `[x, y, z, w]`, as
/// `2·atan2(‖vec(r)‖, |w(r)|)` with `r = conj(q1) ⊗ q2`.
///
/// The product is written so that swapping `q1` and `q2` negates `vec(r)` exactly and keeps
/// `w(r)` bit-identical, hence the angle is bit-identical in either order.
#[inline]
pub(crate) fn geodesic_unit(q1: &[f64; 4], q2: &[f64; 4]) -> f64 {
    let [x1, y1, z1, w1] = *q1;
    let [x2, y2, z2, w2] = *q2;
    // conj(q1) ⊗ q2 = (w1·v2 − w2·v1 − v1 × v2,  w1·w2 + v1·v2)
    let ex = w1 * x2 - w2 * x1;
    let ey = w1 * y2 - w2 * y1;
    let ez = w1 * z2 - w2 * z1;
    let cx = y1 * z2 - z1 * y2;
    let cy = z1 * x2 - x1 * z2;
    let cz = x1 * y2 - y1 * x2;
    let vx = ex - cx;
    let vy = ey - cy;
    let vz = ez - cz;
    let w = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2;
    2.0 * (vx * vx + vy * vy + vz * vz).sqrt().atan2(w.abs())
}

/// The SO(3) geodesic angle θ ∈ [0, π] between the rotations of two quaternions
/// `[x, y, z, w]`:
///
/// θ = arccos((tr(R₁ᵀR₂) − 1)/2), evaluated in the numerically stable form
/// θ = 2·atan2(‖vec(r)‖, |w(r)|) with r = conj(q1) ⊗ q2.
///
/// The form is invariant to the scale of either quaternion (each is first divided by its
/// largest component to avoid overflow), and `q` and `−q` give the same angle. It is
/// symmetric: `geodesic_angle(a, b) == geodesic_angle(b, a)` bit for bit. Degenerate input
/// does not panic: a zero quaternion gives 0 and NaN components give NaN (use the validating
/// metrics to get an error instead).
#[must_use]
pub fn geodesic_angle(q1: [f64; 4], q2: [f64; 4]) -> f64 {
    let scale = |q: [f64; 4]| {
        let m = max_abs(&q);
        if m > 0.0 && m.is_finite() {
            q.map(|x| x / m)
        } else {
            q
        }
    };
    geodesic_unit(&scale(q1), &scale(q2))
}

/// Below this angle (radians) between the two quaternions slerp falls back to normalised
/// linear interpolation, whose error there is O(Ω³), far below f64 rounding.
const SLERP_LINEAR_BELOW: f64 = 1e-9;

/// Slerp between two unit quaternions along the shortest arc (`q1` is negated first when
/// ⟨q0, q1⟩ < 0). The result is renormalised.
pub(crate) fn slerp_unit(q0: &[f64; 4], q1: &[f64; 4], t: f64) -> [f64; 4] {
    let dot: f64 = q0.iter().zip(q1).map(|(a, b)| a * b).sum();
    let q1 = if dot < 0.0 { q1.map(|x| -x) } else { *q1 };
    // The angle between the two 4-vectors, in the stable form 2·atan2(‖q1−q0‖, ‖q1+q0‖).
    let (diff, sum) = q0.iter().zip(&q1).fold((0.0, 0.0), |(d, s), (a, b)| {
        (d + (b - a) * (b - a), s + (b + a) * (b + a))
    });
    let omega = 2.0 * diff.sqrt().atan2(sum.sqrt());
    let (c0, c1) = if omega < SLERP_LINEAR_BELOW {
        (1.0 - t, t)
    } else {
        let s = omega.sin();
        (((1.0 - t) * omega).sin() / s, (t * omega).sin() / s)
    };
    let mut out = [0.0; 4];
    for ((o, a), b) in out.iter_mut().zip(q0).zip(&q1) {
        *o = c0 * a + c1 * b;
    }
    // The blend of two unit quaternions is never zero here (the arc is at most 90°), so this
    // cannot fail; keep the blend if it somehow did.
    unit_vector(&out).unwrap_or(out)
}

/// Spherical linear interpolation of two rotations `[x, y, z, w]` along the shortest arc:
///
/// q(t) = sin((1−t)Ω)/sin Ω · q0 + sin(tΩ)/sin Ω · q1', where q1' = −q1 if ⟨q0, q1⟩ < 0
/// (else q1) and Ω is the angle between q0 and q1' (for Ω < 1e-9 rad, normalised linear
/// interpolation). `t = 0` gives q0 and `t = 1` gives q1' (the rotation of q1); other `t`
/// extrapolate along the same great circle.
///
/// Both quaternions are normalised first. The result is a unit quaternion.
///
/// # Errors
/// [`MetricError::NonFinite`] (input `"q0"`/`"q1"`, index 0) for NaN/inf components,
/// [`MetricError::ZeroQuaternion`] for a zero quaternion,
/// [`MetricError::NonFiniteParameter`] for a non-finite `t`.
pub fn slerp(q0: [f64; 4], q1: [f64; 4], t: f64) -> Result<[f64; 4], MetricError> {
    let unit = |q: &[f64; 4], input: &'static str| {
        if q.iter().any(|x| !x.is_finite()) {
            return Err(MetricError::NonFinite { input, index: 0 });
        }
        unit_vector(q).ok_or(MetricError::ZeroQuaternion { input, index: 0 })
    };
    let a = unit(&q0, "q0")?;
    let b = unit(&q1, "q1")?;
    if !t.is_finite() {
        return Err(MetricError::NonFiniteParameter { name: "t" });
    }
    Ok(slerp_unit(&a, &b, t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn about_z(angle: f64) -> [f64; 4] {
        [0.0, 0.0, (angle / 2.0).sin(), (angle / 2.0).cos()]
    }

    #[test]
    fn geodesic_of_known_rotations() {
        let id = [0.0, 0.0, 0.0, 1.0];
        assert_eq!(geodesic_angle(id, id), 0.0);
        assert!((geodesic_angle(id, about_z(PI / 6.0)) - PI / 6.0).abs() < 1e-15);
        assert!((geodesic_angle(about_z(0.3), about_z(-0.4)) - 0.7).abs() < 1e-15);
        assert!((geodesic_angle(id, [1.0, 0.0, 0.0, 0.0]) - PI).abs() < 1e-15);
    }

    #[test]
    fn geodesic_sign_and_scale_invariant_and_symmetric() {
        let q = [0.1, -0.7, 0.3, 0.5];
        let r = [-0.4, 0.2, 0.9, -0.1];
        let neg = q.map(|x| -x);
        assert_eq!(geodesic_angle(q, neg), 0.0);
        assert_eq!(geodesic_angle(q, r), geodesic_angle(r, q));
        let scaled = q.map(|x| 3.0 * x);
        assert!((geodesic_angle(scaled, r) - geodesic_angle(q, r)).abs() < 1e-15);
        assert_eq!(geodesic_angle(neg, r), geodesic_angle(q, r));
        let huge = q.map(|x| x * 1e300);
        assert!((geodesic_angle(huge, r) - geodesic_angle(q, r)).abs() < 1e-15);
    }

    #[test]
    fn geodesic_degenerate_input_does_not_panic() {
        assert_eq!(geodesic_angle([0.0; 4], [0.0, 0.0, 0.0, 1.0]), 0.0);
        assert!(geodesic_angle([f64::NAN, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0]).is_nan());
    }

    #[test]
    fn slerp_takes_the_shortest_arc() {
        // 170° and 190° (= −170°) about z: the short way passes through 180°, 20° in all.
        let q0 = about_z(170f64.to_radians());
        let q1 = about_z(190f64.to_radians());
        let mid = slerp(q0, q1, 0.5).unwrap();
        assert!(geodesic_angle(mid, about_z(PI)) < 1e-12);
        // The same rotation with the other sign: ⟨q0, −q1⟩ < 0, so slerp must flip it back,
        // otherwise it would go the long way (340°) round.
        let q1_flipped = q1.map(|x| -x);
        assert!(q0.iter().zip(&q1_flipped).map(|(a, b)| a * b).sum::<f64>() < 0.0);
        let mid2 = slerp(q0, q1_flipped, 0.5).unwrap();
        assert!(geodesic_angle(mid2, about_z(PI)) < 1e-12);
        let quarter = slerp(about_z(0.0), about_z(1.0), 0.25).unwrap();
        assert!(geodesic_angle(quarter, about_z(0.25)) < 1e-12);
    }

    #[test]
    fn slerp_endpoints_and_nearby_inputs() {
        let q0 = [0.1, -0.7, 0.3, 0.5];
        let q1 = [-0.4, 0.2, 0.9, -0.1];
        let u0 = unit_vector(&q0).unwrap();
        let s0 = slerp(q0, q1, 0.0).unwrap();
        let s1 = slerp(q0, q1, 1.0).unwrap();
        assert!(geodesic_angle(s0, u0) < 1e-12);
        assert!(geodesic_angle(s1, q1) < 1e-12);
        let norm: f64 = s1.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-15);
        // Identical and nearly identical endpoints use the linear fallback.
        assert!(geodesic_angle(slerp(q0, q0, 0.3).unwrap(), q0) < 1e-15);
        let near = about_z(1e-12);
        let s = slerp(about_z(0.0), near, 0.5).unwrap();
        assert!(geodesic_angle(s, about_z(5e-13)) < 1e-15);
    }

    #[test]
    fn slerp_rejects_bad_input() {
        let id = [0.0, 0.0, 0.0, 1.0];
        assert_eq!(
            slerp([0.0; 4], id, 0.5),
            Err(MetricError::ZeroQuaternion {
                input: "q0",
                index: 0
            })
        );
        assert_eq!(
            slerp(id, [f64::NAN, 0.0, 0.0, 1.0], 0.5),
            Err(MetricError::NonFinite {
                input: "q1",
                index: 0
            })
        );
        assert_eq!(
            slerp(id, id, f64::INFINITY),
            Err(MetricError::NonFiniteParameter { name: "t" })
        );
    }

    #[test]
    fn trajectory_from_json() {
        let json = r#"{"poses": [
            {"t": 0.0, "position": [0, 0, 0], "quaternion": [0, 0, 0, 2]},
            {"t": 0.5, "position": [1, 2, 3], "quaternion": [0, 0, 1, 1]}
        ]}"#;
        let traj = Trajectory::from_json_str(json).unwrap();
        assert_eq!(traj.poses.len(), 2);
        assert_eq!(traj.poses[0].quaternion, [0.0, 0.0, 0.0, 1.0]);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((traj.poses[1].quaternion[2] - h).abs() < 1e-15);
        assert_eq!(traj.positions()[1], [1.0, 2.0, 3.0]);
        assert_eq!(traj.to_poses()[1].position, [1.0, 2.0, 3.0]);
        // Round trip through serde.
        let text = serde_json::to_string(&traj).unwrap();
        assert_eq!(Trajectory::from_json_str(&text).unwrap(), traj);
    }

    #[test]
    fn trajectory_errors_name_the_pose() {
        let zero = r#"{"poses": [
            {"t": 0, "position": [0, 0, 0], "quaternion": [0, 0, 0, 1]},
            {"t": 1, "position": [0, 0, 0], "quaternion": [0, 0, 0, 0]}]}"#;
        let err = Trajectory::from_json_str(zero).unwrap_err();
        assert_eq!(
            err,
            MetricError::ZeroQuaternion {
                input: "poses",
                index: 1
            }
        );
        assert!(err.to_string().contains("pose 1"));

        let short = r#"{"poses": [{"t": 0, "position": [0, 0], "quaternion": [0, 0, 0, 1]}]}"#;
        assert!(matches!(
            Trajectory::from_json_str(short),
            Err(MetricError::WrongDimension {
                index: 0,
                found: 2,
                ..
            })
        ));
        let quat5 =
            r#"{"poses": [{"t": 0, "position": [0, 0, 0], "quaternion": [0, 0, 0, 1, 0]}]}"#;
        assert!(matches!(
            Trajectory::from_json_str(quat5),
            Err(MetricError::WrongDimension {
                index: 0,
                found: 5,
                ..
            })
        ));
        let missing = r#"{"poses": [
            {"t": 0, "position": [0, 0, 0], "quaternion": [0, 0, 0, 1]},
            {"t": 1, "position": [0, 0, 0], "quaternion": [0, 0, 0, 1]},
            {"position": [0, 0, 0], "quaternion": [0, 0, 0, 1]}]}"#;
        let err = Trajectory::from_json_str(missing).unwrap_err();
        assert!(
            matches!(err, MetricError::Json { index: Some(2), .. }),
            "{err}"
        );
        assert!(err.to_string().contains("element 2"));
        assert_eq!(
            Trajectory::from_json_str(r#"{"poses": []}"#),
            Err(MetricError::Empty { input: "poses" })
        );
        assert!(matches!(
            Trajectory::from_json_str("not json"),
            Err(MetricError::Json { index: None, .. })
        ));
    }
}
