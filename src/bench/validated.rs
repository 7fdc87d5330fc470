//! The validated growth-bound build against the RK4 build of the same row, on the reference
//! problem and on SCOTS's aircraft row: what rigor costs.

use super::problems::{vehicle_problem, vehicle_system};
use super::{BenchError, Measurement, best_of};
use crate::abstraction::Abstraction;
use crate::integrate::IntegrationMethod;
use crate::plan::{Experiment, Problem, RowPlan, ode_system};
use crate::run::row_setup::RowSetup;
use crate::system::{ControlSystem, Ode};
use std::path::Path;

/// The limit on validated / RK4 build seconds under which `validated` could be the default.
const LIMIT: f64 = 2.0;

/// One build of `plan` under `method`, as a run builds it: seconds, the abstraction and
/// the unproved pairs.
fn build_under<S, const N: usize, const M: usize>(
    system: &S,
    plan: &RowPlan<N, M>,
    method: IntegrationMethod,
) -> Result<(Abstraction, Option<u64>), BenchError>
where
    S: ControlSystem<N, M>,
{
    let mut plan = plan.clone();
    plan.integration = method;
    let setup = RowSetup::new(&plan);
    let built = setup
        .growth_bound(system, &plan, &|_| {})
        .map_err(|e| BenchError::Build("validated", e.to_string()))?;
    Ok((built.abstraction, built.unproved_pairs))
}

/// The ratio of the two builds, best of `repeats` each, in one process.
fn ratio<S, const N: usize, const M: usize>(
    name: &str,
    system: &S,
    plan: &RowPlan<N, M>,
    repeats: usize,
) -> Result<Measurement, BenchError>
where
    S: ControlSystem<N, M>,
{
    let (rk4_s, rk4) = best_of(repeats, || {
        build_under(system, plan, IntegrationMethod::Rk4)
    });
    // Only the counts are kept: two abstractions of the aircraft's full grid at once would
    // double the peak memory.
    let rk4_transitions = rk4?.0.num_transitions();
    let (validated_s, validated) = best_of(repeats, || {
        build_under(system, plan, IntegrationMethod::Validated)
    });
    let (validated, unproved) = validated?;
    let best = if repeats == 1 {
        "once each".to_string()
    } else {
        format!("best of {repeats} each")
    };
    Ok(Measurement::at_most(
        &format!("{name}: validated build / RK4 build"),
        validated_s / rk4_s,
        LIMIT,
        "x",
        format!(
            "{best}: validated {validated_s:.2} s, RK4 {rk4_s:.2} s; {} transitions \
             validated, {rk4_transitions} RK4; {} pairs unproved",
            validated.num_transitions(),
            unproved.unwrap_or(0)
        ),
    ))
}

pub(super) fn validated_target() -> Result<Vec<Measurement>, BenchError> {
    let (vehicle, problem) = (vehicle_system()?, vehicle_problem(false)?);
    let reference = ratio("reference", &vehicle, &problem.rows[0], 3)?;
    let exp = Experiment::parse(
        Path::new("experiments/aircraft.toml"),
        include_str!("../../experiments/aircraft.toml"),
    )?;
    let aircraft = Problem::<3, 2>::new(&exp, false)?;
    let ode: Ode<3, 2> = ode_system(&exp.config.system).ok_or(BenchError::Build(
        "aircraft",
        "not a system of 3 states and 2 inputs".into(),
    ))?;
    let scots = ratio("aircraft (SCOTS's full grid)", &ode, &aircraft.rows[0], 1)?;
    Ok(vec![reference, scots])
}
