//! What the runtime's integration tests share: grasp source compiled for
//! the executor and the simulator, and the bundled examples. Each test
//! binary includes it (`mod common;`) and uses a part of it.
#![allow(dead_code)]

use grasp_compiler::ir::Program;
use grasp_compiler::{InputFormat, Session};
use grasp_verify::Compile;
use std::path::{Path, PathBuf};

/// Compile grasp source; the program must parse and check without errors
/// (the verifier's findings are allowed: the failing programs of these
/// tests are wrong on purpose, and the executor and the simulator are
/// judged on their own).
pub fn compile(name: &str, src: &str) -> (Session, Program) {
    let mut s = Session::new();
    let f = s.add_file(name, src);
    let out = s.compile(f, InputFormat::Grasp);
    let front: Vec<_> = out
        .diagnostics
        .iter()
        .filter(|d| d.is_error() && d.code.stage().is_front_end())
        .collect();
    assert!(front.is_empty(), "{name} does not compile: {front:#?}");
    (s, out.program)
}

/// The project's `examples/`.
pub fn examples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples")
}

/// A bundled example, compiled.
pub fn example(name: &str) -> (Session, Program) {
    let text = std::fs::read_to_string(examples_dir().join(name)).unwrap();
    compile(name, &text)
}
