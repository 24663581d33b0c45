//! `eval programs` over files: pairing predictions with their references,
//! scoring each pair with LongVIL's program metrics (EMA in both forms, FSA,
//! SMS-steps; `metrics::programs`) and, when asked, with LongVIL's own
//! `evaluate.py` (`metrics::longvil`), and the per-level means. The command
//! line prints a table (and `--explain`) from an [`Evaluation`]; Python and
//! `--format json` print [`Evaluation::json`]. Unlike `metrics`, this reads
//! files.
//!
//! Pairing: two files are one task. Two directories are walked for `.json`
//! files; a prediction is matched to the reference with the same `id`, else
//! to the reference whose file stem is a component of the prediction's path
//! (LongVIL writes `…/<task>/<task>_clean/<model>/Result.json` for the task
//! `<task>.json`).

use crate::metrics::longvil::{evaluate_pair, LongvilOutcome};
use crate::metrics::programs::{level_of, score, ProgramScore};
use grasp_compiler::diagnostic::render_human;
use grasp_compiler::import::longvil::looks_like_longvil;
use grasp_compiler::import::prediction::looks_like_prediction;
use grasp_compiler::syntax::ast::Item;
use grasp_compiler::{InputFormat, Output, Session};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// LongVIL's verdict on one pair, for the second table and `--explain`.
pub struct LongvilResult {
    /// The reference's `id`, else its path (grasp's name for the pair when grasp scores it).
    pub name: String,
    /// The reference's `level`, else `-` (grasp's level for the pair when grasp scores it).
    pub level: String,
    /// LongVIL's scores of the pair, or why the pair is dropped or not reproduced.
    pub outcome: LongvilOutcome,
}

/// grasp's result of one pair.
pub struct TaskResult {
    /// The reference's `id`, else its path.
    pub name: String,
    /// The reference's `level`, else the level its plan length gives.
    pub level: String,
    /// grasp's EMA, EMA (IR), FSA and SMS-steps of the pair.
    pub score: ProgramScore,
    /// The first deviating plan step, both versions, for `--explain`.
    pub deviation: Option<(String, String)>,
    /// What `--explain` says beside the figures (the prediction's errors).
    pub notes: Vec<String>,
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
pub fn pairs(pred: &Path, reference: &Path) -> Result<Vec<(PathBuf, PathBuf)>, String> {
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
        _ => Err(
            "the predictions and the references must both be files or both be directories".into(),
        ),
    }
}

/// The code statements in canonical form: what "normalised code lines"
/// means for the LongVIL-compatible EMA.
pub fn code_lines(out: &Output) -> Vec<String> {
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

/// grasp's metrics of one pair (a prediction, or a task file, against its
/// reference task). `Err`: the reference does not check, or a file cannot
/// be read.
pub fn score_pair(pred: &Path, reference: &Path) -> Result<TaskResult, String> {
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

/// Sums of a row of the table (one level, or the total).
#[derive(Default)]
pub struct Row {
    /// Pairs counted.
    pub n: usize,
    /// Pairs whose normalised code lines are equal (LongVIL-compatible EMA).
    pub ema: f64,
    /// Pairs whose lowered core IR is equal (EMA (IR)).
    pub ema_ir: f64,
    /// Pairs whose final states agree, out of the `fsa_n` pairs with FSA defined.
    pub fsa: f64,
    /// Pairs with FSA defined (the reference runs).
    pub fsa_n: usize,
    /// Sum of the pairs' SMS-steps.
    pub sms: f64,
}

impl Row {
    /// Count one pair.
    pub fn add(&mut self, s: &ProgramScore) {
        self.n += 1;
        self.ema += f64::from(u8::from(s.ema));
        self.ema_ir += f64::from(u8::from(s.ema_ir));
        if let Some(f) = s.fsa {
            self.fsa_n += 1;
            self.fsa += f64::from(u8::from(f));
        }
        self.sms += s.sms;
    }

    /// `v / n` to 3 places; `None` when `n` is 0.
    pub fn mean(&self, v: f64, n: usize) -> Option<f64> {
        (n > 0).then(|| ((v / n as f64) * 1000.0).round() / 1000.0)
    }

    /// The row as JSON.
    pub fn json(&self) -> serde_json::Value {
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
pub struct LongvilRow {
    /// Pairs LongVIL scores.
    pub n: usize,
    /// Scored pairs whose normalised code lines are equal.
    pub ema: f64,
    /// Sum of the scored pairs' SMS.
    pub sms: f64,
    /// Scored pairs whose final grid states agree.
    pub fsa: f64,
    /// Pairs evaluate.py raises on or never finishes, left out of the means.
    pub dropped: usize,
    /// Pairs this reimplementation cannot decide exactly, left out of the means.
    pub unreproduced: usize,
}

impl LongvilRow {
    /// Count one pair.
    pub fn add(&mut self, o: &LongvilOutcome) {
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

    /// `v` over the pairs LongVIL scored, to 3 places.
    pub fn mean(&self, v: f64) -> Option<f64> {
        (self.n > 0).then(|| ((v / self.n as f64) * 1000.0).round() / 1000.0)
    }

    /// The row as JSON.
    pub fn json(&self) -> serde_json::Value {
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

/// LongVIL's `evaluate.py` on one pair (`metrics::longvil`).
pub fn longvil_pair(pred: &Path, reference: &Path) -> LongvilResult {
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

/// Every pair scored: grasp's results, LongVIL's (with `--compat longvil`),
/// the means per level and in total, and the pairs grasp could not score.
#[derive(Default)]
pub struct Evaluation {
    /// grasp's result of each pair it could score.
    pub results: Vec<TaskResult>,
    /// Per pair, in order: the index of its result in `results` (`None`:
    /// not scored, see `errors`) and LongVIL's verdict, when asked for.
    pub per_pair: Vec<(Option<usize>, Option<LongvilResult>)>,
    /// Why a pair could not be scored (its reference does not check, a file
    /// cannot be read).
    pub errors: Vec<String>,
    /// Sums over every pair grasp scored.
    pub total: Row,
    /// Sums per level, by the level's name.
    pub levels: BTreeMap<String, Row>,
    /// LongVIL's own figures, when asked for.
    pub longvil: Option<(LongvilRow, BTreeMap<String, LongvilRow>)>,
}

/// Score every pair; with `longvil`, by LongVIL's `evaluate.py` too.
pub fn evaluate(pairs: &[(PathBuf, PathBuf)], longvil: bool) -> Evaluation {
    let mut e = Evaluation {
        longvil: longvil.then(Default::default),
        ..Evaluation::default()
    };
    for (p, r) in pairs {
        let mut lv = longvil.then(|| longvil_pair(p, r));
        let index = match score_pair(p, r) {
            Ok(t) => {
                e.total.add(&t.score);
                e.levels.entry(t.level.clone()).or_default().add(&t.score);
                if let Some(l) = lv.as_mut() {
                    l.level = t.level.clone();
                    l.name = t.name.clone();
                }
                e.results.push(t);
                Some(e.results.len() - 1)
            }
            Err(message) => {
                e.errors.push(message);
                None
            }
        };
        if let (Some(l), Some((total, levels))) = (&lv, e.longvil.as_mut()) {
            total.add(&l.outcome);
            levels.entry(l.level.clone()).or_default().add(&l.outcome);
        }
        e.per_pair.push((index, lv));
    }
    e
}

impl Evaluation {
    /// What `grasp eval programs --format json` prints: the means in total
    /// and per level, LongVIL's beside them when asked for.
    pub fn json(&self) -> serde_json::Value {
        let mut v = self.total.json();
        if let Some(m) = v.as_object_mut() {
            if let Some((total, _)) = &self.longvil {
                m.insert("longvil".into(), total.json());
            }
            let lv_levels = self.longvil.as_ref().map(|(_, l)| l);
            let rows: serde_json::Map<String, serde_json::Value> = self
                .levels
                .keys()
                .chain(lv_levels.into_iter().flat_map(BTreeMap::keys))
                .map(|k| {
                    let mut row = self
                        .levels
                        .get(k)
                        .map_or_else(|| Row::default().json(), Row::json);
                    if let (Some(o), Some(l)) = (row.as_object_mut(), lv_levels) {
                        o.insert(
                            "longvil".into(),
                            l.get(k)
                                .map_or_else(|| LongvilRow::default().json(), LongvilRow::json),
                        );
                    }
                    (k.clone(), row)
                })
                .collect();
            m.insert("levels".into(), serde_json::Value::Object(rows));
        }
        v
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn example(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../examples/repair")
            .join(name)
    }

    #[test]
    fn a_task_against_itself_scores_one_and_a_wrong_reference_does_not() {
        let (fixed, wrong) = (
            example("wrong_reference.fixed.json"),
            example("wrong_reference.json"),
        );
        let pairs = vec![(fixed.clone(), fixed.clone()), (wrong, fixed)];
        let e = evaluate(&pairs, true);
        assert!(e.errors.is_empty(), "{:?}", e.errors);
        let [same, other] = [&e.results[0].score, &e.results[1].score];
        assert!(same.ema && same.ema_ir && same.fsa == Some(true));
        assert_eq!(same.sms, 1.0);
        assert!(!other.ema && other.fsa == Some(false), "{other:?}");
        assert_eq!(e.total.n, 2);
        let json = e.json();
        assert_eq!(json["n"], 2);
        assert_eq!(json["ema"], 0.5);
        assert_eq!(json["levels"][&e.results[0].level]["n"], 2);
        assert_eq!(json["longvil"]["n"], 2, "{json}");
    }

    #[test]
    fn a_file_and_a_directory_do_not_pair() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/repair");
        let err = pairs(&dir.join("wrong_reference.json"), &dir).unwrap_err();
        assert!(
            err.contains("both be files or both be directories"),
            "{err}"
        );
        // Two directories pair by `id`; both files here are the task
        // `wrong_reference`, whose reference is the last file with that id.
        let both = pairs(&dir, &dir).unwrap();
        assert_eq!(both.len(), 2, "{both:?}");
        assert!(
            both.iter()
                .all(|(_, r)| r.ends_with("wrong_reference.json")),
            "{both:?}"
        );
    }
}
