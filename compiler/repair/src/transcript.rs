//! The run's transcript (`--transcript FILE.jsonl`): one JSON object per
//! line, appended and flushed as each round ends, so an interrupted run
//! still leaves its audit trail. Lines have an `event`: `round` (the
//! request's messages, the reply text, what was read from it, the
//! diagnostics after the round, tokens, time) or `summary` (the outcome
//! and the totals).
//!
//! INVARIANT: the API key never reaches the file. Requests are recorded
//! from the body grasp builds (the key travels only in a header), and every
//! line passes through [`Redactor`] in case a server echoes the key back.
//! Redaction is for logs only (this file, stderr, error bodies): the reply
//! is parsed and the task written exactly as they are.

use serde_json::Value;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Replaces the API key (and the values of credential headers), wherever
/// they appear, by `[redacted]`; a secret shorter than [`MIN_SECRET`]
/// characters is not redacted at all.
#[derive(Debug, Clone, Default)]
pub struct Redactor {
    secrets: Vec<String>,
}

/// What a secret is replaced with.
pub const REDACTED: &str = "[redacted]";

/// Keys shorter than this are not looked for: a key such as `pick` or
/// `green` would redact ordinary words, and is no real secret anyway.
pub const MIN_SECRET: usize = 8;

impl Redactor {
    /// A redactor of `secret` (an API key), if any.
    pub fn new(secret: Option<&str>) -> Redactor {
        let mut r = Redactor::default();
        if let Some(s) = secret {
            r.add(s);
        }
        r
    }

    /// Redact `secret` too (a credential header's value; with a scheme
    /// such as `Bearer x`, also the part after it).
    pub fn add(&mut self, secret: &str) {
        let s = secret.trim();
        let mut parts = vec![s];
        if let Some((_, rest)) = s.split_once(' ') {
            parts.push(rest.trim());
        }
        for p in parts {
            if p.chars().count() >= MIN_SECRET && !self.secrets.iter().any(|x| x == p) {
                self.secrets.push(p.to_string());
            }
        }
        // The longest first, so a secret inside another goes with it.
        self.secrets.sort_by_key(|x| std::cmp::Reverse(x.len()));
    }

    /// `text` with every secret replaced by [`REDACTED`].
    pub fn redact(&self, text: &str) -> String {
        let mut out = text.to_string();
        for s in &self.secrets {
            if out.contains(s.as_str()) {
                out = out.replace(s.as_str(), REDACTED);
            }
        }
        out
    }

    /// Redact every string in a JSON value.
    pub fn redact_value(&self, v: &Value) -> Value {
        if self.secrets.is_empty() {
            return v.clone();
        }
        match v {
            Value::String(s) => Value::String(self.redact(s)),
            Value::Array(a) => Value::Array(a.iter().map(|x| self.redact_value(x)).collect()),
            Value::Object(m) => Value::Object(
                m.iter()
                    .map(|(k, x)| (self.redact(k), self.redact_value(x)))
                    .collect(),
            ),
            other => other.clone(),
        }
    }
}

/// An open transcript, or none.
pub struct Transcript {
    file: Option<(PathBuf, std::fs::File)>,
    redactor: Redactor,
}

impl Transcript {
    /// Open `path` for appending (created when missing).
    pub fn open(path: Option<&Path>, redactor: Redactor) -> Result<Transcript, String> {
        let file = match path {
            None => None,
            Some(p) => {
                let f = std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(p)
                    .map_err(|e| format!("cannot open the transcript `{}`: {e}", p.display()))?;
                Some((p.to_path_buf(), f))
            }
        };
        Ok(Transcript { file, redactor })
    }

    /// Append one line; an error is returned in words (the run goes on:
    /// the caller reports it once).
    pub fn append(&mut self, line: &Value) -> Result<(), String> {
        let Some((path, f)) = &mut self.file else {
            return Ok(());
        };
        let text = serde_json::to_string(&self.redactor.redact_value(line))
            .map_err(|e| format!("cannot encode a transcript line: {e}"))?;
        writeln!(f, "{text}")
            .and_then(|()| f.flush())
            .map_err(|e| format!("cannot write the transcript `{}`: {e}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn redacts_everywhere() {
        let r = Redactor::new(Some("sk-secret"));
        assert_eq!(r.redact("Bearer sk-secret!"), "Bearer [redacted]!");
        let v = serde_json::json!({"a": ["x sk-secret"], "sk-secret": 1});
        let s = r.redact_value(&v).to_string();
        assert!(!s.contains("sk-secret"), "{s}");
        assert_eq!(Redactor::new(Some("pick")).redact("pick()"), "pick()");
        assert_eq!(Redactor::new(Some("1234567")).redact("1234567"), "1234567");
        assert_eq!(Redactor::new(Some("12345678")).redact("12345678"), REDACTED);
        let mut r = Redactor::new(Some("sk-secret"));
        r.add("Bearer hdr-token-123");
        assert_eq!(
            r.redact("sk-secret hdr-token-123 Bearer hdr-token-123"),
            "[redacted] [redacted] [redacted]"
        );
    }
}
