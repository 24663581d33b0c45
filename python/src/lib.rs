//! `grasp._grasp`: the CPython extension behind the `grasp` package.
//!
//! A thin layer: it turns Python arguments into a [`work::Request`], runs
//! the library crates with the GIL released, and hands back plain data
//! (JSON text, lists of strings, numbers); the typed classes and the
//! exceptions are built by `grasp/__init__.py`. Every operation runs on a
//! thread with a 256 MiB stack, as the command line does (the passes over
//! the tree recurse), and a panic is caught there and raised as
//! `grasp.GraspError`, never reaching the interpreter.
//!
//! INVARIANT: no Python object crosses into `work`; everything that runs
//! detached from the interpreter owns its data.

mod eval;
mod load;
mod work;

use grasp_compiler::InputFormat;
use grasp_verify::solver::{SolverOptions, DEFAULT_BUDGET_MS};
use grasp_verify::CompileOptions;
use load::{Input, InputError};
use pyo3::exceptions::{
    PyException, PyFileNotFoundError, PyIsADirectoryError, PyOSError, PyPermissionError,
    PyTypeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyBytes, PyString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::mpsc;
use work::{Checked, Failure, Request};

pyo3::create_exception!(
    _grasp,
    Failure_,
    PyException,
    "raised with (kind, message, json_lines); grasp/__init__.py turns it into GraspError"
);

/// The stack of every thread that compiles (as `grasp`'s own worker).
const STACK: usize = 256 << 20;

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    let what = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_default();
    format!("internal error (this is a bug in grasp; please report it with the input): {what}")
}

fn guarded<T>(f: impl FnOnce() -> Result<T, Failure>) -> Result<T, Failure> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|p| Err(Failure::Internal(panic_message(&*p))))
}

/// Run `f` once on a fresh thread with a large stack.
fn on_big_stack<T: Send>(f: impl FnOnce() -> Result<T, Failure> + Send) -> Result<T, Failure> {
    std::thread::scope(|s| {
        match std::thread::Builder::new()
            .name("grasp".into())
            .stack_size(STACK)
            .spawn_scoped(s, || guarded(f))
        {
            Ok(h) => h
                .join()
                .unwrap_or_else(|p| Err(Failure::Internal(panic_message(&*p)))),
            Err(e) => Err(Failure::Internal(format!("cannot start a thread: {e}"))),
        }
    })
}

type Job = Box<dyn FnOnce() + Send + 'static>;

/// A thread of its own for one `Checker`: what it caches per thread (the
/// solver's context, thread-local in the z3 crate) stays warm between calls.
/// Calls from several Python threads queue up here, one at a time.
struct Worker {
    tx: mpsc::Sender<Job>,
}

impl Worker {
    fn spawn() -> std::io::Result<Worker> {
        let (tx, rx) = mpsc::channel::<Job>();
        std::thread::Builder::new()
            .name("grasp-checker".into())
            .stack_size(STACK)
            .spawn(move || {
                // Ends when the Checker (the only sender) is dropped.
                for job in rx {
                    job();
                }
            })?;
        Ok(Worker { tx })
    }

    fn call<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> Result<T, Failure> + Send + 'static,
    ) -> Result<T, Failure> {
        let (rtx, rrx) = mpsc::sync_channel(1);
        let job: Job = Box::new(move || {
            let _ = rtx.send(guarded(f));
        });
        let gone = || Failure::Internal("internal error: the checker's thread has stopped".into());
        self.tx.send(job).map_err(|_| gone())?;
        rrx.recv().unwrap_or_else(|_| Err(gone()))
    }
}

fn to_py_err(f: Failure) -> PyErr {
    match f {
        Failure::Input(e) => match e {
            InputError::NotFound(m) => PyFileNotFoundError::new_err(m),
            InputError::IsADirectory(m) => PyIsADirectoryError::new_err(m),
            InputError::Permission(m) => PyPermissionError::new_err(m),
            InputError::Io(m) => PyOSError::new_err(m),
            InputError::Invalid(m) => PyValueError::new_err(m),
        },
        Failure::Diagnosed {
            kind,
            message,
            lines,
        } => Failure_::new_err((kind, message, lines)),
        Failure::Internal(m) => Failure_::new_err(("internal", m, Vec::<String>::new())),
    }
}

/// An input from the Python layer: `kind` is `path`, `text` or `bytes`.
fn input(kind: &str, value: &Bound<'_, PyAny>, name: Option<String>) -> PyResult<Input> {
    let name = || name.clone().unwrap_or_else(|| "<text>".to_string());
    match kind {
        "path" | "text" => {
            let s = value.cast::<PyString>().map_err(|_| {
                PyTypeError::new_err(format!(
                    "expected str, got {}",
                    value
                        .get_type()
                        .name()
                        .map_or("?".into(), |n| n.to_string())
                ))
            })?;
            let s: String = s.extract()?;
            Ok(if kind == "path" {
                Input::Path(s)
            } else {
                Input::Text {
                    name: name(),
                    text: s,
                }
            })
        }
        "bytes" => {
            let bytes = if let Ok(b) = value.cast::<PyBytes>() {
                b.as_bytes().to_vec()
            } else if let Ok(b) = value.cast::<PyByteArray>() {
                b.to_vec()
            } else {
                return Err(PyTypeError::new_err("expected bytes"));
            };
            Ok(Input::Bytes {
                name: name(),
                bytes,
            })
        }
        other => Err(PyValueError::new_err(format!(
            "unknown input kind `{other}`"
        ))),
    }
}

fn format_arg(format: Option<&str>) -> PyResult<Option<InputFormat>> {
    match format {
        None => Ok(None),
        Some(f) => load::parse_format(f).map(Some).ok_or_else(|| {
            PyValueError::new_err(format!(
                "unknown format `{f}`; expected \"grasp\", \"longvil\", \"video2demo\", \"demo2code\" or \"gpt4v\""
            ))
        }),
    }
}

/// Source (kind, value, name) and task (kind, value, name).
type SourceArg<'py> = (String, Bound<'py, PyAny>, Option<String>);

fn request(
    source: SourceArg<'_>,
    format: Option<&str>,
    task: Option<SourceArg<'_>>,
) -> PyResult<Request> {
    Ok(Request {
        input: input(&source.0, &source.1, source.2)?,
        format: format_arg(format)?,
        task: match task {
            Some((k, v, n)) => Some(input(&k, &v, n)?),
            None => None,
        },
        demo: None,
    })
}

fn demo_arg(demo: Option<SourceArg<'_>>) -> PyResult<Option<Input>> {
    match demo {
        Some((k, v, n)) => Ok(Some(input(&k, &v, n)?)),
        None => Ok(None),
    }
}

fn options(verify: bool, timeout_ms: u64, budget_ms: u64, strict: bool) -> CompileOptions {
    CompileOptions {
        verify,
        strict,
        solver: SolverOptions {
            timeout_ms,
            dump_smt: false,
            budget_ms,
            deadline: None,
        },
    }
}

/// (file, json_lines, codes, errors, warnings, rendered)
type CheckTuple = (
    String,
    Vec<String>,
    Vec<String>,
    usize,
    usize,
    Option<String>,
);

fn tuple(c: Checked) -> CheckTuple {
    (c.file, c.lines, c.codes, c.errors, c.warnings, c.rendered)
}

/// Holds the options and a thread of its own; see `grasp.Checker`.
#[pyclass(module = "grasp._grasp", name = "Checker", frozen)]
struct Checker {
    opts: CompileOptions,
    worker: Worker,
}

#[pymethods]
impl Checker {
    #[new]
    #[pyo3(signature = (verify=true, timeout_ms=2000, budget_ms=DEFAULT_BUDGET_MS, strict=false))]
    fn new(
        py: Python<'_>,
        verify: bool,
        timeout_ms: u64,
        budget_ms: u64,
        strict: bool,
    ) -> PyResult<Checker> {
        let worker = Worker::spawn()
            .map_err(|e| PyOSError::new_err(format!("cannot start the checker's thread: {e}")))?;
        let opts = options(verify, timeout_ms, budget_ms, strict);
        // Warm up on the worker: the stdlib is parsed, its environments are
        // built and z3 is loaded before the first real call.
        py.detach(|| {
            worker.call(move || {
                let req = Request {
                    input: Input::Text {
                        name: "<warm-up>".into(),
                        text: WARM_UP.into(),
                    },
                    format: Some(InputFormat::Grasp),
                    task: None,
                    demo: None,
                };
                work::check(&req, opts, false).map(|_| ())
            })
        })
        .map_err(to_py_err)?;
        Ok(Checker { opts, worker })
    }

    #[pyo3(signature = (source, format=None, task=None, render=false, demo=None))]
    fn check(
        &self,
        py: Python<'_>,
        source: SourceArg<'_>,
        format: Option<&str>,
        task: Option<SourceArg<'_>>,
        render: bool,
        demo: Option<SourceArg<'_>>,
    ) -> PyResult<CheckTuple> {
        let mut req = request(source, format, task)?;
        req.demo = demo_arg(demo)?;
        let opts = self.opts;
        py.detach(|| self.worker.call(move || work::check(&req, opts, render)))
            .map(tuple)
            .map_err(to_py_err)
    }
}

/// A program that touches the whole pipeline, verifier included.
const WARM_UP: &str = "use std::tabletop\nscene {\n  a: cube { at: (0.4, 0, 0.03) }\n  b: cube { at: (0.4, 0.2, 0.03) }\n}\nplan {\n  1: pick a\n  2: place a top b\n}\ncode {\n  step 1 { moveto(getpos(a))\n pick() }\n  step 2 { moveto(getpos(b, top))\n place() }\n}\n";

#[pyfunction]
#[pyo3(signature = (source, format=None, task=None, verify=true, timeout_ms=2000, budget_ms=DEFAULT_BUDGET_MS, strict=false, render=false, demo=None))]
#[allow(clippy::too_many_arguments)]
fn check(
    py: Python<'_>,
    source: SourceArg<'_>,
    format: Option<&str>,
    task: Option<SourceArg<'_>>,
    verify: bool,
    timeout_ms: u64,
    budget_ms: u64,
    strict: bool,
    render: bool,
    demo: Option<SourceArg<'_>>,
) -> PyResult<CheckTuple> {
    let mut req = request(source, format, task)?;
    req.demo = demo_arg(demo)?;
    let opts = options(verify, timeout_ms, budget_ms, strict);
    py.detach(|| on_big_stack(|| work::check(&req, opts, render)))
        .map(tuple)
        .map_err(to_py_err)
}

/// (text, warning json_lines)
#[pyfunction]
#[pyo3(signature = (source, format=None, task=None))]
fn fmt(
    py: Python<'_>,
    source: SourceArg<'_>,
    format: Option<&str>,
    task: Option<SourceArg<'_>>,
) -> PyResult<(String, Vec<String>)> {
    let req = request(source, format, task)?;
    py.detach(|| on_big_stack(|| work::fmt(&req)))
        .map_err(to_py_err)
}

/// The final state as JSON text, and the plan deviations as JSON lines.
#[pyfunction]
#[pyo3(signature = (source, format=None, task=None, unchecked=false, timeout_ms=2000, budget_ms=DEFAULT_BUDGET_MS))]
fn run(
    py: Python<'_>,
    source: SourceArg<'_>,
    format: Option<&str>,
    task: Option<SourceArg<'_>>,
    unchecked: bool,
    timeout_ms: u64,
    budget_ms: u64,
) -> PyResult<(String, Vec<String>)> {
    let req = request(source, format, task)?;
    let opts = options(true, timeout_ms, budget_ms, false);
    py.detach(|| on_big_stack(|| work::run(&req, unchecked, opts)))
        .map_err(to_py_err)
}

/// `grasp eval programs --format json` as JSON text.
#[pyfunction]
#[pyo3(signature = (pred, reference, longvil=false))]
fn eval_programs(
    py: Python<'_>,
    pred: String,
    reference: String,
    longvil: bool,
) -> PyResult<String> {
    py.detach(|| {
        on_big_stack(|| {
            eval::eval_programs(
                std::path::Path::new(&pred),
                std::path::Path::new(&reference),
                longvil,
            )
        })
    })
    .map_err(to_py_err)
}

#[pymodule]
fn _grasp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Failure", m.py().get_type::<Failure_>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DEFAULT_BUDGET_MS", DEFAULT_BUDGET_MS)?;
    m.add_class::<Checker>()?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(fmt, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(eval_programs, m)?)?;
    Ok(())
}
