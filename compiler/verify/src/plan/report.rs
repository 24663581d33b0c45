//! What a verdict means, in words: the diagnostics of targets that are
//! never free, of code that calls the wrong primitives or leaves another
//! state than its step's (built-in and declared effects), of failed
//! preconditions with their provenance, and the counterexample shown as
//! positions and relations.

use super::*;

/// A placement whose target is taken in every configuration the plan
/// allows. When what is there can carry the object, it lands on it — the
/// defined behaviour of `place()` (auto-stacking, as in LongVIL's
/// evaluator), so a warning; when it cannot, the step can never succeed.
pub(super) fn never_free_diag(
    ctx: &Ctx<'_>,
    k: usize,
    blockers: &[(usize, B)],
    scene: Option<&Assignment>,
    core: &[String],
    labels: &BTreeMap<String, (Span, String)>,
) -> Diagnostic {
    let p = ctx.p;
    let st = &p.plan[k];
    let what = st.object(0).map_or("the object", |o| ctx.name(o.0));
    // Who stands on the target, in the file's scene.
    let occupants: Vec<usize> = scene
        .map(|sc| {
            blockers
                .iter()
                .filter(|(_, free_q)| !holds_at(sc, free_q))
                .map(|(q, _)| *q)
                .collect()
        })
        .unwrap_or_default();
    let cannot_carry: Vec<usize> = occupants
        .iter()
        .copied()
        .filter(|q| !ctx.flag(*q, "stackable") && !ctx.flag(*q, "container"))
        .collect();
    let names = |qs: &[usize]| {
        qs.iter()
            .map(|q| format!("`{}`", ctx.name(*q)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut d = if cannot_carry.is_empty() {
        let on = if occupants.is_empty() {
            "what an earlier step put there".to_string()
        } else {
            names(&occupants)
        };
        Diagnostic::new(
            Code::OccupiedTarget,
            st.span,
            format!("step {}: in every configuration `{what}` lands on top of {on}", st.number),
        )
        .with_label("the spot is always taken")
        .with_help(format!(
            "`place()` releases onto the highest surface under the gripper, so `{what}` is stacked there; the plan's relation may still hold, but if it meant free table space, choose another relation or reference"
        ))
    } else {
        Diagnostic::new(
            Code::SpatialConflict,
            st.span,
            format!(
                "step {}: `{what}` can never land on free space: {} is always there and cannot carry it",
                st.number,
                names(&cannot_carry)
            ),
        )
        .with_label("the spot is always taken")
        .with_help("choose another relation or reference, or move what is there first")
    };
    for q in &occupants {
        let placed = p.plan[..k]
            .iter()
            .rev()
            .find(|s| s.action == "place" && s.object(0).map(|o| o.0) == Some(*q));
        d = match placed {
            Some(s) => d.with_secondary(
                s.span,
                format!("step {} puts `{}` there", s.number, ctx.name(*q)),
            ),
            None => d.with_secondary(
                p.objects[*q].span,
                format!("`{}` stands there", ctx.name(*q)),
            ),
        };
    }
    if occupants.is_empty() {
        for c in core {
            if let Some((span, msg)) = labels.get(c) {
                if span.start != st.span.start {
                    d = d.with_secondary(*span, msg.clone());
                }
            }
        }
    }
    d
}

pub(super) fn primitive_mismatch(
    step: &PlanStep,
    code_span: Span,
    called: &[(String, Span)],
    wanted: &[&str],
) -> Diagnostic {
    let plan = format!("`{}` step", step.action);
    let (span, message, label) =
        if let Some((extra, span)) = called.iter().find(|(a, _)| !wanted.contains(&a.as_str())) {
            (
                *span,
                format!(
                    "step {} calls `{extra}()`, which a {plan} does not call for",
                    step.number
                ),
                "not part of this step",
            )
        } else if called.len() > wanted.len() {
            let (a, span) = called
                .last()
                .map_or(("?".to_string(), code_span), |(a, s)| (a.clone(), *s));
            (
                span,
                format!("step {} calls `{a}()` more than once", step.number),
                "called again here",
            )
        } else {
            let missing = wanted.first().copied().unwrap_or("?");
            (
                code_span,
                format!("step {} never calls `{missing}()`", step.number),
                "this code",
            )
        };
    let want = wanted
        .iter()
        .map(|w| format!("`{w}()`"))
        .collect::<Vec<_>>()
        .join(", ");
    let help = if step.action == "follow" {
        format!("the code of a {plan} calls `follow(feature)` once, with the plan's feature")
    } else {
        format!("the code of a {plan} moves to the right place and calls {want} once")
    };
    Diagnostic::new(Code::WrongPrimitives, span, message)
        .with_label(label)
        .with_secondary(step.span, "the plan step")
        .with_help(help)
}

/// The plan step's declared effect, on the code's world `c`, plus the frame:
/// objects the step does not name stay where they were in `s`, and a placed
/// object rests at the height the plan's own placement gives it (`ideal`):
/// code that reaches the relation by landing on something else leaves a
/// state the next steps do not expect.
pub(super) fn effect_of(
    ctx: &Ctx<'_>,
    step: &PlanStep,
    s: &World,
    c: &World,
    ideal: Option<&World>,
) -> Result<B, String> {
    let n = ctx.n();
    let named: Vec<usize> = step
        .args
        .iter()
        .filter_map(|a| match a {
            grasp_compiler::ir::Arg::Object(o) => Some(o.0),
            grasp_compiler::ir::Arg::Relation(_) | grasp_compiler::ir::Arg::Feature(_) => None,
        })
        .collect();
    let mut parts = Vec::new();
    match step.action.as_str() {
        "pick" => {
            let o = named.first().copied().ok_or("pick needs an object")?;
            for q in 0..n {
                parts.push(if q == o {
                    c.objs[q].held.clone()
                } else {
                    t::not(c.objs[q].held.clone())
                });
            }
        }
        "place" => {
            let (o, rf) = (
                named.first().copied().ok_or("place needs an object")?,
                named.get(1).copied().ok_or("place needs a reference")?,
            );
            let r = step.relation().ok_or("place needs a relation")?;
            for q in 0..n {
                parts.push(t::not(c.objs[q].held.clone()));
            }
            // Where the plan's own step puts the object: the relation's
            // target (landing on the highest surface there). The code must
            // release it there, not merely somewhere the relation happens to
            // hold: that is the final state LongVIL's FSA compares.
            if let Some(ideal) = ideal {
                for axis in [0, 1] {
                    let (got, want) = (coord(&c.objs[o], axis), coord(&ideal.objs[o], axis));
                    parts.push(t::le(
                        t::abs(t::sub(got.clone(), want.clone())),
                        t::real(PLACE_TOLERANCE),
                    ));
                }
                parts.push(t::eq(c.objs[o].z.clone(), ideal.objs[o].z.clone()));
            }
            // And the relation must hold there: when the code does what the
            // plan's step does, this fails only if the plan's own placement
            // misses its relation (a full bin, a spot that is taken).
            parts.push(ctx.relation(c, r, o, rf, 0)?);
        }
        "follow" => {
            // The camera moves; the world does not.
            for q in 0..n {
                parts.push(t::iff(c.objs[q].held.clone(), s.objs[q].held.clone()));
                parts.push(t::iff(c.objs[q].closed.clone(), s.objs[q].closed.clone()));
            }
        }
        "open" | "close" => {
            let o = named
                .first()
                .copied()
                .ok_or("open and close need an object")?;
            let closed = step.action == "close";
            parts.push(if closed {
                c.objs[o].closed.clone()
            } else {
                t::not(c.objs[o].closed.clone())
            });
            for q in 0..n {
                parts.push(t::iff(c.objs[q].held.clone(), s.objs[q].held.clone()));
                if q != o {
                    parts.push(t::iff(c.objs[q].closed.clone(), s.objs[q].closed.clone()));
                }
            }
        }
        _ => return declared_effect(ctx, step, s, c, ideal),
    }
    let moved = named.first().copied();
    for q in 0..n {
        if Some(q) == moved && step.action != "open" && step.action != "close" {
            continue;
        }
        parts.push(t::eq(c.objs[q].x.clone(), s.objs[q].x.clone()));
        parts.push(t::eq(c.objs[q].y.clone(), s.objs[q].y.clone()));
        parts.push(t::eq(c.objs[q].z.clone(), s.objs[q].z.clone()));
    }
    Ok(t::and(parts))
}

/// The keys of every state fact any of the worlds has set.
pub(super) fn fact_keys<'w>(worlds: &[&'w World]) -> std::collections::BTreeSet<&'w FactKey> {
    worlds.iter().flat_map(|w| w.facts.keys()).collect()
}

/// The objects a declared action's effects put somewhere.
pub(super) fn placed_by(ctx: &Ctx<'_>, step: &PlanStep) -> Vec<(usize, String, usize)> {
    let Some(action) = ctx.p.env.action(ActionSpace::Plan, &step.action) else {
        return Vec::new();
    };
    let Ok(clauses) = effects::clauses(&ctx.p.env, &action.params, &action.effect) else {
        return Vec::new();
    };
    let (env, _) = step_env(ctx, &action.params, &step.args);
    let obj = |n: &str| match env.get(n) {
        Some(Bound::Obj(o)) => Some(*o),
        _ => None,
    };
    effects::placements(&clauses)
        .filter_map(|(relation, subject, reference)| {
            let rel = match env.get(relation) {
                Some(Bound::Rel(r)) => r.clone(),
                _ => relation.to_string(),
            };
            Some((obj(subject)?, rel, obj(reference)?))
        })
        .collect()
}

/// A declared action's effect on the code's world `c`: every state fact,
/// the hand and every open/closed state as the plan's own step leaves them
/// (`ideal`, which applies the declared effects to `s`); an object the
/// effect puts somewhere lands within the placement tolerance of where the
/// plan's step puts it, in its relation; every other object stays.
pub(super) fn declared_effect(
    ctx: &Ctx<'_>,
    step: &PlanStep,
    s: &World,
    c: &World,
    ideal: Option<&World>,
) -> Result<B, String> {
    let ideal = ideal.ok_or("the plan's own step has no meaning the verifier can compute")?;
    let mut parts = Vec::new();
    for (predicate, args) in fact_keys(&[s, c, ideal]) {
        parts.push(t::iff(
            ctx.fact(c, predicate, args),
            ctx.fact(ideal, predicate, args),
        ));
    }
    for q in 0..ctx.n() {
        parts.push(t::iff(c.objs[q].held.clone(), ideal.objs[q].held.clone()));
        parts.push(t::iff(
            c.objs[q].closed.clone(),
            ideal.objs[q].closed.clone(),
        ));
    }
    let placed = placed_by(ctx, step);
    for (o, rel, reference) in &placed {
        for axis in [0, 1] {
            let (got, want) = (coord(&c.objs[*o], axis), coord(&ideal.objs[*o], axis));
            parts.push(t::le(
                t::abs(t::sub(got.clone(), want.clone())),
                t::real(PLACE_TOLERANCE),
            ));
        }
        parts.push(t::eq(c.objs[*o].z.clone(), ideal.objs[*o].z.clone()));
        parts.push(ctx.relation(c, rel, *o, *reference, 0)?);
    }
    // Every other object stays where it was, unless it is in the hand (a
    // held object follows the gripper, wherever the code moves it).
    for q in (0..ctx.n()).filter(|q| !placed.iter().any(|(o, _, _)| o == q)) {
        let stays = t::and((0..3).map(|axis| {
            t::eq(
                coord(&c.objs[q], axis).clone(),
                coord(&s.objs[q], axis).clone(),
            )
        }));
        parts.push(t::or([s.objs[q].held.clone(), stays]));
    }
    Ok(t::and(parts))
}

/// What the code of a declared action's step leaves otherwise than the
/// plan's step, in the model: the first fact that differs, in words.
pub(super) fn declared_difference(
    ctx: &Ctx<'_>,
    step: &PlanStep,
    before: &World,
    c: &World,
    ideal: &World,
    ev: &mut Evaluator<'_>,
) -> Option<(String, Option<String>)> {
    let shown = |predicate: &str, args: &[usize]| {
        format!(
            "{predicate}({})",
            args.iter()
                .map(|o| ctx.name(*o))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let verb = |v: bool| if v { "true" } else { "false" };
    // What the action makes true first: that is what the code missed.
    let keys = fact_keys(&[before, c, ideal]);
    let mut differing: Vec<(&FactKey, bool, bool)> = Vec::new();
    for key in keys {
        let (predicate, args) = key;
        let (got, want) = (
            ev.bool(&ctx.fact(c, predicate, args)),
            ev.bool(&ctx.fact(ideal, predicate, args)),
        );
        if got != want {
            differing.push((key, got, want));
        }
    }
    differing.sort_by_key(|(_, _, want)| !*want);
    if let Some(((predicate, args), got, want)) = differing.first() {
        let was = ev.bool(&ctx.fact(before, predicate, args));
        let by = if *want == was {
            format!("`{}` leaves it {}", step.action, verb(*want))
        } else {
            format!("`{}` makes it {}", step.action, verb(*want))
        };
        let fact = shown(predicate, args);
        let message = format!("after its code `{fact}` is {}, but {by}", verb(*got));
        let declaring = primitives_declaring(ctx, predicate, *want);
        let help = if declaring.is_empty() {
            format!(
                "no primitive in scope declares `{}{predicate}(…)`; declare one with that effect (`primitive NAME(…) {{ effect: {}{predicate}(…) }}`) and call it in this step",
                if *want { "" } else { "not " },
                if *want { "" } else { "not " }
            )
        } else {
            format!(
                "{} {} `{}{predicate}(…)`: call it in this step",
                declaring
                    .iter()
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", "),
                if declaring.len() == 1 {
                    "declares"
                } else {
                    "declare"
                },
                if *want { "" } else { "not " }
            )
        };
        return Some((message, Some(help)));
    }
    for q in 0..ctx.n() {
        let (got, want) = (ev.bool(&c.objs[q].closed), ev.bool(&ideal.objs[q].closed));
        if got != want {
            let message = format!(
                "after its code `{}` is {}, but `{}` leaves it {}",
                ctx.name(q),
                if got { "closed" } else { "open" },
                step.action,
                if want { "closed" } else { "open" }
            );
            return Some((message, None));
        }
        if ev.bool(&c.objs[q].held) != ev.bool(&ideal.objs[q].held) {
            let message = format!(
                "after its code the gripper {} `{}`, but not after `{}`",
                if ev.bool(&c.objs[q].held) {
                    "holds"
                } else {
                    "does not hold"
                },
                ctx.name(q),
                step.action
            );
            return Some((message, None));
        }
    }
    let placed = placed_by(ctx, step);
    for (o, rel, reference) in &placed {
        let at = |w: &World, ev: &mut Evaluator<'_>| {
            [
                ev.real(&w.objs[*o].x),
                ev.real(&w.objs[*o].y),
                ev.real(&w.objs[*o].z),
            ]
        };
        let (got, want) = (at(c, ev), at(ideal, ev));
        let dist = (got[0] - want[0]).hypot(got[1] - want[1]);
        if dist > PLACE_TOLERANCE || (got[2] - want[2]).abs() > 1e-9 {
            return Some((format!(
                "after its code `{}` is at ({:.3}, {:.3}, {:.3}), {dist:.3} m from where `{}` puts it ({rel} `{}`, at ({:.3}, {:.3}, {:.3}))",
                ctx.name(*o),
                got[0],
                got[1],
                got[2],
                step.action,
                ctx.name(*reference),
                want[0],
                want[1],
                want[2]
            ), None));
        }
    }
    let mut moved = Vec::new();
    for q in 0..ctx.n() {
        if placed.iter().any(|(o, _, _)| *o == q) || ev.bool(&before.objs[q].held) {
            continue;
        }
        let differs = (0..3).any(|axis| {
            (ev.real(coord(&before.objs[q], axis)) - ev.real(coord(&c.objs[q], axis))).abs() > 1e-9
        });
        if differs {
            moved.push(format!("`{}` moves", ctx.name(q)));
        }
    }
    if !moved.is_empty() {
        let message = format!(
            "its code changes what `{}` does not: {}",
            step.action,
            moved.join(", ")
        );
        return Some((message, None));
    }
    None
}

/// The primitives (not built in) whose declared effects set `predicate`
/// to `value`, by name.
pub(super) fn primitives_declaring(ctx: &Ctx<'_>, predicate: &str, value: bool) -> Vec<String> {
    let mut out: Vec<String> = ctx
        .p
        .env
        .primitives
        .values()
        .filter(|info| !BUILTIN_PRIMITIVES.contains(&info.name.as_str()))
        .filter(|info| {
            effects::clauses(&ctx.p.env, &info.params, &info.effect).is_ok_and(|cs| {
                cs.iter().any(|c| {
                    matches!(&c.effect, Effect::Fact { predicate: p, value: v, .. } if p == predicate && *v == value)
                })
            })
        })
        .map(|info| info.name.clone())
        .collect();
    out.dedup();
    out
}

/// The finding of one query's outcome `outcome` (property `pend` of a
/// step), pushed to `report`: nothing when it holds, nothing for the code
/// of a step at or after the first failing precondition
/// (`first_pre_failure`, set here).
#[expect(
    clippy::too_many_arguments,
    reason = "one call site; the pieces are the verifier's state"
)]
pub(super) fn interpret(
    ctx: &Ctx<'_>,
    q: &Query,
    outcome: &Outcome,
    pend: &Pending,
    states: &[World],
    scene: Option<&Assignment>,
    report: &mut PlanReport,
    first_pre_failure: &mut Option<usize>,
) {
    match (&outcome.verdict, pend) {
        (Verdict::Unknown { reason }, Pending::Pre { step, .. } | Pending::Code { step, .. }) => {
            report
                .diagnostics
                .push(not_decided(ctx.p, *step, &q.name, reason));
        }
        (
            Verdict::Fails { model },
            Pending::Pre {
                step,
                index,
                formula,
                pre,
            },
        ) => {
            if first_pre_failure.is_some() {
                return;
            }
            let (d, blocks) =
                precondition_fails(ctx, *step, (*index, formula, pre), states, model, scene);
            if blocks {
                *first_pre_failure = Some(*step);
            }
            report.diagnostics.push(d);
        }
        (
            Verdict::Fails { model },
            Pending::Code {
                step,
                effect,
                run_failures,
                code_world,
            },
        ) => {
            // After a precondition failure the code of that step and of
            // later ones runs from a state the plan cannot reach.
            if first_pre_failure.is_some_and(|f| f <= *step) {
                return;
            }
            let code = (effect, run_failures.as_slice(), code_world);
            report
                .diagnostics
                .push(code_fails(ctx, *step, states, model, scene, code));
        }
        _ => {}
    }
}

/// U0001 for a step's property the solver could not decide.
fn not_decided(p: &Program, step: usize, query: &str, reason: &str) -> Diagnostic {
    Unverified::Undecided {
        step: StepAt::of(&p.plan[step]),
        query: query.to_string(),
        help: crate::solver::unknown_help(
            reason,
            "this is not a proof",
            Some("raise `--timeout-ms` or inspect the query with `--dump-smt`"),
        ),
    }
    .diagnostic()
}

/// The finding for precondition `index` of plan step `step` (`formula`,
/// encoded `pre`), which fails in `model`: E0301, and `true` (it blocks
/// the checks of the code from there on), or W0301 when it holds in the
/// file's own scene and fails only elsewhere (`false`: it stops nothing).
fn precondition_fails(
    ctx: &Ctx<'_>,
    step: usize,
    (index, formula, pre): (usize, &str, &B),
    states: &[World],
    model: &Assignment,
    scene: Option<&Assignment>,
) -> (Diagnostic, bool) {
    let (p, st) = (ctx.p, &ctx.p.plan[step]);
    let holds_here = scene.map(|sc| holds_at(sc, pre));
    // Failing in the file's own scene, the scene is the
    // configuration to show.
    let model = match scene {
        Some(sc) if holds_here == Some(false) => sc,
        _ => model,
    };
    let (config, data) = configuration(p, model);
    // An error means "this fails here": a precondition that holds in
    // the file's own scene and fails only elsewhere is a warning
    // with that configuration. It stops nothing after it: the code
    // of later steps is still checked.
    if holds_here == Some(true) {
        let mut d = Diagnostic::new(
            Code::FragilePrecondition,
            st.span,
            format!(
                "step {}: `{formula}` holds in this scene, but not in every configuration",
                st.number
            ),
        )
        .with_label(format!("`{}` needs `{formula}`", st.action))
        .with_help(format!("it fails when {config}"));
        if let Some(j) = provenance(ctx, step, index, states, model) {
            d = d.with_secondary(
                p.plan[j].span,
                format!("there, step {} makes it false", p.plan[j].number),
            );
        }
        d.counterexample = Some(data);
        return (d, false);
    }
    let mut d = Diagnostic::new(
        Code::Precondition,
        st.span,
        format!(
            "step {}: `{}` needs `{formula}`, which does not hold",
            st.number, st.action
        ),
    )
    .with_label(format!("`{formula}` is false before this step"));
    // Provenance: the last earlier step after which it became false
    // (in the counterexample).
    if let Some(j) = provenance(ctx, step, index, states, model) {
        d = d.with_secondary(
            p.plan[j].span,
            format!("step {} makes `{formula}` false", p.plan[j].number),
        );
    }
    d = d.with_help(if scene.is_some() {
        "it fails in this scene; reorder the steps, or add the step that makes it true".to_string()
    } else {
        format!("reorder the steps, or add the step that makes it true; it fails when {config}")
    });
    d.counterexample = Some(data);
    d.in_scene = holds_here == Some(false);
    (d, true)
}

/// The finding for the code of plan step `step`, which does not do what
/// the step does in `model` (`effect` false there): W0501 when it does in
/// the file's own scene, else what goes wrong — a primitive that fails
/// (`run_failures`), or how the code's world (`code_world`) differs from
/// the plan's.
fn code_fails(
    ctx: &Ctx<'_>,
    step: usize,
    states: &[World],
    model: &Assignment,
    scene: Option<&Assignment>,
    (effect, run_failures, code_world): (&B, &[Failure], &World),
) -> Diagnostic {
    let (p, st) = (ctx.p, &ctx.p.plan[step]);
    let in_scene = scene.map(|sc| holds_at(sc, effect));
    // When the code fails in the file's own scene, that scene is the
    // configuration to show: "this fails here".
    let (model, here) = match scene {
        Some(sc) if in_scene == Some(false) => (sc, true),
        _ => (model, false),
    };
    let (config, data) = configuration(p, model);
    let mut ev = Evaluator::new(model, 1e-9);
    let when = if here {
        "in this scene".to_string()
    } else {
        format!("when {config}")
    };
    if in_scene == Some(true) {
        let mut d = Diagnostic::new(
            Code::Fragile,
            st.span,
            format!(
                "step {}: the code is right in this scene, but not in every configuration",
                st.number
            ),
        )
        .with_label("depends on where the objects happen to be")
        .with_help(format!("it fails when {config}"));
        d.counterexample = Some(data);
        d.in_scene = here;
        return d;
    }
    // Say what really happens in the counterexample.
    if let Some(f) = run_failures.iter().find(|f| holds_at(model, &f.when)) {
        let mut d = Diagnostic::new(
            Code::PrimitiveFails,
            f.span,
            format!("step {}: {}", st.number, f.what),
        )
        .with_label("fails here")
        .with_secondary(st.span, "the plan step")
        .with_help(format!("it happens {when}"));
        d.counterexample = Some(data);
        d.in_scene = here;
        return d;
    }
    let failing = CodeStep {
        ctx,
        step,
        states,
        code_world,
        here,
    };
    let mut d = code_difference(&failing, &mut ev);
    if let Some(c) = p.code.iter().find(|c| c.number == st.number) {
        // The head, not the whole block.
        d = d.with_secondary(c.head, "the code of this step");
    }
    d.help = Some(match (d.help.take(), here) {
        (Some(h), true) => h,
        (Some(h), false) => format!("{h}; counterexample: {config}"),
        (None, true) => "it fails in this scene".to_string(),
        (None, false) => format!("counterexample: {config}"),
    });
    d.counterexample = Some(data);
    d.in_scene = here;
    d
}

/// A plan step whose code fails, as its findings read it: the verifier's
/// context, the step, the plan's states, the world the code leaves, and
/// whether the counterexample is the file's own scene.
#[derive(Clone, Copy)]
struct CodeStep<'a, 'p> {
    ctx: &'a Ctx<'p>,
    step: usize,
    states: &'a [World],
    code_world: &'a World,
    here: bool,
}

/// How the code of plan step `step` (its world `code_world`) differs from
/// the step, in the counterexample `ev` reads: a declared action's missing
/// effect (E0505), the wrong object picked (E0501), or the placement
/// (`placement_difference`).
fn code_difference(failing: &CodeStep<'_, '_>, ev: &mut Evaluator<'_>) -> Diagnostic {
    let CodeStep {
        ctx,
        step,
        states,
        code_world,
        ..
    } = *failing;
    let st = &ctx.p.plan[step];
    let n = ctx.n();
    let declared = !BUILTIN_ACTIONS.contains(&st.action.as_str());
    match st.action.as_str() {
        _ if declared => {
            let ideal = states.get(step + 1).unwrap_or(code_world);
            let (what, help) = declared_difference(ctx, st, &states[step], code_world, ideal, ev)
                .unwrap_or_else(|| ("its state differs from the plan step's".into(), None));
            Diagnostic::new(
                Code::MissingEffect,
                st.span,
                format!("step {}: {what}", st.number),
            )
            .with_label(format!("the plan's `{}`", st.action))
            .with_help(help.unwrap_or_else(|| {
                format!(
                "the code of a `{}` step calls primitives whose declared effects are the action's",
                st.action
            )
            }))
        }
        "pick" => {
            let got = (0..n).find(|o| ev.bool(&code_world.objs[*o].held));
            let msg = match got {
                Some(o) => format!(
                    "step {}: the code grasps `{}`, but the plan picks `{}`",
                    st.number,
                    ctx.name(o),
                    st.object(0).map_or("?", |o| ctx.name(o.0))
                ),
                None => format!("step {}: the code grasps nothing", st.number),
            };
            Diagnostic::new(Code::WrongObject, st.span, msg).with_label("the plan step")
        }
        _ => placement_difference(failing, ev),
    }
}

/// How the code's placement (or other built-in step) differs from the
/// plan step `step`: where the object ends up against where the step puts
/// it (E0502, E0503), or that the step's own placement misses its relation
/// (E0401, which the code is not to blame for).
fn placement_difference(failing: &CodeStep<'_, '_>, ev: &mut Evaluator<'_>) -> Diagnostic {
    let CodeStep {
        ctx,
        step,
        states,
        code_world,
        here,
    } = *failing;
    let st = &ctx.p.plan[step];
    let o = st.object(0).map(|o| o.0);
    let at = |w: &World, o: usize, ev: &mut Evaluator<'_>| {
        [
            ev.real(&w.objs[o].x),
            ev.real(&w.objs[o].y),
            ev.real(&w.objs[o].z),
        ]
    };
    let show_at = |v: [f64; 3]| format!("({:.3}, {:.3}, {:.3})", v[0], v[1], v[2]);
    let where_ = o
        .map(|o| {
            let rels = describe_position(ctx, code_world, o, ev);
            format!(
                "`{}` ends up at {}{}",
                ctx.name(o),
                show_at(at(code_world, o, ev)),
                rels
            )
        })
        .unwrap_or_default();
    let want = format!(
        "{}({}, {})",
        st.relation().unwrap_or("?"),
        o.map_or("?", |o| ctx.name(o)),
        st.object(2).map_or("?", |r| ctx.name(r.0))
    );
    // Where the plan's own step puts the object (the state
    // after the step), and how far the code's release is.
    let planned = match (o, states.get(step + 1), st.action.as_str()) {
        (Some(o), Some(ideal), "place") => {
            let (got, want) = (at(code_world, o, ev), at(ideal, o, ev));
            let dist = ((got[0] - want[0]).powi(2) + (got[1] - want[1]).powi(2)).sqrt();
            let relation_holds = st
                .relation()
                .zip(st.object(2))
                .and_then(|(r, rf)| ctx.relation(code_world, r, o, rf.0, 0).ok())
                .is_some_and(|b| ev.bool(&b));
            Some((want, got, dist, relation_holds))
        }
        _ => None,
    };
    let code = if st.action == "place" {
        Code::WrongPlacement
    } else {
        Code::WrongPrimitives
    };
    let (message, spatial) = placement_message(failing, ev, (o, &want, planned.as_ref()));
    let code = if spatial { Code::SpatialConflict } else { code };
    let mut d = Diagnostic::new(code, st.span, message).with_label(where_);
    if spatial {
        // The code is not to blame: no distance to report.
        d.help = Some(format!(
            "{}`place()` releases the object over the relation's target, onto the highest surface there; make room first, or choose another relation or reference",
            if here { "in this scene " } else { "" }
        ));
    } else if let Some((want_at, _, dist, _)) = planned {
        d.help = Some(format!(
            "{}the plan's step puts it at {}, {dist:.3} m away; the code must release it within {PLACE_TOLERANCE} m of there in x and in y",
            if here { "in this scene " } else { "" },
            show_at(want_at)
        ));
    }
    d
}

/// What a placement's finding says (`want`: the step's relation as
/// written), and whether it is spatial: the plan's own placement misses
/// its relation (`planned`: where the step puts the object, where the code
/// does, how far apart, whether the relation holds there), which is a
/// spatial finding whatever the code does.
fn placement_message(
    failing: &CodeStep<'_, '_>,
    ev: &mut Evaluator<'_>,
    (o, want, planned): (Option<usize>, &str, Option<&Planned>),
) -> (String, bool) {
    let CodeStep {
        ctx,
        step,
        states,
        code_world,
        ..
    } = *failing;
    let st = &ctx.p.plan[step];
    // The plan's placement itself misses its relation: a
    // spatial finding, whatever the code does.
    let mut spatial = false;
    let message = match (planned, o) {
        (Some((_, _, dist, true)), Some(o)) if *dist > PLACE_TOLERANCE => format!(
            "step {}: `{want}` holds, but the code releases `{}` {dist:.3} m from where the plan puts it",
            st.number,
            ctx.name(o)
        ),
        (Some((_, _, dist, false)), _) if *dist > PLACE_TOLERANCE => {
            format!("step {}: the code does not establish `{want}`", st.number)
        }
        // Released over the plan's spot, but it lands
        // elsewhere: on another surface.
        (Some((want_at, got, _, _)), Some(o)) if (want_at[2] - got[2]).abs() > 1e-6 => format!(
            "step {}: the code releases `{}` over the plan's spot, but it lands at z = {:.3} instead of {:.3}",
            st.number,
            ctx.name(o),
            got[2],
            want_at[2]
        ),
        (Some((_, got, _, false)), Some(o)) => {
            spatial = true;
            format!(
                "step {}: the plan's own placement does not establish `{want}`: `{}` lands at ({:.3}, {:.3}, {:.3})",
                st.number,
                ctx.name(o),
                got[0],
                got[1],
                got[2]
            )
        }
        (Some(_), Some(o)) => {
            let others = disturbed(ctx, &states[step], code_world, o, ev);
            format!(
                "step {}: the code places `{}` where the plan does, but {}",
                st.number,
                ctx.name(o),
                if others.is_empty() { "its state differs from the plan step's".to_string() } else { others.join(", ") }
            )
        }
        _ => format!("step {}: the code does not establish `{want}`", st.number),
    };
    (message, spatial)
}

/// Where a plan step puts the object and where the code does, how far
/// apart in x and y, and whether the step's relation holds where the code
/// puts it.
type Planned = ([f64; 3], [f64; 3], f64, bool);

/// What the code changed besides the placed object `o`, in words: other
/// objects moved or held (the frame condition of a step).
pub(super) fn disturbed(
    ctx: &Ctx<'_>,
    before: &World,
    after: &World,
    o: usize,
    ev: &mut Evaluator<'_>,
) -> Vec<String> {
    let mut out = Vec::new();
    for q in (0..ctx.n()).filter(|q| *q != o) {
        let (b, a) = (&before.objs[q], &after.objs[q]);
        let moved = [(&b.x, &a.x), (&b.y, &a.y), (&b.z, &a.z)]
            .into_iter()
            .any(|(u, v)| (ev.real(u) - ev.real(v)).abs() > 1e-9);
        if moved {
            out.push(format!("`{}` moves", ctx.name(q)));
        }
        if ev.bool(&a.held) {
            out.push(format!("`{}` is held", ctx.name(q)));
        }
    }
    out
}

/// ", left of `b`" style list of the relations the object is in with the
/// others, in the model.
pub(super) fn describe_position(
    ctx: &Ctx<'_>,
    w: &World,
    o: usize,
    ev: &mut Evaluator<'_>,
) -> String {
    let mut out = Vec::new();
    for name in ctx.p.env.relations.keys() {
        for q in 0..ctx.n() {
            if q == o {
                continue;
            }
            if let Ok(b) = ctx.relation(w, name, o, q, 0) {
                if ev.bool(&b) {
                    out.push(format!("{name}(`{}`)", ctx.name(q)));
                }
            }
        }
    }
    if out.is_empty() {
        String::new()
    } else {
        format!(": {}", out.join(", "))
    }
}

/// The preconditions of a plan step in world `w`: the action's `pre:`, then
/// the `requires:` of the relation a `place` establishes, each with its text
/// (parameters replaced by the step's arguments). The error, if any, is the
/// reason one could not be encoded.
pub(super) fn preconditions(
    ctx: &Ctx<'_>,
    step: &PlanStep,
    w: &World,
) -> (Vec<(String, B)>, Option<String>) {
    let p = ctx.p;
    let mut out = Vec::new();
    let mut error = None;
    let Some(action) = p.env.action(ActionSpace::Plan, &step.action) else {
        return (out, None);
    };
    let (env, subst) = step_env(ctx, &action.params, &step.args);
    for pre in &action.pre {
        match ctx.enc_b(w, pre, &env, 0) {
            Ok(b) => out.push((show(pre, &subst), b)),
            Err(e) => error = Some(e),
        }
    }
    // What the relation a step puts an object in requires: for `place`, and
    // for every placement a declared action's effect makes.
    let declared = !BUILTIN_ACTIONS.contains(&step.action.as_str());
    for (o, r, rf) in targets(ctx, step, declared) {
        if let Some(info) = p.env.relation(&r) {
            let mut renv = BTreeMap::new();
            let mut rsub = BTreeMap::new();
            if let [pa, pb] = info.params.as_slice() {
                renv.insert(pa.name.clone(), Bound::Obj(o));
                renv.insert(pb.name.clone(), Bound::Obj(rf));
                rsub.insert(pa.name.clone(), ctx.name(o).to_string());
                rsub.insert(pb.name.clone(), ctx.name(rf).to_string());
            }
            for req in &info.requires {
                match ctx.enc_b(w, req, &renv, 0) {
                    Ok(b) => out.push((show(req, &rsub), b)),
                    Err(e) => error = Some(e),
                }
            }
        }
    }
    (out, error)
}

/// The last step before `k` after which precondition `index` of step `k`
/// went from true to false, in the model.
pub(super) fn provenance(
    ctx: &Ctx<'_>,
    k: usize,
    index: usize,
    states: &[World],
    model: &Assignment,
) -> Option<usize> {
    let step = ctx.p.plan.get(k)?;
    let holds = |w: &World| -> Option<bool> {
        let (pres, _) = preconditions(ctx, step, w);
        let (_, b) = pres.get(index)?;
        Some(holds_at(model, b))
    };
    // states[j] is the state before plan step j.
    (0..k).rev().find(|j| {
        let before = states.get(*j).and_then(&holds);
        let after = states.get(j + 1).and_then(&holds);
        before == Some(true) && after == Some(false)
    })
}
