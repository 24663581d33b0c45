//! Declared skills, the verifier against the executor: for randomly
//! generated state predicates, plan actions with preconditions and
//! (conditional) effects, primitives whose declared effects are the
//! action's or a mutation of them, scenes and plans, the verifier's verdict
//! (no error, or the first failing step and what fails there) is the one
//! the symbolic executor's run gives: the plan's preconditions evaluated
//! concretely before each step, the primitives' own preconditions, and the
//! executor's reading of each step's declared effect (`plan_deviations`).
//! The two share only the parse of the effect fragment (`ir::effects`).
#![cfg(test)]

use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::Severity;
use grasp_compiler::ir::Program;
use grasp_compiler::resolve::ActionSpace;
use grasp_compiler::{InputFormat, Session};
use grasp_runtime::exec::{eval_bool, plan_deviations, run, Value};
use grasp_verify::Compile;
use proptest::prelude::*;
use std::fmt::Write as _;

const PREDICATES: [&str; 3] = ["p", "q", "r"];
const OBJECTS: [&str; 3] = ["a", "b", "c"];

/// `[not] pred(o)`: predicate index and sign.
type Lit = (usize, bool);

/// An effect list: each item with the condition under which it happens.
type Effects = Vec<(Option<Lit>, Lit)>;

#[derive(Debug, Clone)]
struct Action {
    pre: Vec<Lit>,
    /// (condition, effect): the effect happens when the condition holds.
    effect: Effects,
}

#[derive(Debug, Clone)]
struct Spec {
    actions: Vec<Action>,
    /// Per action: the primitive's effect is the action's, or this one.
    mutated: Vec<Option<Effects>>,
    /// Per primitive: its own preconditions.
    prim_pre: Vec<Vec<Lit>>,
    /// Initially true facts: (predicate, object).
    init: Vec<(usize, usize)>,
    /// Plan steps: (action, object); the code calls the primitive of
    /// `code_action` (usually the same) on `code_object`.
    steps: Vec<(usize, usize, usize, usize)>,
}

fn lit() -> impl Strategy<Value = Lit> {
    (0..PREDICATES.len(), any::<bool>())
}

fn effect() -> impl Strategy<Value = Effects> {
    prop::collection::vec((prop::option::weighted(0.25, lit()), lit()), 1..3)
}

fn spec() -> impl Strategy<Value = Spec> {
    let action = (prop::collection::vec(lit(), 0..2), effect())
        .prop_map(|(pre, effect)| Action { pre, effect });
    (
        prop::collection::vec(action, 1..4),
        prop::collection::vec(prop::option::weighted(0.3, effect()), 3),
        prop::collection::vec(prop::collection::vec(lit(), 0..2), 3),
        prop::collection::vec((0..PREDICATES.len(), 0..OBJECTS.len()), 0..4),
        prop::collection::vec((0..3usize, 0..OBJECTS.len(), 0..10usize, 0..10usize), 1..6),
    )
        .prop_map(|(actions, mutated, prim_pre, init, raw)| {
            let n = actions.len();
            let steps = raw
                .into_iter()
                .map(|(a, o, slip_a, slip_o)| {
                    let a = a % n;
                    // One call in ten goes to another primitive, one in ten
                    // to another object.
                    let ca = if slip_a == 0 { (a + 1) % n } else { a };
                    let co = if slip_o == 0 {
                        (o + 1) % OBJECTS.len()
                    } else {
                        o
                    };
                    (a, o, ca, co)
                })
                .collect();
            Spec {
                actions,
                mutated: mutated.into_iter().take(n).collect(),
                prim_pre: prim_pre.into_iter().take(n).collect(),
                init,
                steps,
            }
        })
}

fn show_lit((p, positive): Lit) -> String {
    format!("{}{}(o)", if positive { "" } else { "not " }, PREDICATES[p])
}

fn show_effect(e: &[(Option<Lit>, Lit)]) -> String {
    e.iter()
        .map(|(when, l)| match when {
            Some(c) => format!("{} -> {}", show_lit(*c), show_lit(*l)),
            None => show_lit(*l),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn source(s: &Spec) -> String {
    let mut out = String::from("use std::tabletop\n\nkind thing { size: (0.05, 0.05, 0.05) }\n\n");
    for p in PREDICATES {
        let _ = writeln!(out, "predicate {p}(o: object)");
    }
    for (i, a) in s.actions.iter().enumerate() {
        let _ = writeln!(out, "action act{i}(o: object) {{");
        if !a.pre.is_empty() {
            let pre: Vec<String> = a.pre.iter().map(|l| show_lit(*l)).collect();
            let _ = writeln!(out, "  pre: {}", pre.join(", "));
        }
        let _ = writeln!(out, "  effect: {}\n}}", show_effect(&a.effect));
        let effect = s.mutated[i].as_ref().unwrap_or(&a.effect);
        let _ = writeln!(out, "primitive do{i}(o: object) {{");
        if !s.prim_pre[i].is_empty() {
            let pre: Vec<String> = s.prim_pre[i].iter().map(|l| show_lit(*l)).collect();
            let _ = writeln!(out, "  pre: {}", pre.join(", "));
        }
        let _ = writeln!(out, "  effect: {}\n}}", show_effect(effect));
    }
    out.push_str("scene {\n");
    for (k, o) in OBJECTS.iter().enumerate() {
        let facts: Vec<&str> = s
            .init
            .iter()
            .filter(|(_, obj)| *obj == k)
            .map(|(p, _)| PREDICATES[*p])
            .collect();
        let extra = if facts.is_empty() {
            String::new()
        } else {
            format!(", {}", facts.join(", "))
        };
        let _ = writeln!(
            out,
            "  {o}: thing {{ at: ({}, 0, 0.025){extra} }}",
            0.3 + 0.1 * k as f64
        );
    }
    out.push_str("}\nplan {\n");
    for (k, (a, o, _, _)) in s.steps.iter().enumerate() {
        let _ = writeln!(out, "  {}: act{a} {}", k + 1, OBJECTS[*o]);
    }
    out.push_str("}\ncode {\n");
    for (k, (_, _, ca, co)) in s.steps.iter().enumerate() {
        let _ = writeln!(out, "  step {} {{ do{ca}({}) }}", k + 1, OBJECTS[*co]);
    }
    out.push_str("}\n");
    out
}

/// The first failure as the executor sees it: (step, code).
fn executor_verdict(p: &Program) -> Option<(u32, Code)> {
    let trace = run(p);
    let (trace, failed) = match trace {
        Ok(t) => (t, None),
        Err(f) => {
            let step = f.failed_step.as_ref().map(|s| s.number);
            (f.trace.clone(), step)
        }
    };
    let deviations = plan_deviations(p, &trace);
    let mut world = grasp_runtime::exec::World::initial(p).unwrap();
    for step in &p.plan {
        let action = p.env.action(ActionSpace::Plan, &step.action).unwrap();
        let o = step.object(0).unwrap();
        let binds = [(action.params[0].name.as_str(), Value::Object(o))];
        for pre in &action.pre {
            if !eval_bool(p, &world, pre, &binds).unwrap() {
                return Some((step.number, Code::Precondition));
            }
        }
        if failed == Some(step.number) {
            return Some((step.number, Code::PrimitiveFails));
        }
        if deviations.iter().any(|d| d.step == step.number) {
            return Some((step.number, Code::MissingEffect));
        }
        match trace.step(step.number) {
            Some(st) => world = st.world_after.clone(),
            None => return None,
        }
    }
    None
}

fn check(s: &Spec) -> Result<(), TestCaseError> {
    let text = source(s);
    let mut session = Session::new();
    let f = session.add_file("declared.grasp", &text);
    let out = session.compile(f, InputFormat::Grasp);
    let errors: Vec<_> = out
        .diagnostics
        .iter()
        .filter(|d| d.severity == Severity::Error)
        .collect();
    prop_assert!(
        errors.iter().all(|d| matches!(
            d.code,
            Code::Precondition | Code::PrimitiveFails | Code::MissingEffect
        )),
        "unexpected diagnostics {:?}\n{text}",
        errors
    );
    let verifier = errors
        .iter()
        .filter_map(|d| d.step.map(|k| (k, d.code)))
        .min_by_key(|(k, _)| *k);
    let executor = executor_verdict(&out.program);
    match (verifier, executor) {
        (None, None) => {}
        (Some((vk, _)), Some((ek, ec))) => {
            prop_assert_eq!(vk, ek, "first failing step\n{}\n{:?}", text, errors);
            let at_step: Vec<Code> = errors
                .iter()
                .filter(|d| d.step == Some(vk))
                .map(|d| d.code)
                .collect();
            prop_assert!(
                at_step.contains(&ec),
                "the executor fails with {:?} at step {}, the verifier says {:?}\n{}",
                ec,
                ek,
                at_step,
                text
            );
        }
        (v, e) => prop_assert!(false, "verifier {v:?}, executor {e:?}\n{text}\n{errors:?}"),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 300,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]
    #[test]
    fn the_verifier_agrees_with_the_executor_on_declared_skills(s in spec()) {
        check(&s)?;
    }
}

/// The generator is not vacuous: its programs pass, and fail in each of the
/// three ways, in the executor (the oracle).
#[test]
fn the_generated_skills_pass_and_fail_in_every_way() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let mut seen: std::collections::BTreeMap<String, usize> = Default::default();
    for _ in 0..300 {
        let s = spec().new_tree(&mut runner).unwrap().current();
        let mut session = Session::new();
        let f = session.add_file("declared.grasp", source(&s));
        let out = session.compile(f, InputFormat::Grasp);
        let verdict = executor_verdict(&out.program)
            .map_or("ok".to_string(), |(_, c)| c.as_str().to_string());
        *seen.entry(verdict).or_default() += 1;
    }
    eprintln!("verdicts of 300 generated programs: {seen:?}");
    for kind in ["ok", "E0301", "E0504", "E0505"] {
        assert!(
            seen.get(kind).copied().unwrap_or(0) >= 15,
            "{kind}: {seen:?}"
        );
    }
}

/// A declared effect that puts an object in a relation needs what the
/// relation requires (`on_top_of`: the reference is stackable and clear),
/// as `place` does; and the executor puts it where the verifier does.
#[test]
fn a_declared_placement_needs_what_its_relation_requires() {
    let program = |reference: &str| {
        format!(
            "use std::tabletop\n\
             primitive push(o: object, d: relation, ref: object) {{ effect: d(o, ref) }}\n\
             action slide(o: object, d: relation, ref: object) {{ pre: hand_empty() effect: d(o, ref) }}\n\
             scene {{ a: cube {{ at: (0.4, 0.1, 0.03) }} b: {reference} }}\n\
             plan {{ 1: slide a top b }}\n\
             code {{ step 1 {{ push(a, top, b) }} }}\n"
        )
    };
    let compile = |src: &str| {
        let mut s = Session::new();
        let f = s.add_file("t.grasp", src);
        s.compile(f, InputFormat::Grasp)
    };
    let can = compile(&program("can { at: (0.5, -0.1, 0.06) }"));
    let errors: Vec<_> = can
        .diagnostics
        .iter()
        .filter(|d| d.severity == Severity::Error)
        .collect();
    assert_eq!(errors.len(), 1, "{errors:#?}");
    assert_eq!(errors[0].code, Code::Precondition);
    assert!(
        errors[0].message.contains("`stackable(b)`"),
        "{}",
        errors[0].message
    );
    let block = compile(&program("block { at: (0.5, -0.1, 0.03) }"));
    assert!(block.diagnostics.is_empty(), "{:#?}", block.diagnostics);
    let trace = run(&block.program).unwrap();
    let facts = grasp_runtime::exec::facts(&block.program, &trace.final_world);
    assert!(facts.contains(&"on_top_of(a, b)".to_string()), "{facts:?}");
    assert!(plan_deviations(&block.program, &trace).is_empty());
}
