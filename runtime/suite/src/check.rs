//! Checking a suite: every task and mutant through the whole pipeline
//! (import, typecheck, verify; with `with_demo`, against the task's
//! demonstration too), each mutant scored against its task (FSA, and
//! LongVIL's own evaluator), tallied per error type. `grasp bench-suite
//! run` reads the manifest, shows progress and prints the tally.

use crate::{FileEntry, Manifest, TaskEntry, MANIFEST_FORMAT};
use grasp_compiler::codes::{Code, Stage};
use grasp_compiler::diagnostic::Severity;
use grasp_compiler::{InputFormat, Output, Session};
use grasp_runtime::metrics::programs::score;
use grasp_verify::{Compile, CompileOptions};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// The code groups of the table, in column order.
pub const GROUPS: [(&str, &str); 6] = [
    ("E01-E02", "syntax, names, types"),
    ("E03", "preconditions"),
    ("E04", "spatial consistency"),
    ("E05", "plan-code consistency"),
    ("E06", "demonstrations"),
    ("U", "not verified"),
];

/// The table column of an error code.
pub fn group_of(code: Code) -> &'static str {
    match code.stage() {
        Stage::Syntax | Stage::Names => "E01-E02",
        Stage::Preconditions => "E03",
        Stage::Spatial => "E04",
        Stage::PlanCode => "E05",
        Stage::Demo => "E06",
        // Counted apart, in the "with demo" columns.
        Stage::Specification => "E07",
        Stage::Unverified => "U",
    }
}

/// One row of the detection table: the correct tasks, or the mutants of
/// one error type.
#[derive(Default, Debug, serde::Serialize)]
pub struct Row {
    /// Files in the row.
    pub n: usize,
    /// At least one error.
    pub caught: usize,
    /// Warnings but no error.
    pub warned: usize,
    /// Mutants with an error in the group, per group.
    pub groups: BTreeMap<&'static str, usize>,
    /// The final state differs from the correct task's (FSA = 0): what the
    /// reference-based metrics see.
    pub fsa_differs: usize,
    /// LongVIL's own FSA (`evaluate.py`, `--compat longvil`) is 0.
    pub longvil_fsa_differs: usize,
    /// At least one error when checked against the task's demonstration
    /// too (`run --demo`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub caught_with_demo: Option<usize>,
    /// Mutants whose run shows, after every step, the correct task's
    /// state in the world's words: no demonstration can tell them apart.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alike: Option<usize>,
    /// Pairs LongVIL's evaluator would drop (it raises on them).
    pub longvil_dropped: usize,
    /// The mutants not caught: file and description.
    #[serde(skip)]
    pub missed: Vec<String>,
    /// Not caught even with the demonstration (`run --demo`).
    #[serde(skip)]
    pub missed_with_demo: Vec<String>,
}

struct Checked {
    /// Errors without the demonstration's findings.
    errors: Vec<Code>,
    /// Errors with them (`run --demo`).
    errors_with_demo: Option<Vec<Code>>,
    warnings: usize,
    output: Output,
    /// The file as read, for LongVIL's evaluator.
    text: String,
}

fn check_file(
    session: &mut Session,
    dir: &Path,
    entry: &FileEntry,
    demo: Option<&Output>,
) -> Result<Checked, String> {
    let path = dir.join(&entry.file);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read `{}`: {e}", path.display()))?;
    let file = session.add_file(entry.file.clone(), text.clone());
    let mut output = session.compile_with(file, InputFormat::LongVil, CompileOptions::default());
    let errors = output
        .diagnostics
        .iter()
        .filter(|d| d.severity == Severity::Error)
        .map(|d| d.code)
        .collect();
    let warnings = output
        .diagnostics
        .iter()
        .filter(|d| d.severity == Severity::Warning)
        .count();
    let errors_with_demo = demo.map(|d| {
        session.check_against_demo(&mut output, d);
        output
            .diagnostics
            .iter()
            .filter(|d| d.is_error())
            .map(|d| d.code)
            .collect()
    });
    Ok(Checked {
        errors,
        errors_with_demo,
        warnings,
        output,
        text,
    })
}

/// What the executor's run shows after each step, in the world's words
/// (the relations, the hand, the drawers): what a demonstration can
/// observe. `None` when the program does not run to its end.
fn observable(program: &grasp_compiler::ir::Program) -> Option<Vec<Vec<String>>> {
    let trace = grasp_runtime::exec::run(program).ok()?;
    Some(
        trace
            .steps
            .iter()
            .map(|s| grasp_runtime::exec::facts(program, &s.world_after))
            .collect(),
    )
}

struct MutantOutcome {
    /// With the demonstration: every state of its run is the correct
    /// task's in the world's words, so no demonstration can tell them
    /// apart.
    alike: bool,
    errors: Vec<Code>,
    errors_with_demo: Option<Vec<Code>>,
    warnings: usize,
    /// FSA against the correct task is 1.
    same_final_state: bool,
    /// LongVIL's FSA against the correct task, when its evaluator scores
    /// the pair.
    longvil_same: Option<bool>,
    /// Its evaluator raises on the pair (and its batch mode drops it).
    longvil_dropped: bool,
}

struct TaskOutcome {
    /// The task's demonstration has errors of its own (E06): not used.
    demo_rejected: bool,
    errors: Vec<Code>,
    errors_with_demo: Option<Vec<Code>>,
    warnings: usize,
    /// Wall time of checking the correct task.
    seconds: f64,
    mutants: Vec<MutantOutcome>,
}

/// Check a task and its mutants, and run FSA of every mutant against it.
fn check_task(
    dir: &Path,
    task: &TaskEntry,
    tick: &(dyn Fn() + Sync),
    with_demo: bool,
) -> Result<TaskOutcome, String> {
    let mut session = Session::new();
    let demo = if with_demo {
        let file = task.demo.as_deref().ok_or_else(|| {
            format!(
                "task `{}` has no demonstration in the manifest (generate the suite again)",
                task.id
            )
        })?;
        let path = dir.join(file);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| format!("cannot read `{}`: {e}", path.display()))?;
        let id = session.add_file(file.to_string(), text);
        Some(session.compile_with(id, InputFormat::Video2Demo, CompileOptions::default()))
    } else {
        None
    };
    let t0 = Instant::now();
    let reference = check_file(&mut session, dir, &task.task, demo.as_ref())?;
    let seconds = t0.elapsed().as_secs_f64();
    tick();
    let ref_lines = grasp_runtime::eval::code_lines(&reference.output);
    let ref_observed = demo
        .as_ref()
        .and_then(|_| observable(&reference.output.program));
    let mut mutants = Vec::new();
    for m in &task.mutants {
        let c = check_file(&mut session, dir, m, demo.as_ref())?;
        tick();
        let s = score(
            &c.output.program,
            &grasp_runtime::eval::code_lines(&c.output),
            &reference.output.program,
            &ref_lines,
        );
        use grasp_runtime::metrics::longvil::{evaluate_pair, LongvilOutcome};
        let (longvil, dropped) = match evaluate_pair(reference.text.as_bytes(), c.text.as_bytes()) {
            LongvilOutcome::Scored(s) => (Some(s.fsa), false),
            LongvilOutcome::Dropped { .. } => (None, true),
            // Neither: a form the reimplementation does not decide.
            LongvilOutcome::Unreproduced { .. } => (None, false),
        };
        let alike = ref_observed
            .as_ref()
            .is_some_and(|r| observable(&c.output.program).as_ref() == Some(r));
        mutants.push(MutantOutcome {
            alike,
            errors: c.errors,
            errors_with_demo: c.errors_with_demo,
            warnings: c.warnings,
            same_final_state: s.fsa == Some(true),
            longvil_same: longvil,
            longvil_dropped: dropped,
        });
    }
    Ok(TaskOutcome {
        demo_rejected: demo.as_ref().is_some_and(Output::has_errors),
        errors: reference.errors,
        errors_with_demo: reference.errors_with_demo,
        warnings: reference.warnings,
        seconds,
        mutants,
    })
}

/// The manifest of the suite in `dir` (`suite.json`).
pub fn read_manifest(dir: &Path) -> Result<Manifest, String> {
    let path = dir.join("suite.json");
    let manifest: Manifest = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read `{}`: {e} (is it a directory written by `grasp bench-suite generate`?)", path.display()))
        .and_then(|t| {
            serde_json::from_str(&t).map_err(|e| format!("`{}` is not a suite manifest: {e}", path.display()))
        })?;
    if manifest.format != MANIFEST_FORMAT {
        return Err(format!(
            "`{}` is a manifest of format `{}`; this grasp reads `{MANIFEST_FORMAT}`",
            path.display(),
            manifest.format
        ));
    }
    Ok(manifest)
}

/// What checking a suite found.
#[derive(Debug, Default)]
pub struct Tally {
    /// The correct tasks (`caught`: false alarms).
    pub correct: Row,
    /// Wall time of checking the correct tasks alone, summed over threads.
    pub correct_seconds: f64,
    /// The mutants, by error type.
    pub rows: BTreeMap<String, Row>,
    /// The correct tasks with a finding: file and codes (or "warnings only").
    pub flagged: Vec<String>,
    /// The demonstrations with errors of their own (E06), not used.
    pub rejected: Vec<String>,
    /// The threads the files were checked on (at most one per task).
    pub jobs: usize,
}

impl Tally {
    /// How many mutants were checked.
    pub fn mutants(&self) -> usize {
        self.rows.values().map(|r| r.n).sum()
    }

    /// How many files were checked: the correct tasks and the mutants.
    pub fn files(&self) -> usize {
        self.correct.n + self.mutants()
    }

    /// Count a task and its mutants.
    fn add(&mut self, task: &TaskEntry, outcome: TaskOutcome) {
        self.correct_seconds += outcome.seconds;
        if outcome.demo_rejected {
            self.rejected.push(task.demo.clone().unwrap_or_default());
        }
        self.correct.n += 1;
        if !outcome.errors.is_empty() {
            self.correct.caught += 1;
            self.flagged.push(format!(
                "{}: {}",
                task.task.file,
                outcome
                    .errors
                    .iter()
                    .map(|c| c.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        } else if outcome.warnings > 0 {
            self.correct.warned += 1;
            self.flagged
                .push(format!("{}: warnings only", task.task.file));
        }
        if let Some(with) = &outcome.errors_with_demo {
            let n = self.correct.caught_with_demo.get_or_insert(0);
            if !with.is_empty() {
                *n += 1;
                if outcome.errors.is_empty() {
                    self.flagged.push(format!(
                        "{} (with its demonstration): {}",
                        task.task.file,
                        with.iter()
                            .map(|c| c.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ));
                }
            }
        }
        for (m, c) in task.mutants.iter().zip(outcome.mutants) {
            self.add_mutant(m, c);
        }
    }

    /// Count one mutant in its error type's row.
    fn add_mutant(&mut self, m: &FileEntry, c: MutantOutcome) {
        let row = self
            .rows
            .entry(m.kind.clone().unwrap_or_default())
            .or_default();
        row.n += 1;
        if let Some(with) = &c.errors_with_demo {
            *row.caught_with_demo.get_or_insert(0) += usize::from(!with.is_empty());
            *row.alike.get_or_insert(0) += usize::from(c.alike);
            if with.is_empty() {
                row.missed_with_demo.push(format!(
                "{}: {}{}",
                m.file,
                m.description.as_deref().unwrap_or(""),
                if c.same_final_state {
                    " (same final state as the task: an equivalent program)"
                } else if c.alike {
                    " (the same state after every step, in the world's words: no demonstration tells them apart)"
                } else {
                    ""
                }
            ));
            }
        }
        if c.errors.is_empty() {
            if c.warnings > 0 {
                row.warned += 1;
            }

            let equivalent = if c.same_final_state {
                " (same final state as the task: an equivalent program)"
            } else {
                ""
            };
            row.missed.push(format!(
                "{}: {}{equivalent}",
                m.file,
                m.description.as_deref().unwrap_or("")
            ));
        } else {
            row.caught += 1;
            let mut groups: Vec<&'static str> = c.errors.iter().map(|e| group_of(*e)).collect();
            groups.sort_unstable();
            groups.dedup();
            for g in groups {
                *row.groups.entry(g).or_default() += 1;
            }
        }
        if !c.same_final_state {
            row.fsa_differs += 1;
        }
        if c.longvil_same == Some(false) {
            row.longvil_fsa_differs += 1;
        }
        if c.longvil_dropped {
            row.longvil_dropped += 1;
        }
    }
}

/// Check every task of `manifest` (its files below `dir`) on `jobs`
/// threads, calling `tick` after each file; the tally is in suite order.
pub fn check_suite(
    dir: &Path,
    manifest: &Manifest,
    jobs: usize,
    with_demo: bool,
    tick: &(dyn Fn() + Sync),
) -> Result<Tally, String> {
    let jobs = jobs.max(1).min(manifest.tasks.len().max(1));
    // Tasks are independent (a session and a z3 context each): `jobs`
    // threads take them in turn; the results are tabulated in suite order.
    let next = AtomicUsize::new(0);
    let mut outcomes: Vec<Option<Result<TaskOutcome, String>>> = Vec::new();
    outcomes.resize_with(manifest.tasks.len(), || None);
    std::thread::scope(|scope| {
        let workers: Vec<_> = (0..jobs)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(task) = manifest.tasks.get(i) else {
                            break;
                        };
                        mine.push((i, check_task(dir, task, tick, with_demo)));
                    }
                    mine
                })
            })
            .collect();
        for w in workers {
            if let Ok(results) = w.join() {
                for (i, r) in results {
                    if let Some(slot) = outcomes.get_mut(i) {
                        *slot = Some(r);
                    }
                }
            }
        }
    });
    let mut tally = Tally {
        jobs,
        ..Tally::default()
    };
    for (task, outcome) in manifest.tasks.iter().zip(outcomes) {
        match outcome {
            Some(Ok(o)) => tally.add(task, o),
            Some(Err(e)) => return Err(e),
            None => {
                return Err(format!(
                    "internal error: task `{}` was not checked",
                    task.id
                ))
            }
        }
    }
    Ok(tally)
}

fn pct(a: usize, n: usize) -> String {
    if n == 0 {
        "-".into()
    } else {
        format!("{:.0}%", 100.0 * a as f64 / n as f64)
    }
}

/// The detection table, as `bench-suite run` prints it.
pub fn table(correct: &Row, rows: &BTreeMap<String, Row>) -> String {
    let mut out = String::new();
    let demo = correct.caught_with_demo.is_some();
    let demo_cells = |r: &Row| match r.caught_with_demo {
        Some(c) => format!(
            " {c:>6} {:>5} {:>5}",
            pct(c, r.n),
            r.alike.map_or(String::new(), |a| a.to_string())
        ),
        None => String::new(),
    };
    out.push_str(&table_head(demo));
    for (kind, r) in rows {
        let cells: String = GROUPS
            .iter()
            .map(|(g, _)| format!("{:>7}", r.groups.get(g).copied().unwrap_or(0)))
            .collect();
        out.push_str(&format!(
            "{kind:<28} {:>5} {:>7} {:>5}{} {cells}  {:>7} {:>8} {:>8} {:>8}\n",
            r.n,
            r.caught,
            pct(r.caught, r.n),
            demo_cells(r),
            r.warned,
            r.fsa_differs,
            r.longvil_fsa_differs,
            r.longvil_dropped
        ));
    }
    let n: usize = rows.values().map(|r| r.n).sum();
    let caught: usize = rows.values().map(|r| r.caught).sum();
    let all = Row {
        n,
        caught_with_demo: demo.then(|| rows.values().filter_map(|r| r.caught_with_demo).sum()),
        alike: demo.then(|| rows.values().filter_map(|r| r.alike).sum()),
        ..Row::default()
    };
    out.push_str(&format!(
        "{:<28} {n:>5} {caught:>7} {:>5}{}\n",
        "all mutants",
        pct(caught, n),
        demo_cells(&all)
    ));
    out.push_str(&format!(
        "{:<28} {:>5} {:>7} {:>5}{}  (false alarms: correct tasks with an error; {} with warnings only)\n",
        "correct tasks flagged",
        correct.n,
        correct.caught,
        pct(correct.caught, correct.n),
        demo_cells(correct),
        correct.warned
    ));
    out.push_str(&legend(demo));
    out
}

/// The table's first line: the columns.
fn table_head(demo: bool) -> String {
    let head: Vec<&str> = GROUPS.iter().map(|g| g.0).collect();
    format!(
        "{:<28} {:>5} {:>7} {:>5}{} {}  {:>7} {:>8} {:>8} {:>8}\n",
        "error type",
        "n",
        "caught",
        "",
        if demo {
            format!(" {:>12} {:>5}", "with demo", "alike")
        } else {
            String::new()
        },
        head.iter().map(|h| format!("{h:>7}")).collect::<String>(),
        "warned",
        "FSA=0",
        "LV-FSA=0",
        "LV-drop"
    )
}

/// What the groups and the columns mean, after the table.
fn legend(demo: bool) -> String {
    let mut out = String::from("groups: ");
    out.push_str(
        &GROUPS
            .iter()
            .map(|(g, d)| format!("{g} {d}"))
            .collect::<Vec<_>>()
            .join("; "),
    );
    if demo {
        out.push_str(". with demo: caught (or, for the correct tasks, flagged) when also checked against the task's demonstration (`grasp check --demo`, E07xx); alike: mutants whose executor run shows the correct task's state after every step, in the world's words (relations, hand, drawers), which no demonstration can tell apart");
    }
    out.push_str(". FSA=0: the final state differs from the correct task's; LV-FSA=0: LongVIL's evaluate.py says so (`eval programs --compat longvil`); LV-drop: it raises on the pair and its batch mode drops it.");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FileEntry;

    fn entry(file: &str, kind: Option<&str>) -> FileEntry {
        FileEntry {
            file: file.into(),
            kind: kind.map(str::to_string),
            step: None,
            description: kind.map(|k| format!("a {k} mutant")),
        }
    }

    fn mutant(errors: &[Code], warnings: usize, same_final_state: bool) -> MutantOutcome {
        MutantOutcome {
            alike: false,
            errors: errors.to_vec(),
            errors_with_demo: None,
            warnings,
            same_final_state,
            longvil_same: Some(same_final_state),
            longvil_dropped: false,
        }
    }

    #[test]
    fn a_tally_counts_each_mutant_once_per_group_and_flags_correct_tasks() {
        let task = TaskEntry {
            id: "t".into(),
            level: 1,
            class: "blockmanipulation".into(),
            actions: 2,
            task: entry("t/task.json", None),
            mutants: vec![
                entry("t/mutants/a.json", Some("wrong_target")),
                entry("t/mutants/b.json", Some("wrong_target")),
                entry("t/mutants/c.json", Some("missing_step")),
            ],
            demo: None,
            demo_wrong: None,
        };
        let code = |s| Code::parse(s).unwrap_or_else(|| panic!("no code {s}"));
        let outcome = TaskOutcome {
            demo_rejected: false,
            errors: vec![code("E0301")],
            errors_with_demo: None,
            warnings: 0,
            seconds: 0.5,
            mutants: vec![
                // Two errors of one group and one of another.
                mutant(&[code("E0301"), code("E0301"), code("E0502")], 0, false),
                // Not caught, with a warning.
                mutant(&[], 1, false),
                // Not caught, and the same final state: an equivalent program.
                mutant(&[], 0, true),
            ],
        };
        let mut tally = Tally::default();
        tally.add(&task, outcome);
        assert_eq!((tally.correct.n, tally.correct.caught), (1, 1));
        assert_eq!(tally.flagged, ["t/task.json: E0301"]);
        assert_eq!(tally.correct_seconds, 0.5);
        let wrong = &tally.rows["wrong_target"];
        assert_eq!((wrong.n, wrong.caught, wrong.warned), (2, 1, 1));
        assert_eq!(wrong.groups.get("E03"), Some(&1));
        assert_eq!(wrong.groups.get("E05"), Some(&1));
        assert_eq!((wrong.fsa_differs, wrong.longvil_fsa_differs), (2, 2));
        assert_eq!(wrong.missed, ["t/mutants/b.json: a wrong_target mutant"]);
        let missing = &tally.rows["missing_step"];
        assert_eq!((missing.n, missing.caught, missing.fsa_differs), (1, 0, 0));
        assert!(
            missing.missed[0].ends_with("(same final state as the task: an equivalent program)")
        );
        // The table has a row per error type and the totals.
        let text = table(&tally.correct, &tally.rows);
        assert!(
            text.lines().any(|l| l.starts_with("wrong_target")),
            "{text}"
        );
        assert!(
            text.lines()
                .any(|l| l.starts_with("all mutants") && l.contains(" 3 ")),
            "{text}"
        );
    }

    #[test]
    fn every_stage_has_a_column() {
        for c in Code::ALL {
            let g = group_of(*c);
            assert!(
                g == "E07" || GROUPS.iter().any(|(name, _)| *name == g),
                "{c:?} in {g}"
            );
        }
    }
}
