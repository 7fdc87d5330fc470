//! Closed-loop Monte Carlo: the concretized controller `C1 = C2 o R` applied to the real ODE,
//! every way the worst-case claim can fail counted.
//!
//! Integrator: classical RK4 at a fixed substep much finer than the abstraction's (the
//! experiment's `simulation.substep`, by default a tenth of the abstraction's). RK4's global
//! error scales with `h^4`, so a tenth of the step is 10^4 times more accurate than the
//! trajectories the abstraction was built from; `tests/closed_loop.rs` checks that halving
//! it again moves end states by far less than a cell. The fine steps double as the dense
//! time grid on which crossings of obstacles between sampling instants are detected.

use crate::abstraction::sampled::stream_seed;
use crate::abstraction::{Abstraction, ActionId, ActionSet, Progress};
use crate::audit::{Witness, WitnessSource};
use crate::cost::CostModel;
use crate::grid::{CellId, Grid};
use crate::integrate::rk4_step;
use crate::objective::SpecKind;
use crate::safe_set::SafeSet;
use crate::signal::RunNoise;
use crate::spec::{BetweenSamples, ReachAvoid};
use crate::system::{ControlSystem, Disturbed, State};
mod goal;
mod summary;
use goal::RunMemory;
pub use goal::{Goal, LtlMemory};
pub use summary::{FAILING_RUNS_KEPT, MonteCarlo, RecordedRun, RunOrigin, summarize};

use rand::rngs::Xoshiro256PlusPlus;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use std::sync::OnceLock;

/// How one closed-loop run ended. Runs stop at the first failure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// In the concrete target, with a realized cost within `v1(x0)`.
    Reached,
    /// In an obstacle at a sampling instant.
    Obstacle,
    /// Out of the state box at a sampling instant.
    LeftDomain,
    /// In a cell where the controller has no action.
    Undefined,
    /// Reached a cell the abstraction does not list as a successor of (cell, action).
    Unpredicted,
    /// Reached the target with a cost above `v1(x0)`.
    OverBound,
    /// Still running after the step limit.
    StepLimit,
    /// Under `avoid`: met an obstacle or left the state box between two sampling instants
    /// (at a fine step of the integrator).
    BetweenSamples,
    /// Safety and reach-and-stay: stayed in the set for the horizon (a success).
    Held,
    /// Safety: left the safe set at a sampling instant; reach-and-stay: left the target
    /// after arriving in the set the controller holds.
    LeftSet,
    /// Temporal logic: the word read so far can no longer be extended to satisfy the
    /// formula (a region entered out of turn), other than by entering a region under `G !`
    /// (counted as an obstacle).
    Violated,
}

/// One sampling instant of a run: the state, then the input and timestep applied from it
/// and the cost accumulated once the step is done.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Step {
    pub state: Vec<f64>,
    pub input: Vec<f64>,
    pub timestep: f64,
    pub cost: f64,
    /// States between this sampling instant and the next, at most [`PATH_POINTS_PER_STEP`]
    /// evenly spaced fine steps (the last one is the next sampling instant), so a figure can
    /// draw where the system went between samples.
    #[serde(default)]
    pub path: Vec<Vec<f64>>,
    /// The first fine state inside an obstacle between this instant and the next.
    #[serde(default)]
    pub crossing: Option<Vec<f64>>,
}

/// How many fine states of each step a recorded trajectory keeps.
pub const PATH_POINTS_PER_STEP: u32 = 12;

/// One closed-loop run.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    pub start: Vec<f64>,
    pub outcome: Outcome,
    pub cost: f64,
    /// `v1(x0)`, infinite where the controller is undefined.
    pub bound: f64,
    pub steps: u32,
    /// Whether the trajectory entered an obstacle between sampling instants.
    pub intersample: bool,
    /// The sampling instants (only when recorded), ending with the final state.
    pub trajectory: Vec<Step>,
    /// The unpredicted transition, if that is how the run ended.
    pub unpredicted: Option<Witness>,
    /// Steps taken with each timestep (indexed like the action set's timesteps).
    pub steps_per_timestep: Vec<u64>,
}

#[derive(Clone, Copy, Debug)]
pub struct SimulationOptions {
    /// RK4 substep of the concrete simulation [s].
    pub substep: f64,
    pub max_steps: u32,
    /// `Avoid`: a fine step in an obstacle or out of the state box ends the run as a
    /// failure. `Ignore`: obstacle crossings between samples are counted apart
    /// (`intersample`) and the run goes on.
    pub between_samples: BetweenSamples,
    pub goal: Goal,
}

/// A concretized controller and everything needed to run it against the concrete system.
pub struct ClosedLoop<'a, S, const N: usize, const M: usize> {
    pub system: &'a S,
    pub grid: &'a Grid<N>,
    pub actions: &'a ActionSet<M>,
    pub controller: &'a [Option<ActionId>],
    pub value: &'a [f64],
    pub spec: &'a ReachAvoid<N>,
    pub cost: &'a dyn CostModel<N, M>,
    /// When given, every transition is checked against the abstraction's successors.
    pub abstraction: Option<&'a Abstraction>,
    pub options: SimulationOptions,
    /// Temporal logic: the controller with memory that `controller` and `value` are the
    /// start of, and the formula the runs are judged by.
    pub memory: Option<LtlMemory<'a, N>>,
}

/// Where Monte Carlo runs start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Starts {
    /// Uniformly in the initial set (exactly it when it is a point).
    Initial,
    /// Uniformly over the controller's domain: a uniform cell of the domain (drawn by each
    /// run's own stream) when the runs are fewer than the cells, else the cells in a seeded
    /// random order, cycled, so that every cell is visited; then a uniform point of the cell.
    Domain,
}

/// What the runs of a batch share: the obstacles with a fast point query (the same answers
/// as the specification's), and per action the exact flow at its fine times, prepared by
/// the first run that takes the action (inner `None`: the flow has no closed form).
struct Batch<S: ControlSystem<N, M>, const N: usize, const M: usize> {
    safe: SafeSet<N>,
    passes: Vec<OnceLock<Option<S::ExactPass>>>,
}

impl<S, const N: usize, const M: usize> ClosedLoop<'_, S, N, M>
where
    S: ControlSystem<N, M>,
{
    /// What every run of a batch shares, built once for the batch.
    fn batch(&self) -> Batch<S, N, M> {
        Batch {
            safe: self.spec.safe_set(self.grid),
            passes: (0..self.actions.len()).map(|_| OnceLock::new()).collect(),
        }
    }

    /// Runs the closed loop from `x0`; `record` keeps the trajectory. A disturbance and a
    /// measurement error, where the system has them, are those of run 0 of seed 0.
    pub fn run(&self, x0: &State<N>, record: bool) -> Run {
        let noise = RunNoise::new(self.system.uncertainty(), 0, 0);
        self.run_in(x0, record, &self.batch(), noise, false)
    }

    /// [`ClosedLoop::run`] with what a batch of runs shares and the run's own draws of the
    /// disturbance and the measurement error ([`crate::signal`]). With `reading`, `x0` is
    /// what the controller first reads, and the true state is `x0` minus a drawn error
    /// (kept in the state box): the stress runs over the domain start from readings, the
    /// cells the controller's values are claims about.
    fn run_in(
        &self,
        x0: &State<N>,
        record: bool,
        batch: &Batch<S, N, M>,
        mut noise: RunNoise<N>,
        reading: bool,
    ) -> Run {
        let safe = &batch.safe;
        // What the controller reads; the true state `x` is what is judged.
        let (start, mut measured) = if reading && self.system.uncertainty().has_measurement_error()
        {
            let e = noise.error();
            let d = self.grid.domain();
            let x = self.grid.wrap(&std::array::from_fn(|i| x0[i] - e[i]));
            let x: State<N> = std::array::from_fn(|i| x[i].clamp(d.lower[i], d.upper[i]));
            (x, *x0)
        } else {
            (*x0, noise.measure(x0))
        };
        let x0 = &start;
        let bound = self
            .grid
            .cell_of(&measured)
            .map_or(f64::INFINITY, |c| self.value[c.index()]);
        let mut run = Run {
            start: x0.to_vec(),
            outcome: Outcome::StepLimit,
            cost: 0.0,
            bound,
            steps: 0,
            intersample: false,
            trajectory: Vec::new(),
            unpredicted: None,
            steps_per_timestep: vec![0; self.actions.timesteps().len()],
        };
        let mut x = *x0;
        let mut fine: Vec<State<N>> = Vec::new();
        let mut memory = RunMemory {
            truth: self.memory.as_ref().map_or(0, |m| m.spec.dfa.initial),
            ..RunMemory::default()
        };
        loop {
            let push_final = |run: &mut Run, x: &State<N>| {
                if record {
                    run.trajectory.push(Step {
                        state: x.to_vec(),
                        input: Vec::new(),
                        timestep: 0.0,
                        cost: run.cost,
                        path: Vec::new(),
                        crossing: None,
                    });
                }
            };
            let ended = self.goal_reached(&x, &measured, &run, &mut memory);
            if let Some(outcome) = ended {
                run.outcome = outcome;
                push_final(&mut run, &x);
                return run;
            }
            if safe.in_obstacle(&x) {
                run.outcome = Outcome::Obstacle;
                push_final(&mut run, &x);
                return run;
            }
            let Some(cell) = self
                .grid
                .cell_of(&measured)
                .filter(|_| self.grid.contains_point(&x))
            else {
                run.outcome = Outcome::LeftDomain;
                push_final(&mut run, &x);
                return run;
            };
            let action = match &self.memory {
                Some(m) => memory.knowledge.and_then(|k| m.controller.action(cell, k)),
                None => self.controller[cell.index()],
            };
            let Some(action) = action else {
                run.outcome = Outcome::Undefined;
                push_final(&mut run, &x);
                return run;
            };
            if run.steps >= self.options.max_steps {
                run.outcome = Outcome::StepLimit;
                push_final(&mut run, &x);
                return run;
            }
            let u = *self.actions.input(action);
            let tau = self.actions.timestep(action);
            let step_cost = self.cost.concrete_cost(&x, &u, tau);
            let terms = self.system.input_terms(&u);
            let substeps = (tau / self.options.substep * (1.0 - 1e-12)).ceil().max(1.0) as u32;
            let h = tau / f64::from(substeps);
            let start = x;
            // Every `keep_every`-th fine state is kept for a recorded path.
            let keep_every = substeps.div_ceil(PATH_POINTS_PER_STEP);
            let mut path = Vec::new();
            let mut crossing = None;
            let avoid = self.options.between_samples == BetweenSamples::Avoid;
            let mut failed_between = false;
            // The true system: each fine state from the sampling instant by the exact flow
            // where there is one (prepared once per action and batch), else RK4 steps.
            let pass = batch.passes[action.index()].get_or_init(|| {
                if noise.has_disturbance() {
                    return None;
                }
                let times: Vec<f64> = (1..=substeps)
                    .map(|k| if k == substeps { tau } else { h * f64::from(k) })
                    .collect();
                self.system.exact_pass(&terms, &times)
            });
            if let Some(pass) = pass {
                fine.resize(substeps as usize, start);
                self.system.exact_states(pass, &start, &mut fine);
            }
            for k in 0..substeps {
                x = match pass {
                    Some(_) => fine[k as usize],
                    None if noise.has_disturbance() => {
                        let disturbed = Disturbed {
                            system: self.system,
                            value: noise.disturbance(),
                        };
                        rk4_step(&disturbed, &terms, &x, h)
                    }
                    None => rk4_step(self.system, &terms, &x, h),
                };
                let between = k + 1 < substeps;
                let in_obstacle = between && safe.in_obstacle(&x);
                let outside = between && avoid && !self.grid.contains_point(&x);
                run.intersample |= in_obstacle;
                if in_obstacle || outside {
                    if record && crossing.is_none() {
                        crossing = Some(self.grid.wrap(&x).to_vec());
                    }
                    failed_between |= avoid;
                }
                if record && ((k + 1) % keep_every == 0 || k + 1 == substeps || failed_between) {
                    // Recorded in the period, as the state is after the step.
                    path.push(self.grid.wrap(&x).to_vec());
                }
                if failed_between {
                    break;
                }
            }
            // A periodic state is carried in its period from one step to the next: the
            // field repeats, so the trajectory is the same, and the state stays bounded.
            x = self.grid.wrap(&x);
            // A reach-and-stay run's cost is its cost of arriving.
            if memory.arrived.is_none() {
                run.cost += step_cost;
            }
            run.steps += 1;
            run.steps_per_timestep[self.actions.split(action).1] += 1;
            if record {
                run.trajectory.push(Step {
                    state: start.to_vec(),
                    input: u.to_vec(),
                    timestep: tau,
                    cost: run.cost,
                    path,
                    crossing,
                });
            }
            if failed_between {
                run.outcome = Outcome::BetweenSamples;
                push_final(&mut run, &x);
                return run;
            }
            measured = noise.measure(&x);
            if let Some(abs) = self.abstraction {
                let reached = self.grid.cell_of(&measured);
                if let Some(next) = reached
                    && !abs.successors(cell, action).contains(next)
                {
                    run.outcome = Outcome::Unpredicted;
                    run.unpredicted = Some(Witness {
                        source: WitnessSource::ClosedLoop,
                        cell,
                        action,
                        on_controller: true,
                        start: start.to_vec(),
                        end: x.to_vec(),
                        reached,
                        between_samples: None,
                    });
                    push_final(&mut run, &x);
                    return run;
                }
            }
        }
    }

    /// The disturbance and measurement draws of run `k` of a batch.
    fn noise(&self, starts: Starts, seed: u64, k: u64) -> RunNoise<N> {
        let batch = seed.wrapping_add(u64::from(starts == Starts::Domain));
        RunNoise::new(self.system.uncertainty(), batch, k)
    }

    /// The start state of run `k` of a batch of `runs`.
    fn start(
        &self,
        starts: Starts,
        domain: &[CellId],
        runs: u64,
        k: u64,
        seed: u64,
    ) -> Option<State<N>> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(stream_seed(
            seed,
            CellId((k & 0xffff_ffff) as u32),
            (k >> 32) as usize * 2 + usize::from(starts == Starts::Domain),
        ));
        let b = match starts {
            Starts::Initial => self.spec.initial,
            Starts::Domain => {
                if domain.is_empty() {
                    return None;
                }
                let n = domain.len() as u64;
                let cell = if runs < n {
                    domain[rng.random_range(0..n) as usize]
                } else {
                    domain[(k % n) as usize]
                };
                self.grid.cell_box(cell)
            }
        };
        Some(crate::audit::sample_box(&mut rng, &b))
    }

    /// The controller's domain in the order stress runs visit it: cell-id order, shuffled
    /// by a stream of `seed` (so that with at least as many runs as cells, run `k` starts in
    /// the `k mod |domain|`-th cell of a random order, not in the lowest ids).
    fn domain(&self, seed: u64) -> Vec<CellId> {
        let mut cells: Vec<CellId> = (0..self.grid.num_cells() as u32)
            .map(CellId)
            .filter(|c| self.controller[c.index()].is_some())
            .collect();
        let mut rng =
            Xoshiro256PlusPlus::seed_from_u64(stream_seed(seed, CellId(u32::MAX), usize::MAX));
        cells.shuffle(&mut rng);
        cells
    }

    /// Run `k` of [`ClosedLoop::monte_carlo`] with the same start state, recorded; `None`
    /// when there is nowhere to start (`Starts::Domain` with an empty domain).
    pub fn recorded_run(&self, starts: Starts, runs: u64, k: u64, seed: u64) -> Option<Run> {
        self.start(starts, &self.domain(seed), runs, k, seed)
            .map(|x0| {
                let noise = self.noise(starts, seed, k);
                self.run_in(&x0, true, &self.batch(), noise, starts == Starts::Domain)
            })
    }

    /// The start states of a batch, for checking where runs start.
    pub fn starts(&self, starts: Starts, runs: u64, seed: u64) -> Vec<State<N>> {
        let domain = self.domain(seed);
        (0..runs)
            .filter_map(|k| self.start(starts, &domain, runs, k, seed))
            .collect()
    }

    /// `runs` closed loops from seeded start states; the same result for any thread count.
    pub fn monte_carlo(&self, starts: Starts, runs: u64, seed: u64) -> MonteCarlo {
        self.monte_carlo_with_progress(starts, runs, seed, &|_| {})
    }

    /// [`ClosedLoop::monte_carlo`], reporting finished runs to `progress`.
    pub fn monte_carlo_with_progress(
        &self,
        starts: Starts,
        runs: u64,
        seed: u64,
        progress: Progress<'_>,
    ) -> MonteCarlo {
        let domain = self.domain(seed);
        let batch = self.batch();
        let results: Vec<Run> = (0..runs)
            .into_par_iter()
            .filter_map(|k| {
                let run = self.start(starts, &domain, runs, k, seed).map(|x0| {
                    let noise = self.noise(starts, seed, k);
                    self.run_in(&x0, false, &batch, noise, starts == Starts::Domain)
                });
                progress(1);
                run
            })
            .collect();
        summarize(&results)
    }
}

impl Outcome {
    /// [`Outcome::describe`] for a run of a specification of `kind`: a temporal-logic run
    /// that succeeds has satisfied its formula.
    pub fn describe_for(self, kind: SpecKind) -> &'static str {
        match (self, kind) {
            (Outcome::Reached, SpecKind::Ltl) => "satisfied the formula",
            (outcome, _) => outcome.describe(),
        }
    }

    /// How the outcome reads in a legend or a table.
    pub fn describe(self) -> &'static str {
        match self {
            Outcome::Reached => "reached the target",
            Outcome::Obstacle => "hit an obstacle",
            Outcome::LeftDomain => "left the state box",
            Outcome::Undefined => "reached a cell without control",
            Outcome::Unpredicted => "unpredicted transition",
            Outcome::OverBound => "reached the target above the bound",
            Outcome::StepLimit => "step limit",
            Outcome::BetweenSamples => "met an obstacle or left X between samples",
            Outcome::Held => "stayed in the set for the horizon",
            Outcome::LeftSet => "left the set it must stay in",
            Outcome::Violated => "made the formula false",
        }
    }
}
