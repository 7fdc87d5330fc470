//! One benchmark per performance target (`cargo bench`), on the problems and code
//! paths `tempo bench` measures; `tempo bench` adds peak memory and the limits.

use divan::Bencher;
use tempo::bench::{
    build_row, pendulum_problem, pendulum_system, scaled_vehicle, solve_time, vehicle_closed_loop,
    vehicle_problem, vehicle_system,
};
use tempo::plan::RowMethod;
use tempo::run::row_setup::RowSetup;
use tempo::simulate::Starts;

fn main() {
    divan::main();
}

/// Target 1: growth-bound build of the reference problem.
#[divan::bench(sample_count = 5)]
fn reference_build(b: Bencher) {
    let (vehicle, problem) = (vehicle_system().unwrap(), vehicle_problem(false).unwrap());
    b.bench(|| build_row(&vehicle, &problem, 0).unwrap());
}

/// Target 1: the Dijkstra solve of the reference problem.
#[divan::bench(sample_count = 5)]
fn reference_solve(b: Bencher) {
    let (vehicle, problem) = (vehicle_system().unwrap(), vehicle_problem(false).unwrap());
    let (setup, abs) = build_row(&vehicle, &problem, 0).unwrap();
    b.bench(|| solve_time(&setup, &abs));
}

/// Target 2: three timesteps, 16 inputs.
#[divan::bench(sample_count = 5)]
fn temporal_build(b: Bencher) {
    let (vehicle, problem) = (vehicle_system().unwrap(), vehicle_problem(false).unwrap());
    b.bench(|| build_row(&vehicle, &problem, 1).unwrap());
}

/// Target 3: the sampled build at N = 100 (one sample: it takes tens of seconds).
#[divan::bench(sample_count = 1, sample_size = 1)]
fn sampled_build(b: Bencher) {
    let (vehicle, problem) = (vehicle_system().unwrap(), vehicle_problem(false).unwrap());
    let plan = &problem.rows[2];
    let RowMethod::Sampled { builder, .. } = &plan.method else {
        unreachable!("row 3 is sampled")
    };
    let setup = RowSetup::new(plan);
    b.bench(|| setup.sampled(&vehicle, builder, &|_| {}).unwrap());
}

/// Target 4: the pendulum at cell size 0.02, no symmetry to exploit.
#[divan::bench(sample_count = 3)]
fn pendulum_build(b: Bencher) {
    let (pendulum, problem) = (pendulum_system().unwrap(), pendulum_problem(false).unwrap());
    b.bench(|| build_row(&pendulum, &problem, 0).unwrap());
}

/// Target 5: closed-loop Monte Carlo on the reference controller, 1000 runs.
#[divan::bench(sample_count = 5)]
fn monte_carlo(b: Bencher) {
    let (vehicle, problem) = (vehicle_system().unwrap(), vehicle_problem(false).unwrap());
    let (setup, abs) = build_row(&vehicle, &problem, 0).unwrap();
    let solution = solve_time(&setup, &abs);
    let substep = problem.simulation.substep_for(problem.rows[0].max_substep);
    let closed_loop = vehicle_closed_loop(&vehicle, &problem, &setup, &abs, &solution, substep);
    b.bench(|| closed_loop.monte_carlo(Starts::Domain, 1000, 1));
}

/// Target 6: one point of the scaling curve, 10^5 cells.
#[divan::bench(sample_count = 3)]
fn scaling_100k(b: Bencher) {
    let (vehicle, problem) = (vehicle_system().unwrap(), scaled_vehicle(1e5).unwrap());
    b.bench(|| build_row(&vehicle, &problem, 0).unwrap());
}
