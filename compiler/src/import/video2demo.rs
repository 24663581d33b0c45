//! The Video2Demo importer: state–action sequences as a vision-language
//! model writes them → `use std::video2demo` and one [`ast::Demo`].
//!
//! # Inputs (JSON)
//!
//! A list whose entries are either timesteps or model replies (both may be
//! mixed; a bare object of either kind is a list of one):
//!
//! ```text
//! {"timestep": 1, "start_states": ["hand_is_empty()"], "action": "pick_up('mug')",
//!  "end_states": ["human_is_holding('mug')"]}                      a timestep
//! {"timestep": 1, "states": ["hand_is_empty()"], "action": "pick_up('mug')"}
//!                                          the baseline form: `states` are the start
//! {"reason": "…", "act": {"start_states": […], "end_states": […]}}  a states reply
//! {"reason": "…", "act": {"action": "pick_up('mug')"}}              an action reply
//! ```
//!
//! or an object `{"name": …, "timesteps" | "steps" | "replies": [ … ]}`
//! (`name` or `task` names the demo).
//!
//! **Merging replies.** Video2Demo asks the model for a timestep's states
//! first and then for its action, so a states reply opens a timestep and
//! the action reply right after it completes that timestep. In detail: a
//! states reply ends any open timestep and opens a new one (if its `act`
//! also has an `action`, the timestep is complete at once); an action reply
//! completes the open timestep when that one has no action yet and no other
//! `timestep` number; otherwise it is a timestep of its own (with no
//! states). A timestep-form entry ends any open timestep. An `act` that is a
//! string is read as the action. `reason` is not read.
//!
//! **Numbers.** A `timestep` number (a non-negative integer, or a string of
//! one) is kept as written, so the checker's messages (and its E0210 for
//! numbers that do not run 1, 2, 3, …) name the timesteps the file names;
//! an entry without one takes the number after the previous timestep's.
//!
//! **Predicates and actions** are Python call strings: `name(arg, …)`, with
//! arguments quoted (`'…'`, `"…"`), bare (`spoon`) or, typographically,
//! `’…’` / `“…”` (read as straight quotes, with a warning naming every
//! such quote), optionally `not name(…)` for a state. They are read by
//! [`read_call`] (also used by [`super::demo2code`]), never executed. An
//! empty or `null` `action` is no action; `null` state lists are empty.
//!
//! # Diagnostics
//!
//! E0110 (JSON syntax), E0111 (shape: a field of the wrong type, an entry
//! that is neither form), E0112 (a state that is not a call, unbalanced
//! parentheses, an unterminated quote…: the exact bytes inside the JSON
//! string), E0114 (the same for an action), E0103 (no timesteps).
//! Typographic quotes are E0112/E0114 *warnings*. Every span points into the
//! JSON text, inside the string a value came from (through
//! [`JsonString::source_span`], so escapes are accounted for). Nothing
//! panics; an entry with a problem is imported as far as it can be.
//!
//! [`ast::Demo`]: crate::syntax::ast::Demo

pub use super::findings::video2demo::{CallFault, Found};
use super::findings::video2demo::{
    Timestep as TimestepValue, Video2DemoFinding, ACTION_ENTRY, ACTION_FORM, SHAPES, STATE_ENTRY,
    STATE_FORM,
};
use super::json::{self, has_key, JsonKind, JsonOptions, JsonString, JsonValue, ShapeFindings};
use crate::codes::Code;
use crate::diagnostic::Diagnostic;
use crate::source::{FileId, Span};
use crate::syntax::ast::{Atom, Demo, File, Ident, Item, Name, StepNo, Timestep, UseDecl};
use crate::syntax::Parsed;
use std::ops::Range;

/// Keys that make an object a timestep.
const TIMESTEP_KEYS: &[&str] = &["start_states", "end_states", "states", "action", "timestep"];
/// Keys of a wrapping object that hold the entries.
const LIST_KEYS: &[&str] = &["timesteps", "steps", "replies", "demo", "demonstration"];

/// Cheap content sniffing: JSON (a list or an object) with a
/// `start_states`, `end_states` or `act` key, or `states` beside `action`.
/// Does not parse the file.
pub fn looks_like_video2demo(text: &str) -> bool {
    let t = text.trim_start_matches('\u{feff}').trim_start();
    if !(t.starts_with('[') || t.starts_with('{')) {
        return false;
    }
    // `[Scenario 1]` starts a Demo2Code trace, not JSON.
    let after = t.get(1..).unwrap_or("").trim_start();
    if t.starts_with('[') && !(after.starts_with('{') || after.starts_with(']')) {
        return false;
    }
    has_key(t, "start_states")
        || has_key(t, "end_states")
        || (has_key(t, "act") && has_key(t, "reason"))
        || (has_key(t, "states") && has_key(t, "action"))
}

/// Import a Video2Demo state–action sequence.
pub fn import_video2demo(file: FileId, text: &str) -> Parsed {
    let parsed = json::parse(file, text, JsonOptions::default());
    let imp = Importer::new(file, parsed.diagnostics);
    json::imported(imp, parsed.value.as_ref(), Importer::root)
}

/// `use std::video2demo` at `at`.
pub(crate) fn use_video2demo(file: FileId, at: usize) -> Item {
    Item::Use(UseDecl {
        path: vec!["std".to_string(), "video2demo".to_string()],
        span: Span::point(file, at),
    })
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Role {
    State,
    Action,
}

/// A timestep being put together.
struct Pending {
    number: Option<(u32, Span)>,
    start: Vec<Atom>,
    action: Option<Atom>,
    end: Vec<Atom>,
    has_action: bool,
    span: Span,
}

impl Pending {
    fn new(span: Span, number: Option<(u32, Span)>) -> Pending {
        Pending {
            number,
            start: Vec::new(),
            action: None,
            end: Vec::new(),
            has_action: false,
            span,
        }
    }
}

/// The Video2Demo state–action format.
struct Video2Demo;

impl json::Format for Video2Demo {
    const SHAPE_HELP: Option<&'static str> = Some(SHAPES);
}

type Importer = json::Reader<Video2Demo>;

impl Importer {
    /// Report `f`.
    fn push(&mut self, f: Video2DemoFinding) {
        self.diagnostics.push(f.diagnostic());
    }

    fn root(&mut self, root: &JsonValue) -> File {
        let mut items = vec![use_video2demo(self.file, root.span.start as usize)];
        let mut name = None;
        let (entries, list_span): (Vec<&JsonValue>, Span) = match &root.kind {
            JsonKind::Array(a) => (a.iter().collect(), root.span),
            JsonKind::Object(_) => {
                if let Some((key, list)) = LIST_KEYS.iter().find_map(|k| root.member(k)) {
                    name = ["name", "task"]
                        .iter()
                        .find_map(|k| root.get(k))
                        .and_then(JsonValue::as_string)
                        .map(|s| Name {
                            value: s.value.clone(),
                            span: s.content_span(),
                        });
                    match list.as_array() {
                        Some(a) => (a.iter().collect(), list.span),
                        None => {
                            self.push(Video2DemoFinding::ListNotAList {
                                span: list.span,
                                key: key.value.clone(),
                                found: list.describe(),
                            });
                            return File { items };
                        }
                    }
                } else if is_entry(root) {
                    (vec![root], root.span)
                } else {
                    self.push(Video2DemoFinding::NotADemonstration {
                        span: root.opening(),
                    });
                    return File { items };
                }
            }
            _ => {
                self.push(Video2DemoFinding::NotAList {
                    span: root.span,
                    found: root.describe(),
                });
                return File { items };
            }
        };
        if entries.is_empty() {
            self.push(Video2DemoFinding::NoTimesteps { span: list_span });
            return File { items };
        }
        let steps = self.steps(&entries);
        items.push(Item::Demo(Demo {
            name,
            steps,
            span: list_span,
        }));
        File { items }
    }

    fn steps(&mut self, entries: &[&JsonValue]) -> Vec<Timestep> {
        let mut out = Vec::with_capacity(entries.len());
        let mut pending: Option<Pending> = None;
        for v in entries {
            if v.as_object().is_none() {
                self.push(Video2DemoFinding::EntryNotAnObject {
                    span: v.span,
                    found: v.describe(),
                });
                continue;
            }
            if let Some(act) = v.get("act") {
                self.reply(v, act, &mut pending, &mut out);
            } else if is_entry(v) {
                if let Some(p) = pending.take() {
                    finish(p, &mut out);
                }
                let number = self.number(v);
                let mut p = Pending::new(v.span, number);
                self.states_into(v, &mut p);
                if let Some(a) = v.get("action") {
                    p.action = self.action(a);
                    p.has_action = true;
                }
                finish(p, &mut out);
            } else {
                self.push(Video2DemoFinding::NotAnEntry { span: v.opening() });
            }
        }
        if let Some(p) = pending.take() {
            finish(p, &mut out);
        }
        out
    }

    /// One model reply `{"reason", "act"}`.
    fn reply(
        &mut self,
        v: &JsonValue,
        act: &JsonValue,
        pending: &mut Option<Pending>,
        out: &mut Vec<Timestep>,
    ) {
        let number = self.number(v).or_else(|| self.number(act));
        let (has_states, action): (bool, Option<Option<Atom>>) = match &act.kind {
            JsonKind::String(_) => (false, Some(self.action(act))),
            JsonKind::Object(_) => {
                let has_states = ["start_states", "end_states", "states"]
                    .iter()
                    .any(|k| act.get(k).is_some());
                (has_states, act.get("action").map(|a| self.action(a)))
            }
            _ => {
                self.push(Video2DemoFinding::ActNotAnObject {
                    span: act.span,
                    found: act.describe(),
                });
                return;
            }
        };
        if has_states {
            if let Some(p) = pending.take() {
                finish(p, out);
            }
            let mut p = Pending::new(v.span, number);
            self.states_into(act, &mut p);
            match action {
                Some(a) => {
                    p.action = a;
                    p.has_action = true;
                    finish(p, out);
                }
                None => *pending = Some(p),
            }
            return;
        }
        let Some(action) = action else {
            self.push(Video2DemoFinding::ActEmpty {
                span: act.opening(),
            });
            return;
        };
        match pending.take() {
            Some(mut p)
                if !p.has_action
                    && match (&p.number, &number) {
                        (Some((a, _)), Some((b, _))) => a == b,
                        _ => true,
                    } =>
            {
                p.action = action;
                p.has_action = true;
                p.span = p.span.to(v.span);
                if p.number.is_none() {
                    p.number = number;
                }
                finish(p, out);
            }
            other => {
                if let Some(p) = other {
                    finish(p, out);
                }
                let mut p = Pending::new(v.span, number);
                p.action = action;
                p.has_action = true;
                finish(p, out);
            }
        }
    }

    /// The `timestep` number of an object, if it has a readable one.
    fn number(&mut self, v: &JsonValue) -> Option<(u32, Span)> {
        let n = v.get("timestep")?;
        let parsed = match &n.kind {
            JsonKind::Number(x) if *x >= 0.0 && x.fract() == 0.0 && *x <= f64::from(u32::MAX) => {
                // In range and integral: the conversion is exact.
                Some((*x as u32, n.span))
            }
            JsonKind::String(s) => s
                .value
                .trim()
                .parse::<u32>()
                .ok()
                .map(|x| (x, s.content_span())),
            _ => None,
        };
        if parsed.is_none() {
            let found = match &n.kind {
                JsonKind::String(s) => TimestepValue::String(s.value.clone()),
                JsonKind::Number(x) => TimestepValue::Number(*x),
                _ => TimestepValue::Other(n.describe()),
            };
            self.push(Video2DemoFinding::BadTimestep {
                span: n.span,
                found,
            });
        }
        parsed
    }

    /// `start_states` / `states` and `end_states` of `v` into `p`.
    fn states_into(&mut self, v: &JsonValue, p: &mut Pending) {
        let start = match (v.member("start_states"), v.member("states")) {
            (Some((_, s)), Some((k, _))) => {
                self.push(Video2DemoFinding::StatesTwice { span: k.span });
                Some(s)
            }
            (Some((_, s)), None) | (None, Some((_, s))) => Some(s),
            (None, None) => None,
        };
        if let Some(s) = start {
            p.start = self.state_list(s);
        }
        if let Some(s) = v.get("end_states") {
            p.end = self.state_list(s);
        }
    }

    fn state_list(&mut self, v: &JsonValue) -> Vec<Atom> {
        match &v.kind {
            JsonKind::Null => Vec::new(),
            JsonKind::Array(items) => {
                let mut out = Vec::with_capacity(items.len());
                for item in items {
                    if let Some(s) = self.string_entry(item, STATE_ENTRY) {
                        out.extend(self.atom(s, Role::State));
                    }
                }
                out
            }
            _ => {
                self.push(Video2DemoFinding::StatesNotAList {
                    span: v.span,
                    found: v.describe(),
                });
                Vec::new()
            }
        }
    }

    fn action(&mut self, v: &JsonValue) -> Option<Atom> {
        match &v.kind {
            JsonKind::Null => None,
            JsonKind::String(s) if s.value.trim().is_empty() => None,
            JsonKind::String(s) => self.atom(s, Role::Action),
            _ => {
                self.string_entry(v, ACTION_ENTRY);
                None
            }
        }
    }

    fn atom(&mut self, s: &JsonString, role: Role) -> Option<Atom> {
        let locate = |r: Range<usize>| s.source_span(r);
        let (code, form) = match role {
            Role::State => (Code::CodeSyntax, STATE_FORM),
            Role::Action => (Code::BadAction, ACTION_FORM),
        };
        match read_call(&s.value) {
            Ok(call) => {
                if let Some(w) = typographic_warning(&call, &s.value, &locate) {
                    self.diagnostics.push(w);
                }
                if role == Role::Action && call.negated {
                    self.push(Video2DemoFinding::NegatedAction {
                        span: locate(call.range.clone()),
                    });
                    return None;
                }
                Some(call.into_atom(&locate))
            }
            Err(e) => {
                self.diagnostics
                    .push(e.into_diagnostic(code, &locate, form));
                None
            }
        }
    }
}

fn is_entry(v: &JsonValue) -> bool {
    v.get("act").is_some() || TIMESTEP_KEYS.iter().any(|k| v.get(k).is_some())
}

fn finish(p: Pending, out: &mut Vec<Timestep>) {
    let (value, span) = match p.number {
        Some(n) => n,
        None => {
            let prev = out.last().map_or(0, |t| t.number.value);
            let at = p.span.start as usize;
            let end = if p.span.is_empty() { at } else { at + 1 };
            (prev.saturating_add(1), Span::new(p.span.file, at, end))
        }
    };
    out.push(Timestep {
        number: StepNo { value, span },
        start: p.start,
        action: p.action,
        end: p.end,
        span: p.span,
    });
}

/// The warning for typographic quotes in one predicate (one warning per
/// predicate, a label on each quote), or `None`.
pub(crate) fn typographic_warning(
    call: &CallText,
    text: &str,
    locate: &dyn Fn(Range<usize>) -> Span,
) -> Option<Diagnostic> {
    let (first, rest) = call.typographic.split_first()?;
    let shown = text.get(call.range.clone()).unwrap_or("");
    let finding = Video2DemoFinding::Typographic {
        span: locate(first.clone()),
        others: rest.iter().map(|r| locate(r.clone())).collect(),
        call: shown.to_string(),
        straight: call.straight(),
    };
    Some(finding.diagnostic())
}

// ====================================================================== calls

/// One argument of a call, as written.
#[derive(Debug, Clone, PartialEq)]
pub struct CallArg {
    /// The name, quotes removed and `\` escapes resolved.
    pub value: String,
    /// The name's bytes: between the quotes, or the bare word.
    pub range: Range<usize>,
    /// The opening quote when the argument is quoted.
    pub quote: Option<char>,
    /// The whole argument, quotes included.
    pub literal: Range<usize>,
}

/// A predicate or action call read by [`read_call`]; ranges are byte
/// ranges of the text it was read from.
#[derive(Debug, Clone, PartialEq)]
pub struct CallText {
    /// Whether `not` precedes the name.
    pub negated: bool,
    /// The predicate's or action's name.
    pub name: String,
    /// The name's bytes.
    pub name_range: Range<usize>,
    /// The arguments, in order.
    pub args: Vec<CallArg>,
    /// From `not` (or the name) to the closing `)`.
    pub range: Range<usize>,
    /// Every typographic quote used as a quote, in order.
    pub typographic: Vec<Range<usize>>,
}

impl CallText {
    /// The call as an [`Atom`], with `locate` mapping ranges to spans.
    pub fn into_atom(self, locate: &dyn Fn(Range<usize>) -> Span) -> Atom {
        Atom {
            negated: self.negated,
            predicate: Ident {
                name: self.name,
                span: locate(self.name_range),
            },
            args: self
                .args
                .into_iter()
                .map(|a| Name {
                    value: a.value,
                    span: locate(a.range),
                })
                .collect(),
            span: locate(self.range),
        }
    }

    /// The call written with straight quotes (for help texts).
    pub fn straight(&self) -> String {
        let args: Vec<String> = self
            .args
            .iter()
            .map(|a| match a.quote {
                Some('`') => format!("`{}`", a.value),
                Some(q) if double_family(q) => format!("\"{}\"", a.value),
                Some(_) => format!("'{}'", a.value),
                None => a.value.clone(),
            })
            .collect();
        format!(
            "{}{}({})",
            if self.negated { "not " } else { "" },
            self.name,
            args.join(", ")
        )
    }
}

/// Why a call could not be read, and where; ranges are byte ranges of the
/// text (worded by `CallError::into_diagnostic`, beside [`CallFault`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CallError {
    /// What the error points at.
    pub range: Range<usize>,
    /// What is wrong.
    pub fault: CallFault,
}

fn fail(range: Range<usize>, fault: CallFault) -> CallError {
    CallError { range, fault }
}

fn single_family(c: char) -> bool {
    matches!(c, '\'' | '\u{2018}' | '\u{2019}' | '\u{201a}' | '\u{201b}')
}

fn double_family(c: char) -> bool {
    matches!(c, '"' | '\u{201c}' | '\u{201d}' | '\u{201e}' | '\u{201f}')
}

/// A character that opens a quoted name: `'`, `"`, a backtick, or a
/// typographic quote.
pub fn is_quote(c: char) -> bool {
    single_family(c) || double_family(c) || c == '`'
}

/// A typographic (curly) quote.
pub fn is_typographic(c: char) -> bool {
    ('\u{2018}'..='\u{201f}').contains(&c)
}

/// Whether `close` ends a name opened by `open`: straight and typographic
/// quotes of one family close each other; a backtick only a backtick.
fn closes(open: char, close: char) -> bool {
    if open == '`' {
        return close == '`';
    }
    (single_family(open) && single_family(close)) || (double_family(open) && double_family(close))
}

fn sub(text: &str, r: Range<usize>) -> &str {
    text.get(r).unwrap_or("")
}

fn char_at(text: &str, at: usize, end: usize) -> Option<char> {
    if at >= end {
        return None;
    }
    text.get(at..).and_then(|t| t.chars().next())
}

fn skip_ws(text: &str, mut at: usize, end: usize) -> usize {
    while let Some(c) = char_at(text, at, end) {
        if !c.is_whitespace() {
            break;
        }
        at += c.len_utf8();
    }
    at
}

/// What stands at `at`, and its range.
fn found(text: &str, at: usize, end: usize) -> (Found, Range<usize>) {
    let tail = sub(text, at..end);
    let Some(c) = tail.chars().next() else {
        return (Found::End, at..at);
    };
    if let Some(word) = super::text::word_at(tail) {
        return (Found::Word(word.to_string()), at..at + word.len());
    }
    let what = match c {
        '`' => Found::Backtick,
        c if is_typographic(c) => Found::Typographic(c),
        c => Found::Char(c),
    };
    (what, at..at + c.len_utf8())
}

/// A quoted name read by [`read_quoted`].
#[derive(Debug, Clone, PartialEq)]
pub struct Quoted {
    /// The name read, as a call argument.
    pub arg: CallArg,
    /// The byte after the closing quote.
    pub end: usize,
    /// The quotes that are typographic, opening and closing, in order.
    pub typographic: Vec<Range<usize>>,
}

/// The quoted name that starts at `at` (which must hold a quote, see
/// [`is_quote`]); it ends at the first closing quote of its family (see
/// the module docs) before `end`. `\` takes the next character literally.
pub fn read_quoted(text: &str, at: usize, end: usize) -> Result<Quoted, CallError> {
    let Some(open) = char_at(text, at, end).filter(|c| is_quote(*c)) else {
        return Err(fail(at..at, CallFault::NotAQuote));
    };
    let content = at + open.len_utf8();
    let mut typographic = Vec::new();
    if is_typographic(open) {
        typographic.push(at..content);
    }
    let mut value = String::new();
    let mut it = sub(text, content..end).char_indices();
    while let Some((i, c)) = it.next() {
        if c == '\\' {
            match it.next() {
                Some((_, e)) => value.push(e),
                None => break,
            }
            continue;
        }
        if closes(open, c) {
            let close = content + i;
            if is_typographic(c) {
                typographic.push(close..close + c.len_utf8());
            }
            let after = close + c.len_utf8();
            if value.trim().is_empty() {
                return Err(fail(at..after, CallFault::EmptyName));
            }
            return Ok(Quoted {
                arg: CallArg {
                    value,
                    range: content..close,
                    quote: Some(open),
                    literal: at..after,
                },
                end: after,
                typographic,
            });
        }
        value.push(c);
    }
    let stop = sub(text, 0..end).trim_end().len().max(content);
    let closer = match open {
        '`' => '`',
        c if double_family(c) => '"',
        _ => '\'',
    };
    Err(fail(at..stop, CallFault::UnterminatedName { closer }))
}

/// Parentheses outside quoted names: (opening, closing).
fn count_parens(text: &str) -> (usize, usize) {
    let (mut open, mut close) = (0, 0);
    let mut quote: Option<char> = None;
    let mut escaped = false;
    for c in text.chars() {
        if let Some(q) = quote {
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if closes(q, c) {
                quote = None;
            }
            continue;
        }
        match c {
            '(' => open += 1,
            ')' => close += 1,
            c if is_quote(c) => quote = Some(c),
            _ => {}
        }
    }
    (open, close)
}

/// Read `text` as one call: `[not] name(arg, …)` with optional whitespace
/// around the parts and a trailing comma allowed. An argument is a quoted
/// name (see [`read_quoted`]) or a bare word (anything but whitespace,
/// quotes, `,`, `(` and `)`). `name` is a grasp identifier.
pub fn read_call(text: &str) -> Result<CallText, CallError> {
    read_call_inner(text, true)
}

/// [`read_call`], with fixes suggested when `suggest`: the name, the
/// arguments, then nothing but spaces.
fn read_call_inner(text: &str, suggest: bool) -> Result<CallText, CallError> {
    let end = text.trim_end().len();
    let start = text.len() - text.trim_start().len();
    if start >= end {
        return Err(fail(0..text.len(), CallFault::EmptyPredicate));
    }
    let whole = start..end;
    let (negated, name_range) = call_name(text, whole.clone())?;
    let name = sub(text, name_range.clone()).to_string();
    if !crate::fmt::is_identifier(&name) {
        return Err(fail(name_range, CallFault::Reserved { name }));
    }
    let open = skip_ws(text, name_range.end, end);
    if char_at(text, open, end) != Some('(') {
        let found = (open < end).then(|| found(text, open, end).0);
        return Err(fail(whole, CallFault::NoParen { name, found }));
    }
    let Args {
        args,
        typographic,
        close,
    } = call_args(text, open, end, suggest)?;
    let after = skip_ws(text, close + 1, end);
    if after < end {
        if char_at(text, after, end) == Some(')') {
            let (opens, closes) = count_parens(sub(text, 0..end));
            return Err(fail(
                after..after + 1,
                CallFault::StrayClose {
                    opens,
                    closes,
                    call: open..close + 1,
                },
            ));
        }
        return Err(fail(after..end, CallFault::TrailingText));
    }
    Ok(CallText {
        negated,
        name,
        name_range,
        args,
        range: start..close + 1,
        typographic,
    })
}

/// Whether the call in `whole` (trimmed) is negated, and the range of its
/// name (letters, digits and `_`, not starting with a digit).
fn call_name(text: &str, whole: Range<usize>) -> Result<(bool, Range<usize>), CallError> {
    let end = whole.end;
    let mut pos = whole.start;
    let mut negated = false;
    if let Some(rest) = sub(text, pos..end).strip_prefix("not") {
        if rest.starts_with(char::is_whitespace) && !rest.trim().is_empty() {
            negated = true;
            pos = end - rest.trim_start().len();
        }
    }
    let tail = sub(text, pos..end);
    let name_len = match tail.chars().next() {
        Some(c) if c.is_ascii_alphabetic() || c == '_' => tail
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .count(),
        _ => 0,
    };
    if name_len == 0 {
        let (found, r) = found(text, pos, end);
        if char_at(text, pos, end).is_some_and(is_quote) {
            return Err(fail(whole, CallFault::QuotedNotCall));
        }
        return Err(fail(r, CallFault::NoName { found }));
    }
    Ok((negated, pos..pos + name_len))
}

/// The arguments after the `(` at `open`, up to the call's `)`.
fn call_args(text: &str, open: usize, end: usize, suggest: bool) -> Result<Args, CallError> {
    let mut pos = open + 1;
    let mut args = Vec::new();
    let mut typographic = Vec::new();
    loop {
        pos = skip_ws(text, pos, end);
        let Some(c) = char_at(text, pos, end) else {
            return Err(unclosed(text, open, end, suggest));
        };
        match c {
            ')' => {
                return Ok(Args {
                    args,
                    typographic,
                    close: pos,
                })
            }
            ',' => return Err(fail(pos..pos + 1, CallFault::CommaFirst)),
            '(' => return Err(extra_paren(text, open, pos, suggest)),
            c if is_quote(c) => {
                let q = read_quoted(text, pos, end)?;
                typographic.extend(q.typographic);
                args.push(q.arg);
                pos = q.end;
            }
            _ => {
                let arg = bare_arg(text, pos, end);
                pos = arg.literal.end;
                args.push(arg);
            }
        }
        pos = skip_ws(text, pos, end);
        match char_at(text, pos, end) {
            None => return Err(unclosed(text, open, end, suggest)),
            Some(',') => pos += 1,
            Some(')') => {
                return Ok(Args {
                    args,
                    typographic,
                    close: pos,
                })
            }
            Some('(') => return Err(extra_paren(text, open, pos, suggest)),
            Some(_) => {
                let (found, r) = found(text, pos, end);
                return Err(fail(r, CallFault::NoCommaOrParen { found }));
            }
        }
    }
}

/// A call's arguments as read by [`call_args`].
struct Args {
    args: Vec<CallArg>,
    /// The typographic quotes among them.
    typographic: Vec<Range<usize>>,
    /// Where the call's `)` is.
    close: usize,
}

/// The bare word at `pos`: up to a space, a quote, `(`, `)` or `,`.
fn bare_arg(text: &str, pos: usize, end: usize) -> CallArg {
    let word = sub(text, pos..end);
    let len: usize = word
        .chars()
        .take_while(|c| !c.is_whitespace() && !is_quote(*c) && !"(),".contains(*c))
        .map(char::len_utf8)
        .sum();
    CallArg {
        value: sub(word, 0..len).to_string(),
        range: pos..pos + len,
        quote: None,
        literal: pos..pos + len,
    }
}

/// `text` with the byte range `r` replaced by `with`, read again: the fix
/// to suggest when it reads.
fn fixed(text: &str, r: Range<usize>, with: &str) -> Option<String> {
    let mut t = String::with_capacity(text.len() + with.len());
    t.push_str(sub(text, 0..r.start));
    t.push_str(with);
    t.push_str(sub(text, r.end..text.len()));
    read_call_inner(&t, false)
        .ok()
        .map(|_| t.trim().to_string())
}

/// A `(` where an argument belongs.
fn extra_paren(text: &str, open: usize, at: usize, suggest: bool) -> CallError {
    let (opens, closes) = count_parens(text);
    let fix = if suggest {
        fixed(text, at..at + 1, "")
    } else {
        None
    };
    fail(
        at..at + 1,
        CallFault::ExtraParen {
            opens,
            closes,
            arguments: open..open + 1,
            fix,
        },
    )
}

/// The end of the text before the call's `)`.
fn unclosed(text: &str, open: usize, end: usize, suggest: bool) -> CallError {
    let (opens, closes) = count_parens(sub(text, 0..end));
    let fix = if suggest {
        fixed(text, end..end, ")")
    } else {
        None
    };
    fail(open..open + 1, CallFault::Unclosed { opens, closes, fix })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(text: &str) -> CallText {
        match read_call(text) {
            Ok(c) => c,
            Err(e) => panic!("{text}: {e:#?}"),
        }
    }

    /// (message, underlined text, help) of a failing read.
    fn err(text: &str) -> (String, String, Option<String>) {
        match read_call(text) {
            Ok(c) => panic!("{text} read as {c:#?}"),
            Err(e) => {
                let under = text[e.range.clone()].to_string();
                let file = crate::source::FileId(0);
                let d =
                    e.into_diagnostic(Code::JsonShape, &|r| Span::new(file, r.start, r.end), "");
                (d.message, under, d.help.filter(|h| !h.is_empty()))
            }
        }
    }

    #[test]
    fn reads_calls() {
        let c = ok("  is_on_top_of('cup', \"plate\")  ");
        assert_eq!(c.name, "is_on_top_of");
        assert_eq!(c.range, 2..30);
        let args: Vec<&str> = c.args.iter().map(|a| a.value.as_str()).collect();
        assert_eq!(args, ["cup", "plate"]);
        assert_eq!(c.args[0].range, 16..19);
        assert!(ok("hand_is_empty()").args.is_empty());
        let c = ok("not is_open(drawer,)");
        assert!(c.negated);
        assert_eq!(c.args[0].value, "drawer");
        let c = ok("is_in_hand(`peeler:potato_1`)");
        assert_eq!(c.args[0].value, "peeler:potato_1");
        let c = ok("human_is_holding(\u{2019}spoon\u{2019})");
        assert_eq!(c.args[0].value, "spoon");
        assert_eq!(c.typographic.len(), 2);
        assert_eq!(c.straight(), "human_is_holding('spoon')");
        assert_eq!(ok("f('it\\'s')").args[0].value, "it's");
    }

    #[test]
    fn errors_are_exact() {
        let (m, t, h) = err("is_on((`tap_1`)");
        assert_eq!(t, "(");
        assert!(
            m.starts_with("unbalanced parentheses: 2 `(` and 1 `)`"),
            "{m}"
        );
        assert_eq!(h.as_deref(), Some("did you mean `is_on(`tap_1`)`?"));
        let (m, t, _) = err("is_open('drawer'");
        assert_eq!(t, "(");
        assert!(m.contains("expected `)`"), "{m}");
        let (m, t, _) = err("is_open('drawer'))");
        assert_eq!(
            (m.as_str(), t.as_str()),
            ("unbalanced parentheses: 1 `(` and 2 `)`", ")")
        );
        let (m, t, _) = err("human is holding spoon");
        assert_eq!(t, "human is holding spoon");
        assert!(m.contains("must be a call"), "{m}");
        let (_, t, h) = err("hand_is_empty");
        assert_eq!(t, "hand_is_empty");
        assert!(h.unwrap().contains("hand_is_empty()"));
        let (m, t, _) = err("is_open('drawer)");
        assert_eq!(t, "'drawer)");
        assert!(m.starts_with("unterminated"), "{m}");
        let (_, t, _) = err("f(a b)");
        assert_eq!(t, "b");
        let (_, t, _) = err("f(a,,b)");
        assert_eq!(t, ",");
        let (_, t, _) = err("f(g(a))");
        assert_eq!(t, "(");
        let (_, t, _) = err("f(a) and g(b)");
        assert_eq!(t, "and g(b)");
        let (_, t, _) = err("and(a)");
        assert_eq!(t, "and");
        let (_, t, _) = err("f('')");
        assert_eq!(t, "''");
        assert_eq!(err("   ").1, "   ");
    }

    #[test]
    fn sniffs_by_content() {
        assert!(looks_like_video2demo("[{\"start_states\": []}]"));
        assert!(looks_like_video2demo("[{\"reason\": \"\", \"act\": {}}]"));
        assert!(looks_like_video2demo(
            "{\"timestep\": 1, \"states\": [], \"action\": \"\"}"
        ));
        assert!(!looks_like_video2demo(
            "[Scenario 1]\nState 2:\n'a' has moved"
        ));
        assert!(!looks_like_video2demo(
            "{\"object_list\": [], \"action_sequences\": []}"
        ));
        assert!(!looks_like_video2demo("demo { }"));
    }
}
