//! The mutation engine: VLM-like wrong versions of a correct task, each
//! labelled with the error type of LongVIL's Table VIII it imitates.
//!
//! - temporal: the plan and its code in a wrong order — two neighbouring
//!   steps swapped, a step dropped, a step done twice;
//! - spatial: the plan and its code agree, but on a wrong relation or a
//!   wrong reference object (what a model that misread the video writes);
//! - plan–code: the plan is right and the code is not — it grasps another
//!   object, places in another direction, or leaves out a primitive;
//! - precondition: the plan asks for something the world does not allow
//!   (stacking on an object that carries nothing, placing into something
//!   that is not a container, placing into a drawer after shutting it).
//!
//! Spatial and some temporal mutants are plans a demonstration would tell
//! apart but that are possible in the scene: a verifier without the
//! demonstration cannot flag them, and the detection table says so.

use crate::gen::{Action, MutationLabel, Rel, Step, Task};
use crate::rng::Rng;

/// An error type of LongVIL's Table VIII (plus precondition errors).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum ErrorType {
    /// Two neighbouring steps swapped.
    TemporalSwap,
    /// A step left out.
    TemporalDrop,
    /// A step done twice in a row.
    TemporalDuplicate,
    /// A placement beside its reference, plan and code, in another of the
    /// four directions.
    SpatialRelation,
    /// A placement, plan and code, relative to another object.
    SpatialReference,
    /// The code of a pick grasps another graspable object than the plan's.
    PlanCodeObject,
    /// The code of a place goes another way than the plan says: the
    /// opposite direction, or beside the reference for `top` and `into`.
    PlanCodeDirection,
    /// A step's code without its `moveto` or its gripper command.
    PlanCodeMissing,
    /// A plan the world does not allow: a drawer shut before a placement into
    /// it, a stack on an object that carries nothing, or a placement into
    /// something that is not a container.
    Precondition,
}

impl ErrorType {
    /// Every error type, in the order [`crate::build`] makes the mutants.
    pub const ALL: [ErrorType; 9] = [
        ErrorType::TemporalSwap,
        ErrorType::TemporalDrop,
        ErrorType::TemporalDuplicate,
        ErrorType::SpatialRelation,
        ErrorType::SpatialReference,
        ErrorType::PlanCodeObject,
        ErrorType::PlanCodeDirection,
        ErrorType::PlanCodeMissing,
        ErrorType::Precondition,
    ];

    /// The label written into a mutant (`temporal.swap`, ...).
    pub fn id(self) -> &'static str {
        match self {
            ErrorType::TemporalSwap => "temporal.swap",
            ErrorType::TemporalDrop => "temporal.drop",
            ErrorType::TemporalDuplicate => "temporal.duplicate",
            ErrorType::SpatialRelation => "spatial.relation",
            ErrorType::SpatialReference => "spatial.reference",
            ErrorType::PlanCodeObject => "plan_code.object",
            ErrorType::PlanCodeDirection => "plan_code.direction",
            ErrorType::PlanCodeMissing => "plan_code.missing_primitive",
            ErrorType::Precondition => "precondition",
        }
    }
}

fn name(task: &Task, i: usize) -> String {
    task.objects
        .get(i)
        .map_or_else(|| "?".to_string(), |o| format!("`{}`", o.name))
}

fn place_steps(task: &Task, filter: impl Fn(Rel) -> bool) -> Vec<usize> {
    task.steps
        .iter()
        .enumerate()
        .filter(|(_, s)| matches!(s.action, Action::Place { rel, .. } if filter(rel)))
        .map(|(i, _)| i)
        .collect()
}

/// The indices of the objects for which `keep(index, object)` holds.
fn objects_where(task: &Task, keep: impl Fn(usize, &crate::gen::Obj) -> bool) -> Vec<usize> {
    task.objects
        .iter()
        .enumerate()
        .filter(|(i, o)| keep(*i, o))
        .map(|(i, _)| i)
        .collect()
}

fn set_action(task: &mut Task, i: usize, action: Action) {
    let code = task.code_for(&action);
    if let Some(s) = task.steps.get_mut(i) {
        *s = Step { action, code };
    }
}

/// A mutant of `task` of error type `t`, or `None` when the task has no
/// step the mutation applies to.
pub fn mutate(task: &Task, t: ErrorType, rng: &mut Rng) -> Option<(Task, MutationLabel)> {
    let m = task.clone();
    let (m, step, description) = match t {
        ErrorType::TemporalSwap => swap(m, rng)?,
        ErrorType::TemporalDrop => drop_step(task, m, rng)?,
        ErrorType::TemporalDuplicate => duplicate(task, m, rng)?,
        ErrorType::SpatialRelation => spatial_relation(task, m, rng)?,
        ErrorType::SpatialReference => spatial_reference(task, m, rng)?,
        ErrorType::PlanCodeObject => code_object(task, m, rng)?,
        ErrorType::PlanCodeDirection => code_direction(m, rng)?,
        ErrorType::PlanCodeMissing => code_missing(m, rng)?,
        ErrorType::Precondition => return precondition(task, m, rng),
    };
    Some(labelled(t, (m, step, description)))
}

/// One of the placement steps `steps` of `m`, drawn by `rng`: its index,
/// the placed object, the relation and the reference.
fn pick_place(m: &Task, steps: &[usize], rng: &mut Rng) -> Option<(usize, usize, Rel, usize)> {
    let i = *rng.pick(steps)?;
    match m.steps.get(i)?.action {
        Action::Place {
            obj,
            rel,
            reference,
        } => Some((i, obj, rel, reference)),
        _ => None,
    }
}

/// A mutant, the index of the step it touches, and what changed in words.
type Mutated = (Task, usize, String);

/// The mutant with its label.
fn labelled(t: ErrorType, (m, step, description): Mutated) -> (Task, MutationLabel) {
    (
        m,
        MutationLabel {
            kind: t.id().to_string(),
            step: step + 1,
            description,
        },
    )
}

/// Two neighbouring steps swapped.
fn swap(mut m: Task, rng: &mut Rng) -> Option<Mutated> {
    let n = m.steps.len();
    if n < 2 {
        return None;
    }
    let i = rng.below(n - 1);
    m.steps.swap(i, i + 1);
    Some((m, i, format!("steps {} and {} swapped", i + 1, i + 2)))
}

/// A step left out.
fn drop_step(task: &Task, mut m: Task, rng: &mut Rng) -> Option<Mutated> {
    let n = m.steps.len();
    if n < 2 {
        return None;
    }
    let i = rng.below(n);
    let s = m.steps.remove(i);
    let what = task.action_text(&s.action);
    Some((m, i, format!("step {} `{what}` left out", i + 1)))
}

/// A step done twice.
fn duplicate(task: &Task, mut m: Task, rng: &mut Rng) -> Option<Mutated> {
    let i = rng.below(m.steps.len());
    let s = m.steps.get(i)?.clone();
    let what = task.action_text(&s.action);
    m.steps.insert(i + 1, s);
    Some((m, i, format!("step {} `{what}` done twice", i + 1)))
}

/// A planar placement, plan and code, in another planar direction.
fn spatial_relation(task: &Task, mut m: Task, rng: &mut Rng) -> Option<Mutated> {
    let steps = place_steps(&m, |r| Rel::PLANAR.contains(&r));
    let (i, obj, rel, reference) = pick_place(&m, &steps, rng)?;
    let others: Vec<Rel> = Rel::PLANAR.into_iter().filter(|r| *r != rel).collect();
    let new = *rng.pick(&others)?;
    set_action(
        &mut m,
        i,
        Action::Place {
            obj,
            rel: new,
            reference,
        },
    );
    let description = format!(
        "plan and code place {} {} instead of {}",
        name(task, obj),
        new.as_str(),
        rel.as_str()
    );
    Some((m, i, description))
}

/// A placement, plan and code, relative to another object that can take
/// the relation.
fn spatial_reference(task: &Task, mut m: Task, rng: &mut Rng) -> Option<Mutated> {
    let steps = place_steps(&m, |_| true);
    let (i, obj, rel, reference) = pick_place(&m, &steps, rng)?;
    let others = objects_where(&m, |o, x| {
        o != obj
            && o != reference
            && match rel {
                Rel::Into => x.geo.container,
                Rel::Top => x.geo.stackable && !x.geo.container,
                _ => true,
            }
    });
    let new = *rng.pick(&others)?;
    set_action(
        &mut m,
        i,
        Action::Place {
            obj,
            rel,
            reference: new,
        },
    );
    let description = format!(
        "plan and code place {} relative to {} instead of {}",
        name(task, obj),
        name(task, new),
        name(task, reference)
    );
    Some((m, i, description))
}

/// The code of a pick grasps another graspable object than the plan's.
fn code_object(task: &Task, mut m: Task, rng: &mut Rng) -> Option<Mutated> {
    let picks: Vec<usize> = m
        .steps
        .iter()
        .enumerate()
        .filter(|(_, s)| matches!(s.action, Action::Pick(_)))
        .map(|(i, _)| i)
        .collect();
    let i = *rng.pick(&picks)?;
    let Action::Pick(o) = m.steps.get(i)?.action.clone() else {
        return None;
    };
    let others = objects_where(&m, |x, xo| x != o && xo.geo.graspable);
    let other = *rng.pick(&others)?;
    let code = m.code_for(&Action::Pick(other));
    m.steps.get_mut(i)?.code = code;
    let description = format!(
        "the code of step {} grasps {} where the plan picks {}",
        i + 1,
        name(task, other),
        name(task, o)
    );
    Some((m, i, description))
}

/// The code of a placement goes in a direction the plan does not say.
fn code_direction(mut m: Task, rng: &mut Rng) -> Option<Mutated> {
    let steps = place_steps(&m, |_| true);
    let (i, obj, rel, reference) = pick_place(&m, &steps, rng)?;
    // The confusions a model makes: the mirror image of a planar
    // direction; beside the reference for on or in it. ("on" for
    // "in" is no error: `place()` drops at the end-effector's (x, y),
    // so both land inside the container.)
    let wrong = match rel {
        Rel::Into | Rel::Top => *rng.pick(&Rel::PLANAR)?,
        planar => planar.opposite(),
    };
    let code = m.code_for(&Action::Place {
        obj,
        rel: wrong,
        reference,
    });
    m.steps.get_mut(i)?.code = code;
    let description = format!(
        "the code of step {} places {} where the plan says {}",
        i + 1,
        wrong.as_str(),
        rel.as_str()
    );
    Some((m, i, description))
}

/// A line missing from a step's code: the motion or the gripper command.
fn code_missing(mut m: Task, rng: &mut Rng) -> Option<Mutated> {
    let i = rng.below(m.steps.len());
    let step = m.steps.get_mut(i)?;
    // Leave out the motion or the gripper command (the `getpos`
    // line alone would leave an unused variable, a different error).
    let line = if rng.chance(0.5) { 1 } else { 2 };
    if line >= step.code.len() {
        return None;
    }
    let removed = step.code.remove(line);
    Some((
        m,
        i,
        format!("`{removed}` missing from the code of step {}", i + 1),
    ))
}

/// A precondition error: the first that applies of a shuffled list of
/// three kinds.
fn precondition(task: &Task, m: Task, rng: &mut Rng) -> Option<(Task, MutationLabel)> {
    let mut kinds = [0u8, 1, 2];
    rng.shuffle(&mut kinds);
    for k in kinds {
        let found = match k {
            0 => shut_early(task, &m),
            1 => stack_on_fragile(task, &m, rng),
            _ => into_solid(task, &m, rng),
        };
        if let Some(mutated) = found {
            return Some(labelled(ErrorType::Precondition, mutated));
        }
    }
    None
}

/// Shut the drawer before the last placement into it.
fn shut_early(task: &Task, m: &Task) -> Option<Mutated> {
    let close = m
        .steps
        .iter()
        .position(|s| matches!(s.action, Action::Close(_)))?;
    let Some(Action::Close(d)) = m.steps.get(close).map(|s| s.action.clone()) else {
        return None;
    };
    let last_into = m.steps.iter().rposition(
        |s| matches!(s.action, Action::Place { rel: Rel::Into, reference, .. } if reference == d),
    )?;
    let mut m = m.clone();
    let s = m.steps.remove(close);
    m.steps.insert(last_into, s);
    let description = format!(
        "{} shut before step {} places into it",
        name(task, d),
        last_into + 2
    );
    Some((m, last_into, description))
}

/// Stack on an object that carries nothing.
fn stack_on_fragile(task: &Task, m: &Task, rng: &mut Rng) -> Option<Mutated> {
    let unfit = |x: &crate::gen::Obj| !x.geo.stackable && !x.geo.container;
    retarget(task, m, rng, Rel::Top, unfit, |i, obj, r| {
        format!("step {i} stacks {obj} on {r}, which carries nothing")
    })
}

/// Place into an object that is not a container.
fn into_solid(task: &Task, m: &Task, rng: &mut Rng) -> Option<Mutated> {
    let unfit = |x: &crate::gen::Obj| !x.geo.container;
    retarget(task, m, rng, Rel::Into, unfit, |i, obj, r| {
        format!("step {i} places {obj} into {r}, which is not a container")
    })
}

/// A placement step, drawn by `rng`, made to place its object `rel` an
/// object (drawn too) that cannot take it (`unfit`); `describe` words it
/// from the step's number and the two objects' names.
fn retarget(
    task: &Task,
    m: &Task,
    rng: &mut Rng,
    rel: Rel,
    unfit: impl Fn(&crate::gen::Obj) -> bool,
    describe: impl Fn(usize, &str, &str) -> String,
) -> Option<Mutated> {
    let steps = place_steps(m, |_| true);
    let (i, obj, _, _) = pick_place(m, &steps, rng)?;
    let others = objects_where(m, |o, x| o != obj && unfit(x));
    let &r = rng.pick(&others)?;
    let mut m = m.clone();
    set_action(
        &mut m,
        i,
        Action::Place {
            obj,
            rel,
            reference: r,
        },
    );
    let description = describe(i + 1, &name(task, obj), &name(task, r));
    Some((m, i, description))
}
