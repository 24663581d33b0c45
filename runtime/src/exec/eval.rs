//! The concrete evaluator of formulas (`ast::Expr`) over a [`World`].
//!
//! Names are looked up as the checker does: a bound variable of type
//! relation called as a predicate (`r(o, ref)`), then the intrinsics, the
//! declared predicates, the relations (by name or alias) and the kind flags.
//! `and`, `or` and `->` evaluate their right side only when it matters.
//!
//! Evaluation allocates nothing on the way to a value: bindings live on one
//! reusable stack ([`Scratch`]); a predicate or relation body sees only its
//! own parameters (a new frame starts at the stack's top).

use super::error::ExecError;
use super::findings::{EvalFault, ExecFault, ValueKind};
use super::state::{Body, World};
use grasp_compiler::ir::{ObjectId, Program};
use grasp_compiler::source::Span;
use grasp_compiler::syntax::ast::{BinOp, Expr, Param, Quantifier, UnOp};

/// How deep defined predicates and relations may call each other.
pub const MAX_DEPTH: u32 = 64;

/// A value of the formula language.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value<'a> {
    /// An object of the program, by id.
    Object(ObjectId),
    /// A relation, by canonical name.
    Relation(&'a str),
    /// A number: a literal, or an object's coordinate or size in metres (`x(o)`, `size_z(o)`).
    Number(f64),
    /// A truth value.
    Bool(bool),
}

impl Value<'_> {
    fn kind(&self) -> ValueKind {
        match self {
            Value::Object(_) => ValueKind::Object,
            Value::Relation(_) => ValueKind::Relation,
            Value::Number(_) => ValueKind::Number,
            Value::Bool(_) => ValueKind::Bool,
        }
    }
}

/// An evaluation failure, before it is placed at a step.
#[derive(Debug, Clone)]
pub(crate) struct EvalError {
    pub span: Span,
    pub fault: EvalFault,
}

impl EvalError {
    fn new(span: Span, fault: EvalFault) -> EvalError {
        EvalError { span, fault }
    }

    /// The variable that was not bound, when that is the failure.
    pub fn unbound(&self) -> Option<&str> {
        match &self.fault {
            EvalFault::Unbound { name } => Some(name),
            _ => None,
        }
    }

    /// As an [`ExecError`] at `step`, pointing at `span`.
    pub fn at(self, step: u32, span: Span) -> ExecError {
        ExecError {
            step,
            span,
            fault: ExecFault::Eval(self.fault),
        }
    }
}

type R<T> = Result<T, EvalError>;

/// Reusable buffers of the evaluator.
#[derive(Debug, Default)]
pub(crate) struct Scratch<'a> {
    binds: Vec<(&'a str, Value<'a>)>,
    args: Vec<Value<'a>>,
}

pub(crate) struct Evaluator<'a, 's> {
    program: &'a Program,
    world: &'s World,
    scratch: &'s mut Scratch<'a>,
    depth: u32,
}

impl<'a, 's> Evaluator<'a, 's> {
    pub fn new(program: &'a Program, world: &'s World, scratch: &'s mut Scratch<'a>) -> Self {
        scratch.binds.clear();
        scratch.args.clear();
        Evaluator {
            program,
            world,
            scratch,
            depth: 0,
        }
    }

    /// Evaluate `e` with `bindings` as the only frame.
    pub fn eval_with(&mut self, e: &'a Expr, bindings: &[(&'a str, Value<'a>)]) -> R<Value<'a>> {
        let base = self.scratch.binds.len();
        self.scratch.binds.extend_from_slice(bindings);
        let r = self.eval(e, base);
        self.scratch.binds.truncate(base);
        r
    }

    /// Whether relation `rel` (canonical name or alias) holds between `a`
    /// and `b`: its `holds` with the first parameter bound to `a` and the
    /// second to `b`; false when either is held.
    pub fn relation(&mut self, rel: &str, a: ObjectId, b: ObjectId, span: Span) -> R<bool> {
        let env = &self.program.env;
        let Some(info) = env.relation(rel) else {
            return Err(EvalError::new(
                span,
                EvalFault::UnknownRelation {
                    relation: rel.to_string(),
                },
            ));
        };
        if self.world.is_held(a) || self.world.is_held(b) {
            return Ok(false);
        }
        let Some(holds) = &info.holds else {
            return Err(EvalError::new(
                span,
                EvalFault::NoHolds {
                    relation: info.name.clone(),
                },
            ));
        };
        let (Some(pa), Some(pb)) = (info.params.first(), info.params.get(1)) else {
            return Err(EvalError::new(
                span,
                EvalFault::NotBinary {
                    relation: info.name.clone(),
                },
            ));
        };
        self.enter(&info.name, span)?;
        let base = self.scratch.binds.len();
        self.scratch
            .binds
            .push((pa.name.as_str(), Value::Object(a)));
        self.scratch
            .binds
            .push((pb.name.as_str(), Value::Object(b)));
        let r = self
            .eval(holds, base)
            .and_then(|v| self.want_bool(v, holds.span()));
        self.scratch.binds.truncate(base);
        self.depth -= 1;
        r
    }

    fn enter(&mut self, name: &str, span: Span) -> R<()> {
        if self.depth >= MAX_DEPTH {
            return Err(EvalError::new(
                span,
                EvalFault::TooDeep {
                    name: name.to_string(),
                },
            ));
        }
        self.depth += 1;
        Ok(())
    }

    fn lookup(&self, name: &str, base: usize) -> Option<Value<'a>> {
        self.scratch
            .binds
            .get(base..)?
            .iter()
            .rev()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| *v)
    }

    fn want_bool(&self, v: Value<'a>, span: Span) -> R<bool> {
        match v {
            Value::Bool(b) => Ok(b),
            other => Err(EvalError::new(
                span,
                EvalFault::Expected {
                    wanted: ValueKind::Bool,
                    found: other.kind(),
                },
            )),
        }
    }

    fn want_num(&self, v: Value<'a>, span: Span) -> R<f64> {
        match v {
            Value::Number(n) => Ok(n),
            other => Err(EvalError::new(
                span,
                EvalFault::Expected {
                    wanted: ValueKind::Number,
                    found: other.kind(),
                },
            )),
        }
    }

    fn want_obj(&self, v: Value<'a>, span: Span) -> R<ObjectId> {
        match v {
            Value::Object(o)
                if self.program.object(o).is_some() && self.world.object(o).is_some() =>
            {
                Ok(o)
            }
            Value::Object(_) => Err(EvalError::new(span, EvalFault::ObjectNotInScene)),
            other => Err(EvalError::new(
                span,
                EvalFault::Expected {
                    wanted: ValueKind::Object,
                    found: other.kind(),
                },
            )),
        }
    }

    pub fn bool(&mut self, e: &'a Expr, base: usize) -> R<bool> {
        let v = self.eval(e, base)?;
        self.want_bool(v, e.span())
    }

    pub fn num(&mut self, e: &'a Expr, base: usize) -> R<f64> {
        let v = self.eval(e, base)?;
        self.want_num(v, e.span())
    }

    fn obj(&mut self, e: &'a Expr, base: usize) -> R<ObjectId> {
        let v = self.eval(e, base)?;
        self.want_obj(v, e.span())
    }

    pub fn eval(&mut self, e: &'a Expr, base: usize) -> R<Value<'a>> {
        match e {
            Expr::Number(n) => Ok(Value::Number(n.value)),
            Expr::Bool(b, _) => Ok(Value::Bool(*b)),
            Expr::Var(v) => {
                if let Some(val) = self.lookup(&v.name, base) {
                    return Ok(val);
                }
                if let Some(r) = self.program.env.relation_key(&v.name) {
                    return Ok(Value::Relation(r));
                }
                Err(EvalError::new(
                    v.span,
                    EvalFault::Unbound {
                        name: v.name.clone(),
                    },
                ))
            }
            Expr::Str(n) => match self.program.find_object(&n.value) {
                Some(o) => Ok(Value::Object(o)),
                None => Err(EvalError::new(
                    n.span,
                    EvalFault::NoSuchObject {
                        name: n.value.clone(),
                    },
                )),
            },
            Expr::Tuple(_, span) => Err(EvalError::new(*span, EvalFault::PointInFormula)),
            Expr::Unary { op, operand, .. } => match op {
                UnOp::Not => Ok(Value::Bool(!self.bool(operand, base)?)),
                UnOp::Neg => Ok(Value::Number(-self.num(operand, base)?)),
            },
            Expr::Binary { op, lhs, rhs, span } => self.binary(*op, lhs, rhs, *span, base),
            Expr::Quant {
                quantifier,
                vars,
                body,
                ..
            } => Ok(Value::Bool(self.quant(*quantifier, vars, body, base)?)),
            Expr::Call { callee, args, span } => self.call(&callee.name, args, *span, base),
        }
    }

    fn binary(
        &mut self,
        op: BinOp,
        lhs: &'a Expr,
        rhs: &'a Expr,
        span: Span,
        base: usize,
    ) -> R<Value<'a>> {
        let b = |x: bool| Ok(Value::Bool(x));
        match op {
            BinOp::And => b(self.bool(lhs, base)? && self.bool(rhs, base)?),
            BinOp::Or => b(self.bool(lhs, base)? || self.bool(rhs, base)?),
            BinOp::Implies => b(!self.bool(lhs, base)? || self.bool(rhs, base)?),
            BinOp::Iff => b(self.bool(lhs, base)? == self.bool(rhs, base)?),
            BinOp::Eq | BinOp::Ne => {
                let l = self.eval(lhs, base)?;
                let r = self.eval(rhs, base)?;
                let same = match (l, r) {
                    (Value::Object(x), Value::Object(y)) => x == y,
                    (Value::Number(x), Value::Number(y)) => x == y,
                    (Value::Bool(x), Value::Bool(y)) => x == y,
                    (Value::Relation(x), Value::Relation(y)) => x == y,
                    (l, r) => {
                        return Err(EvalError::new(
                            span,
                            EvalFault::CannotCompare {
                                op: op.symbol(),
                                lhs: l.kind(),
                                rhs: r.kind(),
                            },
                        ))
                    }
                };
                b(same == (op == BinOp::Eq))
            }
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge => {
                let l = self.num(lhs, base)?;
                let r = self.num(rhs, base)?;
                b(match op {
                    BinOp::Lt => l < r,
                    BinOp::Le => l <= r,
                    BinOp::Gt => l > r,
                    _ => l >= r,
                })
            }
            BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div => {
                let l = self.num(lhs, base)?;
                let r = self.num(rhs, base)?;
                let v = match op {
                    BinOp::Add => l + r,
                    BinOp::Sub => l - r,
                    BinOp::Mul => l * r,
                    _ => {
                        if r == 0.0 {
                            return Err(EvalError::new(span, EvalFault::DivisionByZero));
                        }
                        l / r
                    }
                };
                Ok(Value::Number(v))
            }
        }
    }

    fn quant(&mut self, q: Quantifier, vars: &'a [Param], body: &'a Expr, base: usize) -> R<bool> {
        let Some((first, rest)) = vars.split_first() else {
            return self.bool(body, base);
        };
        let kind = first
            .ty
            .as_ref()
            .map(|t| t.name.as_str())
            .filter(|k| *k != "object");
        let program = self.program;
        for (i, o) in program.objects.iter().enumerate() {
            if let Some(k) = kind {
                if !o.kinds.iter().any(|c| c == k) {
                    continue;
                }
            }
            self.scratch
                .binds
                .push((first.name.name.as_str(), Value::Object(ObjectId(i))));
            let r = self.quant(q, rest, body, base);
            self.scratch.binds.pop();
            match (q, r?) {
                (Quantifier::Forall, false) => return Ok(false),
                (Quantifier::Exists, true) => return Ok(true),
                _ => {}
            }
        }
        Ok(q == Quantifier::Forall)
    }

    fn arity(&self, name: &str, args: &[Expr], n: usize, span: Span) -> R<()> {
        if args.len() == n {
            Ok(())
        } else {
            Err(EvalError::new(
                span,
                EvalFault::Arity {
                    name: name.to_string(),
                    takes: n,
                    given: args.len(),
                },
            ))
        }
    }

    fn call(&mut self, name: &'a str, args: &'a [Expr], span: Span, base: usize) -> R<Value<'a>> {
        let program = self.program;
        let env = &program.env;
        if let Some(v) = self.lookup(name, base) {
            return match v {
                Value::Relation(r) => self.relation_call(r, args, span, base),
                other => Err(EvalError::new(
                    span,
                    EvalFault::NotAPredicate {
                        name: name.to_string(),
                        is: other.kind(),
                    },
                )),
            };
        }
        if let Some(v) = self.intrinsic(name, args, span, base)? {
            return Ok(v);
        }
        if let Some(p) = env.predicates.get(name) {
            let Some(def) = &p.definition else {
                return self.state_predicate(name, args, span, base);
            };
            self.arity(name, args, p.params.len(), span)?;
            let start = self.scratch.args.len();
            for a in args {
                let v = self.eval(a, base)?;
                self.scratch.args.push(v);
            }
            self.enter(name, span)?;
            let frame = self.scratch.binds.len();
            for (param, i) in p.params.iter().zip(start..) {
                if let Some(v) = self.scratch.args.get(i) {
                    self.scratch.binds.push((param.name.as_str(), *v));
                }
            }
            self.scratch.args.truncate(start);
            let r = self.bool(def, frame);
            self.scratch.binds.truncate(frame);
            self.depth -= 1;
            return r.map(Value::Bool);
        }
        if let Some(key) = env.relation_key(name) {
            return self.relation_call(key, args, span, base);
        }
        if env.kinds.values().any(|k| k.flags.contains(name)) {
            self.arity(name, args, 1, span)?;
            let o = self.first_obj(args, base)?;
            let has = program.object(o).is_some_and(|d| d.flags.contains(name));
            return Ok(Value::Bool(has));
        }
        Err(EvalError::new(
            span,
            EvalFault::UnknownName {
                name: name.to_string(),
            },
        ))
    }

    fn first_obj(&mut self, args: &'a [Expr], base: usize) -> R<ObjectId> {
        match args.first() {
            Some(a) => self.obj(a, base),
            None => Err(EvalError::new(Span::default(), EvalFault::MissingArgument)),
        }
    }

    fn relation_call(
        &mut self,
        rel: &'a str,
        args: &'a [Expr],
        span: Span,
        base: usize,
    ) -> R<Value<'a>> {
        self.arity(rel, args, 2, span)?;
        let (Some(ea), Some(eb)) = (args.first(), args.get(1)) else {
            return Err(EvalError::new(
                span,
                EvalFault::RelationTakesTwo {
                    relation: rel.to_string(),
                },
            ));
        };
        let a = self.obj(ea, base)?;
        let b = self.obj(eb, base)?;
        self.relation(rel, a, b, span).map(Value::Bool)
    }

    /// Predicates without a definition: `holding(o)`, `closed(o)` and the
    /// state predicates, whose value is the world's state.
    fn state_predicate(
        &mut self,
        name: &str,
        args: &'a [Expr],
        span: Span,
        base: usize,
    ) -> R<Value<'a>> {
        match name {
            "holding" | "closed" => {
                self.arity(name, args, 1, span)?;
                let o = self.first_obj(args, base)?;
                Ok(Value::Bool(if name == "holding" {
                    self.world.holding == Some(o)
                } else {
                    self.world.is_closed(o)
                }))
            }
            _ => {
                // A state predicate: the world's fact.
                let mut objs = Vec::with_capacity(args.len());
                for a in args {
                    objs.push(self.obj(a, base)?);
                }
                Ok(Value::Bool(self.world.fact(name, &objs)))
            }
        }
    }

    /// The intrinsic functions; `None` when `name` is not one.
    fn intrinsic(
        &mut self,
        name: &str,
        args: &'a [Expr],
        span: Span,
        base: usize,
    ) -> R<Option<Value<'a>>> {
        let geometry: Option<fn(&Body<'_>) -> f64> = match name {
            "x" => Some(|b| b.x()),
            "y" => Some(|b| b.y()),
            "z" => Some(|b| b.z()),
            "size_x" => Some(|b| b.size()[0]),
            "size_y" => Some(|b| b.size()[1]),
            "size_z" => Some(|b| b.size()[2]),
            "interior_x" => Some(|b| b.interior()[0]),
            "interior_y" => Some(|b| b.interior()[1]),
            "interior_z" => Some(|b| b.interior()[2]),
            "top" => Some(|b| b.top()),
            "bottom" => Some(|b| b.bottom()),
            _ => None,
        };
        if let Some(f) = geometry {
            self.arity(name, args, 1, span)?;
            let o = self.first_obj(args, base)?;
            let Some(body) = Body::get(self.program, self.world, o) else {
                return Err(EvalError::new(span, EvalFault::ObjectNotInScene));
            };
            return Ok(Some(Value::Number(f(&body))));
        }
        match name {
            "abs" => {
                self.arity(name, args, 1, span)?;
                let a = args
                    .first()
                    .map(|a| self.num(a, base))
                    .transpose()?
                    .unwrap_or(0.0);
                Ok(Some(Value::Number(a.abs())))
            }
            "min" | "max" => {
                self.arity(name, args, 2, span)?;
                let (Some(ea), Some(eb)) = (args.first(), args.get(1)) else {
                    return Ok(None);
                };
                let a = self.num(ea, base)?;
                let b = self.num(eb, base)?;
                Ok(Some(Value::Number(if name == "min" {
                    a.min(b)
                } else {
                    a.max(b)
                })))
            }
            _ => Ok(None),
        }
    }
}

/// Evaluate a formula to a value, with `bindings` for its free variables
/// (errors are at step 0, at the span of the offending sub-formula).
pub fn eval<'a>(
    program: &'a Program,
    world: &World,
    expr: &'a Expr,
    bindings: &[(&'a str, Value<'a>)],
) -> Result<Value<'a>, ExecError> {
    evaluate(program, world, expr, bindings, |_, v| Ok(v))
}

/// Evaluate a formula that must be true or false.
pub fn eval_bool<'a>(
    program: &'a Program,
    world: &World,
    expr: &'a Expr,
    bindings: &[(&'a str, Value<'a>)],
) -> Result<bool, ExecError> {
    evaluate(program, world, expr, bindings, |ev, v| {
        ev.want_bool(v, expr.span())
    })
}

/// Evaluate a formula that must be a number.
pub fn eval_num<'a>(
    program: &'a Program,
    world: &World,
    expr: &'a Expr,
    bindings: &[(&'a str, Value<'a>)],
) -> Result<f64, ExecError> {
    evaluate(program, world, expr, bindings, |ev, v| {
        ev.want_num(v, expr.span())
    })
}

/// `expr`'s value read by `want` (the evaluator's own checks of a value's
/// kind), with its error placed at step 0, at the offending sub-formula.
fn evaluate<'a, T>(
    program: &'a Program,
    world: &World,
    expr: &'a Expr,
    bindings: &[(&'a str, Value<'a>)],
    want: impl FnOnce(&Evaluator<'a, '_>, Value<'a>) -> R<T>,
) -> Result<T, ExecError> {
    let mut scratch = Scratch::default();
    let mut ev = Evaluator::new(program, world, &mut scratch);
    ev.eval_with(expr, bindings)
        .and_then(|v| want(&ev, v))
        .map_err(|e| {
            let span = e.span;
            e.at(0, span)
        })
}

/// Whether relation `relation` (canonical name or alias) holds between `a`
/// and `b` in `world` (false when either is held).
pub fn relation_holds(
    program: &Program,
    world: &World,
    relation: &str,
    a: ObjectId,
    b: ObjectId,
) -> Result<bool, ExecError> {
    relation_truth(program, world, relation, a, b).map_err(|e| {
        let span = e.span;
        e.at(0, span)
    })
}

/// [`relation_holds`], with the evaluator's own error (for a finding that
/// keeps only why).
pub(crate) fn relation_truth(
    program: &Program,
    world: &World,
    relation: &str,
    a: ObjectId,
    b: ObjectId,
) -> R<bool> {
    let mut scratch = Scratch::default();
    let span = program
        .env
        .relation(relation)
        .map_or(Span::default(), |r| r.span);
    Evaluator::new(program, world, &mut scratch).relation(relation, a, b, span)
}

/// Whether `expr` is true in `world`, with the caller's buffers and the
/// evaluator's own error (for a finding that keeps only why).
pub(crate) fn truth<'a>(
    program: &'a Program,
    world: &World,
    expr: &'a Expr,
    bindings: &[(&'a str, Value<'a>)],
    scratch: &mut Scratch<'a>,
) -> R<bool> {
    let mut ev = Evaluator::new(program, world, scratch);
    let v = ev.eval_with(expr, bindings)?;
    ev.want_bool(v, expr.span())
}
