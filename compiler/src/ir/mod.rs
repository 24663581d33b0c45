//! The core IR: what a checked program means, with every name resolved.
//!
//! Objects are indices; code is a flat list of primitive operations per step
//! with the `getpos` results in numbered registers (numbered in order of
//! definition, so `let p = getpos(a); moveto(p)` and `moveto(getpos(a))`
//! lower to the same IR — the "semantic" exact match compares this).
//!
//! INVARIANT: every `ObjectId` indexes `Program::objects`, every
//! `FeatureId` indexes `Program::features` (each with two or more points), every `Reg` is
//! defined by an earlier `Op::Getpos` of the same program, every relation
//! name is a canonical key of `Program::env.relations`.

pub mod arm;
pub mod effects;
pub mod facts;

use crate::resolve::Env;
use crate::source::Span;
use std::collections::BTreeSet;

/// A scene object: an index into `Program::objects`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ObjectId(pub usize);

/// A feature of the scene: an index into `Program::features`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct FeatureId(pub usize);

/// A polyline on the table (`feature "red cord" { path: [...] }`): not an
/// object — it has no extent, is never picked and stands in no relation.
/// The first point is its start marker, the last its end marker.
#[derive(Debug, Clone, PartialEq)]
pub struct Feature {
    /// The name as the source writes it.
    pub name: String,
    /// The identity used for lookups (as for objects).
    pub key: String,
    /// The colour the scene gives it (`color: red`), if any.
    pub color: Option<String>,
    /// At least two points.
    pub path: Vec<[f64; 3]>,
    /// The feature's name in the source.
    pub span: Span,
    /// One span per point of `path`.
    pub point_spans: Vec<Span>,
}

/// A register holding a position computed by `getpos`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Reg(pub usize);

/// An object of the scene, with the attributes its kind chain supplies filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// The name as the source writes it (`blue hexagonalprism`).
    pub name: String,
    /// The identity used for lookups (`blue_hexagonalprism`).
    pub key: String,
    /// The kind the scene declares it with (`block` in `cube: block`).
    pub kind: String,
    /// The kind and its ancestors, nearest first.
    pub kinds: Vec<String>,
    /// The extents of its bounding box (x, y, z), metres: its own `size`, else the
    /// nearest kind's, else 0.05 in each axis.
    pub size: [f64; 3],
    /// The extents of a container's inside (x, y, z), metres, from the object or
    /// its kind chain.
    pub interior: Option<[f64; 3]>,
    /// The mass in kg: its own, else the nearest kind's, else 0.1.
    pub mass: f64,
    /// Flags of the kind chain and the object (`stackable`, `container`, ...).
    pub flags: BTreeSet<String>,
    /// The colour the scene gives it (`color: blue`), if any.
    pub color: Option<String>,
    /// Centre of the bounding box, when the scene gives it.
    pub at: Option<[f64; 3]>,
    /// Initial state of an openable object.
    pub closed: bool,
    /// The unary state predicates (declared without a definition) true of
    /// the object at the start: the scene names them (`tap: faucet { is_off }`).
    pub state: BTreeSet<String>,
    /// The object's name in the scene.
    pub span: Span,
}

/// An argument of a plan step.
#[derive(Debug, Clone, PartialEq)]
pub enum Arg {
    /// A scene object.
    Object(ObjectId),
    /// A relation, by its canonical name (an alias is resolved).
    Relation(String),
    /// A polyline feature of the scene.
    Feature(FeatureId),
}

/// One step of the plan: an action with its arguments
/// (`2: place "green cuboid" front "blue hexagonalprism"`).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanStep {
    /// The number the step is written with.
    pub number: u32,
    /// The name of the plan action it performs.
    pub action: String,
    /// The arguments, one per parameter of the action, in order.
    pub args: Vec<Arg>,
    /// The whole step in the source.
    pub span: Span,
}

impl PlanStep {
    /// The object argument at `i`, if that argument is an object.
    pub fn object(&self, i: usize) -> Option<ObjectId> {
        match self.args.get(i) {
            Some(Arg::Object(o)) => Some(*o),
            _ => None,
        }
    }

    /// The feature argument at `i`, if that argument is a feature.
    pub fn feature(&self, i: usize) -> Option<FeatureId> {
        match self.args.get(i) {
            Some(Arg::Feature(f)) => Some(*f),
            _ => None,
        }
    }

    /// The first relation argument, if the step has one.
    pub fn relation(&self) -> Option<&str> {
        self.args.iter().find_map(|a| match a {
            Arg::Relation(r) => Some(r.as_str()),
            Arg::Object(_) | Arg::Feature(_) => None,
        })
    }
}

/// One primitive operation. Spans point at the call in the source.
#[derive(Debug, Clone, PartialEq)]
pub enum Op {
    /// `dst = getpos(object)` or `dst = getpos(object, relation)`.
    Getpos {
        /// The register the position is written to.
        dst: Reg,
        /// The object whose position, or whose relation's target, is taken.
        object: ObjectId,
        /// The relation, by its canonical name, whose target from `object` is taken;
        /// `None` for the object's own position.
        relation: Option<String>,
        /// The call in the source.
        span: Span,
    },
    /// `moveto(p)`: move the tool to the position held in `pos`.
    Moveto {
        /// The register holding the target position.
        pos: Reg,
        /// The call in the source.
        span: Span,
    },
    /// A primitive without a position result: `pick`, `place`, `open`,
    /// `close`, `follow(feature)`, or one the user declared.
    Call {
        /// The primitive's name.
        primitive: String,
        /// The arguments, in order.
        args: Vec<CallArg>,
        /// The call in the source.
        span: Span,
    },
}

/// An argument of an `Op::Call`.
#[derive(Debug, Clone, PartialEq)]
pub enum CallArg {
    /// A scene object.
    Object(ObjectId),
    /// A relation, by its canonical name.
    Relation(String),
    /// A position held in a register.
    Pos(Reg),
    /// A polyline feature of the scene.
    Feature(FeatureId),
    /// A number: a literal, or 0 for the opaque result of a user primitive.
    Number(f64),
}

impl Op {
    /// Where the operation's call is in the source.
    pub fn span(&self) -> Span {
        match self {
            Op::Getpos { span, .. } | Op::Moveto { span, .. } | Op::Call { span, .. } => *span,
        }
    }
}

/// One step of the code: the operations that implement the plan step with its
/// number.
#[derive(Debug, Clone, PartialEq)]
pub struct CodeStep {
    /// The number of `step N`.
    pub number: u32,
    /// The primitive operations, in the order they run.
    pub ops: Vec<Op>,
    /// The whole step in the source.
    pub span: Span,
    /// `step N` in grasp source, the first statement of imported code.
    pub head: Span,
}

/// A fact of a demonstration timestep: `is_open(drawer)` or
/// `not is_open(drawer)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Fact {
    /// Whether the fact is written with `not`.
    pub negated: bool,
    /// The predicate's name as written.
    pub predicate: String,
    /// Entity names (demo entities need not be scene objects).
    pub args: Vec<String>,
    /// The fact in the source.
    pub span: Span,
}

/// One timestep of a demonstration: the facts before, the action, the facts
/// after.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoStep {
    /// The number the timestep is written with.
    pub number: u32,
    /// The facts that hold before the action.
    pub start: Vec<Fact>,
    /// The action, written as a fact (`pick_up(spoon)`), if the timestep has one.
    pub action: Option<Fact>,
    /// The facts that hold after the action.
    pub end: Vec<Fact>,
    /// The whole timestep in the source.
    pub span: Span,
}

/// A demonstration (Video2Demo): numbered timesteps of facts and actions.
#[derive(Debug, Clone, PartialEq)]
pub struct Demo {
    /// The demonstration's name, if it has one.
    pub name: Option<String>,
    /// The timesteps, in source order.
    pub steps: Vec<DemoStep>,
    /// The whole demonstration in the source.
    pub span: Span,
}

/// A checked program.
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    /// The name of the scene, else of the plan, if either has one.
    pub name: Option<String>,
    /// The scene's objects; an `ObjectId` indexes them.
    pub objects: Vec<Object>,
    /// Polyline features of the scene (`follow(f)` moves along one).
    pub features: Vec<Feature>,
    /// The lower and upper corners (x, y, z) of the scene's `workspace`, metres.
    pub workspace: Option<([f64; 3], [f64; 3])>,
    /// The plan's steps that checked, in source order.
    pub plan: Vec<PlanStep>,
    /// The code's steps, in source order.
    pub code: Vec<CodeStep>,
    /// The demonstrations, in source order.
    pub demos: Vec<Demo>,
    /// Predicates used in demos outside the declared vocabulary, with the
    /// arity inferred from their first use.
    pub open_predicates: Vec<(String, usize)>,
    /// The declarations in scope (stdlib modules and the user's own).
    pub env: Env,
}

impl Program {
    /// The object with `id`, if there is one.
    pub fn object(&self, id: ObjectId) -> Option<&Object> {
        self.objects.get(id.0)
    }

    /// The name of the object with `id` as written, or `?` if there is none.
    pub fn object_name(&self, id: ObjectId) -> &str {
        self.object(id).map(|o| o.name.as_str()).unwrap_or("?")
    }

    /// The feature with `id`, if there is one.
    pub fn feature(&self, id: FeatureId) -> Option<&Feature> {
        self.features.get(id.0)
    }

    /// The name of the feature with `id` as written, or `?` if there is none.
    pub fn feature_name(&self, id: FeatureId) -> &str {
        self.feature(id).map(|f| f.name.as_str()).unwrap_or("?")
    }

    /// The object named `key`, names compared by their `name_key` (case, spaces, quotes).
    pub fn find_object(&self, key: &str) -> Option<ObjectId> {
        let key = crate::syntax::ast::name_key(key);
        self.objects.iter().position(|o| o.key == key).map(ObjectId)
    }
}
