//! From an experiment file to typed, checked settings: every check that can fail runs here,
//! before any abstraction is built.

use super::config::{ConfigError, Experiment, MethodKind, PaperValue, PolicyConfig};
use crate::abstraction::{ActionSet, InputSpacing, OutOfDomain, Sampled};
use crate::audit::ValidationOptions;
use crate::geometry::Hyperbox;
use crate::grid::Grid;
use crate::integrate::Schedule;
use crate::spec::{BetweenSamples, ReachAvoid};

/// The settings shared by every row of an experiment.
#[derive(Clone, Debug)]
pub struct Problem<const N: usize, const M: usize> {
    pub domain: Hyperbox<N>,
    pub cell_size: [f64; N],
    pub input_box: Hyperbox<M>,
    pub max_substep: f64,
    pub spec: ReachAvoid<N>,
    pub rows: Vec<RowPlan<M>>,
    pub simulation: SimulationPlan,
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
}

impl SimulationPlan {
    pub fn substep_for(&self, abstraction_substep: f64) -> f64 {
        self.substep.unwrap_or(abstraction_substep / 10.0)
    }
}

/// One row: an action set and a method.
#[derive(Clone, Debug)]
pub struct RowPlan<const M: usize> {
    pub label: String,
    pub timesteps: Vec<f64>,
    pub spacing: [InputSpacing; M],
    pub paper: Option<PaperValue>,
    pub max_substep: f64,
    pub method: RowMethod,
    /// What the row's specification says between sampling instants.
    pub between_samples: BetweenSamples,
}

/// How a row builds its abstraction.
#[derive(Clone, Debug)]
pub enum RowMethod {
    GrowthBound,
    Sampled {
        builder: Sampled,
        validation: ValidationOptions,
    },
}

impl<const N: usize, const M: usize> Problem<N, M> {
    /// Checks and converts an experiment; `quick` applies its `[quick]` overrides.
    pub fn new(exp: &Experiment, quick: bool) -> Result<Self, ConfigError> {
        let c = &exp.config;
        let system = match c.system {
            super::config::SystemConfig::Pendulum { g, l, .. } => {
                positive(exp, "system.g", g)?;
                positive(exp, "system.l", l)?;
                "pendulum"
            }
            super::config::SystemConfig::Vehicle {} => "vehicle",
        };
        if let super::config::CostConfig::Effort { epsilon } = c.cost
            && !(epsilon.is_finite() && epsilon > 0.0)
        {
            return Err(exp.invalid(
                "cost.epsilon",
                format!("must be positive (costs need a lower bound b > 0), found {epsilon}"),
            ));
        }
        let domain = boxed::<N>(exp, "state", &c.state.lower, &c.state.upper, system)?;
        let mut cell_size = array::<N>(exp, "state.cell_size", &c.state.cell_size, system)?;
        let mut max_substep = c.integration.max_substep;
        if quick {
            if let Some(q) = &c.quick.cell_size {
                cell_size = array::<N>(exp, "quick.cell_size", q, system)?;
            }
            if let Some(q) = c.quick.max_substep {
                max_substep = q;
            }
        }
        for (i, &s) in cell_size.iter().enumerate() {
            positive(exp, &format!("state.cell_size[{i}]"), s)?;
        }
        positive(exp, "integration.max_substep", max_substep)?;
        Grid::new(domain, cell_size).map_err(|e| exp.invalid("state.cell_size", e.to_string()))?;
        let input_box = boxed::<M>(exp, "input", &c.input.lower, &c.input.upper, system)?;
        let spec = spec::<N>(exp, &domain, system)?;
        if c.rows.is_empty() {
            return Err(exp.invalid("rows", "the experiment has no rows"));
        }
        let mut rows = Vec::with_capacity(c.rows.len());
        for (i, row) in c.rows.iter().enumerate() {
            let key = |k: &str| format!("rows[{i}].{k}");
            for (j, &t) in row.timesteps.iter().enumerate() {
                positive(exp, &key(&format!("timesteps[{j}]")), t)?;
            }
            // `--quick` settings win over a row's own substep: quick is for speed.
            let row_substep = match (quick, c.quick.max_substep, row.max_substep) {
                (true, Some(q), _) => q,
                (_, _, Some(r)) => r,
                _ => max_substep,
            };
            positive(exp, &key("max_substep"), row_substep)?;
            Schedule::new(&row.timesteps, row_substep)
                .map_err(|e| exp.invalid(key("timesteps"), e.to_string()))?;
            let spacing: [InputSpacing; M] = match (&row.input_step, &row.input_count) {
                (Some(step), None) => {
                    array::<M>(exp, &key("input_step"), step, system)?.map(InputSpacing::Step)
                }
                (None, Some(count)) => {
                    let count: Vec<f64> = count.iter().map(|&n| f64::from(n)).collect();
                    array::<M>(exp, &key("input_count"), &count, system)?
                        .map(|n| InputSpacing::Count(n as u32))
                }
                _ => {
                    return Err(exp.invalid(
                        key("input_step"),
                        "give exactly one of `input_step` and `input_count`",
                    ));
                }
            };
            let actions = ActionSet::grid(&input_box, &spacing, row.timesteps.clone())
                .map_err(|e| exp.invalid(key("input"), e.to_string()))?;
            if u32::try_from(actions.len()).is_err() {
                return Err(exp.invalid(key("input"), "too many actions"));
            }
            if let Some(PaperValue::Word(w)) = &row.paper
                && !w.eq_ignore_ascii_case("infeasible")
            {
                return Err(exp.invalid(
                    key("paper"),
                    format!("expected a number or \"infeasible\", found \"{w}\""),
                ));
            }
            let method = match row.method.unwrap_or(c.method.kind) {
                MethodKind::GrowthBound => RowMethod::GrowthBound,
                MethodKind::Sampled => sampled_method(exp, i, row_substep, quick)?,
            };
            rows.push(RowPlan {
                label: exp.row_label(i),
                timesteps: row.timesteps.clone(),
                spacing,
                paper: row.paper.clone(),
                max_substep: row_substep,
                method,
                between_samples: row
                    .between_samples
                    .or(c.spec.between_samples)
                    .unwrap_or_default(),
            });
        }
        let sim = &c.simulation;
        if let Some(h) = sim.substep {
            positive(exp, "simulation.substep", h)?;
        }
        if sim.max_steps == 0 {
            return Err(exp.invalid("simulation.max_steps", "must be at least 1"));
        }
        let mut simulation = SimulationPlan {
            runs: sim.runs,
            stress_runs: sim.stress_runs,
            seed: sim.seed,
            substep: sim.substep,
            max_steps: sim.max_steps,
        };
        if quick && let Some(cap) = c.quick.runs {
            simulation.runs = simulation.runs.min(cap);
            simulation.stress_runs = simulation.stress_runs.min(cap);
        }
        check_figures(exp, &rows)?;
        Ok(Self {
            domain,
            cell_size,
            input_box,
            max_substep,
            spec,
            rows,
            simulation,
        })
    }

    pub fn grid(&self) -> Grid<N> {
        Grid::new(self.domain, self.cell_size).expect("checked in Problem::new")
    }

    pub fn actions(&self, row: &RowPlan<M>) -> ActionSet<M> {
        ActionSet::grid(&self.input_box, &row.spacing, row.timesteps.clone())
            .expect("checked in Problem::new")
    }
}

/// Each figure names a row that exists when it shows one row, and no two share a file.
fn check_figures<const M: usize>(exp: &Experiment, rows: &[RowPlan<M>]) -> Result<(), ConfigError> {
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
            (Some(_), false) => {
                return Err(exp.invalid(
                    key("row"),
                    format!("a `{}` figure shows every row: remove `row`", f.kind.name()),
                ));
            }
            (Some(label), true) if !rows.iter().any(|r| &r.label == label) => {
                let labels: Vec<&str> = rows.iter().map(|r| r.label.as_str()).collect();
                return Err(exp.invalid(
                    key("row"),
                    format!("no row is labelled `{label}`; the rows are {labels:?}"),
                ));
            }
            _ => {}
        }
        if f.kind == super::config::FigureKind::ValueMap && exp.dimensions().0 != 2 {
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

/// The sampled builder and validation of row `i`: row keys override `[sampling]`.
fn sampled_method(
    exp: &Experiment,
    i: usize,
    max_substep: f64,
    quick: bool,
) -> Result<RowMethod, ConfigError> {
    let c = &exp.config;
    let row = &c.rows[i];
    let Some(s) = &c.sampling else {
        return Err(exp.invalid(
            "sampling",
            format!("row {i} is sampled, so the experiment needs a [sampling] section"),
        ));
    };
    let mut samples = row.samples.or(s.samples).ok_or_else(|| {
        exp.invalid(
            format!("rows[{i}].samples"),
            "a sampled row needs `samples` (in the row or in [sampling])",
        )
    })?;
    let seed = row.seed.or(s.seed).ok_or_else(|| {
        exp.invalid(
            format!("rows[{i}].seed"),
            "a sampled row needs `seed` (in the row or in [sampling])",
        )
    })?;
    if samples == 0 && !s.corners {
        return Err(exp.invalid(
            format!("rows[{i}].samples"),
            "must be at least 1 (or set `corners = true`)",
        ));
    }
    let mut validation = ValidationOptions {
        samples: s.validation_samples,
        random_pairs: s.validation_pairs,
        // Independent of the build streams: a different seed through the same mixer.
        seed: s.validation_seed.unwrap_or(seed ^ 0x9e37_79b9_7f4a_7c15),
        max_witnesses: s.max_witnesses,
    };
    if quick {
        if let Some(cap) = c.quick.max_samples {
            samples = samples.min(cap.max(1));
        }
        if let Some(m) = c.quick.validation_samples {
            validation.samples = m;
        }
        if let Some(p) = c.quick.validation_pairs {
            validation.random_pairs = p;
        }
    }
    if validation.samples == 0 {
        return Err(exp.invalid("sampling.validation_samples", "must be at least 1"));
    }
    let policy = match row.policy.unwrap_or(s.policy) {
        PolicyConfig::Conservative => OutOfDomain::Conservative,
        PolicyConfig::Ignore => OutOfDomain::Ignore,
    };
    Ok(RowMethod::Sampled {
        builder: Sampled {
            samples,
            seed,
            corners: s.corners,
            policy,
            max_substep,
        },
        validation,
    })
}

fn positive(exp: &Experiment, key: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(exp.invalid(key, format!("must be positive and finite, found {v}")))
    }
}

fn array<const K: usize>(
    exp: &Experiment,
    key: &str,
    values: &[f64],
    system: &str,
) -> Result<[f64; K], ConfigError> {
    values.try_into().map_err(|_| {
        exp.invalid(
            key,
            format!(
                "expected {K} values for the {system}, found {}",
                values.len()
            ),
        )
    })
}

fn boxed<const K: usize>(
    exp: &Experiment,
    key: &str,
    lower: &[f64],
    upper: &[f64],
    system: &str,
) -> Result<Hyperbox<K>, ConfigError> {
    let lo = array::<K>(exp, &format!("{key}.lower"), lower, system)?;
    let hi = array::<K>(exp, &format!("{key}.upper"), upper, system)?;
    Hyperbox::new(lo, hi).map_err(|e| exp.invalid(format!("{key}.lower"), e.to_string()))
}

/// The specification lifted to full boxes: dimensions outside `spec.constrains` span the
/// whole state range.
fn spec<const N: usize>(
    exp: &Experiment,
    domain: &Hyperbox<N>,
    system: &str,
) -> Result<ReachAvoid<N>, ConfigError> {
    let s = &exp.config.spec;
    let dims: Vec<usize> = s.constrains.clone().unwrap_or_else(|| (0..N).collect());
    for (j, &d) in dims.iter().enumerate() {
        if d >= N {
            return Err(exp.invalid(
                "spec.constrains",
                format!("dimension {d} does not exist: the {system} has {N} state dimensions"),
            ));
        }
        if dims[..j].contains(&d) {
            return Err(exp.invalid("spec.constrains", format!("dimension {d} is listed twice")));
        }
    }
    let lift = |key: &str, b: &super::config::BoxConfig| -> Result<Hyperbox<N>, ConfigError> {
        // A box lists either the constrained dimensions or every dimension.
        let (lower, upper) = (&b.lower, &b.upper);
        let full_box = lower.len() == N && upper.len() == N;
        if !full_box && (lower.len() != dims.len() || upper.len() != dims.len()) {
            let k = if lower.len() != dims.len() && lower.len() != N {
                "lower"
            } else {
                "upper"
            };
            let found = if k == "lower" {
                lower.len()
            } else {
                upper.len()
            };
            return Err(exp.invalid(
                format!("{key}.{k}"),
                format!(
                    "expected {} values (the constrained dimensions {:?}) or {N} (all of the \
                     {system}'s dimensions), found {found}",
                    dims.len(),
                    dims,
                ),
            ));
        }
        let mut full = *domain;
        if full_box {
            full.lower.copy_from_slice(lower);
            full.upper.copy_from_slice(upper);
        } else {
            for (j, &d) in dims.iter().enumerate() {
                full.lower[d] = lower[j];
                full.upper[d] = upper[j];
            }
        }
        Hyperbox::new(full.lower, full.upper)
            .map_err(|e| exp.invalid(format!("{key}.lower"), e.to_string()))
    };
    let initial = lift("spec.initial", &s.initial)?;
    if !domain.contains_box(&initial) {
        return Err(exp.invalid(
            "spec.initial",
            format!("the initial set {initial} is not inside the state box {domain}"),
        ));
    }
    if s.targets.is_empty() {
        return Err(exp.invalid("spec.targets", "at least one target box is needed"));
    }
    let mut targets = Vec::new();
    for (i, t) in s.targets.iter().enumerate() {
        let key = format!("spec.targets[{i}]");
        let t = lift(&key, t)?;
        if !domain.contains_box(&t) {
            return Err(exp.invalid(key, format!("the target {t} is not inside the state box")));
        }
        targets.push(t);
    }
    let mut obstacles = Vec::new();
    for (i, o) in s.obstacles.iter().enumerate() {
        let key = format!("spec.obstacles[{i}]");
        let o = lift(&key, o)?;
        if let Some(t) = targets.iter().find(|t| t.meets(&o)) {
            return Err(exp.invalid(key, format!("the obstacle {o} meets the target {t}")));
        }
        obstacles.push(o);
    }
    Ok(ReachAvoid {
        initial,
        targets,
        obstacles,
    })
}
