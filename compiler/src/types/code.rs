//! The code: each step's primitive calls and variables, checked and
//! lowered to ops.

use super::*;
use crate::resolve::PrimitiveInfo;

impl Checker<'_> {
    pub(super) fn code(&mut self, codes: &[&ast::Code], out: &mut ir::Program) {
        if let [first, second, ..] = codes {
            self.find(TypeFinding::SecondCode {
                span: second.span,
                first: first.span,
            });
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
                                self.find(TypeFinding::ResultUnused {
                                    span: e.span(),
                                    primitive: callee.name.clone(),
                                });
                            }
                        }
                        other => self.find(TypeFinding::NotACall { span: other.span() }),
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

    pub(super) fn unused(&mut self, name: &str, span: Span) {
        if self.incomplete {
            return;
        }
        self.find(TypeFinding::UnusedVariable {
            span,
            name: name.to_string(),
        });
    }

    /// Check a code expression and lower it, returning the value it produces
    /// (None for a call without a result, or after an error).
    pub(super) fn code_value(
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
            CodeExpr::Ident(i) => self.code_name(i, out, vars),
            CodeExpr::Call { callee, args, span } => {
                let name = callee.name.as_str();
                let Some(prim) = self.env.primitives.get(&(name.to_string(), args.len())) else {
                    self.unknown_call(callee, args.len(), *span);
                    return None;
                };
                let prim = prim.clone();
                let mut vals = Vec::new();
                for (a, p) in args.iter().zip(&prim.params) {
                    let v = self.code_value(a, out, vars, ops, next_reg);
                    if let Some(v) = v.and_then(|v| self.argument(name, p, a, v, out)) {
                        vals.push(v);
                    }
                }
                if vals.len() != args.len() {
                    return None;
                }
                lower_call(&prim, vals, *span, ops, next_reg)
            }
        }
    }

    /// A name in code: a variable (now used), an object, a relation or a
    /// feature of the scene; E0201 when it is none.
    fn code_name(
        &mut self,
        i: &ast::Ident,
        out: &ir::Program,
        vars: &mut BTreeMap<String, Var>,
    ) -> Option<Val> {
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
        let mut cands: Vec<&str> = vars.keys().map(String::as_str).collect();
        cands.extend(out.objects.iter().map(|o| o.key.as_str()));
        cands.extend(out.features.iter().map(|f| f.key.as_str()));
        cands.extend(self.env.relation_names.keys().map(String::as_str));
        let close = did_you_mean(&i.name, cands);
        self.find(TypeFinding::UnknownCodeName {
            span: i.span,
            name: i.name.clone(),
            close,
        });
        None
    }

    /// A call of `callee` with `given` arguments that no primitive takes:
    /// no primitive of that name (E0204), or none with that many
    /// arguments (E0207, with the forms there are).
    fn unknown_call(&mut self, callee: &ast::Ident, given: usize, span: Span) {
        let name = callee.name.as_str();
        let arities = self.env.primitive_arities(name);
        if arities.is_empty() {
            let mut names: Vec<&str> = self
                .env
                .primitives
                .keys()
                .map(|(n, _)| n.as_str())
                .collect();
            names.dedup();
            self.find(TypeFinding::Unknown {
                span: callee.span,
                what: Unknown::Primitive,
                name: name.to_string(),
                close: did_you_mean(name, names.iter().copied()),
                candidates: names.iter().map(|n| n.to_string()).collect(),
            });
        } else {
            let forms = arities
                .iter()
                .filter_map(|a| self.env.primitives.get(&(name.to_string(), *a)))
                .map(|p| p.params.iter().map(|p| p.name.clone()).collect())
                .collect();
            self.find(TypeFinding::PrimitiveArity {
                span,
                name: name.to_string(),
                given,
                forms,
            });
        }
    }

    /// Argument `a` (its value `v`) for parameter `p` of primitive `name`:
    /// the value when its type fits (an object's kind is checked), else
    /// `None` with E0208.
    fn argument(
        &mut self,
        name: &str,
        p: &ParamInfo,
        a: &CodeExpr,
        v: Val,
        out: &ir::Program,
    ) -> Option<Val> {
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
            return Some(v);
        }
        let object = (p.ty == Ty::Pos && matches!(got, Ty::Object(_))).then(|| match a {
            CodeExpr::Str(n) => format!("\"{}\"", n.value),
            CodeExpr::Ident(i) => i.name.clone(),
            _ => "object".into(),
        });
        self.find(TypeFinding::ArgumentType {
            span: a.span(),
            name: name.to_string(),
            want: p.ty.describe(),
            got: got.describe(),
            object,
        });
        None
    }
}

/// The ops of a call of `prim` with arguments `vals`: `getpos` gives a
/// register, `moveto` of one moves there, anything else is a call (a user
/// primitive's position result is an opaque register).
fn lower_call(
    prim: &PrimitiveInfo,
    vals: Vec<Val>,
    span: Span,
    ops: &mut Vec<Op>,
    next_reg: &mut usize,
) -> Option<Val> {
    let name = prim.name.as_str();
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
            span,
        });
        return Some(Val::Pos(dst));
    }
    if name == "moveto" {
        if let [Val::Pos(r)] = vals.as_slice() {
            ops.push(Op::Moveto { pos: *r, span });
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
        span,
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
