//! Plan verification: preconditions (E03xx), spatial consistency (E04xx),
//! plan–code consistency (E05xx) and robustness (W05xx), proved for every
//! configuration of the scene.
//!
//! The world is symbolic: each object's initial centre is `(x_o, y_o,
//! size_z/2)` with `x_o`, `y_o` unknowns (objects start on the table). Two
//! executions run over it:
//! - the *ideal* one gives the plan's own meaning: `pick o` holds `o`,
//!   `place o r ref` releases `o` over `r`'s target of `ref` (landing on the
//!   highest surface there), `open`/`close` flip the state, any other
//!   action applies its declared effects (`ir::effects`; the world keeps the
//!   facts of state predicates beside the objects);
//! - the *code* of each step runs from the ideal state before that step,
//!   with the primitives' semantics (`pick()` grasps the topmost object under
//!   the end-effector, `place()` releases onto the highest surface or into a
//!   container, a declared primitive fails where its `pre:` is false and
//!   applies its `effect:`), so an error in one step does not cascade into
//!   the next. A declared action's code must leave exactly the plan's state
//!   (E0505).
//!
//! The assumptions are only those the plan makes: objects do not overlap at
//! the start (and lie in the workspace, if one is declared), and the target
//! of each placement is free. Every property is a query that is unsat
//! exactly when it holds; a model is a counterexample configuration, which
//! the file's own scene (when it gives positions) then confirms or not:
//! wrong in the scene is an error, right in the scene but wrong elsewhere is
//! the robustness warning W0501.
//!
//! The same primitive semantics is implemented concretely by the runtime's
//! symbolic executor; tests replay every counterexample there.
#![expect(
    clippy::indexing_slicing,
    reason = "object indices are `ir::ObjectId`s, which index `Program::objects` (the IR's invariant), and every per-object vector here has one entry per object"
)]

use crate::fast;
use crate::solver::{solve_all, solve_verdicts, Outcome, Query, SolverOptions, Tracked, Verdict};
use crate::term::{self as t, Assignment, Evaluator, Exact, Rat, B, R};
use grasp_compiler::diagnostic::Diagnostic;
use grasp_compiler::ir::arm;
use grasp_compiler::ir::effects::{
    self, show, Clause, Effect, BUILTIN_ACTIONS, BUILTIN_PRIMITIVES,
};
use grasp_compiler::ir::{Arg, CallArg, FeatureId, Op, PlanStep, Program};
use grasp_compiler::resolve::ActionSpace;
use grasp_compiler::source::Span;
use grasp_compiler::syntax::ast::{BinOp, Expr, Quantifier, UnOp};
use std::collections::BTreeMap;

/// Where objects may stand when the scene declares no workspace: the 2 m ×
/// 2 m square around the robot's base (beyond any arm's reach), so that
/// counterexamples stay on a table.
const DEFAULT_REACH: ([f64; 3], [f64; 3]) = ([-1.0, -1.0, 0.0], [1.0, 1.0, 2.0]);
/// How far above its centre height an object may be given and still stand
/// on the table, metres.
const TABLE_SLACK: f64 = 0.01;
/// How much room an interior leaves for a fit; matches the stdlib `into`.
const FIT_SLACK: f64 = 0.005;
/// How far (in x and in y, metres) the code may release an object from where
/// the plan's step puts it: the FSA tolerance of `grasp eval programs`.
pub const PLACE_TOLERANCE: f64 = 0.01;
/// Size limits of the verifier (see `verify_plan`).
pub const MAX_STEPS: usize = 200;
/// The most objects a program may declare for the plan to be verified.
pub const MAX_OBJECTS: usize = 40;
/// Depth limit for defined predicates that mention each other.
const MAX_DEPTH: usize = 32;

mod assume;
pub mod findings;
mod queries;
mod report;
mod scene;
mod steps;
mod world;

use assume::*;
use findings::{
    CallMismatch, CodeDifference, Configuration, DeclaredMiss, Disturbance, GraspDistance, Landed,
    ObjectAt, Occupant, Placement, PlacementMiss, Planned, PointAt, Reach, SceneFinding, StepAt,
    StepFinding, Unverified,
};
use queries::*;
use report::*;
pub(crate) use scene::SceneStates;
use scene::*;
use steps::{is_declared, targets};
use world::*;

/// The verifier's findings for one program.
#[derive(Debug, Clone, Default)]
pub struct PlanReport {
    /// The verifier's findings: each property that fails, in the file's own scene (an
    /// error) or only in another configuration (a warning), and U0001 for what it could
    /// not verify.
    pub diagnostics: Vec<Diagnostic>,
    /// How many queries were decided, by z3 or without it (the fast paths).
    pub queries: usize,
    /// Each query as SMT-LIB (with `--dump-smt`).
    pub smt2: Vec<(String, String)>,
    /// The time z3 took on the queries it was given, summed.
    pub solver_time: std::time::Duration,
}

/// Each object's centre in `model`, in declaration order.
fn configuration(p: &Program, model: &Assignment) -> Configuration {
    let at = |axis: &str, name: &str| {
        model
            .reals
            .get(&format!("{axis}:{name}"))
            .copied()
            .unwrap_or(0.0)
    };
    Configuration(
        p.objects
            .iter()
            .map(|o| {
                (
                    o.name.clone(),
                    [at("x", &o.name), at("y", &o.name), o.size[2] / 2.0],
                )
            })
            .collect(),
    )
}

/// The file's own scene as an assignment, when every object has a position.
fn scene_assignment(p: &Program) -> Option<Assignment> {
    let mut a = Assignment::default();
    for o in &p.objects {
        let at = o.at?;
        for (axis, v) in [("x", at[0]), ("y", at[1])] {
            let name = format!("{axis}:{}", o.name);
            if let Some(r) = Rat::from_f64(v) {
                a.exact.insert(name.clone(), r);
            }
            a.reals.insert(name, v);
        }
    }
    Some(a)
}

/// A term's value in a concrete configuration: exactly, in rationals (the
/// scene's decimals are exact, and LongVIL's grid puts objects exactly on
/// relation boundaries), or in floats where the rationals overflow.
fn holds_at(a: &Assignment, term: &B) -> bool {
    fast::SceneEval::new(a).holds(term)
}

enum Pending {
    /// `index` counts the action's `pre:` formulas, then the relation's
    /// `requires:` (see [`preconditions`]).
    Pre {
        step: usize,
        index: usize,
        formula: String,
        pre: B,
    },
    Code {
        step: usize,
        effect: B,
        run_failures: Vec<Failure>,
        code_world: World,
    },
}

/// Verify the plan, the code against it, and the scene: the scene's own
/// checks, then a walk over the plan's steps (see [`Walk`]) that gathers
/// the assumptions and the queries, then the queries decided (`queries`),
/// then what the file's own scene shows of the targets (`scene`).
pub fn verify_plan(p: &Program, opts: SolverOptions) -> PlanReport {
    let mut report = PlanReport::default();
    let mut ctx = Ctx::new(p);
    // The scene is checked on its own too, plan or no plan.
    report
        .diagnostics
        .extend(scene_checks(&ctx).into_iter().map(SceneFinding::diagnostic));
    if p.plan.is_empty() {
        return report;
    }
    report
        .diagnostics
        .extend(feature_checks(p).into_iter().map(SceneFinding::diagnostic));
    if p.objects.is_empty() {
        return report;
    }
    if let Some(d) = too_large(p) {
        report.diagnostics.push(d);
        return report;
    }
    let init = ctx.initial();
    let base = base_assumptions(&ctx, &init);
    let scene = scene_assignment(p);
    // The file's scene, evaluated once for the whole plan.
    let mut scene_ev = scene.as_ref().map(fast::SceneEval::new);
    let base_in_scene = scene_ev
        .as_mut()
        .map(|ev| base.iter().all(|a| ev.holds(&a.term)));
    // From here every formula is asked under the base: a footprint test
    // between two objects that have not moved is decided by their starting
    // apart, as built. Not when the file's scene breaks the base (its
    // overlaps are E0402): it is a configuration the findings are shown in.
    if fast::enabled() && !opts.dump_smt && base_in_scene != Some(false) {
        ctx.assume_apart(&init);
    }
    let mut walk = Walk {
        ctx: &ctx,
        p,
        opts,
        base,
        code_by_step: p.code.iter().map(|c| (c.number, c)).collect(),
        scene: scene.as_ref(),
        scene_ev,
        // Verdicts the file's own scene decides (see `fast`); never with
        // `--dump-smt`, whose files are every query.
        use_fast: fast::enabled() && !opts.dump_smt,
        scene_meets_all: base_in_scene == Some(true),
        states: vec![init.clone()],
        free: Vec::new(),
        free_spans: BTreeMap::new(),
        queries: Vec::new(),
        pending: Vec::new(),
        static_diags: Vec::new(),
        landings_by_step: Vec::new(),
        never_free: Vec::new(),
        conflict_steps: Vec::new(),
    };
    if walk.steps(init, &mut report).is_ok() && walk.decide(&mut report).is_ok() {
        report.diagnostics.append(&mut walk.static_diags);
        walk.occupied_in_scene(&mut report);
    }
    report
}

/// What the walk over the plan's steps gathers and the later phases read:
/// the assumptions, the queries with what each is about, the ideal states,
/// and what is reported without a solver.
struct Walk<'a, 'p> {
    ctx: &'a Ctx<'p>,
    p: &'p Program,
    opts: SolverOptions,
    /// Objects start apart and in the workspace.
    base: Vec<Tracked>,
    code_by_step: BTreeMap<u32, &'p grasp_compiler::ir::CodeStep>,
    /// The file's own scene, when every object has a position.
    scene: Option<&'a Assignment>,
    scene_ev: Option<fast::SceneEval<'a>>,
    use_fast: bool,
    /// Whether the file's scene meets every assumption so far: then it
    /// witnesses that they are consistent, and no solver is needed for that.
    scene_meets_all: bool,
    /// The ideal state before each step, and after the last.
    states: Vec<World>,
    /// The targets assumed free so far, with the spans their labels name.
    free: Vec<Tracked>,
    free_spans: BTreeMap<String, (Span, String)>,
    queries: Vec<Query>,
    /// What each query is about, one per query.
    pending: Vec<Pending>,
    /// Findings that need no solver, reported after the queries'.
    static_diags: Vec<Diagnostic>,
    landings_by_step: Vec<(usize, Landings)>,
    /// Steps whose target is never free.
    never_free: Vec<usize>,
    /// Steps that can never succeed (E0401): their code's failures say the
    /// same again, so they are not reported.
    conflict_steps: Vec<usize>,
}

/// The verification stops where it is: the budget is spent (said in the
/// report), so nothing after this point is reported as verified.
struct Stopped;

/// U0001 when the plan is beyond the verifier's size limits. The queries
/// grow with steps × objects²; far beyond any benchmark task
/// (LongVILBench: at most 18 steps and 14 objects) they would take minutes
/// and gigabytes. Say so instead of trying.
fn too_large(p: &Program) -> Option<Diagnostic> {
    if p.plan.len() <= MAX_STEPS && p.objects.len() <= MAX_OBJECTS {
        return None;
    }
    let finding = Unverified::TooLarge {
        first: p.plan.first().map_or(Span::default(), |s| s.span),
        size: (p.plan.len(), p.objects.len()),
        limits: (MAX_STEPS, MAX_OBJECTS),
    };
    Some(finding.diagnostic())
}

/// U0001 for a step whose formulas cannot be built (`why`).
fn not_verifiable(step: &PlanStep, why: String) -> Unverified {
    Unverified::Step {
        step: StepAt::of(step),
        why,
        labelled: false,
    }
}

/// Say that `diags` are about plan step `number`, where they do not say
/// already.
fn tag_step(diags: &mut [Diagnostic], number: u32) {
    for d in diags.iter_mut().filter(|d| d.step.is_none()) {
        d.step = Some(number);
    }
}

/// U0001 for what the file's verification budget left unverified, from
/// plan step `number` on.
fn budget_spent(p: &Program, span: Span, number: u32, opts: SolverOptions) -> Diagnostic {
    Unverified::BudgetSpent {
        at: span,
        from: number,
        reason: opts.spent_reason(),
        size: (p.plan.len(), p.objects.len()),
    }
    .diagnostic()
}
