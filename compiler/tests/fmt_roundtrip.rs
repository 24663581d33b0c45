#![cfg(test)]
//! Property tests of the canonical formatter: arbitrary trees of every item
//! kind reparse to themselves, formatting is idempotent, comments survive in
//! order wherever they are written, and no input makes the parser or the
//! formatter panic.

use grasp_compiler::fmt::{format_file, format_source};
use grasp_compiler::source::{FileId, Span};
use grasp_compiler::syntax::ast::*;
use grasp_compiler::syntax::{parse, Parsed};
use proptest::collection::vec;
use proptest::option;
use proptest::prelude::*;
use proptest::sample::select;

const RESERVED: &[&str] = &[
    "not", "and", "or", "true", "false", "let", "forall", "exists",
];

fn sp() -> Span {
    Span::default()
}

// ---------------------------------------------------------------- leaves

/// Identifiers, including words that are keywords somewhere in the grammar
/// but identifiers everywhere else.
fn ident_str() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => "[a-z][a-z0-9_]{0,5}",
        1 => "[A-Z_][A-Za-z0-9_]{0,4}",
        1 => select(&[
            "t", "step", "start", "end", "action", "frame", "workspace", "from", "to", "alias",
            "scene", "plan", "code", "demo", "kind", "use", "relation", "primitive", "predicate",
            "axiom", "feature", "notx", "and_", "forall1", "e", "E1", "_",
        ][..])
        .prop_map(String::from),
    ]
    .prop_filter("reserved words are not identifiers", |s| {
        !RESERVED.contains(&s.as_str())
    })
}

fn ident() -> impl Strategy<Value = Ident> {
    ident_str().prop_map(|name| Ident { name, span: sp() })
}

/// Any string: identifiers, reserved words, spaces, quotes, backslashes,
/// line breaks, tabs, `//`, non-ASCII.
fn name_str() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => ident_str(),
        1 => select(RESERVED).prop_map(String::from),
        2 => "[ -~]{0,8}",
        1 => "[a-z]{1,4} [a-z]{1,4}",
        1 => "\\PC{0,4}",
        2 => vec(select(&['"', '\\', '\n', '\t', ' ', 'a', '/', 'é', '\r'][..]), 0..6)
            .prop_map(|cs| cs.into_iter().collect()),
    ]
}

fn name() -> impl Strategy<Value = Name> {
    name_str().prop_map(|value| Name { value, span: sp() })
}

/// Any finite number: short decimals, and anything from subnormal to huge.
fn float() -> impl Strategy<Value = f64> {
    use proptest::num::f64 as f;
    prop_oneof![
        (-2000i32..2000).prop_map(|x| f64::from(x) / 100.0),
        (f::POSITIVE | f::NEGATIVE | f::NORMAL | f::SUBNORMAL | f::ZERO)
            .prop_filter("finite", |v| v.is_finite()),
    ]
}

fn number() -> impl Strategy<Value = Number> {
    float().prop_map(|value| Number { value, span: sp() })
}

fn step_no() -> impl Strategy<Value = StepNo> {
    prop_oneof![0u32..20, any::<u32>()].prop_map(|value| StepNo { value, span: sp() })
}

fn param() -> impl Strategy<Value = Param> {
    (ident(), option::of(ident())).prop_map(|(name, ty)| Param {
        name,
        ty,
        span: sp(),
    })
}

fn params() -> impl Strategy<Value = Vec<Param>> {
    vec(param(), 0..3)
}

// ---------------------------------------------------------------- expressions

const OPS: &[BinOp] = &[
    BinOp::Iff,
    BinOp::Implies,
    BinOp::Or,
    BinOp::And,
    BinOp::Eq,
    BinOp::Ne,
    BinOp::Lt,
    BinOp::Le,
    BinOp::Gt,
    BinOp::Ge,
    BinOp::Add,
    BinOp::Sub,
    BinOp::Mul,
    BinOp::Div,
];

fn expr() -> impl Strategy<Value = Expr> {
    expr_of_depth(4)
}

fn expr_of_depth(depth: u32) -> impl Strategy<Value = Expr> {
    let leaf = prop_oneof![
        // The parser folds `-literal`, so any finite number is a literal.
        number().prop_map(Expr::Number),
        any::<bool>().prop_map(|b| Expr::Bool(b, sp())),
        ident().prop_map(Expr::Var),
        name().prop_map(Expr::Str),
    ];
    leaf.prop_recursive(depth, 48, 3, |inner| {
        prop_oneof![
            1 => (ident(), vec(inner.clone(), 0..3)).prop_map(|(callee, args)| Expr::Call {
                callee,
                args,
                span: sp()
            }),
            4 => (select(OPS), inner.clone(), inner.clone()).prop_map(|(op, l, r)| Expr::Binary {
                op,
                lhs: Box::new(l),
                rhs: Box::new(r),
                span: sp()
            }),
            1 => inner.clone().prop_map(|e| Expr::Unary {
                op: UnOp::Not,
                operand: Box::new(e),
                span: sp()
            }),
            // `-literal` is a literal, never a negation node.
            1 => inner
                .clone()
                .prop_filter("the parser folds -literal", |e| !matches!(e, Expr::Number(_)))
                .prop_map(|e| Expr::Unary {
                    op: UnOp::Neg,
                    operand: Box::new(e),
                    span: sp()
                }),
            1 => vec(inner.clone(), 2..4).prop_map(|es| Expr::Tuple(es, sp())),
            // A left operand whose last part is a quantifier: `(a op2 ∀x. b) op c`.
            1 => (
                select(OPS),
                select(OPS),
                inner.clone(),
                vec(param(), 1..2),
                inner.clone(),
                inner.clone()
            )
                .prop_map(|(op, op2, a, vars, b, c)| Expr::Binary {
                    op,
                    lhs: Box::new(Expr::Binary {
                        op: op2,
                        lhs: Box::new(a),
                        rhs: Box::new(Expr::Quant {
                            quantifier: Quantifier::Forall,
                            vars,
                            body: Box::new(b),
                            span: sp(),
                        }),
                        span: sp(),
                    }),
                    rhs: Box::new(c),
                    span: sp(),
                }),
            1 => (any::<bool>(), vec(param(), 1..3), inner).prop_map(|(all, vars, body)| {
                Expr::Quant {
                    quantifier: if all {
                        Quantifier::Forall
                    } else {
                        Quantifier::Exists
                    },
                    vars,
                    body: Box::new(body),
                    span: sp(),
                }
            }),
        ]
    })
}

/// Clauses; only the last may be empty (an empty clause followed by another
/// one does not parse: the next keyword is read as its expression).
fn clauses() -> impl Strategy<Value = Vec<Clause>> {
    (vec((ident(), vec(expr(), 1..3)), 0..3), option::of(ident())).prop_map(|(cs, empty_last)| {
        let mut out: Vec<Clause> = cs
            .into_iter()
            .map(|(keyword, exprs)| Clause {
                keyword,
                exprs,
                span: sp(),
            })
            .collect();
        if let Some(keyword) = empty_last {
            out.push(Clause {
                keyword,
                exprs: Vec::new(),
                span: sp(),
            });
        }
        out
    })
}

// ---------------------------------------------------------------- items

fn attr() -> impl Strategy<Value = Attr> {
    let item = || {
        prop_oneof![
            number().prop_map(Value::Number),
            vec(number(), 1..4).prop_map(|ns| Value::Vector(ns, sp())),
            name().prop_map(Value::Name),
        ]
    };
    let value = prop_oneof![
        3 => item(),
        1 => vec(item(), 0..4).prop_map(|vs| Value::List(vs, sp())),
    ];
    (ident(), option::of(value)).prop_map(|(name, value)| Attr {
        name,
        value,
        span: sp(),
    })
}

fn scene() -> impl Strategy<Value = Scene> {
    let entry = prop_oneof![
        ident().prop_map(SceneEntry::Frame),
        (
            [number(), number(), number()],
            [number(), number(), number()]
        )
            .prop_map(|(min, max)| SceneEntry::Workspace {
                min,
                max,
                span: sp()
            }),
        (name(), ident(), vec(attr(), 0..3)).prop_map(|(name, kind, attrs)| {
            SceneEntry::Object(ObjectDecl {
                name,
                kind,
                attrs,
                span: sp(),
            })
        }),
        (name(), vec(attr(), 0..3)).prop_map(|(name, attrs)| {
            SceneEntry::Feature(FeatureDecl {
                name,
                attrs,
                span: sp(),
            })
        }),
    ];
    (option::of(name()), vec(entry, 0..4)).prop_map(|(name, entries)| Scene {
        name,
        entries,
        span: sp(),
    })
}

fn plan() -> impl Strategy<Value = Plan> {
    let step = (
        step_no(),
        ident(),
        vec(name(), 0..3),
        option::of(vec(step_no(), 0..3)),
    )
        .prop_map(|(number, action, args, frames)| PlanStep {
            number,
            action,
            args,
            frames: frames.map(|frames| Frames { frames, span: sp() }),
            span: sp(),
        });
    (option::of(name()), vec(step, 0..4)).prop_map(|(name, steps)| Plan {
        name,
        steps,
        span: sp(),
    })
}

fn code_expr() -> impl Strategy<Value = CodeExpr> {
    let leaf = prop_oneof![
        ident().prop_map(CodeExpr::Ident),
        name().prop_map(CodeExpr::Str),
        number().prop_map(CodeExpr::Number),
    ];
    leaf.prop_recursive(3, 16, 3, |inner| {
        (ident(), vec(inner, 0..3)).prop_map(|(callee, args)| CodeExpr::Call {
            callee,
            args,
            span: sp(),
        })
    })
}

fn code() -> impl Strategy<Value = Code> {
    let stmt = prop_oneof![
        (ident(), code_expr()).prop_map(|(name, value)| Stmt::Let {
            name,
            value,
            span: sp()
        }),
        code_expr().prop_map(Stmt::Expr),
    ];
    let step = (step_no(), vec(stmt, 0..4)).prop_map(|(number, body)| CodeStep {
        number,
        body,
        span: sp(),
    });
    (option::of(name()), vec(step, 0..3)).prop_map(|(name, steps)| Code {
        name,
        steps,
        span: sp(),
    })
}

fn atom() -> impl Strategy<Value = Atom> {
    (any::<bool>(), ident(), vec(name(), 0..3)).prop_map(|(negated, predicate, args)| Atom {
        negated,
        predicate,
        args,
        span: sp(),
    })
}

fn demo() -> impl Strategy<Value = Demo> {
    let step = (
        step_no(),
        vec(atom(), 0..3),
        option::of(atom()),
        vec(atom(), 0..3),
    )
        .prop_map(|(number, start, action, end)| Timestep {
            number,
            start,
            action,
            end,
            span: sp(),
        });
    (option::of(name()), vec(step, 0..3)).prop_map(|(name, steps)| Demo {
        name,
        steps,
        span: sp(),
    })
}

fn item() -> impl Strategy<Value = Item> {
    prop_oneof![
        vec(ident_str(), 1..3).prop_map(|path| Item::Use(UseDecl { path, span: sp() })),
        scene().prop_map(Item::Scene),
        plan().prop_map(Item::Plan),
        code().prop_map(Item::Code),
        demo().prop_map(Item::Demo),
        (ident(), option::of(ident()), vec(attr(), 0..3)).prop_map(|(name, parent, attrs)| {
            Item::Kind(KindDecl {
                name,
                parent,
                attrs,
                span: sp(),
            })
        }),
        (ident(), vec(attr(), 0..3)).prop_map(|(name, attrs)| {
            Item::Robot(RobotDecl {
                name,
                attrs,
                span: sp(),
            })
        }),
        (ident(), params(), vec(ident(), 0..3), clauses()).prop_map(
            |(name, params, aliases, clauses)| Item::Relation(RelationDecl {
                name,
                params,
                aliases,
                clauses,
                span: sp(),
            })
        ),
        (ident(), params(), clauses()).prop_map(|(name, params, clauses)| {
            Item::Action(ActionDecl {
                name,
                params,
                clauses,
                span: sp(),
            })
        }),
        (ident(), params(), option::of(ident()), clauses()).prop_map(
            |(name, params, ret, clauses)| Item::Primitive(PrimitiveDecl {
                name,
                params,
                ret,
                clauses,
                span: sp(),
            })
        ),
        (ident(), params(), option::of(expr())).prop_map(|(name, params, definition)| {
            Item::Predicate(PredicateDecl {
                name,
                params,
                definition,
                span: sp(),
            })
        }),
        (ident(), params(), expr()).prop_map(|(name, params, body)| Item::Axiom(AxiomDecl {
            name,
            params,
            body,
            span: sp(),
        })),
    ]
}

fn file() -> impl Strategy<Value = File> {
    vec(item(), 1..6).prop_map(|items| File { items })
}

// ---------------------------------------------------------------- helpers

fn parse0(text: &str) -> Parsed {
    parse(FileId(0), text)
}

fn comment_texts(p: &Parsed) -> Vec<String> {
    p.comments.iter().map(|c| c.text.clone()).collect()
}

/// Comment text: printable ASCII (with `//`, quotes, spaces) or any
/// non-control characters; never a line break.
fn comment_text() -> impl Strategy<Value = String> {
    prop_oneof!["[ -~]{0,12}", "\\PC{0,6}", Just("//".to_string())]
}

/// Byte offsets in formatted `text` where a comment may be inserted without
/// changing what the text says: at spaces and after `(`, `{`, and before
/// `)` and `}`, outside string literals.
fn token_boundaries(text: &str) -> Vec<usize> {
    let mut out = Vec::new();
    let mut in_string = false;
    let mut escaped = false;
    for (i, c) in text.char_indices() {
        if in_string {
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
            continue;
        }
        match c {
            '"' => in_string = true,
            ' ' | ')' | '}' => out.push(i),
            '(' | '{' => out.push(i + 1),
            _ => {}
        }
    }
    out
}

/// `text` formats, reparses to `tree` with the comments `expected`, and
/// formatting it again changes nothing.
fn check_formats(text: &str, tree: &File, expected: &[String]) -> Result<(), TestCaseError> {
    let p = parse0(text);
    prop_assert!(p.diagnostics.is_empty(), "{:#?}\n{}", p.diagnostics, text);
    prop_assert_eq!(&p.file, tree);
    prop_assert_eq!(comment_texts(&p), expected);
    let out = format_source(text).map_err(|d| TestCaseError::fail(format!("{d:#?}")))?;
    let q = parse0(&out);
    prop_assert!(q.diagnostics.is_empty(), "{:#?}\n{}", q.diagnostics, out);
    prop_assert_eq!(&q.file, tree, "input:\n{}\noutput:\n{}", text, out);
    prop_assert_eq!(
        comment_texts(&q),
        expected,
        "input:\n{}\noutput:\n{}",
        text,
        out
    );
    let again = format_source(&out).map_err(|d| TestCaseError::fail(format!("{d:#?}")))?;
    prop_assert_eq!(&again, &out, "not a fixpoint; input:\n{}", text);
    prop_assert!(out.ends_with('\n') && !out.ends_with("\n\n"));
    prop_assert!(
        !out.lines().any(|l| l.ends_with(' ') || l.ends_with('\t')),
        "trailing spaces:\n{}",
        out
    );
    Ok(())
}

/// Every diagnostic span lies inside `text`, on character boundaries.
fn spans_inside(text: &str, p: &Parsed) -> Result<(), TestCaseError> {
    for d in &p.diagnostics {
        for s in std::iter::once(d.span).chain(d.labels.iter().map(|l| l.span)) {
            let (a, b) = (s.start as usize, s.end as usize);
            prop_assert!(
                a <= b && b <= text.len() && text.is_char_boundary(a) && text.is_char_boundary(b),
                "span {:?} of {:?} outside {:?}",
                s,
                d.message,
                text
            );
        }
    }
    Ok(())
}

/// Tokens for generating almost-programs.
const TOKENS: &[&str] = &[
    "scene",
    "plan",
    "code",
    "demo",
    "use",
    "kind",
    "relation",
    "action",
    "primitive",
    "predicate",
    "axiom",
    "alias",
    "frame",
    "workspace",
    "from",
    "to",
    "step",
    "let",
    "t",
    "start",
    "end",
    "not",
    "and",
    "or",
    "forall",
    "exists",
    "true",
    "a",
    "b",
    "f",
    "std::x",
    "1",
    "-0.5",
    "1e-7",
    "\"x y\"",
    "\"q\\\"\"",
    "{",
    "}",
    "(",
    ")",
    ",",
    ":",
    ";",
    ".",
    "=",
    "->",
    "<->",
    "<",
    ">=",
    "+",
    "-",
    "*",
    "/",
    "@frames",
    "// c\n",
    "//\n",
    "\n",
    " ",
    "\n\n",
    "\"",
    "é",
    "\\",
];

fn soup() -> impl Strategy<Value = String> {
    vec(select(TOKENS), 0..40).prop_map(|ts| {
        let mut s = String::new();
        for t in ts {
            s.push_str(t);
            s.push(' ');
        }
        s
    })
}

// ---------------------------------------------------------------- a noisy printer

/// Writes a tree in valid but deliberately non-canonical syntax: random
/// whitespace, blank lines and comments between any two tokens, redundant
/// parentheses, trailing commas, `;`, empty optional blocks, quoted
/// identifiers, demo sections shuffled and split, other number spellings.
struct Noisy {
    rng: u64,
    out: String,
    /// The comments written, as the parser stores them.
    comments: Vec<String>,
}

const NOISE_COMMENTS: &[&str] = &[
    "c",
    " a comment",
    "//",
    " \"quoted",
    " trailing spaces   ",
    " é ü",
    "",
    " {(",
];

impl Noisy {
    fn new(seed: u64) -> Noisy {
        Noisy {
            rng: seed | 1,
            out: String::new(),
            comments: Vec::new(),
        }
    }

    fn next(&mut self) -> u64 {
        // xorshift64*
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        self.rng.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }

    fn chance(&mut self, percent: u64) -> bool {
        self.below(100) < percent
    }

    /// Trivia before a token: never empty, sometimes a comment.
    fn sep(&mut self) {
        match self.below(20) {
            0..=10 => self.out.push(' '),
            11 | 12 => self.out.push('\n'),
            13 => self.out.push_str("\n\n  "),
            14 => self.out.push_str("\t "),
            _ => {
                let i = self.below(NOISE_COMMENTS.len() as u64) as usize;
                let text = format!("{}{}", NOISE_COMMENTS[i], self.comments.len());
                self.out.push_str(" //");
                self.out.push_str(&text);
                self.out.push('\n');
                self.comments.push(text.trim_end().to_string());
            }
        }
    }

    fn tok(&mut self, t: &str) {
        self.sep();
        self.out.push_str(t);
    }

    /// `items` separated by commas, with a trailing comma if `trailing` allows.
    fn list<T>(&mut self, items: &[T], trailing: bool, mut f: impl FnMut(&mut Noisy, &T)) {
        for (i, x) in items.iter().enumerate() {
            if i > 0 {
                self.tok(",");
            }
            f(self, x);
        }
        if trailing && !items.is_empty() && self.chance(30) {
            self.tok(",");
        }
    }

    fn string(&mut self, s: &str) {
        let mut q = String::from("\"");
        for c in s.chars() {
            match c {
                '"' => q.push_str("\\\""),
                '\\' => q.push_str("\\\\"),
                '\n' => q.push_str("\\n"),
                // A raw tab is allowed inside a string too.
                '\t' if self.chance(50) => q.push('\t'),
                '\t' => q.push_str("\\t"),
                c => q.push(c),
            }
        }
        q.push('"');
        self.tok(&q);
    }

    fn name(&mut self, n: &Name) {
        if grasp_compiler::fmt::is_identifier(&n.value) && self.chance(70) {
            self.tok(&n.value);
        } else {
            self.string(&n.value);
        }
    }

    fn ident(&mut self, i: &Ident) {
        self.tok(&i.name);
    }

    /// A spelling of `v` that reads back exactly.
    fn num_text(&mut self, v: f64) -> String {
        match self.below(3) {
            0 => format!("{v:e}"),
            1 => format!("{v:E}"),
            _ => format!("{v}"),
        }
    }

    /// A `signed_number`: the sign is part of the token.
    fn signed(&mut self, v: f64) {
        let t = self.num_text(v);
        self.tok(&t);
    }

    fn param(&mut self, p: &Param) {
        self.ident(&p.name);
        if let Some(t) = &p.ty {
            self.tok(":");
            self.ident(t);
        }
    }

    fn params(&mut self, ps: &[Param]) {
        self.tok("(");
        self.list(ps, true, Noisy::param);
        self.tok(")");
    }

    fn attrs(&mut self, attrs: &[Attr]) {
        if attrs.is_empty() && !self.chance(30) {
            return;
        }
        self.attr_block(attrs);
    }

    fn attr_block(&mut self, attrs: &[Attr]) {
        self.tok("{");
        self.list(attrs, true, |w, a| {
            w.ident(&a.name);
            if let Some(v) = &a.value {
                w.tok(":");
                w.value(v);
            }
        });
        self.tok("}");
    }

    fn value(&mut self, v: &Value) {
        match v {
            Value::Number(n) => self.signed(n.value),
            Value::Vector(ns, _) => {
                self.tok("(");
                self.list(ns, true, |w, n| w.signed(n.value));
                self.tok(")");
            }
            Value::Name(n) => self.name(n),
            Value::List(vs, _) => {
                self.tok("[");
                self.list(vs, true, Noisy::value);
                self.tok("]");
            }
        }
    }

    // ------------------------------------------------------------ expressions

    fn expr(&mut self, e: &Expr) {
        if self.chance(30) {
            // The canonical text, with noise where it has spaces.
            let text = grasp_compiler::fmt::expr(e);
            self.sep();
            let mut in_string = false;
            let mut escaped = false;
            for c in text.chars() {
                if in_string {
                    if escaped {
                        escaped = false;
                    } else if c == '\\' {
                        escaped = true;
                    } else if c == '"' {
                        in_string = false;
                    }
                } else if c == '"' {
                    in_string = true;
                } else if c == ' ' {
                    self.sep();
                    continue;
                }
                self.out.push(c);
            }
        } else {
            self.expr_parens(e);
        }
    }

    /// Every compound operand in parentheses, some others too.
    fn operand(&mut self, e: &Expr) {
        let compound = matches!(
            e,
            Expr::Binary { .. } | Expr::Unary { .. } | Expr::Quant { .. }
        );
        if compound || self.chance(10) {
            self.tok("(");
            self.expr_parens(e);
            self.tok(")");
        } else {
            self.expr_parens(e);
        }
    }

    fn expr_parens(&mut self, e: &Expr) {
        match e {
            Expr::Number(n) => {
                let v = n.value;
                if v.is_sign_negative() && self.chance(50) {
                    // `- 1` is folded into the literal `-1`.
                    self.tok("-");
                    let t = self.num_text(-v);
                    self.tok(&t);
                } else {
                    self.signed(v);
                }
            }
            Expr::Bool(b, _) => self.tok(if *b { "true" } else { "false" }),
            Expr::Var(i) => self.ident(i),
            Expr::Str(n) => self.string(&n.value),
            Expr::Call { callee, args, .. } => {
                self.ident(callee);
                self.tok("(");
                self.list(args, true, Noisy::expr);
                self.tok(")");
            }
            Expr::Tuple(items, _) => {
                self.tok("(");
                self.list(items, false, Noisy::expr);
                self.tok(")");
            }
            Expr::Unary { op, operand, .. } => {
                self.tok(match op {
                    UnOp::Not => "not",
                    UnOp::Neg => "-",
                });
                self.operand(operand);
            }
            Expr::Binary { op, lhs, rhs, .. } => {
                self.operand(lhs);
                self.tok(op.symbol());
                self.operand(rhs);
            }
            Expr::Quant {
                quantifier,
                vars,
                body,
                ..
            } => {
                self.tok(match quantifier {
                    Quantifier::Forall => "forall",
                    Quantifier::Exists => "exists",
                });
                self.list(vars, false, Noisy::param);
                self.tok(".");
                self.expr(body);
            }
        }
    }

    fn code_expr(&mut self, e: &CodeExpr) {
        match e {
            CodeExpr::Call { callee, args, .. } => {
                self.ident(callee);
                self.tok("(");
                self.list(args, true, Noisy::code_expr);
                self.tok(")");
            }
            CodeExpr::Ident(i) => self.ident(i),
            CodeExpr::Str(n) => self.string(&n.value),
            CodeExpr::Number(n) => self.signed(n.value),
        }
    }

    fn atom(&mut self, a: &Atom) {
        if a.negated {
            self.tok("not");
        }
        self.ident(&a.predicate);
        self.tok("(");
        self.list(&a.args, true, Noisy::name);
        self.tok(")");
    }

    fn clauses(&mut self, cs: &[Clause], optional: bool) {
        if optional && cs.is_empty() && !self.chance(30) {
            return;
        }
        self.tok("{");
        for c in cs {
            self.ident(&c.keyword);
            self.tok(":");
            self.list(&c.exprs, false, Noisy::expr);
        }
        self.tok("}");
    }

    // ------------------------------------------------------------ items

    fn file(&mut self, f: &File) {
        for item in &f.items {
            self.item(item);
        }
        self.sep();
    }

    fn item(&mut self, item: &Item) {
        match item {
            Item::Use(u) => {
                self.tok("use");
                self.tok(&u.path.join("::"));
            }
            Item::Scene(s) => {
                self.tok("scene");
                if let Some(n) = &s.name {
                    self.name(n);
                }
                self.tok("{");
                for e in &s.entries {
                    match e {
                        SceneEntry::Frame(i) => {
                            self.tok("frame");
                            self.ident(i);
                        }
                        SceneEntry::Workspace { min, max, .. } => {
                            self.tok("workspace");
                            self.tok("from");
                            self.tok("(");
                            self.list(min, false, |w, n| w.signed(n.value));
                            self.tok(")");
                            self.tok("to");
                            self.tok("(");
                            self.list(max, false, |w, n| w.signed(n.value));
                            self.tok(")");
                        }
                        SceneEntry::Object(o) => {
                            self.name(&o.name);
                            self.tok(":");
                            self.ident(&o.kind);
                            self.attrs(&o.attrs);
                        }
                        SceneEntry::Feature(f) => {
                            self.tok("feature");
                            self.name(&f.name);
                            self.attr_block(&f.attrs);
                        }
                    }
                }
                self.tok("}");
            }
            Item::Plan(p) => {
                self.tok("plan");
                if let Some(n) = &p.name {
                    self.name(n);
                }
                self.tok("{");
                for st in &p.steps {
                    self.tok(&st.number.value.to_string());
                    self.tok(":");
                    self.ident(&st.action);
                    for a in &st.args {
                        self.name(a);
                    }
                    if let Some(fr) = &st.frames {
                        self.tok("@frames");
                        self.tok("(");
                        self.list(&fr.frames, true, |w, n| w.tok(&n.value.to_string()));
                        self.tok(")");
                    }
                }
                self.tok("}");
            }
            Item::Code(c) => {
                self.tok("code");
                if let Some(n) = &c.name {
                    self.name(n);
                }
                self.tok("{");
                for st in &c.steps {
                    self.tok("step");
                    self.tok(&st.number.value.to_string());
                    self.tok("{");
                    for s in &st.body {
                        match s {
                            Stmt::Let { name, value, .. } => {
                                self.tok("let");
                                self.ident(name);
                                self.tok("=");
                                self.code_expr(value);
                            }
                            Stmt::Expr(e) => self.code_expr(e),
                        }
                        if self.chance(40) {
                            self.tok(";");
                        }
                    }
                    self.tok("}");
                }
                self.tok("}");
            }
            Item::Demo(d) => {
                self.tok("demo");
                if let Some(n) = &d.name {
                    self.name(n);
                }
                self.tok("{");
                for t in &d.steps {
                    self.timestep(t);
                }
                self.tok("}");
            }
            Item::Robot(r) => {
                self.tok("robot");
                self.ident(&r.name);
                self.attrs(&r.attrs);
            }
            Item::Kind(k) => {
                self.tok("kind");
                self.ident(&k.name);
                if let Some(p) = &k.parent {
                    self.tok(":");
                    self.ident(p);
                }
                self.attrs(&k.attrs);
            }
            Item::Relation(r) => {
                self.tok("relation");
                self.ident(&r.name);
                self.params(&r.params);
                if !r.aliases.is_empty() {
                    self.tok("alias");
                    self.list(&r.aliases, false, Noisy::ident);
                }
                self.clauses(&r.clauses, false);
            }
            Item::Action(a) => {
                self.tok("action");
                self.ident(&a.name);
                self.params(&a.params);
                self.clauses(&a.clauses, true);
            }
            Item::Primitive(p) => {
                self.tok("primitive");
                self.ident(&p.name);
                self.params(&p.params);
                if let Some(r) = &p.ret {
                    self.tok("->");
                    self.ident(r);
                }
                self.clauses(&p.clauses, true);
            }
            Item::Predicate(p) => {
                self.tok("predicate");
                self.ident(&p.name);
                self.params(&p.params);
                if let Some(d) = &p.definition {
                    self.tok("=");
                    self.expr(d);
                }
            }
            Item::Axiom(a) => {
                self.tok("axiom");
                self.ident(&a.name);
                self.params(&a.params);
                self.tok(":");
                self.expr(&a.body);
            }
        }
    }

    /// Sections in any order; `start` and `end` may be split in two or
    /// written empty.
    fn timestep(&mut self, t: &Timestep) {
        self.tok("t");
        self.tok(&t.number.value.to_string());
        self.tok("{");
        let mut queues: [Vec<(&str, &[Atom])>; 2] = [Vec::new(), Vec::new()];
        for (q, (kw, atoms)) in [("start", &t.start[..]), ("end", &t.end[..])]
            .into_iter()
            .enumerate()
        {
            if atoms.len() >= 2 && self.chance(30) {
                let (a, b) = atoms.split_at(1);
                queues[q].push((kw, a));
                queues[q].push((kw, b));
            } else if !atoms.is_empty() || self.chance(30) {
                queues[q].push((kw, atoms));
            }
        }
        // A random interleaving that keeps each section's parts in order.
        let [mut starts, mut ends] = queues;
        starts.reverse();
        ends.reverse();
        let mut sections = Vec::new();
        while !starts.is_empty() || !ends.is_empty() {
            let from_start = ends.is_empty() || (!starts.is_empty() && self.chance(50));
            let next = if from_start { starts.pop() } else { ends.pop() };
            sections.extend(next);
        }
        let n = sections.len();
        let action_at = self.below(n as u64 + 1) as usize;
        for (i, (kw, atoms)) in sections.iter().enumerate() {
            if i == action_at {
                self.action(t);
            }
            self.tok(kw);
            self.tok(":");
            self.list(atoms, true, Noisy::atom);
        }
        if action_at == n {
            self.action(t);
        }
        self.tok("}");
    }

    fn action(&mut self, t: &Timestep) {
        if let Some(a) = &t.action {
            self.tok("action");
            self.tok(":");
            self.atom(a);
        }
    }
}

// ---------------------------------------------------------------- properties

fn axiom_file(body: Expr) -> File {
    File {
        items: vec![Item::Axiom(AxiomDecl {
            name: Ident {
                name: "a".into(),
                span: sp(),
            },
            params: Vec::new(),
            body,
            span: sp(),
        })],
    }
}

/// A quantifier whose body is a `<->`: in `a -> (forall x. p <-> q) <-> r`
/// the parentheses are not needed (the body cannot take a second `<->`,
/// so `<-> r` would escape it), but without them the text reads as if
/// the body went on to the end. The formatter keeps them on purpose.
fn is_quant_ending_in_iff(inner: &str) -> bool {
    let p = parse0(&format!("axiom a(): {inner}"));
    matches!(
        p.file.items.first(),
        Some(Item::Axiom(AxiomDecl { body: Expr::Quant { body, .. }, .. }))
            if matches!(**body, Expr::Binary { op: BinOp::Iff, .. })
    )
}

/// Byte offsets of matching `(` `)` pairs outside strings that are neither
/// a call's nor a tuple's.
fn grouping_parens(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut stack: Vec<(usize, bool, bool)> = Vec::new(); // (at, is_call, has_comma)
    let mut out = Vec::new();
    let mut in_string = false;
    let mut escaped = false;
    for (i, &b) in bytes.iter().enumerate() {
        if in_string {
            if escaped {
                escaped = false;
            } else if b == b'\\' {
                escaped = true;
            } else if b == b'"' {
                in_string = false;
            }
            continue;
        }
        match b {
            b'"' => in_string = true,
            b'(' => {
                let call = i > 0 && (bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_');
                stack.push((i, call, false));
            }
            b',' => {
                if let Some(top) = stack.last_mut() {
                    top.2 = true;
                }
            }
            b')' => {
                if let Some((at, call, comma)) = stack.pop() {
                    if !call && !comma {
                        out.push((at, i));
                    }
                }
            }
            _ => {}
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// (a) parse(format(tree)) == tree, with no diagnostics; (b) formatting
    /// the reparsed tree gives the same text again.
    #[test]
    fn round_trip_and_idempotence(tree in file()) {
        let text = format_file(&tree, &[]);
        let p = parse0(&text);
        prop_assert!(p.diagnostics.is_empty(), "{:#?}\n{}", p.diagnostics, text);
        prop_assert_eq!(&p.file, &tree, "text:\n{}", text);
        prop_assert_eq!(format_file(&p.file, &p.comments), text.clone());
        prop_assert_eq!(format_source(&text).ok(), Some(text.clone()));
    }

    /// (c) Comments on their own lines anywhere, and at the ends of lines,
    /// survive once each and in order; the result is a fixpoint.
    #[test]
    fn comments_at_line_starts_and_ends(
        tree in file(),
        starts in vec((any::<prop::sample::Index>(), comment_text()), 0..8),
        ends in vec((any::<prop::sample::Index>(), comment_text()), 0..4),
    ) {
        let text = format_file(&tree, &[]);
        let lines: Vec<&str> = text.strip_suffix('\n').unwrap_or(&text).split('\n').collect();
        let n = lines.len();
        let mut before: Vec<Vec<String>> = vec![Vec::new(); n + 1];
        for (ix, c) in &starts {
            before[ix.index(n + 1)].push(c.clone());
        }
        let mut after: Vec<Option<String>> = vec![None; n];
        for (ix, c) in &ends {
            after[ix.index(n)] = Some(c.clone());
        }
        let mut with = String::new();
        let mut expected = Vec::new();
        for i in 0..=n {
            for c in &before[i] {
                with.push_str(&format!("//{c}\n"));
                expected.push(c.trim_end().to_string());
            }
            if let Some(line) = lines.get(i) {
                with.push_str(line);
                if let Some(c) = &after[i] {
                    with.push_str(&format!("  //{c}"));
                    expected.push(c.trim_end().to_string());
                }
                with.push('\n');
            }
        }
        check_formats(&with, &tree, &expected)?;
    }

    /// Comments between any two tokens (inside expressions, attribute
    /// lists, headers) survive once each and in order; the result is a
    /// fixpoint.
    #[test]
    fn comments_between_tokens(
        tree in file(),
        picks in vec((any::<prop::sample::Index>(), comment_text()), 1..6),
    ) {
        let text = format_file(&tree, &[]);
        let spots = token_boundaries(&text);
        prop_assume!(!spots.is_empty());
        let mut chosen: Vec<(usize, String)> = picks
            .iter()
            .map(|(ix, c)| (spots[ix.index(spots.len())], c.clone()))
            .collect();
        chosen.sort_by_key(|(at, _)| *at);
        chosen.dedup_by_key(|(at, _)| *at);
        let mut with = String::new();
        let mut last = 0;
        for (at, c) in &chosen {
            with.push_str(&text[last..*at]);
            with.push_str(&format!(" //{c}\n"));
            last = *at;
        }
        with.push_str(&text[last..]);
        let expected: Vec<String> = chosen.iter().map(|(_, c)| c.trim_end().to_string()).collect();
        check_formats(&with, &tree, &expected)?;
    }

    /// Non-canonical spellings of any tree, with comments between any two
    /// tokens: they parse to the tree, and format to a fixpoint that keeps
    /// the tree and every comment, in order.
    #[test]
    fn noisy_text_formats(tree in file(), seed in any::<u64>()) {
        let mut w = Noisy::new(seed);
        w.file(&tree);
        check_formats(&w.out, &tree, &w.comments)?;
    }

    /// (d) Arbitrary text never makes parsing or formatting panic, and
    /// diagnostics point into the text.
    #[test]
    fn arbitrary_strings_never_panic(text in any::<String>()) {
        let p = parse0(&text);
        spans_inside(&text, &p)?;
        let _ = format_source(&text);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in vec(any::<u8>(), 0..200)) {
        let text = String::from_utf8_lossy(&bytes);
        let p = parse0(&text);
        spans_inside(&text, &p)?;
        let _ = format_source(&text);
    }

    /// Almost-programs: no panics, diagnostics inside the text, and
    /// whatever parses formats to a fixpoint that keeps tree and comments.
    #[test]
    fn token_soup(text in soup()) {
        let p = parse0(&text);
        spans_inside(&text, &p)?;
        if !p.has_errors() {
            check_formats(&text, &p.file, &comment_texts(&p))?;
        } else {
            prop_assert!(format_source(&text).is_err());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 2048,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Many expressions alone, deeper than in whole files: printing takes
    /// the fewest parentheses, and they are enough.
    #[test]
    fn expressions_round_trip(e in expr_of_depth(6)) {
        let tree = axiom_file(e);
        let text = format_file(&tree, &[]);
        let p = parse0(&text);
        prop_assert!(p.diagnostics.is_empty(), "{:#?}\n{}", p.diagnostics, text);
        prop_assert_eq!(&p.file, &tree, "text:\n{}", text);
    }

    /// The parentheses are the fewest: dropping any grouping pair from the
    /// canonical text makes it fail to parse or mean something else.
    #[test]
    fn expressions_have_minimal_parens(e in expr_of_depth(5)) {
        let tree = axiom_file(e);
        let text = format_file(&tree, &[]);
        for (open, close) in grouping_parens(&text) {
            if is_quant_ending_in_iff(&text[open + 1..close]) {
                continue;
            }
            let mut fewer = String::new();
            fewer.push_str(&text[..open]);
            fewer.push_str(&text[open + 1..close]);
            fewer.push_str(&text[close + 1..]);
            let p = parse0(&fewer);
            prop_assert!(
                p.has_errors() || p.file != tree,
                "redundant parentheses at {}..{} in\n{}",
                open,
                close,
                text
            );
        }
    }
}

/// A feature's canonical form: one line, the path as a bracketed list; an
/// object named `feature` is still an object.
#[test]
fn features_have_a_canonical_form() {
    let text = "scene {\n  feature   \"red cord\"{path:[(0.40,0.1,0),(0.5,0.1,0.0),],\n color:red}\n  feature: cube\n}\n";
    let out = format_source(text).unwrap();
    assert_eq!(
        out,
        "scene {\n  feature \"red cord\" { path: [(0.4, 0.1, 0), (0.5, 0.1, 0)], color: red }\n  feature: cube\n}\n"
    );
    assert_eq!(format_source(&out).unwrap(), out);
    let parsed = parse(FileId(0), &out);
    let Some(Item::Scene(s)) = parsed.file.items.first() else {
        panic!("no scene")
    };
    assert!(matches!(&s.entries[0], SceneEntry::Feature(f) if f.name.value == "red cord"));
    assert!(matches!(&s.entries[1], SceneEntry::Object(o) if o.name.value == "feature"));
}
