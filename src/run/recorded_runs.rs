//! The closed-loop runs a row keeps whole for its figures: the first from I and the first
//! failed ones, each rerun with its trajectory recorded.

use crate::simulate::{ClosedLoop, MonteCarlo, RecordedRun, RunOrigin, Starts};
use crate::system::ControlSystem;

/// Runs rerun with their trajectories kept, for the figures: the first run from the initial
/// set, then up to [`FAILED_RUNS_DRAWN`] failed runs (from the initial set first, then from
/// the domain). Each is the Monte Carlo run of the same index, so it shows what was counted.
pub(super) fn recorded_runs<S, const N: usize, const M: usize>(
    closed_loop: &ClosedLoop<'_, S, N, M>,
    mc: Option<&MonteCarlo>,
    stress: Option<&MonteCarlo>,
    (initial_runs, stress_runs): (u64, u64),
    seed: u64,
) -> Vec<RecordedRun>
where
    S: ControlSystem<N, M>,
{
    let mut runs = Vec::new();
    let mut record = |origin, starts, k| {
        let batch = if starts == Starts::Initial {
            initial_runs
        } else {
            stress_runs
        };
        if let Some(run) = closed_loop.recorded_run(starts, batch, k, seed) {
            runs.push(RecordedRun::new(origin, k, run));
        }
    };
    let mut failed = 0;
    if let Some(m) = mc {
        record(RunOrigin::Initial, Starts::Initial, 0);
        // Runs from a point initial set are all the same run: one is enough.
        for &k in m.failing_runs.iter().filter(|&&k| k != 0) {
            if failed == FAILED_RUNS_DRAWN || closed_loop.spec.initial.is_point() {
                break;
            }
            record(RunOrigin::FailedFromInitial, Starts::Initial, k);
            failed += 1;
        }
    }
    if let Some(m) = stress {
        for &k in m.failing_runs.iter().take(FAILED_RUNS_DRAWN - failed) {
            record(RunOrigin::FailedFromDomain, Starts::Domain, k);
        }
    }
    runs
}

/// How many failed runs a row records for its figures.
const FAILED_RUNS_DRAWN: usize = 3;
