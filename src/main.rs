//! `grasp`: the command line of the grasp compiler and verifier.
//!
//! Exit codes: 0 when no error was found (warnings allowed), 1 when any
//! error was found (or `fmt --check` found a file that is not canonical),
//! 2 for usage and I/O problems.

/// `print!` that ignores a closed stdout (`grasp … | head`) instead of
/// panicking.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout().lock(), $($arg)*);
    }};
}
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

/// `eprintln!` that ignores a closed stderr instead of panicking.
macro_rules! errln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

mod bench;
mod eval;
mod eval_demos;
mod eval_programs;
mod input;
mod repair;
mod sarif;
mod schema;
mod sim_cli;
mod suite;

use clap::{Parser, Subcommand, ValueEnum};
use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::{plural, render_human, to_json, Diagnostic, Severity};
use grasp_compiler::source::FileId;
use grasp_compiler::{InputFormat, Output, RunRefusal, Session};
use grasp_verify::solver::SolverOptions;
use grasp_verify::{Compile, CompileOptions};
use input::Loaded;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "grasp",
    version,
    about = "Compiler and verifier for robot task programs",
    long_about = "grasp parses robot task programs — hand-written grasp source or the task files \
                  a vision-language model writes — into one typed language, checks names, types \
                  and the alignment of plan and code, and reports every problem with its place \
                  in the file."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
#[command(defer = true)]
enum Command {
    /// Check files: syntax, names, types, plan/code alignment.
    ///
    /// Exits 0 when no error was found (warnings allowed), 1 when any error
    /// was found, 2 for usage or I/O problems.
    Check {
        /// grasp sources (`.grasp`) or LongVIL task files (`.json`).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// How to print diagnostics: `human` (stderr), `json` (one object
        /// per line on stdout) or `sarif` (one SARIF 2.1.0 log on stdout).
        #[arg(long, value_enum, default_value_t = OutputFormat::Human)]
        format: OutputFormat,
        /// Input format; by default taken from the file extension.
        #[arg(long, value_enum)]
        from: Option<FromFormat>,
        /// Stop after typechecking: do not run the verifier.
        #[arg(long)]
        no_verify: bool,
        /// Time limit of one solver query, in milliseconds; a query that
        /// runs out is reported as U0001, never as verified.
        #[arg(long, default_value_t = 2000, value_name = "MS")]
        timeout_ms: u64,
        /// Time limit of the whole verification of one file (encoding and
        /// every query), in milliseconds; what it leaves unverified is
        /// U0001, never verified.
        #[arg(long, default_value_t = grasp_verify::solver::DEFAULT_BUDGET_MS, value_name = "MS")]
        budget_ms: u64,
        /// Write every solver query as SMT-LIB into DIR, so a verdict can be
        /// reproduced with the `z3` command.
        #[arg(long, value_name = "DIR")]
        dump_smt: Option<PathBuf>,
        /// Make predicates outside the declared vocabulary errors in demos.
        #[arg(long)]
        strict: bool,
        /// The LongVIL task file a prediction belongs to: its objects and
        /// positions (a prediction alone gives only object names).
        #[arg(long, value_name = "TASK")]
        task: Option<PathBuf>,
        /// A demonstration of the task (Video2Demo JSON, or grasp source
        /// with a `demo`) as the specification of its plan: each step must
        /// do what the demonstration does, and leave the state it shows
        /// (E07xx).
        #[arg(long, value_name = "DEMO")]
        demo: Option<PathBuf>,
    },
    /// Print files in canonical form; for a task JSON file, the grasp
    /// program it becomes.
    Fmt {
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Print nothing; exit 1 when a file is not in canonical form.
        #[arg(long, conflicts_with = "write")]
        check: bool,
        /// Rewrite grasp sources in place (task JSON files are never
        /// rewritten).
        #[arg(long)]
        write: bool,
        #[arg(long, value_enum)]
        from: Option<FromFormat>,
        /// The task file of a LongVIL prediction.
        #[arg(long, value_name = "TASK")]
        task: Option<PathBuf>,
    },
    /// Print the grasp program an imported file (LongVIL task or
    /// prediction) becomes, in canonical form: what a pipeline's snapshot
    /// tests compare.
    Import {
        file: PathBuf,
        /// The task file of a LongVIL prediction.
        #[arg(long, value_name = "TASK")]
        task: Option<PathBuf>,
        #[arg(long, value_enum)]
        from: Option<FromFormat>,
    },
    /// Run a checked program and print its trace and final state.
    ///
    /// The symbolic backend is the reference semantics: `pick()` grasps the
    /// topmost object under the end-effector, `place()` releases onto the
    /// highest surface under it or into the container there. Programs that
    /// do not verify are refused unless `--unchecked` is given.
    Run {
        file: PathBuf,
        /// Where to run: `symbolic`, the state-transition executor, or
        /// `sim`, the physics simulation checked against it.
        #[arg(long, value_enum, default_value_t = Backend::Symbolic)]
        backend: Backend,
        /// `human`: the step-by-step trace and the final facts; `json`: the
        /// final state as one JSON object.
        #[arg(long, value_enum, default_value_t = OutputFormat::Human)]
        format: OutputFormat,
        /// Run even when verification finds errors (names and types must
        /// still check).
        #[arg(long)]
        unchecked: bool,
        #[arg(long, value_enum)]
        from: Option<FromFormat>,
        /// The task file of a LongVIL prediction.
        #[arg(long, value_name = "TASK")]
        task: Option<PathBuf>,
        /// With `--backend sim`: write the end-effector poses as
        /// `{"poses": [{"t", "position", "quaternion"}]}`.
        #[arg(long, value_name = "OUT.json")]
        trajectory: Option<PathBuf>,
        /// With `--backend sim`: draw a top view of the run (objects at the
        /// start and the end, the end-effector's path, step numbers).
        #[arg(long, value_name = "OUT.svg")]
        svg: Option<PathBuf>,
        /// With `--backend sim`: time N runs (default 5) and print simulated
        /// seconds, physics steps, wall ms per program, steps/s and the
        /// real-time factor.
        #[arg(long, value_name = "N", num_args = 0..=1, default_missing_value = "5")]
        bench: Option<usize>,
    },
    /// Print the long explanation of a diagnostic code, with an example.
    Explain {
        /// A code such as `E0201`.
        code: String,
    },
    /// Replay 7-D VLA action vectors (`dx,dy,dz,droll,dpitch,dyaw,gripper`,
    /// a JSON list of lists or CSV rows) on the simulated arm in a scene and
    /// write its end-effector trajectory.
    Replay {
        /// The actions: a JSON list of 7-number lists, or CSV rows.
        actions: PathBuf,
        /// A grasp file whose scene the arm works in.
        #[arg(long, value_name = "FILE")]
        scene: PathBuf,
        /// Skip an action equal to the previous one (∞-norm < 1e-6), as
        /// the VLA paper's executor does.
        #[arg(long)]
        skip_repeated: bool,
        /// Write the end-effector poses, one per action.
        #[arg(long, value_name = "OUT.json")]
        trajectory: Option<PathBuf>,
        /// Score the trajectory against this reference trajectory (D_DTW).
        #[arg(long = "ref", value_name = "REF.json")]
        reference: Option<PathBuf>,
        #[arg(long, value_enum, default_value_t = OutputFormat::Human)]
        format: OutputFormat,
    },
    /// Measure the throughput of `check` on one file (or on every input
    /// file under a directory), on one core.
    Bench {
        /// The file to compile repeatedly, or a directory of model output.
        file: PathBuf,
        /// How many compilations to time.
        #[arg(long, default_value_t = 2_000)]
        iterations: usize,
        /// Time parse + resolve + typecheck only.
        #[arg(long)]
        no_verify: bool,
        #[arg(long, value_enum)]
        from: Option<FromFormat>,
    },
    /// Score a policy's trajectories and actions against a reference (D_DTW, TCP-PI, TCP-VI, action similarity).
    #[command(subcommand)]
    Eval(eval::EvalCommand),
    /// Generate a LongVILBench-shaped suite with injected VLM errors, or
    /// run the verifier over one and print its detection table.
    #[command(subcommand, name = "bench-suite")]
    BenchSuite(suite::SuiteCommand),
    /// Print the JSON Schema of a structured output a model should be asked for.
    Schema {
        #[arg(value_enum)]
        kind: schema::SchemaArg,
    },
    /// Repair a LongVIL task's code with a model: send the diagnostics to an
    /// OpenAI-compatible endpoint, splice the corrected code in, re-check,
    /// until it checks or the rounds run out.
    ///
    /// Exits 0 when the result checks, 1 when errors remain after the last
    /// round, 2 for usage, configuration and endpoint problems.
    Repair(repair::RepairArgs),
    /// Ask a model for the code of a plan (objects and positions from a
    /// task file), then repair it like `grasp repair`.
    Generate(repair::GenerateArgs),
    /// Run the language server over stdin/stdout, for editors: the findings
    /// of `grasp check` as you type, hover, go to definition, symbols,
    /// formatting, quick fixes.
    Lsp,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum Backend {
    /// The symbolic state-transition executor.
    Symbolic,
    /// The physics simulation: a UR5e on a rapier3d tabletop, compared
    /// step by step with the symbolic executor.
    Sim,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum OutputFormat {
    Human,
    Json,
    /// SARIF 2.1.0 (`grasp check` only): one log of every file's findings
    /// on stdout, for code review in CI.
    Sarif,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum FromFormat {
    /// grasp source.
    Grasp,
    /// JSON model output: a LongVIL task or prediction, GPT-4V or
    /// Video2Demo, told apart by content.
    Longvil,
    /// Video2Demo state–action sequences (JSON).
    Video2demo,
    /// Demo2Code traces (`State N:` blocks of predicates).
    Demo2code,
    /// GPT-4V robotics task JSON (read leniently).
    Gpt4v,
}

impl From<FromFormat> for InputFormat {
    fn from(f: FromFormat) -> InputFormat {
        match f {
            FromFormat::Grasp => InputFormat::Grasp,
            FromFormat::Longvil => InputFormat::LongVil,
            FromFormat::Video2demo => InputFormat::Video2Demo,
            FromFormat::Demo2code => InputFormat::Demo2Code,
            FromFormat::Gpt4v => InputFormat::Gpt4v,
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // `GRASP_NO_FAST_PATHS=1`: every verdict from the solver, none from the
    // verifier's fast paths (`verify::fast`), to compare the two.
    if std::env::var_os("GRASP_NO_FAST_PATHS").is_some_and(|v| v != "0") {
        grasp_verify::fast::set_enabled(false);
    }
    // Deeply nested input is rejected by the parser, but the passes over the
    // tree recurse; a large stack keeps every accepted input far from the
    // limit. Small inputs cannot nest deep enough to need it, and a second
    // thread is dear to start (see `shallow`): they run on this one.
    if shallow(&cli.command) {
        return run(cli);
    }
    let worker = std::thread::Builder::new()
        .name("grasp".into())
        .stack_size(256 << 20)
        .spawn(move || run(cli));
    match worker.map(|h| h.join()) {
        Ok(Ok(code)) => code,
        _ => {
            errln!("error: internal error (this is a bug in grasp; please report it with the input file)");
            ExitCode::from(101)
        }
    }
}

/// The largest input (in bytes) that runs on the main thread: the depth of
/// any tree grasp builds from a file, and of every recursion over one, is at
/// most half its bytes (each level is an operator and an operand, or a pair
/// of brackets; a defined predicate unfolds into the text of other
/// definitions in the same file), and the parser caps nesting (E0104). A
/// release build needs about 1.2 KB of stack per level; the deepest 8 KB
/// program (13 bracket levels of 255-operand sums in a precondition the
/// verifier encodes) checks in a 3 MB stack, where the main thread has 8 MB.
/// A debug build's frames are several times larger.
const MAIN_THREAD_BYTES: u64 = if cfg!(debug_assertions) {
    1 << 10
} else {
    8 << 10
};

/// The main thread's stack the bound above is for: 8 MiB, the usual
/// default.
const MAIN_STACK: u64 = 8 << 20;

/// Whether `command` may run on the main thread: `grasp check` of files
/// (not standard input or a directory) no larger than `MAIN_THREAD_BYTES`,
/// with a main-thread stack of at least `MAIN_STACK`. Starting the worker
/// thread costs about 0.5 ms a process on this kind of machine (a fifth of
/// checking one task), and glibc's malloc grows a second thread's heap one
/// `mprotect` call at a time. Anything else runs on the worker, as before.
fn shallow(command: &Command) -> bool {
    let Command::Check {
        files, task, demo, ..
    } = command
    else {
        return false;
    };
    let small = |path: &PathBuf| {
        std::fs::metadata(path).is_ok_and(|m| m.is_file() && m.len() <= MAIN_THREAD_BYTES)
    };
    files.iter().chain(task).chain(demo).all(small) && main_stack_at_least(MAIN_STACK)
}

/// Whether the soft limit of the main thread's stack is at least `bytes`
/// (`getrlimit`; `false` where there is none to ask).
#[cfg(unix)]
fn main_stack_at_least(bytes: u64) -> bool {
    // `None`: unlimited.
    rustix::process::getrlimit(rustix::process::Resource::Stack)
        .current
        .is_none_or(|soft| soft >= bytes)
}

#[cfg(not(unix))]
fn main_stack_at_least(_bytes: u64) -> bool {
    false
}

/// Run the subcommand: one arm per command, each handing its arguments to
/// the function that does it.
fn run(cli: Cli) -> ExitCode {
    if let Command::Run {
        format: OutputFormat::Sarif,
        ..
    }
    | Command::Replay {
        format: OutputFormat::Sarif,
        ..
    } = &cli.command
    {
        errln!("error: `--format sarif` is for `grasp check`");
        return ExitCode::from(2);
    }
    match cli.command {
        Command::Check {
            files,
            format,
            from,
            no_verify,
            timeout_ms,
            budget_ms,
            dump_smt,
            strict,
            task,
            demo,
        } => {
            let opts = CompileOptions {
                verify: !no_verify,
                strict,
                solver: SolverOptions {
                    timeout_ms,
                    dump_smt: dump_smt.is_some(),
                    budget_ms,
                    deadline: None,
                },
            };
            check(
                &files,
                format,
                from,
                opts,
                dump_smt.as_deref(),
                task.as_deref(),
                demo.as_deref(),
            )
        }
        Command::Fmt {
            files,
            check,
            write,
            from,
            task,
        } => fmt(&files, check, write, from, task.as_deref()),
        Command::Import { file, task, from } => fmt(&[file], false, false, from, task.as_deref()),
        Command::Explain { code } => explain(&code),
        Command::Run {
            file,
            backend,
            format,
            unchecked,
            from,
            task,
            trajectory,
            svg,
            bench,
        } => run_program(
            &file,
            backend,
            format,
            unchecked,
            from,
            task.as_deref(),
            sim_cli::SimArgs {
                trajectory,
                svg,
                bench,
            },
        ),
        Command::Replay {
            actions,
            scene,
            skip_repeated,
            trajectory,
            reference,
            format,
        } => sim_cli::replay_cmd(&sim_cli::ReplayArgs {
            actions,
            scene,
            skip_repeated,
            trajectory,
            reference,
            format,
        }),
        Command::Bench {
            file,
            iterations,
            no_verify,
            from,
        } => bench::run(&file, iterations, from.map(Into::into), !no_verify),
        Command::Eval(c) => eval::run(c),
        Command::Schema { kind } => schema::run(kind),
        Command::Repair(args) => repair::run_repair(args),
        Command::Generate(args) => repair::run_generate(args),
        Command::BenchSuite(c) => suite::run(c),
        Command::Lsp => match grasp_lsp::run_stdio() {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                errln!("error: grasp lsp: {e}");
                ExitCode::from(1)
            }
        },
    }
}

fn color_stderr() -> bool {
    std::env::var_os("NO_COLOR").is_none() && std::io::stderr().is_terminal()
}

/// Print diagnostics in the chosen format.
fn emit(session: &Session, diags: &[Diagnostic], format: OutputFormat) {
    match format {
        OutputFormat::Human => {
            let text = render_human(&session.sources, diags, color_stderr(), 100);
            let _ = std::io::stderr().write_all(text.as_bytes());
        }
        OutputFormat::Json => {
            let mut out = std::io::stdout().lock();
            for d in diags {
                let _ = writeln!(out, "{}", to_json(&session.sources, d));
            }
        }
        // Collected by `check` and printed as one log at the end.
        OutputFormat::Sarif => {}
    }
}

fn count(diags: &[Diagnostic], sev: Severity) -> usize {
    diags.iter().filter(|d| d.severity == sev).count()
}

fn summary(out: &Output) -> String {
    let p = &out.program;
    let mut parts = vec![plural(p.objects.len(), "object")];
    if !p.plan.is_empty() {
        parts.push(plural(p.plan.len(), "plan step"));
    }
    if !p.code.is_empty() {
        parts.push(plural(p.code.len(), "code step"));
    }
    let demo_steps: usize = p.demos.iter().map(|d| d.steps.len()).sum();
    if demo_steps > 0 {
        parts.push(plural(demo_steps, "demo timestep"));
    }
    parts.join(", ")
}

/// Load the `--task` file into the session.
fn load_task(
    session: &mut Session,
    task: Option<&std::path::Path>,
) -> Result<Option<FileId>, ExitCode> {
    let Some(path) = task else { return Ok(None) };
    load_source(
        session,
        path,
        Some(InputFormat::LongVil),
        OutputFormat::Human,
    )
    .map(|(file, _)| Some(file))
    .map_err(Failed::exit_code)
}

/// `grasp check`: every file read and compiled (and compared with the
/// demonstration), its findings shown in `format`, then its verdict.
fn check(
    files: &[PathBuf],
    format: OutputFormat,
    from: Option<FromFormat>,
    opts: CompileOptions,
    dump_dir: Option<&std::path::Path>,
    task: Option<&std::path::Path>,
    demo: Option<&std::path::Path>,
) -> ExitCode {
    let mut session = Session::new();
    let task = match load_task(&mut session, task) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let mut io_error = false;
    let mut sarif_diags: Vec<Diagnostic> = Vec::new();
    // The demonstration: compiled and checked once, its own findings shown
    // first, then used as the specification of every file's plan.
    let demo = match demo {
        None => None,
        Some(path) => match load_demo(&mut session, path, opts, format) {
            Ok(out) => {
                if format == OutputFormat::Sarif {
                    sarif_diags.extend(out.diagnostics.iter().cloned());
                }
                Some(out)
            }
            Err(code) => return code,
        },
    };
    let mut any_error = demo.as_ref().is_some_and(|d| d.has_errors());
    for (i, path) in files.iter().enumerate() {
        // The last file's terms and outputs are left to the process's exit
        // (as a C compiler's driver leaves its trees): freeing them node by
        // node is about 4 % of a process that checks one task. Earlier
        // files' are freed, so a batch's memory stays that of one file.
        let last = i + 1 == files.len();
        let terms = last.then(grasp_verify::term::KeepAlive::new);
        let loaded = match input::load(&mut session, path, from.map(Into::into)) {
            Ok(l) => l,
            Err(e) => {
                errln!("error: {e}");
                io_error = true;
                continue;
            }
        };
        let (diags, out) = match loaded {
            Loaded::Diagnosed(d) => (vec![d], None),
            Loaded::Source { file, format: f } => {
                let mut out = session.compile_parsed(session.import(file, f, task), opts);
                if let Some(d) = &demo {
                    session.check_against_demo(&mut out, d);
                }
                if let Some(dir) = dump_dir {
                    if let Err(e) = dump_queries(dir, path, &out.smt2) {
                        errln!("error: {e}");
                        io_error = true;
                    }
                }
                (out.diagnostics.clone(), Some(out))
            }
        };
        emit(&session, &diags, format);
        if format == OutputFormat::Sarif {
            sarif_diags.extend(diags.iter().cloned());
        }
        any_error |= count(&diags, Severity::Error) > 0;
        if format == OutputFormat::Human {
            print_verdict(path, &diags, out.as_ref());
        }
        if last {
            std::mem::forget((terms, out, diags));
        }
    }
    if format == OutputFormat::Sarif {
        let log = sarif::log(&session.sources, &sarif_diags);
        outln!("{}", serde_json::to_string_pretty(&log).unwrap_or_default());
    }
    std::mem::forget((session, demo, sarif_diags));
    exit_code(any_error, io_error)
}

/// The demonstration `check --demo` compares every plan with, compiled
/// and checked, its findings shown; the exit code when it cannot be read.
fn load_demo(
    session: &mut Session,
    path: &std::path::Path,
    opts: CompileOptions,
    format: OutputFormat,
) -> Result<Output, ExitCode> {
    let (file, f) = load_source(session, path, None, format).map_err(Failed::exit_code)?;
    let out = session.compile_parsed(session.import(file, f, None), opts);
    emit(session, &out.diagnostics, format);
    Ok(out)
}

/// `FILE: 2 errors, 1 warning` on stderr, or `FILE: ok (…)` on stdout for a
/// file that compiled without errors.
fn print_verdict(path: &std::path::Path, diags: &[Diagnostic], out: Option<&Output>) {
    let name = path.display();
    let (errors, warnings) = (
        count(diags, Severity::Error),
        count(diags, Severity::Warning),
    );
    let w = if warnings > 0 {
        format!(", {}", plural(warnings, "warning"))
    } else {
        String::new()
    };
    if errors > 0 {
        errln!("{name}: {}{w}", plural(errors, "error"));
    } else if let Some(out) = out {
        outln!("{name}: ok ({}){w}", summary(out));
    }
}

/// `DIR/<file stem>-<n>.smt2`, one file per query, each starting with a
/// comment that names the property.
fn dump_queries(
    dir: &std::path::Path,
    input: &std::path::Path,
    queries: &[(String, String)],
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create `{}`: {e}", dir.display()))?;
    let stem = input
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("input");
    for (i, (_, text)) in queries.iter().enumerate() {
        let path = dir.join(format!("{stem}-{:03}.smt2", i + 1));
        std::fs::write(&path, text)
            .map_err(|e| format!("cannot write `{}`: {e}", path.display()))?;
    }
    Ok(())
}

fn exit_code(any_error: bool, io_error: bool) -> ExitCode {
    if io_error {
        ExitCode::from(2)
    } else if any_error {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// `grasp fmt` and `grasp import`: each file in canonical form, printed,
/// checked (`--check`) or rewritten (`--write`).
fn fmt(
    files: &[PathBuf],
    check: bool,
    write: bool,
    from: Option<FromFormat>,
    task: Option<&std::path::Path>,
) -> ExitCode {
    let mut session = Session::new();
    let task = match load_task(&mut session, task) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let mut any_error = false;
    let mut io_error = false;
    let mut not_canonical = Vec::new();
    for path in files {
        let (file, format, text) = match formatted(&mut session, path, from, task) {
            Ok(f) => f,
            Err(Failed::Input) => {
                any_error = true;
                continue;
            }
            Err(Failed::Io) => {
                io_error = true;
                continue;
            }
        };
        let original = session.sources.text(file);
        if check {
            if format != InputFormat::Grasp || text != original {
                not_canonical.push(path.display().to_string());
            }
        } else if write {
            if format != InputFormat::Grasp {
                errln!(
                    "error: {} is not grasp source; `fmt --write` rewrites only .grasp files",
                    path.display()
                );
                io_error = true;
            } else if text != original {
                if let Err(e) = std::fs::write(path, &text) {
                    errln!("error: cannot write `{}`: {e}", path.display());
                    io_error = true;
                }
            }
        } else {
            out!("{text}");
        }
    }
    for p in &not_canonical {
        if p.ends_with(".grasp") {
            errln!("{p}: not in canonical form (run `grasp fmt --write {p}`)");
        } else {
            errln!("{p}: not grasp source; `grasp import {p}` prints the grasp program it becomes");
        }
    }
    exit_code(any_error || !not_canonical.is_empty(), io_error)
}

/// Why a file was not read or formatted: its findings were shown
/// (`Input`), or it could not be read (`Io`).
enum Failed {
    Input,
    Io,
}

impl Failed {
    /// The exit code that says so: 1 for findings, 2 for a file not read.
    fn exit_code(self) -> ExitCode {
        match self {
            Failed::Input => ExitCode::from(1),
            Failed::Io => ExitCode::from(2),
        }
    }
}

/// A file read into the session: its id and its format. When it cannot be,
/// why is shown (the diagnostic, in `show`, or an `error:` line) and the
/// failure returned.
pub(crate) fn load_source(
    session: &mut Session,
    path: &std::path::Path,
    from: Option<InputFormat>,
    show: OutputFormat,
) -> Result<(FileId, InputFormat), Failed> {
    match input::load(session, path, from) {
        Ok(Loaded::Source { file, format }) => Ok((file, format)),
        Ok(Loaded::Diagnosed(d)) => {
            emit(session, std::slice::from_ref(&d), show);
            Err(Failed::Input)
        }
        Err(e) => {
            errln!("error: {e}");
            Err(Failed::Io)
        }
    }
}

/// A file read, imported and printed in canonical form: its id, its
/// format and the text. What the import assumed is said on stderr (the
/// program printed no longer shows it); syntax errors leave it unformatted.
fn formatted(
    session: &mut Session,
    path: &std::path::Path,
    from: Option<FromFormat>,
    task: Option<FileId>,
) -> Result<(FileId, InputFormat, String), Failed> {
    let (file, format) = load_source(session, path, from.map(Into::into), OutputFormat::Human)?;
    let parsed = session.import(file, format, task);
    let (errors, warnings): (Vec<Diagnostic>, Vec<Diagnostic>) = parsed
        .diagnostics
        .iter()
        .cloned()
        .partition(|d| d.is_error());
    if !errors.is_empty() {
        emit(session, &errors, OutputFormat::Human);
        errln!(
            "{}: not formatted: {}",
            path.display(),
            plural(errors.len(), "syntax error")
        );
        return Err(Failed::Input);
    }
    // Typographic quotes read as straight ones, states connected across a
    // gap in their numbering, a name matched approximately.
    if !warnings.is_empty() {
        emit(session, &warnings, OutputFormat::Human);
    }
    let text = if format == InputFormat::Grasp {
        let original = session.sources.text(file);
        grasp_compiler::fmt::format_file_with_source(&parsed.file, &parsed.comments, original)
    } else {
        grasp_compiler::fmt::format_file(&parsed.file, &parsed.comments)
    };
    Ok((file, format, text))
}

/// `grasp run`: the file compiled, not run on errors (verification errors
/// only with `--unchecked`), then run on the executor or the simulator.
fn run_program(
    path: &std::path::Path,
    backend: Backend,
    format: OutputFormat,
    unchecked: bool,
    from: Option<FromFormat>,
    task: Option<&std::path::Path>,
    sim_args: sim_cli::SimArgs,
) -> ExitCode {
    if backend != Backend::Sim
        && (sim_args.trajectory.is_some() || sim_args.svg.is_some() || sim_args.bench.is_some())
    {
        errln!("error: `--trajectory`, `--svg` and `--bench` need `--backend sim`");
        return ExitCode::from(2);
    }
    let mut session = Session::new();
    let task = match load_task(&mut session, task) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let (file, input_format) = match load_source(
        &mut session,
        path,
        from.map(Into::into),
        OutputFormat::Human,
    ) {
        Ok(loaded) => loaded,
        Err(failed) => return failed.exit_code(),
    };
    let out = session.compile_parsed(
        session.import(file, input_format, task),
        CompileOptions::default(),
    );
    if let Some(refusal) = out.run_refusal(unchecked) {
        emit(&session, &out.diagnostics, OutputFormat::Human);
        if let RunRefusal::Verification(n) = refusal {
            errln!(
                "{}: not run: {} (pass `--unchecked` to run it anyway)",
                path.display(),
                plural(n, "verification error")
            );
        }
        return ExitCode::from(1);
    }
    let program = &out.program;
    if backend == Backend::Sim {
        return sim_cli::run(&session, program, format, &sim_args);
    }
    run_symbolic(&session, program, format)
}

/// `grasp run` on the symbolic executor: the trace (or the final state in
/// JSON), then what stopped the run or what it left otherwise than the plan.
fn run_symbolic(
    session: &Session,
    program: &grasp_compiler::ir::Program,
    format: OutputFormat,
) -> ExitCode {
    match grasp_runtime::exec::run(program) {
        Ok(trace) => {
            if format == OutputFormat::Json {
                let json = grasp_runtime::exec::final_state_json(program, &trace.final_world);
                outln!(
                    "{}",
                    serde_json::to_string_pretty(&json).unwrap_or_default()
                );
            } else {
                out!("{}", grasp_runtime::exec::render_trace(program, &trace));
            }
            // A clean run that does not end where its plan does is a
            // finding, never a success.
            let deviations: Vec<Diagnostic> = grasp_runtime::exec::plan_deviations(program, &trace)
                .into_iter()
                .map(grasp_runtime::exec::PlanDeviation::diagnostic)
                .collect();
            if !deviations.is_empty() {
                emit(session, &deviations, format);
                return ExitCode::from(1);
            }
            ExitCode::SUCCESS
        }
        Err(failure) => {
            if format == OutputFormat::Human {
                out!("{}", grasp_runtime::exec::render_failure(program, &failure));
            }
            emit(session, &[failure.error.diagnostic()], format);
            ExitCode::from(1)
        }
    }
}

fn explain(code: &str) -> ExitCode {
    match Code::parse(code) {
        Some(c) => {
            let sev = match c.severity() {
                Severity::Error => "error",
                Severity::Warning => "warning",
                Severity::Advice => "advice",
            };
            outln!(
                "{} ({sev}): {}\n\n{}",
                c.as_str(),
                c.title(),
                c.explanation()
            );
            ExitCode::SUCCESS
        }
        None => {
            errln!(
                "error: `{code}` is not a grasp diagnostic code\n\nknown codes: {}",
                Code::ALL
                    .iter()
                    .map(|c| c.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `getrlimit` says what the kernel's own table of this process's
    /// limits says, for the bound that matters and for two others.
    #[cfg(target_os = "linux")]
    #[test]
    fn the_stack_limit_is_the_soft_limit_in_proc_self_limits() {
        let limits = std::fs::read_to_string("/proc/self/limits").unwrap();
        let soft = limits
            .lines()
            .find_map(|l| l.strip_prefix("Max stack size"))
            .and_then(|rest| rest.split_whitespace().next())
            .unwrap()
            .to_string();
        for bytes in [MAIN_STACK, 1, u64::MAX] {
            let expected = soft == "unlimited" || soft.parse::<u64>().unwrap() >= bytes;
            assert_eq!(
                main_stack_at_least(bytes),
                expected,
                "{bytes} against {soft}"
            );
        }
    }

    #[test]
    fn only_small_files_given_by_name_run_on_the_main_thread() {
        let dir = std::env::temp_dir().join(format!("grasp-shallow-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let small = dir.join("small.grasp");
        let large = dir.join("large.grasp");
        std::fs::write(&small, "use std::tabletop\n").unwrap();
        std::fs::write(&large, " ".repeat(MAIN_THREAD_BYTES as usize + 1)).unwrap();
        let check = |files: &[&PathBuf]| {
            let mut args = vec!["grasp".into(), "check".into()];
            args.extend(files.iter().map(|f| f.as_os_str().to_owned()));
            Cli::try_parse_from(args).map(|cli| shallow(&cli.command))
        };
        let stack = main_stack_at_least(MAIN_STACK);
        assert_eq!(check(&[&small]).ok(), Some(stack));
        assert_eq!(check(&[&small, &large]).ok(), Some(false));
        assert_eq!(check(&[&dir]).ok(), Some(false), "a directory");
        assert_eq!(
            check(&[&PathBuf::from("-")]).ok(),
            Some(false),
            "standard input"
        );
        let explain = Cli::try_parse_from(["grasp", "explain", "E0101"]).unwrap();
        assert!(!shallow(&explain.command));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
