//! What the checks of a demonstration find (E0601–E0604, and U0001 for
//! what they leave undecided), as data, and the
//! one place they are worded: which facts cannot hold together, and why
//! (the axioms of the unsat core).

use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::{and_list, Diagnostic};
use grasp_compiler::source::Span;

/// A fact of a demonstration as a finding quotes it: where it is, and as
/// grasp writes it (`not on_top_of(cup, box)`).
#[derive(Debug, Clone, PartialEq)]
pub struct FactAt {
    /// The fact.
    pub span: Span,
    /// Its text.
    pub text: String,
}

/// Which part of a declared action a timestep contradicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionPart {
    /// Its `pre:`, against the timestep's start.
    Pre,
    /// Its `effect:`, against the timestep's end.
    Effect,
}

/// A declared action as a finding quotes it: `name(params)` and the
/// formulas of the part it is about, as declared.
#[derive(Debug, Clone, PartialEq)]
pub struct Declared {
    /// The action's name.
    pub name: String,
    /// Its parameters' names.
    pub params: Vec<String>,
    /// The part's formulas, as declared.
    pub formulas: Vec<String>,
}

/// What the checks of a demonstration find. `rules` are what the
/// vocabulary's axioms in the unsat core say, one sentence each.
#[derive(Debug, Clone, PartialEq)]
pub enum DemoFinding {
    /// E0601: one state of a timestep cannot hold.
    Inconsistent {
        /// The timestep's number.
        timestep: u32,
        /// Its end (else its start).
        end: bool,
        /// The facts of the core, in source order (at least one).
        facts: Vec<FactAt>,
        /// The axioms of the core.
        rules: Vec<String>,
    },
    /// E0602: the end of a timestep and the start of the next disagree.
    Discontinuous {
        /// The earlier timestep's number.
        from: u32,
        /// The later one's.
        to: u32,
        /// The facts of the core at the end of `from`.
        ends: Vec<FactAt>,
        /// The facts of the core at the start of `to` (at least one).
        starts: Vec<FactAt>,
        /// The axioms of the core.
        rules: Vec<String>,
    },
    /// E0604 (`Pre`) or E0603 (`Effect`): a timestep's state contradicts
    /// its action.
    Action {
        /// The part of the action.
        part: ActionPart,
        /// The timestep's number.
        timestep: u32,
        /// The timestep's action.
        act: FactAt,
        /// The formulas of the part in the core, its arguments in place
        /// (all of the part's when the core names none).
        used: Vec<String>,
        /// The state's facts of the core.
        facts: Vec<FactAt>,
        /// The action as declared.
        declared: Declared,
        /// The axioms of the core.
        rules: Vec<String>,
    },
    /// U0001: a check the solver could not decide, or decided on a
    /// partial grounding only.
    Undecided {
        /// What the check is about.
        span: Span,
        /// The check, as its query is named.
        query: String,
        /// Why it is not decided.
        reason: String,
    },
}

/// "`a` cannot hold", "`a` and `b` cannot both hold", "… cannot all hold".
fn cannot_hold(facts: &[&FactAt]) -> String {
    let shown: Vec<String> = facts.iter().map(|f| format!("`{}`", f.text)).collect();
    match shown.len() {
        0 | 1 => format!("{} cannot hold", and_list(&shown)),
        2 => format!("{} cannot both hold", and_list(&shown)),
        _ => format!("{} cannot all hold", and_list(&shown)),
    }
}

/// The help: `first`, then what the core's axioms say, joined by "; ".
fn with_help(d: Diagnostic, mut help: Vec<String>, rules: Vec<String>) -> Diagnostic {
    help.extend(rules);
    if help.is_empty() {
        d
    } else {
        d.with_help(help.join("; "))
    }
}

impl DemoFinding {
    /// The finding's code.
    pub fn code(&self) -> Code {
        match self {
            DemoFinding::Inconsistent { .. } => Code::DemoInconsistent,
            DemoFinding::Discontinuous { .. } => Code::DemoDiscontinuous,
            DemoFinding::Action {
                part: ActionPart::Pre,
                ..
            } => Code::DemoPrecondition,
            DemoFinding::Action {
                part: ActionPart::Effect,
                ..
            } => Code::DemoEffect,
            DemoFinding::Undecided { .. } => Code::SolverUnknown,
        }
    }

    /// The finding in words; `None` when it has no fact to point at. One
    /// arm per finding (a table of words, long because the findings are
    /// many).
    pub fn diagnostic(self) -> Option<Diagnostic> {
        let code = self.code();
        match self {
            DemoFinding::Inconsistent {
                timestep,
                end,
                facts,
                rules,
            } => {
                let all: Vec<&FactAt> = facts.iter().collect();
                let (first, rest) = facts.split_first()?;
                let what = if end { "end" } else { "start" };
                let mut d = Diagnostic::new(
                    code,
                    first.span,
                    format!(
                        "the {what} of timestep {timestep} is inconsistent: {}",
                        cannot_hold(&all)
                    ),
                )
                .with_label(if rest.is_empty() {
                    "cannot hold"
                } else {
                    "this fact"
                });
                for f in rest {
                    d = d.with_secondary(f.span, "contradicts this");
                }
                Some(with_help(d, Vec::new(), rules))
            }
            DemoFinding::Discontinuous {
                from,
                to,
                ends,
                starts,
                rules,
            } => {
                let all: Vec<&FactAt> = ends.iter().chain(&starts).collect();
                let (first, rest) = starts.split_first()?;
                let mut d = Diagnostic::new(
                    code,
                    first.span,
                    format!(
                        "the end of timestep {from} and the start of timestep {to} disagree: {}",
                        cannot_hold(&all)
                    ),
                )
                .with_label(format!("the start of timestep {to} says this"));
                for f in &ends {
                    d = d.with_secondary(f.span, format!("the end of timestep {from} says this"));
                }
                for f in rest {
                    d = d.with_secondary(f.span, "and this");
                }
                let same_instant =
                    "the end of a timestep and the start of the next describe the same instant";
                Some(with_help(d, vec![same_instant.into()], rules))
            }
            DemoFinding::Action {
                part,
                timestep,
                act,
                used,
                facts,
                declared,
                rules,
            } => {
                let used: Vec<String> = used.iter().map(|u| format!("`{u}`")).collect();
                let (what, state, clause, label) = match part {
                    ActionPart::Pre => (
                        "precondition",
                        "start",
                        "pre",
                        format!("needs {}", and_list(&used)),
                    ),
                    ActionPart::Effect => (
                        "effect",
                        "end",
                        "effect",
                        format!("has the effect {}", and_list(&used)),
                    ),
                };
                let message = if facts.is_empty() {
                    format!("the {what} of `{}` contradicts the axioms", act.text)
                } else {
                    format!(
                        "the {state} of timestep {timestep} contradicts the {what} of `{}`",
                        act.text
                    )
                };
                let mut d = Diagnostic::new(code, act.span, message).with_label(label);
                for f in &facts {
                    d = d.with_secondary(f.span, format!("contradicts the {what}"));
                }
                let declaration = format!(
                    "`{}({})` is declared with `{clause}: {}`",
                    declared.name,
                    declared.params.join(", "),
                    declared.formulas.join(", ")
                );
                Some(with_help(d, vec![declaration], rules))
            }
            DemoFinding::Undecided {
                span,
                query,
                reason,
            } => Some(
                Diagnostic::new(code, span, format!("not verified: {query}"))
                    .with_label("not verified")
                    .with_help(format!("{reason}; this is not a proof")),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use grasp_compiler::source::FileId;

    fn fact(at: usize, text: &str) -> FactAt {
        FactAt {
            span: Span::new(FileId(0), at, at + 4),
            text: text.into(),
        }
    }

    #[test]
    fn facts_that_cannot_hold_together_are_counted_in_the_words() {
        let one = fact(0, "on(a, b)");
        let two = fact(10, "not on(a, b)");
        let three = fact(20, "held(a)");
        assert_eq!(cannot_hold(&[&one]), "`on(a, b)` cannot hold");
        assert_eq!(
            cannot_hold(&[&one, &two]),
            "`on(a, b)` and `not on(a, b)` cannot both hold"
        );
        assert_eq!(
            cannot_hold(&[&one, &two, &three]),
            "`on(a, b)`, `not on(a, b)` and `held(a)` cannot all hold"
        );
    }

    #[test]
    fn a_precondition_contradicted_quotes_the_declaration_and_the_axioms() {
        let d = DemoFinding::Action {
            part: ActionPart::Pre,
            timestep: 2,
            act: fact(30, "pick(cup)"),
            used: vec!["clear(cup)".into()],
            facts: vec![fact(0, "on(box, cup)")],
            declared: Declared {
                name: "pick".into(),
                params: vec!["x".into()],
                formulas: vec!["clear(x)".into()],
            },
            rules: vec!["the axiom `c` says `clear(x) <-> …`".into()],
        }
        .diagnostic();
        let Some(d) = d else {
            panic!("an action's finding always has its action to point at")
        };
        assert_eq!(d.code, Code::DemoPrecondition);
        assert_eq!(
            d.message,
            "the start of timestep 2 contradicts the precondition of `pick(cup)`"
        );
        assert_eq!(d.primary_label.as_deref(), Some("needs `clear(cup)`"));
        assert_eq!(
            d.help.as_deref(),
            Some("`pick(x)` is declared with `pre: clear(x)`; the axiom `c` says `clear(x) <-> …`")
        );
    }

    #[test]
    fn a_state_without_facts_to_point_at_gives_no_diagnostic() {
        let finding = DemoFinding::Inconsistent {
            timestep: 1,
            end: false,
            facts: Vec::new(),
            rules: Vec::new(),
        };
        assert_eq!(finding.code(), Code::DemoInconsistent);
        assert!(finding.diagnostic().is_none());
    }
}
