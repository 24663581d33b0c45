//! What the type checker finds, as data, and the one place it is worded
//! (`TypeFinding`; the codes' explanations are in `codes.rs`). A
//! `close` field is the help of a close match (`did_you_mean`), when
//! there is one.

use crate::codes::Code;
use crate::diagnostic::{and_list, plural, Diagnostic};
use crate::source::Span;

/// What the type checker finds.
#[derive(Debug, Clone, PartialEq)]
pub enum TypeFinding {
    /// E0202: a parameter's type names no kind.
    UnknownType {
        /// The parameter.
        span: Span,
        /// The type as written.
        name: String,
        /// A close match.
        close: Option<String>,
    },
    /// E0208: a relation's `target:` that is not a point.
    TargetNotPoint {
        /// The target.
        span: Span,
    },
    /// E0208: an expression of another type than its place wants.
    Mismatch {
        /// The expression.
        span: Span,
        /// What the place wants, described.
        want: String,
        /// What it is, described.
        got: String,
    },
    /// E0208: a string in a formula.
    StringInFormula {
        /// The string.
        span: Span,
    },
    /// E0201: a name in a formula that is no parameter or bound variable.
    UnknownVariable {
        /// The name.
        span: Span,
        /// Its text.
        name: String,
        /// A close match.
        close: Option<String>,
    },
    /// E0208: a point outside a relation's `target:`.
    PointOutsideTarget {
        /// The point.
        span: Span,
    },
    /// E0208: a comparison of values of types it does not compare.
    CannotCompare {
        /// The comparison.
        span: Span,
        /// Its operator.
        op: String,
        /// Its left side and type, described.
        lhs: (Span, String),
        /// Its right side and type, described.
        rhs: (Span, String),
    },
    /// E0202: a quantifier over what is not a kind.
    QuantifierKind {
        /// The variable's type.
        span: Span,
        /// The kind as written.
        kind: String,
    },
    /// E0208: a call of a parameter that is not a predicate.
    NotAPredicate {
        /// The callee.
        span: Span,
        /// Its name.
        name: String,
        /// Its type, described.
        ty: String,
    },
    /// E0205: a call of no predicate or function.
    UnknownPredicate {
        /// The callee.
        span: Span,
        /// Its name.
        name: String,
        /// A close match.
        close: Option<String>,
    },
    /// E0207: a call with the wrong number of arguments.
    Arity {
        /// The call.
        span: Span,
        /// The callee.
        name: String,
        /// How many it takes.
        takes: usize,
        /// How many it is given.
        given: usize,
    },
    /// E0207: a demonstration's action, or a fact of a declared
    /// predicate, with the wrong number of arguments.
    DemoArity {
        /// The action or fact.
        span: Span,
        /// What it calls.
        callee: DemoCallee,
        /// Its name.
        name: String,
        /// How many it takes.
        takes: usize,
        /// How many it is given.
        given: usize,
        /// Its declaration.
        declared: Span,
    },
    /// E0205: under `--strict`, a demonstration's predicate outside the
    /// vocabulary.
    NotInVocabulary {
        /// The predicate.
        span: Span,
        /// Its name.
        name: String,
        /// A close match.
        close: Option<String>,
    },
    /// E0213: an undeclared predicate used with another number of
    /// arguments than the first time.
    ArityConflict {
        /// The fact.
        span: Span,
        /// The predicate.
        name: String,
        /// How many arguments it has here.
        given: usize,
        /// Where it was first used, and with how many.
        first: (Span, usize),
    },
    /// E0210: a step or timestep numbered out of order.
    OutOfOrder {
        /// The number.
        span: Span,
        /// What is numbered: "step", "timestep".
        what: String,
        /// Its number.
        number: u32,
        /// The number expected there.
        expected: u32,
    },
    /// E0206: a second plan.
    SecondPlan {
        /// The second plan.
        span: Span,
        /// The first.
        first: Span,
    },
    /// E0207: a plan step with the wrong number of arguments.
    StepArity {
        /// The step.
        span: Span,
        /// Its action.
        action: String,
        /// The action's parameters: name and type, described.
        params: Vec<(String, String)>,
        /// How many arguments it is given.
        given: usize,
    },
    /// E0208: a plan step's parameter of a type steps cannot name.
    PlanArgument {
        /// The argument.
        span: Span,
        /// The step's action.
        action: String,
        /// The parameter's type, described.
        ty: String,
    },
    /// E0209: a plan step without code.
    StepWithoutCode {
        /// The step.
        span: Span,
        /// Its number.
        number: u32,
        /// The code block's keyword.
        code: Span,
    },
    /// E0209: a code step without a plan step.
    CodeWithoutStep {
        /// The code step's number.
        span: Span,
        /// Its number.
        number: u32,
        /// The plan's keyword.
        plan: Span,
    },
    /// W0202: a plan without code.
    PlanWithoutCode {
        /// The plan's keyword.
        span: Span,
    },
    /// W0202: code without a plan.
    CodeWithoutPlan {
        /// The code block's keyword.
        span: Span,
    },
    /// E0206: a second code block.
    SecondCode {
        /// The second block.
        span: Span,
        /// The first.
        first: Span,
    },
    /// W0201: a primitive's result that is not used.
    ResultUnused {
        /// The call.
        span: Span,
        /// The primitive.
        primitive: String,
    },
    /// E0208: a statement that is no primitive call.
    NotACall {
        /// The statement.
        span: Span,
    },
    /// W0201: a variable never used.
    UnusedVariable {
        /// Its binding.
        span: Span,
        /// Its name.
        name: String,
    },
    /// E0201: a name in code that is no variable, object, relation or
    /// feature.
    UnknownCodeName {
        /// The name.
        span: Span,
        /// Its text.
        name: String,
        /// A close match.
        close: Option<String>,
    },
    /// E0207: a primitive called with a number of arguments it has no
    /// form for.
    PrimitiveArity {
        /// The call.
        span: Span,
        /// The primitive.
        name: String,
        /// How many arguments it is given.
        given: usize,
        /// Its forms: each one's parameter names.
        forms: Vec<Vec<String>>,
    },
    /// E0208: a primitive's argument of another type than it expects.
    ArgumentType {
        /// The argument.
        span: Span,
        /// The primitive.
        name: String,
        /// What it expects, described.
        want: String,
        /// What it is given, described.
        got: String,
        /// For an object where a position is wanted: the object as written.
        object: Option<String>,
    },
    /// E0206: a second scene.
    SecondScene {
        /// The second scene.
        span: Span,
        /// The first.
        first: Span,
    },
    /// E0211: a frame other than the robot's.
    UnknownFrame {
        /// The frame.
        span: Span,
        /// Its name.
        name: String,
    },
    /// E0211: a workspace whose lower corner is not below its upper one.
    EmptyWorkspace {
        /// The workspace.
        span: Span,
    },
    /// E0201: a scene entry with an empty name.
    EmptyName {
        /// The name.
        span: Span,
        /// What the entry is.
        entry: Entry,
    },
    /// E0206: a scene entry whose name is taken.
    DeclaredTwice {
        /// The second declaration's name.
        span: Span,
        /// The first declaration.
        first: Span,
        /// What the second entry is.
        entry: Entry,
        /// The name as written.
        name: String,
    },
    /// E0202: an object of no declared kind.
    UnknownObjectKind {
        /// The kind.
        span: Span,
        /// Its name.
        kind: String,
        /// A close match.
        close: Option<String>,
        /// Whether no kind is declared at all.
        no_kinds: bool,
    },
    /// E0211: `open` or `closed` given twice.
    StateTwice {
        /// The second.
        span: Span,
        /// The first.
        first: Span,
    },
    /// E0211: `open` or `closed` for an object that is not openable.
    NotOpenable {
        /// The attribute.
        span: Span,
        /// The object.
        object: String,
        /// The state: `open` or `closed`.
        state: String,
        /// Its kind.
        kind: String,
    },
    /// E0211: an attribute whose value has another form.
    AttributeValue {
        /// The value.
        span: Span,
        /// The attribute.
        attribute: String,
    },
    /// E0211: an object attribute that does not exist.
    UnknownObjectAttribute {
        /// The attribute's name.
        span: Span,
        /// Its text.
        name: String,
        /// A close match.
        close: Option<String>,
    },
    /// E0211: an object without a size, of a kind that gives none.
    NoSize {
        /// The object's name.
        span: Span,
        /// The object.
        object: String,
        /// Its kind.
        kind: String,
    },
    /// E0211: an interior larger than its object.
    InteriorTooLarge {
        /// The object's name.
        span: Span,
        /// The object.
        object: String,
        /// Its interior.
        interior: [f64; 3],
        /// Its size.
        size: [f64; 3],
    },
    /// W0204: a position the world sets otherwise.
    PositionSet {
        /// The written position.
        span: Span,
        /// The object's kind.
        kind: String,
        /// What the world sets.
        pose: WorldPose,
    },
    /// E0211: a feature's path given twice.
    PathTwice {
        /// The second.
        span: Span,
        /// The first.
        first: Span,
    },
    /// E0211: a feature attribute that does not exist.
    UnknownFeatureAttribute {
        /// The attribute's name.
        span: Span,
        /// Its text.
        name: String,
        /// A close match.
        close: Option<String>,
    },
    /// E0211: a feature without a path.
    NoPath {
        /// The feature's name.
        span: Span,
        /// The feature.
        feature: String,
    },
    /// E0211: a path that is not a list.
    PathNotList {
        /// The value.
        span: Span,
    },
    /// E0211: a point of a path that is not three numbers.
    PointNotTriple {
        /// The point.
        span: Span,
    },
    /// E0211: a path of fewer than two points.
    PathTooShort {
        /// The path.
        span: Span,
        /// How many points it has.
        points: usize,
    },
    /// E0208: an object of another kind than the parameter's.
    WrongKind {
        /// The argument.
        span: Span,
        /// The kind wanted.
        want: String,
        /// The object.
        object: String,
        /// Its kind.
        kind: String,
    },
    /// W0203: a file with no plan, no code and no demonstration step.
    NothingToCheck {
        /// The first item that could have held one.
        span: Span,
    },
    /// E0201, E0203, E0204: a name that names nothing of its sort.
    Unknown {
        /// The name.
        span: Span,
        /// What it should name.
        what: Unknown,
        /// Its text.
        name: String,
        /// A close match.
        close: Option<String>,
        /// The names of that sort there are.
        candidates: Vec<String>,
    },
}

/// The sort of thing an unknown name should name, with the words its
/// finding uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unknown {
    /// A plan action.
    Action,
    /// A primitive of the code.
    Primitive,
    /// A feature of the scene.
    Feature,
    /// An object of the scene.
    Object,
    /// A relation.
    Relation,
}

impl Unknown {
    fn code(self) -> Code {
        match self {
            Unknown::Action | Unknown::Primitive => Code::UnknownCallable,
            Unknown::Feature | Unknown::Object => Code::UnknownName,
            Unknown::Relation => Code::UnknownRelation,
        }
    }

    /// The noun, the label, the help when there are no names at all, and
    /// the words before the names there are.
    fn words(
        self,
    ) -> (
        &'static str,
        &'static str,
        Option<&'static str>,
        &'static str,
    ) {
        match self {
            Unknown::Action => (
                "action",
                "not a plan action",
                Some("add `use std::tabletop` for `pick`, `place`, `open` and `close`"),
                "the plan actions are",
            ),
            Unknown::Primitive => (
                "primitive",
                "not a declared primitive",
                Some("add `use std::tabletop` for `getpos`, `moveto`, `pick`, `place`, `open` and `close`"),
                "the primitives are",
            ),
            Unknown::Feature => (
                "feature",
                "not a feature of the scene",
                Some("declare it in the scene: `feature \"red cord\" { path: [(0.4, 0.1, 0), (0.5, 0.1, 0)] }`"),
                "the scene's features are",
            ),
            Unknown::Object => (
                "object",
                "not in the scene",
                Some("declare the objects in a `scene { … }`"),
                "the scene has",
            ),
            Unknown::Relation => (
                "relation",
                "not a declared relation",
                Some("add `use std::tabletop` for `left`, `right`, `front`, `behind`, `top` and `into`, or declare one: `relation name(a, b) { … }`"),
                "the relations are",
            ),
        }
    }
}

/// What a demonstration calls with the wrong number of arguments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DemoCallee {
    /// A declared demonstration action.
    Action,
    /// A declared predicate.
    Predicate,
}

/// What a scene entry is, as its findings name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Entry {
    /// An object.
    Object,
    /// A feature.
    Feature,
}

/// Where the world puts an object whatever is written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WorldPose {
    /// At this point (`fixed_at`).
    At([f64; 3]),
    /// At this height (`fixed_z`); the height written.
    Z {
        /// The world's height.
        z: f64,
        /// The height written.
        written: f64,
    },
}

impl TypeFinding {
    /// The finding's code.
    pub fn code(&self) -> Code {
        match self {
            TypeFinding::UnknownType { .. } | TypeFinding::QuantifierKind { .. } => {
                Code::UnknownKind
            }
            TypeFinding::TargetNotPoint { .. }
            | TypeFinding::Mismatch { .. }
            | TypeFinding::StringInFormula { .. }
            | TypeFinding::PointOutsideTarget { .. }
            | TypeFinding::CannotCompare { .. }
            | TypeFinding::NotAPredicate { .. } => Code::TypeMismatch,
            TypeFinding::UnknownVariable { .. } => Code::UnknownName,
            TypeFinding::UnknownPredicate { .. } => Code::UnknownPredicate,
            TypeFinding::Arity { .. } => Code::Arity,
            TypeFinding::SecondScene { .. } | TypeFinding::DeclaredTwice { .. } => Code::Duplicate,
            TypeFinding::UnknownFrame { .. }
            | TypeFinding::EmptyWorkspace { .. }
            | TypeFinding::StateTwice { .. }
            | TypeFinding::NotOpenable { .. }
            | TypeFinding::AttributeValue { .. }
            | TypeFinding::UnknownObjectAttribute { .. }
            | TypeFinding::NoSize { .. }
            | TypeFinding::InteriorTooLarge { .. }
            | TypeFinding::PathTwice { .. }
            | TypeFinding::UnknownFeatureAttribute { .. }
            | TypeFinding::NoPath { .. }
            | TypeFinding::PathNotList { .. }
            | TypeFinding::PointNotTriple { .. }
            | TypeFinding::PathTooShort { .. } => Code::BadAttribute,
            TypeFinding::EmptyName { .. } => Code::UnknownName,
            TypeFinding::UnknownObjectKind { .. } => Code::UnknownKind,
            TypeFinding::PositionSet { .. } => Code::PositionSet,
            TypeFinding::WrongKind { .. } => Code::TypeMismatch,
            TypeFinding::SecondCode { .. } => Code::Duplicate,
            TypeFinding::ResultUnused { .. } | TypeFinding::UnusedVariable { .. } => {
                Code::UnusedVariable
            }
            TypeFinding::NotACall { .. } | TypeFinding::ArgumentType { .. } => Code::TypeMismatch,
            TypeFinding::UnknownCodeName { .. } => Code::UnknownName,
            TypeFinding::PrimitiveArity { .. } => Code::Arity,
            TypeFinding::DemoArity { .. } | TypeFinding::StepArity { .. } => Code::Arity,
            TypeFinding::Unknown { what, .. } => what.code(),
            TypeFinding::NothingToCheck { .. } => Code::NothingToCheck,
            TypeFinding::NotInVocabulary { .. } => Code::UnknownPredicate,
            TypeFinding::ArityConflict { .. } => Code::ArityConflict,
            TypeFinding::OutOfOrder { .. } => Code::StepOrder,
            TypeFinding::SecondPlan { .. } => Code::Duplicate,
            TypeFinding::PlanArgument { .. } => Code::TypeMismatch,
            TypeFinding::StepWithoutCode { .. } | TypeFinding::CodeWithoutStep { .. } => {
                Code::StepMismatch
            }
            TypeFinding::PlanWithoutCode { .. } | TypeFinding::CodeWithoutPlan { .. } => {
                Code::Unplanned
            }
        }
    }

    /// The finding in words: one arm per finding (long as a table is, not
    /// as logic).
    pub fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        let with_close = |d: Diagnostic, close: Option<String>| match close {
            Some(h) => d.with_help(h),
            None => d,
        };
        match self {
            TypeFinding::UnknownType { span, name, close } => with_close(
                Diagnostic::new(code, span, format!("unknown type `{name}`"))
                    .with_label("not a type or kind"),
                close,
            ),
            TypeFinding::TargetNotPoint { span } => {
                Diagnostic::new(code, span, "a relation's `target:` is a point `(x, y, z)`")
                    .with_label("expected three numbers in parentheses")
            }
            TypeFinding::Mismatch { span, want, got } => {
                Diagnostic::new(code, span, format!("expected {want}, found {got}"))
                    .with_label(format!("this is {got}"))
            }
            TypeFinding::StringInFormula { span } => {
                Diagnostic::new(code, span, "strings have no meaning in a formula")
                    .with_label("a string")
                    .with_help("formulas speak of their parameters: write the parameter's name")
            }
            TypeFinding::UnknownVariable { span, name, close } => with_close(
                Diagnostic::new(code, span, format!("unknown name `{name}`"))
                    .with_label("not a parameter or bound variable"),
                close,
            ),
            TypeFinding::PointOutsideTarget { span } => Diagnostic::new(
                code,
                span,
                "a point `(x, y, z)` is only allowed as a relation's `target:`",
            )
            .with_label("a point"),
            TypeFinding::CannotCompare {
                span,
                op,
                lhs: (lhs, l),
                rhs: (rhs, r),
            } => Diagnostic::new(code, span, format!("`{op}` cannot compare {l} with {r}"))
                .with_secondary(lhs, l)
                .with_secondary(rhs, r),
            TypeFinding::QuantifierKind { span, kind } => Diagnostic::new(
                code,
                span,
                format!("quantifiers range over objects; `{kind}` is not a kind"),
            )
            .with_label("not a kind"),
            TypeFinding::NotAPredicate { span, name, ty } => {
                Diagnostic::new(code, span, format!("`{name}` is {ty}, not a predicate"))
                    .with_label("called here")
            }
            TypeFinding::UnknownPredicate { span, name, close } => {
                let help = close.unwrap_or_else(|| format!("declare it: `predicate {name}(…)`"));
                Diagnostic::new(
                    code,
                    span,
                    format!("unknown predicate or function `{name}`"),
                )
                .with_label("not declared")
                .with_help(help)
            }
            TypeFinding::Arity {
                span,
                name,
                takes,
                given,
            } => Diagnostic::new(
                code,
                span,
                format!(
                    "`{name}` takes {}, but {given} given",
                    plural(takes, "argument")
                ),
            )
            .with_label(format!("{given} given")),
            TypeFinding::NotInVocabulary { span, name, close } => {
                let help = close.unwrap_or_else(|| {
                    "`--strict` accepts only declared predicates; declare it with `predicate` or drop `--strict`".to_string()
                });
                Diagnostic::new(code, span, format!("`{name}` is not in the vocabulary"))
                    .with_label("not declared")
                    .with_help(help)
            }
            TypeFinding::ArityConflict {
                span,
                name,
                given,
                first: (first, arity),
            } => Diagnostic::new(
                code,
                span,
                format!("`{name}` is used with {} here", plural(given, "argument")),
            )
            .with_label(format!("{given} given"))
            .with_secondary(
                first,
                format!("first used with {}", plural(arity, "argument")),
            ),
            TypeFinding::OutOfOrder {
                span,
                what,
                number,
                expected,
            } => Diagnostic::new(code, span, format!("{what} {number} is out of order"))
                .with_label(format!("expected {what} {expected}"))
                .with_help(format!(
                    "number the {what}s 1, 2, 3, … without gaps or repeats"
                )),
            TypeFinding::SecondPlan { span, first } => {
                Diagnostic::new(code, span, "a program has one plan")
                    .with_secondary(first, "the first plan")
            }
            TypeFinding::StepArity {
                span,
                action,
                params,
                given,
            } => {
                let types: Vec<&str> = params.iter().map(|(_, t)| t.as_str()).collect();
                let takes = if types.is_empty() {
                    "no arguments".to_string()
                } else {
                    and_list(&types)
                };
                let example: Vec<&str> = std::iter::once(action.as_str())
                    .chain(params.iter().map(|(n, _)| n.as_str()))
                    .collect();
                Diagnostic::new(
                    code,
                    span,
                    format!(
                        "`{action}` takes {}, but {given} given",
                        plural(params.len(), "argument")
                    ),
                )
                .with_label(format!("{given} given"))
                .with_help(format!("`{action}` takes {takes}: `{}`", example.join(" ")))
            }
            TypeFinding::PlanArgument { span, action, ty } => Diagnostic::new(
                code,
                span,
                format!("plan steps name objects, relations and features; `{action}` takes {ty}"),
            ),
            TypeFinding::StepWithoutCode {
                span,
                number,
                code: block,
            } => Diagnostic::new(code, span, format!("plan step {number} has no code"))
                .with_label("this step")
                .with_secondary(block, "the code block")
                .with_help(format!("add `step {number} {{ … }}` to the code")),
            TypeFinding::CodeWithoutStep { span, number, plan } => {
                Diagnostic::new(code, span, format!("code step {number} has no plan step"))
                    .with_label("this step")
                    .with_secondary(plan, "the plan")
                    .with_help("every code step implements the plan step with its number")
            }
            TypeFinding::PlanWithoutCode { span } => {
                Diagnostic::new(code, span, "the plan has no code")
                    .with_label("this plan")
                    .with_help(
                        "add a `code { step 1 { … } }` block to check the code against the plan",
                    )
            }
            TypeFinding::CodeWithoutPlan { span } => {
                Diagnostic::new(code, span, "the code has no plan")
                    .with_label("this code")
                    .with_help("add a `plan { 1: … }` block to check the code against it")
            }
            TypeFinding::SecondCode { span, first } => {
                Diagnostic::new(code, span, "a program has one code block")
                    .with_secondary(first, "the first code block")
            }
            TypeFinding::ResultUnused { span, primitive } => Diagnostic::new(
                code,
                span,
                format!("the result of `{primitive}` is not used"),
            )
            .with_help("bind it with `let` and use it, or remove the call"),
            TypeFinding::NotACall { span } => {
                Diagnostic::new(code, span, "a statement must be a primitive call")
                    .with_label("this does nothing")
                    .with_help("call a primitive such as `moveto(p)` or `pick()`")
            }
            TypeFinding::UnusedVariable { span, name } => {
                Diagnostic::new(code, span, format!("variable `{name}` is never used"))
                    .with_label("bound here")
                    .with_help("remove the binding, or use it — in generated code an unused target often means the move went elsewhere")
            }
            TypeFinding::UnknownCodeName { span, name, close } => with_close(
                Diagnostic::new(code, span, format!("unknown name `{name}`"))
                    .with_label("not a variable, object, relation or feature"),
                close,
            ),
            TypeFinding::PrimitiveArity {
                span,
                name,
                given,
                forms,
            } => {
                let forms: Vec<String> = forms
                    .iter()
                    .map(|params| format!("`{name}({})`", params.join(", ")))
                    .collect();
                Diagnostic::new(
                    code,
                    span,
                    format!("`{name}` does not take {}", plural(given, "argument")),
                )
                .with_label(format!("{given} given"))
                .with_help(format!("write {}", forms.join(" or ")))
            }
            TypeFinding::ArgumentType {
                span,
                name,
                want,
                got,
                object,
            } => {
                let d = Diagnostic::new(
                    code,
                    span,
                    format!("`{name}` expects {want} here, found {got}"),
                )
                .with_label(format!("this is {got}"));
                match object {
                    Some(text) => d.with_help(format!(
                        "get the object's position first: `{name}(getpos({text}))`"
                    )),
                    None => d,
                }
            }
            TypeFinding::SecondScene { span, first } => {
                Diagnostic::new(code, span, "a program has one scene")
                    .with_secondary(first, "the first scene")
                    .with_help("merge the objects into one `scene { … }`")
            }
            TypeFinding::UnknownFrame { span, name } => {
                Diagnostic::new(code, span, format!("unknown frame `{name}`"))
                    .with_help("grasp scenes are given in the robot's base frame: `frame robot`")
            }
            TypeFinding::EmptyWorkspace { span } => Diagnostic::new(code, span, "the workspace is empty")
                .with_help("`from` is the lower corner and `to` the upper corner: every coordinate of `from` is smaller"),
            TypeFinding::EmptyName { span, entry } => {
                let message = match entry {
                    Entry::Object => "an object needs a name",
                    Entry::Feature => "a feature needs a name",
                };
                Diagnostic::new(code, span, message).with_label("empty name")
            }
            TypeFinding::DeclaredTwice {
                span,
                first,
                entry,
                name,
            } => {
                let (message, help) = match entry {
                    Entry::Object => (
                        format!("object `{name}` is declared twice"),
                        "object names are compared with spaces and underscores alike; rename one of them",
                    ),
                    Entry::Feature => (
                        format!("`{name}` is declared twice"),
                        "objects and features share one namespace, with spaces and underscores alike; rename one of them",
                    ),
                };
                Diagnostic::new(code, span, message)
                    .with_label("declared again here")
                    .with_secondary(first, "first declared here")
                    .with_help(help)
            }
            TypeFinding::UnknownObjectKind {
                span,
                kind,
                close,
                no_kinds,
            } => {
                let help = match close {
                    Some(h) => h,
                    None if no_kinds => "add `use std::tabletop` for the standard kinds, or declare it: `kind name { size: (x, y, z) }`".to_string(),
                    None => format!("declare it: `kind {kind} {{ size: (x, y, z) }}`"),
                };
                Diagnostic::new(code, span, format!("unknown kind `{kind}`"))
                    .with_label("not a declared kind")
                    .with_help(help)
            }
            TypeFinding::StateTwice { span, first } => {
                Diagnostic::new(code, span, "the open/closed state is given twice")
                    .with_secondary(first, "first given here")
            }
            TypeFinding::NotOpenable {
                span,
                object,
                state,
                kind,
            } => Diagnostic::new(code, span, format!("`{object}` cannot be `{state}`"))
                .with_label(format!("a `{kind}` is not openable")),
            TypeFinding::AttributeValue { span, attribute } => {
                let form = match attribute.as_str() {
                    "color" => "a name such as `red`",
                    "mass" => "a positive number (kg)",
                    "path" => "a list of points `[(x, y, z), (x, y, z)]`",
                    _ => "three numbers `(x, y, z)`",
                };
                Diagnostic::new(code, span, format!("`{attribute}` takes {form}"))
                    .with_label("this value")
            }
            TypeFinding::UnknownObjectAttribute { span, name, close } => {
                let help = close.unwrap_or_else(|| "object attributes are `at`, `size`, `color`, `mass`, `open`, `closed`, the flags of kinds and the state predicates true at the start".to_string());
                Diagnostic::new(code, span, format!("objects have no attribute `{name}`"))
                    .with_label("unknown attribute")
                    .with_help(help)
            }
            TypeFinding::NoSize { span, object, kind } => {
                Diagnostic::new(code, span, format!("object `{object}` has no size"))
                    .with_label(format!("kind `{kind}` declares none"))
                    .with_help("give the object `size: (x, y, z)` or its kind one")
            }
            TypeFinding::InteriorTooLarge {
                span,
                object,
                interior: i,
                size: s,
            } => Diagnostic::new(
                code,
                span,
                format!("the interior of `{object}` is larger than the object"),
            )
            .with_label(format!(
                "interior ({:.3}, {:.3}, {:.3}) in a size of ({:.3}, {:.3}, {:.3})",
                i[0], i[1], i[2], s[0], s[1], s[2]
            ))
            .with_help("a container's `interior` fits inside its `size` in every axis"),
            TypeFinding::PositionSet { span, kind, pose } => {
                let message = match pose {
                    WorldPose::At(p) => format!(
                        "this world puts every `{kind}` at ({}, {}, {}): the position written here is not used",
                        p[0], p[1], p[2]
                    ),
                    WorldPose::Z { z, written } => format!(
                        "this world puts every `{kind}` at z = {z}: z = {written} is read as {z}"
                    ),
                };
                Diagnostic::new(code, span, message)
                    .with_label("position set by the world")
                    .with_help(
                        "the kind's `fixed_at` or `fixed_z` says where the world's loader puts it",
                    )
            }
            TypeFinding::PathTwice { span, first } => {
                Diagnostic::new(code, span, "the path is given twice")
                    .with_label("given again here")
                    .with_secondary(first, "first given here")
            }
            TypeFinding::UnknownFeatureAttribute { span, name, close } => {
                let help = close.unwrap_or_else(|| {
                    "a feature is a polyline, not an object: it takes `color` and `path`".to_string()
                });
                Diagnostic::new(code, span, format!("features have no attribute `{name}`"))
                    .with_label("unknown attribute")
                    .with_help(help)
            }
            TypeFinding::NoPath { span, feature } => {
                Diagnostic::new(code, span, format!("feature `{feature}` has no path"))
                    .with_label("no `path`")
                    .with_help(
                        "give it its points from start to end: `path: [(0.4, 0.1, 0), (0.5, 0.1, 0)]`",
                    )
            }
            TypeFinding::PathNotList { span } => Diagnostic::new(code, span, "`path` takes a list of points")
                .with_label("not a list")
                .with_help("write the points from start to end in brackets: `path: [(0.4, 0.1, 0), (0.5, 0.1, 0)]`"),
            TypeFinding::PointNotTriple { span } => {
                Diagnostic::new(code, span, "a point of a path takes three numbers")
                    .with_label("expected `(x, y, z)`")
            }
            TypeFinding::PathTooShort { span, points } => Diagnostic::new(
                code,
                span,
                format!("a path needs at least two points, found {points}"),
            )
            .with_label("this path")
            .with_help("the first point is the feature's start marker and the last its end marker"),
            TypeFinding::WrongKind {
                span,
                want,
                object,
                kind,
            } => Diagnostic::new(
                code,
                span,
                format!("expected an object of kind `{want}`, found `{object}`"),
            )
            .with_label(format!("a `{kind}`")),
            TypeFinding::DemoArity {
                span,
                callee,
                name,
                takes,
                given,
                declared,
            } => {
                let d = Diagnostic::new(
                    code,
                    span,
                    format!(
                        "`{name}` takes {}, but {given} given",
                        plural(takes, "argument")
                    ),
                );
                let d = match callee {
                    DemoCallee::Action => d,
                    DemoCallee::Predicate => d.with_label(format!("{given} given")),
                };
                d.with_secondary(declared, "declared here")
            }
            TypeFinding::NothingToCheck { span } => Diagnostic::new(
                code,
                span,
                "nothing to check: no plan, code or demonstration",
            )
            .with_label("the file holds only this and declarations")
            .with_help("a task has a `plan { 1: … }` and its `code`, or a `demo`; a file of declarations is used from another file"),
            TypeFinding::Unknown {
                span,
                what,
                name,
                close,
                candidates,
            } => {
                let (noun, label, when_none, intro) = what.words();
                let candidates: Vec<&str> = candidates.iter().map(String::as_str).collect();
                Diagnostic::new(code, span, format!("unknown {noun} `{name}`"))
                    .with_label(label)
                    .with_help(candidates_help(close, &candidates, when_none, intro))
            }
        }
    }
}

/// The help of an unknown name: the close match `suggestion` when there is
/// one, else `when_none` when there are no candidates at all, else the
/// candidates, each quoted, after `intro`.
pub(super) fn candidates_help(
    suggestion: Option<String>,
    cands: &[&str],
    when_none: Option<&str>,
    intro: &str,
) -> String {
    match (suggestion, when_none) {
        (Some(h), _) => h,
        (None, Some(none)) if cands.is_empty() => none.to_string(),
        (None, _) => format!(
            "{intro} {}",
            cands
                .iter()
                .map(|c| format!("`{c}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::FileId;

    fn at(n: usize) -> Span {
        Span::new(FileId(0), n, n + 1)
    }

    #[test]
    fn a_steps_arity_help_shows_the_form_to_write() {
        let d = |params: Vec<(&str, &str)>, given| {
            TypeFinding::StepArity {
                span: at(0),
                action: "place".into(),
                params: params
                    .into_iter()
                    .map(|(n, t)| (n.to_string(), t.to_string()))
                    .collect(),
                given,
            }
            .diagnostic()
        };
        let three = d(
            vec![("x", "an object"), ("r", "a relation"), ("y", "an object")],
            2,
        );
        assert_eq!(three.code, Code::Arity);
        assert_eq!(three.message, "`place` takes 3 arguments, but 2 given");
        assert_eq!(
            three.help.as_deref(),
            Some("`place` takes an object, a relation and an object: `place x r y`")
        );
        let none = d(Vec::new(), 1);
        assert_eq!(
            none.help.as_deref(),
            Some("`place` takes no arguments: `place`")
        );
    }

    #[test]
    fn an_unknown_kind_without_any_kind_points_to_the_stdlib() {
        let d = |close: Option<&str>, no_kinds| {
            TypeFinding::UnknownObjectKind {
                span: at(0),
                kind: "cube".into(),
                close: close.map(String::from),
                no_kinds,
            }
            .diagnostic()
            .help
        };
        assert!(d(None, true).is_some_and(|h| h.starts_with("add `use std::tabletop`")));
        assert_eq!(
            d(None, false).as_deref(),
            Some("declare it: `kind cube { size: (x, y, z) }`")
        );
        assert_eq!(
            d(Some("did you mean `cub`?"), true).as_deref(),
            Some("did you mean `cub`?")
        );
    }

    #[test]
    fn an_attribute_value_says_the_form_its_attribute_takes() {
        for (attribute, form) in [
            ("color", "a name such as `red`"),
            ("mass", "a positive number (kg)"),
            ("path", "a list of points `[(x, y, z), (x, y, z)]`"),
            ("at", "three numbers `(x, y, z)`"),
        ] {
            let d = TypeFinding::AttributeValue {
                span: at(0),
                attribute: attribute.into(),
            }
            .diagnostic();
            assert_eq!(d.code, Code::BadAttribute);
            assert_eq!(d.message, format!("`{attribute}` takes {form}"));
        }
    }

    #[test]
    fn a_name_declared_twice_is_worded_for_its_entry() {
        let d = |entry| {
            TypeFinding::DeclaredTwice {
                span: at(5),
                first: at(0),
                entry,
                name: "red cord".into(),
            }
            .diagnostic()
        };
        assert_eq!(
            d(Entry::Object).message,
            "object `red cord` is declared twice"
        );
        let feature = d(Entry::Feature);
        assert_eq!(feature.message, "`red cord` is declared twice");
        assert!(feature
            .help
            .is_some_and(|h| h.starts_with("objects and features share one namespace")));
        assert_eq!(feature.labels[0].message, "first declared here");
    }

    #[test]
    fn a_position_the_world_sets_says_what_it_is_read_as() {
        let d = |pose| {
            TypeFinding::PositionSet {
                span: at(0),
                kind: "box".into(),
                pose,
            }
            .diagnostic()
            .message
        };
        assert_eq!(
            d(WorldPose::Z {
                z: 0.05,
                written: 0.2
            }),
            "this world puts every `box` at z = 0.05: z = 0.2 is read as 0.05"
        );
        assert_eq!(
            d(WorldPose::At([0.5, 0.0, 0.1])),
            "this world puts every `box` at (0.5, 0, 0.1): the position written here is not used"
        );
    }

    #[test]
    fn an_unknown_name_offers_the_close_match_the_names_there_are_or_how_to_declare_one() {
        let d = |what, close: Option<&str>, candidates: &[&str]| {
            TypeFinding::Unknown {
                span: at(0),
                what,
                name: "cup".into(),
                close: close.map(String::from),
                candidates: candidates.iter().map(|c| c.to_string()).collect(),
            }
            .diagnostic()
        };
        let object = d(Unknown::Object, None, &["mug", "plate"]);
        assert_eq!(object.code, Code::UnknownName);
        assert_eq!(object.message, "unknown object `cup`");
        assert_eq!(object.help.as_deref(), Some("the scene has `mug`, `plate`"));
        let none = d(Unknown::Object, None, &[]);
        assert_eq!(
            none.help.as_deref(),
            Some("declare the objects in a `scene { … }`")
        );
        let close = d(Unknown::Primitive, Some("did you mean `cap`?"), &["cap"]);
        assert_eq!(close.code, Code::UnknownCallable);
        assert_eq!(
            close.primary_label.as_deref(),
            Some("not a declared primitive")
        );
        assert_eq!(close.help.as_deref(), Some("did you mean `cap`?"));
        assert_eq!(
            d(Unknown::Relation, None, &["left"]).code,
            Code::UnknownRelation
        );
        // With no relation declared at all, not an empty list.
        assert!(d(Unknown::Relation, None, &[])
            .help
            .is_some_and(|h| h.starts_with("add `use std::tabletop`")));
    }
}
