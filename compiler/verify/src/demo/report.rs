//! What an unsat core of a demonstration's check means (E0601–E0604,
//! `findings::DemoFinding`, worded there): which facts cannot hold
//! together, and why (the core's facts and axioms); and how grasp writes
//! facts and formulas for them.

use super::*;

/// An unsat core of one check, with what it refers to.
pub(super) struct CoreCx<'a, 'p> {
    pub(super) vocab: &'a Vocab<'p>,
    pub(super) step: &'a DemoStep,
    pub(super) prev: Option<&'a DemoStep>,
    /// A continuity check: `end#` facts are the previous step's.
    pub(super) connect: bool,
    pub(super) core: &'a [String],
}

impl CoreCx<'_, '_> {
    pub(super) fn items(&self) -> impl Iterator<Item = (Role, usize)> + '_ {
        self.core.iter().filter_map(|l| {
            let (tag, i) = l.split_once('#')?;
            Some((Role::parse(tag)?, i.parse().ok()?))
        })
    }

    /// Facts of the core in `role`, in source order.
    pub(super) fn facts(&self, role: Role) -> Vec<&Fact> {
        let from: &[Fact] = match role {
            Role::Start => &self.step.start,
            Role::End => match self.prev {
                // In a continuity check `end#` is the previous step's end.
                Some(p) if self.connect => &p.end,
                _ => &self.step.end,
            },
            Role::Pre | Role::Effect => &[],
        };
        let mut v: Vec<&Fact> = self
            .items()
            .filter(|(r, _)| *r == role)
            .filter_map(|(_, i)| from.get(i))
            .collect();
        v.sort_by_key(|f| f.span.key());
        v
    }

    /// Facts of the core in `role`, in source order, as findings quote
    /// them.
    fn facts_at(&self, role: Role) -> Vec<FactAt> {
        self.facts(role)
            .into_iter()
            .map(|f| FactAt {
                span: f.span,
                text: show_fact(f),
            })
            .collect()
    }

    /// "the axiom `x` says `…`" for every rule of the core.
    pub(super) fn rules_help(&self) -> Vec<String> {
        let mut seen = BTreeSet::new();
        self.core
            .iter()
            .filter_map(|l| l.strip_prefix("rule#")?.parse::<usize>().ok())
            .filter(|i| seen.insert(*i))
            .filter_map(|i| self.vocab.rules.get(i))
            .map(|r| r.says.clone())
            .collect()
    }

    /// E0601: the core of the start (or `end`) of the timestep.
    pub(super) fn inconsistent(&self, end: bool) -> DemoFinding {
        DemoFinding::Inconsistent {
            timestep: self.step.number,
            end,
            facts: self.facts_at(if end { Role::End } else { Role::Start }),
            rules: self.rules_help(),
        }
    }

    /// E0602: the core of the previous timestep's end and this one's
    /// start; `None` for the first timestep.
    pub(super) fn discontinuous(&self) -> Option<DemoFinding> {
        let prev = self.prev?;
        Some(DemoFinding::Discontinuous {
            from: prev.number,
            to: self.step.number,
            ends: self.facts_at(Role::End),
            starts: self.facts_at(Role::Start),
            rules: self.rules_help(),
        })
    }

    /// E0604 (`Role::Pre`) or E0603: the core of the timestep's action's
    /// precondition or effect with its state; `None` when the action is
    /// not declared.
    pub(super) fn action(&self, role: Role) -> Option<DemoFinding> {
        let fact = self.step.action.as_ref()?;
        let a = self.vocab.actions.get(&fact.predicate)?.as_ref()?;
        let info = a.info;
        let subst: HashMap<&str, &str> = info
            .params
            .iter()
            .map(|p| p.name.as_str())
            .zip(fact.args.iter().map(String::as_str))
            .collect();
        let (part, formulas, state_role) = match role {
            Role::Pre => (ActionPart::Pre, &info.pre, Role::Start),
            _ => (ActionPart::Effect, &info.effect, Role::End),
        };
        let mut used: Vec<usize> = self
            .items()
            .filter(|(r, _)| *r == role)
            .map(|(_, i)| i)
            .collect();
        used.sort_unstable();
        used.dedup();
        let mut shown: Vec<String> = used
            .iter()
            .filter_map(|i| formulas.get(*i))
            .map(|e| show_expr(e, &subst))
            .collect();
        if shown.is_empty() {
            shown = formulas.iter().map(|e| show_expr(e, &subst)).collect();
        }
        Some(DemoFinding::Action {
            part,
            timestep: self.step.number,
            act: FactAt {
                span: fact.span,
                text: show_fact(fact),
            },
            used: shown,
            facts: self.facts_at(state_role),
            declared: Declared {
                name: info.name.clone(),
                params: info.params.iter().map(|p| p.name.clone()).collect(),
                formulas: formulas
                    .iter()
                    .map(|e| show_expr(e, &HashMap::new()))
                    .collect(),
            },
            rules: self.rules_help(),
        })
    }
}

/// An entity as grasp writes it: bare when it is an identifier.
pub(super) fn show_entity(e: &str) -> String {
    if grasp_compiler::fmt::is_identifier(e) {
        e.to_string()
    } else {
        format!("{e:?}")
    }
}

pub(super) fn show_fact(f: &Fact) -> String {
    let args: Vec<String> = f.args.iter().map(|a| show_entity(a)).collect();
    format!(
        "{}{}({})",
        if f.negated { "not " } else { "" },
        f.predicate,
        args.join(", ")
    )
}

/// A formula as grasp source, with parameters replaced by entities.
pub(super) fn show_expr(e: &Expr, subst: &HashMap<&str, &str>) -> String {
    grasp_compiler::fmt::expr(&substitute(e, subst))
}

pub(super) fn substitute(e: &Expr, subst: &HashMap<&str, &str>) -> Expr {
    if subst.is_empty() {
        return e.clone();
    }
    let sub = |x: &Expr| Box::new(substitute(x, subst));
    match e {
        Expr::Var(v) => match subst.get(v.name.as_str()) {
            Some(x) if grasp_compiler::fmt::is_identifier(x) => Expr::Var(Ident {
                name: (*x).to_string(),
                span: v.span,
            }),
            Some(x) => Expr::Str(Name {
                value: (*x).to_string(),
                span: v.span,
            }),
            None => e.clone(),
        },
        Expr::Call { callee, args, span } => Expr::Call {
            callee: callee.clone(),
            args: args.iter().map(|a| substitute(a, subst)).collect(),
            span: *span,
        },
        Expr::Unary { op, operand, span } => Expr::Unary {
            op: *op,
            operand: sub(operand),
            span: *span,
        },
        Expr::Binary { op, lhs, rhs, span } => Expr::Binary {
            op: *op,
            lhs: sub(lhs),
            rhs: sub(rhs),
            span: *span,
        },
        Expr::Tuple(xs, span) => {
            Expr::Tuple(xs.iter().map(|x| substitute(x, subst)).collect(), *span)
        }
        Expr::Quant {
            quantifier,
            vars,
            body,
            span,
        } => {
            // Bound variables shadow the substitution.
            let mut inner = subst.clone();
            for v in vars {
                inner.remove(v.name.name.as_str());
            }
            Expr::Quant {
                quantifier: *quantifier,
                vars: vars.clone(),
                body: Box::new(substitute(body, &inner)),
                span: *span,
            }
        }
        Expr::Number(_) | Expr::Bool(..) | Expr::Str(_) => e.clone(),
    }
}
