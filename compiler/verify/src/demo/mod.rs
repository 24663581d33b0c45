//! Demonstrations: are the states of a Video2Demo `demo` consistent with the
//! vocabulary's axioms, with each other, and with the declared actions?
//!
//! # Semantics
//!
//! The reading is ground and open-world:
//!
//! - **Entities** are the argument names that occur anywhere in the demo
//!   (states and actions), compared as exact strings. Scene objects of the
//!   same name lend an entity their kind; other entities have no known kind.
//! - **Atoms and instants.** A fact `p(a, b)` is a truth value `p(a,b)` at an
//!   instant, and `not p(a, b)` its negation. A fact that is not stated is
//!   *unknown*, not false. The `start:` of timestep t is one instant, its
//!   `end:` the next; the `end:` of a timestep and the `start:` of the one
//!   after it (in the order the demo lists them) describe the *same*
//!   instant, so they share variables: instant k lies between the k-th and
//!   the (k+1)-th timestep, and its variables are named `sk:p(a,b)` (with a
//!   `dN.` prefix when a file has several demos).
//! - **Axioms** `axiom name(params): body` hold at every instant for every
//!   tuple of entities; quantifiers in a body range over the entities too,
//!   and `==`/`!=` between parameters compare entity names. A predicate's
//!   definition `predicate p(x) = body` is the axiom `p(x) <-> body`. Parts
//!   of a formula the demo world cannot give a meaning to (geometry and
//!   arithmetic, strings, relation-typed parameters) are *opaque*: a fresh
//!   variable, free to be either truth value.
//! - **Actions** declared for demos (`std::video2demo` or the file) with
//!   `pre:`/`effect:` formulas are instantiated with the timestep's
//!   arguments; undeclared actions, and actions given the wrong number of
//!   arguments (the type checker reports those), are ignored.
//!
//! # Checks
//!
//! - E0601: one state (a `start:` or an `end:`) alone, with the axioms at its
//!   instant, is unsatisfiable.
//! - E0602: `end` of t and `start` of t+1 are each satisfiable but not
//!   together.
//! - E0603 / E0604: the end (start) state, consistent by itself, with the
//!   action's effect (precondition) is unsatisfiable.
//!
//! Each fact, effect, precondition and ground axiom instance is a tracked
//! assertion whose label (`start#2`, `end#0`, `effect#1`, `rule#7`) names
//! its role and index, so an unsat core maps back to source spans and axiom
//! names. Queries that are the same up to the instant and a renaming of
//! entities (the same predicates and polarities in the same roles, the
//! same action, in the same demo; the axioms name no entity, so such
//! queries are the same formula) are asked once. A small three-valued
//! search for a model settles the plainly consistent ones without the
//! solver (a model found is a model: this never hides an error); the rest
//! go to one [`solve_all`] call, sharing one solver context.
//!
//! # Grounding, and why it is sound
//!
//! Grounding every axiom for every tuple of entities at every instant is
//! `entities^arity × instants` instances: far too many for a long demo, and
//! almost all of them irrelevant. A query instead grounds the *closure* of
//! its own atoms: starting from the atoms of its facts (and of the action's
//! formulas), an axiom instance is added when one of its atoms matches an
//! atom already present (binding the parameters that atom mentions), and
//! the atoms of the new instance join the set. Parameters that no matching
//! atom binds, and quantifiers that are universal in effect (`forall` in
//! positive position, `exists` under an odd number of negations), range over
//! the entities the *query* mentions; existential ones range over all the
//! entities of the demo (an opaque variable above [`MAX_EXISTS`] of them).
//! A typed parameter or universal variable takes only entities known to be
//! of its kind, an existential one every entity that may be.
//!
//! Every one of these choices only ever *drops* ground constraints or
//! *weakens* them (a conjunction over fewer entities, a disjunction over
//! more, an opaque variable for a formula): the grounded query is implied by
//! the full grounding, so when it is unsatisfiable, so is the full one. An
//! error is therefore never reported for a consistent demo (sound). The
//! converse holds when every axiom instance left out can be satisfied by
//! making its atoms outside the closure false, given any values of the
//! atoms in it; this is true of every axiom of `std::video2demo` (each is a
//! clash, a converse or an asymmetry between atoms that all mention every
//! parameter, except `holding_or_empty`, whose only other atom
//! `human_is_holding(x)` falls outside the closure), so for that vocabulary
//! the check is exact. A query whose grounding hit a bound
//! ([`MAX_INSTANCES`], [`MAX_EXISTS`]) and came out satisfiable is reported in
//! [`DemoReport::unknown`], since an error may have been missed.

use crate::solver::{solve_all, Query, SolverOptions, Tracked, Verdict};
use crate::term::{self, Assignment, B};
use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::{sort_diagnostics, Diagnostic};
use grasp_compiler::ir::{Demo, DemoStep, Fact, Program};
use grasp_compiler::resolve::{ActionInfo, ActionSpace, Env, ParamInfo, Ty, INTRINSICS};
use grasp_compiler::source::Span;
use grasp_compiler::syntax::ast::{BinOp, Expr, Ident, Name, Quantifier, UnOp};
use std::collections::{BTreeSet, HashMap, HashSet};
use std::fmt::Write as _;
use std::rc::Rc;
use std::time::Duration;

/// Ground axiom instances per query before the grounding gives up (and the
/// query, if satisfiable, is reported as undecided).
pub const MAX_INSTANCES: usize = 20_000;
/// Largest domain an existential quantifier is expanded over; above it the
/// quantified formula is opaque.
pub const MAX_EXISTS: usize = 512;
/// Axioms and definitions with more parameters are not grounded (which
/// only drops constraints).
const MAX_PARAMS: usize = 8;

/// What [`check_demos`] found.
#[derive(Debug, Clone, Default)]
pub struct DemoReport {
    /// E0601–E0604, sorted by position.
    pub diagnostics: Vec<Diagnostic>,
    /// Queries sent to the solver. Identical queries are asked once, and
    /// those a small search finds a model of are not sent (see
    /// `presolved`).
    pub queries: usize,
    /// Distinct queries found satisfiable without the solver.
    pub presolved: usize,
    /// The queries as SMT-LIB (query name, text), when `dump_smt` is set.
    pub smt2: Vec<(String, String)>,
    /// Checks the solver could not decide, or decided only on a partial
    /// grounding: (query name, where, why). The caller reports them.
    pub unknown: Vec<(String, Span, String)>,
    /// Time spent in the solver.
    pub solver_time: Duration,
}

/// A fast hasher for the many small keys of grounding (FxHash's mix).
#[derive(Default, Clone, Copy)]
struct Fx(u64);

impl std::hash::Hasher for Fx {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut w = [0u8; 8];
            w.copy_from_slice(c);
            self.add(u64::from_le_bytes(w));
        }
        for b in chunks.remainder() {
            self.add(u64::from(*b));
        }
    }

    fn write_u8(&mut self, i: u8) {
        self.add(u64::from(i));
    }

    fn write_u32(&mut self, i: u32) {
        self.add(u64::from(i));
    }

    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }

    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }
}

impl Fx {
    fn add(&mut self, w: u64) {
        self.0 = (self.0.rotate_left(5) ^ w).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

type FxMap<K, V> = HashMap<K, V, std::hash::BuildHasherDefault<Fx>>;
type FxSet<K> = HashSet<K, std::hash::BuildHasherDefault<Fx>>;

// ================================================================== formulas

/// Predicate names, interned.
#[derive(Default)]
struct Preds {
    ids: FxMap<String, u32>,
    names: Vec<String>,
}

impl Preds {
    fn intern(&mut self, name: &str) -> u32 {
        if let Some(id) = self.ids.get(name) {
            return *id;
        }
        let id = u32::try_from(self.names.len()).unwrap_or(u32::MAX);
        self.ids.insert(name.to_string(), id);
        self.names.push(name.to_string());
        id
    }

    fn name(&self, id: u32) -> &str {
        self.names.get(id as usize).map_or("?", String::as_str)
    }
}

/// A formula compiled for grounding: variables are slots in a binding stack
/// (the parameters first, then quantified variables, innermost last).
#[derive(Debug, Clone)]
enum F {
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
    fn has_quant(&self) -> bool {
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
    fn patterns(&self, params: usize, out: &mut Vec<(u32, Vec<Option<usize>>)>) {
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
fn canonical<'a>(env: &'a Env, name: &'a str) -> &'a str {
    if env.predicates.contains_key(name) {
        return name;
    }
    env.relation_key(name).unwrap_or(name)
}

fn kind_of(ty: Option<&str>) -> Option<String> {
    match ty {
        None | Some("object") => None,
        Some(k) => Some(k.to_string()),
    }
}

fn slot(scope: &[String], name: &str) -> Option<usize> {
    scope.iter().rposition(|s| s == name)
}

fn is_intrinsic(name: &str) -> bool {
    INTRINSICS.iter().any(|(n, _, _)| *n == name)
}

/// Whether an expression is a formula (as opposed to a number, an entity or
/// a point).
fn is_formula(e: &Expr, scope: &[String]) -> bool {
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

fn compile(env: &Env, preds: &mut Preds, e: &Expr, scope: &mut Vec<String>) -> F {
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
struct Rule {
    /// "the axiom `x` says `…`"
    says: String,
    kinds: Vec<Option<String>>,
    body: F,
}

/// An action's formulas, compiled.
struct ActionF<'p> {
    info: &'p ActionInfo,
    pre: Vec<F>,
    effect: Vec<F>,
}

struct Vocab<'p> {
    env: &'p Env,
    preds: Preds,
    rules: Vec<Rule>,
    /// By predicate: (rule, pattern) for every atom of every rule.
    index: Vec<Vec<(usize, Vec<Option<usize>>)>>,
    actions: HashMap<String, Option<Rc<ActionF<'p>>>>,
}

fn param_kinds(params: &[ParamInfo]) -> Option<Vec<Option<String>>> {
    params
        .iter()
        .map(|p| match &p.ty {
            Ty::Object(k) => Some(kind_of(k.as_deref())),
            _ => None,
        })
        .collect()
}

impl<'p> Vocab<'p> {
    fn new(env: &'p Env) -> Vocab<'p> {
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

    fn action(&mut self, name: &str) -> Option<Rc<ActionF<'p>>> {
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

// ================================================================== grounding

/// The entities of one demo.
struct Entities<'p> {
    env: &'p Env,
    names: Vec<String>,
    ids: FxMap<String, u32>,
    /// The scene kind of each entity, when it is a scene object.
    kinds: Vec<Option<String>>,
}

impl<'p> Entities<'p> {
    fn new(program: &'p Program, demo: &Demo) -> Entities<'p> {
        let mut e = Entities {
            env: &program.env,
            names: Vec::new(),
            ids: FxMap::default(),
            kinds: Vec::new(),
        };
        for s in &demo.steps {
            for f in s.start.iter().chain(&s.action).chain(&s.end) {
                for a in &f.args {
                    if !e.ids.contains_key(a) {
                        let id = u32::try_from(e.names.len()).unwrap_or(u32::MAX);
                        e.ids.insert(a.clone(), id);
                        e.names.push(a.clone());
                        let kind = if program.objects.is_empty() {
                            None
                        } else {
                            program
                                .find_object(a)
                                .and_then(|o| program.object(o))
                                .map(|o| o.kind.clone())
                        };
                        e.kinds.push(kind);
                    }
                }
            }
        }
        e
    }

    fn id(&self, name: &str) -> u32 {
        self.ids.get(name).copied().unwrap_or(0)
    }

    fn name(&self, id: u32) -> &str {
        self.names.get(id as usize).map_or("?", String::as_str)
    }

    fn scene_kind(&self, id: u32) -> Option<&str> {
        self.kinds.get(id as usize).and_then(|k| k.as_deref())
    }

    /// Known to be of the kind.
    fn definitely(&self, id: u32, kind: &Option<String>) -> bool {
        match kind {
            None => true,
            Some(k) => self
                .scene_kind(id)
                .is_some_and(|sk| self.env.kind_is(sk, k)),
        }
    }

    /// Not known to be of another kind.
    fn possibly(&self, id: u32, kind: &Option<String>) -> bool {
        match kind {
            None => true,
            Some(k) => self.scene_kind(id).is_none_or(|sk| self.env.kind_is(sk, k)),
        }
    }

    fn len(&self) -> u32 {
        u32::try_from(self.names.len()).unwrap_or(u32::MAX)
    }
}

/// A short tuple of entity ids, inline up to four.
///
/// INVARIANT: `Inline` holds at most four elements (zeros after them) and
/// `Heap` more than four, so equal tuples have equal representations.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum Tup {
    Inline(u8, [u32; 4]),
    Heap(Vec<u32>),
}

impl Tup {
    fn new() -> Tup {
        Tup::Inline(0, [0; 4])
    }

    fn as_slice(&self) -> &[u32] {
        match self {
            Tup::Inline(n, a) => a.get(..*n as usize).unwrap_or(&[]),
            Tup::Heap(v) => v,
        }
    }

    fn len(&self) -> usize {
        self.as_slice().len()
    }

    fn push(&mut self, x: u32) {
        match self {
            Tup::Inline(n, a) if (*n as usize) < a.len() => {
                if let Some(slot) = a.get_mut(*n as usize) {
                    *slot = x;
                }
                *n += 1;
            }
            Tup::Inline(..) => {
                let mut v = self.as_slice().to_vec();
                v.push(x);
                *self = Tup::Heap(v);
            }
            Tup::Heap(v) => v.push(x),
        }
    }

    fn pop(&mut self) {
        match self {
            Tup::Inline(n, a) => {
                if *n > 0 {
                    *n -= 1;
                    if let Some(slot) = a.get_mut(*n as usize) {
                        *slot = 0;
                    }
                }
            }
            Tup::Heap(v) => {
                v.pop();
                if v.len() <= 4 {
                    let mut t = Tup::new();
                    for x in v.iter() {
                        t.push(*x);
                    }
                    *self = t;
                }
            }
        }
    }
}

/// A node of a ground formula; children are node ids in the same arena.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum G {
    Const(bool),
    /// An atom of the query (`Ground::atoms`).
    Atom(u32),
    Not(u32),
    /// `kids[start..start + len]`
    And(u32, u32),
    Or(u32, u32),
    Implies(u32, u32),
    Iff(u32, u32),
}

const FALSE: u32 = 0;
const TRUE: u32 = 1;

/// What a tracked assertion is: a fact or an action formula of a role (by
/// index), or an instance of a rule.
#[derive(Debug, Clone, Copy)]
enum Label {
    Role(Role, usize),
    Rule(usize),
}

impl Label {
    fn text(self) -> String {
        match self {
            Label::Role(r, i) => format!("{}#{i}", r.tag()),
            Label::Rule(i) => format!("rule#{i}"),
        }
    }
}

/// One query, ground: an arena of nodes over the query's atoms, and the
/// tracked assertions. Cheap to build and to search; turned into solver
/// terms (with readable variable names) only when the solver must decide.
#[derive(Default)]
struct Ground {
    nodes: Vec<G>,
    kids: Vec<u32>,
    /// (predicate, entities), or `None` for an opaque variable.
    atoms: Vec<Option<(u32, Tup)>>,
    atom_node: Vec<u32>,
    tracked: Vec<(Label, u32)>,
    /// The grounding hit a bound: a satisfiable verdict proves nothing.
    approx: bool,
}

impl Ground {
    fn node(&self, i: u32) -> G {
        self.nodes
            .get(i as usize)
            .copied()
            .unwrap_or(G::Const(true))
    }

    fn kids(&self, start: u32, len: u32) -> &[u32] {
        let (s, l) = (start as usize, len as usize);
        self.kids.get(s..s + l).unwrap_or(&[])
    }

    /// The solver's view: named variables and tracked terms.
    fn terms(&self, preds: &Preds, ents: &Entities<'_>, instant: &str) -> Vec<Tracked> {
        let vars: Vec<B> = self
            .atoms
            .iter()
            .enumerate()
            .map(|(i, a)| match a {
                Some((p, args)) => {
                    let names: Vec<&str> = args.as_slice().iter().map(|e| ents.name(*e)).collect();
                    term::bool_var(format!("{instant}{}({})", preds.name(*p), names.join(",")))
                }
                None => term::bool_var(format!("{instant}?{i}")),
            })
            .collect();
        let mut memo: Vec<Option<B>> = vec![None; self.nodes.len()];
        self.tracked
            .iter()
            .map(|(l, t)| Tracked {
                label: l.text(),
                term: self.term(*t, &vars, &mut memo),
            })
            .collect()
    }

    fn term(&self, i: u32, vars: &[B], memo: &mut [Option<B>]) -> B {
        if let Some(Some(b)) = memo.get(i as usize) {
            return b.clone();
        }
        let b = match self.node(i) {
            G::Const(v) => term::bool_const(v),
            G::Atom(a) => vars.get(a as usize).cloned().unwrap_or_else(term::tt),
            G::Not(x) => term::not(self.term(x, vars, memo)),
            G::And(s, l) => {
                let parts: Vec<B> = self
                    .kids(s, l)
                    .iter()
                    .map(|k| self.term(*k, vars, memo))
                    .collect();
                term::and(parts)
            }
            G::Or(s, l) => {
                let parts: Vec<B> = self
                    .kids(s, l)
                    .iter()
                    .map(|k| self.term(*k, vars, memo))
                    .collect();
                term::or(parts)
            }
            G::Implies(a, c) => term::implies(self.term(a, vars, memo), self.term(c, vars, memo)),
            G::Iff(a, c) => term::iff(self.term(a, vars, memo), self.term(c, vars, memo)),
        };
        if let Some(m) = memo.get_mut(i as usize) {
            *m = Some(b.clone());
        }
        b
    }
}

/// The buffers of a grounding, kept from one query to the next so that
/// their capacity is reused.
#[derive(Default)]
struct Pool {
    g: Ground,
    local: Vec<u32>,
    atom_ids: FxMap<(u32, Tup), u32>,
    work: Vec<u32>,
    instances: FxSet<(usize, Tup)>,
    stack: Vec<u32>,
    tuples: Vec<Tup>,
}

/// The grounding of one query at one instant.
struct Grounder<'c, 'p> {
    vocab: &'c Vocab<'p>,
    ents: &'c Entities<'p>,
    /// The entities the query mentions: the domain of universal variables.
    local: Vec<u32>,
    g: Ground,
    atom_ids: FxMap<(u32, Tup), u32>,
    work: Vec<u32>,
    instances: FxSet<(usize, Tup)>,
    /// Scratch: children of the junctions being built.
    stack: Vec<u32>,
    /// Scratch: rule instances to ground.
    tuples: Vec<Tup>,
}

impl<'c, 'p> Grounder<'c, 'p> {
    /// A grounder that reuses the pool's buffers (emptied).
    fn new(vocab: &'c Vocab<'p>, ents: &'c Entities<'p>, pool: Pool) -> Grounder<'c, 'p> {
        let Pool {
            mut g,
            mut local,
            mut atom_ids,
            mut work,
            mut instances,
            mut stack,
            mut tuples,
        } = pool;
        g.nodes.clear();
        g.nodes.extend([G::Const(false), G::Const(true)]);
        g.kids.clear();
        g.atoms.clear();
        g.atom_node.clear();
        g.tracked.clear();
        g.approx = false;
        local.clear();
        atom_ids.clear();
        work.clear();
        instances.clear();
        stack.clear();
        tuples.clear();
        Grounder {
            vocab,
            ents,
            local,
            g,
            atom_ids,
            work,
            instances,
            stack,
            tuples,
        }
    }

    fn into_pool(self) -> Pool {
        Pool {
            g: self.g,
            local: self.local,
            atom_ids: self.atom_ids,
            work: self.work,
            instances: self.instances,
            stack: self.stack,
            tuples: self.tuples,
        }
    }

    fn push(&mut self, n: G) -> u32 {
        let id = u32::try_from(self.g.nodes.len()).unwrap_or(u32::MAX);
        self.g.nodes.push(n);
        id
    }

    fn konst(v: bool) -> u32 {
        if v {
            TRUE
        } else {
            FALSE
        }
    }

    fn new_atom(&mut self, def: Option<(u32, Tup)>) -> u32 {
        let id = u32::try_from(self.g.atoms.len()).unwrap_or(u32::MAX);
        self.g.atoms.push(def);
        let node = self.push(G::Atom(id));
        self.g.atom_node.push(node);
        node
    }

    fn fresh(&mut self) -> u32 {
        self.new_atom(None)
    }

    fn atom(&mut self, pred: u32, args: Tup) -> u32 {
        let key = (pred, args);
        if let Some(a) = self.atom_ids.get(&key) {
            return self.g.atom_node.get(*a as usize).copied().unwrap_or(TRUE);
        }
        let id = u32::try_from(self.g.atoms.len()).unwrap_or(u32::MAX);
        self.work.push(id);
        let node = self.new_atom(Some(key.clone()));
        self.atom_ids.insert(key, id);
        node
    }

    fn not(&mut self, x: u32) -> u32 {
        match self.g.node(x) {
            G::Const(v) => Self::konst(!v),
            G::Not(y) => y,
            _ => self.push(G::Not(x)),
        }
    }

    /// The conjunction (`and`) or disjunction of `stack[base..]`, which it
    /// pops.
    fn junction(&mut self, base: usize, and: bool) -> u32 {
        // `and`: true is neutral and false absorbs; `or` the other way.
        let (neutral, absorb) = if and { (TRUE, FALSE) } else { (FALSE, TRUE) };
        let start = self.g.kids.len();
        let mut absorbed = false;
        for p in self.stack.drain(base..) {
            if p == absorb {
                absorbed = true;
            } else if p != neutral {
                self.g.kids.push(p);
            }
        }
        let len = self.g.kids.len() - start;
        if absorbed || len < 2 {
            let one = if len == 1 { self.g.kids.pop() } else { None };
            self.g.kids.truncate(start);
            return if absorbed {
                absorb
            } else {
                one.unwrap_or(neutral)
            };
        }
        let start = u32::try_from(start).unwrap_or(u32::MAX);
        let len = u32::try_from(len).unwrap_or(u32::MAX);
        self.push(if and {
            G::And(start, len)
        } else {
            G::Or(start, len)
        })
    }

    fn implies(&mut self, a: u32, c: u32) -> u32 {
        match (a, c) {
            (FALSE, _) | (_, TRUE) => TRUE,
            (TRUE, _) => c,
            (_, FALSE) => self.not(a),
            _ => self.push(G::Implies(a, c)),
        }
    }

    fn iff(&mut self, a: u32, c: u32) -> u32 {
        match (a, c) {
            (TRUE, _) => c,
            (_, TRUE) => a,
            (FALSE, _) => self.not(c),
            (_, FALSE) => self.not(a),
            _ => self.push(G::Iff(a, c)),
        }
    }

    /// Ground `f` under `bind`; `pos` is the polarity of the position.
    fn ground(&mut self, f: &F, bind: &mut Vec<u32>, pos: bool) -> u32 {
        match f {
            F::Const(v) => Self::konst(*v),
            F::Opaque => self.fresh(),
            F::Atom(p, slots) => {
                let mut args = Tup::new();
                for s in slots {
                    match bind.get(*s) {
                        Some(e) => args.push(*e),
                        None => return self.fresh(),
                    }
                }
                self.atom(*p, args)
            }
            F::Not(x) => {
                let x = self.ground(x, bind, !pos);
                self.not(x)
            }
            F::And(xs) | F::Or(xs) => {
                let base = self.stack.len();
                for x in xs {
                    let t = self.ground(x, bind, pos);
                    self.stack.push(t);
                }
                self.junction(base, matches!(f, F::And(_)))
            }
            F::Implies(a, c) => {
                let a = self.ground(a, bind, !pos);
                let c = self.ground(c, bind, pos);
                self.implies(a, c)
            }
            F::Iff(a, c) => {
                if a.has_quant() || c.has_quant() {
                    // Each side occurs in both polarities: ground each
                    // direction with its own.
                    let a1 = self.ground(a, bind, !pos);
                    let c1 = self.ground(c, bind, pos);
                    let c2 = self.ground(c, bind, !pos);
                    let a2 = self.ground(a, bind, pos);
                    let there = self.implies(a1, c1);
                    let back = self.implies(c2, a2);
                    let base = self.stack.len();
                    self.stack.extend([there, back]);
                    self.junction(base, true)
                } else {
                    let a = self.ground(a, bind, pos);
                    let c = self.ground(c, bind, pos);
                    self.iff(a, c)
                }
            }
            F::Same(i, j) => match (bind.get(*i), bind.get(*j)) {
                (Some(x), Some(y)) => Self::konst(x == y),
                _ => self.fresh(),
            },
            F::Quant { exists, kind, body } => {
                let universal = *exists != pos;
                let domain: Vec<u32> = if universal {
                    self.local
                        .iter()
                        .copied()
                        .filter(|e| self.ents.definitely(*e, kind))
                        .collect()
                } else {
                    if self.ents.names.len() > MAX_EXISTS {
                        self.g.approx = true;
                        return self.fresh();
                    }
                    (0..self.ents.len())
                        .filter(|e| self.ents.possibly(*e, kind))
                        .collect()
                };
                let base = self.stack.len();
                for e in domain {
                    bind.push(e);
                    let t = self.ground(body, bind, pos);
                    self.stack.push(t);
                    bind.pop();
                }
                self.junction(base, !*exists)
            }
        }
    }

    /// Add the rule instances connected to the atoms so far, and theirs.
    fn close(&mut self) {
        let vocab = self.vocab;
        let mut tuples = std::mem::take(&mut self.tuples);
        let mut bind: Vec<u32> = Vec::new();
        while let Some(atom) = self.work.pop() {
            let Some(Some((pred, args))) = self.g.atoms.get(atom as usize).cloned() else {
                continue;
            };
            let Some(pats) = vocab.index.get(pred as usize) else {
                continue;
            };
            for (ri, pat) in pats {
                let Some(rule) = vocab.rules.get(*ri) else {
                    continue;
                };
                if pat.len() != args.len() {
                    continue;
                }
                let mut binding = [None; MAX_PARAMS];
                let mut ok = true;
                for (s, a) in pat.iter().zip(args.as_slice()) {
                    let Some(pi) = s else { continue };
                    match binding.get_mut(*pi) {
                        Some(b @ None) => *b = Some(*a),
                        Some(Some(x)) if *x == *a => {}
                        _ => {
                            ok = false;
                            break;
                        }
                    }
                }
                let Some(binding) = binding.get(..rule.kinds.len()).filter(|_| ok) else {
                    continue;
                };
                tuples.clear();
                self.tuples_of(binding, &rule.kinds, &mut Tup::new(), &mut tuples);
                for tuple in tuples.drain(..) {
                    let key = (*ri, tuple);
                    if self.instances.contains(&key) {
                        continue;
                    }
                    if self.instances.len() >= MAX_INSTANCES {
                        self.g.approx = true;
                        self.work.clear();
                        return;
                    }
                    bind.clear();
                    bind.extend_from_slice(key.1.as_slice());
                    self.instances.insert(key);
                    let t = self.ground(&rule.body, &mut bind, true);
                    if t != TRUE {
                        self.g.tracked.push((Label::Rule(*ri), t));
                    }
                }
            }
        }
        self.tuples = tuples;
    }

    /// The instances of a rule's parameters: bound ones as matched (when of
    /// their kind), the others over the query's entities (of their kind).
    fn tuples_of(
        &self,
        binding: &[Option<u32>],
        kinds: &[Option<String>],
        cur: &mut Tup,
        out: &mut Vec<Tup>,
    ) {
        let i = cur.len();
        let (Some(b), Some(k)) = (binding.get(i), kinds.get(i)) else {
            out.push(cur.clone());
            return;
        };
        match b {
            Some(e) => {
                if self.ents.definitely(*e, k) {
                    cur.push(*e);
                    self.tuples_of(binding, kinds, cur, out);
                    cur.pop();
                }
            }
            None => {
                for e in &self.local {
                    if self.ents.definitely(*e, k) {
                        cur.push(*e);
                        self.tuples_of(binding, kinds, cur, out);
                        cur.pop();
                    }
                }
            }
        }
    }
}

// ================================================================== quick models

/// Decisions the quick search may take before it leaves a query to the
/// solver.
const QUICK_DECISIONS: usize = 256;

/// Whether a small search finds a model of the query, which then needs no
/// solver call: most states of a demo are plainly consistent. The search
/// fixes the facts, then assigns the other atoms (false first) under
/// three-valued evaluation, within [`QUICK_DECISIONS`] decisions. `false`
/// means only "not found": the solver decides.
fn quick_sat(g: &Ground) -> bool {
    let n = g.atoms.len();
    let mut a: Vec<Option<bool>> = vec![None; n];
    let mut rest: Vec<u32> = Vec::new();
    for (_, t) in &g.tracked {
        let lit = match g.node(*t) {
            G::Atom(x) => Some((x, true)),
            G::Not(y) => match g.node(y) {
                G::Atom(x) => Some((x, false)),
                _ => None,
            },
            _ => None,
        };
        match lit {
            Some((x, v)) => match a.get_mut(x as usize) {
                Some(Some(old)) if *old != v => return false,
                Some(slot) => *slot = Some(v),
                None => return false,
            },
            None if *t == TRUE => {}
            None => rest.push(*t),
        }
    }
    let mut budget = QUICK_DECISIONS;
    search(g, &rest, &mut a, &mut budget)
}

/// The first atom of `t` without a value.
fn unassigned(g: &Ground, t: u32, a: &[Option<bool>]) -> Option<u32> {
    match g.node(t) {
        G::Const(_) => None,
        G::Atom(x) => matches!(a.get(x as usize), Some(None)).then_some(x),
        G::Not(x) => unassigned(g, x, a),
        G::And(s, l) | G::Or(s, l) => g.kids(s, l).iter().find_map(|k| unassigned(g, *k, a)),
        G::Implies(p, c) | G::Iff(p, c) => unassigned(g, p, a).or_else(|| unassigned(g, c, a)),
    }
}

/// Depth-first: branch (false first) on an atom of the first constraint the
/// assignment leaves undecided.
fn search(g: &Ground, cs: &[u32], a: &mut [Option<bool>], budget: &mut usize) -> bool {
    let mut pick = None;
    let mut open = false;
    for c in cs {
        match eval3(g, *c, a) {
            Some(false) => return false,
            None => {
                open = true;
                if pick.is_none() {
                    pick = unassigned(g, *c, a);
                }
            }
            Some(true) => {}
        }
    }
    if !open {
        return true;
    }
    let Some(v) = pick else { return false };
    for value in [false, true] {
        if *budget == 0 {
            break;
        }
        *budget -= 1;
        if let Some(x) = a.get_mut(v as usize) {
            *x = Some(value);
        }
        if search(g, cs, a, budget) {
            return true;
        }
    }
    if let Some(x) = a.get_mut(v as usize) {
        *x = None;
    }
    false
}

/// Kleene's three-valued evaluation: `None` when the assigned atoms do not
/// decide the node.
fn eval3(g: &Ground, t: u32, a: &[Option<bool>]) -> Option<bool> {
    match g.node(t) {
        G::Const(v) => Some(v),
        G::Atom(x) => a.get(x as usize).copied().flatten(),
        G::Not(x) => eval3(g, x, a).map(|v| !v),
        G::And(s, l) => {
            let mut all = Some(true);
            for k in g.kids(s, l) {
                match eval3(g, *k, a) {
                    Some(false) => return Some(false),
                    None => all = None,
                    Some(true) => {}
                }
            }
            all
        }
        G::Or(s, l) => {
            let mut any = Some(false);
            for k in g.kids(s, l) {
                match eval3(g, *k, a) {
                    Some(true) => return Some(true),
                    None => any = None,
                    Some(false) => {}
                }
            }
            any
        }
        G::Implies(p, c) => match (eval3(g, p, a), eval3(g, c, a)) {
            (Some(false), _) | (_, Some(true)) => Some(true),
            (Some(true), Some(false)) => Some(false),
            _ => None,
        },
        G::Iff(p, c) => Some(eval3(g, p, a)? == eval3(g, c, a)?),
    }
}

// ================================================================== queries

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Start,
    End,
    Pre,
    Effect,
}

impl Role {
    fn tag(self) -> &'static str {
        match self {
            Role::Start => "start",
            Role::End => "end",
            Role::Pre => "pre",
            Role::Effect => "effect",
        }
    }

    fn parse(s: &str) -> Option<Role> {
        match s {
            "start" => Some(Role::Start),
            "end" => Some(Role::End),
            "pre" => Some(Role::Pre),
            "effect" => Some(Role::Effect),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// The start (`end == false`) or end state of the step.
    State {
        end: bool,
    },
    /// The end of the previous step with the start of this one.
    Connect,
    Pre,
    Effect,
}

/// One check of one demo step; several may share a query.
#[derive(Debug, Clone, Copy)]
struct Check {
    demo: usize,
    step: usize,
    kind: Kind,
    query: usize,
}

/// The action of a step, when it is declared with the right arity.
struct StepAction<'p> {
    f: Rc<ActionF<'p>>,
    args: Vec<u32>,
}

/// Collects the checks, grounds each distinct query once, and decides the
/// plainly satisfiable ones on the spot (so they are dropped at once); the
/// rest wait for the solver.
struct Builder {
    /// Send every query to the solver (for `dump_smt`).
    send_all: bool,
    /// Per distinct query: its verdict when decided here.
    verdicts: Vec<Option<Verdict>>,
    approx: Vec<bool>,
    /// The queries for the solver, with their distinct-query index.
    send: Vec<(usize, Query)>,
    seen: FxMap<String, usize>,
    checks: Vec<Check>,
    pool: Pool,
    /// Scratch for query keys.
    key: String,
}

/// The identity of a query up to the instant and a renaming of entities:
/// roles, predicates and polarities in order, entities numbered by first
/// occurrence (with their kind, when a scene gives one). The axioms and
/// actions name no entity, so two queries with the same key are the same
/// formula over renamed variables, with the same core labels.
struct KeyBuilder<'e, 'p> {
    ents: &'e Entities<'p>,
    key: String,
    order: Vec<u32>,
}

impl KeyBuilder<'_, '_> {
    fn entity(&mut self, e: u32) {
        let n = match self.order.iter().position(|x| *x == e) {
            Some(n) => n,
            None => {
                self.order.push(e);
                self.key.push('\u{4}');
                if let Some(k) = self.ents.scene_kind(e) {
                    self.key.push_str(k);
                }
                self.order.len() - 1
            }
        };
        let _ = write!(self.key, "\u{2}{n}");
    }

    fn fact(&mut self, role: Role, f: &Fact) {
        self.key.push('\u{1}');
        self.key.push_str(role.tag());
        if f.negated {
            self.key.push('!');
        }
        self.key.push_str(&f.predicate);
        for a in &f.args {
            self.entity(self.ents.id(a));
        }
    }
}

/// Where and what one query asks.
struct Ask<'a, 'p> {
    check: (usize, usize, Kind),
    /// The instant, for variable names: `s3:` or `d1.s3:`.
    prefix: &'a str,
    instant: usize,
    groups: &'a [(Role, &'a [Fact])],
    action: Option<(&'a StepAction<'p>, Role)>,
}

fn ask<'a, 'p>(
    prefix: &'a str,
    check: (usize, usize, Kind),
    instant: usize,
    groups: &'a [(Role, &'a [Fact])],
    action: Option<(&'a StepAction<'p>, Role)>,
) -> Ask<'a, 'p> {
    Ask {
        check,
        prefix,
        instant,
        groups,
        action,
    }
}

impl Builder {
    /// Add a check; identical queries are shared.
    fn add<'p>(
        &mut self,
        program: &Program,
        vocab: &Vocab<'p>,
        ents: &Entities<'p>,
        ask: Ask<'_, 'p>,
    ) {
        let (demo, step, kind) = ask.check;
        let mut key = std::mem::take(&mut self.key);
        key.clear();
        let mut kb = KeyBuilder {
            ents,
            key,
            order: Vec::new(),
        };
        let _ = write!(kb.key, "{demo}");
        for (role, facts) in ask.groups {
            for f in *facts {
                kb.fact(*role, f);
            }
        }
        if let Some((a, role)) = &ask.action {
            kb.key.push('\u{3}');
            kb.key.push_str(role.tag());
            kb.key.push_str(&a.f.info.name);
            for e in &a.args {
                kb.entity(*e);
            }
        }
        let check = |query| Check {
            demo,
            step,
            kind,
            query,
        };
        if let Some(q) = self.seen.get(&kb.key) {
            self.checks.push(check(*q));
            self.key = kb.key;
            return;
        }
        let pool = build_query(
            vocab,
            ents,
            ask.groups,
            ask.action,
            std::mem::take(&mut self.pool),
        );
        let ground = &pool.g;
        let q = self.verdicts.len();
        if !self.send_all && quick_sat(ground) {
            self.verdicts.push(Some(Verdict::Fails {
                model: Assignment::default(),
            }));
        } else {
            self.verdicts.push(None);
            let instant = format!("{}s{}:", ask.prefix, ask.instant);
            self.send.push((
                q,
                Query {
                    name: check_name(program, &check(q)),
                    assertions: Vec::new(),
                    tracked: ground.terms(&vocab.preds, ents, &instant),
                },
            ));
        }
        self.approx.push(ground.approx);
        self.pool = pool;
        self.seen.insert(kb.key.clone(), q);
        self.key = kb.key;
        self.checks.push(check(q));
    }
}

/// Ground a query into `pool.g`.
fn build_query<'p>(
    vocab: &Vocab<'p>,
    ents: &Entities<'p>,
    groups: &[(Role, &[Fact])],
    action: Option<(&StepAction<'p>, Role)>,
    pool: Pool,
) -> Pool {
    let mut g = Grounder::new(vocab, ents, pool);
    for (_, facts) in groups {
        for f in *facts {
            g.local.extend(f.args.iter().map(|a| ents.id(a)));
        }
    }
    if let Some((a, _)) = &action {
        g.local.extend(a.args.iter().copied());
    }
    g.local.sort_unstable();
    g.local.dedup();
    for (role, facts) in groups {
        for (i, f) in facts.iter().enumerate() {
            let mut args = Tup::new();
            for a in &f.args {
                args.push(ents.id(a));
            }
            let pred = vocab
                .preds
                .ids
                .get(canonical(vocab.env, &f.predicate))
                .copied();
            let atom = match pred {
                Some(p) => g.atom(p, args),
                // Every fact's predicate is interned before grounding.
                None => g.fresh(),
            };
            let t = if f.negated { g.not(atom) } else { atom };
            g.g.tracked.push((Label::Role(*role, i), t));
        }
    }
    if let Some((a, role)) = action {
        let formulas = if role == Role::Pre {
            &a.f.pre
        } else {
            &a.f.effect
        };
        for (j, f) in formulas.iter().enumerate() {
            let mut bind = a.args.clone();
            let t = g.ground(f, &mut bind, true);
            g.g.tracked.push((Label::Role(role, j), t));
        }
    }
    g.close();
    g.into_pool()
}

// ================================================================== the check

/// Check every demo of the program: E0601 (a state contradicts the axioms),
/// E0602 (consecutive states disagree), E0603 (an end state contradicts the
/// action's effect), E0604 (a start state contradicts its precondition).
pub fn check_demos(program: &Program, opts: SolverOptions) -> DemoReport {
    let mut report = DemoReport::default();
    if program.demos.iter().all(|d| d.steps.is_empty()) {
        return report;
    }
    let mut vocab = Vocab::new(&program.env);
    let many = program.demos.len() > 1;
    let ents: Vec<Entities<'_>> = program
        .demos
        .iter()
        .map(|d| Entities::new(program, d))
        .collect();
    for d in &program.demos {
        for s in &d.steps {
            for f in s.start.iter().chain(&s.end) {
                vocab.preds.intern(canonical(&program.env, &f.predicate));
            }
        }
    }
    let mut b = Builder {
        send_all: opts.dump_smt,
        verdicts: Vec::new(),
        approx: Vec::new(),
        send: Vec::new(),
        seen: FxMap::default(),
        checks: Vec::new(),
        pool: Pool::default(),
        key: String::new(),
    };
    for (d, (demo, ents)) in program.demos.iter().zip(&ents).enumerate() {
        let prefix = if many {
            format!("d{d}.")
        } else {
            String::new()
        };
        let mut prev: Option<&DemoStep> = None;
        for (i, step) in demo.steps.iter().enumerate() {
            let action = step.action.as_ref().filter(|a| !a.negated).and_then(|a| {
                let f = vocab.action(&a.predicate)?;
                (f.info.params.len() == a.args.len()).then(|| StepAction {
                    args: a.args.iter().map(|x| ents.id(x)).collect(),
                    f,
                })
            });
            if !step.start.is_empty() {
                let groups = [(Role::Start, step.start.as_slice())];
                b.add(
                    program,
                    &vocab,
                    ents,
                    ask(
                        &prefix,
                        (d, i, Kind::State { end: false }),
                        i,
                        &groups,
                        None,
                    ),
                );
            }
            if !step.end.is_empty() {
                let groups = [(Role::End, step.end.as_slice())];
                b.add(
                    program,
                    &vocab,
                    ents,
                    ask(
                        &prefix,
                        (d, i, Kind::State { end: true }),
                        i + 1,
                        &groups,
                        None,
                    ),
                );
            }
            if let Some(p) = prev.filter(|p| !p.end.is_empty() && !step.start.is_empty()) {
                let groups = [
                    (Role::End, p.end.as_slice()),
                    (Role::Start, step.start.as_slice()),
                ];
                b.add(
                    program,
                    &vocab,
                    ents,
                    ask(&prefix, (d, i, Kind::Connect), i, &groups, None),
                );
            }
            if let Some(a) = &action {
                if !a.f.pre.is_empty() && !step.start.is_empty() {
                    let groups = [(Role::Start, step.start.as_slice())];
                    b.add(
                        program,
                        &vocab,
                        ents,
                        ask(&prefix, (d, i, Kind::Pre), i, &groups, Some((a, Role::Pre))),
                    );
                }
                if !a.f.effect.is_empty() && !step.end.is_empty() {
                    let groups = [(Role::End, step.end.as_slice())];
                    b.add(
                        program,
                        &vocab,
                        ents,
                        ask(
                            &prefix,
                            (d, i, Kind::Effect),
                            i + 1,
                            &groups,
                            Some((a, Role::Effect)),
                        ),
                    );
                }
            }
            prev = Some(step);
        }
    }
    // The queries not decided by the quick search go to one solver context.
    // (With `dump_smt`, every query goes, so the dump is complete.)
    report.queries = b.send.len();
    report.presolved = b.verdicts.len() - b.send.len();
    let mut verdicts = b.verdicts;
    if !b.send.is_empty() {
        let (sent, send): (Vec<usize>, Vec<Query>) = b.send.into_iter().unzip();
        let outcomes = solve_all(&[], &send, opts);
        for ((i, q), o) in sent.iter().zip(&send).zip(outcomes) {
            report.solver_time += o.elapsed;
            if let Some(text) = o.smt2 {
                report.smt2.push((q.name.clone(), text));
            }
            if let Some(v) = verdicts.get_mut(*i) {
                *v = Some(o.verdict);
            }
        }
    }
    let verdict = |q: usize| verdicts.get(q).and_then(Option::as_ref);
    // Whether each state was found consistent (an empty state is).
    let mut consistent: FxMap<(usize, usize, bool), bool> = FxMap::default();
    for c in &b.checks {
        if let Kind::State { end } = c.kind {
            consistent.insert(
                (c.demo, c.step, end),
                matches!(verdict(c.query), Some(Verdict::Fails { .. })),
            );
        }
    }
    let ok = |d: usize, s: usize, end: bool| consistent.get(&(d, s, end)).copied().unwrap_or(true);
    for c in &b.checks {
        let Some(demo) = program.demos.get(c.demo) else {
            continue;
        };
        let Some(step) = demo.steps.get(c.step) else {
            continue;
        };
        let gated = match c.kind {
            Kind::State { .. } => true,
            Kind::Connect => {
                c.step > 0 && ok(c.demo, c.step - 1, true) && ok(c.demo, c.step, false)
            }
            Kind::Pre => ok(c.demo, c.step, false),
            Kind::Effect => ok(c.demo, c.step, true),
        };
        if !gated {
            continue;
        }
        let prev = c.step.checked_sub(1).and_then(|p| demo.steps.get(p));
        match verdict(c.query) {
            Some(Verdict::Holds { core }) => {
                let cx = CoreCx {
                    vocab: &vocab,
                    step,
                    prev,
                    connect: c.kind == Kind::Connect,
                    core,
                };
                let d = match c.kind {
                    Kind::State { end } => cx.inconsistent(end),
                    Kind::Connect => cx.discontinuous(),
                    Kind::Pre => cx.action(Role::Pre),
                    Kind::Effect => cx.action(Role::Effect),
                };
                report.diagnostics.extend(d);
            }
            Some(Verdict::Unknown { reason }) => {
                report.unknown.push((
                    check_name(program, c),
                    check_span(c.kind, step, prev),
                    reason.clone(),
                ));
            }
            Some(Verdict::Fails { .. }) if b.approx.get(c.query).copied().unwrap_or(false) => {
                report.unknown.push((
                    check_name(program, c),
                    check_span(c.kind, step, prev),
                    format!(
                        "the axioms were grounded only in part (more than {MAX_INSTANCES} instances, or an `exists` over more than {MAX_EXISTS} entities)"
                    ),
                ));
            }
            Some(Verdict::Fails { .. }) | None => {}
        }
    }
    sort_diagnostics(&mut report.diagnostics);
    report
}

fn demo_title(demo: &Demo, d: usize) -> String {
    match &demo.name {
        Some(n) => format!("demo `{n}`"),
        None => format!("demo {}", d + 1),
    }
}

/// The name of a check's query, as dumps and undecided checks show it.
fn check_name(program: &Program, c: &Check) -> String {
    let Some(demo) = program.demos.get(c.demo) else {
        return String::new();
    };
    let title = demo_title(demo, c.demo);
    let Some(step) = demo.steps.get(c.step) else {
        return title;
    };
    let n = step.number;
    let action = step.action.as_ref().map(show_fact).unwrap_or_default();
    match c.kind {
        Kind::State { end: false } => format!("{title}: the start of timestep {n} is consistent"),
        Kind::State { end: true } => format!("{title}: the end of timestep {n} is consistent"),
        Kind::Connect => {
            let m = c
                .step
                .checked_sub(1)
                .and_then(|p| demo.steps.get(p))
                .map_or(0, |p| p.number);
            format!("{title}: the end of timestep {m} and the start of timestep {n} agree")
        }
        Kind::Pre => format!("{title}: the start of timestep {n} allows `{action}`"),
        Kind::Effect => format!("{title}: the end of timestep {n} allows the effect of `{action}`"),
    }
}

fn cover(facts: &[Fact]) -> Option<Span> {
    let first = facts.first()?;
    Some(facts.iter().fold(first.span, |s, f| s.to(f.span)))
}

fn check_span(kind: Kind, step: &DemoStep, prev: Option<&DemoStep>) -> Span {
    let s = match kind {
        Kind::State { end: false } => cover(&step.start),
        Kind::State { end: true } => cover(&step.end),
        Kind::Connect => match (prev.and_then(|p| cover(&p.end)), cover(&step.start)) {
            (Some(a), Some(b)) => Some(a.to(b)),
            (a, b) => a.or(b),
        },
        Kind::Pre | Kind::Effect => step.action.as_ref().map(|a| a.span),
    };
    s.unwrap_or(step.span)
}

// ================================================================== diagnostics

/// An unsat core of one check, with what it refers to.
struct CoreCx<'a, 'p> {
    vocab: &'a Vocab<'p>,
    step: &'a DemoStep,
    prev: Option<&'a DemoStep>,
    /// A continuity check: `end#` facts are the previous step's.
    connect: bool,
    core: &'a [String],
}

impl CoreCx<'_, '_> {
    fn items(&self) -> impl Iterator<Item = (Role, usize)> + '_ {
        self.core.iter().filter_map(|l| {
            let (tag, i) = l.split_once('#')?;
            Some((Role::parse(tag)?, i.parse().ok()?))
        })
    }

    /// Facts of the core in `role`, in source order.
    fn facts(&self, role: Role) -> Vec<&Fact> {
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
    fn rules_help(&self) -> Vec<String> {
        let mut seen = BTreeSet::new();
        self.core
            .iter()
            .filter_map(|l| l.strip_prefix("rule#")?.parse::<usize>().ok())
            .filter(|i| seen.insert(*i))
            .filter_map(|i| self.vocab.rules.get(i))
            .map(|r| r.says.clone())
            .collect()
    }

    fn with_rules(&self, mut d: Diagnostic, mut help: Vec<String>) -> Diagnostic {
        help.extend(self.rules_help());
        if !help.is_empty() {
            d = d.with_help(help.join("; "));
        }
        d
    }

    fn inconsistent(&self, end: bool) -> Option<Diagnostic> {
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

    fn discontinuous(&self) -> Option<Diagnostic> {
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

    fn action(&self, role: Role) -> Option<Diagnostic> {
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
fn and_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

fn cannot_hold(facts: &[&Fact]) -> String {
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
fn show_entity(e: &str) -> String {
    if grasp_compiler::fmt::is_identifier(e) {
        e.to_string()
    } else {
        format!("{e:?}")
    }
}

fn show_fact(f: &Fact) -> String {
    let args: Vec<String> = f.args.iter().map(|a| show_entity(a)).collect();
    format!(
        "{}{}({})",
        if f.negated { "not " } else { "" },
        f.predicate,
        args.join(", ")
    )
}

/// A formula as grasp source, with parameters replaced by entities.
fn show_expr(e: &Expr, subst: &HashMap<&str, &str>) -> String {
    grasp_compiler::fmt::expr(&substitute(e, subst))
}

fn substitute(e: &Expr, subst: &HashMap<&str, &str>) -> Expr {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Compile;
    use grasp_compiler::{InputFormat, Session};

    fn check(src: &str) -> (Session, DemoReport) {
        let mut s = Session::new();
        let f = s.add_file("t.grasp", src);
        let out = s.compile(f, InputFormat::Grasp);
        let report = check_demos(&out.program, SolverOptions::default());
        (s, report)
    }

    #[test]
    fn axioms_are_shown_as_written() {
        let (_, r) = check(
            "use std::video2demo\ndemo { t 1 { start: human_is_holding(scissors), hand_is_empty() } }\n",
        );
        let d = r.diagnostics.first().map(|d| d.help.clone());
        assert_eq!(
            d,
            Some(Some(
                "the axiom `holding_or_empty` says `not (human_is_holding(x) and hand_is_empty())`"
                    .into()
            ))
        );
    }

    #[test]
    fn identical_states_share_a_query() {
        let mut src = String::from("use std::video2demo\ndemo {\n");
        for t in 1..=10 {
            src.push_str(&format!(
                "  t {t} {{ start: is_open(drawer) end: is_open(drawer) }}\n"
            ));
        }
        src.push_str("}\n");
        let (_, r) = check(&src);
        assert!(r.diagnostics.is_empty(), "{:#?}", r.diagnostics);
        // start, end, connect: one query each, all plainly satisfiable.
        assert_eq!((r.queries, r.presolved), (0, 3));
    }

    #[test]
    fn tuples_stay_canonical() {
        let mut t = Tup::new();
        for x in 1..=6 {
            t.push(x);
        }
        assert_eq!(t.as_slice(), &[1, 2, 3, 4, 5, 6]);
        t.pop();
        t.pop();
        let mut u = Tup::new();
        for x in 1..=4 {
            u.push(x);
        }
        assert_eq!(t, u);
        assert_eq!(t.len(), 4);
    }
}
