//! Growth-bound soundness: sampled trajectories of random cells and actions, integrated with a
//! step ten times finer than the builder's, must end in a successor cell.

use tempo::abstraction::{AbstractionBuilder, ActionSet, GrowthBound, InputSpacing};
use tempo::audit::growth_bound_escapes;
use tempo::geometry::Hyperbox;
use tempo::grid::Grid;
use tempo::system::{JacobianBound, Pendulum, Vehicle};

fn pendulum_setup() -> (Grid<2>, ActionSet<1>) {
    let domain = Hyperbox::new(
        [-std::f64::consts::PI, -10.0],
        [2.0 * std::f64::consts::PI, 10.0],
    )
    .unwrap();
    let grid = Grid::new(domain, [0.1, 0.1]).unwrap();
    let inputs = Hyperbox::new([-6.0], [6.0]).unwrap();
    let actions = ActionSet::grid(
        &inputs,
        &[InputSpacing::Step(1.5)],
        vec![0.1, 0.15, 0.2, 0.25, 0.3],
    )
    .unwrap();
    (grid, actions)
}

#[test]
fn pendulum_growth_bound_contains_sampled_trajectories() {
    let (grid, actions) = pendulum_setup();
    let p = Pendulum::new(9.81, 1.0);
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
    let (grid, actions) = pendulum_setup();
    let mut p = Pendulum::new(9.81, 1.0);
    p.bound = JacobianBound::Transposed;
    let abs = GrowthBound::new(0.01)
        .build(&p, &grid, &actions, &|_| {})
        .unwrap();
    let report = growth_bound_escapes(&p, &grid, &actions, &abs, 2_000, 40, 0.001, 7, None);
    assert!(report.escaping_pairs > 0, "{report:?}");
    assert!(report.max_excess_cells > 0.0, "{report:?}");
}

#[test]
fn vehicle_growth_bound_contains_sampled_trajectories() {
    let domain = Hyperbox::new(
        [-0.1, -0.1, -std::f64::consts::PI - 0.4],
        [10.1, 10.1, std::f64::consts::PI + 0.4],
    )
    .unwrap();
    let grid = Grid::new(domain, [0.2, 0.2, 0.2]).unwrap();
    let inputs = Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap();
    let actions = ActionSet::grid(
        &inputs,
        &[InputSpacing::Count(4), InputSpacing::Count(4)],
        vec![0.2, 0.5, 0.8, 1.9],
    )
    .unwrap();
    let abs = GrowthBound::new(0.04)
        .build(&Vehicle, &grid, &actions, &|_| {})
        .unwrap();
    let report = growth_bound_escapes(&Vehicle, &grid, &actions, &abs, 2_000, 40, 0.004, 11, None);
    assert_eq!(report.pairs_checked, 2_000);
    assert_eq!(report.escaping_pairs, 0, "{report:?}");
}
