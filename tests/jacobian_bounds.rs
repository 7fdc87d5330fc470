//! Every system's growth-bound matrix is checked against sampled Jacobians; a transposed
//! matrix (the column-major slip of DESIGN.md section 5) must be caught.

use tempo::audit::jacobian_violation;
use tempo::geometry::Hyperbox;
use tempo::system::{ControlSystem, GrowthMatrix, Input, JacobianBound, Pendulum, State, Vehicle};

fn pendulum_states() -> Hyperbox<2> {
    Hyperbox::new(
        [-std::f64::consts::PI, -10.0],
        [2.0 * std::f64::consts::PI, 10.0],
    )
    .unwrap()
}

fn vehicle_states() -> Hyperbox<3> {
    Hyperbox::new([-0.1, -0.1, -3.6], [10.1, 10.1, 3.6]).unwrap()
}

#[test]
fn pendulum_bound_dominates_sampled_jacobians() {
    let inputs = Hyperbox::new([-6.0], [6.0]).unwrap();
    let v = jacobian_violation(
        &Pendulum::new(9.81, 1.0),
        &pendulum_states(),
        &inputs,
        20_000,
        1,
    );
    assert_eq!(v, None);
    // A shorter rod, a larger bound: still dominates.
    let v = jacobian_violation(
        &Pendulum::new(9.81, 0.5),
        &pendulum_states(),
        &inputs,
        20_000,
        2,
    );
    assert_eq!(v, None);
}

#[test]
fn transposed_pendulum_bound_is_caught() {
    let mut p = Pendulum::new(9.81, 1.0);
    p.bound = JacobianBound::Transposed;
    let inputs = Hyperbox::new([-6.0], [6.0]).unwrap();
    let v = jacobian_violation(&p, &pendulum_states(), &inputs, 20_000, 1)
        .expect("the transposed bound must fail");
    // d(omega')/d(theta) reaches g/l = 9.81 where the transposed bound allows 1.
    assert_eq!((v.row, v.col), (1, 0));
    assert!(v.sampled > 9.0 && (v.bound - 1.0).abs() < 1e-12, "{v:?}");
}

#[test]
fn vehicle_bound_dominates_sampled_jacobians() {
    let inputs = Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap();
    assert_eq!(
        jacobian_violation(&Vehicle, &vehicle_states(), &inputs, 20_000, 3),
        None
    );
}

/// The vehicle with its growth-bound matrix transposed.
struct TransposedVehicle;

impl ControlSystem<3, 2> for TransposedVehicle {
    type InputTerms = <Vehicle as ControlSystem<3, 2>>::InputTerms;
    type ExactPass = ();
    fn name(&self) -> &'static str {
        "transposed vehicle"
    }
    fn input_terms(&self, u: &Input<2>) -> Self::InputTerms {
        Vehicle.input_terms(u)
    }
    fn vector_field_with(&self, x: &State<3>, t: &Self::InputTerms) -> State<3> {
        Vehicle.vector_field_with(x, t)
    }
    fn growth_bound(&self, u: &Input<2>, states: &Hyperbox<3>) -> GrowthMatrix<3> {
        Vehicle.growth_bound(u, states).transpose()
    }
    fn field_enclosure(&self, u: &Input<2>, region: &Hyperbox<3>) -> Hyperbox<3> {
        Vehicle.field_enclosure(u, region)
    }
}

#[test]
fn transposed_vehicle_bound_is_caught() {
    let inputs = Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap();
    let v = jacobian_violation(&TransposedVehicle, &vehicle_states(), &inputs, 20_000, 4)
        .expect("the transposed bound must fail");
    assert_eq!(
        v.col, 2,
        "the heading column is where the coupling lives: {v:?}"
    );
}
