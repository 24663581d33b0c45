//! `grasp eval programs`: LongVIL's program metrics — EMA (both the
//! LongVIL-compatible and the IR form), FSA and SMS-steps — over one task or a
//! directory of tasks, with per-level rows as in the papers' tables. With
//! `--compat longvil`, also LongVIL's own figures (`metrics::longvil`, exactly
//! its `evaluate.py`) in a second table, and `--explain` says where and why the
//! two definitions differ.
//!
//! The pairing, the scoring and the means are `grasp_runtime::eval` (which
//! Python's `grasp.eval_programs` calls too); this module prints them.

use grasp_runtime::eval::{evaluate, pairs, Evaluation, LongvilResult, TaskResult};
use grasp_runtime::metrics::longvil::{LongvilOutcome, LongvilScore};
use std::path::Path;
use std::process::ExitCode;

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
    let e = evaluate(&pairs, longvil);
    for message in &e.errors {
        errln!("error: {message}");
    }
    if json {
        outln!("{}", e.json());
    } else {
        print_tables(&e);
    }
    print_left_out(&e);
    if explain {
        print_explanations(&e);
    }
    if e.errors.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// The human tables: grasp's metrics per level, and LongVIL's when asked
/// for.
fn print_tables(e: &Evaluation) {
    let Evaluation {
        total,
        levels,
        longvil: lv,
        ..
    } = e;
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
        .chain([("total", total)])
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
    if let Some((lv_total, lv_levels)) = lv {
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
            .chain([("total", lv_total)])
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

/// The pairs LongVIL's evaluator leaves out or whose score is not
/// reproduced, one line each on standard error.
fn print_left_out(e: &Evaluation) {
    let per_pair = &e.per_pair;
    for (_, lv) in per_pair {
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
}

/// `--explain`: for each pair, where the plans first deviate, the final
/// states, the notes and LongVIL's view.
fn print_explanations(e: &Evaluation) {
    let (results, per_pair) = (&e.results, &e.per_pair);
    for (index, lv) in per_pair {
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
