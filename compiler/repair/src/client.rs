//! A small client for the OpenAI-compatible chat-completions API
//! (`POST {endpoint}/chat/completions`), which OpenAI, vLLM, llama.cpp's
//! server and Ollama all speak.
//!
//! What it does for the repair loop:
//! - bounded retries with exponential backoff on connection errors,
//!   timeouts, 429 and 5xx, and on a 200 whose body is not JSON (a body cut
//!   off in transit); `Retry-After` (seconds or an HTTP date) is honoured up
//!   to [`MAX_WAIT`], and a longer asked wait ends the attempts at once;
//! - one overall deadline for the run: no attempt outlives it and no wait
//!   runs past it;
//! - structured output through `response_format: {"type": "json_schema"}`,
//!   dropped for the rest of the run when the first structured request is
//!   answered with 400, 422 or 5xx (servers reject a schema in many ways);
//! - `max_tokens`, resent once as `max_completion_tokens` when a 400 names
//!   that field;
//! - replies as servers really send them: `message.content` (a string or
//!   parts), legacy `choices[].text`, `reasoning_content`, `refusal`,
//!   `tool_calls`, and an SSE stream nobody asked for;
//! - extra headers (`--header`) on every request; the values of those whose
//!   name reads like a credential are redacted like the key;
//! - proxies from `HTTPS_PROXY`/`HTTP_PROXY`/`ALL_PROXY` (and `NO_PROXY`),
//!   never for a loopback endpoint, and named in connection errors;
//! - TLS and certificate failures in words, with what to do, never retried;
//! - the API key is sent only as a bearer token (unless `--header` sets
//!   `Authorization` itself). Error bodies from the
//!   server pass through [`Redactor`] (a server may echo the key); the reply
//!   itself is returned as sent, never altered.
//!
//! Blocking reqwest (it runs its own small runtime thread); the CLI is
//! synchronous and sends one request at a time.

use crate::transcript::Redactor;
/// The `--header`s a request carries (re-exported for the command line,
/// which does not depend on the HTTP client itself).
pub use reqwest::header::HeaderMap;
use serde_json::{json, Value};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// The longest wait between two attempts; a server that asks for more is
/// not retried.
pub const MAX_WAIT: Duration = Duration::from_secs(30);

/// How much of an error body goes into a message.
const EXCERPT: usize = 300;

/// Where and how to ask.
#[derive(Debug, Clone)]
pub struct ClientConfig {
    /// The base URL, without a trailing `/` (`http://127.0.0.1:8000/v1`).
    pub endpoint: String,
    /// The model asked for (the request's `model` field).
    pub model: String,
    /// Sent as `Authorization: Bearer …`; never logged (see [`Redactor`]).
    pub api_key: Option<String>,
    /// The limit of one request, connection to last byte.
    pub timeout: Duration,
    /// Attempts after the first one, for failures worth retrying.
    pub retries: u32,
    /// The first wait between attempts; it doubles each time.
    pub backoff: Duration,
    /// Ask for structured output (until the server refuses it).
    pub structured: bool,
    /// The token limit of a reply; `None`: none sent.
    pub max_tokens: Option<u32>,
    /// `None`: no `temperature` field.
    pub temperature: Option<f64>,
    /// The request's `seed`, for servers that sample reproducibly; `None`: none sent.
    pub seed: Option<u64>,
    /// The end of the run's time (`--deadline-s`).
    pub deadline: Instant,
    /// `--deadline-s`, for messages.
    pub deadline_s: f64,
    /// `--header`, sent on every request.
    pub headers: reqwest::header::HeaderMap,
}

/// The token counts of one reply, from the API's `usage`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Usage {
    /// Tokens of the request (`prompt_tokens`).
    pub prompt: u64,
    /// Tokens of the reply (`completion_tokens`).
    pub completion: u64,
    /// Both (`total_tokens`).
    pub total: u64,
}

/// A reply the server completed.
#[derive(Debug, Clone, Default)]
pub struct Completion {
    /// The assistant message's text (empty when the server sent none).
    pub content: String,
    /// Why the server stopped (`stop`, `length`, ...), as it says.
    pub finish_reason: Option<String>,
    /// `None` when the server sent no `usage`.
    pub usage: Option<Usage>,
    /// Requests sent for this reply, retries included.
    pub attempts: u32,
    /// Whether this request asked for structured output.
    pub structured: bool,
    /// `message.refusal`: the model declined.
    pub refusal: Option<String>,
    /// The names of the functions in `message.tool_calls`.
    pub tool_calls: Vec<String>,
    /// `reasoning_content` (or `reasoning`): the model's thinking, sent
    /// apart from the answer.
    pub reasoning: Option<String>,
    /// How the reply was unusual (legacy `text`, a stream), for the user.
    pub notes: Vec<String>,
}

/// A completion that carries no answer to read, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Unusable {
    /// The status the run ends with: `model_refused`, `tool_call`.
    pub status: &'static str,
    /// Why, in a few words.
    pub why: &'static str,
    /// What happened, in a sentence.
    pub error: String,
    /// The exit code: 1 for the model's refusal, 2 for a server or
    /// template that forces tool calls.
    pub exit: u8,
}

impl Completion {
    /// Whether the completion carries no answer to read: the model
    /// refused, or answered with nothing but tool calls (grasp offers
    /// none).
    pub fn unusable(&self) -> Option<Unusable> {
        if let Some(r) = &self.refusal {
            return Some(Unusable {
                status: "model_refused",
                why: "the model refused",
                error: format!("the model refused to answer: \"{}\"", excerpt(r)),
                exit: 1,
            });
        }
        if self.content.trim().is_empty() && !self.tool_calls.is_empty() {
            let names: Vec<String> = self.tool_calls.iter().map(|n| format!("`{n}`")).collect();
            return Some(Unusable {
                status: "tool_call",
                why: "the model answered with a tool call",
                error: format!(
                    "the model answered with a tool call ({}) instead of a message; \
                     grasp offers no tools, so the server or its chat template forces tool calls",
                    names.join(", ")
                ),
                exit: 2,
            });
        }
        None
    }

    /// The text to read the answer from: the message, or — when it is
    /// empty — the model's `reasoning_content`, with `true` (say so).
    pub fn answer(&self) -> (&str, bool) {
        match &self.reasoning {
            Some(r) if self.content.trim().is_empty() => (r, true),
            _ => (&self.content, false),
        }
    }
}

/// Why no reply came.
#[derive(Debug, Clone, PartialEq)]
pub enum ChatError {
    /// Every attempt failed with a failure worth retrying (or the next
    /// wait was longer than grasp waits); the last one is described.
    GaveUp {
        /// Requests sent.
        attempts: u32,
        /// The last failure, in words.
        last: String,
    },
    /// The server refused the request (4xx other than 429): retrying the
    /// same request cannot help.
    Refused {
        /// The HTTP status.
        status: u16,
        /// The server's error message (an excerpt of its body).
        message: String,
        /// Requests sent.
        attempts: u32,
    },
    /// The server answered 200 with something that is not a completion and
    /// will not become one on a retry.
    Unreadable {
        /// Requests sent.
        attempts: u32,
        /// What was wrong with the answer.
        message: String,
    },
    /// A failure no retry can fix (a TLS handshake or a certificate
    /// refused).
    NoRetry {
        /// Requests sent.
        attempts: u32,
        /// The failure, in words.
        message: String,
    },
    /// The client could not be built (bad endpoint URL, TLS setup).
    Setup(String),
}

impl ChatError {
    /// Requests this error cost.
    pub fn attempts(&self) -> u32 {
        match self {
            ChatError::GaveUp { attempts, .. }
            | ChatError::Unreadable { attempts, .. }
            | ChatError::Refused { attempts, .. }
            | ChatError::NoRetry { attempts, .. } => *attempts,
            ChatError::Setup(_) => 0,
        }
    }
}

impl std::fmt::Display for ChatError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ChatError::GaveUp { attempts, last } => {
                let tries = if *attempts == 1 {
                    "1 attempt".to_string()
                } else {
                    format!("{attempts} attempts")
                };
                write!(f, "{last} (gave up after {tries})")
            }
            ChatError::Refused {
                status, message, ..
            } => {
                write!(
                    f,
                    "the endpoint refused the request: HTTP {status}: {message}"
                )
            }
            ChatError::Unreadable { message, .. } => f.write_str(message),
            ChatError::NoRetry { message, .. } => write!(f, "{message} (not retried)"),
            ChatError::Setup(m) => f.write_str(m),
        }
    }
}

/// What [`ChatClient::after_failure`] decides.
enum AfterFailure {
    /// Ask again at once, changed (not counted as a retry).
    AskAgain,
    /// Retry after a pause: the failure in words, and the wait the server
    /// asked for.
    Retry {
        what: String,
        asked: Option<Duration>,
    },
}

/// One failed attempt.
enum Attempt {
    /// Worth another try; `wait` is the server's `Retry-After`.
    Retry {
        what: String,
        wait: Option<Duration>,
    },
    /// A non-2xx answer; [`ChatClient::complete`] decides what follows.
    Http {
        status: u16,
        /// The error message in words (redacted).
        message: String,
        /// The raw error body (redacted), to look for field names.
        body: String,
        wait: Option<Duration>,
    },
    /// The run's deadline leaves no time for this attempt.
    Deadline(String),
    Fatal(ChatError),
}

/// An OpenAI-compatible chat client: one [`ClientConfig`], the HTTP client
/// built for it, and what the server has shown it accepts.
pub struct ChatClient {
    config: ClientConfig,
    http: reqwest::blocking::Client,
    redactor: Redactor,
    /// The field the token limit goes in (`max_tokens`, or
    /// `max_completion_tokens` once the server asked for it).
    max_tokens_field: &'static str,
    /// A structured request has been answered: its failures from now on are
    /// failures, not a sign that the server rejects the schema.
    structured_confirmed: bool,
    /// The proxy requests go through, and the variable that set it.
    proxy: Option<(String, &'static str)>,
}

impl ChatClient {
    /// A client for `config`, with its proxy chosen (never for loopback);
    /// `redactor` hides the credentials in every message.
    pub fn new(config: ClientConfig, redactor: Redactor) -> Result<ChatClient, ChatError> {
        install_crypto_provider();
        let proxy = proxy_for(&config.endpoint, &|k| std::env::var(k).ok());
        let mut builder = reqwest::blocking::Client::builder()
            .timeout(config.timeout)
            .connect_timeout(config.timeout.min(Duration::from_secs(10)))
            .user_agent(concat!("grasp/", env!("CARGO_PKG_VERSION")));
        // The proxy is chosen here, not by reqwest, so that loopback never
        // goes through one and messages can name it.
        builder = match &proxy {
            Some((url, var)) => builder.proxy(reqwest::Proxy::all(url.as_str()).map_err(|e| {
                ChatError::Setup(format!(
                    "the proxy `{url}` (set by {var}) is not a usable proxy URL: {}",
                    root_cause(&e)
                ))
            })?),
            None => builder.no_proxy(),
        };
        let http = builder
            .build()
            .map_err(|e| ChatError::Setup(format!("cannot set up the HTTP client: {e}")))?;
        Ok(ChatClient {
            config,
            http,
            redactor,
            max_tokens_field: "max_tokens",
            structured_confirmed: false,
            proxy,
        })
    }

    /// The chat completions URL requests go to.
    pub fn url(&self) -> String {
        format!("{}/chat/completions", self.config.endpoint)
    }

    /// Whether requests still ask for structured output.
    pub fn structured(&self) -> bool {
        self.config.structured
    }

    /// The model asked for.
    pub fn model(&self) -> &str {
        &self.config.model
    }

    /// The token limit of a reply, if one is sent.
    pub fn max_tokens(&self) -> Option<u32> {
        self.config.max_tokens
    }

    /// The request body (what the transcript records, without the key).
    pub fn body(&self, messages: &[Value], schema: &Value, structured: bool) -> Value {
        let mut body = json!({
            "model": self.config.model,
            "messages": messages,
        });
        if let Some(map) = body.as_object_mut() {
            if let Some(t) = self.config.temperature {
                // `0`, not `0.0`, for a whole number: what the user typed.
                let v = if t.fract() == 0.0 && t.abs() < 1e9 {
                    json!(t as i64)
                } else {
                    json!(t)
                };
                map.insert("temperature".into(), v);
            }
            if let Some(s) = self.config.seed {
                map.insert("seed".into(), json!(s));
            }
            if let Some(n) = self.config.max_tokens {
                map.insert(self.max_tokens_field.into(), json!(n));
            }
            if structured {
                map.insert(
                    "response_format".into(),
                    json!({
                        "type": "json_schema",
                        "json_schema": {
                            "name": "grasp_code",
                            "schema": schema,
                            "strict": true,
                        }
                    }),
                );
            }
        }
        body
    }

    fn remaining(&self) -> Duration {
        self.config
            .deadline
            .saturating_duration_since(Instant::now())
    }

    fn deadline_words(&self) -> String {
        format!(
            "the run's deadline (`--deadline-s {}`)",
            self.config.deadline_s
        )
    }

    /// Send `messages`, retrying within the budget. `note` receives one
    /// line per retry or fallback, for the user.
    pub fn complete(
        &mut self,
        messages: &[Value],
        schema: &Value,
        note: &mut dyn FnMut(String),
    ) -> Result<Completion, ChatError> {
        let url = self.url();
        // `attempts` counts against `--retries`; `sent` is every request,
        // fallbacks included (what the totals and messages report).
        let mut attempts = 0u32;
        let mut sent = 0u32;
        let mut wait = self.config.backoff;
        loop {
            attempts += 1;
            sent += 1;
            let structured = self.config.structured;
            let body = self.body(messages, schema, structured);
            let failure = match self.attempt(&url, &body) {
                Ok(mut c) => {
                    c.attempts = sent;
                    c.structured = structured;
                    if structured {
                        self.structured_confirmed = true;
                    }
                    return Ok(c);
                }
                Err(f) => f,
            };
            let (what, asked) = match self.after_failure(failure, structured, sent, note)? {
                AfterFailure::AskAgain => {
                    // A change of request, not a retry of a failure.
                    attempts -= 1;
                    continue;
                }
                AfterFailure::Retry { what, asked } => (what, asked),
            };
            if attempts > self.config.retries {
                return Err(ChatError::GaveUp {
                    attempts: sent,
                    last: what,
                });
            }
            let pause = self.pause(&what, asked, wait, sent)?;
            note(format!(
                "note: {what}; retrying in {:.1} s (retry {} of {})",
                pause.as_secs_f64(),
                attempts,
                self.config.retries
            ));
            std::thread::sleep(pause);
            wait = (wait * 2).min(MAX_WAIT);
        }
    }

    /// What a failed request leads to: an error that ends the exchange
    /// (after `sent` requests), the same request asked again differently
    /// (`max_completion_tokens`, or without structured output, with a
    /// note), or a retry of a transient failure, with the wait the server
    /// asks for.
    fn after_failure(
        &mut self,
        failure: Attempt,
        structured: bool,
        sent: u32,
        note: &mut dyn FnMut(String),
    ) -> Result<AfterFailure, ChatError> {
        match failure {
            Attempt::Fatal(ChatError::Unreadable { message, .. }) => Err(ChatError::Unreadable {
                attempts: sent,
                message,
            }),
            Attempt::Fatal(ChatError::NoRetry { message, .. }) => Err(ChatError::NoRetry {
                attempts: sent,
                message,
            }),
            Attempt::Fatal(e) => Err(e),
            Attempt::Deadline(what) => Err(ChatError::GaveUp {
                attempts: sent,
                last: what,
            }),
            Attempt::Http {
                status: 400,
                message,
                body,
                ..
            } if self.max_tokens_field == "max_tokens"
                && self.config.max_tokens.is_some()
                && body.contains("max_completion_tokens") =>
            {
                note(format!(
                    "note: the endpoint wants `max_completion_tokens` instead of `max_tokens` \
                     (HTTP 400: {message}); asking again with it"
                ));
                self.max_tokens_field = "max_completion_tokens";
                Ok(AfterFailure::AskAgain)
            }
            Attempt::Http {
                status,
                message,
                body,
                ..
            } if structured
                && ((!self.structured_confirmed
                    && (status == 400 || status == 422 || status >= 500))
                    || ((status == 400 || status == 422) && mentions_response_format(&body))) =>
            {
                note(format!(
                    "note: the endpoint answered the first request with structured output \
                     with HTTP {status} ({message}); asking again without `response_format`, \
                     for JSON in the reply text"
                ));
                self.config.structured = false;
                Ok(AfterFailure::AskAgain)
            }
            Attempt::Http {
                status,
                message,
                wait,
                ..
            } if status == 429 || status >= 500 => Ok(AfterFailure::Retry {
                what: format!("HTTP {status} from {}: {message}", self.config.endpoint),
                asked: wait,
            }),
            Attempt::Http {
                status, message, ..
            } => Err(ChatError::Refused {
                status,
                message: format!("{message}{}", self.hint(status, &message)),
                attempts: sent,
            }),
            Attempt::Retry { what, wait } => Ok(AfterFailure::Retry { what, asked: wait }),
        }
    }

    /// How long to wait before retrying after `what`: the backoff `wait`,
    /// or longer when the server asks (`asked`, Retry-After); an error
    /// when the server asks for more than [`MAX_WAIT`] or the deadline
    /// leaves too little.
    fn pause(
        &self,
        what: &str,
        asked: Option<Duration>,
        wait: Duration,
        sent: u32,
    ) -> Result<Duration, ChatError> {
        if let Some(a) = asked.filter(|a| *a > MAX_WAIT) {
            return Err(ChatError::GaveUp {
                attempts: sent,
                last: format!(
                    "{what}; the server asks to wait {} before trying again (Retry-After), \
                     longer than grasp waits ({} s): try again later",
                    seconds(a),
                    MAX_WAIT.as_secs()
                ),
            });
        }
        let pause = asked.map_or(wait, |a| a.max(wait)).min(MAX_WAIT);
        let left = self.remaining();
        if pause >= left {
            return Err(ChatError::GaveUp {
                attempts: sent,
                last: format!(
                    "{what}; {} leaves {:.1} s, too little to wait {:.1} s and try again",
                    self.deadline_words(),
                    left.as_secs_f64(),
                    pause.as_secs_f64()
                ),
            });
        }
        Ok(pause)
    }

    /// What the user may do about a refused request.
    fn hint(&self, status: u16, message: &str) -> String {
        let m = message.to_ascii_lowercase();
        match status {
            401 | 403 => if self.config.api_key.is_some() {
                " (the key came from GRASP_API_KEY or OPENAI_API_KEY)"
            } else {
                " (no key was sent: set GRASP_API_KEY or OPENAI_API_KEY)"
            }
            .to_string(),
            404 if !has_version_segment(&self.config.endpoint) => format!(
                " (the endpoint `{e}` has no version in its path; OpenAI-compatible servers \
                 usually answer at `/v1/chat/completions`: try `--endpoint {e}/v1`)",
                e = self.config.endpoint
            ),
            400 | 422 if m.contains("temperature") => {
                " (the model may not accept this temperature: pass `--temperature none` to send none, \
                 or another value)"
                    .to_string()
            }
            400 | 422 if m.contains("seed") => " (drop `--seed`)".to_string(),
            _ => String::new(),
        }
    }

    /// One request, within the deadline: the completion, or why not.
    fn attempt(&self, url: &str, body: &Value) -> Result<Completion, Attempt> {
        let left = self.remaining();
        if left < Duration::from_millis(50) {
            return Err(Attempt::Deadline(format!(
                "{} was reached before the request to {} could be sent",
                self.deadline_words(),
                self.config.endpoint
            )));
        }
        let limit = self.config.timeout.min(left);
        let started = Instant::now();
        let by_deadline = limit < self.config.timeout;
        let response = self
            .request(url, body, limit)
            .send()
            .map_err(|e| self.transport(&e, started, limit, by_deadline))?;
        let status = response.status().as_u16();
        let header = |name: &str| {
            response
                .headers()
                .get(name)
                .and_then(|v| v.to_str().ok())
                .map(str::to_string)
        };
        let retry_after = header("retry-after").and_then(|v| retry_after(&v, SystemTime::now()));
        let event_stream = header("content-type").is_some_and(|t| t.contains("text/event-stream"));
        let text = response.text().map_err(|e| {
            if e.is_timeout() {
                self.transport(&e, started, limit, by_deadline)
            } else {
                Attempt::Retry {
                    what: format!(
                        "the reply from {} was cut off (HTTP {status})",
                        self.config.endpoint
                    ),
                    wait: None,
                }
            }
        })?;
        self.read_reply(status, &text, event_stream, retry_after)
    }

    /// The POST of `body` to `url`, answered within `limit`, with the
    /// configured headers and the key (unless a header already authorizes).
    fn request(
        &self,
        url: &str,
        body: &Value,
        limit: Duration,
    ) -> reqwest::blocking::RequestBuilder {
        let mut request = self
            .http
            .post(url)
            .json(body)
            .timeout(limit)
            .headers(self.config.headers.clone());
        if let Some(key) = &self.config.api_key {
            if !self
                .config
                .headers
                .contains_key(reqwest::header::AUTHORIZATION)
            {
                request = request.bearer_auth(key);
            }
        }
        request
    }

    /// A reply read: an HTTP error (its body redacted), a stream of
    /// server-sent events, or a JSON completion; what to do when it is
    /// none of them.
    fn read_reply(
        &self,
        status: u16,
        text: &str,
        event_stream: bool,
        retry_after: Option<Duration>,
    ) -> Result<Completion, Attempt> {
        if !(200..300).contains(&status) {
            // Error bodies may echo the request, key included.
            let body = self.redactor.redact(text);
            return Err(Attempt::Http {
                status,
                message: error_message(&body),
                body,
                wait: retry_after,
            });
        }
        // The reply is read as sent: redacting it would change the code.
        if event_stream || text.trim_start().starts_with("data:") {
            return parse_sse(text).map_err(|why| {
                Attempt::Fatal(ChatError::Unreadable {
                    attempts: 1,
                    message: self.redactor.redact(&format!(
                        "the endpoint sent a stream of server-sent events, which grasp did not ask \
                         for, and it could not be read ({why}); not retried: the server streams \
                         every reply"
                    )),
                })
            });
        }
        let value: Value = serde_json::from_str(text).map_err(|e| Attempt::Retry {
            what: self.redactor.redact(&format!(
                "the reply body is not JSON ({e}; {} bytes: `{}`)",
                text.len(),
                excerpt(text)
            )),
            wait: None,
        })?;
        parse_completion(&value).map_err(|what| Attempt::Retry {
            what: self.redactor.redact(&what),
            wait: None,
        })
    }

    fn transport(
        &self,
        e: &reqwest::Error,
        started: Instant,
        limit: Duration,
        by_deadline: bool,
    ) -> Attempt {
        let endpoint = &self.config.endpoint;
        if let Some(words) = tls_failure(e, &host_of(endpoint)) {
            return Attempt::Fatal(ChatError::NoRetry {
                attempts: 1,
                message: self.redactor.redact(&words),
            });
        }
        let via = match &self.proxy {
            Some((url, var)) => format!(" through the proxy {url}, set by {var}"),
            None => String::new(),
        };
        let what = if e.is_timeout() && e.is_connect() {
            format!(
                "cannot connect to {endpoint}{via}: no answer within {:.1} s",
                started.elapsed().as_secs_f64()
            )
        } else if e.is_timeout() {
            let why = if by_deadline {
                format!(": {} was reached", self.deadline_words())
            } else {
                " (`--timeout-s`)".to_string()
            };
            let what = format!(
                "no reply from {endpoint} within {:.1} s{why}",
                limit.as_secs_f64()
            );
            if by_deadline {
                return Attempt::Deadline(what);
            }
            what
        } else if e.is_connect() {
            let cause = root_cause(e);
            format!("cannot connect to {endpoint}{via}: {cause}")
        } else if e.is_builder() {
            return Attempt::Fatal(ChatError::Setup(format!(
                "`{endpoint}` is not a usable endpoint URL: {}",
                root_cause(e)
            )));
        } else {
            format!("the request to {endpoint}{via} failed: {}", root_cause(e))
        };
        Attempt::Retry {
            what: self.redactor.redact(&what),
            wait: None,
        }
    }
}

/// Whether a path segment of the URL reads like an API version (`v1`,
/// `v1beta`, `openai/v1`…).
fn has_version_segment(endpoint: &str) -> bool {
    let path = endpoint
        .split_once("://")
        .map_or(endpoint, |(_, rest)| rest)
        .split_once('/')
        .map_or("", |(_, p)| p);
    path.split('/').any(|s| {
        let mut c = s.chars();
        c.next() == Some('v') && c.next().is_some_and(|d| d.is_ascii_digit())
    })
}

/// The host of an endpoint URL, without port or brackets
/// (`http://[::1]:8000/v1` → `::1`).
fn host_of(endpoint: &str) -> String {
    let rest = endpoint.split_once("://").map_or(endpoint, |(_, r)| r);
    let authority = rest.split(['/', '?', '#']).next().unwrap_or("");
    let authority = authority.rsplit_once('@').map_or(authority, |(_, h)| h);
    if let Some(v6) = authority.strip_prefix('[') {
        return v6.split(']').next().unwrap_or("").to_string();
    }
    authority
        .split(':')
        .next()
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Whether a host is this machine (`localhost`, 127.0.0.0/8, `::1`).
fn is_loopback(host: &str) -> bool {
    let h = host.trim_end_matches('.');
    h.eq_ignore_ascii_case("localhost")
        || h.to_ascii_lowercase().ends_with(".localhost")
        || h.parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// The proxy a request to `endpoint` goes through, from the environment
/// as curl reads it: `HTTPS_PROXY` (for https) or `HTTP_PROXY` (for
/// http), else `ALL_PROXY`, each also in lower case; none for a loopback
/// host or one `NO_PROXY` lists (a name matches itself and its
/// subdomains, `*` every host).
fn proxy_for(
    endpoint: &str,
    env: &dyn Fn(&str) -> Option<String>,
) -> Option<(String, &'static str)> {
    let host = host_of(endpoint);
    if is_loopback(&host) {
        return None;
    }
    let var = |k: &str| env(k).filter(|v| !v.trim().is_empty());
    let no_proxy = var("NO_PROXY")
        .or_else(|| var("no_proxy"))
        .unwrap_or_default();
    let listed = no_proxy.split(',').map(str::trim).any(|n| {
        let n = n.trim_start_matches("*.").trim_start_matches('.');
        let n = n.split(':').next().unwrap_or(n).to_ascii_lowercase();
        n == "*" || (!n.is_empty() && (host == n || host.ends_with(&format!(".{n}"))))
    });
    if listed {
        return None;
    }
    let names: &[&'static str] = if endpoint.starts_with("https://") {
        &["HTTPS_PROXY", "https_proxy", "ALL_PROXY", "all_proxy"]
    } else {
        &["HTTP_PROXY", "http_proxy", "ALL_PROXY", "all_proxy"]
    };
    names.iter().find_map(|&k| {
        var(k).map(|v| {
            let v = v.trim();
            let url = if v.contains("://") {
                v.to_string()
            } else {
                format!("http://{v}")
            };
            (url, k)
        })
    })
}

/// A TLS or certificate failure in `e`'s chain, in words with what to do;
/// `None` when the failure is not one.
fn tls_failure(e: &(dyn std::error::Error + 'static), host: &str) -> Option<String> {
    let mut cur: Option<&(dyn std::error::Error + 'static)> = Some(e);
    let mut texts = Vec::new();
    while let Some(err) = cur {
        if let Some(t) = find_rustls(err) {
            return Some(tls_words(host, t));
        }
        // Not the outermost text: reqwest's names the URL.
        if !std::ptr::addr_eq(err, e) {
            texts.push(err.to_string().to_ascii_lowercase());
        }
        cur = err.source();
    }
    let all = texts.join(" ");
    (all.contains("certificate") || all.contains("tls handshake") || all.contains("ssl")).then(
        || {
            format!(
                "TLS handshake with {host} failed: {}; if the server uses a private CA, set \
                 SSL_CERT_FILE to a PEM file with its certificate",
                root_cause(e)
            )
        },
    )
}

/// The rustls error in one link of a chain: an `io::Error` (or several,
/// one inside the other) wraps it without making it its source.
fn find_rustls<'a>(e: &'a (dyn std::error::Error + 'static)) -> Option<&'a rustls::Error> {
    let mut cur: &(dyn std::error::Error + 'static) = e;
    loop {
        if let Some(t) = cur.downcast_ref::<rustls::Error>() {
            return Some(t);
        }
        let inner = cur.downcast_ref::<std::io::Error>()?.get_ref()?;
        cur = inner;
    }
}

/// `HandshakeFailure` → `handshake failure`.
fn spaced(name: &str) -> String {
    let mut out = String::new();
    for (i, c) in name.chars().enumerate() {
        if c.is_ascii_uppercase() && i > 0 {
            out.push(' ');
        }
        out.push(c.to_ascii_lowercase());
    }
    out
}

/// What a rustls error means for the user.
fn tls_words(host: &str, e: &rustls::Error) -> String {
    use rustls::CertificateError as C;
    const CA_HINT: &str =
        "if the server uses a private CA, set SSL_CERT_FILE to a PEM file with its certificate";
    let cert = |why: String| format!("TLS handshake with {host} failed: {why}; {CA_HINT}");
    match e {
        rustls::Error::InvalidCertificate(c) => cert(match c {
            C::UnknownIssuer => {
                "the server's certificate is not signed by a certificate authority this machine \
                 trusts"
                    .to_string()
            }
            C::Expired | C::ExpiredContext { .. } => "the server's certificate has expired".into(),
            C::NotValidYet | C::NotValidYetContext { .. } => {
                "the server's certificate is not valid yet (is this machine's clock right?)".into()
            }
            C::NotValidForName | C::NotValidForNameContext { .. } => {
                format!("the server's certificate is not for `{host}`")
            }
            C::Revoked => "the server's certificate has been revoked".into(),
            C::BadSignature | C::BadEncoding => "the server's certificate is malformed".into(),
            C::Other(o) if format!("{o:?}").contains("CaUsedAsEndEntity") => {
                "the server presents a certificate authority's certificate as its own (a CA \
                 certificate cannot identify a server; issue a server certificate from that CA)"
                    .into()
            }
            other => format!(
                "the server's certificate was refused ({})",
                spaced(format!("{other:?}").split('(').next().unwrap_or("invalid"))
            ),
        }),
        rustls::Error::InvalidMessage(_) | rustls::Error::InappropriateMessage { .. } => format!(
            "TLS handshake with {host} failed: the server did not answer in TLS; if it serves \
             plain HTTP, use an `http://` endpoint"
        ),
        rustls::Error::AlertReceived(a) => format!(
            "TLS handshake with {host} failed: the server ended it ({}); it may want a client \
             certificate or a TLS version grasp does not offer",
            spaced(&format!("{a:?}"))
        ),
        other => cert(other.to_string()),
    }
}

/// `1.5 s`, `60 min`.
fn seconds(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s >= 120.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{s:.1} s")
    }
}

/// `Retry-After`: seconds, or an HTTP date (then the time from `now` until
/// it; a date past is no wait).
fn retry_after(value: &str, now: SystemTime) -> Option<Duration> {
    let v = value.trim();
    if let Ok(s) = v.parse::<f64>() {
        return (s.is_finite() && s >= 0.0).then(|| Duration::from_secs_f64(s.min(1e9)));
    }
    let at = http_date(v)?;
    let now = now.duration_since(UNIX_EPOCH).ok()?.as_secs();
    Some(Duration::from_secs(at.saturating_sub(now)))
}

/// Seconds since the epoch of an IMF-fixdate (`Sun, 06 Nov 1994 08:49:37
/// GMT`), the form RFC 9110 says senders use.
fn http_date(v: &str) -> Option<u64> {
    let rest = v.split_once(',').map_or(v, |(_, r)| r).trim();
    let parts: Vec<&str> = rest.split_whitespace().collect();
    let [day, month, year, time, zone] = parts.as_slice() else {
        return None;
    };
    if !matches!(*zone, "GMT" | "UTC") {
        return None;
    }
    const MONTHS: [&str; 12] = [
        "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
    ];
    let month = MONTHS.iter().position(|m| m.eq_ignore_ascii_case(month))? as i64 + 1;
    let day: i64 = day.parse().ok()?;
    let year: i64 = year.parse().ok()?;
    let hms: Vec<i64> = time
        .split(':')
        .map(|x| x.parse().ok())
        .collect::<Option<_>>()?;
    let [h, m, s] = hms.as_slice() else {
        return None;
    };
    // Days from the civil date (Howard Hinnant's algorithm).
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (month + 9) % 12;
    let doy = (153 * mp + 2) / 5 + day - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    u64::try_from(days * 86_400 + h * 3600 + m * 60 + s).ok()
}

/// The innermost error message (reqwest's own says only "error sending
/// request").
fn root_cause(e: &(dyn std::error::Error + 'static)) -> String {
    let mut cur = e;
    while let Some(next) = cur.source() {
        cur = next;
    }
    cur.to_string()
}

/// The text of a message or delta field: a string, or a list of parts.
fn text_of(v: Option<&Value>) -> Option<String> {
    match v? {
        Value::String(s) => Some(s.clone()),
        Value::Array(parts) => Some(
            parts
                .iter()
                .filter_map(|p| p.get("text").and_then(Value::as_str).or_else(|| p.as_str()))
                .collect::<Vec<_>>()
                .join(""),
        ),
        _ => None,
    }
}

fn usage_of(v: &Value) -> Option<Usage> {
    v.get("usage").and_then(|u| {
        let n = |k: &str| u.get(k).and_then(Value::as_u64);
        let (prompt, completion) = (n("prompt_tokens"), n("completion_tokens"));
        (prompt.is_some() || completion.is_some()).then(|| {
            let prompt = prompt.unwrap_or(0);
            let completion = completion.unwrap_or(0);
            Usage {
                prompt,
                completion,
                total: n("total_tokens").unwrap_or(prompt + completion),
            }
        })
    })
}

/// The assistant message, finish reason and usage of a completion.
fn parse_completion(v: &Value) -> Result<Completion, String> {
    let choice = v
        .get("choices")
        .and_then(Value::as_array)
        .and_then(|c| c.first())
        .ok_or_else(|| format!("the reply has no `choices`: `{}`", excerpt(&v.to_string())))?;
    let message = choice.get("message");
    let field = |k: &str| text_of(message.and_then(|m| m.get(k))).filter(|s| !s.is_empty());
    let mut c = Completion {
        attempts: 1,
        ..Completion::default()
    };
    match field("content") {
        Some(s) => c.content = s,
        None => {
            // The completions API of old: `choices[].text`.
            if let Some(t) = choice.get("text").and_then(Value::as_str) {
                c.content = t.to_string();
                c.notes
                    .push("the server answered in the legacy `choices[].text` form".into());
            }
        }
    }
    c.refusal = field("refusal");
    c.reasoning = field("reasoning_content").or_else(|| field("reasoning"));
    c.tool_calls = message
        .and_then(|m| m.get("tool_calls"))
        .and_then(Value::as_array)
        .map(|calls| {
            calls
                .iter()
                .map(|t| {
                    t.pointer("/function/name")
                        .and_then(Value::as_str)
                        .unwrap_or("?")
                        .to_string()
                })
                .collect()
        })
        .unwrap_or_default();
    c.finish_reason = choice
        .get("finish_reason")
        .and_then(Value::as_str)
        .map(str::to_string);
    c.usage = usage_of(v);
    Ok(c)
}

/// A completion sent as server-sent events (`data: {chunk}` lines, then
/// `data: [DONE]`): the deltas joined.
fn parse_sse(text: &str) -> Result<Completion, String> {
    let mut c = Completion {
        attempts: 1,
        ..Completion::default()
    };
    let (mut content, mut reasoning, mut refusal) = (String::new(), String::new(), String::new());
    let mut chunks = 0usize;
    let mut done = false;
    for line in text.lines() {
        let Some(data) = line.strip_prefix("data:") else {
            continue;
        };
        let data = data.trim();
        if data == "[DONE]" {
            done = true;
            break;
        }
        let v: Value = serde_json::from_str(data)
            .map_err(|e| format!("event {} is not JSON: {e}", chunks + 1))?;
        chunks += 1;
        if let Some(u) = usage_of(&v) {
            c.usage = Some(u);
        }
        let Some(choice) = v.pointer("/choices/0") else {
            continue;
        };
        let part = choice.get("delta").or_else(|| choice.get("message"));
        let add = |buf: &mut String, k: &str| {
            if let Some(s) = text_of(part.and_then(|p| p.get(k))) {
                buf.push_str(&s);
            }
        };
        add(&mut content, "content");
        add(&mut reasoning, "reasoning_content");
        add(&mut refusal, "refusal");
        if let Some(t) = choice.get("text").and_then(Value::as_str) {
            content.push_str(t);
        }
        if let Some(calls) = part
            .and_then(|p| p.get("tool_calls"))
            .and_then(Value::as_array)
        {
            for t in calls {
                if let Some(n) = t.pointer("/function/name").and_then(Value::as_str) {
                    c.tool_calls.push(n.to_string());
                }
            }
        }
        if let Some(f) = choice.get("finish_reason").and_then(Value::as_str) {
            c.finish_reason = Some(f.to_string());
        }
    }
    if chunks == 0 {
        return Err("no `data:` event holds a chunk".into());
    }
    c.content = content;
    c.reasoning = Some(reasoning).filter(|s| !s.is_empty());
    c.refusal = Some(refusal).filter(|s| !s.is_empty());
    let end = if done || c.finish_reason.is_some() {
        ""
    } else {
        " (it ended without `[DONE]` or a finish reason)"
    };
    c.notes.push(format!(
        "the server streamed the reply as server-sent events, which grasp did not ask for; read its {chunks} chunks{end}"
    ));
    Ok(c)
}

fn mentions_response_format(body: &str) -> bool {
    let b = body.to_ascii_lowercase();
    b.contains("response_format") || b.contains("json_schema") || b.contains("response format")
}

/// `error.message` of an OpenAI-style error body, or the start of the body.
fn error_message(body: &str) -> String {
    let from_json = serde_json::from_str::<Value>(body).ok().and_then(|v| {
        let e = v.get("error")?;
        e.get("message")
            .and_then(Value::as_str)
            .or_else(|| e.as_str())
            .map(str::to_string)
    });
    match from_json {
        Some(m) => excerpt(&m),
        None if body.trim().is_empty() => "(empty body)".into(),
        None => excerpt(body),
    }
}

/// The first [`EXCERPT`] characters of `s`, on one line.
pub fn excerpt(s: &str) -> String {
    let one_line: String = s
        .trim()
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    if one_line.chars().count() > EXCERPT {
        let cut: String = one_line.chars().take(EXCERPT).collect();
        format!("{cut}…")
    } else {
        one_line
    }
}

/// rustls is built without a default provider (the aws-lc one costs
/// minutes of build time); install ring once per process.
#[expect(
    deprecated,
    reason = "ring's provider lacks post-quantum key exchange; aws-lc costs minutes of build time (BUILD-NOTES)"
)]
fn install_crypto_provider() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // An error means a provider is already installed, which is fine.
        let _ = rustls::crypto::ring::default_provider().install_default();
    });
}

/// Header names whose values are secrets.
pub fn is_credential(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    [
        "authorization",
        "api-key",
        "apikey",
        "api_key",
        "cookie",
        "token",
        "secret",
        "password",
    ]
    .iter()
    .any(|w| n.contains(w))
}

/// `--header 'Name: value'`, checked as HTTP allows.
pub fn parse_headers(raw: &[String]) -> Result<reqwest::header::HeaderMap, String> {
    use reqwest::header::{HeaderName, HeaderValue};
    let mut map = reqwest::header::HeaderMap::new();
    for h in raw {
        let Some((name, value)) = h.split_once(':') else {
            // Not quoted: it may be a bare secret.
            return Err("`--header` takes `'Name: value'`; one given has no `:`".to_string());
        };
        let name = name.trim();
        let n = HeaderName::from_bytes(name.as_bytes())
            .map_err(|_| format!("`--header`: `{name}` is not a header name"))?;
        if matches!(n.as_str(), "content-type" | "content-length" | "host") {
            return Err(format!(
                "`--header`: grasp sets `{name}` itself; it cannot be changed"
            ));
        }
        let mut v = HeaderValue::from_str(value.trim()).map_err(|_| {
            format!("`--header`: the value of `{name}` has characters a header cannot hold")
        })?;
        v.set_sensitive(is_credential(name));
        map.append(n, v);
    }
    Ok(map)
}

/// The headers for the transcript: names as given, credential values as
/// `[redacted]`.
pub fn logged_headers(map: &reqwest::header::HeaderMap) -> Option<Value> {
    if map.is_empty() {
        return None;
    }
    let mut out = serde_json::Map::new();
    for (name, value) in map {
        let v = if is_credential(name.as_str()) {
            crate::transcript::REDACTED.to_string()
        } else {
            value.to_str().unwrap_or("(not text)").to_string()
        };
        out.insert(name.as_str().to_string(), json!(v));
    }
    Some(Value::Object(out))
}

/// `http://host:port/v1` from what the user wrote (a trailing `/` or
/// `/chat/completions` is dropped).
pub fn normalise_endpoint(raw: &str) -> Result<String, String> {
    let mut e = raw.trim().trim_end_matches('/').to_string();
    if let Some(base) = e.strip_suffix("/chat/completions") {
        e = base.to_string();
    }
    if !(e.starts_with("http://") || e.starts_with("https://")) || e.len() <= "https://".len() {
        return Err(format!(
            "`{raw}` is not an endpoint URL: it starts with http:// or https://, e.g. http://127.0.0.1:8000/v1"
        ));
    }
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refusal_or_nothing_but_tool_calls_is_no_answer_and_an_empty_message_reads_the_reasoning() {
        let parsed = |v: Value| parse_completion(&v).unwrap();
        let refused = parsed(
            json!({"choices": [{"message": {"content": null, "refusal": "I cannot help"}}]}),
        );
        let stop = refused.unusable().unwrap();
        assert_eq!((stop.status, stop.exit), ("model_refused", 1));
        assert_eq!(stop.error, "the model refused to answer: \"I cannot help\"");
        let tools = parsed(
            json!({"choices": [{"message": {"content": "", "tool_calls": [
            {"type": "function", "function": {"name": "run", "arguments": "{}"}}]}}]}),
        );
        let stop = tools.unusable().unwrap();
        assert_eq!((stop.status, stop.exit), ("tool_call", 2));
        assert!(stop.error.contains("(`run`)"), "{}", stop.error);
        let thinking = parsed(
            json!({"choices": [{"message": {"content": " ", "reasoning_content": "pick()"}}]}),
        );
        assert!(thinking.unusable().is_none());
        assert_eq!(thinking.answer(), ("pick()", true));
        let plain = parsed(json!({"choices": [{"message": {"content": "pick()"}}]}));
        assert_eq!(plain.answer(), ("pick()", false));
    }

    #[test]
    fn endpoints_are_normalised() {
        assert_eq!(
            normalise_endpoint("http://127.0.0.1:8000/v1/").unwrap(),
            "http://127.0.0.1:8000/v1"
        );
        assert_eq!(
            normalise_endpoint("http://h/v1/chat/completions").unwrap(),
            "http://h/v1"
        );
        assert!(normalise_endpoint("127.0.0.1:8000").is_err());
        assert!(normalise_endpoint("http://").is_err());
    }

    #[test]
    fn reads_completions() {
        let v = json!({
            "choices": [{"message": {"role": "assistant", "content": "hi"}, "finish_reason": "stop"}],
            "usage": {"prompt_tokens": 10, "completion_tokens": 2}
        });
        let c = parse_completion(&v).unwrap();
        assert_eq!(c.content, "hi");
        assert_eq!(c.finish_reason.as_deref(), Some("stop"));
        assert_eq!(c.usage.unwrap().total, 12);
        assert!(parse_completion(&json!({"id": 1})).is_err());
        let c = parse_completion(&json!({"choices": [{"text": "pick()"}]})).unwrap();
        assert_eq!(c.content, "pick()");
        let c = parse_completion(
            &json!({"choices": [{"message": {"content": null, "refusal": "no"}}]}),
        )
        .unwrap();
        assert_eq!(c.refusal.as_deref(), Some("no"));
    }

    #[test]
    fn reads_streams() {
        let s = "data: {\"choices\":[{\"delta\":{\"content\":\"pi\"}}]}\n\ndata: {\"choices\":[{\"delta\":{\"content\":\"ck()\"},\"finish_reason\":\"stop\"}]}\n\ndata: [DONE]\n";
        let c = parse_sse(s).unwrap();
        assert_eq!(c.content, "pick()");
        assert!(parse_sse("data: {oops\n").is_err());
    }

    #[test]
    fn retry_after_dates() {
        let now = UNIX_EPOCH + Duration::from_secs(784_111_777); // Sun, 06 Nov 1994 08:49:37 GMT
        assert_eq!(
            http_date("Sun, 06 Nov 1994 08:49:37 GMT"),
            Some(784_111_777)
        );
        assert_eq!(
            retry_after("Sun, 06 Nov 1994 08:49:40 GMT", now),
            Some(Duration::from_secs(3))
        );
        assert_eq!(retry_after("2", now), Some(Duration::from_secs(2)));
        assert_eq!(retry_after("soon", now), None);
        assert!(has_version_segment("http://h:1/v1"));
        assert!(!has_version_segment("http://h:1"));
        assert!(!has_version_segment("http://h:1/api"));
    }

    #[test]
    fn loopback_never_goes_through_a_proxy() {
        let env = |k: &str| match k {
            "HTTP_PROXY" => Some("127.0.0.1:9".to_string()),
            "HTTPS_PROXY" => Some("http://proxy.corp:3128".to_string()),
            "NO_PROXY" => Some("internal.corp, .lan".to_string()),
            _ => None,
        };
        for e in [
            "http://127.0.0.1:8000/v1",
            "http://127.8.9.1/v1",
            "http://localhost:11434/v1",
            "http://[::1]:8000/v1",
            "https://api.internal.corp/v1",
            "http://gpu.lan:8000/v1",
        ] {
            assert_eq!(proxy_for(e, &env), None, "{e}");
        }
        assert_eq!(
            proxy_for("http://gpu.example:8000/v1", &env),
            Some(("http://127.0.0.1:9".to_string(), "HTTP_PROXY"))
        );
        assert_eq!(
            proxy_for("https://api.example.com/v1", &env),
            Some(("http://proxy.corp:3128".to_string(), "HTTPS_PROXY"))
        );
        let all = |k: &str| (k == "all_proxy").then(|| "socks5://p:1080".to_string());
        assert_eq!(
            proxy_for("https://api.example.com/v1", &all),
            Some(("socks5://p:1080".to_string(), "all_proxy"))
        );
        assert_eq!(host_of("https://u:p@Example.COM:443/v1"), "example.com");
    }

    /// The chain reqwest builds: its error, hyper's, an `io::Error` that
    /// wraps rustls's without making it a source.
    #[derive(Debug)]
    struct Outer(std::io::Error);

    impl std::fmt::Display for Outer {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("error sending request for url (https://certificate.example/v1)")
        }
    }

    impl std::error::Error for Outer {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.0)
        }
    }

    #[derive(Debug)]
    struct CaUsedAsEndEntity;

    impl std::fmt::Display for CaUsedAsEndEntity {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("CaUsedAsEndEntity")
        }
    }

    impl std::error::Error for CaUsedAsEndEntity {}

    fn tls(e: rustls::Error) -> Option<String> {
        // As hyper-util hands it on: an `io::Error` inside another.
        let io = std::io::Error::new(std::io::ErrorKind::InvalidData, e);
        let io = std::io::Error::other(io);
        tls_failure(&Outer(io), "api.example.com")
    }

    #[test]
    fn tls_failures_in_words() {
        use rustls::CertificateError as C;
        let ca = tls(rustls::Error::InvalidCertificate(C::Other(
            rustls::OtherError(std::sync::Arc::new(CaUsedAsEndEntity)),
        )))
        .unwrap();
        assert!(
            ca.starts_with("TLS handshake with api.example.com failed: the server presents a certificate authority's certificate"),
            "{ca}"
        );
        assert!(
            ca.ends_with("set SSL_CERT_FILE to a PEM file with its certificate"),
            "{ca}"
        );
        assert!(!ca.contains("OtherError"), "{ca}");
        let unknown = tls(rustls::Error::InvalidCertificate(C::UnknownIssuer)).unwrap();
        assert!(
            unknown.contains("not signed by a certificate authority this machine trusts"),
            "{unknown}"
        );
        assert!(unknown.contains("SSL_CERT_FILE"));
        let name = tls(rustls::Error::InvalidCertificate(C::NotValidForName)).unwrap();
        assert!(name.contains("is not for `api.example.com`"), "{name}");
        let expired = tls(rustls::Error::InvalidCertificate(C::Expired)).unwrap();
        assert!(expired.contains("has expired"), "{expired}");
        let plain = tls(rustls::Error::InvalidMessage(
            rustls::InvalidMessage::InvalidContentType,
        ))
        .unwrap();
        assert!(plain.contains("use an `http://` endpoint"), "{plain}");
        let alert = tls(rustls::Error::AlertReceived(
            rustls::AlertDescription::HandshakeFailure,
        ))
        .unwrap();
        assert!(alert.contains("(handshake failure)"), "{alert}");
        // Not TLS: a refused connection; the URL's words do not count.
        let refused = std::io::Error::new(std::io::ErrorKind::ConnectionRefused, "refused");
        assert_eq!(tls_failure(&Outer(refused), "certificate.example"), None);
        // TLS errors are not retried.
        let e = ChatError::NoRetry {
            attempts: 1,
            message: unknown,
        };
        assert!(e.to_string().ends_with("(not retried)"));
    }

    #[test]
    fn error_bodies_in_words() {
        assert_eq!(
            error_message(r#"{"error": {"message": "model `x` not found"}}"#),
            "model `x` not found"
        );
        assert_eq!(error_message(""), "(empty body)");
        assert_eq!(excerpt(&"a".repeat(400)).chars().count(), EXCERPT + 1);
    }
}
