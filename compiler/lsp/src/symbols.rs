//! What a position in a document names: every name of the syntax tree
//! with its role (object, kind, relation, action, primitive, ...), found by
//! one walk over the tree the importer or the parser produced, so grasp
//! source and imported JSON (whose spans point inside its strings) are
//! served alike.

use grasp_compiler::ir::Program;
use grasp_compiler::resolve::{ActionSpace, Ty};
use grasp_compiler::source::Span;
use grasp_compiler::syntax::ast::{CodeExpr, Expr, File, Item, SceneEntry, Stmt};

/// What a name in the document names: it decides the hover and where
/// "go to definition" goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// A scene object.
    Object,
    /// A polyline feature of the scene.
    Feature,
    /// A kind: the one an object is declared with (`block` in `cube: block`),
    /// or the name or parent of a `kind` declaration.
    Kind,
    /// A relation (`left`, `on_top_of`, ...).
    Relation,
    /// A plan action (`pick`, `place`, ...), in a plan step or its declaration.
    Action,
    /// A demo action (the Video2Demo vocabulary).
    DemoAction,
    /// A primitive (`moveto`, `getpos`, ...), called in code or declared.
    Primitive,
    /// A predicate: declared, in an atom of a demo step, or called in a
    /// declaration's formula.
    Predicate,
    /// A `let` variable of a code step; `def` is where it is bound.
    Variable {
        /// The variable's name in the `let` that binds it.
        def: Span,
    },
}

/// Records one name: its span, role, text and plan step.
type Push<'a> = &'a mut dyn FnMut(Span, Role, &str, Option<u32>);

/// One name of the file, with what it names.
#[derive(Debug, Clone)]
pub struct Occurrence {
    /// Where the name is (inside a string, in imported JSON).
    pub span: Span,
    /// What it names.
    pub role: Role,
    /// The name's text.
    pub name: String,
    /// For plan steps: the step number whose argument this is.
    pub step: Option<u32>,
}

/// Every name in the file, in tree order: one arm per kind of item and of
/// name in it (a walk of the whole tree, long because the tree has many
/// kinds of node).
pub fn occurrences(file: &File, program: &Program) -> Vec<Occurrence> {
    let mut out = Vec::new();
    let mut push = |span: Span, role: Role, name: &str, step: Option<u32>| {
        if !name.is_empty() {
            out.push(Occurrence {
                span,
                role,
                name: name.to_string(),
                step,
            });
        }
    };
    let env = &program.env;
    let entity = |name: &str| {
        if program.find_object(name).is_some() {
            Role::Object
        } else if program
            .features
            .iter()
            .any(|f| f.key == grasp_compiler::syntax::ast::name_key(name))
        {
            Role::Feature
        } else if env.relation(name).is_some() {
            Role::Relation
        } else {
            Role::Object
        }
    };
    for item in &file.items {
        match item {
            Item::Scene(s) => {
                for e in &s.entries {
                    match e {
                        SceneEntry::Object(o) => {
                            push(o.name.span, Role::Object, &o.name.value, None);
                            push(o.kind.span, Role::Kind, &o.kind.name, None);
                        }
                        SceneEntry::Feature(f) => {
                            push(f.name.span, Role::Feature, &f.name.value, None)
                        }
                        _ => {}
                    }
                }
            }
            Item::Plan(p) => {
                for s in &p.steps {
                    let step = Some(s.number.value);
                    push(s.action.span, Role::Action, &s.action.name, step);
                    let params = env
                        .action(ActionSpace::Plan, &s.action.name)
                        .map(|a| a.params.clone())
                        .unwrap_or_default();
                    for (i, a) in s.args.iter().enumerate() {
                        let role = match params.get(i).map(|p| &p.ty) {
                            Some(Ty::Relation) => Role::Relation,
                            Some(Ty::Feature) => Role::Feature,
                            Some(Ty::Object(_)) => Role::Object,
                            _ => entity(&a.value),
                        };
                        push(a.span, role, &a.value, step);
                    }
                }
            }
            Item::Code(c) => {
                for s in &c.steps {
                    let mut lets: Vec<(String, Span)> = Vec::new();
                    for st in &s.body {
                        let e = match st {
                            Stmt::Let { name, value, .. } => {
                                code_expr(value, &lets, &entity, &mut push);
                                lets.push((name.name.clone(), name.span));
                                push(
                                    name.span,
                                    Role::Variable { def: name.span },
                                    &name.name,
                                    None,
                                );
                                continue;
                            }
                            Stmt::Expr(e) => e,
                        };
                        code_expr(e, &lets, &entity, &mut push);
                    }
                }
            }
            Item::Demo(d) => {
                for t in &d.steps {
                    let atoms = t.start.iter().chain(&t.end);
                    for a in atoms {
                        push(a.predicate.span, Role::Predicate, &a.predicate.name, None);
                        for n in &a.args {
                            push(n.span, entity(&n.value), &n.value, None);
                        }
                    }
                    if let Some(a) = &t.action {
                        push(a.predicate.span, Role::DemoAction, &a.predicate.name, None);
                        for n in &a.args {
                            push(n.span, entity(&n.value), &n.value, None);
                        }
                    }
                }
            }
            Item::Kind(k) => {
                push(k.name.span, Role::Kind, &k.name.name, None);
                if let Some(p) = &k.parent {
                    push(p.span, Role::Kind, &p.name, None);
                }
            }
            Item::Relation(r) => {
                push(r.name.span, Role::Relation, &r.name.name, None);
                for c in &r.clauses {
                    for e in &c.exprs {
                        expr(e, &mut push);
                    }
                }
            }
            Item::Action(a) => {
                push(a.name.span, Role::Action, &a.name.name, None);
                for c in &a.clauses {
                    for e in &c.exprs {
                        expr(e, &mut push);
                    }
                }
            }
            Item::Primitive(p) => {
                push(p.name.span, Role::Primitive, &p.name.name, None);
                for c in &p.clauses {
                    for e in &c.exprs {
                        expr(e, &mut push);
                    }
                }
            }
            Item::Predicate(p) => {
                push(p.name.span, Role::Predicate, &p.name.name, None);
                if let Some(e) = &p.definition {
                    expr(e, &mut push);
                }
            }
            _ => {}
        }
    }
    out
}

fn code_expr(e: &CodeExpr, lets: &[(String, Span)], entity: &dyn Fn(&str) -> Role, push: Push<'_>) {
    match e {
        CodeExpr::Call { callee, args, .. } => {
            push(callee.span, Role::Primitive, &callee.name, None);
            for a in args {
                code_expr(a, lets, entity, push);
            }
        }
        CodeExpr::Ident(i) => match lets.iter().rev().find(|(n, _)| *n == i.name) {
            Some((_, def)) => push(i.span, Role::Variable { def: *def }, &i.name, None),
            None => push(i.span, entity(&i.name), &i.name, None),
        },
        CodeExpr::Str(n) => push(n.span, entity(&n.value), &n.value, None),
        CodeExpr::Number(_) => {}
    }
}

/// Calls inside declarations: relations and predicates used in formulas.
fn expr(e: &Expr, push: Push<'_>) {
    match e {
        Expr::Call { callee, args, .. } => {
            push(callee.span, Role::Predicate, &callee.name, None);
            for a in args {
                expr(a, push);
            }
        }
        Expr::Unary { operand, .. } => expr(operand, push),
        Expr::Binary { lhs, rhs, .. } => {
            expr(lhs, push);
            expr(rhs, push);
        }
        Expr::Tuple(items, _) => {
            for a in items {
                expr(a, push);
            }
        }
        Expr::Quant { body, .. } => expr(body, push),
        _ => {}
    }
}

/// The occurrence under a byte offset (the innermost, the last one that
/// contains it; an offset just after a name counts, as editors put the
/// cursor there).
pub fn at(
    occ: &[Occurrence],
    file: grasp_compiler::source::FileId,
    offset: usize,
) -> Option<&Occurrence> {
    let offset = u32::try_from(offset).unwrap_or(u32::MAX);
    occ.iter()
        .filter(|o| o.span.file == file && o.span.start <= offset && offset <= o.span.end)
        .min_by_key(|o| o.span.len())
}
