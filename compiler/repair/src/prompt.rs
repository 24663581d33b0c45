//! The messages sent to the model: a system message with the code's
//! grammar and the reply format, and a user message with the scene, the
//! fixed plan, the current code by step and the diagnostics.
//!
//! Diagnostics go in their JSON form (`grasp check --format json`) with two
//! changes that make them readable without the file: byte offsets become
//! quoted snippets (the source line and the marked text), and a verifier's
//! counterexample becomes a sentence naming where each object starts.
//!
//! Every round's request is self-contained (no chat history), so each
//! costs about the same and a transcript line can be replayed alone.

use crate::task::TaskView;
use grasp_compiler::diagnostic::{to_json, Diagnostic};
use grasp_compiler::source::{FileId, SourceMap, Span};
use serde_json::{json, Value};

const SYSTEM_REPAIR: &str = "You correct robot code for tabletop manipulation tasks. \
A verifier checked the code against its plan; the plan is correct and fixed, never change it. \
Correct only the code of the steps named, and copy every other step unchanged.";

const SYSTEM_GENERATE: &str = "You write robot code for tabletop manipulation tasks: \
for every step of a plan, the primitive code that carries it out.";

/// How the reply must be written (the same in both modes; the schema, when
/// the server enforces it, says the same).
fn reply_format(steps: usize) -> String {
    format!(
        "Reply with the JSON object {{\"code\": [...]}} only (no prose, no code fence), holding \
         exactly {steps} strings, one per plan step in plan order; the lines of a step are \
         separated by \\n and the step ends with its action primitive. {}",
        crate::schema::CODE_DESCRIPTION
    )
}

/// One object per line: name and position.
fn scene_text(task_text: &str) -> String {
    let v: Value = serde_json::from_str(task_text).unwrap_or(Value::Null);
    let positions = v.get("positions");
    let mut out = String::new();
    if let Some(list) = v.get("object_list").and_then(Value::as_array) {
        for o in list.iter().filter_map(Value::as_str) {
            let at = positions.and_then(|p| p.get(o)).map(|p| {
                let c = |k: &str| p.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
                format!(" at ({:.3}, {:.3}, {:.3})", c("x"), c("y"), c("z"))
            });
            out.push_str(&format!("- `{o}`{}\n", at.unwrap_or_default()));
        }
    }
    out
}

/// The task's `id`, or else its file name.
fn task_label<'a>(task_text: &str, file_name: &'a str) -> std::borrow::Cow<'a, str> {
    let id = serde_json::from_str::<Value>(task_text)
        .ok()
        .and_then(|v| v.get("id").and_then(Value::as_str).map(str::to_string));
    match id {
        Some(id) if !id.trim().is_empty() => id.into(),
        _ => file_name.into(),
    }
}

fn plan_text(view: &TaskView) -> String {
    view.plan
        .iter()
        .enumerate()
        .map(|(i, a)| format!("{}. {a}\n", i + 1))
        .collect()
}

fn code_text(steps: &[String]) -> String {
    let mut out = String::new();
    for (i, s) in steps.iter().enumerate() {
        out.push_str(&format!("step {}:\n", i + 1));
        for l in s.lines() {
            out.push_str(&format!("    {l}\n"));
        }
    }
    out
}

/// The messages of one repair round.
pub struct RepairPrompt<'a> {
    /// The task file's name, as the prompt shows it.
    pub task_name: &'a str,
    /// The task file's text.
    pub task_text: &'a str,
    /// The task's plan, objects and code steps (see [`TaskView`]).
    pub view: &'a TaskView,
    /// The current code of each plan step.
    pub steps: &'a [String],
    /// Diagnostics as [`diagnostic_for_model`] gives them.
    pub diagnostics: &'a [Value],
    /// The steps (numbered from 1) the diagnostics are about.
    pub failing: &'a [usize],
    /// What was wrong with the previous reply, when it could not be used.
    pub previous_problem: Option<&'a str>,
}

impl RepairPrompt<'_> {
    /// The chat messages: the system message and the user message with the
    /// task, the plan, the code by step and what fails.
    pub fn messages(&self) -> Vec<Value> {
        let total = self.view.plan.len().max(self.steps.len());
        let mut user = format!(
            "Task `{}`. Objects on the table (x, y, z in metres):\n{}\nPlan (verified, fixed):\n{}\nCurrent code, by plan step:\n{}\n",
            task_label(self.task_text, self.task_name),
            scene_text(self.task_text),
            plan_text(self.view),
            code_text(self.steps)
        );
        if self.diagnostics.is_empty() {
            user.push_str("The verifier found no error in the code shown.\n");
        } else {
            user.push_str("The verifier found these errors (one JSON object per line):\n");
            for d in self.diagnostics {
                user.push_str(&ordered(d));
                user.push('\n');
            }
        }
        if let Some(p) = self.previous_problem {
            user.push_str(&format!("\nYour previous reply could not be used: {p}.\n"));
        }
        let which = match self.failing {
            [] => "Correct the code so that it checks".to_string(),
            [one] => format!("Correct the code of step {one} only"),
            many => format!(
                "Correct the code of steps {} only",
                many.iter()
                    .map(usize::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        user.push_str(&format!(
            "\n{which}; copy every other step unchanged. {}",
            reply_format(total)
        ));
        vec![
            json!({"role": "system", "content": SYSTEM_REPAIR}),
            json!({"role": "user", "content": user}),
        ]
    }
}

/// The messages asking for code for a plan.
pub fn generate_messages(task_name: &str, task_text: &str, view: &TaskView) -> Vec<Value> {
    let user = format!(
        "Task `{}`. Objects on the table (x, y, z in metres):\n{}\nPlan:\n{}\n\
         Write the code of every plan step. For example, the plan steps `pick('red block')` and \
         `place('blue box','left')` have the code \
         \"red_block_pos=getpos('red block')\\nmoveto(red_block_pos)\\npick()\" and \
         \"blue_box_left=getpos('blue box','left')\\nmoveto(blue_box_left)\\nplace()\". {}",
        task_label(task_text, task_name),
        scene_text(task_text),
        plan_text(view),
        reply_format(view.plan.len())
    );
    vec![
        json!({"role": "system", "content": SYSTEM_GENERATE}),
        json!({"role": "user", "content": user}),
    ]
}

/// A diagnostic as the model sees it: the JSON form, with spans as quoted
/// snippets, the plan step it is about, and the counterexample in words.
pub fn diagnostic_for_model(
    sources: &SourceMap,
    d: &Diagnostic,
    view: &TaskView,
    file: FileId,
) -> Value {
    let j = to_json(sources, d);
    let mut out = serde_json::Map::new();
    let mut put = |k: &str, v: Value| {
        if !v.is_null() {
            out.insert(k.to_string(), v);
        }
    };
    put("code", j.get("code").cloned().unwrap_or(Value::Null));
    put(
        "severity",
        j.get("severity").cloned().unwrap_or(Value::Null),
    );
    put("message", j.get("message").cloned().unwrap_or(Value::Null));
    if let Some(step) = step_of(d, view, file) {
        put("step", json!(step));
    }
    put("at", snippet(sources, d.span));
    if let Some(m) = &d.primary_label {
        put("label", json!(m));
    }
    let mut labels = Vec::new();
    for l in &d.labels {
        labels.push(json!({"message": l.message, "at": snippet(sources, l.span)}));
    }
    if !labels.is_empty() {
        put("labels", Value::Array(labels));
    }
    put("help", j.get("help").cloned().unwrap_or(Value::Null));
    if let Some(cx) = &d.counterexample {
        put(
            "counterexample",
            Value::String(counterexample_words(cx, d.in_scene)),
        );
    }
    Value::Object(out)
}

/// The order in which a diagnostic's fields are shown to the model: what
/// and where first, details after.
const FIELD_ORDER: &[&str] = &[
    "code",
    "severity",
    "message",
    "step",
    "line",
    "source",
    "marked",
    "at",
    "label",
    "labels",
    "help",
    "counterexample",
];

/// Compact JSON with object keys in [`FIELD_ORDER`] (then alphabetical),
/// rather than serde_json's alphabetical order.
fn ordered(v: &Value) -> String {
    match v {
        Value::Object(m) => {
            let rank = |k: &str| {
                FIELD_ORDER
                    .iter()
                    .position(|f| *f == k)
                    .unwrap_or(usize::MAX)
            };
            let mut keys: Vec<&String> = m.keys().collect();
            keys.sort_by_key(|k| (rank(k), k.as_str()));
            let parts: Vec<String> = keys
                .iter()
                .filter_map(|k| {
                    let key = serde_json::to_string(k).ok()?;
                    Some(format!("{key}:{}", ordered(m.get(k.as_str())?)))
                })
                .collect();
            format!("{{{}}}", parts.join(","))
        }
        Value::Array(a) => format!("[{}]", a.iter().map(ordered).collect::<Vec<_>>().join(",")),
        other => other.to_string(),
    }
}

/// `{"line": 4, "source": "…the line…", "marked": "…"}`: where a span is,
/// without byte offsets.
fn snippet(sources: &SourceMap, span: Span) -> Value {
    let text = sources.text(span.file);
    let (line, _) = sources.line_col(span);
    let start = span.start as usize;
    let line_start = text
        .get(..start)
        .and_then(|t| t.rfind('\n'))
        .map_or(0, |i| i + 1);
    let line_end = text
        .get(start..)
        .and_then(|t| t.find('\n'))
        .map_or(text.len(), |i| start + i);
    json!({
        "line": line,
        "source": text.get(line_start..line_end).unwrap_or("").trim(),
        "marked": sources.slice(span),
    })
}

/// The counterexample scene in words: the task's own scene, or another
/// configuration the code must be right in too.
pub fn counterexample_words(cx: &[(String, [f64; 3])], in_scene: bool) -> String {
    let objects: Vec<String> = cx
        .iter()
        .map(|(name, [x, y, z])| format!("`{name}` at ({x:.3}, {y:.3}, {z:.3})"))
        .collect();
    if in_scene {
        format!(
            "it fails in the task's own scene, where the objects start: {}",
            objects.join(", ")
        )
    } else {
        format!(
            "it fails when the objects start here (not necessarily the task's scene: the code must \
             be right wherever the objects are): {}",
            objects.join(", ")
        )
    }
}

/// The plan step a diagnostic is about: the code step its primary span (or
/// else one of its labels) lies in.
pub fn step_of(d: &Diagnostic, view: &TaskView, file: FileId) -> Option<usize> {
    std::iter::once(d.span)
        .chain(d.labels.iter().map(|l| l.span))
        .filter(|s| s.file == file)
        .find_map(|s| view.step_at(s.start as usize))
}
