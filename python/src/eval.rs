//! `grasp.eval_programs`: `grasp eval programs --format json` for Python.
//!
//! The pairing, the per-task scoring and the means live in the binary crate
//! (`src/eval_programs.rs`), next to its human table and `--explain`; the
//! part that makes its JSON is repeated here, on top of the same library
//! functions (`metrics::programs::score`, `metrics::longvil::evaluate_pair`),
//! and `python/tests` compares the two outputs on a generated suite.

use crate::work::Failure;
use grasp_compiler::diagnostic::render_human;
use grasp_compiler::import::longvil::looks_like_longvil;
use grasp_compiler::import::prediction::looks_like_prediction;
use grasp_compiler::syntax::ast::Item;
use grasp_compiler::{InputFormat, Output, Session};
use grasp_runtime::metrics::longvil::{evaluate_pair, LongvilOutcome};
use grasp_runtime::metrics::programs::{level_of, score, ProgramScore};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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

fn failed(message: String) -> Failure {
    Failure::Diagnosed {
        kind: "eval",
        message,
        lines: Vec::new(),
    }
}

/// (prediction, reference) file pairs, as the CLI pairs them.
fn pairs(pred: &Path, reference: &Path) -> Result<Vec<(PathBuf, PathBuf)>, Failure> {
    match (pred.is_dir(), reference.is_dir()) {
        (false, false) => Ok(vec![(pred.to_path_buf(), reference.to_path_buf())]),
        (true, true) => {
            let mut ps = Vec::new();
            let mut rs = Vec::new();
            json_files(pred, &mut ps)
                .map_err(|e| failed(format!("cannot read `{}`: {e}", pred.display())))?;
            json_files(reference, &mut rs)
                .map_err(|e| failed(format!("cannot read `{}`: {e}", reference.display())))?;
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
                let Ok(text) = std::fs::read_to_string(&p) else {
                    continue;
                };
                if !looks_like_prediction(&text) && !looks_like_longvil(&text) {
                    continue;
                }
                let found = field(&text, "id")
                    .and_then(|i| by_id.get(&i).cloned())
                    .or_else(|| {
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
        _ => Err(failed(
            "`pred` and `ref` must both be files or both be directories".into(),
        )),
    }
}

/// The code statements in canonical form (as `eval_programs::code_lines`).
fn code_lines(out: &Output) -> Vec<String> {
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

/// (level, score) of one pair.
fn score_pair(pred: &Path, reference: &Path) -> Result<(String, ProgramScore), String> {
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
    if r.has_errors() {
        return Err(format!(
            "the reference `{}` does not check:\n{}",
            reference.display(),
            render_human(&session.sources, &r.diagnostics, false, 100)
        ));
    }
    let mut s = score(&p.program, &code_lines(&p), &r.program, &code_lines(&r));
    let import_error = p.diagnostics.iter().find(|d| {
        d.is_error() && {
            let c = d.code.as_str();
            c.starts_with("E01") || c.starts_with("E02")
        }
    });
    if let (Some(_), Some(_)) = (import_error, s.fsa) {
        s.fsa = Some(false);
    }
    let level =
        field(&rtext, "level").unwrap_or_else(|| level_of(r.program.plan.len()).to_string());
    Ok((level, s))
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

fn mean(v: f64, n: usize) -> Option<f64> {
    (n > 0).then(|| ((v / n as f64) * 1000.0).round() / 1000.0)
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

    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "n": self.n,
            "ema": mean(self.ema, self.n),
            "ema_ir": mean(self.ema_ir, self.n),
            "fsa": mean(self.fsa, self.fsa_n),
            "sms_steps": mean(self.sms, self.n),
        })
    }
}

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

    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "n": self.n,
            "ema": mean(self.ema, self.n),
            "sms": mean(self.sms, self.n),
            "fsa": mean(self.fsa, self.n),
            "dropped": self.dropped,
            "unreproduced": self.unreproduced,
        })
    }
}

fn longvil_pair(pred: &Path, reference: &Path) -> (Option<String>, LongvilOutcome) {
    let (rbytes, pbytes) = (std::fs::read(reference), std::fs::read(pred));
    let level = rbytes
        .as_ref()
        .ok()
        .and_then(|b| std::str::from_utf8(b).ok())
        .and_then(|t| field(t, "level"));
    let outcome = match (&rbytes, &pbytes) {
        (Ok(r), Ok(p)) => evaluate_pair(r, p),
        (Err(e), _) | (_, Err(e)) => LongvilOutcome::Dropped {
            reason: format!("cannot read the file: {e}"),
        },
    };
    (level, outcome)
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
    let pairs = pairs(pred, reference)?;
    if pairs.is_empty() {
        return Err(failed(
            "no prediction could be matched to a reference (by `id` or by file name)".into(),
        ));
    }
    let mut total = Row::default();
    let mut levels: BTreeMap<String, Row> = BTreeMap::new();
    let mut lv_total = LongvilRow::default();
    let mut lv_levels: BTreeMap<String, LongvilRow> = BTreeMap::new();
    let mut errors = Vec::new();
    for (p, r) in &pairs {
        let lv = longvil.then(|| longvil_pair(p, r));
        let level = match score_pair(p, r) {
            Ok((level, s)) => {
                total.add(&s);
                levels.entry(level.clone()).or_default().add(&s);
                Some(level)
            }
            Err(e) => {
                errors.push(e);
                None
            }
        };
        if let Some((lv_level, outcome)) = &lv {
            lv_total.add(outcome);
            let key = level
                .or_else(|| lv_level.clone())
                .unwrap_or_else(|| "-".into());
            lv_levels.entry(key).or_default().add(outcome);
        }
    }
    if !errors.is_empty() {
        return Err(failed(errors.join("\n")));
    }
    let mut v = total.json();
    if let Some(m) = v.as_object_mut() {
        if longvil {
            m.insert("longvil".into(), lv_total.json());
        }
        let rows: serde_json::Map<String, serde_json::Value> = levels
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
        m.insert("levels".into(), serde_json::Value::Object(rows));
    }
    Ok(v.to_string())
}
