//! `grasp repair` and `grasp generate`: close the loop with a model.
//!
//! `repair TASK` checks a LongVIL task file; while errors remain and rounds
//! are left it sends the model the scene, the fixed plan, the current code
//! by step and the diagnostics, asks for corrected code for the failing
//! steps, splices the reply into the task text and checks again.
//! `generate --plan P --task T` first asks for code for a plan (the objects
//! and positions come from `T`), then repairs it the same way.
//!
//! The model is any OpenAI-compatible chat-completions endpoint
//! ([`client`]); replies are read by [`reply`], prompts built by
//! [`prompt`], the task text spliced by [`task`], rounds logged by
//! [`transcript`].
//!
//! Exit codes: 0 the result checks; 1 it still has errors when the rounds
//! run out (or has errors the code cannot fix: in the plan or the scene);
//! 2 usage, configuration, file or endpoint problems (no endpoint
//! configured, a refused connection, retries used up, the run's deadline
//! passed, a tool call instead of a message). A model's refusal is 1: the
//! task still has its errors.
//!
//! INVARIANTS: the task file is written only with `--write` and only with a
//! result that checks; `--out` likewise. The API key is never printed or
//! logged: every message and log line passes through one
//! [`transcript::Redactor`]. The model's reply is read, and the task text
//! printed or written, exactly as they are: never redacted.

use grasp_repair::{client, prompt, reply, task, transcript};

use client::{
    is_credential, logged_headers, normalise_endpoint, parse_headers, ChatClient, ClientConfig,
    Completion, HeaderMap, Usage,
};
use grasp_compiler::diagnostic::{plural, render_human, to_json, Diagnostic, Severity};
use grasp_compiler::import::{looks_like_longvil, looks_like_prediction};
use grasp_compiler::source::FileId;
use grasp_compiler::{InputFormat, Session};
use grasp_verify::{Compile, CompileOptions};
use serde_json::{json, Value};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};
use task::TaskView;
use transcript::{Redactor, Transcript};

/// How to report the run.
#[derive(Clone, Copy, Debug, clap::ValueEnum, PartialEq, Eq)]
pub(crate) enum ReportFormat {
    /// Progress and diagnostics on stderr, the resulting task JSON on
    /// stdout.
    Human,
    /// One JSON summary object on stdout (progress still on stderr).
    Json,
}

// Where the model is and how to talk to it (shared by `repair` and
// `generate`). Not a doc comment: clap would make it the `about` of both
// commands, since their arguments are built when the command is chosen
// (`defer` on `Command`), after the variant's own doc comment.
#[derive(clap::Args, Debug)]
pub(crate) struct ModelArgs {
    /// Base URL of an OpenAI-compatible API, e.g. `http://127.0.0.1:8000/v1`
    /// (vLLM) or `http://127.0.0.1:11434/v1` (Ollama); requests go to
    /// `URL/chat/completions`. Default: `$GRASP_ENDPOINT`, else
    /// `$OPENAI_BASE_URL`.
    #[arg(long, value_name = "URL")]
    endpoint: Option<String>,
    /// The model name the server knows. Default: `$GRASP_MODEL`.
    #[arg(long, value_name = "NAME")]
    model: Option<String>,
    /// Most rounds of repair (requests answered by the model); `generate`
    /// adds one for the first draft.
    #[arg(long, default_value_t = 3, value_name = "K")]
    max_rounds: u32,
    /// Limit of one request, in seconds.
    #[arg(long, default_value_t = 120.0, value_name = "SECONDS")]
    timeout_s: f64,
    /// Limit of the whole run (every request, retry and wait), in seconds.
    #[arg(long, default_value_t = 300.0, value_name = "SECONDS")]
    deadline_s: f64,
    /// Retries of a request that failed with a timeout, a connection error,
    /// HTTP 429 or 5xx, or a cut-off body (exponential backoff).
    #[arg(long, default_value_t = 2, value_name = "N")]
    retries: u32,
    /// The first wait between retries, in milliseconds; it doubles each time.
    #[arg(long, default_value_t = 500, value_name = "MS", hide = true)]
    backoff_ms: u64,
    /// Do not ask for structured output (`response_format`); ask for JSON in
    /// the reply text.
    #[arg(long)]
    no_structured: bool,
    /// Sent as `max_tokens` (as `max_completion_tokens` when the server asks
    /// for that field).
    #[arg(long, value_name = "N")]
    max_tokens: Option<u32>,
    /// Sampling temperature; `none` sends no `temperature` field (for
    /// models that accept only their own).
    #[arg(long, default_value = "0", value_parser = parse_temperature, value_name = "T|none")]
    temperature: Temperature,
    /// Sent as `seed` (servers that support it sample reproducibly).
    #[arg(long, value_name = "N")]
    seed: Option<u64>,
    /// An extra request header, `'Name: value'` (repeatable), sent on every
    /// request; the value of one whose name reads like a credential
    /// (`Authorization`, `Api-Key`, `X-Api-Key`, `Cookie`…) is never
    /// printed or logged.
    #[arg(long = "header", value_name = "'NAME: VALUE'")]
    headers: Vec<String>,
    /// Append every round (request, reply, what was read, diagnostics,
    /// tokens) to FILE as JSON lines.
    #[arg(long, value_name = "FILE")]
    transcript: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = ReportFormat::Human)]
    format: ReportFormat,
}

#[derive(clap::Args, Debug)]
pub(crate) struct RepairArgs {
    /// A LongVIL task file (`.json`).
    task: PathBuf,
    /// Overwrite the task file with the repaired one (only when it checks).
    #[arg(long)]
    write: bool,
    #[command(flatten)]
    model: ModelArgs,
}

#[derive(clap::Args, Debug)]
pub(crate) struct GenerateArgs {
    /// The plan: a file or the text itself, as `{"action_sequences": [...]}`
    /// JSON or one action per line (`pick('green cuboid')`).
    #[arg(long, value_name = "TEXT|FILE")]
    plan: String,
    /// The LongVIL task file whose objects and positions the code is for
    /// (its plan and code are replaced).
    #[arg(long, value_name = "TASK")]
    task: PathBuf,
    /// Write the resulting task here (only when it checks) instead of
    /// printing it.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
}

const CONFIGURE_HINT: &str = "\
grasp talks to a model only when told where one is. Pass `--endpoint URL --model NAME`,
or set GRASP_ENDPOINT (or OPENAI_BASE_URL) and GRASP_MODEL. Any OpenAI-compatible server
works; a key, when the server needs one, is read from GRASP_API_KEY or else OPENAI_API_KEY.

  vLLM:    vllm serve Qwen/Qwen2.5-7B-Instruct --port 8000
           grasp repair TASK.json --endpoint http://127.0.0.1:8000/v1 --model Qwen/Qwen2.5-7B-Instruct
  Ollama:  ollama pull qwen2.5:7b
           grasp repair TASK.json --endpoint http://127.0.0.1:11434/v1 --model qwen2.5:7b";

/// `--temperature`: a number, or `None` for `none`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Temperature(Option<f64>);

fn parse_temperature(s: &str) -> Result<Temperature, String> {
    let t = s.trim();
    if t.eq_ignore_ascii_case("none") {
        return Ok(Temperature(None));
    }
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() && (0.0..=2.0).contains(&v) => Ok(Temperature(Some(v))),
        _ => Err(format!(
            "`{s}` is not a temperature: a number from 0 to 2, or `none` to send none"
        )),
    }
}

/// `grasp repair`.
pub(crate) fn run_repair(args: RepairArgs) -> ExitCode {
    let mut run = match Run::start(&args.model, "repair") {
        Ok(r) => r,
        Err(code) => return code,
    };
    let name = args.task.display().to_string();
    let text = match read_task(&args.task) {
        Ok(t) => t,
        Err(e) => return run.fail_usage(&e),
    };
    let state = match run.check(&name, text) {
        Ok(s) => s,
        Err(code) => return code,
    };
    if !state.has_errors() {
        run.say(&format!("{name}: already checks; nothing to repair"));
        return run.finish(Finish {
            status: "already_checks",
            state: &state,
            write_to: None,
            rounds: 0,
            print_result: false,
        });
    }
    if let Err(code) = run.fixable(&state) {
        return code;
    }
    let budget = args.model.max_rounds;
    let outcome = run.drive(state, budget, false);
    run.conclude(
        outcome,
        args.write.then_some(args.task.as_path()),
        !args.write,
    )
}

/// `grasp generate`.
pub(crate) fn run_generate(args: GenerateArgs) -> ExitCode {
    let mut run = match Run::start(&args.model, "generate") {
        Ok(r) => r,
        Err(code) => return code,
    };
    let actions = match read_plan(&args.plan) {
        Ok(a) => a,
        Err(e) => return run.fail_usage(&e),
    };
    // The text checked is the task with the plan put in: on disk under no
    // name, so diagnostics name it by where its parts came from.
    let plan_from = match plan_file(&args.plan) {
        Some(p) => format!("the plan `{}`", p.display()),
        None => "the inline plan".to_string(),
    };
    let name = match plan_file(&args.plan) {
        Some(p) => format!("<{} on {}>", p.display(), args.task.display()),
        None => format!("<inline plan on {}>", args.task.display()),
    };
    run.plan_from = Some(plan_from);
    let base = match read_task(&args.task) {
        Ok(t) => t,
        Err(e) => return run.fail_usage(&e),
    };
    let text = match task::with_plan(&base, &actions).and_then(|t| task::with_code(&t, &[])) {
        Ok(t) => t,
        Err(e) => return run.fail_usage(&format!("{}: {e}", args.task.display())),
    };
    let state = match run.check(&name, text) {
        Ok(s) => s,
        Err(code) => return code,
    };
    if let Err(code) = run.fixable(&state) {
        return code;
    }
    // One request for the first draft, then the repair rounds.
    let budget = args.model.max_rounds.saturating_add(1);
    let outcome = run.drive(state, budget, true);
    let print = args.out.is_none();
    run.conclude(outcome, args.out.as_deref(), print)
}

/// The task as the checker saw it.
struct State {
    name: String,
    /// `generate`: where the plan came from (`the inline plan`), for
    /// hints in its terms.
    plan_from: Option<String>,
    text: String,
    session: Session,
    file: FileId,
    diagnostics: Vec<Diagnostic>,
    view: TaskView,
}

impl State {
    fn errors(&self) -> impl Iterator<Item = &Diagnostic> {
        self.diagnostics.iter().filter(|d| d.is_error())
    }

    fn has_errors(&self) -> bool {
        self.errors().next().is_some()
    }

    fn steps(&self) -> Vec<String> {
        self.view.steps.iter().map(task::StepCode::text).collect()
    }

    /// The steps the errors are in, sorted.
    fn failing(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self
            .errors()
            .filter_map(|d| prompt::step_of(d, &self.view, self.file))
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    fn json_diagnostics(&self) -> Vec<Value> {
        self.diagnostics
            .iter()
            .map(|d| to_json(&self.session.sources, d))
            .collect()
    }

    fn model_diagnostics(&self) -> Vec<Value> {
        self.errors()
            .map(|d| prompt::diagnostic_for_model(&self.session.sources, d, &self.view, self.file))
            .collect()
    }

    /// `1 error (E0502 in step 4)`.
    fn error_summary(&self) -> String {
        let errors: Vec<&Diagnostic> = self.errors().collect();
        let mut parts: Vec<String> = errors
            .iter()
            .map(|d| match prompt::step_of(d, &self.view, self.file) {
                Some(s) => format!("{} in step {s}", d.code.as_str()),
                None => d.code.as_str().to_string(),
            })
            .collect();
        parts.dedup();
        format!("{} ({})", plural(errors.len(), "error"), parts.join(", "))
    }
}

/// How the loop ended.
enum Outcome {
    Checks {
        state: State,
        rounds: u32,
    },
    OutOfRounds {
        state: State,
        rounds: u32,
    },
    EndpointFailed {
        state: State,
        rounds: u32,
        error: String,
    },
    /// The model answered, but with something no further round changes
    /// (a refusal, a tool call), or the run's deadline passed.
    Stopped {
        state: State,
        rounds: u32,
        /// The summary's `status`.
        status: &'static str,
        /// Why, for the last line (`the model refused`).
        why: &'static str,
        error: String,
        exit: u8,
    },
}

/// The state a round starts from, as the request shows it: each step's
/// code, the steps the errors are in and the errors in the model's terms;
/// and whether it asks for code for the plan (`generate`) or a repair.
struct Now {
    steps: Vec<String>,
    failing: Vec<usize>,
    diagnostics: Vec<Value>,
    generating: bool,
}

/// What one round of the loop ended in.
enum Round {
    /// The run ends.
    End(Outcome),
    /// The reply could not be used (why, told to the model in the next
    /// request); the state is unchanged.
    Unusable(State, String),
    /// The reply was spliced in and checked: the new state.
    Applied(State),
}

struct Finish<'a> {
    status: &'a str,
    state: &'a State,
    write_to: Option<&'a Path>,
    rounds: u32,
    print_result: bool,
}

/// One invocation: the client, the transcript, the totals.
struct Run {
    command: &'static str,
    client: ChatClient,
    transcript: Transcript,
    redactor: Redactor,
    format: ReportFormat,
    schema: Value,
    usage: Usage,
    requests: u32,
    replies_without_usage: u32,
    started: Instant,
    deadline_s: f64,
    model_time: Duration,
    endpoint: String,
    /// `generate`: where the plan came from.
    plan_from: Option<String>,
    /// The `--header`s as the transcript records them (credentials
    /// redacted); `None` without any.
    headers: Option<Value>,
}

/// An environment variable that is set and not blank.
fn env_var(k: &str) -> Option<String> {
    std::env::var(k).ok().filter(|v| !v.trim().is_empty())
}

/// The key (`GRASP_API_KEY`, else `OPENAI_API_KEY`), the `--header`s, and
/// the redactor that hides both the key and every credential header's
/// value from what grasp prints and records.
fn secrets(args: &ModelArgs) -> Result<(Option<String>, HeaderMap, Redactor), ExitCode> {
    let key = env_var("GRASP_API_KEY").or_else(|| env_var("OPENAI_API_KEY"));
    let mut redactor = Redactor::new(key.as_deref());
    let headers = match parse_headers(&args.headers) {
        Ok(h) => h,
        Err(m) => {
            // The value may be a secret: the message names only the
            // header.
            errln!("error: {m}");
            return Err(ExitCode::from(2));
        }
    };
    for (name, value) in &headers {
        if is_credential(name.as_str()) {
            if let Ok(v) = value.to_str() {
                redactor.add(v);
            }
        }
    }
    Ok((key, headers, redactor))
}

/// The endpoint (`--endpoint`, `GRASP_ENDPOINT`, `OPENAI_BASE_URL`),
/// normalised, and the model (`--model`, `GRASP_MODEL`); the error to show
/// when either is missing or the endpoint is not a URL.
fn endpoint_and_model(args: &ModelArgs, command: &str) -> Result<(String, String), String> {
    let Some(endpoint) = args
        .endpoint
        .clone()
        .or_else(|| env_var("GRASP_ENDPOINT"))
        .or_else(|| env_var("OPENAI_BASE_URL"))
    else {
        return Err(format!(
            "error: no model endpoint configured for `grasp {command}`\n\n{CONFIGURE_HINT}"
        ));
    };
    let endpoint =
        normalise_endpoint(&endpoint).map_err(|m| format!("error: {m}\n\n{CONFIGURE_HINT}"))?;
    let Some(model) = args.model.clone().or_else(|| env_var("GRASP_MODEL")) else {
        return Err(format!(
            "error: no model named: pass `--model NAME` (the name the server at {endpoint} \
             serves) or set GRASP_MODEL\n\n{CONFIGURE_HINT}"
        ));
    };
    Ok((endpoint, model))
}

/// The error to show when a time limit or the round count is out of range.
fn within_limits(args: &ModelArgs) -> Result<(), &'static str> {
    if !(args.timeout_s.is_finite() && args.timeout_s > 0.0 && args.timeout_s <= 86_400.0) {
        return Err("error: `--timeout-s` must be a number of seconds above 0 (and at most a day)");
    }
    if !(args.deadline_s.is_finite() && args.deadline_s > 0.0 && args.deadline_s <= 86_400.0) {
        return Err(
            "error: `--deadline-s` must be a number of seconds above 0 (and at most a day)",
        );
    }
    if args.max_rounds == 0 {
        return Err("error: `--max-rounds` must be at least 1");
    }
    Ok(())
}

impl Run {
    /// The run `grasp repair` or `grasp generate` (`command`) makes from its
    /// arguments and the environment: the key, the endpoint, the model, the
    /// client and the transcript; exit code 2, with the reason on stderr,
    /// when one is missing or out of range.
    fn start(args: &ModelArgs, command: &'static str) -> Result<Run, ExitCode> {
        let started = Instant::now();
        let (key, headers, redactor) = secrets(args)?;
        let fail = |m: String| {
            errln!("{}", redactor.redact(&m));
            ExitCode::from(2)
        };
        let (endpoint, model) = endpoint_and_model(args, command).map_err(fail)?;
        within_limits(args).map_err(|m| fail(m.to_string()))?;
        let transcript = Transcript::open(args.transcript.as_deref(), redactor.clone())
            .map_err(|e| fail(format!("error: {e}")))?;
        let config = ClientConfig {
            endpoint: endpoint.clone(),
            model,
            api_key: key,
            timeout: Duration::from_secs_f64(args.timeout_s),
            retries: args.retries.min(10),
            backoff: Duration::from_millis(args.backoff_ms.min(60_000)),
            structured: !args.no_structured,
            max_tokens: args.max_tokens,
            temperature: args.temperature.0,
            seed: args.seed,
            deadline: started + Duration::from_secs_f64(args.deadline_s),
            deadline_s: args.deadline_s,
            headers: headers.clone(),
        };
        let client =
            ChatClient::new(config, redactor.clone()).map_err(|e| fail(format!("error: {e}")))?;
        let mut schema = grasp_repair::schema::schema(grasp_repair::schema::SchemaKind::Code);
        // `$schema` is metadata; some servers reject keywords they do not know.
        if let Some(m) = schema.as_object_mut() {
            m.remove("$schema");
        }
        Ok(Run {
            command,
            client,
            transcript,
            redactor,
            format: args.format,
            schema,
            usage: Usage::default(),
            requests: 0,
            replies_without_usage: 0,
            started,
            deadline_s: args.deadline_s,
            model_time: Duration::ZERO,
            endpoint,
            plan_from: None,
            headers: logged_headers(&headers),
        })
    }

    /// A progress line or message on stderr.
    fn say(&self, m: &str) {
        errln!("{}", self.redactor.redact(m));
    }

    fn fail_usage(&self, m: &str) -> ExitCode {
        self.say(&format!("error: {m}"));
        ExitCode::from(2)
    }

    /// A round that ends the run: the error on stderr and in the round's
    /// transcript line.
    fn end_round(&mut self, line: &mut Value, error: &str) {
        self.say(error);
        put(line, "error", json!(error));
        self.log(line);
    }

    fn log(&mut self, line: &Value) {
        if let Err(e) = self.transcript.append(line) {
            self.say(&format!("warning: {e}"));
        }
    }

    /// Check a task text.
    fn check(&self, name: &str, text: String) -> Result<State, ExitCode> {
        if !looks_like_longvil(&text) || looks_like_prediction(&text) {
            self.say(&format!(
                "error: `{name}` is not a LongVIL task file (a JSON object with `object_list`, \
                 `positions`, `action_sequences` and `code`); `grasp {}` changes the code of a task",
                self.command
            ));
            return Err(ExitCode::from(2));
        }
        Ok(check_text(name, text, self.plan_from.as_deref()))
    }

    /// Stop early when errors lie outside the code (the plan is fixed and
    /// the scene is given): no model can fix them.
    fn fixable(&mut self, state: &State) -> Result<(), ExitCode> {
        let blocking: Vec<Diagnostic> = state
            .errors()
            .filter(|d| {
                d.code.stage().is_front_end()
                    && d.code != grasp_compiler::codes::Code::StepMismatch
                    && (d.span.file != state.file || !state.view.in_code(d.span.start as usize))
            })
            .cloned()
            .collect();
        if blocking.is_empty() {
            return Ok(());
        }
        self.emit_diagnostics(state, &blocking);
        self.say(&format!(
            "{}: {} outside the code (in the plan or the scene); `grasp {}` changes only the code, \
             so fix these first",
            state.name,
            plural(blocking.len(), "error"),
            self.command
        ));
        if self.format == ReportFormat::Json {
            let summary = self.summary("unfixable", state, 0, false, None);
            outln!("{}", self.redacted_summary(&summary));
        }
        Err(ExitCode::from(1))
    }

    /// The loop: ask, read, splice, check, until it checks or the budget is
    /// spent. `generate`: the first request asks for code for the plan (and
    /// so does every request until a reply gives usable code).
    fn drive(&mut self, mut state: State, budget: u32, mut generating: bool) -> Outcome {
        let mut problem: Option<String> = None;
        for round in 1..=budget {
            if let Some(error) = self.past_deadline(round) {
                return Outcome::Stopped {
                    state,
                    rounds: round - 1,
                    status: "deadline",
                    why: "the run's deadline passed",
                    error,
                    exit: 2,
                };
            }
            match self.round(round, state, generating, problem.take()) {
                Round::End(outcome) => return outcome,
                Round::Unusable(same, why) => {
                    state = same;
                    problem = Some(why);
                }
                Round::Applied(next) => {
                    generating = false;
                    if !next.has_errors() {
                        self.say(&format!("round {round}: the task checks"));
                        return Outcome::Checks {
                            state: next,
                            rounds: round,
                        };
                    }
                    self.say(&format!("round {round}: still {}", next.error_summary()));
                    state = next;
                }
            }
        }
        Outcome::OutOfRounds {
            state,
            rounds: budget,
        }
    }

    /// The error of round `round` when the run's deadline has passed before
    /// it starts.
    fn past_deadline(&self, round: u32) -> Option<String> {
        if self.started.elapsed() < Duration::from_secs_f64(self.deadline_s) {
            return None;
        }
        let error = format!(
            "round {round}: not started: the run's deadline (`--deadline-s {}`) has passed",
            self.deadline_s
        );
        self.say(&error);
        Some(error)
    }

    /// The request of a round: for code for the plan (`now.generating`), or to
    /// repair the failing steps; with the previous reply's problem, if any.
    fn messages(&self, state: &State, now: &Now, problem: Option<&str>) -> Vec<Value> {
        if now.generating {
            let mut m = prompt::generate_messages(&state.name, &state.text, &state.view);
            if let (Some(p), Some(last)) = (problem, m.last_mut()) {
                if let Some(Value::String(c)) = last.get_mut("content") {
                    c.push_str(&format!("\n\nYour previous reply could not be used: {p}."));
                }
            }
            m
        } else {
            prompt::RepairPrompt {
                task_name: &state.name,
                task_text: &state.text,
                view: &state.view,
                steps: &now.steps,
                diagnostics: &now.diagnostics,
                failing: &now.failing,
                previous_problem: problem,
            }
            .messages()
        }
    }

    /// One round: ask, then read, splice and check the reply.
    fn round(
        &mut self,
        round: u32,
        state: State,
        generating: bool,
        problem: Option<String>,
    ) -> Round {
        let now = Now {
            steps: state.steps(),
            failing: state.failing(),
            diagnostics: state.model_diagnostics(),
            generating,
        };
        let messages = self.messages(&state, &now, problem.as_deref());
        if generating {
            self.say(&format!(
                "round {round}: asking `{}` for code for {} (at {})",
                self.client.model(),
                plural(state.view.plan.len(), "plan step"),
                self.endpoint
            ));
        } else {
            self.say(&format!(
                "round {round}: {}; asking `{}` (at {})",
                state.error_summary(),
                self.client.model(),
                self.endpoint
            ));
        }
        match self.ask(round, &state, &now, &messages) {
            Ok((completion, line, elapsed)) => {
                self.use_reply(round, state, &now, &completion, line, elapsed)
            }
            Err(error) => Round::End(Outcome::EndpointFailed {
                state,
                rounds: round,
                error,
            }),
        }
    }

    /// Send a round's `messages`: the completion, the transcript's line of
    /// the round so far (request, reply and its metadata) and the time the
    /// model took; or the error, logged, when the endpoint failed.
    fn ask(
        &mut self,
        round: u32,
        state: &State,
        now: &Now,
        messages: &[Value],
    ) -> Result<(Completion, Value, Duration), String> {
        let asked = Instant::now();
        let schema = self.schema.clone();
        let redactor = self.redactor.clone();
        let result = self.client.complete(messages, &schema, &mut |n| {
            errln!("round {round}: {}", redactor.redact(&n));
        });
        let elapsed = asked.elapsed();
        self.model_time += elapsed;
        let structured_sent = self.client.structured();
        let request = self.client.body(messages, &self.schema, structured_sent);
        let mut line = json!({
            "event": "round",
            "command": self.command,
            "round": round,
            "kind": if now.generating { "generate" } else { "repair" },
            "task": state.name,
            "endpoint": self.client.url(),
            "request": request,
            "diagnostics_sent": now.diagnostics,
            "elapsed_ms": elapsed.as_millis() as u64,
        });
        if let Some(h) = &self.headers {
            put(&mut line, "headers", h.clone());
        }
        let completion = match result {
            Ok(c) => c,
            Err(e) => {
                self.requests += e.attempts();
                let error = format!("round {round}: {e}");
                self.say(&error);
                put(&mut line, "error", json!(e.to_string()));
                self.log(&line);
                return Err(error);
            }
        };
        self.account(&completion);
        put(&mut line, "attempts", json!(completion.attempts));
        put(&mut line, "reply", json!(completion.content));
        put(&mut line, "finish_reason", json!(completion.finish_reason));
        put(&mut line, "usage", usage_json(completion.usage));
        for n in &completion.notes {
            self.say(&format!("round {round}: note: {n}"));
        }
        if let Some(r) = &completion.reasoning {
            put(&mut line, "reasoning", json!(r));
        }
        if !completion.tool_calls.is_empty() {
            put(&mut line, "tool_calls", json!(completion.tool_calls));
        }
        if let Some(r) = &completion.refusal {
            put(&mut line, "refusal", json!(r));
        }
        Ok((completion, line, elapsed))
    }

    /// Read the reply of `completion`, splice it into the task and check
    /// the result; `line` is the round's transcript line, finished here.
    fn use_reply(
        &mut self,
        round: u32,
        state: State,
        now: &Now,
        completion: &Completion,
        mut line: Value,
        elapsed: Duration,
    ) -> Round {
        if let Some(stop) = completion.unusable() {
            let error = format!("round {round}: {}", stop.error);
            self.end_round(&mut line, &error);
            return Round::End(Outcome::Stopped {
                state,
                rounds: round,
                status: stop.status,
                why: stop.why,
                error,
                exit: stop.exit,
            });
        }
        let (content, cut) = self.reply_text(round, completion);
        let total = state.view.plan.len();
        let steps = &now.steps;
        let tokens = completion.usage.map_or_else(
            || "no token counts".to_string(),
            |u| format!("{} prompt + {} completion tokens", u.prompt, u.completion),
        );
        let read = match reply::read(content, total, &now.failing) {
            Ok(r) => r,
            Err(mut why) => {
                if cut {
                    why.push_str(
                        " (the reply was cut off at the token limit: finish_reason `length`)",
                    );
                }
                self.say(&format!(
                    "round {round}: the reply could not be used: {why} ({tokens}, {:.1} s)",
                    elapsed.as_secs_f64()
                ));
                put(&mut line, "problem", json!(why));
                self.log(&line);
                return Round::Unusable(state, why);
            }
        };
        let new_steps = read.apply(steps);
        let new_text = match task::with_code(&state.text, &new_steps) {
            Ok(t) => t,
            Err(e) => {
                // The text was checked before; this cannot happen unless
                // the task is not an object, which `check` refused.
                let error = format!("round {round}: cannot splice the reply into the task: {e}");
                self.end_round(&mut line, &error);
                return Round::End(Outcome::EndpointFailed {
                    state,
                    rounds: round,
                    error,
                });
            }
        };
        let (what, differs) = read.describe(steps, &new_steps, total);
        self.say(&format!(
            "round {round}: reply: {what} ({tokens}, {:.1} s)",
            elapsed.as_secs_f64()
        ));
        put(&mut line, "parsed", read.to_json());
        if differs.is_empty() && !now.generating {
            return self.unchanged(round, state, line);
        }
        let next = check_text(&state.name, new_text, state.plan_from.as_deref());
        put(&mut line, "diagnostics", json!(next.json_diagnostics()));
        put(&mut line, "checks", json!(!next.has_errors()));
        self.log(&line);
        Round::Applied(next)
    }

    /// Where a completion's reply is (said when it is the model's
    /// reasoning), and whether the token limit cut it off (said, with what
    /// to raise).
    fn reply_text<'c>(&self, round: u32, completion: &'c Completion) -> (&'c str, bool) {
        let (content, from_reasoning) = completion.answer();
        if from_reasoning {
            self.say(&format!(
                "round {round}: note: the message is empty; reading the reply from the \
                 model's `reasoning_content`"
            ));
        }
        let cut = completion.finish_reason.as_deref() == Some("length");
        if cut {
            let now = match self.client.max_tokens() {
                Some(n) => format!("raise `--max-tokens` (now {n})"),
                None => "pass a larger `--max-tokens N` (the server's default limit applied)"
                    .to_string(),
            };
            self.say(&format!(
                "round {round}: note: the reply was cut off at the token limit \
                 (finish_reason `length`); {now}"
            ));
        }
        (content, cut)
    }

    /// A repair reply that repeats the current code: logged, and the next
    /// request says so.
    fn unchanged(&mut self, round: u32, state: State, mut line: Value) -> Round {
        let why = "it repeats the current code unchanged, which has the errors shown";
        self.say(&format!(
            "round {round}: still {} (the reply changed nothing)",
            state.error_summary()
        ));
        put(&mut line, "problem", json!(why));
        put(&mut line, "diagnostics", json!(state.json_diagnostics()));
        put(&mut line, "checks", json!(false));
        self.log(&line);
        Round::Unusable(state, why.to_string())
    }

    fn account(&mut self, c: &Completion) {
        self.requests += c.attempts;
        match c.usage {
            Some(u) => {
                self.usage.prompt += u.prompt;
                self.usage.completion += u.completion;
                self.usage.total += u.total;
            }
            None => self.replies_without_usage += 1,
        }
    }

    /// Report the outcome: write or print the result, the diagnostics, the
    /// totals; the exit code.
    fn conclude(
        mut self,
        outcome: Outcome,
        write_to: Option<&Path>,
        print_result: bool,
    ) -> ExitCode {
        match outcome {
            Outcome::Checks { state, rounds } => {
                let status = if self.command == "generate" {
                    "generated"
                } else {
                    "repaired"
                };
                self.finish(Finish {
                    status,
                    state: &state,
                    write_to,
                    rounds,
                    print_result,
                })
            }
            Outcome::OutOfRounds { state, rounds } => {
                let errors: Vec<Diagnostic> = state.errors().cloned().collect();
                self.emit_diagnostics(&state, &state.diagnostics);
                self.say(&format!(
                    "{}: still {} after {}; nothing written",
                    state.name,
                    plural(errors.len(), "error"),
                    plural(rounds as usize, "round")
                ));
                self.report("out_of_rounds", &state, rounds, false, None);
                ExitCode::from(1)
            }
            Outcome::EndpointFailed {
                state,
                rounds,
                error,
            } => {
                self.say(&format!(
                    "{}: stopped: the model could not be asked; nothing written",
                    state.name
                ));
                self.report("endpoint_error", &state, rounds, false, Some(&error));
                ExitCode::from(2)
            }
            Outcome::Stopped {
                state,
                rounds,
                status,
                why,
                error,
                exit,
            } => {
                self.say(&format!("{}: stopped: {why}; nothing written", state.name));
                self.report(status, &state, rounds, false, Some(&error));
                ExitCode::from(exit)
            }
        }
    }

    fn finish(&mut self, f: Finish<'_>) -> ExitCode {
        let mut written = false;
        let mut code = ExitCode::SUCCESS;
        if let Some(path) = f.write_to {
            match write_atomically(path, &f.state.text) {
                Ok(()) => {
                    written = true;
                    self.say(&format!("{}: wrote {}", f.state.name, path.display()));
                }
                Err(e) => {
                    self.say(&format!("error: {e}"));
                    code = ExitCode::from(2);
                }
            }
        }
        if f.status == "repaired" || f.status == "generated" {
            let how = if f.status == "repaired" {
                "repaired"
            } else {
                "generated code"
            };
            let hint = if written || f.write_to.is_some() || self.command == "generate" {
                String::new()
            } else {
                " (printed on stdout; pass `--write` to overwrite the task file)".to_string()
            };
            self.say(&format!(
                "{}: {how}; checks after {}{hint}",
                f.state.name,
                plural(f.rounds as usize, "round")
            ));
        }
        if f.print_result && self.format == ReportFormat::Human && f.status != "already_checks" {
            // The task as it is: redacting it would change the code.
            out!("{}", f.state.text);
            if !f.state.text.ends_with('\n') {
                outln!();
            }
        }
        self.report(f.status, f.state, f.rounds, written, None);
        code
    }

    /// The totals (stderr in human mode), the summary object (stdout in
    /// JSON mode) and the transcript's summary line.
    fn report(
        &mut self,
        status: &str,
        state: &State,
        rounds: u32,
        written: bool,
        error: Option<&str>,
    ) {
        let summary = self.summary(status, state, rounds, written, error);
        if self.format == ReportFormat::Human {
            let u = self.usage;
            let missing = if self.replies_without_usage > 0 {
                format!(
                    " ({} without token counts)",
                    plural(self.replies_without_usage as usize, "reply")
                )
            } else {
                String::new()
            };
            self.say(&format!(
                "tokens: {} prompt + {} completion = {} total in {}{missing}; {:.1} s waiting for the model, {:.1} s in all",
                u.prompt,
                u.completion,
                u.total,
                plural(self.requests as usize, "request"),
                self.model_time.as_secs_f64(),
                self.started.elapsed().as_secs_f64()
            ));
        } else {
            outln!("{}", self.redacted_summary(&summary));
        }
        let mut line = summary;
        put(&mut line, "event", json!("summary"));
        self.log(&line);
    }

    /// The summary with the key redacted from everything but the task
    /// text it carries (`result`), which is printed as it is.
    fn redacted_summary(&self, summary: &Value) -> String {
        let mut v = self.redactor.redact_value(summary);
        if let (Some(r), Some(m)) = (summary.get("result"), v.as_object_mut()) {
            m.insert("result".into(), r.clone());
        }
        v.to_string()
    }

    fn summary(
        &self,
        status: &str,
        state: &State,
        rounds: u32,
        written: bool,
        error: Option<&str>,
    ) -> Value {
        let ok = status == "repaired" || status == "generated" || status == "already_checks";
        let mut v = json!({
            "command": self.command,
            "status": status,
            "task": state.name,
            "checks": !state.has_errors(),
            "rounds": rounds,
            "written": written,
            "model": self.client.model(),
            "endpoint": self.endpoint,
            "usage": {
                "prompt_tokens": self.usage.prompt,
                "completion_tokens": self.usage.completion,
                "total_tokens": self.usage.total,
                "requests": self.requests,
                "replies_without_usage": self.replies_without_usage,
            },
            "model_ms": self.model_time.as_millis() as u64,
            "elapsed_ms": self.started.elapsed().as_millis() as u64,
            "diagnostics": state.json_diagnostics(),
        });
        if ok {
            put(&mut v, "result", json!(state.text));
        }
        if let Some(e) = error {
            put(&mut v, "error", json!(e));
        }
        v
    }

    fn emit_diagnostics(&self, state: &State, diags: &[Diagnostic]) {
        if self.format == ReportFormat::Json {
            // The summary object carries them.
            return;
        }
        let color = std::env::var_os("NO_COLOR").is_none() && std::io::stderr().is_terminal();
        let text = render_human(&state.session.sources, diags, color, 100);
        let _ = std::io::stderr().write_all(self.redactor.redact(&text).as_bytes());
    }
}

fn put(v: &mut Value, k: &str, x: Value) {
    if let Some(m) = v.as_object_mut() {
        m.insert(k.to_string(), x);
    }
}

fn usage_json(u: Option<Usage>) -> Value {
    match u {
        Some(u) => json!({
            "prompt_tokens": u.prompt,
            "completion_tokens": u.completion,
            "total_tokens": u.total,
        }),
        None => Value::Null,
    }
}

fn check_text(name: &str, text: String, plan_from: Option<&str>) -> State {
    let mut session = Session::new();
    let file = session.add_file(name.to_string(), text.clone());
    let parsed = session.parse(file, InputFormat::LongVil);
    let out = session.compile_parsed(parsed, CompileOptions::default());
    let view = task::view(&text).unwrap_or(TaskView {
        plan: Vec::new(),
        objects: Vec::new(),
        steps: Vec::new(),
        code_range: None,
    });
    let mut diagnostics = out.diagnostics;
    diagnostics.retain(|d| d.severity != Severity::Advice);
    let plans = task::plan_ranges(&text);
    for d in &mut diagnostics {
        in_task_terms(d, file, &view, &plans, plan_from);
    }
    State {
        name: name.to_string(),
        plan_from: plan_from.map(str::to_string),
        text,
        session,
        file,
        diagnostics,
        view,
    }
}

/// Hints in the terms of a task file (the checker's speak of grasp
/// source: `add step 1 { … }`), and for `generate` in those of the plan it
/// was given: a finding in the plan names the action there.
fn in_task_terms(
    d: &mut Diagnostic,
    file: FileId,
    view: &TaskView,
    plans: &[std::ops::Range<usize>],
    plan_from: Option<&str>,
) {
    if d.span.file != file {
        return;
    }
    let at = d.span.start as usize;
    let Some(i) = plans.iter().position(|r| r.start <= at && at < r.end) else {
        return;
    };
    let action = view.plan.get(i).map_or("", String::as_str);
    let n = i + 1;
    if d.code == grasp_compiler::codes::Code::StepMismatch {
        d.help = Some(match plan_from {
            Some(from) => format!(
                "no code was written for action {n} of {from}, `{action}`: no reply gave code \
                 for it"
            ),
            None if i == 0 => format!(
                "add the code for `{action}` at the start of the task's `code`, ending with its \
                 action primitive"
            ),
            None => format!(
                "add the code for `{action}` to the task's `code`, after the code of step {i}, \
                 ending with its action primitive"
            ),
        });
        return;
    }
    if let Some(from) = plan_from {
        let note = format!("this is action {n} of {from}: `{action}`");
        d.help = Some(match d.help.take() {
            Some(h) => format!("{h}\n{note}"),
            None => note,
        });
    }
}

/// Read a task file as text (the checker reports what is wrong inside it).
fn read_task(path: &Path) -> Result<String, String> {
    let name = path.display();
    let meta =
        std::fs::metadata(path).map_err(|e| format!("cannot read `{name}`: {}", io_words(&e)))?;
    if meta.is_dir() {
        return Err(format!("`{name}` is a directory, not a task file"));
    }
    if meta.len() > 16 << 20 {
        return Err(format!(
            "`{name}` is larger than 16 MiB; a task file is a few KiB"
        ));
    }
    let bytes =
        std::fs::read(path).map_err(|e| format!("cannot read `{name}`: {}", io_words(&e)))?;
    String::from_utf8(bytes).map_err(|e| {
        format!(
            "`{name}` is not UTF-8 text (byte {}); run `grasp check {name}` for details",
            e.utf8_error().valid_up_to()
        )
    })
}

fn io_words(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => e.to_string(),
    }
}

/// The plan of `generate --plan`: a file's or the argument's text, as
/// `{"action_sequences": [...]}`, a JSON list of actions, or one action per
/// line.
/// The file `--plan` names, or `None` when it is the plan's text.
fn plan_file(arg: &str) -> Option<&Path> {
    let path = Path::new(arg);
    (!arg.contains('\n') && !arg.contains('(') && path.exists()).then_some(path)
}

fn read_plan(arg: &str) -> Result<Vec<String>, String> {
    let text = if let Some(path) = plan_file(arg) {
        read_task(path)?
    } else if arg.ends_with(".json") || arg.ends_with(".txt") {
        return Err(format!("cannot read the plan `{arg}`: no such file"));
    } else {
        arg.to_string()
    };
    let trimmed = text.trim();
    let actions: Vec<String> = if trimmed.starts_with('{') || trimmed.starts_with('[') {
        let v: Value = serde_json::from_str(trimmed)
            .map_err(|e| format!("the plan is not valid JSON: {e}"))?;
        let list = v.get("action_sequences").unwrap_or(&v);
        let Some(items) = list.as_array() else {
            return Err(
                "the plan must be {\"action_sequences\": [\"pick('…')\", …]}, a JSON list of actions, or one action per line"
                    .into(),
            );
        };
        items
            .iter()
            .map(|a| {
                a.as_str().map(|s| s.trim().to_string()).ok_or_else(|| {
                    format!("the plan's actions are strings such as \"pick('green cuboid')\", found `{a}`")
                })
            })
            .collect::<Result<_, _>>()?
    } else {
        trimmed
            .lines()
            .map(|l| strip_numbering(l.trim()))
            .filter(|l| !l.is_empty())
            .map(str::to_string)
            .collect()
    };
    if actions.is_empty() {
        return Err("the plan has no actions".into());
    }
    Ok(actions)
}

/// `1. pick('a')`, `- pick('a')` → `pick('a')`.
fn strip_numbering(line: &str) -> &str {
    let l = line.trim_start_matches(['-', '*']).trim_start();
    let digits = l.len() - l.trim_start_matches(|c: char| c.is_ascii_digit()).len();
    if digits > 0 {
        if let Some(rest) = l.get(digits..) {
            if let Some(r) = rest
                .strip_prefix('.')
                .or_else(|| rest.strip_prefix(')'))
                .or_else(|| rest.strip_prefix(':'))
            {
                return r.trim();
            }
        }
    }
    l.trim()
}

/// Write via a temporary file in the same directory and a rename, so an
/// interrupted write never leaves half a task file.
fn write_atomically(path: &Path, text: &str) -> Result<(), String> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let file_name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("task.json");
    let tmp = dir.join(format!(".{file_name}.grasp-{}.tmp", std::process::id()));
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            format!("cannot write `{}`: {}", path.display(), io_words(&e))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_from_text() {
        assert_eq!(
            read_plan("1. pick('a')\n2) place('b','left')\n\n").unwrap(),
            ["pick('a')", "place('b','left')"]
        );
        assert_eq!(
            read_plan(r#"{"action_sequences": ["pick('a')"]}"#).unwrap(),
            ["pick('a')"]
        );
        assert!(read_plan("[1]").is_err());
        assert!(read_plan("  ").is_err());
        assert!(read_plan("plan.json").is_err());
    }
}
