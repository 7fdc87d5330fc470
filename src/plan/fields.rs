//! Typed readers of an experiment file's fields: numbers that must be positive, arrays of the
//! system's dimension, boxes, the grid and the specification's boxes. Each error names the
//! file and the key.

use super::load::Experiment;
use super::schema::{AutomatonConfig, BoxConfig, ConfigError, LabelConfig};
use super::temporal_spec::ltl_spec;
use crate::equations::inequality::Conditions;
use crate::geometry::Hyperbox;
use crate::grid::Grid;
use crate::ltl::{LtlSpec, Region};
use crate::objective::SpecKind;
use crate::spec::{Condition, ReachAvoid, SetConditions};
use std::sync::Arc;

pub(super) fn check_grid<const N: usize>(
    exp: &Experiment,
    key: &str,
    domain: Hyperbox<N>,
    cell_size: [f64; N],
) -> Result<(), ConfigError> {
    for (i, &s) in cell_size.iter().enumerate() {
        positive(exp, &format!("{key}[{i}]"), s)?;
    }
    Grid::new(domain, cell_size).map_err(|e| exp.invalid(key, e.to_string()))?;
    Ok(())
}

/// The specification's boxes as the file (or a row) writes them.
pub(super) struct SpecParts<'a> {
    pub(super) constrains: Option<&'a [usize]>,
    pub(super) initial: &'a BoxConfig,
    pub(super) targets: &'a [BoxConfig],
    pub(super) obstacles: &'a [BoxConfig],
    pub(super) safe: &'a [BoxConfig],
    pub(super) kind: SpecKind,
    /// A temporal-logic specification's formula and regions (the file's: rows keep them).
    pub(super) formula: Option<&'a str>,
    pub(super) automaton: Option<&'a AutomatonConfig>,
    pub(super) labels: &'a [LabelConfig],
}

impl<'a> SpecParts<'a> {
    pub(super) fn of_file(exp: &'a Experiment) -> Self {
        let s = &exp.config.spec;
        Self {
            constrains: s.constrains.as_deref(),
            initial: &s.initial,
            targets: &s.targets,
            obstacles: &s.obstacles,
            safe: &s.safe,
            kind: s.kind,
            formula: s.formula.as_deref(),
            automaton: s.automaton.as_ref(),
            labels: &s.labels,
        }
    }
}

pub(super) fn positive(exp: &Experiment, key: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(exp.invalid(key, format!("must be positive and finite, found {v}")))
    }
}

pub(super) fn array<const K: usize>(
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

pub(super) fn boxed<const K: usize>(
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

/// A specification as read from a file: its sets, and for a temporal-logic one its formula
/// and regions (whose regions under `G !` are among the obstacles).
pub(super) struct SpecRead<const N: usize> {
    pub(super) spec: ReachAvoid<N>,
    pub(super) ltl: Option<Arc<LtlSpec<N>>>,
}

/// The specification lifted to full boxes: dimensions outside `spec.constrains` span the
/// whole state range.
pub(super) fn spec<const N: usize>(
    exp: &Experiment,
    domain: &Hyperbox<N>,
    system: &str,
    s: &SpecParts<'_>,
    prefix: &str,
) -> Result<SpecRead<N>, ConfigError> {
    let dims: Vec<usize> = s
        .constrains
        .map(<[usize]>::to_vec)
        .unwrap_or_else(|| (0..N).collect());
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
    let lift = |key: &str, b: &BoxConfig| -> Result<Hyperbox<N>, ConfigError> {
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
    let (names, parameters) = exp.config.system.state_names();
    let conditions_of = |key: &str, b: &BoxConfig| -> Result<Condition, ConfigError> {
        if b.conditions.is_empty() {
            return Ok(None);
        }
        let key = format!("{key}.where");
        Conditions::parse(&key, &b.conditions, &names, &parameters)
            .map(|c| Some(Arc::new(c)))
            .map_err(|e| exp.invalid(e.key.clone(), e.to_string()))
    };
    let mut conditions = SetConditions {
        initial: conditions_of(&format!("{prefix}.initial"), s.initial)?,
        ..SetConditions::default()
    };
    let initial = lift(&format!("{prefix}.initial"), s.initial)?;
    if !domain.contains_box(&initial) {
        return Err(exp.invalid(
            format!("{prefix}.initial"),
            format!("the initial set {initial} is not inside the state box {domain}"),
        ));
    }
    match s.kind {
        SpecKind::Safety if !s.targets.is_empty() => {
            return Err(exp.invalid(
                format!("{prefix}.targets"),
                "a safety specification has no target (to reach a target and then stay in it, \
                 write kind = \"reach_and_stay\")",
            ));
        }
        SpecKind::ReachAvoid | SpecKind::ReachAndStay if s.targets.is_empty() => {
            return Err(exp.invalid(
                format!("{prefix}.targets"),
                format!(
                    "at least one target box is needed for kind = \"{}\" (a specification \
                     that only stays in a set is kind = \"safety\", with `safe` boxes)",
                    s.kind.name()
                ),
            ));
        }
        SpecKind::Ltl if !s.targets.is_empty() || !s.obstacles.is_empty() => {
            let which = if s.targets.is_empty() {
                "obstacles"
            } else {
                "targets"
            };
            return Err(exp.invalid(
                format!("{prefix}.{which}"),
                "a temporal-logic specification names its regions in `labels` and says what \
                 to do with them in `formula` (a region to reach is `F name`, one to keep out \
                 of `G(!name)`)",
            ));
        }
        SpecKind::ReachAvoid | SpecKind::ReachAndStay | SpecKind::Ltl if !s.safe.is_empty() => {
            return Err(exp.invalid(
                format!("{prefix}.safe"),
                format!(
                    "only a safety specification has a safe set, this one is kind = \"{}\" \
                     (keep the state out of a region with `obstacles`)",
                    s.kind.name()
                ),
            ));
        }
        _ => {}
    }
    let mut targets = Vec::new();
    for (i, t) in s.targets.iter().enumerate() {
        let key = format!("{prefix}.targets[{i}]");
        let t = lift(&key, t)?;
        if !domain.contains_box(&t) {
            return Err(exp.invalid(key, format!("the target {t} is not inside the state box")));
        }
        targets.push(t);
        conditions.targets.push(conditions_of(&key, &s.targets[i])?);
    }
    let mut obstacles = Vec::new();
    for (i, o) in s.obstacles.iter().enumerate() {
        let key = format!("{prefix}.obstacles[{i}]");
        let condition = conditions_of(&key, o)?;
        let o = lift(&key, o)?;
        // Boxes cut down by inequalities may meet while the sets do not: only plain boxes
        // are compared.
        if let Some(t) = targets
            .iter()
            .zip(&conditions.targets)
            .find(|(t, c)| c.is_none() && condition.is_none() && t.meets(&o))
        {
            return Err(exp.invalid(key, format!("the obstacle {o} meets the target {}", t.0)));
        }
        obstacles.push(o);
        conditions.obstacles.push(condition);
    }
    let mut safe = Vec::new();
    for (i, b) in s.safe.iter().enumerate() {
        let key = format!("{prefix}.safe[{i}]");
        let condition = conditions_of(&key, b)?;
        let b = lift(&key, b)?;
        if !domain.meets(&b) {
            return Err(exp.invalid(key, format!("the safe box {b} misses the state box")));
        }
        safe.push(b);
        conditions.safe.push(condition);
    }
    let ltl = match s.kind {
        SpecKind::Ltl => {
            let mut regions = Vec::new();
            for (i, label) in s.labels.iter().enumerate() {
                let key = format!("spec.labels[{i}]");
                let mut region = Region {
                    name: label.name.clone(),
                    boxes: Vec::new(),
                    conditions: Vec::new(),
                };
                for (j, b) in label.boxes.iter().enumerate() {
                    let key = format!("{key}.boxes[{j}]");
                    let condition = conditions_of(&key, b)?;
                    let b = lift(&key, b)?;
                    if !domain.meets(&b) {
                        return Err(exp.invalid(key, format!("the box {b} misses the state box")));
                    }
                    region.boxes.push(b);
                    region.conditions.push(condition);
                }
                regions.push(region);
            }
            let ltl = ltl_spec(exp, s.formula, s.automaton, regions)?;
            // Regions under `G !` are obstacles at sampling instants (the automaton fails
            // there) and, under `avoid`, between them.
            for region in ltl.avoided_regions() {
                obstacles.extend(region.boxes.iter().copied());
                conditions
                    .obstacles
                    .extend(region.conditions.iter().cloned());
            }
            Some(Arc::new(ltl))
        }
        _ => {
            if s.formula.is_some() || !s.labels.is_empty() {
                let key = if s.formula.is_some() {
                    "formula"
                } else {
                    "labels"
                };
                return Err(exp.invalid(
                    format!("spec.{key}"),
                    format!(
                        "only kind = \"ltl\" reads a formula and its labels, this \
                         specification is kind = \"{}\"",
                        s.kind.name()
                    ),
                ));
            }
            None
        }
    };
    Ok(SpecRead {
        spec: ReachAvoid {
            initial,
            targets,
            obstacles,
            safe,
            conditions,
        },
        ltl,
    })
}
