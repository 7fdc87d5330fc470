//! Symbolic differentiation: `d expr / d x_i`, built with the folding constructors so that
//! derivatives of simple terms stay simple (`d(v * cos(theta))/d theta = -(v * sin(theta))`).
//! `abs`, `min` and `max` are differentiated where they are differentiable, and their
//! kinks become [`Expr::Sign`] and [`Expr::Choose`], whose enclosures take both sides.

use super::expr::{Expr, Func, Var, same};
use super::parse::{add, div, mul, neg, pow, sub};
use std::collections::HashMap;
use std::sync::Arc;

/// The derivative of `e` with respect to state `i`.
pub fn derivative(e: &Expr, i: usize) -> Expr {
    derivative_by(e, Var::State(i))
}

/// The derivative of `e` with respect to the state or input `var` (a closed-form flow's
/// time is an input of its expressions).
pub fn derivative_by(e: &Expr, var: Var) -> Expr {
    Derivative {
        var,
        memo: HashMap::new(),
    }
    .of(e)
}

/// One differentiation, remembering the derivative of each node it has seen: a shared
/// subexpression (a definition used twice, the running product of a long product) is
/// differentiated once, so the work is linear in the expression's distinct nodes.
struct Derivative {
    var: Var,
    memo: HashMap<*const Expr, Expr>,
}

impl Derivative {
    fn of(&mut self, e: &Expr) -> Expr {
        if let Some(d) = self.memo.get(&(e as *const Expr)) {
            return d.clone();
        }
        let d = self.fresh(e);
        self.memo.insert(e as *const Expr, d.clone());
        d
    }

    fn fresh(&mut self, e: &Expr) -> Expr {
        let var = self.var;
        let mut d = |x: &Arc<Expr>| self.of(x);
        match e {
            Expr::Num(_) => Expr::Num(0.0),
            Expr::Var(v) => Expr::Num(if *v == var { 1.0 } else { 0.0 }),
            Expr::Neg(a) => neg(d(a)),
            Expr::Add(a, b) => add(d(a), d(b)),
            Expr::Sub(a, b) => sub(d(a), d(b)),
            Expr::Mul(a, b) => add(mul(d(a), (**b).clone()), mul((**a).clone(), d(b))),
            Expr::Div(a, b) => {
                let (da, db) = (d(a), d(b));
                if db == Expr::Num(0.0) {
                    div(da, (**b).clone())
                } else {
                    div(
                        sub(mul(da, (**b).clone()), mul((**a).clone(), db)),
                        pow((**b).clone(), 2.0),
                    )
                }
            }
            Expr::PowI(a, n) => mul(
                mul(
                    Expr::Num(f64::from(*n)),
                    pow((**a).clone(), f64::from(*n - 1)),
                ),
                d(a),
            ),
            Expr::PowF(a, x) => mul(mul(Expr::Num(*x), pow((**a).clone(), x - 1.0)), d(a)),
            Expr::Call(f, a) => {
                let da = d(a);
                if da == Expr::Num(0.0) {
                    return Expr::Num(0.0);
                }
                let a = (**a).clone();
                let call = |f: Func, x: Expr| Expr::Call(f, Arc::new(x));
                let outer = match f {
                    Func::Sin => call(Func::Cos, a),
                    Func::Cos => neg(call(Func::Sin, a)),
                    Func::Tan => add(Expr::Num(1.0), pow(call(Func::Tan, a), 2.0)),
                    Func::Asin => div(
                        Expr::Num(1.0),
                        call(Func::Sqrt, sub(Expr::Num(1.0), pow(a, 2.0))),
                    ),
                    Func::Acos => neg(div(
                        Expr::Num(1.0),
                        call(Func::Sqrt, sub(Expr::Num(1.0), pow(a, 2.0))),
                    )),
                    Func::Atan => div(Expr::Num(1.0), add(Expr::Num(1.0), pow(a, 2.0))),
                    Func::Exp => call(Func::Exp, a),
                    Func::Log => div(Expr::Num(1.0), a),
                    Func::Sqrt => div(Expr::Num(0.5), call(Func::Sqrt, a)),
                    Func::Abs => Expr::Sign(Arc::new(a)),
                    Func::Sinh => call(Func::Cosh, a),
                    Func::Cosh => call(Func::Sinh, a),
                    Func::Tanh => sub(Expr::Num(1.0), pow(call(Func::Tanh, a), 2.0)),
                    Func::Sinc => call(Func::Dsinc, a),
                    // sinc'' = -sinc - 2 sinc' / z: undefined at 0 as written, so an
                    // enclosure there is refused rather than wrong.
                    Func::Dsinc => neg(add(
                        call(Func::Sinc, a.clone()),
                        div(mul(Expr::Num(2.0), call(Func::Dsinc, a.clone())), a),
                    )),
                };
                mul(outer, da)
            }
            Expr::Min(a, b) => choose(a, b, d(a), d(b)),
            Expr::Max(a, b) => choose(a, b, d(b), d(a)),
            Expr::Sign(_) => Expr::Num(0.0),
            Expr::Choose {
                a,
                b,
                if_less,
                otherwise,
            } => choose(a, b, d(if_less), d(otherwise)),
        }
    }
}

fn choose(a: &Arc<Expr>, b: &Arc<Expr>, if_less: Expr, otherwise: Expr) -> Expr {
    if same(&if_less, &otherwise) {
        return if_less;
    }
    Expr::Choose {
        a: a.clone(),
        b: b.clone(),
        if_less: Arc::new(if_less),
        otherwise: Arc::new(otherwise),
    }
}
