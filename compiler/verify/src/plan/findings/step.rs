//! What the verifier's verdicts on a plan step mean: a precondition that
//! fails (E0301, W0502), a target that is never free (E0401, W0401), code
//! that calls other primitives than its step (E0503) or follows another
//! feature (E0501), and code that does not do what its step does (E0501,
//! E0502, E0503, E0504, E0505, W0501), each with the configuration it
//! fails in.

use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::Diagnostic;
use grasp_compiler::source::Span;

use super::{Configuration, StepAt};
use crate::plan::PLACE_TOLERANCE;

/// What the verifier finds about one plan step.
#[derive(Debug, Clone, PartialEq)]
pub enum StepFinding {
    /// E0401, or W0401 when what is there can carry the object: a
    /// placement whose target is taken in every configuration the plan
    /// allows.
    TargetTaken {
        /// The step.
        step: StepAt,
        /// The placed object's name (or "the object").
        placed: String,
        /// What stands on the target in the file's scene (none when the
        /// file has no scene, or an earlier step puts it there).
        occupants: Vec<Occupant>,
        /// Those of them that can carry nothing.
        cannot_carry: Vec<String>,
        /// Without occupants: the assumptions that keep the target taken,
        /// where they were made.
        why: Vec<(Span, String)>,
    },
    /// E0503: the code of a built-in step calls other primitives than the
    /// step calls for.
    WrongPrimitives {
        /// The step.
        step: StepAt,
        /// Its action.
        action: String,
        /// Where the code goes wrong.
        at: Span,
        /// How.
        call: CallMismatch,
        /// The primitives the step calls for, in order.
        wanted: Vec<String>,
    },
    /// E0501: the code of a `follow` step follows another feature.
    WrongFeature {
        /// The step.
        step: StepAt,
        /// The code's `follow`.
        at: Span,
        /// The feature the code follows.
        got: String,
        /// The feature the plan follows.
        want: String,
    },
    /// E0301: a precondition of the step that does not hold.
    Precondition {
        /// The step.
        step: StepAt,
        /// Its action.
        action: String,
        /// The precondition, its parameters replaced by the step's
        /// arguments.
        formula: String,
        /// The last earlier step after which it became false.
        made_false_by: Option<StepAt>,
        /// Where it fails.
        config: Configuration,
        /// Whether that is the file's own scene.
        in_scene: bool,
    },
    /// W0502: a precondition that holds in the file's own scene and fails
    /// in another configuration.
    FragilePrecondition {
        /// The step.
        step: StepAt,
        /// Its action.
        action: String,
        /// The precondition.
        formula: String,
        /// The last earlier step after which it became false.
        made_false_by: Option<StepAt>,
        /// Where it fails.
        config: Configuration,
    },
    /// W0501: the code does what its step does in the file's own scene,
    /// but not in every configuration.
    FragileCode {
        /// The step.
        step: StepAt,
        /// Where it fails.
        config: Configuration,
    },
    /// E0504: a primitive of the step's code fails.
    PrimitiveFails {
        /// The step.
        step: StepAt,
        /// The primitive's call.
        at: Span,
        /// What goes wrong, as the run of the code says it.
        what: String,
        /// Where it fails.
        config: Configuration,
        /// Whether that is the file's own scene.
        here: bool,
    },
    /// The code of the step leaves another state than the step does.
    CodeDiffers {
        /// The step.
        step: StepAt,
        /// The head of the step's code block.
        code_head: Option<Span>,
        /// How it differs.
        difference: CodeDifference,
        /// Where.
        config: Configuration,
        /// Whether that is the file's own scene.
        here: bool,
    },
}

/// Something on a target that is never free.
#[derive(Debug, Clone, PartialEq)]
pub enum Occupant {
    /// An object an earlier step puts there.
    PutBy {
        /// The object.
        name: String,
        /// The step that puts it there.
        step: StepAt,
    },
    /// An object that stands there from the start.
    Stands {
        /// The object.
        name: String,
        /// Its declaration.
        at: Span,
    },
}

impl Occupant {
    fn name(&self) -> &str {
        match self {
            Occupant::PutBy { name, .. } | Occupant::Stands { name, .. } => name,
        }
    }
}

/// How the primitives a step's code calls differ from the ones it calls
/// for.
#[derive(Debug, Clone, PartialEq)]
pub enum CallMismatch {
    /// It calls a primitive the step does not call for.
    Extra(String),
    /// It calls this primitive more than once.
    Twice(String),
    /// It never calls this primitive.
    Never(String),
}

/// How the code of a step differs from the step, in the counterexample.
#[derive(Debug, Clone, PartialEq)]
pub enum CodeDifference {
    /// E0505: the code misses part of a declared action's effect (`missed`
    /// is `None` when no single fact shows it).
    DeclaredEffect {
        /// The action.
        action: String,
        /// What differs first.
        missed: Option<DeclaredMiss>,
    },
    /// E0501: a `pick` whose code grasps another object, or none.
    WrongObject {
        /// What the code grasps.
        grasped: Option<String>,
        /// What the plan picks.
        wanted: String,
    },
    /// E0502, E0503 (or E0401 when the plan's own placement misses): the
    /// placement or other built-in step lands the object elsewhere.
    Placement(Placement),
}

/// What differs first after the code of a declared action's step.
#[derive(Debug, Clone, PartialEq)]
pub enum DeclaredMiss {
    /// A state fact.
    Fact {
        /// The predicate.
        predicate: String,
        /// Its arguments' names.
        args: Vec<String>,
        /// Its value after the code.
        got: bool,
        /// Its value after the plan's step.
        want: bool,
        /// Its value before the step.
        was: bool,
        /// The primitives (not built in) that declare the wanted value.
        declaring: Vec<String>,
    },
    /// Whether an object is closed.
    Closed {
        /// The object.
        object: String,
        /// After the code.
        got: bool,
        /// After the plan's step.
        want: bool,
    },
    /// Whether the gripper holds an object.
    Held {
        /// The object.
        object: String,
        /// Whether the code leaves it held.
        held: bool,
    },
    /// Where an object the effect places ends up.
    Misplaced {
        /// The object.
        object: String,
        /// Where the code leaves it.
        got: [f64; 3],
        /// How far from the plan's spot, in x and y.
        dist: f64,
        /// The effect's relation and reference.
        relation: (String, String),
        /// Where the plan's step puts it.
        want: [f64; 3],
    },
    /// Objects the action leaves alone that the code moves.
    Moves(Vec<String>),
}

/// A placement (or other built-in step) whose code lands the object
/// elsewhere than the step.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    /// Whether the step is a `place` (else another built-in step).
    pub place: bool,
    /// The relation the step establishes, as written: `left_of(cup, box)`.
    pub relation: String,
    /// Where the code leaves the object, if the step has one.
    pub object: Option<Landed>,
    /// Where the plan's step puts it and how far the code's release is
    /// (for a `place`).
    pub planned: Option<Planned>,
    /// What goes wrong.
    pub miss: PlacementMiss,
}

/// Where the code leaves an object: its name, centre, and the relations
/// it is in with the others (`(relation, other)`).
#[derive(Debug, Clone, PartialEq)]
pub struct Landed {
    /// The object.
    pub name: String,
    /// Its centre.
    pub at: [f64; 3],
    /// The relations it is in.
    pub relations: Vec<(String, String)>,
}

/// Where a `place` step puts the object and where its code does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Planned {
    /// Where the plan's step puts it.
    pub want: [f64; 3],
    /// Where the code does.
    pub got: [f64; 3],
    /// How far apart, in x and y.
    pub dist: f64,
    /// Whether the step's relation holds where the code puts it.
    pub relation_holds: bool,
}

/// What goes wrong in a placement.
#[derive(Debug, Clone, PartialEq)]
pub enum PlacementMiss {
    /// The relation holds, but the release is too far from the plan's.
    FarFromPlan {
        /// The object.
        object: String,
        /// How far, in x and y.
        dist: f64,
    },
    /// The code does not establish the relation.
    NotEstablished,
    /// Released over the plan's spot, the object lands on another
    /// surface.
    OtherSurface {
        /// The object.
        object: String,
        /// Its height there.
        got: f64,
        /// Its height after the plan's step.
        want: f64,
    },
    /// The plan's own placement misses its relation (E0401: the code is
    /// not to blame).
    PlanMisses {
        /// The object.
        object: String,
        /// Where it lands.
        lands: [f64; 3],
    },
    /// The object lands where the plan puts it, but the code changes
    /// something else.
    Disturbs {
        /// The object.
        object: String,
        /// What else changes.
        others: Vec<Disturbance>,
    },
}

/// Something else a placement's code changes.
#[derive(Debug, Clone, PartialEq)]
pub enum Disturbance {
    /// This object moves.
    Moves(String),
    /// This object is held.
    Held(String),
}

/// `d` with the configuration it fails in, for replay, and whether that
/// is the file's own scene.
fn carrying(mut d: Diagnostic, config: Configuration, in_scene: bool) -> Diagnostic {
    d.counterexample = Some(config.0);
    d.in_scene = in_scene;
    d
}

fn names<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    names
        .into_iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn show_at(v: [f64; 3]) -> String {
    format!("({:.3}, {:.3}, {:.3})", v[0], v[1], v[2])
}

impl StepFinding {
    /// The finding in words: one arm per finding, the plan verifier's
    /// words for its verdicts on a step in one place.
    pub fn diagnostic(self) -> Diagnostic {
        match self {
            StepFinding::TargetTaken {
                step,
                placed,
                occupants,
                cannot_carry,
                why,
            } => target_taken(step, &placed, &occupants, &cannot_carry, why),
            StepFinding::WrongPrimitives {
                step,
                action,
                at,
                call,
                wanted,
            } => wrong_primitives(step, &action, at, &call, &wanted),
            StepFinding::WrongFeature {
                step,
                at,
                got,
                want,
            } => Diagnostic::new(
                Code::WrongObject,
                at,
                format!(
                    "step {}: the code follows `{got}`, but the plan follows `{want}`",
                    step.number
                ),
            )
            .with_label(format!("follows `{got}`"))
            .with_secondary(step.span, "the plan step")
            .with_help(format!("write `follow(\"{want}\")`")),
            StepFinding::Precondition {
                step,
                action,
                formula,
                made_false_by,
                config,
                in_scene,
            } => {
                let mut d = Diagnostic::new(
                    Code::Precondition,
                    step.span,
                    format!(
                        "step {}: `{action}` needs `{formula}`, which does not hold",
                        step.number
                    ),
                )
                .with_label(format!("`{formula}` is false before this step"));
                if let Some(j) = made_false_by {
                    d = d.with_secondary(
                        j.span,
                        format!("step {} makes `{formula}` false", j.number),
                    );
                }
                d = d.with_help(if in_scene {
                    "it fails in this scene; reorder the steps, or add the step that makes it true"
                        .to_string()
                } else {
                    format!(
                        "reorder the steps, or add the step that makes it true; it fails when {}",
                        config.words()
                    )
                });
                carrying(d, config, in_scene)
            }
            StepFinding::FragilePrecondition {
                step,
                action,
                formula,
                made_false_by,
                config,
            } => {
                let mut d = Diagnostic::new(
                    Code::FragilePrecondition,
                    step.span,
                    format!(
                        "step {}: `{formula}` holds in this scene, but not in every configuration",
                        step.number
                    ),
                )
                .with_label(format!("`{action}` needs `{formula}`"))
                .with_help(format!("it fails when {}", config.words()));
                if let Some(j) = made_false_by {
                    d = d
                        .with_secondary(j.span, format!("there, step {} makes it false", j.number));
                }
                carrying(d, config, false)
            }
            StepFinding::FragileCode { step, config } => {
                let d = Diagnostic::new(
                    Code::Fragile,
                    step.span,
                    format!(
                        "step {}: the code is right in this scene, but not in every configuration",
                        step.number
                    ),
                )
                .with_label("depends on where the objects happen to be")
                .with_help(format!("it fails when {}", config.words()));
                carrying(d, config, false)
            }
            StepFinding::PrimitiveFails {
                step,
                at,
                what,
                config,
                here,
            } => {
                let when = if here {
                    "in this scene".to_string()
                } else {
                    format!("when {}", config.words())
                };
                let d = Diagnostic::new(
                    Code::PrimitiveFails,
                    at,
                    format!("step {}: {what}", step.number),
                )
                .with_label("fails here")
                .with_secondary(step.span, "the plan step")
                .with_help(format!("it happens {when}"));
                carrying(d, config, here)
            }
            StepFinding::CodeDiffers {
                step,
                code_head,
                difference,
                config,
                here,
            } => {
                let mut d = difference.diagnostic(step, here);
                if let Some(head) = code_head {
                    d = d.with_secondary(head, "the code of this step");
                }
                d.help = Some(match (d.help.take(), here) {
                    (Some(h), true) => h,
                    (Some(h), false) => format!("{h}; counterexample: {}", config.words()),
                    (None, true) => "it fails in this scene".to_string(),
                    (None, false) => format!("counterexample: {}", config.words()),
                });
                carrying(d, config, here)
            }
        }
    }
}

/// E0401 or W0401 for a target taken in every configuration. When what is
/// there can carry the object, it lands on it — the defined behaviour of
/// `place()` (auto-stacking, as in LongVIL's evaluator), so a warning;
/// when it cannot, the step can never succeed.
fn target_taken(
    step: StepAt,
    placed: &str,
    occupants: &[Occupant],
    cannot_carry: &[String],
    why: Vec<(Span, String)>,
) -> Diagnostic {
    let mut d = if cannot_carry.is_empty() {
        let on = if occupants.is_empty() {
            "what an earlier step put there".to_string()
        } else {
            names(occupants.iter().map(Occupant::name))
        };
        Diagnostic::new(
            Code::OccupiedTarget,
            step.span,
            format!(
                "step {}: in every configuration `{placed}` lands on top of {on}",
                step.number
            ),
        )
        .with_label("the spot is always taken")
        .with_help(format!(
            "`place()` releases onto the highest surface under the gripper, so `{placed}` is stacked there; the plan's relation may still hold, but if it meant free table space, choose another relation or reference"
        ))
    } else {
        Diagnostic::new(
            Code::SpatialConflict,
            step.span,
            format!(
                "step {}: `{placed}` can never land on free space: {} is always there and cannot carry it",
                step.number,
                names(cannot_carry.iter().map(String::as_str))
            ),
        )
        .with_label("the spot is always taken")
        .with_help("choose another relation or reference, or move what is there first")
    };
    for occupant in occupants {
        d = match occupant {
            Occupant::PutBy { name, step } => d.with_secondary(
                step.span,
                format!("step {} puts `{name}` there", step.number),
            ),
            Occupant::Stands { name, at } => {
                d.with_secondary(*at, format!("`{name}` stands there"))
            }
        };
    }
    for (span, message) in why {
        d = d.with_secondary(span, message);
    }
    d
}

/// E0503 for code that calls other primitives than its step calls for.
fn wrong_primitives(
    step: StepAt,
    action: &str,
    at: Span,
    call: &CallMismatch,
    wanted: &[String],
) -> Diagnostic {
    let plan = format!("`{action}` step");
    let n = step.number;
    let (message, label) = match call {
        CallMismatch::Extra(extra) => (
            format!("step {n} calls `{extra}()`, which a {plan} does not call for"),
            "not part of this step",
        ),
        CallMismatch::Twice(again) => (
            format!("step {n} calls `{again}()` more than once"),
            "called again here",
        ),
        CallMismatch::Never(missing) => {
            (format!("step {n} never calls `{missing}()`"), "this code")
        }
    };
    let help = if action == "follow" {
        format!("the code of a {plan} calls `follow(feature)` once, with the plan's feature")
    } else {
        let want = wanted
            .iter()
            .map(|w| format!("`{w}()`"))
            .collect::<Vec<_>>()
            .join(", ");
        format!("the code of a {plan} moves to the right place and calls {want} once")
    };
    Diagnostic::new(Code::WrongPrimitives, at, message)
        .with_label(label)
        .with_secondary(step.span, "the plan step")
        .with_help(help)
}

impl CodeDifference {
    /// The difference in words, for `step` (`here`: the counterexample is
    /// the file's own scene). `StepFinding::CodeDiffers` adds the code's
    /// head, the configuration and the counterexample.
    fn diagnostic(self, step: StepAt, here: bool) -> Diagnostic {
        let n = step.number;
        match self {
            CodeDifference::DeclaredEffect { action, missed } => {
                let (what, help) = match missed {
                    Some(miss) => miss.words(&action),
                    None => ("its state differs from the plan step's".to_string(), None),
                };
                Diagnostic::new(Code::MissingEffect, step.span, format!("step {n}: {what}"))
                    .with_label(format!("the plan's `{action}`"))
                    .with_help(help.unwrap_or_else(|| {
                        format!(
                            "the code of a `{action}` step calls primitives whose declared effects are the action's"
                        )
                    }))
            }
            CodeDifference::WrongObject { grasped, wanted } => {
                let message = match grasped {
                    Some(got) => {
                        format!("step {n}: the code grasps `{got}`, but the plan picks `{wanted}`")
                    }
                    None => format!("step {n}: the code grasps nothing"),
                };
                Diagnostic::new(Code::WrongObject, step.span, message).with_label("the plan step")
            }
            CodeDifference::Placement(placement) => placement.diagnostic(step, here),
        }
    }
}

impl DeclaredMiss {
    /// What differs, in words, and the help when it has its own.
    fn words(self, action: &str) -> (String, Option<String>) {
        let verb = |v: bool| if v { "true" } else { "false" };
        let state = |closed: bool| if closed { "closed" } else { "open" };
        match self {
            DeclaredMiss::Fact {
                predicate,
                args,
                got,
                want,
                was,
                declaring,
            } => {
                let by = if want == was {
                    format!("`{action}` leaves it {}", verb(want))
                } else {
                    format!("`{action}` makes it {}", verb(want))
                };
                let fact = format!("{predicate}({})", args.join(", "));
                let message = format!("after its code `{fact}` is {}, but {by}", verb(got));
                let not = if want { "" } else { "not " };
                let help = if declaring.is_empty() {
                    format!(
                        "no primitive in scope declares `{not}{predicate}(…)`; declare one with that effect (`primitive NAME(…) {{ effect: {not}{predicate}(…) }}`) and call it in this step"
                    )
                } else {
                    format!(
                        "{} {} `{not}{predicate}(…)`: call it in this step",
                        names(declaring.iter().map(String::as_str)),
                        if declaring.len() == 1 {
                            "declares"
                        } else {
                            "declare"
                        },
                    )
                };
                (message, Some(help))
            }
            DeclaredMiss::Closed { object, got, want } => (
                format!(
                    "after its code `{object}` is {}, but `{action}` leaves it {}",
                    state(got),
                    state(want)
                ),
                None,
            ),
            DeclaredMiss::Held { object, held } => (
                format!(
                    "after its code the gripper {} `{object}`, but not after `{action}`",
                    if held { "holds" } else { "does not hold" }
                ),
                None,
            ),
            DeclaredMiss::Misplaced {
                object,
                got,
                dist,
                relation: (relation, reference),
                want,
            } => (
                format!(
                    "after its code `{object}` is at {}, {dist:.3} m from where `{action}` puts it ({relation} `{reference}`, at {})",
                    show_at(got),
                    show_at(want)
                ),
                None,
            ),
            DeclaredMiss::Moves(moved) => (
                format!(
                    "its code changes what `{action}` does not: {}",
                    moved
                        .iter()
                        .map(|m| format!("`{m}` moves"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                None,
            ),
        }
    }
}

impl Placement {
    /// The placement's difference in words (`here`: in the file's own
    /// scene).
    fn diagnostic(self, step: StepAt, here: bool) -> Diagnostic {
        let n = step.number;
        let want = &self.relation;
        let spatial = matches!(self.miss, PlacementMiss::PlanMisses { .. });
        let code = if spatial {
            Code::SpatialConflict
        } else if self.place {
            Code::WrongPlacement
        } else {
            Code::WrongPrimitives
        };
        let message = match &self.miss {
            PlacementMiss::FarFromPlan { object, dist } => format!(
                "step {n}: `{want}` holds, but the code releases `{object}` {dist:.3} m from where the plan puts it"
            ),
            PlacementMiss::NotEstablished => {
                format!("step {n}: the code does not establish `{want}`")
            }
            PlacementMiss::OtherSurface { object, got, want } => format!(
                "step {n}: the code releases `{object}` over the plan's spot, but it lands at z = {got:.3} instead of {want:.3}"
            ),
            PlacementMiss::PlanMisses { object, lands } => format!(
                "step {n}: the plan's own placement does not establish `{want}`: `{object}` lands at {}",
                show_at(*lands)
            ),
            PlacementMiss::Disturbs { object, others } => format!(
                "step {n}: the code places `{object}` where the plan does, but {}",
                if others.is_empty() {
                    "its state differs from the plan step's".to_string()
                } else {
                    others
                        .iter()
                        .map(|o| match o {
                            Disturbance::Moves(q) => format!("`{q}` moves"),
                            Disturbance::Held(q) => format!("`{q}` is held"),
                        })
                        .collect::<Vec<_>>()
                        .join(", ")
                }
            ),
        };
        let landed = self
            .object
            .map(|o| {
                let relations = if o.relations.is_empty() {
                    String::new()
                } else {
                    let each = o
                        .relations
                        .iter()
                        .map(|(r, q)| format!("{r}(`{q}`)"))
                        .collect::<Vec<_>>();
                    format!(": {}", each.join(", "))
                };
                format!("`{}` ends up at {}{relations}", o.name, show_at(o.at))
            })
            .unwrap_or_default();
        let mut d = Diagnostic::new(code, step.span, message).with_label(landed);
        let prefix = if here { "in this scene " } else { "" };
        if spatial {
            // The code is not to blame: no distance to report.
            d.help = Some(format!(
                "{prefix}`place()` releases the object over the relation's target, onto the highest surface there; make room first, or choose another relation or reference"
            ));
        } else if let Some(planned) = self.planned {
            d.help = Some(format!(
                "{prefix}the plan's step puts it at {}, {:.3} m away; the code must release it within {PLACE_TOLERANCE} m of there in x and in y",
                show_at(planned.want),
                planned.dist
            ));
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use grasp_compiler::source::FileId;

    fn step() -> StepAt {
        StepAt {
            span: Span::new(FileId(0), 10, 20),
            number: 3,
        }
    }

    fn config() -> Configuration {
        Configuration(vec![
            ("cup".into(), [0.1, 0.2, 0.05]),
            ("box".into(), [0.3, -0.25, 0.1]),
        ])
    }

    #[test]
    fn a_configuration_is_quoted_in_x_and_y_and_carried_whole() {
        assert_eq!(
            config().words(),
            "`cup` at (0.100, 0.200), `box` at (0.300, -0.250)"
        );
        let d = StepFinding::FragileCode {
            step: step(),
            config: config(),
        }
        .diagnostic();
        assert_eq!(d.code, Code::Fragile);
        assert_eq!(d.counterexample, Some(config().0));
        assert!(!d.in_scene);
    }

    #[test]
    fn a_precondition_failing_here_says_so_instead_of_quoting_the_scene() {
        let finding = |in_scene| StepFinding::Precondition {
            step: step(),
            action: "pick".into(),
            formula: "clear(cup)".into(),
            made_false_by: Some(StepAt {
                span: Span::new(FileId(0), 0, 5),
                number: 2,
            }),
            config: config(),
            in_scene,
        };
        let here = finding(true).diagnostic();
        assert_eq!(
            here.message,
            "step 3: `pick` needs `clear(cup)`, which does not hold"
        );
        assert!(here.in_scene);
        assert_eq!(
            here.help.as_deref(),
            Some("it fails in this scene; reorder the steps, or add the step that makes it true")
        );
        assert_eq!(here.labels[0].message, "step 2 makes `clear(cup)` false");
        let elsewhere = finding(false).diagnostic();
        assert!(!elsewhere.in_scene);
        assert!(elsewhere.help.is_some_and(
            |h| h.ends_with("it fails when `cup` at (0.100, 0.200), `box` at (0.300, -0.250)")
        ));
    }

    #[test]
    fn a_placement_the_plan_itself_misses_is_spatial_not_the_codes_fault() {
        let placement = |miss| Placement {
            place: true,
            relation: "left_of(cup, box)".into(),
            object: Some(Landed {
                name: "cup".into(),
                at: [0.1, 0.2, 0.05],
                relations: vec![("on_top_of".into(), "tray".into())],
            }),
            planned: Some(Planned {
                want: [0.1, 0.25, 0.05],
                got: [0.1, 0.2, 0.05],
                dist: 0.05,
                relation_holds: false,
            }),
            miss,
        };
        let diagnostic = |miss, here| {
            StepFinding::CodeDiffers {
                step: step(),
                code_head: None,
                difference: CodeDifference::Placement(placement(miss)),
                config: config(),
                here,
            }
            .diagnostic()
        };
        let spatial = diagnostic(
            PlacementMiss::PlanMisses {
                object: "cup".into(),
                lands: [0.1, 0.2, 0.05],
            },
            true,
        );
        assert_eq!(spatial.code, Code::SpatialConflict);
        assert!(spatial
            .help
            .is_some_and(|h| h.starts_with("in this scene `place()` releases")));
        assert_eq!(
            spatial.primary_label.as_deref(),
            Some("`cup` ends up at (0.100, 0.200, 0.050): on_top_of(`tray`)")
        );
        let missed = diagnostic(PlacementMiss::NotEstablished, false);
        assert_eq!(missed.code, Code::WrongPlacement);
        assert_eq!(
            missed.help.as_deref(),
            Some("the plan's step puts it at (0.100, 0.250, 0.050), 0.050 m away; the code must release it within 0.01 m of there in x and in y; counterexample: `cup` at (0.100, 0.200), `box` at (0.300, -0.250)")
        );
    }

    #[test]
    fn a_missing_declared_fact_names_the_primitives_that_declare_it() {
        let miss = |declaring: &[&str]| DeclaredMiss::Fact {
            predicate: "open".into(),
            args: vec!["drawer".into()],
            got: false,
            want: true,
            was: false,
            declaring: declaring.iter().map(|d| d.to_string()).collect(),
        };
        let (message, help) = miss(&["pull"]).words("open_drawer");
        assert_eq!(
            message,
            "after its code `open(drawer)` is false, but `open_drawer` makes it true"
        );
        assert_eq!(
            help.as_deref(),
            Some("`pull` declares `open(…)`: call it in this step")
        );
        let (_, help) = miss(&["pull", "yank"]).words("open_drawer");
        assert_eq!(
            help.as_deref(),
            Some("`pull`, `yank` declare `open(…)`: call it in this step")
        );
        let (_, help) = miss(&[]).words("open_drawer");
        assert!(help.is_some_and(|h| h.starts_with("no primitive in scope declares `open(…)`")));
    }

    #[test]
    fn a_target_taken_by_what_cannot_carry_is_an_error() {
        let finding = |cannot_carry: Vec<String>| {
            StepFinding::TargetTaken {
                step: step(),
                placed: "cup".into(),
                occupants: vec![Occupant::Stands {
                    name: "lamp".into(),
                    at: Span::new(FileId(0), 0, 4),
                }],
                cannot_carry,
                why: Vec::new(),
            }
            .diagnostic()
        };
        let stacked = finding(Vec::new());
        assert_eq!(stacked.code, Code::OccupiedTarget);
        assert_eq!(
            stacked.message,
            "step 3: in every configuration `cup` lands on top of `lamp`"
        );
        let conflict = finding(vec!["lamp".into()]);
        assert_eq!(conflict.code, Code::SpatialConflict);
        assert_eq!(conflict.labels[0].message, "`lamp` stands there");
    }
}
