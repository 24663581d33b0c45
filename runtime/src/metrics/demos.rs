//! Demonstration metrics of Video2Demo: action accuracy and state recall,
//! with a deterministic matcher instead of an LLM judge.
//!
//! Timesteps are compared by position (the i-th predicted with the i-th
//! reference). Two facts match when their predicates and arguments are
//! equal after normalisation (case, spaces, quotes: object names compared as
//! grasp compares them), or when the vocabulary declares them equivalent:
//! an axiom `p(a, b) <-> q(b, a)` makes `p(x, y)` match `q(y, x)` (converse
//! relations), an axiom `p(a) <-> q(a)` makes them synonyms.
//! - **Action accuracy**: the share of reference timesteps with an action
//!   whose predicted action matches.
//! - **State recall**: the share of reference facts (start and end states)
//!   that the predicted timestep states too — recall, not precision, as in
//!   the paper.

use grasp_compiler::ir::{Demo, Fact, Program};
use grasp_compiler::syntax::ast::{name_key, BinOp, Expr};
use std::collections::BTreeSet;

/// A fact in normal form: negation, predicate, arguments.
type Key = (bool, String, Vec<String>);

/// Equivalences declared by the vocabulary's axioms: (p, q, swapped).
fn equivalences(p: &Program) -> Vec<(String, String, bool)> {
    let mut out = Vec::new();
    for a in &p.env.axioms {
        let Expr::Binary {
            op: BinOp::Iff,
            lhs,
            rhs,
            ..
        } = &a.body
        else {
            continue;
        };
        let (
            Expr::Call {
                callee: f,
                args: fa,
                ..
            },
            Expr::Call {
                callee: g,
                args: ga,
                ..
            },
        ) = (&**lhs, &**rhs)
        else {
            continue;
        };
        let names = |args: &[Expr]| -> Option<Vec<String>> {
            args.iter()
                .map(|x| match x {
                    Expr::Var(v) => Some(v.name.clone()),
                    _ => None,
                })
                .collect()
        };
        let (Some(fa), Some(ga)) = (names(fa), names(ga)) else {
            continue;
        };
        if fa == ga {
            out.push((f.name.clone(), g.name.clone(), false));
        } else if fa.len() == 2
            && ga.len() == 2
            && fa.first() == ga.get(1)
            && fa.get(1) == ga.first()
        {
            out.push((f.name.clone(), g.name.clone(), true));
        }
    }
    out
}

fn key(f: &Fact) -> Key {
    (
        f.negated,
        f.predicate.to_lowercase(),
        f.args.iter().map(|a| name_key(&a.to_lowercase())).collect(),
    )
}

/// Every form a fact may be written in, by the declared equivalences.
fn forms(f: &Fact, eq: &[(String, String, bool)]) -> BTreeSet<Key> {
    let k = key(f);
    let mut out = BTreeSet::from([k.clone()]);
    for (p, q, swapped) in eq {
        for (from, to) in [(p, q), (q, p)] {
            if k.1 == *from {
                let mut args = k.2.clone();
                if *swapped {
                    args.reverse();
                }
                out.insert((k.0, to.clone(), args));
            }
        }
    }
    out
}

/// The score of one timestep.
#[derive(Debug, Clone, PartialEq)]
pub struct StepMatch {
    pub number: u32,
    /// `None` when the reference timestep has no action.
    pub action_matches: Option<bool>,
    pub facts: usize,
    pub recalled: usize,
    /// Reference facts the prediction does not state, as written.
    pub missed: Vec<String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct DemoScore {
    pub timesteps: usize,
    pub action_accuracy: Option<f64>,
    pub state_recall: Option<f64>,
    pub steps: Vec<StepMatch>,
}

fn show(f: &Fact) -> String {
    format!(
        "{}{}({})",
        if f.negated { "not " } else { "" },
        f.predicate,
        f.args.join(", ")
    )
}

/// Score a predicted demonstration against a reference one. `vocabulary`
/// is the program whose axioms declare the equivalences (either side's).
pub fn score_demo(pred: &Demo, reference: &Demo, vocabulary: &Program) -> DemoScore {
    let eq = equivalences(vocabulary);
    let mut steps = Vec::new();
    let (mut actions, mut actions_ok, mut facts, mut recalled) = (0usize, 0usize, 0usize, 0usize);
    for (i, r) in reference.steps.iter().enumerate() {
        let p = pred.steps.get(i);
        let action_matches = r.action.as_ref().map(|ra| {
            let pa = p.and_then(|p| p.action.as_ref());
            pa.is_some_and(|pa| !forms(pa, &eq).is_disjoint(&forms(ra, &eq)))
        });
        if let Some(ok) = action_matches {
            actions += 1;
            actions_ok += usize::from(ok);
        }
        let stated: BTreeSet<Key> = p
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
            if forms(f, &eq).iter().any(|k| stated.contains(k)) {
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
