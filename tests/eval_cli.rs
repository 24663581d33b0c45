//! `grasp eval trajectory` and `grasp eval actions`, run as the binary: known figures,
//! the output's keys, the reference fixtures of `../shared/peers/dtw_reference.json`
//! and the error paths.

#![cfg(test)]

use serde_json::{json, Value};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Output;

const REFERENCE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../shared/peers/dtw_reference.json"
);

/// A fresh directory for one test's files, removed when the test ends.
mod common;
use common::{grasp, TempDir};

fn temp_dir(test: &str) -> TempDir {
    TempDir::new("eval", test)
}

fn write(dir: &Path, name: &str, value: &Value) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, serde_json::to_string(value).unwrap()).unwrap();
    path
}

fn write_text(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// A trajectory file from positions and `[x, y, z, w]` quaternions.
fn trajectory(positions: &[[f64; 3]], quaternions: &[[f64; 4]]) -> Value {
    assert_eq!(positions.len(), quaternions.len());
    let poses: Vec<Value> = positions
        .iter()
        .zip(quaternions)
        .enumerate()
        .map(|(i, (p, q))| json!({"t": i as f64 * 0.1, "position": p, "quaternion": q}))
        .collect();
    json!({ "poses": poses })
}

/// A curved path in the x–z plane (y = 0.1), n samples.
fn path_xz(n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|i| {
            let s = i as f64;
            [0.3 + 0.02 * s, 0.1, 0.2 + 0.003 * s * s]
        })
        .collect()
}

fn about_z(angle: f64) -> [f64; 4] {
    [0.0, 0.0, (angle / 2.0).sin(), (angle / 2.0).cos()]
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Runs an `eval` subcommand with `--format json` and returns the parsed output.
fn eval_json(kind: &str, pred: &Path, reference: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "eval",
        kind,
        "--pred",
        pred.to_str().unwrap(),
        "--ref",
        reference.to_str().unwrap(),
        "--format",
        "json",
    ];
    args.extend_from_slice(extra);
    let out = grasp(&args);
    assert!(
        out.status.success(),
        "grasp {args:?} failed: {}",
        stderr(&out)
    );
    serde_json::from_str(stdout(&out).trim()).unwrap()
}

fn f(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("`{key}` is not a number in {v}"))
}

fn assert_close(actual: f64, expected: f64, tol: f64, what: &str) {
    let diff = (actual - expected).abs();
    assert!(
        diff <= tol || diff <= tol * expected.abs(),
        "{what}: got {actual}, expected {expected} (diff {diff:e})"
    );
}

fn keys(v: &Value) -> Vec<String> {
    v.as_object().unwrap().keys().cloned().collect()
}

#[test]
fn identical_trajectories_have_d_dtw_zero() {
    let dir = temp_dir("identical");
    let p = path_xz(12);
    let q: Vec<[f64; 4]> = (0..12).map(|i| about_z(0.05 * i as f64)).collect();
    let a = write(&dir, "a.json", &trajectory(&p, &q));
    let b = write(&dir, "b.json", &trajectory(&p, &q));
    let v = eval_json("trajectory", &a, &b, &[]);
    assert_eq!(f(&v, "d_dtw"), 0.0, "{v}");
    assert_eq!(v["m"], 12);
    assert_eq!(v["tcp_pi_pred"], v["tcp_pi_ref"]);
    assert_eq!(v["tcp_vi_pred"], v["tcp_vi_ref"]);
}

#[test]
fn one_centimetre_offset_is_0_01() {
    let dir = temp_dir("offset");
    let p = path_xz(25);
    // The offset is along y, perpendicular to the plane of the path, so no warping
    // brings the two closer than 1 cm.
    let shifted: Vec<[f64; 3]> = p.iter().map(|[x, y, z]| [*x, y + 0.01, *z]).collect();
    let q = vec![[0.0, 0.0, 0.0, 1.0]; 25];
    let a = write(&dir, "a.json", &trajectory(&p, &q));
    let b = write(&dir, "b.json", &trajectory(&shifted, &q));
    let v = eval_json("trajectory", &a, &b, &[]);
    assert_close(f(&v, "d_dtw"), 0.01, 1e-12, "1 cm offset");
    assert_eq!(v["m"], 25);
    // A constant offset changes neither smoothness figure.
    assert_close(
        f(&v, "tcp_pi_pred"),
        f(&v, "tcp_pi_ref"),
        1e-15,
        "TCP-PI of a shifted path",
    );
    assert_close(
        f(&v, "tcp_vi_pred"),
        f(&v, "tcp_vi_ref"),
        1e-15,
        "TCP-VI of a shifted path",
    );
}

#[test]
fn thirty_degree_rotation_offset_is_w_r_times_pi_over_6() {
    let dir = temp_dir("rotation");
    let p = path_xz(30);
    let a = write(
        &dir,
        "a.json",
        &trajectory(&p, &vec![[0.0, 0.0, 0.0, 1.0]; 30]),
    );
    let b = write(
        &dir,
        "b.json",
        &trajectory(&p, &vec![about_z(PI / 6.0); 30]),
    );
    let v = eval_json("trajectory", &a, &b, &[]);
    assert_close(f(&v, "d_dtw"), 0.25 * PI / 6.0, 1e-12, "30° offset");
    // The weights are the options': w_r = 1 gives θ itself, w_r = 0 nothing.
    let v = eval_json("trajectory", &a, &b, &["--w-r", "1"]);
    assert_close(f(&v, "d_dtw"), PI / 6.0, 1e-12, "30° offset, w_r = 1");
    let v = eval_json("trajectory", &a, &b, &["--w-r", "0"]);
    assert_eq!(f(&v, "d_dtw"), 0.0);
}

#[test]
fn trajectory_json_has_exactly_the_documented_keys() {
    let dir = temp_dir("keys");
    let p = path_xz(5);
    let q = vec![[0.0, 0.0, 0.0, 1.0]; 5];
    let a = write(&dir, "a.json", &trajectory(&p, &q));
    let v = eval_json("trajectory", &a, &a, &[]);
    assert_eq!(
        keys(&v),
        [
            "d_dtw",
            "m",
            "tcp_pi_pred",
            "tcp_pi_ref",
            "tcp_vi_pred",
            "tcp_vi_ref"
        ]
    );
    // Undefined smoothness figures are null: TCP-VI needs 3 poses, TCP-PI 2.
    let two = write(&dir, "two.json", &trajectory(&p[..2], &q[..2]));
    let one = write(&dir, "one.json", &trajectory(&p[..1], &q[..1]));
    let v = eval_json("trajectory", &two, &one, &[]);
    assert_eq!(
        keys(&v),
        [
            "d_dtw",
            "m",
            "tcp_pi_pred",
            "tcp_pi_ref",
            "tcp_vi_pred",
            "tcp_vi_ref"
        ]
    );
    assert!(v["tcp_pi_pred"].is_number(), "{v}");
    assert!(v["tcp_pi_ref"].is_null(), "{v}");
    assert!(v["tcp_vi_pred"].is_null(), "{v}");
    assert!(v["tcp_vi_ref"].is_null(), "{v}");
    assert_eq!(v["m"], 1);
}

#[test]
fn window_zero_is_the_diagonal() {
    // A path and the same path one sample late: the full grid warps the lag away
    // (almost), the diagonal cannot.
    let dir = temp_dir("window");
    let p = path_xz(20);
    let late: Vec<[f64; 3]> = std::iter::once(p[0])
        .chain(p[..19].iter().copied())
        .collect();
    let q = vec![[0.0, 0.0, 0.0, 1.0]; 20];
    let a = write(&dir, "a.json", &trajectory(&p, &q));
    let b = write(&dir, "b.json", &trajectory(&late, &q));
    let full = f(&eval_json("trajectory", &a, &b, &[]), "d_dtw");
    let diagonal = f(
        &eval_json("trajectory", &a, &b, &["--window", "0"]),
        "d_dtw",
    );
    let wide = f(
        &eval_json("trajectory", &a, &b, &["--window", "19"]),
        "d_dtw",
    );
    assert!(full < diagonal, "full {full}, diagonal {diagonal}");
    assert_eq!(full, wide);
}

#[test]
fn trajectory_human_output_has_the_figures_and_their_meaning() {
    let dir = temp_dir("human");
    let p = path_xz(25);
    let shifted: Vec<[f64; 3]> = p.iter().map(|[x, y, z]| [*x, y + 0.01, *z]).collect();
    let q = vec![[0.0, 0.0, 0.0, 1.0]; 25];
    let a = write(&dir, "a.json", &trajectory(&p, &q));
    let b = write(&dir, "b.json", &trajectory(&shifted, &q));
    let out = grasp(&[
        "eval",
        "trajectory",
        "--pred",
        a.to_str().unwrap(),
        "--ref",
        b.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    for needle in [
        "D_DTW",
        "0.0100000",
        "TCP-PI pred",
        "TCP-PI ref",
        "TCP-VI pred",
        "TCP-VI ref",
        "sqrt(DTW/m)",
        "first difference",
        "second-order differences",
    ] {
        assert!(text.contains(needle), "`{needle}` missing from:\n{text}");
    }
}

#[test]
fn trajectory_help_states_the_definitions() {
    let out = grasp(&["eval", "trajectory", "--help"]);
    assert!(out.status.success());
    let text = stdout(&out);
    for needle in [
        "sqrt(DTW/m)",
        "(w_t‖Δp‖ + w_r·θ)²",
        "SO(3) geodesic",
        "resampled to the shorter's length",
        "lerp",
        "slerp",
        "mean absolute first difference",
        "Valle et al. 2025",
        "averaged over x, y and z",
        "\"based on second-order differences\"",
        "TCP-VI in the original code",
        "both are reported",
    ] {
        assert!(
            text.contains(needle),
            "`{needle}` missing from --help:\n{text}"
        );
    }
}

fn actions_mean(dir: &Path, pred: &Value, reference: &Value) -> Value {
    let p = write(dir, "pred.json", pred);
    let r = write(dir, "ref.json", reference);
    eval_json("actions", &p, &r, &[])
}

#[test]
fn action_similarity_of_known_directions() {
    let dir = temp_dir("actions");
    let v = actions_mean(
        &dir,
        &json!([[1, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 2]]),
        &json!([[0, 1, 0, 0, 0, 0], [0, 0, 0, 3, 0, 0]]),
    );
    assert_eq!(keys(&v), ["per_step", "similarity"]);
    assert_close(f(&v, "similarity"), 0.5, 1e-15, "orthogonal");
    assert_eq!(v["per_step"].as_array().unwrap().len(), 2);
    let v = actions_mean(
        &dir,
        &json!([[1, 2, 3, 0.1, 0.2, 0.3]]),
        &json!([[-1, -2, -3, -0.1, -0.2, -0.3]]),
    );
    assert_close(f(&v, "similarity"), 0.0, 1e-15, "opposite");
    let v = actions_mean(
        &dir,
        &json!([[0, 0, 0, 0, 0, 0]]),
        &json!([[0, 0, 0, 0, 0, 0]]),
    );
    assert_eq!(f(&v, "similarity"), 1.0, "both zero");
}

#[test]
fn action_json_keys_are_similarity_then_per_step() {
    let dir = temp_dir("action-keys");
    let p = write(&dir, "p.json", &json!([[1, 0, 0, 0, 0, 0]]));
    let out = grasp(&[
        "eval",
        "actions",
        "--pred",
        p.to_str().unwrap(),
        "--ref",
        p.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        stdout(&out).trim(),
        r#"{"similarity":1.0,"per_step":[1.0]}"#
    );
}

#[test]
fn seven_d_actions_are_accepted_and_the_gripper_ignored() {
    let dir = temp_dir("seven");
    let v = actions_mean(
        &dir,
        &json!([[1, 0, 0, 0, 0, 0, 1], [0, 1, 0, 0, 0, 0, 0]]),
        &json!([[1, 0, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0, 1]]),
    );
    assert_eq!(f(&v, "similarity"), 1.0, "{v}");
    // The human form lists the mean and every step.
    let p = write(&dir, "p.json", &json!([[1, 0, 0, 0, 0, 0, 1]]));
    let r = write(&dir, "r.json", &json!([[0, 1, 0, 0, 0, 0]]));
    let out = grasp(&[
        "eval",
        "actions",
        "--pred",
        p.to_str().unwrap(),
        "--ref",
        r.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.contains("similarity 0.500000"), "{text}");
    assert!(text.contains("     0  0.500000"), "{text}");
}

fn reference() -> Option<Value> {
    match std::fs::read_to_string(REFERENCE) {
        Ok(text) => Some(serde_json::from_str(&text).unwrap()),
        Err(_) => {
            println!("skipped: ../shared is absent");
            None
        }
    }
}

fn fixture_trajectory(side: &Value) -> Value {
    let pos: Vec<[f64; 3]> = serde_json::from_value(side["pos"].clone()).unwrap();
    let quat: Vec<[f64; 4]> = serde_json::from_value(side["quat_xyzw"].clone()).unwrap();
    assert_eq!(pos.len() as u64, side["n"].as_u64().unwrap());
    trajectory(&pos, &quat)
}

#[test]
fn d_dtw_matches_the_reference_fixtures() {
    let Some(fixtures) = reference() else { return };
    let dir = temp_dir("fixtures-dtw");
    let cases = fixtures["cases"].as_array().unwrap();
    assert!(!cases.is_empty());
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let a = write(&dir, "a.json", &fixture_trajectory(&case["a"]));
        let b = write(&dir, "b.json", &fixture_trajectory(&case["b"]));
        let v = eval_json("trajectory", &a, &b, &[]);
        let expected = case["expected"]["D"].as_f64().unwrap();
        assert_close(f(&v, "d_dtw"), expected, 1e-9, name);
        assert_eq!(v["m"], case["m"], "{name}: m");
        // Either order gives the same figure.
        let w = eval_json("trajectory", &b, &a, &[]);
        assert_close(f(&w, "d_dtw"), expected, 1e-9, name);
    }
}

#[test]
fn action_similarity_matches_the_reference_fixtures() {
    let Some(fixtures) = reference() else { return };
    let dir = temp_dir("fixtures-actions");
    let cases = fixtures["action_similarity"]["cases"].as_array().unwrap();
    assert!(!cases.is_empty());
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let v = actions_mean(&dir, &case["pred"], &case["true"]);
        assert_close(
            f(&v, "similarity"),
            case["expected"]["mean"].as_f64().unwrap(),
            1e-9,
            name,
        );
        let steps = v["per_step"].as_array().unwrap();
        let expected = case["expected"]["s"].as_array().unwrap();
        assert_eq!(steps.len(), expected.len(), "{name}");
        for (s, e) in steps.iter().zip(expected) {
            assert_close(s.as_f64().unwrap(), e.as_f64().unwrap(), 1e-9, name);
        }
    }
}

#[test]
fn smoothness_matches_the_reference_fixtures() {
    let Some(fixtures) = reference() else { return };
    let dir = temp_dir("fixtures-tcp");
    let cases = fixtures["tcp_pi"]["cases"].as_array().unwrap();
    assert!(!cases.is_empty());
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let pos: Vec<[f64; 3]> = serde_json::from_value(case["positions"].clone()).unwrap();
        let quat = vec![[0.0, 0.0, 0.0, 1.0]; pos.len()];
        let a = write(&dir, "a.json", &trajectory(&pos, &quat));
        let v = eval_json("trajectory", &a, &a, &[]);
        let expected = &case["expected"];
        assert_close(
            f(&v, "tcp_pi_pred"),
            expected["TCP_PI"].as_f64().unwrap(),
            1e-9,
            name,
        );
        match expected["TCP_VI"].as_f64() {
            Some(vi) => assert_close(f(&v, "tcp_vi_pred"), vi, 1e-9, name),
            None => assert!(v["tcp_vi_pred"].is_null(), "{name}: {v}"),
        }
    }
}

/// Runs a failing `eval` and returns its stderr, checking the exit code and that it did
/// not panic.
fn eval_fails(kind: &str, pred: &Path, reference: &Path, code: i32) -> String {
    let out = grasp(&[
        "eval",
        kind,
        "--pred",
        pred.to_str().unwrap(),
        "--ref",
        reference.to_str().unwrap(),
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(code), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(stdout(&out).is_empty(), "{}", stdout(&out));
    err
}

#[test]
fn missing_file_exits_2() {
    let dir = temp_dir("missing");
    let a = write(
        &dir,
        "a.json",
        &trajectory(&path_xz(3), &[[0.0, 0.0, 0.0, 1.0]; 3]),
    );
    let missing = dir.join("missing.json");
    let err = eval_fails("trajectory", &a, &missing, 2);
    assert!(
        err.contains("cannot read") && err.contains("missing.json"),
        "{err}"
    );
    let err = eval_fails("actions", &missing, &a, 2);
    assert!(err.contains("missing.json"), "{err}");
    // A directory is not readable as a file either.
    eval_fails("trajectory", &dir, &a, 2);
}

#[test]
fn bad_json_exits_1_naming_the_file() {
    let dir = temp_dir("bad-json");
    let good = write(
        &dir,
        "good.json",
        &trajectory(&path_xz(3), &[[0.0, 0.0, 0.0, 1.0]; 3]),
    );
    let bad = write_text(&dir, "broken.json", "{\"poses\": [");
    let err = eval_fails("trajectory", &good, &bad, 1);
    assert!(err.contains("broken.json"), "{err}");
    let err = eval_fails("actions", &bad, &good, 1);
    assert!(err.contains("broken.json"), "{err}");
    // NaN is not JSON.
    let nan = write_text(
        &dir,
        "nan.json",
        r#"{"poses": [{"t": 0, "position": [NaN, 0, 0], "quaternion": [0, 0, 0, 1]}]}"#,
    );
    let err = eval_fails("trajectory", &nan, &good, 1);
    assert!(err.contains("nan.json"), "{err}");
    // Not UTF-8.
    let binary = dir.join("binary.json");
    std::fs::write(&binary, [0xff, 0xfe, 0x00]).unwrap();
    let err = eval_fails("trajectory", &binary, &good, 1);
    assert!(err.contains("binary.json"), "{err}");
}

#[test]
fn malformed_poses_exit_1_naming_the_file_and_the_pose() {
    let dir = temp_dir("bad-poses");
    let good = write(
        &dir,
        "good.json",
        &trajectory(&path_xz(3), &[[0.0, 0.0, 0.0, 1.0]; 3]),
    );
    let zero = write(
        &dir,
        "zero.json",
        &trajectory(
            &path_xz(3),
            &[[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0], [0.0; 4]],
        ),
    );
    let err = eval_fails("trajectory", &good, &zero, 1);
    assert!(
        err.contains("zero.json") && err.contains("pose 2") && err.contains("zero quaternion"),
        "{err}"
    );
    let short = write(
        &dir,
        "short.json",
        &json!({"poses": [
            {"t": 0, "position": [0, 0, 0], "quaternion": [0, 0, 0, 1]},
            {"t": 1, "position": [0, 0], "quaternion": [0, 0, 0, 1]}
        ]}),
    );
    let err = eval_fails("trajectory", &short, &good, 1);
    assert!(
        err.contains("short.json") && err.contains("element 1"),
        "{err}"
    );
    let shape = write(&dir, "shape.json", &json!([1, 2, 3]));
    let err = eval_fails("trajectory", &shape, &good, 1);
    assert!(err.contains("shape.json"), "{err}");
    let empty = write(&dir, "empty.json", &json!({"poses": []}));
    let err = eval_fails("trajectory", &empty, &good, 1);
    assert!(err.contains("empty.json") && err.contains("empty"), "{err}");
    // Both files' problems are reported.
    let err = eval_fails("trajectory", &zero, &short, 1);
    assert!(
        err.contains("zero.json") && err.contains("short.json"),
        "{err}"
    );
}

#[test]
fn malformed_actions_exit_1_naming_the_file_and_the_step() {
    let dir = temp_dir("bad-actions");
    let two = write(
        &dir,
        "two.json",
        &json!([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0]]),
    );
    let three = write(
        &dir,
        "three.json",
        &json!([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0]]),
    );
    let err = eval_fails("actions", &two, &three, 1);
    assert!(
        err.contains("two.json") && err.contains("three.json") && err.contains("same length"),
        "{err}"
    );
    let five = write(
        &dir,
        "five.json",
        &json!([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0]]),
    );
    let err = eval_fails("actions", &two, &five, 1);
    assert!(
        err.contains("five.json") && err.contains("element 1") && err.contains("5 components"),
        "{err}"
    );
    let text = write(&dir, "text.json", &json!([[1, 0, 0, 0, 0, 0], "up"]));
    let err = eval_fails("actions", &text, &two, 1);
    assert!(
        err.contains("text.json") && err.contains("element 1"),
        "{err}"
    );
    let empty = write(&dir, "empty.json", &json!([]));
    let err = eval_fails("actions", &empty, &empty, 1);
    assert!(err.contains("empty.json"), "{err}");
}

#[test]
fn invalid_weights_are_usage_errors() {
    let dir = temp_dir("weights");
    let a = write(
        &dir,
        "a.json",
        &trajectory(&path_xz(3), &[[0.0, 0.0, 0.0, 1.0]; 3]),
    );
    let a = a.to_str().unwrap();
    for w in ["-1", "NaN", "inf", "x"] {
        let out = grasp(&["eval", "trajectory", "--pred", a, "--ref", a, "--w-t", w]);
        assert_eq!(out.status.code(), Some(2), "--w-t {w}: {}", stderr(&out));
        let out = grasp(&["eval", "actions", "--pred", a, "--ref", a, "--w-r", w]);
        assert_eq!(out.status.code(), Some(2), "--w-r {w}: {}", stderr(&out));
    }
}

const LONGVIL_TASK: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../shared/corpus/longvil/data/example/example/example.json"
);

#[test]
fn programs_json_names_the_plan_step_score_sms_steps() {
    let task = Path::new(LONGVIL_TASK);
    if !task.exists() {
        println!("skipped: ../shared/corpus is absent");
        return;
    }
    let v = eval_json("programs", task, task, &[]);
    assert_eq!(
        keys(&v),
        ["ema", "ema_ir", "fsa", "levels", "n", "sms_steps"]
    );
    assert_eq!(f(&v, "sms_steps"), 1.0);
    let v = eval_json("programs", task, task, &["--compat", "longvil"]);
    assert_eq!(
        v["longvil"],
        json!({"n": 1, "ema": 1.0, "sms": 1.0, "fsa": 1.0, "dropped": 0, "unreproduced": 0})
    );
}

#[test]
fn programs_an_unresolved_prediction_has_fsa_zero_with_the_error_as_reason() {
    let task = Path::new(LONGVIL_TASK);
    let Ok(text) = std::fs::read_to_string(task) else {
        println!("skipped: ../shared/corpus is absent");
        return;
    };
    let dir = temp_dir("programs-unresolved");
    let mut pred: Value = serde_json::from_str(&text).unwrap();
    pred["code"][0] = json!("green_cuboid_pos=getpos('purple cube')");
    let pred = write(&dir, "pred.json", &pred);
    let v = eval_json("programs", &pred, task, &[]);
    assert_eq!(f(&v, "fsa"), 0.0, "{v}");
    let out = grasp(&[
        "eval",
        "programs",
        "--pred",
        pred.to_str().unwrap(),
        "--ref",
        LONGVIL_TASK,
        "--explain",
    ]);
    let err = stderr(&out);
    assert!(
        err.contains("final states: the prediction does not import or resolve (E0201): unknown object `purple cube`"),
        "{err}"
    );
}

/// Issue 12: the full DTW grid is m²; beyond 10 000 samples `eval
/// trajectory` without `--window` answers at once with exit 1 and a message
/// asking for `--window`; with a band it scores.
#[test]
fn a_long_trajectory_without_a_window_asks_for_one() {
    let dir = temp_dir("dtw-limit");
    let n = 10_001;
    let positions: Vec<[f64; 3]> = (0..n).map(|i| [0.3 + 1e-5 * i as f64, 0.1, 0.2]).collect();
    let quats = vec![about_z(0.0); n];
    let a = write(&dir.0, "a.json", &trajectory(&positions, &quats));
    let b = write(&dir.0, "b.json", &trajectory(&positions, &quats));
    let out = grasp(&[
        "eval",
        "trajectory",
        "--pred",
        a.to_str().unwrap(),
        "--ref",
        b.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("--window"), "{err}");
    assert!(err.contains("10000"), "{err}");
    let v = eval_json("trajectory", &a, &b, &["--window", "5"]);
    assert_eq!(f(&v, "d_dtw"), 0.0);
}
