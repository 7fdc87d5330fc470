//! The sound abstraction of Reissig et al.: successors of `(q, (u, tau))` are the cells that
//! meet `phi(tau, c, u) +- exp(L(u) tau) r0`, `c` the centre of `q` and `r0` half its size.

use super::class_traces::Traces;
use super::tube::{TUBE_MARGIN, Tube, TubeRadii, shifted};
use super::{
    Abstraction, AbstractionBuilder, AbstractionError, ActionSet, BlockShape, BlockStore,
    BoundScope, Progress, check_actions,
};
use crate::geometry::Hyperbox;
use crate::grid::{CellId, CellRange, Grid};
use crate::growth_radius::disturbed_growth_radius;
use crate::integrate::Schedule;
use crate::safe_set::SafeSet;
use crate::system::{ControlSystem, State};
use rayon::prelude::*;

/// Cells per parallel work item: large enough to amortise the task, small enough to balance.
const CELLS_PER_CHUNK: usize = 512;

/// The growth-bound builder.
#[derive(Clone, Copy, Debug)]
pub struct GrowthBound {
    /// Longest RK4 substep [s].
    pub max_substep: f64,
    /// Integrate once per class of cells that differ only along the system's invariant
    /// dimensions and replay the increments for each cell ([`Trace`]). The abstraction is
    /// the same bit for bit (tested); off only to compare with the plain path.
    pub replay_invariant: bool,
    /// Store each successor set as its block of cells (the default) or as an explicit
    /// list. The sets are the same (tested); lists only to compare, or where a grid is too
    /// long for two-byte block bounds ([`BlockShape::of`]), which falls back to them.
    pub explicit_lists: bool,
    /// Bound the Jacobian over the reach tube of each (cell, input) up to each timestep
    /// instead of over the whole state box ([`BoundScope::Local`]).
    pub bound: BoundScope,
}

/// What a build that needs reach tubes (`avoid`, local bounds) shares across cells: the
/// tube radii of every input, the substeps to each timestep, and the rounding margin.
struct TubeGeometry<const N: usize> {
    radii: Vec<TubeRadii<N>>,
    substeps_to: Vec<usize>,
    margin: State<N>,
}

/// The radius of every timestep of `input` from the Jacobian bounded over the hull of the
/// tube up to that timestep, where the tube reaches it; the global radius `global[t]`
/// elsewhere. Each component is the smaller of the two: both are sound.
fn local_radii<S, const N: usize, const M: usize>(
    system: &S,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
    input: usize,
    tube: &Tube<N>,
    geometry: &TubeGeometry<N>,
    global: &[State<N>],
) -> Vec<State<N>>
where
    S: ControlSystem<N, M>,
{
    let u = &actions.inputs()[input];
    let r0 = start_radius(system, grid);
    let w = system.uncertainty().disturbance;
    actions
        .timesteps()
        .iter()
        .zip(&geometry.substeps_to)
        .zip(global)
        .map(|((&tau, &steps), global)| {
            let Some(region) = tube.hull_of(steps) else {
                return *global;
            };
            let local = disturbed_growth_radius(&system.growth_bound(u, &region), tau, &r0, &w);
            std::array::from_fn(|i| local[i].min(global[i]))
        })
        .collect()
}

/// The radius around a cell's centre that holds every true state the controller may be in
/// when it reads that cell: half the cell, plus the measurement error (SCOTS's
/// `eta / 2 + z`). Exactly half the cell without one.
pub fn start_radius<S, const N: usize, const M: usize>(system: &S, grid: &Grid<N>) -> State<N>
where
    S: ControlSystem<N, M>,
{
    add(&grid.half_cell(), &system.uncertainty().measurement_error)
}

fn add<const N: usize>(a: &State<N>, b: &State<N>) -> State<N> {
    std::array::from_fn(|i| a[i] + b[i])
}

/// What the build pass finds for one (cell, action).
#[derive(Clone, Copy)]
struct PairBlock<const N: usize> {
    /// The successor block; `None` where the end box leaves X, or where the tube is unsafe
    /// and the pass does not keep unsafe blocks.
    range: Option<CellRange<N>>,
    /// Whether the reach tube up to the timestep stays in the safe set (always, without
    /// one).
    tube_safe: bool,
}

impl<const N: usize> PairBlock<N> {
    const UNAVAILABLE: Self = Self {
        range: None,
        tube_safe: false,
    };

    /// The block when its tube is safe: the pair's successors under the pass's own
    /// specification.
    fn available(self) -> Option<CellRange<N>> {
        self.range.filter(|_| self.tube_safe)
    }

    /// What the first abstraction of a pass holds: every block when the pass gives both
    /// (the first is the `ignore` one), else the available ones.
    fn first(self, both: bool) -> Option<CellRange<N>> {
        if both { self.range } else { self.available() }
    }
}

/// The abstractions of one (grid, actions) under both between-samples specifications.
#[derive(Debug)]
pub struct BetweenSamplesPair {
    pub ignore: Abstraction,
    pub avoid: Abstraction,
}

/// What a builder needs to know about one action, computed once per action, never per cell.
struct ActionGeometry<T, const N: usize> {
    terms: T,
    /// `exp(L(u) tau) r0` per timestep of this input.
    radius: Vec<State<N>>,
}

impl GrowthBound {
    /// The builder, with the invariant-dimension replay on.
    pub fn new(max_substep: f64) -> Self {
        Self {
            max_substep,
            replay_invariant: true,
            explicit_lists: false,
            bound: BoundScope::Global,
        }
    }

    /// The radius `r(tau) = exp(L(u) tau) r0` of every action, indexed like the action set,
    /// plus the disturbance's integral term where the system has one ([`start_radius`] for
    /// `r0`). Computed per (u, tau): a radius is never reused across timesteps.
    pub fn radii<S, const N: usize, const M: usize>(
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
    ) -> Vec<State<N>>
    where
        S: ControlSystem<N, M>,
    {
        Self::radii_under(system, grid, actions, BoundScope::Global)
    }

    /// [`GrowthBound::radii`] with the given matrix where `scope` asks for it.
    pub fn radii_under<S, const N: usize, const M: usize>(
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
        scope: BoundScope,
    ) -> Vec<State<N>>
    where
        S: ControlSystem<N, M>,
    {
        let r0 = start_radius(system, grid);
        let w = system.uncertainty().disturbance;
        // One bound per input, in parallel: a derived bound refines its enclosure by
        // subdivision, which costs a system of equations a millisecond or so per input.
        // Collected in input order, so the radii do not depend on the threads.
        let per_input: Vec<Vec<State<N>>> = actions
            .inputs()
            .par_iter()
            .map(|u| {
                let l = system.growth_bound_or_given(u, grid.domain(), scope == BoundScope::Given);
                actions
                    .timesteps()
                    .iter()
                    .map(|&tau| disturbed_growth_radius(&l, tau, &r0, &w))
                    .collect()
            })
            .collect();
        per_input.into_iter().flatten().collect()
    }
}

impl GrowthBound {
    /// The abstraction under the `avoid` specification: besides the end box at `tau`, the
    /// whole reach tube over `[0, tau]` ([`Tube`]) must stay in `safe` (inside the state box,
    /// meeting no obstacle), or the action is unavailable in that cell.
    pub fn build_avoiding<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
        safe: &SafeSet<N>,
        progress: Progress<'_>,
    ) -> Result<Abstraction, AbstractionError>
    where
        S: ControlSystem<N, M>,
    {
        self.build_within(system, grid, actions, Some(safe), progress)
    }

    /// [`GrowthBound::build_avoiding`] when `safe` is given (`avoid`), the plain build
    /// (`ignore`) when not.
    pub fn build_within<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
        safe: Option<&SafeSet<N>>,
        progress: Progress<'_>,
    ) -> Result<Abstraction, AbstractionError>
    where
        S: ControlSystem<N, M>,
    {
        let (abstraction, _) = self.pass(system, grid, actions, safe, false, progress)?;
        Ok(abstraction)
    }

    /// The abstractions under `ignore` and under `avoid` (the reach tube kept in `safe`)
    /// from one pass: the `avoid` one is the `ignore` one's blocks without the pairs whose
    /// tube is unsafe, so each is the same bit for bit as its own build (tested). The pass
    /// replays, tubes and screens once; it computes the blocks of unsafe pairs too, which an
    /// `avoid` build alone skips.
    pub fn build_both<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
        safe: &SafeSet<N>,
        progress: Progress<'_>,
    ) -> Result<BetweenSamplesPair, AbstractionError>
    where
        S: ControlSystem<N, M>,
    {
        let (ignore, avoid) = self.pass(system, grid, actions, Some(safe), true, progress)?;
        Ok(BetweenSamplesPair {
            ignore,
            avoid: avoid.expect("a pass that keeps unsafe blocks gives both"),
        })
    }

    /// The build pass: with `both`, the blocks of pairs whose tube is unsafe are kept in the
    /// first abstraction (`ignore`) and dropped from the second (`avoid`); without, the one
    /// abstraction drops them where `safe` is given.
    fn pass<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
        safe: Option<&SafeSet<N>>,
        both: bool,
        progress: Progress<'_>,
    ) -> Result<(Abstraction, Option<Abstraction>), AbstractionError>
    where
        S: ControlSystem<N, M>,
    {
        check_actions(actions)?;
        let schedule = Schedule::new(actions.timesteps(), self.max_substep)?;
        let radii = Self::radii_under(system, grid, actions, self.bound);
        let taus = actions.timesteps().len();
        let per_input: Vec<ActionGeometry<S::InputTerms, N>> = actions
            .inputs()
            .iter()
            .enumerate()
            .map(|(i, u)| ActionGeometry {
                terms: system.input_terms(u),
                radius: radii[i * taus..(i + 1) * taus].to_vec(),
            })
            .collect();
        let traces =
            (self.replay_invariant && system.invariant_dims().contains(&true)).then(|| {
                let terms: Vec<S::InputTerms> = per_input.iter().map(|g| g.terms).collect();
                Traces::new(system, grid, &schedule, &terms)
            });
        let local = self.bound == BoundScope::Local;
        // The reach tube is needed to check it against the obstacles (`avoid`) and to bound
        // the Jacobian over it (local bounds).
        let tubes = (safe.is_some() || local).then(|| TubeGeometry {
            radii: actions
                .inputs()
                .iter()
                .map(|u| {
                    TubeRadii::new(
                        system,
                        grid.domain(),
                        u,
                        &start_radius(system, grid),
                        &schedule,
                        self.bound == BoundScope::Given,
                    )
                })
                .collect(),
            substeps_to: schedule.substeps_to_timestep().to_vec(),
            margin: grid.cell_size().map(|e| TUBE_MARGIN * e),
        });
        let class_tubes = match (&traces, &tubes) {
            (Some(t), Some(g)) => t.tubes(system, actions, &g.radii, &g.margin),
            _ => Vec::new(),
        };
        let screens = match (&traces, safe) {
            (Some(t), Some(safe)) => t.screens(grid, &class_tubes, safe),
            _ => Vec::new(),
        };
        // With traces, a class's local radii serve every cell of it: shifting a region along
        // dimensions the field does not read leaves the Jacobian's supremum over it as it is.
        let class_local: Vec<Vec<State<N>>> = match (&tubes, local) {
            (Some(g), true) => class_tubes
                .par_iter()
                .enumerate()
                .map(|(k, tube)| {
                    let input = k % per_input.len();
                    local_radii(
                        system,
                        grid,
                        actions,
                        input,
                        tube,
                        g,
                        &per_input[input].radius,
                    )
                })
                .collect(),
            _ => Vec::new(),
        };
        let cells: Vec<CellId> = grid.cells().collect();
        let z = system.uncertainty().measurement_error;
        let blocks = if self.explicit_lists {
            None
        } else {
            BlockShape::of(grid)
        };
        // The successor block of every (cell, action) of a chunk and whether its tube is
        // safe, in pair order. Unless the pass gives `both`, an unsafe pair's block is not
        // computed.
        let ranges_of = |chunk: &[CellId], emit: &mut dyn FnMut(PairBlock<N>)| {
            let mut snapshots = vec![[0.0; N]; taus];
            let mut states = Vec::new();
            for &cell in chunk {
                let centre = grid.centre(cell);
                let class = traces.as_ref().map_or(0, |t| t.class_of(grid, cell));
                for (input, geometry) in per_input.iter().enumerate() {
                    // Substeps from the start whose tube segments are safe (all of them
                    // when the specification ignores what happens between samples).
                    let mut safe_substeps = usize::MAX;
                    let mut radii: &[State<N>] = &geometry.radius;
                    let cell_local;
                    match (&traces, &tubes) {
                        (Some(t), None) => t.replay(class, input, &centre, &mut snapshots),
                        (None, None) => {
                            schedule.flow(system, &geometry.terms, &centre, &mut snapshots)
                        }
                        (Some(t), Some(_)) => {
                            t.replay(class, input, &centre, &mut snapshots);
                            let k = class * per_input.len() + input;
                            if let Some(safe) = safe {
                                // The screen answers by the cell's index; the safe set only
                                // where an obstacle is cut down by inequalities.
                                let index = grid.multi_index(cell);
                                let screen = &screens[k];
                                safe_substeps = class_tubes[k].safe_segments(|part, b| {
                                    screen.clear(part, &index)
                                        || (!screen.is_exact()
                                            && safe.contains_box(&shifted(
                                                b,
                                                &t.shift(class, &centre),
                                            )))
                                });
                            }
                            if local {
                                radii = &class_local[k];
                            }
                        }
                        (None, Some(g)) => {
                            schedule.flow_dense(
                                system,
                                &geometry.terms,
                                &centre,
                                &mut states,
                                &mut snapshots,
                            );
                            let tube = Tube::new(
                                system,
                                &actions.inputs()[input],
                                &states,
                                &g.radii[input],
                                &g.margin,
                            );
                            if let Some(safe) = safe {
                                safe_substeps = tube.safe_segments(|_, b| safe.contains_box(b));
                            }
                            if local {
                                cell_local = local_radii(
                                    system,
                                    grid,
                                    actions,
                                    input,
                                    &tube,
                                    g,
                                    &geometry.radius,
                                );
                                radii = &cell_local;
                            }
                        }
                    }
                    for (t, (end, radius)) in snapshots.iter().zip(radii).enumerate() {
                        // Under `avoid`, an action whose tube meets an obstacle or leaves
                        // X before its timestep is unavailable here.
                        let tube_safe = tubes
                            .as_ref()
                            .is_none_or(|g| g.substeps_to[t] <= safe_substeps);
                        if !tube_safe && !both {
                            emit(PairBlock::UNAVAILABLE);
                            continue;
                        }
                        // The controller reads the next state with an error up to `z`:
                        // every cell the reading may fall in is a successor.
                        let reach = Hyperbox::around(end, &add(radius, &z));
                        // An action whose reachable box leaves X is unavailable here.
                        let range = grid.contains_box(&reach).then(|| {
                            grid.cells_meeting(&reach)
                                .expect("a box inside the domain meets the grid")
                        });
                        emit(PairBlock { range, tube_safe });
                    }
                }
            }
            progress(chunk.len() as u64);
        };
        if let Some(shape) = blocks {
            // Every pair's bounds have the same width, so each chunk of cells writes its own
            // slice of the final array (no per-chunk copies to merge).
            let width = actions.len() * 2 * N;
            let chunk_len = CELLS_PER_CHUNK * width;
            let write = |slot: &mut [u16], range: Option<CellRange<N>>| match range {
                Some(r) => BlockStore::write(slot, &r),
                None => BlockStore::write_empty(slot),
            };
            // Each chunk of cells writes its slice of the first array and, with `both`, of
            // the second (`avoid`).
            let fill = |chunk: &[CellId], first: &mut [u16], mut second: Option<&mut [u16]>| {
                let mut at = 0;
                ranges_of(chunk, &mut |pair| {
                    write(&mut first[at..at + 2 * N], pair.first(both));
                    if let Some(second) = second.as_deref_mut() {
                        write(&mut second[at..at + 2 * N], pair.available());
                    }
                    at += 2 * N;
                });
            };
            let mut bounds = vec![0u16; cells.len() * width];
            let mut avoid_bounds = Vec::new();
            if both {
                avoid_bounds = vec![0u16; cells.len() * width];
                bounds
                    .par_chunks_mut(chunk_len)
                    .zip(avoid_bounds.par_chunks_mut(chunk_len))
                    .zip(cells.par_chunks(CELLS_PER_CHUNK))
                    .for_each(|((first, second), chunk)| fill(chunk, first, Some(second)));
            } else {
                bounds
                    .par_chunks_mut(chunk_len)
                    .zip(cells.par_chunks(CELLS_PER_CHUNK))
                    .for_each(|(first, chunk)| fill(chunk, first, None));
            }
            // A cell's block is its class's shifted along the invariant dimensions (up to
            // rounding, which the synthesis checks): the hint that lets it enumerate
            // predecessors.
            let abstraction = |bounds| {
                Abstraction::from_blocks(
                    grid.num_cells(),
                    actions.len(),
                    Abstraction::timesteps_of(actions),
                    BlockStore::new(shape.clone(), bounds),
                )
                .repeating_along(&system.invariant_dims())
            };
            return Ok((abstraction(bounds), both.then(|| abstraction(avoid_bounds))));
        }
        type Lists = (Vec<u32>, Vec<CellId>);
        let push = |(counts, succ): &mut Lists, range: Option<CellRange<N>>| match range {
            Some(r) => {
                let before = succ.len();
                grid.push_cells_in(&r, succ);
                counts.push((succ.len() - before) as u32);
            }
            None => counts.push(0),
        };
        let chunks: Vec<(Lists, Option<Lists>)> = cells
            .par_chunks(CELLS_PER_CHUNK)
            .map(|chunk| {
                let lists = || (Vec::with_capacity(chunk.len() * actions.len()), Vec::new());
                let mut first = lists();
                let mut second = both.then(lists);
                ranges_of(chunk, &mut |pair| {
                    push(&mut first, pair.first(both));
                    if let Some(second) = &mut second {
                        push(second, pair.available());
                    }
                });
                (first, second)
            })
            .collect();
        let (first, second): (Vec<Lists>, Vec<Option<Lists>>) = chunks.into_iter().unzip();
        Ok((
            Abstraction::from_chunks(grid.num_cells(), actions, first),
            both.then(|| {
                let second = second.into_iter().flatten().collect();
                Abstraction::from_chunks(grid.num_cells(), actions, second)
            }),
        ))
    }
}

impl<S, const N: usize, const M: usize> AbstractionBuilder<S, N, M> for GrowthBound
where
    S: ControlSystem<N, M>,
{
    /// The abstraction under the `ignore` specification: only the end box at `tau` counts.
    fn build(
        &self,
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
        progress: Progress<'_>,
    ) -> Result<Abstraction, AbstractionError> {
        self.build_within(system, grid, actions, None, progress)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::abstraction::InputSpacing;
    use crate::system::test_pendulum;

    #[test]
    fn the_radius_is_computed_for_every_timestep_and_grows_with_it() {
        let grid = Grid::new(
            Hyperbox::new([-3.2, -10.0], [6.3, 10.0]).unwrap(),
            [0.1, 0.1],
        )
        .unwrap();
        let actions = ActionSet::grid(
            &Hyperbox::new([-6.0], [6.0]).unwrap(),
            &[InputSpacing::Step(6.0)],
            vec![0.3, 0.1, 0.2],
        )
        .unwrap();
        let radii = GrowthBound::radii(&test_pendulum(), &grid, &actions);
        let at = |t: usize| radii[actions.action(0, t).index()];
        // Timesteps in the caller's order 0.3, 0.1, 0.2: radii must follow them.
        assert!(at(1)[1] < at(2)[1] && at(2)[1] < at(0)[1]);
        // The omega radius at 0.3 s: r0 (cosh(w t) + w sinh(w t)), w = sqrt(g / l).
        let w = 9.81f64.sqrt();
        let r0 = grid.half_cell();
        let expect = r0[0] * w * (w * 0.3).sinh() + r0[1] * (w * 0.3).cosh();
        assert!(
            (at(0)[1] - expect).abs() < 1e-12,
            "{} vs {expect}",
            at(0)[1]
        );
    }
}
