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
use grasp_compiler::diagnostic::{sort_diagnostics, Diagnostic};
use grasp_compiler::ir::{Demo, DemoStep, Fact, Program};
use grasp_compiler::resolve::{ActionInfo, ActionSpace, Env, ParamInfo, Ty, INTRINSICS};
use grasp_compiler::source::Span;
use grasp_compiler::syntax::ast::{BinOp, Expr, Ident, Name, Quantifier, UnOp};
use std::collections::{BTreeSet, HashMap, HashSet};
use std::fmt::Write as _;
use std::rc::Rc;
use std::time::Duration;

pub mod findings;
mod formula;
mod ground;
mod query;
mod report;
mod search;

use findings::{ActionPart, Declared, DemoFinding, FactAt};
use formula::*;
use ground::*;
use query::*;
use report::*;
use search::*;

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

use crate::term::Fx;

type FxMap<K, V> = HashMap<K, V, std::hash::BuildHasherDefault<Fx>>;
type FxSet<K> = HashSet<K, std::hash::BuildHasherDefault<Fx>>;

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
        let cx = (program, ents, prefix.as_str());
        let mut prev: Option<&DemoStep> = None;
        for (i, step) in demo.steps.iter().enumerate() {
            add_step_checks(&mut b, &mut vocab, cx, (d, i), step, prev);
            prev = Some(step);
        }
    }
    let verdicts = solve(&mut b, opts, &mut report);
    report_checks(program, &vocab, &b, &verdicts, &mut report);
    sort_diagnostics(&mut report.diagnostics);
    report
}

/// What the checks of one demonstration share: the program, the
/// demonstration's entities and its variables' prefix.
type DemoCx<'c, 'p> = (&'p Program, &'c Entities<'p>, &'c str);

/// The checks of timestep `i` of demonstration `d` (`step`, after
/// `prev`): each state alone (E0601), the previous end with this start
/// (E0602), the action's precondition and effect (E0604, E0603).
fn add_step_checks<'p>(
    b: &mut Builder,
    vocab: &mut Vocab<'p>,
    (program, ents, prefix): DemoCx<'_, 'p>,
    (d, i): (usize, usize),
    step: &'p DemoStep,
    prev: Option<&'p DemoStep>,
) {
    let action = step.action.as_ref().filter(|a| !a.negated).and_then(|a| {
        let f = vocab.action(&a.predicate)?;
        (f.info.params.len() == a.args.len()).then(|| StepAction {
            args: a.args.iter().map(|x| ents.id(x)).collect(),
            f,
        })
    });
    let vocab: &Vocab<'p> = vocab;
    let mut add = |kind, instant, groups: &[(Role, &[Fact])], part| {
        b.add(
            program,
            vocab,
            ents,
            ask(prefix, (d, i, kind), instant, groups, part),
        );
    };
    if !step.start.is_empty() {
        let start = [(Role::Start, step.start.as_slice())];
        add(Kind::State { end: false }, i, &start, None);
    }
    if !step.end.is_empty() {
        let end = [(Role::End, step.end.as_slice())];
        add(Kind::State { end: true }, i + 1, &end, None);
    }
    if let Some(p) = prev.filter(|p| !p.end.is_empty() && !step.start.is_empty()) {
        let meeting = [
            (Role::End, p.end.as_slice()),
            (Role::Start, step.start.as_slice()),
        ];
        add(Kind::Connect, i, &meeting, None);
    }
    if let Some(a) = &action {
        if !a.f.pre.is_empty() && !step.start.is_empty() {
            let start = [(Role::Start, step.start.as_slice())];
            add(Kind::Pre, i, &start, Some((a, Role::Pre)));
        }
        if !a.f.effect.is_empty() && !step.end.is_empty() {
            let end = [(Role::End, step.end.as_slice())];
            add(Kind::Effect, i + 1, &end, Some((a, Role::Effect)));
        }
    }
}

/// Ask the solver what the quick search did not decide (every query with
/// `dump_smt`, so the dump is complete), in one context: each distinct
/// query's verdict.
fn solve(b: &mut Builder, opts: SolverOptions, report: &mut DemoReport) -> Vec<Option<Verdict>> {
    report.queries = b.send.len();
    report.presolved = b.verdicts.len() - b.send.len();
    let mut verdicts = std::mem::take(&mut b.verdicts);
    if !b.send.is_empty() {
        let (sent, send): (Vec<usize>, Vec<Query>) =
            std::mem::take(&mut b.send).into_iter().unzip();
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
    verdicts
}

/// The findings of the checks (`verdicts` per distinct query): a check of
/// a state found inconsistent gates the checks that need it consistent;
/// an unsat core is a finding, an undecided or partly grounded check is
/// reported as unknown.
fn report_checks(
    program: &Program,
    vocab: &Vocab<'_>,
    b: &Builder,
    verdicts: &[Option<Verdict>],
    report: &mut DemoReport,
) {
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
                    vocab,
                    step,
                    prev,
                    connect: c.kind == Kind::Connect,
                    core,
                };
                let finding = match c.kind {
                    Kind::State { end } => Some(cx.inconsistent(end)),
                    Kind::Connect => cx.discontinuous(),
                    Kind::Pre => cx.action(Role::Pre),
                    Kind::Effect => cx.action(Role::Effect),
                };
                report
                    .diagnostics
                    .extend(finding.and_then(DemoFinding::diagnostic));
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
