//! The canonical formatter: syntax tree (and its comments) → text.
//!
//! Like gofmt, there is one canonical layout and no options. Formatting is
//! lossless for everything the tree keeps: `parse(format_file(f, &[])) == f`
//! for every tree the parser can produce, and formatting formatted text is a
//! fixpoint.
//!
//! # Canonical style
//!
//! * Items are separated by one blank line, except that consecutive `use`
//!   lines stay together. Indentation is two spaces per block level. There
//!   are no blank lines inside blocks, no trailing spaces, and the output
//!   ends with exactly one newline (an empty file formats to nothing).
//! * A block is `header {`, one line per entry, `}`; an empty block is
//!   `header {}` on one line. Blocks that are optional in the grammar are
//!   left out when empty: `kind a`, `a: block`, `action a(o)`.
//! * `use std::tabletop`
//! * `scene name {` with one entry per line: `frame robot`,
//!   `workspace from (x, y, z) to (x, y, z)`, `name: kind { attr: value, flag }`.
//! * `plan name {` with `1: pick "green cuboid" @frames(12, 18)` per step.
//! * `code name {` / `step 1 {` / one statement per line (`let p = f(a, "b")`,
//!   `moveto(p)`), never a `;`.
//! * `demo name {` / `t 1 {` / `start: a(x), not b(y)` / `action: f(x)` /
//!   `end: …` / `}`, always in that order; an empty `start` or `end` section
//!   and a missing action are left out.
//! * `kind name: parent { attrs }`, `relation name(a, b) alias top, t {` +
//!   one clause per line + `}`, `action name(o: object) { … }`,
//!   `primitive getpos(o: object, d: relation) -> pos { … }`,
//!   `predicate name(params) = expr`, `axiom name(params): expr`. A clause is
//!   `keyword: e1, e2`; a parameter `name: ty` or `name`.
//! * Names print bare when they are identifiers (ASCII letter or `_`, then
//!   ASCII letters, digits and `_`, and not a reserved word), otherwise as a
//!   string with the escapes `\"`, `\\`, `\n` and `\t`. String literals
//!   always print quoted; identifiers print as they are.
//! * Numbers print in their shortest form that reads back as the same
//!   `f64`: plain decimals (`0.05`, `-0.1`, `12`), and exponent form (`1e-7`,
//!   `1.5e21`) only below `1e-6` or from `1e21` up in magnitude. Values the
//!   parser cannot produce have no spelling: NaN prints as `0` and ±∞ as
//!   ±`f64::MAX`.
//! * Expressions print on one line with single spaces around binary
//!   operators, `not e`, `-e`, `forall a, b: t. body`, `f(a, b)`, `(a, b)`,
//!   and the fewest parentheses that reparse to the same tree: by
//!   precedence and associativity (`a - (b - c)`, `(a -> b) -> c`,
//!   `a -> b -> c`, `not x > 1`, `(not x) > 1`, `-(a + b)`), with
//!   comparisons and `<->` never chained, and a quantifier parenthesised
//!   unless it is the whole expression (of a clause, an argument, a tuple
//!   component) or the rightmost operand of a `->` chain that itself ends
//!   the expression, since its body extends as far right as possible:
//!   `(forall a. p(a)) and q`, `a -> forall b. q(b)`. One pair is kept
//!   although the grammar would not need it: in `a -> (forall x. p <-> q)
//!   <-> r` the body cannot take a second `<->`, so without the parentheses
//!   `<-> r` would still escape it, but the text would read as if it did not.
//!
//! Some trees have no spelling, and the parser never builds them: an empty
//! attribute vector, a tuple of fewer than two components, a quantifier
//! without variables, a negation of a number literal (`-1` is the literal),
//! an empty clause followed by another clause, an `Ident` whose text is not
//! an identifier. They are printed the obvious way, which does not reparse to
//! the same tree.
//!
//! # Comments
//!
//! Comments are not in the tree; they are put back from their byte spans.
//! Each is attached to a *line-level* node: an item, a scene entry, a plan
//! step, a code step or statement, a demo timestep or one of its section
//! lines, a clause — or a block's header line (`scene {`) or its closing
//! `}`. Walking the output in order, with a cursor over the comments sorted
//! by position:
//!
//! * a comment that starts on the same source line as the end of the line
//!   printed last (and before the next node) trails that line:
//!   `1: pick a  // why` (two spaces, then `//`);
//! * every other comment goes on its own line before the next line-level
//!   node, at that node's indentation; comments inside a node (in an
//!   expression, an attribute list, a header) move to before it; comments
//!   after the last node of a block go before its `}` at the block's inner
//!   indentation, and the ones after the last item at the end of the file;
//! * between top-level comments, and between a top-level comment and the
//!   item (or comment) after it, one blank line is kept if the source had
//!   at least one.
//!
//! Comments are printed as `//` and their text as stored. Because the
//! cursor only moves forwards, every comment is printed exactly once and in
//! source order, whatever the spans say.
//!
//! Whether two positions are on one line is a question about the source
//! text. [`format_source`] and [`format_file_with_source`] have it;
//! [`format_file`] does not, so there every comment goes on its own line
//! and no blank lines are kept around comments.

use crate::diagnostic::Diagnostic;
use crate::source::FileId;
use crate::syntax::ast::{
    Atom, Attr, BinOp, Clause, Code, CodeExpr, CodeStep, Demo, Expr, File, Item, Name, ObjectDecl,
    Param, Plan, PlanStep, Quantifier, Scene, SceneEntry, Stmt, Timestep, UnOp, Value,
};
use crate::syntax::{parse, Comment};

/// Words the grammar never reads as identifiers.
const RESERVED: &[&str] = &[
    "not", "and", "or", "true", "false", "let", "forall", "exists",
];

/// Format a parsed file. Without the source text, line breaks around
/// comments are unknown: every comment is placed on its own line (see the
/// module documentation). Prefer [`format_file_with_source`] when the text
/// is at hand.
pub fn format_file(file: &File, comments: &[Comment]) -> String {
    Printer::new(comments, None).file(file)
}

/// Format a parsed file, using the text it was parsed from (the spans of
/// `file` and `comments` index into `source`) to keep trailing comments on
/// their line and blank lines around top-level comments.
pub fn format_file_with_source(file: &File, comments: &[Comment], source: &str) -> String {
    Printer::new(comments, Some(source)).file(file)
}

/// Parse `text` (as `FileId(0)`) and format it. If parsing reports any
/// error, all of its diagnostics are returned instead.
pub fn format_source(text: &str) -> Result<String, Vec<Diagnostic>> {
    let parsed = parse(FileId(0), text);
    if parsed.has_errors() {
        return Err(parsed.diagnostics);
    }
    Ok(format_file_with_source(
        &parsed.file,
        &parsed.comments,
        text,
    ))
}

// ---------------------------------------------------------------- atoms of text

/// Whether `s` is read by the grammar as an identifier.
pub fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    let first_ok = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
    first_ok && chars.all(|c| c.is_ascii_alphanumeric() || c == '_') && !RESERVED.contains(&s)
}

/// A string literal for `s`.
fn quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn name(n: &Name) -> String {
    if is_identifier(&n.value) {
        n.value.clone()
    } else {
        quote(&n.value)
    }
}

/// `" name"` or nothing.
fn opt_name(n: Option<&Name>) -> String {
    n.map(|n| format!(" {}", name(n))).unwrap_or_default()
}

/// The shortest spelling of `v` that the grammar reads back as `v`.
fn number(v: f64) -> String {
    let v = if v.is_nan() {
        0.0
    } else if v.is_infinite() {
        f64::MAX.copysign(v)
    } else {
        v
    };
    let a = v.abs();
    if a != 0.0 && !(1e-6..1e21).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn join<T>(xs: &[T], f: impl Fn(&T) -> String) -> String {
    xs.iter().map(f).collect::<Vec<_>>().join(", ")
}

fn param(p: &Param) -> String {
    match &p.ty {
        Some(t) => format!("{}: {}", p.name.name, t.name),
        None => p.name.name.clone(),
    }
}

fn params(ps: &[Param]) -> String {
    format!("({})", join(ps, param))
}

fn value(v: &Value) -> String {
    match v {
        Value::Number(n) => number(n.value),
        Value::Vector(ns, _) => format!("({})", join(ns, |n| number(n.value))),
        Value::Name(n) => name(n),
        Value::List(vs, _) => format!("[{}]", join(vs, value)),
    }
}

fn attr(a: &Attr) -> String {
    match &a.value {
        Some(v) => format!("{}: {}", a.name.name, value(v)),
        None => a.name.name.clone(),
    }
}

/// `" { a: 1, flag }"`, or nothing when there are no attributes.
fn attr_block(attrs: &[Attr]) -> String {
    if attrs.is_empty() {
        String::new()
    } else {
        format!(" {{ {} }}", join(attrs, attr))
    }
}

fn atom(a: &Atom) -> String {
    format!(
        "{}{}({})",
        if a.negated { "not " } else { "" },
        a.predicate.name,
        join(&a.args, name)
    )
}

fn code_expr(e: &CodeExpr) -> String {
    match e {
        CodeExpr::Call { callee, args, .. } => {
            format!("{}({})", callee.name, join(args, code_expr))
        }
        CodeExpr::Ident(i) => i.name.clone(),
        CodeExpr::Str(n) => quote(&n.value),
        CodeExpr::Number(n) => number(n.value),
    }
}

fn stmt(s: &Stmt) -> String {
    match s {
        Stmt::Let { name, value, .. } => format!("let {} = {}", name.name, code_expr(value)),
        Stmt::Expr(e) => code_expr(e),
    }
}

fn clause(c: &Clause) -> String {
    if c.exprs.is_empty() {
        format!("{}:", c.keyword.name)
    } else {
        format!("{}: {}", c.keyword.name, join(&c.exprs, expr))
    }
}

// ---------------------------------------------------------------- expressions

/// An expression on one line, with the fewest parentheses that reparse to
/// the same tree.
pub fn expr(e: &Expr) -> String {
    let mut out = String::new();
    write_expr(&mut out, e, 0, true, true);
    out
}

/// How tightly `e` binds when printed bare (see [`BinOp::precedence`]).
fn level(e: &Expr) -> u8 {
    match e {
        Expr::Quant { .. } => 0,
        Expr::Binary { op, .. } => op.precedence(),
        Expr::Unary { op: UnOp::Not, .. } => 5,
        Expr::Unary { op: UnOp::Neg, .. } => 9,
        Expr::Number(_)
        | Expr::Bool(..)
        | Expr::Var(_)
        | Expr::Str(_)
        | Expr::Call { .. }
        | Expr::Tuple(..) => 10,
    }
}

/// The weakest levels the grammar accepts bare as the left and right
/// operand of `op`: `or`/`and`/arithmetic lean left, `->` leans right,
/// `<->` and comparisons take neither side at their own level.
fn operand_levels(op: BinOp) -> (u8, u8) {
    let p = op.precedence();
    match op {
        BinOp::Implies => (p + 1, p),
        BinOp::Iff | BinOp::Eq | BinOp::Ne | BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge => {
            (p + 1, p + 1)
        }
        BinOp::Or | BinOp::And | BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div => (p, p + 1),
    }
}

/// Print `e` where the grammar accepts bare expressions of level `min` and
/// up; a quantifier is accepted bare only where the grammar admits one
/// (`quant_ok`) and nothing follows it in the expression (`tail`).
fn write_expr(out: &mut String, e: &Expr, min: u8, quant_ok: bool, tail: bool) {
    let paren = match e {
        Expr::Quant { .. } => !(quant_ok && tail),
        _ => level(e) < min,
    };
    if paren {
        out.push('(');
        write_bare(out, e, true);
        out.push(')');
    } else {
        write_bare(out, e, tail);
    }
}

fn write_list(out: &mut String, es: &[Expr]) {
    for (i, e) in es.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        write_expr(out, e, 0, true, true);
    }
}

fn write_bare(out: &mut String, e: &Expr, tail: bool) {
    match e {
        Expr::Number(n) => out.push_str(&number(n.value)),
        Expr::Bool(b, _) => out.push_str(if *b { "true" } else { "false" }),
        Expr::Var(i) => out.push_str(&i.name),
        Expr::Str(n) => out.push_str(&quote(&n.value)),
        Expr::Call { callee, args, .. } => {
            out.push_str(&callee.name);
            out.push('(');
            write_list(out, args);
            out.push(')');
        }
        Expr::Tuple(items, _) => {
            out.push('(');
            write_list(out, items);
            out.push(')');
        }
        Expr::Unary { op, operand, .. } => {
            let min = match op {
                UnOp::Not => {
                    out.push_str("not ");
                    5
                }
                UnOp::Neg => {
                    out.push('-');
                    9
                }
            };
            write_expr(out, operand, min, false, tail);
        }
        Expr::Binary { op, lhs, rhs, .. } => {
            let (l, r) = operand_levels(*op);
            write_expr(out, lhs, l, false, false);
            out.push(' ');
            out.push_str(op.symbol());
            out.push(' ');
            write_expr(out, rhs, r, *op == BinOp::Implies, tail);
        }
        Expr::Quant {
            quantifier,
            vars,
            body,
            ..
        } => {
            out.push_str(match quantifier {
                Quantifier::Forall => "forall ",
                Quantifier::Exists => "exists ",
            });
            out.push_str(&join(vars, param));
            out.push_str(". ");
            write_expr(out, body, 0, true, tail);
        }
    }
}

// ---------------------------------------------------------------- where nodes end

// Spans of rules that end in an optional or repeated part run on over the
// whitespace and comments after the node (pest skips trivia before trying
// the optional part). So a node's end is taken from its last token, whose
// span is exact; a closing `)` or `}` after it may be missed, which only
// means a comment just before it counts as after the node.

/// End of the last token of an expression.
fn expr_end(mut e: &Expr) -> u32 {
    loop {
        match e {
            Expr::Binary { rhs, .. } => e = rhs,
            Expr::Unary { operand, .. } => e = operand,
            Expr::Quant { body, .. } => e = body,
            other => return other.span().end,
        }
    }
}

fn param_end(p: &Param) -> u32 {
    p.ty.as_ref().map_or(p.name.span.end, |t| t.span.end)
}

fn params_end(ps: &[Param], otherwise: u32) -> u32 {
    ps.last().map_or(otherwise, param_end).max(otherwise)
}

fn clause_end(c: &Clause) -> u32 {
    c.exprs.last().map_or(c.keyword.span.end, expr_end)
}

/// End of a node that ends in an optional attribute block.
fn attrs_end(attrs: &[Attr], span_end: u32, otherwise: u32) -> u32 {
    if attrs.is_empty() {
        otherwise
    } else {
        span_end
    }
}

// ---------------------------------------------------------------- the printer

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LineKind {
    Node,
    Comment,
    Blank,
}

#[derive(Debug)]
struct Line {
    indent: usize,
    text: String,
    /// A trailing comment's text (after `//`).
    trailing: Option<String>,
    kind: LineKind,
}

struct Printer<'a> {
    source: Option<&'a str>,
    /// Sorted by start.
    comments: Vec<&'a Comment>,
    /// The next comment to print.
    next: usize,
    lines: Vec<Line>,
    /// Source end of the node printed on the last line, while a comment may
    /// still trail that line.
    trail_from: Option<u32>,
    /// Where blank lines before the next comment or item are counted from:
    /// the end of what was printed last.
    anchor: Option<u32>,
    /// Between two `use` items: no blank lines at all.
    no_blank: bool,
}

impl<'a> Printer<'a> {
    fn new(comments: &'a [Comment], source: Option<&'a str>) -> Printer<'a> {
        let mut sorted: Vec<&Comment> = comments.iter().collect();
        sorted.sort_by_key(|c| c.span.start);
        Printer {
            source,
            comments: sorted,
            next: 0,
            lines: Vec::new(),
            trail_from: None,
            anchor: None,
            no_blank: false,
        }
    }

    fn gap(&self, from: u32, to: u32) -> Option<&'a str> {
        self.source?.get(from as usize..to as usize)
    }

    fn same_line(&self, from: u32, to: u32) -> bool {
        self.gap(from, to).is_some_and(|g| !g.contains('\n'))
    }

    fn blank_between(&self, from: u32, to: u32) -> bool {
        self.gap(from, to)
            .is_some_and(|g| g.matches('\n').nth(1).is_some())
    }

    fn peek(&self) -> Option<&'a Comment> {
        self.comments.get(self.next).copied()
    }

    fn last_kind(&self) -> Option<LineKind> {
        self.lines.last().map(|l| l.kind)
    }

    fn blank(&mut self) {
        if matches!(self.last_kind(), Some(LineKind::Node | LineKind::Comment)) {
            self.lines.push(Line {
                indent: 0,
                text: String::new(),
                trailing: None,
                kind: LineKind::Blank,
            });
        }
        self.trail_from = None;
    }

    /// At top level, keep one blank line before `at` if the source has one
    /// since what was printed last.
    fn keep_blank(&mut self, at: u32) {
        if self.no_blank {
            return;
        }
        if let Some(a) = self.anchor {
            if self.blank_between(a, at) {
                self.blank();
            }
        }
    }

    /// Attach the next comment to the last line if it starts on the source
    /// line where that line's node ended, and before `bound`.
    fn take_trailing(&mut self, bound: u32) {
        let Some(from) = self.trail_from.take() else {
            return;
        };
        let Some(c) = self.peek() else { return };
        let start = c.span.start;
        if start >= from && start < bound && self.same_line(from, start) && !c.text.contains('\n') {
            if let Some(line) = self.lines.last_mut() {
                line.trailing = Some(c.text.trim_end().to_string());
                self.next += 1;
                self.anchor = Some(c.span.end);
            }
        }
    }

    /// Print every comment that starts before `threshold` on its own line.
    fn own_lines(&mut self, threshold: u32, indent: usize) {
        while let Some(c) = self.peek() {
            if c.span.start >= threshold {
                break;
            }
            if indent == 0 {
                self.keep_blank(c.span.start);
            }
            for piece in c.text.split('\n') {
                self.lines.push(Line {
                    indent,
                    text: format!("//{}", piece.trim_end()),
                    trailing: None,
                    kind: LineKind::Comment,
                });
            }
            self.next += 1;
            self.anchor = Some(c.span.end);
            self.trail_from = None;
        }
    }

    /// Push a node's line; returns its index.
    fn push_node(&mut self, indent: usize, start: Option<u32>, end: u32, text: String) -> usize {
        if let (0, Some(s), Some(LineKind::Comment)) = (indent, start, self.last_kind()) {
            self.keep_blank(s);
        }
        self.lines.push(Line {
            indent,
            text,
            trailing: None,
            kind: LineKind::Node,
        });
        self.trail_from = Some(end);
        self.anchor = Some(end);
        self.lines.len() - 1
    }

    /// A node printed on one line, spanning `start..end` in the source.
    fn leaf(&mut self, indent: usize, start: u32, end: u32, text: String) {
        self.take_trailing(start);
        self.own_lines(end, indent);
        self.push_node(indent, Some(start), end, text);
    }

    /// The header line of a block (`text` ends in `{`); the header's last
    /// token ends at `header_end`. Returns the line, for [`Printer::close`].
    fn open(&mut self, indent: usize, start: u32, header_end: u32, text: String) -> usize {
        self.take_trailing(start);
        self.own_lines(header_end, indent);
        self.push_node(indent, Some(start), header_end, text)
    }

    /// The `}` of the block opened at line `open`, ending at `end`.
    fn close(&mut self, indent: usize, end: u32, open: usize) {
        self.take_trailing(end);
        self.own_lines(end, indent + 1);
        let empty = self.lines.len() == open + 1;
        match self.lines.get_mut(open) {
            Some(line) if empty && line.trailing.is_none() => {
                line.text.push('}');
                self.trail_from = Some(end);
                self.anchor = Some(end);
            }
            _ => {
                self.push_node(indent, None, end, "}".to_string());
            }
        }
    }

    fn file(mut self, file: &File) -> String {
        let mut prev_use = false;
        for (i, item) in file.items.iter().enumerate() {
            self.take_trailing(item.span().start);
            let is_use = matches!(item, Item::Use(_));
            self.no_blank = prev_use && is_use;
            if i > 0 && !self.no_blank {
                self.blank();
            }
            self.item(item);
            prev_use = is_use;
        }
        self.no_blank = false;
        self.take_trailing(u32::MAX);
        self.own_lines(u32::MAX, 0);
        self.render()
    }

    fn render(&self) -> String {
        let mut out = String::new();
        for line in &self.lines {
            if line.kind != LineKind::Blank {
                for _ in 0..line.indent {
                    out.push_str("  ");
                }
                out.push_str(line.text.trim_end());
                if let Some(t) = &line.trailing {
                    out.push_str("  //");
                    out.push_str(t);
                }
            }
            out.push('\n');
        }
        out
    }

    // ------------------------------------------------------------ items

    /// One top-level item in canonical form: one arm per kind of item.
    fn item(&mut self, item: &Item) {
        match item {
            Item::Use(u) => self.leaf(
                0,
                u.span.start,
                u.span.end,
                format!("use {}", u.path_string()),
            ),
            Item::Scene(s) => self.scene(s),
            Item::Plan(p) => self.plan(p),
            Item::Code(c) => self.code(c),
            Item::Demo(d) => self.demo(d),
            Item::Kind(k) => {
                let head_end = k.parent.as_ref().unwrap_or(&k.name).span.end;
                let parent = k
                    .parent
                    .as_ref()
                    .map(|p| format!(": {}", p.name))
                    .unwrap_or_default();
                self.leaf(
                    0,
                    k.span.start,
                    attrs_end(&k.attrs, k.span.end, head_end),
                    format!("kind {}{}{}", k.name.name, parent, attr_block(&k.attrs)),
                );
            }
            Item::Robot(r) => self.leaf(
                0,
                r.span.start,
                attrs_end(&r.attrs, r.span.end, r.name.span.end),
                format!("robot {}{}", r.name.name, attr_block(&r.attrs)),
            ),
            Item::Relation(r) => {
                let head_end = r
                    .aliases
                    .last()
                    .map_or(params_end(&r.params, r.name.span.end), |a| a.span.end);
                let aliases = if r.aliases.is_empty() {
                    String::new()
                } else {
                    format!(" alias {}", join(&r.aliases, |a| a.name.clone()))
                };
                let head = format!("relation {}{}{}", r.name.name, params(&r.params), aliases);
                self.clause_item(r.span.start, head_end, r.span.end, head, &r.clauses, true);
            }
            Item::Action(a) => {
                let head = format!("action {}{}", a.name.name, params(&a.params));
                let head_end = params_end(&a.params, a.name.span.end);
                self.clause_item(a.span.start, head_end, a.span.end, head, &a.clauses, false);
            }
            Item::Primitive(p) => {
                let ret = p
                    .ret
                    .as_ref()
                    .map(|r| format!(" -> {}", r.name))
                    .unwrap_or_default();
                let head = format!("primitive {}{}{}", p.name.name, params(&p.params), ret);
                let head_end = p
                    .ret
                    .as_ref()
                    .map_or(params_end(&p.params, p.name.span.end), |r| r.span.end);
                self.clause_item(p.span.start, head_end, p.span.end, head, &p.clauses, false);
            }
            Item::Predicate(p) => {
                let mut text = format!("predicate {}{}", p.name.name, params(&p.params));
                if let Some(d) = &p.definition {
                    text.push_str(" = ");
                    text.push_str(&expr(d));
                }
                let end = p
                    .definition
                    .as_ref()
                    .map_or(params_end(&p.params, p.name.span.end), expr_end);
                self.leaf(0, p.span.start, end, text);
            }
            Item::Axiom(a) => self.leaf(
                0,
                a.span.start,
                expr_end(&a.body),
                format!(
                    "axiom {}{}: {}",
                    a.name.name,
                    params(&a.params),
                    expr(&a.body)
                ),
            ),
        }
    }

    /// A declaration with a clause block; the block is left out when it is
    /// empty and `always_block` is false.
    fn clause_item(
        &mut self,
        start: u32,
        head_end: u32,
        end: u32,
        head: String,
        clauses: &[Clause],
        always_block: bool,
    ) {
        if clauses.is_empty() && !always_block {
            self.leaf(0, start, head_end, head);
            return;
        }
        let open = self.open(0, start, head_end, format!("{head} {{"));
        for c in clauses {
            self.leaf(1, c.keyword.span.start, clause_end(c), clause(c));
        }
        self.close(0, end, open);
    }

    /// Where a block item's header ends: after its name, or its keyword.
    fn block_head_end(start: u32, keyword: &str, n: Option<&Name>) -> u32 {
        n.map_or(
            start.saturating_add(u32::try_from(keyword.len()).unwrap_or(0)),
            |n| n.span.end,
        )
    }

    fn scene(&mut self, s: &Scene) {
        let head_end = Self::block_head_end(s.span.start, "scene", s.name.as_ref());
        let open = self.open(
            0,
            s.span.start,
            head_end,
            format!("scene{} {{", opt_name(s.name.as_ref())),
        );
        for e in &s.entries {
            match e {
                SceneEntry::Frame(i) => {
                    self.leaf(1, i.span.start, i.span.end, format!("frame {}", i.name));
                }
                SceneEntry::Workspace { min, max, span } => {
                    let v = |ns: &[crate::syntax::ast::Number; 3]| join(ns, |n| number(n.value));
                    self.leaf(
                        1,
                        span.start,
                        span.end,
                        format!("workspace from ({}) to ({})", v(min), v(max)),
                    );
                }
                SceneEntry::Object(o) => self.object(o),
                SceneEntry::Feature(f) => self.leaf(
                    1,
                    f.span.start,
                    f.span.end,
                    if f.attrs.is_empty() {
                        format!("feature {} {{}}", name(&f.name))
                    } else {
                        format!("feature {}{}", name(&f.name), attr_block(&f.attrs))
                    },
                ),
            }
        }
        self.close(0, s.span.end, open);
    }

    fn object(&mut self, o: &ObjectDecl) {
        self.leaf(
            1,
            o.span.start,
            attrs_end(&o.attrs, o.span.end, o.kind.span.end),
            format!("{}: {}{}", name(&o.name), o.kind.name, attr_block(&o.attrs)),
        );
    }

    fn plan(&mut self, p: &Plan) {
        let head_end = Self::block_head_end(p.span.start, "plan", p.name.as_ref());
        let open = self.open(
            0,
            p.span.start,
            head_end,
            format!("plan{} {{", opt_name(p.name.as_ref())),
        );
        for s in &p.steps {
            self.plan_step(s);
        }
        self.close(0, p.span.end, open);
    }

    fn plan_step(&mut self, s: &PlanStep) {
        let mut text = format!("{}: {}", s.number.value, s.action.name);
        for a in &s.args {
            text.push(' ');
            text.push_str(&name(a));
        }
        if let Some(f) = &s.frames {
            text.push_str(&format!(
                " @frames({})",
                join(&f.frames, |n| n.value.to_string())
            ));
        }
        let end = match (&s.frames, s.args.last()) {
            (Some(f), _) => f.span.end,
            (None, Some(a)) => a.span.end,
            (None, None) => s.action.span.end,
        };
        self.leaf(1, s.span.start, end, text);
    }

    fn code(&mut self, c: &Code) {
        let head_end = Self::block_head_end(c.span.start, "code", c.name.as_ref());
        let open = self.open(
            0,
            c.span.start,
            head_end,
            format!("code{} {{", opt_name(c.name.as_ref())),
        );
        for s in &c.steps {
            self.code_step(s);
        }
        self.close(0, c.span.end, open);
    }

    fn code_step(&mut self, s: &CodeStep) {
        let open = self.open(
            1,
            s.span.start,
            s.number.span.end,
            format!("step {} {{", s.number.value),
        );
        for st in &s.body {
            let span = st.span();
            self.leaf(2, span.start, span.end, stmt(st));
        }
        self.close(1, s.span.end, open);
    }

    fn demo(&mut self, d: &Demo) {
        let head_end = Self::block_head_end(d.span.start, "demo", d.name.as_ref());
        let open = self.open(
            0,
            d.span.start,
            head_end,
            format!("demo{} {{", opt_name(d.name.as_ref())),
        );
        for t in &d.steps {
            self.timestep(t);
        }
        self.close(0, d.span.end, open);
    }

    fn timestep(&mut self, t: &Timestep) {
        let open = self.open(
            1,
            t.span.start,
            t.number.span.end,
            format!("t {} {{", t.number.value),
        );
        self.section("start", &t.start);
        if let Some(a) = &t.action {
            self.section("action", std::slice::from_ref(a));
        }
        self.section("end", &t.end);
        self.close(1, t.span.end, open);
    }

    /// One section line of a timestep; its source extent is that of its atoms.
    fn section(&mut self, keyword: &str, atoms: &[Atom]) {
        let (Some(first), Some(last)) = (atoms.first(), atoms.last()) else {
            return;
        };
        self.leaf(
            2,
            first.span.start,
            last.span.end,
            format!("{keyword}: {}", join(atoms, atom)),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::Span;
    use crate::syntax::ast::{Ident, Number as Num};

    /// Format and check that the output is a fixpoint and keeps the tree.
    fn fmt(src: &str) -> String {
        let out = match format_source(src) {
            Ok(o) => o,
            Err(d) => panic!("{src:?} does not parse: {d:#?}"),
        };
        let again = format_source(&out).unwrap_or_else(|d| panic!("{out:?}: {d:#?}"));
        assert_eq!(again, out, "not a fixpoint");
        assert_eq!(
            parse(FileId(0), &out).file,
            parse(FileId(0), src).file,
            "the tree changed:\n{out}"
        );
        let texts = |s: &str| -> Vec<String> {
            parse(FileId(0), s)
                .comments
                .into_iter()
                .map(|c| c.text)
                .collect()
        };
        assert_eq!(texts(&out), texts(src), "comments changed:\n{out}");
        out
    }

    #[track_caller]
    fn check(src: &str, expected: &str) {
        assert_eq!(fmt(src), expected);
    }

    /// The expression of `axiom a(): …`, formatted.
    #[track_caller]
    fn check_expr(src: &str, expected: &str) {
        let out = fmt(&format!("axiom a(): {src}"));
        assert_eq!(out, format!("axiom a(): {expected}\n"), "{src}");
    }

    #[test]
    fn use_lines_group_and_items_separate() {
        check(
            "use std::tabletop   use   std::video2demo\nkind a kind b\nuse x",
            "use std::tabletop\nuse std::video2demo\n\nkind a\n\nkind b\n\nuse x\n",
        );
    }

    #[test]
    fn scene() {
        check(
            "scene  {frame robot workspace from(0,-0.5,0)to(1.0,0.50,0.8)\n\
             \"green cuboid\":cuboid{color:green,at:(0.07,-0.54,0.03),closed,}\n\
             \"green_cuboid\": cuboid {} b: box { mass: -2, label: \"two words\" } }",
            "scene {\n  frame robot\n  workspace from (0, -0.5, 0) to (1, 0.5, 0.8)\n  \
             \"green cuboid\": cuboid { color: green, at: (0.07, -0.54, 0.03), closed }\n  \
             green_cuboid: cuboid\n  b: box { mass: -2, label: \"two words\" }\n}\n",
        );
        check("scene \"my scene\" { }", "scene \"my scene\" {}\n");
        check("scene s{}", "scene s {}\n");
        check(
            "scene { \"not\": block \"a\\\"b\\\\c\\td\\n\": block x: k { v: (1) } }",
            "scene {\n  \"not\": block\n  \"a\\\"b\\\\c\\td\\n\": block\n  x: k { v: (1) }\n}\n",
        );
    }

    #[test]
    fn plan() {
        check(
            "plan stack{1:pick red_block@frames(12,18,) 2 : place \"red_block\" on_top_of \"blue block\"\n3: home @frames() 4: wait}",
            "plan stack {\n  1: pick red_block @frames(12, 18)\n  \
             2: place red_block on_top_of \"blue block\"\n  3: home @frames()\n  4: wait\n}\n",
        );
    }

    #[test]
    fn code() {
        check(
            "code stack { step 1 { moveto(getpos(red_block)); pick() } step 2 { let p = getpos(\"blue block\", top,); moveto( p ) place(-0.5, 1e-7, \"a\\\"\") x; } step 3 {} }",
            "code stack {\n  step 1 {\n    moveto(getpos(red_block))\n    pick()\n  }\n  \
             step 2 {\n    let p = getpos(\"blue block\", top)\n    moveto(p)\n    \
             place(-0.5, 1e-7, \"a\\\"\")\n    x\n  }\n  step 3 {}\n}\n",
        );
    }

    #[test]
    fn demo() {
        check(
            "demo kitchen { t 1 { end: human_is_holding(plate) action: serve(curry, \"slow cooker\") start: human_is_holding(plate), not is_empty(plate), } t 2 { start: action: wait() } t 3 {} }",
            "demo kitchen {\n  t 1 {\n    start: human_is_holding(plate), not is_empty(plate)\n    \
             action: serve(curry, \"slow cooker\")\n    end: human_is_holding(plate)\n  }\n  \
             t 2 {\n    action: wait()\n  }\n  t 3 {}\n}\n",
        );
    }

    #[test]
    fn declarations() {
        check(
            "kind cuboid : block { size: (0.04, 0.08, 0.06), stackable } kind block {}",
            "kind cuboid: block { size: (0.04, 0.08, 0.06), stackable }\n\nkind block\n",
        );
        check(
            "relation on_top_of(a, b) alias top, t2 { target: (x(b), y(b), top(b)) holds: a, b requires: }",
            "relation on_top_of(a, b) alias top, t2 {\n  target: (x(b), y(b), top(b))\n  \
             holds: a, b\n  requires:\n}\n",
        );
        check("relation r() {}", "relation r() {}\n");
        check(
            "action pick(o: object) { pre: clear(o) effect: holding(o) } action wait() {}",
            "action pick(o: object) {\n  pre: clear(o)\n  effect: holding(o)\n}\n\naction wait()\n",
        );
        check(
            "primitive getpos(o: object, d: relation) -> pos primitive p(a) { requires: a }",
            "primitive getpos(o: object, d: relation) -> pos\n\nprimitive p(a) {\n  requires: a\n}\n",
        );
        check(
            "predicate holding(o: object)\npredicate clear(b: object) = forall a. not on_top_of(a, b)",
            "predicate holding(o: object)\n\npredicate clear(b: object) = forall a. not on_top_of(a, b)\n",
        );
        check(
            "axiom left_right(a, b): is_left_of(a, b) <-> is_right_of(b, a)",
            "axiom left_right(a, b): is_left_of(a, b) <-> is_right_of(b, a)\n",
        );
    }

    #[test]
    fn precedence() {
        check_expr("(a or b) and c", "(a or b) and c");
        check_expr("a or (b and c)", "a or b and c");
        check_expr("(a and b) or c", "a and b or c");
        check_expr("a - (b - c)", "a - (b - c)");
        check_expr("(a - b) - c", "a - b - c");
        check_expr("a * (b + c) / d", "a * (b + c) / d");
        check_expr("a -> b -> c", "a -> b -> c");
        check_expr("a -> (b -> c)", "a -> b -> c");
        check_expr("(a -> b) -> c", "(a -> b) -> c");
        check_expr("(a <-> b) <-> c", "(a <-> b) <-> c");
        check_expr("a -> (b <-> c)", "a -> (b <-> c)");
        check_expr("(a < b) == c", "(a < b) == c");
        check_expr("not (x > 1)", "not x > 1");
        check_expr("(not x) > 1", "(not x) > 1");
        check_expr("not (a and b)", "not (a and b)");
        check_expr("not not a and b", "not not a and b");
        check_expr("-(a + b)", "-(a + b)");
        check_expr("- a * b", "-a * b");
        check_expr("-(a * b)", "-(a * b)");
        check_expr("- - a", "--a");
        check_expr("a - - b", "a - -b");
        check_expr("x * - 2 - -(3)", "x * -2 - -3");
        check_expr("-(not a)", "-(not a)");
    }

    #[test]
    fn quantifiers() {
        check_expr("(forall a. p(a)) and q", "(forall a. p(a)) and q");
        check_expr("q and (forall a. p(a))", "q and (forall a. p(a))");
        check_expr("forall a. (p(a) and q)", "forall a. p(a) and q");
        check_expr(
            "forall a, b: t. exists c. r(a, b, c)",
            "forall a, b: t. exists c. r(a, b, c)",
        );
        check_expr("a -> forall b. q(b)", "a -> forall b. q(b)");
        check_expr("a -> b -> (exists c. q(c))", "a -> b -> exists c. q(c)");
        check_expr("(a -> forall b. q(b)) <-> c", "a -> (forall b. q(b)) <-> c");
        check_expr("c <-> (a -> forall b. q(b))", "c <-> a -> forall b. q(b)");
        check_expr("not (forall a. p(a))", "not (forall a. p(a))");
        check_expr(
            "f(forall a. p(a), (exists b. q(b)))",
            "f(forall a. p(a), exists b. q(b))",
        );
        check_expr("((forall a. p), 1)", "(forall a. p, 1)");
        check_expr(
            "forall a. (forall b. p) or q",
            "forall a. (forall b. p) or q",
        );
    }

    #[test]
    fn literals() {
        check_expr(
            "f(true, false, \"a b\", \"x\\\\y\")",
            "f(true, false, \"a b\", \"x\\\\y\")",
        );
        check_expr(
            "0.10 + 1E3 + 1.5e+2 + 0.0000001 + 2e21 + -0.0",
            "0.1 + 1000 + 150 + 1e-7 + 2e21 + -0",
        );
        check_expr("(a, b, (c, d))", "(a, b, (c, d))");
        assert_eq!(number(f64::NAN), "0");
        assert_eq!(number(f64::INFINITY), format!("{:e}", f64::MAX));
        assert_eq!(number(5e-324), "5e-324");
        assert_eq!(number(123456.789), "123456.789");
    }

    #[test]
    fn names() {
        for (value, printed) in [
            ("green_cuboid", "green_cuboid"),
            ("green cuboid", "\"green cuboid\""),
            ("_x9", "_x9"),
            ("9x", "\"9x\""),
            ("and", "\"and\""),
            ("notx", "notx"),
            ("", "\"\""),
            ("é", "\"é\""),
        ] {
            let n = Name {
                value: value.to_string(),
                span: Span::default(),
            };
            assert_eq!(name(&n), printed);
        }
    }

    #[test]
    fn comments_leading_trailing_and_block_ends() {
        check(
            "// file header\n\n// about a\nkind a // trailing a\n// about b\nkind b\n// the end\n",
            "// file header\n\n// about a\nkind a  // trailing a\n\n// about b\nkind b\n// the end\n",
        );
        check(
            "scene s { // header\n// lead\nframe a // trail\n// block end\n} // after\n\n\n// eof",
            "scene s {  // header\n  // lead\n  frame a  // trail\n  // block end\n}  // after\n\n// eof\n",
        );
        check("scene {} // c\nkind a", "scene {}  // c\n\nkind a\n");
        check("scene { // c\n}", "scene {  // c\n}\n");
        check("scene {\n// c\n}", "scene {\n  // c\n}\n");
    }

    #[test]
    fn comments_inside_nodes_move_before_them() {
        check(
            "scene { a: block { // in attrs\n color: red } }",
            "scene {\n  // in attrs\n  a: block { color: red }\n}\n",
        );
        check(
            "relation r(a) { holds: a // one\n and b // two\n requires: c }",
            "relation r(a) {\n  // one\n  holds: a and b  // two\n  requires: c\n}\n",
        );
        check("axiom a(): x // in\n or y", "// in\naxiom a(): x or y\n");
        check(
            "plan { 1: pick // why\n a 2: place }",
            "plan {\n  // why\n  1: pick a\n  2: place\n}\n",
        );
        check(
            "demo { t 1 { // hdr\n start: a() // s\n // before action\n action: f() end: // e\n g() } }",
            "demo {\n  t 1 {  // hdr\n    start: a()  // s\n    // before action\n    action: f()  // e\n    end: g()\n  }\n}\n",
        );
        check(
            "code { step 1 { let p = f(a, // x\n b); g() // y\n } // z\n}",
            "code {\n  step 1 {\n    // x\n    let p = f(a, b)\n    g()  // y\n  }  // z\n}\n",
        );
    }

    #[test]
    fn comments_between_uses() {
        check(
            "use a\n\n// about b\n\nuse b\nuse c // c\nkind k",
            "use a\n// about b\nuse b\nuse c  // c\n\nkind k\n",
        );
    }

    #[test]
    fn comments_without_source_go_on_their_own_lines() {
        let src = "kind a // t\n// l\nkind b\n";
        let p = parse(FileId(0), src);
        assert_eq!(
            format_file(&p.file, &p.comments),
            "kind a\n\n// t\n// l\nkind b\n"
        );
    }

    #[test]
    fn statements_never_use_semicolons() {
        check(
            "code{step 1{a;b;c}}",
            "code {\n  step 1 {\n    a\n    b\n    c\n  }\n}\n",
        );
    }

    #[test]
    fn empty_file_and_errors() {
        assert_eq!(format_file(&File::default(), &[]), "");
        assert!(format_source("scene {").is_err());
        assert!(format_source("").is_err());
    }

    #[test]
    fn trees_built_by_hand() {
        let id = |s: &str| Ident {
            name: s.to_string(),
            span: Span::default(),
        };
        let num = |v: f64| {
            Expr::Number(Num {
                value: v,
                span: Span::default(),
            })
        };
        let e = Expr::Binary {
            op: BinOp::Sub,
            lhs: Box::new(num(-1.0)),
            rhs: Box::new(Expr::Binary {
                op: BinOp::Sub,
                lhs: Box::new(Expr::Var(id("b"))),
                rhs: Box::new(num(-0.5)),
                span: Span::default(),
            }),
            span: Span::default(),
        };
        assert_eq!(expr(&e), "-1 - (b - -0.5)");
    }

    #[test]
    fn the_stdlib_formats_to_a_fixpoint() {
        for src in [
            include_str!("../../stdlib/tabletop.grasp"),
            include_str!("../../stdlib/video2demo.grasp"),
        ] {
            let out = fmt(src);
            assert!(!out.contains(" \n") && out.ends_with('\n') && !out.ends_with("\n\n"));
        }
    }
}
