//! LongVIL's real GPT-4o prediction, checked in its task's scene: its plan
//! and code agree (its wrong reference object is a deviation from the
//! reference plan, which `grasp eval programs` measures), the names it
//! spelled differently are resolved with warnings, and its last placement
//! lands on top of `blue hexagonalprism` in every configuration — a warning,
//! since auto-stacking is `place()`'s defined behaviour.
#![cfg(test)]

use grasp_compiler::diagnostic::{render_human, to_json};
use grasp_compiler::import::prediction::import_prediction_with_task;
use grasp_compiler::Session;
use grasp_verify::Compile;
use std::path::Path;

const RESULT: &str =
    "../shared/corpus/longvil/output/data/example/example/example_clean/gpt-4o-gpt-4o/Result.json";
const TASK: &str = "../shared/corpus/longvil/data/example/example/example.json";

#[test]
fn the_gpt4o_prediction_checks_with_warnings_only() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (Ok(result), Ok(task)) = (
        std::fs::read_to_string(root.join(RESULT)),
        std::fs::read_to_string(root.join(TASK)),
    ) else {
        println!("skipped: ../shared is absent");
        return;
    };
    let mut s = Session::new();
    let t = s.add_file("example.json", task.clone());
    let r = s.add_file("Result.json", result.clone());
    let parsed = import_prediction_with_task(r, &result, t, &task);
    let out = s.compile_parsed(parsed, Default::default());
    let codes: Vec<&str> = out.diagnostics.iter().map(|d| d.code.as_str()).collect();
    assert!(
        !out.has_errors(),
        "{}",
        render_human(&s.sources, &out.diagnostics, false, 100)
    );
    let stacked = out
        .diagnostics
        .iter()
        .find(|d| d.code.as_str() == "W0401")
        .unwrap_or_else(|| panic!("no W0401 in {codes:?}"));
    assert!(
        stacked.message.contains("`blue hexagonalprism`"),
        "{}",
        stacked.message
    );
    assert!(stacked.message.contains("step 6"), "{}", stacked.message);
    let names: Vec<&str> = out
        .diagnostics
        .iter()
        .filter(|d| d.message.contains("taken as"))
        .map(|d| d.message.as_str())
        .collect();
    assert!(
        names
            .iter()
            .any(|m| m.contains("`blue hexagonal prism` taken as `blue hexagonalprism`")),
        "{names:?}"
    );
    assert_eq!(out.program.plan.len(), 6);
    let json: Vec<String> = out
        .diagnostics
        .iter()
        .map(|d| to_json(&s.sources, d).to_string())
        .collect();
    insta::assert_snapshot!(format!(
        "{}\n──── json ────\n{}\n",
        render_human(&s.sources, &out.diagnostics, false, 100).trim_end(),
        json.join("\n")
    ));
}
