//! Sampled abstractions: inside the growth-bound ones, independent of the thread count,
//! explicit about samples that leave the state box, and audited honestly.

mod common;
use tempo::abstraction::{
    AbstractionBuilder, ActionSet, GrowthBound, InputSpacing, OutOfDomain, Sampled,
};
use tempo::audit::{ValidationOptions, audit_sampled};
use tempo::geometry::Hyperbox;
use tempo::grid::{CellId, Grid};
use tempo::spec::{AbstractSpec, ReachAvoid};
use tempo::synthesis::{SynthesisOptions, evaluate_controller, worst_case_value};
use tempo::system::{ControlSystem, Ode};

fn pendulum_problem() -> (Ode<2, 1>, Grid<2>, ActionSet<1>, AbstractSpec) {
    let domain = Hyperbox::new(
        [-std::f64::consts::PI, -10.0],
        [2.0 * std::f64::consts::PI, 10.0],
    )
    .unwrap();
    let grid = Grid::new(domain, [0.15, 0.15]).unwrap();
    let actions = ActionSet::grid(
        &Hyperbox::new([-6.0], [6.0]).unwrap(),
        &[InputSpacing::Step(1.5)],
        vec![0.1, 0.2, 0.3],
    )
    .unwrap();
    let spec = AbstractSpec::new(
        &grid,
        &ReachAvoid {
            initial: Hyperbox::new([-0.087, -0.5], [0.087, 0.5]).unwrap(),
            targets: vec![Hyperbox::new([2.836, -1.0], [3.447, 1.0]).unwrap()],
            obstacles: vec![],
            safe: Vec::new(),
            conditions: Default::default(),
        },
    );
    (common::pendulum(), grid, actions, spec)
}

fn vehicle_problem() -> (Ode<3, 2>, Grid<3>, ActionSet<2>, AbstractSpec) {
    let (grid, actions, spec) = common::small_vehicle_maze();
    let spec = AbstractSpec::new(&grid, &spec);
    (common::vehicle(), grid, actions, spec)
}

fn validation() -> ValidationOptions {
    ValidationOptions {
        samples: 20,
        random_pairs: 2_000,
        seed: 99,
        max_witnesses: 100,
        pac_confidence: 0.95,
        pac_samples: 1000,
        pac_target: 0.05,
        certify: true,
    }
}

/// Builds both abstractions and audits the sampled one; returns the audit.
fn audit<S, const N: usize, const M: usize>(
    system: &S,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
    spec: &AbstractSpec,
    builder: Sampled,
) -> tempo::audit::SampledAudit
where
    S: ControlSystem<N, M>,
{
    let (sampled, stats) = builder
        .build_with_stats(system, grid, actions, &|_| {})
        .unwrap();
    let growth = GrowthBound::new(builder.max_substep)
        .build(system, grid, actions, &|_| {})
        .unwrap();
    let cost = |_: CellId, a| actions.timestep(a);
    let solution = worst_case_value(&sampled, spec, cost, SynthesisOptions::default());
    audit_sampled(
        system,
        grid,
        actions,
        &builder,
        &sampled,
        &stats,
        &growth,
        spec,
        &initial_cells(grid, spec),
        &cost,
        &solution,
        &validation(),
        None,
    )
}

/// The hull of the initial cells: an initial set that fills its cells, so the certificate
/// speaks of states uniform in them (these tests are not about the certificate's start).
fn initial_cells<const N: usize>(grid: &Grid<N>, spec: &AbstractSpec) -> Hyperbox<N> {
    let boxes: Vec<Hyperbox<N>> = spec.initial.iter().map(|&c| grid.cell_box(c)).collect();
    Hyperbox {
        lower: std::array::from_fn(|d| {
            boxes
                .iter()
                .map(|b| b.lower[d])
                .fold(f64::INFINITY, f64::min)
        }),
        upper: std::array::from_fn(|d| {
            boxes
                .iter()
                .map(|b| b.upper[d])
                .fold(f64::NEG_INFINITY, f64::max)
        }),
    }
}

#[test]
fn sampled_successors_lie_inside_growth_bound_successors() {
    let (p, pg, pa, ps) = pendulum_problem();
    let (v, vg, va, vs) = vehicle_problem();
    for (samples, seed, corners) in [(1, 1, false), (10, 2, true), (50, 3, false)] {
        for policy in [OutOfDomain::Conservative, OutOfDomain::Ignore] {
            let b = |max_substep| Sampled {
                samples,
                seed,
                corners,
                policy,
                max_substep,
            };
            let a = audit(&p, &pg, &pa, &ps, b(0.02));
            assert_eq!(a.inclusion_violations, 0, "pendulum N = {samples}: {a:?}");
            assert!(a.coverage > 0.0 && a.coverage <= 1.0);
            let a = audit(&v, &vg, &va, &vs, b(0.1));
            assert_eq!(a.inclusion_violations, 0, "vehicle N = {samples}");
            assert!(a.coverage > 0.0 && a.coverage <= 1.0);
        }
    }
}

#[test]
fn the_inclusion_check_can_fail() {
    // A sampled abstraction of a faster pendulum (g = 30) is not inside the growth bound of
    // the real one: the check must see it.
    let (p, grid, actions, spec) = pendulum_problem();
    let fast = common::pendulum_with(30.0, 1.0);
    let builder = Sampled {
        samples: 20,
        seed: 5,
        corners: true,
        policy: OutOfDomain::Conservative,
        max_substep: 0.02,
    };
    let (sampled, stats) = builder
        .build_with_stats(&fast, &grid, &actions, &|_| {})
        .unwrap();
    let growth = GrowthBound::new(0.02)
        .build(&p, &grid, &actions, &|_| {})
        .unwrap();
    let cost = |_: CellId, a| actions.timestep(a);
    let solution = worst_case_value(&sampled, &spec, cost, SynthesisOptions::default());
    let a = audit_sampled(
        &p,
        &grid,
        &actions,
        &builder,
        &sampled,
        &stats,
        &growth,
        &spec,
        &initial_cells(&grid, &spec),
        &cost,
        &solution,
        &validation(),
        None,
    );
    assert!(a.inclusion_violations > 0);
}

#[test]
fn sampled_abstraction_does_not_depend_on_the_thread_count() {
    let (v, grid, actions, _) = vehicle_problem();
    let builder = Sampled {
        samples: 7,
        seed: 42,
        corners: false,
        policy: OutOfDomain::Conservative,
        max_substep: 0.1,
    };
    let build = |threads| {
        common::with_threads(threads, || {
            builder
                .build_with_stats(&v, &grid, &actions, &|_| {})
                .unwrap()
        })
    };
    let one = build(1);
    let two = build(2);
    assert!(one == two, "1 and 2 threads differ");
    let other_seed = Sampled {
        seed: 43,
        ..builder
    }
    .build(&v, &grid, &actions, &|_| {})
    .unwrap();
    assert!(other_seed != one.0, "the seed must matter");
}

#[test]
fn the_out_of_domain_policy_is_explicit() {
    let (v, grid, actions, _) = vehicle_problem();
    let b = |policy| Sampled {
        samples: 10,
        seed: 3,
        corners: false,
        policy,
        max_substep: 0.1,
    };
    let (conservative, cs) = b(OutOfDomain::Conservative)
        .build_with_stats(&v, &grid, &actions, &|_| {})
        .unwrap();
    let (ignore, is) = b(OutOfDomain::Ignore)
        .build_with_stats(&v, &grid, &actions, &|_| {})
        .unwrap();
    assert_eq!(cs.left, is.left, "the same samples leave the box");
    assert!(
        cs.left.iter().sum::<u64>() > 0,
        "the case must have samples leaving the box"
    );
    let (c, i) = (conservative.stats(), ignore.stats());
    assert!(i.available_pairs > c.available_pairs);
    // Where both are available, they saw the same samples: identical successors.
    for cell in grid.cells() {
        for a in actions.ids() {
            let (sc, si) = (conservative.successors(cell, a), ignore.successors(cell, a));
            if !sc.is_empty() {
                assert_eq!(sc, si);
            }
        }
    }
}

#[test]
fn validation_finds_the_misses_of_few_samples_and_fewer_of_many() {
    let (v, grid, actions, spec) = vehicle_problem();
    let b = |samples| Sampled {
        samples,
        seed: 11,
        corners: false,
        policy: OutOfDomain::Conservative,
        max_substep: 0.1,
    };
    let few = audit(&v, &grid, &actions, &spec, b(1));
    let many = audit(&v, &grid, &actions, &spec, b(100));
    assert!(few.validation_miss_share() > many.validation_miss_share());
    assert!(few.missing_mass_upper > many.missing_mass_upper);
    assert!(few.good_turing > many.good_turing);
    assert!(few.misses_found > 0 && !few.witnesses.is_empty());
    // Every witness is a real counterexample: its end state is not a successor.
    let (sampled, _) = b(1).build_with_stats(&v, &grid, &actions, &|_| {}).unwrap();
    for w in &few.witnesses {
        let end: [f64; 3] = w.end.clone().try_into().unwrap();
        let reached = grid.cell_of(&end);
        assert_eq!(reached, w.reached);
        assert!(reached.is_none_or(|c| !sampled.successors(w.cell, w.action).contains(c)));
        let start: [f64; 3] = w.start.clone().try_into().unwrap();
        assert!(grid.cell_box(w.cell).contains_point(&start));
    }
    // Controller pairs come first.
    let first_other = few.witnesses.iter().position(|w| !w.on_controller);
    if let Some(k) = first_other {
        assert!(few.witnesses[k..].iter().all(|w| !w.on_controller) || few.controller_pairs == 0);
    }
}

#[test]
fn a_growth_bound_controller_certifies_itself() {
    let (p, grid, actions, spec) = pendulum_problem();
    let growth = GrowthBound::new(0.02)
        .build(&p, &grid, &actions, &|_| {})
        .unwrap();
    let cost = |_: CellId, a| actions.timestep(a);
    let solution = worst_case_value(&growth, &spec, cost, SynthesisOptions::default());
    let evaluated = evaluate_controller(&growth, &spec, cost, &solution.controller);
    assert_eq!(evaluated, solution.value);
    assert!(solution.guarantee(&spec).is_some());
}
