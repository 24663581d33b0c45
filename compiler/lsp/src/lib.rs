//! `grasp lsp`: the language server of grasp, over stdio.
//!
//! Built on `lsp-server` (rust-analyzer's synchronous scaffold) rather than
//! an async framework: the work is CPU-bound (parse, check, z3), and two
//! threads are all it needs.
//!
//! - The **main thread** reads messages, keeps the open documents, and
//!   answers requests (hover, definition, symbols, formatting, quick fixes)
//!   from a names-and-types analysis of the current text, which takes
//!   milliseconds and never runs the solver.
//! - The **worker** runs the full `grasp check` compilation (with the
//!   verifier) off the keystroke path: a change waits [`DEBOUNCE`] for the
//!   next one, then the newest text is compiled. A result is published only
//!   if its document has not changed since the text it checked (each change
//!   bumps a generation), so a stale result is never shown for a newer text.
//!
//! Documents are synchronised in full (the protocol's simplest mode, and
//! immune to drift); one over [`analysis::MAX_DOCUMENT`] bytes is refused
//! with a message.

#![warn(missing_docs)]

pub mod analysis;
pub mod features;
pub mod symbols;
pub mod text;

use analysis::{analyse, Analysis};
use grasp_compiler::InputFormat;
use lsp_server::{Connection, Message, Notification, Request, Response};
use lsp_types as lsp;
use lsp_types::notification::Notification as _;
use lsp_types::request::Request as _;
use lsp_types::Url;
use std::collections::HashMap;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// How long a change waits for the next one before it is checked.
pub const DEBOUNCE: Duration = Duration::from_millis(150);

/// The compiler's passes recurse over the tree; like the command line, the
/// server runs them on large stacks.
const STACK: usize = 256 << 20;

struct Doc {
    text: Arc<String>,
    version: i32,
    language_id: Option<String>,
    /// Bumped by every change (and when its task changes).
    generation: u64,
    /// A check of this generation is wanted, not before `due`.
    dirty: bool,
    due: Instant,
    /// The latest full (verified) analysis, with the generation it checked.
    verified: Option<(u64, Arc<Analysis>)>,
    /// The task file the latest analysis used (a prediction's).
    task: Option<Url>,
    /// Refused: too large.
    refused: bool,
}

#[derive(Default)]
struct State {
    docs: HashMap<Url, Doc>,
    shutdown: bool,
}

struct Shared {
    state: Mutex<State>,
    wake: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // A poisoned lock means a thread died mid-update; the state is
        // still the best there is.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Run the server on stdin/stdout until the client says `exit`.
pub fn run_stdio() -> Result<(), String> {
    let (connection, _io) = Connection::stdio();
    // The io threads are not joined: the worker may be inside a solver
    // query when `exit` arrives, and the process ends with `main`.
    let main = std::thread::Builder::new()
        .name("grasp-lsp".into())
        .stack_size(STACK)
        .spawn(move || serve(connection))
        .map_err(|e| e.to_string())?;
    main.join()
        .map_err(|_| "the server thread panicked".to_string())?
}

fn capabilities() -> lsp::ServerCapabilities {
    lsp::ServerCapabilities {
        position_encoding: Some(lsp::PositionEncodingKind::UTF16),
        text_document_sync: Some(lsp::TextDocumentSyncCapability::Kind(
            lsp::TextDocumentSyncKind::FULL,
        )),
        hover_provider: Some(lsp::HoverProviderCapability::Simple(true)),
        definition_provider: Some(lsp::OneOf::Left(true)),
        document_symbol_provider: Some(lsp::OneOf::Left(true)),
        document_formatting_provider: Some(lsp::OneOf::Left(true)),
        code_action_provider: Some(lsp::CodeActionProviderCapability::Options(
            lsp::CodeActionOptions {
                code_action_kinds: Some(vec![lsp::CodeActionKind::QUICKFIX]),
                ..Default::default()
            },
        )),
        ..Default::default()
    }
}

/// Serve one connection (stdio, or an in-memory one in tests).
pub fn serve(connection: Connection) -> Result<(), String> {
    let caps = serde_json::to_value(capabilities()).map_err(|e| e.to_string())?;
    let init = serde_json::json!({
        "capabilities": caps,
        "serverInfo": { "name": "grasp", "version": env!("CARGO_PKG_VERSION") },
    });
    let (id, _params) = connection.initialize_start().map_err(|e| e.to_string())?;
    // Answered by hand rather than with `initialize_finish`, which ends the
    // connection when the next message is not `initialized`: a client that
    // skips it (or sends `didOpen` first) is served all the same.
    connection
        .sender
        .send(Message::Response(Response::new_ok(id, init)))
        .map_err(|e| e.to_string())?;
    let shared = Arc::new(Shared {
        state: Mutex::new(State::default()),
        wake: Condvar::new(),
    });
    let worker = {
        let shared = Arc::clone(&shared);
        let sender = connection.sender.clone();
        std::thread::Builder::new()
            .name("grasp-lsp-check".into())
            .stack_size(STACK)
            .spawn(move || worker_loop(&shared, &sender))
            .map_err(|e| e.to_string())?
    };
    let mut server = Server {
        shared: Arc::clone(&shared),
        connection: &connection,
        quick: HashMap::new(),
    };
    let result = server.main_loop();
    shared.lock().shutdown = true;
    shared.wake.notify_all();
    drop(worker);
    result
}

struct Server<'a> {
    shared: Arc<Shared>,
    connection: &'a Connection,
    /// Names-and-types analyses of the current texts, by generation.
    quick: HashMap<Url, (u64, Arc<Analysis>)>,
}

fn notification<N: lsp::notification::Notification>(params: N::Params) -> Message {
    Message::Notification(Notification::new(N::METHOD.to_string(), params))
}

impl Server<'_> {
    fn send(&self, m: Message) {
        let _ = self.connection.sender.send(m);
    }

    fn main_loop(&mut self) -> Result<(), String> {
        while let Ok(msg) = self.connection.receiver.recv() {
            match msg {
                Message::Request(req) => {
                    if self
                        .connection
                        .handle_shutdown(&req)
                        .map_err(|e| e.to_string())?
                    {
                        return Ok(());
                    }
                    let resp = self.request(req);
                    self.send(Message::Response(resp));
                }
                Message::Notification(n) => self.notification(n),
                Message::Response(_) => {}
            }
        }
        Ok(())
    }

    fn notification(&mut self, n: Notification) {
        use lsp::notification as N;
        match n.method.as_str() {
            N::DidOpenTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lsp::DidOpenTextDocumentParams>(n.params) {
                    let d = p.text_document;
                    self.update(d.uri, d.text, d.version, Some(d.language_id), true);
                }
            }
            N::DidChangeTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lsp::DidChangeTextDocumentParams>(n.params)
                {
                    // Full sync: the last change is the whole text.
                    if let Some(c) = p.content_changes.into_iter().last() {
                        let d = p.text_document;
                        self.update(d.uri, c.text, d.version, None, false);
                    }
                }
            }
            N::DidCloseTextDocument::METHOD => {
                if let Ok(p) = serde_json::from_value::<lsp::DidCloseTextDocumentParams>(n.params) {
                    let uri = p.text_document.uri;
                    self.shared.lock().docs.remove(&uri);
                    self.quick.remove(&uri);
                    self.send(notification::<N::PublishDiagnostics>(
                        lsp::PublishDiagnosticsParams {
                            uri,
                            diagnostics: Vec::new(),
                            version: None,
                        },
                    ));
                }
            }
            _ => {}
        }
    }

    fn update(&mut self, uri: Url, text: String, version: i32, lang: Option<String>, open: bool) {
        let refused = text.len() > analysis::MAX_DOCUMENT;
        let size = text.len();
        let due = if open {
            Instant::now()
        } else {
            Instant::now() + DEBOUNCE
        };
        let mut st = self.shared.lock();
        let previous = st.docs.remove(&uri);
        let was_refused = previous.as_ref().is_some_and(|d| d.refused);
        let generation = previous.as_ref().map_or(0, |d| d.generation + 1);
        let language_id = lang.or_else(|| previous.as_ref().and_then(|d| d.language_id.clone()));
        st.docs.insert(
            uri.clone(),
            Doc {
                text: Arc::new(text),
                version,
                language_id,
                generation,
                dirty: !refused,
                due,
                verified: previous.as_ref().and_then(|d| d.verified.clone()),
                task: previous.and_then(|d| d.task),
                refused,
            },
        );
        // Predictions whose task this is are checked again.
        for d in st.docs.values_mut() {
            if d.task.as_ref() == Some(&uri) && !d.refused {
                d.generation += 1;
                d.dirty = true;
                d.due = due;
            }
        }
        drop(st);
        self.shared.wake.notify_all();
        if refused {
            if !was_refused {
                self.send(notification::<lsp::notification::ShowMessage>(
                    lsp::ShowMessageParams {
                        typ: lsp::MessageType::WARNING,
                        message: format!(
                            "grasp: {} is {:.1} MiB; the language server checks files up to {} MiB (run `grasp check` on it)",
                            analysis::display_name(&uri),
                            size as f64 / (1 << 20) as f64,
                            analysis::MAX_DOCUMENT >> 20
                        ),
                    },
                ));
            }
            self.send(notification::<lsp::notification::PublishDiagnostics>(
                lsp::PublishDiagnosticsParams {
                    uri,
                    diagnostics: Vec::new(),
                    version: Some(version),
                },
            ));
        }
    }

    /// The current text's names-and-types analysis, and the verified one
    /// when it is of the same text.
    fn analyses(&mut self, uri: &Url) -> Option<(Arc<Analysis>, Option<Arc<Analysis>>, bool)> {
        let st = self.shared.lock();
        let doc = st.docs.get(uri).filter(|d| !d.refused)?;
        let generation = doc.generation;
        let format = analysis::format_of(uri, doc.language_id.as_deref(), &doc.text)?;
        let verified = doc
            .verified
            .as_ref()
            .filter(|(g, _)| *g == generation)
            .map(|(_, a)| Arc::clone(a));
        let text = Arc::clone(&doc.text);
        let task = task_input(&st, uri, format, &text);
        drop(st);
        let quick = match self.quick.get(uri) {
            Some((g, a)) if *g == generation => Arc::clone(a),
            _ => {
                let a = Arc::new(analyse(uri, &text, format, task, false));
                self.quick.insert(uri.clone(), (generation, Arc::clone(&a)));
                a
            }
        };
        Some((quick, verified, format == InputFormat::Grasp))
    }

    fn request(&mut self, req: Request) -> Response {
        use lsp::request as R;
        let id = req.id.clone();
        let result = match req.method.as_str() {
            R::HoverRequest::METHOD => self.with_params::<lsp::HoverParams, _>(&req, |s, p| {
                let tdp = p.text_document_position_params;
                let (a, v, _) = s.analyses(&tdp.text_document.uri)?;
                features::hover(&a, v.as_deref(), tdp.position)
            }),
            R::GotoDefinition::METHOD => {
                self.with_params::<lsp::GotoDefinitionParams, _>(&req, |s, p| {
                    let tdp = p.text_document_position_params;
                    let (a, _, _) = s.analyses(&tdp.text_document.uri)?;
                    features::definition(&a, &tdp.text_document.uri, tdp.position)
                        .map(lsp::GotoDefinitionResponse::Scalar)
                })
            }
            R::DocumentSymbolRequest::METHOD => {
                self.with_params::<lsp::DocumentSymbolParams, _>(&req, |s, p| {
                    let (a, _, _) = s.analyses(&p.text_document.uri)?;
                    Some(lsp::DocumentSymbolResponse::Nested(
                        features::document_symbols(&a),
                    ))
                })
            }
            R::Formatting::METHOD => {
                self.with_params::<lsp::DocumentFormattingParams, _>(&req, |s, p| {
                    let (a, _, grasp) = s.analyses(&p.text_document.uri)?;
                    features::formatting(&a, grasp)
                })
            }
            R::CodeActionRequest::METHOD => {
                self.with_params::<lsp::CodeActionParams, _>(&req, |s, p| {
                    let uri = p.text_document.uri;
                    let (a, v, grasp) = s.analyses(&uri)?;
                    Some(features::code_actions(
                        &a,
                        v.as_deref(),
                        &uri,
                        p.range,
                        grasp,
                    ))
                })
            }
            _ => {
                return Response::new_err(
                    id,
                    lsp_server::ErrorCode::MethodNotFound as i32,
                    format!("grasp lsp does not handle `{}`", req.method),
                )
            }
        };
        match result {
            Ok(v) => Response::new_ok(id, v),
            Err(e) => Response::new_err(id, lsp_server::ErrorCode::InvalidParams as i32, e),
        }
    }

    fn with_params<P: serde::de::DeserializeOwned, T: serde::Serialize>(
        &mut self,
        req: &Request,
        f: impl FnOnce(&mut Self, P) -> Option<T>,
    ) -> Result<serde_json::Value, String> {
        let p: P = serde_json::from_value(req.params.clone()).map_err(|e| e.to_string())?;
        // A bug must not take the server down with it: the request fails,
        // the server goes on.
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(self, p)))
            .map_err(|_| "internal error in grasp lsp (a bug)".to_string())?;
        serde_json::to_value(r).map_err(|e| e.to_string())
    }
}

/// A prediction's task: the open document if the editor has it, else the
/// file on disk.
fn task_input(st: &State, uri: &Url, format: InputFormat, text: &str) -> Option<(Url, String)> {
    if format != InputFormat::LongVil
        || !grasp_compiler::import::prediction::looks_like_prediction(text)
    {
        return None;
    }
    let path = uri.to_file_path().ok()?;
    let task = analysis::find_task(&path)?;
    let task_uri = Url::from_file_path(&task).ok()?;
    if let Some(d) = st.docs.get(&task_uri) {
        return Some((task_uri, d.text.to_string()));
    }
    let meta = std::fs::metadata(&task).ok()?;
    if meta.len() > analysis::MAX_DOCUMENT as u64 {
        return None;
    }
    let t = std::fs::read_to_string(&task).ok()?;
    Some((task_uri, t))
}

/// A check to run: the document, the generation and version of its text,
/// the text, its language id, and a prediction's task.
struct Job {
    uri: Url,
    generation: u64,
    version: i32,
    text: Arc<String>,
    language_id: Option<String>,
    task: Option<(Url, String)>,
}

/// The next document to check: the dirty one due first, once it is due.
fn next_job(shared: &Shared) -> Option<Job> {
    let mut st = shared.lock();
    loop {
        if st.shutdown {
            return None;
        }
        let next = st
            .docs
            .iter()
            .filter(|(_, d)| d.dirty)
            .min_by_key(|(_, d)| d.due)
            .map(|(u, d)| (u.clone(), d.due));
        match next {
            None => st = shared.wake.wait(st).unwrap_or_else(|e| e.into_inner()),
            Some((uri, due)) => {
                let now = Instant::now();
                if due > now {
                    st = shared
                        .wake
                        .wait_timeout(st, due - now)
                        .unwrap_or_else(|e| e.into_inner())
                        .0;
                    continue;
                }
                let task = {
                    let d = st.docs.get(&uri)?;
                    let fmt = analysis::format_of(&uri, d.language_id.as_deref(), &d.text);
                    fmt.and_then(|f| task_input(&st, &uri, f, &d.text))
                };
                let d = st.docs.get_mut(&uri)?;
                d.dirty = false;
                d.task = task.as_ref().map(|(u, _)| u.clone());
                return Some(Job {
                    uri,
                    generation: d.generation,
                    version: d.version,
                    text: Arc::clone(&d.text),
                    language_id: d.language_id.clone(),
                    task,
                });
            }
        }
    }
}

fn worker_loop(shared: &Shared, sender: &crossbeam_channel::Sender<Message>) {
    while let Some(job) = next_job(shared) {
        let Job {
            uri,
            generation,
            version,
            text,
            language_id,
            task,
        } = job;
        let format = analysis::format_of(&uri, language_id.as_deref(), &text);
        // `analyse` catches the compiler's panics; this catches the
        // server's own, so that a bug costs one result, not the worker.
        let checked = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let result = match format {
                Some(f) if !analysis::is_stdlib(&uri) => {
                    Some(Arc::new(analyse(&uri, &text, f, task, true)))
                }
                _ => None,
            };
            let diagnostics = result
                .as_ref()
                .map(|a| features::diagnostics(a, &uri))
                .unwrap_or_default();
            (result, diagnostics)
        }));
        let Ok((result, diagnostics)) = checked else {
            continue;
        };
        let mut st = shared.lock();
        let Some(doc) = st.docs.get_mut(&uri) else {
            continue; // closed meanwhile
        };
        if doc.generation != generation {
            continue; // changed meanwhile: the newer text is queued
        }
        doc.verified = result.map(|a| (generation, a));
        // Sent under the lock: no newer result can overtake this one.
        let _ = sender.send(notification::<lsp::notification::PublishDiagnostics>(
            lsp::PublishDiagnosticsParams {
                uri,
                diagnostics,
                version: Some(version),
            },
        ));
    }
}
