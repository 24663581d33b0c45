//! The verifier: properties of a checked program as solver queries, and
//! [`Compile`], the front end followed by verification.
//!
//! `term` is the typed term language, `solver` the only code that talks to
//! z3 (through `libz3`), `fast` the verdicts decided without it (each one the solver's
//! verdict). `plan` proves a plan and its code for every configuration of
//! the scene, `demo` checks demonstrations (E06), `spec` compares a plan
//! with a demonstration (E07). Every property is a query whose assertions
//! are unsatisfiable exactly when the property holds.
//!
//! This is the only crate of the workspace that uses z3, and it does not
//! link it: [`libz3`] opens the library at the first query. The front end
//! (`grasp-compiler`: syntax, importers, types, IR, formatting) and the
//! runtime do not depend on this crate.

#![warn(missing_docs)]

pub mod compile;
pub mod demo;
pub mod fast;
// The one module with `unsafe`: calls into z3's C API (Cargo.toml).
#[allow(unsafe_code)]
pub mod libz3;
pub mod plan;
pub mod solver;
pub mod spec;
pub mod term;

pub use compile::{Compile, CompileOptions};
