//! The yardstick of the equations' speed: the benchmark files' two plants with their vector
//! field written in Rust, and everything else (the growth bound, the field enclosure, the
//! invariant dimensions) taken from the equations the files give. A build on one of these
//! against the same build on the equations times what evaluating the field from equations
//! costs over hand-written code, and nothing else: the bounds are the same.

use crate::geometry::Hyperbox;
use crate::system::{ControlSystem, GrowthMatrix, Input, Ode, State};

/// `theta' = omega`, `omega' = -(g / l) sin(theta) + u`, as `bench_pendulum.toml` writes
/// it with `g / l` given.
pub struct HandWrittenPendulum {
    pub equations: Ode<2, 1>,
    pub g_over_l: f64,
}

impl ControlSystem<2, 1> for HandWrittenPendulum {
    type InputTerms = f64;
    type ExactPass = ();

    fn name(&self) -> &'static str {
        "pendulum, field by hand"
    }

    fn input_terms(&self, u: &Input<1>) -> f64 {
        u[0]
    }

    fn vector_field_with(&self, x: &State<2>, u: &f64) -> State<2> {
        [x[1], -self.g_over_l * x[0].sin() + u]
    }

    fn growth_bound(&self, u: &Input<1>, states: &Hyperbox<2>) -> GrowthMatrix<2> {
        self.equations.growth_bound(u, states)
    }

    fn field_enclosure(&self, u: &Input<1>, region: &Hyperbox<2>) -> Hyperbox<2> {
        self.equations.field_enclosure(u, region)
    }

    fn invariant_dims(&self) -> [bool; 2] {
        self.equations.invariant_dims()
    }
}

/// The vehicle of `bench_vehicle.toml`: `alpha = atan(tan(steer) / 2)`,
/// `x' = speed / cos(alpha) cos(alpha + theta)`, `y' = speed / cos(alpha) sin(alpha +
/// theta)`, `theta' = speed tan(steer)`.
pub struct HandWrittenVehicle {
    pub equations: Ode<3, 2>,
}

/// What the vehicle's field needs of the input: `alpha`, the reference point's speed
/// `speed / cos(alpha)` and the turn rate, once per input.
#[derive(Clone, Copy, Debug)]
pub struct VehicleInput {
    alpha: f64,
    speed: f64,
    turn: f64,
}

impl ControlSystem<3, 2> for HandWrittenVehicle {
    type InputTerms = VehicleInput;
    type ExactPass = ();

    fn name(&self) -> &'static str {
        "vehicle, field by hand"
    }

    fn input_terms(&self, u: &Input<2>) -> VehicleInput {
        let alpha = (u[1].tan() / 2.0).atan();
        VehicleInput {
            alpha,
            speed: u[0] / alpha.cos(),
            turn: u[0] * u[1].tan(),
        }
    }

    fn vector_field_with(&self, x: &State<3>, t: &VehicleInput) -> State<3> {
        let (sin, cos) = (t.alpha + x[2]).sin_cos();
        [t.speed * cos, t.speed * sin, t.turn]
    }

    fn growth_bound(&self, u: &Input<2>, states: &Hyperbox<3>) -> GrowthMatrix<3> {
        self.equations.growth_bound(u, states)
    }

    fn field_enclosure(&self, u: &Input<2>, region: &Hyperbox<3>) -> Hyperbox<3> {
        self.equations.field_enclosure(u, region)
    }

    fn invariant_dims(&self) -> [bool; 3] {
        self.equations.invariant_dims()
    }
}
