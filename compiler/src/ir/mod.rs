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

#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// The name as the source writes it (`blue hexagonalprism`).
    pub name: String,
    /// The identity used for lookups (`blue_hexagonalprism`).
    pub key: String,
    pub kind: String,
    /// The kind and its ancestors, nearest first.
    pub kinds: Vec<String>,
    pub size: [f64; 3],
    pub interior: Option<[f64; 3]>,
    pub mass: f64,
    /// Flags of the kind chain and the object (`stackable`, `container`, ...).
    pub flags: BTreeSet<String>,
    pub color: Option<String>,
    /// Centre of the bounding box, when the scene gives it.
    pub at: Option<[f64; 3]>,
    /// Initial state of an openable object.
    pub closed: bool,
    /// The unary state predicates (declared without a definition) true of
    /// the object at the start: the scene names them (`tap: faucet { is_off }`).
    pub state: BTreeSet<String>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Arg {
    Object(ObjectId),
    Relation(String),
    Feature(FeatureId),
}

#[derive(Debug, Clone, PartialEq)]
pub struct PlanStep {
    pub number: u32,
    pub action: String,
    pub args: Vec<Arg>,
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
        dst: Reg,
        object: ObjectId,
        relation: Option<String>,
        span: Span,
    },
    Moveto {
        pos: Reg,
        span: Span,
    },
    /// A primitive without a position result: `pick`, `place`, `open`,
    /// `close`, `follow(feature)`, or one the user declared.
    Call {
        primitive: String,
        args: Vec<CallArg>,
        span: Span,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub enum CallArg {
    Object(ObjectId),
    Relation(String),
    Pos(Reg),
    Feature(FeatureId),
    Number(f64),
}

impl Op {
    pub fn span(&self) -> Span {
        match self {
            Op::Getpos { span, .. } | Op::Moveto { span, .. } | Op::Call { span, .. } => *span,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct CodeStep {
    pub number: u32,
    pub ops: Vec<Op>,
    pub span: Span,
    /// `step N` in grasp source, the first statement of imported code.
    pub head: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Fact {
    pub negated: bool,
    pub predicate: String,
    /// Entity names (demo entities need not be scene objects).
    pub args: Vec<String>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct DemoStep {
    pub number: u32,
    pub start: Vec<Fact>,
    pub action: Option<Fact>,
    pub end: Vec<Fact>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Demo {
    pub name: Option<String>,
    pub steps: Vec<DemoStep>,
    pub span: Span,
}

/// A checked program.
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    pub name: Option<String>,
    pub objects: Vec<Object>,
    /// Polyline features of the scene (`follow(f)` moves along one).
    pub features: Vec<Feature>,
    pub workspace: Option<([f64; 3], [f64; 3])>,
    pub plan: Vec<PlanStep>,
    pub code: Vec<CodeStep>,
    pub demos: Vec<Demo>,
    /// Predicates used in demos outside the declared vocabulary, with the
    /// arity inferred from their first use.
    pub open_predicates: Vec<(String, usize)>,
    /// The declarations in scope (stdlib modules and the user's own).
    pub env: Env,
}

impl Program {
    pub fn object(&self, id: ObjectId) -> Option<&Object> {
        self.objects.get(id.0)
    }

    pub fn object_name(&self, id: ObjectId) -> &str {
        self.object(id).map(|o| o.name.as_str()).unwrap_or("?")
    }

    pub fn feature(&self, id: FeatureId) -> Option<&Feature> {
        self.features.get(id.0)
    }

    pub fn feature_name(&self, id: FeatureId) -> &str {
        self.feature(id).map(|f| f.name.as_str()).unwrap_or("?")
    }

    pub fn find_object(&self, key: &str) -> Option<ObjectId> {
        let key = crate::syntax::ast::name_key(key);
        self.objects.iter().position(|o| o.key == key).map(ObjectId)
    }
}
