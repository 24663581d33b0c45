//! The plan's assumptions: objects start apart and in the workspace (the
//! base of every query), and the target of each placement is free — asked
//! first whether it can be, since a target that never is makes the step a
//! spatial conflict (E0401) or a stacking (W0401), not an assumption.

use super::*;

/// Objects start apart (and in the workspace): the base of every query.
pub(super) fn base_assumptions(ctx: &Ctx<'_>, init: &World) -> Vec<Tracked> {
    let n = ctx.n();
    let mut base = Vec::new();
    for a in 0..n {
        for b in (a + 1)..n {
            let apart = t::not(ctx.overlap(&init.objs[a].x, &init.objs[a].y, a, init, b));
            base.push(Tracked {
                label: format!("`{}` and `{}` start apart", ctx.name(a), ctx.name(b)),
                term: apart,
            });
        }
        let (lo, hi) = ctx.p.workspace.unwrap_or(DEFAULT_REACH);
        let o = &init.objs[a];
        base.push(Tracked {
            label: format!("`{}` starts in the workspace", ctx.name(a)),
            term: t::and([
                t::ge(o.x.clone(), t::real(lo[0])),
                t::le(o.x.clone(), t::real(hi[0])),
                t::ge(o.y.clone(), t::real(lo[1])),
                t::le(o.y.clone(), t::real(hi[1])),
            ]),
        });
    }
    base
}

impl Walk<'_, '_> {
    /// The target where step `k` puts `o` (relation `r` of `rf`, in state
    /// `s`) is free and in the workspace — an assumption of the plan: no
    /// other object stands there above the target's surface, except, for
    /// `into`, what is already inside. Assumed when some configuration
    /// allows it; otherwise reported (and not assumed for the later steps).
    pub(super) fn assume_free(
        &mut self,
        k: usize,
        step: &PlanStep,
        s: &World,
        (o, r, rf): (usize, &str, usize),
        report: &mut PlanReport,
    ) -> Result<(), Stopped> {
        let ctx = self.ctx;
        let Ok(target) = ctx.getpos(s, rf, Some(r)) else {
            return Ok(());
        };
        let (term, blockers) = free_target(ctx, s, (o, r, rf), &target);
        let label = format!("the target of step {} is free", step.number);
        self.free_spans.insert(
            label.clone(),
            (
                step.span,
                format!("step {} places `{}` here", step.number, ctx.name(o)),
            ),
        );
        let candidate = Tracked { label, term };
        // The file's own scene, when it meets every assumption so far,
        // witnesses that they are consistent: no solver.
        let witnessed = self.scene_meets_all
            && self
                .scene_ev
                .as_mut()
                .is_some_and(|ev| ev.holds(&candidate.term));
        if witnessed {
            self.free.push(candidate);
            return Ok(());
        }
        self.scene_meets_all = false;
        // Or the scene meets the base, every target assumed free so far and
        // this one, exactly: then it is a model of the query below, which
        // would say "can be free".
        let fast_witnessed = self.use_fast
            && self.scene_ev.as_mut().is_some_and(|ev| {
                ev.witnesses(
                    &self.base,
                    &self.free,
                    std::slice::from_ref(&candidate.term),
                )
            });
        if fast_witnessed {
            self.free.push(candidate);
            return Ok(());
        }
        self.ask_free(k, step, candidate, &blockers, report)
    }

    /// Whether the target `candidate` says is free can be free, asked of
    /// the solver: assumed when some configuration allows it; otherwise
    /// reported, E0401 or W0401 (`report::never_free`).
    fn ask_free(
        &mut self,
        k: usize,
        step: &PlanStep,
        candidate: Tracked,
        blockers: &[(usize, B)],
        report: &mut PlanReport,
    ) -> Result<(), Stopped> {
        let (ctx, p) = (self.ctx, self.p);
        let mut tracked = self.free.clone();
        tracked.push(candidate.clone());
        let q = Query {
            name: format!("step {}: the target can never be free", step.number),
            assertions: vec![],
            tracked,
        };
        // Usually some configuration leaves it free, and a verdict says so:
        // asked in the thread's context, no fresh one. A model or a core is
        // needed only when it may never be free: then it is asked as always.
        let one = std::slice::from_ref(&q);
        let mut out = Vec::new();
        if self.use_fast {
            out = solve_verdicts(&self.base, one, self.opts);
            record(report, one, &out);
        }
        if !matches!(out.first().map(|o| &o.verdict), Some(Verdict::Fails { .. })) {
            out = solve_all(&self.base, one, self.opts);
            record(report, one, &out);
        }
        match out.first().map(|o| &o.verdict) {
            // Some configuration leaves it free: assume so.
            Some(Verdict::Fails { .. }) => self.free.push(candidate),
            // Never free: the object always lands on what is there. Not an
            // assumption the plan can make, so it is dropped for the later
            // steps.
            Some(Verdict::Holds { core }) => {
                self.never_free.push(k);
                let finding = never_free(ctx, k, blockers, self.scene, core, &self.free_spans);
                // What stands there cannot carry the object: the step can
                // never succeed (E0401).
                if matches!(&finding, StepFinding::TargetTaken { cannot_carry, .. } if !cannot_carry.is_empty())
                {
                    self.conflict_steps.push(k);
                }
                report.diagnostics.push(finding.diagnostic());
            }
            Some(Verdict::Unknown { .. }) if self.opts.spent() => {
                report
                    .diagnostics
                    .push(budget_spent(p, step.span, step.number, self.opts));
                return Err(Stopped);
            }
            Some(Verdict::Unknown { reason }) => report.diagnostics.push(
                Unverified::TargetUndecided {
                    step: StepAt::of(step),
                    help: crate::solver::unknown_help(
                        reason,
                        "the step's target is not assumed free",
                        None,
                    ),
                }
                .diagnostic(),
            ),
            None => {}
        }
        Ok(())
    }
}

/// Where step's object `o` is put (relation `r` of `rf`, at `target`, in
/// state `s`) is free and in the workspace: for each other object `q`, it
/// does not overlap the target, or is no higher than the target's surface,
/// or (for `into`) is already inside; with, per `q`, that condition (what
/// a W0401 names when the target is never free).
fn free_target(
    ctx: &Ctx<'_>,
    s: &World,
    (o, r, rf): (usize, &str, usize),
    target: &[R; 3],
) -> (B, Vec<(usize, B)>) {
    let p = ctx.p;
    let into = p.env.relation_key(r) == Some("into");
    let mut parts = Vec::new();
    let mut blockers = Vec::new();
    for q in 0..ctx.n() {
        if q == o || q == rf {
            continue;
        }
        let mut free_q = vec![
            t::not(ctx.overlap(&target[0], &target[1], o, s, q)),
            t::le(
                ctx.top(s, q),
                t::add([target[2].clone(), t::real(FIT_SLACK)]),
            ),
        ];
        if into {
            if let Ok(inside) = ctx.relation(s, "into", q, rf, 0) {
                free_q.push(inside);
            }
        }
        let free_q = t::or(free_q);
        blockers.push((q, free_q.clone()));
        parts.push(free_q);
    }
    if let Some((lo, hi)) = p.workspace {
        for (i, c) in target.iter().take(2).enumerate() {
            parts.push(t::ge(c.clone(), t::real(lo[i])));
            parts.push(t::le(c.clone(), t::real(hi[i])));
        }
    }
    (t::and(parts), blockers)
}
