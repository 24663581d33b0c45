//! The LongVIL task importer: one task JSON file (`id`, `object_list`,
//! `positions`, `action_sequences`, `code`, …) → a grasp [`ast::File`]:
//!
//! ```text
//! use std::longvil
//! scene ID { "green cuboid": cuboid { color: green, at: (x, y, z) } … }
//! plan ID { 1: pick "green cuboid"  2: place "green cuboid" front "blue hexagonalprism" … }
//! code ID { step 1 { green_cuboid_pos = getpos("green cuboid"); moveto(green_cuboid_pos); pick() } … }
//! ```
//!
//! Mapping rules:
//! - objects keep their names as written (spaces kept); the kind is the last
//!   word of the name, the words before it are the `color`; `at` comes from
//!   `positions`;
//! - LongVIL's `place('REF', 'DIR')` leaves the held object implicit; it
//!   becomes `place HELD DIR REF` with HELD the object of the most recent
//!   `pick` before it (its name spans that pick's argument);
//! - code lines are read with [`super::python`] (never executed), after the
//!   model noise of `import::noise` (fences, markers, typographic quotes) is
//!   read past with a W0101 warning for each kind; a step
//!   ends after each call of an action primitive (`pick`, `place`, `open`,
//!   `close`), and lines after the last one form one more step; the second
//!   argument of `getpos` is a relation, so a string there becomes an
//!   identifier.
//!
//! Required fields: `object_list` and `positions`. `id`, `action_sequences`
//! and `code` are optional (without them the file has no name, plan or
//! code). `class`, `level`, `task_horizon`, `clean`, `complex` and
//! `pre_action_sequences` are type-checked and otherwise ignored
//! (`task_horizon` counts a pick and its place as one, so it is not compared
//! with the plan); unknown fields are ignored.
//!
//! Invariants: every span points into the JSON text (names and code at the
//! exact bytes inside their strings); problems are reported with the span
//! of the offending value and the rest is still imported; nothing panics.
//!
//! [`ast::File`]: crate::syntax::ast::File

use super::code::{as_written, code_stmt};
use super::findings::longvil::LongVilFinding;
use super::findings::shape::ShapeFinding;
use super::json::{self, has_key, JsonKind, JsonOptions, JsonString, JsonValue, ShapeFindings};
use super::noise;
use super::python::{self, PyExpr, PyStmt};
use super::text::words;
use crate::diagnostic::did_you_mean;
use crate::source::{FileId, Span};
use crate::syntax::ast::{
    name_key, Attr, Code, CodeExpr, CodeStep, File, Ident, Item, Name, Number, ObjectDecl, Plan,
    PlanStep, Scene, SceneEntry, StepNo, Stmt, UseDecl, Value,
};
use crate::syntax::Parsed;
use std::collections::HashMap;
use std::ops::Range;

/// The primitives after whose call a code step ends.
pub(super) const ACTION_PRIMITIVES: &[&str] = &["pick", "place", "open", "close"];

/// Cheap content sniffing: a JSON object with an `object_list` or
/// `action_sequences` key. Does not parse the file.
pub fn looks_like_longvil(text: &str) -> bool {
    let t = text.trim_start_matches('\u{feff}').trim_start();
    t.starts_with('{') && (has_key(t, "object_list") || has_key(t, "action_sequences"))
}

/// Import a LongVIL task file.
pub fn import_longvil(file: FileId, text: &str) -> Parsed {
    let parsed = json::parse(file, text, JsonOptions::default());
    let imp = Importer::new(file, parsed.diagnostics);
    json::imported(imp, parsed.value.as_ref(), Importer::task)
}

/// The LongVIL task format.
struct LongVil;

impl json::Format for LongVil {}

type Importer = json::Reader<LongVil>;

impl Importer {
    fn task(&mut self, root: &JsonValue) -> File {
        if root.as_object().is_none() {
            self.found(LongVilFinding::NotAnObject {
                span: root.span,
                found: root.describe(),
            });
            return File::default();
        }
        self.check_other_fields(root);
        let id = match root.get("id") {
            Some(JsonValue {
                kind: JsonKind::String(s),
                ..
            }) => Some(Name {
                value: s.value.clone(),
                span: s.content_span(),
            }),
            Some(v) => {
                self.wrong_type("id", v, "a string");
                None
            }
            None => None,
        };
        let mut items = vec![Item::Use(UseDecl {
            path: vec!["std".to_string(), "longvil".to_string()],
            span: Span::point(self.file, root.span.start as usize),
        })];
        match root.get("object_list") {
            Some(list) => {
                if let Some(scene) = self.scene(root, list, id.clone()) {
                    items.push(Item::Scene(scene));
                }
            }
            None => self.missing(root, "object_list"),
        }
        if let Some(actions) = root.get("action_sequences") {
            if let Some(plan) = self.plan(actions, id.clone()) {
                items.push(Item::Plan(plan));
            }
        }
        if let Some(code) = root.get("code") {
            if let Some(code) = self.code(code, id) {
                items.push(Item::Code(code));
            }
        }
        File { items }
    }

    fn missing(&mut self, root: &JsonValue, field: &'static str) {
        self.found(LongVilFinding::Missing {
            span: root.opening(),
            field,
        });
    }

    fn found(&mut self, f: LongVilFinding) {
        self.diagnostics.push(f.diagnostic());
    }

    /// Fields that are read only to check their type.
    fn check_other_fields(&mut self, root: &JsonValue) {
        let checks: [FieldCheck; 6] = [
            ("class", "a string", |v| is_str(v)),
            ("level", "a string or a number", |v| {
                is_str(v) || v.as_number().is_some()
            }),
            ("task_horizon", "a number", |v| v.as_number().is_some()),
            ("clean", "a string or `null`", |v| is_str(v) || v.is_null()),
            ("complex", "a string or `null`", |v| {
                is_str(v) || v.is_null()
            }),
            ("pre_action_sequences", "`null` or a list of strings", |v| {
                v.is_null() || v.as_array().is_some()
            }),
        ];
        for (field, expected, ok) in checks {
            if let Some(v) = root.get(field) {
                if !ok(v) {
                    self.wrong_type(field, v, expected);
                }
            }
        }
        if let Some(list) = root
            .get("pre_action_sequences")
            .and_then(JsonValue::as_array)
        {
            for v in list {
                self.string_entry(v, "the entries of `pre_action_sequences` are strings");
            }
        }
    }

    // -------------------------------------------------------------- scene

    fn scene(&mut self, root: &JsonValue, list: &JsonValue, id: Option<Name>) -> Option<Scene> {
        let Some(entries) = list.as_array() else {
            self.wrong_type("object_list", list, "a list of object names");
            return None;
        };
        let mut listed: Vec<&JsonString> = Vec::new();
        let mut by_key: HashMap<String, usize> = HashMap::new();
        for v in entries {
            let what = "the entries of `object_list` are object names (strings)";
            let Some(s) = self.string_entry(v, what) else {
                continue;
            };
            let key = name_key(&s.value);
            if key.is_empty() {
                self.shape(ShapeFinding::EmptyName { span: s.span });
                continue;
            }
            if let Some(&first) = by_key.get(&key) {
                let first_span = listed.get(first).map_or(s.span, |l| l.content_span());
                self.shape(ShapeFinding::ListedTwice {
                    span: s.content_span(),
                    first: first_span,
                    name: s.value.trim().to_string(),
                });
                continue;
            }
            by_key.insert(key, listed.len());
            listed.push(s);
        }

        // Positions, by object.
        let mut at: Vec<Option<Attr>> = vec![None; listed.len()];
        let mut has_entry: Vec<bool> = vec![false; listed.len()];
        let positions = root.get("positions");
        match positions {
            None => self.missing(root, "positions"),
            Some(p) => match p.as_object() {
                None => self.wrong_type("positions", p, "an object {name: {x, y, z}}"),
                Some(members) => {
                    for (k, v) in members {
                        let Some(&i) = by_key.get(&name_key(&k.value)) else {
                            let names = listed.iter().map(|l| l.value.as_str());
                            self.found(LongVilFinding::PositionUnlisted {
                                span: k.content_span(),
                                name: k.value.clone(),
                                close: did_you_mean(&k.value, names),
                            });
                            continue;
                        };
                        if let Some(h) = has_entry.get_mut(i) {
                            *h = true;
                        }
                        let attr = self.position(k, v);
                        if let Some(slot) = at.get_mut(i) {
                            *slot = attr;
                        }
                    }
                    for (l, has) in listed.iter().zip(&has_entry) {
                        if !has {
                            self.found(LongVilFinding::NoPosition {
                                span: l.content_span(),
                                object: l.value.clone(),
                            });
                        }
                    }
                }
            },
        }

        let mut objects = Vec::new();
        for (l, at) in listed.iter().zip(at) {
            objects.push(SceneEntry::Object(self.object(l, at)));
        }
        Some(Scene {
            name: id,
            entries: objects,
            span: list.span,
        })
    }

    fn object(&mut self, s: &JsonString, at: Option<Attr>) -> ObjectDecl {
        let words = words(&s.value);
        let mut attrs = Vec::new();
        let (kind_range, color_range) = match words.as_slice() {
            [] => (0..0, None),
            [init @ .., last] => {
                let color = match (init.first(), init.last()) {
                    (Some(a), Some(b)) => Some(a.start..b.end),
                    _ => None,
                };
                (last.clone(), color)
            }
        };
        let kind = self.kind_of_object(s, &s.value, kind_range, "`cuboid`, `box` or `banana`");
        if let Some(r) = color_range {
            let span = s.source_span(r.clone());
            attrs.push(Attr {
                name: Ident {
                    name: "color".to_string(),
                    span,
                },
                value: Some(Value::Name(Name {
                    value: s.value.get(r).unwrap_or("").to_string(),
                    span,
                })),
                span,
            });
        }
        attrs.extend(at);
        ObjectDecl {
            name: Name {
                value: s.value.clone(),
                span: s.content_span(),
            },
            kind,
            attrs,
            span: s.span,
        }
    }

    /// `{ "x": …, "y": …, "z": … }` → `at: (x, y, z)`.
    fn position(&mut self, key: &JsonString, v: &JsonValue) -> Option<Attr> {
        if v.as_object().is_none() {
            self.found(LongVilFinding::PositionNotObject {
                span: v.span,
                object: key.value.clone(),
                found: v.describe(),
            });
            return None;
        }
        let mut numbers = Vec::new();
        for axis in ["x", "y", "z"] {
            match v.get(axis) {
                Some(n) => match n.as_number() {
                    Some(value) => numbers.push(Number {
                        value,
                        span: n.span,
                    }),
                    None => self.found(LongVilFinding::AxisNotNumber {
                        span: n.span,
                        object: key.value.clone(),
                        axis,
                        found: n.describe(),
                    }),
                },
                None => self.found(LongVilFinding::AxisMissing {
                    span: v.span,
                    object: key.value.clone(),
                    axis,
                }),
            }
        }
        (numbers.len() == 3).then(|| Attr {
            name: Ident {
                name: "at".to_string(),
                span: v.span,
            },
            value: Some(Value::Vector(numbers, v.span)),
            span: key.span.to(v.span),
        })
    }

    // -------------------------------------------------------------- plan

    fn plan(&mut self, actions: &JsonValue, id: Option<Name>) -> Option<Plan> {
        let Some(entries) = actions.as_array() else {
            self.wrong_type(
                "action_sequences",
                actions,
                "a list of actions such as \"pick('green cuboid')\"",
            );
            return None;
        };
        let mut steps = Vec::new();
        let mut held: Option<Name> = None;
        for (i, v) in entries.iter().enumerate() {
            let what = "an action is a string such as \"pick('green cuboid')\"";
            let Some(s) = self.string_entry(v, what) else {
                continue;
            };
            let number = u32::try_from(i + 1).unwrap_or(u32::MAX);
            if let Some(step) = self.action(s, number, &mut held) {
                steps.push(step);
            }
        }
        Some(Plan {
            name: id,
            steps,
            span: actions.span,
        })
    }

    /// One entry of `action_sequences`: its call, checked, as a plan step
    /// (a `place` names the object held).
    fn action(&mut self, s: &JsonString, number: u32, held: &mut Option<Name>) -> Option<PlanStep> {
        let locate = |r: Range<usize>| s.source_span(r);
        let parsed = python::parse_lines(&s.value, &locate);
        let whole = if s.value.trim().is_empty() {
            s.span
        } else {
            let start = s.value.len() - s.value.trim_start().len();
            s.source_span(start..s.value.trim_end().len())
        };
        let (callee, args, span) = match (parsed.diagnostics.first(), parsed.stmts.as_slice()) {
            (None, [PyStmt::Expr(PyExpr::Call { callee, args, span })]) => (callee, args, *span),
            (first, _) => {
                self.found(LongVilFinding::NotACall {
                    span: whole,
                    reader: first.map(|d| d.message.clone()),
                });
                return None;
            }
        };
        let action = callee.name.as_str();
        let names = self.action_names(action, callee.span, args, span)?;
        let action_ident = Ident {
            name: action.to_string(),
            span: callee.span,
        };
        let args = match (action, names.as_slice()) {
            ("place", [reference, direction]) => {
                let Some(h) = held.clone() else {
                    self.found(LongVilFinding::NothingHeld { span: callee.span });
                    return None;
                };
                vec![h, direction.clone(), reference.clone()]
            }
            _ => {
                if action == "pick" {
                    *held = names.first().cloned();
                }
                names
            }
        };
        Some(PlanStep {
            number: StepNo {
                value: number,
                span,
            },
            action: action_ident,
            args,
            frames: None,
            span,
        })
    }

    /// The names an action's call gives (as many as it takes, each a
    /// string); `None`, reported, for an unknown action or other arguments.
    fn action_names(
        &mut self,
        action: &str,
        callee: Span,
        args: &[PyExpr],
        span: Span,
    ) -> Option<Vec<Name>> {
        let expected_args = match action {
            "pick" | "open" | "close" => 1,
            "place" => 2,
            _ => {
                self.found(LongVilFinding::UnknownAction {
                    span: callee,
                    action: action.to_string(),
                    close: did_you_mean(action, ACTION_PRIMITIVES.iter().copied()),
                });
                return None;
            }
        };
        if args.len() != expected_args {
            self.found(LongVilFinding::ArgumentCount {
                span,
                action: action.to_string(),
                given: args.len(),
            });
            return None;
        }
        let mut names = Vec::new();
        for a in args {
            match a {
                PyExpr::Str { value, span, .. } => names.push(Name {
                    value: value.clone(),
                    span: *span,
                }),
                other => {
                    self.found(LongVilFinding::ArgumentNotName {
                        span: other.span(),
                        action: action.to_string(),
                    });
                    return None;
                }
            }
        }
        Some(names)
    }

    // -------------------------------------------------------------- code

    fn code(&mut self, code: &JsonValue, id: Option<Name>) -> Option<Code> {
        let strings: Vec<&JsonString> = match &code.kind {
            JsonKind::String(s) => vec![s],
            JsonKind::Array(entries) => entries
                .iter()
                .filter_map(|v| {
                    self.string_entry(v, "the entries of `code` are code lines (strings)")
                })
                .collect(),
            _ => {
                self.wrong_type("code", code, "a list of code lines (strings)");
                return None;
            }
        };
        let mut steps = StepBuilder::default();
        let mut noise = noise::Noise::default();
        for s in strings {
            // The same leniency as for predictions: fences, markers and
            // typographic quotes are warnings, read past.
            let cleaned = noise.clean(s);
            for (at, line) in python::split_lines(&cleaned.text) {
                let locate =
                    |r: Range<usize>| s.source_span(cleaned.original(at + r.start..at + r.end));
                let parsed = python::parse_line(line, &locate);
                let failed = !parsed.diagnostics.is_empty();
                self.diagnostics.extend(parsed.diagnostics);
                for st in &parsed.stmts {
                    let stmt = code_stmt(st, &mut as_written);
                    let ends = ends_step(&stmt);
                    steps.push(stmt);
                    if ends {
                        steps.close();
                    }
                }
                // A broken `pick(…` line still ends its step, so the steps
                // after it keep their numbers.
                if failed && parsed.stmts.is_empty() && starts_with_action(line) {
                    let trimmed = line.trim();
                    let start = line.len() - line.trim_start().len();
                    steps.extend_span(locate(start..start + trimmed.len()));
                    steps.close();
                }
            }
        }
        noise.report(&mut self.diagnostics);
        steps.close();
        Some(Code {
            name: id,
            steps: steps.steps,
            span: code.span,
        })
    }
}

/// A field checked only for its type: name, expected type in words, test.
type FieldCheck = (&'static str, &'static str, fn(&JsonValue) -> bool);

fn is_str(v: &JsonValue) -> bool {
    v.as_string().is_some()
}

/// Collects statements into numbered steps (shared with the prediction
/// importer).
#[derive(Default)]
pub(super) struct StepBuilder {
    pub(super) steps: Vec<CodeStep>,
    body: Vec<Stmt>,
    span: Option<Span>,
    /// The first step of the current run (see [`StepBuilder::finish`]).
    run_start: usize,
}

impl StepBuilder {
    pub(super) fn extend_span(&mut self, s: Span) {
        self.span = Some(self.span.map_or(s, |a| a.to(s)));
    }

    pub(super) fn push(&mut self, stmt: Stmt) {
        self.extend_span(stmt.span());
        self.body.push(stmt);
    }

    pub(super) fn close(&mut self) {
        let Some(span) = self.span.take() else { return };
        let value = u32::try_from(self.steps.len() + 1).unwrap_or(u32::MAX);
        self.steps.push(CodeStep {
            number: StepNo { value, span },
            body: std::mem::take(&mut self.body),
            span,
        });
    }

    /// End a run of code: open statements join the last step of the run
    /// (it starts at `run_start`), or form one when the run has none.
    pub(super) fn finish(&mut self) {
        if self.steps.len() > self.run_start {
            if let (Some(span), Some(last)) = (self.span.take(), self.steps.last_mut()) {
                last.span = last.span.to(span);
                last.number.span = last.span;
                last.body.append(&mut self.body);
            }
        } else {
            self.close();
        }
        self.run_start = self.steps.len();
    }
}

pub(super) fn ends_step(s: &Stmt) -> bool {
    let e = match s {
        Stmt::Let { value, .. } => value,
        Stmt::Expr(e) => e,
    };
    matches!(e, CodeExpr::Call { callee, .. } if ACTION_PRIMITIVES.contains(&callee.name.as_str()))
}

/// `pick(` … at the start of a line (used only for lines that failed).
pub(super) fn starts_with_action(line: &str) -> bool {
    let t = line.trim_start();
    ACTION_PRIMITIVES.iter().any(|p| {
        t.strip_prefix(p)
            .is_some_and(|rest| rest.trim_start().starts_with('('))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::import::text::is_ident;

    #[test]
    fn sniffs_longvil_by_content() {
        assert!(looks_like_longvil(
            "\u{feff} {\"id\": 1, \"object_list\" : []}"
        ));
        assert!(looks_like_longvil("{\"action_sequences\":[]}"));
        assert!(!looks_like_longvil("[{\"object_list\": []}]"));
        assert!(!looks_like_longvil("{\"x\": \"object_list\"}"));
        assert!(!looks_like_longvil("scene { }"));
    }

    #[test]
    fn words_and_idents() {
        assert_eq!(words(" dark  blue box"), vec![1..5, 7..11, 12..15]);
        assert!(words("  ").is_empty());
        assert!(is_ident("on_top_of"));
        assert!(!is_ident("3d"));
        assert!(!is_ident(""));
    }

    #[test]
    fn imports_a_small_task() {
        let text = r#"{"id": "t", "object_list": ["red block", "box"],
            "positions": {"red block": {"x": 1, "y": 2, "z": 3}, "box": {"x": 0, "y": 0, "z": 0}},
            "action_sequences": ["pick('red block')", "place('box', 'into')"],
            "code": ["p = getpos('red block')\nmoveto(p)\npick()", "q = getpos('box', 'into')\nmoveto(q)\nplace()", "done()"]}"#;
        let p = import_longvil(FileId(0), text);
        assert!(p.diagnostics.is_empty(), "{:#?}", p.diagnostics);
        let [Item::Use(_), Item::Scene(s), Item::Plan(plan), Item::Code(code)] =
            p.file.items.as_slice()
        else {
            panic!("{:#?}", p.file)
        };
        assert_eq!(s.entries.len(), 2);
        let SceneEntry::Object(o) = &s.entries[1] else {
            panic!()
        };
        assert_eq!((o.kind.name.as_str(), o.attrs.len()), ("box", 1));
        let args: Vec<&str> = plan.steps[1]
            .args
            .iter()
            .map(|n| n.value.as_str())
            .collect();
        assert_eq!(args, ["red block", "into", "box"]);
        assert_eq!(&text[plan.steps[1].args[0].span.range()], "red block");
        assert_eq!(code.steps.len(), 3);
        let Stmt::Let {
            value: CodeExpr::Call { args, .. },
            ..
        } = &code.steps[1].body[0]
        else {
            panic!()
        };
        assert!(
            matches!(&args[1], CodeExpr::Ident(i) if i.name == "into" && &text[i.span.range()] == "into")
        );
        assert_eq!(&text[code.steps[2].span.range()], "done()");
    }

    #[test]
    fn a_broken_pick_line_still_ends_its_step() {
        let text = r#"{"object_list": ["a"], "positions": {"a": {"x": 0, "y": 0, "z": 0}},
            "code": ["moveto(getpos('a'))", "pick(", "moveto(getpos('a'))", "place()"]}"#;
        let p = import_longvil(FileId(0), text);
        assert_eq!(p.diagnostics.len(), 1, "{:#?}", p.diagnostics);
        let Some(Item::Code(code)) = p.file.items.last() else {
            panic!()
        };
        assert_eq!(code.steps.len(), 2);
    }
}
