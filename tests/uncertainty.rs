//! Disturbances, measurement errors and sets cut down by inequalities: each is sound where
//! it is modelled, and leaving it out of the abstraction is caught.

mod common;

use std::collections::BTreeMap;
use std::sync::Arc;
use tempo::abstraction::growth_bound::start_radius;
use tempo::abstraction::tube::{TUBE_MARGIN, Tube, TubeRadii};
use tempo::abstraction::{
    Abstraction, AbstractionBuilder, ActionId, ActionSet, GrowthBound, InputSpacing,
};
use tempo::cost::Time;
use tempo::equations::inequality::Conditions;
use tempo::geometry::Hyperbox;
use tempo::grid::{CellId, Grid};
use tempo::integrate::{Schedule, rk4_step};
use tempo::signal::{RunNoise, SignalKind};
use tempo::simulate::{ClosedLoop, SimulationOptions, Starts};
use tempo::spec::{AbstractSpec, BetweenSamples, ReachAvoid, SetConditions};
use tempo::synthesis::{SynthesisOptions, worst_case_value};
use tempo::system::{ControlSystem, Disturbed, Ode, State, Uncertainty};

fn disturbed(w: State<2>) -> Ode<2, 1> {
    let m = common::model_of(
        &["theta", "omega"],
        &["u"],
        &["omega", "-9.81 * sin(theta) + u"],
    );
    Ode::new(m).with_uncertainty(Uncertainty {
        disturbance: w,
        measurement_error: [0.0; 2],
    })
}

/// Fine steps per abstraction substep in the concrete runs.
const FINE: usize = 10;
const SUBSTEP: f64 = 0.02;

/// Where the trajectory from `x0` under the input `u` and the signal of `noise` is after
/// each fine step up to `tau`.
fn disturbed_path(
    system: &Ode<2, 1>,
    u: f64,
    tau: f64,
    x0: State<2>,
    noise: &mut RunNoise<2>,
) -> Vec<State<2>> {
    let terms = system.input_terms(&[u]);
    let steps = (tau / SUBSTEP).round() as usize * FINE;
    let h = tau / steps as f64;
    let mut x = x0;
    let mut path = Vec::with_capacity(steps);
    for _ in 0..steps {
        let d = Disturbed {
            system,
            value: noise.disturbance(),
        };
        x = rk4_step(&d, &terms, &x, h);
        path.push(x);
    }
    path
}

struct Escapes {
    /// Ends outside the successors of their pair.
    successors: u64,
    /// Fine states outside the tube segment of their time.
    tube: u64,
    /// Runs of each signal kind checked.
    runs: [u64; 3],
}

/// Runs disturbed trajectories (every signal kind) from pairs available in `abs`, built for
/// `bound`, and counts what leaves the successors and the tube of `bound`.
fn escapes(bound: &Ode<2, 1>, signal: &Ode<2, 1>) -> Escapes {
    let grid = Grid::new(Hyperbox::new([-1.0, -2.0], [1.0, 2.0]).unwrap(), [0.1, 0.1]).unwrap();
    let actions = ActionSet::grid(
        &Hyperbox::new([-1.0], [1.0]).unwrap(),
        &[InputSpacing::Step(1.0)],
        vec![0.1, 0.2],
    )
    .unwrap();
    let abs: Abstraction = GrowthBound::new(SUBSTEP)
        .build(bound, &grid, &actions, &|_| {})
        .unwrap();
    let schedule = Schedule::new(actions.timesteps(), SUBSTEP).unwrap();
    let substeps_to = schedule.substeps_to_timestep().to_vec();
    let margin = grid.cell_size().map(|e| TUBE_MARGIN * e);
    let mut out = Escapes {
        successors: 0,
        tube: 0,
        runs: [0; 3],
    };
    let mut run = 0u64;
    for c in (0..grid.num_cells() as u32).step_by(23) {
        let cell = CellId(c);
        for a in 0..actions.len() as u32 {
            let action = ActionId(a);
            let succ = abs.successors(cell, action);
            if succ.is_empty() {
                continue;
            }
            let (input, t) = actions.split(action);
            let u = actions.inputs()[input];
            let tau = actions.timesteps()[t];
            // The tube of the bound's system around the centre's RK4 pass.
            let terms = bound.input_terms(&u);
            let mut states = Vec::new();
            let mut snapshots = vec![[0.0; 2]; actions.timesteps().len()];
            schedule.flow_dense(
                bound,
                &terms,
                &grid.centre(cell),
                &mut states,
                &mut snapshots,
            );
            let radii = TubeRadii::new(
                bound,
                grid.domain(),
                &u,
                &start_radius(bound, &grid),
                &schedule,
                false,
            );
            let tube = Tube::new(bound, &u, &states, &radii, &margin);
            let cell_box = grid.cell_box(cell);
            for k in 0..12u64 {
                // Corners first (the extremes of the start), then seeded uniform points.
                let x0 = if k < 4 {
                    [
                        if k & 1 == 0 {
                            cell_box.lower[0]
                        } else {
                            cell_box.upper[0]
                        },
                        if k & 2 == 0 {
                            cell_box.lower[1]
                        } else {
                            cell_box.upper[1]
                        },
                    ]
                } else {
                    let f = (k as f64 * 0.618_034).fract();
                    let g = (k as f64 * 0.414_214).fract();
                    [cell_box.lower[0] + f * 0.1, cell_box.lower[1] + g * 0.1]
                };
                let mut noise = RunNoise::new(signal.uncertainty(), 11, run);
                out.runs[run as usize % 3] += 1;
                run += 1;
                let path = disturbed_path(signal, u[0], tau, x0, &mut noise);
                let end = path.last().unwrap();
                if !grid.cell_of(end).is_some_and(|c| succ.contains(c)) {
                    out.successors += 1;
                }
                for (j, x) in path.iter().enumerate() {
                    let segment = j / FINE;
                    if segment >= substeps_to[t] {
                        break;
                    }
                    match tube.segments.get(segment) {
                        Some(b) if b.contains_point(x) => {}
                        Some(_) => out.tube += 1,
                        None => break, // the tube ended: the action is unusable under avoid
                    }
                }
            }
        }
    }
    out
}

#[test]
fn disturbed_trajectories_stay_in_successors_and_tubes_and_escape_a_bound_without_w() {
    let w = [0.3, 3.0];
    let sound = escapes(&disturbed(w), &disturbed(w));
    assert!(sound.runs.iter().all(|&r| r > 300), "{:?}", sound.runs);
    assert_eq!(sound.successors, 0, "an end left the successors");
    assert_eq!(sound.tube, 0, "a path left the reach tube");
    // The same signals against a bound built with w = 0.
    let blind = escapes(&disturbed([0.0; 2]), &disturbed(w));
    assert!(
        blind.successors > 0,
        "no end escaped a bound that ignores w"
    );
    assert!(blind.tube > 0, "no path escaped a tube that ignores w");
}

#[test]
fn every_signal_kind_is_drawn_and_constant_signals_hold_still() {
    let u = Uncertainty {
        disturbance: [0.2, 0.1],
        measurement_error: [0.0; 2],
    };
    let kinds: Vec<SignalKind> = (0..3).map(|r| RunNoise::new(u, 1, r).kind()).collect();
    assert_eq!(
        kinds,
        [
            SignalKind::Constant,
            SignalKind::Switching,
            SignalKind::Extreme
        ]
    );
    let mut extreme = RunNoise::new(u, 1, 2);
    for _ in 0..100 {
        let d = extreme.disturbance();
        assert!(d[0].abs() == 0.2 && d[1].abs() == 0.1, "{d:?}");
    }
}

/// A one-dimensional integrator `xdot = u` whose controller reads `x` with an error of
/// 0.55, more than a cell (0.5): a reading lands up to two cells away.
fn integrator(z: f64) -> Ode<1, 1> {
    Ode::new(common::model_of(&["x"], &["u"], &["u"])).with_uncertainty(Uncertainty {
        disturbance: [0.0],
        measurement_error: [z],
    })
}

fn measured_loop_outcome(abstraction_error: f64) -> tempo::simulate::MonteCarlo {
    let grid = Grid::new(Hyperbox::new([-4.0], [16.0]).unwrap(), [0.5]).unwrap();
    let actions = ActionSet::grid(
        &Hyperbox::new([-2.0], [2.0]).unwrap(),
        &[InputSpacing::Step(0.5)],
        // Long enough that a step moves farther than the reading's spread (2.7 m).
        vec![1.0, 2.0],
    )
    .unwrap();
    let spec = ReachAvoid {
        initial: Hyperbox::new([1.0], [2.0]).unwrap(),
        targets: vec![Hyperbox::new([6.0], [12.0]).unwrap()],
        obstacles: vec![],
        safe: Vec::new(),
        conditions: SetConditions::default(),
    };
    let model_of_abstraction = integrator(abstraction_error);
    let abs = GrowthBound::new(0.05)
        .build(&model_of_abstraction, &grid, &actions, &|_| {})
        .unwrap();
    let aspec = AbstractSpec::under(&grid, &spec, &[abstraction_error]);
    let cost = |_, a| actions.timestep(a);
    let solution = worst_case_value(&abs, &aspec, cost, SynthesisOptions::default());
    assert!(
        solution.guarantee(&aspec).is_some(),
        "the case must be feasible: {} targets, {} of {} cells in the domain, initial {:?}",
        aspec.num_targets(),
        solution.domain_size(),
        grid.num_cells(),
        aspec.initial
    );
    // The true loop always reads with the error.
    let truth = integrator(0.55);
    let closed = ClosedLoop {
        system: &truth,
        grid: &grid,
        actions: &actions,
        controller: &solution.controller,
        value: &solution.value,
        spec: &spec,
        cost: &Time,
        abstraction: Some(&abs),
        memory: None,
        options: SimulationOptions {
            substep: 0.01,
            max_steps: 1000,
            between_samples: BetweenSamples::Ignore,
            goal: tempo::simulate::Goal::Reach,
        },
    };
    closed.monte_carlo(Starts::Domain, 3000, 4)
}

#[test]
fn a_loop_that_reads_perturbed_states_meets_its_guarantee_only_if_the_abstraction_knows() {
    let aware = measured_loop_outcome(0.55);
    assert_eq!(aware.reached, aware.runs, "{aware:?}");
    assert!(aware.max_ratio <= 1.0 + 1e-12, "{aware:?}");
    let blind = measured_loop_outcome(0.0);
    assert!(
        blind.failures() > 0,
        "an abstraction without the reading error was never caught: {blind:?}"
    );
}

/// Cells whose label dense sampling contradicts: a target cell (grown by `z`) with a point
/// outside the set, or an obstacle point in a cell not labelled an obstacle.
fn contradicted(
    grid: &Grid<2>,
    spec: &ReachAvoid<2>,
    z: f64,
    target: &dyn Fn(CellId) -> bool,
    obstacle: &dyn Fn(CellId) -> bool,
) -> usize {
    let mut bad = 0;
    for cell in grid.cells() {
        let b = grid.cell_box(cell);
        let grown = Hyperbox::new(
            [b.lower[0] - z, b.lower[1] - z],
            [b.upper[0] + z, b.upper[1] + z],
        )
        .unwrap();
        let points = (0..=20).flat_map(|i| {
            (0..=20).map(move |j| {
                [
                    grown.lower[0] + (grown.upper[0] - grown.lower[0]) * f64::from(i) / 20.0,
                    grown.lower[1] + (grown.upper[1] - grown.lower[1]) * f64::from(j) / 20.0,
                ]
            })
        });
        let pts: Vec<[f64; 2]> = points.collect();
        if target(cell) && pts.iter().any(|x| !spec.in_target(x)) {
            bad += 1;
        }
        if !obstacle(cell) && pts.iter().any(|x| spec.in_obstacle(x)) {
            bad += 1;
        }
    }
    bad
}

#[test]
fn inequality_labels_agree_with_dense_sampling_and_a_centre_test_is_caught() {
    let grid = Grid::new(Hyperbox::new([0.0, 0.0], [4.0, 4.0]).unwrap(), [0.25, 0.25]).unwrap();
    let states = ["x".to_string(), "y".to_string()];
    let parse = |t: &str| {
        Some(Arc::new(
            Conditions::parse("where", &[t.to_string()], &states, &BTreeMap::new()).unwrap(),
        ))
    };
    let spec = ReachAvoid {
        initial: Hyperbox::new([0.1, 0.1], [0.2, 0.2]).unwrap(),
        targets: vec![Hyperbox::new([2.0, 2.0], [4.0, 4.0]).unwrap()],
        obstacles: vec![Hyperbox::new([0.0, 1.0], [2.0, 3.0]).unwrap()],
        safe: Vec::new(),
        conditions: SetConditions {
            initial: None,
            targets: vec![parse("x * y >= 6")],
            obstacles: vec![parse("(x - 1)^2 + (y - 2)^2 <= 0.6")],
            safe: Vec::new(),
        },
    };
    for z in [0.0, 0.1] {
        let aspec = AbstractSpec::under(&grid, &spec, &[z, z]);
        assert!(aspec.num_targets() > 0 && aspec.num_obstacles() > 0);
        let wrong = contradicted(&grid, &spec, z, &|c| aspec.is_target(c), &|c| {
            aspec.is_obstacle(c)
        });
        assert_eq!(wrong, 0, "z = {z}");
    }
    // A deliberately wrong labelling: each inequality tested at the cell's centre only.
    let centre_test = |c: CellId, boxes: &[Hyperbox<2>], conds: &[tempo::spec::Condition]| {
        let x = grid.centre(c);
        boxes
            .iter()
            .zip(conds)
            .any(|(b, q)| b.contains_point(&x) && q.as_ref().is_none_or(|q| q.hold_at(&x)))
    };
    let wrong = contradicted(
        &grid,
        &spec,
        0.0,
        &|c| centre_test(c, &spec.targets, &spec.conditions.targets),
        &|c| centre_test(c, &spec.obstacles, &spec.conditions.obstacles),
    );
    assert!(wrong > 0, "the centre test was not caught");
}
