//! The declarations' formulas: relations, actions, primitives, predicate
//! definitions and axioms, typed against the environment.

use super::*;

impl Checker<'_> {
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
                        let mut cands: Vec<&str> = env.kinds.keys().map(String::as_str).collect();
                        cands.extend(["object", "pos", "relation", "feature", "number", "bool"]);
                        c.find(TypeFinding::UnknownType {
                            span: p.span,
                            name: k.clone(),
                            close: did_you_mean(k, cands),
                        });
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
                    other => self.find(TypeFinding::TargetNotPoint { span: other.span() }),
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

    pub(super) fn expect(&mut self, e: &Expr, scope: &BTreeMap<String, Ty>, want: &Ty) {
        if let Some(got) = self.expr(e, scope) {
            if !compatible(&got, want) {
                self.find(TypeFinding::Mismatch {
                    span: e.span(),
                    want: want.describe(),
                    got: got.describe(),
                });
            }
        }
    }

    /// The type of a formula, or None after reporting an error in it:
    /// one arm per form of formula.
    pub(super) fn expr(&mut self, e: &Expr, scope: &BTreeMap<String, Ty>) -> Option<Ty> {
        match e {
            Expr::Number(_) => Some(Ty::Number),
            Expr::Bool(..) => Some(Ty::Bool),
            Expr::Str(n) => {
                self.find(TypeFinding::StringInFormula { span: n.span });
                None
            }
            Expr::Var(v) => match scope.get(&v.name) {
                Some(t) => Some(t.clone()),
                None if self.env.relation(&v.name).is_some() => Some(Ty::Relation),
                None => {
                    self.find(TypeFinding::UnknownVariable {
                        span: v.span,
                        name: v.name.clone(),
                        close: did_you_mean(&v.name, scope.keys().map(String::as_str)),
                    });
                    None
                }
            },
            Expr::Tuple(_, span) => {
                self.find(TypeFinding::PointOutsideTarget { span: *span });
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
                    self.find(TypeFinding::CannotCompare {
                        span: *span,
                        op: op.symbol().to_string(),
                        lhs: (lhs.span(), l.describe()),
                        rhs: (rhs.span(), r.describe()),
                    });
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
                            self.find(TypeFinding::QuantifierKind {
                                span: v.span,
                                kind: k.to_string(),
                            });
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

    pub(super) fn call(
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
                self.find(TypeFinding::NotAPredicate {
                    span: callee.span,
                    name: name.to_string(),
                    ty: t.describe(),
                });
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
            self.find(TypeFinding::UnknownPredicate {
                span: callee.span,
                name: name.to_string(),
                close: did_you_mean(name, cands),
            });
            for a in args {
                let _ = self.expr(a, scope);
            }
            return None;
        };
        if params.len() != args.len() {
            self.find(TypeFinding::Arity {
                span,
                name: name.to_string(),
                takes: params.len(),
                given: args.len(),
            });
        }
        for (a, p) in args.iter().zip(&params) {
            self.expect(a, scope, p);
        }
        Some(ret)
    }
}
