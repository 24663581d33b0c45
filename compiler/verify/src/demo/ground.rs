//! Grounding: the entities of a demonstration, and the closure of a
//! query's atoms under the axioms (`Grounder`, `Ground`), bounded by
//! `MAX_INSTANCES` and `MAX_EXISTS` (see the module documentation of
//! `demo` for why the closure is sound).

use super::*;

// ================================================================== grounding

/// The entities of one demo.
pub(super) struct Entities<'p> {
    pub(super) env: &'p Env,
    pub(super) names: Vec<String>,
    pub(super) ids: FxMap<String, u32>,
    /// The scene kind of each entity, when it is a scene object.
    pub(super) kinds: Vec<Option<String>>,
}

impl<'p> Entities<'p> {
    pub(super) fn new(program: &'p Program, demo: &Demo) -> Entities<'p> {
        let mut e = Entities {
            env: &program.env,
            names: Vec::new(),
            ids: FxMap::default(),
            kinds: Vec::new(),
        };
        for s in &demo.steps {
            for f in s.start.iter().chain(&s.action).chain(&s.end) {
                for a in &f.args {
                    if !e.ids.contains_key(a) {
                        let id = u32::try_from(e.names.len()).unwrap_or(u32::MAX);
                        e.ids.insert(a.clone(), id);
                        e.names.push(a.clone());
                        let kind = if program.objects.is_empty() {
                            None
                        } else {
                            program
                                .find_object(a)
                                .and_then(|o| program.object(o))
                                .map(|o| o.kind.clone())
                        };
                        e.kinds.push(kind);
                    }
                }
            }
        }
        e
    }

    pub(super) fn id(&self, name: &str) -> u32 {
        self.ids.get(name).copied().unwrap_or(0)
    }

    pub(super) fn name(&self, id: u32) -> &str {
        self.names.get(id as usize).map_or("?", String::as_str)
    }

    pub(super) fn scene_kind(&self, id: u32) -> Option<&str> {
        self.kinds.get(id as usize).and_then(|k| k.as_deref())
    }

    /// Known to be of the kind.
    pub(super) fn definitely(&self, id: u32, kind: &Option<String>) -> bool {
        match kind {
            None => true,
            Some(k) => self
                .scene_kind(id)
                .is_some_and(|sk| self.env.kind_is(sk, k)),
        }
    }

    /// Not known to be of another kind.
    pub(super) fn possibly(&self, id: u32, kind: &Option<String>) -> bool {
        match kind {
            None => true,
            Some(k) => self.scene_kind(id).is_none_or(|sk| self.env.kind_is(sk, k)),
        }
    }

    pub(super) fn len(&self) -> u32 {
        u32::try_from(self.names.len()).unwrap_or(u32::MAX)
    }
}

/// A short tuple of entity ids, inline up to four.
///
/// INVARIANT: `Inline` holds at most four elements (zeros after them) and
/// `Heap` more than four, so equal tuples have equal representations.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(super) enum Tup {
    Inline(u8, [u32; 4]),
    Heap(Vec<u32>),
}

impl Tup {
    pub(super) fn new() -> Tup {
        Tup::Inline(0, [0; 4])
    }

    pub(super) fn as_slice(&self) -> &[u32] {
        match self {
            Tup::Inline(n, a) => a.get(..*n as usize).unwrap_or(&[]),
            Tup::Heap(v) => v,
        }
    }

    pub(super) fn len(&self) -> usize {
        self.as_slice().len()
    }

    pub(super) fn push(&mut self, x: u32) {
        match self {
            Tup::Inline(n, a) if (*n as usize) < a.len() => {
                if let Some(slot) = a.get_mut(*n as usize) {
                    *slot = x;
                }
                *n += 1;
            }
            Tup::Inline(..) => {
                let mut v = self.as_slice().to_vec();
                v.push(x);
                *self = Tup::Heap(v);
            }
            Tup::Heap(v) => v.push(x),
        }
    }

    pub(super) fn pop(&mut self) {
        match self {
            Tup::Inline(n, a) => {
                if *n > 0 {
                    *n -= 1;
                    if let Some(slot) = a.get_mut(*n as usize) {
                        *slot = 0;
                    }
                }
            }
            Tup::Heap(v) => {
                v.pop();
                if v.len() <= 4 {
                    let mut t = Tup::new();
                    for x in v.iter() {
                        t.push(*x);
                    }
                    *self = t;
                }
            }
        }
    }
}

/// A node of a ground formula; children are node ids in the same arena.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum G {
    Const(bool),
    /// An atom of the query (`Ground::atoms`).
    Atom(u32),
    Not(u32),
    /// `kids[start..start + len]`
    And(u32, u32),
    Or(u32, u32),
    Implies(u32, u32),
    Iff(u32, u32),
}

pub(super) const FALSE: u32 = 0;
pub(super) const TRUE: u32 = 1;

/// What a tracked assertion is: a fact or an action formula of a role (by
/// index), or an instance of a rule.
#[derive(Debug, Clone, Copy)]
pub(super) enum Label {
    Role(Role, usize),
    Rule(usize),
}

impl Label {
    pub(super) fn text(self) -> String {
        match self {
            Label::Role(r, i) => format!("{}#{i}", r.tag()),
            Label::Rule(i) => format!("rule#{i}"),
        }
    }
}

/// One query, ground: an arena of nodes over the query's atoms, and the
/// tracked assertions. Cheap to build and to search; turned into solver
/// terms (with readable variable names) only when the solver must decide.
#[derive(Default)]
pub(super) struct Ground {
    pub(super) nodes: Vec<G>,
    pub(super) kids: Vec<u32>,
    /// (predicate, entities), or `None` for an opaque variable.
    pub(super) atoms: Vec<Option<(u32, Tup)>>,
    pub(super) atom_node: Vec<u32>,
    pub(super) tracked: Vec<(Label, u32)>,
    /// The grounding hit a bound: a satisfiable verdict proves nothing.
    pub(super) approx: bool,
}

impl Ground {
    pub(super) fn node(&self, i: u32) -> G {
        self.nodes
            .get(i as usize)
            .copied()
            .unwrap_or(G::Const(true))
    }

    pub(super) fn kids(&self, start: u32, len: u32) -> &[u32] {
        let (s, l) = (start as usize, len as usize);
        self.kids.get(s..s + l).unwrap_or(&[])
    }

    /// The solver's view: named variables and tracked terms.
    pub(super) fn terms(&self, preds: &Preds, ents: &Entities<'_>, instant: &str) -> Vec<Tracked> {
        let vars: Vec<B> = self
            .atoms
            .iter()
            .enumerate()
            .map(|(i, a)| match a {
                Some((p, args)) => {
                    let names: Vec<&str> = args.as_slice().iter().map(|e| ents.name(*e)).collect();
                    term::bool_var(format!("{instant}{}({})", preds.name(*p), names.join(",")))
                }
                None => term::bool_var(format!("{instant}?{i}")),
            })
            .collect();
        let mut memo: Vec<Option<B>> = vec![None; self.nodes.len()];
        self.tracked
            .iter()
            .map(|(l, t)| Tracked {
                label: l.text(),
                term: self.term(*t, &vars, &mut memo),
            })
            .collect()
    }

    pub(super) fn term(&self, i: u32, vars: &[B], memo: &mut [Option<B>]) -> B {
        if let Some(Some(b)) = memo.get(i as usize) {
            return b.clone();
        }
        let b = match self.node(i) {
            G::Const(v) => term::bool_const(v),
            G::Atom(a) => vars.get(a as usize).cloned().unwrap_or_else(term::tt),
            G::Not(x) => term::not(self.term(x, vars, memo)),
            G::And(s, l) => {
                let parts: Vec<B> = self
                    .kids(s, l)
                    .iter()
                    .map(|k| self.term(*k, vars, memo))
                    .collect();
                term::and(parts)
            }
            G::Or(s, l) => {
                let parts: Vec<B> = self
                    .kids(s, l)
                    .iter()
                    .map(|k| self.term(*k, vars, memo))
                    .collect();
                term::or(parts)
            }
            G::Implies(a, c) => term::implies(self.term(a, vars, memo), self.term(c, vars, memo)),
            G::Iff(a, c) => term::iff(self.term(a, vars, memo), self.term(c, vars, memo)),
        };
        if let Some(m) = memo.get_mut(i as usize) {
            *m = Some(b.clone());
        }
        b
    }
}

/// The buffers of a grounding, kept from one query to the next so that
/// their capacity is reused.
#[derive(Default)]
pub(super) struct Pool {
    pub(super) g: Ground,
    pub(super) local: Vec<u32>,
    pub(super) atom_ids: FxMap<(u32, Tup), u32>,
    pub(super) work: Vec<u32>,
    pub(super) instances: FxSet<(usize, Tup)>,
    pub(super) stack: Vec<u32>,
    pub(super) tuples: Vec<Tup>,
}

/// The grounding of one query at one instant.
pub(super) struct Grounder<'c, 'p> {
    pub(super) vocab: &'c Vocab<'p>,
    pub(super) ents: &'c Entities<'p>,
    /// The entities the query mentions: the domain of universal variables.
    pub(super) local: Vec<u32>,
    pub(super) g: Ground,
    pub(super) atom_ids: FxMap<(u32, Tup), u32>,
    pub(super) work: Vec<u32>,
    pub(super) instances: FxSet<(usize, Tup)>,
    /// Scratch: children of the junctions being built.
    pub(super) stack: Vec<u32>,
    /// Scratch: rule instances to ground.
    pub(super) tuples: Vec<Tup>,
}

impl<'c, 'p> Grounder<'c, 'p> {
    /// A grounder that reuses the pool's buffers (emptied).
    pub(super) fn new(
        vocab: &'c Vocab<'p>,
        ents: &'c Entities<'p>,
        pool: Pool,
    ) -> Grounder<'c, 'p> {
        let Pool {
            mut g,
            mut local,
            mut atom_ids,
            mut work,
            mut instances,
            mut stack,
            mut tuples,
        } = pool;
        g.nodes.clear();
        g.nodes.extend([G::Const(false), G::Const(true)]);
        g.kids.clear();
        g.atoms.clear();
        g.atom_node.clear();
        g.tracked.clear();
        g.approx = false;
        local.clear();
        atom_ids.clear();
        work.clear();
        instances.clear();
        stack.clear();
        tuples.clear();
        Grounder {
            vocab,
            ents,
            local,
            g,
            atom_ids,
            work,
            instances,
            stack,
            tuples,
        }
    }

    pub(super) fn into_pool(self) -> Pool {
        Pool {
            g: self.g,
            local: self.local,
            atom_ids: self.atom_ids,
            work: self.work,
            instances: self.instances,
            stack: self.stack,
            tuples: self.tuples,
        }
    }

    pub(super) fn push(&mut self, n: G) -> u32 {
        let id = u32::try_from(self.g.nodes.len()).unwrap_or(u32::MAX);
        self.g.nodes.push(n);
        id
    }

    pub(super) fn konst(v: bool) -> u32 {
        if v {
            TRUE
        } else {
            FALSE
        }
    }

    pub(super) fn new_atom(&mut self, def: Option<(u32, Tup)>) -> u32 {
        let id = u32::try_from(self.g.atoms.len()).unwrap_or(u32::MAX);
        self.g.atoms.push(def);
        let node = self.push(G::Atom(id));
        self.g.atom_node.push(node);
        node
    }

    pub(super) fn fresh(&mut self) -> u32 {
        self.new_atom(None)
    }

    pub(super) fn atom(&mut self, pred: u32, args: Tup) -> u32 {
        let key = (pred, args);
        if let Some(a) = self.atom_ids.get(&key) {
            return self.g.atom_node.get(*a as usize).copied().unwrap_or(TRUE);
        }
        let id = u32::try_from(self.g.atoms.len()).unwrap_or(u32::MAX);
        self.work.push(id);
        let node = self.new_atom(Some(key.clone()));
        self.atom_ids.insert(key, id);
        node
    }

    pub(super) fn not(&mut self, x: u32) -> u32 {
        match self.g.node(x) {
            G::Const(v) => Self::konst(!v),
            G::Not(y) => y,
            _ => self.push(G::Not(x)),
        }
    }

    /// The conjunction (`and`) or disjunction of `stack[base..]`, which it
    /// pops.
    pub(super) fn junction(&mut self, base: usize, and: bool) -> u32 {
        // `and`: true is neutral and false absorbs; `or` the other way.
        let (neutral, absorb) = if and { (TRUE, FALSE) } else { (FALSE, TRUE) };
        let start = self.g.kids.len();
        let mut absorbed = false;
        for p in self.stack.drain(base..) {
            if p == absorb {
                absorbed = true;
            } else if p != neutral {
                self.g.kids.push(p);
            }
        }
        let len = self.g.kids.len() - start;
        if absorbed || len < 2 {
            let one = if len == 1 { self.g.kids.pop() } else { None };
            self.g.kids.truncate(start);
            return if absorbed {
                absorb
            } else {
                one.unwrap_or(neutral)
            };
        }
        let start = u32::try_from(start).unwrap_or(u32::MAX);
        let len = u32::try_from(len).unwrap_or(u32::MAX);
        self.push(if and {
            G::And(start, len)
        } else {
            G::Or(start, len)
        })
    }

    pub(super) fn implies(&mut self, a: u32, c: u32) -> u32 {
        match (a, c) {
            (FALSE, _) | (_, TRUE) => TRUE,
            (TRUE, _) => c,
            (_, FALSE) => self.not(a),
            _ => self.push(G::Implies(a, c)),
        }
    }

    pub(super) fn iff(&mut self, a: u32, c: u32) -> u32 {
        match (a, c) {
            (TRUE, _) => c,
            (_, TRUE) => a,
            (FALSE, _) => self.not(c),
            (_, FALSE) => self.not(a),
            _ => self.push(G::Iff(a, c)),
        }
    }

    /// Ground `f` under `bind`; `pos` is the polarity of the position.
    pub(super) fn ground(&mut self, f: &F, bind: &mut Vec<u32>, pos: bool) -> u32 {
        match f {
            F::Const(v) => Self::konst(*v),
            F::Opaque => self.fresh(),
            F::Atom(p, slots) => {
                let mut args = Tup::new();
                for s in slots {
                    match bind.get(*s) {
                        Some(e) => args.push(*e),
                        None => return self.fresh(),
                    }
                }
                self.atom(*p, args)
            }
            F::Not(x) => {
                let x = self.ground(x, bind, !pos);
                self.not(x)
            }
            F::And(xs) | F::Or(xs) => {
                let base = self.stack.len();
                for x in xs {
                    let t = self.ground(x, bind, pos);
                    self.stack.push(t);
                }
                self.junction(base, matches!(f, F::And(_)))
            }
            F::Implies(a, c) => {
                let a = self.ground(a, bind, !pos);
                let c = self.ground(c, bind, pos);
                self.implies(a, c)
            }
            F::Iff(a, c) => self.ground_iff(a, c, bind, pos),
            F::Same(i, j) => match (bind.get(*i), bind.get(*j)) {
                (Some(x), Some(y)) => Self::konst(x == y),
                _ => self.fresh(),
            },
            F::Quant { exists, kind, body } => self.ground_quant(*exists, kind, body, bind, pos),
        }
    }

    /// Ground `a <-> c`: with a quantifier on either side each side occurs in
    /// both polarities, so each direction is grounded with its own.
    fn ground_iff(&mut self, a: &F, c: &F, bind: &mut Vec<u32>, pos: bool) -> u32 {
        if a.has_quant() || c.has_quant() {
            let a1 = self.ground(a, bind, !pos);
            let c1 = self.ground(c, bind, pos);
            let c2 = self.ground(c, bind, !pos);
            let a2 = self.ground(a, bind, pos);
            let there = self.implies(a1, c1);
            let back = self.implies(c2, a2);
            let base = self.stack.len();
            self.stack.extend([there, back]);
            self.junction(base, true)
        } else {
            let a = self.ground(a, bind, pos);
            let c = self.ground(c, bind, pos);
            self.iff(a, c)
        }
    }

    /// Ground a quantifier over the entities of `kind`: a universal one (in
    /// its polarity) over the entities that are of it for certain, an
    /// existential one over those that may be (none grounded, and the
    /// answer marked approximate, past `MAX_EXISTS` entities).
    fn ground_quant(
        &mut self,
        exists: bool,
        kind: &Option<String>,
        body: &F,
        bind: &mut Vec<u32>,
        pos: bool,
    ) -> u32 {
        let universal = exists != pos;
        let domain: Vec<u32> = if universal {
            self.local
                .iter()
                .copied()
                .filter(|e| self.ents.definitely(*e, kind))
                .collect()
        } else {
            if self.ents.names.len() > MAX_EXISTS {
                self.g.approx = true;
                return self.fresh();
            }
            (0..self.ents.len())
                .filter(|e| self.ents.possibly(*e, kind))
                .collect()
        };
        let base = self.stack.len();
        for e in domain {
            bind.push(e);
            let t = self.ground(body, bind, pos);
            self.stack.push(t);
            bind.pop();
        }
        self.junction(base, !exists)
    }

    /// Add the rule instances connected to the atoms so far, and theirs.
    pub(super) fn close(&mut self) {
        let vocab = self.vocab;
        let mut tuples = std::mem::take(&mut self.tuples);
        let mut bind: Vec<u32> = Vec::new();
        while let Some(atom) = self.work.pop() {
            let Some(Some((pred, args))) = self.g.atoms.get(atom as usize).cloned() else {
                continue;
            };
            let Some(pats) = vocab.index.get(pred as usize) else {
                continue;
            };
            for (ri, pat) in pats {
                let Some(rule) = vocab.rules.get(*ri) else {
                    continue;
                };
                if pat.len() != args.len() {
                    continue;
                }
                let mut binding = [None; MAX_PARAMS];
                let mut ok = true;
                for (s, a) in pat.iter().zip(args.as_slice()) {
                    let Some(pi) = s else { continue };
                    match binding.get_mut(*pi) {
                        Some(b @ None) => *b = Some(*a),
                        Some(Some(x)) if *x == *a => {}
                        _ => {
                            ok = false;
                            break;
                        }
                    }
                }
                let Some(binding) = binding.get(..rule.kinds.len()).filter(|_| ok) else {
                    continue;
                };
                tuples.clear();
                self.tuples_of(binding, &rule.kinds, &mut Tup::new(), &mut tuples);
                for tuple in tuples.drain(..) {
                    let key = (*ri, tuple);
                    if self.instances.contains(&key) {
                        continue;
                    }
                    if self.instances.len() >= MAX_INSTANCES {
                        self.g.approx = true;
                        self.work.clear();
                        return;
                    }
                    bind.clear();
                    bind.extend_from_slice(key.1.as_slice());
                    self.instances.insert(key);
                    let t = self.ground(&rule.body, &mut bind, true);
                    if t != TRUE {
                        self.g.tracked.push((Label::Rule(*ri), t));
                    }
                }
            }
        }
        self.tuples = tuples;
    }

    /// The instances of a rule's parameters: bound ones as matched (when of
    /// their kind), the others over the query's entities (of their kind).
    pub(super) fn tuples_of(
        &self,
        binding: &[Option<u32>],
        kinds: &[Option<String>],
        cur: &mut Tup,
        out: &mut Vec<Tup>,
    ) {
        let i = cur.len();
        let (Some(b), Some(k)) = (binding.get(i), kinds.get(i)) else {
            out.push(cur.clone());
            return;
        };
        match b {
            Some(e) => {
                if self.ents.definitely(*e, k) {
                    cur.push(*e);
                    self.tuples_of(binding, kinds, cur, out);
                    cur.pop();
                }
            }
            None => {
                for e in &self.local {
                    if self.ents.definitely(*e, k) {
                        cur.push(*e);
                        self.tuples_of(binding, kinds, cur, out);
                        cur.pop();
                    }
                }
            }
        }
    }
}
