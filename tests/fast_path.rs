//! The verifier's fast paths (`grasp_verify::fast`: verdicts the
//! file's own scene decides, the properties that hold asked at once,
//! footprint tests the base decides folded as built) against the full
//! solver path, on every task and mutant of generated suites of several
//! seeds, on every example and error example, and on grid programs of up
//! to 40 objects: the same diagnostics, field for field (code, severity,
//! span, message, labels), except that a finding with a counterexample may
//! come with another one (its help spells it out): the folded formulas are
//! smaller, and the solver may pick another model of them. Those are
//! counted; every counterexample of the error examples, found with the fast
//! paths on, is replayed in the executor by `runtime/tests/replay.rs`. The
//! fast path must also have saved queries somewhere, so that the comparison
//! is not vacuous.
//!
//! `GRASP_FAST_PATH_PER_LEVEL` (default 4) sets the suites' tasks per level
//! and `GRASP_FAST_PATH_SEEDS` (default `1,2,3`) their seeds; a full-size
//! run is `GRASP_FAST_PATH_PER_LEVEL=50 cargo test --release --test
//! fast_path`.
#![cfg(test)]

mod common;
use common::{files_under, has_extension};

use grasp_compiler::{InputFormat, Session};
use grasp_verify::fast;
use grasp_verify::Compile;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Every input file under `dir` (`.grasp`, `.json`, `.txt`), sorted; not
/// the suite index or the sidecars.
fn inputs(dir: &Path, out: &mut Vec<PathBuf>) {
    out.extend(files_under(dir, |p| {
        has_extension(p, &["grasp", "json", "txt"])
            && p.file_name().and_then(|n| n.to_str()) != Some("suite.json")
    }));
    out.sort();
}

/// The diagnostics of one file with the fast paths on or off: every field
/// but the model-derived ones (the counterexample and the help that spells
/// it out, of a diagnostic that has one), those fields alone, and the
/// number of solver queries.
fn check(path: &Path, fast_on: bool) -> (String, String, usize) {
    fast::scoped(fast_on, || {
        let mut s = Session::new();
        let bytes = std::fs::read(path).unwrap();
        let (file, bad) = s.add_bytes(path.display().to_string(), bytes);
        let format = match path.extension().and_then(|e| e.to_str()) {
            Some("json") => InputFormat::LongVil,
            Some("txt") => InputFormat::Demo2Code,
            _ => InputFormat::Grasp,
        };
        let out = s.compile(file, format);
        let mut models = String::new();
        let verdicts: Vec<_> = out
            .diagnostics
            .iter()
            .cloned()
            .map(|mut d| {
                if d.counterexample.is_some() {
                    models.push_str(&format!("{:?} {:?}\n", d.counterexample, d.help));
                    d.counterexample = Some(Vec::new());
                    d.help = d.help.map(|_| "(the counterexample in words)".into());
                }
                d
            })
            .collect();
        let mut diags = format!("{verdicts:#?}");
        if let Some(d) = bad {
            diags.push_str(&format!("{d:#?}"));
        }
        (diags, models, out.stats.queries)
    })
}

/// A grid of `objects` cubes 9 cm apart and a plan that moves `c0` from
/// one to the next (`scripts/scaling.py` writes the same programs); with
/// `mutate`, step 3 grasps `c5` instead of `c0`.
fn grid_program(steps: usize, objects: usize, mutate: bool) -> String {
    let mut out = String::from("use std::tabletop\nscene {\n");
    for k in 0..objects {
        let (r, c) = (k / 7, k % 7);
        out.push_str(&format!(
            "  c{k}: cube {{ at: ({:.2}, {:.2}, 0.03) }}\n",
            0.35 + 0.09 * r as f64,
            -0.27 + 0.09 * c as f64
        ));
    }
    let (mut plan, mut code) = (String::from("}\nplan {\n"), String::from("}\ncode {\n"));
    for n in 1..=steps {
        if n % 2 == 1 {
            plan.push_str(&format!("  {n}: pick c0\n"));
            let o = if mutate && n == 3 { 5 } else { 0 };
            code.push_str(&format!("  step {n} {{ moveto(getpos(c{o})) pick() }}\n"));
        } else {
            let t = (n / 2 - 1) % (objects - 1) + 1;
            plan.push_str(&format!("  {n}: place c0 top c{t}\n"));
            code.push_str(&format!(
                "  step {n} {{ moveto(getpos(c{t}, top)) place() }}\n"
            ));
        }
    }
    format!("{out}{plan}{code}}}\n")
}

fn env_or(name: &str, default: &str) -> String {
    std::env::var(name).unwrap_or_else(|_| default.to_string())
}

#[test]
fn fast_paths_give_the_full_paths_diagnostics() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = common::TempDir::new("fast", "paths");
    let per_level = env_or("GRASP_FAST_PATH_PER_LEVEL", "4");
    let mut files = Vec::new();
    inputs(&root.join("examples"), &mut files);
    let examples = files.len();
    let seeds = env_or("GRASP_FAST_PATH_SEEDS", "1,2,3");
    for seed in seeds.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let dir = tmp.0.join(format!("s{seed}"));
        let o = Command::new(env!("CARGO_BIN_EXE_grasp"))
            .args(["bench-suite", "generate", "--seed", seed, "--per-level"])
            .arg(&per_level)
            .arg(&dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        inputs(&dir, &mut files);
    }
    let grids = tmp.0.join("grids");
    std::fs::create_dir_all(&grids).unwrap();
    for (steps, objects) in [(16, 12), (10, 24)] {
        for mutate in [false, true] {
            let path = grids.join(format!(
                "s{steps}o{objects}{}.grasp",
                if mutate { "_m" } else { "" }
            ));
            std::fs::write(&path, grid_program(steps, objects, mutate)).unwrap();
            files.push(path);
        }
    }
    let mutants = files
        .iter()
        .filter(|p| p.components().any(|c| c.as_os_str() == "mutants"))
        .count();
    assert!(mutants > 0, "no mutants generated");
    // Both paths on each file, on a few threads (each has its own solver
    // context); the full path first.
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get().min(4));
    let next = std::sync::atomic::AtomicUsize::new(0);
    type Compared = (PathBuf, String, String, bool, usize, usize);
    let results: Vec<Compared> = std::thread::scope(|sc| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                sc.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(p) = files.get(i) else { break };
                        let (full, full_models, qf) = check(p, false);
                        let (quick, quick_models, qq) = check(p, true);
                        let same_models = full_models == quick_models;
                        mine.push((p.clone(), full, quick, same_models, qf, qq));
                    }
                    mine
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    let mut differ = Vec::new();
    let (mut saved, mut faster, mut other_models) = (0, 0, 0);
    for (p, full, quick, same_models, qf, qq) in &results {
        // Another counterexample for the same finding: the fast path's
        // formulas are smaller (footprint tests the base decides are folded),
        // so the solver may pick another model. Each is a real one:
        // `runtime/tests/replay.rs` replays every counterexample of the
        // error examples, found with the fast paths on, in the executor.
        if !same_models {
            other_models += 1;
        }
        if full != quick {
            differ.push(format!(
                "{}:\n--- full path\n{full}\n--- fast path\n{quick}",
                p.display()
            ));
        }
        if qq < qf {
            saved += qf - qq;
            faster += 1;
        }
    }
    eprintln!(
        "fast path: {} files compared ({examples} examples, {} suite tasks, {mutants} mutants; seeds {seeds}, {per_level} per level; 4 grid programs); {faster} needed fewer queries, {saved} queries saved; {other_models} with another counterexample for the same findings",
        results.len(),
        results.len() - examples - mutants - 4
    );
    assert_eq!(results.len(), files.len());
    assert!(
        differ.is_empty(),
        "{} of {} files differ:\n{}",
        differ.len(),
        files.len(),
        differ
            .iter()
            .take(3)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert!(faster > 0, "the fast path never saved a query");
}
