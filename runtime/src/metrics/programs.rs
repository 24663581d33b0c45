//! Program metrics of LongVIL: exact match (EMA), final-state accuracy (FSA)
//! and the step-wise matching score (SMS), computed on checked programs.
//!
//! - **EMA**, LongVIL-compatible: the code lines are equal after
//!   normalisation — each statement printed in grasp's canonical form, so
//!   spacing, quote style, comments and fences do not count, but variable
//!   names do. **EMA (IR)**: the lowered core IR is equal — variable names
//!   and `let` versus nesting do not matter either.
//! - **FSA**: both programs run in the symbolic executor from the
//!   reference's initial positions; the final states agree when the same
//!   objects are held, the open/closed states agree, the stacking and
//!   containment facts (`on_top_of`, `into`) agree and every object ends
//!   within [`FSA_TOLERANCE`] of its reference position. A prediction whose
//!   code fails to run has FSA 0.
//! - **SMS**: the length of the longest common prefix of the plan steps
//!   (action and arguments, objects compared by name) over the reference's
//!   length.

use crate::exec::{facts, run, World};
use grasp_compiler::ir::{Arg, CallArg, Op, PlanStep, Program};

/// How far an object may end from its reference position, in metres.
pub const FSA_TOLERANCE: f64 = 0.01;

/// The scores of one predicted program against its reference.
#[derive(Debug, Clone, PartialEq)]
pub struct ProgramScore {
    /// The normalised code lines are equal (LongVIL-compatible EMA).
    pub ema: bool,
    /// The lowered core IR is equal (EMA (IR)).
    pub ema_ir: bool,
    /// `None` when the reference itself cannot run (no positions, or it
    /// fails): then FSA is undefined for this task.
    pub fsa: Option<bool>,
    /// SMS-steps: the matching prefix of plan steps over the reference's plan length, from
    /// 0 to 1 (1 when both plans are empty).
    pub sms: f64,
    /// Plan steps of the reference.
    pub ref_steps: usize,
    /// Index of the first plan step where the two differ, if they do.
    pub first_deviation: Option<usize>,
    /// Why FSA is 0 or undefined, in words.
    pub fsa_reason: Option<String>,
}

/// A plan step with objects by name, comparable across programs.
fn step_key(p: &Program, s: &PlanStep) -> (String, Vec<String>) {
    let args = s
        .args
        .iter()
        .map(|a| match a {
            Arg::Object(o) => p.object(*o).map(|x| x.key.clone()).unwrap_or_default(),
            Arg::Relation(r) => r.clone(),
            Arg::Feature(f) => p.feature(*f).map(|x| x.key.clone()).unwrap_or_default(),
        })
        .collect();
    (s.action.clone(), args)
}

/// The code as a list of operations with objects by name and registers
/// renumbered in order of definition (the IR already numbers them so).
fn ir_key(p: &Program) -> Vec<String> {
    let name =
        |o: grasp_compiler::ir::ObjectId| p.object(o).map(|x| x.key.clone()).unwrap_or_default();
    p.code
        .iter()
        .flat_map(|c| c.ops.iter())
        .map(|op| match op {
            Op::Getpos {
                dst,
                object,
                relation,
                ..
            } => format!(
                "r{} = getpos({}, {})",
                dst.0,
                name(*object),
                relation.as_deref().unwrap_or("-")
            ),
            Op::Moveto { pos, .. } => format!("moveto(r{})", pos.0),
            Op::Call {
                primitive, args, ..
            } => {
                let a: Vec<String> = args
                    .iter()
                    .map(|a| match a {
                        CallArg::Object(o) => name(*o),
                        CallArg::Relation(r) => r.clone(),
                        CallArg::Pos(r) => format!("r{}", r.0),
                        CallArg::Feature(f) => {
                            p.feature(*f).map(|x| x.key.clone()).unwrap_or_default()
                        }
                        CallArg::Number(n) => format!("{n}"),
                    })
                    .collect();
                format!("{primitive}({})", a.join(", "))
            }
        })
        .collect()
}

/// Positions from the reference's scene, by object name, for the
/// prediction (which may have been imported without positions).
fn with_reference_positions(pred: &Program, reference: &Program) -> Program {
    let mut p = pred.clone();
    for o in &mut p.objects {
        if let Some(r) = reference.objects.iter().find(|r| r.key == o.key) {
            o.at = r.at;
            o.closed = r.closed;
        }
    }
    p
}

fn stack_facts(p: &Program, w: &World) -> Vec<String> {
    facts(p, w)
        .into_iter()
        .filter(|f| {
            f.starts_with("on_top_of(")
                || f.starts_with("into(")
                || f.starts_with("holding(")
                || f.starts_with("closed(")
        })
        .collect()
}

/// Compare final states; `Err` says how they differ.
fn same_final_state(
    pred: &Program,
    pw: &World,
    reference: &Program,
    rw: &World,
) -> Result<(), String> {
    let pf = stack_facts(pred, pw);
    let rf = stack_facts(reference, rw);
    if pf != rf {
        let missing: Vec<&String> = rf.iter().filter(|f| !pf.contains(f)).collect();
        let extra: Vec<&String> = pf.iter().filter(|f| !rf.contains(f)).collect();
        return Err(format!(
            "facts differ: missing {missing:?}, extra {extra:?}"
        ));
    }
    for (ro, rs) in reference.objects.iter().zip(&rw.objects) {
        let Some((i, _)) = pred
            .objects
            .iter()
            .enumerate()
            .find(|(_, o)| o.key == ro.key)
        else {
            return Err(format!("`{}` is not in the prediction", ro.name));
        };
        let Some(ps) = pw.objects.get(i) else {
            continue;
        };
        let d = (0..3)
            .map(|k| {
                (ps.position.get(k).copied().unwrap_or(0.0)
                    - rs.position.get(k).copied().unwrap_or(0.0))
                .powi(2)
            })
            .sum::<f64>()
            .sqrt();
        if d > FSA_TOLERANCE {
            return Err(format!(
                "`{}` ends {d:.3} m from its reference position",
                ro.name
            ));
        }
    }
    Ok(())
}

/// Score a prediction against its reference. `pred_lines` and `ref_lines`
/// are the programs' code statements in canonical form (see the module
/// doc), in order.
pub fn score(
    pred: &Program,
    pred_lines: &[String],
    reference: &Program,
    ref_lines: &[String],
) -> ProgramScore {
    let ps: Vec<_> = pred.plan.iter().map(|s| step_key(pred, s)).collect();
    let rs: Vec<_> = reference
        .plan
        .iter()
        .map(|s| step_key(reference, s))
        .collect();
    let prefix = ps.iter().zip(&rs).take_while(|(a, b)| a == b).count();
    let first_deviation = (prefix < ps.len().max(rs.len())).then_some(prefix);
    let sms = if rs.is_empty() {
        if ps.is_empty() {
            1.0
        } else {
            0.0
        }
    } else {
        prefix as f64 / rs.len() as f64
    };
    let ema = pred_lines == ref_lines;
    let ema_ir = ir_key(pred) == ir_key(reference);
    let (fsa, fsa_reason) = match run(reference) {
        Err(f) => (
            None,
            Some(format!("the reference does not run: {}", f.error.message())),
        ),
        Ok(rt) => {
            let p = with_reference_positions(pred, reference);
            match run(&p) {
                Err(f) => (
                    Some(false),
                    Some(format!(
                        "the prediction does not run: {}",
                        f.error.message()
                    )),
                ),
                Ok(pt) => match same_final_state(&p, &pt.final_world, reference, &rt.final_world) {
                    Ok(()) => (Some(true), None),
                    Err(why) => (Some(false), Some(why)),
                },
            }
        }
    };
    ProgramScore {
        ema,
        ema_ir,
        fsa,
        sms,
        ref_steps: rs.len(),
        first_deviation,
        fsa_reason,
    }
}

/// LongVIL's level bands by the number of reference actions: 1–4, 5–8,
/// 9–18 (and more).
pub fn level_of(actions: usize) -> &'static str {
    match actions {
        0..=4 => "1",
        5..=8 => "2",
        _ => "3",
    }
}
