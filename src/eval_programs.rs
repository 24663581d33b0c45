//! `grasp eval programs`: LongVIL's program metrics — EMA (both the
//! LongVIL-compatible and the IR form), FSA and SMS-steps — over one task or a
//! directory of tasks, with per-level rows as in the papers' tables. With
//! `--compat longvil`, also LongVIL's own figures (`metrics::longvil`, exactly
//! its `evaluate.py`) in a second table, and `--explain` says where and why the
//! two definitions differ.
//!
//! Pairing: two files are one task. Two directories are walked for `.json`
//! files; a prediction is matched to the reference with the same `id`, else
//! to the reference whose file stem is a component of the prediction's path
//! (LongVIL writes `…/<task>/<task>_clean/<model>/Result.json` for the task
//! `<task>.json`).

use grasp_compiler::diagnostic::render_human;
use grasp_compiler::import::longvil::looks_like_longvil;
use grasp_compiler::import::prediction::looks_like_prediction;
use grasp_compiler::syntax::ast::Item;
use grasp_compiler::{InputFormat, Output, Session};
use grasp_runtime::metrics::longvil::{evaluate_pair, LongvilOutcome, LongvilScore};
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

/// LongVIL's verdict on one pair, for the second table and `--explain`.
struct LongvilResult {
    name: String,
    level: String,
    outcome: LongvilOutcome,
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
    // The one door, as `grasp check` reads the file; a file whose name
    // tells nothing is read as JSON (a prediction or a task).
    let format = grasp_compiler::import::sniff(&pred.display().to_string(), &ptext)
        .unwrap_or(InputFormat::LongVil);
    let parsed = session.import(pfile, format, Some(rfile));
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
            "the prediction has errors (FSA 0 when one is an import or name error); EMA and SMS-steps are scored as far as it was understood:\n{}",
            render_human(&session.sources, &p.diagnostics, false, 100)
        ));
    }
    let mut s = score(&p.program, &code_lines(&p), &r.program, &code_lines(&r));
    // A program that does not import or resolve is not the program it was meant to
    // be: running what was understood of it would score a line that is not there.
    let import_error = p
        .diagnostics
        .iter()
        .find(|d| d.is_error() && d.code.stage().is_front_end());
    if let (Some(d), Some(_)) = (import_error, s.fsa) {
        s.fsa = Some(false);
        s.fsa_reason = Some(format!(
            "the prediction does not import or resolve ({}): {}",
            d.code.as_str(),
            d.message
        ));
    }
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
            "sms_steps": self.mean(self.sms, self.n),
        })
    }
}

/// LongVIL's means: over the pairs it scores (its batch mode leaves the rows it
/// raises on out of the average).
#[derive(Default)]
struct LongvilRow {
    n: usize,
    ema: f64,
    sms: f64,
    fsa: f64,
    dropped: usize,
    unreproduced: usize,
}

impl LongvilRow {
    fn add(&mut self, o: &LongvilOutcome) {
        match o {
            LongvilOutcome::Scored(s) => {
                self.n += 1;
                self.ema += f64::from(u8::from(s.ema));
                self.fsa += f64::from(u8::from(s.fsa));
                self.sms += s.sms;
            }
            LongvilOutcome::Dropped { .. } => self.dropped += 1,
            LongvilOutcome::Unreproduced { .. } => self.unreproduced += 1,
        }
    }

    fn mean(&self, v: f64) -> Option<f64> {
        (self.n > 0).then(|| ((v / self.n as f64) * 1000.0).round() / 1000.0)
    }

    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "n": self.n,
            "ema": self.mean(self.ema),
            "sms": self.mean(self.sms),
            "fsa": self.mean(self.fsa),
            "dropped": self.dropped,
            "unreproduced": self.unreproduced,
        })
    }
}

fn longvil_pair(pred: &Path, reference: &Path) -> LongvilResult {
    let (rbytes, pbytes) = (std::fs::read(reference), std::fs::read(pred));
    let rtext = rbytes
        .as_ref()
        .ok()
        .and_then(|b| std::str::from_utf8(b).ok())
        .unwrap_or_default();
    let name = field(rtext, "id").unwrap_or_else(|| reference.display().to_string());
    let level = field(rtext, "level").unwrap_or_else(|| "-".into());
    let outcome = match (&rbytes, &pbytes) {
        (Ok(r), Ok(p)) => evaluate_pair(r, p),
        (Err(e), _) | (_, Err(e)) => LongvilOutcome::Dropped {
            reason: format!("cannot read the file: {e}"),
        },
    };
    LongvilResult {
        name,
        level,
        outcome,
    }
}

fn bit(b: bool) -> u8 {
    u8::from(b)
}

/// The quirks, one of each kind (the names in backticks aside), with a count.
fn summarise(quirks: &[String]) -> String {
    let kind = |q: &str| -> String {
        q.split('`')
            .enumerate()
            .filter(|(i, _)| i % 2 == 0)
            .map(|(_, p)| p)
            .collect()
    };
    let mut seen: Vec<(String, &String, usize)> = Vec::new();
    for q in quirks {
        let k = kind(q);
        match seen.iter_mut().find(|(sk, _, _)| *sk == k) {
            Some(e) => e.2 += 1,
            None => seen.push((k, q, 1)),
        }
    }
    seen.iter()
        .map(|(_, q, n)| {
            if *n > 1 {
                format!("{q} (and {} more like it)", n - 1)
            } else {
                (*q).clone()
            }
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Where LongVIL's figures and grasp's differ on one task, and why, in words.
fn explain_longvil(t: Option<&TaskResult>, lv: &LongvilResult) {
    let s: &LongvilScore = match &lv.outcome {
        LongvilOutcome::Scored(s) => s,
        LongvilOutcome::Dropped { reason } => {
            errln!("  dropped by LongVIL: {reason}");
            return;
        }
        LongvilOutcome::Unreproduced { reason } => {
            errln!("  LongVIL's score not reproduced: {reason}");
            return;
        }
    };
    errln!(
        "  LongVIL: EMA {}, SMS {:.3}, FSA {}",
        bit(s.ema),
        s.sms,
        bit(s.fsa)
    );
    let Some(t) = t else { return };
    if s.ema != t.score.ema {
        let first = s
            .ref_lines
            .iter()
            .zip(&s.pred_lines)
            .find(|(a, b)| a != b)
            .map(|(a, b)| format!("first differing line: `{b}` for `{a}`"))
            .unwrap_or_else(|| {
                format!("{} lines against {}", s.pred_lines.len(), s.ref_lines.len())
            });
        errln!(
            "  LongVIL EMA {}, grasp EMA {}: LongVIL compares its normalised code text (spaces round `=` and getpos commas removed, every other character counts), grasp each statement in canonical form; {first}",
            bit(s.ema),
            bit(t.score.ema)
        );
    }
    if (s.sms - t.score.sms).abs() > 5e-4 {
        errln!(
            "  LongVIL SMS {:.3}, grasp SMS-steps {:.3}: LongVIL counts matching code lines ({} in the reference), grasp matching plan steps ({})",
            s.sms,
            t.score.sms,
            s.ref_lines.len(),
            t.score.ref_steps
        );
    }
    match t.score.fsa {
        Some(g) if g != s.fsa => {
            let why = if s.fsa {
                let grasp_why = t
                    .score
                    .fsa_reason
                    .clone()
                    .unwrap_or_else(|| "the final states differ".into());
                let lv_why = if s.pred_quirks.is_empty() {
                    "on its 0.1 m grid, with no preconditions, the final states come out the same"
                        .to_string()
                } else {
                    summarise(&s.pred_quirks)
                };
                format!("grasp: {grasp_why}; LongVIL: {lv_why}")
            } else {
                let mut w = format!("LongVIL's states differ: {}", s.diffs.join("; "));
                if !s.pred_quirks.is_empty() {
                    w.push_str(&format!(" ({})", summarise(&s.pred_quirks)));
                }
                w.push_str("; grasp compares positions within 1 cm, not grid cells, and its own stacking facts");
                w
            };
            errln!("  LongVIL FSA {}, grasp FSA {}: {why}", bit(s.fsa), bit(g));
        }
        None => errln!(
            "  grasp FSA undefined (the reference does not run), LongVIL FSA {}",
            bit(s.fsa)
        ),
        _ => {}
    }
}

pub fn run(pred: &Path, reference: &Path, json: bool, explain: bool, longvil: bool) -> ExitCode {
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
    let mut lv_total = LongvilRow::default();
    let mut lv_levels: BTreeMap<String, LongvilRow> = BTreeMap::new();
    // Per pair: grasp's result (if it could score) and LongVIL's (if asked).
    let mut per_pair: Vec<(Option<usize>, Option<LongvilResult>)> = Vec::new();
    for (p, r) in &pairs {
        let mut lv = longvil.then(|| longvil_pair(p, r));
        let index = match score_pair(p, r) {
            Ok(t) => {
                total.add(&t.score);
                levels.entry(t.level.clone()).or_default().add(&t.score);
                if let Some(l) = lv.as_mut() {
                    l.level = t.level.clone();
                    l.name = t.name.clone();
                }
                results.push(t);
                Some(results.len() - 1)
            }
            Err(e) => {
                errln!("error: {e}");
                failed = true;
                None
            }
        };
        if let Some(l) = &lv {
            lv_total.add(&l.outcome);
            lv_levels
                .entry(l.level.clone())
                .or_default()
                .add(&l.outcome);
        }
        per_pair.push((index, lv));
    }
    if json {
        let mut v = total.json();
        if let Some(m) = v.as_object_mut() {
            if longvil {
                m.insert("longvil".into(), lv_total.json());
            }
            let lv: serde_json::Map<String, serde_json::Value> = levels
                .keys()
                .chain(lv_levels.keys())
                .map(|k| {
                    let mut row = levels
                        .get(k)
                        .map_or_else(|| Row::default().json(), Row::json);
                    if let (Some(o), true) = (row.as_object_mut(), longvil) {
                        o.insert(
                            "longvil".into(),
                            lv_levels
                                .get(k)
                                .map_or_else(|| LongvilRow::default().json(), LongvilRow::json),
                        );
                    }
                    (k.clone(), row)
                })
                .collect();
            m.insert("levels".into(), serde_json::Value::Object(lv));
        }
        outln!("{v}");
    } else {
        outln!(
            "{:<8} {:>5} {:>7} {:>7} {:>7} {:>9}",
            "level",
            "n",
            "EMA",
            "EMA-IR",
            "FSA",
            "SMS-steps"
        );
        let fmt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
        for (k, r) in levels
            .iter()
            .map(|(k, r)| (k.as_str(), r))
            .chain([("total", &total)])
        {
            outln!(
                "{:<8} {:>5} {:>7} {:>7} {:>7} {:>9}",
                k,
                r.n,
                fmt(r.mean(r.ema, r.n)),
                fmt(r.mean(r.ema_ir, r.n)),
                fmt(r.mean(r.fsa, r.fsa_n)),
                fmt(r.mean(r.sms, r.n))
            );
        }
        outln!("EMA: code lines equal (canonical form); EMA-IR: core IR equal; FSA: final states equal in the symbolic executor; SMS-steps: matching prefix of plan steps / reference length");
        if longvil {
            outln!();
            outln!("LongVIL's evaluate.py (--compat longvil):");
            outln!(
                "{:<8} {:>5} {:>7} {:>7} {:>7} {:>8} {:>8}",
                "level",
                "n",
                "EMA",
                "SMS",
                "FSA",
                "dropped",
                "unrepr."
            );
            for (k, r) in lv_levels
                .iter()
                .map(|(k, r)| (k.as_str(), r))
                .chain([("total", &lv_total)])
            {
                outln!(
                    "{:<8} {:>5} {:>7} {:>7} {:>7} {:>8} {:>8}",
                    k,
                    r.n,
                    fmt(r.mean(r.ema)),
                    fmt(r.mean(r.sms)),
                    fmt(r.mean(r.fsa)),
                    r.dropped,
                    r.unreproduced
                );
            }
            outln!("LongVIL's definitions: EMA: its normalised code lines equal; SMS: matching prefix of those lines / reference lines, rounded to 3 places; FSA: final states equal in its 0.1 m grid executor (no preconditions); means over the pairs it scores, dropped pairs left out as its batch mode does");
        }
    }
    for (_, lv) in &per_pair {
        match lv.as_ref().map(|l| (&l.name, &l.outcome)) {
            Some((name, LongvilOutcome::Dropped { reason })) => {
                errln!("dropped by LongVIL: {name}: {reason}");
            }
            Some((name, LongvilOutcome::Unreproduced { reason })) => {
                errln!("LongVIL's score not reproduced: {name}: {reason}");
            }
            _ => {}
        }
    }
    if explain {
        for (index, lv) in &per_pair {
            let t = index.and_then(|i| results.get(i));
            let Some(t) = t else {
                if let Some(l) = lv {
                    errln!("{} (level {}):", l.name, l.level);
                    explain_longvil(None, l);
                }
                continue;
            };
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
            if let Some(l) = lv {
                explain_longvil(Some(t), l);
            }
        }
    }
    if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}
