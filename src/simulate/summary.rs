//! What a batch of closed-loop runs adds up to, and the runs kept for the figures.

use super::{Outcome, Run, Step};
use crate::audit::Witness;
use crate::stats::clopper_pearson;

/// Counts and costs of a batch of runs.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct MonteCarlo {
    pub runs: u64,
    pub reached: u64,
    /// 95% Clopper-Pearson interval of the success share.
    pub success_interval: (f64, f64),
    pub obstacle: u64,
    pub left_domain: u64,
    pub undefined: u64,
    pub unpredicted: u64,
    pub over_bound: u64,
    pub step_limit: u64,
    /// Under `avoid`: runs that met an obstacle or left the state box between sampling
    /// instants (a failure).
    #[serde(default)]
    pub between_samples: u64,
    /// Runs that entered an obstacle between sampling instants: under `ignore` counted apart
    /// (the specification constrains sampling instants only), under `avoid` included in
    /// `between_samples`.
    pub intersample: u64,
    /// Safety and reach-and-stay: runs that left the set they had to stay in.
    #[serde(default)]
    pub left_set: u64,
    /// Temporal logic: runs whose word made the formula false (other than by an obstacle).
    #[serde(default)]
    pub violated: u64,
    /// Over the runs that reached the target (within the bound or not) or held their set.
    pub mean_cost: f64,
    pub max_cost: f64,
    /// Largest realized cost / `v1(x0)` over the runs that reached the target.
    pub max_ratio: f64,
    /// The first unpredicted transitions found, in run order.
    pub unpredicted_witnesses: Vec<Witness>,
    /// Controller steps taken with each timestep, summed over the runs.
    #[serde(default)]
    pub steps_per_timestep: Vec<u64>,
    /// Indices of the first failed runs (any class), in run order, so they can be rerun
    /// and drawn.
    #[serde(default)]
    pub failing_runs: Vec<u64>,
}

/// How many failed runs [`MonteCarlo::failing_runs`] keeps.
pub const FAILING_RUNS_KEPT: usize = 10;

impl MonteCarlo {
    pub fn success(&self) -> f64 {
        if self.runs == 0 {
            0.0
        } else {
            self.reached as f64 / self.runs as f64
        }
    }

    /// Runs that failed in any class (inter-sample crossings apart).
    pub fn failures(&self) -> u64 {
        self.runs - self.reached
    }

    /// Runs per failure class, then the inter-sample crossings, in the order every table
    /// lists them: obstacle, left the box, undefined, unpredicted, over the bound, step
    /// limit, between samples (a failure under `avoid`), inter-sample.
    pub fn class_counts(&self) -> [u64; 8] {
        [
            self.obstacle,
            self.left_domain,
            self.undefined,
            self.unpredicted,
            self.over_bound,
            self.step_limit,
            self.between_samples,
            self.intersample,
        ]
    }
}

impl Outcome {
    /// Whether the run did what its goal asks.
    pub fn is_success(self) -> bool {
        matches!(self, Outcome::Reached | Outcome::Held)
    }
}

/// Folds runs in index order (deterministic floating-point sums).
pub fn summarize(results: &[Run]) -> MonteCarlo {
    let mut mc = MonteCarlo {
        runs: results.len() as u64,
        ..MonteCarlo::default()
    };
    let mut cost_sum = 0.0;
    let mut finished = 0u64;
    for (k, r) in results.iter().enumerate() {
        if mc.steps_per_timestep.len() < r.steps_per_timestep.len() {
            mc.steps_per_timestep.resize(r.steps_per_timestep.len(), 0);
        }
        for (total, n) in mc.steps_per_timestep.iter_mut().zip(&r.steps_per_timestep) {
            *total += n;
        }
        if !r.outcome.is_success() && mc.failing_runs.len() < FAILING_RUNS_KEPT {
            mc.failing_runs.push(k as u64);
        }
        match r.outcome {
            Outcome::Reached | Outcome::Held => mc.reached += 1,
            Outcome::LeftSet => mc.left_set += 1,
            Outcome::Violated => mc.violated += 1,
            Outcome::Obstacle => mc.obstacle += 1,
            Outcome::LeftDomain => mc.left_domain += 1,
            Outcome::Undefined => mc.undefined += 1,
            Outcome::Unpredicted => mc.unpredicted += 1,
            Outcome::OverBound => mc.over_bound += 1,
            Outcome::StepLimit => mc.step_limit += 1,
            Outcome::BetweenSamples => mc.between_samples += 1,
        }
        mc.intersample += u64::from(r.intersample);
        if matches!(
            r.outcome,
            Outcome::Reached | Outcome::OverBound | Outcome::Held
        ) {
            finished += 1;
            cost_sum += r.cost;
            mc.max_cost = mc.max_cost.max(r.cost);
            if r.bound > 0.0 {
                mc.max_ratio = mc.max_ratio.max(r.cost / r.bound);
            }
        }
        if let Some(w) = &r.unpredicted
            && mc.unpredicted_witnesses.len() < 1000
        {
            mc.unpredicted_witnesses.push(w.clone());
        }
    }
    mc.mean_cost = if finished == 0 {
        0.0
    } else {
        cost_sum / finished as f64
    };
    mc.success_interval = clopper_pearson(mc.reached, mc.runs, 0.95);
    mc
}

/// Why a run was recorded for the figures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunOrigin {
    /// The first Monte Carlo run from the initial set.
    Initial,
    /// A failed Monte Carlo run from the initial set.
    FailedFromInitial,
    /// A failed stress run from the controller's domain.
    FailedFromDomain,
}

/// A recorded run as the results keep it (for the figures).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RecordedRun {
    pub origin: RunOrigin,
    /// Index of the run in its Monte Carlo batch.
    pub index: u64,
    pub outcome: Outcome,
    /// `v1(x0)`; `None` where the controller is undefined (JSON has no infinity).
    pub bound: Option<f64>,
    pub cost: f64,
    pub intersample: bool,
    pub trajectory: Vec<Step>,
}

impl RecordedRun {
    pub fn new(origin: RunOrigin, index: u64, run: Run) -> Self {
        Self {
            origin,
            index,
            outcome: run.outcome,
            bound: run.bound.is_finite().then_some(run.bound),
            cost: run.cost,
            intersample: run.intersample,
            trajectory: run.trajectory,
        }
    }
}
