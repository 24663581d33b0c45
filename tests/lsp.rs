//! `grasp lsp` end to end: a JSON-RPC client over the server's stdio
//! (initialize, open, change, hover, definition, symbols, formatting, code
//! actions, shutdown/exit) with snapshots of the answers; the editor's
//! diagnostics against `grasp check --format json`; half-typed and huge
//! documents; and Neovim, a client nobody here wrote, driven headless by
//! `tests/nvim/check.lua` (skipped when `nvim` is absent).
#![cfg(test)]

mod common;
use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_grasp");
const WAIT: Duration = Duration::from_secs(60);

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn uri(path: &Path) -> String {
    format!("file://{}", path.display())
}

struct Client {
    child: Child,
    stdin: ChildStdin,
    rx: mpsc::Receiver<Value>,
    next_id: i64,
    /// Notifications received while waiting for something else.
    notes: Vec<Value>,
}

fn read_message(r: &mut impl BufRead) -> Option<Value> {
    let mut len = None;
    loop {
        let mut line = String::new();
        if r.read_line(&mut line).ok()? == 0 {
            return None;
        }
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some(v) = line.strip_prefix("Content-Length: ") {
            len = v.parse::<usize>().ok();
        }
    }
    let mut buf = vec![0; len?];
    r.read_exact(&mut buf).ok()?;
    serde_json::from_slice(&buf).ok()
}

impl Client {
    fn start() -> Client {
        let mut child = Command::new(BIN)
            .arg("lsp")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("grasp lsp starts");
        let stdin = child.stdin.take().unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let mut r = BufReader::new(stdout);
            while let Some(v) = read_message(&mut r) {
                if tx.send(v).is_err() {
                    break;
                }
            }
        });
        let mut c = Client {
            child,
            stdin,
            rx,
            next_id: 1,
            notes: Vec::new(),
        };
        let init = c.request(
            "initialize",
            json!({ "processId": null, "rootUri": uri(&repo()), "capabilities": {} }),
        );
        assert!(
            init["capabilities"]["hoverProvider"] == json!(true),
            "{init}"
        );
        c.notify("initialized", json!({}));
        c
    }

    fn send(&mut self, v: &Value) {
        let body = v.to_string();
        write!(self.stdin, "Content-Length: {}\r\n\r\n{body}", body.len()).unwrap();
        self.stdin.flush().unwrap();
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.send(&json!({ "jsonrpc": "2.0", "method": method, "params": params }));
    }

    fn recv(&mut self, deadline: Instant) -> Value {
        let left = deadline.saturating_duration_since(Instant::now());
        self.rx
            .recv_timeout(left)
            .unwrap_or_else(|e| panic!("no message from the server: {e}"))
    }

    /// The full response (result or error).
    fn call(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        self.send(&json!({ "jsonrpc": "2.0", "id": id, "method": method, "params": params }));
        let deadline = Instant::now() + WAIT;
        loop {
            let m = self.recv(deadline);
            if m.get("id") == Some(&json!(id)) && m.get("method").is_none() {
                return m;
            }
            self.notes.push(m);
        }
    }

    fn request(&mut self, method: &str, params: Value) -> Value {
        let r = self.call(method, params);
        assert!(r.get("error").is_none(), "{method}: {r}");
        r["result"].clone()
    }

    fn open(&mut self, path: &Path, text: &str, language: &str) {
        self.notify(
            "textDocument/didOpen",
            json!({ "textDocument": { "uri": uri(path), "languageId": language, "version": 1, "text": text } }),
        );
    }

    fn change(&mut self, path: &Path, version: i32, text: &str) {
        self.notify(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": uri(path), "version": version }, "contentChanges": [{ "text": text }] }),
        );
    }

    /// The first notification matching `f` (earlier ones kept).
    fn wait_note(&mut self, f: impl Fn(&Value) -> bool) -> Value {
        if let Some(i) = self.notes.iter().position(&f) {
            return self.notes.remove(i);
        }
        let deadline = Instant::now() + WAIT;
        loop {
            let m = self.recv(deadline);
            if f(&m) {
                return m;
            }
            self.notes.push(m);
        }
    }

    /// The diagnostics published for `path` at `version`.
    fn diagnostics(&mut self, path: &Path, version: i32) -> Vec<Value> {
        let u = uri(path);
        let m = self.wait_note(|m| {
            m["method"] == "textDocument/publishDiagnostics"
                && m["params"]["uri"] == json!(u)
                && m["params"]["version"] == json!(version)
        });
        m["params"]["diagnostics"].as_array().cloned().unwrap()
    }

    fn at(path: &Path, line: u32, character: u32) -> Value {
        json!({ "textDocument": { "uri": uri(path) }, "position": { "line": line, "character": character } })
    }

    fn shutdown(mut self) {
        let r = self.call("shutdown", Value::Null);
        assert_eq!(r["result"], Value::Null, "{r}");
        self.notify("exit", Value::Null);
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                assert!(status.success(), "exit status {status}");
                return;
            }
            assert!(Instant::now() < deadline, "the server did not exit");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Client {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The machine's paths out of a response, for snapshots.
fn redact(v: &Value) -> Value {
    let s = v.to_string();
    let s = s.replace(&repo().display().to_string(), "[REPO]");
    let tmp = std::env::temp_dir().display().to_string();
    let s = s.replace(&tmp, "[TMP]");
    let s = s.replace(&format!("-{}/", std::process::id()), "/");
    let mut v: Value = serde_json::from_str(&s).unwrap();
    // The explanation pages live in a per-user directory.
    scrub(&mut v);
    v
}

fn scrub(v: &mut Value) {
    match v {
        Value::String(s) if s.contains("/explain/") => {
            let page = s.rsplit('/').next().unwrap_or("").to_string();
            *s = format!("[EXPLAIN]/{page}");
        }
        Value::Array(a) => a.iter_mut().for_each(scrub),
        Value::Object(m) => m.values_mut().for_each(scrub),
        _ => {}
    }
}

/// `grasp check --format json` of a file.
fn check_json(path: &Path, extra: &[&str]) -> Vec<Value> {
    let out = Command::new(BIN)
        .arg("check")
        .arg(path)
        .args(extra)
        .args(["--format", "json"])
        .output()
        .unwrap();
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// (line, UTF-16 column) of a byte offset.
fn lsp_pos(text: &str, offset: usize) -> (u64, u64) {
    let before = &text[..offset];
    let line = before.matches('\n').count() as u64;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[start..].encode_utf16().count() as u64)
}

/// The editor's diagnostics are `grasp check`'s, at the same spans.
fn assert_same_findings(text: &str, lsp: &[Value], cli: &[Value]) {
    assert_eq!(lsp.len(), cli.len(), "lsp {lsp:#?}\ncli {cli:#?}");
    for (l, c) in lsp.iter().zip(cli) {
        assert_eq!(l["code"], c["code"]);
        let msg = l["message"].as_str().unwrap();
        assert_eq!(msg.lines().next(), c["message"].as_str());
        let start = c["offset"].as_u64().unwrap() as usize;
        let end = start + c["length"].as_u64().unwrap() as usize;
        let (sl, sc) = lsp_pos(text, start);
        let (el, ec) = lsp_pos(text, end);
        assert_eq!(
            l["range"],
            json!({ "start": { "line": sl, "character": sc }, "end": { "line": el, "character": ec } }),
            "{}",
            c["code"]
        );
        assert_eq!(c["line"].as_u64().unwrap(), sl + 1);
        if let Some(h) = c["help"].as_str() {
            assert!(msg.ends_with(&format!("help: {h}")), "{msg}");
        }
        let labels = c["labels"].as_array().unwrap().len();
        let related = l["relatedInformation"].as_array().map_or(0, Vec::len);
        assert_eq!(related, labels, "{l}");
    }
}

/// Apply LSP text edits (of one document) to a text.
fn apply(text: &str, edits: &[Value]) -> String {
    let offset = |p: &Value| {
        let (line, ch) = (
            p["line"].as_u64().unwrap() as usize,
            p["character"].as_u64().unwrap() as usize,
        );
        let start: usize = text.split_inclusive('\n').take(line).map(str::len).sum();
        let rest = &text[start..];
        let mut units = 0;
        for (i, c) in rest.char_indices() {
            if units >= ch || c == '\n' {
                return start + i;
            }
            units += c.len_utf16();
        }
        text.len()
    };
    let mut edits: Vec<(usize, usize, String)> = edits
        .iter()
        .map(|e| {
            (
                offset(&e["range"]["start"]),
                offset(&e["range"]["end"]),
                e["newText"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    edits.sort_by_key(|e| std::cmp::Reverse(e.0));
    let mut out = text.to_string();
    for (s, e, t) in edits {
        out.replace_range(s..e, &t);
    }
    out
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grasp-lsp-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn hover_text(v: &Value) -> String {
    v["contents"]["value"].as_str().unwrap_or("").to_string()
}

#[test]
fn a_session_on_the_readme_example() {
    let path = repo().join("examples/errors/wrong_placement.grasp");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut c = Client::start();
    c.open(&path, &text, "grasp");
    let diags = c.diagnostics(&path, 1);
    assert_same_findings(&text, &diags, &check_json(&path, &[]));
    assert_eq!(diags[0]["code"], "E0502");
    insta::assert_json_snapshot!("readme_example_diagnostics", redact(&json!(diags)));

    // Hover on the failing plan step: the action's definition and the
    // finding with its counterexample.
    let hover = c.request("textDocument/hover", Client::at(&path, 11, 5));
    let h = hover_text(&hover);
    assert!(
        h.contains("action pick") || h.contains("action place"),
        "{h}"
    );
    assert!(
        h.contains("E0502") && h.contains("In the file's own scene"),
        "{h}"
    );
    assert!(h.contains("`a` at (0.300, 0.200, 0.030)"), "{h}");
    insta::assert_snapshot!("readme_example_hover_step", h);
    // On an object: kind, size, position.
    let h = hover_text(&c.request("textDocument/hover", Client::at(&path, 5, 2)));
    insta::assert_snapshot!("readme_example_hover_object", h);
    assert!(
        h.contains("cube")
            && h.contains("0.060 × 0.060 × 0.060")
            && h.contains("(0.300, 0.200, 0.030)"),
        "{h}"
    );
    // Nothing under the cursor: null.
    assert_eq!(
        c.request("textDocument/hover", Client::at(&path, 13, 0)),
        Value::Null
    );

    // Definitions: an object in code → the scene; a relation, a kind, a
    // primitive and an action → the stdlib source.
    let defs: Vec<Value> = [(16, 18), (11, 14), (5, 6), (16, 5), (17, 5), (11, 6)]
        .iter()
        .map(|&(l, ch)| redact(&c.request("textDocument/definition", Client::at(&path, l, ch))))
        .collect();
    assert_eq!(
        defs[0]["uri"],
        json!(uri(&path).replace(&repo().display().to_string(), "[REPO]"))
    );
    assert_eq!(defs[0]["range"]["start"]["line"], 5);
    for d in &defs[1..] {
        assert_eq!(d["uri"], "file://[REPO]/stdlib/tabletop.grasp", "{d}");
    }
    let stdlib = std::fs::read_to_string(repo().join("stdlib/tabletop.grasp")).unwrap();
    let line_of = |d: &Value| {
        stdlib
            .lines()
            .nth(d["range"]["start"]["line"].as_u64().unwrap() as usize)
            .unwrap()
            .to_string()
    };
    // By the declaration's line, not its number: the stdlib grows.
    let shown: Vec<Value> = defs[1..]
        .iter()
        .map(|d| json!({ "uri": d["uri"], "line": line_of(d), "columns": [d["range"]["start"]["character"], d["range"]["end"]["character"]] }))
        .collect();
    insta::assert_json_snapshot!(
        "readme_example_definitions",
        json!({ "in_file": defs[0], "stdlib": shown })
    );
    assert!(
        line_of(&defs[1]).starts_with("relation left"),
        "{}",
        line_of(&defs[1])
    );
    assert!(line_of(&defs[2]).starts_with("kind cube"));
    assert!(line_of(&defs[3]).starts_with("primitive moveto"));
    assert!(line_of(&defs[4]).starts_with("primitive pick"));
    assert!(
        line_of(&defs[5]).starts_with("action place"),
        "{}",
        line_of(&defs[5])
    );

    let symbols = c.request(
        "textDocument/documentSymbol",
        json!({ "textDocument": { "uri": uri(&path) } }),
    );
    insta::assert_json_snapshot!("readme_example_symbols", symbols);

    // The quick fix: the plan's canonical code for step 2, and then the
    // file checks clean, in the editor and on the command line.
    let actions = c.request(
        "textDocument/codeAction",
        json!({ "textDocument": { "uri": uri(&path) }, "range": { "start": { "line": 11, "character": 2 }, "end": { "line": 11, "character": 2 } }, "context": { "diagnostics": [] } }),
    );
    insta::assert_json_snapshot!("readme_example_code_actions", redact(&actions));
    let fix = actions
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["title"].as_str().unwrap().contains("plan's code"))
        .expect("a quick fix");
    let edits = fix["edit"]["changes"][uri(&path)].as_array().unwrap();
    let fixed = apply(&text, edits);
    assert!(fixed.contains("moveto(getpos(b, left))"), "{fixed}");
    c.change(&path, 2, &fixed);
    assert_eq!(c.diagnostics(&path, 2), Vec::<Value>::new());
    let dir = tmp_dir("fixed");
    let fixed_path = dir.join("wrong_placement.grasp");
    std::fs::write(&fixed_path, &fixed).unwrap();
    let st = Command::new(BIN)
        .arg("check")
        .arg(&fixed_path)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );

    // Formatting: `grasp fmt`'s text.
    let messy = fixed.replace("  1: pick a", "  1:   pick    a");
    c.change(&path, 3, &messy);
    let edits = c.request("textDocument/formatting", json!({ "textDocument": { "uri": uri(&path) }, "options": { "tabSize": 2, "insertSpaces": true } }));
    let formatted = apply(&messy, edits.as_array().unwrap());
    std::fs::write(&fixed_path, &messy).unwrap();
    let fmt = Command::new(BIN)
        .arg("fmt")
        .arg(&fixed_path)
        .output()
        .unwrap();
    assert_eq!(formatted, String::from_utf8(fmt.stdout).unwrap());
    assert_ne!(formatted, messy);
    // A canonical text: no edit.
    c.change(&path, 4, &formatted);
    let none = c.request("textDocument/formatting", json!({ "textDocument": { "uri": uri(&path) }, "options": { "tabSize": 2, "insertSpaces": true } }));
    assert_eq!(none, json!([]));
    // Half-typed: no formatting, no crash.
    c.change(&path, 5, "use std::tabletop\nscene {\n  a: cu");
    let none = c.request("textDocument/formatting", json!({ "textDocument": { "uri": uri(&path) }, "options": { "tabSize": 2, "insertSpaces": true } }));
    assert_eq!(none, Value::Null);
    let _ = std::fs::remove_dir_all(&dir);
    c.shutdown();
}

#[test]
fn did_you_mean_quick_fixes() {
    let mut c = Client::start();
    for (name, code) in [
        ("unknown_kind", "E0202"),
        ("unknown_relation", "E0203"),
        ("unknown_object", "E0201"),
        ("unknown_primitive", "E0204"),
        ("unknown_predicate", "E0205"),
        ("unknown_module", "E0212"),
    ] {
        let path = repo().join(format!("examples/errors/{name}.grasp"));
        let text = std::fs::read_to_string(&path).unwrap();
        c.open(&path, &text, "grasp");
        let diags = c.diagnostics(&path, 1);
        assert_same_findings(&text, &diags, &check_json(&path, &[]));
        let d = diags
            .iter()
            .find(|d| d["code"] == code)
            .unwrap_or_else(|| panic!("{name}: {diags:#?}"));
        let actions = c.request(
            "textDocument/codeAction",
            json!({ "textDocument": { "uri": uri(&path) }, "range": d["range"], "context": { "diagnostics": [] } }),
        );
        let Some(fix) = actions
            .as_array()
            .unwrap()
            .iter()
            .find(|a| a["title"].as_str().unwrap().starts_with("replace"))
        else {
            // Not every unknown name has a near neighbour.
            assert!(
                !d["message"].as_str().unwrap().contains("did you mean"),
                "{name}: {actions}"
            );
            continue;
        };
        let fixed = apply(
            &text,
            fix["edit"]["changes"][uri(&path)].as_array().unwrap(),
        );
        c.change(&path, 2, &fixed);
        let after = c.diagnostics(&path, 2);
        assert!(
            after.iter().all(|d| d["code"] != code),
            "{name}: {}\n{fixed}\n{after:#?}",
            fix["title"]
        );
        insta::assert_snapshot!(
            format!("did_you_mean_{name}"),
            fix["title"].as_str().unwrap()
        );
    }
    c.shutdown();
}

use common::WRONG_REFERENCE_TASK as TASK;

#[test]
fn the_plans_code_fixes_every_wrong_step() {
    // Every plan–code finding of the examples is fixed by the quick fix:
    // after it, the file checks with no error and no W0501.
    let mut c = Client::start();
    let dir = tmp_dir("plan-code");
    for (name, code) in [
        ("wrong_object", "E0501"),
        ("wrong_placement", "E0502"),
        ("wrong_reference", "E0502"),
        ("wrong_primitives", "E0503"),
        ("fragile", "W0501"),
    ] {
        let path = repo().join(format!("examples/errors/{name}.grasp"));
        let text = std::fs::read_to_string(&path).unwrap();
        c.open(&path, &text, "grasp");
        let diags = c.diagnostics(&path, 1);
        let d = diags
            .iter()
            .find(|d| d["code"] == code)
            .unwrap_or_else(|| panic!("{name}: {diags:#?}"));
        let actions = c.request(
            "textDocument/codeAction",
            json!({ "textDocument": { "uri": uri(&path) }, "range": d["range"], "context": { "diagnostics": [] } }),
        );
        let fix = actions
            .as_array()
            .unwrap()
            .iter()
            .find(|a| a["title"].as_str().unwrap().contains("plan's code"))
            .unwrap_or_else(|| panic!("{name}: {actions}"));
        let fixed = apply(
            &text,
            fix["edit"]["changes"][uri(&path)].as_array().unwrap(),
        );
        c.change(&path, 2, &fixed);
        let after = c.diagnostics(&path, 2);
        assert!(
            after
                .iter()
                .all(|d| d["severity"] != 1 && d["code"] != "W0501"),
            "{name}: {fixed}\n{after:#?}"
        );
        let file = dir.join(format!("{name}.grasp"));
        std::fs::write(&file, &fixed).unwrap();
        let st = Command::new(BIN).arg("check").arg(&file).output().unwrap();
        assert!(
            st.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&st.stderr)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
    c.shutdown();
}

#[test]
fn a_prediction_shows_its_findings_in_its_tasks_scene() {
    // A LongVIL prediction beside its task (`NAME.task.json`).
    let dir = tmp_dir("prediction");
    let task = dir.join("wrong.task.json");
    std::fs::write(&task, TASK).unwrap();
    let pred = dir.join("wrong.json");
    let text = r#"{
    "action_sequences": [
        "Pick up the green cuboid.",
        "Place the green cuboid in front of the blue hexagonalprism."
    ],
    "code": [
        "p = getpos('green cuboid')\nmoveto(p)\npick()",
        "q = getpos('yellow triangularprism', 'front')\nmoveto(q)\nplace()"
    ]
}
"#;
    std::fs::write(&pred, text).unwrap();
    let cli = check_json(&pred, &["--task", task.to_str().unwrap()]);
    assert!(!cli.is_empty());
    let mut c = Client::start();
    c.open(&pred, text, "json");
    let diags = c.diagnostics(&pred, 1);
    assert_same_findings(text, &diags, &cli);
    // Labels in the task file point there.
    let in_task = cli
        .iter()
        .flat_map(|d| d["labels"].as_array().unwrap())
        .filter(|l| l.get("file").is_some())
        .count();
    let related_in_task = diags
        .iter()
        .flat_map(|d| {
            d["relatedInformation"]
                .as_array()
                .cloned()
                .unwrap_or_default()
        })
        .filter(|r| r["location"]["uri"] == json!(uri(&task)))
        .count();
    assert_eq!(related_in_task, in_task);
    assert!(in_task > 0, "{cli:#?}");
    insta::assert_json_snapshot!("prediction_diagnostics", redact(&json!(diags)));
    // Hover on an object name inside a code string: the task's object.
    let (line, col) = lsp_pos(text, text.find("yellow").unwrap());
    let h = hover_text(&c.request(
        "textDocument/hover",
        Client::at(&pred, line as u32, col as u32 + 1),
    ));
    assert!(
        h.contains("triangularprism") && h.contains("colour yellow") && h.contains("- at ("),
        "{h}"
    );
    // Definition of that object: its entry in the task file.
    let d = c.request(
        "textDocument/definition",
        Client::at(&pred, line as u32, col as u32 + 1),
    );
    assert_eq!(d["uri"], json!(uri(&task)), "{d}");

    // Editing the open task re-checks the prediction against the new text.
    let task_text = std::fs::read_to_string(&task).unwrap();
    c.open(&task, &task_text, "json");
    let _ = c.diagnostics(&task, 1);
    let mut t: Value = serde_json::from_str(&task_text).unwrap();
    let y = &mut t["positions"]["yellow triangularprism"]["y"];
    *y = json!(y.as_f64().unwrap() - 0.05);
    let moved = serde_json::to_string_pretty(&t).unwrap();
    c.change(&task, 2, &moved);
    // The scene moved: the counterexamples (the file's own scene) move too
    // (opening the task re-checks the prediction once more with the same
    // text; the wait runs out when no result reflects the edit).
    let data = |ds: &[Value]| {
        ds.iter()
            .filter_map(|d| d.get("data").cloned())
            .collect::<Vec<_>>()
    };
    let before = data(&diags);
    assert!(!before.is_empty());
    let p = uri(&pred);
    c.wait_note(|m| {
        m["method"] == "textDocument/publishDiagnostics"
            && m["params"]["uri"] == json!(p)
            && data(m["params"]["diagnostics"].as_array().unwrap()) != before
    });
    let _ = std::fs::remove_dir_all(&dir);
    c.shutdown();
}

#[test]
fn any_text_is_answered_and_a_huge_file_refused() {
    let path = repo().join("examples/long_horizon.grasp");
    let text = std::fs::read_to_string(&path).unwrap();
    let json_task =
        std::fs::read_to_string(repo().join("examples/repair/wrong_reference.json")).unwrap();
    let mut c = Client::start();
    let doc = tmp_dir("any").join("doc.grasp");
    let jdoc = doc.with_extension("json");
    c.open(&doc, "", "grasp");
    c.open(&jdoc, "", "json");
    // Every prefix (half-typed files), garbage, and odd characters.
    let mut texts: Vec<String> = (0..text.len())
        .step_by(53)
        .filter(|&i| text.is_char_boundary(i))
        .map(|i| text[..i].to_string())
        .collect();
    texts.extend([
        "\u{0}\u{feff}é𝄞\r\r\n{{{{".to_string(),
        "plan { 1: pick \"".into(),
        "}".repeat(5000),
        "(".repeat(100_000),
    ]);
    let mut version = 1;
    for t in &texts {
        version += 1;
        c.change(&doc, version, t);
        c.change(&jdoc, version, &json_task[..t.len().min(json_task.len())]);
        // A request of each kind on the text just sent.
        let end = lsp_pos(t, t.len());
        for method in ["textDocument/hover", "textDocument/definition"] {
            let r = c.call(method, Client::at(&doc, end.0 as u32, end.1 as u32));
            assert!(r.get("error").is_none(), "{method} on {t:?}: {r}");
        }
        let r = c.call(
            "textDocument/documentSymbol",
            json!({ "textDocument": { "uri": uri(&doc) } }),
        );
        assert!(r.get("error").is_none(), "{r}");
        let r = c.call("textDocument/codeAction", json!({ "textDocument": { "uri": uri(&jdoc) }, "range": { "start": { "line": 0, "character": 0 }, "end": { "line": 999, "character": 0 } }, "context": { "diagnostics": [] } }));
        assert!(r.get("error").is_none(), "{r}");
    }
    // The last text is the whole file again: its (empty) diagnostics come.
    version += 1;
    c.change(&doc, version, &text);
    assert_eq!(c.diagnostics(&doc, version), Vec::<Value>::new());

    // 10 MB: refused with a message, and answered at once afterwards.
    let huge = format!("// {}\n", "x".repeat(10 << 20));
    let big = doc.with_file_name("huge.grasp");
    let t0 = Instant::now();
    c.open(&big, &huge, "grasp");
    let msg = c.wait_note(|m| m["method"] == "window/showMessage");
    assert!(
        msg["params"]["message"].as_str().unwrap().contains("MiB"),
        "{msg}"
    );
    assert_eq!(c.diagnostics(&big, 1), Vec::<Value>::new());
    assert_eq!(
        c.request("textDocument/hover", Client::at(&big, 0, 3)),
        Value::Null
    );
    assert!(t0.elapsed() < Duration::from_secs(20), "{:?}", t0.elapsed());
    c.shutdown();
}

#[test]
fn results_are_never_stale() {
    // Rapid changes: whatever is published carries the version it checked,
    // versions only grow, and the last text's findings arrive.
    let path = repo().join("examples/errors/wrong_placement.grasp");
    let text = std::fs::read_to_string(&path).unwrap();
    let good = text.replace("getpos(b, right)", "getpos(b, left)");
    let doc = tmp_dir("stale").join("w.grasp");
    let mut c = Client::start();
    c.open(&doc, &text, "grasp");
    for v in 2..=30 {
        c.change(&doc, v, if v % 2 == 0 { &good } else { &text });
    }
    c.change(&doc, 31, &text);
    let mut seen = Vec::new();
    loop {
        let m = c.wait_note(|m| m["method"] == "textDocument/publishDiagnostics");
        let v = m["params"]["version"].as_i64().unwrap();
        let n = m["params"]["diagnostics"].as_array().unwrap().len();
        // Odd versions hold the wrong code, even ones the right one.
        assert_eq!(n > 0, v % 2 == 1, "version {v}: {m}");
        seen.push(v);
        if v == 31 {
            break;
        }
    }
    assert!(seen.windows(2).all(|w| w[0] < w[1]), "{seen:?}");
    // Debounced: far fewer checks than changes.
    assert!(seen.len() < 10, "{seen:?}");
    c.shutdown();
}

/// Edit → fresh diagnostics on the 18-step example: the time from sending
/// a change to receiving the diagnostics of that version (debounce
/// included). Printed; the bound asserted is loose (a loaded machine).
#[test]
fn latency_on_the_long_horizon_example() {
    let path = repo().join("examples/long_horizon.grasp");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut c = Client::start();
    c.open(&path, &text, "grasp");
    assert_eq!(c.diagnostics(&path, 1), Vec::<Value>::new());
    let n: i32 = std::env::var("GRASP_LSP_LATENCY_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let mut ms = Vec::new();
    for i in 0..n {
        let v = i + 2;
        // An edit that changes the text but not its meaning: a comment.
        let edited = format!("{text}// edit {i}\n");
        let t0 = Instant::now();
        c.change(&path, v, &edited);
        let d = c.diagnostics(&path, v);
        ms.push(t0.elapsed().as_secs_f64() * 1000.0);
        assert_eq!(d, Vec::<Value>::new());
    }
    ms.sort_by(f64::total_cmp);
    let median = ms[ms.len() / 2];
    eprintln!("edit → diagnostics on long_horizon.grasp: median {median:.0} ms over {n} edits (min {:.0}, max {:.0})", ms[0], ms[ms.len() - 1]);
    assert!(median < 30_000.0);
    c.shutdown();
}

#[test]
fn neovim_shows_the_findings_of_grasp_check() {
    if Command::new("nvim").arg("--version").output().is_err() {
        eprintln!(
            "SKIPPED: `nvim` is not installed (scripts/install-deps.sh installs Debian's neovim)"
        );
        return;
    }
    let src = repo().join("examples/errors/wrong_placement.grasp");
    let dir = tmp_dir("nvim");
    let file = dir.join("wrong_placement.grasp");
    std::fs::copy(&src, &file).unwrap();
    let out = dir.join("out.jsonl");
    let fixed = dir.join("fixed.grasp");
    let mut child = Command::new("nvim")
        .args(["--headless", "-u", "NONE", "-i", "NONE", "-n", "-c"])
        .arg(format!(
            "luafile {}",
            repo().join("tests/nvim/check.lua").display()
        ))
        .arg(&file)
        .env("GRASP_BIN", BIN)
        .env("GRASP_OUT", &out)
        .env("GRASP_FIXED", &fixed)
        .current_dir(&dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(180);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!(
                "nvim did not finish: {}",
                std::fs::read_to_string(&out).unwrap_or_default()
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let lines: Vec<Value> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    for l in &lines {
        assert!(l.get("error").is_none(), "{lines:#?}");
    }
    // The diagnostics Neovim shows are `grasp check`'s, at the same place
    // (Neovim's columns are bytes; the file is ASCII).
    let text = std::fs::read_to_string(&file).unwrap();
    let cli = check_json(&file, &[]);
    let shown = lines[0]["diagnostics"].as_array().unwrap();
    assert_eq!(shown.len(), cli.len(), "{shown:#?}");
    for (s, c) in shown.iter().zip(&cli) {
        let start = c["offset"].as_u64().unwrap() as usize;
        let end = start + c["length"].as_u64().unwrap() as usize;
        let (sl, sc) = lsp_pos(&text, start);
        let (el, ec) = lsp_pos(&text, end);
        assert_eq!(s["code"], c["code"]);
        assert_eq!(
            s["message"].as_str().unwrap().lines().next(),
            c["message"].as_str()
        );
        assert_eq!(
            (s["lnum"].as_u64(), s["col"].as_u64()),
            (Some(sl), Some(sc))
        );
        assert_eq!(
            (s["end_lnum"].as_u64(), s["end_col"].as_u64()),
            (Some(el), Some(ec))
        );
    }
    assert_eq!(shown[0]["code"], "E0502");
    let hover = lines[1]["hover"].as_str().unwrap();
    assert!(
        hover.contains("E0502") && hover.contains("`a` at (0.300, 0.200, 0.030)"),
        "{hover}"
    );
    assert!(lines[2]["action"]
        .as_str()
        .unwrap()
        .contains("moveto(getpos(b, left))"));
    assert_eq!(lines[3]["after"], json!([]));
    // The fixed buffer checks clean on the command line too.
    let st = Command::new(BIN).arg("check").arg(&fixed).output().unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
