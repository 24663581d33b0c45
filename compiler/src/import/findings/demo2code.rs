//! What the Demo2Code reader ([`crate::import::demo2code`]) finds, as
//! data, and the one place it is worded: a text without states, state
//! headers (a number too large, out of order, without its `:`), predicate
//! lines and sentences that do not read, `Action:` lines that do not belong,
//! and names quoted the way Demo2Code does not quote them. A call that does
//! not read is worded by [`CallError`] (the call reader's); its help, the
//! form of the line, is worded here.

use crate::codes::Code;
use crate::diagnostic::{Diagnostic, Severity};
use crate::import::video2demo::{CallError, CallText};
use crate::source::{FileId, Span};

/// What a state line is, as the help of its findings says it.
const FORMS: &str = "a Demo2Code state is one predicate per line, such as is_in_hand(`sponge_1`) or 'blue block' is on top of 'table'";
/// What an action line is, as the help of its findings says it.
const ACTION_FORM: &str =
    "an action line is `Action: name(`arg`, …)`, such as Action: pick_up(`sponge_1`)";

/// What the Demo2Code reader finds.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Demo2CodeFinding {
    /// E0103: a text without a single state block.
    NoStates {
        /// The text's first character.
        span: Span,
    },
    /// E0105: a state number beyond `u32`.
    StateNumberTooLarge {
        /// `State N` in the header.
        span: Span,
    },
    /// E0210 (a warning): a state that does not follow the one before it
    /// (its number repeats, goes back or skips).
    OutOfOrder {
        /// `State N` in the header.
        span: Span,
        /// Its number.
        number: u32,
        /// The number of the state before it.
        previous: u32,
        /// That state's `State N`.
        previous_span: Span,
    },
    /// E0112 (a warning): a state header without its `:`, read as one.
    HeaderWithoutColon {
        /// `State N` in the header.
        span: Span,
        /// Its number (`None`: too large).
        number: Option<u32>,
    },
    /// E0112: a predicate line in the call form that does not read.
    UnreadablePredicate {
        /// Why, in ranges of the line.
        error: CallError,
        /// The file.
        file: FileId,
        /// Where the line starts in it.
        at: usize,
    },
    /// E0112: a predicate line in the sentence form that does not read.
    Sentence {
        /// What is wrong with it.
        span: Span,
        /// What is wrong.
        problem: SentenceProblem,
    },
    /// E0114: an `Action:` line before any state header.
    ActionOutsideBlock {
        /// The line.
        span: Span,
    },
    /// E0114: an action that does not read.
    UnreadableAction {
        /// Why, in ranges of the call.
        error: CallError,
        /// The file.
        file: FileId,
        /// Where the call starts in it.
        at: usize,
    },
    /// E0114: an action with `not`.
    NegatedAction {
        /// The call, `not` included.
        span: Span,
    },
    /// E0114: a second action in one state.
    SecondAction {
        /// The second action.
        span: Span,
        /// The state's number.
        state: u32,
        /// The first action.
        first: Span,
    },
    /// W0101 (a warning): names quoted with `'` or `"` in the call form
    /// (Demo2Code quotes with backticks), read as names.
    StraightQuotes {
        /// The first such name, quotes included.
        span: Span,
        /// It, as written.
        literal: String,
        /// Its quote.
        quote: char,
        /// The call (for the help: it with backticks).
        call: CallText,
        /// The other names so quoted, in order.
        others: Vec<Span>,
    },
}

/// Why a state sentence (`'A' VERB [not] WORDS ['B']`) does not read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum SentenceProblem {
    /// It does not start with a quoted name.
    NoSubject,
    /// Something follows the second name.
    TextAfterObject,
    /// Nothing follows the first name but another.
    NoRelation,
    /// The words (as written) are no relation.
    NotARelation(String),
    /// A verb (`is`, `has`, as written) without a relation.
    VerbOnly(String),
}

impl SentenceProblem {
    /// The message and the label.
    fn words(&self) -> (String, &'static str) {
        const NOT: &str = "not a state sentence";
        match self {
            SentenceProblem::NoSubject => (
                "a state sentence starts with a quoted name".to_string(),
                NOT,
            ),
            SentenceProblem::TextAfterObject => (
                "unexpected text after the second name".to_string(),
                "a state sentence ends with its second name",
            ),
            SentenceProblem::NoRelation => (
                "expected a relation after the name".to_string(),
                "expected `is …` or `has …` after this",
            ),
            SentenceProblem::NotARelation(words) => {
                (format!("cannot read `{words}` as a relation"), NOT)
            }
            SentenceProblem::VerbOnly(verb) => (format!("expected a relation after `{verb}`"), NOT),
        }
    }
}

/// The call as Demo2Code writes it: every quoted name in backticks.
fn with_backticks(call: &CallText) -> String {
    let args: Vec<String> = call
        .args
        .iter()
        .map(|a| match a.quote {
            Some(_) => format!("`{}`", a.value),
            None => a.value.clone(),
        })
        .collect();
    format!(
        "{}{}({})",
        if call.negated { "not " } else { "" },
        call.name,
        args.join(", ")
    )
}

impl Demo2CodeFinding {
    /// Its code.
    pub(crate) fn code(&self) -> Code {
        match self {
            Demo2CodeFinding::NoStates { .. } => Code::EmptyInput,
            Demo2CodeFinding::StateNumberTooLarge { .. } => Code::BadLiteral,
            Demo2CodeFinding::OutOfOrder { .. } => Code::StepOrder,
            Demo2CodeFinding::HeaderWithoutColon { .. }
            | Demo2CodeFinding::UnreadablePredicate { .. }
            | Demo2CodeFinding::Sentence { .. } => Code::CodeSyntax,
            Demo2CodeFinding::ActionOutsideBlock { .. }
            | Demo2CodeFinding::UnreadableAction { .. }
            | Demo2CodeFinding::NegatedAction { .. }
            | Demo2CodeFinding::SecondAction { .. } => Code::BadAction,
            Demo2CodeFinding::StraightQuotes { .. } => Code::Normalised,
        }
    }

    /// The finding, worded: one arm per finding (a table of words, long
    /// because the findings are many).
    pub(crate) fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        let warning = |mut d: Diagnostic| {
            d.severity = Severity::Warning;
            d
        };
        match self {
            Demo2CodeFinding::NoStates { span } => Diagnostic::new(
                code,
                span,
                "no demonstration: the text has no `State N:` block",
            )
            .with_label("no states in this file")
            .with_help(FORMS),
            Demo2CodeFinding::StateNumberTooLarge { span } => {
                Diagnostic::new(code, span, "the state number is too large")
                    .with_label("not a state number")
                    .with_help("state numbers count the states of one trajectory: 1, 2, 3, …")
            }
            Demo2CodeFinding::OutOfOrder {
                span,
                number,
                previous,
                previous_span,
            } => {
                // Back (or the same), or ahead by more than one (so
                // `previous + 2` and `number - 1` do not overflow).
                let message = if number <= previous.saturating_add(1) {
                    format!("state {number} follows state {previous}")
                } else {
                    let missing = if number == previous + 2 {
                        format!("state {} is", previous + 1)
                    } else {
                        format!("states {}–{} are", previous + 1, number - 1)
                    };
                    format!("state {number} follows state {previous}: {missing} missing")
                };
                warning(
                    Diagnostic::new(code, span, message)
                        .with_label("out of order")
                        .with_secondary(previous_span, "the state before it")
                        .with_help("the two states are read as consecutive (one timestep from one to the other)"),
                )
            }
            Demo2CodeFinding::HeaderWithoutColon { span, number } => {
                let shown = format!(
                    "State {}",
                    number.map_or("…".to_string(), |n| n.to_string())
                );
                warning(
                    Diagnostic::new(code, span, format!("the header `{shown}` has no `:`"))
                        .with_label("read as a state header")
                        .with_help(format!("write `{shown}:`")),
                )
            }
            Demo2CodeFinding::UnreadablePredicate { error, file, at } => {
                error.into_diagnostic(code, &|r| Span::new(file, at + r.start, at + r.end), FORMS)
            }
            Demo2CodeFinding::Sentence { span, problem } => {
                let (message, label) = problem.words();
                Diagnostic::new(code, span, message)
                    .with_label(label)
                    .with_help(FORMS)
            }
            Demo2CodeFinding::ActionOutsideBlock { span } => {
                Diagnostic::new(code, span, "an action outside a state block")
                    .with_label("not after a `State N:` header")
                    .with_help(ACTION_FORM)
            }
            Demo2CodeFinding::UnreadableAction { error, file, at } => error.into_diagnostic(
                code,
                &|r| Span::new(file, at + r.start, at + r.end),
                ACTION_FORM,
            ),
            Demo2CodeFinding::NegatedAction { span } => {
                Diagnostic::new(code, span, "an action cannot be negated")
                    .with_label("`not` belongs to states, not actions")
                    .with_help(ACTION_FORM)
            }
            Demo2CodeFinding::SecondAction { span, state, first } => {
                Diagnostic::new(code, span, format!("a second action in state {state}"))
                    .with_label("ignored")
                    .with_secondary(first, "the state's action")
                    .with_help("a state has at most one action: the one taken from it")
            }
            Demo2CodeFinding::StraightQuotes {
                span,
                literal,
                quote,
                call,
                others,
            } => {
                let mut d = Diagnostic::new(
                    code,
                    span,
                    format!("`{literal}` is quoted with `{quote}`; Demo2Code quotes names with backticks"),
                )
                .with_label("read as a name")
                .with_help(format!("write `{}`", with_backticks(&call)));
                for o in others {
                    d = d.with_secondary(o, "also quoted so");
                }
                warning(d)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::import::video2demo::CallArg;

    fn at(start: usize, end: usize) -> Span {
        Span::new(FileId(0), start, end)
    }

    #[test]
    fn states_that_skip_say_which_are_missing_as_a_warning() {
        let d = Demo2CodeFinding::OutOfOrder {
            span: at(20, 27),
            number: 6,
            previous: 2,
            previous_span: at(0, 7),
        }
        .diagnostic();
        assert_eq!(d.code, Code::StepOrder);
        assert_eq!(d.severity, Severity::Warning);
        assert_eq!(d.message, "state 6 follows state 2: states 3–5 are missing");
        assert_eq!(d.labels.len(), 1);
        assert_eq!(d.labels[0].span, at(0, 7));
        assert_eq!(d.labels[0].message, "the state before it");
        let d = Demo2CodeFinding::HeaderWithoutColon {
            span: at(0, 7),
            number: None,
        }
        .diagnostic();
        assert_eq!(d.message, "the header `State …` has no `:`");
        assert_eq!(d.help.as_deref(), Some("write `State …:`"));
    }

    #[test]
    fn straight_quotes_are_rewritten_with_backticks_and_a_verb_alone_is_no_relation() {
        let arg = |value: &str, quote: Option<char>, r: std::ops::Range<usize>| CallArg {
            value: value.into(),
            range: r.clone(),
            quote,
            literal: r,
        };
        let call = CallText {
            negated: true,
            name: "in".into(),
            name_range: 4..6,
            args: vec![arg("a", Some('"'), 7..10), arg("b", None, 12..13)],
            range: 0..14,
            typographic: Vec::new(),
        };
        let d = Demo2CodeFinding::StraightQuotes {
            span: at(7, 10),
            literal: "\"a\"".into(),
            quote: '"',
            call,
            others: vec![at(12, 15)],
        }
        .diagnostic();
        assert_eq!(d.severity, Severity::Warning);
        assert_eq!(
            d.message,
            "`\"a\"` is quoted with `\"`; Demo2Code quotes names with backticks"
        );
        assert_eq!(d.help.as_deref(), Some("write `not in(`a`, b)`"));
        assert_eq!(d.labels[0].message, "also quoted so");
        let d = Demo2CodeFinding::Sentence {
            span: at(4, 6),
            problem: SentenceProblem::VerbOnly("has".into()),
        }
        .diagnostic();
        assert_eq!(d.code, Code::CodeSyntax);
        assert_eq!(d.message, "expected a relation after `has`");
        assert_eq!(d.primary_label.as_deref(), Some("not a state sentence"));
        assert_eq!(d.help.as_deref(), Some(FORMS));
    }
}
