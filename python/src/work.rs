//! What the Python functions do, in plain Rust: no Python object is touched
//! here, so all of it runs with the GIL released. Each call compiles in a
//! fresh [`Session`] (the parsed stdlib and its environments are cached in
//! the process by the driver), so nothing grows from call to call.
//!
//! Each function follows the command of the same name in `src/main.rs`
//! (`check`, `fmt`/`import`, `run --backend symbolic`, `eval programs`), so
//! the JSON it returns is the JSON that command prints.

use crate::load::{load, Input, InputError, Loaded};
use grasp_compiler::diagnostic::{plural, render_human, to_json, Diagnostic, Severity};
use grasp_compiler::source::FileId;
use grasp_compiler::{InputFormat, RunRefusal, Session};
use grasp_verify::{Compile, CompileOptions};

/// One input with what it needs.
#[derive(Debug, Clone)]
pub struct Request {
    pub input: Input,
    /// `None`: from the file name, or sniffed from the text.
    pub format: Option<InputFormat>,
    /// The LongVIL task a prediction belongs to.
    pub task: Option<Input>,
    /// A demonstration as the specification of the plan (`check --demo`).
    pub demo: Option<Input>,
}

/// Why an operation stopped.
#[derive(Debug, Clone)]
pub enum Failure {
    Input(InputError),
    /// Diagnostics that stop it. `kind`: `syntax` (fmt, import), `check`
    /// (run of a program that does not check), `run` (the executor failed or
    /// ended where the plan does not), `task` (the task file is not text).
    Diagnosed {
        kind: &'static str,
        message: String,
        lines: Vec<String>,
    },
    /// A bug in grasp (a panic), caught before it reached Python.
    Internal(String),
}

/// The result of checking one input.
#[derive(Debug, Clone, Default)]
pub struct Checked {
    /// The input's name in the diagnostics.
    pub file: String,
    /// `grasp check --format json`'s lines for this input (no newline).
    pub lines: Vec<String>,
    pub codes: Vec<String>,
    pub errors: usize,
    pub warnings: usize,
    /// The human rendering, when asked for.
    pub rendered: Option<String>,
}

fn json_lines(session: &Session, diags: &[Diagnostic]) -> Vec<String> {
    diags
        .iter()
        .map(|d| to_json(&session.sources, d).to_string())
        .collect()
}

fn load_task(session: &mut Session, task: Option<&Input>) -> Result<Option<FileId>, Failure> {
    let Some(task) = task else { return Ok(None) };
    match load(session, task, Some(InputFormat::LongVil)).map_err(Failure::Input)? {
        Loaded::Source { file, .. } => Ok(Some(file)),
        Loaded::Diagnosed(d) => Err(Failure::Diagnosed {
            kind: "task",
            message: format!("the task `{}` is not text: {}", name_of(task), d.message),
            lines: json_lines(session, &[d]),
        }),
    }
}

fn name_of(input: &Input) -> &str {
    match input {
        Input::Path(p) => p,
        Input::Text { name, .. } | Input::Bytes { name, .. } => name,
    }
}

/// Load the task and the input, or say why not.
fn load_both(session: &mut Session, req: &Request) -> Result<(Loaded, Option<FileId>), Failure> {
    let task = load_task(session, req.task.as_ref())?;
    let loaded = load(session, &req.input, req.format).map_err(Failure::Input)?;
    Ok((loaded, task))
}

/// `grasp check`: every diagnostic of one input.
pub fn check(req: &Request, opts: CompileOptions, render: bool) -> Result<Checked, Failure> {
    let mut session = Session::new();
    let (loaded, task) = load_both(&mut session, req)?;
    // The demonstration's own findings come first, as `grasp check --demo`
    // prints them; one it cannot read stops the check there.
    let mut diags = Vec::new();
    let demo = match &req.demo {
        None => None,
        Some(input) => match load(&mut session, input, None).map_err(Failure::Input)? {
            Loaded::Diagnosed(d) => {
                diags.push(d);
                return Ok(checked(&session, req, diags, render));
            }
            Loaded::Source { file, format } => {
                let out = session.compile_parsed(session.import(file, format, None), opts);
                diags.extend(out.diagnostics.iter().cloned());
                Some(out)
            }
        },
    };
    match loaded {
        Loaded::Diagnosed(d) => diags.push(d),
        Loaded::Source { file, format } => {
            let mut out = session.compile_parsed(session.import(file, format, task), opts);
            if let Some(d) = &demo {
                session.check_against_demo(&mut out, d);
            }
            diags.extend(out.diagnostics);
        }
    }
    Ok(checked(&session, req, diags, render))
}

/// The result of a check from its diagnostics.
fn checked(session: &Session, req: &Request, diags: Vec<Diagnostic>, render: bool) -> Checked {
    Checked {
        file: name_of(&req.input).to_string(),
        lines: json_lines(session, &diags),
        codes: diags.iter().map(|d| d.code.as_str().to_string()).collect(),
        errors: diags
            .iter()
            .filter(|d| d.severity == Severity::Error)
            .count(),
        warnings: diags
            .iter()
            .filter(|d| d.severity == Severity::Warning)
            .count(),
        rendered: render.then(|| render_human(&session.sources, &diags, false, 100)),
    }
}

/// `grasp fmt` / `grasp import`: the canonical text, and what the import
/// assumed (its warnings, as JSON lines).
pub fn fmt(req: &Request) -> Result<(String, Vec<String>), Failure> {
    let mut session = Session::new();
    let (loaded, task) = load_both(&mut session, req)?;
    let (file, format) = match loaded {
        Loaded::Source { file, format } => (file, format),
        Loaded::Diagnosed(d) => {
            return Err(Failure::Diagnosed {
                kind: "syntax",
                message: format!("{}: {}", name_of(&req.input), d.message),
                lines: json_lines(&session, &[d]),
            })
        }
    };
    let parsed = session.import(file, format, task);
    let (errors, warnings): (Vec<Diagnostic>, Vec<Diagnostic>) = parsed
        .diagnostics
        .iter()
        .cloned()
        .partition(Diagnostic::is_error);
    if !errors.is_empty() {
        return Err(Failure::Diagnosed {
            kind: "syntax",
            message: format!(
                "{}: not formatted: {}",
                name_of(&req.input),
                plural(errors.len(), "syntax error")
            ),
            lines: json_lines(&session, &errors),
        });
    }
    let original = session.sources.text(file);
    let text = if format == InputFormat::Grasp {
        grasp_compiler::fmt::format_file_with_source(&parsed.file, &parsed.comments, original)
    } else {
        grasp_compiler::fmt::format_file(&parsed.file, &parsed.comments)
    };
    Ok((text, json_lines(&session, &warnings)))
}

/// `grasp run --backend symbolic --format json`: the final state, as JSON
/// text, and the plan deviations (a run that ends where the plan does not:
/// the caller raises them with the state). A program that does not check
/// (unless `unchecked`, and then only verification errors are let through)
/// and a primitive that fails are failures with their diagnostics.
pub fn run(
    req: &Request,
    unchecked: bool,
    opts: CompileOptions,
) -> Result<(String, Vec<String>), Failure> {
    let mut session = Session::new();
    let (loaded, task) = load_both(&mut session, req)?;
    let name = name_of(&req.input);
    let (file, format) = match loaded {
        Loaded::Source { file, format } => (file, format),
        Loaded::Diagnosed(d) => {
            return Err(Failure::Diagnosed {
                kind: "check",
                message: format!("{name}: {}", d.message),
                lines: json_lines(&session, &[d]),
            })
        }
    };
    let out = session.compile_parsed(session.import(file, format, task), opts);
    if let Some(refusal) = out.run_refusal(unchecked) {
        let message = match refusal {
            RunRefusal::Verification(n) => format!(
                "{name}: not run: {} (pass `unchecked=True` to run it anyway)",
                plural(n, "verification error")
            ),
            RunRefusal::FrontEnd(n) => format!("{name}: not run: {}", plural(n, "error")),
        };
        return Err(Failure::Diagnosed {
            kind: "check",
            message,
            lines: json_lines(&session, &out.diagnostics),
        });
    }
    let program = &out.program;
    match grasp_runtime::exec::run(program) {
        Ok(trace) => {
            let deviations: Vec<Diagnostic> = grasp_runtime::exec::plan_deviations(program, &trace)
                .into_iter()
                .map(grasp_runtime::exec::PlanDeviation::diagnostic)
                .collect();
            let json = grasp_runtime::exec::final_state_json(program, &trace.final_world);
            Ok((json.to_string(), json_lines(&session, &deviations)))
        }
        Err(failure) => {
            let e = &failure.error;
            let d = e.diagnostic();
            Err(Failure::Diagnosed {
                kind: "run",
                message: format!("{name}: {}", e.message()),
                lines: json_lines(&session, &[d]),
            })
        }
    }
}
