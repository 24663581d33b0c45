//! The GPT-4V task importer: the task dictionary GPT-4V writes in
//! Microsoft's "GPT-4V(ision) for Robotics" prompts (`task_cohesion` with
//! its `task_sequence` of robot actions, `environment_before` /
//! `environment_after` with objects, their properties and relations,
//! `instruction_summary`) → a grasp [`ast::File`]:
//!
//! ```text
//! {"task_cohesion": {"task_sequence": ["MoveHand(\"near the sponge\")", "Grab(<sponge>)", "PickUp(<sponge>)",
//!                                      "Put(<sponge>, <box>)", "Release(<sponge>)"], …},
//!  "environment_before": {"objects": ["<sponge>", "<box>", "<kitchen_table>"], …}, …}
//!
//! use std::tabletop
//! scene { sponge: sponge  box: box  kitchen_table: table }
//! plan { 1: pick sponge  2: place sponge into box }
//! ```
//!
//! # Reading the file
//!
//! The model is asked for "a Python dictionary" and often writes something
//! close to JSON but not JSON; the file is read with [`json`] in lenient
//! mode, so every tolerated deviation (an unquoted key or one missing its
//! opening quote, single quotes, comments, trailing or missing commas,
//! Python's `True`/`False`/`None`, missing closing brackets) is a warning
//! on exactly what was assumed, and what cannot be read is an `E0110` error
//! at the first position that cannot be read, saying what was expected.
//! A reply that wraps the dictionary in a Markdown fence (```` ```python ````
//! … ```` ``` ````, as the prompts ask) is read from inside the first fence
//! when the file does not start with `{`; the text around it is ignored
//! (one warning on the opening fence). Spans always point into the file as
//! given.
//!
//! # Scene
//!
//! The objects are those listed under `objects` in `environment_before`,
//! `environment` and `environment_after` (in this order, each object once).
//! `<can>` is the object `can`: the angle brackets are dropped, the name
//! spans the text between them. The kind is the last word of the name,
//! words being separated by spaces or `_` (`<office_table>` is a `table`);
//! the words before it are not a colour in this format (`office`, `trash`),
//! so no `color` is set. Positions are not given: no `at`.
//! `object_properties` and `spatial_relations` are checked (their keys must
//! be listed objects, their values lists of strings; a property other than
//! `GRABBABLE` and `BEING_GRABBED` is a warning) and otherwise not imported:
//! grasp kinds carry graspability, and the final relations are what the
//! plan must establish, which the verifier derives from the plan itself.
//!
//! # Plan: the GPT-4V robot actions
//!
//! The GPT-4V functions are finer than grasp's plan actions: grasp's `pick`
//! is approach + grasp + lift, its `place` is approach + put + release. The
//! mapping (function names compared ignoring ASCII case):
//!
//! | GPT-4V | grasp |
//! |---|---|
//! | `Grab(<x>)` | `pick x` |
//! | `Put(<x>, <y>)`, `PlaceOn(<x>, <y>)`, `Place(<x>, <y>)` | `place x into y` when the kind of `y` is a `container` in `std::tabletop` (`box`, `drawer`), else `place x on_top_of y` |
//! | `PickUp(<x>)` while `x` is held (grabbed and not put) | nothing: the lift is part of `pick` |
//! | `Release(<x>)` right after `Put(<x>, …)` | nothing: the release is part of `place` |
//! | `MoveHand("…")` | nothing: a motion without pre- or postconditions; grasp plans leave motions to code |
//! | any other `F(args)` whose lower-case name is a plan action of `std::tabletop` with as many parameters (`Open(<drawer>)`) | `f args` |
//! | anything else (`SlideOpen`, `RotateOpen`, a `Release` or `PickUp` outside the cases above) | `E0114` on the call, naming the function; the rest is imported |
//!
//! Plan steps are numbered 1, 2, … in order; each spans its call (the
//! action the function name, a `place`'s relation the function name too,
//! an object the text between `<` and `>`). A call is
//! `Name(arg, …)` with arguments `<object>`, `"text"`, `'text'` or bare
//! words; anything else is `E0114` with the position.
//!
//! `instruction_summary`, `step_instructions` and unknown fields are
//! ignored.
//!
//! # Diagnostic codes
//!
//! Tolerated deviations are `E0110` warnings, unknown properties `E0111`
//! warnings, until dedicated warning codes exist (proposed: `W0110`
//! "tolerated JSON deviation", `W0111` "unknown GPT-4V object property").
//!
//! Invariants: every span points into the file; nothing panics; problems
//! are reported with the span of the offending value and the rest is still
//! imported; the work is linear in the input (object lookups are hashed).
//!
//! [`ast::File`]: crate::syntax::ast::File

use super::findings::gpt4v::{closing, CallFault, Gpt4vFinding};
use super::findings::shape::ShapeFinding;
use super::json::{self, JsonOptions, JsonString, JsonValue, ShapeFindings};
use crate::diagnostic::did_you_mean;
use crate::resolve::{ActionSpace, Env, EnvBuilder, Module, STDLIB};
use crate::source::{FileId, Span};
use crate::syntax::ast::{
    name_key, File, Ident, Item, Name, ObjectDecl, Plan, PlanStep, Scene, SceneEntry, StepNo,
    UseDecl,
};
use crate::syntax::Parsed;
use std::collections::HashMap;
use std::ops::Range;
use std::sync::OnceLock;

/// The environments, in the order their objects are collected.
const ENVIRONMENTS: &[&str] = &["environment_before", "environment", "environment_after"];

/// The object properties of the GPT-4V prompts.
const PROPERTIES: &[&str] = &["GRABBABLE", "BEING_GRABBED"];

/// The functions of the GPT-4V robot action list (and `PlaceOn`, read as
/// `Put`), with their arities. `Place` with two arguments is read as `Put`
/// too; with three it is grasp's own `place`.
const FUNCTIONS: &[(&str, usize)] = &[
    ("Grab", 1),
    ("MoveHand", 1),
    ("Release", 1),
    ("PickUp", 1),
    ("Put", 2),
    ("PlaceOn", 2),
    ("SlideOpen", 1),
    ("RotateOpen", 1),
];

/// Cheap content sniffing: a `task_cohesion` or `task_sequence` key (quoted
/// or not) somewhere after a `{`. Does not parse the file.
pub fn looks_like_gpt4v(text: &str) -> bool {
    let Some(brace) = text.find('{') else {
        return false;
    };
    let t = text.get(brace..).unwrap_or("");
    ["task_cohesion", "task_sequence"]
        .iter()
        .any(|k| has_key(t, k))
}

fn has_key(text: &str, key: &str) -> bool {
    text.match_indices(key).any(|(i, _)| {
        let before = text.get(..i).and_then(|b| b.chars().next_back());
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            return false;
        }
        let rest = text.get(i + key.len()..).unwrap_or("");
        let rest = rest.strip_prefix(['"', '\'']).unwrap_or(rest);
        rest.trim_start().starts_with(':')
    })
}

/// Import a GPT-4V task file (or a reply with the task in a fenced block).
pub fn import_gpt4v(file: FileId, text: &str) -> Parsed {
    let mut diagnostics = Vec::new();
    let masked = match fenced_block(text) {
        Some((fence, body)) => {
            diagnostics.push(
                Gpt4vFinding::Fenced {
                    span: Span::new(file, fence.start, fence.end),
                }
                .diagnostic(),
            );
            mask_outside(text, body)
        }
        None => None,
    };
    let source = masked.as_deref().unwrap_or(text);
    let parsed = json::parse(
        file,
        source,
        JsonOptions {
            lenient: true,
            ..JsonOptions::default()
        },
    );
    diagnostics.extend(parsed.diagnostics);
    let imp = Importer::new(file, diagnostics);
    json::imported(imp, parsed.value.as_ref(), Importer::task)
}

/// When the text does not start with `{`: the first line that opens a
/// ```` ``` ```` fence (its range) and the body after it, up to the closing
/// fence or the end of the file, if the body holds a `{`.
fn fenced_block(text: &str) -> Option<(Range<usize>, Range<usize>)> {
    let t = text.trim_start_matches('\u{feff}').trim_start();
    if t.starts_with('{') {
        return None;
    }
    let mut lines = line_ranges(text);
    let fence = lines.find(|r| line(text, r).trim_start().starts_with("```"))?;
    let body_start = next_line_start(text, fence.end);
    let body_end = lines
        .find(|r| line(text, r).trim_start().starts_with("```"))
        .map_or(text.len(), |r| r.start);
    let body = body_start..body_end.max(body_start);
    let content = text.get(body.clone())?;
    if !content.contains('{') {
        return None;
    }
    let fence_text = line(text, &fence);
    let lead = fence_text.len() - fence_text.trim_start().len();
    let fence = fence.start + lead..fence.start + fence_text.trim_end().len();
    Some((fence, body))
}

/// Byte ranges of the lines of `text`, without their line endings.
fn line_ranges(text: &str) -> impl Iterator<Item = Range<usize>> + '_ {
    let mut at = 0;
    std::iter::from_fn(move || {
        if at >= text.len() {
            return None;
        }
        let rest = text.get(at..)?;
        let len = rest.find('\n').unwrap_or(rest.len());
        let line = at..at + len;
        at += len + 1;
        let trimmed = line.start..line.end - usize::from(text.get(line.clone())?.ends_with('\r'));
        Some(trimmed)
    })
}

fn line<'a>(text: &'a str, r: &Range<usize>) -> &'a str {
    text.get(r.clone()).unwrap_or("")
}

/// The start of the line after the one that contains `at`.
fn next_line_start(text: &str, at: usize) -> usize {
    text.get(at..)
        .and_then(|rest| rest.find('\n'))
        .map_or(text.len(), |i| at + i + 1)
}

/// `text` with every byte outside `keep` replaced by a space (line breaks
/// kept), so offsets into it are offsets into `text`.
fn mask_outside(text: &str, keep: Range<usize>) -> Option<String> {
    let bytes: Vec<u8> = text
        .bytes()
        .enumerate()
        .map(|(i, b)| {
            if keep.contains(&i) || b == b'\n' {
                b
            } else {
                b' '
            }
        })
        .collect();
    String::from_utf8(bytes).ok()
}

/// The declarations of `std::tabletop`: plan actions and container kinds.
fn tabletop() -> &'static Env {
    static ENV: OnceLock<Env> = OnceLock::new();
    ENV.get_or_init(|| {
        let mut builder = EnvBuilder::new();
        for (i, (path, text)) in STDLIB.iter().enumerate() {
            if Module::from_path(path) == Some(Module::Tabletop) {
                let parsed = crate::syntax::parse(FileId(u32::try_from(i).unwrap_or(0)), text);
                builder.add_items(&parsed.file.items, Module::Tabletop);
            }
        }
        builder.finish().0
    })
}

fn is_container(kind: &str) -> bool {
    tabletop()
        .kind_chain(kind)
        .iter()
        .any(|k| k.flags.contains("container"))
}

/// The GPT-4V task format.
struct Gpt4v;

impl json::Format for Gpt4v {}

type Importer = json::Reader<Gpt4v>;

impl Importer {
    fn found(&mut self, f: Gpt4vFinding) {
        self.diagnostics.push(f.diagnostic());
    }

    fn task(&mut self, root: &JsonValue) -> File {
        if root.as_object().is_none() {
            self.found(Gpt4vFinding::NotAnObject {
                span: root.span,
                found: root.describe(),
            });
            return File::default();
        }
        let mut items = vec![Item::Use(UseDecl {
            path: vec!["std".to_string(), "tabletop".to_string()],
            span: Span::point(self.file, root.span.start as usize),
        })];
        let objects = self.scene(root);
        let by_key: HashMap<String, usize> = objects
            .as_ref()
            .map(|(_, objs)| {
                objs.iter()
                    .enumerate()
                    .map(|(i, o)| (name_key(&o.name.value), i))
                    .collect()
            })
            .unwrap_or_default();
        let plan = self.plan(root, objects.as_ref().map(|(_, o)| o.as_slice()), &by_key);
        if let Some((span, objs)) = objects {
            items.push(Item::Scene(Scene {
                name: None,
                entries: objs.into_iter().map(SceneEntry::Object).collect(),
                span,
            }));
        }
        if let Some(plan) = plan {
            items.push(Item::Plan(plan));
        }
        File { items }
    }

    // -------------------------------------------------------------- scene

    /// The objects of all environments (with the span of the first
    /// `objects` list), or `None` when there is no environment.
    fn scene(&mut self, root: &JsonValue) -> Option<(Span, Vec<ObjectDecl>)> {
        let envs: Vec<(&'static str, &JsonValue)> = ENVIRONMENTS
            .iter()
            .filter_map(|k| root.get(k).map(|v| (*k, v)))
            .collect();
        if envs.is_empty() {
            self.found(Gpt4vFinding::NoEnvironment {
                span: root.opening(),
            });
            return None;
        }
        let mut objs: Vec<ObjectDecl> = Vec::new();
        let mut by_key: HashMap<String, usize> = HashMap::new();
        let mut span = None;
        for (field, env) in envs {
            if env.as_object().is_none() {
                self.wrong_type(field, env, "an object with `objects`");
                continue;
            }
            let Some(list) = env.get("objects") else {
                self.found(Gpt4vFinding::NoObjects {
                    span: env.opening(),
                    environment: field,
                });
                continue;
            };
            let Some(entries) = list.as_array() else {
                self.wrong_type("objects", list, "a list of object names such as \"<can>\"");
                continue;
            };
            span.get_or_insert(list.span);
            // Names listed in this environment (for its properties).
            let mut here: HashMap<String, Span> = HashMap::new();
            for v in entries {
                let Some(s) = v.as_string() else {
                    self.found(Gpt4vFinding::ObjectNotAString {
                        span: v.span,
                        found: v.describe(),
                    });
                    continue;
                };
                let (name, range) = object_name(&s.value);
                let key = name_key(name);
                let name_span = s.source_span(range.clone());
                if key.is_empty() {
                    self.shape(ShapeFinding::EmptyName { span: s.span });
                    continue;
                }
                if let Some(first) = here.get(&key) {
                    self.shape(ShapeFinding::ListedTwice {
                        span: name_span,
                        first: *first,
                        name: name.to_string(),
                    });
                    continue;
                }
                here.insert(key.clone(), name_span);
                if by_key.contains_key(&key) {
                    continue;
                }
                by_key.insert(key, objs.len());
                let decl = self.object(s, name, range);
                objs.push(decl);
            }
            self.properties(field, env, &here);
        }
        span.map(|s| (s, objs))
    }

    fn object(&mut self, s: &JsonString, name: &str, range: Range<usize>) -> ObjectDecl {
        let kind_range =
            last_word(name).map_or(0..0, |r| range.start + r.start..range.start + r.end);
        let kind = self.kind_of_object(s, name, kind_range, "`box`, `can` or `table`");
        ObjectDecl {
            name: Name {
                value: name.to_string(),
                span: s.source_span(range),
            },
            kind,
            attrs: Vec::new(),
            span: s.span,
        }
    }

    /// `object_properties` and `spatial_relations` of one environment:
    /// `{"<can>": ["GRABBABLE"], …}`.
    fn properties(
        &mut self,
        env_field: &'static str,
        env: &JsonValue,
        listed: &HashMap<String, Span>,
    ) {
        for field in ["object_properties", "spatial_relations"] {
            let Some(v) = env.get(field) else { continue };
            let Some(members) = v.as_object() else {
                self.wrong_type(field, v, "an object {\"<name>\": [...]}");
                continue;
            };
            for (k, list) in members {
                let (name, range) = object_name(&k.value);
                if !listed.contains_key(&name_key(name)) {
                    let mut names: Vec<&str> = listed.keys().map(String::as_str).collect();
                    names.sort_unstable();
                    self.found(Gpt4vFinding::PropertyUnlisted {
                        span: k.source_span(range),
                        name: name.to_string(),
                        field,
                        environment: env_field,
                        close: did_you_mean(&name_key(name), names),
                    });
                }
                let Some(entries) = list.as_array() else {
                    self.wrong_type(field, list, "a list of strings per object");
                    continue;
                };
                for e in entries {
                    let what = format!("the entries of `{field}` are strings");
                    let Some(s) = self.string_entry(e, &what) else {
                        continue;
                    };
                    if field == "object_properties" && !PROPERTIES.contains(&s.value.as_str()) {
                        self.found(Gpt4vFinding::UnknownProperty {
                            span: s.content_span(),
                            property: s.value.clone(),
                            close: did_you_mean(&s.value, PROPERTIES.iter().copied()),
                        });
                    }
                }
            }
        }
    }

    // -------------------------------------------------------------- plan

    fn plan(
        &mut self,
        root: &JsonValue,
        objects: Option<&[ObjectDecl]>,
        by_key: &HashMap<String, usize>,
    ) -> Option<Plan> {
        let Some(cohesion) = root.get("task_cohesion") else {
            self.found(Gpt4vFinding::NoCohesion {
                span: root.opening(),
            });
            return None;
        };
        if cohesion.as_object().is_none() {
            self.wrong_type("task_cohesion", cohesion, "an object with `task_sequence`");
            return None;
        }
        let Some(sequence) = cohesion.get("task_sequence") else {
            self.found(Gpt4vFinding::NoSequence {
                span: cohesion.opening(),
            });
            return None;
        };
        let Some(entries) = sequence.as_array() else {
            self.wrong_type(
                "task_sequence",
                sequence,
                "a list of calls such as \"Grab(<can>)\"",
            );
            return None;
        };
        let kind_of = |key: &str| -> Option<String> {
            let i = *by_key.get(key)?;
            objects?.get(i).map(|o| o.kind.name.clone())
        };
        let mut mapper = Mapper::default();
        for v in entries {
            let what = "a step of `task_sequence` is a string such as \"Grab(<can>)\"";
            let Some(s) = self.string_entry(v, what) else {
                continue;
            };
            match parse_call(&s.value) {
                Ok(call) => self.step(s, &call, &mut mapper, &kind_of),
                Err(e) => self.found(Gpt4vFinding::BadCall {
                    span: s.source_span(e.at),
                    fault: e.fault,
                }),
            }
        }
        Some(Plan {
            name: None,
            steps: mapper.steps,
            span: sequence.span,
        })
    }

    /// One call of `task_sequence`, mapped as the module documentation says.
    fn step(
        &mut self,
        s: &JsonString,
        call: &Call,
        m: &mut Mapper,
        kind_of: &dyn Fn(&str) -> Option<String>,
    ) {
        let span = s.source_span(call.range.clone());
        let callee = Ident {
            name: call.name.clone(),
            span: s.source_span(call.name_range.clone()),
        };
        let Some(names) = self.arguments(s, call) else {
            return;
        };
        let known = if call.name.eq_ignore_ascii_case("place") && names.len() == 2 {
            Some(&("Put", 2))
        } else {
            FUNCTIONS
                .iter()
                .find(|(f, _)| f.eq_ignore_ascii_case(&call.name))
        };
        if let Some((function, arity)) = known {
            if names.len() != *arity {
                self.found(Gpt4vFinding::Arity {
                    span,
                    function,
                    takes: *arity,
                    given: names.len(),
                });
                return;
            }
        }
        let key = |n: &Name| name_key(&n.value);
        match (known.map(|(f, _)| *f), names.as_slice()) {
            (Some("Grab"), [x]) => {
                m.push("pick", callee.span, vec![x.clone()], span);
                m.held = Some(key(x));
                m.placed = None;
            }
            (Some("Put" | "PlaceOn"), [x, y]) => m.put(x, y, kind_of, callee.span, span),
            (Some("MoveHand"), _) => {}
            (Some("PickUp"), [x]) => {
                if m.held.as_deref() != Some(key(x).as_str()) {
                    self.found(Gpt4vFinding::PickUpNotHeld {
                        span,
                        function: call.name.clone(),
                        object: x.value.clone(),
                    });
                }
            }
            (Some("Release"), [x]) => self.release(call, x, span, m),
            _ => self.other(call, callee, names, span, m),
        }
    }

    /// The call's arguments as names; `None`, reported, when one is empty.
    fn arguments(&mut self, s: &JsonString, call: &Call) -> Option<Vec<Name>> {
        if let Some(empty) = call.args.iter().find(|a| name_key(&a.value).is_empty()) {
            self.found(Gpt4vFinding::EmptyArgument {
                span: s.source_span(empty.written.clone()),
                function: call.name.clone(),
            });
            return None;
        }
        let names = call
            .args
            .iter()
            .map(|a| Name {
                value: a.value.clone(),
                span: s.source_span(a.range.clone()),
            })
            .collect();
        Some(names)
    }

    /// `Release(x)`: the end of placing `x`; reported when the last step did
    /// not place it (and then, if `x` is held, it is let go).
    fn release(&mut self, call: &Call, x: &Name, span: Span, m: &mut Mapper) {
        let key = name_key(&x.value);
        if m.placed.as_deref() == Some(key.as_str()) {
            m.placed = None;
        } else {
            self.found(Gpt4vFinding::ReleaseNotPlaced {
                span,
                function: call.name.clone(),
                object: x.value.clone(),
            });
            if m.held.as_deref() == Some(key.as_str()) {
                m.held = None;
            }
        }
    }

    /// A function without a fixed mapping: the plan action of its lower-case
    /// name, if `std::tabletop` declares one with as many parameters.
    fn other(&mut self, call: &Call, callee: Ident, names: Vec<Name>, span: Span, m: &mut Mapper) {
        let lower = call.name.to_ascii_lowercase();
        let env = tabletop();
        let Some(action) = env.action(ActionSpace::Plan, &lower) else {
            let mut candidates: Vec<&str> = FUNCTIONS.iter().map(|(f, _)| *f).collect();
            let declared = env.action_names(ActionSpace::Plan);
            candidates.extend(declared.iter().copied());
            self.found(Gpt4vFinding::UnsupportedFunction {
                span,
                function: call.name.clone(),
                close: did_you_mean(&call.name, candidates),
            });
            return;
        };
        if action.params.len() != names.len() {
            self.found(Gpt4vFinding::ActionArity {
                span,
                function: call.name.clone(),
                given: names.len(),
                takes: action.params.len(),
            });
            return;
        }
        match (lower.as_str(), names.first()) {
            ("pick", Some(x)) => {
                m.held = Some(name_key(&x.value));
                m.placed = None;
            }
            ("place", Some(x)) => {
                m.held = None;
                m.placed = Some(name_key(&x.value));
            }
            _ => m.placed = None,
        }
        m.push(&lower, callee.span, names, span);
    }
}

/// Plan steps so far and what the hand does.
#[derive(Default)]
struct Mapper {
    steps: Vec<PlanStep>,
    /// The object grabbed and not yet put (by key).
    held: Option<String>,
    /// The object the last step placed, not yet released (by key).
    placed: Option<String>,
}

impl Mapper {
    /// `Put(x, y)`: place `x` into `y` when `y`'s kind (or last word) is a
    /// container, else on top of it.
    fn put(
        &mut self,
        x: &Name,
        y: &Name,
        kind_of: &dyn Fn(&str) -> Option<String>,
        callee: Span,
        span: Span,
    ) {
        let kind = kind_of(&name_key(&y.value)).unwrap_or_else(|| {
            let words = last_word(&y.value).unwrap_or(0..0);
            y.value.get(words).unwrap_or("").to_string()
        });
        let relation = if is_container(&kind) {
            "into"
        } else {
            "on_top_of"
        };
        let r = Name {
            value: relation.to_string(),
            span: callee,
        };
        self.push("place", callee, vec![x.clone(), r, y.clone()], span);
        self.held = None;
        self.placed = Some(name_key(&x.value));
    }

    fn push(&mut self, action: &str, action_span: Span, args: Vec<Name>, span: Span) {
        let value = u32::try_from(self.steps.len() + 1).unwrap_or(u32::MAX);
        self.steps.push(PlanStep {
            number: StepNo { value, span },
            action: Ident {
                name: action.to_string(),
                span: action_span,
            },
            args,
            frames: None,
            span,
        });
    }
}

// ------------------------------------------------------------------ calls

/// `Name(arg, …)`, as byte ranges of the decoded string.
#[derive(Debug)]
struct Call {
    name: String,
    name_range: Range<usize>,
    args: Vec<Arg>,
    /// From the name to the closing `)`.
    range: Range<usize>,
}

#[derive(Debug)]
struct Arg {
    /// The argument without `<>` or quotes, trimmed.
    value: String,
    range: Range<usize>,
    /// The argument as written (brackets or quotes included).
    written: Range<usize>,
}

/// Why a step is not a call, and where.
#[derive(Debug)]
struct CallError {
    at: Range<usize>,
    fault: CallFault,
}

fn fail(at: Range<usize>, fault: CallFault) -> CallError {
    CallError { at, fault }
}

/// What stands at `at` (`None`: the end of the step), and its range (one
/// character).
fn found_at(s: &str, at: usize) -> (Option<char>, Range<usize>) {
    match s.get(at..).and_then(|t| t.chars().next()) {
        None => (None, at..at),
        Some(c) => (Some(c), at..at + c.len_utf8()),
    }
}

fn skip_spaces(s: &str, mut at: usize) -> usize {
    while let Some(c) = s.get(at..).and_then(|t| t.chars().next()) {
        if !c.is_whitespace() {
            break;
        }
        at += c.len_utf8();
    }
    at
}

fn parse_call(s: &str) -> Result<Call, CallError> {
    let start = skip_spaces(s, 0);
    let rest = s.get(start..).unwrap_or("");
    let name_len: usize = rest
        .char_indices()
        .take_while(|(i, c)| c.is_ascii_alphabetic() || *c == '_' || (*i > 0 && c.is_ascii_digit()))
        .map(|(_, c)| c.len_utf8())
        .sum();
    let trimmed_end = s.trim_end().len().max(start);
    if name_len == 0 {
        let at = if start >= trimmed_end {
            0..s.len()
        } else {
            start..trimmed_end
        };
        return Err(fail(at, CallFault::NotACall));
    }
    let name_range = start..start + name_len;
    let name = s.get(name_range.clone()).unwrap_or("").to_string();
    let mut at = skip_spaces(s, name_range.end);
    if s.get(at..).and_then(|t| t.chars().next()) != Some('(') {
        let (found, r) = found_at(s, at);
        return Err(fail(r, CallFault::NoParen { name, found }));
    }
    let open = at;
    at += 1;
    let mut args = Vec::new();
    at = skip_spaces(s, at);
    if s.get(at..).is_some_and(|t| t.starts_with(')')) {
        at += 1;
    } else {
        loop {
            at = skip_spaces(s, at);
            let arg = argument(s, at, open)?;
            at = skip_spaces(s, arg.written.end);
            args.push(arg);
            match s.get(at..).and_then(|t| t.chars().next()) {
                Some(',') => at += 1,
                Some(')') => {
                    at += 1;
                    break;
                }
                None => return Err(fail(open..open + 1, CallFault::Unclosed)),
                Some(_) => {
                    let (found, r) = found_at(s, at);
                    return Err(fail(r, CallFault::NoCommaOrParen { found }));
                }
            }
        }
    }
    let end = at;
    let after = skip_spaces(s, end);
    if after < s.len() {
        return Err(fail(after..trimmed_end.max(after), CallFault::TrailingText));
    }
    Ok(Call {
        name,
        name_range: name_range.clone(),
        args,
        range: name_range.start..end,
    })
}

/// One argument at `at`: `<object>`, `"text"`, `'text'` or bare words up
/// to `,` or `)`.
fn argument(s: &str, at: usize, open: usize) -> Result<Arg, CallError> {
    let first = s.get(at..).and_then(|t| t.chars().next());
    let open_with = match first {
        Some(c @ ('<' | '"' | '\'')) => c,
        Some(',' | ')') | None => {
            let (found, r) = found_at(s, at);
            let r = if first.is_none() { open..open + 1 } else { r };
            return Err(fail(r, CallFault::NoArgument { found }));
        }
        Some(_) => {
            let rest = s.get(at..).unwrap_or("");
            let len = rest.find([',', ')']).unwrap_or(rest.len());
            if let Some(bad) = rest
                .get(..len)
                .and_then(|t| t.find(['(', '<', '>', '"', '\'']))
            {
                let (found, r) = found_at(s, at + bad);
                return Err(fail(r, CallFault::InArgument { found }));
            }
            let (value, range) = trimmed(s, at..at + len);
            return Ok(Arg {
                value,
                range: range.clone(),
                written: range,
            });
        }
    };
    let inner = at + 1;
    let rest = s.get(inner..).unwrap_or("");
    let (close, _) = closing(open_with);
    let Some(len) = rest.find(close) else {
        return Err(fail(
            at..inner,
            CallFault::UnclosedArgument { open: open_with },
        ));
    };
    let (value, range) = trimmed(s, inner..inner + len);
    Ok(Arg {
        value,
        range,
        written: at..inner + len + close.len_utf8(),
    })
}

/// The text of `r` without surrounding whitespace, and its range.
fn trimmed(s: &str, r: Range<usize>) -> (String, Range<usize>) {
    let t = s.get(r.clone()).unwrap_or("");
    let lead = t.len() - t.trim_start().len();
    let v = t.trim();
    (v.to_string(), r.start + lead..r.start + lead + v.len())
}

// ------------------------------------------------------------------ names

/// `<can>` → `can` and its range in the string (whitespace and the angle
/// brackets dropped).
fn object_name(s: &str) -> (&str, Range<usize>) {
    let t = s.trim();
    let lead = s.len() - s.trim_start().len();
    let (inner, offset) = match t.strip_prefix('<') {
        Some(rest) => (rest, lead + 1),
        None => (t, lead),
    };
    let inner = inner.strip_suffix('>').unwrap_or(inner);
    let lead2 = inner.len() - inner.trim_start().len();
    let name = inner.trim();
    let start = offset + lead2;
    (name, start..start + name.len())
}

/// The range of the last word of a name (words separated by whitespace or
/// `_`).
fn last_word(name: &str) -> Option<Range<usize>> {
    let end = name
        .trim_end_matches(|c: char| c.is_whitespace() || c == '_')
        .len();
    let head = name.get(..end)?;
    let start = head
        .rfind(|c: char| c.is_whitespace() || c == '_')
        .map_or(0, |i| {
            i + head
                .get(i..)
                .and_then(|t| t.chars().next())
                .map_or(1, char::len_utf8)
        });
    (start < end).then_some(start..end)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_words() {
        assert_eq!(object_name(" <office_table> "), ("office_table", 2..14));
        assert_eq!(object_name("can"), ("can", 0..3));
        assert_eq!(object_name("< big can>"), ("big can", 2..9));
        assert_eq!(object_name("<>").0, "");
        assert_eq!(last_word("office_table"), Some(7..12));
        assert_eq!(last_word("can"), Some(0..3));
        assert_eq!(last_word("big  can_"), Some(5..8));
        assert_eq!(last_word("_"), None);
        assert_eq!(last_word("é_ü"), Some(3..5));
    }

    #[test]
    fn calls() {
        let c = parse_call(" Put(<can>, <tray> ) ").unwrap();
        assert_eq!((c.name.as_str(), c.range.clone()), ("Put", 1..20));
        let v: Vec<(&str, Range<usize>)> = c
            .args
            .iter()
            .map(|a| (a.value.as_str(), a.range.clone()))
            .collect();
        assert_eq!(v, [("can", 6..9), ("tray", 13..17)]);
        let c = parse_call("MoveHand(\"near the can\")").unwrap();
        assert_eq!(c.args[0].value, "near the can");
        assert_eq!(c.args[0].written, 9..23);
        assert_eq!(parse_call("Release()").unwrap().args.len(), 0);
        assert_eq!(parse_call("Grab(can)").unwrap().args[0].range, 5..8);
        let e = parse_call("Grab(<can)").unwrap_err();
        assert_eq!(e.at, 5..6);
        assert_eq!(e.fault, CallFault::UnclosedArgument { open: '<' });
        let e = parse_call("Grab(<a> <b>)").unwrap_err();
        assert_eq!(e.fault, CallFault::NoCommaOrParen { found: Some('<') });
        let e = parse_call("Grab(<a>").unwrap_err();
        assert_eq!(e.fault, CallFault::Unclosed);
        assert_eq!(parse_call("Grab <can>").unwrap_err().at, 5..6);
        assert_eq!(parse_call("Grab(<can>) now").unwrap_err().at, 12..15);
        assert_eq!(parse_call("Grab(<a>,)").unwrap_err().at, 9..10);
        assert_eq!(parse_call("Grab(<a>").unwrap_err().at, 4..5);
        assert_eq!(parse_call("Grab(<a> <b>)").unwrap_err().at, 9..10);
        assert_eq!(parse_call("   ").unwrap_err().at, 0..3);
        assert_eq!(parse_call("grab the can").unwrap_err().at, 5..6);
    }

    #[test]
    fn sniffing() {
        assert!(looks_like_gpt4v("{\"task_cohesion\": {}}"));
        assert!(looks_like_gpt4v("{task_cohesion\": {"));
        assert!(looks_like_gpt4v("```python\n{'task_sequence' : []}\n```"));
        assert!(!looks_like_gpt4v("{\"my_task_sequence\": []}"));
        assert!(!looks_like_gpt4v("{\"object_list\": []}"));
        assert!(!looks_like_gpt4v("task_cohesion: 1"));
    }

    #[test]
    fn the_module_example() {
        let text = r#"{"task_cohesion": {"task_sequence": ["MoveHand(\"near the sponge\")", "Grab(<sponge>)", "PickUp(<sponge>)", "Put(<sponge>, <box>)", "Release(<sponge>)"]},
            "environment_before": {"objects": ["<sponge>", "<box>", "<kitchen_table>"]}}"#;
        let p = import_gpt4v(FileId(0), text);
        assert!(p.diagnostics.is_empty(), "{:#?}", p.diagnostics);
        assert_eq!(
            crate::fmt::format_file(&p.file, &[]),
            "use std::tabletop\n\nscene {\n  sponge: sponge\n  box: box\n  kitchen_table: table\n}\n\nplan {\n  1: pick sponge\n  2: place sponge into box\n}\n"
        );
    }

    #[test]
    fn containers_come_from_the_stdlib() {
        assert!(is_container("box"));
        assert!(is_container("drawer"));
        // Things go on a tray (GPT-4V's `on(<tray>)`), not into it.
        assert!(!is_container("tray"));
        assert!(!is_container("cube"));
        assert!(tabletop().action(ActionSpace::Plan, "open").is_some());
    }
}
