//! Which rows of an experiment can share one build pass. Two growth-bound rows that differ
//! only in what the specification says between samples (`ignore` and `avoid`) need the
//! same successor blocks; `avoid` drops the pairs whose reach tube is unsafe. One pass gives
//! both abstractions, each the same bit for bit as its own build.

use super::problem::{RowMethod, RowPlan};
use crate::integrate::IntegrationMethod;
use crate::spec::BetweenSamples;

/// Two rows that one build pass serves: `ignore` and `avoid`, 0-based rows of the plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SharedBuild {
    pub ignore: usize,
    pub avoid: usize,
}

impl SharedBuild {
    /// The row of the pair that is not `row`, if `row` is one of them.
    pub fn twin_of(&self, row: usize) -> Option<usize> {
        match row {
            r if r == self.ignore => Some(self.avoid),
            r if r == self.avoid => Some(self.ignore),
            _ => None,
        }
    }

    /// The pair's first row in run order: the one whose turn runs the pass.
    pub fn first(&self) -> usize {
        self.ignore.min(self.avoid)
    }
}

/// Everything the growth-bound build of a row reads besides the between-samples
/// specification, exactly (`Debug` of an `f64` round-trips, and tells -0.0 from 0.0).
fn build_key<const N: usize, const M: usize>(plan: &RowPlan<N, M>) -> Option<String> {
    match plan.method {
        // The validated builder has no pass for both: each of its rows is built alone.
        RowMethod::GrowthBound if plan.integration == IntegrationMethod::Validated => None,
        RowMethod::GrowthBound => Some(format!(
            "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
            plan.timesteps,
            plan.input_values,
            plan.max_substep,
            plan.integration,
            plan.growth_bound,
            plan.domain,
            plan.cell_size,
            plan.spec,
            plan.measurement_error,
        )),
        // A sampled row's audit and draws are its own.
        RowMethod::Sampled { .. } => None,
    }
}

/// The pairs of rows that can share a pass: for each build key, its `ignore` rows and its
/// `avoid` rows paired in run order (a row is in at most one pair).
pub fn shared_builds<const N: usize, const M: usize>(rows: &[RowPlan<N, M>]) -> Vec<SharedBuild> {
    let keys: Vec<Option<String>> = rows.iter().map(build_key).collect();
    let mut taken = vec![false; rows.len()];
    let mut pairs = Vec::new();
    for (i, key) in keys.iter().enumerate() {
        let Some(key) = key else { continue };
        if taken[i] {
            continue;
        }
        let twin = (i + 1..rows.len()).find(|&j| {
            !taken[j]
                && keys[j].as_ref() == Some(key)
                && rows[j].between_samples != rows[i].between_samples
        });
        if let Some(j) = twin {
            taken[i] = true;
            taken[j] = true;
            let (ignore, avoid) = match rows[i].between_samples {
                BetweenSamples::Ignore => (i, j),
                BetweenSamples::Avoid => (j, i),
            };
            pairs.push(SharedBuild { ignore, avoid });
        }
    }
    pairs
}
