//! What the importers find, as data, and the one place each finding is
//! worded: one enum per reader (the JSON parser, the shape every JSON
//! importer checks, the Python reader, each format), each variant mapping
//! to its [`Code`](crate::codes::Code) exhaustively. An importer decides
//! what it found and pushes `finding.diagnostic()`; it words nothing.
pub(crate) mod demo2code;
pub(crate) mod gpt4v;
pub(crate) mod json;
pub(crate) mod longvil;
pub(crate) mod noise;
pub(crate) mod prediction;
pub(crate) mod python;
pub(crate) mod shape;
pub(crate) mod video2demo;
