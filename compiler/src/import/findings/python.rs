//! What the reader of primitive code ([`crate::import::python`]) finds, as
//! data, and the one place it is worded: brackets and strings that do not
//! close (found before the grammar runs), a line the grammar does not read,
//! Python outside the subset (E0113, the construct named), and values the
//! subset cannot hold (an escape, a number, the left of `=`).

use crate::codes::Code;
use crate::diagnostic::Diagnostic;
use crate::import::python::MAX_NESTING;
use crate::import::text::or_list;
use crate::source::Span;

/// The help of most findings: what primitive code is.
const SUBSET_HELP: &str = "primitive code is straight-line Python: assignments such as `p = getpos('green cuboid')` and calls such as `moveto(p)` or `pick()`";

/// What the Python reader finds.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum PythonFinding {
    /// E0112: a string that is not closed on its line.
    UnterminatedString {
        /// From the opening quote to the end of the line.
        span: Span,
        /// The opening quote.
        quote: char,
    },
    /// E0104: brackets nested beyond [`MAX_NESTING`].
    TooDeep {
        /// The bracket that crosses the limit.
        span: Span,
    },
    /// E0112: a closing bracket of another kind than the one open.
    Mismatched {
        /// The closing bracket.
        span: Span,
        /// It, as written.
        bracket: char,
        /// The bracket still open.
        open: char,
        /// Where that one is.
        open_span: Span,
    },
    /// E0112: a closing bracket with nothing open.
    Unmatched {
        /// The closing bracket.
        span: Span,
        /// It, as written.
        bracket: char,
    },
    /// E0112: a bracket still open at the end of the line.
    Unclosed {
        /// The opening bracket.
        span: Span,
        /// It, as written.
        open: char,
    },
    /// E0112: the grammar stops at `found`, where one of `expected` may
    /// stand (none known: it is unexpected).
    Unexpected {
        /// What stands there (empty at the end of the line).
        span: Span,
        /// What stands there.
        found: Found,
        /// What may stand there instead, in order.
        expected: Vec<Expected>,
    },
    /// E0113: Python outside the subset.
    Unsupported {
        /// The construct.
        span: Span,
        /// Which it is.
        construct: Construct,
    },
    /// E0112: an escape in a string that is no character.
    BadEscape {
        /// The escape.
        span: Span,
        /// The escape as written (`\x4`).
        escape: String,
        /// What is wrong with it.
        problem: EscapeProblem,
    },
    /// E0112: the left of `=` is not a name.
    AssignTo {
        /// The left of `=`.
        span: Span,
        /// What it is.
        what: Value,
        /// It, as written.
        text: String,
    },
    /// E0112: a number beyond the floating-point range.
    NotFinite {
        /// The number.
        span: Span,
        /// It, as written.
        text: String,
    },
    /// E0112: a number that does not read as one.
    NotANumber {
        /// The number.
        span: Span,
        /// It, as written.
        text: String,
    },
}

/// What stands where a line stops parsing.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Found {
    /// Nothing: the line ends.
    End,
    /// A word (at most 24 characters) or a character, as written.
    Text(String),
    /// A typographic quote.
    Typographic(char),
    /// A backtick.
    Backtick,
}

/// What may stand where a line stops parsing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Expected {
    /// `)`.
    CloseParen,
    /// A value: a call, a name, a string or a number.
    Value,
    /// `(`: the name is called.
    OpenParen,
    /// `=`: the name is assigned.
    Assign,
    /// `,`: another argument.
    Comma,
    /// The end of the line.
    End,
}

/// What a value is, as the left of `=` is named.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Value {
    /// A call.
    Call,
    /// A string.
    Str,
    /// A number.
    Number,
    /// A name.
    Name,
}

/// What is wrong with an escape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum EscapeProblem {
    /// `\x`, `\u` or `\U` without its hex digits.
    HexDigits {
        /// The escape's letter.
        letter: char,
        /// How many digits it takes.
        digits: usize,
    },
    /// The digits name no character.
    NotACharacter,
}

/// A construct of Python outside the subset.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Construct {
    /// A decorator.
    Decorator,
    /// A `for` or `while` loop (the keyword).
    Loop(String),
    /// `if`, `elif` or `else`.
    Conditional,
    /// `def`.
    FunctionDef,
    /// `class`.
    ClassDef,
    /// `import` or `from`.
    Import,
    /// `try`, `except`, `finally`, `raise` or `assert` (the keyword).
    Exception(String),
    /// Another compound statement (the keyword).
    Statement(String),
    /// A type annotation.
    Annotation,
    /// A value that is not a call standing as a statement.
    BareValue,
    /// An augmented assignment (the operator, `+=`).
    AugmentedAssign(String),
    /// `a = b = c`.
    ChainedAssign,
    /// A tuple.
    Tuple,
    /// A `lambda`.
    Lambda,
    /// `a if c else b`.
    ConditionalExpr,
    /// A binary operator (as written, blanks collapsed).
    Operator(String),
    /// A unary operator on something other than a number.
    Unary(String),
    /// `a.b`.
    Attribute,
    /// `a[i]`.
    Subscript,
    /// A call of something other than a name.
    CallOfValue,
    /// `f(x=1)`.
    KeywordArg,
    /// `f(*a)`, `f(**a)`.
    StarArg,
    /// `True`, `None`, … (as written).
    Constant(String),
    /// `[…]`.
    List,
    /// `{…}`.
    Dict,
    /// A hexadecimal, octal, binary or imaginary number.
    NonDecimal,
    /// An f-string.
    FString,
    /// A byte string.
    ByteString,
}

impl Construct {
    /// The subject of the message ("`for` loops are"), the label and the help:
    /// one arm per construct (a table of words, long because the constructs
    /// are many).
    fn words(&self) -> (String, &'static str, &'static str) {
        let s = |w: &str| w.to_string();
        match self {
            Construct::Decorator => (s("decorators are"), "a decorator", SUBSET_HELP),
            Construct::Loop(kw) => (
                format!("`{kw}` loops are"),
                "a loop",
                "primitive code is straight-line: write the steps out, one call per line",
            ),
            Construct::Conditional => (
                s("conditionals (`if`) are"),
                "a conditional",
                "primitive code is straight-line: write the calls of the case that happens",
            ),
            Construct::FunctionDef => (
                s("function definitions (`def`) are"),
                "a function definition",
                "call the primitives directly: `getpos`, `moveto`, `pick`, `place`, `open`, `close`",
            ),
            Construct::ClassDef => (s("class definitions are"), "a class definition", SUBSET_HELP),
            Construct::Import => (
                s("imports are"),
                "an import",
                "the primitives need no import; leave the line out",
            ),
            Construct::Exception(kw) => (
                format!("`{kw}` statements are"),
                "exception handling",
                SUBSET_HELP,
            ),
            Construct::Statement(kw) => (
                format!("`{kw}` statements are"),
                "not in the subset",
                SUBSET_HELP,
            ),
            Construct::Annotation => (s("type annotations are"), "an annotation", SUBSET_HELP),
            Construct::BareValue => (
                s("values standing alone as statements are"),
                "this does nothing",
                "a statement is a call such as `pick()` or an assignment such as `p = getpos('box')`",
            ),
            Construct::AugmentedAssign(op) => (
                format!("augmented assignments such as `{op}` are"),
                "an augmented assignment",
                SUBSET_HELP,
            ),
            Construct::ChainedAssign => (
                s("chained assignments such as `a = b = c` are"),
                "a chained assignment",
                SUBSET_HELP,
            ),
            Construct::Tuple => (s("tuples are"), "a tuple", SUBSET_HELP),
            Construct::Lambda => (s("`lambda` expressions are"), "a lambda", SUBSET_HELP),
            Construct::ConditionalExpr => (
                s("conditional expressions (`a if c else b`) are"),
                "a conditional",
                SUBSET_HELP,
            ),
            Construct::Operator(op) => (
                format!("operators such as `{op}` are"),
                "an operator",
                "primitive code passes values directly; positions come from `getpos(obj)` or `getpos(obj, direction)`",
            ),
            Construct::Unary(op) => (
                format!("operators such as `{op}` are"),
                "an operator",
                "only a number may have a sign: `-0.5`",
            ),
            Construct::Attribute => (
                s("attribute access (`a.b`) is"),
                "attribute access",
                SUBSET_HELP,
            ),
            Construct::Subscript => (s("subscripts (`a[i]`) are"), "a subscript", SUBSET_HELP),
            Construct::CallOfValue => (
                s("calls of anything but a plain function name are"),
                "only `name(...)` can be called",
                SUBSET_HELP,
            ),
            Construct::KeywordArg => (
                s("keyword arguments are"),
                "a keyword argument",
                SUBSET_HELP,
            ),
            Construct::StarArg => (
                s("`*` and `**` arguments are"),
                "an unpacked argument",
                SUBSET_HELP,
            ),
            Construct::Constant(c) => (format!("the constant `{c}` is"), "a constant", SUBSET_HELP),
            Construct::List => (s("lists are"), "a list", SUBSET_HELP),
            Construct::Dict => (
                s("dictionaries and sets are"),
                "a dictionary or set",
                SUBSET_HELP,
            ),
            Construct::NonDecimal => (
                s("numbers other than decimal ones are"),
                "not a decimal number",
                SUBSET_HELP,
            ),
            Construct::FString => (s("f-strings are"), "an f-string", SUBSET_HELP),
            Construct::ByteString => (s("byte strings are"), "a byte string", SUBSET_HELP),
        }
    }
}

impl Found {
    fn words(&self) -> String {
        match self {
            Found::End => "the end of the line".to_string(),
            Found::Text(t) => format!("`{t}`"),
            Found::Typographic(c) => format!("the typographic quote `{c}`"),
            Found::Backtick => "a backtick".to_string(),
        }
    }
}

impl Expected {
    fn words(self) -> &'static str {
        match self {
            Expected::CloseParen => "`)`",
            Expected::Value => "a value (a call, a name, a string or a number)",
            Expected::OpenParen => "`(`",
            Expected::Assign => "`=`",
            Expected::Comma => "`,`",
            Expected::End => "the end of the line",
        }
    }
}

impl Value {
    fn words(self) -> &'static str {
        match self {
            Value::Call => "a call",
            Value::Str => "a string",
            Value::Number => "a number",
            Value::Name => "a name",
        }
    }
}

/// The bracket that closes `open`.
fn closer(open: char) -> char {
    match open {
        '(' => ')',
        '[' => ']',
        _ => '}',
    }
}

/// The bracket that `close` closes.
fn opener(close: char) -> char {
    match close {
        ')' => '(',
        ']' => '[',
        _ => '{',
    }
}

impl PythonFinding {
    /// Its code.
    pub(crate) fn code(&self) -> Code {
        match self {
            PythonFinding::UnterminatedString { .. }
            | PythonFinding::Mismatched { .. }
            | PythonFinding::Unmatched { .. }
            | PythonFinding::Unclosed { .. }
            | PythonFinding::Unexpected { .. }
            | PythonFinding::BadEscape { .. }
            | PythonFinding::AssignTo { .. }
            | PythonFinding::NotFinite { .. }
            | PythonFinding::NotANumber { .. } => Code::CodeSyntax,
            PythonFinding::TooDeep { .. } => Code::TooDeep,
            PythonFinding::Unsupported { .. } => Code::CodeUnsupported,
        }
    }

    /// The finding, worded: one arm per finding (a table of words, long
    /// because the findings are many).
    pub(crate) fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        match self {
            PythonFinding::UnterminatedString { span, quote } => Diagnostic::new(
                code,
                span,
                format!("unterminated string: expected a closing `{quote}`"),
            )
            .with_label("this string is never closed")
            .with_help("a string in primitive code ends on the line where it starts"),
            PythonFinding::TooDeep { span } => Diagnostic::new(
                code,
                span,
                format!("brackets nested more than {MAX_NESTING} levels deep"),
            )
            .with_label("the limit is crossed here")
            .with_help("no primitive program needs this much nesting; the code is probably generated wrongly"),
            PythonFinding::Mismatched {
                span,
                bracket,
                open,
                open_span,
            } => Diagnostic::new(code, span, format!("`{bracket}` does not match `{open}`"))
                .with_label(format!("expected `{}`", closer(open)))
                .with_secondary(open_span, format!("this `{open}` is still open")),
            PythonFinding::Unmatched { span, bracket } => {
                Diagnostic::new(code, span, format!("unmatched `{bracket}`"))
                    .with_label(format!("there is no `{}` before it", opener(bracket)))
            }
            PythonFinding::Unclosed { span, open } => Diagnostic::new(
                code,
                span,
                format!(
                    "unclosed `{open}`: expected `{}` before the end of the line",
                    closer(open)
                ),
            )
            .with_label("this bracket is never closed")
            .with_help("each line of primitive code is one complete statement"),
            PythonFinding::Unexpected {
                span,
                found,
                expected,
            } => {
                let help = match found {
                    Found::Typographic(_) => "strings in code use straight quotes: 'green cuboid'",
                    _ => SUBSET_HELP,
                };
                let found = found.words();
                let expected: Vec<String> =
                    expected.iter().map(|e| e.words().to_string()).collect();
                let (message, label) = if expected.is_empty() {
                    (format!("unexpected {found}"), "not valid here".to_string())
                } else {
                    let expected = or_list(&expected);
                    (
                        format!("expected {expected}, found {found}"),
                        format!("expected {expected}"),
                    )
                };
                Diagnostic::new(code, span, message)
                    .with_label(label)
                    .with_help(help)
            }
            PythonFinding::Unsupported { span, construct } => {
                let (what, label, help) = construct.words();
                Diagnostic::new(
                    code,
                    span,
                    format!("{what} not supported in primitive code"),
                )
                .with_label(label)
                .with_help(help)
            }
            PythonFinding::BadEscape {
                span,
                escape,
                problem,
            } => {
                let message = match problem {
                    EscapeProblem::HexDigits { letter, digits } => format!(
                        "invalid escape `{escape}`: `\\{letter}` takes {digits} hex digits"
                    ),
                    EscapeProblem::NotACharacter => {
                        format!("invalid escape `{escape}`: not a character")
                    }
                };
                Diagnostic::new(code, span, message)
                    .with_label("invalid escape")
                    .with_help(SUBSET_HELP)
            }
            PythonFinding::AssignTo { span, what, text } => Diagnostic::new(
                code,
                span,
                format!("cannot assign to {} `{text}`", what.words()),
            )
            .with_label("the left of `=` must be a name")
            .with_help(SUBSET_HELP),
            PythonFinding::NotFinite { span, text } => {
                Diagnostic::new(code, span, format!("`{text}` is not a finite number"))
                    .with_label("too large")
                    .with_help(SUBSET_HELP)
            }
            PythonFinding::NotANumber { span, text } => {
                Diagnostic::new(code, span, format!("`{text}` is not a number"))
                    .with_label("not a number")
                    .with_help(SUBSET_HELP)
            }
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
    fn a_stop_with_nothing_expected_is_unexpected_and_a_curly_quote_gets_its_own_help() {
        let d = PythonFinding::Unexpected {
            span: at(7, 8),
            found: Found::Text("2".into()),
            expected: Vec::new(),
        }
        .diagnostic();
        assert_eq!(d.code, Code::CodeSyntax);
        assert_eq!(d.message, "unexpected `2`");
        assert_eq!(d.primary_label.as_deref(), Some("not valid here"));
        assert_eq!(d.help.as_deref(), Some(SUBSET_HELP));
        let d = PythonFinding::Unexpected {
            span: at(5, 8),
            found: Found::Typographic('\u{2018}'),
            expected: vec![Expected::CloseParen, Expected::Value],
        }
        .diagnostic();
        assert_eq!(
            d.message,
            "expected `)` or a value (a call, a name, a string or a number), found the typographic quote `\u{2018}`"
        );
        assert_eq!(
            d.help.as_deref(),
            Some("strings in code use straight quotes: 'green cuboid'")
        );
    }

    #[test]
    fn a_mismatched_bracket_points_at_the_one_still_open() {
        let d = PythonFinding::Mismatched {
            span: at(3, 4),
            bracket: ']',
            open: '(',
            open_span: at(1, 2),
        }
        .diagnostic();
        assert_eq!(d.message, "`]` does not match `(`");
        assert_eq!(d.primary_label.as_deref(), Some("expected `)`"));
        let secondary: Vec<(Span, &str)> = d
            .labels
            .iter()
            .map(|l| (l.span, l.message.as_str()))
            .collect();
        assert_eq!(secondary, [(at(1, 2), "this `(` is still open")]);
        assert_eq!(d.help, None);
    }

    #[test]
    fn a_loop_is_told_to_write_the_steps_out() {
        let d = PythonFinding::Unsupported {
            span: at(0, 21),
            construct: Construct::Loop("for".into()),
        }
        .diagnostic();
        assert_eq!(d.code, Code::CodeUnsupported);
        assert_eq!(d.message, "`for` loops are not supported in primitive code");
        assert_eq!(d.primary_label.as_deref(), Some("a loop"));
        assert_eq!(
            d.help.as_deref(),
            Some("primitive code is straight-line: write the steps out, one call per line")
        );
        let d = PythonFinding::BadEscape {
            span: at(3, 13),
            escape: "\\U0011ffff".into(),
            problem: EscapeProblem::NotACharacter,
        }
        .diagnostic();
        assert_eq!(d.message, "invalid escape `\\U0011ffff`: not a character");
    }
}
