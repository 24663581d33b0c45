#![cfg(test)]
//! The LongVIL prediction importer: the real `Result.json` of the example
//! with its task (read from the shared corpus at test time, skipped when
//! absent), hand-written predictions for every sentence form and every
//! tolerated or rejected deviation, scale, and random input.

mod common;
use common::*;
use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::{Diagnostic, Severity};
use grasp_compiler::import::prediction::{
    import_prediction, import_prediction_with_task, load_task, looks_like_prediction, task_context,
    TaskContext,
};
use grasp_compiler::import::{import_longvil, looks_like_longvil};
use grasp_compiler::source::{FileId, Span};
use grasp_compiler::syntax::ast::{CodeExpr, Item, Plan, SceneEntry, Stmt};
use grasp_compiler::syntax::Parsed;
use grasp_compiler::Session;
use proptest::prelude::*;

const RESULT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../shared/corpus/longvil/output/data/example/example/example_clean/gpt-4o-gpt-4o/Result.json"
);
const TASK: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../shared/corpus/longvil/data/example/example/example.json"
);

/// A corpus file, or `None` (with a message) when the shared corpus is not
/// there.
fn corpus(path: &str) -> Option<String> {
    match std::fs::read_to_string(path) {
        Ok(t) => Some(t),
        Err(e) => {
            println!("skipping: {path} is not available ({e})");
            None
        }
    }
}

/// The real prediction and its task.
fn real() -> Option<(String, String)> {
    Some((corpus(RESULT)?, corpus(TASK)?))
}

/// A hand-written task: blocks, two boxes, a drawer and a banana.
const SMALL_TASK: &str = r#"{
  "id": "small",
  "object_list": ["green cuboid", "blue hexagonalprism", "purple triangularprism", "red cylinder",
                  "blue box", "white box", "drawer", "banana"],
  "positions": {
    "green cuboid": {"x": 0.3, "y": -0.3, "z": 0.03},
    "blue hexagonalprism": {"x": 0.3, "y": 0.0, "z": 0.03},
    "purple triangularprism": {"x": 0.3, "y": 0.3, "z": 0.03},
    "red cylinder": {"x": 0.5, "y": -0.3, "z": 0.03},
    "blue box": {"x": 0.5, "y": 0.0, "z": 0.06},
    "white box": {"x": 0.5, "y": 0.3, "z": 0.06},
    "drawer": {"x": 0.7, "y": 0.0, "z": 0.06},
    "banana": {"x": 0.7, "y": 0.4, "z": 0.02}
  },
  "action_sequences": ["pick('banana')", "place('white box', 'into')"],
  "code": ["p = getpos('banana')", "moveto(p)", "pick()"]
}"#;

/// A task with a single box, for names that are a part of an object's name.
const BOX_TASK: &str = r#"{"id": "boxes", "object_list": ["orange cube", "blue box", "blue hexagonalprism"],
  "positions": {"orange cube": {"x": 0.3, "y": 0, "z": 0.03}, "blue box": {"x": 0.5, "y": 0, "z": 0.06},
                "blue hexagonalprism": {"x": 0.3, "y": 0.3, "z": 0.03}}}"#;

// ------------------------------------------------------------------ setup

/// A session holding the task (when given) and the prediction, and the
/// imported program.
struct Imported {
    session: Session,
    parsed: Parsed,
}

fn import_in_session(task: Option<&str>, prediction: &str) -> Imported {
    let mut session = Session::new();
    let task_id = task.map(|t| session.add_file("task.json", t));
    let pred = session.add_file("prediction.json", prediction);
    let parsed = match (task_id, task) {
        (Some(id), Some(t)) => import_prediction_with_task(pred, prediction, id, t),
        _ => import_prediction(pred, prediction, None),
    };
    let imported = Imported { session, parsed };
    check_spans_in(&imported.session.sources, &imported.parsed).unwrap();
    imported
}

impl Imported {
    fn errors(&self) -> Vec<&Diagnostic> {
        self.parsed
            .diagnostics
            .iter()
            .filter(|d| d.is_error())
            .collect()
    }

    fn warnings(&self) -> Vec<&Diagnostic> {
        self.parsed
            .diagnostics
            .iter()
            .filter(|d| d.severity == Severity::Warning)
            .collect()
    }

    fn slice(&self, s: Span) -> &str {
        self.session.sources.slice(s)
    }

    /// (code, underlined text, message) of every diagnostic.
    fn diags(&self) -> Vec<(Code, String, String)> {
        self.parsed
            .diagnostics
            .iter()
            .map(|d| (d.code, self.slice(d.span).to_string(), d.message.clone()))
            .collect()
    }

    fn plan(&self) -> &Plan {
        self.parsed
            .file
            .items
            .iter()
            .find_map(|i| match i {
                Item::Plan(p) => Some(p),
                _ => None,
            })
            .expect("a plan")
    }

    fn code_steps(&self) -> usize {
        self.parsed
            .file
            .items
            .iter()
            .find_map(|i| match i {
                Item::Code(c) => Some(c.steps.len()),
                _ => None,
            })
            .unwrap_or(0)
    }

    /// The plan as `pick x` / `place x rel y` lines.
    fn steps(&self) -> Vec<String> {
        self.plan()
            .steps
            .iter()
            .map(|s| {
                let args: Vec<&str> = s.args.iter().map(|a| a.value.as_str()).collect();
                format!("{} {}", s.action.name, args.join(" / "))
            })
            .collect()
    }

    /// The checker's diagnostics for the imported program (type level).
    fn check(&self) -> Vec<Diagnostic> {
        self.session.check_parsed(self.parsed.clone()).diagnostics
    }

    fn check_errors(&self) -> Vec<String> {
        self.check()
            .iter()
            .filter(|d| d.is_error())
            .map(|d| format!("{} {} `{}`", d.code.as_str(), d.message, self.slice(d.span)))
            .collect()
    }

    /// Diagnostics as text: code, severity, message, the underlined text and
    /// the labels' texts, help.
    fn render_diags(&self, ds: &[&Diagnostic]) -> String {
        let mut out = String::new();
        for d in ds {
            let (l, c) = self.session.sources.line_col(d.span);
            out.push_str(&format!(
                "{} {} {}:{}:{}: {}\n  underlined: `{}`{}\n",
                d.severity.as_str(),
                d.code.as_str(),
                self.session.sources.name(d.span.file),
                l,
                c,
                d.message,
                self.slice(d.span),
                d.primary_label
                    .as_ref()
                    .map_or(String::new(), |m| format!(" ({m})"))
            ));
            for lab in &d.labels {
                let (l, c) = self.session.sources.line_col(lab.span);
                out.push_str(&format!(
                    "  also {l}:{c}: `{}` ({})\n",
                    self.slice(lab.span),
                    lab.message
                ));
            }
            if let Some(h) = &d.help {
                out.push_str(&format!("  help: {h}\n"));
            }
        }
        out
    }
}

// ------------------------------------------------------------------ spans

/// A prediction JSON from sentences and code strings.
fn prediction(sentences: &[&str], code: &[&str]) -> String {
    serde_json::json!({ "action_sequences": sentences, "code": code }).to_string()
}

/// Code for `pick x` then `place x rel y`.
fn pick_place(x: &str, rel: &str, y: &str) -> String {
    format!("p = getpos('{x}')\nmoveto(p)\npick()\nt = getpos('{y}', '{rel}')\nmoveto(t)\nplace()")
}

// ------------------------------------------------------------------ the real prediction

#[test]
fn imports_the_real_prediction_with_its_task() {
    let Some((pred, task)) = real() else { return };
    assert!(looks_like_prediction(&pred));
    assert!(!looks_like_prediction(&task));
    // The task sniffer also accepts the prediction (it has
    // `action_sequences`): callers ask `looks_like_prediction` first.
    assert!(looks_like_longvil(&pred) && looks_like_longvil(&task));

    let im = import_in_session(Some(&task), &pred);
    assert!(im.errors().is_empty(), "{:#?}", im.errors());
    assert_eq!(
        im.steps(),
        [
            "pick green cuboid",
            "place green cuboid / front / blue hexagonalprism",
            "pick purple triangularprism",
            "place purple triangularprism / left / blue hexagonalprism",
            "pick red cylinder",
            "place red cylinder / right / purple triangularprism",
        ]
    );
    let plan = im.plan();
    let numbers: Vec<u32> = plan.steps.iter().map(|s| s.number.value).collect();
    assert_eq!(numbers, [1, 2, 3, 4, 5, 6]);
    // Spans: the words of the sentence, in the prediction file.
    let pred_file = plan.span.file;
    assert_eq!(
        im.slice(plan.steps[0].span),
        "A hand picks up the green cuboid"
    );
    assert_eq!(im.slice(plan.steps[0].action.span), "picks up");
    assert_eq!(im.slice(plan.steps[0].args[0].span), "green cuboid");
    assert_eq!(
        im.slice(plan.steps[1].span),
        "places it in front of the blue hexagonal prism"
    );
    assert_eq!(im.slice(plan.steps[1].args[0].span), "it");
    assert_eq!(im.slice(plan.steps[1].args[1].span), "in front of");
    assert_eq!(im.slice(plan.steps[1].args[2].span), "blue hexagonal prism");
    assert_eq!(im.slice(plan.steps[3].args[1].span), "to the left of");
    assert_eq!(im.slice(plan.steps[5].args[1].span), "to the right of");
    // The scene comes from the task file, with its spans there.
    let Some(Item::Scene(scene)) = im.parsed.file.items.get(1) else {
        panic!("{:#?}", im.parsed.file.items)
    };
    assert_ne!(scene.span.file, pred_file);
    assert_eq!(scene.entries.len(), 4);

    // Warnings name the approximate resolutions.
    let warnings = im.warnings();
    let messages: Vec<&str> = warnings.iter().map(|d| d.message.as_str()).collect();
    assert_eq!(
        messages,
        [
            "`blue hexagonal prism` taken as `blue hexagonalprism`",
            "`purple triangular prism` taken as `purple triangularprism`",
        ]
    );
    assert_eq!(im.slice(warnings[0].span), "blue hexagonal prism");
    assert_eq!(warnings[0].labels.len(), 1);
    assert_eq!(im.slice(warnings[0].labels[0].span), "blue hexagonal prism");

    // Six code steps, numbered like the plan.
    assert_eq!(im.code_steps(), 6);
    let Some(Item::Code(code)) = im.parsed.file.items.last() else {
        panic!()
    };
    for (i, s) in code.steps.iter().enumerate() {
        assert_eq!(s.number.value as usize, i + 1);
        assert_eq!(s.body.len(), 3);
    }
    assert_eq!(
        im.slice(code.steps[1].body[0].span()),
        "blue_hexagonalprism_front=getpos('blue hexagonalprism','front')"
    );

    // The checker accepts the program.
    let errors = im.check_errors();
    assert!(errors.is_empty(), "{errors:#?}");

    let program = grasp_compiler::fmt::format_file(&im.parsed.file, &im.parsed.comments);
    insta::assert_snapshot!("real_prediction_program", program);
    insta::assert_snapshot!("real_prediction_warnings", im.render_diags(&warnings));
}

#[test]
fn the_real_prediction_without_its_task() {
    let Some((pred, _)) = real() else { return };
    let im = import_in_session(None, &pred);
    assert!(im.errors().is_empty(), "{:#?}", im.errors());
    let Some(Item::Scene(scene)) = im.parsed.file.items.get(1) else {
        panic!()
    };
    let names: Vec<(&str, &str)> = scene
        .entries
        .iter()
        .map(|e| match e {
            SceneEntry::Object(o) => (o.name.value.as_str(), o.kind.name.as_str()),
            other => panic!("{other:?}"),
        })
        .collect();
    // The code's names, in order; the sentences' names resolve to them.
    assert_eq!(
        names,
        [
            ("green cuboid", "cuboid"),
            ("blue hexagonalprism", "hexagonalprism"),
            ("purple triangularprism", "triangularprism"),
            ("red cylinder", "cylinder"),
        ]
    );
    assert_eq!(im.steps().len(), 6);
    let messages: Vec<&str> = im.warnings().iter().map(|d| d.message.as_str()).collect();
    assert!(
        messages[0].contains("positions are unknown"),
        "{messages:#?}"
    );
    assert!(messages.contains(&"`blue hexagonal prism` taken as `blue hexagonalprism`"));
    assert!(im.check_errors().is_empty(), "{:#?}", im.check_errors());
}

#[test]
fn bundled_prediction_and_task() {
    let (pred, task) = real().unwrap_or_else(|| {
        (
            prediction(
                &["A hand picks up the banana and then places it into the white box."],
                &[&pick_place("banana", "into", "white box")],
            ),
            SMALL_TASK.to_string(),
        )
    });
    let separate = import_in_session(Some(&task), &pred).steps();
    // Layout 1: {"task": …, "prediction": …}.
    let text = format!("{{\"task\": {task},\n \"prediction\": {pred}}}");
    assert!(looks_like_prediction(&text));
    let im = import_in_session(None, &text);
    assert!(im.errors().is_empty(), "{:#?}", im.errors());
    assert_eq!(im.steps(), separate);
    assert!(im.check_errors().is_empty(), "{:#?}", im.check_errors());
    // The scene's spans point at the task inside the bundle.
    let Some(Item::Scene(scene)) = im.parsed.file.items.get(1) else {
        panic!()
    };
    let SceneEntry::Object(o) = &scene.entries[0] else {
        panic!()
    };
    assert_eq!(im.slice(o.name.span), o.name.value);

    // Layout 2: the task's fields plus predicted_action_sequences / predicted_code.
    let pv: serde_json::Value = serde_json::from_str(&pred).unwrap();
    let mut tv: serde_json::Value = serde_json::from_str(&task).unwrap();
    tv["predicted_action_sequences"] = pv["action_sequences"].clone();
    tv["predicted_code"] = pv["code"].clone();
    let text = serde_json::to_string_pretty(&tv).unwrap();
    assert!(looks_like_prediction(&text));
    let im = import_in_session(None, &text);
    assert!(im.errors().is_empty(), "{:#?}", im.errors());
    assert_eq!(im.steps(), separate);
    assert!(im.check_errors().is_empty(), "{:#?}", im.check_errors());
}

#[test]
fn task_context_from_a_task() {
    let ctx: TaskContext = load_task(FileId(3), SMALL_TASK).unwrap();
    assert_eq!(ctx.objects.len(), 8);
    assert_eq!(ctx.objects[0].name.value, "green cuboid");
    assert_eq!(ctx.objects[0].at, Some([0.3, -0.3, 0.03]));
    assert_eq!(ctx.scene.name.as_ref().unwrap().value, "small");
    assert!(ctx.diagnostics.is_empty());
    // The same through `task_context`.
    let again = task_context(&import_longvil(FileId(3), SMALL_TASK)).unwrap();
    assert_eq!(again.objects.len(), 8);
    // A task whose ground-truth code is broken still gives a clean context.
    let broken = SMALL_TASK.replace("\"pick()\"", "\"pick(\"");
    let ctx = load_task(FileId(3), &broken).unwrap();
    assert!(ctx.diagnostics.is_empty(), "{:#?}", ctx.diagnostics);
    // No scene, no context.
    assert!(load_task(FileId(3), "[]").is_err());
}

// ------------------------------------------------------------------ sentence forms

#[test]
fn every_sentence_form() {
    let cases: &[(&str, &[&str], &str)] = &[
        (
            "A hand picks up the green cuboid and then places it in front of the red cylinder.",
            &["pick green cuboid", "place green cuboid / front / red cylinder"],
            "p = getpos('green cuboid')\nmoveto(p)\npick()\nt = getpos('red cylinder', 'front')\nmoveto(t)\nplace()",
        ),
        (
            "picks banana and puts it behind the blue box",
            &["pick banana", "place banana / behind / blue box"],
            "",
        ),
        (
            "The hand grasps the red cylinder, then moves it to the left of the green cuboid.",
            &["pick red cylinder", "place red cylinder / left / green cuboid"],
            "",
        ),
        (
            "Grabs the purple triangularprism and sets it right of the banana.",
            &["pick purple triangularprism", "place purple triangularprism / right / banana"],
            "",
        ),
        (
            "A hand takes the banana and drops it into the white box.",
            &["pick banana", "place banana / into / white box"],
            "",
        ),
        (
            "The robot arm lifts the red cylinder up and stacks it on top of the blue hexagonalprism.",
            &["pick red cylinder", "place red cylinder / top / blue hexagonalprism"],
            "",
        ),
        (
            "A hand picks up the green cuboid.",
            &["pick green cuboid"],
            "",
        ),
        (
            "A hand places it onto the blue hexagonalprism.",
            &["place green cuboid / top / blue hexagonalprism"],
            "",
        ),
        (
            "Picks up purple triangularprism and then places it atop green cuboid.",
            &["pick purple triangularprism", "place purple triangularprism / top / green cuboid"],
            "",
        ),
        (
            "A hand picks up the banana and then places it on the red cylinder.",
            &["pick banana", "place banana / top / red cylinder"],
            "",
        ),
        (
            "A hand picks up the banana and then places it inside the blue box.",
            &["pick banana", "place banana / into / blue box"],
            "",
        ),
        (
            "A hand picks up the red cylinder and then places it in the white box.",
            &["pick red cylinder", "place red cylinder / into / white box"],
            "",
        ),
        (
            "A hand picks up the banana and then places it in back of the drawer.",
            &["pick banana", "place banana / behind / drawer"],
            "",
        ),
        (
            "A hand picks up green cuboid and then places to the right of banana.",
            &["pick green cuboid", "place green cuboid / right / banana"],
            "",
        ),
        (
            "A hand picks up the red cylinder and then places it the left of the banana.",
            &["pick red cylinder", "place red cylinder / left / banana"],
            "",
        ),
        (
            "Then the hand puts the red cylinder down in front of the drawer.",
            &["place red cylinder / front / drawer"],
            "",
        ),
        ("A hand opens the drawer.", &["open drawer"], ""),
        ("A hand closes the drawer.", &["close drawer"], ""),
        (
            "2. Picks up the green cuboid and places it to the right of the banana. Then picks up the banana and places it into the white box.",
            &[
                "pick green cuboid",
                "place green cuboid / right / banana",
                "pick banana",
                "place banana / into / white box",
            ],
            "",
        ),
    ];
    let sentences: Vec<&str> = cases.iter().map(|c| c.0).collect();
    // Code per sentence, generated from the expected steps.
    let code: Vec<String> = cases
        .iter()
        .map(|(_, steps, given)| {
            if !given.is_empty() {
                return (*given).to_string();
            }
            steps
                .iter()
                .map(|s| {
                    let (action, rest) = s.split_once(' ').unwrap();
                    let args: Vec<&str> = rest.split(" / ").collect();
                    match (action, args.as_slice()) {
                        ("pick", [x]) => format!("moveto(getpos('{x}'))\npick()"),
                        ("place", [_, rel, y]) => {
                            format!("moveto(getpos('{y}', '{rel}'))\nplace()")
                        }
                        (a, [x]) => format!("moveto(getpos('{x}'))\n{a}()"),
                        _ => panic!("{s}"),
                    }
                })
                .collect::<Vec<_>>()
                .join("\n")
        })
        .collect();
    let code_refs: Vec<&str> = code.iter().map(String::as_str).collect();
    let im = import_in_session(Some(SMALL_TASK), &prediction(&sentences, &code_refs));
    assert!(im.errors().is_empty(), "{:#?}", im.diags());
    assert!(im.warnings().is_empty(), "{:#?}", im.diags());
    let want: Vec<String> = cases
        .iter()
        .flat_map(|c| c.1.iter().map(|s| (*s).to_string()))
        .collect();
    assert_eq!(im.steps(), want);
    assert_eq!(im.code_steps(), want.len());
    let numbers: Vec<u32> = im.plan().steps.iter().map(|s| s.number.value).collect();
    assert_eq!(numbers, (1..=want.len() as u32).collect::<Vec<_>>());
    let errors = im.check_errors();
    assert!(errors.is_empty(), "{errors:#?}");
}

#[test]
fn frames_and_remarks() {
    let text = prediction(
        &["A hand picks up the banana and then places it into the white box. (Frames 19,47,61) [The banana is inside the box.]"],
        &[&pick_place("banana", "into", "white box")],
    );
    let im = import_in_session(Some(SMALL_TASK), &text);
    assert!(im.errors().is_empty(), "{:#?}", im.diags());
    let frames: Vec<Vec<u32>> = im
        .plan()
        .steps
        .iter()
        .map(|s| {
            s.frames
                .as_ref()
                .unwrap()
                .frames
                .iter()
                .map(|f| f.value)
                .collect()
        })
        .collect();
    assert_eq!(frames, [vec![19, 47, 61], vec![19, 47, 61]]);
    let w = im.warnings();
    assert_eq!(w.len(), 1, "{:#?}", im.diags());
    assert_eq!(im.slice(w[0].span), "[The banana is inside the box.]");
    let program = grasp_compiler::fmt::format_file(&im.parsed.file, &im.parsed.comments);
    assert!(program.contains("@frames(19, 47, 61)"), "{program}");
}

#[test]
fn call_form_entries_are_read_too() {
    let text = serde_json::json!({
        "action_sequences": ["pick('banana')", "place('white box','into')"],
        "code": ["moveto(getpos('banana'))\npick()", "moveto(getpos('white box', 'into'))\nplace()"],
    })
    .to_string();
    let im = import_in_session(Some(SMALL_TASK), &text);
    assert!(im.errors().is_empty(), "{:#?}", im.diags());
    assert_eq!(
        im.steps(),
        ["pick banana", "place banana / into / white box"]
    );
    assert!(im.check_errors().is_empty(), "{:#?}", im.check_errors());
}

// ------------------------------------------------------------------ tolerated input

#[test]
fn code_fences_and_markers_are_removed() {
    let text = prediction(
        &[
            "A hand picks up the banana and then places it into the white box.",
            "A hand picks up the green cuboid and then places it behind the red cylinder.",
        ],
        &[
            "```python\np = getpos('banana')\nmoveto(p)\npick()\nt = getpos('white box', 'into')\nmoveto(t)\nplace()\n```",
            "<begin_code>\np = getpos('green cuboid')\nmoveto(p)\npick()\nt = getpos('red cylinder', 'behind')\nmoveto(t)\nplace()\n<end_code>",
        ],
    );
    let im = import_in_session(Some(SMALL_TASK), &text);
    assert!(im.errors().is_empty(), "{:#?}", im.diags());
    // One warning for the file, every fence and marker labelled.
    let warnings = im.warnings();
    assert_eq!(warnings.len(), 1, "{warnings:#?}");
    let d = warnings[0];
    assert_eq!(d.message, "code fences and markers removed (4)");
    let mut labelled = vec![(im.slice(d.span), d.primary_label.as_deref().unwrap())];
    labelled.extend(
        d.labels
            .iter()
            .map(|l| (im.slice(l.span), l.message.as_str())),
    );
    assert_eq!(
        labelled,
        [
            ("```python", "a fence for `python` is not code"),
            ("```", "a fence is not code"),
            ("<begin_code>", "`<begin_code>` is not code"),
            ("<end_code>", "`<end_code>` is not code"),
        ]
    );
    assert_eq!(im.code_steps(), 4);
    assert!(im.check_errors().is_empty(), "{:#?}", im.check_errors());
}

#[test]
fn typographic_quotes_and_odd_spaces() {
    let text = prediction(
        &["A hand picks up the banana and then places it into the white box."],
        &["p = getpos(\u{2018}banana\u{2019})\nmoveto(p)\u{a0}\npick()\nt = getpos(\u{201c}white box\u{201d},  'into')\nmoveto( t )\nplace()"],
    );
    let im = import_in_session(Some(SMALL_TASK), &text);
    assert!(im.errors().is_empty(), "{:#?}", im.diags());
    let w = im.warnings();
    assert_eq!(w.len(), 2, "{:#?}", im.diags());
    let quotes = w
        .iter()
        .find(|d| d.message.contains("typographic"))
        .unwrap();
    let underlined: Vec<&str> = std::iter::once(quotes.span)
        .chain(quotes.labels.iter().map(|l| l.span))
        .map(|s| im.slice(s))
        .collect();
    assert_eq!(underlined, ["\u{2018}", "\u{2019}", "\u{201c}", "\u{201d}"]);
    // The names inside are exact, and point into the file.
    let Some(Item::Code(code)) = im.parsed.file.items.last() else {
        panic!()
    };
    let Stmt::Let {
        value: CodeExpr::Call { args, .. },
        ..
    } = &code.steps[0].body[0]
    else {
        panic!()
    };
    let CodeExpr::Str(n) = &args[0] else { panic!() };
    assert_eq!((n.value.as_str(), im.slice(n.span)), ("banana", "banana"));
    let Stmt::Let { span, .. } = &code.steps[1].body[0] else {
        panic!()
    };
    assert_eq!(
        im.slice(*span),
        "t = getpos(\u{201c}white box\u{201d},  'into')"
    );
    assert!(im.check_errors().is_empty(), "{:#?}", im.check_errors());
}

#[test]
fn names_that_are_part_of_an_object_name() {
    let text = prediction(
        &[
            "A hand picks up the Orange Cube and then places it into the box.",
            "A hand picks up the orange cube and then places it to the left of the hexagonal prism.",
        ],
        &[
            &pick_place("orange cube", "into", "box"),
            &pick_place("orange cube", "left", "blue hexagonalprism"),
        ],
    );
    let im = import_in_session(Some(BOX_TASK), &text);
    assert!(im.errors().is_empty(), "{:#?}", im.diags());
    assert_eq!(
        im.steps(),
        [
            "pick orange cube",
            "place orange cube / into / blue box",
            "pick orange cube",
            "place orange cube / left / blue hexagonalprism",
        ]
    );
    let w = im.warnings();
    let got: Vec<(&str, Vec<&str>)> = w
        .iter()
        .map(|d| {
            (
                d.message.as_str(),
                std::iter::once(d.span)
                    .chain(d.labels.iter().map(|l| l.span))
                    .map(|s| im.slice(s))
                    .collect(),
            )
        })
        .collect();
    assert_eq!(
        got,
        [
            ("`Orange Cube` taken as `orange cube`", vec!["Orange Cube"]),
            (
                "`hexagonal prism` taken as `blue hexagonalprism`",
                vec!["hexagonal prism"]
            ),
            // The second place is the code's `getpos('box', 'into')`.
            ("`box` taken as `blue box`", vec!["box", "box"]),
        ]
    );
    assert!(w[2].help.as_deref().unwrap().contains("used 2 times"));
    assert!(im.check_errors().is_empty(), "{:#?}", im.check_errors());
    insta::assert_snapshot!("approximate_names", im.render_diags(&w));
}

// ------------------------------------------------------------------ rejected input

#[test]
fn ambiguous_name_lists_the_candidates() {
    let text = prediction(
        &["A hand picks up the banana and then places it into the box."],
        &[&pick_place("banana", "into", "box")],
    );
    let im = import_in_session(Some(SMALL_TASK), &text);
    let ds = im.diags();
    let errors: Vec<(Code, &str)> = ds
        .iter()
        .filter(|d| d.0 == Code::UnknownName)
        .map(|d| (d.0, d.1.as_str()))
        .collect();
    assert_eq!(
        errors,
        [(Code::UnknownName, "box"), (Code::UnknownName, "box")],
        "{ds:#?}"
    );
    let d = im.errors()[0];
    assert_eq!(d.message, "unknown object `box`");
    assert_eq!(
        d.primary_label.as_deref(),
        Some("could be `blue box` or `white box`")
    );
    // The checker's own report of the same names is merged with these (it
    // adds only that the variable `t` was never bound), and the two places
    // of the one unknown name are one diagnostic.
    let checked: Vec<String> = im.check_errors();
    assert_eq!(
        checked,
        [
            "E0201 unknown object `box` `box`",
            "E0201 unknown name `t` `t`"
        ]
    );
    insta::assert_snapshot!("ambiguous_name", im.render_diags(&im.errors()));
}

#[test]
fn unknown_name_lists_the_objects() {
    let text = prediction(
        &["A hand picks up the yellow star and then places it in front of the banana."],
        &[&pick_place("yellow star", "front", "banana")],
    );
    let im = import_in_session(Some(SMALL_TASK), &text);
    let errors = im.errors();
    assert_eq!(errors.len(), 2, "{:#?}", im.diags());
    assert_eq!(errors[0].message, "unknown object `yellow star`");
    assert_eq!(im.slice(errors[0].span), "yellow star");
    let help = errors[0].help.as_deref().unwrap();
    assert!(
        help.contains("`green cuboid`") && help.contains("`banana`"),
        "{help}"
    );
    // The place's implicit object points at the unknown name too, so the
    // checker's reports merge with the importer's, into one per name.
    assert_eq!(
        im.check_errors(),
        [
            "E0201 unknown object `yellow star` `yellow star`",
            "E0201 unknown name `p` `p`"
        ]
    );
}

#[test]
fn unparseable_sentences() {
    let text = prediction(
        &[
            "A hand places it in front of the drawer.",
            "A hand waves at the camera.",
            "A hand picks up the banana and then places it between the boxes.",
            "A hand picks up the banana and then places it on top of.",
            "",
            // After a sentence that could not be read, what is held is
            // unknown: this place is left out without another error.
            "A hand places it behind the drawer.",
        ],
        &["", "", "", "", "", ""],
    );
    let im = import_in_session(Some(SMALL_TASK), &text);
    assert!(im.plan().steps.is_empty());
    let errors = im.errors();
    let got: Vec<(&str, &str, Option<&str>)> = errors
        .iter()
        .map(|d| {
            (
                d.message.as_str(),
                im.slice(d.span),
                d.labels.first().map(|l| im.slice(l.span)),
            )
        })
        .collect();
    assert_eq!(got.len(), 5, "{got:#?}");
    assert!(got[0].0.contains("nothing is held"), "{got:#?}");
    assert_eq!(got[0].2, Some("it"));
    let got = &got[1..];
    assert_eq!(
        got[0],
        (
            "cannot read plan sentence 2: expected an action such as `picks up`, `places`, `opens` or `closes` after `A hand`, found `waves`",
            "A hand waves at the camera.",
            Some("waves")
        )
    );
    assert!(
        got[1].0.contains("expected where `places` puts it"),
        "{got:#?}"
    );
    assert_eq!(got[1].2, Some("between the boxes"));
    assert!(
        got[2]
            .0
            .contains("expected the reference object after `on top of`"),
        "{got:#?}"
    );
    assert!(got[3].0.contains("the sentence is empty"), "{got:#?}");
    for d in &errors {
        assert_eq!(d.code, Code::BadAction);
        let help = d.help.as_deref().unwrap();
        assert!(
            help.contains("to the left of") && help.contains("picks [up] X"),
            "{help}"
        );
    }
    insta::assert_snapshot!("unparseable_sentences", im.render_diags(&errors));
}

#[test]
fn empty_plan() {
    let im = import_in_session(Some(SMALL_TASK), r#"{"action_sequences": [], "code": []}"#);
    let ds = im.diags();
    assert_eq!(
        ds,
        [(
            Code::BadAction,
            "[]".to_string(),
            "the prediction describes no actions".to_string()
        )]
    );
    let im = import_in_session(Some(SMALL_TASK), "{}");
    assert_eq!(
        im.diags()[0].2,
        "the prediction has neither `action_sequences` nor `code`"
    );
}

#[test]
fn code_and_sentences_must_match() {
    // Fewer code strings than sentences.
    let text = prediction(
        &[
            "A hand picks up the banana and then places it into the white box.",
            "A hand picks up the green cuboid and then places it behind the red cylinder.",
        ],
        &[&pick_place("banana", "into", "white box")],
    );
    let im = import_in_session(Some(SMALL_TASK), &text);
    let ds = im.diags();
    assert_eq!(ds.len(), 1, "{ds:#?}");
    assert_eq!(ds[0].0, Code::StepMismatch);
    assert_eq!(
        ds[0].2,
        "the prediction has 2 sentences (4 plan steps) but 1 code entry (2 code steps)"
    );
    // A code string without its place.
    let text = prediction(
        &["A hand picks up the banana and then places it into the white box."],
        &["p = getpos('banana')\nmoveto(p)\npick()\nt = getpos('white box', 'into')\nmoveto(t)"],
    );
    let im = import_in_session(Some(SMALL_TASK), &text);
    let ds = im.diags();
    assert_eq!(ds.len(), 1, "{ds:#?}");
    assert_eq!(
        (ds[0].0, ds[0].2.as_str()),
        (
            Code::StepMismatch,
            "code entry 1 has 1 action step but sentence 1 describes 2 steps"
        )
    );
    // The code laid out one line per entry, with as many steps: fine.
    let lines: Vec<&str> = "p = getpos('banana')\nmoveto(p)\npick()\nt = getpos('white box', 'into')\nmoveto(t)\nplace()"
        .lines()
        .collect();
    let text = prediction(
        &["A hand picks up the banana and then places it into the white box."],
        &lines,
    );
    let im = import_in_session(Some(SMALL_TASK), &text);
    assert!(im.diags().is_empty(), "{:#?}", im.diags());
    assert_eq!(im.code_steps(), 2);
}

#[test]
fn truncated_json() {
    let im = import_in_session(
        Some(SMALL_TASK),
        r#"{"action_sequences": ["A hand picks up"#,
    );
    let ds = im.diags();
    assert_eq!(ds.len(), 1, "{ds:#?}");
    assert_eq!(ds[0].0, Code::JsonSyntax);
    // The task's scene is kept.
    assert!(matches!(im.parsed.file.items.get(1), Some(Item::Scene(_))));
    // Cut inside a string: an error. Cut after the last string: the lenient
    // reader closes the lists and objects, with a warning saying so.
    let text = prediction(
        &["A hand picks up the banana and then places it into the white box."],
        &[&pick_place("banana", "into", "white box")],
    );
    let cut = &text[..text.len() - 2];
    let im = import_in_session(Some(SMALL_TASK), cut);
    assert!(im.errors().is_empty(), "{:#?}", im.diags());
    assert!(
        im.warnings()
            .iter()
            .any(|d| d.message.contains("assumed") && d.span.start as usize == cut.len()),
        "{:#?}",
        im.diags()
    );
    assert_eq!(im.steps().len(), 2);
    if let Some((pred, task)) = real() {
        for cut in [pred.len() / 3, pred.len() / 2] {
            let im = import_in_session(Some(&task), &pred[..cut]);
            let ds = im.diags();
            assert!(ds.iter().any(|d| d.0 == Code::JsonSyntax), "{cut}: {ds:#?}");
        }
        let im = import_in_session(Some(&task), &pred[..pred.len() - 2]);
        assert!(im.errors().is_empty(), "{:#?}", im.diags());
        assert_eq!(im.steps().len(), 6);
    }
}

#[test]
fn binary_garbage() {
    let mut bytes: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    bytes.splice(0..0, b"{\"action_sequences\": [\"".iter().copied());
    let mut session = Session::new();
    let (file, bad_utf8) = session.add_bytes("garbage.json", bytes);
    assert!(bad_utf8.is_some());
    let text = session.sources.text(file).to_string();
    let p = import_prediction(file, &text, None);
    check_spans_in(&session.sources, &p).unwrap();
    assert!(p.has_errors());
    // Not even JSON.
    let p = import_prediction(file, "\u{0}\u{1}\u{fffd}PNG\r\n", None);
    assert!(p.has_errors());
    // Wrong shapes.
    for text in [
        "[1, 2]",
        "\"A hand picks up the banana.\"",
        r#"{"action_sequences": 3, "code": {"a": 1}}"#,
        r#"{"action_sequences": [1, null], "code": [true]}"#,
        r#"{"prediction": 5}"#,
        r#"{"task": [], "prediction": {"action_sequences": ["A hand picks up x."]}}"#,
    ] {
        let mut s = Session::new();
        let f = s.add_file("p.json", text);
        let p = import_prediction(f, text, None);
        check_spans_in(&s.sources, &p).unwrap();
        assert!(
            p.diagnostics
                .iter()
                .any(|d| d.code == Code::JsonShape && d.is_error()),
            "{text}: {:#?}",
            p.diagnostics
        );
    }
}

#[test]
fn a_hundred_thousand_sentences() {
    let mut session = Session::new();
    let task = session.add_file("task.json", SMALL_TASK);
    let ctx = load_task(task, SMALL_TASK).unwrap();
    let sentence =
        "A hand picks up the green cuboid and then places it in front of the blue hexagonal prism.";
    let code = pick_place("green cuboid", "front", "blue hexagonalprism");

    // 100 000 sentences (the plan alone).
    let n = 100_000;
    let text = serde_json::json!({ "action_sequences": vec![sentence; n] }).to_string();
    let pred = session.add_file("prediction.json", text.clone());
    let t = std::time::Instant::now();
    let p = import_prediction(pred, &text, Some(&ctx));
    let elapsed = t.elapsed();
    println!(
        "imported {n} sentences ({} MB) in {elapsed:?}",
        text.len() / 1_000_000
    );
    assert!(!p.has_errors());
    let Some(Item::Plan(plan)) = p.file.items.get(2) else {
        panic!()
    };
    assert_eq!(plan.steps.len(), 2 * n);
    assert_eq!(plan.steps.last().unwrap().number.value as usize, 2 * n);
    // One warning for the approximate name, however often it is used.
    let w: Vec<&Diagnostic> = p
        .diagnostics
        .iter()
        .filter(|d| d.severity == Severity::Warning)
        .collect();
    assert_eq!(w.len(), 1);
    assert!(w[0].labels.len() < 10);
    assert!(w[0].help.as_deref().unwrap().contains("used 100000 times"));
    assert!(elapsed.as_secs() < 30, "{elapsed:?}");

    // 10 000 sentences with their code (60 000 lines of Python).
    let n = 10_000;
    let text = prediction(&vec![sentence; n], &vec![code.as_str(); n]);
    let pred = session.add_file("prediction2.json", text.clone());
    let t = std::time::Instant::now();
    let p = import_prediction(pred, &text, Some(&ctx));
    let elapsed = t.elapsed();
    println!("imported {n} sentences with their code in {elapsed:?}");
    assert!(!p.has_errors());
    let Some(Item::Code(code)) = p.file.items.last() else {
        panic!()
    };
    assert_eq!(code.steps.len(), 2 * n);
    assert!(elapsed.as_secs() < 60, "{elapsed:?}");
}

#[test]
fn pathological_inputs_stay_linear() {
    let t = std::time::Instant::now();
    // One sentence with a long run of connectives and words.
    let long = format!(
        "A hand picks up the banana {}and then places it on the {}box.",
        "and then ".repeat(20_000),
        "very ".repeat(20_000)
    );
    let im = import_in_session(Some(SMALL_TASK), &prediction(&[&long], &[]));
    assert!(im.errors().iter().any(|d| d.code == Code::UnknownName));
    // Many distinct names without a task, all sharing a word.
    let sentences: Vec<String> = (0..20_000)
        .map(|i| format!("A hand picks up the cube {i} and then places it on the cube."))
        .collect();
    let refs: Vec<&str> = sentences.iter().map(String::as_str).collect();
    let im = import_in_session(None, &prediction(&refs, &[]));
    let ambiguous: Vec<&Diagnostic> = im
        .errors()
        .into_iter()
        .filter(|d| d.code == Code::UnknownName)
        .collect();
    // The first `the cube` is the first object's name cut short (a warning);
    // every later one could be several.
    assert_eq!(ambiguous.len(), 19_999);
    let label = ambiguous.last().unwrap().primary_label.as_deref().unwrap();
    assert!(label.ends_with("`cube 7` or 19992 more"), "{label}");
    // One code string with many lines.
    let code = "moveto(getpos('banana'))\npick()\n".repeat(5_000);
    let im = import_in_session(None, &prediction(&[], &[&code]));
    assert_eq!(im.code_steps(), 5_000);
    println!("pathological inputs in {:?}", t.elapsed());
    assert!(t.elapsed().as_secs() < 60);
}

// ------------------------------------------------------------------ properties

/// Characters that matter to JSON, the sentence reader and the Python reader.
const ALPHABET: &[char] = &[
    '{', '}', '[', ']', '(', ')', '"', '\\', ',', ':', '\'', '=', '#', ';', '.', '-', ' ', '\n',
    '`', '<', '>', '\u{2018}', '\u{2019}', '\u{201c}', '\u{a0}', 'a', 'e', 'x', '0', '9', 'é',
    '😀', '\u{0}', '\u{feff}',
];

/// Words of the sentence language, to reach deep into the reader.
const WORDS: &[&str] = &[
    "A",
    "hand",
    "picks",
    "up",
    "the",
    "and",
    "then",
    "places",
    "it",
    "in",
    "front",
    "of",
    "to",
    "left",
    "right",
    "on",
    "top",
    "into",
    "behind",
    "opens",
    "closes",
    "drawer",
    "box",
    "blue",
    "white",
    "banana",
    "green",
    "cuboid",
    "hexagonal",
    "prism",
    "(Frames",
    "1,",
    "2)",
    "[x]",
    ".",
    ",",
    "1.",
    "Step",
    "puts",
    "down",
    "them",
];

fn soup() -> impl Strategy<Value = String> {
    proptest::collection::vec(proptest::sample::select(ALPHABET), 0..100)
        .prop_map(|cs| cs.into_iter().collect())
}

fn sentence_soup() -> impl Strategy<Value = String> {
    proptest::collection::vec(proptest::sample::select(WORDS), 0..24).prop_map(|ws| ws.join(" "))
}

fn check_all(task: Option<&str>, text: &str) -> Result<(), String> {
    let mut session = Session::new();
    let task_id = task.map(|t| session.add_file("task.json", t));
    let file = session.add_file("p.json", text);
    let p = match (task_id, task) {
        (Some(id), Some(t)) => import_prediction_with_task(file, text, id, t),
        _ => import_prediction(file, text, None),
    };
    check_spans_in(&session.sources, &p)?;
    // The checker copes with whatever was imported.
    let out = session.check_parsed(p);
    for d in &out.diagnostics {
        let s = session.sources.get(d.span.file).map(|f| f.text.len());
        if s.is_none_or(|len| d.span.end as usize > len) {
            return Err(format!("checker span outside its file: {d:?}"));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_never_panics(text in ".{0,200}") {
        prop_assert!(check_all(Some(SMALL_TASK), &text).is_ok());
        prop_assert!(check_all(None, &text).is_ok());
    }

    #[test]
    fn json_soup_never_panics(text in soup()) {
        let r = check_all(None, &text);
        prop_assert!(r.is_ok(), "{:?}", r);
    }

    #[test]
    fn sentences_and_code_never_panic(
        s1 in sentence_soup(), s2 in ".{0,80}", c1 in soup(), c2 in ".{0,80}",
    ) {
        let text = prediction(&[&s1, &s2], &[&c1, &c2]);
        let r = check_all(Some(SMALL_TASK), &text);
        prop_assert!(r.is_ok(), "{:?}", r);
        let r = check_all(None, &text);
        prop_assert!(r.is_ok(), "{:?}", r);
        // Bundled with the task.
        let bundled = format!("{{\"task\": {SMALL_TASK}, \"prediction\": {text}}}");
        let r = check_all(None, &bundled);
        prop_assert!(r.is_ok(), "{:?}", r);
    }
}

/// Issue 12: a sentence that repeats a word ("the blue blue … blue cube",
/// 125 KB) made the name index copy every word prefix and suffix (gigabytes).
/// A name beyond 200 characters is an E0201 at the name, and the import
/// stays small.
#[test]
fn a_run_on_name_is_reported_not_indexed() {
    let sentence = format!(
        "A hand picks up the {}cube and then places it on top of the red cylinder.",
        "blue ".repeat(25_000)
    );
    let text = prediction(&[&sentence], &["pick()"]);
    let p = import_prediction(FileId(0), &text, None);
    let long: Vec<&Diagnostic> = p
        .diagnostics
        .iter()
        .filter(|d| d.code == Code::UnknownName && d.message.contains("characters"))
        .collect();
    assert_eq!(long.len(), 1, "{:#?}", p.diagnostics);
    let d = long[0];
    assert!(
        d.message.len() < 200,
        "the message quotes a prefix: {}",
        d.message
    );
    assert!(text
        .get(d.span.range())
        .is_some_and(|s| s.starts_with("blue blue")));
    assert!(text
        .get(d.span.range())
        .is_some_and(|s| s.ends_with("cube")));
}
