//! `grasp_runtime::metrics::longvil` against LongVIL's own `evaluate.py` (from
//! `../shared/peers/longvil`, skipped when absent): generated suites (every task
//! against itself and against each of its mutants), the corpus example, and
//! hand-written pairs for the evaluator's quirks. All pairs go to one Python process;
//! EMA, SMS and FSA must agree on every pair Python scores, and the pairs grasp
//! drops must be exactly the ones Python raises on or never finishes.

#![cfg(test)]

use grasp_runtime::metrics::longvil::{evaluate_pair, LongvilOutcome};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

const PEER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/peers/longvil");
const CORPUS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/corpus/longvil");
const EXAMPLE_TASK: &str = "data/example/example/example.json";
const EXAMPLE_RESULT: &str = "output/data/example/example/example_clean/gpt-4o-gpt-4o/Result.json";

/// Seconds Python gets per pair before the pair counts as "does not terminate".
const HANG_SECONDS: u32 = 3;

mod common;
use common::{files_under, generate_suite, grasp, has_extension, TempDir};

fn temp_dir(test: &str) -> TempDir {
    TempDir::new("longvil", test)
}

const DRIVER: &str = r#"
import json, signal, sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
import evaluate

class Hang(Exception):
    pass

def on_alarm(signum, frame):
    raise Hang()

signal.signal(signal.SIGALRM, on_alarm)
pairs = json.load(open(sys.argv[2]))
out = []
for gt, pred in pairs:
    signal.alarm(int(sys.argv[3]))
    try:
        r = evaluate.evaluate_pair(Path(gt), Path(pred))
        out.append({"EMA": r["EMA"], "SMS": r["SMS"], "FSA": r["FSA"], "diffs": r["diffs"]})
    except Hang:
        out.append({"hang": True})
    except BaseException as e:
        out.append({"raised": repr(e)})
    finally:
        signal.alarm(0)
json.dump(out, open(sys.argv[4], "w"))
"#;

/// Runs evaluate.py on every pair in one process.
fn oracle(dir: &Path, pairs: &[(PathBuf, PathBuf)]) -> Vec<Value> {
    let driver = dir.join("driver.py");
    std::fs::write(&driver, DRIVER).unwrap();
    let list = dir.join("pairs.json");
    let items: Vec<Value> = pairs
        .iter()
        .map(|(g, p)| json!([g.display().to_string(), p.display().to_string()]))
        .collect();
    std::fs::write(&list, serde_json::to_string(&items).unwrap()).unwrap();
    let out = dir.join("oracle.json");
    let o = Command::new("python3")
        .arg(&driver)
        .arg(PEER)
        .arg(&list)
        .arg(HANG_SECONDS.to_string())
        .arg(&out)
        .output()
        .expect("python3");
    assert!(
        o.status.success(),
        "the Python driver failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: Vec<Value> = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v.len(), pairs.len());
    v
}

/// A `.json` file.
fn json(p: &Path) -> bool {
    has_extension(p, &["json"])
}

/// (reference, prediction) pairs of a generated suite: each task against itself and
/// against each of its mutants.
fn suite_pairs(dir: &Path) -> Vec<(PathBuf, PathBuf)> {
    let files = files_under(dir, json);
    let mut pairs = Vec::new();
    for task in files.iter().filter(|f| f.ends_with("task.json")) {
        pairs.push((task.clone(), task.clone()));
        let mdir = task.parent().unwrap().join("mutants");
        if mdir.is_dir() {
            let ms = files_under(&mdir, json);
            pairs.extend(ms.into_iter().map(|m| (task.clone(), m)));
        }
    }
    pairs
}

/// Hand-written pairs for the evaluator's quirks.
fn quirk_pairs(dir: &Path) -> Vec<(PathBuf, PathBuf)> {
    let world = |code: Value, pre: bool| {
        json!({
            "code": code,
            "object_list": ["red block", "blue block", "green bowl", "drawer", "m"],
            "positions": {
                "red block": {"x": 0.3, "y": 0.2},
                "blue block": {"x": 0.5, "y": 0.2},
                "green bowl": {"x": 0.3, "y": 0.35},
                "drawer": {"x": 0.7, "y": 0.7},
                "m": {"x": 0.9, "y": 0.2}
            },
            "pre_action_sequences": if pre { json!(["open()"]) } else { json!([]) }
        })
    };
    let reference = json!([
        "red = getpos('red block')",
        "moveto(red)",
        "pick()",
        "on_blue = getpos('blue block', 'top')",
        "moveto(on_blue)",
        "place()"
    ]);
    let texts: Vec<(&str, String)> = vec![
        ("fenced", world(json!(["```python\nred = getpos('red block')\nmoveto(red)\npick()\n```", "<begin_code>on_blue = getpos( 'blue block' , 'top' )\nmoveto(on_blue)\nplace()<end_code>"]), false).to_string()),
        ("typographic", world(json!(["red = getpos(‘red block’)", "moveto(red)", "pick()"]), false).to_string()),
        ("unknown-object", world(json!(["x = getpos('purple cube')", "moveto(x)", "pick()"]), false).to_string()),
        ("empty-hand", world(json!(["x = getpos('red block')", "moveto(x)", "place()"]), false).to_string()),
        ("no-moveto", world(json!(["red = getpos('red block')", "pick()", "b = getpos('blue block', 'top')", "place()"]), false).to_string()),
        ("auto-stack", world(json!(["f = getpos('red block', 'front')", "m = getpos('m')", "moveto(m)", "pick()", "moveto(f)", "place()"]), false).to_string()),
        ("stale-top", world(json!(["f = getpos('red block', 'front')", "m = getpos('m')", "moveto(m)", "pick()", "moveto(f)", "place()", "g = getpos('green bowl')", "moveto(g)", "pick()"]), false).to_string()),
        ("cycle", world(json!(["x = getpos('red block', 'top')", "moveto(x)", "pick()", "place()", "b = getpos('blue block')", "moveto(b)", "pick()", "r = getpos('red block')", "moveto(r)", "place()"]), false).to_string()),
        ("closed-drawer", world(json!(["x = getpos('red block')", "moveto(x)", "pick()", "d = getpos('drawer', 'into')", "moveto(d)", "place()"]), false).to_string()),
        ("open-drawer", world(json!(["x = getpos('red block')", "moveto(x)", "pick()", "d = getpos('drawer', 'into')", "moveto(d)", "place()", "close()"]), true).to_string()),
        ("keywords-comments", world(json!(["red = (getpos)(('red' ' block'), k=1) # getpos(", "moveto( red )", "pick()", "b = getpos(u'blue block', \"top\", **extra)", "moveto(b)", "place()"]), false).to_string()),
        ("raw-and-escapes", world(json!(["red = getpos('red\\x20block')", "moveto(red)", "pick()", "b = getpos(r'blue block', '''top''',)", "moveto(b)", "place()"]), false).to_string()),
        ("bytes", world(json!(["red = getpos(b'red block')", "moveto(red)", "pick()"]), false).to_string()),
        ("fstring", world(json!(["red = getpos(f'red block')", "moveto(red)", "pick()"]), false).to_string()),
        ("three-args", world(json!(["red = getpos('red block', 'top', 'x')"]), false).to_string()),
        ("unknown-direction", world(json!(["r = getpos('red block')", "moveto(r)", "pick()", "b = getpos('blue block', 'above')", "moveto(b)", "place()"]), false).to_string()),
        ("nested-items", world(json!([["x = getpos('red block') #"], 7, null, true, {"pick()": 1}, "moveto([\"x)", "pick()"]), false).to_string()),
        ("case-sms", world(json!(["Red = getpos('red block')", "moveto(Red)", "pick()", "On_Blue = getpos(\"blue block\", \"top\")", "moveto(On_Blue)", "place()"]), false).to_string()),
        ("code-dict", world(json!({"pick()": 1, "place()": 2}), false).to_string()),
        ("code-true", world(json!(true), false).to_string()),
        ("code-zero", world(json!(0), false).to_string()),
        ("case-and-quotes", world(json!(["RED = GETPOS(\"Red Block\")", "moveto(RED)", "pick()"]), false).to_string()),
        ("undefined-var", world(json!(["moveto(nowhere)"]), false).to_string()),
        ("ema-equal", world(reference.clone(), false).to_string()),
        ("pick-twice", world(json!(["r = getpos('red block')", "moveto(r)", "pick()", "b = getpos('blue block')", "moveto(b)", "pick()", "t = getpos('green bowl', 'left')", "moveto(t)", "place()"]), false).to_string()),
        ("half-sms", world(json!(["red = getpos('red block')", "moveto(red)", "pick()", "x = getpos('m', 'right')", "moveto(x)", "place()", "open()"]), false).to_string()),
        ("json-nan", "{\"code\": [], \"object_list\": [], \"x\": NaN, \"y\": -Infinity, \"code\": [\"pick()\"]}".to_string()),
        ("json-bom", "\u{feff}{\"code\": []}".to_string()),
        ("json-list", "[1, 2]".to_string()),
        ("json-trailing-comma", "{\"code\": [],}".to_string()),
        ("splitlines", world(json!(["red = getpos('red block')\u{1c}moveto(red)\u{85}pick()\u{2028}b = getpos('blue block', 'top')\u{b}moveto(b)\r\nplace()"]), false).to_string()),
        ("equals-spacing", world(json!(["red  =  getpos('red block' ,  'top' )", "moveto(red)"]), false).to_string()),
    ];
    let ref_path = dir.join("quirk-reference.json");
    std::fs::write(&ref_path, world(reference, false).to_string()).unwrap();
    let mut pairs = Vec::new();
    for (name, text) in texts {
        let p = dir.join(format!("quirk-{name}.json"));
        std::fs::write(&p, text).unwrap();
        pairs.push((ref_path.clone(), p));
    }
    // Bad references: positions that Python cannot use.
    for (name, text) in [
        ("ref-nan", "{\"code\": [], \"object_list\": [\"a\"], \"positions\": {\"a\": {\"x\": NaN, \"y\": 1}}}"),
        ("ref-string-pos", "{\"code\": [], \"object_list\": [\"a\"], \"positions\": {\"a\": {\"x\": \"1\", \"y\": 1}}}"),
        ("ref-no-positions", "{\"code\": [], \"object_list\": [\"a\"]}"),
        ("ref-no-objects", "{\"code\": [], \"object_list\": []}"),
        ("ref-chars", "{\"code\": [\"x = getpos('a')\", \"moveto(x)\", \"pick()\"], \"object_list\": \"ab\", \"positions\": {\"a\": {\"x\": true, \"y\": -0.15}, \"b\": {\"x\": 12345678901234567890, \"y\": 1e30}}}"),
        ("ref-huge", "{\"code\": [], \"object_list\": [\"a\"], \"positions\": {\"a\": {\"x\": 1e308, \"y\": 0}}}"),
        ("ref-dup", "{\"code\": [], \"object_list\": [\"a\", \"a\"], \"positions\": {\"a\": {\"x\": 0.1, \"y\": 0.1}, \"a\": {\"x\": 0.25, \"y\": 0.35}}}"),
        // Python looks `positions` up before it uses the object: a KeyError
        // for the missing key, not a TypeError for the number.
        ("ref-number-object", "{\"code\": [], \"object_list\": [7]}"),
        ("ref-number-object-positions", "{\"code\": [], \"object_list\": [7], \"positions\": {\"7\": {\"x\": 0, \"y\": 0}}}"),
        ("ref-object-dict", "{\"code\": [], \"object_list\": {\"a\": 1}, \"positions\": {\"a\": {\"x\": 0.1, \"y\": 0.2}}}"),
        ("ref-positions-list", "{\"code\": [], \"object_list\": [\"a\"], \"positions\": [1]}"),
    ] {
        let p = dir.join(format!("{name}.json"));
        std::fs::write(&p, text).unwrap();
        pairs.push((p.clone(), p));
    }
    // A reference whose code items print as Python's repr against the literal text
    // of that repr: EMA 1 only if the repr is exact.
    let nested = json!([["x = getpos('red block') #", 1e16, 0.0001, 1e-5, -0.0, 3, "it's", "a\"b", "q'\"\\\t", {"k": [null, true, false]}], "moveto([\"x)", "pick()"]);
    let literal = json!([
        "[\"x = getpos('red block') #\", 1e+16, 0.0001, 1e-05, -0.0, 3, \"it's\", 'a\"b', 'q\\'\"\\\\\\t', {'k': [None, True, False]}]",
        "moveto([\"x)",
        "pick()"
    ]);
    for (name, r, p) in [
        ("repr", world(nested, false), world(literal, false)),
        (
            "open-drawer",
            world(json!([]), true),
            world(
                json!([
                    "x = getpos('red block')",
                    "moveto(x)",
                    "pick()",
                    "d = getpos('drawer', 'into')",
                    "moveto(d)",
                    "place()",
                    "close()"
                ]),
                true,
            ),
        ),
    ] {
        let (rp, pp) = (
            dir.join(format!("{name}-ref.json")),
            dir.join(format!("{name}-pred.json")),
        );
        std::fs::write(&rp, r.to_string()).unwrap();
        std::fs::write(&pp, p.to_string()).unwrap();
        pairs.push((rp, pp));
    }
    pairs
}

/// SplitMix64, so the perturbed pairs depend on the seed only.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }

    fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

/// One random edit of a code list, of the kinds a model's output shows.
fn perturb(rng: &mut Rng, code: &mut Vec<String>, objects: &[String]) {
    if code.is_empty() {
        code.push("pick()".into());
        return;
    }
    let i = rng.below(code.len());
    let directions = [
        "top", "into", "front", "behind", "left", "right", "above", "Top",
    ];
    match rng.below(16) {
        0 => {
            code.remove(i);
        }
        1 => {
            let l = code[i].clone();
            code.insert(i, l);
        }
        2 if i + 1 < code.len() => code.swap(i, i + 1),
        3 => {
            code[i] = code[i]
                .replace('=', " =  ")
                .replace(',', " , ")
                .replace('(', "( ");
        }
        4 => code[i] = code[i].replace('\'', "\""),
        5 => {
            if let Some((head, _)) = code[i].split_once("getpos(") {
                let obj = rng.pick(objects).clone();
                let d = *rng.pick(&directions);
                code[i] = if rng.below(3) == 0 {
                    format!("{head}getpos('{obj}')")
                } else {
                    format!("{head}getpos('{obj}','{d}')")
                };
            }
        }
        6 => code[i] = code[i].to_uppercase(),
        7 => {
            let joined = code.join("\n");
            *code = vec![format!("```python\n{joined}\n```")];
        }
        8 => code.insert(
            i,
            rng.pick(&["# step", "", "print('x')", "  ", "x = 1"])
                .to_string(),
        ),
        9 => code.insert(
            i,
            rng.pick(&["open()", "close()", "pick()", "place()"])
                .to_string(),
        ),
        10 => code[i] = code[i].replace('\'', "’"),
        11 => {
            if code[i].contains("getpos(") {
                code[i].push_str(" # note");
            }
        }
        12 => {
            if code[i].starts_with("moveto(") {
                code[i] = "moveto(somewhere)".into();
            }
        }
        13 => code[i] = format!("    {}\t", code[i]),
        14 => {
            // Place something on itself: a stacking cycle waiting to happen.
            let obj = rng.pick(objects).clone();
            code.insert(i, "place()".into());
            code.insert(i, format!("self_top=getpos('{obj}','top')"));
            code.insert(i, "pick()".into());
            code.insert(i, format!("self_pos=getpos('{obj}')"));
        }
        _ => {
            if let Some(j) = code.iter().position(|l| l.starts_with("moveto(")) {
                code.remove(j);
            }
        }
    }
}

/// Each task of the suite with `per_task` random variants of its code.
fn perturbed_pairs(
    suite: &Path,
    out: &Path,
    per_task: usize,
    seed: u64,
) -> Vec<(PathBuf, PathBuf)> {
    let mut rng = Rng(seed);
    let files = files_under(suite, json);
    let mut pairs = Vec::new();
    for (t, task) in files
        .iter()
        .filter(|f| f.ends_with("task.json"))
        .enumerate()
    {
        let v: Value = serde_json::from_str(&std::fs::read_to_string(task).unwrap()).unwrap();
        let objects: Vec<String> = v["object_list"]
            .as_array()
            .unwrap()
            .iter()
            .map(|o| o.as_str().unwrap().to_string())
            .chain(["purple cube".to_string()])
            .collect();
        let code: Vec<String> = v["code"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| l.as_str().unwrap().to_string())
            .collect();
        for k in 0..per_task {
            let mut c = code.clone();
            for _ in 0..1 + rng.below(3) {
                perturb(&mut rng, &mut c, &objects);
            }
            let mut p = v.clone();
            p["code"] = json!(c);
            let path = out.join(format!("perturbed-{t}-{k}.json"));
            std::fs::write(&path, p.to_string()).unwrap();
            pairs.push((task.clone(), path));
        }
    }
    pairs
}

/// `x = EXPR; moveto(x); pick()` for getpos expressions at the edge of what
/// `ast.parse` accepts, against the quirk reference.
fn getpos_pairs(dir: &Path) -> Vec<(PathBuf, PathBuf)> {
    let exprs = [
        r#"getpos('red block')"#,
        r#"getpos("red block")"#,
        r#"getpos('''red block''')"#,
        r#"getpos("""red block""")"#,
        r#"getpos(R'red block')"#,
        r#"getpos(U'red block')"#,
        r#"getpos(Rb'red block')"#,
        r#"getpos(rf'red block')"#,
        r#"getpos(ur'red block')"#,
        r#"getpos('red' " block")"#,
        r#"getpos('red' f" block")"#,
        r#"getpos(('red block'))"#,
        r#"(getpos('red block')) #"#,
        r#"((getpos))('red block')"#,
        r#"getpos('red block',)"#,
        r#"getpos('red block',,)"#,
        r#"getpos(,'red block')"#,
        r#"getpos('red block', k=1)"#,
        r#"getpos('red block', k=None, j='x')"#,
        r#"getpos('red block', k=x)"#,
        r#"getpos('red block', **k)"#,
        r#"getpos('red block', *k)"#,
        r#"getpos('red block', k=1, 'top')"#,
        r#"getpos('red\x20block')"#,
        r#"getpos('red\u0020block')"#,
        r#"getpos('red\040block')"#,
        r#"getpos('red\ block')"#,
        r#"getpos('red\x2block')"#,
        r#"getpos('red block'[0:])"#,
        r#"getpos('red block' + '')"#,
        r#"getpos('red block') + 1 #"#,
        r#"getpos('red block') # c"#,
        r#"getpos('red block')#"#,
        "getpos\t('red block')",
        r#"getpos ('red block')"#,
        r#"getpos(*['red block'])"#,
        r#"getpos(x='red block')"#,
        r#"getpos('red block', k=-1)"#,
        r#"getpos('red block', k=1.5)"#,
        r#"getpos('red block', k=b'x')"#,
        r#"getpos('red block', k='x' b'y')"#,
        r#"getpos('red block', True=1)"#,
        r#"getpos('red block', match=1)"#,
        r#"getpos('red block', k=...)"#,
        r#"getpos('red block'"#,
        r#"getpos'red block')"#,
        r#"getpos((('red block')))"#,
        r#"getpos('red block'))"#,
        r#"getpos('red block') ,"#,
        r#"getpos('red block', 'top', 'x')"#,
        r#"getpos('red block' if 1 else 'x')"#,
        r#"getpos(r'red block\')"#,
        r#"getpos('red block\'')"#,
        r#"getpos("red block\"")"#,
        r#"getpos('red block') \"#,
        r#"GETPOS('red block')"#,
        r#"get_pos('red block')"#,
        r#"getpos('red block')('x')"#,
        r#"getpos('red block').x"#,
        r#"getpos(('red block', 'top'))"#,
        r#"getpos(('red block'), ('top'))"#,
        r#"getpos('red block', 'TOP')"#,
        r#"getpos('red block', 'top ')"#,
        r#"getpos('red block', 'top')"#,
        r#"getpos('red block', u'into')"#,
        r#"getpos('red block', None)"#,
        r#"getpos()"#,
        r#"getpos"#,
        r#"(getpos)"#,
        r#"lambda: getpos('red block')"#,
        r#"[getpos('red block')]"#,
        r#"getpos(‘red block’)"#,
        r#"getpos(“red block”)"#,
        r#"getpos('red block', k=[1])"#,
        r#"getpos('\N{LATIN SMALL LETTER R}ed block')"#,
    ];
    let mut pairs = Vec::new();
    let reference = dir.join("quirk-reference.json");
    let text = std::fs::read_to_string(&reference).unwrap();
    for (i, e) in exprs.iter().enumerate() {
        let mut v: Value = serde_json::from_str(&text).unwrap();
        v["code"] = json!([format!("x = {e}"), "moveto(x)", "pick()"]);
        let p = dir.join(format!("getpos-{i}.json"));
        std::fs::write(&p, v.to_string()).unwrap();
        pairs.push((reference.clone(), p));
    }
    pairs
}

/// Compares grasp with Python on every pair; returns (scored, dropped, unreproduced)
/// counts and the disagreements.
fn compare(pairs: &[(PathBuf, PathBuf)], py: &[Value]) -> ([usize; 3], Vec<String>) {
    let mut counts = [0; 3];
    let mut bad = Vec::new();
    for ((g, p), want) in pairs.iter().zip(py) {
        let got = evaluate_pair(&std::fs::read(g).unwrap(), &std::fs::read(p).unwrap());
        let label = format!("{} vs {}", g.display(), p.display());
        let python_drops = want.get("raised").is_some() || want.get("hang").is_some();
        match got {
            LongvilOutcome::Unreproduced { reason } => {
                counts[2] += 1;
                println!("unreproduced: {label}: {reason}");
            }
            LongvilOutcome::Dropped { reason } => {
                counts[1] += 1;
                if !python_drops {
                    bad.push(format!(
                        "{label}: grasp drops ({reason}), Python scores {want}"
                    ));
                } else if want.get("hang").is_some() && !reason.contains("does not terminate") {
                    bad.push(format!("{label}: Python hangs, grasp says {reason}"));
                } else if want.get("raised").is_some() && reason.contains("does not terminate") {
                    bad.push(format!(
                        "{label}: Python raises {want}, grasp says {reason}"
                    ));
                }
            }
            LongvilOutcome::Scored(s) => {
                counts[0] += 1;
                if python_drops {
                    bad.push(format!("{label}: grasp scores, Python {want}"));
                    continue;
                }
                let same = want["EMA"] == json!(u8::from(s.ema))
                    && want["SMS"].as_f64() == Some(s.sms)
                    && want["FSA"] == json!(u8::from(s.fsa))
                    && want["diffs"] == json!(s.diffs.join("; "));
                if !same {
                    bad.push(format!(
                        "{label}: grasp EMA {} SMS {} FSA {} diffs {:?}; Python {want}",
                        u8::from(s.ema),
                        s.sms,
                        u8::from(s.fsa),
                        s.diffs.join("; ")
                    ));
                }
            }
        }
    }
    (counts, bad)
}

#[test]
fn agrees_with_longvils_evaluator() {
    if !Path::new(PEER).join("evaluate.py").exists() {
        println!("skipped: ../shared/peers/longvil/evaluate.py is absent");
        return;
    }
    let dir = temp_dir("oracle");
    let mut sources: BTreeMap<String, Vec<(PathBuf, PathBuf)>> = BTreeMap::new();
    for seed in [1u64, 7, 42] {
        let out = dir.join(format!("suite-{seed}"));
        generate_suite(seed, 6, &out);
        sources.insert(format!("suite seed {seed}"), suite_pairs(&out));
        let pdir = dir.join(format!("perturbed-{seed}"));
        std::fs::create_dir_all(&pdir).unwrap();
        sources.insert(
            format!("perturbed seed {seed}"),
            perturbed_pairs(&out, &pdir, 12, seed),
        );
    }
    let corpus = Path::new(CORPUS);
    if corpus.join(EXAMPLE_TASK).exists() {
        sources.insert(
            "corpus".into(),
            vec![
                (corpus.join(EXAMPLE_TASK), corpus.join(EXAMPLE_RESULT)),
                (corpus.join(EXAMPLE_TASK), corpus.join(EXAMPLE_TASK)),
            ],
        );
    }
    sources.insert("quirks".into(), quirk_pairs(&dir));
    sources.insert("getpos forms".into(), getpos_pairs(&dir));
    let all: Vec<(PathBuf, PathBuf)> = sources.values().flatten().cloned().collect();
    let py = oracle(&dir, &all);
    let mut at = 0;
    let mut failures = Vec::new();
    let mut total = [0; 3];
    for (name, pairs) in &sources {
        let slice = &py[at..at + pairs.len()];
        at += pairs.len();
        let (counts, bad) = compare(pairs, slice);
        if name == "quirks" || name == "getpos forms" {
            for ((_, p), want) in pairs.iter().zip(slice) {
                let file = p.file_name().unwrap().to_string_lossy();
                let verdict = match want.get("raised") {
                    Some(r) => format!("raises {r}"),
                    None if want.get("hang").is_some() => "does not terminate".into(),
                    None => format!(
                        "EMA {} SMS {} FSA {}",
                        want["EMA"], want["SMS"], want["FSA"]
                    ),
                };
                println!("  {file}: {verdict}");
            }
        }
        println!(
            "{name}: {} pairs compared ({} scored, {} dropped, {} unreproduced), {} disagreements",
            pairs.len(),
            counts[0],
            counts[1],
            counts[2],
            bad.len()
        );
        for i in 0..3 {
            total[i] += counts[i];
        }
        if name != "getpos forms" {
            assert_eq!(counts[2], 0, "{name}: some pairs were not reproduced");
        }
        failures.extend(bad);
    }
    println!(
        "total: {} pairs ({} scored, {} dropped, {} unreproduced)",
        all.len(),
        total[0],
        total[1],
        total[2]
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Only the two getpos forms that need more than this recogniser (a list as an
    // ignored keyword value, a `\N{…}` escape) may be left unreproduced.
    assert!(total[2] <= 2, "{} pairs were not reproduced", total[2]);
}

#[test]
fn the_corpus_example_scores_as_longvil_reports() {
    let corpus = Path::new(CORPUS);
    let (Ok(task), Ok(result)) = (
        std::fs::read(corpus.join(EXAMPLE_TASK)),
        std::fs::read(corpus.join(EXAMPLE_RESULT)),
    ) else {
        println!("skipped: ../shared/corpus is absent");
        return;
    };
    let LongvilOutcome::Scored(s) = evaluate_pair(&task, &result) else {
        panic!("the corpus example is not scored");
    };
    assert!(!s.ema);
    assert_eq!(s.sms, 0.833);
    assert!(s.fsa);
}

#[test]
fn the_command_line_reports_longvils_figures() {
    let corpus = Path::new(CORPUS);
    if !corpus.join(EXAMPLE_TASK).exists() {
        println!("skipped: ../shared/corpus is absent");
        return;
    }
    let task = corpus.join(EXAMPLE_TASK);
    let result = corpus.join(EXAMPLE_RESULT);
    let o = grasp(&[
        "eval",
        "programs",
        "--pred",
        result.to_str().unwrap(),
        "--ref",
        task.to_str().unwrap(),
        "--compat",
        "longvil",
        "--format",
        "json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        v["longvil"],
        json!({"n": 1, "ema": 0.0, "sms": 0.833, "fsa": 1.0, "dropped": 0, "unreproduced": 0})
    );
    assert!(
        v.get("sms_steps").is_some() && v.get("sms").is_none(),
        "{v}"
    );
    let level = v["levels"].as_object().unwrap().values().next().unwrap();
    assert_eq!(level["longvil"]["sms"], json!(0.833));

    // A dropped pair is counted, named with its reason, and left out of the means.
    let dir = temp_dir("cli");
    let pred = dir.join("typographic.json");
    let mut bad: Value = serde_json::from_slice(&std::fs::read(&task).unwrap()).unwrap();
    bad["code"] = json!(["x = getpos(‘red block’)", "moveto(x)", "pick()"]);
    std::fs::write(&pred, bad.to_string()).unwrap();
    let o = grasp(&[
        "eval",
        "programs",
        "--pred",
        pred.to_str().unwrap(),
        "--ref",
        task.to_str().unwrap(),
        "--compat",
        "longvil",
        "--explain",
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(out.contains("LongVIL's evaluate.py"), "{out}");
    assert!(out.contains("SMS-steps"), "{out}");
    assert!(
        err.contains("dropped by LongVIL:") && err.contains("getpos"),
        "{err}"
    );
}
