//! `grasp bench-suite`: a LongVILBench-shaped benchmark with injected VLM
//! errors, and the detection table of the verifier on it.
//!
//! `generate --seed N OUT/` writes `OUT/suite.json` (the manifest) and, per
//! task, `OUT/level<L>/<id>/task.json` with its mutants beside it in
//! `OUT/level<L>/<id>/mutants/<error type>.json`. `run OUT/` checks every
//! file and prints, per error type, how many mutants were caught and by
//! which group of codes, how many correct tasks were flagged, and the time
//! taken. Beside each task, `demo.json` is the demonstration of its
//! correct plan (Video2Demo JSON, with noise: see `demo`); `run --demo`
//! checks every file against it too (`grasp check --demo`) and adds the
//! "with demo" columns.
//!
//! The generator, the mutation engine, the demonstrations and the manifest
//! are the library `grasp-suite` (`runtime/suite`); this module writes a
//! suite's files and `run` checks them.

mod run;

use clap::Subcommand;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use grasp_suite::{
    build, demo, gen::MutationLabel, rng, FileEntry, Manifest, Task, TaskEntry, MANIFEST_FORMAT,
    MAX_PER_LEVEL,
};

#[derive(Subcommand, Debug)]
#[command(defer = true)]
pub enum SuiteCommand {
    /// Write a LongVILBench-shaped suite: 3 levels × N tasks (block
    /// manipulation, tabletop cleanup, vegetable sorting in turn) in the
    /// real task-JSON schema, each with its mutants beside it.
    Generate {
        /// The seed: the same seed writes the same suite.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Tasks per level (LongVILBench has 50).
        #[arg(long, default_value_t = 50, value_name = "N")]
        per_level: usize,
        /// Percent of tasks whose demonstration has one wrong spatial fact
        /// (a model that misread a frame).
        #[arg(long, default_value_t = 0.0, value_name = "PERCENT")]
        demo_wrong: f64,
        /// Percent of a demonstration's facts left out, as a model leaves
        /// them out (a third of the rest are written as converses or
        /// synonyms).
        #[arg(long, default_value_t = 10.0, value_name = "PERCENT")]
        demo_drop: f64,
        /// The directory to write; it must be empty or not exist.
        out: PathBuf,
    },
    /// Check every task and mutant of a suite and print the detection table.
    Run {
        /// A directory written by `bench-suite generate`.
        dir: PathBuf,
        /// `human`: the table on stdout; `json`: one JSON object.
        #[arg(long, value_enum, default_value_t = run::Format::Human)]
        format: run::Format,
        /// List every mutant that was not caught, with its description.
        #[arg(long)]
        explain: bool,
        /// No progress bar on stderr (it is shown only on a terminal).
        #[arg(long)]
        no_progress: bool,
        /// Threads checking tasks at once (default: the machine's cores).
        #[arg(long, short = 'j', value_name = "N")]
        jobs: Option<usize>,
        /// Check every file against its task's demonstration too
        /// (`demo.json`): the table gains the "with demo" columns.
        #[arg(long)]
        demo: bool,
    },
}

pub fn run(cmd: SuiteCommand) -> ExitCode {
    match cmd {
        SuiteCommand::Generate {
            seed,
            per_level,
            demo_wrong,
            demo_drop,
            out,
        } => match write_suite(seed, per_level, demo_wrong, demo_drop, &out) {
            Ok(summary) => {
                outln!("{summary}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                errln!("error: {e}");
                ExitCode::from(2)
            }
        },
        SuiteCommand::Run {
            dir,
            format,
            explain,
            no_progress,
            jobs,
            demo,
        } => {
            let jobs = jobs.unwrap_or_else(|| {
                std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
            });
            run::run(&dir, format, explain, !no_progress, jobs, demo)
        }
    }
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)
            .map_err(|e| format!("cannot create `{}`: {e}", parent.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("cannot write `{}`: {e}", path.display()))
}

/// `grasp bench-suite generate`: the suite of `seed` written to `out`
/// (which must be new or empty), each task with its demonstration and
/// mutants, and the manifest; what was written, in one line.
fn write_suite(
    seed: u64,
    per_level: usize,
    demo_wrong: f64,
    demo_drop: f64,
    out: &Path,
) -> Result<String, String> {
    let noise = demo_noise(per_level, demo_wrong, demo_drop)?;
    if out.exists() {
        let mut entries =
            std::fs::read_dir(out).map_err(|e| format!("cannot read `{}`: {e}", out.display()))?;
        if entries.next().is_some() {
            return Err(format!(
                "`{}` is not empty; give a new directory (a suite is never written over another)",
                out.display()
            ));
        }
    }
    let suite = build(seed, per_level)?;
    let mut manifest = Manifest {
        format: MANIFEST_FORMAT.into(),
        seed,
        tasks: Vec::new(),
    };
    let mut files = 0;
    for (task, mutants) in &suite {
        let entry = write_task(out, seed, noise, task, mutants)?;
        files += 1 + entry.mutants.len();
        manifest.tasks.push(entry);
    }
    let text = serde_json::to_string_pretty(&manifest).map_err(|e| e.to_string())? + "\n";
    write(&out.join("suite.json"), &text)?;
    Ok(format!(
        "wrote {} tasks with their demonstrations and {} mutants ({files} files) to {} (seed {seed})",
        suite.len(),
        files - suite.len(),
        out.display()
    ))
}

/// The demonstrations' noise from the percentages given, once the
/// arguments are known to be in range.
fn demo_noise(per_level: usize, demo_wrong: f64, demo_drop: f64) -> Result<demo::Noise, String> {
    if per_level == 0 || per_level > MAX_PER_LEVEL {
        return Err(format!(
            "`--per-level` must be between 1 and {MAX_PER_LEVEL} (LongVILBench has 50)"
        ));
    }
    for (flag, v) in [("--demo-wrong", demo_wrong), ("--demo-drop", demo_drop)] {
        if !(0.0..=100.0).contains(&v) {
            return Err(format!("`{flag}` is a percentage, between 0 and 100"));
        }
    }
    Ok(demo::Noise {
        wrong: demo_wrong / 100.0,
        drop: demo_drop / 100.0,
        ..demo::Noise::DEFAULT
    })
}

/// One task's files under `out` (`levelN/ID/task.json`, `demo.json`,
/// `mutants/KIND.json`) and its manifest entry.
fn write_task(
    out: &Path,
    seed: u64,
    noise: demo::Noise,
    task: &Task,
    mutants: &[(Task, MutationLabel)],
) -> Result<TaskEntry, String> {
    let dir = format!("level{}/{}", task.level, task.id);
    let task_file = format!("{dir}/task.json");
    let task_json = task.to_json(None);
    write(&out.join(&task_file), &task_json)?;
    let demo_file = format!("{dir}/demo.json");
    let mut r = rng::Rng::derive(seed, &format!("demo/{}", task.id));
    let demonstration = demo::demonstration(&task.id, &task_json, noise, &mut r)?;
    write(&out.join(&demo_file), &demonstration.json)?;
    let mut entries = Vec::new();
    for (m, label) in mutants {
        let file = format!("{dir}/mutants/{}.json", label.kind);
        write(&out.join(&file), &m.to_json(Some(label)))?;
        entries.push(FileEntry {
            file,
            kind: Some(label.kind.clone()),
            step: Some(label.step),
            description: Some(label.description.clone()),
        });
    }
    Ok(TaskEntry {
        id: task.id.clone(),
        level: task.level,
        class: task.category.class().into(),
        actions: task.steps.len(),
        task: FileEntry {
            file: task_file,
            kind: None,
            step: None,
            description: None,
        },
        mutants: entries,
        demo: Some(demo_file),
        demo_wrong: demonstration.wrong,
    })
}
