//! Axioms, definitions and action formulas compiled to `F`, a small
//! formula language over entity slots, and the vocabulary of a program
//! (`Vocab`: its rules and its demo actions).

use super::*;

// ================================================================== formulas

/// Predicate names, interned.
#[derive(Default)]
pub(super) struct Preds {
    pub(super) ids: FxMap<String, u32>,
    pub(super) names: Vec<String>,
}

impl Preds {
    pub(super) fn intern(&mut self, name: &str) -> u32 {
        if let Some(id) = self.ids.get(name) {
            return *id;
        }
        let id = u32::try_from(self.names.len()).unwrap_or(u32::MAX);
        self.ids.insert(name.to_string(), id);
        self.names.push(name.to_string());
        id
    }

    pub(super) fn name(&self, id: u32) -> &str {
        self.names.get(id as usize).map_or("?", String::as_str)
    }
}

/// A formula compiled for grounding: variables are slots in a binding stack
/// (the parameters first, then quantified variables, innermost last).
#[derive(Debug, Clone)]
pub(super) enum F {
    Const(bool),
    Atom(u32, Vec<usize>),
    /// A formula without meaning in the demo world: any truth value.
    Opaque,
    Not(Box<F>),
    And(Vec<F>),
    Or(Vec<F>),
    Implies(Box<F>, Box<F>),
    Iff(Box<F>, Box<F>),
    /// Two slots name the same entity.
    Same(usize, usize),
    /// Binds the next slot.
    Quant {
        exists: bool,
        kind: Option<String>,
        body: Box<F>,
    },
}

impl F {
    pub(super) fn has_quant(&self) -> bool {
        match self {
            F::Quant { .. } => true,
            F::Not(x) => x.has_quant(),
            F::And(xs) | F::Or(xs) => xs.iter().any(F::has_quant),
            F::Implies(a, c) | F::Iff(a, c) => a.has_quant() || c.has_quant(),
            F::Const(_) | F::Atom(..) | F::Opaque | F::Same(..) => false,
        }
    }

    /// Atoms of the formula as (predicate, parameter slot or `None` for a
    /// quantified variable), for matching.
    pub(super) fn patterns(&self, params: usize, out: &mut Vec<(u32, Vec<Option<usize>>)>) {
        match self {
            F::Atom(p, slots) => {
                let pat: Vec<Option<usize>> =
                    slots.iter().map(|s| (*s < params).then_some(*s)).collect();
                if !out.iter().any(|(q, qp)| q == p && *qp == pat) {
                    out.push((*p, pat));
                }
            }
            F::Not(x) | F::Quant { body: x, .. } => x.patterns(params, out),
            F::And(xs) | F::Or(xs) => xs.iter().for_each(|x| x.patterns(params, out)),
            F::Implies(a, c) | F::Iff(a, c) => {
                a.patterns(params, out);
                c.patterns(params, out);
            }
            F::Const(_) | F::Opaque | F::Same(..) => {}
        }
    }
}

/// The name a predicate is known by: relation aliases become the relation.
pub(super) fn canonical<'a>(env: &'a Env, name: &'a str) -> &'a str {
    if env.predicates.contains_key(name) {
        return name;
    }
    env.relation_key(name).unwrap_or(name)
}

pub(super) fn kind_of(ty: Option<&str>) -> Option<String> {
    match ty {
        None | Some("object") => None,
        Some(k) => Some(k.to_string()),
    }
}

pub(super) fn slot(scope: &[String], name: &str) -> Option<usize> {
    scope.iter().rposition(|s| s == name)
}

pub(super) fn is_intrinsic(name: &str) -> bool {
    INTRINSICS.iter().any(|(n, _, _)| *n == name)
}

/// Whether an expression is a formula (as opposed to a number, an entity or
/// a point).
pub(super) fn is_formula(e: &Expr, scope: &[String]) -> bool {
    match e {
        Expr::Bool(..) | Expr::Quant { .. } => true,
        Expr::Call { callee, .. } => {
            !is_intrinsic(&callee.name) && slot(scope, &callee.name).is_none()
        }
        Expr::Unary { op, .. } => *op == UnOp::Not,
        Expr::Binary { op, .. } => op.is_logical() || op.is_comparison(),
        Expr::Number(_) | Expr::Var(_) | Expr::Str(_) | Expr::Tuple(..) => false,
    }
}

/// A formula as the demonstration checker's small formula language over
/// entity slots (`scope`): one arm per form of formula; what it cannot
/// express is `F::Opaque`.
pub(super) fn compile(env: &Env, preds: &mut Preds, e: &Expr, scope: &mut Vec<String>) -> F {
    match e {
        Expr::Bool(v, _) => F::Const(*v),
        Expr::Call { callee, args, .. } => {
            if is_intrinsic(&callee.name) || slot(scope, &callee.name).is_some() {
                return F::Opaque;
            }
            let mut slots = Vec::with_capacity(args.len());
            for a in args {
                match a {
                    Expr::Var(v) => match slot(scope, &v.name) {
                        Some(i) => slots.push(i),
                        None => return F::Opaque,
                    },
                    _ => return F::Opaque,
                }
            }
            F::Atom(preds.intern(canonical(env, &callee.name)), slots)
        }
        Expr::Unary {
            op: UnOp::Not,
            operand,
            ..
        } => F::Not(Box::new(compile(env, preds, operand, scope))),
        Expr::Binary { op, lhs, rhs, .. } => {
            let two = |preds: &mut Preds, scope: &mut Vec<String>| {
                (
                    Box::new(compile(env, preds, lhs, scope)),
                    Box::new(compile(env, preds, rhs, scope)),
                )
            };
            match op {
                BinOp::And => {
                    let (a, c) = two(preds, scope);
                    F::And(vec![*a, *c])
                }
                BinOp::Or => {
                    let (a, c) = two(preds, scope);
                    F::Or(vec![*a, *c])
                }
                BinOp::Implies => {
                    let (a, c) = two(preds, scope);
                    F::Implies(a, c)
                }
                BinOp::Iff => {
                    let (a, c) = two(preds, scope);
                    F::Iff(a, c)
                }
                BinOp::Eq | BinOp::Ne => {
                    let f = match (&**lhs, &**rhs) {
                        (Expr::Var(a), Expr::Var(b)) => {
                            match (slot(scope, &a.name), slot(scope, &b.name)) {
                                (Some(i), Some(j)) => F::Same(i, j),
                                _ => F::Opaque,
                            }
                        }
                        (l, r) if is_formula(l, scope) && is_formula(r, scope) => {
                            let (a, c) = two(preds, scope);
                            F::Iff(a, c)
                        }
                        _ => F::Opaque,
                    };
                    if *op == BinOp::Ne {
                        F::Not(Box::new(f))
                    } else {
                        f
                    }
                }
                _ => F::Opaque,
            }
        }
        Expr::Quant {
            quantifier,
            vars,
            body,
            ..
        } => {
            for v in vars {
                scope.push(v.name.name.clone());
            }
            let mut f = compile(env, preds, body, scope);
            for v in vars.iter().rev() {
                scope.pop();
                f = F::Quant {
                    exists: *quantifier == Quantifier::Exists,
                    kind: kind_of(v.ty.as_ref().map(|t| t.name.as_str())),
                    body: Box::new(f),
                };
            }
            f
        }
        Expr::Unary { .. } | Expr::Number(_) | Expr::Var(_) | Expr::Str(_) | Expr::Tuple(..) => {
            F::Opaque
        }
    }
}

// ================================================================== vocabulary

/// An axiom, or a predicate definition read as one.
pub(super) struct Rule {
    /// "the axiom `x` says `…`"
    pub(super) says: String,
    pub(super) kinds: Vec<Option<String>>,
    pub(super) body: F,
}

/// An action's formulas, compiled.
pub(super) struct ActionF<'p> {
    pub(super) info: &'p ActionInfo,
    pub(super) pre: Vec<F>,
    pub(super) effect: Vec<F>,
}

pub(super) struct Vocab<'p> {
    pub(super) env: &'p Env,
    pub(super) preds: Preds,
    pub(super) rules: Vec<Rule>,
    /// By predicate: (rule, pattern) for every atom of every rule.
    pub(super) index: Vec<Vec<(usize, Vec<Option<usize>>)>>,
    pub(super) actions: HashMap<String, Option<Rc<ActionF<'p>>>>,
}

pub(super) fn param_kinds(params: &[ParamInfo]) -> Option<Vec<Option<String>>> {
    params
        .iter()
        .map(|p| match &p.ty {
            Ty::Object(k) => Some(kind_of(k.as_deref())),
            _ => None,
        })
        .collect()
}

impl<'p> Vocab<'p> {
    pub(super) fn new(env: &'p Env) -> Vocab<'p> {
        let mut preds = Preds::default();
        let mut rules = Vec::new();
        for a in &env.axioms {
            // Axioms over numbers or relations say nothing about entities.
            let Some(kinds) = param_kinds(&a.params).filter(|k| k.len() <= MAX_PARAMS) else {
                continue;
            };
            let mut scope: Vec<String> = a.params.iter().map(|p| p.name.clone()).collect();
            rules.push(Rule {
                says: format!(
                    "the axiom `{}` says `{}`",
                    a.name,
                    show_expr(&a.body, &HashMap::new())
                ),
                kinds,
                body: compile(env, &mut preds, &a.body, &mut scope),
            });
        }
        for p in env.predicates.values() {
            // A world's definitions speak of its geometry, not of a
            // demonstration's entities (see `std::tabletop`).
            if p.module.is_world() {
                continue;
            }
            let Some(def) = &p.definition else { continue };
            let Some(kinds) = param_kinds(&p.params).filter(|k| k.len() <= MAX_PARAMS) else {
                continue;
            };
            let mut scope: Vec<String> = p.params.iter().map(|p| p.name.clone()).collect();
            let head = F::Atom(preds.intern(&p.name), (0..p.params.len()).collect());
            let names: Vec<&str> = p.params.iter().map(|p| p.name.as_str()).collect();
            rules.push(Rule {
                says: format!(
                    "`{}({})` is defined as `{}`",
                    p.name,
                    names.join(", "),
                    show_expr(def, &HashMap::new())
                ),
                kinds,
                body: F::Iff(
                    Box::new(head),
                    Box::new(compile(env, &mut preds, def, &mut scope)),
                ),
            });
        }
        let mut index: Vec<Vec<(usize, Vec<Option<usize>>)>> = Vec::new();
        for (i, r) in rules.iter().enumerate() {
            let mut pats = Vec::new();
            r.body.patterns(r.kinds.len(), &mut pats);
            for (p, pat) in pats {
                let p = p as usize;
                if index.len() <= p {
                    index.resize_with(p + 1, Vec::new);
                }
                if let Some(v) = index.get_mut(p) {
                    v.push((i, pat));
                }
            }
        }
        Vocab {
            env,
            preds,
            rules,
            index,
            actions: HashMap::new(),
        }
    }

    pub(super) fn action(&mut self, name: &str) -> Option<Rc<ActionF<'p>>> {
        if let Some(a) = self.actions.get(name) {
            return a.clone();
        }
        let env = self.env;
        let preds = &mut self.preds;
        let compiled = env.action(ActionSpace::Demo, name).map(|info| {
            let scope: Vec<String> = info.params.iter().map(|p| p.name.clone()).collect();
            let mut one = |e: &Expr| compile(env, preds, e, &mut scope.clone());
            let pre = info.pre.iter().map(&mut one).collect();
            let effect = info.effect.iter().map(&mut one).collect();
            Rc::new(ActionF { info, pre, effect })
        });
        self.actions.insert(name.to_string(), compiled.clone());
        compiled
    }
}
