//! Choosing the timestep set: a search over sets of candidate timesteps, each with the input
//! grid resized to an action budget, for the lowest worst-case guarantee on one row's
//! system, grid, specification, cost and growth bound.
//!
//! A set `T` gets `k = floor((budget / |T|)^(1/M))` evenly spaced inputs per input dimension
//! (both ends included: `k = 9` on `[-6, 6]` is the pendulum's step 1.5, `k = 41` its step
//! 0.3), so every set has at most `budget` actions. All sets of one size share `k`, so one
//! abstraction over the `k`-grid and every candidate serves them all (one integration pass
//! to the longest candidate); a set is then one solve restricted to its actions.
//!
//! - `Greedy`: forward selection. The first step evaluates every single candidate; each
//!   later step adds to the best set so far each remaining candidate; the search stops
//!   when no addition improves on the best or the budget leaves less than one input.
//! - `Exhaustive`: every non-empty subset within the budget.
//!
//! Sets compare by guarantee, then (when infeasible) by the larger controller domain, then
//! by the order evaluated.

use super::problem::RowPlan;
use crate::abstraction::{
    Abstraction, AbstractionError, ActionId, ActionSet, GrowthBound, InputGridError,
};

use crate::cost::CostModel;
use crate::geometry::Hyperbox;
use crate::grid::CellId;
use crate::spec::{AbstractSpec, BetweenSamples};
use crate::synthesis::{SynthesisOptions, worst_case_value_restricted};
use crate::system::ControlSystem;
use std::time::Instant;

pub use crate::tune_result::{Evaluation, Search, TuneOutcome};

/// What to search.
#[derive(Clone, Debug, PartialEq)]
pub struct TuneSettings {
    /// At most this many actions (inputs x timesteps) per set.
    pub budget: usize,
    /// The candidate timesteps [s], distinct and positive.
    pub candidates: Vec<f64>,
    pub search: Search,
}

/// Why a search could not run.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    #[error("the candidate timesteps are empty")]
    NoCandidates,
    #[error("candidate timestep {0} is not positive and finite")]
    BadCandidate(f64),
    #[error("candidate timestep {0} is listed twice")]
    RepeatedCandidate(f64),
    #[error("a budget of {0} actions leaves no input for a single timestep")]
    BudgetTooSmall(usize),
    #[error("an exhaustive search over {0} candidates is more than 2^16 sets: use greedy")]
    TooManySubsets(usize),
    #[error(transparent)]
    Inputs(#[from] InputGridError),
    #[error(transparent)]
    Abstraction(#[from] AbstractionError),
}

/// Inputs per dimension for a set of `size` timesteps within `budget` actions.
pub fn inputs_per_dim(budget: usize, size: usize, input_dims: usize) -> usize {
    let per_set = budget / size;
    let mut k = (per_set as f64).powf(1.0 / input_dims as f64).floor() as usize;
    // Guard the floating root against rounding either way.
    while (k + 1).pow(input_dims as u32) <= per_set {
        k += 1;
    }
    while k > 0 && k.pow(input_dims as u32) > per_set {
        k -= 1;
    }
    k
}

/// `k` evenly spaced values over `[lo, hi]`, both ends included (the centre for `k = 1`).
fn even_values(lo: f64, hi: f64, k: usize) -> Vec<f64> {
    if k == 1 {
        return vec![0.5 * (lo + hi)];
    }
    (0..k)
        .map(|i| lo + (hi - lo) * i as f64 / (k - 1) as f64)
        .collect()
}

/// The shared abstraction of one set size: every candidate on the `k`-grid.
struct Pass<const M: usize> {
    /// Inputs per dimension of every set of this size.
    inputs_per_dim: usize,
    actions: ActionSet<M>,
    abstraction: Abstraction,
    /// Transitions per candidate timestep.
    transitions: Vec<u64>,
    build_s: f64,
}

/// Runs the search on `plan`'s system, grid, specification and growth bound.
pub fn tune<S, const N: usize, const M: usize>(
    system: &S,
    plan: &RowPlan<N, M>,
    input_box: &Hyperbox<M>,
    cost: &dyn CostModel<N, M>,
    settings: &TuneSettings,
    mut progress: impl FnMut(&Evaluation),
) -> Result<TuneOutcome, TuneError>
where
    S: ControlSystem<N, M>,
{
    check_settings(settings, M).map_err(|(_, e)| e)?;
    let candidates = &settings.candidates;
    let grid = plan.grid();
    let spec = AbstractSpec::new(&grid, &plan.spec);
    let safe =
        (plan.between_samples == BetweenSamples::Avoid).then(|| plan.spec.safe_set(plan.domain));
    let builder = GrowthBound {
        bound: plan.growth_bound,
        ..GrowthBound::new(plan.max_substep)
    };
    // Checked above: a single timestep has at least one input.
    let max_size = (1..=candidates.len())
        .take_while(|&s| inputs_per_dim(settings.budget, s, M) >= 1)
        .last()
        .unwrap_or(1);
    let pass_for = |size: usize| -> Result<Pass<M>, TuneError> {
        let k = inputs_per_dim(settings.budget, size, M);
        let axes: [Vec<f64>; M] =
            std::array::from_fn(|d| even_values(input_box.lower[d], input_box.upper[d], k));
        let actions = ActionSet::product(&axes, candidates.to_vec())?;
        let started = Instant::now();
        let abstraction = builder.build_within(system, &grid, &actions, safe.as_ref(), &|_| {})?;
        let build_s = started.elapsed().as_secs_f64();
        let transitions = abstraction
            .stats()
            .per_timestep
            .iter()
            .map(|t| t.transitions)
            .collect();
        Ok(Pass {
            inputs_per_dim: k,
            actions,
            abstraction,
            transitions,
            build_s,
        })
    };
    let evaluate = |pass: &Pass<M>, chosen: &[usize], step: usize| -> Evaluation {
        let mut in_set = vec![false; candidates.len()];
        for &c in chosen {
            in_set[c] = true;
        }
        let actions = &pass.actions;
        let transition_cost = |cell: CellId, a: ActionId| {
            cost.abstract_cost(&grid.cell_box(cell), actions.input(a), actions.timestep(a))
        };
        let started = Instant::now();
        let solution = worst_case_value_restricted(
            &pass.abstraction,
            &spec,
            transition_cost,
            |_, a| in_set[actions.split(a).1],
            SynthesisOptions::default(),
        );
        let solve_s = started.elapsed().as_secs_f64();
        let mut timesteps: Vec<f64> = chosen.iter().map(|&c| candidates[c]).collect();
        timesteps.sort_by(f64::total_cmp);
        Evaluation {
            step,
            timesteps,
            inputs_per_dim: pass.inputs_per_dim,
            actions: actions.inputs().len() * chosen.len(),
            transitions: chosen.iter().map(|&c| pass.transitions[c]).sum(),
            guarantee: solution.guarantee(&spec),
            domain: solution.domain_size(),
            pass_build_s: pass.build_s,
            solve_s,
        }
    };
    let mut evaluations: Vec<Evaluation> = Vec::new();
    let mut record = |e: Evaluation, evaluations: &mut Vec<Evaluation>| {
        progress(&e);
        evaluations.push(e);
    };
    match settings.search {
        Search::Greedy => {
            let mut chosen: Vec<usize> = Vec::new();
            let mut best: Option<Evaluation> = None;
            for size in 1..=max_size {
                let pass = pass_for(size)?;
                let mut step_best: Option<(usize, Evaluation)> = None;
                for c in (0..candidates.len()).filter(|c| !chosen.contains(c)) {
                    let mut set = chosen.clone();
                    set.push(c);
                    let e = evaluate(&pass, &set, size);
                    if step_best.as_ref().is_none_or(|(_, b)| e.better_than(b)) {
                        step_best = Some((c, e.clone()));
                    }
                    record(e, &mut evaluations);
                }
                let Some((c, e)) = step_best else { break };
                if best.as_ref().is_some_and(|b| !e.better_than(b)) {
                    break; // no addition improves on the best set
                }
                chosen.push(c);
                best = Some(e);
            }
        }
        Search::Exhaustive => {
            for size in 1..=max_size {
                let pass = pass_for(size)?;
                for mask in 1u32..(1 << candidates.len()) {
                    if mask.count_ones() as usize != size {
                        continue;
                    }
                    let set: Vec<usize> = (0..candidates.len())
                        .filter(|c| mask >> c & 1 == 1)
                        .collect();
                    let e = evaluate(&pass, &set, size);
                    record(e, &mut evaluations);
                }
            }
        }
    }
    let mut best = 0;
    for (i, e) in evaluations.iter().enumerate() {
        if e.better_than(&evaluations[best]) {
            best = i;
        }
    }
    Ok(TuneOutcome { evaluations, best })
}

/// The row that runs the best set found through the whole pipeline (closed loop included):
/// `base` with the best set's timesteps and input grid.
pub fn tuned_row<const N: usize, const M: usize>(
    base: &RowPlan<N, M>,
    input_box: &Hyperbox<M>,
    outcome: &TuneOutcome,
) -> RowPlan<N, M> {
    let best = outcome.best();
    let label = format!("tuned: {}", best.label());
    RowPlan {
        group: label.clone(),
        label,
        setting: Vec::new(),
        timesteps: best.timesteps.clone(),
        input_values: std::array::from_fn(|d| {
            even_values(input_box.lower[d], input_box.upper[d], best.inputs_per_dim)
        }),
        paper: None,
        ..base.clone()
    }
}

/// The search as a Markdown table (printed by `tempo tune`, and in the report).
pub fn tune_table(outcome: &TuneOutcome) -> String {
    let mut out = String::from(
        "| step | timesteps | inputs per dim | actions | transitions | guarantee | domain cells | \
         pass build s | solve s |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for (i, e) in outcome.evaluations.iter().enumerate() {
        let mark = if i == outcome.best { "**" } else { "" };
        out += &format!(
            "| {} | {mark}{}{mark} | {} | {} | {} | {mark}{}{mark} | {} | {:.2} | {:.2} |\n",
            e.step,
            e.label(),
            e.inputs_per_dim,
            e.actions,
            e.transitions,
            e.guarantee
                .map_or("infeasible".to_string(), |g| format!("{g:.2}")),
            e.domain,
            e.pass_build_s,
            e.solve_s,
        );
    }
    out
}

/// `tune.csv`: every evaluated set, in order, the best marked.
pub fn tune_csv(outcome: &TuneOutcome) -> String {
    let mut out = String::from(
        "step,timesteps,inputs_per_dim,actions,transitions,guarantee,domain,pass_build_s,\
         solve_s,best\n",
    );
    for (i, e) in outcome.evaluations.iter().enumerate() {
        out += &format!(
            "{},\"{}\",{},{},{},{},{},{:.3},{:.3},{}\n",
            e.step,
            e.label(),
            e.inputs_per_dim,
            e.actions,
            e.transitions,
            e.guarantee
                .map_or("infeasible".to_string(), |g| format!("{g:.6}")),
            e.domain,
            e.pass_build_s,
            e.solve_s,
            i == outcome.best
        );
    }
    out
}

/// Whether a search can run, and which setting is wrong if not (`tune.candidates`,
/// `tune.budget`, `tune.search`).
pub fn check_settings(
    settings: &TuneSettings,
    input_dims: usize,
) -> Result<(), (&'static str, TuneError)> {
    checked_candidates(settings).map_err(|e| ("tune.candidates", e))?;
    if inputs_per_dim(settings.budget, 1, input_dims) == 0 {
        return Err(("tune.budget", TuneError::BudgetTooSmall(settings.budget)));
    }
    if settings.search == Search::Exhaustive && settings.candidates.len() > 16 {
        return Err((
            "tune.search",
            TuneError::TooManySubsets(settings.candidates.len()),
        ));
    }
    Ok(())
}

fn checked_candidates(settings: &TuneSettings) -> Result<(), TuneError> {
    if settings.candidates.is_empty() {
        return Err(TuneError::NoCandidates);
    }
    let mut seen: Vec<f64> = Vec::new();
    for &c in &settings.candidates {
        if !(c.is_finite() && c > 0.0) {
            return Err(TuneError::BadCandidate(c));
        }
        if seen.contains(&c) {
            return Err(TuneError::RepeatedCandidate(c));
        }
        seen.push(c);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_grids_fit_the_budget() {
        assert_eq!(inputs_per_dim(45, 1, 1), 45);
        assert_eq!(inputs_per_dim(45, 5, 1), 9);
        assert_eq!(inputs_per_dim(49, 1, 2), 7);
        assert_eq!(inputs_per_dim(49, 3, 2), 4);
        assert_eq!(inputs_per_dim(48, 3, 2), 4);
        assert_eq!(inputs_per_dim(49, 5, 2), 3);
        assert_eq!(inputs_per_dim(3, 4, 1), 0);
        assert_eq!(even_values(-6.0, 6.0, 9)[1], -4.5);
        assert_eq!(even_values(-1.0, 1.0, 1), vec![0.0]);
    }
}
