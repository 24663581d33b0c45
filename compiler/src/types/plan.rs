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
                self.find(TypeFinding::OutOfOrder {
                    span: *span,
                    what: what.to_string(),
                    number: *n,
                    expected,
                });
            }
            expected = n.saturating_add(1).max(expected.saturating_add(1));
        }
    }

    pub(super) fn plan(&mut self, plans: &[&ast::Plan], out: &mut ir::Program) {
        if let [first, second, ..] = plans {
            self.find(TypeFinding::SecondPlan {
                span: second.span,
                first: first.span,
            });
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
                let names = self.env.action_names(ActionSpace::Plan);
                self.find(TypeFinding::Unknown {
                    span: s.action.span,
                    what: Unknown::Action,
                    name: s.action.name.clone(),
                    close: did_you_mean(&s.action.name, names.iter().copied()),
                    candidates: names.iter().map(|n| n.to_string()).collect(),
                });
                continue;
            };
            if action.params.len() != s.args.len() {
                self.find(TypeFinding::StepArity {
                    span: s.span,
                    action: action.name.clone(),
                    params: action
                        .params
                        .iter()
                        .map(|p| (p.name.clone(), p.ty.describe()))
                        .collect(),
                    given: s.args.len(),
                });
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
                    other => self.find(TypeFinding::PlanArgument {
                        span: a.span,
                        action: action.name.clone(),
                        ty: other.describe(),
                    }),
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
                    ck.find(TypeFinding::StepWithoutCode {
                        span: s.span,
                        number: s.number.value,
                        code: head(code.span, "code"),
                    });
                }
            }
            for s in &code.steps {
                if !plan_steps.contains(&s.number.value) {
                    ck.find(TypeFinding::CodeWithoutStep {
                        span: s.number.span,
                        number: s.number.value,
                        plan: head(plan.span, "plan"),
                    });
                }
            }
        }
        (Some(plan), None) if !plan.steps.is_empty() => ck.find(TypeFinding::PlanWithoutCode {
            span: head(plan.span, "plan"),
        }),
        (None, Some(code)) if !code.steps.is_empty() => ck.find(TypeFinding::CodeWithoutPlan {
            span: head(code.span, "code"),
        }),
        _ => {}
    }
}
