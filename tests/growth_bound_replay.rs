//! The invariant-dimension replay (one traced pass per class of cells, increments replayed
//! per cell) builds the same abstraction as integrating every cell, bit for bit, on the
//! paper's path-planning experiments; and the dimensions a system calls invariant really are
//! ignored by its vector field.

mod common;

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use std::path::Path;
use tempo::abstraction::{Abstraction, AbstractionBuilder, GrowthBound};
use tempo::plan::Experiment;
use tempo::plan::Problem;
use tempo::system::ControlSystem;

fn both_paths(problem: &Problem<3, 2>, row: usize) -> (Abstraction, Abstraction) {
    let vehicle = common::vehicle();
    let plan = &problem.rows[row];
    let grid = plan.grid();
    let actions = plan.actions();
    let fast = GrowthBound::new(plan.max_substep);
    let plain = GrowthBound {
        replay_invariant: false,
        ..fast
    };
    (
        fast.build(&vehicle, &grid, &actions, &|_| {}).unwrap(),
        plain.build(&vehicle, &grid, &actions, &|_| {}).unwrap(),
    )
}

#[test]
fn replay_builds_the_paper_path_planning_abstractions_bit_for_bit() {
    for file in [
        "experiments/path_planning.toml",
        "experiments/sample_sweep.toml",
    ] {
        let exp = Experiment::load(Path::new(file)).unwrap();
        // Every row at the quick grid (the sampled rows' actions with the growth bound).
        let quick = Problem::<3, 2>::new(&exp, true).unwrap();
        for row in 0..quick.rows.len() {
            let (fast, plain) = both_paths(&quick, row);
            assert!(fast.num_transitions() > 0);
            assert!(fast == plain, "{file}, quick row {row} differs");
        }
    }
    // The paper's grid for the single-timestep row the benchmarks use and the paper's
    // temporal row (more timesteps, uneven segments).
    let exp = Experiment::load(Path::new("experiments/path_planning.toml")).unwrap();
    let full = Problem::<3, 2>::new(&exp, false).unwrap();
    for label in ["0.3 (extra)", "0.2, 0.5, 0.8"] {
        let row = full.rows.iter().position(|r| r.label == label).unwrap();
        let (fast, plain) = both_paths(&full, row);
        assert!(fast == plain, "full-grid row {label} differs");
    }
}

#[test]
fn the_vehicle_field_ignores_position_and_the_pendulum_claims_nothing() {
    let vehicle = common::vehicle();
    assert_eq!(vehicle.invariant_dims(), [true, true, false]);
    assert_eq!(common::pendulum().invariant_dims(), [false, false]);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    for _ in 0..10_000 {
        let x = [
            rng.random_range(-20.0..20.0),
            rng.random_range(-20.0..20.0),
            rng.random_range(-4.0..4.0),
        ];
        let u = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        let shifted = [
            x[0] + rng.random_range(-5.0..5.0),
            x[1] + rng.random_range(-5.0..5.0),
            x[2],
        ];
        assert_eq!(
            vehicle.vector_field(&x, &u),
            vehicle.vector_field(&shifted, &u)
        );
    }
}
