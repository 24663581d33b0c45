//! Plan verification: preconditions (E03xx), spatial consistency (E04xx),
//! plan–code consistency (E05xx) and robustness (W05xx), proved for every
//! configuration of the scene.
//!
//! The world is symbolic: each object's initial centre is `(x_o, y_o,
//! size_z/2)` with `x_o`, `y_o` unknowns (objects start on the table). Two
//! executions run over it:
//! - the *ideal* one gives the plan's own meaning: `pick o` holds `o`,
//!   `place o r ref` releases `o` over `r`'s target of `ref` (landing on the
//!   highest surface there), `open`/`close` flip the state, any other
//!   action applies its declared effects (`ir::effects`; the world keeps the
//!   facts of state predicates beside the objects);
//! - the *code* of each step runs from the ideal state before that step,
//!   with the primitives' semantics (`pick()` grasps the topmost object under
//!   the end-effector, `place()` releases onto the highest surface or into a
//!   container, a declared primitive fails where its `pre:` is false and
//!   applies its `effect:`), so an error in one step does not cascade into
//!   the next. A declared action's code must leave exactly the plan's state
//!   (E0505).
//!
//! The assumptions are only those the plan makes: objects do not overlap at
//! the start (and lie in the workspace, if one is declared), and the target
//! of each placement is free. Every property is a query that is unsat
//! exactly when it holds; a model is a counterexample configuration, which
//! the file's own scene (when it gives positions) then confirms or not:
//! wrong in the scene is an error, right in the scene but wrong elsewhere is
//! the robustness warning W0501.
//!
//! The same primitive semantics is implemented concretely by the runtime's
//! symbolic executor; tests replay every counterexample there.
#![expect(
    clippy::indexing_slicing,
    reason = "object indices are `ir::ObjectId`s, which index `Program::objects` (the IR's invariant), and every per-object vector here has one entry per object"
)]

use crate::fast;
use crate::solver::{solve_all, solve_verdicts, Outcome, Query, SolverOptions, Tracked, Verdict};
use crate::term::{self as t, Assignment, Evaluator, Exact, Rat, B, R};
use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::Diagnostic;
use grasp_compiler::ir::arm;
use grasp_compiler::ir::effects::{
    self, show, Clause, Effect, BUILTIN_ACTIONS, BUILTIN_PRIMITIVES,
};
use grasp_compiler::ir::{Arg, CallArg, FeatureId, Op, PlanStep, Program};
use grasp_compiler::resolve::ActionSpace;
use grasp_compiler::source::Span;
use grasp_compiler::syntax::ast::{BinOp, Expr, Quantifier, UnOp};
use std::collections::BTreeMap;

/// Where objects may stand when the scene declares no workspace: the 2 m ×
/// 2 m square around the robot's base (beyond any arm's reach), so that
/// counterexamples stay on a table.
const DEFAULT_REACH: ([f64; 3], [f64; 3]) = ([-1.0, -1.0, 0.0], [1.0, 1.0, 2.0]);
/// How far above its centre height an object may be given and still stand
/// on the table, metres.
const TABLE_SLACK: f64 = 0.01;
/// How much room an interior leaves for a fit; matches the stdlib `into`.
const FIT_SLACK: f64 = 0.005;
/// How far (in x and in y, metres) the code may release an object from where
/// the plan's step puts it: the FSA tolerance of `grasp eval programs`.
pub const PLACE_TOLERANCE: f64 = 0.01;
/// Size limits of the verifier (see `verify_plan`).
pub const MAX_STEPS: usize = 200;
pub const MAX_OBJECTS: usize = 40;
/// Depth limit for defined predicates that mention each other.
const MAX_DEPTH: usize = 32;

#[derive(Clone)]
struct SObj {
    x: R,
    y: R,
    z: R,
    held: B,
    closed: B,
}

/// An object's x (axis 0), y (1) or z (2).
fn coord(o: &SObj, axis: usize) -> &R {
    match axis {
        0 => &o.x,
        1 => &o.y,
        _ => &o.z,
    }
}

/// A ground fact of a state predicate: the predicate and its objects.
type FactKey = (String, Vec<usize>);

#[derive(Clone)]
struct World {
    objs: Vec<SObj>,
    ee: Option<[R; 3]>,
    /// The state predicates' facts an effect has set; a fact not here has
    /// its value in the scene (see [`Ctx::fact`]).
    facts: BTreeMap<FactKey, B>,
}

/// What can go wrong when a primitive runs, with the condition under which
/// it happens.
#[derive(Clone)]
struct Failure {
    when: B,
    what: String,
    span: Span,
}

/// For each `place()` of a run: its span and, per object, the condition
/// that the release landed on it.
type Landings = Vec<(Span, Vec<B>)>;

/// The outcome of running some ops.
struct Run {
    world: World,
    failures: Vec<Failure>,
    landings: Landings,
    /// Action primitives called, in order.
    actions: Vec<(String, Span)>,
    /// The features `follow` moved along, in order.
    follows: Vec<(FeatureId, Span)>,
}

impl Run {
    fn new(world: World) -> Run {
        Run {
            world,
            failures: Vec::new(),
            landings: Vec::new(),
            actions: Vec::new(),
            follows: Vec::new(),
        }
    }
}

/// Parameters bound to values (objects and relations; the rest have no
/// value in a formula), and the names the arguments show in messages.
fn bind(
    params: &[grasp_compiler::resolve::ParamInfo],
    args: impl Iterator<Item = (Option<Bound>, String)>,
) -> (BTreeMap<String, Bound>, BTreeMap<String, String>) {
    let mut env = BTreeMap::new();
    let mut subst = BTreeMap::new();
    for (param, (bound, shown)) in params.iter().zip(args) {
        if let Some(b) = bound {
            env.insert(param.name.clone(), b);
        }
        subst.insert(param.name.clone(), shown);
    }
    (env, subst)
}

/// A plan step's arguments bound to its action's parameters. A feature has
/// no value in a formula (the type checker rejects its use there); the
/// message shows its name.
fn step_env(
    ctx: &Ctx<'_>,
    params: &[grasp_compiler::resolve::ParamInfo],
    args: &[Arg],
) -> (BTreeMap<String, Bound>, BTreeMap<String, String>) {
    bind(
        params,
        args.iter().map(|arg| match arg {
            Arg::Object(o) => (Some(Bound::Obj(o.0)), ctx.name(o.0).to_string()),
            Arg::Relation(r) => (Some(Bound::Rel(r.clone())), r.clone()),
            Arg::Feature(f) => (None, ctx.p.feature_name(*f).to_string()),
        }),
    )
}

/// A primitive call's arguments bound to its parameters.
fn call_env(
    ctx: &Ctx<'_>,
    params: &[grasp_compiler::resolve::ParamInfo],
    args: &[CallArg],
) -> (BTreeMap<String, Bound>, BTreeMap<String, String>) {
    bind(
        params,
        args.iter().map(|arg| match arg {
            CallArg::Object(o) => (Some(Bound::Obj(o.0)), ctx.name(o.0).to_string()),
            CallArg::Relation(r) => (Some(Bound::Rel(r.clone())), r.clone()),
            CallArg::Feature(f) => (None, ctx.p.feature_name(*f).to_string()),
            CallArg::Pos(_) => (None, "a position".into()),
            CallArg::Number(n) => (None, n.to_string()),
        }),
    )
}

#[derive(Debug, Clone)]
enum Bound {
    Obj(usize),
    Rel(String),
}

/// The verifier's findings for one program.
#[derive(Debug, Clone, Default)]
pub struct PlanReport {
    pub diagnostics: Vec<Diagnostic>,
    pub queries: usize,
    /// Each query as SMT-LIB (with `--dump-smt`).
    pub smt2: Vec<(String, String)>,
    pub solver_time: std::time::Duration,
}

struct Ctx<'p> {
    p: &'p Program,
    size: Vec<[f64; 3]>,
    interior: Vec<[f64; 3]>,
    /// With the base assumption that objects start apart in force (see
    /// [`Ctx::assume_apart`]): the identities of each object's initial x
    /// and y terms, so that a footprint test between two objects that have
    /// not moved folds to false instead of reaching the solver.
    start: BTreeMap<(usize, usize), usize>,
}

impl<'p> Ctx<'p> {
    fn new(p: &'p Program) -> Ctx<'p> {
        Ctx {
            p,
            size: p.objects.iter().map(|o| o.size).collect(),
            interior: p
                .objects
                .iter()
                .map(|o| o.interior.unwrap_or(o.size))
                .collect(),
            start: BTreeMap::new(),
        }
    }

    /// From here on, every formula is asked under the assumption that the
    /// objects of `init` start apart (the base of every query): a footprint
    /// test that this assumption decides is `false` as built. Sound for the
    /// queries (each model satisfies the base) and for the file's scene
    /// when it meets the base too, which the caller checks.
    fn assume_apart(&mut self, init: &World) {
        self.start = init
            .objs
            .iter()
            .enumerate()
            .map(|(i, o)| ((o.x.id(), o.y.id()), i))
            .collect();
    }

    /// The object whose initial position `(x, y)` is, as terms.
    fn started_at(&self, x: &R, y: &R) -> Option<usize> {
        self.start.get(&(x.id(), y.id())).copied()
    }

    /// Whether two unmoved objects' starting apart already decides that a
    /// test of `|dx| < hx and |dy| < hy` (`strict`) or `|dx| <= hx and |dy|
    /// <= hy` between the points `a` and `b` is false: each point is an
    /// object's initial position, the objects differ, and the test is no
    /// wider than their apart bound `(size_a + size_b) / 2` in either axis
    /// (apart: `|dx| >=` that bound in x, or in y).
    fn apart_decides(&self, a: (&R, &R), b: (&R, &R), h: [f64; 2], strict: bool) -> bool {
        let (Some(oa), Some(ob)) = (self.started_at(a.0, a.1), self.started_at(b.0, b.1)) else {
            return false;
        };
        oa != ob
            && (0..2).all(|i| {
                let bound = (self.size[oa][i] + self.size[ob][i]) / 2.0;
                if strict {
                    h[i] <= bound
                } else {
                    h[i] < bound
                }
            })
    }

    fn flag(&self, o: usize, f: &str) -> bool {
        self.p.objects.get(o).is_some_and(|x| x.flags.contains(f))
    }

    fn name(&self, o: usize) -> &str {
        self.p.objects.get(o).map_or("?", |x| x.name.as_str())
    }

    fn n(&self) -> usize {
        self.p.objects.len()
    }

    /// The value of a state predicate's fact in `w`: what an effect set, or
    /// the scene's (true when the scene names a unary one on the object).
    fn fact(&self, w: &World, predicate: &str, args: &[usize]) -> B {
        if predicate == "closed" {
            if let [o] = args {
                return w.objs[*o].closed.clone();
            }
        }
        let key = (predicate.to_string(), args.to_vec());
        match w.facts.get(&key) {
            Some(b) => b.clone(),
            None => t::bool_const(match args {
                [o] => self.p.objects[*o].state.contains(predicate),
                _ => false,
            }),
        }
    }

    fn set_fact(&self, w: &mut World, predicate: &str, args: &[usize], value: B) {
        if predicate == "closed" {
            if let [o] = args {
                w.objs[*o].closed = value;
                return;
            }
        }
        w.facts
            .insert((predicate.to_string(), args.to_vec()), value);
    }

    fn top(&self, w: &World, o: usize) -> R {
        t::add([w.objs[o].z.clone(), t::real(self.size[o][2] / 2.0)])
    }

    fn bottom(&self, w: &World, o: usize) -> R {
        t::sub(w.objs[o].z.clone(), t::real(self.size[o][2] / 2.0))
    }

    fn floor(&self, w: &World, o: usize) -> R {
        t::add([
            self.bottom(w, o),
            t::real(self.size[o][2] - self.interior[o][2]),
        ])
    }

    fn initial(&self) -> World {
        let objs = self
            .p
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| SObj {
                x: t::real_var(format!("x:{}", o.name)),
                y: t::real_var(format!("y:{}", o.name)),
                z: t::real(self.size[i][2] / 2.0),
                held: t::ff(),
                closed: t::bool_const(o.closed),
            })
            .collect();
        World {
            objs,
            ee: None,
            facts: BTreeMap::new(),
        }
    }

    /// |a.x − b.x| within `hx` and |a.y − b.y| within `hy` (closed).
    fn within(&self, ax: &R, ay: &R, bx: &R, by: &R, hx: f64, hy: f64) -> B {
        if self.apart_decides((ax, ay), (bx, by), [hx, hy], false) {
            return t::ff();
        }
        t::and([
            t::le(t::abs(t::sub(ax.clone(), bx.clone())), t::real(hx)),
            t::le(t::abs(t::sub(ay.clone(), by.clone())), t::real(hy)),
        ])
    }

    /// Footprints of `a` (centred at `ax, ay`) and `b` overlap: strictly, so
    /// boxes that touch do not (the stdlib's `on_top_of` uses the same test).
    fn overlap(&self, ax: &R, ay: &R, a: usize, w: &World, b: usize) -> B {
        let (hx, hy) = (
            (self.size[a][0] + self.size[b][0]) / 2.0,
            (self.size[a][1] + self.size[b][1]) / 2.0,
        );
        if self.apart_decides((ax, ay), (&w.objs[b].x, &w.objs[b].y), [hx, hy], true) {
            return t::ff();
        }
        t::and([
            t::lt(t::abs(t::sub(ax.clone(), w.objs[b].x.clone())), t::real(hx)),
            t::lt(t::abs(t::sub(ay.clone(), w.objs[b].y.clone())), t::real(hy)),
        ])
    }

    // ---------------------------------------------------------- formulas

    fn enc_b(
        &self,
        w: &World,
        e: &Expr,
        env: &BTreeMap<String, Bound>,
        depth: usize,
    ) -> Result<B, String> {
        if depth > MAX_DEPTH {
            return Err("predicates are defined in terms of each other too deeply".into());
        }
        Ok(match e {
            Expr::Bool(v, _) => t::bool_const(*v),
            Expr::Unary {
                op: UnOp::Not,
                operand,
                ..
            } => t::not(self.enc_b(w, operand, env, depth)?),
            Expr::Binary { op, lhs, rhs, .. } => match op {
                BinOp::And => t::and([
                    self.enc_b(w, lhs, env, depth)?,
                    self.enc_b(w, rhs, env, depth)?,
                ]),
                BinOp::Or => t::or([
                    self.enc_b(w, lhs, env, depth)?,
                    self.enc_b(w, rhs, env, depth)?,
                ]),
                BinOp::Implies => t::implies(
                    self.enc_b(w, lhs, env, depth)?,
                    self.enc_b(w, rhs, env, depth)?,
                ),
                BinOp::Iff => t::iff(
                    self.enc_b(w, lhs, env, depth)?,
                    self.enc_b(w, rhs, env, depth)?,
                ),
                BinOp::Eq | BinOp::Ne => {
                    let same = match (self.obj_of(lhs, env), self.obj_of(rhs, env)) {
                        (Some(a), Some(b)) => t::bool_const(a == b),
                        _ => t::eq(self.enc_r(w, lhs, env)?, self.enc_r(w, rhs, env)?),
                    };
                    if *op == BinOp::Eq {
                        same
                    } else {
                        t::not(same)
                    }
                }
                BinOp::Lt => t::lt(self.enc_r(w, lhs, env)?, self.enc_r(w, rhs, env)?),
                BinOp::Le => t::le(self.enc_r(w, lhs, env)?, self.enc_r(w, rhs, env)?),
                BinOp::Gt => t::gt(self.enc_r(w, lhs, env)?, self.enc_r(w, rhs, env)?),
                BinOp::Ge => t::ge(self.enc_r(w, lhs, env)?, self.enc_r(w, rhs, env)?),
                _ => return Err(format!("`{}` is not a truth value", op.symbol())),
            },
            Expr::Quant {
                quantifier,
                vars,
                body,
                ..
            } => {
                // Ground over the objects (of the variable's kind, if given).
                let mut envs = vec![env.clone()];
                for v in vars {
                    let kind = v.ty.as_ref().map(|k| k.name.clone());
                    let mut next = Vec::new();
                    for e in &envs {
                        for o in 0..self.n() {
                            let ok = match &kind {
                                None => true,
                                Some(k) => self.p.env.kind_is(&self.p.objects[o].kind, k),
                            };
                            if ok {
                                let mut e2 = e.clone();
                                e2.insert(v.name.name.clone(), Bound::Obj(o));
                                next.push(e2);
                            }
                        }
                    }
                    envs = next;
                }
                let parts: Result<Vec<B>, String> =
                    envs.iter().map(|e| self.enc_b(w, body, e, depth)).collect();
                match quantifier {
                    Quantifier::Forall => t::and(parts?),
                    Quantifier::Exists => t::or(parts?),
                }
            }
            Expr::Call { callee, args, .. } => {
                self.enc_call_b(w, &callee.name, args, env, depth)?
            }
            other => return Err(format!("cannot use `{other:?}` as a truth value")),
        })
    }

    fn obj_of(&self, e: &Expr, env: &BTreeMap<String, Bound>) -> Option<usize> {
        match e {
            Expr::Var(v) => match env.get(&v.name) {
                Some(Bound::Obj(o)) => Some(*o),
                _ => None,
            },
            _ => None,
        }
    }

    fn arg_obj(
        &self,
        args: &[Expr],
        i: usize,
        env: &BTreeMap<String, Bound>,
    ) -> Result<usize, String> {
        args.get(i)
            .and_then(|a| self.obj_of(a, env))
            .ok_or_else(|| "an argument is not an object".to_string())
    }

    /// The relation `rel` between objects `a` and `b` in `w`. A held object
    /// is in no relation.
    fn relation(
        &self,
        w: &World,
        rel: &str,
        a: usize,
        b: usize,
        depth: usize,
    ) -> Result<B, String> {
        let info = self
            .p
            .env
            .relation(rel)
            .ok_or_else(|| format!("unknown relation `{rel}`"))?;
        let Some(holds) = &info.holds else {
            return Err(format!("relation `{rel}` has no `holds:` definition"));
        };
        let mut env = BTreeMap::new();
        if let [pa, pb] = info.params.as_slice() {
            env.insert(pa.name.clone(), Bound::Obj(a));
            env.insert(pb.name.clone(), Bound::Obj(b));
        }
        let body = self.enc_b(w, holds, &env, depth + 1)?;
        Ok(t::and([
            t::not(w.objs[a].held.clone()),
            t::not(w.objs[b].held.clone()),
            body,
        ]))
    }

    fn enc_call_b(
        &self,
        w: &World,
        name: &str,
        args: &[Expr],
        env: &BTreeMap<String, Bound>,
        depth: usize,
    ) -> Result<B, String> {
        if let Some(Bound::Rel(r)) = env.get(name) {
            let (a, b) = (self.arg_obj(args, 0, env)?, self.arg_obj(args, 1, env)?);
            return self.relation(w, r, a, b, depth);
        }
        match name {
            "holding" => return Ok(w.objs[self.arg_obj(args, 0, env)?].held.clone()),
            "closed" => return Ok(w.objs[self.arg_obj(args, 0, env)?].closed.clone()),
            _ => {}
        }
        if self.p.env.relation(name).is_some() {
            let (a, b) = (self.arg_obj(args, 0, env)?, self.arg_obj(args, 1, env)?);
            return self.relation(w, name, a, b, depth);
        }
        if let Some(pred) = self.p.env.predicates.get(name) {
            let Some(def) = &pred.definition else {
                // A state predicate: its value is the state's.
                let objs: Result<Vec<usize>, String> = (0..args.len())
                    .map(|i| self.arg_obj(args, i, env))
                    .collect();
                return Ok(self.fact(w, name, &objs?));
            };
            let mut inner = BTreeMap::new();
            for (p, a) in pred.params.iter().zip(args) {
                let o = self
                    .obj_of(a, env)
                    .ok_or_else(|| "an argument is not an object".to_string())?;
                inner.insert(p.name.clone(), Bound::Obj(o));
            }
            return self.enc_b(w, def, &inner, depth + 1);
        }
        if self.p.env.is_flag(name) {
            let o = self.arg_obj(args, 0, env)?;
            return Ok(t::bool_const(self.flag(o, name)));
        }
        Err(format!("`{name}` is not a predicate the verifier knows"))
    }

    fn enc_r(&self, w: &World, e: &Expr, env: &BTreeMap<String, Bound>) -> Result<R, String> {
        Ok(match e {
            Expr::Number(n) => t::real(n.value),
            Expr::Unary {
                op: UnOp::Neg,
                operand,
                ..
            } => t::neg(self.enc_r(w, operand, env)?),
            Expr::Binary { op, lhs, rhs, .. } => {
                let (a, b) = (self.enc_r(w, lhs, env)?, self.enc_r(w, rhs, env)?);
                match op {
                    BinOp::Add => t::add([a, b]),
                    BinOp::Sub => t::sub(a, b),
                    BinOp::Mul => t::mul(a, b),
                    BinOp::Div => t::div(a, b),
                    _ => return Err(format!("`{}` is not a number", op.symbol())),
                }
            }
            Expr::Call { callee, args, .. } => {
                let name = callee.name.as_str();
                match name {
                    "abs" | "min" | "max" => {
                        let a = self.enc_r(w, args.first().ok_or("missing argument")?, env)?;
                        match name {
                            "abs" => t::abs(a),
                            _ => {
                                let b =
                                    self.enc_r(w, args.get(1).ok_or("missing argument")?, env)?;
                                if name == "min" {
                                    t::min(a, b)
                                } else {
                                    t::max(a, b)
                                }
                            }
                        }
                    }
                    _ => {
                        let o = self.arg_obj(args, 0, env)?;
                        match name {
                            "x" => w.objs[o].x.clone(),
                            "y" => w.objs[o].y.clone(),
                            "z" => w.objs[o].z.clone(),
                            "size_x" => t::real(self.size[o][0]),
                            "size_y" => t::real(self.size[o][1]),
                            "size_z" => t::real(self.size[o][2]),
                            "interior_x" => t::real(self.interior[o][0]),
                            "interior_y" => t::real(self.interior[o][1]),
                            "interior_z" => t::real(self.interior[o][2]),
                            "top" => self.top(w, o),
                            "bottom" => self.bottom(w, o),
                            _ => return Err(format!("`{name}` is not a number")),
                        }
                    }
                }
            }
            other => return Err(format!("cannot use `{other:?}` as a number")),
        })
    }

    // ---------------------------------------------------------- primitives

    fn getpos(&self, w: &World, o: usize, rel: Option<&str>) -> Result<[R; 3], String> {
        let Some(rel) = rel else {
            return Ok([w.objs[o].x.clone(), w.objs[o].y.clone(), self.top(w, o)]);
        };
        let info = self
            .p
            .env
            .relation(rel)
            .ok_or_else(|| format!("unknown relation `{rel}`"))?;
        let Some(Expr::Tuple(parts, _)) = &info.target else {
            return Err(format!(
                "relation `{rel}` has no `target:`, so `getpos` cannot use it"
            ));
        };
        let mut env = BTreeMap::new();
        if let Some(p) = info.params.get(1) {
            env.insert(p.name.clone(), Bound::Obj(o));
        }
        let [a, b, c] = parts.as_slice() else {
            return Err(format!("the target of `{rel}` is not a point"));
        };
        let point = |env: &BTreeMap<String, Bound>| -> Result<[R; 3], String> {
            Ok([
                self.enc_r(w, a, env)?,
                self.enc_r(w, b, env)?,
                self.enc_r(w, c, env)?,
            ])
        };
        // A target that speaks of the subject (std::longvil's offsets by
        // the held object's extent) takes it to be the object held: one
        // point per object that can be, chosen by which one is.
        let subject = info.params.first().map(|p| p.name.as_str());
        let Some(subject) = subject.filter(|s| parts.iter().any(|e| e.mentions(s))) else {
            return point(&env);
        };
        // (With nothing held the point is the first object's: the executor
        // refuses that `getpos`, and `place()` needs a held object anyway.)
        let mut held = 0..self.n();
        let Some(first) = held.next() else {
            return Err(format!(
                "the target of `{rel}` depends on the held object, and the scene has no objects"
            ));
        };
        env.insert(subject.to_string(), Bound::Obj(first));
        let mut acc = point(&env)?;
        for h in held {
            env.insert(subject.to_string(), Bound::Obj(h));
            let ph = point(&env)?;
            let cond = w.objs[h].held.clone();
            acc = [0, 1, 2].map(|i| t::ite_r(cond.clone(), ph[i].clone(), acc[i].clone()));
        }
        Ok(acc)
    }

    fn moveto(&self, w: &mut World, p: [R; 3]) {
        for (i, o) in w.objs.iter_mut().enumerate() {
            o.x = t::ite_r(o.held.clone(), p[0].clone(), o.x.clone());
            o.y = t::ite_r(o.held.clone(), p[1].clone(), o.y.clone());
            o.z = t::ite_r(
                o.held.clone(),
                t::sub(p[2].clone(), t::real(self.size[i][2] / 2.0)),
                o.z.clone(),
            );
        }
        w.ee = Some(p);
    }

    fn any_held(&self, w: &World) -> B {
        t::or(w.objs.iter().map(|o| o.held.clone()))
    }

    /// Candidates under the end-effector, and which of them is topmost.
    fn topmost(&self, w: &World, ee: &[R; 3], only: impl Fn(usize) -> bool) -> (Vec<B>, Vec<B>) {
        let cand: Vec<B> = (0..self.n())
            .map(|o| {
                if !only(o) {
                    return t::ff();
                }
                t::and([
                    t::not(w.objs[o].held.clone()),
                    self.within(
                        &ee[0],
                        &ee[1],
                        &w.objs[o].x,
                        &w.objs[o].y,
                        self.size[o][0] / 2.0,
                        self.size[o][1] / 2.0,
                    ),
                ])
            })
            .collect();
        let tops: Vec<R> = (0..self.n()).map(|o| self.top(w, o)).collect();
        let is_top: Vec<B> = (0..self.n())
            .map(|o| {
                let mut parts = vec![cand[o].clone()];
                for q in 0..self.n() {
                    if q == o {
                        continue;
                    }
                    // q beats o if higher, or as high and earlier.
                    let beats = if q < o {
                        t::ge(tops[q].clone(), tops[o].clone())
                    } else {
                        t::gt(tops[q].clone(), tops[o].clone())
                    };
                    parts.push(t::implies(cand[q].clone(), t::not(beats)));
                }
                t::and(parts)
            })
            .collect();
        (cand, is_top)
    }

    fn enclosed(&self, w: &World, o: usize) -> B {
        t::or(
            (0..self.n())
                .filter(|c| *c != o && self.flag(*c, "container"))
                .map(|c| {
                    t::and([
                        w.objs[c].closed.clone(),
                        self.within(
                            &w.objs[o].x,
                            &w.objs[o].y,
                            &w.objs[c].x,
                            &w.objs[c].y,
                            self.interior[c][0] / 2.0,
                            self.interior[c][1] / 2.0,
                        ),
                        t::lt(self.bottom(w, o), self.top(w, c)),
                        t::ge(
                            self.bottom(w, o),
                            t::sub(self.bottom(w, c), t::real(FIT_SLACK)),
                        ),
                    ])
                }),
        )
    }

    fn pick(&self, run: &mut Run, span: Span) {
        let Some(ee) = run.world.ee.clone() else {
            run.failures.push(Failure {
                when: t::tt(),
                what: "`pick()` runs before any `moveto`".into(),
                span,
            });
            return;
        };
        let w = &run.world;
        let (cand, is_top) = self.topmost(w, &ee, |_| true);
        let mut fails = vec![
            Failure {
                when: self.any_held(w),
                what: "`pick()` runs with the hand full".into(),
                span,
            },
            Failure {
                when: t::not(t::or(cand.iter().cloned())),
                what: "`pick()` finds nothing under the end-effector".into(),
                span,
            },
        ];
        for (o, top) in is_top.iter().enumerate() {
            if !self.flag(o, "graspable") {
                fails.push(Failure {
                    when: top.clone(),
                    what: format!(
                        "`pick()` closes on `{}`, which cannot be grasped",
                        self.name(o)
                    ),
                    span,
                });
            }
            fails.push(Failure {
                when: t::and([top.clone(), self.enclosed(w, o)]),
                what: format!(
                    "`pick()` reaches for `{}` inside a closed container",
                    self.name(o)
                ),
                span,
            });
        }
        let mut nw = run.world.clone();
        for (o, obj) in nw.objs.iter_mut().enumerate() {
            obj.held = t::or([obj.held.clone(), is_top[o].clone()]);
        }
        run.failures.extend(fails);
        run.world = nw;
    }

    fn place(&self, run: &mut Run, span: Span) {
        let Some(ee) = run.world.ee.clone() else {
            run.failures.push(Failure {
                when: t::tt(),
                what: "`place()` runs before any `moveto`".into(),
                span,
            });
            return;
        };
        let w = run.world.clone();
        let n = self.n();
        run.failures.push(Failure {
            when: t::not(self.any_held(&w)),
            what: "`place()` runs with an empty hand".into(),
            span,
        });
        let mut landed: Vec<B> = vec![t::ff(); n];
        let mut nw = w.clone();
        for h in 0..n {
            if w.objs[h].held.constant() == Some(false) {
                continue;
            }
            let held_h = w.objs[h].held.clone();
            let mut surfaces: Vec<(usize, B, B, R)> = Vec::new(); // (o, overlap, fits, surface)
            for o in 0..n {
                if o == h {
                    continue;
                }
                let overlap = t::and([
                    t::not(w.objs[o].held.clone()),
                    self.overlap(&ee[0], &ee[1], h, &w, o),
                ]);
                if overlap.constant() == Some(false) {
                    continue;
                }
                let fits = if self.flag(o, "container") {
                    self.within(
                        &ee[0],
                        &ee[1],
                        &w.objs[o].x,
                        &w.objs[o].y,
                        (self.interior[o][0] - self.size[h][0]) / 2.0 + FIT_SLACK,
                        (self.interior[o][1] - self.size[h][1]) / 2.0 + FIT_SLACK,
                    )
                } else {
                    t::ff()
                };
                let surface = t::ite_r(fits.clone(), self.floor(&w, o), self.top(&w, o));
                surfaces.push((o, overlap, fits, surface));
            }
            // Inside a container the object may pile on anything already in
            // it (a bin of vegetables), stackable or not.
            let in_bin = t::or(
                surfaces
                    .iter()
                    .map(|(_, overlap, fits, _)| t::and([overlap.clone(), fits.clone()])),
            );
            let mut support = t::real(0.0);
            for (_, overlap, _, s) in &surfaces {
                support = t::max(support, t::ite_r(overlap.clone(), s.clone(), t::real(0.0)));
            }
            // The object giving the support: overlapping, at the support
            // height, and no earlier one also there.
            let mut earlier: Vec<B> = Vec::new();
            for (o, overlap, fits, s) in &surfaces {
                let at = t::and([
                    overlap.clone(),
                    t::eq(s.clone(), support.clone()),
                    t::gt(support.clone(), t::real(0.0)),
                ]);
                let gives = t::and([at.clone(), t::not(t::or(earlier.iter().cloned()))]);
                earlier.push(at);
                let on_it = t::and([held_h.clone(), gives]);
                landed[*o] = t::or([landed[*o].clone(), on_it.clone()]);
                if !self.flag(*o, "stackable") {
                    run.failures.push(Failure {
                        when: t::and([on_it.clone(), t::not(fits.clone()), t::not(in_bin.clone())]),
                        what: format!(
                            "`place()` puts `{}` on `{}`, which carries nothing",
                            self.name(h),
                            self.name(*o)
                        ),
                        span,
                    });
                }
                run.failures.push(Failure {
                    when: t::and([on_it, fits.clone(), w.objs[*o].closed.clone()]),
                    what: format!(
                        "`place()` puts `{}` into `{}`, which is closed",
                        self.name(h),
                        self.name(*o)
                    ),
                    span,
                });
            }
            let obj = &mut nw.objs[h];
            obj.x = t::ite_r(held_h.clone(), ee[0].clone(), w.objs[h].x.clone());
            obj.y = t::ite_r(held_h.clone(), ee[1].clone(), w.objs[h].y.clone());
            obj.z = t::ite_r(
                held_h.clone(),
                t::add([support, t::real(self.size[h][2] / 2.0)]),
                w.objs[h].z.clone(),
            );
            obj.held = t::ff();
        }
        run.landings.push((span, landed));
        run.world = nw;
    }

    fn open_close(&self, run: &mut Run, span: Span, open: bool) {
        let prim = if open { "open()" } else { "close()" };
        let Some(ee) = run.world.ee.clone() else {
            run.failures.push(Failure {
                when: t::tt(),
                what: format!("`{prim}` runs before any `moveto`"),
                span,
            });
            return;
        };
        let w = run.world.clone();
        let (cand, is_top) = self.topmost(&w, &ee, |o| self.flag(o, "openable"));
        run.failures.push(Failure {
            when: self.any_held(&w),
            what: format!("`{prim}` runs with the hand full"),
            span,
        });
        run.failures.push(Failure {
            when: t::not(t::or(cand.iter().cloned())),
            what: format!("`{prim}` finds nothing openable under the end-effector"),
            span,
        });
        let mut nw = w.clone();
        for (o, top) in is_top.iter().enumerate() {
            let already = if open {
                t::not(w.objs[o].closed.clone())
            } else {
                w.objs[o].closed.clone()
            };
            run.failures.push(Failure {
                when: t::and([top.clone(), already]),
                what: format!(
                    "`{prim}` finds `{}` already {}",
                    self.name(o),
                    if open { "open" } else { "closed" }
                ),
                span,
            });
            nw.objs[o].closed =
                t::ite_b(top.clone(), t::bool_const(!open), w.objs[o].closed.clone());
        }
        run.world = nw;
    }

    /// Where `follow(f)` leaves the end-effector: over the feature's last
    /// point at the follow height. (Its waypoints are constants; whether
    /// they are in the workspace and in reach is checked once per feature,
    /// see [`feature_checks`].)
    fn follow_end(&self, f: FeatureId) -> Option<[R; 3]> {
        let last = self.p.feature(f)?.path.last()?;
        Some([
            t::real(last[0]),
            t::real(last[1]),
            t::real(arm::FOLLOW_HEIGHT),
        ])
    }

    /// `follow(f)`: the camera end-effector carries nothing.
    fn follow(&self, run: &mut Run, f: FeatureId, span: Span) {
        run.failures.push(Failure {
            when: self.any_held(&run.world),
            what: format!(
                "`follow` moves the camera along `{}` while the gripper holds something",
                self.p.feature_name(f)
            ),
            span,
        });
        if let Some(end) = self.follow_end(f) {
            run.world.ee = Some(end);
        }
        run.follows.push((f, span));
    }

    /// Apply declared effects (the fragment of [`effects`]), read in
    /// `before`, to `run.world`: deletions, then additions, then
    /// placements. `who` names the step or call in failures.
    fn apply(
        &self,
        before: &World,
        run: &mut Run,
        clauses: &[Clause],
        env: &BTreeMap<String, Bound>,
        who: &str,
        span: Span,
    ) -> Result<(), String> {
        let obj = |name: &str| match env.get(name) {
            Some(Bound::Obj(o)) => Ok(*o),
            _ => Err(format!("`{name}` is not bound to an object")),
        };
        for (c, predicate, args, value) in effects::facts_in_order(clauses) {
            let objs: Result<Vec<usize>, String> = args.iter().map(|a| obj(a)).collect();
            let objs = objs?;
            let when: Result<Vec<B>, String> = c
                .when
                .iter()
                .map(|w| self.enc_b(before, w, env, 0))
                .collect();
            let old = self.fact(&run.world, predicate, &objs);
            let new = t::ite_b(t::and(when?), t::bool_const(value), old);
            self.set_fact(&mut run.world, predicate, &objs, new);
        }
        for (relation, subject, reference) in effects::placements(clauses) {
            let rel = match env.get(relation) {
                Some(Bound::Rel(r)) => r.clone(),
                _ => relation.to_string(),
            };
            self.put(run, obj(subject)?, &rel, obj(reference)?, who, span)?;
        }
        Ok(())
    }

    /// Put `a` at the target of `rel` from `b`, landing as `place()`
    /// releases an object there; the hand and the end-effector stay.
    fn put(
        &self,
        run: &mut Run,
        a: usize,
        rel: &str,
        b: usize,
        who: &str,
        span: Span,
    ) -> Result<(), String> {
        run.failures.push(Failure {
            when: run.world.objs[a].held.clone(),
            what: format!("`{who}` moves `{}`, which the gripper holds", self.name(a)),
            span,
        });
        let held: Vec<B> = run.world.objs.iter().map(|o| o.held.clone()).collect();
        let ee = run.world.ee.clone();
        for (i, o) in run.world.objs.iter_mut().enumerate() {
            o.held = t::bool_const(i == a);
        }
        let target = self.getpos(&run.world, b, Some(rel))?;
        self.moveto(&mut run.world, target);
        let landings = run.landings.len();
        self.place(run, span);
        run.landings.truncate(landings);
        for (i, o) in run.world.objs.iter_mut().enumerate() {
            if i != a {
                o.held = held[i].clone();
            }
        }
        run.world.ee = ee;
        Ok(())
    }

    /// A primitive the file (or a world) declares with `pre:` or `effect:`:
    /// each precondition is a failure when false, then the effects apply.
    fn declared_primitive(
        &self,
        run: &mut Run,
        name: &str,
        args: &[CallArg],
        span: Span,
    ) -> Result<(), String> {
        let Some(info) = self.p.env.primitives.get(&(name.to_string(), args.len())) else {
            return Ok(());
        };
        let (env, subst) = call_env(self, &info.params, args);
        let shown = format!(
            "{name}({})",
            info.params
                .iter()
                .map(|p| subst.get(&p.name).cloned().unwrap_or_default())
                .collect::<Vec<_>>()
                .join(", ")
        );
        for pre in &info.pre {
            let b = self.enc_b(&run.world, pre, &env, 0)?;
            run.failures.push(Failure {
                when: t::not(b),
                what: format!(
                    "`{shown}` needs `{}`, which does not hold",
                    show(pre, &subst)
                ),
                span,
            });
        }
        let clauses = effects::clauses(&self.p.env, &info.params, &info.effect).map_err(|o| {
            format!(
                "an effect of primitive `{name}` is outside what the verifier models: {}",
                o.reason
            )
        })?;
        let before = run.world.clone();
        self.apply(&before, run, &clauses, &env, &shown, span)
    }

    fn run_ops(&self, start: &World, ops: &[Op]) -> Result<Run, String> {
        let mut run = Run::new(start.clone());
        let mut regs: BTreeMap<usize, [R; 3]> = BTreeMap::new();
        for op in ops {
            match op {
                Op::Getpos {
                    dst,
                    object,
                    relation,
                    ..
                } => {
                    let p = self.getpos(&run.world, object.0, relation.as_deref())?;
                    regs.insert(dst.0, p);
                }
                Op::Moveto { pos, span } => {
                    let p = regs
                        .get(&pos.0)
                        .cloned()
                        .ok_or("a position is used before it is computed")?;
                    if let Some((lo, hi)) = self.p.workspace {
                        let inside = t::and((0..3).map(|i| {
                            t::and([
                                t::ge(p[i].clone(), t::real(lo[i])),
                                t::le(p[i].clone(), t::real(hi[i])),
                            ])
                        }));
                        run.failures.push(Failure {
                            when: t::not(inside),
                            what: "`moveto` leaves the workspace".into(),
                            span: *span,
                        });
                    }
                    self.moveto(&mut run.world, p);
                }
                Op::Call {
                    primitive,
                    span,
                    args,
                } => {
                    match (primitive.as_str(), args.as_slice()) {
                        ("pick", _) => self.pick(&mut run, *span),
                        ("place", _) => self.place(&mut run, *span),
                        ("open", _) => self.open_close(&mut run, *span, true),
                        ("close", _) => self.open_close(&mut run, *span, false),
                        ("follow", [CallArg::Feature(f)]) => {
                            self.follow(&mut run, *f, *span);
                        }
                        (name, _) if !BUILTIN_PRIMITIVES.contains(&name) => {
                            self.declared_primitive(&mut run, name, args, *span)?;
                        }
                        _ => {}
                    }
                    if matches!(
                        primitive.as_str(),
                        "pick" | "place" | "open" | "close" | "follow"
                    ) {
                        run.actions.push((primitive.clone(), *span));
                    }
                }
            }
        }
        Ok(run)
    }

    /// The plan's own meaning of a step.
    fn ideal(&self, w: &World, step: &PlanStep) -> Result<World, String> {
        let mut nw = w.clone();
        match step.action.as_str() {
            "pick" => {
                let o = step.object(0).ok_or("pick needs an object")?.0;
                let p = self.getpos(w, o, None)?;
                nw.objs[o].held = t::tt();
                nw.ee = Some(p);
            }
            "place" => {
                let o = step.object(0).ok_or("place needs an object")?.0;
                let r = step.relation().ok_or("place needs a relation")?;
                let reference = step.object(2).ok_or("place needs a reference")?.0;
                let target = self.getpos(w, reference, Some(r))?;
                let mut run = Run::new(w.clone());
                // Only `o` is held in the plan's state before a place.
                for (i, obj) in run.world.objs.iter_mut().enumerate() {
                    obj.held = t::bool_const(i == o);
                }
                self.moveto(&mut run.world, target);
                self.place(&mut run, step.span);
                nw = run.world;
            }
            "open" | "close" => {
                let o = step.object(0).ok_or("open and close need an object")?.0;
                nw.objs[o].closed = t::bool_const(step.action == "close");
                nw.ee = Some(self.getpos(w, o, None)?);
            }
            "follow" => {
                let f = step.feature(0).ok_or("follow needs a feature")?;
                nw.ee = Some(self.follow_end(f).ok_or("follow needs a feature")?);
            }
            other => {
                let action = self
                    .p
                    .env
                    .action(ActionSpace::Plan, other)
                    .ok_or_else(|| format!("`{other}` is not a plan action"))?;
                let clauses = effects::clauses(&self.p.env, &action.params, &action.effect)
                    .map_err(|o| o.reason)?;
                let (env, _) = step_env(self, &action.params, &step.args);
                let mut run = Run::new(w.clone());
                self.apply(w, &mut run, &clauses, &env, other, step.span)?;
                nw = run.world;
            }
        }
        Ok(nw)
    }
}

/// Object name → a readable position list.
fn configuration(p: &Program, model: &Assignment) -> (String, Vec<(String, [f64; 3])>) {
    let mut parts = Vec::new();
    let mut data = Vec::new();
    for o in &p.objects {
        let x = model
            .reals
            .get(&format!("x:{}", o.name))
            .copied()
            .unwrap_or(0.0);
        let y = model
            .reals
            .get(&format!("y:{}", o.name))
            .copied()
            .unwrap_or(0.0);
        let z = o.size[2] / 2.0;
        parts.push(format!("`{}` at ({x:.3}, {y:.3})", o.name));
        data.push((o.name.clone(), [x, y, z]));
    }
    (parts.join(", "), data)
}

/// The file's own scene as an assignment, when every object has a position.
fn scene_assignment(p: &Program) -> Option<Assignment> {
    let mut a = Assignment::default();
    for o in &p.objects {
        let at = o.at?;
        for (axis, v) in [("x", at[0]), ("y", at[1])] {
            let name = format!("{axis}:{}", o.name);
            if let Some(r) = Rat::from_f64(v) {
                a.exact.insert(name.clone(), r);
            }
            a.reals.insert(name, v);
        }
    }
    Some(a)
}

/// A term's value in a concrete configuration: exactly, in rationals (the
/// scene's decimals are exact, and LongVIL's grid puts objects exactly on
/// relation boundaries), or in floats where the rationals overflow.
fn holds_at(a: &Assignment, term: &B) -> bool {
    Exact::new(a)
        .bool(term)
        .unwrap_or_else(|| Evaluator::new(a, 0.0).bool(term))
}

enum Pending {
    /// `index` counts the action's `pre:` formulas, then the relation's
    /// `requires:` (see [`preconditions`]).
    Pre {
        step: usize,
        index: usize,
        formula: String,
        pre: B,
    },
    Code {
        step: usize,
        effect: B,
        run_failures: Vec<Failure>,
        code_world: World,
    },
}

/// Verify the plan, the code against it, and the scene.
pub fn verify_plan(p: &Program, opts: SolverOptions) -> PlanReport {
    let mut report = PlanReport::default();
    let mut ctx = Ctx::new(p);
    // The scene is checked on its own too, plan or no plan.
    scene_checks(&ctx, &mut report);
    if p.plan.is_empty() {
        return report;
    }
    feature_checks(p, &mut report);
    if p.objects.is_empty() {
        return report;
    }
    // The queries grow with steps × objects²; far beyond any benchmark task
    // (LongVILBench: at most 18 steps and 14 objects) they would take
    // minutes and gigabytes. Say so instead of trying.
    if p.plan.len() > MAX_STEPS || p.objects.len() > MAX_OBJECTS {
        let span = p.plan.first().map_or(Span::default(), |s| s.span);
        report.diagnostics.push(
            Diagnostic::new(
                Code::SolverUnknown,
                span,
                format!(
                    "the plan is too large to verify: {} steps and {} objects",
                    p.plan.len(),
                    p.objects.len()
                ),
            )
            .with_label("not verified")
            .with_help(format!(
                "the verifier takes up to {MAX_STEPS} plan steps and {MAX_OBJECTS} objects; split the task, or use `--no-verify` to typecheck only"
            )),
        );
        return report;
    }
    let n = ctx.n();
    let init = ctx.initial();

    // Base assumptions: objects start apart (and in the workspace).
    let mut base = Vec::new();
    for a in 0..n {
        for b in (a + 1)..n {
            let apart = t::not(ctx.overlap(&init.objs[a].x, &init.objs[a].y, a, &init, b));
            base.push(Tracked {
                label: format!("`{}` and `{}` start apart", ctx.name(a), ctx.name(b)),
                term: apart,
            });
        }
        {
            let (lo, hi) = p.workspace.unwrap_or(DEFAULT_REACH);
            let o = &init.objs[a];
            base.push(Tracked {
                label: format!("`{}` starts in the workspace", ctx.name(a)),
                term: t::and([
                    t::ge(o.x.clone(), t::real(lo[0])),
                    t::le(o.x.clone(), t::real(hi[0])),
                    t::ge(o.y.clone(), t::real(lo[1])),
                    t::le(o.y.clone(), t::real(hi[1])),
                ]),
            });
        }
    }

    let code_by_step: BTreeMap<u32, &grasp_compiler::ir::CodeStep> =
        p.code.iter().map(|c| (c.number, c)).collect();
    let scene = scene_assignment(p);
    // From here every formula is asked under the base: a footprint test
    // between two objects that have not moved is decided by their starting
    // apart, as built. Not when the file's scene breaks the base (its
    // overlaps are E0402): it is a configuration the findings are shown in.
    if fast::enabled()
        && !opts.dump_smt
        && scene
            .as_ref()
            .is_none_or(|sc| base.iter().all(|a| holds_at(sc, &a.term)))
    {
        ctx.assume_apart(&init);
    }
    let ctx = ctx;
    // Whether the file's scene meets every assumption so far: then it
    // witnesses that they are consistent, and no solver is needed for that.
    let mut never_free: Vec<usize> = Vec::new();
    // Steps that can never succeed (E0401): their code's failures say the
    // same again, so they are not reported.
    let mut conflict_steps: Vec<usize> = Vec::new();
    // Verdicts the file's own scene decides (see `fast`); never with
    // `--dump-smt`, whose files are every query.
    let use_fast = fast::enabled() && !opts.dump_smt;
    let mut scene_meets_all = scene
        .as_ref()
        .is_some_and(|sc| base.iter().all(|a| holds_at(sc, &a.term)));
    let mut states = vec![init.clone()];
    let mut free: Vec<Tracked> = Vec::new();
    let mut free_spans: BTreeMap<String, (Span, String)> = BTreeMap::new();
    let mut queries = Vec::new();
    let mut pending = Vec::new();
    let mut static_diags = Vec::new();
    let mut landings_by_step: Vec<(usize, Landings)> = Vec::new();
    let mut s = init;
    for (k, step) in p.plan.iter().enumerate() {
        // What this iteration finds is about this step (see `tag_step`).
        let mark = (report.diagnostics.len(), static_diags.len());
        if opts.spent() {
            report
                .diagnostics
                .push(budget_spent(p, step.span, step.number, opts));
            return report;
        }
        let Some(action) = p.env.action(ActionSpace::Plan, &step.action) else {
            continue;
        };
        // A declared action whose effect is outside the fragment: this step
        // and the ones after it are not verified, and the help says why.
        let declared = !BUILTIN_ACTIONS.contains(&step.action.as_str());
        if declared {
            if let Err(outside) = effects::clauses(&p.env, &action.params, &action.effect) {
                report.diagnostics.push(
                    Diagnostic::new(
                        Code::SolverUnknown,
                        step.span,
                        format!(
                            "step {}: the effect of `{}` is outside what the verifier models",
                            step.number, step.action
                        ),
                    )
                    .with_label("this step and the ones after it are not verified")
                    .with_secondary(outside.span, "this effect")
                    .with_help(format!(
                        "{}; see `grasp explain U0001` for the effects an action may declare",
                        outside.reason
                    ))
                    .at_step(step.number),
                );
                break;
            }
        }
        let (pres, encode_error) = preconditions(&ctx, step, &s);
        if let Some(e) = encode_error {
            report.diagnostics.push(
                Diagnostic::new(
                    Code::SolverUnknown,
                    step.span,
                    format!("step {} cannot be verified", step.number),
                )
                .with_label("not verified")
                .with_help(e),
            );
        }
        for (index, (formula, pre)) in pres.into_iter().enumerate() {
            if pre.constant() == Some(true) {
                continue;
            }
            queries.push(Query {
                name: format!("step {}: precondition {formula}", step.number),
                assertions: vec![t::not(pre.clone())],
                tracked: free.clone(),
            });
            pending.push(Pending::Pre {
                step: k,
                index,
                formula,
                pre,
            });
        }

        // The placement's target must be free and in the workspace (an
        // assumption of the plan): no other object stands there above the
        // target's surface, except, for `into`, what is already inside.
        // (A declared action's effect that puts an object somewhere makes
        // the same assumption for its target.)
        let targets: Vec<(usize, String, usize)> = match (
            step.action.as_str(),
            step.relation(),
            step.object(0),
            step.object(2),
        ) {
            ("place", Some(r), Some(o), Some(rf)) => vec![(o.0, r.to_string(), rf.0)],
            _ if declared => placed_by(&ctx, step),
            _ => Vec::new(),
        };
        for (o, r, rf) in &targets {
            let (o, r, rf) = (
                grasp_compiler::ir::ObjectId(*o),
                r.as_str(),
                grasp_compiler::ir::ObjectId(*rf),
            );
            {
                if let Ok(target) = ctx.getpos(&s, rf.0, Some(r)) {
                    let into = p.env.relation_key(r) == Some("into");
                    let mut parts = Vec::new();
                    let mut blockers = Vec::new();
                    for q in 0..n {
                        if q == o.0 || q == rf.0 {
                            continue;
                        }
                        let mut free_q = vec![
                            t::not(ctx.overlap(&target[0], &target[1], o.0, &s, q)),
                            t::le(
                                ctx.top(&s, q),
                                t::add([target[2].clone(), t::real(FIT_SLACK)]),
                            ),
                        ];
                        if into {
                            if let Ok(inside) = ctx.relation(&s, "into", q, rf.0, 0) {
                                free_q.push(inside);
                            }
                        }
                        let free_q = t::or(free_q);
                        blockers.push((q, free_q.clone()));
                        parts.push(free_q);
                    }
                    if let Some((lo, hi)) = p.workspace {
                        for (i, c) in target.iter().take(2).enumerate() {
                            parts.push(t::ge(c.clone(), t::real(lo[i])));
                            parts.push(t::le(c.clone(), t::real(hi[i])));
                        }
                    }
                    let label = format!("the target of step {} is free", step.number);
                    free_spans.insert(
                        label.clone(),
                        (
                            step.span,
                            format!("step {} places `{}` here", step.number, ctx.name(o.0)),
                        ),
                    );
                    let candidate = Tracked {
                        label,
                        term: t::and(parts),
                    };
                    // The file's own scene, when it meets every assumption
                    // so far, witnesses that they are consistent: no solver.
                    let witnessed = scene_meets_all
                        && scene
                            .as_ref()
                            .is_some_and(|sc| holds_at(sc, &candidate.term));
                    // Or the scene meets the base, every target assumed
                    // free so far and this one, exactly: then it is a model
                    // of the query below, which would say "can be free".
                    let fast_witnessed = !witnessed
                        && use_fast
                        && scene.as_ref().is_some_and(|sc| {
                            fast::SceneEval::new(sc).witnesses(
                                &base,
                                &free,
                                std::slice::from_ref(&candidate.term),
                            )
                        });
                    if witnessed {
                        free.push(candidate);
                    } else if fast_witnessed {
                        scene_meets_all = false;
                        free.push(candidate);
                    } else {
                        scene_meets_all = false;
                        let mut tracked = free.clone();
                        tracked.push(candidate.clone());
                        let q = Query {
                            name: format!("step {}: the target can never be free", step.number),
                            assertions: vec![],
                            tracked,
                        };
                        let out = solve_all(&base, std::slice::from_ref(&q), opts);
                        record(&mut report, std::slice::from_ref(&q), &out);
                        match out.first().map(|o| &o.verdict) {
                            // Some configuration leaves it free: assume so.
                            Some(Verdict::Fails { .. }) => free.push(candidate),
                            // Never free: the object always lands on what is
                            // there. Not an assumption the plan can make, so
                            // it is dropped for the later steps.
                            Some(Verdict::Holds { core }) => {
                                never_free.push(k);
                                let d = never_free_diag(
                                    &ctx,
                                    k,
                                    &blockers,
                                    scene.as_ref(),
                                    core,
                                    &free_spans,
                                );
                                if d.code == Code::SpatialConflict {
                                    conflict_steps.push(k);
                                }
                                report.diagnostics.push(d);
                            }
                            Some(Verdict::Unknown { .. }) if opts.spent() => {
                                report
                                    .diagnostics
                                    .push(budget_spent(p, step.span, step.number, opts));
                                return report;
                            }
                            Some(Verdict::Unknown { reason }) => report.diagnostics.push(
                                Diagnostic::new(
                                    Code::SolverUnknown,
                                    step.span,
                                    format!("step {}: the solver could not decide whether the target can be free", step.number),
                                )
                                .with_label("not verified")
                                .with_help(format!("z3 said `unknown` ({reason}); the step's target is not assumed free")),
                            ),
                            None => {}
                        }
                    }
                }
            }
        }

        // Plan–code consistency.
        if let Some(code) = code_by_step.get(&step.number) {
            let wanted: &[&str] = match step.action.as_str() {
                "pick" => &["pick"],
                "place" => &["place"],
                "open" => &["open"],
                "close" => &["close"],
                "follow" => &["follow"],
                _ => &[],
            };
            match ctx.run_ops(&s, &code.ops) {
                Err(e) => report.diagnostics.push(
                    Diagnostic::new(
                        Code::SolverUnknown,
                        code.span,
                        format!("code step {} cannot be verified", step.number),
                    )
                    .with_help(e),
                ),
                Ok(run) => {
                    let called: Vec<&str> = run.actions.iter().map(|(a, _)| a.as_str()).collect();
                    let wrong_feature = match (step.feature(0), run.follows.first()) {
                        (Some(want), Some((got, span))) if *got != want => Some((*got, *span)),
                        _ => None,
                    };
                    if !declared && called != wanted {
                        static_diags.push(primitive_mismatch(
                            step,
                            code.span,
                            &run.actions,
                            wanted,
                        ));
                    } else if let (false, Some((got, span)), Some(want)) =
                        (declared, wrong_feature, step.feature(0))
                    {
                        static_diags.push(
                            Diagnostic::new(
                                Code::WrongObject,
                                span,
                                format!(
                                    "step {}: the code follows `{}`, but the plan follows `{}`",
                                    step.number,
                                    p.feature_name(got),
                                    p.feature_name(want)
                                ),
                            )
                            .with_label(format!("follows `{}`", p.feature_name(got)))
                            .with_secondary(step.span, "the plan step")
                            .with_help(format!("write `follow(\"{}\")`", p.feature_name(want))),
                        );
                    } else {
                        let ideal_next = ctx.ideal(&s, step).ok();
                        let effect = effect_of(&ctx, step, &s, &run.world, ideal_next.as_ref());
                        match effect {
                            Ok(effect) => {
                                let no_failure =
                                    t::not(t::or(run.failures.iter().map(|f| f.when.clone())));
                                let all = t::and([effect, no_failure]);
                                if all.constant() != Some(true) {
                                    queries.push(Query {
                                        name: format!(
                                            "step {}: the code has the plan step's effect",
                                            step.number
                                        ),
                                        assertions: vec![t::not(all.clone())],
                                        tracked: free.clone(),
                                    });
                                    pending.push(Pending::Code {
                                        step: k,
                                        effect: all,
                                        run_failures: run.failures.clone(),
                                        code_world: run.world.clone(),
                                    });
                                }
                            }
                            Err(e) => report.diagnostics.push(
                                Diagnostic::new(
                                    Code::SolverUnknown,
                                    step.span,
                                    format!("step {} cannot be verified", step.number),
                                )
                                .with_help(e),
                            ),
                        }
                        landings_by_step.push((k, run.landings));
                    }
                }
            }
        }
        let ideal = ctx.ideal(&s, step);
        if let Err(e) = &ideal {
            report.diagnostics.push(
                Diagnostic::new(
                    Code::SolverUnknown,
                    step.span,
                    format!("step {} cannot be verified", step.number),
                )
                .with_help(e.clone()),
            );
        }
        tag_step(&mut report.diagnostics[mark.0..], step.number);
        tag_step(&mut static_diags[mark.1..], step.number);
        match ideal {
            Ok(next) => s = next,
            Err(_) => break,
        }
        states.push(s.clone());
    }

    // First one query for every property at once, under all the plan's
    // assumptions: for a correct program that is the only proof needed.
    // Only when it fails (or is unknown) are the properties asked one by
    // one, to say which fails and why.
    if !queries.is_empty() {
        // The properties the file's own scene refutes (each query's
        // assertions and assumptions all exactly true there): they fail, and
        // the combined query below would too.
        let refuted: Vec<bool> = match (&scene, use_fast) {
            (Some(sc), true) => {
                let mut ev = fast::SceneEval::new(sc);
                queries
                    .iter()
                    .map(|q| ev.witnesses(&base, &q.tracked, &q.assertions))
                    .collect()
            }
            _ => vec![false; queries.len()],
        };
        let all_hold = if refuted.contains(&true) {
            false
        } else {
            let together = combined(
                "every precondition and every code step, at once",
                t::or(queries.iter().map(|q| t::or(q.assertions.iter().cloned()))),
                free.clone(),
            );
            // `false` as built: unsatisfiable as it stands.
            let trivially = together
                .assertions
                .iter()
                .any(|a| a.constant() == Some(false));
            if use_fast && trivially {
                report.queries += 1;
                true
            } else {
                let solve = if use_fast { solve_verdicts } else { solve_all };
                let out = solve(&base, std::slice::from_ref(&together), opts);
                record(&mut report, std::slice::from_ref(&together), &out);
                matches!(out.first().map(|o| &o.verdict), Some(Verdict::Holds { .. }))
            }
        };
        if !all_hold && opts.spent() {
            let first = p.plan.first();
            report.diagnostics.push(budget_spent(
                p,
                first.map_or(Span::default(), |s| s.span),
                first.map_or(1, |s| s.number),
                opts,
            ));
            return report;
        }
        if !all_hold {
            let outcomes = match scene.as_ref() {
                Some(sc) if refuted.contains(&true) => {
                    fast_outcomes(&base, &queries, &refuted, sc, opts, &mut report)
                }
                _ => None,
            }
            .unwrap_or_else(|| {
                let outcomes = solve_all(&base, &queries, opts);
                record(&mut report, &queries, &outcomes);
                outcomes
            });
            let mut first_pre_failure = None;
            let spent = opts.spent_reason();
            let mut unverified_from: Option<usize> = None;
            for ((q, outcome), pend) in queries.iter().zip(&outcomes).zip(&pending) {
                let (Pending::Pre { step, .. } | Pending::Code { step, .. }) = pend;
                if let Pending::Code { step, .. } = pend {
                    if conflict_steps.contains(step) {
                        continue;
                    }
                }
                // What the budget left undecided is said once, below.
                if matches!(&outcome.verdict, Verdict::Unknown { reason } if *reason == spent) {
                    unverified_from = Some(unverified_from.map_or(*step, |f| f.min(*step)));
                    continue;
                }
                let mark = report.diagnostics.len();
                interpret(
                    &ctx,
                    q,
                    outcome,
                    pend,
                    &states,
                    scene.as_ref(),
                    &mut report,
                    &mut first_pre_failure,
                );
                if let Some(st) = p.plan.get(*step) {
                    tag_step(&mut report.diagnostics[mark..], st.number);
                }
            }
            if let Some(k) = unverified_from {
                let st = &p.plan[k];
                report
                    .diagnostics
                    .push(budget_spent(p, st.span, st.number, opts));
            }
        }
    }
    report.diagnostics.extend(static_diags);
    // Occupied targets in the file's own scene (not where the target is
    // taken in every configuration: that was said already).
    if let Some(scene) = &scene {
        for (k, landings) in &landings_by_step {
            if never_free.contains(k) {
                continue;
            }
            let step = &p.plan[*k];
            let reference = step.object(2).map(|o| o.0);
            let rel = step
                .relation()
                .and_then(|r| p.env.relation_key(r))
                .unwrap_or("");
            for (_, landed) in landings {
                for (o, cond) in landed.iter().enumerate() {
                    if !holds_at(scene, cond) {
                        continue;
                    }
                    let expected = match rel {
                        "on_top_of" => reference == Some(o),
                        "into" => {
                            reference == Some(o)
                                || reference.is_some_and(|r| {
                                    ctx.relation(&states[*k], "into", o, r, 0)
                                        .is_ok_and(|b| holds_at(scene, &b))
                                })
                        }
                        _ => false,
                    };
                    if !expected {
                        let what = step
                            .object(0)
                            .map(|h| ctx.name(h.0).to_string())
                            .unwrap_or_else(|| "the object".into());
                        report.diagnostics.push(
                            Diagnostic::new(
                                Code::OccupiedTarget,
                                step.span,
                                format!("step {}: `{what}` lands on top of `{}`", step.number, ctx.name(o)),
                            )
                            .with_label(format!("the spot is taken by `{}` in this scene", ctx.name(o)))
                            .with_secondary(p.objects[o].span, "it stands here")
                            .with_help(format!(
                                "`place()` releases onto the highest surface under the gripper, so `{what}` ends up stacked on `{}`; if the plan meant free table space, move `{}` first or choose another spot",
                                ctx.name(o),
                                ctx.name(o)
                            ))
                            .at_step(step.number),
                        );
                    }
                }
            }
        }
    }
    report
}

/// Say that `diags` are about plan step `number`, where they do not say
/// already.
fn tag_step(diags: &mut [Diagnostic], number: u32) {
    for d in diags.iter_mut().filter(|d| d.step.is_none()) {
        d.step = Some(number);
    }
}

/// A combined query (`assertion` under `tracked`), whose only use is
/// whether it holds.
fn combined(name: &str, assertion: B, tracked: Vec<Tracked>) -> Query {
    Query {
        name: name.into(),
        assertions: vec![assertion],
        tracked,
    }
}

/// The per-property outcomes when the scene refutes some properties
/// (`refuted`): those fail with the scene as their model, and the others are
/// asked in one query. `None` when that query does not hold (some property
/// fails only elsewhere, or the solver cannot tell): then every property is
/// asked on its own, as without the fast path.
fn fast_outcomes(
    base: &[Tracked],
    queries: &[Query],
    refuted: &[bool],
    scene: &Assignment,
    opts: SolverOptions,
    report: &mut PlanReport,
) -> Option<Vec<Outcome>> {
    // Each property under its own assumptions (the targets assumed free up
    // to its step, not all of the plan's): unsatisfiable exactly when each
    // of these queries is.
    let rest: Vec<B> = queries
        .iter()
        .zip(refuted)
        .filter(|(_, r)| !**r)
        .map(|(q, _)| {
            t::and(
                q.tracked
                    .iter()
                    .map(|a| a.term.clone())
                    .chain(q.assertions.iter().cloned()),
            )
        })
        .collect();
    if !rest.is_empty() {
        let others = combined(
            "every property that holds in this scene, at once",
            t::or(rest),
            Vec::new(),
        );
        if others
            .assertions
            .iter()
            .any(|a| a.constant() == Some(false))
        {
            report.queries += 1;
        } else {
            let out = solve_verdicts(base, std::slice::from_ref(&others), opts);
            record(report, std::slice::from_ref(&others), &out);
            if !matches!(out.first().map(|o| &o.verdict), Some(Verdict::Holds { .. })) {
                return None;
            }
        }
    }
    report.queries += refuted.iter().filter(|r| **r).count();
    Some(
        refuted
            .iter()
            .map(|r| Outcome {
                verdict: if *r {
                    Verdict::Fails {
                        model: scene.clone(),
                    }
                } else {
                    Verdict::Holds { core: Vec::new() }
                },
                smt2: None,
                elapsed: std::time::Duration::ZERO,
            })
            .collect(),
    )
}

/// U0001 for what the file's verification budget left unverified, from
/// plan step `number` on.
fn budget_spent(p: &Program, span: Span, number: u32, opts: SolverOptions) -> Diagnostic {
    Diagnostic::new(
        Code::SolverUnknown,
        span,
        format!(
            "not verified from step {number} on: {}",
            opts.spent_reason()
        ),
    )
    .with_label("not verified")
    .with_help(format!(
        "{} steps and {} objects; raise `--budget-ms`, or split the task; nothing after this point is reported as verified",
        p.plan.len(),
        p.objects.len()
    ))
    .at_step(number)
}

/// A placement whose target is taken in every configuration the plan
/// allows. When what is there can carry the object, it lands on it — the
/// defined behaviour of `place()` (auto-stacking, as in LongVIL's
/// evaluator), so a warning; when it cannot, the step can never succeed.
fn never_free_diag(
    ctx: &Ctx<'_>,
    k: usize,
    blockers: &[(usize, B)],
    scene: Option<&Assignment>,
    core: &[String],
    labels: &BTreeMap<String, (Span, String)>,
) -> Diagnostic {
    let p = ctx.p;
    let st = &p.plan[k];
    let what = st.object(0).map_or("the object", |o| ctx.name(o.0));
    // Who stands on the target, in the file's scene.
    let occupants: Vec<usize> = scene
        .map(|sc| {
            blockers
                .iter()
                .filter(|(_, free_q)| !holds_at(sc, free_q))
                .map(|(q, _)| *q)
                .collect()
        })
        .unwrap_or_default();
    let cannot_carry: Vec<usize> = occupants
        .iter()
        .copied()
        .filter(|q| !ctx.flag(*q, "stackable") && !ctx.flag(*q, "container"))
        .collect();
    let names = |qs: &[usize]| {
        qs.iter()
            .map(|q| format!("`{}`", ctx.name(*q)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut d = if cannot_carry.is_empty() {
        let on = if occupants.is_empty() {
            "what an earlier step put there".to_string()
        } else {
            names(&occupants)
        };
        Diagnostic::new(
            Code::OccupiedTarget,
            st.span,
            format!("step {}: in every configuration `{what}` lands on top of {on}", st.number),
        )
        .with_label("the spot is always taken")
        .with_help(format!(
            "`place()` releases onto the highest surface under the gripper, so `{what}` is stacked there; the plan's relation may still hold, but if it meant free table space, choose another relation or reference"
        ))
    } else {
        Diagnostic::new(
            Code::SpatialConflict,
            st.span,
            format!(
                "step {}: `{what}` can never land on free space: {} is always there and cannot carry it",
                st.number,
                names(&cannot_carry)
            ),
        )
        .with_label("the spot is always taken")
        .with_help("choose another relation or reference, or move what is there first")
    };
    for q in &occupants {
        let placed = p.plan[..k]
            .iter()
            .rev()
            .find(|s| s.action == "place" && s.object(0).map(|o| o.0) == Some(*q));
        d = match placed {
            Some(s) => d.with_secondary(
                s.span,
                format!("step {} puts `{}` there", s.number, ctx.name(*q)),
            ),
            None => d.with_secondary(
                p.objects[*q].span,
                format!("`{}` stands there", ctx.name(*q)),
            ),
        };
    }
    if occupants.is_empty() {
        for c in core {
            if let Some((span, msg)) = labels.get(c) {
                if span.start != st.span.start {
                    d = d.with_secondary(*span, msg.clone());
                }
            }
        }
    }
    d
}

/// Count the queries, their solver time and their SMT-LIB text.
fn record(report: &mut PlanReport, queries: &[Query], outcomes: &[Outcome]) {
    report.queries += queries.len();
    for (q, o) in queries.iter().zip(outcomes) {
        report.solver_time += o.elapsed;
        if let Some(text) = &o.smt2 {
            report.smt2.push((q.name.clone(), text.clone()));
        }
    }
}

fn primitive_mismatch(
    step: &PlanStep,
    code_span: Span,
    called: &[(String, Span)],
    wanted: &[&str],
) -> Diagnostic {
    let plan = format!("`{}` step", step.action);
    let (span, message, label) =
        if let Some((extra, span)) = called.iter().find(|(a, _)| !wanted.contains(&a.as_str())) {
            (
                *span,
                format!(
                    "step {} calls `{extra}()`, which a {plan} does not call for",
                    step.number
                ),
                "not part of this step",
            )
        } else if called.len() > wanted.len() {
            let (a, span) = called
                .last()
                .map_or(("?".to_string(), code_span), |(a, s)| (a.clone(), *s));
            (
                span,
                format!("step {} calls `{a}()` more than once", step.number),
                "called again here",
            )
        } else {
            let missing = wanted.first().copied().unwrap_or("?");
            (
                code_span,
                format!("step {} never calls `{missing}()`", step.number),
                "this code",
            )
        };
    let want = wanted
        .iter()
        .map(|w| format!("`{w}()`"))
        .collect::<Vec<_>>()
        .join(", ");
    let help = if step.action == "follow" {
        format!("the code of a {plan} calls `follow(feature)` once, with the plan's feature")
    } else {
        format!("the code of a {plan} moves to the right place and calls {want} once")
    };
    Diagnostic::new(Code::WrongPrimitives, span, message)
        .with_label(label)
        .with_secondary(step.span, "the plan step")
        .with_help(help)
}

/// The plan step's declared effect, on the code's world `c`, plus the frame:
/// objects the step does not name stay where they were in `s`, and a placed
/// object rests at the height the plan's own placement gives it (`ideal`):
/// code that reaches the relation by landing on something else leaves a
/// state the next steps do not expect.
fn effect_of(
    ctx: &Ctx<'_>,
    step: &PlanStep,
    s: &World,
    c: &World,
    ideal: Option<&World>,
) -> Result<B, String> {
    let n = ctx.n();
    let named: Vec<usize> = step
        .args
        .iter()
        .filter_map(|a| match a {
            grasp_compiler::ir::Arg::Object(o) => Some(o.0),
            grasp_compiler::ir::Arg::Relation(_) | grasp_compiler::ir::Arg::Feature(_) => None,
        })
        .collect();
    let mut parts = Vec::new();
    match step.action.as_str() {
        "pick" => {
            let o = named.first().copied().ok_or("pick needs an object")?;
            for q in 0..n {
                parts.push(if q == o {
                    c.objs[q].held.clone()
                } else {
                    t::not(c.objs[q].held.clone())
                });
            }
        }
        "place" => {
            let (o, rf) = (
                named.first().copied().ok_or("place needs an object")?,
                named.get(1).copied().ok_or("place needs a reference")?,
            );
            let r = step.relation().ok_or("place needs a relation")?;
            for q in 0..n {
                parts.push(t::not(c.objs[q].held.clone()));
            }
            // Where the plan's own step puts the object: the relation's
            // target (landing on the highest surface there). The code must
            // release it there, not merely somewhere the relation happens to
            // hold: that is the final state LongVIL's FSA compares.
            if let Some(ideal) = ideal {
                for axis in [0, 1] {
                    let (got, want) = (coord(&c.objs[o], axis), coord(&ideal.objs[o], axis));
                    parts.push(t::le(
                        t::abs(t::sub(got.clone(), want.clone())),
                        t::real(PLACE_TOLERANCE),
                    ));
                }
                parts.push(t::eq(c.objs[o].z.clone(), ideal.objs[o].z.clone()));
            }
            // And the relation must hold there: when the code does what the
            // plan's step does, this fails only if the plan's own placement
            // misses its relation (a full bin, a spot that is taken).
            parts.push(ctx.relation(c, r, o, rf, 0)?);
        }
        "follow" => {
            // The camera moves; the world does not.
            for q in 0..n {
                parts.push(t::iff(c.objs[q].held.clone(), s.objs[q].held.clone()));
                parts.push(t::iff(c.objs[q].closed.clone(), s.objs[q].closed.clone()));
            }
        }
        "open" | "close" => {
            let o = named
                .first()
                .copied()
                .ok_or("open and close need an object")?;
            let closed = step.action == "close";
            parts.push(if closed {
                c.objs[o].closed.clone()
            } else {
                t::not(c.objs[o].closed.clone())
            });
            for q in 0..n {
                parts.push(t::iff(c.objs[q].held.clone(), s.objs[q].held.clone()));
                if q != o {
                    parts.push(t::iff(c.objs[q].closed.clone(), s.objs[q].closed.clone()));
                }
            }
        }
        _ => return declared_effect(ctx, step, s, c, ideal),
    }
    let moved = named.first().copied();
    for q in 0..n {
        if Some(q) == moved && step.action != "open" && step.action != "close" {
            continue;
        }
        parts.push(t::eq(c.objs[q].x.clone(), s.objs[q].x.clone()));
        parts.push(t::eq(c.objs[q].y.clone(), s.objs[q].y.clone()));
        parts.push(t::eq(c.objs[q].z.clone(), s.objs[q].z.clone()));
    }
    Ok(t::and(parts))
}

/// The keys of every state fact any of the worlds has set.
fn fact_keys<'w>(worlds: &[&'w World]) -> std::collections::BTreeSet<&'w FactKey> {
    worlds.iter().flat_map(|w| w.facts.keys()).collect()
}

/// The objects a declared action's effects put somewhere.
fn placed_by(ctx: &Ctx<'_>, step: &PlanStep) -> Vec<(usize, String, usize)> {
    let Some(action) = ctx.p.env.action(ActionSpace::Plan, &step.action) else {
        return Vec::new();
    };
    let Ok(clauses) = effects::clauses(&ctx.p.env, &action.params, &action.effect) else {
        return Vec::new();
    };
    let (env, _) = step_env(ctx, &action.params, &step.args);
    let obj = |n: &str| match env.get(n) {
        Some(Bound::Obj(o)) => Some(*o),
        _ => None,
    };
    effects::placements(&clauses)
        .filter_map(|(relation, subject, reference)| {
            let rel = match env.get(relation) {
                Some(Bound::Rel(r)) => r.clone(),
                _ => relation.to_string(),
            };
            Some((obj(subject)?, rel, obj(reference)?))
        })
        .collect()
}

/// A declared action's effect on the code's world `c`: every state fact,
/// the hand and every open/closed state as the plan's own step leaves them
/// (`ideal`, which applies the declared effects to `s`); an object the
/// effect puts somewhere lands within the placement tolerance of where the
/// plan's step puts it, in its relation; every other object stays.
fn declared_effect(
    ctx: &Ctx<'_>,
    step: &PlanStep,
    s: &World,
    c: &World,
    ideal: Option<&World>,
) -> Result<B, String> {
    let ideal = ideal.ok_or("the plan's own step has no meaning the verifier can compute")?;
    let mut parts = Vec::new();
    for (predicate, args) in fact_keys(&[s, c, ideal]) {
        parts.push(t::iff(
            ctx.fact(c, predicate, args),
            ctx.fact(ideal, predicate, args),
        ));
    }
    for q in 0..ctx.n() {
        parts.push(t::iff(c.objs[q].held.clone(), ideal.objs[q].held.clone()));
        parts.push(t::iff(
            c.objs[q].closed.clone(),
            ideal.objs[q].closed.clone(),
        ));
    }
    let placed = placed_by(ctx, step);
    for (o, rel, reference) in &placed {
        for axis in [0, 1] {
            let (got, want) = (coord(&c.objs[*o], axis), coord(&ideal.objs[*o], axis));
            parts.push(t::le(
                t::abs(t::sub(got.clone(), want.clone())),
                t::real(PLACE_TOLERANCE),
            ));
        }
        parts.push(t::eq(c.objs[*o].z.clone(), ideal.objs[*o].z.clone()));
        parts.push(ctx.relation(c, rel, *o, *reference, 0)?);
    }
    // Every other object stays where it was, unless it is in the hand (a
    // held object follows the gripper, wherever the code moves it).
    for q in (0..ctx.n()).filter(|q| !placed.iter().any(|(o, _, _)| o == q)) {
        let stays = t::and((0..3).map(|axis| {
            t::eq(
                coord(&c.objs[q], axis).clone(),
                coord(&s.objs[q], axis).clone(),
            )
        }));
        parts.push(t::or([s.objs[q].held.clone(), stays]));
    }
    Ok(t::and(parts))
}

/// What the code of a declared action's step leaves otherwise than the
/// plan's step, in the model: the first fact that differs, in words.
fn declared_difference(
    ctx: &Ctx<'_>,
    step: &PlanStep,
    before: &World,
    c: &World,
    ideal: &World,
    ev: &mut Evaluator<'_>,
) -> Option<(String, Option<String>)> {
    let shown = |predicate: &str, args: &[usize]| {
        format!(
            "{predicate}({})",
            args.iter()
                .map(|o| ctx.name(*o))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let verb = |v: bool| if v { "true" } else { "false" };
    // What the action makes true first: that is what the code missed.
    let keys = fact_keys(&[before, c, ideal]);
    let mut differing: Vec<(&FactKey, bool, bool)> = Vec::new();
    for key in keys {
        let (predicate, args) = key;
        let (got, want) = (
            ev.bool(&ctx.fact(c, predicate, args)),
            ev.bool(&ctx.fact(ideal, predicate, args)),
        );
        if got != want {
            differing.push((key, got, want));
        }
    }
    differing.sort_by_key(|(_, _, want)| !*want);
    if let Some(((predicate, args), got, want)) = differing.first() {
        let was = ev.bool(&ctx.fact(before, predicate, args));
        let by = if *want == was {
            format!("`{}` leaves it {}", step.action, verb(*want))
        } else {
            format!("`{}` makes it {}", step.action, verb(*want))
        };
        let fact = shown(predicate, args);
        let message = format!("after its code `{fact}` is {}, but {by}", verb(*got));
        let declaring = primitives_declaring(ctx, predicate, *want);
        let help = if declaring.is_empty() {
            format!(
                "no primitive in scope declares `{}{predicate}(…)`; declare one with that effect (`primitive NAME(…) {{ effect: {}{predicate}(…) }}`) and call it in this step",
                if *want { "" } else { "not " },
                if *want { "" } else { "not " }
            )
        } else {
            format!(
                "{} {} `{}{predicate}(…)`: call it in this step",
                declaring
                    .iter()
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", "),
                if declaring.len() == 1 {
                    "declares"
                } else {
                    "declare"
                },
                if *want { "" } else { "not " }
            )
        };
        return Some((message, Some(help)));
    }
    for q in 0..ctx.n() {
        let (got, want) = (ev.bool(&c.objs[q].closed), ev.bool(&ideal.objs[q].closed));
        if got != want {
            let message = format!(
                "after its code `{}` is {}, but `{}` leaves it {}",
                ctx.name(q),
                if got { "closed" } else { "open" },
                step.action,
                if want { "closed" } else { "open" }
            );
            return Some((message, None));
        }
        if ev.bool(&c.objs[q].held) != ev.bool(&ideal.objs[q].held) {
            let message = format!(
                "after its code the gripper {} `{}`, but not after `{}`",
                if ev.bool(&c.objs[q].held) {
                    "holds"
                } else {
                    "does not hold"
                },
                ctx.name(q),
                step.action
            );
            return Some((message, None));
        }
    }
    let placed = placed_by(ctx, step);
    for (o, rel, reference) in &placed {
        let at = |w: &World, ev: &mut Evaluator<'_>| {
            [
                ev.real(&w.objs[*o].x),
                ev.real(&w.objs[*o].y),
                ev.real(&w.objs[*o].z),
            ]
        };
        let (got, want) = (at(c, ev), at(ideal, ev));
        let dist = (got[0] - want[0]).hypot(got[1] - want[1]);
        if dist > PLACE_TOLERANCE || (got[2] - want[2]).abs() > 1e-9 {
            return Some((format!(
                "after its code `{}` is at ({:.3}, {:.3}, {:.3}), {dist:.3} m from where `{}` puts it ({rel} `{}`, at ({:.3}, {:.3}, {:.3}))",
                ctx.name(*o),
                got[0],
                got[1],
                got[2],
                step.action,
                ctx.name(*reference),
                want[0],
                want[1],
                want[2]
            ), None));
        }
    }
    let mut moved = Vec::new();
    for q in 0..ctx.n() {
        if placed.iter().any(|(o, _, _)| *o == q) || ev.bool(&before.objs[q].held) {
            continue;
        }
        let differs = (0..3).any(|axis| {
            (ev.real(coord(&before.objs[q], axis)) - ev.real(coord(&c.objs[q], axis))).abs() > 1e-9
        });
        if differs {
            moved.push(format!("`{}` moves", ctx.name(q)));
        }
    }
    if !moved.is_empty() {
        let message = format!(
            "its code changes what `{}` does not: {}",
            step.action,
            moved.join(", ")
        );
        return Some((message, None));
    }
    None
}

/// The primitives (not built in) whose declared effects set `predicate`
/// to `value`, by name.
fn primitives_declaring(ctx: &Ctx<'_>, predicate: &str, value: bool) -> Vec<String> {
    let mut out: Vec<String> = ctx
        .p
        .env
        .primitives
        .values()
        .filter(|info| !BUILTIN_PRIMITIVES.contains(&info.name.as_str()))
        .filter(|info| {
            effects::clauses(&ctx.p.env, &info.params, &info.effect).is_ok_and(|cs| {
                cs.iter().any(|c| {
                    matches!(&c.effect, Effect::Fact { predicate: p, value: v, .. } if p == predicate && *v == value)
                })
            })
        })
        .map(|info| info.name.clone())
        .collect();
    out.dedup();
    out
}

#[expect(
    clippy::too_many_arguments,
    reason = "one call site; the pieces are the verifier's state"
)]
fn interpret(
    ctx: &Ctx<'_>,
    q: &Query,
    outcome: &Outcome,
    pend: &Pending,
    states: &[World],
    scene: Option<&Assignment>,
    report: &mut PlanReport,
    first_pre_failure: &mut Option<usize>,
) {
    let p = ctx.p;
    let step_of = |k: usize| &p.plan[k];
    match (&outcome.verdict, pend) {
        (Verdict::Unknown { reason }, Pending::Pre { step, .. } | Pending::Code { step, .. }) => {
            let st = step_of(*step);
            report.diagnostics.push(
                Diagnostic::new(Code::SolverUnknown, st.span, format!("step {}: the solver could not decide: {}", st.number, q.name))
                    .with_label("not verified")
                    .with_help(format!("z3 said `unknown` ({reason}); this is not a proof; raise `--timeout-ms` or inspect the query with `--dump-smt`")),
            );
        }
        (
            Verdict::Fails { model },
            Pending::Pre {
                step,
                index,
                formula,
                pre,
            },
        ) => {
            if first_pre_failure.is_some() {
                return;
            }
            let st = step_of(*step);
            let holds_here = scene.map(|sc| holds_at(sc, pre));
            // Failing in the file's own scene, the scene is the
            // configuration to show.
            let model = match scene {
                Some(sc) if holds_here == Some(false) => sc,
                _ => model,
            };
            let (config, data) = configuration(p, model);
            // An error means "this fails here": a precondition that holds in
            // the file's own scene and fails only elsewhere is a warning
            // with that configuration. It stops nothing after it: the code
            // of later steps is still checked.
            if holds_here == Some(true) {
                let mut d = Diagnostic::new(
                    Code::FragilePrecondition,
                    st.span,
                    format!(
                        "step {}: `{formula}` holds in this scene, but not in every configuration",
                        st.number
                    ),
                )
                .with_label(format!("`{}` needs `{formula}`", st.action))
                .with_help(format!("it fails when {config}"));
                if let Some(j) = provenance(ctx, *step, *index, states, model) {
                    d = d.with_secondary(
                        step_of(j).span,
                        format!("there, step {} makes it false", step_of(j).number),
                    );
                }
                d.counterexample = Some(data);
                report.diagnostics.push(d);
                return;
            }
            *first_pre_failure = Some(*step);
            let mut d = Diagnostic::new(
                Code::Precondition,
                st.span,
                format!(
                    "step {}: `{}` needs `{formula}`, which does not hold",
                    st.number, st.action
                ),
            )
            .with_label(format!("`{formula}` is false before this step"));
            // Provenance: the last earlier step after which it became false
            // (in the counterexample).
            if let Some(j) = provenance(ctx, *step, *index, states, model) {
                d = d.with_secondary(
                    step_of(j).span,
                    format!("step {} makes `{formula}` false", step_of(j).number),
                );
            }
            d = d.with_help(if scene.is_some() {
                "it fails in this scene; reorder the steps, or add the step that makes it true"
                    .to_string()
            } else {
                format!(
                    "reorder the steps, or add the step that makes it true; it fails when {config}"
                )
            });
            d.counterexample = Some(data);
            d.in_scene = holds_here == Some(false);
            report.diagnostics.push(d);
        }
        (
            Verdict::Fails { model },
            Pending::Code {
                step,
                effect,
                run_failures,
                code_world,
            },
        ) => {
            // After a precondition failure the code of that step and of
            // later ones runs from a state the plan cannot reach.
            if first_pre_failure.is_some_and(|f| f <= *step) {
                return;
            }
            let st = step_of(*step);
            let in_scene = scene.map(|sc| holds_at(sc, effect));
            // When the code fails in the file's own scene, that scene is the
            // configuration to show: "this fails here".
            let (model, here) = match scene {
                Some(sc) if in_scene == Some(false) => (sc, true),
                _ => (model, false),
            };
            let (config, data) = configuration(p, model);
            let mut ev = Evaluator::new(model, 1e-9);
            let when = if here {
                "in this scene".to_string()
            } else {
                format!("when {config}")
            };
            if in_scene == Some(true) {
                let mut d = Diagnostic::new(
                    Code::Fragile,
                    st.span,
                    format!(
                        "step {}: the code is right in this scene, but not in every configuration",
                        st.number
                    ),
                )
                .with_label("depends on where the objects happen to be")
                .with_help(format!("it fails when {config}"));
                d.counterexample = Some(data);
                d.in_scene = here;
                report.diagnostics.push(d);
                return;
            }
            // Say what really happens in the counterexample.
            if let Some(f) = run_failures.iter().find(|f| holds_at(model, &f.when)) {
                let mut d = Diagnostic::new(
                    Code::PrimitiveFails,
                    f.span,
                    format!("step {}: {}", st.number, f.what),
                )
                .with_label("fails here")
                .with_secondary(st.span, "the plan step")
                .with_help(format!("it happens {when}"));
                d.counterexample = Some(data);
                d.in_scene = here;
                report.diagnostics.push(d);
                return;
            }
            let n = ctx.n();
            let declared = !BUILTIN_ACTIONS.contains(&st.action.as_str());
            let mut d = match st.action.as_str() {
                _ if declared => {
                    let ideal = states.get(*step + 1).unwrap_or(code_world);
                    let (what, help) =
                        declared_difference(ctx, st, &states[*step], code_world, ideal, &mut ev)
                            .unwrap_or_else(|| {
                                ("its state differs from the plan step's".into(), None)
                            });
                    Diagnostic::new(
                        Code::MissingEffect,
                        st.span,
                        format!("step {}: {what}", st.number),
                    )
                    .with_label(format!("the plan's `{}`", st.action))
                    .with_help(help.unwrap_or_else(|| format!(
                        "the code of a `{}` step calls primitives whose declared effects are the action's",
                        st.action
                    )))
                }
                "pick" => {
                    let got = (0..n).find(|o| ev.bool(&code_world.objs[*o].held));
                    let msg = match got {
                        Some(o) => format!(
                            "step {}: the code grasps `{}`, but the plan picks `{}`",
                            st.number,
                            ctx.name(o),
                            st.object(0).map_or("?", |o| ctx.name(o.0))
                        ),
                        None => format!("step {}: the code grasps nothing", st.number),
                    };
                    Diagnostic::new(Code::WrongObject, st.span, msg).with_label("the plan step")
                }
                _ => {
                    let o = st.object(0).map(|o| o.0);
                    let at = |w: &World, o: usize, ev: &mut Evaluator<'_>| {
                        [
                            ev.real(&w.objs[o].x),
                            ev.real(&w.objs[o].y),
                            ev.real(&w.objs[o].z),
                        ]
                    };
                    let show_at = |v: [f64; 3]| format!("({:.3}, {:.3}, {:.3})", v[0], v[1], v[2]);
                    let where_ = o
                        .map(|o| {
                            let rels = describe_position(ctx, code_world, o, &mut ev);
                            format!(
                                "`{}` ends up at {}{}",
                                ctx.name(o),
                                show_at(at(code_world, o, &mut ev)),
                                rels
                            )
                        })
                        .unwrap_or_default();
                    let want = format!(
                        "{}({}, {})",
                        st.relation().unwrap_or("?"),
                        o.map_or("?", |o| ctx.name(o)),
                        st.object(2).map_or("?", |r| ctx.name(r.0))
                    );
                    // Where the plan's own step puts the object (the state
                    // after the step), and how far the code's release is.
                    let planned = match (o, states.get(*step + 1), st.action.as_str()) {
                        (Some(o), Some(ideal), "place") => {
                            let (got, want) = (at(code_world, o, &mut ev), at(ideal, o, &mut ev));
                            let dist =
                                ((got[0] - want[0]).powi(2) + (got[1] - want[1]).powi(2)).sqrt();
                            let relation_holds = st
                                .relation()
                                .zip(st.object(2))
                                .and_then(|(r, rf)| ctx.relation(code_world, r, o, rf.0, 0).ok())
                                .is_some_and(|b| ev.bool(&b));
                            Some((want, got, dist, relation_holds))
                        }
                        _ => None,
                    };
                    let code = if st.action == "place" {
                        Code::WrongPlacement
                    } else {
                        Code::WrongPrimitives
                    };
                    // The plan's placement itself misses its relation: a
                    // spatial finding, whatever the code does.
                    let mut spatial = false;
                    let message = match (&planned, o) {
                        (Some((_, _, dist, true)), Some(o)) if *dist > PLACE_TOLERANCE => format!(
                            "step {}: `{want}` holds, but the code releases `{}` {dist:.3} m from where the plan puts it",
                            st.number,
                            ctx.name(o)
                        ),
                        (Some((_, _, dist, false)), _) if *dist > PLACE_TOLERANCE => {
                            format!("step {}: the code does not establish `{want}`", st.number)
                        }
                        // Released over the plan's spot, but it lands
                        // elsewhere: on another surface.
                        (Some((want_at, got, _, _)), Some(o)) if (want_at[2] - got[2]).abs() > 1e-6 => format!(
                            "step {}: the code releases `{}` over the plan's spot, but it lands at z = {:.3} instead of {:.3}",
                            st.number,
                            ctx.name(o),
                            got[2],
                            want_at[2]
                        ),
                        (Some((_, got, _, false)), Some(o)) => {
                            spatial = true;
                            format!(
                                "step {}: the plan's own placement does not establish `{want}`: `{}` lands at ({:.3}, {:.3}, {:.3})",
                                st.number,
                                ctx.name(o),
                                got[0],
                                got[1],
                                got[2]
                            )
                        }
                        (Some(_), Some(o)) => {
                            let others = disturbed(ctx, &states[*step], code_world, o, &mut ev);
                            format!(
                                "step {}: the code places `{}` where the plan does, but {}",
                                st.number,
                                ctx.name(o),
                                if others.is_empty() { "its state differs from the plan step's".to_string() } else { others.join(", ") }
                            )
                        }
                        _ => format!("step {}: the code does not establish `{want}`", st.number),
                    };
                    let code = if spatial { Code::SpatialConflict } else { code };
                    let mut d = Diagnostic::new(code, st.span, message).with_label(where_);
                    if spatial {
                        // The code is not to blame: no distance to report.
                        d.help = Some(format!(
                            "{}`place()` releases the object over the relation's target, onto the highest surface there; make room first, or choose another relation or reference",
                            if here { "in this scene " } else { "" }
                        ));
                    } else if let Some((want_at, _, dist, _)) = planned {
                        d.help = Some(format!(
                            "{}the plan's step puts it at {}, {dist:.3} m away; the code must release it within {PLACE_TOLERANCE} m of there in x and in y",
                            if here { "in this scene " } else { "" },
                            show_at(want_at)
                        ));
                    }
                    d
                }
            };
            if let Some(c) = p.code.iter().find(|c| c.number == st.number) {
                // The head, not the whole block.
                d = d.with_secondary(c.head, "the code of this step");
            }
            d.help = Some(match (d.help.take(), here) {
                (Some(h), true) => h,
                (Some(h), false) => format!("{h}; counterexample: {config}"),
                (None, true) => "it fails in this scene".to_string(),
                (None, false) => format!("counterexample: {config}"),
            });
            d.counterexample = Some(data);
            d.in_scene = here;
            report.diagnostics.push(d);
        }
        _ => {}
    }
}

/// What the code changed besides the placed object `o`, in words: other
/// objects moved or held (the frame condition of a step).
fn disturbed(
    ctx: &Ctx<'_>,
    before: &World,
    after: &World,
    o: usize,
    ev: &mut Evaluator<'_>,
) -> Vec<String> {
    let mut out = Vec::new();
    for q in (0..ctx.n()).filter(|q| *q != o) {
        let (b, a) = (&before.objs[q], &after.objs[q]);
        let moved = [(&b.x, &a.x), (&b.y, &a.y), (&b.z, &a.z)]
            .into_iter()
            .any(|(u, v)| (ev.real(u) - ev.real(v)).abs() > 1e-9);
        if moved {
            out.push(format!("`{}` moves", ctx.name(q)));
        }
        if ev.bool(&a.held) {
            out.push(format!("`{}` is held", ctx.name(q)));
        }
    }
    out
}

/// ", left of `b`" style list of the relations the object is in with the
/// others, in the model.
fn describe_position(ctx: &Ctx<'_>, w: &World, o: usize, ev: &mut Evaluator<'_>) -> String {
    let mut out = Vec::new();
    for name in ctx.p.env.relations.keys() {
        for q in 0..ctx.n() {
            if q == o {
                continue;
            }
            if let Ok(b) = ctx.relation(w, name, o, q, 0) {
                if ev.bool(&b) {
                    out.push(format!("{name}(`{}`)", ctx.name(q)));
                }
            }
        }
    }
    if out.is_empty() {
        String::new()
    } else {
        format!(": {}", out.join(", "))
    }
}

/// The preconditions of a plan step in world `w`: the action's `pre:`, then
/// the `requires:` of the relation a `place` establishes, each with its text
/// (parameters replaced by the step's arguments). The error, if any, is the
/// reason one could not be encoded.
fn preconditions(ctx: &Ctx<'_>, step: &PlanStep, w: &World) -> (Vec<(String, B)>, Option<String>) {
    let p = ctx.p;
    let mut out = Vec::new();
    let mut error = None;
    let Some(action) = p.env.action(ActionSpace::Plan, &step.action) else {
        return (out, None);
    };
    let (env, subst) = step_env(ctx, &action.params, &step.args);
    for pre in &action.pre {
        match ctx.enc_b(w, pre, &env, 0) {
            Ok(b) => out.push((show(pre, &subst), b)),
            Err(e) => error = Some(e),
        }
    }
    // What the relation a step puts an object in requires: for `place`, and
    // for every placement a declared action's effect makes.
    let placed: Vec<(usize, String, usize)> = match (
        step.action.as_str(),
        step.relation(),
        step.object(0),
        step.object(2),
    ) {
        ("place", Some(r), Some(o), Some(rf)) => vec![(o.0, r.to_string(), rf.0)],
        (a, ..) if !BUILTIN_ACTIONS.contains(&a) => placed_by(ctx, step),
        _ => Vec::new(),
    };
    for (o, r, rf) in &placed {
        let (o, r, rf) = (
            grasp_compiler::ir::ObjectId(*o),
            r.as_str(),
            grasp_compiler::ir::ObjectId(*rf),
        );
        {
            if let Some(info) = p.env.relation(r) {
                let mut renv = BTreeMap::new();
                let mut rsub = BTreeMap::new();
                if let [pa, pb] = info.params.as_slice() {
                    renv.insert(pa.name.clone(), Bound::Obj(o.0));
                    renv.insert(pb.name.clone(), Bound::Obj(rf.0));
                    rsub.insert(pa.name.clone(), ctx.name(o.0).to_string());
                    rsub.insert(pb.name.clone(), ctx.name(rf.0).to_string());
                }
                for req in &info.requires {
                    match ctx.enc_b(w, req, &renv, 0) {
                        Ok(b) => out.push((show(req, &rsub), b)),
                        Err(e) => error = Some(e),
                    }
                }
            }
        }
    }
    (out, error)
}

/// The last step before `k` after which precondition `index` of step `k`
/// went from true to false, in the model.
fn provenance(
    ctx: &Ctx<'_>,
    k: usize,
    index: usize,
    states: &[World],
    model: &Assignment,
) -> Option<usize> {
    let step = ctx.p.plan.get(k)?;
    let holds = |w: &World| -> Option<bool> {
        let (pres, _) = preconditions(ctx, step, w);
        let (_, b) = pres.get(index)?;
        Some(holds_at(model, b))
    };
    // states[j] is the state before plan step j.
    (0..k).rev().find(|j| {
        let before = states.get(*j).and_then(&holds);
        let after = states.get(j + 1).and_then(&holds);
        before == Some(true) && after == Some(false)
    })
}

/// Checks of the file's own scene that need no solver: objects overlapping
/// at the start, objects outside the workspace.
fn scene_checks(ctx: &Ctx<'_>, report: &mut PlanReport) {
    let p = ctx.p;
    let robot = p.env.robot.as_deref();
    // Objects the plan picks, places or places relative to.
    let touched: std::collections::BTreeSet<usize> = p
        .plan
        .iter()
        .flat_map(|s| s.args.iter())
        .filter_map(|a| match a {
            grasp_compiler::ir::Arg::Object(o) => Some(o.0),
            _ => None,
        })
        .collect();
    for (a, oa) in p.objects.iter().enumerate() {
        let Some(pa) = oa.at else { continue };
        let (half, top) = (ctx.size[a][2] / 2.0, pa[2] + ctx.size[a][2] / 2.0);
        // Objects start on the table: `at` is the centre (z = half the
        // height), or the base of the model as LongVIL writes it (z = 0).
        let off_table = pa[2] < -1e-6 || pa[2] > half + TABLE_SLACK;
        if off_table {
            report.diagnostics.push(
                Diagnostic::new(
                    Code::NotOnTable,
                    oa.span,
                    if pa[2] < 0.0 {
                        format!("`{}` starts below the table", oa.name)
                    } else {
                        format!("`{}` does not stand on the table", oa.name)
                    },
                )
                .with_label(format!("at z = {:.3}", pa[2]))
                .with_help(format!(
                    "objects start on the table (z = 0 is its top): `at` is the centre of the box, z = {half:.3} for this {} ({:.3} m high)",
                    oa.kind,
                    ctx.size[a][2]
                )),
            );
        }
        let grasp = [pa[0], pa[1], top.max(ctx.size[a][2])];
        if let Some(r) = robot.filter(|r| !off_table && touched.contains(&a) && !r.reaches(grasp)) {
            let near = r.from_base_axis(grasp) < r.inner_reach;
            report.diagnostics.push(
                Diagnostic::new(
                    Code::OutOfReach,
                    oa.span,
                    format!(
                        "`{}` is {} the arm's reach",
                        oa.name,
                        if near { "too close to the base for" } else { "out of" }
                    ),
                )
                .with_label(if near {
                    format!(
                        "{:.3} m from the base's axis, {:.2} m at least",
                        r.from_base_axis(grasp),
                        r.inner_reach
                    )
                } else {
                    format!(
                        "{:.3} m from the shoulder, {:.2} m at most",
                        r.from_shoulder(grasp),
                        r.reach
                    )
                })
                .with_help(format!(
                    "the plan uses `{}`; with the gripper pointing down the arm reaches {:.2} m from its shoulder at ({:.2}, {:.2}, {:.4}) and no nearer than {:.2} m to its base's axis",
                    oa.name,
                    r.reach,
                    r.shoulder_at()[0],
                    r.shoulder_at()[1],
                    r.shoulder_at()[2],
                    r.inner_reach
                )),
            );
        }
        if let Some((lo, hi)) = p.workspace {
            if (0..2).any(|i| pa[i] < lo[i] || pa[i] > hi[i]) {
                report.diagnostics.push(
                    Diagnostic::new(
                        Code::OutsideWorkspace,
                        oa.span,
                        format!("`{}` lies outside the workspace", oa.name),
                    )
                    .with_label(format!("at ({:.3}, {:.3})", pa[0], pa[1]))
                    .with_help(format!(
                        "the workspace spans x {:.3} to {:.3} and y {:.3} to {:.3}",
                        lo[0], hi[0], lo[1], hi[1]
                    )),
                );
            }
        }
    }
    // Overlaps: a sweep along x, so a scene of many objects takes
    // n log n, not n² (two boxes can only meet within the widest extent).
    let mut placed: Vec<(usize, [f64; 3])> = p
        .objects
        .iter()
        .enumerate()
        .filter_map(|(i, o)| o.at.map(|at| (i, at)))
        .collect();
    placed.sort_by(|u, v| u.1[0].total_cmp(&v.1[0]).then(u.0.cmp(&v.0)));
    let widest = ctx.size.iter().map(|s| s[0]).fold(0.0, f64::max);
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    for (k, (a, pa)) in placed.iter().enumerate() {
        for (b, pb) in placed.iter().skip(k + 1) {
            if pb[0] - pa[0] >= widest {
                break;
            }
            let overlap = (0..3)
                .all(|i| (pa[i] - pb[i]).abs() < (ctx.size[*a][i] + ctx.size[*b][i]) / 2.0 - 1e-6);
            if overlap {
                pairs.push(((*a).min(*b), (*a).max(*b)));
            }
        }
    }
    pairs.sort_unstable();
    for (a, b) in pairs {
        let (oa, ob) = (&p.objects[a], &p.objects[b]);
        let (Some(pa), Some(pb)) = (oa.at, ob.at) else {
            continue;
        };
        report.diagnostics.push(
            Diagnostic::new(
                Code::Overlap,
                ob.span,
                format!("`{}` and `{}` overlap in the scene", oa.name, ob.name),
            )
            .with_label(format!("at ({:.3}, {:.3}, {:.3})", pb[0], pb[1], pb[2]))
            .with_secondary(
                oa.span,
                format!("at ({:.3}, {:.3}, {:.3})", pa[0], pa[1], pa[2]),
            )
            .with_help("their boxes (centre `at`, extents `size`) intersect; move one of them"),
        );
    }
}

/// Every point of every feature, where `follow` takes the camera over it
/// (at the follow height), lies in the workspace and in the arm's reach.
/// Both are convex (a box, a ball), so the points between two in-bounds
/// points are in bounds too: the corners of the polyline are all there is
/// to check, and its constants need no solver.
fn feature_checks(p: &Program, report: &mut PlanReport) {
    let robot = p.env.robot.as_deref();
    for f in &p.features {
        for (i, (pt, span)) in f.path.iter().zip(&f.point_spans).enumerate() {
            let w = [pt[0], pt[1], arm::FOLLOW_HEIGHT];
            let which = match i {
                0 => "the start of".to_string(),
                i if i + 1 == f.path.len() => "the end of".to_string(),
                i => format!("point {} of", i + 1),
            };
            if let Some((lo, hi)) = p.workspace {
                if (0..3).any(|k| w[k] < lo[k] || w[k] > hi[k]) {
                    report.diagnostics.push(
                        Diagnostic::new(
                            Code::OutsideWorkspace,
                            *span,
                            format!("{which} feature `{}` lies outside the workspace", f.name),
                        )
                        .with_label(format!(
                            "`follow` takes the camera to ({:.3}, {:.3}, {:.3})",
                            w[0], w[1], w[2]
                        ))
                        .with_help(format!(
                            "the workspace spans x {:.3} to {:.3}, y {:.3} to {:.3} and z {:.3} to {:.3}; `follow` moves {:.1} m above the table",
                            lo[0], hi[0], lo[1], hi[1], lo[2], hi[2], arm::FOLLOW_HEIGHT
                        )),
                    );
                }
            }
            let Some(r) = robot else { continue };
            if r.from_base_axis(w) < r.inner_reach {
                report.diagnostics.push(
                    Diagnostic::new(
                        Code::OutOfReach,
                        *span,
                        format!("{which} feature `{}` is too close to the robot's base", f.name),
                    )
                    .with_label(format!(
                        "{:.3} m from the base's axis, {:.2} m at least",
                        r.from_base_axis(w),
                        r.inner_reach
                    ))
                    .with_help("with the camera pointing down the arm cannot fold back over its own base; move the feature away from the robot"),
                );
            } else if !r.reaches(w) {
                report.diagnostics.push(
                    Diagnostic::new(
                        Code::OutOfReach,
                        *span,
                        format!("{which} feature `{}` is out of the arm's reach", f.name),
                    )
                    .with_label(format!(
                        "{:.3} m from the shoulder, {:.3} m at most",
                        r.from_shoulder(w),
                        r.reach
                    ))
                    .with_help(format!(
                        "with the camera pointing down at {:.1} m the arm reaches {:.2} m from its shoulder at ({:.2}, {:.2}, {:.4}); bring the feature closer to the robot",
                        arm::FOLLOW_HEIGHT,
                        r.reach,
                        r.shoulder_at()[0],
                        r.shoulder_at()[1],
                        r.shoulder_at()[2]
                    )),
                );
            }
        }
    }
}

/// The plan's own states in the file's own scene: the state before the
/// first step, then after each step, as the ideal execution of
/// [`verify_plan`] makes them, evaluated exactly at the scene's positions
/// (no solver). `grasp check --demo` compares them with what a
/// demonstration shows.
pub(crate) struct SceneStates<'p> {
    ctx: Ctx<'p>,
    /// `states[k]`: after `k` steps.
    states: Vec<World>,
    /// One evaluator for all questions, so that what the states share (an
    /// object's position after a step, the landing of a placement) is
    /// evaluated once, not once per fact asked about.
    exact: std::cell::RefCell<Exact<'p>>,
    /// The same in floats, per slack.
    shifted: std::cell::RefCell<Vec<(f64, Evaluator<'p>)>>,
    scene: &'p Assignment,
    /// The step at which the ideal execution stopped, with the reason (a
    /// step the verifier does not model).
    stopped: Option<(usize, String)>,
}

impl<'p> SceneStates<'p> {
    /// The program's own scene, for [`SceneStates::new`]: `None` when an
    /// object has no position.
    pub(crate) fn scene(p: &Program) -> Option<Assignment> {
        scene_assignment(p)
    }

    /// `None` when the program has no plan.
    pub(crate) fn new(p: &'p Program, scene: &'p Assignment) -> Option<SceneStates<'p>> {
        if p.plan.is_empty() || p.objects.is_empty() {
            return None;
        }
        let ctx = Ctx::new(p);
        let mut states = vec![ctx.initial()];
        let mut stopped = None;
        for (k, step) in p.plan.iter().enumerate() {
            let Some(last) = states.last() else { break };
            match ctx.ideal(last, step) {
                Ok(next) => states.push(next),
                Err(e) => {
                    stopped = Some((k, e));
                    break;
                }
            }
        }
        Some(SceneStates {
            ctx,
            states,
            exact: std::cell::RefCell::new(Exact::new(scene)),
            shifted: std::cell::RefCell::new(Vec::new()),
            scene,
            stopped,
        })
    }

    /// How many steps have a state after them.
    pub(crate) fn steps(&self) -> usize {
        self.states.len().saturating_sub(1)
    }

    /// The step (index into the plan) the execution stopped at, and why.
    pub(crate) fn stopped(&self) -> Option<&(usize, String)> {
        self.stopped.as_ref()
    }

    /// Whether `predicate(objects…)` (a predicate, relation or flag of the
    /// program's world) holds after `k` steps; `Err` says why it cannot be
    /// evaluated.
    pub(crate) fn holds(
        &self,
        k: usize,
        predicate: &str,
        objects: &[usize],
    ) -> Result<bool, String> {
        self.holds_with(k, predicate, objects, None)
    }

    /// [`Self::holds`] with every comparison of the formula shifted by
    /// `slack` metres in its favour (negative: against it), evaluated in
    /// floats: whether the fact holds within `slack` of its boundary. (The
    /// stdlib's relations compare only in positive positions.)
    pub(crate) fn holds_with(
        &self,
        k: usize,
        predicate: &str,
        objects: &[usize],
        slack: Option<f64>,
    ) -> Result<bool, String> {
        let w = self
            .states
            .get(k)
            .ok_or_else(|| format!("no state after {k} steps"))?;
        if objects.iter().any(|&o| o >= self.ctx.n()) {
            return Err("not an object of the scene".into());
        }
        let mut env = BTreeMap::new();
        let args: Vec<Expr> = objects
            .iter()
            .enumerate()
            .map(|(i, &o)| {
                let name = format!("#{i}");
                env.insert(name.clone(), Bound::Obj(o));
                Expr::Var(grasp_compiler::syntax::ast::Ident {
                    name,
                    span: Span::default(),
                })
            })
            .collect();
        let term = self.ctx.enc_call_b(w, predicate, &args, &env, 0)?;
        Ok(match slack {
            // Exactly, in rationals, or in floats where they overflow (as
            // `holds_at`).
            None => self
                .exact
                .borrow_mut()
                .bool(&term)
                .unwrap_or_else(|| Evaluator::new(self.scene, 0.0).bool(&term)),
            // Every comparison shifted by `slack` (in floats).
            Some(tol) => {
                let mut shifted = self.shifted.borrow_mut();
                let i = match shifted.iter().position(|(t, _)| *t == tol) {
                    Some(i) => i,
                    None => {
                        shifted.push((tol, Evaluator::new(self.scene, tol)));
                        shifted.len() - 1
                    }
                };
                match shifted.get_mut(i) {
                    Some((_, ev)) => ev.bool(&term),
                    None => Evaluator::new(self.scene, tol).bool(&term),
                }
            }
        })
    }
}
