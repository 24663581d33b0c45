//! The findings every JSON importer shares (E0111: a field of the wrong
//! type, an entry that is not a string, an object name that is empty or
//! whose last word is no kind; E0206: an object listed twice), as data,
//! and the one place they are worded. A format's
//! own layouts are added as help by the reader
//! ([`ShapeFindings::shape`](crate::import::json::ShapeFindings::shape)).

use crate::codes::Code;
use crate::diagnostic::Diagnostic;
use crate::source::Span;

/// A finding any JSON format can make about its shape and object list.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum ShapeFinding {
    /// E0111: an object name that is empty (or only spaces).
    EmptyName {
        /// The entry.
        span: Span,
    },
    /// E0206: an object listed twice (the second is ignored).
    ListedTwice {
        /// The second name.
        span: Span,
        /// The first.
        first: Span,
        /// The name.
        name: String,
    },
    /// E0111: the field `field` is not what it must be.
    WrongType {
        /// The value.
        span: Span,
        /// The field's name.
        field: String,
        /// What it must be ("a string", "a list of object names").
        expected: &'static str,
        /// What it is ([`JsonValue::describe`](crate::import::json::JsonValue::describe)).
        found: &'static str,
    },
    /// E0111: an entry that must be a string is not.
    NotAString {
        /// The entry.
        span: Span,
        /// What the entries are, as a sentence ("an action is a string
        /// such as …").
        what: String,
        /// What it is instead.
        found: &'static str,
    },
    /// E0111: the last word of an object's name, its kind, is no name.
    KindNotAName {
        /// The last word.
        span: Span,
        /// The object's name.
        object: String,
        /// The last word as written.
        kind: String,
        /// Kinds of the format, as the help shows them.
        examples: &'static str,
    },
}

impl ShapeFinding {
    /// Its code.
    pub(crate) fn code(&self) -> Code {
        match self {
            ShapeFinding::EmptyName { .. }
            | ShapeFinding::WrongType { .. }
            | ShapeFinding::NotAString { .. }
            | ShapeFinding::KindNotAName { .. } => Code::JsonShape,
            ShapeFinding::ListedTwice { .. } => Code::Duplicate,
        }
    }

    /// The finding, worded.
    pub(crate) fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        match self {
            ShapeFinding::EmptyName { span } => {
                Diagnostic::new(code, span, "an object name is empty").with_label("empty name")
            }
            ShapeFinding::ListedTwice { span, first, name } => {
                Diagnostic::new(code, span, format!("the object `{name}` is listed twice"))
                    .with_label("listed again here; ignored")
                    .with_secondary(first, "first listed here")
            }
            ShapeFinding::WrongType {
                span,
                field,
                expected,
                found,
            } => Diagnostic::new(
                code,
                span,
                format!("`{field}` must be {expected}, found {found}"),
            )
            .with_label(format!("expected {expected}")),
            ShapeFinding::NotAString { span, what, found } => {
                Diagnostic::new(code, span, format!("{what}, found {found}"))
                    .with_label("expected a string")
            }
            ShapeFinding::KindNotAName {
                span,
                object,
                kind,
                examples,
            } => Diagnostic::new(
                code,
                span,
                format!("cannot tell the kind of `{object}`: `{kind}` is not a name"),
            )
            .with_label("the last word of an object name is its kind")
            .with_help(format!("kinds are words such as {examples}")),
        }
    }
}
