//! Diagnostics: data that carries everything its message needs, rendered in
//! one place (human, through miette; or one JSON object per line).
//!
//! Message style: lowercase, no final period, the user's words in backticks,
//! no internal names. Detail goes into labels and help.

use crate::codes::Code;
use crate::source::{floor_char_boundary, SourceFile, SourceMap, Span};
use std::fmt::Write as _;

/// How serious a diagnostic is. A code gives the default (see
/// [`Code::severity`]); importers may lower an error to a warning.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Severity {
    /// A fault in the program or its input: the check fails.
    Error,
    /// A finding that does not fail the check.
    Warning,
    /// A remark below a warning, rendered as miette's advice.
    Advice,
}

impl Severity {
    /// The severity as a lowercase word, as output shows it: `error`, `warning`,
    /// `advice`.
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
            Severity::Advice => "advice",
        }
    }
}

/// A secondary location of a diagnostic, with its text.
#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    /// Where the label points; it may lie in another file than the diagnostic.
    pub span: Span,
    /// The text shown at that location.
    pub message: String,
}

/// One finding of any stage: its code, severity and message, where it is, and
/// how to fix it.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    /// The stable code, such as `E0101`.
    pub code: Code,
    /// How serious the finding is.
    pub severity: Severity,
    /// The main message: lowercase, no final period.
    pub message: String,
    /// The primary location; its label text is `primary_label`.
    pub span: Span,
    /// The text shown at the primary span, if any.
    pub primary_label: Option<String>,
    /// Further locations, each with its text; one the snippet cannot show (in
    /// another file, or off the window of a very long line) becomes a note.
    pub labels: Vec<Label>,
    /// A hint on how to fix it, if any.
    pub help: Option<String>,
    /// For verifier findings: the configuration of the scene in which the
    /// property fails (object name, initial centre), for replay.
    pub counterexample: Option<Vec<(String, [f64; 3])>>,
    /// The counterexample is the file's own scene: the finding fails
    /// there, not only in another configuration.
    pub in_scene: bool,
    /// For the verifier's findings about one plan step (E03, E05, W05,
    /// E07, a step's U0001): its number, as data, for the tools that act
    /// on a step (repair, the suite, tests) instead of reading spans. Not
    /// part of the human or JSON rendering.
    pub step: Option<u32>,
}

impl Diagnostic {
    /// A diagnostic with the severity its code implies.
    pub fn new(code: Code, span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            code,
            severity: code.severity(),
            message: message.into(),
            span,
            primary_label: None,
            labels: Vec::new(),
            help: None,
            counterexample: None,
            in_scene: false,
            step: None,
        }
    }

    /// The finding is about plan step `number` (see [`Diagnostic::step`]).
    pub fn at_step(mut self, number: u32) -> Diagnostic {
        self.step = Some(number);
        self
    }

    /// Sets the text shown at the primary span.
    pub fn with_label(mut self, message: impl Into<String>) -> Diagnostic {
        self.primary_label = Some(message.into());
        self
    }

    /// Adds a secondary label at `span`.
    pub fn with_secondary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: message.into(),
        });
        self
    }

    /// Sets the help text, replacing any given before.
    pub fn with_help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(help.into());
        self
    }

    /// Whether the severity is [`Severity::Error`].
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }

    /// Sort key: file, position, then code, so output is deterministic.
    fn sort_key(&self) -> (crate::source::FileId, u32, u32, Code, String) {
        (
            self.span.file,
            self.span.start,
            self.span.end,
            self.code,
            self.message.clone(),
        )
    }
}

/// A list in words, as messages write it: "a", "a and b", "a, b and c"
/// (each item as given, quoted or not).
pub fn and_list<S: AsRef<str>>(items: &[S]) -> String {
    match items {
        [] => String::new(),
        [one] => one.as_ref().to_string(),
        [init @ .., last] => {
            let init: Vec<&str> = init.iter().map(AsRef::as_ref).collect();
            format!("{} and {}", init.join(", "), last.as_ref())
        }
    }
}

/// Alternatives in words, as messages write them: "a", "a or b", "a, b or
/// c".
pub fn or_list<S: AsRef<str>>(items: &[S]) -> String {
    match items {
        [] => String::new(),
        [one] => one.as_ref().to_string(),
        [init @ .., last] => {
            let init: Vec<&str> = init.iter().map(AsRef::as_ref).collect();
            format!("{} or {}", init.join(", "), last.as_ref())
        }
    }
}

/// Sort diagnostics by position and drop exact duplicates.
pub fn sort_diagnostics(diags: &mut Vec<Diagnostic>) {
    diags.sort_by_key(|a| a.sort_key());
    diags.dedup_by(|a, b| a.sort_key() == b.sort_key());
}

// ------------------------------------------------------------------ JSON

/// A label as JSON; `file` is added only when the label lies in another
/// file than the diagnostic (a prediction's finding that points into its
/// task file).
fn json_label(sources: &SourceMap, span: Span, message: &str, primary: Span) -> serde_json::Value {
    let (line, column) = sources.line_col(span);
    let mut v = serde_json::json!({
        "message": message,
        "offset": span.start,
        "length": span.len(),
        "line": line,
        "column": column,
    });
    if span.file != primary.file {
        if let Some(m) = v.as_object_mut() {
            m.insert(
                "file".into(),
                serde_json::Value::String(sources.name(span.file).to_string()),
            );
        }
    }
    v
}

/// One diagnostic as a JSON object (the `--format json` line).
pub fn to_json(sources: &SourceMap, d: &Diagnostic) -> serde_json::Value {
    let (line, column) = sources.line_col(d.span);
    let mut labels = Vec::new();
    if let Some(m) = &d.primary_label {
        labels.push(json_label(sources, d.span, m, d.span));
    }
    for l in &d.labels {
        labels.push(json_label(sources, l.span, &l.message, d.span));
    }
    let mut v = serde_json::json!({
        "code": d.code.as_str(),
        "severity": d.severity.as_str(),
        "message": d.message,
        "file": sources.name(d.span.file),
        "offset": d.span.start,
        "length": d.span.len(),
        "line": line,
        "column": column,
        "labels": labels,
        "help": d.help,
    });
    if let (Some(cx), Some(map)) = (&d.counterexample, v.as_object_mut()) {
        let objects: serde_json::Map<String, serde_json::Value> = cx
            .iter()
            .map(|(name, p)| (name.clone(), serde_json::json!(p)))
            .collect();
        map.insert("counterexample".into(), serde_json::Value::Object(objects));
    }
    v
}

// ------------------------------------------------------------------ human

/// The miette view of one diagnostic. Secondary labels in other files than
/// the primary span are shown as notes (miette renders one source per
/// report).
struct MietteView<'a> {
    d: &'a Diagnostic,
    source: Excerpts,
    labels: Vec<miette::LabeledSpan>,
    notes: String,
}

impl std::fmt::Debug for MietteView<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.d.message)
    }
}

impl std::fmt::Display for MietteView<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.d.message)
    }
}

impl std::error::Error for MietteView<'_> {}

impl miette::Diagnostic for MietteView<'_> {
    fn code<'b>(&'b self) -> Option<Box<dyn std::fmt::Display + 'b>> {
        Some(Box::new(self.d.code.as_str()))
    }

    fn severity(&self) -> Option<miette::Severity> {
        Some(match self.d.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
            Severity::Advice => miette::Severity::Advice,
        })
    }

    fn help<'b>(&'b self) -> Option<Box<dyn std::fmt::Display + 'b>> {
        match (&self.d.help, self.notes.is_empty()) {
            (None, true) => None,
            (Some(h), true) => Some(Box::new(h.as_str())),
            (None, false) => Some(Box::new(self.notes.trim_end())),
            (Some(h), false) => Some(Box::new(format!("{h}\n{}", self.notes.trim_end()))),
        }
    }

    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        Some(&self.source)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = miette::LabeledSpan> + '_>> {
        Some(Box::new(self.labels.iter().cloned()))
    }
}

/// Lines longer than this (in bytes) are not shown whole: the snippet is a
/// window of the line around the primary span. (miette pads to the column
/// of a label, and a column past 65 535 is out of range for `format!`.)
const LONG_LINE: usize = 1000;
/// Bytes shown on each side of the primary span on a long line.
const WINDOW_CONTEXT: usize = 60;
/// At most this many bytes of the primary span are underlined on a long
/// line.
const WINDOW_SPAN: usize = 160;
/// Lines of context an excerpt keeps around its labels (miette shows one).
const EXCERPT_PAD: usize = 3;
/// Labels this many lines apart or closer share one excerpt.
const EXCERPT_MERGE: usize = 200;

/// A piece of a source file: whole lines, or a window of one long line.
struct Segment {
    /// Byte offset of `text` in the file.
    start: usize,
    /// The text, with each lone `\r` shown as a line break (same length).
    text: String,
    /// 0-based line of `start`.
    line: usize,
    /// Characters between the start of that line and `start`.
    column: usize,
}

/// The parts of a file a diagnostic's snippets show: miette reads only
/// these, so rendering costs the size of the snippets, not of the file
/// (a file with thousands of diagnostics renders in linear time). Offsets
/// stay the file's.
struct Excerpts {
    name: String,
    segments: Vec<Segment>,
}

impl Excerpts {
    fn segment(&mut self, file: &SourceFile, start: usize, end: usize, column: usize) {
        let start = floor_char_boundary(&file.text, start);
        let end = ceil_char_boundary(&file.text, end.max(start));
        let text = file.text.get(start..end).unwrap_or("");
        let text = if text.contains('\r') {
            lone_cr_as_lf(text)
        } else {
            text.to_string()
        };
        self.segments.push(Segment {
            start,
            text,
            line: file.line_index(start),
            column,
        });
    }

    fn contains(&self, span: Span) -> bool {
        self.segments
            .iter()
            .any(|s| s.start <= span.start as usize && span.end as usize <= s.start + s.text.len())
    }
}

/// `\r` not followed by `\n` becomes `\n` (one byte for one, so offsets
/// are kept): miette, like [`SourceFile`], then sees the line break.
fn lone_cr_as_lf(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '\r' && chars.peek() != Some(&'\n') {
            out.push('\n');
        } else {
            out.push(c);
        }
    }
    out
}

/// Smallest char boundary in `text` at or above `offset`.
fn ceil_char_boundary(text: &str, offset: usize) -> usize {
    let mut o = offset.min(text.len());
    while o < text.len() && !text.is_char_boundary(o) {
        o += 1;
    }
    o
}

impl miette::SourceCode for Excerpts {
    fn read_span<'a>(
        &'a self,
        span: &miette::SourceSpan,
        context_lines_before: usize,
        context_lines_after: usize,
    ) -> Result<Box<dyn miette::SpanContents<'a> + 'a>, miette::MietteError> {
        let (offset, len) = (span.offset(), span.len());
        let seg = self
            .segments
            .iter()
            .find(|s| s.start <= offset && offset + len <= s.start + s.text.len())
            .ok_or(miette::MietteError::OutOfBounds)?;
        let local = miette::SourceSpan::new((offset - seg.start).into(), len);
        let c = seg
            .text
            .as_str()
            .read_span(&local, context_lines_before, context_lines_after)?;
        let column = if c.line() == 0 && context_lines_before == 0 {
            c.column() + seg.column
        } else {
            c.column()
        };
        Ok(Box::new(miette::MietteSpanContents::new_named(
            self.name.clone(),
            c.data(),
            miette::SourceSpan::new((c.span().offset() + seg.start).into(), c.span().len()),
            c.line() + seg.line,
            column,
            c.line_count() + seg.line,
        )))
    }
}

/// Length in bytes of the line holding `offset`, without its line break.
fn line_len(file: &SourceFile, offset: usize) -> usize {
    let (start, end) = line_bounds(file, offset);
    end - start
}

/// Byte range of the line holding `offset`, without its line break.
fn line_bounds(file: &SourceFile, offset: usize) -> (usize, usize) {
    let line = file.line_index(offset);
    let start = file.line_start(line);
    let next = file.line_start(line + 1).max(start);
    let text = file.text.get(start..next).unwrap_or("");
    (start, start + text.trim_end_matches(['\n', '\r']).len())
}

/// `text` cut to at most `max` characters, with `…` when cut.
fn shorten(text: &str, max: usize) -> String {
    match text.char_indices().nth(max) {
        Some((i, _)) => format!("{}…", text.get(..i).unwrap_or("")),
        None => text.to_string(),
    }
}

/// The excerpts and labels of one diagnostic in `file`, and the notes for
/// labels that are not shown in them.
fn view_of<'a>(sources: &SourceMap, file: &SourceFile, d: &'a Diagnostic) -> MietteView<'a> {
    let mut excerpts = Excerpts {
        name: file.name.clone(),
        segments: Vec::new(),
    };
    let mut notes = String::new();
    let same_file: Vec<&Label> = d
        .labels
        .iter()
        .filter(|l| l.span.file == d.span.file)
        .collect();
    let long = std::iter::once(d.span)
        .chain(same_file.iter().map(|l| l.span))
        .any(|s| {
            line_len(file, s.start as usize) > LONG_LINE
                || line_len(file, s.end as usize) > LONG_LINE
        });
    let primary = if long {
        window(file, d.span, &mut excerpts, &mut notes)
    } else {
        let spans = std::iter::once(d.span).chain(same_file.iter().map(|l| l.span));
        whole_lines(file, spans, &mut excerpts);
        d.span
    };
    let mut labels = vec![miette::LabeledSpan::new_primary_with_span(
        d.primary_label.clone(),
        miette::SourceSpan::new((primary.start as usize).into(), primary.len()),
    )];
    for l in &d.labels {
        if l.span.file == d.span.file && excerpts.contains(l.span) {
            labels.push(miette::LabeledSpan::new_with_span(
                Some(l.message.clone()),
                miette::SourceSpan::new((l.span.start as usize).into(), l.span.len()),
            ));
        } else {
            let (line, col) = sources.line_col(l.span);
            let _ = writeln!(
                notes,
                "note: {} ({}:{}:{}: `{}`)",
                l.message,
                sources.name(l.span.file),
                line,
                col,
                shorten(sources.slice(l.span), 60)
            );
        }
    }
    MietteView {
        d,
        source: excerpts,
        labels,
        notes,
    }
}

/// One window of the line of `span` (a line too long to show whole) as an
/// excerpt, with a note saying which characters it shows; the part of
/// `span` shown in it.
fn window(file: &SourceFile, span: Span, excerpts: &mut Excerpts, notes: &mut String) -> Span {
    let p = span.start as usize;
    let (ls, le) = line_bounds(file, p);
    let shown_end = (span.end as usize).min(p + WINDOW_SPAN).min(le).max(p);
    let s0 = floor_char_boundary(&file.text, p.saturating_sub(WINDOW_CONTEXT).max(ls));
    let s1 = ceil_char_boundary(&file.text, (shown_end + WINDOW_CONTEXT).min(le).max(p));
    let shown_end = ceil_char_boundary(&file.text, shown_end);
    let column = file.line_col(s0).1 - 1;
    excerpts.segment(file, s0, s1, column);
    let (line, _) = file.line_col(p);
    let last = file.line_col(s1).1 - 1;
    let _ = writeln!(
        notes,
        "note: line {line} is {} characters long; the snippet shows characters {}–{} of it",
        file.line_col(le).1 - 1,
        column + 1,
        last.max(column + 1),
    );
    Span::new(span.file, p, shown_end)
}

/// Whole lines around `spans` as excerpts, close ones merged into one.
fn whole_lines(file: &SourceFile, spans: impl Iterator<Item = Span>, excerpts: &mut Excerpts) {
    let mut ranges: Vec<(usize, usize)> = spans
        .map(|s| {
            (
                file.line_index(s.start as usize),
                file.line_index(s.end as usize),
            )
        })
        .collect();
    ranges.sort_unstable();
    let mut merged: Vec<(usize, usize)> = Vec::new();
    for (a, b) in ranges {
        match merged.last_mut() {
            Some(last) if a <= last.1 + EXCERPT_MERGE => last.1 = last.1.max(b),
            _ => merged.push((a, b)),
        }
    }
    for (a, b) in merged {
        let start = file.line_start(a.saturating_sub(EXCERPT_PAD));
        let end = file.line_start(b + EXCERPT_PAD + 1);
        excerpts.segment(file, start, end, 0);
    }
}

/// The plain form of a diagnostic, when no snippet can be drawn.
fn render_plain(sources: &SourceMap, d: &Diagnostic, buf: &mut String) {
    let (line, col) = sources.line_col(d.span);
    let _ = write!(
        buf,
        "{}[{}]: {} at {}:{}:{}",
        d.severity.as_str(),
        d.code.as_str(),
        d.message,
        sources.name(d.span.file),
        line,
        col
    );
}

/// Render diagnostics for a terminal. `width` fixes the line width (tests use
/// a fixed width so snapshots do not depend on the terminal); `color` turns
/// on ANSI colours. Every diagnostic renders, whatever its position: a label
/// on a very long line is shown in a window of that line.
pub fn render_human(
    sources: &SourceMap,
    diags: &[Diagnostic],
    color: bool,
    width: usize,
) -> String {
    let theme = if color {
        miette::GraphicalTheme::unicode()
    } else {
        miette::GraphicalTheme::unicode_nocolor()
    };
    let handler = miette::GraphicalReportHandler::new_themed(theme)
        .with_width(width)
        .with_links(false);
    let mut out = String::new();
    for d in diags {
        let mut buf = String::new();
        match sources.get(d.span.file) {
            Some(file) => {
                let view = view_of(sources, file, d);
                if handler.render_report(&mut buf, &view).is_err() {
                    buf.clear();
                    render_plain(sources, d, &mut buf);
                }
            }
            None => render_plain(sources, d, &mut buf),
        }
        out.push_str(&buf);
        if !out.ends_with('\n') {
            out.push('\n');
        }
    }
    out
}

/// "did you mean" candidates: names within a small edit distance, closest
/// first, at most three.
pub fn suggest<'a>(wanted: &str, candidates: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let w = wanted.to_lowercase();
    let limit = (w.chars().count() / 3).max(1) + usize::from(w.chars().count() > 8);
    let mut scored: Vec<(usize, String)> = candidates
        .into_iter()
        .filter_map(|c| {
            let d = edit_distance(&w, &c.to_lowercase());
            let prefix = c.to_lowercase().starts_with(&w) || w.starts_with(&c.to_lowercase());
            (d <= limit || (prefix && w.len() >= 3)).then(|| (d, c.to_string()))
        })
        .collect();
    scored.sort();
    scored.dedup_by(|a, b| a.1 == b.1);
    scored.into_iter().take(3).map(|(_, c)| c).collect()
}

/// "did you mean `a`?" / "did you mean one of `a`, `b`?", or None.
pub fn did_you_mean<'a>(
    wanted: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    let s = suggest(wanted, candidates);
    match s.as_slice() {
        [] => None,
        [one] => Some(format!("did you mean `{one}`?")),
        many => Some(format!(
            "did you mean one of {}?",
            many.iter()
                .map(|c| format!("`{c}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}

/// Damerau–Levenshtein (optimal string alignment) distance over characters.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let w = b.len() + 1;
    let mut d = vec![0usize; (a.len() + 1) * w];
    let at = |i: usize, j: usize| i * w + j;
    for i in 0..=a.len() {
        if let Some(x) = d.get_mut(at(i, 0)) {
            *x = i;
        }
    }
    for j in 0..=b.len() {
        if let Some(x) = d.get_mut(at(0, j)) {
            *x = j;
        }
    }
    let get =
        |d: &Vec<usize>, i: usize, j: usize| d.get(at(i, j)).copied().unwrap_or(usize::MAX / 2);
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let ca = a.get(i - 1);
            let cb = b.get(j - 1);
            let cost = usize::from(ca != cb);
            let mut v = (get(&d, i - 1, j) + 1)
                .min(get(&d, i, j - 1) + 1)
                .min(get(&d, i - 1, j - 1) + cost);
            if i > 1 && j > 1 && ca == b.get(j - 2) && a.get(i - 2) == cb {
                v = v.min(get(&d, i - 2, j - 2) + 1);
            }
            if let Some(x) = d.get_mut(at(i, j)) {
                *x = v;
            }
        }
    }
    get(&d, a.len(), b.len())
}

/// `n` and the word, in the plural unless `n` is 1 ("1 step", "3 steps",
/// "2 code entries", "2 replies"): the one way every message counts.
pub fn plural(n: usize, word: &str) -> String {
    if n == 1 {
        return format!("1 {word}");
    }
    let consonant_y = word
        .strip_suffix('y')
        .filter(|stem| !stem.ends_with(['a', 'e', 'i', 'o', 'u']));
    match consonant_y {
        Some(stem) => format!("{n} {stem}ies"),
        None => format!("{n} {word}s"),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn plurals() {
        assert_eq!(super::plural(1, "entry"), "1 entry");
        assert_eq!(super::plural(2, "code entry"), "2 code entries");
        assert_eq!(super::plural(3, "reply"), "3 replies");
        assert_eq!(super::plural(0, "key"), "0 keys");
        assert_eq!(super::plural(2, "step"), "2 steps");
    }

    use super::*;

    #[test]
    fn edit_distance_basics() {
        assert_eq!(edit_distance("pick", "pick"), 0);
        assert_eq!(edit_distance("pikc", "pick"), 1);
        assert_eq!(edit_distance("place", "plac"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
    }

    #[test]
    fn suggestions_are_close_names_only() {
        let c = ["green_cuboid", "blue_hexagonalprism", "red_cylinder"];
        assert_eq!(suggest("green_cubiod", c), vec!["green_cuboid"]);
        assert!(suggest("banana", c).is_empty());
    }
}
