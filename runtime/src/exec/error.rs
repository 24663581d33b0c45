//! Runtime errors of the executor.

use super::findings::ExecFault;
use super::trace::{StepTrace, Trace};
use grasp_compiler::source::Span;
use std::fmt;

/// What went wrong, for callers that branch on it ([`ExecError::kind`]; the
/// fault itself, [`ExecFault`], carries the names and positions).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// An object has no `at` in the scene.
    MissingPosition,
    /// `pick`, `place`, `open` or `close` before any `moveto`.
    NoEndEffector,
    /// `moveto`, or a waypoint of `follow`, outside the scene's `workspace`.
    OutsideWorkspace,
    /// `pick` with something in the hand.
    HandFull,
    /// `place` with nothing in the hand.
    HandEmpty,
    /// `open`, `close` or `follow` with something in the hand.
    HandNotEmpty,
    /// `pick` finds no object under the end-effector.
    NothingToPick,
    /// The topmost object under the end-effector is not `graspable`.
    NotGraspable,
    /// The object to pick is inside a closed container.
    Enclosed,
    /// `place` lands on an object that is not `stackable`.
    CannotCarry,
    /// `place` lands in a closed container.
    ClosedContainer,
    /// `open`/`close` finds no openable object under the end-effector.
    NothingToOpen,
    /// `open` on an open object.
    AlreadyOpen,
    /// `close` on a closed object.
    AlreadyClosed,
    /// `follow` without a feature of the scene.
    NoFeature,
    /// `follow` along a feature so long that it needs more than
    /// [`crate::exec::MAX_WAYPOINTS`] waypoints.
    TooManyWaypoints,
    /// `getpos(o, rel)` where `rel` has no usable `target:`.
    BadTarget,
    /// A position that comes from a primitive the executor cannot compute.
    UnknownPosition,
    /// A precondition (`pre:`) of a primitive with declared semantics does
    /// not hold.
    DeclaredPrecondition,
    /// A declared effect is outside the fragment grasp models
    /// (`grasp explain U0001`).
    OutsideFragment,
    /// A formula cannot be evaluated (an unbound name, a predicate without a
    /// definition, recursion deeper than 64, a division by zero, ...).
    Eval,
}

/// A runtime error: the code step (0 outside any step), the span of the
/// operation (or of the object, or of the formula evaluated outside a
/// step) and what went wrong, as data.
#[derive(Debug, Clone, PartialEq)]
pub struct ExecError {
    /// The code step (0 outside any step).
    pub step: u32,
    /// The operation, the object, or the formula evaluated outside a step.
    pub span: Span,
    /// What went wrong.
    pub fault: ExecFault,
}

impl ExecError {
    /// What went wrong, for callers that branch on it.
    pub fn kind(&self) -> ErrorKind {
        self.fault.kind()
    }

    /// What went wrong, in the user's terms.
    pub fn message(&self) -> String {
        self.fault.message(self.step)
    }

    /// As the finding `grasp run` reports (and the Python package): a
    /// primitive that fails, at its step.
    pub fn diagnostic(&self) -> grasp_compiler::diagnostic::Diagnostic {
        grasp_compiler::diagnostic::Diagnostic::new(
            grasp_compiler::codes::Code::PrimitiveFails,
            self.span,
            self.message(),
        )
        .with_label(format!("fails at step {}", self.step))
    }
}

impl fmt::Display for ExecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message())
    }
}

impl std::error::Error for ExecError {}

/// A run that stopped: the steps that completed, what the failing step did
/// before the error, and the error.
#[derive(Debug, Clone, PartialEq)]
pub struct ExecFailure {
    /// The completed steps; `final_world` is the world when the error
    /// happened (a failing operation changes nothing).
    pub trace: Trace,
    /// The operations of the failing step that ran before the error, with
    /// the world at the error. `None` when the run failed before any step
    /// (an object without a position).
    pub failed_step: Option<StepTrace>,
    /// The error that stopped the run.
    pub error: ExecError,
}

impl fmt::Display for ExecFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.error.message())
    }
}

impl std::error::Error for ExecFailure {}
