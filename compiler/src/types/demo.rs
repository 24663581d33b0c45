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
                        self.push(
                            Diagnostic::new(
                                Code::Arity,
                                a.span,
                                format!(
                                    "`{}` takes {}, but {} given",
                                    act.name,
                                    plural(act.params.len(), "argument"),
                                    a.args.len()
                                ),
                            )
                            .with_secondary(act.span, "declared here"),
                        );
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
                self.push(
                    Diagnostic::new(
                        Code::Arity,
                        a.span,
                        format!(
                            "`{name}` takes {}, but {} given",
                            plural(p.params.len(), "argument"),
                            a.args.len()
                        ),
                    )
                    .with_label(format!("{} given", a.args.len()))
                    .with_secondary(p.span, "declared here"),
                );
            }
        } else if self.strict {
            let mut d = Diagnostic::new(Code::UnknownPredicate, a.predicate.span, format!("`{name}` is not in the vocabulary"))
                .with_label("not declared")
                .with_help("`--strict` accepts only declared predicates; declare it with `predicate` or drop `--strict`");
            if let Some(h) = did_you_mean(name, self.env.predicates.keys().map(String::as_str)) {
                d = d.with_help(h);
            }
            self.push(d);
        } else {
            match open.get(name) {
                Some((arity, first)) if *arity != a.args.len() => self.push(
                    Diagnostic::new(
                        Code::ArityConflict,
                        a.span,
                        format!(
                            "`{name}` is used with {} here",
                            plural(a.args.len(), "argument")
                        ),
                    )
                    .with_label(format!("{} given", a.args.len()))
                    .with_secondary(
                        *first,
                        format!("first used with {}", plural(*arity, "argument")),
                    ),
                ),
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
