//! `grasp bench`: the whole check of one file (parse, resolve, typecheck
//! and, unless `--no-verify`, verify), repeated on one core. Reports tasks
//! per second, the median and p95 time per task and the share spent in z3.

use crate::input::{self, Loaded};
use grasp_compiler::driver::CompileOptions;
use grasp_compiler::{InputFormat, Session};
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

pub fn run(path: &Path, iterations: usize, from: Option<InputFormat>, verify: bool) -> ExitCode {
    let opts = CompileOptions {
        verify,
        ..CompileOptions::default()
    };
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
