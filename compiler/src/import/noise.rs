//! Model noise in code strings, read the same way by every importer of
//! primitive code (LongVIL task files and predictions): Markdown fences
//! (```` ``` ````, ```` ```python ````), `<begin_code>`/`<end_code>`/`<end_action>`
//! markers, typographic quotes used as string delimiters (`‘…’`, `’…’`,
//! `“…”`) and unusual or invisible spaces. Each kind of change is one W0101
//! warning per file with every place labelled at the original bytes; the
//! cleaned text maps back to the string so every later diagnostic still
//! points into the file.

use super::findings::noise::NoiseFinding;
use super::json::JsonString;
use crate::diagnostic::Diagnostic;
use crate::source::Span;
use std::ops::Range;

/// The noise read past in one file's code strings, reported once per kind
/// (fences and markers, quotes, spaces) with every place labelled, so that
/// a task whose 18 lines are each wrapped in markers gets one warning, not 36.
#[derive(Default)]
pub(crate) struct Noise {
    markers: Vec<(Span, String)>,
    quotes: Vec<(Span, char)>,
    spaces: Vec<Span>,
}

impl Noise {
    /// Remove fences and markers, straighten typographic quotes and odd
    /// spaces in one code string, remembering where.
    pub(crate) fn clean(&mut self, s: &JsonString) -> Cleaned {
        let cleaned = clean(&s.value);
        let span = |r: &Range<usize>| s.source_span(r.clone());
        self.markers
            .extend(cleaned.markers.iter().map(|(r, m)| (span(r), m.clone())));
        self.quotes
            .extend(cleaned.quotes.iter().map(|(r, q)| (span(r), *q)));
        self.spaces.extend(cleaned.spaces.iter().map(span));
        cleaned
    }

    /// One W0101 warning per kind of noise met.
    pub(crate) fn report(self, diagnostics: &mut Vec<Diagnostic>) {
        let mut markers = self.markers.into_iter();
        if let Some((span, marker)) = markers.next() {
            let rest = markers.collect();
            diagnostics.push(NoiseFinding::Markers { span, marker, rest }.diagnostic());
        }
        let mut quotes = self.quotes.into_iter();
        if let Some((span, quote)) = quotes.next() {
            let rest = quotes.collect();
            diagnostics.push(NoiseFinding::Quotes { span, quote, rest }.diagnostic());
        }
        let mut spaces = self.spaces.into_iter();
        if let Some(span) = spaces.next() {
            let rest = spaces.collect();
            diagnostics.push(NoiseFinding::Spaces { span, rest }.diagnostic());
        }
    }
}

/// Code text after cleaning, with the map back to the original string.
pub(crate) struct Cleaned {
    pub(crate) text: String,
    /// (cleaned start, cleaned len, original start, original len), in order.
    edits: Vec<(usize, usize, usize, usize)>,
    /// Removed fences and markers: original range, the marker as written.
    markers: Vec<(Range<usize>, String)>,
    /// Replaced typographic quotes: original range, the replacement.
    quotes: Vec<(Range<usize>, char)>,
    /// Replaced or removed unusual spaces: original ranges.
    spaces: Vec<Range<usize>>,
}

impl Cleaned {
    /// The original offset of cleaned offset `x`. At a removal, a start
    /// maps after the removed text and an end before it.
    fn offset(&self, x: usize, end: bool) -> usize {
        let k = self.edits.partition_point(|&(cs, cl, _, _)| {
            if cl == 0 && cs == x {
                !end
            } else {
                cs + cl <= x
            }
        });
        match k.checked_sub(1).and_then(|i| self.edits.get(i)) {
            Some(&(cs, cl, os, ol)) => os + ol + (x - (cs + cl)),
            None => x,
        }
    }

    /// The original range of a cleaned range (widened over replacements).
    pub(crate) fn original(&self, r: Range<usize>) -> Range<usize> {
        let a = self.offset(r.start, false);
        let b = self.offset(r.end, true).max(a);
        a..b
    }
}

const MARKERS: &[&str] = &["<begin_code>", "<end_code>", "<end_action>"];

pub(crate) fn clean(src: &str) -> Cleaned {
    let mut out = Cleaned {
        text: String::with_capacity(src.len()),
        edits: Vec::new(),
        markers: Vec::new(),
        quotes: Vec::new(),
        spaces: Vec::new(),
    };
    let mut i = 0;
    // The open string's quote class: '\'' or '"'.
    let mut open: Option<char> = None;
    let mut comment = false;
    while let Some(c) = src.get(i..).and_then(|t| t.chars().next()) {
        let len = c.len_utf8();
        let rest = src.get(i..).unwrap_or("");
        if c == '\n' {
            open = None;
            comment = false;
            out.text.push(c);
            i += len;
            continue;
        }
        if open.is_none() && !comment {
            if let Some(m) = MARKERS.iter().find(|m| rest.starts_with(**m)) {
                out.edits.push((out.text.len(), 0, i, m.len()));
                out.markers.push((i..i + m.len(), (*m).to_string()));
                i += m.len();
                continue;
            }
            if rest.starts_with("```") {
                let lang: usize = rest
                    .get(3..)
                    .unwrap_or("")
                    .chars()
                    .take_while(char::is_ascii_alphanumeric)
                    .map(char::len_utf8)
                    .sum();
                let n = 3 + lang;
                out.edits.push((out.text.len(), 0, i, n));
                out.markers
                    .push((i..i + n, rest.get(..n).unwrap_or("```").to_string()));
                i += n;
                continue;
            }
        }
        let class = match c {
            '\'' | '\u{2018}' | '\u{2019}' => Some('\''),
            '"' | '\u{201c}' | '\u{201d}' => Some('"'),
            _ => None,
        };
        if comment {
            out.text.push(c);
            i += len;
            continue;
        }
        match (open, class) {
            (None, Some(q)) => {
                open = Some(q);
                push_char(&mut out, i, c, q);
            }
            (Some(o), Some(q)) if o == q => {
                open = None;
                push_char(&mut out, i, c, q);
            }
            (Some(_), _) if c == '\\' => {
                out.text.push(c);
                i += len;
                if let Some(n) = src.get(i..).and_then(|t| t.chars().next()) {
                    if n != '\n' {
                        out.text.push(n);
                        i += n.len_utf8();
                    }
                }
                continue;
            }
            (None, None) if c == '#' => {
                comment = true;
                out.text.push(c);
            }
            (None, None) if !c.is_ascii() && (c.is_whitespace() || is_invisible(c)) => {
                if c.is_whitespace() {
                    out.edits.push((out.text.len(), 1, i, len));
                    out.text.push(' ');
                } else {
                    out.edits.push((out.text.len(), 0, i, len));
                }
                out.spaces.push(i..i + len);
            }
            _ => out.text.push(c),
        }
        i += len;
    }
    out
}

pub(crate) fn is_invisible(c: char) -> bool {
    matches!(
        c,
        '\u{200b}' | '\u{200c}' | '\u{200d}' | '\u{2060}' | '\u{feff}'
    )
}

fn push_char(out: &mut Cleaned, at: usize, c: char, straight: char) {
    if c == straight {
        out.text.push(c);
        return;
    }
    out.edits.push((out.text.len(), 1, at, c.len_utf8()));
    out.quotes.push((at..at + c.len_utf8(), straight));
    out.text.push(straight);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cleaning_maps_back() {
        let src = "<begin_code>\nx = getpos(\u{2018}box\u{2019}, 'into')\u{a0}\n```\n<end_code>";
        let c = clean(src);
        assert_eq!(c.text, "\nx = getpos('box', 'into') \n\n");
        assert_eq!(c.markers.len(), 3);
        assert_eq!(c.quotes.len(), 2);
        let i = c.text.find("box").unwrap();
        assert_eq!(&src[c.original(i..i + 3)], "box");
        assert_eq!(&src[c.original(i - 1..i + 4)], "\u{2018}box\u{2019}");
        let j = c.text.find("'into'").unwrap();
        assert_eq!(&src[c.original(j..j + 6)], "'into'");
        // A typographic apostrophe inside a straight-quoted string stays.
        let c = clean("f(\"it\u{2019}s\")");
        assert_eq!(c.text, "f(\"it\u{2019}s\")");
        assert!(c.quotes.is_empty());
    }
}
