//! The build script of the `grasp` binary: on Linux it is linked as a
//! position-dependent executable (`-no-pie`).
//!
//! A position-independent `grasp` carries about 12 000 relative relocations
//! (the tables of the command line, the stdlib, the codes' explanations and
//! the dependencies' vtables). The dynamic loader applies them at every
//! start, which copies about 50 pages of the binary into the process (a
//! `grasp check TASK` process spends most of its time starting). Linked at
//! a fixed address, the binary has almost nothing left to relocate: about
//! 55 fewer page faults and 0.16 M fewer instructions per process (README,
//! Performance). The cost is that the binary's own code and data are not
//! at a random address; its libraries, heap and stack still are, and
//! grasp's code is safe Rust but for the z3 bindings.
//!
//! Only the binary: the test binaries and the Python extension keep the
//! platform's default.

fn main() {
    println!("cargo:rerun-if-changed=src/build.rs");
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-link-arg-bin=grasp=-no-pie");
    }
}
