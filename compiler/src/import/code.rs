//! Imported primitive code (the Python subset of [`super::python`]) as
//! grasp code, for every importer that reads code: LongVIL task files and
//! predictions. The one difference between them is how a string that names
//! an object is read — as written in a task file, resolved against the
//! task's objects in a prediction — which the caller says.

use super::longvil::ACTION_PRIMITIVES;
use super::python::{PyExpr, PyStmt};
use super::text::is_ident;
use crate::source::Span;
use crate::syntax::ast::{CodeExpr, Ident, Name, Number, Stmt};

/// What a string argument of imported code is.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum ArgRole {
    /// Anything else: kept as a string.
    Plain,
    /// An object: `getpos`'s first argument, an action primitive's.
    Object,
    /// A relation: `getpos`'s second argument, an identifier in grasp.
    Relation,
}

/// A statement as grasp code; `object` reads each string that names an
/// object (its text and span).
pub(crate) fn code_stmt(st: &PyStmt, object: &mut dyn FnMut(&str, Span) -> Name) -> Stmt {
    match st {
        PyStmt::Assign {
            target,
            value,
            span,
        } => Stmt::Let {
            name: Ident {
                name: target.name.clone(),
                span: target.span,
            },
            value: code_expr(value, ArgRole::Plain, object),
            span: *span,
        },
        PyStmt::Expr(e) => Stmt::Expr(code_expr(e, ArgRole::Plain, object)),
    }
}

/// An expression as grasp code, in the role its call gives it.
pub(crate) fn code_expr(
    e: &PyExpr,
    role: ArgRole,
    object: &mut dyn FnMut(&str, Span) -> Name,
) -> CodeExpr {
    match e {
        PyExpr::Call { callee, args, span } => {
            let name = callee.name.as_str();
            let getpos = name == "getpos";
            let action = ACTION_PRIMITIVES.contains(&name);
            let args = args
                .iter()
                .enumerate()
                .map(|(i, a)| {
                    let role = match (getpos, action, i) {
                        (true, _, 0) | (_, true, 0) => ArgRole::Object,
                        (true, _, 1) => ArgRole::Relation,
                        _ => ArgRole::Plain,
                    };
                    code_expr(a, role, object)
                })
                .collect();
            CodeExpr::Call {
                callee: Ident {
                    name: callee.name.clone(),
                    span: callee.span,
                },
                args,
                span: *span,
            }
        }
        PyExpr::Str { value, span, .. } => match role {
            ArgRole::Relation if is_ident(value) => CodeExpr::Ident(Ident {
                name: value.clone(),
                span: *span,
            }),
            ArgRole::Object => CodeExpr::Str(object(value, *span)),
            _ => CodeExpr::Str(Name {
                value: value.clone(),
                span: *span,
            }),
        },
        PyExpr::Number { value, span } => CodeExpr::Number(Number {
            value: *value,
            span: *span,
        }),
        PyExpr::Name(n) => CodeExpr::Ident(Ident {
            name: n.name.clone(),
            span: n.span,
        }),
    }
}

/// An object's name as written.
pub(crate) fn as_written(value: &str, span: Span) -> Name {
    Name {
        value: value.to_string(),
        span,
    }
}
