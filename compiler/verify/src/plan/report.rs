//! What a verdict means, as a finding (`findings::StepFinding`, worded
//! there): targets that are never free, code that calls the wrong
//! primitives or leaves another state than its step's (built-in and
//! declared effects), failed preconditions with their provenance, and the
//! counterexample read as positions and relations.

use super::*;

/// E0401 or W0401 for a placement whose target is taken in every
/// configuration the plan allows (`StepFinding::TargetTaken`): what stands
/// there in the file's scene, and the assumptions that keep it taken
/// (`core`, named by `labels`) when nothing does.
pub(super) fn never_free(
    ctx: &Ctx<'_>,
    k: usize,
    blockers: &[(usize, B)],
    scene: Option<&Assignment>,
    core: &[String],
    labels: &BTreeMap<String, (Span, String)>,
) -> StepFinding {
    let p = ctx.p;
    let st = &p.plan[k];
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
    let cannot_carry = occupants
        .iter()
        .filter(|q| !ctx.flag(**q, "stackable") && !ctx.flag(**q, "container"))
        .map(|q| ctx.name(*q).to_string())
        .collect();
    let why = if occupants.is_empty() {
        core.iter()
            .filter_map(|c| labels.get(c))
            .filter(|(span, _)| span.start != st.span.start)
            .cloned()
            .collect()
    } else {
        Vec::new()
    };
    let occupants = occupants
        .iter()
        .map(|q| {
            let name = ctx.name(*q).to_string();
            let placed = p.plan[..k]
                .iter()
                .rev()
                .find(|s| s.action == "place" && s.object(0).map(|o| o.0) == Some(*q));
            match placed {
                Some(s) => Occupant::PutBy {
                    name,
                    step: StepAt::of(s),
                },
                None => Occupant::Stands {
                    name,
                    at: p.objects[*q].span,
                },
            }
        })
        .collect();
    StepFinding::TargetTaken {
        step: StepAt::of(st),
        placed: st
            .object(0)
            .map_or("the object", |o| ctx.name(o.0))
            .to_string(),
        occupants,
        cannot_carry,
        why,
    }
}

/// E0503 for the code of built-in step `step` (its block at `code_span`),
/// which calls `called` where the step calls for `wanted`.
pub(super) fn primitive_mismatch(
    step: &PlanStep,
    code_span: Span,
    called: &[(String, Span)],
    wanted: &[&str],
) -> StepFinding {
    let (at, call) =
        if let Some((extra, span)) = called.iter().find(|(a, _)| !wanted.contains(&a.as_str())) {
            (*span, CallMismatch::Extra(extra.clone()))
        } else if called.len() > wanted.len() {
            let (a, span) = called
                .last()
                .map_or(("?".to_string(), code_span), |(a, s)| (a.clone(), *s));
            (span, CallMismatch::Twice(a))
        } else {
            let missing = wanted.first().copied().unwrap_or("?");
            (code_span, CallMismatch::Never(missing.to_string()))
        };
    StepFinding::WrongPrimitives {
        step: StepAt::of(step),
        action: step.action.clone(),
        at,
        call,
        wanted: wanted.iter().map(|w| w.to_string()).collect(),
    }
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
            parts.extend(placed(ctx, c, ideal, r, o, rf)?);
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

/// What a `place` step leaves: nothing held, `o` released where the plan's
/// own placement (`ideal`) puts it, and relation `r` holding of `o` and `rf`.
fn placed(
    ctx: &Ctx<'_>,
    c: &World,
    ideal: Option<&World>,
    r: &str,
    o: usize,
    rf: usize,
) -> Result<Vec<B>, String> {
    let mut parts = Vec::new();
    for q in 0..ctx.n() {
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
    Ok(parts)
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
/// plan's step, in the model: the first fact that differs.
pub(super) fn declared_difference(
    ctx: &Ctx<'_>,
    step: &PlanStep,
    before: &World,
    c: &World,
    ideal: &World,
    ev: &mut Evaluator<'_>,
) -> Option<DeclaredMiss> {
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
        return Some(DeclaredMiss::Fact {
            predicate: predicate.clone(),
            args: args.iter().map(|o| ctx.name(*o).to_string()).collect(),
            got: *got,
            want: *want,
            was: ev.bool(&ctx.fact(before, predicate, args)),
            declaring: primitives_declaring(ctx, predicate, *want),
        });
    }
    for q in 0..ctx.n() {
        let object = || ctx.name(q).to_string();
        let (got, want) = (ev.bool(&c.objs[q].closed), ev.bool(&ideal.objs[q].closed));
        if got != want {
            let object = object();
            return Some(DeclaredMiss::Closed { object, got, want });
        }
        let held = ev.bool(&c.objs[q].held);
        if held != ev.bool(&ideal.objs[q].held) {
            let object = object();
            return Some(DeclaredMiss::Held { object, held });
        }
    }
    let placed = placed_by(ctx, step);
    for (o, rel, reference) in &placed {
        let (got, want) = (centre(c, *o, ev), centre(ideal, *o, ev));
        let dist = (got[0] - want[0]).hypot(got[1] - want[1]);
        if dist > PLACE_TOLERANCE || (got[2] - want[2]).abs() > 1e-9 {
            return Some(DeclaredMiss::Misplaced {
                object: ctx.name(*o).to_string(),
                got,
                dist,
                relation: (rel.clone(), ctx.name(*reference).to_string()),
                want,
            });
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
            moved.push(ctx.name(q).to_string());
        }
    }
    (!moved.is_empty()).then_some(DeclaredMiss::Moves(moved))
}

/// Object `o`'s centre in world `w`, in the model `ev` reads.
fn centre(w: &World, o: usize, ev: &mut Evaluator<'_>) -> [f64; 3] {
    [
        ev.real(&w.objs[o].x),
        ev.real(&w.objs[o].y),
        ev.real(&w.objs[o].z),
    ]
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
            let (finding, blocks) =
                precondition_fails(ctx, *step, (*index, formula, pre), states, model, scene);
            if blocks {
                *first_pre_failure = Some(*step);
            }
            report.diagnostics.push(finding.diagnostic());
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
            let finding = code_fails(ctx, *step, states, model, scene, code);
            report.diagnostics.push(finding.diagnostic());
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
/// the checks of the code from there on), or W0502 when it holds in the
/// file's own scene and fails only elsewhere (`false`: it stops nothing).
fn precondition_fails(
    ctx: &Ctx<'_>,
    step: usize,
    (index, formula, pre): (usize, &str, &B),
    states: &[World],
    model: &Assignment,
    scene: Option<&Assignment>,
) -> (StepFinding, bool) {
    let (p, st) = (ctx.p, &ctx.p.plan[step]);
    let holds_here = scene.map(|sc| holds_at(sc, pre));
    // Failing in the file's own scene, the scene is the
    // configuration to show.
    let model = match scene {
        Some(sc) if holds_here == Some(false) => sc,
        _ => model,
    };
    // Provenance: the last earlier step after which it became false
    // (in the counterexample).
    let made_false_by = provenance(ctx, step, index, states, model).map(|j| StepAt::of(&p.plan[j]));
    let (step, action, formula) = (StepAt::of(st), st.action.clone(), formula.to_string());
    let config = configuration(p, model);
    // An error means "this fails here": a precondition that holds in
    // the file's own scene and fails only elsewhere is a warning
    // with that configuration. It stops nothing after it: the code
    // of later steps is still checked.
    if holds_here == Some(true) {
        let finding = StepFinding::FragilePrecondition {
            step,
            action,
            formula,
            made_false_by,
            config,
        };
        return (finding, false);
    }
    let finding = StepFinding::Precondition {
        step,
        action,
        formula,
        made_false_by,
        config,
        in_scene: holds_here == Some(false),
    };
    (finding, true)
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
) -> StepFinding {
    let (p, st) = (ctx.p, &ctx.p.plan[step]);
    let in_scene = scene.map(|sc| holds_at(sc, effect));
    // When the code fails in the file's own scene, that scene is the
    // configuration to show: "this fails here".
    let (model, here) = match scene {
        Some(sc) if in_scene == Some(false) => (sc, true),
        _ => (model, false),
    };
    let config = configuration(p, model);
    if in_scene == Some(true) {
        return StepFinding::FragileCode {
            step: StepAt::of(st),
            config,
        };
    }
    // Say what really happens in the counterexample.
    if let Some(f) = run_failures.iter().find(|f| holds_at(model, &f.when)) {
        return StepFinding::PrimitiveFails {
            step: StepAt::of(st),
            at: f.span,
            what: f.what.clone(),
            config,
            here,
        };
    }
    let failing = CodeStep {
        ctx,
        step,
        states,
        code_world,
    };
    let mut ev = Evaluator::new(model, 1e-9);
    StepFinding::CodeDiffers {
        step: StepAt::of(st),
        // The head, not the whole block.
        code_head: p
            .code
            .iter()
            .find(|c| c.number == st.number)
            .map(|c| c.head),
        difference: code_difference(&failing, &mut ev),
        config,
        here,
    }
}

/// A plan step whose code fails, as its findings read it: the verifier's
/// context, the step, the plan's states and the world the code leaves.
#[derive(Clone, Copy)]
struct CodeStep<'a, 'p> {
    ctx: &'a Ctx<'p>,
    step: usize,
    states: &'a [World],
    code_world: &'a World,
}

/// How the code of plan step `step` (its world `code_world`) differs from
/// the step, in the counterexample `ev` reads: a declared action's missing
/// effect (E0505), the wrong object picked (E0501), or the placement
/// (`placement_difference`).
fn code_difference(failing: &CodeStep<'_, '_>, ev: &mut Evaluator<'_>) -> CodeDifference {
    let CodeStep {
        ctx,
        step,
        states,
        code_world,
    } = *failing;
    let st = &ctx.p.plan[step];
    let declared = is_declared(st);
    match st.action.as_str() {
        _ if declared => {
            let ideal = states.get(step + 1).unwrap_or(code_world);
            CodeDifference::DeclaredEffect {
                action: st.action.clone(),
                missed: declared_difference(ctx, st, &states[step], code_world, ideal, ev),
            }
        }
        "pick" => CodeDifference::WrongObject {
            grasped: (0..ctx.n())
                .find(|o| ev.bool(&code_world.objs[*o].held))
                .map(|o| ctx.name(o).to_string()),
            wanted: st.object(0).map_or("?", |o| ctx.name(o.0)).to_string(),
        },
        _ => CodeDifference::Placement(placement_difference(failing, ev)),
    }
}

/// How the code's placement (or other built-in step) differs from the
/// plan step `step`: where the object ends up against where the step puts
/// it (E0502, E0503), or that the step's own placement misses its relation
/// (E0401, which the code is not to blame for).
fn placement_difference(failing: &CodeStep<'_, '_>, ev: &mut Evaluator<'_>) -> Placement {
    let CodeStep {
        ctx,
        step,
        states,
        code_world,
    } = *failing;
    let st = &ctx.p.plan[step];
    let o = st.object(0).map(|o| o.0);
    let object = o.map(|o| Landed {
        name: ctx.name(o).to_string(),
        at: centre(code_world, o, ev),
        relations: relations_of(ctx, code_world, o, ev),
    });
    let relation = format!(
        "{}({}, {})",
        st.relation().unwrap_or("?"),
        o.map_or("?", |o| ctx.name(o)),
        st.object(2).map_or("?", |r| ctx.name(r.0))
    );
    // Where the plan's own step puts the object (the state
    // after the step), and how far the code's release is.
    let planned = match (o, states.get(step + 1), st.action.as_str()) {
        (Some(o), Some(ideal), "place") => {
            let (got, want) = (centre(code_world, o, ev), centre(ideal, o, ev));
            let dist = ((got[0] - want[0]).powi(2) + (got[1] - want[1]).powi(2)).sqrt();
            let relation_holds = st
                .relation()
                .zip(st.object(2))
                .and_then(|(r, rf)| ctx.relation(code_world, r, o, rf.0, 0).ok())
                .is_some_and(|b| ev.bool(&b));
            Some(Planned {
                want,
                got,
                dist,
                relation_holds,
            })
        }
        _ => None,
    };
    let miss = placement_miss(failing, ev, o, planned.as_ref());
    Placement {
        place: st.action == "place",
        relation,
        object,
        planned,
        miss,
    }
}

/// What goes wrong in a placement (`planned`: where the step puts object
/// `o` and where the code does). The plan's own placement missing its
/// relation is a spatial finding, whatever the code does.
fn placement_miss(
    failing: &CodeStep<'_, '_>,
    ev: &mut Evaluator<'_>,
    o: Option<usize>,
    planned: Option<&Planned>,
) -> PlacementMiss {
    let CodeStep {
        ctx,
        step,
        states,
        code_world,
    } = *failing;
    let Some((planned, o)) = planned.zip(o) else {
        return PlacementMiss::NotEstablished;
    };
    let object = ctx.name(o).to_string();
    let far = planned.dist > PLACE_TOLERANCE;
    match planned {
        _ if far && planned.relation_holds => PlacementMiss::FarFromPlan {
            object,
            dist: planned.dist,
        },
        _ if far => PlacementMiss::NotEstablished,
        // Released over the plan's spot, but it lands
        // elsewhere: on another surface.
        Planned { want, got, .. } if (want[2] - got[2]).abs() > 1e-6 => {
            PlacementMiss::OtherSurface {
                object,
                got: got[2],
                want: want[2],
            }
        }
        Planned {
            got,
            relation_holds: false,
            ..
        } => PlacementMiss::PlanMisses {
            object,
            lands: *got,
        },
        _ => PlacementMiss::Disturbs {
            object,
            others: disturbed(ctx, &states[step], code_world, o, ev),
        },
    }
}

/// What the code changed besides the placed object `o`: other objects
/// moved or held (the frame condition of a step).
fn disturbed(
    ctx: &Ctx<'_>,
    before: &World,
    after: &World,
    o: usize,
    ev: &mut Evaluator<'_>,
) -> Vec<Disturbance> {
    let mut out = Vec::new();
    for q in (0..ctx.n()).filter(|q| *q != o) {
        let (b, a) = (&before.objs[q], &after.objs[q]);
        let moved = [(&b.x, &a.x), (&b.y, &a.y), (&b.z, &a.z)]
            .into_iter()
            .any(|(u, v)| (ev.real(u) - ev.real(v)).abs() > 1e-9);
        if moved {
            out.push(Disturbance::Moves(ctx.name(q).to_string()));
        }
        if ev.bool(&a.held) {
            out.push(Disturbance::Held(ctx.name(q).to_string()));
        }
    }
    out
}

/// The relations object `o` is in with the others in world `w`, in the
/// model: `(relation, other)`.
fn relations_of(
    ctx: &Ctx<'_>,
    w: &World,
    o: usize,
    ev: &mut Evaluator<'_>,
) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for name in ctx.p.env.relations.keys() {
        for q in (0..ctx.n()).filter(|q| *q != o) {
            if let Ok(b) = ctx.relation(w, name, o, q, 0) {
                if ev.bool(&b) {
                    out.push((name.clone(), ctx.name(q).to_string()));
                }
            }
        }
    }
    out
}

/// The preconditions of a plan step in world `w`: the action's `pre:`, then
/// the `requires:` of the relation a `place` establishes, each with its text
/// (parameters replaced by the step's arguments; left empty for one true as
/// built, which no query asks and no finding names). The error, if any, is
/// the reason one could not be encoded.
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
            Ok(b) => out.push((text_unless_true(pre, &subst, &b), b)),
            Err(e) => error = Some(e),
        }
    }
    // What the relation a step puts an object in requires: for `place`, and
    // for every placement a declared action's effect makes.
    let declared = is_declared(step);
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
                    Ok(b) => out.push((text_unless_true(req, &rsub, &b), b)),
                    Err(e) => error = Some(e),
                }
            }
        }
    }
    (out, error)
}

/// The text of precondition `pre` (encoded as `b`) with `subst`, or
/// nothing when `b` is true as built.
fn text_unless_true(pre: &Expr, subst: &BTreeMap<String, String>, b: &B) -> String {
    if b.constant() == Some(true) {
        String::new()
    } else {
        show(pre, subst)
    }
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
