//! Object names as models write them, resolved against the task's
//! objects: exact, normalised (case, spaces, punctuation), by parts, or a
//! name inside the written one; each non-exact match reported once.

use super::*;

/// How a name was matched (the rules of the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Rule {
    Exact,
    Letters,
    PartOfName,
    NameInside,
}

pub(super) enum Resolved {
    Found(usize, Rule),
    /// Some of the candidates, how many there are, the rule.
    Ambiguous(Vec<usize>, usize, Rule),
    Unknown,
}

/// One object name of the table, with its lookup forms.
pub(super) struct Obj {
    pub(super) name: String,
}

/// The object names, indexed for the four rules.
#[derive(Default)]
pub(super) struct Objects {
    pub(super) list: Vec<Obj>,
    pub(super) by_key: HashMap<String, usize>,
    pub(super) by_norm: HashMap<String, Vec<usize>>,
    /// Word-aligned proper prefixes and suffixes of the normalised names.
    pub(super) by_part: HashMap<String, Vec<usize>>,
}

/// Lowercase letters and digits of `s`, and the offsets (in that form)
/// where its words start; words are separated by anything that is not a
/// letter or digit.
pub(super) fn normalise(s: &str) -> (String, Vec<usize>) {
    let mut norm = String::new();
    let mut starts = Vec::new();
    let mut in_word = false;
    for c in s.chars() {
        if c.is_alphanumeric() {
            if !in_word {
                starts.push(norm.len());
                in_word = true;
            }
            norm.extend(c.to_lowercase());
        } else {
            in_word = false;
        }
    }
    (norm, starts)
}

/// Names longer than this many characters are not object names: a
/// sentence that runs on ("the blue blue … blue cube") is reported rather
/// than indexed (its prefixes and suffixes would take memory quadratic in
/// its length).
pub(super) const MAX_NAME_CHARS: usize = 200;

/// Word-aligned proper prefixes and suffixes of a normalised name (none for
/// a name longer than [`MAX_NAME_CHARS`], so the parts of one name take
/// bounded memory).
pub(super) fn parts(norm: &str, starts: &[usize]) -> Vec<String> {
    let mut out = Vec::new();
    if norm.len() > 4 * MAX_NAME_CHARS {
        return out;
    }
    for &b in starts.iter().skip(1) {
        if let (Some(p), Some(s)) = (norm.get(..b), norm.get(b..)) {
            out.push(p.to_string());
            out.push(s.to_string());
        }
    }
    out
}

/// Push `i` unless it is already there; ids arrive in increasing order or
/// repeat the last one (constant time).
pub(super) fn push_unique(v: &mut Vec<usize>, i: usize) {
    if v.last().is_none_or(|&l| l < i) {
        v.push(i);
    }
}

impl Objects {
    pub(super) fn add(&mut self, name: &str) -> usize {
        let i = self.list.len();
        let (norm, starts) = normalise(name);
        self.by_key.entry(name_key(name)).or_insert(i);
        for p in parts(&norm, &starts) {
            push_unique(self.by_part.entry(p).or_default(), i);
        }
        push_unique(self.by_norm.entry(norm).or_default(), i);
        self.list.push(Obj {
            name: name.to_string(),
        });
        i
    }

    pub(super) fn name(&self, i: usize) -> &str {
        self.list.get(i).map_or("", |o| o.name.as_str())
    }

    pub(super) fn resolve(&self, written: &str, exact_only: bool) -> Resolved {
        if let Some(&i) = self.by_key.get(&name_key(written)) {
            return Resolved::Found(i, Rule::Exact);
        }
        if exact_only {
            return Resolved::Unknown;
        }
        let (norm, starts) = normalise(written);
        if norm.is_empty() {
            return Resolved::Unknown;
        }
        // Candidates beyond this many are not listed.
        const SHOWN: usize = 8;
        let pick = |ids: &[usize], rule: Rule| match ids {
            [] => None,
            [one] => Some(Resolved::Found(*one, rule)),
            _ => Some(Resolved::Ambiguous(
                ids.iter().copied().take(SHOWN).collect(),
                ids.len(),
                rule,
            )),
        };
        let empty: &[usize] = &[];
        let letters = self.by_norm.get(&norm).map_or(empty, Vec::as_slice);
        if let Some(r) = pick(letters, Rule::Letters) {
            return r;
        }
        let part = self.by_part.get(&norm).map_or(empty, Vec::as_slice);
        if let Some(r) = pick(part, Rule::PartOfName) {
            return r;
        }
        let mut inside = Vec::new();
        for p in parts(&norm, &starts) {
            for &i in self.by_norm.get(&p).into_iter().flatten().take(SHOWN + 1) {
                if !inside.contains(&i) {
                    inside.push(i);
                }
            }
        }
        pick(&inside, Rule::NameInside).unwrap_or(Resolved::Unknown)
    }
}

/// A non-exact resolution, reported once with the places it was used.
pub(super) struct Approx {
    pub(super) written: String,
    pub(super) object: usize,
    pub(super) rule: Rule,
    pub(super) spans: Vec<Span>,
    pub(super) count: usize,
}
