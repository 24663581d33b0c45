//! When two facts of demonstrations are the same fact: one definition for
//! `grasp eval demos` (a predicted timestep recalls a reference fact) and
//! `grasp check --demo` (a demonstration's fact read in a task's world).
//!
//! Facts are compared after normalisation: predicates by lower case,
//! entities as grasp compares object names ([`name_key`]: case, spaces,
//! quotes). Beyond that, the vocabulary's axioms of two forms declare
//! equivalences:
//! - `p(a, b) <-> q(b, a)`: converse relations (`is_left_of(x, y)` is
//!   `is_right_of(y, x)`);
//! - `p(a, …) <-> q(a, …)`, the same parameters in the same order:
//!   synonyms.
//!
//! A fact's *forms* are every fact reachable from it through these
//! equivalences, used in either direction and chained (a synonym of a
//! converse is a form too). Other axioms (exclusions such as
//! `not (is_open(x) and is_closed(x))`) constrain states; they make no
//! two facts the same.

use super::Fact;
use crate::resolve::Env;
use crate::syntax::ast::{name_key, BinOp, Expr};
use std::collections::BTreeSet;

/// A fact in normal form: negated, predicate, entities.
pub type FactKey = (bool, String, Vec<String>);

/// The normal form of a fact.
pub fn key(f: &Fact) -> FactKey {
    (
        f.negated,
        f.predicate.to_lowercase(),
        f.args.iter().map(|a| name_key(&a.to_lowercase())).collect(),
    )
}

/// The equivalences an environment's axioms declare.
#[derive(Debug, Clone, Default)]
pub struct Equivalences {
    /// (p, q, swapped): `p(a, b) <-> q(b, a)` when swapped, else synonyms.
    pairs: Vec<(String, String, bool)>,
}

/// At most this many forms of one fact (a vocabulary's chains are short;
/// the bound keeps a cyclic or huge one from growing without end).
const MAX_FORMS: usize = 64;

impl Equivalences {
    /// The equivalences declared by the axioms in scope of `env`.
    pub fn of(env: &Env) -> Equivalences {
        let mut pairs = Vec::new();
        for a in &env.axioms {
            let Expr::Binary {
                op: BinOp::Iff,
                lhs,
                rhs,
                ..
            } = &a.body
            else {
                continue;
            };
            let (
                Expr::Call {
                    callee: f,
                    args: fa,
                    ..
                },
                Expr::Call {
                    callee: g,
                    args: ga,
                    ..
                },
            ) = (&**lhs, &**rhs)
            else {
                continue;
            };
            let (Some(fa), Some(ga)) = (variables(fa), variables(ga)) else {
                continue;
            };
            let (p, q) = (f.name.to_lowercase(), g.name.to_lowercase());
            if fa == ga {
                pairs.push((p, q, false));
            } else if let ([a, b], [c, d]) = (fa.as_slice(), ga.as_slice()) {
                if a == d && b == c {
                    pairs.push((p, q, true));
                }
            }
        }
        Equivalences { pairs }
    }

    /// Every form of `f` (itself first), as normal forms.
    pub fn forms(&self, f: &Fact) -> BTreeSet<FactKey> {
        self.forms_of(key(f))
    }

    /// Every form of a fact already in normal form.
    pub fn forms_of(&self, k: FactKey) -> BTreeSet<FactKey> {
        let mut out = BTreeSet::from([k.clone()]);
        let mut todo = vec![k];
        while let Some(k) = todo.pop() {
            for (p, q, swapped) in &self.pairs {
                for (from, to) in [(p, q), (q, p)] {
                    if k.1 != *from || out.len() >= MAX_FORMS {
                        continue;
                    }
                    let mut args = k.2.clone();
                    if *swapped {
                        args.reverse();
                    }
                    let next = (k.0, to.clone(), args);
                    if out.insert(next.clone()) {
                        todo.push(next);
                    }
                }
            }
        }
        out
    }
}

/// The parameter names of an axiom's atom, when every argument is one.
fn variables(args: &[Expr]) -> Option<Vec<String>> {
    args.iter()
        .map(|x| match x {
            Expr::Var(v) => Some(v.name.clone()),
            _ => None,
        })
        .collect()
}

/// A fact as written: `not p(a, b)`.
pub fn show(f: &Fact) -> String {
    format!(
        "{}{}({})",
        if f.negated { "not " } else { "" },
        f.predicate,
        f.args.join(", ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{InputFormat, Session};

    fn fact(negated: bool, predicate: &str, args: &[&str]) -> Fact {
        Fact {
            negated,
            predicate: predicate.into(),
            args: args.iter().map(|a| a.to_string()).collect(),
            span: Default::default(),
        }
    }

    #[test]
    fn converses_and_synonyms_chain() {
        let mut s = Session::new();
        let f = s.add_file(
            "d.grasp",
            "use std::video2demo\ndemo { t 1 { end: hand_is_empty() } }\n",
        );
        let out = s.typecheck(f, InputFormat::Grasp);
        assert!(out.diagnostics.is_empty(), "{:?}", out.diagnostics);
        let eq = Equivalences::of(&out.program.env);
        let forms = eq.forms(&fact(false, "is_underneath", &["White Box", "cup"]));
        let has = |p: &str, a: &[&str]| {
            forms.contains(&(
                false,
                p.to_string(),
                a.iter().map(|x| x.to_string()).collect(),
            ))
        };
        // The converse, and the converse's synonym; names compared as grasp
        // compares them.
        assert!(has("is_on_top_of", &["cup", "white_box"]), "{forms:?}");
        assert!(has("on_top_of", &["cup", "white_box"]), "{forms:?}");
        assert!(!has("is_on_top_of", &["white_box", "cup"]), "{forms:?}");
        // Negation is kept; exclusions make no two facts the same.
        let open = eq.forms(&fact(true, "is_open", &["drawer"]));
        assert_eq!(open.len(), 1, "{open:?}");
        assert!(open.iter().all(|k| k.0));
    }
}
