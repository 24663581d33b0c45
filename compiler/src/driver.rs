//! The compilation driver: one [`Session`] holds the source files (the
//! embedded stdlib first, then the user's) and turns a file into a checked
//! program and its diagnostics. No IO: callers hand in text.

use crate::codes::Code;
use crate::diagnostic::{did_you_mean, sort_diagnostics, Diagnostic};
use crate::ir::Program;
use crate::resolve::findings::ResolveFinding;
use crate::resolve::{EnvBuilder, Module, STDLIB};
use crate::source::{FileId, SourceMap, Span};
use crate::syntax::findings::SyntaxFinding;
use crate::syntax::stdlib::is_skill;
use crate::syntax::{self, ast, ast::Item, Parsed};
use crate::types::findings::TypeFinding;
use crate::types::{check_items, CheckOptions};
use std::sync::OnceLock;

/// How to read an input file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputFormat {
    /// grasp source.
    Grasp,
    /// A JSON file of model output: a LongVIL task or prediction, a GPT-4V
    /// task plan or a Video2Demo state–action sequence, told apart by
    /// content.
    LongVil,
    /// Video2Demo state–action sequences (JSON).
    Video2Demo,
    /// Demo2Code traces (`State N:` blocks).
    Demo2Code,
    /// GPT-4V robotics task JSON, read leniently.
    Gpt4v,
}

/// Figures of one verification, for `--bench` and the notes.
#[derive(Debug, Clone, Default)]
pub struct VerifyStats {
    /// The number of solver queries decided; 0 when only the front end ran.
    pub queries: usize,
    /// The time spent in the solver.
    pub solver_time: std::time::Duration,
}

/// The result of compiling one file.
#[derive(Debug, Clone)]
pub struct Output {
    /// The checked program; present even when there were errors (with the
    /// erroneous parts left out), so tools can show what was understood.
    pub program: Program,
    /// The syntax tree the program came from (for `fmt` of imported files).
    pub parsed: Parsed,
    /// Sorted by position; errors, warnings and advice together.
    pub diagnostics: Vec<Diagnostic>,
    /// The solver queries as SMT-LIB (name, text), when asked for.
    pub smt2: Vec<(String, String)>,
    /// Figures of the verification; zero when only the front end ran.
    pub stats: VerifyStats,
}

impl Output {
    /// Whether any diagnostic is an error.
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }

    /// Why the program may not be run (`grasp run`, Python's `run`), if it
    /// may not: errors of the front end always stop it; the verifier's
    /// only unless the caller runs it unchecked.
    pub fn run_refusal(&self, unchecked: bool) -> Option<RunRefusal> {
        let (front, verify) =
            self.diagnostics
                .iter()
                .filter(|d| d.is_error())
                .fold((0, 0), |(f, v), d| {
                    if d.code.stage().is_front_end() {
                        (f + 1, v)
                    } else {
                        (f, v + 1)
                    }
                });
        if front > 0 {
            Some(RunRefusal::FrontEnd(front))
        } else if verify > 0 && !unchecked {
            Some(RunRefusal::Verification(verify))
        } else {
            None
        }
    }
}

/// Why a compiled program is not run, with how many errors say so.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunRefusal {
    /// Errors of the front end (syntax, import, names, types): there is no
    /// whole program to run.
    FrontEnd(usize),
    /// Errors of the verifier: the program would fail; it runs only when
    /// asked to run unchecked.
    Verification(usize),
}

/// Environments built from the stdlib, by the set of modules used: `None`
/// for a set met once, whose environment was handed out as built.
type EnvCache = std::sync::Mutex<Vec<(Vec<Module>, Option<EnvBuilder>)>>;

/// The environment of the stdlib modules a file uses (the stdlib's file ids
/// are the same in every session: it is always added first). The first file
/// of a set of modules gets it as built; the second builds it again and
/// keeps a copy, which every later file gets a clone of. A process that
/// checks one file never copies it, and a batch builds it twice.
fn stdlib_env(used: &[Module]) -> EnvBuilder {
    use std::sync::Mutex;
    static CACHE: OnceLock<EnvCache> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(Vec::new()));
    let mut met = false;
    if let Ok(c) = cache.lock() {
        if let Some((_, b)) = c.iter().find(|(m, _)| m.as_slice() == used) {
            match b {
                Some(b) => return b.clone(),
                None => met = true,
            }
        }
    }
    let mut builder = EnvBuilder::new();
    // The demonstration vocabulary last: a world in scope defines some of
    // its words, and those definitions stand (`EnvBuilder::add_items`).
    let (words, worlds): (Vec<_>, Vec<_>) = stdlib().partition(|(m, _)| **m == Module::Video2Demo);
    for (module, i) in worlds.into_iter().chain(words) {
        // std::longvil is a world (kinds, relations, a robot) for
        // std::tabletop's skills: its state predicates, plan actions and
        // primitives, declared once in tabletop.grasp.
        let skills = *module == Module::Tabletop && used.contains(&Module::Longvil);
        let full = used.contains(module);
        if !full && !skills {
            continue;
        }
        if full {
            // The module's own copy of its tree: its formulas move into the
            // environment.
            let std_parsed = stdlib_parse(i);
            builder.diagnostics.extend(std_parsed.diagnostics);
            builder.add_owned_items(std_parsed.file.items, *module);
        }
        if skills {
            builder.add_owned_items(stdlib_skills(i), Module::Longvil);
        }
    }
    if let Ok(mut c) = cache.lock() {
        // Another thread may have met the set, or kept a copy, meanwhile.
        match c.iter_mut().find(|(m, _)| m.as_slice() == used) {
            None => c.push((used.to_vec(), None)),
            Some((_, kept @ None)) if met => *kept = Some(builder.clone()),
            Some(_) => {}
        }
    }
    builder
}

/// The stdlib modules, each with its index in `STDLIB` (its file id).
/// A module's tree is loaded only when a file uses it (`stdlib_parse`):
/// a process that checks files using only some modules never loads the
/// others.
fn stdlib() -> impl Iterator<Item = (&'static Module, usize)> {
    static MODULES: OnceLock<Vec<Module>> = OnceLock::new();
    MODULES
        .get_or_init(|| {
            STDLIB
                .iter()
                .map(|(path, _)| Module::from_path(path).unwrap_or(Module::User))
                .collect()
        })
        .iter()
        .enumerate()
        .map(|(i, m)| (m, i))
}

include!(concat!(env!("OUT_DIR"), "/stdlib_trees.rs"));

/// Module `i`'s tree as `compiler/build.rs` parsed it, when it parsed
/// without a diagnostic. Without its comments: the environment is built
/// from the items alone, and loading the comments cost a sixth of the
/// stdlib's load.
fn stdlib_tree(i: usize) -> Option<Parsed> {
    let bytes = STDLIB_TREES.get(i).map(|t| t.0).filter(|b| !b.is_empty())?;
    let file = postcard::from_bytes(bytes).ok()?;
    Some(Parsed {
        file,
        comments: Vec::new(),
        diagnostics: Vec::new(),
    })
}

/// The skills of stdlib module `i` (`stdlib::is_skill`: what `std::longvil`
/// shares of `std::tabletop`), the caller's own: the build script's tree of
/// them alone, else those of [`stdlib_parse`]. Loading the skills alone
/// leaves the module's kinds and relations, which a LongVIL file does not
/// use, undecoded.
fn stdlib_skills(i: usize) -> Vec<Item> {
    let bytes = STDLIB_TREES.get(i).map(|t| t.1).filter(|b| !b.is_empty());
    match bytes.and_then(|b| postcard::from_bytes::<ast::File>(b).ok()) {
        Some(file) => file.items,
        None => stdlib_parse(i)
            .file
            .items
            .into_iter()
            .filter(is_skill)
            .collect(),
    }
}

/// The parse of stdlib module `i` (its index in `STDLIB`, which is also
/// its file id), the caller's own: the tree the build script parsed, else
/// (the stdlib had diagnostics then) the text parsed now. Made once per set
/// of modules a process meets ([`stdlib_env`] keeps the environment).
fn stdlib_parse(i: usize) -> Parsed {
    match STDLIB.get(i) {
        Some((_, text)) => stdlib_tree(i).unwrap_or_else(|| syntax::parse(FileId(i as u32), text)),
        None => Parsed::default(),
    }
}

/// A set of source files compiled together.
#[derive(Debug, Clone)]
pub struct Session {
    /// The source files: the stdlib modules first (named `<std::tabletop>`, …),
    /// then those added.
    pub sources: SourceMap,
}

impl Default for Session {
    fn default() -> Self {
        Session::new()
    }
}

impl Session {
    /// A session holding only the stdlib's sources.
    pub fn new() -> Session {
        let mut sources = SourceMap::new();
        for (path, text) in STDLIB {
            sources.add(format!("<{path}>"), *text);
        }
        Session { sources }
    }

    /// Add a source file from its text, returning its id.
    pub fn add_file(&mut self, name: impl Into<String>, text: impl Into<String>) -> FileId {
        self.sources.add(name, text)
    }

    /// Add a file read as bytes. Text that is not UTF-8 is added with the
    /// bad bytes replaced, and comes back with an E0102 diagnostic at the
    /// first bad byte.
    pub fn add_bytes(
        &mut self,
        name: impl Into<String>,
        bytes: Vec<u8>,
    ) -> (FileId, Option<Diagnostic>) {
        match String::from_utf8(bytes) {
            Ok(text) => (self.add_file(name, text), None),
            Err(e) => {
                let err = e.utf8_error();
                let at = err.valid_up_to();
                let bytes = e.into_bytes();
                // `None`: the file ends inside a character.
                let len = err
                    .error_len()
                    .unwrap_or(bytes.len().saturating_sub(at))
                    .max(1);
                let bad = bytes.get(at..at + len).unwrap_or(&[]);
                let bad = bad.to_vec();
                // Every bad byte becomes one `?`, so the text keeps the
                // file's length and offsets: the span is the bad bytes.
                let text = replace_invalid_utf8(&bytes);
                let file = self.add_file(name, text);
                let finding = SyntaxFinding::InvalidUtf8 {
                    span: Span::new(file, at, at + bad.len()),
                    bad,
                    at,
                    truncated: err.error_len().is_none(),
                };
                (file, Some(finding.diagnostic()))
            }
        }
    }

    /// The one import every command uses: parse or import `file` in
    /// `format`; a LongVIL prediction (plans in English) is imported with
    /// its task file `task` when one is given (its objects and scene), else
    /// with the task bundled in it or the names it mentions.
    pub fn import(&self, file: FileId, format: InputFormat, task: Option<FileId>) -> Parsed {
        use crate::import::prediction;
        let text = self.sources.text(file);
        match task {
            Some(t)
                if format == InputFormat::LongVil && prediction::looks_like_prediction(text) =>
            {
                prediction::import_prediction_with_task(file, text, t, self.sources.text(t))
            }
            _ => self.parse(file, format),
        }
    }

    /// Parse (or import) a file without checking it.
    pub fn parse(&self, file: FileId, format: InputFormat) -> Parsed {
        let text = self.sources.text(file);
        match format {
            InputFormat::Grasp => syntax::parse(file, text),
            InputFormat::LongVil => {
                // `.json` is several formats; tell them apart by content.
                if crate::import::prediction::looks_like_prediction(text) {
                    crate::import::prediction::import_prediction(file, text, None)
                } else if crate::import::gpt4v::looks_like_gpt4v(text) {
                    crate::import::gpt4v::import_gpt4v(file, text)
                } else if crate::import::video2demo::looks_like_video2demo(text) {
                    crate::import::video2demo::import_video2demo(file, text)
                } else {
                    crate::import::longvil::import_longvil(file, text)
                }
            }
            InputFormat::Video2Demo => crate::import::video2demo::import_video2demo(file, text),
            InputFormat::Demo2Code => crate::import::demo2code::import_demo2code(file, text),
            InputFormat::Gpt4v => crate::import::gpt4v::import_gpt4v(file, text),
        }
    }

    /// Parse or import, resolve, typecheck and lower a file: the front end
    /// of `grasp check`, without the verifier (`grasp_verify::Compile`
    /// adds it).
    pub fn typecheck(&self, file: FileId, format: InputFormat) -> Output {
        self.check_parsed(self.parse(file, format))
    }

    /// Resolve, typecheck and lower an already parsed file.
    pub fn check_parsed(&self, parsed: Parsed) -> Output {
        self.check_parsed_with(parsed, false)
    }

    /// [`Session::check_parsed`]; with `strict`, predicates outside the
    /// declared vocabulary are errors in demonstrations.
    pub fn check_parsed_with(&self, parsed: Parsed, strict: bool) -> Output {
        self.check_parsed_opts(parsed, strict, false)
    }

    fn check_parsed_opts(&self, parsed: Parsed, strict: bool, check_stdlib: bool) -> Output {
        let mut diagnostics = parsed.diagnostics.clone();
        let mut used: Vec<Module> = Vec::new();
        for item in &parsed.file.items {
            let Item::Use(u) = item else { continue };
            let path = u.path_string();
            match Module::from_path(&path) {
                Some(m) if used.contains(&m) => {
                    diagnostics.push(ResolveFinding::UsedTwice { span: u.span, path }.diagnostic())
                }
                Some(m) if m.is_world() && used.iter().any(|u| u.is_world()) => diagnostics
                    .push(ResolveFinding::SecondWorld { span: u.span, path }.diagnostic()),
                Some(m) => used.push(m),
                None => {
                    let close = did_you_mean(&path, STDLIB.iter().map(|(p, _)| *p));
                    let finding = ResolveFinding::UnknownModule {
                        span: u.span,
                        path,
                        close,
                    };
                    diagnostics.push(finding.diagnostic());
                }
            }
        }
        used.sort();
        let mut builder = stdlib_env(&used);
        builder.add_items(&parsed.file.items, Module::User);
        let (env, env_diags) = builder.finish();
        diagnostics.extend(env_diags);
        let opts = CheckOptions {
            had_syntax_errors: parsed.has_errors(),
            strict,
            check_stdlib,
        };
        let (program, check_diags) = check_items(env, &parsed.file.items, opts);
        diagnostics.extend(check_diags);
        merge_repeats(&mut diagnostics);
        if !check_stdlib && !diagnostics.iter().any(Diagnostic::is_error) {
            diagnostics.extend(nothing_to_check(&parsed, &program));
        }
        sort_diagnostics(&mut diagnostics);
        Output {
            program,
            parsed,
            diagnostics,
            smt2: Vec::new(),
            stats: VerifyStats::default(),
        }
    }
}

/// One diagnostic per fact: the same unknown object, or the same arity
/// clash, met at several places is reported once, at its first place, with
/// the others as labels. (So a program and the grasp source it is printed
/// as — where an implicit use becomes a written one — say the same.)
fn merge_repeats(diagnostics: &mut Vec<Diagnostic>) {
    const MERGED: [Code; 3] = [Code::UnknownName, Code::ArityConflict, Code::Arity];
    let mut out: Vec<Diagnostic> = Vec::with_capacity(diagnostics.len());
    let mut first: std::collections::HashMap<(Code, String), usize> =
        std::collections::HashMap::new();
    let mut sorted = std::mem::take(diagnostics);
    sort_diagnostics(&mut sorted);
    for d in sorted {
        if !MERGED.contains(&d.code) {
            out.push(d);
            continue;
        }
        match first.get(&(d.code, d.message.clone())) {
            Some(&i) => {
                if let Some(kept) = out.get_mut(i) {
                    if kept.labels.len() < 6 && kept.span != d.span {
                        kept.labels.push(crate::diagnostic::Label {
                            span: d.span,
                            message: "and here".to_string(),
                        });
                    }
                }
            }
            None => {
                first.insert((d.code, d.message.clone()), out.len());
                out.push(d);
            }
        }
    }
    *diagnostics = out;
}

/// W0203 for a file with nothing to verify or run: no plan step, no code
/// step, no demonstration timestep with a fact or an action. (A single empty
/// timestep is no finding: Demo2Code traces list only what changed, and an
/// empty state means nothing did.)
fn nothing_to_check(parsed: &Parsed, program: &crate::ir::Program) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    let says_nothing =
        |s: &crate::ir::DemoStep| s.start.is_empty() && s.action.is_none() && s.end.is_empty();
    let empty = program.plan.is_empty()
        && program.code.iter().all(|c| c.ops.is_empty())
        && program
            .demos
            .iter()
            .flat_map(|d| &d.steps)
            .all(says_nothing);
    if empty {
        // The first item that could have held something, else the first.
        let items = &parsed.file.items;
        let at = items
            .iter()
            .find(|i| matches!(i, Item::Plan(_) | Item::Code(_) | Item::Demo(_)))
            .or_else(|| items.iter().find(|i| matches!(i, Item::Scene(_))))
            .or(items.first());
        if let Some(item) = at {
            out.push(TypeFinding::NothingToCheck { span: item.span() }.diagnostic());
        }
    }
    out
}

/// The bytes as text, each byte of an invalid sequence replaced by `?` (one
/// byte for one, so offsets into the text are offsets into the file).
fn replace_invalid_utf8(mut bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len());
    loop {
        match std::str::from_utf8(bytes) {
            Ok(s) => {
                out.push_str(s);
                return out;
            }
            Err(e) => {
                let (good, rest) = bytes.split_at(e.valid_up_to());
                out.push_str(std::str::from_utf8(good).unwrap_or(""));
                let n = e.error_len().unwrap_or(rest.len()).max(1).min(rest.len());
                out.extend(std::iter::repeat_n('?', n));
                bytes = rest.get(n..).unwrap_or(&[]);
            }
        }
    }
}

/// The whole stdlib parses and checks without a diagnostic (a test, and a
/// guard for users who edit `stdlib/`).
pub fn stdlib_diagnostics() -> Vec<Diagnostic> {
    let mut s = Session::new();
    let mut out = Vec::new();
    // The two worlds cannot be used together: one check each.
    for uses in [
        "use std::tabletop\nuse std::video2demo\n",
        "use std::longvil\n",
    ] {
        let f = s.add_file("<stdlib check>", uses);
        let parsed = s.parse(f, InputFormat::Grasp);
        out.extend(s.check_parsed_opts(parsed, false, true).diagnostics);
    }
    out
}

/// A span covering a whole file, for diagnostics about the file itself.
pub fn file_span(sources: &SourceMap, file: FileId) -> Span {
    Span::new(file, 0, sources.text(file).len().min(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What a process loads is what the parser makes of today's text, spans
    /// included (spans are outside `==`: the encodings, which hold them,
    /// are compared too); comments are not loaded.
    #[test]
    fn the_build_scripts_stdlib_trees_are_todays_parse() {
        for (i, (path, text)) in STDLIB.iter().enumerate() {
            let fresh = syntax::parse(FileId(i as u32), text);
            assert!(
                fresh.diagnostics.is_empty(),
                "{path}: {:?}",
                fresh.diagnostics
            );
            let tree = stdlib_tree(i).unwrap_or_else(|| panic!("{path}: no tree from build.rs"));
            assert_eq!(tree.file, fresh.file, "{path}");
            let encode = |p: &Parsed| postcard::to_allocvec(&p.file).unwrap();
            assert_eq!(encode(&tree), encode(&fresh), "{path}");
            assert_eq!(STDLIB_TREES[i].0, encode(&fresh).as_slice(), "{path}");
            let skills: Vec<Item> = fresh
                .file
                .items
                .iter()
                .filter(|i| is_skill(i))
                .cloned()
                .collect();
            assert_eq!(stdlib_skills(i), skills, "{path}: skills");
            let skills = ast::File { items: skills };
            assert_eq!(
                STDLIB_TREES[i].1,
                postcard::to_allocvec(&skills).unwrap().as_slice(),
                "{path}: skills"
            );
        }
    }

    #[test]
    fn the_stdlib_is_clean() {
        let d = stdlib_diagnostics();
        assert!(d.is_empty(), "{d:#?}");
    }

    #[test]
    fn a_small_program_typechecks_and_lowers() {
        let mut s = Session::new();
        let f = s.add_file(
            "t.grasp",
            "use std::tabletop\nscene {\n  a: cube { at: (0.4, 0, 0.03) }\n  b: cube { at: (0.4, 0.2, 0.03) }\n}\n\
             plan {\n  1: pick a\n  2: place a top b\n}\n\
             code {\n  step 1 { let p = getpos(a)\n moveto(p)\n pick() }\n  step 2 { moveto(getpos(b, top)); place() }\n}\n",
        );
        let out = s.typecheck(f, InputFormat::Grasp);
        assert!(out.diagnostics.is_empty(), "{:#?}", out.diagnostics);
        assert_eq!(out.program.plan.len(), 2);
        assert_eq!(out.program.code[1].ops.len(), 3);
    }
}
