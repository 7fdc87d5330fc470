//! Fixed-step Runge-Kutta 4 with snapshots at several times, and the growth-bound radius
//! `exp(L t) r0`.

use crate::system::{ControlSystem, State};

/// How a growth-bound build integrates a cell's centre and bounds its radius.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IntegrationMethod {
    /// RK4 for the centre, the radius `exp(L tau) r0` in floating point, `L` over X: what
    /// SCOTS and Dionysos compute. Fast; its truncation error and roundings are not bounded.
    #[default]
    Rk4,
    /// Every link enclosed: the centre by a Taylor expansion with its remainder over an
    /// a-priori enclosure, `L` over the trajectories' enclosure, the radius and the box
    /// ends rounded outward (see `abstraction::validated_growth_bound`).
    Validated,
}

impl IntegrationMethod {
    pub fn name(self) -> &'static str {
        match self {
            IntegrationMethod::Rk4 => "rk4",
            IntegrationMethod::Validated => "validated",
        }
    }
}

/// Why a set of timesteps or a step bound was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ScheduleError {
    #[error("no timesteps given")]
    NoTimesteps,
    #[error("timestep {0} must be positive and finite")]
    BadTimestep(f64),
    #[error("timestep {0} is listed twice")]
    DuplicateTimestep(f64),
    #[error("maximal substep {0} must be positive and finite")]
    BadSubstep(f64),
}

/// One pass of RK4 from time 0 to the longest timestep that stops exactly at every timestep.
///
/// The timesteps need not be multiples of each other: the interval between two consecutive
/// sorted timesteps is cut into the fewest equal substeps no longer than `max_substep`.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    /// `(substep length, number of substeps)` per segment, in increasing time.
    segments: Vec<(f64, u32)>,
    /// For segment `k`, the index in the caller's timestep list of the time it ends at.
    snapshot_of_segment: Vec<usize>,
    /// For each timestep (caller's order), the substeps of the pass up to it.
    substeps_to: Vec<usize>,
    /// The timesteps in increasing order: where each segment ends.
    ends: Vec<f64>,
}

impl Schedule {
    pub fn new(timesteps: &[f64], max_substep: f64) -> Result<Self, ScheduleError> {
        if timesteps.is_empty() {
            return Err(ScheduleError::NoTimesteps);
        }
        if !(max_substep.is_finite() && max_substep > 0.0) {
            return Err(ScheduleError::BadSubstep(max_substep));
        }
        if let Some(&bad) = timesteps.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
            return Err(ScheduleError::BadTimestep(bad));
        }
        let mut order: Vec<usize> = (0..timesteps.len()).collect();
        order.sort_by(|&a, &b| timesteps[a].total_cmp(&timesteps[b]));
        let mut segments = Vec::with_capacity(order.len());
        let mut now = 0.0;
        for &k in &order {
            let length = timesteps[k] - now;
            if length <= 0.0 {
                return Err(ScheduleError::DuplicateTimestep(timesteps[k]));
            }
            let steps = (length / max_substep * (1.0 - 1e-12)).ceil().max(1.0) as u32;
            segments.push((length / f64::from(steps), steps));
            now = timesteps[k];
        }
        let mut substeps_to = vec![0; order.len()];
        let mut taken = 0;
        for (&(_, steps), &timestep) in segments.iter().zip(&order) {
            taken += steps as usize;
            substeps_to[timestep] = taken;
        }
        let ends = order.iter().map(|&k| timesteps[k]).collect();
        Ok(Self {
            segments,
            snapshot_of_segment: order,
            substeps_to,
            ends,
        })
    }

    /// Number of timesteps (snapshots of one pass).
    pub fn len(&self) -> usize {
        self.segments.len()
    }

    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }

    /// Per segment in time order: its substep length, its number of substeps, the time it
    /// ends at (a timestep, exactly) and that timestep's index in the caller's list.
    pub fn segments(&self) -> impl Iterator<Item = (f64, u32, f64, usize)> + '_ {
        self.segments
            .iter()
            .zip(&self.ends)
            .zip(&self.snapshot_of_segment)
            .map(|((&(h, steps), &end), &timestep)| (h, steps, end, timestep))
    }

    /// Total number of RK4 steps of one pass.
    pub fn steps(&self) -> u64 {
        self.segments.iter().map(|s| u64::from(s.1)).sum()
    }

    /// The length of every substep of one pass, in time order.
    pub fn substeps(&self) -> impl Iterator<Item = f64> + '_ {
        self.segments
            .iter()
            .flat_map(|&(h, steps)| std::iter::repeat_n(h, steps as usize))
    }

    /// The time of every substep's end, in time order: the first segment's `i h` are
    /// products, not running sums, so each timestep is reached exactly.
    pub fn substep_times(&self) -> Vec<f64> {
        let mut times = Vec::with_capacity(self.steps() as usize);
        let mut start = 0.0;
        for &(h, steps) in &self.segments {
            for i in 1..=steps {
                times.push(if i == steps {
                    start + h * f64::from(steps)
                } else {
                    start + h * f64::from(i)
                });
            }
            start += h * f64::from(steps);
        }
        times
    }

    /// For each timestep (caller's order), the number of substeps of the pass that end at or
    /// before it.
    pub fn substeps_to_timestep(&self) -> &[usize] {
        &self.substeps_to
    }

    /// The state after every substep of one pass from `x0`, `x0` first (`steps() + 1`
    /// states), written to `states`; also the state at every timestep to `snapshots`, bit for
    /// bit as [`Schedule::flow`] computes it.
    pub fn flow_dense<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        terms: &S::InputTerms,
        x0: &State<N>,
        states: &mut Vec<State<N>>,
        snapshots: &mut [State<N>],
    ) where
        S: ControlSystem<N, M>,
    {
        states.clear();
        states.push(*x0);
        let mut x = *x0;
        for (segment, &(h, steps)) in self.segments.iter().enumerate() {
            for _ in 0..steps {
                x = rk4_step(system, terms, &x, h);
                states.push(x);
            }
            snapshots[self.snapshot_of_segment[segment]] = x;
        }
    }

    /// The time of every substep's end as the exact flow evaluates it: `start + i h` within
    /// a segment, and the timestep itself at the segment's end.
    fn exact_times(&self) -> impl Iterator<Item = f64> + '_ {
        self.segments.iter().zip(&self.ends).enumerate().flat_map(
            move |(k, (&(h, steps), &end))| {
                let start = if k == 0 { 0.0 } else { self.ends[k - 1] };
                (1..=steps).map(move |i| {
                    if i == steps {
                        end
                    } else {
                        start + h * f64::from(i)
                    }
                })
            },
        )
    }

    /// The exact flow of one input at this schedule's times, prepared once for all its start
    /// states: at the timesteps (`dense` false) or at every substep (`dense` true, for the
    /// checks between sampling instants). `None` where the system's flow has no closed form.
    pub fn exact_pass<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        terms: &S::InputTerms,
        dense: bool,
    ) -> Option<S::ExactPass>
    where
        S: ControlSystem<N, M>,
    {
        let times: Vec<f64> = if dense {
            self.exact_times().collect()
        } else {
            // The caller's order: the pass writes snapshot `k` to `out[k]`.
            (0..self.len()).map(|k| self.time_of(k)).collect()
        };
        system.exact_pass(terms, &times)
    }

    /// [`Schedule::flow`] of the true system: by `pass` (from [`Schedule::exact_pass`] with
    /// `dense` false) where the system has an exact flow, each state from `x0` at its own
    /// time; RK4 otherwise.
    pub fn flow_true<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        terms: &S::InputTerms,
        pass: Option<&S::ExactPass>,
        x0: &State<N>,
        out: &mut [State<N>],
    ) where
        S: ControlSystem<N, M>,
    {
        match pass {
            Some(pass) => system.exact_states(pass, x0, out),
            None => self.flow(system, terms, x0, out),
        }
    }

    /// [`Schedule::flow_dense`] of the true system, by a dense `pass` where there is one.
    pub fn flow_dense_true<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        terms: &S::InputTerms,
        pass: Option<&S::ExactPass>,
        x0: &State<N>,
        states: &mut Vec<State<N>>,
        snapshots: &mut [State<N>],
    ) where
        S: ControlSystem<N, M>,
    {
        let Some(pass) = pass else {
            return self.flow_dense(system, terms, x0, states, snapshots);
        };
        states.clear();
        states.resize(self.steps() as usize + 1, *x0);
        system.exact_states(pass, x0, &mut states[1..]);
        for (k, &at) in self.substeps_to.iter().enumerate() {
            snapshots[k] = states[at];
        }
    }

    /// The exact flow of one input at one timestep (index in the caller's list), prepared
    /// once for all its start states; `None` where the flow has no closed form.
    pub fn exact_pass_to<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        terms: &S::InputTerms,
        timestep: usize,
    ) -> Option<S::ExactPass>
    where
        S: ControlSystem<N, M>,
    {
        system.exact_pass(terms, &[self.time_of(timestep)])
    }

    /// [`Schedule::flow_to`] of the true system: by `pass` (from
    /// [`Schedule::exact_pass_to`] for this timestep) where there is an exact flow, bit for
    /// bit the snapshot [`Schedule::flow_true`] gives; RK4 otherwise.
    pub fn flow_to_true<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        terms: &S::InputTerms,
        pass: Option<&S::ExactPass>,
        x0: &State<N>,
        timestep: usize,
    ) -> State<N>
    where
        S: ControlSystem<N, M>,
    {
        match pass {
            Some(pass) => {
                let mut end = [*x0];
                system.exact_states(pass, x0, &mut end);
                end[0]
            }
            None => self.flow_to(system, terms, x0, timestep),
        }
    }

    /// The time of a timestep (index in the caller's list), as the segment ends store it.
    fn time_of(&self, timestep: usize) -> f64 {
        let segment = self
            .snapshot_of_segment
            .iter()
            .position(|&k| k == timestep)
            .unwrap_or_else(|| unreachable!("timestep {timestep} is not in the schedule"));
        self.ends[segment]
    }

    /// Integrates `xdot = f(x, u)` from `x0` with constant input terms, writing the state at
    /// timestep `k` (in the caller's order) to `out[k]`.
    pub fn flow<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        terms: &S::InputTerms,
        x0: &State<N>,
        out: &mut [State<N>],
    ) where
        S: ControlSystem<N, M>,
    {
        self.walk(system, terms, x0, |timestep, x| {
            out[timestep] = *x;
            true
        });
    }

    /// The state at one timestep (index in the caller's list), by the very same substeps as
    /// [`Schedule::flow`], so that a single end point reproduces the snapshot bit for bit.
    pub fn flow_to<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        terms: &S::InputTerms,
        x0: &State<N>,
        timestep: usize,
    ) -> State<N>
    where
        S: ControlSystem<N, M>,
    {
        let mut end = None;
        self.walk(system, terms, x0, |t, x| {
            if t == timestep {
                end = Some(*x);
            }
            end.is_none()
        });
        end.unwrap_or_else(|| unreachable!("timestep {timestep} is not in the schedule"))
    }

    /// Records the pass from `x0` for [`Trace::replay`].
    pub fn trace<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        terms: &S::InputTerms,
        x0: &State<N>,
    ) -> Trace<N>
    where
        S: ControlSystem<N, M>,
    {
        let mut trace = Trace {
            increments: Vec::with_capacity(self.steps() as usize),
            segment_ends: Vec::with_capacity(self.len()),
            snapshots: vec![[0.0; N]; self.len()],
            states: Vec::with_capacity(self.steps() as usize + 1),
        };
        let mut x = *x0;
        trace.states.push(x);
        for (segment, &(h, steps)) in self.segments.iter().enumerate() {
            for _ in 0..steps {
                let increment = rk4_increment(system, terms, &x, h);
                x = std::array::from_fn(|i| x[i] + increment[i]);
                trace.increments.push(increment);
                trace.states.push(x);
            }
            let timestep = self.snapshot_of_segment[segment];
            trace.segment_ends.push((trace.increments.len(), timestep));
            trace.snapshots[timestep] = x;
        }
        trace
    }

    /// The one RK4 pass both [`Schedule::flow`] and [`Schedule::flow_to`] take: after each
    /// segment, `visit(timestep index, state)`; it returns whether to go on.
    fn walk<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        terms: &S::InputTerms,
        x0: &State<N>,
        mut visit: impl FnMut(usize, &State<N>) -> bool,
    ) where
        S: ControlSystem<N, M>,
    {
        let mut x = *x0;
        for (segment, &(h, steps)) in self.segments.iter().enumerate() {
            x = system.rk4_steps(&x, terms, h, steps);
            if !visit(self.snapshot_of_segment[segment], &x) {
                return;
            }
        }
    }
}

/// One classical RK4 step of length `h`.
#[inline]
pub fn rk4_step<S, const N: usize, const M: usize>(
    system: &S,
    terms: &S::InputTerms,
    x: &State<N>,
    h: f64,
) -> State<N>
where
    S: ControlSystem<N, M>,
{
    let increment = rk4_increment(system, terms, x, h);
    std::array::from_fn(|i| x[i] + increment[i])
}

/// The change of the state over one RK4 step: `rk4_step(x) == x + rk4_increment(x)` bit
/// for bit, which is what lets a [`Trace`] replay a step by an addition.
#[inline]
pub fn rk4_increment<S, const N: usize, const M: usize>(
    system: &S,
    terms: &S::InputTerms,
    x: &State<N>,
    h: f64,
) -> State<N>
where
    S: ControlSystem<N, M>,
{
    system.rk4_increment(x, terms, h)
}

/// One pass of a [`Schedule`] recorded for replay: every substep's increment and the state
/// at every timestep.
///
/// When the vector field ignores some dimensions (`ControlSystem::invariant_dims`), every
/// RK4 stage, and so every increment, is the same for any start that differs from the
/// traced one only along them. Replaying the increments from such a start
/// (`x[i] += increment[i]`, the very additions [`rk4_step`] performs) gives its pass bit
/// for bit without evaluating the vector field; the other dimensions are the traced ones.
#[derive(Clone, Debug)]
pub struct Trace<const N: usize> {
    increments: Vec<State<N>>,
    /// `(substeps taken when it is reached, timestep index)` per segment, in time order.
    segment_ends: Vec<(usize, usize)>,
    /// The traced state at each timestep (caller's order).
    snapshots: Vec<State<N>>,
    /// The traced state after every substep, the start first.
    states: Vec<State<N>>,
}

impl<const N: usize> Trace<N> {
    /// The traced pass's state after every substep, its start first.
    pub fn states(&self) -> &[State<N>] {
        &self.states
    }

    /// The states at every timestep (caller's order) of the pass from `x0`, which must agree
    /// with the traced start outside the `invariant` dimensions.
    pub fn replay(&self, x0: &State<N>, invariant: &[bool; N], out: &mut [State<N>]) {
        let mut x = *x0;
        let mut step = 0;
        for &(end, timestep) in &self.segment_ends {
            for increment in &self.increments[step..end] {
                for i in 0..N {
                    if invariant[i] {
                        x[i] += increment[i];
                    }
                }
            }
            step = end;
            let traced = &self.snapshots[timestep];
            out[timestep] = std::array::from_fn(|i| if invariant[i] { x[i] } else { traced[i] });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::{ControlSystem, test_pendulum};

    #[test]
    fn schedule_stops_at_every_timestep_in_caller_order() {
        let s = Schedule::new(&[0.5, 0.2, 0.8], 0.04).unwrap();
        // 0 -> 0.2: 5 steps, 0.2 -> 0.5: 8 steps, 0.5 -> 0.8: 8 steps.
        assert_eq!(s.steps(), 21);
        assert_eq!(s.snapshot_of_segment, vec![1, 0, 2]);
        assert!(matches!(
            Schedule::new(&[0.2, 0.2], 0.1),
            Err(ScheduleError::DuplicateTimestep(_))
        ));
        assert!(matches!(
            Schedule::new(&[0.0], 0.1),
            Err(ScheduleError::BadTimestep(_))
        ));
        assert!(matches!(
            Schedule::new(&[0.1], -1.0),
            Err(ScheduleError::BadSubstep(_))
        ));
    }

    #[test]
    fn snapshots_equal_separate_integrations_to_each_time() {
        // Same segment lengths reached two ways agree; different cuts agree to RK4 accuracy.
        let p = test_pendulum();
        let u = p.input_terms(&[0.7]);
        let x0 = [0.3, -1.0];
        let mut multi = [[0.0; 2]; 3];
        Schedule::new(&[0.15, 0.1, 0.3], 0.01)
            .unwrap()
            .flow(&p, &u, &x0, &mut multi);
        for (k, &t) in [0.15, 0.1, 0.3].iter().enumerate() {
            let mut single = [[0.0; 2]; 1];
            Schedule::new(&[t], 0.01)
                .unwrap()
                .flow(&p, &u, &x0, &mut single);
            for i in 0..2 {
                assert!((single[0][i] - multi[k][i]).abs() < 1e-9, "t = {t}");
            }
        }
    }

    #[test]
    fn flow_to_one_timestep_equals_its_snapshot_exactly() {
        let p = test_pendulum();
        let u = p.input_terms(&[-2.0]);
        let s = Schedule::new(&[0.7, 0.3, 1.1], 0.04).unwrap();
        let mut all = [[0.0; 2]; 3];
        s.flow(&p, &u, &[1.0, 0.5], &mut all);
        for (k, snapshot) in all.iter().enumerate() {
            assert_eq!(&s.flow_to(&p, &u, &[1.0, 0.5], k), snapshot);
        }
    }
}
