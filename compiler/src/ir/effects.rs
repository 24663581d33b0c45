//! The effects a declaration may state: the fragment that the verifier and
//! the symbolic executor both apply, read from an action's or a
//! primitive's `effect:` clause.
//!
//! # The fragment
//!
//! An `effect:` is a list; each item is one of
//!
//! * `p(x, …)` or `not p(x, …)` where `p` is a **state predicate** — a
//!   predicate declared without a definition (`predicate is_on(o: object)`)
//!   — or `closed`, and every argument is a parameter of the declaration:
//!   after the step the fact is true (false). A state predicate is false at
//!   the start unless the scene names it on the object (`tap: faucet {
//!   is_off }`, unary predicates only);
//! * `r(a, b)` where `r` is a relation with a `target:` (or a parameter of
//!   type relation): `a` is put at `r`'s target from `b`, landing on the
//!   highest surface there, as `place()` releases an object;
//! * `condition -> item`: the item when `condition` (any formula the
//!   verifier can evaluate, read in the state *before* the step) holds;
//! * `item and item`: both.
//!
//! A predicate defined as another one (`predicate human_is_holding(o) =
//! holding(o)`, `is_on_top_of(a, b) = on_top_of(a, b)`) stands for it.
//! Every effect reads the state before the step; deletions apply before
//! additions (as in PDDL), so `not p(x), p(x)` leaves `p(x)` true. What the
//! effect does not mention stays as it was (the frame).
//!
//! Outside the fragment, with the reason: `holding` (the hand changes only
//! through `pick()` and `place()`), a kind's flag (it never changes), a
//! predicate with a definition other than a synonym, `not r(a, b)` of a
//! relation (it does not say where the object goes), `or`, quantifiers,
//! arguments that are not parameters, and a conditional placement.

use crate::resolve::{Env, ParamInfo, Ty};
use crate::source::Span;
use crate::syntax::ast::{BinOp, Expr, UnOp};
use std::collections::BTreeMap;

/// One effect of the fragment.
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    /// A state predicate (or `closed`) over parameters becomes `value`.
    Fact {
        /// The state predicate (a synonym resolved to it), or `closed`.
        predicate: String,
        /// The declaration's parameters it is applied to, in order.
        args: Vec<String>,
        /// Whether the fact is true (`p(x)`) or false (`not p(x)`) after the step.
        value: bool,
    },
    /// `subject` is put at the target of `relation` from `reference`.
    /// `relation` is a relation's name or a parameter of type relation.
    Place {
        /// The relation as written, or the parameter of type relation.
        relation: String,
        /// The parameter naming the object that is put.
        subject: String,
        /// The parameter naming the object it is put relative to.
        reference: String,
    },
}

/// An effect with the conditions under which it happens (all must hold,
/// read before the step) and the span it was written at.
#[derive(Debug, Clone, PartialEq)]
pub struct Clause {
    /// The conditions of the enclosing `condition -> item`s, innermost last.
    pub when: Vec<Expr>,
    /// What the clause does when every condition holds.
    pub effect: Effect,
    /// The effect item in the source.
    pub span: Span,
}

/// The facts the clauses set, in the order they apply: deletions before
/// additions (each with its clause, for the conditions).
pub fn facts_in_order(
    clauses: &[Clause],
) -> impl Iterator<Item = (&Clause, &str, &[String], bool)> {
    [false, true].into_iter().flat_map(move |value| {
        clauses.iter().filter_map(move |c| match &c.effect {
            Effect::Fact {
                predicate,
                args,
                value: v,
            } if *v == value => Some((c, predicate.as_str(), args.as_slice(), value)),
            _ => None,
        })
    })
}

/// The placements of the clauses, in the order written (they apply after
/// every fact): relation (or relation parameter), subject, reference.
pub fn placements(clauses: &[Clause]) -> impl Iterator<Item = (&str, &str, &str)> {
    clauses.iter().filter_map(|c| match &c.effect {
        Effect::Place {
            relation,
            subject,
            reference,
        } => Some((relation.as_str(), subject.as_str(), reference.as_str())),
        Effect::Fact { .. } => None,
    })
}

/// An effect outside the fragment: where, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Outside {
    /// The effect item that is outside the fragment.
    pub span: Span,
    /// Why it is outside, worded for a diagnostic.
    pub reason: String,
}

/// The primitives whose semantics the verifier and the executor build in;
/// any other primitive has the semantics it declares.
pub const BUILTIN_PRIMITIVES: &[&str] = &[
    "getpos", "moveto", "pick", "place", "open", "close", "follow",
];

/// The plan actions whose meaning is built in (it agrees with their
/// declarations in `std::tabletop`); any other has its declared effects.
pub const BUILTIN_ACTIONS: &[&str] = &["pick", "place", "open", "close", "follow"];

/// How deep synonyms may refer to each other.
const MAX_SYNONYMS: usize = 16;

/// Whether `name` is a state predicate of `env`: declared without a
/// definition, not `holding` (which only `pick()` and `place()` change).
pub fn is_state_predicate(env: &Env, name: &str) -> bool {
    name != "holding"
        && env
            .predicates
            .get(name)
            .is_some_and(|p| p.definition.is_none())
}

/// The declaration's effects in the fragment, in the order written, or the
/// first one outside it.
pub fn clauses(env: &Env, params: &[ParamInfo], effect: &[Expr]) -> Result<Vec<Clause>, Outside> {
    let mut out = Vec::new();
    for e in effect {
        item(env, params, e, &[], &mut out)?;
    }
    Ok(out)
}

fn item(
    env: &Env,
    params: &[ParamInfo],
    e: &Expr,
    when: &[Expr],
    out: &mut Vec<Clause>,
) -> Result<(), Outside> {
    let outside = |reason: String| Outside {
        span: e.span(),
        reason,
    };
    match e {
        Expr::Binary {
            op: BinOp::And,
            lhs,
            rhs,
            ..
        } => {
            item(env, params, lhs, when, out)?;
            item(env, params, rhs, when, out)
        }
        Expr::Binary {
            op: BinOp::Implies,
            lhs,
            rhs,
            ..
        } => {
            let mut inner = when.to_vec();
            inner.push((**lhs).clone());
            item(env, params, rhs, &inner, out)
        }
        Expr::Unary {
            op: UnOp::Not,
            operand,
            ..
        } => match &**operand {
            Expr::Call { callee, args, .. } => {
                let effect = literal(env, params, &callee.name, args, false, 0)
                    .map_err(&outside)?;
                out.push(Clause {
                    when: when.to_vec(),
                    effect,
                    span: e.span(),
                });
                Ok(())
            }
            _ => Err(outside(
                "an effect is a fact (`p(x)`), its negation (`not p(x)`), a relation (`r(a, b)`) or `condition -> effect`".into(),
            )),
        },
        Expr::Call { callee, args, .. } => {
            let effect =
                literal(env, params, &callee.name, args, true, 0).map_err(&outside)?;
            if matches!(effect, Effect::Place { .. }) && !when.is_empty() {
                return Err(outside(
                    "a placement cannot be conditional: the verifier would not know where the object is".into(),
                ));
            }
            out.push(Clause {
                when: when.to_vec(),
                effect,
                span: e.span(),
            });
            Ok(())
        }
        Expr::Binary { op: BinOp::Or, .. } => Err(outside(
            "an effect cannot be a choice (`or`): after the step the state must be known".into(),
        )),
        Expr::Quant { .. } => Err(outside(
            "an effect cannot quantify: name the objects it changes as parameters".into(),
        )),
        _ => Err(outside(
            "an effect is a fact (`p(x)`), its negation (`not p(x)`), a relation (`r(a, b)`) or `condition -> effect`".into(),
        )),
    }
}

/// `name(args)` made `value`, or why it is outside the fragment.
fn literal(
    env: &Env,
    params: &[ParamInfo],
    name: &str,
    args: &[Expr],
    value: bool,
    depth: usize,
) -> Result<Effect, String> {
    if depth > MAX_SYNONYMS {
        return Err(format!(
            "`{name}` is defined as other predicates too deeply"
        ));
    }
    let names = effect_args(params, args)?;
    let relation_param = params
        .iter()
        .any(|p| p.name == name && p.ty == Ty::Relation);
    if relation_param || env.relation(name).is_some() {
        return placement(env, name, &names, value);
    }
    if name == "holding" {
        return Err(
            "`holding` changes only through `pick()` and `place()`: a plan step that takes or releases an object is a `pick` or a `place`".into(),
        );
    }
    if env.is_flag(name) {
        return Err(format!("`{name}` is a flag of kinds: it never changes"));
    }
    if name == "closed" || is_state_predicate(env, name) {
        return Ok(Effect::Fact {
            predicate: name.to_string(),
            args: names,
            value,
        });
    }
    let Some(pred) = env.predicates.get(name) else {
        return Err(format!("`{name}` is not a state predicate"));
    };
    // A synonym: `q(x, …) = [not] r(x, …)` with the parameters in order.
    let (inner, negated) = match &pred.definition {
        Some(Expr::Unary {
            op: UnOp::Not,
            operand,
            ..
        }) => (&**operand, true),
        Some(d) => (d, false),
        None => return Err(format!("`{name}` is not a state predicate")),
    };
    if let Expr::Call {
        callee,
        args: inner_args,
        ..
    } = inner
    {
        let in_order = inner_args.len() == pred.params.len()
            && inner_args
                .iter()
                .zip(&pred.params)
                .all(|(a, p)| matches!(a, Expr::Var(v) if v.name == p.name));
        if in_order {
            return literal(env, params, &callee.name, args, value != negated, depth + 1);
        }
    }
    Err(format!(
        "`{name}` is defined by a formula, so making it true does not say which facts change; an effect names state predicates (declared without a definition)"
    ))
}

/// The names of an effect's arguments, each one of the declaration's
/// parameters.
fn effect_args(params: &[ParamInfo], args: &[Expr]) -> Result<Vec<String>, String> {
    let mut names = Vec::with_capacity(args.len());
    for a in args {
        match a {
            Expr::Var(v) if params.iter().any(|p| p.name == v.name) => names.push(v.name.clone()),
            _ => {
                return Err(
                    "the arguments of an effect are the declaration's parameters, and one of these is not".into(),
                )
            }
        }
    }
    Ok(names)
}

/// `relation(subject, reference)` made `value`: the subject put in the
/// relation, which must say where (`target:`); a negated one says nowhere.
fn placement(env: &Env, name: &str, names: &[String], value: bool) -> Result<Effect, String> {
    if !value {
        return Err(format!(
            "`not {name}(…)` does not say where the object goes; state where it is put instead (a relation it is put in)"
        ));
    }
    if let Some(r) = env.relation(name) {
        if r.target.is_none() {
            return Err(format!(
                "relation `{name}` has no `target:`, so an effect cannot put an object in it"
            ));
        }
    }
    let [subject, reference] = names else {
        return Err(format!("relation `{name}` takes two objects"));
    };
    Ok(Effect::Place {
        relation: name.to_string(),
        subject: subject.clone(),
        reference: reference.clone(),
    })
}

/// A formula with its parameters replaced by object names, for messages.
pub fn show(e: &Expr, subst: &BTreeMap<String, String>) -> String {
    match e {
        Expr::Number(n) => format!("{}", n.value),
        Expr::Bool(v, _) => v.to_string(),
        Expr::Var(v) => subst
            .get(&v.name)
            .cloned()
            .unwrap_or_else(|| v.name.clone()),
        Expr::Str(s) => format!("{:?}", s.value),
        Expr::Call { callee, args, .. } => {
            let a: Vec<String> = args.iter().map(|x| show(x, subst)).collect();
            let f = subst
                .get(&callee.name)
                .cloned()
                .unwrap_or_else(|| callee.name.clone());
            format!("{f}({})", a.join(", "))
        }
        Expr::Unary {
            op: UnOp::Not,
            operand,
            ..
        } => format!("not {}", show(operand, subst)),
        Expr::Unary { operand, .. } => format!("-{}", show(operand, subst)),
        Expr::Binary { op, lhs, rhs, .. } => {
            format!("{} {} {}", show(lhs, subst), op.symbol(), show(rhs, subst))
        }
        Expr::Tuple(xs, _) => format!(
            "({})",
            xs.iter()
                .map(|x| show(x, subst))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Expr::Quant { body, .. } => show(body, subst),
    }
}

/// The state predicates `p` gives a value it models: named on an object of
/// the scene, or set by an effect of an action its plan uses or of a
/// primitive its code calls. (Any other state predicate is false
/// throughout, by default rather than by the program's say: a
/// demonstration's fact in it is not compared.)
pub fn modelled_state(p: &crate::ir::Program) -> std::collections::BTreeSet<String> {
    let env = &p.env;
    let mut out: std::collections::BTreeSet<String> = p
        .objects
        .iter()
        .flat_map(|o| o.state.iter().cloned())
        .collect();
    let mut add = |params: &[ParamInfo], effect: &[Expr]| {
        if let Ok(cs) = clauses(env, params, effect) {
            for c in cs {
                if let Effect::Fact { predicate, .. } = c.effect {
                    out.insert(predicate);
                }
            }
        }
    };
    for step in &p.plan {
        if let Some(a) = env.action(crate::resolve::ActionSpace::Plan, &step.action) {
            add(&a.params, &a.effect);
        }
    }
    for op in p.code.iter().flat_map(|c| &c.ops) {
        if let crate::ir::Op::Call {
            primitive, args, ..
        } = op
        {
            if let Some(info) = env.primitives.get(&(primitive.clone(), args.len())) {
                add(&info.params, &info.effect);
            }
        }
    }
    out
}
