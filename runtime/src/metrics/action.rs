//! Action similarity S̄ between predicted and true 6-D actions (the action metric of the VLA
//! feature-following inspection paper).

use std::f64::consts::PI;

use super::dtw::Weights;
use super::error::MetricError;
use super::pose::unit_vector;

/// The weights of [`action_similarity`]: ṽ = [w_t·t ; w_r·γ].
pub type ActionWeights = Weights;

/// The result of [`action_similarity`].
#[derive(Debug, Clone, PartialEq)]
pub struct SimilarityResult {
    /// S̄ = (1/N) Σ s_i.
    pub mean: f64,
    /// The per-step similarities s_i = 1 − θ_i/π ∈ [0, 1], in step order.
    pub per_step: Vec<f64>,
}

/// ṽ = [w_t·t ; w_r·γ].
fn weighted(v: &[f64; 6], weights: Weights) -> [f64; 6] {
    let mut out = *v;
    for (k, x) in out.iter_mut().enumerate() {
        *x *= if k < 3 { weights.w_t } else { weights.w_r };
    }
    out
}

/// θ between two finite action vectors, weights already validated.
fn step_angle(pred: &[f64; 6], truth: &[f64; 6], weights: Weights) -> f64 {
    let v = weighted(pred, weights);
    let u = weighted(truth, weights);
    match (unit_vector(&v), unit_vector(&u)) {
        // Both zero: CS = 1, θ = 0.
        (None, None) => 0.0,
        // Exactly one zero: CS = −1, θ = π.
        (None, Some(_)) | (Some(_), None) => PI,
        (Some(v), Some(u)) => {
            let (diff, sum) = v.iter().zip(&u).fold((0.0, 0.0), |(d, s), (a, b)| {
                (d + (a - b) * (a - b), s + (a + b) * (a + b))
            });
            2.0 * diff.sqrt().atan2(sum.sqrt())
        }
    }
}

fn check_finite(vectors: &[[f64; 6]], input: &'static str) -> Result<(), MetricError> {
    match vectors
        .iter()
        .position(|v| v.iter().any(|x| !x.is_finite()))
    {
        Some(index) => Err(MetricError::NonFinite { input, index }),
        None => Ok(()),
    }
}

/// The angle θ ∈ [0, π] of one step of [`action_similarity`]: θ = arccos(clip(CS, −1, 1))
/// with CS the cosine similarity of the weighted vectors ṽ = [w_t·t ; w_r·γ] of `pred`
/// and `truth` (CS = 1 if both are exactly zero, −1 if exactly one is), evaluated in the
/// stable form θ = 2·atan2(‖v̂ − û‖, ‖v̂ + û‖) with v̂ = ṽ/‖ṽ‖, û = ũ/‖ũ‖. The step's
/// similarity is s = 1 − θ/π and its cosine CS = cos θ.
///
/// # Errors
/// [`MetricError::NonFinite`] (input `"pred"`/`"truth"`, index 0) or
/// [`MetricError::InvalidWeights`].
pub fn action_angle(
    pred: [f64; 6],
    truth: [f64; 6],
    weights: ActionWeights,
) -> Result<f64, MetricError> {
    let weights = weights.validate()?;
    check_finite(&[pred], "pred")?;
    check_finite(&[truth], "truth")?;
    Ok(step_angle(&pred, &truth, weights))
}

/// Action similarity S̄ of predicted and true actions v = (t, γ) = `[tx, ty, tz, γx, γy, γz]`
/// (translation, rotation; no gripper component):
///
/// * weighted vectors ṽ_i = [w_t·t ; w_r·γ] (default w_t = 1, w_r = 0.25);
/// * CS_i = 1 if ṽ_i and ũ_i are both the zero vector, −1 if exactly one is (all six
///   weighted components exactly 0), else ⟨ṽ_i, ũ_i⟩ / (‖ṽ_i‖‖ũ_i‖);
/// * θ_i = arccos(clip(CS_i, −1, 1)), evaluated as 2·atan2(‖v̂ − û‖, ‖v̂ + û‖) (exact near
///   CS = ±1, where arccos loses about 1e-8 rad);
/// * s_i = 1 − θ_i/π (both zero → 1, one zero → 0, opposite → 0, orthogonal → 0.5,
///   parallel → 1), and S̄ = (1/N) Σ s_i.
///
/// Any scale of a non-zero vector is accepted (it is normalised without overflow).
/// See [`action_angle`] for one step.
///
/// # Errors
/// [`MetricError::Empty`] (`"pred"`) for N = 0, [`MetricError::LengthMismatch`] if the
/// lists differ in length, [`MetricError::NonFinite`] naming `"pred"` or `"truth"` and the
/// step, [`MetricError::InvalidWeights`].
pub fn action_similarity(
    pred: &[[f64; 6]],
    truth: &[[f64; 6]],
    weights: ActionWeights,
) -> Result<SimilarityResult, MetricError> {
    let weights = weights.validate()?;
    if pred.len() != truth.len() {
        return Err(MetricError::LengthMismatch {
            pred: pred.len(),
            truth: truth.len(),
        });
    }
    if pred.is_empty() {
        return Err(MetricError::Empty { input: "pred" });
    }
    check_finite(pred, "pred")?;
    check_finite(truth, "truth")?;
    let per_step: Vec<f64> = pred
        .iter()
        .zip(truth)
        .map(|(v, u)| 1.0 - step_angle(v, u, weights) / PI)
        .collect();
    let mean = per_step.iter().sum::<f64>() / per_step.len() as f64;
    Ok(SimilarityResult { mean, per_step })
}

/// Reads action vectors from a JSON list of lists of numbers, e.g.
/// `[[tx, ty, tz, γx, γy, γz], ...]`. Each vector must have 6 components, or 7, in which
/// case the 7th (the gripper) is dropped. An empty list gives an empty vector.
///
/// # Errors
/// [`MetricError::Json`] for malformed JSON or a non-numeric element (with its index),
/// [`MetricError::WrongDimension`] (input `"actions"`) for a vector of another length,
/// [`MetricError::NonFinite`] for a value outside the f64 range.
pub fn parse_action_vectors(json: &str) -> Result<Vec<[f64; 6]>, MetricError> {
    const INPUT: &str = "actions";
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(json).map_err(|e| MetricError::Json {
            index: None,
            message: e.to_string(),
        })?;
    rows.into_iter()
        .enumerate()
        .map(|(index, row)| {
            let values: Vec<f64> = serde_json::from_value(row).map_err(|e| MetricError::Json {
                index: Some(index),
                message: e.to_string(),
            })?;
            let Some(six) = values
                .get(..6)
                .filter(|_| matches!(values.len(), 6 | 7))
                .and_then(|s| <[f64; 6]>::try_from(s).ok())
            else {
                return Err(MetricError::WrongDimension {
                    input: INPUT,
                    index,
                    expected: "6 ([tx, ty, tz, gx, gy, gz]) or 7 (with gripper)",
                    found: values.len(),
                });
            };
            if six.iter().any(|x| !x.is_finite()) {
                return Err(MetricError::NonFinite {
                    input: INPUT,
                    index,
                });
            }
            Ok(six)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sim(v: [f64; 6], u: [f64; 6]) -> f64 {
        action_similarity(&[v], &[u], Weights::PAPER).unwrap().mean
    }

    #[test]
    fn zero_vector_cases() {
        let z = [0.0; 6];
        let v = [0.01, -0.02, 0.0, 0.1, 0.0, 0.0];
        assert_eq!(sim(z, z), 1.0);
        assert_eq!(sim(z, v), 0.0);
        assert_eq!(sim(v, z), 0.0);
        // −0.0 is zero too.
        assert_eq!(sim([-0.0; 6], z), 1.0);
        // A tiny vector is not zero.
        assert_eq!(sim(v.map(|x| x * 1e-12), v), 1.0);
    }

    #[test]
    fn orthogonal_opposite_parallel() {
        let v = [0.02, 0.0, 0.0, 0.0, 0.0, 0.0];
        let u = [0.0, 0.0, 0.0, 0.0, 0.3, 0.0];
        assert!((sim(v, u) - 0.5).abs() < 1e-15);
        assert_eq!(sim(v, v.map(|x| -2.5 * x)), 0.0);
        assert_eq!(sim(v, v.map(|x| 3e12 * x)), 1.0);
        let w = [0.3, -0.1, 0.2, 0.5, 0.4, -0.9];
        assert_eq!(sim(w, w), 1.0);
        assert_eq!(sim(w, w.map(|x| -x)), 0.0);
    }

    #[test]
    fn weights_change_the_angle() {
        // Weighted truth [1, 0, 0, 1, 0, 0] against pure translation: 45°, s = 0.75.
        let s = sim(
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0, 4.0, 0.0, 0.0],
        );
        assert!((s - 0.75).abs() < 1e-15);
        let unweighted = action_similarity(
            &[[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]],
            &[[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]],
            Weights::new(1.0, 1.0),
        )
        .unwrap();
        assert!((unweighted.mean - 0.75).abs() < 1e-15);
    }

    #[test]
    fn mean_and_per_step() {
        let a = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let b = [0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        let r = action_similarity(&[a, a, [0.0; 6]], &[a, b, a], Weights::PAPER).unwrap();
        assert_eq!(r.per_step.len(), 3);
        assert_eq!(r.per_step[0], 1.0);
        assert!((r.per_step[1] - 0.5).abs() < 1e-15);
        assert_eq!(r.per_step[2], 0.0);
        assert!((r.mean - 0.5).abs() < 1e-15);
        let theta = action_angle(a, b, Weights::PAPER).unwrap();
        assert!((theta - PI / 2.0).abs() < 1e-15);
    }

    #[test]
    fn bad_input_is_an_error() {
        let a = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(
            action_similarity(&[a, a], &[a], Weights::PAPER),
            Err(MetricError::LengthMismatch { pred: 2, truth: 1 })
        );
        assert_eq!(
            action_similarity(&[], &[], Weights::PAPER),
            Err(MetricError::Empty { input: "pred" })
        );
        let mut nan = a;
        nan[4] = f64::NAN;
        assert_eq!(
            action_similarity(&[a, a], &[a, nan], Weights::PAPER),
            Err(MetricError::NonFinite {
                input: "truth",
                index: 1
            })
        );
        assert!(matches!(
            action_similarity(&[a], &[a], Weights::new(f64::INFINITY, 0.25)),
            Err(MetricError::InvalidWeights { .. })
        ));
        assert_eq!(
            action_angle(a, [f64::NAN; 6], Weights::PAPER),
            Err(MetricError::NonFinite {
                input: "truth",
                index: 0
            })
        );
    }

    #[test]
    fn parses_six_and_seven_dimensional_vectors() {
        let v = parse_action_vectors("[[1, 2, 3, 4, 5, 6], [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 1.0]]")
            .unwrap();
        assert_eq!(
            v,
            vec![
                [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
                [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
            ]
        );
        assert_eq!(parse_action_vectors("[]").unwrap(), Vec::<[f64; 6]>::new());
        assert_eq!(
            parse_action_vectors("[[1, 2, 3, 4, 5, 6], [1, 2, 3, 4, 5]]"),
            Err(MetricError::WrongDimension {
                input: "actions",
                index: 1,
                expected: "6 ([tx, ty, tz, gx, gy, gz]) or 7 (with gripper)",
                found: 5
            })
        );
        assert!(matches!(
            parse_action_vectors("[[1, 2, 3, 4, 5, 6, 7, 8]]"),
            Err(MetricError::WrongDimension {
                index: 0,
                found: 8,
                ..
            })
        ));
        assert!(matches!(
            parse_action_vectors(r#"[[1, 2, 3, 4, 5, 6], [1, "x", 3, 4, 5, 6]]"#),
            Err(MetricError::Json { index: Some(1), .. })
        ));
        assert!(matches!(
            parse_action_vectors("{"),
            Err(MetricError::Json { index: None, .. })
        ));
    }
}
