//! Experiment files (`experiments/*.toml`): what they may say, and the checks they pass before
//! any work is done. Every error names the file and the key.

use crate::abstraction::BoundScope;
pub use crate::figures::config::{FigureConfig, FigureKind};
use crate::integrate::IntegrationMethod;
pub use crate::row_result::PaperValue;
use serde::Deserialize;
use std::path::PathBuf;

pub use super::system_config::{ODE_INPUTS, ODE_STATES, OdeSystem, SystemConfig};

/// An experiment file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Short name, used for the results folder. Defaults to the file stem.
    pub name: Option<String>,
    pub title: String,
    /// Whether `reproduce` runs this experiment (a table of the paper, or a benchmark of the
    /// field it puts beside them).
    #[serde(default)]
    pub paper: bool,
    /// Text for the report, after the experiment's tables: what the numbers mean.
    pub notes: Option<String>,
    pub system: SystemConfig,
    pub state: StateConfig,
    pub input: InputConfig,
    pub integration: IntegrationConfig,
    pub spec: SpecConfig,
    pub cost: CostConfig,
    #[serde(default)]
    pub method: MethodConfig,
    /// Settings of sampled rows (required when a row is sampled).
    pub sampling: Option<SamplingConfig>,
    /// Closed-loop Monte Carlo of every row's controller.
    #[serde(default)]
    pub simulation: SimulationConfig,
    /// The growth-bound soundness check run on every growth-bound row.
    #[serde(default)]
    pub audit: AuditConfig,
    #[serde(default)]
    pub quick: QuickConfig,
    /// The report's summary of how the row groups fare across the settings of a sweep.
    pub sensitivity: Option<SensitivityConfig>,
    /// A search for the timestep set with the lowest guarantee (`tempo tune`), run before
    /// the rows; its best set is run as one more row.
    pub tune: Option<TuneConfig>,
    pub rows: Vec<RowConfig>,
    /// Figures drawn from the finished rows, written beside the tables.
    #[serde(default)]
    pub figures: Vec<FigureConfig>,
}

/// What a `[tune]` section searches.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuneConfig {
    /// The label of the row whose system, grid, specification and growth bound are used.
    pub row: String,
    /// At most this many actions per set.
    pub budget: usize,
    /// The candidate timesteps [s].
    pub candidates: Vec<f64>,
    /// `"greedy"` (forward selection, the default) or `"exhaustive"`.
    #[serde(default = "greedy")]
    pub search: crate::tune_result::Search,
}

fn greedy() -> crate::tune_result::Search {
    crate::tune_result::Search::Greedy
}

/// How the report compares row groups across the settings of their sweeps.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensitivityConfig {
    /// Axes whose values are choices within one setting (an input grid, say): a setting is
    /// one value of every other axis, and each group counts with its best row over these.
    #[serde(default)]
    pub within: Vec<String>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateConfig {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub cell_size: Vec<f64>,
    /// `"box"` (the default): cells cut from the box's lower corner; `"scots"`: cell
    /// centres at SCOTS's grid points, the multiples of the cell size in `[lower, upper]`.
    #[serde(default)]
    pub grid: super::scots_grid::GridPlacement,
    /// States that wrap, each with its period, which must be the box along it:
    /// `{ theta = [-3.141592653589793, 3.141592653589793] }`.
    #[serde(default)]
    pub periodic: std::collections::BTreeMap<String, Vec<f64>>,
}

impl StateConfig {
    /// The box the file's cells tile: `lower` and `upper`, or under `grid = "scots"` the
    /// box around SCOTS's points (as given where it holds none: the plan refuses it).
    pub fn cell_box(&self) -> (Vec<f64>, Vec<f64>) {
        self.grid
            .cells_box(&self.lower, &self.upper, &self.cell_size)
            .unwrap_or_else(|_| (self.lower.clone(), self.upper.clone()))
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputConfig {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegrationConfig {
    /// Longest RK4 substep [s].
    pub max_substep: f64,
    /// How growth-bound rows integrate: `rk4` or `validated` (sampled rows always RK4).
    #[serde(default)]
    pub method: IntegrationMethod,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxConfig {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    /// Inequalities over the states that cut the box down: `["v * sin(gamma) >= -0.91"]`.
    #[serde(default, rename = "where")]
    pub conditions: Vec<String>,
}

/// A deterministic automaton over the labels, as a table: state `q` reading a letter takes
/// the first transition from `q` whose guard the letter satisfies.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AutomatonConfig {
    pub states: usize,
    #[serde(default)]
    pub initial: usize,
    pub accepting: Vec<usize>,
    pub transitions: Vec<TransitionConfig>,
    /// Labels no trajectory may enter: every transition on them must fail for good (and
    /// under `avoid` they are obstacles between samples).
    #[serde(default)]
    pub never: Vec<String>,
}

/// One transition of an [`AutomatonConfig`]: `on` is a guard over the labels (`&`, `|`, `!`
/// on names, `true`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransitionConfig {
    pub from: usize,
    pub on: String,
    pub to: usize,
}

/// A named region of a temporal-logic specification: a union of boxes.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelConfig {
    pub name: String,
    pub boxes: Vec<BoxConfig>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecConfig {
    /// The state dimensions the boxes below constrain, in order; the others are free (the
    /// whole state range). Defaults to every dimension.
    pub constrains: Option<Vec<usize>>,
    /// What the controller is asked to do: `"reach_avoid"` (the default), `"safety"` (stay
    /// in `safe` forever), `"reach_and_stay"` (reach a target, then stay in it) or `"ltl"`
    /// (satisfy `formula` over the `labels`).
    #[serde(default)]
    pub kind: crate::objective::SpecKind,
    pub initial: BoxConfig,
    #[serde(default)]
    pub targets: Vec<BoxConfig>,
    #[serde(default)]
    pub obstacles: Vec<BoxConfig>,
    /// A safety specification's safe set; the state box when there is none.
    #[serde(default)]
    pub safe: Vec<BoxConfig>,
    /// Which safe action a safety controller takes where several keep the state safe:
    /// `"longest"` timestep (the default) or `"shortest"`.
    pub prefer: Option<crate::objective::Preference>,
    /// A co-safe formula over the labels' names: `"G(!wall) & F(a & F(b))"`.
    pub formula: Option<String>,
    /// An automaton given as a table, for what the formula's fragment cannot say (instead
    /// of `formula`).
    pub automaton: Option<AutomatonConfig>,
    /// The named regions the formula speaks of.
    #[serde(default)]
    pub labels: Vec<LabelConfig>,
    /// What holds between sampling instants: `"avoid"` (the default: no trajectory meets an
    /// obstacle or leaves X at any time) or `"ignore"` (sampling instants only, the paper's
    /// text). A row may override it.
    pub between_samples: Option<crate::spec::BetweenSamples>,
}

#[derive(Clone, Debug, Deserialize, serde::Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum CostConfig {
    /// `|u|^2 tau + epsilon`.
    Effort { epsilon: f64 },
    /// `tau`.
    Time {},
}

/// The default method of the rows.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodConfig {
    pub kind: MethodKind,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MethodKind {
    /// The sound abstraction of Reissig et al.
    #[default]
    GrowthBound,
    /// The data-driven abstraction of the paper, section V-D.
    Sampled,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PolicyConfig {
    /// A sample that leaves the state box makes the action unavailable.
    #[default]
    Conservative,
    /// Samples that leave the state box are dropped.
    Ignore,
}

/// Settings of sampled rows; a row may override `samples`, `seed` and `policy`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplingConfig {
    /// `N`: uniform samples per cell and input.
    pub samples: Option<u32>,
    pub seed: Option<u64>,
    #[serde(default)]
    pub policy: PolicyConfig,
    /// Also simulate the centre and corners of every cell.
    #[serde(default)]
    pub corners: bool,
    /// `M`: fresh samples per validated pair.
    #[serde(default = "default_validation_samples")]
    pub validation_samples: u32,
    /// Random available pairs validated (the controller's pairs are validated as well).
    #[serde(default = "default_validation_pairs")]
    pub validation_pairs: u32,
    /// Seed of the validation samples; defaults to a value derived from the build seed.
    pub validation_seed: Option<u64>,
    /// Counterexamples written per row.
    #[serde(default = "default_max_witnesses")]
    pub max_witnesses: usize,
    /// Confidence of the probabilistic certificate of the controller.
    #[serde(default = "default_pac_confidence")]
    pub pac_confidence: f64,
    /// The bound on the probability that a run from I leaves the predictions the report
    /// asks the sample budget for.
    #[serde(default = "default_pac_target")]
    pub pac_target: f64,
    /// Fresh samples per controller pair reachable from I drawn for the certificate, on top
    /// of `validation_samples`.
    #[serde(default = "default_pac_samples")]
    pub pac_samples: u32,
}

fn default_pac_samples() -> u32 {
    10_000
}

fn default_pac_confidence() -> f64 {
    0.95
}

fn default_pac_target() -> f64 {
    0.05
}

fn default_validation_samples() -> u32 {
    100
}

fn default_validation_pairs() -> u32 {
    20_000
}

fn default_max_witnesses() -> usize {
    1_000
}

/// Sampled trajectories against the successors of growth-bound rows.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AuditConfig {
    /// Random available (cell, action) pairs checked.
    #[serde(default = "default_escape_pairs")]
    pub escape_pairs: usize,
    /// Start states per pair (the cell's corners first).
    #[serde(default = "default_escape_samples")]
    pub escape_samples: usize,
    #[serde(default = "default_seed")]
    pub seed: u64,
}

impl Default for AuditConfig {
    fn default() -> Self {
        Self {
            escape_pairs: default_escape_pairs(),
            escape_samples: default_escape_samples(),
            seed: default_seed(),
        }
    }
}

fn default_escape_pairs() -> usize {
    2_000
}

fn default_escape_samples() -> usize {
    40
}

/// Closed-loop Monte Carlo settings.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationConfig {
    /// Runs from the initial set (feasible rows).
    #[serde(default = "default_runs")]
    pub runs: u64,
    /// Runs from the whole controller domain.
    #[serde(default = "default_runs")]
    pub stress_runs: u64,
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// RK4 substep of the concrete simulation [s]; defaults to a tenth of the row's
    /// abstraction substep.
    pub substep: Option<f64>,
    /// Sampling instants after which a run counts as a step-limit failure.
    #[serde(default = "default_max_steps")]
    pub max_steps: u32,
    /// Safety and reach-and-stay: the sampling instants a run must stay in the set for (after
    /// it arrives, for reach-and-stay) to count as a success.
    #[serde(default = "default_horizon")]
    pub horizon: u32,
}

impl Default for SimulationConfig {
    fn default() -> Self {
        Self {
            runs: default_runs(),
            stress_runs: default_runs(),
            seed: default_seed(),
            substep: None,
            max_steps: default_max_steps(),
            horizon: default_horizon(),
        }
    }
}

fn default_runs() -> u64 {
    10_000
}

fn default_seed() -> u64 {
    1
}

fn default_max_steps() -> u32 {
    100_000
}

/// Sampling instants a safety or reach-and-stay run stays in its set, unless the file says.
pub const DEFAULT_HORIZON: u32 = 100;

fn default_horizon() -> u32 {
    DEFAULT_HORIZON
}

/// Overrides for `--quick`: coarser settings that exercise every stage fast.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuickConfig {
    pub cell_size: Option<Vec<f64>>,
    pub max_substep: Option<f64>,
    /// Caps `N` of sampled rows.
    pub max_samples: Option<u32>,
    /// Caps the validation of sampled rows.
    pub validation_samples: Option<u32>,
    pub validation_pairs: Option<u32>,
    /// Caps the certificate's fresh samples per pair.
    pub pac_samples: Option<u32>,
    /// Monte Carlo runs (from the initial set and over the domain).
    pub runs: Option<u64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RowConfig {
    /// Defaults to the timesteps joined by ", ".
    pub label: Option<String>,
    /// Rows of one group are the same abstraction under different settings (a sweep's
    /// rows, say); the sensitivity summary counts per group. Defaults to the label.
    pub group: Option<String>,
    pub timesteps: Vec<f64>,
    /// Input grid by step (points `centre + k step`), one entry per input dimension.
    pub input_step: Option<Vec<f64>>,
    /// Input grid by count (midpoints of `count` equal cells), one entry per input dimension.
    pub input_count: Option<Vec<u32>>,
    /// Input grid by value: one list per input dimension, the grid is their product.
    pub inputs: Option<Vec<Vec<f64>>>,
    /// Overrides of the file's `[state]` for this row.
    pub state: Option<StateOverride>,
    /// Overrides of the file's `[integration]` for this row (`max_substep` is a shorthand).
    pub integration: Option<IntegrationOverride>,
    /// Overrides of the file's `[spec]` boxes and between-samples option for this row.
    pub spec: Option<SpecOverride>,
    /// The value the paper prints for this row.
    pub paper: Option<PaperValue>,
    /// Overrides `[method] kind` for this row.
    pub method: Option<MethodKind>,
    /// Overrides `[integration] max_substep` for this row.
    pub max_substep: Option<f64>,
    /// Sampled rows: override `[sampling]`.
    pub samples: Option<u32>,
    pub seed: Option<u64>,
    pub policy: Option<PolicyConfig>,
    /// Overrides `[spec] between_samples` for this row.
    pub between_samples: Option<crate::spec::BetweenSamples>,
    /// Overrides `[system] growth_bound` for this row.
    pub growth_bound: Option<BoundScope>,
}

/// What a row may override of `[state]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateOverride {
    pub lower: Option<Vec<f64>>,
    pub upper: Option<Vec<f64>>,
    pub cell_size: Option<Vec<f64>>,
}

/// What a row may override of `[integration]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegrationOverride {
    pub max_substep: Option<f64>,
    pub method: Option<IntegrationMethod>,
}

/// What a row may override of `[spec]` (not `constrains`: it says how the boxes read).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecOverride {
    pub initial: Option<BoxConfig>,
    pub targets: Option<Vec<BoxConfig>>,
    pub obstacles: Option<Vec<BoxConfig>>,
    pub safe: Option<Vec<BoxConfig>>,
    pub between_samples: Option<crate::spec::BetweenSamples>,
}

/// Why an experiment file was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{file}: cannot read: {error}")]
    Read {
        file: PathBuf,
        error: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: PathBuf, message: String },
    #[error("{file}: --set {key}: {reason}")]
    Override {
        file: PathBuf,
        key: String,
        reason: String,
    },
    #[error("{file}: key `{key}`: {reason}")]
    Invalid {
        file: PathBuf,
        key: String,
        reason: String,
    },
    #[error(
        "{file}: row `{row}` needs an estimated {:.1} GiB, more than the {:.1} GiB this machine \
         has available; use a coarser grid or fewer actions, or --force to run anyway",
        *needed as f64 / 1073741824.0,
        *available as f64 / 1073741824.0
    )]
    TooLarge {
        file: PathBuf,
        row: String,
        needed: u64,
        available: u64,
    },
}

/// The 64-bit FNV-1a hash: a stable fingerprint of a file or of a row's settings.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}
