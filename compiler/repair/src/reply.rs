//! Reading a model's reply into new code for some or all plan steps.
//!
//! Accepted, in this order (real models often ignore schemas):
//! 1. JSON, bare or in a ```json fence or amid prose (the outermost
//!    `{…}`):
//!    - `{"code": [s1, …, sN]}` — the `grasp schema code` shape, one string
//!      per plan step: replaces every step;
//!    - `{"code": [a, b]}` with exactly as many entries as failing steps
//!      (and fewer than the plan has): replaces the failing steps, in order;
//!    - `{"code": {"4": "…"}}` or `{"4": "…"}` (keys may read `step 4`):
//!      replaces the steps named;
//!    - `{"code": "…"}`: a whole program as one string;
//! 2. plain code for the whole program, fenced or not: it is cut into steps
//!    after each action primitive; when it has exactly as many steps as are
//!    failing (and fewer than the plan has), it replaces the failing steps.
//!
//! Code fences, `<begin_code>`/`<end_code>` markers and typographic quotes
//! inside code are removed or straightened, each with a note. Anything
//! else is an error in words, which the next round shows the model.

use crate::task::split_program;
use grasp_compiler::import::python;
use grasp_compiler::source::{FileId, Span};
use serde_json::Value;

/// New code read from a reply.
#[derive(Debug, Clone, PartialEq)]
pub enum Proposal {
    /// Code for every step, in order (possibly not as many as the plan has:
    /// the checker then says so).
    All(Vec<String>),
    /// Code for some steps: (step number from 1, code).
    Steps(Vec<(usize, String)>),
}

/// A model's reply as read: what it proposes and how it was written.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadReply {
    /// The code the reply proposes.
    pub proposal: Proposal,
    /// How the reply was written: `json`, `json-steps`, `code`.
    pub form: &'static str,
    /// What was normalised.
    pub notes: Vec<String>,
}

impl ReadReply {
    /// The step numbers this reply changes (all of `1..=total` for
    /// [`Proposal::All`]).
    pub fn changed(&self, total: usize) -> Vec<usize> {
        match &self.proposal {
            Proposal::All(s) => (1..=s.len().max(total)).collect(),
            Proposal::Steps(s) => s.iter().map(|(n, _)| *n).collect(),
        }
    }

    /// Apply to the current steps.
    pub fn apply(&self, current: &[String]) -> Vec<String> {
        match &self.proposal {
            Proposal::All(s) => s.clone(),
            Proposal::Steps(changes) => {
                let mut out = current.to_vec();
                for (n, code) in changes {
                    if let Some(slot) = n.checked_sub(1).and_then(|i| out.get_mut(i)) {
                        *slot = code.clone();
                    }
                }
                out
            }
        }
    }

    /// What the reply does to the code `old` (which `apply` turns into
    /// `new`; the plan has `total` steps), in words — "plain code with code
    /// for all 3 steps (changes steps 1, 2); a fence removed" — and the
    /// steps it really changes (numbered from 1; none when it repeats the
    /// code).
    pub fn describe(&self, old: &[String], new: &[String], total: usize) -> (String, Vec<usize>) {
        let list = |v: &[usize]| {
            let words: Vec<String> = v.iter().map(usize::to_string).collect();
            format!(
                "{} {}",
                if v.len() == 1 { "step" } else { "steps" },
                words.join(", ")
            )
        };
        let differs: Vec<usize> = (0..new.len().max(old.len()))
            .filter(|&i| new.get(i) != old.get(i))
            .map(|i| i + 1)
            .collect();
        let effect = if differs.is_empty() {
            "changes nothing".to_string()
        } else {
            format!("changes {}", list(&differs))
        };
        let what = match &self.proposal {
            Proposal::All(s) => format!(
                "code for all {} ({effect})",
                grasp_compiler::diagnostic::plural(s.len(), "step")
            ),
            Proposal::Steps(_) => format!("code for {} ({effect})", list(&self.changed(total))),
        };
        let notes = if self.notes.is_empty() {
            String::new()
        } else {
            format!("; {}", self.notes.join(", "))
        };
        let form = match self.form {
            "code" => "plain code",
            _ => "JSON",
        };
        (format!("{form} with {what}{notes}"), differs)
    }

    /// The reply as JSON, for the transcript: its form, notes and steps.
    pub fn to_json(&self) -> Value {
        let steps = match &self.proposal {
            Proposal::All(s) => s
                .iter()
                .enumerate()
                .map(|(i, c)| ((i + 1).to_string(), Value::String(c.clone())))
                .collect(),
            Proposal::Steps(s) => s
                .iter()
                .map(|(n, c)| (n.to_string(), Value::String(c.clone())))
                .collect::<serde_json::Map<_, _>>(),
        };
        serde_json::json!({
            "form": self.form,
            "replaces": match self.proposal { Proposal::All(_) => "all steps", Proposal::Steps(_) => "some steps" },
            "steps": steps,
            "notes": self.notes,
        })
    }
}

/// Read `text`; `total` is the number of plan steps, `failing` the steps
/// the model was asked to correct.
pub fn read(text: &str, total: usize, failing: &[usize]) -> Result<ReadReply, String> {
    let mut notes = Vec::new();
    let text = text.trim_start_matches('\u{feff}').trim();
    let text = skip_thinking(text, &mut notes)?;
    let text = text.as_str();
    if text.is_empty() {
        return Err("the reply is empty".into());
    }
    if let Some(v) = json_candidate(text) {
        return match v {
            Ok(v) => from_json(&v, total, failing, &mut notes).map(|(proposal, form)| ReadReply {
                proposal,
                form,
                notes,
            }),
            Err(e) => Err(format!("the reply looks like JSON but does not parse: {e}")),
        };
    }
    let code = normalise(&code_part(text, &mut notes), &mut notes);
    if !looks_like_code(&code) {
        return Err(format!(
            "the reply is neither JSON in the `grasp schema code` shape nor robot code: `{}`",
            crate::client::excerpt(text)
        ));
    }
    let steps = split_program(&code);
    let proposal = if steps.len() == failing.len() && steps.len() < total && !failing.is_empty() {
        Proposal::Steps(failing.iter().copied().zip(steps).collect())
    } else {
        Proposal::All(steps)
    };
    Ok(ReadReply {
        proposal,
        form: "code",
        notes,
    })
}

/// The reply without the `<think>…</think>` sections reasoning models
/// write before the answer (a lone `</think>`: everything before it; some
/// chat templates open the section in the prompt).
fn skip_thinking(text: &str, notes: &mut Vec<String>) -> Result<String, String> {
    const OPEN: &str = "<think>";
    const CLOSE: &str = "</think>";
    let mut out = text.to_string();
    loop {
        match (out.find(OPEN), out.find(CLOSE)) {
            (open, Some(b)) if open.is_none_or(|a| a < b) => {
                push_note(notes, "skipped the model's <think> section");
                let a = open.unwrap_or(0);
                out = format!(
                    "{}{}",
                    out.get(..a).unwrap_or(""),
                    out.get(b + CLOSE.len()..).unwrap_or("")
                );
            }
            (Some(_), _) => {
                return Err(
                    "the reply holds only the model's reasoning (its `<think>` section is never \
                     closed): it was cut off before the answer"
                        .into(),
                )
            }
            _ => return Ok(out.trim().to_string()),
        }
    }
}

/// The code of a reply that is not JSON: with code fences, only their
/// content (the prose around them is dropped, with a note); without,
/// the lines from the first to the last that parse as code.
fn code_part(text: &str, notes: &mut Vec<String>) -> String {
    let blocks = fences(text);
    if !blocks.is_empty() {
        let code: Vec<&(std::ops::Range<usize>, &str)> = blocks
            .iter()
            .filter(|(_, body)| looks_like_code(&normalise(body, &mut Vec::new())))
            .collect();
        let chosen: Vec<&(std::ops::Range<usize>, &str)> = if code.is_empty() {
            blocks.iter().collect()
        } else {
            code
        };
        push_note(notes, "removed a code fence");
        let (first, last) = match (chosen.first(), chosen.last()) {
            (Some(f), Some(l)) => (f.0.start, l.0.end),
            _ => (0, text.len()),
        };
        if !text.get(..first).unwrap_or("").trim().is_empty() {
            push_note(notes, "ignored the prose before the code fence");
        }
        if !text.get(last..).unwrap_or("").trim().is_empty() {
            push_note(notes, "ignored the text after the code fence");
        }
        if chosen.len() > 1 {
            push_note(notes, &format!("joined {} code fences", chosen.len()));
        }
        return chosen
            .iter()
            .map(|(_, body)| *body)
            .collect::<Vec<_>>()
            .join("\n");
    }
    let lines: Vec<&str> = text.lines().collect();
    let is_code = |l: &str| !l.trim().is_empty() && parses_as_code(l);
    let Some(first) = lines.iter().position(|l| is_code(l)) else {
        return text.to_string();
    };
    let last = lines.iter().rposition(|l| is_code(l)).unwrap_or(first);
    if lines
        .get(..first)
        .is_some_and(|b| b.iter().any(|l| !l.trim().is_empty()))
    {
        push_note(notes, "ignored the prose before the code");
    }
    if lines
        .get(last + 1..)
        .is_some_and(|a| a.iter().any(|l| !l.trim().is_empty()))
    {
        push_note(notes, "ignored the text after the code");
    }
    lines.get(first..=last).unwrap_or(&[]).join("\n")
}

/// Every ``` fence: its whole range (fence lines included) and its body.
/// A fence left open runs to the end of the text.
fn fences(text: &str) -> Vec<(std::ops::Range<usize>, &str)> {
    let mut out = Vec::new();
    let mut at = 0;
    while let Some(rel) = text.get(at..).and_then(|t| t.find("```")) {
        let start = at + rel;
        let Some(nl) = text.get(start..).and_then(|t| t.find('\n')) else {
            break;
        };
        let body_start = start + nl + 1;
        let rest = text.get(body_start..).unwrap_or("");
        let (body_end, end) = match rest.find("```") {
            Some(e) => {
                let close = body_start + e;
                let line_end = text
                    .get(close..)
                    .and_then(|t| t.find('\n'))
                    .map_or(text.len(), |n| close + n);
                (close, line_end)
            }
            None => (text.len(), text.len()),
        };
        out.push((start..end, text.get(body_start..body_end).unwrap_or("")));
        at = end.max(start + 3);
    }
    out
}

/// The JSON in the reply: `None` when the reply does not look like JSON at
/// all, `Some(Err)` when it does but does not parse.
fn json_candidate(text: &str) -> Option<Result<Value, String>> {
    let mut candidates: Vec<&str> = vec![text];
    if let Some(inner) = fenced(text) {
        candidates.push(inner);
    }
    if let (Some(a), Some(b)) = (text.find('{'), text.rfind('}')) {
        if a < b {
            if let Some(s) = text.get(a..=b) {
                candidates.push(s);
            }
        }
    }
    for c in &candidates {
        if let Ok(v) = serde_json::from_str::<Value>(c.trim()) {
            if v.is_object() || v.is_array() {
                return Some(Ok(v));
            }
        }
    }
    // JSON-looking text that failed: report the parser's reason for the
    // most likely candidate.
    let main = fenced(text).unwrap_or(text).trim();
    if main.starts_with('{') || (main.starts_with('[') && !main.starts_with("[[")) {
        let e = serde_json::from_str::<Value>(main).err()?;
        let what = if e.is_eof() {
            format!("it ends early ({e}): the reply was cut off")
        } else {
            e.to_string()
        };
        return Some(Err(what));
    }
    None
}

/// The body of the first ``` fence.
fn fenced(text: &str) -> Option<&str> {
    let start = text.find("```")?;
    let after = text.get(start + 3..)?;
    let body_start = after.find('\n')? + 1;
    let body = after.get(body_start..)?;
    let end = body.find("```").unwrap_or(body.len());
    body.get(..end)
}

/// A JSON reply read as a proposal: `{"code": …}` (or the code itself, a
/// list or an object of steps), with the reader's name for it.
fn from_json(
    v: &Value,
    total: usize,
    failing: &[usize],
    notes: &mut Vec<String>,
) -> Result<(Proposal, &'static str), String> {
    let code = match v {
        Value::Object(m) => match m.get("code") {
            Some(c) => c,
            None if !m.is_empty() && m.keys().all(|k| step_number(k).is_some()) => v,
            None => {
                let keys: Vec<String> = m.keys().map(|k| format!("`{k}`")).collect();
                return Err(format!(
                    "the reply is JSON of the wrong shape: expected {{\"code\": [one string per plan step]}}, found an object with {}",
                    if keys.is_empty() { "no keys".to_string() } else { format!("the keys {}", keys.join(", ")) }
                ));
            }
        },
        Value::Array(_) => v,
        _ => return Err("the reply is JSON of the wrong shape: expected an object".into()),
    };
    match code {
        Value::Array(entries) => code_list(entries, total, failing, notes),
        Value::Object(m) => {
            let mut steps = Vec::new();
            for (k, e) in m {
                let Some(n) = step_number(k).filter(|n| (1..=total).contains(n)) else {
                    return Err(format!(
                        "the reply names the step `{k}`, but the plan's steps are 1 to {total}"
                    ));
                };
                let Some(s) = e.as_str() else {
                    return Err(format!(
                        "the reply is JSON of the wrong shape: the code of step {n} is {}, not a string",
                        describe(e)
                    ));
                };
                steps.push((n, normalise(s, notes)));
            }
            steps.sort_by_key(|(n, _)| *n);
            Ok((Proposal::Steps(steps), "json-steps"))
        }
        Value::String(s) => Ok((Proposal::All(split_program(&normalise(s, notes))), "json")),
        other => Err(format!(
            "the reply is JSON of the wrong shape: `code` is {}, expected a list of strings",
            describe(other)
        )),
    }
}

/// `code` as a list of strings: one per plan step, one per failing step,
/// or lines that cut after each action make one of those (with a note).
fn code_list(
    entries: &[Value],
    total: usize,
    failing: &[usize],
    notes: &mut Vec<String>,
) -> Result<(Proposal, &'static str), String> {
    let mut steps = Vec::new();
    for (i, e) in entries.iter().enumerate() {
        let Some(s) = e.as_str() else {
            return Err(format!(
                "the reply is JSON of the wrong shape: entry {} of `code` is {}, not a string",
                i + 1,
                describe(e)
            ));
        };
        steps.push(normalise(s, notes));
    }
    // The task file's own layout is one line per entry: cut the
    // lines into steps the way the task's code is cut.
    let resplit = split_program(&steps.join("\n"));
    let lines = steps.len();
    let subset = |n: usize| n == failing.len() && !failing.is_empty() && n < total;
    if lines == total {
        Ok((Proposal::All(steps), "json"))
    } else if lines > total && resplit.len() == total {
        push_note(
            notes,
            &format!("read the {lines} entries of `code` as lines and cut them into {total} steps after each action"),
        );
        Ok((Proposal::All(resplit), "json"))
    } else if subset(lines) {
        Ok((
            Proposal::Steps(failing.iter().copied().zip(steps).collect()),
            "json-steps",
        ))
    } else if subset(resplit.len()) {
        push_note(
            notes,
            &format!(
                "read the {lines} entries of `code` as lines and cut them into {} after each action",
                if resplit.len() == 1 { "1 step".to_string() } else { format!("{} steps", resplit.len()) }
            ),
        );
        Ok((
            Proposal::Steps(failing.iter().copied().zip(resplit).collect()),
            "json-steps",
        ))
    } else {
        Err(format!(
            "the reply's `code` has {lines} entries ({} steps when cut after each action), but the plan has {total} steps (one string per plan step)",
            resplit.len()
        ))
    }
}

/// `4`, `"step 4"`, `"Step 4"`.
fn step_number(key: &str) -> Option<usize> {
    let k = key.trim();
    let k = k
        .strip_prefix("step")
        .or_else(|| k.strip_prefix("Step"))
        .unwrap_or(k);
    k.trim().parse().ok()
}

fn describe(v: &Value) -> &'static str {
    match v {
        Value::Null => "`null`",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

const MARKERS: &[&str] = &["<begin_code>", "<end_code>", "<end_action>"];

/// Remove code fences and markers; straighten typographic quotes.
fn normalise(code: &str, notes: &mut Vec<String>) -> String {
    let mut out = Vec::new();
    for line in code.lines() {
        let t = line.trim();
        if t.starts_with("```") {
            push_note(notes, "removed a code fence");
            continue;
        }
        let mut l = line.to_string();
        for m in MARKERS {
            if l.contains(m) {
                l = l.replace(m, "");
                push_note(notes, &format!("removed the marker `{m}`"));
            }
        }
        if l.contains(['\u{2018}', '\u{2019}', '\u{201c}', '\u{201d}']) {
            l = l
                .replace(['\u{2018}', '\u{2019}'], "'")
                .replace(['\u{201c}', '\u{201d}'], "\"");
            push_note(notes, "read typographic quotes as straight ones");
        }
        if !l.trim().is_empty() {
            out.push(l.trim().to_string());
        }
    }
    out.join("\n")
}

fn push_note(notes: &mut Vec<String>, note: &str) {
    if !notes.iter().any(|n| n == note) {
        notes.push(note.to_string());
    }
}

/// At least one line is a statement of the primitive-code subset.
fn looks_like_code(text: &str) -> bool {
    let locate = |r: std::ops::Range<usize>| Span::new(FileId(0), r.start, r.end);
    text.lines().any(|l| {
        let p = python::parse_line(l, &locate);
        !p.stmts.is_empty() && p.diagnostics.is_empty()
    })
}

/// A line of the primitive-code subset (a statement or a comment), not
/// prose.
fn parses_as_code(line: &str) -> bool {
    let locate = |r: std::ops::Range<usize>| Span::new(FileId(0), r.start, r.end);
    let l = normalise(line, &mut Vec::new());
    python::parse_line(&l, &locate).diagnostics.is_empty()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reply_is_described_by_what_it_really_changes() {
        let old: Vec<String> = ["pick()", "place()", "pick()"].map(String::from).to_vec();
        let some = ReadReply {
            proposal: Proposal::Steps(vec![(2, "moveto(p)\nplace()".into())]),
            form: "json-steps",
            notes: vec!["a code fence removed".into()],
        };
        let new = some.apply(&old);
        let (what, differs) = some.describe(&old, &new, 3);
        assert_eq!(
            what,
            "JSON with code for step 2 (changes step 2); a code fence removed"
        );
        assert_eq!(differs, [2]);
        let all = ReadReply {
            proposal: Proposal::All(old.clone()),
            form: "code",
            notes: Vec::new(),
        };
        let (what, differs) = all.describe(&old, &all.apply(&old), 3);
        assert_eq!(
            what,
            "plain code with code for all 3 steps (changes nothing)"
        );
        assert!(differs.is_empty());
    }

    const STEP4: &str = "p=getpos('blue hexagonalprism','left')\nmoveto(p)\nplace()";

    #[test]
    fn reads_the_schema_shape() {
        let all: Vec<String> = (0..6).map(|i| format!("pick() # {i}")).collect();
        let r = read(&serde_json::json!({ "code": all }).to_string(), 6, &[4]).unwrap();
        assert_eq!(r.form, "json");
        assert!(matches!(r.proposal, Proposal::All(ref s) if s.len() == 6));
        let r = read(&serde_json::json!({ "code": [STEP4] }).to_string(), 6, &[4]).unwrap();
        assert_eq!(r.proposal, Proposal::Steps(vec![(4, STEP4.to_string())]));
        let r = read(&serde_json::json!({ "step 4": STEP4 }).to_string(), 6, &[4]).unwrap();
        assert_eq!(r.changed(6), [4]);
    }

    #[test]
    fn reads_fenced_json_and_code() {
        let r = read(
            &format!(
                "Here you go:\n```json\n{}\n```",
                serde_json::json!({ "4": STEP4 })
            ),
            6,
            &[4],
        )
        .unwrap();
        assert_eq!(r.changed(6), [4]);
        let r = read(&format!("```python\n{STEP4}\n```"), 6, &[4]).unwrap();
        assert_eq!(r.form, "code");
        assert_eq!(r.proposal, Proposal::Steps(vec![(4, STEP4.to_string())]));
        assert_eq!(r.notes, ["removed a code fence"]);
        let r = read("p=getpos(\u{2018}a\u{2019})\nmoveto(p)\npick()", 6, &[1, 2]).unwrap();
        assert_eq!(
            r.proposal,
            Proposal::All(vec!["p=getpos('a')\nmoveto(p)\npick()".into()])
        );
    }

    #[test]
    fn skips_thinking() {
        let r = read(
            &format!(
                "<think>step 2 uses {{the wrong}} object</think>\n{}",
                serde_json::json!({ "2": STEP4 })
            ),
            6,
            &[2],
        )
        .unwrap();
        assert_eq!(r.changed(6), [2]);
        assert_eq!(r.notes, ["skipped the model's <think> section"]);
        assert!(read("<think>hmm</think>", 6, &[2])
            .unwrap_err()
            .contains("empty"));
    }

    #[test]
    fn reads_code_amid_prose() {
        let r = read(
            &format!(
                "Here is the corrected code:\n```python\n{STEP4}\n```\nThe reference was wrong."
            ),
            6,
            &[4],
        )
        .unwrap();
        assert_eq!(r.proposal, Proposal::Steps(vec![(4, STEP4.to_string())]));
        assert_eq!(
            r.notes,
            [
                "removed a code fence",
                "ignored the prose before the code fence",
                "ignored the text after the code fence"
            ]
        );
        let r = read(&format!("Sure:\n{STEP4}\nDone, hope it helps!"), 6, &[4]).unwrap();
        assert_eq!(r.proposal, Proposal::Steps(vec![(4, STEP4.to_string())]));
        let r = read(&format!("thinking...</think>\n{STEP4}"), 6, &[4]).unwrap();
        assert_eq!(r.changed(6), [4]);
        assert!(read("<think>the object is", 6, &[4])
            .unwrap_err()
            .contains("never closed"));
    }

    #[test]
    fn re_splits_a_flat_list_of_lines() {
        let lines: Vec<String> = (0..6)
            .flat_map(|i| {
                [
                    format!("p{i}=getpos('a')"),
                    format!("moveto(p{i})"),
                    "pick()".into(),
                ]
            })
            .collect();
        let r = read(&serde_json::json!({ "code": lines }).to_string(), 6, &[2]).unwrap();
        assert!(
            matches!(r.proposal, Proposal::All(ref s) if s.len() == 6 && s[1] == "p1=getpos('a')\nmoveto(p1)\npick()")
        );
        assert!(r.notes[0].contains("18 entries"), "{:?}", r.notes);
        let r = read(
            &serde_json::json!({ "code": STEP4.lines().collect::<Vec<_>>() }).to_string(),
            6,
            &[4],
        )
        .unwrap();
        assert_eq!(r.proposal, Proposal::Steps(vec![(4, STEP4.to_string())]));
    }

    #[test]
    fn says_what_is_wrong() {
        assert!(read("", 6, &[4]).unwrap_err().contains("empty"));
        assert!(read("I cannot help with that.", 6, &[4])
            .unwrap_err()
            .contains("neither JSON"));
        assert!(read("{\"code\": [\"pick()\", \"pla", 6, &[4])
            .unwrap_err()
            .contains("cut off"));
        assert!(read("{\"steps\": []}", 6, &[4])
            .unwrap_err()
            .contains("wrong shape"));
        assert!(read("{\"code\": [1]}", 6, &[4])
            .unwrap_err()
            .contains("not a string"));
        assert!(read("{\"code\": [\"pick()\", \"place()\"]}", 6, &[4])
            .unwrap_err()
            .contains("2 entries"));
        assert!(read("{\"9\": \"pick()\"}", 6, &[4])
            .unwrap_err()
            .contains("1 to 6"));
    }
}
