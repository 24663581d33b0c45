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

    /// Nothing cleaned yet, room for `capacity` bytes of text.
    fn with_capacity(capacity: usize) -> Cleaned {
        Cleaned {
            text: String::with_capacity(capacity),
            edits: Vec::new(),
            markers: Vec::new(),
            quotes: Vec::new(),
            spaces: Vec::new(),
        }
    }

    /// Drop the fence or marker `m` at original offset `at`.
    fn drop_marker(&mut self, at: usize, m: &str) {
        self.edits.push((self.text.len(), 0, at, m.len()));
        self.markers.push((at..at + m.len(), m.to_string()));
    }

    /// A space (as one) or an invisible character (removed) that is not
    /// ASCII, at original offset `at`.
    fn odd_space(&mut self, at: usize, c: char) {
        let len = c.len_utf8();
        if c.is_whitespace() {
            self.edits.push((self.text.len(), 1, at, len));
            self.text.push(' ');
        } else {
            self.edits.push((self.text.len(), 0, at, len));
        }
        self.spaces.push(at..at + len);
    }

    /// The original range of a cleaned range (widened over replacements).
    pub(crate) fn original(&self, r: Range<usize>) -> Range<usize> {
        let a = self.offset(r.start, false);
        let b = self.offset(r.end, true).max(a);
        a..b
    }
}

const MARKERS: &[&str] = &["<begin_code>", "<end_code>", "<end_action>"];

/// `src` cleaned: outside strings and comments, fences and markers dropped
/// and odd spaces made plain (or removed); typographic quotes that open or
/// close a string straightened.
pub(crate) fn clean(src: &str) -> Cleaned {
    // Every change below needs a `<` or a backtick (a marker or fence) or a
    // character that is not ASCII (a typographic quote, an odd space): code
    // without them, most of it, is its own cleaned text.
    if src.bytes().all(|b| b.is_ascii() && b != b'<' && b != b'`') {
        let mut out = Cleaned::with_capacity(0);
        out.text = src.to_string();
        return out;
    }
    let mut out = Cleaned::with_capacity(src.len());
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
            if let Some(n) = marker_len(rest) {
                out.drop_marker(i, rest.get(..n).unwrap_or("```"));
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
                i = escaped(&mut out, src, i);
                continue;
            }
            (None, None) if c == '#' => {
                comment = true;
                out.text.push(c);
            }
            (None, None) if !c.is_ascii() && (c.is_whitespace() || is_invisible(c)) => {
                out.odd_space(i, c);
            }
            _ => out.text.push(c),
        }
        i += len;
    }
    out
}

/// The length of the marker or fence (```` ``` ```` and its language) at
/// the start of `rest`, if one is there.
fn marker_len(rest: &str) -> Option<usize> {
    if let Some(m) = MARKERS.iter().find(|m| rest.starts_with(**m)) {
        return Some(m.len());
    }
    if !rest.starts_with("```") {
        return None;
    }
    let lang: usize = rest
        .get(3..)
        .unwrap_or("")
        .chars()
        .take_while(char::is_ascii_alphanumeric)
        .map(char::len_utf8)
        .sum();
    Some(3 + lang)
}

/// The `\` at `at` in a string and the character it escapes (unless a line
/// end) copied: the offset after them.
fn escaped(out: &mut Cleaned, src: &str, at: usize) -> usize {
    let mut i = at;
    out.text.push('\\');
    i += 1;
    if let Some(n) = src.get(i..).and_then(|t| t.chars().next()) {
        if n != '\n' {
            out.text.push(n);
            i += n.len_utf8();
        }
    }
    i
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

    /// Plain ASCII code (the fast path) comes back as it is, with nothing
    /// to map; one marker or one odd space in it is still found.
    #[test]
    fn plain_code_is_its_own_cleaned_text() {
        let src = "x = getpos('box', 'into') # a comment\nmoveto(x)\n";
        let c = clean(src);
        assert_eq!(c.text, src);
        assert!(c.edits.is_empty() && c.markers.is_empty());
        assert!(c.quotes.is_empty() && c.spaces.is_empty());
        assert_eq!(c.original(4..10), 4..10);
        assert_eq!(clean(&format!("{src}<end_code>")).markers.len(), 1);
        assert_eq!(clean(&format!("{src}```")).markers.len(), 1);
        assert_eq!(clean(&format!("{src}\u{a0}")).spaces.len(), 1);
    }
}
