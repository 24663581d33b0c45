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
pub mod prediction;
pub mod python;
pub mod video2demo;

pub use json::{JsonKind, JsonOptions, JsonParsed, JsonString, JsonValue};
pub use longvil::{import_longvil, looks_like_longvil};
pub use prediction::{
    import_prediction, import_prediction_with_task, looks_like_prediction, task_context,
    TaskContext,
};
