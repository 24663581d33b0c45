//! `grasp bench`: parse + resolve + typecheck of one file, repeated, on one
//! core. Reports tasks per second and the median and p95 time per task.

use crate::input::{self, Loaded};
use grasp_compiler::{InputFormat, Session};
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

pub fn run(path: &Path, iterations: usize, from: Option<InputFormat>) -> ExitCode {
    let mut session = Session::new();
    let (file, format) = match input::load(&mut session, path, from) {
        Ok(Loaded::Source { file, format }) => (file, format),
        Ok(Loaded::Diagnosed(d)) => {
            eprintln!("error: {}", d.message);
            return ExitCode::from(1);
        }
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let first = session.compile(file, format);
    if first.has_errors() {
        eprintln!("error: {} does not check; benchmark a file without errors", path.display());
        return ExitCode::from(1);
    }
    let iterations = iterations.max(10);
    // Warm up caches and the stdlib parse.
    for _ in 0..iterations.min(200) {
        std::hint::black_box(session.compile(file, format));
    }
    let mut times = Vec::with_capacity(iterations);
    let start = Instant::now();
    for _ in 0..iterations {
        let t = Instant::now();
        let out = session.compile(file, format);
        std::hint::black_box(&out);
        times.push(t.elapsed().as_nanos() as f64 / 1000.0);
    }
    let total = start.elapsed().as_secs_f64();
    times.sort_by(f64::total_cmp);
    let pct = |p: f64| {
        let i = ((times.len() as f64 - 1.0) * p).round() as usize;
        times.get(i).copied().unwrap_or(0.0)
    };
    println!(
        "{}: {} plan steps, {} code steps; {} runs of parse + resolve + typecheck",
        path.display(),
        first.program.plan.len(),
        first.program.code.len(),
        iterations
    );
    println!(
        "{:.0} tasks/s on one core; median {:.1} µs, p95 {:.1} µs per task",
        iterations as f64 / total,
        pct(0.5),
        pct(0.95)
    );
    ExitCode::SUCCESS
}
