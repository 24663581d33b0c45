#![cfg(test)]
//! The demonstration importers: Video2Demo state–action sequences (JSON, in
//! all three forms, written here) and Demo2Code traces (synthetic ones, and
//! every demonstration of the shared corpus, read at test time and skipped
//! when `../shared` is absent), with the E06xx demo checks run on the result.

#[path = "../../tests/common/mod.rs"]
mod common;
use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::{Diagnostic, Severity};
use grasp_compiler::import::demo2code::{import_demo2code, looks_like_demo2code};
use grasp_compiler::import::video2demo::{import_video2demo, looks_like_video2demo};
use grasp_compiler::source::{FileId, Span};
use grasp_compiler::syntax::ast::{Atom, Demo, Item};
use grasp_compiler::syntax::Parsed;
use grasp_compiler::{Output, Session};
use grasp_verify::demo::{check_demos, DemoReport};
use grasp_verify::Compile;
use proptest::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

const CORPUS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/corpus/demo2code"
);

// ====================================================================== helpers

/// One imported file, type-checked, with the demo checks run.
struct Run {
    s: Session,
    f: FileId,
    parsed: Parsed,
    out: Output,
    report: DemoReport,
}

impl Run {
    fn new(name: &str, text: &str, import: fn(FileId, &str) -> Parsed) -> Run {
        let mut s = Session::new();
        let f = s.add_file(name, text);
        let parsed = import(f, text);
        assert_spans_inside(text, f, &parsed);
        let out = s.check_parsed(parsed.clone());
        let report = check_demos(&out.program, Default::default());
        Run {
            s,
            f,
            parsed,
            out,
            report,
        }
    }

    fn slice(&self, span: Span) -> &str {
        assert_eq!(span.file, self.f);
        self.s.sources.slice(span)
    }

    fn demos(&self) -> Vec<&Demo> {
        demos(&self.parsed)
    }

    /// The only demo.
    fn demo(&self) -> &Demo {
        let d = self.demos();
        assert_eq!(d.len(), 1, "{:#?}", self.parsed.file);
        d[0]
    }

    /// Import, check and demo diagnostics together.
    fn all(&self) -> Vec<&Diagnostic> {
        self.out
            .diagnostics
            .iter()
            .chain(&self.report.diagnostics)
            .collect()
    }

    /// Nothing at all: no diagnostic from the import, the checker or the
    /// demo checks, and nothing undecided.
    fn clean(&self) {
        assert!(self.all().is_empty(), "{:#?}", self.all());
        assert!(self.report.unknown.is_empty(), "{:#?}", self.report.unknown);
    }

    /// The import diagnostics as (code, severity, message, underlined text).
    fn import_diags(&self) -> Vec<(Code, Severity, String, String)> {
        self.parsed
            .diagnostics
            .iter()
            .map(|d| {
                (
                    d.code,
                    d.severity,
                    d.message.clone(),
                    self.slice(d.span).to_string(),
                )
            })
            .collect()
    }

    fn atom_text(&self, a: &Atom) -> String {
        self.slice(a.span).to_string()
    }
}

fn v2d(text: &str) -> Run {
    Run::new("d.json", text, import_video2demo)
}

fn d2c(text: &str) -> Run {
    Run::new("d.txt", text, import_demo2code)
}

fn demos(p: &Parsed) -> Vec<&Demo> {
    p.file
        .items
        .iter()
        .filter_map(|i| match i {
            Item::Demo(d) => Some(d),
            _ => None,
        })
        .collect()
}

fn preds(atoms: &[Atom]) -> Vec<String> {
    atoms
        .iter()
        .map(|a| {
            let args: Vec<&str> = a.args.iter().map(|n| n.value.as_str()).collect();
            format!(
                "{}{}({})",
                if a.negated { "not " } else { "" },
                a.predicate.name,
                args.join(", ")
            )
        })
        .collect()
}

/// Every span of the tree and of the diagnostics lies inside `text`, in
/// file `f`, on character boundaries.
fn assert_spans_inside(text: &str, f: FileId, p: &Parsed) {
    common::check_spans(text, p).unwrap();
    for s in common::tree_spans(&p.file)
        .into_iter()
        .chain(common::diagnostic_spans(&p.diagnostics))
    {
        assert_eq!(s.file, f, "{s:?}");
    }
}

// ====================================================================== Video2Demo

/// Every atom, predicate and name span of a Video2Demo import lies inside
/// the text of one JSON string of the file.
fn assert_inside_json_strings(text: &str, f: FileId, p: &Parsed) {
    use grasp_compiler::import::json::{self, JsonKind, JsonValue};
    fn strings(v: &JsonValue, out: &mut Vec<Span>) {
        match &v.kind {
            JsonKind::String(s) => out.push(s.content_span()),
            JsonKind::Array(xs) => xs.iter().for_each(|x| strings(x, out)),
            JsonKind::Object(ms) => ms.iter().for_each(|(_, x)| strings(x, out)),
            _ => {}
        }
    }
    let mut contents = Vec::new();
    if let Some(v) = json::parse(f, text, Default::default()).value {
        strings(&v, &mut contents);
    }
    for d in demos(p) {
        for t in &d.steps {
            for a in t.start.iter().chain(&t.action).chain(&t.end) {
                let mut spans = vec![a.span, a.predicate.span];
                spans.extend(a.args.iter().map(|n| n.span));
                let within = contents
                    .iter()
                    .find(|c| c.start <= a.span.start && a.span.end <= c.end)
                    .unwrap_or_else(|| panic!("{a:?} is not inside a JSON string"));
                for s in spans {
                    assert!(within.start <= s.start && s.end <= within.end, "{s:?}");
                }
            }
        }
    }
}

/// Fetching a spoon from a drawer, as Video2Demo's model describes it.
const SPOON: &str = r#"[
  {"timestep": 1,
   "start_states": ["hand_is_empty()", "is_closed('drawer')", "is_inside('spoon', 'drawer')"],
   "action": "open('drawer')",
   "end_states": ["hand_is_empty()", "is_open('drawer')", "not is_closed('drawer')", "is_inside('spoon', 'drawer')"]},
  {"timestep": 2,
   "start_states": ["hand_is_empty()", "is_open('drawer')", "is_inside('spoon', 'drawer')"],
   "action": "pick_up('spoon')",
   "end_states": ["human_is_holding('spoon')", "is_open('drawer')", "not is_inside('spoon', 'drawer')"]},
  {"timestep": 3,
   "start_states": ["human_is_holding('spoon')", "is_left_of('drawer', 'bowl')", "is_right_of('bowl', 'drawer')"],
   "action": "place_down_at('spoon', 'countertop')",
   "end_states": ["is_on_top_of('spoon', 'countertop')", "is_underneath('countertop', 'spoon')", "hand_is_empty()"]}
]"#;

#[test]
fn video2demo_timesteps_import_and_check_clean() {
    assert!(looks_like_video2demo(SPOON));
    assert!(!looks_like_demo2code(SPOON));
    let r = v2d(SPOON);
    r.clean();
    assert!(
        matches!(&r.parsed.file.items[0], Item::Use(u) if u.path_string() == "std::video2demo")
    );
    let d = r.demo();
    assert_eq!(d.steps.len(), 3);
    let numbers: Vec<u32> = d.steps.iter().map(|t| t.number.value).collect();
    assert_eq!(numbers, [1, 2, 3]);
    assert_eq!(r.slice(d.steps[1].number.span), "2");
    let t3 = &d.steps[2];
    assert_eq!(
        preds(&t3.start),
        [
            "human_is_holding(spoon)",
            "is_left_of(drawer, bowl)",
            "is_right_of(bowl, drawer)"
        ]
    );
    let action = t3.action.as_ref().unwrap();
    assert_eq!(r.atom_text(action), "place_down_at('spoon', 'countertop')");
    assert_eq!(r.slice(action.predicate.span), "place_down_at");
    assert_eq!(r.slice(action.args[1].span), "countertop");
    // Inside the JSON string: the quote before the name is the Python one.
    let at = action.args[1].span.start as usize;
    assert_eq!(&SPOON[at - 1..at], "'");
    assert!(t3.end[0].span.start > t3.start[2].span.end);
    assert!(t3.span.start < t3.number.span.start);
    assert!(d.steps[1].end[2].negated);
    // The lowered program has the demo with its facts.
    assert_eq!(r.out.program.demos.len(), 1);
    assert_eq!(r.out.program.demos[0].steps.len(), 3);
}

#[test]
fn video2demo_baseline_form_reads_states_as_start() {
    let text = r#"[
      {"timestep": 1, "states": ["hand_is_empty()", "is_empty('plate')"], "action": "pick_up('plate')"},
      {"timestep": 2, "states": ["human_is_holding('plate')", "is_empty('plate')"], "action": "prepare_to_serve_from('curry', 'slow_cooker')"},
      {"timestep": 3, "states": ["human_is_holding('plate')", "is_filled_with('plate', 'curry')"], "action": "place_down_at('plate', 'countertop')"}
    ]"#;
    assert!(looks_like_video2demo(text));
    let r = v2d(text);
    r.clean();
    let d = r.demo();
    assert_eq!(d.steps.len(), 3);
    assert!(d
        .steps
        .iter()
        .all(|t| t.end.is_empty() && t.start.len() == 2));
    assert_eq!(
        preds(std::slice::from_ref(d.steps[1].action.as_ref().unwrap())),
        ["prepare_to_serve_from(curry, slow_cooker)"]
    );
}

#[test]
fn video2demo_replies_merge_into_timesteps() {
    // States, then the action, for each timestep; the third timestep's
    // action comes without a states reply, and the last states reply has no
    // action.
    let text = r#"[
      {"reason": "The hand is empty and the mug stands on the counter.",
       "act": {"start_states": ["hand_is_empty()", "is_on_top_of('mug', 'countertop')"],
               "end_states": ["human_is_holding('mug')"]}},
      {"reason": "The hand closes around the mug.", "act": {"action": "pick_up('mug')"}},
      {"reason": "The mug is held above the sink.",
       "act": {"start_states": ["human_is_holding('mug')"], "end_states": ["human_is_holding('mug')", "is_filled_with('mug', 'water')"]}},
      {"reason": "Water runs into the mug.", "act": {"action": "fill('mug', 'water')"}},
      {"reason": "The mug is set down.", "act": {"action": "place_down_at('mug', 'countertop')"}},
      {"reason": "Nothing is held.", "act": {"start_states": ["hand_is_empty()"], "end_states": ["hand_is_empty()"]}}
    ]"#;
    assert!(looks_like_video2demo(text));
    let r = v2d(text);
    r.clean();
    assert_inside_json_strings(text, r.f, &r.parsed);
    let d = r.demo();
    let summary: Vec<(u32, usize, Option<String>, usize)> = d
        .steps
        .iter()
        .map(|t| {
            (
                t.number.value,
                t.start.len(),
                t.action.as_ref().map(|a| a.predicate.name.clone()),
                t.end.len(),
            )
        })
        .collect();
    assert_eq!(
        summary,
        [
            (1, 2, Some("pick_up".to_string()), 1),
            (2, 1, Some("fill".to_string()), 2),
            (3, 0, Some("place_down_at".to_string()), 0),
            (4, 1, None, 1),
        ]
    );
    // A merged timestep spans both replies.
    let t1 = &d.steps[0];
    assert!(r
        .slice(t1.span)
        .starts_with("{\"reason\": \"The hand is empty"));
    assert!(r.slice(t1.span).ends_with("\"pick_up('mug')\"}}"));
}

#[test]
fn video2demo_reply_numbers_and_a_single_reply() {
    // An action reply for another timestep does not complete the open one.
    let text = r#"[
      {"timestep": 1, "reason": "", "act": {"start_states": ["hand_is_empty()"], "end_states": ["hand_is_empty()"]}},
      {"timestep": 2, "reason": "", "act": {"action": "pick_up('mug')"}},
      {"timestep": 3, "reason": "", "act": {"start_states": ["human_is_holding('mug')"], "end_states": [], "action": "place_down('mug')"}}
    ]"#;
    let r = v2d(text);
    r.clean();
    let got: Vec<(u32, bool)> = r
        .demo()
        .steps
        .iter()
        .map(|t| (t.number.value, t.action.is_some()))
        .collect();
    assert_eq!(got, [(1, false), (2, true), (3, true)]);
    // One reply on its own, with the action as a string.
    let r = v2d(r#"{"reason": "", "act": "pick_up('mug')"}"#);
    assert!(r.parsed.diagnostics.is_empty());
    assert_eq!(r.demo().steps.len(), 1);
    // A wrapping object names the demo.
    let r = v2d(r#"{"name": "mug", "timesteps": [{"start_states": ["hand_is_empty()"]}]}"#);
    r.clean();
    assert_eq!(r.demo().name.as_ref().unwrap().value, "mug");
}

#[test]
fn video2demo_scissors_in_hand_and_an_empty_hand_is_e0601() {
    let text = r#"[
  {"timestep": 1,
   "start_states": ["is_on_top_of('scissors', 'table')", "hand_is_empty()"],
   "action": "pick_up('scissors')",
   "end_states": ["human_is_holding('scissors')", "hand_is_empty()"]}
]"#;
    let r = v2d(text);
    assert!(r.out.diagnostics.is_empty(), "{:#?}", r.out.diagnostics);
    assert_eq!(r.report.diagnostics.len(), 1, "{:#?}", r.report.diagnostics);
    let d = &r.report.diagnostics[0];
    assert_eq!(d.code, Code::DemoInconsistent);
    let mut under: Vec<&str> = std::iter::once(d.span)
        .chain(d.labels.iter().map(|l| l.span))
        .map(|s| r.slice(s))
        .collect();
    under.sort_unstable();
    assert_eq!(under, ["hand_is_empty()", "human_is_holding('scissors')"]);
    // Both are inside the JSON strings of `end_states`.
    let end_at = text.find("\"end_states\"").unwrap();
    assert!(d.span.start as usize > end_at);
    assert!(d.labels.iter().all(|l| l.span.start as usize > end_at));
    assert!(d.help.as_deref().unwrap_or("").contains("holding_or_empty"));

    // Through JSON escapes, the spans still cover the bytes as written.
    let text = r#"[{"start_states": ["human_is_holding(\"scissors\")", "hand_is_empty()"]}]"#;
    let r = v2d(text);
    let d = &r.report.diagnostics[0];
    let mut under: Vec<&str> = std::iter::once(d.span)
        .chain(d.labels.iter().map(|l| l.span))
        .map(|s| r.slice(s))
        .collect();
    under.sort_unstable();
    assert_eq!(
        under,
        ["hand_is_empty()", r#"human_is_holding(\"scissors\")"#]
    );
}

#[test]
fn video2demo_typographic_quotes_are_warnings_with_every_span() {
    let text = "[{\"timestep\": 1,\n \"start_states\": [\"human_is_holding(\u{2019}spoon\u{2019})\", \"is_on_top_of(\u{2018}cup\u{2019}, \u{201c}plate\u{201d})\"],\n \"action\": \"place_down_at(\u{2018}spoon\u{2019}, \u{2018}countertop\u{2019})\",\n \"end_states\": [\"human_is_holding(\\u2019spoon\\u2019)\"]}]";
    let r = v2d(text);
    let warnings: Vec<&Diagnostic> = r.parsed.diagnostics.iter().collect();
    assert_eq!(warnings.len(), 4, "{warnings:#?}");
    assert!(warnings.iter().all(|d| d.severity == Severity::Warning));
    let quotes: Vec<Vec<&str>> = warnings
        .iter()
        .map(|d| {
            std::iter::once(d.span)
                .chain(d.labels.iter().map(|l| l.span))
                .map(|s| r.slice(s))
                .collect()
        })
        .collect();
    assert_eq!(quotes[0], ["\u{2019}", "\u{2019}"]);
    assert_eq!(quotes[1], ["\u{2018}", "\u{2019}", "\u{201c}", "\u{201d}"]);
    assert_eq!(warnings[2].code, Code::Normalised);
    assert_eq!(quotes[2].len(), 4);
    // Written as JSON escapes: the span is the escape.
    assert_eq!(quotes[3], ["\\u2019", "\\u2019"]);
    assert_eq!(
        warnings[0].help.as_deref(),
        Some("write straight quotes: `human_is_holding('spoon')`")
    );
    // Still imported, and the names are read without the quotes.
    let t = &r.demo().steps[0];
    assert_eq!(
        preds(&t.start),
        ["human_is_holding(spoon)", "is_on_top_of(cup, plate)"]
    );
    assert_eq!(r.slice(t.start[1].args[1].span), "plate");
    assert!(!r.out.has_errors(), "{:#?}", r.out.diagnostics);
}

#[test]
fn video2demo_errors_underline_the_exact_bytes() {
    let text = r#"[
  {"timestep": 1,
   "start_states": ["is_on_top_of('cup', 'plate'", "human is holding spoon", "is_open('drawer'))", "is_on((`tap_1`)", "hand_is_empty()", 7],
   "action": "pick up the spoon",
   "end_states": ["hand_is_empty()"]},
  {"timestep": "two", "start_states": "hand_is_empty()", "action": "place_down_at('mug' 'countertop')"},
  {"timestep": 3, "start_states": ["hand_is_empty()"], "action": "not pick_up('mug')"},
  {"frame": 4},
  "pick_up('mug')"
]"#;
    let r = v2d(text);
    let got: Vec<(Code, String)> = r
        .parsed
        .diagnostics
        .iter()
        .map(|d| (d.code, r.slice(d.span).to_string()))
        .collect();
    let want: Vec<(Code, &str)> = vec![
        (Code::CodeSyntax, "("),
        (Code::CodeSyntax, "human is holding spoon"),
        (Code::CodeSyntax, ")"),
        (Code::CodeSyntax, "("),
        (Code::JsonShape, "7"),
        (Code::BadAction, "pick up the spoon"),
        (Code::JsonShape, "\"two\""),
        (Code::JsonShape, "\"hand_is_empty()\""),
        (Code::BadAction, "'"),
        (Code::BadAction, "not pick_up('mug')"),
        (Code::JsonShape, "{"),
        (Code::JsonShape, "\"pick_up('mug')\""),
    ];
    let got_ref: Vec<(Code, &str)> = got.iter().map(|(c, s)| (*c, s.as_str())).collect();
    assert_eq!(got_ref, want, "{:#?}", r.parsed.diagnostics);
    assert!(r.parsed.diagnostics.iter().all(Diagnostic::is_error));
    // Where exactly: the `(` of the unclosed call, the extra `(`.
    let d = &r.parsed.diagnostics;
    assert_eq!(
        d[0].span.start as usize,
        text.find("is_on_top_of(").unwrap() + 12
    );
    assert!(d[0].message.contains("expected `)`"), "{}", d[0].message);
    assert_eq!(d[3].span.start as usize, text.find("is_on((").unwrap() + 6);
    assert_eq!(d[3].message, "unbalanced parentheses: 2 `(` and 1 `)`");
    assert_eq!(d[3].help.as_deref(), Some("did you mean `is_on(`tap_1`)`?"));
    assert!(d[1].message.contains("must be a call"));
    // What could be read is imported.
    let dm = r.demo();
    assert_eq!(dm.steps.len(), 3);
    assert_eq!(preds(&dm.steps[0].start), ["hand_is_empty()"]);
    assert!(dm.steps[0].action.is_none());
    assert_eq!(dm.steps[1].number.value, 2);
}

#[test]
fn video2demo_broken_and_empty_files() {
    let r = v2d("[{\"start_states\": [\"hand_is_empty()\"]");
    assert_eq!(r.import_diags()[0].0, Code::JsonSyntax);
    assert!(r.demos().is_empty());
    let r = v2d("[]");
    assert_eq!(
        r.import_diags(),
        [(
            Code::EmptyInput,
            Severity::Error,
            "the demonstration has no timesteps".to_string(),
            "[]".to_string()
        )]
    );
    let r = v2d("");
    assert_eq!(r.import_diags()[0].0, Code::EmptyInput);
    let r = v2d("{\"object_list\": []}");
    assert_eq!(r.import_diags()[0].0, Code::JsonShape);
    let r = v2d("\"hand_is_empty()\"");
    assert_eq!(r.import_diags()[0].3, "\"hand_is_empty()\"");
}

/// A long demonstration: a cup carried between two shelves, back and forth.
fn long_demo(n: usize) -> String {
    let mut s = String::with_capacity(n * 260);
    s.push('[');
    for i in 1..=n {
        if i > 1 {
            s.push(',');
        }
        let shelf = if i % 4 < 2 { "shelf_a" } else { "shelf_b" };
        let (start, action, end) = if i % 2 == 1 {
            (
                format!("\"hand_is_empty()\", \"is_on_top_of('cup', '{shelf}')\""),
                "pick_up('cup')".to_string(),
                "\"human_is_holding('cup')\", \"not is_on_top_of('cup', 'shelf_a')\"".to_string(),
            )
        } else {
            (
                "\"human_is_holding('cup')\", \"not is_on_top_of('cup', 'shelf_a')\"".to_string(),
                format!("place_down_at('cup', '{shelf}')"),
                format!("\"hand_is_empty()\", \"is_on_top_of('cup', '{shelf}')\""),
            )
        };
        s.push_str(&format!(
            "\n {{\"timestep\": {i}, \"start_states\": [{start}], \"action\": \"{action}\", \"end_states\": [{end}]}}"
        ));
    }
    s.push_str("\n]");
    s
}

#[test]
fn video2demo_100_000_timesteps_import() {
    let text = long_demo(100_000);
    let mut s = Session::new();
    let f = s.add_file("long.json", text.as_str());
    let t = Instant::now();
    let parsed = import_video2demo(f, &text);
    let import = t.elapsed();
    assert!(
        parsed.diagnostics.is_empty(),
        "{:#?}",
        &parsed.diagnostics[..1]
    );
    let d = demos(&parsed);
    assert_eq!(d[0].steps.len(), 100_000);
    assert_eq!(d[0].steps[99_999].number.value, 100_000);
    let t = Instant::now();
    let out = s.check_parsed(parsed);
    let check = t.elapsed();
    assert!(out.diagnostics.is_empty());
    println!(
        "100 000 timesteps ({:.1} MB): import {import:?}, resolve + typecheck {check:?}",
        text.len() as f64 / 1e6
    );
    // Generous: a debug build; release imports this in well under a second.
    assert!(import.as_secs() < 30, "{import:?}");
}

// ====================================================================== Demo2Code, synthetic

/// A dish-washing trace in the EPIC-Kitchens form (written for this test),
/// with an action line.
const WASH: &str = "\"\"\"
[Scenario 1]
Wash the mug at the sink and put it on the dishrack.
Objects to clean
    - mug_1 at counter_1

Initial Condition (State 1):
at(`counter_1`)
on(`mug_1`, `counter_1`)
Action: pick_up(`mug_1`)

State 2:
is_in_hand(`mug_1`)
is_dirty(`mug_1`)

State 3:
at(`sink_1`)
is_on(`tap_1`)
Action: turn_off(`tap_1`)

State 4:
is_clean(`mug_1`)
is_off(`tap_1`)
in(`mug_1`, `dishrack_1`)
\"\"\"";

#[test]
fn demo2code_call_form() {
    assert!(looks_like_demo2code(WASH));
    assert!(!looks_like_video2demo(WASH));
    let r = d2c(WASH);
    r.clean();
    let d = r.demo();
    assert_eq!(d.name.as_ref().unwrap().value, "scenario_1");
    assert_eq!(r.slice(d.name.as_ref().unwrap().span), "Scenario 1");
    assert_eq!(d.steps.len(), 3);
    let t1 = &d.steps[0];
    assert_eq!(preds(&t1.start), ["at(counter_1)", "on(mug_1, counter_1)"]);
    assert_eq!(preds(&t1.end), ["is_in_hand(mug_1)", "is_dirty(mug_1)"]);
    assert_eq!(r.atom_text(t1.action.as_ref().unwrap()), "pick_up(`mug_1`)");
    assert_eq!(r.slice(t1.number.span), "State 1");
    // State 2 ends timestep 1 and starts timestep 2, at the same bytes.
    let t2 = &d.steps[1];
    assert_eq!(preds(&t2.start), preds(&t1.end));
    assert_eq!(t2.start[0].span.start, t1.end[0].span.start);
    assert!(t2.action.is_none());
    let t3 = &d.steps[2];
    assert_eq!(r.slice(t3.action.as_ref().unwrap().args[0].span), "tap_1");
    assert_eq!(r.slice(t3.end[2].args[1].span), "dishrack_1");
    assert!(r.slice(t3.span).starts_with("State 3:"));
    assert!(r.slice(t3.span).ends_with("in(`mug_1`, `dishrack_1`)"));
}

/// Two tabletop scenarios in the sentence form (written for this test).
const STACK: &str = "objects=['red block', 'blue block', 'green cylinder']
\"\"\"
[Scenario 1]
Stack the blocks.

State 2:
'blue block' is not on top of 'table'
'blue block' has moved
'blue block' is on top of 'red block'

State 3:
'green cylinder' has moved
'green cylinder' is to the left of 'red block'
'red block' is to the right of 'green cylinder'

[Scenario 2]
Stack the blocks.

State 2:
'red block' has moved
'red block' is behind 'blue block'
'blue block' is in front of 'red block'
\"\"\"";

#[test]
fn demo2code_sentence_form_and_scenarios() {
    assert!(looks_like_demo2code(STACK));
    let r = d2c(STACK);
    r.clean();
    let d = r.demos();
    assert_eq!(d.len(), 2);
    let names: Vec<&str> = d
        .iter()
        .map(|d| d.name.as_ref().unwrap().value.as_str())
        .collect();
    assert_eq!(names, ["scenario_1", "scenario_2"]);
    // State 1 is implicit: the first timestep has no start.
    let s1 = &d[0].steps;
    assert_eq!(s1.len(), 2);
    assert!(s1[0].start.is_empty());
    assert_eq!(
        preds(&s1[0].end),
        [
            "not is_on_top_of(blue block, table)",
            "has_moved(blue block)",
            "is_on_top_of(blue block, red block)"
        ]
    );
    assert_eq!(
        preds(&s1[1].end),
        [
            "has_moved(green cylinder)",
            "is_left_of(green cylinder, red block)",
            "is_right_of(red block, green cylinder)"
        ]
    );
    let a = &s1[0].end[0];
    assert_eq!(r.atom_text(a), "'blue block' is not on top of 'table'");
    assert_eq!(r.slice(a.predicate.span), "is not on top of");
    assert_eq!(r.slice(a.args[0].span), "blue block");
    assert_eq!(
        preds(&d[1].steps[0].end),
        [
            "has_moved(red block)",
            "is_behind(red block, blue block)",
            "is_in_front_of(blue block, red block)"
        ]
    );
}

#[test]
fn demo2code_shared_initial_state_belongs_to_the_scenario() {
    let text = "\"\"\"
Initial State (State 1):
'red block' has not moved
'cyan block' is on top of 'table'

[Scenario 1]
State 2:
'cyan block' has moved
'cyan block' is on top of 'red block'
\"\"\"";
    let r = d2c(text);
    r.clean();
    let d = r.demo();
    assert_eq!(d.name.as_ref().unwrap().value, "scenario_1");
    assert_eq!(d.steps.len(), 1);
    assert_eq!(
        preds(&d.steps[0].start),
        [
            "not has_moved(red block)",
            "is_on_top_of(cyan block, table)"
        ]
    );
    assert_eq!(d.steps[0].end.len(), 2);
}

#[test]
fn demo2code_an_inconsistent_sentence_state_is_e0601() {
    let text =
        "State 2:\n'red block' is on top of 'blue block'\n'blue block' is on top of 'red block'\n";
    let r = d2c(text);
    assert!(r.out.diagnostics.is_empty(), "{:#?}", r.out.diagnostics);
    assert_eq!(r.report.diagnostics.len(), 1, "{:#?}", r.report.diagnostics);
    let d = &r.report.diagnostics[0];
    assert_eq!(d.code, Code::DemoInconsistent);
    let mut under: Vec<&str> = std::iter::once(d.span)
        .chain(d.labels.iter().map(|l| l.span))
        .map(|s| r.slice(s))
        .collect();
    under.sort_unstable();
    assert_eq!(
        under,
        [
            "'blue block' is on top of 'red block'",
            "'red block' is on top of 'blue block'"
        ]
    );
}

#[test]
fn demo2code_defects_are_diagnosed_where_they_are() {
    let text = "Initial Condition (State 1):
at(`countertop_1`)
is_dirty('spoon_1')

State 2:
is_on((`tap_1`)
is_soapy(`fork_1`

State 3
is_clean(`spoon_1`)
'spoon_1' is

State 5:
in(`spoon_1`, `sink_1`) and more
Action: not pick_up(`fork_1`)

State 4:
is_clean(`fork_1`)
";
    let r = d2c(text);
    let got = r.import_diags();
    let short: Vec<(Code, Severity, &str)> = got
        .iter()
        .map(|(c, s, _, t)| (*c, *s, t.as_str()))
        .collect();
    assert_eq!(
        short,
        [
            (Code::Normalised, Severity::Warning, "'spoon_1'"),
            (Code::CodeSyntax, Severity::Error, "("),
            (Code::CodeSyntax, Severity::Error, "("),
            (Code::CodeSyntax, Severity::Warning, "State 3"),
            (Code::CodeSyntax, Severity::Error, "is"),
            (Code::StepOrder, Severity::Warning, "State 5"),
            (Code::CodeSyntax, Severity::Error, "and more"),
            (Code::BadAction, Severity::Error, "not pick_up(`fork_1`)"),
            (Code::StepOrder, Severity::Warning, "State 4"),
        ],
        "{got:#?}"
    );
    assert_eq!(got[1].2, "unbalanced parentheses: 2 `(` and 1 `)`");
    assert_eq!(
        r.parsed.diagnostics[1].span.start as usize,
        text.find("is_on((").unwrap() + 6
    );
    assert_eq!(
        r.parsed.diagnostics[1].help.as_deref(),
        Some("did you mean `is_on(`tap_1`)`?")
    );
    assert_eq!(
        r.parsed.diagnostics[2].span.start as usize,
        text.find("is_soapy(").unwrap() + 8
    );
    assert_eq!(
        got[0].2,
        "`'spoon_1'` is quoted with `'`; Demo2Code quotes names with backticks"
    );
    assert_eq!(got[3].2, "the header `State 3` has no `:`");
    assert_eq!(got[5].2, "state 5 follows state 3: state 4 is missing");
    assert_eq!(got[8].2, "state 4 follows state 5");
    // The states are still connected in file order, without the bad lines.
    let d = r.demo();
    assert_eq!(d.steps.len(), 4);
    assert_eq!(
        preds(&d.steps[0].start),
        ["at(countertop_1)", "is_dirty(spoon_1)"]
    );
    assert!(d.steps[1].start.is_empty());
    assert_eq!(preds(&d.steps[2].start), ["is_clean(spoon_1)"]);
}

#[test]
fn demo2code_texts_without_states() {
    for text in [
        "",
        "objects=['red block']\n\"\"\"\nPlace the red block at the corner.\n\"\"\"",
        "Wash dishes at the sink.\nSpecifically -\nFor each object:\n    Rinse object\n",
    ] {
        assert!(!looks_like_demo2code(text));
        let r = d2c(text);
        assert_eq!(r.import_diags().len(), 1);
        assert_eq!(r.import_diags()[0].0, Code::EmptyInput);
        assert!(r.demos().is_empty());
    }
    // An action outside a block.
    let r = d2c("Action: pick_up(`a`)\nState 1:\nat(`a`)\n");
    assert_eq!(r.import_diags()[0].0, Code::BadAction);
}

#[test]
fn imported_demos_format_canonically() {
    let fmt = |r: &Run| grasp_compiler::fmt::format_file(&r.parsed.file, &r.parsed.comments);
    let wash = d2c(WASH);
    insta::assert_snapshot!("demo2code_wash", fmt(&wash));
    let stack = d2c(STACK);
    insta::assert_snapshot!("demo2code_stack", fmt(&stack));
    let spoon = v2d(SPOON);
    insta::assert_snapshot!("video2demo_spoon", fmt(&spoon));
    // The formatted text is a grasp program that checks clean too.
    for r in [&wash, &stack, &spoon] {
        let text = fmt(r);
        let mut s = Session::new();
        let f = s.add_file("f.grasp", text.as_str());
        let out = s.compile(f, grasp_compiler::InputFormat::Grasp);
        assert!(out.diagnostics.is_empty(), "{text}\n{:#?}", out.diagnostics);
    }
}

// ====================================================================== Demo2Code, the corpus

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            walk(&p, out);
        } else {
            out.push(p);
        }
    }
}

/// Every corpus file as (path relative to the corpus, text), sorted; `None`
/// (with a message) when the corpus is absent.
fn corpus() -> Option<Vec<(String, String)>> {
    let root = Path::new(CORPUS);
    if !root.is_dir() {
        println!("skipping: the Demo2Code corpus is not available at {CORPUS}");
        return None;
    }
    let mut paths = Vec::new();
    walk(root, &mut paths);
    paths.sort();
    let files: Vec<(String, String)> = paths
        .iter()
        .filter_map(|p| {
            let text = std::fs::read_to_string(p).ok()?;
            let rel = p
                .strip_prefix(root)
                .ok()?
                .to_string_lossy()
                .replace('\\', "/");
            Some((rel, text))
        })
        .collect();
    assert!(!files.is_empty());
    Some(files)
}

/// What a corpus file is: `Some((domain, form))` for the files holding
/// state trajectories — the demonstrations (`demo2code`, `demonolang2code`)
/// and the prompts whose few-shot examples embed trajectories.
fn trajectory_file(rel: &str) -> Option<(String, String)> {
    let parts: Vec<&str> = rel.split('/').collect();
    match parts.as_slice() {
        ["data", domain, "demonstration", form @ ("demo2code" | "demonolang2code"), "latest", f]
            if f.ends_with("_demo.txt") =>
        {
            Some((domain.to_string(), form.to_string()))
        }
        ["data", domain, "prompt", form @ ("demo2code" | "demonolang2code"), .., f]
            if f.ends_with(".yaml") =>
        {
            Some((domain.to_string(), format!("{form} prompt")))
        }
        _ => None,
    }
}

#[test]
fn corpus_files_are_told_apart_by_content() {
    let Some(files) = corpus() else { return };
    let mut wrong = Vec::new();
    for (rel, text) in &files {
        let want = trajectory_file(rel).is_some();
        if looks_like_demo2code(text) != want {
            wrong.push(rel.clone());
        }
        if looks_like_video2demo(text) {
            wrong.push(format!("{rel} (Video2Demo)"));
        }
    }
    assert!(wrong.is_empty(), "misclassified: {wrong:#?}");
}

#[derive(Default)]
struct Row {
    files: usize,
    demos: usize,
    timesteps: usize,
    atoms: usize,
    clean: usize,
    diagnosed: usize,
    by_code: BTreeMap<String, usize>,
}

#[test]
fn corpus_trajectories_import_and_check() {
    let Some(files) = corpus() else { return };
    let mut rows: BTreeMap<(String, String), Row> = BTreeMap::new();
    let mut total = Row::default();
    let t = Instant::now();
    for (rel, text) in &files {
        let Some(key) = trajectory_file(rel) else {
            continue;
        };
        let r = Run::new(rel, text, import_demo2code);
        let row = rows.entry(key).or_default();
        let ds = r.demos();
        assert!(!ds.is_empty(), "{rel}: no demo");
        // Every state counted once: the starts of the first timesteps and
        // all the ends.
        let atoms: usize = ds
            .iter()
            .map(|d| {
                d.steps.first().map_or(0, |t| t.start.len())
                    + d.steps.iter().map(|t| t.end.len()).sum::<usize>()
            })
            .sum();
        let steps: usize = ds.iter().map(|d| d.steps.len()).sum();
        let diags = r.all();
        for x in [&mut *row, &mut total] {
            x.files += 1;
            x.demos += ds.len();
            x.timesteps += steps;
            x.atoms += atoms;
            if diags.is_empty() && r.report.unknown.is_empty() {
                x.clean += 1;
            } else {
                x.diagnosed += 1;
            }
            for d in &diags {
                let sev = if d.is_error() { "error" } else { "warning" };
                *x.by_code
                    .entry(format!("{} {sev}", d.code.as_str()))
                    .or_default() += 1;
            }
        }
        // A demonstration file: every predicate line is imported.
        if rel.ends_with("_demo.txt") {
            let lines = text
                .lines()
                .map(|l| l.trim().trim_end_matches("\"\"\""))
                .filter(|l| l.starts_with('\'') || l.contains("(`"))
                .count();
            assert_eq!(atoms, lines, "{rel}");
        }
    }
    println!(
        "imported and checked {} files in {:?}",
        total.files,
        t.elapsed()
    );
    let mut table = String::from(
        "domain       form                      files  demos  timesteps  atoms  clean  diagnosed  by code\n",
    );
    let line = |name: (&str, &str), r: &Row| {
        let codes: Vec<String> = r.by_code.iter().map(|(c, n)| format!("{c} ×{n}")).collect();
        format!(
            "{:<12} {:<24} {:>6} {:>6} {:>10} {:>6} {:>6} {:>10}  {}\n",
            name.0,
            name.1,
            r.files,
            r.demos,
            r.timesteps,
            r.atoms,
            r.clean,
            r.diagnosed,
            if codes.is_empty() {
                "-".to_string()
            } else {
                codes.join(", ")
            }
        )
    };
    for ((domain, form), r) in &rows {
        table.push_str(&line((domain, form), r));
    }
    table.push_str(&line(("total", ""), &total));
    insta::assert_snapshot!("corpus_summary", table);
}

#[test]
fn corpus_defects_are_diagnosed_at_the_exact_place() {
    let Some(files) = corpus() else { return };
    let mut seen = 0;
    for (rel, text) in &files {
        if trajectory_file(rel).is_none() {
            continue;
        }
        let r = Run::new(rel, text, import_demo2code);
        let errors: Vec<&Diagnostic> = r
            .parsed
            .diagnostics
            .iter()
            .filter(|d| d.is_error())
            .collect();
        // Every `is_on((` is an error at its second `(`, and there are no
        // other errors.
        let at: Vec<usize> = text
            .match_indices("is_on((`tap_1`)")
            .map(|(i, _)| i + 6)
            .collect();
        let got: Vec<usize> = errors.iter().map(|d| d.span.start as usize).collect();
        assert_eq!(got, at, "{rel}: {errors:#?}");
        for d in &errors {
            assert_eq!(d.code, Code::CodeSyntax);
            assert_eq!(r.slice(d.span), "(");
            let s = d.span.start as usize;
            assert_eq!(&text[s - 6..s + 9], "is_on((`tap_1`)");
            assert_eq!(d.help.as_deref(), Some("did you mean `is_on(`tap_1`)`?"));
        }
        seen += errors.len();
        // The warnings: a straight-quoted name and headers without `:`.
        for d in r.parsed.diagnostics.iter().filter(|d| !d.is_error()) {
            let under = r.slice(d.span);
            assert!(
                under == "'spoon_1'" || under == "State 7" || under == "State 8",
                "{rel}: {d:#?}"
            );
            if under == "'spoon_1'" {
                let s = d.span.start as usize;
                assert_eq!(&text[s - 9..d.span.end as usize + 1], "is_dirty('spoon_1')");
            }
        }
    }
    assert_eq!(
        seen, 8,
        "the two EPIC-Kitchens prompts have four `is_on((` each"
    );
}

// ====================================================================== robustness

fn pieces() -> impl Strategy<Value = String> {
    prop::collection::vec(
        prop_oneof![
            Just("State 2:\n".to_string()),
            Just("Initial State (State 1):\n".to_string()),
            Just("[Scenario 1]\n".to_string()),
            Just("[[Input Trajectory:]]\n".to_string()),
            Just("'a b' is on top of 'c'\n".to_string()),
            Just("'a' has not moved\n".to_string()),
            Just("is_in_hand(`x_1`)\n".to_string()),
            Just("is_on((`tap_1`)\n".to_string()),
            Just("Action: pick_up(`x`)\n".to_string()),
            Just("\"\"\"".to_string()),
            Just("\n".to_string()),
            Just("\u{2019}".to_string()),
            Just("\u{201c}".to_string()),
            Just("(".to_string()),
            Just(")".to_string()),
            Just("`".to_string()),
            Just("'".to_string()),
            Just("\\".to_string()),
            Just(" not ".to_string()),
            "[a-z_ ,]{0,6}",
            any::<String>(),
        ],
        0..24,
    )
    .prop_map(|v| v.concat())
}

/// A valid Video2Demo file with one piece of text put in somewhere.
fn json_mutants() -> impl Strategy<Value = String> {
    let base = r#"[{"timestep": 1, "start_states": ["human_is_holding('sp\u00f6on')", "hand_is_empty()"], "action": "pick_up(’cup’)", "end_states": ["not is_on((`t`)"]}, {"reason": "", "act": {"action": "open(\"d\")"}}]"#;
    (
        0..=base.len(),
        0..=8usize,
        prop_oneof![
            Just(String::new()),
            Just("(".to_string()),
            Just(")".to_string()),
            Just("'".to_string()),
            Just("\"".to_string()),
            Just("\\u2019".to_string()),
            Just("\u{2018}".to_string()),
            Just(",".to_string()),
            Just("]".to_string()),
            any::<String>(),
        ],
    )
        .prop_map(move |(at, cut, insert)| {
            let at = (0..=at)
                .rev()
                .find(|i| base.is_char_boundary(*i))
                .unwrap_or(0);
            let end = (at + cut).min(base.len());
            let end = (end..=base.len())
                .find(|i| base.is_char_boundary(*i))
                .unwrap_or(base.len());
            format!("{}{}{}", &base[..at], insert, &base[end..])
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(384))]

    #[test]
    fn arbitrary_text_never_panics_and_spans_stay_inside(
        text in prop_oneof![any::<String>(), pieces()],
    ) {
        // `Run::new` checks every span of the tree and the diagnostics, and
        // runs the checker and the demo checks on the result.
        let _ = Run::new("p.txt", &text, import_demo2code);
        let r = Run::new("p.json", &text, import_video2demo);
        assert_inside_json_strings(&text, r.f, &r.parsed);
    }

    #[test]
    fn broken_video2demo_json_never_panics(text in json_mutants()) {
        let r = Run::new("m.json", &text, import_video2demo);
        assert_inside_json_strings(&text, r.f, &r.parsed);
        let _ = Run::new("m.txt", &text, import_demo2code);
    }
}

/// A Demo2Code trace and the grasp program it imports as say the same: a
/// middle state is the end of one timestep and the start of the next in
/// the program, and its arity error (E0207: `is_empty` takes one argument)
/// is still one, not two.
#[test]
fn a_trace_and_its_imported_program_give_the_same_codes() {
    let trace = "State 1:\nis_empty(`hand_1`)\n\nState 2:\nis_in_hand(`sponge_1`)\nis_empty(`hand_1`, `sink_1`)\n\nState 3:\nis_in_hand(`bowl_1`)\n";
    let codes_of = |format: grasp_compiler::InputFormat, text: &str| {
        let mut s = Session::new();
        let f = s.add_file("t", text.to_string());
        let out = s.check_parsed(s.parse(f, format));
        let mut c: Vec<String> = out
            .diagnostics
            .iter()
            .map(|d| d.code.as_str().to_string())
            .collect();
        c.sort();
        c
    };
    let p = import_demo2code(FileId(0), trace);
    let program = grasp_compiler::fmt::format_file(&p.file, &p.comments);
    let direct = codes_of(grasp_compiler::InputFormat::Demo2Code, trace);
    assert_eq!(direct, ["E0207"]);
    assert_eq!(
        codes_of(grasp_compiler::InputFormat::Grasp, &program),
        direct,
        "{program}"
    );
}
