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
use super::{Finding, ReplayFault, Scene, SimOptions, Unit};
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
/// not about one line) and what stopped it ([`ReplayFault`]; its words are
/// [`ReplayError::message`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayError {
    /// The 1-based line of the input; 0 when the error is not about one line.
    pub line: usize,
    /// What went wrong.
    pub fault: ReplayFault,
}

impl ReplayError {
    /// The fault `fault` at input line `line` (0: not about a line).
    pub fn new(line: usize, fault: ReplayFault) -> ReplayError {
        ReplayError { line, fault }
    }

    /// What went wrong, in the user's terms.
    pub fn message(&self) -> String {
        self.fault.words(self.line)
    }
}

impl fmt::Display for ReplayError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message())
    }
}

impl std::error::Error for ReplayError {}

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

/// Row `values` read on `line` as an action: seven finite numbers.
fn row(line: usize, values: &[f64]) -> Result<[f64; 7], ReplayError> {
    let Ok(a) = <[f64; 7]>::try_from(values) else {
        let count = values.len();
        return Err(ReplayError::new(line, ReplayFault::Width { count }));
    };
    if let Some(i) = a.iter().position(|v| !v.is_finite()) {
        return Err(ReplayError::new(
            line,
            ReplayFault::NotFinite { index: i + 1 },
        ));
    }
    Ok(a)
}

/// Token `tok` on `line` as a number.
fn number(line: usize, tok: &str) -> Result<f64, ReplayError> {
    tok.trim().parse::<f64>().map_err(|_| {
        let token = tok.trim().to_string();
        ReplayError::new(line, ReplayFault::NotANumber { token })
    })
}

/// Line `line` (the next one) cannot be read; the error is about the line
/// before it.
fn unreadable(line: usize, e: &std::io::Error) -> ReplayError {
    let fault = ReplayFault::CannotReadLine {
        error: e.to_string(),
    };
    ReplayError::new(line, fault)
}

/// Read actions from `input` (JSON list of lists or CSV), calling `f` with
/// the 1-based line of each row, one row at a time.
pub fn for_each_action<R: BufRead>(
    mut input: R,
    f: impl FnMut(usize, [f64; 7]) -> Result<(), ReplayError>,
) -> Result<(), ReplayError> {
    let mut first = String::new();
    let mut line = 0usize;
    // Find the first non-blank line to tell the format.
    loop {
        first.clear();
        let n = input.read_line(&mut first).map_err(|e| {
            let error = e.to_string();
            ReplayError::new(line, ReplayFault::CannotRead { error })
        })?;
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
        csv_actions(first, line, input, f)
    }
}

/// CSV rows from `first` (line `first_line`) on: an optional header line of
/// names, then seven numbers a row.
fn csv_actions<R: BufRead>(
    first: String,
    first_line: usize,
    mut input: R,
    mut f: impl FnMut(usize, [f64; 7]) -> Result<(), ReplayError>,
) -> Result<(), ReplayError> {
    let mut buf = first;
    let mut line = first_line;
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
            .map_err(|e| unreadable(line, &e))?;
        if n == 0 {
            return Ok(());
        }
        line += 1;
    }
}

/// Where a streaming read of `[[n, ...], ...]` is.
#[derive(PartialEq)]
enum St {
    Start,
    BeforeRow,
    InRow,
    AfterRow,
    Done,
}

/// A streaming reader of `[[n, ...], ...]`: its state, the row being read
/// and the number being read.
struct JsonRows {
    st: St,
    values: Vec<f64>,
    tok: String,
    /// The line the row being read starts on.
    row_line: usize,
}

impl JsonRows {
    /// Character `c` of line `line`; a row complete goes to `f`.
    fn push(
        &mut self,
        c: char,
        line: usize,
        f: &mut impl FnMut(usize, [f64; 7]) -> Result<(), ReplayError>,
    ) -> Result<(), ReplayError> {
        if self.st == St::InRow && (c.is_ascii_alphanumeric() || "+-.".contains(c)) {
            self.tok.push(c);
            return Ok(());
        }
        if self.st == St::InRow
            && !self.tok.is_empty()
            && (c == ',' || c == ']' || c.is_whitespace())
        {
            self.values.push(number(line, &self.tok)?);
            self.tok.clear();
        }
        if c.is_whitespace() {
            return Ok(());
        }
        match (&self.st, c) {
            (St::Start, '[') => self.st = St::BeforeRow,
            (St::BeforeRow, '[') => {
                self.st = St::InRow;
                self.row_line = line;
                self.values.clear();
            }
            (St::BeforeRow, ']') => self.st = St::Done,
            (St::InRow, ',') => {}
            (St::InRow, ']') => {
                f(self.row_line, row(self.row_line, &self.values)?)?;
                self.st = St::AfterRow;
            }
            (St::AfterRow, ',') => self.st = St::BeforeRow,
            (St::AfterRow, ']') => self.st = St::Done,
            (St::Done, _) => return Err(ReplayError::new(line, ReplayFault::TextAfterEnd)),
            _ => return Err(ReplayError::new(line, ReplayFault::Unexpected { found: c })),
        }
        Ok(())
    }
}

/// A streaming reader of `[[n, ...], ...]` with line numbers.
fn json_actions<R: BufRead>(
    first: String,
    first_line: usize,
    mut input: R,
    mut f: impl FnMut(usize, [f64; 7]) -> Result<(), ReplayError>,
) -> Result<(), ReplayError> {
    let mut rows = JsonRows {
        st: St::Start,
        values: Vec::with_capacity(7),
        tok: String::new(),
        row_line: first_line,
    };
    let mut line = first_line;
    let mut buf = first;
    loop {
        for c in buf.chars() {
            rows.push(c, line, &mut f)?;
        }
        buf.clear();
        let n = input
            .read_line(&mut buf)
            .map_err(|e| unreadable(line, &e))?;
        if n == 0 {
            break;
        }
        line += 1;
    }
    if rows.st == St::Done {
        Ok(())
    } else {
        Err(ReplayError::new(line, ReplayFault::EndsEarly))
    }
}

/// Replay the actions of `input` on the arm in `program`'s scene.
pub fn replay<R: BufRead>(
    program: &Program,
    input: R,
    opts: &ReplayOptions,
) -> Result<ReplayRun, ReplayError> {
    // Not about a line of the actions: about the scene they run in.
    let mut scene =
        Scene::new(program, opts.sim).map_err(|e| ReplayError::new(0, ReplayFault::Scene(e)))?;
    scene.counts = Unit::Line;
    let pose = start_pose(&scene);
    let mut r = Replayer {
        ticks: ((1.0 / opts.action_hz) / opts.sim.dt).round().max(1.0) as u64,
        poses: vec![sample(0.0, &pose)],
        scene,
        pose,
        previous: None,
        actions: 0,
        skipped: 0,
        closed: false,
    };
    for_each_action(input, |line, a| r.action(line, a, opts))?;
    Ok(ReplayRun {
        trajectory: Trajectory { poses: r.poses },
        actions: r.actions,
        skipped: r.skipped,
        sim_steps: r.scene.ticks,
        final_world: r.scene.world(),
        findings: std::mem::take(&mut r.scene.findings),
    })
}

/// The arm's pose at the start: exactly tool down when the arm was put
/// there.
fn start_pose(scene: &Scene) -> Isometry3<f64> {
    let mut pose: Isometry3<f64> = scene.arm.fk(&scene.q);
    if (pose.rotation.angle_to(&tool_down(scene.start).rotation)).abs() < 1e-3 {
        pose.rotation = tool_down(scene.start).rotation;
    }
    pose
}

/// A replay in progress: the scene and the arm's commanded pose, the
/// samples so far, and what the counts and the gripper are.
struct Replayer<'p> {
    scene: Scene<'p>,
    /// The end-effector pose commanded last.
    pose: Isometry3<f64>,
    /// One trajectory sample per row read, after the start.
    poses: Vec<TimedPose>,
    /// The last action read.
    previous: Option<[f64; 7]>,
    actions: usize,
    skipped: usize,
    /// Whether the gripper is closed.
    closed: bool,
    /// Physics steps per action.
    ticks: u64,
}

impl Replayer<'_> {
    /// Action `a` of input line `line`: skipped as a repeat, or the arm
    /// moved to its pose, the gripper set, and the physics stepped through
    /// one control period.
    fn action(
        &mut self,
        line: usize,
        a: [f64; 7],
        opts: &ReplayOptions,
    ) -> Result<(), ReplayError> {
        self.actions += 1;
        let t = self.actions as f64 / opts.action_hz;
        let repeat = self.previous.is_some_and(|p| {
            p.iter()
                .zip(&a)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max)
                < opts.epsilon
        });
        self.previous = Some(a);
        if opts.skip_repeated && repeat {
            self.skipped += 1;
            self.poses.push(sample(t, &self.pose));
            return Ok(());
        }
        let next = next_pose(&self.pose, a);
        let q = self
            .scene
            .arm
            .ik_from(&next, &self.scene.q, 50)
            .or_else(|| self.scene.arm.ik(&next, &self.scene.q))
            .ok_or_else(|| {
                let p = next.translation.vector;
                ReplayError::new(
                    line,
                    ReplayFault::CannotReach {
                        at: [p.x, p.y, p.z],
                    },
                )
            })?;
        self.scene.q = q;
        self.scene.step = u32::try_from(line).unwrap_or(u32::MAX);
        self.pose = next;
        let [.., g] = a;
        self.grip(g > 0.5);
        for _ in 0..self.ticks {
            self.scene
                .tick()
                .map_err(|e| ReplayError::new(line, ReplayFault::Sim(e)))?;
        }
        self.poses.push(sample(t, &self.pose));
        Ok(())
    }

    /// The gripper opened or closed: closing grasps the topmost graspable
    /// object under the TCP whose top is within 2 cm of it; opening
    /// releases what it holds.
    fn grip(&mut self, open: bool) {
        if !open && !self.closed {
            self.closed = true;
            self.grasp_at_tcp();
        } else if open && self.closed {
            self.closed = false;
            self.scene.release();
        }
    }

    /// Attach the object under the TCP when it can be grasped there.
    fn grasp_at_tcp(&mut self) {
        let program = self.scene.program;
        let p = self.pose.translation.vector;
        let Some(o) = self.scene.topmost_at(p.x, p.y, false) else {
            return;
        };
        let top = self
            .scene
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
            self.scene.attach(o);
        }
    }
}

/// The pose after action `a` from `pose`: the translation in the
/// end-effector's frame, the rotation composed on the right.
fn next_pose(pose: &Isometry3<f64>, a: [f64; 7]) -> Isometry3<f64> {
    let [dx, dy, dz, rx, ry, rz, _] = a;
    let d = pose.rotation * Vector3::new(dx, dy, dz);
    let r = pose.rotation
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rz)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), ry)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), rx);
    Isometry3::from_parts(Translation3::from(pose.translation.vector + d), r)
}

/// The sample of `pose` at `t`, rounded to 1e-6.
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
