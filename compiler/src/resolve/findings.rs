//! What name resolution finds in the declarations (kinds, robots,
//! relations, actions, primitives, clauses), as data, and the one place it
//! is worded. A `close` field is the help of a close match
//! (`did_you_mean`), when there is one.

use crate::codes::Code;
use crate::diagnostic::Diagnostic;
use crate::source::Span;

use super::MAX_METRES;

/// What name resolution finds.
#[derive(Debug, Clone, PartialEq)]
pub enum ResolveFinding {
    /// E0211: a number that is no length on a table.
    BeyondMetres {
        /// The number.
        span: Span,
        /// What it is a part of, as the message names it.
        what: String,
        /// Its value.
        value: f64,
    },
    /// E0206: a name declared twice in its namespace.
    DefinedTwice {
        /// The second declaration.
        span: Span,
        /// The first.
        first: Span,
        /// What is declared: "kind", "relation", …
        what: String,
        /// The name.
        name: String,
    },
    /// E0202: a kind whose parent is no kind.
    UnknownParent {
        /// The kind.
        span: Span,
        /// Its name.
        kind: String,
        /// The parent as written.
        parent: String,
        /// A close match.
        close: Option<String>,
    },
    /// E0214: a kind among its own ancestors.
    KindCycle {
        /// The kind.
        span: Span,
        /// Its name.
        kind: String,
    },
    /// E0206: a parameter declared twice.
    ParamTwice {
        /// The second.
        span: Span,
        /// The first.
        first: Span,
        /// Its name.
        name: String,
    },
    /// E0211: a kind attribute with a value that does not exist.
    KindAttribute {
        /// The attribute's name.
        span: Span,
        /// Its text.
        name: String,
        /// Its value.
        value: Span,
    },
    /// E0211: an attribute whose value has the wrong form.
    AttributeForm {
        /// The value (or the attribute, without one).
        span: Span,
        /// The attribute.
        attribute: String,
        /// The form it takes.
        form: Form,
    },
    /// E0206: a second robot in one world.
    SecondRobot {
        /// The second robot's name.
        span: Span,
        /// Its name.
        name: String,
        /// The first robot's declaration and name.
        first: (Span, String),
    },
    /// E0211: a robot attribute that does not exist.
    RobotAttribute {
        /// The attribute's name.
        span: Span,
        /// Its text.
        name: String,
    },
    /// E0211: a robot that leaves attributes out.
    RobotIncomplete {
        /// The robot's name.
        span: Span,
        /// Its name.
        robot: String,
        /// The attributes it does not give.
        missing: Vec<String>,
    },
    /// E0211: an extent that is not positive in every axis.
    NotPositive {
        /// The value.
        span: Span,
        /// The attribute.
        what: String,
    },
    /// E0211: a point or extent that is not three numbers.
    NotTriple {
        /// The value.
        span: Span,
        /// The attribute.
        what: String,
    },
    /// E0215: a clause the declaration does not take.
    UnknownClause {
        /// The clause's keyword.
        span: Span,
        /// The declarations, as the message names them: "relations".
        what: String,
        /// The keyword.
        keyword: String,
        /// The clauses they take.
        allowed: Vec<String>,
        /// A close match.
        close: Option<String>,
    },
    /// E0215: a clause given twice that is given once.
    ClauseTwice {
        /// The second.
        span: Span,
        /// The keyword.
        keyword: String,
        /// The first.
        first: Span,
    },
    /// E0215: a clause of one expression given more or none.
    ClauseArity {
        /// The clause.
        span: Span,
        /// The keyword.
        keyword: String,
        /// How many expressions it has.
        given: usize,
    },
    /// E0207: a relation that does not take two parameters.
    RelationArity {
        /// The relation's name.
        span: Span,
        /// Its text.
        name: String,
    },
    /// E0208: a primitive's result of a type primitives do not return.
    PrimitiveReturn {
        /// The type.
        span: Span,
        /// Its name.
        ty: String,
    },
    /// E0206: a module used twice.
    UsedTwice {
        /// The second `use`.
        span: Span,
        /// The module's path.
        path: String,
    },
    /// E0206: a second world (`std::tabletop` and `std::longvil`).
    SecondWorld {
        /// The second `use`.
        span: Span,
        /// The module's path.
        path: String,
    },
    /// E0212: a `use` of no module.
    UnknownModule {
        /// The `use`.
        span: Span,
        /// The path as written.
        path: String,
        /// A close match.
        close: Option<String>,
    },
}

/// The form an attribute takes, as its help says it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Form {
    /// A kind's `origin`.
    Origin,
    /// A kind's `fixed_z`.
    FixedZ,
    /// A kind's `size`, `interior` or `mass`.
    Extent,
    /// A robot's `facing`, given as zero.
    FacingZero,
    /// A robot's `facing`.
    Facing,
    /// A robot's `shoulder`, `reach` or `inner_reach`.
    Length,
}

impl Form {
    fn help(self) -> &'static str {
        match self {
            Form::Origin => "`origin` is `bottom` (an object's `at` is the centre of its bottom face) or `centre`",
            Form::FixedZ => "`fixed_z` takes a height in metres",
            Form::Extent => "`size` and `interior` take `(x, y, z)`; `mass` takes a positive number",
            Form::FacingZero => "`facing` is a direction `(x, y)` that is not zero",
            Form::Facing => "`facing` takes a direction `(x, y)`",
            Form::Length => "takes a length in metres, at least 0",
        }
    }
}

/// What a robot declares, as the help of its findings says it.
const ROBOT_ATTRS: &str = "a robot declares `base: (x, y, z)`, `facing: (x, y)`, `shoulder`, `reach`, `inner_reach` (metres) and `home: (x, y, z)`";

impl ResolveFinding {
    /// The finding's code.
    pub fn code(&self) -> Code {
        match self {
            ResolveFinding::BeyondMetres { .. }
            | ResolveFinding::KindAttribute { .. }
            | ResolveFinding::AttributeForm { .. }
            | ResolveFinding::RobotAttribute { .. }
            | ResolveFinding::RobotIncomplete { .. }
            | ResolveFinding::NotPositive { .. }
            | ResolveFinding::NotTriple { .. } => Code::BadAttribute,
            ResolveFinding::DefinedTwice { .. }
            | ResolveFinding::ParamTwice { .. }
            | ResolveFinding::SecondRobot { .. } => Code::Duplicate,
            ResolveFinding::UnknownParent { .. } => Code::UnknownKind,
            ResolveFinding::KindCycle { .. } => Code::KindCycle,
            ResolveFinding::UnknownClause { .. }
            | ResolveFinding::ClauseTwice { .. }
            | ResolveFinding::ClauseArity { .. } => Code::BadClause,
            ResolveFinding::RelationArity { .. } => Code::Arity,
            ResolveFinding::PrimitiveReturn { .. } => Code::TypeMismatch,
            ResolveFinding::UsedTwice { .. } | ResolveFinding::SecondWorld { .. } => {
                Code::Duplicate
            }
            ResolveFinding::UnknownModule { .. } => Code::UnknownModule,
        }
    }

    /// The finding in words: one arm per finding.
    pub fn diagnostic(self) -> Diagnostic {
        let code = self.code();
        match self {
            ResolveFinding::BeyondMetres { span, what, value } => Diagnostic::new(
                code,
                span,
                format!("{what} is {value} m here, beyond {MAX_METRES} m"),
            )
            .with_label("not a length on a table")
            .with_help("positions and sizes are in metres, in the robot's frame"),
            ResolveFinding::DefinedTwice {
                span,
                first,
                what,
                name,
            } => Diagnostic::new(code, span, format!("{what} `{name}` is defined twice"))
                .with_label("defined again here")
                .with_secondary(first, "first defined here")
                .with_help("remove one of the definitions, or rename one"),
            ResolveFinding::UnknownParent {
                span,
                kind,
                parent,
                close,
            } => {
                let d = Diagnostic::new(
                    code,
                    span,
                    format!("kind `{kind}` extends unknown kind `{parent}`"),
                );
                match close {
                    Some(h) => d.with_help(h),
                    None => d,
                }
            }
            ResolveFinding::KindCycle { span, kind } => {
                Diagnostic::new(code, span, format!("kind `{kind}` inherits from itself"))
                    .with_help("break the cycle of parents")
            }
            ResolveFinding::ParamTwice { span, first, name } => {
                Diagnostic::new(code, span, format!("parameter `{name}` is declared twice"))
                    .with_secondary(first, "first declared here")
            }
            ResolveFinding::KindAttribute { span, name, value } => Diagnostic::new(
                code,
                span,
                format!("kinds have no attribute `{name}`"),
            )
            .with_secondary(value, "this value")
            .with_help("kind attributes are `size`, `interior`, `mass`, `origin`, `fixed_at` and `fixed_z`; a word on its own is a flag, such as `stackable`"),
            ResolveFinding::AttributeForm {
                span,
                attribute,
                form,
            } => Diagnostic::new(
                code,
                span,
                format!("`{attribute}` has a value of the wrong form"),
            )
            .with_label("this value")
            .with_help(form.help()),
            ResolveFinding::SecondRobot {
                span,
                name,
                first: (first, first_name),
            } => Diagnostic::new(
                code,
                span,
                format!("a world has one robot: `{name}` is declared after `{first_name}`"),
            )
            .with_label("a second robot")
            .with_secondary(first, "first declared here")
            .with_help("remove one of the declarations"),
            ResolveFinding::RobotAttribute { span, name } => {
                Diagnostic::new(code, span, format!("robots have no attribute `{name}`"))
                    .with_label("unknown attribute")
                    .with_help(ROBOT_ATTRS)
            }
            ResolveFinding::RobotIncomplete {
                span,
                robot,
                missing,
            } => {
                let missing: Vec<String> = missing.iter().map(|m| format!("`{m}`")).collect();
                Diagnostic::new(
                    code,
                    span,
                    format!("robot `{robot}` does not give {}", missing.join(", ")),
                )
                .with_help(ROBOT_ATTRS)
            }
            ResolveFinding::NotPositive { span, what } => {
                Diagnostic::new(code, span, format!("`{what}` must be positive in every axis"))
                    .with_label("here")
            }
            ResolveFinding::NotTriple { span, what } => {
                Diagnostic::new(code, span, format!("`{what}` takes three numbers"))
                    .with_label("expected `(x, y, z)`")
                    .with_help(format!("write `{what}: (0.05, 0.05, 0.06)`"))
            }
            ResolveFinding::UnknownClause {
                span,
                what,
                keyword,
                allowed,
                close,
            } => {
                let quoted: Vec<String> = allowed.iter().map(|k| format!("`{k}:`")).collect();
                let help = close.unwrap_or_else(|| {
                    format!("{what} take {}", crate::diagnostic::and_list(&quoted))
                });
                Diagnostic::new(code, span, format!("{what} take no `{keyword}:` clause"))
                    .with_label("unknown clause")
                    .with_help(help)
            }
            ResolveFinding::ClauseTwice {
                span,
                keyword,
                first,
            } => Diagnostic::new(code, span, format!("`{keyword}:` is given twice"))
                .with_secondary(first, "first given here"),
            ResolveFinding::ClauseArity {
                span,
                keyword,
                given,
            } => Diagnostic::new(
                code,
                span,
                format!("`{keyword}:` takes exactly one expression"),
            )
            .with_label(format!("{given} given")),
            ResolveFinding::RelationArity { span, name } => Diagnostic::new(
                code,
                span,
                format!("relation `{name}` must take two parameters"),
            )
            .with_help("a relation relates an object to a reference: `relation left(a, b) { … }`"),
            ResolveFinding::PrimitiveReturn { span, ty } => {
                Diagnostic::new(code, span, format!("a primitive cannot return `{ty}`"))
                    .with_help("primitives return `pos`, `number` or `bool`, or nothing")
            }
            ResolveFinding::UsedTwice { span, path } => {
                Diagnostic::new(code, span, format!("`{path}` is used twice"))
                    .with_help("remove the second `use`")
            }
            ResolveFinding::SecondWorld { span, path } => Diagnostic::new(
                code,
                span,
                format!("`{path}` is a second world"),
            )
            .with_label("a file uses one world")
            .with_help("`std::tabletop` and `std::longvil` declare the same kinds and relations in different frames; keep one `use`"),
            ResolveFinding::UnknownModule { span, path, close } => {
                let help = close.unwrap_or_else(|| {
                    "the standard modules are `std::tabletop`, `std::longvil` and `std::video2demo`"
                        .to_string()
                });
                Diagnostic::new(code, span, format!("unknown module `{path}`"))
                    .with_label("no such module")
                    .with_help(help)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::FileId;

    #[test]
    fn an_unknown_clause_lists_the_clauses_unless_one_is_close() {
        let d = |close: Option<&str>| {
            ResolveFinding::UnknownClause {
                span: Span::new(FileId(0), 0, 3),
                what: "relations".into(),
                keyword: "hold".into(),
                allowed: vec!["target".into(), "holds".into(), "requires".into()],
                close: close.map(String::from),
            }
            .diagnostic()
        };
        let listed = d(None);
        assert_eq!(listed.code, Code::BadClause);
        assert_eq!(listed.message, "relations take no `hold:` clause");
        assert_eq!(
            listed.help.as_deref(),
            Some("relations take `target:`, `holds:` and `requires:`")
        );
        assert_eq!(
            d(Some("did you mean `holds`?")).help.as_deref(),
            Some("did you mean `holds`?")
        );
    }

    #[test]
    fn a_robot_is_told_what_it_leaves_out() {
        let d = ResolveFinding::RobotIncomplete {
            span: Span::new(FileId(0), 0, 3),
            robot: "ur5e".into(),
            missing: vec!["reach".into(), "home".into()],
        }
        .diagnostic();
        assert_eq!(d.message, "robot `ur5e` does not give `reach`, `home`");
        assert!(d.help.is_some_and(|h| h.starts_with("a robot declares")));
    }
}
