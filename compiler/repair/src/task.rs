//! A LongVIL task file as text: where its plan and code are, the code cut
//! into plan steps, and splicing new code (or a new plan) into it.
//!
//! Splicing is textual: only the bytes of the `code` (or `action_sequences`)
//! value change, so the rest of the file — key order, number formatting,
//! fields grasp does not read — stays exactly as the user wrote it. The new
//! array is written in the file's own layout: its line endings (CRLF or
//! LF), the indentation of the array's entries (or else the file's indent
//! unit), and on one line when the old array was.
//!
//! Steps are cut the way the LongVIL importer cuts them
//! (`grasp_compiler::import::longvil`): a step ends after each line that
//! calls an action primitive (`pick`, `place`, `open`, `close`), and lines
//! after the last such call form one more step.

use grasp_compiler::import::json::{self, JsonOptions, JsonValue};
use grasp_compiler::import::python::{self, PyExpr, PyStmt};
use grasp_compiler::source::{FileId, Span};
use std::ops::Range;

/// The primitives after whose call a code step ends (as in the importer).
const ACTION_PRIMITIVES: &[&str] = &["pick", "place", "open", "close"];

/// The code of one plan step, and where it is in the task file.
#[derive(Debug, Clone, PartialEq)]
pub struct StepCode {
    /// The step's lines, without line breaks.
    pub lines: Vec<String>,
    /// Byte range in the task text, from the first line to the last.
    pub range: Range<usize>,
}

impl StepCode {
    /// The step's code, its lines joined.
    pub fn text(&self) -> String {
        self.lines.join("\n")
    }
}

/// What the repair loop needs to know about a task file.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskView {
    /// The plan actions as written (`pick('green cuboid')`).
    pub plan: Vec<String>,
    /// The objects' names, as the task lists them.
    pub objects: Vec<String>,
    /// The code, cut into steps (numbered from 1).
    pub steps: Vec<StepCode>,
    /// The byte range of the `code` value, when there is one.
    pub code_range: Option<Range<usize>>,
}

impl TaskView {
    /// The number (from 1) of the code step whose bytes contain `offset`.
    pub fn step_at(&self, offset: usize) -> Option<usize> {
        self.steps
            .iter()
            .position(|s| s.range.start <= offset && offset <= s.range.end)
            .map(|i| i + 1)
    }

    /// Whether `offset` lies in the `code` value.
    pub fn in_code(&self, offset: usize) -> bool {
        self.code_range
            .as_ref()
            .is_some_and(|r| r.start <= offset && offset < r.end)
    }
}

/// Read the parts of a task file; `Err` in words when it is not a JSON
/// object (the checker reports the details).
pub fn view(text: &str) -> Result<TaskView, String> {
    let parsed = json::parse(FileId(0), text, JsonOptions::default());
    let Some(root) = parsed.value else {
        return Err("the task file is not valid JSON".into());
    };
    if root.as_object().is_none() {
        return Err("the task file is not a JSON object".into());
    }
    let strings = |v: Option<&JsonValue>| -> Vec<String> {
        v.and_then(JsonValue::as_array)
            .map(|a| {
                a.iter()
                    .filter_map(|e| e.as_str().map(str::to_string))
                    .collect()
            })
            .unwrap_or_default()
    };
    let plan = strings(root.get("action_sequences"));
    let objects = strings(root.get("object_list"));
    let code = root.get("code");
    let mut builder = Steps::default();
    if let Some(code) = code {
        let entries: Vec<&json::JsonString> = match &code.kind {
            json::JsonKind::String(s) => vec![s],
            json::JsonKind::Array(a) => a.iter().filter_map(JsonValue::as_string).collect(),
            _ => Vec::new(),
        };
        for s in entries {
            for (at, line) in python::split_lines(&s.value) {
                if line.trim().is_empty() {
                    continue;
                }
                let span = s.source_span(at..at + line.len());
                builder.push(line, span);
            }
        }
    }
    builder.close();
    Ok(TaskView {
        plan,
        objects,
        steps: builder.steps,
        code_range: code.map(|c| c.span.range()),
    })
}

#[derive(Default)]
struct Steps {
    steps: Vec<StepCode>,
    open: Option<StepCode>,
}

impl Steps {
    fn push(&mut self, line: &str, span: Span) {
        let range = span.range();
        let step = self.open.get_or_insert_with(|| StepCode {
            lines: Vec::new(),
            range: range.clone(),
        });
        step.lines.push(line.trim().to_string());
        step.range.end = range.end;
        if ends_step(line) {
            self.close();
        }
    }

    fn close(&mut self) {
        if let Some(s) = self.open.take() {
            self.steps.push(s);
        }
    }
}

/// Whether a line of code ends its plan step: it calls an action primitive
/// (or, when it does not parse, starts like such a call).
pub fn ends_step(line: &str) -> bool {
    let locate = |r: Range<usize>| Span::new(FileId(0), r.start, r.end);
    let parsed = python::parse_line(line, &locate);
    let calls_action = |e: &PyExpr| matches!(e, PyExpr::Call { callee, .. } if ACTION_PRIMITIVES.contains(&callee.name.as_str()));
    if parsed.stmts.iter().any(|s| match s {
        PyStmt::Assign { value, .. } => calls_action(value),
        PyStmt::Expr(e) => calls_action(e),
    }) {
        return true;
    }
    parsed.stmts.is_empty() && !parsed.diagnostics.is_empty() && {
        let t = line.trim_start();
        ACTION_PRIMITIVES.iter().any(|p| {
            t.strip_prefix(p)
                .is_some_and(|rest| rest.trim_start().starts_with('('))
        })
    }
}

/// Cut a whole program (lines) into plan steps.
pub fn split_program(text: &str) -> Vec<String> {
    let mut steps = Vec::new();
    let mut current: Vec<&str> = Vec::new();
    for line in text.lines() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        current.push(line);
        if ends_step(line) {
            steps.push(current.join("\n"));
            current.clear();
        }
    }
    if !current.is_empty() {
        steps.push(current.join("\n"));
    }
    steps
}

/// The task text with its `code` replaced by `steps` (one JSON string per
/// line, as LongVIL writes code), or added when the task has none.
pub fn with_code(text: &str, steps: &[String]) -> Result<String, String> {
    let lines: Vec<String> = steps
        .iter()
        .flat_map(|s| s.lines())
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .map(str::to_string)
        .collect();
    with_array(text, "code", &lines)
}

/// The byte ranges of the plan's actions (`action_sequences` entries), in
/// plan order.
pub fn plan_ranges(text: &str) -> Vec<Range<usize>> {
    let parsed = json::parse(FileId(0), text, JsonOptions::default());
    parsed
        .value
        .as_ref()
        .and_then(|root| root.get("action_sequences"))
        .and_then(JsonValue::as_array)
        .map(|a| a.iter().map(|e| e.span.range()).collect())
        .unwrap_or_default()
}

/// The task text with its `action_sequences` replaced by `actions`.
pub fn with_plan(text: &str, actions: &[String]) -> Result<String, String> {
    with_array(text, "action_sequences", actions)
}

fn with_array(text: &str, key: &str, items: &[String]) -> Result<String, String> {
    let parsed = json::parse(FileId(0), text, JsonOptions::default());
    let Some(root) = parsed.value else {
        return Err("the task file is not valid JSON".into());
    };
    if root.as_object().is_none() {
        return Err("the task file is not a JSON object".into());
    }
    let mut out = String::with_capacity(text.len() + 64);
    let newline = if text.contains("\r\n") { "\r\n" } else { "\n" };
    // The file's indent unit: the first member's indentation (the root
    // object starts a line).
    let unit = root
        .as_object()
        .and_then(|m| m.first())
        .map(|(k, _)| indent_of(text, k.span.start as usize))
        .filter(|u| !u.is_empty())
        .unwrap_or_else(|| "    ".to_string());
    match root.member(key) {
        Some((k, v)) => {
            let indent = indent_of(text, k.span.start as usize);
            let r = v.span.range();
            let old = text.get(r.clone()).unwrap_or("");
            // The entries' own indentation, when the first starts a line.
            let inner = v
                .as_array()
                .and_then(|a| a.first())
                .map(|e| e.span.start as usize)
                .filter(|&at| starts_line(text, at))
                .map(|at| indent_of(text, at))
                .unwrap_or_else(|| format!("{indent}{unit}"));
            let layout = Layout {
                indent: &indent,
                inner: &inner,
                newline,
                one_line: !old.contains('\n') && old.trim() != "[]",
            };
            out.push_str(text.get(..r.start).unwrap_or(""));
            out.push_str(&array_text(items, &layout));
            out.push_str(text.get(r.end..).unwrap_or(""));
        }
        None => {
            // Insert as the last member, before the closing brace.
            let r = root.span.range();
            let close = r.end.saturating_sub(1);
            let body = text.get(r.start + 1..close).unwrap_or("");
            let indent = root.as_object().and_then(|m| m.first()).map_or_else(
                || "    ".to_string(),
                |(k, _)| indent_of(text, k.span.start as usize),
            );
            let inner = format!("{indent}{unit}");
            let layout = Layout {
                indent: &indent,
                inner: &inner,
                newline,
                one_line: false,
            };
            let before = text.get(..close).unwrap_or("").trim_end();
            out.push_str(before);
            if !body.trim().is_empty() {
                out.push(',');
            }
            out.push_str(newline);
            out.push_str(&indent);
            out.push_str(&serde_json::to_string(key).unwrap_or_default());
            out.push_str(": ");
            out.push_str(&array_text(items, &layout));
            out.push_str(newline);
            out.push_str(text.get(close..).unwrap_or(""));
        }
    }
    Ok(out)
}

/// The whitespace before the first non-blank byte of the line holding
/// `offset`.
fn indent_of(text: &str, offset: usize) -> String {
    let start = text
        .get(..offset)
        .and_then(|t| t.rfind('\n'))
        .map_or(0, |i| i + 1);
    text.get(start..offset)
        .unwrap_or("")
        .chars()
        .take_while(|c| *c == ' ' || *c == '\t')
        .collect()
}

/// Whether only spaces and tabs precede `offset` on its line.
fn starts_line(text: &str, offset: usize) -> bool {
    let before = text.get(..offset).unwrap_or("");
    let line = before
        .rfind('\n')
        .map_or(before, |i| before.get(i + 1..).unwrap_or(""));
    line.chars().all(|c| c == ' ' || c == '\t')
}

/// How to write an array: the member's indentation, the entries', the
/// line ending, and whether on one line.
struct Layout<'a> {
    indent: &'a str,
    inner: &'a str,
    newline: &'a str,
    one_line: bool,
}

fn array_text(items: &[String], l: &Layout<'_>) -> String {
    if items.is_empty() {
        return "[]".into();
    }
    let quoted = items
        .iter()
        .map(|s| serde_json::to_string(s).unwrap_or_default());
    if l.one_line {
        return format!("[{}]", quoted.collect::<Vec<_>>().join(", "));
    }
    let body: Vec<String> = quoted.map(|q| format!("{}{q}", l.inner)).collect();
    let nl = l.newline;
    format!("[{nl}{}{nl}{}]", body.join(&format!(",{nl}")), l.indent)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TASK: &str = r#"{
    "id": "t",
    "object_list": ["a", "b"],
    "action_sequences": ["pick('a')", "place('b','left')"],
    "code": [
        "p=getpos('a')",
        "moveto(p)",
        "pick()",
        "q=getpos('b','left')\nmoveto(q)",
        "place()"
    ],
    "level": "1"
}"#;

    #[test]
    fn cuts_code_into_steps() {
        let v = view(TASK).unwrap();
        assert_eq!(v.plan.len(), 2);
        assert_eq!(v.steps.len(), 2);
        assert_eq!(
            v.steps[1].lines,
            ["q=getpos('b','left')", "moveto(q)", "place()"]
        );
        let at = TASK.find("getpos('b'").unwrap();
        assert_eq!(v.step_at(at), Some(2));
        assert!(v.in_code(at));
        assert!(!v.in_code(TASK.find("level").unwrap()));
    }

    #[test]
    fn splices_code_and_keeps_the_rest() {
        let steps = vec![
            "p=getpos('a')\nmoveto(p)\npick()".to_string(),
            "place()".to_string(),
        ];
        let t = with_code(TASK, &steps).unwrap();
        assert!(t.starts_with("{\n    \"id\": \"t\","));
        assert!(t.contains("\"code\": [\n        \"p=getpos('a')\",\n        \"moveto(p)\""));
        assert!(t.ends_with("    \"level\": \"1\"\n}"));
        let v = view(&t).unwrap();
        assert_eq!(v.steps.len(), 2);
        assert_eq!(v.steps[1].text(), "place()");
    }

    #[test]
    fn keeps_the_files_layout() {
        let crlf = TASK.replace("\n", "\r\n").replace("        \"", "\t\t\"");
        let steps = vec!["pick()".to_string(), "place()".to_string()];
        let t = with_code(&crlf, &steps).unwrap();
        assert!(!t.replace("\r\n", "").contains('\n'), "{t:?}");
        assert!(t.contains("\"code\": [\r\n\t\t\"pick()\",\r\n\t\t\"place()\"\r\n    ],"));
        let one = "{\"id\": \"t\", \"code\": [\"a\"]}";
        assert_eq!(
            with_code(one, &steps).unwrap(),
            "{\"id\": \"t\", \"code\": [\"pick()\", \"place()\"]}"
        );
    }

    #[test]
    fn adds_code_when_missing() {
        let t = with_code("{\n  \"id\": \"t\"\n}\n", &["pick()".to_string()]).unwrap();
        assert_eq!(
            t,
            "{\n  \"id\": \"t\",\n  \"code\": [\n    \"pick()\"\n  ]\n}\n"
        );
        let t = with_plan("{}", &["pick('a')".to_string()]).unwrap();
        assert!(serde_json::from_str::<serde_json::Value>(&t).is_ok(), "{t}");
    }

    #[test]
    fn whole_programs_are_cut_at_actions() {
        let s = split_program(
            "a=getpos('x')\nmoveto(a)\npick()\n\nb=getpos('y','top')\nmoveto(b)\nplace()\n",
        );
        assert_eq!(s.len(), 2);
        assert!(ends_step("x = pick()"));
        assert!(ends_step("pick("));
        assert!(!ends_step("moveto(p)"));
    }
}
