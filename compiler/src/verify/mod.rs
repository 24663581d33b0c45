//! The verifier: properties of a checked program as solver queries.
//!
//! `term` is the typed term language, `solver` the only code that talks to
//! z3. Every property is a query whose assertions are unsatisfiable exactly
//! when the property holds.

pub mod demo;
pub mod plan;
pub mod solver;
pub mod term;
