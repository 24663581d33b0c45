//! What the parser finds — where the grammar stops (what it expected,
//! which `errors.rs` reads from pest's error in the words of
//! `errors::describe`, and what stands there), literals it cannot read,
//! input too deep or too long to take, and an empty file — as data, worded
//! here.

use crate::codes::Code;
use crate::diagnostic::{or_list, Diagnostic};
use crate::source::Span;
use crate::MAX_NESTING;

/// What the parser finds.
#[derive(Debug, Clone, PartialEq)]
pub enum SyntaxFinding {
    /// E0101: the grammar stops here.
    Expected {
        /// What stands there (one character, or none at the end of a
        /// line or of the file).
        span: Span,
        /// What could stand there, in words, sorted: at most six.
        expected: Vec<String>,
        /// What stands there instead.
        found: Found,
    },
    /// E0105: an escape a grasp string does not know.
    UnknownEscape {
        /// The escape.
        span: Span,
        /// The character after the backslash.
        escape: char,
    },
    /// E0105: a number that is not finite.
    NotFinite {
        /// The number.
        span: Span,
        /// As written.
        text: String,
    },
    /// E0105: a step number beyond what a step may have.
    StepNumberTooLarge {
        /// The number.
        span: Span,
        /// As written.
        text: String,
    },
    /// E0104: brackets or prefix operators nested beyond `MAX_NESTING`.
    TooDeep {
        /// Where the limit is crossed.
        span: Span,
        /// What nests.
        what: Nesting,
    },
    /// E0104: more operands in one expression than the parser takes.
    TooManyOperands {
        /// The operand past the limit.
        span: Span,
        /// The limit.
        limit: usize,
    },
    /// E0103: a file without a program.
    Empty {
        /// Its start.
        span: Span,
    },
    /// E0102: a file that is not UTF-8: its first bad bytes.
    InvalidUtf8 {
        /// The bad bytes.
        span: Span,
        /// Their values.
        bad: Vec<u8>,
        /// Their offset in the file.
        at: usize,
        /// Whether the file ends before the character they start is
        /// complete.
        truncated: bool,
    },
}

/// What stands where the grammar stops, for "found …".
#[derive(Debug, Clone, PartialEq)]
pub enum Found {
    /// The end of the file.
    EndOfFile,
    /// The end of a line.
    EndOfLine,
    /// A word (letters, digits, `_` and `.`).
    Word(String),
    /// A typographic quote (the help then shows straight ones).
    TypographicQuote(char),
    /// Any other character.
    Char(char),
}

impl std::fmt::Display for Found {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Found::EndOfFile => f.write_str("the end of the file"),
            Found::EndOfLine => f.write_str("the end of the line"),
            Found::Word(w) => write!(f, "`{w}`"),
            Found::TypographicQuote(c) => write!(f, "the typographic quote `{c}`"),
            Found::Char(c) => write!(f, "`{c}`"),
        }
    }
}

/// What nests too deeply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Nesting {
    /// Brackets of any kind.
    Brackets,
    /// `not` and `-`.
    PrefixOperators,
}

impl SyntaxFinding {
    /// The finding's code.
    pub fn code(&self) -> Code {
        match self {
            SyntaxFinding::Expected { .. } => Code::Syntax,
            SyntaxFinding::UnknownEscape { .. }
            | SyntaxFinding::NotFinite { .. }
            | SyntaxFinding::StepNumberTooLarge { .. } => Code::BadLiteral,
            SyntaxFinding::TooDeep { .. } | SyntaxFinding::TooManyOperands { .. } => Code::TooDeep,
            SyntaxFinding::Empty { .. } => Code::EmptyInput,
            SyntaxFinding::InvalidUtf8 { .. } => Code::InvalidUtf8,
        }
    }

    /// The finding in words.
    pub fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        match self {
            SyntaxFinding::Expected {
                span,
                expected,
                found,
            } => {
                let (message, label) = if expected.is_empty() {
                    (format!("unexpected {found}"), "not valid here".to_string())
                } else {
                    let list = or_list(&expected);
                    (
                        format!("expected {list}, found {found}"),
                        format!("expected {list}"),
                    )
                };
                let d = Diagnostic::new(code, span, message).with_label(label);
                match found {
                    Found::TypographicQuote(_) => d.with_help(
                        "grasp strings use straight double quotes: \"blue hexagonalprism\"",
                    ),
                    _ => d,
                }
            }
            SyntaxFinding::UnknownEscape { span, escape } => {
                Diagnostic::new(code, span, format!("unknown escape `\\{escape}` in a string"))
                    .with_label("unknown escape")
                    .with_help("grasp strings know `\\\"`, `\\\\`, `\\n` and `\\t`")
            }
            SyntaxFinding::NotFinite { span, text } => {
                Diagnostic::new(code, span, format!("`{text}` is not a finite number"))
                    .with_label("this number")
            }
            SyntaxFinding::StepNumberTooLarge { span, text } => {
                Diagnostic::new(code, span, format!("step number `{text}` is too large"))
                    .with_label("this number")
            }
            SyntaxFinding::TooDeep { span, what } => {
                let what = match what {
                    Nesting::Brackets => "brackets",
                    Nesting::PrefixOperators => "prefix operators",
                };
                Diagnostic::new(
                    code,
                    span,
                    format!("{what} nested more than {MAX_NESTING} levels deep"),
                )
                .with_label("the limit is crossed here")
                .with_help(
                    "no task program needs this much nesting; the file is probably generated wrongly",
                )
            }
            SyntaxFinding::TooManyOperands { span, limit } => Diagnostic::new(
                code,
                span,
                format!("more than {limit} operands in one expression"),
            )
            .with_help("split the formula into named predicates"),
            SyntaxFinding::InvalidUtf8 {
                span,
                bad,
                at,
                truncated,
            } => Diagnostic::new(code, span, "the file is not valid UTF-8")
                .with_label(invalid_utf8_label(&bad, at, truncated))
                .with_help("save the file as UTF-8 text"),
            SyntaxFinding::Empty { span } => {
                Diagnostic::new(code, span, "the file contains no program").with_help(
                    "a grasp program has at least one item: `scene`, `plan`, `code`, `demo` or a declaration",
                )
            }
        }
    }
}

/// What the first bad bytes of a file that is not UTF-8 are, in words.
/// `truncated`: the file ends before the character they start is complete.
fn invalid_utf8_label(bad: &[u8], at: usize, truncated: bool) -> String {
    let hex: Vec<String> = bad.iter().map(|b| format!("0x{b:02x}")).collect();
    let (what, start, them) = match hex.as_slice() {
        [one] => (format!("byte {one}"), "starts", "it"),
        _ => (format!("bytes {}", hex.join(" ")), "start", "them"),
    };
    let lead = bad.first().copied().unwrap_or(0);
    if (0xc2..=0xf4).contains(&lead) {
        if truncated {
            format!("{what} at offset {at} {start} a UTF-8 character, but the file ends before it is complete")
        } else {
            format!("{what} at offset {at} {start} a UTF-8 character that the byte after {them} does not continue")
        }
    } else if (0x80..=0xbf).contains(&lead) {
        format!("byte 0x{lead:02x} at offset {at} continues a UTF-8 character, but none starts before it")
    } else {
        format!("byte 0x{lead:02x} at offset {at} never occurs in UTF-8 text")
    }
}
