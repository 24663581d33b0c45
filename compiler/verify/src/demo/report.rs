//! E0601–E0604 in words: which facts cannot hold together, and why (the
//! unsat core's facts and axioms).

use super::*;

// ================================================================== diagnostics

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

    pub(super) fn with_rules(&self, mut d: Diagnostic, mut help: Vec<String>) -> Diagnostic {
        help.extend(self.rules_help());
        if !help.is_empty() {
            d = d.with_help(help.join("; "));
        }
        d
    }

    pub(super) fn inconsistent(&self, end: bool) -> Option<Diagnostic> {
        let n = self.step.number;
        let facts = self.facts(if end { Role::End } else { Role::Start });
        let (first, rest) = facts.split_first()?;
        let what = if end { "end" } else { "start" };
        let mut d = Diagnostic::new(
            Code::DemoInconsistent,
            first.span,
            format!(
                "the {what} of timestep {n} is inconsistent: {}",
                cannot_hold(&facts)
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
        Some(self.with_rules(d, Vec::new()))
    }

    pub(super) fn discontinuous(&self) -> Option<Diagnostic> {
        let prev = self.prev?;
        let (n, m) = (prev.number, self.step.number);
        let ends = self.facts(Role::End);
        let starts = self.facts(Role::Start);
        let (first, rest) = starts.split_first()?;
        let all: Vec<&Fact> = ends.iter().chain(&starts).copied().collect();
        let mut d = Diagnostic::new(
            Code::DemoDiscontinuous,
            first.span,
            format!(
                "the end of timestep {n} and the start of timestep {m} disagree: {}",
                cannot_hold(&all)
            ),
        )
        .with_label(format!("the start of timestep {m} says this"));
        for f in &ends {
            d = d.with_secondary(f.span, format!("the end of timestep {n} says this"));
        }
        for f in rest {
            d = d.with_secondary(f.span, "and this");
        }
        Some(self.with_rules(
            d,
            vec![
                "the end of a timestep and the start of the next describe the same instant".into(),
            ],
        ))
    }

    pub(super) fn action(&self, role: Role) -> Option<Diagnostic> {
        let fact = self.step.action.as_ref()?;
        let a = self.vocab.actions.get(&fact.predicate)?.as_ref()?;
        let info = a.info;
        let subst: HashMap<&str, &str> = info
            .params
            .iter()
            .map(|p| p.name.as_str())
            .zip(fact.args.iter().map(String::as_str))
            .collect();
        let (clause, formulas, state_role, state) = match role {
            Role::Pre => ("pre", &info.pre, Role::Start, "start"),
            _ => ("effect", &info.effect, Role::End, "end"),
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
            .map(|e| format!("`{}`", show_expr(e, &subst)))
            .collect();
        if shown.is_empty() {
            shown = formulas
                .iter()
                .map(|e| format!("`{}`", show_expr(e, &subst)))
                .collect();
        }
        let facts = self.facts(state_role);
        let n = self.step.number;
        let act = show_fact(fact);
        let what = if role == Role::Pre {
            "precondition"
        } else {
            "effect"
        };
        let (code, label) = if role == Role::Pre {
            (
                Code::DemoPrecondition,
                format!("needs {}", and_list(&shown)),
            )
        } else {
            (
                Code::DemoEffect,
                format!("has the effect {}", and_list(&shown)),
            )
        };
        let message = if facts.is_empty() {
            format!("the {what} of `{act}` contradicts the axioms")
        } else {
            format!("the {state} of timestep {n} contradicts the {what} of `{act}`")
        };
        let mut d = Diagnostic::new(code, fact.span, message).with_label(label);
        for f in &facts {
            d = d.with_secondary(f.span, format!("contradicts the {what}"));
        }
        let decl: Vec<String> = formulas
            .iter()
            .map(|e| show_expr(e, &HashMap::new()))
            .collect();
        let params: Vec<&str> = info.params.iter().map(|p| p.name.as_str()).collect();
        Some(self.with_rules(
            d,
            vec![format!(
                "`{}({})` is declared with `{clause}: {}`",
                info.name,
                params.join(", "),
                decl.join(", ")
            )],
        ))
    }
}

/// "`a`", "`a` and `b`", "`a`, `b` and `c`" (already quoted).
pub(super) fn and_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

pub(super) fn cannot_hold(facts: &[&Fact]) -> String {
    let shown: Vec<String> = facts
        .iter()
        .map(|f| format!("`{}`", show_fact(f)))
        .collect();
    match shown.len() {
        0 | 1 => format!("{} cannot hold", and_list(&shown)),
        2 => format!("{} cannot both hold", and_list(&shown)),
        _ => format!("{} cannot all hold", and_list(&shown)),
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
