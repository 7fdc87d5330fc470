//! Every system's growth-bound matrix is checked against sampled Jacobians; a transposed
//! matrix (the column-major slip of DESIGN.md section 5) must be caught.

mod common;

use tempo::audit::jacobian_violation;
use tempo::geometry::Hyperbox;
use tempo::system::{ControlSystem, GrowthMatrix, Input, State};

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
    let v = jacobian_violation(&common::pendulum(), &pendulum_states(), &inputs, 20_000, 1);
    assert_eq!(v, None);
    // A shorter rod, a larger bound: still dominates.
    let v = jacobian_violation(
        &common::pendulum_with(9.81, 0.5),
        &pendulum_states(),
        &inputs,
        20_000,
        2,
    );
    assert_eq!(v, None);
}

#[test]
fn transposed_pendulum_bound_is_caught() {
    let p = Transposed(common::pendulum());
    let inputs = Hyperbox::new([-6.0], [6.0]).unwrap();
    let v = jacobian_violation(&p, &pendulum_states(), &inputs, 20_000, 1)
        .expect("the transposed bound must fail");
    // d(omega')/d(theta) reaches g/l = 9.81 where the transposed bound allows 1.
    assert_eq!((v.row, v.col), (1, 0));
    assert!(v.sampled > 9.0 && (v.bound - 1.0).abs() < 1e-12, "{v:?}");
}

#[test]
fn vehicle_bound_dominates_sampled_jacobians() {
    let vehicle = common::vehicle();
    let inputs = Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap();
    assert_eq!(
        jacobian_violation(&vehicle, &vehicle_states(), &inputs, 20_000, 3),
        None
    );
}

/// A system with its growth-bound matrix transposed (the column-major slip).
struct Transposed<S>(S);

impl<S: ControlSystem<N, M>, const N: usize, const M: usize> ControlSystem<N, M> for Transposed<S> {
    type InputTerms = S::InputTerms;
    type ExactPass = ();
    fn name(&self) -> &'static str {
        "transposed bound"
    }
    fn input_terms(&self, u: &Input<M>) -> Self::InputTerms {
        self.0.input_terms(u)
    }
    fn vector_field_with(&self, x: &State<N>, t: &Self::InputTerms) -> State<N> {
        self.0.vector_field_with(x, t)
    }
    fn growth_bound(&self, u: &Input<M>, states: &Hyperbox<N>) -> GrowthMatrix<N> {
        self.0.growth_bound(u, states).transpose()
    }
    fn field_enclosure(&self, u: &Input<M>, region: &Hyperbox<N>) -> Hyperbox<N> {
        self.0.field_enclosure(u, region)
    }
}

#[test]
fn transposed_vehicle_bound_is_caught() {
    let inputs = Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap();
    let v = jacobian_violation(
        &Transposed(common::vehicle()),
        &vehicle_states(),
        &inputs,
        20_000,
        4,
    )
    .expect("the transposed bound must fail");
    assert_eq!(
        v.col, 2,
        "the heading column is where the coupling lives: {v:?}"
    );
}
