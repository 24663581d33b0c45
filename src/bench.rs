//! `grasp bench`: the whole check of one file (parse, resolve, typecheck
//! and, unless `--no-verify`, verify), repeated on one core. Reports tasks
//! per second, the median and p95 time per task and the share spent in z3.

use crate::input::{self, Loaded};
use grasp_compiler::{InputFormat, Session};
use grasp_verify::{Compile, CompileOptions};
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

/// Import + check (and verify) every input file under a directory, as the
/// corpus test does; report files per second.
fn run_dir(dir: &Path, iterations: usize, opts: CompileOptions) -> ExitCode {
    fn walk(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return;
        };
        let mut entries: Vec<_> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(&p, out);
            } else {
                out.push(p);
            }
        }
    }
    let mut paths = Vec::new();
    walk(dir, &mut paths);
    let inputs: Vec<(String, String, InputFormat)> = paths
        .iter()
        .filter_map(|p| {
            let text = std::fs::read_to_string(p).ok()?;
            let name = p.display().to_string();
            let format = grasp_compiler::import::detect(&name, &text)?;
            Some((name, text, format))
        })
        .collect();
    if inputs.is_empty() {
        errln!("error: no input files under `{}`", dir.display());
        return ExitCode::from(2);
    }
    let bytes: usize = inputs.iter().map(|(_, t, _)| t.len()).sum();
    let rounds = iterations.clamp(1, 50);
    let start = Instant::now();
    for _ in 0..rounds {
        for (name, text, format) in &inputs {
            let mut session = Session::new();
            let f = session.add_file(name.clone(), text.clone());
            std::hint::black_box(session.compile_with(f, *format, opts));
        }
    }
    let secs = start.elapsed().as_secs_f64();
    let files = (inputs.len() * rounds) as f64;
    outln!(
        "{}: {} input files ({:.1} MB), {rounds} rounds of import + check{}",
        dir.display(),
        inputs.len(),
        bytes as f64 / 1e6,
        if opts.verify { " + verify" } else { "" }
    );
    outln!(
        "{:.0} files/s on one core; {:.2} ms per file",
        files / secs,
        1000.0 * secs / files
    );
    ExitCode::SUCCESS
}

pub fn run(path: &Path, iterations: usize, from: Option<InputFormat>, verify: bool) -> ExitCode {
    let opts = CompileOptions {
        verify,
        ..CompileOptions::default()
    };
    if path.is_dir() {
        return run_dir(path, iterations, opts);
    }
    let mut session = Session::new();
    let (file, format) = match input::load(&mut session, path, from) {
        Ok(Loaded::Source { file, format }) => (file, format),
        Ok(Loaded::Diagnosed(d)) => {
            errln!("error: {}", d.message);
            return ExitCode::from(1);
        }
        Err(e) => {
            errln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let first = session.compile_with(file, format, opts);
    if first.has_errors() {
        errln!(
            "error: {} does not check; benchmark a file without errors",
            path.display()
        );
        return ExitCode::from(1);
    }
    let iterations = iterations.max(10);
    // Warm up caches and the stdlib parse.
    for _ in 0..iterations.min(200) {
        std::hint::black_box(session.compile_with(file, format, opts));
    }
    let mut times = Vec::with_capacity(iterations);
    let mut solver = std::time::Duration::ZERO;
    let start = Instant::now();
    for _ in 0..iterations {
        let t = Instant::now();
        let out = session.compile_with(file, format, opts);
        times.push(t.elapsed().as_nanos() as f64 / 1000.0);
        solver += out.stats.solver_time;
        std::hint::black_box(&out);
    }
    let total = start.elapsed().as_secs_f64();
    times.sort_by(f64::total_cmp);
    let pct = |p: f64| {
        let i = ((times.len() as f64 - 1.0) * p).round() as usize;
        times.get(i).copied().unwrap_or(0.0)
    };
    let stages = if verify {
        "parse + resolve + typecheck + verify"
    } else {
        "parse + resolve + typecheck"
    };
    outln!(
        "{}: {} plan steps, {} code steps, {} solver queries; {} runs of {stages}",
        path.display(),
        first.program.plan.len(),
        first.program.code.len(),
        first.stats.queries,
        iterations
    );
    outln!(
        "{:.0} tasks/s on one core; median {:.1} µs, p95 {:.1} µs per task",
        iterations as f64 / total,
        pct(0.5),
        pct(0.95)
    );
    if verify {
        outln!(
            "z3 (check-sat calls): {:.0}% of the time",
            100.0 * solver.as_secs_f64() / total
        );
    }
    ExitCode::SUCCESS
}
