//! A controller written to disk so that it can be run without the abstraction: a JSON header
//! (system, grid, actions, specification, cost) beside a CSV table with one line per cell of
//! the controller's domain (cell id, cell centre, value, input, timestep).

use super::memory_file::{MemoryHeader, load_memory, write_memory};
use crate::abstraction::{ActionId, ActionSet};
use crate::equations::inequality::Conditions;
use crate::geometry::Hyperbox;
use crate::grid::{CellId, Grid};
use crate::ltl::LtlSpec;
use crate::objective::SpecKind;
use crate::plan::schema::{CostConfig, SystemConfig};
use crate::signal::SIGNAL_DESCRIPTION;
use crate::spec::{AbstractSpec, BetweenSamples, Condition, ReachAvoid, SetConditions};
use crate::synthesis::Solution;
use crate::synthesis::product::MemoryController;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub const FORMAT: &str = "tempo-controller/1";

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct BoxJson {
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    /// The inequalities that cut the box down, as the experiment file wrote them.
    #[serde(default, rename = "where", skip_serializing_if = "Vec::is_empty")]
    pub conditions: Vec<String>,
}

impl<const N: usize> From<&Hyperbox<N>> for BoxJson {
    fn from(b: &Hyperbox<N>) -> Self {
        Self {
            lower: b.lower.to_vec(),
            upper: b.upper.to_vec(),
            conditions: Vec::new(),
        }
    }
}

impl BoxJson {
    pub(super) fn with(b: &BoxJson, condition: &Condition) -> Self {
        Self {
            conditions: condition
                .as_ref()
                .map(|c| c.text.clone())
                .unwrap_or_default(),
            ..b.clone()
        }
    }
}

fn boxes<const N: usize>(boxes: &[Hyperbox<N>], conditions: &[Condition]) -> Vec<BoxJson> {
    boxes
        .iter()
        .enumerate()
        .map(|(k, b)| BoxJson::with(&b.into(), conditions.get(k).unwrap_or(&None)))
        .collect()
}

/// The self-describing header.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ControllerHeader {
    pub format: String,
    pub experiment: String,
    pub row: String,
    pub system: SystemConfig,
    pub cost: CostConfig,
    pub state: BoxJson,
    /// The grid's actual cell size and cell counts per dimension.
    pub cell_size: Vec<f64>,
    pub counts: Vec<u32>,
    /// The state dimensions that wrap, their period the state box along them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub periodic: Vec<usize>,
    /// The input grid; action `a` is input `a / timesteps.len()` held for timestep
    /// `a % timesteps.len()`.
    pub inputs: Vec<Vec<f64>>,
    pub timesteps: Vec<f64>,
    /// What the controller does with the sets: reach a target (files written before kinds
    /// existed), stay in the safe set, or reach a target and stay in it.
    #[serde(default, skip_serializing_if = "is_reach_avoid")]
    pub kind: SpecKind,
    pub initial: BoxJson,
    pub targets: Vec<BoxJson>,
    pub obstacles: Vec<BoxJson>,
    /// A safety controller's safe set (the state box when empty).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub safe: Vec<BoxJson>,
    /// What the specification required between sampling instants (`avoid`: no trajectory
    /// meets an obstacle or leaves the state box at any time). Files written before the
    /// option existed were all `ignore`.
    #[serde(default = "ignore_between_samples")]
    pub between_samples: BetweenSamples,
    /// The closed-loop simulation the row's controller was checked with.
    #[serde(default)]
    pub simulation: Option<SimulationHeader>,
    /// How the closed loop draws the disturbance signal and the measurement errors, where
    /// the system has them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty_signals: Option<String>,
    /// `L(C1)` on the abstraction the controller came from.
    pub guarantee: Option<f64>,
    /// The table's file name, beside the header.
    pub table: String,
    pub columns: Vec<String>,
    /// Temporal logic: the controller's memory (the table holds each cell's action at the
    /// start of a run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub memory: Option<MemoryHeader>,
}

/// The Monte Carlo settings of a row, as its controller file records them.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct SimulationHeader {
    /// RK4 substep of the concrete simulation [s].
    pub substep: f64,
    /// Sampling instants after which a run counts as a step-limit failure.
    pub max_steps: u32,
    /// Safety and reach-and-stay: the sampling instants a run stays in its set for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizon: Option<u32>,
}

fn is_reach_avoid(kind: &SpecKind) -> bool {
    *kind == SpecKind::ReachAvoid
}

fn ignore_between_samples() -> BetweenSamples {
    BetweenSamples::Ignore
}

#[derive(Debug, thiserror::Error)]
pub enum ControllerFileError {
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{path}: not a controller header: {message}")]
    Header { path: PathBuf, message: String },
    #[error("{path}, line {line}: {message}")]
    Table {
        path: PathBuf,
        line: usize,
        message: String,
    },
}

fn join(v: &[f64]) -> Vec<String> {
    v.iter().map(|x| format!("{x}")).collect()
}

/// The controller table's columns: `cell`, the cell centre by the system's state names,
/// `value`, the input by the system's input names, `timestep`. A name that would repeat
/// another column's gets the prefix `state_` or `input_`.
pub fn table_columns(system: &SystemConfig, n: usize, m: usize) -> Vec<String> {
    let (states, _) = system.state_names();
    let inputs = system.input_names();
    let name = |names: &[String], i: usize, prefix: &str| {
        names
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("{prefix}{i}"))
    };
    let states: Vec<String> = (0..n).map(|i| name(&states, i, "state_")).collect();
    let inputs: Vec<String> = (0..m).map(|i| name(&inputs, i, "input_")).collect();
    let taken = |name: &str, others: &[String]| {
        matches!(name, "cell" | "value" | "timestep") || others.iter().any(|o| o == name)
    };
    let mut columns = vec!["cell".to_string()];
    columns.extend(states.iter().map(|s| {
        if taken(s, &inputs) {
            format!("state_{s}")
        } else {
            s.clone()
        }
    }));
    columns.push("value".into());
    columns.extend(inputs.iter().map(|u| {
        if taken(u, &states) {
            format!("input_{u}")
        } else {
            u.clone()
        }
    }));
    columns.push("timestep".into());
    columns
}

/// Writes `<stem>.json` and `<stem>.csv` in `dir`; returns the header's path.
#[allow(clippy::too_many_arguments)]
pub fn write_controller<const N: usize, const M: usize>(
    dir: &Path,
    stem: &str,
    experiment: &str,
    row: &str,
    system: &SystemConfig,
    cost: &CostConfig,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
    spec: &ReachAvoid<N>,
    kind: SpecKind,
    between_samples: BetweenSamples,
    simulation: SimulationHeader,
    solution: &Solution,
    memory: Option<(&LtlSpec<N>, &MemoryController)>,
    guarantee: Option<f64>,
) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let memory = match memory {
        Some((ltl, m)) => Some(write_memory(dir, stem, ltl, m, grid, actions)?),
        None => None,
    };
    let columns = table_columns(system, N, M);
    let table = format!("{stem}.csv");
    let header = ControllerHeader {
        format: FORMAT.into(),
        experiment: experiment.into(),
        row: row.into(),
        system: system.clone(),
        cost: cost.clone(),
        state: grid.domain().into(),
        cell_size: grid.cell_size().to_vec(),
        counts: grid.counts().to_vec(),
        periodic: (0..N).filter(|&d| grid.periods().is_periodic(d)).collect(),
        inputs: actions.inputs().iter().map(|u| u.to_vec()).collect(),
        timesteps: actions.timesteps().to_vec(),
        kind,
        initial: BoxJson::with(&(&spec.initial).into(), &spec.conditions.initial),
        targets: boxes(&spec.targets, &spec.conditions.targets),
        obstacles: boxes(&spec.obstacles, &spec.conditions.obstacles),
        safe: boxes(&spec.safe, &spec.conditions.safe),
        between_samples,
        simulation: Some(simulation),
        uncertainty_signals: has_uncertainty(system).then(|| SIGNAL_DESCRIPTION.to_string()),
        guarantee,
        table: table.clone(),
        columns: columns.clone(),
        memory,
    };
    let mut f = std::io::BufWriter::new(std::fs::File::create(dir.join(&table))?);
    writeln!(f, "{}", columns.join(","))?;
    for cell in grid.cells() {
        let Some(action) = solution.action(cell) else {
            continue;
        };
        let mut line = vec![cell.0.to_string()];
        line.extend(join(&grid.centre(cell)));
        line.push(format!("{}", solution.value(cell)));
        line.extend(join(actions.input(action)));
        line.push(format!("{}", actions.timestep(action)));
        writeln!(f, "{}", line.join(","))?;
    }
    f.into_inner()?.sync_all()?;
    let path = dir.join(format!("{stem}.json"));
    let json = serde_json::to_string_pretty(&header).map_err(std::io::Error::other)?;
    std::fs::write(&path, json)?;
    Ok(path)
}

/// A controller read back from disk.
#[derive(Clone, Debug)]
pub struct LoadedController<const N: usize, const M: usize> {
    pub header: ControllerHeader,
    pub grid: Grid<N>,
    pub actions: ActionSet<M>,
    pub controller: Vec<Option<ActionId>>,
    /// `v(q)`, infinite outside the controller's domain except on target cells (0).
    pub value: Vec<f64>,
    pub spec: ReachAvoid<N>,
    /// Temporal logic: the formula with its regions, and the controller with memory.
    pub memory: Option<(LtlSpec<N>, MemoryController)>,
}

/// Reads the header only (to learn the system before choosing dimensions).
pub fn read_header(path: &Path) -> Result<ControllerHeader, ControllerFileError> {
    let text = std::fs::read_to_string(path).map_err(|error| ControllerFileError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let header: ControllerHeader =
        serde_json::from_str(&text).map_err(|e| ControllerFileError::Header {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    if header.format != FORMAT {
        return Err(ControllerFileError::Header {
            path: path.to_path_buf(),
            message: format!("format `{}`, expected `{FORMAT}`", header.format),
        });
    }
    Ok(header)
}

/// Whether a system carries a disturbance or a measurement error.
fn has_uncertainty(system: &SystemConfig) -> bool {
    system
        .uncertainty_bounds()
        .is_ok_and(|(w, z)| w.iter().chain(&z).any(|&v| v != 0.0))
}

/// The inequalities of a box of the header, parsed over the header's system.
pub(super) fn conditions_of(
    path: &Path,
    system: &SystemConfig,
    what: &str,
    b: &BoxJson,
) -> Result<Condition, ControllerFileError> {
    if b.conditions.is_empty() {
        return Ok(None);
    }
    let (names, parameters) = system.state_names();
    Conditions::parse(what, &b.conditions, &names, &parameters)
        .map(|c| Some(Arc::new(c)))
        .map_err(|e| ControllerFileError::Header {
            path: path.to_path_buf(),
            message: format!("{}: {e}", e.key),
        })
}

pub(super) fn to_box<const K: usize>(
    path: &Path,
    what: &str,
    b: &BoxJson,
) -> Result<Hyperbox<K>, ControllerFileError> {
    let bad = |message: String| ControllerFileError::Header {
        path: path.to_path_buf(),
        message,
    };
    let lo: [f64; K] = b
        .lower
        .clone()
        .try_into()
        .map_err(|_| bad(format!("{what}: expected {K} lower bounds")))?;
    let hi: [f64; K] = b
        .upper
        .clone()
        .try_into()
        .map_err(|_| bad(format!("{what}: expected {K} upper bounds")))?;
    Hyperbox::new(lo, hi).map_err(|e| bad(format!("{what}: {e}")))
}

/// The action of a table line: its input and timestep, each one the header lists.
pub(super) fn action_of<const M: usize>(
    actions: &ActionSet<M>,
    input: &[f64],
    tau: f64,
) -> Result<ActionId, String> {
    let i = actions
        .inputs()
        .iter()
        .position(|u| u.as_slice() == input)
        .ok_or_else(|| format!("input {input:?} is not in the header"))?;
    let t = actions
        .timesteps()
        .iter()
        .position(|&x| x == tau)
        .ok_or_else(|| format!("timestep {tau} is not in the header"))?;
    Ok(actions.action(i, t))
}

pub fn load_controller<const N: usize, const M: usize>(
    path: &Path,
) -> Result<LoadedController<N, M>, ControllerFileError> {
    let header = read_header(path)?;
    let bad = |message: String| ControllerFileError::Header {
        path: path.to_path_buf(),
        message,
    };
    let domain = to_box::<N>(path, "state", &header.state)?;
    let cell_size: [f64; N] = header
        .cell_size
        .clone()
        .try_into()
        .map_err(|_| bad(format!("cell_size: expected {N} values")))?;
    let mut periodic = [false; N];
    for &d in &header.periodic {
        *periodic
            .get_mut(d)
            .ok_or_else(|| bad(format!("periodic: dimension {d} is not below {N}")))? = true;
    }
    let grid = Grid::new(domain, cell_size)
        .map_err(|e| bad(format!("grid: {e}")))?
        .with_periods(periodic);
    if grid.counts().to_vec() != header.counts {
        return Err(bad(format!(
            "counts {:?} do not match the grid {:?}",
            header.counts,
            grid.counts()
        )));
    }
    let inputs = header
        .inputs
        .iter()
        .map(|u| {
            u.clone()
                .try_into()
                .map_err(|_| bad(format!("inputs: expected {M} values per input")))
        })
        .collect::<Result<Vec<[f64; M]>, _>>()?;
    let actions = ActionSet::new(inputs, header.timesteps.clone());
    let spec = ReachAvoid {
        initial: to_box::<N>(path, "initial", &header.initial)?,
        targets: header
            .targets
            .iter()
            .map(|b| to_box::<N>(path, "targets", b))
            .collect::<Result<_, _>>()?,
        obstacles: header
            .obstacles
            .iter()
            .map(|b| to_box::<N>(path, "obstacles", b))
            .collect::<Result<_, _>>()?,
        safe: header
            .safe
            .iter()
            .map(|b| to_box::<N>(path, "safe", b))
            .collect::<Result<_, _>>()?,
        conditions: SetConditions {
            initial: conditions_of(path, &header.system, "initial", &header.initial)?,
            targets: (header.targets.iter())
                .map(|b| conditions_of(path, &header.system, "targets", b))
                .collect::<Result<_, _>>()?,
            obstacles: (header.obstacles.iter())
                .map(|b| conditions_of(path, &header.system, "obstacles", b))
                .collect::<Result<_, _>>()?,
            safe: (header.safe.iter())
                .map(|b| conditions_of(path, &header.system, "safe", b))
                .collect::<Result<_, _>>()?,
        },
    };
    let table = path.with_file_name(&header.table);
    let text = std::fs::read_to_string(&table).map_err(|error| ControllerFileError::Io {
        path: table.clone(),
        error,
    })?;
    let mut controller = vec![None; grid.num_cells()];
    let mut value = vec![f64::INFINITY; grid.num_cells()];
    // Reach-avoid: target cells have value 0 and no action, the cells the abstraction
    // called targets under the file's measurement error. The other kinds list every cell
    // with a value, the set they hold included.
    if header.kind == SpecKind::ReachAvoid {
        let z = header.system.uncertainty::<N>().measurement_error;
        let targets = AbstractSpec::under(&grid, &spec, &z);
        for c in grid.cells() {
            if targets.is_target(c) {
                value[c.index()] = 0.0;
            }
        }
    }
    let width = 1 + N + 1 + M + 1;
    for (k, line) in text.lines().enumerate().skip(1) {
        let table_error = |message: String| ControllerFileError::Table {
            path: table.clone(),
            line: k + 1,
            message,
        };
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != width {
            return Err(table_error(format!(
                "expected {width} fields, found {}",
                fields.len()
            )));
        }
        let num = |i: usize| -> Result<f64, ControllerFileError> {
            fields[i]
                .parse::<f64>()
                .map_err(|e| table_error(format!("field {}: {e}", i + 1)))
        };
        let cell: u32 = fields[0]
            .parse()
            .map_err(|e| table_error(format!("cell id: {e}")))?;
        if cell as usize >= grid.num_cells() {
            return Err(table_error(format!("cell {cell} is outside the grid")));
        }
        let input: Vec<f64> = (0..M).map(|i| num(N + 2 + i)).collect::<Result<_, _>>()?;
        let tau = num(N + 2 + M)?;
        controller[cell as usize] = Some(action_of(&actions, &input, tau).map_err(table_error)?);
        value[cell as usize] = num(N + 1)?;
    }
    let memory = match (&header.memory, header.kind) {
        (Some(m), _) => Some(load_memory(path, m, &header.system, &grid, &actions)?),
        (None, SpecKind::Ltl) => {
            return Err(bad(
                "a temporal-logic controller needs its memory (`memory`), and the header \
                 has none"
                    .into(),
            ));
        }
        (None, _) => None,
    };
    if let Some((_, m)) = &memory {
        // The start of a run in each cell, as the synthesis reported it.
        let start = m.from_start();
        controller = start.controller;
        value = start.value;
    }
    Ok(LoadedController {
        header,
        grid,
        actions,
        controller,
        value,
        spec,
        memory,
    })
}

/// The cell ids of a loaded controller's domain.
pub fn domain_cells(controller: &[Option<ActionId>]) -> Vec<CellId> {
    (0..controller.len() as u32)
        .map(CellId)
        .filter(|c| controller[c.index()].is_some())
        .collect()
}

/// Removes the controller files of `dir/controllers` (`rowNN.json`, `.csv`, `.scs`) that no
/// finished row names: a row rerun without a controller, or dropped from the file, leaves
/// no stale controller behind to be mistaken for its result.
pub fn remove_orphan_controllers(
    dir: &Path,
    finished: &[super::finished::FinishedRow],
) -> std::io::Result<()> {
    let folder = dir.join("controllers");
    let Ok(entries) = std::fs::read_dir(&folder) else {
        return Ok(()); // no controller was written
    };
    let named: Vec<String> = finished
        .iter()
        .filter_map(|f| f.result.controller_file.as_deref())
        .filter_map(|file| Path::new(file).file_stem())
        .map(|stem| stem.to_string_lossy().into_owned())
        .collect();
    for entry in entries {
        let path = entry?.path();
        let (Some(stem), Some(ext)) = (path.file_stem(), path.extension()) else {
            continue;
        };
        let stem = stem.to_string_lossy();
        // A temporal-logic controller's tables: `rowNN.letters.csv`, `rowNN.memory.csv`.
        let stem = stem
            .strip_suffix(".letters")
            .or_else(|| stem.strip_suffix(".memory"))
            .unwrap_or(&stem);
        let ours = stem
            .strip_prefix("row")
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
            && matches!(ext.to_str(), Some("json" | "csv" | "scs"));
        if ours && !named.iter().any(|n| *n == stem) {
            std::fs::remove_file(&path)?;
        }
    }
    Ok(())
}
