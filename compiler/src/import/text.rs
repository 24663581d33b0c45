//! Small text helpers every importer uses the same way: identifiers,
//! words, lists and excerpts in messages.

use std::ops::Range;

/// A grasp identifier: `[A-Za-z_][A-Za-z0-9_]*`.
pub(crate) fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    c.next()
        .is_some_and(|f| f.is_ascii_alphabetic() || f == '_')
        && c.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Byte ranges of the whitespace-separated words of `s`.
pub(crate) fn words(s: &str) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in s.char_indices() {
        match (c.is_whitespace(), start) {
            (true, Some(st)) => {
                out.push(st..i);
                start = None;
            }
            (false, None) => start = Some(i),
            _ => {}
        }
    }
    if let Some(st) = start {
        out.push(st..s.len());
    }
    out
}

/// `a`, `a or b`, `a, b or c`: alternatives in a message.
pub(crate) use crate::diagnostic::or_list;

/// The word (letters, digits, `_`; at most 24 characters) `tail` starts
/// with, if it starts with one: what a "found …" names.
pub(crate) fn word_at(tail: &str) -> Option<&str> {
    let len: usize = tail
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .take(24)
        .map(char::len_utf8)
        .sum();
    tail.get(..len).filter(|w| !w.is_empty())
}

/// A string for a message: at most 40 characters.
pub(crate) fn short(s: &str) -> String {
    if s.chars().count() <= 40 {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(39).collect();
        t.push('…');
        t
    }
}
