//! A span-preserving JSON parser for importers (`serde_json` keeps no
//! positions, and every diagnostic about an imported file must point into
//! it).
//!
//! Role: text → [`JsonValue`] tree in which every value, key and string
//! knows its byte range in the file. Strings also carry an [`OffsetMap`], so
//! a position *inside the decoded string* (say, the argument of a call in
//! `"pick('green cuboid')"`) can be mapped back to the exact bytes of the
//! file even when escapes (`\n`, `\"`, `\u00e9`, surrogate pairs) make the
//! decoded and the written text differ in length.
//!
//! Invariants:
//! - every span lies inside the text and on character boundaries;
//! - the parser is iterative (an explicit stack), so nesting depth costs heap,
//!   not call stack; depth beyond [`JsonOptions::max_depth`] (default
//!   [`MAX_DEPTH`] = 128) is reported as `E0104` where the limit is crossed,
//!   and every value in a returned tree is therefore at most that deep (so
//!   recursive passes over the tree are safe);
//! - object members keep their order; a repeated key is reported (`E0206`)
//!   and the first occurrence wins;
//! - a syntax error (`E0110`) stops the parse: there is no tree then
//!   (`JsonParsed::value` is `None`). Other problems (a duplicate key, a
//!   number that is not finite) are reported and the tree is still built.
//!
//! Extension point: [`JsonOptions::lenient`] is where tolerated deviations
//! from RFC 8259 go, and only there; strict mode (the default) accepts
//! exactly RFC 8259. Each tolerated deviation is a *warning* (code `W0101`,
//! severity warning) whose span is exactly what was assumed or skipped:
//!
//! | deviation | read as | span of the warning |
//! |---|---|---|
//! | trailing comma before `]` / `}` | no comma | the comma |
//! | `// …`, `# …` (to the end of the line), `/* … */` | whitespace | the comment |
//! | `'single quoted'` string (value or key; `\'` escapes `'`) | a string | the string |
//! | `\'` inside a double-quoted string | `'` | the escape |
//! | unquoted key `task_cohesion:` (letters, digits, `_`, `$`, `-`) | the string `"task_cohesion"` | the word |
//! | key with a missing opening quote `task_cohesion":` | the string `"task_cohesion"` | the word and the stray quote |
//! | Python `True`, `False`, `None` | `true`, `false`, `null` | the word |
//! | missing `,` between list elements or object members | a `,` | empty, right after the previous element |
//! | a `]` / `}` that closes an enclosing container while a list or object inside it is still open | the inner one's closer first | empty, right after its last element |
//! | the end of the file while containers are open (after a complete element) | their closers | empty, right after the last element |
//!
//! What is not recovered stays an `E0110` error at the first position where
//! the text cannot be read, saying what was expected there: an unterminated
//! string or `/* comment`, a missing value (`[1,` at the end of the file,
//! `{"a": }`), a missing `:`, a bare word where a value must be.

use super::findings::json::{
    CommentStyle, Container, Expected, Found, Hint, JsonFinding, PythonWord,
};
use super::findings::shape::ShapeFinding;
use crate::diagnostic::Diagnostic;
use crate::source::{FileId, Span};
use std::collections::HashMap;
use std::ops::Range;

/// Default nesting limit (see `grasp explain E0104`).
pub const MAX_DEPTH: usize = 128;

/// How strictly to read JSON.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JsonOptions {
    /// Accept the deviations listed in the module documentation (trailing
    /// commas, comments, single quotes, unquoted keys, Python literals,
    /// missing commas and closers), each with a warning, instead of an
    /// error.
    pub lenient: bool,
    /// Deepest nesting of lists and objects accepted.
    pub max_depth: usize,
}

impl Default for JsonOptions {
    fn default() -> JsonOptions {
        JsonOptions {
            lenient: false,
            max_depth: MAX_DEPTH,
        }
    }
}

/// A JSON value and the bytes it was written with.
#[derive(Debug, Clone, PartialEq)]
pub struct JsonValue {
    /// What the value is, with its contents.
    pub kind: JsonKind,
    /// From the first to the last byte of the value (quotes and brackets
    /// included).
    pub span: Span,
}

/// The kinds of JSON value, with their contents.
#[derive(Debug, Clone, PartialEq)]
pub enum JsonKind {
    /// `null`.
    Null,
    /// `true` or `false`.
    Bool(bool),
    /// A number, read as an `f64`.
    Number(f64),
    /// A string, decoded, with its spans.
    String(JsonString),
    /// A list, its elements in file order.
    Array(Vec<JsonValue>),
    /// Members in file order, without repeated keys (the first one is kept).
    Object(Vec<(JsonString, JsonValue)>),
}

/// A decoded JSON string (a value or a key).
#[derive(Debug, Clone, PartialEq)]
pub struct JsonString {
    /// The decoded text, escapes resolved.
    pub value: String,
    /// The string as written, quotes included.
    pub span: Span,
    /// Decoded offset → file offset.
    pub map: OffsetMap,
}

/// Maps byte offsets in a decoded string back to byte offsets in the file.
///
/// Stores only the escapes: between two escapes decoded and written text are
/// byte-for-byte identical, so a string without escapes costs no allocation.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OffsetMap {
    /// File offset of the first byte after the opening quote.
    content_start: u32,
    escapes: Vec<Escape>,
    /// The string was written without an opening quote (an unquoted key in
    /// lenient mode): its content starts at the first byte of its span.
    bare_start: bool,
    /// The string was written without a closing quote: its content ends at
    /// the last byte of its span.
    bare_end: bool,
}

/// One escape sequence: `decoded_len` bytes of the decoded string at
/// `decoded` were written as `source_len` bytes at file offset `source`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Escape {
    decoded: u32,
    decoded_len: u32,
    source: u32,
    source_len: u32,
}

impl OffsetMap {
    /// File offset of decoded offset `x`. A position strictly inside the
    /// decoded text of an escape maps to the start of the escape, or to its
    /// end when `end` is set (so a range covering part of an escape covers
    /// all of it in the file).
    fn offset(&self, x: usize, end: bool) -> usize {
        let x = u32::try_from(x).unwrap_or(u32::MAX);
        let k = self
            .escapes
            .partition_point(|e| e.decoded.saturating_add(e.decoded_len) <= x);
        if let Some(e) = self.escapes.get(k) {
            if e.decoded < x {
                let at = if end {
                    e.source.saturating_add(e.source_len)
                } else {
                    e.source
                };
                return at as usize;
            }
        }
        let at = match k.checked_sub(1).and_then(|i| self.escapes.get(i)) {
            Some(p) => {
                let after = p.decoded.saturating_add(p.decoded_len);
                p.source
                    .saturating_add(p.source_len)
                    .saturating_add(x.saturating_sub(after))
            }
            None => self.content_start.saturating_add(x),
        };
        at as usize
    }
}

impl JsonString {
    /// The text between the quotes (all of it for an unquoted key).
    pub fn content_span(&self) -> Span {
        let open = u32::from(!self.map.bare_start);
        let close = u32::from(!self.map.bare_end);
        let start = self.span.start.saturating_add(open).min(self.span.end);
        let end = self.span.end.saturating_sub(close).max(start);
        Span {
            file: self.span.file,
            start,
            end,
        }
    }

    /// The file offset of a byte offset in [`JsonString::value`] (clamped
    /// to the string).
    pub fn source_offset(&self, decoded: usize) -> usize {
        let c = self.content_span();
        self.map
            .offset(decoded.min(self.value.len()), false)
            .clamp(c.start as usize, c.end as usize)
    }

    /// The file span of a byte range of [`JsonString::value`]. Ranges that
    /// cut through an escape are widened to the whole escape; out-of-range
    /// offsets are clamped to the string.
    pub fn source_span(&self, decoded: Range<usize>) -> Span {
        let c = self.content_span();
        let lo = c.start as usize;
        let hi = c.end as usize;
        let s = decoded.start.min(self.value.len());
        let e = decoded.end.min(self.value.len()).max(s);
        let start = self.map.offset(s, false).clamp(lo, hi);
        let end = self.map.offset(e, true).clamp(start, hi);
        Span::new(self.span.file, start, end)
    }

    /// The decoded text.
    pub fn as_str(&self) -> &str {
        &self.value
    }
}

impl JsonValue {
    /// What the value is, in words, for messages: "a list", "an object".
    pub fn describe(&self) -> &'static str {
        match &self.kind {
            JsonKind::Null => "`null`",
            JsonKind::Bool(true) => "`true`",
            JsonKind::Bool(false) => "`false`",
            JsonKind::Number(_) => "a number",
            JsonKind::String(_) => "a string",
            JsonKind::Array(_) => "a list",
            JsonKind::Object(_) => "an object",
        }
    }

    /// The member `key` of an object.
    pub fn get(&self, key: &str) -> Option<&JsonValue> {
        self.member(key).map(|(_, v)| v)
    }

    /// The member `key` of an object, with its key.
    pub fn member(&self, key: &str) -> Option<(&JsonString, &JsonValue)> {
        match &self.kind {
            JsonKind::Object(m) => m.iter().find(|(k, _)| k.value == key).map(|(k, v)| (k, v)),
            _ => None,
        }
    }

    /// The string, if the value is one.
    pub fn as_string(&self) -> Option<&JsonString> {
        match &self.kind {
            JsonKind::String(s) => Some(s),
            _ => None,
        }
    }

    /// The decoded text, if the value is a string.
    pub fn as_str(&self) -> Option<&str> {
        self.as_string().map(|s| s.value.as_str())
    }

    /// The number, if the value is one.
    pub fn as_number(&self) -> Option<f64> {
        match self.kind {
            JsonKind::Number(n) => Some(n),
            _ => None,
        }
    }

    /// The elements, if the value is a list.
    pub fn as_array(&self) -> Option<&[JsonValue]> {
        match &self.kind {
            JsonKind::Array(a) => Some(a),
            _ => None,
        }
    }

    /// The members in file order, if the value is an object.
    pub fn as_object(&self) -> Option<&[(JsonString, JsonValue)]> {
        match &self.kind {
            JsonKind::Object(m) => Some(m),
            _ => None,
        }
    }

    /// Whether the value is `null`.
    pub fn is_null(&self) -> bool {
        matches!(self.kind, JsonKind::Null)
    }

    /// The first byte of the value (`{` of an object): where to point when
    /// something is missing from it, without underlining all of it.
    pub fn opening(&self) -> Span {
        let end = if self.span.is_empty() {
            self.span.start
        } else {
            self.span.start + 1
        };
        Span {
            file: self.span.file,
            start: self.span.start,
            end,
        }
    }
}

/// The result of [`parse`].
#[derive(Debug, Clone, Default)]
pub struct JsonParsed {
    /// `None` after a syntax error, an empty input or too deep nesting.
    pub value: Option<JsonValue>,
    /// What the parse reported: syntax errors, tolerated deviations (warnings),
    /// repeated keys, nesting too deep.
    pub diagnostics: Vec<Diagnostic>,
}

/// Parse one JSON document.
pub fn parse(file: FileId, text: &str, options: JsonOptions) -> JsonParsed {
    let mut p = Parser {
        file,
        text,
        bytes: text.as_bytes(),
        pos: 0,
        options,
        diagnostics: Vec::new(),
    };
    let value = p.document().ok();
    JsonParsed {
        value,
        diagnostics: p.diagnostics,
    }
}

/// A fatal error has been pushed to the diagnostics; stop.
struct Fatal;

enum Frame {
    Array {
        start: usize,
        items: Vec<JsonValue>,
    },
    Object {
        start: usize,
        members: Vec<(JsonString, JsonValue)>,
        key: Option<JsonString>,
    },
}

impl Frame {
    /// Add the container's next element: a list's item, or an object's
    /// value under the key read before it.
    fn add(&mut self, value: JsonValue) {
        match self {
            Frame::Array { items, .. } => items.push(value),
            Frame::Object { members, key, .. } => {
                if let Some(k) = key.take() {
                    members.push((k, value));
                }
            }
        }
    }

    /// The byte that closes this container.
    fn closer(&self) -> u8 {
        match self {
            Frame::Array { .. } => b']',
            Frame::Object { .. } => b'}',
        }
    }
}

/// Where reading goes after an element was handed to its container.
enum After {
    /// Another element (or member) follows.
    Next,
    /// The container closed, as this value (for the one around it).
    Closed(JsonValue),
}

/// What lenient mode makes of an unexpected byte after an element.
enum Recovery {
    /// A `,` is assumed before the next element.
    Comma,
    /// The innermost container is closed where its last element ends.
    Close,
}

struct Parser<'a> {
    file: FileId,
    text: &'a str,
    bytes: &'a [u8],
    pos: usize,
    options: JsonOptions,
    diagnostics: Vec<Diagnostic>,
}

impl Parser<'_> {
    fn span(&self, start: usize, end: usize) -> Span {
        Span::new(self.file, start, end)
    }

    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.pos).copied()
    }

    fn skip_ws(&mut self) {
        loop {
            while let Some(b' ' | b'\t' | b'\n' | b'\r') = self.peek() {
                self.pos += 1;
            }
            if !self.options.lenient || !self.comment() {
                return;
            }
        }
    }

    /// Lenient mode: skip one comment at the current position (with a
    /// warning). False when there is none, or when a `/*` is never closed
    /// (the position stays on it, and [`Parser::expected`] says so).
    fn comment(&mut self) -> bool {
        let start = self.pos;
        let rest = self.bytes.get(start..).unwrap_or(&[]);
        let (end, style) = if rest.starts_with(b"//") || rest.starts_with(b"#") {
            let len = rest
                .iter()
                .position(|b| matches!(b, b'\n' | b'\r'))
                .unwrap_or(rest.len());
            let style = if rest.starts_with(b"#") {
                CommentStyle::Hash
            } else {
                CommentStyle::Slashes
            };
            (start + len, style)
        } else if rest.starts_with(b"/*") {
            let body = rest.get(2..).unwrap_or(&[]);
            match body.windows(2).position(|w| w == b"*/") {
                Some(i) => (start + 2 + i + 2, CommentStyle::Block),
                None => return false,
            }
        } else {
            return false;
        };
        self.report(JsonFinding::Comment {
            span: self.span(start, end),
            style,
        });
        self.pos = end;
        true
    }

    /// Record a finding (a tolerated deviation, a repeated key, …).
    fn report(&mut self, finding: JsonFinding) {
        self.diagnostics.push(finding.diagnostic());
    }

    /// Record a finding that stops the parse.
    fn fatal(&mut self, finding: JsonFinding) -> Fatal {
        self.report(finding);
        Fatal
    }

    /// What stands at `at`, and its span.
    fn found_at(&self, at: usize) -> (Found, Span) {
        let tail = self.text.get(at..).unwrap_or("");
        let Some(c) = tail.chars().next() else {
            return (Found::EndOfFile, self.span(at, at));
        };
        if let Some(word) = super::text::word_at(tail) {
            return (
                Found::Word(word.to_string()),
                self.span(at, at + word.len()),
            );
        }
        let found = match c {
            '\n' | '\r' => Found::EndOfLine,
            '`' => Found::Backtick,
            _ => Found::Char(c),
        };
        (found, self.span(at, at + c.len_utf8()))
    }

    /// Report "expected …, found …" at the current position.
    fn expected(&mut self, expected: Expected) -> Fatal {
        if self.options.lenient
            && self
                .bytes
                .get(self.pos..)
                .is_some_and(|t| t.starts_with(b"/*"))
        {
            // `skip_ws` stops only at a `/*` that is never closed.
            return self.fatal(JsonFinding::UnterminatedComment {
                span: self.span(self.pos, self.pos + 2),
            });
        }
        let (found, span) = self.found_at(self.pos);
        let hint = self.hint_at(self.pos);
        self.fatal(JsonFinding::Expected {
            span,
            expected,
            found,
            hint,
        })
    }

    /// What common non-JSON stands at `at`, if any.
    fn hint_at(&self, at: usize) -> Option<Hint> {
        let tail = self.text.get(at..).unwrap_or("");
        let word: String = tail
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        match word.as_str() {
            "True" | "False" | "None" | "TRUE" | "FALSE" | "NULL" | "Null" => {
                return Some(Hint::Lowercase)
            }
            "NaN" | "Infinity" => return Some(Hint::NotFinite),
            _ => {}
        }
        match tail.chars().next() {
            Some('\'') => Some(Hint::SingleQuote),
            Some('/') | Some('#') => Some(Hint::Comment),
            Some('\u{2018}' | '\u{2019}' | '\u{201c}' | '\u{201d}') => Some(Hint::TypographicQuote),
            _ => None,
        }
    }

    fn document(&mut self) -> Result<JsonValue, Fatal> {
        // A UTF-8 byte order mark may precede the text (RFC 8259 §8.1).
        if self.text.starts_with('\u{feff}') {
            self.pos = '\u{feff}'.len_utf8();
        }
        self.skip_ws();
        if self.pos >= self.bytes.len() {
            return Err(self.fatal(JsonFinding::Empty {
                span: self.span(0, 0),
            }));
        }
        let value = self.value_tree()?;
        self.skip_ws();
        if self.pos < self.bytes.len() {
            return Err(self.expected(Expected::EndOfFile));
        }
        Ok(value)
    }

    fn too_deep(&mut self, at: usize) -> Fatal {
        self.fatal(JsonFinding::TooDeep {
            span: self.span(at, at + 1),
            limit: self.options.max_depth,
        })
    }

    /// One value, containers included, without recursion: each value read
    /// at its start is handed up to the containers open around it.
    fn value_tree(&mut self) -> Result<JsonValue, Fatal> {
        let mut stack: Vec<Frame> = Vec::new();
        loop {
            if let Some(value) = self.value_start(&mut stack)? {
                if let Some(whole) = self.hand_up(&mut stack, value)? {
                    return Ok(whole);
                }
            }
        }
    }

    /// The value that starts here: a scalar, or an empty container, whole;
    /// `None` when a container opened (its frame pushed, an element next).
    fn value_start(&mut self, stack: &mut Vec<Frame>) -> Result<Option<JsonValue>, Fatal> {
        self.skip_ws();
        let start = self.pos;
        let value = match self.peek() {
            Some(open @ (b'{' | b'[')) => return self.open(stack, open, start),
            Some(b'"') => {
                let s = self.string()?;
                JsonValue {
                    span: s.span,
                    kind: JsonKind::String(s),
                }
            }
            Some(b'\'') if self.options.lenient => {
                let s = self.quoted(b'\'')?;
                JsonValue {
                    span: s.span,
                    kind: JsonKind::String(s),
                }
            }
            Some(b'-' | b'0'..=b'9') => self.number()?,
            Some(b'a'..=b'z') => self.literal()?,
            Some(b'A'..=b'Z') if self.options.lenient => self.literal()?,
            _ => return Err(self.expected(Expected::Value)),
        };
        Ok(Some(value))
    }

    /// At the `{` or `[` (`open`) at `start`: the empty container whole, or
    /// `None` with its frame pushed (and an object's first key read).
    fn open(
        &mut self,
        stack: &mut Vec<Frame>,
        open: u8,
        start: usize,
    ) -> Result<Option<JsonValue>, Fatal> {
        if stack.len() >= self.options.max_depth {
            return Err(self.too_deep(start));
        }
        self.pos += 1;
        self.skip_ws();
        let (close, empty) = if open == b'{' {
            (b'}', JsonKind::Object(Vec::new()))
        } else {
            (b']', JsonKind::Array(Vec::new()))
        };
        if self.peek() == Some(close) {
            self.pos += 1;
            return Ok(Some(JsonValue {
                kind: empty,
                span: self.span(start, self.pos),
            }));
        }
        let frame = if open == b'{' {
            Frame::Object {
                start,
                members: Vec::new(),
                key: Some(self.member_key(false)?),
            }
        } else {
            Frame::Array {
                start,
                items: Vec::new(),
            }
        };
        stack.push(frame);
        Ok(None)
    }

    /// Hand a finished value to the enclosing containers, closing as many
    /// as end here: the whole value when the outermost closes, `None` when
    /// another element follows.
    fn hand_up(
        &mut self,
        stack: &mut Vec<Frame>,
        mut done: JsonValue,
    ) -> Result<Option<JsonValue>, Fatal> {
        loop {
            let last_end = done.span.end as usize;
            let Some(top) = stack.last_mut() else {
                return Ok(Some(done));
            };
            top.add(done);
            match self.after_element(stack, last_end)? {
                After::Next => return Ok(None),
                After::Closed(value) => done = value,
            }
        }
    }

    /// After an element of the innermost container (ending at `last_end`):
    /// a `,` and another (an object's key read), or the container closed.
    fn after_element(&mut self, stack: &mut Vec<Frame>, last_end: usize) -> Result<After, Fatal> {
        let close = stack.last().map_or(b']', Frame::closer);
        self.skip_ws();
        match self.peek() {
            Some(b',') => {
                let comma = self.pos;
                self.pos += 1;
                self.skip_ws();
                if self.peek() != Some(close) {
                    return self.next_element(stack);
                }
                self.trailing_comma(comma, close)?;
            }
            Some(c) if c == close => {}
            _ => {
                return match self.recover(stack, last_end)? {
                    Recovery::Comma => self.next_element(stack),
                    Recovery::Close => Ok(After::Closed(self.close_assumed(stack, last_end)?)),
                }
            }
        }
        // At the closer.
        self.pos += 1;
        let (start, kind) = match stack.pop() {
            Some(Frame::Array { start, items }) => (start, JsonKind::Array(items)),
            Some(Frame::Object { start, members, .. }) => {
                (start, JsonKind::Object(self.dedupe(members)))
            }
            None => return Err(Fatal),
        };
        Ok(After::Closed(JsonValue {
            kind,
            span: self.span(start, self.pos),
        }))
    }

    /// Another element follows: in an object, its key, read and given to
    /// the object.
    fn next_element(&mut self, stack: &mut [Frame]) -> Result<After, Fatal> {
        if let Some(Frame::Object { key, .. }) = stack.last_mut() {
            *key = Some(self.member_key(true)?);
        }
        Ok(After::Next)
    }

    /// At `close` right after the `,` at `comma`: in lenient mode a warning
    /// (the container closes); in strict mode an error.
    fn trailing_comma(&mut self, comma: usize, close: u8) -> Result<(), Fatal> {
        let container = if close == b']' {
            Container::List
        } else {
            Container::Object
        };
        let comma = self.span(comma, comma + 1);
        if self.options.lenient {
            self.report(JsonFinding::ExtraComma {
                span: comma,
                container,
            });
            return Ok(());
        }
        let (found, span) = self.found_at(self.pos);
        Err(self.fatal(JsonFinding::TrailingComma {
            span,
            found,
            comma,
            container,
        }))
    }

    /// After an element, at a byte that is neither `,` nor the container's
    /// closer: what lenient mode assumes (strict mode: the error).
    fn recover(&mut self, stack: &[Frame], last_end: usize) -> Result<Recovery, Fatal> {
        let in_list = matches!(stack.last(), Some(Frame::Array { .. }));
        let container = if in_list {
            Container::List
        } else {
            Container::Object
        };
        let what = Expected::CommaOrCloser(container);
        if !self.options.lenient {
            return Err(self.expected(what));
        }
        match self.peek() {
            None => Ok(Recovery::Close),
            Some(c @ (b']' | b'}')) => {
                let encloses = stack.iter().rev().skip(1).any(|f| f.closer() == c);
                if encloses {
                    Ok(Recovery::Close)
                } else {
                    Err(self.expected(what))
                }
            }
            _ if (in_list && self.at_value()) || (!in_list && self.at_key()) => {
                self.report(JsonFinding::CommaAssumed {
                    span: Span::point(self.file, last_end),
                    container,
                });
                Ok(Recovery::Comma)
            }
            _ => Err(self.expected(what)),
        }
    }

    /// Lenient mode: close the containers the file never closes, right
    /// after the last element (at `last_end`), with one warning: all of
    /// them at the end of the file, else those inside the one the `]` or
    /// `}` at the current position closes.
    fn close_assumed(
        &mut self,
        stack: &mut Vec<Frame>,
        last_end: usize,
    ) -> Result<JsonValue, Fatal> {
        let found = self.peek();
        let mut opened: Vec<(Span, Container)> = Vec::new();
        let mut inner: Option<JsonValue> = None;
        loop {
            let Some(mut frame) = stack.pop() else {
                return Err(Fatal);
            };
            if let Some(v) = inner.take() {
                frame.add(v);
            }
            let (start, kind, container) = match frame {
                Frame::Array { start, items } => (start, JsonKind::Array(items), Container::List),
                Frame::Object { start, members, .. } => (
                    start,
                    JsonKind::Object(self.dedupe(members)),
                    Container::Object,
                ),
            };
            opened.push((self.span(start, start + 1), container));
            inner = Some(JsonValue {
                kind,
                span: self.span(start, last_end),
            });
            let done = match (found, stack.last()) {
                (_, None) => true,
                (Some(c), Some(f)) => f.closer() == c,
                (None, Some(_)) => false,
            };
            if done {
                break;
            }
        }
        let by = match found {
            Some(b']') => Some(Container::List),
            Some(b'}') => Some(Container::Object),
            _ => None,
        };
        self.report(JsonFinding::ClosersAssumed {
            span: Span::point(self.file, last_end),
            by,
            opened,
        });
        inner.ok_or(Fatal)
    }

    /// Lenient mode: a value can start here (after a missing `,`).
    fn at_value(&self) -> bool {
        matches!(
            self.peek(),
            Some(b'"' | b'\'' | b'{' | b'[' | b'-' | b'0'..=b'9' | b'a'..=b'z' | b'A'..=b'Z')
        )
    }

    /// Lenient mode: a key can start here.
    fn at_key(&self) -> bool {
        matches!(self.peek(), Some(b'"' | b'\'')) || self.bare_key_len() > 0
    }

    /// The length of an unquoted key at the current position: letters,
    /// digits, `_`, `$` and `-`.
    fn bare_key_len(&self) -> usize {
        self.text
            .get(self.pos..)
            .unwrap_or("")
            .chars()
            .take_while(|c| c.is_alphanumeric() || matches!(c, '_' | '$' | '-'))
            .map(char::len_utf8)
            .sum()
    }

    /// Lenient mode: an unquoted key (and the stray closing quote of a key
    /// whose opening quote is missing), with a warning.
    fn bare_key(&mut self) -> JsonString {
        let start = self.pos;
        let len = self.bare_key_len();
        let word = self.text.get(start..start + len).unwrap_or("").to_string();
        self.pos = start + len;
        let stray = match self.peek() {
            Some(q @ (b'"' | b'\'')) => {
                self.pos += 1;
                Some(char::from(q))
            }
            _ => None,
        };
        let span = self.span(start, self.pos);
        self.report(match stray {
            Some(quote) => JsonFinding::KeyQuoteAssumed {
                span,
                key: word.clone(),
                quote,
            },
            None => JsonFinding::UnquotedKey {
                span,
                key: word.clone(),
            },
        });
        JsonString {
            value: word,
            span,
            map: OffsetMap {
                content_start: u32::try_from(start).unwrap_or(u32::MAX),
                escapes: Vec::new(),
                bare_start: true,
                bare_end: stray.is_none(),
            },
        }
    }

    /// `"key" :` — after `{` or `,`.
    fn member_key(&mut self, after_comma: bool) -> Result<JsonString, Fatal> {
        self.skip_ws();
        let lenient = self.options.lenient;
        let key = match self.peek() {
            Some(b'"') => self.string()?,
            Some(b'\'') if lenient => self.quoted(b'\'')?,
            _ if lenient && self.bare_key_len() > 0 => self.bare_key(),
            _ => {
                return Err(self.expected(Expected::Key {
                    after_comma,
                    quoted: !lenient,
                }));
            }
        };
        self.skip_ws();
        if self.peek() != Some(b':') {
            return Err(self.expected(Expected::Colon {
                key: key.value.clone(),
            }));
        }
        self.pos += 1;
        Ok(key)
    }

    /// Drop repeated keys (keeping the first) and report them.
    fn dedupe(&mut self, members: Vec<(JsonString, JsonValue)>) -> Vec<(JsonString, JsonValue)> {
        let n = members.len();
        if n < 2 {
            return members;
        }
        let mut first_of: Vec<Option<usize>> = vec![None; n];
        let mut any = false;
        if n <= 16 {
            for (i, slot) in first_of.iter_mut().enumerate().skip(1) {
                let Some((ki, _)) = members.get(i) else {
                    continue;
                };
                *slot = members
                    .iter()
                    .take(i)
                    .position(|(kj, _)| kj.value == ki.value);
                any |= slot.is_some();
            }
        } else {
            let mut seen: HashMap<&str, usize> = HashMap::with_capacity(n);
            for (i, (k, _)) in members.iter().enumerate() {
                if let Some(&j) = seen.get(k.value.as_str()) {
                    if let Some(slot) = first_of.get_mut(i) {
                        *slot = Some(j);
                        any = true;
                    }
                } else {
                    seen.insert(k.value.as_str(), i);
                }
            }
        }
        if !any {
            return members;
        }
        for (i, first) in first_of.iter().enumerate() {
            let (Some(j), Some((k, _))) = (first, members.get(i)) else {
                continue;
            };
            let Some((fk, _)) = members.get(*j) else {
                continue;
            };
            self.report(JsonFinding::DuplicateKey {
                span: k.content_span(),
                key: k.value.clone(),
                first: fk.content_span(),
            });
        }
        members
            .into_iter()
            .zip(first_of)
            .filter(|(_, first)| first.is_none())
            .map(|(m, _)| m)
            .collect()
    }

    fn literal(&mut self) -> Result<JsonValue, Fatal> {
        let start = self.pos;
        let tail = self.text.get(start..).unwrap_or("");
        let len = tail
            .bytes()
            .take_while(|b| b.is_ascii_alphanumeric() || *b == b'_')
            .count();
        let word = tail.get(..len).unwrap_or("");
        let (kind, python) = match word {
            "true" => (JsonKind::Bool(true), None),
            "false" => (JsonKind::Bool(false), None),
            "null" => (JsonKind::Null, None),
            "True" if self.options.lenient => (JsonKind::Bool(true), Some(PythonWord::True)),
            "False" if self.options.lenient => (JsonKind::Bool(false), Some(PythonWord::False)),
            "None" if self.options.lenient => (JsonKind::Null, Some(PythonWord::None)),
            _ => return Err(self.expected(Expected::Value)),
        };
        if let Some(word) = python {
            self.report(JsonFinding::PythonWord {
                span: self.span(start, start + len),
                word,
            });
        }
        self.pos += len;
        Ok(JsonValue {
            kind,
            span: self.span(start, self.pos),
        })
    }

    fn digits(&mut self) -> usize {
        let from = self.pos;
        while self.peek().is_some_and(|b| b.is_ascii_digit()) {
            self.pos += 1;
        }
        self.pos - from
    }

    fn number(&mut self) -> Result<JsonValue, Fatal> {
        let start = self.pos;
        if self.peek() == Some(b'-') {
            self.pos += 1;
        }
        match self.peek() {
            Some(b'0') => {
                self.pos += 1;
                if self.peek().is_some_and(|b| b.is_ascii_digit()) {
                    let zero = self.pos - 1;
                    self.digits();
                    return Err(self.fatal(JsonFinding::LeadingZero {
                        span: self.span(zero, self.pos),
                    }));
                }
            }
            Some(b'1'..=b'9') => {
                self.digits();
            }
            _ => return Err(self.expected(Expected::DigitAfterMinus)),
        }
        if self.peek() == Some(b'.') {
            self.pos += 1;
            if self.digits() == 0 {
                return Err(self.expected(Expected::DigitAfterPoint));
            }
        }
        if let Some(b'e' | b'E') = self.peek() {
            self.pos += 1;
            if let Some(b'+' | b'-') = self.peek() {
                self.pos += 1;
            }
            if self.digits() == 0 {
                return Err(self.expected(Expected::DigitInExponent));
            }
        }
        let span = self.span(start, self.pos);
        let text = self.text.get(start..self.pos).unwrap_or("");
        let value = match text.parse::<f64>() {
            Ok(v) if v.is_finite() => v,
            _ => {
                self.report(JsonFinding::NotFinite {
                    span,
                    text: text.to_string(),
                });
                0.0
            }
        };
        Ok(JsonValue {
            kind: JsonKind::Number(value),
            span,
        })
    }

    /// A string at `"`.
    fn string(&mut self) -> Result<JsonString, Fatal> {
        self.quoted(b'"')
    }

    /// A string at `quote`: `"`, or `'` in lenient mode (with a warning).
    fn quoted(&mut self, quote: u8) -> Result<JsonString, Fatal> {
        let q = char::from(quote);
        let open = self.pos;
        self.pos += 1;
        let content_start = self.pos;
        let mut value = String::new();
        let mut escapes: Vec<Escape> = Vec::new();
        loop {
            let run = self.pos;
            while self
                .peek()
                .is_some_and(|b| b != quote && b != b'\\' && b >= 0x20)
            {
                self.pos += 1;
            }
            // The run stops at an ASCII byte or the end: char boundaries.
            value.push_str(self.text.get(run..self.pos).unwrap_or(""));
            match self.peek() {
                None => {
                    return Err(self.fatal(JsonFinding::UnterminatedString {
                        span: self.span(open, open + 1),
                        quote: q,
                    }));
                }
                Some(b) if b == quote => {
                    self.pos += 1;
                    break;
                }
                Some(b'\\') => {
                    let esc = self.pos;
                    let decoded = value.len();
                    self.escape(&mut value, quote)?;
                    escapes.push(Escape {
                        decoded: u32::try_from(decoded).unwrap_or(u32::MAX),
                        decoded_len: u32::try_from(value.len() - decoded).unwrap_or(u32::MAX),
                        source: u32::try_from(esc).unwrap_or(u32::MAX),
                        source_len: u32::try_from(self.pos - esc).unwrap_or(u32::MAX),
                    });
                }
                Some(byte) => {
                    let at = self.pos;
                    return Err(self.fatal(JsonFinding::ControlInString {
                        span: self.span(at, at + 1),
                        byte,
                        opened: self.span(open, open + 1),
                        quote: q,
                    }));
                }
            }
        }
        let span = self.span(open, self.pos);
        if quote == b'\'' {
            self.report(JsonFinding::SingleQuoted {
                span,
                value: value.clone(),
            });
        }
        Ok(JsonString {
            value,
            span,
            map: OffsetMap {
                content_start: u32::try_from(content_start).unwrap_or(u32::MAX),
                escapes,
                bare_start: false,
                bare_end: false,
            },
        })
    }

    /// An escape at `\` in a string delimited by `quote`; pushes the decoded
    /// character.
    fn escape(&mut self, value: &mut String, quote: u8) -> Result<(), Fatal> {
        let esc = self.pos;
        let c = match self.bytes.get(esc + 1) {
            Some(b'"') => '"',
            // Python's escape of `'`: the way to write it in a single-quoted
            // string, tolerated in a double-quoted one.
            Some(b'\'') if self.options.lenient => {
                if quote == b'"' {
                    self.report(JsonFinding::EscapedApostrophe {
                        span: self.span(esc, esc + 2),
                    });
                }
                '\''
            }
            Some(b'\\') => '\\',
            Some(b'/') => '/',
            Some(b'b') => '\u{8}',
            Some(b'f') => '\u{c}',
            Some(b'n') => '\n',
            Some(b'r') => '\r',
            Some(b't') => '\t',
            Some(b'u') => {
                self.pos = esc + 2;
                let hi = self.hex4(esc)?;
                let c = if (0xD800..0xDC00).contains(&hi) {
                    let lo_at = self.pos;
                    if self.bytes.get(lo_at) == Some(&b'\\')
                        && self.bytes.get(lo_at + 1) == Some(&b'u')
                    {
                        self.pos = lo_at + 2;
                        let lo = self.hex4(lo_at)?;
                        if !(0xDC00..0xE000).contains(&lo) {
                            return Err(self.bad_surrogate(esc, self.pos));
                        }
                        char::from_u32(0x10000 + ((hi - 0xD800) << 10) + (lo - 0xDC00))
                    } else {
                        return Err(self.bad_surrogate(esc, self.pos));
                    }
                } else if (0xDC00..0xE000).contains(&hi) {
                    return Err(self.bad_surrogate(esc, self.pos));
                } else {
                    char::from_u32(hi)
                };
                value.push(c.unwrap_or('\u{fffd}'));
                return Ok(());
            }
            None => {
                // `\` is the last byte: the string is not closed either.
                return Err(self.fatal(JsonFinding::EndsAfterBackslash {
                    span: self.span(esc, esc + 1),
                }));
            }
            Some(_) => {
                let ch = self
                    .text
                    .get(esc + 1..)
                    .and_then(|t| t.chars().next())
                    .unwrap_or('?');
                let end = esc + 1 + ch.len_utf8();
                return Err(self.fatal(JsonFinding::InvalidEscape {
                    span: self.span(esc, end),
                    ch,
                }));
            }
        };
        value.push(c);
        self.pos = esc + 2;
        Ok(())
    }

    /// Four hex digits at the current position (the `\u` at `esc` is
    /// already consumed).
    fn hex4(&mut self, esc: usize) -> Result<u32, Fatal> {
        let mut v = 0u32;
        for _ in 0..4 {
            let Some(d) = self.peek().and_then(|b| char::from(b).to_digit(16)) else {
                let end = match self.text.get(self.pos..).and_then(|t| t.chars().next()) {
                    Some(c) if c != '"' => self.pos + c.len_utf8(),
                    _ => self.pos,
                };
                let written = self.text.get(esc..end).unwrap_or("\\u").to_string();
                return Err(self.fatal(JsonFinding::BadUnicodeEscape {
                    span: self.span(esc, end),
                    written,
                }));
            };
            v = v * 16 + d;
            self.pos += 1;
        }
        Ok(v)
    }

    fn bad_surrogate(&mut self, start: usize, end: usize) -> Fatal {
        let written = self.text.get(start..end).unwrap_or("").to_string();
        self.fatal(JsonFinding::UnpairedSurrogate {
            span: self.span(start, end),
            written,
        })
    }
}

/// Cheap content sniffing: `"key"` followed by `:` somewhere in the text
/// (no parse; the importers use it to tell formats apart).
pub fn has_key(text: &str, key: &str) -> bool {
    let quoted = format!("\"{key}\"");
    text.match_indices(&quoted).any(|(i, _)| {
        text.get(i + quoted.len()..)
            .is_some_and(|rest| rest.trim_start().starts_with(':'))
    })
}

/// The findings of an importer about the shape of the JSON it reads
/// (E0111: a field missing, of the wrong type, an unknown layout), worded
/// the same way by every JSON importer.
pub(crate) trait ShapeFindings {
    /// Where the findings go.
    fn findings(&mut self) -> &mut Vec<Diagnostic>;

    /// What every shape finding of this format adds as help, if anything
    /// (the layouts the format accepts).
    fn shape_help(&self) -> Option<&'static str> {
        None
    }

    /// The shared shape finding `f`, with the format's layouts as help
    /// when it has none of its own.
    fn shape(&mut self, f: ShapeFinding) {
        let mut d = f.diagnostic();
        if d.help.is_none() {
            d.help = self.shape_help().map(str::to_string);
        }
        self.findings().push(d);
    }

    /// `v` as a string, or `None` with E0111 saying `what` (the entry is
    /// "a state is a string such as …"), and what `v` is instead.
    fn string_entry<'v>(&mut self, v: &'v JsonValue, what: &str) -> Option<&'v JsonString> {
        let s = v.as_string();
        if s.is_none() {
            self.shape(ShapeFinding::NotAString {
                span: v.span,
                what: what.to_string(),
                found: v.describe(),
            });
        }
        s
    }

    /// The kind of the object named `name`, the word at `range` of `s` (its
    /// last word); E0111 when that is not a name (`examples`: kinds of the
    /// format, as the help shows them).
    fn kind_of_object(
        &mut self,
        s: &JsonString,
        name: &str,
        range: Range<usize>,
        examples: &'static str,
    ) -> crate::syntax::ast::Ident {
        let kind = crate::syntax::ast::Ident {
            name: s.value.get(range.clone()).unwrap_or("").to_string(),
            span: s.source_span(range),
        };
        if !crate::import::text::is_ident(&kind.name) {
            self.shape(ShapeFinding::KindNotAName {
                span: kind.span,
                object: name.to_string(),
                kind: kind.name.clone(),
                examples,
            });
        }
        kind
    }

    /// E0111: `field` is not `expected`.
    fn wrong_type(&mut self, field: &str, v: &JsonValue, expected: &'static str) {
        self.shape(ShapeFinding::WrongType {
            span: v.span,
            field: field.to_string(),
            expected,
            found: v.describe(),
        });
    }
}

/// A JSON format an importer reads (a marker type): what its shape
/// findings add as help.
pub(crate) trait Format {
    /// The layouts the format accepts, added to every E0111 it reports.
    const SHAPE_HELP: Option<&'static str> = None;
}

/// The state every JSON importer has — the file it reads and what it found
/// — for the format `F`; an importer's own reading is an `impl` block on
/// `Reader<ItsFormat>`.
pub(crate) struct Reader<F> {
    pub(crate) file: FileId,
    pub(crate) diagnostics: Vec<Diagnostic>,
    format: std::marker::PhantomData<F>,
}

impl<F> Reader<F> {
    /// A reader of `file`, starting with the parser's `diagnostics`.
    pub(crate) fn new(file: FileId, diagnostics: Vec<Diagnostic>) -> Reader<F> {
        Reader {
            file,
            diagnostics,
            format: std::marker::PhantomData,
        }
    }
}

impl<F: Format> ShapeFindings for Reader<F> {
    fn findings(&mut self) -> &mut Vec<Diagnostic> {
        &mut self.diagnostics
    }

    fn shape_help(&self) -> Option<&'static str> {
        F::SHAPE_HELP
    }
}

/// The end of every JSON import: the tree the importer `imp` read from the
/// root (an empty file when the text is no JSON at all), with its
/// findings, sorted.
pub(crate) fn imported<I: ShapeFindings>(
    mut imp: I,
    root: Option<&JsonValue>,
    read: impl FnOnce(&mut I, &JsonValue) -> crate::syntax::ast::File,
) -> crate::syntax::Parsed {
    let file = root.map_or_else(Default::default, |r| read(&mut imp, r));
    let mut diagnostics = std::mem::take(imp.findings());
    crate::diagnostic::sort_diagnostics(&mut diagnostics);
    crate::syntax::Parsed {
        file,
        comments: Vec::new(),
        diagnostics,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codes::Code;
    use crate::diagnostic::Severity;

    fn ok(text: &str) -> JsonValue {
        let p = parse(FileId(0), text, JsonOptions::default());
        assert!(p.diagnostics.is_empty(), "{:#?}", p.diagnostics);
        p.value.unwrap()
    }

    /// The single diagnostic of a failing parse: (code, message, underlined text).
    fn err(text: &str) -> (Code, String, String) {
        let p = parse(FileId(0), text, JsonOptions::default());
        assert_eq!(p.diagnostics.len(), 1, "{:#?}", p.diagnostics);
        let d = &p.diagnostics[0];
        (d.code, d.message.clone(), text[d.span.range()].to_string())
    }

    #[test]
    fn parses_values_with_spans() {
        let text = r#" { "a": [1, -2.5e3, true, null], "b": "x" } "#;
        let v = ok(text);
        assert_eq!(
            &text[v.span.range()],
            r#"{ "a": [1, -2.5e3, true, null], "b": "x" }"#
        );
        let a = v.get("a").unwrap();
        let items = a.as_array().unwrap();
        assert_eq!(items.len(), 4);
        assert_eq!(&text[items[1].span.range()], "-2.5e3");
        assert_eq!(items[1].as_number(), Some(-2500.0));
        let (k, b) = v.member("b").unwrap();
        assert_eq!(&text[k.span.range()], "\"b\"");
        assert_eq!(&text[k.content_span().range()], "b");
        assert_eq!(b.as_str(), Some("x"));
    }

    #[test]
    fn decoded_offsets_map_back_through_escapes() {
        let text = r#""a\"b\n\u00e9\ud83d\ude00 tail""#;
        let v = ok(text);
        let s = v.as_string().unwrap();
        assert_eq!(s.value, "a\"b\né😀 tail");
        let find = |needle: &str| {
            let i = s.value.find(needle).unwrap();
            text[s.source_span(i..i + needle.len()).range()].to_string()
        };
        assert_eq!(find("tail"), "tail");
        assert_eq!(find("b"), "b");
        assert_eq!(find("\""), "\\\"");
        assert_eq!(find("é"), "\\u00e9");
        assert_eq!(find("😀"), "\\ud83d\\ude00");
        // Part of a multi-byte escape widens to the whole escape.
        let e = s.value.find('é').unwrap();
        assert_eq!(&text[s.source_span(e..e + 1).range()], "\\u00e9");
        assert_eq!(
            &text[s.source_span(0..s.value.len()).range()],
            &text[1..text.len() - 1]
        );
        assert_eq!(s.source_offset(s.value.len()), text.len() - 1);
    }

    #[test]
    fn syntax_errors_say_what_was_expected() {
        assert_eq!(
            err(r#"{"a": 1 ]"#),
            (
                Code::JsonSyntax,
                "expected `,` or `}` after an object member, found `]`".to_string(),
                "]".to_string()
            )
        );
        let (c, m, t) = err("[1, 2");
        assert_eq!((c, t.as_str()), (Code::JsonSyntax, ""));
        assert_eq!(
            m,
            "expected `,` or `]` after a list element, found the end of the file"
        );
        let (c, m, t) = err("{\"a\" 1}");
        assert_eq!((c, t.as_str()), (Code::JsonSyntax, "1"));
        assert_eq!(m, "expected `:` after the key \"a\", found `1`");
        let (_, m, t) = err("[1] x");
        assert_eq!(t, "x");
        assert!(m.contains("end of the file after the JSON value"), "{m}");
        let (_, m, t) = err("[True]");
        assert_eq!(t, "True");
        assert!(m.starts_with("expected a value"), "{m}");
        let (_, _, t) = err("[1,]");
        assert_eq!(t, "]");
        let (_, m, t) = err("[01]");
        assert_eq!(
            (m.as_str(), t.as_str()),
            ("numbers in JSON have no leading zeros", "01")
        );
        let (_, _, t) = err("[1.]");
        assert_eq!(t, "]");
    }

    #[test]
    fn string_errors_are_exact() {
        let (c, m, t) = err("[\"abc");
        assert_eq!((c, t.as_str()), (Code::JsonSyntax, "\""));
        assert!(m.starts_with("unterminated string"), "{m}");
        let (_, m, t) = err("[\"a\\qb\"]");
        assert_eq!(
            (m.as_str(), t.as_str()),
            ("invalid escape `\\q` in a string", "\\q")
        );
        let (_, _, t) = err("[\"a\\u12G4\"]");
        assert_eq!(t, "\\u12G");
        let (_, m, t) = err("[\"a\nb\"]");
        assert_eq!(
            (m.as_str(), t.as_str()),
            ("a line break inside a string", "\n")
        );
        let (_, m, t) = err("[\"\\ud800x\"]");
        assert!(m.contains("unpaired"), "{m}");
        assert_eq!(t, "\\ud800");
    }

    #[test]
    fn empty_input_and_depth() {
        assert_eq!(err(" \n\t").0, Code::EmptyInput);
        assert_eq!(err("").0, Code::EmptyInput);
        let deep = format!("{}{}", "[".repeat(10_000), "]".repeat(10_000));
        let p = parse(FileId(0), &deep, JsonOptions::default());
        assert_eq!(p.diagnostics.len(), 1);
        assert_eq!(p.diagnostics[0].code, Code::TooDeep);
        assert_eq!(p.diagnostics[0].span.start as usize, MAX_DEPTH);
        let fine = format!("{}{}", "[".repeat(MAX_DEPTH), "]".repeat(MAX_DEPTH));
        ok(&fine);
        let objs = format!("{}1{}", "{\"a\":".repeat(200), "}".repeat(200));
        assert_eq!(err(&objs).0, Code::TooDeep);
    }

    #[test]
    fn duplicate_keys_keep_the_first() {
        let text = r#"{"a": 1, "b": 2, "a": 3}"#;
        let p = parse(FileId(0), text, JsonOptions::default());
        assert_eq!(p.diagnostics.len(), 1);
        let d = &p.diagnostics[0];
        assert_eq!(d.code, Code::Duplicate);
        assert_eq!(d.span.start, 18);
        assert_eq!(&text[d.labels[0].span.range()], "a");
        let v = p.value.unwrap();
        assert_eq!(v.as_object().unwrap().len(), 2);
        assert_eq!(v.get("a").unwrap().as_number(), Some(1.0));
        // The hashed path for big objects.
        let many: Vec<String> = (0..40).map(|i| format!("\"k{}\": {i}", i % 30)).collect();
        let text = format!("{{{}}}", many.join(","));
        let p = parse(FileId(0), &text, JsonOptions::default());
        assert_eq!(p.diagnostics.len(), 10);
        assert_eq!(p.value.unwrap().as_object().unwrap().len(), 30);
    }

    #[test]
    fn lenient_mode_accepts_trailing_commas_with_a_warning() {
        let text = "{\"a\": [1, 2,], }";
        let p = parse(
            FileId(0),
            text,
            JsonOptions {
                lenient: true,
                ..JsonOptions::default()
            },
        );
        assert_eq!(p.diagnostics.len(), 2);
        assert!(p
            .diagnostics
            .iter()
            .all(|d| d.severity == Severity::Warning));
        assert_eq!(&text[p.diagnostics[0].span.range()], ",");
        let v = p.value.unwrap();
        assert_eq!(v.get("a").unwrap().as_array().unwrap().len(), 2);
        assert_eq!(err(text).0, Code::JsonSyntax);
    }

    fn lenient(text: &str) -> JsonParsed {
        parse(
            FileId(0),
            text,
            JsonOptions {
                lenient: true,
                ..JsonOptions::default()
            },
        )
    }

    /// Lenient mode reads `text` with only warnings: (message, underlined
    /// text) of each, and the tree. Strict mode rejects it.
    fn tolerated(text: &str) -> (Vec<(String, String)>, JsonValue) {
        let p = lenient(text);
        assert!(
            p.diagnostics
                .iter()
                .all(|d| d.severity == Severity::Warning && d.code == Code::Normalised),
            "{:#?}",
            p.diagnostics
        );
        let strict = parse(FileId(0), text, JsonOptions::default());
        assert!(strict.value.is_none(), "strict mode accepts {text}");
        let w = p
            .diagnostics
            .iter()
            .map(|d| (d.message.clone(), text[d.span.range()].to_string()))
            .collect();
        (w, p.value.unwrap())
    }

    #[test]
    fn lenient_mode_reads_keys_without_quotes() {
        let (w, v) = tolerated("{a_b-1: 1, task\": 2, 'c': 3}");
        assert_eq!(
            w,
            [
                (
                    "unquoted key `a_b-1` read as a string".into(),
                    "a_b-1".into()
                ),
                (
                    "key `task\"` has no opening `\"`: read as the string \"task\"".into(),
                    "task\"".into()
                ),
                (
                    "single-quoted string `'c'` read as a string".into(),
                    "'c'".into()
                ),
            ]
        );
        let text = "{a_b-1: 1, task\": 2, 'c': 3}";
        let keys: Vec<(&str, &str, &str)> = v
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, _)| {
                (
                    k.value.as_str(),
                    &text[k.span.range()],
                    &text[k.content_span().range()],
                )
            })
            .collect();
        assert_eq!(
            keys,
            [
                ("a_b-1", "a_b-1", "a_b-1"),
                ("task", "task\"", "task"),
                ("c", "'c'", "c")
            ]
        );
        let (k, _) = &v.as_object().unwrap()[0];
        assert_eq!(&text[k.source_span(2..3).range()], "b");
    }

    #[test]
    fn lenient_mode_reads_single_quotes_comments_and_python() {
        let text = "[ 'it\\'s \"x\"', \"can\\'t\" /* c */, True, # c\n None, False // c\n]";
        let (w, v) = tolerated(text);
        let messages: Vec<&str> = w.iter().map(|(m, _)| m.as_str()).collect();
        assert_eq!(
            messages,
            [
                "single-quoted string `'it's \"x\"'` read as a string",
                "`\\'` is not a JSON escape: read as `'`",
                "`/* */` comment ignored: JSON has no comments",
                "Python's `True` read as `true`",
                "`#` comment ignored: JSON has no comments",
                "Python's `None` read as `null`",
                "Python's `False` read as `false`",
                "`//` comment ignored: JSON has no comments",
            ]
        );
        let items = v.as_array().unwrap();
        assert_eq!(items[0].as_str(), Some("it's \"x\""));
        assert_eq!(items[1].as_str(), Some("can't"));
        let s = items[0].as_string().unwrap();
        assert_eq!(&text[s.source_span(0..4).range()], "it\\'s");
        assert_eq!(&text[s.content_span().range()], "it\\'s \"x\"");
        assert_eq!(items[2].kind, JsonKind::Bool(true));
        assert!(items[3].is_null());
        // Unterminated forms stay errors, said as such.
        let p = lenient("[1 /* x");
        assert_eq!(p.diagnostics.len(), 1);
        assert_eq!(
            p.diagnostics[0].message,
            "unterminated comment: the file ends before its closing `*/`"
        );
        let p = lenient("['abc");
        assert_eq!(
            p.diagnostics[0].message,
            "unterminated string: the file ends before its closing `'`"
        );
        assert_eq!(err("['a']").0, Code::JsonSyntax);
        assert_eq!(err("[\"\\'\"]").2, "\\'");
    }

    #[test]
    fn lenient_mode_assumes_missing_commas_and_closers() {
        let text = "{\"a\": [1 2 {\"b\": 3 \"c\": 4}] \"d\": [5, [6}";
        let (w, v) = tolerated(text);
        let at: Vec<(String, usize)> = w
            .iter()
            .zip(lenient(text).diagnostics)
            .map(|((m, _), d)| (m.clone(), d.span.start as usize))
            .collect();
        assert_eq!(
            at,
            [
                ("missing `,` between list elements: one is assumed".into(), 8),
                ("missing `,` between list elements: one is assumed".into(), 10),
                ("missing `,` between object members: one is assumed".into(), 18),
                ("missing `,` between object members: one is assumed".into(), 27),
                (
                    "`}` closes an enclosing container while 2 lists inside it are still open: `]]` assumed".into(),
                    39
                ),
            ]
        );
        let d = v.get("d").unwrap();
        assert_eq!(&text[d.span.range()], "[5, [6");
        assert_eq!(v.get("a").unwrap().as_array().unwrap().len(), 3);
        assert_eq!(&text[v.span.range()], text);
        let (w, v) = tolerated("[1, [2, {\"a\": 3 ");
        assert_eq!(
            w,
            [(
                "the file ends before 2 lists and an object are closed: `}]]` assumed".to_string(),
                String::new()
            )]
        );
        assert_eq!(v.as_array().unwrap().len(), 2);
        // Not after a comma, not without a value, not a closer nobody opened.
        for bad in [
            "[1,",
            "{\"a\":",
            "{\"a\"",
            "[1}",
            "{\"a\": 1]",
            "[x]",
            "{\"a\": 1 2}",
        ] {
            let p = lenient(bad);
            assert!(p.value.is_none(), "{bad}");
            assert!(p.diagnostics.iter().any(|d| d.is_error()), "{bad}");
        }
    }

    #[test]
    fn large_input_is_fast_enough() {
        let item = r#"{"name": "blue hexagonalprism", "pos": {"x": -0.17770652, "y": 0.63, "z": 0.03}, "tags": ["a\nb", true, null]},"#;
        let mut text = String::from("[");
        while text.len() < 2_000_000 {
            text.push_str(item);
        }
        text.push_str("null]");
        let t = std::time::Instant::now();
        let v = ok(&text);
        assert!(v.as_array().unwrap().len() > 10_000);
        // Generous: debug builds are slow; release does 10 MB in well under a second.
        assert!(t.elapsed().as_secs() < 10);
    }
}
