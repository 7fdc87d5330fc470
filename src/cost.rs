//! Transition costs. A cost model gives the concrete cost `c1(x, (u, tau))` and an abstract
//! cost `c2(q, (u, tau)) >= max over x in q of c1`, which is what lets the abstract value
//! bound the concrete worst-case cost (paper, Theorem 3).

use crate::geometry::Hyperbox;

pub trait CostModel<const N: usize, const M: usize>: Sync {
    fn name(&self) -> &'static str;

    /// `c1(x, (u, tau))`.
    fn concrete_cost(&self, x: &[f64; N], u: &[f64; M], tau: f64) -> f64;

    /// An upper bound of `c1` over the cell.
    fn abstract_cost(&self, cell: &Hyperbox<N>, u: &[f64; M], tau: f64) -> f64;

    /// Whether `abstract_cost` ignores the cell, so that one value per action serves every
    /// cell (the synthesis then looks it up instead of building each cell's box).
    fn is_state_independent(&self) -> bool {
        false
    }
}

/// Control effort `|u|^2 tau + epsilon` (paper, section V-B); `epsilon > 0` keeps the cost of
/// a zero input positive, as Proposition 2 needs.
#[derive(Clone, Copy, Debug)]
pub struct Effort {
    pub epsilon: f64,
}

impl<const N: usize, const M: usize> CostModel<N, M> for Effort {
    fn name(&self) -> &'static str {
        "effort"
    }

    fn concrete_cost(&self, _x: &[f64; N], u: &[f64; M], tau: f64) -> f64 {
        u.iter().map(|v| v * v).sum::<f64>() * tau + self.epsilon
    }

    fn abstract_cost(&self, cell: &Hyperbox<N>, u: &[f64; M], tau: f64) -> f64 {
        // State-independent: the bound over the cell is the cost itself.
        self.concrete_cost(&cell.lower, u, tau)
    }

    fn is_state_independent(&self) -> bool {
        true
    }
}

/// Elapsed time `tau` (paper, section V-C).
#[derive(Clone, Copy, Debug)]
pub struct Time;

impl<const N: usize, const M: usize> CostModel<N, M> for Time {
    fn name(&self) -> &'static str {
        "time"
    }

    fn concrete_cost(&self, _x: &[f64; N], _u: &[f64; M], tau: f64) -> f64 {
        tau
    }

    fn abstract_cost(&self, _cell: &Hyperbox<N>, _u: &[f64; M], tau: f64) -> f64 {
        tau
    }

    fn is_state_independent(&self) -> bool {
        true
    }
}
