//! The model interface of `grasp repair` and `grasp generate`: what is asked
//! of a vision-language model and how its answers are read, without the
//! verifier.
//!
//! - `client`: the OpenAI-compatible chat client (blocking, retries with
//!   backoff, structured output with a fallback, one deadline per run, the
//!   proxy chosen by grasp, TLS failures in words), request headers with
//!   credentials never logged, endpoints normalised;
//! - `prompt`: the messages, with diagnostics as quoted snippets and
//!   counterexamples in words;
//! - `reply`: replies read as models write them (schema JSON, step maps,
//!   plain code, fences, `<think>` blocks, refusals, tool calls);
//! - `task`: a LongVIL task's text, cut into steps and spliced byte-exactly;
//! - `transcript`: the JSONL log, with keys redacted;
//! - `schema`: the JSON Schemas of the structured outputs (`grasp schema`).
//!
//! The repair loop itself (check, prompt, reply, splice, check again) is the
//! command line's `src/repair`.

#![warn(missing_docs)]

pub mod client;
pub mod prompt;
pub mod reply;
pub mod schema;
pub mod task;
pub mod transcript;
