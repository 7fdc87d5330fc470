//! Growth-bound soundness: sampled Jacobians against the growth-bound matrix, and sampled
//! trajectories against growth-bound successors.

use crate::abstraction::{Abstraction, ActionId, ActionSet, BoundScope, GrowthBound};
use crate::geometry::Hyperbox;
use crate::grid::{CellId, Grid};
use crate::integrate::Schedule;
use crate::safe_set::SafeSet;
use crate::system::{ControlSystem, GrowthMatrix, Input, State};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};

/// A uniform sample of a box (a degenerate dimension gives its single value). A width too
/// large for a float (`[-1e308, 1e308]`) is sampled as a mix of its ends, which cannot
/// overflow; every other width as before, so seeded samples do not change.
pub fn sample_box<const N: usize>(rng: &mut impl RngExt, b: &Hyperbox<N>) -> [f64; N] {
    std::array::from_fn(|i| {
        let (lo, hi) = (b.lower[i], b.upper[i]);
        match (lo < hi, (hi - lo).is_finite()) {
            (true, true) => rng.random_range(lo..=hi),
            (true, false) => {
                let t: f64 = rng.random();
                lo * (1.0 - t) + hi * t
            }
            (false, _) => lo,
        }
    })
}

/// The worst disagreement between a sampled Jacobian entry and the growth-bound matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct JacobianViolation {
    pub state: Vec<f64>,
    pub input: Vec<f64>,
    pub row: usize,
    pub col: usize,
    /// `df_row/dx_col` by central differences (its absolute value off the diagonal).
    pub sampled: f64,
    pub bound: f64,
}

/// Inputs a Jacobian check draws at most: `L(u)` is enclosed once for each, not once per
/// sample.
pub const JACOBIAN_CHECK_INPUTS: usize = 16;

/// Samples `samples` (state, input) pairs uniformly in the boxes (the inputs from
/// [`JACOBIAN_CHECK_INPUTS`] draws, each bounded once), differentiates `f` by central
/// differences, and returns the entry that exceeds `L(u)` the most, if any does.
///
/// The two points of a difference lie inside the state box (the step is at most a quarter
/// of its width, and shortened at its faces), so by the mean value theorem the quotient is
/// a derivative at a point of the box: only rounding can put it above a true bound. The
/// tolerance is `1e-5 (1 + |L_ij|)`, well above the quotient's truncation error, plus the
/// rounding error of the difference of the two values of `f`.
pub fn jacobian_violation<S, const N: usize, const M: usize>(
    system: &S,
    states: &Hyperbox<N>,
    inputs: &Hyperbox<M>,
    samples: usize,
    seed: u64,
) -> Option<JacobianViolation>
where
    S: ControlSystem<N, M>,
{
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let drawn: Vec<(Input<M>, GrowthMatrix<N>)> = (0..samples.min(JACOBIAN_CHECK_INPUTS))
        .map(|_| {
            let u = sample_box(&mut rng, inputs);
            (u, system.growth_bound(&u, states))
        })
        .collect();
    let mut worst: Option<(f64, JacobianViolation)> = None;
    for k in 0..samples {
        let x = sample_box(&mut rng, states);
        let (u, l) = &drawn[k % drawn.len()];
        for col in 0..N {
            let (lo, hi) = (states.lower[col], states.upper[col]);
            let natural = 1e-6 * (1.0 + x[col].abs());
            let (minus_at, plus_at) = if hi > lo {
                let h = natural.min(0.25 * (hi - lo));
                ((x[col] - h).max(lo), (x[col] + h).min(hi))
            } else {
                (x[col] - natural, x[col] + natural)
            };
            let step = plus_at - minus_at;
            if step.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                continue;
            }
            let mut plus = x;
            let mut minus = x;
            plus[col] = plus_at;
            minus[col] = minus_at;
            let fp = system.vector_field(&plus, u);
            let fm = system.vector_field(&minus, u);
            for row in 0..N {
                let d = (fp[row] - fm[row]) / step;
                let sampled = if row == col { d } else { d.abs() };
                let bound = l[(row, col)];
                let rounding = 8.0 * f64::EPSILON * (fp[row].abs() + fm[row].abs()) / step;
                let excess = sampled - bound - 1e-5 * (1.0 + bound.abs()) - rounding;
                if excess > 0.0 && worst.as_ref().is_none_or(|w| excess > w.0) {
                    worst = Some((
                        excess,
                        JacobianViolation {
                            state: x.to_vec(),
                            input: u.to_vec(),
                            row,
                            col,
                            sampled,
                            bound,
                        },
                    ));
                }
            }
        }
    }
    worst.map(|w| w.1)
}

/// What sampled trajectories say about a growth-bound abstraction.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct EscapeReport {
    pub pairs_checked: u64,
    pub samples: u64,
    /// Pairs with at least one sampled endpoint outside its successor cells.
    pub escaping_pairs: u64,
    pub escaping_samples: u64,
    /// Largest distance of an endpoint outside the predicted box `phi(tau, c, u) +- r(tau)`,
    /// per dimension in units of the cell size (0 when none is outside).
    pub max_excess_cells: f64,
    /// One escaping sample: (cell, action, start state, end state).
    pub example: Option<(CellId, ActionId, Vec<f64>, Vec<f64>)>,
    /// Under `avoid`: samples whose fine path met an obstacle or left the state box at some
    /// fine step up to `tau` although the reach tube made the action available (0 for a
    /// sound tube); `None` under `ignore`, where nothing is claimed between samples.
    #[serde(default)]
    pub unsafe_samples: Option<u64>,
}

/// Picks `pairs` random available (cell, action) pairs of a growth-bound abstraction, samples
/// `per_pair` states in each cell (corners included), integrates them with RK4 at substep
/// `fine_substep` (much finer than the builder's), and checks that every endpoint lies in
/// the domain and in a successor cell; with `safe` (`avoid`), also that every fine state on
/// the way stays in it.
#[allow(clippy::too_many_arguments)]
pub fn growth_bound_escapes<S, const N: usize, const M: usize>(
    system: &S,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
    abstraction: &Abstraction,
    pairs: usize,
    per_pair: usize,
    fine_substep: f64,
    seed: u64,
    safe: Option<&SafeSet<N>>,
) -> EscapeReport
where
    S: ControlSystem<N, M>,
{
    growth_bound_escapes_under(
        system,
        grid,
        actions,
        abstraction,
        (pairs, per_pair),
        fine_substep,
        seed,
        safe,
        BoundScope::Global,
    )
}

/// [`growth_bound_escapes`] of an abstraction built under `scope`: an escape's excess is
/// measured against the radius of the bound the row was built with (the file's matrix
/// under [`BoundScope::Given`]).
#[allow(clippy::too_many_arguments)]
pub fn growth_bound_escapes_under<S, const N: usize, const M: usize>(
    system: &S,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
    abstraction: &Abstraction,
    (pairs, per_pair): (usize, usize),
    fine_substep: f64,
    seed: u64,
    safe: Option<&SafeSet<N>>,
    scope: BoundScope,
) -> EscapeReport
where
    S: ControlSystem<N, M>,
{
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let radii = GrowthBound::radii_under(system, grid, actions, scope);
    let mut report = EscapeReport {
        unsafe_samples: safe.map(|_| 0),
        ..EscapeReport::default()
    };
    let (mut states, mut last) = (Vec::new(), [[0.0; N]]);
    let mut attempts = 0;
    while (report.pairs_checked as usize) < pairs && attempts < 100 * pairs {
        attempts += 1;
        let cell = CellId(rng.random_range(0..grid.num_cells() as u32));
        let action = ActionId(rng.random_range(0..actions.len() as u32));
        let successors = abstraction.successors(cell, action);
        if successors.is_empty() {
            continue;
        }
        report.pairs_checked += 1;
        let (input, t) = actions.split(action);
        let u: Input<M> = actions.inputs()[input];
        let tau = actions.timesteps()[t];
        let schedule = Schedule::new(&[tau], fine_substep).expect("positive timestep");
        let terms = system.input_terms(&u);
        let cell_box = grid.cell_box(cell);
        let centre = grid.centre(cell);
        let mut predicted_centre = [[0.0; N]];
        schedule.flow(system, &terms, &centre, &mut predicted_centre);
        let predicted = Hyperbox::around(&predicted_centre[0], &radii[action.index()]);
        let mut escaped = false;
        for k in 0..per_pair {
            let x0: State<N> = if k < (1 << N) {
                std::array::from_fn(|i| {
                    if k >> i & 1 == 1 {
                        cell_box.upper[i]
                    } else {
                        cell_box.lower[i]
                    }
                })
            } else {
                sample_box(&mut rng, &cell_box)
            };
            let end = match safe {
                None => {
                    schedule.flow(system, &terms, &x0, &mut last);
                    last[0]
                }
                Some(safe) => {
                    schedule.flow_dense(system, &terms, &x0, &mut states, &mut last);
                    if !states.iter().all(|x| safe.contains_point(x)) {
                        *report.unsafe_samples.get_or_insert(0) += 1;
                    }
                    last[0]
                }
            };
            report.samples += 1;
            let inside = grid.cell_of(&end).is_some_and(|c| successors.contains(c));
            let excess = (0..N)
                .map(|i| {
                    let out = (predicted.lower[i] - end[i]).max(end[i] - predicted.upper[i]);
                    out.max(0.0) / grid.cell_size()[i]
                })
                .fold(0.0, f64::max);
            report.max_excess_cells = report.max_excess_cells.max(excess);
            if !inside {
                report.escaping_samples += 1;
                escaped = true;
                if report.example.is_none() {
                    report.example = Some((cell, action, x0.to_vec(), end.to_vec()));
                }
            }
        }
        if escaped {
            report.escaping_pairs += 1;
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::sample_box;
    use crate::geometry::Hyperbox;
    use rand::SeedableRng;
    use rand::rngs::Xoshiro256PlusPlus;

    #[test]
    fn a_box_wider_than_a_float_is_sampled_inside_it_without_a_panic() {
        let b = Hyperbox::new([-1e308, 0.0], [1e308, 1.0]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        for _ in 0..1000 {
            let x = sample_box(&mut rng, &b);
            assert!(x.iter().all(|v| v.is_finite()), "{x:?}");
            assert!(b.contains_point(&x), "{x:?}");
        }
    }
}
