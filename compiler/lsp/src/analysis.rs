//! One document compiled as `grasp check` compiles the file: the same
//! session layout (the stdlib, then a prediction's task, then the file),
//! the same importers, the same options, so the editor shows exactly the
//! findings and spans of `grasp check --format json`.
//!
//! Also where the server's files outside the editor live: the stdlib
//! modules (so "go to definition" can open them) and one page per code
//! (what a diagnostic's code links to: `grasp explain CODE`).

use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::Diagnostic;
use grasp_compiler::import::prediction::looks_like_prediction;
use grasp_compiler::resolve::STDLIB;
use grasp_compiler::source::{FileId, Span};
use grasp_compiler::{InputFormat, Output, Session};
use grasp_verify::{Compile, CompileOptions};
use lsp_types::Url;
use std::path::{Path, PathBuf};

/// Documents larger than this are refused with a message: nothing real is
/// that large (the 18-step example is 1.5 KiB), and a client that sends
/// one should not freeze the server.
pub const MAX_DOCUMENT: usize = 4 << 20;

/// What a document is, from its name (and, for `.json`/`.txt`, its
/// content), as `grasp check` decides it.
pub fn format_of(uri: &Url, language_id: Option<&str>, text: &str) -> Option<InputFormat> {
    let path = uri.path();
    if language_id == Some("grasp") || path.ends_with(".grasp") {
        return Some(InputFormat::Grasp);
    }
    // JSON that is none of the formats grasp reads (a `package.json`) gets
    // no diagnostics: the editor attaches the server to every JSON file.
    grasp_compiler::import::detect(path, text)
}

/// The name a file has in diagnostics: its path, as `grasp check PATH`
/// names it.
pub fn display_name(uri: &Url) -> String {
    match uri.to_file_path() {
        Ok(p) => p.display().to_string(),
        Err(()) => uri.to_string(),
    }
}

/// A compiled document.
pub struct Analysis {
    /// The session it was compiled in: the stdlib, a prediction's task, then
    /// the document.
    pub session: Session,
    /// The document's file in `session`.
    pub file: FileId,
    /// A prediction's task file, with its URI.
    pub task: Option<(FileId, Url)>,
    /// What the compiler gave: the syntax tree, the program and the findings.
    pub output: Output,
    /// Whether the verifier ran (false: names and types only).
    pub verified: bool,
}

impl Analysis {
    /// The URI of a file of the session: the document, its task, or a
    /// stdlib module.
    pub fn uri_of(&self, file: FileId, doc: &Url) -> Option<Url> {
        if file == self.file {
            return Some(doc.clone());
        }
        if let Some((t, u)) = &self.task {
            if *t == file {
                return Some(u.clone());
            }
        }
        stdlib_uri(file)
    }

    /// The findings, sorted by position (some may lie in the task or the
    /// stdlib).
    pub fn diagnostics(&self) -> &[Diagnostic] {
        &self.output.diagnostics
    }
}

/// Compile a document. `task`: a prediction's task file (URI and text).
/// Never panics: a panic in the compiler (a bug) becomes one diagnostic.
pub fn analyse(
    uri: &Url,
    text: &str,
    format: InputFormat,
    task: Option<(Url, String)>,
    verify: bool,
) -> Analysis {
    let mut session = Session::new();
    let is_prediction = format == InputFormat::LongVil && looks_like_prediction(text);
    let task = match task {
        Some((u, t)) if is_prediction => Some((session.add_file(display_name(&u), t), u)),
        _ => None,
    };
    let file = session.add_file(display_name(uri), text);
    let opts = CompileOptions {
        verify,
        ..CompileOptions::default()
    };
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let parsed = session.import(file, format, task.as_ref().map(|(t, _)| *t));
        session.compile_parsed(parsed, opts)
    }));
    let output = match run {
        Ok(o) => o,
        Err(_) => {
            let empty = Session::new().check_parsed(grasp_compiler::syntax::Parsed {
                file: Default::default(),
                comments: Vec::new(),
                diagnostics: Vec::new(),
            });
            Output {
                diagnostics: vec![Diagnostic::new(
                    Code::Syntax,
                    Span::point(file, 0),
                    "internal error in grasp while checking this file (a bug; please report it with the file)",
                )],
                ..empty
            }
        }
    };
    Analysis {
        session,
        file,
        task,
        output,
        verified: verify,
    }
}

/// Where a prediction's task file is: `NAME.task.json` or `task.json`
/// beside it, else LongVIL's layout (`output/data/D/.../X_clean/MODEL/
/// Result.json` belongs to `data/D/.../X.json`).
pub fn find_task(prediction: &Path) -> Option<PathBuf> {
    let dir = prediction.parent()?;
    let stem = prediction.file_stem()?.to_str()?;
    for c in [dir.join(format!("{stem}.task.json")), dir.join("task.json")] {
        if c.is_file() && c != prediction {
            return Some(c);
        }
    }
    let clean = prediction.ancestors().find(|a| {
        a.file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.ends_with("_clean"))
    })?;
    let name = clean.file_name()?.to_str()?.strip_suffix("_clean")?;
    let parent = clean.parent()?;
    // Swap the `output/data` pair nearest the file for `data`.
    let parts: Vec<&std::ffi::OsStr> = parent.iter().collect();
    let at = (1..parts.len()).rev().find(|&i| {
        parts.get(i - 1).is_some_and(|p| *p == "output")
            && parts.get(i).is_some_and(|p| *p == "data")
    })?;
    let mut task = PathBuf::new();
    for (i, p) in parts.iter().enumerate() {
        if i + 1 != at {
            task.push(p);
        }
    }
    let task = task.join(format!("{name}.json"));
    task.is_file().then_some(task)
}

/// The directory of the server's own files (stdlib copies, explanations).
fn own_dir() -> PathBuf {
    let user = std::env::var("USER").unwrap_or_else(|_| "user".into());
    std::env::temp_dir().join(format!("grasp-lsp-{user}-{}", env!("CARGO_PKG_VERSION")))
}

/// The file a stdlib module is shown from: the checkout's `stdlib/` when it
/// holds the text this binary embeds, else a copy the server writes.
fn stdlib_path(index: usize) -> Option<PathBuf> {
    let (path, text) = STDLIB.get(index)?;
    let name = format!("{}.grasp", path.rsplit("::").next().unwrap_or(path));
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../stdlib")
        .join(&name);
    if std::fs::read_to_string(&repo).is_ok_and(|t| t == *text) {
        return repo.canonicalize().ok();
    }
    let copy = own_dir().join("stdlib").join(&name);
    if !std::fs::read_to_string(&copy).is_ok_and(|t| t == *text) {
        std::fs::create_dir_all(copy.parent()?).ok()?;
        std::fs::write(&copy, text).ok()?;
    }
    Some(copy)
}

fn stdlib_uris() -> &'static [Option<Url>] {
    static URIS: std::sync::OnceLock<Vec<Option<Url>>> = std::sync::OnceLock::new();
    URIS.get_or_init(|| {
        (0..STDLIB.len())
            .map(|i| stdlib_path(i).and_then(|p| Url::from_file_path(p).ok()))
            .collect()
    })
}

/// The URI of a stdlib module's file (the stdlib files come first in every
/// session).
pub fn stdlib_uri(file: FileId) -> Option<Url> {
    stdlib_uris().get(file.0 as usize).cloned().flatten()
}

/// Whether a URI is one of the stdlib files the server points to (they are
/// declarations, not a task: no diagnostics).
pub fn is_stdlib(uri: &Url) -> bool {
    stdlib_uris().iter().flatten().any(|u| u == uri)
}

/// A page with the long explanation of a code (`grasp explain CODE`), for
/// a diagnostic's code link.
pub fn explain_uri(code: Code) -> Option<Url> {
    static DIR: std::sync::OnceLock<Option<PathBuf>> = std::sync::OnceLock::new();
    let dir = DIR
        .get_or_init(|| {
            let dir = own_dir().join("explain");
            std::fs::create_dir_all(&dir).ok()?;
            for c in Code::ALL {
                let page = format!(
                    "# {} ({}): {}\n\n{}\n\n(`grasp explain {}`)\n",
                    c.as_str(),
                    c.severity().as_str(),
                    c.title(),
                    c.explanation(),
                    c.as_str()
                );
                std::fs::write(dir.join(format!("{}.md", c.as_str())), page).ok()?;
            }
            Some(dir)
        })
        .as_ref()?;
    Url::from_file_path(dir.join(format!("{}.md", code.as_str()))).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn longvil_layout_finds_the_task() {
        let root = std::env::temp_dir().join(format!("grasp-lsp-task-{}", std::process::id()));
        let pred = root.join("output/data/ex/ex/ex_clean/gpt-4o/Result.json");
        let task = root.join("data/ex/ex/ex.json");
        let made = pred
            .parent()
            .zip(task.parent())
            .map(|(a, b)| std::fs::create_dir_all(a).and(std::fs::create_dir_all(b)));
        assert!(matches!(made, Some(Ok(()))));
        assert!(std::fs::write(&pred, "{}").is_ok() && std::fs::write(&task, "{}").is_ok());
        assert_eq!(find_task(&pred), Some(task.clone()));
        let beside = root.join("output/data/ex/ex/ex_clean/gpt-4o/Result.task.json");
        assert!(std::fs::write(&beside, "{}").is_ok());
        assert_eq!(find_task(&pred), Some(beside));
        let _ = std::fs::remove_dir_all(&root);
    }
}
