//! What the parser finds besides the grammar's own errors (those are
//! worded from pest's in `errors.rs`): literals it cannot read, input too
//! deep or too long to take, and an empty file — as data, worded here.

use crate::codes::Code;
use crate::diagnostic::Diagnostic;
use crate::source::Span;
use crate::MAX_NESTING;

/// What the parser finds.
#[derive(Debug, Clone, PartialEq)]
pub enum SyntaxFinding {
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
            SyntaxFinding::UnknownEscape { .. }
            | SyntaxFinding::NotFinite { .. }
            | SyntaxFinding::StepNumberTooLarge { .. } => Code::BadLiteral,
            SyntaxFinding::TooDeep { .. } | SyntaxFinding::TooManyOperands { .. } => Code::TooDeep,
            SyntaxFinding::Empty { .. } => Code::EmptyInput,
        }
    }

    /// The finding in words.
    pub fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        match self {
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
            SyntaxFinding::Empty { span } => {
                Diagnostic::new(code, span, "the file contains no program").with_help(
                    "a grasp program has at least one item: `scene`, `plan`, `code`, `demo` or a declaration",
                )
            }
        }
    }
}
