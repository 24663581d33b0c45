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

pub mod kinematics;
pub mod replay;
pub mod svg;
mod world;

pub use world::{Scene, FRICTION, RELEASE_GAP, TRAVEL_CLEARANCE};

use crate::exec::{self, Event, ExecFailure, Trace, World};
use crate::metrics::Trajectory;
use grasp_compiler::ir::{ObjectId, Program};
use grasp_compiler::source::Span;
use std::fmt;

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
/// span of the operation or object, and a message in the user's terms.
#[derive(Debug, Clone, PartialEq)]
pub struct SimError {
    /// The code step (0 before any); in a replay, the input line.
    pub step: u32,
    /// The span of the operation or object.
    pub span: Span,
    /// What went wrong, in the user's terms.
    pub message: String,
    /// What stopped the run, for callers that branch on it.
    pub kind: SimErrorKind,
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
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
        match self {
            SimFailure::Symbolic(e) => write!(f, "{e}"),
            SimFailure::Sim(e) => write!(f, "{e}"),
        }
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
/// what happened.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The code step (0 for the scene before step 1); in a replay, the input line.
    pub step: u32,
    /// The span of the operation, or of the step for a divergence.
    pub span: Span,
    /// What happened, in the user's terms.
    pub message: String,
    /// What the finding is about.
    pub kind: FindingKind,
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

fn xyz(p: [f64; 3]) -> String {
    format!("({:.3}, {:.3}, {:.3})", p[0], p[1], p[2])
}

/// The first difference between the simulated and the symbolic world, in
/// words; `None` when they agree within the tolerances.
/// [`crate::exec::facts`] of both worlds are compared relation by relation.
pub fn compare(
    program: &Program,
    scene_tilt: &dyn Fn(usize) -> f64,
    sim: &World,
    sym: &World,
    opts: &SimOptions,
) -> Option<String> {
    let name = |o: ObjectId| program.object_name(o).to_string();
    if sim.holding != sym.holding {
        let h = |w: &World| {
            w.holding
                .map_or("nothing".to_string(), |o| format!("`{}`", name(o)))
        };
        return Some(format!(
            "the gripper holds {} in the simulation but {} symbolically",
            h(sim),
            h(sym)
        ));
    }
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
            return Some(format!(
                "`{}` is at {} in the simulation but at {} symbolically ({:.0} mm off)",
                name(ObjectId(i)),
                xyz(a.position),
                xyz(b.position),
                (dx * dx + dy * dy + dz * dz).sqrt() * 1000.0
            ));
        }
        let tilt = scene_tilt(i);
        if tilt > opts.tol_tilt {
            return Some(format!(
                "`{}` has tipped over in the simulation ({:.0}° from upright)",
                name(ObjectId(i)),
                tilt.to_degrees()
            ));
        }
        if a.closed != b.closed {
            let s = |c: bool| if c { "closed" } else { "open" };
            return Some(format!(
                "`{}` is {} in the simulation but {} symbolically",
                name(ObjectId(i)),
                s(a.closed),
                s(b.closed)
            ));
        }
    }
    // The relations of the stdlib (and the user's) on every ordered pair of
    // objects held by neither world. A relation that differs only because
    // the symbolic world sits exactly on its threshold (it flips when one of
    // the two objects moves by [`FRAGILE`]) is a tie, not a divergence.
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
                    let fact = format!("{rel}({}, {})", name(ia), name(ib));
                    return Some(if y {
                        format!("`{fact}` holds symbolically but not in the simulation")
                    } else {
                        format!("`{fact}` holds in the simulation but not symbolically")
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

/// Compare the scene with `sym` after `step`; the first difference becomes
/// a finding.
fn check(scene: &mut Scene, diverged_at: &mut Option<u32>, step: u32, span: Span, sym: &World) {
    if diverged_at.is_some() {
        return;
    }
    let sim = scene.world();
    let why = compare(scene.program, &|i| scene.tilt(i), &sim, sym, &scene.opts);
    if let Some(why) = why {
        *diverged_at = Some(step);
        let message = if step == 0 {
            format!("the scene is not at rest before step 1: {why}")
        } else {
            format!("after step {step} the simulation diverges from the symbolic executor: {why}")
        };
        scene.findings.push(Finding {
            step,
            span,
            message,
            kind: FindingKind::Diverged,
        });
    }
}

fn simulate(
    program: &Program,
    trace: Trace,
    initial_sym: &World,
    opts: &SimOptions,
) -> Result<SimRun, Box<SimError>> {
    let mut scene = Scene::new(program, *opts)?;
    let mut diverged_at = None;
    let mut symbolic_only = Vec::new();
    scene.settle(0.1, 0.5)?;
    let initial = scene.world();
    check(
        &mut scene,
        &mut diverged_at,
        0,
        Span::default(),
        initial_sym,
    );
    let mut steps = Vec::with_capacity(trace.steps.len());
    let mut marks = Vec::with_capacity(trace.steps.len());
    'steps: for st in &trace.steps {
        scene.step = st.number;
        marks.push(StepMark {
            number: st.number,
            start: scene.tcp(),
        });
        for op in &st.ops {
            scene.span = op.span;
            match &op.event {
                Event::Getpos { .. } => {}
                Event::Other { primitive } => symbolic_only.push((
                    st.number,
                    op.span,
                    format!("`{primitive}()` declares no effect: the arm does not move and nothing changes"),
                )),
                Event::Declared { call, facts, moved } => {
                    for m in moved {
                        scene.set_pose(m.object.0, m.position);
                    }
                    if !facts.is_empty() {
                        symbolic_only.push((
                            st.number,
                            op.span,
                            format!(
                                "`{call}`: {} {} no body in the simulation; the symbolic executor's state stands",
                                facts.iter().map(|f| format!("`{f}`")).collect::<Vec<_>>().join(", "),
                                if facts.len() == 1 { "has" } else { "have" }
                            ),
                        ));
                    }
                    for m in moved {
                        symbolic_only.push((
                            st.number,
                            op.span,
                            format!(
                                "`{call}` puts `{}` where the symbolic executor does by setting its pose: the arm does not move it",
                                program.object_name(m.object)
                            ),
                        ));
                    }
                }
                Event::Moveto { pos, .. } => scene.moveto(*pos)?,
                Event::Pick { object } => {
                    let [x, y, _] = scene.tcp();
                    let found = scene.topmost_at(x, y, false);
                    if found != Some(object.0) {
                        let what = found.map_or("nothing".to_string(), |f| {
                            format!("`{}`", program.object_name(ObjectId(f)))
                        });
                        scene.findings.push(Finding {
                            step: st.number,
                            span: op.span,
                            message: format!(
                                "at step {} `pick()` finds {what} under the gripper where the symbolic executor grasps `{}`; the simulation stops here",
                                st.number,
                                program.object_name(*object)
                            ),
                            kind: FindingKind::Diverged,
                        });
                        diverged_at = diverged_at.or(Some(st.number));
                        steps.push((st.number, scene.world()));
                        break 'steps;
                    }
                    let top = scene
                        .world()
                        .objects
                        .get(object.0)
                        .map_or(f64::NAN, |s| s.position[2])
                        + program.object(*object).map_or(0.0, |o| o.size[2] / 2.0);
                    let z = scene.tcp()[2];
                    if (z - top).abs() > 0.02 {
                        scene.findings.push(Finding {
                            step: st.number,
                            span: op.span,
                            message: format!(
                                "at step {} the gripper cannot get down to `{}`: it stops at z = {z:.3}, {:.0} mm above its top; the simulation stops here",
                                st.number,
                                program.object_name(*object),
                                (z - top) * 1000.0
                            ),
                            kind: FindingKind::Diverged,
                        });
                        diverged_at = diverged_at.or(Some(st.number));
                        steps.push((st.number, scene.world()));
                        break 'steps;
                    }
                    scene.attach(object.0);
                    scene.dwell(opts.dwell)?;
                }
                Event::Place { .. } => {
                    scene.release();
                    scene.settle(0.1, 1.0)?;
                }
                Event::Open { object } => scene.slide_lid(object.0, true)?,
                Event::Close { object } => scene.slide_lid(object.0, false)?,
                Event::Follow { waypoints, .. } => scene.follow(waypoints)?,
            }
        }
        // The discrete state has no body: the symbolic executor's.
        scene.facts = st.world_after.facts.clone();
        check(
            &mut scene,
            &mut diverged_at,
            st.number,
            st.span,
            &st.world_after,
        );
        steps.push((st.number, scene.world()));
    }
    scene.settle(opts.final_settle, opts.final_settle)?;
    scene.finish_samples();
    let last = trace.steps.last().map_or(0, |s| s.number);
    let last_span = trace.steps.last().map_or(Span::default(), |s| s.span);
    check(
        &mut scene,
        &mut diverged_at,
        last,
        last_span,
        &trace.final_world,
    );
    let final_world = scene.world();
    let sim_steps = scene.ticks;
    let sim_time = scene.time();
    Ok(SimRun {
        symbolic: trace,
        initial,
        steps,
        final_world,
        findings: std::mem::take(&mut scene.findings),
        diverged_at,
        trajectory: Trajectory {
            poses: std::mem::take(&mut scene.samples),
        },
        marks,
        sim_steps,
        sim_time,
        symbolic_only,
    })
}
