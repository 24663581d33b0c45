//! The LongVIL *prediction* importer: what a model wrote for a task — one
//! English sentence and one code string per step — checked against the
//! task's objects and turned into a grasp [`ast::File`]:
//!
//! ```text
//! {"action_sequences": ["A hand picks up the green cuboid and then places it in front of the blue hexagonal prism.", …],
//!  "code": ["green_cuboid_pos=getpos('green cuboid')\nmoveto(green_cuboid_pos)\npick()\n…", …]}
//!
//! use std::longvil                        // from the task file
//! scene ID { … }                          // from the task file (spans there)
//! plan ID { 1: pick "green cuboid"  2: place "green cuboid" front "blue hexagonalprism" … }
//! code ID { step 1 { … pick() }  step 2 { … place() } … }
//! ```
//!
//! # Inputs
//!
//! - A prediction file (`Result.json`): `action_sequences` (a list of
//!   sentences; entries written as LongVIL calls such as
//!   `"pick('green cuboid')"` are read too) and `code` (a list of strings,
//!   one per sentence, or one string), with the task given separately as a
//!   [`TaskContext`] (see [`task_context`], [`load_task`]).
//! - A bundle, task and prediction in one file. Two layouts:
//!   `{"task": {…task…}, "prediction": {"action_sequences": […], "code": […]}}`,
//!   or the task's own fields plus `predicted_action_sequences` and
//!   `predicted_code`. The task's own `action_sequences` and `code` (the
//!   ground truth) are ignored. An explicit `task` argument takes precedence
//!   over a bundled one.
//! - Without any task, the objects are the names the prediction uses (the
//!   code's `getpos` names first, then the sentences'), kinds taken from the
//!   last word as in [`super::longvil`], positions unknown (a warning says
//!   so).
//!
//! # Plan sentences (a controlled language, no model)
//!
//! A sentence is a series of clauses joined by `and`, `then`, `and then`,
//! `,`, `;` or `.`:
//!
//! ```text
//! clause  := [subject] verb …            subject := [a|the] [left|right|robot|human…] hand|arm|person|robot|gripper…
//! pick    := (picks [up] | grasps | grabs | takes | lifts [up]) OBJECT [up]
//! place   := (places | puts | moves | sets | drops | stacks | lays) [it] [down] [OBJECT] WHERE REFERENCE
//! open    := opens OBJECT          close := (closes | shuts) OBJECT
//! WHERE   := in front of → front | behind, in back of → behind | (to|on|at) the left of, left of → left
//!          | … right of → right | on top of, on, onto, atop, upon → top | into, in, inside, within → into
//! ```
//!
//! Any tense (`picks`, `picked`, `picking`) is read; `(Frames 19, 47, 61)`
//! becomes the steps' `@frames`; other remarks in brackets are ignored with
//! a warning; a leading `1.` or `Step 1:` is skipped. `place` without an
//! object places what the last `pick` took (across sentences too). Each
//! clause is one plan step, numbered consecutively over the whole plan.
//! A sentence outside the language is `E0114` with the accepted forms.
//!
//! # Object names
//!
//! Every name (in sentences, and the object arguments of `getpos`, `pick`,
//! `place`, `open`, `close` in code) is resolved against the task's object
//! list, articles dropped:
//! 1. the same name (spaces and underscores alike): taken silently;
//! 2. the same letters and digits ignoring case, spaces, hyphens
//!    (`blue hexagonal prism` → `blue hexagonalprism`);
//! 3. the name is one object's name cut at a word boundary at its start or
//!    end (`box` → `blue box`, `hexagonal prism` → `blue hexagonalprism`);
//! 4. one object's name is the end or start of the name
//!    (`blue box` → `box`).
//!
//! The first rule with exactly one object decides; rules 2–4 warn, naming
//! the choice (one warning per distinct resolution, listing where it was
//! used). Several objects under a rule, or none under any, is an error
//! listing the candidates (code `E0201`, message `unknown object …`, the
//! checker's own wording, so the checker's later report of the same name is
//! merged with it). Nothing is invented.
//!
//! # Code
//!
//! When there are as many code strings as sentences, each string is the
//! code of its sentence; it is split into steps after each action primitive
//! (`pick`, `place`, `open`, `close`) as [`super::longvil`] does, numbered
//! consecutively, so a sentence's steps and its code's steps carry the same
//! numbers, and statements after the last action of a string belong to its
//! last step. Otherwise (one string, or one line per string as in task
//! files) the strings are one stream split the same way, and statements
//! after its last action belong to the last step. Before parsing (with
//! [`super::python`], never executed): ```` ``` ````/```` ```python ```` fences and
//! `<begin_code>`/`<end_code>`/`<end_action>` markers are removed,
//! typographic quotes used as string delimiters become straight ones, and
//! non-ASCII spaces become spaces — each with a warning. Spans still point
//! at the bytes of the file. The second argument of `getpos` becomes a
//! relation when it is an identifier, else stays a string (the checker
//! reports it).
//!
//! A sentence and its code string must describe the same number of steps;
//! with another layout, the plan and the code must have the same number of
//! steps: `E0209` otherwise (the checker's own step alignment does not run
//! after import errors, so this is the one report).
//!
//! # Diagnostic codes
//!
//! Warnings use placeholder codes until the proposed ones exist (see
//! [`CODE_NORMALISED`], [`CODE_APPROXIMATE`], [`CODE_NO_TASK`]).
//!
//! Invariants: every span lies inside its file (the prediction's or the
//! task's), on character boundaries; problems are reported with the span of
//! the offending words and the rest is still imported; nothing panics; the
//! work is linear in the input (name lookups are hashed).
//!
//! [`ast::File`]: crate::syntax::ast::File

use super::code::code_stmt;
use super::findings::prediction::{
    Ambiguity, Approximation, Entries, PredictionFinding, Unreadable, PREDICTION_FIELDS,
};
use super::json::{self, JsonKind, JsonOptions, JsonString, JsonValue, ShapeFindings};
use super::longvil::import_longvil;
use super::noise;
use super::python::{self, PyExpr, PyStmt};
use super::text::words;
use crate::codes::Code as DiagCode;
use crate::diagnostic::{did_you_mean, sort_diagnostics, Diagnostic};
use crate::source::{FileId, Span};
use crate::syntax::ast::{
    name_key, Attr, Code, File, Frames, Ident, Item, Name, ObjectDecl, Plan, PlanStep, Scene,
    SceneEntry, StepNo, UseDecl, Value,
};
use crate::syntax::Parsed;
use std::collections::HashMap;
use std::ops::Range;
use std::sync::OnceLock;

/// Placeholder for the proposed `W0101` "input normalised" (fences, markers,
/// typographic quotes, odd spaces, ignored remarks). Emitted as a warning.
pub const CODE_NORMALISED: DiagCode = DiagCode::Normalised;
/// Placeholder for the proposed `W0102` "name resolved approximately".
/// Emitted as a warning.
pub const CODE_APPROXIMATE: DiagCode = DiagCode::ApproximateName;
/// Placeholder for the proposed `W0103` "no task: objects taken from the
/// prediction, positions unknown". Emitted as a warning.
pub const CODE_NO_TASK: DiagCode = DiagCode::NoTask;

/// The primitives after whose call a code step ends.
use super::longvil::{ends_step, starts_with_action, StepBuilder};

mod names;
mod sentence;
mod task;

use names::*;
use sentence::*;
pub use task::*;

/// At most this many places are labelled in one approximate-name warning.
const MAX_LABELS: usize = 6;

// ====================================================================== sniffing

/// Cheap content sniffing (no full parse): a JSON object with
/// `predicted_action_sequences`/`predicted_code`, or `task` and
/// `prediction`, or `action_sequences` whose first entry is a sentence
/// (has a space, no `(`), or a `code` list without `object_list`.
pub fn looks_like_prediction(text: &str) -> bool {
    let t = text.trim_start_matches('\u{feff}').trim_start();
    if !t.starts_with('{') {
        return false;
    }
    if key_at(t, "predicted_action_sequences").is_some()
        || key_at(t, "predicted_code").is_some()
        || (key_at(t, "prediction").is_some() && key_at(t, "task").is_some())
    {
        return true;
    }
    if let Some(after) = key_at(t, "action_sequences") {
        if let Some(first) = first_list_string(t.get(after..).unwrap_or("")) {
            return first.contains(' ') && !first.contains('(');
        }
    }
    key_at(t, "code").is_some() && key_at(t, "object_list").is_none()
}

/// The offset after `"key"` and its `:`, for the first occurrence of the
/// key followed by a colon.
fn key_at(text: &str, key: &str) -> Option<usize> {
    let quoted = format!("\"{key}\"");
    text.match_indices(&quoted).find_map(|(i, _)| {
        let rest = text.get(i + quoted.len()..)?;
        let trimmed = rest.trim_start();
        trimmed
            .strip_prefix(':')
            .map(|_| i + quoted.len() + (rest.len() - trimmed.len()) + 1)
    })
}

/// The raw text of the first string of a list at the start of `text`
/// (after whitespace), up to 400 bytes.
fn first_list_string(text: &str) -> Option<&str> {
    let t = text.trim_start().strip_prefix('[')?.trim_start();
    let body = t.strip_prefix('"')?;
    let mut escaped = false;
    for (i, c) in body.char_indices() {
        if i > 400 {
            return body.get(..i);
        }
        match c {
            _ if escaped => escaped = false,
            '\\' => escaped = true,
            '"' => return body.get(..i),
            _ => {}
        }
    }
    Some(body)
}

// ====================================================================== import

/// Import a LongVIL prediction (see the module documentation for the
/// accepted layouts). `task` gives the objects and the scene; without it, a
/// task bundled in `text` is used, and failing that the objects are the
/// names the prediction mentions.
pub fn import_prediction(file: FileId, text: &str, task: Option<&TaskContext>) -> Parsed {
    let parsed = json::parse(
        file,
        text,
        JsonOptions {
            lenient: true,
            ..JsonOptions::default()
        },
    );
    let mut imp = Importer::new(file);
    imp.diagnostics = parsed.diagnostics;
    let file_ast = match &parsed.value {
        Some(root) => imp.root(text, root, task),
        None => {
            // The prediction is unreadable; keep the task's scene so the
            // program still says what the task was.
            let mut items = Vec::new();
            if let Some(t) = task {
                imp.diagnostics.extend(t.diagnostics.iter().cloned());
                items.extend(t.uses.iter().cloned().map(Item::Use));
                items.push(Item::Scene(t.scene.clone()));
            }
            File { items }
        }
    };
    let mut diagnostics = imp.diagnostics;
    sort_diagnostics(&mut diagnostics);
    Parsed {
        file: file_ast,
        comments: Vec::new(),
        diagnostics,
    }
}

/// What the hand holds while reading the plan.
#[derive(Clone)]
enum Held {
    Nothing,
    /// The object, and whether its name was resolved (an unresolved one is
    /// reported where it was written, so later uses point there too).
    Object(Name, bool),
    /// A sentence that could not be read may have changed it.
    Unknown,
}

impl Held {
    fn object(name: Name, resolved: bool) -> Held {
        Held::Object(name, resolved)
    }
}

struct Importer {
    file: FileId,
    diagnostics: Vec<Diagnostic>,
    objects: Objects,
    /// The objects come from a task (else from the prediction's names).
    from_task: bool,
    /// Spans of the objects found in the prediction (no task): name, kind
    /// and colour ranges.
    found: Vec<FoundObject>,
    approx: Vec<Approx>,
    approx_index: HashMap<(String, usize), usize>,
}

impl ShapeFindings for Importer {
    fn findings(&mut self) -> &mut Vec<Diagnostic> {
        &mut self.diagnostics
    }

    fn shape_help(&self) -> Option<&'static str> {
        Some(PREDICTION_FIELDS)
    }
}

impl Importer {
    /// Report `f`.
    fn push(&mut self, f: PredictionFinding) {
        self.diagnostics.push(f.diagnostic());
    }
}

/// An object named only by the prediction.
struct FoundObject {
    name: Name,
    kind: Ident,
    color: Option<Name>,
}

/// Where a file's prediction fields are, and whether a task is bundled.
struct Layout<'a> {
    bundled: Option<&'a JsonValue>,
    pred: &'a JsonValue,
    plan_key: &'static str,
    code_key: &'static str,
}

impl Layout<'_> {
    /// The layout of `root`: `task` and `prediction`, the task's fields
    /// with `predicted_…` ones, or a bare prediction (a task beside it when
    /// `object_list` is there).
    fn of(root: &JsonValue) -> Layout<'_> {
        let (bundled, pred, plan_key, code_key) = if let Some(p) = root.get("prediction") {
            (root.get("task"), p, "action_sequences", "code")
        } else if root.get("predicted_action_sequences").is_some()
            || root.get("predicted_code").is_some()
        {
            (
                Some(root),
                root,
                "predicted_action_sequences",
                "predicted_code",
            )
        } else {
            (
                root.get("object_list").map(|_| root),
                root,
                "action_sequences",
                "code",
            )
        };
        Layout {
            bundled,
            pred,
            plan_key,
            code_key,
        }
    }
}

/// What one plan entry produced.
struct EntryPlan {
    steps: usize,
    ok: bool,
    span: Span,
}

/// What one code entry produced.
struct EntryCode {
    steps: usize,
    ok: bool,
    span: Span,
}

impl Importer {
    fn new(file: FileId) -> Importer {
        Importer {
            file,
            diagnostics: Vec::new(),
            objects: Objects::default(),
            from_task: false,
            found: Vec::new(),
            approx: Vec::new(),
            approx_index: HashMap::new(),
        }
    }

    /// The whole file: where its fields are, the task's objects, then the
    /// code and the plan, read and compared.
    fn root(&mut self, text: &str, root: &JsonValue, task: Option<&TaskContext>) -> File {
        if root.as_object().is_none() {
            self.push(PredictionFinding::NotAnObject {
                span: root.span,
                found: root.describe(),
            });
            return File::default();
        }
        let Layout {
            bundled,
            pred,
            plan_key,
            code_key,
        } = Layout::of(root);
        if pred.as_object().is_none() {
            self.push(PredictionFinding::PredictionNotAnObject {
                span: pred.span,
                found: pred.describe(),
            });
            return File::default();
        }
        let own;
        let ctx = match (task, bundled) {
            (Some(t), _) => Some(t),
            (None, Some(t)) => {
                own = self.bundled_task(text, t);
                own.as_ref()
            }
            (None, None) => None,
        };
        let plan_v = pred.get(plan_key);
        let code_v = pred.get(code_key);
        if plan_v.is_none() && code_v.is_none() {
            self.push(PredictionFinding::NoFields {
                span: pred.opening(),
                plan_key: plan_key.to_string(),
                code_key: code_key.to_string(),
            });
        }

        let mut items = Vec::new();
        let name = self.take_task(ctx, root, &mut items);

        let (plan, code) = self.plan_and_code(plan_v, code_v, plan_key, code_key, name);
        self.report_approximations();

        match ctx {
            Some(t) => items.push(Item::Scene(t.scene.clone())),
            None => items.push(Item::Scene(self.found_scene(root.span))),
        }
        items.extend(plan.map(Item::Plan));
        items.extend(code.map(Item::Code));
        File { items }
    }

    /// The code, then the plan (code first: without a task its names
    /// define the objects), each named `name`, compared step by step.
    fn plan_and_code(
        &mut self,
        plan_v: Option<&JsonValue>,
        code_v: Option<&JsonValue>,
        plan_key: &str,
        code_key: &str,
        name: Option<Name>,
    ) -> (Option<Plan>, Option<Code>) {
        let per_entry = match (
            plan_v.and_then(JsonValue::as_array),
            code_v.map(|v| &v.kind),
        ) {
            (Some(p), Some(JsonKind::Array(c))) => p.len() == c.len(),
            _ => false,
        };
        let code = code_v.and_then(|v| self.code(v, code_key, name.clone(), per_entry));
        let plan = plan_v.and_then(|v| self.plan(v, plan_key, name));
        if let (Some((plan, plan_entries)), Some((code, code_entries))) = (&plan, &code) {
            self.compare(plan, plan_entries, code, code_entries, plan_v, code_v);
        }
        (plan.map(|p| p.0), code.map(|c| c.0))
    }

    /// The task bundled in the file, read as a task file (the rest of the
    /// text blanked, its ground truth emptied); `None` when it is not an
    /// object (reported) or has no scene (its diagnostics kept).
    fn bundled_task(&mut self, text: &str, t: &JsonValue) -> Option<TaskContext> {
        if t.as_object().is_none() {
            self.push(PredictionFinding::TaskNotAnObject {
                span: t.span,
                found: t.describe(),
            });
            return None;
        }
        let masked = masked_task(text, t);
        let parsed = import_longvil(self.file, &masked);
        let own = task_context(&parsed);
        if own.is_none() {
            self.diagnostics.extend(parsed.diagnostics);
        }
        own
    }

    /// The objects, `use`s (into `items`) and the task's diagnostics from
    /// `ctx`, or without a task the warning and `use std::longvil`; the
    /// name of the scene, plan and code.
    fn take_task(
        &mut self,
        ctx: Option<&TaskContext>,
        root: &JsonValue,
        items: &mut Vec<Item>,
    ) -> Option<Name> {
        match ctx {
            Some(t) => {
                self.from_task = true;
                self.diagnostics.extend(t.diagnostics.iter().cloned());
                for o in &t.objects {
                    self.objects.add(&o.name.value);
                }
                items.extend(t.uses.iter().cloned().map(Item::Use));
                t.scene.name.clone()
            }
            None => {
                self.push(PredictionFinding::NoTask {
                    span: root.opening(),
                });
                items.push(Item::Use(UseDecl {
                    path: vec!["std".to_string(), "longvil".to_string()],
                    span: Span::point(self.file, root.span.start as usize),
                }));
                None
            }
        }
    }

    // -------------------------------------------------------------- names

    /// Resolve a name written at `span`; `exact_only` for the code's names
    /// when there is no task (they define the objects). Without a task an
    /// unknown name becomes a new object. Returns the name to use (the
    /// object's, or the words as written when unresolved).
    fn name(
        &mut self,
        written: &str,
        span: Span,
        locate: &dyn Fn(Range<usize>) -> Span,
        exact_only: bool,
    ) -> Name {
        let written_trim = written.trim();
        let chars = written_trim.chars().count();
        let too_long = chars > MAX_NAME_CHARS;
        let resolved = self.objects.resolve(written_trim, exact_only || too_long);
        let value = match resolved {
            Resolved::Found(i, rule) => {
                if rule != Rule::Exact {
                    self.note_approx(written_trim, i, rule, span);
                }
                if rule == Rule::Exact {
                    written_trim.to_string()
                } else {
                    self.objects.name(i).to_string()
                }
            }
            _ if too_long => {
                let shown: String = written_trim.chars().take(40).collect();
                self.push(PredictionFinding::NameTooLong {
                    span,
                    shown,
                    chars,
                    max: MAX_NAME_CHARS,
                });
                written_trim.to_string()
            }
            Resolved::Ambiguous(ids, total, rule) => {
                self.ambiguous(written_trim, span, &ids, total, rule);
                written_trim.to_string()
            }
            Resolved::Unknown if !self.from_task && !normalise(written_trim).0.is_empty() => {
                let i = self.objects.add(written_trim);
                self.found.push(found_object(written, span, locate));
                debug_assert_eq!(i + 1, self.found.len());
                written_trim.to_string()
            }
            Resolved::Unknown => {
                self.unknown(written_trim, span);
                written_trim.to_string()
            }
        };
        Name { value, span }
    }

    /// Report `written` at `span`, which names several objects under `rule`
    /// (`ids`, some of the `total`).
    fn ambiguous(&mut self, written: &str, span: Span, ids: &[usize], total: usize, rule: Rule) {
        let candidates: Vec<String> = ids
            .iter()
            .map(|&i| self.objects.name(i).to_string())
            .collect();
        let more = total.saturating_sub(candidates.len());
        let why = match rule {
            Rule::Letters => Ambiguity::Spelling,
            _ => Ambiguity::PartOfName,
        };
        self.push(PredictionFinding::AmbiguousName {
            span,
            written: written.to_string(),
            candidates,
            more,
            why,
        });
    }

    /// Report `written` at `span`, which names no object of the task, with
    /// the objects there are and the closest.
    fn unknown(&mut self, written: &str, span: Span) {
        let names: Vec<&str> = self
            .objects
            .list
            .iter()
            .take(200)
            .map(|o| o.name.as_str())
            .collect();
        let close = did_you_mean(written, names.iter().copied());
        let objects = names.iter().take(12).map(|n| (*n).to_string()).collect();
        let more = self.objects.list.len() > 12;
        self.push(PredictionFinding::UnknownObject {
            span,
            written: written.to_string(),
            objects,
            more,
            close,
        });
    }

    fn note_approx(&mut self, written: &str, object: usize, rule: Rule, span: Span) {
        let key = (written.to_string(), object);
        let i = match self.approx_index.get(&key) {
            Some(&i) => i,
            None => {
                self.approx.push(Approx {
                    written: written.to_string(),
                    object,
                    rule,
                    spans: Vec::new(),
                    count: 0,
                });
                let i = self.approx.len() - 1;
                self.approx_index.insert(key, i);
                i
            }
        };
        if let Some(a) = self.approx.get_mut(i) {
            a.count += 1;
            if a.spans.len() < MAX_LABELS {
                a.spans.push(span);
            }
        }
    }

    fn report_approximations(&mut self) {
        for a in std::mem::take(&mut self.approx) {
            let target = self.objects.name(a.object).to_string();
            let how = match a.rule {
                Rule::Exact | Rule::Letters => Approximation::Spelling,
                Rule::PartOfName => Approximation::PartOfName,
                Rule::NameInside => Approximation::NameInside,
            };
            let Some((first, rest)) = a.spans.split_first() else {
                continue;
            };
            self.push(PredictionFinding::Approximate {
                span: *first,
                others: rest.to_vec(),
                written: a.written,
                target,
                how,
                from_task: self.from_task,
                count: a.count,
            });
        }
    }

    fn found_scene(&self, span: Span) -> Scene {
        let entries = self
            .found
            .iter()
            .map(|f| {
                let mut attrs = Vec::new();
                if let Some(c) = &f.color {
                    attrs.push(Attr {
                        name: Ident {
                            name: "color".to_string(),
                            span: c.span,
                        },
                        value: Some(Value::Name(c.clone())),
                        span: c.span,
                    });
                }
                SceneEntry::Object(ObjectDecl {
                    name: f.name.clone(),
                    kind: f.kind.clone(),
                    attrs,
                    span: f.name.span,
                })
            })
            .collect();
        Scene {
            name: None,
            entries,
            span,
        }
    }

    // -------------------------------------------------------------- plan

    fn plan(
        &mut self,
        v: &JsonValue,
        key: &str,
        name: Option<Name>,
    ) -> Option<(Plan, Vec<EntryPlan>)> {
        let strings: Vec<&JsonString> = match &v.kind {
            JsonKind::String(s) => vec![s],
            JsonKind::Array(entries) => entries
                .iter()
                .filter_map(|e| self.string_entry(e, &Entries::Sentences.what(key)))
                .collect(),
            _ => {
                self.push(PredictionFinding::NotAList {
                    span: v.span,
                    key: key.to_string(),
                    entries: Entries::Sentences,
                    found: v.describe(),
                });
                return None;
            }
        };
        if strings.is_empty() && v.as_array().is_some_and(<[JsonValue]>::is_empty) {
            self.push(PredictionFinding::EmptyPlan { span: v.span });
        }
        let mut steps = Vec::new();
        let mut entries = Vec::new();
        let mut held = Held::Nothing;
        for (i, s) in strings.iter().enumerate() {
            let before = steps.len();
            let ok = if is_call_form(&s.value) {
                self.call_entry(s, &mut steps, &mut held)
            } else {
                self.sentence(s, i + 1, &mut steps, &mut held)
            };
            entries.push(EntryPlan {
                steps: steps.len() - before,
                ok,
                span: s.span,
            });
        }
        Some((
            Plan {
                name,
                steps,
                span: v.span,
            },
            entries,
        ))
    }

    fn next_number(steps: &[PlanStep]) -> u32 {
        u32::try_from(steps.len() + 1).unwrap_or(u32::MAX)
    }

    /// The trimmed sentence `s` (or all of it when it is blank), and the
    /// span of `at` unless that is the trimmed sentence.
    fn sentence_spans(s: &JsonString, at: &Range<usize>) -> (Span, Option<Span>) {
        let (a, b) = trimmed(&s.value);
        let whole = if a < b { s.source_span(a..b) } else { s.span };
        let at = (*at != (a..b)).then(|| s.source_span(at.clone()));
        (whole, at)
    }

    fn bad_sentence(&mut self, s: &JsonString, index: usize, err: SentenceError) {
        let (span, at) = Self::sentence_spans(s, &err.at);
        self.push(PredictionFinding::BadSentence {
            span,
            index,
            problem: err.problem,
            at,
        });
    }

    /// One sentence entry; false when it could not be read.
    fn sentence(
        &mut self,
        s: &JsonString,
        index: usize,
        steps: &mut Vec<PlanStep>,
        held: &mut Held,
    ) -> bool {
        let toks = tokenize(&s.value, 0..s.value.len());
        let clauses = match Reader::new(&s.value, &toks).entry() {
            Ok(c) => c,
            Err(e) => {
                self.bad_sentence(s, index, e);
                *held = Held::Unknown;
                return false;
            }
        };
        let mut framed = steps.len();
        let mut ok = true;
        for c in clauses {
            ok &= self.clause_step(s, index, c, steps, held, &mut framed);
        }
        ok
    }

    /// What one clause of the sentence `s` adds: a step, the frames of the
    /// steps from `framed` on, or a warning; one arm per kind of clause.
    /// False when a placement's object is not known.
    fn clause_step(
        &mut self,
        s: &JsonString,
        index: usize,
        c: Clause,
        steps: &mut Vec<PlanStep>,
        held: &mut Held,
        framed: &mut usize,
    ) -> bool {
        match c {
            Clause::Pick { verb, object, span } => {
                let mark = self.mark();
                let name = self.mention(s, object);
                *held = Held::object(name.clone(), !self.errors_since(mark));
                steps.push(Self::plan_step(s, steps, "pick", verb, vec![name], span));
            }
            Clause::Place {
                verb,
                it,
                object,
                relation,
                reference,
                span,
            } => {
                let obj = self.placed(s, index, object, it, &verb, held);
                let reference = self.mention(s, reference);
                *held = Held::Nothing;
                let Some(obj) = obj else { return false };
                let (rel, rel_range) = relation;
                let relation = Name {
                    value: rel.to_string(),
                    span: s.source_span(rel_range),
                };
                let args = vec![obj, relation, reference];
                steps.push(Self::plan_step(s, steps, "place", verb, args, span));
            }
            Clause::Toggle {
                action,
                verb,
                object,
                span,
            } => {
                let name = self.mention(s, object);
                steps.push(Self::plan_step(s, steps, action, verb, vec![name], span));
            }
            Clause::Frames { numbers, span } => {
                let frames = Self::frames(s, numbers, span);
                for st in steps.iter_mut().skip(*framed) {
                    st.frames = Some(frames.clone());
                }
                *framed = steps.len();
            }
            Clause::Remark { span } => {
                self.push(PredictionFinding::Remark {
                    span: s.source_span(span),
                });
            }
        }
        true
    }

    /// The frames `numbers` at `span` of the sentence `s`.
    fn frames(s: &JsonString, numbers: Vec<(u32, Range<usize>)>, span: Range<usize>) -> Frames {
        Frames {
            frames: numbers
                .into_iter()
                .map(|(value, r)| StepNo {
                    value,
                    span: s.source_span(r),
                })
                .collect(),
            span: s.source_span(span),
        }
    }

    /// The plan step `action` (its verb at `verb`) of `args`, numbered after
    /// `steps`, at `span` of the sentence `s`.
    fn plan_step(
        s: &JsonString,
        steps: &[PlanStep],
        action: &str,
        verb: Range<usize>,
        args: Vec<Name>,
        span: Range<usize>,
    ) -> PlanStep {
        PlanStep {
            number: StepNo {
                value: Self::next_number(steps),
                span: s.source_span(span.clone()),
            },
            action: Ident {
                name: action.to_string(),
                span: s.source_span(verb),
            },
            args,
            frames: None,
            span: s.source_span(span),
        }
    }

    /// The object a placement places: the one it names, else (`it`, or
    /// nothing) the one held; `None` when that is not known (reported when
    /// nothing is held; an unreadable sentence before was reported already).
    fn placed(
        &mut self,
        s: &JsonString,
        index: usize,
        object: Option<Range<usize>>,
        it: Option<Range<usize>>,
        verb: &Range<usize>,
        held: &Held,
    ) -> Option<Name> {
        match (object, it, held) {
            (Some(o), _, _) => Some(self.mention(s, o)),
            (None, it, Held::Object(h, resolved)) => Some(Name {
                value: h.value.clone(),
                span: match it {
                    Some(r) if *resolved => s.source_span(r),
                    _ => h.span,
                },
            }),
            (None, _, Held::Unknown) => None,
            (None, it, Held::Nothing) => {
                let at = it.unwrap_or_else(|| verb.clone());
                self.bad_sentence(
                    s,
                    index,
                    SentenceError {
                        at,
                        problem: Unreadable::NothingHeld,
                    },
                );
                None
            }
        }
    }

    /// A name in a sentence: the words of `range`, articles dropped.
    fn mention(&mut self, s: &JsonString, range: Range<usize>) -> Name {
        let written = s.value.get(range.clone()).unwrap_or("");
        let start = range.start;
        let locate = |r: Range<usize>| s.source_span(start + r.start..start + r.end);
        self.name(written, s.source_span(range), &locate, false)
    }

    /// An entry written as a LongVIL call, such as `pick('green cuboid')`.
    fn call_entry(&mut self, s: &JsonString, steps: &mut Vec<PlanStep>, held: &mut Held) -> bool {
        let locate = |r: Range<usize>| s.source_span(r);
        let parsed = python::parse_lines(&s.value, &locate);
        let (a, b) = trimmed(&s.value);
        let whole = s.source_span(a..b);
        let (callee, args, span) = match (parsed.diagnostics.first(), parsed.stmts.as_slice()) {
            (None, [PyStmt::Expr(PyExpr::Call { callee, args, span })]) => (callee, args, *span),
            (first, _) => {
                self.push(PredictionFinding::NotACall {
                    span: whole,
                    reason: first.map(|d| d.message.clone()),
                });
                *held = Held::Unknown;
                return false;
            }
        };
        let action = callee.name.as_str();
        let expected = match action {
            "pick" | "open" | "close" => 1,
            "place" => 2,
            _ => {
                self.push(PredictionFinding::UnknownAction {
                    span: callee.span,
                    action: action.to_string(),
                });
                *held = Held::Unknown;
                return false;
            }
        };
        let strings: Vec<(&str, Span)> = args
            .iter()
            .filter_map(|a| match a {
                PyExpr::Str { value, span, .. } => Some((value.as_str(), *span)),
                _ => None,
            })
            .collect();
        if args.len() != expected || strings.len() != expected {
            self.push(PredictionFinding::WrongArguments {
                span,
                action: action.to_string(),
                expected,
                found: args.len(),
            });
            *held = Held::Unknown;
            return false;
        }
        let action_ident = Ident {
            name: action.to_string(),
            span: callee.span,
        };
        let arg_names = match (action, strings.as_slice()) {
            ("place", [(reference, rs), (direction, ds)]) => {
                let reference = self.name_at_span(reference, *rs);
                let obj = match &*held {
                    Held::Object(h, _) => h.clone(),
                    // After an entry that could not be read: no step, and
                    // no second error.
                    Held::Unknown => {
                        *held = Held::Nothing;
                        return false;
                    }
                    Held::Nothing => {
                        self.push(PredictionFinding::PlaceWithoutPick { span: callee.span });
                        return false;
                    }
                };
                *held = Held::Nothing;
                vec![
                    obj,
                    Name {
                        value: (*direction).to_string(),
                        span: *ds,
                    },
                    reference,
                ]
            }
            (_, [(obj, os)]) => {
                let mark = self.mark();
                let n = self.name_at_span(obj, *os);
                if action == "pick" {
                    *held = Held::object(n.clone(), !self.errors_since(mark));
                }
                vec![n]
            }
            _ => return false,
        };
        steps.push(PlanStep {
            number: StepNo {
                value: Self::next_number(steps),
                span,
            },
            action: action_ident,
            args: arg_names,
            frames: None,
            span,
        });
        true
    }

    /// Resolve a quoted name whose span is already known (inside `s`).
    fn name_at_span(&mut self, written: &str, span: Span) -> Name {
        let locate = sub_spans(span, written.len());
        self.name(written, span, &locate, false)
    }

    // -------------------------------------------------------------- code

    /// `per_entry`: each string is one sentence's code (steps never span
    /// two strings); else the strings are one stream, split only after
    /// actions (as LongVIL task files write code, one line per string).
    fn code(
        &mut self,
        v: &JsonValue,
        key: &str,
        name: Option<Name>,
        per_entry: bool,
    ) -> Option<(Code, Vec<EntryCode>)> {
        let strings: Vec<&JsonString> = match &v.kind {
            JsonKind::String(s) => vec![s],
            JsonKind::Array(entries) => entries
                .iter()
                .filter_map(|e| self.string_entry(e, &Entries::CodeStrings.what(key)))
                .collect(),
            _ => {
                self.push(PredictionFinding::NotAList {
                    span: v.span,
                    key: key.to_string(),
                    entries: Entries::CodeStrings,
                    found: v.describe(),
                });
                return None;
            }
        };
        let mut steps = StepBuilder::default();
        let mut entries = Vec::new();
        let mut noise = noise::Noise::default();
        for s in strings {
            let before = steps.steps.len();
            let mark = self.mark();
            let cleaned = noise.clean(s);
            for (at, line) in python::split_lines(&cleaned.text) {
                let locate = |r: Range<usize>| {
                    let o = cleaned.original(at + r.start..at + r.end);
                    s.source_span(o)
                };
                let parsed = python::parse_line(line, &locate);
                let failed = !parsed.diagnostics.is_empty();
                self.diagnostics.extend(parsed.diagnostics);
                for st in &parsed.stmts {
                    let exact_only = !self.from_task;
                    let stmt = code_stmt(st, &mut |value, span| {
                        let locate = sub_spans(span, value.len());
                        self.name(value, span, &locate, exact_only)
                    });
                    let ends = ends_step(&stmt);
                    steps.push(stmt);
                    if ends {
                        steps.close();
                    }
                }
                if failed && parsed.stmts.is_empty() && starts_with_action(line) {
                    let start = line.len() - line.trim_start().len();
                    steps.extend_span(locate(start..start + line.trim().len()));
                    steps.close();
                }
            }
            // Statements after the last action belong to the entry's last step.
            if per_entry {
                steps.finish();
            }
            entries.push(EntryCode {
                steps: steps.steps.len() - before,
                ok: !self.errors_since(mark),
                span: s.span,
            });
        }
        noise.report(&mut self.diagnostics);
        steps.finish();
        Some((
            Code {
                name,
                steps: steps.steps,
                span: v.span,
            },
            entries,
        ))
    }

    /// A mark for [`Importer::errors_since`].
    fn mark(&self) -> usize {
        self.diagnostics.len()
    }

    /// Whether an error was reported after `mark`.
    fn errors_since(&self, mark: usize) -> bool {
        self.diagnostics
            .get(mark..)
            .is_some_and(|ds| ds.iter().any(Diagnostic::is_error))
    }

    // -------------------------------------------------------------- alignment

    fn compare(
        &mut self,
        plan: &Plan,
        plan_entries: &[EntryPlan],
        code: &Code,
        code_entries: &[EntryCode],
        plan_v: Option<&JsonValue>,
        code_v: Option<&JsonValue>,
    ) {
        let plans_ok = plan_entries.iter().all(|e| e.ok);
        let codes_ok = code_entries.iter().all(|e| e.ok);
        let listed = plan_v.is_some_and(|v| v.as_array().is_some())
            && code_v.is_some_and(|v| v.as_array().is_some());
        if listed && plan_entries.len() == code_entries.len() {
            // Each code string is its sentence's code.
            for (i, (p, c)) in plan_entries.iter().zip(code_entries).enumerate() {
                if p.ok && c.ok && p.steps != c.steps {
                    self.push(PredictionFinding::EntryStepMismatch {
                        span: c.span,
                        number: i + 1,
                        code_steps: c.steps,
                        sentence: p.span,
                        plan_steps: p.steps,
                    });
                }
            }
            return;
        }
        if plans_ok && codes_ok && plan.steps.len() != code.steps.len() {
            let span = code_v.map_or(code.span, |v| v.span);
            self.push(PredictionFinding::StepMismatch {
                span,
                plan: plan_v.map(|p| p.span),
                sentences: plan_entries.len(),
                plan_steps: plan.steps.len(),
                code_entries: code_entries.len(),
                code_steps: code.steps.len(),
            });
        }
    }
}

/// The trimmed byte range of `s`.
fn trimmed(s: &str) -> (usize, usize) {
    let a = s.len() - s.trim_start().len();
    let b = s.trim_end().len().max(a);
    (a, b)
}

/// Spans of byte ranges of a name written at `span` whose decoded text is
/// `len` bytes long: exact when the name was written without escapes (so
/// decoded and written bytes are the same), else the whole name.
fn sub_spans(span: Span, len: usize) -> impl Fn(Range<usize>) -> Span {
    move |r: Range<usize>| {
        if span.len() == len {
            let start = span.start as usize;
            Span::new(span.file, start + r.start.min(len), start + r.end.min(len))
        } else {
            span
        }
    }
}

/// The spans of a new object named `written` at `span` (`locate` maps byte
/// ranges of `written` to the file): kind = last word, colour = the words
/// before it.
fn found_object(written: &str, span: Span, locate: &dyn Fn(Range<usize>) -> Span) -> FoundObject {
    let lead = written.len() - written.trim_start().len();
    let words = words(written);
    let (kind_r, color_r) = match words.as_slice() {
        [] => (lead..lead, None),
        [only] => (only.clone(), None),
        [first, .., last] => {
            let before_last = words.len() - 2;
            let end = words.get(before_last).map_or(first.end, |w| w.end);
            (last.clone(), Some(first.start..end))
        }
    };
    let kind = Ident {
        name: written.get(kind_r.clone()).unwrap_or("").to_string(),
        span: locate(kind_r),
    };
    let color = color_r.map(|r| Name {
        value: written.get(r.clone()).unwrap_or("").to_string(),
        span: locate(r),
    });
    FoundObject {
        name: Name {
            value: written.trim().to_string(),
            span,
        },
        kind,
        color,
    }
}

/// `pick('a')`: an entry written as a call rather than a sentence.
fn is_call_form(s: &str) -> bool {
    let t = s.trim_start();
    let name_len = t
        .char_indices()
        .take_while(|(_, c)| c.is_ascii_alphanumeric() || *c == '_')
        .count();
    name_len > 0
        && t.chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && t.get(name_len..)
            .is_some_and(|r| r.trim_start().starts_with('('))
}

/// The task part of `text` with everything else blanked to spaces (so
/// offsets are unchanged), and its ground truth (`action_sequences`,
/// `code`) replaced by empty lists.
fn masked_task(text: &str, task: &JsonValue) -> String {
    let mut cuts: Vec<Range<usize>> = ["action_sequences", "code"]
        .iter()
        .filter_map(|k| task.get(k).map(|v| v.span.range()))
        .collect();
    cuts.sort_by_key(|r| r.start);
    let keep = task.span.range();
    let mut out = String::with_capacity(text.len());
    let blank = |out: &mut String, n: usize| out.extend(std::iter::repeat_n(' ', n));
    blank(&mut out, keep.start);
    let mut at = keep.start;
    for c in cuts {
        if c.start < at || c.end > keep.end {
            continue;
        }
        out.push_str(text.get(at..c.start).unwrap_or(""));
        out.push_str("[]");
        blank(&mut out, c.len().saturating_sub(2));
        at = c.end;
    }
    out.push_str(text.get(at..keep.end).unwrap_or(""));
    blank(&mut out, text.len().saturating_sub(keep.end));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn clauses(s: &str) -> Result<Vec<Clause>, SentenceError> {
        let toks = tokenize(s, 0..s.len());
        Reader::new(s, &toks).entry()
    }

    fn show(s: &str) -> Vec<String> {
        match clauses(s) {
            Err(e) => vec![format!(
                "error: {} @{:?}",
                e.problem.message(),
                s.get(e.at.clone())
            )],
            Ok(cs) => cs
                .iter()
                .map(|c| match c {
                    Clause::Pick { object, .. } => format!("pick {}", &s[object.clone()]),
                    Clause::Place {
                        object,
                        relation,
                        reference,
                        ..
                    } => format!(
                        "place {} {} {}",
                        object.clone().map_or("_", |o| &s[o]),
                        relation.0,
                        &s[reference.clone()]
                    ),
                    Clause::Toggle { action, object, .. } => {
                        format!("{action} {}", &s[object.clone()])
                    }
                    Clause::Frames { numbers, .. } => format!(
                        "frames {:?}",
                        numbers.iter().map(|n| n.0).collect::<Vec<_>>()
                    ),
                    Clause::Remark { span } => format!("remark {}", &s[span.clone()]),
                })
                .collect(),
        }
    }

    #[test]
    fn reads_the_sentence_forms() {
        assert_eq!(
            show("A hand picks up the green cuboid and then places it in front of the blue hexagonal prism."),
            ["pick green cuboid", "place _ front blue hexagonal prism"]
        );
        assert_eq!(
            show("picks banana, puts it behind box"),
            ["pick banana", "place _ behind box"]
        );
        assert_eq!(
            show("The robot arm grasps the red block then moves it to the left of the plate"),
            ["pick red block", "place _ left plate"]
        );
        assert_eq!(
            show("A hand picks up green cuboid and then places to the right of orange cube."),
            ["pick green cuboid", "place _ right orange cube"]
        );
        assert_eq!(
            show("A hand picks up the blue hexagonal prism and then places it the left of the orange cube."),
            ["pick blue hexagonal prism", "place _ left orange cube"]
        );
        assert_eq!(show("places it on top of the box"), ["place _ top box"]);
        assert_eq!(
            show("Puts the cube onto the plate."),
            ["place cube top plate"]
        );
        assert_eq!(show("place it in the box"), ["place _ into box"]);
        assert_eq!(show("place it inside the bowl"), ["place _ into bowl"]);
        assert_eq!(show("A hand opens the drawer."), ["open drawer"]);
        assert_eq!(show("A hand closes the drawer."), ["close drawer"]);
        assert_eq!(show("1. The hand picks the cube up."), ["pick cube"]);
        assert_eq!(
            show("A hand picks up the salt and pepper shaker (Frames 19, 47,61) [placed]"),
            [
                "pick salt and pepper shaker",
                "frames [19, 47, 61]",
                "remark [placed]"
            ]
        );
        assert_eq!(
            show("picks up a and places it on b. Then picks up c and places it into d"),
            ["pick a", "place _ top b", "pick c", "place _ into d"]
        );
    }

    #[test]
    fn rejects_other_sentences_saying_where() {
        let e = show("A hand reaches towards the blue hexagonal prism.");
        assert!(e[0].contains("found `reaches`"), "{e:?}");
        let e = show("A hand picks up and then");
        assert!(e[0].starts_with("error:"), "{e:?}");
        let e = show("places it between the cube and the box");
        assert!(e[0].contains("expected where"), "{e:?}");
        let e = show("places it on top of");
        assert!(e[0].contains("reference"), "{e:?}");
        assert!(show("")[0].contains("empty"));
        assert!(show("...")[0].contains("no action"));
    }

    #[test]
    fn names_resolve_by_the_rules() {
        let mut o = Objects::default();
        for n in [
            "blue hexagonalprism",
            "blue box",
            "white box",
            "box lid",
            "red cylinder",
        ] {
            o.add(n);
        }
        let r = |w: &str| match o.resolve(w, false) {
            Resolved::Found(i, rule) => format!("{} {rule:?}", o.name(i)),
            Resolved::Ambiguous(_, n, _) => format!("ambiguous {n}"),
            Resolved::Unknown => "unknown".to_string(),
        };
        assert_eq!(r("red  cylinder"), "red cylinder Exact");
        assert_eq!(r("Red-Cylinder"), "red cylinder Letters");
        assert_eq!(r("blue hexagonal prism"), "blue hexagonalprism Letters");
        assert_eq!(r("hexagonal prism"), "blue hexagonalprism PartOfName");
        assert_eq!(r("prism"), "unknown");
        assert_eq!(r("box"), "ambiguous 3");
        assert_eq!(r("lid"), "box lid PartOfName");
        assert_eq!(r("big red cylinder"), "red cylinder NameInside");
        assert_eq!(r("cylinder"), "red cylinder PartOfName");
    }

    #[test]
    fn sniffing() {
        assert!(looks_like_prediction(
            r#"{"action_sequences": ["A hand picks up x."], "code": []}"#
        ));
        assert!(!looks_like_prediction(
            r#"{"object_list": [], "action_sequences": ["pick('x')"], "code": []}"#
        ));
        assert!(looks_like_prediction(r#"{"code": ["pick()"]}"#));
        assert!(looks_like_prediction(
            r#"{"object_list": [], "predicted_code": []}"#
        ));
        assert!(!looks_like_prediction("[1]"));
    }
}
