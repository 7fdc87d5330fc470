//! Growth-bound successor sets stored as blocks of cells (the default) against the same
//! sets as explicit lists: the same successors on both systems, and the same values and
//! controllers on the reference problem.

mod common;

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use std::path::Path;
use tempo::abstraction::{Abstraction, ActionId, GrowthBound};
use tempo::bench::solve_time;
use tempo::grid::CellId;
use tempo::plan::Experiment;
use tempo::plan::{Problem, RowPlan};
use tempo::run::row_setup::RowSetup;
use tempo::spec::{AbstractSpec, BetweenSamples};
use tempo::synthesis::{SynthesisOptions, check_bellman, value_iteration, worst_case_value};
use tempo::system::{ControlSystem, Ode};

/// The abstraction of a row stored both ways, under the row's between-samples option.
fn both<S, const N: usize, const M: usize>(
    system: &S,
    plan: &RowPlan<N, M>,
) -> (Abstraction, Abstraction)
where
    S: ControlSystem<N, M>,
{
    let grid = plan.grid();
    let actions = plan.actions();
    let safe = (plan.between_samples == BetweenSamples::Avoid).then(|| plan.spec.safe_set(&grid));
    let blocks = GrowthBound::new(plan.max_substep);
    let lists = GrowthBound {
        explicit_lists: true,
        ..blocks
    };
    let build = |b: GrowthBound| {
        b.build_within(system, &grid, &actions, safe.as_ref(), &|_| {})
            .unwrap()
    };
    let (b, l) = (build(blocks), build(lists));
    assert!(b.stores_blocks() && !l.stores_blocks());
    (b, l)
}

/// Every pair (or `sample` random pairs) has the same successors both ways.
fn same_successors(b: &Abstraction, l: &Abstraction, sample: Option<usize>, what: &str) {
    assert_eq!(b.num_transitions(), l.num_transitions(), "{what}");
    assert!(b.num_transitions() > 0, "{what}");
    assert_eq!(b.stats(), l.stats(), "{what}");
    assert!(
        b.memory_bytes() <= l.memory_bytes(),
        "{what}: blocks take more memory ({} against {} bytes)",
        b.memory_bytes(),
        l.memory_bytes()
    );
    let pairs = b.num_pairs();
    let check = |p: u64| {
        let (cell, action) = b.split(tempo::abstraction::PairId(p));
        let (sb, sl) = (b.successors(cell, action), l.successors(cell, action));
        assert_eq!(sb.to_vec(), sl.to_vec(), "{what}: pair {p}");
        assert_eq!(sb.len(), sl.len());
        // Membership both ways, on the set and next to it.
        for c in sl.iter().chain([
            CellId(cell.0.saturating_sub(1)),
            CellId((cell.0 + 1) % b.num_cells() as u32),
        ]) {
            assert_eq!(
                sb.contains(c),
                sl.contains(c),
                "{what}: pair {p}, cell {c:?}"
            );
        }
    };
    match sample {
        None => (0..pairs).for_each(check),
        Some(n) => {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
            for _ in 0..n {
                check(rng.random_range(0..pairs));
            }
        }
    }
}

#[test]
fn blocks_and_lists_hold_the_same_successors_on_both_systems() {
    let vehicle = common::vehicle();
    let exp = Experiment::load(Path::new("experiments/pendulum.toml")).unwrap();
    let system: Ode<2, 1> = tempo::plan::ode_system(&exp.config.system).unwrap();
    let quick = Problem::<2, 1>::new(&exp, true).unwrap();
    for plan in &quick.rows {
        let (b, l) = both(&system, plan);
        same_successors(&b, &l, None, &format!("pendulum quick row {}", plan.label));
    }
    let full = Problem::<2, 1>::new(&exp, false).unwrap();
    let (b, l) = both(&system, &full.rows[0]);
    same_successors(&b, &l, Some(20_000), "pendulum full first row");

    let exp = Experiment::load(Path::new("experiments/path_planning.toml")).unwrap();
    for between in [BetweenSamples::Ignore, BetweenSamples::Avoid] {
        let quick = Problem::<3, 2>::new(&exp, true).unwrap();
        for plan in &quick.rows {
            let mut plan = plan.clone();
            plan.between_samples = between;
            let (b, l) = both(&vehicle, &plan);
            same_successors(
                &b,
                &l,
                None,
                &format!("vehicle quick row {} under {between:?}", plan.label),
            );
        }
        let full = Problem::<3, 2>::new(&exp, false).unwrap();
        let mut plan = full
            .rows
            .iter()
            .find(|r| r.label == "0.2, 0.5, 0.8")
            .unwrap()
            .clone();
        plan.between_samples = between;
        let (b, l) = both(&vehicle, &plan);
        same_successors(
            &b,
            &l,
            Some(20_000),
            &format!("vehicle full temporal row under {between:?}"),
        );
    }
}

#[test]
fn blocks_and_lists_give_the_same_values_and_controllers_on_the_reference_problem() {
    let vehicle = common::vehicle();
    let exp = Experiment::load(Path::new("experiments/bench_vehicle.toml")).unwrap();
    let problem = Problem::<3, 2>::new(&exp, false).unwrap();
    let plan = &problem.rows[0];
    let (b, l) = both(&vehicle, plan);
    let setup = RowSetup::new(plan);
    let (grid, actions, spec) = (&setup.grid, &setup.actions, &setup.spec);
    let from_blocks = solve_time(&setup, &b);
    let from_lists = solve_time(&setup, &l);
    assert!(
        from_blocks.guarantee(spec).is_some(),
        "the reference problem is feasible"
    );
    assert!(from_blocks.domain_size() > grid.num_cells() / 2);
    assert_eq!(from_blocks.value, from_lists.value);
    assert_eq!(from_blocks.controller, from_lists.controller);
    // And it satisfies the Bellman equation on the block store itself.
    let check = check_bellman(&b, spec, |_, a: ActionId| actions.timestep(a), &from_blocks);
    assert_eq!(check.decrease_violations, 0);
    assert_eq!(check.max_residual, 0.0);
}

#[test]
fn the_sweep_on_blocks_equals_value_iteration_on_a_small_pendulum() {
    let exp = Experiment::load(Path::new("experiments/pendulum.toml")).unwrap();
    let system: Ode<2, 1> = tempo::plan::ode_system(&exp.config.system).unwrap();
    let quick = Problem::<2, 1>::new(&exp, true).unwrap();
    let plan = quick
        .rows
        .iter()
        .min_by_key(|r| r.grid().num_cells() * r.actions().len())
        .unwrap();
    let (b, _) = both(&system, plan);
    let (grid, actions) = (plan.grid(), plan.actions());
    let spec = AbstractSpec::new(&grid, &plan.spec);
    let cost = |_: CellId, a: ActionId| actions.timestep(a);
    let fast = worst_case_value(&b, &spec, cost, SynthesisOptions::default());
    let slow = value_iteration(&b, &spec, cost);
    assert!(fast.domain_size() > spec.num_targets());
    assert_eq!(fast, slow);
}
