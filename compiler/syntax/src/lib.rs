//! grasp's syntax: source text → syntax tree, with the diagnostics and
//! codes every stage reports in and the source map they point into.
//!
//! The first stage of the pipeline, in its own crate so that the front end
//! (`grasp-compiler`, which re-exports it as `syntax`, with `codes`,
//! `diagnostic` and `source`) can parse the stdlib in its build script and
//! load the tree at run time instead of parsing it at every start.
//!
//! The only crate that sees pest's grasp grammar: `Pair`s are lowered once
//! into the owned tree of [`ast`] and never leave it. The parser takes one
//! item at a time. After a syntax error it reports it and resumes at the
//! next line that starts (in column 1) with an item keyword, so a file with
//! several mistakes gets all of them reported.

#![warn(missing_docs)]

pub mod ast;
pub mod codes;
pub mod diagnostic;
mod errors;
pub mod findings;
mod lower;
pub mod source;
pub mod stdlib;

use crate::diagnostic::Diagnostic;
use crate::source::{FileId, Span};
use pest::Parser as _;

/// The pest parser of `grammar/grasp.pest`, in a module of its own so that
/// its generated `Rule` enum stays private to this crate.
mod grammar {
    #[derive(pest_derive::Parser)]
    #[grammar = "../../../grammar/grasp.pest"]
    pub(crate) struct GraspParser;
}
pub(crate) use grammar::{GraspParser, Rule};

/// How deeply brackets and prefix operators may nest in source text.
pub const MAX_NESTING: usize = 32;

/// A `//` comment, kept beside the tree for the formatter.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Comment {
    /// The comment text after `//`, without the line break.
    pub text: String,
    /// The source range from `//` to the end of the line, without the line break.
    pub span: Span,
}

/// The result of parsing one file.
#[derive(Debug, Clone, Default)]
pub struct Parsed {
    /// The items that parsed; an item with a syntax error is left out, and no item
    /// is kept when the nesting limit is crossed.
    pub file: ast::File,
    /// Every `//` comment outside string literals, in source order.
    pub comments: Vec<Comment>,
    /// Syntax, literal, nesting and empty-file errors (E01xx), in the order found.
    pub diagnostics: Vec<Diagnostic>,
}

impl Parsed {
    /// Whether any diagnostic is an error.
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

const ITEM_KEYWORDS: &[&str] = &[
    "use",
    "scene",
    "plan",
    "code",
    "demo",
    "kind",
    "robot",
    "relation",
    "action",
    "primitive",
    "predicate",
    "axiom",
];

/// Parse a grasp source file.
pub fn parse(file: FileId, text: &str) -> Parsed {
    let mut out = Parsed {
        comments: collect_comments(file, text),
        ..Parsed::default()
    };
    if let Some(d) = check_nesting(file, text) {
        out.diagnostics.push(d);
        return out;
    }
    let mut offset = skip_trivia(text, 0);
    if offset >= text.len() {
        let finding = findings::SyntaxFinding::Empty {
            span: Span::point(file, 0),
        };
        out.diagnostics.push(finding.diagnostic());
        return out;
    }
    while offset < text.len() {
        let rest = text.get(offset..).unwrap_or("");
        match GraspParser::parse(Rule::one_item, rest) {
            Ok(mut pairs) => {
                let Some(one) = pairs.next() else { break };
                let end = offset + one.as_span().end();
                let mut lw = lower::Lowerer::new(file, offset, &out.comments);
                if let Some(item) = one.into_inner().next() {
                    if let Some(item) = lw.item(item) {
                        out.file.items.push(item);
                    }
                }
                out.diagnostics.extend(lw.diagnostics);
                offset = skip_trivia(text, end.max(offset + 1));
            }
            Err(e) => {
                let e = detailed_error(rest).unwrap_or(e);
                let d = errors::syntax_error(file, offset, rest, &e);
                let at = d.span.start as usize;
                out.diagnostics.push(d);
                match resume_point(text, at.max(offset) + 1) {
                    Some(next) => offset = next,
                    None => break,
                }
            }
        }
    }
    out
}

/// Parse an item that failed again, with pest's detailed attempt tracking,
/// so the error can name the punctuation it wanted. Tracking costs time, so
/// the first parse runs without it. The switch is process-wide and read when
/// a parse starts: the lock keeps another thread's error parse from turning
/// it off under this one (a parse that merely sees it on is only slower).
fn detailed_error(rest: &str) -> Option<pest::error::Error<Rule>> {
    static DETAIL: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = DETAIL.lock().ok()?;
    pest::set_error_detail(true);
    let result = GraspParser::parse(Rule::one_item, rest);
    pest::set_error_detail(false);
    result.err()
}

/// Skip whitespace and `//` comments from `offset` (and a UTF-8 byte-order
/// mark at the very start, which some editors write).
fn skip_trivia(text: &str, mut offset: usize) -> usize {
    let bytes = text.as_bytes();
    if offset == 0 && text.starts_with('\u{feff}') {
        offset = '\u{feff}'.len_utf8();
    }
    loop {
        while bytes.get(offset).is_some_and(|b| b.is_ascii_whitespace()) {
            offset += 1;
        }
        if bytes.get(offset) == Some(&b'/') && bytes.get(offset + 1) == Some(&b'/') {
            // To the line's end: `\n` or a lone `\r`.
            while bytes
                .get(offset)
                .is_some_and(|b| *b != b'\n' && *b != b'\r')
            {
                offset += 1;
            }
        } else {
            return offset.min(text.len());
        }
    }
}

/// The next line at or after `from` that begins, in its first column, with
/// an item keyword.
fn resume_point(text: &str, from: usize) -> Option<usize> {
    let mut pos = 0usize;
    // Lines end at `\n` or a lone `\r` (old Mac files).
    for line in text.split_inclusive(['\n', '\r']) {
        let start = pos;
        pos += line.len();
        if start < from {
            continue;
        }
        let word: String = line
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        if ITEM_KEYWORDS.contains(&word.as_str()) {
            return Some(start);
        }
    }
    None
}

/// Find `//` comments outside string literals.
fn collect_comments(file: FileId, text: &str) -> Vec<Comment> {
    let mut out = Vec::new();
    let bytes = text.as_bytes();
    let mut i = 0;
    let mut in_string = false;
    while let Some(&b) = bytes.get(i) {
        if in_string {
            match b {
                b'\\' => i += 1,
                b'"' | b'\n' => in_string = false,
                _ => {}
            }
            i += 1;
            continue;
        }
        if b == b'"' {
            in_string = true;
        } else if b == b'/' && bytes.get(i + 1) == Some(&b'/') {
            // A comment ends at the line's end: `\n`, or a lone `\r` (old
            // Mac files), as in the grammar and `SourceFile`.
            let end = text
                .get(i..)
                .and_then(|s| s.find(['\n', '\r']))
                .map_or(text.len(), |n| i + n);
            let body = text.get(i + 2..end).unwrap_or("");
            out.push(Comment {
                text: body.trim_end().to_string(),
                span: Span::new(file, i, end),
            });
            i = end;
            continue;
        }
        i += 1;
    }
    out
}

/// Reject nesting that would make the recursive-descent parser (and every
/// later pass) recurse without bound: brackets, and chains of `not` / `-`.
fn check_nesting(file: FileId, text: &str) -> Option<Diagnostic> {
    let bytes = text.as_bytes();
    let mut depth = 0usize;
    let mut prefix_run = 0usize;
    let mut i = 0;
    while let Some(&b) = bytes.get(i) {
        match b {
            b'"' => {
                i += 1;
                while let Some(&c) = bytes.get(i) {
                    match c {
                        b'\\' => i += 1,
                        b'"' | b'\n' => break,
                        _ => {}
                    }
                    i += 1;
                }
            }
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while bytes.get(i).is_some_and(|c| *c != b'\n' && *c != b'\r') {
                    i += 1;
                }
                continue;
            }
            b'(' | b'[' | b'{' => {
                depth += 1;
                if depth > MAX_NESTING {
                    return Some(too_deep(file, i, findings::Nesting::Brackets));
                }
            }
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            b'-' if bytes.get(i + 1) != Some(&b'>') => {
                prefix_run += 1;
                if prefix_run > MAX_NESTING {
                    return Some(too_deep(file, i, findings::Nesting::PrefixOperators));
                }
            }
            b'n' if text.get(i..i + 3) == Some("not")
                && !bytes
                    .get(i + 3)
                    .is_some_and(|c| c.is_ascii_alphanumeric() || *c == b'_')
                && (i == 0
                    || !bytes
                        .get(i - 1)
                        .is_some_and(|c| c.is_ascii_alphanumeric() || *c == b'_')) =>
            {
                prefix_run += 1;
                if prefix_run > MAX_NESTING {
                    return Some(too_deep(file, i, findings::Nesting::PrefixOperators));
                }
                i += 3;
                continue;
            }
            c if c.is_ascii_whitespace() => {}
            _ => prefix_run = 0,
        }
        i += 1;
    }
    None
}

fn too_deep(file: FileId, at: usize, what: findings::Nesting) -> Diagnostic {
    findings::SyntaxFinding::TooDeep {
        span: Span::new(file, at, at + 1),
        what,
    }
    .diagnostic()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codes::Code;

    fn parse_ok(src: &str) -> ast::File {
        let p = parse(FileId(0), src);
        assert!(p.diagnostics.is_empty(), "{:#?}", p.diagnostics);
        p.file
    }

    #[test]
    fn parses_the_design_sketch() {
        let f = parse_ok(
            r#"use std::tabletop
scene {
  frame robot
  red_block: block { color: red, at: (0.40, -0.10, 0.02) }
  drawer: drawer { at: (0.60, 0.00, 0.00), closed }
}
plan stack {
  1: pick red_block @frames(12, 18)
  2: place red_block on_top_of "blue block"
}
code stack {
  step 1 { moveto(getpos(red_block)); pick() }
  step 2 { let p = getpos("blue block", top)
           moveto(p)
           place() }
}
demo kitchen {
  t 1 { start: human_is_holding(plate), is_empty(plate)
        action: prepare_to_serve_from(curry, slow_cooker)
        end: human_is_holding(plate) }
}
"#,
        );
        assert_eq!(f.items.len(), 5);
    }

    #[test]
    fn parses_declarations_with_precedence() {
        let f = parse_ok(
            "relation left(a, b) alias l { target: (x(b), y(b) + 0.1, bottom(b)) holds: y(a) - y(b) > 0.05 and not on(a, b) }\n\
             axiom conv(a, b): p(a, b) <-> q(b, a)\n\
             predicate clear(b: object) = forall a. not on_top_of(a, b)\n",
        );
        let ast::Item::Relation(r) = &f.items[0] else {
            panic!()
        };
        let holds = &r.clauses[1].exprs[0];
        let ast::Expr::Binary { op, .. } = holds else {
            panic!()
        };
        assert_eq!(*op, ast::BinOp::And);
    }

    #[test]
    fn reports_several_syntax_errors_and_keeps_going() {
        let p = parse(
            FileId(0),
            "plan {\n  1 pick a\n}\nscene { a: block }\ncode {\n step 1 { pick( }\n}\n",
        );
        let codes: Vec<_> = p.diagnostics.iter().map(|d| d.code).collect();
        assert_eq!(codes, vec![Code::Syntax, Code::Syntax]);
        let messages: Vec<&str> = p.diagnostics.iter().map(|d| d.message.as_str()).collect();
        assert_eq!(
            messages,
            [
                "expected `:`, found `pick`",
                "expected `)`, a name, a number or a quoted name, found `}`"
            ]
        );
        assert_eq!(
            p.file.items.len(),
            1,
            "the scene between the errors is kept"
        );
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let src = format!(
            "axiom a(): {}true{}",
            "(".repeat(10_000),
            ")".repeat(10_000)
        );
        let p = parse(FileId(0), &src);
        assert_eq!(p.diagnostics[0].code, Code::TooDeep);
        let src = format!("axiom a(): {} true", "not ".repeat(10_000));
        assert_eq!(parse(FileId(0), &src).diagnostics[0].code, Code::TooDeep);
        // The limit itself is fine.
        let ok = format!(
            "axiom a(): {}true{}",
            "(".repeat(MAX_NESTING - 1),
            ")".repeat(MAX_NESTING - 1)
        );
        assert!(parse(FileId(0), &ok).diagnostics.is_empty());
    }

    #[test]
    fn comments_are_collected_outside_strings() {
        let p = parse(FileId(0), "// a\nscene { \"x // y\": block } // b\n");
        let texts: Vec<_> = p.comments.iter().map(|c| c.text.as_str()).collect();
        assert_eq!(texts, vec![" a", " b"]);
    }
}
