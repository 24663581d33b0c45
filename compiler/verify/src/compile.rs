//! The whole check of a file: the front end ([`Session::check_parsed_with`])
//! and, when it found no error, the verifier (plan, demonstrations, the plan
//! against its demonstrations). One budget covers the whole file.

use crate::solver::SolverOptions;
use crate::spec::SpecFinding;
use grasp_compiler::codes::Stage;
use grasp_compiler::diagnostic::sort_diagnostics;
use grasp_compiler::source::{FileId, Span};
use grasp_compiler::syntax::Parsed;
use grasp_compiler::{InputFormat, Output, Session};

/// What `compile` does beyond typechecking.
#[derive(Debug, Clone, Copy)]
pub struct CompileOptions {
    /// Run the verifier (z3) after a clean typecheck.
    pub verify: bool,
    /// Predicates outside the declared vocabulary are errors in demos.
    pub strict: bool,
    /// The verifier's time limits, budget and `--dump-smt`.
    pub solver: SolverOptions,
}

impl Default for CompileOptions {
    fn default() -> Self {
        CompileOptions {
            verify: true,
            strict: false,
            solver: SolverOptions::default(),
        }
    }
}

/// Compiling and verifying the files of a [`Session`].
pub trait Compile {
    /// Parse or import, resolve, typecheck, lower and verify a file.
    fn compile(&self, file: FileId, format: InputFormat) -> Output {
        self.compile_with(file, format, CompileOptions::default())
    }

    /// [`Compile::compile`] with options.
    fn compile_with(&self, file: FileId, format: InputFormat, opts: CompileOptions) -> Output;

    /// Resolve, typecheck, lower and verify an already parsed (or
    /// imported) file.
    fn compile_parsed(&self, parsed: Parsed, opts: CompileOptions) -> Output;

    /// `grasp check TASK --demo DEMO`: compare the plan of `task` with the
    /// demonstrations of `demo` (another file of this session, compiled and
    /// verified). A demonstration with errors of its own (E06, or any error
    /// of its file) is not used: one W0701 on the task says so.
    fn check_against_demo(&self, task: &mut Output, demo: &Output);
}

impl Compile for Session {
    fn compile_with(&self, file: FileId, format: InputFormat, opts: CompileOptions) -> Output {
        let parsed = self.parse(file, format);
        self.compile_parsed(parsed, opts)
    }

    fn compile_parsed(&self, parsed: Parsed, opts: CompileOptions) -> Output {
        let mut out = self.check_parsed_with(parsed, opts.strict);
        if opts.verify && !out.has_errors() {
            verify(&mut out, opts);
        }
        out
    }

    fn check_against_demo(&self, task: &mut Output, demo: &Output) {
        if task.program.plan.is_empty() || task.has_errors() {
            return;
        }
        let plan_span = task
            .program
            .plan
            .first()
            .map_or(Span::default(), |s| s.span);
        if demo.has_errors() || demo.program.demos.is_empty() {
            let finding = SpecFinding::Unusable {
                plan: plan_span,
                empty: demo.program.demos.is_empty(),
            };
            task.diagnostics.push(finding.diagnostic());
            return;
        }
        for d in &demo.program.demos {
            let spec = crate::spec::check_against_demo(&task.program, &demo.program, d);
            task.diagnostics
                .extend(spec.findings.into_iter().map(SpecFinding::diagnostic));
        }
        sort_diagnostics(&mut task.diagnostics);
    }
}

/// Verify a file the front end passed: its plan, its demonstrations and,
/// when both are there and the demonstrations are consistent, the plan
/// against them.
fn verify(out: &mut Output, mut opts: CompileOptions) {
    // The file's terms live until its verification ends (see `KeepAlive`).
    let _terms = crate::term::KeepAlive::new();
    // One budget for the whole file: the plan and the demos.
    opts.solver = opts.solver.started();
    let report = crate::plan::verify_plan(&out.program, opts.solver);
    out.diagnostics.extend(report.diagnostics);
    out.smt2.extend(report.smt2);
    out.stats.queries += report.queries;
    out.stats.solver_time += report.solver_time;
    if !out.program.demos.is_empty() {
        let demos = crate::demo::check_demos(&out.program, opts.solver);
        out.diagnostics.extend(demos.diagnostics);
        for (query, span, reason) in demos.unknown {
            let finding = crate::demo::findings::DemoFinding::Undecided {
                span,
                query,
                reason,
            };
            out.diagnostics.extend(finding.diagnostic());
        }
        out.smt2.extend(demos.smt2);
        out.stats.queries += demos.queries;
        out.stats.solver_time += demos.solver_time;
        // A demonstration beside a plan is its specification, when it is
        // consistent (E06 says where it is not).
        if !out.program.plan.is_empty()
            && !out
                .diagnostics
                .iter()
                .any(|d| d.is_error() && d.code.stage() == Stage::Demo)
        {
            for demo in &out.program.demos {
                let spec = crate::spec::check_against_demo(&out.program, &out.program, demo);
                out.diagnostics
                    .extend(spec.findings.into_iter().map(SpecFinding::diagnostic));
            }
        }
    }
    sort_diagnostics(&mut out.diagnostics);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bundled_example_checks_lowers_and_verifies() {
        let mut s = Session::new();
        let text = include_str!("../../../examples/blocks.grasp");
        let f = s.add_file("blocks.grasp", text);
        let out = s.compile(f, InputFormat::Grasp);
        assert!(out.diagnostics.is_empty(), "{:#?}", out.diagnostics);
        assert!(out.stats.queries > 0, "the plan was verified");
        assert!(!out.program.plan.is_empty());
        // The front end alone finds nothing either, and asks no query.
        let front = s.typecheck(f, InputFormat::Grasp);
        assert!(front.diagnostics.is_empty(), "{:#?}", front.diagnostics);
        assert_eq!(front.stats.queries, 0);
    }
}
