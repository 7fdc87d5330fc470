//! Taylor coefficients of the solution of `x' = f(x, u)` under a held input, enclosed in
//! interval arithmetic: automatic differentiation of the equation tape, order by order.
//!
//! Where `x(0)` lies in a box `X`, the `k`-th coefficient `x_k = x^(k)(0) / k!` lies in the
//! enclosure computed from `X`. Each operation of the tape has the classical recurrence for
//! the coefficients of its result from those of its operands (products by the Cauchy sum,
//! `exp`, `log`, powers, `sqrt` from `a p' = e a' p`, `sin` and `cos` together, ...), and
//! `x_(k+1) = f_k / (k + 1)` closes the loop. Every operation is the outward interval
//! arithmetic of [`crate::interval`], so the enclosures hold in exact arithmetic.
//!
//! `abs`, `min`, `max`, `sign` and a choice have no Taylor series at their kink: where the
//! enclosure of their argument keeps off it they are the smooth branch they take there, and
//! otherwise the coefficients are refused, naming the expression. So are `sinc` and
//! `dsinc` over an enclosure that contains 0 (their quotient form is the one here).

use super::expr::{Expr, Func};
use super::tape::{Builder, Op, plain};
use crate::interval::{Interval, IntervalError};
use std::collections::HashMap;

/// Why the coefficients could not be enclosed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TaylorError {
    #[error("`{expr}` has no Taylor series over the enclosure of its argument ({why})")]
    NotSmooth { expr: String, why: &'static str },
    #[error(transparent)]
    Interval(#[from] IntervalError),
    #[error("the system has {outputs} equations for {states} states")]
    Shape { outputs: usize, states: usize },
}

/// A vector field's tape for Taylor coefficients.
#[derive(Clone, Debug)]
pub struct TaylorTape {
    ops: Vec<Op>,
    outputs: Vec<u32>,
    /// The expressions of the slots that may be refused, for the error.
    labels: HashMap<u32, String>,
    /// The first expression that has no series anywhere (`sinc`, `dsinc`), if any.
    without_series: Option<String>,
}

/// One coefficient per order, for every slot, and the auxiliary series some operations
/// carry (the cosine beside a sine, `1 + tan^2` beside a tangent, ...).
struct Coefficients {
    of: Vec<Vec<Interval>>,
    aux: Vec<Vec<Interval>>,
}

fn point(x: f64) -> Interval {
    Interval::point(x)
}

fn scaled(a: Interval, s: f64) -> Result<Interval, IntervalError> {
    point(s).mul(a)
}

/// `sum_{j=0}^{k} a_j b_(k-j)`.
fn cauchy(a: &[Interval], b: &[Interval], k: usize) -> Result<Interval, IntervalError> {
    let mut s = point(0.0);
    for j in 0..=k {
        s = s.add(a[j].mul(b[k - j])?)?;
    }
    Ok(s)
}

/// `(1 / k) sum_{j=1}^{k} j a_j b_(k-j)`: the coefficient `k` of `c` where `c' = a' b`.
fn integral_of_product(
    a: &[Interval],
    b: &[Interval],
    k: usize,
) -> Result<Interval, IntervalError> {
    let mut s = point(0.0);
    for j in 1..=k {
        s = s.add(scaled(a[j].mul(b[k - j])?, j as f64)?)?;
    }
    s.div(point(k as f64))
}

/// Coefficient `k` of `a^e` (`p`, its coefficients below `k` known) by `a p' = e a' p`:
/// `p_k = (1 / (k a_0)) sum_{j=0}^{k-1} (e (k - j) - j) a_(k-j) p_j`.
fn power_coefficient(
    a: &[Interval],
    p: &[Interval],
    e: f64,
    k: usize,
) -> Result<Interval, IntervalError> {
    let mut s = point(0.0);
    for j in 0..k {
        let weight = point(e).mul(point((k - j) as f64))?.sub(point(j as f64))?;
        s = s.add(weight.mul(a[k - j])?.mul(p[j])?)?;
    }
    s.div(scaled(a[0], k as f64)?)
}

/// Coefficient `k` of `a^n` for `n >= 0`, by repeated products (no division by `a_0`,
/// which may contain 0).
fn integer_power(a: &[Interval], n: i32, k: usize) -> Result<Interval, IntervalError> {
    if n == 0 {
        return Ok(point(if k == 0 { 1.0 } else { 0.0 }));
    }
    let mut p: Vec<Interval> = a[..=k].to_vec();
    for _ in 1..n {
        p = (0..=k)
            .map(|m| cauchy(&p, a, m))
            .collect::<Result<_, _>>()?;
    }
    Ok(p[k])
}

impl TaylorTape {
    /// The tape of `f`; `label` shows an expression for an error.
    pub fn new(f: &[Expr], label: impl Fn(&Expr) -> String) -> Self {
        let mut b = Builder::default();
        let outputs: Vec<u32> = f.iter().map(|e| plain(e, &mut b)).collect();
        let mut labels = HashMap::new();
        let mut stack: Vec<&Expr> = f.iter().collect();
        let mut visited = std::collections::HashSet::new();
        let mut without_series = None;
        while let Some(e) = stack.pop() {
            if !visited.insert(e as *const Expr) {
                continue; // a shared subexpression, walked once
            }
            let refusable = matches!(
                e,
                Expr::Call(Func::Abs | Func::Sinc | Func::Dsinc, _)
                    | Expr::Min(..)
                    | Expr::Max(..)
                    | Expr::Sign(_)
                    | Expr::Choose { .. }
            );
            if refusable {
                // Compiled already: the same slot, no new operation.
                let slot = plain(e, &mut b);
                labels.entry(slot).or_insert_with(|| label(e));
            }
            if without_series.is_none() && matches!(e, Expr::Call(Func::Sinc | Func::Dsinc, _)) {
                without_series = Some(label(e));
            }
            stack.extend(e.children());
        }
        Self {
            ops: b.ops,
            outputs,
            labels,
            without_series,
        }
    }

    /// The tape's operations: what one Taylor expansion costs, roughly in proportion.
    pub fn operations(&self) -> usize {
        self.ops.len()
    }

    /// An expression of the field that this mode has no series for at any point (so every
    /// enclosure would fail), if there is one.
    pub fn without_series(&self) -> Option<&str> {
        self.without_series.as_deref()
    }

    fn refused(&self, slot: usize, why: &'static str) -> TaylorError {
        TaylorError::NotSmooth {
            expr: self
                .labels
                .get(&(slot as u32))
                .cloned()
                .unwrap_or_else(|| "an operation".to_string()),
            why,
        }
    }

    /// The coefficients `x_i[0..=order]` of the solution of `x' = f(x, u)` from `x(0)` in
    /// the box `x0` under the inputs `u` (held), state by state.
    pub fn solution(
        &self,
        x0: &[Interval],
        u: &[Interval],
        order: usize,
    ) -> Result<Vec<Vec<Interval>>, TaylorError> {
        if self.outputs.len() != x0.len() {
            return Err(TaylorError::Shape {
                outputs: self.outputs.len(),
                states: x0.len(),
            });
        }
        let mut x: Vec<Vec<Interval>> = x0.iter().map(|&v| vec![v]).collect();
        let mut c = Coefficients {
            of: vec![Vec::with_capacity(order + 1); self.ops.len()],
            aux: vec![Vec::new(); self.ops.len()],
        };
        for k in 0..order {
            self.order(k, &x, u, &mut c)?;
            for (xi, &o) in x.iter_mut().zip(&self.outputs) {
                xi.push(c.of[o as usize][k].div(point((k + 1) as f64))?);
            }
        }
        Ok(x)
    }

    /// Coefficient `k` of every slot, those below `k` being known.
    fn order(
        &self,
        k: usize,
        x: &[Vec<Interval>],
        u: &[Interval],
        c: &mut Coefficients,
    ) -> Result<(), TaylorError> {
        for (slot, &op) in self.ops.iter().enumerate() {
            let (value, aux) = self.coefficient(slot, op, k, x, u, c)?;
            c.of[slot].push(value);
            if let Some(a) = aux {
                c.aux[slot].push(a);
            }
        }
        Ok(())
    }

    /// Coefficient `k` of the slot `slot` (operation `op`), and of its auxiliary series.
    fn coefficient(
        &self,
        slot: usize,
        op: Op,
        k: usize,
        x: &[Vec<Interval>],
        u: &[Interval],
        c: &Coefficients,
    ) -> Result<(Interval, Option<Interval>), TaylorError> {
        let s = |i: u32| &c.of[i as usize][..];
        let constant = |v: Interval| if k == 0 { v } else { point(0.0) };
        let own = &c.of[slot][..];
        let aux = &c.aux[slot][..];
        let value = match op {
            Op::Const(v) => constant(point(v)),
            Op::State(i) => x[usize::from(i)][k],
            Op::Input(j) => constant(u[usize::from(j)]),
            Op::Term(_) => unreachable!("a plain tape has no terms"),
            Op::Neg(a) => -s(a)[k],
            Op::Add(a, b) => s(a)[k].add(s(b)[k])?,
            Op::Sub(a, b) => s(a)[k].sub(s(b)[k])?,
            Op::Mul(a, b) if a == b && k == 0 => s(a)[0].powi(2)?,
            Op::Mul(a, b) => cauchy(s(a), s(b), k)?,
            Op::Div(a, b) => {
                // c b = a: c_k = (a_k - sum_{j=1}^{k} b_j c_(k-j)) / b_0.
                let (a, b) = (s(a), s(b));
                let mut r = a[k];
                for j in 1..=k {
                    r = r.sub(b[j].mul(own[k - j])?)?;
                }
                r.div(b[0])?
            }
            Op::PowI(a, n) => {
                let a = s(a);
                if k == 0 {
                    a[0].powi(n)?
                } else if n >= 0 {
                    integer_power(a, n, k)?
                } else if !a[0].contains(0.0) {
                    power_coefficient(a, own, f64::from(n), k)?
                } else {
                    return Err(IntervalError::DivisionByZero(a[0]).into());
                }
            }
            Op::PowF(a, e) => {
                let a = s(a);
                if k == 0 {
                    a[0].powf(e)?
                } else if a[0].lo > 0.0 {
                    power_coefficient(a, own, e, k)?
                } else {
                    return Err(IntervalError::Domain {
                        function: "a power's series",
                        argument: a[0],
                        domain: "(0, inf)",
                    }
                    .into());
                }
            }
            Op::Call(f, a) => return self.call(slot, f, s(a), own, aux, k),
            Op::Min(a, b) | Op::Max(a, b) => {
                let (p, q) = (s(a)[0], s(b)[0]);
                let first = match op {
                    Op::Min(..) => p.hi < q.lo,
                    _ => p.lo > q.hi,
                };
                let second = match op {
                    Op::Min(..) => q.hi < p.lo,
                    _ => q.lo > p.hi,
                };
                if first {
                    s(a)[k]
                } else if second {
                    s(b)[k]
                } else {
                    return Err(self.refused(slot, "the two arguments' enclosures overlap"));
                }
            }
            Op::Sign(a) => {
                let a = s(a)[0];
                if a.lo > 0.0 {
                    constant(point(1.0))
                } else if a.hi < 0.0 {
                    constant(point(-1.0))
                } else {
                    return Err(self.refused(slot, "it contains 0"));
                }
            }
            Op::Choose(a, b, p, q) => {
                let (l, r) = (s(a)[0], s(b)[0]);
                if l.hi < r.lo {
                    s(p)[k]
                } else if l.lo >= r.hi {
                    s(q)[k]
                } else {
                    return Err(self.refused(slot, "the comparison is not decided over it"));
                }
            }
        };
        Ok((value, None))
    }

    /// Coefficient `k` of `f(a)`, its own coefficients below `k` in `own` and its auxiliary
    /// series in `aux`.
    fn call(
        &self,
        slot: usize,
        f: Func,
        a: &[Interval],
        own: &[Interval],
        aux: &[Interval],
        k: usize,
    ) -> Result<(Interval, Option<Interval>), TaylorError> {
        let one = point(1.0);
        Ok(match f {
            // sin and cos: s' = a' c, c' = -a' s; the partner is the auxiliary series.
            Func::Sin | Func::Cos | Func::Sinh | Func::Cosh => {
                if k == 0 {
                    let (value, partner) = match f {
                        Func::Sin => (a[0].sin()?, a[0].cos()?),
                        Func::Cos => (a[0].cos()?, a[0].sin()?),
                        Func::Sinh => (a[0].sinh()?, a[0].cosh()?),
                        _ => (a[0].cosh()?, a[0].sinh()?),
                    };
                    (value, Some(partner))
                } else {
                    let value = integral_of_product(a, aux, k)?;
                    let partner = integral_of_product(a, own, k)?;
                    // d/dt cos = -a' sin; the hyperbolic pair has no sign change.
                    let (value, partner) = match f {
                        Func::Sin => (value, -partner),
                        Func::Cos => (-value, partner),
                        _ => (value, partner),
                    };
                    (value, Some(partner))
                }
            }
            Func::Exp => {
                if k == 0 {
                    (a[0].exp()?, None)
                } else {
                    (integral_of_product(a, own, k)?, None)
                }
            }
            Func::Log => {
                if k == 0 {
                    (a[0].log()?, None)
                } else {
                    // a l' = a': l_k = (a_k - (1/k) sum_{j=1}^{k-1} j l_j a_(k-j)) / a_0.
                    let mut s = point(0.0);
                    for j in 1..k {
                        s = s.add(scaled(own[j].mul(a[k - j])?, j as f64)?)?;
                    }
                    (a[k].sub(s.div(point(k as f64))?)?.div(a[0])?, None)
                }
            }
            Func::Sqrt => {
                if k == 0 {
                    (a[0].sqrt()?, None)
                } else {
                    // s^2 = a: s_k = (a_k - sum_{j=1}^{k-1} s_j s_(k-j)) / (2 s_0).
                    let mut r = a[k];
                    for j in 1..k {
                        r = r.sub(own[j].mul(own[k - j])?)?;
                    }
                    (r.div(scaled(own[0], 2.0)?)?, None)
                }
            }
            // tan' = a' (1 + tan^2), tanh' = a' (1 - tanh^2): the auxiliary series is the
            // bracket, its coefficient k from the function's coefficients up to k.
            Func::Tan | Func::Tanh => {
                let sign = if f == Func::Tan { 1.0 } else { -1.0 };
                let value = if k == 0 {
                    if f == Func::Tan {
                        a[0].tan()?
                    } else {
                        a[0].tanh()?
                    }
                } else {
                    integral_of_product(a, aux, k)?
                };
                let mut t = own.to_vec();
                t.push(value);
                let bracket = scaled(cauchy(&t, &t, k)?, sign)?;
                let bracket = if k == 0 { one.add(bracket)? } else { bracket };
                (value, Some(bracket))
            }
            // atan' = a' / (1 + a^2), asin' = a' / sqrt(1 - a^2), acos = pi/2 - asin: the
            // auxiliary series is the factor of a'.
            Func::Atan | Func::Asin | Func::Acos => {
                let square = |m: usize| cauchy(a, a, m);
                let g = |m: usize| -> Result<Interval, IntervalError> {
                    let sq = square(m)?;
                    match (f, m) {
                        (Func::Atan, 0) => one.add(sq),
                        (Func::Atan, _) => Ok(sq),
                        (_, 0) => one.sub(sq),
                        _ => Ok(-sq),
                    }
                };
                let gs: Vec<Interval> = (0..=k).map(g).collect::<Result<_, _>>()?;
                let factor = if k == 0 {
                    if f == Func::Atan {
                        one.div(gs[0])?
                    } else {
                        gs[0].powf(-0.5)?
                    }
                } else if f == Func::Atan {
                    // r g = 1: r_k = -(sum_{j=1}^{k} g_j r_(k-j)) / g_0.
                    let mut s = point(0.0);
                    for j in 1..=k {
                        s = s.add(gs[j].mul(aux[k - j])?)?;
                    }
                    (-s).div(gs[0])?
                } else {
                    if gs[0].lo <= 0.0 {
                        return Err(IntervalError::Domain {
                            function: "asin's series",
                            argument: a[0],
                            domain: "(-1, 1)",
                        }
                        .into());
                    }
                    power_coefficient(&gs, aux, -0.5, k)?
                };
                let value = if k == 0 {
                    match f {
                        Func::Atan => a[0].atan()?,
                        Func::Asin => a[0].asin()?,
                        _ => a[0].acos()?,
                    }
                } else {
                    let mut r = aux.to_vec();
                    r.push(factor);
                    let v = integral_of_product(a, &r, k)?;
                    if f == Func::Acos { -v } else { v }
                };
                (value, Some(factor))
            }
            Func::Abs => {
                if a[0].lo > 0.0 {
                    (a[k], None)
                } else if a[0].hi < 0.0 {
                    (-a[k], None)
                } else {
                    return Err(self.refused(slot, "it contains 0"));
                }
            }
            Func::Sinc | Func::Dsinc => {
                return Err(self.refused(
                    slot,
                    "this mode has no series for sinc and dsinc; write sin(z) / z",
                ));
            }
        })
    }
}
