//! `grasp eval demos`: Video2Demo's action accuracy and state recall of a
//! predicted demonstration against a reference, with the deterministic
//! matcher of `grasp_runtime::metrics::demos`.

use grasp_compiler::ir::{Demo, Program};
use grasp_compiler::{InputFormat, Session};
use grasp_runtime::metrics::demos::score_demo;
use grasp_verify::{Compile, CompileOptions};
use std::path::Path;
use std::process::ExitCode;

/// The demonstration of a file, its steps concatenated over all `demo`
/// blocks, and the program (for its vocabulary).
fn load(session: &mut Session, path: &Path) -> Result<(Demo, Program), (u8, String)> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| (2, format!("cannot read `{}`: {e}", path.display())))?;
    let name = path.display().to_string();
    let format = grasp_compiler::import::sniff(&name, &text).unwrap_or(InputFormat::Grasp);
    let file = session.add_file(name.clone(), text);
    let opts = CompileOptions {
        verify: false,
        ..CompileOptions::default()
    };
    let out = session.compile_with(file, format, opts);
    if out.has_errors() {
        let errors = out.diagnostics.iter().filter(|d| d.is_error()).count();
        return Err((
            1,
            format!("`{name}` has {errors} error(s); run `grasp check {name}`"),
        ));
    }
    let mut demos = out.program.demos.clone();
    let Some(mut demo) = demos.first().cloned() else {
        return Err((1, format!("`{name}` holds no demonstration")));
    };
    for d in demos.drain(..).skip(1) {
        demo.steps.extend(d.steps);
    }
    Ok((demo, out.program))
}

pub fn run(pred: &Path, reference: &Path, json: bool, explain: bool) -> ExitCode {
    let mut session = Session::new();
    let loaded =
        load(&mut session, pred).and_then(|p| load(&mut session, reference).map(|r| (p, r)));
    let ((pd, _), (rd, rp)) = match loaded {
        Ok(x) => x,
        Err((code, message)) => {
            errln!("error: {message}");
            return ExitCode::from(code);
        }
    };
    let s = score_demo(&pd, &rd, &rp);
    let round = |x: Option<f64>| x.map(|v| (v * 1000.0).round() / 1000.0);
    if json {
        let per_step: Vec<serde_json::Value> = s
            .steps
            .iter()
            .map(|m| {
                serde_json::json!({
                    "timestep": m.number,
                    "action": m.action_matches,
                    "facts": m.facts,
                    "recalled": m.recalled,
                })
            })
            .collect();
        outln!(
            "{}",
            serde_json::json!({
                "timesteps": s.timesteps,
                "action_accuracy": round(s.action_accuracy),
                "state_recall": round(s.state_recall),
                "per_step": per_step,
            })
        );
    } else {
        let fmt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
        outln!("timesteps        {}", s.timesteps);
        outln!("action accuracy  {}", fmt(s.action_accuracy));
        outln!("state recall     {}", fmt(s.state_recall));
        outln!("(timesteps matched by position; facts by normalised names and the vocabulary's converse relations and synonyms; recall, not precision)");
    }
    if explain {
        for m in &s.steps {
            let action = match m.action_matches {
                Some(true) => "action matches",
                Some(false) => "action differs",
                None => "no reference action",
            };
            errln!(
                "t {}: {action}; {}/{} facts recalled",
                m.number,
                m.recalled,
                m.facts
            );
            for f in &m.missed {
                errln!("    missed: {f}");
            }
        }
    }
    ExitCode::SUCCESS
}
