//! `grasp repair` and `grasp generate` end to end, against a scripted
//! OpenAI-compatible server started inside each test (a hand-written
//! HTTP/1.1 responder on 127.0.0.1, one thread per connection, stopped when
//! the test ends).
//!
//! The server's `usage` is computed, not invented: prompt tokens are the
//! characters of the request's message contents divided by 4 (rounded up),
//! completion tokens the characters of the reply content divided by 4 — the
//! usual rule of thumb for English and code with GPT-style tokenizers.
#![cfg(test)]

use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const GRASP: &str = env!("CARGO_BIN_EXE_grasp");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const WRONG: &str = "examples/repair/wrong_reference.json";
const FIXED: &str = "examples/repair/wrong_reference.fixed.json";
/// A distinctive key: it must never appear in any output.
const KEY: &str = "sk-grasp-test-5f0c1e9d7a3b4c2e";

/// How long one run may take before it counts as hanging (debug build, on
/// a shared machine; the verifier runs once per round).
const LIMIT: Duration = Duration::from_secs(180);

// ------------------------------------------------------------ the server

/// One scripted answer.
#[derive(Clone, Debug)]
enum Reply {
    /// 200 with this assistant content, `finish_reason: "stop"`.
    Content(String),
    /// 200 with this content and finish reason.
    Finish(String, &'static str),
    /// This status, body and extra headers.
    Status(u16, String, Vec<(&'static str, String)>),
    /// Say nothing for this long (or until the test ends), then close.
    Hang(Duration),
    /// Announce a body of 4096 bytes, send a few, close.
    CutBody,
    /// 200 whose content quotes the request's Authorization header.
    EchoAuth,
}

#[derive(Clone, Debug)]
struct Recorded {
    path: String,
    authorization: Option<String>,
    /// Every header, the name in lower case.
    headers: Vec<(String, String)>,
    body: Value,
}

struct Server {
    addr: SocketAddr,
    requests: Arc<Mutex<Vec<Recorded>>>,
    stop: Arc<AtomicBool>,
    accept: Option<std::thread::JoinHandle<()>>,
}

impl Server {
    /// Serve `script` in order; the last reply repeats when it runs out.
    fn start(script: Vec<Reply>) -> Server {
        assert!(!script.is_empty());
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let requests = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let next = Arc::new(AtomicUsize::new(0));
        let script = Arc::new(script);
        let accept = {
            let (requests, stop) = (requests.clone(), stop.clone());
            std::thread::spawn(move || {
                for stream in listener.incoming() {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let Ok(stream) = stream else { continue };
                    let (requests, stop, next, script) =
                        (requests.clone(), stop.clone(), next.clone(), script.clone());
                    std::thread::spawn(move || {
                        serve(stream, &requests, &stop, &next, &script);
                    });
                }
            })
        };
        Server {
            addr,
            requests,
            stop,
            accept: Some(accept),
        }
    }

    fn endpoint(&self) -> String {
        format!("http://{}/v1", self.addr)
    }

    fn requests(&self) -> Vec<Recorded> {
        self.requests.lock().unwrap().clone()
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Wake the accept loop.
        let _ = TcpStream::connect(self.addr);
        if let Some(h) = self.accept.take() {
            let _ = h.join();
        }
    }
}

fn serve(
    stream: TcpStream,
    requests: &Mutex<Vec<Recorded>>,
    stop: &AtomicBool,
    next: &AtomicUsize,
    script: &[Reply],
) {
    let mut reader = BufReader::new(stream.try_clone().unwrap());
    let mut request_line = String::new();
    if reader.read_line(&mut request_line).is_err() || request_line.is_empty() {
        return;
    }
    let mut length = 0usize;
    let mut authorization = None;
    let mut headers = Vec::new();
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line).is_err() {
            return;
        }
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some((k, v)) = line.split_once(':') {
            headers.push((k.trim().to_ascii_lowercase(), v.trim().to_string()));
            match k.trim().to_ascii_lowercase().as_str() {
                "content-length" => length = v.trim().parse().unwrap_or(0),
                "authorization" => authorization = Some(v.trim().to_string()),
                _ => {}
            }
        }
    }
    let mut body = vec![0u8; length];
    if reader.read_exact(&mut body).is_err() {
        return;
    }
    let body: Value = serde_json::from_slice(&body).unwrap_or(Value::Null);
    let path = request_line
        .split_whitespace()
        .nth(1)
        .unwrap_or("")
        .to_string();
    requests.lock().unwrap().push(Recorded {
        path,
        authorization: authorization.clone(),
        headers,
        body: body.clone(),
    });
    let i = next.fetch_add(1, Ordering::SeqCst);
    let reply = script.get(i).unwrap_or(script.last().unwrap()).clone();
    let mut out = stream;
    match reply {
        Reply::Content(c) => respond(&mut out, 200, &completion(&body, &c, "stop"), &[]),
        Reply::Finish(c, f) => respond(&mut out, 200, &completion(&body, &c, f), &[]),
        Reply::Status(status, text, headers) => respond(&mut out, status, &text, &headers),
        Reply::EchoAuth => {
            let c = format!("your key is {}", authorization.unwrap_or_default());
            respond(&mut out, 200, &completion(&body, &c, "stop"), &[]);
        }
        Reply::Hang(d) => {
            let start = Instant::now();
            while start.elapsed() < d && !stop.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(20));
            }
        }
        Reply::CutBody => {
            let head = "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: 4096\r\nConnection: close\r\n\r\n{\"choices\": [{\"mess";
            let _ = out.write_all(head.as_bytes());
            let _ = out.flush();
        }
    }
}

fn respond(out: &mut TcpStream, status: u16, body: &str, headers: &[(&str, String)]) {
    let reason = match status {
        200 => "OK",
        400 => "Bad Request",
        401 => "Unauthorized",
        429 => "Too Many Requests",
        500 => "Internal Server Error",
        502 => "Bad Gateway",
        _ => "Status",
    };
    let mut head = format!(
        "HTTP/1.1 {status} {reason}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n",
        body.len()
    );
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str("\r\n");
    let _ = out.write_all(head.as_bytes());
    let _ = out.write_all(body.as_bytes());
    let _ = out.flush();
}

/// Characters / 4, rounded up.
fn tokens(chars: usize) -> usize {
    chars.div_ceil(4)
}

fn prompt_chars(request: &Value) -> usize {
    request["messages"]
        .as_array()
        .map(|m| {
            m.iter()
                .map(|x| x["content"].as_str().unwrap_or("").chars().count())
                .sum()
        })
        .unwrap_or(0)
}

/// An OpenAI chat completion with honest `usage`.
fn completion(request: &Value, content: &str, finish: &str) -> String {
    let prompt = tokens(prompt_chars(request));
    let completion = tokens(content.chars().count());
    json!({
        "id": "chatcmpl-test",
        "object": "chat.completion",
        "created": 0,
        "model": request["model"],
        "choices": [{
            "index": 0,
            "message": {"role": "assistant", "content": content},
            "finish_reason": finish
        }],
        "usage": {
            "prompt_tokens": prompt,
            "completion_tokens": completion,
            "total_tokens": prompt + completion
        }
    })
    .to_string()
}

// ------------------------------------------------------------ the tasks

fn read(rel: &str) -> String {
    std::fs::read_to_string(Path::new(ROOT).join(rel)).unwrap()
}

/// The code of a task file, cut into plan steps (a step ends with its
/// action primitive).
fn steps_of(task: &str) -> Vec<String> {
    let v: Value = serde_json::from_str(task).unwrap();
    let mut steps = Vec::new();
    let mut cur: Vec<String> = Vec::new();
    for l in v["code"].as_array().unwrap() {
        let l = l.as_str().unwrap().to_string();
        let ends = ["pick(", "place(", "open(", "close("]
            .iter()
            .any(|p| l.starts_with(p));
        cur.push(l);
        if ends {
            steps.push(cur.join("\n"));
            cur.clear();
        }
    }
    steps
}

/// The reply that fixes the wrong-reference task: all steps, schema shape.
fn fixed_reply() -> String {
    json!({ "code": steps_of(&read(FIXED)) }).to_string()
}

/// A reply that is valid code but still places left of the wrong object.
fn still_wrong_reply() -> String {
    json!({ "code": steps_of(&read(WRONG)) }).to_string()
}

/// Step 2 alone, corrected.
const STEP2: &str = "blue_hexagonalprism_front=getpos('blue hexagonalprism','front')\nmoveto(blue_hexagonalprism_front)\nplace()";

// ------------------------------------------------------------ running grasp

#[derive(Debug)]
struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

impl Run {
    fn expect(&self, want: i32, what: &str) -> &Run {
        for bad in ["panicked", "RUST_BACKTRACE", "internal error"] {
            assert!(
                !self.stderr.contains(bad) && !self.stdout.contains(bad),
                "{what}: output mentions {bad:?}\n--- stderr\n{}",
                self.stderr
            );
        }
        assert_eq!(
            self.code,
            Some(want),
            "{what}: exit code\n--- stdout\n{}\n--- stderr\n{}",
            self.stdout,
            self.stderr
        );
        self
    }
}

/// A `grasp` command with a clean environment: no endpoint, model, key or
/// proxy from the machine.
fn command(args: &[&str]) -> Command {
    let mut c = Command::new(GRASP);
    c.args(args)
        .current_dir(ROOT)
        .env("NO_COLOR", "1")
        .env_remove("RUST_BACKTRACE")
        .stdin(Stdio::null());
    for k in [
        "GRASP_ENDPOINT",
        "GRASP_MODEL",
        "GRASP_API_KEY",
        "OPENAI_API_KEY",
        "OPENAI_BASE_URL",
        "HTTP_PROXY",
        "HTTPS_PROXY",
        "ALL_PROXY",
        "http_proxy",
        "https_proxy",
        "all_proxy",
    ] {
        c.env_remove(k);
    }
    c
}

fn run(mut c: Command, what: &str) -> Run {
    let mut child = c
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let drain = |r: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut r) = r {
                let _ = r.read_to_end(&mut buf);
            }
            String::from_utf8_lossy(&buf).into_owned()
        })
    };
    let out = drain(
        child
            .stdout
            .take()
            .map(|s| Box::new(s) as Box<dyn Read + Send>),
    );
    let err = drain(
        child
            .stderr
            .take()
            .map(|s| Box::new(s) as Box<dyn Read + Send>),
    );
    let start = Instant::now();
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if start.elapsed() > LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what}: still running after {LIMIT:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Run {
        code,
        stdout: out.join().unwrap(),
        stderr: err.join().unwrap(),
    }
}

/// `grasp repair TASK --endpoint E --model test-model --backoff-ms 20 EXTRA…`
fn repair(server: &Server, task: &str, extra: &[&str]) -> Command {
    let endpoint = server.endpoint();
    let mut args = vec![
        "repair",
        task,
        "--endpoint",
        &endpoint,
        "--model",
        "test-model",
        "--backoff-ms",
        "20",
    ];
    if !extra.contains(&"--timeout-s") {
        args.extend_from_slice(&["--timeout-s", "30"]);
    }
    args.extend_from_slice(extra);
    command(&args)
}

mod common;

/// A fresh directory for one test, removed when the test ends.
struct TempDir(common::TempDir);

impl TempDir {
    fn new(test: &str) -> TempDir {
        TempDir(common::TempDir::new("repair", test))
    }

    fn copy(&self, rel: &str) -> String {
        self.0.copy(&Path::new(ROOT).join(rel))
    }

    fn path(&self, name: &str) -> String {
        self.0.path(name)
    }
}

fn user_message(r: &Recorded) -> String {
    r.body["messages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["role"] == "user")
        .unwrap()["content"]
        .as_str()
        .unwrap()
        .to_string()
}

fn transcript_lines(path: &str) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

// ------------------------------------------------------------ the tests

#[test]
fn the_wrong_reference_example_fails_with_a_wrong_placement() {
    let r = run(
        command(&["check", "--format", "json", WRONG]),
        "check the example",
    );
    r.expect(1, "check wrong_reference");
    let codes: Vec<String> = r
        .stdout
        .lines()
        .map(|l| {
            serde_json::from_str::<Value>(l).unwrap()["code"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(codes, ["E0502"], "{}", r.stdout);
    run(command(&["check", FIXED]), "check the fixed example").expect(0, "check fixed");
}

#[test]
fn repairs_the_wrong_reference_in_one_round() {
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let before = read(WRONG);
    let r = run(repair(&server, WRONG, &[]), "repair");
    r.expect(0, "repair wrong_reference");
    // The repaired task is printed; splicing keeps the file's layout, so it
    // is byte for byte the correct task.
    assert_eq!(r.stdout, read(FIXED));
    assert_eq!(
        read(WRONG),
        before,
        "the task file must not change without --write"
    );
    assert!(
        r.stderr.contains("round 1: the task checks"),
        "{}",
        r.stderr
    );
    assert!(r.stderr.contains("checks after 1 round"), "{}", r.stderr);

    let reqs = server.requests();
    assert_eq!(reqs.len(), 1);
    assert_eq!(reqs[0].path, "/v1/chat/completions");
    assert_eq!(reqs[0].body["model"], "test-model");
    assert_eq!(reqs[0].authorization, None, "no key configured, none sent");
    // The request carries the diagnostic, with a quoted snippet and its step.
    let user = user_message(&reqs[0]);
    assert!(user.contains("\"code\":\"E0502\""), "{user}");
    assert!(user.contains("\"step\":2"), "{user}");
    assert!(
        user.contains("getpos('yellow triangularprism','front')"),
        "{user}"
    );
    assert!(user.contains("Correct the code of step 2 only"), "{user}");
    assert!(
        !user.contains("\"offset\""),
        "byte offsets are turned into snippets: {user}"
    );
    // Structured output with the schema of `grasp schema code`.
    let rf = &reqs[0].body["response_format"];
    assert_eq!(rf["type"], "json_schema");
    assert_eq!(rf["json_schema"]["strict"], true);
    let schema = run(command(&["schema", "code"]), "schema code");
    let mut want: Value = serde_json::from_str(&schema.stdout).unwrap();
    want.as_object_mut().unwrap().remove("$schema");
    assert_eq!(rf["json_schema"]["schema"], want);

    // Token accounting: the totals are the server's usage.
    let prompt = tokens(prompt_chars(&reqs[0].body));
    let completion = tokens(fixed_reply().chars().count());
    let line = format!(
        "tokens: {prompt} prompt + {completion} completion = {} total in 1 request",
        prompt + completion
    );
    assert!(r.stderr.contains(&line), "want `{line}` in\n{}", r.stderr);
    eprintln!(
        "measured: wrong_reference repaired with {prompt} prompt + {completion} completion tokens"
    );
}

#[test]
fn the_first_request_is_as_snapshotted() {
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    run(repair(&server, WRONG, &[]), "repair").expect(0, "repair");
    let reqs = server.requests();
    let messages = &reqs[0].body["messages"];
    let text: String = messages
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            format!(
                "--- {}\n{}\n",
                m["role"].as_str().unwrap(),
                m["content"].as_str().unwrap()
            )
        })
        .collect();
    insta::assert_snapshot!(text);
}

#[test]
fn repairs_in_two_rounds_when_the_first_reply_is_still_wrong() {
    // Round 1: fenced plain code for step 2 that still uses a wrong
    // reference; round 2: a JSON object naming step 2.
    let wrong_step2 = "```python\nblue_hexagonalprism_front=getpos('orange cylinder','left')\nmoveto(blue_hexagonalprism_front)\nplace()\n```";
    let server = Server::start(vec![
        Reply::Content(wrong_step2.to_string()),
        Reply::Content(json!({ "2": STEP2 }).to_string()),
    ]);
    let r = run(repair(&server, WRONG, &[]), "repair");
    r.expect(0, "repair in two rounds");
    assert_eq!(r.stdout, read(FIXED));
    assert!(
        r.stderr.contains("round 1: reply: plain code with code for step 2 (changes step 2); removed a code fence"),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr
            .contains("round 1: still 1 error (E0502 in step 2)"),
        "{}",
        r.stderr
    );
    assert!(r.stderr.contains("checks after 2 rounds"), "{}", r.stderr);
    let reqs = server.requests();
    assert_eq!(reqs.len(), 2);
    // The second request shows the model its own (wrong) code.
    assert!(user_message(&reqs[1]).contains("getpos('orange cylinder','left')"));
}

#[test]
fn broken_replies_cost_a_round_each_and_are_explained() {
    let server = Server::start(vec![
        Reply::Content("Sure! I have fixed the code for you.".into()),
        Reply::Content(json!({"steps": [STEP2]}).to_string()),
        Reply::Finish("{\"code\": [\"green_cuboid_pos=getpos('green".into(), "length"),
        Reply::Content(json!({ "2": "blue_hexagonalprism_front=getpos('blue hexagonalprism','front'\nmoveto(blue_hexagonalprism_front)\nplace()" }).to_string()),
        Reply::Content(fixed_reply()),
    ]);
    let r = run(repair(&server, WRONG, &["--max-rounds", "5"]), "repair");
    r.expect(0, "repair after broken replies");
    let e = &r.stderr;
    assert!(
        e.contains("round 1: the reply could not be used: the reply is neither JSON in the `grasp schema code` shape nor robot code"),
        "{e}"
    );
    assert!(
        e.contains("round 2: the reply could not be used: the reply is JSON of the wrong shape"),
        "{e}"
    );
    assert!(
        e.contains(
            "round 3: the reply could not be used: the reply looks like JSON but does not parse"
        ),
        "{e}"
    );
    assert!(e.contains("finish_reason `length`"), "{e}");
    // Code that does not parse is spliced in and diagnosed like any code.
    assert!(e.contains("round 4: still"), "{e}");
    assert!(e.contains("E0112"), "{e}");
    assert!(e.contains("round 5: the task checks"), "{e}");
    let reqs = server.requests();
    assert_eq!(reqs.len(), 5);
    // The model is told what was wrong with its previous reply.
    assert!(user_message(&reqs[1])
        .contains("Your previous reply could not be used: the reply is neither JSON"));
    assert!(user_message(&reqs[3]).contains("cut off"));
    assert!(user_message(&reqs[4]).contains("E0112"));
}

#[test]
fn runs_out_of_rounds_with_the_last_diagnostics() {
    let dir = TempDir::new("out_of_rounds");
    let task = dir.copy(WRONG);
    let server = Server::start(vec![Reply::Content(still_wrong_reply())]);
    let r = run(
        repair(&server, &task, &["--max-rounds", "2", "--write"]),
        "repair",
    );
    r.expect(1, "out of rounds");
    assert!(r.stdout.is_empty(), "{}", r.stdout);
    assert!(r.stderr.contains("E0502"), "{}", r.stderr);
    assert!(
        r.stderr
            .contains("still 1 error after 2 rounds; nothing written"),
        "{}",
        r.stderr
    );
    // A reply that repeats the code is pointed out to the model.
    assert!(
        r.stderr
            .contains("round 1: still 1 error (E0502 in step 2) (the reply changed nothing)"),
        "{}",
        r.stderr
    );
    let reqs = server.requests();
    assert_eq!(reqs.len(), 2);
    assert!(user_message(&reqs[1]).contains("it repeats the current code unchanged"));
    assert_eq!(
        std::fs::read_to_string(&task).unwrap(),
        read(WRONG),
        "--write never writes a task that does not check"
    );
}

#[test]
fn write_overwrites_the_task_only_with_a_result_that_checks() {
    let dir = TempDir::new("write");
    let task = dir.copy(WRONG);
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let r = run(repair(&server, &task, &["--write"]), "repair --write");
    r.expect(0, "repair --write");
    assert!(
        r.stdout.is_empty(),
        "with --write nothing goes to stdout: {}",
        r.stdout
    );
    assert_eq!(std::fs::read_to_string(&task).unwrap(), read(FIXED));
    assert!(r.stderr.contains("wrote"), "{}", r.stderr);
    // A second run finds nothing to do and asks nobody.
    let r = run(repair(&server, &task, &["--write"]), "repair again");
    r.expect(0, "repair a task that checks");
    assert!(r.stderr.contains("already checks"), "{}", r.stderr);
    assert_eq!(server.requests().len(), 1);
}

#[test]
fn a_hanging_endpoint_times_out() {
    let server = Server::start(vec![Reply::Hang(Duration::from_secs(120))]);
    let start = Instant::now();
    let r = run(
        repair(&server, WRONG, &["--timeout-s", "0.5", "--retries", "1"]),
        "repair against a hanging server",
    );
    r.expect(2, "hanging endpoint");
    assert!(
        r.stderr.contains("round 1: no reply from") && r.stderr.contains("within 0.5 s"),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr.contains("gave up after 2 attempts"),
        "{}",
        r.stderr
    );
    assert!(r.stderr.contains("nothing written"), "{}", r.stderr);
    assert_eq!(server.requests().len(), 2);
    assert!(
        start.elapsed() < Duration::from_secs(100),
        "the timeout was not applied"
    );
}

#[test]
fn retries_server_errors_and_cut_bodies_then_succeeds() {
    let server = Server::start(vec![
        Reply::Status(
            500,
            json!({"error": {"message": "CUDA out of memory"}}).to_string(),
            vec![],
        ),
        Reply::CutBody,
        Reply::Status(502, "<html>bad gateway</html>".into(), vec![]),
        Reply::Content(fixed_reply()),
    ]);
    let r = run(
        repair(&server, WRONG, &["--retries", "3"]),
        "repair with retries",
    );
    r.expect(0, "retries then success");
    assert_eq!(r.stdout, read(FIXED));
    let e = &r.stderr;
    // A 5xx to the first structured request may be the schema: asked again
    // without it at once, not as a retry.
    assert!(
        e.contains("with HTTP 500 (CUDA out of memory); asking again without `response_format`"),
        "{e}"
    );
    assert!(e.contains("was cut off"), "{e}");
    assert!(e.contains("HTTP 502 from"), "{e}");
    assert!(e.contains("retry 2 of 3"), "{e}");
    assert!(!e.contains("retry 3 of 3"), "{e}");
    assert!(e.contains("in 4 requests"), "{e}");
    let reqs = server.requests();
    assert_eq!(reqs.len(), 4);
    assert!(reqs[0].body.get("response_format").is_some());
    assert!(reqs[1..]
        .iter()
        .all(|r| r.body.get("response_format").is_none()));

    // Once a structured request was answered, a 5xx is retried as it is.
    let server = Server::start(vec![
        Reply::Content(still_wrong_reply()),
        Reply::Status(500, "{}".into(), vec![]),
        Reply::Content(fixed_reply()),
    ]);
    let r = run(repair(&server, WRONG, &[]), "a later 500");
    r.expect(0, "a later 500");
    assert!(!r.stderr.contains("asking again without"), "{}", r.stderr);
    assert!(server
        .requests()
        .iter()
        .all(|r| r.body.get("response_format").is_some()));
}

#[test]
fn retries_run_out_on_persistent_server_errors() {
    let server = Server::start(vec![Reply::Status(503, "{}".into(), vec![])]);
    let r = run(
        repair(&server, WRONG, &["--retries", "1", "--no-structured"]),
        "repair",
    );
    r.expect(2, "persistent 503");
    assert!(
        r.stderr.contains("HTTP 503") && r.stderr.contains("gave up after 2 attempts"),
        "{}",
        r.stderr
    );
    assert_eq!(server.requests().len(), 2);
}

#[test]
fn backs_off_on_429_as_the_server_asks() {
    let server = Server::start(vec![
        Reply::Status(
            429,
            json!({"error": {"message": "rate limit reached"}}).to_string(),
            vec![("Retry-After", "1".into())],
        ),
        Reply::Content(fixed_reply()),
    ]);
    let r = run(repair(&server, WRONG, &[]), "repair after 429");
    r.expect(0, "429 then success");
    assert!(
        r.stderr.contains("HTTP 429") && r.stderr.contains("rate limit reached"),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr.contains("retrying in 1.0 s"),
        "Retry-After is honoured: {}",
        r.stderr
    );
    assert_eq!(server.requests().len(), 2);
}

#[test]
fn a_refused_connection_is_reported() {
    // A port nobody listens on: bind, then close.
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let endpoint = format!("http://127.0.0.1:{port}/v1");
    let r = run(
        command(&[
            "repair",
            WRONG,
            "--endpoint",
            &endpoint,
            "--model",
            "m",
            "--retries",
            "1",
            "--backoff-ms",
            "20",
        ]),
        "repair against a closed port",
    );
    r.expect(2, "refused");
    assert!(
        r.stderr.contains(&format!("cannot connect to {endpoint}")),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr.contains("gave up after 2 attempts"),
        "{}",
        r.stderr
    );
    assert!(r.stderr.contains("in 2 requests"), "{}", r.stderr);
}

#[test]
fn falls_back_to_json_in_text_when_structured_output_is_refused() {
    let server = Server::start(vec![
        Reply::Status(
            400,
            json!({"error": {"message": "unknown parameter: response_format.json_schema"}})
                .to_string(),
            vec![],
        ),
        Reply::Content(format!(
            "Here is the corrected code:\n```json\n{}\n```",
            fixed_reply()
        )),
    ]);
    let r = run(
        repair(&server, WRONG, &[]),
        "repair without structured output",
    );
    r.expect(0, "fallback");
    assert!(
        r.stderr.contains(
            "note: the endpoint answered the first request with structured output with HTTP 400"
        ),
        "{}",
        r.stderr
    );
    let reqs = server.requests();
    assert_eq!(reqs.len(), 2);
    assert!(reqs[0].body.get("response_format").is_some());
    assert!(reqs[1].body.get("response_format").is_none());
    assert!(user_message(&reqs[1])
        .contains("Reply with the JSON object {\"code\": [...]} only (no prose, no code fence)"));
}

#[test]
fn other_refusals_stop_at_once() {
    let server = Server::start(vec![Reply::Status(
        404,
        json!({"error": {"message": "The model `test-model` does not exist."}}).to_string(),
        vec![],
    )]);
    let r = run(repair(&server, WRONG, &[]), "repair with an unknown model");
    r.expect(2, "404");
    assert!(
        r.stderr
            .contains("HTTP 404: The model `test-model` does not exist."),
        "{}",
        r.stderr
    );
    assert_eq!(server.requests().len(), 1);

    let server = Server::start(vec![Reply::Status(
        401,
        json!({"error": {"message": "Incorrect API key provided"}}).to_string(),
        vec![],
    )]);
    let r = run(repair(&server, WRONG, &[]), "repair without a key");
    r.expect(2, "401");
    assert!(r.stderr.contains("HTTP 401: Incorrect API key provided (no key was sent: set GRASP_API_KEY or OPENAI_API_KEY)"), "{}", r.stderr);
}

#[test]
fn no_structured_asks_for_json_in_the_text() {
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let r = run(
        repair(&server, WRONG, &["--no-structured", "--max-tokens", "512"]),
        "repair --no-structured",
    );
    r.expect(0, "--no-structured");
    let body = &server.requests()[0].body;
    assert!(body.get("response_format").is_none(), "{body}");
    assert_eq!(body["max_tokens"], 512);
    assert_eq!(body["temperature"], 0);
}

#[test]
fn the_api_key_never_appears_in_any_output() {
    let dir = TempDir::new("key");
    let transcript = dir.path("t.jsonl");
    let server = Server::start(vec![
        Reply::Status(
            500,
            format!("{{\"error\": {{\"message\": \"bad key {KEY}\"}}}}"),
            vec![],
        ),
        Reply::EchoAuth,
        Reply::Content(fixed_reply()),
    ]);
    for format in ["human", "json"] {
        let mut c = repair(
            &server,
            WRONG,
            &["--transcript", &transcript, "--format", format],
        );
        c.env("GRASP_API_KEY", KEY)
            .env("OPENAI_API_KEY", "sk-other-key-not-used");
        let r = run(c, "repair with a key");
        assert!(!r.stdout.contains(KEY), "key on stdout: {}", r.stdout);
        assert!(!r.stderr.contains(KEY), "key on stderr: {}", r.stderr);
        assert!(r.code == Some(0) || r.code == Some(1), "{r:?}");
    }
    let t = std::fs::read_to_string(&transcript).unwrap();
    assert!(!t.contains(KEY), "key in the transcript");
    assert!(!t.contains("sk-other-key-not-used"));
    assert!(t.contains("[redacted]"), "the echoed key is redacted");
    // The key was sent, as a bearer token, and GRASP_API_KEY wins.
    let reqs = server.requests();
    assert!(reqs
        .iter()
        .all(|r| r.authorization.as_deref() == Some(&format!("Bearer {KEY}"))));

    // OPENAI_API_KEY is the fallback.
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let mut c = repair(&server, WRONG, &[]);
    c.env("OPENAI_API_KEY", KEY);
    let r = run(c, "repair with OPENAI_API_KEY");
    r.expect(0, "OPENAI_API_KEY");
    assert!(!r.stdout.contains(KEY) && !r.stderr.contains(KEY));
    assert_eq!(
        server.requests()[0].authorization.as_deref(),
        Some(&*format!("Bearer {KEY}"))
    );
}

#[test]
fn the_transcript_has_one_line_per_round_and_a_summary() {
    let dir = TempDir::new("transcript");
    let transcript = dir.path("run.jsonl");
    let server = Server::start(vec![
        Reply::Content("no idea".into()),
        Reply::Content(fixed_reply()),
    ]);
    let r = run(
        repair(&server, WRONG, &["--transcript", &transcript]),
        "repair",
    );
    r.expect(0, "repair with transcript");
    let lines = transcript_lines(&transcript);
    assert_eq!(lines.len(), 3, "{lines:#?}");
    let reqs = server.requests();
    for (i, line) in lines[..2].iter().enumerate() {
        assert_eq!(line["event"], "round");
        assert_eq!(line["round"], i + 1);
        assert_eq!(line["kind"], "repair");
        // The request as sent, and the diagnostics it carried.
        assert_eq!(line["request"], reqs[i].body);
        assert_eq!(line["diagnostics_sent"][0]["code"], "E0502");
        assert_eq!(line["diagnostics_sent"][0]["step"], 2);
        let code_label = &line["diagnostics_sent"][0]["labels"][0];
        assert_eq!(code_label["message"], "the code of this step");
        assert!(code_label["at"]["source"]
            .as_str()
            .unwrap()
            .contains("getpos('yellow triangularprism','front')"));
        assert!(line["usage"]["prompt_tokens"].as_u64().unwrap() > 100);
        assert!(line["elapsed_ms"].is_u64());
    }
    assert_eq!(lines[0]["reply"], "no idea");
    assert!(lines[0]["problem"]
        .as_str()
        .unwrap()
        .contains("neither JSON"));
    assert!(lines[0].get("parsed").is_none());
    assert_eq!(lines[1]["reply"].as_str().unwrap(), fixed_reply());
    assert_eq!(lines[1]["parsed"]["form"], "json");
    assert_eq!(lines[1]["parsed"]["steps"]["2"], STEP2);
    assert_eq!(lines[1]["checks"], true);
    assert_eq!(lines[1]["diagnostics"], json!([]));
    let s = &lines[2];
    assert_eq!(s["event"], "summary");
    assert_eq!(s["status"], "repaired");
    assert_eq!(s["rounds"], 2);
    let sum = |k: &str| {
        lines[..2]
            .iter()
            .map(|l| l["usage"][k].as_u64().unwrap())
            .sum::<u64>()
    };
    assert_eq!(s["usage"]["prompt_tokens"], sum("prompt_tokens"));
    assert_eq!(s["usage"]["completion_tokens"], sum("completion_tokens"));
    // Appending: a second run adds its lines after the first's.
    run(
        repair(&server, WRONG, &["--transcript", &transcript]),
        "again",
    )
    .expect(0, "again");
    assert_eq!(transcript_lines(&transcript).len(), 5);
}

#[test]
fn json_format_prints_one_summary_object() {
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let r = run(
        repair(&server, WRONG, &["--format", "json"]),
        "repair --format json",
    );
    r.expect(0, "json summary");
    let lines: Vec<&str> = r.stdout.lines().collect();
    assert_eq!(lines.len(), 1, "{}", r.stdout);
    let v: Value = serde_json::from_str(lines[0]).unwrap();
    assert_eq!(v["status"], "repaired");
    assert_eq!(v["checks"], true);
    assert_eq!(v["rounds"], 1);
    assert_eq!(v["written"], false);
    assert_eq!(v["result"].as_str().unwrap(), read(FIXED));
    let req = &server.requests()[0].body;
    assert_eq!(v["usage"]["prompt_tokens"], tokens(prompt_chars(req)));
    assert_eq!(
        v["usage"]["completion_tokens"],
        tokens(fixed_reply().chars().count())
    );
    assert_eq!(v["usage"]["requests"], 1);
    assert!(
        !r.stderr.contains("tokens:"),
        "the totals are in the summary: {}",
        r.stderr
    );

    // Out of rounds: the last diagnostics are in the summary.
    let server = Server::start(vec![Reply::Content(still_wrong_reply())]);
    let r = run(
        repair(&server, WRONG, &["--format", "json", "--max-rounds", "1"]),
        "json, out of rounds",
    );
    r.expect(1, "json out of rounds");
    let v: Value = serde_json::from_str(r.stdout.trim()).unwrap();
    assert_eq!(v["status"], "out_of_rounds");
    assert_eq!(v["diagnostics"][0]["code"], "E0502");
    assert!(v.get("result").is_none());
}

#[test]
fn no_endpoint_says_how_to_configure_one() {
    for args in [
        vec!["repair", WRONG],
        vec![
            "generate",
            "--plan",
            "pick('green cuboid')",
            "--task",
            WRONG,
        ],
    ] {
        let r = run(command(&args), "no endpoint");
        r.expect(2, "no endpoint");
        for want in [
            "no model endpoint configured",
            "--endpoint",
            "GRASP_ENDPOINT",
            "OPENAI_BASE_URL",
            "vLLM",
            "http://127.0.0.1:8000/v1",
            "Ollama",
            "http://127.0.0.1:11434/v1",
        ] {
            assert!(r.stderr.contains(want), "want {want:?} in\n{}", r.stderr);
        }
        assert!(r.stdout.is_empty());
    }
    // The environment variables configure it too (here: a model is missing).
    let mut c = command(&["repair", WRONG]);
    c.env("GRASP_ENDPOINT", "http://127.0.0.1:9/v1");
    let r = run(c, "no model");
    r.expect(2, "no model");
    assert!(r.stderr.contains("--model NAME"), "{}", r.stderr);
    // A URL that is not one.
    let r = run(
        command(&[
            "repair",
            WRONG,
            "--endpoint",
            "localhost:8000",
            "--model",
            "m",
        ]),
        "bad url",
    );
    r.expect(2, "bad url");
    assert!(r.stderr.contains("not an endpoint URL"), "{}", r.stderr);
}

#[test]
fn usage_errors_exit_2() {
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let r = run(repair(&server, "no/such/task.json", &[]), "missing task");
    r.expect(2, "missing task");
    assert!(r.stderr.contains("no such file"), "{}", r.stderr);
    let r = run(repair(&server, "examples/blocks.grasp", &[]), "not a task");
    r.expect(2, "grasp source");
    assert!(r.stderr.contains("not a LongVIL task file"), "{}", r.stderr);
    let r = run(
        repair(&server, WRONG, &["--timeout-s", "0"]),
        "zero timeout",
    );
    r.expect(2, "zero timeout");
    assert!(server.requests().is_empty());
}

#[test]
fn errors_outside_the_code_are_not_sent_to_the_model() {
    let dir = TempDir::new("unfixable");
    let task = dir.path("plan_error.json");
    let text = read(WRONG).replace("\"pick('orange cylinder')\"", "\"grab('orange cylinder')\"");
    std::fs::write(&task, text).unwrap();
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let r = run(repair(&server, &task, &[]), "repair a broken plan");
    r.expect(1, "unfixable");
    assert!(r.stderr.contains("E0114"), "{}", r.stderr);
    assert!(r.stderr.contains("outside the code"), "{}", r.stderr);
    assert!(server.requests().is_empty());
}

#[test]
fn generate_writes_code_for_a_plan_end_to_end() {
    let dir = TempDir::new("generate");
    let out = dir.path("generated.json");
    let transcript = dir.path("gen.jsonl");
    let plan = "1. pick('green cuboid')\n2. place('blue hexagonalprism','front')\n3. pick('yellow triangularprism')\n4. place('blue hexagonalprism','left')\n5. pick('orange cylinder')\n6. place('blue hexagonalprism','top')";
    // The first draft has the wrong reference in step 2; one repair round
    // fixes it.
    let server = Server::start(vec![
        Reply::Content(still_wrong_reply()),
        Reply::Content(json!({ "code": [STEP2] }).to_string()),
    ]);
    let endpoint = server.endpoint();
    let r = run(
        command(&[
            "generate",
            "--plan",
            plan,
            "--task",
            WRONG,
            "--out",
            &out,
            "--endpoint",
            &endpoint,
            "--model",
            "test-model",
            "--transcript",
            &transcript,
        ]),
        "generate",
    );
    r.expect(0, "generate");
    assert!(
        r.stdout.is_empty(),
        "--out: nothing on stdout: {}",
        r.stdout
    );
    let reqs = server.requests();
    assert_eq!(reqs.len(), 2);
    let first = user_message(&reqs[0]);
    assert!(
        first.contains("Write the code of every plan step"),
        "{first}"
    );
    assert!(
        first.contains("4. place('blue hexagonalprism','left')"),
        "{first}"
    );
    assert!(
        !first.contains("getpos('yellow triangularprism','front')"),
        "the task's own code is not shown: {first}"
    );
    assert!(user_message(&reqs[1]).contains("E0502"));
    let written = std::fs::read_to_string(&out).unwrap();
    assert_eq!(written, read(FIXED));
    run(command(&["check", &out]), "check generated").expect(0, "generated task checks");
    let lines = transcript_lines(&transcript);
    assert_eq!(lines[0]["kind"], "generate");
    assert_eq!(lines[1]["kind"], "repair");
    assert_eq!(lines[2]["status"], "generated");

    // A plan given as a JSON file, printed to stdout.
    let plan_file = dir.path("plan.json");
    let plan_json = json!({"action_sequences": read_plan_of(FIXED)});
    std::fs::write(&plan_file, plan_json.to_string()).unwrap();
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let endpoint = server.endpoint();
    let r = run(
        command(&[
            "generate",
            "--plan",
            &plan_file,
            "--task",
            WRONG,
            "--endpoint",
            &endpoint,
            "--model",
            "m",
        ]),
        "generate to stdout",
    );
    r.expect(0, "generate to stdout");
    assert_eq!(r.stdout, read(FIXED));
}

fn read_plan_of(rel: &str) -> Vec<String> {
    let v: Value = serde_json::from_str(&read(rel)).unwrap();
    v["action_sequences"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap().to_string())
        .collect()
}

#[test]
fn generate_refuses_a_plan_it_cannot_read() {
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let endpoint = server.endpoint();
    let r = run(
        command(&[
            "generate",
            "--plan",
            "[1, 2]",
            "--task",
            WRONG,
            "--endpoint",
            &endpoint,
            "--model",
            "m",
        ]),
        "generate with a bad plan",
    );
    r.expect(2, "bad plan");
    assert!(
        r.stderr.contains("the plan's actions are strings"),
        "{}",
        r.stderr
    );
    let r = run(
        command(&[
            "generate",
            "--plan",
            "pick('green cuboid')\nthrow('orange cylinder')",
            "--task",
            WRONG,
            "--endpoint",
            &endpoint,
            "--model",
            "m",
        ]),
        "generate with an unknown action",
    );
    r.expect(1, "unknown action");
    assert!(r.stderr.contains("E0114"), "{}", r.stderr);
    assert!(server.requests().is_empty());
}

// ------------------------------------------------------------ real replies

/// The fixed task's code, one line per entry (the task file's layout).
fn fixed_lines() -> Vec<String> {
    let v: Value = serde_json::from_str(&read(FIXED)).unwrap();
    v["code"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_str().unwrap().to_string())
        .collect()
}

/// A 200 whose body is `choice` as the only choice.
fn choice_body(choice: Value) -> Reply {
    Reply::Status(
        200,
        json!({"id": "x", "object": "chat.completion", "choices": [choice]}).to_string(),
        vec![],
    )
}

#[test]
fn repairs_in_one_round_from_fenced_code_wrapped_in_prose() {
    let code = fixed_lines().join("\n");
    let reply = format!(
        "Here is the corrected code:\n\n```python\n{code}\n```\n\nI changed the reference of step 2 \
         to the blue hexagonal prism, as the plan says (place it in front of it)."
    );
    let dir = TempDir::new("prose");
    let transcript = dir.path("t.jsonl");
    let server = Server::start(vec![Reply::Content(reply.clone())]);
    let r = run(
        repair(&server, WRONG, &["--transcript", &transcript]),
        "repair from prose",
    );
    r.expect(0, "prose around the fence");
    assert_eq!(r.stdout, read(FIXED));
    assert_eq!(server.requests().len(), 1, "one round");
    assert!(r.stderr.contains("checks after 1 round"), "{}", r.stderr);
    assert!(
        r.stderr.contains("round 1: reply: plain code with code for all 6 steps (changes step 2); removed a code fence, ignored the prose before the code fence, ignored the text after the code fence"),
        "{}",
        r.stderr
    );
    let lines = transcript_lines(&transcript);
    // The reply is logged as it came; what was dropped is noted.
    assert_eq!(lines[0]["reply"], reply);
    let notes = lines[0]["parsed"]["notes"].to_string();
    assert!(
        notes.contains("ignored the prose before the code fence"),
        "{notes}"
    );
    assert!(
        notes.contains("ignored the text after the code fence"),
        "{notes}"
    );
}

#[test]
fn reads_replies_as_real_servers_write_them() {
    let code = fixed_lines().join("\n");
    let think = format!(
        "<think>\nThe verifier says step 2 places left of {{the wrong object}}.\n```python\npick()\n```\n</think>\n\n```python\n{code}\n```"
    );
    let sse = {
        let mut s = String::new();
        for piece in fixed_reply().as_bytes().chunks(40) {
            let piece = String::from_utf8(piece.to_vec()).unwrap();
            s.push_str(&format!(
                "data: {}\n\n",
                json!({"choices": [{"index": 0, "delta": {"content": piece}}]})
            ));
        }
        s.push_str("data: {\"choices\": [{\"index\": 0, \"delta\": {}, \"finish_reason\": \"stop\"}]}\n\ndata: [DONE]\n\n");
        s
    };
    let cases: Vec<(&str, Reply, &str)> = vec![
        (
            "a <think> block before the fence",
            Reply::Content(think),
            "skipped the model's <think> section",
        ),
        (
            "the task file's flat layout of lines",
            Reply::Content(json!({ "code": fixed_lines() }).to_string()),
            "read the 18 entries of `code` as lines and cut them into 6 steps after each action",
        ),
        (
            "legacy choices[].text",
            choice_body(json!({"index": 0, "text": fixed_reply(), "finish_reason": "stop"})),
            "legacy `choices[].text`",
        ),
        (
            "the answer only in reasoning_content",
            choice_body(
                json!({"index": 0, "message": {"role": "assistant", "content": "", "reasoning_content": fixed_reply()}, "finish_reason": "stop"}),
            ),
            "reading the reply from the model's `reasoning_content`",
        ),
        (
            "an SSE stream nobody asked for",
            Reply::Status(200, sse, vec![]),
            "streamed the reply as server-sent events",
        ),
    ];
    for (what, reply, note) in cases {
        let server = Server::start(vec![reply]);
        let r = run(repair(&server, WRONG, &[]), what);
        r.expect(0, what);
        assert_eq!(r.stdout, read(FIXED), "{what}");
        assert_eq!(server.requests().len(), 1, "{what}: one request");
        assert!(
            r.stderr.contains(note),
            "{what}: want {note:?} in\n{}",
            r.stderr
        );
    }
}

#[test]
fn refusals_tool_calls_and_unreadable_streams_stop_without_retries() {
    let cases: Vec<(&str, Reply, i32, &str, &str)> = vec![
        (
            "a refusal",
            choice_body(
                json!({"index": 0, "message": {"role": "assistant", "content": null, "refusal": "I can't help with controlling robots."}, "finish_reason": "stop"}),
            ),
            1,
            "the model refused to answer: \"I can't help with controlling robots.\"",
            "model_refused",
        ),
        (
            "a tool call",
            choice_body(
                json!({"index": 0, "message": {"role": "assistant", "content": null, "tool_calls": [{"id": "c1", "type": "function", "function": {"name": "run_code", "arguments": "{}"}}]}, "finish_reason": "tool_calls"}),
            ),
            2,
            "the model answered with a tool call (`run_code`) instead of a message",
            "tool_call",
        ),
        (
            "a broken stream",
            Reply::Status(200, "data: {\"choices\": [{\"delta\n\n".into(), vec![]),
            2,
            "a stream of server-sent events, which grasp did not ask for, and it could not be read",
            "endpoint_error",
        ),
    ];
    for (what, reply, code, want, status) in cases {
        let server = Server::start(vec![reply, Reply::Content(fixed_reply())]);
        let r = run(
            repair(&server, WRONG, &["--format", "json", "--retries", "3"]),
            what,
        );
        r.expect(code, what);
        assert!(
            r.stderr.contains(want),
            "{what}: want {want:?} in\n{}",
            r.stderr
        );
        assert!(!r.stderr.contains("retrying"), "{what}: {}", r.stderr);
        assert_eq!(
            server.requests().len(),
            1,
            "{what}: no retry, no second round"
        );
        let v: Value = serde_json::from_str(r.stdout.trim()).unwrap();
        assert_eq!(v["status"], status, "{what}");
        assert!(v.get("result").is_none(), "{what}");
    }
}

// ------------------------------------------------------------ redaction

#[test]
fn a_key_that_is_a_word_of_the_task_changes_nothing() {
    // `pick` is a primitive; `cylinder` (8 characters) is in an object name.
    for key in ["pick", "green", "cylinder"] {
        for format in ["human", "json"] {
            let server = Server::start(vec![Reply::Content(fixed_reply())]);
            let mut c = repair(&server, WRONG, &["--format", format]);
            c.env("GRASP_API_KEY", key);
            let r = run(c, "repair with a word as key");
            r.expect(0, key);
            let result = if format == "human" {
                r.stdout.clone()
            } else {
                let v: Value = serde_json::from_str(r.stdout.trim()).unwrap();
                v["result"].as_str().unwrap().to_string()
            };
            assert_eq!(
                result,
                read(FIXED),
                "key {key:?}, {format}: the task is intact"
            );
            if key.len() < 8 {
                assert!(!r.stderr.contains("[redacted]"), "{key}: {}", r.stderr);
                assert!(!r.stdout.contains("[redacted]"), "{key}: {}", r.stdout);
            }
            assert_eq!(
                server.requests()[0].authorization.as_deref(),
                Some(&*format!("Bearer {key}"))
            );
        }
    }
}

// ------------------------------------------------------------ request options

#[test]
fn request_options_are_sent_as_asked() {
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    run(
        repair(&server, WRONG, &["--temperature", "0.7", "--seed", "42"]),
        "temperature and seed",
    )
    .expect(0, "temperature and seed");
    let body = &server.requests()[0].body;
    assert_eq!(body["temperature"], 0.7);
    assert_eq!(body["seed"], 42);
    assert!(body.get("max_tokens").is_none());

    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    run(
        repair(&server, WRONG, &["--temperature", "none"]),
        "no temperature",
    )
    .expect(0, "no temperature");
    let body = &server.requests()[0].body;
    assert!(body.get("temperature").is_none(), "{body}");
    assert!(body.get("seed").is_none(), "{body}");

    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let r = run(
        repair(&server, WRONG, &["--temperature", "hot"]),
        "bad temperature",
    );
    r.expect(2, "bad temperature");
    assert!(r.stderr.contains("`none` to send none"), "{}", r.stderr);
    assert!(server.requests().is_empty());
}

#[test]
fn max_tokens_moves_to_max_completion_tokens_when_the_server_asks() {
    let server = Server::start(vec![
        Reply::Status(
            400,
            json!({"error": {"message": "Unsupported parameter: 'max_tokens' is not supported with this model. Use 'max_completion_tokens' instead.", "param": "max_tokens"}}).to_string(),
            vec![],
        ),
        Reply::Content(fixed_reply()),
    ]);
    let r = run(
        repair(&server, WRONG, &["--max-tokens", "900"]),
        "max_completion_tokens",
    );
    r.expect(0, "max_completion_tokens");
    assert!(
        r.stderr
            .contains("the endpoint wants `max_completion_tokens` instead of `max_tokens`"),
        "{}",
        r.stderr
    );
    let reqs = server.requests();
    assert_eq!(reqs.len(), 2);
    assert_eq!(reqs[0].body["max_tokens"], 900);
    assert_eq!(reqs[1].body["max_completion_tokens"], 900);
    assert!(reqs[1].body.get("max_tokens").is_none());
    // Still structured: the 400 was about the token field.
    assert!(reqs[1].body.get("response_format").is_some());
}

#[test]
fn the_endpoint_defaults_to_grasp_endpoint_then_openai_base_url() {
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let mut c = command(&["repair", WRONG, "--model", "m", "--timeout-s", "30"]);
    c.env("OPENAI_BASE_URL", server.endpoint());
    run(c, "OPENAI_BASE_URL").expect(0, "OPENAI_BASE_URL");
    assert_eq!(server.requests().len(), 1);

    let other = Server::start(vec![Reply::Content(fixed_reply())]);
    let mut c = command(&["repair", WRONG, "--model", "m", "--timeout-s", "30"]);
    c.env("OPENAI_BASE_URL", other.endpoint())
        .env("GRASP_ENDPOINT", server.endpoint());
    run(c, "GRASP_ENDPOINT wins").expect(0, "GRASP_ENDPOINT wins");
    assert_eq!(server.requests().len(), 2);
    assert!(other.requests().is_empty());
}

// ------------------------------------------------------------ time and hints

#[test]
fn one_deadline_bounds_the_whole_run() {
    let server = Server::start(vec![Reply::Hang(Duration::from_secs(120))]);
    let start = Instant::now();
    let r = run(
        repair(
            &server,
            WRONG,
            &[
                "--timeout-s",
                "60",
                "--retries",
                "5",
                "--max-rounds",
                "3",
                "--deadline-s",
                "1.5",
            ],
        ),
        "repair with a deadline",
    );
    r.expect(2, "deadline");
    let took = start.elapsed();
    assert!(took < Duration::from_secs(20), "took {took:?}");
    assert!(
        r.stderr
            .contains("s: the run's deadline (`--deadline-s 1.5`) was reached"),
        "{}",
        r.stderr
    );
    assert_eq!(server.requests().len(), 1, "no retry past the deadline");

    // A wait the deadline has no room for is not begun.
    let server = Server::start(vec![
        Reply::Status(429, "{}".into(), vec![("Retry-After", "5".into())]),
        Reply::Content(fixed_reply()),
    ]);
    let start = Instant::now();
    let r = run(
        repair(&server, WRONG, &["--retries", "3", "--deadline-s", "2"]),
        "a wait past the deadline",
    );
    r.expect(2, "wait past the deadline");
    assert!(start.elapsed() < Duration::from_secs(20));
    assert!(
        r.stderr.contains("too little to wait 5.0 s and try again"),
        "{}",
        r.stderr
    );
    assert_eq!(server.requests().len(), 1);
}

#[test]
fn a_404_without_v1_suggests_it() {
    let server = Server::start(vec![Reply::Status(
        404,
        "404 page not found".into(),
        vec![],
    )]);
    let bare = format!("http://{}", server.addr);
    let r = run(
        command(&["repair", WRONG, "--endpoint", &bare, "--model", "m"]),
        "no /v1",
    );
    r.expect(2, "404");
    assert!(
        r.stderr.contains(&format!("try `--endpoint {bare}/v1`")),
        "{}",
        r.stderr
    );
    assert_eq!(server.requests()[0].path, "/chat/completions");
}

#[test]
fn a_cut_reply_suggests_more_tokens() {
    let server = Server::start(vec![
        Reply::Finish(
            "{\"code\": [\"green_cuboid_pos=getpos('green".into(),
            "length",
        ),
        Reply::Content(fixed_reply()),
    ]);
    let r = run(
        repair(&server, WRONG, &["--max-tokens", "16"]),
        "cut at the token limit",
    );
    r.expect(0, "cut reply");
    assert!(
        r.stderr.contains("round 1: note: the reply was cut off at the token limit (finish_reason `length`); raise `--max-tokens` (now 16)"),
        "{}",
        r.stderr
    );
}

#[test]
fn retry_after_dates_are_read_and_long_waits_are_not_waited() {
    for (value, want) in [
        ("3600", "asks to wait 60 min"),
        (
            "Fri, 01 Jan 2100 00:00:00 GMT",
            "min before trying again (Retry-After)",
        ),
    ] {
        let server = Server::start(vec![
            Reply::Status(
                429,
                json!({"error": {"message": "quota"}}).to_string(),
                vec![("Retry-After", value.into())],
            ),
            Reply::Content(fixed_reply()),
        ]);
        let start = Instant::now();
        let r = run(repair(&server, WRONG, &["--retries", "3"]), "Retry-After");
        r.expect(2, value);
        assert!(start.elapsed() < Duration::from_secs(20));
        assert!(r.stderr.contains(want), "{value}: {}", r.stderr);
        assert!(
            r.stderr
                .contains("longer than grasp waits (30 s): try again later"),
            "{}",
            r.stderr
        );
        assert_eq!(
            server.requests().len(),
            1,
            "{value}: no retry into a certain failure"
        );
    }
}

// ------------------------------------------------------------ --write

/// `text` with every line's leading spaces halved and CRLF line endings.
fn two_spaces_crlf(text: &str) -> String {
    text.lines()
        .map(|l| {
            let n = l.len() - l.trim_start_matches(' ').len();
            format!("{}{}", " ".repeat(n / 2), l.trim_start_matches(' '))
        })
        .collect::<Vec<_>>()
        .join("\r\n")
        + if text.ends_with('\n') { "\r\n" } else { "" }
}

#[test]
fn write_keeps_the_files_indentation_and_line_endings() {
    let dir = TempDir::new("layout");
    let task = dir.path("crlf.json");
    std::fs::write(&task, two_spaces_crlf(&read(WRONG))).unwrap();
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let r = run(repair(&server, &task, &["--write"]), "repair a CRLF file");
    r.expect(0, "CRLF --write");
    let written = std::fs::read_to_string(&task).unwrap();
    assert_eq!(written, two_spaces_crlf(&read(FIXED)));
    assert!(!written.replace("\r\n", "").contains('\n'), "no lone LF");
}

// ------------------------------------------------------------ headers, proxies, TLS, inline plans

impl Recorded {
    fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

#[test]
fn extra_headers_are_sent_on_every_request_and_credentials_never_logged() {
    const SECRET: &str = "hdr-secret-7f3a9c21e5";
    let dir = TempDir::new("headers");
    let transcript = dir.path("headers.jsonl");
    let server = Server::start(vec![
        Reply::Content(still_wrong_reply()),
        Reply::Content(fixed_reply()),
    ]);
    let secret_header = format!("X-Api-Key: {SECRET}");
    let r = run(
        repair(
            &server,
            WRONG,
            &[
                "--header",
                "X-Org: team-a",
                "--header",
                &secret_header,
                "--transcript",
                &transcript,
            ],
        ),
        "repair with extra headers",
    );
    r.expect(0, "headers");
    let reqs = server.requests();
    assert_eq!(reqs.len(), 2);
    for q in &reqs {
        assert_eq!(q.header("x-org"), Some("team-a"));
        assert_eq!(q.header("x-api-key"), Some(SECRET));
        assert_eq!(q.header("content-type"), Some("application/json"));
    }
    let log = std::fs::read_to_string(&transcript).unwrap();
    assert!(!log.contains(SECRET), "{log}");
    let lines = transcript_lines(&transcript);
    assert_eq!(lines[0]["headers"]["x-org"], "team-a");
    assert_eq!(lines[0]["headers"]["x-api-key"], "[redacted]");
    assert!(!r.stderr.contains(SECRET) && !r.stdout.contains(SECRET));

    // A server that echoes a credential header has it redacted in messages.
    let server = Server::start(vec![Reply::Status(
        401,
        json!({"error": {"message": format!("bad key {SECRET}")}}).to_string(),
        vec![],
    )]);
    let auth = format!("Authorization: Bearer {SECRET}");
    let r = run(
        repair(&server, WRONG, &["--header", &auth]),
        "a credential header echoed back",
    );
    r.expect(2, "401");
    assert!(!r.stderr.contains(SECRET), "{}", r.stderr);
    assert!(r.stderr.contains("bad key [redacted]"), "{}", r.stderr);
    assert_eq!(
        server.requests()[0].authorization.as_deref(),
        Some(&*format!("Bearer {SECRET}"))
    );

    // A malformed header is a usage error that does not echo it.
    let r = run(
        repair(&server, WRONG, &["--header", SECRET]),
        "a header without a colon",
    );
    r.expect(2, "bad header");
    assert!(r.stderr.contains("`--header` takes"), "{}", r.stderr);
    assert!(!r.stderr.contains(SECRET), "{}", r.stderr);
    let r = run(
        repair(&server, WRONG, &["--header", "Bad Name: x"]),
        "a header with a bad name",
    );
    r.expect(2, "bad header name");
    assert!(r.stderr.contains("is not a header name"), "{}", r.stderr);
}

/// A port nobody listens on: bind, then close.
fn dead_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn loopback_never_goes_through_a_proxy_and_a_dead_proxy_is_named() {
    let proxy = format!("http://127.0.0.1:{}", dead_port());
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let mut c = repair(&server, WRONG, &[]);
    for k in ["HTTP_PROXY", "HTTPS_PROXY", "ALL_PROXY", "http_proxy"] {
        c.env(k, &proxy);
    }
    let r = run(c, "repair on loopback with a dead proxy set");
    r.expect(0, "loopback bypasses the proxy");
    assert_eq!(r.stdout, read(FIXED));
    assert_eq!(server.requests().len(), 1);

    // `localhost` too.
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let endpoint = format!("http://localhost:{}/v1", server.addr.port());
    let mut c = command(&[
        "repair",
        WRONG,
        "--endpoint",
        &endpoint,
        "--model",
        "m",
        "--retries",
        "0",
    ]);
    c.env("HTTP_PROXY", &proxy);
    run(c, "repair on localhost with a dead proxy").expect(0, "localhost");

    // Another host goes through the proxy, and the failure says so (the
    // proxy is on 127.0.0.1: no network is used).
    let mut c = command(&[
        "repair",
        WRONG,
        "--endpoint",
        "http://model.example.invalid/v1",
        "--model",
        "m",
        "--retries",
        "0",
    ]);
    c.env("HTTP_PROXY", &proxy);
    let r = run(c, "repair through a dead proxy");
    r.expect(2, "dead proxy");
    assert!(
        r.stderr.contains(&format!(
            "cannot connect to http://model.example.invalid/v1 through the proxy {proxy}, set by HTTP_PROXY"
        )),
        "{}",
        r.stderr
    );
}

#[test]
fn a_tls_failure_is_said_in_words_and_not_retried() {
    // A server that answers a TLS handshake in plain HTTP.
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let connections = Arc::new(AtomicUsize::new(0));
    {
        let connections = connections.clone();
        std::thread::spawn(move || {
            for stream in listener.incoming() {
                let Ok(mut s) = stream else { continue };
                connections.fetch_add(1, Ordering::SeqCst);
                let _ = s.write_all(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n");
                let _ = s.flush();
            }
        });
    }
    let endpoint = format!("https://127.0.0.1:{port}/v1");
    let r = run(
        command(&[
            "repair",
            WRONG,
            "--endpoint",
            &endpoint,
            "--model",
            "m",
            "--retries",
            "3",
            "--backoff-ms",
            "20",
        ]),
        "repair against plain HTTP over https",
    );
    r.expect(2, "tls");
    assert!(
        r.stderr
            .contains("TLS handshake with 127.0.0.1 failed: the server did not answer in TLS"),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr.contains("use an `http://` endpoint"),
        "{}",
        r.stderr
    );
    assert!(r.stderr.contains("(not retried)"), "{}", r.stderr);
    assert!(!r.stderr.contains("retrying"), "{}", r.stderr);
    assert!(!r.stderr.contains("InvalidContentType"), "{}", r.stderr);
    assert_eq!(connections.load(Ordering::SeqCst), 1);
}

#[test]
fn generate_with_an_inline_plan_names_it_and_hints_in_its_terms() {
    // A plan error: the task file on disk is not where it is.
    let server = Server::start(vec![Reply::Content(fixed_reply())]);
    let endpoint = server.endpoint();
    let r = run(
        command(&[
            "generate",
            "--plan",
            "pick('green cuboid')\nthrow('orange cylinder')",
            "--task",
            WRONG,
            "--endpoint",
            &endpoint,
            "--model",
            "m",
        ]),
        "generate with an unknown action",
    );
    r.expect(1, "unknown action");
    assert!(
        r.stderr.contains(&format!("╭─[<inline plan on {WRONG}>:")),
        "{}",
        r.stderr
    );
    assert!(!r.stderr.contains(&format!("[{WRONG}:")), "{}", r.stderr);
    let words = r.stderr.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(
        words.contains("this is action 2 of the inline plan: `throw('orange cylinder')`"),
        "{}",
        r.stderr
    );

    // No usable reply: the steps without code are named by the plan's
    // actions, not with grasp source.
    let server = Server::start(vec![Reply::Content("I cannot help with that.".into())]);
    let endpoint = server.endpoint();
    let r = run(
        command(&[
            "generate",
            "--plan",
            "pick('green cuboid')\nplace('blue hexagonalprism','front')",
            "--task",
            WRONG,
            "--endpoint",
            &endpoint,
            "--model",
            "m",
            "--max-rounds",
            "1",
        ]),
        "generate with useless replies",
    );
    r.expect(1, "out of rounds");
    assert!(r.stderr.contains("E0209"), "{}", r.stderr);
    assert!(!r.stderr.contains("add `step"), "{}", r.stderr);
    // The help is wrapped to the terminal's width.
    let words = r.stderr.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(
        words.contains(
            "help: no code was written for action 2 of the inline plan, `place('blue hexagonalprism','front')`: no reply gave code for it"
        ),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr
            .contains(&format!("<inline plan on {WRONG}>: still 2 errors")),
        "{}",
        r.stderr
    );
}
