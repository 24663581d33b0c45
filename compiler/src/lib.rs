//! The grasp compiler: source text in, typed core IR and diagnostics out.
//!
//! Pipeline: `syntax` (pest → AST; the crate `grasp-syntax`) or `import` (external formats → AST),
//! `resolve` (declarations in scope), `types` (checking and lowering),
//! `ir` (the checked program). `driver` ties them together. This crate does
//! no IO: the command line (`grasp`) reads files and prints.
//!
//! It is the front end only, and does not link z3: the verifier is the
//! `grasp-verify` crate (`compiler/verify`), whose `Compile` runs this
//! front end and then the proofs.

#![warn(missing_docs)]

pub mod driver;
pub mod fmt;
pub mod import;
pub mod ir;
pub mod resolve;
pub mod types;

// The first stage is its own crate (`compiler/syntax`), so that the build
// script can parse the stdlib; its modules keep their paths here.
pub use grasp_syntax as syntax;
pub use grasp_syntax::{codes, diagnostic, source};

pub use driver::{InputFormat, Output, RunRefusal, Session};
