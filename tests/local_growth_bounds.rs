//! Local growth bounds: the Jacobian bounded over a sub-box of X dominates sampled Jacobians
//! there (and a bound over too small a region does not); sampled trajectories of random
//! pairs, integrated ten times finer, stay inside the successors built with the local bound,
//! on both systems and under both between-samples specifications; the local successors are
//! never larger than the global ones.

mod common;

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use tempo::abstraction::{Abstraction, BoundScope, GrowthBound};
use tempo::audit::{growth_bound_escapes, jacobian_violation};
use tempo::geometry::Hyperbox;
use tempo::safe_set::SafeSet;
use tempo::system::{ControlSystem, GrowthMatrix, Input, State};

/// A random sub-box of `outer`, each side between 0.1% and all of the outer width.
fn sub_box<const N: usize>(rng: &mut Xoshiro256PlusPlus, outer: &Hyperbox<N>) -> Hyperbox<N> {
    let mut lower = [0.0; N];
    let mut upper = [0.0; N];
    for d in 0..N {
        let width = outer.width(d) * 10f64.powf(rng.random_range(-3.0..0.0));
        let lo = rng.random_range(outer.lower[d]..outer.upper[d] - width);
        (lower[d], upper[d]) = (lo, lo + width);
    }
    Hyperbox::new(lower, upper).unwrap()
}

/// A system whose "local" bound looks at the centre of the region only: too small wherever
/// the Jacobian varies across the region.
struct CentreOnly<S>(S);

impl<S: ControlSystem<N, M>, const N: usize, const M: usize> ControlSystem<N, M> for CentreOnly<S> {
    type InputTerms = S::InputTerms;
    type ExactPass = ();
    fn name(&self) -> &'static str {
        "centre-only bound"
    }
    fn input_terms(&self, u: &Input<M>) -> Self::InputTerms {
        self.0.input_terms(u)
    }
    fn vector_field_with(&self, x: &State<N>, t: &Self::InputTerms) -> State<N> {
        self.0.vector_field_with(x, t)
    }
    fn growth_bound(&self, u: &Input<M>, states: &Hyperbox<N>) -> GrowthMatrix<N> {
        let c = states.centre();
        self.0.growth_bound(u, &Hyperbox { lower: c, upper: c })
    }
    fn field_enclosure(&self, u: &Input<M>, region: &Hyperbox<N>) -> Hyperbox<N> {
        self.0.field_enclosure(u, region)
    }
    fn invariant_dims(&self) -> [bool; N] {
        self.0.invariant_dims()
    }
}

#[test]
fn local_bounds_dominate_sampled_jacobians_on_random_sub_boxes() {
    let vehicle = common::vehicle();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let pendulum = common::pendulum();
    let pendulum_inputs = Hyperbox::new([-6.0], [6.0]).unwrap();
    let vehicle_inputs = Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap();
    let (mut caught_pendulum, mut caught_vehicle) = (0, 0);
    for k in 0..300 {
        let region = sub_box(&mut rng, &common::pendulum_box());
        let v = jacobian_violation(&pendulum, &region, &pendulum_inputs, 200, k);
        assert_eq!(v, None, "pendulum over {region:?}");
        let too_small = jacobian_violation(
            &CentreOnly(pendulum.clone()),
            &region,
            &pendulum_inputs,
            200,
            k,
        );
        caught_pendulum += usize::from(too_small.is_some());

        let region = sub_box(&mut rng, &common::vehicle_box());
        let v = jacobian_violation(&vehicle, &region, &vehicle_inputs, 200, k);
        assert_eq!(v, None, "vehicle over {region:?}");
        let too_small = jacobian_violation(
            &CentreOnly(vehicle.clone()),
            &region,
            &vehicle_inputs,
            200,
            k,
        );
        caught_vehicle += usize::from(too_small.is_some());
    }
    // The check can fail: the centre-only bound is caught on most of the wider boxes.
    assert!(caught_pendulum > 50, "{caught_pendulum} of 300");
    assert!(caught_vehicle > 50, "{caught_vehicle} of 300");
}

fn local(max_substep: f64) -> GrowthBound {
    GrowthBound {
        bound: BoundScope::Local,
        ..GrowthBound::new(max_substep)
    }
}

/// Every available local successor set lies inside the global one of the same pair, and
/// some are strictly smaller.
fn local_inside_global(local: &Abstraction, global: &Abstraction) {
    let mut smaller = 0u64;
    for p in 0..local.num_pairs() {
        let (c, a) = local.split(tempo::abstraction::PairId(p));
        let (l, g) = (local.successors(c, a), global.successors(c, a));
        if l.is_empty() {
            continue;
        }
        if g.is_empty() {
            // Unavailable globally (the global box leaves X), available locally: allowed.
            continue;
        }
        assert!(l.iter().all(|s| g.contains(s)), "pair {p}");
        smaller += u64::from(l.len() < g.len());
    }
    assert!(smaller > 0, "the local bound never shrank a successor set");
}

#[test]
fn pendulum_local_successors_contain_sampled_trajectories() {
    let (grid, actions) = common::pendulum_temporal();
    let p = common::pendulum();
    let safe = SafeSet::new(*grid.domain(), Vec::new());
    for between in [None, Some(&safe)] {
        let abs = local(0.01)
            .build_within(&p, &grid, &actions, between, &|_| {})
            .unwrap();
        let global = GrowthBound::new(0.01)
            .build_within(&p, &grid, &actions, between, &|_| {})
            .unwrap();
        assert!(abs.num_transitions() < global.num_transitions());
        local_inside_global(&abs, &global);
        let report = growth_bound_escapes(&p, &grid, &actions, &abs, 2_000, 40, 0.001, 7, between);
        assert_eq!(report.pairs_checked, 2_000);
        assert_eq!(report.escaping_pairs, 0, "{report:?}");
        assert_eq!(report.unsafe_samples.unwrap_or(0), 0, "{report:?}");
    }
    // The same check with a local bound over too small a region lets trajectories escape.
    let wrong = local(0.01)
        .build_within(&CentreOnly(p.clone()), &grid, &actions, None, &|_| {})
        .unwrap();
    let report = growth_bound_escapes(&p, &grid, &actions, &wrong, 2_000, 40, 0.001, 7, None);
    assert!(report.escaping_pairs > 0, "{report:?}");
}

#[test]
fn vehicle_local_successors_contain_sampled_trajectories() {
    let vehicle = common::vehicle();
    let (grid, actions) = common::vehicle_temporal();
    let walls = [
        Hyperbox::new([1.0, 0.0, -4.0], [1.2, 9.0, 4.0]).unwrap(),
        Hyperbox::new([4.6, 1.0, -4.0], [4.8, 10.0, 4.0]).unwrap(),
    ];
    let safe = SafeSet::new(*grid.domain(), walls.to_vec());
    for between in [None, Some(&safe)] {
        let abs = local(0.04)
            .build_within(&vehicle, &grid, &actions, between, &|_| {})
            .unwrap();
        let global = GrowthBound::new(0.04)
            .build_within(&vehicle, &grid, &actions, between, &|_| {})
            .unwrap();
        assert!(abs.num_transitions() < global.num_transitions());
        local_inside_global(&abs, &global);
        let report = growth_bound_escapes(
            &vehicle, &grid, &actions, &abs, 2_000, 40, 0.004, 11, between,
        );
        assert_eq!(report.pairs_checked, 2_000);
        assert_eq!(report.escaping_pairs, 0, "{report:?}");
        assert_eq!(report.unsafe_samples.unwrap_or(0), 0, "{report:?}");
    }
    let wrong = local(0.04)
        .build_within(&CentreOnly(vehicle.clone()), &grid, &actions, None, &|_| {})
        .unwrap();
    let report = growth_bound_escapes(
        &vehicle, &grid, &actions, &wrong, 2_000, 40, 0.004, 11, None,
    );
    assert!(report.escaping_pairs > 0, "{report:?}");
}
