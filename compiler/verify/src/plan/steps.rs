//! The walk over the plan's steps: for each, its preconditions and its
//! code's effect become queries, its placement's target an assumption
//! (`assume`), and the plan's ideal step the state the next one starts
//! from. An error in one step does not cascade into the next.

use super::*;

impl Walk<'_, '_> {
    /// Walk the plan from `init`.
    pub(super) fn steps(&mut self, init: World, report: &mut PlanReport) -> Result<(), Stopped> {
        let p = self.p;
        let mut s = init;
        for (k, step) in p.plan.iter().enumerate() {
            // What this iteration finds is about this step (see `tag_step`).
            let mark = (report.diagnostics.len(), self.static_diags.len());
            if self.opts.spent() {
                report
                    .diagnostics
                    .push(budget_spent(p, step.span, step.number, self.opts));
                return Err(Stopped);
            }
            let Some(action) = p.env.action(ActionSpace::Plan, &step.action) else {
                continue;
            };
            // A declared action whose effect is outside the fragment: this
            // step and the ones after it are not verified, and the help says
            // why.
            let declared = is_declared(step);
            if declared {
                if let Err(outside) = effects::clauses(&p.env, &action.params, &action.effect) {
                    let finding = Unverified::EffectOutside {
                        step: StepAt::of(step),
                        action: step.action.clone(),
                        effect: (outside.span, outside.reason),
                    };
                    report.diagnostics.push(finding.diagnostic());
                    break;
                }
            }
            self.ask_preconditions(k, step, &s, report);
            for (o, r, rf) in targets(self.ctx, step, declared) {
                self.assume_free(k, step, &s, (o, &r, rf), report)?;
            }
            // The plan's own next state: what the code must reach, and
            // where the next step starts.
            let ideal = self.ctx.ideal(&s, step);
            if let Some(code) = self.code_by_step.get(&step.number).copied() {
                self.check_code(k, step, code, &s, ideal.as_ref().ok(), report);
            }
            if let Err(e) = &ideal {
                report
                    .diagnostics
                    .push(not_verifiable(step, e.clone()).diagnostic());
            }
            tag_step(&mut report.diagnostics[mark.0..], step.number);
            tag_step(&mut self.static_diags[mark.1..], step.number);
            match ideal {
                Ok(next) => s = next,
                Err(_) => break,
            }
            self.states.push(s.clone());
        }
        Ok(())
    }

    /// Each of the step's preconditions in state `s` that is not true as
    /// built becomes a query.
    fn ask_preconditions(&mut self, k: usize, step: &PlanStep, s: &World, report: &mut PlanReport) {
        let (pres, encode_error) = preconditions(self.ctx, step, s);
        if let Some(e) = encode_error {
            report.diagnostics.push(
                Unverified::Step {
                    step: StepAt::of(step),
                    why: e,
                    labelled: true,
                }
                .diagnostic(),
            );
        }
        for (index, (formula, pre)) in pres.into_iter().enumerate() {
            if pre.constant() == Some(true) {
                continue;
            }
            self.queries.push(Query {
                name: format!("step {}: precondition {formula}", step.number),
                assertions: vec![t::not(pre.clone())],
                tracked: self.free.clone(),
            });
            self.pending.push(Pending::Pre {
                step: k,
                index,
                formula,
                pre,
            });
        }
    }

    /// Plan–code consistency: the step's code, run from `s`, calls the
    /// step's primitives and has the plan step's effect (`ideal_next`, the
    /// plan's state after the step, when it could be built) without a
    /// failure (a query unless true as built).
    fn check_code(
        &mut self,
        k: usize,
        step: &PlanStep,
        code: &grasp_compiler::ir::CodeStep,
        s: &World,
        ideal_next: Option<&World>,
        report: &mut PlanReport,
    ) {
        let (ctx, p) = (self.ctx, self.p);
        let declared = is_declared(step);
        let wanted: &[&str] = match step.action.as_str() {
            "pick" => &["pick"],
            "place" => &["place"],
            "open" => &["open"],
            "close" => &["close"],
            "follow" => &["follow"],
            _ => &[],
        };
        let run = match ctx.run_ops(s, &code.ops) {
            Ok(run) => run,
            Err(e) => {
                let finding = Unverified::Code {
                    code: code.span,
                    step: step.number,
                    why: e,
                };
                report.diagnostics.push(finding.diagnostic());
                return;
            }
        };
        let called: Vec<&str> = run.actions.iter().map(|(a, _)| a.as_str()).collect();
        let wrong_feature = match (step.feature(0), run.follows.first()) {
            (Some(want), Some((got, span))) if *got != want => Some((*got, *span)),
            _ => None,
        };
        if !declared && called != wanted {
            let finding = primitive_mismatch(step, code.span, &run.actions, wanted);
            self.static_diags.push(finding.diagnostic());
            return;
        }
        if let (false, Some((got, span)), Some(want)) = (declared, wrong_feature, step.feature(0)) {
            let finding = StepFinding::WrongFeature {
                step: StepAt::of(step),
                at: span,
                got: p.feature_name(got).to_string(),
                want: p.feature_name(want).to_string(),
            };
            self.static_diags.push(finding.diagnostic());
            return;
        }
        match effect_of(ctx, step, s, &run.world, ideal_next) {
            Ok(effect) => {
                let no_failure = t::not(t::or(run.failures.iter().map(|f| f.when.clone())));
                let all = t::and([effect, no_failure]);
                if all.constant() != Some(true) {
                    self.queries.push(Query {
                        name: format!("step {}: the code has the plan step's effect", step.number),
                        assertions: vec![t::not(all.clone())],
                        tracked: self.free.clone(),
                    });
                    self.pending.push(Pending::Code {
                        step: k,
                        effect: all,
                        run_failures: run.failures.clone(),
                        code_world: run.world.clone(),
                    });
                }
            }
            Err(e) => report
                .diagnostics
                .push(not_verifiable(step, e).diagnostic()),
        }
        self.landings_by_step.push((k, run.landings));
    }
}

/// Whether the step's action is one the file (or a world) declares, not a
/// built-in one (`pick`, `place`, `open`, `close`, `follow`).
pub(super) fn is_declared(step: &PlanStep) -> bool {
    !BUILTIN_ACTIONS.contains(&step.action.as_str())
}

/// The placements of `step` whose target is assumed free: object,
/// relation and reference (a declared action's effect that puts an object
/// somewhere makes the same assumption for its target).
pub(super) fn targets(
    ctx: &Ctx<'_>,
    step: &PlanStep,
    declared: bool,
) -> Vec<(usize, String, usize)> {
    match (
        step.action.as_str(),
        step.relation(),
        step.object(0),
        step.object(2),
    ) {
        ("place", Some(r), Some(o), Some(rf)) => vec![(o.0, r.to_string(), rf.0)],
        _ if declared => placed_by(ctx, step),
        _ => Vec::new(),
    }
}
