//! LongVIL's own program scores — EMA, SMS and FSA exactly as its evaluator's
//! `evaluate_pair` computes them (LongVIL's `evaluate.py`, commit 5266ee3), quirks
//! included, so that grasp's figures can be set beside the ones LongVIL reports.
//!
//! Nothing here is grasp's semantics: the code lines are LongVIL's textual
//! normalisation, the world is a 0.1 m grid, `getpos` assignments set the target,
//! there are no preconditions and stacking records can go stale. The default scores
//! of `grasp eval programs` live in [`super::programs`].
//!
//! The entry point is [`evaluate_pair`]: two JSON texts in, a score, or the reason
//! evaluate.py raises (or never terminates) on the pair — LongVIL's batch mode drops
//! such rows from its averages. Where exact reproduction would need Python's Unicode
//! tables (character names, printability, case mappings of recent characters) or
//! arbitrary-precision grid coordinates, the answer is [`LongvilOutcome::Unreproduced`],
//! never a guess.
//!
//! INVARIANT: the order in which the Python function evaluates (and can fail) is
//! kept: reference file, prediction file, reference code, prediction code, initial
//! state, reference run, prediction run.

use std::collections::HashMap;

/// LongVIL's scores of one pair.
#[derive(Debug, Clone, PartialEq)]
pub struct LongvilScore {
    /// The normalised code line lists are equal.
    pub ema: bool,
    /// Matching prefix of normalised lines over the reference's line count, rounded
    /// to 3 places as Python's `round` does.
    pub sms: f64,
    /// The final states of the grid executor agree.
    pub fsa: bool,
    /// evaluate.py's `diffs`, one string per differing field.
    pub diffs: Vec<String>,
    /// Things LongVIL's executor let pass in the prediction's run that a checker with
    /// preconditions would not, in words (for `--explain`).
    pub pred_quirks: Vec<String>,
    /// The normalised code lines (reference, prediction).
    pub ref_lines: Vec<String>,
    /// The prediction's normalised code lines.
    pub pred_lines: Vec<String>,
}

/// What evaluate.py makes of a pair.
#[derive(Debug, Clone, PartialEq)]
pub enum LongvilOutcome {
    /// evaluate.py scores the pair.
    Scored(LongvilScore),
    /// evaluate.py raises on the pair, or loops forever: its batch mode leaves it out.
    Dropped {
        /// The exception evaluate.py raises (its type and message), why it does not
        /// terminate, or (in `grasp eval longvil`) why a file of the pair cannot be read.
        reason: String,
    },
    /// A form this reimplementation cannot decide exactly.
    Unreproduced {
        /// Why the pair cannot be decided exactly, in words.
        reason: String,
    },
}

/// Why the evaluation stopped.
#[derive(Debug, Clone, PartialEq)]
enum Stop {
    Raise(String),
    Unreproduced(String),
}

type R<T> = Result<T, Stop>;

fn raise<T>(msg: impl Into<String>) -> R<T> {
    Err(Stop::Raise(msg.into()))
}

fn unrepro<T>(msg: impl Into<String>) -> R<T> {
    Err(Stop::Unreproduced(msg.into()))
}

/// LongVIL's `evaluate_pair` on the reference task file and the prediction file
/// (both as the bytes on disk).
pub fn evaluate_pair(reference: &[u8], prediction: &[u8]) -> LongvilOutcome {
    match evaluate(reference, prediction) {
        Ok(s) => LongvilOutcome::Scored(s),
        Err(Stop::Raise(reason)) => LongvilOutcome::Dropped { reason },
        Err(Stop::Unreproduced(reason)) => LongvilOutcome::Unreproduced { reason },
    }
}

fn evaluate(reference: &[u8], prediction: &[u8]) -> R<LongvilScore> {
    let gt = load_json(reference, "reference")?;
    let pred = load_json(prediction, "prediction")?;
    let gt_code = normalize_code(code_field(&gt)?)?;
    let pred_code = normalize_code(code_field(&pred)?)?;
    let ema = gt_code == pred_code;
    let sms = prefix_match(&gt_code, &pred_code)?;
    let initial = build_initial_state(&gt)?;
    let mut ref_exec = Executor::new(initial.clone());
    ref_exec
        .run(&gt_code)
        .map_err(|e| in_code(e, "reference"))?;
    let mut pred_exec = Executor::new(initial);
    pred_exec
        .run(&pred_code)
        .map_err(|e| in_code(e, "prediction"))?;
    let diffs = compare_states(&ref_exec.states, &pred_exec.states);
    Ok(LongvilScore {
        ema,
        sms,
        fsa: diffs.is_empty(),
        diffs,
        pred_quirks: pred_exec.quirks,
        ref_lines: gt_code,
        pred_lines: pred_code,
    })
}

fn in_code(e: Stop, which: &str) -> Stop {
    match e {
        Stop::Raise(m) => Stop::Raise(format!("{m} (in the {which}'s code)")),
        other => other,
    }
}

// ---------------------------------------------------------------------------
// JSON as Python's `json.load` reads it

/// A JSON value as Python holds it after `json.load`.
#[derive(Debug, Clone, PartialEq)]
enum Py {
    None,
    Bool(bool),
    /// An integer literal (decimal digits, no leading zeros; `-0` is stored as `0`).
    Int {
        negative: bool,
        digits: String,
    },
    Float(f64),
    Str(String),
    List(Vec<Py>),
    /// Keys in first-insertion order, the last value of a duplicate key.
    Dict(Vec<(String, Py)>),
}

impl Py {
    fn type_name(&self) -> &'static str {
        match self {
            Py::None => "NoneType",
            Py::Bool(_) => "bool",
            Py::Int { .. } => "int",
            Py::Float(_) => "float",
            Py::Str(_) => "str",
            Py::List(_) => "list",
            Py::Dict(_) => "dict",
        }
    }

    fn truthy(&self) -> bool {
        match self {
            Py::None => false,
            Py::Bool(b) => *b,
            Py::Int { digits, .. } => digits != "0",
            Py::Float(f) => *f != 0.0,
            Py::Str(s) => !s.is_empty(),
            Py::List(v) => !v.is_empty(),
            Py::Dict(v) => !v.is_empty(),
        }
    }

    fn get(&self, key: &str) -> Option<&Py> {
        match self {
            Py::Dict(kv) => kv.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }
}

/// Python's limit on the digits of an integer read from text (3.11+).
const INT_MAX_STR_DIGITS: usize = 4300;
/// Deeper JSON nesting than this is not reproduced (Python's recursion limit is
/// shared with the caller's stack, so the exact depth at which it fails varies).
const MAX_DEPTH: usize = 500;

fn load_json(bytes: &[u8], which: &str) -> R<Py> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        Stop::Raise(format!(
            "UnicodeDecodeError: the {which} is not UTF-8 (byte {})",
            e.valid_up_to()
        ))
    })?;
    if text.starts_with('\u{feff}') {
        return raise(format!(
            "JSONDecodeError: Unexpected UTF-8 BOM in the {which}"
        ));
    }
    // Text mode with universal newlines turns `\r` into `\n`; outside strings both
    // are JSON whitespace and inside strings both are rejected, so nothing changes.
    let mut p = JsonParser {
        s: text.as_bytes(),
        i: 0,
        which,
    };
    p.ws();
    let v = p.value(0)?;
    p.ws();
    if p.i != p.s.len() {
        return p.err("Extra data");
    }
    Ok(v)
}

struct JsonParser<'a> {
    s: &'a [u8],
    i: usize,
    which: &'a str,
}

impl JsonParser<'_> {
    fn err<T>(&self, what: &str) -> R<T> {
        raise(format!(
            "JSONDecodeError: {what} in the {} (char {})",
            self.which, self.i
        ))
    }

    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }

    fn ws(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.i += 1;
        }
    }

    fn starts(&self, lit: &str) -> bool {
        self.s
            .get(self.i..)
            .is_some_and(|r| r.starts_with(lit.as_bytes()))
    }

    fn value(&mut self, depth: usize) -> R<Py> {
        if depth > MAX_DEPTH {
            return unrepro(format!(
                "the {} nests JSON deeper than {MAX_DEPTH} levels",
                self.which
            ));
        }
        match self.peek() {
            Some(b'"') => Ok(Py::Str(self.string()?)),
            Some(b'{') => self.object(depth),
            Some(b'[') => self.array(depth),
            _ => {
                for (lit, v) in [
                    ("null", Py::None),
                    ("true", Py::Bool(true)),
                    ("false", Py::Bool(false)),
                    ("NaN", Py::Float(f64::NAN)),
                    ("Infinity", Py::Float(f64::INFINITY)),
                    ("-Infinity", Py::Float(f64::NEG_INFINITY)),
                ] {
                    if self.starts(lit) {
                        self.i += lit.len();
                        return Ok(v);
                    }
                }
                self.number()
            }
        }
    }

    fn digits(&mut self) -> usize {
        let start = self.i;
        while matches!(self.peek(), Some(b'0'..=b'9')) {
            self.i += 1;
        }
        self.i - start
    }

    /// `(-?(?:0|[1-9]\d*))(\.\d+)?([eE][-+]?\d+)?`, as Python's scanner matches it.
    fn number(&mut self) -> R<Py> {
        let start = self.i;
        let negative = self.peek() == Some(b'-');
        if negative {
            self.i += 1;
        }
        let int_start = self.i;
        match self.peek() {
            Some(b'0') => self.i += 1,
            Some(b'1'..=b'9') => {
                self.digits();
            }
            _ => {
                self.i = start;
                return self.err("Expecting value");
            }
        }
        let int_end = self.i;
        let mut is_float = false;
        if self.peek() == Some(b'.') && matches!(self.s.get(self.i + 1), Some(b'0'..=b'9')) {
            self.i += 1;
            self.digits();
            is_float = true;
        }
        if matches!(self.peek(), Some(b'e' | b'E')) {
            let save = self.i;
            self.i += 1;
            if matches!(self.peek(), Some(b'+' | b'-')) {
                self.i += 1;
            }
            if self.digits() == 0 {
                self.i = save;
            } else {
                is_float = true;
            }
        }
        let text =
            std::str::from_utf8(self.s.get(start..self.i).unwrap_or_default()).unwrap_or_default();
        if is_float {
            // Python's float(): correctly rounded, overflow to inf without error.
            return Ok(Py::Float(text.parse::<f64>().unwrap_or(f64::NAN)));
        }
        let digits = std::str::from_utf8(self.s.get(int_start..int_end).unwrap_or_default())
            .unwrap_or_default()
            .to_string();
        if digits.len() > INT_MAX_STR_DIGITS {
            return raise(format!(
                "ValueError: Exceeds the limit ({INT_MAX_STR_DIGITS} digits) for integer string conversion, in the {}",
                self.which
            ));
        }
        Ok(Py::Int {
            negative: negative && digits != "0",
            digits,
        })
    }

    fn hex4(&mut self) -> R<u32> {
        let h = self
            .s
            .get(self.i..self.i + 4)
            .and_then(|h| std::str::from_utf8(h).ok())
            .filter(|h| h.bytes().all(|b| b.is_ascii_hexdigit()))
            .and_then(|h| u32::from_str_radix(h, 16).ok());
        match h {
            Some(v) => {
                self.i += 4;
                Ok(v)
            }
            None => self.err("Invalid \\uXXXX escape"),
        }
    }

    fn string(&mut self) -> R<String> {
        self.i += 1;
        let mut out = String::new();
        loop {
            let start = self.i;
            while let Some(b) = self.peek() {
                if b == b'"' || b == b'\\' || b < 0x20 {
                    break;
                }
                self.i += 1;
            }
            // The input is valid UTF-8 and the run stops at ASCII bytes only.
            out.push_str(
                std::str::from_utf8(self.s.get(start..self.i).unwrap_or_default())
                    .unwrap_or_default(),
            );
            match self.peek() {
                None => return self.err("Unterminated string starting at"),
                Some(b'"') => {
                    self.i += 1;
                    return Ok(out);
                }
                Some(b'\\') => {
                    self.i += 1;
                    let c = match self.peek() {
                        Some(b'"') => '"',
                        Some(b'\\') => '\\',
                        Some(b'/') => '/',
                        Some(b'b') => '\u{8}',
                        Some(b'f') => '\u{c}',
                        Some(b'n') => '\n',
                        Some(b'r') => '\r',
                        Some(b't') => '\t',
                        Some(b'u') => {
                            self.i += 1;
                            let hi = self.hex4()?;
                            let mut cp = hi;
                            if (0xd800..=0xdbff).contains(&hi) && self.starts("\\u") {
                                let save = self.i;
                                self.i += 2;
                                let lo = self.hex4()?;
                                if (0xdc00..=0xdfff).contains(&lo) {
                                    cp = 0x10000 + ((hi - 0xd800) << 10) + (lo - 0xdc00);
                                } else {
                                    self.i = save;
                                }
                            }
                            match char::from_u32(cp) {
                                Some(c) => out.push(c),
                                None => {
                                    return unrepro(format!(
                                        "the {} holds a lone surrogate \\u{cp:04x} in a string",
                                        self.which
                                    ))
                                }
                            }
                            continue;
                        }
                        _ => return self.err("Invalid \\escape"),
                    };
                    self.i += 1;
                    out.push(c);
                }
                Some(_) => return self.err("Invalid control character"),
            }
        }
    }

    fn object(&mut self, depth: usize) -> R<Py> {
        self.i += 1;
        let mut kv: Vec<(String, Py)> = Vec::new();
        let mut index: HashMap<String, usize> = HashMap::new();
        self.ws();
        if self.peek() == Some(b'}') {
            self.i += 1;
            return Ok(Py::Dict(kv));
        }
        loop {
            if self.peek() != Some(b'"') {
                return self.err("Expecting property name enclosed in double quotes");
            }
            let k = self.string()?;
            self.ws();
            if self.peek() != Some(b':') {
                return self.err("Expecting ':' delimiter");
            }
            self.i += 1;
            self.ws();
            let v = self.value(depth + 1)?;
            match index.get(&k) {
                Some(&at) => {
                    if let Some(slot) = kv.get_mut(at) {
                        slot.1 = v;
                    }
                }
                None => {
                    index.insert(k.clone(), kv.len());
                    kv.push((k, v));
                }
            }
            self.ws();
            match self.peek() {
                Some(b',') => {
                    self.i += 1;
                    self.ws();
                }
                Some(b'}') => {
                    self.i += 1;
                    return Ok(Py::Dict(kv));
                }
                _ => return self.err("Expecting ',' delimiter"),
            }
        }
    }

    fn array(&mut self, depth: usize) -> R<Py> {
        self.i += 1;
        let mut items = Vec::new();
        self.ws();
        if self.peek() == Some(b']') {
            self.i += 1;
            return Ok(Py::List(items));
        }
        loop {
            items.push(self.value(depth + 1)?);
            self.ws();
            match self.peek() {
                Some(b',') => {
                    self.i += 1;
                    self.ws();
                }
                Some(b']') => {
                    self.i += 1;
                    return Ok(Py::List(items));
                }
                _ => return self.err("Expecting ',' delimiter"),
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Python's str() of JSON values

fn py_str(v: &Py) -> R<String> {
    match v {
        Py::Str(s) => Ok(s.clone()),
        other => {
            let mut out = String::new();
            py_repr(other, &mut out)?;
            Ok(out)
        }
    }
}

fn py_repr(v: &Py, out: &mut String) -> R<()> {
    match v {
        Py::None => out.push_str("None"),
        Py::Bool(true) => out.push_str("True"),
        Py::Bool(false) => out.push_str("False"),
        Py::Int { negative, digits } => {
            if *negative {
                out.push('-');
            }
            out.push_str(digits);
        }
        Py::Float(f) => out.push_str(&py_float_repr(*f)),
        Py::Str(s) => py_str_repr(s, out)?,
        Py::List(items) => {
            out.push('[');
            for (i, x) in items.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                py_repr(x, out)?;
            }
            out.push(']');
        }
        Py::Dict(kv) => {
            out.push('{');
            for (i, (k, x)) in kv.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                py_str_repr(k, out)?;
                out.push_str(": ");
                py_repr(x, out)?;
            }
            out.push('}');
        }
    }
    Ok(())
}

/// `repr(str)` for ASCII text; other characters need Python's printability table.
fn py_str_repr(s: &str, out: &mut String) -> R<()> {
    if !s.is_ascii() {
        return unrepro(
            "a code item nests a string with non-ASCII characters (Python's repr depends on its Unicode tables)",
        );
    }
    let quote = if s.contains('\'') && !s.contains('"') {
        '"'
    } else {
        '\''
    };
    out.push(quote);
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '\t' => out.push_str("\\t"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            c if c == quote => {
                out.push('\\');
                out.push(c);
            }
            c if (c as u32) < 0x20 || c as u32 == 0x7f => {
                out.push_str(&format!("\\x{:02x}", c as u32));
            }
            c => out.push(c),
        }
    }
    out.push(quote);
    Ok(())
}

/// `repr(float)`: the shortest round-trip digits, exponent form when the decimal
/// point lies more than 16 digits right or 4 left of the first digit.
fn py_float_repr(f: f64) -> String {
    if f.is_nan() {
        return "nan".into();
    }
    if f.is_infinite() {
        return if f > 0.0 { "inf" } else { "-inf" }.into();
    }
    if f == 0.0 {
        return if f.is_sign_negative() { "-0.0" } else { "0.0" }.into();
    }
    let sign = if f < 0.0 { "-" } else { "" };
    let e = format!("{:e}", f.abs());
    let (mant, exp) = e.split_once('e').unwrap_or((&e, "0"));
    let digits: String = mant.chars().filter(|c| *c != '.').collect();
    let exp: i64 = exp.parse().unwrap_or(0);
    let decpt = exp + 1;
    let n = digits.len() as i64;
    if !(-3..=16).contains(&decpt) {
        let (first, rest) = digits.split_at(1.min(digits.len()));
        let mant = if rest.is_empty() {
            first.to_string()
        } else {
            format!("{first}.{rest}")
        };
        let es = if exp < 0 { '-' } else { '+' };
        format!("{sign}{mant}e{es}{:02}", exp.abs())
    } else if decpt <= 0 {
        format!("{sign}0.{}{digits}", "0".repeat((-decpt) as usize))
    } else if n <= decpt {
        format!("{sign}{digits}{}.0", "0".repeat((decpt - n) as usize))
    } else {
        let (a, b) = digits.split_at(decpt as usize);
        format!("{sign}{a}.{b}")
    }
}

// ---------------------------------------------------------------------------
// Python's notion of whitespace and lines

/// `str.isspace()` (also `\s` in a str pattern).
fn py_space(c: char) -> bool {
    c.is_whitespace() || ('\u{1c}'..='\u{1f}').contains(&c)
}

fn py_strip(s: &str) -> &str {
    s.trim_matches(py_space)
}

/// `str.splitlines()` without the line ends.
fn py_splitlines(s: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut start = 0;
    let mut it = s.char_indices().peekable();
    while let Some((i, c)) = it.next() {
        let boundary = matches!(
            c,
            '\n' | '\r'
                | '\u{b}'
                | '\u{c}'
                | '\u{1c}'
                | '\u{1d}'
                | '\u{1e}'
                | '\u{85}'
                | '\u{2028}'
                | '\u{2029}'
        );
        if boundary {
            out.push(s.get(start..i).unwrap_or_default());
            let mut end = i + c.len_utf8();
            if c == '\r' {
                if let Some(&(j, '\n')) = it.peek() {
                    it.next();
                    end = j + 1;
                }
            }
            start = end;
        }
    }
    if start < s.len() {
        out.push(s.get(start..).unwrap_or_default());
    }
    out
}

/// `re.sub(r"\s*=\s*", "=", line)`: every whitespace run next to an `=` goes.
fn squeeze_equals(line: &str) -> String {
    let chars: Vec<char> = line.chars().collect();
    let mut out = String::with_capacity(line.len());
    let mut i = 0;
    while let Some(&c) = chars.get(i) {
        if py_space(c) {
            let mut j = i;
            while chars.get(j).is_some_and(|&c| py_space(c)) {
                j += 1;
            }
            let before_eq = i > 0 && chars.get(i - 1) == Some(&'=');
            let after_eq = chars.get(j) == Some(&'=');
            if !(before_eq || after_eq) {
                out.extend(chars.get(i..j).unwrap_or_default());
            }
            i = j;
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

/// `re.sub(r"```(?:python|py)?", "", text)`.
fn strip_fences(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find("```") {
        out.push_str(rest.get(..at).unwrap_or_default());
        let mut after = rest.get(at + 3..).unwrap_or_default();
        if let Some(a) = after.strip_prefix("python") {
            after = a;
        } else if let Some(a) = after.strip_prefix("py") {
            after = a;
        }
        rest = after;
    }
    out.push_str(rest);
    out
}

fn is_primitive_line(line: &str) -> bool {
    (line.contains('=') && line.contains("getpos("))
        || (line.starts_with("moveto(") && line.ends_with(')'))
        || matches!(line, "pick()" | "place()" | "open()" | "close()")
}

// ---------------------------------------------------------------------------
// normalize_code

fn code_field(v: &Py) -> R<Option<&Py>> {
    match v {
        Py::Dict(_) => Ok(v.get("code")),
        other => raise(format!(
            "AttributeError: '{}' object has no attribute 'get'",
            other.type_name()
        )),
    }
}

fn normalize_code(code: Option<&Py>) -> R<Vec<String>> {
    let blocks: Vec<&Py> = match code {
        None | Some(Py::None) => return Ok(Vec::new()),
        Some(v @ Py::Str(_)) => vec![v],
        Some(v) if !v.truthy() => Vec::new(),
        Some(Py::List(items)) => items.iter().collect(),
        Some(Py::Dict(kv)) => {
            // Iterating a dict gives its keys.
            return normalize_texts(kv.iter().map(|(k, _)| Ok(k.clone())));
        }
        Some(other) => {
            return raise(format!(
                "TypeError: '{}' object is not iterable (the code)",
                other.type_name()
            ))
        }
    };
    normalize_texts(blocks.into_iter().map(py_str))
}

fn normalize_texts(blocks: impl Iterator<Item = R<String>>) -> R<Vec<String>> {
    let mut code = Vec::new();
    for block in blocks {
        let text = block?.replace("<begin_code>", "").replace("<end_code>", "");
        let text = strip_fences(&text).replace("```", "");
        for raw in py_splitlines(py_strip(&text)) {
            let line = py_strip(raw);
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut line = squeeze_equals(line);
            if let Some((prefix, inner)) = line.split_once("getpos(") {
                let args = py_strip(inner.trim_end_matches(')'));
                let clean = if args.contains(',') {
                    args.split(',').map(py_strip).collect::<Vec<_>>().join(",")
                } else {
                    args.to_string()
                };
                line = format!("{prefix}getpos({clean})");
            }
            if is_primitive_line(&line) {
                code.push(line);
            }
        }
    }
    Ok(code)
}

// ---------------------------------------------------------------------------
// SMS

/// Case mappings Rust and Python (3.11: Unicode 14) share for certain: ASCII and
/// the old Latin, Greek and Cyrillic blocks.
fn lower_is_shared(c: char) -> bool {
    let cp = c as u32;
    c.is_ascii()
        || (0xc0..=0x24f).contains(&cp)
        || (0x370..=0x4ff).contains(&cp)
        || (0x1e00..=0x1eff).contains(&cp)
        || (0xff21..=0xff3a).contains(&cp)
        || c.to_lowercase().eq(std::iter::once(c)) && c.to_uppercase().eq(std::iter::once(c))
}

fn normalize_line(line: &str) -> R<String> {
    let mut out = String::new();
    let mut in_space = false;
    for c in py_strip(line).chars() {
        if py_space(c) {
            if !in_space {
                out.push('_');
            }
            in_space = true;
            continue;
        }
        in_space = false;
        if c != '\'' && c != '"' {
            out.push(c);
        }
    }
    if let Some(c) = out.chars().find(|&c| !lower_is_shared(c)) {
        return unrepro(format!(
            "a code line holds `{c}`, whose lower case may differ between Python's Unicode tables and Rust's"
        ));
    }
    Ok(out.to_lowercase())
}

/// Python's `round(x, 3)`: the exact binary value rounded half to even.
fn round3(x: f64) -> f64 {
    // Rust's fixed-precision formatting is exact, ties to even, like `_Py_dg_dtoa`.
    format!("{x:.3}").parse().unwrap_or(x)
}

fn prefix_match(gt: &[String], pred: &[String]) -> R<f64> {
    let mut matched = 0usize;
    for (g, p) in gt.iter().zip(pred) {
        if g == p || normalize_line(g)? == normalize_line(p)? {
            matched += 1;
        } else {
            break;
        }
    }
    if gt.is_empty() {
        return Ok(0.0);
    }
    Ok(round3(matched as f64 / gt.len() as f64))
}

// ---------------------------------------------------------------------------
// The grid world

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Door {
    Open,
    Closed,
}

#[derive(Debug, Clone, PartialEq)]
struct ObjState {
    position: [i128; 2],
    on_top_of: Option<usize>,
    top_object: Option<usize>,
    held: bool,
    open_state: Option<Door>,
}

#[derive(Debug, Clone, PartialEq)]
struct States {
    /// Object names in dict order (first appearance in `object_list`).
    names: Vec<String>,
    index: HashMap<String, usize>,
    objs: Vec<ObjState>,
}

/// `y / 0.1` then `int()`, with Python's errors.
fn grid(v: &Py, axis: &str) -> R<i128> {
    let f = match v {
        Py::Bool(b) => f64::from(u8::from(*b)),
        Py::Int { negative, digits } => {
            let f: f64 = digits.parse().unwrap_or(f64::INFINITY);
            if f.is_infinite() {
                return raise(format!(
                    "OverflowError: int too large to convert to float (position {axis})"
                ));
            }
            if *negative {
                -f
            } else {
                f
            }
        }
        Py::Float(f) => *f,
        other => {
            return raise(format!(
                "TypeError: unsupported operand type(s) for /: '{}' and 'float' (position {axis})",
                other.type_name()
            ))
        }
    };
    let q = f / 0.1;
    if q.is_nan() {
        return raise(format!(
            "ValueError: cannot convert float NaN to integer (position {axis})"
        ));
    }
    if q.is_infinite() {
        return raise(format!(
            "OverflowError: cannot convert float infinity to integer (position {axis})"
        ));
    }
    let t = q.trunc();
    if t.abs() >= 1.7e38 {
        return unrepro(format!(
            "a grid coordinate ({t:e}) is beyond what this reimplementation holds"
        ));
    }
    Ok(t as i128)
}

fn key_error<T>(key: &str) -> R<T> {
    raise(format!("KeyError: '{key}'"))
}

/// `build_initial_state(gt_json)`: every object of `object_list` at its
/// grid cell, a drawer open when there are pre-actions; each raise where
/// the Python raises.
fn build_initial_state(gt: &Py) -> R<States> {
    let pre_actions = gt.get("pre_action_sequences").is_some_and(Py::truthy);
    let mut states = States {
        names: Vec::new(),
        index: HashMap::new(),
        objs: Vec::new(),
    };
    for obj in object_list(gt)? {
        let (name, pos) = position_of(gt, &obj)?;
        let Some(x) = pos.get("x") else {
            return key_error("x");
        };
        let Some(y) = pos.get("y") else {
            return key_error("y");
        };
        let row = grid(y, "y")?;
        let col = grid(x, "x")?;
        let is_drawer = name.contains("drawer");
        let state = ObjState {
            position: [row, col],
            on_top_of: None,
            top_object: None,
            held: false,
            open_state: match (is_drawer, pre_actions) {
                (true, true) => Some(Door::Open),
                (true, false) => Some(Door::Closed),
                _ => None,
            },
        };
        match states.index.get(name.as_str()) {
            Some(&i) => {
                if let Some(slot) = states.objs.get_mut(i) {
                    *slot = state;
                }
            }
            None => {
                states.index.insert(name.clone(), states.objs.len());
                states.names.push(name.clone());
                states.objs.push(state);
            }
        }
    }
    Ok(states)
}

/// `for obj in gt_json["object_list"]`: a list's items, a string's
/// characters, a dict's keys; a KeyError or TypeError as Python raises it.
/// (`gt_json["positions"]` is read inside the loop, so an empty list never
/// reads it.)
fn object_list(gt: &Py) -> R<Vec<Py>> {
    let Some(list) = gt.get("object_list") else {
        return key_error("object_list");
    };
    match list {
        Py::List(items) => Ok(items.clone()),
        Py::Str(s) => Ok(s.chars().map(|c| Py::Str(c.to_string())).collect()),
        Py::Dict(kv) => Ok(kv.iter().map(|(k, _)| Py::Str(k.clone())).collect()),
        other => raise(format!(
            "TypeError: '{}' object is not iterable (object_list)",
            other.type_name()
        )),
    }
}

/// `gt_json["positions"][obj]`, which must be a dict to be indexed by
/// `"x"` and `"y"`, with `obj` as the str it must be; raised in Python's
/// order (`positions` is looked up before `obj` is used).
fn position_of<'a, 'o>(gt: &'a Py, obj: &'o Py) -> R<(&'o String, &'a Py)> {
    let Some(positions) = gt.get("positions") else {
        return key_error("positions");
    };
    let Py::Str(name) = obj else {
        return raise(format!(
            "{} object in object_list: not a str key of positions, and `\"drawer\" in obj` fails",
            obj.type_name()
        ));
    };
    let pos = match positions {
        Py::Dict(_) => match positions.get(name) {
            Some(p) => p,
            None => return key_error(name),
        },
        other => {
            return raise(format!(
                "TypeError: positions is a {}, indexed by a str",
                other.type_name()
            ))
        }
    };
    if !matches!(pos, Py::Dict(_)) {
        return raise(format!(
            "TypeError: the position of `{name}` is a {}, indexed by a str",
            pos.type_name()
        ));
    }
    Ok((name, pos))
}

// ---------------------------------------------------------------------------
// CodeExecutor

type Target = (String, Option<String>);

struct Executor {
    states: States,
    last_target: Option<Target>,
    held_object: Option<usize>,
    /// Since the last `getpos` assignment, has a `moveto` been seen?
    moved_since_getpos: bool,
    quirks: Vec<String>,
}

fn direction_delta(d: &str) -> Option<(i128, i128)> {
    match d {
        "front" => Some((1, 0)),
        "behind" => Some((-1, 0)),
        "left" => Some((0, -1)),
        "right" => Some((0, 1)),
        "top" | "into" => Some((0, 0)),
        _ => None,
    }
}

impl Executor {
    fn new(states: States) -> Self {
        Executor {
            states,
            last_target: None,
            held_object: None,
            moved_since_getpos: true,
            quirks: Vec::new(),
        }
    }

    fn name(&self, i: usize) -> &str {
        self.states.names.get(i).map_or("", String::as_str)
    }

    fn obj(&mut self, i: usize) -> R<&mut ObjState> {
        match self.states.objs.get_mut(i) {
            Some(o) => Ok(o),
            None => unrepro("internal: object index out of range"),
        }
    }

    fn pos_of(&self, i: usize) -> [i128; 2] {
        self.states.objs.get(i).map_or([0, 0], |o| o.position)
    }

    fn stack_top_at(&self, pos: [i128; 2]) -> R<Option<usize>> {
        let n = self.states.objs.len();
        let mut best: Option<usize> = None;
        for (i, o) in self.states.objs.iter().enumerate() {
            if o.position != pos {
                continue;
            }
            let mut cur = i;
            let mut steps = 0;
            while let Some(next) = self.states.objs.get(cur).and_then(|o| o.top_object) {
                cur = next;
                steps += 1;
                if steps > n {
                    return raise(format!(
                        "evaluate.py does not terminate: stacking cycle through `{}` (its top_object chain loops in _stack_top_at)",
                        self.name(i)
                    ));
                }
            }
            if best.is_none_or(|b| self.name(cur) < self.name(b)) {
                best = Some(cur);
            }
        }
        Ok(best)
    }

    fn getpos(&self, obj: &str, direction: Option<&str>) -> R<[i128; 2]> {
        let Some(&i) = self.states.index.get(obj) else {
            return raise(format!("RuntimeError: getpos target does not exist: {obj}"));
        };
        let base = self.pos_of(i);
        let Some(d) = direction else {
            return Ok(base);
        };
        let Some((dx, dy)) = direction_delta(d) else {
            return raise(format!("ValueError: Unknown direction: {d}"));
        };
        match (base[0].checked_add(dx), base[1].checked_add(dy)) {
            (Some(a), Some(b)) => Ok([a, b]),
            _ => unrepro("a grid coordinate overflows"),
        }
    }

    fn pick(&mut self) -> R<()> {
        let Some((obj, _)) = self.last_target.clone() else {
            return raise("RuntimeError: pick called without a target");
        };
        let Some(&i) = self.states.index.get(&obj) else {
            return raise(format!("RuntimeError: pick target does not exist: {obj}"));
        };
        if !self.moved_since_getpos {
            self.quirks.push(format!(
                "pick() of `{obj}` with no moveto after its getpos: LongVIL's getpos assignment already sets the target"
            ));
        }
        if let Some(h) = self.held_object.filter(|&h| h != i) {
            self.quirks.push(format!(
                "pick() of `{obj}` while holding `{}`: no precondition (both count as held)",
                self.name(h)
            ));
        }
        if let Some(t) = self.states.objs.get(i).and_then(|o| o.top_object) {
            self.quirks.push(format!(
                "pick() of `{obj}` with `{}` recorded on top: no precondition, and the record stays",
                self.name(t)
            ));
        }
        let under = {
            let o = self.obj(i)?;
            o.held = true;
            let under = o.on_top_of;
            o.on_top_of = None;
            under
        };
        self.held_object = Some(i);
        if let Some(u) = under.filter(|&u| !self.name(u).is_empty()) {
            self.obj(u)?.top_object = None;
        }
        Ok(())
    }

    fn place(&mut self) -> R<()> {
        let (Some(obj), Some((target, direction))) = (self.held_object, self.last_target.clone())
        else {
            return raise("RuntimeError: No object to place or target not set");
        };
        let Some(&t) = self.states.index.get(&target) else {
            return raise(format!(
                "RuntimeError: place target does not exist: {target}"
            ));
        };
        if !self.moved_since_getpos {
            self.quirks.push(format!(
                "place() at `{target}` with no moveto after its getpos: LongVIL's getpos assignment already sets the target"
            ));
        }
        match direction.as_deref() {
            Some(d @ ("top" | "into")) => {
                let p = self.pos_of(t);
                self.obj(obj)?.position = p;
                if d == "into" {
                    let door = self.states.objs.get(t).and_then(|o| o.open_state);
                    if door == Some(Door::Closed) {
                        return raise(format!(
                            "RuntimeError: Cannot place into closed drawer: {target}"
                        ));
                    }
                }
                self.obj(obj)?.on_top_of = Some(t);
                self.obj(t)?.top_object = Some(obj);
            }
            d => {
                let new_pos = self.getpos(&target, d)?;
                self.obj(obj)?.position = new_pos;
                if let Some(top) = self.stack_top_at(new_pos)?.filter(|&top| top != obj) {
                    self.quirks.push(format!(
                        "place() of `{}` lands on the cell of `{}` and is auto-stacked on it",
                        self.name(obj),
                        self.name(top)
                    ));
                    let under = self.states.objs.get(obj).and_then(|o| o.on_top_of);
                    if let Some(u) = under.filter(|&u| !self.name(u).is_empty()) {
                        self.obj(u)?.top_object = None;
                    }
                    self.obj(obj)?.on_top_of = Some(top);
                    self.obj(top)?.top_object = Some(obj);
                }
            }
        }
        self.obj(obj)?.held = false;
        self.held_object = None;
        Ok(())
    }

    fn set_doors(&mut self, to: Door) {
        for o in &mut self.states.objs {
            if o.open_state.is_some() {
                o.open_state = Some(to);
            }
        }
    }

    fn run(&mut self, lines: &[String]) -> R<()> {
        let mut var_map: HashMap<String, Target> = HashMap::new();
        for line in lines {
            let line = py_strip(line);
            if line.is_empty() {
                continue;
            }
            if line.contains('=') && line.contains("getpos(") {
                let (var, expr) = line.split_once('=').unwrap_or((line, ""));
                let target = parse_getpos(py_strip(expr))?;
                var_map.insert(py_strip(var).to_string(), target.clone());
                self.last_target = Some(target);
                self.moved_since_getpos = false;
                continue;
            }
            if line.starts_with("moveto(") && line.ends_with(')') {
                let var = py_strip(line.get(7..line.len() - 1).unwrap_or_default());
                let Some(t) = var_map.get(var) else {
                    return raise(format!("RuntimeError: moveto variable not defined: {var}"));
                };
                self.last_target = Some(t.clone());
                self.moved_since_getpos = true;
                continue;
            }
            match line {
                "pick()" => self.pick()?,
                "place()" => self.place()?,
                "open()" => self.set_doors(Door::Open),
                "close()" => self.set_doors(Door::Closed),
                _ => return raise(format!("RuntimeError: Unknown code line: {line}")),
            }
        }
        Ok(())
    }
}

fn compare_states(a: &States, b: &States) -> Vec<String> {
    let mut order: Vec<(&String, usize)> = a.index.iter().map(|(k, &i)| (k, i)).collect();
    order.sort();
    let name = |s: &States, i: Option<usize>| {
        i.and_then(|i| s.names.get(i))
            .map_or("None".to_string(), Clone::clone)
    };
    let door = |d: Option<Door>| match d {
        None => "None",
        Some(Door::Open) => "open",
        Some(Door::Closed) => "closed",
    };
    let py_bool = |b: bool| if b { "True" } else { "False" };
    let mut diffs = Vec::new();
    for (obj, ia) in order {
        let (Some(ra), Some(pb)) = (
            a.objs.get(ia),
            b.index.get(obj).and_then(|&ib| b.objs.get(ib)),
        ) else {
            continue;
        };
        let fields = [
            (
                "position",
                format!("[{}, {}]", ra.position[0], ra.position[1]),
                format!("[{}, {}]", pb.position[0], pb.position[1]),
            ),
            ("on_top_of", name(a, ra.on_top_of), name(b, pb.on_top_of)),
            ("top_object", name(a, ra.top_object), name(b, pb.top_object)),
            (
                "held",
                py_bool(ra.held).to_string(),
                py_bool(pb.held).to_string(),
            ),
            (
                "open_state",
                door(ra.open_state).to_string(),
                door(pb.open_state).to_string(),
            ),
        ];
        // Both executors hold the same names at the same indices.
        let same = [
            ra.position == pb.position,
            ra.on_top_of == pb.on_top_of,
            ra.top_object == pb.top_object,
            ra.held == pb.held,
            ra.open_state == pb.open_state,
        ];
        for ((field, r, p), same) in fields.into_iter().zip(same) {
            if !same {
                diffs.push(format!("{obj}.{field}: ref={r} pred={p}"));
            }
        }
    }
    diffs
}

// ---------------------------------------------------------------------------
// _parse_getpos: `ast.parse(expr, mode="eval")` for the forms that can give a call
// of `getpos` with one or two str constants.
//
// Only one shape is accepted by evaluate.py: `(`* getpos `)`* `(` args `)` `)`*,
// the parentheses balanced, with one or two positional arguments, each `(`* a run of
// adjacent str literals `)`*, then keyword arguments (ignored). Any other positional
// argument, or any other shape, makes Python raise — a SyntaxError or the
// evaluator's RuntimeError — so deciding "raise" needs no full Python parser. Only
// keyword values can be arbitrary valid expressions that Python ignores; the simple
// ones are recognised, the rest are Unreproduced.

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    LParen,
    RParen,
    Comma,
    Eq,
    Star,
    DoubleStar,
    Minus,
    Ellipsis,
    Name(String),
    /// An identifier with non-ASCII characters (NFKC may change it).
    WideName(String),
    Str(StrTok),
    Number(String),
    Other(char),
    End,
}

#[derive(Debug, Clone, PartialEq)]
struct StrTok {
    bytes: bool,
    fstring: bool,
    /// The value of a str literal; `Err` when it needs a table (`\N{…}`) or holds a
    /// surrogate.
    value: Result<String, String>,
}

const PY_KEYWORDS: &[&str] = &[
    "False", "None", "True", "and", "as", "assert", "async", "await", "break", "class", "continue",
    "def", "del", "elif", "else", "except", "finally", "for", "from", "global", "if", "import",
    "in", "is", "lambda", "nonlocal", "not", "or", "pass", "raise", "return", "try", "while",
    "with", "yield",
];

struct Lexer<'a> {
    chars: Vec<char>,
    i: usize,
    expr: &'a str,
}

impl Lexer<'_> {
    fn syntax<T>(&self, what: &str) -> R<T> {
        raise(format!("SyntaxError: {what}: {}", self.expr))
    }

    fn peek_at(&self, k: usize) -> Option<char> {
        self.chars.get(self.i + k).copied()
    }

    /// The next token, as Python's tokenizer reads the argument text: one
    /// branch per kind of token (long, as a lexer's table is).
    fn next(&mut self) -> R<Tok> {
        while matches!(self.peek_at(0), Some(' ' | '\t' | '\u{c}')) {
            self.i += 1;
        }
        let Some(c) = self.peek_at(0) else {
            return Ok(Tok::End);
        };
        if c == '#' {
            self.i = self.chars.len();
            return Ok(Tok::End);
        }
        let simple = match c {
            '(' => Some(Tok::LParen),
            ')' => Some(Tok::RParen),
            ',' => Some(Tok::Comma),
            '-' => Some(Tok::Minus),
            _ => None,
        };
        if let Some(t) = simple {
            self.i += 1;
            return Ok(t);
        }
        if c == '=' {
            if self.peek_at(1) == Some('=') {
                self.i += 2;
                return Ok(Tok::Other('='));
            }
            self.i += 1;
            return Ok(Tok::Eq);
        }
        if c == '*' {
            if self.peek_at(1) == Some('*') {
                self.i += 2;
                return Ok(if self.peek_at(0) == Some('=') {
                    Tok::Other('*')
                } else {
                    Tok::DoubleStar
                });
            }
            self.i += 1;
            return Ok(Tok::Star);
        }
        if c == '.' && self.peek_at(1) == Some('.') && self.peek_at(2) == Some('.') {
            self.i += 3;
            return Ok(Tok::Ellipsis);
        }
        if c.is_ascii_digit() || (c == '.' && self.peek_at(1).is_some_and(|d| d.is_ascii_digit())) {
            let start = self.i;
            while self
                .peek_at(0)
                .is_some_and(|d| d.is_ascii_alphanumeric() || d == '_' || d == '.')
            {
                self.i += 1;
            }
            return Ok(Tok::Number(
                self.chars
                    .get(start..self.i)
                    .unwrap_or_default()
                    .iter()
                    .collect(),
            ));
        }
        if c == '\'' || c == '"' {
            return self.string("");
        }
        if c.is_ascii_alphabetic() || c == '_' || !c.is_ascii() {
            let start = self.i;
            while self
                .peek_at(0)
                .is_some_and(|d| d.is_ascii_alphanumeric() || d == '_' || !d.is_ascii())
            {
                self.i += 1;
            }
            let word: String = self
                .chars
                .get(start..self.i)
                .unwrap_or_default()
                .iter()
                .collect();
            if !word.is_ascii() {
                return Ok(Tok::WideName(word));
            }
            if matches!(self.peek_at(0), Some('\'' | '"')) {
                let lower = word.to_ascii_lowercase();
                if matches!(
                    lower.as_str(),
                    "r" | "u" | "f" | "b" | "fr" | "rf" | "br" | "rb"
                ) {
                    return self.string(&lower);
                }
            }
            return Ok(Tok::Name(word));
        }
        if c == '\\' {
            return self.syntax("unexpected character after line continuation character");
        }
        self.i += 1;
        Ok(Tok::Other(c))
    }

    /// A string literal after its prefix (lower-cased).
    fn string(&mut self, prefix: &str) -> R<Tok> {
        let raw = prefix.contains('r');
        let bytes = prefix.contains('b');
        let fstring = prefix.contains('f');
        let Some(q) = self.peek_at(0) else {
            return self.syntax("unterminated string literal");
        };
        let triple = self.peek_at(1) == Some(q) && self.peek_at(2) == Some(q);
        self.i += if triple { 3 } else { 1 };
        let mut body: Vec<char> = Vec::new();
        loop {
            let Some(c) = self.peek_at(0) else {
                return self.syntax("unterminated string literal");
            };
            if c == '\\' {
                let Some(n) = self.peek_at(1) else {
                    return self.syntax("unterminated string literal");
                };
                body.push(c);
                body.push(n);
                self.i += 2;
                continue;
            }
            if c == q && (!triple || (self.peek_at(1) == Some(q) && self.peek_at(2) == Some(q))) {
                self.i += if triple { 3 } else { 1 };
                break;
            }
            body.push(c);
            self.i += 1;
        }
        if bytes && body.iter().any(|c| !c.is_ascii()) {
            return self.syntax("bytes can only contain ASCII literal characters");
        }
        let value = if raw || bytes || fstring {
            Ok(body.iter().collect())
        } else {
            unescape(&body)?
        };
        Ok(Tok::Str(StrTok {
            bytes,
            fstring,
            value,
        }))
    }
}

/// The escapes of a non-raw str literal, one arm per escape Python knows
/// (a long table). `Err(Raise)` for a bad escape (a
/// SyntaxError), `Ok(Err(why))` when the value cannot be reproduced.
fn unescape(body: &[char]) -> R<Result<String, String>> {
    let mut out = String::new();
    let mut i = 0;
    let hex = |from: usize, n: usize| -> Option<u32> {
        let s: String = body.get(from..from + n)?.iter().collect();
        if s.chars().all(|c| c.is_ascii_hexdigit()) && s.len() == n {
            u32::from_str_radix(&s, 16).ok()
        } else {
            None
        }
    };
    while let Some(&c) = body.get(i) {
        if c != '\\' {
            out.push(c);
            i += 1;
            continue;
        }
        let Some(&n) = body.get(i + 1) else {
            return raise("SyntaxError: unterminated string literal");
        };
        i += 2;
        let simple = match n {
            '\\' => Some('\\'),
            '\'' => Some('\''),
            '"' => Some('"'),
            'a' => Some('\u{7}'),
            'b' => Some('\u{8}'),
            'f' => Some('\u{c}'),
            'n' => Some('\n'),
            'r' => Some('\r'),
            't' => Some('\t'),
            'v' => Some('\u{b}'),
            _ => None,
        };
        if let Some(s) = simple {
            out.push(s);
            continue;
        }
        let cp = match n {
            '0'..='7' => {
                let mut v = n.to_digit(8).unwrap_or(0);
                let mut k = 0;
                while k < 2 {
                    match body.get(i).and_then(|d| d.to_digit(8)) {
                        Some(d) => {
                            v = v * 8 + d;
                            i += 1;
                            k += 1;
                        }
                        None => break,
                    }
                }
                v
            }
            'x' | 'u' | 'U' => {
                let len = match n {
                    'x' => 2,
                    'u' => 4,
                    _ => 8,
                };
                let Some(v) = hex(i, len) else {
                    return raise(format!(
                        "SyntaxError: (unicode error) truncated \\{n} escape"
                    ));
                };
                i += len;
                if v > 0x10ffff {
                    return raise("SyntaxError: (unicode error) illegal Unicode character");
                }
                v
            }
            'N' => return Ok(Err("a \\N{…} escape needs Python's character names".into())),
            other => {
                // An unknown escape keeps its backslash (a warning, not an error).
                out.push('\\');
                out.push(other);
                continue;
            }
        };
        match char::from_u32(cp) {
            Some(ch) => out.push(ch),
            None => return Ok(Err(format!("the escape gives the surrogate U+{cp:04X}"))),
        }
    }
    Ok(Ok(out))
}

struct GetposParser<'a> {
    lex: Lexer<'a>,
    tok: Tok,
}

impl GetposParser<'_> {
    fn bump(&mut self) -> R<Tok> {
        let next = self.lex.next()?;
        Ok(std::mem::replace(&mut self.tok, next))
    }

    fn invalid<T>(&self) -> R<T> {
        raise(format!(
            "RuntimeError or SyntaxError: not a getpos call of string literals: {}",
            self.lex.expr
        ))
    }

    /// A run of adjacent string literals as a positional argument: its str value, or
    /// the evaluator raises.
    fn positional(&mut self) -> R<Result<String, String>> {
        let mut opens = 0;
        while self.tok == Tok::LParen {
            self.bump()?;
            opens += 1;
        }
        let mut value = String::new();
        let mut unknown: Option<String> = None;
        let mut any = false;
        while let Tok::Str(s) = &self.tok {
            if s.bytes || s.fstring {
                return self.invalid();
            }
            match &s.value {
                Ok(v) => value.push_str(v),
                Err(why) => unknown = Some(why.clone()),
            }
            any = true;
            self.bump()?;
        }
        if !any {
            return self.invalid();
        }
        for _ in 0..opens {
            if self.tok != Tok::RParen {
                return self.invalid();
            }
            self.bump()?;
        }
        Ok(match unknown {
            Some(why) => Err(why),
            None => Ok(value),
        })
    }

    /// A keyword value (or `**` operand): a simple atom, else Unreproduced.
    fn ignored_value(&mut self) -> R<()> {
        let undecided = |what: &str| -> R<()> {
            unrepro(format!(
                "a getpos keyword argument's value is {what}, which this reimplementation does not parse"
            ))
        };
        if matches!(self.tok, Tok::Minus) {
            self.bump()?;
        }
        match &self.tok {
            Tok::Name(n) => {
                if PY_KEYWORDS.contains(&n.as_str())
                    && !matches!(n.as_str(), "True" | "False" | "None")
                {
                    return undecided("a keyword expression");
                }
                self.bump()?;
            }
            Tok::Ellipsis => {
                self.bump()?;
            }
            Tok::Number(n) => {
                let simple = n.chars().all(|c| c.is_ascii_digit())
                    && (n == "0" || !n.starts_with('0'))
                    || n.split_once('.').is_some_and(|(a, b)| {
                        !a.is_empty()
                            && a.chars().all(|c| c.is_ascii_digit())
                            && b.chars().all(|c| c.is_ascii_digit())
                    });
                if !simple {
                    return undecided("a number of an unusual form");
                }
                self.bump()?;
            }
            Tok::Str(_) => {
                let mut kinds = (false, false);
                while let Tok::Str(s) = &self.tok {
                    if s.fstring {
                        return undecided("an f-string");
                    }
                    if s.value.is_err()
                        || (s.bytes && s.value.as_ref().is_ok_and(|v| v.contains('\\')))
                    {
                        return undecided("a string with escapes it does not decode");
                    }
                    if s.bytes {
                        kinds.0 = true;
                    } else {
                        kinds.1 = true;
                    }
                    self.bump()?;
                }
                if kinds.0 && kinds.1 {
                    return raise(format!(
                        "SyntaxError: cannot mix bytes and nonbytes literals: {}",
                        self.lex.expr
                    ));
                }
            }
            _ => return undecided("an expression"),
        }
        if !matches!(self.tok, Tok::Comma | Tok::RParen) {
            return undecided("an expression");
        }
        Ok(())
    }

    /// `getpos(...)` with the parentheses Python allows round the call and
    /// its name; the target it names, or where Python would fail.
    fn parse(&mut self) -> R<Target> {
        let mut outer = 0;
        while self.tok == Tok::LParen {
            self.bump()?;
            outer += 1;
        }
        let mut wide_name: Option<String> = None;
        match self.bump()? {
            Tok::Name(n) if n == "getpos" => {}
            Tok::WideName(n) => wide_name = Some(n),
            _ => return self.invalid(),
        }
        // Parentheses closed round the name itself: `(getpos)('a')`.
        while self.tok == Tok::RParen && outer > 0 {
            self.bump()?;
            outer -= 1;
        }
        if self.bump()? != Tok::LParen {
            return self.invalid();
        }
        let args = self.arguments()?;
        for _ in 0..outer {
            if self.bump()? != Tok::RParen {
                return self.invalid();
            }
        }
        if self.tok != Tok::End {
            return self.invalid();
        }
        if args.is_empty() || args.len() > 2 {
            return self.invalid();
        }
        if let Some(n) = wide_name {
            return unrepro(format!(
                "the call's name `{n}` has non-ASCII characters (NFKC may make it `getpos`)"
            ));
        }
        let mut values = Vec::new();
        for a in args {
            match a {
                Ok(v) => values.push(v),
                Err(why) => return unrepro(format!("a getpos argument: {why}")),
            }
        }
        let mut it = values.into_iter();
        let first = it.next().unwrap_or_default();
        Ok((first, it.next()))
    }

    /// The call's arguments after its `(`, through its `)`: the positional
    /// ones read (each a value or why it cannot be reproduced), keyword and
    /// `**` arguments checked and skipped.
    fn arguments(&mut self) -> R<Vec<Result<String, String>>> {
        let mut args: Vec<Result<String, String>> = Vec::new();
        let mut keywords = false;
        loop {
            if self.tok == Tok::RParen {
                self.bump()?;
                break;
            }
            match self.tok.clone() {
                Tok::Star => return self.invalid(),
                Tok::DoubleStar => {
                    if args.is_empty() || args.len() > 2 {
                        return self.invalid();
                    }
                    self.bump()?;
                    self.ignored_value()?;
                    keywords = true;
                }
                Tok::Name(n) | Tok::WideName(n) => {
                    self.keyword(&n, args.len())?;
                    keywords = true;
                }
                _ => {
                    if keywords {
                        return self.invalid();
                    }
                    args.push(self.positional()?);
                    if args.len() > 2 {
                        return self.invalid();
                    }
                }
            }
            match self.bump()? {
                Tok::Comma => {}
                Tok::RParen => break,
                _ => return self.invalid(),
            }
        }
        Ok(args)
    }

    /// `name=value` after `positional` positional arguments (a name that is
    /// not followed by `=` is a positional that is no literal): checked as
    /// Python checks it, its value skipped.
    fn keyword(&mut self, n: &str, positional: usize) -> R<()> {
        self.bump()?;
        if self.tok != Tok::Eq {
            return self.invalid();
        }
        if positional == 0 || positional > 2 {
            return self.invalid();
        }
        if !n.is_ascii() {
            return unrepro(format!(
                "a getpos keyword argument is named `{n}` (non-ASCII identifiers need NFKC)"
            ));
        }
        if PY_KEYWORDS.contains(&n) {
            return raise(format!(
                "SyntaxError: `{n}` cannot be a keyword argument: {}",
                self.lex.expr
            ));
        }
        self.bump()?;
        self.ignored_value()
    }
}

fn parse_getpos(expr: &str) -> R<Target> {
    if expr.contains('\0') {
        return raise("SyntaxError: source code string cannot contain null bytes");
    }
    let mut lex = Lexer {
        chars: expr.chars().collect(),
        i: 0,
        expr,
    };
    let tok = lex.next()?;
    GetposParser { lex, tok }.parse()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn task(code: &str, objects: &[(&str, f64, f64)], pre: bool) -> String {
        let list: Vec<String> = objects.iter().map(|o| format!("{:?}", o.0)).collect();
        let pos: Vec<String> = objects
            .iter()
            .map(|(n, x, y)| format!("{n:?}: {{\"x\": {x:?}, \"y\": {y:?}}}"))
            .collect();
        format!(
            "{{\"code\": {code}, \"object_list\": [{}], \"positions\": {{{}}}, \"pre_action_sequences\": {}}}",
            list.join(", "),
            pos.join(", "),
            if pre { "[\"open()\"]" } else { "[]" }
        )
    }

    fn objs() -> Vec<(&'static str, f64, f64)> {
        vec![
            ("a", 0.3, 0.2),
            ("b", 0.5, 0.2),
            ("c", 0.3, 0.4),
            ("drawer", 0.7, 0.7),
        ]
    }

    fn scored(r: &str, p: &str) -> LongvilScore {
        match evaluate_pair(r.as_bytes(), p.as_bytes()) {
            LongvilOutcome::Scored(s) => s,
            other => panic!("{other:?}"),
        }
    }

    fn dropped(r: &str, p: &str) -> String {
        match evaluate_pair(r.as_bytes(), p.as_bytes()) {
            LongvilOutcome::Dropped { reason } => reason,
            other => panic!("{other:?}"),
        }
    }

    fn code(lines: &[&str]) -> String {
        serde_json::to_string(lines).unwrap()
    }

    #[test]
    fn rounding_ties_to_even_on_the_binary_value() {
        assert_eq!(round3(0.0625), 0.062);
        assert_eq!(round3(0.1875), 0.188);
        assert_eq!(round3(0.0005), 0.001);
        assert_eq!(round3(5.0 / 6.0), 0.833);
        assert_eq!(round3(2.0 / 3.0), 0.667);
    }

    #[test]
    fn float_repr_as_python() {
        for (f, s) in [
            (1.0, "1.0"),
            (1e16, "1e+16"),
            (1e15, "1000000000000000.0"),
            (1e-5, "1e-05"),
            (0.0001, "0.0001"),
            (-0.0, "-0.0"),
            (1.2345678901234568e17, "1.2345678901234568e+17"),
            (0.1, "0.1"),
            (1.5e300, "1.5e+300"),
        ] {
            assert_eq!(py_float_repr(f), s);
        }
    }

    #[test]
    fn fenced_code_and_spacing_are_normalised() {
        let lines = normalize_code(Some(&Py::Str(
            "```python\nx = getpos('a' , 'top')\n# c\n\nmoveto(x)\npick()\n```".into(),
        )))
        .unwrap();
        assert_eq!(lines, ["x=getpos('a','top')", "moveto(x)", "pick()"]);
    }

    #[test]
    fn python_line_boundaries() {
        assert_eq!(
            py_splitlines("a\u{1c}b\r\nc\u{85}d\n"),
            ["a", "b", "c", "d"]
        );
        assert_eq!(py_strip("\u{1f} x \u{3000}"), "x");
    }

    #[test]
    fn getpos_forms() {
        let ok = |e: &str| parse_getpos(e).unwrap();
        assert_eq!(ok("getpos('a')"), ("a".into(), None));
        assert_eq!(
            ok("(getpos)(('a'), \"b\",)"),
            ("a".into(), Some("b".into()))
        );
        assert_eq!(
            ok("getpos('a' 'b', u'c', k=1) # x)"),
            ("ab".into(), Some("c".into()))
        );
        assert_eq!(ok("getpos('\\x41\\n', **k)"), ("A\n".into(), None));
        assert_eq!(ok("getpos(r'\\d')"), ("\\d".into(), None));
        for bad in [
            "getpos(b'a')",
            "getpos(f'a')",
            "getpos('a', 'b', 'c')",
            "getpos()",
            "getpos(a)",
            "getpos('a', *b)",
            "getpos('a', k=1, 'b')",
            "getpos('a'",
            "getpos('a').x",
            "getpos(‘a’)",
            "getpos('\\x4')",
            "getpos('a', True=1)",
            "Getpos('a')",
        ] {
            assert!(matches!(parse_getpos(bad), Err(Stop::Raise(_))), "{bad}");
        }
        for odd in [
            "getpos('\\N{BULLET}')",
            "getpos('a', k=[1])",
            "ｇｅｔｐｏｓ('a')",
        ] {
            assert!(
                matches!(parse_getpos(odd), Err(Stop::Unreproduced(_))),
                "{odd}"
            );
        }
    }

    #[test]
    fn typographic_quotes_are_dropped() {
        let r = task(
            &code(&["x = getpos('a')", "moveto(x)", "pick()"]),
            &objs(),
            false,
        );
        let p = task(
            &code(&["x = getpos(‘a’)", "moveto(x)", "pick()"]),
            &objs(),
            false,
        );
        assert!(dropped(&r, &p).contains("prediction"));
    }

    #[test]
    fn getpos_sets_the_target_without_moveto() {
        let r = task(
            &code(&[
                "x = getpos('a')",
                "moveto(x)",
                "pick()",
                "y = getpos('b', 'top')",
                "moveto(y)",
                "place()",
            ]),
            &objs(),
            false,
        );
        let p = task(
            &code(&[
                "x = getpos('a')",
                "pick()",
                "y = getpos('b', 'top')",
                "place()",
            ]),
            &objs(),
            false,
        );
        let s = scored(&r, &p);
        assert!(s.fsa && !s.ema);
        assert_eq!(s.sms, 0.167);
        assert!(s.pred_quirks.iter().any(|q| q.contains("no moveto")));
    }

    #[test]
    fn auto_stack_and_stale_top_object() {
        // a to the right of... c sits one cell in front of a; placing b in front of a
        // lands on c's cell and stacks b on c.
        // `m` placed in front of `a` lands on `c`'s cell; "c" < "m", so it stacks.
        let world = [("a", 0.3, 0.2), ("m", 0.5, 0.2), ("c", 0.3, 0.35)];
        let r = task(
            &code(&[
                "x = getpos('a', 'front')",
                "y = getpos('m')",
                "moveto(y)",
                "pick()",
                "moveto(x)",
                "place()",
            ]),
            &world,
            false,
        );
        let s = scored(&r, &r);
        assert!(s.fsa && s.pred_quirks.iter().any(|q| q.contains("auto-stacked")));
        // Pick c with m on top: m keeps its on_top_of and c keeps its top_object.
        let p = task(
            &code(&[
                "x = getpos('a', 'front')",
                "y = getpos('m')",
                "moveto(y)",
                "pick()",
                "moveto(x)",
                "place()",
                "z = getpos('c')",
                "moveto(z)",
                "pick()",
            ]),
            &world,
            false,
        );
        let s = scored(&r, &p);
        assert!(!s.fsa);
        assert!(
            s.diffs.contains(&"c.held: ref=False pred=True".to_string()),
            "{:?}",
            s.diffs
        );
        assert!(
            !s.diffs.iter().any(|d| d.starts_with("c.top_object")),
            "{:?}",
            s.diffs
        );
    }

    #[test]
    fn a_stacking_cycle_does_not_terminate() {
        // `a` placed on top of itself, then a placement onto its cell.
        let p = task(
            &code(&[
                "x = getpos('a', 'top')",
                "moveto(x)",
                "pick()",
                "place()",
                "z = getpos('b')",
                "moveto(z)",
                "pick()",
                "u = getpos('a')",
                "moveto(u)",
                "place()",
            ]),
            &objs(),
            false,
        );
        let reason = dropped(&task("[]", &objs(), false), &p);
        assert!(reason.contains("does not terminate"), "{reason}");
    }

    #[test]
    fn place_with_an_empty_hand_and_unknown_objects_are_dropped() {
        let r = task("[]", &objs(), false);
        assert!(dropped(
            &r,
            &task(
                &code(&["x = getpos('a')", "moveto(x)", "place()"]),
                &objs(),
                false
            )
        )
        .contains("No object"));
        assert!(dropped(
            &r,
            &task(
                &code(&["x = getpos('zz')", "moveto(x)", "pick()"]),
                &objs(),
                false
            )
        )
        .contains("zz"));
        assert!(dropped(
            &r,
            &task(
                &code(&[
                    "x = getpos('a')",
                    "moveto(x)",
                    "pick()",
                    "y = getpos('drawer', 'into')",
                    "moveto(y)",
                    "place()"
                ]),
                &objs(),
                false
            )
        )
        .contains("closed drawer"));
        let open = task("[]", &objs(), true);
        let s = scored(
            &open,
            &task(
                &code(&[
                    "x = getpos('a')",
                    "moveto(x)",
                    "pick()",
                    "y = getpos('drawer', 'into')",
                    "moveto(y)",
                    "place()",
                ]),
                &objs(),
                true,
            ),
        );
        assert!(!s.fsa);
    }

    #[test]
    fn json_as_python_reads_it() {
        let r = "{\"code\": [], \"object_list\": [\"a\"], \"positions\": {\"a\": {\"x\": NaN, \"y\": 1}}}";
        assert!(dropped(r, "{}").contains("NaN"));
        let r = "{\"code\": 1, \"object_list\": []}";
        assert!(dropped(r, "{}").contains("not iterable"));
        let r = "{\"code\": 0, \"object_list\": [], \"object_list\": \"ab\", \"positions\": {\"a\": {\"x\": 0.05, \"y\": -0.15}, \"b\": {\"x\": true, \"y\": 1e0}}}";
        let s = scored(r, "{\"code\": null}");
        assert!(s.fsa && s.ema && s.sms == 0.0);
        assert!(dropped("\u{feff}{}", "{}").contains("BOM"));
        assert!(dropped("[]", "{}").contains("AttributeError"));
        assert!(dropped("{}", "{}").contains("object_list"));
    }

    #[test]
    fn nested_code_items_print_as_python() {
        let v = Py::List(vec![
            Py::Str("a'b".into()),
            Py::Dict(vec![("k".into(), Py::None)]),
            Py::Bool(true),
            Py::Float(1e16),
        ]);
        assert_eq!(py_str(&v).unwrap(), "[\"a'b\", {'k': None}, True, 1e+16]");
    }
}
