//! The answers to the editor's requests, computed from an [`Analysis`]:
//! diagnostics, hover, definition, document symbols, formatting and quick
//! fixes. Pure functions of the analysis and the request: no IO, no state.

use crate::analysis::{explain_uri, Analysis};
use crate::symbols::{self, Occurrence, Role};
use crate::text::Lines;
use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::{Diagnostic, Severity};
use grasp_compiler::ir::{Arg, Program};
use grasp_compiler::resolve::ActionSpace;
use grasp_compiler::source::{FileId, Span};
use grasp_compiler::syntax::ast::{Item, SceneEntry};
use lsp_types as lsp;
use lsp_types::Url;
use std::collections::HashMap;

/// Diagnostics beyond this many in one file are summed up in one: a
/// generated file with a finding per line stays readable, and fast.
const MAX_DIAGNOSTICS: usize = 1000;

fn lines_of(a: &Analysis, file: FileId) -> Option<Lines<'_>> {
    a.session.sources.get(file).map(Lines::new)
}

fn range_of(lines: &Lines<'_>, span: Span) -> lsp::Range {
    lines.range(span.start as usize, span.end as usize)
}

/// Where a span is, as an LSP location (stdlib and task files included).
fn location(a: &Analysis, doc: &Url, span: Span) -> Option<lsp::Location> {
    let uri = a.uri_of(span.file, doc)?;
    let lines = lines_of(a, span.file)?;
    Some(lsp::Location {
        uri,
        range: range_of(&lines, span),
    })
}

fn fmt3(p: [f64; 3]) -> String {
    format!("({:.3}, {:.3}, {:.3})", p[0], p[1], p[2])
}

/// The counterexample of a finding in words, one object a line.
fn counterexample_text(d: &Diagnostic) -> Option<String> {
    let cx = d.counterexample.as_ref()?;
    if cx.is_empty() {
        return None;
    }
    let mut s = if d.in_scene {
        "**In the file's own scene** the objects start at:\n".to_string()
    } else {
        "**In this configuration, which the plan allows** (not the file's own scene), the objects start at:\n"
            .to_string()
    };
    for (name, p) in cx {
        s.push_str(&format!("- `{name}` at {}\n", fmt3(*p)));
    }
    Some(s)
}

/// The LSP diagnostics of the document: exactly the analysis's
/// diagnostics, at their spans (one in another file is shown at the start
/// of the document, pointing to its place).
pub fn diagnostics(a: &Analysis, doc: &Url) -> Vec<lsp::Diagnostic> {
    let Some(lines) = lines_of(a, a.file) else {
        return Vec::new();
    };
    let all = a.diagnostics();
    let mut out: Vec<lsp::Diagnostic> = all
        .iter()
        .take(MAX_DIAGNOSTICS)
        .map(|d| to_lsp(a, doc, &lines, d))
        .collect();
    if all.len() > MAX_DIAGNOSTICS {
        out.push(lsp::Diagnostic {
            range: lines.range(0, 0),
            severity: Some(lsp::DiagnosticSeverity::INFORMATION),
            source: Some("grasp".into()),
            message: format!(
                "{} more diagnostics not shown (`grasp check` lists them all)",
                all.len() - MAX_DIAGNOSTICS
            ),
            ..Default::default()
        });
    }
    out
}

fn to_lsp(a: &Analysis, doc: &Url, lines: &Lines<'_>, d: &Diagnostic) -> lsp::Diagnostic {
    let mut related = Vec::new();
    let (range, mut message) = if d.span.file == a.file {
        (range_of(lines, d.span), d.message.clone())
    } else {
        let name = a.session.sources.name(d.span.file).to_string();
        (lines.range(0, 0), format!("{} (in {name})", d.message))
    };
    if let Some(l) = &d.primary_label {
        if let Some(loc) = location(a, doc, d.span) {
            related.push(lsp::DiagnosticRelatedInformation {
                location: loc,
                message: l.clone(),
            });
        }
    }
    for l in &d.labels {
        if let Some(loc) = location(a, doc, l.span) {
            related.push(lsp::DiagnosticRelatedInformation {
                location: loc,
                message: l.message.clone(),
            });
        }
    }
    if let Some(h) = &d.help {
        message.push_str("\nhelp: ");
        message.push_str(h);
    }
    lsp::Diagnostic {
        range,
        severity: Some(match d.severity {
            Severity::Error => lsp::DiagnosticSeverity::ERROR,
            Severity::Warning => lsp::DiagnosticSeverity::WARNING,
            Severity::Advice => lsp::DiagnosticSeverity::INFORMATION,
        }),
        code: Some(lsp::NumberOrString::String(d.code.as_str().into())),
        code_description: explain_uri(d.code).map(|href| lsp::CodeDescription { href }),
        source: Some("grasp".into()),
        message,
        related_information: (!related.is_empty()).then_some(related),
        tags: None,
        data: d.counterexample.as_ref().map(|cx| {
            let m: serde_json::Map<String, serde_json::Value> = cx
                .iter()
                .map(|(n, p)| (n.clone(), serde_json::json!(p)))
                .collect();
            serde_json::json!({ "counterexample": m, "in_scene": d.in_scene })
        }),
    }
}

fn contains(span: Span, file: FileId, offset: usize) -> bool {
    let o = u32::try_from(offset).unwrap_or(u32::MAX);
    span.file == file && span.start <= o && o <= span.end
}

// ------------------------------------------------------------------ hover

/// The hover at `pos`, in Markdown: what the name under the cursor is,
/// and every finding whose span or label covers it (from `verified`, the
/// verified analysis of the same text, when there is one). `None` when
/// there is neither.
pub fn hover(a: &Analysis, verified: Option<&Analysis>, pos: lsp::Position) -> Option<lsp::Hover> {
    let lines = lines_of(a, a.file)?;
    let offset = lines.offset(pos);
    let mut parts: Vec<String> = Vec::new();
    let mut range = None;
    let occ = symbols::occurrences(&a.output.parsed.file, &a.output.program);
    if let Some(o) = symbols::at(&occ, a.file, offset) {
        if let Some(text) = describe(a, o) {
            parts.push(text);
            range = Some(range_of(&lines, o.span));
        }
    }
    // Findings under the cursor: the verifier's (from the latest verified
    // analysis of this very text) or the checker's.
    let findings = verified.map_or(a.diagnostics(), Analysis::diagnostics);
    for d in findings {
        let here = contains(d.span, a.file, offset)
            || d.labels.iter().any(|l| contains(l.span, a.file, offset));
        if here {
            parts.push(finding_text(a, d));
        }
    }
    if parts.is_empty() {
        return None;
    }
    Some(lsp::Hover {
        contents: lsp::HoverContents::Markup(lsp::MarkupContent {
            kind: lsp::MarkupKind::Markdown,
            value: parts.join("\n\n---\n\n"),
        }),
        range,
    })
}

fn finding_text(a: &Analysis, d: &Diagnostic) -> String {
    let mut s = format!(
        "**{} {}**: {}\n\n*{}* (`grasp explain {}`)\n",
        d.severity.as_str(),
        d.code.as_str(),
        d.message,
        d.code.title(),
        d.code.as_str()
    );
    let mut labels: Vec<(Span, &str)> = Vec::new();
    if let Some(l) = &d.primary_label {
        labels.push((d.span, l));
    }
    labels.extend(d.labels.iter().map(|l| (l.span, l.message.as_str())));
    for (span, msg) in labels {
        let (line, col) = a.session.sources.line_col(span);
        let file = if span.file == a.file {
            String::new()
        } else {
            format!("{}:", a.session.sources.name(span.file))
        };
        s.push_str(&format!("\n- {file}{line}:{col}: {msg}"));
    }
    if let Some(h) = &d.help {
        s.push_str(&format!("\n\nhelp: {h}"));
    }
    if let Some(cx) = counterexample_text(d) {
        s.push_str("\n\n");
        s.push_str(&cx);
    }
    s
}

/// The source of a declaration, with the comment lines just above it.
fn declaration_source(a: &Analysis, span: Span) -> String {
    let Some(file) = a.session.sources.get(span.file) else {
        return String::new();
    };
    let text = &file.text;
    // The declaration is the item around the name.
    let parsed;
    let items = if span.file == a.file {
        &a.output.parsed.file.items
    } else {
        parsed = grasp_compiler::syntax::parse(span.file, text);
        &parsed.file.items
    };
    let span = items
        .iter()
        .map(Item::span)
        .find(|s| s.file == span.file && s.start <= span.start && span.end <= s.end)
        .unwrap_or(span);
    let body = file.slice(span);
    let line = file.line_index(span.start as usize);
    let mut doc: Vec<&str> = Vec::new();
    let mut l = line;
    while l > 0 {
        l -= 1;
        let s = file.line_start(l);
        let e = file.line_start(l + 1);
        let t = text.get(s..e).unwrap_or("").trim();
        match t.strip_prefix("//") {
            Some(c) => doc.push(c.trim()),
            None => break,
        }
    }
    doc.reverse();
    let module = if span.file == a.file {
        String::new()
    } else {
        format!(
            "\n\nfrom `{}`",
            a.session.sources.name(span.file).trim_matches(['<', '>'])
        )
    };
    let doc = if doc.is_empty() {
        String::new()
    } else {
        format!("\n\n{}", doc.join(" "))
    };
    let body: String = body.lines().take(40).collect::<Vec<_>>().join("\n");
    format!("```grasp\n{body}\n```{doc}{module}")
}

/// What the hover says about a name.
fn describe(a: &Analysis, o: &Occurrence) -> Option<String> {
    let p = &a.output.program;
    match o.role {
        Role::Object => {
            let id = p.find_object(&o.name)?;
            let obj = p.object(id)?;
            let mut s = format!("**object** `{}`: {}", obj.name, obj.kinds.join(" → "));
            s.push_str(&format!(
                "\n\n- size {:.3} × {:.3} × {:.3} m",
                obj.size[0], obj.size[1], obj.size[2]
            ));
            match obj.at {
                Some(at) => s.push_str(&format!("\n- at {} (centre)", fmt3(at))),
                None => {
                    s.push_str("\n- position not given: any position the plan allows is checked")
                }
            }
            if let Some(c) = &obj.color {
                s.push_str(&format!("\n- colour {c}"));
            }
            s.push_str(&format!("\n- mass {} kg", obj.mass));
            if !obj.flags.is_empty() {
                let f: Vec<&str> = obj.flags.iter().map(String::as_str).collect();
                s.push_str(&format!("\n- {}", f.join(", ")));
            }
            if obj.closed {
                s.push_str("\n- closed at the start");
            }
            Some(s)
        }
        Role::Feature => {
            let key = grasp_compiler::syntax::ast::name_key(&o.name);
            let f = p.features.iter().find(|f| f.key == key)?;
            let pts: Vec<String> = f.path.iter().map(|q| fmt3(*q)).collect();
            Some(format!(
                "**feature** `{}`: a path of {} points\n\n{}",
                f.name,
                f.path.len(),
                pts.join(" → ")
            ))
        }
        Role::Variable { .. } => Some(format!("**variable** `{}`: a position", o.name)),
        _ => {
            let span = definition_span(p, o)?;
            let what = match o.role {
                Role::Kind => "kind",
                Role::Relation => "relation",
                Role::Action | Role::DemoAction => "action",
                Role::Primitive => "primitive",
                _ => "predicate",
            };
            Some(format!(
                "**{what}** `{}`\n\n{}",
                o.name,
                declaration_source(a, span)
            ))
        }
    }
}

/// Where a name is declared.
fn definition_span(p: &Program, o: &Occurrence) -> Option<Span> {
    let env = &p.env;
    let relation = || env.relation(&o.name).map(|r| r.span);
    let predicate = || env.predicates.get(&o.name).map(|r| r.span);
    let primitive = || {
        env.primitives
            .iter()
            .find(|((n, _), _)| *n == o.name)
            .map(|(_, r)| r.span)
    };
    match o.role {
        Role::Object => p.object(p.find_object(&o.name)?).map(|x| x.span),
        Role::Feature => {
            let key = grasp_compiler::syntax::ast::name_key(&o.name);
            p.features.iter().find(|f| f.key == key).map(|f| f.span)
        }
        Role::Kind => env.kinds.get(&o.name).map(|k| k.span),
        Role::Relation => relation(),
        Role::Action => env.action(ActionSpace::Plan, &o.name).map(|x| x.span),
        Role::DemoAction => env.action(ActionSpace::Demo, &o.name).map(|x| x.span),
        Role::Primitive => primitive(),
        Role::Predicate => predicate()
            .or_else(relation)
            .or_else(|| env.action(ActionSpace::Demo, &o.name).map(|x| x.span)),
        Role::Variable { def } => Some(def),
    }
}

/// Where the name at `pos` is declared (a scene object, a `let`, a kind
/// or action of the stdlib, ...): a location in the document, its task
/// or a stdlib file.
pub fn definition(a: &Analysis, doc: &Url, pos: lsp::Position) -> Option<lsp::Location> {
    let lines = lines_of(a, a.file)?;
    let offset = lines.offset(pos);
    let occ = symbols::occurrences(&a.output.parsed.file, &a.output.program);
    let o = symbols::at(&occ, a.file, offset)?;
    let span = definition_span(&a.output.program, o)?;
    location(a, doc, span)
}

// ------------------------------------------------------------------ symbols

#[allow(deprecated)] // `DocumentSymbol::deprecated` must be written to be built.
fn symbol(
    lines: &Lines<'_>,
    name: String,
    kind: lsp::SymbolKind,
    span: Span,
    select: Span,
    children: Vec<lsp::DocumentSymbol>,
) -> lsp::DocumentSymbol {
    // An imported file's item spans need not cover their parts (they point
    // into different strings): the range is the hull, so the selection
    // and the children lie inside it, as clients require.
    let mut start = span.start.min(select.start);
    let mut end = span.end.max(select.end);
    for c in &children {
        let r = c.range;
        start = start.min(lines.offset(r.start) as u32);
        end = end.max(lines.offset(r.end) as u32);
    }
    lsp::DocumentSymbol {
        name: if name.trim().is_empty() {
            "?".into()
        } else {
            name
        },
        detail: None,
        kind,
        tags: None,
        deprecated: None,
        range: lines.range(start as usize, end as usize),
        selection_range: range_of(lines, select),
        children: (!children.is_empty()).then_some(children),
    }
}

fn first_line(s: &str) -> String {
    let l = s.lines().next().unwrap_or("").trim();
    let mut out: String = l.chars().take(80).collect();
    if l.chars().count() > 80 {
        out.push('…');
    }
    out
}

/// The outline of the document: a symbol per section (`scene`, `plan`,
/// `code`, `demo`) with its objects, features or steps as children, and
/// one per other item (a declaration, a `use`, ...); parts from other
/// files are left out.
/// One arm per kind of item: a table of symbols, long because the items
/// are many.
pub fn document_symbols(a: &Analysis) -> Vec<lsp::DocumentSymbol> {
    let Some(lines) = lines_of(a, a.file) else {
        return Vec::new();
    };
    let src = &a.session.sources;
    let own = |s: Span| s.file == a.file;
    // A symbol without children, selected at `select`.
    let leaf = |name: String, kind: lsp::SymbolKind, span: Span, select: Span| {
        symbol(&lines, name, kind, span, select, Vec::new())
    };
    // A section (`scene`, `plan`, `code`, `demo`), named by its optional
    // name, selected at its start.
    let section = |n: &Option<grasp_compiler::syntax::ast::Name>,
                   what: &str,
                   kind: lsp::SymbolKind,
                   span: Span,
                   children: Vec<lsp::DocumentSymbol>| {
        let name = match n {
            Some(n) => format!("{what} {}", n.value),
            None => what.to_string(),
        };
        let start = Span::point(a.file, span.start as usize);
        symbol(&lines, name, kind, span, start, children)
    };
    let mut out = Vec::new();
    for item in &a.output.parsed.file.items {
        if !own(item.span()) {
            continue;
        }
        out.push(match item {
            Item::Scene(s) => {
                let children = s
                    .entries
                    .iter()
                    .filter(|e| own(e.span()))
                    .filter_map(|e| match e {
                        SceneEntry::Object(o) => Some(leaf(
                            format!("{}: {}", o.name.value, o.kind.name),
                            lsp::SymbolKind::OBJECT,
                            o.span,
                            o.name.span,
                        )),
                        SceneEntry::Feature(f) => Some(leaf(
                            format!("feature {}", f.name.value),
                            lsp::SymbolKind::FIELD,
                            f.span,
                            f.name.span,
                        )),
                        _ => None,
                    })
                    .collect();
                section(
                    &s.name,
                    "scene",
                    lsp::SymbolKind::NAMESPACE,
                    s.span,
                    children,
                )
            }
            Item::Plan(p) => {
                let children = p
                    .steps
                    .iter()
                    .filter(|s| own(s.span))
                    .map(|s| {
                        let args: Vec<&str> = s.args.iter().map(|n| n.value.as_str()).collect();
                        leaf(
                            format!("{}: {} {}", s.number.value, s.action.name, args.join(" ")),
                            lsp::SymbolKind::EVENT,
                            s.span,
                            s.action.span,
                        )
                    })
                    .collect();
                section(&p.name, "plan", lsp::SymbolKind::MODULE, p.span, children)
            }
            Item::Code(c) => {
                let children = c
                    .steps
                    .iter()
                    .filter(|s| own(s.span))
                    .map(|s| {
                        let name = format!("step {}", s.number.value);
                        leaf(name, lsp::SymbolKind::FUNCTION, s.span, s.number.span)
                    })
                    .collect();
                section(&c.name, "code", lsp::SymbolKind::MODULE, c.span, children)
            }
            Item::Demo(d) => {
                let children = d
                    .steps
                    .iter()
                    .filter(|s| own(s.span))
                    .map(|s| {
                        let name = format!("t {}", s.number.value);
                        leaf(name, lsp::SymbolKind::EVENT, s.span, s.number.span)
                    })
                    .collect();
                section(&d.name, "demo", lsp::SymbolKind::MODULE, d.span, children)
            }
            Item::Kind(k) => leaf(
                format!("kind {}", k.name.name),
                lsp::SymbolKind::CLASS,
                k.span,
                k.name.span,
            ),
            Item::Relation(r) => leaf(
                format!("relation {}", r.name.name),
                lsp::SymbolKind::INTERFACE,
                r.span,
                r.name.span,
            ),
            Item::Action(x) => leaf(
                format!("action {}", x.name.name),
                lsp::SymbolKind::FUNCTION,
                x.span,
                x.name.span,
            ),
            Item::Primitive(x) => leaf(
                format!("primitive {}", x.name.name),
                lsp::SymbolKind::FUNCTION,
                x.span,
                x.name.span,
            ),
            Item::Predicate(x) => leaf(
                format!("predicate {}", x.name.name),
                lsp::SymbolKind::FUNCTION,
                x.span,
                x.name.span,
            ),
            other => leaf(
                first_line(src.slice(other.span())),
                lsp::SymbolKind::KEY,
                other.span(),
                Span::point(a.file, other.span().start as usize),
            ),
        });
    }
    out
}

// ------------------------------------------------------------------ formatting

/// `grasp fmt` of a grasp document: one edit over the whole text, none when
/// it is canonical; `None` when it has syntax errors (nothing to format
/// safely) or is not grasp source.
pub fn formatting(a: &Analysis, is_grasp: bool) -> Option<Vec<lsp::TextEdit>> {
    if !is_grasp || a.output.parsed.has_errors() {
        return None;
    }
    let lines = lines_of(a, a.file)?;
    let original = lines.text();
    let text = grasp_compiler::fmt::format_file_with_source(
        &a.output.parsed.file,
        &a.output.parsed.comments,
        original,
    );
    if text == original {
        return Some(Vec::new());
    }
    Some(vec![lsp::TextEdit {
        range: lines.range(0, original.len()),
        new_text: text,
    }])
}

// ------------------------------------------------------------------ quick fixes

/// The names a "did you mean" help proposes.
fn suggestions(help: &str) -> Vec<String> {
    let Some(rest) = help.strip_prefix("did you mean ") else {
        return Vec::new();
    };
    rest.split('`')
        .enumerate()
        .filter(|(i, _)| i % 2 == 1)
        .map(|(_, s)| s.to_string())
        .collect()
}

/// The first backquoted word of a message: the unknown name.
fn quoted(message: &str) -> Option<&str> {
    message.split('`').nth(1)
}

fn edit(doc: &Url, range: lsp::Range, text: String) -> lsp::WorkspaceEdit {
    let mut changes = HashMap::new();
    changes.insert(
        doc.clone(),
        vec![lsp::TextEdit {
            range,
            new_text: text,
        }],
    );
    lsp::WorkspaceEdit {
        changes: Some(changes),
        ..Default::default()
    }
}

/// An object name as grasp source writes it.
fn source_name(name: &str) -> String {
    if grasp_compiler::fmt::is_identifier(name) {
        name.to_string()
    } else {
        let mut s = String::from("\"");
        for c in name.chars() {
            match c {
                '"' => s.push_str("\\\""),
                '\\' => s.push_str("\\\\"),
                '\n' => s.push_str("\\n"),
                '\t' => s.push_str("\\t"),
                c => s.push(c),
            }
        }
        s.push('"');
        s
    }
}

/// The canonical code of a plan step of the standard actions: move over
/// the object (or the placement's target) and run the action's primitive.
fn canonical_code(
    p: &Program,
    step: &grasp_compiler::ir::PlanStep,
    relation_as_written: Option<&str>,
) -> Option<Vec<String>> {
    let obj = |i: usize| p.object(step.object(i)?).map(|o| source_name(&o.name));
    Some(match step.action.as_str() {
        "pick" | "open" | "close" => vec![
            format!("moveto(getpos({}))", obj(0)?),
            format!("{}()", step.action),
        ],
        "place" => {
            let reference = step.args.iter().rev().find_map(|a| match a {
                Arg::Object(o) => p.object(*o).map(|o| source_name(&o.name)),
                _ => None,
            })?;
            let rel = relation_as_written.or(step.relation())?;
            vec![
                format!("moveto(getpos({reference}, {rel}))"),
                "place()".to_string(),
            ]
        }
        "follow" => {
            let f = p.feature(step.feature(0)?)?;
            vec![format!("follow({})", source_name(&f.name))]
        }
        _ => return None,
    })
}

/// The edit that replaces the body of code step `number` with `code`
/// (grasp source only), indented as the step is.
fn replace_step_body(
    a: &Analysis,
    lines: &Lines<'_>,
    number: u32,
    code: &[String],
) -> Option<(lsp::Range, String)> {
    let text = lines.text();
    let step = a.output.parsed.file.items.iter().find_map(|i| match i {
        Item::Code(c) => c
            .steps
            .iter()
            .find(|s| s.number.value == number && s.span.file == a.file),
        _ => None,
    })?;
    let body_start = step.number.span.end as usize
        + text
            .get(step.number.span.end as usize..step.span.end as usize)?
            .find('{')?
        + 1;
    let close = step.span.end as usize - 1;
    if text.get(close..close + 1) != Some("}") || close < body_start {
        return None;
    }
    let line_start = text
        .get(..step.span.start as usize)?
        .rfind('\n')
        .map_or(0, |i| i + 1);
    let indent: String = text
        .get(line_start..step.span.start as usize)?
        .chars()
        .take_while(|c| c.is_whitespace())
        .collect();
    let mut new = String::from("\n");
    for l in code {
        new.push_str(&format!("{indent}  {l}\n"));
    }
    new.push_str(&indent);
    Some((lines.range(body_start, close), new))
}

/// The quick fixes for the findings that touch `range`: each "did you
/// mean" name as a replacement and, in grasp source, the plan step's
/// canonical code for a step whose code does not do what the step says.
pub fn code_actions(
    a: &Analysis,
    verified: Option<&Analysis>,
    doc: &Url,
    range: lsp::Range,
    is_grasp: bool,
) -> Vec<lsp::CodeActionOrCommand> {
    let Some(lines) = lines_of(a, a.file) else {
        return Vec::new();
    };
    let (from, to) = (lines.offset(range.start), lines.offset(range.end));
    let touches =
        |s: Span| s.file == a.file && (s.start as usize) <= to && from <= (s.end as usize);
    let mut out = Vec::new();
    let findings = verified.map_or(a.diagnostics(), Analysis::diagnostics);
    for d in findings {
        let near = touches(d.span) || d.labels.iter().any(|l| touches(l.span));
        if !near {
            continue;
        }
        let lsp_diag = to_lsp(a, doc, &lines, d);
        out.extend(did_you_mean(a, doc, &lines, d, &lsp_diag));
        // The plan step's canonical code, when the code does not do what
        // the step says.
        let wrong_code = matches!(
            d.code,
            Code::WrongObject | Code::WrongPlacement | Code::WrongPrimitives | Code::Fragile
        );
        if wrong_code && is_grasp {
            out.extend(plans_code(a, doc, &lines, d, lsp_diag));
        }
    }
    out
}

/// For a finding whose help says "did you mean …": each name it suggests,
/// as a replacement of the unknown name inside the finding's span.
fn did_you_mean(
    a: &Analysis,
    doc: &Url,
    lines: &Lines<'_>,
    d: &Diagnostic,
    lsp_diag: &lsp::Diagnostic,
) -> Vec<lsp::CodeActionOrCommand> {
    let (Some(help), Some(wanted)) = (&d.help, quoted(&d.message)) else {
        return Vec::new();
    };
    let span_text = a.session.sources.slice(d.span);
    let Some(i) = span_text.find(wanted).filter(|_| !wanted.is_empty()) else {
        return Vec::new();
    };
    let start = d.span.start as usize + i;
    suggestions(help)
        .into_iter()
        .map(|s| {
            lsp::CodeActionOrCommand::CodeAction(lsp::CodeAction {
                title: format!("replace `{wanted}` with `{s}`"),
                kind: Some(lsp::CodeActionKind::QUICKFIX),
                diagnostics: Some(vec![lsp_diag.clone()]),
                edit: Some(edit(doc, lines.range(start, start + wanted.len()), s)),
                is_preferred: Some(true),
                ..Default::default()
            })
        })
        .collect()
}

/// For a finding that a step's code does not do what the step says: the
/// step's body replaced by the plan's canonical code for it.
fn plans_code(
    a: &Analysis,
    doc: &Url,
    lines: &Lines<'_>,
    d: &Diagnostic,
    lsp_diag: lsp::Diagnostic,
) -> Option<lsp::CodeActionOrCommand> {
    let p = &a.output.program;
    let step = p
        .plan
        .iter()
        .find(|s| s.span.key() == d.span.key())
        .or_else(|| {
            // A finding on the code: the step whose code it lies in.
            let n = p
                .code
                .iter()
                .find(|c| contains(c.span, d.span.file, d.span.start as usize))?
                .number;
            p.plan.iter().find(|s| s.number == n)
        })?;
    // The relation as the plan writes it (`top`, not `on_top_of`).
    let written = a.output.parsed.file.items.iter().find_map(|i| match i {
        Item::Plan(pl) => pl
            .steps
            .iter()
            .find(|s| s.number.value == step.number)
            .and_then(|s| {
                s.args
                    .iter()
                    .find(|n| {
                        p.env.relation(&n.value).is_some() && p.find_object(&n.value).is_none()
                    })
                    .map(|n| n.value.clone())
            }),
        _ => None,
    });
    let code = canonical_code(p, step, written.as_deref())?;
    let (r, text) = replace_step_body(a, lines, step.number, &code)?;
    Some(lsp::CodeActionOrCommand::CodeAction(lsp::CodeAction {
        title: format!(
            "use the plan's code for step {}: {}",
            step.number,
            code.join("; ")
        ),
        kind: Some(lsp::CodeActionKind::QUICKFIX),
        diagnostics: Some(vec![lsp_diag]),
        edit: Some(edit(doc, r, text)),
        is_preferred: Some(true),
        ..Default::default()
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions_are_read_from_the_help() {
        assert_eq!(suggestions("did you mean `cube`?"), vec!["cube"]);
        assert_eq!(
            suggestions("did you mean one of `a`, `b c`?"),
            vec!["a", "b c"]
        );
        assert!(suggestions("save the file as UTF-8").is_empty());
        assert_eq!(source_name("green cube"), "\"green cube\"");
        assert_eq!(source_name("a"), "a");
    }
}
