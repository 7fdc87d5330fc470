//! The benchmark problems and the row parts each target times, through the run layer's own
//! functions, so a target measures what a run does.

use super::{BenchError, PENDULUM_FILE, VEHICLE_FILE};
use crate::abstraction::Abstraction;
use crate::cost::Time;
use crate::plan::{Experiment, Problem, ode_system};
use crate::run::row_setup::RowSetup;
use crate::simulate::ClosedLoop;
use crate::spec::BetweenSamples;
use crate::synthesis::Solution;
use crate::system::{ControlSystem, Ode};
use std::path::Path;

/// The vehicle reference problem (compiled in, so `tempo bench` runs anywhere).
pub fn vehicle_problem(quick: bool) -> Result<Problem<3, 2>, BenchError> {
    Ok(Problem::new(&vehicle_file()?, quick)?)
}

/// The pendulum at cell size 0.02 (target 4).
pub fn pendulum_problem(quick: bool) -> Result<Problem<2, 1>, BenchError> {
    Ok(Problem::new(&pendulum_file()?, quick)?)
}

/// The vehicle of the reference problem, as its file writes it.
pub fn vehicle_system() -> Result<Ode<3, 2>, BenchError> {
    system_of(&vehicle_file()?)
}

/// The pendulum of `bench_pendulum.toml`, as its file writes it.
pub fn pendulum_system() -> Result<Ode<2, 1>, BenchError> {
    system_of(&pendulum_file()?)
}

pub(super) fn vehicle_file() -> Result<Experiment, BenchError> {
    Ok(Experiment::parse(
        Path::new(VEHICLE_FILE),
        include_str!("../../experiments/bench_vehicle.toml"),
    )?)
}

pub(super) fn pendulum_file() -> Result<Experiment, BenchError> {
    Ok(Experiment::parse(
        Path::new(PENDULUM_FILE),
        include_str!("../../experiments/bench_pendulum.toml"),
    )?)
}

fn system_of<const N: usize, const M: usize>(exp: &Experiment) -> Result<Ode<N, M>, BenchError> {
    ode_system(&exp.config.system).ok_or(BenchError::Build(
        "reference",
        format!(
            "{} does not have {N} states and {M} inputs",
            exp.file.display()
        ),
    ))
}

/// The growth-bound abstraction of a row, as a run builds it.
pub fn build_row<S, const N: usize, const M: usize>(
    system: &S,
    problem: &Problem<N, M>,
    row: usize,
) -> Result<(RowSetup<N, M>, Abstraction), BenchError>
where
    S: ControlSystem<N, M>,
{
    build_row_under(system, problem, row, problem.rows[row].between_samples)
}

/// The growth-bound abstraction of a row under a given between-samples specification, as a
/// run builds it.
pub fn build_row_under<S, const N: usize, const M: usize>(
    system: &S,
    problem: &Problem<N, M>,
    row: usize,
    between: BetweenSamples,
) -> Result<(RowSetup<N, M>, Abstraction), BenchError>
where
    S: ControlSystem<N, M>,
{
    let plan = &problem.rows[row];
    let setup = RowSetup::under(plan, between);
    let abs = setup
        .growth_bound(system, plan, &|_| {})
        .map_err(|e| BenchError::Build("growth-bound", e.to_string()))?
        .abstraction;
    Ok((setup, abs))
}

/// The time-optimal reach-avoid solution on a row's abstraction, as a run solves it (the
/// benchmark files' cost is time).
pub fn solve_time<const N: usize, const M: usize>(
    setup: &RowSetup<N, M>,
    abs: &Abstraction,
) -> Solution {
    setup.solve(abs, &Time, &|_| {})
}

/// The controller of the reference row on the concrete vehicle, transitions checked
/// against `abs`, as a run simulates it, but with fine states `substep` apart.
pub fn vehicle_closed_loop<'a>(
    vehicle: &'a Ode<3, 2>,
    problem: &'a Problem<3, 2>,
    setup: &'a RowSetup<3, 2>,
    abs: &'a Abstraction,
    solution: &'a Solution,
    substep: f64,
) -> ClosedLoop<'a, Ode<3, 2>, 3, 2> {
    let mut closed_loop = setup.closed_loop(
        vehicle,
        &problem.rows[0],
        &problem.simulation,
        &Time,
        solution,
        None,
        Some(abs),
    );
    closed_loop.options.substep = substep;
    closed_loop
}

/// Cell sizes of the vehicle grid at about 10^4 ... 10^6 cells.
pub const SCALING_CELLS: [f64; 5] = [1e4, 3e4, 1e5, 3e5, 1e6];

/// The vehicle reference problem at about `cells` cells.
pub fn scaled_vehicle(cells: f64) -> Result<Problem<3, 2>, BenchError> {
    let mut problem = vehicle_problem(false)?;
    let volume: f64 = (0..3).map(|d| problem.domain.width(d)).product();
    let size = (volume / cells).cbrt();
    problem.rows.truncate(1);
    problem.rows[0].cell_size = [size; 3];
    Ok(problem)
}
