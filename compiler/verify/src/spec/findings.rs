//! What comparing a plan with a demonstration finds, as data
//! ([`SpecFinding`]), and the one place it is worded
//! ([`SpecFinding::diagnostic`]): the comparison (`spec::check_against_demo`)
//! decides what differs; this module says it. The codes' explanations are
//! in `grasp_compiler::codes`.

use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::Diagnostic;
use grasp_compiler::source::Span;

pub use crate::plan::findings::StepAt;

/// A demonstrated action as a finding names it.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionAt {
    /// The action's span in the demonstration.
    pub span: Span,
    /// The action as written (`pick_up(corn)`).
    pub shown: String,
    /// The number of its timestep.
    pub timestep: u32,
}

/// An observed fact the plan's state contradicts, in the words of the
/// finding.
#[derive(Debug, Clone, PartialEq)]
pub enum Contradicted {
    /// A spatial relation between two objects (`rel`: its words, `left
    /// of`), said from the side of the object the step moves when it is
    /// one of them.
    Relation {
        /// The step moves `a` (`puts`), or not (`leaves`).
        moves_it: bool,
        /// The two objects' names.
        a: String,
        /// The second object's name.
        b: String,
        /// The relation's words.
        rel: String,
        /// The demonstration says the relation does not hold.
        negated: bool,
        /// What holds between the two in the plan's state instead, in the
        /// vocabulary's words, if any.
        instead: Option<String>,
    },
    /// Any other fact, as written.
    Fact {
        /// The fact as written.
        shown: String,
        /// The demonstration says the fact does not hold.
        negated: bool,
    },
}

/// What comparing a plan with a demonstration finds.
#[derive(Debug, Clone, PartialEq)]
pub enum SpecFinding {
    /// W0701: the scene does not place every object, so the plan's states
    /// are not known and nothing is compared.
    NoScene {
        /// The demonstration.
        demo: Span,
    },
    /// E0605: the demonstration's first state has facts that are false in
    /// the task's scene, so it is not used.
    SceneMismatch {
        /// The first such fact, as written, and where.
        fact: (Span, String),
        /// The others.
        others: Vec<Span>,
        /// Where the scene puts the first fact's objects.
        objects: Vec<Span>,
    },
    /// W0701: the plan's ideal run stops at `step` (`why`), so the steps
    /// from there are not compared.
    ComparedBefore {
        /// The step the run stops at.
        step: StepAt,
        /// Why it stops.
        why: String,
    },
    /// E0701: a step aligned with an action it does not do.
    ActionMismatch {
        /// The step.
        step: StepAt,
        /// The step as written (`place(corn, left, carrot)`).
        step_shown: String,
        /// The action.
        action: ActionAt,
    },
    /// E0702: an observed fact the plan's state after `step` contradicts.
    StateMismatch {
        /// The step.
        step: StepAt,
        /// The observation's timestep.
        timestep: u32,
        /// The fact is from the timestep's `start:` (else its `end:`).
        at_start: bool,
        /// The first contradicted fact.
        contradicted: Contradicted,
        /// Where it is observed.
        observed: Span,
        /// The next contradicted facts (at most five), as written, and
        /// where.
        others: Vec<(Span, String)>,
        /// How many more there are.
        more: usize,
    },
    /// E0703: an action no plan step does.
    StepMissing {
        /// The action.
        action: ActionAt,
        /// The last step aligned before it, if any, and whether the plan
        /// ends there.
        after: Option<(StepAt, bool)>,
        /// With no step before it: the plan's first step, if any.
        before: Option<Span>,
    },
    /// E0704: a step the demonstration does not do.
    StepExtra {
        /// The step.
        step: StepAt,
        /// The step as written.
        step_shown: String,
        /// Where the demonstration goes on, if anywhere.
        goes_on: Option<Span>,
    },
    /// W0701: timesteps of a demonstration without actions that were not
    /// compared.
    NotPlaced {
        /// The demonstration's first timestep.
        first: Span,
        /// How many were not compared.
        not_placed: usize,
        /// How many timesteps there are.
        timesteps: usize,
    },
    /// W0701: a demonstration given with `--demo` that is not compared at
    /// all: it holds none, or has errors of its own.
    Unusable {
        /// The plan's first step.
        plan: Span,
        /// Whether the file holds no demonstration (else it has errors).
        empty: bool,
    },
    /// W0701: facts with no meaning in the world, or not about the scene's
    /// objects, which were not compared.
    Ignored {
        /// How many.
        count: usize,
        /// The first (where, and why), then up to five more.
        facts: Vec<(Span, String)>,
    },
}

impl SpecFinding {
    /// The finding's code.
    pub fn code(&self) -> Code {
        match self {
            SpecFinding::NoScene { .. }
            | SpecFinding::ComparedBefore { .. }
            | SpecFinding::NotPlaced { .. }
            | SpecFinding::Unusable { .. }
            | SpecFinding::Ignored { .. } => Code::DemoNotCompared,
            SpecFinding::SceneMismatch { .. } => Code::DemoSceneMismatch,
            SpecFinding::ActionMismatch { .. } => Code::DemoActionMismatch,
            SpecFinding::StateMismatch { .. } => Code::DemoStateMismatch,
            SpecFinding::StepMissing { .. } => Code::DemoStepMissing,
            SpecFinding::StepExtra { .. } => Code::DemoStepExtra,
        }
    }

    /// The finding in words: one arm per finding, the stage's words in
    /// one place (long as a table is, not as logic).
    pub fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        match self {
            SpecFinding::NoScene { demo } => Diagnostic::new(
                code,
                demo,
                "the demonstration is not compared with the plan: the scene gives no position for some object",
            )
            .with_label("not compared")
            .with_help("a demonstration is a record of one run in the task's scene; give every object an `at`"),
            SpecFinding::SceneMismatch {
                fact: (span, shown),
                others,
                objects,
            } => {
                let mut d = Diagnostic::new(
                    code,
                    span,
                    format!("the demonstration starts with `{shown}`, which is false in the task's scene"),
                )
                .with_label("not so in the scene")
                .with_help("the demonstration is not used as the plan's specification: it does not start from this scene (or it misread it)");
                for r in others {
                    d = d.with_secondary(r, "not so in the scene either");
                }
                for o in objects {
                    d = d.with_secondary(o, "where the scene puts it");
                }
                d
            }
            SpecFinding::ComparedBefore { step, why } => Diagnostic::new(
                code,
                step.span,
                format!(
                    "the demonstration is compared with steps before {} only",
                    step.number
                ),
            )
            .with_label("not compared from here")
            .with_help(why)
            .at_step(step.number),
            SpecFinding::ActionMismatch {
                step,
                step_shown,
                action,
            } => Diagnostic::new(
                code,
                step.span,
                format!(
                    "step {} is `{step_shown}`; at timestep {} the demonstration does `{}`",
                    step.number, action.timestep, action.shown
                ),
            )
            .with_label("not what the demonstration does here")
            .with_secondary(action.span, "the demonstrated action")
            .at_step(step.number),
            SpecFinding::StateMismatch {
                step,
                timestep,
                at_start,
                contradicted,
                observed,
                others,
                more,
            } => {
                let when = if at_start {
                    format!("at the start of timestep {timestep}")
                } else {
                    format!("at timestep {timestep}")
                };
                let message = contradiction(step.number, &contradicted, &when);
                let mut d = Diagnostic::new(code, step.span, message)
                    .with_label(format!("the plan's state after step {}", step.number))
                    .with_secondary(observed, format!("observed {when}"));
                for (sp, s) in others {
                    d = d.with_secondary(
                        sp,
                        format!("`{s}` is not so after step {} either", step.number),
                    );
                }
                if more > 0 {
                    d = d.with_help(format!(
                        "{more} more observed facts are not so after step {}",
                        step.number
                    ));
                }
                d.at_step(step.number)
            }
            SpecFinding::StepMissing {
                action,
                after,
                before,
            } => {
                let message = match after {
                    Some((s, true)) => format!(
                        "the plan ends at step {}; the demonstration goes on with `{}` at timestep {}",
                        s.number, action.shown, action.timestep
                    ),
                    _ => format!(
                        "no plan step does `{}`, which the demonstration does at timestep {}",
                        action.shown, action.timestep
                    ),
                };
                let d = Diagnostic::new(code, action.span, message).with_label("the plan skips this");
                match (after, before) {
                    (Some((s, _)), _) => d.with_secondary(s.span, "after this step"),
                    (None, Some(first)) => d.with_secondary(first, "before this step"),
                    (None, None) => d,
                }
            }
            SpecFinding::StepExtra {
                step,
                step_shown,
                goes_on,
            } => {
                let mut d = Diagnostic::new(
                    code,
                    step.span,
                    format!(
                        "step {} (`{step_shown}`) does nothing the demonstration does",
                        step.number
                    ),
                )
                .with_label("not in the demonstration");
                if let Some(near) = goes_on {
                    d = d.with_secondary(near, "the demonstration goes on here");
                }
                d.at_step(step.number)
            }
            SpecFinding::NotPlaced {
                first,
                not_placed,
                timesteps,
            } => Diagnostic::new(
                code,
                first,
                format!(
                    "the demonstration has no actions: {not_placed} of its {timesteps} timesteps {} not compared with the plan (its first state is compared with the scene, its last with the plan's final state)",
                    if not_placed == 1 { "is" } else { "are" }
                ),
            )
            .with_label("timesteps without actions")
            .with_help("timesteps are aligned with plan steps by their actions; a trace of states alone is compared by its end"),
            SpecFinding::Unusable { plan, empty } => Diagnostic::new(
                code,
                plan,
                "the plan is not compared with the demonstration",
            )
            .with_label("not compared")
            .with_help(if empty {
                "the demonstration file holds no demonstration"
            } else {
                "the demonstration has errors of its own (above)"
            }),
            SpecFinding::Ignored { count, facts } => {
                let mut facts = facts.into_iter();
                let (span, first) = facts.next().unwrap_or_default();
                let mut d = Diagnostic::new(
                    code,
                    span,
                    format!(
                        "{count} of the demonstration's facts {} not compared with the plan: {first}",
                        if count == 1 { "is" } else { "are" }
                    ),
                )
                .with_label("not compared");
                for (s, why) in facts {
                    d = d.with_secondary(s, why);
                }
                d.with_help(
                    "only facts about the scene's objects, in words the world defines (see `std::tabletop`), are compared; the others are ignored",
                )
            }
        }
    }
}

/// "step 4 puts `corn` right of `carrot`; the demonstration shows it left
/// of `carrot` at timestep 4".
fn contradiction(step: u32, c: &Contradicted, when: &str) -> String {
    match c {
        Contradicted::Relation {
            moves_it,
            a,
            b,
            rel,
            negated,
            instead,
        } => {
            let verb = if *moves_it { "puts" } else { "leaves" };
            let plan_side = if *negated {
                format!("`{a}` {rel} `{b}`")
            } else if let Some(first) = instead {
                format!("`{a}` {first} `{b}`")
            } else {
                format!("`{a}` not {rel} `{b}`")
            };
            let demo_side = if *negated {
                format!("not {rel} `{b}`")
            } else {
                format!("{rel} `{b}`")
            };
            format!("step {step} {verb} {plan_side}; the demonstration shows it {demo_side} {when}")
        }
        Contradicted::Fact { shown, negated } => format!(
            "after step {step} `{shown}` is {} in the plan's state; the demonstration shows `{shown}` {when}",
            if *negated { "true" } else { "false" },
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use grasp_compiler::source::FileId;

    #[test]
    fn each_finding_is_worded_with_its_code() {
        let span = Span::point(FileId(0), 0);
        let step = StepAt { span, number: 4 };
        let action = ActionAt {
            span,
            shown: "pick_up(corn)".into(),
            timestep: 3,
        };
        let relation = Contradicted::Relation {
            moves_it: true,
            a: "corn".into(),
            b: "carrot".into(),
            rel: "left of".into(),
            negated: false,
            instead: Some("right of".into()),
        };
        let findings = [
            SpecFinding::NoScene { demo: span },
            SpecFinding::SceneMismatch {
                fact: (span, "is_on_top_of(a, b)".into()),
                others: vec![span],
                objects: vec![span],
            },
            SpecFinding::ComparedBefore {
                step,
                why: "the run stops".into(),
            },
            SpecFinding::ActionMismatch {
                step,
                step_shown: "pick(corn)".into(),
                action: action.clone(),
            },
            SpecFinding::StateMismatch {
                step,
                timestep: 4,
                at_start: false,
                contradicted: relation,
                observed: span,
                others: Vec::new(),
                more: 0,
            },
            SpecFinding::StepMissing {
                action: action.clone(),
                after: Some((step, true)),
                before: None,
            },
            SpecFinding::StepExtra {
                step,
                step_shown: "pick(corn)".into(),
                goes_on: None,
            },
            SpecFinding::NotPlaced {
                first: span,
                not_placed: 1,
                timesteps: 3,
            },
            SpecFinding::Ignored {
                count: 1,
                facts: vec![(span, "`x(a)`: no meaning".into())],
            },
        ];
        for f in findings {
            let code = f.code();
            let d = f.clone().diagnostic();
            assert_eq!(d.code, code, "{f:?}");
            if let SpecFinding::StateMismatch { .. } = f {
                assert_eq!(
                    d.message,
                    "step 4 puts `corn` right of `carrot`; the demonstration shows it left of `carrot` at timestep 4"
                );
                assert_eq!(d.step, Some(4));
            }
        }
    }
}
