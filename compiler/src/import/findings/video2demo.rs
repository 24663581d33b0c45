//! What the Video2Demo reader finds (the demonstration's shape, its
//! timesteps, its states and actions), as data, and the one place it is
//! worded, with the call reader's faults ([`CallFault`], shared with
//! demo2code).

use crate::codes::Code;
use crate::diagnostic::Diagnostic;
use crate::import::video2demo::CallError;
use crate::source::Span;
use std::ops::Range;

/// How a state is written: the help of a state that cannot be read.
pub(crate) const STATE_FORM: &str =
    "a state is a call such as `human_is_holding('spoon')`, `is_on_top_of('cup', 'plate')` or `hand_is_empty()`";
/// How an action is written: the help of an action that cannot be read.
pub(crate) const ACTION_FORM: &str =
    "an action is a call such as `place_down_at('mug', 'countertop')`";
/// The layouts of a demonstration: the help of every shape finding (E0111).
pub(crate) const SHAPES: &str = "a Video2Demo demonstration is a list of timesteps {\"timestep\", \"start_states\", \"action\", \"end_states\"} (or {\"timestep\", \"states\", \"action\"}), or of model replies {\"reason\", \"act\": {\"start_states\", \"end_states\"}} / {\"reason\", \"act\": {\"action\"}}";
/// What a state entry is, for an entry that is not a string.
pub(crate) const STATE_ENTRY: &str = "a state is a string such as \"is_open('drawer')\"";
/// What an action is, for one that is not a string.
pub(crate) const ACTION_ENTRY: &str = "an action is a string such as \"pick_up('mug')\"";

/// A `timestep` value that is no whole number, as the message shows it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Timestep {
    /// A string, its value.
    String(String),
    /// A number that is not whole (or out of range).
    Number(f64),
    /// Anything else, described.
    Other(&'static str),
}

/// What the Video2Demo reader finds.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Video2DemoFinding {
    /// E0111: the list under a known key (`steps`, …) is no list.
    ListNotAList {
        /// The value.
        span: Span,
        /// The key.
        key: String,
        /// What it is.
        found: &'static str,
    },
    /// E0111: an object with neither a list of timesteps nor an entry's keys.
    NotADemonstration {
        /// Its opening.
        span: Span,
    },
    /// E0111: the file is neither a list nor an object.
    NotAList {
        /// The value.
        span: Span,
        /// What it is.
        found: &'static str,
    },
    /// E0103: a demonstration with no timesteps.
    NoTimesteps {
        /// The empty list.
        span: Span,
    },
    /// E0111: an entry that is no object.
    EntryNotAnObject {
        /// The entry.
        span: Span,
        /// What it is.
        found: &'static str,
    },
    /// E0111: an object that is neither a timestep nor a model reply.
    NotAnEntry {
        /// Its opening.
        span: Span,
    },
    /// E0111: an `act` that is neither an object nor a string.
    ActNotAnObject {
        /// The value.
        span: Span,
        /// What it is.
        found: &'static str,
    },
    /// E0111: an `act` with neither states nor an action.
    ActEmpty {
        /// Its opening.
        span: Span,
    },
    /// E0111: a `timestep` that is no whole number.
    BadTimestep {
        /// The value.
        span: Span,
        /// What it is.
        found: Timestep,
    },
    /// E0111: both `start_states` and `states`.
    StatesTwice {
        /// The `states` key.
        span: Span,
    },
    /// E0111: states that are no list.
    StatesNotAList {
        /// The value.
        span: Span,
        /// What it is.
        found: &'static str,
    },
    /// E0114: an action written with `not`.
    NegatedAction {
        /// The call.
        span: Span,
    },
    /// W0101: typographic quotes in one predicate, read as straight ones.
    Typographic {
        /// The first quote.
        span: Span,
        /// The other quotes, in order.
        others: Vec<Span>,
        /// The predicate as written.
        call: String,
        /// The predicate with straight quotes.
        straight: String,
    },
}

impl Video2DemoFinding {
    /// Its code.
    pub(crate) fn code(&self) -> Code {
        match self {
            Video2DemoFinding::ListNotAList { .. }
            | Video2DemoFinding::NotADemonstration { .. }
            | Video2DemoFinding::NotAList { .. }
            | Video2DemoFinding::EntryNotAnObject { .. }
            | Video2DemoFinding::NotAnEntry { .. }
            | Video2DemoFinding::ActNotAnObject { .. }
            | Video2DemoFinding::ActEmpty { .. }
            | Video2DemoFinding::BadTimestep { .. }
            | Video2DemoFinding::StatesTwice { .. }
            | Video2DemoFinding::StatesNotAList { .. } => Code::JsonShape,
            Video2DemoFinding::NoTimesteps { .. } => Code::EmptyInput,
            Video2DemoFinding::NegatedAction { .. } => Code::BadAction,
            Video2DemoFinding::Typographic { .. } => Code::Normalised,
        }
    }

    /// The finding, worded: one arm per finding.
    pub(crate) fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        let shape = |span: Span, message: String, label: &str| {
            Diagnostic::new(code, span, message)
                .with_label(label.to_string())
                .with_help(SHAPES)
        };
        match self {
            Video2DemoFinding::ListNotAList { span, key, found } => shape(
                span,
                format!("`{key}` must be a list of timesteps, found {found}"),
                "expected a list",
            ),
            Video2DemoFinding::NotADemonstration { span } => shape(
                span,
                "this object is not a Video2Demo demonstration".to_string(),
                "expected a list of timesteps or replies",
            ),
            Video2DemoFinding::NotAList { span, found } => shape(
                span,
                format!("a Video2Demo demonstration is a JSON list, found {found}"),
                "expected a list",
            ),
            Video2DemoFinding::NoTimesteps { span } => {
                Diagnostic::new(code, span, "the demonstration has no timesteps")
                    .with_label("an empty list")
                    .with_help(SHAPES)
            }
            Video2DemoFinding::EntryNotAnObject { span, found } => shape(
                span,
                format!("a timestep or reply is an object, found {found}"),
                "expected an object",
            ),
            Video2DemoFinding::NotAnEntry { span } => shape(
                span,
                "this object is neither a timestep (`start_states`, `action`, `end_states`) nor a model reply (`reason`, `act`)".to_string(),
                "not a timestep",
            ),
            Video2DemoFinding::ActNotAnObject { span, found } => shape(
                span,
                format!("`act` must be an object with states or an action, found {found}"),
                "expected an object",
            ),
            Video2DemoFinding::ActEmpty { span } => shape(
                span,
                "`act` has neither states (`start_states`, `end_states`) nor an `action`"
                    .to_string(),
                "nothing to import",
            ),
            Video2DemoFinding::BadTimestep { span, found } => {
                let what = match found {
                    Timestep::String(s) => format!("\"{s}\""),
                    Timestep::Number(x) => format!("{x}"),
                    Timestep::Other(d) => d.to_string(),
                };
                shape(
                    span,
                    format!("`timestep` must be a whole number, found {what}"),
                    "expected 1, 2, 3, …",
                )
            }
            Video2DemoFinding::StatesTwice { span } => shape(
                span,
                "both `start_states` and `states` are given; `states` is ignored".to_string(),
                "`states` is the baseline's name for `start_states`",
            ),
            Video2DemoFinding::StatesNotAList { span, found } => shape(
                span,
                format!(
                    "states are a list of strings such as [\"is_open('drawer')\"], found {found}"
                ),
                "expected a list of strings",
            ),
            Video2DemoFinding::NegatedAction { span } => {
                Diagnostic::new(code, span, "an action cannot be negated")
                    .with_label("`not` belongs to states, not actions")
                    .with_help(ACTION_FORM)
            }
            Video2DemoFinding::Typographic {
                span,
                others,
                call,
                straight,
            } => {
                let mut d = Diagnostic::new(
                    code,
                    span,
                    format!("typographic quotes in `{call}`; read as straight quotes"),
                )
                .with_label("a typographic quote")
                .with_help(format!("write straight quotes: `{straight}`"));
                for s in others {
                    d = d.with_secondary(s, "a typographic quote");
                }
                d
            }
        }
    }
}

/// What stands where the call reader expected something else, for "found …".
#[derive(Debug, Clone, PartialEq)]
pub enum Found {
    /// The end of the text.
    End,
    /// A word (its first 24 characters).
    Word(String),
    /// A backtick.
    Backtick,
    /// A typographic quote.
    Typographic(char),
    /// Any other character.
    Char(char),
}

impl std::fmt::Display for Found {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Found::End => f.write_str("the end of the text"),
            Found::Word(w) => write!(f, "`{w}`"),
            Found::Backtick => f.write_str("a backtick"),
            Found::Typographic(c) => write!(f, "the typographic quote `{c}`"),
            Found::Char(c) => write!(f, "`{c}`"),
        }
    }
}

/// Why the call reader (of Video2Demo's and Demo2Code's predicates and
/// actions) could not read a call or a quoted name; ranges are byte ranges
/// of the text, as in [`CallError`](crate::import::video2demo::CallError).
#[derive(Debug, Clone, PartialEq)]
pub enum CallFault {
    /// No quote where a quoted name must start.
    NotAQuote,
    /// Nothing between the quotes.
    EmptyName,
    /// A quoted name never closed.
    UnterminatedName {
        /// The closing quote it needs.
        closer: char,
    },
    /// Nothing at all.
    EmptyPredicate,
    /// A quoted name where the predicate's name belongs.
    QuotedNotCall,
    /// No name where the predicate's name belongs.
    NoName {
        /// What stands there.
        found: Found,
    },
    /// The name is a reserved word of grasp.
    Reserved {
        /// The name.
        name: String,
    },
    /// A name not followed by `(`.
    NoParen {
        /// The name.
        name: String,
        /// What follows it; `None`: nothing (the help then shows `name()`).
        found: Option<Found>,
    },
    /// A `,` where an argument belongs.
    CommaFirst,
    /// An argument followed by neither `,` nor `)`.
    NoCommaOrParen {
        /// What follows it.
        found: Found,
    },
    /// A `)` after the call's own.
    StrayClose {
        /// The `(` of the whole text.
        opens: usize,
        /// Its `)`.
        closes: usize,
        /// The call, up to its `)`.
        call: Range<usize>,
    },
    /// Text after the call.
    TrailingText,
    /// A `(` where an argument belongs.
    ExtraParen {
        /// The `(` of the whole text.
        opens: usize,
        /// Its `)`.
        closes: usize,
        /// The call's own `(`.
        arguments: Range<usize>,
        /// The text without this `(`, when that reads.
        fix: Option<String>,
    },
    /// The call's `(` never closed.
    Unclosed {
        /// The `(` of the text.
        opens: usize,
        /// Its `)`.
        closes: usize,
        /// The text with a `)` at its end, when that reads.
        fix: Option<String>,
    },
}

impl CallFault {
    /// The message, the label, further ranges with their labels, and the
    /// help when the fault has one of its own.
    /// One arm per fault: a table of words, long because the faults are
    /// many.
    #[allow(clippy::type_complexity)]
    fn words(
        self,
    ) -> (
        String,
        String,
        Vec<(Range<usize>, &'static str)>,
        Option<String>,
    ) {
        let parens = |o: usize, c: usize| format!("{o} `(` and {c} `)`");
        let fix = |f: Option<String>| f.map(|f| format!("did you mean `{f}`?"));
        let plain = |m: &str, l: &str| (m.to_string(), l.to_string(), Vec::new(), None);
        match self {
            CallFault::NotAQuote => plain("expected a quote", "expected a quote"),
            CallFault::EmptyName => plain("an empty name", "nothing between the quotes"),
            CallFault::UnterminatedName { closer } => plain(
                &format!("unterminated name: expected a closing `{closer}`"),
                "this name is never closed",
            ),
            CallFault::EmptyPredicate => plain("an empty predicate", "nothing here"),
            CallFault::QuotedNotCall => plain(
                "a predicate must be a call such as `is_open('drawer')`",
                "not a call",
            ),
            CallFault::NoName { found } => plain(
                &format!("expected a predicate name, found {found}"),
                "expected a name such as `is_open`",
            ),
            CallFault::Reserved { name } => plain(
                &format!("`{name}` is a reserved word of grasp and cannot name a predicate"),
                "reserved",
            ),
            CallFault::NoParen { name, found } => {
                let message = "a predicate must be a call such as `is_open('drawer')`".to_string();
                match found {
                    Some(found) => (
                        message,
                        format!("expected `(` after `{name}`, found {found}"),
                        Vec::new(),
                        None,
                    ),
                    None => (
                        message,
                        format!("expected `(` after `{name}`"),
                        Vec::new(),
                        Some(format!(
                            "a predicate without arguments is written `{name}()`"
                        )),
                    ),
                }
            }
            CallFault::CommaFirst => plain(
                "expected a name, found `,`",
                "expected a name before this `,`",
            ),
            CallFault::NoCommaOrParen { found } => plain(
                &format!("expected `,` or `)` after an argument, found {found}"),
                "expected `,` or `)`",
            ),
            CallFault::StrayClose {
                opens,
                closes,
                call,
            } => (
                format!("unbalanced parentheses: {}", parens(opens, closes)),
                "this `)` has no `(`".to_string(),
                vec![(call, "the call ends here")],
                None,
            ),
            CallFault::TrailingText => (
                "unexpected text after the predicate".to_string(),
                "the predicate ends at the `)` before this".to_string(),
                Vec::new(),
                Some("write one predicate per entry".to_string()),
            ),
            CallFault::ExtraParen {
                opens,
                closes,
                arguments,
                fix: f,
            } => {
                let (message, label) = if opens > closes {
                    (
                        format!("unbalanced parentheses: {}", parens(opens, closes)),
                        "an extra `(`",
                    )
                } else {
                    (
                        "the arguments of a predicate are names, not calls".to_string(),
                        "a nested call",
                    )
                };
                (
                    message,
                    label.to_string(),
                    vec![(arguments, "the arguments start here")],
                    fix(f),
                )
            }
            CallFault::Unclosed {
                opens,
                closes,
                fix: f,
            } => {
                let message = if opens > closes {
                    format!(
                        "unbalanced parentheses: {}; expected `)` before the end",
                        parens(opens, closes)
                    )
                } else {
                    "unclosed `(`: expected `)` before the end".to_string()
                };
                (
                    message,
                    "this `(` is never closed".to_string(),
                    Vec::new(),
                    fix(f),
                )
            }
        }
    }
}

impl CallError {
    /// As a diagnostic with `code`, located by `locate`; `form` (how the
    /// line is written) is the help when the fault has none of its own.
    pub fn into_diagnostic(
        self,
        code: Code,
        locate: &dyn Fn(Range<usize>) -> Span,
        form: &str,
    ) -> Diagnostic {
        let (message, label, secondary, help) = self.fault.words();
        let mut d = Diagnostic::new(code, locate(self.range), message).with_label(label);
        for (r, m) in secondary {
            d = d.with_secondary(locate(r), m);
        }
        d.with_help(help.unwrap_or_else(|| form.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::FileId;

    fn at(a: usize, b: usize) -> Span {
        Span::new(FileId(0), a, b)
    }

    #[test]
    fn a_timestep_that_is_no_number_is_described() {
        let d = Video2DemoFinding::BadTimestep {
            span: at(5, 9),
            found: Timestep::Other("`true`"),
        }
        .diagnostic();
        assert_eq!(d.code, Code::JsonShape);
        assert_eq!(d.message, "`timestep` must be a whole number, found `true`");
        assert_eq!(d.primary_label.as_deref(), Some("expected 1, 2, 3, …"));
        assert_eq!(d.help.as_deref(), Some(SHAPES));
        let d = Video2DemoFinding::BadTimestep {
            span: at(5, 9),
            found: Timestep::Number(-2.0),
        }
        .diagnostic();
        assert_eq!(d.message, "`timestep` must be a whole number, found -2");
    }

    #[test]
    fn typographic_quotes_are_a_warning_labelled_at_each_quote() {
        let d = Video2DemoFinding::Typographic {
            span: at(7, 10),
            others: vec![at(13, 16)],
            call: "is_open(‘drawer’)".to_string(),
            straight: "is_open('drawer')".to_string(),
        }
        .diagnostic();
        assert_eq!(d.code, Code::Normalised);
        assert!(!d.is_error());
        assert_eq!(
            d.message,
            "typographic quotes in `is_open(‘drawer’)`; read as straight quotes"
        );
        assert_eq!(d.primary_label.as_deref(), Some("a typographic quote"));
        assert_eq!(d.labels.len(), 1);
        assert_eq!(
            d.help.as_deref(),
            Some("write straight quotes: `is_open('drawer')`")
        );
    }

    #[test]
    fn an_act_with_nothing_in_it_says_what_it_lacks() {
        let d = Video2DemoFinding::ActEmpty { span: at(0, 1) }.diagnostic();
        assert_eq!(
            d.message,
            "`act` has neither states (`start_states`, `end_states`) nor an `action`"
        );
        assert_eq!(d.primary_label.as_deref(), Some("nothing to import"));
    }
}
