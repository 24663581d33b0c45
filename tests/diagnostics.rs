//! Every grasp file in `examples/errors/` states the diagnostics it must
//! produce in its first line (`// expect: E0201 W0201`); every LongVIL task
//! file there (`x.json`, which cannot carry a comment) states them in a
//! sidecar `x.json.expect` (one line of codes). This test checks exactly
//! those codes come out, in order, and snapshots the source together with
//! the rendered diagnostics in both formats. The bundled examples in
//! `examples/` must check with no diagnostic at all.
#![cfg(test)]

use grasp_compiler::diagnostic::{render_human, to_json, Diagnostic};
use grasp_compiler::source::FileId;
use grasp_compiler::{InputFormat, Session};
use grasp_verify::Compile;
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

/// The sidecar of a task file: `x.json` → `x.json.expect`.
fn sidecar(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".expect");
    PathBuf::from(s)
}

/// The codes a task file's sidecar lists (one line, space-separated).
fn sidecar_codes(path: &Path) -> Vec<String> {
    let side = sidecar(path);
    let text = std::fs::read_to_string(&side).unwrap_or_else(|e| {
        panic!(
            "{} needs a sidecar {} listing its codes: {e}",
            path.display(),
            side.display()
        )
    });
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(
        lines.len(),
        1,
        "{}: one line of codes, found {lines:?}",
        side.display()
    );
    let codes: Vec<String> = lines[0].split_whitespace().map(str::to_string).collect();
    for c in &codes {
        assert!(
            grasp_compiler::codes::Code::parse(c).is_some(),
            "{}: `{c}` is not a diagnostic code",
            side.display()
        );
    }
    codes
}

/// Every span of the diagnostics lies in its file, on character boundaries.
fn check_spans(s: &Session, name: &str, diags: &[Diagnostic]) {
    for d in diags {
        let spans = std::iter::once(d.span).chain(d.labels.iter().map(|l| l.span));
        for span in spans {
            let text = s.sources.text(span.file);
            let (a, b) = (span.start as usize, span.end as usize);
            assert!(
                a <= b && b <= text.len(),
                "{name}: {}: span {a}..{b} outside the file",
                d.code.as_str()
            );
            assert!(
                text.is_char_boundary(a) && text.is_char_boundary(b),
                "{name}: {}: span {a}..{b} not on character boundaries",
                d.code.as_str()
            );
        }
    }
}

/// The snapshot text: the source, then the diagnostics rendered for a
/// terminal and as JSON lines.
fn snapshot_text(s: &Session, file: FileId, diags: &[Diagnostic]) -> String {
    let human = render_human(&s.sources, diags, false, 100);
    let json: Vec<String> = diags
        .iter()
        .map(|d| to_json(&s.sources, d).to_string())
        .collect();
    format!(
        "{}\n──── human ────\n{}\n──── json ────\n{}\n",
        s.sources.text(file).trim_end(),
        human.trim_end(),
        json.join("\n")
    )
}

/// Whether bytes `a..b` of `text` lie inside one JSON string literal, on one
/// line (the importer's promise for problems in names, actions and code).
fn inside_json_string(text: &str, a: usize, b: usize) -> bool {
    let line_start = text[..a].rfind('\n').map_or(0, |i| i + 1);
    let mut in_string = false;
    let mut escaped = false;
    for c in text[line_start..a].chars() {
        match (escaped, c) {
            (true, _) => escaped = false,
            (false, '\\') => escaped = in_string,
            (false, '"') => in_string = !in_string,
            _ => {}
        }
    }
    let inner = &text[a..b];
    in_string && !inner.contains('\n') && !inner.replace("\\\"", "").contains('"')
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
        check_spans(&s, &name, &diags);
        let snapshot = snapshot_text(&s, file, &diags);
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        insta::assert_snapshot!(stem, snapshot);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn json_error_examples_give_exactly_their_expected_diagnostics() {
    let all = files("examples/errors", "json");
    assert!(
        all.len() >= 5,
        "expected a task file per import code, found {}",
        all.len()
    );
    // The snapshots are named after the stem; a task file must not share it
    // with a grasp example.
    for path in &all {
        assert!(
            !path.with_extension("grasp").exists(),
            "{} and its .grasp namesake would share a snapshot",
            path.display()
        );
    }
    let mut failures = Vec::new();
    for path in &all {
        let want = sidecar_codes(path);
        let name = format!(
            "examples/errors/{}",
            path.file_name().unwrap().to_string_lossy()
        );
        let mut s = Session::new();
        let (file, bad) = s.add_bytes(name.clone(), std::fs::read(path).unwrap());
        let diags = match bad {
            Some(d) => vec![d],
            None => s.compile(file, InputFormat::LongVil).diagnostics,
        };
        let got: Vec<String> = diags.iter().map(|d| d.code.as_str().to_string()).collect();
        if got != want {
            failures.push(format!("{name}: expected {want:?}, got {got:?}"));
        }
        check_spans(&s, &name, &diags);
        // Problems in action and code lines are marked inside their string.
        let text = s.sources.text(file);
        for d in &diags {
            if ["E0112", "E0113", "E0114"].contains(&d.code.as_str()) {
                let (a, b) = (d.span.start as usize, d.span.end as usize);
                assert!(
                    d.span.file == file && a < b && inside_json_string(text, a, b),
                    "{name}: {} should mark text inside one string, marks {:?}",
                    d.code.as_str(),
                    text.get(a..b)
                );
            }
        }
        let snapshot = snapshot_text(&s, file, &diags);
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        insta::assert_snapshot!(stem, snapshot);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_json_example_has_a_sidecar_and_every_sidecar_a_file() {
    for path in files("examples/errors", "json") {
        assert!(
            sidecar(&path).is_file(),
            "{} has no {}",
            path.display(),
            sidecar(&path).display()
        );
    }
    for side in files("examples/errors", "expect") {
        let task = side.with_extension("");
        assert!(
            task.extension().and_then(|e| e.to_str()) == Some("json") && task.is_file(),
            "{} is not the sidecar of a task file",
            side.display()
        );
    }
}

#[test]
fn inside_json_string_finds_string_contents() {
    let t = r#"{"a": "pick('x')", "b\"c": 1}"#;
    let at = t.find("pick").unwrap();
    assert!(inside_json_string(t, at, at + 4));
    assert!(!inside_json_string(t, 1, 3));
    let colon = t.find(": 1").unwrap();
    assert!(!inside_json_string(t, colon, colon + 1));
    let key = t.find("\\\"c").unwrap();
    assert!(inside_json_string(t, key, key + 3));
}

#[test]
fn every_code_has_an_error_example() {
    let mut covered = std::collections::BTreeSet::new();
    for p in &files("examples/errors", "grasp") {
        covered.extend(expected_codes(&std::fs::read(p).unwrap()));
    }
    for p in &files("examples/errors", "json") {
        covered.extend(sidecar_codes(p));
    }
    for c in grasp_compiler::codes::Code::ALL {
        let code = c.as_str();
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

/// The diagnostics the README shows are the signed snapshots: each fenced
/// block that renders an error example (`╭─[examples/errors/X.grasp`) is,
/// from its code line to its last line, part of `X`'s snapshot. So the
/// README cannot drift from what grasp prints.
#[test]
fn the_readme_shows_the_snapshots() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let mut checked = 0;
    for block in readme.split("```").skip(1).step_by(2) {
        let Some(at) = block.find("╭─[examples/errors/") else {
            continue;
        };
        let rest = &block[at + "╭─[examples/errors/".len()..];
        let stem = rest.split(".grasp").next().unwrap();
        // From the code line (`E0502`) to the end of the rendering: not the
        // command, nor the summary line `grasp check` prints after it.
        let lines: Vec<&str> = block
            .lines()
            .skip_while(|l| !(l.starts_with('E') || l.starts_with('W')) || l.contains(' '))
            .take_while(|l| !l.starts_with("examples/"))
            .collect();
        assert!(!lines.is_empty(), "README block for {stem}: no code line");
        let shown = lines.join("\n");
        let snap =
            std::fs::read_to_string(root.join(format!("tests/snapshots/diagnostics__{stem}.snap")))
                .unwrap_or_else(|e| panic!("README shows {stem}, which has no snapshot: {e}"));
        assert!(
            snap.contains(shown.trim_end()),
            "the README's rendering of {stem} differs from its snapshot:\n{shown}"
        );
        checked += 1;
    }
    assert!(checked >= 2, "expected the README to show error examples");
}

/// The verifier's findings about a plan step say which, as data
/// (`Diagnostic::step`), and it is the step the finding points at: its
/// primary span lies in that plan step or in its code. The demonstration's
/// own findings and the scene's are about no step.
#[test]
fn step_findings_carry_their_step() {
    use grasp_compiler::codes::Code;
    let about_a_step = [
        Code::Precondition,
        Code::FragilePrecondition,
        Code::SpatialConflict,
        Code::OccupiedTarget,
        Code::WrongObject,
        Code::WrongPlacement,
        Code::WrongPrimitives,
        Code::PrimitiveFails,
        Code::MissingEffect,
        Code::Fragile,
        Code::DemoActionMismatch,
        Code::DemoStateMismatch,
        Code::DemoStepExtra,
    ];
    let mut seen = 0;
    for path in files("examples/errors", "grasp") {
        let bytes = std::fs::read(&path).unwrap();
        let mut s = Session::new();
        let (file, bad) = s.add_bytes(path.display().to_string(), bytes);
        if bad.is_some() {
            continue;
        }
        let out = s.compile(file, InputFormat::Grasp);
        for d in out
            .diagnostics
            .iter()
            .filter(|d| about_a_step.contains(&d.code))
        {
            seen += 1;
            let n = d
                .step
                .unwrap_or_else(|| panic!("{}: {} has no step", path.display(), d.code.as_str()));
            let inside = |span: grasp_compiler::source::Span| {
                span.start <= d.span.start && d.span.start < span.end
            };
            let plan = out.program.plan.iter().find(|st| st.number == n);
            let code = out.program.code.iter().find(|c| c.number == n);
            assert!(
                plan.is_some_and(|st| inside(st.span)) || code.is_some_and(|c| inside(c.span)),
                "{}: {} says step {n}, but points elsewhere",
                path.display(),
                d.code.as_str()
            );
        }
    }
    assert!(
        seen >= 15,
        "only {seen} step findings in the error examples"
    );
}
