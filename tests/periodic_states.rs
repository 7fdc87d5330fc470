//! Periodic states: a unicycle whose heading wraps. Its successors hold every sampled end
//! across the seam; it keeps every pair its bounded twin has, with the same successors, and
//! gains the pairs that turn through +-pi; its controller is at least as good everywhere and
//! its closed loop, which crosses the seam, never fails; and the plan refuses what a
//! periodic state cannot be.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use tempo::abstraction::{AbstractionBuilder, ActionId, ActionSet, GrowthBound};
use tempo::cost::Time;
use tempo::equations::{Equations, Model};
use tempo::geometry::Hyperbox;
use tempo::grid::Grid;
use tempo::integrate::rk4_step;
use tempo::plan::{Experiment, Problem};
use tempo::simulate::{ClosedLoop, SimulationOptions, Starts};
use tempo::spec::BetweenSamples;
use tempo::synthesis::{SynthesisOptions, worst_case_value};
use tempo::system::{ControlSystem, Ode};

fn unicycle() -> Ode<3, 2> {
    let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    Ode::new(
        Model::new(&Equations {
            states: &names(&["x", "y", "theta"]),
            inputs: &names(&["v", "omega"]),
            parameters: &BTreeMap::new(),
            definitions: &BTreeMap::new(),
            f: &names(&["v * cos(theta)", "v * sin(theta)", "omega"]),
        })
        .unwrap(),
    )
}

fn grids() -> (Grid<3>, Grid<3>) {
    let domain = Hyperbox::new([0.0, 0.0, -PI], [3.0, 3.0, PI]).unwrap();
    let bounded = Grid::new(domain, [0.25, 0.25, 2.0 * PI / 16.0]).unwrap();
    (bounded.clone(), bounded.with_periods([false, false, true]))
}

fn unicycle_actions() -> ActionSet<2> {
    ActionSet::product(
        &[vec![-0.5, 0.5, 1.0], vec![-2.0, 0.0, 2.0]],
        vec![0.3, 0.8],
    )
    .unwrap()
}

const SUBSTEP: f64 = 0.05;

/// Where RK4 at a tenth of the abstraction's substep takes `x0` under `u` in `tau`,
/// unwrapped.
fn end_of(system: &Ode<3, 2>, u: &[f64; 2], tau: f64, x0: [f64; 3]) -> [f64; 3] {
    let terms = system.input_terms(u);
    let steps = (tau / SUBSTEP * 10.0).round() as usize;
    let h = tau / steps as f64;
    (0..steps).fold(x0, |x, _| rk4_step(system, &terms, &x, h))
}

#[test]
fn successors_across_the_seam_hold_every_sampled_end_and_keep_the_bounded_pairs() {
    let system = unicycle();
    let (bounded, periodic) = grids();
    let actions = unicycle_actions();
    let builder = GrowthBound::new(SUBSTEP);
    let flat = builder.build(&system, &bounded, &actions, &|_| {}).unwrap();
    let round = builder
        .build(&system, &periodic, &actions, &|_| {})
        .unwrap();
    // Every pair of the bounded abstraction is one of the periodic one, with the same
    // successors but where its box touches the seam (a closed box on the face at -pi meets
    // the cell behind pi); the periodic one has more pairs (those that turn through +-pi).
    let last = periodic.counts()[2] - 1;
    let (mut kept, mut gained) = (0u64, 0u64);
    for cell in periodic.cells() {
        for a in 0..actions.len() {
            let action = ActionId(a as u32);
            let f: Vec<_> = flat.successors(cell, action).iter().collect();
            let r: Vec<_> = round.successors(cell, action).iter().collect();
            if !f.is_empty() {
                kept += 1;
                assert!(f.iter().all(|c| r.contains(c)), "{cell:?} {action:?}");
                for extra in r.iter().filter(|c| !f.contains(c)) {
                    let k = periodic.multi_index(*extra)[2];
                    assert!(k == 0 || k == last, "{extra:?} is not by the seam");
                }
            } else if !r.is_empty() {
                gained += 1;
            }
        }
    }
    assert!(
        kept > 0 && gained > kept / 20,
        "kept {kept}, gained {gained}"
    );
    // Sampled ends from the cells by the seam, wrapped, are successors of their pair; some
    // of them cross it.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let (mut checked, mut crossed) = (0u64, 0u64);
    for cell in periodic.cells() {
        let k = periodic.multi_index(cell)[2];
        if !(k <= 1 || k >= 14) {
            continue;
        }
        let b = periodic.cell_box(cell);
        for a in 0..actions.len() {
            let action = ActionId(a as u32);
            let succ = round.successors(cell, action);
            if succ.is_empty() {
                continue;
            }
            let (u, tau) = (*actions.input(action), actions.timestep(action));
            for _ in 0..8 {
                let x0: [f64; 3] =
                    std::array::from_fn(|d| rng.random_range(b.lower[d]..=b.upper[d]));
                let end = end_of(&system, &u, tau, x0);
                crossed += u64::from(!(-PI..=PI).contains(&end[2]));
                let reached = periodic.cell_of(&end).expect("x and y stay in X");
                assert!(
                    succ.contains(reached),
                    "{x0:?} under {u:?} for {tau} s ends at {end:?}, outside the successors"
                );
                checked += 1;
            }
        }
    }
    assert!(
        checked > 10_000 && crossed > checked / 10,
        "{checked} {crossed}"
    );
}

/// A row of an experiment file at its own settings: its plan and system.
fn file_row(file: &str, row: usize) -> tempo::plan::RowPlan<3, 2> {
    let exp = Experiment::load(Path::new(file)).unwrap();
    Problem::<3, 2>::new(&exp, false).unwrap().rows[row].clone()
}

#[test]
fn the_periodic_controller_is_as_good_everywhere_and_its_loop_crosses_the_seam_safely() {
    let system = unicycle();
    // The temporal growth-bound row of the two files, which differ in the period only.
    let flat_plan = file_row("experiments/unicycle.toml", 1);
    let plan = file_row("experiments/unicycle_periodic.toml", 1);
    assert_eq!(flat_plan.spec, plan.spec);
    let actions = plan.actions();
    let builder = GrowthBound::new(plan.max_substep);
    let solve = |plan: &tempo::plan::RowPlan<3, 2>| {
        let grid = plan.grid();
        let safe = plan.spec.safe_set(&grid);
        let abs = builder
            .build_avoiding(&system, &grid, &actions, &safe, &|_| {})
            .unwrap();
        let aspec = plan.abstract_spec(&grid);
        let solution = worst_case_value(
            &abs,
            &aspec,
            |_, a| actions.timestep(a),
            SynthesisOptions::default(),
        );
        (grid, abs, aspec, solution)
    };
    let (_, _, flat_spec, flat) = solve(&flat_plan);
    let (periodic, abs, round_spec, round) = solve(&plan);
    assert_eq!(flat_spec, round_spec, "the sets lie inside the period");
    for cell in periodic.cells() {
        assert!(
            round.value(cell) <= flat.value(cell),
            "{cell:?}: {} periodic, {} bounded",
            round.value(cell),
            flat.value(cell)
        );
    }
    assert!(
        round.domain_size() > flat.domain_size(),
        "{} {}",
        round.domain_size(),
        flat.domain_size()
    );
    assert!(round.guarantee(&round_spec).is_some());
    let closed = ClosedLoop {
        system: &system,
        grid: &periodic,
        actions: &actions,
        controller: &round.controller,
        value: &round.value,
        spec: &plan.spec,
        cost: &Time,
        abstraction: Some(&abs),
        memory: None,
        options: SimulationOptions {
            substep: plan.max_substep / 10.0,
            max_steps: 1000,
            between_samples: BetweenSamples::Avoid,
            goal: tempo::simulate::Goal::Reach,
        },
    };
    let mc = closed.monte_carlo(Starts::Domain, 2000, 5);
    assert_eq!(mc.reached, mc.runs, "{mc:?}");
    assert!(mc.max_ratio <= 1.0 + 1e-12, "{mc:?}");
    // Some recorded run goes through the seam, and every state it records is in the
    // period.
    let crossing = (0..200).find_map(|k| {
        let run = closed.recorded_run(Starts::Domain, 2000, k, 5)?;
        let headings: Vec<f64> = run
            .trajectory
            .iter()
            .flat_map(|s| std::iter::once(s.state[2]).chain(s.path.iter().map(|p| p[2])))
            .collect();
        assert!(headings.iter().all(|h| (-PI..=PI).contains(h)));
        headings
            .windows(2)
            .any(|w| (w[1] - w[0]).abs() > PI)
            .then_some(k)
    });
    assert!(crossing.is_some(), "no run of 200 crossed the seam");
}

fn periodic_file() -> String {
    std::fs::read_to_string("experiments/unicycle_periodic.toml").unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tempo-periodic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The error of loading and planning `text`, which must be refused.
fn refusal(name: &str, text: &str) -> String {
    let path = scratch(name);
    std::fs::write(&path, text).unwrap();
    let exp = match Experiment::load(&path) {
        Ok(exp) => exp,
        Err(e) => return e.to_string(),
    };
    match Problem::<3, 2>::new(&exp, false) {
        Ok(_) => panic!("{name} was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_plan_refuses_what_a_periodic_state_cannot_be() {
    let file = periodic_file();
    let exp = Experiment::load(Path::new("experiments/unicycle_periodic.toml")).unwrap();
    let problem = Problem::<3, 2>::new(&exp, false).unwrap();
    assert!(
        problem
            .rows
            .iter()
            .all(|r| r.periodic == [false, false, true])
    );
    assert!(problem.rows[0].grid().periods().is_periodic(2));
    let period = "periodic = { theta = [-3.141592653589793, 3.141592653589793] }";
    let cases = [
        (
            "not-periodic.toml",
            file.replace(
                "\"v * sin(theta)\", \"omega\"]",
                "\"v * sin(theta)\", \"omega + 0.1 * theta\"]",
            ),
            &["state.periodic.theta", "does not repeat over the period"][..],
        ),
        (
            "short-period.toml",
            file.replace(period, "periodic = { theta = [-3.14159, 3.14159] }"),
            &["state.periodic.theta", "must be the state box"][..],
        ),
        (
            "unknown-state.toml",
            file.replace(period, "periodic = { phi = [-3.141592653589793, 3.141592653589793] }"),
            &["state.periodic.phi", "is not a state"][..],
        ),
        (
            "one-end.toml",
            file.replace(period, "periodic = { theta = [1.0] }"),
            &["state.periodic.theta", "expected [lower, upper]"][..],
        ),
        (
            "scots-grid.toml",
            file.replace(period, &format!("{period}\ngrid = \"scots\"")),
            &["state.periodic", "state.grid"][..],
        ),
        (
            "past-the-seam.toml",
            file.replace(
                "{ lower = [4.0, 2.0, 2.4], upper = [4.8, 3.0, 3.141592653589793] }",
                "{ lower = [4.0, 2.0, 2.4], upper = [4.8, 3.0, 3.9] }",
            ),
            &["spec.targets[0]", "not inside the state box"][..],
        ),
        (
            "obstacle-past-the-seam.toml",
            file.replace(
                "{ lower = [2.2, 1.2, -3.141592653589793], upper = [2.6, 5.0, 3.141592653589793] }",
                "{ lower = [2.2, 1.2, -3.141592653589793], upper = [2.6, 5.0, 3.5] }",
            ),
            &["spec.obstacles[0]", "reaches past the period", "two boxes"][..],
        ),
        (
            "row-moves-the-period.toml",
            file.replace(
                "timesteps = [0.3]\n",
                "timesteps = [0.3]\nstate = { lower = [0.0, 0.0, -3.5], upper = [5.0, 5.0, 3.5] }\n",
            ),
            &["rows[0].state", "must keep its period"][..],
        ),
    ];
    for (name, text, expected) in cases {
        assert_ne!(text, file, "{name}: the replacement must apply");
        let message = refusal(name, &text);
        for e in expected {
            assert!(message.contains(e), "{name}: `{message}` lacks `{e}`");
        }
    }
    // The vehicle's heading box is wider than 2 pi: its field does not repeat over it.
    let wide = std::fs::read_to_string("experiments/path_planning.toml")
        .unwrap()
        .replace(
            "cell_size = [0.2, 0.2, 0.2]",
            "cell_size = [0.2, 0.2, 0.2]\nperiodic = { theta = [-3.541592653589793, 3.541592653589793] }",
        );
    let message = refusal("wide.toml", &wide);
    assert!(
        message.contains("state.periodic.theta") && message.contains("does not repeat"),
        "{message}"
    );
}

#[test]
fn a_run_exports_controllers_that_keep_the_period() {
    let out = scratch("run");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_tempo"))
        .args([
            "run",
            "experiments/unicycle_periodic.toml",
            "--quick",
            "--out",
        ])
        .arg(&out)
        .args(["--controller-format", "scots"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&status.stderr);
    assert!(status.status.success(), "{stderr}");
    // SCOTS's grid does not wrap: its file is not written, and the run says why.
    assert!(stderr.contains("state dimension 3 is periodic"), "{stderr}");
    assert!(!out.join("unicycle_periodic/controllers/row03.scs").exists());
    let header = out.join("unicycle_periodic/controllers/row03.json");
    let loaded =
        tempo::output::controller_file::load_controller::<3, 2>(&header).expect("the controller");
    assert_eq!(loaded.grid.periods().flags(), [false, false, true]);
    // A start past the seam is the same state as its copy one period back.
    assert_eq!(
        loaded.grid.cell_of(&[0.6, 2.5, PI + 0.1]),
        loaded.grid.cell_of(&[0.6, 2.5, -PI + 0.1])
    );
}

#[test]
fn tempo_system_shows_the_periodic_state() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tempo"))
        .args(["system", "experiments/unicycle_periodic.toml"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("Periodic states")
            && stdout.contains("theta over [-3.141592653589793, 3.141592653589793]"),
        "{stdout}"
    );
}
