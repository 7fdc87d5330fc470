//! `--merge`: an experiment's results assembled from the shards of a sharded run.

use super::error::RunError;
use super::experiment::{row_key, seeds_of};
use super::options::{RunOptions, results_dir};
use super::search::{tune_base, tuned_row};
use super::shards::{ExpectedRow, MergeError, collect};
use crate::output::figures::draw_figures;
use crate::output::provenance::Provenance;
use crate::output::tune::read_tune;
use crate::output::{ExperimentOutput, write_results};
use crate::plan::{Experiment, Problem, SystemTask, with_system};
use crate::system::ControlSystem;

/// Assembles an experiment's results from the shards of a sharded run (`--merge`): every
/// file a single run writes, figures included, with every shard's provenance in run.json.
pub fn merge_experiment(
    exp: &Experiment,
    options: &RunOptions,
) -> Result<ExperimentOutput, RunError> {
    struct Merge<'a> {
        exp: &'a Experiment,
        options: &'a RunOptions,
    }
    impl SystemTask for Merge<'_> {
        type Output = Result<ExperimentOutput, RunError>;
        fn run<S, const N: usize, const M: usize>(self, _: &S) -> Self::Output
        where
            S: ControlSystem<N, M>,
        {
            merge_typed::<N, M>(self.exp, self.options)
        }
    }
    with_system(&exp.config.system, Merge { exp, options })
}

fn merge_typed<const N: usize, const M: usize>(
    exp: &Experiment,
    options: &RunOptions,
) -> Result<ExperimentOutput, RunError> {
    let mut problem = Problem::<N, M>::new(exp, options.quick)?;
    let dir = results_dir(&options.out_dir, exp)?;
    let tune = match &exp.config.tune {
        Some(config) => {
            let outcome = read_tune(&dir).ok_or_else(|| MergeError::NoSearch {
                experiment: exp.name.clone(),
                path: dir.join("tune.json"),
            })?;
            let base = tune_base(exp, &problem, config)?;
            let tuned = tuned_row(base, &problem.input_box, &outcome);
            problem.rows.push(tuned);
            Some(outcome)
        }
        None => None,
    };
    let expected: Vec<ExpectedRow> = problem
        .rows
        .iter()
        .map(|plan| ExpectedRow {
            key: row_key(exp, &problem, plan, options.quick),
            label: plan.label.clone(),
        })
        .collect();
    let (finished, records) = collect(&exp.name, &dir, options.quick, &expected)?;
    let shards: Vec<Provenance> = records.into_iter().map(|r| r.provenance).collect();
    let first = shards.first().expect("a merge has at least one shard");
    let provenance = Provenance {
        crate_version: env!("CARGO_PKG_VERSION").into(),
        git_commit: first.git_commit.clone(),
        experiment: exp.name.clone(),
        experiment_file: exp.file.display().to_string(),
        experiment_hash: format!("{:016x}", exp.hash),
        overrides: exp.overrides.clone(),
        quick: options.quick,
        threads: first.threads,
        seeds: seeds_of(exp, &problem),
        started: shards.iter().map(|p| p.started.clone()).min().expect("one"),
        finished: shards
            .iter()
            .map(|p| p.finished.clone())
            .max()
            .expect("one"),
        rows_total: expected.len(),
        rows_finished: finished.len(),
        interrupted: None,
        machine: first.machine.clone(),
        shard: None,
        shards,
    };
    write_results(&dir, &exp.config.title, &finished, &provenance)?;
    crate::output::provenance::provenance_closed();
    let figures = draw_figures(exp, &problem, &dir, &finished, options.quick)?;
    Ok(ExperimentOutput {
        rows: finished.into_iter().map(|f| f.result).collect(),
        figures,
        tune,
    })
}
