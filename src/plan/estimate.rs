//! What a row will cost before it runs: its peak memory (checked against the machine) and
//! its work (what shards are balanced by).

use super::dispatch::{SystemTask, with_system};
use super::load::Experiment;
use super::problem::{Problem, RowMethod, RowPlan};
use super::schema::ConfigError;
use super::shards::WorkUnit;
use super::sharing::shared_builds;
use crate::abstraction::{BlockShape, BoundScope, GrowthBound};
use crate::machine::meminfo;
use crate::spec::BetweenSamples;
use crate::system::ControlSystem;

/// An upper estimate of a row's peak memory in bytes. A growth-bound abstraction holds per
/// pair its successor block (`4 N` bytes) and the synthesis its counter (4 bytes); a
/// sampled one per pair a list offset and a counter (12 bytes), per transition the
/// successor id and its copy while chunks are merged (8 bytes). Both hold per transition a
/// predecessor entry, at most the LEB128 length of the largest pair id (unless the blocks
/// repeat along invariant dimensions, below). Successors per pair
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
    let radii = GrowthBound::radii(system, &grid, &actions);
    // The successor box is the radius grown by the reading's error.
    let z = system.uncertainty().measurement_error;
    let span = |r: &[f64; N], i: usize| {
        ((2.0 * (r[i] + z[i]) / eta[i]).ceil() + 1.0).min(f64::from(grid.counts()[i]))
    };
    let per_cell: f64 = radii
        .iter()
        .map(|r| (0..N).map(|i| span(r, i)).product::<f64>())
        .sum();
    // Where the blocks repeat along invariant dimensions the synthesis keeps per class of
    // cells a window per action (32 bytes) and its place in the lists of the classes it
    // covers (12 bytes each), per pair a slice counter besides its own (4 bytes), and
    // inverted lists for the odd pairs only, whose block is not their class's window:
    // 1.2% of the pairs on the reference vehicle, none on the aircraft; 2% are counted.
    let invariant = system.invariant_dims();
    let classes: f64 = (0..N)
        .filter(|&i| !invariant[i])
        .map(|i| f64::from(grid.counts()[i]))
        .product();
    let class_spans: f64 = radii
        .iter()
        .map(|r| {
            (0..N)
                .filter(|&i| !invariant[i])
                .map(|i| span(r, i))
                .product::<f64>()
        })
        .sum();
    let enumerated = classes * (actions.len() as f64 * 32.0 + class_spans * 12.0);
    let cells = grid.num_cells() as f64;
    // Per cell the synthesis keeps its value, action, flags and the obstacle prefix count,
    // and the checks after it as much again: about 40 bytes.
    let per_cell_arrays = cells * 40.0;
    let pairs = cells * actions.len() as f64;
    let transitions = cells * per_cell;
    let predecessor = (pairs.max(2.0).log2() / 7.0).ceil();
    let lists = pairs * 12.0 + transitions * (8.0 + predecessor);
    // A grid too long for two-byte block bounds keeps growth-bound successors in lists.
    let growth_bound = match BlockShape::of(&grid) {
        Some(_) if invariant.contains(&true) => {
            pairs * (4.0 * N as f64 + 8.0) + enumerated + 0.02 * transitions * predecessor
        }
        Some(_) => pairs * (4.0 * N as f64 + 4.0) + transitions * predecessor,
        None => lists,
    };
    let total = per_cell_arrays
        + match plan.method {
            RowMethod::GrowthBound => growth_bound,
            RowMethod::Sampled { .. } => growth_bound + lists,
        };
    total as u64
}

pub(super) fn check_memory<S, const N: usize, const M: usize>(
    exp: &Experiment,
    system: &S,
    problem: &Problem<N, M>,
) -> Result<(), ConfigError>
where
    S: ControlSystem<N, M>,
{
    let Some(available) = meminfo("MemAvailable") else {
        return Ok(()); // not Linux: nothing to compare with
    };
    for plan in &problem.rows {
        let needed = estimate_row_bytes(system, plan);
        if needed as f64 > 0.9 * available as f64 {
            return Err(ConfigError::TooLarge {
                file: exp.file.clone(),
                row: plan.label.clone(),
                needed,
                available,
            });
        }
    }
    Ok(())
}

/// What a row is and what it will cost, before it runs: what `tempo check` prints.
#[derive(Clone, Debug, PartialEq)]
pub struct RowSummary {
    pub label: String,
    /// `growth_bound` or `sampled (N = ..)`.
    pub method: String,
    pub timesteps: Vec<f64>,
    pub inputs: usize,
    pub actions: usize,
    pub cells: u64,
    pub cell_size: Vec<f64>,
    pub between_samples: &'static str,
    pub growth_bound: &'static str,
    pub max_substep: f64,
    /// `(axis, value)` of the sweep the row comes from.
    pub setting: Vec<(String, String)>,
    /// [`estimate_row_bytes`].
    pub bytes: u64,
    /// [`row_cost`]: what shards are balanced by.
    pub cost: f64,
    /// The row whose build pass this row shares ([`shared_builds`]), 0-based.
    pub shares_build_with: Option<usize>,
}

impl RowSummary {
    fn of<S, const N: usize, const M: usize>(system: &S, plan: &RowPlan<N, M>) -> Self
    where
        S: ControlSystem<N, M>,
    {
        let actions = plan.actions();
        Self {
            label: plan.label.clone(),
            method: match &plan.method {
                RowMethod::GrowthBound => "growth_bound".into(),
                RowMethod::Sampled { builder, .. } => format!("sampled (N = {})", builder.samples),
            },
            timesteps: plan.timesteps.clone(),
            inputs: actions.inputs().len(),
            actions: actions.len(),
            cells: plan.grid().num_cells() as u64,
            cell_size: plan.cell_size.to_vec(),
            between_samples: plan.between_samples.name(),
            growth_bound: plan.growth_bound.name(),
            max_substep: plan.max_substep,
            setting: plan.setting.clone(),
            bytes: estimate_row_bytes(system, plan),
            cost: row_cost(plan),
            shares_build_with: None,
        }
    }
}

/// Every row of an experiment (the file's rows, sweeps expanded, `--set` applied) with its
/// estimates, in the order a run takes them. A timestep search's tuned row is not among
/// them: it is known only once the search has run.
pub fn row_summaries(exp: &Experiment, quick: bool) -> Result<Vec<RowSummary>, ConfigError> {
    struct Summaries<'a> {
        exp: &'a Experiment,
        quick: bool,
    }
    impl SystemTask for Summaries<'_> {
        type Output = Result<Vec<RowSummary>, ConfigError>;
        fn run<S, const N: usize, const M: usize>(self, system: &S) -> Self::Output
        where
            S: ControlSystem<N, M>,
        {
            let problem = Problem::<N, M>::new(self.exp, self.quick)?;
            let mut rows: Vec<RowSummary> = problem
                .rows
                .iter()
                .map(|plan| RowSummary::of(system, plan))
                .collect();
            for pair in shared_builds(&problem.rows) {
                rows[pair.ignore].shares_build_with = Some(pair.avoid);
                rows[pair.avoid].shares_build_with = Some(pair.ignore);
            }
            Ok(rows)
        }
    }
    with_system(&exp.config.system, Summaries { exp, quick })
}

/// The run's rows as units of work for [`ShardRun::plan`]: each row of each experiment, or
/// each pair of rows that share a build pass, except that an experiment with a timestep
/// search is one unit (its tuned row needs the search), whose cost counts its rows' cost
/// once more.
///
/// [`ShardRun::plan`]: super::shards::ShardRun::plan
pub fn work_units(experiments: &[Experiment], quick: bool) -> Result<Vec<WorkUnit>, ConfigError> {
    let summaries: Vec<Vec<RowSummary>> = experiments
        .iter()
        .map(|exp| row_summaries(exp, quick))
        .collect::<Result<_, _>>()?;
    Ok(work_units_of(experiments, &summaries))
}

/// [`work_units`] from the experiments' row summaries, already computed.
pub fn work_units_of(experiments: &[Experiment], summaries: &[Vec<RowSummary>]) -> Vec<WorkUnit> {
    let mut units = Vec::new();
    for (e, (exp, rows)) in experiments.iter().zip(summaries).enumerate() {
        let costs: Vec<f64> = rows.iter().map(|r| r.cost).collect();
        if exp.config.tune.is_some() {
            units.push(WorkUnit {
                experiment: e,
                rows: (0..costs.len()).collect(),
                tune: true,
                cost: 2.0 * costs.iter().sum::<f64>(),
            });
        } else {
            // A pair that shares a pass goes to one shard whole, as one unit at its first
            // row; its cost stays the sum of both rows' (each still solves, checks and
            // simulates its own).
            for (r, row) in rows.iter().enumerate() {
                let (unit_rows, cost) = match row.shares_build_with {
                    Some(twin) if twin < r => continue,
                    Some(twin) => (vec![r, twin], costs[r] + costs[twin]),
                    None => (vec![r], costs[r]),
                };
                units.push(WorkUnit {
                    experiment: e,
                    rows: unit_rows,
                    tune: false,
                    cost,
                });
            }
        }
    }
    units
}

/// The cost of a row is what its abstraction and audit grow with: cells x actions x (1 + N
/// for sampled rows), twice under `avoid` (the reach tube), three times with local growth
/// bounds.
pub fn row_cost<const N: usize, const M: usize>(plan: &RowPlan<N, M>) -> f64 {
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
}
