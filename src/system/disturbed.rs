//! The two uncertainties a system may carry, and the system under one fixed disturbance
//! value (what the sampled abstraction and the closed loop integrate).

use super::{ControlSystem, GrowthMatrix, Input, State};
use crate::geometry::Hyperbox;

/// Bounds of an additive disturbance and of a measurement error, per state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uncertainty<const N: usize> {
    /// `w`: `xdot = f(x, u) + d(t)` with `|d_i(t)| <= w_i`.
    pub disturbance: State<N>,
    /// `z`: the controller reads `x + e` with `|e_i| <= z_i`.
    pub measurement_error: State<N>,
}

impl<const N: usize> Uncertainty<N> {
    pub fn none() -> Self {
        Self {
            disturbance: [0.0; N],
            measurement_error: [0.0; N],
        }
    }

    pub fn has_disturbance(&self) -> bool {
        self.disturbance.iter().any(|&w| w != 0.0)
    }

    pub fn has_measurement_error(&self) -> bool {
        self.measurement_error.iter().any(|&z| z != 0.0)
    }

    /// Neither is present: the system is exact and the one-point initial set has an exact
    /// outcome.
    pub fn is_none(&self) -> bool {
        !self.has_disturbance() && !self.has_measurement_error()
    }

    /// `b` grown by the measurement error on every side.
    pub fn inflate(&self, b: &Hyperbox<N>) -> Hyperbox<N> {
        Hyperbox {
            lower: std::array::from_fn(|i| b.lower[i] - self.measurement_error[i]),
            upper: std::array::from_fn(|i| b.upper[i] + self.measurement_error[i]),
        }
    }
}

/// `xdot = f(x, u) + d` with a fixed disturbance value `d`: the system a sampled trajectory
/// or one fine step of the closed loop integrates. It has no closed-form flow.
pub struct Disturbed<'a, S, const N: usize> {
    pub system: &'a S,
    pub value: State<N>,
}

impl<S, const N: usize, const M: usize> ControlSystem<N, M> for Disturbed<'_, S, N>
where
    S: ControlSystem<N, M>,
{
    type InputTerms = S::InputTerms;
    type ExactPass = ();

    fn name(&self) -> &'static str {
        self.system.name()
    }

    fn input_terms(&self, u: &Input<M>) -> Self::InputTerms {
        self.system.input_terms(u)
    }

    fn vector_field_with(&self, x: &State<N>, terms: &Self::InputTerms) -> State<N> {
        let f = self.system.vector_field_with(x, terms);
        std::array::from_fn(|i| f[i] + self.value[i])
    }

    fn growth_bound(&self, u: &Input<M>, states: &Hyperbox<N>) -> GrowthMatrix<N> {
        self.system.growth_bound(u, states)
    }

    fn given_growth_bound(&self, u: &Input<M>) -> Option<GrowthMatrix<N>> {
        self.system.given_growth_bound(u)
    }

    fn field_enclosure(&self, u: &Input<M>, region: &Hyperbox<N>) -> Hyperbox<N> {
        let f = self.system.field_enclosure(u, region);
        Hyperbox {
            lower: std::array::from_fn(|i| f.lower[i] + self.value[i]),
            upper: std::array::from_fn(|i| f.upper[i] + self.value[i]),
        }
    }

    fn invariant_dims(&self) -> [bool; N] {
        self.system.invariant_dims()
    }
}
