//! A small client for the OpenAI-compatible chat-completions API
//! (`POST {endpoint}/chat/completions`), which OpenAI, vLLM, llama.cpp's
//! server and Ollama all speak.
//!
//! What it does for the repair loop:
//! - bounded retries with exponential backoff on connection errors,
//!   timeouts, 429 and 5xx, and on a 200 whose body is not JSON (a body cut
//!   off in transit); `Retry-After` is honoured up to [`MAX_WAIT`];
//! - structured output through `response_format: {"type": "json_schema"}`,
//!   dropped for the rest of the run when the server rejects it (a 400 or
//!   422 that names `response_format` or `json_schema`);
//! - the API key is sent only as a bearer token. It is never part of an
//!   error, a note or a reply this module returns: every text that comes
//!   from the server passes through [`Redactor`].
//!
//! Blocking reqwest (it runs its own small runtime thread); the CLI is
//! synchronous and sends one request at a time.

use super::transcript::Redactor;
use serde_json::{json, Value};
use std::time::{Duration, Instant};

/// The longest wait between two attempts, whatever `Retry-After` says.
const MAX_WAIT: Duration = Duration::from_secs(30);

/// How much of an error body goes into a message.
const EXCERPT: usize = 300;

/// Where and how to ask.
#[derive(Debug, Clone)]
pub(crate) struct ClientConfig {
    /// The base URL, without a trailing `/` (`http://127.0.0.1:8000/v1`).
    pub endpoint: String,
    pub model: String,
    pub api_key: Option<String>,
    /// The limit of one request, connection to last byte.
    pub timeout: Duration,
    /// Attempts after the first one, for failures worth retrying.
    pub retries: u32,
    /// The first wait between attempts; it doubles each time.
    pub backoff: Duration,
    /// Ask for structured output (until the server refuses it).
    pub structured: bool,
    pub max_tokens: Option<u32>,
}

/// The token counts of one reply, from the API's `usage`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Usage {
    pub prompt: u64,
    pub completion: u64,
    pub total: u64,
}

/// A reply the server completed.
#[derive(Debug, Clone)]
pub(crate) struct Completion {
    /// The assistant message's text (empty when the server sent none).
    pub content: String,
    pub finish_reason: Option<String>,
    /// `None` when the server sent no `usage`.
    pub usage: Option<Usage>,
    /// Requests sent for this reply, retries included.
    pub attempts: u32,
    /// Whether this request asked for structured output.
    pub structured: bool,
}

/// Why no reply came.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum ChatError {
    /// Every attempt failed with a failure worth retrying; the last one is
    /// described.
    GaveUp { attempts: u32, last: String },
    /// The server refused the request (4xx other than 429): retrying the
    /// same request cannot help.
    Refused { status: u16, message: String },
    /// The client could not be built (bad endpoint URL, TLS setup).
    Setup(String),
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
            ChatError::Refused { status, message } => {
                write!(
                    f,
                    "the endpoint refused the request: HTTP {status}: {message}"
                )
            }
            ChatError::Setup(m) => f.write_str(m),
        }
    }
}

/// One failed attempt.
enum Attempt {
    /// Worth another try; `wait` is the server's `Retry-After`.
    Retry {
        what: String,
        wait: Option<Duration>,
    },
    /// The server does not accept `response_format`.
    NoStructuredOutput(String),
    Fatal(ChatError),
}

pub(crate) struct ChatClient {
    config: ClientConfig,
    http: reqwest::blocking::Client,
    redactor: Redactor,
}

impl ChatClient {
    pub(crate) fn new(config: ClientConfig, redactor: Redactor) -> Result<ChatClient, ChatError> {
        install_crypto_provider();
        let http = reqwest::blocking::Client::builder()
            .timeout(config.timeout)
            .connect_timeout(config.timeout.min(Duration::from_secs(10)))
            .user_agent(concat!("grasp/", env!("CARGO_PKG_VERSION")))
            .build()
            .map_err(|e| ChatError::Setup(format!("cannot set up the HTTP client: {e}")))?;
        Ok(ChatClient {
            config,
            http,
            redactor,
        })
    }

    pub(crate) fn url(&self) -> String {
        format!("{}/chat/completions", self.config.endpoint)
    }

    pub(crate) fn structured(&self) -> bool {
        self.config.structured
    }

    pub(crate) fn model(&self) -> &str {
        &self.config.model
    }

    /// The request body (what the transcript records, without the key).
    pub(crate) fn body(&self, messages: &[Value], schema: &Value, structured: bool) -> Value {
        let mut body = json!({
            "model": self.config.model,
            "messages": messages,
            "temperature": 0,
        });
        if let Some(map) = body.as_object_mut() {
            if let Some(n) = self.config.max_tokens {
                map.insert("max_tokens".into(), json!(n));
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

    /// Send `messages`, retrying within the budget. `note` receives one
    /// line per retry or fallback, for the user.
    pub(crate) fn complete(
        &mut self,
        messages: &[Value],
        schema: &Value,
        note: &mut dyn FnMut(String),
    ) -> Result<Completion, ChatError> {
        let url = self.url();
        let mut attempts = 0u32;
        let mut wait = self.config.backoff;
        loop {
            attempts += 1;
            let structured = self.config.structured;
            let body = self.body(messages, schema, structured);
            match self.attempt(&url, &body) {
                Ok(mut c) => {
                    c.attempts = attempts;
                    c.structured = structured;
                    return Ok(c);
                }
                Err(Attempt::NoStructuredOutput(message)) if structured => {
                    note(format!(
                        "note: the endpoint does not accept structured output ({message}); \
                         asking for JSON in the reply text instead"
                    ));
                    self.config.structured = false;
                    // The fallback is not a retry of a failure.
                    attempts -= 1;
                }
                Err(Attempt::NoStructuredOutput(message)) => {
                    return Err(ChatError::Refused {
                        status: 400,
                        message,
                    })
                }
                Err(Attempt::Fatal(e)) => return Err(e),
                Err(Attempt::Retry { what, wait: asked }) => {
                    if attempts > self.config.retries {
                        return Err(ChatError::GaveUp {
                            attempts,
                            last: what,
                        });
                    }
                    let pause = asked.map_or(wait, |a| a.max(wait)).min(MAX_WAIT);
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
        }
    }

    fn attempt(&self, url: &str, body: &Value) -> Result<Completion, Attempt> {
        let mut request = self.http.post(url).json(body);
        if let Some(key) = &self.config.api_key {
            request = request.bearer_auth(key);
        }
        let started = Instant::now();
        let response = request.send().map_err(|e| self.transport(&e, started))?;
        let status = response.status().as_u16();
        let retry_after = response
            .headers()
            .get("retry-after")
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s >= 0.0)
            .map(Duration::from_secs_f64);
        let text = response.text().map_err(|e| {
            if e.is_timeout() {
                self.transport(&e, started)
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
        let text = self.redactor.redact(&text);
        if status == 429 || status >= 500 {
            return Err(Attempt::Retry {
                what: format!(
                    "HTTP {status} from {}: {}",
                    self.config.endpoint,
                    error_message(&text)
                ),
                wait: retry_after,
            });
        }
        if (status == 400 || status == 422) && mentions_response_format(&text) {
            return Err(Attempt::NoStructuredOutput(format!(
                "HTTP {status}: {}",
                error_message(&text)
            )));
        }
        if !(200..300).contains(&status) {
            let mut message = error_message(&text);
            if status == 401 || status == 403 {
                message.push_str(if self.config.api_key.is_some() {
                    " (the key came from GRASP_API_KEY or OPENAI_API_KEY)"
                } else {
                    " (no key was sent: set GRASP_API_KEY or OPENAI_API_KEY)"
                });
            }
            return Err(Attempt::Fatal(ChatError::Refused { status, message }));
        }
        let value: Value = serde_json::from_str(&text).map_err(|e| Attempt::Retry {
            what: format!(
                "the reply body is not JSON ({e}; {} bytes: `{}`)",
                text.len(),
                excerpt(&text)
            ),
            wait: None,
        })?;
        parse_completion(&value).map_err(|what| Attempt::Retry { what, wait: None })
    }

    fn transport(&self, e: &reqwest::Error, started: Instant) -> Attempt {
        let endpoint = &self.config.endpoint;
        let what = if e.is_timeout() {
            format!(
                "no reply from {endpoint} within {:.1} s (timed out after {:.1} s)",
                self.config.timeout.as_secs_f64(),
                started.elapsed().as_secs_f64()
            )
        } else if e.is_connect() {
            let cause = root_cause(e);
            format!("cannot connect to {endpoint}: {cause}")
        } else if e.is_builder() {
            return Attempt::Fatal(ChatError::Setup(format!(
                "`{endpoint}` is not a usable endpoint URL: {}",
                root_cause(e)
            )));
        } else {
            format!("the request to {endpoint} failed: {}", root_cause(e))
        };
        Attempt::Retry {
            what: self.redactor.redact(&what),
            wait: None,
        }
    }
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

/// The assistant message, finish reason and usage of a completion.
fn parse_completion(v: &Value) -> Result<Completion, String> {
    let choice = v
        .get("choices")
        .and_then(Value::as_array)
        .and_then(|c| c.first())
        .ok_or_else(|| format!("the reply has no `choices`: `{}`", excerpt(&v.to_string())))?;
    let message = choice.get("message");
    let content = match message.and_then(|m| m.get("content")) {
        Some(Value::String(s)) => s.clone(),
        // Some servers send a list of parts.
        Some(Value::Array(parts)) => parts
            .iter()
            .filter_map(|p| p.get("text").and_then(Value::as_str))
            .collect::<Vec<_>>()
            .join(""),
        _ => String::new(),
    };
    let finish_reason = choice
        .get("finish_reason")
        .and_then(Value::as_str)
        .map(str::to_string);
    let usage = v.get("usage").and_then(|u| {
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
    });
    Ok(Completion {
        content,
        finish_reason,
        usage,
        attempts: 1,
        structured: false,
    })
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
pub(crate) fn excerpt(s: &str) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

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
    }

    #[test]
    fn error_bodies_in_words() {
        assert_eq!(
            error_message(r#"{"error": {"message": "model `x` not found"}}"#),
            "model `x` not found"
        );
        assert_eq!(error_message(""), "(empty body)");
        assert!(mentions_response_format(
            r#"{"error":"Unknown field response_format"}"#
        ));
        assert_eq!(excerpt(&"a".repeat(400)).chars().count(), EXCERPT + 1);
    }
}
