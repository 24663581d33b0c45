//! The Demo2Code importer: state trajectories of the Demo2Code benchmark
//! (Wang et al., NeurIPS 2023) → `use std::video2demo` and one
//! [`ast::Demo`] per trajectory.
//!
//! # Input
//!
//! Text in which a trajectory is a series of state blocks, each a header
//! line and one predicate per line:
//!
//! ```text
//! Initial Condition (State 1):          State 2:
//! is_in_hand(`sponge_1`)                'blue block' is on top of 'table'
//! in(`bowl_1`, `sink_2`)                'robot1' is not holding 'patty1'
//! ```
//!
//! - **Headers**: `State N:`, or any words followed by `(State N):`
//!   (`Initial Condition (State 1):`, `Initial State (State 1):`). A header
//!   without its `:` is read, with a warning.
//! - **Call form** (EPIC-Kitchens): `name(`arg`, …)` read by
//!   [`read_call`]; predicates keep their
//!   names as written (`is_in_hand`, `in`, `at`). Names quoted with `'` or
//!   `"` instead of backticks, and typographic quotes, are read with a
//!   warning.
//! - **Sentence form** (tabletop, Robotouille): `'A' VERB [not] WORDS ['B']`,
//!   mapped to the `std::video2demo` vocabulary: `is on top of` / `is on` →
//!   `is_on_top_of`, `is behind` → `is_behind`, `is in front of` →
//!   `is_in_front_of`, `is (to the) left of` → `is_left_of`, `is (to the)
//!   right of` → `is_right_of`, `is under(neath)` / `below` →
//!   `is_underneath`, `is inside` / `in` → `is_inside`, `is filled with` →
//!   `is_filled_with`; any other `is WORDS` → `is_WORDS` (`is at` →
//!   `is_at`, `is holding` → `is_holding`, `is cut` → `is_cut`), `has WORDS`
//!   → `has_WORDS` (`has moved` → `has_moved`), any other verb → the words
//!   joined by `_`. `not` after the verb (or `isn't`, `hasn't`) negates.
//! - **Actions** (an extension; the corpus has none): a line
//!   `Action: name(`arg`)` in the block of state N is the action taken in
//!   state N, i.e. of the timestep from state N to state N + 1.
//! - `[Scenario N]` starts a new trajectory (named `scenario_N`); states
//!   before the first scenario header that are only the initial state
//!   (numbered 1, as in `Initial State (State 1):`) belong to that scenario.
//!   A line `[[…]]` or `<…>` (the markers of the Demo2Code prompt files)
//!   ends the trajectory; after `[[Input Trajectory:]]` a trajectory is
//!   named `example_K_…`, so the few-shot examples embedded in a prompt
//!   file import as demos too. `"""` only ends a state block. Other lines
//!   outside state blocks (the instruction, `objects=[…]`, object lists)
//!   are prose and are not read; inside a block every line is a predicate.
//! - Names: `scenario_N`, `example_K_scenario_N` or `example_K`; a file
//!   with several trajectories names the others `demo_K` (K counts the
//!   file's trajectories); a single unlabelled trajectory has no name.
//!   Repeated names get `_2`, `_3`, ….
//!
//! # Timesteps
//!
//! State N is the end of timestep N − 1 and the start of timestep N: the
//! k-th and (k+1)-th states of a trajectory are the start and the end of
//! its k-th timestep (so their atoms appear twice, once in each role, at the
//! same spans). A trajectory that begins after state 1 (tabletop and
//! Robotouille traces start at `State 2:`, the initial state being
//! implicit) has a first timestep with no start; a trajectory with one
//! state 1 has one timestep with only a start. Timesteps are numbered 1, 2,
//! 3, … in file order; state numbers that repeat, go back or skip are
//! warned about (`E0210`) and the states connected in file order.
//!
//! # Diagnostics
//!
//! E0112 for a predicate line that does not read (the exact bytes: the
//! extra `(` in ``is_on((`tap_1`)``), E0114 for a bad `Action:` line, E0103
//! when there is no state block at all; warnings on E0112 (quotes, a
//! header without `:`) and E0210 (state numbers). Every span points into
//! the text; nothing panics.
//!
//! [`ast::Demo`]: crate::syntax::ast::Demo

use super::findings::demo2code::{Demo2CodeFinding, SentenceProblem};
use super::python::split_lines;
use super::video2demo::{
    is_quote, is_typographic, read_call, read_quoted, typographic_warning, use_video2demo, CallArg,
    CallError, CallText,
};
use crate::diagnostic::{sort_diagnostics, Diagnostic};
use crate::source::{FileId, Span};
use crate::syntax::ast::{Atom, Demo, File, Item, Name, StepNo, Timestep};
use crate::syntax::Parsed;
use std::collections::HashSet;
use std::ops::Range;

/// Cheap content sniffing: a state header with its `:` (`State 2:`,
/// `Initial Condition (State 1):`) whose next non-blank line looks like a
/// predicate in either form. Prompt files that embed example trajectories
/// look like Demo2Code too (and import as such).
pub fn looks_like_demo2code(text: &str) -> bool {
    let mut after_header = false;
    for (_, line) in split_lines(text) {
        let t = line.trim();
        let t = t.strip_prefix("\"\"\"").unwrap_or(t).trim();
        if t.is_empty() {
            continue;
        }
        if after_header && predicate_like(t) {
            return true;
        }
        after_header = header(t).is_some_and(|h| h.colon);
    }
    false
}

fn predicate_like(t: &str) -> bool {
    match t.chars().next() {
        Some(c) if is_quote(c) && c != '`' => true,
        Some(c) if c.is_ascii_alphabetic() || c == '_' => {
            let name_end = t
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(t.len());
            t.get(name_end..)
                .is_some_and(|r| r.trim_start().starts_with('('))
        }
        _ => false,
    }
}

/// Import a Demo2Code demonstration (or the example trajectories of a
/// Demo2Code prompt file).
pub fn import_demo2code(file: FileId, text: &str) -> Parsed {
    let mut imp = Importer {
        file,
        diagnostics: Vec::new(),
        traces: Vec::new(),
        cur: Trace::default(),
        in_block: false,
        examples: 0,
    };
    for (off, line) in split_lines(text) {
        imp.raw_line(off, line);
    }
    imp.finish_trace();
    let mut items = vec![use_video2demo(
        file,
        imp.traces.first().and_then(|t| t.start).unwrap_or(0),
    )];
    if imp.traces.is_empty() {
        let end = text.chars().next().map_or(0, char::len_utf8);
        imp.found(Demo2CodeFinding::NoStates {
            span: Span::new(file, 0, end),
        });
    }
    let traces = std::mem::take(&mut imp.traces);
    let several = traces.len() > 1;
    let mut used = HashSet::new();
    for (k, tr) in traces.into_iter().enumerate() {
        let demo = imp.demo(tr, k, several, &mut used);
        items.push(Item::Demo(demo));
    }
    let mut diagnostics = imp.diagnostics;
    sort_diagnostics(&mut diagnostics);
    Parsed {
        file: File { items },
        comments: Vec::new(),
        diagnostics,
    }
}

/// One state block.
struct State {
    number: u32,
    /// `State 2` in the header.
    header: Span,
    atoms: Vec<Atom>,
    action: Option<Atom>,
    /// The end of the block's last line.
    end: usize,
}

/// One trajectory.
#[derive(Default)]
struct Trace {
    /// `[Scenario N]`: N and the span of `Scenario N`.
    label: Option<(u32, Span)>,
    /// The prompt example it came from (after `[[Input Trajectory:]]`).
    example: Option<usize>,
    states: Vec<State>,
    start: Option<usize>,
}

struct Importer {
    file: FileId,
    diagnostics: Vec<Diagnostic>,
    traces: Vec<Trace>,
    cur: Trace,
    in_block: bool,
    examples: usize,
}

/// A state header read by [`header`]; ranges relative to the line.
struct Header {
    number: Option<u32>,
    label: Range<usize>,
    colon: bool,
}

/// `State N` (case-insensitive): its number (`None` when too large).
fn state_words(s: &str) -> Option<Option<u32>> {
    s.get(..5).filter(|w| w.eq_ignore_ascii_case("state"))?;
    let after = s.get(5..)?;
    let digits = after.trim_start();
    if digits.len() == after.len()
        || digits.is_empty()
        || !digits.chars().all(|c| c.is_ascii_digit())
    {
        return None;
    }
    Some(digits.parse::<u32>().ok())
}

/// A header line (trimmed): `State N:` or `WORDS (State N):`, the `:`
/// optional.
fn header(t: &str) -> Option<Header> {
    let (body, colon) = match t.strip_suffix(':') {
        Some(b) => (b.trim_end(), true),
        None => (t, false),
    };
    if let Some(inner_end) = body.strip_suffix(')').map(str::len) {
        let open = body.rfind('(')?;
        let prefix = body.get(..open)?;
        if prefix.trim().is_empty()
            || !prefix
                .chars()
                .all(|c| c.is_ascii_alphabetic() || c == ' ' || c == '\t')
        {
            return None;
        }
        let inner = body.get(open + 1..inner_end)?;
        let lead = inner.len() - inner.trim_start().len();
        let s = inner.trim();
        let number = state_words(s)?;
        let start = open + 1 + lead;
        return Some(Header {
            number,
            label: start..start + s.len(),
            colon,
        });
    }
    let number = state_words(body)?;
    Some(Header {
        number,
        label: 0..body.len(),
        colon,
    })
}

/// `[Scenario N]`: N and the range of `Scenario N`.
fn scenario(t: &str) -> Option<(u32, Range<usize>)> {
    if t.starts_with("[[") {
        return None;
    }
    let inner = t.strip_prefix('[')?.strip_suffix(']')?;
    let lead = inner.len() - inner.trim_start().len();
    let s = inner.trim();
    s.get(..8).filter(|w| w.eq_ignore_ascii_case("scenario"))?;
    let digits = s.get(8..)?.trim_start();
    if digits.is_empty() || !digits.chars().all(|c| c.is_ascii_digit()) {
        return None;
    }
    let n = digits.parse::<u32>().unwrap_or(u32::MAX);
    Some((n, 1 + lead..1 + lead + s.len()))
}

/// `[[…]]` or `<…>`: a prompt marker.
fn marker(t: &str) -> bool {
    t.starts_with("[[") || (t.starts_with('<') && t.ends_with('>'))
}

/// `Action:` at the start of a line: the offset of what follows it.
fn action_line(t: &str) -> Option<usize> {
    t.get(..6).filter(|w| w.eq_ignore_ascii_case("action"))?;
    let rest = t.get(6..)?;
    let after = rest.trim_start().strip_prefix(':')?;
    Some(t.len() - after.len())
}

impl Importer {
    fn span(&self, r: Range<usize>) -> Span {
        Span::new(self.file, r.start, r.end)
    }

    fn found(&mut self, finding: Demo2CodeFinding) {
        self.diagnostics.push(finding.diagnostic());
    }

    fn finish_trace(&mut self) {
        self.in_block = false;
        let t = std::mem::take(&mut self.cur);
        if !t.states.is_empty() {
            self.traces.push(t);
        }
    }

    /// One line of the text, at byte offset `off`.
    fn raw_line(&mut self, off: usize, line: &str) {
        let lead = line.len() - line.trim_start().len();
        let mut t = line.trim();
        let mut at = off + lead;
        if let Some(rest) = t.strip_prefix("\"\"\"") {
            self.in_block = false;
            let r = rest.trim_start();
            at += 3 + rest.len() - r.len();
            t = r;
        }
        let mut close_after = false;
        if let Some(rest) = t.strip_suffix("\"\"\"") {
            t = rest.trim_end();
            close_after = true;
        }
        if !t.is_empty() {
            self.line(t, at);
        }
        if close_after {
            self.in_block = false;
        }
    }

    /// A trimmed, non-empty line at offset `at`.
    fn line(&mut self, t: &str, at: usize) {
        if marker(t) {
            self.finish_trace();
            if t.to_ascii_lowercase().contains("input trajectory") {
                self.examples += 1;
                self.cur.example = Some(self.examples);
            }
            return;
        }
        if let Some((n, r)) = scenario(t) {
            self.in_block = false;
            if self.cur.label.is_some() || self.cur.states.iter().any(|s| s.number > 1) {
                let example = self.cur.example;
                self.finish_trace();
                self.cur.example = example;
            }
            self.cur.label = Some((n, self.span(at + r.start..at + r.end)));
            self.cur.start.get_or_insert(at);
            return;
        }
        if let Some(h) = header(t) {
            self.state_header(h, at, t.len());
            return;
        }
        if let Some(rest) = action_line(t) {
            self.action(t, at, rest);
            return;
        }
        if !self.in_block {
            return;
        }
        let atom = self.predicate(t, at);
        if let Some(s) = self.cur.states.last_mut() {
            s.end = at + t.len();
            s.atoms.extend(atom);
        }
    }

    fn state_header(&mut self, h: Header, at: usize, len: usize) {
        let label = self.span(at + h.label.start..at + h.label.end);
        let last = self.cur.states.last().map(|s| (s.number, s.header));
        let number = match h.number {
            Some(n) => n,
            None => {
                self.found(Demo2CodeFinding::StateNumberTooLarge { span: label });
                last.map_or(1, |(n, _)| n.saturating_add(1))
            }
        };
        if let Some((previous, previous_span)) = last {
            if number <= previous || number > previous.saturating_add(1) {
                self.found(Demo2CodeFinding::OutOfOrder {
                    span: label,
                    number,
                    previous,
                    previous_span,
                });
            }
        }
        if !h.colon {
            self.found(Demo2CodeFinding::HeaderWithoutColon {
                span: label,
                number: h.number,
            });
        }
        self.cur.start.get_or_insert(at);
        self.cur.states.push(State {
            number,
            header: label,
            atoms: Vec::new(),
            action: None,
            end: at + len,
        });
        self.in_block = true;
    }

    /// `Action: …` at `at`; the call starts at `rest` in `t`.
    fn action(&mut self, t: &str, at: usize, rest: usize) {
        let file = self.file;
        let base = at + rest;
        let locate = move |r: Range<usize>| Span::new(file, base + r.start, base + r.end);
        let text = t.get(rest..).unwrap_or("");
        if !self.in_block {
            self.found(Demo2CodeFinding::ActionOutsideBlock {
                span: self.span(at..at + t.len()),
            });
            return;
        }
        let call = match read_call(text) {
            Ok(c) => c,
            Err(error) => {
                self.found(Demo2CodeFinding::UnreadableAction {
                    error,
                    file,
                    at: base,
                });
                return;
            }
        };
        self.quote_warnings(&call, text, &locate);
        if call.negated {
            self.found(Demo2CodeFinding::NegatedAction {
                span: locate(call.range.clone()),
            });
            return;
        }
        let atom = call.into_atom(&locate);
        let Some(s) = self.cur.states.last_mut() else {
            return;
        };
        s.end = at + t.len();
        match &s.action {
            Some(first) => {
                let finding = Demo2CodeFinding::SecondAction {
                    span: atom.span,
                    state: s.number,
                    first: first.span,
                };
                self.found(finding);
            }
            None => s.action = Some(atom),
        }
    }

    /// Warnings for typographic quotes, and for names quoted with `'` or
    /// `"` in the call form (Demo2Code uses backticks).
    fn quote_warnings(
        &mut self,
        call: &CallText,
        text: &str,
        locate: &dyn Fn(Range<usize>) -> Span,
    ) {
        if let Some(w) = typographic_warning(call, text, locate) {
            self.diagnostics.push(w);
        }
        let straight: Vec<&CallArg> = call
            .args
            .iter()
            .filter(|a| matches!(a.quote, Some(q) if q != '`' && !is_typographic(q)))
            .collect();
        if let Some((first, rest)) = straight.split_first() {
            self.found(Demo2CodeFinding::StraightQuotes {
                span: locate(first.literal.clone()),
                literal: text.get(first.literal.clone()).unwrap_or("").to_string(),
                quote: first.quote.unwrap_or('\''),
                call: call.clone(),
                others: rest.iter().map(|a| locate(a.literal.clone())).collect(),
            });
        }
    }

    /// One predicate line.
    fn predicate(&mut self, t: &str, at: usize) -> Option<Atom> {
        let file = self.file;
        let locate = move |r: Range<usize>| Span::new(file, at + r.start, at + r.end);
        let sentence = t.chars().next().is_some_and(|c| is_quote(c) && c != '`');
        let read = if sentence {
            read_sentence(t)
        } else {
            read_call(t).map_err(LineError::Call)
        };
        match read {
            Ok(call) => {
                if sentence {
                    if let Some(w) = typographic_warning(&call, t, &locate) {
                        self.diagnostics.push(w);
                    }
                } else {
                    self.quote_warnings(&call, t, &locate);
                }
                Some(call.into_atom(&locate))
            }
            Err(LineError::Call(error)) => {
                self.found(Demo2CodeFinding::UnreadablePredicate { error, file, at });
                None
            }
            Err(LineError::Sentence(r, problem)) => {
                self.found(Demo2CodeFinding::Sentence {
                    span: locate(r),
                    problem,
                });
                None
            }
        }
    }

    fn demo(&mut self, tr: Trace, k: usize, several: bool, used: &mut HashSet<String>) -> Demo {
        let first_header = tr.states.first().map(|s| s.header);
        let base = match (tr.example, &tr.label) {
            (Some(e), Some((n, sp))) => Some((format!("example_{e}_scenario_{n}"), *sp)),
            (Some(e), None) => first_header.map(|h| (format!("example_{e}"), h)),
            (None, Some((n, sp))) => Some((format!("scenario_{n}"), *sp)),
            (None, None) if several => first_header.map(|h| (format!("demo_{}", k + 1), h)),
            (None, None) => None,
        };
        let name = base.map(|(value, span)| {
            let mut v = value.clone();
            let mut i = 2;
            while used.contains(&v) {
                v = format!("{value}_{i}");
                i += 1;
            }
            used.insert(v.clone());
            Name { value: v, span }
        });
        let start = tr.start.unwrap_or(0);
        let end = tr.states.last().map_or(start, |s| s.end);
        Demo {
            name,
            steps: self.timesteps(&tr.states),
            span: self.span(start..end),
        }
    }

    fn timesteps(&self, states: &[State]) -> Vec<Timestep> {
        let mut out = Vec::new();
        let push = |out: &mut Vec<Timestep>,
                    number: Span,
                    start: Vec<Atom>,
                    action: Option<Atom>,
                    end: Vec<Atom>,
                    span: Span| {
            let value = u32::try_from(out.len() + 1).unwrap_or(u32::MAX);
            out.push(Timestep {
                number: StepNo {
                    value,
                    span: number,
                },
                start,
                action,
                end,
                span,
            });
        };
        let Some(first) = states.first() else {
            return out;
        };
        let block = |s: &State| self.span(s.header.start as usize..s.end);
        if first.number > 1 {
            push(
                &mut out,
                first.header,
                Vec::new(),
                None,
                first.atoms.clone(),
                block(first),
            );
        }
        for pair in states.windows(2) {
            let [a, b] = pair else { continue };
            push(
                &mut out,
                a.header,
                a.atoms.clone(),
                a.action.clone(),
                b.atoms.clone(),
                block(a).to(block(b)),
            );
        }
        if let Some(last) = states.last() {
            if last.action.is_some() {
                push(
                    &mut out,
                    last.header,
                    last.atoms.clone(),
                    last.action.clone(),
                    Vec::new(),
                    block(last),
                );
            } else if states.len() == 1 && last.number <= 1 {
                push(
                    &mut out,
                    last.header,
                    last.atoms.clone(),
                    None,
                    Vec::new(),
                    block(last),
                );
            }
        }
        out
    }
}

// ====================================================================== sentences

/// Why a predicate line does not read: the call reader's error, or a
/// sentence's problem at a range of the line.
#[derive(Debug)]
enum LineError {
    /// A call (or a quoted name of a sentence) that does not read.
    Call(CallError),
    /// A sentence that does not read, and where.
    Sentence(Range<usize>, SentenceProblem),
}

impl From<CallError> for LineError {
    fn from(e: CallError) -> LineError {
        LineError::Call(e)
    }
}

enum Tok {
    Name(CallArg),
    Word(Range<usize>),
}

/// The predicate name of a relation phrase (lowercase words, `not`
/// removed) with an object.
fn relation(words: &[String]) -> Option<&'static str> {
    Some(match words.join(" ").as_str() {
        "on top of" | "on" | "onto" | "atop" | "on top" | "upon" => "is_on_top_of",
        "behind" | "in back of" => "is_behind",
        "in front of" => "is_in_front_of",
        "to the left of" | "left of" | "on the left of" | "at the left of" => "is_left_of",
        "to the right of" | "right of" | "on the right of" | "at the right of" => "is_right_of",
        "underneath" | "under" | "below" | "beneath" => "is_underneath",
        "inside" | "inside of" | "in" | "within" | "into" => "is_inside",
        "filled with" => "is_filled_with",
        _ => return None,
    })
}

/// Read a sentence-form state: `'A' VERB [not] WORDS ['B']`.
fn read_sentence(t: &str) -> Result<CallText, LineError> {
    let end = t.len();
    let (toks, typographic) = sentence_tokens(t)?;
    let Parts {
        subject,
        words,
        object,
    } = sentence_parts(toks, end)?;
    let (Some(first), Some(last)) = (words.first(), words.last()) else {
        return Err(LineError::Sentence(
            subject.literal.clone(),
            SentenceProblem::NoRelation,
        ));
    };
    let phrase = first.start..last.end;
    let mut w: Vec<String> = words
        .iter()
        .map(|r| t.get(r.clone()).unwrap_or("").to_ascii_lowercase())
        .collect();
    let negated = strip_negation(&mut w);
    let shown = t.get(phrase.clone()).unwrap_or("");
    let name = predicate_name(w, object.is_some())
        .map_err(|problem| LineError::Sentence(phrase.clone(), problem(shown.to_string())))?;
    let mut args = vec![subject];
    args.extend(object);
    Ok(CallText {
        negated,
        name,
        name_range: phrase,
        args,
        range: 0..t.trim_end().len(),
        typographic,
    })
}

/// A sentence's quoted names and words, in order, and the typographic
/// quotes of its names.
fn sentence_tokens(t: &str) -> Result<(Vec<Tok>, Vec<Range<usize>>), LineError> {
    let end = t.len();
    let mut toks = Vec::new();
    let mut typographic = Vec::new();
    let mut pos = 0;
    loop {
        while let Some(c) = t.get(pos..).and_then(|s| s.chars().next()) {
            if !c.is_whitespace() {
                break;
            }
            pos += c.len_utf8();
        }
        let Some(c) = t.get(pos..).and_then(|s| s.chars().next()) else {
            break;
        };
        if is_quote(c) {
            let q = read_quoted(t, pos, end)?;
            typographic.extend(q.typographic);
            pos = q.end;
            toks.push(Tok::Name(q.arg));
        } else {
            let len: usize = t
                .get(pos..)
                .unwrap_or("")
                .chars()
                .take_while(|c| !c.is_whitespace())
                .map(char::len_utf8)
                .sum();
            toks.push(Tok::Word(pos..pos + len));
            pos += len;
        }
    }
    Ok((toks, typographic))
}

/// A sentence's subject (its first name), the words after it and the
/// object (a name after them), when nothing else follows (`end`: the
/// sentence's length).
fn sentence_parts(toks: Vec<Tok>, end: usize) -> Result<Parts, LineError> {
    let mut it = toks.into_iter().peekable();
    let Some(Tok::Name(subject)) = it.next() else {
        return Err(LineError::Sentence(0..end, SentenceProblem::NoSubject));
    };
    let mut words: Vec<Range<usize>> = Vec::new();
    while let Some(Tok::Word(r)) = it.peek() {
        words.push(r.clone());
        it.next();
    }
    let object = match it.next() {
        Some(Tok::Name(a)) => Some(a),
        _ => None,
    };
    if let Some(extra) = it.next() {
        let at = match extra {
            Tok::Name(a) => a.literal.start,
            Tok::Word(r) => r.start,
        };
        return Err(LineError::Sentence(
            at..end,
            SentenceProblem::TextAfterObject,
        ));
    }
    Ok(Parts {
        subject,
        words,
        object,
    })
}

/// A state sentence's subject, the words after it, and its object.
struct Parts {
    subject: CallArg,
    words: Vec<Range<usize>>,
    object: Option<CallArg>,
}

/// Drop the negation from a sentence's lowercase words (`not` after the
/// verb, or the verb's `n't`): whether there was one.
fn strip_negation(w: &mut Vec<String>) -> bool {
    if w.get(1).is_some_and(|x| x == "not") {
        w.remove(1);
        return true;
    }
    if let Some(base) = w
        .first()
        .and_then(|x| x.strip_suffix("n't"))
        .map(str::to_string)
    {
        if let Some(f) = w.first_mut() {
            *f = base;
        }
        return true;
    }
    false
}

/// The predicate a sentence's lowercase words name (a relation phrase
/// with an object, `is_…`, `has_…`, or the words joined); else the problem,
/// to be given the words as written.
fn predicate_name(
    w: Vec<String>,
    has_object: bool,
) -> Result<String, fn(String) -> SentenceProblem> {
    let valid = w.iter().all(|x| {
        !x.is_empty()
            && x.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    });
    if !valid {
        return Err(SentenceProblem::NotARelation);
    }
    let w: Vec<String> = w.into_iter().map(|x| x.replace('-', "_")).collect();
    let (verb, rest) = match w.split_first() {
        Some((v, r)) => (v.as_str(), r),
        None => ("", &[][..]),
    };
    let name = match verb {
        "is" | "are" if !rest.is_empty() => match (has_object, relation(rest)) {
            (true, Some(r)) => r.to_string(),
            _ => format!("is_{}", rest.join("_")),
        },
        "has" | "have" if !rest.is_empty() => format!("has_{}", rest.join("_")),
        "is" | "are" | "has" | "have" => return Err(SentenceProblem::VerbOnly),
        _ => w.join("_"),
    };
    if !crate::fmt::is_identifier(&name) {
        return Err(SentenceProblem::NotARelation);
    }
    Ok(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sentence(t: &str) -> (bool, String, Vec<String>) {
        match read_sentence(t) {
            Ok(c) => (
                c.negated,
                c.name,
                c.args.into_iter().map(|a| a.value).collect(),
            ),
            Err(e) => panic!("{t}: {e:#?}"),
        }
    }

    #[test]
    fn sentences_map_to_the_vocabulary() {
        let cases = [
            (
                "'blue cylinder' is behind 'brown block'",
                false,
                "is_behind",
                2,
            ),
            ("'a' is not on top of 'b'", true, "is_on_top_of", 2),
            ("'a' is to the left of 'b'", false, "is_left_of", 2),
            ("'a' is not to the right of 'b'", true, "is_right_of", 2),
            ("'a' is in front of 'b'", false, "is_in_front_of", 2),
            ("'a' is at 'top edge'", false, "is_at", 2),
            ("'robot1' is holding 'patty1'", false, "is_holding", 2),
            ("'lettuce1' is cut", false, "is_cut", 1),
            ("'a' has moved", false, "has_moved", 1),
            ("'a' has not moved", true, "has_moved", 1),
            ("'a' isn't open", true, "is_open", 1),
            ("'a' is next to 'b'", false, "is_next_to", 2),
        ];
        for (t, neg, name, n) in cases {
            let (g, p, args) = sentence(t);
            assert_eq!((g, p.as_str(), args.len()), (neg, name, n), "{t}");
        }
        assert_eq!(
            sentence("'blue cylinder' is behind 'b'").2[0],
            "blue cylinder"
        );
        assert!(read_sentence("'a'").is_err());
        assert!(read_sentence("'a' is").is_err());
        assert!(read_sentence("'a' is on 'b' 'c'").is_err());
        assert!(read_sentence("'a' is ?? 'b'").is_err());
    }

    #[test]
    fn headers() {
        let h = header("Initial Condition (State 1):").unwrap();
        assert_eq!(
            (h.number, h.label.clone(), h.colon),
            (Some(1), 19..26, true)
        );
        let h = header("State 7").unwrap();
        assert_eq!((h.number, h.colon), (Some(7), false));
        assert!(header("State 2 is").is_none());
        assert!(header("States 2:").is_none());
        assert!(header("(State 2):").is_none());
        assert_eq!(scenario("[Scenario 12]").map(|s| s.0), Some(12));
        assert!(scenario("[[Scenario 1]]").is_none());
        assert_eq!(action_line("Action: f(`a`)"), Some(7));
        assert!(looks_like_demo2code(
            "\"\"\"\nState 2:\n'a' has moved\n\"\"\""
        ));
        assert!(looks_like_demo2code("State 1:\nis_in_hand(`x`)"));
        assert!(!looks_like_demo2code("Place the block.\nState of the art"));
        assert!(!looks_like_demo2code("[{\"start_states\": []}]"));
    }
}
