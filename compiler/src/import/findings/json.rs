//! What the JSON parser finds (E0110: text that is no JSON; W0101: a
//! deviation read leniently; E0103, E0104, E0105 and E0206: an empty file,
//! nesting too deep, a number that is not finite, a repeated key), as data,
//! and the one place it is worded.

use crate::codes::Code;
use crate::diagnostic::{Diagnostic, Severity};
use crate::import::text::short;
use crate::source::Span;

/// What the parser finds.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum JsonFinding {
    /// W0101: a comment read as whitespace.
    Comment {
        /// The comment.
        span: Span,
        /// How it is written.
        style: CommentStyle,
    },
    /// W0101: a comma before the closer of its container, ignored.
    ExtraComma {
        /// The comma.
        span: Span,
        /// The container it stands in.
        container: Container,
    },
    /// W0101: a missing `,` between two elements, assumed.
    CommaAssumed {
        /// Empty, right after the first element.
        span: Span,
        /// The container the elements are in.
        container: Container,
    },
    /// W0101: containers never closed, closed right after their last
    /// element.
    ClosersAssumed {
        /// Empty, right after the last element.
        span: Span,
        /// The enclosing container whose closer stands there, or `None` at
        /// the end of the file.
        by: Option<Container>,
        /// The containers closed, innermost first, each with its opening
        /// bracket.
        opened: Vec<(Span, Container)>,
    },
    /// W0101: a key written without its opening quote.
    KeyQuoteAssumed {
        /// The key and its closing quote.
        span: Span,
        /// The key.
        key: String,
        /// The closing quote as written.
        quote: char,
    },
    /// W0101: a key written without quotes.
    UnquotedKey {
        /// The key.
        span: Span,
        /// Its text.
        key: String,
    },
    /// W0101: Python's `True`, `False` or `None`.
    PythonWord {
        /// The word.
        span: Span,
        /// Which it is.
        word: PythonWord,
    },
    /// W0101: a string in single quotes.
    SingleQuoted {
        /// The string, quotes included.
        span: Span,
        /// Its decoded text.
        value: String,
    },
    /// W0101: `\'` in a double-quoted string.
    EscapedApostrophe {
        /// The escape.
        span: Span,
    },
    /// E0110: a `/*` comment that is never closed.
    UnterminatedComment {
        /// The `/*`.
        span: Span,
    },
    /// E0110: something else than what JSON allows at a place.
    Expected {
        /// What stands there.
        span: Span,
        /// What must stand there.
        expected: Expected,
        /// What stands there instead.
        found: Found,
        /// What the text looks like, when it is common non-JSON.
        hint: Option<Hint>,
    },
    /// E0110: a comma before the closer of its container (strict mode).
    TrailingComma {
        /// The closer.
        span: Span,
        /// What stands there (the closer).
        found: Found,
        /// The comma.
        comma: Span,
        /// The container.
        container: Container,
    },
    /// E0110: a number with a leading zero.
    LeadingZero {
        /// The zero and the digits after it.
        span: Span,
    },
    /// E0110: a string that never ends.
    UnterminatedString {
        /// Its opening quote.
        span: Span,
        /// The quote.
        quote: char,
    },
    /// E0110: a string that ends with the file after a `\`.
    EndsAfterBackslash {
        /// The `\`.
        span: Span,
    },
    /// E0110: a control character inside a string.
    ControlInString {
        /// The character.
        span: Span,
        /// Its byte.
        byte: u8,
        /// The string's opening quote.
        opened: Span,
        /// The quote.
        quote: char,
    },
    /// E0110: an escape JSON does not know.
    InvalidEscape {
        /// The escape.
        span: Span,
        /// The character after the `\`.
        ch: char,
    },
    /// E0110: a `\u` without four hex digits.
    BadUnicodeEscape {
        /// The escape, up to the first byte that is no hex digit.
        span: Span,
        /// The escape as written.
        written: String,
    },
    /// E0110: a `\u` escape of half a UTF-16 surrogate pair.
    UnpairedSurrogate {
        /// The escape (or escapes).
        span: Span,
        /// As written.
        written: String,
    },
    /// E0103: a file with no JSON value.
    Empty {
        /// The start of the file.
        span: Span,
    },
    /// E0104: nesting deeper than the limit.
    TooDeep {
        /// The bracket that crosses the limit.
        span: Span,
        /// The limit.
        limit: usize,
    },
    /// E0206: a key given twice in one object.
    DuplicateKey {
        /// The second key's text.
        span: Span,
        /// The key.
        key: String,
        /// The first key's text.
        first: Span,
    },
    /// E0105: a number too large to be finite.
    NotFinite {
        /// The number.
        span: Span,
        /// As written.
        text: String,
    },
}

/// How a comment is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum CommentStyle {
    /// `# …`.
    Hash,
    /// `// …`.
    Slashes,
    /// `/* … */`.
    Block,
}

/// A list or an object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Container {
    /// `[…]`.
    List,
    /// `{…}`.
    Object,
}

impl Container {
    /// The byte that closes it.
    pub(crate) fn closer(self) -> char {
        match self {
            Container::List => ']',
            Container::Object => '}',
        }
    }

    fn name(self) -> &'static str {
        match self {
            Container::List => "list",
            Container::Object => "object",
        }
    }
}

/// Python's words for JSON's literals.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PythonWord {
    /// `True`.
    True,
    /// `False`.
    False,
    /// `None`.
    None,
}

impl PythonWord {
    fn python(self) -> &'static str {
        match self {
            PythonWord::True => "True",
            PythonWord::False => "False",
            PythonWord::None => "None",
        }
    }

    fn json(self) -> &'static str {
        match self {
            PythonWord::True => "true",
            PythonWord::False => "false",
            PythonWord::None => "null",
        }
    }
}

/// What must stand where the parser stopped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Expected {
    /// Any value.
    Value,
    /// Nothing more after the document's value.
    EndOfFile,
    /// A digit after `-`.
    DigitAfterMinus,
    /// A digit after the decimal point.
    DigitAfterPoint,
    /// A digit in the exponent.
    DigitInExponent,
    /// A `,` or the closer, after an element of the container.
    CommaOrCloser(Container),
    /// A key, after `{` or after `,`; `quoted` in strict mode.
    Key {
        /// After `,` (else after `{`, where `}` may stand too).
        after_comma: bool,
        /// Strict mode: only a quoted key.
        quoted: bool,
    },
    /// A `:` after the key.
    Colon {
        /// The key.
        key: String,
    },
}

impl Expected {
    fn words(&self) -> String {
        match self {
            Expected::Value => VALUE_WORDS.to_string(),
            Expected::EndOfFile => "the end of the file after the JSON value".to_string(),
            Expected::DigitAfterMinus => "a digit after `-`".to_string(),
            Expected::DigitAfterPoint => "a digit after the decimal point".to_string(),
            Expected::DigitInExponent => "a digit in the exponent".to_string(),
            Expected::CommaOrCloser(Container::List) => {
                "`,` or `]` after a list element".to_string()
            }
            Expected::CommaOrCloser(Container::Object) => {
                "`,` or `}` after an object member".to_string()
            }
            Expected::Key {
                after_comma,
                quoted,
            } => match (after_comma, quoted) {
                (true, true) => "a quoted key after `,`",
                (false, true) => "a quoted key or `}`",
                (true, false) => "a key after `,`",
                (false, false) => "a key or `}`",
            }
            .to_string(),
            Expected::Colon { key } => format!("`:` after the key \"{}\"", short(key)),
        }
    }
}

/// What stands where the parser stopped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Found {
    /// Nothing: the file ends.
    EndOfFile,
    /// A word (its first 24 characters).
    Word(String),
    /// A line break.
    EndOfLine,
    /// A backtick.
    Backtick,
    /// Any other character.
    Char(char),
}

impl Found {
    fn words(&self) -> String {
        match self {
            Found::EndOfFile => "the end of the file".to_string(),
            Found::Word(w) => format!("`{w}`"),
            Found::EndOfLine => "the end of the line".to_string(),
            Found::Backtick => "a backtick".to_string(),
            Found::Char(c) => format!("`{c}`"),
        }
    }
}

/// Common non-JSON the parser recognises where it stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Hint {
    /// `True`, `NULL`, …: a literal not in lowercase.
    Lowercase,
    /// `NaN` or `Infinity`.
    NotFinite,
    /// A `'`.
    SingleQuote,
    /// A `/` or `#`: a comment.
    Comment,
    /// A typographic quote.
    TypographicQuote,
}

impl Hint {
    fn help(self) -> &'static str {
        match self {
            Hint::Lowercase => "JSON writes `true`, `false` and `null` in lowercase",
            Hint::NotFinite => "JSON numbers are finite; there is no `NaN` or `Infinity`",
            Hint::SingleQuote => "JSON strings use double quotes: \"green cuboid\"",
            Hint::Comment => "JSON has no comments",
            Hint::TypographicQuote => {
                "this is a typographic quote; JSON strings use straight double quotes"
            }
        }
    }
}

const VALUE_WORDS: &str =
    "a value (an object, a list, a string, a number, `true`, `false` or `null`)";

/// The escapes JSON knows, as the help of an invalid one says them.
const ESCAPES: &str = "JSON strings know `\\\"`, `\\\\`, `\\/`, `\\b`, `\\f`, `\\n`, `\\r`, `\\t` and `\\uXXXX`; write a backslash as `\\\\`";

/// A tolerated deviation: a warning, whose help says how to write it.
fn tolerated(span: Span, message: String, label: &str, fix: &str) -> Diagnostic {
    let mut d = Diagnostic::new(Code::Normalised, span, message)
        .with_label(label.to_string())
        .with_help(format!(
            "accepted because the file is read leniently; {fix}"
        ));
    d.severity = Severity::Warning;
    d
}

/// The containers of a [`JsonFinding::ClosersAssumed`], in words: "this
/// list", "2 lists and an object".
fn containers(opened: &[(Span, Container)]) -> String {
    match opened {
        [(_, c)] => format!("this {}", c.name()),
        many => {
            let count = |w: Container| many.iter().filter(|(_, k)| *k == w).count();
            let mut parts = Vec::new();
            for (n, one, several) in [
                (count(Container::List), "a list", "lists"),
                (count(Container::Object), "an object", "objects"),
            ] {
                match n {
                    0 => {}
                    1 => parts.push(one.to_string()),
                    n => parts.push(format!("{n} {several}")),
                }
            }
            parts.join(" and ")
        }
    }
}

impl JsonFinding {
    /// Its code.
    pub(crate) fn code(&self) -> Code {
        match self {
            JsonFinding::Comment { .. }
            | JsonFinding::ExtraComma { .. }
            | JsonFinding::CommaAssumed { .. }
            | JsonFinding::ClosersAssumed { .. }
            | JsonFinding::KeyQuoteAssumed { .. }
            | JsonFinding::UnquotedKey { .. }
            | JsonFinding::PythonWord { .. }
            | JsonFinding::SingleQuoted { .. }
            | JsonFinding::EscapedApostrophe { .. } => Code::Normalised,
            JsonFinding::UnterminatedComment { .. }
            | JsonFinding::Expected { .. }
            | JsonFinding::TrailingComma { .. }
            | JsonFinding::LeadingZero { .. }
            | JsonFinding::UnterminatedString { .. }
            | JsonFinding::EndsAfterBackslash { .. }
            | JsonFinding::ControlInString { .. }
            | JsonFinding::InvalidEscape { .. }
            | JsonFinding::BadUnicodeEscape { .. }
            | JsonFinding::UnpairedSurrogate { .. } => Code::JsonSyntax,
            JsonFinding::Empty { .. } => Code::EmptyInput,
            JsonFinding::TooDeep { .. } => Code::TooDeep,
            JsonFinding::DuplicateKey { .. } => Code::Duplicate,
            JsonFinding::NotFinite { .. } => Code::BadLiteral,
        }
    }

    /// The finding, worded: one arm per finding.
    pub(crate) fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        match self {
            JsonFinding::Comment { span, style } => {
                let what = match style {
                    CommentStyle::Hash => "`#`",
                    CommentStyle::Slashes => "`//`",
                    CommentStyle::Block => "`/* */`",
                };
                tolerated(
                    span,
                    format!("{what} comment ignored: JSON has no comments"),
                    "ignored",
                    "remove the comment",
                )
            }
            JsonFinding::ExtraComma { span, container } => tolerated(
                span,
                format!("trailing comma before `{}`", container.closer()),
                "JSON does not allow this comma",
                "remove the comma",
            ),
            JsonFinding::CommaAssumed { span, container } => {
                let between = match container {
                    Container::List => "list elements",
                    Container::Object => "object members",
                };
                tolerated(
                    span,
                    format!("missing `,` between {between}: one is assumed"),
                    "`,` assumed here",
                    "write the comma",
                )
            }
            JsonFinding::ClosersAssumed { span, by, opened } => {
                let closers: String = opened.iter().map(|(_, c)| c.closer()).collect();
                let what = containers(&opened);
                let is = if opened.len() == 1 { "is" } else { "are" };
                let message = match by {
                    None => {
                        format!("the file ends before {what} {is} closed: `{closers}` assumed")
                    }
                    Some(c) => format!(
                        "`{}` closes an enclosing container while {what} inside it {is} still open: `{closers}` assumed",
                        c.closer()
                    ),
                };
                let mut d = Diagnostic::new(code, span, message)
                    .with_label(format!("`{closers}` assumed here"))
                    .with_help(format!(
                        "accepted because the file is read leniently; close with `{closers}`"
                    ));
                for (start, c) in opened {
                    d = d.with_secondary(start, format!("this {} is never closed", c.name()));
                }
                d.severity = Severity::Warning;
                d
            }
            JsonFinding::KeyQuoteAssumed { span, key, quote } => {
                let shown = short(&key);
                tolerated(
                    span,
                    format!(
                        "key `{shown}{quote}` has no opening `{quote}`: read as the string \"{shown}\""
                    ),
                    &format!("`{quote}` assumed before `{shown}`"),
                    "quote the key on both sides",
                )
            }
            JsonFinding::UnquotedKey { span, key } => {
                let shown = short(&key);
                tolerated(
                    span,
                    format!("unquoted key `{shown}` read as a string"),
                    &format!("read as \"{shown}\""),
                    "quote the key",
                )
            }
            JsonFinding::PythonWord { span, word } => {
                let json = word.json();
                tolerated(
                    span,
                    format!("Python's `{}` read as `{json}`", word.python()),
                    &format!("JSON writes `{json}`"),
                    &format!("write `{json}`"),
                )
            }
            JsonFinding::SingleQuoted { span, value } => tolerated(
                span,
                format!(
                    "single-quoted string `'{}'` read as a string",
                    short(&value)
                ),
                "JSON strings use double quotes",
                "write the string in double quotes",
            ),
            JsonFinding::EscapedApostrophe { span } => tolerated(
                span,
                "`\\'` is not a JSON escape: read as `'`".to_string(),
                "read as `'`",
                "write `'` without the backslash",
            ),
            JsonFinding::UnterminatedComment { span } => Diagnostic::new(
                code,
                span,
                "unterminated comment: the file ends before its closing `*/`",
            )
            .with_label("this comment is never closed"),
            JsonFinding::Expected {
                span,
                expected,
                found,
                hint,
            } => {
                let what = expected.words();
                let d = Diagnostic::new(
                    code,
                    span,
                    format!("expected {what}, found {}", found.words()),
                )
                .with_label(format!("expected {what}"));
                match hint {
                    Some(h) => d.with_help(h.help()),
                    None => d,
                }
            }
            JsonFinding::TrailingComma {
                span,
                found,
                comma,
                container,
            } => {
                let what = match container {
                    Container::List => "a list element after `,`",
                    Container::Object => "an object member after `,`",
                };
                Diagnostic::new(
                    code,
                    span,
                    format!("expected {what}, found {}", found.words()),
                )
                .with_label(format!("expected {what}"))
                .with_secondary(comma, "this comma")
                .with_help(format!(
                    "JSON does not allow a comma before `{}`; remove it",
                    container.closer()
                ))
            }
            JsonFinding::LeadingZero { span } => {
                Diagnostic::new(code, span, "numbers in JSON have no leading zeros")
                    .with_label("leading zero")
            }
            JsonFinding::UnterminatedString { span, quote } => Diagnostic::new(
                code,
                span,
                format!("unterminated string: the file ends before its closing `{quote}`"),
            )
            .with_label("this string is never closed"),
            JsonFinding::EndsAfterBackslash { span } => {
                Diagnostic::new(code, span, "unterminated string: the file ends after `\\`")
                    .with_label("the string is never closed")
            }
            JsonFinding::ControlInString {
                span,
                byte,
                opened,
                quote,
            } => {
                let name = match byte {
                    b'\n' => "a line break".to_string(),
                    b'\t' => "a tab".to_string(),
                    b'\r' => "a carriage return".to_string(),
                    c => format!("the control character U+{c:04X}"),
                };
                let esc = match byte {
                    b'\n' => "\\n".to_string(),
                    b'\t' => "\\t".to_string(),
                    b'\r' => "\\r".to_string(),
                    c => format!("\\u{c:04x}"),
                };
                Diagnostic::new(code, span, format!("{name} inside a string"))
                    .with_label("not allowed in a JSON string")
                    .with_secondary(opened, "the string starts here")
                    .with_help(format!(
                        "write it as `{esc}`, or close the string with `{quote}` if it was meant to end"
                    ))
            }
            JsonFinding::InvalidEscape { span, ch } => {
                let shown = if ch.is_control() {
                    format!("U+{:04X}", u32::from(ch))
                } else {
                    ch.to_string()
                };
                Diagnostic::new(
                    code,
                    span,
                    format!("invalid escape `\\{shown}` in a string"),
                )
                .with_label("unknown escape")
                .with_help(ESCAPES)
            }
            JsonFinding::BadUnicodeEscape { span, written } => Diagnostic::new(
                code,
                span,
                format!("invalid escape `{written}`: `\\u` takes four hex digits"),
            )
            .with_label("expected four hex digits after `\\u`"),
            JsonFinding::UnpairedSurrogate { span, written } => Diagnostic::new(
                code,
                span,
                format!("invalid escape `{written}`: an unpaired UTF-16 surrogate"),
            )
            .with_label("not a character")
            .with_help("a character outside the BMP is written as a pair such as `\\ud83d\\ude00`"),
            JsonFinding::Empty { span } => {
                Diagnostic::new(code, span, "the file contains no JSON value")
                    .with_help("a task file is a JSON object: `{ \"object_list\": [...], ... }`")
            }
            JsonFinding::TooDeep { span, limit } => Diagnostic::new(
                code,
                span,
                format!("JSON values nested more than {limit} levels deep"),
            )
            .with_label("the limit is crossed here")
            .with_help(
                "no task file needs this much nesting; the file is probably generated wrongly",
            ),
            JsonFinding::DuplicateKey { span, key, first } => Diagnostic::new(
                code,
                span,
                format!("the key \"{}\" appears twice in this object", short(&key)),
            )
            .with_label("repeated here; this member is ignored")
            .with_secondary(first, "first used here"),
            JsonFinding::NotFinite { span, text } => Diagnostic::new(
                code,
                span,
                format!("`{}` is not a finite number", short(&text)),
            )
            .with_label("too large"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::FileId;

    fn at(start: usize, end: usize) -> Span {
        Span::new(FileId(0), start, end)
    }

    #[test]
    fn closers_assumed_name_every_container_and_point_at_its_bracket() {
        let d = JsonFinding::ClosersAssumed {
            span: Span::point(FileId(0), 9),
            by: Some(Container::List),
            opened: vec![(at(5, 6), Container::Object), (at(3, 4), Container::Object)],
        }
        .diagnostic();
        assert_eq!(d.severity, Severity::Warning);
        assert_eq!(
            d.message,
            "`]` closes an enclosing container while 2 objects inside it are still open: `}}` assumed"
        );
        assert_eq!(d.primary_label.as_deref(), Some("`}}` assumed here"));
        assert_eq!(
            d.help.as_deref(),
            Some("accepted because the file is read leniently; close with `}}`")
        );
        let labels: Vec<(u32, &str)> = d
            .labels
            .iter()
            .map(|l| (l.span.start, l.message.as_str()))
            .collect();
        assert_eq!(
            labels,
            [
                (5, "this object is never closed"),
                (3, "this object is never closed")
            ]
        );
    }

    #[test]
    fn control_characters_and_hints_are_worded() {
        let d = JsonFinding::ControlInString {
            span: at(3, 4),
            byte: 0x01,
            opened: at(1, 2),
            quote: '\'',
        }
        .diagnostic();
        assert_eq!(d.code, Code::JsonSyntax);
        assert_eq!(d.message, "the control character U+0001 inside a string");
        assert_eq!(
            d.help.as_deref(),
            Some("write it as `\\u0001`, or close the string with `'` if it was meant to end")
        );
        let d = JsonFinding::Expected {
            span: at(1, 2),
            expected: Expected::Key {
                after_comma: false,
                quoted: false,
            },
            found: Found::Char('\u{201c}'),
            hint: Some(Hint::TypographicQuote),
        }
        .diagnostic();
        assert_eq!(d.message, "expected a key or `}`, found `\u{201c}`");
        assert_eq!(
            d.help.as_deref(),
            Some("this is a typographic quote; JSON strings use straight double quotes")
        );
        let d = JsonFinding::InvalidEscape {
            span: at(1, 3),
            ch: '\u{7f}',
        }
        .diagnostic();
        assert_eq!(d.message, "invalid escape `\\U+007F` in a string");
    }
}
