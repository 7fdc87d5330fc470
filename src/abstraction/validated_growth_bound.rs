//! The growth-bound abstraction with every link of its chain validated: the successors of
//! `(q, (u, tau))` provably hold every state the true system reaches from `q` (grown by the
//! measurement error) under `u` held for exactly `tau`, in exact arithmetic.
//!
//! The chain, for a cell of centre `c` and start radius `r0 = eta / 2 + z` (rounded up):
//! 1. **The centre.** [`crate::validated`] encloses the exact flow from `c` in a box at
//!    `tau` (a Taylor expansion with its remainder over an a-priori enclosure, in outward
//!    interval arithmetic), instead of RK4's point.
//! 2. **The region of the Jacobian bound.** A-priori enclosures from the whole start box
//!    `c +- r0`, each substep starting from the last one's, hold every trajectory from it
//!    ([`crate::validated::hull_trajectory`]): `L(u)` is bounded over their hull up to
//!    `tau` (the growth-bound lemma needs the bound on a convex set that holds both
//!    trajectories), instead of over X.
//! 3. **The radius.** [`crate::radius_enclosure`] bounds `exp(L tau) r0` from above with
//!    every rounding directed up.
//! 4. **The box and its cells.** The successor box is the centre box grown by the radius
//!    and `z`, its ends rounded outward; a box that leaves X makes the action unavailable,
//!    and the cells that meet it are its successors (`cells_meeting` rounds outward too).
//!
//! Substep times are intervals: `i h` is not exact in floating point, the timestep is.
//! A pair the integrator cannot enclose (a kink of `abs` or `min` inside the region, a
//! field that blows up within the step) is unavailable: nothing is claimed for it, and
//! [`ValidatedStats`] counts it. Systems with an additive disturbance are refused for now:
//! a disturbance signal has no Taylor series, and its validated treatment is not built.
//!
//! The cost is that of interval Taylor arithmetic at every substep, twice per pair, with no
//! replay along invariant dimensions: many times an RK4 build.

use super::{
    Abstraction, AbstractionBuilder, AbstractionError, ActionSet, Progress, check_actions,
};
use crate::geometry::Hyperbox;
use crate::grid::{CellId, Grid};
use crate::integrate::Schedule;
use crate::interval::Interval;
use crate::radius_enclosure::{RadiusEnclosure, add_up};
use crate::system::{ControlSystem, Input, State};
use crate::validated::{hull_trajectory, trajectory};
use rayon::prelude::*;

const CELLS_PER_CHUNK: usize = 64;

/// The validated growth-bound builder.
#[derive(Clone, Copy, Debug)]
pub struct ValidatedGrowthBound {
    /// Longest substep [s]: the validated integrator's step, split further where its
    /// a-priori enclosure needs it.
    pub max_substep: f64,
}

/// What a validated build could not prove.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ValidatedStats {
    /// (cell, input) pairs whose trajectories could not be enclosed: every action of the
    /// input is unavailable in the cell.
    pub unproved_pairs: u64,
}

/// Per segment, the lengths of its substeps as intervals (the last one ending exactly at
/// the timestep), and the timestep's index.
fn substep_lengths(schedule: &Schedule) -> Result<Vec<(Vec<Interval>, usize)>, AbstractionError> {
    let invalid = |_| AbstractionError::NotValidatable("finite substep times");
    let mut start = 0.0;
    let mut out = Vec::new();
    for (h, steps, end, timestep) in schedule.segments() {
        let at = |j: u32| -> Result<Interval, AbstractionError> {
            if j == steps {
                return Ok(Interval::point(end));
            }
            Interval::point(h)
                .mul(Interval::point(f64::from(j)))
                .and_then(|t| t.add(Interval::point(start)))
                .map_err(invalid)
        };
        let mut lengths = Vec::with_capacity(steps as usize);
        for j in 1..=steps {
            let d = at(j)?.sub(at(j - 1)?).map_err(invalid)?;
            lengths.push(Interval::new(d.lo.max(0.0), d.hi));
        }
        out.push((lengths, timestep));
        start = end;
    }
    Ok(out)
}

fn points<const K: usize>(x: &[f64; K]) -> Vec<Interval> {
    x.iter().map(|&v| Interval::point(v)).collect()
}

impl ValidatedGrowthBound {
    /// Builds the abstraction and counts the pairs it could not prove.
    pub fn build_with_stats<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
        progress: Progress<'_>,
    ) -> Result<(Abstraction, ValidatedStats), AbstractionError>
    where
        S: ControlSystem<N, M>,
    {
        check_actions(actions)?;
        let schedule = Schedule::new(actions.timesteps(), self.max_substep)?;
        let tape = system
            .taylor_tape()
            .ok_or(AbstractionError::NotValidatable(
                "a system written as equations",
            ))?;
        let uncertainty = system.uncertainty();
        if uncertainty.has_disturbance() {
            return Err(AbstractionError::NotValidatable(
                "a system without an additive disturbance (its validated treatment is not built)",
            ));
        }
        let segments = substep_lengths(&schedule)?;
        let lengths: Vec<Interval> = segments.iter().flat_map(|s| s.0.clone()).collect();
        // The substeps up to each timestep, in the caller's order.
        let mut upto = vec![0usize; actions.timesteps().len()];
        let mut taken = 0;
        for (l, timestep) in &segments {
            taken += l.len();
            upto[*timestep] = taken;
        }
        let z = uncertainty.measurement_error;
        // Half a cell is exact (a halving); the sum with z is rounded up.
        let r0: State<N> = std::array::from_fn(|i| add_up(0.5 * grid.cell_size()[i], z[i]));
        let cells: Vec<CellId> = grid.cells().collect();
        let taus = actions.timesteps().len();
        let chunks: Vec<(Vec<u32>, Vec<CellId>, u64)> = cells
            .par_chunks(CELLS_PER_CHUNK)
            .map(|chunk| {
                let mut counts = Vec::with_capacity(chunk.len() * actions.len());
                let mut succ = Vec::new();
                let mut unproved = 0u64;
                for &cell in chunk {
                    let c = grid.centre(cell);
                    let start: Vec<Interval> = (0..N)
                        .map(|i| {
                            Interval::new((c[i] - r0[i]).next_down(), (c[i] + r0[i]).next_up())
                        })
                        .collect();
                    for input in actions.inputs() {
                        let u = points(input);
                        let proved =
                            trajectory(tape, &points(&c), &u, &lengths).and_then(|centre| {
                                hull_trajectory(tape, &start, &u, &lengths)
                                    .map(|from_box| (centre, from_box))
                            });
                        let Ok((centre, from_box)) = proved else {
                            unproved += 1;
                            counts.extend(std::iter::repeat_n(0, taus));
                            continue;
                        };
                        for (t, &tau) in actions.timesteps().iter().enumerate() {
                            let n = self.successors_at(
                                system,
                                grid,
                                input,
                                tau,
                                &centre[upto[t] - 1].end,
                                &from_box[..upto[t]],
                                &r0,
                                &z,
                                &mut succ,
                            );
                            counts.push(n);
                        }
                    }
                }
                progress(chunk.len() as u64);
                (counts, succ, unproved)
            })
            .collect();
        let unproved_pairs = chunks.iter().map(|c| c.2).sum();
        let parts = chunks.into_iter().map(|(c, s, _)| (c, s)).collect();
        Ok((
            Abstraction::from_chunks(grid.num_cells(), actions, parts),
            ValidatedStats { unproved_pairs },
        ))
    }

    /// Appends the successors of one (cell, input, timestep) and returns their number (0:
    /// unavailable).
    #[allow(clippy::too_many_arguments)]
    fn successors_at<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        grid: &Grid<N>,
        input: &Input<M>,
        tau: f64,
        centre: &[Interval],
        from_box: &[Vec<Interval>],
        r0: &State<N>,
        z: &State<N>,
        succ: &mut Vec<CellId>,
    ) -> u32
    where
        S: ControlSystem<N, M>,
    {
        // Every trajectory from the start box, over [0, tau].
        let mut region = from_box[0].clone();
        for s in &from_box[1..] {
            for (r, o) in region.iter_mut().zip(s) {
                *r = r.hull(*o);
            }
        }
        let region = Hyperbox {
            lower: std::array::from_fn(|i| region[i].lo),
            upper: std::array::from_fn(|i| region[i].hi),
        };
        let l = system.growth_bound(input, &region);
        let Ok(enclosure) = RadiusEnclosure::new(&l, tau) else {
            return 0;
        };
        let r = enclosure.radius(r0, &[0.0; N]);
        let reach = Hyperbox {
            lower: std::array::from_fn(|i| (centre[i].lo - add_up(r[i], z[i])).next_down()),
            upper: std::array::from_fn(|i| (centre[i].hi + add_up(r[i], z[i])).next_up()),
        };
        if !(reach
            .lower
            .iter()
            .chain(&reach.upper)
            .all(|v| v.is_finite())
            && grid.contains_box(&reach))
        {
            return 0;
        }
        let Some(range) = grid.cells_meeting(&reach) else {
            return 0;
        };
        let before = succ.len();
        grid.push_cells_in(&range, succ);
        (succ.len() - before) as u32
    }
}

impl<S, const N: usize, const M: usize> AbstractionBuilder<S, N, M> for ValidatedGrowthBound
where
    S: ControlSystem<N, M>,
{
    fn build(
        &self,
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
        progress: Progress<'_>,
    ) -> Result<Abstraction, AbstractionError> {
        self.build_with_stats(system, grid, actions, progress)
            .map(|(a, _)| a)
    }
}
