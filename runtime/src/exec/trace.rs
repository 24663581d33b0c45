//! What a run did: one [`StepTrace`] per code step, one [`OpTrace`] per
//! operation, in words on demand ([`OpTrace::describe`]).

use super::state::World;
use grasp_compiler::ir::{FeatureId, ObjectId, Program, Reg};
use grasp_compiler::source::Span;
use std::fmt::Write as _;

/// Where a placed object came to rest.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Support {
    /// On the table top (z = 0).
    Table,
    /// On the top face of this object.
    On(ObjectId),
    /// On the floor of this container.
    Into(ObjectId),
}

impl Support {
    /// The object the placement landed on or in, if any.
    pub fn object(self) -> Option<ObjectId> {
        match self {
            Support::Table => None,
            Support::On(o) | Support::Into(o) => Some(o),
        }
    }
}

/// What one operation did.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// `dst = getpos(object)` or `dst = getpos(object, relation)`.
    Getpos {
        /// The register the position is written to.
        dst: Reg,
        /// The object whose position is read.
        object: ObjectId,
        /// The relation whose `target` is computed; `None` for the object's own position.
        relation: Option<String>,
        /// The position in metres: the relation's target, else the centre of the object's top
        /// face.
        pos: [f64; 3],
    },
    /// The end-effector moved to `pos`, carrying `carrying`.
    Moveto {
        /// Where the end-effector went, in metres.
        pos: [f64; 3],
        /// The object in the gripper, if any.
        carrying: Option<ObjectId>,
    },
    /// `pick()` grasped `object`, the topmost object under the end-effector.
    Pick {
        /// The object grasped.
        object: ObjectId,
    },
    /// `object` came to rest at `position` (its centre) on `support`.
    Place {
        /// The object released.
        object: ObjectId,
        /// What it came to rest on or in.
        support: Support,
        /// Its centre where it came to rest, in metres.
        position: [f64; 3],
    },
    /// `open()` opened `object`, the openable object under the end-effector.
    Open {
        /// The object opened.
        object: ObjectId,
    },
    /// `close()` closed `object`, the openable object under the end-effector.
    Close {
        /// The object closed.
        object: ObjectId,
    },
    /// The camera end-effector moved along `feature` through `waypoints`
    /// (at the follow height, 2 cm apart along each segment, the
    /// feature's corners included) and stopped at the last.
    Follow {
        /// The scene feature followed.
        feature: FeatureId,
        /// The end-effector's waypoints in order, in metres.
        waypoints: Vec<[f64; 3]>,
    },
    /// A primitive that declares no `pre:` and no `effect:` (`wipe()`):
    /// by its declaration, no state change.
    Other {
        /// The primitive's name.
        primitive: String,
    },
    /// A primitive with declared semantics (`turn_on(tap)`): its
    /// preconditions held and its effects applied. `call` is the call with
    /// its arguments, `facts` the facts it set, in order (`not
    /// is_off(tap)`, `is_on(tap)`), `moved` the objects its placements put
    /// somewhere.
    Declared {
        /// The call with its arguments by name (`turn_on(tap)`).
        call: String,
        /// The facts its effects set or cleared, in words, in order.
        facts: Vec<String>,
        /// The objects its placements put somewhere.
        moved: Vec<Moved>,
    },
}

/// An object a declared placement put somewhere: `object` in `relation`
/// to `reference`, its centre now at `position`.
#[derive(Debug, Clone, PartialEq)]
pub struct Moved {
    /// The object moved.
    pub object: ObjectId,
    /// The relation it is put in, by name.
    pub relation: String,
    /// The object it is put in that relation to.
    pub reference: ObjectId,
    /// Its centre after the placement, in metres.
    pub position: [f64; 3],
}

/// One operation of a code step and what it did.
#[derive(Debug, Clone, PartialEq)]
pub struct OpTrace {
    /// The span of the operation in the source.
    pub span: Span,
    /// What the operation did.
    pub event: Event,
}

fn p3(p: [f64; 3]) -> String {
    format!("({:.4}, {:.4}, {:.4})", p[0], p[1], p[2])
}

impl OpTrace {
    /// The operation in words: "moveto (0.4000, 0.0000, 0.0600)",
    /// "pick grasps `green cuboid`", "place puts `red cylinder` on `blue
    /// hexagonalprism` at (…)".
    pub fn describe(&self, program: &Program) -> String {
        let name = |o: ObjectId| program.object_name(o);
        match &self.event {
            Event::Getpos {
                dst: _,
                object,
                relation,
                pos,
            } => match relation {
                Some(r) => format!("getpos `{}` `{r}` = {}", name(*object), p3(*pos)),
                None => format!("getpos `{}` = {}", name(*object), p3(*pos)),
            },
            Event::Moveto { pos, carrying } => match carrying {
                Some(o) => format!("moveto {} carrying `{}`", p3(*pos), name(*o)),
                None => format!("moveto {}", p3(*pos)),
            },
            Event::Pick { object } => format!("pick grasps `{}`", name(*object)),
            Event::Place {
                object,
                support,
                position,
            } => {
                let on = match support {
                    Support::Table => "on the table".to_string(),
                    Support::On(o) => format!("on `{}`", name(*o)),
                    Support::Into(o) => format!("into `{}`", name(*o)),
                };
                format!("place puts `{}` {on} at {}", name(*object), p3(*position))
            }
            Event::Open { object } => format!("open opens `{}`", name(*object)),
            Event::Close { object } => format!("close closes `{}`", name(*object)),
            Event::Follow { feature, waypoints } => format!(
                "follow `{}` through {} waypoints to {}",
                program.feature_name(*feature),
                waypoints.len(),
                waypoints.last().map_or_else(|| "?".to_string(), |p| p3(*p))
            ),
            Event::Other { primitive } => {
                format!("{primitive}() declares no effect: nothing changes")
            }
            Event::Declared { call, facts, moved } => {
                let changes: Vec<String> = facts
                    .iter()
                    .cloned()
                    .chain(moved.iter().map(|m| {
                        format!(
                            "`{}` {} `{}` at {}",
                            name(m.object),
                            m.relation,
                            name(m.reference),
                            p3(m.position)
                        )
                    }))
                    .collect();
                if changes.is_empty() {
                    format!("{call}: its effects change nothing here")
                } else {
                    format!("{call} makes {}", changes.join(", "))
                }
            }
        }
    }

    /// The short form of a state-changing operation, for a step's headline
    /// ("pick `green cuboid`"); `None` for `getpos` and `moveto`.
    pub fn headline(&self, program: &Program) -> Option<String> {
        let name = |o: ObjectId| program.object_name(o);
        Some(match &self.event {
            Event::Getpos { .. } | Event::Moveto { .. } => return None,
            Event::Pick { object } => format!("pick `{}`", name(*object)),
            Event::Place {
                object, support, ..
            } => match support {
                Support::Table => format!("place `{}` on the table", name(*object)),
                Support::On(o) => format!("place `{}` on `{}`", name(*object), name(*o)),
                Support::Into(o) => format!("place `{}` into `{}`", name(*object), name(*o)),
            },
            Event::Open { object } => format!("open `{}`", name(*object)),
            Event::Close { object } => format!("close `{}`", name(*object)),
            Event::Follow { feature, .. } => {
                format!("follow `{}`", program.feature_name(*feature))
            }
            Event::Other { primitive } => format!("{primitive}()"),
            Event::Declared { call, .. } => call.clone(),
        })
    }
}

/// One code step: its operations and the world after it.
#[derive(Debug, Clone, PartialEq)]
pub struct StepTrace {
    /// The code step's number.
    pub number: u32,
    /// The span of the code step in the source.
    pub span: Span,
    /// The step's operations that ran, in order.
    pub ops: Vec<OpTrace>,
    /// The world after the step (for a failing step, at the error).
    pub world_after: World,
}

impl StepTrace {
    /// "pick `green cuboid`", "place `x` on `y`", joined with ", then "; or
    /// "move" / "nothing" for a step without a state-changing operation.
    pub fn headline(&self, program: &Program) -> String {
        let mut out = String::new();
        for h in self.ops.iter().filter_map(|o| o.headline(program)) {
            if !out.is_empty() {
                out.push_str(", then ");
            }
            out.push_str(&h);
        }
        if out.is_empty() {
            let moves = self
                .ops
                .iter()
                .any(|o| matches!(o.event, Event::Moveto { .. }));
            out.push_str(if moves { "move" } else { "nothing" });
        }
        out
    }
}

/// A placement: the code step, the object placed and where it landed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// The code step of the `place()`.
    pub step: u32,
    /// The object placed.
    pub object: ObjectId,
    /// What it came to rest on or in.
    pub support: Support,
    /// Its centre where it came to rest, in metres.
    pub position: [f64; 3],
}

/// A complete run.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// The code steps that completed, in order.
    pub steps: Vec<StepTrace>,
    /// The world at the end of the run (for a failed run, when the error happened).
    pub final_world: World,
}

impl Trace {
    /// Every `place()` of the run, in order, with what it landed on.
    pub fn placements(&self) -> impl Iterator<Item = Placement> + '_ {
        self.steps.iter().flat_map(|s| {
            s.ops.iter().filter_map(move |o| match o.event {
                Event::Place {
                    object,
                    support,
                    position,
                } => Some(Placement {
                    step: s.number,
                    object,
                    support,
                    position,
                }),
                _ => None,
            })
        })
    }

    /// The step trace of code step `number`.
    pub fn step(&self, number: u32) -> Option<&StepTrace> {
        self.steps.iter().find(|s| s.number == number)
    }
}

pub(crate) fn render_step(out: &mut String, program: &Program, step: &StepTrace) {
    let _ = writeln!(out, "step {}: {}", step.number, step.headline(program));
    for op in &step.ops {
        let _ = writeln!(out, "    {}", op.describe(program));
    }
}
