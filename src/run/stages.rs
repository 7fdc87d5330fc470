//! One row through the pipeline: build, synthesize, check, simulate, finish. Each stage is a
//! function from the previous stage's value to its own.

use super::error::RunError;
use super::options::{ControllerFormat, RunOptions};
use super::progress::{progress_bar, stage};
use super::recorded_runs::recorded_runs;
use super::row_setup::{GrowthBuild, RowSetup, Solved, simulation_options};
use crate::abstraction::{Abstraction, AbstractionError, ActionId, SampleStats, Sampled};
use crate::audit::{
    EscapeReport, ValidationOptions, Witness, audit_sampled, growth_bound_escapes_under,
};
use crate::cost::CostModel;
use crate::grid::CellId;
use crate::output::controller_file::{SimulationHeader, write_controller};
use crate::output::scots_file::{ScotsExportError, write_scots_controller};
use crate::plan::sharing::SharedBuild;
use crate::plan::{Experiment, Problem, RowMethod, RowPlan};
use crate::row_result::{RowResult, SampledSummary};
use crate::simulate::{MonteCarlo, RecordedRun, SimulationOptions, Starts};
use crate::synthesis::Solution;
use crate::synthesis::product::MemoryController;
use crate::synthesis::uncovered::{InitialCoverage, initial_coverage};
use crate::system::ControlSystem;
use indicatif::ProgressBar;
use std::time::Instant;

/// What one finished row leaves behind: its result and, for sampled rows, counterexamples.
pub(super) struct RowOutput {
    pub(super) result: RowResult,
    pub(super) witnesses: Vec<Witness>,
    /// `(timestep, input)` of every action, to write the witnesses.
    pub(super) actions: Vec<(f64, Vec<f64>)>,
    pub(super) runs: Vec<RecordedRun>,
}

/// What every stage of a row reads: the experiment, the row's plan and the objects built
/// from them once.
struct RowContext<'a, S, const N: usize, const M: usize> {
    exp: &'a Experiment,
    system: &'a S,
    problem: &'a Problem<N, M>,
    index: usize,
    plan: &'a RowPlan<N, M>,
    cost: &'a dyn CostModel<N, M>,
    options: &'a RunOptions,
    setup: RowSetup<N, M>,
    bar: ProgressBar,
}

/// The abstraction a row's controller is synthesized on, and for sampled rows what the
/// audit needs of its build.
pub(super) struct Built {
    abstraction: Abstraction,
    build_s: f64,
    sampled: Option<(Sampled, ValidationOptions, SampleStats)>,
    /// The label of the row whose pass built this abstraction too.
    shared_with: Option<String>,
    /// A validated build's (cell, input) pairs it could not enclose.
    unproved_pairs: Option<u64>,
}

/// [`Built`] with the worst-case value and controller.
struct Synthesized {
    built: Built,
    solution: Solution,
    /// Safety and reach-and-stay: the cells of the invariant set the controller holds.
    held_cells: Option<usize>,
    /// Temporal logic: the controller with memory `solution` is the start of.
    memory: Option<MemoryController>,
    synth_s: f64,
    /// The initial cells the domain covers, and why the others have no value.
    coverage: InitialCoverage,
}

/// [`Synthesized`] with what the checks of the abstraction found: the sampled audit, or
/// the growth-bound soundness check.
struct Checked {
    synthesized: Synthesized,
    check_s: f64,
    sampled: Option<SampledSummary>,
    escapes: Option<EscapeReport>,
    witnesses: Vec<Witness>,
}

/// [`Checked`] with the closed-loop Monte Carlo.
struct Simulated {
    checked: Checked,
    mc: Option<MonteCarlo>,
    stress: Option<MonteCarlo>,
    sim_s: f64,
    runs: Vec<RecordedRun>,
}

impl<S, const N: usize, const M: usize> RowContext<'_, S, N, M>
where
    S: ControlSystem<N, M>,
{
    fn failed(&self, source: AbstractionError) -> RunError {
        RunError::Abstraction {
            experiment: self.exp.name.clone(),
            row: self.plan.label.clone(),
            source,
        }
    }

    fn transition_cost(&self, cell: CellId, action: ActionId) -> f64 {
        self.setup.transition_cost(self.cost, cell, action)
    }

    /// The growth-bound abstraction of the row under its between-samples specification.
    fn growth_bound(&self) -> Result<(GrowthBuild, f64), RunError> {
        stage(
            &self.bar,
            "abstraction: cells",
            self.setup.grid.num_cells() as u64,
        );
        if let Some((u, entry)) = self
            .plan
            .given_check
            .as_ref()
            .and_then(|c| c.first_below_sampled())
        {
            self.bar.suspend(|| {
                eprintln!(
                    "{} [{}]: UNSOUND: the given growth bound's L[{}][{}] = {:.6e} is below \
                     the sampled Jacobian entry {:.6e} at input {u:?}; the row's successors \
                     may miss reachable cells",
                    self.exp.name,
                    self.plan.label,
                    entry.row,
                    entry.column,
                    entry.given,
                    entry.sampled
                )
            });
        }
        let started = Instant::now();
        self.setup
            .growth_bound(self.system, self.plan, &|n| self.bar.inc(n))
            .map(|a| (a, started.elapsed().as_secs_f64()))
            .map_err(|e| self.failed(e))
    }

    fn solve(&self, abs: &Abstraction) -> (Solved, f64) {
        stage(
            &self.bar,
            "synthesis: cells settled",
            self.setup.grid.num_cells() as u64,
        );
        let started = Instant::now();
        let solved = self.setup.solve_spec(abs, self.cost, &|n| self.bar.inc(n));
        (solved, started.elapsed().as_secs_f64())
    }

    /// Stage 1: the abstraction, by the row's method.
    fn build(&self) -> Result<Built, RunError> {
        match &self.plan.method {
            RowMethod::GrowthBound => {
                let (growth, build_s) = self.growth_bound()?;
                Ok(Built {
                    abstraction: growth.abstraction,
                    build_s,
                    sampled: None,
                    shared_with: None,
                    unproved_pairs: growth.unproved_pairs,
                })
            }
            RowMethod::Sampled {
                builder,
                validation,
            } => {
                stage(
                    &self.bar,
                    "sampling: cells",
                    self.setup.grid.num_cells() as u64,
                );
                let started = Instant::now();
                let (abstraction, stats) = self
                    .setup
                    .sampled(self.system, builder, &|n| self.bar.inc(n))
                    .map_err(|e| self.failed(e))?;
                Ok(Built {
                    abstraction,
                    build_s: started.elapsed().as_secs_f64(),
                    sampled: Some((*builder, *validation, stats)),
                    shared_with: None,
                    unproved_pairs: None,
                })
            }
        }
    }

    /// Stage 2: the worst-case value and controller.
    fn synthesize(&self, built: Built) -> Synthesized {
        let (solved, synth_s) = self.solve(&built.abstraction);
        let solution = solved.solution;
        let coverage = initial_coverage(
            &self.setup.grid,
            &built.abstraction,
            &self.setup.spec,
            &solution,
            &self.plan.spec.initial,
            &self.plan.measurement_error,
        );
        Synthesized {
            built,
            solution,
            held_cells: solved.held_cells,
            memory: solved.memory,
            synth_s,
            coverage,
        }
    }

    /// Stage 3: sampled rows are audited against the growth-bound abstraction with the same
    /// actions and specification and against fresh samples; growth-bound rows get the
    /// soundness check (sampled trajectories, integrated 10x finer, inside the successors).
    fn check(&self, synthesized: Synthesized) -> Result<Checked, RunError> {
        let started = Instant::now();
        let Some((builder, validation, stats)) = &synthesized.built.sampled else {
            stage(&self.bar, "soundness check", 0);
            let a = &self.exp.config.audit;
            let escapes = growth_bound_escapes_under(
                self.system,
                &self.setup.grid,
                &self.setup.actions,
                &synthesized.built.abstraction,
                (a.escape_pairs, a.escape_samples),
                self.plan.max_substep / 10.0,
                a.seed,
                self.setup.safe.as_ref(),
                self.plan.growth_bound,
            );
            return Ok(Checked {
                synthesized,
                check_s: started.elapsed().as_secs_f64(),
                sampled: None,
                escapes: Some(escapes),
                witnesses: Vec::new(),
            });
        };
        let (growth, gb_build_s) = self.growth_bound()?;
        let growth = growth.abstraction;
        let gb_solution = self.solve(&growth).0.solution;
        stage(&self.bar, "audit", 0);
        let started = Instant::now();
        let mut audit = audit_sampled(
            self.system,
            &self.setup.grid,
            &self.setup.actions,
            builder,
            &synthesized.built.abstraction,
            stats,
            &growth,
            &self.setup.spec,
            &self.plan.spec.initial,
            &|c, a| self.transition_cost(c, a),
            &synthesized.solution,
            validation,
            self.setup.safe.as_ref(),
        );
        let audit_s = started.elapsed().as_secs_f64();
        let witnesses = std::mem::take(&mut audit.witnesses);
        let summary = SampledSummary {
            samples: builder.samples,
            seed: builder.seed,
            policy: builder.policy.name().into(),
            corners: builder.corners,
            validation_samples_per_pair: validation.samples,
            crossed_samples: stats.crossed.iter().sum(),
            audit,
            gb_build_s,
            gb_transitions: growth.num_transitions(),
            gb_guarantee: gb_solution.guarantee(&self.setup.spec),
            audit_s,
        };
        Ok(Checked {
            synthesized,
            check_s: started.elapsed().as_secs_f64(),
            sampled: Some(summary),
            escapes: None,
            witnesses,
        })
    }

    fn simulation_options(&self) -> SimulationOptions {
        simulation_options(self.plan, &self.problem.simulation)
    }

    /// Stage 4: closed-loop Monte Carlo against the concrete ODE from I and over the
    /// controller's domain, transitions checked against the abstraction the controller was
    /// synthesized on.
    fn simulate(&self, checked: Checked) -> Simulated {
        let started = Instant::now();
        let s = &checked.synthesized;
        let guarantee = s.solution.guarantee(&self.setup.spec);
        let sim = &self.problem.simulation;
        let closed_loop = self.setup.closed_loop(
            self.system,
            self.plan,
            sim,
            self.cost,
            &s.solution,
            s.memory.as_ref(),
            Some(&s.built.abstraction),
        );
        let bar = &self.bar;
        let mc = guarantee.map(|_| {
            stage(bar, "closed loop from I: runs", sim.runs);
            closed_loop
                .monte_carlo_with_progress(Starts::Initial, sim.runs, sim.seed, &|n| bar.inc(n))
        });
        let stress = s.solution.has_controller().then(|| {
            stage(bar, "stress runs", sim.stress_runs);
            closed_loop.monte_carlo_with_progress(Starts::Domain, sim.stress_runs, sim.seed, &|n| {
                bar.inc(n)
            })
        });
        let sim_s = started.elapsed().as_secs_f64();
        let runs = recorded_runs(
            &closed_loop,
            mc.as_ref(),
            stress.as_ref(),
            (sim.runs, sim.stress_runs),
            sim.seed,
        );
        Simulated {
            checked,
            mc,
            stress,
            sim_s,
            runs,
        }
    }

    /// Stage 5: the controller file and the row's result.
    fn finish(&self, simulated: Simulated) -> Result<RowOutput, RunError> {
        let Simulated {
            checked,
            mc,
            stress,
            sim_s,
            runs,
        } = simulated;
        let Checked {
            synthesized,
            check_s,
            sampled,
            escapes,
            witnesses,
        } = checked;
        let Synthesized {
            built,
            solution,
            held_cells,
            memory,
            synth_s,
            coverage,
        } = synthesized;
        let guarantee = solution.guarantee(&self.setup.spec);
        // Unpredicted transitions of the closed loop come first: they happened.
        let witnesses: Vec<Witness> = mc
            .iter()
            .chain(stress.iter())
            .flat_map(|m| m.unpredicted_witnesses.iter().cloned())
            .chain(witnesses)
            .collect();
        // The controller of the domain is exported even when I is not covered: it is what
        // the synthesis found, and the report shows where I falls outside it.
        let controller_file = if solution.has_controller() {
            let (exp, options) = (self.exp, self.options);
            let dir = options.out_dir.join(&exp.name).join("controllers");
            let stem = format!("row{:02}", self.index + 1);
            let sim = self.simulation_options();
            let path = write_controller(
                &dir,
                &stem,
                &exp.name,
                &self.plan.label,
                &exp.config.system.with_growth_bound(self.plan.growth_bound),
                &exp.config.cost,
                &self.setup.grid,
                &self.setup.actions,
                &self.plan.spec,
                self.plan.kind,
                self.plan.between_samples,
                SimulationHeader {
                    substep: sim.substep,
                    max_steps: sim.max_steps,
                    horizon: sim.goal.horizon(),
                },
                &solution,
                self.setup.ltl.as_deref().zip(memory.as_ref()),
                guarantee,
            )
            .map_err(|source| RunError::Io {
                path: dir.join(&stem),
                source,
            })?;
            if options.controller_format == ControllerFormat::Scots {
                let scs = dir.join(format!("{stem}.scs"));
                match write_scots_controller(&scs, &self.setup.grid, &self.setup.actions, &solution)
                {
                    Ok(()) => {}
                    // The row and tempo's own files stand; only this format is missing.
                    Err(ScotsExportError::Io { path, source }) => {
                        return Err(RunError::Io { path, source });
                    }
                    Err(e) => eprintln!(
                        "{} [{}]: no SCOTS controller file: {e}",
                        exp.name, self.plan.label
                    ),
                }
            }
            Some(format!(
                "controllers/{}",
                path.file_name().unwrap_or_default().to_string_lossy()
            ))
        } else {
            None
        };
        self.bar.finish_and_clear();
        let result = RowResult {
            experiment: self.exp.name.clone(),
            row: self.plan.label.clone(),
            method: if sampled.is_some() {
                "sampled"
            } else {
                "growth_bound"
            }
            .into(),
            between_samples: self.plan.between_samples.name().into(),
            timesteps: self.plan.timesteps.clone(),
            inputs: self.setup.actions.inputs().len(),
            actions: self.setup.actions.len(),
            cell_size: self.setup.grid.cell_size().to_vec(),
            stats: built.abstraction.stats(),
            build_s: built.build_s,
            synth_s,
            domain_cells: solution.domain_size(),
            initial_cells: self.setup.spec.initial.len(),
            target_cells: self.setup.spec.num_targets(),
            obstacle_cells: self.setup.spec.num_obstacles(),
            guarantee,
            paper: self.plan.paper.clone(),
            quick: self.options.quick,
            sampled,
            escapes,
            mc,
            stress,
            sim_s,
            controller_file,
            group: self.plan.group.clone(),
            setting: self.plan.setting.clone(),
            max_substep: self.plan.max_substep,
            growth_bound: self.plan.growth_bound_label().into(),
            integration: self.plan.integration.name().into(),
            unproved_pairs: built.unproved_pairs,
            build_shared_with: built.shared_with,
            check_s,
            initial_in_domain: coverage.in_domain,
            uncovered_initial: coverage.uncovered,
            spec: self.plan.kind,
            safe_cells: self
                .setup
                .safe_cells
                .as_ref()
                .map(|s| s.iter().filter(|&&s| s).count()),
            held_cells,
            automaton_states: self.plan.ltl.as_ref().map(|l| l.dfa.states()),
            knowledge_sets: memory.as_ref().map(|m| m.sets.len()),
        };
        Ok(RowOutput {
            result,
            witnesses,
            actions: self
                .setup
                .actions
                .ids()
                .map(|a| {
                    (
                        self.setup.actions.timestep(a),
                        self.setup.actions.input(a).to_vec(),
                    )
                })
                .collect(),
            runs,
        })
    }
}

/// The abstractions of a pair of rows that differ only between samples, from one pass
/// (`ignore` first): each as its own build would give it, `build_s` the pass's time.
pub(super) fn shared_build<S, const N: usize, const M: usize>(
    exp: &Experiment,
    system: &S,
    problem: &Problem<N, M>,
    pair: SharedBuild,
    options: &RunOptions,
) -> Result<(Built, Built), RunError>
where
    S: ControlSystem<N, M>,
{
    let (ignore, avoid) = (&problem.rows[pair.ignore], &problem.rows[pair.avoid]);
    let label = format!("{} + {}", ignore.label, avoid.label);
    let bar = progress_bar(exp, &label, options.show_progress);
    let setup = RowSetup::new(avoid);
    stage(&bar, "abstraction: cells", setup.grid.num_cells() as u64);
    let started = Instant::now();
    let both = setup
        .growth_bound_both(system, avoid, &|n| bar.inc(n))
        .map_err(|source| RunError::Abstraction {
            experiment: exp.name.clone(),
            row: label.clone(),
            source,
        })?;
    let build_s = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let built = |abstraction, twin: &RowPlan<N, M>| Built {
        abstraction,
        build_s,
        sampled: None,
        shared_with: Some(twin.label.clone()),
        unproved_pairs: None,
    };
    Ok((built(both.ignore, avoid), built(both.avoid, ignore)))
}

/// One row through the pipeline: build, synthesize, check, simulate, finish; each stage
/// takes the previous one's value. `prebuilt` is the row's abstraction when a pass shared
/// with another row has built it already.
#[allow(clippy::too_many_arguments)]
pub(super) fn run_row<S, const N: usize, const M: usize>(
    exp: &Experiment,
    system: &S,
    problem: &Problem<N, M>,
    index: usize,
    plan: &RowPlan<N, M>,
    cost: &dyn CostModel<N, M>,
    options: &RunOptions,
    prebuilt: Option<Built>,
) -> Result<RowOutput, RunError>
where
    S: ControlSystem<N, M>,
{
    let ctx = RowContext {
        exp,
        system,
        problem,
        index,
        plan,
        cost,
        options,
        setup: RowSetup::new(plan),
        bar: progress_bar(exp, &plan.label, options.show_progress),
    };
    let built = match prebuilt {
        Some(built) => built,
        None => ctx.build()?,
    };
    let synthesized = ctx.synthesize(built);
    let checked = ctx.check(synthesized)?;
    let simulated = ctx.simulate(checked);
    ctx.finish(simulated)
}
