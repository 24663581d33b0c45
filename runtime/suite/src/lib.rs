//! A LongVILBench-shaped benchmark with injected VLM errors: the task
//! generator (`gen`), the mutation engine of LongVIL's error types
//! (`mutate`), each task's demonstration (`demo`), the seeded random
//! streams (`rng`: a suite depends on its seed only), and the manifest that
//! lists a suite's files. `grasp bench-suite generate` writes a suite from
//! [`build`]; `grasp bench-suite run` checks it.

#![warn(missing_docs)]

pub mod check;
pub mod demo;
pub mod gen;
pub mod mutate;
pub mod rng;

pub use gen::{generate, Task};
pub use mutate::{mutate, ErrorType};

/// The manifest entry of one file.
#[derive(serde::Serialize, serde::Deserialize, Debug, Clone)]
pub struct FileEntry {
    /// The file's path, relative to the suite's directory
    /// (`level1/<id>/task.json`).
    pub file: String,
    /// The error type of a mutant; absent for the correct task.
    #[serde(rename = "type", skip_serializing_if = "Option::is_none", default)]
    pub kind: Option<String>,
    /// The plan step (1-based) a mutant's mutation touches; absent for the
    /// correct task.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub step: Option<usize>,
    /// What a mutant's mutation changed, in words; absent for the correct task.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub description: Option<String>,
}

/// The manifest entry of one task: what it is, and its files.
#[derive(serde::Serialize, serde::Deserialize, Debug)]
pub struct TaskEntry {
    /// The task's id (`level1_4_blockmanipulation_0`).
    pub id: String,
    /// Its level, 1 to 3.
    pub level: u8,
    /// Its category's `class` (`blockmanipulation`, ...).
    pub class: String,
    /// The number of actions of its plan.
    pub actions: usize,
    /// The file of the correct task.
    pub task: FileEntry,
    /// The files of its mutants, one per error type that applies to it.
    pub mutants: Vec<FileEntry>,
    /// The demonstration of the correct plan (Video2Demo JSON).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub demo: Option<String>,
    /// The wrong fact the demonstration was given (`--demo-wrong`).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub demo_wrong: Option<String>,
}

/// A suite's manifest (`suite.json`): every task with its files.
#[derive(serde::Serialize, serde::Deserialize, Debug)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`]; `bench-suite run` refuses any other.
    pub format: String,
    /// The seed the suite was generated from.
    pub seed: u64,
    /// Every task, level by level.
    pub tasks: Vec<TaskEntry>,
}

/// The `format` of the manifests this version writes and reads.
pub const MANIFEST_FORMAT: &str = "grasp bench-suite 1";

/// The most tasks per level a suite may have: each is drawn and verified,
/// so 1 000 already takes about a minute; more is a typo, not a benchmark.
pub const MAX_PER_LEVEL: usize = 1000;

/// A correct task and its labelled mutants.
pub type Suite = Vec<(Task, Vec<(Task, gen::MutationLabel)>)>;

/// Generate the suite of `seed` in memory: the tasks with their mutants.
pub fn build(seed: u64, per_level: usize) -> Result<Suite, String> {
    let tasks = generate(seed, per_level)?;
    Ok(tasks
        .into_iter()
        .map(|t| {
            let mutants = ErrorType::ALL
                .into_iter()
                .filter_map(|e| {
                    let mut r = rng::Rng::derive(seed, &format!("mutant/{}/{}", t.id, e.id()));
                    mutate(&t, e, &mut r)
                })
                .collect();
            (t, mutants)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing)]
    use super::*;
    use grasp_compiler::{InputFormat, Session};
    use grasp_verify::Compile;

    fn files(suite: &Suite) -> Vec<String> {
        suite
            .iter()
            .flat_map(|(t, ms)| {
                std::iter::once(t.to_json(None)).chain(ms.iter().map(|(m, l)| m.to_json(Some(l))))
            })
            .collect()
    }

    #[test]
    fn a_suite_is_a_function_of_its_seed() {
        let (a, b, c) = (
            build(7, 1).unwrap(),
            build(7, 1).unwrap(),
            build(8, 1).unwrap(),
        );
        assert_eq!(files(&a), files(&b));
        assert_ne!(files(&a), files(&c));
        // One task per level, in level order.
        let levels: Vec<u8> = a.iter().map(|(t, _)| t.level).collect();
        assert_eq!(levels, [1, 2, 3]);
    }

    #[test]
    fn each_mutant_is_labelled_with_its_type_and_a_step_of_the_plan() {
        for (task, mutants) in build(3, 1).unwrap() {
            assert!(!mutants.is_empty(), "{} has no mutant", task.id);
            for (m, label) in &mutants {
                assert!(
                    ErrorType::ALL.iter().any(|e| e.id() == label.kind),
                    "{}",
                    label.kind
                );
                assert!(
                    (1..=task.steps.len().max(m.steps.len())).contains(&label.step),
                    "{}: step {} of {}",
                    label.kind,
                    label.step,
                    task.steps.len()
                );
                assert_ne!(
                    m.to_json(None),
                    task.to_json(None),
                    "{} changes nothing",
                    label.kind
                );
            }
        }
    }

    #[test]
    fn a_demonstration_reads_back_without_errors() {
        for (task, _) in build(5, 1).unwrap() {
            let json = task.to_json(None);
            let mut r = rng::Rng::derive(5, &format!("demo/{}", task.id));
            let demo = demo::demonstration(&task.id, &json, demo::Noise::DEFAULT, &mut r).unwrap();
            let mut s = Session::new();
            let f = s.add_file("demo.json", demo.json);
            let out = s.compile(f, InputFormat::Video2Demo);
            assert!(!out.has_errors(), "{}: {:#?}", task.id, out.diagnostics);
            assert!(!out.program.demos.is_empty());
        }
    }
}
