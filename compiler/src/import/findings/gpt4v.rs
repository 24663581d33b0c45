//! What the GPT-4V task importer finds (its layout, the environments'
//! objects and properties, the calls of `task_sequence` and how they map to
//! grasp's plan actions), as data, and the one place it is worded. A `close`
//! field is the help of a close match (`did_you_mean`), when there is one.

use crate::codes::Code;
use crate::diagnostic::{Diagnostic, Severity};
use crate::import::text::short;
use crate::source::Span;

/// The fields of a GPT-4V task, as the help of a task of the wrong layout.
const TASK_FIELDS: &str = "a GPT-4V task has `task_cohesion` (with `task_sequence`, a list of calls such as \"Grab(<can>)\") and `environment_before` or `environment_after` (with `objects`, a list such as [\"<can>\", \"<tray>\"])";

/// How GPT-4V's functions become plan actions, as the help of a call that
/// does not map.
const MAPPING: &str = "grasp reads `Grab(<x>)` as `pick x` and `Put(<x>, <y>)` as `place x on_top_of y` (`into y` for a container); `MoveHand`, a `PickUp` of the held object and a `Release` right after its `Put` are part of those; other functions need a plan action of the same name in `std::tabletop` (`pick`, `place`, `open`, `close`)";

/// The object properties, as the help of an unknown one.
const PROPERTIES: &str = "the properties are `GRABBABLE` and `BEING_GRABBED`";

/// What the GPT-4V task importer finds.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Gpt4vFinding {
    /// W0101: the task is read from a fenced block in prose.
    Fenced {
        /// The opening fence.
        span: Span,
    },
    /// E0111: the task is not an object.
    NotAnObject {
        /// The value.
        span: Span,
        /// What it is instead.
        found: &'static str,
    },
    /// E0111: the task has no environment.
    NoEnvironment {
        /// The task's opening brace.
        span: Span,
    },
    /// E0111: an environment without `objects`.
    NoObjects {
        /// The environment's opening brace.
        span: Span,
        /// Its field (`environment_before`, …).
        environment: &'static str,
    },
    /// E0111: the task has no `task_cohesion`.
    NoCohesion {
        /// The task's opening brace.
        span: Span,
    },
    /// E0111: `task_cohesion` without `task_sequence`.
    NoSequence {
        /// Its opening brace.
        span: Span,
    },
    /// E0111: an entry of `objects` that is not a string.
    ObjectNotAString {
        /// The entry.
        span: Span,
        /// What it is instead.
        found: &'static str,
    },
    /// E0111: a property or relation of an object the environment does not
    /// list.
    PropertyUnlisted {
        /// The key.
        span: Span,
        /// The object's name.
        name: String,
        /// `object_properties` or `spatial_relations`.
        field: &'static str,
        /// The environment.
        environment: &'static str,
        /// A close match among the listed objects.
        close: Option<String>,
    },
    /// W: an object property GPT-4V does not have (ignored).
    UnknownProperty {
        /// The property's text.
        span: Span,
        /// The property.
        property: String,
        /// A close match among the properties.
        close: Option<String>,
    },
    /// E0114: a step that is not a call.
    BadCall {
        /// Where the reading failed.
        span: Span,
        /// What failed.
        fault: CallFault,
    },
    /// E0114: a call with an empty argument.
    EmptyArgument {
        /// The argument as written.
        span: Span,
        /// The function.
        function: String,
    },
    /// E0114: a function of a fixed mapping with the wrong number of
    /// arguments.
    Arity {
        /// The call.
        span: Span,
        /// The function, as the action list spells it.
        function: &'static str,
        /// How many it takes.
        takes: usize,
        /// How many it was given.
        given: usize,
    },
    /// E0114: a `PickUp` of an object nothing grabbed.
    PickUpNotHeld {
        /// The call.
        span: Span,
        /// The function as written.
        function: String,
        /// The object.
        object: String,
    },
    /// E0114: a `Release` not right after a `Put` of the object.
    ReleaseNotPlaced {
        /// The call.
        span: Span,
        /// The function as written.
        function: String,
        /// The object.
        object: String,
    },
    /// E0114: a function with no plan action of its name in
    /// `std::tabletop`.
    UnsupportedFunction {
        /// The call.
        span: Span,
        /// The function as written.
        function: String,
        /// A close match among the functions and plan actions.
        close: Option<String>,
    },
    /// E0114: a function whose plan action takes another number of
    /// arguments.
    ActionArity {
        /// The call.
        span: Span,
        /// The function as written.
        function: String,
        /// How many it was given.
        given: usize,
        /// How many the plan action takes.
        takes: usize,
    },
}

/// Why a step of `task_sequence` is not a call `Name(arg, …)`; `found` is
/// the character met instead, `None` at the end of the step.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum CallFault {
    /// No function name.
    NotACall,
    /// A name not followed by `(`.
    NoParen {
        /// The name.
        name: String,
        /// What follows it.
        found: Option<char>,
    },
    /// A `(` never closed.
    Unclosed,
    /// An argument followed by neither `,` nor `)`.
    NoCommaOrParen {
        /// What follows it.
        found: Option<char>,
    },
    /// Text after the call.
    TrailingText,
    /// No argument where one must be.
    NoArgument {
        /// What stands there.
        found: Option<char>,
    },
    /// A bracket or quote inside a plain argument.
    InArgument {
        /// The character.
        found: Option<char>,
    },
    /// A `<` or quote never closed.
    UnclosedArgument {
        /// The opening `<`, `"` or `'`.
        open: char,
    },
}

/// `found` in words.
fn found(c: Option<char>) -> String {
    match c {
        None => "the end of the step".to_string(),
        Some(c) => format!("`{c}`"),
    }
}

/// The closing character of an argument opened by `open`, and the opening
/// in words.
pub(crate) fn closing(open: char) -> (char, &'static str) {
    match open {
        '<' => ('>', "`<`"),
        c => (c, "quote"),
    }
}

impl CallFault {
    /// The message and the label.
    fn words(&self) -> (String, &'static str) {
        match self {
            CallFault::NotACall => (
                "a step of `task_sequence` must be a call such as `Grab(<can>)`".to_string(),
                "not a call",
            ),
            CallFault::NoParen { name, found: f } => (
                format!("expected `(` after `{}`, found {}", short(name), found(*f)),
                "expected `(`",
            ),
            CallFault::Unclosed => (
                "unclosed `(`: expected `)` before the end of the step".to_string(),
                "this `(` is never closed",
            ),
            CallFault::NoCommaOrParen { found: f } => (
                format!("expected `,` or `)` after an argument, found {}", found(*f)),
                "expected `,` or `)`",
            ),
            CallFault::TrailingText => (
                "unexpected text after the call".to_string(),
                "one call per step",
            ),
            CallFault::NoArgument { found: f } => (
                format!("expected an argument, found {}", found(*f)),
                "expected an object such as <can>",
            ),
            CallFault::InArgument { found: f } => (
                format!("unexpected {} in an argument", found(*f)),
                "arguments are <object>, \"text\" or plain words",
            ),
            CallFault::UnclosedArgument { open } => {
                let (close, what) = closing(*open);
                (
                    format!("unclosed {what}: expected `{close}` before the end of the step"),
                    "never closed",
                )
            }
        }
    }
}

impl Gpt4vFinding {
    /// Its code.
    pub(crate) fn code(&self) -> Code {
        match self {
            Gpt4vFinding::Fenced { .. } => Code::Normalised,
            Gpt4vFinding::NotAnObject { .. }
            | Gpt4vFinding::NoEnvironment { .. }
            | Gpt4vFinding::NoObjects { .. }
            | Gpt4vFinding::NoCohesion { .. }
            | Gpt4vFinding::NoSequence { .. }
            | Gpt4vFinding::ObjectNotAString { .. }
            | Gpt4vFinding::PropertyUnlisted { .. }
            | Gpt4vFinding::UnknownProperty { .. } => Code::JsonShape,
            Gpt4vFinding::BadCall { .. }
            | Gpt4vFinding::EmptyArgument { .. }
            | Gpt4vFinding::Arity { .. }
            | Gpt4vFinding::PickUpNotHeld { .. }
            | Gpt4vFinding::ReleaseNotPlaced { .. }
            | Gpt4vFinding::UnsupportedFunction { .. }
            | Gpt4vFinding::ActionArity { .. } => Code::BadAction,
        }
    }

    /// The finding, worded: one arm per finding (a table of words, long
    /// because the findings are many).
    pub(crate) fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        let missing = |span: Span, message: String, label: &str| {
            Diagnostic::new(code, span, message)
                .with_label(label.to_string())
                .with_help(TASK_FIELDS)
        };
        let unsupported = |span: Span, message: String, label: &str, help: String| {
            Diagnostic::new(code, span, message)
                .with_label(label.to_string())
                .with_help(help)
        };
        match self {
            Gpt4vFinding::Fenced { span } => Diagnostic::new(
                code,
                span,
                "the task is read from this fenced block; the text around it is ignored",
            )
            .with_label("the block starts here")
            .with_help("accepted because the file is read leniently; keep only the dictionary"),
            Gpt4vFinding::NotAnObject { span, found } => Diagnostic::new(
                code,
                span,
                format!("a GPT-4V task is an object (a dictionary), found {found}"),
            )
            .with_label("expected an object")
            .with_help(TASK_FIELDS),
            Gpt4vFinding::NoEnvironment { span } => missing(
                span,
                "the task has no environment (`environment_before` or `environment_after`)"
                    .to_string(),
                "this object has no environment",
            ),
            Gpt4vFinding::NoObjects { span, environment } => missing(
                span,
                format!("`{environment}` has no `objects`"),
                "this environment has no `objects`",
            ),
            Gpt4vFinding::NoCohesion { span } => missing(
                span,
                "the task has no `task_cohesion`".to_string(),
                "this object has no `task_cohesion`",
            ),
            Gpt4vFinding::NoSequence { span } => missing(
                span,
                "`task_cohesion` has no `task_sequence`".to_string(),
                "this object has no `task_sequence`",
            ),
            Gpt4vFinding::ObjectNotAString { span, found } => Diagnostic::new(
                code,
                span,
                format!("the entries of `objects` are object names (strings), found {found}"),
            )
            .with_label("expected a string such as \"<can>\""),
            Gpt4vFinding::PropertyUnlisted {
                span,
                name,
                field,
                environment,
                close,
            } => {
                let d = Diagnostic::new(
                    code,
                    span,
                    format!("`{name}` is in `{field}` but not in the `objects` of `{environment}`"),
                )
                .with_label("not a listed object");
                match close {
                    Some(h) => d.with_help(h),
                    None => d,
                }
            }
            Gpt4vFinding::UnknownProperty {
                span,
                property,
                close,
            } => Diagnostic {
                severity: Severity::Warning,
                ..Diagnostic::new(
                    code,
                    span,
                    format!("unknown object property `{}`", short(&property)),
                )
                .with_label("not a GPT-4V property; ignored")
                .with_help(match close {
                    Some(h) => format!("{h} {PROPERTIES}"),
                    None => PROPERTIES.to_string(),
                })
            },
            Gpt4vFinding::BadCall { span, fault } => {
                let (message, label) = fault.words();
                Diagnostic::new(code, span, message)
                    .with_label(label)
                    .with_help("a step is a call such as `Grab(<can>)` or `Put(<can>, <tray>)`")
            }
            Gpt4vFinding::EmptyArgument { span, function } => unsupported(
                span,
                format!("an argument of `{function}` is empty"),
                "expected an object such as <can>",
                MAPPING.to_string(),
            ),
            Gpt4vFinding::Arity {
                span,
                function,
                takes,
                given,
            } => {
                let what = if takes == 1 {
                    "1 argument".to_string()
                } else {
                    format!("{takes} arguments")
                };
                unsupported(
                    span,
                    format!("`{function}` takes {what}; found {given}"),
                    "wrong number of arguments",
                    MAPPING.to_string(),
                )
            }
            Gpt4vFinding::PickUpNotHeld {
                span,
                function,
                object,
            } => unsupported(
                span,
                format!("`{function}` of `{object}`, which is not held, has no grasp counterpart"),
                "nothing grabbed this object before",
                format!("grasp's `pick` lifts what it grabs: write `Grab(<{object}>)` before; {MAPPING}"),
            ),
            Gpt4vFinding::ReleaseNotPlaced {
                span,
                function,
                object,
            } => unsupported(
                span,
                format!("`{function}` of `{object}` without a `Put` of it just before has no grasp counterpart"),
                "grasp only releases what it places",
                format!("grasp's `place` puts the held object on or into another one and releases it (`Put(<{object}>, <where>)`); {MAPPING}"),
            ),
            Gpt4vFinding::UnsupportedFunction {
                span,
                function,
                close,
            } => {
                let lower = function.to_ascii_lowercase();
                let hint = match lower.as_str() {
                    "slideopen" | "rotateopen" => " (grasp's `open` opens an object with an empty hand; this function moves a held handle)",
                    _ => "",
                };
                let help = match close {
                    Some(h) if hint.is_empty() => format!("{h} {MAPPING}"),
                    _ => MAPPING.to_string(),
                };
                unsupported(
                    span,
                    format!(
                        "unsupported function `{function}`: no plan action `{lower}` in `std::tabletop`{hint}"
                    ),
                    "unsupported function",
                    help,
                )
            }
            Gpt4vFinding::ActionArity {
                span,
                function,
                given,
                takes,
            } => unsupported(
                span,
                format!(
                    "`{function}` has {given} argument(s), but the plan action `{}` takes {takes}",
                    function.to_ascii_lowercase()
                ),
                "wrong number of arguments",
                MAPPING.to_string(),
            ),
        }
    }
}
