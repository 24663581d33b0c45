//! `grasp run --backend sim` and `grasp replay` end to end: the files they
//! write, the JSON they print, the exit codes.
#![cfg(test)]

mod common;
use serde_json::Value;
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("grasp-sim-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn grasp(args: &[&str]) -> (i32, String, String) {
    let out = common::grasp(args);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn example(name: &str) -> String {
    Path::new(ROOT)
        .join("examples")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn run_sim_writes_json_svg_and_trajectory() {
    let svg = tmp("tower.svg");
    let traj = tmp("tower.json");
    let file = example("tower.grasp");
    let (code, stdout, stderr) = grasp(&[
        "run",
        &file,
        "--backend",
        "sim",
        "--format",
        "json",
        "--svg",
        svg.to_str().unwrap(),
        "--trajectory",
        traj.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["agrees_with_symbolic"], Value::Bool(true));
    // The same facts as the symbolic backend.
    let (scode, sym, _) = grasp(&["run", &file, "--format", "json"]);
    assert_eq!(scode, 0);
    let s: Value = serde_json::from_str(&sym).unwrap();
    assert_eq!(v["facts"], s["facts"]);
    assert_eq!(v["holding"], s["holding"]);
    let picture = std::fs::read_to_string(&svg).unwrap();
    assert!(picture.starts_with("<svg") && picture.trim_end().ends_with("</svg>"));
    assert!(picture.contains("<polyline"));
    let t =
        grasp_runtime::metrics::Trajectory::from_json_str(&std::fs::read_to_string(&traj).unwrap())
            .unwrap();
    assert!(t.poses.len() > 10);
    // The trajectory file is what `grasp eval` reads.
    let (ecode, _, estderr) = grasp(&[
        "eval",
        "trajectory",
        "--pred",
        traj.to_str().unwrap(),
        "--ref",
        traj.to_str().unwrap(),
    ]);
    assert_eq!(ecode, 0, "{estderr}");
}

#[test]
fn sim_flags_need_the_sim_backend() {
    let file = example("tower.grasp");
    let (code, _, stderr) = grasp(&["run", &file, "--svg", "x.svg"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--backend sim"), "{stderr}");
}

#[test]
fn run_sim_human_and_bench() {
    let file = example("blocks.grasp");
    let (code, stdout, stderr) = grasp(&["run", &file, "--backend", "sim"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("agrees with the symbolic executor"),
        "{stdout}"
    );
    let (code, stdout, stderr) = grasp(&[
        "run",
        &file,
        "--backend",
        "sim",
        "--bench",
        "1",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert!(v["real_time_factor"].as_f64().unwrap() > 0.0);
    assert!(v["sim_steps"].as_u64().unwrap() > 0);
}

#[test]
fn run_sim_reports_an_unreachable_target() {
    let src = tmp("far.grasp");
    std::fs::write(
        &src,
        "use std::tabletop\nscene far {\n  frame robot\n  a: cube { at: (1.6, 0, 0.03) }\n}\ncode far {\n  step 1 {\n    moveto(getpos(a))\n    pick()\n  }\n}\n",
    )
    .unwrap();
    let (code, _, stderr) = grasp(&[
        "run",
        src.to_str().unwrap(),
        "--backend",
        "sim",
        "--unchecked",
    ]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("cannot reach"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn replay_writes_a_trajectory_and_scores_it() {
    let actions = tmp("square.csv");
    let mut csv = String::new();
    for (dx, dy) in [(0.01, 0.0), (0.0, 0.01), (-0.01, 0.0), (0.0, -0.01)] {
        for _ in 0..5 {
            csv.push_str(&format!("{dx},{dy},0,0,0,0,1\n"));
        }
    }
    std::fs::write(&actions, csv).unwrap();
    let traj = tmp("square-traj.json");
    let scene = example("tower.grasp");
    let (code, stdout, stderr) = grasp(&[
        "replay",
        actions.to_str().unwrap(),
        "--scene",
        &scene,
        "--trajectory",
        traj.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["actions"], 20);
    assert_eq!(v["poses"], 21);
    // Scored against itself: zero.
    let (code, stdout, stderr) = grasp(&[
        "replay",
        actions.to_str().unwrap(),
        "--scene",
        &scene,
        "--ref",
        traj.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert!(v["d_dtw"].as_f64().unwrap() < 1e-9, "{v}");
}

#[test]
fn replay_bad_rows_name_the_line() {
    let actions = tmp("bad.csv");
    std::fs::write(&actions, "0,0,0,0,0,0,1\n0,0,0,0,0,1\n").unwrap();
    let scene = example("tower.grasp");
    let (code, _, stderr) = grasp(&["replay", actions.to_str().unwrap(), "--scene", &scene]);
    assert_eq!(code, 1);
    assert!(stderr.contains("line 2"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn run_sim_reports_a_falling_tower() {
    let src = tmp("unstable.grasp");
    std::fs::write(
        &src,
        r#"use std::tabletop
relation offset_top(a, b) {
  target: (x(b), y(b) + 0.036, top(b))
  holds: abs(x(a) - x(b)) < (size_x(a) + size_x(b)) / 2 and abs(bottom(a) - top(b)) <= 0.01
}
scene unstable {
  frame robot
  base: cube { color: red, at: (0.5, 0, 0.03) }
  upper: cube { color: blue, at: (0.35, 0.2, 0.03) }
}
code unstable {
  step 1 {
    moveto(getpos(upper))
    pick()
  }
  step 2 {
    moveto(getpos(base, offset_top))
    place()
  }
}
"#,
    )
    .unwrap();
    let path = src.to_str().unwrap();
    let (code, stdout, stderr) = grasp(&[
        "run",
        path,
        "--backend",
        "sim",
        "--unchecked",
        "--format",
        "json",
    ]);
    assert_eq!(code, 1, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["agrees_with_symbolic"], Value::Bool(false));
    assert_eq!(v["findings"][0]["step"], 2);
    assert_eq!(v["findings"][0]["kind"], "diverged");
    let (code, stdout, stderr) = grasp(&["run", path, "--backend", "sim", "--unchecked"]);
    assert_eq!(code, 1);
    assert!(
        stdout.contains("diverges from the symbolic executor at step 2"),
        "{stdout}"
    );
    assert!(stderr.contains("E0504"), "{stderr}");
}

/// A scene the simulator cannot build is reported against the scene file,
/// not as "line 0" of the actions.
#[test]
fn replay_scene_errors_name_the_scene_not_a_line() {
    let scene = tmp("drawer_at_zero.grasp");
    std::fs::write(
        &scene,
        "use std::tabletop\nscene {\n  d: drawer { at: (0.5, 0.2, 0) }\n  a: cube { at: (0.4, -0.2, 0.03) }\n}\n",
    )
    .unwrap();
    let actions = tmp("still.csv");
    std::fs::write(&actions, "0,0,0,0,0,0,1\n").unwrap();
    let (code, _, stderr) = grasp(&[
        "replay",
        actions.to_str().unwrap(),
        "--scene",
        scene.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains(&format!("error: {}:", scene.display())),
        "{stderr}"
    );
    assert!(!stderr.contains("line 0"), "{stderr}");
}
