//! From an experiment file to typed, checked settings: every check that can fail runs here,
//! before any abstraction is built.

use super::claims::{attach_given_checks, check_flow};
use super::fields::{SpecParts, array, boxed, check_grid, positive, spec};
use super::load::Experiment;
use super::periodic::{check_periods, periodic_dims};
pub use super::row_plan::{RowMethod, RowPlan};
use super::sampling::sampled_method;
use super::schema::{ConfigError, CostConfig, FigureKind, MethodKind, PaperValue};
use super::scots_grid::GridPlacement;
use super::search::{TuneSettings, check_settings};
use super::validated_rows::check_validated_rows;
use crate::abstraction::{self, ActionSet, InputSpacing};
use crate::equations::flow::FlowCheck;
use crate::geometry::Hyperbox;
use crate::integrate::{IntegrationMethod, Schedule};
use crate::interval::intervals;
use crate::spec::{BetweenSamples, ReachAvoid};

/// The settings of an experiment, checked: the file's state box and specification (which
/// rows may override), the input box, the Monte Carlo, and every row's plan.
#[derive(Clone, Debug)]
pub struct Problem<const N: usize, const M: usize> {
    pub domain: Hyperbox<N>,
    pub input_box: Hyperbox<M>,
    pub spec: ReachAvoid<N>,
    /// The states that wrap (`[state] periodic`), the same in every row.
    pub periodic: [bool; N],
    pub rows: Vec<RowPlan<N, M>>,
    pub simulation: SimulationPlan,
    /// How the file's closed-form flow was checked, where it gives one.
    pub flow_check: Option<FlowCheck>,
}

/// Closed-loop Monte Carlo settings, checked.
#[derive(Clone, Copy, Debug)]
pub struct SimulationPlan {
    pub runs: u64,
    pub stress_runs: u64,
    pub seed: u64,
    /// Explicit RK4 substep; `None`: a tenth of each row's abstraction substep.
    pub substep: Option<f64>,
    pub max_steps: u32,
    /// Sampling instants a safety run stays safe for, a reach-and-stay run in the target.
    pub horizon: u32,
}

impl SimulationPlan {
    pub fn substep_for(&self, abstraction_substep: f64) -> f64 {
        self.substep.unwrap_or(abstraction_substep / 10.0)
    }
}

impl<const N: usize, const M: usize> Problem<N, M> {
    /// Checks and converts an experiment; `quick` applies its `[quick]` overrides.
    pub fn new(exp: &Experiment, quick: bool) -> Result<Self, ConfigError> {
        let c = &exp.config;
        // The system's own parameters were checked when the file was read.
        let system = c.system.name();
        if let CostConfig::Effort { epsilon } = c.cost
            && !(epsilon.is_finite() && epsilon > 0.0)
        {
            return Err(exp.invalid(
                "cost.epsilon",
                format!("must be positive (costs need a lower bound b > 0), found {epsilon}"),
            ));
        }
        let domain = boxed::<N>(exp, "state", &c.state.lower, &c.state.upper, system)?;
        let quick_cells = match (quick, &c.quick.cell_size) {
            (true, Some(q)) => Some(array::<N>(exp, "quick.cell_size", q, system)?),
            _ => None,
        };
        let file_cells = array::<N>(exp, "state.cell_size", &c.state.cell_size, system)?;
        let cell_size = quick_cells.unwrap_or(file_cells);
        let domain = placed(exp, "state", "state.cell_size", domain, cell_size)?;
        check_grid(exp, "state.cell_size", domain, cell_size)?;
        let mut max_substep = c.integration.max_substep;
        if quick && let Some(q) = c.quick.max_substep {
            max_substep = q;
        }
        positive(exp, "integration.max_substep", max_substep)?;
        let input_box = boxed::<M>(exp, "input", &c.input.lower, &c.input.upper, system)?;
        // Parsed once already, when the file was read.
        let model = c
            .system
            .equations()
            .map_err(|e| exp.invalid(e.key.clone(), e.to_string()))?;
        // Every enclosure the builders will ask for lies within the rows' state boxes.
        let check_over = |domain: &Hyperbox<N>| -> Result<(), ConfigError> {
            model
                .check_over(
                    &intervals(&domain.lower, &domain.upper),
                    &intervals(&input_box.lower, &input_box.upper),
                )
                .map_err(|e| exp.invalid(e.key.clone(), e.to_string()))
        };
        check_over(&domain)?;
        let periodic = periodic_dims(exp, &domain, &input_box, &model)?;
        let file_spec = SpecParts::of_file(exp);
        let spec = spec::<N>(exp, &domain, system, &file_spec, "spec")?.spec;
        check_periods(exp, &periodic, &domain, "state", &domain, "spec", &spec)?;
        if c.rows.is_empty() {
            return Err(exp.invalid("rows", "the experiment has no rows"));
        }
        let mut rows: Vec<RowPlan<N, M>> = Vec::with_capacity(c.rows.len());
        for i in 0..c.rows.len() {
            let plan = row_plan(
                exp,
                i,
                quick,
                system,
                &input_box,
                &file_spec,
                max_substep,
                quick_cells,
            )?;
            let plan = RowPlan { periodic, ..plan };
            check_periods(
                exp,
                &periodic,
                &domain,
                &exp.row_key(i, "state"),
                &plan.domain,
                &exp.row_key(i, "spec"),
                &plan.spec,
            )?;
            if let Some(j) = rows.iter().position(|r| r.label == plan.label) {
                return Err(exp.invalid(
                    exp.row_key(i, "label"),
                    format!(
                        "`{}` is also the label of row {}: results, figures and --resume tell \
                         rows apart by label",
                        plan.label,
                        j + 1
                    ),
                ));
            }
            // A row's own box, or SCOTS's grid at its cell size, may reach beyond the file's.
            if plan.domain != domain && !rows.iter().any(|r| r.domain == plan.domain) {
                check_over(&plan.domain)?;
            }
            rows.push(plan);
        }
        attach_given_checks(exp, &model, &mut rows)?;
        check_validated_rows(exp, &model, &rows)?;
        let flow_check = check_flow(exp, &model, &rows, &input_box)?;
        let sim = &c.simulation;
        if let Some(h) = sim.substep {
            positive(exp, "simulation.substep", h)?;
        }
        if sim.max_steps == 0 {
            return Err(exp.invalid("simulation.max_steps", "must be at least 1"));
        }
        if sim.horizon == 0 {
            return Err(exp.invalid("simulation.horizon", "must be at least 1"));
        }
        let mut simulation = SimulationPlan {
            runs: sim.runs,
            stress_runs: sim.stress_runs,
            seed: sim.seed,
            substep: sim.substep,
            max_steps: sim.max_steps,
            horizon: sim.horizon,
        };
        if quick && let Some(cap) = c.quick.runs {
            simulation.runs = simulation.runs.min(cap);
            simulation.stress_runs = simulation.stress_runs.min(cap);
        }
        check_figures(exp, &rows)?;
        check_tune(exp, &rows)?;
        Ok(Self {
            domain,
            input_box,
            spec,
            periodic,
            rows,
            flow_check,
            simulation,
        })
    }
}

/// The state box as `[state] grid` places its cells: as given, or the box whose cells are
/// centred on SCOTS's grid points in it.
fn placed<const N: usize>(
    exp: &Experiment,
    state_key: &str,
    cells_key: &str,
    domain: Hyperbox<N>,
    cell_size: [f64; N],
) -> Result<Hyperbox<N>, ConfigError> {
    let grid = exp.config.state.grid;
    if grid == GridPlacement::Box {
        return Ok(domain);
    }
    // SCOTS's points are multiples of the cell size: it must be positive first.
    for (i, &s) in cell_size.iter().enumerate() {
        positive(exp, &format!("{cells_key}[{i}]"), s)?;
    }
    let (lo, hi) = grid
        .cells_box(&domain.lower, &domain.upper, &cell_size)
        .map_err(|d| {
            exp.invalid(
                format!("{state_key}.lower"),
                format!(
                    "[{}, {}] holds no multiple of the cell size {} in dimension {d}, so \
                     SCOTS's grid (`state.grid = \"scots\"`) has no point there",
                    domain.lower[d], domain.upper[d], cell_size[d]
                ),
            )
        })?;
    let array = |v: Vec<f64>| -> [f64; N] { std::array::from_fn(|i| v[i]) };
    Hyperbox::new(array(lo), array(hi)).map_err(|e| exp.invalid(state_key, e.to_string()))
}

/// Row `i`'s plan: its own keys over the file's settings, `--quick` over both.
#[allow(clippy::too_many_arguments)]
fn row_plan<const N: usize, const M: usize>(
    exp: &Experiment,
    i: usize,
    quick: bool,
    system: &str,
    input_box: &Hyperbox<M>,
    file_spec: &SpecParts<'_>,
    file_substep: f64,
    quick_cells: Option<[f64; N]>,
) -> Result<RowPlan<N, M>, ConfigError> {
    let c = &exp.config;
    let row = &c.rows[i];
    let key = |k: &str| exp.row_key(i, k);
    for (j, &t) in row.timesteps.iter().enumerate() {
        positive(exp, &key(&format!("timesteps[{j}]")), t)?;
    }
    // The row's grid: its own state keys over the file's; `--quick` cells win (quick is
    // for speed).
    let state = row.state.clone().unwrap_or_default();
    let lower = state.lower.as_ref().unwrap_or(&c.state.lower);
    let upper = state.upper.as_ref().unwrap_or(&c.state.upper);
    let state_key = if state.lower.is_some() || state.upper.is_some() {
        key("state")
    } else {
        "state".to_string()
    };
    let domain = boxed::<N>(exp, &state_key, lower, upper, system)?;
    let cell_size = match (quick_cells, &state.cell_size) {
        (Some(q), _) => q,
        (None, Some(own)) => array::<N>(exp, &key("state.cell_size"), own, system)?,
        (None, None) => array::<N>(exp, "state.cell_size", &c.state.cell_size, system)?,
    };
    let cells_key = if state.cell_size.is_some() && quick_cells.is_none() {
        key("state.cell_size")
    } else {
        "state.cell_size".to_string()
    };
    let domain = placed(exp, &state_key, &cells_key, domain, cell_size)?;
    check_grid(exp, &cells_key, domain, cell_size)?;
    let own_substep = match (
        row.max_substep,
        row.integration.as_ref().and_then(|i| i.max_substep),
    ) {
        (Some(_), Some(_)) => {
            return Err(exp.invalid(
                key("max_substep"),
                "the row gives both `max_substep` and `integration.max_substep`: give one",
            ));
        }
        (a, b) => a.or(b),
    };
    // `--quick` settings win over a row's own substep: quick is for speed.
    let row_substep = match (quick, c.quick.max_substep, own_substep) {
        (true, Some(q), _) => q,
        (_, _, Some(r)) => r,
        _ => file_substep,
    };
    positive(exp, &key("max_substep"), row_substep)?;
    Schedule::new(&row.timesteps, row_substep)
        .map_err(|e| exp.invalid(key("timesteps"), e.to_string()))?;
    let input_values = input_values::<M>(exp, i, input_box, system)?;
    ActionSet::product(&input_values, row.timesteps.clone())
        .map_err(|e| exp.invalid(key("inputs"), e.to_string()))?;
    if let Some(PaperValue::Word(w)) = &row.paper
        && !w.eq_ignore_ascii_case("infeasible")
    {
        return Err(exp.invalid(
            key("paper"),
            format!("expected a number or \"infeasible\", found \"{w}\""),
        ));
    }
    let spec_override = row.spec.clone().unwrap_or_default();
    let between_samples = match (row.between_samples, spec_override.between_samples) {
        (Some(_), Some(_)) => {
            return Err(exp.invalid(
                key("between_samples"),
                "the row gives both `between_samples` and `spec.between_samples`: give one",
            ));
        }
        (a, b) => a.or(b).or(c.spec.between_samples).unwrap_or_default(),
    };
    let overrides_spec = spec_override.initial.is_some()
        || spec_override.targets.is_some()
        || spec_override.obstacles.is_some()
        || spec_override.safe.is_some();
    let parts = SpecParts {
        initial: spec_override.initial.as_ref().unwrap_or(file_spec.initial),
        targets: spec_override
            .targets
            .as_deref()
            .unwrap_or(file_spec.targets),
        obstacles: spec_override
            .obstacles
            .as_deref()
            .unwrap_or(file_spec.obstacles),
        safe: spec_override.safe.as_deref().unwrap_or(file_spec.safe),
        kind: file_spec.kind,
        constrains: file_spec.constrains,
        formula: file_spec.formula,
        automaton: file_spec.automaton,
        labels: file_spec.labels,
    };
    let spec_key = if overrides_spec || state_key != "state" {
        key("spec")
    } else {
        "spec".to_string()
    };
    let super::fields::SpecRead { spec, ltl } = spec::<N>(exp, &domain, system, &parts, &spec_key)?;
    check_safe_between_samples(exp, &spec, &domain, between_samples, &spec_key)?;
    let method = match row.method.unwrap_or(c.method.kind) {
        MethodKind::GrowthBound => RowMethod::GrowthBound,
        MethodKind::Sampled => {
            let (builder, validation) = sampled_method(exp, i, row_substep, quick)?;
            RowMethod::Sampled {
                builder,
                validation,
            }
        }
    };
    let own_integration = row.integration.as_ref().and_then(|o| o.method);
    let integration = match (&method, own_integration) {
        (RowMethod::Sampled { .. }, Some(IntegrationMethod::Validated)) => {
            return Err(exp.invalid(
                key("integration.method"),
                "a sampled row claims no soundness and integrates its samples with RK4: \
                 `validated` applies to growth-bound rows",
            ));
        }
        (RowMethod::Sampled { .. }, _) => IntegrationMethod::Rk4,
        (RowMethod::GrowthBound, own) => own.unwrap_or(c.integration.method),
    };
    let growth_bound = row.growth_bound.unwrap_or(c.system.growth_bound());
    let label = exp.row_label(i);
    Ok(RowPlan {
        group: row.group.clone().unwrap_or_else(|| label.clone()),
        setting: exp
            .origins
            .get(i)
            .map(|o| o.setting.clone())
            .unwrap_or_default(),
        label,
        timesteps: row.timesteps.clone(),
        input_values,
        paper: row.paper.clone(),
        max_substep: row_substep,
        integration,
        method,
        between_samples,
        growth_bound,
        // Set by the caller, which checks the file's matrix once per box and input grid.
        given_check: None,
        domain,
        cell_size,
        spec,
        kind: c.spec.kind,
        ltl,
        prefer: c.spec.prefer.unwrap_or_default(),
        measurement_error: c.system.uncertainty::<N>().measurement_error,
        // Set by the caller, which checks the file's periods once.
        periodic: [false; N],
    })
}

/// Most boxes the part of X outside the safe boxes may take (see
/// [`crate::geometry::complement_boxes`]): each is an obstacle every tube is tested against.
const MAX_OUTSIDE_BOXES: usize = 4096;

/// Under `avoid`, the part of X outside the safe boxes is an obstacle between samples, made
/// of boxes: a safe box's `where` cannot be read there, and too many boxes are refused.
fn check_safe_between_samples<const N: usize>(
    exp: &Experiment,
    spec: &ReachAvoid<N>,
    domain: &Hyperbox<N>,
    between_samples: BetweenSamples,
    spec_key: &str,
) -> Result<(), ConfigError> {
    if between_samples != BetweenSamples::Avoid || spec.safe.is_empty() {
        return Ok(());
    }
    if let Some(k) = spec.conditions.safe.iter().position(Option::is_some) {
        return Err(exp.invalid(
            format!("{spec_key}.safe[{k}].where"),
            "under between_samples = \"avoid\" every tube must stay in the safe set, and a \
             safe box's `where` cannot be checked over a tube: write the region to leave out as \
             an obstacle with `where`, or use between_samples = \"ignore\"",
        ));
    }
    let outside = crate::geometry::complement_boxes(domain, &spec.safe).len();
    if outside > MAX_OUTSIDE_BOXES {
        return Err(exp.invalid(
            format!("{spec_key}.safe"),
            format!(
                "the state box outside the safe boxes takes {outside} boxes (at most \
                 {MAX_OUTSIDE_BOXES}), each tested against every tube under avoid: merge safe \
                 boxes or use between_samples = \"ignore\""
            ),
        ));
    }
    Ok(())
}

/// Row `i`'s input values per dimension, from exactly one of `input_step`, `input_count`
/// and `inputs`.
fn input_values<const M: usize>(
    exp: &Experiment,
    i: usize,
    input_box: &Hyperbox<M>,
    system: &str,
) -> Result<[Vec<f64>; M], ConfigError> {
    let row = &exp.config.rows[i];
    let key = |k: &str| exp.row_key(i, k);
    let spacing: Option<[InputSpacing; M]> = match (&row.input_step, &row.input_count, &row.inputs)
    {
        (Some(step), None, None) => {
            Some(array::<M>(exp, &key("input_step"), step, system)?.map(InputSpacing::Step))
        }
        (None, Some(count), None) => {
            let count: Vec<f64> = count.iter().map(|&n| f64::from(n)).collect();
            Some(
                array::<M>(exp, &key("input_count"), &count, system)?
                    .map(|n| InputSpacing::Count(n as u32)),
            )
        }
        (None, None, Some(_)) => None,
        _ => {
            return Err(exp.invalid(
                key("inputs"),
                "give exactly one of `input_step`, `input_count` and `inputs`",
            ));
        }
    };
    let values: Vec<Vec<f64>> = match (spacing, &row.inputs) {
        (Some(spacing), _) => spacing
            .iter()
            .enumerate()
            .map(|(d, &s)| {
                abstraction::input_values(d, input_box.lower[d], input_box.upper[d], s)
                    .map_err(|e| exp.invalid(key("input"), e.to_string()))
            })
            .collect::<Result<_, _>>()?,
        (None, Some(lists)) => {
            if lists.len() != M {
                return Err(exp.invalid(
                    key("inputs"),
                    format!(
                        "expected {M} lists (one per input dimension of the {system}), found {}",
                        lists.len()
                    ),
                ));
            }
            for (d, list) in lists.iter().enumerate() {
                abstraction::check_input_list(d, input_box.lower[d], input_box.upper[d], list)
                    .map_err(|e| exp.invalid(key(&format!("inputs[{d}]")), e.to_string()))?;
            }
            lists.clone()
        }
        (None, None) => unreachable!("one of the three is given"),
    };
    Ok(std::array::from_fn(|d| values[d].clone()))
}

/// A `[tune]` section names a row that exists, and its search can run: candidates positive,
/// finite and distinct, a budget with at least one input for one timestep, an exhaustive
/// search over at most 16 candidates.
fn check_tune<const N: usize, const M: usize>(
    exp: &Experiment,
    rows: &[RowPlan<N, M>],
) -> Result<(), ConfigError> {
    let Some(t) = &exp.config.tune else {
        return Ok(());
    };
    if exp.config.spec.kind == crate::objective::SpecKind::Safety {
        return Err(exp.invalid(
            "tune",
            "the search minimizes the worst-case guarantee, and a safety specification has \
             none (every cell of its invariant set is worth 0): compare timestep sets by their \
             invariant sets as rows instead",
        ));
    }
    if exp.config.spec.kind == crate::objective::SpecKind::ReachAndStay {
        return Err(exp.invalid(
            "tune",
            "the search compares reach-avoid guarantees, and a reach-and-stay guarantee is \
             the cost of reaching the target's invariant part, which differs with each \
             timestep set: compare timestep sets as rows instead",
        ));
    }
    if !rows.iter().any(|r| r.label == t.row) {
        let labels: Vec<&str> = rows.iter().map(|r| r.label.as_str()).collect();
        return Err(exp.invalid(
            "tune.row",
            format!("no row is labelled `{}`; the rows are {labels:?}", t.row),
        ));
    }
    let settings = TuneSettings {
        budget: t.budget,
        candidates: t.candidates.clone(),
        search: t.search,
    };
    check_settings(&settings, M).map_err(|(key, e)| exp.invalid(key, e.to_string()))
}

/// Each figure names a row that exists when it shows one row, and no two share a file.
fn check_figures<const N: usize, const M: usize>(
    exp: &Experiment,
    rows: &[RowPlan<N, M>],
) -> Result<(), ConfigError> {
    let mut stems = Vec::new();
    for (i, f) in exp.config.figures.iter().enumerate() {
        let key = |k: &str| format!("figures[{i}].{k}");
        match (&f.row, f.kind.shows_one_row()) {
            (None, true) => {
                return Err(exp.invalid(
                    key("row"),
                    format!("a `{}` figure shows one row: name it", f.kind.name()),
                ));
            }
            (Some(_), false) if !f.kind.takes_reference_row() => {
                return Err(exp.invalid(
                    key("row"),
                    format!("a `{}` figure shows every row: remove `row`", f.kind.name()),
                ));
            }
            (Some(label), _) if !rows.iter().any(|r| &r.label == label) => {
                let labels: Vec<&str> = rows.iter().map(|r| r.label.as_str()).collect();
                return Err(exp.invalid(
                    key("row"),
                    format!("no row is labelled `{label}`; the rows are {labels:?}"),
                ));
            }
            _ => {}
        }
        if f.kind == FigureKind::ValueMap && exp.dimensions().0 != 2 {
            return Err(exp.invalid(key("kind"), "a value map needs a 2-dimensional state"));
        }
        let stem = f.stem();
        if stem.is_empty()
            || !stem
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(exp.invalid(
                key("name"),
                format!("`{stem}` is not a file stem (letters, digits, `_`, `-`)"),
            ));
        }
        if stems.contains(&stem) {
            return Err(exp.invalid(
                key("name"),
                format!("two figures would both be written to `{stem}.svg`; name one of them"),
            ));
        }
        stems.push(stem);
    }
    Ok(())
}
