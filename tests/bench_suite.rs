//! `grasp bench-suite`, run as the binary: the generator is deterministic per
//! seed, writes the real LongVIL task schema, every correct task of the
//! 150-task suite verifies with no diagnostic, every mutant carries its
//! label, and the detection table of a small suite is the signed snapshot.

#![cfg(test)]

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

mod common;
use common::{generate_suite, grasp, TempDir};

fn temp_dir(test: &str) -> TempDir {
    TempDir::new("suite", test)
}

/// Every file under `dir`, by relative path, with its contents.
fn tree(dir: &Path) -> BTreeMap<String, String> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().display().to_string();
                out.insert(rel, std::fs::read_to_string(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn manifest(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("suite.json")).unwrap()).unwrap()
}

#[test]
fn the_same_seed_writes_the_same_suite() {
    let (a, b, c) = (temp_dir("det-a"), temp_dir("det-b"), temp_dir("det-c"));
    generate_suite(7, 3, &a);
    generate_suite(7, 3, &b);
    generate_suite(8, 3, &c);
    let (ta, tb) = (tree(&a), tree(&b));
    assert!(ta.len() > 9, "{} files", ta.len());
    assert_eq!(ta, tb);
    assert_ne!(ta.get("suite.json"), tree(&c).get("suite.json"));
}

#[test]
fn the_full_suite_has_the_shape_of_longvilbench_and_every_task_verifies() {
    let dir = temp_dir("full");
    generate_suite(1, 50, &dir);
    let m = manifest(&dir);
    let tasks = m["tasks"].as_array().unwrap();
    assert_eq!(tasks.len(), 150);
    let mut per_level = BTreeMap::new();
    let mut classes = BTreeMap::new();
    let mut kinds = std::collections::BTreeSet::new();
    let mut relations = std::collections::BTreeSet::new();
    let mut files = Vec::new();
    for t in tasks {
        let level = t["level"].as_u64().unwrap();
        *per_level.entry(level).or_insert(0) += 1;
        *classes
            .entry(t["class"].as_str().unwrap().to_string())
            .or_insert(0) += 1;
        let actions = t["actions"].as_u64().unwrap();
        let (lo, hi) = match level {
            1 => (1, 4),
            2 => (5, 8),
            _ => (9, 18),
        };
        assert!((lo..=hi).contains(&actions), "{t}");
        let path = dir.join(t["task"]["file"].as_str().unwrap());
        let task: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        // The real task-JSON schema, field for field.
        for key in [
            "id",
            "object_list",
            "level",
            "action_sequences",
            "class",
            "positions",
            "pre_action_sequences",
            "code",
            "task_horizon",
        ] {
            assert!(task.get(key).is_some(), "{} has no `{key}`", path.display());
        }
        assert!(task.get("mutation").is_none());
        assert_eq!(task["task_horizon"].as_u64(), Some(actions));
        for o in task["object_list"].as_array().unwrap() {
            let name = o.as_str().unwrap();
            kinds.insert(name.rsplit(' ').next().unwrap().to_string());
            assert!(task["positions"].get(name).is_some());
        }
        for a in task["action_sequences"].as_array().unwrap() {
            let a = a.as_str().unwrap();
            if let Some(rel) = a.strip_suffix("')").and_then(|s| s.rsplit('\'').next()) {
                if a.starts_with("place(") {
                    relations.insert(rel.to_string());
                }
            }
        }
        files.push(path.display().to_string());
    }
    assert_eq!(
        per_level.values().copied().collect::<Vec<_>>(),
        vec![50, 50, 50]
    );
    assert_eq!(classes.len(), 3);
    assert!(classes.values().all(|&n| n == 50), "{classes:?}");
    assert_eq!(kinds.len(), 14, "{kinds:?}");
    assert_eq!(
        relations.into_iter().collect::<Vec<_>>(),
        ["behind", "front", "into", "left", "right", "top"]
    );
    // Every correct task checks and verifies with no diagnostic at all.
    let mut args = vec!["check", "--format", "json"];
    args.extend(files.iter().map(String::as_str));
    let o = grasp(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    assert_eq!(String::from_utf8_lossy(&o.stdout), "");
}

#[test]
fn every_mutant_is_labelled_and_differs_from_its_task() {
    let dir = temp_dir("labels");
    generate_suite(3, 3, &dir);
    let m = manifest(&dir);
    let mut types = std::collections::BTreeSet::new();
    for t in m["tasks"].as_array().unwrap() {
        let task = std::fs::read_to_string(dir.join(t["task"]["file"].as_str().unwrap())).unwrap();
        let task: Value = serde_json::from_str(&task).unwrap();
        for mu in t["mutants"].as_array().unwrap() {
            let file = mu["file"].as_str().unwrap();
            let kind = mu["type"].as_str().unwrap();
            types.insert(kind.to_string());
            assert!(file.ends_with(&format!("mutants/{kind}.json")), "{file}");
            let text = std::fs::read_to_string(dir.join(file)).unwrap();
            let v: Value = serde_json::from_str(&text).unwrap();
            assert_eq!(v["mutation"]["type"], kind);
            assert_eq!(v["mutation"]["step"], mu["step"]);
            assert!(!v["mutation"]["description"].as_str().unwrap().is_empty());
            assert_eq!(v["id"], task["id"]);
            assert_eq!(v["positions"], task["positions"]);
            assert!(
                v["action_sequences"] != task["action_sequences"] || v["code"] != task["code"],
                "{file} is its task"
            );
        }
    }
    assert_eq!(
        types.into_iter().collect::<Vec<_>>(),
        [
            "plan_code.direction",
            "plan_code.missing_primitive",
            "plan_code.object",
            "precondition",
            "spatial.reference",
            "spatial.relation",
            "temporal.drop",
            "temporal.duplicate",
            "temporal.swap"
        ]
    );
}

#[test]
fn the_detection_table_of_a_small_suite() {
    let dir = temp_dir("table");
    generate_suite(1, 4, &dir);
    let o = grasp(&[
        "bench-suite",
        "run",
        dir.to_str().unwrap(),
        "--no-progress",
        "-j",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    // The last line has wall times; the table above it is deterministic.
    let table: Vec<&str> = stdout.lines().filter(|l| !l.contains(" files/s")).collect();
    assert!(stdout.contains("12 tasks"), "{stdout}");
    insta::assert_snapshot!(table.join("\n"));

    let o = grasp(&[
        "bench-suite",
        "run",
        dir.to_str().unwrap(),
        "--format",
        "json",
        "-j",
        "2",
    ]);
    assert!(o.status.success());
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["correct"]["n"], 12);
    assert_eq!(v["correct"]["flagged"], 0);
    assert_eq!(v["correct"]["warned"], 0);
    // Two threads tabulate exactly what one does.
    let precondition = &v["mutants"]["precondition"];
    assert_eq!(precondition["n"], 12);
    assert_eq!(precondition["caught"], 12);
    assert!(v["files_per_second"].as_f64().unwrap() > 0.0);
}

#[test]
fn bad_directories_are_usage_errors() {
    let dir = temp_dir("bad");
    std::fs::create_dir_all(&*dir).unwrap();
    std::fs::write(dir.join("keep.txt"), "x").unwrap();
    let o = grasp(&["bench-suite", "generate", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is not empty"));
    let o = grasp(&["bench-suite", "run", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("bench-suite generate"));
    std::fs::write(dir.join("suite.json"), "{\"format\": \"other\"}").unwrap();
    let o = grasp(&["bench-suite", "run", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let o = grasp(&[
        "bench-suite",
        "generate",
        "--per-level",
        "0",
        "/nonexistent-dir-x/y",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = grasp(&[
        "bench-suite",
        "generate",
        "--per-level",
        "1000000",
        "/nonexistent-dir-x/y",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("between 1 and 1000"));
}

/// The generated suite is in LongVIL's world, and its correct tasks are
/// physically right: each runs on the simulated arm (which reads the
/// world's robot: at the origin, reaching toward −y) and ends where the
/// symbolic executor ends. The physics is an oracle the generator does not
/// consult. (On the full 150 tasks of seed 7, 3 do not agree — two stacked
/// prisms tip over, one arm link touches a box wall; the note gives them.)
#[test]
fn correct_tasks_of_a_small_suite_agree_in_sim() {
    let dir = temp_dir("sim");
    generate_suite(7, 3, &dir);
    let m = manifest(&dir);
    let tasks = m["tasks"].as_array().unwrap();
    assert_eq!(tasks.len(), 9);
    for t in tasks {
        let path = dir.join(t["task"]["file"].as_str().unwrap());
        let o = grasp(&["run", path.to_str().unwrap(), "--backend", "sim"]);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success() && out.contains("agrees with the symbolic executor"),
            "{}: {out}{}",
            path.display(),
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

fn generate_with(seed: u64, per_level: usize, out: &Path, extra: &[&str]) {
    let seed = seed.to_string();
    let per_level = per_level.to_string();
    let mut args = vec![
        "bench-suite",
        "generate",
        "--seed",
        &seed,
        "--per-level",
        &per_level,
    ];
    args.extend_from_slice(extra);
    args.push(out.to_str().unwrap());
    let o = grasp(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn run_with_demo(dir: &Path) -> (Option<i32>, Value) {
    let o = grasp(&[
        "bench-suite",
        "run",
        dir.to_str().unwrap(),
        "--demo",
        "--format",
        "json",
        "-j",
        "2",
    ]);
    (o.status.code(), serde_json::from_slice(&o.stdout).unwrap())
}

/// The demonstrations are written from the symbolic executor's run of each
/// correct task; `check --demo` reads them back in the verifier's ideal
/// states. So the executor is the oracle: no correct task is flagged by its
/// own demonstration (with the default noise: 10 % dropped, converses and
/// synonyms), every mutant whose run the executor shows in another state
/// after some step is caught when nothing is dropped, and a wrong fact in a
/// demonstration is always noticed — as a demonstration that contradicts
/// itself (E06, not used) or as the plan disagreeing with it (E07).
#[test]
fn demonstrations_specify_the_plans_of_a_suite() {
    let noisy = temp_dir("demo-noisy");
    generate_with(3, 4, &noisy, &[]);
    let m = manifest(&noisy);
    for t in m["tasks"].as_array().unwrap() {
        let demo = t["demo"].as_str().unwrap();
        let text = std::fs::read_to_string(noisy.join(demo)).unwrap();
        assert!(text.contains("\"timesteps\""), "{demo}");
    }
    let (code, v) = run_with_demo(&noisy);
    assert_eq!(code, Some(0), "{v}");
    assert_eq!(v["correct"]["flagged_with_demo"], 0, "{v}");
    assert_eq!(v["correct"]["demonstrations_not_used"], 0, "{v}");

    let exact = temp_dir("demo-exact");
    generate_with(3, 4, &exact, &["--demo-drop", "0"]);
    let (code, v) = run_with_demo(&exact);
    assert_eq!(code, Some(0), "{v}");
    for kind in ["spatial.relation", "spatial.reference", "temporal.drop"] {
        let row = &v["mutants"][kind];
        let (n, caught, alike) = (
            row["n"].as_u64().unwrap(),
            row["caught_with_demo"].as_u64().unwrap(),
            row["alike"].as_u64().unwrap(),
        );
        assert!(n > 0, "{kind}: {v}");
        assert!(caught + alike >= n, "{kind}: {row}");
        // Without the demonstration the spatial mutants mostly pass.
        assert!(row["caught"].as_u64().unwrap() <= caught, "{kind}: {row}");
    }

    let wrong = temp_dir("demo-wrong");
    generate_with(3, 4, &wrong, &["--demo-wrong", "100"]);
    let m = manifest(&wrong);
    let planted = m["tasks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t["demo_wrong"].is_string())
        .count();
    assert_eq!(planted, 12, "{m}");
    let (_, v) = run_with_demo(&wrong);
    let flagged = v["correct"]["flagged_with_demo"].as_u64().unwrap();
    let not_used = v["correct"]["demonstrations_not_used"].as_u64().unwrap();
    assert_eq!(flagged + not_used, 12, "{v}");
    assert!(flagged > 0 && not_used > 0, "{v}");
}
