//! D_DTW: dynamic time warping distance between two pose trajectories (the trajectory
//! metric of the VLA feature-following inspection paper), and the uniform resampling it uses.

use serde::{Deserialize, Serialize};

use super::error::MetricError;
use super::pose::{geodesic_unit, slerp_unit, validate_poses, Pose};

/// Translation and rotation weights `w_t` (per metre) and `w_r` (per radian).
///
/// The default is the paper's `w_t = 1`, `w_r = 0.25`. Both must be finite and
/// non-negative.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    /// Weight of the translation part (‖Δp‖ for D_DTW, `t` for action similarity).
    pub w_t: f64,
    /// Weight of the rotation part (θ for D_DTW, `γ` for action similarity).
    pub w_r: f64,
}

/// The weights of [`d_dtw`]: cell distance `w_t‖Δp‖ + w_r θ`.
pub type DtwWeights = Weights;

impl Weights {
    /// The paper's weights, `w_t = 1`, `w_r = 0.25`.
    pub const PAPER: Self = Self {
        w_t: 1.0,
        w_r: 0.25,
    };

    /// Position only, `w_t = 1`, `w_r = 0`: D_DTW then uses the cost ‖Δp‖², and `D·√m` is
    /// what position-only DTW libraries (dtaidistance `dtw_ndim`, tslearn) return.
    pub const POSITION_ONLY: Self = Self { w_t: 1.0, w_r: 0.0 };

    /// Weights `w_t`, `w_r` (validated when a metric uses them).
    #[must_use]
    pub const fn new(w_t: f64, w_r: f64) -> Self {
        Self { w_t, w_r }
    }

    /// Checks that both weights are finite and non-negative.
    pub(crate) fn validate(self) -> Result<Self, MetricError> {
        if self.w_t.is_finite() && self.w_r.is_finite() && self.w_t >= 0.0 && self.w_r >= 0.0 {
            Ok(self)
        } else {
            Err(MetricError::InvalidWeights {
                w_t: self.w_t,
                w_r: self.w_r,
            })
        }
    }
}

impl Default for Weights {
    /// [`Weights::PAPER`]: `w_t = 1`, `w_r = 0.25`.
    fn default() -> Self {
        Self::PAPER
    }
}

/// The result of [`d_dtw`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DtwResult {
    /// D_DTW = sqrt(DTW / m).
    pub d: f64,
    /// The accumulated cost DTW = S(m−1, m−1) (before the division by `m` and the root).
    pub dtw: f64,
    /// The number of samples compared: the length of the shorter trajectory.
    pub m: usize,
}

/// A trajectory as two flat, contiguous arrays (positions and unit quaternions), the layout
/// the DTW inner loop reads.
struct Flat {
    pos: Vec<[f64; 3]>,
    quat: Vec<[f64; 4]>,
}

impl Flat {
    fn from_poses(poses: &[Pose]) -> Self {
        Self {
            pos: poses.iter().map(|p| p.position).collect(),
            quat: poses.iter().map(|p| p.quaternion).collect(),
        }
    }

    fn with_capacity(m: usize) -> Self {
        Self {
            pos: Vec::with_capacity(m),
            quat: Vec::with_capacity(m),
        }
    }
}

/// `u_k = k(n−1)/(m−1)` in floating point: `k(n−1)` is an exact integer for any realistic
/// length, so this is correctly rounded and non-decreasing in `k`.
fn sample_coordinate(k: usize, n: usize, m: usize) -> f64 {
    (k as f64 * (n - 1) as f64) / (m - 1) as f64
}

/// `⌊u⌋` clamped to `max`, for `u ≥ 0`.
fn floor_index(u: f64, max: usize) -> usize {
    (u.floor() as usize).min(max)
}

/// Resamples validated poses (unit quaternions) to `m ≥ 1` samples, into flat arrays.
fn resample_flat(poses: &[Pose], m: usize) -> Flat {
    let n = poses.len();
    let mut out = Flat::with_capacity(m);
    if m == 1 || n == 1 {
        if let Some(first) = poses.first() {
            out.pos.resize(m, first.position);
            out.quat.resize(m, first.quaternion);
        }
        return out;
    }
    // u_k is non-decreasing in k, so the segments are visited in order: each sample k is
    // emitted from the segment [i, i+1] with i = min(⌊u_k⌋, n−2).
    let mut k = 0;
    for (i, segment) in poses.windows(2).enumerate() {
        let [p0, p1] = segment else { continue };
        while k < m {
            let u = sample_coordinate(k, n, m);
            if floor_index(u, n - 2) != i {
                break;
            }
            let t = u - i as f64;
            let mut position = [0.0; 3];
            for ((o, a), b) in position.iter_mut().zip(&p0.position).zip(&p1.position) {
                *o = a + t * (b - a);
            }
            out.pos.push(position);
            out.quat.push(slerp_unit(&p0.quaternion, &p1.quaternion, t));
            k += 1;
        }
    }
    out
}

/// Resamples a trajectory of `n` poses to `m` samples, uniformly in sample index:
///
/// u_k = k(n−1)/(m−1) for k = 0..m−1; i = ⌊u_k⌋ clamped to n−2; t = u_k − i;
/// p = lerp(p_i, p_{i+1}, t) = p_i + t(p_{i+1} − p_i);
/// q = slerp(q_i, q_{i+1}, t) along the shortest arc (q_{i+1} is negated first when
/// ⟨q_i, q_{i+1}⟩ < 0; see [`crate::metrics::slerp`]).
///
/// `m = 1` gives the first pose. `m = n` reproduces the input (up to normalisation and
/// rounding) and `m > n` upsamples by the same formula; a single-pose input gives `m` copies.
/// Quaternions are normalised first; the output quaternions are unit.
///
/// # Errors
/// [`MetricError::ZeroSampleCount`] for `m = 0`; [`MetricError::Empty`],
/// [`MetricError::NonFinite`] or [`MetricError::ZeroQuaternion`] (input `"poses"`, with the
/// pose index) for bad poses.
pub fn resample(poses: &[Pose], m: usize) -> Result<Vec<Pose>, MetricError> {
    if m == 0 {
        return Err(MetricError::ZeroSampleCount);
    }
    let poses = validate_poses(poses, "poses")?;
    let flat = resample_flat(&poses, m);
    Ok(flat
        .pos
        .into_iter()
        .zip(flat.quat)
        .map(|(p, q)| Pose::new(p, q))
        .collect())
}

/// D_DTW between two pose trajectories, the trajectory metric of the VLA feature-following
/// inspection paper, over the full grid. Same as [`d_dtw_windowed`] with `window = None`.
///
/// * Distance of two poses: dist(a_i, b_j) = w_t‖p_i − p_j‖₂ + w_r·θ(R_i, R_j), with θ the
///   geodesic angle ([`crate::metrics::geodesic_angle`]); `q` and `−q` are equal.
/// * A is the shorter trajectory (m = |A| ≤ n = |B|); if m < n, B is resampled to m samples
///   with [`resample`]. The result does not depend on the argument order.
/// * DTW with steps (i−1, j), (i, j−1), (i−1, j−1), each cell adding the **square** of the
///   weighted distance: S(i, j) = (w_t‖p_i − p'_j‖ + w_r θ_ij)² + min(S(i−1, j), S(i, j−1),
///   S(i−1, j−1)), S(0, 0) = dist(a_0, b'_0)², DTW = S(m−1, m−1). (Not w_t‖Δp‖² + w_r θ².)
/// * D_DTW = sqrt(DTW / m).
///
/// Use [`Weights::PAPER`] (the default, w_t = 1, w_r = 0.25) for the paper's metric and
/// [`Weights::POSITION_ONLY`] (w_r = 0, cost ‖Δp‖²) for the position-only variant.
///
/// O(m²) time, O(m) memory. The result can be +inf only if the squared costs overflow f64
/// (positions beyond about 1e150 m).
///
/// # Errors
/// [`MetricError::Empty`], [`MetricError::NonFinite`] or [`MetricError::ZeroQuaternion`]
/// naming the trajectory (`"a"` or `"b"`) and the pose index; [`MetricError::InvalidWeights`].
pub fn d_dtw(a: &[Pose], b: &[Pose], weights: DtwWeights) -> Result<DtwResult, MetricError> {
    d_dtw_windowed(a, b, weights, None)
}

/// D_DTW as in [`d_dtw`], optionally restricted to a Sakoe–Chiba band: with
/// `window = Some(w)` only cells with |i − j| ≤ w (on the m × m grid after resampling) are
/// allowed; `Some(0)` is the diagonal only (Σ of the diagonal costs) and `Some(w)` with
/// `w ≥ m − 1`, like `None`, is the full grid. The paper's metric, and the reference
/// fixtures, use the full grid (`None`).
///
/// # Errors
/// As [`d_dtw`].
pub fn d_dtw_windowed(
    a: &[Pose],
    b: &[Pose],
    weights: DtwWeights,
    window: Option<usize>,
) -> Result<DtwResult, MetricError> {
    let weights = weights.validate()?;
    let a = validate_poses(a, "a")?;
    let b = validate_poses(b, "b")?;
    let (short, long) = if a.len() <= b.len() { (a, b) } else { (b, a) };
    let m = short.len();
    let short = Flat::from_poses(&short);
    let long = if long.len() > m {
        resample_flat(&long, m)
    } else {
        Flat::from_poses(&long)
    };
    let dtw = dtw_core(&short, &long, weights, window);
    let d = (dtw / m as f64).sqrt();
    Ok(DtwResult { d, dtw, m })
}

/// The local cost (w_t‖p_a − p_b‖ + w_r θ)². θ is skipped when `w_r = 0` (it would be
/// multiplied by zero).
#[inline]
fn cell_cost(
    pa: &[f64; 3],
    qa: &[f64; 4],
    pb: &[f64; 3],
    qb: &[f64; 4],
    weights: Weights,
    with_rotation: bool,
) -> f64 {
    let [ax, ay, az] = *pa;
    let [bx, by, bz] = *pb;
    let (dx, dy, dz) = (ax - bx, ay - by, az - bz);
    let mut dist = weights.w_t * (dx * dx + dy * dy + dz * dz).sqrt();
    if with_rotation {
        dist += weights.w_r * geodesic_unit(qa, qb);
    }
    dist * dist
}

/// Accumulated DTW cost S(m−1, m−1) of `a` (rows) against `b` (columns), both of length m,
/// with two rolling rows of the cost matrix. Cells outside the band are +inf.
///
/// Row i covers columns lo..=hi with lo = i − w, hi = i + w (clamped). Each row reads the
/// previous row at columns lo−1..=hi: lo−1 is inside the previous band, and column hi is
/// either inside it or was set to +inf when the previous row finished (the buffer is
/// never written to the right of its band otherwise). `left` and `diag` live in registers.
fn dtw_core(a: &Flat, b: &Flat, weights: Weights, window: Option<usize>) -> f64 {
    let m = b.pos.len().min(b.quat.len());
    let Some(last) = m.checked_sub(1) else {
        return 0.0;
    };
    let band = window.unwrap_or(last).min(last);
    let with_rotation = weights.w_r != 0.0;
    let mut prev = vec![f64::INFINITY; m];
    let mut curr = vec![f64::INFINITY; m];
    for (i, (pa, qa)) in a.pos.iter().zip(&a.quat).enumerate() {
        let lo = i.saturating_sub(band);
        let hi = i.saturating_add(band).min(last);
        let (Some(row), Some(above), Some(b_pos), Some(b_quat)) = (
            curr.get_mut(lo..=hi),
            prev.get(lo..=hi),
            b.pos.get(lo..=hi),
            b.quat.get(lo..=hi),
        ) else {
            // Only reachable if `a` were longer than `b`, which the caller rules out.
            break;
        };
        // S(0, 0) = cost: row 0 starts from a virtual 0 on its left and has nothing above.
        let mut left = if i == 0 { 0.0 } else { f64::INFINITY };
        let mut diag = lo
            .checked_sub(1)
            .and_then(|j| prev.get(j))
            .copied()
            .unwrap_or(f64::INFINITY);
        for (((s, &up), pb), qb) in row.iter_mut().zip(above).zip(b_pos).zip(b_quat) {
            let best = left.min(up).min(diag);
            let value = cell_cost(pa, qa, pb, qb, weights, with_rotation) + best;
            *s = value;
            left = value;
            diag = up;
        }
        if let Some(s) = curr.get_mut(hi + 1) {
            *s = f64::INFINITY;
        }
        std::mem::swap(&mut prev, &mut curr);
    }
    prev.get(last).copied().unwrap_or(f64::INFINITY)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::pose::unit_vector;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    fn about_z(angle: f64) -> [f64; 4] {
        [0.0, 0.0, (angle / 2.0).sin(), (angle / 2.0).cos()]
    }

    /// A smooth-ish test trajectory of `n` poses.
    fn wavy(n: usize, phase: f64) -> Vec<Pose> {
        (0..n)
            .map(|k| {
                let s = k as f64 / n as f64;
                Pose::new(
                    [s, (3.0 * s + phase).sin() * 0.2, 0.1 * s * s],
                    unit_vector(&[0.3 * s, (2.0 * s + phase).cos(), 0.2, 1.0]).unwrap(),
                )
            })
            .collect()
    }

    /// The textbook full-matrix DTW, as an independent check of the rolling-row version.
    fn dtw_naive(a: &[Pose], b: &[Pose], w: Weights, window: Option<usize>) -> f64 {
        let m = a.len();
        let mut s = vec![vec![f64::INFINITY; m]; m];
        for i in 0..m {
            for j in 0..m {
                if let Some(w) = window {
                    if i.abs_diff(j) > w {
                        continue;
                    }
                }
                let dp = a[i]
                    .position
                    .iter()
                    .zip(&b[j].position)
                    .map(|(x, y)| (x - y) * (x - y))
                    .sum::<f64>()
                    .sqrt();
                let theta = crate::metrics::geodesic_angle(a[i].quaternion, b[j].quaternion);
                let c = (w.w_t * dp + w.w_r * theta).powi(2);
                let best = match (i, j) {
                    (0, 0) => 0.0,
                    (0, _) => s[0][j - 1],
                    (_, 0) => s[i - 1][0],
                    _ => s[i - 1][j].min(s[i][j - 1]).min(s[i - 1][j - 1]),
                };
                s[i][j] = c + best;
            }
        }
        s[m - 1][m - 1]
    }

    #[test]
    fn identical_trajectories_give_zero() {
        let a = wavy(40, 0.0);
        let r = d_dtw(&a, &a, Weights::PAPER).unwrap();
        assert_eq!(r.d, 0.0);
        assert_eq!(r.dtw, 0.0);
        assert_eq!(r.m, 40);
    }

    #[test]
    fn translation_offset_of_one_centimetre() {
        let a: Vec<Pose> = (0..25)
            .map(|k| Pose::new([0.0, 0.04 * k as f64, 0.0], about_z(0.1 * k as f64)))
            .collect();
        let b: Vec<Pose> = a
            .iter()
            .map(|p| {
                Pose::new(
                    [p.position[0] + 0.01, p.position[1], p.position[2]],
                    p.quaternion,
                )
            })
            .collect();
        let r = d_dtw(&a, &b, Weights::PAPER).unwrap();
        assert!((r.d - 0.01).abs() < 1e-15, "{}", r.d);
        let r = d_dtw(&a, &b, Weights::POSITION_ONLY).unwrap();
        assert!((r.d - 0.01).abs() < 1e-15, "{}", r.d);
    }

    #[test]
    fn rotation_offset_of_30_degrees() {
        // Same positions far apart along x; b rotated 30° about z from a at every step.
        let a: Vec<Pose> = (0..30)
            .map(|k| Pose::new([k as f64, 0.0, 0.0], about_z(0.05 * k as f64)))
            .collect();
        let b: Vec<Pose> = a
            .iter()
            .enumerate()
            .map(|(k, p)| Pose::new(p.position, about_z(0.05 * k as f64 + PI / 6.0)))
            .collect();
        let r = d_dtw(&a, &b, Weights::PAPER).unwrap();
        assert!((r.d - 0.25 * PI / 6.0).abs() < 1e-12, "{}", r.d);
        assert_eq!(d_dtw(&a, &b, Weights::POSITION_ONLY).unwrap().d, 0.0);
    }

    #[test]
    fn sign_flipped_quaternions_are_equal() {
        let a = wavy(20, 0.3);
        let b: Vec<Pose> = a
            .iter()
            .map(|p| Pose::new(p.position, p.quaternion.map(|x| -x)))
            .collect();
        assert!(d_dtw(&a, &b, Weights::PAPER).unwrap().d < 1e-15);
    }

    #[test]
    fn single_point_against_a_longer_trajectory() {
        let a = vec![Pose::new([0.0, 0.0, 0.0], about_z(0.0))];
        let b: Vec<Pose> = (0..10)
            .map(|k| Pose::new([0.3 + k as f64, 0.4, 0.0], about_z(1.0 + k as f64)))
            .collect();
        // B is resampled to its first pose: one cell, (0.5 + 0.25·1)².
        let r = d_dtw(&a, &b, Weights::PAPER).unwrap();
        assert_eq!(r.m, 1);
        assert!((r.dtw - 0.75f64.powi(2)).abs() < 1e-15);
        assert!((r.d - 0.75).abs() < 1e-15);
        assert_eq!(d_dtw(&b, &a, Weights::PAPER).unwrap(), r);
        assert_eq!(d_dtw(&a, &a, Weights::PAPER).unwrap().d, 0.0);
    }

    #[test]
    fn argument_order_does_not_matter() {
        let a = wavy(35, 0.0);
        let b = wavy(60, 1.0);
        let c = wavy(35, 2.0);
        for w in [
            Weights::PAPER,
            Weights::POSITION_ONLY,
            Weights::new(0.5, 3.0),
        ] {
            assert_eq!(d_dtw(&a, &b, w).unwrap(), d_dtw(&b, &a, w).unwrap());
            assert_eq!(d_dtw(&a, &c, w).unwrap(), d_dtw(&c, &a, w).unwrap());
        }
    }

    #[test]
    fn matches_the_full_matrix_dtw() {
        let a = wavy(23, 0.0);
        let b = wavy(23, 1.3);
        for w in [Weights::PAPER, Weights::POSITION_ONLY] {
            for window in [None, Some(0), Some(1), Some(3), Some(22), Some(100)] {
                let fast = d_dtw_windowed(&a, &b, w, window).unwrap().dtw;
                let naive = dtw_naive(&a, &b, w, window);
                assert!((fast - naive).abs() <= 1e-12 * naive.max(1.0), "{window:?}");
            }
        }
        // Window 0: only the diagonal.
        let diag: f64 = dtw_naive(&a, &b, Weights::PAPER, Some(0));
        assert!(diag >= dtw_naive(&a, &b, Weights::PAPER, None));
    }

    #[test]
    fn resampling_follows_the_definition() {
        let poses: Vec<Pose> = (0..4)
            .map(|k| Pose::new([k as f64, 0.0, 0.0], about_z(0.2 * k as f64)))
            .collect();
        // n = 4 to m = 3: u = 0, 1.5, 3 (the last clamped to segment 2 with t = 1).
        let r = resample(&poses, 3).unwrap();
        assert_eq!(r.len(), 3);
        assert_eq!(r[0].position, [0.0, 0.0, 0.0]);
        assert_eq!(r[1].position, [1.5, 0.0, 0.0]);
        assert_eq!(r[2].position, [3.0, 0.0, 0.0]);
        assert!(crate::metrics::geodesic_angle(r[1].quaternion, about_z(0.3)) < 1e-12);
        assert!(crate::metrics::geodesic_angle(r[2].quaternion, about_z(0.6)) < 1e-12);
        assert_eq!(resample(&poses, 1).unwrap(), vec![poses[0]]);
        assert_eq!(resample(&poses, 4).unwrap().len(), 4);
        assert_eq!(resample(&poses, 7).unwrap()[1].position, [0.5, 0.0, 0.0]);
        assert_eq!(resample(&poses[..1], 3).unwrap(), vec![poses[0]; 3]);
        assert_eq!(resample(&poses, 0), Err(MetricError::ZeroSampleCount));
        assert_eq!(resample(&[], 2), Err(MetricError::Empty { input: "poses" }));
    }

    #[test]
    fn bad_input_is_an_error() {
        let good = wavy(5, 0.0);
        let mut nan = good.clone();
        nan[3].position[1] = f64::NAN;
        assert_eq!(
            d_dtw(&good, &nan, Weights::PAPER),
            Err(MetricError::NonFinite {
                input: "b",
                index: 3
            })
        );
        let mut inf = good.clone();
        inf[0].quaternion[0] = f64::INFINITY;
        assert_eq!(
            d_dtw(&inf, &good, Weights::PAPER),
            Err(MetricError::NonFinite {
                input: "a",
                index: 0
            })
        );
        let mut zero = good.clone();
        zero[2].quaternion = [0.0; 4];
        let err = d_dtw(&good, &zero, Weights::PAPER).unwrap_err();
        assert_eq!(
            err,
            MetricError::ZeroQuaternion {
                input: "b",
                index: 2
            }
        );
        assert!(err.to_string().contains("pose 2"));
        assert_eq!(
            d_dtw(&[], &good, Weights::PAPER),
            Err(MetricError::Empty { input: "a" })
        );
        assert!(matches!(
            d_dtw(&good, &good, Weights::new(-1.0, 0.25)),
            Err(MetricError::InvalidWeights { .. })
        ));
        assert!(matches!(
            d_dtw(&good, &good, Weights::new(1.0, f64::NAN)),
            Err(MetricError::InvalidWeights { .. })
        ));
    }

    #[test]
    fn non_unit_quaternions_are_normalised() {
        let a = wavy(12, 0.0);
        let scaled: Vec<Pose> = a
            .iter()
            .map(|p| Pose::new(p.position, p.quaternion.map(|x| 7.5 * x)))
            .collect();
        assert!(d_dtw(&a, &scaled, Weights::PAPER).unwrap().d < 1e-14);
    }

    fn pose_strategy() -> impl Strategy<Value = Pose> {
        (
            prop::array::uniform3(-2.0f64..2.0),
            prop::array::uniform4(-1.0f64..1.0),
        )
            .prop_map(|(p, q)| {
                let norm: f64 = q.iter().map(|x| x * x).sum::<f64>().sqrt();
                Pose::new(p, if norm < 1e-3 { [0.0, 0.0, 0.0, 1.0] } else { q })
            })
    }

    proptest! {
        #[test]
        fn dtw_is_symmetric_non_negative_and_zero_on_itself(
            a in prop::collection::vec(pose_strategy(), 1..30),
            b in prop::collection::vec(pose_strategy(), 1..30),
            w_r in 0.0f64..2.0,
        ) {
            let w = Weights::new(1.0, w_r);
            let ab = d_dtw(&a, &b, w).unwrap();
            let ba = d_dtw(&b, &a, w).unwrap();
            prop_assert_eq!(ab, ba);
            prop_assert!(ab.d >= 0.0 && ab.d.is_finite());
            prop_assert_eq!(ab.m, a.len().min(b.len()));
            let aa = d_dtw(&a, &a, w).unwrap();
            prop_assert!(aa.d.abs() < 1e-12, "d(a, a) = {}", aa.d);
        }
    }
}
