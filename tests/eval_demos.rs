//! `grasp eval demos`: hand-computed action accuracy and state recall,
//! including converse relations matched through the vocabulary's axioms.
#![cfg(test)]

use std::process::Command;

fn write(dir: &std::path::Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

fn eval(pred: &str, reference: &str) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_grasp"))
        .args([
            "eval", "demos", "--pred", pred, "--ref", reference, "--format", "json",
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

const REFERENCE: &str = r#"use std::video2demo

demo {
  t 1 {
    start: hand_is_empty(), is_closed(drawer)
    action: open(drawer)
    end: is_open(drawer), is_left_of(cup, plate)
  }
  t 2 {
    start: is_open(drawer)
    action: pick_up(cup)
    end: human_is_holding(cup)
  }
}
"#;

#[test]
fn scores_by_hand() {
    let dir = std::env::temp_dir().join(format!("grasp-eval-demos-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let r = write(&dir, "ref.grasp", REFERENCE);
    // Identical: everything matches.
    let v = eval(&r, &r);
    assert_eq!(v["action_accuracy"], 1.0);
    assert_eq!(v["state_recall"], 1.0);
    assert_eq!(v["timesteps"], 2);
    // A prediction that writes the converse relation, misses one fact and
    // gets the second action wrong: actions 1/2, facts 5/6.
    let pred = REFERENCE
        .replace("is_left_of(cup, plate)", "is_right_of(plate, cup)")
        .replace(
            "start: hand_is_empty(), is_closed(drawer)",
            "start: is_closed(drawer)",
        )
        .replace("action: pick_up(cup)", "action: pick_up(plate)");
    let p = write(&dir, "pred.grasp", &pred);
    let v = eval(&p, &r);
    assert_eq!(v["action_accuracy"], 0.5);
    assert_eq!(v["state_recall"], 0.833);
    assert_eq!(v["per_step"][0]["recalled"], 3);
    assert_eq!(v["per_step"][0]["facts"], 4);
    // Names are compared as grasp compares them: spaces and case do not count.
    let spaced = REFERENCE
        .replace("cup", "\"Cup\"")
        .replace("plate", "\"the_plate\"");
    let s = write(&dir, "spaced.grasp", &spaced);
    let v = eval(
        &s,
        &write(&dir, "ref2.grasp", &REFERENCE.replace("plate", "the_plate")),
    );
    assert_eq!(v["state_recall"], 1.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_file_without_a_demo_is_an_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_grasp"))
        .args([
            "eval",
            "demos",
            "--pred",
            "examples/blocks.grasp",
            "--ref",
            "examples/kitchen_demo.grasp",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no demonstration"));
}

/// `eval demos` and `check --demo` count the same facts as the same: the
/// bundled demonstration rewritten with converses and synonyms recalls
/// every fact of the original, and as a specification it gives the same
/// verdicts, word for word.
#[test]
fn eval_demos_and_check_demo_agree_on_the_same_fact() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let original = std::fs::read_to_string(root.join("examples/demo/demo.json")).unwrap();
    let rewritten = original
        .replace(
            "is_left_of('yellow banana', 'green tomato')",
            "is_right_of('green tomato', 'yellow banana')",
        )
        .replace(
            "is_right_of('green tomato', 'brown box')",
            "is_left_of('brown box', 'green tomato')",
        )
        .replace("\"inside(", "\"is_inside(")
        .replace("\"holding(", "\"human_is_holding(");
    assert_ne!(rewritten, original);
    let dir = std::env::temp_dir().join(format!("grasp-eval-demos-same-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let reference = root.join("examples/demo/demo.json").display().to_string();
    let pred = write(&dir, "rewritten.json", &rewritten);
    let v = eval(&pred, &reference);
    assert_eq!(v["state_recall"], 1.0, "{v}");
    assert_eq!(v["action_accuracy"], 1.0, "{v}");

    let check = |task: &str, demo: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_grasp"))
            .current_dir(root)
            .args(["check", "--format", "json", task, "--demo", demo])
            .output()
            .unwrap();
        let messages: Vec<String> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(|l| {
                let d: serde_json::Value = serde_json::from_str(l).unwrap();
                format!("{} {}", d["code"], d["message"])
            })
            .collect();
        (out.status.code(), messages)
    };
    for task in [
        "examples/demo/task.json",
        "examples/demo/wrong_relation.json",
    ] {
        let want = check(task, "examples/demo/demo.json");
        let got = check(task, &pred);
        assert_eq!(got, want, "{task}");
    }
    let (code, messages) = check("examples/demo/wrong_relation.json", &pred);
    assert_eq!(code, Some(1));
    assert_eq!(messages.len(), 1, "{messages:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
