//! What the experiment file claims and tempo checks before any work: the growth-bound
//! matrix it gives, and its closed-form flow.

use super::given_bound::{BoundCheck, check, given_at};
use super::load::Experiment;
use super::row_plan::{RowMethod, RowPlan};
use super::schema::ConfigError;
use crate::abstraction::BoundScope;
use crate::equations::Model;
use crate::equations::flow::FlowCheck;
use crate::geometry::Hyperbox;
use std::collections::HashSet;
use std::sync::Arc;

/// The file's growth-bound matrix checked for every growth-bound row that uses it, at every
/// input of the row over the row's X; rows with the same X and inputs share one check.
/// Refused where an entry is not a finite number at an input.
pub(super) fn attach_given_checks<const N: usize, const M: usize>(
    exp: &Experiment,
    model: &Model,
    rows: &mut [RowPlan<N, M>],
) -> Result<(), ConfigError> {
    let c = &exp.config;
    let (Some(given), Some(entries)) = (c.system.given_bound(), c.system.given_entries()) else {
        // No matrix: the file was refused when read if a row asks for one.
        return Ok(());
    };
    let entries = entries.map_err(|(key, reason)| exp.invalid(key, reason))?;
    let mut checked: Vec<(Hyperbox<N>, [Vec<f64>; M], Arc<BoundCheck>)> = Vec::new();
    let using = rows.iter_mut().filter(|r| {
        matches!(r.method, RowMethod::GrowthBound) && r.growth_bound == BoundScope::Given
    });
    for plan in using {
        let seen = checked
            .iter()
            .find(|(d, v, _)| *d == plan.domain && *v == plan.input_values);
        if let Some((_, _, check)) = seen {
            plan.given_check = Some(check.clone());
            continue;
        }
        let inputs: Vec<Vec<f64>> = plan.actions().inputs().iter().map(|u| u.to_vec()).collect();
        for u in &inputs {
            if let Err((i, j, v)) = given_at(&entries, u) {
                return Err(exp.invalid(
                    format!("system.growth_bound.matrix[{i}][{j}]"),
                    format!(
                        "is {v} at input {u:?}: an entry must be a finite number at every input"
                    ),
                ));
            }
        }
        let result = Arc::new(check(
            model,
            &entries,
            (&plan.domain.lower, &plan.domain.upper),
            &inputs,
            given.samples,
            given.seed,
        ));
        checked.push((plan.domain, plan.input_values.clone(), result.clone()));
        plan.given_check = Some(result);
    }
    Ok(())
}

/// The file's closed-form flow checked, before any work, over every row's X, at every input
/// of every row and across the input box, for times up to the longest timestep a row or the
/// file's timestep search may hold: a wrong flow is refused.
pub(super) fn check_flow<const N: usize, const M: usize>(
    exp: &Experiment,
    model: &Model,
    rows: &[RowPlan<N, M>],
    input_box: &Hyperbox<M>,
) -> Result<Option<FlowCheck>, ConfigError> {
    let Some(first) = rows.first() else {
        return Ok(None);
    };
    let mut region = first.domain;
    let mut inputs: Vec<Vec<f64>> = Vec::new();
    let mut seen: HashSet<Vec<u64>> = HashSet::new();
    let mut t_max: f64 = 0.0;
    for plan in rows {
        for i in 0..N {
            region.lower[i] = region.lower[i].min(plan.domain.lower[i]);
            region.upper[i] = region.upper[i].max(plan.domain.upper[i]);
        }
        for u in plan.actions().inputs() {
            if seen.insert(u.iter().map(|v| v.to_bits()).collect()) {
                inputs.push(u.to_vec());
            }
        }
        t_max = plan.timesteps.iter().copied().fold(t_max, f64::max);
    }
    if let Some(tune) = &exp.config.tune {
        t_max = tune.candidates.iter().copied().fold(t_max, f64::max);
    }
    flow_checked(exp, model, &region, &inputs, input_box, t_max)
}

/// The flow checked again for a timestep search whose candidates reach beyond the times
/// the plan checked (`tempo tune --candidates`), over X and the input box.
pub fn check_flow_to<const N: usize, const M: usize>(
    exp: &Experiment,
    domain: &Hyperbox<N>,
    input_box: &Hyperbox<M>,
    t_max: f64,
) -> Result<Option<FlowCheck>, ConfigError> {
    match exp.config.system.equations() {
        Ok(model) => flow_checked(exp, &model, domain, &[], input_box, t_max),
        Err(_) => Ok(None),
    }
}

fn flow_checked<const N: usize, const M: usize>(
    exp: &Experiment,
    model: &Model,
    region: &Hyperbox<N>,
    inputs: &[Vec<f64>],
    input_box: &Hyperbox<M>,
    t_max: f64,
) -> Result<Option<FlowCheck>, ConfigError> {
    let Some(flow) = &model.flow else {
        return Ok(None);
    };
    flow.check(
        (&region.lower, &region.upper),
        inputs,
        (&input_box.lower, &input_box.upper),
        t_max,
        &model.states,
    )
    .map(Some)
    .map_err(|r| exp.invalid(r.key, r.message))
}
