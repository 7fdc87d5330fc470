//! Continuous-time control systems `xdot = f(x, u)` and their growth bounds.

mod disturbed;
mod ode;

pub use disturbed::{Disturbed, Uncertainty};
pub use ode::{Ode, OdeTerms};

use crate::geometry::Hyperbox;
pub use crate::special::sinc;
use nalgebra::SMatrix;

/// A state of an `N`-dimensional system.
pub type State<const N: usize> = [f64; N];
/// An input of an `M`-dimensional input space.
pub type Input<const M: usize> = [f64; M];
/// A growth-bound matrix `L(u)`.
pub type GrowthMatrix<const N: usize> = SMatrix<f64, N, N>;

/// A continuous-time system with `N` states and `M` inputs.
///
/// The vector field is split in two so that integrators can compute the terms that depend on
/// the input only (trigonometry of a steering angle, say) once per constant-input segment
/// rather than in every Runge-Kutta stage.
pub trait ControlSystem<const N: usize, const M: usize>: Sync {
    /// Whatever of `f` depends on `u` alone, precomputed.
    type InputTerms: Copy + Send + Sync;

    fn name(&self) -> &'static str;

    fn input_terms(&self, u: &Input<M>) -> Self::InputTerms;

    /// `f(x, u)` with the input-only terms given.
    fn vector_field_with(&self, x: &State<N>, terms: &Self::InputTerms) -> State<N>;

    /// `f(x, u)`.
    fn vector_field(&self, x: &State<N>, u: &Input<M>) -> State<N> {
        self.vector_field_with(x, &self.input_terms(u))
    }

    /// The change of the state over one classical RK4 step of length `h`. A system may
    /// compute it faster (the equations compile the four stages into one function), but
    /// must give [`classical_rk4_increment`]'s value bit for bit.
    fn rk4_increment(&self, x: &State<N>, terms: &Self::InputTerms, h: f64) -> State<N> {
        classical_rk4_increment(self, terms, x, h)
    }

    /// The state after `steps` classical RK4 steps of length `h` from `x`, each step
    /// `x + rk4_increment(x)`. A system may run them faster (the equations run them in one
    /// call of compiled code), but must give this loop's value bit for bit.
    fn rk4_steps(&self, x: &State<N>, terms: &Self::InputTerms, h: f64, steps: u32) -> State<N> {
        rk4_steps_by_increments(self, terms, x, h, steps)
    }

    /// A Metzler matrix `L(u)` bounding the Jacobian `df/dx(x, u)` over `states`:
    /// `L_ii >= sup df_i/dx_i` and `L_ij >= sup |df_i/dx_j|` for `i != j`. It is what makes
    /// `exp(L(u) t) r0` a growth bound (Reissig et al., Definition VIII.2).
    fn growth_bound(&self, u: &Input<M>, states: &Hyperbox<N>) -> GrowthMatrix<N>;

    /// The growth-bound matrix `L(u)` the experiment file gives, over the whole state box,
    /// for rows that use it ([`crate::abstraction::BoundScope::Given`]); `None` (the
    /// default) where the file gives none. It is the user's claim, checked before use
    /// against the derived bound and sampled Jacobians.
    fn given_growth_bound(&self, _u: &Input<M>) -> Option<GrowthMatrix<N>> {
        None
    }

    /// `L(u)` over `states`, or the given matrix where `given` asks for it and there is one.
    fn growth_bound_or_given(
        &self,
        u: &Input<M>,
        states: &Hyperbox<N>,
        given: bool,
    ) -> GrowthMatrix<N> {
        given
            .then(|| self.given_growth_bound(u))
            .flatten()
            .unwrap_or_else(|| self.growth_bound(u, states))
    }

    /// A box that contains `f(x, u)` for every `x` in `region` (an interval enclosure of the
    /// vector field). It is what bounds the motion between two integration substeps in the
    /// reach tube: an enclosure too small breaks the tube's soundness, which
    /// `tests/reach_tube.rs` checks against sampled vector fields.
    fn field_enclosure(&self, u: &Input<M>, region: &Hyperbox<N>) -> Hyperbox<N>;

    /// The dimensions `f` does not depend on: shifting a state along them shifts its whole
    /// trajectory by the same amount (the vehicle's position). Builders use it to integrate
    /// once per class of cells instead of once per cell; claiming a dimension that `f` does
    /// read would be wrong, which `tests/jacobian_bounds.rs` checks. None by default.
    fn invariant_dims(&self) -> [bool; N] {
        [false; N]
    }

    /// The field's tape for the Taylor coefficients of validated integration
    /// ([`crate::validated`]); `None` (the default) for a system not written as equations.
    fn taylor_tape(&self) -> Option<&crate::equations::taylor::TaylorTape> {
        None
    }

    /// The bounds of the additive disturbance `w` (`xdot = f(x, u) + w`, `|w_i| <= w_i` at
    /// every time) and of the measurement error (the controller reads `x + e`,
    /// `|e_i| <= z_i`). Zero by default.
    fn uncertainty(&self) -> Uncertainty<N> {
        Uncertainty::none()
    }

    /// What the exact flow of one input needs at a list of times, computed once and used
    /// for every start state; `()` for a system whose flow has no closed form.
    type ExactPass: Send + Sync;

    /// The exact flow of the input `terms` at `times` (seconds after the start), prepared;
    /// `None` (the default) where the flow has no closed form. Where it is given, sampled
    /// abstractions, their validation and the closed loop integrate with it instead of RK4:
    /// it is the system itself. The growth-bound builder and its checks stay on RK4, the
    /// integrator their bounds are computed for. `tests/exact_flow.rs` checks it against RK4
    /// at a very fine step.
    fn exact_pass(&self, _terms: &Self::InputTerms, _times: &[f64]) -> Option<Self::ExactPass> {
        None
    }

    /// The states at the times of `pass` from `x0`, one per time, written to `out` (as long
    /// as the times). Only called with a pass that [`ControlSystem::exact_pass`] made.
    fn exact_states(&self, _pass: &Self::ExactPass, _x0: &State<N>, _out: &mut [State<N>]) {
        unreachable!("{}: exact_states without an exact pass", self.name())
    }

    /// The exact state `t` seconds after `x` under the held input, where the flow has a
    /// closed form.
    fn exact_flow(&self, x: &State<N>, terms: &Self::InputTerms, t: f64) -> Option<State<N>> {
        let pass = self.exact_pass(terms, &[t])?;
        let mut out = [*x];
        self.exact_states(&pass, x, &mut out);
        Some(out[0])
    }
}

/// `steps` RK4 steps of length `h` from `x`, each `x + system.rk4_increment(x)`: what
/// [`ControlSystem::rk4_steps`] must give.
#[inline]
pub fn rk4_steps_by_increments<S, const N: usize, const M: usize>(
    system: &S,
    terms: &S::InputTerms,
    x: &State<N>,
    h: f64,
    steps: u32,
) -> State<N>
where
    S: ControlSystem<N, M> + ?Sized,
{
    let mut x = *x;
    for _ in 0..steps {
        let increment = system.rk4_increment(&x, terms, h);
        x = std::array::from_fn(|i| x[i] + increment[i]);
    }
    x
}

/// One classical RK4 step's increment through [`ControlSystem::vector_field_with`]:
/// `h / 6 (k1 + 2 k2 + 2 k3 + k4)`, each sum from the left.
#[inline]
pub fn classical_rk4_increment<S, const N: usize, const M: usize>(
    system: &S,
    terms: &S::InputTerms,
    x: &State<N>,
    h: f64,
) -> State<N>
where
    S: ControlSystem<N, M> + ?Sized,
{
    let axpy = |a: &State<N>, s: f64, b: &State<N>| -> State<N> {
        std::array::from_fn(|i| a[i] + s * b[i])
    };
    let k1 = system.vector_field_with(x, terms);
    let k2 = system.vector_field_with(&axpy(x, 0.5 * h, &k1), terms);
    let k3 = system.vector_field_with(&axpy(x, 0.5 * h, &k2), terms);
    let k4 = system.vector_field_with(&axpy(x, h, &k3), terms);
    std::array::from_fn(|i| h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// The paper's pendulum, `theta' = omega`, `omega' = -(g / l) sin(theta) + u` with
/// `g = 9.81`, `l = 1`, written as equations: for the unit tests of the layers above.
#[cfg(test)]
pub(crate) fn test_pendulum() -> Ode<2, 1> {
    let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let parameters = [("g".to_string(), 9.81), ("l".to_string(), 1.0)].into();
    let model = crate::equations::Model::new(&crate::equations::Equations {
        states: &names(&["theta", "omega"]),
        inputs: &names(&["u"]),
        parameters: &parameters,
        definitions: &Default::default(),
        f: &names(&["omega", "-(g / l) * sin(theta) + u"]),
    })
    .expect("the pendulum's equations parse");
    Ode::new(model)
}
