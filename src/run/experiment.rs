//! Runs the rows of an experiment one after the other, each written to disk as soon as it is
//! finished; resumes and shards.

use super::error::RunError;
use super::options::{RunOptions, results_dir};
use super::search::search_timesteps;
use super::shards::{ShardRecord, fragment_path, record_path, shards_dir, write_record};
use super::stages::{Built, run_row, shared_build};
use crate::machine::{Machine, meminfo};
use crate::output::ExperimentOutput;
use crate::output::controller_file::remove_orphan_controllers;
use crate::output::figures::draw_figures;
use crate::output::finished::{FinishedRow, load_finished, write_finished};
use crate::output::provenance::{
    Provenance, Seeds, git_commit, now_utc, provenance_closed, write_provenance,
};
use crate::output::rows::RowWitnesses;
use crate::output::tune::read_tune;
use crate::output::write_results;
use crate::plan::estimate::estimate_row_bytes;
use crate::plan::models::cost_model;
use crate::plan::schema::fnv1a;
use crate::plan::sharing::{SharedBuild, shared_builds};
use crate::plan::{Experiment, Problem, RowMethod, RowPlan, SystemTask, with_system};
use crate::spec::BetweenSamples;
use crate::system::ControlSystem;

/// The fingerprint of a row: the crate version, the quick flag and every setting the row
/// uses (system, cost, audit, grid, spec, simulation and the row's own plan), so an edit to
/// one row reruns that row only and a code version change reruns everything.
pub(super) fn row_key<const N: usize, const M: usize>(
    exp: &Experiment,
    problem: &Problem<N, M>,
    plan: &RowPlan<N, M>,
    quick: bool,
) -> String {
    // The plan holds the row's grid, specification and actions, overrides applied.
    let settings = format!(
        "{}|{ROW_RECORD}|{quick}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
        env!("CARGO_PKG_VERSION"),
        exp.config.system,
        exp.config.cost,
        exp.config.audit,
        problem.input_box,
        problem.simulation,
        plan,
    );
    // What the checks of a row measure is part of its numbers too: growth-bound rows under
    // `avoid` also check sampled fine paths against the safe set.
    let checks = match (&plan.method, plan.between_samples) {
        (RowMethod::GrowthBound, BetweenSamples::Avoid) => "|checks: escapes, fine paths",
        _ => "",
    };
    format!("{:016x}", fnv1a(format!("{settings}{checks}").as_bytes()))
}

/// What a finished row records, counted up when it records more: a row kept from an earlier
/// record lacks the newer fields (the initial cells it covers, the seconds of its checks), so
/// `--resume` and `--rows` rerun it instead.
const ROW_RECORD: u32 = 2;

/// Runs every row of an experiment and returns their results; `rows.csv` is rewritten after
/// each finished row, the figures are drawn once all rows are done.
pub fn run_experiment(
    exp: &Experiment,
    options: &RunOptions,
) -> Result<ExperimentOutput, RunError> {
    struct Run<'a> {
        exp: &'a Experiment,
        options: &'a RunOptions,
    }
    impl SystemTask for Run<'_> {
        type Output = Result<ExperimentOutput, RunError>;
        fn run<S, const N: usize, const M: usize>(self, system: &S) -> Self::Output
        where
            S: ControlSystem<N, M>,
        {
            run_typed(self.exp, system, self.options)
        }
    }
    with_system(&exp.config.system, Run { exp, options })
}

fn run_typed<S, const N: usize, const M: usize>(
    exp: &Experiment,
    system: &S,
    options: &RunOptions,
) -> Result<ExperimentOutput, RunError>
where
    S: ControlSystem<N, M>,
{
    let mut problem = Problem::<N, M>::new(exp, options.quick)?;
    if let Some(check) = &problem.flow_check {
        let (names, _) = exp.config.system.state_names();
        eprintln!("{}: {}", exp.name, check.summary(&names));
    }
    let cost = cost_model::<N, M>(&exp.config.cost);
    let dir = results_dir(&options.out_dir, exp)?;
    let shard = options.shard.as_ref();
    // The rows this process runs: the shard's, or those --rows keeps (counted from 1).
    let kept = |i: usize| {
        options
            .rows
            .as_ref()
            .is_none_or(|keep| keep.contains(&(i + 1)))
    };
    let mut given: Vec<bool> = (0..problem.rows.len())
        .map(|i| match shard {
            Some(s) => s.rows.contains(&i),
            None => kept(i),
        })
        .collect();
    // The run starts with the timestep search, when there is one (in a sharded run, in the
    // shard that has it).
    let started = now_utc();
    if let Some(config) = &exp.config.tune
        && shard.is_none_or(|s| s.tune)
    {
        let (_, tuned) = search_timesteps(
            exp,
            system,
            &problem,
            cost.as_ref(),
            config,
            &dir,
            options.show_progress,
        )?;
        // The tuned row is the last: in a shard it goes with the search, else --rows
        // counts it like any other.
        given.push(shard.is_some() || kept(problem.rows.len()));
        problem.rows.push(tuned);
    }
    let io_error = |path: &std::path::Path| {
        let path = path.to_path_buf();
        move |source| RunError::Io { path, source }
    };
    let jsonl = match shard {
        Some(s) => {
            let folder = shards_dir(&dir);
            std::fs::create_dir_all(&folder).map_err(io_error(&folder))?;
            fragment_path(&dir, s.shard)
        }
        None => dir.join("rows.jsonl"),
    };
    // `--rows` merges into the rows of the earlier run: it reads them like `--resume`.
    let merging = shard.is_none() && options.rows.is_some();
    let previous = if options.resume || merging {
        load_finished(&jsonl)?
    } else {
        Vec::new()
    };
    let keys: Vec<String> = problem
        .rows
        .iter()
        .map(|plan| row_key(exp, &problem, plan, options.quick))
        .collect();
    // The finished rows this run keeps: under `--resume` every row whose settings are
    // unchanged, under `--rows` also the rows it was not asked to run (a shard keeps only its
    // own). They are written before any row runs, so an interruption cannot lose them.
    let kept_row = |i: usize| -> Option<&FinishedRow> {
        let reusable = if shard.is_some() {
            options.resume && given[i]
        } else {
            options.resume || (merging && !given[i])
        };
        reusable
            .then(|| previous.iter().find(|f| f.key == keys[i]))
            .flatten()
    };
    let mut provenance = Provenance {
        crate_version: env!("CARGO_PKG_VERSION").into(),
        git_commit: git_commit(
            exp.file.parent().unwrap_or(std::path::Path::new(".")),
            &options.out_dir,
        ),
        experiment: exp.name.clone(),
        experiment_file: exp.file.display().to_string(),
        experiment_hash: format!("{:016x}", exp.hash),
        overrides: exp.overrides.clone(),
        quick: options.quick,
        threads: rayon::current_num_threads(),
        seeds: seeds_of(exp, &problem),
        started: started.clone(),
        finished: now_utc(),
        rows_total: (0..keys.len())
            .filter(|&i| given[i] || kept_row(i).is_some())
            .count(),
        rows_finished: 0,
        interrupted: None,
        machine: Machine::this(),
        shard: shard.map(|s| s.shard.to_string()),
        shards: Vec::new(),
    };
    // A shard records what it was given before it starts, so that the merge sees it.
    let mut record = shard.map(|s| ShardRecord {
        shard: s.shard,
        quick: options.quick,
        keys: (0..keys.len())
            .filter(|&i| given[i])
            .map(|i| keys[i].clone())
            .collect(),
        labels: (0..keys.len())
            .filter(|&i| given[i])
            .map(|i| problem.rows[i].label.clone())
            .collect(),
        complete: false,
        provenance: provenance.clone(),
    });
    if let Some(r) = &record {
        let path = record_path(&dir, r.shard);
        write_record(&dir, r).map_err(io_error(&path))?;
    }
    let mut finished: Vec<FinishedRow> = Vec::with_capacity(problem.rows.len());
    let mut finished_rows: Vec<usize> = Vec::with_capacity(problem.rows.len());
    for (index, plan) in problem.rows.iter().enumerate() {
        if let Some(done) = kept_row(index) {
            finished_rows.push(index);
            finished.push(done.clone());
        } else if merging && !given[index] && !previous.is_empty() {
            eprintln!(
                "{}: row {} `{}` is not kept: its earlier result was for other settings or \
                 is missing (run it with --rows {})",
                exp.name,
                index + 1,
                plan.label,
                index + 1
            );
        }
    }
    provenance.rows_finished = finished.len();
    let write_all = |finished: &[FinishedRow],
                     provenance: &Provenance,
                     record: &mut Option<ShardRecord>|
     -> Result<(), RunError> {
        match record {
            // A shard leaves its rows for the merge, nothing else.
            Some(r) => {
                write_finished(&jsonl, finished).map_err(io_error(&jsonl))?;
                r.provenance = provenance.clone();
                let path = record_path(&dir, r.shard);
                write_record(&dir, r).map_err(io_error(&path))
            }
            None => Ok(write_results(
                &dir,
                &exp.config.title,
                finished,
                provenance,
            )?),
        }
    };
    if !finished.is_empty() {
        write_all(&finished, &provenance, &mut record)?;
    } else if record.is_none() {
        // Nothing to keep: run.json alone says a run has started, and how many rows it has.
        let path = dir.join("run.json");
        write_provenance(&path, &provenance).map_err(io_error(&path))?;
    }
    // Rows of a shared pass run one after the other, the second right after the first, so
    // that only one extra abstraction is held at a time; the results keep the file's order.
    let to_run = |i: usize| given[i] && kept_row(i).is_none();
    let shared = if options.share_builds {
        shared_passes(exp, system, &problem, &to_run)
    } else {
        Vec::new()
    };
    let mut order = Vec::with_capacity(problem.rows.len());
    for index in 0..problem.rows.len() {
        if shared
            .iter()
            .any(|p| p.first() != index && p.twin_of(index).is_some())
        {
            continue; // runs right after its pair's first row
        }
        order.push(index);
        if let Some(twin) = shared.iter().find_map(|p| p.twin_of(index)) {
            order.push(twin);
        }
    }
    let mut prebuilt: Option<(usize, Built)> = None;
    for index in order {
        let plan = &problem.rows[index];
        let key = &keys[index];
        if !to_run(index) {
            continue;
        }
        let row_started = std::time::Instant::now();
        let row = {
            let built = match prebuilt.take() {
                Some((row, built)) if row == index => Some(built),
                _ => match shared.iter().find(|p| p.first() == index) {
                    Some(&pair) => {
                        let (ignore, avoid) = shared_build(exp, system, &problem, pair, options)?;
                        let (own, twin) = if index == pair.ignore {
                            (ignore, avoid)
                        } else {
                            (avoid, ignore)
                        };
                        let other = pair.twin_of(index).expect("the pair's first row");
                        prebuilt = Some((other, twin));
                        Some(own)
                    }
                    None => None,
                },
            };
            let row = run_row(
                exp,
                system,
                &problem,
                index,
                plan,
                cost.as_ref(),
                options,
                built,
            )?;
            let has_witnesses = !row.witnesses.is_empty() || row.result.sampled.is_some();
            FinishedRow {
                key: key.clone(),
                runs: row.runs,
                witnesses: has_witnesses.then(|| RowWitnesses {
                    experiment: row.result.experiment.clone(),
                    row: row.result.row.clone(),
                    witnesses: row.witnesses,
                    actions: row.actions,
                }),
                result: row.result,
            }
        };
        let at = finished_rows.partition_point(|&r| r < index);
        finished_rows.insert(at, index);
        finished.insert(at, row);
        provenance.finished = now_utc();
        provenance.rows_finished = finished.len();
        write_all(&finished, &provenance, &mut record)?;
        if options.show_progress {
            eprintln!(
                "{} [{}]: finished in {:.1} s ({} of {} rows done)",
                exp.name,
                plan.label,
                row_started.elapsed().as_secs_f64(),
                provenance.rows_finished,
                provenance.rows_total
            );
        }
    }
    provenance_closed();
    if let Some(r) = &mut record {
        write_finished(&jsonl, &finished).map_err(io_error(&jsonl))?;
        r.complete = true;
        r.provenance = provenance;
        let path = record_path(&dir, r.shard);
        write_record(&dir, r).map_err(io_error(&path))?;
        return Ok(ExperimentOutput {
            rows: finished.into_iter().map(|f| f.result).collect(),
            figures: Vec::new(),
            tune: None,
        });
    }
    remove_orphan_controllers(&dir, &finished).map_err(io_error(&dir))?;
    let figures = draw_figures(exp, &problem, &dir, &finished, options.quick)?;
    Ok(ExperimentOutput {
        rows: finished.into_iter().map(|f| f.result).collect(),
        figures,
        tune: exp.config.tune.as_ref().and_then(|_| read_tune(&dir)),
    })
}

/// The pairs of rows this run builds in one pass each: both rows still to run, and both
/// abstractions with one row's synthesis within the memory the machine has now. A pair
/// that would not fit is built row by row, with a message.
fn shared_passes<S, const N: usize, const M: usize>(
    exp: &Experiment,
    system: &S,
    problem: &Problem<N, M>,
    to_run: &dyn Fn(usize) -> bool,
) -> Vec<SharedBuild>
where
    S: ControlSystem<N, M>,
{
    let available = meminfo("MemAvailable");
    shared_builds(&problem.rows)
        .into_iter()
        .filter(|p| to_run(p.ignore) && to_run(p.avoid))
        .filter(|p| {
            let Some(available) = available else {
                return true; // not Linux: nothing to compare with
            };
            let (a, b) = (&problem.rows[p.ignore], &problem.rows[p.avoid]);
            let needed = estimate_row_bytes(system, a) + estimate_row_bytes(system, b);
            let fits = needed as f64 <= 0.9 * available as f64;
            if !fits {
                eprintln!(
                    "{}: rows `{}` and `{}` are built one by one: one pass for both would need \
                     up to {:.1} GiB, and {:.1} GiB are available",
                    exp.name,
                    a.label,
                    b.label,
                    needed as f64 / GIB,
                    available as f64 / GIB
                );
            }
            fits
        })
        .collect()
}

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// The seeds of a run's rows, for `run.json`.
pub(super) fn seeds_of<const N: usize, const M: usize>(
    exp: &Experiment,
    problem: &Problem<N, M>,
) -> Seeds {
    Seeds {
        simulation: problem.simulation.seed,
        audit: exp.config.audit.seed,
        sampled_rows: problem
            .rows
            .iter()
            .filter_map(|r| match &r.method {
                RowMethod::Sampled {
                    builder,
                    validation,
                } => Some((r.label.clone(), builder.seed, validation.seed)),
                RowMethod::GrowthBound => None,
            })
            .collect(),
    }
}
