#![cfg(test)]
//! The LongVIL importer on the real example task (read from the shared
//! corpus at test time, skipped when it is absent), on hand-written bad
//! inputs, and under random inputs and mutations.

mod common;
use common::*;
use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::Diagnostic;
use grasp_compiler::import::{import_longvil, looks_like_longvil};
use grasp_compiler::source::{FileId, SourceFile, Span};
use grasp_compiler::syntax::ast::{CodeExpr, File, Item, SceneEntry, Stmt, Value};
use grasp_compiler::syntax::Parsed;
use proptest::prelude::*;

const EXAMPLE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../shared/corpus/longvil/data/example/example/example.json"
);

/// The real example task, or `None` (with a message) when the shared corpus
/// is not there.
fn example() -> Option<String> {
    match std::fs::read_to_string(EXAMPLE) {
        Ok(t) => Some(t),
        Err(e) => {
            println!("skipping: the LongVIL example is not available at {EXAMPLE} ({e})");
            None
        }
    }
}

/// A small hand-written task in the LongVIL shape (used where the real one
/// may be missing).
const SMALL_TASK: &str = r#"{
  "id": "small_1",
  "object_list": ["red block", "blue box"],
  "level": 1,
  "action_sequences": ["pick('red block')", "place('blue box','into')"],
  "positions": {
    "red block": {"x": 0.4, "y": -0.1, "z": 0.02},
    "blue box": {"x": 0.6, "y": 0.0, "z": 0.0}
  },
  "pre_action_sequences": null,
  "code": ["p = getpos('red block')\nmoveto(p)\npick()", "q = getpos('blue box', 'into')\nmoveto(q)\nplace()"],
  "task_horizon": 1
}"#;

fn import(text: &str) -> Parsed {
    import_longvil(FileId(0), text)
}

// ------------------------------------------------------------------ spans

// ------------------------------------------------------------------ rendering

fn render_expr(e: &CodeExpr) -> String {
    match e {
        CodeExpr::Call { callee, args, .. } => format!(
            "{}({})",
            callee.name,
            args.iter().map(render_expr).collect::<Vec<_>>().join(", ")
        ),
        CodeExpr::Ident(i) => i.name.clone(),
        CodeExpr::Str(n) => format!("{:?}", n.value),
        CodeExpr::Number(n) => n.value.to_string(),
    }
}

/// A name as grasp writes it: bare when it is an identifier, else quoted.
fn show_name(v: &str) -> String {
    let mut c = v.chars();
    let ident = c
        .next()
        .is_some_and(|f| f.is_ascii_alphabetic() || f == '_')
        && c.all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ident {
        v.to_string()
    } else {
        format!("{v:?}")
    }
}

/// A compact text form of an imported file; `@line:col` is where a node's
/// span starts in the JSON.
fn render(text: &str, f: &File) -> String {
    let src = SourceFile::new("task.json", text);
    let at = |s: Span| {
        let (l, c) = src.line_col(s.start as usize);
        format!("@{l}:{c}")
    };
    let name = |n: &Option<grasp_compiler::syntax::ast::Name>| {
        n.as_ref()
            .map_or(String::new(), |n| format!(" {:?} {}", n.value, at(n.span)))
    };
    let mut out = String::new();
    for item in &f.items {
        match item {
            Item::Use(u) => out.push_str(&format!("use {}\n", u.path_string())),
            Item::Scene(s) => {
                out.push_str(&format!("scene{}\n", name(&s.name)));
                for e in &s.entries {
                    let SceneEntry::Object(o) = e else { continue };
                    let attrs: Vec<String> = o
                        .attrs
                        .iter()
                        .map(|a| match &a.value {
                            Some(Value::Name(n)) => format!("{}: {}", a.name.name, n.value),
                            Some(Value::Vector(ns, _)) => format!(
                                "{}: ({})",
                                a.name.name,
                                ns.iter()
                                    .map(|n| n.value.to_string())
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                            Some(Value::Number(n)) => format!("{}: {}", a.name.name, n.value),
                            Some(Value::List(..)) => format!("{}: [..]", a.name.name),
                            None => a.name.name.clone(),
                        })
                        .collect();
                    out.push_str(&format!(
                        "  {:?}: {} {{ {} }}  {} kind {}\n",
                        o.name.value,
                        o.kind.name,
                        attrs.join(", "),
                        at(o.name.span),
                        at(o.kind.span)
                    ));
                }
            }
            Item::Plan(p) => {
                out.push_str(&format!("plan{}\n", name(&p.name)));
                for s in &p.steps {
                    let args: Vec<String> = s.args.iter().map(|a| show_name(&a.value)).collect();
                    out.push_str(&format!(
                        "  {}: {} {}  {}\n",
                        s.number.value,
                        s.action.name,
                        args.join(" "),
                        at(s.span)
                    ));
                }
            }
            Item::Code(c) => {
                out.push_str(&format!("code{}\n", name(&c.name)));
                for s in &c.steps {
                    out.push_str(&format!("  step {}  {}\n", s.number.value, at(s.span)));
                    for st in &s.body {
                        let line = match st {
                            Stmt::Let { name, value, .. } => {
                                format!("let {} = {}", name.name, render_expr(value))
                            }
                            Stmt::Expr(e) => render_expr(e),
                        };
                        out.push_str(&format!("    {line}  {}\n", at(st.span())));
                    }
                }
            }
            other => out.push_str(&format!("{other:?}\n")),
        }
    }
    out
}

// ------------------------------------------------------------------ the real example

#[test]
fn imports_the_real_example() {
    let Some(text) = example() else { return };
    assert!(looks_like_longvil(&text));
    let p = import(&text);
    assert!(p.diagnostics.is_empty(), "{:#?}", p.diagnostics);
    check_spans(&text, &p).unwrap();

    let items = &p.file.items;
    let [Item::Use(u), Item::Scene(scene), Item::Plan(plan), Item::Code(code)] = items.as_slice()
    else {
        panic!("unexpected items: {items:#?}")
    };
    assert_eq!(u.path_string(), "std::longvil");
    assert_eq!(
        scene.name.as_ref().unwrap().value,
        "level2_6_blockmanipulation_5"
    );

    // Objects: names as written, spans on the inside of the JSON strings.
    let objects: Vec<_> = scene
        .entries
        .iter()
        .map(|e| match e {
            SceneEntry::Object(o) => o,
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(objects.len(), 4);
    let names: Vec<&str> = objects.iter().map(|o| o.name.value.as_str()).collect();
    assert_eq!(
        names,
        [
            "blue hexagonalprism",
            "green cuboid",
            "purple triangularprism",
            "red cylinder"
        ]
    );
    for o in &objects {
        assert_eq!(&text[o.name.span.range()], o.name.value);
        assert_eq!(&text[o.kind.span.range()], o.kind.name);
        assert_eq!(o.attrs.len(), 2, "{o:?}");
    }
    assert_eq!(objects[0].kind.name, "hexagonalprism");
    let Some(Value::Name(color)) = &objects[0].attrs[0].value else {
        panic!()
    };
    assert_eq!(
        (objects[0].attrs[0].name.name.as_str(), color.value.as_str()),
        ("color", "blue")
    );
    let Some(Value::Vector(xyz, _)) = &objects[1].attrs[1].value else {
        panic!()
    };
    assert_eq!(xyz.len(), 3);
    assert_eq!(&text[xyz[0].span.range()], "0.06764812767505646");

    // The plan: place gets the held object made explicit.
    let steps: Vec<(u32, &str, Vec<&str>)> = plan
        .steps
        .iter()
        .map(|s| {
            (
                s.number.value,
                s.action.name.as_str(),
                s.args.iter().map(|a| a.value.as_str()).collect(),
            )
        })
        .collect();
    assert_eq!(
        steps,
        vec![
            (1, "pick", vec!["green cuboid"]),
            (
                2,
                "place",
                vec!["green cuboid", "front", "blue hexagonalprism"]
            ),
            (3, "pick", vec!["purple triangularprism"]),
            (
                4,
                "place",
                vec!["purple triangularprism", "left", "blue hexagonalprism"]
            ),
            (5, "pick", vec!["red cylinder"]),
            (
                6,
                "place",
                vec!["red cylinder", "top", "blue hexagonalprism"]
            ),
        ]
    );
    let place = &plan.steps[1];
    assert_eq!(&text[place.action.span.range()], "place");
    assert_eq!(
        &text[place.span.range()],
        "place('blue hexagonalprism','front')"
    );
    // HELD points at the argument of the pick before it.
    assert_eq!(place.args[0].span.start, plan.steps[0].args[0].span.start);
    for a in plan.steps.iter().flat_map(|s| &s.args) {
        assert_eq!(&text[a.span.range()], a.value);
    }

    // The code: 6 steps of getpos / moveto / pick-or-place.
    assert_eq!(code.steps.len(), 6);
    for (i, s) in code.steps.iter().enumerate() {
        assert_eq!(s.number.value as usize, i + 1);
        assert_eq!(s.body.len(), 3, "step {}: {:?}", i + 1, s.body);
        assert!(matches!(&s.body[0], Stmt::Let { .. }));
    }
    let Stmt::Let { name, value, span } = &code.steps[1].body[0] else {
        panic!()
    };
    assert_eq!(name.name, "blue_hexagonalprism_front");
    assert_eq!(
        &text[span.range()],
        "blue_hexagonalprism_front=getpos('blue hexagonalprism','front')"
    );
    let CodeExpr::Call { args, .. } = value else {
        panic!()
    };
    assert!(matches!(&args[0], CodeExpr::Str(n) if n.value == "blue hexagonalprism"));
    assert!(
        matches!(&args[1], CodeExpr::Ident(i) if i.name == "front" && &text[i.span.range()] == "front")
    );

    insta::assert_snapshot!("longvil_example", render(&text, &p.file));
}

#[test]
fn imports_code_written_as_one_string_per_step() {
    let p = import(SMALL_TASK);
    assert!(p.diagnostics.is_empty(), "{:#?}", p.diagnostics);
    check_spans(SMALL_TASK, &p).unwrap();
    let Some(Item::Code(code)) = p.file.items.last() else {
        panic!()
    };
    assert_eq!(code.steps.len(), 2);
    // `moveto(q)` sits after a `\n` escape in the JSON string.
    let st = &code.steps[1].body[1];
    assert_eq!(&SMALL_TASK[st.span().range()], "moveto(q)");
    insta::assert_snapshot!("longvil_small_task", render(SMALL_TASK, &p.file));
}

// ------------------------------------------------------------------ bad inputs

/// (code, underlined text, message) of every diagnostic.
fn diags(text: &str) -> Vec<(Code, String, String)> {
    let p = import(text);
    check_spans(text, &p).unwrap();
    p.diagnostics
        .iter()
        .map(|d| (d.code, text[d.span.range()].to_string(), d.message.clone()))
        .collect()
}

/// The input has exactly one diagnostic, with this code, underlining this text.
#[track_caller]
fn one(text: &str, code: Code, under: &str) -> String {
    let ds = diags(text);
    assert_eq!(ds.len(), 1, "{text}\n{ds:#?}");
    let (c, u, m) = ds.into_iter().next().unwrap();
    assert_eq!((c, u.as_str()), (code, under), "{text}\n{m}");
    println!("{}: {m}", code.as_str());
    m
}

/// A task with one object `a cube` and the given extra fields.
fn task(extra: &str) -> String {
    format!(
        r#"{{"id": "t", "object_list": ["a cube"], "positions": {{"a cube": {{"x": 0, "y": 0, "z": 0}}}}{extra}}}"#
    )
}

#[test]
fn truncated_json() {
    let m = one(
        r#"{"id": "t", "object_list": ["a cube""#,
        Code::JsonSyntax,
        "",
    );
    assert_eq!(
        m,
        "expected `,` or `]` after a list element, found the end of the file"
    );
    let m = one(
        r#"{"id": "t", "object_list": ["a cu"#,
        Code::JsonSyntax,
        "\"",
    );
    assert!(m.starts_with("unterminated string"), "{m}");
    if let Some(text) = example() {
        let cut = &text[..text.len() / 2];
        let ds = diags(cut);
        assert_eq!(ds.len(), 1, "{ds:#?}");
        assert_eq!(ds[0].0, Code::JsonSyntax);
    }
}

#[test]
fn wrong_shape() {
    let m = one(
        r#"{"object_list": "green cuboid", "positions": {}}"#,
        Code::JsonShape,
        "\"green cuboid\"",
    );
    assert_eq!(
        m,
        "`object_list` must be a list of object names, found a string"
    );
    one(r#"{"positions": {}}"#, Code::JsonShape, "{");
    one(r#"[1, 2]"#, Code::JsonShape, "[1, 2]");
    one(
        r#"{"object_list": ["a cube"], "positions": ["a cube"]}"#,
        Code::JsonShape,
        "[\"a cube\"]",
    );
    let m = one(
        r#"{"object_list": ["a cube"], "positions": {"a cube": {"x": 0, "y": 0}}}"#,
        Code::JsonShape,
        r#"{"x": 0, "y": 0}"#,
    );
    assert_eq!(m, "the position of `a cube` has no `z`");
    one(
        r#"{"object_list": ["a cube"], "positions": {"a cube": {"x": 0, "y": "1", "z": 0}}}"#,
        Code::JsonShape,
        "\"1\"",
    );
    one(&task(r#", "code": [1]"#), Code::JsonShape, "1");
    one(
        &task(r#", "code": {"a": 1}"#),
        Code::JsonShape,
        r#"{"a": 1}"#,
    );
    one(&task(r#", "task_horizon": "6""#), Code::JsonShape, "\"6\"");
    one(&task(r#", "action_sequences": [3]"#), Code::JsonShape, "3");
    // An object with a position but not in the list.
    let text = r#"{"object_list": ["a cube"], "positions": {"a cube": {"x": 0, "y": 0, "z": 0}, "a cub": {"x": 0, "y": 0, "z": 0}}}"#;
    let m = one(text, Code::JsonShape, "a cub");
    assert_eq!(m, "`a cub` has a position but is not in `object_list`");
    // A listed object without a position.
    one(
        r#"{"object_list": ["a cube", "b cube"], "positions": {"a cube": {"x": 0, "y": 0, "z": 0}}}"#,
        Code::JsonShape,
        "b cube",
    );
    // Extra fields are fine.
    assert!(diags(&task(
        r#", "notes": [1, {"x": null}], "clean": null, "level": "2""#
    ))
    .is_empty());
}

#[test]
fn place_before_pick() {
    let m = one(
        &task(r#", "action_sequences": ["place('a cube','front')"]"#),
        Code::BadAction,
        "place",
    );
    assert_eq!(m, "`place` with no `pick` before it: nothing is held");
}

#[test]
fn bad_actions() {
    let m = one(
        &task(
            r#", "action_sequences": ["A hand picks up the cube and then places it in front of the box."]"#,
        ),
        Code::BadAction,
        "A hand picks up the cube and then places it in front of the box.",
    );
    assert_eq!(m, "an action must be a call such as `pick('green cuboid')`");
    let m = one(
        &task(r#", "action_sequences": ["grab('a cube')"]"#),
        Code::BadAction,
        "grab",
    );
    assert_eq!(m, "unknown plan action `grab`");
    let m = one(
        &task(r#", "action_sequences": ["pick('a cube')", "place('a cube')"]"#),
        Code::BadAction,
        "place('a cube')",
    );
    assert!(m.starts_with("`place` takes 2 arguments"), "{m}");
    one(
        &task(r#", "action_sequences": ["pick(cube)"]"#),
        Code::BadAction,
        "cube",
    );
    // Help shows the expected forms.
    let p = import(&task(r#", "action_sequences": ["grab('a cube')"]"#));
    let help = p.diagnostics[0].help.as_deref().unwrap();
    assert!(help.contains("place('reference', 'direction')"), "{help}");
}

#[test]
fn unsupported_python() {
    let m = one(
        &task(r#", "code": ["for o in objects: pick()"]"#),
        Code::CodeUnsupported,
        "for o in objects: pick()",
    );
    assert_eq!(m, "`for` loops are not supported in primitive code");
    let ds = diags(&task(
        r#", "code": ["import robot  # the arm", "moveto(robot.home)"]"#,
    ));
    let got: Vec<(Code, &str)> = ds.iter().map(|d| (d.0, d.1.as_str())).collect();
    assert_eq!(
        got,
        [
            (Code::CodeUnsupported, "import robot"),
            (Code::CodeUnsupported, "robot.home")
        ]
    );
}

#[test]
fn unbalanced_parens_in_code() {
    let text = task(r#", "code": ["p = getpos('a cube')", "moveto(getpos('a cube')", "pick()"]"#);
    let m = one(&text, Code::CodeSyntax, "(");
    assert_eq!(m, "unclosed `(`: expected `)` before the end of the line");
    let p = import(&text);
    let at = text.find("moveto(").unwrap() + "moveto".len();
    assert_eq!(p.diagnostics[0].span.start as usize, at);
    one(&task(r#", "code": ["moveto(p))"]"#), Code::CodeSyntax, ")");
}

#[test]
fn duplicate_object() {
    let text = r#"{"object_list": ["a cube", "b cube", "a  cube"], "positions": {"a cube": {"x": 0, "y": 0, "z": 0}, "b cube": {"x": 1, "y": 0, "z": 0}}}"#;
    let m = one(text, Code::Duplicate, "a  cube");
    assert_eq!(m, "the object `a  cube` is listed twice");
    let p = import(text);
    let first = p.diagnostics[0].labels[0].span;
    assert_eq!(first.start as usize, text.find("a cube").unwrap());
    assert_eq!(&text[first.range()], "a cube");
    let Some(Item::Scene(s)) = p.file.items.get(1) else {
        panic!()
    };
    assert_eq!(s.entries.len(), 2);
    // A key repeated in `positions` is a JSON-level duplicate.
    let text = r#"{"object_list": ["a cube"], "positions": {"a cube": {"x": 0, "y": 0, "z": 0}, "a cube": {"x": 1, "y": 0, "z": 0}}}"#;
    one(text, Code::Duplicate, "a cube");
}

#[test]
fn deep_nesting_is_an_error_not_a_crash() {
    let text = format!("{}{}", "[".repeat(10_000), "]".repeat(10_000));
    let ds = diags(&text);
    assert_eq!(ds.len(), 1);
    assert_eq!((ds[0].0, ds[0].1.as_str()), (Code::TooDeep, "["));
    let p = import(&text);
    assert_eq!(p.diagnostics[0].span.start, 128);
    let text = format!(
        "{{\"object_list\": {}{}}}",
        "[".repeat(10_000),
        "]".repeat(10_000)
    );
    assert_eq!(diags(&text)[0].0, Code::TooDeep);
    // Deep brackets inside a code line.
    let line = format!("f{}{}", "(".repeat(5_000), ")".repeat(5_000));
    let ds = diags(&task(&format!(r#", "code": ["{line}"]"#)));
    assert_eq!((ds.len(), ds[0].0), (1, Code::TooDeep));
}

#[test]
fn empty_input() {
    one("", Code::EmptyInput, "");
    one("  \n\t ", Code::EmptyInput, "");
}

#[test]
fn spans_stay_exact_after_escapes() {
    // `\"` inside an action string: the name after it is still exact.
    let text = task(r#", "action_sequences": ["pick(\"a cube\")", "place(\"a cube\", 'top')"]"#);
    let p = import(&text);
    assert!(p.diagnostics.is_empty(), "{:#?}", p.diagnostics);
    let Some(Item::Plan(plan)) = p.file.items.get(2) else {
        panic!()
    };
    for a in &plan.steps[1].args {
        assert_eq!(&text[a.span.range()], a.value);
    }
    // An error after `\"` and `\u00e9` escapes underlines exactly.
    let text = task(r#", "code": ["x = getpos(\"caf\u00e9\")\nmoveto(\"caf\u00e9\" + x)"]"#);
    one(&text, Code::CodeUnsupported, r#"\"caf\u00e9\" + x"#);
    let text = task(r#", "code": ["x = getpos('\u00e9\t')\n\tmoveto(x y)"]"#);
    one(&text, Code::CodeSyntax, "y");
    // A string name with an escape keeps its decoded value; the span covers
    // the escape as written.
    let text = r#"{"object_list": ["caf\u00e9 cube"], "positions": {"café cube": {"x": 0, "y": 0, "z": 0}}}"#;
    let p = import(text);
    assert!(p.diagnostics.is_empty(), "{:#?}", p.diagnostics);
    let Some(Item::Scene(s)) = p.file.items.get(1) else {
        panic!()
    };
    let SceneEntry::Object(o) = &s.entries[0] else {
        panic!()
    };
    assert_eq!(o.name.value, "café cube");
    assert_eq!(&text[o.name.span.range()], r"caf\u00e9 cube");
    let Some(Value::Name(color)) = &o.attrs[0].value else {
        panic!()
    };
    assert_eq!(&text[color.span.range()], r"caf\u00e9");
}

#[test]
fn keeps_going_after_problems() {
    let text = r#"{"id": 7, "object_list": ["a cube", 3, "b cube"],
        "positions": {"a cube": {"x": 0, "y": 0, "z": 0}, "b cube": {"x": 1, "y": 0, "z": 0}},
        "action_sequences": ["pick('a cube')", "jump()", "place('b cube','top')"],
        "code": ["pick()", "while True:", "place()"]}"#;
    let ds = diags(text);
    let codes: Vec<Code> = ds.iter().map(|d| d.0).collect();
    assert_eq!(
        codes,
        [
            Code::JsonShape,
            Code::JsonShape,
            Code::BadAction,
            Code::CodeUnsupported
        ],
        "{ds:#?}"
    );
    let p = import(text);
    let [Item::Use(_), Item::Scene(s), Item::Plan(plan), Item::Code(code)] =
        p.file.items.as_slice()
    else {
        panic!()
    };
    assert!(s.name.is_none());
    assert_eq!(s.entries.len(), 2);
    let numbers: Vec<u32> = plan.steps.iter().map(|s| s.number.value).collect();
    assert_eq!(numbers, [1, 3]);
    assert_eq!(code.steps.len(), 2);
}

// ------------------------------------------------------------------ properties

/// Characters that matter to JSON and to the Python reader.
const ALPHABET: &[char] = &[
    '{', '}', '[', ']', '"', '\\', ',', ':', '\'', '(', ')', '=', '#', ';', '.', '-', '+', ' ',
    '\n', '\t', 'a', 'e', 'u', 'x', '0', '1', '9', 'é', '😀', '\u{0}', '\u{feff}',
];

fn soup() -> impl Strategy<Value = String> {
    proptest::collection::vec(proptest::sample::select(ALPHABET), 0..120)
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

fn base_task() -> String {
    example().unwrap_or_else(|| SMALL_TASK.to_string())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_never_panics(text in ".{0,200}") {
        let p = import(&text);
        prop_assert!(check_spans(&text, &p).is_ok(), "{:?}", check_spans(&text, &p));
    }

    #[test]
    fn json_soup_never_panics(text in soup()) {
        let p = import(&text);
        prop_assert!(check_spans(&text, &p).is_ok(), "{:?}", check_spans(&text, &p));
    }

    #[test]
    fn code_and_action_soup_never_panics(code in soup(), action in soup()) {
        let text = format!(
            r#"{{"object_list": ["a cube"], "positions": {{"a cube": {{"x": 0, "y": 0, "z": 0}}}}, "action_sequences": [{}], "code": [{}]}}"#,
            serde_json::to_string(&action).unwrap(),
            serde_json::to_string(&code).unwrap(),
        );
        let p = import(&text);
        prop_assert!(check_spans(&text, &p).is_ok(), "{:?}", check_spans(&text, &p));
    }

    #[test]
    fn mutated_example_never_panics(
        edits in proptest::collection::vec((any::<usize>(), proptest::option::of(proptest::sample::select(ALPHABET))), 1..4)
    ) {
        let mut text = base_task();
        for (at, c) in edits {
            text = mutate(&text, at, c);
        }
        let p = import(&text);
        prop_assert!(check_spans(&text, &p).is_ok(), "{:?}", check_spans(&text, &p));
    }
}

// ------------------------------------------------------------------ model noise

/// Fences, markers and typographic quotes in a task's `code` are read past
/// as in predictions: one W0101 per kind, every place labelled, and the
/// task checks as its clean twin does.
#[test]
fn model_noise_in_task_code_is_a_warning_and_changes_nothing() {
    let noisy = SMALL_TASK.replace(
        r#""code": ["p = getpos('red block')\nmoveto(p)\npick()", "q = getpos('blue box', 'into')\nmoveto(q)\nplace()"]"#,
        "\"code\": [\"```python\\np = getpos(\u{2019}red block\u{2019})\\nmoveto(p)\\npick()\\n```\", \"<begin_code>q = getpos(\u{2018}blue box\u{2019}, 'into')\\nmoveto(q)\\nplace()<end_code>\"]",
    );
    assert_ne!(noisy, SMALL_TASK);
    let clean = import(SMALL_TASK);
    let p = import(&noisy);
    let errors: Vec<&Diagnostic> = p.diagnostics.iter().filter(|d| d.is_error()).collect();
    assert!(errors.is_empty(), "{errors:#?}");
    let warnings: Vec<(&str, &str, usize)> = p
        .diagnostics
        .iter()
        .map(|d| (d.code.as_str(), &noisy[d.span.range()], d.labels.len() + 1))
        .collect();
    assert_eq!(
        warnings,
        [("W0101", "```python", 4), ("W0101", "\u{2019}", 4),]
    );
    // The same program, spans aside: the formatter prints both alike.
    let show = |f: &File| grasp_compiler::fmt::format_file(f, &[]);
    assert_eq!(show(&p.file), show(&clean.file));
    // Every span of the noisy import lies inside the file.
    for s in tree_spans(&p.file) {
        assert!(s.range().end <= noisy.len(), "{s:?}");
    }
}

/// A task and the grasp program it imports as say the same: one E0201 for
/// an unknown object the plan picks (and, implicitly, places), not one in
/// the task and two in its program.
#[test]
fn a_task_and_its_imported_program_give_the_same_codes() {
    let task = SMALL_TASK.replace("pick('red block')", "pick('green block')");
    let codes_of = |format: grasp_compiler::InputFormat, text: &str| {
        let mut s = grasp_compiler::Session::new();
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
    let p = import(&task);
    let program = grasp_compiler::fmt::format_file(&p.file, &p.comments);
    let direct = codes_of(grasp_compiler::InputFormat::LongVil, &task);
    assert_eq!(direct, ["E0201"], "{program}");
    assert_eq!(
        codes_of(grasp_compiler::InputFormat::Grasp, &program),
        direct,
        "{program}"
    );
}
