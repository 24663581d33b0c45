//! The encoder and the solver: the only code that talks to z3.
//!
//! One z3 context per `solve_all` call; the base assertions are asserted
//! once, each query in its own `push`/`pop`. (z3's models depend on the
//! history of the context they come from, so a fresh one keeps every
//! counterexample independent of what was asked before.) Queries whose only
//! use is their verdict, never a model or a core (the combined queries of
//! the fast paths), go to [`solve_verdicts`] instead: the thread's own
//! context, made once per thread and reused by every call and every file.
//! A query holds when its assertions are unsatisfiable. `unknown` (a
//! timeout, or a model that fails its re-check) is reported as such and
//! never as success.

use crate::term::{Assignment, Exact, FxMap, Node, Rat, B, R};
use std::collections::{BTreeSet, HashMap};
use std::time::{Duration, Instant};
use z3::ast::{Bool, Int, Real};

/// An assertion with a name, so an unsat core can say which facts clash.
#[derive(Debug, Clone)]
pub struct Tracked {
    pub label: String,
    pub term: B,
}

/// One property: it holds when `tracked` ∪ `assertions` (with the base) is
/// unsatisfiable.
#[derive(Debug, Clone)]
pub struct Query {
    pub name: String,
    pub assertions: Vec<B>,
    pub tracked: Vec<Tracked>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Unsatisfiable: the property holds. `core` names the tracked
    /// assertions that were needed.
    Holds { core: Vec<String> },
    /// Satisfiable: a counterexample.
    Fails { model: Assignment },
    /// The solver could not decide.
    Unknown { reason: String },
}

#[derive(Debug, Clone)]
pub struct Outcome {
    pub verdict: Verdict,
    /// The query as SMT-LIB, when asked for (`--dump-smt`).
    pub smt2: Option<String>,
    pub elapsed: Duration,
}

#[derive(Debug, Clone, Copy)]
pub struct SolverOptions {
    /// Time limit of one query.
    pub timeout_ms: u64,
    pub dump_smt: bool,
    /// Time limit of the whole verification of one file (encoding and every
    /// query); what is left unverified when it runs out is U0001.
    pub budget_ms: u64,
    /// When the budget runs out: set by the driver when a file's
    /// verification starts ([`SolverOptions::started`]).
    pub deadline: Option<Instant>,
}

/// The default total verification budget of one file, in milliseconds.
pub const DEFAULT_BUDGET_MS: u64 = 20_000;

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            timeout_ms: 2000,
            dump_smt: false,
            budget_ms: DEFAULT_BUDGET_MS,
            deadline: None,
        }
    }
}

impl SolverOptions {
    /// The options with the budget's clock started now.
    pub fn started(self) -> SolverOptions {
        SolverOptions {
            deadline: Instant::now().checked_add(Duration::from_millis(self.budget_ms)),
            ..self
        }
    }

    /// Whether the file's budget is spent.
    pub fn spent(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }

    /// The reason given for what the budget left unverified.
    pub fn spent_reason(&self) -> String {
        format!(
            "the verification budget of this file ({} ms, `--budget-ms`) is spent",
            self.budget_ms
        )
    }
}

/// Exact rational for the shortest decimal that reads back as `v`.
fn decimal(v: f64) -> (String, String) {
    let s = format!("{v}");
    let (neg, s) = match s.strip_prefix('-') {
        Some(rest) => (true, rest.to_string()),
        None => (false, s),
    };
    let (int, frac) = s.split_once('.').unwrap_or((s.as_str(), ""));
    let mut num: String = format!("{int}{frac}").trim_start_matches('0').to_string();
    if num.is_empty() {
        num = "0".into();
    }
    if neg && num != "0" {
        num.insert(0, '-');
    }
    let den = format!("1{}", "0".repeat(frac.len()));
    (num, den)
}

fn zero() -> Real {
    Real::from_int(&Int::from_i64(0))
}

/// INVARIANT: the memo tables keep their keys' nodes alive (see
/// `term::Evaluator`).
#[derive(Default)]
struct Encoder {
    bools: FxMap<usize, (B, Bool)>,
    reals: FxMap<usize, (R, Real)>,
    /// Constants by bit pattern and variables by name: the same z3 terms
    /// (z3 shares equal terms), without parsing a numeral or making a
    /// symbol again for each of the many nodes that repeat them.
    consts: FxMap<u64, Real>,
    real_vars: HashMap<String, Real>,
    bool_vars: HashMap<String, Bool>,
    /// Whether to use those three (only in the shared context: elsewhere
    /// the terms are made as they always were, see `solve_in_context`).
    cache: bool,
}

impl Encoder {
    fn bool(&mut self, t: &B) -> Bool {
        if let Some((_, x)) = self.bools.get(&t.id()) {
            return x.clone();
        }
        let out = match t.node() {
            Node::BoolConst(v) => Bool::from_bool(*v),
            Node::BoolVar(n) if !self.cache => Bool::new_const(n.as_str()),
            Node::BoolVar(n) => match self.bool_vars.get(n) {
                Some(v) => v.clone(),
                None => {
                    let v = Bool::new_const(n.as_str());
                    self.bool_vars.insert(n.clone(), v.clone());
                    v
                }
            },
            Node::Not(x) => self.bool(x).not(),
            Node::And(xs) => {
                let v: Vec<Bool> = xs.iter().map(|x| self.bool(x)).collect();
                Bool::and(&v)
            }
            Node::Or(xs) => {
                let v: Vec<Bool> = xs.iter().map(|x| self.bool(x)).collect();
                Bool::or(&v)
            }
            Node::Implies(a, c) => self.bool(a).implies(self.bool(c)),
            Node::Iff(a, c) => self.bool(a).iff(self.bool(c)),
            Node::IteB(c, x, y) => self.bool(c).ite(&self.bool(x), &self.bool(y)),
            Node::EqR(a, c) => self.real(a).eq(self.real(c)),
            Node::Lt(a, c) => self.real(a).lt(self.real(c)),
            Node::Le(a, c) => self.real(a).le(self.real(c)),
            // Real-sorted nodes never sit in a B (the constructors see to it).
            _ => Bool::from_bool(false),
        };
        self.bools.insert(t.id(), (t.clone(), out.clone()));
        out
    }

    fn real(&mut self, t: &R) -> Real {
        if let Some((_, x)) = self.reals.get(&t.id()) {
            return x.clone();
        }
        let out = match t.node() {
            Node::RealConst(v) if !self.cache => {
                let (n, d) = decimal(*v);
                Real::from_rational_str(&n, &d).unwrap_or_else(zero)
            }
            Node::RealVar(n) if !self.cache => Real::new_const(n.as_str()),
            Node::RealConst(v) => match self.consts.get(&v.to_bits()) {
                Some(x) => x.clone(),
                None => {
                    let (n, d) = decimal(*v);
                    let x = Real::from_rational_str(&n, &d).unwrap_or_else(zero);
                    self.consts.insert(v.to_bits(), x.clone());
                    x
                }
            },
            Node::RealVar(n) => match self.real_vars.get(n) {
                Some(x) => x.clone(),
                None => {
                    let x = Real::new_const(n.as_str());
                    self.real_vars.insert(n.clone(), x.clone());
                    x
                }
            },
            Node::IteR(c, x, y) => self.bool(c).ite(&self.real(x), &self.real(y)),
            Node::Add(xs) => {
                let v: Vec<Real> = xs.iter().map(|x| self.real(x)).collect();
                Real::add(&v)
            }
            Node::Neg(x) => self.real(x).unary_minus(),
            Node::Mul(a, c) => Real::mul(&[self.real(a), self.real(c)]),
            Node::Div(a, c) => self.real(a).div(self.real(c)),
            _ => zero(),
        };
        self.reals.insert(t.id(), (t.clone(), out.clone()));
        out
    }
}

/// Names of the variables in terms.
fn collect_vars(terms: &[&B]) -> (BTreeSet<String>, BTreeSet<String>) {
    fn walk_b(
        t: &B,
        seen: &mut BTreeSet<usize>,
        rs: &mut BTreeSet<String>,
        bs: &mut BTreeSet<String>,
    ) {
        if !seen.insert(t.id()) {
            return;
        }
        match t.node() {
            Node::BoolVar(n) => {
                bs.insert(n.clone());
            }
            Node::Not(x) => walk_b(x, seen, rs, bs),
            Node::And(xs) | Node::Or(xs) => xs.iter().for_each(|x| walk_b(x, seen, rs, bs)),
            Node::Implies(a, c) | Node::Iff(a, c) => {
                walk_b(a, seen, rs, bs);
                walk_b(c, seen, rs, bs);
            }
            Node::IteB(c, x, y) => {
                walk_b(c, seen, rs, bs);
                walk_b(x, seen, rs, bs);
                walk_b(y, seen, rs, bs);
            }
            Node::EqR(a, c) | Node::Lt(a, c) | Node::Le(a, c) => {
                walk_r(a, seen, rs, bs);
                walk_r(c, seen, rs, bs);
            }
            _ => {}
        }
    }
    fn walk_r(
        t: &R,
        seen: &mut BTreeSet<usize>,
        rs: &mut BTreeSet<String>,
        bs: &mut BTreeSet<String>,
    ) {
        if !seen.insert(t.id()) {
            return;
        }
        match t.node() {
            Node::RealVar(n) => {
                rs.insert(n.clone());
            }
            Node::IteR(c, x, y) => {
                walk_b(c, seen, rs, bs);
                walk_r(x, seen, rs, bs);
                walk_r(y, seen, rs, bs);
            }
            Node::Add(xs) => xs.iter().for_each(|x| walk_r(x, seen, rs, bs)),
            Node::Neg(x) => walk_r(x, seen, rs, bs),
            Node::Mul(a, c) | Node::Div(a, c) => {
                walk_r(a, seen, rs, bs);
                walk_r(c, seen, rs, bs);
            }
            _ => {}
        }
    }
    let mut seen = BTreeSet::new();
    let mut rs = BTreeSet::new();
    let mut bs = BTreeSet::new();
    for t in terms {
        walk_b(t, &mut seen, &mut rs, &mut bs);
    }
    (rs, bs)
}

/// Decide every query in one context. Base assertions hold in all of them.
pub fn solve_all(base: &[Tracked], queries: &[Query], opts: SolverOptions) -> Vec<Outcome> {
    let mut cfg = z3::Config::new();
    cfg.set_timeout_msec(opts.timeout_ms);
    z3::with_z3_config(&cfg, || solve_in_context(base, queries, opts, false))
}

/// Decide queries whose verdict is all that is used (no model, no core
/// shown): in the thread's own z3 context (`z3::Context::thread_local`),
/// made once per thread, and with the encoder sharing constants and
/// variables; without tracking literals (a `Holds` here has an empty core)
/// and, for one query, without a push. The per-query limit is a solver
/// parameter, set for every query. A `Fails` model here must never be
/// shown: it depends on what the thread asked before.
pub fn solve_verdicts(base: &[Tracked], queries: &[Query], opts: SolverOptions) -> Vec<Outcome> {
    solve_in_context(base, queries, opts, true)
}

/// `shared`: the thread's context and the encoder's caches (see
/// [`solve_verdicts`]); otherwise exactly what each fresh context has always
/// been given, so that its models stay as they were.
fn solve_in_context(
    base: &[Tracked],
    queries: &[Query],
    opts: SolverOptions,
    shared: bool,
) -> Vec<Outcome> {
    {
        // Everything grasp asks is linear real arithmetic without quantifiers.
        let solver = z3::Solver::new_for_logic("QF_LRA").unwrap_or_default();
        // The second arithmetic solver is the faster one on these queries
        // (measured on the bundled 18-step example: about a third less).
        let mut params = z3::Params::new();
        params.set_u32("arith.solver", 2);
        if shared {
            params.set_u32(
                "timeout",
                u32::try_from(opts.timeout_ms).unwrap_or(u32::MAX),
            );
        }
        solver.set_params(&params);
        let mut enc = Encoder {
            cache: shared,
            ..Encoder::default()
        };
        // Tracking literals give unsat cores; a verdict alone needs none
        // (and a solver that asks nothing else of one query needs no
        // push either): the same formulas, asserted plainly.
        let track = !shared || opts.dump_smt;
        let scoped = !shared || queries.len() > 1;
        let mut labels: HashMap<String, String> = HashMap::new();
        for (i, t) in base.iter().enumerate() {
            if track {
                let p = format!("base{i}");
                labels.insert(p.clone(), t.label.clone());
                solver.assert_and_track(enc.bool(&t.term), &Bool::new_const(p.as_str()));
            } else {
                solver.assert(enc.bool(&t.term));
            }
        }
        let mut out = Vec::with_capacity(queries.len());
        for q in queries {
            let start = Instant::now();
            // Within the file's budget: each query gets what is left, at
            // most its own limit; none once it is spent.
            if let Some(deadline) = opts.deadline {
                let left = deadline.saturating_duration_since(start);
                if left.is_zero() {
                    out.push(Outcome {
                        verdict: Verdict::Unknown {
                            reason: opts.spent_reason(),
                        },
                        smt2: None,
                        elapsed: Duration::ZERO,
                    });
                    continue;
                }
                let ms = u64::try_from(left.as_millis()).unwrap_or(u64::MAX).max(1);
                let mut p = z3::Params::new();
                p.set_u32(
                    "timeout",
                    u32::try_from(ms.min(opts.timeout_ms)).unwrap_or(u32::MAX),
                );
                solver.set_params(&p);
            }
            if scoped {
                solver.push();
            }
            let mut qlabels = labels.clone();
            for (i, t) in q.tracked.iter().enumerate() {
                if track {
                    let p = format!("q{i}");
                    qlabels.insert(p.clone(), t.label.clone());
                    solver.assert_and_track(enc.bool(&t.term), &Bool::new_const(p.as_str()));
                } else {
                    solver.assert(enc.bool(&t.term));
                }
            }
            for a in &q.assertions {
                solver.assert(enc.bool(a));
            }
            // The tracking literals must be asserted too, or the file would
            // be trivially satisfiable by switching the assumptions off.
            let smt2 = opts.dump_smt.then(|| {
                let mut lits: Vec<&String> = qlabels.keys().collect();
                lits.sort();
                let asserts: String = lits.iter().map(|l| format!("(assert {l})\n")).collect();
                let text = solver.to_smt2();
                let body = text.trim_end().strip_suffix("(check-sat)").unwrap_or(&text);
                format!(
                    "; grasp query: {}\n; unsat means the property holds\n{body}{asserts}(check-sat)\n",
                    q.name
                )
            });
            let verdict = match solver.check() {
                z3::SatResult::Unsat if !track => Verdict::Holds { core: Vec::new() },
                z3::SatResult::Unsat => {
                    let mut core: Vec<String> = solver
                        .get_unsat_core()
                        .iter()
                        .filter_map(|c| qlabels.get(&c.to_string()).cloned())
                        .collect();
                    core.sort();
                    core.dedup();
                    Verdict::Holds { core }
                }
                z3::SatResult::Sat => match solver.get_model() {
                    Some(model) => {
                        let mut terms: Vec<&B> = base.iter().map(|t| &t.term).collect();
                        terms.extend(q.tracked.iter().map(|t| &t.term));
                        terms.extend(q.assertions.iter());
                        let (rs, bs) = collect_vars(&terms);
                        let mut a = Assignment::default();
                        for n in rs {
                            let value = model.eval(&Real::new_const(n.as_str()), true);
                            let v = value.as_ref().map(|x| x.approx_f64()).unwrap_or(0.0);
                            if let Some((num, den)) = value.as_ref().and_then(|x| x.as_rational()) {
                                if let Some(r) = Rat::new(num.into(), den.into()) {
                                    a.exact.insert(n.clone(), r);
                                }
                            }
                            a.reals.insert(n, v);
                        }
                        for n in bs {
                            let v = model
                                .eval(&Bool::new_const(n.as_str()), true)
                                .and_then(|x| x.as_bool())
                                .unwrap_or(false);
                            a.bools.insert(n, v);
                        }
                        recheck(a, &terms)
                    }
                    None => Verdict::Unknown {
                        reason: "the solver reported a counterexample but gave no model".into(),
                    },
                },
                // Cut short by the file's budget rather than its own limit.
                z3::SatResult::Unknown if opts.spent() => Verdict::Unknown {
                    reason: opts.spent_reason(),
                },
                z3::SatResult::Unknown => Verdict::Unknown {
                    reason: solver
                        .get_reason_unknown()
                        .unwrap_or_else(|| "unknown".into()),
                },
            };
            if scoped {
                solver.pop(1);
            }
            out.push(Outcome {
                verdict,
                smt2,
                elapsed: start.elapsed(),
            });
        }
        out
    }
}

/// Never trust a model blindly: in debug builds every model must satisfy
/// every assertion under our own evaluator.
fn recheck(a: Assignment, terms: &[&B]) -> Verdict {
    if cfg!(debug_assertions) {
        // Exactly, in rationals; where a value is not a small rational the
        // re-check cannot tell (`None`), and only a clear `false` means the
        // model is wrong.
        let mut ev = Exact::new(&a);
        if let Some(bad) = terms.iter().position(|t| ev.bool(t) == Some(false)) {
            return Verdict::Unknown {
                reason: format!("the solver's model failed its re-check at assertion {bad}"),
            };
        }
    }
    Verdict::Fails { model: a }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::term::*;

    #[test]
    fn decimals_are_exact() {
        assert_eq!(decimal(0.1), ("1".into(), "10".into()));
        assert_eq!(decimal(-0.25), ("-25".into(), "100".into()));
        assert_eq!(decimal(3.0), ("3".into(), "1".into()));
        assert_eq!(decimal(0.0), ("0".into(), "1".into()));
    }

    #[test]
    fn holds_fails_and_cores() {
        let x = real_var("x");
        let base = vec![Tracked {
            label: "x is positive".into(),
            term: gt(x.clone(), real(0.0)),
        }];
        let holds = Query {
            name: "x > -1".into(),
            assertions: vec![not(gt(x.clone(), real(-1.0)))],
            tracked: vec![],
        };
        let fails = Query {
            name: "x > 1".into(),
            assertions: vec![not(gt(x.clone(), real(1.0)))],
            tracked: vec![],
        };
        let out = solve_all(&base, &[holds, fails], SolverOptions::default());
        assert_eq!(
            out[0].verdict,
            Verdict::Holds {
                core: vec!["x is positive".into()]
            }
        );
        match &out[1].verdict {
            Verdict::Fails { model } => {
                let v = model.reals["x"];
                assert!(v > 0.0 && v <= 1.0, "{v}");
            }
            other => panic!("{other:?}"),
        }
    }
}
