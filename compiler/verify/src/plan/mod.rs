//! Plan verification: preconditions (E03xx), spatial consistency (E04xx),
//! plan–code consistency (E05xx) and robustness (W05xx), proved for every
//! configuration of the scene.
//!
//! The world is symbolic: each object's initial centre is `(x_o, y_o,
//! size_z/2)` with `x_o`, `y_o` unknowns (objects start on the table). Two
//! executions run over it:
//! - the *ideal* one gives the plan's own meaning: `pick o` holds `o`,
//!   `place o r ref` releases `o` over `r`'s target of `ref` (landing on the
//!   highest surface there), `open`/`close` flip the state, any other
//!   action applies its declared effects (`ir::effects`; the world keeps the
//!   facts of state predicates beside the objects);
//! - the *code* of each step runs from the ideal state before that step,
//!   with the primitives' semantics (`pick()` grasps the topmost object under
//!   the end-effector, `place()` releases onto the highest surface or into a
//!   container, a declared primitive fails where its `pre:` is false and
//!   applies its `effect:`), so an error in one step does not cascade into
//!   the next. A declared action's code must leave exactly the plan's state
//!   (E0505).
//!
//! The assumptions are only those the plan makes: objects do not overlap at
//! the start (and lie in the workspace, if one is declared), and the target
//! of each placement is free. Every property is a query that is unsat
//! exactly when it holds; a model is a counterexample configuration, which
//! the file's own scene (when it gives positions) then confirms or not:
//! wrong in the scene is an error, right in the scene but wrong elsewhere is
//! the robustness warning W0501.
//!
//! The same primitive semantics is implemented concretely by the runtime's
//! symbolic executor; tests replay every counterexample there.
#![expect(
    clippy::indexing_slicing,
    reason = "object indices are `ir::ObjectId`s, which index `Program::objects` (the IR's invariant), and every per-object vector here has one entry per object"
)]

use crate::fast;
use crate::solver::{solve_all, solve_verdicts, Outcome, Query, SolverOptions, Tracked, Verdict};
use crate::term::{self as t, Assignment, Evaluator, Exact, Rat, B, R};
use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::Diagnostic;
use grasp_compiler::ir::arm;
use grasp_compiler::ir::effects::{
    self, show, Clause, Effect, BUILTIN_ACTIONS, BUILTIN_PRIMITIVES,
};
use grasp_compiler::ir::{Arg, CallArg, FeatureId, Op, PlanStep, Program};
use grasp_compiler::resolve::ActionSpace;
use grasp_compiler::source::Span;
use grasp_compiler::syntax::ast::{BinOp, Expr, Quantifier, UnOp};
use std::collections::BTreeMap;

/// Where objects may stand when the scene declares no workspace: the 2 m ×
/// 2 m square around the robot's base (beyond any arm's reach), so that
/// counterexamples stay on a table.
const DEFAULT_REACH: ([f64; 3], [f64; 3]) = ([-1.0, -1.0, 0.0], [1.0, 1.0, 2.0]);
/// How far above its centre height an object may be given and still stand
/// on the table, metres.
const TABLE_SLACK: f64 = 0.01;
/// How much room an interior leaves for a fit; matches the stdlib `into`.
const FIT_SLACK: f64 = 0.005;
/// How far (in x and in y, metres) the code may release an object from where
/// the plan's step puts it: the FSA tolerance of `grasp eval programs`.
pub const PLACE_TOLERANCE: f64 = 0.01;
/// Size limits of the verifier (see `verify_plan`).
pub const MAX_STEPS: usize = 200;
pub const MAX_OBJECTS: usize = 40;
/// Depth limit for defined predicates that mention each other.
const MAX_DEPTH: usize = 32;

mod report;
mod scene;
mod world;

use report::*;
pub(crate) use scene::SceneStates;
use scene::*;
use world::*;

/// The verifier's findings for one program.
#[derive(Debug, Clone, Default)]
pub struct PlanReport {
    pub diagnostics: Vec<Diagnostic>,
    pub queries: usize,
    /// Each query as SMT-LIB (with `--dump-smt`).
    pub smt2: Vec<(String, String)>,
    pub solver_time: std::time::Duration,
}

/// Object name → a readable position list.
fn configuration(p: &Program, model: &Assignment) -> (String, Vec<(String, [f64; 3])>) {
    let mut parts = Vec::new();
    let mut data = Vec::new();
    for o in &p.objects {
        let x = model
            .reals
            .get(&format!("x:{}", o.name))
            .copied()
            .unwrap_or(0.0);
        let y = model
            .reals
            .get(&format!("y:{}", o.name))
            .copied()
            .unwrap_or(0.0);
        let z = o.size[2] / 2.0;
        parts.push(format!("`{}` at ({x:.3}, {y:.3})", o.name));
        data.push((o.name.clone(), [x, y, z]));
    }
    (parts.join(", "), data)
}

/// The file's own scene as an assignment, when every object has a position.
fn scene_assignment(p: &Program) -> Option<Assignment> {
    let mut a = Assignment::default();
    for o in &p.objects {
        let at = o.at?;
        for (axis, v) in [("x", at[0]), ("y", at[1])] {
            let name = format!("{axis}:{}", o.name);
            if let Some(r) = Rat::from_f64(v) {
                a.exact.insert(name.clone(), r);
            }
            a.reals.insert(name, v);
        }
    }
    Some(a)
}

/// A term's value in a concrete configuration: exactly, in rationals (the
/// scene's decimals are exact, and LongVIL's grid puts objects exactly on
/// relation boundaries), or in floats where the rationals overflow.
fn holds_at(a: &Assignment, term: &B) -> bool {
    fast::SceneEval::new(a).holds(term)
}

enum Pending {
    /// `index` counts the action's `pre:` formulas, then the relation's
    /// `requires:` (see [`preconditions`]).
    Pre {
        step: usize,
        index: usize,
        formula: String,
        pre: B,
    },
    Code {
        step: usize,
        effect: B,
        run_failures: Vec<Failure>,
        code_world: World,
    },
}

/// Verify the plan, the code against it, and the scene.
pub fn verify_plan(p: &Program, opts: SolverOptions) -> PlanReport {
    let mut report = PlanReport::default();
    let mut ctx = Ctx::new(p);
    // The scene is checked on its own too, plan or no plan.
    scene_checks(&ctx, &mut report);
    if p.plan.is_empty() {
        return report;
    }
    feature_checks(p, &mut report);
    if p.objects.is_empty() {
        return report;
    }
    // The queries grow with steps × objects²; far beyond any benchmark task
    // (LongVILBench: at most 18 steps and 14 objects) they would take
    // minutes and gigabytes. Say so instead of trying.
    if p.plan.len() > MAX_STEPS || p.objects.len() > MAX_OBJECTS {
        let span = p.plan.first().map_or(Span::default(), |s| s.span);
        report.diagnostics.push(
            Diagnostic::new(
                Code::SolverUnknown,
                span,
                format!(
                    "the plan is too large to verify: {} steps and {} objects",
                    p.plan.len(),
                    p.objects.len()
                ),
            )
            .with_label("not verified")
            .with_help(format!(
                "the verifier takes up to {MAX_STEPS} plan steps and {MAX_OBJECTS} objects; split the task, or use `--no-verify` to typecheck only"
            )),
        );
        return report;
    }
    let n = ctx.n();
    let init = ctx.initial();

    // Base assumptions: objects start apart (and in the workspace).
    let mut base = Vec::new();
    for a in 0..n {
        for b in (a + 1)..n {
            let apart = t::not(ctx.overlap(&init.objs[a].x, &init.objs[a].y, a, &init, b));
            base.push(Tracked {
                label: format!("`{}` and `{}` start apart", ctx.name(a), ctx.name(b)),
                term: apart,
            });
        }
        {
            let (lo, hi) = p.workspace.unwrap_or(DEFAULT_REACH);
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
    }

    let code_by_step: BTreeMap<u32, &grasp_compiler::ir::CodeStep> =
        p.code.iter().map(|c| (c.number, c)).collect();
    let scene = scene_assignment(p);
    // The file's scene, evaluated once for the whole plan.
    let mut scene_ev = scene.as_ref().map(fast::SceneEval::new);
    let base_in_scene = scene_ev
        .as_mut()
        .map(|ev| base.iter().all(|a| ev.holds(&a.term)));
    // From here every formula is asked under the base: a footprint test
    // between two objects that have not moved is decided by their starting
    // apart, as built. Not when the file's scene breaks the base (its
    // overlaps are E0402): it is a configuration the findings are shown in.
    if fast::enabled() && !opts.dump_smt && base_in_scene != Some(false) {
        ctx.assume_apart(&init);
    }
    let ctx = ctx;
    // Whether the file's scene meets every assumption so far: then it
    // witnesses that they are consistent, and no solver is needed for that.
    let mut never_free: Vec<usize> = Vec::new();
    // Steps that can never succeed (E0401): their code's failures say the
    // same again, so they are not reported.
    let mut conflict_steps: Vec<usize> = Vec::new();
    // Verdicts the file's own scene decides (see `fast`); never with
    // `--dump-smt`, whose files are every query.
    let use_fast = fast::enabled() && !opts.dump_smt;
    let mut scene_meets_all = base_in_scene == Some(true);
    let mut states = vec![init.clone()];
    let mut free: Vec<Tracked> = Vec::new();
    let mut free_spans: BTreeMap<String, (Span, String)> = BTreeMap::new();
    let mut queries = Vec::new();
    let mut pending = Vec::new();
    let mut static_diags = Vec::new();
    let mut landings_by_step: Vec<(usize, Landings)> = Vec::new();
    let mut s = init;
    for (k, step) in p.plan.iter().enumerate() {
        // What this iteration finds is about this step (see `tag_step`).
        let mark = (report.diagnostics.len(), static_diags.len());
        if opts.spent() {
            report
                .diagnostics
                .push(budget_spent(p, step.span, step.number, opts));
            return report;
        }
        let Some(action) = p.env.action(ActionSpace::Plan, &step.action) else {
            continue;
        };
        // A declared action whose effect is outside the fragment: this step
        // and the ones after it are not verified, and the help says why.
        let declared = !BUILTIN_ACTIONS.contains(&step.action.as_str());
        if declared {
            if let Err(outside) = effects::clauses(&p.env, &action.params, &action.effect) {
                report.diagnostics.push(
                    Diagnostic::new(
                        Code::SolverUnknown,
                        step.span,
                        format!(
                            "step {}: the effect of `{}` is outside what the verifier models",
                            step.number, step.action
                        ),
                    )
                    .with_label("this step and the ones after it are not verified")
                    .with_secondary(outside.span, "this effect")
                    .with_help(format!(
                        "{}; see `grasp explain U0001` for the effects an action may declare",
                        outside.reason
                    ))
                    .at_step(step.number),
                );
                break;
            }
        }
        let (pres, encode_error) = preconditions(&ctx, step, &s);
        if let Some(e) = encode_error {
            report.diagnostics.push(
                Diagnostic::new(
                    Code::SolverUnknown,
                    step.span,
                    format!("step {} cannot be verified", step.number),
                )
                .with_label("not verified")
                .with_help(e),
            );
        }
        for (index, (formula, pre)) in pres.into_iter().enumerate() {
            if pre.constant() == Some(true) {
                continue;
            }
            queries.push(Query {
                name: format!("step {}: precondition {formula}", step.number),
                assertions: vec![t::not(pre.clone())],
                tracked: free.clone(),
            });
            pending.push(Pending::Pre {
                step: k,
                index,
                formula,
                pre,
            });
        }

        // The placement's target must be free and in the workspace (an
        // assumption of the plan): no other object stands there above the
        // target's surface, except, for `into`, what is already inside.
        // (A declared action's effect that puts an object somewhere makes
        // the same assumption for its target.)
        let targets: Vec<(usize, String, usize)> = match (
            step.action.as_str(),
            step.relation(),
            step.object(0),
            step.object(2),
        ) {
            ("place", Some(r), Some(o), Some(rf)) => vec![(o.0, r.to_string(), rf.0)],
            _ if declared => placed_by(&ctx, step),
            _ => Vec::new(),
        };
        for (o, r, rf) in &targets {
            let (o, r, rf) = (
                grasp_compiler::ir::ObjectId(*o),
                r.as_str(),
                grasp_compiler::ir::ObjectId(*rf),
            );
            {
                if let Ok(target) = ctx.getpos(&s, rf.0, Some(r)) {
                    let into = p.env.relation_key(r) == Some("into");
                    let mut parts = Vec::new();
                    let mut blockers = Vec::new();
                    for q in 0..n {
                        if q == o.0 || q == rf.0 {
                            continue;
                        }
                        let mut free_q = vec![
                            t::not(ctx.overlap(&target[0], &target[1], o.0, &s, q)),
                            t::le(
                                ctx.top(&s, q),
                                t::add([target[2].clone(), t::real(FIT_SLACK)]),
                            ),
                        ];
                        if into {
                            if let Ok(inside) = ctx.relation(&s, "into", q, rf.0, 0) {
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
                    let label = format!("the target of step {} is free", step.number);
                    free_spans.insert(
                        label.clone(),
                        (
                            step.span,
                            format!("step {} places `{}` here", step.number, ctx.name(o.0)),
                        ),
                    );
                    let candidate = Tracked {
                        label,
                        term: t::and(parts),
                    };
                    // The file's own scene, when it meets every assumption
                    // so far, witnesses that they are consistent: no solver.
                    let witnessed = scene_meets_all
                        && scene_ev
                            .as_mut()
                            .is_some_and(|ev| ev.holds(&candidate.term));
                    // Or the scene meets the base, every target assumed
                    // free so far and this one, exactly: then it is a model
                    // of the query below, which would say "can be free".
                    let fast_witnessed = !witnessed
                        && use_fast
                        && scene_ev.as_mut().is_some_and(|ev| {
                            ev.witnesses(&base, &free, std::slice::from_ref(&candidate.term))
                        });
                    if witnessed {
                        free.push(candidate);
                    } else if fast_witnessed {
                        scene_meets_all = false;
                        free.push(candidate);
                    } else {
                        scene_meets_all = false;
                        let mut tracked = free.clone();
                        tracked.push(candidate.clone());
                        let q = Query {
                            name: format!("step {}: the target can never be free", step.number),
                            assertions: vec![],
                            tracked,
                        };
                        // Usually some configuration leaves it free, and
                        // a verdict says so: asked in the thread's context,
                        // no fresh one. A model or a core is needed only
                        // when it may never be free: then it is asked as
                        // always.
                        let one = std::slice::from_ref(&q);
                        let mut out = Vec::new();
                        if use_fast {
                            out = solve_verdicts(&base, one, opts);
                            record(&mut report, one, &out);
                        }
                        if !matches!(out.first().map(|o| &o.verdict), Some(Verdict::Fails { .. })) {
                            out = solve_all(&base, one, opts);
                            record(&mut report, one, &out);
                        }
                        match out.first().map(|o| &o.verdict) {
                            // Some configuration leaves it free: assume so.
                            Some(Verdict::Fails { .. }) => free.push(candidate),
                            // Never free: the object always lands on what is
                            // there. Not an assumption the plan can make, so
                            // it is dropped for the later steps.
                            Some(Verdict::Holds { core }) => {
                                never_free.push(k);
                                let d = never_free_diag(
                                    &ctx,
                                    k,
                                    &blockers,
                                    scene.as_ref(),
                                    core,
                                    &free_spans,
                                );
                                if d.code == Code::SpatialConflict {
                                    conflict_steps.push(k);
                                }
                                report.diagnostics.push(d);
                            }
                            Some(Verdict::Unknown { .. }) if opts.spent() => {
                                report
                                    .diagnostics
                                    .push(budget_spent(p, step.span, step.number, opts));
                                return report;
                            }
                            Some(Verdict::Unknown { reason }) => report.diagnostics.push(
                                Diagnostic::new(
                                    Code::SolverUnknown,
                                    step.span,
                                    format!("step {}: the solver could not decide whether the target can be free", step.number),
                                )
                                .with_label("not verified")
                                .with_help(crate::solver::unknown_help(reason, "the step's target is not assumed free", None)),
                            ),
                            None => {}
                        }
                    }
                }
            }
        }

        // Plan–code consistency.
        if let Some(code) = code_by_step.get(&step.number) {
            let wanted: &[&str] = match step.action.as_str() {
                "pick" => &["pick"],
                "place" => &["place"],
                "open" => &["open"],
                "close" => &["close"],
                "follow" => &["follow"],
                _ => &[],
            };
            match ctx.run_ops(&s, &code.ops) {
                Err(e) => report.diagnostics.push(
                    Diagnostic::new(
                        Code::SolverUnknown,
                        code.span,
                        format!("code step {} cannot be verified", step.number),
                    )
                    .with_help(e),
                ),
                Ok(run) => {
                    let called: Vec<&str> = run.actions.iter().map(|(a, _)| a.as_str()).collect();
                    let wrong_feature = match (step.feature(0), run.follows.first()) {
                        (Some(want), Some((got, span))) if *got != want => Some((*got, *span)),
                        _ => None,
                    };
                    if !declared && called != wanted {
                        static_diags.push(primitive_mismatch(
                            step,
                            code.span,
                            &run.actions,
                            wanted,
                        ));
                    } else if let (false, Some((got, span)), Some(want)) =
                        (declared, wrong_feature, step.feature(0))
                    {
                        static_diags.push(
                            Diagnostic::new(
                                Code::WrongObject,
                                span,
                                format!(
                                    "step {}: the code follows `{}`, but the plan follows `{}`",
                                    step.number,
                                    p.feature_name(got),
                                    p.feature_name(want)
                                ),
                            )
                            .with_label(format!("follows `{}`", p.feature_name(got)))
                            .with_secondary(step.span, "the plan step")
                            .with_help(format!("write `follow(\"{}\")`", p.feature_name(want))),
                        );
                    } else {
                        let ideal_next = ctx.ideal(&s, step).ok();
                        let effect = effect_of(&ctx, step, &s, &run.world, ideal_next.as_ref());
                        match effect {
                            Ok(effect) => {
                                let no_failure =
                                    t::not(t::or(run.failures.iter().map(|f| f.when.clone())));
                                let all = t::and([effect, no_failure]);
                                if all.constant() != Some(true) {
                                    queries.push(Query {
                                        name: format!(
                                            "step {}: the code has the plan step's effect",
                                            step.number
                                        ),
                                        assertions: vec![t::not(all.clone())],
                                        tracked: free.clone(),
                                    });
                                    pending.push(Pending::Code {
                                        step: k,
                                        effect: all,
                                        run_failures: run.failures.clone(),
                                        code_world: run.world.clone(),
                                    });
                                }
                            }
                            Err(e) => report.diagnostics.push(
                                Diagnostic::new(
                                    Code::SolverUnknown,
                                    step.span,
                                    format!("step {} cannot be verified", step.number),
                                )
                                .with_help(e),
                            ),
                        }
                        landings_by_step.push((k, run.landings));
                    }
                }
            }
        }
        let ideal = ctx.ideal(&s, step);
        if let Err(e) = &ideal {
            report.diagnostics.push(
                Diagnostic::new(
                    Code::SolverUnknown,
                    step.span,
                    format!("step {} cannot be verified", step.number),
                )
                .with_help(e.clone()),
            );
        }
        tag_step(&mut report.diagnostics[mark.0..], step.number);
        tag_step(&mut static_diags[mark.1..], step.number);
        match ideal {
            Ok(next) => s = next,
            Err(_) => break,
        }
        states.push(s.clone());
    }

    // First one query for every property at once, under all the plan's
    // assumptions: for a correct program that is the only proof needed.
    // Only when it fails (or is unknown) are the properties asked one by
    // one, to say which fails and why.
    if !queries.is_empty() {
        // The properties the file's own scene refutes (each query's
        // assertions and assumptions all exactly true there): they fail, and
        // the combined query below would too.
        let refuted: Vec<bool> = match (scene_ev.as_mut(), use_fast) {
            (Some(ev), true) => queries
                .iter()
                .map(|q| ev.witnesses(&base, &q.tracked, &q.assertions))
                .collect(),
            _ => vec![false; queries.len()],
        };
        let all_hold = if refuted.contains(&true) {
            false
        } else {
            let mut together = combined(
                "every precondition and every code step, at once",
                t::or(queries.iter().map(|q| t::or(q.assertions.iter().cloned()))),
                free.clone(),
            );
            // Under the plan's assumptions (objects apart, each target
            // free) the atoms they decide take their values (see
            // `term::Facts`): the query is the same, often `false` as it
            // stands (canonical code: nothing lands anywhere unexpected),
            // or `false` in every case of the targets' freedom (nothing
            // overlaps a target, or what does is low enough) and of the
            // stacked heights' conditions.
            let trivially = use_fast && {
                let mut facts = t::Facts::default();
                for a in base.iter().chain(&free) {
                    facts.assert(&a.term);
                }
                let cases: Vec<t::B> = free
                    .iter()
                    .flat_map(|a| match a.term.node() {
                        t::Node::And(xs) => xs.clone(),
                        _ => vec![a.term.clone()],
                    })
                    .filter(|c| matches!(c.node(), t::Node::Or(_)))
                    .collect();
                let mut budget = CASE_BUDGET;
                facts.false_in_every_case(&mut together.assertions, &cases, &mut budget)
            };
            if use_fast && trivially {
                report.queries += 1;
                true
            } else {
                let solve = if use_fast { solve_verdicts } else { solve_all };
                let out = solve(&base, std::slice::from_ref(&together), opts);
                record(&mut report, std::slice::from_ref(&together), &out);
                matches!(out.first().map(|o| &o.verdict), Some(Verdict::Holds { .. }))
            }
        };
        if !all_hold && opts.spent() {
            let first = p.plan.first();
            report.diagnostics.push(budget_spent(
                p,
                first.map_or(Span::default(), |s| s.span),
                first.map_or(1, |s| s.number),
                opts,
            ));
            return report;
        }
        if !all_hold {
            let outcomes = match scene.as_ref() {
                Some(sc) if refuted.contains(&true) => {
                    fast_outcomes(&base, &queries, &refuted, sc, opts, &mut report)
                }
                _ => None,
            }
            .unwrap_or_else(|| {
                let outcomes = solve_all(&base, &queries, opts);
                record(&mut report, &queries, &outcomes);
                outcomes
            });
            let mut first_pre_failure = None;
            let spent = opts.spent_reason();
            let mut unverified_from: Option<usize> = None;
            for ((q, outcome), pend) in queries.iter().zip(&outcomes).zip(&pending) {
                let (Pending::Pre { step, .. } | Pending::Code { step, .. }) = pend;
                if let Pending::Code { step, .. } = pend {
                    if conflict_steps.contains(step) {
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
                    &ctx,
                    q,
                    outcome,
                    pend,
                    &states,
                    scene.as_ref(),
                    &mut report,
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
    report.diagnostics.extend(static_diags);
    // Occupied targets in the file's own scene (not where the target is
    // taken in every configuration: that was said already).
    if let Some(scene) = &scene {
        for (k, landings) in &landings_by_step {
            if never_free.contains(k) {
                continue;
            }
            let step = &p.plan[*k];
            let reference = step.object(2).map(|o| o.0);
            let rel = step
                .relation()
                .and_then(|r| p.env.relation_key(r))
                .unwrap_or("");
            for (_, landed) in landings {
                for (o, cond) in landed.iter().enumerate() {
                    if !holds_at(scene, cond) {
                        continue;
                    }
                    let expected = match rel {
                        "on_top_of" => reference == Some(o),
                        "into" => {
                            reference == Some(o)
                                || reference.is_some_and(|r| {
                                    ctx.relation(&states[*k], "into", o, r, 0)
                                        .is_ok_and(|b| holds_at(scene, &b))
                                })
                        }
                        _ => false,
                    };
                    if !expected {
                        let what = step
                            .object(0)
                            .map(|h| ctx.name(h.0).to_string())
                            .unwrap_or_else(|| "the object".into());
                        report.diagnostics.push(
                            Diagnostic::new(
                                Code::OccupiedTarget,
                                step.span,
                                format!("step {}: `{what}` lands on top of `{}`", step.number, ctx.name(o)),
                            )
                            .with_label(format!("the spot is taken by `{}` in this scene", ctx.name(o)))
                            .with_secondary(p.objects[o].span, "it stands here")
                            .with_help(format!(
                                "`place()` releases onto the highest surface under the gripper, so `{what}` ends up stacked on `{}`; if the plan meant free table space, move `{}` first or choose another spot",
                                ctx.name(o),
                                ctx.name(o)
                            ))
                            .at_step(step.number),
                        );
                    }
                }
            }
        }
    }
    report
}

/// Say that `diags` are about plan step `number`, where they do not say
/// already.
fn tag_step(diags: &mut [Diagnostic], number: u32) {
    for d in diags.iter_mut().filter(|d| d.step.is_none()) {
        d.step = Some(number);
    }
}

/// A combined query (`assertion` under `tracked`), whose only use is
/// whether it holds.
fn combined(name: &str, assertion: B, tracked: Vec<Tracked>) -> Query {
    Query {
        name: name.into(),
        assertions: vec![assertion],
        tracked,
    }
}

/// The per-property outcomes when the scene refutes some properties
/// (`refuted`): those fail with the scene as their model, and the others are
/// asked in one query. `None` when that query does not hold (some property
/// fails only elsewhere, or the solver cannot tell): then every property is
/// asked on its own, as without the fast path.
fn fast_outcomes(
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

/// U0001 for what the file's verification budget left unverified, from
/// plan step `number` on.
fn budget_spent(p: &Program, span: Span, number: u32, opts: SolverOptions) -> Diagnostic {
    Diagnostic::new(
        Code::SolverUnknown,
        span,
        format!(
            "not verified from step {number} on: {}",
            opts.spent_reason()
        ),
    )
    .with_label("not verified")
    .with_help(format!(
        "{} steps and {} objects; raise `--budget-ms`, or split the task; nothing after this point is reported as verified",
        p.plan.len(),
        p.objects.len()
    ))
    .at_step(number)
}

/// Count the queries, their solver time and their SMT-LIB text.
fn record(report: &mut PlanReport, queries: &[Query], outcomes: &[Outcome]) {
    report.queries += queries.len();
    for (q, o) in queries.iter().zip(outcomes) {
        report.solver_time += o.elapsed;
        if let Some(text) = &o.smt2 {
            report.smt2.push((q.name.clone(), text.clone()));
        }
    }
}

/// How many cases the combined query may be split into
/// (`term::Facts::false_in_every_case`) before z3 is asked.
const CASE_BUDGET: usize = 64;
