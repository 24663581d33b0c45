//! `grasp.eval_programs`: `grasp eval programs --format json` for Python.
//!
//! The pairing, the per-task scoring, the means and the JSON are
//! `grasp_runtime::eval`, which the command line prints from too;
//! `python/tests` compares the two outputs on a generated suite.

use crate::work::Failure;
use grasp_runtime::eval::{evaluate, pairs};
use std::path::Path;

fn failed(message: String) -> Failure {
    Failure::Diagnosed {
        kind: "eval",
        message,
        lines: Vec::new(),
    }
}

/// The JSON `grasp eval programs --format json [--compat longvil]` prints.
pub fn eval_programs(pred: &Path, reference: &Path, longvil: bool) -> Result<String, Failure> {
    for p in [pred, reference] {
        if !p.exists() {
            return Err(Failure::Input(crate::load::InputError::NotFound(format!(
                "cannot read `{}`: no such file or directory",
                p.display()
            ))));
        }
    }
    let pairs = pairs(pred, reference).map_err(failed)?;
    if pairs.is_empty() {
        return Err(failed(
            "no prediction could be matched to a reference (by `id` or by file name)".into(),
        ));
    }
    let e = evaluate(&pairs, longvil);
    if !e.errors.is_empty() {
        return Err(failed(e.errors.join("\n")));
    }
    Ok(e.json().to_string())
}
