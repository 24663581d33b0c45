//! Importers: external task formats → the same [`ast::File`] the grasp
//! parser produces, so every later pass (names, types, the verifier, the
//! formatter) works on imported tasks unchanged.
//!
//! Invariants every importer keeps:
//! - spans point into the *external* file (a JSON task file, say), at the
//!   exact bytes a value came from — inside a JSON string too, through
//!   [`json::JsonString::source_span`] — so diagnostics underline what the
//!   user wrote;
//! - imported code is parsed, never executed ([`python`] reads a Python
//!   subset and rejects the rest);
//! - an importer never panics and keeps going after a problem: it reports a
//!   diagnostic with the span of the offending value and imports what can be
//!   imported;
//! - nothing is shared between importers but the readers here ([`json`],
//!   [`python`]); a new format gets its own module beside [`longvil`];
//! - an importer words nothing: what it finds is a variant of its reader's
//!   enum in `findings/`, worded there (one file per reader).
//!
//! Importers are picked by content, not by file name (see
//! [`looks_like_longvil`]).
//!
//! [`ast::File`]: crate::syntax::ast::File

mod code;
pub mod demo2code;
mod findings;
pub mod gpt4v;
pub mod json;
pub mod longvil;
pub(crate) mod noise;
pub mod prediction;
mod pyline;
pub mod python;
mod text;
pub mod video2demo;

pub use json::{JsonKind, JsonOptions, JsonParsed, JsonString, JsonValue};
pub use longvil::{import_longvil, looks_like_longvil};
pub use prediction::{
    import_prediction, import_prediction_with_task, looks_like_prediction, task_context,
    TaskContext,
};

/// The one door: which importer reads a file, from its name and text — what
/// `check`, `fmt`, `import`, `run`, `eval`, `repair` and `bench` all use
/// when `--from` is not given. `.grasp` is grasp; `.json` is read by the
/// JSON importer, which tells a LongVIL task, a prediction, a GPT-4V plan
/// and a Video2Demo trace apart by shape (any other JSON gets its
/// diagnostics); `.txt`, `.yaml` and `.yml` are a Demo2Code trace or a
/// GPT-4V plan (fenced JSON inside prose) when they look like one. `None`:
/// neither the name nor the text tells.
pub fn sniff(path_name: &str, text: &str) -> Option<crate::InputFormat> {
    use crate::InputFormat;
    let ext = path_name
        .rsplit_once('.')
        .map(|(_, e)| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("grasp") => Some(InputFormat::Grasp),
        Some("json") => Some(InputFormat::LongVil),
        // Demo2Code writes traces as text, and its prompts (YAML) carry
        // example traces; GPT-4V's prompt examples are fenced JSON in prose.
        Some("txt" | "yaml" | "yml") => {
            if demo2code::looks_like_demo2code(text) {
                Some(InputFormat::Demo2Code)
            } else if gpt4v::looks_like_gpt4v(text) {
                Some(InputFormat::Gpt4v)
            } else {
                None
            }
        }
        _ => None,
    }
}

/// Whether a file found in a directory is an input at all: [`sniff`], and
/// for JSON a shape some importer knows — `None` for the prompts, agent
/// logs, keyframe lists and scores that sit beside inputs (what the corpus
/// test and `grasp bench` walk past). A file it accepts is read exactly as
/// [`sniff`] reads it.
pub fn detect(path_name: &str, text: &str) -> Option<crate::InputFormat> {
    let format = sniff(path_name, text)?;
    let json_known = || {
        prediction::looks_like_prediction(text)
            || gpt4v::looks_like_gpt4v(text)
            || video2demo::looks_like_video2demo(text)
            || longvil::looks_like_longvil(text)
    };
    (format != crate::InputFormat::LongVil || json_known()).then_some(format)
}

/// The name of the importer `Session::parse` uses for this text, for
/// summaries ("longvil task", "prediction", "gpt4v", "video2demo",
/// "demo2code", "grasp").
pub fn format_name(format: crate::InputFormat, text: &str) -> &'static str {
    use crate::InputFormat;
    match format {
        InputFormat::Grasp => "grasp",
        InputFormat::Demo2Code => "demo2code",
        InputFormat::Video2Demo => "video2demo",
        InputFormat::Gpt4v => "gpt4v",
        InputFormat::LongVil if prediction::looks_like_prediction(text) => "longvil prediction",
        InputFormat::LongVil if gpt4v::looks_like_gpt4v(text) => "gpt4v",
        InputFormat::LongVil if video2demo::looks_like_video2demo(text) => "video2demo",
        InputFormat::LongVil => "longvil task",
    }
}
