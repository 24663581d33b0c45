//! The primitive operations over a [`World`]: the executor proper.
//!
//! See the module documentation of [`crate::exec`] for the semantics; this
//! file implements exactly that text, in the same order.

use super::error::ExecError;
use super::eval::{truth, EvalError, Evaluator, Scratch, Value};
use super::findings::{Bound, EffectFault, EvalFault, ExecFault, Outside};
use super::state::{bodies, Body, World};
use super::trace::{Event, Moved, Support};
use grasp_compiler::ir::arm::{FOLLOW_HEIGHT, FOLLOW_STEP};
use grasp_compiler::ir::effects::{self, Clause, BUILTIN_PRIMITIVES};
use grasp_compiler::ir::{CallArg, FeatureId, ObjectId, Op, Program};
use grasp_compiler::resolve::Ty;
use grasp_compiler::source::Span;
use grasp_compiler::syntax::ast::Expr;

/// Tolerance of the support test of `place` (footprints must overlap by
/// more than this).
pub const OVERLAP_EPS: f64 = 0.0;
/// Slack of the "fits the interior" test of `place`, as in `into`.
pub const FIT_SLACK: f64 = 0.005;

/// The waypoints of `follow` along `path`: on each segment the points
/// [`FOLLOW_STEP`] apart from its start, then the path's last point; all at
/// z = [`FOLLOW_HEIGHT`]. A segment's start is always a waypoint, so the
/// path's corners are kept; a point closer than 1 mm to the segment's end
/// is left out, so that no two waypoints coincide.
///
/// At most [`MAX_WAYPOINTS`] points are made (the executor refuses longer
/// paths first, with [`follow_waypoint_count`]).
pub fn follow_waypoints(path: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let mut out = Vec::new();
    for seg in path.windows(2) {
        if out.len() >= MAX_WAYPOINTS {
            break;
        }
        let [a, b] = seg else { continue };
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = (dx * dx + dy * dy).sqrt();
        let mut k = 0u32;
        loop {
            let d = f64::from(k) * FOLLOW_STEP;
            if k > 0 && d > len - 1e-3 {
                break;
            }
            if len <= 1e-3 {
                // A segment without length: its start, once.
                out.push([a[0], a[1], FOLLOW_HEIGHT]);
                break;
            }
            if out.len() >= MAX_WAYPOINTS || !len.is_finite() {
                break;
            }
            let s = d / len;
            out.push([a[0] + dx * s, a[1] + dy * s, FOLLOW_HEIGHT]);
            k = k.saturating_add(1);
        }
    }
    if let Some(last) = path.last() {
        out.push([last[0], last[1], FOLLOW_HEIGHT]);
    }
    out.dedup();
    out
}

/// The most waypoints a `follow` may have: 2 km of path at
/// [`FOLLOW_STEP`]. A longer feature is an error, not an allocation
/// without bound.
pub const MAX_WAYPOINTS: usize = 100_000;

/// How many waypoints [`follow_waypoints`] would make along `path` (at
/// least; an upper estimate is not needed), as a float so that a path of
/// absurd length does not overflow; infinite when a coordinate is not
/// finite.
pub fn follow_waypoint_count(path: &[[f64; 3]]) -> f64 {
    let mut n = 1.0;
    for seg in path.windows(2) {
        let [a, b] = seg else { continue };
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        if !len.is_finite() {
            return f64::INFINITY;
        }
        n += (len / FOLLOW_STEP).ceil().max(1.0);
    }
    n
}

/// A register's content.
#[derive(Debug, Clone, Copy)]
enum RegVal<'a> {
    Unset,
    Pos([f64; 3]),
    /// Produced by a primitive the executor gives no meaning to.
    Opaque(&'a str),
}

pub(crate) struct Machine<'a> {
    program: &'a Program,
    pub world: World,
    regs: Vec<RegVal<'a>>,
    /// The register the next position-returning call defines.
    next_reg: usize,
    scratch: Scratch<'a>,
}

impl<'a> Machine<'a> {
    pub fn new(program: &'a Program, world: World) -> Machine<'a> {
        Machine {
            program,
            world,
            regs: Vec::new(),
            next_reg: 0,
            scratch: Scratch::default(),
        }
    }

    fn name(&self, o: ObjectId) -> &'a str {
        self.program.object_name(o)
    }

    fn body(&self, o: ObjectId, step: u32, span: Span) -> Result<Body<'a>, ExecError> {
        Body::get(self.program, &self.world, o).ok_or(ExecError {
            step,
            span,
            fault: ExecFault::UnknownObject,
        })
    }

    fn set_reg(&mut self, r: usize, v: RegVal<'a>) {
        if self.regs.len() <= r {
            self.regs.resize(r + 1, RegVal::Unset);
        }
        if let Some(slot) = self.regs.get_mut(r) {
            *slot = v;
        }
        self.next_reg = self.next_reg.max(r + 1);
    }

    /// Run one operation of code step `step`.
    pub fn exec(&mut self, op: &'a Op, step: u32) -> Result<Event, ExecError> {
        let err = |fault| ExecError {
            step,
            span: op.span(),
            fault,
        };
        match op {
            Op::Getpos {
                dst,
                object,
                relation,
                span,
            } => {
                let pos = match relation {
                    None => {
                        let b = self.body(*object, step, *span)?;
                        [b.x(), b.y(), b.top()]
                    }
                    Some(r) => self.target(r, *object, step, *span)?,
                };
                self.set_reg(dst.0, RegVal::Pos(pos));
                Ok(Event::Getpos {
                    dst: *dst,
                    object: *object,
                    relation: relation.clone(),
                    pos,
                })
            }
            Op::Moveto { pos, .. } => {
                let p = match self.regs.get(pos.0).copied().unwrap_or(RegVal::Unset) {
                    RegVal::Pos(p) => p,
                    RegVal::Opaque(prim) => {
                        return Err(err(ExecFault::OpaquePosition {
                            primitive: prim.to_string(),
                        }))
                    }
                    RegVal::Unset => return Err(err(ExecFault::UncomputedPosition)),
                };
                if let Some(outside) = self.outside_workspace(p) {
                    return Err(err(ExecFault::MovetoOutside(outside)));
                }
                self.world.ee = Some(p);
                let carrying = self.world.holding;
                if let Some(h) = carrying {
                    let half = self.program.object(h).map_or(0.0, |o| o.size[2] / 2.0);
                    if let Some(s) = self.world.object_mut(h) {
                        s.position = [p[0], p[1], p[2] - half];
                    }
                }
                Ok(Event::Moveto { pos: p, carrying })
            }
            Op::Call {
                primitive, args, ..
            } => match primitive.as_str() {
                "pick" => self.pick(step, op.span()),
                "place" => self.place(step, op.span()),
                "open" => self.open_close(true, step, op.span()),
                "close" => self.open_close(false, step, op.span()),
                "follow" => match args.as_slice() {
                    [CallArg::Feature(f)] => self.follow(*f, step, op.span()),
                    _ => Err(err(ExecFault::FollowNeedsFeature)),
                },
                other if self.declares_semantics(other, args.len()) => {
                    self.declared(other, args, step, op.span())
                }
                other => {
                    let returns_pos = self.program.env.primitives.iter().any(|((n, a), p)| {
                        n == other && *a == args.len() && p.ret == Some(Ty::Pos)
                    });
                    if returns_pos {
                        self.set_reg(self.next_reg, RegVal::Opaque(primitive.as_str()));
                    }
                    Ok(Event::Other {
                        primitive: primitive.clone(),
                    })
                }
            },
        }
    }

    /// Whether `name` (of `arity` arguments) is a primitive with declared
    /// semantics: not built in, and with a `pre:` or an `effect:`.
    fn declares_semantics(&self, name: &str, arity: usize) -> bool {
        !BUILTIN_PRIMITIVES.contains(&name)
            && self
                .program
                .env
                .primitives
                .get(&(name.to_string(), arity))
                .is_some_and(|p| !p.pre.is_empty() || !p.effect.is_empty())
    }

    /// A primitive with declared semantics: every `pre:` must hold, then
    /// the effects apply (the fragment of `ir::effects`: deletions, then
    /// additions, then placements, all read in the world before the call).
    fn declared(
        &mut self,
        name: &str,
        args: &'a [CallArg],
        step: u32,
        span: Span,
    ) -> Result<Event, ExecError> {
        let program = self.program;
        let err = |fault| ExecError { step, span, fault };
        let Some(info) = program.env.primitives.get(&(name.to_string(), args.len())) else {
            return Ok(Event::Other {
                primitive: name.to_string(),
            });
        };
        let mut binds: Vec<(&'a str, Value<'a>)> = Vec::new();
        let mut shown = Vec::new();
        for (param, arg) in info.params.iter().zip(args) {
            match arg {
                CallArg::Object(o) => {
                    binds.push((param.name.as_str(), Value::Object(*o)));
                    shown.push(self.name(*o).to_string());
                }
                CallArg::Relation(r) => {
                    binds.push((param.name.as_str(), Value::Relation(r.as_str())));
                    shown.push(r.clone());
                }
                CallArg::Number(n) => {
                    binds.push((param.name.as_str(), Value::Number(*n)));
                    shown.push(n.to_string());
                }
                CallArg::Feature(f) => shown.push(program.feature_name(*f).to_string()),
                CallArg::Pos(_) => shown.push("a position".into()),
            }
        }
        let call = format!("{name}({})", shown.join(", "));
        let subst: std::collections::BTreeMap<String, String> = info
            .params
            .iter()
            .map(|p| p.name.clone())
            .zip(shown.iter().cloned())
            .collect();
        let eval_err = |e: EvalError| {
            err(ExecFault::CallEval {
                call: call.clone(),
                fault: e.fault,
            })
        };
        for pre in &info.pre {
            if !truth(program, &self.world, pre, &binds, &mut self.scratch).map_err(eval_err)? {
                return Err(err(ExecFault::DeclaredPrecondition {
                    call,
                    pre: effects::show(pre, &subst),
                }));
            }
        }
        let clauses = effects::clauses(&program.env, &info.params, &info.effect).map_err(|o| {
            err(ExecFault::OutsideFragment {
                primitive: name.to_string(),
                reason: o.reason,
            })
        })?;
        let before = self.world.clone();
        match self.apply(&before, &clauses, &binds, &call, step, span) {
            Ok((facts, moved)) => Ok(Event::Declared { call, facts, moved }),
            Err(e) => {
                // A failing operation leaves the world as it was.
                self.world = before;
                Err(e)
            }
        }
    }

    /// Apply declared effects, read in `before`, to the world; what changed
    /// in words and the objects put somewhere.
    fn apply(
        &mut self,
        before: &World,
        clauses: &[Clause],
        binds: &[(&'a str, Value<'a>)],
        call: &str,
        step: u32,
        span: Span,
    ) -> Result<(Vec<String>, Vec<Moved>), ExecError> {
        let program = self.program;
        let err = |fault| ExecError {
            step,
            span,
            fault: ExecFault::Effect {
                call: call.to_string(),
                fault,
            },
        };
        let lookup = |name: &str| binds.iter().find(|(n, _)| *n == name).map(|(_, v)| *v);
        let obj = |name: &str| match lookup(name) {
            Some(Value::Object(o)) => Ok(o),
            _ => Err(err(EffectFault::NotAnObject {
                name: name.to_string(),
            })),
        };
        let mut changes = Vec::new();
        for (c, predicate, args, value) in effects::facts_in_order(clauses) {
            let mut objs = Vec::with_capacity(args.len());
            for a in args {
                objs.push(obj(a)?);
            }
            let mut applies = true;
            for w in &c.when {
                // Its own buffers: the clauses are this call's, not the program's.
                applies &= truth(program, before, w, binds, &mut Scratch::default())
                    .map_err(|e| err(EffectFault::When(e.fault)))?;
            }
            if !applies {
                continue;
            }
            changes.push(self.set_fact(predicate, objs, value));
        }
        let mut moved = Vec::new();
        for (relation, subject, reference) in effects::placements(clauses) {
            let named = match lookup(relation) {
                Some(Value::Relation(r)) => r,
                _ => relation,
            };
            let Some(rel) = program.env.relation_key(named) else {
                return Err(err(EffectFault::NotARelation {
                    name: named.to_string(),
                }));
            };
            let (a, b) = (obj(subject)?, obj(reference)?);
            let position = self.put(a, rel, b, call, step, span)?;
            moved.push(Moved {
                object: a,
                relation: rel.to_string(),
                reference: b,
                position,
            });
        }
        Ok((changes, moved))
    }

    /// Make `predicate(objs)` `value` in the world (`closed` is the object's
    /// state, the others facts); the change in words (`not wiped(table)`).
    fn set_fact(&mut self, predicate: &str, objs: Vec<ObjectId>, value: bool) -> String {
        let names: Vec<&str> = objs.iter().map(|o| self.name(*o)).collect();
        let shown = format!(
            "{}{}",
            if value { "" } else { "not " },
            super::findings::fact_words(predicate, &names)
        );
        if predicate == "closed" {
            if let (Some(o), [_]) = (objs.first(), objs.as_slice()) {
                if let Some(s) = self.world.object_mut(*o) {
                    s.closed = value;
                }
            }
        } else if value {
            self.world.facts.insert((predicate.to_string(), objs));
        } else {
            self.world.facts.remove(&(predicate.to_string(), objs));
        }
        shown
    }

    /// Put `a` at the target of `rel` from `b`, landing as `place()`
    /// releases an object there; the hand and the end-effector stay.
    fn put(
        &mut self,
        a: ObjectId,
        rel: &'a str,
        b: ObjectId,
        call: &str,
        step: u32,
        span: Span,
    ) -> Result<[f64; 3], ExecError> {
        if self.world.is_held(a) {
            return Err(ExecError {
                step,
                span,
                fault: ExecFault::PutHeld {
                    call: call.to_string(),
                    object: self.name(a).to_string(),
                },
            });
        }
        let (holding, ee) = (self.world.holding, self.world.ee);
        self.world.holding = Some(a);
        if let Some(s) = self.world.object_mut(a) {
            s.held = true;
        }
        let placed = self.target(rel, b, step, span).and_then(|t| {
            self.world.ee = Some(t);
            self.place(step, span)
        });
        self.world.holding = holding;
        self.world.ee = ee;
        if let Some(s) = self.world.object_mut(a) {
            s.held = false;
        }
        match placed? {
            Event::Place { position, .. } => Ok(position),
            _ => Ok(self.world.object(a).map_or([0.0; 3], |s| s.position)),
        }
    }

    /// `getpos(o, rel)`: the relation's `target` with its reference (second)
    /// parameter bound to `o`.
    fn target(
        &mut self,
        rel: &'a str,
        o: ObjectId,
        step: u32,
        span: Span,
    ) -> Result<[f64; 3], ExecError> {
        let bad = |fault| ExecError { step, span, fault };
        let program = self.program;
        let Some(info) = program.env.relation(rel) else {
            return Err(bad(ExecFault::TargetUnknownRelation {
                relation: rel.to_string(),
            }));
        };
        let relation = || info.name.clone();
        let Some(target) = &info.target else {
            return Err(bad(ExecFault::NoTarget {
                relation: relation(),
            }));
        };
        let (Expr::Tuple(items, _), Some(subject), Some(reference)) =
            (target, info.params.first(), info.params.get(1))
        else {
            return Err(bad(ExecFault::TargetNotPoint {
                relation: relation(),
            }));
        };
        let [ex, ey, ez] = items.as_slice() else {
            return Err(bad(ExecFault::TargetNotPoint {
                relation: relation(),
            }));
        };
        self.body(o, step, span)?;
        // The subject is the object the gripper holds: a world whose targets
        // depend on it (std::longvil's `(w_ref + w_held) / 2 + 0.1`) reads
        // its extent.
        let mut bindings = vec![(reference.name.as_str(), Value::Object(o))];
        if let Some(h) = self.world.holding {
            bindings.push((subject.name.as_str(), Value::Object(h)));
        }
        let mut ev = Evaluator::new(program, &self.world, &mut self.scratch);
        let mut out = [0.0; 3];
        for (slot, e) in out.iter_mut().zip([ex, ey, ez]) {
            let v = ev.eval_with(e, &bindings).and_then(|v| match v {
                Value::Number(n) => Ok(n),
                _ => Err(super::eval::EvalError {
                    span: e.span(),
                    fault: EvalFault::CoordinateNotNumber,
                }),
            });
            *slot = match v {
                Ok(n) => n,
                Err(e) if e.unbound() == Some(subject.name.as_str()) => {
                    return Err(bad(ExecFault::TargetNeedsHeld {
                        relation: relation(),
                        subject: subject.name.clone(),
                    }))
                }
                Err(e) => {
                    return Err(bad(ExecFault::TargetEval {
                        relation: relation(),
                        object: self.name(o).to_string(),
                        fault: e.fault,
                    }))
                }
            };
        }
        Ok(out)
    }

    /// The end-effector's position, which gripper primitive `what` needs.
    fn ee(&self, what: &'static str, step: u32, span: Span) -> Result<[f64; 3], ExecError> {
        self.world.ee.ok_or(ExecError {
            step,
            span,
            fault: ExecFault::NoEndEffector { primitive: what },
        })
    }

    /// The topmost non-held object whose footprint contains (x, y) and
    /// that passes `filter` (ties: the lowest index).
    fn topmost(&self, x: f64, y: f64, filter: impl Fn(&Body<'a>) -> bool) -> Option<Body<'a>> {
        let mut best: Option<Body<'a>> = None;
        for b in bodies(self.program, &self.world) {
            if b.state.held || !b.footprint_contains(x, y) || !filter(&b) {
                continue;
            }
            if best.is_none_or(|c| b.top() > c.top()) {
                best = Some(b);
            }
        }
        best
    }

    fn pick(&mut self, step: u32, span: Span) -> Result<Event, ExecError> {
        let err = |fault| ExecError { step, span, fault };
        if let Some(h) = self.world.holding {
            return Err(err(ExecFault::HandFull {
                held: self.name(h).to_string(),
            }));
        }
        let ee = self.ee("pick", step, span)?;
        let Some(o) = self.topmost(ee[0], ee[1], |_| true) else {
            return Err(err(ExecFault::NothingToPick { at: ee }));
        };
        if !o.has("graspable") {
            return Err(err(ExecFault::NotGraspable {
                object: o.name().to_string(),
            }));
        }
        let enclosing = bodies(self.program, &self.world).find(|c| {
            let [ix, iy, _] = c.interior();
            c.id != o.id
                && !c.state.held
                && c.has("container")
                && c.state.closed
                && (o.x() - c.x()).abs() <= ix / 2.0
                && (o.y() - c.y()).abs() <= iy / 2.0
                && o.bottom() < c.top()
        });
        if let Some(c) = enclosing {
            return Err(err(ExecFault::Enclosed {
                object: o.name().to_string(),
                container: c.name().to_string(),
            }));
        }
        let half = o.size()[2] / 2.0;
        if let Some(s) = self.world.object_mut(o.id) {
            s.held = true;
            s.position = [ee[0], ee[1], ee[2] - half];
        }
        self.world.holding = Some(o.id);
        Ok(Event::Pick { object: o.id })
    }

    fn place(&mut self, step: u32, span: Span) -> Result<Event, ExecError> {
        let err = |fault| ExecError { step, span, fault };
        let Some(hid) = self.world.holding else {
            return Err(err(ExecFault::HandEmpty));
        };
        let ee = self.ee("place", step, span)?;
        let h = self.body(hid, step, span)?;
        let [tx, ty] = [ee[0], ee[1]];
        let [hx, hy, hz] = h.size();
        // The table top is the support to beat; an object must be strictly
        // higher (ties between objects: the lowest index).
        let mut best: Option<(f64, Body<'a>, bool)> = None;
        // Over a container that `h` fits, `h` may pile on anything already
        // in it (a bin of vegetables), stackable or not.
        let mut in_bin = false;
        for o in bodies(self.program, &self.world) {
            if o.state.held {
                continue;
            }
            let [sx, sy, sz] = o.size();
            let (dx, dy) = ((tx - o.x()).abs(), (ty - o.y()).abs());
            if !(dx < (hx + sx) / 2.0 - OVERLAP_EPS && dy < (hy + sy) / 2.0 - OVERLAP_EPS) {
                continue;
            }
            let [ix, iy, iz] = o.interior();
            let floor = o.has("container")
                && dx <= (ix - hx) / 2.0 + FIT_SLACK
                && dy <= (iy - hy) / 2.0 + FIT_SLACK;
            in_bin |= floor;
            let surface = if floor {
                o.bottom() + (sz - iz)
            } else {
                o.top()
            };
            if surface > best.map_or(0.0, |(s, _, _)| s) {
                best = Some((surface, o, floor));
            }
        }
        let (support_z, support) = match best {
            None => (0.0, Support::Table),
            Some((s, o, true)) => {
                if o.state.closed {
                    return Err(err(ExecFault::ClosedContainer {
                        object: h.name().to_string(),
                        container: o.name().to_string(),
                    }));
                }
                (s, Support::Into(o.id))
            }
            Some((s, o, false)) => {
                if !o.has("stackable") && !in_bin {
                    return Err(err(ExecFault::CannotCarry {
                        object: h.name().to_string(),
                        support: o.name().to_string(),
                    }));
                }
                (s, Support::On(o.id))
            }
        };
        let position = [tx, ty, support_z + hz / 2.0];
        if let Some(s) = self.world.object_mut(hid) {
            s.held = false;
            s.position = position;
        }
        self.world.holding = None;
        Ok(Event::Place {
            object: hid,
            support,
            position,
        })
    }

    fn follow(&mut self, f: FeatureId, step: u32, span: Span) -> Result<Event, ExecError> {
        let err = |fault| ExecError { step, span, fault };
        let Some(feature) = self.program.feature(f) else {
            return Err(err(ExecFault::UnknownFeature));
        };
        if let Some(h) = self.world.holding {
            return Err(err(ExecFault::FollowHolding {
                held: self.name(h).to_string(),
            }));
        }
        let count = follow_waypoint_count(&feature.path);
        if count > MAX_WAYPOINTS as f64 {
            let length: f64 = feature
                .path
                .windows(2)
                .filter_map(|s| match s {
                    [a, b] => Some((b[0] - a[0]).hypot(b[1] - a[1])),
                    _ => None,
                })
                .sum();
            return Err(err(ExecFault::FollowTooLong {
                feature: feature.name.clone(),
                waypoints: count,
                length,
            }));
        }
        let waypoints = follow_waypoints(&feature.path);
        if let Some(outside) = waypoints.iter().find_map(|p| self.outside_workspace(*p)) {
            return Err(err(ExecFault::FollowOutside {
                feature: feature.name.clone(),
                outside,
            }));
        }
        if let Some(last) = waypoints.last() {
            self.world.ee = Some(*last);
        }
        Ok(Event::Follow {
            feature: f,
            waypoints,
        })
    }

    /// Where `p` lies outside the scene's workspace (its first coordinate
    /// out of bounds), or `None` when it is inside or there is none. The
    /// bounds are inside.
    fn outside_workspace(&self, p: [f64; 3]) -> Option<Outside> {
        let (lo, hi) = self.program.workspace?;
        p.iter()
            .zip(lo.iter().zip(&hi))
            .enumerate()
            .find_map(|(axis, (v, (l, h)))| {
                let bound = if v < l {
                    Bound::Below(*l)
                } else if v > h {
                    Bound::Above(*h)
                } else {
                    return None;
                };
                Some(Outside {
                    point: p,
                    axis,
                    bound,
                })
            })
    }

    fn open_close(&mut self, open: bool, step: u32, span: Span) -> Result<Event, ExecError> {
        let what = if open { "open" } else { "close" };
        let err = |fault| ExecError { step, span, fault };
        if let Some(h) = self.world.holding {
            return Err(err(ExecFault::HandNotEmpty {
                primitive: what,
                held: self.name(h).to_string(),
            }));
        }
        let ee = self.ee(what, step, span)?;
        let Some(o) = self.topmost(ee[0], ee[1], |b| b.has("openable")) else {
            return Err(err(ExecFault::NothingToOpen {
                primitive: what,
                at: ee,
            }));
        };
        if o.state.closed != open {
            let object = o.name().to_string();
            return Err(err(if open {
                ExecFault::AlreadyOpen { object }
            } else {
                ExecFault::AlreadyClosed { object }
            }));
        }
        if let Some(s) = self.world.object_mut(o.id) {
            s.closed = !open;
        }
        Ok(if open {
            Event::Open { object: o.id }
        } else {
            Event::Close { object: o.id }
        })
    }
}
