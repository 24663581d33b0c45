#![cfg(test)]
//! The demo checker (`verify::demo`): E0601–E0604 with their spans, labels
//! and near misses, the bundled examples, and a 100 000-timestep demo.

use grasp_compiler::codes::Code;
use grasp_compiler::diagnostic::{sort_diagnostics, Diagnostic};
use grasp_compiler::{InputFormat, Output, Session};
use grasp_verify::demo::{check_demos, DemoReport};
use grasp_verify::solver::SolverOptions;
use grasp_verify::{Compile, CompileOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;

struct Checked {
    s: Session,
    compile: Vec<Diagnostic>,
    report: DemoReport,
}

impl Checked {
    fn slice(&self, span: grasp_compiler::source::Span) -> &str {
        self.s.sources.slice(span)
    }

    /// The only demo diagnostic, which must have `code`.
    fn one(&self, code: Code) -> &Diagnostic {
        assert!(self.compile.is_empty(), "{:#?}", self.compile);
        assert_eq!(
            self.report.diagnostics.len(),
            1,
            "{:#?}",
            self.report.diagnostics
        );
        let d = &self.report.diagnostics[0];
        assert_eq!(d.code, code, "{d:#?}");
        d
    }

    fn clean(&self) {
        assert!(self.compile.is_empty(), "{:#?}", self.compile);
        assert!(
            self.report.diagnostics.is_empty(),
            "{:#?}",
            self.report.diagnostics
        );
        assert!(self.report.unknown.is_empty(), "{:#?}", self.report.unknown);
    }

    fn secondary<'a>(&'a self, d: &'a Diagnostic) -> Vec<(&'a str, &'a str)> {
        d.labels
            .iter()
            .map(|l| (self.slice(l.span), l.message.as_str()))
            .collect()
    }
}

/// One diagnostic as plain data: code, message, span, help, labels.
type Said = (Code, String, (u32, u32), Option<String>, Vec<String>);

/// What a report says, to compare two runs.
fn summary(r: &DemoReport) -> Vec<Said> {
    r.diagnostics
        .iter()
        .map(|d| {
            let labels = d
                .labels
                .iter()
                .map(|l| format!("{}..{} {}", l.span.start, l.span.end, l.message))
                .collect();
            (
                d.code,
                d.message.clone(),
                (d.span.start, d.span.end),
                d.help.clone(),
                labels,
            )
        })
        .collect()
}

/// Check the demos twice: as usual, and with every query sent to the
/// solver (`dump_smt`), so the quick model search never decides alone.
/// Parse, resolve and typecheck only: the diagnostics before the verifier.
fn typecheck(s: &Session, f: grasp_compiler::source::FileId) -> Output {
    let opts = CompileOptions {
        verify: false,
        ..Default::default()
    };
    s.compile_with(f, InputFormat::Grasp, opts)
}

fn check(src: &str) -> Checked {
    let mut s = Session::new();
    let f = s.add_file("t.grasp", src);
    let out = typecheck(&s, f);
    let report = check_demos(&out.program, Default::default());
    let all = SolverOptions {
        dump_smt: true,
        ..Default::default()
    };
    let solved = check_demos(&out.program, all);
    assert_eq!(
        summary(&report),
        summary(&solved),
        "the quick search and the solver disagree"
    );
    assert_eq!(solved.presolved, 0);
    Checked {
        s,
        compile: out.diagnostics,
        report,
    }
}

fn demo(body: &str) -> String {
    format!("use std::video2demo\n\ndemo test {{\n{body}\n}}\n")
}

// ---------------------------------------------------------------- E0601

#[test]
fn e0601_a_state_that_contradicts_an_axiom() {
    let c = check(&demo(
        "  t 1 { start: hand_is_empty() action: pick_up(scissors) end: human_is_holding(scissors) }\n\
         \x20 t 2 { start: human_is_holding(scissors), hand_is_empty() end: human_is_holding(scissors) }",
    ));
    let d = c.one(Code::DemoInconsistent);
    assert_eq!(
        d.message,
        "the start of timestep 2 is inconsistent: `human_is_holding(scissors)` and `hand_is_empty()` cannot both hold"
    );
    assert_eq!(c.slice(d.span), "human_is_holding(scissors)");
    assert_eq!(d.primary_label.as_deref(), Some("this fact"));
    assert_eq!(
        c.secondary(d),
        vec![("hand_is_empty()", "contradicts this")]
    );
    assert_eq!(
        d.help.as_deref(),
        Some("the axiom `holding_or_empty` says `not (human_is_holding(x) and hand_is_empty())`")
    );
}

#[test]
fn e0601_near_miss_the_same_facts_at_different_timesteps() {
    check(&demo(
        "  t 1 { start: hand_is_empty() action: pick_up(scissors) end: human_is_holding(scissors) }\n\
         \x20 t 2 { start: human_is_holding(scissors) action: place_down(scissors) end: hand_is_empty() }",
    ))
    .clean();
}

#[test]
fn e0601_in_an_end_state_and_a_fact_against_its_negation() {
    let c = check(&demo(
        "  t 1 { end: is_open(box), is_full(box), not is_open(box) }",
    ));
    let d = c.one(Code::DemoInconsistent);
    assert_eq!(
        d.message,
        "the end of timestep 1 is inconsistent: `is_open(box)` and `not is_open(box)` cannot both hold"
    );
    assert_eq!(c.slice(d.span), "is_open(box)");
    assert_eq!(
        c.secondary(d),
        vec![("not is_open(box)", "contradicts this")]
    );
    // No axiom is involved.
    assert_eq!(d.help, None);
}

#[test]
fn e0601_converse_axioms() {
    let c = check(&demo(
        "  t 1 { start: is_left_of(cup, plate), hand_is_empty(), not is_right_of(plate, cup) }",
    ));
    let d = c.one(Code::DemoInconsistent);
    assert_eq!(c.slice(d.span), "is_left_of(cup, plate)");
    assert_eq!(
        c.secondary(d),
        vec![("not is_right_of(plate, cup)", "contradicts this")]
    );
    assert!(
        d.help.as_deref().unwrap().contains("`left_right`"),
        "{d:#?}"
    );
    // The converse stated positively is fine.
    check(&demo(
        "  t 1 { start: is_left_of(cup, plate), is_right_of(plate, cup) }",
    ))
    .clean();
}

#[test]
fn e0601_converse_axioms_chain_through_an_unstated_atom() {
    // `is_left_of(a, b)` forces `is_right_of(b, a)`, which no fact states;
    // asymmetry then rules out `is_left_of(b, a)`.
    let c = check(&demo("  t 1 { start: is_left_of(a, b), is_left_of(b, a) }"));
    let d = c.one(Code::DemoInconsistent);
    assert_eq!(c.slice(d.span), "is_left_of(a, b)");
    assert_eq!(
        c.secondary(d),
        vec![("is_left_of(b, a)", "contradicts this")]
    );
    assert!(
        d.help.as_deref().unwrap().contains("`left_asymmetric`"),
        "{d:#?}"
    );
}

#[test]
fn e0601_irreflexive() {
    let c = check(&demo(
        "  t 1 { start: hand_is_empty() end: is_inside(cup, cup) }",
    ));
    let d = c.one(Code::DemoInconsistent);
    assert_eq!(
        d.message,
        "the end of timestep 1 is inconsistent: `is_inside(cup, cup)` cannot hold"
    );
    assert_eq!(c.slice(d.span), "is_inside(cup, cup)");
    assert_eq!(d.primary_label.as_deref(), Some("cannot hold"));
    assert!(d.labels.is_empty());
    assert_eq!(
        d.help.as_deref(),
        Some("the axiom `inside_irreflexive` says `not is_inside(a, a)`")
    );
    check(&demo("  t 1 { end: is_inside(cup, bowl) }")).clean();
}

#[test]
fn quoted_and_bare_entities_are_the_same() {
    let c = check(&demo(
        "  t 1 { start: is_open(\"drawer\"), is_closed(drawer) }",
    ));
    let d = c.one(Code::DemoInconsistent);
    assert_eq!(c.slice(d.span), "is_open(\"drawer\")");
}

// ---------------------------------------------------------------- E0602

#[test]
fn e0602_consecutive_states_disagree() {
    let c = check(&demo(
        "  t 1 { start: is_closed(drawer) action: open(drawer) end: is_open(drawer) }\n\
         \x20 t 2 { start: hand_is_empty(), is_closed(drawer) action: pick_up(spoon) end: human_is_holding(spoon) }",
    ));
    let d = c.one(Code::DemoDiscontinuous);
    assert_eq!(
        d.message,
        "the end of timestep 1 and the start of timestep 2 disagree: `is_open(drawer)` and `is_closed(drawer)` cannot both hold"
    );
    assert_eq!(c.slice(d.span), "is_closed(drawer)");
    assert_eq!(
        d.primary_label.as_deref(),
        Some("the start of timestep 2 says this")
    );
    assert_eq!(
        c.secondary(d),
        vec![("is_open(drawer)", "the end of timestep 1 says this")]
    );
    let help = d.help.as_deref().unwrap();
    assert!(help
        .starts_with("the end of a timestep and the start of the next describe the same instant"));
    assert!(help.contains("`open_or_closed`"), "{help}");
}

#[test]
fn e0602_a_fact_against_its_negation() {
    let c = check(&demo(
        "  t 1 { end: is_on(stove) }\n  t 2 { start: not is_on(stove) }",
    ));
    let d = c.one(Code::DemoDiscontinuous);
    assert_eq!(c.slice(d.span), "not is_on(stove)");
    assert_eq!(
        c.secondary(d),
        vec![("is_on(stove)", "the end of timestep 1 says this")]
    );
}

#[test]
fn e0602_near_miss_the_same_fact_on_both_sides() {
    check(&demo(
        "  t 1 { start: is_closed(drawer) action: open(drawer) end: is_open(drawer) }\n\
         \x20 t 2 { start: is_open(drawer) action: close(drawer) end: is_closed(drawer) }",
    ))
    .clean();
}

#[test]
fn e0602_is_not_reported_over_an_inconsistent_state() {
    // The start of timestep 2 is inconsistent on its own: E0601 only.
    let c = check(&demo(
        "  t 1 { end: is_open(drawer) }\n  t 2 { start: is_closed(drawer), is_open(drawer) }",
    ));
    c.one(Code::DemoInconsistent);
}

// ---------------------------------------------------------------- E0603

#[test]
fn e0603_the_end_state_contradicts_the_effect() {
    let c = check(&demo(
        "  t 1 { start: is_closed(drawer) action: open(drawer) end: is_closed(drawer) }",
    ));
    let d = c.one(Code::DemoEffect);
    assert_eq!(
        d.message,
        "the end of timestep 1 contradicts the effect of `open(drawer)`"
    );
    assert_eq!(c.slice(d.span), "open(drawer)");
    assert_eq!(
        d.primary_label.as_deref(),
        Some("has the effect `not is_closed(drawer)`")
    );
    assert_eq!(
        c.secondary(d),
        vec![("is_closed(drawer)", "contradicts the effect")]
    );
    assert_eq!(
        d.help.as_deref(),
        Some("`open(x)` is declared with `effect: is_open(x), not is_closed(x)`")
    );
}

#[test]
fn e0603_through_an_axiom() {
    let c = check(&demo("  t 1 { action: pick_up(cup) end: hand_is_empty() }"));
    let d = c.one(Code::DemoEffect);
    assert_eq!(c.slice(d.span), "pick_up(cup)");
    assert_eq!(
        d.primary_label.as_deref(),
        Some("has the effect `human_is_holding(cup)`")
    );
    assert_eq!(
        c.secondary(d),
        vec![("hand_is_empty()", "contradicts the effect")]
    );
    assert!(d.help.as_deref().unwrap().contains("`holding_or_empty`"));
}

#[test]
fn e0603_near_miss_the_effect_holds_or_is_left_unstated() {
    check(&demo(
        "  t 1 { start: is_closed(drawer) action: open(drawer) end: is_open(drawer) }",
    ))
    .clean();
    // Open world: an end state that says nothing about the drawer is fine.
    check(&demo(
        "  t 1 { start: is_closed(drawer) action: open(drawer) end: hand_is_empty() }",
    ))
    .clean();
}

#[test]
fn undeclared_actions_and_wrong_arities_are_ignored() {
    check(&demo("  t 1 { action: stir(soup) end: is_closed(soup) }")).clean();
    let c = check(&demo(
        "  t 1 { start: is_closed(drawer) action: open(drawer, lid) end: is_closed(drawer) }",
    ));
    assert_eq!(c.compile.len(), 1, "{:#?}", c.compile);
    assert_eq!(c.compile[0].code, Code::Arity);
    assert!(
        c.report.diagnostics.is_empty(),
        "{:#?}",
        c.report.diagnostics
    );
}

// ---------------------------------------------------------------- E0604

#[test]
fn e0604_the_start_state_contradicts_the_precondition() {
    let c = check(&demo(
        "  t 1 { start: hand_is_empty() action: place_down(cup) end: hand_is_empty() }",
    ));
    let d = c.one(Code::DemoPrecondition);
    assert_eq!(
        d.message,
        "the start of timestep 1 contradicts the precondition of `place_down(cup)`"
    );
    assert_eq!(c.slice(d.span), "place_down(cup)");
    assert_eq!(
        d.primary_label.as_deref(),
        Some("needs `human_is_holding(cup)`")
    );
    assert_eq!(
        c.secondary(d),
        vec![("hand_is_empty()", "contradicts the precondition")]
    );
    assert_eq!(
        d.help.as_deref(),
        Some(
            "`place_down(x)` is declared with `pre: human_is_holding(x)`; \
             the axiom `holding_or_empty` says `not (human_is_holding(x) and hand_is_empty())`"
        )
    );
}

#[test]
fn e0604_near_miss() {
    check(&demo(
        "  t 1 { start: human_is_holding(cup) action: place_down(cup) end: hand_is_empty() }",
    ))
    .clean();
    // Holding something else says nothing about the cup.
    check(&demo(
        "  t 1 { start: human_is_holding(fork) action: place_down(cup) end: is_empty(cup) }",
    ))
    .clean();
}

// ---------------------------------------------------------------- vocabulary

#[test]
fn open_vocabulary_predicates_take_part_in_no_axiom() {
    let c = check(&demo(
        "  t 1 { start: is_sliced(bread), hand_is_empty() action: butter(bread) end: is_sliced(bread), is_buttered(bread, knife) }\n\
         \x20 t 2 { start: is_buttered(bread, knife), not is_sliced(knife) end: not is_buttered(bread, knife) }",
    ));
    c.clean();
    let s = check("use std::video2demo\ndemo { t 1 { start: is_sliced(bread) } }\n");
    assert!(s.compile.is_empty());
    // Only a fact against its own negation clashes.
    let c = check(&demo(
        "  t 1 { start: is_sliced(bread), hand_is_empty(), not is_sliced(bread) }",
    ));
    let d = c.one(Code::DemoInconsistent);
    assert_eq!(
        c.secondary(d),
        vec![("not is_sliced(bread)", "contradicts this")]
    );
}

#[test]
fn user_axioms_with_quantifiers_and_equality() {
    let src = "use std::video2demo\n\
               axiom one_hand(x): human_is_holding(x) -> forall y. y == x or not human_is_holding(y)\n\
               demo { t 1 { start: human_is_holding(cup), is_open(drawer), human_is_holding(fork) } }\n";
    let c = check(src);
    let d = c.one(Code::DemoInconsistent);
    assert_eq!(c.slice(d.span), "human_is_holding(cup)");
    assert_eq!(
        c.secondary(d),
        vec![("human_is_holding(fork)", "contradicts this")]
    );
    assert_eq!(
        d.help.as_deref(),
        Some("the axiom `one_hand` says `human_is_holding(x) -> forall y. y == x or not human_is_holding(y)`")
    );
    // One thing at a time is fine.
    check(&src.replace(", human_is_holding(fork)", "")).clean();
}

#[test]
fn predicate_definitions_are_axioms() {
    let src = "use std::video2demo\n\
               predicate both_open(a, b) = is_open(a) and is_open(b)\n\
               demo { t 1 { end: both_open(door, lid), is_closed(lid) } }\n";
    let c = check(src);
    let d = c.one(Code::DemoInconsistent);
    assert_eq!(c.slice(d.span), "both_open(door, lid)");
    let help = d.help.as_deref().unwrap();
    assert!(
        help.contains("`both_open(a, b)` is defined as `is_open(a) and is_open(b)`"),
        "{help}"
    );
    assert!(help.contains("`open_or_closed`"), "{help}");
}

#[test]
fn user_actions_in_the_demo_space() {
    let src = "use std::video2demo\n\
               action fill(x, y) { pre: is_empty(x) effect: is_filled_with(x, y), not is_empty(x) }\n\
               demo {\n  t 1 { start: is_filled_with(cup, tea) action: fill(cup, water) end: is_empty(cup) }\n}\n";
    let c = check(src);
    assert!(c.compile.is_empty(), "{:#?}", c.compile);
    let codes: Vec<Code> = c.report.diagnostics.iter().map(|d| d.code).collect();
    // Both at the action; sorted by code.
    assert_eq!(
        codes,
        vec![Code::DemoEffect, Code::DemoPrecondition],
        "{:#?}",
        c.report.diagnostics
    );
    let pre = &c.report.diagnostics[1];
    assert_eq!(
        c.secondary(pre),
        vec![("is_filled_with(cup, tea)", "contradicts the precondition")]
    );
    assert!(pre.help.as_deref().unwrap().contains("`empty_or_filled`"));
}

#[test]
fn typed_axiom_parameters_apply_to_scene_objects_of_their_kind() {
    let src = "use std::video2demo\n\
               kind container { size: (0.1, 0.1, 0.1) }\n\
               axiom lidded(x: container): is_closed(x)\n\
               scene { bin: container { at: (0.4, 0, 0.05) } }\n\
               demo { t 1 { start: is_open(bin), is_open(jar) } }\n";
    let c = check(src);
    let d = c.one(Code::DemoInconsistent);
    // `bin` is a container; `jar` has no known kind, so the axiom says
    // nothing about it.
    assert_eq!(c.slice(d.span), "is_open(bin)");
    assert!(d.labels.is_empty(), "{d:#?}");
    let help = d.help.as_deref().unwrap();
    assert!(
        help.contains("`lidded`") && help.contains("`open_or_closed`"),
        "{help}"
    );
}

#[test]
fn a_partial_grounding_that_finds_no_error_is_reported_as_unknown() {
    // An `exists` over more than `MAX_EXISTS` entities is left opaque: the
    // state is consistent as far as the check goes, but not proved so.
    let mut body = String::from("  t 1 { start: is_open(box) }\n");
    for i in 0..=grasp_verify::demo::MAX_EXISTS {
        body.push_str(&format!("  t {} {{ start: is_empty(cup{i}) }}\n", i + 2));
    }
    let src = format!(
        "use std::video2demo\naxiom holds_something(x): is_open(x) -> exists y. is_inside(y, x)\n\
         demo test {{\n{body}}}\n"
    );
    let c = check(&src);
    assert!(c.compile.is_empty(), "{:#?}", c.compile);
    assert!(
        c.report.diagnostics.is_empty(),
        "{:#?}",
        c.report.diagnostics
    );
    assert_eq!(c.report.unknown.len(), 1, "{:#?}", c.report.unknown);
    let (name, span, reason) = &c.report.unknown[0];
    assert_eq!(name, "demo `test`: the start of timestep 1 is consistent");
    assert_eq!(c.slice(*span), "is_open(box)");
    assert!(reason.contains("grounded only in part"), "{reason}");
}

#[test]
fn several_demos_are_checked_apart() {
    let src = "use std::video2demo\n\
               demo a { t 1 { end: is_open(drawer) } }\n\
               demo b { t 1 { start: is_closed(drawer) } t 2 { start: is_on(lamp), is_off(lamp) } }\n";
    let c = check(src);
    let d = c.one(Code::DemoInconsistent);
    assert_eq!(c.slice(d.span), "is_on(lamp)");
}

#[test]
fn smt_dumps_name_their_queries_and_use_instant_variables() {
    let mut s = Session::new();
    let f = s.add_file(
        "t.grasp",
        demo("  t 1 { start: is_closed(drawer) action: open(drawer) end: is_open(drawer) }\n  t 2 { start: is_open(drawer) }"),
    );
    let out = typecheck(&s, f);
    let opts = SolverOptions {
        dump_smt: true,
        ..Default::default()
    };
    let r = check_demos(&out.program, opts);
    assert!(r.diagnostics.is_empty(), "{:#?}", r.diagnostics);
    assert_eq!(r.smt2.len(), r.queries);
    let names: Vec<&str> = r.smt2.iter().map(|(n, _)| n.as_str()).collect();
    assert!(
        names.contains(&"demo `test`: the end of timestep 1 and the start of timestep 2 agree"),
        "{names:?}"
    );
    let all: String = r.smt2.iter().map(|(_, t)| t.as_str()).collect();
    assert!(all.contains("s1:is_open(drawer)"), "{all}");
    assert!(all.contains("s0:is_closed(drawer)"), "{all}");
}

// ---------------------------------------------------------------- examples

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn grasp_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("grasp"))
        .collect();
    v.sort();
    v
}

/// Compile diagnostics and demo diagnostics together, sorted.
fn all_codes(path: &Path) -> (Vec<String>, DemoReport) {
    let mut s = Session::new();
    let (f, bad) = s.add_bytes(path.display().to_string(), std::fs::read(path).unwrap());
    if let Some(d) = bad {
        return (vec![d.code.as_str().to_string()], DemoReport::default());
    }
    let out = typecheck(&s, f);
    let report = check_demos(&out.program, Default::default());
    let all = SolverOptions {
        dump_smt: true,
        ..Default::default()
    };
    assert_eq!(summary(&report), summary(&check_demos(&out.program, all)));
    let mut diags = out.diagnostics;
    diags.extend(report.diagnostics.iter().cloned());
    sort_diagnostics(&mut diags);
    let codes: Vec<String> = diags.iter().map(|d| d.code.as_str().to_string()).collect();
    // The driver runs the demo checker too (after a clean typecheck).
    let full = s.compile(f, InputFormat::Grasp).diagnostics;
    let full: Vec<String> = full.iter().map(|d| d.code.as_str().to_string()).collect();
    assert_eq!(codes, full, "{}: the driver disagrees", path.display());
    (codes, report)
}

#[test]
fn the_kitchen_demo_is_consistent() {
    let (codes, report) = all_codes(&root().join("examples/kitchen_demo.grasp"));
    assert!(codes.is_empty(), "{codes:?}");
    assert!(report.queries + report.presolved > 0);
    assert!(report.unknown.is_empty(), "{:?}", report.unknown);
}

#[test]
fn bundled_examples_have_no_demo_diagnostics() {
    for p in grasp_files(&root().join("examples")) {
        let (codes, report) = all_codes(&p);
        assert!(codes.is_empty(), "{}: {codes:?}", p.display());
        assert!(
            report.unknown.is_empty(),
            "{}: {:?}",
            p.display(),
            report.unknown
        );
    }
}

#[test]
fn demo_error_examples_give_exactly_their_expected_codes() {
    let files: Vec<PathBuf> = grasp_files(&root().join("examples/errors"))
        .into_iter()
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("demo_")
        })
        .collect();
    assert!(files.len() >= 4, "{files:?}");
    let mut covered = Vec::new();
    for p in &files {
        let text = std::fs::read_to_string(p).unwrap();
        let first = text.lines().next().unwrap();
        let want: Vec<String> = first
            .strip_prefix("// expect:")
            .unwrap_or_else(|| panic!("{}: no `// expect:` line", p.display()))
            .split_whitespace()
            .map(str::to_string)
            .collect();
        let (got, _) = all_codes(p);
        assert_eq!(got, want, "{}", p.display());
        covered.extend(want);
    }
    for code in ["E0601", "E0602", "E0603", "E0604"] {
        assert!(covered.iter().any(|c| c == code), "no example for {code}");
    }
}

// ---------------------------------------------------------------- scale

/// A long demo: a hand that picks up, moves and puts down objects in turn,
/// with drawers opening and closing. `distinct` makes every object new (so
/// no two states are the same query); otherwise four objects recur.
fn long_demo(steps: usize, distinct: bool) -> String {
    let mut s = String::with_capacity(steps * 160);
    s.push_str("use std::video2demo\n\ndemo long {\n");
    for i in 0..steps {
        let t = i + 1;
        let obj = if distinct {
            format!("obj{}", i / 2)
        } else {
            format!("obj{}", (i / 2) % 4)
        };
        let other = if distinct {
            format!("mark{i}")
        } else {
            "table".to_string()
        };
        if i % 2 == 0 {
            s.push_str(&format!(
                "  t {t} {{ start: hand_is_empty(), is_on_top_of({obj}, {other}) action: pick_up({obj}) \
                 end: human_is_holding({obj}), not is_on_top_of({obj}, {other}) }}\n"
            ));
        } else {
            s.push_str(&format!(
                "  t {t} {{ start: human_is_holding({obj}), is_left_of({obj}, {other}) action: place_down_at({obj}, {other}) \
                 end: hand_is_empty(), is_on_top_of({obj}, {other}), is_underneath({other}, {obj}) }}\n"
            ));
        }
    }
    s.push_str("}\n");
    s
}

/// A long demo of random but consistent states: instant k is a world drawn
/// from seed k (the end of one timestep and the start of the next are each
/// a random part of the same world), so states seldom repeat even up to a
/// renaming of entities.
fn random_demo(steps: usize) -> String {
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self, n: u64) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 33) % n
        }
        fn entity(&mut self) -> String {
            format!("e{}", self.next(12))
        }
        fn two(&mut self) -> (String, String) {
            let a = self.next(12);
            let b = (a + 1 + self.next(11)) % 12;
            (format!("e{a}"), format!("e{b}"))
        }
    }
    fn world(k: usize, part: u64) -> Vec<String> {
        let mut r = Lcg(k as u64 * 0x9e37_79b9 + 17);
        let mut all: Vec<Vec<String>> = Vec::new();
        let e = r.entity();
        all.push(vec![if r.next(2) == 0 {
            "hand_is_empty()".into()
        } else {
            format!("human_is_holding({e})")
        }]);
        let e = r.entity();
        all.push(vec![match r.next(4) {
            0 => format!("is_open({e})"),
            1 => format!("is_closed({e})"),
            2 => format!("not is_open({e})"),
            _ => format!("not is_closed({e})"),
        }]);
        let (a, b) = r.two();
        let mut left = vec![format!("is_left_of({a}, {b})")];
        match r.next(3) {
            0 => left.push(format!("is_right_of({b}, {a})")),
            1 => left.push(format!("not is_left_of({b}, {a})")),
            _ => {}
        }
        all.push(left);
        let (a, b) = r.two();
        let mut top = vec![format!("is_on_top_of({a}, {b})")];
        if r.next(2) == 0 {
            top.push(format!("is_underneath({b}, {a})"));
        }
        all.push(top);
        let (a, b) = r.two();
        all.push(vec![if r.next(2) == 0 {
            format!("is_inside({a}, {b})")
        } else {
            format!("not is_inside({b}, {a})")
        }]);
        let e = r.entity();
        all.push(vec![match r.next(3) {
            0 => format!("is_on({e})"),
            1 => format!("is_off({e})"),
            _ => format!("not is_on({e})"),
        }]);
        let (a, b) = r.two();
        all.push(vec![if r.next(2) == 0 {
            format!("is_filled_with({a}, {b})")
        } else {
            format!("is_empty({a})")
        }]);
        let e = r.entity();
        all.push(vec![if r.next(2) == 0 {
            format!("is_wet({e})")
        } else {
            format!("not is_wet({e})")
        }]);
        // A random part of the world: each group with probability 3/5.
        let mut pick = Lcg(k as u64 * 31 + part);
        let first = all.first().cloned().unwrap_or_default();
        let out: Vec<String> = all
            .into_iter()
            .filter(|_| pick.next(5) < 3)
            .flatten()
            .collect();
        if out.is_empty() {
            first
        } else {
            out
        }
    }
    let mut s = String::with_capacity(steps * 200);
    s.push_str("use std::video2demo\n\ndemo random {\n");
    for i in 0..steps {
        s.push_str(&format!(
            "  t {} {{ start: {} action: do_something(e{}) end: {} }}\n",
            i + 1,
            world(i, 1).join(", "),
            i % 12,
            world(i + 1, 2).join(", ")
        ));
    }
    s.push_str("}\n");
    s
}

fn time_long_demo(distinct: bool) {
    let n = 100_000;
    let src = long_demo(n, distinct);
    time_demo(
        src,
        n,
        if distinct {
            "all objects distinct"
        } else {
            "four objects recur"
        },
    );
}

/// On-CPU time of this thread so far (Linux), which a loaded machine does
/// not inflate as it does wall-clock time.
fn thread_cpu() -> Option<std::time::Duration> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = text.split_whitespace().next()?.parse().ok()?;
    Some(std::time::Duration::from_nanos(ns))
}

fn cpu_between(a: Option<std::time::Duration>, b: Option<std::time::Duration>) -> String {
    match (a, b) {
        (Some(a), Some(b)) => format!(" ({:.2?} on CPU)", b.saturating_sub(a)),
        _ => String::new(),
    }
}

fn time_demo(src: String, n: usize, what: &str) {
    let mut s = Session::new();
    let f = s.add_file("long.grasp", src);
    let (t0, c0) = (Instant::now(), thread_cpu());
    let out = typecheck(&s, f);
    let (t1, c1) = (Instant::now(), thread_cpu());
    let report = check_demos(&out.program, Default::default());
    let (t2, c2) = (Instant::now(), thread_cpu());
    eprintln!(
        "{n} timesteps ({what}): parse+typecheck {:.2?}{}, check_demos {:.2?}{} ({} distinct queries decided by the quick search, {} sent to the solver, solver {:.2?})",
        t1 - t0,
        cpu_between(c0, c1),
        t2 - t1,
        cpu_between(c1, c2),
        report.presolved,
        report.queries,
        report.solver_time
    );
    assert!(out.diagnostics.is_empty(), "{:?}", out.diagnostics.first());
    assert!(
        report.diagnostics.is_empty(),
        "{:?}",
        report.diagnostics.first()
    );
    assert!(report.unknown.is_empty(), "{:?}", report.unknown.first());
}

#[test]
fn a_100_000_timestep_demo_with_recurring_states() {
    time_long_demo(false);
}

#[test]
fn a_100_000_timestep_demo_with_distinct_states() {
    time_long_demo(true);
}

/// 100 000 timesteps in release builds; 20 000 in debug builds, where the
/// unoptimised grounding of a quarter of a million distinct queries takes
/// a while (`cargo test --release -- --nocapture 100_000` for the figures).
#[test]
fn a_100_000_timestep_demo_of_random_states() {
    let n = if cfg!(debug_assertions) {
        20_000
    } else {
        100_000
    };
    time_demo(random_demo(n), n, "random states");
}

#[test]
fn random_states_agree_with_the_solver() {
    // The quick search against the solver on a few hundred varied queries.
    let c = check(&random_demo(300));
    c.clean();
    assert!(c.report.presolved > 300, "{}", c.report.presolved);
}

#[test]
fn an_error_late_in_a_long_demo_is_found() {
    let mut src = long_demo(2_000, true);
    let tail = src.rfind("  t 2000").unwrap();
    src.insert_str(tail, "  t 1999 { start: is_open(lid), is_closed(lid) }\n");
    // Renumber: the inserted timestep duplicates 1999 (E0104 or similar from
    // the type checker is not what this test is about), so compare demo
    // diagnostics only.
    let c = check(&src);
    assert_eq!(c.report.diagnostics.len(), 1, "{:#?}", c.report.diagnostics);
    assert_eq!(c.report.diagnostics[0].code, Code::DemoInconsistent);
    assert_eq!(c.slice(c.report.diagnostics[0].span), "is_open(lid)");
}
