//! `grasp bench-suite run`: check every file of a suite and tabulate what
//! the verifier caught.

use super::{FileEntry, Manifest, MANIFEST_FORMAT};
use grasp_compiler::codes::{Code, Stage};
use grasp_compiler::diagnostic::Severity;
use grasp_compiler::{InputFormat, Output, Session};
use grasp_runtime::metrics::programs::score;
use grasp_verify::{Compile, CompileOptions};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

#[derive(Clone, Copy, Debug, clap::ValueEnum, PartialEq, Eq)]
pub enum Format {
    Human,
    Json,
}

/// The code groups of the table, in column order.
const GROUPS: [(&str, &str); 6] = [
    ("E01-E02", "syntax, names, types"),
    ("E03", "preconditions"),
    ("E04", "spatial consistency"),
    ("E05", "plan-code consistency"),
    ("E06", "demonstrations"),
    ("U", "not verified"),
];

fn group_of(code: Code) -> &'static str {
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

#[derive(Default, Debug, serde::Serialize)]
struct Row {
    n: usize,
    /// At least one error.
    caught: usize,
    /// Warnings but no error.
    warned: usize,
    /// Mutants with an error in the group, per group.
    groups: BTreeMap<&'static str, usize>,
    /// The final state differs from the correct task's (FSA = 0): what the
    /// reference-based metrics see.
    fsa_differs: usize,
    /// LongVIL's own FSA (`evaluate.py`, `--compat longvil`) is 0.
    longvil_fsa_differs: usize,
    /// At least one error when checked against the task's demonstration
    /// too (`run --demo`).
    #[serde(skip_serializing_if = "Option::is_none")]
    caught_with_demo: Option<usize>,
    /// Mutants whose run shows, after every step, the correct task's
    /// state in the world's words: no demonstration can tell them apart.
    #[serde(skip_serializing_if = "Option::is_none")]
    alike: Option<usize>,
    /// Pairs LongVIL's evaluator would drop (it raises on them).
    longvil_dropped: usize,
    #[serde(skip)]
    missed: Vec<String>,
    /// Not caught even with the demonstration (`run --demo`).
    #[serde(skip)]
    missed_with_demo: Vec<String>,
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

fn check(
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
    task: &super::TaskEntry,
    bar: &Progress,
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
    let reference = check(&mut session, dir, &task.task, demo.as_ref())?;
    let seconds = t0.elapsed().as_secs_f64();
    bar.tick();
    let ref_lines = grasp_runtime::eval::code_lines(&reference.output);
    let ref_observed = demo
        .as_ref()
        .and_then(|_| observable(&reference.output.program));
    let mut mutants = Vec::new();
    for m in &task.mutants {
        let c = check(&mut session, dir, m, demo.as_ref())?;
        bar.tick();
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

struct Progress {
    on: bool,
    total: usize,
    start: Instant,
    done: AtomicUsize,
}

impl Progress {
    fn tick(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if !self.on || (done % 16 != 0 && done != self.total) {
            return;
        }
        let width = 30;
        let filled = (done * width).checked_div(self.total).unwrap_or(width);
        let rate = done as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
        let mut err = std::io::stderr().lock();
        use std::io::Write as _;
        let _ = write!(
            err,
            "\r[{}{}] {done}/{} files  {rate:.0} files/s ",
            "=".repeat(filled),
            " ".repeat(width - filled),
            self.total
        );
        let _ = err.flush();
    }

    fn finish(&self) {
        if self.on {
            errln!("\r{}\r", " ".repeat(70));
        }
    }
}

pub fn run(
    dir: &Path,
    format: Format,
    explain: bool,
    progress: bool,
    jobs: usize,
    with_demo: bool,
) -> ExitCode {
    let path = dir.join("suite.json");
    let manifest: Manifest = match std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read `{}`: {e} (is it a directory written by `grasp bench-suite generate`?)", path.display()))
        .and_then(|t| {
            serde_json::from_str(&t).map_err(|e| format!("`{}` is not a suite manifest: {e}", path.display()))
        }) {
        Ok(m) => m,
        Err(e) => {
            errln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if manifest.format != MANIFEST_FORMAT {
        errln!(
            "error: `{}` is a manifest of format `{}`; this grasp reads `{MANIFEST_FORMAT}`",
            path.display(),
            manifest.format
        );
        return ExitCode::from(2);
    }
    let total: usize = manifest.tasks.iter().map(|t| 1 + t.mutants.len()).sum();
    let bar = Progress {
        on: progress && std::io::stderr().is_terminal(),
        total,
        start: Instant::now(),
        done: AtomicUsize::new(0),
    };
    let jobs = jobs.max(1).min(manifest.tasks.len().max(1));
    let start = Instant::now();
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
                        mine.push((i, check_task(dir, task, &bar, with_demo)));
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
    let mut correct = Row::default();
    let mut correct_time = 0.0;
    let mut rows: BTreeMap<String, Row> = BTreeMap::new();
    let mut flagged = Vec::new();
    let mut rejected: Vec<String> = Vec::new();
    for (task, outcome) in manifest.tasks.iter().zip(outcomes) {
        let outcome = match outcome {
            Some(Ok(o)) => o,
            Some(Err(e)) => {
                bar.finish();
                errln!("error: {e}");
                return ExitCode::from(2);
            }
            None => {
                bar.finish();
                errln!("error: internal error: task `{}` was not checked", task.id);
                return ExitCode::from(2);
            }
        };
        correct_time += outcome.seconds;
        if outcome.demo_rejected {
            rejected.push(task.demo.clone().unwrap_or_default());
        }
        correct.n += 1;
        if !outcome.errors.is_empty() {
            correct.caught += 1;
            flagged.push(format!(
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
            correct.warned += 1;
            flagged.push(format!("{}: warnings only", task.task.file));
        }
        if let Some(with) = &outcome.errors_with_demo {
            let n = correct.caught_with_demo.get_or_insert(0);
            if !with.is_empty() {
                *n += 1;
                if outcome.errors.is_empty() {
                    flagged.push(format!(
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
            let row = rows.entry(m.kind.clone().unwrap_or_default()).or_default();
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
    bar.finish();
    let seconds = start.elapsed().as_secs_f64();
    let mutants: usize = rows.values().map(|r| r.n).sum();
    let files = correct.n + mutants;
    match format {
        Format::Json => {
            let json = serde_json::json!({
                "seed": manifest.seed,
                "files": files,
                "seconds": seconds,
                "jobs": jobs,
                "files_per_second": files as f64 / seconds.max(1e-9),
                "correct": {
                    "n": correct.n,
                    "flagged": correct.caught,
                    "warned": correct.warned,
                    "flagged_with_demo": correct.caught_with_demo,
                    "demonstrations_not_used": with_demo.then_some(rejected.len()),
                    "seconds": correct_time,
                    "tasks_per_second": correct.n as f64 / correct_time.max(1e-9),
                },
                "mutants": rows,
            });
            outln!(
                "{}",
                serde_json::to_string_pretty(&json).unwrap_or_default()
            );
        }
        Format::Human => {
            outln!("{}", table(&correct, &rows));
            outln!(
                "{files} files ({} tasks, {mutants} mutants) in {seconds:.2} s on {jobs} thread{}: {:.0} files/s; the {} correct tasks alone {:.0} tasks/s per thread (parse → verify)",
                correct.n,
                if jobs == 1 { "" } else { "s" },
                files as f64 / seconds.max(1e-9),
                correct.n,
                correct.n as f64 / correct_time.max(1e-9)
            );
            let planted = manifest
                .tasks
                .iter()
                .filter(|t| t.demo_wrong.is_some())
                .count();
            if with_demo && planted > 0 {
                outln!(
                    "{planted} demonstrations were given one wrong fact (`generate --demo-wrong`)"
                );
            }
            if with_demo {
                outln!(
                    "{} of {} demonstrations have errors of their own (E06) and were not used{}",
                    rejected.len(),
                    correct.n,
                    if rejected.is_empty() {
                        String::new()
                    } else {
                        format!(": {}", rejected.join(", "))
                    }
                );
            }
            if explain {
                for (kind, row) in &rows {
                    for m in &row.missed {
                        outln!("not caught ({kind}): {m}");
                    }
                    for m in &row.missed_with_demo {
                        outln!("not caught with the demonstration ({kind}): {m}");
                    }
                }
            }
        }
    }
    for f in &flagged {
        errln!("false alarm: {f}");
    }
    if correct.caught > 0 || correct.caught_with_demo.unwrap_or(0) > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

fn pct(a: usize, n: usize) -> String {
    if n == 0 {
        "-".into()
    } else {
        format!("{:.0}%", 100.0 * a as f64 / n as f64)
    }
}

/// The detection table.
fn table(correct: &Row, rows: &BTreeMap<String, Row>) -> String {
    let mut out = String::new();
    let head: Vec<&str> = GROUPS.iter().map(|g| g.0).collect();
    let demo = correct.caught_with_demo.is_some();
    let demo_cells = |r: &Row| match r.caught_with_demo {
        Some(c) => format!(
            " {c:>6} {:>5} {:>5}",
            pct(c, r.n),
            r.alike.map_or(String::new(), |a| a.to_string())
        ),
        None => String::new(),
    };
    out.push_str(&format!(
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
    ));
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
    out.push_str("groups: ");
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
