//! The queries decided: first one query for every property at once, under
//! all the plan's assumptions — for a correct program the only proof
//! needed, and often decided without z3 (`term::Facts`); only when it
//! fails (or is unknown) are the properties asked one by one, to say which
//! fails and why (`report::interpret`).

use super::*;

impl Walk<'_, '_> {
    /// Decide the walk's queries and report what fails.
    pub(super) fn decide(&mut self, report: &mut PlanReport) -> Result<(), Stopped> {
        if self.queries.is_empty() {
            return Ok(());
        }
        // The properties the file's own scene refutes (each query's
        // assertions and assumptions all exactly true there): they fail,
        // and the combined query would too.
        let refuted: Vec<bool> = match (self.scene_ev.as_mut(), self.use_fast) {
            (Some(ev), true) => self
                .queries
                .iter()
                .map(|q| ev.witnesses(&self.base, &q.tracked, &q.assertions))
                .collect(),
            _ => vec![false; self.queries.len()],
        };
        if !refuted.contains(&true) && self.all_at_once(report) {
            return Ok(());
        }
        if self.opts.spent() {
            let first = self.p.plan.first();
            report.diagnostics.push(budget_spent(
                self.p,
                first.map_or(Span::default(), |s| s.span),
                first.map_or(1, |s| s.number),
                self.opts,
            ));
            return Err(Stopped);
        }
        self.one_by_one(&refuted, report);
        Ok(())
    }

    /// Whether every property holds, asked at once.
    fn all_at_once(&self, report: &mut PlanReport) -> bool {
        let mut together = combined(
            "every precondition and every code step, at once",
            t::or(
                self.queries
                    .iter()
                    .map(|q| t::or(q.assertions.iter().cloned())),
            ),
            self.free.clone(),
        );
        // Under the plan's assumptions (objects apart, each target free) the
        // atoms they decide take their values (see `term::Facts`): the query
        // is the same, often `false` as it stands (canonical code: nothing
        // lands anywhere unexpected), or `false` in every case of the
        // targets' freedom (nothing overlaps a target, or what does is low
        // enough) and of the stacked heights' conditions.
        if self.use_fast {
            let mut facts = facts_of(self.base.iter().chain(&self.free));
            let cases = cases_of(&self.free);
            let mut budget = CASE_BUDGET;
            if facts.false_in_every_case(&mut together.assertions, &cases, &mut budget) {
                report.queries += 1;
                return true;
            }
        }
        let solve = if self.use_fast {
            solve_verdicts
        } else {
            solve_all
        };
        let out = solve(&self.base, std::slice::from_ref(&together), self.opts);
        record(report, std::slice::from_ref(&together), &out);
        matches!(out.first().map(|o| &o.verdict), Some(Verdict::Holds { .. }))
    }

    /// Every property asked on its own (or decided by the scene, see
    /// [`fast_outcomes`]), and what fails reported, tagged with its step.
    fn one_by_one(&self, refuted: &[bool], report: &mut PlanReport) {
        let (p, opts) = (self.p, self.opts);
        let outcomes = match self.scene {
            Some(sc) if refuted.contains(&true) => {
                fast_outcomes(&self.base, &self.queries, refuted, sc, opts, report)
            }
            _ => None,
        }
        .unwrap_or_else(|| {
            let outcomes = solve_all(&self.base, &self.queries, opts);
            record(report, &self.queries, &outcomes);
            outcomes
        });
        let mut first_pre_failure = None;
        let spent = opts.spent_reason();
        let mut unverified_from: Option<usize> = None;
        for ((q, outcome), pend) in self.queries.iter().zip(&outcomes).zip(&self.pending) {
            let (Pending::Pre { step, .. } | Pending::Code { step, .. }) = pend;
            if let Pending::Code { step, .. } = pend {
                if self.conflict_steps.contains(step) {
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
                self.ctx,
                q,
                outcome,
                pend,
                &self.states,
                self.scene,
                report,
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

/// A combined query (`assertion` under `tracked`), whose only use is
/// whether it holds.
pub(super) fn combined(name: &str, assertion: B, tracked: Vec<Tracked>) -> Query {
    Query {
        name: name.into(),
        assertions: vec![assertion],
        tracked,
    }
}

/// The per-property outcomes when the scene refutes some properties
/// (`refuted`): those fail with the scene as their model, and the others are
/// decided by cases ([`hold_by_cases`]) or else asked in one query. `None`
/// when that query does not hold (some property
/// fails only elsewhere, or the solver cannot tell): then every property is
/// asked on its own, as without the fast path.
pub(super) fn fast_outcomes(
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
            || hold_by_cases(base, queries, refuted)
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

/// What the assertions `ts` decide (see `term::Facts`).
fn facts_of<'a>(ts: impl IntoIterator<Item = &'a Tracked>) -> t::Facts {
    let mut facts = t::Facts::default();
    for a in ts {
        facts.assert(&a.term);
    }
    facts
}

/// The disjunctions among assumptions `free` (the targets' freedom: nothing
/// overlaps a target, or what does is low enough): the cases a query is
/// split into.
fn cases_of(free: &[Tracked]) -> Vec<B> {
    free.iter()
        .flat_map(|a| match a.term.node() {
            t::Node::And(xs) => xs.clone(),
            _ => vec![a.term.clone()],
        })
        .filter(|c| matches!(c.node(), t::Node::Or(_)))
        .collect()
}

/// Whether every property the scene does not refute (`refuted` false) is
/// shown to hold without z3: its assertions false in every case of its own
/// assumptions (`base` and its `tracked`, the targets assumed free up to
/// its step), as [`Walk::all_at_once`] decides the combined query. Each
/// query's assumptions extend the one's before (the walk assumes targets
/// free step by step), so one set of facts grows along them; a query whose
/// assumptions do not extend them starts a new set. `false` means "not
/// shown": z3 is asked.
fn hold_by_cases(base: &[Tracked], queries: &[Query], refuted: &[bool]) -> bool {
    let mut facts = facts_of(base);
    let mut cases = Vec::new();
    let mut asserted: &[Tracked] = &[];
    for (q, _) in queries.iter().zip(refuted).filter(|(_, r)| !**r) {
        let extends = q.tracked.len() >= asserted.len()
            && q.tracked
                .iter()
                .zip(asserted)
                .all(|(a, b)| a.term.id() == b.term.id());
        if !extends {
            facts = facts_of(base);
            cases.clear();
            asserted = &[];
        }
        let new = q.tracked.get(asserted.len()..).unwrap_or_default();
        for a in new {
            facts.assert(&a.term);
        }
        cases.extend(cases_of(new));
        asserted = &q.tracked;
        let mut assertions = q.assertions.clone();
        let mut budget = CASE_BUDGET;
        if !facts.false_in_every_case(&mut assertions, &cases, &mut budget) {
            return false;
        }
    }
    true
}

/// Count the queries, their solver time and their SMT-LIB text.
pub(super) fn record(report: &mut PlanReport, queries: &[Query], outcomes: &[Outcome]) {
    report.queries += queries.len();
    for (q, o) in queries.iter().zip(outcomes) {
        report.solver_time += o.elapsed;
        if let Some(text) = &o.smt2 {
            report.smt2.push((q.name.clone(), text.clone()));
        }
    }
}

/// How many cases a query may be split into
/// (`term::Facts::false_in_every_case`) before z3 is asked: the combined
/// query of every property, or (`hold_by_cases`) each property the scene
/// does not refute, each with its own budget. The correct tasks of
/// `bench-suite generate --seed 1` to `--seed 4` need at most 257 (all but
/// two fewer than 25), and those 257 take less time than a process's
/// first z3 context alone (about 7 ms).
const CASE_BUDGET: usize = 512;
