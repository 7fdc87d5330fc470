//! A closed-form flow given with the equations: `flow = [...]`, the state `t` seconds after
//! the start under a held input, written with the states' names for their start values and
//! `t` for the time (an input of its expressions, after the system's own).
//!
//! It is the user's claim, checked before use: `flow(x, 0, u) = x` and
//! `d/dt flow = f(flow, u)`. Each identity is decided symbolically where the derivative and
//! the composition fold to the same expression, and otherwise at sample points by interval
//! arithmetic: at each point the outward-rounded enclosure of the residual holds its exact
//! value, which is 0 where the flow is right, so an enclosure without 0 proves the flow
//! wrong there. A sample can refute a flow, not prove it: the check says which way each
//! equation was decided.

use super::diff::derivative_by;
use super::expr::{Expr, Var, same, sign};
use super::parse::{add, div, mul, neg, pow, sub};
use super::tape::IntervalTape;
use crate::interval::{Interval, IntervalError};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use std::collections::HashMap;
use std::sync::Arc;

/// The flow of a system of `n` states and `m` inputs, with the residuals its check
/// evaluates.
#[derive(Clone, Debug)]
pub struct Flow {
    /// `x_i(t)`: over the states (start values) and the inputs, `t` the input `m`.
    pub exprs: Vec<Expr>,
    /// Each expression as the file writes it, for messages.
    pub text: Vec<String>,
    /// Whether `flow_i(x, 0, u) = x_i` holds as expressions.
    pub starts_symbolically: Vec<bool>,
    /// Whether `d/dt flow_i = f_i(flow, u)` holds as expressions.
    pub solves_symbolically: Vec<bool>,
    /// The flow's expressions and what folding dropped from them (which must be defined
    /// all the same), with the key each came from.
    defined: IntervalTape,
    defined_keys: Vec<String>,
    /// `flow_i(x, 0, u) - x_i` for every `i`, then `d/dt flow_i - f_i(flow, u)`.
    residuals: IntervalTape,
}

/// How the check decided each equation of a flow.
#[derive(Clone, Debug, PartialEq)]
pub struct FlowCheck {
    /// Sample points the numeric check used (every equation is defined at each).
    pub points: usize,
    /// The longest time checked: the flow is checked for times in `[0, checked_to]`.
    pub checked_to: f64,
    /// Per state: `None` where the ODE identity holds symbolically, else the points at
    /// which the residual's enclosure was defined (and held 0).
    pub solves_at: Vec<Option<usize>>,
    pub starts_symbolically: Vec<bool>,
}

impl FlowCheck {
    /// One line: `symbolic` or the points per equation, for the console and `tempo check`.
    pub fn summary(&self, states: &[String]) -> String {
        let each: Vec<String> = states
            .iter()
            .zip(&self.solves_at)
            .map(|(name, at)| match at {
                None => format!("{name}: symbolic"),
                Some(k) => format!("{name}: {k} of {} sample points", self.points),
            })
            .collect();
        format!("flow checked ({})", each.join(", "))
    }
}

/// Why a flow was refused: the key (`system.flow[i]`), and the reason.
#[derive(Clone, Debug, PartialEq)]
pub struct FlowRefusal {
    pub key: String,
    pub message: String,
}

/// The sample points of the numeric check.
pub const FLOW_CHECK_POINTS: usize = 4096;

impl Flow {
    /// The flow `exprs` (with `guards`, what folding dropped from them, and their keys) of
    /// the field `f` with `m` inputs.
    pub fn new(
        exprs: Vec<Expr>,
        text: Vec<String>,
        guards: Vec<(String, Expr)>,
        f: &[Expr],
        m: usize,
    ) -> Self {
        let t = Var::Input(m);
        let n = exprs.len();
        let at_zero: Vec<Expr> = exprs
            .iter()
            .map(|e| substitute(e, &|v| (v == t).then_some(Expr::Num(0.0))))
            .collect();
        let starts: Vec<bool> = (0..n)
            .map(|i| same(&at_zero[i], &Expr::Var(Var::State(i))))
            .collect();
        let rates: Vec<Expr> = exprs.iter().map(|e| derivative_by(e, t)).collect();
        let composed: Vec<Expr> = f
            .iter()
            .map(|fi| {
                substitute(fi, &|v| match v {
                    Var::State(j) => Some(exprs[j].clone()),
                    Var::Input(_) => None,
                })
            })
            .collect();
        let solves: Vec<bool> = (0..n).map(|i| same(&rates[i], &composed[i])).collect();
        let mut residuals: Vec<Expr> = (0..n)
            .map(|i| sub(at_zero[i].clone(), Expr::Var(Var::State(i))))
            .collect();
        residuals.extend((0..n).map(|i| sub(rates[i].clone(), composed[i].clone())));
        let mut defined: Vec<Expr> = exprs.clone();
        let mut defined_keys: Vec<String> = (0..n).map(|i| format!("system.flow[{i}]")).collect();
        for (key, g) in guards {
            defined.push(g);
            defined_keys.push(key);
        }
        Self {
            defined: IntervalTape::new(&defined),
            defined_keys,
            residuals: IntervalTape::new(&residuals),
            starts_symbolically: starts,
            solves_symbolically: solves,
            exprs,
            text,
        }
    }

    /// Checks the flow over the start box `[lower, upper]` for times in `[0, t_max]`, at
    /// [`FLOW_CHECK_POINTS`] seeded points: first at `t_max` at each of `inputs` (the grid
    /// points the rows use), then at uniform starts and times, with every other point at one
    /// of `inputs` and the rest at a uniform input of `input_box` (a timestep search picks
    /// grids of its own). `names` are the states'.
    pub fn check(
        &self,
        (lower, upper): (&[f64], &[f64]),
        inputs: &[Vec<f64>],
        input_box: (&[f64], &[f64]),
        t_max: f64,
        names: &[String],
    ) -> Result<FlowCheck, FlowRefusal> {
        let n = self.exprs.len();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x0f10_c4ec);
        let mut decided = vec![0usize; n];
        let mut first_undecided: Vec<Option<IntervalError>> = vec![None; n];
        let mut refuted: Vec<Option<String>> = vec![None; n];
        let points = FLOW_CHECK_POINTS.max(inputs.len());
        for k in 0..points {
            let on_grid = !inputs.is_empty() && (k < inputs.len() || k % 2 == 0);
            let u: Vec<f64> = if on_grid {
                inputs[k % inputs.len()].clone()
            } else {
                (0..input_box.0.len())
                    .map(|j| {
                        input_box.0[j] + rng.random::<f64>() * (input_box.1[j] - input_box.0[j])
                    })
                    .collect()
            };
            let x: Vec<f64> = (0..n)
                .map(|i| lower[i] + rng.random::<f64>() * (upper[i] - lower[i]))
                .collect();
            let t = if k < inputs.len() {
                t_max
            } else {
                t_max * rng.random::<f64>()
            };
            let xs: Vec<Interval> = x.iter().map(|&v| Interval::point(v)).collect();
            let mut us: Vec<Interval> = u.iter().map(|&v| Interval::point(v)).collect();
            us.push(Interval::point(t));
            let at = || format!("x = {x:?}, u = {u:?}, t = {t}");
            for (r, key) in self
                .defined
                .enclose(&xs, &us)
                .iter()
                .zip(&self.defined_keys)
            {
                if let Err(e) = r {
                    return Err(FlowRefusal {
                        key: key.clone(),
                        message: format!("the flow is undefined at {}: {e}", at()),
                    });
                }
            }
            let residuals = self.residuals.enclose(&xs, &us);
            for i in 0..n {
                if refuted[i].is_some() {
                    continue;
                }
                if !self.starts_symbolically[i]
                    && let Ok(r) = &residuals[i]
                    && !r.contains(0.0)
                {
                    refuted[i] = Some(format!(
                        "`{}` at t = 0 is not the start: it minus {} lies in {r} at {}",
                        self.text[i],
                        names[i],
                        at()
                    ));
                    continue;
                }
                if self.solves_symbolically[i] {
                    continue;
                }
                match &residuals[n + i] {
                    Ok(r) if !r.contains(0.0) => {
                        refuted[i] = Some(format!(
                            "`{}`: its time derivative minus f[{i}] at the flow lies in {r} at \
                             {}, which excludes 0",
                            self.text[i],
                            at()
                        ));
                    }
                    Ok(_) => decided[i] += 1,
                    Err(e) => {
                        first_undecided[i].get_or_insert_with(|| e.clone());
                    }
                }
            }
        }
        // Every equation refuted is named: one wrong expression (the heading's, say) makes
        // the others that read it fail too.
        let wrong: Vec<usize> = (0..n).filter(|&i| refuted[i].is_some()).collect();
        if let Some(&first) = wrong.first() {
            let each: Vec<String> = wrong
                .iter()
                .map(|&i| format!("system.flow[{i}] {}", refuted[i].as_deref().unwrap_or("")))
                .collect();
            return Err(FlowRefusal {
                key: format!("system.flow[{first}]"),
                message: format!(
                    "the flow does not solve the equations (a sign or a factor wrong?): {}",
                    each.join("; ")
                ),
            });
        }
        for i in 0..n {
            if !self.solves_symbolically[i] && 2 * decided[i] < points {
                let why = first_undecided[i]
                    .as_ref()
                    .map_or(String::new(), |e| format!(" (first: {e})"));
                return Err(FlowRefusal {
                    key: format!("system.flow[{i}]"),
                    message: format!(
                        "`{}` could be checked at only {} of {points} sample points: the \
                         enclosure of its time derivative minus f[{i}] is undefined at the \
                         others{why}",
                        self.text[i], decided[i]
                    ),
                });
            }
        }
        Ok(FlowCheck {
            points,
            checked_to: t_max,
            solves_at: (0..n)
                .map(|i| (!self.solves_symbolically[i]).then_some(decided[i]))
                .collect(),
            starts_symbolically: self.starts_symbolically.clone(),
        })
    }
}

/// `e` with each variable `with` maps replaced, folded by the constructors of the parser.
pub fn substitute(e: &Expr, with: &dyn Fn(Var) -> Option<Expr>) -> Expr {
    Substitution {
        with,
        memo: HashMap::new(),
    }
    .of(e)
}

/// One substitution, remembering each shared node's result (as differentiation does).
struct Substitution<'a> {
    with: &'a dyn Fn(Var) -> Option<Expr>,
    memo: HashMap<*const Expr, Expr>,
}

impl Substitution<'_> {
    fn of(&mut self, e: &Expr) -> Expr {
        if let Some(r) = self.memo.get(&(e as *const Expr)) {
            return r.clone();
        }
        let r = self.fresh(e);
        self.memo.insert(e as *const Expr, r.clone());
        r
    }

    fn fresh(&mut self, e: &Expr) -> Expr {
        let mut s = |x: &Arc<Expr>| self.of(x);
        match e {
            Expr::Num(_) => e.clone(),
            Expr::Var(v) => (self.with)(*v).unwrap_or_else(|| e.clone()),
            Expr::Neg(a) => neg(s(a)),
            Expr::Add(a, b) => add(s(a), s(b)),
            Expr::Sub(a, b) => sub(s(a), s(b)),
            Expr::Mul(a, b) => mul(s(a), s(b)),
            Expr::Div(a, b) => div(s(a), s(b)),
            Expr::PowI(a, k) => pow(s(a), f64::from(*k)),
            Expr::PowF(a, p) => pow(s(a), *p),
            Expr::Call(f, a) => match s(a) {
                Expr::Num(x) => Expr::Num(f.apply(x)),
                a => Expr::Call(*f, Arc::new(a)),
            },
            Expr::Min(a, b) => match (s(a), s(b)) {
                (Expr::Num(x), Expr::Num(y)) => Expr::Num(x.min(y)),
                (a, b) => Expr::Min(Arc::new(a), Arc::new(b)),
            },
            Expr::Max(a, b) => match (s(a), s(b)) {
                (Expr::Num(x), Expr::Num(y)) => Expr::Num(x.max(y)),
                (a, b) => Expr::Max(Arc::new(a), Arc::new(b)),
            },
            Expr::Sign(a) => match s(a) {
                Expr::Num(x) => Expr::Num(sign(x)),
                a => Expr::Sign(Arc::new(a)),
            },
            Expr::Choose {
                a,
                b,
                if_less,
                otherwise,
            } => Expr::Choose {
                a: Arc::new(s(a)),
                b: Arc::new(s(b)),
                if_less: Arc::new(s(if_less)),
                otherwise: Arc::new(s(otherwise)),
            },
        }
    }
}
