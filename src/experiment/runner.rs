//! Runs the rows of an experiment: abstraction, synthesis, results, one row after the other,
//! each written to disk as soon as it is finished.

use super::config::{ConfigError, CostConfig, SystemConfig, TuneConfig, fnv1a};
use super::controller_file::{SimulationHeader, load_controller, write_controller};
use super::finished::{FinishedError, FinishedRow, load_finished, write_finished};
use super::load::Experiment;
use super::model::{cost_model, pendulum};
use super::problem::{Problem, RowMethod, RowPlan};
use super::provenance::{
    Machine, Provenance, Seeds, git_commit, meminfo, now_utc, write_provenance,
};
use super::results::{
    RowResult, RowWitnesses, SampledSummary, write_atomic, write_rows_csv, write_rows_parquet,
    write_witnesses_csv,
};
use super::shard::{
    ExpectedRow, MergeError, ShardRecord, ShardRun, WorkUnit, collect, fragment_path, record_path,
    shards_dir, write_record,
};
use super::tables::{table_latex, table_markdown};
use super::tune::TuneOutcome;
use crate::abstraction::{
    Abstraction, AbstractionError, ActionId, ActionSet, BlockShape, BoundScope, GrowthBound,
    SampleStats, Sampled,
};
use crate::audit::{EscapeReport, ValidationOptions, Witness, audit_sampled, growth_bound_escapes};
use crate::cost::CostModel;
use crate::figures::{
    ControllerData, DrawnFigure, FigureError, FigureInput, FigureRow, Rect, Scene, ValueGrid,
    draw_all,
};
use crate::geometry::Hyperbox;
use crate::grid::{CellId, Grid};
use crate::safe_set::SafeSet;
use crate::simulate::{ClosedLoop, MonteCarlo, RecordedRun, RunOrigin, SimulationOptions, Starts};
use crate::spec::{AbstractSpec, BetweenSamples, ReachAvoid};
use crate::synthesis::{Solution, SynthesisOptions, worst_case_value_with_progress};
use crate::system::{ControlSystem, Vehicle};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::time::Instant;

const PROGRESS_TEMPLATE: &str = "{prefix:>24} {msg:<26} [{bar:30}] {pos}/{len} ({elapsed})";

#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Apply the experiment's `[quick]` overrides.
    pub quick: bool,
    /// Results go to `<out_dir>/<experiment>/`.
    pub out_dir: PathBuf,
    pub show_progress: bool,
    /// Run only these rows (1-based); all when `None`.
    pub rows: Option<Vec<usize>>,
    /// Reuse finished rows of a previous run (`rows.jsonl`) whose settings are unchanged.
    pub resume: bool,
    /// Run only this shard's rows and leave them for `--merge` (`None`: every row).
    pub shard: Option<ShardRun>,
}

impl From<FinishedError> for RunError {
    fn from(e: FinishedError) -> Self {
        RunError::Resume {
            path: e.path,
            line: e.line,
            message: e.message,
        }
    }
}

/// The fingerprint of a row: the crate version, the quick flag and every setting the row
/// uses (system, cost, audit, grid, spec, simulation and the row's own plan), so an edit to
/// one row reruns that row only and a code version change reruns everything.
fn row_key<const N: usize, const M: usize>(
    exp: &Experiment,
    problem: &Problem<N, M>,
    plan: &RowPlan<N, M>,
    quick: bool,
) -> String {
    // The plan holds the row's grid, specification and actions, overrides applied.
    let settings = format!(
        "{}|{quick}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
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

fn write_text(path: &std::path::Path, text: &str) -> std::io::Result<()> {
    write_atomic(path, |f| f.write_all(text.as_bytes()))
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
    #[error(
        "{file}: row `{row}` needs an estimated {:.1} GiB, more than the {:.1} GiB this machine \
         has available; use a coarser grid or fewer actions, or --force to run anyway",
        *needed as f64 / 1073741824.0,
        *available as f64 / 1073741824.0
    )]
    Memory {
        file: PathBuf,
        row: String,
        needed: u64,
        available: u64,
    },
    #[error(transparent)]
    Merge(#[from] MergeError),
    #[error("{path}, line {line}: cannot resume from this file: {message}")]
    Resume {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{experiment}: the timestep search failed: {source}")]
    Tune {
        experiment: String,
        source: super::tune::TuneError,
    },
    #[error("{experiment}: {source}")]
    Figure {
        experiment: String,
        source: FigureError,
    },
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Checks an experiment completely (every row) without running it; unless `force`, also
/// refuses a row whose estimated memory exceeds what the machine has available.
pub fn validate(exp: &Experiment, quick: bool, force: bool) -> Result<(), RunError> {
    match &exp.config.system {
        SystemConfig::Pendulum {
            g,
            l,
            jacobian_bound,
            ..
        } => {
            let problem = Problem::<2, 1>::new(exp, quick)?;
            if !force {
                check_memory(exp, &pendulum(*g, *l, *jacobian_bound), &problem)?;
            }
        }
        SystemConfig::Vehicle { .. } => {
            let problem = Problem::<3, 2>::new(exp, quick)?;
            if !force {
                check_memory(exp, &Vehicle, &problem)?;
            }
        }
    }
    Ok(())
}

/// An upper estimate of a row's peak memory in bytes. A growth-bound abstraction holds per
/// pair its successor block (`4 N` bytes) and the synthesis its counter (4 bytes); a
/// sampled one per pair a list offset and a counter (12 bytes), per transition the
/// successor id and its copy while chunks are merged (8 bytes). Both hold per transition a
/// predecessor entry, at most the LEB128 length of the largest pair id. Successors per pair
/// are bounded by the cells the growth-bound box of each action can span, which bounds a
/// sampled abstraction's too; a sampled row also holds the growth-bound abstraction of its
/// audit.
pub fn estimate_row_bytes<S, const N: usize, const M: usize>(
    system: &S,
    plan: &RowPlan<N, M>,
) -> u64
where
    S: ControlSystem<N, M>,
{
    let grid = plan.grid();
    let actions = plan.actions();
    let eta = grid.cell_size();
    let per_cell: f64 = GrowthBound::radii(system, &grid, &actions)
        .iter()
        .map(|r| {
            (0..N)
                .map(|i| ((2.0 * r[i] / eta[i]).ceil() + 1.0).min(f64::from(grid.counts()[i])))
                .product::<f64>()
        })
        .sum();
    let cells = grid.num_cells() as f64;
    let pairs = cells * actions.len() as f64;
    let transitions = cells * per_cell;
    let predecessor = (pairs.max(2.0).log2() / 7.0).ceil();
    let lists = pairs * 12.0 + transitions * (8.0 + predecessor);
    // A grid too long for two-byte block bounds keeps growth-bound successors in lists.
    let growth_bound = match BlockShape::of(&grid) {
        Some(_) => pairs * (4.0 * N as f64 + 4.0) + transitions * predecessor,
        None => lists,
    };
    let total = match plan.method {
        RowMethod::GrowthBound => growth_bound,
        RowMethod::Sampled { .. } => growth_bound + lists,
    };
    total as u64
}

fn check_memory<S, const N: usize, const M: usize>(
    exp: &Experiment,
    system: &S,
    problem: &Problem<N, M>,
) -> Result<(), RunError>
where
    S: ControlSystem<N, M>,
{
    let Some(available) = meminfo("MemAvailable") else {
        return Ok(()); // not Linux: nothing to compare with
    };
    for plan in &problem.rows {
        let needed = estimate_row_bytes(system, plan);
        if needed as f64 > 0.9 * available as f64 {
            return Err(RunError::Memory {
                file: exp.file.clone(),
                row: plan.label.clone(),
                needed,
                available,
            });
        }
    }
    Ok(())
}

/// What a run of an experiment produced.
#[derive(Clone, Debug)]
pub struct ExperimentOutput {
    pub rows: Vec<RowResult>,
    pub figures: Vec<DrawnFigure>,
    /// The timestep search of a `[tune]` section.
    pub tune: Option<TuneOutcome>,
}

/// Runs every row of an experiment and returns their results; `rows.csv` is rewritten after
/// each finished row, the figures are drawn once all rows are done.
pub fn run_experiment(
    exp: &Experiment,
    options: &RunOptions,
) -> Result<ExperimentOutput, RunError> {
    match &exp.config.system {
        SystemConfig::Pendulum {
            g,
            l,
            jacobian_bound,
            ..
        } => run_typed::<_, 2, 1>(exp, &pendulum(*g, *l, *jacobian_bound), options),
        SystemConfig::Vehicle { .. } => run_typed::<_, 3, 2>(exp, &Vehicle, options),
    }
}

/// Redraws an experiment's figures from the rows a previous run left in `rows.jsonl` and
/// its controller files, without running anything.
pub fn redraw_figures(
    exp: &Experiment,
    options: &RunOptions,
) -> Result<ExperimentOutput, RunError> {
    let dir = options.out_dir.join(&exp.name);
    let jsonl = dir.join("rows.jsonl");
    if !jsonl.exists() {
        return Err(RunError::Resume {
            path: jsonl,
            line: 0,
            message: "no finished rows: run the experiment first".into(),
        });
    }
    let finished = load_finished(&jsonl)?;
    let figures = match exp.config.system {
        SystemConfig::Pendulum { .. } => draw_figures(
            exp,
            &Problem::<2, 1>::new(exp, options.quick)?,
            &dir,
            &finished,
            options.quick,
        )?,
        SystemConfig::Vehicle { .. } => draw_figures(
            exp,
            &Problem::<3, 2>::new(exp, options.quick)?,
            &dir,
            &finished,
            options.quick,
        )?,
    };
    Ok(ExperimentOutput {
        rows: finished.into_iter().map(|f| f.result).collect(),
        figures,
        tune: exp.config.tune.as_ref().and_then(|_| read_tune(&dir)),
    })
}

/// The timestep search a previous `[tune]` run left in `dir/tune.json`, if any.
pub fn read_tune(dir: &std::path::Path) -> Option<TuneOutcome> {
    let text = std::fs::read_to_string(dir.join("tune.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// The plane (state dimensions 0 and 1) of a box.
fn plane<const N: usize>(b: &Hyperbox<N>) -> Rect {
    Rect {
        lower: [b.lower[0], b.lower[N.min(2) - 1]],
        upper: [b.upper[0], b.upper[N.min(2) - 1]],
    }
}

/// What the figures need of a state box and specification: the sets in the plane, axis
/// names, the cost unit.
fn scene<const N: usize>(exp: &Experiment, domain: &Hyperbox<N>, spec: &ReachAvoid<N>) -> Scene {
    let (axes, effort_unit) = match exp.config.system {
        SystemConfig::Pendulum { .. } => (["θ [rad]", "ω [rad/s]"], "rad²/s³"),
        SystemConfig::Vehicle { .. } => (["x [m]", "y [m]"], "(m/s)²·s"),
    };
    let cost = match exp.config.cost {
        CostConfig::Effort { .. } => format!("effort Σ u²τ [{effort_unit}]"),
        CostConfig::Time {} => "time [s]".to_string(),
    };
    Scene {
        domain: plane(domain),
        initial: plane(&spec.initial),
        targets: spec.targets.iter().map(plane).collect(),
        obstacles: spec.obstacles.iter().map(plane).collect(),
        axes: axes.map(String::from),
        cost,
    }
}

/// Reads back what a row's controller file says for the figures; `None` when the row has
/// no controller or its file is gone (then the figures that need it say so).
fn controller_data<const N: usize, const M: usize>(
    dir: &std::path::Path,
    result: &RowResult,
) -> Option<ControllerData> {
    let file = result.controller_file.as_ref()?;
    let loaded = load_controller::<N, M>(&dir.join(file)).ok()?;
    let mut cells_per_timestep = vec![0u64; loaded.actions.timesteps().len()];
    for a in loaded.controller.iter().flatten() {
        cells_per_timestep[loaded.actions.split(*a).1] += 1;
    }
    let value = (N == 2).then(|| {
        let counts = loaded.grid.counts();
        let lower = loaded.grid.domain().lower;
        let size = loaded.grid.cell_size();
        ValueGrid {
            counts: [counts[0] as usize, counts[N - 1] as usize],
            lower: [lower[0], lower[N - 1]],
            cell_size: [size[0], size[N - 1]],
            value: loaded.value.clone(),
        }
    });
    Some(ControllerData {
        cells_per_timestep,
        value,
    })
}

fn draw_figures<const N: usize, const M: usize>(
    exp: &Experiment,
    problem: &Problem<N, M>,
    dir: &std::path::Path,
    finished: &[FinishedRow],
    quick: bool,
) -> Result<Vec<DrawnFigure>, RunError> {
    if exp.config.figures.is_empty() {
        return Ok(Vec::new());
    }
    // Controller files are read only for the rows a figure reads them of: a sweep of 17
    // rows draws from rows.jsonl alone.
    let reads_controller = |label: &str| {
        exp.config
            .figures
            .iter()
            .any(|f| f.kind.reads_controller() && f.row.as_deref() == Some(label))
    };
    let row_scene = |label: &str| match problem.rows.iter().find(|p| p.label == label) {
        Some(plan) => scene(exp, &plan.domain, &plan.spec),
        None => scene(exp, &problem.domain, &problem.spec),
    };
    let input = FigureInput {
        scene: scene(exp, &problem.domain, &problem.spec),
        rows: finished
            .iter()
            .map(|f| FigureRow {
                result: &f.result,
                scene: row_scene(&f.result.row),
                runs: &f.runs,
                controller: reads_controller(&f.result.row)
                    .then(|| controller_data::<N, M>(dir, &f.result))
                    .flatten(),
            })
            .collect(),
        quick,
        tune: read_tune(dir),
    };
    draw_all(&input, &exp.config.figures, dir).map_err(|e| RunError::Figure {
        experiment: exp.name.clone(),
        source: e,
    })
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
    let previous = if options.resume {
        load_finished(&jsonl)?
    } else {
        Vec::new()
    };
    let keys: Vec<String> = problem
        .rows
        .iter()
        .map(|plan| row_key(exp, &problem, plan, options.quick))
        .collect();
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
        rows_finished: 0,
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
    for (index, plan) in problem.rows.iter().enumerate() {
        let key = &keys[index];
        let row = if let Some(done) = previous.iter().find(|f| &f.key == key) {
            // A resumed shard keeps only its own rows.
            if shard.is_some() && !given[index] {
                continue;
            }
            done.clone()
        } else if !given[index] {
            continue;
        } else {
            let row = run_row(exp, system, &problem, index, plan, cost.as_ref(), options)?;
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
        finished.push(row);
        provenance.finished = now_utc();
        provenance.rows_finished = finished.len();
        match &mut record {
            // A shard leaves its rows for the merge, nothing else.
            Some(r) => {
                write_finished(&jsonl, &finished).map_err(io_error(&jsonl))?;
                r.provenance = provenance.clone();
                let path = record_path(&dir, r.shard);
                write_record(&dir, r).map_err(io_error(&path))?;
            }
            None => write_results(&dir, exp, &finished, &provenance)?,
        }
    }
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
    let figures = draw_figures(exp, &problem, &dir, &finished, options.quick)?;
    Ok(ExperimentOutput {
        rows: finished.into_iter().map(|f| f.result).collect(),
        figures,
        tune: exp.config.tune.as_ref().and_then(|_| read_tune(&dir)),
    })
}

/// The seeds of a run's rows, for `run.json`.
fn seeds_of<const N: usize, const M: usize>(exp: &Experiment, problem: &Problem<N, M>) -> Seeds {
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

/// Every results file of an experiment from its finished rows (in the file's order):
/// rows.csv, rows.parquet, rows.jsonl, witnesses.csv, table.md, table.tex and run.json.
/// Rewritten after each row, so that an interrupted run loses no finished row.
fn write_results(
    dir: &std::path::Path,
    exp: &Experiment,
    finished: &[FinishedRow],
    provenance: &Provenance,
) -> Result<(), RunError> {
    let io_error = |path: &std::path::Path| {
        let path = path.to_path_buf();
        move |source| RunError::Io { path, source }
    };
    let results: Vec<RowResult> = finished.iter().map(|f| f.result.clone()).collect();
    let witnesses: Vec<RowWitnesses> = finished
        .iter()
        .filter_map(|f| f.witnesses.clone())
        .collect();
    let csv = dir.join("rows.csv");
    write_rows_csv(&csv, &results).map_err(io_error(&csv))?;
    let parquet = dir.join("rows.parquet");
    write_rows_parquet(&csv, &parquet).map_err(io_error(&parquet))?;
    let jsonl = dir.join("rows.jsonl");
    write_finished(&jsonl, finished).map_err(io_error(&jsonl))?;
    if !witnesses.is_empty() {
        let witnesses_csv = dir.join("witnesses.csv");
        write_witnesses_csv(&witnesses_csv, &witnesses).map_err(io_error(&witnesses_csv))?;
    }
    let title = &exp.config.title;
    let md = dir.join("table.md");
    write_text(&md, &table_markdown(title, &results)).map_err(io_error(&md))?;
    let tex = dir.join("table.tex");
    write_text(&tex, &table_latex(title, &results)).map_err(io_error(&tex))?;
    let run_json = dir.join("run.json");
    write_provenance(&run_json, provenance).map_err(io_error(&run_json))
}

/// Assembles an experiment's results from the shards of a sharded run (`--merge`): every
/// file a single run writes, figures included, with every shard's provenance in run.json.
pub fn merge_experiment(
    exp: &Experiment,
    options: &RunOptions,
) -> Result<ExperimentOutput, RunError> {
    match exp.config.system {
        SystemConfig::Pendulum { .. } => merge_typed::<2, 1>(exp, options),
        SystemConfig::Vehicle { .. } => merge_typed::<3, 2>(exp, options),
    }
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
            let tuned = super::tune::tuned_row(base, &problem.input_box, &outcome);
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
        rows_finished: finished.len(),
        machine: first.machine.clone(),
        shard: None,
        shards,
    };
    write_results(&dir, exp, &finished, &provenance)?;
    let figures = draw_figures(exp, &problem, &dir, &finished, options.quick)?;
    Ok(ExperimentOutput {
        rows: finished.into_iter().map(|f| f.result).collect(),
        figures,
        tune,
    })
}

/// The run's rows as units of work for [`ShardRun::plan`]: each row of each experiment,
/// except that an experiment with a timestep search is one unit (its tuned row needs the
/// search). The cost of a row is what its abstraction and audit grow with: cells x actions
/// x (1 + N for sampled rows), twice under `avoid` (the reach tube), three times with local
/// growth bounds; a search counts as its rows' cost once more.
pub fn work_units(experiments: &[Experiment], quick: bool) -> Result<Vec<WorkUnit>, RunError> {
    let mut units = Vec::new();
    for (e, exp) in experiments.iter().enumerate() {
        let costs = match exp.config.system {
            SystemConfig::Pendulum { .. } => row_costs(&Problem::<2, 1>::new(exp, quick)?),
            SystemConfig::Vehicle { .. } => row_costs(&Problem::<3, 2>::new(exp, quick)?),
        };
        if exp.config.tune.is_some() {
            units.push(WorkUnit {
                experiment: e,
                rows: (0..costs.len()).collect(),
                tune: true,
                cost: 2.0 * costs.iter().sum::<f64>(),
            });
        } else {
            units.extend(costs.iter().enumerate().map(|(r, &cost)| WorkUnit {
                experiment: e,
                rows: vec![r],
                tune: false,
                cost,
            }));
        }
    }
    Ok(units)
}

fn row_costs<const N: usize, const M: usize>(problem: &Problem<N, M>) -> Vec<f64> {
    problem
        .rows
        .iter()
        .map(|plan| {
            let pairs = plan.grid().num_cells() as f64 * plan.actions().len() as f64;
            let per_pair = match &plan.method {
                RowMethod::GrowthBound => 1.0,
                RowMethod::Sampled { builder, .. } => 1.0 + f64::from(builder.samples),
            };
            let avoid = match plan.between_samples {
                BetweenSamples::Avoid => 2.0,
                BetweenSamples::Ignore => 1.0,
            };
            let local = match plan.growth_bound {
                BoundScope::Local => 3.0,
                BoundScope::Global => 1.0,
            };
            pairs * per_pair * avoid * local
        })
        .collect()
}

/// What one finished row leaves behind: its result and, for sampled rows, counterexamples.
struct RowOutput {
    result: RowResult,
    witnesses: Vec<Witness>,
    /// `(timestep, input)` of every action, to write the witnesses.
    actions: Vec<(f64, Vec<f64>)>,
    runs: Vec<RecordedRun>,
}

/// Points a row's bar at a new stage: what it counts and how many there are.
/// `<out_dir>/<experiment>`, created if missing.
fn results_dir(out_dir: &std::path::Path, exp: &Experiment) -> Result<PathBuf, RunError> {
    let dir = out_dir.join(&exp.name);
    std::fs::create_dir_all(&dir).map_err(|source| RunError::Io {
        path: dir.clone(),
        source,
    })?;
    Ok(dir)
}

/// The row whose system, grid and specification a timestep search uses; the tuned row is
/// built from it, by the search and again by a merge.
fn tune_base<'a, const N: usize, const M: usize>(
    exp: &Experiment,
    problem: &'a Problem<N, M>,
    config: &TuneConfig,
) -> Result<&'a RowPlan<N, M>, RunError> {
    problem
        .rows
        .iter()
        .find(|r| r.label == config.row)
        .ok_or_else(|| {
            exp.invalid("tune.row", format!("no row is labelled `{}`", config.row))
                .into()
        })
}

/// A timestep search (`[tune]`, `tempo tune`) on `problem`: runs it, writes `tune.csv` and
/// `tune.json` in `dir`, and returns it with the row of the best set found.
fn search_timesteps<S, const N: usize, const M: usize>(
    exp: &Experiment,
    system: &S,
    problem: &Problem<N, M>,
    cost: &dyn CostModel<N, M>,
    config: &TuneConfig,
    dir: &std::path::Path,
    show_progress: bool,
) -> Result<(TuneOutcome, RowPlan<N, M>), RunError>
where
    S: ControlSystem<N, M>,
{
    let base = tune_base(exp, problem, config)?;
    let settings = super::tune::TuneSettings {
        budget: config.budget,
        candidates: config.candidates.clone(),
        search: config.search,
    };
    let bar = progress_bar(exp, "timestep search", show_progress);
    bar.set_style(
        ProgressStyle::with_template("{prefix} {spinner} {pos} sets evaluated: {msg}")
            .expect("a valid template"),
    );
    let outcome = super::tune::tune(system, base, &problem.input_box, cost, &settings, |e| {
        bar.inc(1);
        bar.set_message(format!(
            "{{{}}} x {} inputs: {}",
            e.label(),
            e.inputs_per_dim,
            e.guarantee
                .map_or("infeasible".into(), |g| format!("{g:.2}"))
        ));
    })
    .map_err(|source| RunError::Tune {
        experiment: exp.name.clone(),
        source,
    })?;
    bar.finish_and_clear();
    let io = |path: std::path::PathBuf| move |source| RunError::Io { path, source };
    let csv = dir.join("tune.csv");
    let table = super::tune::tune_csv(&outcome);
    write_atomic(&csv, |f| f.write_all(table.as_bytes())).map_err(io(csv.clone()))?;
    let json = dir.join("tune.json");
    let text = serde_json::to_string_pretty(&outcome).expect("an outcome serializes");
    write_atomic(&json, |f| f.write_all(text.as_bytes())).map_err(io(json.clone()))?;
    let row = super::tune::tuned_row(base, &problem.input_box, &outcome);
    Ok((outcome, row))
}

/// `tempo tune`: the timestep search of `config` on an experiment's row, its files written
/// to `out_dir/<experiment>`.
pub fn tune_experiment(
    exp: &Experiment,
    config: &TuneConfig,
    quick: bool,
    out_dir: &std::path::Path,
    show_progress: bool,
) -> Result<TuneOutcome, RunError> {
    fn typed<S: ControlSystem<N, M>, const N: usize, const M: usize>(
        exp: &Experiment,
        system: &S,
        config: &TuneConfig,
        quick: bool,
        out_dir: &std::path::Path,
        show_progress: bool,
    ) -> Result<TuneOutcome, RunError> {
        let problem = Problem::<N, M>::new(exp, quick)?;
        let cost = cost_model::<N, M>(&exp.config.cost);
        let dir = results_dir(out_dir, exp)?;
        let (outcome, _) = search_timesteps(
            exp,
            system,
            &problem,
            cost.as_ref(),
            config,
            &dir,
            show_progress,
        )?;
        Ok(outcome)
    }
    match &exp.config.system {
        SystemConfig::Pendulum {
            g,
            l,
            jacobian_bound,
            ..
        } => typed::<_, 2, 1>(
            exp,
            &pendulum(*g, *l, *jacobian_bound),
            config,
            quick,
            out_dir,
            show_progress,
        ),
        SystemConfig::Vehicle { .. } => {
            typed::<_, 3, 2>(exp, &Vehicle, config, quick, out_dir, show_progress)
        }
    }
}

fn stage(bar: &ProgressBar, what: &str, total: u64) {
    bar.set_message(what.to_string());
    bar.set_length(total);
    bar.set_position(0);
}

fn progress_bar(exp: &Experiment, plan_label: &str, show: bool) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(PROGRESS_TEMPLATE)
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(format!("{} [{}]", exp.name, plan_label));
    bar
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
    grid: Grid<N>,
    actions: ActionSet<M>,
    spec: AbstractSpec,
    /// Where trajectories must stay at every time: `Some` under `avoid`.
    safe: Option<SafeSet<N>>,
    bar: ProgressBar,
}

/// The abstraction a row's controller is synthesized on, and for sampled rows what the
/// audit needs of its build.
struct Built {
    abstraction: Abstraction,
    build_s: f64,
    sampled: Option<(Sampled, ValidationOptions, SampleStats)>,
}

/// [`Built`] with the worst-case value and controller.
struct Synthesized {
    built: Built,
    solution: Solution,
    synth_s: f64,
}

/// [`Synthesized`] with what the checks of the abstraction found: the sampled audit, or
/// the growth-bound soundness check.
struct Checked {
    synthesized: Synthesized,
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
        self.cost.abstract_cost(
            &self.grid.cell_box(cell),
            self.actions.input(action),
            self.actions.timestep(action),
        )
    }

    /// The growth-bound abstraction of the row under its between-samples specification.
    fn growth_bound(&self) -> Result<(Abstraction, f64), RunError> {
        stage(
            &self.bar,
            "abstraction: cells",
            self.grid.num_cells() as u64,
        );
        let started = Instant::now();
        GrowthBound {
            bound: self.plan.growth_bound,
            ..GrowthBound::new(self.plan.max_substep)
        }
        .build_within(
            self.system,
            &self.grid,
            &self.actions,
            self.safe.as_ref(),
            &|n| self.bar.inc(n),
        )
        .map(|a| (a, started.elapsed().as_secs_f64()))
        .map_err(|e| self.failed(e))
    }

    fn solve(&self, abs: &Abstraction) -> (Solution, f64) {
        stage(
            &self.bar,
            "synthesis: cells settled",
            self.grid.num_cells() as u64,
        );
        let started = Instant::now();
        let solution = worst_case_value_with_progress(
            abs,
            &self.spec,
            |c, a| self.transition_cost(c, a),
            SynthesisOptions::default(),
            &|n| self.bar.inc(n),
        );
        (solution, started.elapsed().as_secs_f64())
    }

    /// Stage 1: the abstraction, by the row's method.
    fn build(&self) -> Result<Built, RunError> {
        match &self.plan.method {
            RowMethod::GrowthBound => {
                let (abstraction, build_s) = self.growth_bound()?;
                Ok(Built {
                    abstraction,
                    build_s,
                    sampled: None,
                })
            }
            RowMethod::Sampled {
                builder,
                validation,
            } => {
                stage(&self.bar, "sampling: cells", self.grid.num_cells() as u64);
                let started = Instant::now();
                let (abstraction, stats) = builder
                    .build_within(
                        self.system,
                        &self.grid,
                        &self.actions,
                        self.safe.as_ref(),
                        &|n| self.bar.inc(n),
                    )
                    .map_err(|e| self.failed(e))?;
                Ok(Built {
                    abstraction,
                    build_s: started.elapsed().as_secs_f64(),
                    sampled: Some((*builder, *validation, stats)),
                })
            }
        }
    }

    /// Stage 2: the worst-case value and controller.
    fn synthesize(&self, built: Built) -> Synthesized {
        let (solution, synth_s) = self.solve(&built.abstraction);
        Synthesized {
            built,
            solution,
            synth_s,
        }
    }

    /// Stage 3: sampled rows are audited against the growth-bound abstraction with the same
    /// actions and specification and against fresh samples; growth-bound rows get the
    /// soundness check (sampled trajectories, integrated 10x finer, inside the successors).
    fn check(&self, synthesized: Synthesized) -> Result<Checked, RunError> {
        let Some((builder, validation, stats)) = &synthesized.built.sampled else {
            stage(&self.bar, "soundness check", 0);
            let a = &self.exp.config.audit;
            let escapes = growth_bound_escapes(
                self.system,
                &self.grid,
                &self.actions,
                &synthesized.built.abstraction,
                a.escape_pairs,
                a.escape_samples,
                self.plan.max_substep / 10.0,
                a.seed,
                self.safe.as_ref(),
            );
            return Ok(Checked {
                synthesized,
                sampled: None,
                escapes: Some(escapes),
                witnesses: Vec::new(),
            });
        };
        let (growth, gb_build_s) = self.growth_bound()?;
        let (gb_solution, _) = self.solve(&growth);
        stage(&self.bar, "audit", 0);
        let started = Instant::now();
        let mut audit = audit_sampled(
            self.system,
            &self.grid,
            &self.actions,
            builder,
            &synthesized.built.abstraction,
            stats,
            &growth,
            &self.spec,
            &|c, a| self.transition_cost(c, a),
            &synthesized.solution,
            validation,
            self.safe.as_ref(),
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
            gb_guarantee: gb_solution.guarantee(&self.spec),
            audit_s,
        };
        Ok(Checked {
            synthesized,
            sampled: Some(summary),
            escapes: None,
            witnesses,
        })
    }

    fn simulation_options(&self) -> SimulationOptions {
        let sim = &self.problem.simulation;
        SimulationOptions {
            substep: sim.substep_for(self.plan.max_substep),
            max_steps: sim.max_steps,
            between_samples: self.plan.between_samples,
        }
    }

    /// Stage 4: closed-loop Monte Carlo against the concrete ODE from I and over the
    /// controller's domain, transitions checked against the abstraction the controller was
    /// synthesized on.
    fn simulate(&self, checked: Checked) -> Simulated {
        let started = Instant::now();
        let s = &checked.synthesized;
        let guarantee = s.solution.guarantee(&self.spec);
        let sim = &self.problem.simulation;
        let closed_loop = ClosedLoop {
            system: self.system,
            grid: &self.grid,
            actions: &self.actions,
            controller: &s.solution.controller,
            value: &s.solution.value,
            spec: &self.plan.spec,
            cost: self.cost,
            abstraction: Some(&s.built.abstraction),
            options: self.simulation_options(),
        };
        let bar = &self.bar;
        let mc = guarantee.map(|_| {
            stage(bar, "closed loop from I: runs", sim.runs);
            closed_loop
                .monte_carlo_with_progress(Starts::Initial, sim.runs, sim.seed, &|n| bar.inc(n))
        });
        let has_domain = s.solution.controller.iter().any(Option::is_some);
        let stress = has_domain.then(|| {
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
            sampled,
            escapes,
            witnesses,
        } = checked;
        let Synthesized {
            built,
            solution,
            synth_s,
        } = synthesized;
        let guarantee = solution.guarantee(&self.spec);
        // Unpredicted transitions of the closed loop come first: they happened.
        let witnesses: Vec<Witness> = mc
            .iter()
            .chain(stress.iter())
            .flat_map(|m| m.unpredicted_witnesses.iter().cloned())
            .chain(witnesses)
            .collect();
        let controller_file = if guarantee.is_some() {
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
                &self.grid,
                &self.actions,
                &self.plan.spec,
                self.plan.between_samples,
                SimulationHeader {
                    substep: sim.substep,
                    max_steps: sim.max_steps,
                },
                &solution,
                guarantee,
            )
            .map_err(|source| RunError::Io {
                path: dir.join(&stem),
                source,
            })?;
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
            inputs: self.actions.inputs().len(),
            actions: self.actions.len(),
            cell_size: self.grid.cell_size().to_vec(),
            stats: built.abstraction.stats(),
            build_s: built.build_s,
            synth_s,
            domain_cells: solution.domain_size(),
            initial_cells: self.spec.initial.len(),
            target_cells: self.spec.num_targets(),
            obstacle_cells: self.spec.num_obstacles(),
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
            growth_bound: self.plan.growth_bound.name().into(),
        };
        Ok(RowOutput {
            result,
            witnesses,
            actions: self
                .actions
                .ids()
                .map(|a| (self.actions.timestep(a), self.actions.input(a).to_vec()))
                .collect(),
            runs,
        })
    }
}

/// One row through the pipeline: build, synthesize, check, simulate, finish; each stage
/// takes the previous one's value.
fn run_row<S, const N: usize, const M: usize>(
    exp: &Experiment,
    system: &S,
    problem: &Problem<N, M>,
    index: usize,
    plan: &RowPlan<N, M>,
    cost: &dyn CostModel<N, M>,
    options: &RunOptions,
) -> Result<RowOutput, RunError>
where
    S: ControlSystem<N, M>,
{
    let grid = plan.grid();
    let ctx = RowContext {
        exp,
        system,
        problem,
        index,
        plan,
        cost,
        options,
        actions: plan.actions(),
        spec: AbstractSpec::new(&grid, &plan.spec),
        safe: (plan.between_samples == BetweenSamples::Avoid)
            .then(|| plan.spec.safe_set(plan.domain)),
        bar: progress_bar(exp, &plan.label, options.show_progress),
        grid,
    };
    let built = ctx.build()?;
    let synthesized = ctx.synthesize(built);
    let checked = ctx.check(synthesized)?;
    let simulated = ctx.simulate(checked);
    ctx.finish(simulated)
}

/// Runs rerun with their trajectories kept, for the figures: the first run from the initial
/// set, then up to [`FAILED_RUNS_DRAWN`] failed runs (from the initial set first, then from
/// the domain). Each is the Monte Carlo run of the same index, so it shows what was counted.
fn recorded_runs<S, const N: usize, const M: usize>(
    closed_loop: &ClosedLoop<'_, S, N, M>,
    mc: Option<&MonteCarlo>,
    stress: Option<&MonteCarlo>,
    (initial_runs, stress_runs): (u64, u64),
    seed: u64,
) -> Vec<RecordedRun>
where
    S: ControlSystem<N, M>,
{
    let mut runs = Vec::new();
    let mut record = |origin, starts, k| {
        let batch = if starts == Starts::Initial {
            initial_runs
        } else {
            stress_runs
        };
        if let Some(run) = closed_loop.recorded_run(starts, batch, k, seed) {
            runs.push(RecordedRun::new(origin, k, run));
        }
    };
    let mut failed = 0;
    if let Some(m) = mc {
        record(RunOrigin::Initial, Starts::Initial, 0);
        // Runs from a point initial set are all the same run: one is enough.
        for &k in m.failing_runs.iter().filter(|&&k| k != 0) {
            if failed == FAILED_RUNS_DRAWN || closed_loop.spec.initial.is_point() {
                break;
            }
            record(RunOrigin::FailedFromInitial, Starts::Initial, k);
            failed += 1;
        }
    }
    if let Some(m) = stress {
        for &k in m.failing_runs.iter().take(FAILED_RUNS_DRAWN - failed) {
            record(RunOrigin::FailedFromDomain, Starts::Domain, k);
        }
    }
    runs
}

/// How many failed runs a row records for its figures.
const FAILED_RUNS_DRAWN: usize = 3;
