//! The concrete world state and the object geometry the executor reads.

use super::error::ExecError;
use super::findings::ExecFault;
use grasp_compiler::ir::{Object, ObjectId, Program};
use std::collections::BTreeSet;

/// The state of one scene object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectState {
    /// Centre of the bounding box, in metres, in the robot's frame.
    pub position: [f64; 3],
    /// The openable object is shut (always false for other objects).
    pub closed: bool,
    /// The gripper holds the object.
    pub held: bool,
}

/// A concrete world: one [`ObjectState`] per object of the program, in the
/// order of `Program::objects`, the end-effector and the gripper.
///
/// INVARIANT: `objects.len() == program.objects.len()`; `holding == Some(o)`
/// exactly when `objects[o].held` (and then at most one object is held).
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// The state of each object, indexed by its `ObjectId`.
    pub objects: Vec<ObjectState>,
    /// Where the end-effector is; `None` until the first `moveto`.
    pub ee: Option<[f64; 3]>,
    /// The object in the gripper, if any.
    pub holding: Option<ObjectId>,
    /// The true facts of state predicates (declared without a definition,
    /// other than `holding` and `closed`): the predicate and its objects.
    pub facts: BTreeSet<(String, Vec<ObjectId>)>,
}

impl World {
    /// The world as the scene declares it: every object at its `at`, the
    /// declared open/closed state, nothing held, the end-effector unset.
    ///
    /// Every object needs a position: an object without `at` is an error
    /// naming it, at the object's span (step 0).
    pub fn initial(program: &Program) -> Result<World, ExecError> {
        let mut objects = Vec::with_capacity(program.objects.len());
        for o in &program.objects {
            let Some(at) = o.at else {
                return Err(ExecError {
                    step: 0,
                    span: o.span,
                    fault: ExecFault::MissingPosition {
                        object: o.name.clone(),
                    },
                });
            };
            objects.push(ObjectState {
                position: at,
                closed: o.closed,
                held: false,
            });
        }
        Ok(World {
            objects,
            ee: None,
            holding: None,
            facts: initial_facts(program),
        })
    }

    /// Whether the state predicate's fact holds.
    pub fn fact(&self, predicate: &str, args: &[ObjectId]) -> bool {
        self.facts
            .iter()
            .any(|(p, a)| p == predicate && a.as_slice() == args)
    }

    /// The state of object `o`, if it exists.
    pub fn object(&self, o: ObjectId) -> Option<&ObjectState> {
        self.objects.get(o.0)
    }

    pub(crate) fn object_mut(&mut self, o: ObjectId) -> Option<&mut ObjectState> {
        self.objects.get_mut(o.0)
    }

    /// Whether `o` is held (false for an id outside the world).
    pub fn is_held(&self, o: ObjectId) -> bool {
        self.object(o).is_some_and(|s| s.held)
    }

    /// Whether `o` is closed (false for an id outside the world).
    pub fn is_closed(&self, o: ObjectId) -> bool {
        self.object(o).is_some_and(|s| s.closed)
    }
}

/// The facts the scene names on its objects (`tap: faucet { is_off }`).
pub fn initial_facts(program: &Program) -> BTreeSet<(String, Vec<ObjectId>)> {
    program
        .objects
        .iter()
        .enumerate()
        .flat_map(|(i, o)| o.state.iter().map(move |p| (p.clone(), vec![ObjectId(i)])))
        .collect()
}

/// An object's static shape and its current position, read together.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Body<'p> {
    pub id: ObjectId,
    pub decl: &'p Object,
    pub state: ObjectState,
}

impl<'p> Body<'p> {
    pub fn get(program: &'p Program, world: &World, id: ObjectId) -> Option<Body<'p>> {
        Some(Body {
            id,
            decl: program.objects.get(id.0)?,
            state: *world.object(id)?,
        })
    }

    pub fn x(&self) -> f64 {
        self.state.position[0]
    }
    pub fn y(&self) -> f64 {
        self.state.position[1]
    }
    pub fn z(&self) -> f64 {
        self.state.position[2]
    }
    pub fn size(&self) -> [f64; 3] {
        self.decl.size
    }
    /// The interior, or the size when the object declares none.
    pub fn interior(&self) -> [f64; 3] {
        self.decl.interior.unwrap_or(self.decl.size)
    }
    pub fn top(&self) -> f64 {
        self.z() + self.decl.size[2] / 2.0
    }
    pub fn bottom(&self) -> f64 {
        self.z() - self.decl.size[2] / 2.0
    }
    pub fn has(&self, flag: &str) -> bool {
        self.decl.flags.contains(flag)
    }
    pub fn name(&self) -> &'p str {
        &self.decl.name
    }
    /// The footprint (x, y extent) contains the point.
    pub fn footprint_contains(&self, x: f64, y: f64) -> bool {
        let [sx, sy, _] = self.size();
        (x - self.x()).abs() <= sx / 2.0 && (y - self.y()).abs() <= sy / 2.0
    }
}

/// Every object of the program with its state, in index order.
pub(crate) fn bodies<'p, 'w>(
    program: &'p Program,
    world: &'w World,
) -> impl Iterator<Item = Body<'p>> + 'w
where
    'p: 'w,
{
    program
        .objects
        .iter()
        .zip(&world.objects)
        .enumerate()
        .map(|(i, (decl, state))| Body {
            id: ObjectId(i),
            decl,
            state: *state,
        })
}
