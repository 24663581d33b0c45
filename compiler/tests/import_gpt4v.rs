#![cfg(test)]
//! The GPT-4V task importer on the real sample and the prompt's few-shot
//! examples (read from the shared corpus at test time, skipped when absent),
//! on one synthetic input per tolerated JSON deviation (with exact spans),
//! on broken input, and under random inputs.

mod common;
use common::*;
use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::{Diagnostic, Severity};
use grasp_compiler::driver::Session;
use grasp_compiler::fmt::format_file;
use grasp_compiler::import::gpt4v::{import_gpt4v, looks_like_gpt4v};
use grasp_compiler::import::json::{self, JsonOptions, JsonValue};
use grasp_compiler::source::{FileId, Span};
use grasp_compiler::syntax::ast::{Item, PlanStep, SceneEntry};
use grasp_compiler::syntax::Parsed;
use proptest::prelude::*;
use std::ops::Range;

const CORPUS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../shared/corpus/gpt4v-robotics"
);

/// A corpus file, or `None` (with a message) when the shared corpus is not
/// there.
fn corpus(rel: &str) -> Option<String> {
    let path = format!("{CORPUS}/{rel}");
    match std::fs::read_to_string(&path) {
        Ok(t) => Some(t),
        Err(e) => {
            println!("skipping: the GPT-4V corpus file is not available at {path} ({e})");
            None
        }
    }
}

const SAMPLE: &str = "output/sample_high-level_tasks.json";
const EXAMPLES: &str = "vlm/high_level_planning/prompt/examples.txt";

fn import(text: &str) -> Parsed {
    import_gpt4v(FileId(0), text)
}

// ------------------------------------------------------------------ spans

fn value_spans(v: &JsonValue, out: &mut Vec<Span>) {
    out.push(v.span);
    if let Some(s) = v.as_string() {
        out.extend([s.content_span(), s.source_span(0..s.value.len())]);
    }
    for x in v.as_array().unwrap_or(&[]) {
        value_spans(x, out);
    }
    for (k, x) in v.as_object().unwrap_or(&[]) {
        out.extend([k.span, k.content_span(), k.source_span(0..k.value.len())]);
        value_spans(x, out);
    }
}

// ------------------------------------------------------------------ rendering

/// Code, severity, message and the underlined text of every diagnostic.
fn render_diagnostics(text: &str, ds: &[Diagnostic]) -> String {
    let mut out = String::new();
    for d in ds {
        out.push_str(&format!(
            "{} {} {}\n    at {}..{} {:?}\n",
            d.code.as_str(),
            d.severity.as_str(),
            d.message,
            d.span.start,
            d.span.end,
            &text[d.span.range()]
        ));
    }
    out
}

/// The diagnostics and the imported program.
fn report(text: &str, p: &Parsed) -> String {
    format!(
        "{}--- program\n{}",
        render_diagnostics(text, &p.diagnostics),
        format_file(&p.file, &p.comments)
    )
}

/// (code, severity, message, underlined text) of every diagnostic.
fn diags(text: &str) -> Vec<(Code, Severity, String, String)> {
    let p = import(text);
    check_spans(text, &p).unwrap();
    p.diagnostics
        .iter()
        .map(|d| {
            (
                d.code,
                d.severity,
                d.message.clone(),
                text[d.span.range()].to_string(),
            )
        })
        .collect()
}

fn warnings(text: &str) -> Vec<(String, String)> {
    diags(text)
        .into_iter()
        .filter(|d| d.1 == Severity::Warning)
        .map(|d| (d.2, d.3))
        .collect()
}

fn errors(text: &str) -> Vec<(Code, String, String)> {
    diags(text)
        .into_iter()
        .filter(|d| d.1 == Severity::Error)
        .map(|d| (d.0, d.2, d.3))
        .collect()
}

fn plan_of(p: &Parsed) -> Vec<String> {
    let Some(Item::Plan(plan)) = p.file.items.iter().find(|i| matches!(i, Item::Plan(_))) else {
        return Vec::new();
    };
    plan.steps.iter().map(step_text).collect()
}

fn step_text(s: &PlanStep) -> String {
    let args: Vec<&str> = s.args.iter().map(|a| a.value.as_str()).collect();
    format!("{}: {} {}", s.number.value, s.action.name, args.join(" "))
}

fn plan_steps(p: &Parsed) -> &[PlanStep] {
    match p.file.items.iter().find(|i| matches!(i, Item::Plan(_))) {
        Some(Item::Plan(plan)) => &plan.steps,
        _ => &[],
    }
}

/// The bodies of the ```` ```python ```` blocks of a prompt file.
fn fenced_blocks(text: &str) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(i) = text[from..].find("```python\n") {
        let start = from + i + "```python\n".len();
        let Some(j) = text[start..].find("```") else {
            break;
        };
        out.push(start..start + j);
        from = start + j + 3;
    }
    out
}

/// A small valid task around a `task_sequence` and an objects list.
fn task(sequence: &str, objects: &str) -> String {
    format!(
        "{{\"task_cohesion\": {{\"task_sequence\": [{sequence}], \"step_instructions\": []}},\n \"environment_before\": {{\"objects\": [{objects}], \"object_properties\": {{}}}}}}"
    )
}

// ------------------------------------------------------------------ the corpus

#[test]
fn imports_the_corpus_sample() {
    let Some(text) = corpus(SAMPLE) else { return };
    assert!(looks_like_gpt4v(&text));
    let p = import(&text);
    check_spans(&text, &p).unwrap();
    // The sample is strict JSON: nothing to tolerate, nothing unsupported.
    assert!(p.diagnostics.is_empty(), "{:#?}", p.diagnostics);
    assert_eq!(plan_of(&p), ["1: pick can", "2: place can on_top_of tray"]);
    let steps = plan_steps(&p);
    assert_eq!(&text[steps[0].span.range()], "Grab(<can>)");
    assert_eq!(&text[steps[0].args[0].span.range()], "can");
    assert_eq!(&text[steps[1].span.range()], "Put(<can>, <tray>)");
    assert_eq!(&text[steps[1].action.span.range()], "Put");
    assert_eq!(&text[steps[1].args[1].span.range()], "Put");
    assert_eq!(&text[steps[1].args[2].span.range()], "tray");
    insta::assert_snapshot!("sample", report(&text, &p));
}

/// The imported sample through the checker: what is left are the kinds
/// `std::tabletop` does not declare (the format names household objects).
#[test]
fn the_imported_sample_checks_but_for_its_kinds() {
    let Some(text) = corpus(SAMPLE) else { return };
    let mut session = Session::new();
    let file = session.add_file("sample.json", text.clone());
    let out = session.check_parsed(import_gpt4v(file, &text));
    let got: Vec<(&str, &str)> = out
        .diagnostics
        .iter()
        .map(|d| (d.code.as_str(), &text[d.span.range()]))
        .collect();
    println!("{got:#?}");
    assert!(
        out.diagnostics
            .iter()
            .all(|d| d.code == Code::UnknownKind || !d.is_error()),
        "{:#?}",
        out.diagnostics
    );
}

#[test]
fn imports_the_prompt_examples() {
    let Some(text) = corpus(EXAMPLES) else { return };
    let blocks = fenced_blocks(&text);
    assert_eq!(blocks.len(), 4);
    let mut snap = String::new();
    let mut plans = Vec::new();
    for (i, b) in blocks.iter().enumerate() {
        let block = &text[b.clone()];
        assert!(looks_like_gpt4v(block));
        let p = import(block);
        check_spans(block, &p).unwrap();
        // Every deviation is recovered: warnings, and E0114 only for
        // functions without a counterpart.
        for d in &p.diagnostics {
            assert!(
                !d.is_error() || d.code == Code::BadAction,
                "example {}: {d:#?}",
                i + 1
            );
        }
        snap.push_str(&format!("=== example {}\n{}\n", i + 1, report(block, &p)));
        plans.push(plan_of(&p));
    }
    assert_eq!(plans[0], ["1: pick cup"]);
    assert_eq!(
        plans[1],
        ["1: pick cup", "2: place cup on_top_of office_table"]
    );
    assert_eq!(plans[2], ["1: pick cup", "2: place cup on_top_of tray"]);
    assert_eq!(plans[3], ["1: pick cup"]);
    insta::assert_snapshot!("prompt_examples", snap);
}

/// Exactly which deviations the corpus has: the few-shot examples start
/// with a key that lacks its opening quote, miss commas between list
/// elements, and leave trailing commas; the properties have a typo. There
/// are no comments, single quotes or unquoted keys elsewhere.
#[test]
fn the_deviations_in_the_corpus() {
    let Some(text) = corpus(EXAMPLES) else { return };
    let mut kinds: Vec<String> = Vec::new();
    for b in fenced_blocks(&text) {
        for (m, _) in warnings(&text[b]) {
            let kind = if m.contains("has no opening") {
                "key without its opening quote"
            } else if m.starts_with("missing `,`") {
                "missing comma"
            } else if m.starts_with("trailing comma") {
                "trailing comma"
            } else if m.starts_with("unknown object property") {
                "unknown property"
            } else {
                panic!("unexpected warning: {m}")
            };
            if !kinds.iter().any(|k| k == kind) {
                kinds.push(kind.to_string());
            }
        }
    }
    kinds.sort();
    assert_eq!(
        kinds,
        [
            "key without its opening quote",
            "missing comma",
            "trailing comma",
            "unknown property"
        ]
    );
}

#[test]
fn reads_a_reply_with_prose_around_a_fenced_block() {
    let Some(text) = corpus(EXAMPLES) else { return };
    assert!(looks_like_gpt4v(&text));
    let p = import(&text);
    check_spans(&text, &p).unwrap();
    // The first fenced block: example 1, spans into the whole file.
    let first = fenced_blocks(&text)[0].clone();
    let alone = import(&text[first.clone()]);
    assert_eq!(plan_of(&p), plan_of(&alone));
    assert_eq!(format_file(&p.file, &[]), format_file(&alone.file, &[]));
    let ds = &p.diagnostics;
    assert_eq!(&text[ds[0].span.range()], "```python");
    assert_eq!(ds[0].severity, Severity::Warning);
    assert_eq!(ds.len(), alone.diagnostics.len() + 1);
    for (d, a) in ds[1..].iter().zip(&alone.diagnostics) {
        assert_eq!(d.span.start as usize, a.span.start as usize + first.start);
        assert_eq!(d.message, a.message);
    }
}

// ------------------------------------------------------------------ one deviation each

const CLEAN: &str = r#"{"task_cohesion": {"task_sequence": ["Grab(<can>)", "Put(<can>, <tray>)"]}, "environment_before": {"objects": ["<can>", "<tray>"]}}"#;

fn clean_program() -> String {
    let p = import(CLEAN);
    assert!(p.diagnostics.is_empty(), "{:#?}", p.diagnostics);
    format_file(&p.file, &[])
}

/// `text` imports to the clean program with exactly these warnings
/// (message, underlined text) and no error.
#[track_caller]
fn recovers(text: &str, expected: &[(&str, &str)]) -> Parsed {
    let p = import(text);
    check_spans(text, &p).unwrap();
    let got: Vec<(String, String)> = p
        .diagnostics
        .iter()
        .map(|d| {
            assert_eq!(
                (d.code, d.severity),
                (Code::Normalised, Severity::Warning),
                "{d:#?}"
            );
            (d.message.clone(), text[d.span.range()].to_string())
        })
        .collect();
    let want: Vec<(String, String)> = expected
        .iter()
        .map(|(m, u)| (m.to_string(), u.to_string()))
        .collect();
    assert_eq!(got, want, "{text}");
    assert_eq!(format_file(&p.file, &[]), clean_program(), "{text}");
    p
}

#[test]
fn unquoted_keys() {
    let text = r#"{task_cohesion: {task_sequence: ["Grab(<can>)", "Put(<can>, <tray>)"]}, environment_before: {objects: ["<can>", "<tray>"]}}"#;
    let p = recovers(
        text,
        &[
            (
                "unquoted key `task_cohesion` read as a string",
                "task_cohesion",
            ),
            (
                "unquoted key `task_sequence` read as a string",
                "task_sequence",
            ),
            (
                "unquoted key `environment_before` read as a string",
                "environment_before",
            ),
            ("unquoted key `objects` read as a string", "objects"),
        ],
    );
    assert_eq!(p.diagnostics[0].span.start, 1);
    assert_eq!(
        p.diagnostics[0].primary_label.as_deref(),
        Some("read as \"task_cohesion\"")
    );
}

#[test]
fn key_missing_its_opening_quote() {
    // As in every few-shot example of the prompt.
    let text = r#"{task_cohesion": {"task_sequence": ["Grab(<can>)", "Put(<can>, <tray>)"]}, "environment_before": {"objects": ["<can>", "<tray>"]}}"#;
    let p = recovers(
        text,
        &[(
            "key `task_cohesion\"` has no opening `\"`: read as the string \"task_cohesion\"",
            "task_cohesion\"",
        )],
    );
    assert_eq!(p.diagnostics[0].span.range(), 1..15);
}

#[test]
fn single_quotes() {
    let text = r#"{'task_cohesion': {"task_sequence": ['Grab(<can>)', 'Put(<can>, <tray>)']}, "environment_before": {"objects": ['<can>', "<tray>"]}}"#;
    let p = recovers(
        text,
        &[
            (
                "single-quoted string `'task_cohesion'` read as a string",
                "'task_cohesion'",
            ),
            (
                "single-quoted string `'Grab(<can>)'` read as a string",
                "'Grab(<can>)'",
            ),
            (
                "single-quoted string `'Put(<can>, <tray>)'` read as a string",
                "'Put(<can>, <tray>)'",
            ),
            ("single-quoted string `'<can>'` read as a string", "'<can>'"),
        ],
    );
    // Names inside single-quoted strings span exactly.
    let steps = plan_steps(&p);
    assert_eq!(&text[steps[1].args[2].span.range()], "tray");
    assert_eq!(&text[steps[1].span.range()], "Put(<can>, <tray>)");
    // `"` inside single quotes, `\'` inside both.
    let text = task(
        r#"'MoveHand("near the can\'s top")', "Grab(<can\'s lid>)""#,
        r#""<can's lid>""#,
    );
    let p = import(&text);
    check_spans(&text, &p).unwrap();
    let w: Vec<(String, String)> = p
        .diagnostics
        .iter()
        .map(|d| (d.message.clone(), text[d.span.range()].to_string()))
        .collect();
    assert_eq!(
        w,
        [
            (
                "single-quoted string `'MoveHand(\"near the can's top\")'` read as a string"
                    .to_string(),
                r#"'MoveHand("near the can\'s top")'"#.to_string()
            ),
            (
                "`\\'` is not a JSON escape: read as `'`".to_string(),
                r"\'".to_string()
            ),
        ]
    );
    let steps = plan_steps(&p);
    assert_eq!(step_text(&steps[0]), "1: pick can's lid");
    assert_eq!(&text[steps[0].args[0].span.range()], r"can\'s lid");
}

#[test]
fn trailing_commas() {
    let text = r#"{"task_cohesion": {"task_sequence": ["Grab(<can>)", "Put(<can>, <tray>)",],}, "environment_before": {"objects": ["<can>", "<tray>", ],},}"#;
    let p = recovers(
        text,
        &[
            ("trailing comma before `]`", ","),
            ("trailing comma before `}`", ","),
            ("trailing comma before `]`", ","),
            ("trailing comma before `}`", ","),
            ("trailing comma before `}`", ","),
        ],
    );
    let at: Vec<usize> = p
        .diagnostics
        .iter()
        .map(|d| d.span.start as usize)
        .collect();
    assert_eq!(at, [72, 74, 130, 133, 135]);
}

#[test]
fn comments() {
    let text = "// a GPT-4V reply\n{\"task_cohesion\": {\"task_sequence\": [\"Grab(<can>)\", # grab it, then\n \"Put(<can>, <tray>)\" /* put it, on the tray */]},\n \"environment_before\": {\"objects\": [\"<can>\", \"<tray>\", // a list, with a trailing comma\n]}}\n# the end\n";
    let p = recovers(
        text,
        &[
            (
                "`//` comment ignored: JSON has no comments",
                "// a GPT-4V reply",
            ),
            (
                "`#` comment ignored: JSON has no comments",
                "# grab it, then",
            ),
            (
                "`/* */` comment ignored: JSON has no comments",
                "/* put it, on the tray */",
            ),
            ("trailing comma before `]`", ","),
            (
                "`//` comment ignored: JSON has no comments",
                "// a list, with a trailing comma",
            ),
            ("`#` comment ignored: JSON has no comments", "# the end"),
        ],
    );
    // The trailing comma is the one after "<tray>", not one in a comment.
    let comma = p.diagnostics[3].span.start as usize;
    assert_eq!(&text[comma - 8..=comma], "\"<tray>\",");
    // CRLF: the comment ends before the `\r`.
    let text = "{\"task_cohesion\": {\"task_sequence\": [\"Grab(<can>)\", \"Put(<can>, <tray>)\"]}, // note\r\n\"environment_before\": {\"objects\": [\"<can>\", \"<tray>\"]}}";
    recovers(
        text,
        &[("`//` comment ignored: JSON has no comments", "// note")],
    );
}

#[test]
fn missing_commas() {
    // Between list elements, as in the prompt's examples.
    let text = "{\"task_cohesion\": {\"task_sequence\": [\"Grab(<can>)\"\n \"Put(<can>, <tray>)\"]}, \"environment_before\": {\"objects\": [\"<can>\" \"<tray>\"]}}";
    let p = recovers(
        text,
        &[
            ("missing `,` between list elements: one is assumed", ""),
            ("missing `,` between list elements: one is assumed", ""),
        ],
    );
    // The assumed comma is right after the element before it.
    let at: Vec<usize> = p
        .diagnostics
        .iter()
        .map(|d| d.span.start as usize)
        .collect();
    assert!(text[..at[0]].ends_with("\"Grab(<can>)\""), "{at:?}");
    assert!(text[..at[1]].ends_with("\"<can>\""), "{at:?}");
    assert!(p.diagnostics.iter().all(|d| d.span.is_empty()));
    // Between object members (quoted and unquoted keys).
    let text = "{\"task_cohesion\": {\"task_sequence\": [\"Grab(<can>)\", \"Put(<can>, <tray>)\"]}\n \"environment_before\": {\"objects\": [\"<can>\", \"<tray>\"] note: null}}";
    let p = recovers(
        text,
        &[
            ("missing `,` between object members: one is assumed", ""),
            ("missing `,` between object members: one is assumed", ""),
            ("unquoted key `note` read as a string", "note"),
        ],
    );
    let first = p.diagnostics[0].span.start as usize;
    assert!(text[..first].ends_with("\"]}"), "{first}");
    assert_eq!(&text[first..first + 2], "\n ");
}

#[test]
fn missing_closing_brackets() {
    // At the end of the file: the closers are assumed after the last
    // element, in one warning that points at every opener.
    let text = r#"{"task_cohesion": {"task_sequence": ["Grab(<can>)", "Put(<can>, <tray>)"]}, "environment_before": {"objects": ["<can>", "<tray>"]"#;
    let p = recovers(
        text,
        &[(
            "the file ends before 2 objects are closed: `}}` assumed",
            "",
        )],
    );
    let d = &p.diagnostics[0];
    assert_eq!(d.span.range(), text.len()..text.len());
    let env = text.find("{\"objects\"").unwrap();
    let openers: Vec<usize> = d.labels.iter().map(|l| l.span.start as usize).collect();
    assert_eq!(openers, [env, 0]);
    // Whitespace and comments after the last element stay outside.
    let text = format!("{text}\n  // cut here\n");
    let p = import(&text);
    let ds: Vec<(String, std::ops::Range<usize>)> = p
        .diagnostics
        .iter()
        .map(|d| (d.message.clone(), d.span.range()))
        .collect();
    let after = text.find("]\n").unwrap() + 1;
    assert_eq!(after, text.len() - "\n  // cut here\n".len());
    let comment = text.find("// cut").unwrap();
    assert_eq!(
        ds,
        [
            (
                "the file ends before 2 objects are closed: `}}` assumed".to_string(),
                after..after
            ),
            (
                "`//` comment ignored: JSON has no comments".to_string(),
                comment..comment + "// cut here".len()
            ),
        ]
    );
    // One open object.
    let text = &CLEAN[..CLEAN.len() - 1];
    recovers(
        text,
        &[(
            "the file ends before this object is closed: `}` assumed",
            "",
        )],
    );
    // A `}` that closes the outer object while a list inside is open.
    let text = r#"{"task_cohesion": {"task_sequence": ["Grab(<can>)", "Put(<can>, <tray>)"}, "environment_before": {"objects": ["<can>", "<tray>"]}}"#;
    let p = recovers(
        text,
        &[(
            "`}` closes an enclosing container while this list inside it is still open: `]` assumed",
            "",
        )],
    );
    let at = p.diagnostics[0].span.start as usize;
    assert!(text[..at].ends_with("\"Put(<can>, <tray>)\""));
    assert_eq!(&text[at..=at], "}");
    // Several at once: `]]` before a `}`.
    let text = r#"{"task_cohesion": {"task_sequence": ["Grab(<can>)", ["Put(<can>, <tray>)"}, "environment_before": {"objects": ["<can>", "<tray>"]}}"#;
    let w = warnings(text);
    assert_eq!(
        w,
        [(
            "`}` closes an enclosing container while 2 lists inside it are still open: `]]` assumed".to_string(),
            String::new()
        )]
    );
}

#[test]
fn python_literals() {
    let text = task(r#""Grab(<can>)""#, r#""<can>""#).replace(
        "\"object_properties\": {}",
        "\"object_properties\": {}, \"done\": True, \"failed\": False, \"note\": None",
    );
    let w = warnings(&text);
    assert_eq!(
        w,
        [
            (
                "Python's `True` read as `true`".to_string(),
                "True".to_string()
            ),
            (
                "Python's `False` read as `false`".to_string(),
                "False".to_string()
            ),
            (
                "Python's `None` read as `null`".to_string(),
                "None".to_string()
            ),
        ]
    );
}

#[test]
fn everything_at_once() {
    let text = "```python\n{task_cohesion\": {\n  'task_sequence': [\n    \"MoveHand(\\\"near the can\\\")\"  # approach\n    \"Grab(<can>)\",\n    \"PickUp(<can>)\",\n    \"Put(<can>, <tray>)\",\n    \"Release(<can>)\",\n  ],\n},\nenvironment_before: {objects: [\"<can>\", \"<tray>\"], done: True}\n```\nThat is the plan.\n";
    let p = import(text);
    check_spans(text, &p).unwrap();
    assert!(
        p.diagnostics.iter().all(|d| !d.is_error()),
        "{:#?}",
        p.diagnostics
    );
    assert_eq!(format_file(&p.file, &[]), clean_program());
    insta::assert_snapshot!("everything_at_once", report(text, &p));
}

// ------------------------------------------------------------------ what is not recovered

#[track_caller]
fn fails(text: &str, message: &str, under: &str) {
    let p = import(text);
    check_spans(text, &p).unwrap();
    let errs: Vec<&Diagnostic> = p.diagnostics.iter().filter(|d| d.is_error()).collect();
    assert_eq!(errs.len(), 1, "{text}\n{:#?}", p.diagnostics);
    let d = errs[0];
    assert_eq!(
        (d.code, d.message.as_str(), &text[d.span.range()]),
        (Code::JsonSyntax, message, under),
        "{text}"
    );
    assert!(p.file.items.is_empty());
}

#[test]
fn syntax_errors_say_where_and_what_was_expected() {
    fails(
        r#"{"task_cohesion": {"task_sequence": ["Grab(<can>)", "Put(<ca"#,
        "unterminated string: the file ends before its closing `\"`",
        "\"",
    );
    fails(
        r#"{"task_cohesion": {"task_sequence": ["Grab(<can>)","#,
        "expected a value (an object, a list, a string, a number, `true`, `false` or `null`), found the end of the file",
        "",
    );
    fails(
        r#"{"task_cohesion": "#,
        "expected a value (an object, a list, a string, a number, `true`, `false` or `null`), found the end of the file",
        "",
    );
    fails(
        r#"{"task_cohesion" {"task_sequence": []}}"#,
        "expected `:` after the key \"task_cohesion\", found `{`",
        "{",
    );
    fails(
        r#"{"task_cohesion": {"task_sequence": [Grab(<can>)]}}"#,
        "expected a value (an object, a list, a string, a number, `true`, `false` or `null`), found `Grab`",
        "Grab",
    );
    fails(
        r#"{"a": 1 /* a comment that never ends"#,
        "unterminated comment: the file ends before its closing `*/`",
        "/*",
    );
    fails(
        "{\"a\": 'two\nlines'}",
        "a line break inside a string",
        "\n",
    );
    // A closer that closes nothing open.
    fails(
        r#"[1, 2}"#,
        "expected `,` or `]` after a list element, found `}`",
        "}",
    );
    fails(
        r#"{"a": [1, 2}}"#,
        "expected the end of the file after the JSON value, found `}`",
        "}",
    );
    fails(
        r#"{"a": 1]"#,
        "expected `,` or `}` after an object member, found `]`",
        "]",
    );
    fails(
        r#"{"a": 1} trailing words"#,
        "expected the end of the file after the JSON value, found `trailing`",
        "trailing",
    );
}

#[test]
fn truncated_input() {
    let text = corpus(SAMPLE).unwrap_or_else(|| CLEAN.to_string());
    // Every prefix: no panic, spans inside, and never silently complete:
    // either an E0110 error, or a warning for each container left open.
    for cut in 0..text.len() {
        if !text.is_char_boundary(cut) {
            continue;
        }
        let t = &text[..cut];
        let p = import(t);
        check_spans(t, &p).unwrap();
        if t.trim().is_empty() {
            assert_eq!(p.diagnostics[0].code, Code::EmptyInput);
            continue;
        }
        let syntax_error = p
            .diagnostics
            .iter()
            .any(|d| d.code == Code::JsonSyntax && d.is_error());
        let closers = p
            .diagnostics
            .iter()
            .any(|d| d.message.starts_with("the file ends before"));
        assert!(syntax_error || closers, "{cut}: {:#?}", p.diagnostics);
        if syntax_error {
            assert!(p.file.items.is_empty());
        }
    }
    // Cuts inside a string, after a key, after a comma: errors.
    let at = text.find("Put(").unwrap();
    let errs = errors(&text[..at]);
    assert_eq!(errs.len(), 1, "{errs:#?}");
    assert!(errs[0].1.starts_with("unterminated string"), "{errs:#?}");
    let at = text.find("\"task_sequence\":").unwrap() + "\"task_sequence\":".len();
    assert_eq!(errors(&text[..at])[0].0, Code::JsonSyntax);
}

#[test]
fn binary_garbage() {
    let bytes: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    let garbage = String::from_utf8_lossy(&bytes).into_owned();
    for text in [
        garbage.clone(),
        format!("{{\"task_cohesion\": {garbage}"),
        format!("{{'task_sequence': ['{garbage}"),
        format!("```python\n{{{garbage}\n```"),
    ] {
        let p = import(&text);
        check_spans(&text, &p).unwrap();
        assert!(
            p.diagnostics
                .iter()
                .any(|d| d.code == Code::JsonSyntax && d.is_error()),
            "{:#?}",
            p.diagnostics
        );
    }
}

#[test]
fn large_lenient_input_is_linear() {
    // 30 000 elements with comments, missing commas and single quotes.
    let mut text = String::from("{task_cohesion: {task_sequence: [");
    for i in 0..30_000 {
        text.push_str(&format!("'Grab(<o{}>)' // step {i}\n", i % 7));
    }
    text.push_str("]}, environment_before: {objects: ['<o1>']}");
    let t = std::time::Instant::now();
    let p = import(&text);
    assert_eq!(plan_steps(&p).len(), 30_000);
    // Generous: debug builds are slow.
    assert!(t.elapsed().as_secs() < 20, "{:?}", t.elapsed());
    // Unterminated comments and many open brackets stay linear too.
    let text = format!("{}/*{}", "[".repeat(100), " ".repeat(200_000));
    let t = std::time::Instant::now();
    assert_eq!(errors(&text).len(), 1);
    assert!(t.elapsed().as_secs() < 20);
}

// ------------------------------------------------------------------ the mapping

#[test]
fn maps_the_robot_actions() {
    let text = task(
        r#""MoveHand(\"near the cube\")", "Grab(<red_cube>)", "PickUp(<red_cube>)", "MoveHand(\"above the box\")", "Put(<red_cube>, <white_box>)", "Release(<red_cube>)", "Grab(<cup>)", "PlaceOn(<cup>, <red_cube>)", "Open(<drawer>)", "Close(<drawer>)", "grab(<cup>)", "Place(<cup>, front, <white_box>)""#,
        r#""<red_cube>", "<white_box>", "<cup>", "<drawer>""#,
    );
    let p = import(&text);
    check_spans(&text, &p).unwrap();
    assert!(p.diagnostics.is_empty(), "{:#?}", p.diagnostics);
    assert_eq!(
        plan_of(&p),
        [
            "1: pick red_cube",
            "2: place red_cube into white_box",
            "3: pick cup",
            "4: place cup on_top_of red_cube",
            "5: open drawer",
            "6: close drawer",
            "7: pick cup",
            "8: place cup front white_box",
        ]
    );
    let steps = plan_steps(&p);
    assert_eq!(&text[steps[1].span.range()], "Put(<red_cube>, <white_box>)");
    assert_eq!(&text[steps[4].action.span.range()], "Open");
    // Kinds: the last word, `_` separating words; no colour.
    let Some(Item::Scene(scene)) = p.file.items.get(1) else {
        panic!()
    };
    let kinds: Vec<(&str, &str)> = scene
        .entries
        .iter()
        .map(|e| match e {
            SceneEntry::Object(o) => (o.name.value.as_str(), &text[o.kind.span.range()]),
            _ => panic!(),
        })
        .collect();
    assert_eq!(
        kinds,
        [
            ("red_cube", "cube"),
            ("white_box", "box"),
            ("cup", "cup"),
            ("drawer", "drawer")
        ]
    );
}

#[track_caller]
fn one_error(text: &str, code: Code, message: &str, under: &str) -> Parsed {
    let p = import(text);
    check_spans(text, &p).unwrap();
    let errs: Vec<&Diagnostic> = p.diagnostics.iter().filter(|d| d.is_error()).collect();
    assert_eq!(errs.len(), 1, "{text}\n{:#?}", p.diagnostics);
    assert_eq!(
        (
            errs[0].code,
            errs[0].message.as_str(),
            &text[errs[0].span.range()]
        ),
        (code, message, under)
    );
    p
}

#[test]
fn unsupported_functions_are_reported_and_the_rest_imported() {
    let text = task(
        r#""Grab(<handle>)", "SlideOpen(<handle>)", "Release(<handle>)", "Grab(<can>)", "Wipe(<table>)", "Put(<can>, <table>)""#,
        r#""<handle>", "<can>", "<table>""#,
    );
    let ds = errors(&text);
    assert_eq!(
        ds,
        [
            (
                Code::BadAction,
                "unsupported function `SlideOpen`: no plan action `slideopen` in `std::tabletop` (grasp's `open` opens an object with an empty hand; this function moves a held handle)".to_string(),
                "SlideOpen(<handle>)".to_string()
            ),
            (
                Code::BadAction,
                "`Release` of `handle` without a `Put` of it just before has no grasp counterpart".to_string(),
                "Release(<handle>)".to_string()
            ),
            (
                Code::BadAction,
                "unsupported function `Wipe`: no plan action `wipe` in `std::tabletop`".to_string(),
                "Wipe(<table>)".to_string()
            ),
        ]
    );
    let p = import(&text);
    assert_eq!(
        plan_of(&p),
        [
            "1: pick handle",
            "2: pick can",
            "3: place can on_top_of table"
        ]
    );
    // A near miss gets a suggestion.
    let p = one_error(
        &task(r#""Grap(<can>)""#, r#""<can>""#),
        Code::BadAction,
        "unsupported function `Grap`: no plan action `grap` in `std::tabletop`",
        "Grap(<can>)",
    );
    let help = p.diagnostics[0].help.as_deref().unwrap();
    assert!(help.starts_with("did you mean `Grab`?"), "{help}");
}

#[test]
fn pick_up_and_release_only_where_grasp_covers_them() {
    one_error(
        &task(r#""PickUp(<can>)""#, r#""<can>""#),
        Code::BadAction,
        "`PickUp` of `can`, which is not held, has no grasp counterpart",
        "PickUp(<can>)",
    );
    one_error(
        &task(
            r#""Grab(<can>)", "Put(<can>, <tray>)", "PickUp(<can>)""#,
            r#""<can>", "<tray>""#,
        ),
        Code::BadAction,
        "`PickUp` of `can`, which is not held, has no grasp counterpart",
        "PickUp(<can>)",
    );
    // Dropping into the trash can (the prompt's example 4).
    let p = one_error(
        &task(
            r#""Grab(<cup>)", "MoveHand(\"above the trash can\")", "Release(<cup>)""#,
            r#""<cup>", "<trash_can>""#,
        ),
        Code::BadAction,
        "`Release` of `cup` without a `Put` of it just before has no grasp counterpart",
        "Release(<cup>)",
    );
    assert_eq!(plan_of(&p), ["1: pick cup"]);
    // A second release of the same placement.
    one_error(
        &task(
            r#""Grab(<can>)", "Put(<can>, <tray>)", "Release(<can>)", "Release(<can>)""#,
            r#""<can>", "<tray>""#,
        ),
        Code::BadAction,
        "`Release` of `can` without a `Put` of it just before has no grasp counterpart",
        "Release(<can>)",
    );
}

#[test]
fn malformed_calls() {
    let o = r#""<can>""#;
    one_error(
        &task(r#""Grab(<can>, <tray>)""#, o),
        Code::BadAction,
        "`Grab` takes 1 argument; found 2",
        "Grab(<can>, <tray>)",
    );
    one_error(
        &task(r#""Put(<can>)""#, o),
        Code::BadAction,
        "`Put` takes 2 arguments; found 1",
        "Put(<can>)",
    );
    one_error(
        &task(r#""Open(<can>, <can>)""#, o),
        Code::BadAction,
        "`Open` has 2 argument(s), but the plan action `open` takes 1",
        "Open(<can>, <can>)",
    );
    one_error(
        &task(r#""Grab the can""#, o),
        Code::BadAction,
        "expected `(` after `Grab`, found `t`",
        "t",
    );
    one_error(
        &task(r#""Grab(<can)""#, o),
        Code::BadAction,
        "unclosed `<`: expected `>` before the end of the step",
        "<",
    );
    one_error(
        &task(r#""Grab(<>)""#, o),
        Code::BadAction,
        "an argument of `Grab` is empty",
        "<>",
    );
    one_error(
        &task(r#""   ""#, o),
        Code::BadAction,
        "a step of `task_sequence` must be a call such as `Grab(<can>)`",
        "   ",
    );
    one_error(
        &task("3", o),
        Code::JsonShape,
        "a step of `task_sequence` is a string such as \"Grab(<can>)\", found a number",
        "3",
    );
    // An escape inside the call: the span still covers exactly the text.
    one_error(
        &task(r#""Grab(\u003ccan>) \u00e9""#, o),
        Code::BadAction,
        "unexpected text after the call",
        r"\u00e9",
    );
}

#[test]
fn wrong_shape() {
    one_error(
        "[1, 2]",
        Code::JsonShape,
        "a GPT-4V task is an object (a dictionary), found a list",
        "[1, 2]",
    );
    one_error(
        r#"{"environment_after": {"objects": ["<can>"]}}"#,
        Code::JsonShape,
        "the task has no `task_cohesion`",
        "{",
    );
    one_error(
        r#"{"task_cohesion": {"task_sequence": []}}"#,
        Code::JsonShape,
        "the task has no environment (`environment_before` or `environment_after`)",
        "{",
    );
    one_error(
        r#"{"task_cohesion": {"steps": []}, "environment": {"objects": []}}"#,
        Code::JsonShape,
        "`task_cohesion` has no `task_sequence`",
        "{",
    );
    one_error(
        r#"{"task_cohesion": {"task_sequence": "Grab(<can>)"}, "environment": {"objects": []}}"#,
        Code::JsonShape,
        "`task_sequence` must be a list of calls such as \"Grab(<can>)\", found a string",
        "\"Grab(<can>)\"",
    );
    one_error(
        r#"{"task_cohesion": {"task_sequence": []}, "environment_after": {"objects": ["<can>", 7]}}"#,
        Code::JsonShape,
        "the entries of `objects` are object names (strings), found a number",
        "7",
    );
    one_error(
        r#"{"task_cohesion": {"task_sequence": []}, "environment_after": {"objects": ["<can>"], "object_properties": {"<cna>": []}}}"#,
        Code::JsonShape,
        "`cna` is in `object_properties` but not in the `objects` of `environment_after`",
        "cna",
    );
    one_error(
        r#"{"task_cohesion": {"task_sequence": []}, "environment_after": {"objects": ["<can>", "< can >"]}}"#,
        Code::Duplicate,
        "the object `can` is listed twice",
        "can",
    );
    one_error(
        r#"{"task_cohesion": {"task_sequence": []}, "environment_after": {"objects": ["<3d>"]}}"#,
        Code::JsonShape,
        "cannot tell the kind of `3d`: `3d` is not a name",
        "3d",
    );
    // An unknown property is a warning, with a suggestion.
    let text = r#"{"task_cohesion": {"task_sequence": []}, "environment_after": {"objects": ["<can>"], "object_properties": {"<can>": ["GRBBABLE"]}}}"#;
    let p = import(text);
    assert_eq!(p.diagnostics.len(), 1);
    let d = &p.diagnostics[0];
    assert_eq!(
        (
            d.code,
            d.severity,
            d.message.as_str(),
            &text[d.span.range()]
        ),
        (
            Code::JsonShape,
            Severity::Warning,
            "unknown object property `GRBBABLE`",
            "GRBBABLE"
        )
    );
    assert!(d
        .help
        .as_deref()
        .unwrap()
        .starts_with("did you mean `GRABBABLE`?"));
}

#[test]
fn objects_of_all_environments_once_each() {
    let text = r#"{"task_cohesion": {"task_sequence": []},
        "environment_after": {"objects": ["<tray>", "<can>"]},
        "environment_before": {"objects": ["<can>", "<lab_table>"]}}"#;
    let p = import(text);
    assert!(p.diagnostics.is_empty(), "{:#?}", p.diagnostics);
    let Some(Item::Scene(scene)) = p.file.items.get(1) else {
        panic!()
    };
    let names: Vec<&str> = scene
        .entries
        .iter()
        .map(|e| match e {
            SceneEntry::Object(o) => &text[o.name.span.range()],
            _ => panic!(),
        })
        .collect();
    assert_eq!(names, ["can", "lab_table", "tray"]);
}

#[test]
fn sniffing() {
    assert!(looks_like_gpt4v(CLEAN));
    assert!(!looks_like_gpt4v(
        r#"{"id": "t", "object_list": [], "action_sequences": []}"#
    ));
    assert!(!looks_like_gpt4v("plan { 1: pick a }"));
}

// ------------------------------------------------------------------ properties

/// Characters that matter to the lenient reader and to calls.
const ALPHABET: &[char] = &[
    '{', '}', '[', ']', '"', '\'', '\\', ',', ':', '/', '*', '#', '<', '>', '(', ')', '`', ' ',
    '\n', '\r', 'T', 'N', 'a', 'e', 'k', 'r', 'u', 'n', 'l', '_', '0', '1', '-', 'é', '😀',
    '\u{0}', '\u{feff}',
];

fn soup() -> impl Strategy<Value = String> {
    proptest::collection::vec(proptest::sample::select(ALPHABET), 0..150)
        .prop_map(|cs| cs.into_iter().collect())
}

fn mutate(text: &str, at: usize, insert: Option<char>) -> String {
    let mut t = text.to_string();
    if t.is_empty() {
        return insert.map(String::from).unwrap_or_default();
    }
    let mut i = at % t.len();
    while !t.is_char_boundary(i) {
        i -= 1;
    }
    match insert {
        Some(c) => t.insert(i, c),
        None => {
            t.remove(i);
        }
    }
    t
}

fn lenient_json_spans_ok(text: &str) -> Result<(), String> {
    let p = json::parse(
        FileId(0),
        text,
        JsonOptions {
            lenient: true,
            ..JsonOptions::default()
        },
    );
    let mut spans = diagnostic_spans(&p.diagnostics);
    if let Some(v) = &p.value {
        value_spans(v, &mut spans);
    }
    for s in spans {
        span_inside("the text", text, s)?;
    }
    // A syntax error means no tree; a tree means no syntax error.
    let fatal = p.diagnostics.iter().any(|d| {
        d.is_error() && matches!(d.code, Code::JsonSyntax | Code::EmptyInput | Code::TooDeep)
    });
    if fatal == p.value.is_some() {
        return Err(format!(
            "tree {} with {:?}",
            p.value.is_some(),
            p.diagnostics
        ));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_never_panics(text in ".{0,200}") {
        let p = import(&text);
        prop_assert!(check_spans(&text, &p).is_ok(), "{:?}", check_spans(&text, &p));
        prop_assert!(lenient_json_spans_ok(&text).is_ok(), "{:?}", lenient_json_spans_ok(&text));
    }

    #[test]
    fn json_soup_never_panics(text in soup()) {
        let p = import(&text);
        prop_assert!(check_spans(&text, &p).is_ok(), "{:?}", check_spans(&text, &p));
        prop_assert!(lenient_json_spans_ok(&text).is_ok(), "{:?}", lenient_json_spans_ok(&text));
    }

    #[test]
    fn call_soup_never_panics(calls in proptest::collection::vec(soup(), 0..4)) {
        let steps: Vec<String> = calls.iter().map(|c| serde_json::to_string(c).unwrap()).collect();
        let text = task(&steps.join(", "), r#""<can>", "<tray>""#);
        let p = import(&text);
        prop_assert!(check_spans(&text, &p).is_ok(), "{:?}", check_spans(&text, &p));
    }

    #[test]
    fn mutated_sample_never_panics(
        edits in proptest::collection::vec((any::<usize>(), proptest::option::of(proptest::sample::select(ALPHABET))), 1..6)
    ) {
        let mut text = corpus(SAMPLE).unwrap_or_else(|| CLEAN.to_string());
        for (at, c) in edits {
            text = mutate(&text, at, c);
        }
        let p = import(&text);
        prop_assert!(check_spans(&text, &p).is_ok(), "{:?}", check_spans(&text, &p));
        prop_assert!(lenient_json_spans_ok(&text).is_ok(), "{:?}", lenient_json_spans_ok(&text));
    }
}
