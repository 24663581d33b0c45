//! Every file in `examples/errors/` states the diagnostics it must produce
//! in its first line (`// expect: E0201 W0201`); this test checks exactly
//! those codes come out, in order, and snapshots the source together with
//! the rendered diagnostics in both formats. The bundled examples in
//! `examples/` must check with no diagnostic at all.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use grasp_compiler::diagnostic::{render_human, to_json};
use grasp_compiler::{InputFormat, Session};
use std::path::{Path, PathBuf};

fn files(dir: &str, ext: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some(ext))
        .collect();
    v.sort();
    v
}

fn expected_codes(bytes: &[u8]) -> Vec<String> {
    let first = bytes.split(|b| *b == b'\n').next().unwrap_or_default();
    let first = String::from_utf8_lossy(first);
    let rest = first
        .strip_prefix("// expect:")
        .unwrap_or_else(|| panic!("first line must be `// expect: CODE…`, found {first:?}"));
    rest.split_whitespace().map(str::to_string).collect()
}

#[test]
fn error_examples_give_exactly_their_expected_diagnostics() {
    let all = files("examples/errors", "grasp");
    assert!(
        all.len() >= 20,
        "expected the error examples, found {}",
        all.len()
    );
    let mut failures = Vec::new();
    for path in &all {
        let bytes = std::fs::read(path).unwrap();
        let want = expected_codes(&bytes);
        let name = format!(
            "examples/errors/{}",
            path.file_name().unwrap().to_string_lossy()
        );
        let mut s = Session::new();
        let (file, bad) = s.add_bytes(name.clone(), bytes);
        let diags = match bad {
            Some(d) => vec![d],
            None => s.compile(file, InputFormat::Grasp).diagnostics,
        };
        let got: Vec<String> = diags.iter().map(|d| d.code.as_str().to_string()).collect();
        if got != want {
            failures.push(format!("{name}: expected {want:?}, got {got:?}"));
        }
        for d in &diags {
            let text = s.sources.text(d.span.file);
            assert!(
                d.span.end as usize <= text.len(),
                "{name}: span outside the file"
            );
            for l in &d.labels {
                assert!(l.span.end as usize <= s.sources.text(l.span.file).len());
            }
        }
        let human = render_human(&s.sources, &diags, false, 100);
        let json: Vec<String> = diags
            .iter()
            .map(|d| to_json(&s.sources, d).to_string())
            .collect();
        let snapshot = format!(
            "{}\n──── human ────\n{}\n──── json ────\n{}\n",
            s.sources.text(file).trim_end(),
            human.trim_end(),
            json.join("\n")
        );
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        insta::assert_snapshot!(stem, snapshot);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_code_has_an_error_example() {
    let all = files("examples/errors", "grasp");
    let mut covered = std::collections::BTreeSet::new();
    for p in &all {
        covered.extend(expected_codes(&std::fs::read(p).unwrap()));
    }
    for c in grasp_compiler::codes::Code::ALL {
        let code = c.as_str();
        // Import codes are exercised by the importer's own tests, on JSON.
        if code.starts_with("E011") {
            continue;
        }
        assert!(
            covered.contains(code),
            "no example in examples/errors/ produces {code}"
        );
    }
}

#[test]
fn bundled_examples_check_without_any_diagnostic() {
    let all = files("examples", "grasp");
    assert!(
        all.len() >= 8,
        "expected at least eight examples, found {}",
        all.len()
    );
    for path in &all {
        let mut s = Session::new();
        let f = s.add_file(
            path.display().to_string(),
            std::fs::read_to_string(path).unwrap(),
        );
        let out = s.compile(f, InputFormat::Grasp);
        assert!(
            out.diagnostics.is_empty(),
            "{}:\n{}",
            path.display(),
            render_human(&s.sources, &out.diagnostics, false, 100)
        );
    }
}
