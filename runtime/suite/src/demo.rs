//! The demonstration of a generated task: what a Video2Demo-style model
//! would write watching a human do the task's correct plan, as its JSON
//! (`{"name", "timesteps": [{"timestep", "start_states", "action",
//! "end_states"}]}`), with the noise of such traces.
//!
//! The states come from the symbolic executor's run of the task's correct
//! code (the reference semantics), read through the world's definitions of
//! the demonstration words (`is_left_of(a, b) = left(a, b)`, … in
//! `std::tabletop`): `grasp check --demo` reads them back through the same
//! definitions but evaluates them in the verifier's ideal plan states, a
//! second implementation.
//!
//! Per timestep (one per plan step): the action (`pick_up(o)`,
//! `place_down(o)`, or `place_down_at(o, ref)` for a placement on top,
//! `open(d)`, `close(d)`); the start states the action needs
//! (`hand_is_empty()` or `human_is_holding(o)`) and every spatial fact
//! among the objects on the table, as a model describing each frame
//! writes them; the end states (`human_is_holding(o)`
//! after a pick, otherwise `hand_is_empty()` and every spatial fact of the
//! moved object with each other object, or the drawer's `is_open`/
//! `is_closed`).
//!
//! **Noise** (seeded by the task): each fact is dropped with probability
//! [`Noise::drop`]; a kept fact is rewritten, with probability
//! [`Noise::rewrite`], as its converse (`is_left_of(a, b)` →
//! `is_right_of(b, a)`) or its synonym (`is_on_top_of` → `on_top_of`); and
//! with probability [`Noise::wrong`] per task, one spatial end fact is
//! replaced by a contradicting one (`is_left_of(a, b)` → `is_right_of(a,
//! b)`): a model that misread one frame.

use crate::rng::Rng;
use grasp_compiler::ir::{Arg, ObjectId, PlanStep, Program};
use grasp_compiler::syntax::ast::{Expr, Ident};
use grasp_compiler::{InputFormat, Session};
use grasp_runtime::exec::{self, Value, World};
use grasp_verify::{Compile, CompileOptions};
use serde_json::json;

/// The noise of a generated demonstration.
#[derive(Clone, Copy, Debug)]
pub struct Noise {
    /// Probability that a fact is left out.
    pub drop: f64,
    /// Probability that a kept fact is written as its converse or synonym.
    pub rewrite: f64,
    /// Probability that the demonstration has one wrong spatial fact.
    pub wrong: f64,
}

impl Noise {
    /// What `bench-suite generate` writes by default: 10 % dropped, a third
    /// rewritten, nothing wrong.
    pub const DEFAULT: Noise = Noise {
        drop: 0.10,
        rewrite: 0.3,
        wrong: 0.0,
    };
}

/// The spatial words, with the arguments in the order written.
const SPATIAL: [&str; 4] = ["is_left_of", "is_in_front_of", "is_on_top_of", "is_inside"];

/// A fact: negated never (a generated trace states what holds), predicate,
/// entities by index.
#[derive(Clone, Debug, PartialEq)]
struct Fact {
    predicate: String,
    args: Vec<usize>,
}

struct Reader<'p> {
    p: &'p Program,
}

impl Reader<'_> {
    /// Whether `predicate(args…)` holds in `world` (by the world's
    /// definition; false when it cannot be evaluated).
    fn holds(&self, world: &World, predicate: &str, args: &[usize]) -> bool {
        let names: Vec<String> = (0..args.len()).map(|i| format!("x{i}")).collect();
        let call = Expr::Call {
            callee: Ident {
                name: predicate.to_string(),
                span: Default::default(),
            },
            args: names
                .iter()
                .map(|n| {
                    Expr::Var(Ident {
                        name: n.clone(),
                        span: Default::default(),
                    })
                })
                .collect(),
            span: Default::default(),
        };
        let bindings: Vec<(&str, Value<'_>)> = names
            .iter()
            .zip(args)
            .map(|(n, &o)| (n.as_str(), Value::Object(ObjectId(o))))
            .collect();
        exec::eval_bool(self.p, world, &call, &bindings).unwrap_or(false)
    }

    /// Every spatial fact between `a` and the others (`a` first and last),
    /// or among all objects when `a` is `None`.
    fn spatial(&self, world: &World, a: Option<usize>) -> Vec<Fact> {
        let n = self.p.objects.len();
        let mut out = Vec::new();
        for x in 0..n {
            for y in 0..n {
                if x == y || a.is_some_and(|a| a != x && a != y) {
                    continue;
                }
                for w in SPATIAL {
                    if self.holds(world, w, &[x, y]) {
                        out.push(Fact {
                            predicate: w.to_string(),
                            args: vec![x, y],
                        });
                    }
                }
            }
        }
        out
    }
}

impl Fact {
    /// The same entities under another predicate.
    fn as_(&self, predicate: &str) -> Fact {
        Fact {
            predicate: predicate.to_string(),
            args: self.args.clone(),
        }
    }

    /// The entities swapped, under another predicate.
    fn swapped(&self, predicate: &str) -> Fact {
        Fact {
            predicate: predicate.to_string(),
            args: self.args.iter().rev().copied().collect(),
        }
    }
}

/// The converse or synonym of a fact, when the vocabulary has one.
fn rewritten(f: &Fact) -> Option<Fact> {
    Some(match f.predicate.as_str() {
        "is_left_of" => f.swapped("is_right_of"),
        "is_in_front_of" => f.swapped("is_behind"),
        "is_on_top_of" => f.swapped("is_underneath"),
        "is_inside" => f.as_("inside"),
        "human_is_holding" => f.as_("holding"),
        _ => return None,
    })
}

/// A fact that contradicts `f` in every state (for the wrong-fact noise).
fn contradiction(f: &Fact) -> Option<Fact> {
    Some(match f.predicate.as_str() {
        "is_left_of" => f.as_("is_right_of"),
        "is_in_front_of" => f.as_("is_behind"),
        "is_on_top_of" | "is_inside" => f.as_("is_left_of"),
        _ => return None,
    })
}

fn show(p: &Program, f: &Fact) -> String {
    let args: Vec<String> = f
        .args
        .iter()
        .map(|&o| format!("'{}'", p.object_name(ObjectId(o))))
        .collect();
    format!("{}({})", f.predicate, args.join(", "))
}

/// A generated demonstration.
pub struct Demonstration {
    /// Video2Demo JSON.
    pub json: String,
    /// The wrong fact written, when one was (`is_right_of(a, b)` for
    /// `is_left_of(a, b)` at timestep 4).
    pub wrong: Option<String>,
}

/// What the demonstrator sees at one step: the start facts, the action
/// in Video2Demo's words, the end facts (before noise).
type Observed = (Vec<Fact>, String, Vec<Fact>);

/// The demonstration of the task in `task_json` (a LongVIL task file).
/// `rng` draws the noise.
pub fn demonstration(
    name: &str,
    task_json: &str,
    noise: Noise,
    rng: &mut Rng,
) -> Result<Demonstration, String> {
    let mut session = Session::new();
    let file = session.add_file(format!("{name}/task.json"), task_json.to_string());
    let out = session.compile_with(
        file,
        InputFormat::LongVil,
        CompileOptions {
            verify: false,
            ..CompileOptions::default()
        },
    );
    if out.has_errors() {
        return Err(format!("{name}: the task does not compile"));
    }
    let p = &out.program;
    let mut steps = observed(name, p)?;
    // One wrong spatial end fact, in a task drawn for it (never dropped).
    let wrong = if rng.chance(noise.wrong) {
        plant_wrong(p, &mut steps, rng)
    } else {
        None
    };
    let planted = wrong.as_ref().map(|(k, f, _)| (*k, f.clone()));
    let mut noisy = |facts: &[Fact], k: Option<usize>| -> Vec<String> {
        let mut out = Vec::new();
        for f in facts {
            let keep = k.is_some() && planted.as_ref() == k.map(|k| (k, f.clone())).as_ref();
            if rng.chance(noise.drop) && !keep {
                continue;
            }
            let f = if rng.chance(noise.rewrite) {
                rewritten(f).unwrap_or_else(|| f.clone())
            } else {
                f.clone()
            };
            out.push(show(p, &f));
        }
        out
    };
    let timesteps: Vec<serde_json::Value> = steps
        .iter()
        .enumerate()
        .map(|(k, (start, action, end))| {
            json!({
                "timestep": k + 1,
                "start_states": noisy(start, None),
                "action": action,
                "end_states": noisy(end, Some(k)),
            })
        })
        .collect();
    let doc = json!({ "name": name, "timesteps": timesteps });
    let json = serde_json::to_string_pretty(&doc)
        .map(|s| s + "\n")
        .map_err(|e| e.to_string())?;
    Ok(Demonstration {
        json,
        wrong: wrong.map(|(_, _, d)| d),
    })
}

/// What the demonstrator sees at each plan step of `p`, from the
/// executor's run of its code.
fn observed(name: &str, p: &Program) -> Result<Vec<Observed>, String> {
    let trace = exec::run(p)
        .map_err(|e| format!("{name}: the task does not run: {}", e.error.message()))?;
    let reader = Reader { p };
    let initial = World::initial(p).map_err(|e| format!("{name}: {}", e.message()))?;
    let mut steps = Vec::new();
    let mut before = &initial;
    for (step, st) in p.plan.iter().zip(&trace.steps) {
        let after = &st.world_after;
        steps.push(observe(name, p, &reader, step, before, after)?);
        before = after;
    }
    Ok(steps)
}

/// What the demonstrator sees at plan step `step`, between the worlds
/// `before` and `after` it.
fn observe(
    name: &str,
    p: &Program,
    reader: &Reader,
    step: &PlanStep,
    before: &World,
    after: &World,
) -> Result<Observed, String> {
    let o = match step.args.first() {
        Some(Arg::Object(o)) => o.0,
        _ => return Err(format!("{name}: step {} has no object", step.number)),
    };
    let object = |i: usize| format!("'{}'", p.object_name(ObjectId(i)));
    let hand_empty = Fact {
        predicate: "hand_is_empty".into(),
        args: vec![],
    };
    let holding = Fact {
        predicate: "human_is_holding".into(),
        args: vec![o],
    };
    let mut start = reader.spatial(before, None);
    let (action, end) = match step.action.as_str() {
        "pick" => {
            start.push(hand_empty.clone());
            (format!("pick_up({})", object(o)), vec![holding])
        }
        "place" => {
            start.push(holding);
            let on_top = step.relation() == Some("on_top_of");
            let action = match (on_top, step.args.get(2)) {
                (true, Some(Arg::Object(r))) => {
                    format!("place_down_at({}, {})", object(o), object(r.0))
                }
                _ => format!("place_down({})", object(o)),
            };
            let mut end = vec![hand_empty];
            end.extend(reader.spatial(after, Some(o)));
            (action, end)
        }
        "open" | "close" => {
            start.push(hand_empty.clone());
            let word = if step.action == "open" {
                "is_open"
            } else {
                "is_closed"
            };
            (
                format!("{}({})", step.action, object(o)),
                vec![
                    hand_empty,
                    Fact {
                        predicate: word.into(),
                        args: vec![o],
                    },
                ],
            )
        }
        other => return Err(format!("{name}: no demonstration of `{other}`")),
    };
    Ok((start, action, end))
}

/// Replace one spatial end fact of `steps`, drawn by `rng`, with its
/// contradiction: the timestep, the fact written and what it replaced, in
/// words; `None` when no end fact has a contradiction.
fn plant_wrong(
    p: &Program,
    steps: &mut [Observed],
    rng: &mut Rng,
) -> Option<(usize, Fact, String)> {
    let spots: Vec<(usize, usize)> = steps
        .iter()
        .enumerate()
        .flat_map(|(k, (_, _, end))| {
            end.iter()
                .enumerate()
                .filter(|(_, f)| contradiction(f).is_some())
                .map(move |(i, _)| (k, i))
        })
        .collect();
    let &(k, i) = rng.pick(&spots)?;
    let f = steps.get_mut(k).and_then(|s| s.2.get_mut(i))?;
    let c = contradiction(f)?;
    let words = format!(
        "`{}` for `{}` at the end of timestep {}",
        show(p, &c),
        show(p, f),
        k + 1
    );
    *f = c.clone();
    Some((k, c, words))
}
