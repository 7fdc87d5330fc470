//! The inequalities (`where`) that cut a set down from its box, and their interval tests
//! over a box: what the specification and the safe set both ask of a condition.

use crate::equations::inequality::Conditions;
use crate::geometry::Hyperbox;
use crate::interval::Interval;
use std::sync::Arc;

/// The inequalities (`where`) that cut a set of the specification down from its box;
/// `None`: the whole box.
pub type Condition = Option<Arc<Conditions>>;

fn intervals<const N: usize>(b: &Hyperbox<N>) -> [Interval; N] {
    std::array::from_fn(|i| Interval::new(b.lower[i], b.upper[i]))
}

/// Whether the box `b` may hold a point satisfying `c`.
pub fn may_hold_over<const N: usize>(c: &Conditions, b: &Hyperbox<N>) -> bool {
    c.may_hold_over(&intervals(b))
}

/// Whether `c` holds at every point of the box `b`.
pub fn proved_over<const N: usize>(c: &Conditions, b: &Hyperbox<N>) -> bool {
    c.proved_over(&intervals(b))
}
