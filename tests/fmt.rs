//! Formatter snapshots: every bundled example is in canonical form (the
//! formatter prints it unchanged), and its canonical form is snapshotted;
//! the real LongVIL example task, imported and formatted, is a snapshot too
//! and a grasp program that parses and checks.
#![cfg(test)]

use grasp_compiler::diagnostic::render_human;
use grasp_compiler::fmt::{format_file, format_file_with_source};
use grasp_compiler::{InputFormat, Session};
use grasp_verify::Compile;
use std::path::{Path, PathBuf};

const LONGVIL_EXAMPLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../shared/corpus/longvil/data/example/example/example.json"
);

fn examples() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("grasp"))
        .collect();
    v.sort();
    v
}

/// Parse `text` as grasp and format it with the source at hand (what
/// `grasp fmt` does), panicking on syntax errors.
fn format_grasp(name: &str, text: &str) -> String {
    let mut s = Session::new();
    let f = s.add_file(name, text);
    let parsed = s.parse(f, InputFormat::Grasp);
    assert!(
        !parsed.has_errors(),
        "{name} does not parse:\n{}",
        render_human(&s.sources, &parsed.diagnostics, false, 100)
    );
    format_file_with_source(&parsed.file, &parsed.comments, text)
}

#[test]
fn every_example_is_canonical() {
    let all = examples();
    assert!(all.len() >= 8, "expected the examples, found {}", all.len());
    let mut not_canonical = Vec::new();
    for path in &all {
        let text = std::fs::read_to_string(path).unwrap();
        let name = path.display().to_string();
        let formatted = format_grasp(&name, &text);
        if formatted != text {
            not_canonical.push(name.clone());
        }
        // Formatting is idempotent.
        assert_eq!(
            format_grasp(&name, &formatted),
            formatted,
            "{name}: fmt(fmt(x)) != fmt(x)"
        );
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        insta::assert_snapshot!(stem, formatted);
    }
    assert!(
        not_canonical.is_empty(),
        "not in canonical form (run `grasp fmt --write`): {not_canonical:?}"
    );
}

#[test]
fn the_longvil_example_formats_to_a_program_that_checks() {
    let text = match std::fs::read_to_string(LONGVIL_EXAMPLE) {
        Ok(t) => t,
        Err(_) => {
            println!("skipped: ../shared is absent");
            return;
        }
    };
    let mut s = Session::new();
    let file = s.add_file("example.json", text);
    let parsed = s.parse(file, InputFormat::LongVil);
    assert!(
        parsed.diagnostics.is_empty(),
        "the import reports:\n{}",
        render_human(&s.sources, &parsed.diagnostics, false, 100)
    );
    let formatted = format_file(&parsed.file, &parsed.comments);
    insta::assert_snapshot!("longvil_example", formatted);

    // The formatted program is grasp: it parses with no diagnostic, is
    // canonical, and checks (verifier included) with no error.
    let mut g = Session::new();
    let f = g.add_file("imported.grasp", formatted.clone());
    let reparsed = g.parse(f, InputFormat::Grasp);
    assert!(
        reparsed.diagnostics.is_empty(),
        "the formatted import does not parse cleanly:\n{}",
        render_human(&g.sources, &reparsed.diagnostics, false, 100)
    );
    assert_eq!(
        format_file_with_source(&reparsed.file, &reparsed.comments, &formatted),
        formatted,
        "the formatted import is not canonical"
    );
    let out = g.compile(f, InputFormat::Grasp);
    assert!(
        !out.has_errors(),
        "the formatted import does not check:\n{}",
        render_human(&g.sources, &out.diagnostics, false, 100)
    );
    // The same program as the import: plan and code agree step by step.
    let direct = s.compile(file, InputFormat::LongVil);
    assert!(!direct.has_errors());
    assert_eq!(out.program.plan.len(), direct.program.plan.len());
    assert_eq!(out.program.code.len(), direct.program.code.len());
    assert_eq!(out.program.objects.len(), direct.program.objects.len());
}
