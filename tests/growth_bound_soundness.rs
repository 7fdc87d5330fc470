//! Growth-bound soundness: sampled trajectories of random cells and actions, integrated with a
//! step ten times finer than the builder's, must end in a successor cell.

mod common;

use tempo::abstraction::{AbstractionBuilder, BoundScope, GrowthBound};
use tempo::audit::{growth_bound_escapes, growth_bound_escapes_under};

#[test]
fn pendulum_growth_bound_contains_sampled_trajectories() {
    let (grid, actions) = common::pendulum_temporal();
    let p = common::pendulum();
    let abs = GrowthBound::new(0.01)
        .build(&p, &grid, &actions, &|_| {})
        .unwrap();
    let report = growth_bound_escapes(&p, &grid, &actions, &abs, 2_000, 40, 0.001, 7, None);
    assert_eq!(report.pairs_checked, 2_000);
    assert_eq!(report.escaping_pairs, 0, "{report:?}");
    assert_eq!(report.max_excess_cells, 0.0, "{report:?}");
}

#[test]
fn transposed_pendulum_bound_lets_trajectories_escape() {
    // The check itself must be able to fail: the transposed bound under-estimates the omega
    // spread (DESIGN.md section 5), and sampled trajectories leave the predicted successors.
    // pendulum_published.toml gives it as the file's matrix.
    let (grid, actions) = common::pendulum_temporal();
    let p = common::system_of::<2, 1>("experiments/pendulum_published.toml", &[]);
    let abs = GrowthBound {
        bound: BoundScope::Given,
        ..GrowthBound::new(0.01)
    }
    .build(&p, &grid, &actions, &|_| {})
    .unwrap();
    // Escapes measured against the radius of the bound the abstraction was built with.
    let report = growth_bound_escapes_under(
        &p,
        &grid,
        &actions,
        &abs,
        (2_000, 40),
        0.001,
        7,
        None,
        BoundScope::Given,
    );
    assert!(report.escaping_pairs > 0, "{report:?}");
    assert!(report.max_excess_cells > 0.0, "{report:?}");
}

#[test]
fn vehicle_growth_bound_contains_sampled_trajectories() {
    let vehicle = common::vehicle();
    let (grid, actions) = common::vehicle_temporal();
    let abs = GrowthBound::new(0.04)
        .build(&vehicle, &grid, &actions, &|_| {})
        .unwrap();
    let report = growth_bound_escapes(&vehicle, &grid, &actions, &abs, 2_000, 40, 0.004, 11, None);
    assert_eq!(report.pairs_checked, 2_000);
    assert_eq!(report.escaping_pairs, 0, "{report:?}");
}
