//! The physics backend: a checked program on a rapier3d tabletop with a
//! simulated UR5e, checked step by step against the symbolic executor.
//!
//! [`run`] first runs the symbolic executor ([`crate::exec::run`]); its
//! trace drives the arm (open loop: the targets are the symbolic
//! `getpos` values, as a robot that perceived the scene once). For every
//! operation of every code step:
//!
//! * `moveto(p)`: the TCP moves with the gripper pointing down along
//!   straight Cartesian lines at [`SimOptions::speed`], IK every control
//!   tick (one tick = one physics step of [`SimOptions::dt`]): straight up
//!   to a travel height above everything on the table (plus the carried
//!   object), across, and straight down — the approach from above keeps the
//!   carried object and the gripper from sweeping through other objects.
//!   The TCP stops at the surface under it; a carried object stops
//!   [`world::RELEASE_GAP`] above it (the symbolic target may lie inside
//!   the support). Then it dwells [`SimOptions::dwell`].
//! * `pick()`: the topmost object whose simulated footprint contains the
//!   TCP, as the symbolic executor chooses; it must be the object the
//!   symbolic executor grasped (otherwise the run diverged and stops). It is
//!   attached to the hand by a fixed joint.
//! * `place()`: the joint is removed, the object drops the release gap and
//!   settles (until at rest, at most 1 s).
//! * `follow(f)`: the TCP goes to the first waypoint as `moveto` does (up,
//!   across, down to 0.2 m), then along the symbolic executor's waypoints
//!   ([`crate::exec::follow_waypoints`]) in straight lines at the same
//!   bounded speed, the tool — the camera's optical axis — pointing
//!   straight down throughout, and dwells at the last.
//! * `open()` / `close()`: a drawer is a fixed carcass (floor and walls from
//!   its size and interior) with a top panel on a prismatic joint along x;
//!   the gripper goes to the panel's handle and pushes it away from the
//!   robot until the interior is uncovered (open) or pulls it back (close),
//!   the joint's motor following.
//!   Another object in the panel's way is an error ("no room to open").
//!
//! After every step the simulated world (object centres, the drawer's state,
//! what is held) is compared with the symbolic executor's world after the
//! same step: every non-held object within [`SimOptions::tol_xy`] in x and y
//! and [`SimOptions::tol_z`] in z, tilted less than
//! [`SimOptions::tol_tilt`], the same object held, the same open/closed
//! states, and the same [`crate::exec::facts`] (the stdlib relations
//! evaluated on the simulated poses; a relation that differs only because
//! the symbolic world sits exactly on its threshold — it flips there when
//! one of its objects moves by [`FRAGILE`] — is a tie, not a divergence).
//! The defaults: 1 cm in x, y and z (resting stacks sink 1–2 mm, a release
//! drops 3 mm; a block that fell or bounced off moves by centimetres), 10°
//! of tilt. The first step where they differ is a
//! [`Finding`] of kind [`FindingKind::Diverged`]; the run goes on. The arm's
//! links hitting an object are findings too. After the last step the scene
//! settles for [`SimOptions::final_settle`] and is compared once more.
//!
//! Errors ([`SimError`]) stop the run: the symbolic run failing, a target
//! out of reach, objects that start interpenetrating, no room to open, the
//! step budget exhausted.

pub mod findings;
pub mod kinematics;
pub mod replay;
pub mod svg;
mod world;

pub use findings::{Difference, ReplayFault, SimFault, SimFinding, Unit, Unrealised};
pub use world::{Scene, FRICTION, RELEASE_GAP, TRAVEL_CLEARANCE};

use crate::exec::{self, Event, ExecFailure, Moved, OpTrace, StepTrace, Trace, World};
use crate::metrics::Trajectory;
use grasp_compiler::ir::{ObjectId, Program};
use grasp_compiler::source::Span;
use std::fmt;
use std::ops::ControlFlow;

/// How a run is simulated and compared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// Physics time step, seconds (PyBullet's default 1/240).
    pub dt: f64,
    /// TCP speed along a Cartesian line, m/s.
    pub speed: f64,
    /// Pause after each motion, seconds.
    pub dwell: f64,
    /// Settling after the last step before the final comparison, seconds.
    pub final_settle: f64,
    /// The most physics steps of one run.
    pub step_budget: u64,
    /// Trajectory samples per simulated second.
    pub sample_hz: f64,
    /// Position tolerance in x and y, metres.
    pub tol_xy: f64,
    /// Position tolerance in z, metres.
    pub tol_z: f64,
    /// Largest tilt from upright, radians.
    pub tol_tilt: f64,
    /// Where the TCP starts (gripper down); `None`: the robot's `home`.
    pub start: Option<[f64; 3]>,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            dt: 1.0 / 240.0,
            speed: 0.25,
            dwell: 0.05,
            final_settle: 1.0,
            step_budget: 2_000_000,
            sample_hz: 20.0,
            tol_xy: 0.01,
            tol_z: 0.01,
            tol_tilt: 10f64.to_radians(),
            start: None,
        }
    }
}

/// What stopped a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SimErrorKind {
    /// The symbolic executor fails on the program ([`SimFailure::Symbolic`]).
    Symbolic,
    /// A target out of the arm's reach (IK finds no solution).
    Unreachable,
    /// Objects that start inside each other.
    Interpenetrating,
    /// A drawer whose panel cannot slide.
    NoRoomToOpen,
    /// The run took more physics steps than [`SimOptions::step_budget`].
    StepBudget,
    /// An object the physics cannot build (no size).
    BadScene,
    /// The program's world declares no `robot`.
    NoRobot,
}

/// A simulated run that could not go on: the code step (0 before any), the
/// span of the operation or object, and what stopped it ([`SimFault`]; its
/// words are [`SimError::message`], its kind [`SimError::kind`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SimError {
    /// The code step (0 before any); in a replay, the input line.
    pub step: u32,
    /// The span of the operation or object.
    pub span: Span,
    /// What stopped the run.
    pub fault: SimFault,
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message())
    }
}

impl std::error::Error for SimError {}

/// Why a run does not start or stops.
#[derive(Debug, Clone)]
pub enum SimFailure {
    /// The symbolic executor fails: the program is wrong before any physics.
    Symbolic(Box<ExecFailure>),
    /// The simulation stopped.
    Sim(Box<SimError>),
}

impl fmt::Display for SimFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message())
    }
}

/// What a finding is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FindingKind {
    /// The simulated world differs from the symbolic one.
    Diverged,
    /// An arm link hit an object it did not carry.
    ArmCollision,
}

/// A runtime finding: the step, the span of its operation (or the step) and
/// what happened ([`SimFinding`]; its words are [`Finding::message`], its
/// kind [`Finding::kind`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The code step (0 for the scene before step 1); in a replay, the input line.
    pub step: u32,
    /// The span of the operation, or of the step for a divergence.
    pub span: Span,
    /// What happened.
    pub fact: SimFinding,
}

/// Where a code step started, for pictures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepMark {
    /// The code step's number.
    pub number: u32,
    /// The TCP when the step began.
    pub start: [f64; 3],
}

/// A completed simulated run.
#[derive(Debug, Clone)]
pub struct SimRun {
    /// The symbolic executor's trace of the same program.
    pub symbolic: Trace,
    /// The simulated world after the initial settling.
    pub initial: World,
    /// The simulated world after each code step.
    pub steps: Vec<(u32, World)>,
    /// The simulated world at the end.
    pub final_world: World,
    /// Divergences and collisions, in order.
    pub findings: Vec<Finding>,
    /// The first step whose simulated world differs from the symbolic one.
    pub diverged_at: Option<u32>,
    /// The TCP poses sampled at [`SimOptions::sample_hz`].
    pub trajectory: Trajectory,
    /// Where each code step started, in order.
    pub marks: Vec<StepMark>,
    /// Physics steps taken.
    pub sim_steps: u64,
    /// Simulated seconds.
    pub sim_time: f64,
    /// What the simulation did not realise physically, in words, per step:
    /// a declared primitive's discrete facts (`is_on(tap)`, which have no
    /// body: the symbolic executor's state stands), an object its effect
    /// puts somewhere (set to the symbolic pose, not pushed by the arm), a
    /// primitive that declares no effect. Not a finding: the run agrees.
    pub symbolic_only: Vec<(u32, Span, String)>,
}

impl SimRun {
    /// The simulated final state agrees with the symbolic one at every step.
    pub fn agrees(&self) -> bool {
        self.diverged_at.is_none()
    }
}

/// The first difference between the simulated and the symbolic world;
/// `None` when they agree within the tolerances: what is held, then each
/// object's pose and state, then the relations ([`crate::exec::facts`] of
/// both worlds compared relation by relation).
pub fn compare(
    program: &Program,
    scene_tilt: &dyn Fn(usize) -> f64,
    sim: &World,
    sym: &World,
    opts: &SimOptions,
) -> Option<Difference> {
    if sim.holding != sym.holding {
        let name = |o: ObjectId| program.object_name(o).to_string();
        return Some(Difference::Holding {
            sim: sim.holding.map(name),
            sym: sym.holding.map(name),
        });
    }
    compare_objects(program, scene_tilt, sim, sym, opts)
        .or_else(|| compare_relations(program, sim, sym))
}

/// The first object held in neither world that is out of place, tipped
/// over, or open in one world and closed in the other.
fn compare_objects(
    program: &Program,
    scene_tilt: &dyn Fn(usize) -> f64,
    sim: &World,
    sym: &World,
    opts: &SimOptions,
) -> Option<Difference> {
    let name = |i: usize| program.object_name(ObjectId(i)).to_string();
    for (i, (a, b)) in sim.objects.iter().zip(&sym.objects).enumerate() {
        if a.held || b.held {
            continue;
        }
        let (dx, dy, dz) = (
            (a.position[0] - b.position[0]).abs(),
            (a.position[1] - b.position[1]).abs(),
            (a.position[2] - b.position[2]).abs(),
        );
        if dx > opts.tol_xy || dy > opts.tol_xy || dz > opts.tol_z {
            return Some(Difference::Position {
                object: name(i),
                sim: a.position,
                sym: b.position,
                off: (dx * dx + dy * dy + dz * dz).sqrt(),
            });
        }
        let tilt = scene_tilt(i);
        if tilt > opts.tol_tilt {
            return Some(Difference::Tipped {
                object: name(i),
                tilt,
            });
        }
        if a.closed != b.closed {
            return Some(Difference::OpenState {
                object: name(i),
                sim_closed: a.closed,
                sym_closed: b.closed,
            });
        }
    }
    None
}

/// The first relation of the stdlib (or the user's) that differs on an
/// ordered pair of objects held by neither world. A relation that differs
/// only because the symbolic world sits exactly on its threshold (it flips
/// when one of the two objects moves by [`FRAGILE`]) is a tie, not a
/// divergence.
fn compare_relations(program: &Program, sim: &World, sym: &World) -> Option<Difference> {
    let name = |o: ObjectId| program.object_name(o).to_string();
    let n = program
        .objects
        .len()
        .min(sim.objects.len())
        .min(sym.objects.len());
    let free = |o: usize| !sim.is_held(ObjectId(o)) && !sym.is_held(ObjectId(o));
    for (rel, info) in &program.env.relations {
        if info.holds.is_none() {
            continue;
        }
        for a in (0..n).filter(|a| free(*a)) {
            for b in (0..n).filter(|b| *b != a && free(*b)) {
                let (ia, ib) = (ObjectId(a), ObjectId(b));
                let s = exec::relation_holds(program, sim, rel, ia, ib).unwrap_or(false);
                let y = exec::relation_holds(program, sym, rel, ia, ib).unwrap_or(false);
                if s != y && !fragile(program, sym, rel, ia, ib, y) {
                    return Some(Difference::Relation {
                        relation: rel.to_string(),
                        a: name(ia),
                        b: name(ib),
                        symbolic: y,
                    });
                }
            }
        }
    }
    None
}

/// How far an object may move before a relation that flips is called a tie.
pub const FRAGILE: f64 = 0.001;

/// Whether `rel(a, b)` changes in `world` when `a` or `b` moves by
/// [`FRAGILE`] along any axis.
fn fragile(
    program: &Program,
    world: &World,
    rel: &str,
    a: ObjectId,
    b: ObjectId,
    value: bool,
) -> bool {
    for o in [a, b] {
        for axis in 0..3 {
            for d in [-FRAGILE, FRAGILE] {
                let mut w = world.clone();
                if let Some(p) = w
                    .objects
                    .get_mut(o.0)
                    .and_then(|s| s.position.get_mut(axis))
                {
                    *p += d;
                }
                if exec::relation_holds(program, &w, rel, a, b).unwrap_or(false) != value {
                    return true;
                }
            }
        }
    }
    false
}

/// Run `program` in the physics simulation and compare it with the
/// symbolic executor (see the module documentation).
pub fn run(program: &Program, opts: &SimOptions) -> Result<SimRun, SimFailure> {
    let trace = exec::run(program).map_err(SimFailure::Symbolic)?;
    let initial_sym = World::initial(program).map_err(|error| {
        SimFailure::Symbolic(Box::new(ExecFailure {
            trace: trace.clone(),
            failed_step: None,
            error,
        }))
    })?;
    simulate(program, trace, &initial_sym, opts).map_err(SimFailure::Sim)
}

/// Settle the scene, run the code steps of `trace` in it, settle again,
/// comparing with the symbolic executor before, after each step and at the
/// end.
fn simulate(
    program: &Program,
    trace: Trace,
    initial_sym: &World,
    opts: &SimOptions,
) -> Result<SimRun, Box<SimError>> {
    let mut scene = Scene::new(program, *opts)?;
    scene.settle(0.1, 0.5)?;
    let initial = scene.world();
    let mut runner = Runner {
        scene,
        diverged_at: None,
        steps: Vec::with_capacity(trace.steps.len()),
        marks: Vec::with_capacity(trace.steps.len()),
        symbolic_only: Vec::new(),
    };
    runner.check(0, Span::default(), initial_sym);
    for st in &trace.steps {
        if runner.step(st)?.is_break() {
            break;
        }
    }
    runner.scene.settle(opts.final_settle, opts.final_settle)?;
    runner.scene.finish_samples();
    let last = trace.steps.last().map_or(0, |s| s.number);
    let last_span = trace.steps.last().map_or(Span::default(), |s| s.span);
    runner.check(last, last_span, &trace.final_world);
    Ok(runner.finish(trace, initial))
}

/// A simulated run in progress: the scene, and what the run gathers
/// beside it.
struct Runner<'p> {
    scene: Scene<'p>,
    /// The first step whose simulated world differs from the symbolic one.
    diverged_at: Option<u32>,
    /// The simulated world after each code step.
    steps: Vec<(u32, World)>,
    /// Where each code step started.
    marks: Vec<StepMark>,
    /// What the simulation left to the symbolic executor, per step.
    symbolic_only: Vec<(u32, Span, String)>,
}

impl Runner<'_> {
    /// Code step `st`: its operations, then the symbolic executor's discrete
    /// state, the comparison, and the world after it; `Break` when the run
    /// stops in it.
    fn step(&mut self, st: &StepTrace) -> Result<ControlFlow<()>, Box<SimError>> {
        self.scene.step = st.number;
        self.marks.push(StepMark {
            number: st.number,
            start: self.scene.tcp(),
        });
        for op in &st.ops {
            self.scene.span = op.span;
            if self.op(st.number, op)?.is_break() {
                self.steps.push((st.number, self.scene.world()));
                return Ok(ControlFlow::Break(()));
            }
        }
        // The discrete state has no body: the symbolic executor's.
        self.scene.facts = st.world_after.facts.clone();
        self.check(st.number, st.span, &st.world_after);
        self.steps.push((st.number, self.scene.world()));
        Ok(ControlFlow::Continue(()))
    }

    /// One operation of code step `step`, as the arm does it; `Break` when
    /// the run stops at it.
    fn op(&mut self, step: u32, op: &OpTrace) -> Result<ControlFlow<()>, Box<SimError>> {
        match &op.event {
            Event::Getpos { .. } => {}
            Event::Other { primitive } => self.note(
                step,
                op.span,
                Unrealised::NoEffect {
                    primitive: primitive.clone(),
                },
            ),
            Event::Declared { call, facts, moved } => {
                self.declared(step, op.span, call, facts, moved);
            }
            Event::Moveto { pos, .. } => self.scene.moveto(*pos)?,
            Event::Pick { object } => return self.pick(step, op.span, *object),
            Event::Place { .. } => {
                self.scene.release();
                self.scene.settle(0.1, 1.0)?;
            }
            Event::Open { object } => self.scene.slide_lid(object.0, true)?,
            Event::Close { object } => self.scene.slide_lid(object.0, false)?,
            Event::Follow { waypoints, .. } => self.scene.follow(waypoints)?,
        }
        Ok(ControlFlow::Continue(()))
    }

    /// A declared primitive's effect: the objects it puts somewhere set to
    /// their symbolic poses, and what the simulation does not realise said.
    fn declared(&mut self, step: u32, span: Span, call: &str, facts: &[String], moved: &[Moved]) {
        for m in moved {
            self.scene.set_pose(m.object.0, m.position);
        }
        if !facts.is_empty() {
            let facts = facts.to_vec();
            let call = call.to_string();
            self.note(step, span, Unrealised::NoBody { call, facts });
        }
        for m in moved {
            let object = self.scene.program.object_name(m.object).to_string();
            let call = call.to_string();
            self.note(step, span, Unrealised::PoseSet { call, object });
        }
    }

    /// `pick()` of `object`: the gripper must find it under the TCP, as the
    /// symbolic executor does, and get down to its top; otherwise the run
    /// stops with a finding.
    fn pick(
        &mut self,
        step: u32,
        span: Span,
        object: ObjectId,
    ) -> Result<ControlFlow<()>, Box<SimError>> {
        let program = self.scene.program;
        let name = |o: ObjectId| program.object_name(o).to_string();
        let [x, y, _] = self.scene.tcp();
        let found = self.scene.topmost_at(x, y, false);
        if found != Some(object.0) {
            let found = found.map(|f| name(ObjectId(f)));
            let grasped = name(object);
            return Ok(self.stop(step, span, SimFinding::PickFindsOther { found, grasped }));
        }
        let top = self
            .scene
            .world()
            .objects
            .get(object.0)
            .map_or(f64::NAN, |s| s.position[2])
            + program.object(object).map_or(0.0, |o| o.size[2] / 2.0);
        let z = self.scene.tcp()[2];
        if (z - top).abs() > 0.02 {
            let object = name(object);
            return Ok(self.stop(step, span, SimFinding::CannotGetDown { object, z, top }));
        }
        self.scene.attach(object.0);
        self.scene.dwell(self.scene.opts.dwell)?;
        Ok(ControlFlow::Continue(()))
    }

    /// A finding that stops the run at `step`.
    fn stop(&mut self, step: u32, span: Span, fact: SimFinding) -> ControlFlow<()> {
        self.scene.findings.push(Finding::new(step, span, fact));
        self.diverged_at = self.diverged_at.or(Some(step));
        ControlFlow::Break(())
    }

    /// What the simulation leaves to the symbolic executor at `step`.
    fn note(&mut self, step: u32, span: Span, what: Unrealised) {
        self.symbolic_only.push((step, span, what.to_string()));
    }

    /// Compare the scene with `sym` after `step`; the first difference
    /// becomes a finding.
    fn check(&mut self, step: u32, span: Span, sym: &World) {
        if self.diverged_at.is_some() {
            return;
        }
        let scene = &self.scene;
        let sim = scene.world();
        if let Some(why) = compare(scene.program, &|i| scene.tilt(i), &sim, sym, &scene.opts) {
            // Recorded as every other finding that ends the comparison.
            let _ = self.stop(step, span, SimFinding::Diverges { why });
        }
    }

    /// The completed run: the scene's findings and samples with what the
    /// run gathered.
    fn finish(self, trace: Trace, initial: World) -> SimRun {
        let Runner {
            mut scene,
            diverged_at,
            steps,
            marks,
            symbolic_only,
        } = self;
        SimRun {
            symbolic: trace,
            initial,
            steps,
            final_world: scene.world(),
            findings: std::mem::take(&mut scene.findings),
            diverged_at,
            trajectory: Trajectory {
                poses: std::mem::take(&mut scene.samples),
            },
            marks,
            sim_steps: scene.ticks,
            sim_time: scene.time(),
            symbolic_only,
        }
    }
}
