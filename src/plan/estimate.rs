//! What a row will cost before it runs: its peak memory (checked against the machine) and
//! its work (what shards are balanced by).

use super::dispatch::{SystemTask, with_system};
use super::kind_cells::KindCells;
use super::load::Experiment;
use super::problem::{Problem, RowMethod, RowPlan};
use super::sampled_pairs::sampled_pairs;
use super::schema::ConfigError;
use super::shards::WorkUnit;
use super::sharing::shared_builds;
use crate::abstraction::{BlockShape, BoundScope, GrowthBound};
use crate::integrate::IntegrationMethod;
use crate::machine::meminfo;
use crate::spec::{BetweenSamples, SetCellCounts};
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
    let widths = successor_widths(system, &grid, &actions);
    let spans = cells_met(&widths, &grid, |s| s.ceil() + 1.0);
    let per_cell: f64 = spans.iter().map(|s| s.iter().product::<f64>()).sum();
    // Where the blocks repeat along invariant dimensions the synthesis keeps per class of
    // cells a window per action (32 bytes) and its place in the lists of the classes it
    // covers (12 bytes each), per pair a slice counter besides its own (4 bytes), and
    // inverted lists for the odd pairs only, whose block is not their class's window:
    // 1.2% of the pairs on the reference vehicle, none on the aircraft; 2% are counted,
    // each with the mean successors of a pair as a seeded sample of the pairs finds them
    // (unavailable pairs have none: the most a box can span, or its mean over every pair
    // as if all were available, counted the aircraft's 48-action row at 14 and 12.8 GiB
    // against its 8.1 GiB peak).
    let invariant = system.invariant_dims();
    let classes = class_count(system, &grid);
    // Sampled, not bounded: a window exists only for an action some cell of its class may
    // use, and a box that spans many classes is the one that leaves X.
    let sample = invariant
        .contains(&true)
        .then(|| sampled_pairs(system, plan));
    let enumerated = sample.map_or(0.0, |s| {
        classes * actions.len() as f64 * (32.0 + s.classes_covered * 12.0)
    });
    let cells = grid.num_cells() as f64;
    // Per cell the synthesis keeps its value, action, flags and the obstacle prefix count,
    // and the checks after it as much again: about 40 bytes.
    let per_cell_arrays = cells * 40.0;
    let pairs = cells * actions.len() as f64;
    let transitions = cells * per_cell;
    let predecessor = (pairs.max(2.0).log2() / 7.0).ceil();
    let lists = pairs * 12.0 + transitions * (8.0 + predecessor);
    // A grid too long for two-byte block bounds keeps growth-bound successors in lists.
    let blocks = BlockShape::of(&grid);
    let growth_bound = match (blocks, sample) {
        (Some(_), Some(sample)) => {
            let built = pairs * sample.successors;
            pairs * (4.0 * N as f64 + 8.0) + enumerated + 0.02 * built * predecessor
        }
        (Some(_), None) => pairs * (4.0 * N as f64 + 4.0) + transitions * predecessor,
        (None, _) => lists,
    };
    let total = per_cell_arrays
        + match plan.method {
            RowMethod::GrowthBound => growth_bound,
            RowMethod::Sampled { .. } => growth_bound + lists,
        };
    total as u64
}

/// An upper estimate of a row's transitions: per cell and action the cells its
/// growth-bound box can span (a sampled abstraction's are fewer).
pub fn estimate_transitions<S, const N: usize, const M: usize>(
    system: &S,
    plan: &RowPlan<N, M>,
) -> f64
where
    S: ControlSystem<N, M>,
{
    let grid = plan.grid();
    let widths = successor_widths(system, &grid, &plan.actions());
    let per_cell: f64 = cells_met(&widths, &grid, |s| s.ceil() + 1.0)
        .iter()
        .map(|s| s.iter().product::<f64>())
        .sum();
    grid.num_cells() as f64 * per_cell
}

/// Per action, `cells(s)` of the width `s` of its successor box along each dimension (the
/// cells the box meets: at most `ceil(s) + 1`, on average `s + 1`), at most the grid's
/// count.
fn cells_met<const N: usize>(
    widths: &[[f64; N]],
    grid: &crate::grid::Grid<N>,
    cells: impl Fn(f64) -> f64,
) -> Vec<[f64; N]> {
    widths
        .iter()
        .map(|s| std::array::from_fn(|i| cells(s[i]).min(f64::from(grid.counts()[i]))))
        .collect()
}

/// Per action, the width in cells of its growth-bound successor box (the radius grown by
/// the reading's error) along each dimension.
fn successor_widths<S, const N: usize, const M: usize>(
    system: &S,
    grid: &crate::grid::Grid<N>,
    actions: &crate::abstraction::ActionSet<M>,
) -> Vec<[f64; N]>
where
    S: ControlSystem<N, M>,
{
    let eta = grid.cell_size();
    let z = system.uncertainty().measurement_error;
    GrowthBound::radii(system, grid, actions)
        .iter()
        .map(|r| std::array::from_fn(|i| 2.0 * (r[i] + z[i]) / eta[i]))
        .collect()
}

/// A row's estimated wall-clock seconds per stage on the reference machine (2 cores):
/// each stage's work (below) over a throughput fitted to the committed results.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageSeconds {
    pub build: f64,
    pub synthesis: f64,
    /// The soundness check (growth bound) or the audit and certificate (sampled).
    pub check: f64,
    pub monte_carlo: f64,
}

impl StageSeconds {
    pub fn total(&self) -> f64 {
        self.build + self.synthesis + self.check + self.monte_carlo
    }
}

/// Seconds per unit of work of each stage on the reference machine (2 cores, AMD EPYC),
/// fitted by `scripts/estimate-vs-actual.py` to the committed results (the median of
/// measured over estimated seconds near 1 for each stage); the soundness check of
/// growth-bound rows, which those results do not time, to quick runs of the pendulum and
/// the vehicle. Systems whose field costs far more per evaluation than these two run
/// longer than estimated.
mod throughput {
    /// Growth-bound build, per (cell, action) pair (placing its block), times 2 under
    /// `avoid` and 3 with local bounds.
    pub const BUILD_PER_PAIR: f64 = 3.2e-8;
    /// Growth-bound build, per RK4 substep of a class trace: one per class of cells along
    /// the invariant dimensions (every cell where there are none) and action.
    pub const BUILD_PER_TRACE_STEP: f64 = 8.0e-8;
    /// Sampled build, per sample of a system with an exact flow (one evaluation per
    /// sample and timestep).
    pub const SAMPLE_EXACT: f64 = 1.6e-8;
    /// Sampled build, per RK4 substep of a sample of a system integrated numerically.
    pub const SAMPLE_RK4_STEP: f64 = 2.5e-8;
    /// Audit of a sampled row, per substep of a validation sample (the certificate's own
    /// samples, drawn on the controller's pairs, included in the fit).
    pub const AUDIT_PER_SAMPLE_STEP: f64 = 6.0e-8;
    /// Validated build, per operation of the field's Taylor tape and substep of a class
    /// trace (one per class of cells and input: an input's timesteps share it): the
    /// centre's order-12 interval expansion, the start box's a-priori enclosures and the
    /// bounds over their region. Fitted to `tempo bench`'s validated builds: 4.4e-6 on the
    /// reference vehicle, 4.0e-6 on SCOTS's aircraft; the pendulum's (2 states) took half.
    pub const VALIDATED_PER_OP_STEP: f64 = 4.4e-6;
    /// Synthesis, per estimated transition.
    pub const SYNTHESIS_PER_TRANSITION: f64 = 2.2e-9;
    /// Soundness check of a growth-bound row, per fine RK4 step of its sampled starts.
    pub const CHECK_PER_STEP: f64 = 6.0e-8;
    /// Monte Carlo, per run and fine substep per second of simulated time.
    pub const MONTE_CARLO_PER_RUN_RATE: f64 = 1.1e-7;
}

/// [`StageSeconds`] of a row.
pub fn estimate_seconds<S, const N: usize, const M: usize>(
    system: &S,
    plan: &RowPlan<N, M>,
    simulation: &super::problem::SimulationPlan,
    audit: &super::schema::AuditConfig,
) -> StageSeconds
where
    S: ControlSystem<N, M>,
{
    let grid = plan.grid();
    let actions = plan.actions();
    let pairs = grid.num_cells() as f64 * actions.len() as f64;
    let longest = plan.timesteps.iter().copied().fold(0.0, f64::max);
    let steps = (longest / plan.max_substep).ceil().max(1.0);
    let traces = class_count(system, &grid) * actions.len() as f64;
    let inputs = actions.inputs().len() as f64;
    let growth_bound_build = row_cost_factor(plan)
        * (pairs * throughput::BUILD_PER_PAIR + traces * steps * throughput::BUILD_PER_TRACE_STEP)
        + validated_seconds(system, plan, class_count(system, &grid) * inputs, steps);
    let transitions = estimate_transitions(system, plan);
    let synthesis = transitions * throughput::SYNTHESIS_PER_TRANSITION;
    let (build, check) = match &plan.method {
        RowMethod::GrowthBound => (
            growth_bound_build,
            (audit.escape_pairs * audit.escape_samples) as f64
                * 10.0
                * steps
                * throughput::CHECK_PER_STEP,
        ),
        RowMethod::Sampled {
            builder,
            validation,
        } => {
            // A system with a closed-form flow evaluates it once per sample and timestep.
            let u = actions.input(crate::abstraction::ActionId(0)).to_owned();
            let exact = system
                .exact_pass(&system.input_terms(&u), &plan.timesteps)
                .is_some();
            let per_sample = if exact {
                throughput::SAMPLE_EXACT
            } else {
                steps * throughput::SAMPLE_RK4_STEP
            };
            let sampled = pairs * f64::from(builder.samples) * per_sample;
            let validated = f64::from(validation.random_pairs)
                * f64::from(validation.samples)
                * steps
                * throughput::AUDIT_PER_SAMPLE_STEP;
            // The audit builds and solves the growth-bound abstraction with the same actions.
            (sampled, growth_bound_build + synthesis + validated)
        }
    };
    let rate = 1.0 / simulation.substep_for(plan.max_substep);
    let runs = (simulation.runs + simulation.stress_runs) as f64;
    StageSeconds {
        build,
        synthesis,
        check,
        monte_carlo: runs * rate * throughput::MONTE_CARLO_PER_RUN_RATE,
    }
}

/// The classes of cells along the invariant dimensions (every cell where there are none):
/// one trace per class and action serves all its cells.
fn class_count<S, const N: usize, const M: usize>(system: &S, grid: &crate::grid::Grid<N>) -> f64
where
    S: ControlSystem<N, M>,
{
    let invariant = system.invariant_dims();
    (0..N)
        .filter(|&i| !invariant[i])
        .map(|i| f64::from(grid.counts()[i]))
        .product()
}

/// What the interval Taylor work of a validated build adds to the pairs' (0 for an RK4
/// row): per class trace of an input, substep and operation of the field's tape. It is per
/// class, not per cell: 7 times the RK4 build on the reference vehicle (2,601 cells a
/// class), 41-45 times on SCOTS's aircraft (335), hundreds on the pendulum (1).
fn validated_seconds<S, const N: usize, const M: usize>(
    system: &S,
    plan: &RowPlan<N, M>,
    traces: f64,
    steps: f64,
) -> f64
where
    S: ControlSystem<N, M>,
{
    if plan.integration != IntegrationMethod::Validated {
        return 0.0;
    }
    let operations = system.taylor_tape().map_or(0, |t| t.operations()) as f64;
    traces * steps * operations * throughput::VALIDATED_PER_OP_STEP
}

/// What a growth-bound pair costs beyond the plain build: the reach tube under `avoid`, the
/// tube bounds of local growth bounds.
fn row_cost_factor<const N: usize, const M: usize>(plan: &RowPlan<N, M>) -> f64 {
    let avoid = match plan.between_samples {
        BetweenSamples::Avoid => 2.0,
        BetweenSamples::Ignore => 1.0,
    };
    let local = match plan.growth_bound {
        BoundScope::Local => 3.0,
        BoundScope::Global | BoundScope::Given => 1.0,
    };
    avoid * local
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
    /// `growth_bound`, `growth_bound (validated)` or `sampled (N = ..)`.
    pub method: String,
    pub timesteps: Vec<f64>,
    pub inputs: usize,
    pub actions: usize,
    pub cells: u64,
    /// The grid's actual cell size (at most the requested one).
    pub cell_size: Vec<f64>,
    /// The cell size the file asks for.
    pub requested_cell_size: Vec<f64>,
    /// The cells of I, of each target and of each obstacle on the row's grid.
    pub set_cells: SetCellCounts,
    /// A validated row's cells of each target where the grid's edge tolerance, which it
    /// does not grant, would count more: `(counted, under the tolerance)`.
    pub exact_targets_short: Vec<(usize, usize)>,
    pub between_samples: &'static str,
    pub growth_bound: &'static str,
    pub max_substep: f64,
    /// `(axis, value)` of the sweep the row comes from.
    pub setting: Vec<(String, String)>,
    /// [`estimate_row_bytes`].
    pub bytes: u64,
    /// [`row_cost`]: what shards are balanced by.
    pub cost: f64,
    /// [`estimate_seconds`].
    pub seconds: StageSeconds,
    /// The row whose build pass this row shares ([`shared_builds`]), 0-based.
    pub shares_build_with: Option<usize>,
    /// A safety row's safe cells, a temporal-logic row's label cells.
    pub kind_cells: KindCells,
}

impl RowSummary {
    fn of<S, const N: usize, const M: usize>(
        system: &S,
        plan: &RowPlan<N, M>,
        simulation: &super::problem::SimulationPlan,
        audit: &super::schema::AuditConfig,
    ) -> Self
    where
        S: ControlSystem<N, M>,
    {
        let actions = plan.actions();
        let grid = plan.grid();
        // A validated row's cells are counted exactly: its own counts are those.
        let validated = plan.integration == IntegrationMethod::Validated;
        let set_cells = SetCellCounts::new(&grid, &plan.spec, &plan.measurement_error, validated);
        Self {
            label: plan.label.clone(),
            method: match &plan.method {
                RowMethod::GrowthBound => match plan.integration {
                    IntegrationMethod::Rk4 => "growth_bound".into(),
                    IntegrationMethod::Validated => "growth_bound (validated)".into(),
                },
                RowMethod::Sampled { builder, .. } => format!("sampled (N = {})", builder.samples),
            },
            timesteps: plan.timesteps.clone(),
            inputs: actions.inputs().len(),
            actions: actions.len(),
            cells: grid.num_cells() as u64,
            cell_size: grid.cell_size().to_vec(),
            requested_cell_size: plan.cell_size.to_vec(),
            exact_targets_short: if validated {
                let tolerant =
                    SetCellCounts::new(&grid, &plan.spec, &plan.measurement_error, false);
                set_cells
                    .targets
                    .iter()
                    .copied()
                    .zip(tolerant.targets)
                    .collect()
            } else {
                Vec::new()
            },
            set_cells,
            between_samples: plan.between_samples.name(),
            // A row on the file's matrix says what its check found: `tempo check` warns
            // before anything runs.
            growth_bound: plan.growth_bound_label(),
            max_substep: plan.max_substep,
            setting: plan.setting.clone(),
            bytes: estimate_row_bytes(system, plan),
            cost: row_cost(plan),
            seconds: estimate_seconds(system, plan, simulation, audit),
            shares_build_with: None,
            kind_cells: KindCells::of(plan, &grid),
        }
    }
}

impl RowSummary {
    /// What is likely wrong with the row before it runs: a set that covers no cell, a
    /// target far smaller than I, a grid whose cells differ from the size asked for.
    pub fn warnings(&self) -> Vec<String> {
        let mut out = self.kind_cells.warnings();
        let sets = &self.set_cells;
        if sets.initial == 0 {
            out.push("I covers no cell: there is nothing to start from".to_string());
        }
        let target_cells: usize = sets.targets.iter().sum();
        for (k, &n) in sets.targets.iter().enumerate() {
            if n == 0 {
                out.push(format!(
                    "target {} holds no whole cell (cells are {} wide): no state can be \
                     proved to reach it{}",
                    k + 1,
                    list(&self.cell_size),
                    if target_cells == 0 {
                        ", and every row is infeasible"
                    } else {
                        ""
                    }
                ));
            }
        }
        for (k, &(counted, tolerated)) in self.exact_targets_short.iter().enumerate() {
            if counted < tolerated {
                out.push(format!(
                    "target {} holds {counted} cells in this validated row, {tolerated} in an \
                     RK4 one: some cells stick out of it by a rounding error (a grid edge, or \
                     an edge grown by z, just past one of its faces), which a validated row \
                     does not forgive; a target wider by a fraction of a cell keeps them",
                    k + 1
                ));
            }
        }
        if target_cells > 0 && 10 * target_cells < sets.initial {
            out.push(format!(
                "F has {target_cells} cells, fewer than a tenth of I's {}: most of the \
                 uncertainty of the start must be removed on the way",
                sets.initial
            ));
        }
        for (k, &n) in sets.obstacles.iter().enumerate() {
            if n == 0 {
                out.push(format!(
                    "obstacle {} covers no cell: it lies outside X or its inequalities hold \
                     nowhere in it",
                    k + 1
                ));
            }
        }
        for (i, (&actual, &asked)) in self
            .cell_size
            .iter()
            .zip(&self.requested_cell_size)
            .enumerate()
        {
            if (actual - asked).abs() > 0.1 * asked {
                out.push(format!(
                    "cells are {} wide in dimension {}, not the {asked} asked for: the \
                     state box's width there holds a whole number of cells",
                    short(actual),
                    i + 1
                ));
            }
        }
        out
    }
}

fn list(v: &[f64]) -> String {
    v.iter().map(|&x| short(x)).collect::<Vec<_>>().join(" x ")
}

fn short(v: f64) -> String {
    crate::display::significant(v, 12)
}

/// Every row of an experiment (the file's rows, sweeps expanded, `--set` applied) with its
/// estimates, in the order a run takes them. A timestep search's tuned row is not among
/// them: it is known only once the search has run.
pub fn row_summaries(exp: &Experiment, quick: bool) -> Result<Vec<RowSummary>, ConfigError> {
    experiment_summary(exp, quick).map(|(rows, _)| rows)
}

/// [`row_summaries`], and how the file's closed-form flow was checked, where it gives one
/// (a line for `tempo check`).
pub fn experiment_summary(
    exp: &Experiment,
    quick: bool,
) -> Result<(Vec<RowSummary>, Option<String>), ConfigError> {
    struct Summaries<'a> {
        exp: &'a Experiment,
        quick: bool,
    }
    impl SystemTask for Summaries<'_> {
        type Output = Result<(Vec<RowSummary>, Option<String>), ConfigError>;
        fn run<S, const N: usize, const M: usize>(self, system: &S) -> Self::Output
        where
            S: ControlSystem<N, M>,
        {
            let problem = Problem::<N, M>::new(self.exp, self.quick)?;
            let mut rows: Vec<RowSummary> = problem
                .rows
                .iter()
                .map(|plan| {
                    RowSummary::of(system, plan, &problem.simulation, &self.exp.config.audit)
                })
                .collect();
            for pair in shared_builds(&problem.rows) {
                rows[pair.ignore].shares_build_with = Some(pair.avoid);
                rows[pair.avoid].shares_build_with = Some(pair.ignore);
            }
            let (names, _) = self.exp.config.system.state_names();
            let flow = problem.flow_check.as_ref().map(|c| c.summary(&names));
            Ok((rows, flow))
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
    pairs * per_pair * row_cost_factor(plan)
}
