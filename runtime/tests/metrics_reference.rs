#![cfg(test)]
//! Checks `grasp_runtime::metrics` against the independent reference fixtures in
//! `../shared/peers/dtw_reference.json` (D_DTW, action similarity, TCP smoothness).
//!
//! The fixture file lives outside the project; when it is absent the test is skipped.
//! Every case of every section is recomputed from its stored inputs and every expected key
//! the metrics implement is compared to 1e-9 (absolute or relative). All mismatches are
//! collected and reported together.

use grasp_runtime::metrics::{
    action_angle, action_similarity, d_dtw, d_dtw_windowed, parse_action_vectors, resample, tcp_ai,
    tcp_pi, tcp_pi_per_axis, tcp_pi_windowed_episode, tcp_vi, MetricError, Pose, Weights,
};
use serde_json::Value;
use std::path::Path;

const REFERENCE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../shared/peers/dtw_reference.json"
);
const TOL: f64 = 1e-9;

/// Expected keys that the file records only for comparison: they are not metrics of the
/// papers, so they are deliberately not implemented.
const NOT_IMPLEMENTED: &[&str] = &[
    "D_sum_of_squares_cost",
    "dtw_sum_of_squares_cost",
    "D_linear_cost",
    "dtw_linear_cost",
    "second_difference_mean_l2",
];

#[derive(Default)]
struct Checker {
    mismatches: Vec<String>,
    comparisons: usize,
    max_abs: f64,
    max_abs_at: String,
    max_rel: f64,
    max_rel_at: String,
}

impl Checker {
    fn value(&mut self, case: &str, key: &str, got: f64, want: f64) {
        self.comparisons += 1;
        let abs = (got - want).abs();
        let rel = if want == 0.0 { 0.0 } else { abs / want.abs() };
        if abs.is_finite() && abs > self.max_abs {
            self.max_abs = abs;
            self.max_abs_at = format!("{case}: {key}");
        }
        // Relative error is only meaningful away from 0 (e.g. D = 2.7e-18 for A vs A).
        if want.abs() > 1e-12 && rel.is_finite() && rel > self.max_rel {
            self.max_rel = rel;
            self.max_rel_at = format!("{case}: {key}");
        }
        if !(abs <= TOL || (want != 0.0 && rel <= TOL)) {
            self.mismatches.push(format!(
                "{case}: {key}: got {got:e}, expected {want:e} (abs err {abs:e}, rel err {rel:e})"
            ));
        }
    }

    fn expected(&mut self, case: &str, expected: &Value, key: &str, got: f64) {
        match expected.get(key).and_then(Value::as_f64) {
            Some(want) => self.value(case, key, got, want),
            None => self.fail(case, key, "expected value missing or not a number"),
        }
    }

    fn fail(&mut self, case: &str, key: &str, message: impl std::fmt::Display) {
        self.mismatches.push(format!("{case}: {key}: {message}"));
    }
}

fn number(v: &Value) -> f64 {
    v.as_f64().expect("number")
}

fn array<const N: usize>(v: &Value) -> [f64; N] {
    let items = v.as_array().expect("array");
    assert_eq!(items.len(), N, "vector length");
    std::array::from_fn(|k| number(&items[k]))
}

fn list(v: &Value) -> &Vec<Value> {
    v.as_array().expect("list")
}

fn count(v: &Value) -> usize {
    usize::try_from(v.as_u64().expect("count")).expect("count fits usize")
}

fn poses(side: &Value) -> Vec<Pose> {
    list(&side["pos"])
        .iter()
        .zip(list(&side["quat_xyzw"]))
        .map(|(p, q)| Pose::new(array(p), array(q)))
        .collect()
}

fn check_dtw_case(ck: &mut Checker, case: &Value) {
    let name = case["name"].as_str().unwrap_or("?");
    let expected = &case["expected"];
    let a = poses(&case["a"]);
    let b = poses(&case["b"]);
    let m = count(&case["m"]);
    for (weights, d_key, dtw_key) in [
        (Weights::PAPER, "D", "dtw"),
        (
            Weights::POSITION_ONLY,
            "D_position_only",
            "dtw_position_only",
        ),
    ] {
        let result = match d_dtw(&a, &b, weights) {
            Ok(r) => r,
            Err(e) => return ck.fail(name, d_key, e),
        };
        ck.expected(name, expected, d_key, result.d);
        ck.expected(name, expected, dtw_key, result.dtw);
        if result.m != m {
            ck.fail(name, "m", format!("got {}, expected {m}", result.m));
        }
        // The definition requires independence of the argument order.
        match d_dtw(&b, &a, weights) {
            Ok(swapped) if swapped == result => {}
            other => ck.fail(
                name,
                &format!("{d_key} (b, a)"),
                format!("{other:?} != {result:?}"),
            ),
        }
        // A band as wide as the grid is the same as no band.
        match d_dtw_windowed(&a, &b, weights, Some(m.saturating_sub(1))) {
            Ok(full) if full == result => {}
            other => ck.fail(name, &format!("{d_key} (window m-1)"), format!("{other:?}")),
        }
        if d_key == "D" {
            if let Some(analytic) = expected.get("D_analytic") {
                ck.value(name, "D_analytic", result.d, number(analytic));
            }
        }
    }
    if let Some(resampled) = case.get("resampled").filter(|r| !r.is_null()) {
        let which = resampled["which"].as_str().unwrap_or("?");
        let (source, other) = match which {
            "a" => (&a, &b),
            "b" => (&b, &a),
            _ => return ck.fail(name, "resampled.which", which),
        };
        if source.len() < other.len() {
            ck.fail(
                name,
                "resampled.which",
                "the shorter trajectory was resampled",
            );
        }
        let want = poses(resampled);
        let got = match resample(source, m) {
            Ok(r) => r,
            Err(e) => return ck.fail(name, "resampled", e),
        };
        if got.len() != want.len() {
            return ck.fail(
                name,
                "resampled",
                format!("{} samples, expected {}", got.len(), want.len()),
            );
        }
        for (k, (g, w)) in got.iter().zip(&want).enumerate() {
            for c in 0..3 {
                ck.value(
                    name,
                    &format!("resampled.pos[{k}][{c}]"),
                    g.position[c],
                    w.position[c],
                );
            }
            // q and -q are the same rotation; compare with the sign aligned.
            let dot: f64 = g
                .quaternion
                .iter()
                .zip(&w.quaternion)
                .map(|(x, y)| x * y)
                .sum();
            let sign = if dot < 0.0 { -1.0 } else { 1.0 };
            for c in 0..4 {
                ck.value(
                    name,
                    &format!("resampled.quat_xyzw[{k}][{c}]"),
                    sign * g.quaternion[c],
                    w.quaternion[c],
                );
            }
        }
    }
    check_keys(
        ck,
        name,
        expected,
        &[
            "D",
            "dtw",
            "D_position_only",
            "dtw_position_only",
            "D_analytic",
        ],
    );
}

fn check_action_case(ck: &mut Checker, case: &Value) {
    let name = case["name"].as_str().unwrap_or("?");
    let expected = &case["expected"];
    // Read the vectors through the public JSON parser.
    let pred = parse_action_vectors(&case["pred"].to_string());
    let truth = parse_action_vectors(&case["true"].to_string());
    let (pred, truth) = match (pred, truth) {
        (Ok(p), Ok(t)) => (p, t),
        (p, t) => return ck.fail(name, "pred/true", format!("{p:?} {t:?}")),
    };
    let n = count(&case["n"]);
    if pred.len() != n {
        ck.fail(name, "n", format!("{} steps, expected {n}", pred.len()));
    }
    let result = match action_similarity(&pred, &truth, Weights::PAPER) {
        Ok(r) => r,
        Err(e) => return ck.fail(name, "mean", e),
    };
    ck.expected(name, expected, "mean", result.mean);
    if let Some(analytic) = expected.get("mean_analytic") {
        ck.value(name, "mean_analytic", result.mean, number(analytic));
    }
    for key in ["s", "s_analytic", "theta", "cs"] {
        let Some(want) = expected.get(key).map(list) else {
            if key != "s_analytic" {
                ck.fail(name, key, "missing");
            }
            continue;
        };
        if want.len() != result.per_step.len() {
            ck.fail(
                name,
                key,
                format!("{} steps, expected {}", result.per_step.len(), want.len()),
            );
            continue;
        }
        for (i, w) in want.iter().enumerate() {
            let got = match key {
                "s" | "s_analytic" => result.per_step[i],
                _ => {
                    let theta = action_angle(pred[i], truth[i], Weights::PAPER).unwrap();
                    if key == "theta" {
                        theta
                    } else {
                        theta.cos()
                    }
                }
            };
            ck.value(name, &format!("{key}[{i}]"), got, number(w));
        }
    }
    check_keys(
        ck,
        name,
        expected,
        &["mean", "mean_analytic", "s", "s_analytic", "theta", "cs"],
    );
}

type Scalar = fn(&[[f64; 3]]) -> Result<f64, MetricError>;

fn check_tcp_values(
    ck: &mut Checker,
    name: &str,
    prefix: &str,
    expected: &Value,
    positions: &[[f64; 3]],
) {
    let scalars: [(&str, Scalar); 4] = [
        ("TCP_PI", tcp_pi),
        ("TCP_VI", tcp_vi),
        ("TCP_AI", tcp_ai),
        ("TCP_PI_windowed_episode", tcp_pi_windowed_episode),
    ];
    for (key, metric) in scalars {
        let label = format!("{prefix}{key}");
        match (expected.get(key), metric(positions)) {
            (None, _) => {}
            // Recorded as undefined (null): the metric must refuse the short input.
            (Some(Value::Null), Err(MetricError::TooShort { .. })) => ck.comparisons += 1,
            (Some(Value::Null), other) => ck.fail(
                name,
                &label,
                format!("expected undefined (too short), got {other:?}"),
            ),
            (Some(want), Ok(got)) => ck.value(name, &label, got, number(want)),
            (Some(_), Err(e)) => ck.fail(name, &label, e),
        }
    }
    if let Some(want) = expected.get("TCP_PI_per_axis") {
        match tcp_pi_per_axis(positions) {
            Ok(got) => {
                let want: [f64; 3] = array(want);
                for c in 0..3 {
                    ck.value(
                        name,
                        &format!("{prefix}TCP_PI_per_axis[{c}]"),
                        got[c],
                        want[c],
                    );
                }
            }
            Err(e) => ck.fail(name, "TCP_PI_per_axis", e),
        }
    }
}

fn check_tcp_case(ck: &mut Checker, case: &Value) {
    let name = case["name"].as_str().unwrap_or("?");
    let expected = &case["expected"];
    let positions: Vec<[f64; 3]> = list(&case["positions"])
        .iter()
        .map(|row| {
            // A wider row is cut to its first three columns, as the authors' code does.
            let row = list(row);
            std::array::from_fn(|c| number(&row[c]))
        })
        .collect();
    let n = count(&case["n"]);
    if positions.len() != n {
        ck.fail(
            name,
            "n",
            format!("{} samples, expected {n}", positions.len()),
        );
    }
    if expected.get("TCP_PI").is_none() {
        ck.fail(name, "TCP_PI", "missing");
    }
    check_tcp_values(ck, name, "", expected, &positions);
    let keys = [
        "TCP_PI",
        "TCP_PI_per_axis",
        "TCP_VI",
        "TCP_AI",
        "TCP_PI_windowed_episode",
    ];
    if let Some(analytic) = expected.get("analytic") {
        check_tcp_values(ck, name, "analytic.", analytic, &positions);
        check_keys(ck, name, analytic, &keys);
    }
    let mut with_analytic = keys.to_vec();
    with_analytic.push("analytic");
    check_keys(ck, name, expected, &with_analytic);
}

/// Every key of `expected` must be either checked or listed as not implemented, so that a
/// new expected value in the file cannot go unnoticed.
fn check_keys(ck: &mut Checker, name: &str, expected: &Value, checked: &[&str]) {
    let Some(map) = expected.as_object() else {
        return ck.fail(name, "expected", "not an object");
    };
    for key in map.keys() {
        if !checked.contains(&key.as_str()) && !NOT_IMPLEMENTED.contains(&key.as_str()) {
            ck.fail(name, key, "expected key is not checked by this test");
        }
    }
}

type CaseCheck = fn(&mut Checker, &Value);

#[test]
fn metrics_match_the_reference_fixtures() {
    let path = Path::new(REFERENCE);
    if !path.exists() {
        println!(
            "metrics_reference: skipped, because ../shared is absent ({} not found)",
            path.display()
        );
        return;
    }
    let text = std::fs::read_to_string(path).unwrap();
    let reference: Value = serde_json::from_str(&text).unwrap();
    let weights = Weights::PAPER;
    assert_eq!(number(&reference["w_t"]), weights.w_t);
    assert_eq!(number(&reference["w_r"]), weights.w_r);
    assert_eq!(number(&reference["action_similarity"]["w_t"]), weights.w_t);
    assert_eq!(number(&reference["action_similarity"]["w_r"]), weights.w_r);
    assert_eq!(reference["quaternion_order"].as_str(), Some("xyzw"));

    let mut ck = Checker::default();
    let sections: [(&str, &Value, CaseCheck); 3] = [
        ("cases", &reference["cases"], check_dtw_case),
        (
            "action_similarity.cases",
            &reference["action_similarity"]["cases"],
            check_action_case,
        ),
        (
            "tcp_pi.cases",
            &reference["tcp_pi"]["cases"],
            check_tcp_case,
        ),
    ];
    let mut total = 0;
    let mut in_file = 0;
    for (section, cases, check) in sections {
        let cases = list(cases);
        assert!(!cases.is_empty(), "{section} has no cases");
        let mut checked = 0;
        for case in cases {
            let before = ck.comparisons;
            check(&mut ck, case);
            assert!(
                ck.comparisons > before,
                "{section}: case {} compared nothing",
                case["name"]
            );
            checked += 1;
        }
        println!("metrics_reference: {section}: {checked} cases checked");
        assert_eq!(
            checked,
            cases.len(),
            "{section}: not every case was checked"
        );
        total += checked;
        in_file += cases.len();
    }
    println!(
        "metrics_reference: {total} cases, {} comparisons, {} mismatches; \
         max abs err {:e} ({}), max rel err {:e} ({}; over |expected| > 1e-12)",
        ck.comparisons,
        ck.mismatches.len(),
        ck.max_abs,
        ck.max_abs_at,
        ck.max_rel,
        ck.max_rel_at,
    );
    assert_eq!(total, in_file);
    assert!(
        ck.mismatches.is_empty(),
        "{} mismatches against {REFERENCE}:\n{}",
        ck.mismatches.len(),
        ck.mismatches.join("\n")
    );
}
