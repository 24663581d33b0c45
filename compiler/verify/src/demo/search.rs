//! The small second solver: a three-valued search for a model of a ground
//! query, with a step budget. A model it finds is a model (the query is
//! consistent, no z3 call); when it finds none, z3 is asked.

use super::*;

// ================================================================== quick models

/// Decisions the quick search may take before it leaves a query to the
/// solver.
pub(super) const QUICK_DECISIONS: usize = 256;

/// Whether a small search finds a model of the query, which then needs no
/// solver call: most states of a demo are plainly consistent. The search
/// fixes the facts, then assigns the other atoms (false first) under
/// three-valued evaluation, within [`QUICK_DECISIONS`] decisions. `false`
/// means only "not found": the solver decides.
pub(super) fn quick_sat(g: &Ground) -> bool {
    let n = g.atoms.len();
    let mut a: Vec<Option<bool>> = vec![None; n];
    let mut rest: Vec<u32> = Vec::new();
    for (_, t) in &g.tracked {
        let lit = match g.node(*t) {
            G::Atom(x) => Some((x, true)),
            G::Not(y) => match g.node(y) {
                G::Atom(x) => Some((x, false)),
                _ => None,
            },
            _ => None,
        };
        match lit {
            Some((x, v)) => match a.get_mut(x as usize) {
                Some(Some(old)) if *old != v => return false,
                Some(slot) => *slot = Some(v),
                None => return false,
            },
            None if *t == TRUE => {}
            None => rest.push(*t),
        }
    }
    let mut budget = QUICK_DECISIONS;
    search(g, &rest, &mut a, &mut budget)
}

/// The first atom of `t` without a value.
pub(super) fn unassigned(g: &Ground, t: u32, a: &[Option<bool>]) -> Option<u32> {
    match g.node(t) {
        G::Const(_) => None,
        G::Atom(x) => matches!(a.get(x as usize), Some(None)).then_some(x),
        G::Not(x) => unassigned(g, x, a),
        G::And(s, l) | G::Or(s, l) => g.kids(s, l).iter().find_map(|k| unassigned(g, *k, a)),
        G::Implies(p, c) | G::Iff(p, c) => unassigned(g, p, a).or_else(|| unassigned(g, c, a)),
    }
}

/// Depth-first: branch (false first) on an atom of the first constraint the
/// assignment leaves undecided.
pub(super) fn search(g: &Ground, cs: &[u32], a: &mut [Option<bool>], budget: &mut usize) -> bool {
    let mut pick = None;
    let mut open = false;
    for c in cs {
        match eval3(g, *c, a) {
            Some(false) => return false,
            None => {
                open = true;
                if pick.is_none() {
                    pick = unassigned(g, *c, a);
                }
            }
            Some(true) => {}
        }
    }
    if !open {
        return true;
    }
    let Some(v) = pick else { return false };
    for value in [false, true] {
        if *budget == 0 {
            break;
        }
        *budget -= 1;
        if let Some(x) = a.get_mut(v as usize) {
            *x = Some(value);
        }
        if search(g, cs, a, budget) {
            return true;
        }
    }
    if let Some(x) = a.get_mut(v as usize) {
        *x = None;
    }
    false
}

/// Kleene's three-valued evaluation: `None` when the assigned atoms do not
/// decide the node.
pub(super) fn eval3(g: &Ground, t: u32, a: &[Option<bool>]) -> Option<bool> {
    match g.node(t) {
        G::Const(v) => Some(v),
        G::Atom(x) => a.get(x as usize).copied().flatten(),
        G::Not(x) => eval3(g, x, a).map(|v| !v),
        G::And(s, l) => {
            let mut all = Some(true);
            for k in g.kids(s, l) {
                match eval3(g, *k, a) {
                    Some(false) => return Some(false),
                    None => all = None,
                    Some(true) => {}
                }
            }
            all
        }
        G::Or(s, l) => {
            let mut any = Some(false);
            for k in g.kids(s, l) {
                match eval3(g, *k, a) {
                    Some(true) => return Some(true),
                    None => any = None,
                    Some(false) => {}
                }
            }
            any
        }
        G::Implies(p, c) => match (eval3(g, p, a), eval3(g, c, a)) {
            (Some(false), _) | (_, Some(true)) => Some(true),
            (Some(true), Some(false)) => Some(false),
            _ => None,
        },
        G::Iff(p, c) => Some(eval3(g, p, a)? == eval3(g, c, a)?),
    }
}
