//! Parses the stdlib at build time, so that a process loads its syntax trees
//! instead of parsing 15 KB of grasp at every start (the larger part of a
//! small file's front end).
//!
//! For each module of `grasp_syntax::stdlib::STDLIB` (file id = its index),
//! `$OUT_DIR/stdlib-N.tree` holds its tree (postcard; not its comments,
//! which no pass reads of a stdlib module), or
//! nothing when the parse has diagnostics: the front end then parses the
//! text at run time and reports them, as it always did; and
//! `stdlib-N.skills` the tree of its skills alone (`stdlib::is_skill`, what
//! `std::longvil` shares of `std::tabletop`), or nothing likewise.
//! `$OUT_DIR/stdlib_trees.rs` lists the files for `include_bytes!`.

use grasp_syntax::ast::File;
use grasp_syntax::source::FileId;
use grasp_syntax::stdlib::{is_skill, STDLIB};
use std::error::Error;
use std::fmt::Write as _;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn Error>> {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").ok_or("cargo sets OUT_DIR")?);
    let mut list = String::from(
        "/// The stdlib's trees from the build script (`compiler/build.rs`), by file id:\n\
         /// each module's, and its skills' alone.\n\
         const STDLIB_TREES: &[(&[u8], &[u8])] = &[\n",
    );
    for (i, (_, text)) in STDLIB.iter().enumerate() {
        let parsed = grasp_syntax::parse(FileId(u32::try_from(i)?), text);
        let (tree, skills) = if parsed.diagnostics.is_empty() {
            let skills = File {
                items: parsed
                    .file
                    .items
                    .iter()
                    .filter(|i| is_skill(i))
                    .cloned()
                    .collect(),
            };
            (
                postcard::to_allocvec(&parsed.file)?,
                postcard::to_allocvec(&skills)?,
            )
        } else {
            (Vec::new(), Vec::new())
        };
        let name = format!("stdlib-{i}.tree");
        let skills_name = format!("stdlib-{i}.skills");
        std::fs::write(out.join(&name), tree)?;
        std::fs::write(out.join(&skills_name), skills)?;
        writeln!(
            list,
            "    (include_bytes!(concat!(env!(\"OUT_DIR\"), \"/{name}\")), \
             include_bytes!(concat!(env!(\"OUT_DIR\"), \"/{skills_name}\"))),"
        )?;
    }
    list.push_str("];\n");
    std::fs::write(out.join("stdlib_trees.rs"), list)?;
    // The texts and the parser are those of the build-dependency
    // `grasp-syntax`: cargo reruns this script when it changes.
    println!("cargo:rerun-if-changed=build.rs");
    Ok(())
}
