//! For every verifier code, a near miss: a program one change away from the
//! failing example in `examples/errors/` that must check with no diagnostic
//! at all (the verifier neither misses the error nor cries wolf).
#![cfg(test)]

use grasp_compiler::diagnostic::render_human;
use grasp_compiler::{InputFormat, Session};
use grasp_verify::Compile;
use std::path::Path;

#[test]
fn near_misses_check_clean() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/near_miss");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(
        files.len() >= 14,
        "expected a near miss per verifier code, found {}",
        files.len()
    );
    let mut problems = Vec::new();
    for path in &files {
        // Each near miss has the failing example of the same name.
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        let failing =
            Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("examples/errors/{stem}.grasp"));
        assert!(
            failing.exists(),
            "{stem}: no failing example beside the near miss"
        );
        let mut s = Session::new();
        let f = s.add_file(
            path.display().to_string(),
            std::fs::read_to_string(path).unwrap(),
        );
        let out = s.compile(f, InputFormat::Grasp);
        if !out.diagnostics.is_empty() {
            problems.push(render_human(&s.sources, &out.diagnostics, false, 100));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The other side of W0502: the same plan in a scene where the precondition
/// fails is an error, E0301 ("this fails here"), and no warning.
#[test]
fn a_precondition_that_fails_in_the_scene_is_an_error() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("examples/errors/fragile_precondition.grasp"))
        .unwrap()
        .replace(
            "b: cube { at: (0.5, 0, 0.03) }",
            "b: cube { at: (0.7, 0, 0.03) }",
        );
    assert!(text.contains("(0.7, 0, 0.03)"));
    let mut s = Session::new();
    let f = s.add_file("moved.grasp".to_string(), text);
    let out = s.compile(f, InputFormat::Grasp);
    let codes: Vec<&str> = out.diagnostics.iter().map(|d| d.code.as_str()).collect();
    assert_eq!(
        codes,
        ["E0301"],
        "{}",
        render_human(&s.sources, &out.diagnostics, false, 100)
    );
}
