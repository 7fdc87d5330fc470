//! Closed-loop Monte Carlo: growth-bound guarantees hold on the concrete ODE, sampled ones are
//! caught failing, the counts do not depend on the thread count, and an exported controller
//! gives the same actions when read back.

mod common;
use std::path::Path;
use tempo::abstraction::{
    Abstraction, AbstractionBuilder, ActionSet, GrowthBound, InputSpacing, OutOfDomain, Sampled,
};
use tempo::cost::{Effort, Time};
use tempo::geometry::Hyperbox;
use tempo::grid::Grid;
use tempo::integrate::rk4_step;
use tempo::output::controller_file::{SimulationHeader, load_controller, write_controller};
use tempo::plan::Experiment;
use tempo::plan::schema::CostConfig;
use tempo::run::simulate_controller_file;
use tempo::simulate::{ClosedLoop, Outcome, SimulationOptions, Starts};
use tempo::spec::{AbstractSpec, BetweenSamples, ReachAvoid};
use tempo::synthesis::{Solution, SynthesisOptions, worst_case_value};
use tempo::system::{ControlSystem, Ode};

struct PendulumCase {
    grid: Grid<2>,
    actions: ActionSet<1>,
    spec: ReachAvoid<2>,
    abs: Abstraction,
    solution: Solution,
}

fn pendulum_case() -> PendulumCase {
    let domain = Hyperbox::new(
        [-std::f64::consts::PI, -10.0],
        [2.0 * std::f64::consts::PI, 10.0],
    )
    .unwrap();
    let grid = Grid::new(domain, [0.15, 0.15]).unwrap();
    let actions = ActionSet::grid(
        &Hyperbox::new([-6.0], [6.0]).unwrap(),
        &[InputSpacing::Step(1.5)],
        vec![0.1, 0.15, 0.2, 0.25, 0.3],
    )
    .unwrap();
    let spec = ReachAvoid {
        initial: Hyperbox::new([-0.0873, -0.5], [0.0873, 0.5]).unwrap(),
        targets: vec![Hyperbox::new([2.8362, -1.0], [3.4470, 1.0]).unwrap()],
        obstacles: vec![],
        safe: Vec::new(),
        conditions: Default::default(),
    };
    let abs = GrowthBound::new(0.03)
        .build(&common::pendulum(), &grid, &actions, &|_| {})
        .unwrap();
    let aspec = AbstractSpec::new(&grid, &spec);
    let effort = Effort { epsilon: 1e-9 };
    let cost = |_, a| {
        tempo::cost::CostModel::<2, 1>::concrete_cost(
            &effort,
            &[0.0, 0.0],
            actions.input(a),
            actions.timestep(a),
        )
    };
    let solution = worst_case_value(&abs, &aspec, cost, SynthesisOptions::default());
    assert!(
        solution.guarantee(&aspec).is_some(),
        "the case must be feasible"
    );
    PendulumCase {
        grid,
        actions,
        spec,
        abs,
        solution,
    }
}

fn loop_of<'a>(
    c: &'a PendulumCase,
    p: &'a Ode<2, 1>,
    effort: &'a Effort,
) -> ClosedLoop<'a, Ode<2, 1>, 2, 1> {
    ClosedLoop {
        system: p,
        grid: &c.grid,
        actions: &c.actions,
        controller: &c.solution.controller,
        value: &c.solution.value,
        spec: &c.spec,
        cost: effort,
        abstraction: Some(&c.abs),
        memory: None,
        options: SimulationOptions {
            substep: 0.003,
            max_steps: 10_000,
            between_samples: BetweenSamples::Ignore,
            goal: tempo::simulate::Goal::Reach,
        },
    }
}

#[test]
fn growth_bound_controllers_never_fail_in_closed_loop() {
    let case = pendulum_case();
    let p = common::pendulum();
    let effort = Effort { epsilon: 1e-9 };
    let closed = loop_of(&case, &p, &effort);
    for (starts, runs) in [(Starts::Initial, 1_000), (Starts::Domain, 3_000)] {
        let mc = closed.monte_carlo(starts, runs, 5);
        assert_eq!(mc.runs, runs);
        assert_eq!(mc.reached, runs, "{starts:?}: {mc:?}");
        assert!(
            mc.max_ratio <= 1.0 + 1e-9,
            "realized cost above v1(x0): {mc:?}"
        );
        assert!(mc.mean_cost > 0.0 || starts == Starts::Domain);
    }
}

#[test]
fn monte_carlo_does_not_depend_on_the_thread_count() {
    let case = pendulum_case();
    let p = common::pendulum();
    let effort = Effort { epsilon: 1e-9 };
    let closed = loop_of(&case, &p, &effort);
    let with =
        |threads| common::with_threads(threads, || closed.monte_carlo(Starts::Domain, 2_000, 9));
    assert_eq!(with(1), with(2));
}

#[test]
fn the_simulation_step_is_fine_enough() {
    // Halving the simulation substep moves the end state by far less than a cell.
    let p = common::pendulum();
    let v = common::vehicle();
    let integrate = |h: f64, tau: f64, x0: [f64; 2], u: f64| {
        let n = (tau / h).round() as usize;
        let u = p.input_terms(&[u]);
        (0..n).fold(x0, |x, _| rk4_step(&p, &u, &x, tau / n as f64))
    };
    let a = integrate(0.001, 0.3, [2.0, 5.0], 6.0);
    let b = integrate(0.0005, 0.3, [2.0, 5.0], 6.0);
    assert!(
        (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
        "{a:?} {b:?}"
    );
    let terms = v.input_terms(&[0.9, 0.9]);
    let run = |h: f64| {
        let n = (1.9 / h).round() as usize;
        (0..n).fold([1.0, 1.0, 0.3], |x, _| {
            rk4_step(&v, &terms, &x, 1.9 / n as f64)
        })
    };
    let (a, b) = (run(0.004), run(0.002));
    for i in 0..3 {
        assert!((a[i] - b[i]).abs() < 1e-9, "{a:?} {b:?}");
    }
}

#[test]
fn runs_are_classified() {
    let case = pendulum_case();
    let p = common::pendulum();
    let effort = Effort { epsilon: 1e-9 };
    let closed = loop_of(&case, &p, &effort);
    // Outside the state box.
    assert_eq!(closed.run(&[10.0, 0.0], false).outcome, Outcome::LeftDomain);
    // In the target: done at once, at no cost.
    let r = closed.run(&[std::f64::consts::PI, 0.0], true);
    assert_eq!(
        (r.outcome, r.cost, r.trajectory.len()),
        (Outcome::Reached, 0.0, 1)
    );
    // A cell outside the controller's domain.
    let undefined = case
        .grid
        .cells()
        .find(|c| case.solution.action(*c).is_none() && case.solution.value(*c).is_infinite())
        .expect("some cell is outside the domain");
    let r = closed.run(&case.grid.centre(undefined), false);
    assert_eq!(r.outcome, Outcome::Undefined);
    // The recorded trajectory of a successful run ends in the target.
    let r = closed.run(&[0.0, 0.0], true);
    assert_eq!(r.outcome, Outcome::Reached);
    let last: [f64; 2] = r
        .trajectory
        .last()
        .unwrap()
        .state
        .clone()
        .try_into()
        .unwrap();
    assert!(case.spec.in_target(&last));
    assert_eq!(r.trajectory.len() as u32, r.steps + 1);
}

#[test]
fn sampled_controllers_are_caught_failing() {
    let vehicle = common::vehicle();
    let (grid, actions, spec) = common::small_vehicle_maze();
    let abs = Sampled {
        samples: 1,
        seed: 1,
        corners: false,
        policy: OutOfDomain::Conservative,
        max_substep: 0.1,
    }
    .build(&vehicle, &grid, &actions, &|_| {})
    .unwrap();
    let aspec = AbstractSpec::new(&grid, &spec);
    let solution = worst_case_value(
        &abs,
        &aspec,
        |_, a| actions.timestep(a),
        SynthesisOptions::default(),
    );
    let closed = ClosedLoop {
        system: &vehicle,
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
            max_steps: 10_000,
            between_samples: BetweenSamples::Ignore,
            goal: tempo::simulate::Goal::Reach,
        },
    };
    let mc = closed.monte_carlo(Starts::Domain, 2_000, 3);
    assert!(mc.unpredicted > 0, "{mc:?}");
    assert_eq!(
        mc.unpredicted_witnesses.len() as u64,
        mc.unpredicted.min(1000)
    );
    let w = &mc.unpredicted_witnesses[0];
    let reached = w
        .reached
        .expect("an unpredicted transition lands in a cell");
    assert!(!abs.successors(w.cell, w.action).contains(reached));
}

#[test]
fn an_exported_controller_reads_back_with_the_same_actions() {
    let case = pendulum_case();
    let dir = std::env::temp_dir().join(format!("tempo-controller-{}", std::process::id()));
    let system = Experiment::load(Path::new("experiments/pendulum.toml"))
        .unwrap()
        .config
        .system;
    let cost = CostConfig::Effort { epsilon: 1e-9 };
    let path = write_controller(
        &dir,
        "row01",
        "test",
        "multi",
        &system,
        &cost,
        &case.grid,
        &case.actions,
        &case.spec,
        tempo::objective::SpecKind::ReachAvoid,
        BetweenSamples::Ignore,
        SimulationHeader {
            substep: 0.003,
            max_steps: 10_000,
            horizon: None,
        },
        &case.solution,
        None,
        Some(1.0),
    )
    .unwrap();
    let loaded = load_controller::<2, 1>(&path).unwrap();
    assert_eq!(loaded.controller, case.solution.controller);
    for c in case.grid.cells() {
        let (a, b) = (loaded.value[c.index()], case.solution.value(c));
        assert!(
            a == b || (a.is_infinite() && b.is_infinite()),
            "cell {c:?}: {a} vs {b}"
        );
    }
    assert_eq!(loaded.grid, case.grid);
    let printed = simulate_controller_file(&path, &[0.0, 0.0], 0.003, 10_000).unwrap();
    assert_eq!(printed.outcome, tempo::simulate::Outcome::Reached);
    let text = &printed.text;
    assert!(text.contains("outcome: reached the target"), "{text}");
    // The system's own names, in the table and in the trajectory.
    assert!(text.contains("start theta = 0, omega = 0:"), "{text}");
    assert!(
        text.contains("\nstep,time,theta,omega,u,timestep,cost\n"),
        "{text}"
    );
    let table = std::fs::read_to_string(path.with_extension("csv")).unwrap();
    assert!(
        table.starts_with("cell,theta,omega,value,u,timestep\n"),
        "{table}"
    );
    // Wrong dimension: an error, not a panic.
    assert!(simulate_controller_file(&path, &[0.0], 0.003, 10).is_err());
}

/// Stress runs start all over the controller's domain, not in its lowest cell ids: with
/// fewer runs than cells every heading layer of the domain gets starts (in proportion to
/// its cells), and with more runs than cells every cell is visited.
#[test]
fn stress_runs_start_all_over_the_domain() {
    let vehicle = common::vehicle();
    let domain = Hyperbox::new([-0.1, -0.1, -3.5], [10.1, 10.1, 3.5]).unwrap();
    let grid = Grid::new(domain, [0.4, 0.4, 0.4]).unwrap();
    let actions = ActionSet::grid(
        &Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap(),
        &[InputSpacing::Step(0.9), InputSpacing::Step(0.9)],
        vec![0.3],
    )
    .unwrap();
    let spec = ReachAvoid {
        initial: Hyperbox::new([0.5, 0.5, 0.0], [0.5, 0.5, 0.0]).unwrap(),
        targets: vec![Hyperbox::new([7.0, 7.0, -3.5], [9.5, 9.5, 3.5]).unwrap()],
        obstacles: Vec::new(),
        safe: Vec::new(),
        conditions: Default::default(),
    };
    // A controller on every cell: the starts, not the synthesis, are under test.
    let controller = vec![Some(tempo::abstraction::ActionId(0)); grid.num_cells()];
    let value = vec![1.0; grid.num_cells()];
    let closed = ClosedLoop {
        system: &vehicle,
        grid: &grid,
        actions: &actions,
        controller: &controller,
        value: &value,
        spec: &spec,
        cost: &Time,
        abstraction: None,
        memory: None,
        options: SimulationOptions {
            substep: 0.01,
            max_steps: 10,
            between_samples: BetweenSamples::Avoid,
            goal: tempo::simulate::Goal::Reach,
        },
    };
    let layers = grid.counts()[2] as usize;
    let cells = grid.num_cells() as u64;
    let runs = cells / 4;
    let mut per_layer = vec![0u64; layers];
    for x in closed.starts(Starts::Domain, runs, 1) {
        per_layer[grid.multi_index(grid.cell_of(&x).unwrap())[2] as usize] += 1;
    }
    let expect = runs as f64 / layers as f64;
    for (layer, &n) in per_layer.iter().enumerate() {
        // Binomial spread: within 5 standard deviations of the uniform share.
        assert!(
            (n as f64 - expect).abs() < 5.0 * expect.sqrt(),
            "heading layer {layer}: {n} starts, {expect:.0} expected ({per_layer:?})"
        );
    }
    let mut seen = vec![false; grid.num_cells()];
    for x in closed.starts(Starts::Domain, cells, 1) {
        seen[grid.cell_of(&x).unwrap().index()] = true;
    }
    assert!(
        seen.iter().all(|s| *s),
        "with as many runs as cells, every cell starts a run"
    );
}
