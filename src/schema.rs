//! `grasp schema KIND`: print the JSON Schema of a structured output a
//! vision-language model should be asked for (`grasp_repair::schema`).

use grasp_repair::schema::{schema, SchemaKind};
use std::process::ExitCode;

/// Which structured output.
#[derive(Clone, Copy, Debug, clap::ValueEnum, PartialEq, Eq)]
pub enum SchemaArg {
    /// A LongVIL action plan: `{"action_sequences": [...]}`.
    Plan,
    /// LongVIL robot code, one string per plan step: `{"code": [...]}`.
    Code,
    /// A whole LongVIL task file (objects, positions, plan and code).
    Task,
    /// A Video2Demo state–action sequence: `{"timesteps": [...]}`.
    Demo,
}

/// Print the schema of `kind`, pretty.
pub fn run(kind: SchemaArg) -> ExitCode {
    use std::io::Write;
    let kind = match kind {
        SchemaArg::Plan => SchemaKind::Plan,
        SchemaArg::Code => SchemaKind::Code,
        SchemaArg::Task => SchemaKind::Task,
        SchemaArg::Demo => SchemaKind::Demo,
    };
    let text = serde_json::to_string_pretty(&schema(kind)).unwrap_or_default();
    let _ = writeln!(std::io::stdout().lock(), "{text}");
    ExitCode::SUCCESS
}
