//! Replay of 7-D VLA action vectors on the simulated arm.
//!
//! An action is `(dx, dy, dz, droll, dpitch, dyaw, gripper)`, read as the
//! VLA inspection paper's executor does: the translation is given in the
//! end-effector's frame and rotated into the world frame by the current
//! end-effector rotation (`p ← p + R·(dx, dy, dz)`); the rotation is composed
//! on the right (`R ← R·Rz(a3)·Ry(a4)·Rx(a5)`, angles in radians); the
//! gripper is open when `a6 > 0.5` and closed otherwise. With
//! `skip_repeated`, an action whose ∞-norm distance to the previous action
//! is below `epsilon` is skipped, as that executor does.
//!
//! Each applied action is one control period of `1/action_hz` seconds: the
//! arm goes to the new pose through IK (seeded with the current joints,
//! nearest solution) and the physics steps through the period. Closing the
//! gripper grasps the topmost object under the TCP whose top is within
//! 2 cm of it (a fixed joint); opening releases it. One trajectory sample
//! is taken per action read (skipped ones included, so the trajectory has
//! one pose per input row).
//!
//! Input is parsed as a stream, one row at a time: a JSON list of lists, or
//! CSV rows (an optional header line of names, then seven numbers per row).
//! A row that is not seven finite numbers is an error naming its line; the
//! physics step budget bounds the run.

use super::kinematics::tool_down;
use super::{Finding, Scene, SimError, SimOptions};
use crate::exec::World;
use crate::metrics::{TimedPose, Trajectory};
use grasp_compiler::ir::Program;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::fmt;
use std::io::BufRead;

/// How actions are replayed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayOptions {
    /// Skip an action whose ∞-norm distance to the previous one is below `epsilon`.
    pub skip_repeated: bool,
    /// The ∞-norm below which an action repeats the previous one.
    pub epsilon: f64,
    /// Actions per simulated second.
    pub action_hz: f64,
    /// The physics and sampling options (by default with a budget of 200 000 steps).
    pub sim: SimOptions,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            skip_repeated: false,
            epsilon: 1e-6,
            action_hz: 10.0,
            sim: SimOptions {
                step_budget: 200_000,
                ..SimOptions::default()
            },
        }
    }
}

/// A replay that could not go on: the 1-based line of the input (0 when
/// not about one line) and the message.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayError {
    /// The 1-based line of the input; 0 when the error is not about one line.
    pub line: usize,
    /// What went wrong, in the user's terms.
    pub message: String,
}

impl fmt::Display for ReplayError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for ReplayError {}

fn at_line(line: usize, message: String) -> ReplayError {
    ReplayError { line, message }
}

/// What a replay did.
#[derive(Debug, Clone)]
pub struct ReplayRun {
    /// The end-effector pose at the start and after each row read (skipped rows included),
    /// `1/action_hz` seconds apart.
    pub trajectory: Trajectory,
    /// Rows read.
    pub actions: usize,
    /// Rows skipped as repeats.
    pub skipped: usize,
    /// Arm collisions during the replay; their `step` is the input line.
    pub findings: Vec<Finding>,
    /// Physics steps taken.
    pub sim_steps: u64,
    /// The simulated world after the last action.
    pub final_world: World,
}

fn row(line: usize, values: &[f64]) -> Result<[f64; 7], ReplayError> {
    let Ok(a) = <[f64; 7]>::try_from(values) else {
        return Err(at_line(
            line,
            format!(
                "line {line}: an action has 7 numbers (dx, dy, dz, droll, dpitch, dyaw, gripper), this one has {}",
                values.len()
            ),
        ));
    };
    if let Some(i) = a.iter().position(|v| !v.is_finite()) {
        return Err(at_line(
            line,
            format!("line {line}: number {} of the action is not finite", i + 1),
        ));
    }
    Ok(a)
}

fn number(line: usize, tok: &str) -> Result<f64, ReplayError> {
    tok.trim().parse::<f64>().map_err(|_| {
        at_line(
            line,
            format!("line {line}: `{}` is not a number", tok.trim()),
        )
    })
}

/// Read actions from `input` (JSON list of lists or CSV), calling `f` with
/// the 1-based line of each row, one row at a time.
pub fn for_each_action<R: BufRead>(
    mut input: R,
    mut f: impl FnMut(usize, [f64; 7]) -> Result<(), ReplayError>,
) -> Result<(), ReplayError> {
    let mut first = String::new();
    let mut line = 0usize;
    // Find the first non-blank line to tell the format.
    loop {
        first.clear();
        let n = input
            .read_line(&mut first)
            .map_err(|e| at_line(line, format!("cannot read the actions: {e}")))?;
        if n == 0 {
            return Ok(());
        }
        line += 1;
        if !first.trim().is_empty() {
            break;
        }
    }
    if first.trim_start().starts_with('[') {
        json_actions(first, line, input, f)
    } else {
        let mut buf = first;
        let mut header_allowed = true;
        loop {
            let text = buf.trim();
            if !text.is_empty() {
                let looks_like_header = text.chars().any(|c| c.is_ascii_alphabetic())
                    && text.split(',').all(|t| t.trim().parse::<f64>().is_err());
                if !(header_allowed && looks_like_header) {
                    let values = text
                        .split(',')
                        .map(|t| number(line, t))
                        .collect::<Result<Vec<_>, _>>()?;
                    f(line, row(line, &values)?)?;
                }
                header_allowed = false;
            }
            buf.clear();
            let n = input
                .read_line(&mut buf)
                .map_err(|e| at_line(line, format!("cannot read line {}: {e}", line + 1)))?;
            if n == 0 {
                return Ok(());
            }
            line += 1;
        }
    }
}

/// A streaming reader of `[[n, ...], ...]` with line numbers.
fn json_actions<R: BufRead>(
    first: String,
    first_line: usize,
    mut input: R,
    mut f: impl FnMut(usize, [f64; 7]) -> Result<(), ReplayError>,
) -> Result<(), ReplayError> {
    #[derive(PartialEq)]
    enum St {
        Start,
        BeforeRow,
        InRow,
        AfterRow,
        Done,
    }
    let mut st = St::Start;
    let mut line = first_line;
    let mut buf = first;
    let mut values: Vec<f64> = Vec::with_capacity(7);
    let mut tok = String::new();
    let mut row_line = line;
    loop {
        for c in buf.chars() {
            let bad = |what: &str| at_line(line, format!("line {line}: {what}"));
            if st == St::InRow && (c.is_ascii_alphanumeric() || "+-.".contains(c)) {
                tok.push(c);
                continue;
            }
            if st == St::InRow && !tok.is_empty() && (c == ',' || c == ']' || c.is_whitespace()) {
                values.push(number(line, &tok)?);
                tok.clear();
            }
            if c.is_whitespace() {
                continue;
            }
            match (&st, c) {
                (St::Start, '[') => st = St::BeforeRow,
                (St::BeforeRow, '[') => {
                    st = St::InRow;
                    row_line = line;
                    values.clear();
                }
                (St::BeforeRow, ']') => st = St::Done,
                (St::InRow, ',') => {}
                (St::InRow, ']') => {
                    f(row_line, row(row_line, &values)?)?;
                    st = St::AfterRow;
                }
                (St::AfterRow, ',') => st = St::BeforeRow,
                (St::AfterRow, ']') => st = St::Done,
                (St::Done, _) => return Err(bad("text after the end of the list")),
                _ => {
                    return Err(bad(&format!(
                    "unexpected `{c}`: expected a JSON list of actions, each a list of 7 numbers"
                )))
                }
            }
        }
        buf.clear();
        let n = input
            .read_line(&mut buf)
            .map_err(|e| at_line(line, format!("cannot read line {}: {e}", line + 1)))?;
        if n == 0 {
            break;
        }
        line += 1;
    }
    if st == St::Done {
        Ok(())
    } else {
        Err(at_line(
            line,
            format!("line {line}: the list of actions ends too early"),
        ))
    }
}

fn sim_err(line: usize, e: &SimError) -> ReplayError {
    at_line(line, format!("line {line}: {}", e.message))
}

/// Replay the actions of `input` on the arm in `program`'s scene.
pub fn replay<R: BufRead>(
    program: &Program,
    input: R,
    opts: &ReplayOptions,
) -> Result<ReplayRun, ReplayError> {
    // Not about a line of the actions: about the scene they run in.
    let mut scene = Scene::new(program, opts.sim).map_err(|e| at_line(0, e.message.clone()))?;
    scene.label = "line";
    let ticks = ((1.0 / opts.action_hz) / opts.sim.dt).round().max(1.0) as u64;
    let mut pose: Isometry3<f64> = scene.arm.fk(&scene.q);
    // Start from the exact tool-down pose the arm was put in.
    if (pose.rotation.angle_to(&tool_down(scene.start).rotation)).abs() < 1e-3 {
        pose.rotation = tool_down(scene.start).rotation;
    }
    let mut poses = vec![sample(0.0, &pose)];
    let mut previous: Option<[f64; 7]> = None;
    let (mut actions, mut skipped) = (0usize, 0usize);
    let mut closed = false;
    for_each_action(input, |line, a| {
        actions += 1;
        let t = actions as f64 / opts.action_hz;
        let repeat = previous.is_some_and(|p| {
            p.iter()
                .zip(&a)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
                < opts.epsilon
        });
        previous = Some(a);
        if opts.skip_repeated && repeat {
            skipped += 1;
            poses.push(sample(t, &pose));
            return Ok(());
        }
        let [dx, dy, dz, rx, ry, rz, g] = a;
        let d = pose.rotation * Vector3::new(dx, dy, dz);
        let r = pose.rotation
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rz)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), ry)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), rx);
        let next = Isometry3::from_parts(Translation3::from(pose.translation.vector + d), r);
        let q = scene
            .arm
            .ik_from(&next, &scene.q, 50)
            .or_else(|| scene.arm.ik(&next, &scene.q))
            .ok_or_else(|| {
                let p = next.translation.vector;
                at_line(
                    line,
                    format!(
                        "line {line}: the action moves the end-effector to ({:.3}, {:.3}, {:.3}), which the arm cannot reach",
                        p.x, p.y, p.z
                    ),
                )
            })?;
        scene.q = q;
        scene.step = u32::try_from(line).unwrap_or(u32::MAX);
        pose = next;
        let open = g > 0.5;
        if !open && !closed {
            closed = true;
            let p = pose.translation.vector;
            if let Some(o) = scene.topmost_at(p.x, p.y, false) {
                let top = scene
                    .world()
                    .objects
                    .get(o)
                    .map_or(f64::NAN, |s| s.position[2])
                    + program.objects.get(o).map_or(0.0, |ob| ob.size[2] / 2.0);
                let graspable = program
                    .objects
                    .get(o)
                    .is_some_and(|ob| ob.flags.contains("graspable"));
                if graspable && (top - p.z).abs() <= 0.02 {
                    scene.attach(o);
                }
            }
        } else if open && closed {
            closed = false;
            scene.release();
        }
        for _ in 0..ticks {
            scene.tick().map_err(|e| sim_err(line, &e))?;
        }
        poses.push(sample(t, &pose));
        Ok(())
    })?;
    Ok(ReplayRun {
        trajectory: Trajectory { poses },
        actions,
        skipped,
        sim_steps: scene.ticks,
        final_world: scene.world(),
        findings: std::mem::take(&mut scene.findings),
    })
}

fn sample(t: f64, pose: &Isometry3<f64>) -> TimedPose {
    let r6 = |v: f64| (v * 1e6).round() / 1e6 + 0.0;
    let p = pose.translation.vector;
    let q = pose.rotation.coords;
    TimedPose {
        t: r6(t),
        position: [r6(p.x), r6(p.y), r6(p.z)],
        quaternion: [r6(q.x), r6(q.y), r6(q.z), r6(q.w)],
    }
}
