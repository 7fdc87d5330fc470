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

use super::error::RunError;
use super::options::results_dir;
use super::progress::progress_bar;
use crate::abstraction::{Abstraction, ActionId, ActionSet, GrowthBound};
use crate::output::tune::write_tune;
use crate::plan::check_flow_to;
use crate::plan::models::cost_model;
use crate::plan::schema::TuneConfig;
use crate::plan::search::{TuneError, TuneSettings, check_settings, inputs_per_dim};
use crate::plan::{Experiment, Problem, RowPlan, SystemTask, with_system};

use crate::cost::CostModel;
use crate::geometry::Hyperbox;
use crate::grid::CellId;
use crate::spec::BetweenSamples;
use crate::synthesis::product::Product;
use crate::synthesis::{SynthesisOptions, worst_case_value_restricted};
use crate::system::ControlSystem;
use std::time::Instant;

pub use crate::tune_result::{Evaluation, Search, TuneOutcome};
use indicatif::ProgressStyle;
use std::path::Path;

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
    /// Temporal logic: the product of the pass's abstraction with the automaton.
    product: Option<Product>,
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
    let spec = plan.abstract_spec(&grid);
    let letters = plan.cell_letters(&grid);
    let safe = (plan.between_samples == BetweenSamples::Avoid).then(|| plan.spec.safe_set(&grid));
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
        let product = match (&plan.ltl, &letters) {
            (Some(ltl), Some(letters)) => Some(
                Product::new(&abstraction, &ltl.dfa, letters, &spec.initial)
                    .expect("the plan refuses automata with more states than the product tracks"),
            ),
            _ => None,
        };
        Ok(Pass {
            inputs_per_dim: k,
            actions,
            abstraction,
            transitions,
            build_s,
            product,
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
        let allowed = |a: ActionId| in_set[actions.split(a).1];
        let started = Instant::now();
        // Temporal logic: the same search on the product, a run's start in each cell its
        // value there.
        let (guarantee, domain) = match (&pass.product, &letters) {
            (Some(product), Some(letters)) => {
                let solution = product.solve_restricted(transition_cost, allowed);
                let domain = product.from_start(&solution, letters).domain_size();
                (solution.guarantee(&product.spec), domain)
            }
            _ => {
                let solution = worst_case_value_restricted(
                    &pass.abstraction,
                    &spec,
                    transition_cost,
                    |_, a| allowed(a),
                    SynthesisOptions::default(),
                );
                (solution.guarantee(&spec), solution.domain_size())
            }
        };
        let solve_s = started.elapsed().as_secs_f64();
        let mut timesteps: Vec<f64> = chosen.iter().map(|&c| candidates[c]).collect();
        timesteps.sort_by(f64::total_cmp);
        Evaluation {
            step,
            timesteps,
            inputs_per_dim: pass.inputs_per_dim,
            actions: actions.inputs().len() * chosen.len(),
            transitions: chosen.iter().map(|&c| pass.transitions[c]).sum(),
            guarantee,
            domain,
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

/// The row whose system, grid and specification a timestep search uses; the tuned row is
/// built from it, by the search and again by a merge.
pub(super) fn tune_base<'a, const N: usize, const M: usize>(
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
pub(super) fn search_timesteps<S, const N: usize, const M: usize>(
    exp: &Experiment,
    system: &S,
    problem: &Problem<N, M>,
    cost: &dyn CostModel<N, M>,
    config: &TuneConfig,
    dir: &Path,
    show_progress: bool,
) -> Result<(TuneOutcome, RowPlan<N, M>), RunError>
where
    S: ControlSystem<N, M>,
{
    let base = tune_base(exp, problem, config)?;
    // The flow was checked for the rows' and the file's search's timesteps; candidates
    // given on the command line may hold an input longer.
    let longest = config.candidates.iter().copied().fold(0.0, f64::max);
    if let Some(checked) = &problem.flow_check
        && longest > checked.checked_to
    {
        check_flow_to(exp, &base.domain, &problem.input_box, longest)?;
    }
    let settings = TuneSettings {
        budget: config.budget,
        candidates: config.candidates.clone(),
        search: config.search,
    };
    let bar = progress_bar(exp, "timestep search", show_progress);
    bar.set_style(
        ProgressStyle::with_template("{prefix} {spinner} {pos} sets evaluated: {msg}")
            .expect("a valid template"),
    );
    let outcome = tune(system, base, &problem.input_box, cost, &settings, |e| {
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
    write_tune(dir, &outcome)?;
    let row = tuned_row(base, &problem.input_box, &outcome);
    Ok((outcome, row))
}

/// `tempo tune`: the timestep search of `config` on an experiment's row, its files written
/// to `out_dir/<experiment>`.
pub fn tune_experiment(
    exp: &Experiment,
    config: &TuneConfig,
    quick: bool,
    out_dir: &Path,
    show_progress: bool,
) -> Result<TuneOutcome, RunError> {
    struct Tune<'a> {
        exp: &'a Experiment,
        config: &'a TuneConfig,
        quick: bool,
        out_dir: &'a Path,
        show_progress: bool,
    }
    impl SystemTask for Tune<'_> {
        type Output = Result<TuneOutcome, RunError>;
        fn run<S, const N: usize, const M: usize>(self, system: &S) -> Self::Output
        where
            S: ControlSystem<N, M>,
        {
            let problem = Problem::<N, M>::new(self.exp, self.quick)?;
            let cost = cost_model::<N, M>(&self.exp.config.cost);
            let dir = results_dir(self.out_dir, self.exp)?;
            let (outcome, _) = search_timesteps(
                self.exp,
                system,
                &problem,
                cost.as_ref(),
                self.config,
                &dir,
                self.show_progress,
            )?;
            Ok(outcome)
        }
    }
    with_system(
        &exp.config.system,
        Tune {
            exp,
            config,
            quick,
            out_dir,
            show_progress,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_values_are_even_and_include_both_ends() {
        assert_eq!(even_values(-6.0, 6.0, 9)[1], -4.5);
        assert_eq!(even_values(-1.0, 1.0, 1), vec![0.0]);
    }
}
