//! The typed term language between the checker and the solver.
//!
//! Terms are built only through the smart constructors here, which keep
//! sorts apart by type ([`B`] is a truth value, [`R`] a real number) and
//! simplify as they go (`and(t, true) → t`, constant folding). Terms are
//! shared DAGs (`Arc`), so a state that refers to the previous state's
//! positions costs nothing; the encoder and the evaluator memoise by node.
//!
//! INVARIANT: a `Node::Var` name determines its sort: a name is never used
//! both as a Bool and as a Real variable within one query.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

#[derive(Debug, PartialEq)]
pub enum Node {
    BoolConst(bool),
    /// A constant; the encoder gives the solver the shortest decimal that
    /// reads back as this f64, exactly, as a rational.
    RealConst(f64),
    BoolVar(String),
    RealVar(String),
    Not(B),
    And(Vec<B>),
    Or(Vec<B>),
    Implies(B, B),
    Iff(B, B),
    IteB(B, B, B),
    IteR(B, R, R),
    Add(Vec<R>),
    Neg(R),
    Mul(R, R),
    Div(R, R),
    EqR(R, R),
    Lt(R, R),
    Le(R, R),
}

/// A truth-valued term.
#[derive(Clone, PartialEq)]
pub struct B(pub(crate) Arc<Node>);

/// A real-valued term.
#[derive(Clone, PartialEq)]
pub struct R(pub(crate) Arc<Node>);

impl fmt::Debug for B {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.0)
    }
}
impl fmt::Debug for R {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.0)
    }
}

fn b(n: Node) -> B {
    B(Arc::new(n))
}
fn r(n: Node) -> R {
    R(Arc::new(n))
}

impl B {
    pub fn node(&self) -> &Node {
        &self.0
    }

    pub fn constant(&self) -> Option<bool> {
        match *self.0 {
            Node::BoolConst(v) => Some(v),
            _ => None,
        }
    }

    /// Identity of the shared node, for memo tables.
    pub fn id(&self) -> usize {
        Arc::as_ptr(&self.0) as usize
    }
}

impl R {
    pub fn node(&self) -> &Node {
        &self.0
    }

    pub fn constant(&self) -> Option<f64> {
        match *self.0 {
            Node::RealConst(v) => Some(v),
            _ => None,
        }
    }

    pub fn id(&self) -> usize {
        Arc::as_ptr(&self.0) as usize
    }
}

// ------------------------------------------------------------------ constructors

pub fn tt() -> B {
    b(Node::BoolConst(true))
}

pub fn ff() -> B {
    b(Node::BoolConst(false))
}

pub fn bool_const(v: bool) -> B {
    b(Node::BoolConst(v))
}

pub fn bool_var(name: impl Into<String>) -> B {
    b(Node::BoolVar(name.into()))
}

pub fn real(v: f64) -> R {
    r(Node::RealConst(v))
}

pub fn real_var(name: impl Into<String>) -> R {
    r(Node::RealVar(name.into()))
}

pub fn not(x: B) -> B {
    match x.node() {
        Node::BoolConst(v) => bool_const(!v),
        Node::Not(inner) => inner.clone(),
        _ => b(Node::Not(x)),
    }
}

pub fn and(xs: impl IntoIterator<Item = B>) -> B {
    let mut out = Vec::new();
    for x in xs {
        match x.node() {
            Node::BoolConst(true) => {}
            Node::BoolConst(false) => return ff(),
            Node::And(inner) => out.extend(inner.iter().cloned()),
            _ => out.push(x),
        }
    }
    match out.len() {
        0 => tt(),
        1 => out.pop().unwrap_or_else(tt),
        _ => b(Node::And(out)),
    }
}

pub fn or(xs: impl IntoIterator<Item = B>) -> B {
    let mut out = Vec::new();
    for x in xs {
        match x.node() {
            Node::BoolConst(false) => {}
            Node::BoolConst(true) => return tt(),
            Node::Or(inner) => out.extend(inner.iter().cloned()),
            _ => out.push(x),
        }
    }
    match out.len() {
        0 => ff(),
        1 => out.pop().unwrap_or_else(ff),
        _ => b(Node::Or(out)),
    }
}

pub fn implies(a: B, c: B) -> B {
    match (a.constant(), c.constant()) {
        (Some(false), _) | (_, Some(true)) => tt(),
        (Some(true), _) => c,
        (_, Some(false)) => not(a),
        _ => b(Node::Implies(a, c)),
    }
}

pub fn iff(a: B, c: B) -> B {
    match (a.constant(), c.constant()) {
        (Some(x), Some(y)) => bool_const(x == y),
        (Some(true), _) => c,
        (_, Some(true)) => a,
        (Some(false), _) => not(c),
        (_, Some(false)) => not(a),
        _ => b(Node::Iff(a, c)),
    }
}

pub fn ite_b(c: B, t: B, e: B) -> B {
    match c.constant() {
        Some(true) => t,
        Some(false) => e,
        None if t.id() == e.id() => t,
        None => match (t.constant(), e.constant()) {
            (Some(true), Some(false)) => c,
            (Some(false), Some(true)) => not(c),
            _ => b(Node::IteB(c, t, e)),
        },
    }
}

pub fn ite_r(c: B, t: R, e: R) -> R {
    match c.constant() {
        Some(true) => t,
        Some(false) => e,
        None if t.id() == e.id() => t,
        None => match (t.constant(), e.constant()) {
            (Some(x), Some(y)) if x == y => t,
            _ => r(Node::IteR(c, t, e)),
        },
    }
}

pub fn add(xs: impl IntoIterator<Item = R>) -> R {
    let mut konst = 0.0;
    let mut out = Vec::new();
    for x in xs {
        match x.node() {
            Node::RealConst(v) => konst += v,
            Node::Add(inner) => {
                for y in inner {
                    match y.constant() {
                        Some(v) => konst += v,
                        None => out.push(y.clone()),
                    }
                }
            }
            _ => out.push(x),
        }
    }
    if konst != 0.0 || out.is_empty() {
        out.push(real(konst));
    }
    if out.len() == 1 {
        return out.pop().unwrap_or_else(|| real(0.0));
    }
    r(Node::Add(out))
}

pub fn neg(x: R) -> R {
    match x.node() {
        Node::RealConst(v) => real(-v),
        Node::Neg(inner) => inner.clone(),
        _ => r(Node::Neg(x)),
    }
}

pub fn sub(a: R, c: R) -> R {
    add([a, neg(c)])
}

pub fn mul(a: R, c: R) -> R {
    match (a.constant(), c.constant()) {
        (Some(x), Some(y)) => real(x * y),
        (Some(1.0), _) => c,
        (_, Some(1.0)) => a,
        (Some(z), _) | (_, Some(z)) if z == 0.0 => real(0.0),
        _ => r(Node::Mul(a, c)),
    }
}

pub fn div(a: R, c: R) -> R {
    match (a.constant(), c.constant()) {
        (Some(x), Some(y)) if y != 0.0 => real(x / y),
        (_, Some(1.0)) => a,
        _ => r(Node::Div(a, c)),
    }
}

pub fn eq(a: R, c: R) -> B {
    match (a.constant(), c.constant()) {
        (Some(x), Some(y)) => bool_const(x == y),
        _ if a.id() == c.id() => tt(),
        _ => b(Node::EqR(a, c)),
    }
}

/// `x` when `t` is `abs(x)` as [`abs`] builds it.
fn abs_arg(t: &R) -> Option<R> {
    match t.node() {
        Node::IteR(cond, x, nx) => match (cond.node(), nx.node()) {
            (Node::Le(zero, y), Node::Neg(z))
                if zero.constant() == Some(0.0) && y.id() == x.id() && z.id() == x.id() =>
            {
                Some(x.clone())
            }
            _ => None,
        },
        _ => None,
    }
}

/// Comparisons with `abs` become linear without case splits: `|x| ≤ c` is
/// `x ≤ c ∧ −x ≤ c`, and `c ≤ |x|` is `c ≤ x ∨ c ≤ −x` (the solver then
/// has no if-then-else to split on).
fn cmp_abs(a: &R, c: &R, strict: bool) -> Option<B> {
    let op = |l: R, r: R| if strict { lt(l, r) } else { le(l, r) };
    if let Some(x) = abs_arg(a) {
        return Some(and([op(x.clone(), c.clone()), op(neg(x), c.clone())]));
    }
    if let Some(x) = abs_arg(c) {
        return Some(or([op(a.clone(), x.clone()), op(a.clone(), neg(x))]));
    }
    None
}

pub fn lt(a: R, c: R) -> B {
    if let Some(b) = cmp_abs(&a, &c, true) {
        return b;
    }
    match (a.constant(), c.constant()) {
        (Some(x), Some(y)) => bool_const(x < y),
        _ if a.id() == c.id() => ff(),
        _ => b(Node::Lt(a, c)),
    }
}

pub fn le(a: R, c: R) -> B {
    if let Some(b) = cmp_abs(&a, &c, false) {
        return b;
    }
    match (a.constant(), c.constant()) {
        (Some(x), Some(y)) => bool_const(x <= y),
        _ if a.id() == c.id() => tt(),
        _ => b(Node::Le(a, c)),
    }
}

pub fn gt(a: R, c: R) -> B {
    lt(c, a)
}

pub fn ge(a: R, c: R) -> B {
    le(c, a)
}

pub fn abs(x: R) -> R {
    match x.constant() {
        Some(v) => real(v.abs()),
        // Built directly (not through `ite_r`/`ge`), so that `abs_arg` can
        // recognise it.
        None => r(Node::IteR(
            b(Node::Le(real(0.0), x.clone())),
            x.clone(),
            neg(x),
        )),
    }
}

pub fn min(a: R, c: R) -> R {
    ite_r(le(a.clone(), c.clone()), a, c)
}

pub fn max(a: R, c: R) -> R {
    ite_r(ge(a.clone(), c.clone()), a, c)
}

// ------------------------------------------------------------------ evaluation

/// Values of variables, as a model gives them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Assignment {
    pub reals: BTreeMap<String, f64>,
    pub bools: BTreeMap<String, bool>,
    /// The same reals as exact rationals, where the solver gave them so.
    pub exact: BTreeMap<String, Rat>,
}

/// Evaluate terms under an assignment (missing variables are 0 / false),
/// memoising shared nodes. Comparisons allow `tol` of rounding, since the
/// solver's exact rationals come back as floats.
///
/// INVARIANT: the memo tables keep the nodes they are keyed by alive, so a
/// node address is never reused for another term while they exist.
pub struct Evaluator<'a> {
    pub assignment: &'a Assignment,
    pub tol: f64,
    bools: std::collections::HashMap<usize, (Arc<Node>, bool)>,
    reals: std::collections::HashMap<usize, (Arc<Node>, f64)>,
}

impl<'a> Evaluator<'a> {
    pub fn new(assignment: &'a Assignment, tol: f64) -> Evaluator<'a> {
        Evaluator {
            assignment,
            tol,
            bools: Default::default(),
            reals: Default::default(),
        }
    }

    pub fn bool(&mut self, t: &B) -> bool {
        if let Some((_, v)) = self.bools.get(&t.id()) {
            return *v;
        }
        let v = match t.node() {
            Node::BoolConst(v) => *v,
            Node::BoolVar(n) => self.assignment.bools.get(n).copied().unwrap_or(false),
            Node::Not(x) => !self.bool(x),
            Node::And(xs) => xs.iter().all(|x| self.bool(x)),
            Node::Or(xs) => xs.iter().any(|x| self.bool(x)),
            Node::Implies(a, c) => !self.bool(a) || self.bool(c),
            Node::Iff(a, c) => self.bool(a) == self.bool(c),
            Node::IteB(c, x, y) => {
                if self.bool(c) {
                    self.bool(x)
                } else {
                    self.bool(y)
                }
            }
            Node::EqR(a, c) => (self.real(a) - self.real(c)).abs() <= self.tol,
            Node::Lt(a, c) => self.real(a) < self.real(c) + self.tol,
            Node::Le(a, c) => self.real(a) <= self.real(c) + self.tol,
            _ => false,
        };
        self.bools.insert(t.id(), (t.0.clone(), v));
        v
    }

    pub fn real(&mut self, t: &R) -> f64 {
        if let Some((_, v)) = self.reals.get(&t.id()) {
            return *v;
        }
        let v = match t.node() {
            Node::RealConst(v) => *v,
            Node::RealVar(n) => self.assignment.reals.get(n).copied().unwrap_or(0.0),
            Node::IteR(c, x, y) => {
                if self.bool(c) {
                    self.real(x)
                } else {
                    self.real(y)
                }
            }
            Node::Add(xs) => xs.iter().map(|x| self.real(x)).sum(),
            Node::Neg(x) => -self.real(x),
            Node::Mul(a, c) => self.real(a) * self.real(c),
            Node::Div(a, c) => self.real(a) / self.real(c),
            _ => 0.0,
        };
        self.reals.insert(t.id(), (t.0.clone(), v));
        v
    }
}

/// An exact rational with i128 parts (reduced, positive denominator); every
/// operation that would overflow gives `None`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Rat {
    pub num: i128,
    pub den: i128,
}

fn gcd(a: i128, b: i128) -> i128 {
    let (mut a, mut b) = (a.abs(), b.abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a.max(1)
}

impl Rat {
    pub fn new(num: i128, den: i128) -> Option<Rat> {
        if den == 0 {
            return None;
        }
        let g = gcd(num, den);
        let s = if den < 0 { -1 } else { 1 };
        Some(Rat {
            num: s * num / g,
            den: s * den / g,
        })
    }

    /// The shortest decimal that reads back as `v`, exactly.
    pub fn from_f64(v: f64) -> Option<Rat> {
        if !v.is_finite() {
            return None;
        }
        let s = format!("{v}");
        let (neg, s) = match s.strip_prefix('-') {
            Some(r) => (true, r.to_string()),
            None => (false, s),
        };
        let (int, frac) = s.split_once('.').unwrap_or((s.as_str(), ""));
        let digits = format!("{int}{frac}");
        let num: i128 = digits.parse().ok()?;
        let den = 10i128.checked_pow(u32::try_from(frac.len()).ok()?)?;
        Rat::new(if neg { -num } else { num }, den)
    }

    pub(crate) fn add(self, o: Rat) -> Option<Rat> {
        let g = gcd(self.den, o.den);
        let den = (self.den / g).checked_mul(o.den)?;
        let num = self
            .num
            .checked_mul(o.den / g)?
            .checked_add(o.num.checked_mul(self.den / g)?)?;
        Rat::new(num, den)
    }

    pub(crate) fn mul(self, o: Rat) -> Option<Rat> {
        let g1 = gcd(self.num, o.den);
        let g2 = gcd(o.num, self.den);
        Rat::new(
            (self.num / g1).checked_mul(o.num / g2)?,
            (self.den / g2).checked_mul(o.den / g1)?,
        )
    }

    pub(crate) fn neg(self) -> Rat {
        Rat {
            num: -self.num,
            den: self.den,
        }
    }

    fn cmp0(self) -> std::cmp::Ordering {
        self.num.cmp(&0)
    }
}

/// Exact evaluation under an assignment of rationals, for re-checking a
/// solver's model without rounding. `None` when a value is missing or an
/// operation overflows: then the re-check cannot tell.
pub struct Exact<'a> {
    pub assignment: &'a Assignment,
    /// Keeps its keys' nodes alive, as [`Evaluator`] does.
    reals: std::collections::HashMap<usize, (Arc<Node>, Option<Rat>)>,
    /// Shared truth values too: a formula is a DAG, and without this one a
    /// node reached along many paths is evaluated once per path.
    bools: std::collections::HashMap<usize, (Arc<Node>, Option<bool>)>,
}

impl<'a> Exact<'a> {
    pub fn new(assignment: &'a Assignment) -> Exact<'a> {
        Exact {
            assignment,
            reals: Default::default(),
            bools: Default::default(),
        }
    }

    pub fn bool(&mut self, t: &B) -> Option<bool> {
        if let Some((_, v)) = self.bools.get(&t.id()) {
            return *v;
        }
        let v = self.bool_uncached(t);
        self.bools.insert(t.id(), (t.0.clone(), v));
        v
    }

    fn bool_uncached(&mut self, t: &B) -> Option<bool> {
        Some(match t.node() {
            Node::BoolConst(v) => *v,
            Node::BoolVar(n) => *self.assignment.bools.get(n)?,
            Node::Not(x) => !self.bool(x)?,
            Node::And(xs) => {
                let mut unknown = false;
                for x in xs {
                    match self.bool(x) {
                        Some(false) => return Some(false),
                        None => unknown = true,
                        Some(true) => {}
                    }
                }
                if unknown {
                    return None;
                }
                true
            }
            Node::Or(xs) => {
                let mut unknown = false;
                for x in xs {
                    match self.bool(x) {
                        Some(true) => return Some(true),
                        None => unknown = true,
                        Some(false) => {}
                    }
                }
                if unknown {
                    return None;
                }
                false
            }
            Node::Implies(a, c) => !self.bool(a)? || self.bool(c)?,
            Node::Iff(a, c) => self.bool(a)? == self.bool(c)?,
            Node::IteB(c, x, y) => {
                if self.bool(c)? {
                    self.bool(x)?
                } else {
                    self.bool(y)?
                }
            }
            Node::EqR(a, c) | Node::Lt(a, c) | Node::Le(a, c) => {
                let d = self.real(a)?.add(self.real(c)?.neg())?.cmp0();
                match t.node() {
                    Node::EqR(..) => d.is_eq(),
                    Node::Lt(..) => d.is_lt(),
                    _ => d.is_le(),
                }
            }
            _ => return None,
        })
    }

    pub fn real(&mut self, t: &R) -> Option<Rat> {
        if let Some((_, v)) = self.reals.get(&t.id()) {
            return *v;
        }
        let v = (|| -> Option<Rat> {
            Some(match t.node() {
                Node::RealConst(v) => Rat::from_f64(*v)?,
                Node::RealVar(n) => *self.assignment.exact.get(n)?,
                Node::IteR(c, x, y) => {
                    if self.bool(c)? {
                        self.real(x)?
                    } else {
                        self.real(y)?
                    }
                }
                Node::Add(xs) => {
                    let mut acc = Rat::new(0, 1)?;
                    for x in xs {
                        acc = acc.add(self.real(x)?)?;
                    }
                    acc
                }
                Node::Neg(x) => self.real(x)?.neg(),
                Node::Mul(a, c) => self.real(a)?.mul(self.real(c)?)?,
                Node::Div(a, c) => {
                    let d = self.real(c)?;
                    self.real(a)?.mul(Rat::new(d.den, d.num)?)?
                }
                _ => return None,
            })
        })();
        self.reals.insert(t.id(), (t.0.clone(), v));
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constructors_simplify() {
        let x = bool_var("x");
        assert_eq!(and([x.clone(), tt()]), x);
        assert_eq!(and([x.clone(), ff()]).constant(), Some(false));
        assert_eq!(not(not(x.clone())), x);
        assert_eq!(add([real(1.0), real(2.0)]).constant(), Some(3.0));
        assert_eq!(lt(real(1.0), real(2.0)).constant(), Some(true));
        let y = real_var("y");
        assert_eq!(le(y.clone(), y.clone()).constant(), Some(true));
    }

    #[test]
    fn comparisons_with_abs_are_linear() {
        let y = real_var("y");
        let f = le(abs(y.clone()), real(0.5));
        assert!(matches!(f.node(), Node::And(_)), "{f:?}");
        let g = lt(real(0.5), abs(y.clone()));
        assert!(matches!(g.node(), Node::Or(_)), "{g:?}");
        for v in [-1.0, -0.5, 0.0, 0.3, 0.5, 2.0] {
            let mut a = Assignment::default();
            a.reals.insert("y".into(), v);
            assert_eq!(Evaluator::new(&a, 0.0).bool(&f), f64::abs(v) <= 0.5, "{v}");
            assert_eq!(Evaluator::new(&a, 0.0).bool(&g), 0.5 < f64::abs(v), "{v}");
        }
    }

    #[test]
    fn evaluation_follows_the_formula() {
        let y = real_var("y");
        let f = and([gt(abs(y.clone()), real(0.5)), lt(y.clone(), real(0.0))]);
        let mut a = Assignment::default();
        a.reals.insert("y".into(), -1.0);
        assert!(Evaluator::new(&a, 0.0).bool(&f));
        a.reals.insert("y".into(), 1.0);
        assert!(!Evaluator::new(&a, 0.0).bool(&f));
    }
}
