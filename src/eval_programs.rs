//! `grasp eval programs`: LongVIL's program metrics — EMA (both the
//! LongVIL-compatible and the IR form), FSA and SMS — over one task or a
//! directory of tasks, with per-level rows as in the papers' tables.
//!
//! Pairing: two files are one task. Two directories are walked for `.json`
//! files; a prediction is matched to the reference with the same `id`, else
//! to the reference whose file stem is a component of the prediction's path
//! (LongVIL writes `…/<task>/<task>_clean/<model>/Result.json` for the task
//! `<task>.json`).

use grasp_compiler::diagnostic::render_human;
use grasp_compiler::import::longvil::looks_like_longvil;
use grasp_compiler::import::prediction::{import_prediction_with_task, looks_like_prediction};
use grasp_compiler::syntax::ast::Item;
use grasp_compiler::{InputFormat, Output, Session};
use grasp_runtime::metrics::programs::{level_of, score, ProgramScore};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// One task's result, or why it could not be scored.
struct TaskResult {
    name: String,
    level: String,
    score: ProgramScore,
    /// The first deviating plan step, both versions, for `--explain`.
    deviation: Option<(String, String)>,
    notes: Vec<String>,
}

fn json_files(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            json_files(&p, out)?;
        } else if p.extension().is_some_and(|e| e == "json") {
            out.push(p);
        }
    }
    Ok(())
}

fn field(text: &str, key: &str) -> Option<String> {
    let v: serde_json::Value = serde_json::from_str(text).ok()?;
    match v.get(key)? {
        serde_json::Value::String(s) => Some(s.clone()),
        serde_json::Value::Number(n) => Some(n.to_string()),
        _ => None,
    }
}

/// (prediction, reference) file pairs.
fn pairs(pred: &Path, reference: &Path) -> Result<Vec<(PathBuf, PathBuf)>, String> {
    match (pred.is_dir(), reference.is_dir()) {
        (false, false) => Ok(vec![(pred.to_path_buf(), reference.to_path_buf())]),
        (true, true) => {
            let mut ps = Vec::new();
            let mut rs = Vec::new();
            json_files(pred, &mut ps)
                .map_err(|e| format!("cannot read `{}`: {e}", pred.display()))?;
            json_files(reference, &mut rs)
                .map_err(|e| format!("cannot read `{}`: {e}", reference.display()))?;
            let mut by_id: BTreeMap<String, PathBuf> = BTreeMap::new();
            let mut by_stem: BTreeMap<String, PathBuf> = BTreeMap::new();
            for r in &rs {
                if let Some(id) = std::fs::read_to_string(r)
                    .ok()
                    .and_then(|t| field(&t, "id"))
                {
                    by_id.insert(id, r.clone());
                }
                if let Some(stem) = r.file_stem().and_then(|s| s.to_str()) {
                    by_stem.insert(stem.to_string(), r.clone());
                }
            }
            let mut out = Vec::new();
            for p in ps {
                // Agent logs, keyframe lists and the like are not programs.
                let Ok(text) = std::fs::read_to_string(&p) else {
                    continue;
                };
                if !looks_like_prediction(&text) && !looks_like_longvil(&text) {
                    continue;
                }
                let id = field(&text, "id");
                let found = id.and_then(|i| by_id.get(&i).cloned()).or_else(|| {
                    p.components()
                        .filter_map(|c| c.as_os_str().to_str())
                        .find_map(|c| by_stem.get(c).cloned())
                });
                if let Some(r) = found {
                    out.push((p, r));
                }
            }
            Ok(out)
        }
        _ => Err("`--pred` and `--ref` must both be files or both be directories".into()),
    }
}

/// The code statements in canonical form: what "normalised code lines"
/// means for the LongVIL-compatible EMA.
pub(crate) fn code_lines(out: &Output) -> Vec<String> {
    let mut lines = Vec::new();
    for item in &out.parsed.file.items {
        let Item::Code(code) = item else { continue };
        let only = grasp_compiler::syntax::ast::File {
            items: vec![Item::Code(code.clone())],
        };
        let text = grasp_compiler::fmt::format_file(&only, &[]);
        lines.extend(
            text.lines()
                .map(str::trim)
                .filter(|l| {
                    !l.is_empty() && *l != "}" && !l.starts_with("step ") && !l.starts_with("code")
                })
                .map(str::to_string),
        );
    }
    lines
}

fn describe_step(out: &Output, i: usize) -> String {
    match out.program.plan.get(i) {
        None => "(no step)".into(),
        Some(s) => {
            let args: Vec<String> = s
                .args
                .iter()
                .map(|a| match a {
                    grasp_compiler::ir::Arg::Object(o) => {
                        format!("`{}`", out.program.object_name(*o))
                    }
                    grasp_compiler::ir::Arg::Relation(r) => r.clone(),
                    grasp_compiler::ir::Arg::Feature(f) => {
                        format!("`{}`", out.program.feature_name(*f))
                    }
                })
                .collect();
            format!("{} {}", s.action, args.join(" "))
        }
    }
}

fn score_pair(pred: &Path, reference: &Path) -> Result<TaskResult, String> {
    let read = |p: &Path| {
        std::fs::read_to_string(p).map_err(|e| format!("cannot read `{}`: {e}", p.display()))
    };
    let (ptext, rtext) = (read(pred)?, read(reference)?);
    let mut session = Session::new();
    let rfile = session.add_file(reference.display().to_string(), rtext.clone());
    let pfile = session.add_file(pred.display().to_string(), ptext.clone());
    let r = session.check_parsed(session.parse(rfile, InputFormat::LongVil));
    let parsed = if looks_like_prediction(&ptext) {
        import_prediction_with_task(pfile, &ptext, rfile, &rtext)
    } else if pred.extension().is_some_and(|e| e == "grasp") {
        session.parse(pfile, InputFormat::Grasp)
    } else {
        session.parse(pfile, InputFormat::LongVil)
    };
    let p = session.check_parsed(parsed);
    let mut notes = Vec::new();
    if r.has_errors() {
        return Err(format!(
            "the reference `{}` does not check:\n{}",
            reference.display(),
            render_human(&session.sources, &r.diagnostics, false, 100)
        ));
    }
    if p.has_errors() {
        notes.push(format!(
            "the prediction has errors; its program is scored as far as it was understood:\n{}",
            render_human(&session.sources, &p.diagnostics, false, 100)
        ));
    }
    let s = score(&p.program, &code_lines(&p), &r.program, &code_lines(&r));
    let level =
        field(&rtext, "level").unwrap_or_else(|| level_of(r.program.plan.len()).to_string());
    let deviation = s
        .first_deviation
        .map(|i| (describe_step(&p, i), describe_step(&r, i)));
    Ok(TaskResult {
        name: field(&rtext, "id").unwrap_or_else(|| reference.display().to_string()),
        level,
        score: s,
        deviation,
        notes,
    })
}

#[derive(Default)]
struct Row {
    n: usize,
    ema: f64,
    ema_ir: f64,
    fsa: f64,
    fsa_n: usize,
    sms: f64,
}

impl Row {
    fn add(&mut self, s: &ProgramScore) {
        self.n += 1;
        self.ema += f64::from(u8::from(s.ema));
        self.ema_ir += f64::from(u8::from(s.ema_ir));
        if let Some(f) = s.fsa {
            self.fsa_n += 1;
            self.fsa += f64::from(u8::from(f));
        }
        self.sms += s.sms;
    }

    fn mean(&self, v: f64, n: usize) -> Option<f64> {
        (n > 0).then(|| ((v / n as f64) * 1000.0).round() / 1000.0)
    }

    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "n": self.n,
            "ema": self.mean(self.ema, self.n),
            "ema_ir": self.mean(self.ema_ir, self.n),
            "fsa": self.mean(self.fsa, self.fsa_n),
            "sms": self.mean(self.sms, self.n),
        })
    }
}

pub fn run(pred: &Path, reference: &Path, json: bool, explain: bool) -> ExitCode {
    for p in [pred, reference] {
        if !p.exists() {
            errln!(
                "error: cannot read `{}`: no such file or directory",
                p.display()
            );
            return ExitCode::from(2);
        }
    }
    let pairs = match pairs(pred, reference) {
        Ok(p) if p.is_empty() => {
            errln!(
                "error: no prediction could be matched to a reference (by `id` or by file name)"
            );
            return ExitCode::from(1);
        }
        Ok(p) => p,
        Err(e) => {
            errln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut total = Row::default();
    let mut levels: BTreeMap<String, Row> = BTreeMap::new();
    let mut failed = false;
    let mut results = Vec::new();
    for (p, r) in &pairs {
        match score_pair(p, r) {
            Ok(t) => {
                total.add(&t.score);
                levels.entry(t.level.clone()).or_default().add(&t.score);
                results.push(t);
            }
            Err(e) => {
                errln!("error: {e}");
                failed = true;
            }
        }
    }
    if json {
        let mut v = total.json();
        if let Some(m) = v.as_object_mut() {
            let lv: serde_json::Map<String, serde_json::Value> =
                levels.iter().map(|(k, r)| (k.clone(), r.json())).collect();
            m.insert("levels".into(), serde_json::Value::Object(lv));
        }
        outln!("{v}");
    } else {
        outln!(
            "{:<8} {:>5} {:>7} {:>7} {:>7} {:>7}",
            "level",
            "n",
            "EMA",
            "EMA-IR",
            "FSA",
            "SMS"
        );
        let fmt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
        for (k, r) in levels
            .iter()
            .map(|(k, r)| (k.as_str(), r))
            .chain([("total", &total)])
        {
            outln!(
                "{:<8} {:>5} {:>7} {:>7} {:>7} {:>7}",
                k,
                r.n,
                fmt(r.mean(r.ema, r.n)),
                fmt(r.mean(r.ema_ir, r.n)),
                fmt(r.mean(r.fsa, r.fsa_n)),
                fmt(r.mean(r.sms, r.n))
            );
        }
        outln!("EMA: code lines equal (canonical form); EMA-IR: core IR equal; FSA: final states equal in the symbolic executor; SMS: matching prefix of plan steps / reference length");
    }
    if explain {
        for t in &results {
            errln!("{} (level {}):", t.name, t.level);
            match &t.deviation {
                None => errln!("  the plans agree on all {} steps", t.score.ref_steps),
                Some((pv, rv)) => {
                    let i = t.score.first_deviation.unwrap_or(0);
                    errln!(
                        "  first deviation at step {}:\n    predicted: {pv}\n    reference: {rv}",
                        i + 1
                    );
                }
            }
            match (&t.score.fsa, &t.score.fsa_reason) {
                (Some(true), _) => errln!("  final states agree"),
                (_, Some(why)) => errln!("  final states: {why}"),
                _ => {}
            }
            for n in &t.notes {
                errln!("  {n}");
            }
        }
    }
    if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}
