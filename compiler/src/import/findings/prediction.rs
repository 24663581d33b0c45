//! What the LongVIL prediction reader finds (the prediction's shape, its
//! names, its sentences and calls, how its plan and code line up), as data,
//! and the one place it is worded. A `close` field is the help of a close
//! match (`did_you_mean`), when there is one.

use crate::codes::Code;
use crate::diagnostic::{plural, Diagnostic};
use crate::import::text::or_list;
use crate::source::Span;

/// How plan sentences are written: the help of every finding about one.
pub(crate) const SENTENCE_FORMS: &str = "plan sentences read like `A hand picks up X and then places it in front of Y.`: \
picking is `picks [up] X` (or `grasps`, `grabs`, `takes`, `lifts`), placing is `places [it] WHERE Y` \
(or `puts`, `moves`, `sets`, `drops`, `stacks`, `lays`), and `opens X`, `closes X`; \
WHERE is `in front of`, `behind`, `to the left of`, `to the right of`, `on top of`/`on`/`onto`, or `into`/`in`/`inside`; \
a sentence may hold one clause or several joined by `and`, `then`, `,` or `.`";

/// The layouts of a prediction: the help of every shape finding (E0111).
pub(crate) const PREDICTION_FIELDS: &str = "a LongVIL prediction has `action_sequences` (one sentence per step) and `code` (one string per sentence); \
bundled with its task it is `{\"task\": {…}, \"prediction\": {…}}`, or the task's fields plus `predicted_action_sequences` and `predicted_code`";

/// The actions a plan entry written as a call may use.
const CALL_FORMS: &str = "LongVIL actions are `pick('object')`, `place('reference', 'direction')` (it places the object picked last), `open('object')` and `close('object')`";

/// What a list of the prediction holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Entries {
    /// The plan: sentences.
    Sentences,
    /// The code: code strings.
    CodeStrings,
}

impl Entries {
    /// The entries, as the list's message names them.
    fn list(self) -> &'static str {
        match self {
            Entries::Sentences => "sentences",
            Entries::CodeStrings => "code strings",
        }
    }

    /// What an entry of the list `key` is, as the finding of an entry that
    /// is not a string says it
    /// ([`ShapeFindings::string_entry`](crate::import::json::ShapeFindings::string_entry)).
    pub(crate) fn what(self, key: &str) -> String {
        match self {
            Entries::Sentences => format!("the entries of `{key}` are sentences (strings)"),
            Entries::CodeStrings => format!("the entries of `{key}` are code strings"),
        }
    }
}

/// Why more than one object could be meant by a name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Ambiguity {
    /// Several objects are spelled like it (ignoring case, spaces, hyphens).
    Spelling,
    /// More than one object's name starts or ends with it.
    PartOfName,
}

/// How a name was taken as an object's without being written as it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Approximation {
    /// It is spelled like the name (ignoring case, spaces and hyphens).
    Spelling,
    /// It is part of the name, and of no other object's.
    PartOfName,
    /// The name is part of it, and no other object's name is.
    NameInside,
}

/// Why a plan sentence cannot be read, as the sentence reader finds it.
/// A `found` field is the word where something else belongs (its first 30
/// characters), `None` at the end of the sentence.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Unreadable {
    /// The sentence has no words.
    Empty,
    /// It has words but names no action.
    NoAction,
    /// Where a clause's verb belongs stands something else.
    NotAVerb {
        /// The subject and connectives before it, if any.
        after: Option<String>,
        /// What stands there.
        found: Option<String>,
    },
    /// A verb with no object after it.
    NoObject {
        /// The verb as written.
        verb: String,
        /// What stands after it.
        found: Option<String>,
    },
    /// A placing verb with no placement after it.
    NoPlacement {
        /// The verb as written.
        verb: String,
        /// What stands where the placement belongs.
        found: Option<String>,
    },
    /// Words between `it` and the placement.
    NotAPlacement {
        /// The verb as written.
        verb: String,
        /// The first of the words.
        found: Option<String>,
    },
    /// A placement with no reference object after it.
    NoReference {
        /// The placement as written (`in front of`).
        relation: String,
        /// What stands after it.
        found: Option<String>,
    },
    /// A placing before anything is picked.
    NothingHeld,
}

/// `found` as a message says it.
fn found_word(found: &Option<String>) -> String {
    match found {
        Some(w) => format!("`{w}`"),
        None => "the end of the sentence".to_string(),
    }
}

impl Unreadable {
    /// What went wrong, as the end of the finding's message.
    pub(crate) fn message(&self) -> String {
        match self {
            Unreadable::Empty => "the sentence is empty".to_string(),
            Unreadable::NoAction => "it names no action".to_string(),
            Unreadable::NotAVerb { after, found } => {
                let after = match after {
                    Some(a) => format!(" after `{a}`"),
                    None => String::new(),
                };
                format!(
                    "expected an action such as `picks up`, `places`, `opens` or `closes`{after}, found {}",
                    found_word(found)
                )
            }
            Unreadable::NoObject { verb, found } => format!(
                "expected the object after `{verb}`, found {}",
                found_word(found)
            ),
            Unreadable::NoPlacement { verb, found } => format!(
                "expected where `{verb}` puts it (`in front of`, `behind`, `to the left of`, `to the right of`, `on top of`, `into`), found {}",
                found_word(found)
            ),
            Unreadable::NotAPlacement { verb, found } => format!(
                "expected where `{verb}` puts it, found {}",
                found_word(found)
            ),
            Unreadable::NoReference { relation, found } => format!(
                "expected the reference object after `{relation}`, found {}",
                found_word(found)
            ),
            Unreadable::NothingHeld => {
                "nothing is held here: no object was picked before this place".to_string()
            }
        }
    }

    /// The label where it went wrong.
    fn label(&self) -> &'static str {
        match self {
            Unreadable::Empty | Unreadable::NoAction => "no action here",
            Unreadable::NotAVerb { .. } => "not an action this importer reads",
            Unreadable::NoObject { .. } => "the object is missing",
            Unreadable::NoPlacement { .. } => "no placement here",
            Unreadable::NotAPlacement { .. } => "not a placement",
            Unreadable::NoReference { .. } => "the reference object is missing",
            Unreadable::NothingHeld => "what is placed? nothing was picked up before",
        }
    }
}

/// What the prediction reader finds.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum PredictionFinding {
    /// E0111: the file is no JSON object.
    NotAnObject {
        /// The value.
        span: Span,
        /// What it is.
        found: &'static str,
    },
    /// E0111: the `prediction` field is no object.
    PredictionNotAnObject {
        /// The value.
        span: Span,
        /// What it is.
        found: &'static str,
    },
    /// E0111: the bundled `task` is no object.
    TaskNotAnObject {
        /// The value.
        span: Span,
        /// What it is.
        found: &'static str,
    },
    /// E0111: the prediction has neither a plan nor code.
    NoFields {
        /// The opening of the prediction's object.
        span: Span,
        /// The plan's key in this layout.
        plan_key: String,
        /// The code's key in this layout.
        code_key: String,
    },
    /// E0111: the plan or the code is neither a list nor a string.
    NotAList {
        /// The value.
        span: Span,
        /// Its key.
        key: String,
        /// What its entries must be.
        entries: Entries,
        /// What it is.
        found: &'static str,
    },
    /// W0103: no task, so the objects are the names the prediction uses.
    NoTask {
        /// The opening of the file's object.
        span: Span,
    },
    /// E0201: a name too long to be an object's, naming none.
    NameTooLong {
        /// The name.
        span: Span,
        /// Its first characters.
        shown: String,
        /// How many characters it has.
        chars: usize,
        /// How many an object's name has at most.
        max: usize,
    },
    /// E0201: a name that could be more than one object.
    AmbiguousName {
        /// The name.
        span: Span,
        /// As written (trimmed).
        written: String,
        /// Some of the objects it could be.
        candidates: Vec<String>,
        /// How many more it could be.
        more: usize,
        /// Why.
        why: Ambiguity,
    },
    /// E0201: a name that is no object of the task.
    UnknownObject {
        /// The name.
        span: Span,
        /// As written (trimmed).
        written: String,
        /// The task's first objects (at most twelve), none when it lists none.
        objects: Vec<String>,
        /// The task has more objects than `objects`.
        more: bool,
        /// A close match.
        close: Option<String>,
    },
    /// W0102: a name taken as an object's it is not written as.
    Approximate {
        /// Its first use.
        span: Span,
        /// Its further uses that are labelled.
        others: Vec<Span>,
        /// As written.
        written: String,
        /// The object's name.
        target: String,
        /// How it was matched.
        how: Approximation,
        /// The objects come from the task (else from the prediction).
        from_task: bool,
        /// How many times it is used.
        count: usize,
    },
    /// E0114: a plan that is an empty list.
    EmptyPlan {
        /// The list.
        span: Span,
    },
    /// E0114: a plan sentence that cannot be read.
    BadSentence {
        /// The sentence, trimmed.
        span: Span,
        /// Its number, from 1.
        index: usize,
        /// Why.
        problem: Unreadable,
        /// Where in the sentence, unless that is the whole sentence.
        at: Option<Span>,
    },
    /// W0101: a remark in brackets, ignored.
    Remark {
        /// The remark.
        span: Span,
    },
    /// E0114: a call entry that is not a single call. Carries the Python
    /// reader's first message, when it had one.
    NotACall {
        /// The entry, trimmed.
        span: Span,
        /// The Python reader's first message.
        reason: Option<String>,
    },
    /// E0114: a call of no LongVIL action.
    UnknownAction {
        /// The callee.
        span: Span,
        /// Its name.
        action: String,
    },
    /// E0114: an action called with the wrong arguments.
    WrongArguments {
        /// The call.
        span: Span,
        /// The action.
        action: String,
        /// How many quoted arguments it takes.
        expected: usize,
        /// How many it was given.
        found: usize,
    },
    /// E0114: `place` with nothing picked before it.
    PlaceWithoutPick {
        /// The callee.
        span: Span,
    },
    /// E0209: a code entry with another number of steps than its sentence.
    EntryStepMismatch {
        /// The code entry.
        span: Span,
        /// The entry's number, from 1.
        number: usize,
        /// Its action steps.
        code_steps: usize,
        /// The sentence.
        sentence: Span,
        /// The steps it describes.
        plan_steps: usize,
    },
    /// E0209: a plan and code with different numbers of steps.
    StepMismatch {
        /// The code.
        span: Span,
        /// The plan, when it is given as a field.
        plan: Option<Span>,
        /// How many sentences.
        sentences: usize,
        /// How many plan steps.
        plan_steps: usize,
        /// How many code entries.
        code_entries: usize,
        /// How many code steps.
        code_steps: usize,
    },
}

impl PredictionFinding {
    /// Its code.
    pub(crate) fn code(&self) -> Code {
        match self {
            PredictionFinding::NotAnObject { .. }
            | PredictionFinding::PredictionNotAnObject { .. }
            | PredictionFinding::TaskNotAnObject { .. }
            | PredictionFinding::NoFields { .. }
            | PredictionFinding::NotAList { .. } => Code::JsonShape,
            PredictionFinding::NoTask { .. } => Code::NoTask,
            PredictionFinding::NameTooLong { .. }
            | PredictionFinding::AmbiguousName { .. }
            | PredictionFinding::UnknownObject { .. } => Code::UnknownName,
            PredictionFinding::Approximate { .. } => Code::ApproximateName,
            PredictionFinding::EmptyPlan { .. }
            | PredictionFinding::BadSentence { .. }
            | PredictionFinding::NotACall { .. }
            | PredictionFinding::UnknownAction { .. }
            | PredictionFinding::WrongArguments { .. }
            | PredictionFinding::PlaceWithoutPick { .. } => Code::BadAction,
            PredictionFinding::Remark { .. } => Code::Normalised,
            PredictionFinding::EntryStepMismatch { .. }
            | PredictionFinding::StepMismatch { .. } => Code::StepMismatch,
        }
    }

    /// The finding, worded: one arm per finding.
    pub(crate) fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        let shape = |span: Span, message: String, label: &str| {
            Diagnostic::new(code, span, message)
                .with_label(label.to_string())
                .with_help(PREDICTION_FIELDS)
        };
        let call = |span: Span, message: String, label: &str| {
            Diagnostic::new(code, span, message)
                .with_label(label.to_string())
                .with_help(CALL_FORMS)
        };
        match self {
            PredictionFinding::NotAnObject { span, found } => shape(
                span,
                format!("a LongVIL prediction is a JSON object, found {found}"),
                "expected an object",
            ),
            PredictionFinding::PredictionNotAnObject { span, found } => shape(
                span,
                format!("`prediction` must be an object, found {found}"),
                "expected an object",
            ),
            PredictionFinding::TaskNotAnObject { span, found } => shape(
                span,
                format!("`task` must be an object, found {found}"),
                "expected a LongVIL task object",
            ),
            PredictionFinding::NoFields {
                span,
                plan_key,
                code_key,
            } => shape(
                span,
                format!("the prediction has neither `{plan_key}` nor `{code_key}`"),
                "no prediction fields in this object",
            ),
            PredictionFinding::NotAList {
                span,
                key,
                entries,
                found,
            } => shape(
                span,
                format!("`{key}` must be a list of {}, found {found}", entries.list()),
                "expected a list of strings",
            ),
            PredictionFinding::NoTask { span } => Diagnostic::new(
                code,
                span,
                "no task: the objects are the names the prediction uses, and their positions are unknown",
            )
            .with_label("a prediction without its task")
            .with_help("give the task file (its `object_list` and `positions`), or bundle it: `{\"task\": {…}, \"prediction\": {…}}`"),
            PredictionFinding::NameTooLong {
                span,
                shown,
                chars,
                max,
            } => Diagnostic::new(
                code,
                span,
                format!("unknown object `{shown}…`: a name of {chars} characters"),
            )
            .with_label(format!("object names are at most {max} characters"))
            .with_help("the sentence names no object of the task; write the object's name once"),
            PredictionFinding::AmbiguousName {
                span,
                written,
                candidates,
                more,
                why,
            } => {
                let mut cands: Vec<String> =
                    candidates.iter().map(|c| format!("`{c}`")).collect();
                if more > 0 {
                    cands.push(format!("{more} more"));
                }
                let how = match why {
                    Ambiguity::Spelling => "several objects are spelled like it",
                    Ambiguity::PartOfName => "more than one object's name starts or ends with it",
                };
                Diagnostic::new(code, span, format!("unknown object `{written}`"))
                    .with_label(format!("could be {}", or_list(&cands)))
                    .with_help(format!(
                        "{how} ({}); write the object's full name",
                        cands.join(", ")
                    ))
            }
            PredictionFinding::UnknownObject {
                span,
                written,
                objects,
                more,
                close,
            } => {
                let all = if objects.is_empty() {
                    "the task lists no objects".to_string()
                } else {
                    let listed: Vec<String> = objects.iter().map(|n| format!("`{n}`")).collect();
                    let more = if more { ", …" } else { "" };
                    format!("the task's objects are {}{more}", listed.join(", "))
                };
                let d = Diagnostic::new(code, span, format!("unknown object `{written}`"))
                    .with_label("not an object of the task");
                match close {
                    Some(h) => d.with_help(format!("{h} {all}")),
                    None => d.with_help(all),
                }
            }
            PredictionFinding::Approximate {
                span,
                others,
                written,
                target,
                how,
                from_task,
                count,
            } => {
                let source = if from_task {
                    "the task"
                } else {
                    "the prediction"
                };
                let why = match how {
                    Approximation::Spelling => format!(
                        "names are compared ignoring case, spaces and hyphens; {source} writes `{target}`"
                    ),
                    Approximation::PartOfName => format!(
                        "`{written}` is only part of a name; `{target}` is the only object of {source} whose name starts or ends with it"
                    ),
                    Approximation::NameInside => format!(
                        "{source} has no `{written}`; `{target}` is the only object whose name starts or ends it"
                    ),
                };
                let mut d = Diagnostic::new(code, span, format!("`{written}` taken as `{target}`"))
                    .with_label(format!("read as `{target}`"));
                for s in others {
                    d = d.with_secondary(s, "here too");
                }
                let times = if count > 1 {
                    format!(" (used {count} times)")
                } else {
                    String::new()
                };
                d.with_help(format!("{why}{times}"))
            }
            PredictionFinding::EmptyPlan { span } => {
                Diagnostic::new(code, span, "the prediction describes no actions")
                    .with_label("an empty plan")
                    .with_help(SENTENCE_FORMS)
            }
            PredictionFinding::BadSentence {
                span,
                index,
                problem,
                at,
            } => {
                let mut d = Diagnostic::new(
                    code,
                    span,
                    format!("cannot read plan sentence {index}: {}", problem.message()),
                )
                .with_label(format!("sentence {index}"));
                if let Some(at) = at {
                    d = d.with_secondary(at, problem.label());
                }
                d.with_help(SENTENCE_FORMS)
            }
            PredictionFinding::Remark { span } => Diagnostic::new(
                code,
                span,
                "a remark in brackets is not part of the plan; ignored",
            )
            .with_label("ignored"),
            PredictionFinding::NotACall { span, reason } => call(
                span,
                "an action must be a call such as `pick('green cuboid')`".to_string(),
                reason.as_deref().unwrap_or("not a single call"),
            ),
            PredictionFinding::UnknownAction { span, action } => call(
                span,
                format!("unknown plan action `{action}`"),
                "not a LongVIL action",
            ),
            PredictionFinding::WrongArguments {
                span,
                action,
                expected,
                found,
            } => call(
                span,
                format!("`{action}` takes {expected} quoted argument(s); found {found}"),
                "wrong arguments",
            ),
            PredictionFinding::PlaceWithoutPick { span } => call(
                span,
                "`place` with no `pick` before it: nothing is held".to_string(),
                "the placed object is the one picked last",
            ),
            PredictionFinding::EntryStepMismatch {
                span,
                number,
                code_steps,
                sentence,
                plan_steps,
            } => Diagnostic::new(
                code,
                span,
                format!(
                    "code entry {number} has {} but sentence {number} describes {}",
                    plural(code_steps, "action step"),
                    plural(plan_steps, "step")
                ),
            )
            .with_label(format!("{} here", plural(code_steps, "step")))
            .with_secondary(sentence, format!("{} here", plural(plan_steps, "step")))
            .with_help("each code string implements its sentence: one `pick()`, `place()`, `open()` or `close()` per step"),
            PredictionFinding::StepMismatch {
                span,
                plan,
                sentences,
                plan_steps,
                code_entries,
                code_steps,
            } => {
                let mut d = Diagnostic::new(
                    code,
                    span,
                    format!(
                        "the prediction has {} ({}) but {} ({})",
                        plural(sentences, "sentence"),
                        plural(plan_steps, "plan step"),
                        plural(code_entries, "code entry"),
                        plural(code_steps, "code step"),
                    ),
                )
                .with_label(plural(code_entries, "code entry"));
                if let Some(p) = plan {
                    d = d.with_secondary(p, plural(sentences, "sentence"));
                }
                d.with_help(
                    "give one code string per sentence, each with the steps its sentence describes",
                )
            }
        }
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
    fn an_ambiguous_name_lists_its_candidates_and_how_many_more() {
        let d = PredictionFinding::AmbiguousName {
            span: at(3, 7),
            written: "cube".to_string(),
            candidates: vec!["red cube".to_string(), "blue cube".to_string()],
            more: 2,
            why: Ambiguity::PartOfName,
        }
        .diagnostic();
        assert_eq!(d.code, Code::UnknownName);
        assert_eq!(d.message, "unknown object `cube`");
        assert_eq!(
            d.primary_label.as_deref(),
            Some("could be `red cube`, `blue cube` or 2 more")
        );
        assert_eq!(
            d.help.as_deref(),
            Some("more than one object's name starts or ends with it (`red cube`, `blue cube`, 2 more); write the object's full name")
        );
    }

    #[test]
    fn a_name_with_an_object_inside_is_a_warning_that_counts_its_uses() {
        let d = PredictionFinding::Approximate {
            span: at(0, 4),
            others: vec![at(10, 14), at(20, 24)],
            written: "the big mug".to_string(),
            target: "mug".to_string(),
            how: Approximation::NameInside,
            from_task: false,
            count: 5,
        }
        .diagnostic();
        assert!(!d.is_error());
        assert_eq!(d.message, "`the big mug` taken as `mug`");
        assert_eq!(d.primary_label.as_deref(), Some("read as `mug`"));
        let labels: Vec<(Span, &str)> = d
            .labels
            .iter()
            .map(|l| (l.span, l.message.as_str()))
            .collect();
        assert_eq!(labels, [(at(10, 14), "here too"), (at(20, 24), "here too")]);
        assert_eq!(
            d.help.as_deref(),
            Some("the prediction has no `the big mug`; `mug` is the only object whose name starts or ends it (used 5 times)")
        );
    }

    #[test]
    fn a_code_field_of_the_wrong_type_gets_the_prediction_layouts() {
        let d = PredictionFinding::NotAList {
            span: at(1, 2),
            key: "predicted_code".to_string(),
            entries: Entries::CodeStrings,
            found: "a number",
        }
        .diagnostic();
        assert_eq!(d.code, Code::JsonShape);
        assert_eq!(
            d.message,
            "`predicted_code` must be a list of code strings, found a number"
        );
        assert_eq!(d.help.as_deref(), Some(PREDICTION_FIELDS));
    }

    #[test]
    fn a_long_word_where_a_verb_belongs_is_shown_as_found() {
        let p = Unreadable::NotAVerb {
            after: None,
            found: Some("jumps".to_string()),
        };
        assert_eq!(
            p.message(),
            "expected an action such as `picks up`, `places`, `opens` or `closes`, found `jumps`"
        );
        assert_eq!(p.label(), "not an action this importer reads");
    }
}
