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
//!   [`python`]); a new format gets its own module beside [`longvil`].
//!
//! Importers are picked by content, not by file name (see
//! [`looks_like_longvil`]).
//!
//! [`ast::File`]: crate::syntax::ast::File

pub mod demo2code;
pub mod gpt4v;
pub mod json;
pub mod longvil;
pub(crate) mod noise;
pub mod prediction;
pub mod python;
pub mod video2demo;

pub use json::{JsonKind, JsonOptions, JsonParsed, JsonString, JsonValue};
pub use longvil::{import_longvil, looks_like_longvil};
pub use prediction::{
    import_prediction, import_prediction_with_task, looks_like_prediction, task_context,
    TaskContext,
};

/// Which importer reads a file of model output, told by its name and
/// content; `None` for files that are not an input format (prompts, agent
/// logs, keyframe lists, scores).
pub fn detect(path_name: &str, text: &str) -> Option<crate::InputFormat> {
    use crate::InputFormat;
    if path_name.ends_with(".grasp") {
        return Some(InputFormat::Grasp);
    }
    if path_name.ends_with(".json") {
        let known = prediction::looks_like_prediction(text)
            || gpt4v::looks_like_gpt4v(text)
            || video2demo::looks_like_video2demo(text)
            || longvil::looks_like_longvil(text);
        return known.then_some(InputFormat::LongVil);
    }
    // Demo2Code writes traces as text, and its prompts (YAML) carry example
    // traces; GPT-4V's prompt examples are fenced JSON inside prose.
    if path_name.ends_with(".txt") || path_name.ends_with(".yaml") {
        if demo2code::looks_like_demo2code(text) {
            return Some(InputFormat::Demo2Code);
        }
        if gpt4v::looks_like_gpt4v(text) {
            return Some(InputFormat::Gpt4v);
        }
    }
    None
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
