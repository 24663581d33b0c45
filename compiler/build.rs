//! Parses the stdlib at build time, so that a process loads its syntax trees
//! instead of parsing 15 KB of grasp at every start (the larger part of a
//! small file's front end).
//!
//! For each module of `grasp_syntax::stdlib::STDLIB` (file id = its index),
//! `$OUT_DIR/stdlib-N.tree` holds its tree (postcard; not its comments,
//! which no pass reads of a stdlib module), or
//! nothing when the parse has diagnostics: the front end then parses the
//! text at run time and reports them, as it always did. `$OUT_DIR/
//! stdlib_trees.rs` lists the files for `include_bytes!`.

use grasp_syntax::source::FileId;
use grasp_syntax::stdlib::STDLIB;
use std::error::Error;
use std::fmt::Write as _;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn Error>> {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").ok_or("cargo sets OUT_DIR")?);
    let mut list = String::from(
        "/// The stdlib's trees from the build script (`compiler/build.rs`), by file id.\n\
         const STDLIB_TREES: &[&[u8]] = &[\n",
    );
    for (i, (_, text)) in STDLIB.iter().enumerate() {
        let parsed = grasp_syntax::parse(FileId(u32::try_from(i)?), text);
        let bytes = if parsed.diagnostics.is_empty() {
            postcard::to_allocvec(&parsed.file)?
        } else {
            Vec::new()
        };
        let name = format!("stdlib-{i}.tree");
        std::fs::write(out.join(&name), bytes)?;
        writeln!(
            list,
            "    include_bytes!(concat!(env!(\"OUT_DIR\"), \"/{name}\")),"
        )?;
    }
    list.push_str("];\n");
    std::fs::write(out.join("stdlib_trees.rs"), list)?;
    // The texts and the parser are those of the build-dependency
    // `grasp-syntax`: cargo reruns this script when it changes.
    println!("cargo:rerun-if-changed=build.rs");
    Ok(())
}
