//! What reading model noise past in code strings finds (W0101: fences and
//! markers removed, typographic quotes and unusual spaces read as plain
//! ones), one finding per kind of noise in a file, as data, and the one
//! place it is worded.

use crate::codes::Code;
use crate::diagnostic::{Diagnostic, Severity};
use crate::source::Span;

/// At most this many places besides the first are labelled in one warning.
const MAX_LABELS: usize = 6;

/// The noise met in one file's code strings, by kind.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum NoiseFinding {
    /// W0101: Markdown fences and `<begin_code>`-like markers removed.
    Markers {
        /// The first one.
        span: Span,
        /// It, as written.
        marker: String,
        /// The others, each as written.
        rest: Vec<(Span, String)>,
    },
    /// W0101: typographic quotes read as straight quotes.
    Quotes {
        /// The first one.
        span: Span,
        /// The straight quote it is read as.
        quote: char,
        /// The others, each with its straight quote.
        rest: Vec<(Span, char)>,
    },
    /// W0101: unusual or invisible spaces read as spaces (or removed).
    Spaces {
        /// The first one.
        span: Span,
        /// The others.
        rest: Vec<Span>,
    },
}

/// A marker for a label: in backticks, or in words when it has backticks.
fn marker_words(marker: &str) -> String {
    if marker.contains('`') {
        match marker.trim_start_matches('`') {
            "" => "a fence".to_string(),
            lang => format!("a fence for `{lang}`"),
        }
    } else {
        format!("`{marker}`")
    }
}

fn warning(code: Code, span: Span, message: impl Into<String>) -> Diagnostic {
    Diagnostic {
        severity: Severity::Warning,
        ..Diagnostic::new(code, span, message)
    }
}

impl NoiseFinding {
    /// Its code.
    pub(crate) fn code(&self) -> Code {
        match self {
            NoiseFinding::Markers { .. }
            | NoiseFinding::Quotes { .. }
            | NoiseFinding::Spaces { .. } => Code::Normalised,
        }
    }

    /// The finding, worded: the first place labelled, up to [`MAX_LABELS`]
    /// more as secondary labels.
    pub(crate) fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        match self {
            NoiseFinding::Markers { span, marker, rest } => {
                let message = if rest.is_empty() {
                    "code fence removed".to_string()
                } else {
                    format!("code fences and markers removed ({})", rest.len() + 1)
                };
                let mut d = warning(code, span, message)
                    .with_label(format!("{} is not code", marker_words(&marker)));
                for (sp, m) in rest.iter().take(MAX_LABELS) {
                    d = d.with_secondary(*sp, format!("{} is not code", marker_words(m)));
                }
                if rest.len() > MAX_LABELS {
                    d = d.with_help(format!("and {} more", rest.len() - MAX_LABELS));
                }
                d
            }
            NoiseFinding::Quotes { span, quote, rest } => {
                let mut d = warning(code, span, "typographic quotes read as straight quotes")
                    .with_label(format!("read as `{quote}`"));
                for (sp, q) in rest.iter().take(MAX_LABELS) {
                    d = d.with_secondary(*sp, format!("read as `{q}`"));
                }
                let more = if rest.len() > MAX_LABELS {
                    format!(" ({} more in this file)", rest.len() - MAX_LABELS)
                } else {
                    String::new()
                };
                d.with_help(format!(
                    "strings in code use straight quotes: 'green cuboid'{more}"
                ))
            }
            NoiseFinding::Spaces { span, rest } => {
                let mut d = warning(code, span, "unusual space characters read as spaces")
                    .with_label("read as a space");
                for sp in rest.iter().take(MAX_LABELS) {
                    d = d.with_secondary(*sp, "here too");
                }
                d
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::FileId;

    fn at(start: usize) -> Span {
        Span::new(FileId(0), start, start + 3)
    }

    #[test]
    fn many_markers_are_counted_and_the_labels_stop_at_the_limit() {
        let rest: Vec<(Span, String)> = (1..=8)
            .map(|i| {
                let m = if i % 2 == 0 {
                    "```python"
                } else {
                    "<end_code>"
                };
                (at(10 * i), m.to_string())
            })
            .collect();
        let d = NoiseFinding::Markers {
            span: at(0),
            marker: "```".to_string(),
            rest,
        }
        .diagnostic();
        assert_eq!(d.severity, Severity::Warning);
        assert_eq!(d.code, Code::Normalised);
        assert_eq!(d.message, "code fences and markers removed (9)");
        assert_eq!(d.primary_label.as_deref(), Some("a fence is not code"));
        assert_eq!(d.labels.len(), MAX_LABELS);
        assert_eq!(d.labels[0].message, "`<end_code>` is not code");
        assert_eq!(d.labels[1].message, "a fence for `python` is not code");
        assert_eq!(d.help.as_deref(), Some("and 2 more"));
    }

    #[test]
    fn quotes_beyond_the_limit_are_counted_in_the_help() {
        let d = NoiseFinding::Quotes {
            span: at(0),
            quote: '"',
            rest: (1..=7).map(|i| (at(10 * i), '\'')).collect(),
        }
        .diagnostic();
        assert_eq!(d.primary_label.as_deref(), Some("read as `\"`"));
        assert_eq!(d.labels.len(), MAX_LABELS);
        assert_eq!(
            d.help.as_deref(),
            Some("strings in code use straight quotes: 'green cuboid' (1 more in this file)")
        );
        let d = NoiseFinding::Spaces {
            span: at(0),
            rest: vec![at(5)],
        }
        .diagnostic();
        assert_eq!(d.message, "unusual space characters read as spaces");
        assert_eq!(d.labels[0].message, "here too");
    }
}
