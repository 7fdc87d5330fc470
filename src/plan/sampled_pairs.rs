//! How many transitions a growth-bound row will have, estimated from a seeded sample of its
//! (cell, input) pairs built as the builder builds them: the centre's flow, the radius, the
//! reading's error, and the cells the box meets where it stays in X.
//!
//! The cells a box can span bound the transitions from above, but on a problem where most
//! actions leave X (the aircraft keeps 1 cell in 20) that bound is 2.4x the transitions
//! built; the sample sees which pairs are unavailable.

use super::problem::RowPlan;
use crate::abstraction::{ActionId, GrowthBound};
use crate::geometry::Hyperbox;
use crate::grid::CellId;
use crate::integrate::Schedule;
use crate::system::ControlSystem;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};

/// (cell, input) pairs drawn; each gives one pair per timestep.
const SAMPLED_INPUT_PAIRS: usize = 2048;

/// What a seeded sample of a row's (cell, action) pairs finds, per pair, each a mean plus
/// three standard errors (an estimate the row exceeds rarely); an unavailable pair (its box
/// leaves X) counts 0 in both.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampledPairs {
    /// Successor cells.
    pub successors: f64,
    /// Cells of the successor block across the dimensions that are not invariant: the
    /// classes of cells a repeating block's window covers.
    pub classes_covered: f64,
}

/// A running mean and its standard error.
#[derive(Default)]
struct Mean {
    sum: f64,
    sum_sq: f64,
    n: f64,
}

impl Mean {
    fn add(&mut self, x: f64) {
        self.sum += x;
        self.sum_sq += x * x;
        self.n += 1.0;
    }

    /// The mean plus three standard errors.
    fn upper(&self) -> f64 {
        if self.n == 0.0 {
            return 0.0;
        }
        let mean = self.sum / self.n;
        let variance = (self.sum_sq / self.n - mean * mean).max(0.0);
        mean + 3.0 * (variance / self.n).sqrt()
    }
}

/// [`SampledPairs`] of a row.
pub fn sampled_pairs<S, const N: usize, const M: usize>(
    system: &S,
    plan: &RowPlan<N, M>,
) -> SampledPairs
where
    S: ControlSystem<N, M>,
{
    let grid = plan.grid();
    let actions = plan.actions();
    let none = SampledPairs {
        successors: 0.0,
        classes_covered: 0.0,
    };
    let Ok(schedule) = Schedule::new(actions.timesteps(), plan.max_substep) else {
        return none;
    };
    let invariant = system.invariant_dims();
    let radii = GrowthBound::radii(system, &grid, &actions);
    let z = system.uncertainty().measurement_error;
    let taus = actions.timesteps().len();
    let inputs = actions.inputs().len();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x005a_3f1e_u64 ^ grid.num_cells() as u64);
    let mut ends = vec![[0.0; N]; taus];
    let (mut successors, mut classes) = (Mean::default(), Mean::default());
    for _ in 0..SAMPLED_INPUT_PAIRS {
        let cell = CellId(rng.random_range(0..grid.num_cells() as u32));
        let input = rng.random_range(0..inputs);
        let terms = system.input_terms(&actions.inputs()[input]);
        schedule.flow(system, &terms, &grid.centre(cell), &mut ends);
        for (t, end) in ends.iter().enumerate() {
            let action: ActionId = actions.action(input, t);
            let r = radii[action.index()];
            let reach = Hyperbox::around(end, &std::array::from_fn(|i| r[i] + z[i]));
            let block = grid
                .contains_box(&reach)
                .then(|| grid.cells_meeting(&reach))
                .flatten();
            successors.add(block.map_or(0.0, |b| b.len() as f64));
            classes.add(block.map_or(0.0, |b| {
                (0..N)
                    .filter(|&i| !invariant[i])
                    .map(|i| f64::from(b.hi[i] - b.lo[i] + 1))
                    .product()
            }));
        }
    }
    SampledPairs {
        successors: successors.upper(),
        classes_covered: classes.upper(),
    }
}
