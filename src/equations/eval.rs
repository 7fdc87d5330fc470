//! Evaluating an expression at a point, and enclosing its range over a box of states with
//! the inputs fixed (or over a box of inputs) in outward-rounded interval arithmetic.

use super::expr::{Expr, Func, Var, same, sign};
use crate::interval::{Interval, IntervalError};

/// `e` at states `x` and inputs `u`.
pub fn eval(e: &Expr, x: &[f64], u: &[f64]) -> f64 {
    let v = |a: &Expr| eval(a, x, u);
    match e {
        Expr::Num(c) => *c,
        Expr::Var(Var::State(i)) => x[*i],
        Expr::Var(Var::Input(j)) => u[*j],
        Expr::Neg(a) => -v(a),
        Expr::Add(a, b) => v(a) + v(b),
        Expr::Sub(a, b) => v(a) - v(b),
        Expr::Mul(a, b) => v(a) * v(b),
        Expr::Div(a, b) => v(a) / v(b),
        Expr::PowI(a, n) => v(a).powi(*n),
        Expr::PowF(a, p) => v(a).powf(*p),
        Expr::Call(f, a) => f.apply(v(a)),
        Expr::Min(a, b) => v(a).min(v(b)),
        Expr::Max(a, b) => v(a).max(v(b)),
        Expr::Sign(a) => sign(v(a)),
        Expr::Choose {
            a,
            b,
            if_less,
            otherwise,
        } => {
            if v(a) < v(b) {
                v(if_less)
            } else {
                v(otherwise)
            }
        }
    }
}

/// An enclosure of `e` over the states `x` and inputs `u`, each an interval.
pub fn enclose(e: &Expr, x: &[Interval], u: &[Interval]) -> Result<Interval, IntervalError> {
    let v = |a: &Expr| enclose(a, x, u);
    Ok(match e {
        Expr::Num(c) => Interval::point(*c),
        Expr::Var(Var::State(i)) => x[*i],
        Expr::Var(Var::Input(j)) => u[*j],
        Expr::Neg(a) => -v(a)?,
        Expr::Add(a, b) => v(a)?.add(v(b)?)?,
        Expr::Sub(a, b) => v(a)?.sub(v(b)?)?,
        Expr::Mul(a, b) => {
            // `a * a` is a square: never negative.
            if same(a, b) {
                v(a)?.powi(2)?
            } else {
                v(a)?.mul(v(b)?)?
            }
        }
        Expr::Div(a, b) => v(a)?.div(v(b)?)?,
        Expr::PowI(a, n) => v(a)?.powi(*n)?,
        Expr::PowF(a, p) => v(a)?.powf(*p)?,
        Expr::Call(f, a) => enclose_call(*f, v(a)?)?,
        Expr::Min(a, b) => v(a)?.min(v(b)?),
        Expr::Max(a, b) => v(a)?.max(v(b)?),
        Expr::Sign(a) => {
            let a = v(a)?;
            Interval::new(sign(a.lo), sign(a.hi))
        }
        Expr::Choose {
            a,
            b,
            if_less,
            otherwise,
        } => {
            let (a, b) = (v(a)?, v(b)?);
            if a.hi < b.lo {
                v(if_less)?
            } else if a.lo > b.hi {
                v(otherwise)?
            } else {
                v(if_less)?.hull(v(otherwise)?)
            }
        }
    })
}

/// An enclosure of `f` over `a`.
pub fn enclose_call(f: Func, a: Interval) -> Result<Interval, IntervalError> {
    match f {
        Func::Sin => a.sin(),
        Func::Cos => a.cos(),
        Func::Tan => a.tan(),
        Func::Asin => a.asin(),
        Func::Acos => a.acos(),
        Func::Atan => a.atan(),
        Func::Exp => a.exp(),
        Func::Log => a.log(),
        Func::Sqrt => a.sqrt(),
        Func::Abs => Ok(a.abs()),
        Func::Sinh => a.sinh(),
        Func::Cosh => a.cosh(),
        Func::Tanh => a.tanh(),
        Func::Sinc => a.sinc(),
        Func::Dsinc => a.dsinc(),
    }
}
