//! The frictionless simple pendulum of the paper, section V-B:
//! `theta' = omega`, `omega' = -(g / l) sin(theta) + u`.

use super::{
    ControlSystem, GrowthMatrix, Input, State, scaled_range, sin_range, sup_abs_cos,
    widen_for_rounding,
};
use crate::geometry::Hyperbox;

/// Which Jacobian bound the pendulum reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianBound {
    /// `[[0, 1], [(g/l) sup|cos theta|, 0]]`: a true bound, the default.
    Exact,
    /// The transpose `[[0, (g/l) sup|cos theta|], [1, 0]]`. A diagnostic only: it reproduces
    /// the slip of a column-major matrix literal (DESIGN.md section 5), is known to be
    /// unsound, and fails the Jacobian-bound check.
    Transposed,
}

#[derive(Clone, Copy, Debug)]
pub struct Pendulum {
    /// Gravity [m/s^2].
    pub g: f64,
    /// Rod length [m].
    pub l: f64,
    pub bound: JacobianBound,
}

impl Pendulum {
    pub fn new(g: f64, l: f64) -> Self {
        Self {
            g,
            l,
            bound: JacobianBound::Exact,
        }
    }
}

impl ControlSystem<2, 1> for Pendulum {
    type InputTerms = f64;
    /// The pendulum's flow has no closed form: RK4 everywhere.
    type ExactPass = ();

    fn name(&self) -> &'static str {
        "pendulum"
    }

    fn input_terms(&self, u: &Input<1>) -> f64 {
        u[0]
    }

    fn vector_field_with(&self, x: &State<2>, u: &f64) -> State<2> {
        [x[1], -(self.g / self.l) * x[0].sin() + u]
    }

    fn growth_bound(&self, _u: &Input<1>, states: &Hyperbox<2>) -> GrowthMatrix<2> {
        // d(omega')/d(theta) = -(g/l) cos(theta); every other entry is 0 or 1.
        let k = (self.g / self.l) * sup_abs_cos(states.lower[0], states.upper[0]);
        match self.bound {
            JacobianBound::Exact => GrowthMatrix::<2>::new(0.0, 1.0, k, 0.0),
            JacobianBound::Transposed => GrowthMatrix::<2>::new(0.0, k, 1.0, 0.0),
        }
    }

    fn field_enclosure(&self, u: &Input<1>, region: &Hyperbox<2>) -> Hyperbox<2> {
        // theta' = omega; omega' = -(g/l) sin(theta) + u.
        let s = scaled_range(
            sin_range(region.lower[0], region.upper[0]),
            -(self.g / self.l),
        );
        widen_for_rounding(Hyperbox {
            lower: [region.lower[1], s.0 + u[0]],
            upper: [region.upper[1], s.1 + u[0]],
        })
    }
}
