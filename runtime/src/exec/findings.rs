//! What the executor finds, as data: why a formula has no value
//! ([`EvalFault`]) and why an operation cannot run ([`ExecFault`]). The
//! evaluator and the machine decide which fact it is and word nothing; every
//! message `grasp run`, the simulator and the Python package show is worded
//! here, from the fact and the code step it happened at.

use super::error::ErrorKind;
use super::eval::MAX_DEPTH;
use super::machine::MAX_WAYPOINTS;
use grasp_compiler::ir::arm::FOLLOW_STEP;

/// The kind of a value of the formula language, as a message names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueKind {
    /// An object of the scene.
    Object,
    /// A relation.
    Relation,
    /// A number.
    Number,
    /// A truth value.
    Bool,
}

impl ValueKind {
    /// The kind with its article: `an object`, `a number`, …
    pub fn describe(self) -> &'static str {
        match self {
            ValueKind::Object => "an object",
            ValueKind::Relation => "a relation",
            ValueKind::Number => "a number",
            ValueKind::Bool => "a truth value",
        }
    }
}

/// Why a formula has no value in a world.
#[derive(Debug, Clone, PartialEq)]
pub enum EvalFault {
    /// A relation the program does not declare.
    UnknownRelation {
        /// The name used.
        relation: String,
    },
    /// A relation without `holds:`.
    NoHolds {
        /// Its canonical name.
        relation: String,
    },
    /// A relation declared with other than two parameters.
    NotBinary {
        /// Its canonical name.
        relation: String,
    },
    /// Predicates or relations that call each other deeper than
    /// [`MAX_DEPTH`].
    TooDeep {
        /// The one entered last.
        name: String,
    },
    /// A value of one kind where another was needed.
    Expected {
        /// The kind needed.
        wanted: ValueKind,
        /// The kind found.
        found: ValueKind,
    },
    /// An object id that is not in the scene.
    ObjectNotInScene,
    /// A variable with no value here.
    Unbound {
        /// Its name.
        name: String,
    },
    /// An object named by a string that the scene does not have.
    NoSuchObject {
        /// The name.
        name: String,
    },
    /// A point `(x, y, z)` used as a value.
    PointInFormula,
    /// `==` or `!=` between values of different kinds.
    CannotCompare {
        /// The operator's symbol.
        op: &'static str,
        /// The left side's kind.
        lhs: ValueKind,
        /// The right side's kind.
        rhs: ValueKind,
    },
    /// A division by zero.
    DivisionByZero,
    /// A call with the wrong number of arguments.
    Arity {
        /// The callee.
        name: String,
        /// How many it takes.
        takes: usize,
        /// How many were given.
        given: usize,
    },
    /// A bound variable called as a predicate that is not a relation.
    NotAPredicate {
        /// The variable.
        name: String,
        /// What it is bound to.
        is: ValueKind,
    },
    /// A call of a name that is no predicate, function, relation or flag.
    UnknownName {
        /// The name.
        name: String,
    },
    /// A call without the argument it needs.
    MissingArgument,
    /// A relation called with other than two arguments.
    RelationTakesTwo {
        /// The relation.
        relation: String,
    },
    /// A coordinate of a relation's `target:` that is not a number.
    CoordinateNotNumber,
}

impl EvalFault {
    /// The fault in the user's terms.
    pub fn message(&self) -> String {
        match self {
            EvalFault::UnknownRelation { relation } => format!("unknown relation `{relation}`"),
            EvalFault::NoHolds { relation } => {
                format!("relation `{relation}` has no `holds:`, so it cannot be evaluated")
            }
            EvalFault::NotBinary { relation } => {
                format!("relation `{relation}` must take two parameters")
            }
            EvalFault::TooDeep { name } => {
                format!("`{name}` is defined in terms of itself more than {MAX_DEPTH} levels deep")
            }
            EvalFault::Expected { wanted, found } => {
                format!("expected {}, found {}", wanted.describe(), found.describe())
            }
            EvalFault::ObjectNotInScene => "an object that is not in the scene".into(),
            EvalFault::Unbound { name } => format!("`{name}` is not bound here"),
            EvalFault::NoSuchObject { name } => format!("the scene has no object `{name}`"),
            EvalFault::PointInFormula => "a point `(x, y, z)` has no value in a formula".into(),
            EvalFault::CannotCompare { op, lhs, rhs } => format!(
                "`{op}` cannot compare {} with {}",
                lhs.describe(),
                rhs.describe()
            ),
            EvalFault::DivisionByZero => "division by zero".into(),
            EvalFault::Arity { name, takes, given } => format!(
                "`{name}` takes {takes} argument{}, but {given} given",
                if *takes == 1 { "" } else { "s" },
            ),
            EvalFault::NotAPredicate { name, is } => {
                format!("`{name}` is {}, not a predicate", is.describe())
            }
            EvalFault::UnknownName { name } => format!("unknown predicate or function `{name}`"),
            EvalFault::MissingArgument => "an argument is missing".into(),
            EvalFault::RelationTakesTwo { relation } => format!("`{relation}` takes 2 arguments"),
            EvalFault::CoordinateNotNumber => "a coordinate is not a number".into(),
        }
    }
}

/// A point outside the scene's `workspace`: its first coordinate out of
/// bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct Outside {
    /// The point.
    pub point: [f64; 3],
    /// The axis out of bounds (0 = x, 1 = y, 2 = z).
    pub axis: usize,
    /// The bound it passes.
    pub bound: Bound,
}

/// Which bound of the workspace a coordinate passes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// Below this lower bound.
    Below(f64),
    /// Above this upper bound.
    Above(f64),
}

impl Outside {
    /// `(x, y, z) has x = v > hi`.
    fn words(&self) -> String {
        let axis = ["x", "y", "z"].get(self.axis).copied().unwrap_or("?");
        let v = self.point.get(self.axis).copied().unwrap_or(f64::NAN);
        let bound = match self.bound {
            Bound::Below(l) => format!("< {l:.4}"),
            Bound::Above(h) => format!("> {h:.4}"),
        };
        format!("{} has {axis} = {v:.4} {bound}", xyz(self.point))
    }
}

/// What a declared effect could not do.
#[derive(Debug, Clone, PartialEq)]
pub enum EffectFault {
    /// A condition (`when`) of the effect has no value.
    When(EvalFault),
    /// A parameter used as an object is bound to something else.
    NotAnObject {
        /// The parameter.
        name: String,
    },
    /// A placement's relation is not a relation.
    NotARelation {
        /// The name used.
        name: String,
    },
}

/// Why an operation of a code step (or the scene before any step) cannot
/// run. The code step itself is in [`super::ExecError`].
#[derive(Debug, Clone, PartialEq)]
pub enum ExecFault {
    /// A formula evaluated outside any step has no value.
    Eval(EvalFault),
    /// An object of the scene has no `at`.
    MissingPosition {
        /// The object.
        object: String,
    },
    /// An operation names an object id that is not in the scene.
    UnknownObject,
    /// `moveto` to a position a primitive returns, which the executor
    /// cannot compute.
    OpaquePosition {
        /// The primitive.
        primitive: String,
    },
    /// `moveto` to a register never written.
    UncomputedPosition,
    /// `moveto` outside the workspace.
    MovetoOutside(Outside),
    /// `follow` whose argument is not a feature.
    FollowNeedsFeature,
    /// `follow` of a feature id that is not in the scene.
    UnknownFeature,
    /// `follow` with something in the hand.
    FollowHolding {
        /// What the hand holds.
        held: String,
    },
    /// `follow` of a path that needs more than [`MAX_WAYPOINTS`].
    FollowTooLong {
        /// The feature.
        feature: String,
        /// The waypoints it needs (possibly infinite).
        waypoints: f64,
        /// The path's length in metres.
        length: f64,
    },
    /// A waypoint of `follow` outside the workspace.
    FollowOutside {
        /// The feature.
        feature: String,
        /// The first waypoint outside.
        outside: Outside,
    },
    /// A precondition of a declared primitive has no value.
    CallEval {
        /// The call, with its arguments (`wipe(table)`).
        call: String,
        /// Why.
        fault: EvalFault,
    },
    /// A precondition of a declared primitive does not hold.
    DeclaredPrecondition {
        /// The call.
        call: String,
        /// The precondition, with the call's arguments substituted.
        pre: String,
    },
    /// A declared effect outside the fragment grasp models.
    OutsideFragment {
        /// The primitive.
        primitive: String,
        /// Why, as the compiler's effect lowering says it.
        reason: String,
    },
    /// A declared effect that cannot be applied.
    Effect {
        /// The call.
        call: String,
        /// What went wrong.
        fault: EffectFault,
    },
    /// A declared placement of the object the gripper holds.
    PutHeld {
        /// The call.
        call: String,
        /// The held object.
        object: String,
    },
    /// `getpos` with a relation the program does not declare.
    TargetUnknownRelation {
        /// The name used.
        relation: String,
    },
    /// `getpos` with a relation that declares no `target:`.
    NoTarget {
        /// The relation.
        relation: String,
    },
    /// A relation's `target:` that is not a point `(x, y, z)`.
    TargetNotPoint {
        /// The relation.
        relation: String,
    },
    /// A `target:` that reads the held object, with nothing held.
    TargetNeedsHeld {
        /// The relation.
        relation: String,
        /// Its subject parameter.
        subject: String,
    },
    /// A `target:` whose value cannot be computed.
    TargetEval {
        /// The relation.
        relation: String,
        /// The reference object.
        object: String,
        /// Why.
        fault: EvalFault,
    },
    /// A gripper primitive before any `moveto`.
    NoEndEffector {
        /// `pick`, `place`, `open` or `close`.
        primitive: &'static str,
    },
    /// `pick` with something in the hand.
    HandFull {
        /// What it holds.
        held: String,
    },
    /// `open` or `close` with something in the hand.
    HandNotEmpty {
        /// `open` or `close`.
        primitive: &'static str,
        /// What it holds.
        held: String,
    },
    /// `pick` over nothing.
    NothingToPick {
        /// The end-effector.
        at: [f64; 3],
    },
    /// `pick` of an object that is not `graspable`.
    NotGraspable {
        /// The object.
        object: String,
    },
    /// `pick` of an object inside a closed container.
    Enclosed {
        /// The object.
        object: String,
        /// The container.
        container: String,
    },
    /// `place` with an empty hand.
    HandEmpty,
    /// `place` into a closed container.
    ClosedContainer {
        /// The held object.
        object: String,
        /// The container.
        container: String,
    },
    /// `place` on an object that is not `stackable`.
    CannotCarry {
        /// The held object.
        object: String,
        /// What it would land on.
        support: String,
    },
    /// `open` or `close` over nothing openable.
    NothingToOpen {
        /// `open` or `close`.
        primitive: &'static str,
        /// The end-effector.
        at: [f64; 3],
    },
    /// `open` of an open object.
    AlreadyOpen {
        /// The object.
        object: String,
    },
    /// `close` of a closed object.
    AlreadyClosed {
        /// The object.
        object: String,
    },
}

impl ExecFault {
    /// What callers branch on.
    pub fn kind(&self) -> ErrorKind {
        match self {
            ExecFault::Eval(_)
            | ExecFault::UnknownObject
            | ExecFault::CallEval { .. }
            | ExecFault::Effect { .. }
            | ExecFault::TargetEval { .. } => ErrorKind::Eval,
            ExecFault::MissingPosition { .. } => ErrorKind::MissingPosition,
            ExecFault::OpaquePosition { .. } | ExecFault::UncomputedPosition => {
                ErrorKind::UnknownPosition
            }
            ExecFault::MovetoOutside(_) | ExecFault::FollowOutside { .. } => {
                ErrorKind::OutsideWorkspace
            }
            ExecFault::FollowNeedsFeature | ExecFault::UnknownFeature => ErrorKind::NoFeature,
            ExecFault::FollowHolding { .. }
            | ExecFault::PutHeld { .. }
            | ExecFault::HandNotEmpty { .. } => ErrorKind::HandNotEmpty,
            ExecFault::FollowTooLong { .. } => ErrorKind::TooManyWaypoints,
            ExecFault::DeclaredPrecondition { .. } => ErrorKind::DeclaredPrecondition,
            ExecFault::OutsideFragment { .. } => ErrorKind::OutsideFragment,
            ExecFault::TargetUnknownRelation { .. }
            | ExecFault::NoTarget { .. }
            | ExecFault::TargetNotPoint { .. }
            | ExecFault::TargetNeedsHeld { .. } => ErrorKind::BadTarget,
            ExecFault::NoEndEffector { .. } => ErrorKind::NoEndEffector,
            ExecFault::HandFull { .. } => ErrorKind::HandFull,
            ExecFault::NothingToPick { .. } => ErrorKind::NothingToPick,
            ExecFault::NotGraspable { .. } => ErrorKind::NotGraspable,
            ExecFault::Enclosed { .. } => ErrorKind::Enclosed,
            ExecFault::HandEmpty => ErrorKind::HandEmpty,
            ExecFault::ClosedContainer { .. } => ErrorKind::ClosedContainer,
            ExecFault::CannotCarry { .. } => ErrorKind::CannotCarry,
            ExecFault::NothingToOpen { .. } => ErrorKind::NothingToOpen,
            ExecFault::AlreadyOpen { .. } => ErrorKind::AlreadyOpen,
            ExecFault::AlreadyClosed { .. } => ErrorKind::AlreadyClosed,
        }
    }

    /// The fault in the user's terms, at code step `step`. One arm per
    /// fault: this is the table of the executor's messages.
    pub fn message(&self, step: u32) -> String {
        match self {
            ExecFault::Eval(fault) => fault.message(),
            ExecFault::MissingPosition { object } => format!(
                "object `{object}` has no position: give it `at: (x, y, z)` in the scene"
            ),
            ExecFault::UnknownObject => {
                format!("step {step} names an object that is not in the scene")
            }
            ExecFault::OpaquePosition { primitive } => format!(
                "`moveto` at step {step} goes to a position from `{primitive}()`, which the executor cannot compute"
            ),
            ExecFault::UncomputedPosition => {
                format!("`moveto` at step {step} goes to a position that was never computed")
            }
            ExecFault::MovetoOutside(outside) => format!(
                "`moveto` at step {step} leaves the workspace: {}",
                outside.words()
            ),
            ExecFault::FollowNeedsFeature => {
                format!("`follow` at step {step} needs a feature of the scene")
            }
            ExecFault::UnknownFeature => {
                format!("`follow` at step {step} names a feature that is not in the scene")
            }
            ExecFault::FollowHolding { held } => format!(
                "`follow` at step {step} needs an empty hand (the camera end-effector carries nothing), but it holds `{held}`"
            ),
            ExecFault::FollowTooLong {
                feature,
                waypoints,
                length,
            } => format!(
                "`follow` at step {step} along `{feature}` needs {} waypoints (a path of {length:.4e} m at one waypoint per {FOLLOW_STEP} m); `follow` takes at most {MAX_WAYPOINTS} (2 km of path)",
                if waypoints.is_finite() {
                    format!("{waypoints:.0}")
                } else {
                    "infinitely many".to_string()
                },
            ),
            ExecFault::FollowOutside { feature, outside } => format!(
                "`follow` at step {step} leaves the workspace along `{feature}`: {}",
                outside.words()
            ),
            ExecFault::CallEval { call, fault } => {
                format!("`{call}` at step {step}: {}", fault.message())
            }
            ExecFault::DeclaredPrecondition { call, pre } => {
                format!("`{call}` at step {step} needs `{pre}`, which does not hold")
            }
            ExecFault::OutsideFragment { primitive, reason } => format!(
                "an effect of primitive `{primitive}` is outside what grasp models: {reason}"
            ),
            ExecFault::Effect { call, fault } => match fault {
                EffectFault::When(fault) => format!("`{call}`: {}", fault.message()),
                EffectFault::NotAnObject { name } => {
                    format!("`{call}`: `{name}` is not an object")
                }
                EffectFault::NotARelation { name } => {
                    format!("`{call}`: `{name}` is not a relation")
                }
            },
            ExecFault::PutHeld { call, object } => {
                format!("`{call}` at step {step} moves `{object}`, which the gripper holds")
            }
            ExecFault::TargetUnknownRelation { relation } => {
                format!("`getpos` at step {step} uses unknown relation `{relation}`")
            }
            ExecFault::NoTarget { relation } => format!(
                "`getpos` at step {step} needs the `target:` of relation `{relation}`, which declares none"
            ),
            ExecFault::TargetNotPoint { relation } => format!(
                "`getpos` at step {step}: the `target:` of relation `{relation}` is not a point `(x, y, z)`"
            ),
            ExecFault::TargetNeedsHeld { relation, subject } => format!(
                "`getpos` at step {step}: the `target:` of relation `{relation}` depends on the held object `{subject}`, and the gripper holds nothing"
            ),
            ExecFault::TargetEval {
                relation,
                object,
                fault,
            } => format!(
                "`getpos` at step {step} cannot compute the target of `{relation}` from `{object}`: {}",
                fault.message()
            ),
            ExecFault::NoEndEffector { primitive } => format!(
                "`{primitive}()` at step {step} comes before any `moveto`: the end-effector has no position yet"
            ),
            ExecFault::HandFull { held } => {
                format!("`pick()` at step {step} needs an empty hand, but it holds `{held}`")
            }
            ExecFault::HandNotEmpty { primitive, held } => format!(
                "`{primitive}()` at step {step} needs an empty hand, but it holds `{held}`"
            ),
            ExecFault::NothingToPick { at } => format!(
                "`pick()` at step {step} finds nothing under the end-effector at {}",
                xy(*at)
            ),
            ExecFault::NotGraspable { object } => {
                format!("`pick()` at step {step} reaches `{object}`, which is not `graspable`")
            }
            ExecFault::Enclosed { object, container } => format!(
                "`pick()` at step {step} cannot reach `{object}`: it is inside `{container}`, which is closed"
            ),
            ExecFault::HandEmpty => {
                format!("`place()` at step {step} has nothing to place: the hand is empty")
            }
            ExecFault::ClosedContainer { object, container } => format!(
                "`place()` at step {step} puts `{object}` into `{container}`, which is closed"
            ),
            ExecFault::CannotCarry { object, support } => format!(
                "`place()` at step {step} puts `{object}` on `{support}`, which cannot carry it (it is not `stackable`)"
            ),
            ExecFault::NothingToOpen { primitive, at } => format!(
                "`{primitive}()` at step {step} finds nothing openable under the end-effector at {}",
                xy(*at)
            ),
            ExecFault::AlreadyOpen { object } => {
                format!("`open()` at step {step} finds `{object}` already open")
            }
            ExecFault::AlreadyClosed { object } => {
                format!("`close()` at step {step} finds `{object}` already closed")
            }
        }
    }
}

/// A point's x and y, as the messages show the end-effector.
fn xy(p: [f64; 3]) -> String {
    format!("({:.2}, {:.2})", p[0], p[1])
}

/// A point, as the messages show a waypoint.
fn xyz(p: [f64; 3]) -> String {
    format!("({:.4}, {:.4}, {:.4})", p[0], p[1], p[2])
}

/// A relation between two objects, by name.
#[derive(Debug, Clone, PartialEq)]
pub struct Relation {
    /// The relation, as the plan names it.
    pub relation: String,
    /// Its subject.
    pub object: String,
    /// Its reference.
    pub reference: String,
}

impl Relation {
    /// `on_top_of(red cube, blue box)`.
    fn words(&self) -> String {
        format!("{}({}, {})", self.relation, self.object, self.reference)
    }
}

/// What a plan step's code left otherwise than the step says
/// ([`super::PlanDeviation`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Deviation {
    /// After a `pick`, the hand does not hold the object.
    NotHolding {
        /// The object.
        object: String,
    },
    /// After a `place`, the hand still holds the object.
    StillHolding {
        /// The object.
        object: String,
    },
    /// The relation the step puts an object in does not hold.
    NotInRelation(Relation),
    /// The relation the step puts an object in cannot be evaluated.
    Unevaluable {
        /// The relation.
        fact: Relation,
        /// Why.
        fault: EvalFault,
    },
    /// After an `open` or `close`, the object is in the other state.
    Left {
        /// The object.
        object: String,
        /// Whether it is closed.
        closed: bool,
    },
    /// A fact a declared action's effects set (or leave) is otherwise.
    Fact {
        /// The fact's predicate (`wiped`).
        predicate: String,
        /// Its objects' names (`table`).
        objects: Vec<String>,
        /// Whether it holds after the code.
        holds: bool,
        /// The action.
        action: String,
        /// Whether the action's effects set it (else they leave it).
        set: bool,
    },
    /// An object a declared action leaves open or closed is otherwise.
    Closed {
        /// The object.
        object: String,
        /// Whether it is closed after the code.
        closed: bool,
        /// The action.
        action: String,
    },
    /// The code changed the hand, which the declared action does not.
    Hand {
        /// What the gripper holds after the code.
        holds: Option<String>,
        /// The action.
        action: String,
    },
}

impl Deviation {
    /// The deviation in the user's terms (after `step N: `).
    pub fn message(&self) -> String {
        let state = |closed: bool| if closed { "closed" } else { "open" };
        match self {
            Deviation::NotHolding { object } => {
                format!("after its code the hand does not hold `{object}`")
            }
            Deviation::StillHolding { object } => {
                format!("after its code the hand still holds `{object}`")
            }
            Deviation::NotInRelation(fact) => {
                format!("after its code `{}` does not hold", fact.words())
            }
            Deviation::Unevaluable { fact, fault } => format!(
                "after its code `{}` cannot be evaluated: {}",
                fact.words(),
                fault.message()
            ),
            Deviation::Left { object, closed } => {
                format!("after its code `{object}` is {}", state(*closed))
            }
            Deviation::Fact {
                predicate,
                objects,
                holds,
                action,
                set,
            } => format!(
                "after its code `{}` is {holds}, but `{action}` {} it {}",
                fact_words(predicate, objects),
                if *set { "makes" } else { "leaves" },
                !holds
            ),
            Deviation::Closed {
                object,
                closed,
                action,
            } => format!(
                "after its code `{object}` is {}, but `{action}` leaves it {}",
                state(*closed),
                state(!closed)
            ),
            Deviation::Hand { holds, action } => format!(
                "after its code the gripper holds {}, but `{action}` does not change the hand",
                holds
                    .as_ref()
                    .map_or("nothing".to_string(), |h| format!("`{h}`"))
            ),
        }
    }
}

/// A fact in words: `on(red block, blue block)`.
pub(crate) fn fact_words<S: AsRef<str>>(predicate: &str, objects: &[S]) -> String {
    let names: Vec<&str> = objects.iter().map(AsRef::as_ref).collect();
    format!("{predicate}({})", names.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A declared primitive's precondition, an effect's condition and a
    /// step's relation that cannot be evaluated say why in the evaluator's
    /// own words.
    #[test]
    fn what_cannot_be_evaluated_is_worded_with_the_evaluators_reason() {
        let why = || EvalFault::NoHolds {
            relation: "near".to_string(),
        };
        let reason = "relation `near` has no `holds:`, so it cannot be evaluated";
        let call = ExecFault::CallEval {
            call: "wipe(table)".to_string(),
            fault: why(),
        };
        assert_eq!(
            call.message(3),
            format!("`wipe(table)` at step 3: {reason}")
        );
        let when = ExecFault::Effect {
            call: "wipe(table)".to_string(),
            fault: EffectFault::When(why()),
        };
        assert_eq!(when.message(3), format!("`wipe(table)`: {reason}"));
        let step = Deviation::Unevaluable {
            fact: Relation {
                relation: "near".to_string(),
                object: "red cube".to_string(),
                reference: "blue box".to_string(),
            },
            fault: why(),
        };
        assert_eq!(
            step.message(),
            format!("after its code `near(red cube, blue box)` cannot be evaluated: {reason}")
        );
    }
}
