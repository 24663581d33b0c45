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

/// Whether an item of `std::tabletop` is one of the skills that
/// `std::longvil` shares without the rest of the module: a state predicate,
/// a plan action, a primitive or an axiom (`std::longvil` is a world of its
/// own kinds, relations and robot). The build script writes these items of
/// each module as a tree of their own, so that a LongVIL file loads only
/// them.
pub fn is_skill(item: &crate::ast::Item) -> bool {
    use crate::ast::Item;
    matches!(
        item,
        Item::Predicate(_) | Item::Action(_) | Item::Primitive(_) | Item::Axiom(_)
    )
}
