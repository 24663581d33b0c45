//! The `grasp` command line, end to end: exit codes, what goes to stdout
//! and stderr, the JSON formats, and hostile inputs (missing files,
//! directories, bytes that are not UTF-8, empty files, deep nesting, 10 MB
//! files, a stdout that is closed early). Every run must end with exit code
//! 0, 1 or 2 and never print a panic.
#![cfg(test)]

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const GRASP: &str = env!("CARGO_BIN_EXE_grasp");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const LONGVIL_EXAMPLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../shared/corpus/longvil/data/example/example/example.json"
);

/// How long one run may take before it counts as hanging (debug build, on a
/// shared machine).
const DEFAULT_LIMIT: Duration = Duration::from_secs(180);

// ------------------------------------------------------------------ harness

/// What one run of `grasp` did.
#[derive(Debug)]
struct Run {
    /// `None` when the process was ended by a signal.
    code: Option<i32>,
    stdout: String,
    stderr: String,
    elapsed: Duration,
}

impl Run {
    /// The exit code is `want` and nothing looks like a panic.
    fn expect(&self, want: i32, what: &str) -> &Run {
        assert_no_panic(self, what);
        assert_eq!(
            self.code,
            Some(want),
            "{what}: exit code\n--- stdout\n{}\n--- stderr\n{}",
            self.stdout,
            self.stderr
        );
        self
    }
}

fn assert_no_panic(r: &Run, what: &str) {
    for bad in [
        "panicked",
        "RUST_BACKTRACE",
        "internal error",
        "stack overflow",
    ] {
        assert!(
            !r.stderr.contains(bad) && !r.stdout.contains(bad),
            "{what}: output mentions {bad:?}\n--- stderr\n{}",
            r.stderr
        );
    }
    assert!(
        matches!(r.code, Some(0..=2)),
        "{what}: exit code {:?} (expected 0, 1 or 2)\n--- stderr\n{}",
        r.code,
        r.stderr
    );
}

fn command(args: &[&str]) -> Command {
    let mut c = Command::new(GRASP);
    c.args(args)
        .current_dir(ROOT)
        .env("NO_COLOR", "1")
        .env_remove("RUST_BACKTRACE")
        .stdin(Stdio::null());
    c
}

/// Drain a pipe on its own thread, so a child that writes a lot never blocks.
fn drain(r: Option<impl Read + Send + 'static>) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut buf = Vec::new();
        if let Some(mut r) = r {
            let _ = r.read_to_end(&mut buf);
        }
        String::from_utf8_lossy(&buf).into_owned()
    })
}

/// Wait for `child`, killing it (and failing the test) after `limit`.
fn wait_for(child: &mut Child, limit: Duration, what: &str) -> Option<i32> {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status.code();
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what}: still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn run_cmd(mut c: Command, limit: Duration, what: &str) -> Run {
    let start = Instant::now();
    let mut child = c
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out = drain(child.stdout.take());
    let err = drain(child.stderr.take());
    let code = wait_for(&mut child, limit, what);
    let elapsed = start.elapsed();
    Run {
        code,
        stdout: out.join().unwrap(),
        stderr: err.join().unwrap(),
        elapsed,
    }
}

/// Run `grasp ARGS` from the crate root.
fn grasp(args: &[&str]) -> Run {
    run_cmd(
        command(args),
        DEFAULT_LIMIT,
        &format!("grasp {}", args.join(" ")),
    )
}

mod common;
use common::TempDir;

fn files(dir: &str, ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(Path::new(ROOT).join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some(ext))
        .collect();
    v.sort();
    v
}

/// `examples/x.grasp`, relative to the crate root.
fn rel(p: &Path) -> String {
    p.strip_prefix(ROOT).unwrap().display().to_string()
}

fn keys(v: &Value) -> BTreeSet<&str> {
    v.as_object()
        .unwrap_or_else(|| panic!("not a JSON object: {v}"))
        .keys()
        .map(String::as_str)
        .collect()
}

fn set<'a>(items: &[&'a str]) -> BTreeSet<&'a str> {
    items.iter().copied().collect()
}

fn codes_of_json_lines(stdout: &str) -> Vec<String> {
    stdout
        .lines()
        .map(|l| {
            let v: Value = serde_json::from_str(l).unwrap();
            v["code"].as_str().unwrap().to_string()
        })
        .collect()
}

/// The shared LongVIL corpus example, or `None` (saying so) when absent.
fn longvil_example() -> Option<&'static str> {
    if Path::new(LONGVIL_EXAMPLE).is_file() {
        Some(LONGVIL_EXAMPLE)
    } else {
        println!("skipped: ../shared is absent");
        None
    }
}

const SMALL: &str = r#"use std::tabletop

scene {
  red_block: block { at: (0.4, 0, 0.03) }
  blue_box: box { at: (0.6, 0.1, 0.05) }
}

plan {
  1: pick red_block
  2: place red_block into blue_box
}

code {
  step 1 {
    moveto(getpos(red_block))
    pick()
  }
  step 2 {
    moveto(getpos(blue_box, into))
    place()
  }
}
"#;

// ------------------------------------------------------------------ check

#[test]
fn check_accepts_every_bundled_example() {
    let r = grasp(&["check", "examples/blocks.grasp"]);
    r.expect(0, "check blocks");
    assert!(
        r.stdout.contains("examples/blocks.grasp: ok"),
        "stdout: {}",
        r.stdout
    );
    assert!(r.stderr.is_empty(), "stderr: {}", r.stderr);

    let all: Vec<String> = files("examples", "grasp").iter().map(|p| rel(p)).collect();
    let mut args = vec!["check"];
    args.extend(all.iter().map(String::as_str));
    let r = grasp(&args);
    r.expect(0, "check examples/*.grasp");
    for f in &all {
        assert!(
            r.stdout.contains(&format!("{f}: ok")),
            "{f} not reported ok:\n{}",
            r.stdout
        );
    }
}

#[test]
fn check_reports_an_error_example_with_its_code() {
    let r = grasp(&["check", "examples/errors/unknown_object.grasp"]);
    r.expect(1, "check unknown_object");
    assert!(r.stderr.contains("E0201"), "stderr: {}", r.stderr);
    assert!(r.stderr.contains("1 error"), "stderr: {}", r.stderr);
    assert!(!r.stdout.contains(": ok"), "stdout: {}", r.stdout);
}

/// `check --demo`: the bundled task agrees with its demonstration, the
/// mutant with another relation does not (E0702, both files named in the
/// JSON), a demonstration with errors of its own is shown and not used, a
/// missing one is a usage error.
#[test]
fn check_against_a_demonstration() {
    let r = grasp(&[
        "check",
        "examples/demo/task.json",
        "--demo",
        "examples/demo/demo.json",
    ]);
    r.expect(0, "the task against its demonstration");
    assert!(
        r.stdout.contains("examples/demo/task.json: ok"),
        "{}",
        r.stdout
    );

    let r = grasp(&[
        "check",
        "--format",
        "json",
        "examples/demo/wrong_relation.json",
        "--demo",
        "examples/demo/demo.json",
    ]);
    r.expect(1, "the mutant against the demonstration");
    let d: serde_json::Value = serde_json::from_str(r.stdout.lines().next().unwrap()).unwrap();
    assert_eq!(d["code"], "E0702", "{}", r.stdout);
    assert_eq!(d["file"], "examples/demo/wrong_relation.json");
    let label = &d["labels"][1];
    assert_eq!(label["file"], "examples/demo/demo.json", "{d}");
    assert!(
        d["message"]
            .as_str()
            .unwrap()
            .starts_with("step 4 puts `green tomato` left of `yellow banana`"),
        "{d}"
    );

    // Without the demonstration the mutant is a plan the scene allows.
    grasp(&["check", "examples/demo/wrong_relation.json"]).expect(0, "the mutant alone");

    let dir = TempDir::new("cli", "check-demo");
    let bad = dir.write(
        "bad_demo.json",
        r#"[{"timestep": 1, "start_states": ["human_is_holding('green tomato')", "hand_is_empty()"], "action": "pick_up('green tomato')", "end_states": []}]"#,
    );
    let r = grasp(&["check", "examples/demo/task.json", "--demo", &bad]);
    r.expect(1, "an inconsistent demonstration");
    assert!(r.stderr.contains("E0601"), "{}", r.stderr);
    assert!(r.stderr.contains("W0701"), "{}", r.stderr);
    assert!(r.stderr.contains("not compared"), "{}", r.stderr);

    grasp(&[
        "check",
        "examples/demo/task.json",
        "--demo",
        "no/such/demo.json",
    ])
    .expect(2, "a missing demonstration");

    // A trace of states alone (Demo2Code): its first state against the
    // scene, its last against the plan's final state, the others not placed.
    let states = |last: &str| {
        format!(
            "State 1:\n'yellow banana' is left of 'green tomato'\nState 2:\n'yellow banana' is inside 'brown box'\nState 3:\n{last}\n"
        )
    };
    let right = dir.write(
        "right.txt",
        states("'green tomato' is right of 'brown box'"),
    );
    let r = grasp(&["check", "examples/demo/task.json", "--demo", &right]);
    r.expect(0, "a trace of states that the plan ends in");
    assert!(r.stderr.contains("W0701"), "{}", r.stderr);
    assert!(r.stderr.contains("has no actions"), "{}", r.stderr);
    let left = dir.write("left.txt", states("'green tomato' is left of 'brown box'"));
    let r = grasp(&["check", "examples/demo/task.json", "--demo", &left]);
    r.expect(1, "a trace of states the plan does not end in");
    assert!(r.stderr.contains("E0702"), "{}", r.stderr);
    assert!(!r.stderr.contains("E0704"), "{}", r.stderr);
}

/// The text of a file named in a diagnostic: a path relative to the crate
/// root, or an embedded stdlib module (`<std::tabletop>`).
fn named_file_text(name: &str) -> String {
    let path = match name
        .strip_prefix("<std::")
        .and_then(|m| m.strip_suffix('>'))
    {
        Some(module) => Path::new(ROOT)
            .join("stdlib")
            .join(format!("{module}.grasp")),
        None => Path::new(ROOT).join(name),
    };
    String::from_utf8_lossy(&std::fs::read(&path).unwrap()).into_owned()
}

/// `offset`/`length` lie in `text`; `line`/`column` agree with `offset`
/// (lines from 1, columns in characters from 1).
fn check_position(v: &Value, text: &str, what: &str) {
    for n in ["offset", "length", "line", "column"] {
        assert!(v[n].is_u64(), "{n} of {what}");
    }
    let offset = v["offset"].as_u64().unwrap() as usize;
    let end = offset + v["length"].as_u64().unwrap() as usize;
    assert!(end <= text.len(), "span beyond the end of the file: {what}");
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().unwrap().chars().count() + 1;
    assert_eq!(
        (
            v["line"].as_u64().unwrap() as usize,
            v["column"].as_u64().unwrap() as usize
        ),
        (line, column),
        "line/column of {what}"
    );
}

/// One `--format json` line: exactly the documented keys (plus an optional
/// `counterexample`), each of the documented type, with positions that agree
/// with the file. Labels have `message`, `offset`, `length`, `line`,
/// `column`, and `file` only when they point into another file than the
/// diagnostic.
fn check_json_line(line: &str) -> Value {
    let v: Value = serde_json::from_str(line).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"));
    let mut k = keys(&v);
    if k.remove("counterexample") {
        let cx = v["counterexample"].as_object().unwrap();
        assert!(!cx.is_empty(), "{line}");
        for p in cx.values() {
            let p = p.as_array().unwrap();
            assert_eq!(p.len(), 3, "{line}");
            assert!(p.iter().all(Value::is_f64), "{line}");
        }
    }
    let top = set(&[
        "code", "severity", "message", "file", "offset", "length", "line", "column", "labels",
        "help",
    ]);
    assert_eq!(k, top, "keys of {line}");
    let code = v["code"].as_str().unwrap();
    assert!(grasp_compiler::codes::Code::parse(code).is_some(), "{line}");
    assert!(
        ["error", "warning", "advice"].contains(&v["severity"].as_str().unwrap()),
        "{line}"
    );
    assert!(!v["message"].as_str().unwrap().is_empty(), "{line}");
    assert!(v["help"].is_null() || v["help"].is_string(), "{line}");
    let file = v["file"].as_str().unwrap();
    check_position(&v, &named_file_text(file), line);
    let label_keys = set(&["message", "offset", "length", "line", "column"]);
    for l in v["labels"].as_array().unwrap() {
        assert!(l["message"].is_string(), "{line}");
        let mut k = keys(l);
        let label_file = if k.remove("file") {
            let f = l["file"].as_str().unwrap();
            assert_ne!(
                f, file,
                "a label names its file only when it is another: {line}"
            );
            f
        } else {
            file
        };
        assert_eq!(k, label_keys, "label of {line}");
        check_position(l, &named_file_text(label_file), line);
    }
    v
}

#[test]
fn check_json_lines_have_exactly_the_documented_keys() {
    let mut inputs: Vec<PathBuf> = files("examples/errors", "grasp");
    inputs.extend(files("examples/errors", "json"));
    let names: Vec<String> = inputs.iter().map(|p| rel(p)).collect();
    let mut args = vec!["check", "--format", "json"];
    args.extend(names.iter().map(String::as_str));
    let r = grasp(&args);
    r.expect(1, "check --format json examples/errors/*");
    assert!(
        r.stderr.is_empty(),
        "json mode prints nothing on stderr: {}",
        r.stderr
    );

    let mut by_file: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut counterexamples = 0;
    let mut lines = 0;
    for line in r.stdout.lines() {
        lines += 1;
        let v = check_json_line(line);
        counterexamples += usize::from(v.get("counterexample").is_some());
        by_file
            .entry(v["file"].as_str().unwrap().to_string())
            .or_default()
            .push(v["code"].as_str().unwrap().to_string());
    }
    assert!(
        lines >= inputs.len(),
        "{lines} lines for {} files",
        inputs.len()
    );
    assert!(
        counterexamples > 0,
        "no verifier finding has a counterexample"
    );

    // The command line reports what each file promises.
    for (path, name) in inputs.iter().zip(&names) {
        let want: Vec<String> = if name.ends_with(".json") {
            let mut side = path.as_os_str().to_owned();
            side.push(".expect");
            std::fs::read_to_string(PathBuf::from(side))
                .unwrap()
                .split_whitespace()
                .map(str::to_string)
                .collect()
        } else {
            let bytes = std::fs::read(path).unwrap();
            let first = bytes.split(|b| *b == b'\n').next().unwrap().to_vec();
            String::from_utf8_lossy(&first)
                .trim_start_matches("// expect:")
                .split_whitespace()
                .map(str::to_string)
                .collect()
        };
        assert_eq!(
            by_file.get(name.as_str()).cloned().unwrap_or_default(),
            want,
            "codes of {name}"
        );
    }
}

#[test]
fn check_json_labels_in_another_file_name_it() {
    let dir = TempDir::new("cli", "json_labels");
    let f = dir.write(
        "redecl.grasp",
        "use std::tabletop\nkind cube { size: (0.1, 0.1, 0.1), graspable }\n",
    );
    let r = grasp(&["check", "--format", "json", &f]);
    r.expect(1, "a kind defined again");
    let lines: Vec<&str> = r.stdout.lines().collect();
    assert_eq!(lines.len(), 1, "{}", r.stdout);
    // `file` is the temporary path: check positions against the copy there.
    let v: Value = serde_json::from_str(lines[0]).unwrap();
    assert_eq!(v["code"], "E0206");
    assert_eq!(v["file"].as_str(), Some(f.as_str()));
    let labels = v["labels"].as_array().unwrap();
    assert!(
        labels.iter().any(|l| l["file"] == "<std::tabletop>"),
        "the first definition is in the stdlib: {}",
        lines[0]
    );
    check_json_line(lines[0]);
}

#[test]
fn check_a_missing_file_is_a_usage_error() {
    let r = grasp(&["check", "no/such/file.grasp"]);
    r.expect(2, "check a missing file");
    assert!(
        r.stderr.contains("no/such/file.grasp") && r.stderr.contains("no such file"),
        "stderr: {}",
        r.stderr
    );
    // The other files are still checked; the exit code is the worst one.
    let r = grasp(&["check", "no/such/file.grasp", "examples/blocks.grasp"]);
    r.expect(2, "check missing + valid");
    assert!(
        r.stdout.contains("examples/blocks.grasp: ok"),
        "{}",
        r.stdout
    );
}

#[test]
fn check_a_directory_is_a_usage_error() {
    let r = grasp(&["check", "examples"]);
    r.expect(2, "check a directory");
    assert!(r.stderr.contains("directory"), "stderr: {}", r.stderr);
}

#[test]
fn check_an_unknown_extension_needs_from() {
    let dir = TempDir::new("cli", "ext");
    let txt = dir.write("task.txt", SMALL);
    let r = grasp(&["check", &txt]);
    r.expect(2, "check a .txt");
    assert!(r.stderr.contains("--from"), "stderr: {}", r.stderr);

    let r = grasp(&["check", "--from", "grasp", &txt]);
    r.expect(0, "check --from grasp a .txt");
    assert!(r.stdout.contains(": ok"), "stdout: {}", r.stdout);
}

#[test]
fn check_bytes_that_are_not_utf8() {
    let dir = TempDir::new("cli", "utf8");
    let f = dir.write("latin1.grasp", b"scene { caf\xe9: cube }\n");
    let r = grasp(&["check", &f]);
    r.expect(1, "check latin-1");
    assert!(r.stderr.contains("E0102"), "stderr: {}", r.stderr);
    let r = grasp(&["check", "--format", "json", &f]);
    r.expect(1, "check --format json latin-1");
    assert_eq!(codes_of_json_lines(&r.stdout), ["E0102"]);
    let v: Value = serde_json::from_str(r.stdout.lines().next().unwrap()).unwrap();
    assert_eq!(v["offset"], 11, "the first bad byte");
    // A task file too.
    let j = dir.write("latin1.json", b"{\"object_list\": [\"caf\xe9\"]}");
    let r = grasp(&["check", &j]);
    r.expect(1, "check latin-1 json");
    assert!(r.stderr.contains("E0102"), "stderr: {}", r.stderr);
}

#[test]
fn check_empty_input() {
    let dir = TempDir::new("cli", "empty");
    for (name, text) in [
        ("empty.grasp", ""),
        ("blank.grasp", "  \n\n\t\n"),
        ("comments.grasp", "// nothing here\n"),
        ("empty.json", ""),
    ] {
        let f = dir.write(name, text);
        let r = grasp(&["check", &f]);
        r.expect(1, name);
        assert!(r.stderr.contains("E0103"), "{name}: {}", r.stderr);
    }
}

#[test]
fn check_ten_thousand_nested_brackets() {
    let dir = TempDir::new("cli", "deep");
    let n = 10_000;
    let src = format!("axiom deep(a): {}true{}\n", "(".repeat(n), ")".repeat(n));
    let f = dir.write("deep.grasp", src);
    let r = grasp(&["check", &f]);
    r.expect(1, "10 000 nested brackets");
    assert!(r.stderr.contains("E0104"), "{}", r.stderr);

    let json = format!("{}{}", "[".repeat(n), "]".repeat(n));
    let f = dir.write("deep.json", json);
    let r = grasp(&["check", "--format", "json", &f]);
    r.expect(1, "10 000 nested JSON arrays");
    assert_eq!(codes_of_json_lines(&r.stdout), ["E0104"]);

    // Inside a line of primitive code.
    let task = format!(
        r#"{{"object_list": ["a"], "positions": {{"a": {{"x": 0.4, "y": 0, "z": 0.03}}}},
            "code": ["moveto({}getpos('a'){})"]}}"#,
        "(".repeat(n),
        ")".repeat(n)
    );
    let f = dir.write("deep_code.json", task);
    let r = grasp(&["check", "--format", "json", &f]);
    r.expect(1, "10 000 nested brackets in code");
    assert!(
        codes_of_json_lines(&r.stdout).contains(&"E0104".to_string()),
        "{}",
        r.stdout
    );
}

/// The deepest program of `limit` bytes or fewer: a precondition the
/// verifier encodes, a sum nested in brackets as far as fits, each level
/// as long a chain as the parser takes (256 operands).
fn deepest_program(limit: usize) -> String {
    let frame =
        |e: &str| format!("use std::tabletop\naction a() {{ pre: {e} > 0 }}\nplan {{ 1: a }}\n");
    let mut e = "0".to_string();
    while let Some(next) = (1..=255)
        .rev()
        .map(|per| format!("({e}){}", "+1".repeat(per)))
        .find(|next| frame(next).len() <= limit)
    {
        e = next;
    }
    frame(&e)
}

#[test]
fn the_deepest_small_program_and_a_deeper_one_check_without_running_out_of_stack() {
    // Files up to 1 KB (in a debug build; 8 KB in a release build) are
    // checked on the main thread, larger ones on a thread with a large
    // stack (`shallow` in src/main.rs): the deepest program at the limit,
    // and one eight times the size, both check.
    let dir = TempDir::new("cli", "deepest");
    for (limit, name) in [(1 << 10, "at_the_limit.grasp"), (8 << 10, "beyond.grasp")] {
        let src = deepest_program(limit);
        assert!(
            src.len() <= limit && src.len() > limit - 600,
            "{}",
            src.len()
        );
        let f = dir.write(name, src);
        let r = grasp(&["check", &f]);
        r.expect(0, name);
        let out = format!("{}{}", r.stdout, r.stderr);
        assert!(out.contains("ok (0 objects, 1 plan step)"), "{name}: {out}");
    }
}

#[test]
fn check_a_task_of_the_wrong_shape() {
    let dir = TempDir::new("cli", "shape");
    let f = dir.write(
        "shape.json",
        r#"{"id": "t", "object_list": "green cuboid", "positions": {}}"#,
    );
    let r = grasp(&["check", &f]);
    r.expect(1, "wrong shape");
    assert!(r.stderr.contains("E0111"), "{}", r.stderr);
    // Valid JSON that is not an object at all.
    let f = dir.write("list.json", "[1, 2, 3]");
    let r = grasp(&["check", "--format", "json", &f]);
    r.expect(1, "a list");
    assert_eq!(codes_of_json_lines(&r.stdout), ["E0111"]);
}

#[test]
fn check_an_unknown_object_and_a_duplicate_object() {
    let dir = TempDir::new("cli", "names");
    let unknown = SMALL.replace("moveto(getpos(red_block))", "moveto(getpos(red_blok))");
    let f = dir.write("unknown.grasp", unknown);
    let r = grasp(&["check", &f]);
    r.expect(1, "unknown object");
    assert!(r.stderr.contains("E0201"), "{}", r.stderr);
    assert!(r.stderr.contains("red_block"), "did you mean: {}", r.stderr);

    let dup = SMALL.replace(
        "  blue_box:",
        "  \"red block\": block { at: (0.2, 0.3, 0.03) }\n  blue_box:",
    );
    let f = dir.write("dup.grasp", dup);
    let r = grasp(&["check", "--format", "json", &f]);
    r.expect(1, "duplicate object");
    assert!(
        codes_of_json_lines(&r.stdout).contains(&"E0206".to_string()),
        "{}",
        r.stdout
    );
}

/// A plan of `steps` steps (pick, place, …) with its code: about 70 bytes per
/// step.
fn long_plan(steps: usize) -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "use std::tabletop\n\nscene {\n  a: cube { at: (0.4, 0, 0.03) }\n  b: cube { at: (0.6, 0, 0.03) }\n}\n\nplan {\n",
    );
    let dir = |i: usize| if i % 4 == 1 { "left" } else { "right" };
    for i in 0..steps {
        if i % 2 == 0 {
            writeln!(s, "  {}: pick a", i + 1).unwrap();
        } else {
            writeln!(s, "  {}: place a {} b", i + 1, dir(i)).unwrap();
        }
    }
    s.push_str("}\n\ncode {\n");
    for i in 0..steps {
        if i % 2 == 0 {
            writeln!(
                s,
                "  step {} {{\n    moveto(getpos(a))\n    pick()\n  }}",
                i + 1
            )
            .unwrap();
        } else {
            writeln!(
                s,
                "  step {} {{\n    moveto(getpos(b, {}))\n    place()\n  }}",
                i + 1,
                dir(i)
            )
            .unwrap();
        }
    }
    s.push_str("}\n");
    s
}

/// A scene of `n` objects on a grid, 10 cm apart: about 60 bytes each.
fn big_scene(n: usize) -> String {
    use std::fmt::Write as _;
    let side = (n as f64).sqrt() as usize + 1;
    let mut s = String::from("use std::tabletop\n\nscene {\n");
    for i in 0..n {
        let (x, y) = ((i % side) as f64 * 0.1, (i / side) as f64 * 0.1);
        writeln!(
            s,
            "  \"block {i}\": cube {{ color: red, at: ({x:.1}, {y:.1}, 0.03) }}"
        )
        .unwrap();
    }
    s.push_str("}\n");
    s
}

#[test]
fn check_a_ten_megabyte_scene() {
    let dir = TempDir::new("cli", "big_scene");
    let text = big_scene(180_000);
    assert!(text.len() >= 10_000_000, "{} bytes", text.len());
    let f = dir.write("scene.grasp", &text);
    let r = run_cmd(
        command(&["check", &f]),
        Duration::from_secs(600),
        "10 MB scene",
    );
    assert_no_panic(&r, "10 MB scene");
    assert!(
        r.code == Some(0)
            || (r.code == Some(1) && ["E0", "U0"].iter().any(|c| r.stderr.contains(c))),
        "exit {:?} without a diagnostic: {}",
        r.code,
        r.stderr
    );
    println!(
        "timing: grasp check on a {:.1} MB scene of 180 000 objects: exit {:?} in {:.2?}",
        text.len() as f64 / 1e6,
        r.code,
        r.elapsed
    );
}

#[test]
fn check_a_ten_megabyte_plan_without_the_verifier() {
    let dir = TempDir::new("cli", "big_plan");
    let text = long_plan(150_000);
    assert!(text.len() >= 10_000_000, "{} bytes", text.len());
    let f = dir.write("plan.grasp", &text);
    let r = run_cmd(
        command(&["check", "--no-verify", &f]),
        Duration::from_secs(600),
        "10 MB plan",
    );
    r.expect(0, "10 MB plan, --no-verify");
    assert!(r.stdout.contains("150000 plan steps"), "{}", r.stdout);
    println!(
        "timing: grasp check --no-verify on a {:.1} MB plan of 150 000 steps: exit {:?} in {:.2?}",
        text.len() as f64 / 1e6,
        r.code,
        r.elapsed
    );
}

/// The verifier on the same 10 MB plan: far beyond its size limit, it says
/// so (U0001) instead of running out of memory. The address space is capped
/// at 4 GB so that a regression cannot take the machine down.
#[test]
fn check_a_ten_megabyte_plan_with_the_verifier() {
    let dir = TempDir::new("cli", "big_plan_verify");
    let text = long_plan(150_000);
    let f = dir.write("plan.grasp", &text);
    let mut c = Command::new("sh");
    c.args([
        "-c",
        "ulimit -v 4000000 && exec \"$0\" \"$@\"",
        GRASP,
        "check",
        &f,
    ])
    .current_dir(ROOT)
    .env("NO_COLOR", "1")
    .env_remove("RUST_BACKTRACE")
    .stdin(Stdio::null());
    let r = run_cmd(c, Duration::from_secs(300), "10 MB plan, verified");
    println!(
        "timing: verified 10 MB plan: exit {:?} in {:.2?}",
        r.code, r.elapsed
    );
    assert_no_panic(&r, "10 MB plan, verified");
    assert_eq!(r.code, Some(1), "{}", r.stderr);
    assert!(
        r.stderr.contains("U0001") && r.stderr.contains("too large to verify"),
        "{}",
        r.stderr
    );
}

// ------------------------------------------------------------------ explain

#[test]
fn explain_a_code() {
    let r = grasp(&["explain", "E0201"]);
    r.expect(0, "explain E0201");
    assert!(r.stdout.starts_with("E0201 (error)"), "{}", r.stdout);
    assert!(r.stdout.contains("Example:"), "{}", r.stdout);

    let r = grasp(&["explain", "E9999"]);
    r.expect(2, "explain E9999");
    assert!(
        r.stderr.contains("E9999") && r.stderr.contains("E0201"),
        "{}",
        r.stderr
    );
    assert!(r.stdout.is_empty());
}

// ------------------------------------------------------------------ fmt

#[test]
fn fmt_prints_every_example_unchanged() {
    for path in files("examples", "grasp") {
        let name = rel(&path);
        let r = grasp(&["fmt", &name]);
        r.expect(0, &format!("fmt {name}"));
        assert_eq!(
            r.stdout,
            std::fs::read_to_string(&path).unwrap(),
            "{name} is not canonical"
        );
        grasp(&["fmt", "--check", &name]).expect(0, &format!("fmt --check {name}"));
    }
}

/// `blocks.grasp` with its layout changed (comments left alone).
fn mangled_blocks() -> (String, String) {
    let original = std::fs::read_to_string(Path::new(ROOT).join("examples/blocks.grasp")).unwrap();
    let mangled: String = original
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("//") {
                format!("{l}\n")
            } else {
                format!("\t{}   \n", l.trim_start().replace(", ", " ,  "))
            }
        })
        .collect();
    assert_ne!(mangled, original);
    (original, mangled)
}

#[test]
fn fmt_check_and_write() {
    let dir = TempDir::new("cli", "fmt");
    let (original, mangled) = mangled_blocks();
    let f = dir.write("blocks.grasp", &mangled);

    let r = grasp(&["fmt", "--check", &f]);
    r.expect(1, "fmt --check on a mangled copy");
    assert!(r.stdout.is_empty(), "--check prints nothing on stdout");
    assert!(r.stderr.contains("not in canonical form"), "{}", r.stderr);
    assert_eq!(
        std::fs::read_to_string(&f).unwrap(),
        mangled,
        "--check wrote"
    );

    let r = grasp(&["fmt", &f]);
    r.expect(0, "fmt on a mangled copy");
    assert_eq!(r.stdout, original);

    let r = grasp(&["fmt", "--write", &f]);
    r.expect(0, "fmt --write");
    assert!(r.stdout.is_empty());
    assert_eq!(std::fs::read_to_string(&f).unwrap(), original);
    grasp(&["fmt", "--check", &f]).expect(0, "fmt --check after --write");

    // Task files are never rewritten.
    let j = dir.write("task.json", r#"{"object_list": [], "positions": {}}"#);
    let before = std::fs::read_to_string(&j).unwrap();
    let r = grasp(&["fmt", "--write", &j]);
    r.expect(2, "fmt --write on a task file");
    assert_eq!(std::fs::read_to_string(&j).unwrap(), before);

    // A file with syntax errors is not formatted.
    let bad = dir.write("bad.grasp", "scene { a: cube { at: (1, 2 } }\n");
    let r = grasp(&["fmt", &bad]);
    r.expect(1, "fmt on a syntax error");
    assert!(
        r.stdout.is_empty() && r.stderr.contains("E0101"),
        "{}",
        r.stderr
    );
}

// ------------------------------------------------------------------ run

#[test]
fn run_prints_the_final_state_as_json() {
    let r = grasp(&[
        "run",
        "examples/blocks.grasp",
        "--backend",
        "symbolic",
        "--format",
        "json",
    ]);
    r.expect(0, "run blocks --format json");
    let v: Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(keys(&v), set(&["facts", "objects", "holding"]));
    let facts: Vec<&str> = v["facts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert!(!facts.is_empty());
    let mut sorted = facts.clone();
    sorted.sort_unstable();
    assert_eq!(facts, sorted, "facts are sorted");
    assert!(
        facts.contains(&"front(green cuboid, blue hexagonalprism)"),
        "{facts:?}"
    );
    assert!(
        facts.contains(&"on_top_of(red cylinder, blue hexagonalprism)"),
        "{facts:?}"
    );
    let objects = v["objects"].as_object().unwrap();
    assert_eq!(
        objects.keys().map(String::as_str).collect::<BTreeSet<_>>(),
        set(&[
            "blue hexagonalprism",
            "green cuboid",
            "purple triangularprism",
            "red cylinder"
        ])
    );
    for (name, o) in objects {
        assert_eq!(keys(o), set(&["position", "open"]), "{name}");
        let p = o["position"].as_array().unwrap();
        assert_eq!(p.len(), 3, "{name}");
        assert!(p.iter().all(Value::is_number), "{name}");
        assert!(o["open"].is_null() || o["open"].is_boolean(), "{name}");
    }
    assert!(v["holding"].is_null());

    // The human form: a trace and the final facts.
    let r = grasp(&["run", "examples/blocks.grasp"]);
    r.expect(0, "run blocks");
    assert!(r.stdout.contains("step 1"), "{}", r.stdout);
}

#[test]
fn run_refuses_a_program_that_fails_verification() {
    let r = grasp(&["run", "examples/errors/wrong_object.grasp"]);
    r.expect(1, "run wrong_object");
    assert!(r.stderr.contains("--unchecked"), "{}", r.stderr);
    assert!(r.stderr.contains("E0501"), "{}", r.stderr);
    assert!(r.stdout.is_empty(), "{}", r.stdout);
    // With --unchecked it runs.
    let r = grasp(&["run", "--unchecked", "examples/errors/wrong_object.grasp"]);
    assert_no_panic(&r, "run --unchecked");
    assert!(r.stdout.contains("step 1"), "{}", r.stdout);
    // A program that does not even typecheck never runs.
    let r = grasp(&["run", "--unchecked", "examples/errors/unknown_object.grasp"]);
    r.expect(1, "run --unchecked unknown_object");
    assert!(r.stdout.is_empty(), "{}", r.stdout);
}

// ------------------------------------------------------------------ options

#[test]
fn dump_smt_writes_queries() {
    let dir = TempDir::new("cli", "smt");
    let out = dir.path("queries");
    let r = grasp(&["check", "--dump-smt", &out, "examples/blocks.grasp"]);
    r.expect(0, "check --dump-smt");
    let mut n = 0;
    for e in std::fs::read_dir(&out).unwrap() {
        let p = e.unwrap().path();
        assert_eq!(
            p.extension().and_then(|e| e.to_str()),
            Some("smt2"),
            "{}",
            p.display()
        );
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(
            text.starts_with("; grasp query:"),
            "{}: {}",
            p.display(),
            text.chars().take(80).collect::<String>()
        );
        assert!(text.contains("(check-sat)"), "{}", p.display());
        n += 1;
    }
    assert!(n >= 1, "no query written");
}

#[test]
fn no_verify_stops_after_typechecking() {
    let r = grasp(&["check", "--no-verify", "examples/errors/wrong_object.grasp"]);
    r.expect(0, "--no-verify");
    assert!(r.stdout.contains(": ok"), "{}", r.stdout);
    // Without it the same file fails.
    grasp(&["check", "examples/errors/wrong_object.grasp"]).expect(1, "verified");
}

#[test]
fn help_and_usage_errors() {
    let r = grasp(&["--help"]);
    r.expect(0, "--help");
    for sub in ["check", "fmt", "run", "explain"] {
        assert!(r.stdout.contains(sub), "--help lists {sub}: {}", r.stdout);
    }
    let r = grasp(&["check", "--help"]);
    r.expect(0, "check --help");
    for opt in [
        "--format",
        "--no-verify",
        "--timeout-ms",
        "--dump-smt",
        "--from",
    ] {
        assert!(r.stdout.contains(opt), "check --help lists {opt}");
    }
    grasp(&["--version"]).expect(0, "--version");
    grasp(&[]).expect(2, "no arguments");
    grasp(&["check"]).expect(2, "check without files");
    grasp(&["frobnicate"]).expect(2, "unknown subcommand");
    grasp(&["check", "--format", "xml", "examples/blocks.grasp"]).expect(2, "bad --format");
}

// ------------------------------------------------------------------ closed stdout

/// Spawn `grasp ARGS` with stdout piped, read one line, close the pipe and
/// wait: grasp must notice the closed pipe quietly.
fn read_one_line_then_close(args: &[&str]) -> Run {
    let start = Instant::now();
    let mut child = command(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let err = drain(child.stderr.take());
    let mut first = String::new();
    {
        let mut out = BufReader::new(child.stdout.take().unwrap());
        out.read_line(&mut first).unwrap();
    } // the read end is closed here
    let code = wait_for(&mut child, DEFAULT_LIMIT, "closed stdout");
    Run {
        code,
        stdout: first,
        stderr: err.join().unwrap(),
        elapsed: start.elapsed(),
    }
}

#[test]
fn a_closed_stdout_is_not_a_panic() {
    let dir = TempDir::new("cli", "pipe");
    // `fmt` of a file far larger than a pipe buffer.
    let f = dir.write("scene.grasp", big_scene(20_000));
    let r = read_one_line_then_close(&["fmt", &f]);
    assert_no_panic(&r, "fmt | head -1");
    assert_eq!(r.stdout, "use std::tabletop\n");

    // Many JSON diagnostics, one line each.
    let many = big_scene(5_000).replace(": cube {", ": cilinder {");
    let f = dir.write("many.grasp", many);
    let r = read_one_line_then_close(&["check", "--format", "json", &f]);
    assert_no_panic(&r, "check --format json | head -1");
    assert!(r.stdout.contains("\"E0202\""), "{}", r.stdout);

    // The human trace of a long run.
    // (about 150 bytes of trace per step: far more than a pipe buffer)
    // (beyond the verifier's size limit, hence `--unchecked`)
    let f = dir.write("plan.grasp", long_plan(1_200));
    let r = read_one_line_then_close(&["run", "--unchecked", &f]);
    assert_no_panic(&r, "run | head -1");
    assert!(r.stdout.starts_with("step 1"), "{}", r.stdout);
}

/// The same for stderr (`grasp check … 2>&1 | head -1`).
#[test]
fn a_closed_stderr_is_not_a_panic() {
    let mut child = command(&["check", "no/such/file.grasp"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    let code = wait_for(&mut child, DEFAULT_LIMIT, "closed stderr");
    assert_eq!(
        code,
        Some(2),
        "a missing file is exit code 2, whatever stderr is"
    );
}

/// A UTF-8 byte-order mark (Windows editors write one) is not part of the
/// program. Ignored: grasp reports it as E0101 ``found `\u{feff}` `` (an
/// invisible character); the task-file importer skips it.
#[test]
fn check_accepts_a_byte_order_mark() {
    let dir = TempDir::new("cli", "bom");
    let f = dir.write("bom.grasp", format!("\u{feff}{SMALL}"));
    grasp(&["check", &f]).expect(0, "check a file with a BOM");
}

// ------------------------------------------------------------------ LongVIL

#[test]
fn the_longvil_example_checks_and_formats() {
    let Some(example) = longvil_example() else {
        return;
    };
    let r = grasp(&["check", example]);
    r.expect(0, "check the LongVIL example");
    assert!(
        r.stdout
            .contains(": ok (4 objects, 6 plan steps, 6 code steps)"),
        "{}",
        r.stdout
    );

    let r = grasp(&["fmt", example]);
    r.expect(0, "fmt the LongVIL example");
    assert!(
        r.stdout
            .contains(r#"place "green cuboid" front "blue hexagonalprism""#),
        "{}",
        r.stdout
    );
    // What fmt prints is a grasp program that checks too.
    let dir = TempDir::new("cli", "longvil");
    let f = dir.write("imported.grasp", &r.stdout);
    grasp(&["check", &f]).expect(0, "check the imported program");
    grasp(&["fmt", "--check", &f]).expect(0, "the imported program is canonical");

    // And it runs.
    let r = grasp(&["run", "--format", "json", example]);
    r.expect(0, "run the LongVIL example");
    let v: Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(v["objects"].as_object().unwrap().len(), 4);
}

// ---------------------------------------------------------- issue 12 (fuzzing)

/// A diagnostic past column 65 535 panicked in the human renderer (miette
/// pads to the column). It renders in a window of the line, and the JSON
/// form gives the real column.
#[test]
fn a_diagnostic_past_column_65535_renders_in_both_forms() {
    let dir = TempDir::new("cli", "long-line");
    let f = dir.write("spaces.grasp", format!("{}@", " ".repeat(70_000)));
    let r = grasp(&["check", &f]);
    r.expect(1, "check 70 000 spaces then `@`");
    assert!(r.stderr.contains("E0101"), "stderr: {}", r.stderr);
    assert!(
        r.stderr.contains("spaces.grasp:1:70001"),
        "stderr: {}",
        r.stderr
    );
    assert!(
        r.stderr.contains("line 1 is 70001 characters long"),
        "stderr: {}",
        r.stderr
    );
    assert!(
        r.stderr.len() < 4_000,
        "the snippet is a window: {} bytes",
        r.stderr.len()
    );
    let r = grasp(&["check", "--format", "json", &f]);
    r.expect(1, "check --format json");
    let v: Value = serde_json::from_str(r.stdout.lines().next().unwrap()).unwrap();
    assert_eq!(
        (v["code"].as_str(), v["column"].as_u64()),
        (Some("E0101"), Some(70_001))
    );
    // A one-line 70 KB task JSON with an error near its end.
    let names: Vec<String> = (0..5000).map(|i| format!("\"n{i:05} cube\"")).collect();
    let task = format!(
        "{{\"object_list\": [{}], \"positions\": 7}}",
        names.join(", ")
    );
    assert!(task.len() > 70_000);
    let j = dir.write("minified.json", task);
    let r = grasp(&["check", &j]);
    r.expect(1, "check a minified task");
    assert!(r.stderr.contains("E0111"), "stderr: {}", r.stderr);
    assert!(r.stderr.contains("characters long"), "stderr: {}", r.stderr);
}

/// E0102's span is the bad bytes, inside the file; a truncated sequence is
/// called one.
#[test]
fn invalid_utf8_spans_the_bad_bytes_inside_the_file() {
    let dir = TempDir::new("cli", "utf8-span");
    for (name, bytes, offset, length, says) in [
        (
            "ff.grasp",
            &b"scene {}\n\xff"[..],
            9,
            1,
            "never occurs in UTF-8",
        ),
        (
            "cut.grasp",
            &b"scene {}\n\xe2\x82"[..],
            9,
            2,
            "the file ends before it is complete",
        ),
        (
            "latin1.grasp",
            &b"scene { caf\xe9: cube }\n"[..],
            11,
            1,
            "does not continue",
        ),
    ] {
        let f = dir.write(name, bytes);
        let r = grasp(&["check", "--format", "json", &f]);
        r.expect(1, name);
        let v: Value = serde_json::from_str(r.stdout.lines().next().unwrap()).unwrap();
        assert_eq!(v["code"], "E0102", "{name}");
        assert_eq!(
            (v["offset"].as_u64(), v["length"].as_u64()),
            (Some(offset), Some(length)),
            "{name}"
        );
        assert!(
            offset + length <= bytes.len() as u64,
            "{name}: inside the file"
        );
        let label = v["labels"][0]["message"].as_str().unwrap_or("");
        assert!(label.contains(says), "{name}: {label}");
        let r = grasp(&["check", &f]);
        r.expect(1, name);
        assert!(r.stderr.contains(says), "{name}: {}", r.stderr);
    }
}

/// Kind chains and cycles cost linear time: 10 000 kinds in a chain check,
/// each kind of a 5 000-kind cycle is reported once.
#[test]
fn long_kind_chains_and_cycles_check_at_once() {
    let dir = TempDir::new("cli", "kind-chain");
    let mut chain = String::from("use std::tabletop\nkind k0: block {}\n");
    for i in 1..10_000 {
        chain.push_str(&format!("kind k{i}: k{} {{}}\n", i - 1));
    }
    chain.push_str("scene { a: k9999 { at: (0.4, 0.0, 0.03) } }\n");
    let f = dir.write("chain.grasp", chain);
    let r = grasp(&["check", "--format", "json", &f]);
    assert_no_panic(&r, "a chain of 10 000 kinds");
    assert!(
        !codes_of_json_lines(&r.stdout).iter().any(|c| c == "E0214"),
        "no cycle in a chain: {}",
        r.stdout
    );
    let n = 5_000;
    let mut cycle = String::from("use std::tabletop\n");
    for i in 0..n {
        cycle.push_str(&format!("kind k{i}: k{} {{}}\n", (i + 1) % n));
    }
    let f = dir.write("cycle.grasp", cycle);
    let r = grasp(&["check", "--format", "json", &f]);
    r.expect(1, "a cycle of 5 000 kinds");
    let codes = codes_of_json_lines(&r.stdout);
    assert_eq!(
        codes.iter().filter(|c| *c == "E0214").count(),
        n,
        "one E0214 per kind"
    );
}

/// A diagnostic per timestep of a one-line Video2Demo file rendered in time
/// quadratic in the file (each rendering read the whole file, each column
/// counted the line); both forms are linear now.
#[test]
fn a_diagnostic_per_timestep_of_a_minified_demo_renders() {
    let dir = TempDir::new("cli", "v2d-many");
    let steps: Vec<String> = (0..20_000)
        .map(|i| {
            format!(
                "{{\"timestep\": {}, \"start_states\": [\"hand_is_empty()\"], \"action\": \"pick_up('mug')\", \"end_states\": [\"human_is_holding('mug')\"]}}",
                i / 2 + 1
            )
        })
        .collect();
    let f = dir.write("demo.json", format!("[{}]", steps.join(", ")));
    let r = grasp(&["check", "--from", "video2demo", "--format", "json", &f]);
    r.expect(1, "20 000 timesteps, numbers repeated");
    assert!(
        codes_of_json_lines(&r.stdout)
            .iter()
            .filter(|c| *c == "E0210")
            .count()
            >= 9_000
    );
    let r = grasp(&["check", "--from", "video2demo", &f]);
    r.expect(1, "the same, human");
    assert!(r.stderr.contains("E0210"));
}

/// A file whose lines end in a lone CR is lines, not one comment.
#[test]
fn a_file_of_cr_line_ends_is_read_as_lines() {
    let dir = TempDir::new("cli", "cr-only");
    let f = dir.write(
        "cr.grasp",
        "use std::tabletop\r// a comment\rscene { a: cube { at: (0.4, 0, 0.03) } }\rbogus\r",
    );
    let r = grasp(&["check", "--format", "json", &f]);
    r.expect(1, "check a CR-only file");
    let v: Value = serde_json::from_str(r.stdout.lines().next().unwrap()).unwrap();
    assert_eq!(
        (v["code"].as_str(), v["line"].as_u64()),
        (Some("E0101"), Some(4)),
        "{v}"
    );
    let r = grasp(&["check", &f]);
    assert!(r.stderr.contains("cr.grasp:4:1"), "stderr: {}", r.stderr);
    assert!(!r.stderr.contains(" 0 │"), "stderr: {}", r.stderr);
}

/// More than 256 operands: E0104 alone, no mismatch made up by the checker.
#[test]
fn too_many_operands_is_one_diagnostic() {
    let dir = TempDir::new("cli", "operands");
    let f = dir.write(
        "ops.grasp",
        format!(
            "use std::tabletop\npredicate p(a: object) = x(a) {}> 0\n",
            "+ x(a) ".repeat(300)
        ),
    );
    let r = grasp(&["check", "--format", "json", &f]);
    r.expect(1, "300 operands");
    assert_eq!(codes_of_json_lines(&r.stdout), ["E0104"]);
}

/// The codes of every JSON diagnostic line.
fn codes_of(r: &Run) -> Vec<String> {
    r.stdout
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter_map(|v| v["code"].as_str().map(str::to_string))
        .collect()
}

/// Absurd coordinates are errors at the number (they used to verify: at
/// 1e17 a `front` placement landed on its reference, 1e17 - 0.1 == 1e17).
#[test]
fn absurd_coordinates_are_errors_at_the_number() {
    let dir = TempDir::new("cli", "absurd");
    for (x, want) in [
        ("1000", "E0211"),
        ("1e17", "E0211"),
        ("1e308", "E0211"),
        ("1.4", "E0404"),
    ] {
        let task = format!(
            r#"{{"id": "t", "object_list": ["red cube", "blue cube"],
               "positions": {{"red cube": {{"x": {x}, "y": 0.1, "z": 0.03}}, "blue cube": {{"x": 0.4, "y": -0.1, "z": 0.03}}}},
               "action_sequences": ["pick('red cube')", "place('blue cube','front')"],
               "code": ["p = getpos('red cube')", "moveto(p)", "pick()", "q = getpos('blue cube','front')", "moveto(q)", "place()"]}}"#
        );
        let f = dir.write(&format!("task-{x}.json"), &task);
        let r = grasp(&["check", "--format", "json", &f]);
        r.expect(1, &format!("x = {x}"));
        assert_eq!(codes_of(&r), [want], "x = {x}: {}", r.stdout);
        if want == "E0211" {
            let v: Value = serde_json::from_str(r.stdout.lines().next().unwrap()).unwrap();
            let at = v["offset"].as_u64().unwrap() as usize;
            assert_eq!(&task[at..at + x.len()], x, "the span is the number");
        }
        // And `run` refuses it instead of printing a state that contradicts
        // the plan.
        grasp(&["run", &f]).expect(1, &format!("run with x = {x}"));
    }
}

/// The verification of one file has a total budget: spent, it says from
/// which step nothing is verified (exit 1), never "ok".
#[test]
fn the_verification_budget_is_for_the_whole_file() {
    let f = Path::new(ROOT).join("examples/long_horizon.grasp");
    let f = f.to_str().unwrap();
    let r = grasp(&["check", "--budget-ms", "0", "--format", "json", f]);
    r.expect(1, "a spent budget");
    let lines: Vec<Value> = r
        .stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 1, "{}", r.stdout);
    assert_eq!(lines[0]["code"], "U0001");
    assert!(
        lines[0]["message"]
            .as_str()
            .unwrap()
            .contains("not verified from step 1 on: the verification budget"),
        "{}",
        lines[0]
    );
    grasp(&["check", f]).expect(0, "the default budget");
}

/// Files that used to check "ok" in silence: nothing to check is a warning,
/// and a scene is checked without a plan.
#[test]
fn nothing_to_check_warns_and_a_scene_alone_is_checked() {
    let dir = TempDir::new("cli", "silent");
    let cases: &[(&str, &str, i32, &[&str])] = &[
        ("use.grasp", "use std::tabletop\n", 0, &["W0203"]),
        ("plan.grasp", "use std::tabletop\nplan {}\n", 0, &["W0203"]),
        ("demo.grasp", "use std::video2demo\ndemo { t 1 { } }\n", 0, &["W0203"]),
        (
            "empty.json",
            r#"{"id": "e", "object_list": [], "positions": {}, "action_sequences": [], "code": []}"#,
            0,
            &["W0203"],
        ),
        ("code_only.json", r#"{"code": []}"#, 0, &["W0103", "W0203"]),
        (
            "same_place.grasp",
            "use std::tabletop\nscene {\n  a: cube { at: (0.4, 0, 0.03) }\n  b: cube { at: (0.4, 0, 0.03) }\n}\n",
            1,
            &["W0203", "E0402"],
        ),
        (
            "floating.grasp",
            "use std::tabletop\nscene {\n  a: cube { at: (0.4, 0, 5) }\n  b: cube { at: (0.4, 0.2, -1) }\n}\n",
            1,
            &["W0203", "E0405", "E0405"],
        ),
        (
            "interior.grasp",
            "use std::tabletop\nscene {\n  b: box { at: (0.4, 0, 0.06), interior: (0.3, 0.1, 0.1) }\n}\n",
            1,
            &["E0211"],
        ),
    ];
    for (name, text, code, want) in cases {
        let f = dir.write(name, text);
        let r = grasp(&["check", "--format", "json", &f]);
        r.expect(*code, name);
        assert_eq!(codes_of(&r), *want, "{name}: {}", r.stdout);
    }
}

/// `run --unchecked` on a program that ends where its plan does not is a
/// finding (exit 1), not a clean run.
#[test]
fn a_run_that_misses_its_plan_is_not_a_success() {
    let f = Path::new(ROOT).join("examples/errors/wrong_placement.grasp");
    let r = grasp(&[
        "run",
        "--unchecked",
        "--format",
        "json",
        f.to_str().unwrap(),
    ]);
    r.expect(1, "run --unchecked wrong_placement");
    assert!(
        r.stdout.contains("\"code\":\"E0502\"")
            && r.stdout
                .contains("step 2: after its code `left(a, b)` does not hold"),
        "{}",
        r.stdout
    );
    // A program that does what its plan says still runs cleanly.
    let ok = Path::new(ROOT).join("examples/blocks.grasp");
    grasp(&["run", ok.to_str().unwrap()]).expect(0, "run blocks");
}

/// What an import assumed is said where the input still shows it: `grasp
/// import` prints the program on stdout and the importer's warnings (here a
/// gap in a Demo2Code trace's state numbering) on stderr.
#[test]
fn import_says_what_it_assumed() {
    let dir = TempDir::new("cli", "import-warns");
    let f = dir.write(
        "gap.txt",
        "State 1:\nis_empty(`hand_1`)\n\nState 3:\nis_in_hand(`sponge_1`)\n",
    );
    let r = grasp(&["import", &f]);
    r.expect(0, "import a trace with a gap");
    assert!(r.stdout.starts_with("use std::video2demo"), "{}", r.stdout);
    assert!(
        r.stderr.contains("E0210")
            && r.stderr
                .contains("state 3 follows state 1: state 2 is missing"),
        "{}",
        r.stderr
    );
}

/// The command line opens libz3 at its first query (compiler/verify's
/// `libz3`): where it cannot, what needs the solver is U0001 with the
/// reason and how to fix it, never `ok`; what is proved without the solver
/// (here by construction) still verifies.
#[test]
fn without_libz3_what_needs_the_solver_is_not_verified() {
    let missing = "/nonexistent/grasp-test/libz3.so";
    let run = |file: &str| {
        let mut c = command(&["check", "--format", "json", file]);
        c.env("GRASP_LIBZ3", missing);
        run_cmd(
            c,
            DEFAULT_LIMIT,
            &format!("GRASP_LIBZ3={missing} grasp check {file}"),
        )
    };

    let r = run("examples/blocks.grasp");
    assert_no_panic(&r, "blocks.grasp without libz3");
    assert_eq!(r.code, Some(0), "{}\n{}", r.stdout, r.stderr);

    // Its W0501 holds in the file's own scene and fails in another
    // configuration: only the solver finds that one.
    let r = run("examples/errors/fragile.grasp");
    assert_no_panic(&r, "fragile.grasp without libz3");
    assert_eq!(r.code, Some(1), "{}\n{}", r.stdout, r.stderr);
    let diags: Vec<Value> = r
        .stdout
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    assert!(!diags.is_empty(), "{}", r.stdout);
    for d in &diags {
        assert_eq!(d["code"], "U0001", "{d}");
        let help = d["help"].as_str().unwrap_or_default();
        assert!(
            help.contains("z3 could not be loaded") && help.contains(missing),
            "{help}"
        );
        assert!(
            help.contains("GRASP_LIBZ3") && !help.contains("--timeout-ms"),
            "{help}"
        );
    }
}
