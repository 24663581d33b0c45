//! Name resolution: the declarations in scope — the stdlib modules a file
//! `use`s and the file's own — collected into one [`Env`].
//!
//! A user declaration behaves exactly like a built-in one; the only
//! difference is the module it is recorded under. Actions live in two
//! namespaces: plan steps see every action (a file that uses
//! `std::video2demo` may plan with its `turn_on`), and where two modules
//! declare one name the user's declaration wins, then a world's over the
//! demonstration vocabulary's (`open`); demo timesteps see every action
//! except those of `std::tabletop` and `std::longvil`.

use crate::diagnostic::{did_you_mean, Diagnostic};
use crate::source::Span;
use crate::syntax::ast::{self, Expr, Item, Value};
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

pub mod findings;

use findings::{Form, ResolveFinding};

/// The largest coordinate or extent a scene may give, in metres: far beyond
/// any table, well within what the geometry computes exactly.
pub const MAX_METRES: f64 = 100.0;

/// E0211 at the first number that is not a length on a table (not finite,
/// or beyond [`MAX_METRES`]); `what` names the value in the message.
pub(crate) fn beyond_metres(ns: &[ast::Number], what: &str) -> Option<Diagnostic> {
    let n = ns
        .iter()
        .find(|n| !n.value.is_finite() || n.value.abs() > MAX_METRES)?;
    let finding = ResolveFinding::BeyondMetres {
        span: n.span,
        what: what.to_string(),
        value: n.value,
    };
    Some(finding.diagnostic())
}

/// The stdlib modules and their text (declared in `grasp-syntax`, so that
/// the build script parses the same texts).
pub use grasp_syntax::stdlib::STDLIB;

/// Where a declaration comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Module {
    /// `std::tabletop`: the tabletop world (kinds, relations, a robot) and its skills.
    Tabletop,
    /// `std::video2demo`: the vocabulary of demonstrations (predicates, actions, axioms).
    Video2Demo,
    /// `std::longvil`: LongVIL's world, with the skills of `std::tabletop` recorded
    /// under it.
    Longvil,
    /// The file being compiled.
    User,
}

impl Module {
    /// The stdlib module a `use` path names (`std::tabletop`), if any.
    pub fn from_path(path: &str) -> Option<Module> {
        match path {
            "std::tabletop" => Some(Module::Tabletop),
            "std::video2demo" => Some(Module::Video2Demo),
            "std::longvil" => Some(Module::Longvil),
            _ => None,
        }
    }

    /// Whether the module is a world (kinds, relations, a robot): a file
    /// uses at most one.
    pub fn is_world(self) -> bool {
        matches!(self, Module::Tabletop | Module::Longvil)
    }
}

/// The types of the checker.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Ty {
    /// A scene object, optionally of a kind (or one of its descendants).
    Object(Option<String>),
    /// A position (x, y, z), metres, as `getpos` returns.
    Pos,
    /// A relation, by name (`left`, `on_top_of`).
    Relation,
    /// A polyline feature of the scene (`feature "red cord" { … }`).
    Feature,
    /// A real number.
    Number,
    /// A truth value.
    Bool,
}

impl Ty {
    /// The type in words with its article, for messages (`a position`).
    pub fn describe(&self) -> String {
        match self {
            Ty::Object(None) => "an object".into(),
            Ty::Object(Some(k)) => format!("an object of kind `{k}`"),
            Ty::Pos => "a position".into(),
            Ty::Relation => "a relation".into(),
            Ty::Feature => "a feature".into(),
            Ty::Number => "a number".into(),
            Ty::Bool => "a truth value".into(),
        }
    }
}

/// A declared parameter with its type.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamInfo {
    /// The parameter's name.
    pub name: String,
    /// Its type; a parameter without one is an object.
    pub ty: Ty,
    /// The parameter in the source.
    pub span: Span,
}

/// A `kind` declaration: its parent and what its objects inherit.
#[derive(Debug, Clone, PartialEq)]
pub struct KindInfo {
    /// The kind's name.
    pub name: String,
    /// The kind it extends (`block` in `kind cuboid: block`), if any.
    pub parent: Option<String>,
    /// The extents (x, y, z) its objects take, metres, if it gives them.
    pub size: Option<[f64; 3]>,
    /// The extents of a container's inside (x, y, z), metres, if it gives them.
    pub interior: Option<[f64; 3]>,
    /// The mass its objects take, kg, if it gives one.
    pub mass: Option<f64>,
    /// The flags it declares: words on their own (`stackable`, `container`).
    pub flags: BTreeSet<String>,
    /// `origin: bottom`: an object's `at` is the centre of its bottom face
    /// (as LongVIL's simulator places a box), not of its bounding box.
    pub origin_bottom: Option<bool>,
    /// `fixed_at: (x, y, z)`: where the world always puts an object of this
    /// kind, whatever the scene says (LongVIL's drawer).
    pub fixed_at: Option<[f64; 3]>,
    /// `fixed_z: z`: the height the world always gives it (LongVIL's box).
    pub fixed_z: Option<f64>,
    /// The kind's name in the source.
    pub span: Span,
    /// The module it is declared in.
    pub module: Module,
}

/// The arm a world is built for (`robot ur5e { … }`): what the verifier's
/// reach check, the executor, the simulated arm and its pictures read.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotInfo {
    /// The robot's name (`ur5e`).
    pub name: String,
    /// Where the base stands, on the table top.
    pub base: [f64; 3],
    /// The unit direction (x, y) the arm reaches at home, over the table.
    pub facing: [f64; 2],
    /// The shoulder axis (joint 2) above the base, metres.
    pub shoulder: f64,
    /// How far the tool centre point may be from the shoulder with the tool
    /// pointing down, metres.
    pub reach: f64,
    /// How near the base's vertical axis the tool may come, pointing down.
    pub inner_reach: f64,
    /// Where the tool centre point waits, gripper down, before step 1.
    pub home: [f64; 3],
    /// The robot's name in the source.
    pub span: Span,
    /// The module it is declared in.
    pub module: Module,
}

impl RobotInfo {
    /// The shoulder's position in the world.
    pub fn shoulder_at(&self) -> [f64; 3] {
        [self.base[0], self.base[1], self.base[2] + self.shoulder]
    }

    /// The distance of `p` from the shoulder.
    pub fn from_shoulder(&self, p: [f64; 3]) -> f64 {
        let s = self.shoulder_at();
        ((p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2) + (p[2] - s[2]).powi(2)).sqrt()
    }

    /// The distance of `p` from the base's vertical axis.
    pub fn from_base_axis(&self, p: [f64; 3]) -> f64 {
        (p[0] - self.base[0]).hypot(p[1] - self.base[1])
    }

    /// Whether the arm reaches `p` with the tool pointing down.
    pub fn reaches(&self, p: [f64; 3]) -> bool {
        self.from_shoulder(p) <= self.reach && self.from_base_axis(p) >= self.inner_reach
    }

    /// The base's turn about z, radians: the angle of `facing`.
    pub fn yaw(&self) -> f64 {
        self.facing[1].atan2(self.facing[0])
    }
}

/// A `relation` declaration: where an object stands with respect to a
/// reference.
#[derive(Debug, Clone, PartialEq)]
pub struct RelationInfo {
    /// The canonical name.
    pub name: String,
    /// Other names it may be written with (`top` for `on_top_of`).
    pub aliases: Vec<String>,
    /// Its two parameters: the object, then the reference.
    pub params: Vec<ParamInfo>,
    /// The point `getpos(ref, this)` returns, as (x, y, z) over the
    /// reference parameter (the second one).
    pub target: Option<Expr>,
    /// When the relation holds between its two parameters.
    pub holds: Option<Expr>,
    /// What must hold before an action establishes the relation.
    pub requires: Vec<Expr>,
    /// The relation's name in the source.
    pub span: Span,
    /// The module it is declared in.
    pub module: Module,
}

/// An `action` declaration: what a plan step or a demonstration's action does.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionInfo {
    /// The action's name.
    pub name: String,
    /// Its parameters, in order.
    pub params: Vec<ParamInfo>,
    /// The `pre:` formulas, all of which must hold before the action.
    pub pre: Vec<Expr>,
    /// The `effect:` items as written (read by [`crate::ir::effects::clauses`]).
    pub effect: Vec<Expr>,
    /// The action's name in the source.
    pub span: Span,
    /// The module it is declared in.
    pub module: Module,
}

/// A `primitive` declaration: an operation that code steps call.
#[derive(Debug, Clone, PartialEq)]
pub struct PrimitiveInfo {
    /// The primitive's name.
    pub name: String,
    /// Its parameters, in order.
    pub params: Vec<ParamInfo>,
    /// Its result type (`pos`, `number` or `bool`), or `None` when it has none.
    pub ret: Option<Ty>,
    /// The `pre:` formulas, all of which must hold before the call.
    pub pre: Vec<Expr>,
    /// The `effect:` items as written (read by [`crate::ir::effects::clauses`]).
    pub effect: Vec<Expr>,
    /// The primitive's name in the source.
    pub span: Span,
    /// The module it is declared in.
    pub module: Module,
}

/// A `predicate` declaration.
#[derive(Debug, Clone, PartialEq)]
pub struct PredicateInfo {
    /// The predicate's name.
    pub name: String,
    /// Its parameters, in order.
    pub params: Vec<ParamInfo>,
    /// The formula after `=`; `None` for a state predicate, declared without one.
    pub definition: Option<Expr>,
    /// The predicate's name in the source.
    pub span: Span,
    /// The module it is declared in.
    pub module: Module,
}

/// An `axiom` declaration: a formula over its parameters that every
/// consistent state satisfies (`axiom on_or_off(x): …`).
#[derive(Debug, Clone, PartialEq)]
pub struct AxiomInfo {
    /// The axiom's name.
    pub name: String,
    /// Its parameters, in order.
    pub params: Vec<ParamInfo>,
    /// The formula, over the parameters.
    pub body: Expr,
    /// The axiom's name in the source.
    pub span: Span,
    /// The module it is declared in.
    pub module: Module,
}

/// Built-in functions of the formula language: object geometry and
/// arithmetic helpers. (name, parameter types, result type)
pub const INTRINSICS: &[(&str, &[Ty], Ty)] = &[
    ("x", &[Ty::Object(None)], Ty::Number),
    ("y", &[Ty::Object(None)], Ty::Number),
    ("z", &[Ty::Object(None)], Ty::Number),
    ("size_x", &[Ty::Object(None)], Ty::Number),
    ("size_y", &[Ty::Object(None)], Ty::Number),
    ("size_z", &[Ty::Object(None)], Ty::Number),
    ("interior_x", &[Ty::Object(None)], Ty::Number),
    ("interior_y", &[Ty::Object(None)], Ty::Number),
    ("interior_z", &[Ty::Object(None)], Ty::Number),
    ("top", &[Ty::Object(None)], Ty::Number),
    ("bottom", &[Ty::Object(None)], Ty::Number),
    ("abs", &[Ty::Number], Ty::Number),
    ("min", &[Ty::Number, Ty::Number], Ty::Number),
    ("max", &[Ty::Number, Ty::Number], Ty::Number),
];

/// Everything declared in scope.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Env {
    /// The kinds, by name.
    pub kinds: BTreeMap<String, KindInfo>,
    // Declarations are shared (`Arc`): an environment is cloned for every
    // compilation from the cached stdlib one.
    /// The relations, by canonical name.
    pub relations: BTreeMap<String, Arc<RelationInfo>>,
    /// Alias (`top`) → canonical relation name (`on_top_of`); every
    /// canonical name maps to itself.
    pub relation_names: BTreeMap<String, String>,
    /// The actions of every module, in the order declared; several modules may
    /// declare one name ([`Env::action`] picks).
    pub actions: Vec<Arc<ActionInfo>>,
    /// Keyed by name and arity (`getpos` has two forms).
    pub primitives: BTreeMap<(String, usize), Arc<PrimitiveInfo>>,
    /// The predicates, by name.
    pub predicates: BTreeMap<String, Arc<PredicateInfo>>,
    /// The axioms, in the order declared.
    pub axioms: Vec<Arc<AxiomInfo>>,
    /// The arm of the world in use (the user's own declaration wins).
    pub robot: Option<Arc<RobotInfo>>,
    /// Every flag any kind declares (each is a predicate over objects);
    /// filled by [`EnvBuilder::finish`].
    pub flag_set: BTreeSet<String>,
}

/// Which actions a lookup may see.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionSpace {
    /// Plan steps: every action in scope.
    Plan,
    /// Demonstration timesteps: every action except those of the worlds
    /// (`std::tabletop`, `std::longvil`).
    Demo,
}

impl Env {
    /// The relation with this canonical name or alias, if declared.
    pub fn relation(&self, name: &str) -> Option<&RelationInfo> {
        self.relation_names
            .get(name)
            .and_then(|c| self.relations.get(c))
            .map(|r| &**r)
    }

    /// Canonical name of a relation or alias.
    pub fn relation_key(&self, name: &str) -> Option<&str> {
        self.relation_names.get(name).map(String::as_str)
    }

    /// The action `name` visible in `space`: the user's own declaration wins over
    /// the library's, and in a plan a world's over the demonstration vocabulary's.
    pub fn action(&self, space: ActionSpace, name: &str) -> Option<&ActionInfo> {
        self.actions
            .iter()
            .filter(|a| a.name == name && visible(space, a.module))
            // The user's own declaration wins over the library's, and in a
            // plan a world's (`open`) over the demonstration vocabulary's.
            .max_by_key(|a| match a.module {
                Module::User => 2,
                Module::Video2Demo => 0,
                _ => 1,
            })
            .map(|a| &**a)
    }

    /// The names of the actions visible in `space`, sorted, without repeats.
    pub fn action_names(&self, space: ActionSpace) -> Vec<&str> {
        let mut v: Vec<&str> = self
            .actions
            .iter()
            .filter(|a| visible(space, a.module))
            .map(|a| a.name.as_str())
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// The arities a primitive `name` is declared with.
    pub fn primitive_arities(&self, name: &str) -> Vec<usize> {
        self.primitives
            .keys()
            .filter(|(n, _)| n == name)
            .map(|(_, a)| *a)
            .collect()
    }

    /// The kind and its ancestors, nearest first (cycles are cut; they are
    /// reported when the environment is built).
    pub fn kind_chain(&self, kind: &str) -> Vec<&KindInfo> {
        let mut chain = Vec::new();
        let mut seen = BTreeSet::new();
        let mut cur = self.kinds.get(kind);
        while let Some(k) = cur {
            if !seen.insert(k.name.as_str()) {
                break;
            }
            chain.push(k);
            cur = k.parent.as_deref().and_then(|p| self.kinds.get(p));
        }
        chain
    }

    /// Whether `kind` is `ancestor` or descends from it; every kind is an `object`.
    pub fn kind_is(&self, kind: &str, ancestor: &str) -> bool {
        ancestor == "object" || self.kind_chain(kind).iter().any(|k| k.name == ancestor)
    }

    /// Every flag any kind declares: each is a predicate over objects.
    pub fn flags(&self) -> impl Iterator<Item = &str> + '_ {
        self.flag_set.iter().map(String::as_str)
    }

    /// Whether some kind declares the flag `name`.
    pub fn is_flag(&self, name: &str) -> bool {
        self.flag_set.contains(name)
    }
}

fn visible(space: ActionSpace, module: Module) -> bool {
    match space {
        // A plan may use the demonstration vocabulary's actions
        // (`turn_on`) when the file uses `std::video2demo`.
        ActionSpace::Plan => true,
        ActionSpace::Demo => !matches!(module, Module::Tabletop | Module::Longvil),
    }
}

/// Builds an [`Env`] from declarations, reporting duplicates and malformed
/// declarations.
#[derive(Clone)]
pub struct EnvBuilder {
    /// The environment built so far.
    pub env: Env,
    /// The duplicates and malformed declarations found so far.
    pub diagnostics: Vec<Diagnostic>,
    /// Spans of first definitions, for "first defined here" labels.
    first: BTreeMap<(String, String), Span>,
}

impl Default for EnvBuilder {
    fn default() -> Self {
        EnvBuilder::new()
    }
}

impl EnvBuilder {
    /// A builder with an empty environment.
    pub fn new() -> EnvBuilder {
        EnvBuilder {
            env: Env::default(),
            diagnostics: Vec::new(),
            first: BTreeMap::new(),
        }
    }

    /// Record `name` in namespace `ns`; false (and a diagnostic) if it was
    /// already there.
    fn claim(&mut self, ns: &str, name: &str, span: Span, what: &str) -> bool {
        self.claim_key(ns, name, name, span, what)
    }

    /// Record `key` in namespace `ns`, for a declaration the user calls
    /// `name` (a primitive's key has its arity, `pick/0`; its name is
    /// `pick`); false (and a diagnostic) if it was already there.
    fn claim_key(&mut self, ns: &str, key: &str, name: &str, span: Span, what: &str) -> bool {
        let key = (ns.to_string(), key.to_string());
        if let Some(first) = self.first.get(&key) {
            let finding = ResolveFinding::DefinedTwice {
                span,
                first: *first,
                what: what.to_string(),
                name: name.to_string(),
            };
            self.find(finding);
            return false;
        }
        self.first.insert(key, span);
        true
    }

    /// Add the declarations among `items` as declared in `module`; other items are
    /// skipped, and so is a `std::video2demo` predicate that a world already
    /// declares (as a predicate or a relation).
    pub fn add_items(&mut self, items: &[Item], module: Module) {
        for item in items {
            match item {
                Item::Kind(k) => self.add_kind(k, module),
                Item::Robot(r) => self.add_robot(r, module),
                Item::Relation(r) => self.add_relation(&mut r.clone(), module),
                Item::Action(a) => self.add_action(&mut a.clone(), module),
                Item::Primitive(p) => self.add_primitive(&mut p.clone(), module),
                Item::Predicate(p) => self.add_predicate(&mut p.clone(), module),
                Item::Axiom(a) => self.add_axiom(&mut a.clone(), module),
                Item::Use(_) | Item::Scene(_) | Item::Plan(_) | Item::Code(_) | Item::Demo(_) => {}
            }
        }
    }

    /// [`EnvBuilder::add_items`] for items the caller gives up (the
    /// stdlib's, loaded for this): their formulas move into the
    /// environment instead of being copied.
    pub fn add_owned_items(&mut self, items: Vec<Item>, module: Module) {
        for item in items {
            match item {
                Item::Kind(k) => self.add_kind(&k, module),
                Item::Robot(r) => self.add_robot(&r, module),
                Item::Relation(mut r) => self.add_relation(&mut r, module),
                Item::Action(mut a) => self.add_action(&mut a, module),
                Item::Primitive(mut p) => self.add_primitive(&mut p, module),
                Item::Predicate(mut p) => self.add_predicate(&mut p, module),
                Item::Axiom(mut a) => self.add_axiom(&mut a, module),
                Item::Use(_) | Item::Scene(_) | Item::Plan(_) | Item::Code(_) | Item::Demo(_) => {}
            }
        }
    }

    /// Report kind cycles and unknown parents; call after all items.
    pub fn finish(mut self) -> (Env, Vec<Diagnostic>) {
        self.env.flag_set = self
            .env
            .kinds
            .values()
            .flat_map(|k| k.flags.iter().cloned())
            .collect();
        let kinds = &self.env.kinds;
        let unknown_parents: Vec<ResolveFinding> = kinds
            .values()
            .filter_map(|k| {
                let p = k.parent.as_ref()?;
                (!kinds.contains_key(p) && p != "object").then(|| ResolveFinding::UnknownParent {
                    span: k.span,
                    kind: k.name.clone(),
                    parent: p.clone(),
                    close: did_you_mean(p, kinds.keys().map(String::as_str)),
                })
            })
            .collect();
        // Each kind has at most one parent: walk every chain once, marking
        // the kinds it passes; a walk that comes back to a kind of its own
        // walk found a cycle (linear in the number of kinds, however long
        // the chains).
        #[derive(Clone, Copy, PartialEq)]
        enum Mark {
            OnWalk,
            Done,
        }
        let mut mark: BTreeMap<&str, Mark> = BTreeMap::new();
        let mut cyclic: BTreeSet<&str> = BTreeSet::new();
        for k in kinds.values() {
            let mut walk: Vec<&str> = Vec::new();
            let mut cur = kinds.get(&k.name);
            while let Some(c) = cur {
                match mark.get(c.name.as_str()) {
                    Some(Mark::Done) => break,
                    Some(Mark::OnWalk) => {
                        let from = walk.iter().position(|n| *n == c.name).unwrap_or(0);
                        cyclic.extend(walk.get(from..).unwrap_or(&[]).iter().copied());
                        break;
                    }
                    None => {}
                }
                mark.insert(c.name.as_str(), Mark::OnWalk);
                walk.push(c.name.as_str());
                cur = c.parent.as_deref().and_then(|p| kinds.get(p));
            }
            for n in walk {
                mark.insert(n, Mark::Done);
            }
        }
        let cycles: Vec<ResolveFinding> = kinds
            .values()
            .filter(|k| cyclic.contains(k.name.as_str()))
            .map(|k| ResolveFinding::KindCycle {
                span: k.span,
                kind: k.name.clone(),
            })
            .collect();
        for finding in unknown_parents.into_iter().chain(cycles) {
            self.find(finding);
        }
        (self.env, self.diagnostics)
    }

    fn params(&mut self, params: &[ast::Param]) -> Vec<ParamInfo> {
        let mut seen = BTreeMap::new();
        let mut out = Vec::new();
        for p in params {
            if let Some(first) = seen.insert(p.name.name.clone(), p.span) {
                self.find(ResolveFinding::ParamTwice {
                    span: p.span,
                    first,
                    name: p.name.name.clone(),
                });
            }
            let ty = match p.ty.as_ref().map(|t| t.name.as_str()) {
                None | Some("object") => Ty::Object(None),
                Some("pos") => Ty::Pos,
                Some("relation") => Ty::Relation,
                Some("feature") => Ty::Feature,
                Some("number") => Ty::Number,
                Some("bool") => Ty::Bool,
                // A kind; checked once all kinds are known.
                Some(k) => Ty::Object(Some(k.to_string())),
            };
            out.push(ParamInfo {
                name: p.name.name.clone(),
                ty,
                span: p.span,
            });
        }
        out
    }

    fn add_kind(&mut self, k: &ast::KindDecl, module: Module) {
        if !self.claim("kind", &k.name.name, k.name.span, "kind") {
            return;
        }
        let mut info = KindInfo {
            name: k.name.name.clone(),
            parent: k.parent.as_ref().map(|p| p.name.clone()),
            size: None,
            interior: None,
            mass: None,
            flags: BTreeSet::new(),
            origin_bottom: None,
            fixed_at: None,
            fixed_z: None,
            span: k.name.span,
            module,
        };
        for a in &k.attrs {
            match (a.name.name.as_str(), &a.value) {
                ("origin", Some(Value::Name(n))) if n.value == "bottom" || n.value == "centre" => {
                    info.origin_bottom = Some(n.value == "bottom");
                }
                ("fixed_at", Some(v)) => info.fixed_at = self.vec3(v, "fixed_at", false),
                ("fixed_z", Some(Value::Number(n))) if n.value.abs() <= MAX_METRES => {
                    info.fixed_z = Some(n.value);
                }
                ("origin", _) => self.push_attr(a, Form::Origin),
                ("fixed_z", _) => self.push_attr(a, Form::FixedZ),
                ("size", Some(v)) => info.size = self.vec3(v, "size", true),
                ("interior", Some(v)) => info.interior = self.vec3(v, "interior", true),
                ("mass", Some(Value::Number(n))) if n.value > 0.0 => info.mass = Some(n.value),
                ("size" | "interior" | "mass", _) => self.push_attr(a, Form::Extent),
                (flag, None) => {
                    info.flags.insert(flag.to_string());
                }
                (_, Some(v)) => self.find(ResolveFinding::KindAttribute {
                    span: a.name.span,
                    name: a.name.name.clone(),
                    value: v.span(),
                }),
            }
        }
        self.env.kinds.insert(info.name.clone(), info);
    }

    /// Report `finding` (worded in `findings.rs`).
    fn find(&mut self, finding: ResolveFinding) {
        self.diagnostics.push(finding.diagnostic());
    }

    fn push_attr(&mut self, a: &ast::Attr, form: Form) {
        self.find(ResolveFinding::AttributeForm {
            span: a.value.as_ref().map_or(a.span, Value::span),
            attribute: a.name.name.clone(),
            form,
        });
    }

    /// `robot NAME { base: …, facing: …, shoulder: …, reach: …,
    /// inner_reach: …, home: … }`: every attribute is required.
    fn add_robot(&mut self, r: &ast::RobotDecl, module: Module) {
        if let Some(first) = &self.env.robot {
            if first.module == module {
                let finding = ResolveFinding::SecondRobot {
                    span: r.name.span,
                    name: r.name.name.clone(),
                    first: (first.span, first.name.clone()),
                };
                self.find(finding);
                return;
            }
        }
        let written = self.robot_attributes(r);
        let lengths = (written.shoulder, written.reach, written.inner_reach);
        let (
            Some(base),
            Some(facing),
            Some(home),
            (Some(shoulder), Some(reach), Some(inner_reach)),
        ) = (written.base, written.facing, written.home, lengths)
        else {
            // What was written but malformed has its own diagnostic; name
            // what is not written at all.
            let missing: Vec<String> =
                ["base", "facing", "shoulder", "reach", "inner_reach", "home"]
                    .iter()
                    .filter(|k| !r.attrs.iter().any(|a| a.name.name == **k))
                    .map(|k| k.to_string())
                    .collect();
            if !missing.is_empty() {
                self.find(ResolveFinding::RobotIncomplete {
                    span: r.name.span,
                    robot: r.name.name.clone(),
                    missing,
                });
            }
            return;
        };
        self.env.robot = Some(Arc::new(RobotInfo {
            name: r.name.name.clone(),
            base,
            facing,
            shoulder,
            reach,
            inner_reach,
            home,
            span: r.name.span,
            module,
        }));
    }

    /// A robot's attributes as written, one arm per attribute; those that
    /// are malformed or unknown reported and left out.
    fn robot_attributes(&mut self, r: &ast::RobotDecl) -> RobotAttributes {
        let mut written = RobotAttributes::default();
        for a in &r.attrs {
            match (a.name.name.as_str(), &a.value) {
                ("base", Some(v)) => written.base = self.vec3(v, "base", false),
                ("home", Some(v)) => written.home = self.vec3(v, "home", false),
                ("facing", Some(Value::Vector(ns, _)))
                    if ns.len() == 2 && ns.iter().all(|n| n.value.is_finite()) =>
                {
                    let (x, y) = (
                        ns.first().map_or(0.0, |n| n.value),
                        ns.get(1).map_or(0.0, |n| n.value),
                    );
                    let len = x.hypot(y);
                    if len > 1e-9 {
                        written.facing = Some([x / len, y / len]);
                    } else {
                        self.push_attr(a, Form::FacingZero);
                    }
                }
                ("facing", _) => self.push_attr(a, Form::Facing),
                (k @ ("shoulder" | "reach" | "inner_reach"), Some(Value::Number(n)))
                    if n.value.is_finite() && n.value >= 0.0 && n.value <= MAX_METRES =>
                {
                    let slot = match k {
                        "shoulder" => &mut written.shoulder,
                        "reach" => &mut written.reach,
                        _ => &mut written.inner_reach,
                    };
                    *slot = Some(n.value);
                }
                ("shoulder" | "reach" | "inner_reach", _) => self.push_attr(a, Form::Length),
                (_, _) => self.find(ResolveFinding::RobotAttribute {
                    span: a.name.span,
                    name: a.name.name.clone(),
                }),
            }
        }
        written
    }

    pub(crate) fn vec3(&mut self, v: &Value, what: &str, positive: bool) -> Option<[f64; 3]> {
        match v {
            Value::Vector(ns, _) if ns.len() == 3 => {
                let a = [ns.first()?.value, ns.get(1)?.value, ns.get(2)?.value];
                // Metres on a tabletop: a non-finite or absurd magnitude is
                // a mistake, and would make the geometry meaningless
                // (1e17 - 0.1 == 1e17).
                if let Some(d) = beyond_metres(ns, &format!("`{what}`")) {
                    self.diagnostics.push(d);
                    return None;
                }
                if positive && a.iter().any(|x| *x <= 0.0) {
                    self.find(ResolveFinding::NotPositive {
                        span: v.span(),
                        what: what.to_string(),
                    });
                    return None;
                }
                Some(a)
            }
            _ => {
                self.find(ResolveFinding::NotTriple {
                    span: v.span(),
                    what: what.to_string(),
                });
                None
            }
        }
    }

    /// The formulas of each allowed clause, taken out of `clauses` (the
    /// declaration is the caller's to give up).
    fn clauses<'a>(
        &mut self,
        clauses: &'a mut [ast::Clause],
        allowed: &[(&str, bool)],
        what: &str,
    ) -> BTreeMap<&'a str, Vec<Expr>> {
        let mut out: BTreeMap<&str, Vec<Expr>> = BTreeMap::new();
        let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
        for ast::Clause {
            keyword,
            exprs,
            span,
        } in clauses
        {
            let keyword: &'a ast::Ident = keyword;
            let c_span = *span;
            let kw = keyword.name.as_str();
            let Some((_, single)) = allowed.iter().find(|(k, _)| *k == kw) else {
                let names: Vec<&str> = allowed.iter().map(|(k, _)| *k).collect();
                self.find(ResolveFinding::UnknownClause {
                    span: keyword.span,
                    what: what.to_string(),
                    keyword: kw.to_string(),
                    allowed: names.iter().map(|n| n.to_string()).collect(),
                    close: did_you_mean(kw, names.iter().copied()),
                });
                continue;
            };
            if *single {
                if let Some(first) = seen.insert(kw, c_span) {
                    self.find(ResolveFinding::ClauseTwice {
                        span: keyword.span,
                        keyword: kw.to_string(),
                        first,
                    });
                    continue;
                }
                if exprs.len() != 1 {
                    self.find(ResolveFinding::ClauseArity {
                        span: c_span,
                        keyword: kw.to_string(),
                        given: exprs.len(),
                    });
                    continue;
                }
            }
            out.entry(kw).or_default().append(exprs);
        }
        out
    }

    fn add_relation(&mut self, r: &mut ast::RelationDecl, module: Module) {
        if !self.claim("relation", &r.name.name, r.name.span, "relation") {
            return;
        }
        for a in &r.aliases {
            if self.claim("relation", &a.name, a.span, "relation") {
                self.env
                    .relation_names
                    .insert(a.name.clone(), r.name.name.clone());
            }
        }
        self.env
            .relation_names
            .insert(r.name.name.clone(), r.name.name.clone());
        let params = self.params(&r.params);
        if params.len() != 2 {
            self.find(ResolveFinding::RelationArity {
                span: r.name.span,
                name: r.name.name.clone(),
            });
        }
        let mut c = self.clauses(
            &mut r.clauses,
            &[("target", true), ("holds", true), ("requires", false)],
            "relations",
        );
        let info = RelationInfo {
            name: r.name.name.clone(),
            aliases: r.aliases.iter().map(|a| a.name.clone()).collect(),
            params,
            target: c.remove("target").and_then(|mut v| v.pop()),
            holds: c.remove("holds").and_then(|mut v| v.pop()),
            requires: c.remove("requires").unwrap_or_default(),
            span: r.name.span,
            module,
        };
        self.env.relations.insert(info.name.clone(), Arc::new(info));
    }

    fn add_action(&mut self, a: &mut ast::ActionDecl, module: Module) {
        let ns = match module {
            Module::Tabletop | Module::Longvil => "action:plan",
            Module::Video2Demo => "action:demo",
            Module::User => "action:user",
        };
        if !self.claim(ns, &a.name.name, a.name.span, "action") {
            return;
        }
        let params = self.params(&a.params);
        let mut c = self.clauses(
            &mut a.clauses,
            &[("pre", false), ("effect", false)],
            "actions",
        );
        self.env.actions.push(Arc::new(ActionInfo {
            name: a.name.name.clone(),
            params,
            pre: c.remove("pre").unwrap_or_default(),
            effect: c.remove("effect").unwrap_or_default(),
            span: a.name.span,
            module,
        }));
    }

    fn add_primitive(&mut self, p: &mut ast::PrimitiveDecl, module: Module) {
        let key = format!("{}/{}", p.name.name, p.params.len());
        if !self.claim_key("primitive", &key, &p.name.name, p.name.span, "primitive") {
            return;
        }
        let params = self.params(&p.params);
        let ret = match p.ret.as_ref().map(|t| t.name.as_str()) {
            None => None,
            Some("pos") => Some(Ty::Pos),
            Some("number") => Some(Ty::Number),
            Some("bool") => Some(Ty::Bool),
            Some(other) => {
                let span = p.ret.as_ref().map_or(p.span, |t| t.span);
                self.find(ResolveFinding::PrimitiveReturn {
                    span,
                    ty: other.to_string(),
                });
                None
            }
        };
        let mut c = self.clauses(
            &mut p.clauses,
            &[("pre", false), ("effect", false)],
            "primitives",
        );
        self.env.primitives.insert(
            (p.name.name.clone(), p.params.len()),
            Arc::new(PrimitiveInfo {
                name: p.name.name.clone(),
                params,
                ret,
                pre: c.remove("pre").unwrap_or_default(),
                effect: c.remove("effect").unwrap_or_default(),
                span: p.name.span,
                module,
            }),
        );
    }

    fn add_predicate(&mut self, p: &mut ast::PredicateDecl, module: Module) {
        // A world defines words of std::video2demo (what a demonstration's
        // facts mean in it): with both in scope, the world's definition is
        // the vocabulary's declaration of the same word.
        // So is a word the world has as a relation (`on_top_of`).
        if module == Module::Video2Demo && p.definition.is_none() {
            if let Some(defined) = self.env.predicates.get(&p.name.name) {
                if defined.module.is_world() && defined.params.len() == p.params.len() {
                    return;
                }
            }
            if let Some(r) = self.env.relation(&p.name.name) {
                if r.module.is_world() && r.params.len() == p.params.len() {
                    return;
                }
            }
        }
        if !self.claim("predicate", &p.name.name, p.name.span, "predicate") {
            return;
        }
        let params = self.params(&p.params);
        self.env.predicates.insert(
            p.name.name.clone(),
            Arc::new(PredicateInfo {
                name: p.name.name.clone(),
                params,
                definition: p.definition.take(),
                span: p.name.span,
                module,
            }),
        );
    }

    fn add_axiom(&mut self, a: &mut ast::AxiomDecl, module: Module) {
        if !self.claim("axiom", &a.name.name, a.name.span, "axiom") {
            return;
        }
        let params = self.params(&a.params);
        self.env.axioms.push(Arc::new(AxiomInfo {
            name: a.name.name.clone(),
            params,
            body: std::mem::replace(&mut a.body, Expr::Bool(true, a.name.span)),
            span: a.name.span,
            module,
        }));
    }
}

/// A robot's attributes as written and well formed (`add_robot` names those
/// missing).
#[derive(Default)]
struct RobotAttributes {
    base: Option<[f64; 3]>,
    facing: Option<[f64; 2]>,
    home: Option<[f64; 3]>,
    shoulder: Option<f64>,
    reach: Option<f64>,
    inner_reach: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::FileId;

    #[test]
    fn a_primitive_declared_twice_is_named_as_written_not_by_its_key() {
        let text = "primitive pick() { }\nprimitive pick() { }\nprimitive pick(o: object) { }\n";
        let parsed = crate::syntax::parse(FileId(0), text);
        let mut builder = EnvBuilder::new();
        builder.add_items(&parsed.file.items, Module::User);
        let (env, diagnostics) = builder.finish();
        let messages: Vec<&str> = diagnostics.iter().map(|d| d.message.as_str()).collect();
        assert_eq!(messages, ["primitive `pick` is defined twice"]);
        // The form with one parameter is another primitive.
        assert!(env.primitives.contains_key(&("pick".to_string(), 1)));
    }
}
