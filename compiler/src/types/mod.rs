//! Type and arity checking of everything in a file — declarations' formulas,
//! the scene, the plan, the code and the demos — and lowering to the core IR.
//!
//! The checker keeps going after an error: an unknown kind still gives an
//! object (so later uses of it do not cascade into "unknown object"), an
//! ill-typed argument is reported and skipped.
//!
//! By part of the file: `formulas.rs` the declarations' formulas,
//! `scene.rs` objects and features, `plan.rs` the plan and its alignment
//! with the code, `code.rs` the code's calls and variables, `demo.rs`
//! demonstrations; `findings.rs` what they find, as data, and its words;
//! this module the checker and `check_items`, which runs them in order.

use crate::diagnostic::{did_you_mean, Diagnostic};
use crate::ir::{self, Arg, CallArg, FeatureId, ObjectId, Op, Reg};
use crate::resolve::{ActionSpace, Env, EnvBuilder, KindInfo, Module, ParamInfo, Ty, INTRINSICS};
use crate::source::Span;
use crate::syntax::ast::{self, name_key, BinOp, CodeExpr, Expr, Item, Stmt, UnOp, Value};
use std::collections::{BTreeMap, BTreeSet};

mod code;
mod demo;
pub mod findings;
mod formulas;
mod plan;
mod scene;

use findings::{DemoCallee, Entry, TypeFinding, Unknown, WorldPose};
use plan::align;

/// Options of the checker.
#[derive(Debug, Clone, Copy, Default)]
pub struct CheckOptions {
    /// Whether the file had syntax errors: plan/code alignment is then not
    /// reported, since a missing step is most likely one that did not parse.
    pub had_syntax_errors: bool,
    /// Predicates outside the declared vocabulary are errors in demos.
    pub strict: bool,
    /// Check the stdlib's declarations too, not only the file's.
    pub check_stdlib: bool,
}

/// Checks a file's items against an environment, collecting diagnostics, and
/// lowers them to the core IR ([`check_items`] runs it).
pub struct Checker<'e> {
    env: &'e Env,
    strict: bool,
    /// The file had syntax or import errors: what did not parse is missing,
    /// so gaps in numbering and unused variables are not findings.
    incomplete: bool,
    /// What the checks have found so far.
    pub diagnostics: Vec<Diagnostic>,
}

/// What a code variable holds.
#[derive(Debug, Clone)]
enum Val {
    Pos(Reg),
    Object(ObjectId),
    Relation(String),
    Feature(FeatureId),
    Number(f64),
}

impl Val {
    fn ty(&self) -> Ty {
        match self {
            Val::Pos(_) => Ty::Pos,
            Val::Object(_) => Ty::Object(None),
            Val::Relation(_) => Ty::Relation,
            Val::Feature(_) => Ty::Feature,
            Val::Number(_) => Ty::Number,
        }
    }
}

struct Var {
    val: Val,
    span: Span,
    used: bool,
}

impl<'e> Checker<'e> {
    /// A checker for `env`, not strict, for a file without syntax errors.
    pub fn new(env: &'e Env) -> Checker<'e> {
        Checker {
            env,
            strict: false,
            incomplete: false,
            diagnostics: Vec::new(),
        }
    }

    fn push(&mut self, d: Diagnostic) {
        self.diagnostics.push(d);
    }

    /// Report `finding` (worded in `findings.rs`).
    fn find(&mut self, finding: TypeFinding) {
        self.push(finding.diagnostic());
    }
}

/// The keyword at the start of a block, for a label that should not cover
/// the whole block.
fn head(span: Span, keyword: &str) -> Span {
    Span::new(
        span.file,
        span.start as usize,
        span.start as usize + keyword.len(),
    )
}

fn scope_of(params: &[ParamInfo]) -> BTreeMap<String, Ty> {
    params
        .iter()
        .map(|p| (p.name.clone(), p.ty.clone()))
        .collect()
}

fn compatible(got: &Ty, want: &Ty) -> bool {
    match (got, want) {
        (Ty::Object(_), Ty::Object(_)) => true,
        (a, b) => a == b,
    }
}

/// Check a file's items against an environment and lower them.
pub fn check_items(env: Env, items: &[Item], opts: CheckOptions) -> (ir::Program, Vec<Diagnostic>) {
    let mut out = ir::Program {
        name: None,
        objects: Vec::new(),
        features: Vec::new(),
        workspace: None,
        plan: Vec::new(),
        code: Vec::new(),
        demos: Vec::new(),
        open_predicates: Vec::new(),
        env: Env::default(),
    };
    let mut ck = Checker::new(&env);
    ck.strict = opts.strict;
    ck.incomplete = opts.had_syntax_errors;
    ck.check_declarations(opts.check_stdlib);
    let scenes: Vec<&ast::Scene> = items
        .iter()
        .filter_map(|i| {
            if let Item::Scene(s) = i {
                Some(s)
            } else {
                None
            }
        })
        .collect();
    let plans: Vec<&ast::Plan> = items
        .iter()
        .filter_map(|i| if let Item::Plan(s) = i { Some(s) } else { None })
        .collect();
    let codes: Vec<&ast::Code> = items
        .iter()
        .filter_map(|i| if let Item::Code(s) = i { Some(s) } else { None })
        .collect();
    ck.scene(&scenes, &mut out);
    ck.plan(&plans, &mut out);
    ck.code(&codes, &mut out);
    let mut open = BTreeMap::new();
    for i in items {
        if let Item::Demo(d) = i {
            let demo = ck.demo(d, &mut open);
            out.demos.push(demo);
        }
    }
    let mut open: Vec<(String, usize)> = open.into_iter().map(|(k, (a, _))| (k, a)).collect();
    open.sort();
    out.open_predicates = open;
    if !opts.had_syntax_errors {
        align(&mut ck, &plans, &codes);
    }
    let diags = ck.diagnostics;
    out.env = env;
    (out, diags)
}
