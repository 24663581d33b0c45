//! The stdlib's text: its modules, each with the path a file `use`s.
//!
//! Declared here, with the parser, so that `grasp-compiler`'s build script
//! parses exactly these texts into the trees the front end loads at run
//! time (`grasp_compiler::driver`); a module's index here is its file id in
//! every session.

/// `(path, text)` of each stdlib module, in file-id order.
pub const STDLIB: &[(&str, &str)] = &[
    (
        "std::tabletop",
        include_str!("../../../stdlib/tabletop.grasp"),
    ),
    (
        "std::video2demo",
        include_str!("../../../stdlib/video2demo.grasp"),
    ),
    (
        "std::longvil",
        include_str!("../../../stdlib/longvil.grasp"),
    ),
];
