//! Type and arity checking of everything in a file — declarations' formulas,
//! the scene, the plan, the code and the demos — and lowering to the core IR.
//!
//! The checker keeps going after an error: an unknown kind still gives an
//! object (so later uses of it do not cascade into "unknown object"), an
//! ill-typed argument is reported and skipped.

use crate::codes::Code;
use crate::diagnostic::{did_you_mean, plural, Diagnostic};
use crate::ir::{self, Arg, CallArg, FeatureId, ObjectId, Op, Reg};
use crate::resolve::{ActionSpace, Env, EnvBuilder, KindInfo, Module, ParamInfo, Ty, INTRINSICS};
use crate::source::Span;
use crate::syntax::ast::{self, name_key, BinOp, CodeExpr, Expr, Item, Stmt, UnOp, Value};
use std::collections::{BTreeMap, BTreeSet};

/// Options of the checker.
#[derive(Debug, Clone, Copy, Default)]
pub struct CheckOptions {
    /// Whether the file had syntax errors: plan/code alignment is then not
    /// reported, since a missing step is most likely one that did not parse.
    pub had_syntax_errors: bool,
    /// Predicates outside the declared vocabulary are errors in demos.
    pub strict: bool,
    /// Check the stdlib's declarations too, not only the file's.
    pub check_stdlib: bool,
}

/// Checks a file's items against an environment, collecting diagnostics, and
/// lowers them to the core IR ([`check_items`] runs it).
pub struct Checker<'e> {
    env: &'e Env,
    strict: bool,
    /// The file had syntax or import errors: what did not parse is missing,
    /// so gaps in numbering and unused variables are not findings.
    incomplete: bool,
    /// What the checks have found so far.
    pub diagnostics: Vec<Diagnostic>,
}

/// What a code variable holds.
#[derive(Debug, Clone)]
enum Val {
    Pos(Reg),
    Object(ObjectId),
    Relation(String),
    Feature(FeatureId),
    Number(f64),
}

impl Val {
    fn ty(&self) -> Ty {
        match self {
            Val::Pos(_) => Ty::Pos,
            Val::Object(_) => Ty::Object(None),
            Val::Relation(_) => Ty::Relation,
            Val::Feature(_) => Ty::Feature,
            Val::Number(_) => Ty::Number,
        }
    }
}

struct Var {
    val: Val,
    span: Span,
    used: bool,
}

fn arg_list(params: &[ParamInfo]) -> String {
    let parts: Vec<String> = params.iter().map(|p| p.ty.describe()).collect();
    match parts.as_slice() {
        [] => "no arguments".into(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {}", init.join(", "), last),
    }
}

/// The help of an unknown name: the close match `suggestion` when there is
/// one, else `when_none` when there are no candidates at all, else the
/// candidates, each quoted, after `intro`.
fn candidates_help(
    suggestion: Option<String>,
    cands: &[&str],
    when_none: Option<&str>,
    intro: &str,
) -> String {
    match (suggestion, when_none) {
        (Some(h), _) => h,
        (None, Some(none)) if cands.is_empty() => none.to_string(),
        (None, _) => format!(
            "{intro} {}",
            cands
                .iter()
                .map(|c| format!("`{c}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

impl<'e> Checker<'e> {
    /// A checker for `env`, not strict, for a file without syntax errors.
    pub fn new(env: &'e Env) -> Checker<'e> {
        Checker {
            env,
            strict: false,
            incomplete: false,
            diagnostics: Vec::new(),
        }
    }

    fn push(&mut self, d: Diagnostic) {
        self.diagnostics.push(d);
    }

    // ============================================================ declarations

    /// Check every formula of the environment: relations, actions,
    /// primitives, predicate definitions and axioms.
    /// `all`: the stdlib's declarations too (they are checked once, by a
    /// test, not on every compilation).
    pub fn check_declarations(&mut self, all: bool) {
        let env = self.env;
        let mine = |m: Module| all || m == Module::User;
        let params_ok = |c: &mut Checker<'_>, ps: &[ParamInfo]| {
            for p in ps {
                if let Ty::Object(Some(k)) = &p.ty {
                    if !env.kinds.contains_key(k) {
                        let mut d = Diagnostic::new(
                            Code::UnknownKind,
                            p.span,
                            format!("unknown type `{k}`"),
                        )
                        .with_label("not a type or kind");
                        let mut cands: Vec<&str> = env.kinds.keys().map(String::as_str).collect();
                        cands.extend(["object", "pos", "relation", "feature", "number", "bool"]);
                        if let Some(h) = did_you_mean(k, cands) {
                            d = d.with_help(h);
                        }
                        c.push(d);
                    }
                }
            }
        };
        for r in env.relations.values().filter(|r| mine(r.module)) {
            params_ok(self, &r.params);
            let scope = scope_of(&r.params);
            if let Some(t) = &r.target {
                match t {
                    Expr::Tuple(parts, _) if parts.len() == 3 => {
                        for p in parts {
                            self.expect(p, &scope, &Ty::Number);
                        }
                    }
                    other => self.push(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            other.span(),
                            "a relation's `target:` is a point `(x, y, z)`",
                        )
                        .with_label("expected three numbers in parentheses"),
                    ),
                }
            }
            if let Some(h) = &r.holds {
                self.expect(h, &scope, &Ty::Bool);
            }
            for e in &r.requires {
                self.expect(e, &scope, &Ty::Bool);
            }
        }
        for a in env.actions.iter().filter(|a| mine(a.module)) {
            params_ok(self, &a.params);
            let scope = scope_of(&a.params);
            for e in a.pre.iter().chain(&a.effect) {
                self.expect(e, &scope, &Ty::Bool);
            }
        }
        for p in env.primitives.values().filter(|p| mine(p.module)) {
            params_ok(self, &p.params);
            let scope = scope_of(&p.params);
            for e in p.pre.iter().chain(&p.effect) {
                self.expect(e, &scope, &Ty::Bool);
            }
        }
        for p in env.predicates.values().filter(|p| mine(p.module)) {
            params_ok(self, &p.params);
            if let Some(d) = &p.definition {
                self.expect(d, &scope_of(&p.params), &Ty::Bool);
            }
        }
        for a in env.axioms.iter().filter(|a| mine(a.module)) {
            params_ok(self, &a.params);
            self.expect(&a.body, &scope_of(&a.params), &Ty::Bool);
        }
    }

    fn expect(&mut self, e: &Expr, scope: &BTreeMap<String, Ty>, want: &Ty) {
        if let Some(got) = self.expr(e, scope) {
            if !compatible(&got, want) {
                self.push(
                    Diagnostic::new(
                        Code::TypeMismatch,
                        e.span(),
                        format!("expected {}, found {}", want.describe(), got.describe()),
                    )
                    .with_label(format!("this is {}", got.describe())),
                );
            }
        }
    }

    /// The type of a formula, or None after reporting an error in it.
    fn expr(&mut self, e: &Expr, scope: &BTreeMap<String, Ty>) -> Option<Ty> {
        match e {
            Expr::Number(_) => Some(Ty::Number),
            Expr::Bool(..) => Some(Ty::Bool),
            Expr::Str(n) => {
                self.push(
                    Diagnostic::new(
                        Code::TypeMismatch,
                        n.span,
                        "strings have no meaning in a formula",
                    )
                    .with_label("a string")
                    .with_help("formulas speak of their parameters: write the parameter's name"),
                );
                None
            }
            Expr::Var(v) => match scope.get(&v.name) {
                Some(t) => Some(t.clone()),
                None if self.env.relation(&v.name).is_some() => Some(Ty::Relation),
                None => {
                    let mut d = Diagnostic::new(
                        Code::UnknownName,
                        v.span,
                        format!("unknown name `{}`", v.name),
                    )
                    .with_label("not a parameter or bound variable");
                    if let Some(h) = did_you_mean(&v.name, scope.keys().map(String::as_str)) {
                        d = d.with_help(h);
                    }
                    self.push(d);
                    None
                }
            },
            Expr::Tuple(_, span) => {
                self.push(
                    Diagnostic::new(
                        Code::TypeMismatch,
                        *span,
                        "a point `(x, y, z)` is only allowed as a relation's `target:`",
                    )
                    .with_label("a point"),
                );
                None
            }
            Expr::Unary { op, operand, .. } => {
                let want = if *op == UnOp::Not {
                    Ty::Bool
                } else {
                    Ty::Number
                };
                self.expect(operand, scope, &want);
                Some(want)
            }
            Expr::Binary { op, lhs, rhs, span } => {
                if op.is_logical() {
                    self.expect(lhs, scope, &Ty::Bool);
                    self.expect(rhs, scope, &Ty::Bool);
                    return Some(Ty::Bool);
                }
                let l = self.expr(lhs, scope);
                let r = self.expr(rhs, scope);
                let (Some(l), Some(r)) = (l, r) else {
                    return Some(if op.is_comparison() {
                        Ty::Bool
                    } else {
                        Ty::Number
                    });
                };
                let objects = matches!(l, Ty::Object(_)) && matches!(r, Ty::Object(_));
                let numbers = l == Ty::Number && r == Ty::Number;
                let ok = match op {
                    BinOp::Eq | BinOp::Ne => objects || numbers || (l == Ty::Bool && r == Ty::Bool),
                    _ => numbers,
                };
                if !ok {
                    self.push(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            *span,
                            format!(
                                "`{}` cannot compare {} with {}",
                                op.symbol(),
                                l.describe(),
                                r.describe()
                            ),
                        )
                        .with_secondary(lhs.span(), l.describe())
                        .with_secondary(rhs.span(), r.describe()),
                    );
                }
                Some(if op.is_comparison() {
                    Ty::Bool
                } else {
                    Ty::Number
                })
            }
            Expr::Quant { vars, body, .. } => {
                let mut inner = scope.clone();
                for v in vars {
                    let ty = match v.ty.as_ref().map(|t| t.name.as_str()) {
                        None | Some("object") => Ty::Object(None),
                        Some(k) if self.env.kinds.contains_key(k) => {
                            Ty::Object(Some(k.to_string()))
                        }
                        Some(k) => {
                            self.push(
                                Diagnostic::new(
                                    Code::UnknownKind,
                                    v.span,
                                    format!("quantifiers range over objects; `{k}` is not a kind"),
                                )
                                .with_label("not a kind"),
                            );
                            Ty::Object(None)
                        }
                    };
                    inner.insert(v.name.name.clone(), ty);
                }
                self.expect(body, &inner, &Ty::Bool);
                Some(Ty::Bool)
            }
            Expr::Call { callee, args, span } => self.call(callee, args, *span, scope),
        }
    }

    fn call(
        &mut self,
        callee: &ast::Ident,
        args: &[Expr],
        span: Span,
        scope: &BTreeMap<String, Ty>,
    ) -> Option<Ty> {
        let name = callee.name.as_str();
        let env = self.env;
        // (parameter types, result)
        let sig: Option<(Vec<Ty>, Ty)> = if let Some(t) = scope.get(name) {
            if *t == Ty::Relation {
                Some((vec![Ty::Object(None), Ty::Object(None)], Ty::Bool))
            } else {
                self.push(
                    Diagnostic::new(
                        Code::TypeMismatch,
                        callee.span,
                        format!("`{name}` is {}, not a predicate", t.describe()),
                    )
                    .with_label("called here"),
                );
                return None;
            }
        } else if let Some((_, ps, r)) = INTRINSICS.iter().find(|(n, _, _)| *n == name) {
            Some((ps.to_vec(), r.clone()))
        } else if let Some(p) = env.predicates.get(name) {
            Some((p.params.iter().map(|p| p.ty.clone()).collect(), Ty::Bool))
        } else if env.relation(name).is_some() {
            Some((vec![Ty::Object(None), Ty::Object(None)], Ty::Bool))
        } else if env.is_flag(name) {
            Some((vec![Ty::Object(None)], Ty::Bool))
        } else {
            None
        };
        let Some((params, ret)) = sig else {
            let mut cands: Vec<&str> = env.predicates.keys().map(String::as_str).collect();
            cands.extend(env.relation_names.keys().map(String::as_str));
            cands.extend(env.flags());
            cands.extend(INTRINSICS.iter().map(|(n, _, _)| *n));
            let mut d = Diagnostic::new(
                Code::UnknownPredicate,
                callee.span,
                format!("unknown predicate or function `{name}`"),
            )
            .with_label("not declared");
            d = match did_you_mean(name, cands) {
                Some(h) => d.with_help(h),
                None => d.with_help(format!("declare it: `predicate {name}(…)`")),
            };
            self.push(d);
            for a in args {
                let _ = self.expr(a, scope);
            }
            return None;
        };
        if params.len() != args.len() {
            self.push(
                Diagnostic::new(
                    Code::Arity,
                    span,
                    format!(
                        "`{name}` takes {}, but {} given",
                        plural(params.len(), "argument"),
                        args.len()
                    ),
                )
                .with_label(format!("{} given", args.len())),
            );
        }
        for (a, p) in args.iter().zip(&params) {
            self.expect(a, scope, p);
        }
        Some(ret)
    }

    // ============================================================ scene

    fn scene(&mut self, scenes: &[&ast::Scene], out: &mut ir::Program) {
        let mut seen: BTreeMap<String, Span> = BTreeMap::new();
        if let [_, second, ..] = scenes {
            self.push(
                Diagnostic::new(Code::Duplicate, second.span, "a program has one scene")
                    .with_secondary(
                        scenes.first().map_or(second.span, |s| s.span),
                        "the first scene",
                    )
                    .with_help("merge the objects into one `scene { … }`"),
            );
        }
        let Some(scene) = scenes.first() else { return };
        out.name = scene.name.as_ref().map(|n| n.value.clone());
        for e in &scene.entries {
            match e {
                ast::SceneEntry::Frame(f) => {
                    if f.name != "robot" {
                        self.push(
                            Diagnostic::new(
                                Code::BadAttribute,
                                f.span,
                                format!("unknown frame `{}`", f.name),
                            )
                            .with_help(
                                "grasp scenes are given in the robot's base frame: `frame robot`",
                            ),
                        );
                    }
                }
                ast::SceneEntry::Workspace { min, max, span } => {
                    let lo = [min[0].value, min[1].value, min[2].value];
                    let hi = [max[0].value, max[1].value, max[2].value];
                    // Each corner is a length on a table (an error said
                    // where, if not).
                    let in_range = self.within_metres(min, "the workspace")
                        && self.within_metres(max, "the workspace");
                    if !in_range {
                        // Already reported.
                    } else if lo.iter().zip(&hi).any(|(a, b)| a >= b) {
                        self.push(
                            Diagnostic::new(Code::BadAttribute, *span, "the workspace is empty")
                                .with_help("`from` is the lower corner and `to` the upper corner: every coordinate of `from` is smaller"),
                        );
                    } else {
                        out.workspace = Some((lo, hi));
                    }
                }
                ast::SceneEntry::Object(o) => {
                    let Some(key) = self.claim(
                        &mut seen,
                        &o.name,
                        "an object needs a name",
                        format!("object `{}` is declared twice", o.name.value),
                        "object names are compared with spaces and underscores alike; rename one of them",
                    ) else {
                        continue;
                    };
                    let obj = self.object(o, key);
                    out.objects.push(obj);
                }
                ast::SceneEntry::Feature(f) => {
                    let Some(key) = self.claim(
                        &mut seen,
                        &f.name,
                        "a feature needs a name",
                        format!("`{}` is declared twice", f.name.value),
                        "objects and features share one namespace, with spaces and underscores alike; rename one of them",
                    ) else {
                        continue;
                    };
                    if let Some(feature) = self.feature(f, key) {
                        out.features.push(feature);
                    }
                }
            }
        }
    }

    /// The key of a scene entry's name, recorded in `seen`; `None`, with a
    /// diagnostic, when the name is empty or already taken.
    fn claim(
        &mut self,
        seen: &mut BTreeMap<String, Span>,
        name: &ast::Name,
        empty: &str,
        twice: String,
        help: &str,
    ) -> Option<String> {
        let key = name.key();
        if key.is_empty() {
            self.push(
                Diagnostic::new(Code::UnknownName, name.span, empty).with_label("empty name"),
            );
            return None;
        }
        if let Some(first) = seen.get(&key) {
            self.push(
                Diagnostic::new(Code::Duplicate, name.span, twice)
                    .with_label("declared again here")
                    .with_secondary(*first, "first declared here")
                    .with_help(help),
            );
            return None;
        }
        seen.insert(key.clone(), name.span);
        Some(key)
    }

    fn object(&mut self, o: &ast::ObjectDecl, key: String) -> ir::Object {
        let env = self.env;
        let kind_ok = env.kinds.contains_key(&o.kind.name);
        if !kind_ok {
            let mut d = Diagnostic::new(
                Code::UnknownKind,
                o.kind.span,
                format!("unknown kind `{}`", o.kind.name),
            )
            .with_label("not a declared kind");
            d = match did_you_mean(&o.kind.name, env.kinds.keys().map(String::as_str)) {
                Some(h) => d.with_help(h),
                None if env.kinds.is_empty() => d.with_help("add `use std::tabletop` for the standard kinds, or declare it: `kind name { size: (x, y, z) }`"),
                None => d.with_help(format!("declare it: `kind {} {{ size: (x, y, z) }}`", o.kind.name)),
            };
            self.push(d);
        }
        let chain = env.kind_chain(&o.kind.name);
        let mut obj = ir::Object {
            name: o.name.value.clone(),
            key,
            kind: o.kind.name.clone(),
            kinds: chain.iter().map(|k| k.name.clone()).collect(),
            size: chain.iter().find_map(|k| k.size).unwrap_or([0.05; 3]),
            interior: chain.iter().find_map(|k| k.interior),
            mass: chain.iter().find_map(|k| k.mass).unwrap_or(0.1),
            flags: chain.iter().flat_map(|k| k.flags.iter().cloned()).collect(),
            color: None,
            at: None,
            closed: false,
            state: BTreeSet::new(),
            span: o.name.span,
        };
        let has_size = chain.iter().any(|k| k.size.is_some());
        let mut size_given = false;
        let mut state: Option<Span> = None;
        let mut at_span: Option<Span> = None;
        let mut builder = EnvBuilder::new();
        for a in &o.attrs {
            match (a.name.name.as_str(), &a.value) {
                ("at", Some(v)) => {
                    at_span = Some(v.span());
                    obj.at = builder.vec3(v, "at", false);
                }
                ("size", Some(v)) => {
                    size_given = true;
                    if let Some(s) = builder.vec3(v, "size", true) {
                        obj.size = s;
                    }
                }
                ("interior", Some(v)) => obj.interior = builder.vec3(v, "interior", true),
                ("color", Some(Value::Name(n))) => obj.color = Some(n.value.clone()),
                ("mass", Some(Value::Number(n))) if n.value > 0.0 => obj.mass = n.value,
                (s @ ("open" | "closed"), None) => {
                    if let Some(first) = state {
                        self.push(
                            Diagnostic::new(
                                Code::BadAttribute,
                                a.span,
                                "the open/closed state is given twice",
                            )
                            .with_secondary(first, "first given here"),
                        );
                    } else if kind_ok && !obj.flags.contains("openable") {
                        self.push(
                            Diagnostic::new(
                                Code::BadAttribute,
                                a.span,
                                format!("`{}` cannot be `{s}`", o.name.value),
                            )
                            .with_label(format!("a `{}` is not openable", o.kind.name)),
                        );
                    }
                    state = Some(a.span);
                    obj.closed = s == "closed";
                }
                (flag, None) if env.is_flag(flag) => {
                    obj.flags.insert(flag.to_string());
                }
                // A unary state predicate true of the object at the start.
                (fact, None)
                    if crate::ir::effects::is_state_predicate(env, fact)
                        && env
                            .predicates
                            .get(fact)
                            .is_some_and(|p| p.params.len() == 1) =>
                {
                    obj.state.insert(fact.to_string());
                }
                (name @ ("at" | "size" | "interior" | "color" | "mass"), _) => {
                    let span = a.value.as_ref().map_or(a.span, Value::span);
                    let form = match name {
                        "color" => "a name such as `red`",
                        "mass" => "a positive number (kg)",
                        _ => "three numbers `(x, y, z)`",
                    };
                    self.push(
                        Diagnostic::new(Code::BadAttribute, span, format!("`{name}` takes {form}"))
                            .with_label("this value"),
                    );
                }
                (other, _) => {
                    let known = ["at", "size", "interior", "color", "mass", "open", "closed"];
                    let mut cands: Vec<&str> = known.to_vec();
                    cands.extend(env.flags());
                    cands.extend(
                        env.predicates
                            .values()
                            .filter(|p| {
                                p.params.len() == 1
                                    && crate::ir::effects::is_state_predicate(env, &p.name)
                            })
                            .map(|p| p.name.as_str()),
                    );
                    let mut d = Diagnostic::new(
                        Code::BadAttribute,
                        a.name.span,
                        format!("objects have no attribute `{other}`"),
                    )
                    .with_label("unknown attribute");
                    d = match did_you_mean(other, cands) {
                        Some(h) => d.with_help(h),
                        None => d.with_help("object attributes are `at`, `size`, `color`, `mass`, `open`, `closed`, the flags of kinds and the state predicates true at the start"),
                    };
                    self.push(d);
                }
            }
        }
        self.diagnostics.extend(builder.diagnostics);
        if kind_ok && !has_size && !size_given {
            self.push(
                Diagnostic::new(
                    Code::BadAttribute,
                    o.name.span,
                    format!("object `{}` has no size", o.name.value),
                )
                .with_label(format!("kind `{}` declares none", o.kind.name))
                .with_help("give the object `size: (x, y, z)` or its kind one"),
            );
        }
        if let Some(inner) = obj.interior {
            if inner.iter().zip(obj.size).any(|(i, s)| *i > s) {
                self.push(
                    Diagnostic::new(
                        Code::BadAttribute,
                        o.name.span,
                        format!(
                            "the interior of `{}` is larger than the object",
                            o.name.value
                        ),
                    )
                    .with_label(format!(
                        "interior ({:.3}, {:.3}, {:.3}) in a size of ({:.3}, {:.3}, {:.3})",
                        inner[0], inner[1], inner[2], obj.size[0], obj.size[1], obj.size[2]
                    ))
                    .with_help("a container's `interior` fits inside its `size` in every axis"),
                );
            }
        }
        if obj.flags.contains("openable") && state.is_none() {
            obj.closed = true;
        }
        self.world_pose(&chain, &mut obj, at_span);
        obj
    }

    /// The kind's conventions for `at` (`origin: bottom`) and the poses the
    /// world fixes (`fixed_at`, `fixed_z`): `obj.at` becomes the centre of
    /// the bounding box, as everywhere after the checker.
    fn world_pose(&mut self, chain: &[&KindInfo], obj: &mut ir::Object, at_span: Option<Span>) {
        let fixed_at = chain.iter().find_map(|k| k.fixed_at);
        let fixed_z = chain.iter().find_map(|k| k.fixed_z);
        let bottom = chain.iter().find_map(|k| k.origin_bottom).unwrap_or(false);
        let p3 = |p: [f64; 3]| format!("({}, {}, {})", p[0], p[1], p[2]);
        let mut overridden = None;
        // LongVIL's spawner writes z = 0.03 for every object, the loader
        // then pins a box to the table and a drawer to its pose: a written
        // height up to that drop is the convention, not a contradiction.
        const SPAWN_DROP: f64 = 0.03 + 1e-9;
        if let Some(f) = fixed_at {
            if obj.at.is_some_and(|a| {
                (a[0] - f[0]).abs() > 1e-9
                    || (a[1] - f[1]).abs() > 1e-9
                    || (a[2] - f[2]).abs() > SPAWN_DROP
            }) {
                overridden = Some(format!(
                    "this world puts every `{}` at {}: the position written here is not used",
                    obj.kind,
                    p3(f)
                ));
            }
            obj.at = Some(f);
        } else if let (Some(z), Some(at)) = (fixed_z, obj.at.as_mut()) {
            if (at[2] - z).abs() > SPAWN_DROP {
                overridden = Some(format!(
                    "this world puts every `{}` at z = {z}: z = {} is read as {z}",
                    obj.kind, at[2]
                ));
            }
            at[2] = z;
        }
        if let (Some(message), Some(span)) = (overridden, at_span) {
            self.push(
                Diagnostic::new(Code::PositionSet, span, message)
                    .with_label("position set by the world")
                    .with_help(
                        "the kind's `fixed_at` or `fixed_z` says where the world's loader puts it",
                    ),
            );
        }
        if bottom {
            if let Some(at) = obj.at.as_mut() {
                at[2] += obj.size[2] / 2.0;
            }
        }
    }

    /// A feature of the scene, or None after reporting what is wrong with
    /// it: it takes `color: name` and `path: [(x, y, z), (x, y, z), …]`
    /// (two or more points), nothing else.
    fn feature(&mut self, f: &ast::FeatureDecl, key: String) -> Option<ir::Feature> {
        let mut color = None;
        let mut path: Option<(Vec<[f64; 3]>, Vec<Span>)> = None;
        let mut path_span: Option<Span> = None;
        let mut ok = true;
        for a in &f.attrs {
            match (a.name.name.as_str(), &a.value) {
                ("color", Some(Value::Name(n))) => color = Some(n.value.clone()),
                ("path", Some(v)) => {
                    if let Some(first) = path_span {
                        self.push(
                            Diagnostic::new(Code::BadAttribute, a.span, "the path is given twice")
                                .with_label("given again here")
                                .with_secondary(first, "first given here"),
                        );
                        ok = false;
                        continue;
                    }
                    path_span = Some(a.span);
                    path = self.feature_path(v);
                    ok &= path.is_some();
                }
                (name @ ("color" | "path"), _) => {
                    let span = a.value.as_ref().map_or(a.span, Value::span);
                    let form = if name == "color" {
                        "a name such as `red`"
                    } else {
                        "a list of points `[(x, y, z), (x, y, z)]`"
                    };
                    self.push(
                        Diagnostic::new(Code::BadAttribute, span, format!("`{name}` takes {form}"))
                            .with_label("this value"),
                    );
                    ok = false;
                }
                (other, _) => {
                    let mut d = Diagnostic::new(
                        Code::BadAttribute,
                        a.name.span,
                        format!("features have no attribute `{other}`"),
                    )
                    .with_label("unknown attribute");
                    d = match did_you_mean(other, ["color", "path"]) {
                        Some(h) => d.with_help(h),
                        None => d.with_help(
                            "a feature is a polyline, not an object: it takes `color` and `path`",
                        ),
                    };
                    self.push(d);
                    ok = false;
                }
            }
        }
        if path_span.is_none() {
            self.push(
                Diagnostic::new(
                    Code::BadAttribute,
                    f.name.span,
                    format!("feature `{}` has no path", f.name.value),
                )
                .with_label("no `path`")
                .with_help(
                    "give it its points from start to end: `path: [(0.4, 0.1, 0), (0.5, 0.1, 0)]`",
                ),
            );
            ok = false;
        }
        let (path, point_spans) = path?;
        ok.then(|| ir::Feature {
            name: f.name.value.clone(),
            key,
            color,
            path,
            span: f.name.span,
            point_spans,
        })
    }

    /// The points of a feature's `path:`: a list of two or more 3-vectors.
    /// Whether every number is a length on a table (finite, at most
    /// [`MAX_METRES`](crate::resolve::MAX_METRES)); an error at the first
    /// that is not.
    fn within_metres(&mut self, ns: &[ast::Number], what: &str) -> bool {
        match crate::resolve::beyond_metres(ns, what) {
            None => true,
            Some(d) => {
                self.push(d);
                false
            }
        }
    }

    fn feature_path(&mut self, v: &Value) -> Option<(Vec<[f64; 3]>, Vec<Span>)> {
        let Value::List(items, span) = v else {
            self.push(
                Diagnostic::new(Code::BadAttribute, v.span(), "`path` takes a list of points")
                    .with_label("not a list")
                    .with_help("write the points from start to end in brackets: `path: [(0.4, 0.1, 0), (0.5, 0.1, 0)]`"),
            );
            return None;
        };
        let mut points = Vec::new();
        let mut spans = Vec::new();
        let mut ok = true;
        for item in items {
            match item {
                Value::Vector(ns, s) if ns.len() == 3 => {
                    if !self.within_metres(ns, "a point of a path") {
                        ok = false;
                        continue;
                    }
                    points.push([
                        ns.first().map_or(0.0, |n| n.value),
                        ns.get(1).map_or(0.0, |n| n.value),
                        ns.get(2).map_or(0.0, |n| n.value),
                    ]);
                    spans.push(*s);
                }
                other => {
                    self.push(
                        Diagnostic::new(
                            Code::BadAttribute,
                            other.span(),
                            "a point of a path takes three numbers",
                        )
                        .with_label("expected `(x, y, z)`"),
                    );
                    ok = false;
                }
            }
        }
        if ok && points.len() < 2 {
            self.push(
                Diagnostic::new(
                    Code::BadAttribute,
                    *span,
                    format!("a path needs at least two points, found {}", points.len()),
                )
                .with_label("this path")
                .with_help(
                    "the first point is the feature's start marker and the last its end marker",
                ),
            );
            ok = false;
        }
        ok.then_some((points, spans))
    }

    fn find_feature(&self, out: &ir::Program, value: &str) -> Option<FeatureId> {
        let key = name_key(value);
        out.features
            .iter()
            .position(|f| f.key == key)
            .map(FeatureId)
    }

    fn unknown_feature(&mut self, out: &ir::Program, value: &str, span: Span) {
        let mut d = Diagnostic::new(
            Code::UnknownName,
            span,
            format!("unknown feature `{value}`"),
        )
        .with_label("not a feature of the scene");
        let cands: Vec<&str> = out.features.iter().map(|f| f.name.as_str()).collect();
        d = d.with_help(candidates_help(
            did_you_mean(value, cands.iter().copied()),
            &cands,
            Some("declare it in the scene: `feature \"red cord\" { path: [(0.4, 0.1, 0), (0.5, 0.1, 0)] }`"),
            "the scene's features are",
        ));
        self.push(d);
    }

    fn find_object(&self, out: &ir::Program, value: &str) -> Option<ObjectId> {
        let key = name_key(value);
        out.objects.iter().position(|o| o.key == key).map(ObjectId)
    }

    fn unknown_object(&mut self, out: &ir::Program, value: &str, span: Span) {
        let mut d = Diagnostic::new(Code::UnknownName, span, format!("unknown object `{value}`"))
            .with_label("not in the scene");
        let cands: Vec<&str> = out.objects.iter().map(|o| o.name.as_str()).collect();
        let keys: Vec<&str> = out.objects.iter().map(|o| o.key.as_str()).collect();
        d = d.with_help(candidates_help(
            did_you_mean(value, cands.iter().copied())
                .or_else(|| did_you_mean(&name_key(value), keys)),
            &cands,
            Some("declare the objects in a `scene { … }`"),
            "the scene has",
        ));
        self.push(d);
    }

    fn relation_arg(&mut self, value: &str, span: Span) -> Option<String> {
        match self.env.relation_key(value) {
            Some(k) => Some(k.to_string()),
            None => {
                let mut d = Diagnostic::new(
                    Code::UnknownRelation,
                    span,
                    format!("unknown relation `{value}`"),
                )
                .with_label("not a declared relation");
                let names: Vec<&str> = self.env.relation_names.keys().map(String::as_str).collect();
                d = d.with_help(candidates_help(
                    did_you_mean(value, names.iter().copied()),
                    &names,
                    None,
                    "the relations are",
                ));
                self.push(d);
                None
            }
        }
    }

    fn check_kind(&mut self, out: &ir::Program, id: ObjectId, want: &Ty, span: Span) {
        if let (Ty::Object(Some(k)), Some(o)) = (want, out.object(id)) {
            if !self.env.kind_is(&o.kind, k) {
                self.push(
                    Diagnostic::new(
                        Code::TypeMismatch,
                        span,
                        format!("expected an object of kind `{k}`, found `{}`", o.name),
                    )
                    .with_label(format!("a `{}`", o.kind)),
                );
            }
        }
    }

    // ============================================================ plan

    fn numbering(&mut self, numbers: &[(u32, Span)], what: &str) {
        if self.incomplete {
            return;
        }
        let mut expected = 1u32;
        for (n, span) in numbers {
            if *n != expected {
                self.push(
                    Diagnostic::new(
                        Code::StepOrder,
                        *span,
                        format!("{what} {n} is out of order"),
                    )
                    .with_label(format!("expected {what} {expected}"))
                    .with_help(format!(
                        "number the {what}s 1, 2, 3, … without gaps or repeats"
                    )),
                );
            }
            expected = n.saturating_add(1).max(expected.saturating_add(1));
        }
    }

    fn plan(&mut self, plans: &[&ast::Plan], out: &mut ir::Program) {
        if let [first, second, ..] = plans {
            self.push(
                Diagnostic::new(Code::Duplicate, second.span, "a program has one plan")
                    .with_secondary(first.span, "the first plan"),
            );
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
                let mut d = Diagnostic::new(
                    Code::UnknownCallable,
                    s.action.span,
                    format!("unknown action `{}`", s.action.name),
                )
                .with_label("not a plan action");
                let names = self.env.action_names(ActionSpace::Plan);
                d = d.with_help(candidates_help(
                    did_you_mean(&s.action.name, names.iter().copied()),
                    &names,
                    Some("add `use std::tabletop` for `pick`, `place`, `open` and `close`"),
                    "the plan actions are",
                ));
                self.push(d);
                continue;
            };
            if action.params.len() != s.args.len() {
                let example = action
                    .params
                    .iter()
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(" ");
                self.push(
                    Diagnostic::new(
                        Code::Arity,
                        s.span,
                        format!(
                            "`{}` takes {}, but {} given",
                            action.name,
                            plural(action.params.len(), "argument"),
                            s.args.len()
                        ),
                    )
                    .with_label(format!("{} given", s.args.len()))
                    .with_help(format!(
                        "`{}` takes {}: `{} {}`",
                        action.name,
                        arg_list(&action.params),
                        action.name,
                        example
                    )),
                );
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
                    other => self.push(Diagnostic::new(
                        Code::TypeMismatch,
                        a.span,
                        format!(
                            "plan steps name objects, relations and features; `{}` takes {}",
                            action.name,
                            other.describe()
                        ),
                    )),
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

    // ============================================================ code

    fn code(&mut self, codes: &[&ast::Code], out: &mut ir::Program) {
        if let [first, second, ..] = codes {
            self.push(
                Diagnostic::new(Code::Duplicate, second.span, "a program has one code block")
                    .with_secondary(first.span, "the first code block"),
            );
        }
        let Some(code) = codes.first() else { return };
        let nums: Vec<(u32, Span)> = code
            .steps
            .iter()
            .map(|s| (s.number.value, s.number.span))
            .collect();
        self.numbering(&nums, "code step");
        let mut vars: BTreeMap<String, Var> = BTreeMap::new();
        let mut next_reg = 0usize;
        for step in &code.steps {
            let mut ops = Vec::new();
            for stmt in &step.body {
                match stmt {
                    Stmt::Let { name, value, .. } => {
                        if let Some(val) =
                            self.code_value(value, out, &mut vars, &mut ops, &mut next_reg)
                        {
                            if let Some(old) = vars.get(&name.name) {
                                if !old.used {
                                    self.unused(&name.name, old.span);
                                }
                            }
                            vars.insert(
                                name.name.clone(),
                                Var {
                                    val,
                                    span: name.span,
                                    used: false,
                                },
                            );
                        }
                    }
                    Stmt::Expr(e) => match e {
                        CodeExpr::Call { callee, .. } => {
                            let ret = self.code_value(e, out, &mut vars, &mut ops, &mut next_reg);
                            if ret.is_some() {
                                self.push(
                                    Diagnostic::new(
                                        Code::UnusedVariable,
                                        e.span(),
                                        format!("the result of `{}` is not used", callee.name),
                                    )
                                    .with_help("bind it with `let` and use it, or remove the call"),
                                );
                            }
                        }
                        other => self.push(
                            Diagnostic::new(
                                Code::TypeMismatch,
                                other.span(),
                                "a statement must be a primitive call",
                            )
                            .with_label("this does nothing")
                            .with_help("call a primitive such as `moveto(p)` or `pick()`"),
                        ),
                    },
                }
            }
            // What a diagnostic points at for the step as a whole: `step N`
            // in grasp source; the first statement of imported code, whose
            // steps have no head of their own (their number spans the step).
            let number = step.number.span;
            let head = if (number.start, number.end) == (step.span.start, step.span.end) {
                step.body.first().map_or(step.span, |s| s.span())
            } else {
                Span {
                    end: number.end,
                    ..step.span
                }
            };
            out.code.push(ir::CodeStep {
                number: step.number.value,
                ops,
                span: step.span,
                head,
            });
        }
        for (name, v) in &vars {
            if !v.used {
                self.unused(name, v.span);
            }
        }
    }

    fn unused(&mut self, name: &str, span: Span) {
        if self.incomplete {
            return;
        }
        self.push(
            Diagnostic::new(Code::UnusedVariable, span, format!("variable `{name}` is never used"))
                .with_label("bound here")
                .with_help("remove the binding, or use it — in generated code an unused target often means the move went elsewhere"),
        );
    }

    /// Check a code expression and lower it, returning the value it produces
    /// (None for a call without a result, or after an error).
    fn code_value(
        &mut self,
        e: &CodeExpr,
        out: &ir::Program,
        vars: &mut BTreeMap<String, Var>,
        ops: &mut Vec<Op>,
        next_reg: &mut usize,
    ) -> Option<Val> {
        match e {
            CodeExpr::Number(n) => Some(Val::Number(n.value)),
            CodeExpr::Str(n) => match self.find_object(out, &n.value) {
                Some(id) => Some(Val::Object(id)),
                None if self.env.relation_key(&n.value).is_some() => self
                    .env
                    .relation_key(&n.value)
                    .map(|k| Val::Relation(k.to_string())),
                None if self.find_feature(out, &n.value).is_some() => {
                    self.find_feature(out, &n.value).map(Val::Feature)
                }
                None => {
                    self.unknown_object(out, &n.value, n.span);
                    None
                }
            },
            CodeExpr::Ident(i) => {
                if let Some(v) = vars.get_mut(&i.name) {
                    v.used = true;
                    return Some(v.val.clone());
                }
                if let Some(id) = self.find_object(out, &i.name) {
                    return Some(Val::Object(id));
                }
                if let Some(k) = self.env.relation_key(&i.name) {
                    return Some(Val::Relation(k.to_string()));
                }
                if let Some(f) = self.find_feature(out, &i.name) {
                    return Some(Val::Feature(f));
                }
                let mut d = Diagnostic::new(
                    Code::UnknownName,
                    i.span,
                    format!("unknown name `{}`", i.name),
                )
                .with_label("not a variable, object, relation or feature");
                let mut cands: Vec<&str> = vars.keys().map(String::as_str).collect();
                cands.extend(out.objects.iter().map(|o| o.key.as_str()));
                cands.extend(out.features.iter().map(|f| f.key.as_str()));
                cands.extend(self.env.relation_names.keys().map(String::as_str));
                if let Some(h) = did_you_mean(&i.name, cands) {
                    d = d.with_help(h);
                }
                self.push(d);
                None
            }
            CodeExpr::Call { callee, args, span } => {
                let name = callee.name.as_str();
                let Some(prim) = self.env.primitives.get(&(name.to_string(), args.len())) else {
                    let arities = self.env.primitive_arities(name);
                    if arities.is_empty() {
                        let mut names: Vec<&str> = self
                            .env
                            .primitives
                            .keys()
                            .map(|(n, _)| n.as_str())
                            .collect();
                        names.dedup();
                        let mut d = Diagnostic::new(
                            Code::UnknownCallable,
                            callee.span,
                            format!("unknown primitive `{name}`"),
                        )
                        .with_label("not a declared primitive");
                        d = d.with_help(candidates_help(
                            did_you_mean(name, names.iter().copied()),
                            &names,
                            Some("add `use std::tabletop` for `getpos`, `moveto`, `pick`, `place`, `open` and `close`"),
                            "the primitives are",
                        ));
                        self.push(d);
                    } else {
                        let forms: Vec<String> = arities
                            .iter()
                            .filter_map(|a| self.env.primitives.get(&(name.to_string(), *a)))
                            .map(|p| {
                                format!(
                                    "`{name}({})`",
                                    p.params
                                        .iter()
                                        .map(|p| p.name.as_str())
                                        .collect::<Vec<_>>()
                                        .join(", ")
                                )
                            })
                            .collect();
                        self.push(
                            Diagnostic::new(
                                Code::Arity,
                                *span,
                                format!(
                                    "`{name}` does not take {}",
                                    plural(args.len(), "argument")
                                ),
                            )
                            .with_label(format!("{} given", args.len()))
                            .with_help(format!("write {}", forms.join(" or "))),
                        );
                    }
                    return None;
                };
                let prim = prim.clone();
                let mut vals = Vec::new();
                for (a, p) in args.iter().zip(&prim.params) {
                    let v = self.code_value(a, out, vars, ops, next_reg);
                    let Some(v) = v else {
                        continue;
                    };
                    let got = v.ty();
                    let ok = match (&p.ty, &got) {
                        (Ty::Object(_), Ty::Object(_)) => {
                            if let Val::Object(id) = v {
                                self.check_kind(out, id, &p.ty, a.span());
                            }
                            true
                        }
                        (want, got) => want == got,
                    };
                    if ok {
                        vals.push(v);
                    } else {
                        let mut d = Diagnostic::new(
                            Code::TypeMismatch,
                            a.span(),
                            format!(
                                "`{name}` expects {} here, found {}",
                                p.ty.describe(),
                                got.describe()
                            ),
                        )
                        .with_label(format!("this is {}", got.describe()));
                        if p.ty == Ty::Pos && matches!(got, Ty::Object(_)) {
                            let text = match a {
                                CodeExpr::Str(n) => format!("\"{}\"", n.value),
                                CodeExpr::Ident(i) => i.name.clone(),
                                _ => "object".into(),
                            };
                            d = d.with_help(format!(
                                "get the object's position first: `{name}(getpos({text}))`"
                            ));
                        }
                        self.push(d);
                    }
                }
                if vals.len() != args.len() {
                    return None;
                }
                if name == "getpos" && prim.ret == Some(Ty::Pos) {
                    let object = match vals.first() {
                        Some(Val::Object(id)) => *id,
                        _ => return None,
                    };
                    let relation = match vals.get(1) {
                        Some(Val::Relation(r)) => Some(r.clone()),
                        _ => None,
                    };
                    let dst = Reg(*next_reg);
                    *next_reg += 1;
                    ops.push(Op::Getpos {
                        dst,
                        object,
                        relation,
                        span: *span,
                    });
                    return Some(Val::Pos(dst));
                }
                if name == "moveto" {
                    if let [Val::Pos(r)] = vals.as_slice() {
                        ops.push(Op::Moveto {
                            pos: *r,
                            span: *span,
                        });
                        return None;
                    }
                }
                ops.push(Op::Call {
                    primitive: name.to_string(),
                    args: vals
                        .iter()
                        .map(|v| match v {
                            Val::Pos(r) => CallArg::Pos(*r),
                            Val::Object(o) => CallArg::Object(*o),
                            Val::Relation(r) => CallArg::Relation(r.clone()),
                            Val::Feature(f) => CallArg::Feature(*f),
                            Val::Number(n) => CallArg::Number(*n),
                        })
                        .collect(),
                    span: *span,
                });
                match prim.ret {
                    // A user primitive with a result: it has no register
                    // semantics yet, so the value is opaque.
                    Some(Ty::Pos) => {
                        let dst = Reg(*next_reg);
                        *next_reg += 1;
                        Some(Val::Pos(dst))
                    }
                    Some(Ty::Number) => Some(Val::Number(0.0)),
                    _ => None,
                }
            }
        }
    }

    // ============================================================ demo

    fn demo(&mut self, d: &ast::Demo, open: &mut BTreeMap<String, (usize, Span)>) -> ir::Demo {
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

    fn atom(&mut self, a: &ast::Atom, open: &mut BTreeMap<String, (usize, Span)>) -> ir::Fact {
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

fn fact(a: &ast::Atom) -> ir::Fact {
    ir::Fact {
        negated: a.negated,
        predicate: a.predicate.name.clone(),
        args: a.args.iter().map(|n| n.value.clone()).collect(),
        span: a.span,
    }
}

/// The keyword at the start of a block, for a label that should not cover
/// the whole block.
fn head(span: Span, keyword: &str) -> Span {
    Span::new(
        span.file,
        span.start as usize,
        span.start as usize + keyword.len(),
    )
}

fn scope_of(params: &[ParamInfo]) -> BTreeMap<String, Ty> {
    params
        .iter()
        .map(|p| (p.name.clone(), p.ty.clone()))
        .collect()
}

fn compatible(got: &Ty, want: &Ty) -> bool {
    match (got, want) {
        (Ty::Object(_), Ty::Object(_)) => true,
        (a, b) => a == b,
    }
}

/// Check a file's items against an environment and lower them.
pub fn check_items(env: Env, items: &[Item], opts: CheckOptions) -> (ir::Program, Vec<Diagnostic>) {
    let mut out = ir::Program {
        name: None,
        objects: Vec::new(),
        features: Vec::new(),
        workspace: None,
        plan: Vec::new(),
        code: Vec::new(),
        demos: Vec::new(),
        open_predicates: Vec::new(),
        env: Env::default(),
    };
    let mut ck = Checker::new(&env);
    ck.strict = opts.strict;
    ck.incomplete = opts.had_syntax_errors;
    ck.check_declarations(opts.check_stdlib);
    let scenes: Vec<&ast::Scene> = items
        .iter()
        .filter_map(|i| {
            if let Item::Scene(s) = i {
                Some(s)
            } else {
                None
            }
        })
        .collect();
    let plans: Vec<&ast::Plan> = items
        .iter()
        .filter_map(|i| if let Item::Plan(s) = i { Some(s) } else { None })
        .collect();
    let codes: Vec<&ast::Code> = items
        .iter()
        .filter_map(|i| if let Item::Code(s) = i { Some(s) } else { None })
        .collect();
    ck.scene(&scenes, &mut out);
    ck.plan(&plans, &mut out);
    ck.code(&codes, &mut out);
    let mut open = BTreeMap::new();
    for i in items {
        if let Item::Demo(d) = i {
            let demo = ck.demo(d, &mut open);
            out.demos.push(demo);
        }
    }
    let mut open: Vec<(String, usize)> = open.into_iter().map(|(k, (a, _))| (k, a)).collect();
    open.sort();
    out.open_predicates = open;
    if !opts.had_syntax_errors {
        align(&mut ck, &plans, &codes);
    }
    let diags = ck.diagnostics;
    out.env = env;
    (out, diags)
}

/// Every plan step has a code step with its number and vice versa.
fn align(ck: &mut Checker<'_>, plans: &[&ast::Plan], codes: &[&ast::Code]) {
    match (plans.first(), codes.first()) {
        (Some(plan), Some(code)) => {
            let code_steps: BTreeSet<u32> = code.steps.iter().map(|s| s.number.value).collect();
            let plan_steps: BTreeSet<u32> = plan.steps.iter().map(|s| s.number.value).collect();
            for s in &plan.steps {
                if !code_steps.contains(&s.number.value) {
                    ck.push(
                        Diagnostic::new(
                            Code::StepMismatch,
                            s.span,
                            format!("plan step {} has no code", s.number.value),
                        )
                        .with_label("this step")
                        .with_secondary(head(code.span, "code"), "the code block")
                        .with_help(format!("add `step {} {{ … }}` to the code", s.number.value)),
                    );
                }
            }
            for s in &code.steps {
                if !plan_steps.contains(&s.number.value) {
                    ck.push(
                        Diagnostic::new(
                            Code::StepMismatch,
                            s.number.span,
                            format!("code step {} has no plan step", s.number.value),
                        )
                        .with_label("this step")
                        .with_secondary(head(plan.span, "plan"), "the plan")
                        .with_help("every code step implements the plan step with its number"),
                    );
                }
            }
        }
        (Some(plan), None) if !plan.steps.is_empty() => ck.push(
            Diagnostic::new(
                Code::Unplanned,
                head(plan.span, "plan"),
                "the plan has no code",
            )
            .with_label("this plan")
            .with_help("add a `code { step 1 { … } }` block to check the code against the plan"),
        ),
        (None, Some(code)) if !code.steps.is_empty() => ck.push(
            Diagnostic::new(
                Code::Unplanned,
                head(code.span, "code"),
                "the code has no plan",
            )
            .with_label("this code")
            .with_help("add a `plan { 1: … }` block to check the code against it"),
        ),
        _ => {}
    }
}
