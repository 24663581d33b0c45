//! The encoder and the solver: the only code that talks to z3.
//!
//! One z3 context per `solve_all` call; the base assertions are asserted
//! once, each query in its own `push`/`pop`. (z3's models depend on the
//! history of the context they come from, so a fresh one keeps every
//! counterexample independent of what was asked before.) Queries whose only
//! use is their verdict, never a model or a core (the combined queries of
//! the fast paths), go to [`solve_verdicts`] instead: the thread's own
//! context, made once per thread and reused by every call and every file.
//! z3 itself is opened at the first query ([`libz3`]); where it cannot be,
//! every query is `unknown` with the reason.
//! A query holds when its assertions are unsatisfiable. `unknown` (a
//! timeout, or a model that fails its re-check) is reported as such and
//! never as success.

use crate::libz3::{self, Ast, Context, Error, Model, Sat, Solver};
use crate::term::{Assignment, Exact, FxMap, Node, Rat, B, R};
use std::collections::{BTreeSet, HashMap};
use std::rc::Rc;
use std::time::{Duration, Instant};

/// An assertion with a name, so an unsat core can say which facts clash.
#[derive(Debug, Clone)]
pub struct Tracked {
    /// What the assertion says, in words: how an unsat core names it.
    pub label: String,
    /// The asserted formula.
    pub term: B,
}

/// One property: it holds when `tracked` ∪ `assertions` (with the base) is
/// unsatisfiable.
#[derive(Debug, Clone)]
pub struct Query {
    /// What the property is, in words: the header of its SMT-LIB text and the diagnostics.
    pub name: String,
    /// Formulas asserted without a label, which no unsat core names.
    pub assertions: Vec<B>,
    /// Formulas asserted with their labels, which an unsat core can name.
    pub tracked: Vec<Tracked>,
}

/// What the solver found of one [`Query`].
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Unsatisfiable: the property holds. `core` names the tracked
    /// assertions that were needed.
    Holds {
        /// The labels of the tracked assertions (base and query) in z3's unsat core, sorted;
        /// empty when they were asserted untracked or no solver was asked.
        core: Vec<String>,
    },
    /// Satisfiable: a counterexample.
    Fails {
        /// The values of the variables in a counterexample: z3's model, the scene on the
        /// plan's fast path, or empty where a demonstration's query is decided without z3.
        model: Assignment,
    },
    /// The solver could not decide.
    Unknown {
        /// Why: z3's reason or error, the spent budget, a model that failed its re-check, or
        /// why z3 could not be loaded.
        reason: String,
    },
}

/// The result of one [`Query`]: its verdict, its SMT-LIB text and its time.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The verdict on the query.
    pub verdict: Verdict,
    /// The query as SMT-LIB, when asked for (`--dump-smt`).
    pub smt2: Option<String>,
    /// The wall-clock time of deciding the query (encoding it and the check); zero when it was
    /// not given to z3.
    pub elapsed: Duration,
}

/// How queries are given to z3: time limits and whether to keep their SMT-LIB text.
#[derive(Debug, Clone, Copy)]
pub struct SolverOptions {
    /// Time limit of one query.
    pub timeout_ms: u64,
    /// Keep each query's SMT-LIB text in its [`Outcome`] (`--dump-smt`).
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

/// INVARIANT: the memo tables keep their keys' nodes alive (see
/// `term::Evaluator`).
struct Encoder {
    ctx: Rc<Context>,
    bools: FxMap<usize, (B, Ast)>,
    reals: FxMap<usize, (R, Ast)>,
    /// Constants by bit pattern and variables by name: the same z3 terms
    /// (z3 shares equal terms), without parsing a numeral or making a
    /// symbol again for each of the many nodes that repeat them.
    consts: FxMap<u64, Ast>,
    real_vars: HashMap<String, Ast>,
    bool_vars: HashMap<String, Ast>,
    /// Whether to use those three (only in the shared context: elsewhere
    /// the terms are made as they always were, see `solve_in_context`).
    cache: bool,
}

impl Encoder {
    fn new(ctx: Rc<Context>, cache: bool) -> Encoder {
        Encoder {
            ctx,
            bools: FxMap::default(),
            reals: FxMap::default(),
            consts: FxMap::default(),
            real_vars: HashMap::new(),
            bool_vars: HashMap::new(),
            cache,
        }
    }

    fn bools(&mut self, xs: &[B]) -> Result<Vec<Ast>, Error> {
        xs.iter().map(|x| self.bool(x)).collect()
    }

    fn bool(&mut self, t: &B) -> Result<Ast, Error> {
        if let Some((_, x)) = self.bools.get(&t.id()) {
            return Ok(x.clone());
        }
        let z = self.ctx.clone();
        let out = match t.node() {
            Node::BoolConst(v) => z.bool_const(*v)?,
            Node::BoolVar(n) if !self.cache => z.bool_var(n)?,
            Node::BoolVar(n) => match self.bool_vars.get(n) {
                Some(v) => v.clone(),
                None => {
                    let v = z.bool_var(n)?;
                    self.bool_vars.insert(n.clone(), v.clone());
                    v
                }
            },
            Node::Not(x) => z.not(&self.bool(x)?)?,
            Node::And(xs) => z.and(&self.bools(xs)?)?,
            Node::Or(xs) => z.or(&self.bools(xs)?)?,
            Node::Implies(a, c) => z.implies(&self.bool(a)?, &self.bool(c)?)?,
            Node::Iff(a, c) => z.iff(&self.bool(a)?, &self.bool(c)?)?,
            Node::IteB(c, x, y) => z.ite(&self.bool(c)?, &self.bool(x)?, &self.bool(y)?)?,
            Node::EqR(a, c) => z.eq(&self.real(a)?, &self.real(c)?)?,
            Node::Lt(a, c) => z.lt(&self.real(a)?, &self.real(c)?)?,
            Node::Le(a, c) => z.le(&self.real(a)?, &self.real(c)?)?,
            // Real-sorted nodes never sit in a B (the constructors see to it).
            _ => z.bool_const(false)?,
        };
        self.bools.insert(t.id(), (t.clone(), out.clone()));
        Ok(out)
    }

    fn constant(&self, v: f64) -> Result<Ast, Error> {
        let (n, d) = decimal(v);
        self.ctx.rational(&n, &d).or_else(|_| self.ctx.real_zero())
    }

    fn real(&mut self, t: &R) -> Result<Ast, Error> {
        if let Some((_, x)) = self.reals.get(&t.id()) {
            return Ok(x.clone());
        }
        let z = self.ctx.clone();
        let out = match t.node() {
            Node::RealConst(v) if !self.cache => self.constant(*v)?,
            Node::RealVar(n) if !self.cache => z.real_var(n)?,
            Node::RealConst(v) => match self.consts.get(&v.to_bits()) {
                Some(x) => x.clone(),
                None => {
                    let x = self.constant(*v)?;
                    self.consts.insert(v.to_bits(), x.clone());
                    x
                }
            },
            Node::RealVar(n) => match self.real_vars.get(n) {
                Some(x) => x.clone(),
                None => {
                    let x = z.real_var(n)?;
                    self.real_vars.insert(n.clone(), x.clone());
                    x
                }
            },
            Node::IteR(c, x, y) => z.ite(&self.bool(c)?, &self.real(x)?, &self.real(y)?)?,
            Node::Add(xs) => {
                let v = xs
                    .iter()
                    .map(|x| self.real(x))
                    .collect::<Result<Vec<_>, _>>()?;
                z.add(&v)?
            }
            Node::Neg(x) => z.unary_minus(&self.real(x)?)?,
            Node::Mul(a, c) => z.mul(&[self.real(a)?, self.real(c)?])?,
            Node::Div(a, c) => z.div(&self.real(a)?, &self.real(c)?)?,
            _ => z.real_zero()?,
        };
        self.reals.insert(t.id(), (t.clone(), out.clone()));
        Ok(out)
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
    let ctx = Context::new(Some(opts.timeout_ms));
    solve_in_context(ctx, base, queries, opts, false)
}

thread_local! {
    /// The context of [`solve_verdicts`], made at the thread's first such
    /// query.
    static SHARED: std::cell::RefCell<Option<Rc<Context>>> = const { std::cell::RefCell::new(None) };
}

/// Decide queries whose verdict is all that is used (no model, no core
/// shown): in the thread's own z3 context, made once per thread, and with
/// the encoder sharing constants and variables; without tracking literals
/// (a `Holds` here has an empty core) and, for one query, without a push.
/// The per-query limit is a solver parameter, set for every query. A
/// `Fails` model here must never be shown: it depends on what the thread
/// asked before.
pub fn solve_verdicts(base: &[Tracked], queries: &[Query], opts: SolverOptions) -> Vec<Outcome> {
    let ctx = SHARED.with(|shared| {
        let mut shared = shared.borrow_mut();
        if let Some(ctx) = shared.as_ref() {
            return Ok(ctx.clone());
        }
        let ctx = Context::new(None)?;
        *shared = Some(ctx.clone());
        Ok(ctx)
    });
    solve_in_context(ctx, base, queries, opts, true)
}

/// Every query `unknown`, with why z3 could not be asked.
fn unasked(queries: &[Query], reason: &str) -> Vec<Outcome> {
    queries
        .iter()
        .map(|_| Outcome {
            verdict: Verdict::Unknown {
                reason: reason.to_string(),
            },
            smt2: None,
            elapsed: Duration::ZERO,
        })
        .collect()
}

/// `shared`: the thread's context and the encoder's caches (see
/// [`solve_verdicts`]); otherwise exactly what each fresh context has always
/// been given, so that its models stay as they were.
fn solve_in_context(
    ctx: Result<Rc<Context>, Error>,
    base: &[Tracked],
    queries: &[Query],
    opts: SolverOptions,
    shared: bool,
) -> Vec<Outcome> {
    match ctx.and_then(|ctx| Session::start(ctx, base, opts, shared)) {
        Ok(mut session) => queries
            .iter()
            .map(|q| {
                let start = Instant::now();
                let verdict = session
                    .decide(base, q, queries.len() > 1)
                    .unwrap_or_else(|reason| (Verdict::Unknown { reason }, None));
                Outcome {
                    verdict: verdict.0,
                    smt2: verdict.1,
                    elapsed: start.elapsed(),
                }
            })
            .collect(),
        Err(reason) => unasked(queries, &reason),
    }
}

/// A solver with the base asserted, deciding one query after another.
struct Session {
    solver: Solver,
    enc: Encoder,
    opts: SolverOptions,
    shared: bool,
    /// Tracking literals give unsat cores; a verdict alone needs none: the
    /// same formulas, asserted plainly.
    track: bool,
    /// The tracking literals of the base and what each stands for.
    labels: HashMap<String, String>,
}

impl Session {
    fn start(
        ctx: Rc<Context>,
        base: &[Tracked],
        opts: SolverOptions,
        shared: bool,
    ) -> Result<Session, Error> {
        // Everything grasp asks is linear real arithmetic without quantifiers.
        let solver = Solver::new(&ctx, "QF_LRA")?;
        // The second arithmetic solver is the faster one on these queries
        // (measured on the bundled 18-step example: about a third less).
        let mut params = vec![("arith.solver", 2)];
        if shared {
            params.push((
                "timeout",
                u32::try_from(opts.timeout_ms).unwrap_or(u32::MAX),
            ));
        }
        solver.set_params(&params)?;
        let mut session = Session {
            solver,
            enc: Encoder::new(ctx, shared),
            opts,
            shared,
            track: !shared || opts.dump_smt,
            labels: HashMap::new(),
        };
        for (i, t) in base.iter().enumerate() {
            let label = format!("base{i}");
            session.assert(&t.term, session.track.then_some(label.as_str()))?;
            if session.track {
                session.labels.insert(label, t.label.clone());
            }
        }
        Ok(session)
    }

    /// Asserts `t`, tracked by `label` when given.
    fn assert(&mut self, t: &B, label: Option<&str>) -> Result<(), Error> {
        let a = self.enc.bool(t)?;
        match label {
            Some(label) => self.solver.assert_and_track(&a, label),
            None => {
                self.solver.assert(&a);
                Ok(())
            }
        }
    }

    /// The verdict of `q` and, when asked for, its SMT-LIB text. `several`:
    /// other queries follow in this solver (a lone query in the shared
    /// context needs no push).
    fn decide(
        &mut self,
        base: &[Tracked],
        q: &Query,
        several: bool,
    ) -> Result<(Verdict, Option<String>), Error> {
        // Within the file's budget: each query gets what is left, at most
        // its own limit; none once it is spent.
        if let Some(deadline) = self.opts.deadline {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok((
                    Verdict::Unknown {
                        reason: self.opts.spent_reason(),
                    },
                    None,
                ));
            }
            let ms = u64::try_from(left.as_millis()).unwrap_or(u64::MAX).max(1);
            let limit = u32::try_from(ms.min(self.opts.timeout_ms)).unwrap_or(u32::MAX);
            self.solver.set_params(&[("timeout", limit)])?;
        }
        let scoped = !self.shared || several;
        if scoped {
            self.solver.push();
        }
        let result = self.decide_scoped(base, q);
        if scoped {
            self.solver.pop();
        }
        result
    }

    fn decide_scoped(
        &mut self,
        base: &[Tracked],
        q: &Query,
    ) -> Result<(Verdict, Option<String>), Error> {
        let mut qlabels = self.labels.clone();
        for (i, t) in q.tracked.iter().enumerate() {
            let label = format!("q{i}");
            self.assert(&t.term, self.track.then_some(label.as_str()))?;
            if self.track {
                qlabels.insert(label, t.label.clone());
            }
        }
        for a in &q.assertions {
            self.assert(a, None)?;
        }
        // The tracking literals must be asserted too, or the file would be
        // trivially satisfiable by switching the assumptions off.
        let smt2 = self.opts.dump_smt.then(|| {
            let mut lits: Vec<&String> = qlabels.keys().collect();
            lits.sort();
            let asserts: String = lits.iter().map(|l| format!("(assert {l})\n")).collect();
            let text = self.solver.to_smt2();
            let body = text.trim_end().strip_suffix("(check-sat)").unwrap_or(&text);
            format!(
                "; grasp query: {}\n; unsat means the property holds\n{body}{asserts}(check-sat)\n",
                q.name
            )
        });
        let verdict = match self.solver.check() {
            Sat::Unsat if !self.track => Verdict::Holds { core: Vec::new() },
            Sat::Unsat => {
                let mut core: Vec<String> = self
                    .solver
                    .unsat_core()
                    .iter()
                    .filter_map(|c| qlabels.get(c).cloned())
                    .collect();
                core.sort();
                core.dedup();
                Verdict::Holds { core }
            }
            Sat::Sat => match self.solver.model() {
                Some(model) => self.counterexample(&model, base, q)?,
                None => Verdict::Unknown {
                    reason: "the solver reported a counterexample but gave no model".into(),
                },
            },
            // Cut short by the file's budget rather than its own limit.
            Sat::Unknown if self.opts.spent() => Verdict::Unknown {
                reason: self.opts.spent_reason(),
            },
            Sat::Unknown => Verdict::Unknown {
                reason: self
                    .solver
                    .reason_unknown()
                    .unwrap_or_else(|| "unknown".into()),
            },
        };
        Ok((verdict, smt2))
    }

    /// The counterexample in `model`: every variable of the base, the
    /// query's tracked terms and its assertions read from it (exactly where
    /// z3 gives a fraction), then checked again by evaluation (`recheck`).
    fn counterexample(&self, model: &Model, base: &[Tracked], q: &Query) -> Result<Verdict, Error> {
        let mut terms: Vec<&B> = base.iter().map(|t| &t.term).collect();
        terms.extend(q.tracked.iter().map(|t| &t.term));
        terms.extend(q.assertions.iter());
        let (rs, bs) = collect_vars(&terms);
        let mut a = Assignment::default();
        for n in rs {
            let (v, fraction) = model.real(&self.enc.ctx.real_var(&n)?);
            if let Some((num, den)) = fraction {
                if let Some(r) = Rat::new(num.into(), den.into()) {
                    a.exact.insert(n.clone(), r);
                }
            }
            a.reals.insert(n, v);
        }
        for n in bs {
            let v = model.bool(&self.enc.ctx.bool_var(&n)?).unwrap_or(false);
            a.bools.insert(n, v);
        }
        Ok(recheck(a, &terms))
    }
}

/// Whether z3 can be loaded here, and if not why (see [`libz3`]).
pub fn z3_available() -> Result<(), String> {
    libz3::available()
}

/// The help of a `U0001` whose query was `unknown` for `reason`: what that
/// means, and `tuning`, what to try. Where z3 could not be loaded at all,
/// the reason says so and how to fix it, and tuning would mislead.
pub fn unknown_help(reason: &str, meaning: &str, tuning: Option<&str>) -> String {
    match (libz3::available(), tuning) {
        (Err(_), _) => format!("{reason}; {meaning}"),
        (Ok(()), Some(tuning)) => format!("z3 said `unknown` ({reason}); {meaning}; {tuning}"),
        (Ok(()), None) => format!("z3 said `unknown` ({reason}); {meaning}"),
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
