//! The grasp compiler: source text in, typed core IR and diagnostics out.
//!
//! Pipeline: `syntax` (pest → AST) or `import` (external formats → AST),
//! `resolve` (declarations in scope), `types` (checking and lowering),
//! `ir` (the checked program). `driver` ties them together. This crate does
//! no IO: the command line (`grasp`) reads files and prints.
//!
//! It is the front end only, and does not link z3: the verifier is the
//! `grasp-verify` crate (`compiler/verify`), whose `Compile` runs this
//! front end and then the proofs.

pub mod codes;
pub mod diagnostic;
pub mod driver;
pub mod fmt;
pub mod import;
pub mod ir;
pub mod resolve;
pub mod source;
pub mod syntax;
pub mod types;

pub use driver::{InputFormat, Output, Session};
