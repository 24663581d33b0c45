//! `grasp run --backend sim` and `grasp replay`: the physics backend on the
//! command line (printing, files, timing); the simulation itself is
//! `grasp_runtime::sim`.

use crate::{emit, OutputFormat};
use grasp_compiler::diagnostic::Diagnostic;
use grasp_compiler::ir::Program;
use grasp_compiler::Session;
use grasp_runtime::exec::{self, final_state_json};
use grasp_runtime::metrics::{d_dtw, Trajectory, Weights};
use grasp_runtime::sim::replay::{self, ReplayOptions, ReplayRun};
use grasp_runtime::sim::{self, Finding, FindingKind, SimFailure, SimOptions, SimRun};
use grasp_verify::{Compile, CompileOptions};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// The files and modes of `run --backend sim`.
#[derive(Debug, Clone, Default)]
pub struct SimArgs {
    pub trajectory: Option<PathBuf>,
    pub svg: Option<PathBuf>,
    /// Time this many runs instead of printing the state.
    pub bench: Option<usize>,
}

/// The trajectory file: one pose per line.
pub fn trajectory_json(t: &Trajectory) -> String {
    let mut out = String::from("{\"poses\": [\n");
    for (i, p) in t.poses.iter().enumerate() {
        let line = serde_json::to_string(p).unwrap_or_default();
        out.push_str("  ");
        out.push_str(&line);
        out.push_str(if i + 1 < t.poses.len() { ",\n" } else { "\n" });
    }
    out.push_str("]}\n");
    out
}

fn write_file(path: &Path, text: &str) -> Result<(), ExitCode> {
    std::fs::write(path, text).map_err(|e| {
        errln!("error: cannot write `{}`: {e}", path.display());
        ExitCode::from(2)
    })
}

fn finding_json(f: &Finding) -> Value {
    json!({
        "step": f.step,
        "kind": match f.kind() {
            FindingKind::Diverged => "diverged",
            FindingKind::ArmCollision => "arm_collision",
        },
        "message": f.message(),
    })
}

/// Report a run that could not go on, as the symbolic backend does.
fn report_failure(
    session: &Session,
    program: &Program,
    failure: &SimFailure,
    format: OutputFormat,
) {
    if let SimFailure::Symbolic(f) = failure {
        if format == OutputFormat::Human {
            out!("{}", exec::render_failure(program, f));
        }
    }
    match failure.diagnostic() {
        Some(d) => emit(session, &[d], format),
        None if format == OutputFormat::Json => {
            outln!(
                "{}",
                json!({"error": failure.message(), "step": failure.step()})
            );
        }
        None => errln!("error: {}", failure.message()),
    }
}

/// `run --backend sim` on a checked program.
pub fn run(session: &Session, program: &Program, format: OutputFormat, args: &SimArgs) -> ExitCode {
    let opts = SimOptions::default();
    if let Some(n) = args.bench {
        return bench(session, program, format, n.max(1), &opts);
    }
    let result = match sim::run(program, &opts) {
        Ok(r) => r,
        Err(failure) => {
            report_failure(session, program, &failure, format);
            return ExitCode::from(1);
        }
    };
    if let Some(path) = &args.trajectory {
        if let Err(code) = write_file(path, &trajectory_json(&result.trajectory)) {
            return code;
        }
    }
    if let Some(path) = &args.svg {
        if let Err(code) = write_file(path, &sim::svg::render(program, &result)) {
            return code;
        }
    }
    if format == OutputFormat::Json {
        let state = run_json(program, &result);
        outln!(
            "{}",
            serde_json::to_string_pretty(&state).unwrap_or_default()
        );
    } else {
        out!("{}", render_human(program, &result));
        // The findings again as diagnostics, at the code they are about.
        let diags: Vec<Diagnostic> = result
            .findings
            .iter()
            .filter_map(Finding::diagnostic)
            .collect();
        emit(session, &diags, OutputFormat::Human);
    }
    if result.findings.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// The JSON of a run: the final state, whether it agrees, the findings,
/// what was left to the symbolic executor, and the physics' steps and time.
fn run_json(program: &Program, result: &SimRun) -> Value {
    let mut state = final_state_json(program, &result.final_world);
    if let Value::Object(map) = &mut state {
        map.insert("agrees_with_symbolic".into(), Value::Bool(result.agrees()));
        map.insert(
            "findings".into(),
            Value::Array(result.findings.iter().map(finding_json).collect()),
        );
        map.insert(
            "symbolic_only".into(),
            Value::Array(
                result
                    .symbolic_only
                    .iter()
                    .map(|(step, _, message)| json!({"step": step, "message": message}))
                    .collect(),
            ),
        );
        map.insert(
            "sim".into(),
            json!({"steps": result.sim_steps, "seconds": (result.sim_time * 1e6).round() / 1e6}),
        );
    }
    state
}

/// The run in words: each step with its findings and what it left to the
/// symbolic executor, the final facts, and the verdict.
fn render_human(program: &Program, r: &SimRun) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    for s in &r.symbolic.steps {
        let _ = writeln!(out, "step {}: {}", s.number, s.headline(program));
        for f in r.findings.iter().filter(|f| f.step == s.number) {
            let _ = writeln!(out, "    finding: {}", f.message());
        }
        for (_, _, m) in r.symbolic_only.iter().filter(|(n, _, _)| *n == s.number) {
            let _ = writeln!(out, "    symbolic only: {m}");
        }
    }
    for f in r.findings.iter().filter(|f| f.step == 0) {
        let _ = writeln!(out, "finding: {}", f.message());
    }
    out.push_str("final state (simulated):\n");
    let facts = exec::facts(program, &r.final_world);
    if facts.is_empty() {
        out.push_str("    (no facts)\n");
    }
    for f in facts {
        let _ = writeln!(out, "    {f}");
    }
    let _ = writeln!(
        out,
        "simulated {:.2} s in {} physics steps; {}",
        r.sim_time,
        r.sim_steps,
        match r.diverged_at {
            None => "agrees with the symbolic executor".to_string(),
            Some(s) => format!("diverges from the symbolic executor at step {s}"),
        }
    );
    out
}

/// `--bench N`: time `n` runs and print their median wall time with the
/// simulated time and steps.
fn bench(
    session: &Session,
    program: &Program,
    format: OutputFormat,
    n: usize,
    opts: &SimOptions,
) -> ExitCode {
    let mut walls = Vec::with_capacity(n);
    let mut last = None;
    for _ in 0..n {
        let t0 = Instant::now();
        let r = sim::run(program, opts);
        walls.push(t0.elapsed().as_secs_f64());
        match r {
            Ok(r) => last = Some(r),
            Err(failure) => {
                report_failure(session, program, &failure, format);
                return ExitCode::from(1);
            }
        }
    }
    let Some(r) = last else {
        return ExitCode::from(1);
    };
    walls.sort_by(f64::total_cmp);
    let median = walls.get(walls.len() / 2).copied().unwrap_or(0.0);
    print_bench(program, &r, n, median, format);
    ExitCode::SUCCESS
}

/// The timing of `--bench`: the last run's simulated seconds and steps, the
/// median wall time of `n` runs, and the rates they make.
fn print_bench(program: &Program, r: &SimRun, n: usize, median: f64, format: OutputFormat) {
    let steps_per_s = if median > 0.0 {
        r.sim_steps as f64 / median
    } else {
        0.0
    };
    let rtf = if median > 0.0 {
        r.sim_time / median
    } else {
        0.0
    };
    let name = program.name.as_deref().unwrap_or("program");
    if format == OutputFormat::Json {
        outln!(
            "{}",
            json!({
                "program": name,
                "code_steps": program.code.len(),
                "runs": n,
                "sim_seconds": r.sim_time,
                "sim_steps": r.sim_steps,
                "wall_ms_per_program": median * 1000.0,
                "steps_per_second": steps_per_s,
                "real_time_factor": rtf,
                "agrees_with_symbolic": r.agrees(),
            })
        );
    } else {
        outln!(
            "{name}: {} code steps, {:.2} simulated s, {} physics steps; wall {:.1} ms per program (median of {n}); {:.0} steps/s; {:.0}× real time; {}",
            program.code.len(),
            r.sim_time,
            r.sim_steps,
            median * 1000.0,
            steps_per_s,
            rtf,
            if r.agrees() { "agrees with the symbolic executor" } else { "diverges from the symbolic executor" }
        );
    }
}

/// The options of `grasp replay`.
#[derive(Debug, Clone)]
pub struct ReplayArgs {
    pub actions: PathBuf,
    pub scene: PathBuf,
    pub skip_repeated: bool,
    pub trajectory: Option<PathBuf>,
    pub reference: Option<PathBuf>,
    pub format: OutputFormat,
}

/// Compile the scene file (names and types must check; the plan is not
/// verified: only the scene is used).
fn compile_scene(session: &mut Session, path: &Path) -> Result<grasp_compiler::Output, ExitCode> {
    let (file, format) =
        crate::load_source(session, path, None, OutputFormat::Human).map_err(|f| f.exit_code())?;
    let opts = CompileOptions {
        verify: false,
        ..CompileOptions::default()
    };
    let out = session.compile_parsed(session.import(file, format, None), opts);
    if out.diagnostics.iter().any(|d| d.is_error()) {
        emit(session, &out.diagnostics, OutputFormat::Human);
        return Err(ExitCode::from(1));
    }
    Ok(out)
}

/// `grasp replay ACTIONS --scene FILE`.
pub fn replay_cmd(args: &ReplayArgs) -> ExitCode {
    let mut session = Session::new();
    let out = match compile_scene(&mut session, &args.scene) {
        Ok(o) => o,
        Err(code) => return code,
    };
    let reference = match args.reference.as_deref().map(read_reference).transpose() {
        Ok(r) => r,
        Err(code) => return code,
    };
    let program = &out.program;
    let run = match replay_file(program, args) {
        Ok(r) => r,
        Err(code) => return code,
    };
    if let Some(path) = &args.trajectory {
        if let Err(code) = write_file(path, &trajectory_json(&run.trajectory)) {
            return code;
        }
    }
    let score = match reference.as_ref().map(|r| score(&run, r)).transpose() {
        Ok(s) => s,
        Err(code) => return code,
    };
    print_replay(program, &run, score, args.format);
    if run.findings.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// The reference trajectory of `--ref`.
fn read_reference(path: &Path) -> Result<Trajectory, ExitCode> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        errln!("error: cannot read `{}`: {e}", path.display());
        ExitCode::from(2)
    })?;
    Trajectory::from_json_str(&text).map_err(|e| {
        errln!("error: `{}` is not a trajectory: {e}", path.display());
        ExitCode::from(1)
    })
}

/// Replay the actions file on the arm in the scene of `program`; an error
/// names the actions file, or the scene file when it is about the scene.
fn replay_file(program: &Program, args: &ReplayArgs) -> Result<ReplayRun, ExitCode> {
    let file = std::fs::File::open(&args.actions).map_err(|e| {
        errln!("error: cannot read `{}`: {e}", args.actions.display());
        ExitCode::from(2)
    })?;
    let opts = ReplayOptions {
        skip_repeated: args.skip_repeated,
        ..ReplayOptions::default()
    };
    replay::replay(program, std::io::BufReader::new(file), &opts).map_err(|e| {
        // Line 0: not about an action row but about the scene itself.
        let path = if e.line == 0 {
            &args.scene
        } else {
            &args.actions
        };
        errln!("error: {}: {}", path.display(), e.message());
        ExitCode::from(1)
    })
}

/// D_DTW of the replay's trajectory against `reference`.
fn score(run: &ReplayRun, reference: &Trajectory) -> Result<f64, ExitCode> {
    match d_dtw(
        &run.trajectory.to_poses(),
        &reference.to_poses(),
        Weights::PAPER,
    ) {
        Ok(d) => Ok(d.d),
        Err(e) => {
            errln!("error: cannot score against the reference: {e}");
            Err(ExitCode::from(1))
        }
    }
}

/// What the replay did, as JSON or in words.
fn print_replay(program: &Program, run: &ReplayRun, score: Option<f64>, format: OutputFormat) {
    if format == OutputFormat::Json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "actions": run.actions,
                "skipped": run.skipped,
                "poses": run.trajectory.poses.len(),
                "sim_steps": run.sim_steps,
                "d_dtw": score,
                "findings": run.findings.iter().map(finding_json).collect::<Vec<_>>(),
                "final_state": final_state_json(program, &run.final_world),
            }))
            .unwrap_or_default()
        );
    } else {
        outln!(
            "replayed {} actions ({} skipped as repeats): {} poses, {} physics steps",
            run.actions,
            run.skipped,
            run.trajectory.poses.len(),
            run.sim_steps
        );
        if let Some(d) = score {
            outln!("D_DTW against the reference: {d:.6}");
        }
        for f in &run.findings {
            outln!("finding: {}", f.message());
        }
    }
}
