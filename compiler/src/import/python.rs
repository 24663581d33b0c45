//! A reader for the Python subset of primitive code (grammar:
//! `grammar/python.pest`). The code is parsed, never executed.
//!
//! Role: one line of Python-like text → a small tree ([`PyStmt`],
//! [`PyExpr`]) whose spans point into the *imported file*: the caller passes
//! a `locate` function that maps a byte range of the line to a [`Span`]
//! (for LongVIL through [`super::json::JsonString::source_span`], so escapes
//! in the JSON string are accounted for). Importers turn that tree into
//! grasp's `ast::Stmt`; this module knows nothing about grasp's primitives.
//!
//! The subset: `name = expr`, a call standing as a statement, blank lines
//! and `#` comments, `;` between or after statements; `expr` is a call
//! `f(args)`, a string (`'…'` or `"…"`, Python escapes), a decimal number
//! (optionally negative) or a name; parentheses may group. Python outside
//! the subset is recognised and reported as `E0113` on the construct
//! (loops, conditionals, definitions, imports, operators, attribute access,
//! subscripts, keyword arguments, lists, lambdas, …); anything else that
//! does not parse is `E0112`, saying what was expected.
//!
//! Invariants: a statement with an error is left out of the result (never
//! half-built); brackets are checked before the grammar runs and nesting is
//! limited to [`MAX_NESTING`], so neither the parser nor the lowering
//! recurses deeply.

use super::findings::python::{Construct, EscapeProblem, Expected, Found, PythonFinding, Value};
use crate::diagnostic::Diagnostic;
use crate::source::Span;
use pest::iterators::Pair;
use pest::Parser as _;
use std::ops::Range;

/// The pest parser of `grammar/python.pest`, in a module of its own so
/// that its generated `Rule` enum stays private to this reader.
mod grammar {
    #[derive(pest_derive::Parser)]
    #[grammar = "../../grammar/python.pest"]
    pub(super) struct PythonParser;
}
use grammar::{PythonParser, Rule};

/// How deeply brackets may nest in one line of code.
pub const MAX_NESTING: usize = 32;

/// A name as written in the code.
#[derive(Debug, Clone, PartialEq)]
pub struct PyName {
    /// The name's text.
    pub name: String,
    /// Where it is written in the imported file.
    pub span: Span,
}

/// An expression of the subset.
#[derive(Debug, Clone, PartialEq)]
pub enum PyExpr {
    /// A call `f(args)`.
    Call {
        /// The function called.
        callee: PyName,
        /// The arguments, in order.
        args: Vec<PyExpr>,
        /// The whole call, from the name to the closing parenthesis.
        span: Span,
    },
    /// A string literal, decoded. `span` is the text between the quotes;
    /// `literal` the whole literal, quotes (and prefix) included.
    Str {
        /// The decoded text, escapes resolved.
        value: String,
        /// The text between the quotes.
        span: Span,
        /// The whole literal, quotes (and prefix) included.
        literal: Span,
    },
    /// A decimal number, its sign included.
    Number {
        /// The number's value.
        value: f64,
        /// The number as written, sign included.
        span: Span,
    },
    /// A name standing alone, such as a variable.
    Name(PyName),
}

impl PyExpr {
    /// Where the expression is written; for a string, the whole literal.
    pub fn span(&self) -> Span {
        match self {
            PyExpr::Call { span, .. } | PyExpr::Number { span, .. } => *span,
            PyExpr::Str { literal, .. } => *literal,
            PyExpr::Name(n) => n.span,
        }
    }
}

/// A statement of the subset.
#[derive(Debug, Clone, PartialEq)]
pub enum PyStmt {
    /// `target = value`
    Assign {
        /// The name assigned to.
        target: PyName,
        /// The expression assigned.
        value: PyExpr,
        /// The whole statement.
        span: Span,
    },
    /// A call standing alone.
    Expr(PyExpr),
}

impl PyStmt {
    /// Where the statement is written.
    pub fn span(&self) -> Span {
        match self {
            PyStmt::Assign { span, .. } => *span,
            PyStmt::Expr(e) => e.span(),
        }
    }
}

/// The statements of one line (or of several, see [`parse_lines`]) and the
/// problems found.
#[derive(Debug, Clone, Default)]
pub struct PyParsed {
    /// The statements that parsed, in order; one with an error is left out.
    pub stmts: Vec<PyStmt>,
    /// The problems found, each at its place in the imported file.
    pub diagnostics: Vec<Diagnostic>,
}

/// The lines of `text` with their byte offsets; `\r` before a line break is
/// not part of the line.
pub fn split_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    let mut offset = 0;
    text.split('\n').map(move |l| {
        let at = offset;
        offset += l.len() + 1;
        (at, l.strip_suffix('\r').unwrap_or(l))
    })
}

/// Parse every line of `text`; `locate` maps byte ranges of `text`.
pub fn parse_lines(text: &str, locate: &dyn Fn(Range<usize>) -> Span) -> PyParsed {
    let mut out = PyParsed::default();
    for (at, line) in split_lines(text) {
        let shifted = |r: Range<usize>| locate(at + r.start..at + r.end);
        let p = parse_line(line, &shifted);
        out.stmts.extend(p.stmts);
        out.diagnostics.extend(p.diagnostics);
    }
    out
}

/// Parse one line (it must not contain `\n`; a `\n` is treated as the end
/// of the line). `locate` maps byte ranges of `line` to spans.
pub fn parse_line(line: &str, locate: &dyn Fn(Range<usize>) -> Span) -> PyParsed {
    parse_line_with(line, locate, true)
}

/// [`parse_line`]; `fast`: the common shapes read without the grammar
/// ([`super::pyline`], the same statements).
fn parse_line_with(line: &str, locate: &dyn Fn(Range<usize>) -> Span, fast: bool) -> PyParsed {
    let line = line.split('\n').next().unwrap_or("");
    let mut out = PyParsed::default();
    if line.trim().is_empty() {
        return out;
    }
    let code_end = match prescan(line, locate) {
        Ok(end) => end,
        Err(f) => {
            out.diagnostics.push(f.diagnostic());
            return out;
        }
    };
    if fast {
        if let Some(stmt) = super::pyline::line(line, locate) {
            out.stmts.push(stmt);
            return out;
        }
    }
    // Without pest's attempt tracking (costly): it only matters for the
    // message of a line that fails, which is parsed again with it.
    match PythonParser::parse(Rule::line, line) {
        Ok(mut pairs) => {
            let mut lw = Lower {
                locate,
                line,
                code_end,
                diagnostics: Vec::new(),
            };
            if let Some(l) = pairs.next() {
                for p in l.into_inner() {
                    match p.as_rule() {
                        Rule::compound => lw.compound(p),
                        Rule::decorator => {
                            let span = lw.span(&p);
                            lw.unsupported(span, Construct::Decorator);
                        }
                        Rule::stmt => {
                            if let Some(s) = lw.stmt(p) {
                                out.stmts.push(s);
                            }
                        }
                        _ => {}
                    }
                }
            }
            out.diagnostics.extend(lw.diagnostics);
        }
        Err(e) => {
            let e = detailed_error(line).unwrap_or(e);
            out.diagnostics
                .push(syntax_error(line, locate, &e).diagnostic());
        }
    }
    out
}

/// Parse a line that failed again, with pest's detailed attempt tracking, so
/// the error can say what was expected. The switch is process-wide and read
/// when a parse starts; it is left on (as this module always left it), and
/// the parse is repeated if another thread turned it off before it started.
fn detailed_error(line: &str) -> Option<pest::error::Error<Rule>> {
    for _ in 0..4 {
        pest::set_error_detail(true);
        let e = PythonParser::parse(Rule::line, line).err()?;
        if e.parse_attempts().is_some() {
            return Some(e);
        }
    }
    None
}

// ------------------------------------------------------------------ prescan

/// Brackets and quotes, before the grammar: an unclosed `(` or string is
/// reported where it opens, a stray `)` where it stands, and nesting beyond
/// [`MAX_NESTING`] where it crosses the limit. Returns where the code ends
/// (at a `#` comment, or the end of the line).
fn prescan(line: &str, locate: &dyn Fn(Range<usize>) -> Span) -> Result<usize, Box<PythonFinding>> {
    let mut code_end = line.len();
    match prescan_inner(line, locate, &mut code_end) {
        Some(d) => Err(Box::new(d)),
        None => Ok(code_end),
    }
}

fn prescan_inner(
    line: &str,
    locate: &dyn Fn(Range<usize>) -> Span,
    code_end: &mut usize,
) -> Option<PythonFinding> {
    let mut open: Vec<(char, usize)> = Vec::new();
    let mut chars = line.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        match c {
            '#' => {
                *code_end = i;
                break;
            }
            '\'' | '"' => {
                let mut closed = false;
                while let Some((_, d)) = chars.next() {
                    if d == '\\' {
                        chars.next();
                    } else if d == c {
                        closed = true;
                        break;
                    }
                }
                if !closed {
                    let end = line.trim_end().len().max(i + 1);
                    return Some(PythonFinding::UnterminatedString {
                        span: locate(i..end),
                        quote: c,
                    });
                }
            }
            '(' | '[' | '{' => {
                open.push((c, i));
                if open.len() > MAX_NESTING {
                    return Some(PythonFinding::TooDeep {
                        span: locate(i..i + 1),
                    });
                }
            }
            ')' | ']' | '}' => {
                let want = match c {
                    ')' => '(',
                    ']' => '[',
                    _ => '{',
                };
                match open.pop() {
                    Some((o, _)) if o == want => {}
                    Some((o, at)) => {
                        return Some(PythonFinding::Mismatched {
                            span: locate(i..i + 1),
                            bracket: c,
                            open: o,
                            open_span: locate(at..at + 1),
                        })
                    }
                    None => {
                        return Some(PythonFinding::Unmatched {
                            span: locate(i..i + 1),
                            bracket: c,
                        })
                    }
                }
            }
            _ => {}
        }
    }
    let (o, at) = open.pop()?;
    Some(PythonFinding::Unclosed {
        span: locate(at..at + 1),
        open: o,
    })
}

// ------------------------------------------------------------------ syntax errors

fn found_at(line: &str, at: usize) -> (Found, usize) {
    let tail = line.get(at..).unwrap_or("");
    let Some(c) = tail.chars().next() else {
        return (Found::End, 0);
    };
    if let Some(word) = super::text::word_at(tail) {
        return (Found::Text(word.to_string()), word.len());
    }
    let what = match c {
        '\u{2018}' | '\u{2019}' | '\u{201c}' | '\u{201d}' => Found::Typographic(c),
        '`' => Found::Backtick,
        _ => Found::Text(c.to_string()),
    };
    (what, c.len_utf8())
}

/// What may follow `prefix` (the line up to the failure): worked out from
/// the text, which names the choices better than the grammar's attempts.
fn expected_after(prefix: &str) -> Vec<Expected> {
    // Innermost open bracket, outside strings.
    let mut open: Vec<char> = Vec::new();
    let mut quote: Option<char> = None;
    let mut escaped = false;
    for c in prefix.chars() {
        if let Some(q) = quote {
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == q {
                quote = None;
            }
            continue;
        }
        match c {
            '\'' | '"' => quote = Some(c),
            '(' | '[' | '{' => open.push(c),
            ')' | ']' | '}' => {
                open.pop();
            }
            _ => {}
        }
    }
    let inner = open.last().copied();
    let before = prefix.trim_end();
    let prev = before.chars().last();
    let mut out = Vec::new();
    match prev {
        None | Some(',' | '(' | '[' | '{' | '=' | ';' | ':') => {
            if inner == Some('(') && matches!(prev, Some('(' | ',')) {
                out.push(Expected::CloseParen);
            }
            out.push(Expected::Value);
        }
        Some(c) if c.is_ascii_punctuation() && !matches!(c, ')' | ']' | '}' | '\'' | '"' | '_') => {
            out.push(Expected::Value);
        }
        Some(_) => {
            let word: String = before
                .chars()
                .rev()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            // A name (not a number) can be called.
            let word_end = word
                .chars()
                .last()
                .is_some_and(|f| f.is_alphabetic() || f == '_');
            let stmt = before.rsplit(';').next().unwrap_or("").trim();
            let bare_name = word_end
                && stmt
                    .chars()
                    .next()
                    .is_some_and(|f| f.is_alphabetic() || f == '_')
                && stmt.chars().all(|c| c.is_alphanumeric() || c == '_');
            if word_end {
                out.push(Expected::OpenParen);
            }
            if bare_name && inner.is_none() {
                out.push(Expected::Assign);
            }
            match inner {
                Some('(') => {
                    out.push(Expected::Comma);
                    out.push(Expected::CloseParen);
                }
                Some(_) => {}
                None => out.push(Expected::End),
            }
        }
    }
    out
}

fn syntax_error(
    line: &str,
    locate: &dyn Fn(Range<usize>) -> Span,
    e: &pest::error::Error<Rule>,
) -> PythonFinding {
    use pest::error::InputLocation;
    let mut at = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    };
    if let Some(attempts) = e.parse_attempts() {
        at = at.max(attempts.max_position);
    }
    let at = crate::source::floor_char_boundary(line, at);
    let (found, len) = found_at(line, at);
    let expected = expected_after(line.get(..at).unwrap_or(""));
    PythonFinding::Unexpected {
        span: locate(at..at + len),
        found,
        expected,
    }
}

// ------------------------------------------------------------------ lowering

type P<'i> = Pair<'i, Rule>;

struct Lower<'a> {
    locate: &'a dyn Fn(Range<usize>) -> Span,
    line: &'a str,
    /// Where a trailing `#` comment starts (or the line length).
    code_end: usize,
    diagnostics: Vec<Diagnostic>,
}

impl Lower<'_> {
    /// The pair's span. Non-atomic rules that end in an optional part take
    /// in the whitespace (and a comment) after them; that is cut off, so a
    /// span ends at the last character of its construct.
    fn span(&self, p: &P<'_>) -> Span {
        let r = self.range(p);
        (self.locate)(r)
    }

    fn range(&self, p: &P<'_>) -> Range<usize> {
        let s = p.as_span();
        let (start, end) = (s.start(), s.end());
        let trimmed = matches!(
            p.as_rule(),
            Rule::stmt
                | Rule::expr_list
                | Rule::annotation
                | Rule::expr
                | Rule::lambda_expr
                | Rule::operand
                | Rule::postfix
                | Rule::kwarg
                | Rule::star_arg
                | Rule::compound
                | Rule::decorator
        );
        if !trimmed {
            return start..end;
        }
        let end = end.min(self.code_end).max(start);
        let text = self.line.get(start..end).unwrap_or("");
        start..start + text.trim_end_matches([' ', '\t', '\x0C']).len()
    }

    fn range_span(&self, start: usize, end: usize) -> Span {
        (self.locate)(start..end)
    }

    fn found(&mut self, finding: PythonFinding) {
        self.diagnostics.push(finding.diagnostic());
    }

    /// E0113: `construct` is outside the subset.
    fn unsupported(&mut self, span: Span, construct: Construct) {
        self.found(PythonFinding::Unsupported { span, construct });
    }

    fn compound(&mut self, p: P<'_>) {
        let span = self.span(&p);
        let kw = p
            .into_inner()
            .next()
            .map(|k| k.as_str().to_string())
            .unwrap_or_default();
        let construct = match kw.as_str() {
            "for" | "while" => Construct::Loop(kw),
            "if" | "elif" | "else" => Construct::Conditional,
            "def" => Construct::FunctionDef,
            "class" => Construct::ClassDef,
            "import" | "from" => Construct::Import,
            "try" | "except" | "finally" | "raise" | "assert" => Construct::Exception(kw),
            _ => Construct::Statement(kw),
        };
        self.unsupported(span, construct);
    }

    fn stmt(&mut self, p: P<'_>) -> Option<PyStmt> {
        let span = self.span(&p);
        let mut lists = Vec::new();
        let mut ops = Vec::new();
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::expr_list => lists.push(q),
                Rule::assign_op => ops.push(q.as_str().to_string()),
                Rule::annotation => {
                    let s = self.span(&q);
                    self.unsupported(s, Construct::Annotation);
                    return None;
                }
                _ => {}
            }
        }
        match ops.as_slice() {
            [] => {
                let list = lists.into_iter().next()?;
                let e = self.single(list)?;
                let e = self.expr(e)?;
                if matches!(e, PyExpr::Call { .. }) {
                    Some(PyStmt::Expr(e))
                } else {
                    self.unsupported(e.span(), Construct::BareValue);
                    None
                }
            }
            [op] if op == "=" => {
                let mut it = lists.into_iter();
                let target = it.next()?;
                let value = it.next()?;
                let target = self.single(target);
                let value = self.single(value);
                let target = target.and_then(|t| self.target(t));
                let value = value.and_then(|v| self.expr(v));
                Some(PyStmt::Assign {
                    target: target?,
                    value: value?,
                    span,
                })
            }
            [op] => {
                self.unsupported(span, Construct::AugmentedAssign(op.clone()));
                None
            }
            _ => {
                self.unsupported(span, Construct::ChainedAssign);
                None
            }
        }
    }

    /// The one expression of an `expr_list`; a tuple is reported.
    fn single<'i>(&mut self, list: P<'i>) -> Option<P<'i>> {
        let r = self.range(&list);
        let text = self.line.get(r.clone()).unwrap_or("");
        let span = (self.locate)(r);
        let mut exprs: Vec<P<'i>> = list.into_inner().collect();
        if exprs.len() != 1 || text.ends_with(',') {
            self.unsupported(span, Construct::Tuple);
            return None;
        }
        exprs.pop()
    }

    /// The left of `=`: a plain name.
    fn target(&mut self, p: P<'_>) -> Option<PyName> {
        let span = self.span(&p);
        let text = p.as_str().trim();
        let e = self.expr(p)?;
        match e {
            PyExpr::Name(n) => Some(n),
            other => {
                let what = match other {
                    PyExpr::Call { .. } => Value::Call,
                    PyExpr::Str { .. } => Value::Str,
                    PyExpr::Number { .. } => Value::Number,
                    PyExpr::Name(_) => Value::Name,
                };
                self.found(PythonFinding::AssignTo {
                    span,
                    what,
                    text: text.to_string(),
                });
                None
            }
        }
    }

    fn expr(&mut self, p: P<'_>) -> Option<PyExpr> {
        let span = self.span(&p);
        let mut inner: Vec<P<'_>> = p.into_inner().collect();
        if let [only] = inner.as_slice() {
            if only.as_rule() == Rule::lambda_expr {
                self.unsupported(span, Construct::Lambda);
                return None;
            }
        }
        if inner.len() > 1 {
            let op = inner
                .iter()
                .find(|q| q.as_rule() == Rule::bin_op)
                .map(|q| q.as_str().split_whitespace().collect::<Vec<_>>().join(" "))
                .unwrap_or_default();
            if op == "if" || op == "else" {
                self.unsupported(span, Construct::ConditionalExpr);
            } else {
                self.unsupported(span, Construct::Operator(op));
            }
            return None;
        }
        let operand = inner.pop()?;
        self.operand(operand)
    }

    fn operand(&mut self, p: P<'_>) -> Option<PyExpr> {
        let span = self.span(&p);
        let mut ops = Vec::new();
        let mut postfix = None;
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::unary_op => ops.push(q.as_str().to_string()),
                Rule::postfix => postfix = Some(q),
                _ => {}
            }
        }
        let postfix = postfix?;
        if ops.is_empty() {
            return self.postfix(postfix);
        }
        // `-0.5` is a number.
        if let [op] = ops.as_slice() {
            if op == "-" || op == "+" {
                let mut inner = postfix.clone().into_inner();
                if let (Some(a), None) = (inner.next(), inner.next()) {
                    if a.as_rule() == Rule::number {
                        if let Some(PyExpr::Number { value, .. }) = self.atom(a) {
                            let value = if op == "-" { -value } else { value };
                            return Some(PyExpr::Number { value, span });
                        }
                        return None;
                    }
                }
            }
        }
        let op = ops.first().cloned().unwrap_or_default();
        self.unsupported(span, Construct::Unary(op));
        None
    }

    fn postfix(&mut self, p: P<'_>) -> Option<PyExpr> {
        let start = p.as_span().start();
        let mut inner = p.into_inner();
        let atom = inner.next()?;
        let trailers: Vec<P<'_>> = inner.collect();
        if trailers.is_empty() {
            return self.atom(atom);
        }
        let callee_is_name = atom.as_rule() == Rule::ident;
        for (i, t) in trailers.iter().enumerate() {
            let upto = self.range_span(start, t.as_span().end());
            match t.as_rule() {
                Rule::attribute => {
                    self.unsupported(upto, Construct::Attribute);
                    return None;
                }
                Rule::subscript => {
                    self.unsupported(upto, Construct::Subscript);
                    return None;
                }
                _ if i > 0 || !callee_is_name => {
                    self.unsupported(upto, Construct::CallOfValue);
                    return None;
                }
                _ => {}
            }
        }
        let call = trailers.into_iter().next()?;
        let span = self.range_span(start, call.as_span().end());
        let callee = PyName {
            name: atom.as_str().to_string(),
            span: self.span(&atom),
        };
        let mut args = Vec::new();
        let mut ok = true;
        for a in call.into_inner() {
            match a.as_rule() {
                Rule::kwarg => {
                    let s = self.span(&a);
                    self.unsupported(s, Construct::KeywordArg);
                    ok = false;
                }
                Rule::star_arg => {
                    let s = self.span(&a);
                    self.unsupported(s, Construct::StarArg);
                    ok = false;
                }
                _ => match self.expr(a) {
                    Some(e) => args.push(e),
                    None => ok = false,
                },
            }
        }
        ok.then_some(PyExpr::Call { callee, args, span })
    }

    fn atom(&mut self, p: P<'_>) -> Option<PyExpr> {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::ident => Some(PyExpr::Name(PyName {
                name: p.as_str().to_string(),
                span,
            })),
            Rule::number => self.number(p),
            Rule::string => self.string(p),
            Rule::constant => {
                self.unsupported(span, Construct::Constant(p.as_str().to_string()));
                None
            }
            Rule::paren => {
                let e = p.into_inner().next()?;
                self.expr(e)
            }
            Rule::tuple_display => {
                self.unsupported(span, Construct::Tuple);
                None
            }
            Rule::list_display => {
                self.unsupported(span, Construct::List);
                None
            }
            Rule::dict_display => {
                self.unsupported(span, Construct::Dict);
                None
            }
            _ => None,
        }
    }

    fn number(&mut self, p: P<'_>) -> Option<PyExpr> {
        let span = self.span(&p);
        let text = p.as_str();
        let clean: String = text.chars().filter(|c| *c != '_').collect();
        let lower = clean.to_ascii_lowercase();
        match clean.parse::<f64>() {
            Ok(v) if v.is_finite() && !lower.contains("inf") && !lower.contains("nan") => {
                Some(PyExpr::Number { value: v, span })
            }
            Ok(_) => {
                self.found(PythonFinding::NotFinite {
                    span,
                    text: text.to_string(),
                });
                None
            }
            Err(_) => {
                let radix = ["0x", "0o", "0b"].iter().any(|p| lower.starts_with(p));
                if radix || lower.ends_with('j') {
                    self.unsupported(span, Construct::NonDecimal);
                } else {
                    self.found(PythonFinding::NotANumber {
                        span,
                        text: text.to_string(),
                    });
                }
                None
            }
        }
    }

    fn string(&mut self, p: P<'_>) -> Option<PyExpr> {
        let literal = self.span(&p);
        let mut prefix = String::new();
        let mut inner = None;
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::string_prefix => prefix = q.as_str().to_ascii_lowercase(),
                Rule::sq_string | Rule::dq_string => inner = q.into_inner().next(),
                _ => {}
            }
        }
        let inner = inner?;
        if prefix.contains('f') {
            self.unsupported(literal, Construct::FString);
            return None;
        }
        if prefix.contains('b') {
            self.unsupported(literal, Construct::ByteString);
            return None;
        }
        let base = inner.as_span().start();
        let span = self.span(&inner);
        let raw = inner.as_str();
        if prefix.contains('r') {
            return Some(PyExpr::Str {
                value: raw.to_string(),
                span,
                literal,
            });
        }
        match decode_escapes(raw) {
            Ok(value) => Some(PyExpr::Str {
                value,
                span,
                literal,
            }),
            Err((r, problem)) => {
                let span = self.range_span(base + r.start, base + r.end);
                let escape = raw.get(r).unwrap_or("\\").to_string();
                self.found(PythonFinding::BadEscape {
                    span,
                    escape,
                    problem,
                });
                None
            }
        }
    }
}

/// Python's string escapes. Unknown escapes keep their backslash, as in
/// Python. The error range (the escape) is relative to `raw`.
fn decode_escapes(raw: &str) -> Result<String, (Range<usize>, EscapeProblem)> {
    if !raw.contains('\\') {
        return Ok(raw.to_string());
    }
    let mut out = String::with_capacity(raw.len());
    let mut it = raw.char_indices().peekable();
    while let Some((i, c)) = it.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        let Some((j, e)) = it.next() else {
            out.push('\\');
            break;
        };
        let simple = match e {
            '\\' => Some('\\'),
            '\'' => Some('\''),
            '"' => Some('"'),
            'n' => Some('\n'),
            't' => Some('\t'),
            'r' => Some('\r'),
            'a' => Some('\u{7}'),
            'b' => Some('\u{8}'),
            'f' => Some('\u{c}'),
            'v' => Some('\u{b}'),
            _ => None,
        };
        if let Some(s) = simple {
            out.push(s);
            continue;
        }
        let digits = match e {
            'x' => 2,
            'u' => 4,
            'U' => 8,
            '0'..='7' => {
                let mut v = e.to_digit(8).unwrap_or(0);
                for _ in 0..2 {
                    match it.peek() {
                        Some(&(_, d @ '0'..='7')) => {
                            v = v * 8 + d.to_digit(8).unwrap_or(0);
                            it.next();
                        }
                        _ => break,
                    }
                }
                out.push(char::from_u32(v).unwrap_or('\u{fffd}'));
                continue;
            }
            other => {
                out.push('\\');
                out.push(other);
                continue;
            }
        };
        let mut v = 0u32;
        let mut end = j + e.len_utf8();
        for _ in 0..digits {
            match it.peek() {
                Some(&(k, d)) if d.is_ascii_hexdigit() => {
                    v = v.wrapping_mul(16) + d.to_digit(16).unwrap_or(0);
                    end = k + 1;
                    it.next();
                }
                _ => {
                    return Err((i..end, EscapeProblem::HexDigits { letter: e, digits }));
                }
            }
        }
        match char::from_u32(v) {
            Some(ch) => out.push(ch),
            None => return Err((i..end, EscapeProblem::NotACharacter)),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codes::Code;
    use crate::source::FileId;

    fn locate(r: Range<usize>) -> Span {
        Span::new(FileId(0), r.start, r.end)
    }

    fn parse(line: &str) -> PyParsed {
        parse_line(line, &locate)
    }

    /// Where the fast reading (`pyline`) takes a line, the grammar makes
    /// the same statement of it, spans included (their `Debug` shows
    /// them), and reports nothing.
    fn fast_agrees(line: &str) -> bool {
        let Some(fast) = crate::import::pyline::line(line, &locate) else {
            return false;
        };
        let slow = parse_line_with(line, &locate, false);
        assert!(
            slow.diagnostics.is_empty(),
            "{line:?}: {:?}",
            slow.diagnostics
        );
        assert_eq!(
            format!("{:?}", slow.stmts),
            format!("{:?}", [fast]),
            "{line:?}"
        );
        true
    }

    #[test]
    fn the_fast_reading_is_the_grammars_on_the_shapes_models_write() {
        let taken = [
            "box_into = getpos('box', 'into')",
            "moveto(box_into)",
            "place()",
            "pick('red block')",
            "  x=getpos(\"blue cube\",'top')  ",
            "moveto( getpos ( 'a' , b ) )",
            "\tf(g(h('é')), 'it\"s')",
            "x = 'a#b'",
            "x = y",
            "_p1 = f()",
        ];
        for line in taken {
            assert!(fast_agrees(line), "not taken: {line:?}");
        }
        let left = [
            "x = f(a,)",
            "x == f()",
            "x += f()",
            "f(a) # c",
            "f(a);",
            "f(1)",
            "f(-a)",
            "f(r'a')",
            "f('a\\n')",
            "None()",
            "f(x=1)",
            "a.b()",
            "f()()",
            "x",
            "'a'",
            "f(a b)",
            "x = = f()",
            "fé()",
            "f(None)",
            "lambda: f()",
            "f(*a)",
            "[f()]",
        ];
        for line in left {
            assert!(
                crate::import::pyline::line(line, &locate).is_none(),
                "taken: {line:?}"
            );
        }
    }

    /// Generated lines: the shapes above with names, strings, nesting and
    /// blanks drawn at random, and one in two with a piece of something
    /// else inserted somewhere (a deterministic generator, so that a
    /// failure repeats). Both sides are checked wherever the fast reading
    /// takes a line; enough lines are taken, and enough left, for the
    /// comparison to mean something.
    #[test]
    fn the_fast_reading_is_the_grammars_on_generated_lines() {
        let mut state: u64 = 0x2545_f491_4f6c_dd1d;
        let mut next = |n: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n as u64) as usize
        };
        let names = ["x", "getpos", "_a1", "moveto", "b2_", "None", "in", "é"];
        let strings = [
            "'a b'", "\"c d\"", "'é'", "''", "'it\"s'", "'a\\'b'", "r'x'",
        ];
        let blanks = ["", "", " ", "  ", "\t", "\u{c}"];
        let noise = [
            "=", "==", "(", ")", ",", "#", ";", ".", "[", "+", "1", "-", "'", "é", " ",
        ];
        fn call(
            next: &mut dyn FnMut(usize) -> usize,
            depth: usize,
            parts: (&[&str], &[&str], &[&str]),
        ) -> String {
            let (names, strings, blanks) = parts;
            let mut s = format!(
                "{}{}(",
                names[next(names.len())],
                blanks[next(blanks.len())]
            );
            for k in 0..next(4) {
                if k > 0 {
                    s.push_str(blanks[next(blanks.len())]);
                    s.push(',');
                }
                s.push_str(blanks[next(blanks.len())]);
                match next(3) {
                    0 => s.push_str(strings[next(strings.len())]),
                    1 => s.push_str(names[next(names.len())]),
                    _ if depth < 2 => s.push_str(&call(next, depth + 1, parts)),
                    _ => s.push_str(names[next(names.len())]),
                }
            }
            s.push_str(blanks[next(blanks.len())]);
            s.push(')');
            s
        }
        let (mut taken, mut left) = (0, 0);
        for _ in 0..6000 {
            let mut line = String::from(blanks[next(blanks.len())]);
            if next(2) == 0 {
                line.push_str(names[next(names.len())]);
                line.push_str(blanks[next(blanks.len())]);
                line.push('=');
                line.push_str(blanks[next(blanks.len())]);
            }
            line.push_str(&call(&mut next, 0, (&names, &strings, &blanks)));
            line.push_str(blanks[next(blanks.len())]);
            if next(2) == 0 {
                let at = next(line.len() + 1);
                if line.is_char_boundary(at) {
                    line.insert_str(at, noise[next(noise.len())]);
                }
            }
            if prescan(&line, &locate).is_ok() {
                if fast_agrees(&line) {
                    taken += 1;
                } else {
                    left += 1;
                }
            }
        }
        assert!(taken > 500 && left > 500, "taken {taken}, left {left}");
    }

    fn ok(line: &str) -> Vec<PyStmt> {
        let p = parse(line);
        assert!(p.diagnostics.is_empty(), "{line}: {:#?}", p.diagnostics);
        p.stmts
    }

    /// (code, message, underlined text) of the single diagnostic.
    fn err(line: &str) -> (Code, String, String) {
        let p = parse(line);
        assert_eq!(p.diagnostics.len(), 1, "{line}: {:#?}", p.diagnostics);
        assert!(p.stmts.is_empty());
        let d = &p.diagnostics[0];
        (d.code, d.message.clone(), line[d.span.range()].to_string())
    }

    #[test]
    fn parses_the_subset() {
        let s = ok("green_cuboid_pos=getpos('green cuboid')");
        let [PyStmt::Assign {
            target,
            value,
            span,
        }] = s.as_slice()
        else {
            panic!("{s:#?}")
        };
        assert_eq!(target.name, "green_cuboid_pos");
        assert_eq!(span.range(), 0..39);
        let PyExpr::Call { callee, args, .. } = value else {
            panic!()
        };
        assert_eq!(callee.name, "getpos");
        let [PyExpr::Str {
            value,
            span,
            literal,
        }] = args.as_slice()
        else {
            panic!()
        };
        assert_eq!(value, "green cuboid");
        assert_eq!(span.range(), 25..37);
        assert_eq!(literal.range(), 24..38);
        assert_eq!(ok("  moveto(p) ; pick();  # done").len(), 2);
        assert!(ok("# only a comment").is_empty());
        assert!(ok("   ").is_empty());
        let s = ok("f(\"a\\\"b\", -0.5, 3, (x), r'\\d')");
        let [PyStmt::Expr(PyExpr::Call { args, .. })] = s.as_slice() else {
            panic!()
        };
        assert!(matches!(&args[0], PyExpr::Str { value, .. } if value == "a\"b"));
        assert!(
            matches!(&args[1], PyExpr::Number { value, span } if *value == -0.5 && span.range() == (10..14))
        );
        assert!(matches!(&args[3], PyExpr::Name(n) if n.name == "x"));
        assert!(matches!(&args[4], PyExpr::Str { value, .. } if value == "\\d"));
    }

    #[test]
    fn rejects_python_outside_the_subset_on_the_construct() {
        let cases = [
            ("for o in objs: pick()", "for o in objs: pick()"),
            ("while True:", "while True:"),
            ("if x: pick()", "if x: pick()"),
            ("def f():", "def f():"),
            ("import os", "import os"),
            ("from robot import pick", "from robot import pick"),
            ("class A:", "class A:"),
            ("return p", "return p"),
            ("with a as b:", "with a as b:"),
            ("f = lambda x: x", "lambda x: x"),
            ("moveto(robot.pos)", "robot.pos"),
            ("moveto(ps[0])", "ps[0]"),
            ("moveto(p + q)", "p + q"),
            ("moveto(getpos('a', dir='top'))", "dir='top'"),
            ("moveto([1, 2])", "[1, 2]"),
            ("a, b = f()", "a, b"),
            ("x += 1", "x += 1"),
            ("a = b = f()", "a = b = f()"),
            ("pick() if x else place()", "pick() if x else place()"),
            ("moveto(not p)", "not p"),
            ("f(True)", "True"),
            ("f(f'x{y}')", "f'x{y}'"),
            ("f(0x1F)", "0x1F"),
            ("x: int = 3", ": int"),
            ("f()()", "f()()"),
            ("'a'.join(x)", "'a'.join"),
            ("p", "p"),
            ("@decorator", "@decorator"),
        ];
        for (line, under) in cases {
            let (code, msg, text) = err(line);
            assert_eq!(code, Code::CodeUnsupported, "{line}: {msg}");
            assert_eq!(text, under, "{line}: {msg}");
            assert!(msg.ends_with("not supported in primitive code"), "{msg}");
        }
    }

    #[test]
    fn syntax_errors_are_exact() {
        let (c, m, t) = err("moveto(getpos('a')");
        assert_eq!((c, t.as_str()), (Code::CodeSyntax, "("));
        assert_eq!(m, "unclosed `(`: expected `)` before the end of the line");
        let (c, m, t) = err("moveto(p))");
        assert_eq!(
            (c, m.as_str(), t.as_str()),
            (Code::CodeSyntax, "unmatched `)`", ")")
        );
        let (_, m, t) = err("f(a]");
        assert_eq!((m.as_str(), t.as_str()), ("`]` does not match `(`", "]"));
        let (_, m, t) = err("getpos('green cuboid)");
        assert_eq!(t, "'green cuboid)");
        assert!(m.starts_with("unterminated string"), "{m}");
        let (c, m, t) = err("moveto(p q)");
        assert_eq!((c, t.as_str()), (Code::CodeSyntax, "q"));
        assert!(m.starts_with("expected "), "{m}");
        assert!(m.contains("`,`") && m.contains("`)`"), "{m}");
        let (c, m, t) = err("x = ");
        assert_eq!((c, t.as_str()), (Code::CodeSyntax, ""));
        assert!(m.contains("a value"), "{m}");
        let (c, _, t) = err("f(,)");
        assert_eq!((c, t.as_str()), (Code::CodeSyntax, ","));
        let (c, m, t) = err("f('\\x4')");
        assert_eq!((c, t.as_str()), (Code::CodeSyntax, "\\x4"));
        assert!(m.starts_with("invalid escape"), "{m}");
        let (c, _, t) = err("f() = 1");
        assert_eq!((c, t.as_str()), (Code::CodeSyntax, "f()"));
        let (c, _, _) = err(&format!("f{}{}", "(".repeat(100), ")".repeat(100)));
        assert_eq!(c, Code::TooDeep);
        let (c, m, t) = err("pick(\u{2018}a\u{2019})");
        assert_eq!((c, t.as_str()), (Code::CodeSyntax, "\u{2018}"));
        assert!(m.contains("typographic"), "{m}");
    }

    #[test]
    fn lines_map_through_offsets() {
        let text = "a = f()\r\n\nmoveto(a)";
        let p = parse_lines(text, &locate);
        assert!(p.diagnostics.is_empty());
        assert_eq!(p.stmts.len(), 2);
        assert_eq!(&text[p.stmts[1].span().range()], "moveto(a)");
    }
}
