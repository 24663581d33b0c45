//! A seeded, deterministic mutation fuzzer over every kind of input grasp
//! reads: the bundled examples and error examples, a generated benchmark
//! suite, and — when `../shared/corpus` is there — real files of the source
//! projects. Each input is mutated (bytes flipped, cut short, lines dropped,
//! doubled or swapped, numbers made huge or not numbers at all, typographic
//! quotes, invisible and line-breaking characters, CR line ends, deep
//! nesting, tokens moved around, lines pushed past column 65 535) and then imported, checked (verified for a
//! share of them, within a small budget), run in the symbolic executor,
//! formatted and rendered both ways. It asserts what must hold for *any*
//! input:
//! - nothing panics (in the compiler, the executor, the formatter or either
//!   renderer);
//! - every diagnostic's span and label spans lie inside its file, on
//!   character boundaries;
//! - a grasp source that parses round-trips through the formatter with the
//!   same diagnostic codes, and an imported input becomes a grasp program
//!   with the same verdict (an error, or none);
//! - no input hangs (a generous guard, not a speed claim: the slowest input
//!   is printed).
//!
//! The inputs and mutations depend on the seed only (`GRASP_FUZZ_SEED`,
//! `GRASP_FUZZ_N` to run more). A failure prints the mutated input's seed
//! and writes the input to the temp directory, so it can be replayed.
#![cfg(test)]

mod common;
use common::{files_under, has_extension};
use grasp_compiler::diagnostic::{render_human, to_json, Diagnostic};
use grasp_compiler::import::detect;
use grasp_compiler::{InputFormat, Session};
use grasp_verify::solver::SolverOptions;
use grasp_verify::{Compile, CompileOptions};
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A run longer than this is a hang, whatever the machine.
const HANG: Duration = Duration::from_secs(60);

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every input file under `dir` (`.grasp`, `.json`, `.txt`, `.yaml`),
/// sorted.
fn inputs(dir: &Path) -> Vec<PathBuf> {
    files_under(dir, |p| has_extension(p, &["grasp", "json", "txt", "yaml"]))
}

/// The seed inputs: (name, bytes), in a fixed order.
fn seeds(tmp: &Path) -> Vec<(String, Vec<u8>)> {
    let mut paths = Vec::new();
    paths.extend(inputs(&root().join("examples")));
    paths.extend(inputs(&root().join("tests/near_miss")));
    // A small generated suite: tasks and their mutants in LongVIL's schema.
    let suite = tmp.join("suite");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_grasp"))
        .args([
            "bench-suite",
            "generate",
            "--seed",
            "11",
            "--per-level",
            "2",
        ])
        .arg(&suite)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "bench-suite generate failed");
    paths.extend(inputs(&suite));
    let corpus = root().join("../shared/corpus");
    if corpus.is_dir() {
        let c = inputs(&corpus);
        // Every input format the corpus has, a bounded sample of each.
        let mut by_dir: BTreeMap<String, usize> = BTreeMap::new();
        for p in c {
            let key = p
                .parent()
                .map(|d| d.display().to_string())
                .unwrap_or_default();
            let n = by_dir.entry(key).or_default();
            if *n < 3 {
                *n += 1;
                paths.push(p);
            }
        }
    } else {
        println!(
            "note: ../shared/corpus is absent; fuzzing the examples and a generated suite only"
        );
    }
    paths
        .into_iter()
        .filter_map(|p| {
            let bytes = std::fs::read(&p).ok()?;
            // Huge inputs would only slow the campaign; their size limits
            // have their own tests.
            (bytes.len() <= 64 * 1024).then(|| (p.display().to_string(), bytes))
        })
        .collect()
}

const NUMBERS: &[&str] = &[
    "1e308",
    "-1e308",
    "1e17",
    "1000",
    "-1",
    "0",
    "-0",
    "NaN",
    "Infinity",
    "99999999999999999999999",
    "1e-400",
    "0.1",
    "5",
];
const TRICKS: &[&str] = &[
    "\u{2019}",
    "\u{2018}",
    "\u{201c}",
    "\u{feff}",
    "\u{200b}",
    "\u{202e}",
    "\u{0}",
    "\r",
    "\r\n",
    "\u{2028}",
    "\u{a0}",
    "é",
    "😀",
    "```python\n",
    "<begin_code>",
    "\\",
    "\"",
    "'",
    "{",
    "}",
    "(",
    ")",
    "[",
    "]",
    ",",
    ":",
    "//",
    "#",
];

fn char_boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// One mutation of `text`.
fn mutate(rng: &mut Rng, text: &str) -> String {
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    match rng.below(12) {
        // A line pushed past column 65 535 (minified model output).
        11 => {
            let i = char_boundary(text, rng.below(text.len() + 1));
            format!("{}{}{}", &text[..i], " ".repeat(66_000), &text[i..])
        }
        // A byte flipped (kept valid UTF-8: the bytes go through lossily).
        0 => {
            let mut b = text.as_bytes().to_vec();
            if !b.is_empty() {
                let i = rng.below(b.len());
                b[i] = (rng.next() & 0x7f) as u8;
            }
            String::from_utf8_lossy(&b).into_owned()
        }
        // Cut short.
        1 => text[..char_boundary(text, rng.below(text.len() + 1))].to_string(),
        // A line dropped, doubled or two swapped.
        2..=4 if !lines.is_empty() => {
            let mut l: Vec<&str> = lines.clone();
            let i = rng.below(l.len());
            match rng.below(3) {
                0 => {
                    l.remove(i);
                }
                1 => l.insert(i, lines[i]),
                _ => {
                    let j = rng.below(l.len());
                    l.swap(i, j);
                }
            }
            l.concat()
        }
        // A number replaced.
        5 => {
            let starts: Vec<usize> = text
                .char_indices()
                .filter(|(i, c)| {
                    c.is_ascii_digit()
                        && !text[..*i]
                            .chars()
                            .next_back()
                            .is_some_and(|p| p.is_ascii_alphanumeric() || p == '.')
                })
                .map(|(i, _)| i)
                .collect();
            if starts.is_empty() {
                return text.to_string();
            }
            let a = starts[rng.below(starts.len())];
            let len = text[a..]
                .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                .unwrap_or(text.len() - a);
            format!(
                "{}{}{}",
                &text[..a],
                NUMBERS[rng.below(NUMBERS.len())],
                &text[a + len..]
            )
        }
        // A typographic quote, an invisible or line-breaking character, a
        // fence or a bracket inserted.
        6..=7 => {
            let i = char_boundary(text, rng.below(text.len() + 1));
            format!(
                "{}{}{}",
                &text[..i],
                TRICKS[rng.below(TRICKS.len())],
                &text[i..]
            )
        }
        // CR line ends, or CR only.
        8 => {
            if rng.below(2) == 0 {
                text.replace('\n', "\r\n")
            } else {
                text.replace('\n', "\r")
            }
        }
        // Deep nesting.
        9 => {
            let i = char_boundary(text, rng.below(text.len() + 1));
            let (open, close) = [("(", ")"), ("[", "]"), ("{", "}")][rng.below(3)];
            let n = 50 + rng.below(400);
            format!(
                "{}{}{}{}",
                &text[..i],
                open.repeat(n),
                close.repeat(n / 2),
                &text[i..]
            )
        }
        // A token moved: a word of the file copied over another.
        _ => {
            let words: Vec<(usize, &str)> = text
                .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .filter(|w| !w.is_empty())
                .map(|w| (w.as_ptr() as usize - text.as_ptr() as usize, w))
                .collect();
            if words.len() < 2 {
                return text.to_string();
            }
            let (at, old) = words[rng.below(words.len())];
            let (_, new) = words[rng.below(words.len())];
            format!("{}{}{}", &text[..at], new, &text[at + old.len()..])
        }
    }
}

/// Everything wrong with one input, in words (empty when it holds up).
fn check_one(name: &str, text: &str, verify: bool) -> Vec<String> {
    let mut problems = Vec::new();
    let format = detect(name, text).unwrap_or(if name.ends_with(".grasp") {
        InputFormat::Grasp
    } else {
        InputFormat::LongVil
    });
    let result = catch_unwind(AssertUnwindSafe(|| {
        let mut s = Session::new();
        let f = s.add_file(name.to_string(), text.to_string());
        let parsed = s.parse(f, format);
        let clean_parse = !parsed.has_errors();
        let file = parsed.file.clone();
        let comments = parsed.comments.clone();
        let opts = CompileOptions {
            verify,
            strict: false,
            solver: SolverOptions {
                timeout_ms: 500,
                budget_ms: 2000,
                ..SolverOptions::default()
            },
        };
        let out = s.compile_parsed(parsed, opts);
        let len = text.len();
        let inside = |sp: grasp_compiler::source::Span| {
            let r = sp.range();
            sp.file != f
                || (r.start <= r.end
                    && r.end <= len
                    && text.is_char_boundary(r.start)
                    && text.is_char_boundary(r.end))
        };
        for d in &out.diagnostics {
            if !inside(d.span) || d.labels.iter().any(|l| !inside(l.span)) {
                problems.push(format!(
                    "{}: span {:?} (labels {:?}) outside the file of {len} bytes",
                    d.code.as_str(),
                    d.span.range(),
                    d.labels.iter().map(|l| l.span.range()).collect::<Vec<_>>()
                ));
            }
        }
        let _ = render_human(&s.sources, &out.diagnostics, false, 100);
        for d in &out.diagnostics {
            let _ = to_json(&s.sources, d);
        }
        if !out.has_errors() {
            if let Ok(trace) = grasp_runtime::exec::run(&out.program) {
                let _ = grasp_runtime::exec::final_state_json(&out.program, &trace.final_world);
            }
        }
        // The import's round trip: the grasp program an input becomes
        // (`grasp import`) has the input's verdict.
        if format != InputFormat::Grasp && clean_parse {
            let printed = grasp_compiler::fmt::format_file(&file, &comments);
            let errors = |d: &[Diagnostic]| {
                let mut c: Vec<&str> = d
                    .iter()
                    .filter(|d| d.is_error())
                    .map(|d| d.code.as_str())
                    .collect();
                c.sort_unstable();
                c.dedup();
                c
            };
            let mut s2 = Session::new();
            let g = s2.add_file(format!("{name}.grasp"), printed.clone());
            let before = s.check_parsed(s.parse(f, format));
            let after = s2.check_parsed(s2.parse(g, InputFormat::Grasp));
            // The verdict: an input with an error imports as a program with
            // an error, and a clean one as a program with the same errors
            // (none). (The codes of a broken input may differ: its program
            // is what could be read of it.)
            let (b, a) = (errors(&before.diagnostics), errors(&after.diagnostics));
            if b.is_empty() != a.is_empty() || (b.is_empty() && b != a) {
                problems.push(format!(
                    "import changes the verdict: {b:?} before, {a:?} after; imported:\n{printed}"
                ));
            }
        }
        // The formatter's round trip: the same codes before and after.
        if format == InputFormat::Grasp && clean_parse {
            let printed = grasp_compiler::fmt::format_file_with_source(&file, &comments, text);
            let codes = |d: &[Diagnostic]| {
                let mut c: Vec<&str> = d.iter().map(|d| d.code.as_str()).collect();
                c.sort_unstable();
                c
            };
            let mut s2 = Session::new();
            let g = s2.add_file(name.to_string(), printed.clone());
            let before = s.check_parsed(s.parse(f, format));
            let after = s2.check_parsed(s2.parse(g, InputFormat::Grasp));
            if codes(&before.diagnostics) != codes(&after.diagnostics) {
                problems.push(format!(
                    "fmt changes the codes: {:?} before, {:?} after; printed:\n{printed}",
                    codes(&before.diagnostics),
                    codes(&after.diagnostics)
                ));
            }
        }
        problems
    }));
    match result {
        Ok(p) => p,
        Err(e) => {
            let msg = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            vec![format!("panic: {msg}")]
        }
    }
}

/// One input through the command line, as raw bytes (not UTF-8 after a
/// byte flip): `grasp check` in both renderers must not panic, and every
/// JSON diagnostic must lie inside the file.
fn check_cli(path: &Path, len: usize) -> Vec<String> {
    let mut problems = Vec::new();
    for json in [false, true] {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_grasp"));
        cmd.args(["check", "--no-verify"]);
        if json {
            cmd.args(["--format", "json"]);
        }
        let out = cmd
            .arg(path)
            .stdin(std::process::Stdio::null())
            .output()
            .unwrap();
        if !matches!(out.status.code(), Some(0..=2)) {
            problems.push(format!(
                "grasp check{} exited {:?}: {}",
                if json { " --format json" } else { "" },
                out.status.code(),
                String::from_utf8_lossy(&out.stderr)
                    .lines()
                    .take(3)
                    .collect::<Vec<_>>()
                    .join(" / ")
            ));
        }
        if json {
            for line in String::from_utf8_lossy(&out.stdout).lines() {
                let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else {
                    problems.push(format!("not a JSON line: {line}"));
                    continue;
                };
                let same_file = v["file"].as_str() == Some(&*path.display().to_string());
                let end = v["offset"].as_u64().unwrap_or(0) + v["length"].as_u64().unwrap_or(0);
                if same_file && end as usize > len {
                    problems.push(format!(
                        "{}: span ends at {end}, the file has {len} bytes",
                        v["code"]
                    ));
                }
            }
        }
    }
    problems
}

#[test]
fn no_input_crashes_hangs_or_points_outside_its_file() {
    let seed: u64 = std::env::var("GRASP_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20261218);
    let n: usize = std::env::var("GRASP_FUZZ_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20_000);
    let tmp = std::env::temp_dir().join(format!("grasp-fuzz-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let inputs = seeds(&tmp);
    assert!(inputs.len() >= 50, "only {} seed inputs", inputs.len());
    // Panics are caught and reported as findings; keep their messages off
    // the test output.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut failures = Vec::new();
    let mut per_format: BTreeMap<&'static str, usize> = BTreeMap::new();
    let mut slowest = (Duration::ZERO, String::new());
    let started = Instant::now();
    for i in 0..n {
        let mut rng = Rng(seed ^ (i as u64).wrapping_mul(0x2545_F491_4F6C_DD1D));
        let (name, bytes) = &inputs[rng.below(inputs.len())];
        let mut text = String::from_utf8_lossy(bytes).into_owned();
        for _ in 0..1 + rng.below(3) {
            text = mutate(&mut rng, &text);
        }
        let kind = match detect(name, &text) {
            Some(f) => grasp_compiler::import::format_name(f, &text),
            None => "other",
        };
        *per_format.entry(kind).or_default() += 1;
        // Verifying is the slow part: every fourth input.
        let t = Instant::now();
        let problems = check_one(name, &text, i % 4 == 0);
        let took = t.elapsed();
        if took > slowest.0 {
            slowest = (took, format!("input {i} (from {name})"));
        }
        if took > HANG {
            failures.push(format!("input {i} (from {name}): took {took:?}"));
        }
        // Every 40th input also through the command line, as raw bytes
        // with one byte flipped (often not UTF-8 any more).
        let mut problems = problems;
        if i % 40 == 0 {
            let mut raw = text.clone().into_bytes();
            if !raw.is_empty() {
                let k = rng.below(raw.len());
                raw[k] = (rng.next() & 0xff) as u8;
            }
            let ext = Path::new(name)
                .extension()
                .map(|e| e.to_string_lossy().into_owned())
                .unwrap_or_default();
            let file = tmp.join(format!("cli-input.{ext}"));
            std::fs::write(&file, &raw).unwrap();
            problems.extend(check_cli(&file, raw.len()));
            if !problems.is_empty() {
                text = String::from_utf8_lossy(&raw).into_owned();
            }
        }
        for p in problems {
            let file = tmp.join(format!(
                "fuzz-{i}-{}",
                Path::new(name)
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default()
            ));
            let _ = std::fs::write(&file, &text);
            failures.push(format!(
                "input {i} (from {name}, saved as {}): {p}",
                file.display()
            ));
        }
    }
    std::panic::set_hook(hook);
    println!(
        "fuzz: {n} inputs from {} seeds (seed {seed}) in {:.1?}; per format: {per_format:?}; slowest {:.2?} ({})",
        inputs.len(),
        started.elapsed(),
        slowest.0,
        slowest.1
    );
    if failures.is_empty() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    assert!(
        failures.is_empty(),
        "{} findings:\n{}",
        failures.len(),
        failures
            .iter()
            .take(40)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
}
