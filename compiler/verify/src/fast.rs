//! Fast paths of the verifier: verdicts decided without a solver call, each
//! one a verdict the solver would give too.
//!
//! - A query whose assertions all hold, exactly, in the file's own scene,
//!   while the scene also meets every assumption (the base and the query's
//!   tracked assertions), is satisfiable: the scene is the model. The plan
//!   verifier then shows that scene anyway ("it fails in this scene"), so no
//!   solver model is needed.
//! - The properties the scene does not refute are asked in one query; when
//!   that one is unsatisfiable each of them holds, which is what asking them
//!   one by one would say. When it is not, the full per-property path runs,
//!   unchanged.
//! - Every query is asked under the base assumption that the objects start
//!   apart, so a footprint test between two objects that have not moved
//!   (`|dx| < w and |dy| < h` no wider than their apart bound) is false in
//!   every model: `verify::plan` builds it as `false` (not when the file's
//!   scene breaks the base: its findings are shown in that scene). The
//!   formulas of a task of 40 objects shrink from quadratic in the objects
//!   to about linear. A model of the smaller formula is a model of the
//!   full one, but the solver may pick another: a counterexample can
//!   differ from the full path's (the same finding, in another
//!   configuration).
//! - The combined query of every property is simplified under its own
//!   assumptions ([`crate::term::Facts`]): what the base and the targets
//!   assumed free decide (two objects start apart, nothing stands at a
//!   target) is replaced by its value. Terms are shared by structure and
//!   sums cancel as they are built (`term`), so the code of a canonical
//!   step computes the very terms of the plan's own step, and what it could
//!   do wrong in another configuration (land on an object at the target)
//!   is what the assumptions exclude: the query is `false` as it stands,
//!   or in every case of the targets' freedom and of the if-then-elses
//!   left in it, and no solver is asked. A case whose facts contradict
//!   each other (a stacked height taken as at least one block that the
//!   case's other facts make 0) has no model and is closed as soon as it
//!   is taken, and a comparison of constant heights (`max` of 0.054 and 0
//!   is at most 0.054) folds whichever way each if-then-else goes. None of
//!   the 900 correct tasks of `bench-suite generate --seed 1` to `--seed 6`
//!   is left to z3.
//!   Otherwise the solver gets the simplified query, which has the same
//!   models under the same assumptions.
//!
//! Exact means in rationals ([`Exact`]): a value that is not a small
//! rational, or a variable the scene does not give, decides nothing and the
//! solver is asked as before.
//!
//! The switch: [`enabled`] is on unless turned off process-wide
//! ([`set_enabled`], the command line's `GRASP_NO_FAST_PATHS=1`) or for the
//! current thread ([`scoped`], for the tests that compare both paths). With
//! `--dump-smt` every query goes to the solver, so that the dump holds them
//! all.

use crate::solver::Tracked;
use crate::term::{Assignment, Evaluator, Exact, B};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};

static ENABLED: AtomicBool = AtomicBool::new(true);

thread_local! {
    static LOCAL: Cell<Option<bool>> = const { Cell::new(None) };
}

/// Whether the fast paths are on for this thread.
pub fn enabled() -> bool {
    LOCAL
        .with(Cell::get)
        .unwrap_or_else(|| ENABLED.load(Ordering::Relaxed))
}

/// Turn the fast paths on or off for the whole process (threads without a
/// [`scoped`] setting of their own).
pub fn set_enabled(on: bool) {
    ENABLED.store(on, Ordering::Relaxed);
}

/// Run `f` with the fast paths on or off on this thread.
pub fn scoped<T>(on: bool, f: impl FnOnce() -> T) -> T {
    let old = LOCAL.with(|l| l.replace(Some(on)));
    let out = f();
    LOCAL.with(|l| l.set(old));
    out
}

/// Exact truth values in one configuration, memoised across terms (and,
/// in `verify_plan`, across the whole plan: the scene does not change, and
/// the memo keeps the terms it has seen alive, so their ids stay theirs).
pub struct SceneEval<'a> {
    ev: Exact<'a>,
}

impl<'a> SceneEval<'a> {
    /// An evaluator in the configuration `scene`, with an empty memo.
    pub fn new(scene: &'a Assignment) -> SceneEval<'a> {
        SceneEval {
            ev: Exact::new(scene),
        }
    }

    /// The term's value in the scene: exactly, or in floats where the
    /// rationals overflow (as `plan::holds_at`).
    pub fn holds(&mut self, t: &B) -> bool {
        self.ev
            .bool(t)
            .unwrap_or_else(|| Evaluator::new(self.ev.assignment, 0.0).bool(t))
    }

    /// `true` only when every term is exactly true in the scene.
    pub fn all_true<'t>(&mut self, terms: impl IntoIterator<Item = &'t B>) -> bool {
        terms.into_iter().all(|t| self.ev.bool(t) == Some(true))
    }

    /// `true` only when the scene is a model of `base`, `tracked` and
    /// `assertions`: then the query they make is satisfiable.
    pub fn witnesses(&mut self, base: &[Tracked], tracked: &[Tracked], assertions: &[B]) -> bool {
        self.all_true(assertions)
            && self.all_true(tracked.iter().map(|t| &t.term))
            && self.all_true(base.iter().map(|t| &t.term))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::term::*;

    #[test]
    fn the_scene_witnesses_only_what_it_satisfies_exactly() {
        let x = real_var("x");
        let mut a = Assignment::default();
        a.exact.insert("x".into(), Rat { num: 1, den: 10 });
        a.reals.insert("x".into(), 0.1);
        let base = vec![Tracked {
            label: "x is positive".into(),
            term: gt(x.clone(), real(0.0)),
        }];
        let mut ev = SceneEval::new(&a);
        // x = 0.1 exactly: x <= 0.1 holds, x < 0.1 does not.
        assert!(ev.witnesses(&base, &[], &[le(x.clone(), real(0.1))]));
        assert!(!ev.witnesses(&base, &[], &[lt(x.clone(), real(0.1))]));
        // A variable the scene does not give decides nothing.
        assert!(!ev.witnesses(&base, &[], &[le(real_var("y"), real(1.0))]));
    }

    #[test]
    fn the_switch_is_per_thread_when_scoped() {
        assert!(scoped(false, || !enabled()));
        assert!(scoped(true, enabled));
    }
}
