//! Runs the rows of an experiment: abstraction, synthesis, results, one row after the other,
//! each written to disk as soon as it is finished.

use super::config::{ConfigError, CostConfig, Experiment, JacobianBoundConfig, SystemConfig};
use super::problem::{Problem, RowPlan};
use super::results::{RowResult, write_rows_csv};
use crate::abstraction::{AbstractionBuilder, AbstractionError, GrowthBound};
use crate::cost::{CostModel, Effort, Time};
use crate::spec::AbstractSpec;
use crate::synthesis::{SynthesisOptions, worst_case_value};
use crate::system::{ControlSystem, JacobianBound, Pendulum, Vehicle};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::time::Instant;

const PROGRESS_TEMPLATE: &str = "{prefix:>24} {msg:<12} [{bar:30}] {pos}/{len} cells ({elapsed})";

#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Apply the experiment's `[quick]` overrides.
    pub quick: bool,
    /// Results go to `<out_dir>/<experiment>/`.
    pub out_dir: PathBuf,
    pub show_progress: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("{experiment}, row {row}: {source}")]
    Abstraction {
        experiment: String,
        row: String,
        source: AbstractionError,
    },
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Checks an experiment completely (every row) without running it.
pub fn validate(exp: &Experiment, quick: bool) -> Result<(), ConfigError> {
    match exp.dimensions() {
        (2, 1) => Problem::<2, 1>::new(exp, quick).map(|_| ()),
        (3, 2) => Problem::<3, 2>::new(exp, quick).map(|_| ()),
        _ => unreachable!("every system has a dimension pair listed here"),
    }
}

/// Runs every row of an experiment and returns their results; `rows.csv` is rewritten after
/// each finished row.
pub fn run_experiment(exp: &Experiment, options: &RunOptions) -> Result<Vec<RowResult>, RunError> {
    match &exp.config.system {
        SystemConfig::Pendulum {
            g,
            l,
            jacobian_bound,
        } => {
            let mut p = Pendulum::new(*g, *l);
            p.bound = match jacobian_bound {
                JacobianBoundConfig::Exact => JacobianBound::Exact,
                JacobianBoundConfig::Transposed => JacobianBound::Transposed,
            };
            run_typed::<_, 2, 1>(exp, &p, options)
        }
        SystemConfig::Vehicle {} => run_typed::<_, 3, 2>(exp, &Vehicle, options),
    }
}

fn cost_model<const N: usize, const M: usize>(c: &CostConfig) -> Box<dyn CostModel<N, M>> {
    match *c {
        CostConfig::Effort { epsilon } => Box::new(Effort { epsilon }),
        CostConfig::Time {} => Box::new(Time),
    }
}

fn run_typed<S, const N: usize, const M: usize>(
    exp: &Experiment,
    system: &S,
    options: &RunOptions,
) -> Result<Vec<RowResult>, RunError>
where
    S: ControlSystem<N, M>,
{
    let problem = Problem::<N, M>::new(exp, options.quick)?;
    let cost = cost_model::<N, M>(&exp.config.cost);
    let dir = options.out_dir.join(&exp.name);
    std::fs::create_dir_all(&dir).map_err(|source| RunError::Io {
        path: dir.clone(),
        source,
    })?;
    let csv = dir.join("rows.csv");
    let mut results = Vec::with_capacity(problem.rows.len());
    for plan in &problem.rows {
        let row = run_row(exp, system, &problem, plan, cost.as_ref(), options)?;
        results.push(row);
        write_rows_csv(&csv, &results).map_err(|source| RunError::Io {
            path: csv.clone(),
            source,
        })?;
    }
    Ok(results)
}

fn run_row<S, const N: usize, const M: usize>(
    exp: &Experiment,
    system: &S,
    problem: &Problem<N, M>,
    plan: &RowPlan<M>,
    cost: &dyn CostModel<N, M>,
    options: &RunOptions,
) -> Result<RowResult, RunError>
where
    S: ControlSystem<N, M>,
{
    let grid = problem.grid();
    let actions = problem.actions(plan);
    let bar = if options.show_progress {
        let bar = ProgressBar::new(grid.num_cells() as u64);
        bar.set_style(
            ProgressStyle::with_template(PROGRESS_TEMPLATE)
                .expect("a valid template")
                .progress_chars("=> "),
        );
        bar.set_prefix(format!("{} [{}]", exp.name, plan.label));
        bar.set_message("abstraction");
        bar
    } else {
        ProgressBar::hidden()
    };
    let builder = GrowthBound {
        max_substep: problem.max_substep,
    };
    let started = Instant::now();
    let abstraction = builder
        .build(system, &grid, &actions, &|n| bar.inc(n))
        .map_err(|source| RunError::Abstraction {
            experiment: exp.name.clone(),
            row: plan.label.clone(),
            source,
        })?;
    let build_s = started.elapsed().as_secs_f64();
    bar.set_message("synthesis");
    let spec = AbstractSpec::new(&grid, &problem.spec);
    let started = Instant::now();
    let solution = worst_case_value(
        &abstraction,
        &spec,
        |cell, action| {
            cost.abstract_cost(
                &grid.cell_box(cell),
                actions.input(action),
                actions.timestep(action),
            )
        },
        SynthesisOptions::default(),
    );
    let synth_s = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    Ok(RowResult {
        experiment: exp.name.clone(),
        row: plan.label.clone(),
        method: "growth_bound",
        timesteps: plan.timesteps.clone(),
        inputs: actions.inputs().len(),
        actions: actions.len(),
        cell_size: grid.cell_size().to_vec(),
        stats: abstraction.stats(),
        build_s,
        synth_s,
        domain_cells: solution.domain_size(),
        initial_cells: spec.initial.len(),
        target_cells: spec.num_targets(),
        obstacle_cells: spec.num_obstacles(),
        guarantee: solution.guarantee(&spec),
        paper: plan.paper.clone(),
        quick: options.quick,
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_progress_template_is_valid() {
        assert!(indicatif::ProgressStyle::with_template(super::PROGRESS_TEMPLATE).is_ok());
    }
}
