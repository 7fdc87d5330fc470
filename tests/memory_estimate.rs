//! The sample behind the memory estimate of a row with repeating blocks: its successors per
//! pair are the built abstraction's, a little above, on the aircraft, where most actions
//! leave X, and on the vehicle, where few do.

mod common;

use std::path::Path;
use tempo::abstraction::{AbstractionBuilder, GrowthBound};
use tempo::plan::sampled_pairs::sampled_pairs;
use tempo::plan::{Experiment, Problem};
use tempo::system::{ControlSystem, Ode};

/// Built and sampled successors per pair of every quick row of a file.
fn compare<S: ControlSystem<3, 2>>(system: &S, problem: &Problem<3, 2>, what: &str) {
    for plan in &problem.rows {
        let grid = plan.grid();
        let actions = plan.actions();
        let built = GrowthBound::new(plan.max_substep)
            .build(system, &grid, &actions, &|_| {})
            .unwrap();
        let per_pair = built.num_transitions() as f64 / built.num_pairs() as f64;
        let sample = sampled_pairs(system, plan);
        println!(
            "{what} {}: built {per_pair:.3}, sampled {:.3} successors per pair",
            plan.label, sample.successors
        );
        assert!(
            sample.successors >= per_pair && sample.successors <= 1.25 * per_pair.max(0.1),
            "{what} {}: sampled {} successors per pair, built {per_pair}",
            plan.label,
            sample.successors
        );
        assert!(sample.classes_covered <= sample.successors);
    }
}

#[test]
fn sampled_successors_per_pair_are_the_built_ones_a_little_above() {
    let vehicle = common::vehicle();
    let exp = Experiment::load(Path::new("experiments/aircraft.toml")).unwrap();
    let model = exp.config.system.equations().unwrap();
    let aircraft = Ode::<3, 2>::new(model).with_uncertainty(exp.config.system.uncertainty());
    compare(&aircraft, &Problem::new(&exp, true).unwrap(), "aircraft");
    let exp = Experiment::load(Path::new("experiments/path_planning.toml")).unwrap();
    let mut problem = Problem::<3, 2>::new(&exp, true).unwrap();
    problem
        .rows
        .retain(|r| r.between_samples == tempo::spec::BetweenSamples::Ignore);
    compare(&vehicle, &problem, "vehicle");
}
