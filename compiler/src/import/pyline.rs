//! The lines models write most — `name = f('a', 'b')`, `f(name)`, `f()` —
//! read without the grammar.
//!
//! [`line`] gives exactly the statement (spans included) that
//! `python::parse_line` makes of such a line through pest and its lowering,
//! which for these lines reports nothing; it gives `None` for anything
//! else — a comment, a `;`, a number, an escape or a string prefix, a
//! keyword, a non-ASCII name, an operator, a trailing comma — and the
//! grammar reads the line as before. `python::tests` checks the two agree
//! on generated lines and on the shapes of real model output.

use super::python::{PyExpr, PyName, PyStmt};
use crate::source::Span;
use std::ops::Range;

/// The words that are not names in Python (the grammar's `keyword`).
const KEYWORDS: &[&str] = &[
    "False", "None", "True", "and", "assert", "async", "await", "as", "break", "class", "continue",
    "def", "del", "elif", "else", "except", "finally", "for", "from", "global", "if", "import",
    "in", "is", "lambda", "nonlocal", "not", "or", "pass", "raise", "return", "try", "while",
    "with", "yield",
];

/// The statement of `line`, when the line is one assignment of a call, a
/// string or a name, or one call, whose arguments are strings, names and
/// such calls; `locate` maps byte ranges of `line`.
pub(super) fn line(line: &str, locate: &dyn Fn(Range<usize>) -> Span) -> Option<PyStmt> {
    let mut c = Cursor {
        text: line,
        at: 0,
        locate,
    };
    c.blank();
    let start = c.at;
    let first = c.name()?;
    c.blank();
    let stmt = if c.eat(b'=') {
        if c.peek() == Some(b'=') {
            return None;
        }
        c.blank();
        let value = c.value()?;
        let end = c.at;
        PyStmt::Assign {
            target: first.1,
            value,
            span: locate(start..end),
        }
    } else {
        PyStmt::Expr(c.call(first)?)
    };
    c.blank();
    (c.at == line.len()).then_some(stmt)
}

struct Cursor<'a> {
    text: &'a str,
    at: usize,
    locate: &'a dyn Fn(Range<usize>) -> Span,
}

impl Cursor<'_> {
    fn peek(&self) -> Option<u8> {
        self.text.as_bytes().get(self.at).copied()
    }

    fn eat(&mut self, b: u8) -> bool {
        let hit = self.peek() == Some(b);
        if hit {
            self.at += 1;
        }
        hit
    }

    /// The grammar's whitespace: spaces, tabs and form feeds.
    fn blank(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\x0C')) {
            self.at += 1;
        }
    }

    /// A name (ASCII, not a keyword) and where it starts.
    fn name(&mut self) -> Option<(usize, PyName)> {
        let start = self.at;
        if !matches!(self.peek(), Some(b) if b.is_ascii_alphabetic() || b == b'_') {
            return None;
        }
        while matches!(self.peek(), Some(b) if b.is_ascii_alphanumeric() || b == b'_') {
            self.at += 1;
        }
        let name = self.text.get(start..self.at)?;
        if KEYWORDS.contains(&name) {
            return None;
        }
        Some((
            start,
            PyName {
                name: name.to_string(),
                span: (self.locate)(start..self.at),
            },
        ))
    }

    /// The right of `=`, or an argument: a string, a name or a call.
    fn value(&mut self) -> Option<PyExpr> {
        if matches!(self.peek(), Some(b'\'' | b'"')) {
            return self.string();
        }
        let name = self.name()?;
        let before = self.at;
        self.blank();
        if self.peek() == Some(b'(') {
            return self.call(name);
        }
        self.at = before;
        Some(PyExpr::Name(name.1))
    }

    /// `'…'` or `"…"` without a backslash.
    fn string(&mut self) -> Option<PyExpr> {
        let open = self.at;
        let quote = self.peek()?;
        let inner = open + 1;
        let len = self
            .text
            .get(inner..)?
            .bytes()
            .position(|b| b == quote || b == b'\\')?;
        let close = inner + len;
        if self.text.as_bytes().get(close) != Some(&quote) {
            return None;
        }
        self.at = close + 1;
        Some(PyExpr::Str {
            value: self.text.get(inner..close)?.to_string(),
            span: (self.locate)(inner..close),
            literal: (self.locate)(open..self.at),
        })
    }

    /// A call of `callee` (already read): blanks, then `(args)`.
    fn call(&mut self, (start, callee): (usize, PyName)) -> Option<PyExpr> {
        self.blank();
        if !self.eat(b'(') {
            return None;
        }
        let mut args = Vec::new();
        self.blank();
        if !self.eat(b')') {
            loop {
                args.push(self.value()?);
                self.blank();
                if self.eat(b')') {
                    break;
                }
                if !self.eat(b',') {
                    return None;
                }
                self.blank();
                if self.peek() == Some(b')') {
                    return None;
                }
            }
        }
        Some(PyExpr::Call {
            callee,
            args,
            span: (self.locate)(start..self.at),
        })
    }
}
