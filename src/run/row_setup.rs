//! A row's parts as every stage (and `tempo bench`) uses them: the objects built once from
//! its plan, and the build, solve and closed loop of one row. The stages call these, so a
//! benchmark that calls them measures what a run does.

use crate::abstraction::{
    Abstraction, AbstractionError, ActionId, ActionSet, BetweenSamplesPair, GrowthBound, Progress,
    SampleStats, Sampled, ValidatedGrowthBound,
};
use crate::cost::CostModel;
use crate::grid::{CellId, Grid};
use crate::integrate::IntegrationMethod;
use crate::ltl::{CellLetters, LtlSpec};
use crate::objective::{Preference, SpecKind};
use crate::plan::{RowPlan, SimulationPlan};
use crate::safe_set::SafeSet;
use crate::simulate::{ClosedLoop, Goal, LtlMemory, SimulationOptions};
use crate::spec::{AbstractSpec, BetweenSamples};
use crate::synthesis::product::{MemoryController, Product};
use crate::synthesis::safety::{Invariance, reach_and_stay};
use crate::synthesis::{Solution, SynthesisOptions, worst_case_value_with_progress};
use crate::system::ControlSystem;
use std::sync::Arc;

/// A row's growth-bound abstraction, and for a validated build the (cell, input) pairs whose
/// trajectories it could not enclose (unavailable in the abstraction).
pub struct GrowthBuild {
    pub abstraction: Abstraction,
    pub unproved_pairs: Option<u64>,
}

/// What the stages of a row share, built once from its plan.
pub struct RowSetup<const N: usize, const M: usize> {
    pub grid: Grid<N>,
    pub actions: ActionSet<M>,
    pub spec: AbstractSpec,
    /// Where trajectories must stay at every time: `Some` under `avoid`.
    pub safe: Option<SafeSet<N>>,
    /// What the controller is asked to do, which safe action it prefers, and for safety
    /// the cells it keeps to.
    pub kind: SpecKind,
    pub prefer: Preference,
    pub safe_cells: Option<Vec<bool>>,
    /// Temporal logic: the formula and its regions, and what each cell reads of them.
    pub ltl: Option<Arc<LtlSpec<N>>>,
    pub letters: Option<Vec<CellLetters>>,
}

/// A solved specification: the value and controller, and for the kinds that hold a set, the
/// size of the controlled-invariant set they hold (safety: the whole domain; reach-and-stay:
/// the target's part the reach leads to).
pub struct Solved {
    pub solution: Solution,
    pub held_cells: Option<usize>,
    /// Temporal logic: the controller with memory, of which `solution` is the start in each
    /// cell.
    pub memory: Option<MemoryController>,
}

impl<const N: usize, const M: usize> RowSetup<N, M> {
    /// The row under its own between-samples specification.
    pub fn new(plan: &RowPlan<N, M>) -> Self {
        Self::under(plan, plan.between_samples)
    }

    /// The row under `between` (a benchmark compares `avoid` with `ignore`).
    pub fn under(plan: &RowPlan<N, M>, between: BetweenSamples) -> Self {
        let grid = plan.grid();
        let spec = plan.abstract_spec(&grid);
        Self {
            actions: plan.actions(),
            safe: (between == BetweenSamples::Avoid).then(|| plan.spec.safe_set(&grid)),
            kind: plan.kind,
            prefer: plan.prefer,
            safe_cells: plan.safe_cells(&grid, &spec),
            letters: plan.cell_letters(&grid),
            ltl: plan.ltl.clone(),
            spec,
            grid,
        }
    }

    /// The cost of `action` from `cell`, as the synthesis charges it.
    pub fn transition_cost(
        &self,
        cost: &dyn CostModel<N, M>,
        cell: CellId,
        action: ActionId,
    ) -> f64 {
        cost.abstract_cost(
            &self.grid.cell_box(cell),
            self.actions.input(action),
            self.actions.timestep(action),
        )
    }

    /// The growth-bound abstraction of the row (its substep and growth-bound scope).
    pub fn growth_bound<S>(
        &self,
        system: &S,
        plan: &RowPlan<N, M>,
        progress: Progress<'_>,
    ) -> Result<GrowthBuild, AbstractionError>
    where
        S: ControlSystem<N, M>,
    {
        match plan.integration {
            IntegrationMethod::Rk4 => Ok(GrowthBuild {
                abstraction: Self::builder(plan).build_within(
                    system,
                    &self.grid,
                    &self.actions,
                    self.safe.as_ref(),
                    progress,
                )?,
                unproved_pairs: None,
            }),
            IntegrationMethod::Validated => {
                let builder = ValidatedGrowthBound {
                    max_substep: plan.max_substep,
                };
                let (abstraction, stats) = builder.build_within(
                    system,
                    &self.grid,
                    &self.actions,
                    self.safe.as_ref(),
                    progress,
                )?;
                Ok(GrowthBuild {
                    abstraction,
                    unproved_pairs: Some(stats.unproved_pairs),
                })
            }
        }
    }

    /// The growth-bound abstractions of the row under `ignore` and under `avoid` from one
    /// pass, for a setup under `avoid` (the safe set the row's own: its obstacles and state
    /// box).
    pub fn growth_bound_both<S>(
        &self,
        system: &S,
        plan: &RowPlan<N, M>,
        progress: Progress<'_>,
    ) -> Result<BetweenSamplesPair, AbstractionError>
    where
        S: ControlSystem<N, M>,
    {
        let safe = self
            .safe
            .as_ref()
            .expect("a pass for both specifications is set up under avoid");
        Self::builder(plan).build_both(system, &self.grid, &self.actions, safe, progress)
    }

    /// The growth-bound builder of a row: its substep and growth-bound scope.
    fn builder(plan: &RowPlan<N, M>) -> GrowthBound {
        GrowthBound {
            bound: plan.growth_bound,
            ..GrowthBound::new(plan.max_substep)
        }
    }

    /// The sampled abstraction of the row by `builder`.
    pub fn sampled<S>(
        &self,
        system: &S,
        builder: &Sampled,
        progress: Progress<'_>,
    ) -> Result<(Abstraction, SampleStats), AbstractionError>
    where
        S: ControlSystem<N, M>,
    {
        builder.build_within(
            system,
            &self.grid,
            &self.actions,
            self.safe.as_ref(),
            progress,
        )
    }

    /// The worst-case value and controller on `abs`.
    pub fn solve(
        &self,
        abs: &Abstraction,
        cost: &dyn CostModel<N, M>,
        progress: Progress<'_>,
    ) -> Solution {
        if cost.is_state_independent() {
            // The same value in every cell: one per action, taken at any cell.
            let any = CellId(0);
            let per_action: Vec<f64> = self
                .actions
                .ids()
                .map(|a| self.transition_cost(cost, any, a))
                .collect();
            return worst_case_value_with_progress(
                abs,
                &self.spec,
                |_, a| per_action[a.index()],
                SynthesisOptions::default(),
                progress,
            );
        }
        worst_case_value_with_progress(
            abs,
            &self.spec,
            |c, a| self.transition_cost(cost, c, a),
            SynthesisOptions::default(),
            progress,
        )
    }

    /// The row's specification solved on `abs`, by its kind: the worst-case reach-avoid
    /// value ([`RowSetup::solve`]), the maximal controlled-invariant set of the safe cells
    /// (value 0 on it, infinite elsewhere), or reach-and-stay (the worst-case cost of
    /// reaching the target's invariant part, 0 on it).
    pub fn solve_spec(
        &self,
        abs: &Abstraction,
        cost: &dyn CostModel<N, M>,
        progress: Progress<'_>,
    ) -> Solved {
        let lengths = self.actions.timesteps();
        match self.kind {
            SpecKind::ReachAvoid => Solved {
                solution: self.solve(abs, cost, progress),
                held_cells: None,
                memory: None,
            },
            SpecKind::Ltl => {
                let (ltl, letters) = self
                    .ltl
                    .as_ref()
                    .zip(self.letters.as_ref())
                    .expect("a temporal-logic row's setup has its formula and cell letters");
                let product = Product::new(abs, &ltl.dfa, letters, &self.spec.initial)
                    .expect("the plan refuses automata with more states than the product tracks");
                // The bar counts cells; the product settles cells times sets.
                let solution =
                    product.solve_with_progress(|c, a| self.transition_cost(cost, c, a), &|_| {});
                progress(self.grid.num_cells() as u64);
                let memory = product.into_controller(solution, letters.clone());
                Solved {
                    solution: memory.from_start(),
                    held_cells: None,
                    memory: Some(memory),
                }
            }
            SpecKind::Safety => {
                let safe = self
                    .safe_cells
                    .as_ref()
                    .expect("a safety row's setup has its safe cells");
                let invariant = Invariance::maximal(abs, safe);
                progress(self.grid.num_cells() as u64);
                let controller = invariant.controller(abs, lengths, self.prefer);
                let value = invariant
                    .inside
                    .iter()
                    .map(|&i| if i { 0.0 } else { f64::INFINITY })
                    .collect();
                Solved {
                    held_cells: Some(invariant.size()),
                    solution: Solution { value, controller },
                    memory: None,
                }
            }
            SpecKind::ReachAndStay => {
                let solved = reach_and_stay(
                    abs,
                    &self.spec,
                    |c, a| self.transition_cost(cost, c, a),
                    lengths,
                    self.prefer,
                );
                progress(self.grid.num_cells() as u64);
                Solved {
                    held_cells: Some(solved.stay.size()),
                    solution: Solution {
                        value: solved.reach.value,
                        controller: solved.controller,
                    },
                    memory: None,
                }
            }
        }
    }

    /// The closed loop of `solution` (and for temporal logic its controller with `memory`)
    /// on the concrete system, its transitions checked against `abs` where given,
    /// integrated as the simulation plan says for this row.
    #[allow(clippy::too_many_arguments)]
    pub fn closed_loop<'a, S>(
        &'a self,
        system: &'a S,
        plan: &'a RowPlan<N, M>,
        simulation: &SimulationPlan,
        cost: &'a dyn CostModel<N, M>,
        solution: &'a Solution,
        memory: Option<&'a MemoryController>,
        abs: Option<&'a Abstraction>,
    ) -> ClosedLoop<'a, S, N, M>
    where
        S: ControlSystem<N, M>,
    {
        ClosedLoop {
            system,
            grid: &self.grid,
            actions: &self.actions,
            controller: &solution.controller,
            value: &solution.value,
            spec: &plan.spec,
            cost,
            abstraction: abs,
            options: simulation_options(plan, simulation),
            memory: self
                .ltl
                .as_deref()
                .zip(memory)
                .map(|(spec, controller)| LtlMemory::new(spec, controller)),
        }
    }
}

/// How a row's closed loop is integrated: the plan's substep for the row, its step limit
/// and the row's between-samples specification.
pub fn simulation_options<const N: usize, const M: usize>(
    plan: &RowPlan<N, M>,
    simulation: &SimulationPlan,
) -> SimulationOptions {
    SimulationOptions {
        substep: simulation.substep_for(plan.max_substep),
        max_steps: simulation.max_steps,
        between_samples: plan.between_samples,
        goal: Goal::of(plan.kind, simulation.horizon),
    }
}
