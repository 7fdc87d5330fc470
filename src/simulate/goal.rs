//! What a closed-loop run must do, by the specification's kind, and how each sampling
//! instant is judged against it: the target, the safe set and its horizon, or the formula's
//! automaton on the true states with the controller's memory beside it.

use super::{ClosedLoop, Outcome, Run};
use crate::ltl::LtlSpec;
use crate::objective::SpecKind;
use crate::synthesis::product::MemoryController;
use crate::system::{ControlSystem, State};

/// What a run must do to succeed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Goal {
    /// Reach the target within the bound (reach-avoid).
    Reach,
    /// Stay in the safe set at every sampling instant for `horizon` of them.
    Stay { horizon: u32 },
    /// Reach the set the controller holds (its cells of value 0) within the bound, then stay
    /// in the target for `horizon` sampling instants.
    ReachAndStay { horizon: u32 },
    /// Satisfy the formula, as its automaton reads the true states at sampling instants,
    /// within the bound (temporal logic; the closed loop carries the controller's memory).
    Satisfy,
}

impl Goal {
    pub fn of(kind: SpecKind, horizon: u32) -> Self {
        match kind {
            SpecKind::ReachAvoid => Goal::Reach,
            SpecKind::Safety => Goal::Stay { horizon },
            SpecKind::ReachAndStay => Goal::ReachAndStay { horizon },
            SpecKind::Ltl => Goal::Satisfy,
        }
    }

    /// The horizon of a goal that holds a set.
    pub fn horizon(self) -> Option<u32> {
        match self {
            Goal::Reach | Goal::Satisfy => None,
            Goal::Stay { horizon } | Goal::ReachAndStay { horizon } => Some(horizon),
        }
    }
}

/// A temporal-logic closed loop's controller with memory and its formula.
pub struct LtlMemory<'a, const N: usize> {
    pub spec: &'a LtlSpec<N>,
    pub controller: &'a MemoryController,
    /// The automaton states from which the formula can no longer hold.
    dead: Vec<bool>,
}

impl<'a, const N: usize> LtlMemory<'a, N> {
    pub fn new(spec: &'a LtlSpec<N>, controller: &'a MemoryController) -> Self {
        Self {
            spec,
            controller,
            dead: spec.dfa.dead(),
        }
    }
}

/// What a run carries from one sampling instant to the next besides its state.
#[derive(Default)]
pub(super) struct RunMemory {
    /// Reach-and-stay: the step at which the run arrived in the held set.
    pub(super) arrived: Option<u32>,
    /// Temporal logic: the automaton state of the true word read so far.
    pub(super) truth: usize,
    /// Temporal logic: the controller's set of automaton states (by index), once it has
    /// read a cell.
    pub(super) knowledge: Option<usize>,
}

impl<S, const N: usize, const M: usize> ClosedLoop<'_, S, N, M>
where
    S: ControlSystem<N, M>,
{
    /// How the run ends at this sampling instant by its goal, if it does: in the target
    /// (reach-avoid), out of the safe set or through the horizon (safety), arrived over its
    /// bound, out of the target after arriving, or through the horizon there
    /// (reach-and-stay), or the formula decided (temporal logic). `memory` is updated here:
    /// the step a reach-and-stay run arrived in the held set, and a temporal-logic run's
    /// automaton state and the controller's set after reading this instant.
    pub(super) fn goal_reached(
        &self,
        x: &State<N>,
        measured: &State<N>,
        run: &Run,
        memory: &mut RunMemory,
    ) -> Option<Outcome> {
        // Relative slack for the summation's rounding only.
        let within_bound = run.cost <= run.bound * (1.0 + 1e-12) + 1e-12;
        match self.options.goal {
            Goal::Reach => self.spec.in_target(x).then_some(if within_bound {
                Outcome::Reached
            } else {
                Outcome::OverBound
            }),
            Goal::Stay { horizon } => {
                if !self.spec.in_safe(x) {
                    Some(Outcome::LeftSet)
                } else {
                    (run.steps >= horizon).then_some(Outcome::Held)
                }
            }
            Goal::ReachAndStay { horizon } => {
                let held = self
                    .grid
                    .cell_of(measured)
                    .is_some_and(|c| self.value[c.index()] == 0.0);
                if memory.arrived.is_none() && held {
                    memory.arrived = Some(run.steps);
                }
                match memory.arrived {
                    None => None,
                    Some(at) if at == run.steps && !within_bound => Some(Outcome::OverBound),
                    Some(_) if !self.spec.in_target(x) => Some(Outcome::LeftSet),
                    Some(at) => (run.steps - at >= horizon).then_some(Outcome::Held),
                }
            }
            Goal::Satisfy => {
                let m = self
                    .memory
                    .as_ref()
                    .expect("a temporal-logic closed loop carries its memory");
                memory.truth = m.spec.dfa.step(memory.truth, m.spec.letter_at(x));
                if let Some(cell) = self.grid.cell_of(measured) {
                    let known = m.controller.read(memory.knowledge, cell);
                    memory.knowledge = Some(known);
                    // The cell's letters rule out what the true state read: the labelled
                    // abstraction did not predict this instant.
                    if !m.controller.knows(known, memory.truth) {
                        return Some(Outcome::Unpredicted);
                    }
                }
                if m.spec.dfa.accepting[memory.truth] {
                    Some(if within_bound {
                        Outcome::Reached
                    } else {
                        Outcome::OverBound
                    })
                } else if m.dead[memory.truth] {
                    Some(if self.spec.in_obstacle(x) {
                        Outcome::Obstacle
                    } else {
                        Outcome::Violated
                    })
                } else {
                    None
                }
            }
        }
    }
}
