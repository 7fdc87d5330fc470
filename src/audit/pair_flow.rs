//! The concrete flow of one (input, timestep) pair as the validation and the certificate
//! integrate a sample: the exact flow where the system has one (prepared once per pair),
//! RK4 otherwise; under `avoid` every substep is checked against the safe set.

use crate::abstraction::sampled::{SampleNoise, first_unsafe};
use crate::abstraction::{ActionId, ActionSet};
use crate::integrate::Schedule;
use crate::safe_set::SafeSet;
use crate::system::{ControlSystem, State};

pub(crate) struct PairFlow<'a, S: ControlSystem<N, M>, const N: usize, const M: usize> {
    system: &'a S,
    schedule: &'a Schedule,
    terms: S::InputTerms,
    pass: Option<S::ExactPass>,
    timestep: usize,
    safe: Option<&'a SafeSet<N>>,
}

impl<'a, S: ControlSystem<N, M>, const N: usize, const M: usize> PairFlow<'a, S, N, M> {
    pub(crate) fn new(
        system: &'a S,
        actions: &ActionSet<M>,
        schedule: &'a Schedule,
        action: ActionId,
        safe: Option<&'a SafeSet<N>>,
    ) -> Self {
        let (input, timestep) = actions.split(action);
        let terms = system.input_terms(&actions.inputs()[input]);
        // At every substep under `avoid`, at the pair's timestep otherwise.
        let pass = match safe {
            Some(_) => schedule.exact_pass(system, &terms, true),
            None => schedule.exact_pass_to(system, &terms, timestep),
        };
        Self {
            system,
            schedule,
            terms,
            pass,
            timestep,
            safe,
        }
    }

    /// Where `x0` is at the pair's timestep under the sample's disturbance (held over the
    /// step), and under `avoid` the first state between the sampling instants that met an
    /// obstacle or left the state box.
    pub(crate) fn end(
        &self,
        x0: &State<N>,
        noise: &SampleNoise<N>,
        scratch: &mut Scratch<N>,
    ) -> (State<N>, Option<Vec<f64>>) {
        if let Some(disturbed) = noise.disturbed(self.system) {
            return self.end_of(&disturbed, &self.terms, None, x0, scratch);
        }
        self.end_of(self.system, &self.terms, self.pass.as_ref(), x0, scratch)
    }

    fn end_of<T: ControlSystem<N, M>>(
        &self,
        system: &T,
        terms: &T::InputTerms,
        pass: Option<&T::ExactPass>,
        x0: &State<N>,
        scratch: &mut Scratch<N>,
    ) -> (State<N>, Option<Vec<f64>>) {
        let t = self.timestep;
        match self.safe {
            None => (self.schedule.flow_to_true(system, terms, pass, x0, t), None),
            Some(safe) => {
                if scratch.snapshots.len() != self.schedule.len() {
                    scratch.snapshots = vec![[0.0; N]; self.schedule.len()];
                }
                self.schedule.flow_dense_true(
                    system,
                    terms,
                    pass,
                    x0,
                    &mut scratch.states,
                    &mut scratch.snapshots,
                );
                let substeps = self.schedule.substeps_to_timestep()[t];
                let failed = first_unsafe(safe, &scratch.states[..=substeps]);
                (
                    scratch.snapshots[t],
                    failed.map(|f| scratch.states[f.substep].to_vec()),
                )
            }
        }
    }
}

/// Buffers of a dense pass, reused across samples.
#[derive(Default)]
pub(crate) struct Scratch<const N: usize> {
    states: Vec<State<N>>,
    snapshots: Vec<State<N>>,
}
