//! What a closed-form flow computes of its start alone. A flow is evaluated at every time of
//! a step for each start state; the subexpressions that read the start but not the time
//! (`cos(alpha + theta)` in the vehicle's angle-sum form) take the same value at every one of
//! those times. They are taken out as extra states, computed once per start by a tape of
//! their own, and the flow's tape reads them: the same operations on the same operands, so
//! the same values bit for bit, with the work of the start paid once instead of per time.

use super::expr::{Expr, Var};
use std::collections::HashMap;
use std::sync::Arc;

/// A flow of `n` states split in two.
#[derive(Clone, Debug)]
pub struct StartSplit {
    /// The subexpressions that read a start state and not the time, over the states and
    /// the system's inputs: the extra states `n`, `n + 1`, ... of [`StartSplit::flow`].
    pub start: Vec<Expr>,
    /// The flow with each of them replaced by its extra state.
    pub flow: Vec<Expr>,
}

/// Splits `flow` (over `n` states and inputs, the time being `time`). The split is empty
/// (`start` empty, `flow` as given) where no subexpression but a bare state reads the
/// start without the time.
pub fn split_start(flow: &[Expr], n: usize, time: Var) -> StartSplit {
    let mut split = Splitter {
        n,
        time,
        reads: HashMap::new(),
        rewritten: HashMap::new(),
        start: Vec::new(),
    };
    let flow = flow.iter().map(|e| split.rewrite(e)).collect();
    StartSplit {
        start: split.start,
        flow,
    }
}

struct Splitter {
    n: usize,
    time: Var,
    /// Per node: (reads a state, reads the time).
    reads: HashMap<*const Expr, (bool, bool)>,
    /// Per node: what it became (shared nodes stay shared).
    rewritten: HashMap<*const Expr, Expr>,
    start: Vec<Expr>,
}

impl Splitter {
    fn reads(&mut self, e: &Expr) -> (bool, bool) {
        if let Some(&r) = self.reads.get(&(e as *const Expr)) {
            return r;
        }
        let r = match e {
            Expr::Num(_) => (false, false),
            Expr::Var(v) => (matches!(v, Var::State(_)), *v == self.time),
            _ => e.children().into_iter().fold((false, false), |acc, c| {
                let r = self.reads(c);
                (acc.0 | r.0, acc.1 | r.1)
            }),
        };
        self.reads.insert(e as *const Expr, r);
        r
    }

    fn rewrite(&mut self, e: &Expr) -> Expr {
        if let Some(r) = self.rewritten.get(&(e as *const Expr)) {
            return r.clone();
        }
        let r = match self.reads(e) {
            (true, false) if !matches!(e, Expr::Var(_)) => {
                // A term written twice (`cos(alpha + theta)` in both positions) is one
                // start value.
                let k = match self.start.iter().position(|s| s == e) {
                    Some(k) => k,
                    None => {
                        self.start.push(e.clone());
                        self.start.len() - 1
                    }
                };
                Expr::Var(Var::State(self.n + k))
            }
            (true, true) => self.rebuilt(e),
            // Nothing of the start in it: as it is.
            _ => e.clone(),
        };
        self.rewritten.insert(e as *const Expr, r.clone());
        r
    }

    /// `e` with its children rewritten, the same operation (nothing folded: the values
    /// must stay those of the flow as given).
    fn rebuilt(&mut self, e: &Expr) -> Expr {
        let mut s = |a: &Arc<Expr>| Arc::new(self.rewrite(a));
        match e {
            Expr::Num(_) | Expr::Var(_) => e.clone(),
            Expr::Neg(a) => Expr::Neg(s(a)),
            Expr::Add(a, b) => Expr::Add(s(a), s(b)),
            Expr::Sub(a, b) => Expr::Sub(s(a), s(b)),
            Expr::Mul(a, b) => Expr::Mul(s(a), s(b)),
            Expr::Div(a, b) => Expr::Div(s(a), s(b)),
            Expr::PowI(a, k) => Expr::PowI(s(a), *k),
            Expr::PowF(a, p) => Expr::PowF(s(a), *p),
            Expr::Call(f, a) => Expr::Call(*f, s(a)),
            Expr::Min(a, b) => Expr::Min(s(a), s(b)),
            Expr::Max(a, b) => Expr::Max(s(a), s(b)),
            Expr::Sign(a) => Expr::Sign(s(a)),
            Expr::Choose {
                a,
                b,
                if_less,
                otherwise,
            } => Expr::Choose {
                a: s(a),
                b: s(b),
                if_less: s(if_less),
                otherwise: s(otherwise),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::equations::tape::Tape;
    use rand::rngs::Xoshiro256PlusPlus;
    use rand::{RngExt, SeedableRng};

    fn var(v: Var) -> Arc<Expr> {
        Arc::new(Expr::Var(v))
    }

    /// `x + v t (cos(th + a) cos(w t) - sin(th + a) sin(w t))`, `y + w t`: states x, th;
    /// inputs a, v, w; time the input 3.
    fn angle_sum_flow() -> Vec<Expr> {
        let (x, th) = (var(Var::State(0)), var(Var::State(1)));
        let (a, v, w, t) = (
            var(Var::Input(0)),
            var(Var::Input(1)),
            var(Var::Input(2)),
            var(Var::Input(3)),
        );
        let phi = Arc::new(Expr::Add(th.clone(), a));
        let wt = Arc::new(Expr::Mul(w, t.clone()));
        let cos =
            |e: &Arc<Expr>| Arc::new(Expr::Call(crate::equations::expr::Func::Cos, e.clone()));
        let sin =
            |e: &Arc<Expr>| Arc::new(Expr::Call(crate::equations::expr::Func::Sin, e.clone()));
        let turn = Arc::new(Expr::Sub(
            Arc::new(Expr::Mul(cos(&phi), cos(&wt))),
            Arc::new(Expr::Mul(sin(&phi), sin(&wt))),
        ));
        let length = Arc::new(Expr::Mul(v, t));
        vec![
            Expr::Add(x, Arc::new(Expr::Mul(length, turn))),
            Expr::Add(th, wt),
        ]
    }

    #[test]
    fn the_start_terms_are_taken_out_and_the_values_stay_bit_for_bit() {
        let flow = angle_sum_flow();
        let split = split_start(&flow, 2, Var::Input(3));
        // cos(th + a) and sin(th + a) read the start and not the time; th + a itself only
        // inside them, and the bare th of the heading stays.
        assert_eq!(split.start.len(), 2, "{:?}", split.start);
        let (whole, start, rest) = (
            Tape::new(&flow),
            Tape::new(&split.start),
            Tape::new(&split.flow),
        );
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        for _ in 0..2_000 {
            let x: [f64; 2] = std::array::from_fn(|_| rng.random_range(-4.0..4.0));
            let u: Vec<f64> = (0..4).map(|_| rng.random_range(-2.0..2.0)).collect();
            let mut want = [0.0; 2];
            whole.eval(&x, &u, &whole.terms(&u), &mut want);
            let mut s = [0.0; 2];
            start.eval(&x, &u[..3], &start.terms(&u[..3]), &mut s);
            let extended = [x[0], x[1], s[0], s[1]];
            let mut got = [0.0; 2];
            rest.eval(&extended, &u, &rest.terms(&u), &mut got);
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{x:?} {u:?}");
        }
    }

    /// The vehicle's flow writes `cos(alpha + theta)` in two outputs, parsed as two nodes:
    /// they are one start value.
    #[test]
    fn a_start_term_written_twice_is_one_start_value() {
        let (x, th, t) = (var(Var::State(0)), var(Var::State(1)), var(Var::Input(0)));
        let cos_th = || {
            Arc::new(Expr::Call(
                crate::equations::expr::Func::Cos,
                var(Var::State(1)),
            ))
        };
        let flow = vec![
            Expr::Add(x, Arc::new(Expr::Mul(t.clone(), cos_th()))),
            Expr::Add(th, Arc::new(Expr::Mul(t, cos_th()))),
        ];
        let split = split_start(&flow, 2, Var::Input(0));
        assert_eq!(split.start.len(), 1, "{:?}", split.start);
    }

    #[test]
    fn a_flow_whose_start_terms_all_read_the_time_splits_into_nothing() {
        // x + v t: the start x is read bare.
        let flow = vec![Expr::Add(
            var(Var::State(0)),
            Arc::new(Expr::Mul(var(Var::Input(0)), var(Var::Input(1)))),
        )];
        let split = split_start(&flow, 1, Var::Input(1));
        assert!(split.start.is_empty());
    }
}
