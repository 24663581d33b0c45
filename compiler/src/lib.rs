//! The grasp compiler: source text in, typed core IR and diagnostics out.
//!
//! This crate does no IO. The command line (`grasp`) reads files and prints;
//! everything here takes text and returns data.

pub mod codes;
pub mod diagnostic;
pub mod source;
pub mod syntax;
