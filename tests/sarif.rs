//! `grasp check --format sarif`: one SARIF 2.1.0 log, valid under the
//! official schema (vendored in `tests/sarif/`, see its README for where it
//! comes from and its licence) checked with Python's `jsonschema`
//! (Draft 4, the schema's draft), and saying what `--format json` says:
//! the same findings, regions and related locations.
#![cfg(test)]

mod common;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::process::{Command, Stdio};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn grasp(args: &[&str]) -> (Option<i32>, String) {
    let out = common::grasp_command(args)
        .current_dir(repo())
        .output()
        .unwrap();
    (out.status.code(), String::from_utf8(out.stdout).unwrap())
}

/// Errors of the log under the official schema; `None` when Python's
/// `jsonschema` is not installed (said on stderr).
fn schema_errors(log: &str) -> Option<Vec<String>> {
    let script = r#"
import json, sys
try:
    import jsonschema
except ImportError:
    print("NO-JSONSCHEMA"); sys.exit(0)
schema = json.load(open(sys.argv[1]))
jsonschema.Draft4Validator.check_schema(schema)
v = jsonschema.Draft4Validator(schema, format_checker=jsonschema.Draft4Validator.FORMAT_CHECKER)
for e in v.iter_errors(json.load(sys.stdin)):
    print("/".join(map(str, e.absolute_path)) + ": " + e.message)
"#;
    let schema = repo().join("tests/sarif/sarif-schema-2.1.0.json");
    let mut child = match Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(&schema)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
    {
        Ok(c) => c,
        Err(_) => {
            eprintln!("SKIPPED schema validation: no python3");
            return None;
        }
    };
    use std::io::Write;
    child
        .stdin
        .take()
        .unwrap()
        .write_all(log.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "the validator failed");
    let text = String::from_utf8(out.stdout).unwrap();
    if text.trim() == "NO-JSONSCHEMA" {
        eprintln!(
            "SKIPPED schema validation: python3 has no `jsonschema` (pip install jsonschema)"
        );
        return None;
    }
    Some(text.lines().map(str::to_string).collect())
}

fn json_lines(args: &[&str]) -> Vec<Value> {
    let mut a = args.to_vec();
    a.extend(["--format", "json"]);
    grasp(&a)
        .1
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// SARIF says what `--format json` says.
fn assert_agrees(log: &Value, lines: &[Value]) {
    let results = log["runs"][0]["results"].as_array().unwrap();
    assert_eq!(results.len(), lines.len());
    let rules = log["runs"][0]["tool"]["driver"]["rules"]
        .as_array()
        .unwrap();
    for (r, j) in results.iter().zip(lines) {
        assert_eq!(r["ruleId"], j["code"]);
        let idx = r["ruleIndex"].as_u64().unwrap() as usize;
        assert_eq!(rules[idx]["id"], j["code"]);
        assert!(r["message"]["text"]
            .as_str()
            .unwrap()
            .starts_with(j["message"].as_str().unwrap()));
        let loc = &r["locations"][0]["physicalLocation"];
        let file = j["file"].as_str().unwrap();
        let expected = if file.starts_with('/') {
            format!("file://{file}")
        } else {
            file.to_string()
        };
        assert_eq!(loc["artifactLocation"]["uri"], json!(expected));
        assert_eq!(loc["region"]["startLine"], j["line"]);
        assert_eq!(loc["region"]["startColumn"], j["column"]);
        let labels = j["labels"].as_array().unwrap();
        let related = r["relatedLocations"].as_array().map_or(0, Vec::len);
        let primary = usize::from(r["locations"][0].get("message").is_some());
        assert_eq!(related + primary, labels.len());
        if j.get("counterexample").is_some() {
            assert_eq!(r["properties"]["counterexample"], j["counterexample"]);
        }
    }
}

#[test]
fn a_log_of_several_files_is_valid_sarif() {
    let files = [
        "examples/errors/wrong_placement.grasp",
        "examples/errors/unknown_kind.grasp",
        "examples/errors/gpt4v_lenient.json",
        "examples/blocks.grasp",
    ];
    let mut args = vec!["check", "--format", "sarif"];
    args.extend(files);
    let (code, out) = grasp(&args);
    assert_eq!(code, Some(1));
    let log: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(log["version"], "2.1.0");
    assert_eq!(log["runs"].as_array().unwrap().len(), 1);
    let rules = log["runs"][0]["tool"]["driver"]["rules"]
        .as_array()
        .unwrap();
    // Every code is a rule, with its explanation.
    let explain = common::grasp(&["explain", "E0502"]);
    let explain = String::from_utf8(explain.stdout).unwrap();
    let e0502 = rules.iter().find(|r| r["id"] == "E0502").unwrap();
    assert!(explain.contains(e0502["fullDescription"]["text"].as_str().unwrap()));
    assert_eq!(e0502["defaultConfiguration"]["level"], "error");
    let mut json_args = vec!["check"];
    json_args.extend(files);
    assert_agrees(&log, &json_lines(&json_args));
    if let Some(errors) = schema_errors(&out) {
        assert!(errors.is_empty(), "{errors:#?}");
    }
    // Without its rule index, which moves when a code is added.
    let mut wp = log["runs"][0]["results"][0].clone();
    wp.as_object_mut().unwrap().remove("ruleIndex");
    insta::assert_json_snapshot!("sarif_wrong_placement_result", wp);
}

#[test]
fn the_validator_rejects_what_is_not_sarif() {
    // The validation can fail: a log without the tool's name, and one with
    // a result without a message, are refused.
    let (_, out) = grasp(&[
        "check",
        "--format",
        "sarif",
        "examples/errors/wrong_placement.grasp",
    ]);
    let mut log: Value = serde_json::from_str(&out).unwrap();
    let Some(ok) = schema_errors(&out) else {
        return;
    };
    assert!(ok.is_empty(), "{ok:#?}");
    log["runs"][0]["tool"]["driver"]
        .as_object_mut()
        .unwrap()
        .remove("name");
    log["runs"][0]["results"][0]
        .as_object_mut()
        .unwrap()
        .remove("message");
    let errors = schema_errors(&log.to_string()).unwrap();
    assert!(
        errors
            .iter()
            .any(|e| e.contains("'name' is a required property")),
        "{errors:#?}"
    );
    assert!(
        errors
            .iter()
            .any(|e| e.contains("'message' is a required property")),
        "{errors:#?}"
    );
}

use common::WRONG_REFERENCE_TASK as TASK;

#[test]
fn a_prediction_points_into_its_task() {
    let dir = std::env::temp_dir().join(format!("grasp-sarif-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let pred = dir.join("pred.json");
    std::fs::write(
        &pred,
        r#"{"action_sequences": ["Pick up the green cuboid.", "Place the green cuboid in front of the blue hexagonalprism."],
 "code": ["p = getpos('green cuboid')\nmoveto(p)\npick()", "q = getpos('yellow triangularprism', 'front')\nmoveto(q)\nplace()"]}"#,
    )
    .unwrap();
    let task = dir.join("task.json");
    std::fs::write(&task, TASK).unwrap();
    let p = pred.to_str().unwrap();
    let t = task.to_str().unwrap();
    let (_, out) = grasp(&["check", p, "--task", t, "--format", "sarif"]);
    let log: Value = serde_json::from_str(&out).unwrap();
    assert_agrees(&log, &json_lines(&["check", p, "--task", t]));
    let uris: Vec<&Value> = log["runs"][0]["results"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r["relatedLocations"].as_array().into_iter().flatten())
        .map(|l| &l["physicalLocation"]["artifactLocation"]["uri"])
        .collect();
    assert!(uris.contains(&&json!(format!("file://{t}"))), "{uris:?}");
    if let Some(errors) = schema_errors(&out) {
        assert!(errors.is_empty(), "{errors:#?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_clean_file_is_an_empty_run_and_other_commands_refuse_sarif() {
    let (code, out) = grasp(&["check", "--format", "sarif", "examples/blocks.grasp"]);
    assert_eq!(code, Some(0));
    let log: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(log["runs"][0]["results"], json!([]));
    let (code, _) = grasp(&["run", "examples/blocks.grasp", "--format", "sarif"]);
    assert_eq!(code, Some(2));
}
