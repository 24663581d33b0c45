//! The queries of a demonstration (one state, two states meeting, a state
//! with an action's effect or precondition), their deduplication up to
//! renaming, and asking them.

use super::*;

// ================================================================== queries

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Role {
    Start,
    End,
    Pre,
    Effect,
}

impl Role {
    pub(super) fn tag(self) -> &'static str {
        match self {
            Role::Start => "start",
            Role::End => "end",
            Role::Pre => "pre",
            Role::Effect => "effect",
        }
    }

    pub(super) fn parse(s: &str) -> Option<Role> {
        match s {
            "start" => Some(Role::Start),
            "end" => Some(Role::End),
            "pre" => Some(Role::Pre),
            "effect" => Some(Role::Effect),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    /// The start (`end == false`) or end state of the step.
    State {
        end: bool,
    },
    /// The end of the previous step with the start of this one.
    Connect,
    Pre,
    Effect,
}

/// One check of one demo step; several may share a query.
#[derive(Debug, Clone, Copy)]
pub(super) struct Check {
    pub(super) demo: usize,
    pub(super) step: usize,
    pub(super) kind: Kind,
    pub(super) query: usize,
}

/// The action of a step, when it is declared with the right arity.
pub(super) struct StepAction<'p> {
    pub(super) f: Rc<ActionF<'p>>,
    pub(super) args: Vec<u32>,
}

/// Collects the checks, grounds each distinct query once, and decides the
/// plainly satisfiable ones on the spot (so they are dropped at once); the
/// rest wait for the solver.
pub(super) struct Builder {
    /// Send every query to the solver (for `dump_smt`).
    pub(super) send_all: bool,
    /// Per distinct query: its verdict when decided here.
    pub(super) verdicts: Vec<Option<Verdict>>,
    pub(super) approx: Vec<bool>,
    /// The queries for the solver, with their distinct-query index.
    pub(super) send: Vec<(usize, Query)>,
    pub(super) seen: FxMap<String, usize>,
    pub(super) checks: Vec<Check>,
    pub(super) pool: Pool,
    /// Scratch for query keys.
    pub(super) key: String,
}

/// The identity of a query up to the instant and a renaming of entities:
/// roles, predicates and polarities in order, entities numbered by first
/// occurrence (with their kind, when a scene gives one). The axioms and
/// actions name no entity, so two queries with the same key are the same
/// formula over renamed variables, with the same core labels.
pub(super) struct KeyBuilder<'e, 'p> {
    pub(super) ents: &'e Entities<'p>,
    pub(super) key: String,
    pub(super) order: Vec<u32>,
}

impl KeyBuilder<'_, '_> {
    pub(super) fn entity(&mut self, e: u32) {
        let n = match self.order.iter().position(|x| *x == e) {
            Some(n) => n,
            None => {
                self.order.push(e);
                self.key.push('\u{4}');
                if let Some(k) = self.ents.scene_kind(e) {
                    self.key.push_str(k);
                }
                self.order.len() - 1
            }
        };
        let _ = write!(self.key, "\u{2}{n}");
    }

    pub(super) fn fact(&mut self, role: Role, f: &Fact) {
        self.key.push('\u{1}');
        self.key.push_str(role.tag());
        if f.negated {
            self.key.push('!');
        }
        self.key.push_str(&f.predicate);
        for a in &f.args {
            self.entity(self.ents.id(a));
        }
    }
}

/// Where and what one query asks.
pub(super) struct Ask<'a, 'p> {
    pub(super) check: (usize, usize, Kind),
    /// The instant, for variable names: `s3:` or `d1.s3:`.
    pub(super) prefix: &'a str,
    pub(super) instant: usize,
    pub(super) groups: &'a [(Role, &'a [Fact])],
    pub(super) action: Option<(&'a StepAction<'p>, Role)>,
}

pub(super) fn ask<'a, 'p>(
    prefix: &'a str,
    check: (usize, usize, Kind),
    instant: usize,
    groups: &'a [(Role, &'a [Fact])],
    action: Option<(&'a StepAction<'p>, Role)>,
) -> Ask<'a, 'p> {
    Ask {
        check,
        prefix,
        instant,
        groups,
        action,
    }
}

impl Builder {
    /// Add a check; identical queries are shared.
    pub(super) fn add<'p>(
        &mut self,
        program: &Program,
        vocab: &Vocab<'p>,
        ents: &Entities<'p>,
        ask: Ask<'_, 'p>,
    ) {
        let (demo, step, kind) = ask.check;
        let mut key = std::mem::take(&mut self.key);
        key.clear();
        let mut kb = KeyBuilder {
            ents,
            key,
            order: Vec::new(),
        };
        let _ = write!(kb.key, "{demo}");
        for (role, facts) in ask.groups {
            for f in *facts {
                kb.fact(*role, f);
            }
        }
        if let Some((a, role)) = &ask.action {
            kb.key.push('\u{3}');
            kb.key.push_str(role.tag());
            kb.key.push_str(&a.f.info.name);
            for e in &a.args {
                kb.entity(*e);
            }
        }
        let check = |query| Check {
            demo,
            step,
            kind,
            query,
        };
        if let Some(q) = self.seen.get(&kb.key) {
            self.checks.push(check(*q));
            self.key = kb.key;
            return;
        }
        let pool = build_query(
            vocab,
            ents,
            ask.groups,
            ask.action,
            std::mem::take(&mut self.pool),
        );
        let ground = &pool.g;
        let q = self.verdicts.len();
        if !self.send_all && quick_sat(ground) {
            self.verdicts.push(Some(Verdict::Fails {
                model: Assignment::default(),
            }));
        } else {
            self.verdicts.push(None);
            let instant = format!("{}s{}:", ask.prefix, ask.instant);
            self.send.push((
                q,
                Query {
                    name: check_name(program, &check(q)),
                    assertions: Vec::new(),
                    tracked: ground.terms(&vocab.preds, ents, &instant),
                },
            ));
        }
        self.approx.push(ground.approx);
        self.pool = pool;
        self.seen.insert(kb.key.clone(), q);
        self.key = kb.key;
        self.checks.push(check(q));
    }
}

/// Ground a query into `pool.g`.
pub(super) fn build_query<'p>(
    vocab: &Vocab<'p>,
    ents: &Entities<'p>,
    groups: &[(Role, &[Fact])],
    action: Option<(&StepAction<'p>, Role)>,
    pool: Pool,
) -> Pool {
    let mut g = Grounder::new(vocab, ents, pool);
    for (_, facts) in groups {
        for f in *facts {
            g.local.extend(f.args.iter().map(|a| ents.id(a)));
        }
    }
    if let Some((a, _)) = &action {
        g.local.extend(a.args.iter().copied());
    }
    g.local.sort_unstable();
    g.local.dedup();
    for (role, facts) in groups {
        for (i, f) in facts.iter().enumerate() {
            let mut args = Tup::new();
            for a in &f.args {
                args.push(ents.id(a));
            }
            let pred = vocab
                .preds
                .ids
                .get(canonical(vocab.env, &f.predicate))
                .copied();
            let atom = match pred {
                Some(p) => g.atom(p, args),
                // Every fact's predicate is interned before grounding.
                None => g.fresh(),
            };
            let t = if f.negated { g.not(atom) } else { atom };
            g.g.tracked.push((Label::Role(*role, i), t));
        }
    }
    if let Some((a, role)) = action {
        let formulas = if role == Role::Pre {
            &a.f.pre
        } else {
            &a.f.effect
        };
        for (j, f) in formulas.iter().enumerate() {
            let mut bind = a.args.clone();
            let t = g.ground(f, &mut bind, true);
            g.g.tracked.push((Label::Role(role, j), t));
        }
    }
    g.close();
    g.into_pool()
}
