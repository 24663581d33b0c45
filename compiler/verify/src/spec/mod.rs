//! A demonstration as the specification of a plan (`grasp check TASK --demo
//! DEMO`, or a `demo` beside a `plan` in one file): E07xx, and E0605 for a
//! demonstration that does not start from the task's scene.
//!
//! A demonstration is a record of one run, in the task's own scene. So the
//! plan is compared with it in that scene: the plan's ideal states (as the
//! verifier makes them, `plan::SceneStates`) evaluated exactly at the scene's
//! positions, no solver.
//!
//! **Reading a fact in the world.** A demonstration's fact (`is_left_of(corn,
//! carrot)`) is read through the world's definitions of the demonstration
//! vocabulary (`std::tabletop` defines `is_left_of(a, b) = left(a, b)`, …),
//! trying each of its forms by the vocabulary's axioms (converses,
//! synonyms: [`grasp_compiler::ir::facts`], the definition `grasp eval demos` uses
//! too). Entities are the scene's objects by name, as grasp compares names.
//! A state predicate (declared without a definition) has a meaning when the
//! program models it: the scene names it on an object, or an effect of an
//! action its plan uses or of a primitive its code calls sets it
//! ([`grasp_compiler::ir::effects::modelled_state`]). A fact whose predicate has no
//! meaning in the world, or that names an entity that is not an object, is
//! not compared (one W0701 lists them).
//!
//! **Alignment.** The demonstration's timesteps with an action are aligned
//! with the plan's steps by edit distance. A timestep *corresponds* to a
//! step when the step brings about the action's effect on the hand and the
//! objects' states (its declared effects of one object or none, as the
//! world reads them: `pick_up(x)` makes `human_is_holding(x)` true) and the
//! action's first entity is the step's first object; an action with no such
//! effect corresponds to a step of the same name on the same first object.
//! A pair that does not correspond is E0701, a timestep with no step E0703
//! (the plan skips what the human did), a step with no timestep E0704.
//!
//! **States.** Before each corresponding step (after the one before it),
//! every fact the timestep's `start:` observes, and after the step every
//! fact its `end:` observes (and the spatial part of its action's effect, such as
//! `place_down_at(x, y)`'s `is_on_top_of(x, y)`) must hold in the plan's
//! state: open world, so a fact the demonstration does not state is no
//! error; the world's state decides every fact it can express, so "entail"
//! and "never contradict" are one test — up to [`BOUNDARY`]: a fact the
//! plan's state misses by less than 1 mm (an object on the diagonal between
//! `left` and `behind`) is not contradicted. One E0702 per step names the first
//! contradicted fact in words, the others as labels. A timestep without an
//! action is compared with the state at its place in the alignment; a
//! demonstration with no actions at all (a Demo2Code trace of states) is
//! not aligned: its last state is compared with the plan's final state, and
//! W0701 says the others were not.
//!
//! **Noise.** A fact a model dropped is no error (open world); synonyms and
//! converses are read as the same fact; a wrong fact is an error at its
//! step — grasp cannot tell a wrong observation from a wrong plan, and says
//! which fact disagrees so a reader can.

mod findings;

pub use findings::{ActionAt, Contradicted, SpecFinding, StepAt};

use crate::plan::SceneStates;
use grasp_compiler::ir::facts::{self, Equivalences, FactKey};
use grasp_compiler::ir::{Arg, Demo, DemoStep, Fact, PlanStep, Program};
use grasp_compiler::resolve::ActionSpace;
use grasp_compiler::source::Span;
use grasp_compiler::syntax::ast::{name_key, Expr, UnOp};
use std::collections::BTreeMap;

/// How far (metres) a plan's state may be from the boundary of an observed
/// fact and the fact still not be contradicted. LongVIL's targets put
/// objects exactly on the diagonals of its direction cones (a `left` target
/// 0.1 m plus the half-widths from a reference whose `behind` target is as
/// far), where a strict `<` is decided by rounding; an observation cannot
/// tell such a fact either way.
pub const BOUNDARY: f64 = 0.001;

/// The findings of comparing a plan with a demonstration.
#[derive(Debug, Clone, Default)]
pub struct SpecReport {
    /// Where the plan and the demonstration differ (E0605, E07xx), and W0701 for what was
    /// not compared; [`SpecFinding::diagnostic`] words each.
    pub findings: Vec<SpecFinding>,
    /// Facts compared with a plan state.
    pub compared: usize,
    /// Facts not compared (no meaning in the world, or not about objects).
    pub ignored: usize,
}

/// A fact read in the world: the world's predicate and the objects.
#[derive(Debug, Clone, PartialEq)]
struct Lit {
    negated: bool,
    predicate: String,
    objects: Vec<usize>,
}

struct Reader<'a, 'p> {
    p: &'p Program,
    states: &'a SceneStates<'p>,
    eq: Equivalences,
    /// Object name key → index.
    objects: BTreeMap<String, usize>,
    /// The state predicates the program models (`ir::effects::modelled_state`).
    modelled: std::collections::BTreeSet<String>,
}

impl Reader<'_, '_> {
    fn object(&self, entity: &str) -> Option<usize> {
        self.objects.get(&name_key(&entity.to_lowercase())).copied()
    }

    /// The fact in the world, or why it has no meaning there.
    fn read(&self, k: &FactKey) -> Result<Lit, String> {
        let objects: Option<Vec<usize>> = k.2.iter().map(|e| self.object(e)).collect();
        let Some(objects) = objects else {
            let missing: Vec<&String> = k.2.iter().filter(|e| self.object(e).is_none()).collect();
            return Err(format!(
                "{} not an object of the scene",
                missing
                    .iter()
                    .map(|m| format!("`{m}`"))
                    .collect::<Vec<_>>()
                    .join(" and ")
                    + if missing.len() == 1 { " is" } else { " are" }
            ));
        };
        let forms = self.eq.forms_of(k.clone());
        // The fact as written first, then its other forms.
        let ordered = std::iter::once(k.clone()).chain(forms.into_iter().filter(|f| f != k));
        for f in ordered {
            let objects: Option<Vec<usize>> = f.2.iter().map(|e| self.object(e)).collect();
            let Some(objects) = objects else { continue };
            if self.meaningful(&f.1, objects.len()) {
                return Ok(Lit {
                    negated: f.0,
                    predicate: f.1,
                    objects,
                });
            }
        }
        let _ = objects;
        Err(format!("`{}` has no meaning in this world", k.1))
    }

    /// Whether the world gives `name` of `arity` a meaning the plan's
    /// states can be asked about.
    fn meaningful(&self, name: &str, arity: usize) -> bool {
        let env = &self.p.env;
        if let Some(pred) = env.predicates.get(name) {
            return pred.params.len() == arity
                && (pred.definition.is_some()
                    || matches!(name, "holding" | "closed")
                    || self.modelled.contains(name));
        }
        env.relation(name).is_some_and(|r| r.params.len() == arity)
    }

    /// The facts read in the world, each with its text and span; those
    /// with no meaning there go to `ignored`, with why.
    fn observe(
        &self,
        given: &[Fact],
        ignored: &mut Vec<(Span, String)>,
    ) -> Vec<(Lit, String, Span)> {
        let mut out = Vec::new();
        for f in given {
            match self.read(&facts::key(f)) {
                Ok(lit) => out.push((lit, facts::show(f), f.span)),
                Err(why) => ignored.push((f.span, format!("`{}`: {why}", facts::show(f)))),
            }
        }
        out
    }

    fn holds(&self, k: usize, lit: &Lit) -> Result<bool, String> {
        self.states
            .holds(k, &lit.predicate, &lit.objects)
            .map(|v| v != lit.negated)
    }

    /// Whether the plan's state after `k` steps contradicts the observed
    /// `lit` by more than [`BOUNDARY`]: a fact at the boundary of its
    /// relation is not contradicted either way.
    fn contradicts(&self, k: usize, lit: &Lit) -> bool {
        let slack = if lit.negated { -BOUNDARY } else { BOUNDARY };
        self.states
            .holds_with(k, &lit.predicate, &lit.objects, Some(slack))
            .is_ok_and(|v| v == lit.negated)
    }
}

/// A demonstration action's effects, as facts about its entities.
fn action_effects(dp: &Program, action: &Fact) -> Option<Vec<FactKey>> {
    let info = dp
        .env
        .action(ActionSpace::Demo, &action.predicate)
        .or_else(|| {
            dp.env
                .action(ActionSpace::Demo, &action.predicate.to_lowercase())
        })?;
    if info.params.len() != action.args.len() {
        return None;
    }
    let bind: BTreeMap<&str, &str> = info
        .params
        .iter()
        .map(|p| p.name.as_str())
        .zip(action.args.iter().map(String::as_str))
        .collect();
    let mut out = Vec::new();
    for e in &info.effect {
        let (negated, atom) = match e {
            Expr::Unary {
                op: UnOp::Not,
                operand,
                ..
            } => (true, &**operand),
            other => (false, other),
        };
        let Expr::Call { callee, args, .. } = atom else {
            continue;
        };
        let entities: Option<Vec<String>> = args
            .iter()
            .map(|a| match a {
                Expr::Var(v) => bind.get(v.name.as_str()).map(|s| s.to_string()),
                _ => None,
            })
            .collect();
        let Some(entities) = entities else { continue };
        let f = Fact {
            negated,
            predicate: callee.name.clone(),
            args: entities,
            span: action.span,
        };
        out.push(facts::key(&f));
    }
    Some(out)
}

/// A timestep with an action, ready to align.
struct Act<'d> {
    step: &'d DemoStep,
    action: &'d Fact,
    /// Effects of one object or none (the hand, an object's state), read
    /// in the world.
    changes: Vec<Lit>,
    /// Effects relating objects (where the action put something).
    spatial: Vec<(Lit, String)>,
}

/// A demonstrated action as a finding names it.
fn action_at(act: &Act<'_>) -> ActionAt {
    ActionAt {
        span: act.action.span,
        shown: facts::show(act.action),
        timestep: act.step.number,
    }
}

/// The first object a plan step acts on.
fn first_object(step: &PlanStep) -> Option<usize> {
    step.args.iter().find_map(|a| match a {
        Arg::Object(o) => Some(o.0),
        _ => None,
    })
}

/// A plan step in words: `place corn left carrot`.
fn show_step(p: &Program, step: &PlanStep) -> String {
    let mut parts = vec![step.action.clone()];
    for a in &step.args {
        parts.push(match a {
            Arg::Object(o) => p.object_name(*o).to_string(),
            Arg::Relation(r) => r.clone(),
            Arg::Feature(f) => p.feature_name(*f).to_string(),
        });
    }
    parts.join(" ")
}

/// A spatial predicate of the demonstration vocabulary in words, when it
/// has the `is_…_of` shape: `is_left_of` → "left of".
fn relation_words(predicate: &str) -> Option<String> {
    let words = predicate.strip_prefix("is_")?;
    let words = words.replace('_', " ");
    Some(words)
}

/// The pairs of the alignment: (plan step, timestep), either side absent.
type Pairs = Vec<(Option<usize>, Option<usize>)>;

/// Edit-distance alignment: a correspondence costs 0, a substitution 1,
/// a skipped step or timestep 1. Ties prefer, in order, a match, a
/// substitution, a skipped plan step.
fn align(n: usize, m: usize, corresponds: &dyn Fn(usize, usize) -> bool) -> Pairs {
    let mut cost = vec![vec![0usize; m + 1]; n + 1];
    for (i, row) in cost.iter_mut().enumerate() {
        if let Some(c) = row.first_mut() {
            *c = i;
        }
    }
    if let Some(row) = cost.first_mut() {
        for (j, c) in row.iter_mut().enumerate() {
            *c = j;
        }
    }
    let at = |c: &Vec<Vec<usize>>, i: usize, j: usize| c.get(i).and_then(|r| r.get(j)).copied();
    let mut same = vec![vec![false; m]; n];
    for (i, row) in same.iter_mut().enumerate() {
        for (j, s) in row.iter_mut().enumerate() {
            *s = corresponds(i, j);
        }
    }
    let is_same = |i: usize, j: usize| same.get(i).and_then(|r| r.get(j)).copied() == Some(true);
    for i in 1..=n {
        for j in 1..=m {
            let diag = at(&cost, i - 1, j - 1).unwrap_or(0) + usize::from(!is_same(i - 1, j - 1));
            let up = at(&cost, i - 1, j).unwrap_or(0) + 1;
            let left = at(&cost, i, j - 1).unwrap_or(0) + 1;
            if let Some(c) = cost.get_mut(i).and_then(|r| r.get_mut(j)) {
                *c = diag.min(up).min(left);
            }
        }
    }
    let mut pairs = Vec::new();
    let (mut i, mut j) = (n, m);
    while i > 0 || j > 0 {
        let here = at(&cost, i, j).unwrap_or(0);
        if i > 0 && j > 0 {
            let d = at(&cost, i - 1, j - 1).unwrap_or(0) + usize::from(!is_same(i - 1, j - 1));
            if d == here {
                pairs.push((Some(i - 1), Some(j - 1)));
                i -= 1;
                j -= 1;
                continue;
            }
        }
        if i > 0 && at(&cost, i - 1, j).map(|c| c + 1) == Some(here) {
            pairs.push((Some(i - 1), None));
            i -= 1;
        } else {
            pairs.push((None, Some(j - 1)));
            j = j.saturating_sub(1);
        }
    }
    pairs.reverse();
    pairs
}

/// Compare the plan of `p` with the demonstration `demo` of `dp` (the
/// program the demonstration was read in; for a `demo` in the task's own
/// file, `p` itself).
pub fn check_against_demo(p: &Program, dp: &Program, demo: &Demo) -> SpecReport {
    let mut report = SpecReport::default();
    if p.plan.is_empty() {
        return report;
    }
    let scene = SceneStates::scene(p);
    let Some(states) = scene.as_ref().and_then(|scene| SceneStates::new(p, scene)) else {
        report
            .findings
            .push(SpecFinding::NoScene { demo: demo.span });
        return report;
    };
    let reader = Reader {
        p,
        states: &states,
        eq: Equivalences::of(&dp.env),
        objects: p
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| (name_key(&o.name.to_lowercase()), i))
            .collect(),
        modelled: grasp_compiler::ir::effects::modelled_state(p),
    };
    let mut ignored: Vec<(Span, String)> = Vec::new();
    if scene_mismatch(p, &reader, demo, &mut report, &mut ignored) {
        return report;
    }

    // Plan steps the ideal execution reaches.
    let steps: Vec<&PlanStep> = p.plan.iter().take(states.steps()).collect();
    if let Some((k, why)) = states.stopped() {
        if let Some(step) = p.plan.get(*k) {
            report.findings.push(SpecFinding::ComparedBefore {
                step: StepAt::of(step),
                why: why.clone(),
            });
        }
    }

    let acts = demo_acts(dp, &reader, demo);
    // A demonstration of states alone (a Demo2Code trace) says nothing of
    // which step is which: only its last state is compared, with the plan's
    // final one.
    let pairs = if acts.is_empty() {
        Vec::new()
    } else {
        align(steps.len(), acts.len(), &|i, j| {
            corresponds(&reader, &steps, &acts, i, j)
        })
    };

    let aligned = (steps.as_slice(), acts.as_slice(), &pairs);
    compare_aligned(p, &reader, aligned, &mut report, &mut ignored);
    let not_placed = compare_states(&reader, demo, aligned, &mut report, &mut ignored);
    not_compared(demo, not_placed, &ignored, &mut report);
    report
}

/// E0605 when the demonstration's first state contradicts the task's scene
/// (then it is not used, and `true` is returned); its facts are counted
/// as compared, or as ignored with why.
fn scene_mismatch(
    p: &Program,
    reader: &Reader<'_, '_>,
    demo: &Demo,
    report: &mut SpecReport,
    ignored: &mut Vec<(Span, String)>,
) -> bool {
    // The first state is the scene's (E0605: not the same scene).
    if let Some(first) = demo.steps.first() {
        let mut clashes = Vec::new();
        for f in &first.start {
            match reader.read(&facts::key(f)) {
                Ok(lit) => {
                    report.compared += 1;
                    if reader.contradicts(0, &lit) {
                        clashes.push((f, lit));
                    }
                }
                Err(why) => ignored.push((f.span, format!("`{}`: {why}", facts::show(f)))),
            }
        }
        if let Some(((f, lit), rest)) = clashes.split_first() {
            report.findings.push(SpecFinding::SceneMismatch {
                fact: (f.span, facts::show(f)),
                others: rest.iter().map(|(r, _)| r.span).collect(),
                objects: lit
                    .objects
                    .iter()
                    .filter_map(|&o| p.objects.get(o).map(|obj| obj.span))
                    .collect(),
            });
            return true;
        }
    }
    false
}

/// The demonstration's timesteps with an action, in order, with what each
/// action changes in the world's words.
fn demo_acts<'d>(dp: &Program, reader: &Reader<'_, '_>, demo: &'d Demo) -> Vec<Act<'d>> {
    // Timesteps with an action, in order.
    let mut acts: Vec<Act<'d>> = Vec::new();
    for s in &demo.steps {
        let Some(action) = &s.action else { continue };
        let mut act = Act {
            step: s,
            action,
            changes: Vec::new(),
            spatial: Vec::new(),
        };
        for k in action_effects(dp, action).unwrap_or_default() {
            let Ok(lit) = reader.read(&k) else { continue };
            if lit.objects.len() >= 2 {
                let shown = format!(
                    "{}{}({})",
                    if k.0 { "not " } else { "" },
                    k.1,
                    k.2.join(", ")
                );
                act.spatial.push((lit, shown));
            } else {
                act.changes.push(lit);
            }
        }
        acts.push(act);
    }
    acts
}

/// Whether plan step `i` and demonstrated action `j` are the same step:
/// the same first object, and the action's changes made by the step (or,
/// for an action without modelled changes, the same action's name).
fn corresponds(
    reader: &Reader<'_, '_>,
    steps: &[&PlanStep],
    acts: &[Act<'_>],
    i: usize,
    j: usize,
) -> bool {
    let (Some(step), Some(act)) = (steps.get(i), acts.get(j)) else {
        return false;
    };
    let first = act.action.args.first().and_then(|e| reader.object(e));
    if first.is_some() && first != first_object(step) {
        return false;
    }
    if act.changes.is_empty() {
        return act.action.predicate.eq_ignore_ascii_case(&step.action) && first.is_some();
    }
    let after = act
        .changes
        .iter()
        .all(|l| reader.holds(i + 1, l) == Ok(true));
    let changed = act.changes.iter().any(|l| reader.holds(i, l) == Ok(false));
    after && changed
}

/// The aligned plan steps and demonstrated actions compared (`pairs`):
/// a pair whose action is not the step's (E0701), the states around a
/// matched pair (E0702), a step the demonstration does not do (E0704),
/// an action no step does (E0703).
fn compare_aligned(
    p: &Program,
    reader: &Reader<'_, '_>,
    (steps, acts, pairs): (&[&PlanStep], &[Act<'_>], &Pairs),
    report: &mut SpecReport,
    ignored: &mut Vec<(Span, String)>,
) {
    // The plan state in force at each point of the alignment.
    let mut state_after = 0usize;
    let mut last_step: Option<&PlanStep> = None;
    for (i, j) in pairs {
        match (i, j) {
            (Some(i), Some(j)) => {
                let (Some(step), Some(act)) = (steps.get(*i), acts.get(*j)) else {
                    continue;
                };
                state_after = i + 1;
                last_step = Some(step);
                if !corresponds(reader, steps, acts, *i, *j) {
                    report.findings.push(SpecFinding::ActionMismatch {
                        step: StepAt::of(step),
                        step_shown: show_step(p, step),
                        action: action_at(act),
                    });
                    continue;
                }
                // The start: the state the previous step left.
                if let Some(prev) = i.checked_sub(1).and_then(|h| steps.get(h)) {
                    let observed = reader.observe(&act.step.start, ignored);
                    state_report(reader, report, prev, act.step, *i, &observed, "start");
                }
                let mut observed: Vec<(Lit, String, Span)> = act
                    .spatial
                    .iter()
                    .map(|(l, s)| (l.clone(), s.clone(), act.action.span))
                    .collect();
                observed.extend(reader.observe(&act.step.end, ignored));
                state_report(
                    reader,
                    report,
                    step,
                    act.step,
                    state_after,
                    &observed,
                    "end",
                );
            }
            (Some(i), None) => {
                let Some(step) = steps.get(*i) else { continue };
                state_after = i + 1;
                last_step = Some(step);
                let goes_on = acts
                    .get(pair_after(pairs, *i).unwrap_or(usize::MAX))
                    .or(acts.last())
                    .map(|near| near.action.span);
                report.findings.push(SpecFinding::StepExtra {
                    step: StepAt::of(step),
                    step_shown: show_step(p, step),
                    goes_on,
                });
            }
            (None, Some(j)) => {
                let Some(act) = acts.get(*j) else { continue };
                report.findings.push(SpecFinding::StepMissing {
                    action: action_at(act),
                    after: last_step.map(|s| (StepAt::of(s), state_after == steps.len())),
                    before: steps.first().map(|s| s.span),
                });
            }
            (None, None) => {}
        }
    }
}

/// The demonstration's timesteps without an action compared with the plan
/// state at their place (after the last aligned action before them); a
/// trace of states alone (no actions) by its last state. Returns how many
/// timesteps could not be placed.
fn compare_states(
    reader: &Reader<'_, '_>,
    demo: &Demo,
    (steps, acts, pairs): (&[&PlanStep], &[Act<'_>], &Pairs),
    report: &mut SpecReport,
    ignored: &mut Vec<(Span, String)>,
) -> usize {
    let mut act_of_timestep: BTreeMap<u32, usize> = BTreeMap::new();
    for (j, a) in acts.iter().enumerate() {
        act_of_timestep.insert(a.step.number, j);
    }
    let mut pair_of_act: BTreeMap<usize, Option<usize>> = BTreeMap::new();
    for (i, j) in pairs {
        if let Some(j) = j {
            pair_of_act.insert(*j, *i);
        }
    }

    // Timesteps without an action: the state at their place.
    let mut not_placed = 0usize;
    for (n, s) in demo.steps.iter().enumerate() {
        if s.action.is_some() {
            continue;
        }
        // The last action timestep before this one, and its step.
        let before = demo
            .steps
            .iter()
            .take(n)
            .rev()
            .find_map(|t| act_of_timestep.get(&t.number))
            .and_then(|j| pair_of_act.get(j).copied().flatten());
        let (k, step) = match before {
            Some(i) => (i + 1, steps.get(i).copied()),
            None if acts.is_empty() => {
                // A first state with no `end:` is the scene, compared above.
                let scene_only = n == 0 && s.end.is_empty();
                if n + 1 != demo.steps.len() || scene_only {
                    not_placed += usize::from(!scene_only);
                    continue;
                }
                (steps.len(), steps.last().copied())
            }
            None => (0, None),
        };
        // A state alone is its `end:` (Demo2Code writes `start:` only).
        let seen = if s.end.is_empty() { &s.start } else { &s.end };
        let observed = reader.observe(seen, ignored);
        if let Some(step) = step {
            state_report(reader, report, step, s, k, &observed, "end");
        }
    }
    not_placed
}

/// W0701 for the timesteps that were not placed (`not_placed`) and for
/// the facts that were not compared (`ignored`).
fn not_compared(
    demo: &Demo,
    not_placed: usize,
    ignored: &[(Span, String)],
    report: &mut SpecReport,
) {
    if not_placed > 0 {
        if let Some(first) = demo.steps.first() {
            report.findings.push(SpecFinding::NotPlaced {
                first: first.span,
                not_placed,
                timesteps: demo.steps.len(),
            });
        }
    }
    report.ignored = ignored.len();
    if !ignored.is_empty() {
        report.findings.push(SpecFinding::Ignored {
            count: ignored.len(),
            facts: ignored.iter().take(6).cloned().collect(),
        });
    }
}

/// The first timestep index after plan step `i` in the alignment.
fn pair_after(pairs: &Pairs, i: usize) -> Option<usize> {
    let at = pairs.iter().position(|(a, _)| *a == Some(i))?;
    pairs.iter().skip(at).find_map(|(_, j)| *j)
}

/// E0702 for the observed facts that do not hold after `k` steps.
fn state_report(
    reader: &Reader<'_, '_>,
    report: &mut SpecReport,
    step: &PlanStep,
    timestep: &DemoStep,
    k: usize,
    observed: &[(Lit, String, Span)],
    // "start" or "end": the part of the timestep the facts are from.
    part: &str,
) {
    let mut wrong: Vec<&(Lit, String, Span)> = Vec::new();
    for o in observed {
        report.compared += 1;
        if reader.contradicts(k, &o.0) {
            wrong.push(o);
        }
    }
    // Facts about the object the step moved first.
    let moved = first_object(step);
    wrong.sort_by_key(|o| !o.0.objects.iter().any(|&x| Some(x) == moved));
    let Some(((lit, shown, span), rest)) = wrong.split_first().map(|(a, r)| (*a, r)) else {
        return;
    };
    report.findings.push(SpecFinding::StateMismatch {
        step: StepAt::of(step),
        timestep: timestep.number,
        at_start: part == "start",
        contradicted: contradicted(reader, step, k, lit, shown),
        observed: *span,
        others: rest
            .iter()
            .take(5)
            .map(|(_, s, sp)| (*sp, s.clone()))
            .collect(),
        more: rest.len().saturating_sub(5),
    });
}

/// The contradicted fact `lit` (written `shown`) as the finding says it:
/// a relation between two objects from the side of the one step `step`
/// moves, with what holds between them after `k` steps instead; any other
/// fact as written.
fn contradicted(
    reader: &Reader<'_, '_>,
    step: &PlanStep,
    k: usize,
    lit: &Lit,
    shown: &str,
) -> Contradicted {
    let p = reader.p;
    let name = |o: usize| {
        p.objects
            .get(o)
            .map_or("?", |x| x.name.as_str())
            .to_string()
    };
    // The moved object first: `is_left_of(b, moved)` is said as
    // `is_right_of(moved, b)`.
    let flipped;
    let lit = match (lit.objects.as_slice(), converse(&lit.predicate)) {
        ([a, b], Some(c)) if first_object(step) == Some(*b) && *a != *b => {
            flipped = Lit {
                negated: lit.negated,
                predicate: c.to_string(),
                objects: vec![*b, *a],
            };
            &flipped
        }
        _ => lit,
    };
    if let ([a, b], Some(rel)) = (lit.objects.as_slice(), relation_words(&lit.predicate)) {
        // What holds between the two instead, in the vocabulary's words.
        let instead = SPATIAL
            .iter()
            .filter(|w| **w != lit.predicate)
            .filter(|w| reader.meaningful(w, 2))
            .filter(|w| reader.states.holds(k, w, &[*a, *b]) == Ok(true))
            .find_map(|w| relation_words(w));
        return Contradicted::Relation {
            moves_it: first_object(step) == Some(*a),
            a: name(*a),
            b: name(*b),
            rel,
            negated: lit.negated,
            instead,
        };
    }
    Contradicted::Fact {
        shown: shown.to_string(),
        negated: lit.negated,
    }
}

/// The converse of a spatial word (`is_left_of(a, b)` is `is_right_of(b,
/// a)`), for wording a message from the moved object's side.
fn converse(predicate: &str) -> Option<&'static str> {
    Some(match predicate {
        "is_left_of" => "is_right_of",
        "is_right_of" => "is_left_of",
        "is_in_front_of" => "is_behind",
        "is_behind" => "is_in_front_of",
        "is_on_top_of" => "is_underneath",
        "is_underneath" => "is_on_top_of",
        _ => return None,
    })
}

/// The spatial words of the demonstration vocabulary, in the order a
/// message prefers them.
const SPATIAL: [&str; 7] = [
    "is_left_of",
    "is_right_of",
    "is_in_front_of",
    "is_behind",
    "is_on_top_of",
    "is_underneath",
    "is_inside",
];

#[cfg(test)]
mod tests {
    use super::align;

    #[test]
    fn alignment_matches_skips_and_substitutes() {
        // Plan a b c; demonstration a c: b is an extra step.
        let plan = ["a", "b", "c"];
        let demo = ["a", "c"];
        let pairs = align(3, 2, &|i, j| plan.get(i) == demo.get(j));
        assert_eq!(
            pairs,
            vec![(Some(0), Some(0)), (Some(1), None), (Some(2), Some(1))]
        );
        // Plan a x; demonstration a b: a substitution.
        let plan = ["a", "x"];
        let demo = ["a", "b"];
        let pairs = align(2, 2, &|i, j| plan.get(i) == demo.get(j));
        assert_eq!(pairs, vec![(Some(0), Some(0)), (Some(1), Some(1))]);
        // Plan a; demonstration a b: the plan ends early.
        let pairs = align(1, 2, &|i, j| ["a"].get(i) == ["a", "b"].get(j));
        assert_eq!(pairs, vec![(Some(0), Some(0)), (None, Some(1))]);
        // Nothing on either side.
        assert!(align(0, 0, &|_, _| false).is_empty());
    }
}
