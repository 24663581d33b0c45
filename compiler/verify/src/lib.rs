//! The verifier: properties of a checked program as solver queries, and
//! [`Compile`], the front end followed by verification.
//!
//! `term` is the typed term language, `solver` the only code that talks to
//! z3, `fast` the verdicts decided without it (each one the solver's
//! verdict). `plan` proves a plan and its code for every configuration of
//! the scene, `demo` checks demonstrations (E06), `spec` compares a plan
//! with a demonstration (E07). Every property is a query whose assertions
//! are unsatisfiable exactly when the property holds.
//!
//! This is the only crate of the workspace that links z3: the front end
//! (`grasp-compiler`: syntax, importers, types, IR, formatting) and the
//! runtime build and test without it.

pub mod compile;
pub mod demo;
pub mod fast;
pub mod plan;
pub mod solver;
pub mod spec;
pub mod term;

pub use compile::{Compile, CompileOptions};
