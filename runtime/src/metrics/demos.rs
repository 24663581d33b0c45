//! Demonstration metrics of Video2Demo: action accuracy and state recall,
//! with a deterministic matcher instead of an LLM judge.
//!
//! Timesteps are compared by position (the i-th predicted with the i-th
//! reference). Two facts match when they are the same fact as
//! [`grasp_compiler::ir::facts`] defines it (`grasp check --demo` uses the
//! same definition): equal after normalisation (case, spaces, quotes), or
//! equivalent by the vocabulary's axioms (converse relations, synonyms).
//! - **Action accuracy**: the share of reference timesteps with an action
//!   whose predicted action matches.
//! - **State recall**: the share of reference facts (start and end states)
//!   that the predicted timestep states too — recall, not precision, as in
//!   the paper.

use grasp_compiler::ir::facts::{key, show, Equivalences, FactKey};
use grasp_compiler::ir::{Demo, Program};
use std::collections::BTreeSet;

/// The score of one timestep.
#[derive(Debug, Clone, PartialEq)]
pub struct StepMatch {
    /// The reference timestep's number.
    pub number: u32,
    /// `None` when the reference timestep has no action.
    pub action_matches: Option<bool>,
    /// Facts of the reference timestep (its start and end states).
    pub facts: usize,
    /// How many of `facts` the predicted timestep states too.
    pub recalled: usize,
    /// Reference facts the prediction does not state, as written.
    pub missed: Vec<String>,
}

/// The scores of a predicted demonstration against its reference.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoScore {
    /// Timesteps of the reference.
    pub timesteps: usize,
    /// Share of the reference timesteps with an action whose predicted action matches;
    /// `None` when no reference timestep has an action.
    pub action_accuracy: Option<f64>,
    /// Share of the reference facts that the predicted timestep at the same position states
    /// too; `None` when the reference states no fact.
    pub state_recall: Option<f64>,
    /// The score of each reference timestep, in order.
    pub steps: Vec<StepMatch>,
}

/// Score a predicted demonstration against a reference one. `vocabulary`
/// is the program whose axioms declare the equivalences (either side's).
pub fn score_demo(pred: &Demo, reference: &Demo, vocabulary: &Program) -> DemoScore {
    let eq = Equivalences::of(&vocabulary.env);
    let mut steps = Vec::new();
    let (mut actions, mut actions_ok, mut facts, mut recalled) = (0usize, 0usize, 0usize, 0usize);
    for (i, r) in reference.steps.iter().enumerate() {
        let p = pred.steps.get(i);
        let action_matches = r.action.as_ref().map(|ra| {
            let pa = p.and_then(|p| p.action.as_ref());
            pa.is_some_and(|pa| !eq.forms(pa).is_disjoint(&eq.forms(ra)))
        });
        if let Some(ok) = action_matches {
            actions += 1;
            actions_ok += usize::from(ok);
        }
        let stated: BTreeSet<FactKey> = p
            .map(|p| p.start.iter().chain(&p.end).map(key).collect())
            .unwrap_or_default();
        let mut m = StepMatch {
            number: r.number,
            action_matches,
            facts: 0,
            recalled: 0,
            missed: Vec::new(),
        };
        for f in r.start.iter().chain(&r.end) {
            m.facts += 1;
            if eq.forms(f).iter().any(|k| stated.contains(k)) {
                m.recalled += 1;
            } else {
                m.missed.push(show(f));
            }
        }
        facts += m.facts;
        recalled += m.recalled;
        steps.push(m);
    }
    DemoScore {
        timesteps: reference.steps.len(),
        action_accuracy: (actions > 0).then(|| actions_ok as f64 / actions as f64),
        state_recall: (facts > 0).then(|| recalled as f64 / facts as f64),
        steps,
    }
}
