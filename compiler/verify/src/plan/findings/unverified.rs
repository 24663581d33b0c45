//! What the plan verifier leaves unverified (U0001), and why.

use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::Diagnostic;
use grasp_compiler::source::Span;

use super::StepAt;

/// What the plan verifier leaves unverified (U0001), and why: never
/// reported as verified.
#[derive(Debug, Clone, PartialEq)]
pub enum Unverified {
    /// The plan is beyond the verifier's size limits.
    TooLarge {
        /// The plan's first step.
        first: Span,
        /// Its steps and objects.
        size: (usize, usize),
        /// The limits on steps and objects.
        limits: (usize, usize),
    },
    /// The file's budget is spent before step `from`.
    BudgetSpent {
        /// Where it is said.
        at: Span,
        /// The first step not verified.
        from: u32,
        /// Which limit was reached.
        reason: String,
        /// The plan's steps and objects.
        size: (usize, usize),
    },
    /// A step whose formulas cannot be built (`why`); `labelled`: the
    /// span says "not verified".
    Step {
        /// The step.
        step: StepAt,
        /// Why.
        why: String,
        /// Whether the span is labelled.
        labelled: bool,
    },
    /// The code of a step whose run cannot be built.
    Code {
        /// The code step.
        code: Span,
        /// The plan step's number.
        step: u32,
        /// Why.
        why: String,
    },
    /// A declared action whose effect is outside what the verifier models:
    /// this step and the ones after it are not verified.
    EffectOutside {
        /// The step.
        step: StepAt,
        /// The action.
        action: String,
        /// The effect, and why it is outside.
        effect: (Span, String),
    },
    /// The solver could not decide whether a step's target can be free.
    TargetUndecided {
        /// The step.
        step: StepAt,
        /// What the solver's answer was.
        help: String,
    },
    /// The solver could not decide a property of a step (`query`).
    Undecided {
        /// The step.
        step: StepAt,
        /// The property.
        query: String,
        /// What the solver's answer was.
        help: String,
    },
}

impl Unverified {
    /// The finding in words (U0001): one arm per finding, the plan
    /// verifier's words for what it leaves unverified in one place (long as
    /// a table is, not as logic).
    pub fn diagnostic(self) -> Diagnostic {
        let code = Code::SolverUnknown;
        match self {
            Unverified::TooLarge {
                first,
                size: (steps, objects),
                limits: (max_steps, max_objects),
            } => Diagnostic::new(
                code,
                first,
                format!("the plan is too large to verify: {steps} steps and {objects} objects"),
            )
            .with_label("not verified")
            .with_help(format!(
                "the verifier takes up to {max_steps} plan steps and {max_objects} objects; split the task, or use `--no-verify` to typecheck only"
            )),
            Unverified::BudgetSpent {
                at,
                from,
                reason,
                size: (steps, objects),
            } => Diagnostic::new(code, at, format!("not verified from step {from} on: {reason}"))
                .with_label("not verified")
                .with_help(format!(
                    "{steps} steps and {objects} objects; raise `--budget-ms`, or split the task; nothing after this point is reported as verified"
                ))
                .at_step(from),
            Unverified::Step {
                step,
                why,
                labelled,
            } => {
                let d = Diagnostic::new(
                    code,
                    step.span,
                    format!("step {} cannot be verified", step.number),
                )
                .with_help(why);
                if labelled {
                    d.with_label("not verified")
                } else {
                    d
                }
            }
            Unverified::Code { code: span, step, why } => Diagnostic::new(
                code,
                span,
                format!("code step {step} cannot be verified"),
            )
            .with_help(why),
            Unverified::EffectOutside {
                step,
                action,
                effect: (effect, reason),
            } => Diagnostic::new(
                code,
                step.span,
                format!(
                    "step {}: the effect of `{action}` is outside what the verifier models",
                    step.number
                ),
            )
            .with_label("this step and the ones after it are not verified")
            .with_secondary(effect, "this effect")
            .with_help(format!(
                "{reason}; see `grasp explain U0001` for the effects an action may declare"
            ))
            .at_step(step.number),
            Unverified::TargetUndecided { step, help } => Diagnostic::new(
                code,
                step.span,
                format!(
                    "step {}: the solver could not decide whether the target can be free",
                    step.number
                ),
            )
            .with_label("not verified")
            .with_help(help),
            Unverified::Undecided { step, query, help } => Diagnostic::new(
                code,
                step.span,
                format!("step {}: the solver could not decide: {query}", step.number),
            )
            .with_label("not verified")
            .with_help(help),
        }
    }
}
