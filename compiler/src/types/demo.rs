//! Demonstrations: timesteps and their facts, checked and lowered.

use super::*;

impl Checker<'_> {
    pub(super) fn demo(
        &mut self,
        d: &ast::Demo,
        open: &mut BTreeMap<String, (usize, Span)>,
    ) -> ir::Demo {
        let nums: Vec<(u32, Span)> = d
            .steps
            .iter()
            .map(|s| (s.number.value, s.number.span))
            .collect();
        self.numbering(&nums, "timestep");
        let mut steps = Vec::new();
        for t in &d.steps {
            let start = t.start.iter().map(|a| self.atom(a, open)).collect();
            let end = t.end.iter().map(|a| self.atom(a, open)).collect();
            let action = t.action.as_ref().map(|a| {
                if let Some(act) = self.env.action(ActionSpace::Demo, &a.predicate.name) {
                    if act.params.len() != a.args.len() {
                        self.find(TypeFinding::DemoArity {
                            span: a.span,
                            callee: DemoCallee::Action,
                            name: act.name.clone(),
                            takes: act.params.len(),
                            given: a.args.len(),
                            declared: act.span,
                        });
                    }
                }
                fact(a)
            });
            steps.push(ir::DemoStep {
                number: t.number.value,
                start,
                action,
                end,
                span: t.span,
            });
        }
        ir::Demo {
            name: d.name.as_ref().map(|n| n.value.clone()),
            steps,
            span: d.span,
        }
    }

    pub(super) fn atom(
        &mut self,
        a: &ast::Atom,
        open: &mut BTreeMap<String, (usize, Span)>,
    ) -> ir::Fact {
        let name = &a.predicate.name;
        if let Some(p) = self.env.predicates.get(name) {
            if p.params.len() != a.args.len() {
                self.find(TypeFinding::DemoArity {
                    span: a.span,
                    callee: DemoCallee::Predicate,
                    name: name.clone(),
                    takes: p.params.len(),
                    given: a.args.len(),
                    declared: p.span,
                });
            }
        } else if self.strict {
            self.find(TypeFinding::NotInVocabulary {
                span: a.predicate.span,
                name: name.clone(),
                close: did_you_mean(name, self.env.predicates.keys().map(String::as_str)),
            });
        } else {
            match open.get(name) {
                Some((arity, first)) if *arity != a.args.len() => {
                    self.find(TypeFinding::ArityConflict {
                        span: a.span,
                        name: name.clone(),
                        given: a.args.len(),
                        first: (*first, *arity),
                    })
                }
                Some(_) => {}
                None => {
                    open.insert(name.clone(), (a.args.len(), a.span));
                }
            }
        }
        fact(a)
    }
}

pub(super) fn fact(a: &ast::Atom) -> ir::Fact {
    ir::Fact {
        negated: a.negated,
        predicate: a.predicate.name.clone(),
        args: a.args.iter().map(|n| n.value.clone()).collect(),
        span: a.span,
    }
}
