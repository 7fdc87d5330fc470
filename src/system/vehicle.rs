//! The kinematic vehicle of Reissig, Weber and Rungger (2016), section IX-A, used by the
//! paper's path-planning example: state `(x, y, theta)`, inputs wheel speed `u1` and
//! steering angle `u2`,
//! `x' = u1 cos(alpha + theta) / cos(alpha)`, `y' = u1 sin(alpha + theta) / cos(alpha)`,
//! `theta' = u1 tan(u2)`, with `alpha = atan(tan(u2) / 2)`.
//!
//! The heading is not periodic here: leaving the heading range is leaving the state box.

use super::{
    ControlSystem, GrowthMatrix, Input, State, cos_range, scaled_range, sin_range, sinc,
    sup_abs_cos, sup_abs_sin, widen_for_rounding,
};
use crate::geometry::Hyperbox;

#[derive(Clone, Copy, Debug, Default)]
pub struct Vehicle;

/// The input-only part of the vehicle's vector field.
#[derive(Clone, Copy, Debug)]
pub struct VehicleTerms {
    /// `alpha = atan(tan(u2) / 2)`.
    alpha: f64,
    /// `u1 / cos(alpha)`: the speed of the reference point.
    speed: f64,
    /// `u1 tan(u2)`: the turn rate.
    turn_rate: f64,
}

/// The vehicle's exact flow of one input at a list of times.
#[derive(Clone, Debug)]
pub struct VehiclePass {
    alpha: f64,
    at: Vec<TimeTerms>,
}

/// What the flow to one time needs: the path length, the half-turn's cosine and sine, and
/// the heading change.
#[derive(Clone, Copy, Debug)]
struct TimeTerms {
    length: f64,
    cos: f64,
    sin: f64,
    turn: f64,
}

impl ControlSystem<3, 2> for Vehicle {
    type InputTerms = VehicleTerms;
    type ExactPass = VehiclePass;

    fn name(&self) -> &'static str {
        "vehicle"
    }

    fn input_terms(&self, u: &Input<2>) -> VehicleTerms {
        let alpha = (u[1].tan() / 2.0).atan();
        VehicleTerms {
            alpha,
            speed: u[0] / alpha.cos(),
            turn_rate: u[0] * u[1].tan(),
        }
    }

    fn vector_field_with(&self, x: &State<3>, t: &VehicleTerms) -> State<3> {
        let (s, c) = (t.alpha + x[2]).sin_cos();
        [t.speed * c, t.speed * s, t.turn_rate]
    }

    fn growth_bound(&self, u: &Input<2>, states: &Hyperbox<3>) -> GrowthMatrix<3> {
        // Only x' and y' depend on the state, through theta:
        // dx'/dtheta = -speed sin(alpha + theta), dy'/dtheta = speed cos(alpha + theta).
        let t = self.input_terms(u);
        let (lo, hi) = (t.alpha + states.lower[2], t.alpha + states.upper[2]);
        let speed = t.speed.abs();
        let mut l = GrowthMatrix::<3>::zeros();
        l[(0, 2)] = speed * sup_abs_sin(lo, hi);
        l[(1, 2)] = speed * sup_abs_cos(lo, hi);
        l
    }

    fn field_enclosure(&self, u: &Input<2>, region: &Hyperbox<3>) -> Hyperbox<3> {
        // x' and y' are the speed times cos and sin of alpha + theta; theta' is constant.
        let t = self.input_terms(u);
        let (lo, hi) = (t.alpha + region.lower[2], t.alpha + region.upper[2]);
        let x = scaled_range(cos_range(lo, hi), t.speed);
        let y = scaled_range(sin_range(lo, hi), t.speed);
        widen_for_rounding(Hyperbox {
            lower: [x.0, y.0, t.turn_rate],
            upper: [x.1, y.1, t.turn_rate],
        })
    }

    /// `f` reads the heading only: the position is a translation.
    fn invariant_dims(&self) -> [bool; 3] {
        [true, true, false]
    }

    /// Under a held input the heading turns at a constant rate `w`, so the position
    /// integrates `speed (cos, sin)(alpha + theta + w s)` over `[0, t]`:
    /// `speed t (cos, sin)(alpha + theta + w t / 2) sinc(w t / 2)`, written with `sinc` so
    /// that it stays accurate as `w -> 0` (no difference of nearly equal sines). What does
    /// not depend on the start is computed once per time: the start adds one `sin_cos`.
    fn exact_pass(&self, terms: &VehicleTerms, times: &[f64]) -> Option<VehiclePass> {
        Some(VehiclePass {
            alpha: terms.alpha,
            at: times
                .iter()
                .map(|&t| {
                    let half_turn = 0.5 * terms.turn_rate * t;
                    let (sin, cos) = half_turn.sin_cos();
                    TimeTerms {
                        length: terms.speed * t * sinc(half_turn),
                        cos,
                        sin,
                        turn: terms.turn_rate * t,
                    }
                })
                .collect(),
        })
    }

    fn exact_states(&self, pass: &VehiclePass, x0: &State<3>, out: &mut [State<3>]) {
        // (cos, sin)(phi + h) by the angle sum, phi = alpha + theta the start's direction.
        let (s0, c0) = (pass.alpha + x0[2]).sin_cos();
        for (x, t) in out.iter_mut().zip(&pass.at) {
            let cos = c0 * t.cos - s0 * t.sin;
            let sin = s0 * t.cos + c0 * t.sin;
            *x = [
                x0[0] + t.length * cos,
                x0[1] + t.length * sin,
                x0[2] + t.turn,
            ];
        }
    }
}
