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
    /// The items that parsed; an item with a syntax error is left out.
    pub items: Vec<Item>,
}

/// A top-level item: a `use`, a block (`scene`, `plan`, `code`, `demo`) or a
/// declaration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Item {
    /// `use std::tabletop`: brings in a stdlib module's declarations.
    Use(UseDecl),
    /// The `scene { … }` block: the objects and features on the table.
    Scene(Scene),
    /// A `plan { … }` block: the task as numbered action steps.
    Plan(Plan),
    /// A `code { … }` block: the primitive calls that carry out each plan step.
    Code(Code),
    /// A `demo { … }` block: a Video2Demo demonstration, timestep by timestep.
    Demo(Demo),
    /// `kind cuboid: block { … }`: a kind of object.
    Kind(KindDecl),
    /// `robot ur5e { … }`: the arm the world is built for.
    Robot(RobotDecl),
    /// `relation left(a, b) { … }`: a spatial relation between an object and a
    /// reference.
    Relation(RelationDecl),
    /// `action pick(o: object) { … }`: an action that plan steps perform.
    Action(ActionDecl),
    /// `primitive moveto(p: pos)`: a robot operation that code steps call.
    Primitive(PrimitiveDecl),
    /// `predicate clear(b: object) = …`: a predicate over objects.
    Predicate(PredicateDecl),
    /// `axiom conv(a, b): …`: a formula that holds for all values of its parameters.
    Axiom(AxiomDecl),
}

impl Item {
    /// The source range of the whole item.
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
    /// The identifier's text as written.
    pub name: String,
    /// The source range of the identifier.
    pub span: Span,
}

/// An object or entity name: an identifier or a quoted string
/// (`"blue hexagonalprism"`). `"blue hexagonalprism"` and
/// `blue_hexagonalprism` name the same thing: see [`Name::key`].
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Name {
    /// The name as written, without quotes, escapes decoded.
    pub value: String,
    /// The source range of the name, with its quotes when quoted.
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
    /// The value; `0.0` stands in for a literal that is not finite (reported as
    /// E0105).
    pub value: f64,
    /// The source range of the literal, with its minus sign if any.
    pub span: Span,
}

/// A step number (`1:` in a plan, `step 1` in code, `t 1` in a demo).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct StepNo {
    /// The number; `0` stands in for one too large for a `u32` (reported as
    /// E0105).
    pub value: u32,
    /// The source range of the digits.
    pub span: Span,
}

/// `use std::tabletop`: brings in the declarations of a stdlib module.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UseDecl {
    /// `std::tabletop` as its segments.
    pub path: Vec<String>,
    /// The source range from `use` to the end of the path.
    pub span: Span,
}

impl UseDecl {
    /// The module path with its segments joined by `::`: `std::tabletop`.
    pub fn path_string(&self) -> String {
        self.path.join("::")
    }
}

// ------------------------------------------------------------------ scene

/// `scene { frame robot  red_block: block { at: (0.4, 0, 0.02) } }`: the
/// objects and features of the task and where they stand, with the frame of
/// its coordinates and the robot's workspace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// The name after `scene`, if any (`scene kitchen { … }`).
    pub name: Option<Name>,
    /// The entries in source order.
    pub entries: Vec<SceneEntry>,
    /// The source range of the whole block.
    pub span: Span,
}

/// One entry of a scene block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SceneEntry {
    /// `frame robot`
    Frame(Ident),
    /// `workspace from (x, y, z) to (x, y, z)`
    Workspace {
        /// The corner after `from`: the lower bound of x, y and z.
        min: [Number; 3],
        /// The corner after `to`: the upper bound of x, y and z.
        max: [Number; 3],
        /// The source range of the whole entry.
        span: Span,
    },
    /// `red_block: block { color: red }`: an object on the table.
    Object(ObjectDecl),
    /// `feature cord { path: [(0.4, 0, 0), (0.5, 0, 0)] }`: a polyline on the
    /// table.
    Feature(FeatureDecl),
}

impl SceneEntry {
    /// The source range of the entry.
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
    /// The object's name: an identifier or a quoted string.
    pub name: Name,
    /// The kind after `:` (`block`, `cuboid`, `drawer`).
    pub kind: Ident,
    /// The attributes in braces; empty when there are none.
    pub attrs: Vec<Attr>,
    /// The source range of the whole declaration.
    pub span: Span,
}

/// `feature "red cord" { color: red, path: [(0.4, 0.1, 0), (0.5, 0.1, 0)] }`:
/// a polyline on the table, not an object (no extent, never picked).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeatureDecl {
    /// The feature's name: an identifier or a quoted string.
    pub name: Name,
    /// The attributes in braces (`color`, `path`).
    pub attrs: Vec<Attr>,
    /// The source range of the whole declaration.
    pub span: Span,
}

/// `color: green`, `at: (0, 0, 0)`, or a flag such as `closed`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attr {
    /// The attribute's name, or the flag itself (`closed`).
    pub name: Ident,
    /// The value after `:`; `None` for a flag.
    pub value: Option<Value>,
    /// The source range of the attribute, with its value.
    pub span: Span,
}

/// The value of an attribute.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Value {
    /// A number: `0.05`, `-2`.
    Number(Number),
    /// `(0.4, -0.1, 0.02)`: one or more numbers in parentheses, and the source
    /// range of the parentheses.
    Vector(Vec<Number>, Span),
    /// A name: `red`, `"dark red"`.
    Name(Name),
    /// `[(0.4, 0.1, 0), (0.5, 0.1, 0)]`: items are never lists.
    List(Vec<Value>, Span),
}

impl Value {
    /// The source range of the value.
    pub fn span(&self) -> Span {
        match self {
            Value::Number(n) => n.span,
            Value::Vector(_, s) | Value::List(_, s) => *s,
            Value::Name(n) => n.span,
        }
    }
}

// ------------------------------------------------------------------ plan

/// `plan stack { 1: pick red_block  2: place red_block on_top_of blue_block }`:
/// the task as numbered action steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The name after `plan`, if any.
    pub name: Option<Name>,
    /// The steps in source order.
    pub steps: Vec<PlanStep>,
    /// The source range of the whole block.
    pub span: Span,
}

/// `2: place "green cuboid" front "blue hexagonalprism" @frames(31, 36)`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanStep {
    /// The step number before `:`.
    pub number: StepNo,
    /// The action the step performs (`pick`, `place`).
    pub action: Ident,
    /// The arguments in order: objects, and relations such as `front`.
    pub args: Vec<Name>,
    /// The `@frames(…)` annotation, if any.
    pub frames: Option<Frames>,
    /// The source range of the whole step.
    pub span: Span,
}

/// `@frames(12, 18)`: the video frames that show the step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frames {
    /// The frame numbers in the order written.
    pub frames: Vec<StepNo>,
    /// The source range from `@frames` to `)`.
    pub span: Span,
}

// ------------------------------------------------------------------ code

/// `code stack { step 1 { … } }`: the primitive calls that carry out the plan,
/// step by step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Code {
    /// The name after `code`, if any.
    pub name: Option<Name>,
    /// The steps in source order.
    pub steps: Vec<CodeStep>,
    /// The source range of the whole block.
    pub span: Span,
}

/// `step 1 { let p = getpos("green cuboid"); moveto(p); pick() }`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CodeStep {
    /// The number after `step`: the plan step this one carries out.
    pub number: StepNo,
    /// The statements in order.
    pub body: Vec<Stmt>,
    /// The source range of the whole step.
    pub span: Span,
}

/// A statement of a code step; a `;` after it is optional.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Stmt {
    /// `let p = getpos(red_block)`: binds a variable to a value.
    Let {
        /// The variable bound.
        name: Ident,
        /// The expression after `=`.
        value: CodeExpr,
        /// The source range of the statement, without a `;` after it.
        span: Span,
    },
    /// An expression standing alone; the checker accepts only a primitive call
    /// here (`moveto(p)`, `pick()`).
    Expr(CodeExpr),
}

impl Stmt {
    /// The source range of the statement, without a `;` after it.
    pub fn span(&self) -> Span {
        match self {
            Stmt::Let { span, .. } => *span,
            Stmt::Expr(e) => e.span(),
        }
    }
}

/// An expression in a code step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum CodeExpr {
    /// `getpos(red_block, top)`: a call of a primitive.
    Call {
        /// The primitive called.
        callee: Ident,
        /// The arguments in order.
        args: Vec<CodeExpr>,
        /// The source range from the callee to `)`.
        span: Span,
    },
    /// A variable, an object written as an identifier, or a relation.
    Ident(Ident),
    /// An object written as a string: `"green cuboid"`.
    Str(Name),
    /// A number: `0.1`, `-2`.
    Number(Number),
}

impl CodeExpr {
    /// The source range of the expression.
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

/// `demo kitchen { t 1 { … } }`: a Video2Demo demonstration as timesteps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Demo {
    /// The name after `demo`, if any.
    pub name: Option<Name>,
    /// The timesteps in source order.
    pub steps: Vec<Timestep>,
    /// The source range of the whole block.
    pub span: Span,
}

/// One Video2Demo timestep: the states before, the action, the states after.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timestep {
    /// The number after `t`.
    pub number: StepNo,
    /// The facts under `start:` (of every `start:` section, in order).
    pub start: Vec<Atom>,
    /// The atom after `action:`; the last one if the section is repeated, `None`
    /// when there is none.
    pub action: Option<Atom>,
    /// The facts under `end:` (of every `end:` section, in order).
    pub end: Vec<Atom>,
    /// The source range of the whole timestep.
    pub span: Span,
}

/// `human_is_holding(spoon)`, `not is_open(drawer)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Atom {
    /// Whether `not` comes before the predicate.
    pub negated: bool,
    /// The predicate or action name.
    pub predicate: Ident,
    /// The arguments in order: entity names, bare or quoted.
    pub args: Vec<Name>,
    /// The source range of the atom, with its `not`.
    pub span: Span,
}

// ------------------------------------------------------------------ declarations

/// `kind cuboid: block { size: (0.04, 0.08, 0.06), stackable }`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KindDecl {
    /// The kind's name.
    pub name: Ident,
    /// The kind after `:` that this one extends, if any.
    pub parent: Option<Ident>,
    /// The attributes in braces (`size`, `interior`, `mass`, flags such as
    /// `stackable`); empty when there are none.
    pub attrs: Vec<Attr>,
    /// The source range of the whole declaration.
    pub span: Span,
}

/// `robot ur5e { base: (0.15, 0, 0), facing: (1, 0), shoulder: 0.1625,
/// reach: 0.85, inner_reach: 0.15, home: (0.4, 0, 0.3) }`: the arm a world
/// is built for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotDecl {
    /// The robot's name.
    pub name: Ident,
    /// The attributes in braces: `base`, `facing`, `shoulder`, `reach`,
    /// `inner_reach` and `home`.
    pub attrs: Vec<Attr>,
    /// The source range of the whole declaration.
    pub span: Span,
}

/// `o: object`; the type may be left out where it is `object`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Param {
    /// The parameter's name.
    pub name: Ident,
    /// The type after `:` (`object`, `pos`, `relation`, `feature`, `number`,
    /// `bool` or a kind); `None` when left out.
    pub ty: Option<Ident>,
    /// The source range of the parameter, with its type.
    pub span: Span,
}

/// `keyword: expr, expr` inside a declaration body (`pre:`, `effect:`,
/// `target:`, `holds:`, `requires:`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Clause {
    /// The word before `:`; the resolver checks it against the clauses the
    /// declaration takes.
    pub keyword: Ident,
    /// The comma-separated expressions after `:`; empty for an empty clause.
    pub exprs: Vec<Expr>,
    /// The source range of the clause.
    pub span: Span,
}

/// `relation left(a, b) { target: (…) holds: … }`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RelationDecl {
    /// The relation's name.
    pub name: Ident,
    /// The parameters: the object, then the reference.
    pub params: Vec<Param>,
    /// The other names after `alias` (`alias top`) that the relation goes by.
    pub aliases: Vec<Ident>,
    /// The clauses: `target:`, `holds:` and `requires:`.
    pub clauses: Vec<Clause>,
    /// The source range of the whole declaration.
    pub span: Span,
}

/// `action pick(o: object) { pre: … effect: … }`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionDecl {
    /// The action's name.
    pub name: Ident,
    /// The parameters in order.
    pub params: Vec<Param>,
    /// The clauses: `pre:` and `effect:`; empty without a body.
    pub clauses: Vec<Clause>,
    /// The source range of the whole declaration.
    pub span: Span,
}

/// `primitive getpos(o: object, d: relation) -> pos`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrimitiveDecl {
    /// The primitive's name; several primitives may share it with different
    /// numbers of parameters.
    pub name: Ident,
    /// The parameters in order.
    pub params: Vec<Param>,
    /// The result type after `->` (`pos`); `None` when there is none.
    pub ret: Option<Ident>,
    /// The clauses: `pre:` and `effect:`; empty without a body.
    pub clauses: Vec<Clause>,
    /// The source range of the whole declaration.
    pub span: Span,
}

/// `predicate clear(b: object) = forall a. not on_top_of(a, b)`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredicateDecl {
    /// The predicate's name.
    pub name: Ident,
    /// The parameters in order.
    pub params: Vec<Param>,
    /// The formula after `=`; `None` for a predicate without one, whose value
    /// is part of the state (`holding(o)`).
    pub definition: Option<Expr>,
    /// The source range of the whole declaration.
    pub span: Span,
}

/// `axiom left_right(a, b): is_left_of(a, b) <-> is_right_of(b, a)`;
/// the parameters are universally quantified.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxiomDecl {
    /// The axiom's name.
    pub name: Ident,
    /// The parameters in order.
    pub params: Vec<Param>,
    /// The formula after `:`.
    pub body: Expr,
    /// The source range of the whole declaration.
    pub span: Span,
}

// ------------------------------------------------------------------ expressions

/// A binary operator of formulas, from the loosest-binding to the tightest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BinOp {
    /// `<->`: equivalence; it does not chain.
    Iff,
    /// `->`: implication; it associates to the right.
    Implies,
    /// `or`: disjunction.
    Or,
    /// `and`: conjunction.
    And,
    /// `==`: equality of objects, numbers or truth values.
    Eq,
    /// `!=`: inequality of objects, numbers or truth values.
    Ne,
    /// `<` on numbers.
    Lt,
    /// `<=` on numbers.
    Le,
    /// `>` on numbers.
    Gt,
    /// `>=` on numbers.
    Ge,
    /// `+` on numbers.
    Add,
    /// `-` on numbers.
    Sub,
    /// `*` on numbers.
    Mul,
    /// `/` on numbers.
    Div,
}

impl BinOp {
    /// The operator as written in source: `<->`, `and`, `<=`.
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

    /// Whether the operator is a comparison: `==`, `!=`, `<`, `<=`, `>`, `>=`.
    pub fn is_comparison(self) -> bool {
        self.precedence() == 6
    }

    /// Whether the operator is `<->`, `->`, `or` or `and`.
    pub fn is_logical(self) -> bool {
        self.precedence() <= 4
    }
}

/// A prefix operator of formulas.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum UnOp {
    /// `not`: negation of a formula.
    Not,
    /// `-`: negation of a number that is not a literal (`-x(b)`); `-0.1` is a
    /// literal.
    Neg,
}

/// The quantifier of a quantified formula.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Quantifier {
    /// `forall o. …`: the body holds for every value of the bound variables.
    Forall,
    /// `exists o. …`: the body holds for some value of the bound variables.
    Exists,
}

/// Formulas and arithmetic over object geometry, used by declarations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Expr {
    /// A number: `0.05`, `-0.1` (a minus before a literal is part of it).
    Number(Number),
    /// `true` or `false`, with its source range.
    Bool(bool, Span),
    /// A bare name: a parameter, a bound variable or a relation.
    Var(Ident),
    /// A quoted string; the checker rejects it in a formula.
    Str(Name),
    /// `on_top_of(a, b)`, `x(b)`, `stackable(b)`: a predicate, relation, kind
    /// flag or built-in function applied to arguments.
    Call {
        /// The predicate, relation, flag or function called.
        callee: Ident,
        /// The arguments in order.
        args: Vec<Expr>,
        /// The source range from the callee to `)`.
        span: Span,
    },
    /// `not p` or `-e`.
    Unary {
        /// The operator.
        op: UnOp,
        /// The expression it applies to.
        operand: Box<Expr>,
        /// The source range from the operator to the end of the operand.
        span: Span,
    },
    /// `a op b`; a chain of one precedence level leans left, except `->`.
    Binary {
        /// The operator.
        op: BinOp,
        /// The left operand.
        lhs: Box<Expr>,
        /// The right operand.
        rhs: Box<Expr>,
        /// The source range from the left operand to the end of the right one.
        span: Span,
    },
    /// `(x(b), y(b) + 0.1, bottom(b))`: two or more components.
    Tuple(Vec<Expr>, Span),
    /// `forall o. not holding(o)`, `exists c. into(a, c)`.
    Quant {
        /// `forall` or `exists`.
        quantifier: Quantifier,
        /// The bound variables, each with an optional type.
        vars: Vec<Param>,
        /// The formula after `.`, in which the variables are bound.
        body: Box<Expr>,
        /// The source range from the quantifier to the end of the body.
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

    /// The source range of the expression.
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
