#![cfg(test)]
//! The physics backend (`grasp_runtime::sim`): every example agrees with the
//! symbolic executor, an unstable tower is caught, IK round trips, replayed
//! actions reproduce a square, and bad scenes give clear errors.

mod common;
use common::examples_dir;
use grasp_compiler::ir::arm;
use grasp_compiler::ir::Program;
use grasp_compiler::resolve::RobotInfo;
use grasp_runtime::sim::kinematics::{tool_down, Arm, DH, HOME};
use grasp_runtime::sim::replay::{replay, ReplayOptions};
use grasp_runtime::sim::{self, FindingKind, SimErrorKind, SimFailure, SimOptions};
use proptest::prelude::*;

/// Grasp source compiled without front-end errors (see `common::compile`).
fn compile(name: &str, src: &str) -> Program {
    common::compile(name, src).1
}

/// A bundled example, compiled.
fn example(name: &str) -> Program {
    common::example(name).1
}

fn run_example(name: &str) {
    let p = example(name);
    let r = sim::run(&p, &SimOptions::default())
        .unwrap_or_else(|e| panic!("{name} does not run in sim: {e}"));
    assert!(
        r.findings.is_empty(),
        "{name} has findings in sim: {:#?}",
        r.findings
    );
    assert!(r.agrees(), "{name} does not agree");
    let sym = grasp_runtime::exec::run(&p).unwrap();
    assert_eq!(
        grasp_runtime::exec::facts(&p, &r.final_world),
        grasp_runtime::exec::facts(&p, &sym.final_world),
        "{name}: final facts differ"
    );
    assert!(!r.trajectory.poses.is_empty());
}

#[test]
fn example_blocks() {
    run_example("blocks.grasp");
}
#[test]
fn example_cleanup() {
    run_example("cleanup.grasp");
}
#[test]
fn example_vegetables() {
    run_example("vegetables.grasp");
}
#[test]
fn example_drawer() {
    run_example("drawer.grasp");
}
#[test]
fn example_tower() {
    run_example("tower.grasp");
}
#[test]
fn example_long_horizon() {
    run_example("long_horizon.grasp");
}
#[test]
fn example_custom_kinds() {
    run_example("custom_kinds.grasp");
}
#[test]
fn example_kitchen_demo() {
    refused_without_a_robot("kitchen_demo.grasp");
}
#[test]
fn example_demo_drawer() {
    refused_without_a_robot("demo_drawer.grasp");
}

/// A demonstration on its own (`use std::video2demo`) has no arm to
/// simulate: the sim says so instead of running nothing.
fn refused_without_a_robot(name: &str) {
    let p = example(name);
    assert!(p.env.robot.is_none() && p.code.is_empty());
    match sim::run(&p, &SimOptions::default()) {
        Err(SimFailure::Sim(e)) => {
            assert_eq!(e.kind(), SimErrorKind::NoRobot);
            assert!(e.message().contains("declares no robot"), "{}", e.message());
        }
        other => panic!("{name}: expected the no-robot refusal, got {other:?}"),
    }
}
#[test]
fn example_follow() {
    run_example("follow.grasp");
}

/// Declared primitives run in sim: their discrete facts are the symbolic
/// executor's and the run says so, step by step; nothing is a finding.
#[test]
fn example_kitchen() {
    run_example("kitchen.grasp");
    let p = example("kitchen.grasp");
    let r = sim::run(&p, &SimOptions::default()).unwrap();
    let said: Vec<(u32, &str)> = r
        .symbolic_only
        .iter()
        .map(|(s, _, m)| (*s, m.as_str()))
        .collect();
    assert_eq!(said.len(), 4, "{said:#?}");
    assert!(
        said.iter().any(|(s, m)| *s == 2
            && m.contains("`switch_on(tap)`")
            && m.contains("`is_on(tap)`")
            && m.contains("no body in the simulation")),
        "{said:#?}"
    );
    let facts = grasp_runtime::exec::facts(&p, &r.final_world);
    assert!(facts.contains(&"filled(bowl)".to_string()), "{facts:?}");
    assert!(facts.contains(&"is_off(tap)".to_string()), "{facts:?}");
}

/// A declared geometric effect: the sim sets the pushed object's pose to
/// the symbolic executor's (and says the arm did not move it), then the
/// arm stacks on it physically.
#[test]
fn example_push() {
    run_example("push.grasp");
    let p = example("push.grasp");
    let r = sim::run(&p, &SimOptions::default()).unwrap();
    assert_eq!(r.symbolic_only.len(), 1, "{:#?}", r.symbolic_only);
    assert!(r.symbolic_only[0]
        .2
        .contains("puts `cube` where the symbolic executor does"));
}

#[test]
fn example_wipe() {
    run_example("wipe.grasp");
}

/// Every `.grasp` file in `examples/` has a test above.
#[test]
fn every_example_is_covered() {
    let covered = [
        "blocks",
        "cleanup",
        "vegetables",
        "drawer",
        "tower",
        "long_horizon",
        "custom_kinds",
        "kitchen_demo",
        "demo_drawer",
        "follow",
        "kitchen",
        "push",
        "wipe",
    ];
    for e in std::fs::read_dir(examples_dir()).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_some_and(|x| x == "grasp") {
            let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
            assert!(covered.contains(&stem.as_str()), "no sim test for {stem}");
        }
    }
}

/// A cube released 60% of a cube's width off its support's centre: the
/// symbolic executor puts it on top (its footprint overlaps), the physics
/// lets it fall.
#[test]
fn unstable_tower_is_detected() {
    // The target: 3.6 cm (60% of 6 cm) off the base's centre in y, on top of
    // the base. `getpos(base, top)` is its centre; a custom relation gives
    // the offset.
    let src = r#"
use std::tabletop
relation offset_top(a, b) {
  target: (x(b), y(b) + 0.036, top(b))
  holds: abs(x(a) - x(b)) < (size_x(a) + size_x(b)) / 2 and abs(bottom(a) - top(b)) <= 0.01
}
scene unstable {
  frame robot
  base: cube { color: red, at: (0.5, 0, 0.03) }
  upper: cube { color: blue, at: (0.35, 0.2, 0.03) }
}
code unstable {
  step 1 {
    moveto(getpos(upper))
    pick()
  }
  step 2 {
    moveto(getpos(base, offset_top))
    place()
  }
}
"#;
    let p = compile("unstable.grasp", src);
    let r = sim::run(&p, &SimOptions::default()).unwrap();
    assert!(!r.agrees(), "the falling cube was not detected");
    assert_eq!(r.diverged_at, Some(2));
    let f = r
        .findings
        .iter()
        .find(|f| f.kind() == FindingKind::Diverged)
        .unwrap();
    assert!(f.message().contains("`upper`"), "{}", f.message());
}

/// The same scene placed centred is stable (the near miss of the test
/// above).
#[test]
fn centred_tower_is_stable() {
    let src = r#"
use std::tabletop
scene stable {
  frame robot
  base: cube { color: red, at: (0.5, 0, 0.03) }
  upper: cube { color: blue, at: (0.35, 0.2, 0.03) }
}
code stable {
  step 1 {
    moveto(getpos(upper))
    pick()
  }
  step 2 {
    moveto(getpos(base, top))
    place()
  }
}
"#;
    let p = compile("stable.grasp", src);
    let r = sim::run(&p, &SimOptions::default()).unwrap();
    assert!(r.agrees(), "{:#?}", r.findings);
}

/// Two fixed poles 5 mm beside a cube: going down to the cube, the wrist
/// link above the flange (4 cm thick) sweeps through them. The links
/// are not physical, so the poles stay and the states agree; the collision
/// is a finding naming the pole and the step.
#[test]
fn arm_hitting_an_object_is_a_finding() {
    let src = r#"
use std::tabletop
kind pole { size: (0.02, 0.02, 0.5) }
scene poles {
  frame robot
  cube: cube { at: (0.6, 0, 0.03) }
  "left pole": pole { at: (0.6, 0.045, 0.25) }
  "right pole": pole { at: (0.6, -0.045, 0.25) }
}
code poles {
  step 1 {
    moveto(getpos(cube))
    pick()
  }
}
"#;
    let p = compile("poles.grasp", src);
    let r = sim::run(&p, &SimOptions::default()).unwrap();
    let hits: Vec<_> = r
        .findings
        .iter()
        .filter(|f| f.kind() == FindingKind::ArmCollision)
        .collect();
    assert!(!hits.is_empty(), "no collision found: {:#?}", r.findings);
    assert!(hits.iter().all(|f| f.step == 1));
    assert!(
        hits.iter().all(|f| f.message().contains("pole`")),
        "{hits:#?}"
    );
    assert!(r.agrees());
}

#[test]
fn unreachable_target_is_an_ik_error() {
    let src = r#"
use std::tabletop
scene far {
  frame robot
  a: cube { at: (1.6, 0, 0.03) }
}
code far {
  step 1 {
    moveto(getpos(a))
    pick()
  }
}
"#;
    let p = compile("far.grasp", src);
    match sim::run(&p, &SimOptions::default()) {
        Err(SimFailure::Sim(e)) => {
            assert_eq!(e.kind(), SimErrorKind::Unreachable);
            assert_eq!(e.step, 1);
            assert!(e.message().contains("step 1"), "{}", e.message());
            assert!(e.message().contains("cannot reach"), "{}", e.message());
        }
        other => panic!("expected an IK error, got {other:?}"),
    }
}

#[test]
fn interpenetrating_start_is_an_error() {
    let src = r#"
use std::tabletop
scene overlap {
  frame robot
  first: cube { at: (0.5, 0, 0.03) }
  second: cube { at: (0.53, 0, 0.03) }
}
"#;
    let p = compile("overlap.grasp", src);
    match sim::run(&p, &SimOptions::default()) {
        Err(SimFailure::Sim(e)) => {
            assert_eq!(e.kind(), SimErrorKind::Interpenetrating);
            assert!(e.message().contains("`first`"), "{}", e.message());
            assert!(e.message().contains("`second`"), "{}", e.message());
        }
        other => panic!("expected an interpenetration error, got {other:?}"),
    }
}

#[test]
fn no_room_to_open_a_drawer() {
    let src = r#"
use std::tabletop
scene blocked {
  frame robot
  drawer: drawer { at: (0.6, 0, 0.06), closed }
  can: can { at: (0.75, 0, 0.06) }
}
code blocked {
  step 1 {
    moveto(getpos(drawer))
    open()
  }
}
"#;
    let p = compile("blocked.grasp", src);
    match sim::run(&p, &SimOptions::default()) {
        Err(SimFailure::Sim(e)) => {
            assert_eq!(e.kind(), SimErrorKind::NoRoomToOpen);
            assert!(e.message().contains("`can`"), "{}", e.message());
            assert_eq!(e.step, 1);
        }
        other => panic!("expected no room to open, got {other:?}"),
    }
}

#[test]
fn step_budget_is_a_clear_error() {
    let p = example("tower.grasp");
    let opts = SimOptions {
        step_budget: 500,
        ..SimOptions::default()
    };
    match sim::run(&p, &opts) {
        Err(SimFailure::Sim(e)) => {
            assert_eq!(e.kind(), SimErrorKind::StepBudget);
            assert!(e.message().contains("step budget"), "{}", e.message());
        }
        other => panic!("expected the step budget error, got {other:?}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// FK(IK(p)) = p over the tabletop workspace, gripper down.
    #[test]
    fn ik_round_trip(x in 0.3f64..0.8, y in -0.4f64..0.4, z in 0.0f64..0.4) {
        let arm = Arm::on(&robot_of("use std::tabletop\n"));
        let target = tool_down([x, y, z]);
        let q = arm.ik(&target, &HOME);
        prop_assert!(q.is_some(), "no IK solution for ({x}, {y}, {z})");
        let got = arm.fk(&q.unwrap());
        let dp = (got.translation.vector - target.translation.vector).norm();
        let dr = got.rotation.angle_to(&target.rotation);
        prop_assert!(dp < 1e-4, "position off by {dp}");
        prop_assert!(dr < 1e-3, "rotation off by {dr}");
    }
}

const EMPTY_SCENE: &str = r#"
use std::tabletop
scene empty {
  frame robot
  far: cube { at: (0.75, -0.35, 0.03) }
}
"#;

/// A 10 cm square in the tool frame: the tool points down, so tool x is
/// world x and tool y is world −y.
#[test]
fn replaying_a_square_reproduces_it() {
    let p = compile("empty.grasp", EMPTY_SCENE);
    let mut csv = String::from("dx,dy,dz,droll,dpitch,dyaw,gripper\n");
    for (dx, dy) in [(0.01, 0.0), (0.0, 0.01), (-0.01, 0.0), (0.0, -0.01)] {
        for _ in 0..10 {
            csv.push_str(&format!("{dx},{dy},0,0,0,0,1\n"));
        }
    }
    let opts = ReplayOptions::default();
    let r = replay(&p, csv.as_bytes(), &opts).unwrap();
    assert_eq!(r.actions, 40);
    assert_eq!(r.trajectory.poses.len(), 41);
    let [x0, y0, z0] = robot_of("use std::tabletop\n").home;
    let corners = [
        (0, [x0, y0]),
        (10, [x0 + 0.1, y0]),
        (20, [x0 + 0.1, y0 - 0.1]),
        (30, [x0, y0 - 0.1]),
        (40, [x0, y0]),
    ];
    for (i, [x, y]) in corners {
        let pos = r.trajectory.poses[i].position;
        assert!(
            (pos[0] - x).abs() < 1e-6 && (pos[1] - y).abs() < 1e-6 && (pos[2] - z0).abs() < 1e-6,
            "pose {i} is {pos:?}, expected ({x}, {y}, {z0})"
        );
    }
    // The same square as JSON, with repeats skipped: the skipped rows keep
    // the pose, so the path stops at the first step of each side.
    let json = format!(
        "[\n{}\n]",
        (0..4)
            .map(|_| "[0.01, 0, 0, 0, 0, 0, 1]")
            .collect::<Vec<_>>()
            .join(",\n")
    );
    let opts = ReplayOptions {
        skip_repeated: true,
        ..ReplayOptions::default()
    };
    let r = replay(&p, json.as_bytes(), &opts).unwrap();
    assert_eq!((r.actions, r.skipped), (4, 3));
    let last = r.trajectory.poses.last().unwrap().position;
    assert!((last[0] - (x0 + 0.01)).abs() < 1e-6, "{last:?}");
}

/// Down 24 cm onto a cube (the tool's z points down), close the gripper,
/// lift 10 cm: the cube comes along; open: it drops back onto the table.
#[test]
fn replay_grasps_and_releases() {
    let p = compile(
        "one.grasp",
        "use std::tabletop\nscene one {\n  frame robot\n  cube: cube { at: (0.4, 0, 0.03) }\n}\n",
    );
    let mut csv = String::new();
    for _ in 0..24 {
        csv.push_str("0,0,0.01,0,0,0,1\n");
    }
    csv.push_str("0,0,0,0,0,0,0\n");
    for _ in 0..10 {
        csv.push_str("0,0,-0.01,0,0,0,0\n");
    }
    let opts = ReplayOptions::default();
    let r = replay(&p, csv.as_bytes(), &opts).unwrap();
    assert_eq!(r.final_world.holding.map(|o| o.0), Some(0));
    let z = r.final_world.objects[0].position[2];
    assert!((z - 0.13).abs() < 0.01, "the cube is at z = {z}");
    csv.push_str("0,0,0,0,0,0,1\n");
    for _ in 0..10 {
        csv.push_str("0,0,0,0,0,0,1\n");
    }
    let r = replay(&p, csv.as_bytes(), &opts).unwrap();
    assert_eq!(r.final_world.holding, None);
    let z = r.final_world.objects[0].position[2];
    assert!((z - 0.03).abs() < 0.005, "the cube is at z = {z}");
}

#[test]
fn replay_rotation_composes_on_the_right() {
    let p = compile("empty.grasp", EMPTY_SCENE);
    // Yaw by 90° about the tool's z, then move 5 cm along the tool's x:
    // with the tool pointing down the tool's new x is world y... the yaw
    // turns x towards the tool's y, which is world −y.
    let csv = "0,0,0,0,0,1.5707963267948966,1\n0.05,0,0,0,0,0,1\n";
    let opts = ReplayOptions::default();
    let r = replay(&p, csv.as_bytes(), &opts).unwrap();
    let [x0, y0, z0] = robot_of("use std::tabletop\n").home;
    let last = r.trajectory.poses.last().unwrap().position;
    assert!(
        (last[0] - x0).abs() < 1e-6
            && (last[1] - (y0 - 0.05)).abs() < 1e-6
            && (last[2] - z0).abs() < 1e-6,
        "{last:?}"
    );
}

#[test]
fn replay_errors_name_the_line() {
    let p = compile("empty.grasp", EMPTY_SCENE);
    let opts = ReplayOptions::default();
    let e = replay(&p, "0,0,0,0,0,0,1\n0,0,NaN,0,0,0,1\n".as_bytes(), &opts).unwrap_err();
    assert_eq!(e.line, 2);
    assert!(e.message().contains("line 2"), "{}", e.message());
    let e = replay(&p, "0,0,0,0,0,0,1\n\n0,0,0,0,0,1\n".as_bytes(), &opts).unwrap_err();
    assert_eq!(e.line, 3);
    assert!(e.message().contains("6"), "{}", e.message());
    let e = replay(
        &p,
        "[[0,0,0,0,0,0,1],\n [0,0,0,0,0,0,1,3]]".as_bytes(),
        &opts,
    )
    .unwrap_err();
    assert_eq!(e.line, 2);
    let e = replay(
        &p,
        "[[0,0,0,0,0,0,1],\n [0,0,NaN,0,0,0,1]]".as_bytes(),
        &opts,
    )
    .unwrap_err();
    assert_eq!(e.line, 2);
    // Out of reach: 2 m away.
    let e = replay(&p, "0,0,0,0,0,0,1\n2,0,0,0,0,0,1\n".as_bytes(), &opts).unwrap_err();
    assert_eq!(e.line, 2);
    assert!(e.message().contains("cannot reach"), "{}", e.message());
}

/// A million-line action file ends with the step budget's error, naming the
/// line, instead of running for hours; with repeats skipped it streams
/// through in seconds.
#[test]
fn a_million_lines_do_not_hang() {
    let p = compile("empty.grasp", EMPTY_SCENE);
    let mut csv = String::with_capacity(16 * 1_000_000);
    for _ in 0..1_000_000 {
        csv.push_str("0,0,0,0,0,0,1\n");
    }
    let opts = ReplayOptions {
        sim: SimOptions {
            step_budget: 2_400,
            ..ReplayOptions::default().sim
        },
        ..ReplayOptions::default()
    };
    let t = std::time::Instant::now();
    let e = replay(&p, csv.as_bytes(), &opts).unwrap_err();
    assert!(e.message().contains("step budget"), "{}", e.message());
    assert_eq!(e.line, 101);
    let skip = ReplayOptions {
        skip_repeated: true,
        ..opts
    };
    let r = replay(&p, csv.as_bytes(), &skip).unwrap();
    assert_eq!((r.actions, r.skipped), (1_000_000, 999_999));
    assert!(t.elapsed().as_secs() < 120);
}

#[test]
fn svg_snapshot() {
    let p = example("tower.grasp");
    let r = sim::run(&p, &SimOptions::default()).unwrap();
    insta::assert_snapshot!("sim_tower_svg", sim::svg::render(&p, &r));
}

/// The distance in the table plane from (x, y) to the polyline `path`.
fn to_polyline(path: &[[f64; 3]], x: f64, y: f64) -> f64 {
    path.windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let s = if len2 == 0.0 {
                0.0
            } else {
                (((x - a[0]) * dx + (y - a[1]) * dy) / len2).clamp(0.0, 1.0)
            };
            ((x - a[0] - s * dx).powi(2) + (y - a[1] - s * dy).powi(2)).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

/// `follow`: once down at the camera height the TCP stays on the cord
/// (within 1 cm, at 0.2 m), the camera looks straight down, and it passes
/// over every corner of the cord, ending over the end marker.
#[test]
fn follow_moves_along_the_cord_at_camera_height() {
    let src = r#"
use std::tabletop
scene {
  feature cord { color: red, path: [(0.4, 0.1, 0), (0.5, 0.2, 0), (0.6, 0.05, 0), (0.45, -0.2, 0)] }
  a: cube { at: (0.3, -0.3, 0.03) }
}
plan { 1: follow cord }
code { step 1 { follow(cord) } }
"#;
    let p = compile("follow.grasp", src);
    let path = p.features[0].path.clone();
    let opts = SimOptions {
        sample_hz: 240.0,
        ..SimOptions::default()
    };
    let r = sim::run(&p, &opts).unwrap();
    assert!(r.findings.is_empty(), "{:#?}", r.findings);
    assert!(r.agrees());
    let poses = &r.trajectory.poses;
    // From the first time it is down at the camera height to the end.
    let first = poses
        .iter()
        .position(|q| (q.position[2] - 0.2).abs() < 1e-3)
        .expect("the TCP never gets down to 0.2 m");
    let along = &poses[first..];
    assert!(
        along.len() > 100,
        "only {} samples along the cord",
        along.len()
    );
    for q in along {
        let [x, y, z] = q.position;
        assert!((z - 0.2).abs() < 1e-3, "z = {z} at ({x}, {y})");
        let d = to_polyline(&path, x, y);
        assert!(d < 0.01, "({x:.4}, {y:.4}) is {d:.4} m off the cord");
        // The optical axis (the tool's z) along world −z.
        let [qx, qy, _, _] = q.quaternion;
        let axis_z = 1.0 - 2.0 * (qx * qx + qy * qy);
        assert!(
            axis_z < -0.999,
            "the camera looks along z = {axis_z}, not straight down"
        );
    }
    for c in &path {
        let nearest = along
            .iter()
            .map(|q| ((q.position[0] - c[0]).powi(2) + (q.position[1] - c[1]).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest < 0.005,
            "the camera passes {nearest:.4} m from corner {c:?}"
        );
    }
    let end = along.last().unwrap().position;
    assert!(
        (end[0] - 0.45).abs() < 1e-3 && (end[1] + 0.2).abs() < 1e-3,
        "ends at {end:?}"
    );
}

/// The world's robot, as the checker reads its declaration.
fn robot_of(uses: &str) -> RobotInfo {
    let p = compile("robot.grasp", uses);
    p.env
        .robot
        .as_deref()
        .cloned()
        .expect("the world declares a robot")
}

/// The verifier's model of the arm is the simulated UR5e's, in both worlds:
/// the declared shoulder is the UR5e's first DH offset, and every point the
/// declared reach accepts at the follow height (just inside the reach, all
/// around the base) is reachable with the tool down, from the declared home.
#[test]
fn the_declared_reach_is_the_simulated_arms() {
    for uses in ["use std::tabletop\n", "use std::longvil\n"] {
        let robot = robot_of(uses);
        assert_eq!(robot.shoulder, DH[0].0, "{uses}");
        let a = Arm::on(&robot);
        let [bx, by, _] = robot.base;
        let home = a
            .ik(&tool_down(robot.home), &HOME)
            .expect("home is reachable");
        let dz = arm::FOLLOW_HEIGHT - robot.shoulder_at()[2];
        let r = (robot.reach.powi(2) - dz * dz).sqrt() - 1e-3;
        for deg in (-180..180).step_by(10) {
            let th = f64::from(deg).to_radians();
            let mut h = robot.inner_reach + 1e-3;
            while h < r + 0.05 {
                let h1 = h.min(r);
                let p = [bx + h1 * th.cos(), by + h1 * th.sin(), arm::FOLLOW_HEIGHT];
                assert!(robot.reaches(p), "{uses}{p:?}");
                assert!(
                    a.ik(&tool_down(p), &HOME).is_some() || a.ik(&tool_down(p), &home).is_some(),
                    "{uses}the verifier accepts {p:?}, which the arm cannot reach"
                );
                h += 0.05;
            }
        }
        // Just outside either limit is out of reach for the verifier.
        assert!(!robot.reaches([bx + r + 2e-3, by, arm::FOLLOW_HEIGHT]));
        assert!(!robot.reaches([bx + robot.inner_reach - 1e-3, by, arm::FOLLOW_HEIGHT]));
    }
}

/// The top view draws a feature: its polyline in its colour, a ring at the
/// start marker, a square at the end marker.
#[test]
fn svg_draws_the_feature_with_its_markers() {
    let p = example("follow.grasp");
    let r = sim::run(&p, &SimOptions::default()).unwrap();
    let svg = sim::svg::render(&p, &r);
    assert!(
        svg.contains(r##"stroke="#d83a32" stroke-width="4""##),
        "no red polyline:\n{svg}"
    );
    assert!(svg.contains(r##"fill="#ffffff" stroke="#d83a32" stroke-width="3""##));
    assert!(svg.contains("red cord (start)"));
    assert!(svg.contains(r##"width="10.0" height="10.0" fill="#d83a32""##));
}
