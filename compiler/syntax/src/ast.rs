//! The owned syntax tree of a grasp file, lowered once from pest pairs.
//!
//! Every node carries a [`Span`]; spans compare equal to each other, so two
//! trees compare equal exactly when they say the same thing (this is what
//! the formatter round trip `parse(fmt(p)) == p` checks).

use crate::source::Span;
use serde::{Deserialize, Serialize};

/// A parsed file: its items in source order.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct File {
    pub items: Vec<Item>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Item {
    Use(UseDecl),
    Scene(Scene),
    Plan(Plan),
    Code(Code),
    Demo(Demo),
    Kind(KindDecl),
    Robot(RobotDecl),
    Relation(RelationDecl),
    Action(ActionDecl),
    Primitive(PrimitiveDecl),
    Predicate(PredicateDecl),
    Axiom(AxiomDecl),
}

impl Item {
    pub fn span(&self) -> Span {
        match self {
            Item::Use(x) => x.span,
            Item::Scene(x) => x.span,
            Item::Plan(x) => x.span,
            Item::Code(x) => x.span,
            Item::Demo(x) => x.span,
            Item::Kind(x) => x.span,
            Item::Robot(x) => x.span,
            Item::Relation(x) => x.span,
            Item::Action(x) => x.span,
            Item::Primitive(x) => x.span,
            Item::Predicate(x) => x.span,
            Item::Axiom(x) => x.span,
        }
    }
}

/// An identifier as written: `green_cuboid`, `pick`, `on_top_of`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// An object or entity name: an identifier or a quoted string
/// (`"blue hexagonalprism"`). `"blue hexagonalprism"` and
/// `blue_hexagonalprism` name the same thing: see [`Name::key`].
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Name {
    /// The name as written, without quotes, escapes decoded.
    pub value: String,
    pub span: Span,
}

impl Name {
    /// The identity of the name: spaces and runs of whitespace become `_`.
    pub fn key(&self) -> String {
        name_key(&self.value)
    }
}

/// Canonical identity of an object name (LongVIL writes `blue hexagonalprism`,
/// grasp source may write `blue_hexagonalprism`).
pub fn name_key(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join("_")
}

/// A number literal. Equality is on the value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Number {
    pub value: f64,
    pub span: Span,
}

/// A step number (`1:` in a plan, `step 1` in code, `t 1` in a demo).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct StepNo {
    pub value: u32,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UseDecl {
    /// `std::tabletop` as its segments.
    pub path: Vec<String>,
    pub span: Span,
}

impl UseDecl {
    pub fn path_string(&self) -> String {
        self.path.join("::")
    }
}

// ------------------------------------------------------------------ scene

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    pub name: Option<Name>,
    pub entries: Vec<SceneEntry>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SceneEntry {
    /// `frame robot`
    Frame(Ident),
    /// `workspace from (x, y, z) to (x, y, z)`
    Workspace {
        min: [Number; 3],
        max: [Number; 3],
        span: Span,
    },
    Object(ObjectDecl),
    Feature(FeatureDecl),
}

impl SceneEntry {
    pub fn span(&self) -> Span {
        match self {
            SceneEntry::Frame(i) => i.span,
            SceneEntry::Workspace { span, .. } => *span,
            SceneEntry::Object(o) => o.span,
            SceneEntry::Feature(f) => f.span,
        }
    }
}

/// `"green cuboid": cuboid { color: green, at: (0.07, -0.54, 0.03) }`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectDecl {
    pub name: Name,
    pub kind: Ident,
    pub attrs: Vec<Attr>,
    pub span: Span,
}

/// `feature "red cord" { color: red, path: [(0.4, 0.1, 0), (0.5, 0.1, 0)] }`:
/// a polyline on the table, not an object (no extent, never picked).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeatureDecl {
    pub name: Name,
    pub attrs: Vec<Attr>,
    pub span: Span,
}

/// `color: green`, `at: (0, 0, 0)`, or a flag such as `closed`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attr {
    pub name: Ident,
    pub value: Option<Value>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Value {
    Number(Number),
    Vector(Vec<Number>, Span),
    Name(Name),
    /// `[(0.4, 0.1, 0), (0.5, 0.1, 0)]`: items are never lists.
    List(Vec<Value>, Span),
}

impl Value {
    pub fn span(&self) -> Span {
        match self {
            Value::Number(n) => n.span,
            Value::Vector(_, s) | Value::List(_, s) => *s,
            Value::Name(n) => n.span,
        }
    }
}

// ------------------------------------------------------------------ plan

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub name: Option<Name>,
    pub steps: Vec<PlanStep>,
    pub span: Span,
}

/// `2: place "green cuboid" front "blue hexagonalprism" @frames(31, 36)`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanStep {
    pub number: StepNo,
    pub action: Ident,
    pub args: Vec<Name>,
    pub frames: Option<Frames>,
    pub span: Span,
}

/// `@frames(12, 18)`: the video frames that show the step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frames {
    pub frames: Vec<StepNo>,
    pub span: Span,
}

// ------------------------------------------------------------------ code

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Code {
    pub name: Option<Name>,
    pub steps: Vec<CodeStep>,
    pub span: Span,
}

/// `step 1 { let p = getpos("green cuboid"); moveto(p); pick() }`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CodeStep {
    pub number: StepNo,
    pub body: Vec<Stmt>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Stmt {
    Let {
        name: Ident,
        value: CodeExpr,
        span: Span,
    },
    Expr(CodeExpr),
}

impl Stmt {
    pub fn span(&self) -> Span {
        match self {
            Stmt::Let { span, .. } => *span,
            Stmt::Expr(e) => e.span(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum CodeExpr {
    Call {
        callee: Ident,
        args: Vec<CodeExpr>,
        span: Span,
    },
    /// A variable, an object written as an identifier, or a relation.
    Ident(Ident),
    /// An object written as a string: `"green cuboid"`.
    Str(Name),
    Number(Number),
}

impl CodeExpr {
    pub fn span(&self) -> Span {
        match self {
            CodeExpr::Call { span, .. } => *span,
            CodeExpr::Ident(i) => i.span,
            CodeExpr::Str(n) => n.span,
            CodeExpr::Number(n) => n.span,
        }
    }
}

// ------------------------------------------------------------------ demo

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Demo {
    pub name: Option<Name>,
    pub steps: Vec<Timestep>,
    pub span: Span,
}

/// One Video2Demo timestep: the states before, the action, the states after.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timestep {
    pub number: StepNo,
    pub start: Vec<Atom>,
    pub action: Option<Atom>,
    pub end: Vec<Atom>,
    pub span: Span,
}

/// `human_is_holding(spoon)`, `not is_open(drawer)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Atom {
    pub negated: bool,
    pub predicate: Ident,
    pub args: Vec<Name>,
    pub span: Span,
}

// ------------------------------------------------------------------ declarations

/// `kind cuboid: block { size: (0.04, 0.08, 0.06), stackable }`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KindDecl {
    pub name: Ident,
    pub parent: Option<Ident>,
    pub attrs: Vec<Attr>,
    pub span: Span,
}

/// `robot ur5e { base: (0.15, 0, 0), facing: (1, 0), shoulder: 0.1625,
/// reach: 0.85, inner_reach: 0.15, home: (0.4, 0, 0.3) }`: the arm a world
/// is built for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotDecl {
    pub name: Ident,
    pub attrs: Vec<Attr>,
    pub span: Span,
}

/// `o: object`; the type may be left out where it is `object`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Param {
    pub name: Ident,
    pub ty: Option<Ident>,
    pub span: Span,
}

/// `keyword: expr, expr` inside a declaration body (`pre:`, `effect:`,
/// `target:`, `holds:`, `requires:`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Clause {
    pub keyword: Ident,
    pub exprs: Vec<Expr>,
    pub span: Span,
}

/// `relation left(a, b) { target: (…) holds: … }`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RelationDecl {
    pub name: Ident,
    pub params: Vec<Param>,
    pub aliases: Vec<Ident>,
    pub clauses: Vec<Clause>,
    pub span: Span,
}

/// `action pick(o: object) { pre: … effect: … }`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionDecl {
    pub name: Ident,
    pub params: Vec<Param>,
    pub clauses: Vec<Clause>,
    pub span: Span,
}

/// `primitive getpos(o: object, d: relation) -> pos`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrimitiveDecl {
    pub name: Ident,
    pub params: Vec<Param>,
    pub ret: Option<Ident>,
    pub clauses: Vec<Clause>,
    pub span: Span,
}

/// `predicate clear(b: object) = forall a. not on_top_of(a, b)`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredicateDecl {
    pub name: Ident,
    pub params: Vec<Param>,
    pub definition: Option<Expr>,
    pub span: Span,
}

/// `axiom left_right(a, b): is_left_of(a, b) <-> is_right_of(b, a)`;
/// the parameters are universally quantified.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxiomDecl {
    pub name: Ident,
    pub params: Vec<Param>,
    pub body: Expr,
    pub span: Span,
}

// ------------------------------------------------------------------ expressions

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BinOp {
    Iff,
    Implies,
    Or,
    And,
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
    Add,
    Sub,
    Mul,
    Div,
}

impl BinOp {
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Iff => "<->",
            BinOp::Implies => "->",
            BinOp::Or => "or",
            BinOp::And => "and",
            BinOp::Eq => "==",
            BinOp::Ne => "!=",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
        }
    }

    /// Binding strength; larger binds tighter. Quantifiers are 0, `not` is 5,
    /// unary minus is 9.
    pub fn precedence(self) -> u8 {
        match self {
            BinOp::Iff => 1,
            BinOp::Implies => 2,
            BinOp::Or => 3,
            BinOp::And => 4,
            BinOp::Eq | BinOp::Ne | BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge => 6,
            BinOp::Add | BinOp::Sub => 7,
            BinOp::Mul | BinOp::Div => 8,
        }
    }

    pub fn is_comparison(self) -> bool {
        self.precedence() == 6
    }

    pub fn is_logical(self) -> bool {
        self.precedence() <= 4
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum UnOp {
    Not,
    Neg,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Quantifier {
    Forall,
    Exists,
}

/// Formulas and arithmetic over object geometry, used by declarations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Expr {
    Number(Number),
    Bool(bool, Span),
    Var(Ident),
    Str(Name),
    Call {
        callee: Ident,
        args: Vec<Expr>,
        span: Span,
    },
    Unary {
        op: UnOp,
        operand: Box<Expr>,
        span: Span,
    },
    Binary {
        op: BinOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
        span: Span,
    },
    /// `(x(b), y(b) + 0.1, bottom(b))`: two or more components.
    Tuple(Vec<Expr>, Span),
    Quant {
        quantifier: Quantifier,
        vars: Vec<Param>,
        body: Box<Expr>,
        span: Span,
    },
}

impl Expr {
    /// Whether the variable `name` occurs free in the expression.
    pub fn mentions(&self, name: &str) -> bool {
        match self {
            Expr::Number(_) | Expr::Bool(..) | Expr::Str(_) => false,
            Expr::Var(i) => i.name == name,
            Expr::Call { args, .. } | Expr::Tuple(args, _) => args.iter().any(|a| a.mentions(name)),
            Expr::Unary { operand, .. } => operand.mentions(name),
            Expr::Binary { lhs, rhs, .. } => lhs.mentions(name) || rhs.mentions(name),
            Expr::Quant { vars, body, .. } => {
                !vars.iter().any(|v| v.name.name == name) && body.mentions(name)
            }
        }
    }

    pub fn span(&self) -> Span {
        match self {
            Expr::Number(n) => n.span,
            Expr::Bool(_, s) | Expr::Tuple(_, s) => *s,
            Expr::Var(i) => i.span,
            Expr::Str(n) => n.span,
            Expr::Call { span, .. }
            | Expr::Unary { span, .. }
            | Expr::Binary { span, .. }
            | Expr::Quant { span, .. } => *span,
        }
    }
}
