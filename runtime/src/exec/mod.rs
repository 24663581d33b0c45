//! The symbolic executor: the reference semantics of grasp.
//!
//! [`run`] executes the code steps of a checked [`Program`] in order over a
//! concrete [`World`], deterministically, and returns a [`Trace`] of what
//! every operation did, or an [`ExecFailure`] with the trace up to the
//! failing step and an [`ExecError`] naming the code step and the span of the
//! operation (boxed: a failure carries a whole trace). The z3 verifier encodes exactly these semantics; a
//! counterexample it finds must fail here too ([`run_from`] replays one from
//! any world).
//!
//! # The world
//!
//! Frame: the robot's base frame, in metres; x away from the robot, y to its
//! left, z up; the table top is z = 0. An object's position is the centre of
//! its bounding box, `size` its extent along x, y and z. For an object o:
//! `top(o) = z(o) + size_z(o)/2`, `bottom(o) = z(o) − size_z(o)/2`,
//! `interior_*(o)` is the declared interior, or the size when there is none.
//! The footprint of o is the rectangle |x − x(o)| ≤ size_x(o)/2,
//! |y − y(o)| ≤ size_y(o)/2. [`World::initial`] puts every object at its
//! `at` (an object without one is an error naming it, at its span), with the
//! declared open/closed state, the hand empty and the end-effector (ee)
//! unset.
//!
//! # Primitive semantics
//!
//! * `getpos(o)` = the grasp point: (x(o), y(o), top(o)).
//!   `getpos(o, rel)` = the relation's `target` evaluated with the reference
//!   parameter (the second) bound to o. The first parameter is unbound in
//!   `target`; if the target mentions it, that is an error. Positions are
//!   read from the current world (a held object's position follows the
//!   gripper).
//! * `moveto(p)`: ee := p. If the program's scene has a `workspace` and p is
//!   outside it (any coordinate below the lower or above the upper corner;
//!   the bounds themselves are inside) → error.
//! * `pick()`: error if the hand holds something, or ee is unset.
//!   Candidates: objects not held whose footprint contains ee's (x, y):
//!   |ee.x − x(o)| ≤ size_x(o)/2 and |ee.y − y(o)| ≤ size_y(o)/2 (z is
//!   ignored: the gripper descends vertically). None → error "nothing to
//!   pick at (x, y)". Take the topmost candidate (largest top; ties → lowest
//!   object index). Error if it is not `graspable`, or if it lies inside a
//!   closed container c (c ≠ o, not held, flag `container`, closed, o's
//!   footprint centre within c's interior footprint — |x(o) − x(c)| ≤
//!   interior_x(c)/2 and the same in y — and bottom(o) < top(c)). Otherwise
//!   it becomes held; the held object hangs under the gripper: its position
//!   := (ee.x, ee.y, ee.z − size_z/2) and it follows every later `moveto`.
//! * `place()`: error if nothing is held or ee is unset. Target t = (ee.x,
//!   ee.y). Support candidates: non-held objects o whose footprint overlaps
//!   the held object h's footprint centred at t: |t.x − x(o)| <
//!   (size_x(h) + size_x(o))/2 and the same for y (strictly: boxes that
//!   touch do not overlap, as in the stdlib's `on_top_of`). For each candidate
//!   its surface = if o has flag `container` and h fits its interior there
//!   (|t.x − x(o)| ≤ (interior_x(o) − size_x(h))/2 + 0.005 and the same in
//!   y) then the floor bottom(o) + (size_z(o) − interior_z(o)) ("the
//!   container-floor case") else top(o). support = max(0 (the table top),
//!   all surfaces); on a tie the table wins over an object, and an object of
//!   lower index over one of higher index. h's new position = (t.x, t.y,
//!   support + size_z(h)/2); h is no longer held. Errors: the object giving
//!   the max surface (if any) is not `stackable`, it is not the
//!   container-floor case, and `h` is not over a container it fits (inside
//!   one, objects pile on whatever is already there) ("cannot carry"), or it is the container-floor case
//!   and the container is closed ("into a closed container"). Every place
//!   records which object it landed on ([`Support`]: the one giving the max
//!   surface, or the table), so the verifier can warn when a placement lands
//!   on an object the plan did not name ([`Trace::placements`]).
//! * `open()` / `close()`: error if holding something or ee is unset.
//!   Candidates: non-held objects with flag `openable` whose footprint
//!   contains ee's (x, y); the topmost (ties → lowest index); none → error;
//!   `open` on an already open one or `close` on a closed one → error; else
//!   flip `closed`.
//! * `follow(f)`: error if holding something (the camera end-effector
//!   carries nothing). The waypoints ([`follow_waypoints`]): for each
//!   segment (a, b) of f's path, with u the unit vector from a to b in the
//!   table plane, the points a, a + 0.02·u, a + 0.04·u, … (2 cm,
//!   [`arm::FOLLOW_STEP`]) that lie more than 1 mm short of b (a segment
//!   shorter than 1 mm gives a alone); then the last point of the path;
//!   consecutive equal waypoints are merged. So every corner of the path
//!   is a waypoint and no two are more than 2 cm apart. Every waypoint's z
//!   is 0.2 m ([`arm::FOLLOW_HEIGHT`]), whatever the path's z. If the
//!   scene has a `workspace`, a waypoint outside it (as for `moveto`) →
//!   error, before anything changes. Then ee := (last.x, last.y, 0.2);
//!   objects do not move. (The verifier checks statically that the path's
//!   points, at 0.2 m, lie in the workspace and in the arm's reach.)
//! * A primitive with declared semantics (any other primitive whose
//!   declaration has a `pre:` or an `effect:`, e.g. `switch_on(t: faucet) {
//!   pre: is_off(t)  effect: is_on(t), not is_off(t) }`): every `pre:` is
//!   evaluated with the parameters bound to the call's arguments; a false
//!   one → error. Then the effects of the fragment `ir::effects` apply, all
//!   read in the world before the call: negated facts are removed, then
//!   facts added (a conditional one only when its condition held before);
//!   `closed(o)` sets the open/closed state; a placement `r(a, b)` puts `a`
//!   at r's target from `b`, landing exactly as `place()` releases a held
//!   object there (error if `a` is held; the hand and the end-effector do
//!   not change). An effect outside the fragment → error. On an error the
//!   world is as before the call.
//! * Any other primitive (declared without `pre:` or `effect:`, e.g.
//!   `wipe()`): no state change; the trace says it declares no effect. A
//!   position it returns is opaque: a `moveto` to it is an error.
//!
//! The world's state predicates (declared without a definition, other than
//! `holding` and `closed`) are a set of true facts ([`World::facts`]): at
//! the start those the scene names on its objects.
//!
//! Every check happens before any change: a failing operation leaves the
//! world as it was.
//!
//! # Formulas
//!
//! [`eval_bool`] / [`eval_num`] evaluate the formula language concretely:
//! the intrinsics x/y/z/size_*/interior_*/top/bottom/abs/min/max;
//! `holding(o)` and `closed(o)` read the world; kind flags (`stackable(o)`)
//! read the object's flags; a relation (by name or alias) is its `holds`
//! with the first parameter bound to the first argument and the second to
//! the second — and false when either object is held (a held object is in no
//! relation); defined predicates evaluate their definition (nesting of
//! predicates and relations is limited to [`MAX_DEPTH`] = 64 levels, deeper
//! is an error); quantifiers range over all objects, held ones included (or
//! over the objects of a kind, `forall c: box.`); variables of type relation
//! can be called as predicates (`r(o, ref)`). A predicate without a
//! definition other than `holding` and `closed` is a state predicate: true
//! exactly when its fact is in [`World::facts`].
//!
//! # Derived state
//!
//! [`facts`] lists what holds in a world in the user's terms, sorted;
//! [`final_state_json`] is the stable JSON form of a world; [`render_trace`]
//! the readable trace.

mod error;
mod eval;
mod findings;
mod machine;
mod state;
mod trace;

pub use error::{ErrorKind, ExecError, ExecFailure};
pub use eval::{eval, eval_bool, eval_num, relation_holds, Value, MAX_DEPTH};
pub use findings::{
    Bound, Deviation, EffectFault, EvalFault, ExecFault, Outside, Relation, ValueKind,
};
pub use grasp_compiler::ir::arm;
pub use machine::{follow_waypoint_count, follow_waypoints, FIT_SLACK, MAX_WAYPOINTS, OVERLAP_EPS};
pub use state::{initial_facts, ObjectState, World};
pub use trace::{Event, Moved, OpTrace, Placement, StepTrace, Support, Trace};

use eval::{Evaluator, Scratch};
use grasp_compiler::ir::effects::{self, BUILTIN_ACTIONS};
use grasp_compiler::ir::{Arg, ObjectId, Program};
use grasp_compiler::resolve::ActionSpace;
use machine::Machine;
use serde_json::{json, Map, Value as Json};
use std::fmt::Write as _;

/// Run every code step of `program` from its initial world.
pub fn run(program: &Program) -> Result<Trace, Box<ExecFailure>> {
    match World::initial(program) {
        Ok(world) => run_from(program, world),
        Err(error) => {
            // The world as far as the scene gives it (objects without a
            // position at the origin), so the failure still has one.
            let world = World {
                objects: program
                    .objects
                    .iter()
                    .map(|o| ObjectState {
                        position: o.at.unwrap_or([0.0; 3]),
                        closed: o.closed,
                        held: false,
                    })
                    .collect(),
                ee: None,
                holding: None,
                facts: state::initial_facts(program),
            };
            Err(Box::new(ExecFailure {
                trace: Trace {
                    steps: Vec::new(),
                    final_world: world,
                },
                failed_step: None,
                error,
            }))
        }
    }
}

/// Run every code step of `program` from `world` (which must have one
/// state per object of the program).
pub fn run_from(program: &Program, world: World) -> Result<Trace, Box<ExecFailure>> {
    let mut m = Machine::new(program, world);
    let mut steps = Vec::with_capacity(program.code.len());
    for step in &program.code {
        let mut ops = Vec::with_capacity(step.ops.len());
        for op in &step.ops {
            match m.exec(op, step.number) {
                Ok(event) => ops.push(OpTrace {
                    span: op.span(),
                    event,
                }),
                Err(error) => {
                    let failed = StepTrace {
                        number: step.number,
                        span: step.span,
                        ops,
                        world_after: m.world.clone(),
                    };
                    return Err(Box::new(ExecFailure {
                        trace: Trace {
                            steps,
                            final_world: m.world,
                        },
                        failed_step: Some(failed),
                        error,
                    }));
                }
            }
        }
        steps.push(StepTrace {
            number: step.number,
            span: step.span,
            ops,
            world_after: m.world.clone(),
        });
    }
    Ok(Trace {
        steps,
        final_world: m.world,
    })
}

/// Run `ops` (as code step `step`) from `world`, which must have one state
/// per object of `program`: the world after them and each op's event, or
/// the first error. The executor's semantics for code that is not in the
/// program — a tool's own ops (the suite generator tries each placement so).
pub fn apply(
    program: &Program,
    world: World,
    ops: &[grasp_compiler::ir::Op],
    step: u32,
) -> Result<(World, Vec<Event>), ExecError> {
    let mut m = Machine::new(program, world);
    let mut events = Vec::with_capacity(ops.len());
    for op in ops {
        events.push(m.exec(op, step)?);
    }
    Ok((m.world, events))
}

/// A plan step whose effect the run did not bring about.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanDeviation {
    /// The plan step's number (the code step with that number carries it out).
    pub step: u32,
    /// The plan action's name: `pick`, `place`, `open`, `close` or a declared action.
    pub action: String,
    /// The plan step's span in the source.
    pub span: grasp_compiler::source::Span,
    /// What the code left otherwise.
    pub deviation: Deviation,
}

impl PlanDeviation {
    /// What the code left otherwise, in words, starting `step N:`.
    pub fn message(&self) -> String {
        format!("step {}: {}", self.step, self.deviation.message())
    }

    /// As the finding `grasp run` reports (and the Python package): a
    /// wrong object for a `pick`, a wrong placement for a `place`, wrong
    /// primitives otherwise, at the plan step.
    pub fn diagnostic(self) -> grasp_compiler::diagnostic::Diagnostic {
        use grasp_compiler::codes::Code;
        let code = match self.action.as_str() {
            "pick" => Code::WrongObject,
            "place" => Code::WrongPlacement,
            _ => Code::WrongPrimitives,
        };
        grasp_compiler::diagnostic::Diagnostic::new(code, self.span, self.message())
            .with_label("the plan step's effect does not hold")
            .with_help("the run ended in another state than the plan describes")
    }
}

/// The plan steps whose effect does not hold after their code ran: a `pick`
/// that does not hold its object, a `place` that leaves the object held or
/// not in the plan's relation, an `open`/`close` that leaves the state, a
/// declared action whose effects (on the facts, open/closed states, the
/// hand, and the relations it puts objects in) are not what its code left,
/// or whose code changed facts its effect does not mention. A
/// run that exits cleanly but ends where the plan does not is a finding,
/// not a success (`grasp run --unchecked` on a program that fails
/// verification).
pub fn plan_deviations(program: &Program, trace: &Trace) -> Vec<PlanDeviation> {
    let mut out = Vec::new();
    let initial = World::initial(program).ok();
    for step in &program.plan {
        let Some(st) = trace.step(step.number) else {
            continue;
        };
        // The world before the step's code: the previous code step's.
        let before = trace
            .steps
            .iter()
            .take_while(|s| s.number != step.number)
            .last()
            .map(|s| &s.world_after)
            .or(initial.as_ref());
        if let Some(deviation) = step_deviation(program, step, before, &st.world_after) {
            out.push(PlanDeviation {
                step: step.number,
                action: step.action.clone(),
                span: step.span,
                deviation,
            });
        }
    }
    out
}

/// What plan step `step` left otherwise than it says, with the world
/// `before` its code (when known) and `after` it.
fn step_deviation(
    program: &Program,
    step: &grasp_compiler::ir::PlanStep,
    before: Option<&World>,
    w: &World,
) -> Option<Deviation> {
    let name = |o: ObjectId| program.object_name(o).to_string();
    match step.action.as_str() {
        a if !BUILTIN_ACTIONS.contains(&a) => {
            before.and_then(|before| declared_deviation(program, step, before, w))
        }
        "pick" => step
            .object(0)
            .filter(|o| w.holding != Some(*o))
            .map(|o| Deviation::NotHolding { object: name(o) }),
        "place" => match (step.object(0), step.relation(), step.object(2)) {
            (Some(o), _, _) if w.holding == Some(o) => {
                Some(Deviation::StillHolding { object: name(o) })
            }
            (Some(o), Some(r), Some(rf)) => relation_deviation(program, w, r, o, rf),
            _ => None,
        },
        "open" | "close" => step
            .object(0)
            .filter(|o| w.is_closed(*o) != (step.action == "close"))
            .map(|o| Deviation::Left {
                object: name(o),
                closed: w.is_closed(o),
            }),
        _ => None,
    }
}

/// `Some` when relation `r` does not hold (or cannot be evaluated) between
/// `o` and `rf` in `w`.
fn relation_deviation(
    program: &Program,
    w: &World,
    r: &str,
    o: ObjectId,
    rf: ObjectId,
) -> Option<Deviation> {
    let fact = || Relation {
        relation: r.to_string(),
        object: program.object_name(o).to_string(),
        reference: program.object_name(rf).to_string(),
    };
    match eval::relation_truth(program, w, r, o, rf) {
        Ok(true) => None,
        Ok(false) => Some(Deviation::NotInRelation(fact())),
        Err(e) => Some(Deviation::Unevaluable {
            fact: fact(),
            fault: e.fault,
        }),
    }
}

/// A declared action's step, read for [`declared_deviation`]: its
/// parameters' values and the facts its effects set.
struct DeclaredStep<'p> {
    binds: Vec<(&'p str, Value<'p>)>,
    clauses: Vec<effects::Clause>,
}

impl<'p> DeclaredStep<'p> {
    /// The step's action, its parameters bound to the step's arguments;
    /// `None` for an action without declared effects grasp can read.
    fn new(program: &'p Program, step: &'p grasp_compiler::ir::PlanStep) -> Option<Self> {
        let action = program.env.action(ActionSpace::Plan, &step.action)?;
        let clauses = effects::clauses(&program.env, &action.params, &action.effect).ok()?;
        let mut binds = Vec::new();
        for (param, arg) in action.params.iter().zip(&step.args) {
            match arg {
                Arg::Object(o) => binds.push((param.name.as_str(), Value::Object(*o))),
                Arg::Relation(r) => binds.push((param.name.as_str(), Value::Relation(r.as_str()))),
                Arg::Feature(_) => {}
            }
        }
        Some(DeclaredStep { binds, clauses })
    }

    /// The object parameter `n` is bound to.
    fn obj(&self, n: &str) -> Option<ObjectId> {
        self.binds.iter().find_map(|(b, v)| match v {
            Value::Object(o) if *b == n => Some(*o),
            _ => None,
        })
    }

    /// The facts the effects set in `before` (those whose conditions hold
    /// there), deletions before additions, the last word on a fact kept.
    fn expected(
        &self,
        program: &Program,
        before: &World,
    ) -> Option<Vec<(String, Vec<ObjectId>, bool)>> {
        let mut expected: Vec<(String, Vec<ObjectId>, bool)> = Vec::new();
        for (c, predicate, args, value) in effects::facts_in_order(&self.clauses) {
            let applies = c
                .when
                .iter()
                .all(|w| eval_bool(program, before, w, &self.binds).unwrap_or(false));
            if !applies {
                continue;
            }
            let objs: Vec<ObjectId> = args.iter().map(|a| self.obj(a)).collect::<Option<_>>()?;
            expected.retain(|(p, a, _)| !(p == predicate && *a == objs));
            expected.push((predicate.to_string(), objs, value));
        }
        Some(expected)
    }
}

/// What a declared action's step leaves otherwise than its effects say:
/// a fact its effect sets that does not hold (or the other way round), or
/// an object it puts somewhere that is not in that relation.
fn declared_deviation(
    program: &Program,
    step: &grasp_compiler::ir::PlanStep,
    before: &World,
    after: &World,
) -> Option<Deviation> {
    let declared = DeclaredStep::new(program, step)?;
    let expected = declared.expected(program, before)?;
    // Every fact as the effects leave it, the rest as before (the frame).
    let mut want_facts = before.facts.clone();
    let mut want_closed: Vec<bool> = before.objects.iter().map(|o| o.closed).collect();
    for (predicate, objs, value) in &expected {
        if predicate == "closed" {
            if let Some(c) = objs.first().and_then(|o| want_closed.get_mut(o.0)) {
                *c = *value;
            }
        } else if *value {
            want_facts.insert((predicate.clone(), objs.clone()));
        } else {
            want_facts.remove(&(predicate.clone(), objs.clone()));
        }
    }
    let action = || step.action.clone();
    let fact = |(predicate, objs): &(String, Vec<ObjectId>), holds: bool| Deviation::Fact {
        predicate: predicate.clone(),
        objects: objs
            .iter()
            .map(|o| program.object_name(*o).to_string())
            .collect(),
        holds,
        action: action(),
        set: expected.iter().any(|(p, a, _)| p == predicate && a == objs),
    };
    // What the action makes true first: that is what the code missed.
    if let Some(f) = want_facts.difference(&after.facts).next() {
        return Some(fact(f, false));
    }
    if let Some(f) = after.facts.difference(&want_facts).next() {
        return Some(fact(f, true));
    }
    for (i, (o, want)) in after.objects.iter().zip(&want_closed).enumerate() {
        if o.closed != *want {
            return Some(Deviation::Closed {
                object: program.object_name(ObjectId(i)).to_string(),
                closed: o.closed,
                action: action(),
            });
        }
    }
    if after.holding != before.holding {
        return Some(Deviation::Hand {
            holds: after.holding.map(|h| program.object_name(h).to_string()),
            action: action(),
        });
    }
    for (relation, subject, reference) in effects::placements(&declared.clauses) {
        let rel = declared
            .binds
            .iter()
            .find_map(|(b, v)| match v {
                Value::Relation(r) if *b == relation => Some(*r),
                _ => None,
            })
            .unwrap_or(relation);
        let (a, b) = (declared.obj(subject)?, declared.obj(reference)?);
        if !relation_holds(program, after, rel, a, b).unwrap_or(false) {
            return Some(Deviation::NotInRelation(Relation {
                relation: rel.to_string(),
                object: program.object_name(a).to_string(),
                reference: program.object_name(b).to_string(),
            }));
        }
    }
    None
}

/// The facts of `world`, sorted: every relation (canonical names, not
/// aliases) for every ordered pair of distinct non-held objects where it
/// holds — `on_top_of(red cylinder, blue hexagonalprism)`, with the objects'
/// names as the source writes them — and the true `holding(x)` and
/// `closed(x)`. A relation without `holds:`, or whose `holds:` cannot be
/// evaluated, contributes no fact.
pub fn facts(program: &Program, world: &World) -> Vec<String> {
    let mut out = Vec::new();
    let mut scratch = Scratch::default();
    let mut ev = Evaluator::new(program, world, &mut scratch);
    let n = program.objects.len().min(world.objects.len());
    for (name, rel) in &program.env.relations {
        if rel.holds.is_none() {
            continue;
        }
        for a in (0..n).map(ObjectId).filter(|a| !world.is_held(*a)) {
            for b in (0..n)
                .map(ObjectId)
                .filter(|b| *b != a && !world.is_held(*b))
            {
                if ev.relation(name, a, b, rel.span).unwrap_or(false) {
                    out.push(format!(
                        "{name}({}, {})",
                        program.object_name(a),
                        program.object_name(b)
                    ));
                }
            }
        }
    }
    if let Some(h) = world.holding {
        out.push(format!("holding({})", program.object_name(h)));
    }
    for (i, s) in world.objects.iter().enumerate().take(n) {
        if s.closed {
            out.push(format!("closed({})", program.object_name(ObjectId(i))));
        }
    }
    for (predicate, objs) in &world.facts {
        let names: Vec<&str> = objs.iter().map(|o| program.object_name(*o)).collect();
        out.push(findings::fact_words(predicate, &names));
    }
    out.sort();
    out
}

/// Rounded to 1e-6 (and −0 made 0), so the output is stable.
fn round6(v: f64) -> f64 {
    (v * 1e6).round() / 1e6 + 0.0
}

/// `{"facts": [..], "objects": {name: {"position": [x, y, z], "open":
/// bool|null}}, "holding": name|null}`; `open` is null for objects that are
/// not openable, positions are rounded to 1e-6.
pub fn final_state_json(program: &Program, world: &World) -> Json {
    let mut objects = Map::new();
    for (o, s) in program.objects.iter().zip(&world.objects) {
        let open = if o.flags.contains("openable") {
            Json::Bool(!s.closed)
        } else {
            Json::Null
        };
        objects.insert(
            o.name.clone(),
            json!({
                "position": s.position.map(round6),
                "open": open,
            }),
        );
    }
    json!({
        "facts": facts(program, world),
        "objects": objects,
        "holding": world.holding.map(|h| program.object_name(h)),
    })
}

fn render_facts(out: &mut String, program: &Program, world: &World) {
    let fs = facts(program, world);
    if fs.is_empty() {
        out.push_str("    (no facts)\n");
    }
    for f in fs {
        let _ = writeln!(out, "    {f}");
    }
}

/// The trace step by step ("step 1: pick `green cuboid`" with its
/// operations indented), then the facts of the final state.
pub fn render_trace(program: &Program, trace: &Trace) -> String {
    let mut out = String::new();
    for s in &trace.steps {
        trace::render_step(&mut out, program, s);
    }
    out.push_str("final state:\n");
    render_facts(&mut out, program, &trace.final_world);
    out
}

/// The completed steps, the operations of the failing step that ran, the
/// error, and the facts of the world when it happened.
pub fn render_failure(program: &Program, failure: &ExecFailure) -> String {
    let mut out = String::new();
    for s in &failure.trace.steps {
        trace::render_step(&mut out, program, s);
    }
    if let Some(s) = &failure.failed_step {
        let _ = writeln!(out, "step {}: failed", s.number);
        for op in &s.ops {
            let _ = writeln!(out, "    {}", op.describe(program));
        }
    }
    let _ = writeln!(out, "error: {}", failure.error.message());
    out.push_str("state at the error:\n");
    render_facts(&mut out, program, &failure.trace.final_world);
    out
}
