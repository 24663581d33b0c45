//! The typed term language between the checker and the solver.
//!
//! Terms are built only through the smart constructors here, which keep
//! sorts apart by type ([`B`] is a truth value, [`R`] a real number) and
//! simplify as they go (`and(t, true) → t`, constant folding). Terms are
//! shared DAGs (`Rc`), so a state that refers to the previous state's
//! positions costs nothing; the encoder and the evaluator memoise by node.
//! A term belongs to the thread that made it (each verification runs on
//! one thread; its findings, not its terms, leave it), so sharing costs no
//! atomic operation.
//! Equal terms are one node (hash-consing, per thread: [`Interner`]), and
//! a sum is kept in one form — nested sums and negated sums flattened,
//! `t` and `−t` cancelled, variables ordered by name — so `t = t`, `t − t`
//! and `t ≤ t` fold as they are built, however `t` was reached; inside
//! [`plain`] terms are built as written. [`Facts`] rewrites a formula with
//! what asserted ones decide.
//!
//! INVARIANT: a `Node::Var` name determines its sort: a name is never used
//! both as a Bool and as a Real variable within one query.

use std::collections::BTreeMap;
use std::fmt;
use std::rc::Rc;

#[derive(Debug, PartialEq)]
/// A term's node: a constant, a variable, or an operation on shared subterms.
pub enum Node {
    /// A truth constant.
    BoolConst(bool),
    /// A constant; the encoder gives the solver the shortest decimal that
    /// reads back as this f64, exactly, as a rational.
    RealConst(f64),
    /// A Boolean variable, by name.
    BoolVar(String),
    /// A real variable, by name.
    RealVar(String),
    /// The negation of a truth value.
    Not(B),
    /// The conjunction of at least two truth values.
    And(Vec<B>),
    /// The disjunction of at least two truth values.
    Or(Vec<B>),
    /// The first truth value implies the second.
    Implies(B, B),
    /// The two truth values are equal.
    Iff(B, B),
    /// The second truth value if the first (the condition) holds, else the third.
    IteB(B, B, B),
    /// The first real if the condition holds, else the second.
    IteR(B, R, R),
    /// The sum of at least two reals; at most one summand is a constant, and it is last.
    Add(Vec<R>),
    /// The negation of a real.
    Neg(R),
    /// The product of two reals.
    Mul(R, R),
    /// The first real divided by the second.
    Div(R, R),
    /// The two reals are equal.
    EqR(R, R),
    /// The first real is less than the second.
    Lt(R, R),
    /// The first real is at most the second.
    Le(R, R),
}

/// A truth-valued term.
#[derive(Clone, PartialEq)]
pub struct B(pub(crate) Rc<Node>);

/// A real-valued term.
#[derive(Clone, PartialEq)]
pub struct R(pub(crate) Rc<Node>);

impl fmt::Debug for B {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.0)
    }
}
impl fmt::Debug for R {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.0)
    }
}

fn b(n: Node) -> B {
    B(if folding() { intern(n) } else { Rc::new(n) })
}
fn r(n: Node) -> R {
    R(if folding() { intern(n) } else { Rc::new(n) })
}

/// The children of an n-ary node being built: on the stack up to 8, and
/// moved to the heap only for a node that is not shared already.
type Children<T> = smallvec::SmallVec<[T; 8]>;

/// `and`, `or` or `add` of `xs` (at least two), shared by shape.
fn nary_b(or: bool, xs: Children<B>) -> B {
    let make = |xs: Children<B>| {
        if or {
            Node::Or(xs.into_vec())
        } else {
            Node::And(xs.into_vec())
        }
    };
    if !folding() {
        return B(Rc::new(make(xs)));
    }
    let tag = if or { NaryTag::Or } else { NaryTag::And };
    let hash = nary_hash(tag, xs.iter().map(B::id));
    let found = lookup(hash, |n| match (n, or) {
        (Node::And(ys), false) | (Node::Or(ys), true) => same_list(ys, &xs),
        _ => false,
    });
    B(found.unwrap_or_else(|| insert(hash, make(xs))))
}

fn nary_r(xs: Children<R>) -> R {
    if !folding() {
        return R(Rc::new(Node::Add(xs.into_vec())));
    }
    let hash = nary_hash(NaryTag::Add, xs.iter().map(R::id));
    let found = lookup(hash, |n| match n {
        Node::Add(ys) => same_list(ys, &xs),
        _ => false,
    });
    R(found.unwrap_or_else(|| insert(hash, Node::Add(xs.into_vec()))))
}

/// A shared node's handle: [`B`] or [`R`].
trait Handle {
    fn rc(&self) -> &Rc<Node>;
}

impl Handle for B {
    fn rc(&self) -> &Rc<Node> {
        &self.0
    }
}

impl Handle for R {
    fn rc(&self) -> &Rc<Node> {
        &self.0
    }
}

/// Whether two handles are one node.
fn same<T: Handle>(a: &T, b: &T) -> bool {
    Rc::ptr_eq(a.rc(), b.rc())
}

/// Whether two lists hold the same nodes, in order.
fn same_list<T: Handle>(xs: &[T], ys: &[T]) -> bool {
    xs.len() == ys.len() && xs.iter().zip(ys).all(|(x, y)| same(x, y))
}

thread_local! {
    static PLAIN: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether terms are shared by structure and sums cancel (see
/// [`Interner`]); off inside [`plain`].
fn folding() -> bool {
    !PLAIN.with(std::cell::Cell::get)
}

/// Build terms as written, on this thread, while `f` runs: no sharing by
/// structure, no `t − t` cancelled. For evaluations that shift every
/// comparison by a tolerance (`plan::SceneStates`, 1 mm at a relation's
/// boundary): a comparison folded to a constant as it is built cannot be
/// shifted, and an exact boundary would lose its tolerance.
pub fn plain<T>(f: impl FnOnce() -> T) -> T {
    let old = PLAIN.with(|p| p.replace(true));
    let out = f();
    PLAIN.with(|p| p.set(old));
    out
}

// ------------------------------------------------------------------ sharing

/// A fast hasher for small keys (FxHash's mix): node ids and the keys of
/// shared terms here, grounding in `demo`.
#[derive(Default, Clone, Copy)]
pub(crate) struct Fx(u64);

impl std::hash::Hasher for Fx {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut w = [0u8; 8];
            w.copy_from_slice(c);
            self.add(u64::from_le_bytes(w));
        }
        for b in chunks.remainder() {
            self.add(u64::from(*b));
        }
    }

    fn write_u8(&mut self, i: u8) {
        self.add(u64::from(i));
    }

    fn write_u32(&mut self, i: u32) {
        self.add(u64::from(i));
    }

    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }

    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }
}

impl Fx {
    fn add(&mut self, w: u64) {
        self.0 = (self.0.rotate_left(5) ^ w).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

pub(crate) type FxMap<K, V> = std::collections::HashMap<K, V, std::hash::BuildHasherDefault<Fx>>;

/// A node's shape hashed with its children by identity: children are
/// shared already, so two nodes of one shape are the same term.
fn shape_hash(n: &Node) -> u64 {
    use std::hash::{Hash, Hasher};
    match n {
        Node::And(xs) => return nary_hash(NaryTag::And, xs.iter().map(B::id)),
        Node::Or(xs) => return nary_hash(NaryTag::Or, xs.iter().map(B::id)),
        Node::Add(xs) => return nary_hash(NaryTag::Add, xs.iter().map(R::id)),
        _ => {}
    }
    let mut h = Fx::default();
    std::mem::discriminant(n).hash(&mut h);
    let mut ids = |xs: &mut dyn Iterator<Item = usize>| xs.for_each(|x| h.write_usize(x));
    match n {
        Node::BoolConst(v) => ids(&mut std::iter::once(usize::from(*v))),
        Node::RealConst(v) => h.write_u64(v.to_bits()),
        Node::BoolVar(s) | Node::RealVar(s) => s.hash(&mut h),
        Node::Not(x) => ids(&mut std::iter::once(x.id())),
        Node::And(_) | Node::Or(_) | Node::Add(_) => {}
        Node::Neg(x) => ids(&mut std::iter::once(x.id())),
        Node::Implies(a, c) | Node::Iff(a, c) => ids(&mut [a.id(), c.id()].into_iter()),
        Node::IteB(c, t, e) => ids(&mut [c.id(), t.id(), e.id()].into_iter()),
        Node::IteR(c, t, e) => ids(&mut [c.id(), t.id(), e.id()].into_iter()),
        Node::Mul(a, c) | Node::Div(a, c) | Node::EqR(a, c) | Node::Lt(a, c) | Node::Le(a, c) => {
            ids(&mut [a.id(), c.id()].into_iter())
        }
    }
    h.finish()
}

#[derive(Clone, Copy)]
enum NaryTag {
    And = 1,
    Or = 2,
    Add = 3,
}

/// [`shape_hash`] of an n-ary node, from its children as they are
/// gathered (see [`nary_b`]).
fn nary_hash(tag: NaryTag, ids: impl Iterator<Item = usize>) -> u64 {
    use std::hash::Hasher;
    let mut h = Fx::default();
    h.write_u8(tag as u8);
    ids.for_each(|x| h.write_usize(x));
    h.finish()
}

/// Whether two nodes have one shape: the same constructor, the same
/// constant (by its bits: `0.0` and `-0.0` are two terms) or name, and
/// the same children by identity.
fn same_shape(a: &Node, b: &Node) -> bool {
    match (a, b) {
        (Node::BoolConst(x), Node::BoolConst(y)) => x == y,
        (Node::RealConst(x), Node::RealConst(y)) => x.to_bits() == y.to_bits(),
        (Node::BoolVar(x), Node::BoolVar(y)) | (Node::RealVar(x), Node::RealVar(y)) => x == y,
        (Node::Not(x), Node::Not(y)) => same(x, y),
        (Node::And(xs), Node::And(ys)) | (Node::Or(xs), Node::Or(ys)) => same_list(xs, ys),
        (Node::Add(xs), Node::Add(ys)) => same_list(xs, ys),
        (Node::Neg(x), Node::Neg(y)) => same(x, y),
        (Node::Implies(a, c), Node::Implies(x, y)) | (Node::Iff(a, c), Node::Iff(x, y)) => {
            same(a, x) && same(c, y)
        }
        (Node::IteB(c, t, e), Node::IteB(x, y, z)) => same(c, x) && same(t, y) && same(e, z),
        (Node::IteR(c, t, e), Node::IteR(x, y, z)) => same(c, x) && same(t, y) && same(e, z),
        (Node::Mul(a, c), Node::Mul(x, y))
        | (Node::Div(a, c), Node::Div(x, y))
        | (Node::EqR(a, c), Node::EqR(x, y))
        | (Node::Lt(a, c), Node::Lt(x, y))
        | (Node::Le(a, c), Node::Le(x, y)) => same(a, x) && same(c, y),
        _ => false,
    }
}

/// The terms made on this thread, by shape (hash-consing): a term built
/// twice — the plan's ideal placement and the code's, say — is one node,
/// so `t = t`, `t − t` and `t ≤ t` fold as they are built. Entries are
/// weak, with their shape's hash: a live entry's node keeps its children
/// alive, so the identities its hash was made of are still theirs; dead
/// entries are swept when the table has doubled since the last sweep.
struct Interner {
    nodes: hashbrown::HashTable<(u64, std::rc::Weak<Node>)>,
    sweep_at: usize,
    /// While a [`KeepAlive`] lives: every node made since, held so that none
    /// dies before it ends (a term dropped and made again is found, not
    /// allocated again).
    kept: Option<Vec<Rc<Node>>>,
}

thread_local! {
    static INTERNER: std::cell::RefCell<Interner> = const {
        std::cell::RefCell::new(Interner {
            nodes: hashbrown::HashTable::new(),
            sweep_at: 1 << 12,
            kept: None,
        })
    };
}

/// A scope in which no term made on this thread dies: the verification of
/// one file builds many terms, drops them and builds them again (the same
/// relation for the next step, the same bound in each case of a split), and
/// within the scope each is allocated once. The terms are released when the
/// guard is dropped, newest first (so that each release frees one node and
/// none cascades down a long chain). A scope inside another adds nothing.
pub struct KeepAlive {
    outermost: bool,
}

impl KeepAlive {
    /// Keep every term made on this thread alive until the guard is
    /// dropped.
    pub fn new() -> KeepAlive {
        let outermost = INTERNER
            .try_with(|cell| match cell.try_borrow_mut() {
                Ok(mut table) if table.kept.is_none() => {
                    table.kept = Some(Vec::new());
                    true
                }
                _ => false,
            })
            .unwrap_or(false);
        KeepAlive { outermost }
    }
}

impl Default for KeepAlive {
    fn default() -> Self {
        KeepAlive::new()
    }
}

impl Drop for KeepAlive {
    fn drop(&mut self) {
        if !self.outermost {
            return;
        }
        let kept = INTERNER
            .try_with(|cell| cell.try_borrow_mut().ok().and_then(|mut t| t.kept.take()))
            .ok()
            .flatten();
        if let Some(mut kept) = kept {
            while kept.pop().is_some() {}
        }
        let _ = INTERNER.try_with(|cell| {
            if let Ok(mut table) = cell.try_borrow_mut() {
                table.nodes.retain(|(_, w)| w.strong_count() > 0);
                table.sweep_at = (2 * table.nodes.len()).max(1 << 12);
            }
        });
    }
}

fn intern(n: Node) -> Rc<Node> {
    let hash = shape_hash(&n);
    lookup(hash, |m| same_shape(m, &n)).unwrap_or_else(|| insert(hash, n))
}

/// The live node of this hash that `is` accepts, if any.
fn lookup(hash: u64, is: impl Fn(&Node) -> bool) -> Option<Rc<Node>> {
    INTERNER
        .try_with(|cell| {
            let table = cell.try_borrow().ok()?;
            let mut live = None;
            table.nodes.find(hash, |(h, w)| {
                *h == hash
                    && match w.upgrade() {
                        Some(node) if is(&node) => {
                            live = Some(node);
                            true
                        }
                        _ => false,
                    }
            });
            live
        })
        .ok()
        .flatten()
}

/// `n`, a node not in the table, shared from now on.
fn insert(hash: u64, n: Node) -> Rc<Node> {
    let node = Rc::new(n);
    // Not shared when the thread is being torn down: the same term.
    let _ = INTERNER.try_with(|cell| {
        if let Ok(mut table) = cell.try_borrow_mut() {
            let entry = (hash, Rc::downgrade(&node));
            // A dead entry of this hash gives its place (a term made,
            // dropped and made again is met once, not once per making).
            match table
                .nodes
                .find_mut(hash, |(h, w)| *h == hash && w.strong_count() == 0)
            {
                Some(dead) => *dead = entry,
                None => {
                    table.nodes.insert_unique(hash, entry, |(h, _)| *h);
                }
            }
            if let Some(kept) = &mut table.kept {
                kept.push(node.clone());
            }
            if table.nodes.len() >= table.sweep_at {
                table.nodes.retain(|(_, w)| w.strong_count() > 0);
                table.sweep_at = (2 * table.nodes.len()).max(1 << 12);
            }
        }
    });
    node
}

impl B {
    /// The term's top node.
    pub fn node(&self) -> &Node {
        &self.0
    }

    /// The value of a constant term; `None` for any other term.
    pub fn constant(&self) -> Option<bool> {
        match *self.0 {
            Node::BoolConst(v) => Some(v),
            _ => None,
        }
    }

    /// Identity of the shared node, for memo tables.
    pub fn id(&self) -> usize {
        Rc::as_ptr(&self.0) as usize
    }
}

impl R {
    /// The term's top node.
    pub fn node(&self) -> &Node {
        &self.0
    }

    /// The value of a constant term; `None` for any other term.
    pub fn constant(&self) -> Option<f64> {
        match *self.0 {
            Node::RealConst(v) => Some(v),
            _ => None,
        }
    }

    /// Identity of the shared node, for memo tables.
    pub fn id(&self) -> usize {
        Rc::as_ptr(&self.0) as usize
    }
}

// ------------------------------------------------------------------ constructors

/// The constant true.
pub fn tt() -> B {
    b(Node::BoolConst(true))
}

/// The constant false.
pub fn ff() -> B {
    b(Node::BoolConst(false))
}

/// The truth constant `v`.
pub fn bool_const(v: bool) -> B {
    b(Node::BoolConst(v))
}

/// The Boolean variable `name`.
pub fn bool_var(name: impl Into<String>) -> B {
    b(Node::BoolVar(name.into()))
}

/// The real constant `v`.
pub fn real(v: f64) -> R {
    r(Node::RealConst(v))
}

/// The real variable `name`.
pub fn real_var(name: impl Into<String>) -> R {
    r(Node::RealVar(name.into()))
}

/// `¬x`: a constant is negated and a double negation removed.
pub fn not(x: B) -> B {
    match x.node() {
        Node::BoolConst(v) => bool_const(!v),
        Node::Not(inner) => inner.clone(),
        _ => b(Node::Not(x)),
    }
}

/// The conjunction of `xs`: nested conjunctions are flattened and `true` dropped; it is
/// `false` when one of them is, `true` when none is left, and the one left when one is.
pub fn and(xs: impl IntoIterator<Item = B>) -> B {
    let mut out: Children<B> = Children::new();
    for x in xs {
        match x.node() {
            Node::BoolConst(true) => {}
            Node::BoolConst(false) => return ff(),
            Node::And(inner) => out.extend(inner.iter().cloned()),
            _ => out.push(x),
        }
    }
    match out.len() {
        0 => tt(),
        1 => out.pop().unwrap_or_else(tt),
        _ => nary_b(false, out),
    }
}

/// The disjunction of `xs`: nested disjunctions are flattened and `false` dropped; it is
/// `true` when one of them is, `false` when none is left, and the one left when one is.
pub fn or(xs: impl IntoIterator<Item = B>) -> B {
    let mut out: Children<B> = Children::new();
    for x in xs {
        match x.node() {
            Node::BoolConst(false) => {}
            Node::BoolConst(true) => return tt(),
            Node::Or(inner) => out.extend(inner.iter().cloned()),
            _ => out.push(x),
        }
    }
    match out.len() {
        0 => ff(),
        1 => out.pop().unwrap_or_else(ff),
        _ => nary_b(true, out),
    }
}

/// `a → c`, folded when either side is a constant.
pub fn implies(a: B, c: B) -> B {
    match (a.constant(), c.constant()) {
        (Some(false), _) | (_, Some(true)) => tt(),
        (Some(true), _) => c,
        (_, Some(false)) => not(a),
        _ => b(Node::Implies(a, c)),
    }
}

/// `a ↔ c`, folded when either side is a constant.
pub fn iff(a: B, c: B) -> B {
    match (a.constant(), c.constant()) {
        (Some(x), Some(y)) => bool_const(x == y),
        (Some(true), _) => c,
        (_, Some(true)) => a,
        (Some(false), _) => not(c),
        (_, Some(false)) => not(a),
        _ => b(Node::Iff(a, c)),
    }
}

/// If `c` then `t` else `e`, truth-valued; folded when `c` is a constant, when `t` and `e`
/// are one node, and to `c` or `¬c` when they are the constants `true` and `false`.
pub fn ite_b(c: B, t: B, e: B) -> B {
    match c.constant() {
        Some(true) => t,
        Some(false) => e,
        None if t.id() == e.id() => t,
        None => match (t.constant(), e.constant()) {
            (Some(true), Some(false)) => c,
            (Some(false), Some(true)) => not(c),
            _ => b(Node::IteB(c, t, e)),
        },
    }
}

/// If `c` then `t` else `e`, real-valued; folded when `c` is a constant and when `t` and `e`
/// are one node or equal constants.
pub fn ite_r(c: B, t: R, e: R) -> R {
    match c.constant() {
        Some(true) => t,
        Some(false) => e,
        None if t.id() == e.id() => t,
        None => match (t.constant(), e.constant()) {
            (Some(x), Some(y)) if x == y => t,
            _ => r(Node::IteR(c, t, e)),
        },
    }
}

/// The sum of `xs`: nested sums flattened and the constants added into one, last; outside
/// [`plain`] also negated sums flattened, `t` and `−t` cancelled and variables ordered by name.
pub fn add(xs: impl IntoIterator<Item = R>) -> R {
    let fold = folding();
    let mut konst = 0.0;
    let mut out: Children<R> = Children::new();
    for x in xs {
        match x.node() {
            Node::RealConst(v) => konst += v,
            Node::Add(inner) => {
                for y in inner {
                    match y.constant() {
                        Some(v) => konst += v,
                        None => out.push(y.clone()),
                    }
                }
            }
            // −(a + b) is −a − b (negation is exact in floats too); its
            // constant joins the others, in floats, as a nested sum's does.
            Node::Neg(inner) if fold && matches!(inner.node(), Node::Add(_)) => {
                if let Node::Add(ys) = inner.node() {
                    for y in ys {
                        match y.constant() {
                            Some(v) => konst -= v,
                            None => out.push(neg(y.clone())),
                        }
                    }
                }
            }
            _ => out.push(x),
        }
    }
    if fold {
        cancel(&mut out);
        order(&mut out);
    }
    if konst != 0.0 || out.is_empty() {
        out.push(real(konst));
    }
    if out.len() == 1 {
        return out.pop().unwrap_or_else(|| real(0.0));
    }
    nary_r(out)
}

/// What a summand adds, up to its sign: the same variable (by name) or the
/// same shared node is the same atom.
fn atom_of(t: &R) -> (bool, AtomKey<'_>) {
    let (negative, atom) = match t.node() {
        Node::Neg(inner) => (true, inner),
        _ => (false, t),
    };
    let key = match atom.node() {
        Node::RealVar(name) => AtomKey::Var(name.as_str()),
        _ => AtomKey::Node(atom.id()),
    };
    (negative, key)
}

#[derive(PartialEq, Eq)]
enum AtomKey<'a> {
    Var(&'a str),
    Node(usize),
}

/// Variables first, by name (a negated one right after the same name
/// unnegated), then every other summand in the order it came: so that
/// `a − b` is one term however it was written (`−(b − a)`, `a + (−b)`),
/// and the order is the same in every run.
fn order(out: &mut [R]) {
    fn key(t: &R) -> (u8, Option<&str>, bool) {
        match atom_of(t) {
            (negative, AtomKey::Var(name)) => (0, Some(name), negative),
            (_, AtomKey::Node(_)) => (1, None, false),
        }
    }
    out.sort_by(|a, b| key(a).cmp(&key(b)));
}

/// Drop each pair of summands `t` and `−t` (exact: `t − t` is 0), keeping
/// the order of the others. A sum has a few terms: the quadratic scan is
/// cheaper than a map, and the dropped ones are marked in a word when
/// there are at most 64.
fn cancel(out: &mut Children<R>) {
    fn drop_marked(out: &mut Children<R>, gone: &impl Marks) {
        let mut i = 0;
        out.retain(|_| {
            let keep = !gone.gone(i);
            i += 1;
            keep
        });
    }
    if out.len() < 2 {
        return;
    }
    if out.len() > 64 {
        let mut gone = vec![false; out.len()];
        pair_off(out, &mut gone);
        drop_marked(out, &gone);
    } else {
        let mut gone = 0u64;
        pair_off(out, &mut gone);
        if gone != 0 {
            drop_marked(out, &gone);
        }
    }
}

/// Which summands [`cancel`] drops.
trait Marks {
    fn gone(&self, i: usize) -> bool;
    fn mark(&mut self, i: usize);
}

/// At most 64 summands, one bit each.
impl Marks for u64 {
    fn gone(&self, i: usize) -> bool {
        self & (1 << i) != 0
    }

    fn mark(&mut self, i: usize) {
        *self |= 1 << i;
    }
}

impl Marks for Vec<bool> {
    fn gone(&self, i: usize) -> bool {
        self.get(i).copied().unwrap_or(true)
    }

    fn mark(&mut self, i: usize) {
        if let Some(g) = self.get_mut(i) {
            *g = true;
        }
    }
}

/// Mark each summand of `out` that cancels a later one, and that one:
/// the first unmarked partner of the opposite sign and the same atom.
fn pair_off(out: &[R], gone: &mut impl Marks) {
    for (i, a) in out.iter().enumerate() {
        if gone.gone(i) {
            continue;
        }
        let (si, ki) = atom_of(a);
        let partner = out.iter().enumerate().skip(i + 1).find(|(j, b)| {
            !gone.gone(*j) && {
                let (sj, kj) = atom_of(b);
                sj != si && kj == ki
            }
        });
        if let Some((j, _)) = partner {
            gone.mark(i);
            gone.mark(j);
        }
    }
}

/// `−x`: a constant is negated, a double negation removed, and outside [`plain`] a sum
/// negated summand by summand.
pub fn neg(x: R) -> R {
    match x.node() {
        Node::RealConst(v) => real(-v),
        Node::Neg(inner) => inner.clone(),
        // −(a + b) is −a − b, a sum like any other (see `add`).
        Node::Add(xs) if folding() => add(xs.iter().map(|y| neg(y.clone()))),
        _ => r(Node::Neg(x)),
    }
}

/// `a − c`, as the sum of `a` and `−c`.
pub fn sub(a: R, c: R) -> R {
    add([a, neg(c)])
}

/// `a · c`, folded when both are constants or either is the constant 1 or 0.
pub fn mul(a: R, c: R) -> R {
    match (a.constant(), c.constant()) {
        (Some(x), Some(y)) => real(x * y),
        (Some(1.0), _) => c,
        (_, Some(1.0)) => a,
        (Some(z), _) | (_, Some(z)) if z == 0.0 => real(0.0),
        _ => r(Node::Mul(a, c)),
    }
}

/// `a / c`, folded when both are constants (`c` not 0) or `c` is the constant 1.
pub fn div(a: R, c: R) -> R {
    match (a.constant(), c.constant()) {
        (Some(x), Some(y)) if y != 0.0 => real(x / y),
        (_, Some(1.0)) => a,
        _ => r(Node::Div(a, c)),
    }
}

/// `a = c` of reals: `true` when both are one node, folded when both are constants.
pub fn eq(a: R, c: R) -> B {
    match (a.constant(), c.constant()) {
        (Some(x), Some(y)) => bool_const(x == y),
        _ if a.id() == c.id() => tt(),
        _ => b(Node::EqR(a, c)),
    }
}

/// `x` when `t` is `abs(x)` as [`abs`] builds it.
fn abs_arg(t: &R) -> Option<R> {
    match t.node() {
        Node::IteR(cond, x, nx) => match (cond.node(), nx.node()) {
            (Node::Le(zero, y), Node::Neg(z))
                if zero.constant() == Some(0.0) && y.id() == x.id() && z.id() == x.id() =>
            {
                Some(x.clone())
            }
            _ => None,
        },
        _ => None,
    }
}

/// Comparisons with `abs` become linear without case splits: `|x| ≤ c` is
/// `x ≤ c ∧ −x ≤ c`, and `c ≤ |x|` is `c ≤ x ∨ c ≤ −x` (the solver then
/// has no if-then-else to split on).
fn cmp_abs(a: &R, c: &R, strict: bool) -> Option<B> {
    let op = |l: R, r: R| if strict { lt(l, r) } else { le(l, r) };
    if let Some(x) = abs_arg(a) {
        return Some(and([op(x.clone(), c.clone()), op(neg(x), c.clone())]));
    }
    if let Some(x) = abs_arg(c) {
        return Some(or([op(a.clone(), x.clone()), op(a.clone(), neg(x))]));
    }
    None
}

/// `a < c`: linear when a side is an [`abs`] (see `cmp_abs`), folded when both are
/// constants, `false` when both are one node.
pub fn lt(a: R, c: R) -> B {
    if let Some(b) = cmp_abs(&a, &c, true) {
        return b;
    }
    match (a.constant(), c.constant()) {
        (Some(x), Some(y)) => bool_const(x < y),
        _ if a.id() == c.id() => ff(),
        _ => b(Node::Lt(a, c)),
    }
}

/// `a ≤ c`: linear when a side is an [`abs`] (see `cmp_abs`), folded when both are
/// constants, `true` when both are one node.
pub fn le(a: R, c: R) -> B {
    if let Some(b) = cmp_abs(&a, &c, false) {
        return b;
    }
    match (a.constant(), c.constant()) {
        (Some(x), Some(y)) => bool_const(x <= y),
        _ if a.id() == c.id() => tt(),
        _ => b(Node::Le(a, c)),
    }
}

/// `a > c`, as `c < a` ([`lt`]).
pub fn gt(a: R, c: R) -> B {
    lt(c, a)
}

/// `a ≥ c`, as `c ≤ a` ([`le`]).
pub fn ge(a: R, c: R) -> B {
    le(c, a)
}

/// `|x|`, as `if 0 ≤ x then x else −x` (the form [`lt`] and [`le`] recognise); folded
/// for a constant.
pub fn abs(x: R) -> R {
    match x.constant() {
        Some(v) => real(v.abs()),
        // Built directly (not through `ite_r`/`ge`), so that `abs_arg` can
        // recognise it.
        // The negation as a node of its own (not `neg`, which would
        // distribute it over a sum), for the same reason.
        None => r(Node::IteR(
            b(Node::Le(real(0.0), x.clone())),
            x.clone(),
            r(Node::Neg(x)),
        )),
    }
}

/// `|x| < c` (`strict`) or `|x| ≤ c`: the very term [`lt`] or [`le`] makes
/// of `abs(x)` and `c`, without building `|x|` itself, which the comparison
/// takes apart at once (nothing would keep it).
pub fn abs_below(x: R, c: R, strict: bool) -> B {
    let op = |l: R, r: R| if strict { lt(l, r) } else { le(l, r) };
    if x.constant().is_some() {
        return op(abs(x), c);
    }
    and([op(x.clone(), c.clone()), op(neg(x), c)])
}

/// The smaller of `a` and `c`: `if a ≤ c then a else c`.
pub fn min(a: R, c: R) -> R {
    ite_r(le(a.clone(), c.clone()), a, c)
}

/// The larger of `a` and `c`: `if a ≥ c then a else c`.
pub fn max(a: R, c: R) -> R {
    ite_r(ge(a.clone(), c.clone()), a, c)
}

// ------------------------------------------------------------------ assumptions

/// What asserted formulas say of the atoms in them, read off their
/// conjunctive structure: an asserted `a ∧ b` asserts `a` and `b`, `¬a`
/// makes `a` false, `¬(a ∨ b)` both false, `¬(a ∧ b ∧ …)` that
/// conjunction false. [`Facts::simplify`] rewrites a formula with them: in
/// every model of the assertions the result has the formula's value, so
/// the formula and the assertions are unsatisfiable together exactly when
/// the result and the assertions are. The facts keep their nodes alive, so
/// the ids they are keyed by stay theirs.
#[derive(Default)]
pub struct Facts {
    truths: FxMap<usize, (B, bool)>,
    /// Conjunctions known false, by their conjuncts: a conjunction whose
    /// conjuncts imply each of them is false too.
    false_ands: Vec<(B, Vec<Bound>)>,
    /// The false conjunctions with a conjunct on each key, for the lookup.
    by_key: FxMap<usize, Vec<usize>>,
    /// The bounds of the conjunctions looked up (by node): every case
    /// looks up the same conjunctions.
    bounds: BoundCache,
    /// What [`Facts::assert`] changed, newest last, so that a case's facts
    /// are taken back when the case is done ([`Facts::undo`]).
    trail: Vec<Undo>,
}

/// One change to [`Facts`], as it is taken back.
enum Undo {
    /// The truth of this node was this before (or there was none).
    Truth(usize, Option<(B, bool)>),
    /// A false conjunction was listed under this key.
    Key(usize),
    /// A false conjunction was added.
    FalseAnd,
}

/// Conjunctions' bounds by node id (the node kept alive beside them).
type BoundCache = std::cell::RefCell<FxMap<usize, (B, std::rc::Rc<[Bound]>)>>;

/// A conjunct as [`Facts`] compares them: `e + k < c` or `e + k ≤ c` for
/// constants `k` and `c`, as `e` against `c − k` exactly (keyed by `e`, the
/// shared node of the sum's other summands, kept alive here); any other
/// formula by itself.
#[derive(Clone)]
enum Bound {
    Below { e: R, c: Rat, strict: bool },
    Other(B),
}

impl Bound {
    fn of(t: &B) -> Bound {
        let (Node::Lt(lhs, rhs) | Node::Le(lhs, rhs)) = t.node() else {
            return Bound::Other(t.clone());
        };
        let strict = matches!(t.node(), Node::Lt(..));
        let below = || -> Option<Bound> {
            let c = Rat::from_f64(rhs.constant()?)?;
            // A sum's constant, if any, is its last summand (`add`).
            let (e, c) = match lhs.node() {
                Node::Add(xs) => match xs.split_last() {
                    Some((last, rest)) if last.constant().is_some() => {
                        let k = Rat::from_f64(last.constant()?)?;
                        (add(rest.iter().cloned()), c.add(k.neg())?)
                    }
                    _ => (lhs.clone(), c),
                },
                _ => (lhs.clone(), c),
            };
            Some(Bound::Below { e, c, strict })
        };
        below().unwrap_or_else(|| Bound::Other(t.clone()))
    }

    fn key(&self) -> usize {
        match self {
            Bound::Below { e, .. } => e.id(),
            Bound::Other(t) => t.id(),
        }
    }

    /// Whether `self` implies `other`: the same formula, or the same `e`
    /// bounded at least as tightly (`e ≤ 0.05` implies `e < 0.1`).
    fn implies(&self, other: &Bound) -> bool {
        match (self, other) {
            (Bound::Other(a), Bound::Other(b)) => a.id() == b.id(),
            (
                Bound::Below { e, c, strict },
                Bound::Below {
                    e: e2,
                    c: c2,
                    strict: strict2,
                },
            ) => {
                e.id() == e2.id()
                    && match c2.cmp_exact(*c) {
                        Some(std::cmp::Ordering::Greater) => true,
                        Some(std::cmp::Ordering::Equal) => *strict || !*strict2,
                        _ => false,
                    }
            }
            _ => false,
        }
    }
}

/// The value of the comparison `op` of `x` and `y` when it is the same
/// whichever branch each if-then-else takes: both sides constants, or
/// if-then-else trees with constants at their leaves (`max` and `min` of
/// constant heights, for instance), at most [`LEAVES`] of them on a side.
/// Every value a side can take is one of its leaves, so a comparison that
/// folds to one value for every pair of leaves has that value. `None` when
/// a side has another leaf, too many, or the values differ.
fn same_at_every_leaf(x: &R, y: &R, op: &impl Fn(R, R) -> B) -> Option<bool> {
    fn leaves(t: &R, out: &mut Vec<R>) -> bool {
        match t.node() {
            Node::RealConst(_) if out.len() < LEAVES => {
                out.push(t.clone());
                true
            }
            Node::IteR(_, a, c) => leaves(a, out) && leaves(c, out),
            _ => false,
        }
    }
    if !matches!(x.node(), Node::IteR(..)) && !matches!(y.node(), Node::IteR(..)) {
        return None;
    }
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    if !leaves(x, &mut xs) || !leaves(y, &mut ys) {
        return None;
    }
    let mut value = None;
    for a in &xs {
        for c in &ys {
            let v = op(a.clone(), c.clone()).constant()?;
            if *value.get_or_insert(v) != v {
                return None;
            }
        }
    }
    value
}

/// The most leaves [`same_at_every_leaf`] looks at on one side.
const LEAVES: usize = 8;

/// `x = y`, `x < y` or `x ≤ y`: the comparison `t` is (`≤` for any other
/// term), of other sides.
fn compare_like(t: &B, x: R, y: R) -> B {
    match t.node() {
        Node::EqR(..) => eq(x, y),
        Node::Lt(..) => lt(x, y),
        _ => le(x, y),
    }
}

/// The condition of the first if-then-else in `t` (depth first), if any.
fn ite_condition(t: &B) -> Option<B> {
    fn in_b(t: &B) -> Option<B> {
        match t.node() {
            Node::IteB(c, ..) => Some(c.clone()),
            Node::Not(x) => in_b(x),
            Node::And(xs) | Node::Or(xs) => xs.iter().find_map(in_b),
            Node::Implies(a, c) | Node::Iff(a, c) => in_b(a).or_else(|| in_b(c)),
            Node::EqR(a, c) | Node::Lt(a, c) | Node::Le(a, c) => in_r(a).or_else(|| in_r(c)),
            _ => None,
        }
    }
    fn in_r(t: &R) -> Option<B> {
        match t.node() {
            Node::IteR(c, ..) => Some(c.clone()),
            Node::Add(xs) => xs.iter().find_map(in_r),
            Node::Neg(x) => in_r(x),
            Node::Mul(a, c) | Node::Div(a, c) => in_r(a).or_else(|| in_r(c)),
            _ => None,
        }
    }
    in_b(t)
}

impl Facts {
    /// Take `t` as true.
    pub fn assert(&mut self, t: &B) {
        match t.node() {
            Node::BoolConst(_) => {}
            Node::And(xs) => xs.iter().for_each(|x| self.assert(x)),
            Node::Not(x) => match x.node() {
                Node::BoolConst(_) => {}
                Node::Or(ys) => ys.iter().for_each(|y| self.assert(&not(y.clone()))),
                Node::And(ys) => {
                    let bounds: Vec<Bound> = ys.iter().map(Bound::of).collect();
                    let at = self.false_ands.len();
                    for b in &bounds {
                        let list = self.by_key.entry(b.key()).or_default();
                        if list.last() != Some(&at) {
                            list.push(at);
                            self.trail.push(Undo::Key(b.key()));
                        }
                    }
                    self.false_ands.push((x.clone(), bounds));
                    self.trail.push(Undo::FalseAnd);
                }
                _ => self.set(x, false),
            },
            _ => self.set(t, true),
        }
    }

    /// Take the atom `t` as `value`.
    fn set(&mut self, t: &B, value: bool) {
        let before = self.truths.insert(t.id(), (t.clone(), value));
        self.trail.push(Undo::Truth(t.id(), before));
    }

    /// Take back what was asserted since the trail was `mark` long.
    fn undo(&mut self, mark: usize) {
        while self.trail.len() > mark {
            match self.trail.pop() {
                Some(Undo::Truth(id, Some(before))) => {
                    self.truths.insert(id, before);
                }
                Some(Undo::Truth(id, None)) => {
                    self.truths.remove(&id);
                }
                Some(Undo::Key(key)) => {
                    if let Some(list) = self.by_key.get_mut(&key) {
                        list.pop();
                    }
                }
                Some(Undo::FalseAnd) => {
                    self.false_ands.pop();
                }
                None => break,
            }
        }
    }

    /// Whether the conjunction of `query` is false in every model of the
    /// facts and of the disjunctions `cases` (asserted too), decided by
    /// cases: one disjunction at a time, each of its disjuncts taken as a
    /// fact in turn; then the condition of an if-then-else left in the
    /// query, true and false in turn. In each case the query is simplified
    /// under the facts with the case added (a model of all the assertions
    /// is in one of the cases, so the query is false in it if it is false
    /// in every case). At most `budget` cases are tried; `false` means "not
    /// shown", never "satisfiable". `query` is left simplified under the
    /// facts themselves ([`Facts::simplify`]), which is what a solver is
    /// then asked (not when the facts contradict each other: no model has
    /// them, and the query is false in every one). The facts are as they
    /// were when it returns.
    pub fn false_in_every_case(
        &mut self,
        query: &mut [B],
        cases: &[B],
        budget: &mut usize,
    ) -> bool {
        if self.contradictory() {
            return true;
        }
        for q in query.iter_mut() {
            *q = self.simplify(q);
        }
        self.false_by_cases(query, cases, budget)
    }

    /// [`Facts::false_in_every_case`] of a query already simplified under
    /// these facts.
    fn false_by_cases(&mut self, query: &[B], cases: &[B], budget: &mut usize) -> bool {
        if query.iter().any(|q| q.constant() == Some(false)) {
            return true;
        }
        let (branches, rest): (Vec<B>, &[B]) = match cases.split_first() {
            Some((first, rest)) => {
                let Node::Or(disjuncts) = first.node() else {
                    return self.false_by_cases(query, rest, budget);
                };
                let branches: Vec<B> = disjuncts.iter().map(|d| self.simplify(d)).collect();
                // A disjunct the facts make true holds in every model: its
                // case is every model, and taking it tells nothing new.
                if branches.iter().any(|d| d.constant() == Some(true)) {
                    return self.false_by_cases(query, rest, budget);
                }
                (branches, rest)
            }
            // Not skipped when the facts decide the condition: the query
            // may keep it (as simplified before), and each case taken
            // spends budget, so the split ends.
            None => match query.iter().find_map(ite_condition) {
                Some(c) => {
                    let c = self.simplify(&c);
                    (vec![c.clone(), not(c)], &[])
                }
                None => return false,
            },
        };
        branches.iter().all(|d| {
            // A case the facts rule out has no model.
            if d.constant() == Some(false) {
                return true;
            }
            if *budget == 0 {
                return false;
            }
            *budget -= 1;
            let mark = self.trail.len();
            self.assert(d);
            let shown = self.false_in_every_case(&mut query.to_vec(), rest, budget);
            self.undo(mark);
            shown
        })
    }

    /// Whether the facts contradict each other: a comparison taken as true
    /// (or false) whose sides, simplified under the facts, compare the other
    /// way (a height taken as at least 0.054 that the other facts make 0).
    /// Then no model has them all, and a query is false in every one. The
    /// facts are taken in turn, so one taken early is not simplified by
    /// those after it: asked each time a case is taken, before the case is
    /// split any further.
    fn contradictory(&self) -> bool {
        let mut memo = Rewrite::default();
        self.truths.values().any(|(t, v)| {
            let (Node::EqR(a, c) | Node::Lt(a, c) | Node::Le(a, c)) = t.node() else {
                return false;
            };
            let op = |x: R, y: R| compare_like(t, x, y);
            let (x, y) = (self.real(a, &mut memo), self.real(c, &mut memo));
            let value = same_at_every_leaf(&x, &y, &op).or_else(|| op(x, y).constant());
            value == Some(!*v)
        })
    }

    /// `t` with what the facts decide replaced by its value, and folded.
    pub fn simplify(&self, t: &B) -> B {
        let mut memo = Rewrite::default();
        self.bool(t, &mut memo)
    }

    fn bool(&self, t: &B, m: &mut Rewrite) -> B {
        if let Some(v) = self.truths.get(&t.id()).map(|(_, v)| *v) {
            return bool_const(v);
        }
        if let Some((_, done)) = m.bools.get(&t.id()) {
            return done.clone();
        }
        let out = match t.node() {
            Node::BoolConst(_) | Node::BoolVar(_) => t.clone(),
            Node::Not(x) => {
                let y = self.bool(x, m);
                keep_or(t, same(&y, x), || not(y))
            }
            Node::And(xs) => {
                if self.refutes(t, xs) {
                    ff()
                } else {
                    match self.bools(xs, m) {
                        Some(ys) => and(ys),
                        None => t.clone(),
                    }
                }
            }
            Node::Or(xs) => match self.bools(xs, m) {
                Some(ys) => or(ys),
                None => t.clone(),
            },
            Node::Implies(a, c) | Node::Iff(a, c) => {
                let (x, y) = (self.bool(a, m), self.bool(c, m));
                keep_or(t, same(&x, a) && same(&y, c), || match t.node() {
                    Node::Implies(..) => implies(x, y),
                    _ => iff(x, y),
                })
            }
            Node::IteB(c, x, y) => {
                let (c2, x2, y2) = (self.bool(c, m), self.bool(x, m), self.bool(y, m));
                let unchanged = same(&c2, c) && same(&x2, x) && same(&y2, y);
                keep_or(t, unchanged, || ite_b(c2, x2, y2))
            }
            Node::EqR(a, c) | Node::Lt(a, c) | Node::Le(a, c) => {
                let (x, y) = (self.real(a, m), self.real(c, m));
                let op = |x: R, y: R| compare_like(t, x, y);
                match same_at_every_leaf(&x, &y, &op) {
                    Some(v) => bool_const(v),
                    None => keep_or(t, same(&x, a) && same(&y, c), || op(x, y)),
                }
            }
            _ => t.clone(),
        };
        m.bools.insert(t.id(), (t.clone(), out.clone()));
        out
    }

    /// The rewritten `xs`, or `None` when each is itself: then the node
    /// that holds them is unchanged and need not be built again.
    fn bools(&self, xs: &[B], m: &mut Rewrite) -> Option<Vec<B>> {
        let mut out: Option<Vec<B>> = None;
        for (i, x) in xs.iter().enumerate() {
            let y = self.bool(x, m);
            match &mut out {
                Some(ys) => ys.push(y),
                None if same(&y, x) => {}
                None => {
                    let mut ys = Vec::with_capacity(xs.len());
                    ys.extend(xs.iter().take(i).cloned());
                    ys.push(y);
                    out = Some(ys);
                }
            }
        }
        out
    }

    /// Whether the conjunction of `xs` implies a conjunction known false.
    fn refutes(&self, t: &B, xs: &[B]) -> bool {
        let cached = self.bounds.borrow().get(&t.id()).map(|(_, b)| b.clone());
        let mine = cached.unwrap_or_else(|| {
            let b: std::rc::Rc<[Bound]> = xs.iter().map(Bound::of).collect();
            self.bounds
                .borrow_mut()
                .insert(t.id(), (t.clone(), b.clone()));
            b
        });
        let mut tried: Vec<usize> = Vec::new();
        for b in mine.iter() {
            for &k in self.by_key.get(&b.key()).map_or(&[][..], Vec::as_slice) {
                if tried.contains(&k) {
                    continue;
                }
                tried.push(k);
                let Some((_, conjuncts)) = self.false_ands.get(k) else {
                    continue;
                };
                if conjuncts.iter().all(|f| mine.iter().any(|m| m.implies(f))) {
                    return true;
                }
            }
        }
        false
    }

    fn real(&self, t: &R, m: &mut Rewrite) -> R {
        if let Some((_, done)) = m.reals.get(&t.id()) {
            return done.clone();
        }
        let out = match t.node() {
            Node::RealConst(_) | Node::RealVar(_) => t.clone(),
            Node::IteR(c, x, y) => {
                let (c2, x2, y2) = (self.bool(c, m), self.real(x, m), self.real(y, m));
                let unchanged = same(&c2, c) && same(&x2, x) && same(&y2, y);
                keep_or(t, unchanged, || ite_r(c2, x2, y2))
            }
            Node::Add(xs) => {
                let ys: Vec<R> = xs.iter().map(|x| self.real(x, m)).collect();
                keep_or(t, same_list(&ys, xs), || add(ys))
            }
            Node::Neg(x) => {
                let y = self.real(x, m);
                keep_or(t, same(&y, x), || neg(y))
            }
            Node::Mul(a, c) | Node::Div(a, c) => {
                let (x, y) = (self.real(a, m), self.real(c, m));
                keep_or(t, same(&x, a) && same(&y, c), || match t.node() {
                    Node::Mul(..) => mul(x, y),
                    _ => div(x, y),
                })
            }
            _ => t.clone(),
        };
        m.reals.insert(t.id(), (t.clone(), out.clone()));
        out
    }
}

/// `t` itself when its children all rewrote to themselves, else `rebuilt()`:
/// the smart constructors would build `t` again (its children are in their
/// built form), at the cost of a lookup.
fn keep_or<T: Clone>(t: &T, unchanged: bool, rebuilt: impl FnOnce() -> T) -> T {
    if unchanged {
        t.clone()
    } else {
        rebuilt()
    }
}

/// The rewritten nodes of one [`Facts::simplify`], keyed by the original
/// node (kept alive, so that its id stays its own).
#[derive(Default)]
struct Rewrite {
    bools: FxMap<usize, (B, B)>,
    reals: FxMap<usize, (R, R)>,
}

// ------------------------------------------------------------------ evaluation

/// Values of variables, as a model gives them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Assignment {
    /// Each real variable's value as a float, by name.
    pub reals: BTreeMap<String, f64>,
    /// Each Boolean variable's value, by name.
    pub bools: BTreeMap<String, bool>,
    /// The same reals as exact rationals, where the solver gave them so.
    pub exact: BTreeMap<String, Rat>,
}

/// Evaluate terms under an assignment (missing variables are 0 / false),
/// memoising shared nodes. Comparisons allow `tol` of rounding, since the
/// solver's exact rationals come back as floats.
///
/// INVARIANT: the memo tables keep the nodes they are keyed by alive, so a
/// node address is never reused for another term while they exist.
pub struct Evaluator<'a> {
    /// The values of the variables.
    pub assignment: &'a Assignment,
    /// The rounding a comparison allows: `a < c` holds when `a < c + tol`, `a ≤ c` when
    /// `a ≤ c + tol`, and `a = c` when they are at most `tol` apart.
    pub tol: f64,
    bools: FxMap<usize, (Rc<Node>, bool)>,
    reals: FxMap<usize, (Rc<Node>, f64)>,
}

impl<'a> Evaluator<'a> {
    /// An evaluator under `assignment` with tolerance `tol` and empty memo tables.
    pub fn new(assignment: &'a Assignment, tol: f64) -> Evaluator<'a> {
        Evaluator {
            assignment,
            tol,
            bools: Default::default(),
            reals: Default::default(),
        }
    }

    /// The truth value of `t` under the assignment, memoised.
    pub fn bool(&mut self, t: &B) -> bool {
        if let Some((_, v)) = self.bools.get(&t.id()) {
            return *v;
        }
        let v = match t.node() {
            Node::BoolConst(v) => *v,
            Node::BoolVar(n) => self.assignment.bools.get(n).copied().unwrap_or(false),
            Node::Not(x) => !self.bool(x),
            Node::And(xs) => xs.iter().all(|x| self.bool(x)),
            Node::Or(xs) => xs.iter().any(|x| self.bool(x)),
            Node::Implies(a, c) => !self.bool(a) || self.bool(c),
            Node::Iff(a, c) => self.bool(a) == self.bool(c),
            Node::IteB(c, x, y) => {
                if self.bool(c) {
                    self.bool(x)
                } else {
                    self.bool(y)
                }
            }
            Node::EqR(a, c) => (self.real(a) - self.real(c)).abs() <= self.tol,
            Node::Lt(a, c) => self.real(a) < self.real(c) + self.tol,
            Node::Le(a, c) => self.real(a) <= self.real(c) + self.tol,
            _ => false,
        };
        self.bools.insert(t.id(), (t.0.clone(), v));
        v
    }

    /// The value of `t` under the assignment, in floats, memoised.
    pub fn real(&mut self, t: &R) -> f64 {
        if let Some((_, v)) = self.reals.get(&t.id()) {
            return *v;
        }
        let v = match t.node() {
            Node::RealConst(v) => *v,
            Node::RealVar(n) => self.assignment.reals.get(n).copied().unwrap_or(0.0),
            Node::IteR(c, x, y) => {
                if self.bool(c) {
                    self.real(x)
                } else {
                    self.real(y)
                }
            }
            Node::Add(xs) => xs.iter().map(|x| self.real(x)).sum(),
            Node::Neg(x) => -self.real(x),
            Node::Mul(a, c) => self.real(a) * self.real(c),
            Node::Div(a, c) => self.real(a) / self.real(c),
            _ => 0.0,
        };
        self.reals.insert(t.id(), (t.0.clone(), v));
        v
    }
}

/// An exact rational with i128 parts (reduced, positive denominator); every
/// operation that would overflow gives `None`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Rat {
    /// The numerator; it carries the sign.
    pub num: i128,
    /// The denominator, always positive.
    pub den: i128,
}

fn gcd(a: i128, b: i128) -> i128 {
    let (mut a, mut b) = (a.abs(), b.abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a.max(1)
}

impl Rat {
    /// `num / den` reduced, the sign moved to the numerator; `None` when `den` is 0.
    pub fn new(num: i128, den: i128) -> Option<Rat> {
        if den == 0 {
            return None;
        }
        let g = gcd(num, den);
        let s = if den < 0 { -1 } else { 1 };
        Some(Rat {
            num: s * num / g,
            den: s * den / g,
        })
    }

    /// The shortest decimal that reads back as `v`, exactly. Remembered per
    /// thread by the float's bits: a scene's few constants are read again
    /// and again, and finding the digits formats the float.
    pub fn from_f64(v: f64) -> Option<Rat> {
        thread_local! {
            static DECIMALS: std::cell::RefCell<FxMap<u64, Option<Rat>>> =
                std::cell::RefCell::new(FxMap::default());
        }
        let known = DECIMALS
            .try_with(|m| m.try_borrow().ok()?.get(&v.to_bits()).copied())
            .ok()
            .flatten();
        if let Some(r) = known {
            return r;
        }
        let r = Rat::decimal_of(v);
        let _ = DECIMALS.try_with(|m| {
            if let Ok(mut m) = m.try_borrow_mut() {
                // A bound on what a long batch can leave here.
                if m.len() >= 1 << 16 {
                    m.clear();
                }
                m.insert(v.to_bits(), r);
            }
        });
        r
    }

    fn decimal_of(v: f64) -> Option<Rat> {
        if !v.is_finite() {
            return None;
        }
        let s = format!("{v}");
        let (neg, s) = match s.strip_prefix('-') {
            Some(r) => (true, r.to_string()),
            None => (false, s),
        };
        let (int, frac) = s.split_once('.').unwrap_or((s.as_str(), ""));
        let digits = format!("{int}{frac}");
        let num: i128 = digits.parse().ok()?;
        let den = 10i128.checked_pow(u32::try_from(frac.len()).ok()?)?;
        Rat::new(if neg { -num } else { num }, den)
    }

    pub(crate) fn add(self, o: Rat) -> Option<Rat> {
        let g = gcd(self.den, o.den);
        let den = (self.den / g).checked_mul(o.den)?;
        let num = self
            .num
            .checked_mul(o.den / g)?
            .checked_add(o.num.checked_mul(self.den / g)?)?;
        Rat::new(num, den)
    }

    pub(crate) fn mul(self, o: Rat) -> Option<Rat> {
        let g1 = gcd(self.num, o.den);
        let g2 = gcd(o.num, self.den);
        Rat::new(
            (self.num / g1).checked_mul(o.num / g2)?,
            (self.den / g2).checked_mul(o.den / g1)?,
        )
    }

    pub(crate) fn neg(self) -> Rat {
        Rat {
            num: -self.num,
            den: self.den,
        }
    }

    /// `self` against `o`, exactly (cross-multiplied: denominators are
    /// positive); `None` on overflow.
    fn cmp_exact(self, o: Rat) -> Option<std::cmp::Ordering> {
        if self.den == o.den {
            return Some(self.num.cmp(&o.num));
        }
        Some(
            self.num
                .checked_mul(o.den)?
                .cmp(&o.num.checked_mul(self.den)?),
        )
    }
}

/// Exact evaluation under an assignment of rationals, for re-checking a
/// solver's model without rounding. `None` when a value is missing or an
/// operation overflows: then the re-check cannot tell.
pub struct Exact<'a> {
    /// The values of the variables: a real's is its rational in `exact`, a Boolean's its
    /// value in `bools`.
    pub assignment: &'a Assignment,
    /// Keeps its keys' nodes alive, as [`Evaluator`] does.
    reals: FxMap<usize, (Rc<Node>, Option<Rat>)>,
    /// Shared truth values too: a formula is a DAG, and without this one a
    /// node reached along many paths is evaluated once per path.
    bools: FxMap<usize, (Rc<Node>, Option<bool>)>,
}

impl<'a> Exact<'a> {
    /// An exact evaluator under `assignment`, with empty memo tables.
    pub fn new(assignment: &'a Assignment) -> Exact<'a> {
        Exact {
            assignment,
            reals: Default::default(),
            bools: Default::default(),
        }
    }

    /// The truth value of `t`, memoised; `None` when it depends on a missing value or an
    /// operation that overflows.
    pub fn bool(&mut self, t: &B) -> Option<bool> {
        if let Some((_, v)) = self.bools.get(&t.id()) {
            return *v;
        }
        let v = self.bool_uncached(t);
        self.bools.insert(t.id(), (t.0.clone(), v));
        v
    }

    fn bool_uncached(&mut self, t: &B) -> Option<bool> {
        Some(match t.node() {
            Node::BoolConst(v) => *v,
            Node::BoolVar(n) => *self.assignment.bools.get(n)?,
            Node::Not(x) => !self.bool(x)?,
            Node::And(xs) => {
                let mut unknown = false;
                for x in xs {
                    match self.bool(x) {
                        Some(false) => return Some(false),
                        None => unknown = true,
                        Some(true) => {}
                    }
                }
                if unknown {
                    return None;
                }
                true
            }
            Node::Or(xs) => {
                let mut unknown = false;
                for x in xs {
                    match self.bool(x) {
                        Some(true) => return Some(true),
                        None => unknown = true,
                        Some(false) => {}
                    }
                }
                if unknown {
                    return None;
                }
                false
            }
            Node::Implies(a, c) => !self.bool(a)? || self.bool(c)?,
            Node::Iff(a, c) => self.bool(a)? == self.bool(c)?,
            Node::IteB(c, x, y) => {
                if self.bool(c)? {
                    self.bool(x)?
                } else {
                    self.bool(y)?
                }
            }
            Node::EqR(a, c) | Node::Lt(a, c) | Node::Le(a, c) => {
                let d = self.real(a)?.cmp_exact(self.real(c)?)?;
                match t.node() {
                    Node::EqR(..) => d.is_eq(),
                    Node::Lt(..) => d.is_lt(),
                    _ => d.is_le(),
                }
            }
            _ => return None,
        })
    }

    /// The exact value of `t`, memoised; `None` when a variable has no rational, a constant
    /// is not finite, or an operation overflows or divides by 0.
    pub fn real(&mut self, t: &R) -> Option<Rat> {
        if let Some((_, v)) = self.reals.get(&t.id()) {
            return *v;
        }
        let v = (|| -> Option<Rat> {
            Some(match t.node() {
                Node::RealConst(v) => Rat::from_f64(*v)?,
                Node::RealVar(n) => *self.assignment.exact.get(n)?,
                Node::IteR(c, x, y) => {
                    if self.bool(c)? {
                        self.real(x)?
                    } else {
                        self.real(y)?
                    }
                }
                Node::Add(xs) => {
                    let mut acc = Rat::new(0, 1)?;
                    for x in xs {
                        acc = acc.add(self.real(x)?)?;
                    }
                    acc
                }
                Node::Neg(x) => self.real(x)?.neg(),
                Node::Mul(a, c) => self.real(a)?.mul(self.real(c)?)?,
                Node::Div(a, c) => {
                    let d = self.real(c)?;
                    self.real(a)?.mul(Rat::new(d.den, d.num)?)?
                }
                _ => return None,
            })
        })();
        self.reals.insert(t.id(), (t.0.clone(), v));
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_query_false_in_every_case_of_a_disjunction_or_a_condition() {
        let (p, q) = (bool_var("p"), bool_var("q"));
        let mut facts = Facts::default();
        facts.assert(&or([p.clone(), q.clone()]));
        let neither = and([not(p.clone()), not(q.clone())]);
        // Not decided by the facts alone; false when p holds and when q does.
        assert_eq!(facts.simplify(&neither).constant(), None);
        let cases = [or([p.clone(), q.clone()])];
        assert!(facts.false_in_every_case(&mut [neither.clone()], &cases, &mut 8));
        // `¬p` is true in the case `q`: not shown false.
        assert!(!facts.false_in_every_case(&mut [not(p.clone())], &cases, &mut 8));
        // Without the budget for the cases, nothing is shown.
        assert!(!facts.false_in_every_case(&mut [neither.clone()], &cases, &mut 1));
        // An if-then-else's condition, true and false in turn.
        let below = lt(ite_r(p.clone(), real(1.0), real(2.0)), real(0.0));
        assert!(Facts::default().false_in_every_case(&mut [below], &[], &mut 2));
        let maybe = lt(ite_r(p.clone(), real(1.0), real(-2.0)), real(0.0));
        assert!(!Facts::default().false_in_every_case(&mut [maybe], &[], &mut 2));
        // A case the facts rule out has no model.
        let mut only_p = Facts::default();
        only_p.assert(&not(q.clone()));
        assert!(only_p.false_in_every_case(&mut [not(p.clone())], &cases, &mut 8));
    }

    #[test]
    fn a_comparison_of_constant_leaves_and_facts_that_contradict() {
        let a = bool_var("a");
        // A height that is 0.054 or 0: at most 0.054 whichever it is, and
        // at most 0 only when `a` is false.
        let h = ite_r(a.clone(), real(0.054), real(0.0));
        let facts = Facts::default();
        assert_eq!(
            facts.simplify(&le(h.clone(), real(0.054))).constant(),
            Some(true)
        );
        assert_eq!(
            facts.simplify(&lt(real(0.06), h.clone())).constant(),
            Some(false)
        );
        assert_eq!(facts.simplify(&le(h.clone(), real(0.0))).constant(), None);
        // Taken in turn: first that a height built on `h` is at least
        // 0.054, then that `h` is at most 0 (so the height is 0). No model
        // has both: any query is false in every one.
        let built = ite_r(le(h.clone(), real(0.0)), real(0.0), h.clone());
        let mut both = Facts::default();
        both.assert(&le(real(0.054), built.clone()));
        both.assert(&le(h.clone(), real(0.0)));
        assert!(both.false_in_every_case(&mut [tt()], &[], &mut 8));
        // Either one alone has models.
        let mut one = Facts::default();
        one.assert(&le(real(0.054), built));
        assert!(!one.false_in_every_case(&mut [tt()], &[], &mut 8));
        let mut other = Facts::default();
        other.assert(&le(h, real(0.0)));
        assert!(!other.false_in_every_case(&mut [tt()], &[], &mut 8));
    }

    #[test]
    fn a_disjunction_the_facts_satisfy_is_not_split_and_facts_are_taken_back() {
        let (p, q, r) = (bool_var("p"), bool_var("q"), bool_var("r"));
        let mut facts = Facts::default();
        facts.assert(&p);
        // A hundred cases `p ∨ q`, each true already: none is split, and
        // the two cases of the condition `r` are all the budget needed.
        let cases = vec![or([p.clone(), q.clone()]); 100];
        let below = lt(ite_r(r.clone(), real(1.0), real(2.0)), real(0.0));
        assert!(facts.false_in_every_case(&mut [below], &cases, &mut 2));
        // The cases taken are taken back: `q` and `r` are undecided again.
        assert_eq!(facts.simplify(&q).constant(), None);
        assert_eq!(facts.simplify(&r).constant(), None);
        assert_eq!(facts.simplify(&p).constant(), Some(true));
    }

    #[test]
    fn a_case_whose_facts_contradict_is_closed_before_it_is_split_further() {
        let h = ite_r(bool_var("a"), real(0.054), real(0.0));
        let low = le(h.clone(), real(0.0));
        // Taken first: a height built on `h` is at least 0.054.
        let mut facts = Facts::default();
        facts.assert(&le(real(0.054), ite_r(low.clone(), real(0.0), h.clone())));
        // The case `h ≤ 0` contradicts it (the height is then 0); the case
        // `¬(h ≤ 0)` makes the query `h ≤ 0` false. Five more disjunctions
        // follow: split under the first case, they would need 2⁵ cases.
        let mut cases = vec![or([low.clone(), not(low.clone())])];
        cases.extend((0..5).map(|i| or([bool_var(format!("p{i}")), bool_var(format!("q{i}"))])));
        assert!(facts.false_in_every_case(&mut [low.clone()], &cases, &mut 4));
    }

    #[test]
    fn abs_below_is_the_comparison_of_abs() {
        let (x, y, c) = (real_var("x"), real_var("y"), real_var("c"));
        let shapes = [
            sub(x.clone(), y.clone()),
            x.clone(),
            neg(add([x.clone(), real(0.5)])),
            ite_r(bool_var("p"), x.clone(), y.clone()),
            real(-0.25),
            abs(y.clone()),
        ];
        for s in &shapes {
            for bound in [real(0.1), c.clone(), abs(c.clone()), s.clone()] {
                for strict in [true, false] {
                    let via_abs = if strict {
                        lt(abs(s.clone()), bound.clone())
                    } else {
                        le(abs(s.clone()), bound.clone())
                    };
                    let direct = abs_below(s.clone(), bound.clone(), strict);
                    assert_eq!(direct.id(), via_abs.id(), "{s:?} {bound:?} {strict}");
                }
            }
        }
    }

    #[test]
    fn equal_terms_are_one_node_and_differences_cancel() {
        let (x, y) = (real_var("x"), real_var("y"));
        // Built twice, the same node.
        let a = add([x.clone(), real(0.1)]);
        let b = add([x.clone(), real(0.1)]);
        assert_eq!(a.id(), b.id());
        assert_eq!(eq(a.clone(), b.clone()).constant(), Some(true));
        // t − t is 0, also inside a larger sum and through a negated sum.
        assert_eq!(sub(a.clone(), b).constant(), Some(0.0));
        assert_eq!(add([x.clone(), y.clone(), neg(x.clone())]).id(), y.id());
        let back = add([y.clone(), neg(add([y.clone(), real(0.154)])), real(0.154)]);
        assert_eq!(back.constant(), Some(0.0));
        // So a tolerance check between two builds of one position holds as
        // it is built.
        assert_eq!(
            le(abs(sub(a.clone(), a.clone())), real(0.01)).constant(),
            Some(true)
        );
        // Also in a sum of more than 64 summands (marked another way).
        let vars: Vec<R> = (0..40).map(|i| real_var(format!("s{i}"))).collect();
        let long = add(vars
            .iter()
            .cloned()
            .chain(vars.iter().skip(1).map(|v| neg(v.clone()))));
        assert_eq!(long.id(), vars[0].id());
        // Other sums are left alone: x + x, x − y.
        assert!(add([x.clone(), x.clone()]).constant().is_none());
        assert!(sub(x.clone(), y.clone()).constant().is_none());
    }

    #[test]
    fn the_interner_keeps_one_entry_per_shape_and_tells_zeros_apart() {
        let entries = || INTERNER.with(|c| c.borrow().nodes.len());
        let x = real_var("interned:x");
        // A term made and dropped again and again takes one place in the
        // table, not one per making.
        let made = entries();
        for _ in 0..100 {
            drop(add([x.clone(), real(0.25), real_var("interned:y")]));
        }
        assert!(
            entries() <= made + 4,
            "{} entries after 100 makings",
            entries() - made
        );
        // Constants are one node by their bits: 0.0 and -0.0 are two.
        assert_ne!(real(0.0).id(), real(-0.0).id());
        assert_eq!(real(-0.0).id(), real(-0.0).id());
        // One shape, children by identity: `x < y` twice is one node, and
        // not the node of `x ≤ y` or `y < x`.
        let y = real_var("interned:y");
        let a = lt(x.clone(), y.clone());
        assert_eq!(a.id(), lt(x.clone(), y.clone()).id());
        assert_ne!(a.id(), le(x.clone(), y.clone()).id());
        assert_ne!(a.id(), lt(y, x).id());
    }

    #[test]
    fn within_keep_alive_no_term_dies_and_after_it_they_do() {
        let x = real_var("kept:x");
        let weak = {
            let _scope = KeepAlive::new();
            let inner = KeepAlive::new();
            let t = add([x.clone(), real(0.75)]);
            let weak = Rc::downgrade(&t.0);
            drop(t);
            // The inner scope's end is not the outer one's.
            drop(inner);
            assert!(weak.upgrade().is_some(), "a term died inside the scope");
            // Made again, the term is the node kept.
            let again = add([x.clone(), real(0.75)]);
            assert!(weak.upgrade().is_some_and(|n| Rc::ptr_eq(&n, &again.0)));
            weak
        };
        assert!(weak.upgrade().is_none(), "the scope's terms outlived it");
    }

    #[test]
    fn a_rewrite_keeps_what_it_does_not_change() {
        let (x, y, p) = (real_var("x"), real_var("y"), bool_var("p"));
        let untouched = or([lt(add([x.clone(), real(0.5)]), y.clone()), not(p.clone())]);
        let mut facts = Facts::default();
        facts.assert(&lt(y.clone(), x.clone()));
        // Nothing in it is decided: the very node comes back.
        assert_eq!(facts.simplify(&untouched).id(), untouched.id());
        // A decided part is replaced and the rest rebuilt around it.
        let touched = and([lt(y.clone(), x.clone()), p.clone()]);
        assert_eq!(facts.simplify(&touched).id(), p.id());
    }

    #[test]
    fn facts_decide_what_they_assert() {
        let (x, y) = (real_var("x"), real_var("y"));
        let near = and([lt(x.clone(), real(0.1)), lt(y.clone(), real(0.1))]);
        let high = lt(real(0.5), x.clone());
        let mut facts = Facts::default();
        // "not near, and high"
        facts.assert(&and([not(near.clone()), high.clone()]));
        // A conjunction over near's conjuncts and more is false too.
        let more = and([near.clone(), le(y.clone(), x.clone())]);
        assert_eq!(facts.simplify(&more).constant(), Some(false));
        assert_eq!(facts.simplify(&high).constant(), Some(true));
        assert_eq!(
            facts.simplify(&or([near, not(high)])).constant(),
            Some(false)
        );
        // A tighter bound on the same terms implies the false conjunction.
        let tight = and([le(x.clone(), real(0.05)), lt(y.clone(), real(0.1))]);
        assert_eq!(facts.simplify(&tight).constant(), Some(false));
        let loose = and([le(x.clone(), real(0.2)), lt(y.clone(), real(0.1))]);
        assert!(facts.simplify(&loose).constant().is_none());
        // What they do not mention is left as it is.
        let other = lt(y.clone(), real(0.3));
        assert_eq!(facts.simplify(&other).id(), other.id());
        // `not (a or b)` makes both false.
        let mut f2 = Facts::default();
        let (a, b2) = (lt(x.clone(), y.clone()), lt(y, x));
        f2.assert(&not(or([a.clone(), b2.clone()])));
        assert_eq!(f2.simplify(&a).constant(), Some(false));
        assert_eq!(f2.simplify(&b2).constant(), Some(false));
    }

    #[test]
    fn plain_terms_are_built_as_written() {
        let x = real_var("x");
        plain(|| {
            let a = add([x.clone(), real(0.1)]);
            let b = add([x.clone(), real(0.1)]);
            assert_ne!(a.id(), b.id());
            assert!(sub(a, b).constant().is_none());
        });
        // And sharing is back after it.
        let a = add([x.clone(), real(0.2)]);
        assert_eq!(a.id(), add([x, real(0.2)]).id());
    }

    #[test]
    fn constructors_simplify() {
        let x = bool_var("x");
        assert_eq!(and([x.clone(), tt()]), x);
        assert_eq!(and([x.clone(), ff()]).constant(), Some(false));
        assert_eq!(not(not(x.clone())), x);
        assert_eq!(add([real(1.0), real(2.0)]).constant(), Some(3.0));
        assert_eq!(lt(real(1.0), real(2.0)).constant(), Some(true));
        let y = real_var("y");
        assert_eq!(le(y.clone(), y.clone()).constant(), Some(true));
    }

    #[test]
    fn comparisons_with_abs_are_linear() {
        let y = real_var("y");
        let f = le(abs(y.clone()), real(0.5));
        assert!(matches!(f.node(), Node::And(_)), "{f:?}");
        let g = lt(real(0.5), abs(y.clone()));
        assert!(matches!(g.node(), Node::Or(_)), "{g:?}");
        for v in [-1.0, -0.5, 0.0, 0.3, 0.5, 2.0] {
            let mut a = Assignment::default();
            a.reals.insert("y".into(), v);
            assert_eq!(Evaluator::new(&a, 0.0).bool(&f), f64::abs(v) <= 0.5, "{v}");
            assert_eq!(Evaluator::new(&a, 0.0).bool(&g), 0.5 < f64::abs(v), "{v}");
        }
    }

    #[test]
    fn evaluation_follows_the_formula() {
        let y = real_var("y");
        let f = and([gt(abs(y.clone()), real(0.5)), lt(y.clone(), real(0.0))]);
        let mut a = Assignment::default();
        a.reals.insert("y".into(), -1.0);
        assert!(Evaluator::new(&a, 0.0).bool(&f));
        a.reals.insert("y".into(), 1.0);
        assert!(!Evaluator::new(&a, 0.0).bool(&f));
    }
}
