//! Findings of the plan verifier as data, and the one place they are
//! worded, one module per kind: what the checks of the file's own scene
//! find ([`SceneFinding`]: `scene::scene_checks`, `scene::feature_checks`,
//! E04xx that need no solver, and W0401, a target the file's scene shows
//! taken), what is left unverified ([`Unverified`], U0001), and what the
//! solver's verdicts on a step mean ([`StepFinding`]: E0301, E0401,
//! W0401, E05xx, W0501, W0502). The codes' explanations are in `grasp_compiler::codes`.

use grasp_compiler::source::Span;

mod scene;
mod step;
mod unverified;

pub use scene::{GraspDistance, ObjectAt, PointAt, Reach, SceneFinding, Workspace};
pub use step::*;
pub use unverified::Unverified;

/// A plan step as a finding names it (the plan verifier's findings and
/// the comparison with a demonstration, `spec::SpecFinding`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepAt {
    /// The step's span.
    pub span: Span,
    /// The step's number.
    pub number: u32,
}

impl StepAt {
    /// How a finding names `step`.
    pub fn of(step: &grasp_compiler::ir::PlanStep) -> StepAt {
        StepAt {
            span: step.span,
            number: step.number,
        }
    }
}

/// A configuration of the scene in which a property fails: each object's
/// name and centre, in declaration order — the counterexample a finding
/// carries for replay, and quotes (in x and y) in its help.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Configuration(pub Vec<(String, [f64; 3])>);

impl Configuration {
    /// The configuration in words: "`a` at (x, y), `b` at (x, y)".
    pub fn words(&self) -> String {
        self.0
            .iter()
            .map(|(name, at)| format!("`{name}` at ({:.3}, {:.3})", at[0], at[1]))
            .collect::<Vec<_>>()
            .join(", ")
    }
}
