//! The symbolic world of the plan verifier and the primitives' semantics
//! over it: objects with unknown starting positions, the relations' and
//! predicates' encodings, `getpos`, `pick()`, `place()`, `open`/`close`,
//! `follow`, declared effects, and the plan's ideal step.

use super::*;

#[derive(Clone)]
pub(super) struct SObj {
    pub(super) x: R,
    pub(super) y: R,
    pub(super) z: R,
    pub(super) held: B,
    pub(super) closed: B,
}

/// An object's x (axis 0), y (1) or z (2).
pub(super) fn coord(o: &SObj, axis: usize) -> &R {
    match axis {
        0 => &o.x,
        1 => &o.y,
        _ => &o.z,
    }
}

/// A ground fact of a state predicate: the predicate and its objects.
pub(super) type FactKey = (String, Vec<usize>);

#[derive(Clone)]
pub(super) struct World {
    pub(super) objs: Vec<SObj>,
    pub(super) ee: Option<[R; 3]>,
    /// The state predicates' facts an effect has set; a fact not here has
    /// its value in the scene (see [`Ctx::fact`]).
    pub(super) facts: BTreeMap<FactKey, B>,
}

/// What can go wrong when a primitive runs, with the condition under which
/// it happens.
#[derive(Clone)]
pub(super) struct Failure {
    pub(super) when: B,
    pub(super) what: String,
    pub(super) span: Span,
}

/// For each `place()` of a run: its span and, per object, the condition
/// that the release landed on it.
pub(super) type Landings = Vec<(Span, Vec<B>)>;

/// The outcome of running some ops.
pub(super) struct Run {
    pub(super) world: World,
    pub(super) failures: Vec<Failure>,
    pub(super) landings: Landings,
    /// Action primitives called, in order.
    pub(super) actions: Vec<(String, Span)>,
    /// The features `follow` moved along, in order.
    pub(super) follows: Vec<(FeatureId, Span)>,
}

impl Run {
    pub(super) fn new(world: World) -> Run {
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
pub(super) fn bind(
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
pub(super) fn step_env(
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
pub(super) fn call_env(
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
pub(super) enum Bound {
    Obj(usize),
    Rel(String),
}

pub(super) struct Ctx<'p> {
    pub(super) p: &'p Program,
    pub(super) size: Vec<[f64; 3]>,
    pub(super) interior: Vec<[f64; 3]>,
    /// With the base assumption that objects start apart in force (see
    /// [`Ctx::assume_apart`]): the identities of each object's initial x
    /// and y terms, so that a footprint test between two objects that have
    /// not moved folds to false instead of reaching the solver.
    pub(super) start: BTreeMap<(usize, usize), usize>,
}

impl<'p> Ctx<'p> {
    pub(super) fn new(p: &'p Program) -> Ctx<'p> {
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
    pub(super) fn assume_apart(&mut self, init: &World) {
        self.start = init
            .objs
            .iter()
            .enumerate()
            .map(|(i, o)| ((o.x.id(), o.y.id()), i))
            .collect();
    }

    /// The object whose initial position `(x, y)` is, as terms.
    pub(super) fn started_at(&self, x: &R, y: &R) -> Option<usize> {
        self.start.get(&(x.id(), y.id())).copied()
    }

    /// Whether two unmoved objects' starting apart already decides that a
    /// test of `|dx| < hx and |dy| < hy` (`strict`) or `|dx| <= hx and |dy|
    /// <= hy` between the points `a` and `b` is false: each point is an
    /// object's initial position, the objects differ, and the test is no
    /// wider than their apart bound `(size_a + size_b) / 2` in either axis
    /// (apart: `|dx| >=` that bound in x, or in y).
    pub(super) fn apart_decides(
        &self,
        a: (&R, &R),
        b: (&R, &R),
        h: [f64; 2],
        strict: bool,
    ) -> bool {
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

    pub(super) fn flag(&self, o: usize, f: &str) -> bool {
        self.p.objects.get(o).is_some_and(|x| x.flags.contains(f))
    }

    pub(super) fn name(&self, o: usize) -> &str {
        self.p.objects.get(o).map_or("?", |x| x.name.as_str())
    }

    pub(super) fn n(&self) -> usize {
        self.p.objects.len()
    }

    /// The value of a state predicate's fact in `w`: what an effect set, or
    /// the scene's (true when the scene names a unary one on the object).
    pub(super) fn fact(&self, w: &World, predicate: &str, args: &[usize]) -> B {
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

    pub(super) fn set_fact(&self, w: &mut World, predicate: &str, args: &[usize], value: B) {
        if predicate == "closed" {
            if let [o] = args {
                w.objs[*o].closed = value;
                return;
            }
        }
        w.facts
            .insert((predicate.to_string(), args.to_vec()), value);
    }

    pub(super) fn top(&self, w: &World, o: usize) -> R {
        t::add([w.objs[o].z.clone(), t::real(self.size[o][2] / 2.0)])
    }

    pub(super) fn bottom(&self, w: &World, o: usize) -> R {
        t::sub(w.objs[o].z.clone(), t::real(self.size[o][2] / 2.0))
    }

    pub(super) fn floor(&self, w: &World, o: usize) -> R {
        t::add([
            self.bottom(w, o),
            t::real(self.size[o][2] - self.interior[o][2]),
        ])
    }

    pub(super) fn initial(&self) -> World {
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
    pub(super) fn within(&self, ax: &R, ay: &R, bx: &R, by: &R, hx: f64, hy: f64) -> B {
        if self.apart_decides((ax, ay), (bx, by), [hx, hy], false) {
            return t::ff();
        }
        t::and([
            t::abs_below(t::sub(ax.clone(), bx.clone()), t::real(hx), false),
            t::abs_below(t::sub(ay.clone(), by.clone()), t::real(hy), false),
        ])
    }

    /// Footprints of `a` (centred at `ax, ay`) and `b` overlap: strictly, so
    /// boxes that touch do not (the stdlib's `on_top_of` uses the same test).
    pub(super) fn overlap(&self, ax: &R, ay: &R, a: usize, w: &World, b: usize) -> B {
        let (hx, hy) = (
            (self.size[a][0] + self.size[b][0]) / 2.0,
            (self.size[a][1] + self.size[b][1]) / 2.0,
        );
        if self.apart_decides((ax, ay), (&w.objs[b].x, &w.objs[b].y), [hx, hy], true) {
            return t::ff();
        }
        t::and([
            t::abs_below(t::sub(ax.clone(), w.objs[b].x.clone()), t::real(hx), true),
            t::abs_below(t::sub(ay.clone(), w.objs[b].y.clone()), t::real(hy), true),
        ])
    }

    // ---------------------------------------------------------- formulas

    /// A truth-valued formula encoded in world `w`, with `env` binding its
    /// variables: one arm per form of formula (a connective whose left side
    /// decides it is not encoded further).
    pub(super) fn enc_b(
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
            // A connective whose left side decides it (`false and …`,
            // `true or …`, `false implies …`) is that value: its right side
            // is not encoded (most relations between two objects fail on
            // their first conjunct).
            Expr::Binary { op, lhs, rhs, .. } => match op {
                BinOp::And => match self.enc_b(w, lhs, env, depth)? {
                    l if l.constant() == Some(false) => l,
                    l => t::and([l, self.enc_b(w, rhs, env, depth)?]),
                },
                BinOp::Or => match self.enc_b(w, lhs, env, depth)? {
                    l if l.constant() == Some(true) => l,
                    l => t::or([l, self.enc_b(w, rhs, env, depth)?]),
                },
                BinOp::Implies => match self.enc_b(w, lhs, env, depth)? {
                    l if l.constant() == Some(false) => t::tt(),
                    l => t::implies(l, self.enc_b(w, rhs, env, depth)?),
                },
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
                BinOp::Lt | BinOp::Le => {
                    let strict = *op == BinOp::Lt;
                    match self.abs_of(w, lhs, env)? {
                        Some(x) => t::abs_below(x, self.enc_r(w, rhs, env)?, strict),
                        None => {
                            let (a, c) = (self.enc_r(w, lhs, env)?, self.enc_r(w, rhs, env)?);
                            if strict {
                                t::lt(a, c)
                            } else {
                                t::le(a, c)
                            }
                        }
                    }
                }
                BinOp::Gt | BinOp::Ge => {
                    let strict = *op == BinOp::Gt;
                    let a = self.enc_r(w, lhs, env)?;
                    match self.abs_of(w, rhs, env)? {
                        Some(x) => t::abs_below(x, a, strict),
                        None if strict => t::gt(a, self.enc_r(w, rhs, env)?),
                        None => t::ge(a, self.enc_r(w, rhs, env)?),
                    }
                }
                _ => return Err(format!("`{}` is not a truth value", op.symbol())),
            },
            Expr::Quant {
                quantifier,
                vars,
                body,
                ..
            } => self.enc_quant(w, *quantifier, vars, body, env, depth)?,
            Expr::Call { callee, args, .. } => {
                self.enc_call_b(w, &callee.name, args, env, depth)?
            }
            other => return Err(format!("cannot use `{other:?}` as a truth value")),
        })
    }

    /// A quantified formula, grounded over the objects (of the variable's
    /// kind, if given), one instance at a time up to the first that
    /// decides the whole (`false` for all, `true` for some).
    fn enc_quant(
        &self,
        w: &World,
        quantifier: Quantifier,
        vars: &[grasp_compiler::syntax::ast::Param],
        body: &Expr,
        env: &BTreeMap<String, Bound>,
        depth: usize,
    ) -> Result<B, String> {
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
        // Grounded one object at a time, up to the first instance
        // that decides the whole (`false` for all, `true` for some).
        let decides = matches!(quantifier, Quantifier::Exists);
        let mut parts = Vec::with_capacity(envs.len());
        for e in &envs {
            let part = self.enc_b(w, body, e, depth)?;
            if part.constant() == Some(decides) {
                return Ok(part);
            }
            parts.push(part);
        }
        Ok(match quantifier {
            Quantifier::Forall => t::and(parts),
            Quantifier::Exists => t::or(parts),
        })
    }

    /// The encoded argument of `e` when `e` calls the built-in `abs` (as
    /// [`Ctx::enc_r`] reads it), so that `abs(e) < c` is built as
    /// [`t::abs_below`]; `None` for any other expression.
    fn abs_of(
        &self,
        w: &World,
        e: &Expr,
        env: &BTreeMap<String, Bound>,
    ) -> Result<Option<R>, String> {
        match e {
            Expr::Call { callee, args, .. } if callee.name == "abs" => match args.first() {
                Some(arg) => self.enc_r(w, arg, env).map(Some),
                None => Ok(None),
            },
            _ => Ok(None),
        }
    }

    pub(super) fn obj_of(&self, e: &Expr, env: &BTreeMap<String, Bound>) -> Option<usize> {
        match e {
            Expr::Var(v) => match env.get(&v.name) {
                Some(Bound::Obj(o)) => Some(*o),
                _ => None,
            },
            _ => None,
        }
    }

    pub(super) fn arg_obj(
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
    pub(super) fn relation(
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

    pub(super) fn enc_call_b(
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

    pub(super) fn enc_r(
        &self,
        w: &World,
        e: &Expr,
        env: &BTreeMap<String, Bound>,
    ) -> Result<R, String> {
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

    pub(super) fn getpos(&self, w: &World, o: usize, rel: Option<&str>) -> Result<[R; 3], String> {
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
            // An object that cannot be held leaves the point as it is.
            if w.objs[h].held.constant() == Some(false) {
                continue;
            }
            env.insert(subject.to_string(), Bound::Obj(h));
            let ph = point(&env)?;
            let cond = w.objs[h].held.clone();
            acc = [0, 1, 2].map(|i| t::ite_r(cond.clone(), ph[i].clone(), acc[i].clone()));
        }
        Ok(acc)
    }

    pub(super) fn moveto(&self, w: &mut World, p: [R; 3]) {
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

    pub(super) fn any_held(&self, w: &World) -> B {
        t::or(w.objs.iter().map(|o| o.held.clone()))
    }

    /// Candidates under the end-effector, and which of them is topmost.
    pub(super) fn topmost(
        &self,
        w: &World,
        ee: &[R; 3],
        only: impl Fn(usize) -> bool,
    ) -> (Vec<B>, Vec<B>) {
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
        // Only candidates can be the topmost or beat one.
        let out = |o: usize| cand[o].constant() == Some(false);
        let tops: Vec<Option<R>> = (0..self.n())
            .map(|o| (!out(o)).then(|| self.top(w, o)))
            .collect();
        let is_top: Vec<B> = (0..self.n())
            .map(|o| {
                let Some(top_o) = &tops[o] else {
                    return t::ff();
                };
                let mut parts = vec![cand[o].clone()];
                for q in 0..self.n() {
                    let Some(top_q) = &tops[q] else {
                        continue;
                    };
                    if q == o {
                        continue;
                    }
                    // q beats o if higher, or as high and earlier.
                    let beats = if q < o {
                        t::ge(top_q.clone(), top_o.clone())
                    } else {
                        t::gt(top_q.clone(), top_o.clone())
                    };
                    parts.push(t::implies(cand[q].clone(), t::not(beats)));
                }
                t::and(parts)
            })
            .collect();
        (cand, is_top)
    }

    pub(super) fn enclosed(&self, w: &World, o: usize) -> B {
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

    pub(super) fn pick(&self, run: &mut Run, span: Span) {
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

    /// `place()`: each object that may be held lands at the end-effector,
    /// on the highest surface under it (a container's floor when it fits
    /// inside); the failures of landing on what carries nothing or in what
    /// is closed, and which object each one landed on.
    pub(super) fn place(&self, run: &mut Run, span: Span) {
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
            let surfaces = self.surfaces_under(&w, &ee, h);
            let (in_bin, support) = support_of(&surfaces);
            // The object giving the support: overlapping, at the support
            // height, and no earlier one also there.
            let mut earlier: Vec<B> = Vec::new();
            for Surface {
                object: o,
                overlap,
                fits,
                height: s,
            } in &surfaces
            {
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

    /// What `h`, released at `ee`, may land on: each object it may overlap
    /// there, with whether it does, whether `h` fits inside it (a
    /// container), and the height of the surface it would rest on.
    fn surfaces_under(&self, w: &World, ee: &[R; 3], h: usize) -> Vec<Surface> {
        let mut surfaces = Vec::new();
        for o in 0..self.n() {
            if o == h {
                continue;
            }
            // A held object is under nothing placed.
            if w.objs[o].held.constant() == Some(true) {
                continue;
            }
            let overlap = t::and([
                t::not(w.objs[o].held.clone()),
                self.overlap(&ee[0], &ee[1], h, w, o),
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
            let height = t::ite_r(fits.clone(), self.floor(w, o), self.top(w, o));
            surfaces.push(Surface {
                object: o,
                overlap,
                fits,
                height,
            });
        }
        surfaces
    }

    pub(super) fn open_close(&self, run: &mut Run, span: Span, open: bool) {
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
    pub(super) fn follow_end(&self, f: FeatureId) -> Option<[R; 3]> {
        let last = self.p.feature(f)?.path.last()?;
        Some([
            t::real(last[0]),
            t::real(last[1]),
            t::real(arm::FOLLOW_HEIGHT),
        ])
    }

    /// `follow(f)`: the camera end-effector carries nothing.
    pub(super) fn follow(&self, run: &mut Run, f: FeatureId, span: Span) {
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
    pub(super) fn apply(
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
    pub(super) fn put(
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
    pub(super) fn declared_primitive(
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

    pub(super) fn run_ops(&self, start: &World, ops: &[Op]) -> Result<Run, String> {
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
    pub(super) fn ideal(&self, w: &World, step: &PlanStep) -> Result<World, String> {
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

/// Of the surfaces an object may land on (`surfaces_under`): whether it lands
/// inside a container (where it may pile on anything already in it, a bin of
/// vegetables, stackable or not), and the height it rests on (the highest
/// surface it overlaps, the table's 0 when none).
fn support_of(surfaces: &[Surface]) -> (B, R) {
    let in_bin = t::or(
        surfaces
            .iter()
            .map(|s| t::and([s.overlap.clone(), s.fits.clone()])),
    );
    let mut support = t::real(0.0);
    for s in surfaces {
        support = t::max(
            support,
            t::ite_r(s.overlap.clone(), s.height.clone(), t::real(0.0)),
        );
    }
    (in_bin, support)
}

/// An object a released object may land on ([`Ctx::surfaces_under`]).
struct Surface {
    /// The object under it.
    object: usize,
    /// Whether the released object overlaps it there.
    overlap: B,
    /// Whether it fits inside it (a container).
    fits: B,
    /// The height of the surface it would rest on: the container's floor
    /// when it fits, else the object's top.
    height: R,
}
