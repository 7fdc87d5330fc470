//! The reach tube of the `avoid` specification: sound on both systems against trajectories
//! integrated ten times finer, and not sound without the enclosure between substeps; the
//! field enclosures dominate sampled vector fields; an `avoid` controller does not cross a
//! wall that an `ignore` controller of the same abstraction size crosses.

mod common;

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use tempo::abstraction::tube::{TUBE_MARGIN, Tube, TubeRadii};
use tempo::abstraction::{
    AbstractionBuilder, ActionSet, GrowthBound, InputSpacing, OutOfDomain, Sampled,
};
use tempo::audit::{growth_bound_escapes, sample_box};
use tempo::cost::Time;
use tempo::geometry::Hyperbox;
use tempo::grid::{CellId, Grid};
use tempo::integrate::{Schedule, rk4_step};
use tempo::simulate::{ClosedLoop, SimulationOptions, Starts};
use tempo::spec::{AbstractSpec, BetweenSamples, ReachAvoid};
use tempo::synthesis::{SynthesisOptions, worst_case_value};
use tempo::system::{ControlSystem, Ode, State, Uncertainty};

/// Random sub-boxes of `states`; `f` at random points of each stays in the enclosure.
fn enclosure_holds<S, const N: usize, const M: usize>(
    system: &S,
    states: &Hyperbox<N>,
    inputs: &Hyperbox<M>,
    seed: u64,
) where
    S: ControlSystem<N, M>,
{
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    for _ in 0..2_000 {
        let a = sample_box(&mut rng, states);
        let b = sample_box(&mut rng, states);
        let region = Hyperbox {
            lower: std::array::from_fn(|i| a[i].min(b[i])),
            upper: std::array::from_fn(|i| a[i].max(b[i])),
        };
        let u = sample_box(&mut rng, inputs);
        let f = system.field_enclosure(&u, &region);
        for _ in 0..50 {
            let x = sample_box(&mut rng, &region);
            let v = system.vector_field(&x, &u);
            assert!(f.contains_point(&v), "f({x:?}, {u:?}) = {v:?} outside {f}");
        }
    }
}

#[test]
fn field_enclosures_contain_sampled_vector_fields() {
    let vehicle = common::vehicle();
    enclosure_holds(
        &common::pendulum(),
        &Hyperbox::new([-3.2, -10.0], [6.3, 10.0]).unwrap(),
        &Hyperbox::new([-6.0], [6.0]).unwrap(),
        1,
    );
    enclosure_holds(
        &vehicle,
        &Hyperbox::new([-0.1, -0.1, -3.6], [10.1, 10.1, 3.6]).unwrap(),
        &Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap(),
        2,
    );
}

/// Over random (cell, input) pairs, the share of fine states (corners first, then uniform
/// starts, integrated at a tenth of the substep) that are outside every box of `boxes`;
/// `boxes(start-cell centre trajectory) -> segment boxes`, checked on the fine states of
/// each segment's time span.
fn outside_share<S, const N: usize, const M: usize>(
    system: &S,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
    max_substep: f64,
    pairs: usize,
    seed: u64,
    substeps_only: bool,
) -> (u64, u64)
where
    S: ControlSystem<N, M>,
{
    let schedule = Schedule::new(actions.timesteps(), max_substep).unwrap();
    let substeps: Vec<f64> = schedule.substeps().collect();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let (mut outside, mut checked) = (0u64, 0u64);
    let mut states = Vec::new();
    let mut snapshots = vec![[0.0; N]; actions.timesteps().len()];
    for _ in 0..pairs {
        let cell = CellId(rng.random_range(0..grid.num_cells() as u32));
        let input = rng.random_range(0..actions.inputs().len());
        let u = actions.inputs()[input];
        let terms = system.input_terms(&u);
        let radii = TubeRadii::new(
            system,
            grid.domain(),
            &u,
            &grid.half_cell(),
            &schedule,
            false,
        );
        schedule.flow_dense(
            system,
            &terms,
            &grid.centre(cell),
            &mut states,
            &mut snapshots,
        );
        // The builder's margin, which allows for the RK4 error of the centres.
        let margin = grid.cell_size().map(|e| TUBE_MARGIN * e);
        let tube = Tube::new(system, &u, &states, &radii, &margin);
        assert_eq!(
            tube.segments.len(),
            substeps.len(),
            "every segment enclosed"
        );
        let b = grid.cell_box(cell);
        let starts: Vec<State<N>> = (0..(1usize << N))
            .map(|k| {
                std::array::from_fn(|i| {
                    if k >> i & 1 == 1 {
                        b.upper[i]
                    } else {
                        b.lower[i]
                    }
                })
            })
            .chain((0..12).map(|_| sample_box(&mut rng, &b)))
            .collect();
        for x0 in starts {
            let mut x = x0;
            for (k, &h) in substeps.iter().enumerate() {
                let fine = 10;
                for j in 1..=fine {
                    x = rk4_step(system, &terms, &x, h / f64::from(fine));
                    // With only the substep boxes, a state inside the segment is tested
                    // against the box at the nearer end of it.
                    let inside = if substeps_only {
                        let end = if j * 2 <= fine { k } else { k + 1 };
                        Hyperbox::around(&states[end], &radii.radius[end]).contains_point(&x)
                    } else {
                        tube.segments[k].contains_point(&x)
                    };
                    checked += 1;
                    outside += u64::from(!inside);
                }
            }
        }
    }
    (outside, checked)
}

fn pendulum_case() -> (Ode<2, 1>, Grid<2>, ActionSet<1>) {
    let grid = Grid::new(
        Hyperbox::new([-3.2, -10.0], [6.3, 10.0]).unwrap(),
        [0.1, 0.1],
    )
    .unwrap();
    let actions = ActionSet::grid(
        &Hyperbox::new([-6.0], [6.0]).unwrap(),
        &[InputSpacing::Step(1.5)],
        vec![0.1, 0.3],
    )
    .unwrap();
    (common::pendulum(), grid, actions)
}

fn vehicle_case() -> (Grid<3>, ActionSet<2>) {
    let grid = Grid::new(
        Hyperbox::new([-0.1, -0.1, -3.5], [10.1, 10.1, 3.5]).unwrap(),
        [0.2, 0.2, 0.2],
    )
    .unwrap();
    let actions = ActionSet::grid(
        &Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap(),
        &[InputSpacing::Step(0.3), InputSpacing::Step(0.3)],
        vec![0.2, 0.5, 0.8],
    )
    .unwrap();
    (grid, actions)
}

#[test]
fn the_tube_contains_every_fine_state_on_both_systems() {
    let vehicle = common::vehicle();
    let (p, grid, actions) = pendulum_case();
    let (outside, checked) = outside_share(&p, &grid, &actions, 0.05, 400, 3, false);
    assert_eq!(
        outside, 0,
        "pendulum: {outside} of {checked} fine states outside the tube"
    );
    let (grid, actions) = vehicle_case();
    let (outside, checked) = outside_share(&vehicle, &grid, &actions, 0.1, 400, 4, false);
    assert_eq!(
        outside, 0,
        "vehicle: {outside} of {checked} fine states outside the tube"
    );
}

/// Without the enclosure between substeps, only the growth-bound boxes at the substeps:
/// with long substeps (0.2 s) the vehicle moves up to 0.25 m between two boxes whose
/// radius is about a cell, so fine states halfway between them are outside both.
#[test]
fn the_boxes_at_the_substeps_alone_are_not_a_tube() {
    let vehicle = common::vehicle();
    let (grid, actions) = vehicle_case();
    let (outside, checked) = outside_share(&vehicle, &grid, &actions, 0.2, 400, 5, true);
    assert!(
        outside > 0,
        "substep boxes alone held all {checked} fine states: the test cannot fail"
    );
}

/// A corridor maze with one thin wall between start and target, on a grid where the wall
/// lies inside one column of cells: sampled at long timesteps, the `ignore` controller
/// jumps over the wall; the `avoid` controller of the same abstraction size goes round it.
#[test]
fn an_avoid_controller_does_not_cross_a_wall_an_ignore_controller_crosses() {
    let vehicle = common::vehicle();
    let domain = Hyperbox::new([0.0, 0.0, -3.5], [6.0, 3.0, 3.5]).unwrap();
    let grid = Grid::new(domain, [0.2, 0.2, 0.25]).unwrap();
    let actions = ActionSet::grid(
        &Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap(),
        &[InputSpacing::Step(0.5), InputSpacing::Step(0.5)],
        vec![0.3, 1.2],
    )
    .unwrap();
    // A wall 0.04 m thick across the lower two thirds, inside the cell column [2.8, 3.0]
    // at sampling instants... and a gap above it.
    let spec = ReachAvoid {
        initial: Hyperbox::new([0.9, 0.9, 0.0], [0.9, 0.9, 0.0]).unwrap(),
        targets: vec![Hyperbox::new([4.6, 0.4, -3.5], [5.4, 1.4, 3.5]).unwrap()],
        obstacles: vec![Hyperbox::new([2.88, 0.0, -3.5], [2.92, 2.0, 3.5]).unwrap()],
        safe: Vec::new(),
        conditions: Default::default(),
    };
    let abstract_spec = AbstractSpec::new(&grid, &spec);
    let safe = spec.safe_set(&grid);
    let builder = GrowthBound::new(0.05);
    let ignore = builder.build(&vehicle, &grid, &actions, &|_| {}).unwrap();
    let avoid = builder
        .build_avoiding(&vehicle, &grid, &actions, &safe, &|_| {})
        .unwrap();
    let cost = |_: CellId, a| actions.timestep(a);
    let mut crossings = Vec::new();
    for (abs, between) in [
        (&ignore, BetweenSamples::Ignore),
        (&avoid, BetweenSamples::Avoid),
    ] {
        let solution = worst_case_value(abs, &abstract_spec, cost, SynthesisOptions::default());
        assert!(
            solution.guarantee(&abstract_spec).is_some(),
            "{between:?}: the maze must be solvable"
        );
        let closed = ClosedLoop {
            system: &vehicle,
            grid: &grid,
            actions: &actions,
            controller: &solution.controller,
            value: &solution.value,
            spec: &spec,
            cost: &Time,
            abstraction: Some(abs),
            memory: None,
            options: SimulationOptions {
                substep: 0.005,
                max_steps: 10_000,
                between_samples: between,
                goal: tempo::simulate::Goal::Reach,
            },
        };
        let mc = closed.monte_carlo(Starts::Domain, 2_000, 9);
        crossings.push((mc.intersample, mc.failures(), mc.runs));
    }
    // The in-run check of the fine paths: it finds the ignore abstraction's crossings and
    // none of the avoid abstraction's.
    let fine_paths = |abs| {
        growth_bound_escapes(
            &vehicle,
            &grid,
            &actions,
            abs,
            3_000,
            20,
            0.005,
            4,
            Some(&safe),
        )
        .unsafe_samples
        .expect("checked under avoid")
    };
    assert!(fine_paths(&ignore) > 0, "the check must be able to fail");
    assert_eq!(fine_paths(&avoid), 0);
    let (ignore_crossed, _, runs) = crossings[0];
    let (avoid_crossed, avoid_failed, _) = crossings[1];
    assert!(
        ignore_crossed > 0,
        "the ignore controller must cross the wall: {crossings:?}"
    );
    assert_eq!(avoid_crossed, 0, "{crossings:?}");
    assert_eq!(avoid_failed, 0, "{crossings:?} of {runs}");
}

/// Sampled `avoid`: no stored sample trajectory of a usable action meets an obstacle at any
/// substep (the samples are regenerated from the same streams and checked).
#[test]
fn sampled_avoid_keeps_no_action_whose_samples_cross() {
    let vehicle = common::vehicle();
    let domain = Hyperbox::new([0.0, 0.0, -3.5], [4.0, 4.0, 3.5]).unwrap();
    let grid = Grid::new(domain, [0.4, 0.4, 0.5]).unwrap();
    let actions = ActionSet::grid(
        &Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap(),
        &[InputSpacing::Step(1.0), InputSpacing::Step(1.0)],
        vec![0.3, 0.9],
    )
    .unwrap();
    let obstacles = vec![
        Hyperbox::new([1.9, 0.0, -3.5], [2.0, 2.5, 3.5]).unwrap(),
        Hyperbox::new([0.5, 3.0, -3.5], [3.5, 3.05, 3.5]).unwrap(),
    ];
    let safe = tempo::safe_set::SafeSet::new(domain, obstacles);
    let builder = Sampled {
        samples: 20,
        seed: 5,
        corners: false,
        policy: OutOfDomain::Conservative,
        max_substep: 0.1,
    };
    let (abs, stats) = builder
        .build_within(&vehicle, &grid, &actions, Some(&safe), &|_| {})
        .unwrap();
    assert!(
        stats.crossed.iter().sum::<u64>() > 0,
        "some samples must cross"
    );
    let schedule = Schedule::new(actions.timesteps(), builder.max_substep).unwrap();
    let to = schedule.substeps_to_timestep();
    let (mut states, mut snaps) = (Vec::new(), vec![[0.0; 3]; 2]);
    let mut usable_checked = 0;
    for cell in grid.cells() {
        for (input, u) in actions.inputs().iter().enumerate() {
            let terms = vehicle.input_terms(u);
            for x0 in builder.start_points(&grid, &Uncertainty::none(), cell, input) {
                schedule.flow_dense(&vehicle, &terms, &x0, &mut states, &mut snaps);
                for t in 0..actions.timesteps().len() {
                    if !abs.is_available(cell, actions.action(input, t)) {
                        continue;
                    }
                    usable_checked += 1;
                    assert!(
                        states[..=to[t]].iter().all(|x| safe.contains_point(x)),
                        "cell {cell:?}, input {input}, timestep {t}: a sample crosses"
                    );
                }
            }
        }
    }
    assert!(usable_checked > 1000);
    // The same build without the check keeps actions whose samples cross.
    let plain = builder.build(&vehicle, &grid, &actions, &|_| {}).unwrap();
    assert!(plain.stats().available_pairs > abs.stats().available_pairs);
}
