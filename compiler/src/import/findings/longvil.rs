//! What the LongVIL task importer finds in a task file (its layout, the
//! objects and their positions, the plan's actions), as data, and the one
//! place it is worded. A `close` field is the help of a close match
//! (`did_you_mean`), when there is one.

use crate::codes::Code;
use crate::diagnostic::Diagnostic;
use crate::source::Span;

/// The plan actions of a LongVIL task, as the help of every E0114 shows them.
const ACTION_FORMS: &str = "LongVIL actions are `pick('object')`, `place('reference', 'direction')` (it places the object picked last), `open('object')` and `close('object')`";

/// The fields of a LongVIL task, as the help of a task of the wrong layout.
const TASK_FIELDS: &str = "a LongVIL task has `id`, `object_list`, `positions` ({name: {x, y, z}}), `action_sequences` and `code`";

/// What the LongVIL task importer finds.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum LongVilFinding {
    /// E0111: the file's value is not an object.
    NotAnObject {
        /// The value.
        span: Span,
        /// What it is instead.
        found: &'static str,
    },
    /// E0111: a required field is missing.
    Missing {
        /// The task's opening brace.
        span: Span,
        /// The field.
        field: &'static str,
    },
    /// E0111: a position for an object `object_list` does not list.
    PositionUnlisted {
        /// The key.
        span: Span,
        /// The name as written.
        name: String,
        /// A close match among the listed objects.
        close: Option<String>,
    },
    /// E0111: a listed object with no position.
    NoPosition {
        /// The entry in `object_list`.
        span: Span,
        /// The object.
        object: String,
    },
    /// E0111: a position that is not an object `{x, y, z}`.
    PositionNotObject {
        /// The value.
        span: Span,
        /// The object.
        object: String,
        /// What it is instead.
        found: &'static str,
    },
    /// E0111: a coordinate that is not a number.
    AxisNotNumber {
        /// The coordinate's value.
        span: Span,
        /// The object.
        object: String,
        /// `x`, `y` or `z`.
        axis: &'static str,
        /// What it is instead.
        found: &'static str,
    },
    /// E0111: a position without one of its coordinates.
    AxisMissing {
        /// The position.
        span: Span,
        /// The object.
        object: String,
        /// The missing axis.
        axis: &'static str,
    },
    /// E0114: an action that is not one call.
    NotACall {
        /// The action's text.
        span: Span,
        /// The Python reader's first message about it, if it had one (the
        /// label then quotes it).
        reader: Option<String>,
    },
    /// E0114: a call of no LongVIL action.
    UnknownAction {
        /// The callee.
        span: Span,
        /// Its name.
        action: String,
        /// A close match among the actions.
        close: Option<String>,
    },
    /// E0114: an action with the wrong number of arguments.
    ArgumentCount {
        /// The call.
        span: Span,
        /// The action (`pick`, `place`, `open`, `close`).
        action: String,
        /// How many it was given.
        given: usize,
    },
    /// E0114: an argument that is not a quoted name.
    ArgumentNotName {
        /// The argument.
        span: Span,
        /// The action.
        action: String,
    },
    /// E0114: a `place` with no `pick` before it.
    NothingHeld {
        /// The callee.
        span: Span,
    },
}

impl LongVilFinding {
    /// Its code.
    pub(crate) fn code(&self) -> Code {
        match self {
            LongVilFinding::NotAnObject { .. }
            | LongVilFinding::Missing { .. }
            | LongVilFinding::PositionUnlisted { .. }
            | LongVilFinding::NoPosition { .. }
            | LongVilFinding::PositionNotObject { .. }
            | LongVilFinding::AxisNotNumber { .. }
            | LongVilFinding::AxisMissing { .. } => Code::JsonShape,
            LongVilFinding::NotACall { .. }
            | LongVilFinding::UnknownAction { .. }
            | LongVilFinding::ArgumentCount { .. }
            | LongVilFinding::ArgumentNotName { .. }
            | LongVilFinding::NothingHeld { .. } => Code::BadAction,
        }
    }

    /// The finding, worded: one arm per finding (a table of words, long
    /// because the findings are many).
    pub(crate) fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        match self {
            LongVilFinding::NotAnObject { span, found } => Diagnostic::new(
                code,
                span,
                format!("a LongVIL task is a JSON object, found {found}"),
            )
            .with_label("expected an object")
            .with_help(TASK_FIELDS),
            LongVilFinding::Missing { span, field } => {
                Diagnostic::new(code, span, format!("the task has no `{field}`"))
                    .with_label(format!("this object has no `{field}`"))
                    .with_help(TASK_FIELDS)
            }
            LongVilFinding::PositionUnlisted { span, name, close } => {
                let d = Diagnostic::new(
                    code,
                    span,
                    format!("`{name}` has a position but is not in `object_list`"),
                )
                .with_label("not a listed object");
                match close {
                    Some(h) => d.with_help(h),
                    None => d,
                }
            }
            LongVilFinding::NoPosition { span, object } => Diagnostic::new(
                code,
                span,
                format!("`{object}` has no entry in `positions`"),
            )
            .with_label("no position for this object"),
            LongVilFinding::PositionNotObject {
                span,
                object,
                found,
            } => Diagnostic::new(
                code,
                span,
                format!("the position of `{object}` must be an object {{x, y, z}}, found {found}"),
            )
            .with_label("expected {\"x\": …, \"y\": …, \"z\": …}"),
            LongVilFinding::AxisNotNumber {
                span,
                object,
                axis,
                found,
            } => Diagnostic::new(
                code,
                span,
                format!("`{axis}` of the position of `{object}` must be a number, found {found}"),
            )
            .with_label("expected a number"),
            LongVilFinding::AxisMissing { span, object, axis } => Diagnostic::new(
                code,
                span,
                format!("the position of `{object}` has no `{axis}`"),
            )
            .with_label(format!("`{axis}` is missing here")),
            LongVilFinding::NotACall { span, reader } => Diagnostic::new(
                code,
                span,
                "an action must be a call such as `pick('green cuboid')`",
            )
            .with_label(reader.unwrap_or_else(|| "not a single call".to_string()))
            .with_help(ACTION_FORMS),
            LongVilFinding::UnknownAction {
                span,
                action,
                close,
            } => {
                let d = Diagnostic::new(code, span, format!("unknown plan action `{action}`"))
                    .with_label("not a LongVIL action");
                match close {
                    Some(h) => d.with_help(format!("{h} {ACTION_FORMS}")),
                    None => d.with_help(ACTION_FORMS),
                }
            }
            LongVilFinding::ArgumentCount {
                span,
                action,
                given,
            } => {
                let what = if action == "place" {
                    "2 arguments, the reference object and the direction"
                } else {
                    "1 argument, the object"
                };
                Diagnostic::new(
                    code,
                    span,
                    format!("`{action}` takes {what}; found {given}"),
                )
                .with_label("wrong number of arguments")
                .with_help(ACTION_FORMS)
            }
            LongVilFinding::ArgumentNotName { span, action } => Diagnostic::new(
                code,
                span,
                format!("the arguments of `{action}` are quoted names"),
            )
            .with_label("expected a string such as 'green cuboid'")
            .with_help(ACTION_FORMS),
            LongVilFinding::NothingHeld { span } => Diagnostic::new(
                code,
                span,
                "`place` with no `pick` before it: nothing is held",
            )
            .with_label("the placed object is the one picked last")
            .with_help(ACTION_FORMS),
        }
    }
}
