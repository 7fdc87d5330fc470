//! A one-point initial set: with no disturbance, every run from it is the same trajectory,
//! so its fate is known exactly and needs no probability. The trajectory is followed under
//! the controller with the integrator of the validation samples ([`super::pair_flow`]),
//! step by step, against the abstraction's predictions.

use super::pair_flow::{PairFlow, Scratch};
use crate::abstraction::sampled::SampleNoise;
use crate::abstraction::{Abstraction, ActionSet};
use crate::grid::Grid;
use crate::integrate::Schedule;
use crate::safe_set::SafeSet;
use crate::spec::AbstractSpec;
use crate::synthesis::Solution;
use crate::system::{ControlSystem, State};

/// Where the trajectory from the point left the predictions.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Departure {
    /// Counted from 0: the step from the point itself is step 0.
    pub step: u64,
    /// The pair `(cell, controller action)` whose prediction the step broke.
    pub cell: u32,
    pub action: u32,
    /// The cell the step ended in; `None` outside the state box.
    pub reached: Option<u32>,
    /// Under `avoid`: the step met an obstacle or left the box between sampling instants.
    pub between_samples: bool,
}

/// What the one trajectory from a point does.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PointOutcome {
    /// Where it left the predictions; `None`: it stayed inside them up to the target.
    pub departure: Option<Departure>,
    /// Steps within the predictions (up to the target, or before the departure).
    pub steps: u64,
}

impl PointOutcome {
    /// One line for tables: `leaves at step 2: (cell 17, action 3) -> cell 40` or
    /// `stays: target after 9 steps`.
    pub fn text(&self) -> String {
        match &self.departure {
            None => format!("stays: target after {} steps", self.steps),
            Some(d) => format!(
                "leaves at step {}: (cell {}, action {}) -> {}{}",
                d.step,
                d.cell,
                d.action,
                d.reached
                    .map_or("outside X".to_string(), |c| format!("cell {c}")),
                if d.between_samples {
                    ", between samples"
                } else {
                    ""
                }
            ),
        }
    }

    pub fn leaves(&self) -> bool {
        self.departure.is_some()
    }
}

/// Follows the trajectory from `x0` under `solution`'s controller on the abstraction
/// `abs`, until it reaches a target cell or leaves the predictions. Values strictly decrease
/// along the predictions, so it stops within as many steps as there are cells.
#[allow(clippy::too_many_arguments)]
pub fn follow_point<S, const N: usize, const M: usize>(
    system: &S,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
    schedule: &Schedule,
    abs: &Abstraction,
    spec: &AbstractSpec,
    solution: &Solution,
    x0: &State<N>,
    safe: Option<&SafeSet<N>>,
) -> PointOutcome
where
    S: ControlSystem<N, M>,
{
    let mut scratch = Scratch::default();
    let mut x = *x0;
    let Some(mut cell) = grid.cell_of(&x) else {
        unreachable!("the initial set lies in the state box (checked with the file)")
    };
    let mut steps = 0u64;
    while !spec.is_target(cell) {
        let Some(action) = solution.action(cell) else {
            // Within the predictions every cell has a finite value and so an action; a
            // start cell without one is no feasible start, which the caller excludes.
            unreachable!("a cell on the predicted closed loop has an action")
        };
        let flow = PairFlow::new(system, actions, schedule, action, safe);
        let (end, between_samples) = flow.end(&x, &SampleNoise::none(), &mut scratch);
        let reached = grid.cell_of(&end);
        let predicted = reached.is_some_and(|c| abs.successors(cell, action).contains(c));
        if !predicted || between_samples.is_some() {
            return PointOutcome {
                departure: Some(Departure {
                    step: steps,
                    cell: cell.0,
                    action: action.0,
                    reached: reached.map(|c| c.0),
                    between_samples: between_samples.is_some(),
                }),
                steps,
            };
        }
        x = end;
        cell = reached.expect("predicted");
        steps += 1;
    }
    PointOutcome {
        departure: None,
        steps,
    }
}
