//! The verifier against the executor, both ways:
//! - every counterexample the verifier reports is replayed in the symbolic
//!   executor, from the positions it gives, and the plan must really fail
//!   there (a free differential test of the two semantics);
//! - mutations of the bundled examples (and of the LongVIL example, when
//!   `../shared` is present) — wrong object, wrong direction, wrong
//!   reference, missing `pick()`, missing `moveto`, steps out of order, an
//!   extra primitive — are each caught, while the originals give nothing.
#![cfg(test)]

use grasp_compiler::ir::{Arg, CodeStep, Op, Program, Reg};
use grasp_compiler::syntax::ast::{CodeExpr, File, Item, Stmt};
use grasp_compiler::{InputFormat, Output, Session};
use grasp_runtime::exec::{plan_deviations, relation_holds, run_from, World};
use grasp_verify::plan::PLACE_TOLERANCE;
use grasp_verify::Compile;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn compile(name: &str, text: &str, format: InputFormat) -> (Session, Output) {
    let mut s = Session::new();
    let f = s.add_file(name, text);
    let out = s.compile(f, format);
    (s, out)
}

/// Run the program from `positions` (object → initial centre; others from
/// the scene) and return the first plan step whose effect does not hold
/// afterwards, or whose code fails.
fn first_failing_step(p: &Program, positions: &[(String, [f64; 3])]) -> Option<u32> {
    let mut p = p.clone();
    for o in &mut p.objects {
        if let Some((_, at)) = positions.iter().find(|(n, _)| *n == o.name) {
            o.at = Some(*at);
        }
    }
    let world = World::initial(&p).ok()?;
    // The plan's own placements: its canonical code run in the executor.
    let planned = run_from(&canonical(&p), world.clone()).ok();
    let trace = match run_from(&p, world) {
        Ok(t) => t,
        Err(f) => return Some(f.error.step),
    };
    for step in &p.plan {
        let Some(st) = trace.step(step.number) else {
            return Some(step.number);
        };
        let w = &st.world_after;
        let ok = match step.action.as_str() {
            "pick" => step.object(0).is_some_and(|o| w.holding == Some(o)),
            "place" => {
                let (o, r, rf) = (step.object(0), step.relation(), step.object(2));
                // Where the plan's step puts the object, when its canonical
                // code runs that far.
                let there = |o: grasp_compiler::ir::ObjectId| {
                    let want = planned
                        .as_ref()
                        .and_then(|t| t.step(step.number))
                        .and_then(|s| s.world_after.object(o).map(|s| s.position));
                    match (want, w.object(o).map(|s| s.position)) {
                        (Some(want), Some(got)) => {
                            (want[0] - got[0]).abs() <= PLACE_TOLERANCE + 1e-9
                                && (want[1] - got[1]).abs() <= PLACE_TOLERANCE + 1e-9
                        }
                        _ => true,
                    }
                };
                w.holding.is_none()
                    && match (o, r, rf) {
                        (Some(o), Some(r), Some(rf)) => {
                            relation_holds(&p, w, r, o, rf).unwrap_or(false) && there(o)
                        }
                        _ => false,
                    }
            }
            "open" | "close" => step.object(0).is_some_and(|o| {
                w.objects
                    .get(o.0)
                    .is_some_and(|s| s.closed == (step.action == "close"))
            }),
            // A declared action: the executor's own reading of its effects.
            _ => !plan_deviations(&p, &trace)
                .iter()
                .any(|d| d.step == step.number),
        };
        if !ok {
            return Some(step.number);
        }
    }
    None
}

/// The program with each step's code replaced by the plan's own:
/// `moveto(getpos(o)); pick()`, `moveto(getpos(ref, r)); place()`,
/// `moveto(getpos(o)); open()` / `close()`.
fn canonical(p: &Program) -> Program {
    let mut q = p.clone();
    let mut reg = 0;
    let mut code = Vec::new();
    for step in &p.plan {
        let span = step.span;
        let target = match (step.action.as_str(), step.object(0), step.object(2)) {
            ("place", _, Some(rf)) => (rf, step.relation().map(str::to_string)),
            (_, Some(o), _) => (o, None),
            _ => continue,
        };
        let dst = Reg(reg);
        reg += 1;
        code.push(CodeStep {
            number: step.number,
            ops: vec![
                Op::Getpos {
                    dst,
                    object: target.0,
                    relation: target.1,
                    span,
                },
                Op::Moveto { pos: dst, span },
                Op::Call {
                    primitive: step.action.clone(),
                    args: vec![],
                    span,
                },
            ],
            span,
            head: span,
        });
    }
    q.code = code;
    q
}

#[test]
fn every_counterexample_fails_in_the_executor() {
    let dir = root().join("examples/errors");
    let mut replayed = 0;
    let mut problems = Vec::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    for path in files
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "grasp"))
    {
        let Ok(text) = std::fs::read_to_string(path) else {
            continue;
        };
        let (_, out) = compile(&path.display().to_string(), &text, InputFormat::Grasp);
        for d in &out.diagnostics {
            let code = d.code.as_str();
            if !(code.starts_with("E05") || code == "W0501") {
                continue;
            }
            let Some(cx) = &d.counterexample else {
                continue;
            };
            replayed += 1;
            let fails_at = first_failing_step(&out.program, cx);
            let reported = d.step;
            match (fails_at, reported) {
                (Some(f), Some(r)) if f <= r => {}
                (Some(f), None) => {
                    let _ = f;
                }
                other => problems.push(format!(
                    "{}: {code} `{}` — replaying {cx:?} fails at {other:?}",
                    path.display(),
                    d.message
                )),
            }
        }
    }
    assert!(
        replayed >= 4,
        "only {replayed} counterexamples were replayed"
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

// ------------------------------------------------------------------ mutations

#[derive(Debug, Clone, Copy)]
enum Mutation {
    WrongObject,
    WrongDirection,
    WrongReference,
    MissingPick,
    MissingMoveto,
    SwappedSteps,
    ExtraPrimitive,
}

const ALL: &[Mutation] = &[
    Mutation::WrongObject,
    Mutation::WrongDirection,
    Mutation::WrongReference,
    Mutation::MissingPick,
    Mutation::MissingMoveto,
    Mutation::SwappedSteps,
    Mutation::ExtraPrimitive,
];

fn code_of(file: &mut File) -> Option<&mut grasp_compiler::syntax::ast::Code> {
    file.items.iter_mut().find_map(|i| match i {
        Item::Code(c) => Some(c),
        _ => None,
    })
}

fn is_call(stmt: &Stmt, name: &str) -> bool {
    matches!(stmt, Stmt::Expr(CodeExpr::Call { callee, .. }) if callee.name == name)
}

/// The `getpos` call of a statement (`let p = getpos(…)`, `moveto(getpos(…))`).
fn getpos_args(stmt: &mut Stmt) -> Option<&mut Vec<CodeExpr>> {
    fn find(e: &mut CodeExpr) -> Option<&mut Vec<CodeExpr>> {
        let CodeExpr::Call { callee, args, .. } = e else {
            return None;
        };
        if callee.name == "getpos" {
            return Some(args);
        }
        args.iter_mut().find_map(find)
    }
    match stmt {
        Stmt::Let { value, .. } => find(value),
        Stmt::Expr(e) => find(e),
    }
}

fn object_expr(name: &str) -> CodeExpr {
    CodeExpr::Str(grasp_compiler::syntax::ast::Name {
        value: name.to_string(),
        span: Default::default(),
    })
}

/// Apply `m` to code step `k` (0-based); None when it does not apply there.
fn mutate(file: &File, p: &Program, k: usize, m: Mutation) -> Option<File> {
    let mut f = file.clone();
    let plan = p.plan.get(k)?;
    let names: Vec<String> = p.objects.iter().map(|o| o.name.clone()).collect();
    let other = |skip: &[usize]| {
        (0..names.len())
            .find(|i| !skip.contains(i))
            .map(|i| names[i].clone())
    };
    let code = code_of(&mut f)?;
    match m {
        Mutation::WrongObject => {
            if plan.action != "pick" {
                return None;
            }
            let o = plan.object(0)?.0;
            let replacement = other(&[o])?;
            let step = code.steps.get_mut(k)?;
            let args = step.body.iter_mut().find_map(getpos_args)?;
            *args.first_mut()? = object_expr(&replacement);
        }
        Mutation::WrongDirection => {
            let r = plan.relation()?;
            let new = match r {
                "left" => "right",
                "right" => "left",
                "front" => "behind",
                "behind" => "front",
                "on_top_of" => "left",
                _ => "front",
            };
            let step = code.steps.get_mut(k)?;
            let args = step.body.iter_mut().find_map(getpos_args)?;
            let dir = args.get_mut(1)?;
            *dir = CodeExpr::Ident(grasp_compiler::syntax::ast::Ident {
                name: new.into(),
                span: Default::default(),
            });
        }
        Mutation::WrongReference => {
            let (o, rf) = (plan.object(0)?.0, plan.object(2)?.0);
            // Not an object stacked with the reference: those share its
            // footprint and are equivalent targets.
            let stacked: Vec<usize> = p
                .plan
                .iter()
                .take(k)
                .filter(|s| s.relation() == Some("on_top_of"))
                .filter_map(|s| Some((s.object(0)?.0, s.object(2)?.0)))
                .filter(|(a, b)| *a == rf || *b == rf)
                .flat_map(|(a, b)| [a, b])
                .collect();
            let mut skip = vec![o, rf];
            skip.extend(stacked);
            let replacement = other(&skip)?;
            let step = code.steps.get_mut(k)?;
            let args = step.body.iter_mut().find_map(getpos_args)?;
            *args.first_mut()? = object_expr(&replacement);
        }
        Mutation::MissingPick => {
            let step = code.steps.get_mut(k)?;
            let i = step.body.iter().position(|s| is_call(s, "pick"))?;
            step.body.remove(i);
        }
        Mutation::MissingMoveto => {
            let step = code.steps.get_mut(k)?;
            let i = step.body.iter().position(|s| is_call(s, "moveto"))?;
            step.body.remove(i);
        }
        Mutation::SwappedSteps => {
            // Two pick steps with different objects trade code.
            if plan.action != "pick" {
                return None;
            }
            let j = (k + 1..p.plan.len())
                .find(|j| p.plan[*j].action == "pick" && p.plan[*j].args != plan.args)?;
            let a = code.steps.get(k)?.body.clone();
            let b = code.steps.get(j)?.body.clone();
            code.steps.get_mut(k)?.body = b;
            code.steps.get_mut(j)?.body = a;
        }
        Mutation::ExtraPrimitive => {
            if plan.action != "pick" {
                return None;
            }
            let step = code.steps.get_mut(k)?;
            step.body.push(Stmt::Expr(CodeExpr::Call {
                callee: grasp_compiler::syntax::ast::Ident {
                    name: "place".into(),
                    span: Default::default(),
                },
                args: vec![],
                span: Default::default(),
            }));
        }
    }
    Some(f)
}

/// Random configurations (objects apart, on the table, in a 0.6 m × 0.8 m
/// area) where the original program does what its plan says; the first in
/// which the mutant does not, if any.
fn differs_on_samples(
    original: &Program,
    mutant: &Program,
    n: usize,
) -> Option<Vec<(String, [f64; 3])>> {
    let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut found = 0;
    for _ in 0..n * 20 {
        let mut config: Vec<(String, [f64; 3])> = Vec::new();
        let mut ok = true;
        for o in &original.objects {
            let mut placed = false;
            for _ in 0..50 {
                let p = [0.2 + 0.6 * next(), -0.4 + 0.8 * next(), o.size[2] / 2.0];
                let clear = config.iter().zip(&original.objects).all(|((_, q), other)| {
                    (p[0] - q[0]).abs() >= (o.size[0] + other.size[0]) / 2.0 + 0.01
                        || (p[1] - q[1]).abs() >= (o.size[1] + other.size[1]) / 2.0 + 0.01
                });
                if clear {
                    config.push((o.name.clone(), p));
                    placed = true;
                    break;
                }
            }
            ok &= placed;
        }
        if !ok || first_failing_step(original, &config).is_some() {
            continue;
        }
        found += 1;
        if first_failing_step(mutant, &config).is_some() {
            return Some(config);
        }
        if found >= n {
            break;
        }
    }
    None
}

fn check_mutations(
    name: &str,
    text: &str,
    format: InputFormat,
    report: &mut Vec<String>,
    equivalent: &mut Vec<String>,
) -> usize {
    let (s, out) = compile(name, text, format);
    assert!(
        out.diagnostics.is_empty(),
        "{name} must check clean: {:?}",
        out.diagnostics
    );
    let file = out.parsed.file.clone();
    let mut tried = 0;
    for k in 0..out.program.plan.len() {
        for m in ALL {
            let Some(mutant) = mutate(&file, &out.program, k, *m) else {
                continue;
            };
            tried += 1;
            let parsed = grasp_compiler::syntax::Parsed {
                file: mutant,
                ..Default::default()
            };
            let mout = s.check_parsed(parsed);
            let mout = if mout.has_errors() {
                mout
            } else {
                // `check_parsed` typechecks only; verify like `compile` does.
                let mut v = mout.clone();
                let r = grasp_verify::plan::verify_plan(&mout.program, Default::default());
                v.diagnostics.extend(r.diagnostics);
                v
            };
            let caught = mout
                .diagnostics
                .iter()
                .any(|d| d.is_error() || d.code.as_str() == "W0501");
            if !caught {
                // Accepted by the verifier: then it must be an equivalent
                // mutant. The executor is the judge, in the scene and in
                // random configurations where the original program works.
                let in_scene = first_failing_step(&mout.program, &[]);
                let sampled = differs_on_samples(&out.program, &mout.program, 300);
                match (in_scene, sampled) {
                    (None, None) => equivalent.push(format!("{name}: {m:?} at step {}", k + 1)),
                    (in_scene, sampled) => report.push(format!(
                        "{name}: {m:?} at step {} is not caught, but the executor fails it (in the scene: {in_scene:?}; sampled configuration: {sampled:?})",
                        k + 1
                    )),
                }
            }
        }
    }
    let _ = Arg::Relation(String::new());
    tried
}

#[test]
fn mutations_of_the_examples_are_caught() {
    let mut report = Vec::new();
    let mut equivalent = Vec::new();
    let mut tried = 0;
    let dir = root().join("examples");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    for path in files
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "grasp"))
    {
        let text = std::fs::read_to_string(path).unwrap();
        if !text.contains("code") || !text.contains("plan") {
            continue;
        }
        tried += check_mutations(
            &path.display().to_string(),
            &text,
            InputFormat::Grasp,
            &mut report,
            &mut equivalent,
        );
    }
    let longvil = root().join("../shared/corpus/longvil/data/example/example/example.json");
    match std::fs::read_to_string(&longvil) {
        Ok(text) => {
            tried += check_mutations(
                "example.json",
                &text,
                InputFormat::LongVil,
                &mut report,
                &mut equivalent,
            )
        }
        Err(_) => println!("skipped the LongVIL example: ../shared is absent"),
    }
    println!("{tried} mutants; {} accepted as equivalent (the executor agrees in the scene and in 300 sampled configurations):", equivalent.len());
    for e in &equivalent {
        println!("  {e}");
    }
    assert!(tried >= 100, "only {tried} mutants");
    // Equivalent mutants are rare; many would mean the mutations are weak.
    assert!(
        equivalent.len() * 10 <= tried,
        "{} equivalent mutants of {tried}",
        equivalent.len()
    );
    assert!(
        report.is_empty(),
        "{} of {tried} mutants not caught:\n{}",
        report.len(),
        report.join("\n")
    );
}
