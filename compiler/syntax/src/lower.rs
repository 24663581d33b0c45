//! pest pairs → owned syntax tree. Literal problems (a number that is not
//! finite, an unknown string escape) become diagnostics here; the grammar
//! guarantees the shape, so a pair that is not where the grammar puts it is
//! skipped rather than trusted.

use super::ast::*;
use super::Rule;
use crate::diagnostic::Diagnostic;
use crate::findings::SyntaxFinding;
use crate::source::{FileId, Span};
use pest::iterators::Pair;

/// Longest chain of binary operators of one precedence level, so the tree
/// (and every recursive pass over it) stays shallow.
const MAX_CHAIN: usize = 256;

pub(super) struct Lowerer<'c> {
    file: FileId,
    base: usize,
    /// Comment spans of the file (absolute offsets), to keep them out of
    /// node spans.
    comments: &'c [super::Comment],
    pub(super) diagnostics: Vec<Diagnostic>,
}

type P<'i> = Pair<'i, Rule>;

impl<'c> Lowerer<'c> {
    pub(super) fn new(file: FileId, base: usize, comments: &'c [super::Comment]) -> Lowerer<'c> {
        Lowerer {
            file,
            base,
            comments,
            diagnostics: Vec::new(),
        }
    }

    /// The span of a pair without the whitespace and comments pest leaves
    /// at its end when an optional or repeated part after it did not match.
    fn span(&self, p: &P<'_>) -> Span {
        let s = p.as_span();
        let text = p.as_str();
        let start = self.base + s.start();
        let mut len = text.len();
        loop {
            len = text.get(..len).map_or(0, |t| {
                t.trim_end_matches(|c: char| c.is_ascii_whitespace()).len()
            });
            let end = start + len;
            // Comments are in order and do not overlap: only the last one
            // that starts before `end` can contain it.
            let before = self
                .comments
                .partition_point(|c| (c.span.start as usize) < end);
            match before.checked_sub(1).and_then(|i| self.comments.get(i)) {
                Some(c) if end <= c.span.end as usize && c.span.start as usize >= start => {
                    len = c.span.start as usize - start;
                }
                _ => break,
            }
        }
        Span::new(self.file, start, start + len)
    }

    fn ident(&self, p: P<'_>) -> Ident {
        Ident {
            span: self.span(&p),
            name: p.as_str().to_string(),
        }
    }

    fn name(&mut self, p: P<'_>) -> Name {
        // `name = { string | ident }`, or a bare string/ident.
        let p = if p.as_rule() == Rule::name {
            match p.into_inner().next() {
                Some(q) => q,
                None => {
                    return Name {
                        value: String::new(),
                        span: Span::default(),
                    }
                }
            }
        } else {
            p
        };
        match p.as_rule() {
            Rule::string => self.string(p),
            _ => Name {
                span: self.span(&p),
                value: p.as_str().to_string(),
            },
        }
    }

    fn string(&mut self, p: P<'_>) -> Name {
        let span = self.span(&p);
        let raw = p.into_inner().next().map(|i| i.as_str()).unwrap_or("");
        let mut value = String::with_capacity(raw.len());
        let mut chars = raw.char_indices();
        while let Some((i, c)) = chars.next() {
            if c != '\\' {
                value.push(c);
                continue;
            }
            match chars.next() {
                Some((_, '"')) => value.push('"'),
                Some((_, '\\')) => value.push('\\'),
                Some((_, 'n')) => value.push('\n'),
                Some((_, 't')) => value.push('\t'),
                Some((j, other)) => {
                    let at = span.start as usize + 1 + i;
                    let finding = SyntaxFinding::UnknownEscape {
                        span: Span::new(self.file, at, at + 1 + (j - i) + other.len_utf8() - 1),
                        escape: other,
                    };
                    self.diagnostics.push(finding.diagnostic());
                    value.push(other);
                }
                None => {}
            }
        }
        Name { value, span }
    }

    fn number(&mut self, p: P<'_>) -> Number {
        let span = self.span(&p);
        let text: String = p.as_str().chars().filter(|c| !c.is_whitespace()).collect();
        let value = match text.parse::<f64>() {
            Ok(v) if v.is_finite() => v,
            _ => {
                let finding = SyntaxFinding::NotFinite {
                    span,
                    text: text.to_string(),
                };
                self.diagnostics.push(finding.diagnostic());
                0.0
            }
        };
        Number { value, span }
    }

    fn step_no(&mut self, p: P<'_>) -> StepNo {
        let span = self.span(&p);
        let value = p.as_str().parse::<u32>().unwrap_or_else(|_| {
            let finding = SyntaxFinding::StepNumberTooLarge {
                span,
                text: p.as_str().to_string(),
            };
            self.diagnostics.push(finding.diagnostic());
            0
        });
        StepNo { value, span }
    }

    pub(super) fn item(&mut self, p: P<'_>) -> Option<Item> {
        Some(match p.as_rule() {
            Rule::use_decl => Item::Use(self.use_decl(p)),
            Rule::scene => Item::Scene(self.scene(p)),
            Rule::plan => Item::Plan(self.plan(p)),
            Rule::code => Item::Code(self.code(p)),
            Rule::demo => Item::Demo(self.demo(p)),
            Rule::kind_decl => Item::Kind(self.kind_decl(p)),
            Rule::robot_decl => Item::Robot(self.robot_decl(p)),
            Rule::relation_decl => Item::Relation(self.relation_decl(p)),
            Rule::action_decl => Item::Action(self.action_decl(p)),
            Rule::primitive_decl => Item::Primitive(self.primitive_decl(p)),
            Rule::predicate_decl => Item::Predicate(self.predicate_decl(p)),
            Rule::axiom_decl => Item::Axiom(self.axiom_decl(p)),
            _ => return None,
        })
    }

    fn use_decl(&mut self, p: P<'_>) -> UseDecl {
        let span = self.span(&p);
        let path = p
            .into_inner()
            .find(|q| q.as_rule() == Rule::module_path)
            .map(|q| q.as_str().split("::").map(str::to_string).collect())
            .unwrap_or_default();
        UseDecl { path, span }
    }

    fn opt_name<'i>(
        &mut self,
        inner: &mut std::iter::Peekable<impl Iterator<Item = P<'i>>>,
    ) -> Option<Name> {
        if inner.peek().map(|q| q.as_rule()) == Some(Rule::name) {
            inner.next().map(|q| self.name(q))
        } else {
            None
        }
    }

    fn scene(&mut self, p: P<'_>) -> Scene {
        let span = self.span(&p);
        let mut inner = p
            .into_inner()
            .filter(|q| q.as_rule() != Rule::kw_scene)
            .peekable();
        let name = self.opt_name(&mut inner);
        let mut entries = Vec::new();
        for q in inner {
            match q.as_rule() {
                Rule::frame_decl => {
                    if let Some(id) = q.into_inner().find(|x| x.as_rule() == Rule::ident) {
                        entries.push(SceneEntry::Frame(self.ident(id)));
                    }
                }
                Rule::workspace_decl => {
                    let wspan = self.span(&q);
                    let vecs: Vec<[Number; 3]> = q
                        .into_inner()
                        .filter(|x| x.as_rule() == Rule::vec3)
                        .map(|v| self.vec3(v))
                        .collect();
                    if let [min, max] = vecs.as_slice() {
                        entries.push(SceneEntry::Workspace {
                            min: *min,
                            max: *max,
                            span: wspan,
                        });
                    }
                }
                Rule::object_decl => entries.push(SceneEntry::Object(self.object_decl(q))),
                Rule::feature_decl => entries.push(SceneEntry::Feature(self.feature_decl(q))),
                _ => {}
            }
        }
        Scene {
            name,
            entries,
            span,
        }
    }

    fn vec3(&mut self, p: P<'_>) -> [Number; 3] {
        let span = self.span(&p);
        let ns: Vec<Number> = p.into_inner().map(|n| self.number(n)).collect();
        match ns.as_slice() {
            [a, b, c] => [*a, *b, *c],
            _ => [Number { value: 0.0, span }; 3],
        }
    }

    fn object_decl(&mut self, p: P<'_>) -> ObjectDecl {
        let span = self.span(&p);
        let mut inner = p.into_inner();
        let name = inner.next().map(|q| self.name(q));
        let kind = inner.next().map(|q| self.ident(q));
        let attrs = inner.next().map(|q| self.attr_block(q)).unwrap_or_default();
        ObjectDecl {
            name: name.unwrap_or(Name {
                value: String::new(),
                span,
            }),
            kind: kind.unwrap_or(Ident {
                name: String::new(),
                span,
            }),
            attrs,
            span,
        }
    }

    fn feature_decl(&mut self, p: P<'_>) -> FeatureDecl {
        let span = self.span(&p);
        let mut name = None;
        let mut attrs = Vec::new();
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::name => name = Some(self.name(q)),
                Rule::attr_block => attrs = self.attr_block(q),
                _ => {}
            }
        }
        FeatureDecl {
            name: name.unwrap_or(Name {
                value: String::new(),
                span,
            }),
            attrs,
            span,
        }
    }

    fn attr_block(&mut self, p: P<'_>) -> Vec<Attr> {
        p.into_inner()
            .filter(|q| q.as_rule() == Rule::attr)
            .map(|q| self.attr(q))
            .collect()
    }

    fn attr(&mut self, p: P<'_>) -> Attr {
        let span = self.span(&p);
        let mut inner = p.into_inner();
        let name = inner.next().map(|q| self.ident(q)).unwrap_or(Ident {
            name: String::new(),
            span,
        });
        let value = inner.next().and_then(|v| self.value(v));
        Attr { name, value, span }
    }

    fn value(&mut self, p: P<'_>) -> Option<Value> {
        let q = p.into_inner().next()?;
        if q.as_rule() == Rule::list {
            let span = self.span(&q);
            let items = q.into_inner().map(|i| self.item_value(i)).collect();
            return Some(Value::List(items, span));
        }
        Some(self.item_value(q))
    }

    /// A value that is not a list (the grammar does not nest lists).
    fn item_value(&mut self, q: P<'_>) -> Value {
        match q.as_rule() {
            Rule::vec => {
                let span = self.span(&q);
                Value::Vector(q.into_inner().map(|n| self.number(n)).collect(), span)
            }
            Rule::signed_number => Value::Number(self.number(q)),
            _ => Value::Name(self.name(q)),
        }
    }

    fn plan(&mut self, p: P<'_>) -> Plan {
        let span = self.span(&p);
        let mut inner = p
            .into_inner()
            .filter(|q| q.as_rule() != Rule::kw_plan)
            .peekable();
        let name = self.opt_name(&mut inner);
        let steps = inner
            .filter(|q| q.as_rule() == Rule::plan_step)
            .map(|q| self.plan_step(q))
            .collect();
        Plan { name, steps, span }
    }

    fn plan_step(&mut self, p: P<'_>) -> PlanStep {
        let span = self.span(&p);
        let mut number = StepNo { value: 0, span };
        let mut action = Ident {
            name: String::new(),
            span,
        };
        let mut args = Vec::new();
        let mut frames = None;
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::step_no => number = self.step_no(q),
                Rule::ident => action = self.ident(q),
                Rule::name => args.push(self.name(q)),
                Rule::frames => {
                    let fspan = self.span(&q);
                    frames = Some(Frames {
                        frames: q.into_inner().map(|n| self.step_no(n)).collect(),
                        span: fspan,
                    });
                }
                _ => {}
            }
        }
        PlanStep {
            number,
            action,
            args,
            frames,
            span,
        }
    }

    fn code(&mut self, p: P<'_>) -> Code {
        let span = self.span(&p);
        let mut inner = p
            .into_inner()
            .filter(|q| q.as_rule() != Rule::kw_code)
            .peekable();
        let name = self.opt_name(&mut inner);
        let steps = inner
            .filter(|q| q.as_rule() == Rule::code_step)
            .map(|q| self.code_step(q))
            .collect();
        Code { name, steps, span }
    }

    fn code_step(&mut self, p: P<'_>) -> CodeStep {
        let span = self.span(&p);
        let mut number = StepNo { value: 0, span };
        let mut body = Vec::new();
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::step_no => number = self.step_no(q),
                Rule::let_stmt => {
                    let sspan = self.span(&q);
                    let mut it = q.into_inner().filter(|x| x.as_rule() != Rule::kw_let);
                    let name = it.next().map(|x| self.ident(x));
                    let value = it.next().map(|x| self.code_expr(x));
                    if let (Some(name), Some(value)) = (name, value) {
                        body.push(Stmt::Let {
                            name,
                            value,
                            span: sspan,
                        });
                    }
                }
                Rule::expr_stmt => {
                    if let Some(e) = q.into_inner().next() {
                        body.push(Stmt::Expr(self.code_expr(e)));
                    }
                }
                _ => {}
            }
        }
        CodeStep { number, body, span }
    }

    fn code_expr(&mut self, p: P<'_>) -> CodeExpr {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::code_call => {
                let mut it = p.into_inner();
                let callee = it.next().map(|x| self.ident(x)).unwrap_or(Ident {
                    name: String::new(),
                    span,
                });
                let args = it.map(|x| self.code_expr(x)).collect();
                CodeExpr::Call { callee, args, span }
            }
            Rule::string => CodeExpr::Str(self.string(p)),
            Rule::number_lit => match p.into_inner().next() {
                Some(n) => CodeExpr::Number(self.number(n)),
                None => CodeExpr::Number(Number { value: 0.0, span }),
            },
            _ => CodeExpr::Ident(self.ident(p)),
        }
    }

    fn demo(&mut self, p: P<'_>) -> Demo {
        let span = self.span(&p);
        let mut inner = p
            .into_inner()
            .filter(|q| q.as_rule() != Rule::kw_demo)
            .peekable();
        let name = self.opt_name(&mut inner);
        let steps = inner
            .filter(|q| q.as_rule() == Rule::timestep)
            .map(|q| self.timestep(q))
            .collect();
        Demo { name, steps, span }
    }

    fn timestep(&mut self, p: P<'_>) -> Timestep {
        let span = self.span(&p);
        let mut t = Timestep {
            number: StepNo { value: 0, span },
            start: Vec::new(),
            action: None,
            end: Vec::new(),
            span,
        };
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::step_no => t.number = self.step_no(q),
                Rule::start_section => t.start.extend(self.atom_list(q)),
                Rule::end_section => t.end.extend(self.atom_list(q)),
                Rule::action_section => {
                    if let Some(a) = q.into_inner().find(|x| x.as_rule() == Rule::atom) {
                        t.action = Some(self.atom(a));
                    }
                }
                _ => {}
            }
        }
        t
    }

    fn atom_list(&mut self, p: P<'_>) -> Vec<Atom> {
        p.into_inner()
            .filter(|q| q.as_rule() == Rule::atom_list)
            .flat_map(|l| l.into_inner())
            .map(|a| self.atom(a))
            .collect()
    }

    fn atom(&mut self, p: P<'_>) -> Atom {
        let span = self.span(&p);
        let mut atom = Atom {
            negated: false,
            predicate: Ident {
                name: String::new(),
                span,
            },
            args: Vec::new(),
            span,
        };
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::negation => atom.negated = true,
                Rule::ident => atom.predicate = self.ident(q),
                Rule::name => atom.args.push(self.name(q)),
                _ => {}
            }
        }
        atom
    }

    fn kind_decl(&mut self, p: P<'_>) -> KindDecl {
        let span = self.span(&p);
        let mut idents = Vec::new();
        let mut attrs = Vec::new();
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::ident => idents.push(self.ident(q)),
                Rule::attr_block => attrs = self.attr_block(q),
                _ => {}
            }
        }
        let mut idents = idents.into_iter();
        KindDecl {
            name: idents.next().unwrap_or(Ident {
                name: String::new(),
                span,
            }),
            parent: idents.next(),
            attrs,
            span,
        }
    }

    fn robot_decl(&mut self, p: P<'_>) -> RobotDecl {
        let span = self.span(&p);
        let mut name = None;
        let mut attrs = Vec::new();
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::ident => name = Some(self.ident(q)),
                Rule::attr_block => attrs = self.attr_block(q),
                _ => {}
            }
        }
        RobotDecl {
            name: name.unwrap_or(Ident {
                name: String::new(),
                span,
            }),
            attrs,
            span,
        }
    }

    fn params(&mut self, p: P<'_>) -> Vec<Param> {
        p.into_inner()
            .filter(|q| q.as_rule() == Rule::param)
            .map(|q| self.param(q))
            .collect()
    }

    fn param(&mut self, p: P<'_>) -> Param {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let name = it.next().map(|q| self.ident(q)).unwrap_or(Ident {
            name: String::new(),
            span,
        });
        let ty = it.next().map(|q| self.ident(q));
        Param { name, ty, span }
    }

    fn clauses(&mut self, p: P<'_>) -> Vec<Clause> {
        p.into_inner()
            .filter(|q| q.as_rule() == Rule::clause)
            .map(|q| {
                let span = self.span(&q);
                let mut it = q.into_inner();
                let keyword = it.next().map(|k| self.ident(k)).unwrap_or(Ident {
                    name: String::new(),
                    span,
                });
                let exprs = it.map(|e| self.expr(e)).collect();
                Clause {
                    keyword,
                    exprs,
                    span,
                }
            })
            .collect()
    }

    fn relation_decl(&mut self, p: P<'_>) -> RelationDecl {
        let span = self.span(&p);
        let mut r = RelationDecl {
            name: Ident {
                name: String::new(),
                span,
            },
            params: Vec::new(),
            aliases: Vec::new(),
            clauses: Vec::new(),
            span,
        };
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::ident => r.name = self.ident(q),
                Rule::param_list => r.params = self.params(q),
                Rule::alias_list => {
                    r.aliases = q
                        .into_inner()
                        .filter(|x| x.as_rule() == Rule::ident)
                        .map(|x| self.ident(x))
                        .collect()
                }
                Rule::clause_block => r.clauses = self.clauses(q),
                _ => {}
            }
        }
        r
    }

    fn action_decl(&mut self, p: P<'_>) -> ActionDecl {
        let span = self.span(&p);
        let mut a = ActionDecl {
            name: Ident {
                name: String::new(),
                span,
            },
            params: Vec::new(),
            clauses: Vec::new(),
            span,
        };
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::ident => a.name = self.ident(q),
                Rule::param_list => a.params = self.params(q),
                Rule::clause_block => a.clauses = self.clauses(q),
                _ => {}
            }
        }
        a
    }

    fn primitive_decl(&mut self, p: P<'_>) -> PrimitiveDecl {
        let span = self.span(&p);
        let mut d = PrimitiveDecl {
            name: Ident {
                name: String::new(),
                span,
            },
            params: Vec::new(),
            ret: None,
            clauses: Vec::new(),
            span,
        };
        let mut seen_name = false;
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::ident if !seen_name => {
                    d.name = self.ident(q);
                    seen_name = true;
                }
                Rule::ident => d.ret = Some(self.ident(q)),
                Rule::param_list => d.params = self.params(q),
                Rule::clause_block => d.clauses = self.clauses(q),
                _ => {}
            }
        }
        d
    }

    fn predicate_decl(&mut self, p: P<'_>) -> PredicateDecl {
        let span = self.span(&p);
        let mut d = PredicateDecl {
            name: Ident {
                name: String::new(),
                span,
            },
            params: Vec::new(),
            definition: None,
            span,
        };
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::ident => d.name = self.ident(q),
                Rule::param_list => d.params = self.params(q),
                Rule::expr => d.definition = Some(self.expr(q)),
                _ => {}
            }
        }
        d
    }

    fn axiom_decl(&mut self, p: P<'_>) -> AxiomDecl {
        let span = self.span(&p);
        let mut name = Ident {
            name: String::new(),
            span,
        };
        let mut params = Vec::new();
        let mut body = Expr::Bool(true, span);
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::ident => name = self.ident(q),
                Rule::param_list => params = self.params(q),
                Rule::expr => body = self.expr(q),
                _ => {}
            }
        }
        AxiomDecl {
            name,
            params,
            body,
            span,
        }
    }

    // -------------------------------------------------------------- expressions

    /// The expression a parse node is: one arm per rule of the grammar's
    /// expressions.
    fn expr(&mut self, p: P<'_>) -> Expr {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::expr => match p.into_inner().next() {
                Some(q) => self.expr(q),
                None => Expr::Bool(true, span),
            },
            Rule::quant => {
                let mut quantifier = Quantifier::Forall;
                let mut vars = Vec::new();
                let mut body = Expr::Bool(true, span);
                for q in p.into_inner() {
                    match q.as_rule() {
                        Rule::kw_forall => quantifier = Quantifier::Forall,
                        Rule::kw_exists => quantifier = Quantifier::Exists,
                        Rule::bound_vars => {
                            vars = q.into_inner().map(|v| self.param(v)).collect();
                        }
                        _ => body = self.expr(q),
                    }
                }
                Expr::Quant {
                    quantifier,
                    vars,
                    body: Box::new(body),
                    span,
                }
            }
            Rule::iff
            | Rule::implies
            | Rule::disj
            | Rule::conj
            | Rule::cmp
            | Rule::sum
            | Rule::product => self.binary_chain(p),
            Rule::negated | Rule::unary => {
                let mut it = p.into_inner();
                let first = it.next();
                match (first, it.next()) {
                    (Some(op), Some(operand)) => {
                        let operand = self.expr(operand);
                        if op.as_rule() == Rule::kw_not {
                            Expr::Unary {
                                op: UnOp::Not,
                                operand: Box::new(operand),
                                span,
                            }
                        } else if let Expr::Number(n) = operand {
                            // `-0.1` is one literal, so that printing and
                            // reparsing a negative number gives the same tree.
                            Expr::Number(Number {
                                value: -n.value,
                                span,
                            })
                        } else {
                            Expr::Unary {
                                op: UnOp::Neg,
                                operand: Box::new(operand),
                                span,
                            }
                        }
                    }
                    (Some(only), None) => self.expr(only),
                    _ => Expr::Bool(true, span),
                }
            }
            Rule::number_lit => match p.into_inner().next() {
                Some(n) => Expr::Number(self.number(n)),
                None => Expr::Number(Number { value: 0.0, span }),
            },
            Rule::kw_true => Expr::Bool(true, span),
            Rule::kw_false => Expr::Bool(false, span),
            Rule::string => Expr::Str(self.string(p)),
            Rule::ident | Rule::expr_ident => Expr::Var(self.ident(p)),
            Rule::expr_call => {
                let mut it = p.into_inner();
                let callee = it.next().map(|x| self.ident(x)).unwrap_or(Ident {
                    name: String::new(),
                    span,
                });
                let args = it.map(|x| self.expr(x)).collect();
                Expr::Call { callee, args, span }
            }
            Rule::paren => {
                let mut parts: Vec<Expr> = p.into_inner().map(|x| self.expr(x)).collect();
                if parts.len() == 1 {
                    parts.pop().unwrap_or(Expr::Bool(true, span))
                } else {
                    Expr::Tuple(parts, span)
                }
            }
            _ => Expr::Bool(true, span),
        }
    }

    /// `a op b op c` → a left-leaning tree; `->` leans right.
    fn binary_chain(&mut self, p: P<'_>) -> Expr {
        let span = self.span(&p);
        let rule = p.as_rule();
        let mut operands: Vec<Expr> = Vec::new();
        let mut ops: Vec<BinOp> = Vec::new();
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::kw_or => ops.push(BinOp::Or),
                Rule::kw_and => ops.push(BinOp::And),
                Rule::iff_op => ops.push(BinOp::Iff),
                Rule::implies_op => ops.push(BinOp::Implies),
                Rule::cmp_op | Rule::add_op | Rule::mul_op => ops.push(match q.as_str() {
                    "<=" => BinOp::Le,
                    ">=" => BinOp::Ge,
                    "==" => BinOp::Eq,
                    "!=" => BinOp::Ne,
                    "<" => BinOp::Lt,
                    ">" => BinOp::Gt,
                    "+" => BinOp::Add,
                    "-" => BinOp::Sub,
                    "*" => BinOp::Mul,
                    _ => BinOp::Div,
                }),
                _ => {
                    if operands.len() >= MAX_CHAIN {
                        let finding = SyntaxFinding::TooManyOperands {
                            span: self.span(&q),
                            limit: MAX_CHAIN,
                        };
                        self.diagnostics.push(finding.diagnostic());
                        // A stand-in of the chain's type, so that the
                        // checker adds no mismatch of its own.
                        let arithmetic = matches!(
                            ops.last(),
                            Some(BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div)
                        );
                        return if arithmetic {
                            Expr::Number(Number { value: 0.0, span })
                        } else {
                            Expr::Bool(true, span)
                        };
                    }
                    operands.push(self.expr(q));
                }
            }
        }
        if rule == Rule::implies {
            // Right-associative: fold from the right.
            let mut it = operands.into_iter().rev();
            let Some(mut acc) = it.next() else {
                return Expr::Bool(true, span);
            };
            for lhs in it {
                let s = lhs.span().to(acc.span());
                acc = Expr::Binary {
                    op: BinOp::Implies,
                    lhs: Box::new(lhs),
                    rhs: Box::new(acc),
                    span: s,
                };
            }
            return acc;
        }
        let mut it = operands.into_iter();
        let Some(mut acc) = it.next() else {
            return Expr::Bool(true, span);
        };
        for (op, rhs) in ops.into_iter().zip(it) {
            let s = acc.span().to(rhs.span());
            acc = Expr::Binary {
                op,
                lhs: Box::new(acc),
                rhs: Box::new(rhs),
                span: s,
            };
        }
        acc
    }
}
