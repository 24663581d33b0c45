//! What the simulator finds, as data, and the one place it is worded: how
//! the simulated world differs from the symbolic one ([`Difference`]), the
//! findings of a run ([`SimFinding`]), what stops a run ([`SimFault`]) or a
//! replay ([`ReplayFault`]), and what a run leaves to the symbolic executor
//! ([`Unrealised`]). The simulation decides what it found and words
//! nothing; the command line prints these words and diagnostics.
//!
//! Every finding and fault maps to its code here (today all are E0504, a
//! primitive that fails), by an exhaustive match.

use super::{Finding, FindingKind, SimError, SimErrorKind, SimFailure};
use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::Diagnostic;
use grasp_compiler::source::Span;
use std::fmt;

/// A position as `(x, y, z)` with millimetre precision.
struct Xyz([f64; 3]);

impl fmt::Display for Xyz {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [x, y, z] = self.0;
        write!(f, "({x:.3}, {y:.3}, {z:.3})")
    }
}

/// What a finding's or an error's number counts: a code step, or a line of
/// a replay's actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// A code step of the program.
    Step,
    /// A line of the replayed actions.
    Line,
}

impl fmt::Display for Unit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Unit::Step => "step",
            Unit::Line => "line",
        })
    }
}

/// The first difference between the simulated and the symbolic world.
#[derive(Debug, Clone, PartialEq)]
pub enum Difference {
    /// The gripper holds another object (or nothing) in one of the worlds.
    Holding {
        /// What the simulated gripper holds, by name.
        sim: Option<String>,
        /// What the symbolic gripper holds, by name.
        sym: Option<String>,
    },
    /// An object is somewhere else.
    Position {
        /// The object.
        object: String,
        /// Its simulated centre.
        sim: [f64; 3],
        /// Its symbolic centre.
        sym: [f64; 3],
        /// The distance between the two, metres.
        off: f64,
    },
    /// An object has tipped over in the simulation.
    Tipped {
        /// The object.
        object: String,
        /// Its tilt from upright, radians.
        tilt: f64,
    },
    /// An object is open in one world and closed in the other.
    OpenState {
        /// The object.
        object: String,
        /// Whether it is closed in the simulation.
        sim_closed: bool,
        /// Whether it is closed symbolically.
        sym_closed: bool,
    },
    /// A relation holds in one world only.
    Relation {
        /// The relation.
        relation: String,
        /// Its first object.
        a: String,
        /// Its second object.
        b: String,
        /// Whether it holds symbolically (and not in the simulation).
        symbolic: bool,
    },
}

/// An object's name in backquotes, or `none` for no object.
fn named_or(o: &Option<String>, none: &str) -> String {
    o.as_ref().map_or(none.to_string(), |o| format!("`{o}`"))
}

impl fmt::Display for Difference {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let held = |o: &Option<String>| named_or(o, "nothing");
        let state = |closed: bool| if closed { "closed" } else { "open" };
        match self {
            Difference::Holding { sim, sym } => write!(
                f,
                "the gripper holds {} in the simulation but {} symbolically",
                held(sim),
                held(sym)
            ),
            Difference::Position {
                object,
                sim,
                sym,
                off,
            } => write!(
                f,
                "`{object}` is at {} in the simulation but at {} symbolically ({:.0} mm off)",
                Xyz(*sim),
                Xyz(*sym),
                off * 1000.0
            ),
            Difference::Tipped { object, tilt } => write!(
                f,
                "`{object}` has tipped over in the simulation ({:.0}° from upright)",
                tilt.to_degrees()
            ),
            Difference::OpenState {
                object,
                sim_closed,
                sym_closed,
            } => write!(
                f,
                "`{object}` is {} in the simulation but {} symbolically",
                state(*sim_closed),
                state(*sym_closed)
            ),
            Difference::Relation {
                relation,
                a,
                b,
                symbolic: true,
            } => write!(
                f,
                "`{relation}({a}, {b})` holds symbolically but not in the simulation"
            ),
            Difference::Relation {
                relation,
                a,
                b,
                symbolic: false,
            } => write!(
                f,
                "`{relation}({a}, {b})` holds in the simulation but not symbolically"
            ),
        }
    }
}

/// What a run found (it goes on, or stops without an error).
#[derive(Debug, Clone, PartialEq)]
pub enum SimFinding {
    /// The simulated world differs from the symbolic one after a step (or,
    /// at step 0, the scene is not at rest before step 1).
    Diverges {
        /// How it differs.
        why: Difference,
    },
    /// `pick()` finds another object (or none) under the gripper than the
    /// symbolic executor grasps; the run stops.
    PickFindsOther {
        /// What the simulated gripper finds, by name.
        found: Option<String>,
        /// What the symbolic executor grasps.
        grasped: String,
    },
    /// The gripper stops above the object it is to pick; the run stops.
    CannotGetDown {
        /// The object.
        object: String,
        /// Where the TCP stops, z.
        z: f64,
        /// The object's top, z.
        top: f64,
    },
    /// An arm link hit an object it did not carry.
    ArmHits {
        /// What the finding's number counts.
        unit: Unit,
        /// The object hit.
        object: String,
        /// Where the TCP was.
        tcp: [f64; 3],
    },
}

impl SimFinding {
    /// What it is about, for callers that branch on it.
    pub fn kind(&self) -> FindingKind {
        match self {
            SimFinding::Diverges { .. }
            | SimFinding::PickFindsOther { .. }
            | SimFinding::CannotGetDown { .. } => FindingKind::Diverged,
            SimFinding::ArmHits { .. } => FindingKind::ArmCollision,
        }
    }

    /// Its code.
    pub fn code(&self) -> Code {
        match self {
            SimFinding::Diverges { .. }
            | SimFinding::PickFindsOther { .. }
            | SimFinding::CannotGetDown { .. }
            | SimFinding::ArmHits { .. } => Code::PrimitiveFails,
        }
    }

    /// Its words, as found at `step`.
    pub fn words(&self, step: u32) -> String {
        match self {
            SimFinding::Diverges { why } if step == 0 => {
                format!("the scene is not at rest before step 1: {why}")
            }
            SimFinding::Diverges { why } => format!(
                "after step {step} the simulation diverges from the symbolic executor: {why}"
            ),
            SimFinding::PickFindsOther { found, grasped } => format!(
                "at step {step} `pick()` finds {} under the gripper where the symbolic executor grasps `{grasped}`; the simulation stops here",
                found.as_ref().map_or("nothing".to_string(), |f| format!("`{f}`"))
            ),
            SimFinding::CannotGetDown { object, z, top } => format!(
                "at step {step} the gripper cannot get down to `{object}`: it stops at z = {z:.3}, {:.0} mm above its top; the simulation stops here",
                (z - top) * 1000.0
            ),
            SimFinding::ArmHits { unit, object, tcp } => format!(
                "at {unit} {step} the arm hits `{object}` (the gripper is at {})",
                Xyz(*tcp)
            ),
        }
    }
}

impl Finding {
    /// The finding `fact` at `step`, at `span`.
    pub fn new(step: u32, span: Span, fact: SimFinding) -> Finding {
        Finding { step, span, fact }
    }

    /// What happened, in the user's terms.
    pub fn message(&self) -> String {
        self.fact.words(self.step)
    }

    /// What the finding is about.
    pub fn kind(&self) -> FindingKind {
        self.fact.kind()
    }

    /// As `run --backend sim` reports it after the run, at the code it is
    /// about; `None` when it has no span (the scene before step 1).
    pub fn diagnostic(&self) -> Option<Diagnostic> {
        has_span(self.span).then(|| {
            Diagnostic::new(self.fact.code(), self.span, self.message())
                .with_label(format!("in the simulation, at step {}", self.step))
        })
    }
}

/// What stops a simulated run.
#[derive(Debug, Clone, PartialEq)]
pub enum SimFault {
    /// The program's world declares no `robot`.
    NoRobot,
    /// The arm's start pose is out of reach.
    StartUnreachable {
        /// The start pose.
        at: [f64; 3],
    },
    /// Two objects (or an object and the table) start inside each other.
    Interpenetrating {
        /// The first, by name; `None`: the table.
        first: Option<String>,
        /// The second, by name; `None`: the table.
        second: Option<String>,
        /// How deep, metres.
        depth: f64,
    },
    /// The run took more physics steps than its budget.
    StepBudget {
        /// The budget, physics steps.
        budget: u64,
        /// Simulated seconds so far.
        seconds: f64,
        /// What the error's number counts.
        unit: Unit,
    },
    /// A point of a motion the arm cannot reach gripper down.
    Unreachable {
        /// The primitive moving (`moveto`, `follow`, `open`, `close`).
        primitive: &'static str,
        /// The point.
        at: [f64; 3],
    },
    /// A straight path through a singularity.
    Singularity {
        /// The primitive moving.
        primitive: &'static str,
        /// Where.
        near: [f64; 3],
        /// The joint change in one tick, radians.
        jump: f64,
    },
    /// Something in the way of a drawer's sliding panel.
    NoRoomToOpen {
        /// `open` or `close`.
        action: &'static str,
        /// The drawer.
        object: String,
        /// What is in the way.
        blocker: String,
    },
    /// An object the physics cannot build.
    BadScene {
        /// The object.
        object: String,
    },
}

impl SimFault {
    /// What stopped the run, for callers that branch on it.
    pub fn kind(&self) -> SimErrorKind {
        match self {
            SimFault::NoRobot => SimErrorKind::NoRobot,
            SimFault::StartUnreachable { .. }
            | SimFault::Unreachable { .. }
            | SimFault::Singularity { .. } => SimErrorKind::Unreachable,
            SimFault::Interpenetrating { .. } => SimErrorKind::Interpenetrating,
            SimFault::StepBudget { .. } => SimErrorKind::StepBudget,
            SimFault::NoRoomToOpen { .. } => SimErrorKind::NoRoomToOpen,
            SimFault::BadScene { .. } => SimErrorKind::BadScene,
        }
    }

    /// Its code.
    pub fn code(&self) -> Code {
        match self {
            SimFault::NoRobot
            | SimFault::StartUnreachable { .. }
            | SimFault::Interpenetrating { .. }
            | SimFault::StepBudget { .. }
            | SimFault::Unreachable { .. }
            | SimFault::Singularity { .. }
            | SimFault::NoRoomToOpen { .. }
            | SimFault::BadScene { .. } => Code::PrimitiveFails,
        }
    }

    /// Its words, as met at `step`.
    pub fn words(&self, step: u32) -> String {
        let thing = |o: &Option<String>| named_or(o, "the table");
        match self {
            SimFault::NoRobot => "the program's world declares no robot: `use std::tabletop` or `use std::longvil`, or declare one (`robot NAME { base: …, facing: …, … }`)".to_string(),
            SimFault::StartUnreachable { at } => {
                format!("the arm's start pose {} is out of reach", Xyz(*at))
            }
            SimFault::Interpenetrating { first, second, depth } => format!(
                "{} and {} start interpenetrating (by {:.1} mm): move them apart in the scene",
                thing(first),
                thing(second),
                depth * 1000.0
            ),
            SimFault::StepBudget { budget, seconds, unit } => format!(
                "the simulation ran out of its step budget ({budget} steps, {seconds:.1} simulated seconds) at {unit} {step}"
            ),
            SimFault::Unreachable { primitive, at } => format!(
                "`{primitive}` at step {step}: the arm cannot reach {} with the gripper pointing down (inverse kinematics finds no solution within the joint limits)",
                Xyz(*at)
            ),
            SimFault::Singularity { primitive, near, jump } => format!(
                "`{primitive}` at step {step}: the straight path passes through a singularity near {} (a joint would turn by {jump:.2} rad in one tick)",
                Xyz(*near)
            ),
            SimFault::NoRoomToOpen { action, object, blocker } => format!(
                "`{action}()` at step {step}: no room to {action} `{object}`: `{blocker}` is in the way of its sliding panel"
            ),
            SimFault::BadScene { object } => {
                format!("object `{object}` has no positive, finite size and position")
            }
        }
    }
}

impl SimError {
    /// The fault `fault` at `step`, at `span`.
    pub fn new(step: u32, span: Span, fault: SimFault) -> Box<SimError> {
        Box::new(SimError { step, span, fault })
    }

    /// What went wrong, in the user's terms.
    pub fn message(&self) -> String {
        self.fault.words(self.step)
    }

    /// What stopped the run, for callers that branch on it.
    pub fn kind(&self) -> SimErrorKind {
        self.fault.kind()
    }
}

impl SimFailure {
    /// The code step the run stopped at (0 before any).
    pub fn step(&self) -> u32 {
        match self {
            SimFailure::Symbolic(f) => f.error.step,
            SimFailure::Sim(e) => e.step,
        }
    }

    /// What went wrong, in words.
    pub fn message(&self) -> String {
        match self {
            SimFailure::Symbolic(f) => f.error.message(),
            SimFailure::Sim(e) => e.message(),
        }
    }

    /// As `run --backend sim` reports it: a primitive that fails, at the
    /// operation or object, labelled with its step (or the scene); `None`
    /// when it has no span to show (then the message alone is printed).
    pub fn diagnostic(&self) -> Option<Diagnostic> {
        let (code, span) = match self {
            SimFailure::Symbolic(f) => (Code::PrimitiveFails, f.error.span),
            SimFailure::Sim(e) => (e.fault.code(), e.span),
        };
        let step = self.step();
        has_span(span).then(|| {
            Diagnostic::new(code, span, self.message()).with_label(if step == 0 {
                "in the scene".to_string()
            } else {
                format!("fails at step {step}")
            })
        })
    }
}

/// Whether `span` points at something (spans compare equal to each other:
/// "no span" is told by its range).
fn has_span(span: Span) -> bool {
    (span.start, span.end) != (0, 0)
}

/// What a simulated run leaves to the symbolic executor: not a finding
/// (the run agrees), said beside the step.
#[derive(Debug, Clone, PartialEq)]
pub enum Unrealised {
    /// A primitive that declares no effect.
    NoEffect {
        /// The primitive.
        primitive: String,
    },
    /// A declared primitive's discrete facts, which have no body.
    NoBody {
        /// The call (`switch_on(tap)`).
        call: String,
        /// The facts, in words.
        facts: Vec<String>,
    },
    /// An object a declared effect puts somewhere, by setting its pose.
    PoseSet {
        /// The call.
        call: String,
        /// The object.
        object: String,
    },
}

impl fmt::Display for Unrealised {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Unrealised::NoEffect { primitive } => write!(
                f,
                "`{primitive}()` declares no effect: the arm does not move and nothing changes"
            ),
            Unrealised::NoBody { call, facts } => write!(
                f,
                "`{call}`: {} {} no body in the simulation; the symbolic executor's state stands",
                facts
                    .iter()
                    .map(|f| format!("`{f}`"))
                    .collect::<Vec<_>>()
                    .join(", "),
                if facts.len() == 1 { "has" } else { "have" }
            ),
            Unrealised::PoseSet { call, object } => write!(
                f,
                "`{call}` puts `{object}` where the symbolic executor does by setting its pose: the arm does not move it"
            ),
        }
    }
}

/// What stops a replay of actions.
#[derive(Debug, Clone, PartialEq)]
pub enum ReplayFault {
    /// The input cannot be read before its first line.
    CannotRead {
        /// The reader's error.
        error: String,
    },
    /// The line after the error's line cannot be read.
    CannotReadLine {
        /// The reader's error.
        error: String,
    },
    /// A row that is not seven numbers.
    Width {
        /// How many it has.
        count: usize,
    },
    /// A number of a row that is not finite.
    NotFinite {
        /// Which, 1-based.
        index: usize,
    },
    /// A token that is not a number.
    NotANumber {
        /// The token.
        token: String,
    },
    /// JSON input goes on after its list.
    TextAfterEnd,
    /// JSON input with a character out of place.
    Unexpected {
        /// The character.
        found: char,
    },
    /// JSON input that ends inside its list.
    EndsEarly,
    /// An action that moves the end-effector out of reach.
    CannotReach {
        /// Where it would go.
        at: [f64; 3],
    },
    /// The simulation stopped during the action.
    Sim(Box<SimError>),
    /// The scene cannot be simulated (not about a line).
    Scene(Box<SimError>),
}

impl ReplayFault {
    /// Its words, about input line `line`.
    pub fn words(&self, line: usize) -> String {
        match self {
            ReplayFault::CannotRead { error } => format!("cannot read the actions: {error}"),
            ReplayFault::CannotReadLine { error } => {
                format!("cannot read line {}: {error}", line + 1)
            }
            ReplayFault::Width { count } => format!(
                "line {line}: an action has 7 numbers (dx, dy, dz, droll, dpitch, dyaw, gripper), this one has {count}"
            ),
            ReplayFault::NotFinite { index } => {
                format!("line {line}: number {index} of the action is not finite")
            }
            ReplayFault::NotANumber { token } => format!("line {line}: `{token}` is not a number"),
            ReplayFault::TextAfterEnd => format!("line {line}: text after the end of the list"),
            ReplayFault::Unexpected { found } => format!(
                "line {line}: unexpected `{found}`: expected a JSON list of actions, each a list of 7 numbers"
            ),
            ReplayFault::EndsEarly => format!("line {line}: the list of actions ends too early"),
            ReplayFault::CannotReach { at } => format!(
                "line {line}: the action moves the end-effector to {}, which the arm cannot reach",
                Xyz(*at)
            ),
            ReplayFault::Sim(e) => format!("line {line}: {}", e.message()),
            ReplayFault::Scene(e) => e.message(),
        }
    }
}
