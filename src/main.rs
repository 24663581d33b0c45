//! `grasp`: the command line of the grasp compiler and verifier.
//!
//! Exit codes: 0 when no error was found (warnings allowed), 1 when any
//! error was found (or `fmt --check` found a file that is not canonical),
//! 2 for usage and I/O problems.

mod bench;
mod input;

use clap::{Parser, Subcommand, ValueEnum};
use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::{render_human, to_json, Diagnostic, Severity};
use grasp_compiler::{InputFormat, Output, Session};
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
enum Command {
    /// Check files: syntax, names, types, plan/code alignment.
    ///
    /// Exits 0 when no error was found (warnings allowed), 1 when any error
    /// was found, 2 for usage or I/O problems.
    Check {
        /// grasp sources (`.grasp`) or LongVIL task files (`.json`).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// How to print diagnostics: `human` (stderr) or `json` (one object
        /// per line on stdout).
        #[arg(long, value_enum, default_value_t = OutputFormat::Human)]
        format: OutputFormat,
        /// Input format; by default taken from the file extension.
        #[arg(long, value_enum)]
        from: Option<FromFormat>,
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
    },
    /// Print the long explanation of a diagnostic code, with an example.
    Explain {
        /// A code such as `E0201`.
        code: String,
    },
    /// Measure parse + resolve + typecheck throughput on one core.
    Bench {
        /// The file to compile repeatedly.
        file: PathBuf,
        /// How many compilations to time.
        #[arg(long, default_value_t = 20_000)]
        iterations: usize,
        #[arg(long, value_enum)]
        from: Option<FromFormat>,
    },
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum OutputFormat {
    Human,
    Json,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
enum FromFormat {
    /// grasp source.
    Grasp,
    /// LongVIL task JSON.
    Longvil,
}

impl From<FromFormat> for InputFormat {
    fn from(f: FromFormat) -> InputFormat {
        match f {
            FromFormat::Grasp => InputFormat::Grasp,
            FromFormat::Longvil => InputFormat::LongVil,
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Deeply nested input is rejected by the parser, but the passes over the
    // tree recurse; a large stack keeps every accepted input far from the
    // limit.
    let worker = std::thread::Builder::new()
        .name("grasp".into())
        .stack_size(256 << 20)
        .spawn(move || run(cli));
    match worker.map(|h| h.join()) {
        Ok(Ok(code)) => code,
        _ => {
            eprintln!("error: internal error (this is a bug in grasp; please report it with the input file)");
            ExitCode::from(101)
        }
    }
}

fn run(cli: Cli) -> ExitCode {
    match cli.command {
        Command::Check { files, format, from } => check(&files, format, from),
        Command::Fmt {
            files,
            check,
            write,
            from,
        } => fmt(&files, check, write, from),
        Command::Explain { code } => explain(&code),
        Command::Bench {
            file,
            iterations,
            from,
        } => bench::run(&file, iterations, from.map(Into::into)),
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
    }
}

fn count(diags: &[Diagnostic], sev: Severity) -> usize {
    diags.iter().filter(|d| d.severity == sev).count()
}

fn plural(n: usize, word: &str) -> String {
    if n == 1 {
        format!("1 {word}")
    } else {
        format!("{n} {word}s")
    }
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

fn check(files: &[PathBuf], format: OutputFormat, from: Option<FromFormat>) -> ExitCode {
    let mut session = Session::new();
    let mut any_error = false;
    let mut io_error = false;
    for path in files {
        let loaded = match input::load(&mut session, path, from.map(Into::into)) {
            Ok(l) => l,
            Err(e) => {
                eprintln!("error: {e}");
                io_error = true;
                continue;
            }
        };
        let (diags, out) = match loaded {
            Loaded::Diagnosed(d) => (vec![d], None),
            Loaded::Source { file, format: f } => {
                let out = session.compile(file, f);
                (out.diagnostics.clone(), Some(out))
            }
        };
        emit(&session, &diags, format);
        let errors = count(&diags, Severity::Error);
        let warnings = count(&diags, Severity::Warning);
        any_error |= errors > 0;
        if format == OutputFormat::Human {
            let name = path.display();
            if errors > 0 {
                eprintln!(
                    "{name}: {}{}",
                    plural(errors, "error"),
                    if warnings > 0 { format!(", {}", plural(warnings, "warning")) } else { String::new() }
                );
            } else if let Some(out) = &out {
                let w = if warnings > 0 { format!(", {}", plural(warnings, "warning")) } else { String::new() };
                println!("{name}: ok ({}){w}", summary(out));
            }
        }
    }
    exit_code(any_error, io_error)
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

fn fmt(files: &[PathBuf], check: bool, write: bool, from: Option<FromFormat>) -> ExitCode {
    let mut session = Session::new();
    let mut any_error = false;
    let mut io_error = false;
    let mut not_canonical = Vec::new();
    for path in files {
        let (file, format) = match input::load(&mut session, path, from.map(Into::into)) {
            Ok(Loaded::Source { file, format }) => (file, format),
            Ok(Loaded::Diagnosed(d)) => {
                emit(&session, &[d], OutputFormat::Human);
                any_error = true;
                continue;
            }
            Err(e) => {
                eprintln!("error: {e}");
                io_error = true;
                continue;
            }
        };
        let parsed = session.parse(file, format);
        if parsed.has_errors() {
            let errors: Vec<Diagnostic> = parsed.diagnostics.iter().filter(|d| d.is_error()).cloned().collect();
            emit(&session, &errors, OutputFormat::Human);
            eprintln!("{}: not formatted: {}", path.display(), plural(errors.len(), "syntax error"));
            any_error = true;
            continue;
        }
        let text = format!("{:?}", parsed.file); // FMT-PENDING
        let original = session.sources.text(file);
        if check {
            if format != InputFormat::Grasp || text != original {
                not_canonical.push(path.display().to_string());
            }
        } else if write {
            if format != InputFormat::Grasp {
                eprintln!("error: {} is not grasp source; `fmt --write` rewrites only .grasp files", path.display());
                io_error = true;
            } else if text != original {
                if let Err(e) = std::fs::write(path, &text) {
                    eprintln!("error: cannot write `{}`: {e}", path.display());
                    io_error = true;
                }
            }
        } else {
            print!("{text}");
        }
    }
    for p in &not_canonical {
        eprintln!("{p}: not in canonical form (run `grasp fmt --write {p}`)");
    }
    exit_code(any_error || !not_canonical.is_empty(), io_error)
}

fn explain(code: &str) -> ExitCode {
    match Code::parse(code) {
        Some(c) => {
            let sev = match c.severity() {
                Severity::Error => "error",
                Severity::Warning => "warning",
                Severity::Advice => "advice",
            };
            println!("{} ({sev}): {}\n\n{}", c.as_str(), c.title(), c.explanation());
            ExitCode::SUCCESS
        }
        None => {
            eprintln!(
                "error: `{code}` is not a grasp diagnostic code\n\nknown codes: {}",
                Code::ALL.iter().map(|c| c.as_str()).collect::<Vec<_>>().join(", ")
            );
            ExitCode::from(2)
        }
    }
}
