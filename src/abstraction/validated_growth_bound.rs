//! The growth-bound abstraction with every link of its chain validated: the successors of
//! `(q, (u, tau))` provably hold every state the true system reaches from `q` (grown by the
//! measurement error) under `u` held for exactly `tau`, in exact arithmetic.
//!
//! The chain, for a cell of centre `c` and start radius `r0` (the float centre's distance to
//! the cell's faces, rounded up, plus `z`):
//! 1. **The centre.** [`crate::validated`] encloses the exact flow from `c` in a box at
//!    `tau` (a Taylor expansion with its remainder over an a-priori enclosure, in outward
//!    interval arithmetic), instead of RK4's point.
//! 2. **The region of the Jacobian bound.** A-priori enclosures from the whole start box
//!    `c +- r0`, each substep starting from the last one's, hold every trajectory from it
//!    ([`crate::validated::hull_trajectory`]): `L(u)` is bounded over their hull up to
//!    `tau` (the growth-bound lemma needs the bound on a convex set that holds both
//!    trajectories), instead of over X.
//! 3. **The radius.** [`crate::radius_enclosure`] bounds `exp(L tau) r0 + (integral of
//!    exp(L s) over [0, tau]) w` from above with every rounding directed up.
//! 4. **The box and its cells.** The successor box is the centre box grown by the radius
//!    and `z`, its ends rounded outward; a box that leaves X makes the action unavailable,
//!    and the cells that meet it are its successors (`cells_meeting` rounds outward too).
//!
//! Substep times are intervals: `i h` is not exact in floating point, the timestep is.
//! A pair the integrator cannot enclose (a kink of `abs` or `min` inside the region, a
//! field that blows up within the step) is unavailable: nothing is claimed for it, and
//! [`ValidatedStats`] counts it.
//!
//! An additive disturbance `|d_i| <= w_i` enters as in the growth-bound lemma for the
//! differential inclusion: the centre is the undisturbed flow from `c`, the region's
//! a-priori enclosures hold every disturbed trajectory (the Picard operator with `f + [-w,
//! w]`), and the radius adds the integral term. The centre's trajectory is one of the
//! disturbed ones (`d = 0`), so the region holds both, as the lemma needs.
//!
//! Under `between_samples = "avoid"` the whole reach tube over `[0, tau]` must stay in the
//! safe set too: [`super::validated_tube`] encloses it, and an action whose tube may meet an
//! obstacle or leave X is unavailable.
//!
//! Along the system's invariant dimensions the boxes of one cell serve every cell of its
//! class, shifted with outward rounding. The cost is that of interval Taylor arithmetic at
//! every substep of every class and input: many times an RK4 build.

use super::validated_tube::{ClassTube, TubeParts};
use super::{
    Abstraction, AbstractionBuilder, AbstractionError, ActionSet, BlockShape, BlockStore, Progress,
    check_actions,
};
use crate::geometry::Hyperbox;
use crate::grid::{CellId, CellRange, Grid};
use crate::integrate::Schedule;
use crate::interval::Interval;
use crate::radius_enclosure::{RadiusEnclosure, add_up};
use crate::safe_set::SafeSet;
use crate::system::{ControlSystem, GrowthMatrix, Input, State};
use crate::validated::{hull, hull_trajectory, trajectory};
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

impl ValidatedGrowthBound {
    /// Builds the abstraction and counts the pairs it could not prove (`ignore`: the
    /// trajectories are enclosed at the timesteps only).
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
        self.build_within(system, grid, actions, None, progress)
    }

    /// [`ValidatedGrowthBound::build_with_stats`] with, when `safe` is given (`avoid`), the
    /// reach tube of every action enclosed up to its timestep: an action whose tube may
    /// leave `safe` (X minus the obstacles) is unavailable in the cell.
    pub fn build_within<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
        safe: Option<&SafeSet<N>>,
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
        let w = uncertainty.disturbance;
        if !w.iter().all(|v| v.is_finite() && *v >= 0.0) {
            return Err(AbstractionError::NotValidatable(
                "a disturbance bound that is finite and non-negative",
            ));
        }
        // The disturbance enters the region's enclosures (every disturbed trajectory) and the
        // radius (its integral term); the centre is the undisturbed flow.
        let w_box: Vec<Interval> = w.iter().map(|&v| Interval::new(-v, v)).collect();
        let disturbance = uncertainty.has_disturbance().then_some(&w_box[..]);
        let segments = substep_lengths(&schedule)?;
        let lengths: Vec<Interval> = segments.iter().flat_map(|s| s.0.clone()).collect();
        let longest_substep = lengths.iter().map(|h| h.hi).fold(0.0, f64::max);
        // The substeps up to each timestep, in the caller's order.
        let mut upto = vec![0usize; actions.timesteps().len()];
        let mut taken = 0;
        for (l, timestep) in &segments {
            taken += l.len();
            upto[*timestep] = taken;
        }
        let z = uncertainty.measurement_error;
        // The start boxes whose trajectories bound the Jacobian: half a cell plus z, and a
        // relative 1e-9 more, so that the box of every cell of a class (its centre is
        // rounded, its radius below) lies inside its representative's shifted.
        let r0_region: State<N> =
            std::array::from_fn(|i| add_up(0.5 * grid.cell_size()[i], z[i]) * (1.0 + 1e-9));
        let taus = actions.timesteps().len();
        if safe.is_some() && taus > 64 {
            return Err(AbstractionError::NotValidatable(
                "at most 64 timesteps under avoid (a bit per timestep marks a safe tube)",
            ));
        }
        // A class is the cells that differ only along the invariant dimensions; its
        // representative, the cell at index 0 along them, is integrated, and every other
        // cell's boxes are its boxes shifted (the flow commutes with the shift, and the
        // Jacobian, which does not read those dimensions, has the same bound over the
        // shifted region).
        let invariant = system.invariant_dims();
        let layout = ClassLayout::new(grid, &invariant);
        // The cell at position 0 of a class: index 0 along the invariant dimensions.
        let representative = |cell: CellId| layout.cell_at(grid, cell, 0);
        let classes: Vec<CellId> = grid.cells().filter(|&c| representative(c) == c).collect();
        let class_index: std::collections::HashMap<CellId, usize> =
            classes.iter().enumerate().map(|(k, &c)| (c, k)).collect();
        // Per class and input: per timestep the centre's box and the radius, or None where
        // the trajectories could not be enclosed.
        // The interval Taylor work per class is nearly all of the build: progress counts a
        // class's cells when its boxes are done, so the bar moves through that phase.
        let class_cells = layout.cells as u64;
        let class_pairs: Vec<Vec<Option<ClassPair<N>>>> = classes
            .par_iter()
            .map(|&cell| {
                let c = grid.centre(cell);
                let start: Vec<Interval> = (0..N)
                    .map(|i| {
                        Interval::new(
                            (c[i] - r0_region[i]).next_down(),
                            (c[i] + r0_region[i]).next_up(),
                        )
                    })
                    .collect();
                let pairs = actions
                    .inputs()
                    .iter()
                    .map(|input| {
                        let u = input.map(Interval::point);
                        let centre =
                            trajectory(tape, &c.map(Interval::point), &u, &lengths).ok()?;
                        let from_box =
                            hull_trajectory(tape, &start, &u, disturbance, &lengths).ok()?;
                        let bounds: Vec<GrowthMatrix<N>> = upto
                            .iter()
                            .map(|&k| region_bound(system, input, &from_box[..k]))
                            .collect();
                        let ends = actions
                            .timesteps()
                            .iter()
                            .enumerate()
                            .map(|(t, &tau)| {
                                let growth = class_growth(&bounds[t], tau);
                                (centre[upto[t] - 1].end.clone(), growth)
                            })
                            .collect();
                        // Under `avoid`: which timesteps' tubes stay safe, per cell of the
                        // class.
                        let safe_bits = safe.map(|safe| {
                            let tube =
                                ClassTube::new(upto.iter().zip(&bounds).map(|(&k, l)| TubeParts {
                                    centre: &centre,
                                    from_box: &from_box,
                                    l,
                                    r0: &r0_region,
                                    w: &w,
                                    longest_substep,
                                    substeps: k,
                                }));
                            let mut bits = vec![0u64; (layout.cells * taus).div_ceil(64)];
                            for pos in 0..layout.cells {
                                let member = layout.cell_at(grid, cell, pos);
                                let shift = shift_between(grid, member, cell);
                                let timesteps = tube.safe_timesteps(safe, &shift);
                                for t in (0..taus).filter(|t| timesteps >> t & 1 == 1) {
                                    let at = pos * taus + t;
                                    bits[at / 64] |= 1 << (at % 64);
                                }
                            }
                            bits
                        });
                        Some(ClassPair { ends, safe_bits })
                    })
                    .collect::<Vec<_>>();
                progress(class_cells);
                pairs
            })
            .collect();
        let cells: Vec<CellId> = grid.cells().collect();
        // The successor block of every (cell, action) of a chunk, in pair order (`None`:
        // unavailable), and the chunk's unproved pairs.
        let ranges_of = |chunk: &[CellId], emit: &mut dyn FnMut(Option<CellRange<N>>)| {
            let mut unproved = 0u64;
            for &cell in chunk {
                let rep = representative(cell);
                let c = grid.centre(cell);
                let shift = shift_between(grid, cell, rep);
                let pos = layout.position(grid, cell);
                // This cell's own start radius: the float centre's distance to its faces,
                // rounded up, plus z. It lies within the class's region radius.
                let b = grid.cell_box(cell);
                let r0: State<N> = std::array::from_fn(|i| {
                    let half = (c[i] - b.lower[i])
                        .next_up()
                        .max((b.upper[i] - c[i]).next_up());
                    add_up(half, z[i])
                });
                let covered = (0..N).all(|i| r0[i] <= r0_region[i]);
                for pair in &class_pairs[class_index[&rep]] {
                    let Some(pair) = pair.as_ref().filter(|_| covered) else {
                        unproved += 1;
                        (0..taus).for_each(|_| emit(None));
                        continue;
                    };
                    for (t, (centre, growth)) in pair.ends.iter().enumerate() {
                        // Under `avoid`, an action whose tube may leave the safe set before
                        // its timestep is unavailable.
                        let tube_safe = pair.safe_bits.as_ref().is_none_or(|bits| {
                            let at = pos * taus + t;
                            bits[at / 64] >> (at % 64) & 1 == 1
                        });
                        emit(growth.as_ref().filter(|_| tube_safe).and_then(|g| {
                            successor_range(grid, centre, &shift, &g.radius(&r0, &w), &z)
                        }));
                    }
                }
            }
            unproved
        };
        let (abstraction, unproved_pairs) = match BlockShape::of(grid) {
            Some(shape) => {
                // Every pair's bounds have the same width: each chunk of cells writes its
                // own slice of the final array, as the RK4 builder does.
                let width = actions.len() * 2 * N;
                let mut bounds = vec![0u16; cells.len() * width];
                let unproved = bounds
                    .par_chunks_mut(CELLS_PER_CHUNK * width)
                    .zip(cells.par_chunks(CELLS_PER_CHUNK))
                    .map(|(slots, chunk)| {
                        let mut at = 0;
                        ranges_of(chunk, &mut |range| {
                            let slot = &mut slots[at..at + 2 * N];
                            match range {
                                Some(r) => BlockStore::write(slot, &r),
                                None => BlockStore::write_empty(slot),
                            }
                            at += 2 * N;
                        })
                    })
                    .sum();
                // A cell's block is its class's shifted along the invariant dimensions, up
                // to the outward rounding of the shift, which the synthesis checks.
                let abstraction = Abstraction::from_blocks(
                    grid.num_cells(),
                    actions.len(),
                    Abstraction::timesteps_of(actions),
                    BlockStore::new(shape, bounds),
                )
                .repeating_along(&invariant);
                (abstraction, unproved)
            }
            None => {
                let chunks: Vec<(Lists, u64)> = cells
                    .par_chunks(CELLS_PER_CHUNK)
                    .map(|chunk| {
                        let mut counts = Vec::with_capacity(chunk.len() * actions.len());
                        let mut succ = Vec::new();
                        let unproved = ranges_of(chunk, &mut |range| match range {
                            Some(r) => {
                                let before = succ.len();
                                grid.push_cells_in(&r, &mut succ);
                                counts.push((succ.len() - before) as u32);
                            }
                            None => counts.push(0),
                        });
                        ((counts, succ), unproved)
                    })
                    .collect();
                let unproved = chunks.iter().map(|c| c.1).sum();
                let parts = chunks.into_iter().map(|c| c.0).collect();
                (
                    Abstraction::from_chunks(grid.num_cells(), actions, parts),
                    unproved,
                )
            }
        };
        Ok((abstraction, ValidatedStats { unproved_pairs }))
    }
}

/// Per chunk of cells, its pairs' successor counts and their concatenated successors.
type Lists = (Vec<u32>, Vec<CellId>);

/// A class's boxes for one input.
struct ClassPair<const N: usize> {
    /// Per timestep, the centre's box and the enclosure of `exp(L tau)` (`None` where `L`
    /// gave no finite bound).
    ends: Vec<(Vec<Interval>, Option<RadiusEnclosure<N>>)>,
    /// Under `avoid`, a bit per cell of the class and timestep (`position * timesteps + t`):
    /// whether the tube up to the timestep stays in the safe set.
    safe_bits: Option<Vec<u64>>,
}

/// Where the cells of a class lie: its cells differ along the invariant dimensions only,
/// and a cell's position in its class is its index along them.
struct ClassLayout {
    /// The invariant dimensions and the stride of each in a position.
    dims: Vec<(usize, usize)>,
    /// Cells per class.
    cells: usize,
}

impl ClassLayout {
    fn new<const N: usize>(grid: &Grid<N>, invariant: &[bool; N]) -> Self {
        let mut cells = 1;
        let mut dims = Vec::new();
        for d in (0..N).filter(|&d| invariant[d]) {
            dims.push((d, cells));
            cells *= grid.counts()[d] as usize;
        }
        Self { dims, cells }
    }

    fn position<const N: usize>(&self, grid: &Grid<N>, cell: CellId) -> usize {
        let index = grid.multi_index(cell);
        self.dims
            .iter()
            .map(|&(d, stride)| index[d] as usize * stride)
            .sum()
    }

    /// The cell at `position` in the class of `representative`.
    fn cell_at<const N: usize>(
        &self,
        grid: &Grid<N>,
        representative: CellId,
        position: usize,
    ) -> CellId {
        let mut index = grid.multi_index(representative);
        for &(d, stride) in &self.dims {
            index[d] = ((position / stride) % grid.counts()[d] as usize) as u32;
        }
        grid.cell_at(&index)
    }
}

/// The exact shift from the centre of `from` to that of `to`, enclosed (0 along the
/// dimensions where they agree).
fn shift_between<const N: usize>(grid: &Grid<N>, to: CellId, from: CellId) -> Vec<Interval> {
    let (c, c_from) = (grid.centre(to), grid.centre(from));
    (0..N)
        .map(|i| {
            Interval::point(c[i])
                .sub(Interval::point(c_from[i]))
                .unwrap_or(Interval::new(f64::NEG_INFINITY, f64::INFINITY))
        })
        .collect()
}

/// `L(u)` bounded over the hull of `from_box` (every trajectory from the class's start box
/// up to the timestep).
fn region_bound<S, const N: usize, const M: usize>(
    system: &S,
    input: &Input<M>,
    from_box: &[Vec<Interval>],
) -> GrowthMatrix<N>
where
    S: ControlSystem<N, M>,
{
    let region = from_box[1..]
        .iter()
        .fold(from_box[0].clone(), |r, b| hull(&r, b));
    let region = Hyperbox {
        lower: std::array::from_fn(|i| region[i].lo),
        upper: std::array::from_fn(|i| region[i].hi),
    };
    system.growth_bound(input, &region)
}

/// The enclosure of `exp(L tau)`, `None` where it is not finite.
fn class_growth<const N: usize>(l: &GrowthMatrix<N>, tau: f64) -> Option<RadiusEnclosure<N>> {
    let enclosure = RadiusEnclosure::new(l, tau).ok()?;
    enclosure
        .phi
        .iter()
        .all(|v| v.is_finite())
        .then_some(enclosure)
}

/// The cells that meet the centre's box shifted by `shift` and grown by `r + z`, its ends
/// rounded outward: `None` (unavailable) where the box leaves X.
fn successor_range<const N: usize>(
    grid: &Grid<N>,
    centre: &[Interval],
    shift: &[Interval],
    r: &[f64],
    z: &State<N>,
) -> Option<CellRange<N>> {
    let mut reach = Hyperbox {
        lower: [0.0; N],
        upper: [0.0; N],
    };
    for i in 0..N {
        let c = centre[i].add(shift[i]).ok()?;
        let grow = add_up(r[i], z[i]);
        reach.lower[i] = (c.lo - grow).next_down();
        reach.upper[i] = (c.hi + grow).next_up();
    }
    let finite = reach
        .lower
        .iter()
        .chain(&reach.upper)
        .all(|v| v.is_finite());
    if !(finite && grid.contains_box(&reach)) {
        return None;
    }
    grid.cells_meeting(&reach)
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
