//! Worlds as data: `std::tabletop` and `std::longvil`, the `robot`
//! declaration the reach check reads, and the kinds' position conventions.
#![cfg(test)]

use grasp_compiler::{InputFormat, Output, Session};
use grasp_verify::Compile;

fn check(src: &str) -> Output {
    let mut s = Session::new();
    let f = s.add_file("t.grasp", src);
    s.compile(f, InputFormat::Grasp)
}

fn codes(out: &Output) -> Vec<&'static str> {
    out.diagnostics.iter().map(|d| d.code.as_str()).collect()
}

#[test]
fn a_file_uses_one_world() {
    let out = check("use std::tabletop\nuse std::longvil\n");
    assert_eq!(codes(&out), ["E0206"], "{:#?}", out.diagnostics);
    assert!(out.diagnostics[0]
        .message
        .contains("`std::longvil` is a second world"));
}

#[test]
fn each_world_declares_its_robot() {
    let tabletop = check("use std::tabletop\n").program.env.robot.unwrap();
    assert_eq!(tabletop.base, [0.15, 0.0, 0.0]);
    assert_eq!(tabletop.facing, [1.0, 0.0]);
    let longvil = check("use std::longvil\n").program.env.robot.unwrap();
    assert_eq!(longvil.base, [0.0, 0.0, 0.0]);
    assert_eq!(longvil.facing, [0.0, -1.0]);
    assert_eq!(longvil.home, [0.0, -0.5, 0.2]);
    // std::longvil has std::tabletop's skills.
    let p = check("use std::longvil\n").program;
    assert!(p.env.primitives.keys().any(|(n, _)| n == "getpos"));
    assert!(p.env.relation("left").is_some());
}

const FAR: &str = "scene {\n  a: cube { at: (1.3, 0, 0.03) }\n  b: cube { at: (1.3, 0.2, 0.03) }\n}\nplan {\n  1: pick a\n  2: place a top b\n}\ncode {\n  step 1 { moveto(getpos(a)); pick() }\n  step 2 { moveto(getpos(b, top)); place() }\n}\n";

#[test]
fn the_reach_check_reads_the_robot() {
    // 1.3 m out is beyond std::tabletop's UR5e ...
    let out = check(&format!("use std::tabletop\n{FAR}"));
    assert!(codes(&out).contains(&"E0404"), "{:#?}", out.diagnostics);
    // ... and within reach of the same arm declared a metre forward.
    let own = "robot near { base: (1.0, 0, 0), facing: (1, 0), shoulder: 0.1625, reach: 0.85, inner_reach: 0.15, home: (1.3, 0, 0.3) }\n";
    let out = check(&format!("use std::tabletop\n{own}{FAR}"));
    assert!(!codes(&out).contains(&"E0404"), "{:#?}", out.diagnostics);
    assert_eq!(out.program.env.robot.unwrap().name, "near");
}

#[test]
fn a_robot_names_all_it_needs() {
    let out = check("robot r { base: (0, 0, 0), reach: 0.8 }\n");
    assert!(codes(&out).contains(&"E0211"), "{:#?}", out.diagnostics);
    assert!(out.diagnostics.iter().any(
        |d| d.message == "robot `r` does not give `facing`, `shoulder`, `inner_reach`, `home`"
    ));
    let out = check("robot r { base: (0, 0, 0), facing: (0, 0), shoulder: 0.1, reach: 0.8, inner_reach: 0.1, home: (0.3, 0, 0.2), speed: 2 }\n");
    let messages: Vec<&str> = out.diagnostics.iter().map(|d| d.message.as_str()).collect();
    assert!(
        messages.contains(&"`facing` has a value of the wrong form"),
        "{messages:?}"
    );
    assert!(
        messages.contains(&"robots have no attribute `speed`"),
        "{messages:?}"
    );
    let two = "robot a { base: (0, 0, 0), facing: (1, 0), shoulder: 0.1, reach: 0.8, inner_reach: 0.1, home: (0.3, 0, 0.2) }\nrobot b { base: (0, 0, 0), facing: (1, 0), shoulder: 0.1, reach: 0.8, inner_reach: 0.1, home: (0.3, 0, 0.2) }\n";
    let out = check(two);
    assert!(codes(&out).contains(&"E0206"), "{:#?}", out.diagnostics);
}

#[test]
fn longvil_positions_are_model_origins() {
    let out = check(
        "use std::longvil\nscene {\n  c: cube { at: (0, -0.4, 0.03) }\n  b: box { at: (0.15, -0.6, 0.03) }\n  d: drawer\n}\n",
    );
    assert!(
        !out.diagnostics.iter().any(|d| d.is_error()),
        "{:#?}",
        out.diagnostics
    );
    let at = |name: &str| {
        let id = out.program.find_object(name).unwrap();
        out.program.object(id).unwrap().at.unwrap()
    };
    // A spawned block rests on the table: its centre is half its height up.
    assert!((at("c")[2] - 0.027).abs() < 1e-12, "{:?}", at("c"));
    // The box's origin is its floor, pinned to the table.
    assert!((at("b")[2] - 0.055).abs() < 1e-12, "{:?}", at("b"));
    // The drawer stands where LongVIL's loader puts it.
    let d = at("d");
    assert!(
        (d[0] - 0.5).abs() < 1e-12 && (d[1] + 0.35).abs() < 1e-12 && (d[2] - 0.06).abs() < 1e-12
    );
    // Written elsewhere, it still stands there, with W0204.
    let out = check("use std::longvil\nscene {\n  d: drawer { at: (0.1, -0.5, 0) }\n}\n");
    assert!(codes(&out).contains(&"W0204"), "{:#?}", out.diagnostics);
}

/// In LongVIL's world `left` is −x at (w_ref + w_held) / 2 + 0.1 m: the
/// code's `getpos(ref, 'left')` while holding a cuboid (0.108 m along x)
/// lands 0.181 m from a cube, and the verifier proves the placement.
#[test]
fn longvil_targets_count_the_held_object() {
    let src = "use std::longvil\nscene {\n  a: cuboid { at: (0.1, -0.5, 0.03) }\n  b: cube { at: (-0.05, -0.6, 0.03) }\n}\nplan {\n  1: pick a\n  2: place a left b\n}\ncode {\n  step 1 { moveto(getpos(a)); pick() }\n  step 2 { moveto(getpos(b, left)); place() }\n}\n";
    let out = check(src);
    assert!(out.diagnostics.is_empty(), "{:#?}", out.diagnostics);
    // The same code placing from another reference misses the plan's spot.
    let wrong = src.replace(
        "step 2 { moveto(getpos(b, left))",
        "step 2 { moveto(getpos(b, front))",
    );
    let out = check(&wrong);
    assert!(codes(&out).contains(&"E0502"), "{:#?}", out.diagnostics);
    // The spot is x = -0.05 - (0.054 + 0.108) / 2 - 0.1 = -0.231: a cube at
    // x = -0.26 is under the cuboid's footprint there (it would not be at
    // -0.177, the spot without the held object's extent).
    let crowded = src.replace(
        "  b: cube { at: (-0.05, -0.6, 0.03) }\n",
        "  b: cube { at: (-0.05, -0.6, 0.03) }\n  c: cube { at: (-0.26, -0.6, 0.03) }\n",
    );
    let out = check(&crowded);
    assert_eq!(codes(&out), ["W0401"], "{:#?}", out.diagnostics);
}
