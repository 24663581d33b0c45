//! The plan: steps, their numbering and arguments, checked and lowered;
//! and the plan's alignment with the code.

use super::*;

impl Checker<'_> {
    pub(super) fn numbering(&mut self, numbers: &[(u32, Span)], what: &str) {
        if self.incomplete {
            return;
        }
        let mut expected = 1u32;
        for (n, span) in numbers {
            if *n != expected {
                self.push(
                    Diagnostic::new(
                        Code::StepOrder,
                        *span,
                        format!("{what} {n} is out of order"),
                    )
                    .with_label(format!("expected {what} {expected}"))
                    .with_help(format!(
                        "number the {what}s 1, 2, 3, … without gaps or repeats"
                    )),
                );
            }
            expected = n.saturating_add(1).max(expected.saturating_add(1));
        }
    }

    pub(super) fn plan(&mut self, plans: &[&ast::Plan], out: &mut ir::Program) {
        if let [first, second, ..] = plans {
            self.push(
                Diagnostic::new(Code::Duplicate, second.span, "a program has one plan")
                    .with_secondary(first.span, "the first plan"),
            );
        }
        let Some(plan) = plans.first() else { return };
        if out.name.is_none() {
            out.name = plan.name.as_ref().map(|n| n.value.clone());
        }
        let nums: Vec<(u32, Span)> = plan
            .steps
            .iter()
            .map(|s| (s.number.value, s.number.span))
            .collect();
        self.numbering(&nums, "step");
        for s in &plan.steps {
            let Some(action) = self.env.action(ActionSpace::Plan, &s.action.name) else {
                let mut d = Diagnostic::new(
                    Code::UnknownCallable,
                    s.action.span,
                    format!("unknown action `{}`", s.action.name),
                )
                .with_label("not a plan action");
                let names = self.env.action_names(ActionSpace::Plan);
                d = d.with_help(candidates_help(
                    did_you_mean(&s.action.name, names.iter().copied()),
                    &names,
                    Some("add `use std::tabletop` for `pick`, `place`, `open` and `close`"),
                    "the plan actions are",
                ));
                self.push(d);
                continue;
            };
            if action.params.len() != s.args.len() {
                let example = action
                    .params
                    .iter()
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(" ");
                self.push(
                    Diagnostic::new(
                        Code::Arity,
                        s.span,
                        format!(
                            "`{}` takes {}, but {} given",
                            action.name,
                            plural(action.params.len(), "argument"),
                            s.args.len()
                        ),
                    )
                    .with_label(format!("{} given", s.args.len()))
                    .with_help(format!(
                        "`{}` takes {}: `{} {}`",
                        action.name,
                        arg_list(&action.params),
                        action.name,
                        example
                    )),
                );
                continue;
            }
            let mut args = Vec::new();
            for (a, p) in s.args.iter().zip(&action.params) {
                match &p.ty {
                    Ty::Relation => {
                        if let Some(r) = self.relation_arg(&a.value, a.span) {
                            args.push(Arg::Relation(r));
                        }
                    }
                    Ty::Object(_) => match self.find_object(out, &a.value) {
                        Some(id) => {
                            self.check_kind(out, id, &p.ty, a.span);
                            args.push(Arg::Object(id));
                        }
                        None => self.unknown_object(out, &a.value, a.span),
                    },
                    Ty::Feature => match self.find_feature(out, &a.value) {
                        Some(id) => args.push(Arg::Feature(id)),
                        None => self.unknown_feature(out, &a.value, a.span),
                    },
                    other => self.push(Diagnostic::new(
                        Code::TypeMismatch,
                        a.span,
                        format!(
                            "plan steps name objects, relations and features; `{}` takes {}",
                            action.name,
                            other.describe()
                        ),
                    )),
                }
            }
            if args.len() == s.args.len() {
                out.plan.push(ir::PlanStep {
                    number: s.number.value,
                    action: action.name.clone(),
                    args,
                    span: s.span,
                });
            }
        }
    }
}

/// Every plan step has a code step with its number and vice versa.
pub(super) fn align(ck: &mut Checker<'_>, plans: &[&ast::Plan], codes: &[&ast::Code]) {
    match (plans.first(), codes.first()) {
        (Some(plan), Some(code)) => {
            let code_steps: BTreeSet<u32> = code.steps.iter().map(|s| s.number.value).collect();
            let plan_steps: BTreeSet<u32> = plan.steps.iter().map(|s| s.number.value).collect();
            for s in &plan.steps {
                if !code_steps.contains(&s.number.value) {
                    ck.push(
                        Diagnostic::new(
                            Code::StepMismatch,
                            s.span,
                            format!("plan step {} has no code", s.number.value),
                        )
                        .with_label("this step")
                        .with_secondary(head(code.span, "code"), "the code block")
                        .with_help(format!("add `step {} {{ … }}` to the code", s.number.value)),
                    );
                }
            }
            for s in &code.steps {
                if !plan_steps.contains(&s.number.value) {
                    ck.push(
                        Diagnostic::new(
                            Code::StepMismatch,
                            s.number.span,
                            format!("code step {} has no plan step", s.number.value),
                        )
                        .with_label("this step")
                        .with_secondary(head(plan.span, "plan"), "the plan")
                        .with_help("every code step implements the plan step with its number"),
                    );
                }
            }
        }
        (Some(plan), None) if !plan.steps.is_empty() => ck.push(
            Diagnostic::new(
                Code::Unplanned,
                head(plan.span, "plan"),
                "the plan has no code",
            )
            .with_label("this plan")
            .with_help("add a `code { step 1 { … } }` block to check the code against the plan"),
        ),
        (None, Some(code)) if !code.steps.is_empty() => ck.push(
            Diagnostic::new(
                Code::Unplanned,
                head(code.span, "code"),
                "the code has no plan",
            )
            .with_label("this code")
            .with_help("add a `plan { 1: … }` block to check the code against it"),
        ),
        _ => {}
    }
}
