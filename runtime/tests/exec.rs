#![cfg(test)]
//! The symbolic executor (`grasp_runtime::exec`): the examples run without
//! a false alarm, hand-made wrong programs fail at the right step with the
//! right span, placements auto-stack, and the final states of two examples
//! are pinned as snapshots.

mod common;
use common::{compile, example, examples_dir};
use grasp_compiler::ir::{Arg, ObjectId, Program};
use grasp_compiler::{InputFormat, Session};
use grasp_runtime::exec::{
    self, arm, eval_bool, eval_num, facts, final_state_json, follow_waypoints, plan_deviations,
    relation_holds, render_failure, render_trace, run, run_from, ErrorKind, Event, ExecFailure,
    Support, Trace, Value, World,
};
use grasp_verify::Compile;
use std::path::Path;

fn id(p: &Program, name: &str) -> ObjectId {
    p.find_object(name)
        .unwrap_or_else(|| panic!("no object `{name}`"))
}

/// Run a program that must fail; the error and the source text of its span.
fn fail(src: &str) -> (Box<ExecFailure>, String) {
    let (s, p) = compile("fail.grasp", src);
    let f = run(&p).expect_err("the program should fail");
    let text = s.sources.slice(f.error.span).to_string();
    (f, text)
}

/// The plan's effect of every plan step holds after the code step of the
/// same number.
fn check_plan_effects(name: &str, p: &Program, trace: &Trace) -> Result<(), String> {
    for ps in &p.plan {
        let Some(st) = trace.step(ps.number) else {
            return Err(format!("{name}: plan step {} has no code step", ps.number));
        };
        let w = &st.world_after;
        if let Some(f) = ps.feature(0) {
            // `follow`: nothing held, the camera over the feature's end.
            let last = p.feature(f).unwrap().path.last().unwrap();
            let ee = w.ee.unwrap();
            if w.holding.is_some() || (ee[0], ee[1], ee[2]) != (last[0], last[1], 0.2) {
                return Err(format!(
                    "{name}: step {} does not end over the end of the feature",
                    ps.number
                ));
            }
            continue;
        }
        let o = ps.object(0).unwrap();
        let ok = match ps.action.as_str() {
            "pick" => w.holding == Some(o),
            "place" => {
                let r = ps.relation().unwrap();
                let reference = ps
                    .args
                    .iter()
                    .filter_map(|a| match a {
                        Arg::Object(o) => Some(*o),
                        Arg::Relation(_) | Arg::Feature(_) => None,
                    })
                    .nth(1)
                    .unwrap();
                w.holding.is_none() && relation_holds(p, w, r, o, reference).unwrap()
            }
            "open" => !w.objects[o.0].closed,
            "close" => w.objects[o.0].closed,
            // A declared action: its effects, as the executor reads them.
            _ => match plan_deviations(p, trace)
                .iter()
                .find(|d| d.step == ps.number)
            {
                Some(d) => return Err(format!("{name}: {}", d.message())),
                None => true,
            },
        };
        if !ok {
            return Err(format!(
                "{name}: after step {} the effect of `{} {}` does not hold; facts: {:?}",
                ps.number,
                ps.action,
                p.object_name(o),
                facts(p, w)
            ));
        }
    }
    Ok(())
}

/// Examples whose code, under the executor's semantics, does not do what
/// their plan says (reported to the examples' owner). Each is run and must
/// still fail the baseline in the way recorded here, so the list stays
/// true: when an example is fixed, remove it from this list.
const KNOWN_BAD: &[(&str, &str)] = &[];

fn baseline(name: &str) -> Result<(), String> {
    let path = examples_dir().join(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let (_, p) = compile(name, &text);
    let trace = run(&p)
        .map_err(|f| format!("{name}: {}\n{}", f.error.message(), render_failure(&p, &f)))?;
    check_plan_effects(name, &p, &trace)
}

#[test]
fn examples_run_and_every_plan_effect_holds() {
    let mut names: Vec<String> = std::fs::read_dir(examples_dir())
        .unwrap()
        .filter_map(|e| {
            let n = e.unwrap().file_name().into_string().unwrap();
            n.ends_with(".grasp").then_some(n)
        })
        .collect();
    names.sort();
    let mut ran = 0;
    let mut problems = Vec::new();
    for name in &names {
        let (_, p) = example(name);
        if p.code.is_empty() || p.objects.iter().any(|o| o.at.is_none()) {
            eprintln!("skipping {name}: no code or no positions");
            continue;
        }
        ran += 1;
        let r = baseline(name);
        match (KNOWN_BAD.iter().find(|(n, _)| n == name), r) {
            (None, Ok(())) => {}
            (None, Err(e)) => problems.push(e),
            (Some((_, want)), Err(e)) => {
                assert!(
                    e.contains(want),
                    "{name} fails differently than recorded:\n{e}\nwanted: {want}"
                );
                eprintln!("known bad: {name}: {want}");
            }
            (Some(_), Ok(())) => {
                problems.push(format!("{name} now passes: remove it from KNOWN_BAD"))
            }
        }
    }
    assert!(ran >= 5, "only {ran} examples ran");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_blocks_trace_reads_well() {
    let (_, p) = example("blocks.grasp");
    let t = run(&p).unwrap();
    let text = render_trace(&p, &t);
    assert!(text.starts_with(
        "step 1: pick `green cuboid`\n    getpos `green cuboid` = (0.3500, -0.2000, 0.0600)\n    moveto (0.3500, -0.2000, 0.0600)\n    pick grasps `green cuboid`\nstep 2: place `green cuboid` on the table\n"
    ), "{text}");
    assert!(
        text.contains(
            "    place puts `red cylinder` on `blue hexagonalprism` at (0.5000, 0.0000, 0.0900)\n"
        ),
        "{text}"
    );
    assert!(text.contains("final state:\n"), "{text}");
    assert!(
        text.contains("    on_top_of(red cylinder, blue hexagonalprism)\n"),
        "{text}"
    );
    // The held object follows the gripper.
    let step2 = t.step(2).unwrap();
    assert!(matches!(
        step2.ops[1].event,
        Event::Moveto { carrying: Some(o), .. } if o == id(&p, "green cuboid")
    ));
}

#[test]
fn a_user_primitive_changes_nothing_and_is_recorded() {
    let (_, p) = example("custom_kinds.grasp");
    let t = run(&p).unwrap();
    let s4 = t.step(4).unwrap();
    let wipe = s4
        .ops
        .iter()
        .position(|o| matches!(&o.event, Event::Other { primitive } if primitive == "wipe"))
        .unwrap();
    // The world is the same before and after `wipe()`; the sponge lands
    // on the tray's floor.
    assert_eq!(s4.headline(&p), "wipe(), then place `sponge` into `tray`");
    assert!(wipe < s4.ops.len() - 1);
    let sponge = id(&p, "sponge");
    let pos = t.final_world.objects[sponge.0].position;
    assert!((pos[2] - 0.02).abs() < 1e-12, "{pos:?}");
}

// ---------------------------------------------------------------- failures

const SCENE: &str = r#"use std::tabletop
scene {
  frame robot
  workspace from (0.2, -0.4, 0) to (0.8, 0.4, 0.5)
  a: cube { at: (0.4, 0, 0.03) }
  b: cube { at: (0.5, 0.2, 0.03) }
  prism: triangularprism { at: (0.3, -0.2, 0.03) }
  drawer: drawer { at: (0.6, -0.2, 0.06), closed }
  edge: cube { at: (0.75, 0.35, 0.03) }
}
"#;

fn program(plan: &str, code: &str) -> String {
    format!("{SCENE}plan {{\n{plan}\n}}\ncode {{\n{code}\n}}\n")
}

#[test]
fn pick_with_nothing_under_the_end_effector() {
    let (f, text) = fail(&program(
        "1: pick a\n2: place a left b\n3: pick b",
        "step 1 { moveto(getpos(a))\n pick() }\n\
         step 2 { moveto(getpos(b, left))\n place() }\n\
         step 3 { moveto(getpos(b, right))\n pick() }",
    ));
    assert_eq!(f.error.kind(), ErrorKind::NothingToPick);
    assert_eq!(f.error.step, 3);
    assert_eq!(text, "pick()");
    assert_eq!(
        f.error.message(),
        "`pick()` at step 3 finds nothing under the end-effector at (0.50, 0.10)"
    );
    assert_eq!(f.trace.steps.len(), 2);
    assert_eq!(f.failed_step.as_ref().unwrap().ops.len(), 2);
}

#[test]
fn pick_with_a_full_hand() {
    let (f, text) = fail(&program(
        "1: pick a\n2: pick b",
        "step 1 { moveto(getpos(a))\n pick() }\nstep 2 { moveto(getpos(b))\n pick() }",
    ));
    assert_eq!(
        (f.error.kind(), f.error.step, text.as_str()),
        (ErrorKind::HandFull, 2, "pick()")
    );
    assert_eq!(
        f.error.message(),
        "`pick()` at step 2 needs an empty hand, but it holds `a`"
    );
}

#[test]
fn place_with_an_empty_hand() {
    let (f, text) = fail(&program(
        "1: place a top b",
        "step 1 { moveto(getpos(b, top))\n place() }",
    ));
    assert_eq!(
        (f.error.kind(), f.error.step, text.as_str()),
        (ErrorKind::HandEmpty, 1, "place()")
    );
    assert_eq!(
        f.error.message(),
        "`place()` at step 1 has nothing to place: the hand is empty"
    );
}

#[test]
fn place_into_a_closed_drawer() {
    let (f, text) = fail(&program(
        "1: pick a\n2: place a into drawer",
        "step 1 { moveto(getpos(a))\n pick() }\nstep 2 { moveto(getpos(drawer, into))\n place() }",
    ));
    assert_eq!(
        (f.error.kind(), f.error.step, text.as_str()),
        (ErrorKind::ClosedContainer, 2, "place()")
    );
    assert_eq!(
        f.error.message(),
        "`place()` at step 2 puts `a` into `drawer`, which is closed"
    );
    // The failing operation changed nothing: `a` still hangs in the hand.
    assert_eq!(f.trace.final_world.holding, Some(ObjectId(0)));
}

#[test]
fn place_on_a_triangular_prism() {
    let (f, text) = fail(&program(
        "1: pick a\n2: place a top prism",
        "step 1 { moveto(getpos(a))\n pick() }\nstep 2 { moveto(getpos(prism, top))\n place() }",
    ));
    assert_eq!(
        (f.error.kind(), f.error.step, text.as_str()),
        (ErrorKind::CannotCarry, 2, "place()")
    );
    assert_eq!(
        f.error.message(),
        "`place()` at step 2 puts `a` on `prism`, which cannot carry it (it is not `stackable`)"
    );
}

#[test]
fn open_while_holding() {
    let (f, text) = fail(&program(
        "1: pick a\n2: open drawer",
        "step 1 { moveto(getpos(a))\n pick() }\nstep 2 { moveto(getpos(drawer))\n open() }",
    ));
    assert_eq!(
        (f.error.kind(), f.error.step, text.as_str()),
        (ErrorKind::HandNotEmpty, 2, "open()")
    );
    assert_eq!(
        f.error.message(),
        "`open()` at step 2 needs an empty hand, but it holds `a`"
    );
}

#[test]
fn moveto_outside_the_workspace() {
    // Behind `edge` is x = 0.85, beyond the workspace's 0.8.
    let (f, text) = fail(&program(
        "1: pick a\n2: place a behind edge",
        "step 1 { moveto(getpos(a))\n pick() }\nstep 2 {\n let p = getpos(edge, behind)\n moveto(p)\n place() }",
    ));
    assert_eq!(
        (f.error.kind(), f.error.step, text.as_str()),
        (ErrorKind::OutsideWorkspace, 2, "moveto(p)")
    );
    assert_eq!(
        f.error.message(),
        "`moveto` at step 2 leaves the workspace: (0.8500, 0.3500, 0.0000) has x = 0.8500 > 0.8000"
    );
}

#[test]
fn open_close_and_the_state_they_check() {
    // Open twice: the second finds it open.
    let (f, text) = fail(&program(
        "1: open drawer\n2: open drawer",
        "step 1 { moveto(getpos(drawer))\n open() }\nstep 2 { moveto(getpos(drawer))\n open() }",
    ));
    assert_eq!(
        (f.error.kind(), f.error.step, text.as_str()),
        (ErrorKind::AlreadyOpen, 2, "open()")
    );
    assert_eq!(
        f.error.message(),
        "`open()` at step 2 finds `drawer` already open"
    );
    // Close a closed drawer.
    let (f, _) = fail(&program(
        "1: close drawer",
        "step 1 { moveto(getpos(drawer))\n close() }",
    ));
    assert_eq!(f.error.kind(), ErrorKind::AlreadyClosed);
    // Nothing openable under the end-effector.
    let (f, _) = fail(&program(
        "1: open drawer",
        "step 1 { moveto(getpos(a))\n open() }",
    ));
    assert_eq!(f.error.kind(), ErrorKind::NothingToOpen);
    assert_eq!(
        f.error.message(),
        "`open()` at step 1 finds nothing openable under the end-effector at (0.40, 0.00)"
    );
    // Before any moveto.
    let (f, _) = fail(&program("1: open drawer", "step 1 { open() }"));
    assert_eq!(f.error.kind(), ErrorKind::NoEndEffector);
}

#[test]
fn a_closed_container_hides_what_is_inside() {
    // The cube is in the drawer; the drawer is shut; the gripper reaches
    // the drawer first (it is higher), which is not graspable.
    let src = r#"use std::tabletop
scene {
  drawer: drawer { at: (0.6, 0, 0.06), closed }
  c: cube { at: (0.6, 0, 0.07) }
}
plan { 1: pick c }
code { step 1 { moveto(getpos(c))
 pick() } }
"#;
    let (f, _) = fail(src);
    assert_eq!(f.error.kind(), ErrorKind::NotGraspable);
    assert_eq!(
        f.error.message(),
        "`pick()` at step 1 reaches `drawer`, which is not `graspable`"
    );
    // A cube that sticks out of a shut container is still enclosed.
    let src = r#"use std::tabletop
kind crate { size: (0.2, 0.2, 0.04), interior: (0.18, 0.18, 0.03), container, openable }
scene {
  box: crate { at: (0.6, 0, 0.02), closed }
  c: cube { at: (0.6, 0, 0.04) }
}
plan { 1: pick c }
code { step 1 { moveto(getpos(c))
 pick() } }
"#;
    let (f, _) = fail(src);
    assert_eq!(f.error.kind(), ErrorKind::Enclosed);
    assert_eq!(
        f.error.message(),
        "`pick()` at step 1 cannot reach `c`: it is inside `box`, which is closed"
    );
}

#[test]
fn an_object_without_a_position_is_an_error_at_the_object() {
    let (f, text) = fail(
        "use std::tabletop\nscene {\n  a: cube { at: (0.4, 0, 0.03) }\n  \"lost cube\": cube { color: red }\n}\n",
    );
    assert_eq!(
        (f.error.kind(), f.error.step),
        (ErrorKind::MissingPosition, 0)
    );
    assert_eq!(text, "\"lost cube\"");
    assert!(
        f.error.message().contains("`lost cube` has no position"),
        "{}",
        f.error.message()
    );
    assert!(f.failed_step.is_none());
}

const HELD_TARGET: &str = r#"use std::tabletop
relation beside(a, b) {
  target: (x(b) - (size_x(b) + size_x(a)) / 2 - 0.1, y(b), bottom(b))
  holds: true
}
scene { a: cube { at: (0.4, 0, 0.03) }
  b: cube { at: (0.5, 0.2, 0.03) } }
plan { 1: pick a
 2: place a beside b }
"#;

/// A target may speak of its first parameter: the object held when
/// `getpos` runs (std::longvil's offsets by the held object's extent).
#[test]
fn a_target_may_depend_on_the_held_object() {
    let src = format!(
        "{HELD_TARGET}code {{ step 1 {{ moveto(getpos(a))\n pick() }}\n step 2 {{ moveto(getpos(b, beside))\n place() }} }}\n"
    );
    let mut s = Session::new();
    let file = s.add_file("t.grasp", src);
    let out = s.compile(file, InputFormat::Grasp);
    let t = run(&out.program).expect("runs");
    let a = t.final_world.objects.first().expect("a").position;
    // 0.5 − (0.06 + 0.06) / 2 − 0.1: the held cube's extent counts.
    assert!(
        (a[0] - 0.34).abs() < 1e-9 && (a[1] - 0.2).abs() < 1e-9,
        "{a:?}"
    );
}

/// With nothing held such a target has no value: the executor says so.
#[test]
fn a_target_of_the_held_object_needs_one() {
    let src = format!(
        "{HELD_TARGET}code {{ step 1 {{ let t = getpos(b, beside)\n moveto(getpos(a))\n pick() }}\n step 2 {{ moveto(t)\n place() }} }}\n"
    );
    let mut s = Session::new();
    let file = s.add_file("t.grasp", src);
    let out = s.compile(file, InputFormat::Grasp);
    let f = run(&out.program).expect_err("the target is bad");
    assert_eq!((f.error.kind(), f.error.step), (ErrorKind::BadTarget, 1));
    assert_eq!(s.sources.slice(f.error.span), "getpos(b, beside)");
    assert!(
        f.error
            .message()
            .contains("depends on the held object `a`, and the gripper holds nothing"),
        "{}",
        f.error.message()
    );
}

// ---------------------------------------------------------------- stacking

#[test]
fn placing_on_an_occupied_spot_stacks_and_is_recorded() {
    // `c` stands where `right of b` is: placing `a` there lands on `c`.
    let src = r#"use std::tabletop
scene {
  a: cube { at: (0.4, 0.3, 0.03) }
  b: cube { at: (0.5, 0.1, 0.03) }
  c: cylinder { at: (0.5, 0.0, 0.03) }
}
plan { 1: pick a
 2: place a right b }
code { step 1 { moveto(getpos(a))
 pick() }
 step 2 { moveto(getpos(b, right))
 place() } }
"#;
    let (_, p) = compile("stack.grasp", src);
    let t = run(&p).unwrap();
    let (a, b, c) = (id(&p, "a"), id(&p, "b"), id(&p, "c"));
    let places: Vec<_> = t.placements().collect();
    assert_eq!(places.len(), 1);
    assert_eq!(places[0].step, 2);
    assert_eq!(places[0].object, a);
    assert_eq!(places[0].support, Support::On(c));
    assert_eq!(places[0].support.object(), Some(c));
    let pos = t.final_world.objects[a.0].position;
    assert!(
        (pos[0] - 0.5).abs() < 1e-12 && pos[1].abs() < 1e-12 && (pos[2] - 0.09).abs() < 1e-12,
        "{pos:?}"
    );
    let w = &t.final_world;
    assert!(relation_holds(&p, w, "on_top_of", a, c).unwrap());
    assert!(
        relation_holds(&p, w, "top", a, c).unwrap(),
        "aliases name the same relation"
    );
    // Still right of `b`, as the plan says: the relations ignore height.
    assert!(relation_holds(&p, w, "right", a, b).unwrap());
    let fs = facts(&p, w);
    assert!(fs.contains(&"on_top_of(a, c)".to_string()), "{fs:?}");
    assert!(
        !fs.iter().any(|f| f.starts_with("top(")),
        "aliases are not facts: {fs:?}"
    );
}

#[test]
fn the_highest_surface_wins_and_a_box_has_a_floor() {
    let src = r#"use std::tabletop
scene {
  box: box { at: (0.5, 0, 0.06) }
  a: cube { at: (0.3, 0.2, 0.03) }
  b: cube { at: (0.3, -0.2, 0.03) }
}
plan { 1: pick a
 2: place a into box
 3: pick b
 4: place b top a }
code { step 1 { moveto(getpos(a))
 pick() }
 step 2 { moveto(getpos(box, into))
 place() }
 step 3 { moveto(getpos(b))
 pick() }
 step 4 { moveto(getpos(box, into))
 place() } }
"#;
    let (_, p) = compile("box.grasp", src);
    let t = run(&p).unwrap();
    let (bx, a, b) = (id(&p, "box"), id(&p, "a"), id(&p, "b"));
    let places: Vec<_> = t.placements().map(|pl| (pl.object, pl.support)).collect();
    assert_eq!(places, vec![(a, Support::Into(bx)), (b, Support::On(a))]);
    // The floor is 0.01 above the table: a's centre at 0.04, b's at 0.10.
    assert!((t.final_world.objects[a.0].position[2] - 0.04).abs() < 1e-12);
    assert!((t.final_world.objects[b.0].position[2] - 0.10).abs() < 1e-12);
    let fs = facts(&p, &t.final_world);
    assert!(
        fs.contains(&"into(a, box)".to_string()) && fs.contains(&"on_top_of(b, a)".to_string()),
        "{fs:?}"
    );
    // The bin is deep enough (its rim at 0.12) for the second cube too.
    assert!(fs.contains(&"into(b, box)".to_string()), "{fs:?}");
}

// ---------------------------------------------------------------- formulas

#[test]
fn formulas_evaluate_over_the_world() {
    let src = r#"use std::tabletop
predicate near(a, b) = abs(x(a) - x(b)) + abs(y(a) - y(b)) < 0.25
predicate related(r: relation, a, b) = r(a, b)
predicate some_cube_left_of(b) = exists c: cube. left(c, b)
predicate forever(o) = forever(o)
predicate geometry(o) = top(o) == 0.06 and bottom(o) == 0 and size_x(o) == 0.06 and interior_z(o) == 0.06 and max(x(o), 1) == 1 and min(-1, y(o)) == -1
scene {
  a: cube { at: (0.4, 0, 0.03) }
  b: cube { at: (0.4, 0.2, 0.03) }
  p: triangularprism { at: (0.4, -0.2, 0.03) }
}
"#;
    let (_, p) = compile("f.grasp", src);
    let w = World::initial(&p).unwrap();
    let def = |n: &str| p.env.predicates[n].definition.as_ref().unwrap();
    let (a, b, pr) = (id(&p, "a"), id(&p, "b"), id(&p, "p"));
    let ab = [("a", Value::Object(a)), ("b", Value::Object(b))];
    assert!(eval_bool(&p, &w, def("near"), &ab).unwrap());
    let rel = |r| {
        [
            ("r", Value::Relation(r)),
            ("a", Value::Object(b)),
            ("b", Value::Object(a)),
        ]
    };
    assert!(eval_bool(&p, &w, def("related"), &rel("left")).unwrap());
    assert!(!eval_bool(&p, &w, def("related"), &rel("right")).unwrap());
    assert!(eval_bool(&p, &w, def("some_cube_left_of"), &[("b", Value::Object(a))]).unwrap());
    // The prism is not a cube: nothing of kind cube is left of b.
    assert!(!eval_bool(&p, &w, def("some_cube_left_of"), &[("b", Value::Object(b))]).unwrap());
    assert!(eval_bool(&p, &w, def("geometry"), &[("o", Value::Object(a))]).unwrap());
    // Recursion is cut at 64 levels.
    let e = eval_bool(&p, &w, def("forever"), &[("o", Value::Object(a))]).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Eval);
    assert!(
        e.message().contains("more than 64 levels"),
        "{}",
        e.message()
    );
    // Library predicates and flags.
    let clear = def("clear");
    assert!(eval_bool(&p, &w, clear, &[("b", Value::Object(a))]).unwrap());
    let hand_empty = def("hand_empty");
    assert!(eval_bool(&p, &w, hand_empty, &[]).unwrap());
    let stackable = &p.env.relations["on_top_of"].requires[0];
    assert!(eval_bool(&p, &w, stackable, &[("b", Value::Object(a))]).unwrap());
    assert!(!eval_bool(&p, &w, stackable, &[("b", Value::Object(pr))]).unwrap());
    // Numbers.
    let target = p.env.relations["left"].target.as_ref().unwrap();
    let grasp_compiler::syntax::ast::Expr::Tuple(items, _) = target else {
        panic!()
    };
    assert!((eval_num(&p, &w, &items[1], &[("b", Value::Object(a))]).unwrap() - 0.1).abs() < 1e-12);
    // An unbound name is an error, not a guess.
    let e = eval_num(&p, &w, &items[1], &[]).unwrap_err();
    assert_eq!(e.message(), "`b` is not bound here");
}

#[test]
fn a_held_object_is_in_no_relation() {
    let (_, p) = example("blocks.grasp");
    let t = run(&p).unwrap();
    let w1 = &t.step(5).unwrap().world_after;
    let (red, blue) = (id(&p, "red cylinder"), id(&p, "blue hexagonalprism"));
    assert_eq!(w1.holding, Some(red));
    for r in p.env.relations.keys() {
        assert!(!relation_holds(&p, w1, r, red, blue).unwrap());
        assert!(!relation_holds(&p, w1, r, blue, red).unwrap());
    }
    let fs = facts(&p, w1);
    assert!(fs.contains(&"holding(red cylinder)".to_string()), "{fs:?}");
    assert!(
        !fs.iter()
            .any(|f| f.contains("red cylinder,") || f.contains(", red cylinder)")),
        "{fs:?}"
    );
    // But quantifiers see it: `hand_empty()` is false.
    let he = p.env.predicates["hand_empty"].definition.as_ref().unwrap();
    assert!(!eval_bool(&p, w1, he, &[]).unwrap());
}

#[test]
fn run_from_replays_a_given_world() {
    let (_, p) = example("tower.grasp");
    let mut w = World::initial(&p).unwrap();
    // A world where the hand already holds `base`: step 1 cannot pick.
    let base = id(&p, "base");
    w.objects[base.0].held = true;
    w.holding = Some(base);
    let f = run_from(&p, w).unwrap_err();
    assert_eq!((f.error.kind(), f.error.step), (ErrorKind::HandFull, 1));
    assert_eq!(
        f.error.message(),
        "`pick()` at step 1 needs an empty hand, but it holds `base`"
    );
}

#[test]
fn the_drawer_example_opens_fills_and_closes() {
    let (_, p) = example("drawer.grasp");
    let t = run(&p).unwrap();
    let fs = facts(&p, &t.final_world);
    assert!(fs.contains(&"closed(drawer)".to_string()), "{fs:?}");
    assert!(
        fs.contains(&"into(green cube, drawer)".to_string()),
        "{fs:?}"
    );
    let j = final_state_json(&p, &t.final_world);
    assert_eq!(j["objects"]["drawer"]["open"], serde_json::json!(false));
    assert_eq!(j["objects"]["green cube"]["open"], serde_json::Value::Null);
    assert_eq!(
        j["objects"]["green cube"]["position"],
        serde_json::json!([0.6, 0.0, 0.07])
    );
    let opened = &t.step(1).unwrap().world_after;
    assert!(!opened.objects[id(&p, "drawer").0].closed);
}

// ---------------------------------------------------------------- snapshots

fn state_snapshot(name: &str) -> String {
    let (_, p) = example(name);
    let t = run(&p).unwrap();
    serde_json::to_string_pretty(&final_state_json(&p, &t.final_world)).unwrap()
}

#[test]
fn blocks_final_state() {
    insta::assert_snapshot!(state_snapshot("blocks.grasp"));
}

#[test]
fn tower_final_state() {
    insta::assert_snapshot!(state_snapshot("tower.grasp"));
}

// ---------------------------------------------------------------- LongVIL

const LONGVIL_SCENE: &str = r#"use std::tabletop
scene level2_6_blockmanipulation_5 {
  frame robot
  "blue hexagonalprism": hexagonalprism { color: blue, at: (-0.1777065247297287, -0.6344751119613647, 0.029999999329447746) }
  "green cuboid": cuboid { color: green, at: (0.06764812767505646, -0.5436041951179504, 0.029999999329447746) }
  "purple triangularprism": triangularprism { color: purple, at: (-0.17510880529880524, -0.4446121156215668, 0.029999999329447746) }
  "red cylinder": cylinder { color: red, at: (0.08106832951307297, -0.30435678362846375, 0.029999999329447746) }
}
"#;

fn longvil(last_plan: &str, last_target: &str) -> String {
    format!(
        r#"{LONGVIL_SCENE}
plan {{
  1: pick "green cuboid"
  2: place "green cuboid" front "blue hexagonalprism"
  3: pick "purple triangularprism"
  4: place "purple triangularprism" left "blue hexagonalprism"
  5: pick "red cylinder"
  6: {last_plan}
}}
code {{
  step 1 {{
    let green_cuboid_pos = getpos("green cuboid")
    moveto(green_cuboid_pos)
    pick()
  }}
  step 2 {{
    let blue_hexagonalprism_front = getpos("blue hexagonalprism", front)
    moveto(blue_hexagonalprism_front)
    place()
  }}
  step 3 {{
    let purple_triangularprism_pos = getpos("purple triangularprism")
    moveto(purple_triangularprism_pos)
    pick()
  }}
  step 4 {{
    let blue_hexagonalprism_left = getpos("blue hexagonalprism", left)
    moveto(blue_hexagonalprism_left)
    place()
  }}
  step 5 {{
    let red_cylinder_pos = getpos("red cylinder")
    moveto(red_cylinder_pos)
    pick()
  }}
  step 6 {{
    let target = {last_target}
    moveto(target)
    place()
  }}
}}
"#
    )
}

/// The LongVIL example task (level2_6_blockmanipulation_5) and GPT-4o's
/// prediction for it, whose last placement is relative to the wrong
/// reference: `right` of the purple prism, which is where the blue prism
/// stands, so the cylinder lands on the blue prism and the final state is
/// the reference's (LongVIL's FSA of 1.0 for this prediction).
#[test]
fn longvil_prediction_reaches_the_reference_final_state() {
    let corpus = Path::new("/work/shared/corpus/longvil");
    let task = corpus.join("data/example/example/example.json");
    let result = corpus.join("output/data/example/example/example_clean/gpt-4o-gpt-4o/Result.json");
    let from_corpus = match (
        std::fs::read_to_string(&task),
        std::fs::read_to_string(&result),
    ) {
        (Ok(t), Ok(r)) => Some((
            serde_json::from_str::<serde_json::Value>(&t).unwrap(),
            serde_json::from_str::<serde_json::Value>(&r).unwrap(),
        )),
        _ => {
            eprintln!(
                "skipping the corpus cross-check: {} is absent; the task is written out inline",
                corpus.display()
            );
            None
        }
    };
    let (_, reference) = compile(
        "reference.grasp",
        &longvil(
            r#"place "red cylinder" top "blue hexagonalprism""#,
            r#"getpos("blue hexagonalprism", top)"#,
        ),
    );
    let (_, predicted) = compile(
        "predicted.grasp",
        &longvil(
            r#"place "red cylinder" right "purple triangularprism""#,
            r#"getpos("purple triangularprism", right)"#,
        ),
    );
    if let Some((task, result)) = &from_corpus {
        // The inline scene is the task's. (serde_json without its
        // `float_roundtrip` feature may read a decimal 1 ulp off, so this
        // compares to 1e-15, not exactly.)
        for o in &reference.objects {
            let p = &task["positions"][&o.name];
            let at = o.at.unwrap();
            for (axis, v) in ["x", "y", "z"].iter().zip(at) {
                let j = p[axis].as_f64().unwrap();
                assert!((j - v).abs() < 1e-15, "{} {axis}: {j} vs {v}", o.name);
            }
        }
        let code = result["code"].as_array().unwrap();
        assert!(code
            .last()
            .unwrap()
            .as_str()
            .unwrap()
            .contains("getpos('purple triangularprism','right')"));
    }
    let rt = run(&reference).unwrap();
    let pt = run(&predicted).unwrap();
    check_plan_effects("reference", &reference, &rt).unwrap();
    check_plan_effects("predicted", &predicted, &pt).unwrap();

    let rf = facts(&reference, &rt.final_world);
    assert!(
        rf.contains(&"on_top_of(red cylinder, blue hexagonalprism)".to_string()),
        "{rf:?}"
    );
    let blue = id(&predicted, "blue hexagonalprism");
    let red = id(&predicted, "red cylinder");
    let last = pt.placements().last().unwrap();
    assert_eq!(
        (last.step, last.object, last.support),
        (6, red, Support::On(blue))
    );
    assert_eq!(facts(&predicted, &pt.final_world), rf);
    for (i, (a, b)) in rt
        .final_world
        .objects
        .iter()
        .zip(&pt.final_world.objects)
        .enumerate()
    {
        for k in 0..3 {
            assert!(
                (a.position[k] - b.position[k]).abs() < 1e-6,
                "object {i} axis {k}: {:?} vs {:?}",
                a.position,
                b.position
            );
        }
    }
    assert_eq!(
        final_state_json(&reference, &rt.final_world),
        final_state_json(&predicted, &pt.final_world)
    );
}

#[test]
fn the_public_paths_agree() {
    // `exec::eval` gives values; a relation literal is a relation value.
    let (_, p) = example("blocks.grasp");
    let w = World::initial(&p).unwrap();
    let def = p.env.predicates["clear"].definition.as_ref().unwrap();
    let v = exec::eval(&p, &w, def, &[("b", Value::Object(ObjectId(0)))]).unwrap();
    assert_eq!(v, Value::Bool(true));
}

// ---------------------------------------------------------------- follow

/// The waypoints of `follow`: 2 cm apart along each segment, the corners
/// and the end kept, all at 0.2 m whatever the path's z.
#[test]
fn follow_waypoints_are_2cm_apart_at_camera_height() {
    // Segments of 10 cm and 5 cm (z of the path ignored).
    let path = [[0.4, 0.1, 0.0], [0.48, 0.16, 0.05], [0.48, 0.11, 0.0]];
    let w = follow_waypoints(&path);
    let expect = [
        [0.4, 0.1],
        [0.416, 0.112],
        [0.432, 0.124],
        [0.448, 0.136],
        [0.464, 0.148],
        [0.48, 0.16],
        [0.48, 0.14],
        [0.48, 0.12],
        [0.48, 0.11],
    ];
    assert_eq!(w.len(), expect.len(), "{w:?}");
    for (p, e) in w.iter().zip(&expect) {
        assert!(
            (p[0] - e[0]).abs() < 1e-12 && (p[1] - e[1]).abs() < 1e-12,
            "{p:?} != {e:?}"
        );
        assert_eq!(p[2], arm::FOLLOW_HEIGHT);
    }
    for pair in w.windows(2) {
        let d = ((pair[1][0] - pair[0][0]).powi(2) + (pair[1][1] - pair[0][1]).powi(2)).sqrt();
        assert!(d <= arm::FOLLOW_STEP + 1e-12 && d > 1e-3, "a gap of {d}");
    }
    // A segment without length, and a path of one repeated point.
    assert_eq!(
        follow_waypoints(&[[0.4, 0.0, 0.0], [0.4, 0.0, 0.0], [0.44, 0.0, 0.0]]).len(),
        3
    );
    assert_eq!(
        follow_waypoints(&[[0.4, 0.0, 0.0], [0.4, 0.0, 0.0]]).len(),
        1
    );
}

const CORD: &str = r#"use std::tabletop
scene {
  workspace from (0.2, -0.4, 0) to (0.8, 0.4, 0.5)
  feature cord { color: red, path: [(0.4, 0.1, 0), (0.5, 0.1, 0)] }
  feature long_cord { path: [(0.4, 0.1, 0), (0.7, 0.5, 0)] }
  a: cube { at: (0.4, -0.2, 0.03) }
}
"#;

#[test]
fn follow_moves_the_end_effector_and_nothing_else() {
    let (_, p) = compile(
        "follow.grasp",
        &format!("{CORD}plan {{ 1: follow cord }}\ncode {{ step 1 {{ follow(cord) }} }}"),
    );
    let t = run(&p).unwrap();
    let st = t.step(1).unwrap();
    let Event::Follow { feature, waypoints } = &st.ops[0].event else {
        panic!("{:?}", st.ops[0].event)
    };
    assert_eq!(p.feature_name(*feature), "cord");
    assert_eq!(waypoints.len(), 6);
    assert_eq!(st.world_after.ee, Some([0.5, 0.1, 0.2]));
    assert_eq!(st.world_after.objects, World::initial(&p).unwrap().objects);
    assert_eq!(st.ops[0].headline(&p).as_deref(), Some("follow `cord`"));
}

#[test]
fn follow_with_something_in_the_hand_fails() {
    let (f, text) = fail(&format!(
        "{CORD}plan {{ 1: pick a\n2: follow cord }}\ncode {{ step 1 {{ moveto(getpos(a))\n pick() }}\nstep 2 {{ follow(cord) }} }}"
    ));
    assert_eq!(
        (f.error.kind(), f.error.step, text.as_str()),
        (ErrorKind::HandNotEmpty, 2, "follow(cord)")
    );
    assert_eq!(
        f.error.message(),
        "`follow` at step 2 needs an empty hand (the camera end-effector carries nothing), but it holds `a`"
    );
}

#[test]
fn follow_outside_the_workspace_fails_before_moving() {
    let (f, text) = fail(&format!(
        "{CORD}plan {{ 1: follow long_cord }}\ncode {{ step 1 {{ follow(long_cord) }} }}"
    ));
    assert_eq!(
        (f.error.kind(), f.error.step, text.as_str()),
        (ErrorKind::OutsideWorkspace, 1, "follow(long_cord)")
    );
    assert!(
        f.error
            .message()
            .starts_with("`follow` at step 1 leaves the workspace along `long_cord`: ")
            && f.error.message().ends_with("has y = 0.4040 > 0.4000"),
        "{}",
        f.error.message()
    );
    assert_eq!(f.trace.final_world.ee, None);
}

#[test]
fn follow_final_state() {
    insta::assert_snapshot!(state_snapshot("follow.grasp"));
}

/// Issue 12: a feature ending at x = 1e9 (no workspace, as under
/// `run --unchecked`) needed 5·10¹⁰ waypoints, allocated without bound. The
/// executor refuses a path of more than `MAX_WAYPOINTS` at the `follow`
/// (here 2.2 km of zigzag between x = ±99 m, each point within what the
/// checker accepts), and `follow_waypoints` never makes more.
#[test]
fn follow_along_an_absurdly_long_feature_is_an_error() {
    let zigzag: Vec<String> = (0..12)
        .map(|i| format!("({}, 0.1, 0)", if i % 2 == 0 { -99 } else { 99 }))
        .collect();
    let src = format!(
        "use std::tabletop\nscene {{\n  feature cord {{ path: [{}] }}\n}}\n\
         plan {{\n  1: follow cord\n}}\ncode {{\n  step 1 {{\n    follow(cord)\n  }}\n}}\n",
        zigzag.join(", ")
    );
    let (f, text) = fail(&src);
    assert_eq!(
        (f.error.kind(), f.error.step, text.as_str()),
        (ErrorKind::TooManyWaypoints, 1, "follow(cord)")
    );
    assert!(
        f.error.message().contains("at most 100000"),
        "{}",
        f.error.message()
    );
    // The waypoints themselves are bounded, whatever the path.
    assert!(follow_waypoints(&[[0.0, 0.0, 0.0], [1e9, 0.0, 0.0]]).len() <= arm_max_waypoints());
}

fn arm_max_waypoints() -> usize {
    grasp_runtime::exec::MAX_WAYPOINTS + 1
}
