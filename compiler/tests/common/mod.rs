//! What the front end's integration tests share (and `compiler/verify`'s,
//! through `#[path]`): every span of an imported tree and of its
//! diagnostics, and the check that each lies inside its file. Each test
//! binary includes it (`mod common;`) and uses a part of it.
#![allow(dead_code)]

use grasp_compiler::diagnostic::Diagnostic;
use grasp_compiler::source::{SourceMap, Span};
use grasp_compiler::syntax::ast::{CodeExpr, File, Item, SceneEntry, Stmt, Value};
use grasp_compiler::syntax::Parsed;

fn expr_spans(e: &CodeExpr, out: &mut Vec<Span>) {
    out.push(e.span());
    if let CodeExpr::Call { callee, args, .. } = e {
        out.push(callee.span);
        for a in args {
            expr_spans(a, out);
        }
    }
}

/// Every span in a tree an importer made: its `use`, scene, plan, code and
/// demonstration items (any other item is a failure: importers make only
/// these).
pub fn tree_spans(f: &File) -> Vec<Span> {
    let mut out = Vec::new();
    for item in &f.items {
        out.push(item.span());
        match item {
            Item::Use(_) => {}
            Item::Scene(s) => {
                out.extend(s.name.iter().map(|n| n.span));
                for e in &s.entries {
                    out.push(e.span());
                    if let SceneEntry::Object(o) = e {
                        out.extend([o.name.span, o.kind.span]);
                        for a in &o.attrs {
                            out.extend([a.span, a.name.span]);
                            match &a.value {
                                Some(Value::Vector(ns, s)) => {
                                    out.push(*s);
                                    out.extend(ns.iter().map(|n| n.span));
                                }
                                Some(v) => out.push(v.span()),
                                None => {}
                            }
                        }
                    }
                }
            }
            Item::Plan(p) => {
                out.extend(p.name.iter().map(|n| n.span));
                for s in &p.steps {
                    out.extend([s.span, s.number.span, s.action.span]);
                    out.extend(s.args.iter().map(|a| a.span));
                    if let Some(f) = &s.frames {
                        out.push(f.span);
                        out.extend(f.frames.iter().map(|n| n.span));
                    }
                }
            }
            Item::Code(c) => {
                out.extend(c.name.iter().map(|n| n.span));
                for s in &c.steps {
                    out.extend([s.span, s.number.span]);
                    for st in &s.body {
                        out.push(st.span());
                        match st {
                            Stmt::Let { name, value, .. } => {
                                out.push(name.span);
                                expr_spans(value, &mut out);
                            }
                            Stmt::Expr(e) => expr_spans(e, &mut out),
                        }
                    }
                }
            }
            Item::Demo(d) => {
                out.extend(d.name.iter().map(|n| n.span));
                for t in &d.steps {
                    out.extend([t.span, t.number.span]);
                    for a in t.start.iter().chain(&t.action).chain(&t.end) {
                        out.extend([a.span, a.predicate.span]);
                        out.extend(a.args.iter().map(|n| n.span));
                    }
                }
            }
            other => panic!("the importer made an unexpected item: {other:?}"),
        }
    }
    out
}

/// The spans of diagnostics and of their labels.
pub fn diagnostic_spans(ds: &[Diagnostic]) -> Vec<Span> {
    ds.iter()
        .flat_map(|d| std::iter::once(d.span).chain(d.labels.iter().map(|l| l.span)))
        .collect()
}

/// `s` lies inside `text` (named `name` in the message), on character
/// boundaries.
pub fn span_inside(name: &str, text: &str, s: Span) -> Result<(), String> {
    let (a, b) = (s.start as usize, s.end as usize);
    if a > b || b > text.len() || !text.is_char_boundary(a) || !text.is_char_boundary(b) {
        return Err(format!(
            "span {a}..{b} is not inside {name} (len {})",
            text.len()
        ));
    }
    Ok(())
}

/// Every span of the tree and of the diagnostics lies inside `text`, on
/// character boundaries (an import of one file).
pub fn check_spans(text: &str, p: &Parsed) -> Result<(), String> {
    tree_spans(&p.file)
        .into_iter()
        .chain(diagnostic_spans(&p.diagnostics))
        .try_for_each(|s| span_inside("the text", text, s))
}

/// Every span of the tree and of the diagnostics lies inside the file of
/// `sources` it names, on character boundaries (an import that reads
/// several files).
pub fn check_spans_in(sources: &SourceMap, p: &Parsed) -> Result<(), String> {
    tree_spans(&p.file)
        .into_iter()
        .chain(diagnostic_spans(&p.diagnostics))
        .try_for_each(|s| {
            let file = sources
                .get(s.file)
                .ok_or_else(|| format!("span in unknown file {:?}", s.file))?;
            span_inside(&file.name, &file.text, s)
        })
}
