//! Plan sentences in English (`A hand picks up X and then places it in
//! front of Y.`): tokens, clauses, verbs, relation phrases, and the
//! `Reader` that turns a sentence into plan steps.

use super::*;

// ====================================================================== code steps

// ====================================================================== sentences

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum TokKind {
    Word,
    /// `,`
    Comma,
    /// `.`, `;`, `!`, `?`, `:`
    Stop,
    /// `( … )`, the whole group.
    Paren,
    /// `[ … ]` or `{ … }`, the whole group.
    Bracket,
}

#[derive(Debug, Clone)]
pub(super) struct Tok {
    pub(super) kind: TokKind,
    pub(super) range: Range<usize>,
    /// Lowercase text of a word.
    pub(super) lower: String,
}

pub(super) fn is_quote(c: char) -> bool {
    matches!(
        c,
        '\'' | '"' | '`' | '\u{2018}' | '\u{2019}' | '\u{201c}' | '\u{201d}'
    )
}

/// Tokens of `s` in `range` (offsets stay those of `s`): one arm per kind
/// of character that starts a token (or is skipped).
pub(super) fn tokenize(s: &str, range: Range<usize>) -> Vec<Tok> {
    let text = s.get(range.clone()).unwrap_or("");
    let base = range.start;
    let mut toks = Vec::new();
    let chars: Vec<(usize, char)> = text.char_indices().collect();
    let mut k = 0;
    while let Some(&(i, c)) = chars.get(k) {
        let at = base + i;
        let simple = |kind| Tok {
            kind,
            range: at..at + c.len_utf8(),
            lower: String::new(),
        };
        match c {
            _ if c.is_whitespace() || noise::is_invisible(c) => k += 1,
            ',' => {
                toks.push(simple(TokKind::Comma));
                k += 1;
            }
            '.' | ';' | '!' | '?' | ':' => {
                toks.push(simple(TokKind::Stop));
                k += 1;
            }
            '(' | '[' | '{' => {
                let (end, j) = group_end(text, &chars, k, c);
                toks.push(Tok {
                    kind: if c == '(' {
                        TokKind::Paren
                    } else {
                        TokKind::Bracket
                    },
                    range: at..base + end,
                    lower: String::new(),
                });
                k = j + 1;
            }
            ')' | ']' | '}' => k += 1,
            _ if is_quote(c) => k += 1,
            _ => {
                let (word, j) = word_tok(text, &chars, base, k);
                toks.extend(word);
                k = j.max(k + 1);
            }
        }
    }
    toks
}

/// The group that `open` at `chars[k]` opens: the byte offset in `text`
/// after its matching close (the text's end when unclosed), and the index
/// of that close in `chars`.
fn group_end(text: &str, chars: &[(usize, char)], k: usize, open: char) -> (usize, usize) {
    let close = match open {
        '(' => ')',
        '[' => ']',
        _ => '}',
    };
    let mut depth = 0usize;
    let mut end = text.len();
    let mut j = k;
    while let Some(&(p, d)) = chars.get(j) {
        if d == open {
            depth += 1;
        } else if d == close {
            depth = depth.saturating_sub(1);
            if depth == 0 {
                end = p + d.len_utf8();
                break;
            }
        }
        j += 1;
    }
    (end, j)
}

/// The word starting at `chars[start]` (quotes at its edges left out; none
/// when it is all quotes), and the index of the character that stops it.
fn word_tok(
    text: &str,
    chars: &[(usize, char)],
    base: usize,
    start: usize,
) -> (Option<Tok>, usize) {
    let mut j = start;
    while let Some(&(_, d)) = chars.get(j) {
        let is_point = d == '.'
            && j > start
            && chars.get(j - 1).is_some_and(|p| p.1.is_ascii_digit())
            && chars.get(j + 1).is_some_and(|n| n.1.is_ascii_digit());
        let stops = d.is_whitespace()
            || noise::is_invisible(d)
            || matches!(
                d,
                ',' | ';' | '!' | '?' | ':' | '(' | ')' | '[' | ']' | '{' | '}'
            )
            || (d == '.' && !is_point)
            || matches!(d, '"' | '`' | '\u{201c}' | '\u{201d}');
        if stops {
            break;
        }
        j += 1;
    }
    // Quotes at the edges of a word are not part of it.
    let mut a = start;
    let mut b = j;
    while a < b && chars.get(b - 1).is_some_and(|p| is_quote(p.1)) {
        b -= 1;
    }
    while a < b && chars.get(a).is_some_and(|p| is_quote(p.1)) {
        a += 1;
    }
    if a >= b {
        return (None, j);
    }
    let from = chars.get(a).map_or(0, |p| p.0);
    let to = chars.get(b).map_or(text.len(), |p| p.0);
    let word = text.get(from..to).unwrap_or("");
    let tok = Tok {
        kind: TokKind::Word,
        range: base + from..base + to,
        lower: word.to_lowercase(),
    };
    (Some(tok), j)
}

/// One clause of a sentence; ranges are byte ranges of the decoded string.
#[derive(Debug)]
pub(super) enum Clause {
    Pick {
        verb: Range<usize>,
        object: Range<usize>,
        span: Range<usize>,
    },
    Place {
        verb: Range<usize>,
        /// `it` (or `them`, `this`, …) when written.
        it: Option<Range<usize>>,
        /// An object named explicitly (`places the cube on …`).
        object: Option<Range<usize>>,
        relation: (&'static str, Range<usize>),
        reference: Range<usize>,
        span: Range<usize>,
    },
    /// `open` or `close`.
    Toggle {
        action: &'static str,
        verb: Range<usize>,
        object: Range<usize>,
        span: Range<usize>,
    },
    Frames {
        numbers: Vec<(u32, Range<usize>)>,
        span: Range<usize>,
    },
    Remark {
        span: Range<usize>,
    },
}

#[derive(Debug)]
pub(super) struct SentenceError {
    /// Where the problem is.
    pub(super) at: Range<usize>,
    /// What went wrong.
    pub(super) problem: Unreadable,
}

#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Verb {
    Pick,
    Place,
    Open,
    Close,
}

pub(super) const ARTICLES: &[&str] = &["the", "a", "an"];
pub(super) const SUBJECT_MODIFIERS: &[&str] = &[
    "left",
    "right",
    "robot",
    "robotic",
    "robot's",
    "human",
    "human's",
    "person's",
    "person’s",
    "user's",
    "single",
    "gloved",
];
pub(super) const SUBJECT_NOUNS: &[&str] = &[
    "hand", "hands", "arm", "person", "human", "robot", "gripper", "user", "man", "woman",
    "someone", "they", "he", "she", "we", "i", "operator",
];
/// Words that may stand between clauses or before a verb.
pub(super) const CONNECTIVES: &[&str] = &[
    "and",
    "then",
    "next",
    "finally",
    "afterwards",
    "afterward",
    "subsequently",
    "also",
    "first",
    "firstly",
    "lastly",
    "carefully",
    "gently",
    "slowly",
    "quickly",
    "is",
    "was",
    "proceeds",
    "to",
    "now",
];

pub(super) fn verb(word: &str) -> Option<Verb> {
    const PICK: &[&str] = &[
        "pick", "picks", "picked", "picking", "grasp", "grasps", "grasped", "grasping", "grab",
        "grabs", "grabbed", "grabbing", "take", "takes", "took", "taking", "lift", "lifts",
        "lifted", "lifting",
    ];
    const PLACE: &[&str] = &[
        "place", "places", "placed", "placing", "put", "puts", "putting", "move", "moves", "moved",
        "moving", "set", "sets", "setting", "drop", "drops", "dropped", "dropping", "stack",
        "stacks", "stacked", "stacking", "lay", "lays", "laid", "laying",
    ];
    const OPEN: &[&str] = &["open", "opens", "opened", "opening"];
    const CLOSE: &[&str] = &[
        "close", "closes", "closed", "closing", "shut", "shuts", "shutting",
    ];
    if PICK.contains(&word) {
        Some(Verb::Pick)
    } else if PLACE.contains(&word) {
        Some(Verb::Place)
    } else if OPEN.contains(&word) {
        Some(Verb::Open)
    } else if CLOSE.contains(&word) {
        Some(Verb::Close)
    } else {
        None
    }
}

/// Relation phrases (lowercase words) and the relation each names, longest
/// first.
pub(super) fn relation_phrases() -> &'static [(Vec<String>, &'static str)] {
    static TABLE: OnceLock<Vec<(Vec<String>, &'static str)>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t: Vec<(Vec<String>, &'static str)> = Vec::new();
        let mut add = |p: &str, r: &'static str| {
            t.push((p.split(' ').map(str::to_string).collect(), r));
        };
        for p in [
            "in front of",
            "in the front of",
            "to the front of",
            "at the front of",
            "front of",
        ] {
            add(p, "front");
        }
        for p in [
            "behind",
            "in back of",
            "to the back of",
            "at the back of",
            "in the back of",
        ] {
            add(p, "behind");
        }
        for (side, rel) in [("left", "left"), ("right", "right")] {
            for form in [
                "to the {} of",
                "to the {} side of",
                "to the {}-hand side of",
                "to the {} hand side of",
                "to {} of",
                "on the {} of",
                "on the {} side of",
                "on {} of",
                "at the {} of",
                "at the {} side of",
                "the {} of",
                "the {} side of",
                "{} of",
                "{} side of",
            ] {
                add(&form.replace("{}", side), rel);
            }
        }
        for p in [
            "on top of",
            "on the top of",
            "at the top of",
            "on top",
            "onto",
            "on to",
            "atop",
            "upon",
            "on",
        ] {
            add(p, "top");
        }
        for p in ["into", "inside of", "inside", "in", "within"] {
            add(p, "into");
        }
        t.sort_by_key(|(words, _)| std::cmp::Reverse(words.len()));
        t
    })
}

/// A recursive-descent-free reader of one plan entry.
pub(super) struct Reader<'a> {
    pub(super) text: &'a str,
    pub(super) toks: &'a [Tok],
    pub(super) pos: usize,
}

impl<'a> Reader<'a> {
    pub(super) fn new(text: &'a str, toks: &'a [Tok]) -> Reader<'a> {
        Reader { text, toks, pos: 0 }
    }

    pub(super) fn word(&self, i: usize) -> Option<&str> {
        self.toks
            .get(i)
            .filter(|t| t.kind == TokKind::Word)
            .map(|t| t.lower.as_str())
    }

    pub(super) fn is(&self, i: usize, set: &[&str]) -> bool {
        self.word(i).is_some_and(|w| set.contains(&w))
    }

    pub(super) fn range(&self, i: usize) -> Range<usize> {
        self.toks
            .get(i)
            .map_or(self.end_point(), |t| t.range.clone())
    }

    /// The empty range at the end of the text (trailing spaces excluded).
    pub(super) fn end_point(&self) -> Range<usize> {
        let e = self.text.trim_end().len();
        e..e
    }

    pub(super) fn span_of(&self, a: usize, b: usize) -> Range<usize> {
        match (
            self.toks.get(a),
            b.checked_sub(1).and_then(|l| self.toks.get(l)),
        ) {
            (Some(x), Some(y)) if b > a => x.range.start..y.range.end,
            _ => self.range(a),
        }
    }

    /// The word at `i`, its first 30 characters; `None` at the end.
    pub(super) fn found(&self, i: usize) -> Option<String> {
        let t = self.toks.get(i)?;
        let w = self.text.get(t.range.clone()).unwrap_or("");
        Some(w.chars().take(30).collect())
    }

    /// The subject at `i` (`a hand`, `the robot arm`); the index after it.
    pub(super) fn subject(&self, i: usize) -> Option<usize> {
        let mut j = i;
        if self.is(j, ARTICLES) {
            j += 1;
        }
        while self.is(j, SUBJECT_MODIFIERS) {
            j += 1;
        }
        // "robot arm", "human hand": a noun after a noun-like modifier.
        if self.is(j, SUBJECT_NOUNS) {
            j += 1;
            if self.is(j, SUBJECT_NOUNS) && !self.is(j - 1, &["they", "he", "she", "we", "i"]) {
                j += 1;
            }
            return Some(j);
        }
        None
    }

    /// The index of the verb of a clause starting at `i`, if there is one.
    pub(super) fn clause_verb(&self, i: usize) -> Option<usize> {
        let mut j = self.subject(i).unwrap_or(i);
        while self.is(j, CONNECTIVES) {
            j += 1;
        }
        self.word(j).and_then(verb).map(|_| j)
    }

    /// Where the words from `from` stop: at punctuation, or at a connective
    /// that starts a new clause (or ends the entry).
    pub(super) fn name_end(&self, from: usize) -> usize {
        let mut i = from;
        while let Some(t) = self.toks.get(i) {
            if t.kind != TokKind::Word {
                return i;
            }
            if CONNECTIVES.contains(&t.lower.as_str()) {
                // The whole run of connectives decides at once (so a long
                // run costs linear time).
                let mut j = i;
                while self.is(j, CONNECTIVES) {
                    j += 1;
                }
                if self.word(j).is_none() || self.clause_verb(j).is_some() {
                    return i;
                }
                i = j;
                continue;
            }
            i += 1;
        }
        i
    }

    pub(super) fn relation_at(&self, i: usize, end: usize) -> Option<(&'static str, usize)> {
        let first = self.word(i)?;
        relation_phrases().iter().find_map(|(words, rel)| {
            (words.first().map(String::as_str) == Some(first)
                && i + words.len() <= end
                && words
                    .iter()
                    .enumerate()
                    .all(|(k, w)| self.word(i + k) == Some(w.as_str())))
            .then_some((*rel, words.len()))
        })
    }

    /// Drop leading articles from the words `a..b`.
    pub(super) fn drop_articles(&self, mut a: usize, b: usize) -> usize {
        while a + 1 < b && self.is(a, ARTICLES) {
            a += 1;
        }
        a
    }

    pub(super) fn entry(mut self) -> Result<Vec<Clause>, SentenceError> {
        let mut out = Vec::new();
        self.skip_numbering();
        loop {
            // Separators, connectives, and parenthesised remarks.
            loop {
                match self.toks.get(self.pos) {
                    Some(t) if matches!(t.kind, TokKind::Comma | TokKind::Stop) => self.pos += 1,
                    Some(t) if matches!(t.kind, TokKind::Paren | TokKind::Bracket) => {
                        out.push(self.group(t));
                        self.pos += 1;
                    }
                    Some(_)
                        if self.is(self.pos, CONNECTIVES) && self.subject(self.pos).is_none() =>
                    {
                        self.pos += 1
                    }
                    _ => break,
                }
            }
            if self.pos >= self.toks.len() {
                break;
            }
            out.push(self.clause()?);
        }
        if !out
            .iter()
            .any(|c| !matches!(c, Clause::Frames { .. } | Clause::Remark { .. }))
        {
            let problem = if self.toks.is_empty() {
                Unreadable::Empty
            } else {
                Unreadable::NoAction
            };
            return Err(SentenceError {
                at: 0..self.text.len(),
                problem,
            });
        }
        Ok(out)
    }

    /// `1.`, `2)`, `Step 3:` at the start.
    pub(super) fn skip_numbering(&mut self) {
        let digits = |w: Option<&str>| {
            w.is_some_and(|w| !w.is_empty() && w.chars().all(|c| c.is_ascii_digit()))
        };
        let stop = |i: usize| self.toks.get(i).is_some_and(|t| t.kind == TokKind::Stop);
        if self.word(0) == Some("step") && digits(self.word(1)) {
            self.pos = if stop(2) { 3 } else { 2 };
        } else if digits(self.word(0)) && stop(1) {
            self.pos = 2;
        }
    }

    pub(super) fn group(&self, t: &Tok) -> Clause {
        let inner_start = (t.range.start + 1).min(t.range.end);
        let inner_end = if self.text.get(t.range.clone()).is_some_and(|g| {
            g.len() > 1 && (g.ends_with(')') || g.ends_with(']') || g.ends_with('}'))
        }) {
            t.range.end - 1
        } else {
            t.range.end
        };
        if t.kind == TokKind::Paren {
            let inner = tokenize(self.text, inner_start..inner_end);
            let is_frames = inner.first().is_some_and(|w| {
                w.kind == TokKind::Word && (w.lower == "frames" || w.lower == "frame")
            });
            let mut numbers = Vec::new();
            let mut all_numbers = true;
            for w in inner.iter().skip(1) {
                match w.kind {
                    TokKind::Comma => {}
                    TokKind::Word if w.lower == "and" => {}
                    TokKind::Word => match w.lower.parse::<u32>() {
                        Ok(n) => numbers.push((n, w.range.clone())),
                        Err(_) => all_numbers = false,
                    },
                    _ => all_numbers = false,
                }
            }
            if is_frames && all_numbers {
                return Clause::Frames {
                    numbers,
                    span: t.range.clone(),
                };
            }
        }
        Clause::Remark {
            span: t.range.clone(),
        }
    }

    /// The clause at the reader's position: its verb, then what the verb
    /// takes (an object, or a placement).
    pub(super) fn clause(&mut self) -> Result<Clause, SentenceError> {
        let start = self.pos;
        let Some(v) = self.clause_verb(start) else {
            return Err(self.no_verb(start));
        };
        let kind = self.word(v).and_then(verb).unwrap_or(Verb::Pick);
        let mut after_verb = v + 1;
        if kind == Verb::Pick && self.is(after_verb, &["up"]) {
            after_verb += 1;
        }
        let range = self.span_of(v, after_verb);
        let verb = VerbAt {
            text: self.text.get(range.clone()).unwrap_or("").to_string(),
            range,
            after: after_verb,
        };
        match kind {
            Verb::Pick | Verb::Open | Verb::Close => self.object_clause(start, kind, verb),
            Verb::Place => self.place_clause(start, verb),
        }
    }

    /// Why the clause at `start` has no verb: the word where one belongs.
    fn no_verb(&self, start: usize) -> SentenceError {
        let mut j = self.subject(start).unwrap_or(start);
        while self.is(j, CONNECTIVES) {
            j += 1;
        }
        let after = (j > start).then(|| {
            self.text
                .get(self.span_of(start, j))
                .unwrap_or("")
                .to_string()
        });
        SentenceError {
            at: self.range(j),
            problem: Unreadable::NotAVerb {
                after,
                found: self.found(j),
            },
        }
    }

    /// A `pick`, `open` or `close` clause from `start`: the object after
    /// its verb.
    fn object_clause(
        &mut self,
        start: usize,
        kind: Verb,
        verb: VerbAt,
    ) -> Result<Clause, SentenceError> {
        let after_verb = verb.after;
        let end = self.name_end(after_verb);
        let mut b = end;
        if kind == Verb::Pick && b > after_verb + 1 && self.is(b - 1, &["up"]) {
            b -= 1;
        }
        let a = self.drop_articles(after_verb, b);
        if a >= b {
            return Err(SentenceError {
                at: self.range(after_verb),
                problem: Unreadable::NoObject {
                    verb: verb.text,
                    found: self.found(after_verb),
                },
            });
        }
        self.pos = end;
        let object = self.span_of(a, b);
        let span = self.span_of(start, b);
        Ok(match kind {
            Verb::Pick => Clause::Pick {
                verb: verb.range,
                object,
                span,
            },
            _ => Clause::Toggle {
                action: if kind == Verb::Open { "open" } else { "close" },
                verb: verb.range,
                object,
                span,
            },
        })
    }

    /// A `place` clause from `start`: `it` or an object, the relation
    /// phrase, its reference.
    fn place_clause(&mut self, start: usize, verb: VerbAt) -> Result<Clause, SentenceError> {
        let end = self.name_end(verb.after);
        let mut i = verb.after;
        if self.is(i, &["down"]) {
            i += 1;
        }
        let mut it = None;
        if i < end && self.is(i, &["it", "them", "this", "that", "one"]) {
            it = Some(self.range(i));
            i += 1;
        }
        if self.is(i, &["down", "back"]) {
            i += 1;
        }
        let Some((k, (rel, len))) = (i..end).find_map(|k| self.relation_at(k, end).map(|r| (k, r)))
        else {
            return Err(SentenceError {
                at: if i < end {
                    self.span_of(i, end)
                } else {
                    self.range(i)
                },
                problem: Unreadable::NoPlacement {
                    verb: verb.text,
                    found: self.found(i),
                },
            });
        };
        let object = self.placed_object(i, k, it.is_some(), &verb)?;
        let rel_range = self.span_of(k, k + len);
        let a = self.drop_articles(k + len, end);
        if a >= end {
            let rel_text = self.text.get(rel_range.clone()).unwrap_or("");
            return Err(SentenceError {
                at: self.range(k + len),
                problem: Unreadable::NoReference {
                    relation: rel_text.to_string(),
                    found: self.found(k + len),
                },
            });
        }
        self.pos = end;
        Ok(Clause::Place {
            verb: verb.range,
            it,
            object,
            relation: (rel, rel_range),
            reference: self.span_of(a, end),
            span: self.span_of(start, end),
        })
    }

    /// The object a placement names between `i` and its relation phrase at
    /// `k` (none when the phrase follows at once); with `it` written, words
    /// there are an error.
    fn placed_object(
        &self,
        i: usize,
        k: usize,
        it: bool,
        verb: &VerbAt,
    ) -> Result<Option<Range<usize>>, SentenceError> {
        if k <= i {
            return Ok(None);
        }
        if it {
            return Err(SentenceError {
                at: self.span_of(i, k),
                problem: Unreadable::NotAPlacement {
                    verb: verb.text.clone(),
                    found: self.found(i),
                },
            });
        }
        let mut b = k;
        if b > i + 1 && self.is(b - 1, &["down", "back"]) {
            b -= 1;
        }
        let a = self.drop_articles(i, b);
        Ok(Some(self.span_of(a, b)))
    }
}

/// A clause's verb as read: its range (with `up`), its words, and the
/// token after it.
struct VerbAt {
    range: Range<usize>,
    text: String,
    after: usize,
}
