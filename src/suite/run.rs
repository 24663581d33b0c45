//! `grasp bench-suite run`: check every file of a suite (the library's
//! `grasp_suite::check`) with a progress bar, and print the detection table.

use grasp_suite::check::{check_suite, read_manifest, table, Tally};
use grasp_suite::Manifest;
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

/// `grasp bench-suite run`: every file of the suite checked (on `jobs`
/// threads), the detection table printed, exit 1 on a false alarm.
pub fn run(
    dir: &Path,
    format: Format,
    explain: bool,
    progress: bool,
    jobs: usize,
    with_demo: bool,
) -> ExitCode {
    let manifest = match read_manifest(dir) {
        Ok(m) => m,
        Err(e) => {
            errln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let total: usize = manifest.tasks.iter().map(|t| 1 + t.mutants.len()).sum();
    let bar = Progress {
        on: progress && std::io::stderr().is_terminal(),
        total,
        start: Instant::now(),
        done: AtomicUsize::new(0),
    };
    let start = Instant::now();
    let tally = match check_suite(dir, &manifest, jobs, with_demo, &|| bar.tick()) {
        Ok(t) => t,
        Err(e) => {
            bar.finish();
            errln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    bar.finish();
    let seconds = start.elapsed().as_secs_f64();
    match format {
        Format::Json => print_json(&manifest, &tally, seconds, with_demo),
        Format::Human => print_human(&manifest, &tally, seconds, with_demo, explain),
    }
    for f in &tally.flagged {
        errln!("false alarm: {f}");
    }
    if tally.correct.caught > 0 || tally.correct.caught_with_demo.unwrap_or(0) > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// The detection table as JSON: the files, the time, the correct tasks and
/// every mutant row.
fn print_json(manifest: &Manifest, tally: &Tally, seconds: f64, with_demo: bool) {
    let (correct, rows) = (&tally.correct, &tally.rows);
    let files = tally.files();
    let json = serde_json::json!({
        "seed": manifest.seed,
        "files": files,
        "seconds": seconds,
        "jobs": tally.jobs,
        "files_per_second": files as f64 / seconds.max(1e-9),
        "correct": {
            "n": correct.n,
            "flagged": correct.caught,
            "warned": correct.warned,
            "flagged_with_demo": correct.caught_with_demo,
            "demonstrations_not_used": with_demo.then_some(tally.rejected.len()),
            "seconds": tally.correct_seconds,
            "tasks_per_second": correct.n as f64 / tally.correct_seconds.max(1e-9),
        },
        "mutants": rows,
    });
    outln!(
        "{}",
        serde_json::to_string_pretty(&json).unwrap_or_default()
    );
}

/// The detection table, the throughput, the demonstrations and (with
/// `--explain`) every mutant not caught.
fn print_human(manifest: &Manifest, tally: &Tally, seconds: f64, with_demo: bool, explain: bool) {
    let (correct, rows, rejected, jobs) =
        (&tally.correct, &tally.rows, &tally.rejected, tally.jobs);
    let (mutants, files) = (tally.mutants(), tally.files());
    outln!("{}", table(correct, rows));
    outln!(
        "{files} files ({} tasks, {mutants} mutants) in {seconds:.2} s on {jobs} thread{}: {:.0} files/s; the {} correct tasks alone {:.0} tasks/s per thread (parse → verify)",
        correct.n,
        if jobs == 1 { "" } else { "s" },
        files as f64 / seconds.max(1e-9),
        correct.n,
        correct.n as f64 / tally.correct_seconds.max(1e-9)
    );
    let planted = manifest
        .tasks
        .iter()
        .filter(|t| t.demo_wrong.is_some())
        .count();
    if with_demo && planted > 0 {
        outln!("{planted} demonstrations were given one wrong fact (`generate --demo-wrong`)");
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
        for (kind, row) in rows {
            for m in &row.missed {
                outln!("not caught ({kind}): {m}");
            }
            for m in &row.missed_with_demo {
                outln!("not caught with the demonstration ({kind}): {m}");
            }
        }
    }
}
