//! Diagnostics: data that carries everything its message needs, rendered in
//! one place (human, through miette; or one JSON object per line).
//!
//! Message style: lowercase, no final period, the user's words in backticks,
//! no internal names. Detail goes into labels and help.

use crate::codes::Code;
use crate::source::{SourceMap, Span};
use std::fmt::Write as _;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Severity {
    Error,
    Warning,
    Advice,
}

impl Severity {
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
            Severity::Advice => "advice",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    pub code: Code,
    pub severity: Severity,
    pub message: String,
    /// The primary location; its label text is `primary_label`.
    pub span: Span,
    pub primary_label: Option<String>,
    pub labels: Vec<Label>,
    pub help: Option<String>,
    /// For verifier findings: the configuration of the scene in which the
    /// property fails (object name, initial centre), for replay.
    pub counterexample: Option<Vec<(String, [f64; 3])>>,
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
        }
    }

    pub fn with_label(mut self, message: impl Into<String>) -> Diagnostic {
        self.primary_label = Some(message.into());
        self
    }

    pub fn with_secondary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: message.into(),
        });
        self
    }

    pub fn with_help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(help.into());
        self
    }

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
    source: miette::NamedSource<String>,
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

/// Render diagnostics for a terminal. `width` fixes the line width (tests use
/// a fixed width so snapshots do not depend on the terminal); `color` turns
/// on ANSI colours.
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
        let file = d.span.file;
        let source = miette::NamedSource::new(sources.name(file), sources.text(file).to_string());
        let mut labels = vec![miette::LabeledSpan::new_primary_with_span(
            d.primary_label.clone(),
            miette::SourceSpan::new((d.span.start as usize).into(), d.span.len()),
        )];
        let mut notes = String::new();
        for l in &d.labels {
            if l.span.file == file {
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
                    sources.slice(l.span)
                );
            }
        }
        let view = MietteView {
            d,
            source,
            labels,
            notes,
        };
        let mut buf = String::new();
        if handler.render_report(&mut buf, &view).is_err() {
            let (line, col) = sources.line_col(d.span);
            let _ = write!(
                buf,
                "{}[{}]: {} at {}:{}:{}",
                d.severity.as_str(),
                d.code.as_str(),
                d.message,
                sources.name(file),
                line,
                col
            );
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

#[cfg(test)]
mod tests {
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
