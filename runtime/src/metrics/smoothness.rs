//! TCP smoothness metrics of Valle, Lu, Ali, Arrieta, "Evaluating Uncertainty and Quality of
//! Visual Language Action-enabled Robots" (arXiv 2507.17049, 2025), with the formulas of the
//! authors' code (github pablovalle/VLA_UQ, `uncertainty/uncertainty_metrics.py`; the same
//! formulas are in chengjie-lu/DeepLUQ, `src/deepluq/metrics_vla.py`).
//!
//! All take the TCP positions p_0 .. p_{T−1} (`[x, y, z]`, metres) and reduce each axis
//! separately, then average the three axes. Lower is steadier.

use super::error::MetricError;

/// The window length of the authors' study (`TIME_RANGE = 8`) used by
/// [`tcp_pi_windowed_episode`]: no value before step 7.
pub const TCP_PI_TIME_RANGE: usize = 8;

/// The number of samples in each window of [`tcp_pi_windowed_episode`]: p_{k−5} .. p_k.
pub const TCP_PI_WINDOW_SAMPLES: usize = 6;

fn check(positions: &[[f64; 3]], metric: &'static str, required: usize) -> Result<(), MetricError> {
    if positions.len() < required {
        return Err(MetricError::TooShort {
            metric,
            required,
            found: positions.len(),
        });
    }
    match positions
        .iter()
        .position(|p| p.iter().any(|x| !x.is_finite()))
    {
        Some(index) => Err(MetricError::NonFinite {
            input: "positions",
            index,
        }),
        None => Ok(()),
    }
}

/// Per axis, the mean absolute `order`-th difference (differences taken repeatedly, as
/// `numpy.diff(p, n=order, axis=0)`), divided by `divisor`. Needs `len > order`.
fn mean_abs_difference(positions: &[[f64; 3]], order: usize, divisor: f64) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (axis, o) in out.iter_mut().enumerate() {
        let mut series: Vec<f64> = positions
            .iter()
            .map(|p| p.get(axis).copied().unwrap_or(0.0))
            .collect();
        for _ in 0..order {
            series = series
                .windows(2)
                .map(|w| match w {
                    [a, b] => b - a,
                    _ => 0.0,
                })
                .collect();
        }
        let sum: f64 = series.iter().map(|d| d.abs()).sum();
        *o = sum / series.len() as f64 / divisor;
    }
    out
}

fn axis_mean(v: [f64; 3]) -> f64 {
    let [x, y, z] = v;
    (x + y + z) / 3.0
}

/// TCP-PI per axis: PI_c = (1/(T−1)) Σ_{t=1..T−1} |p_{t,c} − p_{t−1,c}| for c ∈ {x, y, z},
/// the mean absolute **first** difference of each coordinate (T ≥ 2). See [`tcp_pi`].
///
/// # Errors
/// [`MetricError::TooShort`] for T < 2, [`MetricError::NonFinite`] naming the sample.
pub fn tcp_pi_per_axis(positions: &[[f64; 3]]) -> Result<[f64; 3], MetricError> {
    check(positions, "TCP-PI", 2)?;
    Ok(mean_abs_difference(positions, 1, 1.0))
}

/// TCP position instability, TCP-PI = (PI_x + PI_y + PI_z)/3 with
/// PI_c = (1/(T−1)) Σ_{t=1..T−1} |p_{t,c} − p_{t−1,c}| (T ≥ 2): the mean over the axes of
/// the mean absolute first difference, as in the authors' code
/// (`compute_TCP_position_instability`). Lower is steadier.
///
/// Note: the inspection paper describes TCP-PI as "based on second-order differences";
/// that is TCP-VI ([`tcp_vi`]) in the original code. This function follows the original
/// code: first differences.
///
/// # Errors
/// [`MetricError::TooShort`] for T < 2, [`MetricError::NonFinite`] naming the sample.
pub fn tcp_pi(positions: &[[f64; 3]]) -> Result<f64, MetricError> {
    tcp_pi_per_axis(positions).map(axis_mean)
}

/// TCP velocity instability, TCP-VI = mean over the axes of
/// (1/(T−2)) Σ_{t=1..T−2} |p_{t+1,c} − 2p_{t,c} + p_{t−1,c}| / 2, the mean absolute second
/// difference halved (`compute_TCP_velocity_instability`, T ≥ 3).
///
/// # Errors
/// [`MetricError::TooShort`] for T < 3, [`MetricError::NonFinite`] naming the sample.
pub fn tcp_vi(positions: &[[f64; 3]]) -> Result<f64, MetricError> {
    check(positions, "TCP-VI", 3)?;
    Ok(axis_mean(mean_abs_difference(positions, 2, 2.0)))
}

/// TCP acceleration instability, TCP-AI = mean over the axes of
/// (1/(T−3)) Σ |Δ³p_c| / 4, the mean absolute third difference divided by 4
/// (`compute_TCP_acceleration_instability`, T ≥ 4).
///
/// # Errors
/// [`MetricError::TooShort`] for T < 4, [`MetricError::NonFinite`] naming the sample.
pub fn tcp_ai(positions: &[[f64; 3]]) -> Result<f64, MetricError> {
    check(positions, "TCP-AI", 4)?;
    Ok(axis_mean(mean_abs_difference(positions, 3, 4.0)))
}

/// The per-episode TCP-PI of the authors' study (window `TIME_RANGE` = 8,
/// `experiments/model_interface_allMetrics.py` then `result_analysis/RQ2_spearman.py`):
/// at each step k = 7 .. T−1 take [`tcp_pi`] of the window p_{k−5} .. p_k (6 samples,
/// 5 differences); steps 0 .. 6 count as 0; the value is the mean of these T numbers,
/// (1/T) Σ_{k=7..T−1} TCP-PI(p_{k−5..k}). It is 0 when 1 ≤ T < 8.
///
/// As for [`tcp_pi`], the inspection paper's "second-order differences" description is
/// TCP-VI in the original code; this uses first differences like the code.
///
/// # Errors
/// [`MetricError::TooShort`] for T = 0, [`MetricError::NonFinite`] naming the sample.
pub fn tcp_pi_windowed_episode(positions: &[[f64; 3]]) -> Result<f64, MetricError> {
    check(positions, "windowed TCP-PI", 1)?;
    // The window ending at step k = TIME_RANGE − 1 = 7 starts at sample k − 5 = 2.
    let first_window_start = TCP_PI_TIME_RANGE - TCP_PI_WINDOW_SAMPLES;
    let sum: f64 = positions
        .windows(TCP_PI_WINDOW_SAMPLES)
        .skip(first_window_start)
        .map(|w| axis_mean(mean_abs_difference(w, 1, 1.0)))
        .sum();
    Ok(sum / positions.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: usize, step: f64) -> Vec<[f64; 3]> {
        (0..n).map(|k| [k as f64 * step, 0.5, -1.0]).collect()
    }

    #[test]
    fn straight_line() {
        let p = line(12, 1.0 / 32.0);
        assert_eq!(tcp_pi_per_axis(&p).unwrap(), [1.0 / 32.0, 0.0, 0.0]);
        assert_eq!(tcp_pi(&p).unwrap(), 1.0 / 96.0);
        assert_eq!(tcp_vi(&p).unwrap(), 0.0);
        assert_eq!(tcp_ai(&p).unwrap(), 0.0);
        // Steps 7..11 (5 of 12) each have TCP-PI 1/96.
        let w = tcp_pi_windowed_episode(&p).unwrap();
        assert!((w - 5.0 / 96.0 / 12.0).abs() < 1e-17);
    }

    #[test]
    fn zigzag_and_constant_acceleration() {
        let zig: Vec<[f64; 3]> = (0..9)
            .map(|k| {
                [
                    0.0,
                    if k % 2 == 0 {
                        1.0 / 128.0
                    } else {
                        -1.0 / 128.0
                    },
                    0.0,
                ]
            })
            .collect();
        assert_eq!(tcp_pi(&zig).unwrap(), 1.0 / 192.0);
        assert_eq!(tcp_vi(&zig).unwrap(), 1.0 / 192.0);
        assert_eq!(tcp_ai(&zig).unwrap(), 1.0 / 192.0);
        let acc: Vec<[f64; 3]> = (0..10)
            .map(|k| [0.001 * (k * k) as f64, 0.0, 0.0])
            .collect();
        assert!((tcp_pi(&acc).unwrap() - 0.003).abs() < 1e-15);
        assert!((tcp_vi(&acc).unwrap() - 0.002 / 2.0 / 3.0).abs() < 1e-15);
        assert!(tcp_ai(&acc).unwrap().abs() < 1e-15);
        assert!((tcp_pi_windowed_episode(&acc).unwrap() - 0.0011).abs() < 1e-15);
    }

    #[test]
    fn short_inputs_are_errors_not_nan() {
        let p = line(3, 0.1);
        assert_eq!(
            tcp_pi(&p[..1]),
            Err(MetricError::TooShort {
                metric: "TCP-PI",
                required: 2,
                found: 1
            })
        );
        assert!(tcp_pi(&p[..2]).is_ok());
        assert_eq!(
            tcp_vi(&p[..2]),
            Err(MetricError::TooShort {
                metric: "TCP-VI",
                required: 3,
                found: 2
            })
        );
        assert!(tcp_vi(&p).is_ok());
        assert_eq!(
            tcp_ai(&p),
            Err(MetricError::TooShort {
                metric: "TCP-AI",
                required: 4,
                found: 3
            })
        );
        assert!(tcp_pi(&[]).is_err());
        assert!(tcp_pi_windowed_episode(&[]).is_err());
        assert_eq!(tcp_pi_windowed_episode(&line(7, 0.1)).unwrap(), 0.0);
        assert_eq!(tcp_pi_windowed_episode(&p[..1]).unwrap(), 0.0);
        let msg = tcp_ai(&p).unwrap_err().to_string();
        assert!(msg.contains("TCP-AI") && msg.contains('4'), "{msg}");
    }

    #[test]
    fn nan_input_is_an_error() {
        let mut p = line(10, 0.1);
        p[6][2] = f64::NAN;
        let expected = Err(MetricError::NonFinite {
            input: "positions",
            index: 6,
        });
        assert_eq!(tcp_pi(&p), expected);
        assert_eq!(tcp_vi(&p), expected);
        assert_eq!(tcp_ai(&p), expected);
        assert_eq!(tcp_pi_windowed_episode(&p), expected);
        p[6][2] = f64::NEG_INFINITY;
        assert_eq!(tcp_pi(&p), expected);
    }
}
