//! Expressions compiled once into a tape of operations, evaluated without walking a tree.
//! Identical subtrees share one slot (definitions are inlined where they are used, so the
//! same subtree recurs), and the subtrees that read no state are moved to a tape of their
//! own, evaluated once per input (a system's `InputTerms`): the state tape reads them as
//! terms.

use super::eval::enclose_call;
use super::expr::{Expr, Func, Var, sign};
use crate::interval::{Interval, IntervalError};
use std::collections::HashMap;

/// At most this many input-only values are computed once per input; further ones are
/// computed with the state tape.
pub const MAX_TERMS: usize = 16;

/// One operation; operands are earlier slots.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Op {
    Const(f64),
    State(u16),
    Input(u16),
    Term(u16),
    Neg(u32),
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    PowI(u32, i32),
    PowF(u32, f64),
    Call(Func, u32),
    Min(u32, u32),
    Max(u32, u32),
    Sign(u32),
    Choose(u32, u32, u32, u32),
}

/// A key for sharing identical operations (numbers by their bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct Key(u8, u64, u64, u64, u64);

fn key(op: &Op) -> Key {
    let b = |x: f64| x.to_bits();
    match *op {
        Op::Const(c) => Key(0, b(c), 0, 0, 0),
        Op::State(i) => Key(1, i.into(), 0, 0, 0),
        Op::Input(j) => Key(2, j.into(), 0, 0, 0),
        Op::Term(k) => Key(3, k.into(), 0, 0, 0),
        Op::Neg(a) => Key(4, a.into(), 0, 0, 0),
        Op::Add(a, c) => Key(5, a.into(), c.into(), 0, 0),
        Op::Sub(a, c) => Key(6, a.into(), c.into(), 0, 0),
        Op::Mul(a, c) => Key(7, a.into(), c.into(), 0, 0),
        Op::Div(a, c) => Key(8, a.into(), c.into(), 0, 0),
        Op::PowI(a, n) => Key(9, a.into(), n as u64, 0, 0),
        Op::PowF(a, e) => Key(10, a.into(), b(e), 0, 0),
        Op::Call(f, a) => Key(11, f as u64, a.into(), 0, 0),
        Op::Min(a, c) => Key(12, a.into(), c.into(), 0, 0),
        Op::Max(a, c) => Key(13, a.into(), c.into(), 0, 0),
        Op::Sign(a) => Key(14, a.into(), 0, 0, 0),
        Op::Choose(a, c, p, q) => Key(15, a.into(), c.into(), p.into(), q.into()),
    }
}

#[derive(Clone, Debug, Default)]
pub(super) struct Builder {
    pub(super) ops: Vec<Op>,
    seen: HashMap<Key, u32>,
    /// The slot of each node compiled so far: a shared subexpression is walked once.
    compiled: HashMap<*const Expr, u32>,
}

impl Builder {
    /// The slot of `e`, compiled by `fresh` the first time it is met.
    fn remembered(&mut self, e: &Expr, fresh: impl FnOnce(&mut Self) -> u32) -> u32 {
        if let Some(&slot) = self.compiled.get(&(e as *const Expr)) {
            return slot;
        }
        let slot = fresh(self);
        self.compiled.insert(e as *const Expr, slot);
        slot
    }

    fn push(&mut self, op: Op) -> u32 {
        if let Some(&slot) = self.seen.get(&key(&op)) {
            return slot;
        }
        let slot = self.ops.len() as u32;
        self.ops.push(op);
        self.seen.insert(key(&op), slot);
        slot
    }
}

/// Expressions of states and inputs, compiled.
#[derive(Clone, Debug)]
pub struct Tape {
    /// Evaluated once per input: the input-only values the state tape reads as terms.
    terms: Vec<Op>,
    term_outputs: Vec<u32>,
    ops: Vec<Op>,
    outputs: Vec<u32>,
}

impl Tape {
    /// Compiles `exprs`; [`Tape::eval`] gives their values in this order.
    pub fn new(exprs: &[Expr]) -> Self {
        let mut input = Builder::default();
        let mut state = Builder::default();
        let mut term_outputs: Vec<u32> = Vec::new();
        let mut term_of: HashMap<u32, u16> = HashMap::new();
        let mut reads = ReadsState::default();
        let outputs = exprs
            .iter()
            .map(|e| {
                compile(
                    e,
                    &mut state,
                    &mut input,
                    &mut term_outputs,
                    &mut term_of,
                    &mut reads,
                )
            })
            .collect();
        Self {
            terms: input.ops,
            term_outputs,
            ops: state.ops,
            outputs,
        }
    }

    /// The input-only values for input `u`, to pass to [`Tape::eval`].
    pub fn terms(&self, u: &[f64]) -> [f64; MAX_TERMS] {
        let mut slots = Slots::new(self.terms.len());
        run(&self.terms, slots.as_mut(), &[], u, &[]);
        let mut out = [0.0; MAX_TERMS];
        for (o, &s) in out.iter_mut().zip(&self.term_outputs) {
            *o = slots.as_mut()[s as usize];
        }
        out
    }

    /// The values of the expressions at states `x`, input `u` and its `terms`, written to
    /// `out`.
    pub fn eval(&self, x: &[f64], u: &[f64], terms: &[f64; MAX_TERMS], out: &mut [f64]) {
        let mut slots = Slots::new(self.ops.len());
        let s = slots.as_mut();
        run(&self.ops, s, x, u, terms);
        for (o, &slot) in out.iter_mut().zip(&self.outputs) {
            *o = s[slot as usize];
        }
    }

    /// The state tape's operations, in evaluation order (for [`super::compiled`]).
    pub(super) fn ops(&self) -> &[Op] {
        &self.ops
    }

    /// The slots of the state tape's outputs, in the order of the expressions.
    pub(super) fn outputs(&self) -> &[u32] {
        &self.outputs
    }

    /// Operations per evaluation (state tape) and per input (term tape).
    pub fn len(&self) -> (usize, usize) {
        (self.ops.len(), self.terms.len())
    }
}

/// Slots on the stack for small tapes (the large variant is the point: no allocation per
/// evaluation of the vector field).
#[allow(clippy::large_enum_variant)]
enum Slots {
    Stack([f64; 64], usize),
    Heap(Vec<f64>),
}

impl Slots {
    fn new(n: usize) -> Self {
        if n <= 64 {
            Slots::Stack([0.0; 64], n)
        } else {
            Slots::Heap(vec![0.0; n])
        }
    }

    fn as_mut(&mut self) -> &mut [f64] {
        match self {
            Slots::Stack(a, n) => &mut a[..*n],
            Slots::Heap(v) => v,
        }
    }
}

fn run(ops: &[Op], s: &mut [f64], x: &[f64], u: &[f64], terms: &[f64]) {
    for k in 0..ops.len() {
        let g = |i: u32| s[i as usize];
        s[k] = match ops[k] {
            Op::Const(c) => c,
            Op::State(i) => x[i as usize],
            Op::Input(j) => u[j as usize],
            Op::Term(t) => terms[t as usize],
            Op::Neg(a) => -g(a),
            Op::Add(a, b) => g(a) + g(b),
            Op::Sub(a, b) => g(a) - g(b),
            Op::Mul(a, b) => g(a) * g(b),
            Op::Div(a, b) => g(a) / g(b),
            Op::PowI(a, n) => g(a).powi(n),
            Op::PowF(a, e) => g(a).powf(e),
            Op::Call(f, a) => f.apply(g(a)),
            Op::Min(a, b) => g(a).min(g(b)),
            Op::Max(a, b) => g(a).max(g(b)),
            Op::Sign(a) => sign(g(a)),
            Op::Choose(a, b, p, q) => {
                if g(a) < g(b) {
                    g(p)
                } else {
                    g(q)
                }
            }
        };
    }
}

/// Which nodes read a state, remembered node by node (one pass over a shared graph).
#[derive(Default)]
struct ReadsState(HashMap<*const Expr, bool>);

impl ReadsState {
    fn of(&mut self, e: &Expr) -> bool {
        if let Some(&r) = self.0.get(&(e as *const Expr)) {
            return r;
        }
        let r =
            matches!(e, Expr::Var(Var::State(_))) || e.children().into_iter().any(|c| self.of(c));
        self.0.insert(e as *const Expr, r);
        r
    }
}

/// Compiles `e` into `state`; a maximal subtree that reads no state (and is not a bare
/// number or input) goes to `input`, read back as a term while there is room.
fn compile(
    e: &Expr,
    state: &mut Builder,
    input: &mut Builder,
    term_outputs: &mut Vec<u32>,
    term_of: &mut HashMap<u32, u16>,
    reads: &mut ReadsState,
) -> u32 {
    state.remembered(e, |state| {
        compile_fresh(e, state, input, term_outputs, term_of, reads)
    })
}

fn compile_fresh(
    e: &Expr,
    state: &mut Builder,
    input: &mut Builder,
    term_outputs: &mut Vec<u32>,
    term_of: &mut HashMap<u32, u16>,
    reads: &mut ReadsState,
) -> u32 {
    if !reads.of(e) && !matches!(e, Expr::Num(_) | Expr::Var(_)) {
        let slot = plain(e, input);
        let existing = term_of.get(&slot).copied();
        let term = match existing {
            Some(t) => Some(t),
            None if term_outputs.len() < MAX_TERMS => {
                let t = term_outputs.len() as u16;
                term_outputs.push(slot);
                term_of.insert(slot, t);
                Some(t)
            }
            None => None,
        };
        if let Some(t) = term {
            return state.push(Op::Term(t));
        }
    }
    let op = op_of(e, |a| {
        compile(a, state, input, term_outputs, term_of, reads)
    });
    state.push(op)
}

/// Compiles `e` as it stands (no terms): the input tape, and the interval tape.
pub(super) fn plain(e: &Expr, b: &mut Builder) -> u32 {
    b.remembered(e, |b| {
        let op = op_of(e, |a| plain(a, b));
        b.push(op)
    })
}

/// The operation of `e`'s root, its children compiled by `child`.
fn op_of(e: &Expr, mut child: impl FnMut(&Expr) -> u32) -> Op {
    let mut c = |a: &Expr| child(a);
    match e {
        Expr::Num(v) => Op::Const(*v),
        Expr::Var(Var::State(i)) => Op::State(*i as u16),
        Expr::Var(Var::Input(j)) => Op::Input(*j as u16),
        Expr::Neg(a) => Op::Neg(c(a)),
        Expr::Add(a, b) => Op::Add(c(a), c(b)),
        Expr::Sub(a, b) => Op::Sub(c(a), c(b)),
        Expr::Mul(a, b) => Op::Mul(c(a), c(b)),
        Expr::Div(a, b) => Op::Div(c(a), c(b)),
        Expr::PowI(a, n) => Op::PowI(c(a), *n),
        Expr::PowF(a, p) => Op::PowF(c(a), *p),
        Expr::Call(f, a) => Op::Call(*f, c(a)),
        Expr::Min(a, b) => Op::Min(c(a), c(b)),
        Expr::Max(a, b) => Op::Max(c(a), c(b)),
        Expr::Sign(a) => Op::Sign(c(a)),
        Expr::Choose {
            a,
            b,
            if_less,
            otherwise,
        } => Op::Choose(c(a), c(b), c(if_less), c(otherwise)),
    }
}

/// Expressions of states and inputs compiled for interval evaluation: each slot holds an
/// enclosure or the reason there is none, so a branch of `min`, `max` or `abs`'s
/// derivative that is undefined where it is not taken does not spoil the result (as a walk
/// of the tree that evaluates only the branch it takes would not).
#[derive(Clone, Debug)]
pub struct IntervalTape {
    ops: Vec<Op>,
    outputs: Vec<u32>,
}

impl IntervalTape {
    pub fn new(exprs: &[Expr]) -> Self {
        let mut b = Builder::default();
        let outputs = exprs.iter().map(|e| plain(e, &mut b)).collect();
        Self {
            ops: b.ops,
            outputs,
        }
    }

    /// The enclosures of the expressions over the states `x` and inputs `u`, in order.
    pub fn enclose(&self, x: &[Interval], u: &[Interval]) -> Vec<Result<Interval, IntervalError>> {
        let mut s: Vec<Result<Interval, IntervalError>> = Vec::with_capacity(self.ops.len());
        for op in &self.ops {
            let r = enclose_op(*op, &s, x, u);
            s.push(r);
        }
        self.outputs
            .iter()
            .map(|&o| s[o as usize].clone())
            .collect()
    }

    /// Operations per evaluation.
    pub fn len(&self) -> usize {
        self.ops.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ops.is_empty()
    }
}

fn enclose_op(
    op: Op,
    s: &[Result<Interval, IntervalError>],
    x: &[Interval],
    u: &[Interval],
) -> Result<Interval, IntervalError> {
    let g = |i: u32| s[i as usize].clone();
    Ok(match op {
        Op::Const(c) => Interval::point(c),
        Op::State(i) => x[i as usize],
        Op::Input(j) => u[j as usize],
        Op::Term(_) => unreachable!("the interval tape has no terms"),
        Op::Neg(a) => -g(a)?,
        Op::Add(a, b) => g(a)?.add(g(b)?)?,
        Op::Sub(a, b) => g(a)?.sub(g(b)?)?,
        // `a * a` is a square: never negative.
        Op::Mul(a, b) if a == b => g(a)?.powi(2)?,
        Op::Mul(a, b) => g(a)?.mul(g(b)?)?,
        Op::Div(a, b) => g(a)?.div(g(b)?)?,
        Op::PowI(a, n) => g(a)?.powi(n)?,
        Op::PowF(a, e) => g(a)?.powf(e)?,
        Op::Call(f, a) => enclose_call(f, g(a)?)?,
        Op::Min(a, b) => g(a)?.min(g(b)?),
        Op::Max(a, b) => g(a)?.max(g(b)?),
        Op::Sign(a) => {
            let a = g(a)?;
            Interval::new(sign(a.lo), sign(a.hi))
        }
        Op::Choose(a, b, p, q) => {
            let (a, b) = (g(a)?, g(b)?);
            if a.hi < b.lo {
                g(p)?
            } else if a.lo > b.hi {
                g(q)?
            } else {
                g(p)?.hull(g(q)?)
            }
        }
    })
}
