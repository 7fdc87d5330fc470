//! Predecessors enumerated from per-class envelopes (for blocks that repeat along invariant
//! dimensions) are the inverted lists, pair for pair, on the vehicle and on the aircraft;
//! the values and controllers they give are the same bit for bit.

use std::path::Path;
use tempo::abstraction::{Abstraction, GrowthBound};
use tempo::grid::CellId;
use tempo::plan::dispatch::SystemTask;
use tempo::plan::schema::SystemConfig;
use tempo::plan::{Experiment, Problem, RowMethod};
use tempo::spec::{AbstractSpec, BetweenSamples};
use tempo::synthesis::enumerated::Enumerated;
use tempo::synthesis::predecessors::Predecessors;
use tempo::synthesis::{SynthesisOptions, worst_case_value};
use tempo::system::{ControlSystem, Ode, Vehicle};

/// Every cell's enumerated usable pairs equal its inverted list.
fn same_predecessors(abs: &Abstraction, what: &str) {
    let remaining: Vec<u32> = (0..abs.num_pairs())
        .map(|p| abs.successors_of(tempo::abstraction::PairId(p)).len() as u32)
        .collect();
    let lists = Predecessors::new(abs, &remaining);
    let enumerated = Enumerated::new(abs, &remaining).expect("the blocks repeat");
    let mut listed = 0u64;
    for c in 0..abs.num_cells() as u32 {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        lists.for_each(CellId(c), |p| a.push(p.0));
        enumerated.for_each(CellId(c), |p| {
            if remaining[p.0 as usize] > 0 {
                b.push(p.0);
            }
        });
        b.sort_unstable();
        assert_eq!(a, b, "{what}: cell {c}");
        listed += a.len() as u64;
    }
    assert_eq!(listed, abs.num_transitions(), "{what}");
    assert!(listed > 0, "{what}");
}

fn check_file(file: &str, betweens: &[BetweenSamples]) {
    let exp = Experiment::load(Path::new(file)).unwrap();
    struct Rows<'a>(&'a Experiment, &'a [BetweenSamples], &'a str);
    impl SystemTask for Rows<'_> {
        type Output = ();
        fn run<S, const N: usize, const M: usize>(self, system: &S)
        where
            S: ControlSystem<N, M>,
        {
            let problem = Problem::<N, M>::new(self.0, true).unwrap();
            for plan in problem
                .rows
                .iter()
                .filter(|p| matches!(p.method, RowMethod::GrowthBound))
            {
                for &between in self.1 {
                    let grid = plan.grid();
                    let actions = plan.actions();
                    let safe =
                        (between == BetweenSamples::Avoid).then(|| plan.spec.safe_set(plan.domain));
                    let abs = GrowthBound::new(plan.max_substep)
                        .build_within(system, &grid, &actions, safe.as_ref(), &|_| {})
                        .unwrap();
                    let what = format!("{} row {} ({between:?})", self.2, plan.label);
                    same_predecessors(&abs, &what);
                    // The sweep over either gives the same values and controllers.
                    let spec = AbstractSpec::under(
                        &grid,
                        &plan.spec,
                        &system.uncertainty().measurement_error,
                    );
                    let cost = |_, a| actions.timestep(a);
                    let by_lists = worst_case_value(
                        &abs.clone().repeating_along(&[]),
                        &spec,
                        cost,
                        SynthesisOptions::default(),
                    );
                    let enumerated =
                        worst_case_value(&abs, &spec, cost, SynthesisOptions::default());
                    assert!(
                        by_lists
                            .value
                            .iter()
                            .zip(&enumerated.value)
                            .all(|(a, b)| a.to_bits() == b.to_bits()),
                        "{what}: values differ"
                    );
                    assert_eq!(by_lists.controller, enumerated.controller, "{what}");
                }
            }
        }
    }
    // The two systems are named here, not dispatched: a test crate that dispatches
    // instantiates the pipeline for every pair of dimensions.
    match &exp.config.system {
        SystemConfig::Vehicle { .. } => Rows(&exp, betweens, file).run(&Vehicle),
        SystemConfig::Ode { .. } => {
            let model = exp.config.system.equations().unwrap().unwrap();
            let ode = Ode::<3, 2>::new(model).with_uncertainty(exp.config.system.uncertainty());
            Rows(&exp, betweens, file).run(&ode)
        }
        _ => panic!("{file}: not a vehicle or a three-state system of equations"),
    }
}

#[test]
fn enumerated_predecessors_are_the_inverted_lists_on_the_vehicle() {
    check_file(
        "experiments/path_planning.toml",
        &[BetweenSamples::Ignore, BetweenSamples::Avoid],
    );
}

#[test]
fn enumerated_predecessors_are_the_inverted_lists_on_the_aircraft() {
    check_file("experiments/aircraft.toml", &[BetweenSamples::Ignore]);
}
