//! Every file of `../shared/corpus/` that is an input format (prompts, agent
//! logs, keyframe lists and scores are not) is imported and checked: no
//! panic, and either a program or diagnostics whose spans lie inside the
//! files. The summary — files per format, clean, diagnosed, by code — is a
//! snapshot. Skipped when `../shared` is absent.
#![cfg(test)]

mod common;
use common::files_under;
use grasp_compiler::import::{detect, format_name};
use grasp_compiler::Session;
use grasp_verify::Compile;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `../shared/corpus`, or `None` (and a line saying the test skips) on a
/// machine without it.
fn corpus_dir() -> Option<PathBuf> {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/corpus");
    if !corpus.exists() {
        println!("skipped: ../shared is absent");
        return None;
    }
    Some(corpus)
}

#[derive(Default)]
struct Row {
    files: usize,
    clean: usize,
    diagnosed: usize,
    codes: BTreeMap<String, usize>,
}

#[test]
fn every_corpus_input_imports_and_checks() {
    let Some(corpus) = corpus_dir() else { return };
    let files = files_under(&corpus, |_| true);
    let mut rows: BTreeMap<&str, Row> = BTreeMap::new();
    let mut skipped = 0;
    let mut problems = Vec::new();
    for path in &files {
        let Ok(text) = std::fs::read_to_string(path) else {
            skipped += 1;
            continue;
        };
        let name = path.display().to_string();
        let Some(format) = detect(&name, &text) else {
            skipped += 1;
            continue;
        };
        let fname = format_name(format, &text);
        let result = std::panic::catch_unwind(|| {
            let mut s = Session::new();
            let f = s.add_file(name.clone(), text.clone());
            let out = s.compile(f, format);
            let mut bad_spans = Vec::new();
            for d in &out.diagnostics {
                for sp in std::iter::once(d.span).chain(d.labels.iter().map(|l| l.span)) {
                    let len = s.sources.text(sp.file).len();
                    if sp.end as usize > len || sp.start > sp.end {
                        bad_spans.push(format!(
                            "{}: span {:?} outside its file",
                            d.code.as_str(),
                            sp
                        ));
                    }
                }
            }
            (
                out.has_errors(),
                out.diagnostics
                    .iter()
                    .map(|d| format!("{} {}", d.code.as_str(), d.severity.as_str()))
                    .collect::<Vec<_>>(),
                bad_spans,
            )
        });
        let row = rows.entry(fname).or_default();
        row.files += 1;
        match result {
            Err(_) => problems.push(format!("{name}: panicked")),
            Ok((errors, codes, bad)) => {
                problems.extend(bad.into_iter().map(|b| format!("{name}: {b}")));
                if errors {
                    row.diagnosed += 1;
                } else {
                    row.clean += 1;
                }
                for c in codes {
                    *row.codes.entry(c).or_default() += 1;
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    let mut table = format!(
        "{:<20} {:>6} {:>6} {:>9}  codes\n",
        "format", "files", "clean", "diagnosed"
    );
    for (f, r) in &rows {
        let codes: Vec<String> = r.codes.iter().map(|(c, n)| format!("{c} ×{n}")).collect();
        table.push_str(&format!(
            "{:<20} {:>6} {:>6} {:>9}  {}\n",
            f,
            r.files,
            r.clean,
            r.diagnosed,
            codes.join(", ")
        ));
    }
    table.push_str(&format!("not an input format: {skipped} files\n"));
    println!("{table}");
    let total: usize = rows.values().map(|r| r.files).sum();
    assert!(total >= 785, "only {total} input files were found");
    insta::assert_snapshot!(table);
}

/// LongVIL's one shipped task runs on the simulated arm in its own world
/// (`std::longvil`: the UR5e at the origin reaching toward −y) and ends
/// where the symbolic executor ends. Skipped when `../shared` is absent.
#[test]
fn the_longvil_example_runs_in_sim_in_its_own_world() {
    let Some(corpus) = corpus_dir() else { return };
    let example = corpus.join("longvil/data/example/example/example.json");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_grasp"))
        .args(["run", example.to_str().unwrap(), "--backend", "sim"])
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && out.contains("agrees with the symbolic executor"),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        out.contains("on_top_of(red cylinder, blue hexagonalprism)"),
        "{out}"
    );
}

/// One door per input: `grasp check` accepts a file exactly when
/// `import::sniff` tells its format (it refuses the rest with exit 2, "cannot
/// tell the format"), and every file the corpus walker takes as an input
/// (`import::detect`) is read in the format `sniff` gives it. Over every
/// corpus file but the Demo2Code code outputs, of which every 25th.
/// Skipped when `../shared` is absent.
#[test]
fn check_and_the_importers_accept_the_same_files() {
    let Some(corpus) = corpus_dir() else { return };
    let files = files_under(&corpus, |_| true);
    let mut txt = 0;
    let mut compared = 0;
    for path in &files {
        let name = path.display().to_string();
        if name.ends_with(".txt") {
            txt += 1;
            if txt % 25 != 0 {
                continue;
            }
        }
        let Ok(text) = std::fs::read_to_string(path) else {
            continue;
        };
        let sniffed = grasp_compiler::import::sniff(&name, &text);
        if let Some(f) = detect(&name, &text) {
            assert_eq!(Some(f), sniffed, "{name}");
        }
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_grasp"))
            .args(["check", "--no-verify", &name])
            .output()
            .unwrap();
        let refused = o.status.code() == Some(2);
        assert_eq!(
            refused,
            sniffed.is_none(),
            "{name}: sniff says {sniffed:?}, check exits {:?}: {}",
            o.status.code(),
            String::from_utf8_lossy(&o.stderr)
        );
        compared += 1;
    }
    assert!(compared > 100, "only {compared} files compared");
}
