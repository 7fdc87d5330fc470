//! The traced pass of every (class of cells, input) of the growth-bound build, where a
//! system is invariant along some dimensions: one integration per class, replayed per cell,
//! and the class's reach tubes and their screens, shifted per cell.

use super::ActionSet;
use super::tube::{Tube, TubeRadii};
use super::tube_screen::TubeScreen;
use crate::grid::{CellId, Grid};
use crate::integrate::{Schedule, Trace};
use crate::safe_set::SafeSet;
use crate::system::{ControlSystem, State};
use rayon::prelude::*;

/// The traced pass of every (class of cells, input): cells in one class differ only along
/// the invariant dimensions, so one trace per class serves all of them.
pub(super) struct Traces<const N: usize> {
    invariant: [bool; N],
    /// Class stride per dimension (0 along invariant dimensions).
    strides: [usize; N],
    inputs: usize,
    traces: Vec<Trace<N>>,
}

impl<const N: usize> Traces<N> {
    pub(super) fn new<S, const M: usize>(
        system: &S,
        grid: &Grid<N>,
        schedule: &Schedule,
        terms: &[S::InputTerms],
    ) -> Self
    where
        S: ControlSystem<N, M>,
    {
        let invariant = system.invariant_dims();
        let mut strides = [0; N];
        let mut classes = 1;
        for d in 0..N {
            if !invariant[d] {
                strides[d] = classes;
                classes *= grid.counts()[d] as usize;
            }
        }
        let traces = (0..classes * terms.len())
            .into_par_iter()
            .map(|k| {
                let (class, input) = (k / terms.len(), k % terms.len());
                // The class's cell with index 0 along the invariant dimensions.
                let index: [u32; N] = std::array::from_fn(|d| {
                    if invariant[d] {
                        0
                    } else {
                        ((class / strides[d]) % grid.counts()[d] as usize) as u32
                    }
                });
                let centre = grid.centre(grid.cell_at(&index));
                schedule.trace(system, &terms[input], &centre)
            })
            .collect();
        Self {
            invariant,
            strides,
            inputs: terms.len(),
            traces,
        }
    }

    /// The class of a cell: its multi-index outside the invariant dimensions.
    pub(super) fn class_of(&self, grid: &Grid<N>, cell: CellId) -> usize {
        let index = grid.multi_index(cell);
        (0..N).map(|d| index[d] as usize * self.strides[d]).sum()
    }

    /// The pass of `input` from `centre`, the centre of a cell of `class`.
    pub(super) fn replay(
        &self,
        class: usize,
        input: usize,
        centre: &State<N>,
        out: &mut [State<N>],
    ) {
        self.traces[class * self.inputs + input].replay(centre, &self.invariant, out);
    }

    /// The reach tube of every (class, input) around its traced pass: a cell's tube is its
    /// class's shifted along the invariant dimensions, as its pass is.
    pub(super) fn tubes<S, const M: usize>(
        &self,
        system: &S,
        actions: &ActionSet<M>,
        radii: &[TubeRadii<N>],
        margin: &State<N>,
    ) -> Vec<Tube<N>>
    where
        S: ControlSystem<N, M>,
    {
        self.traces
            .par_iter()
            .enumerate()
            .map(|(k, trace)| {
                let input = k % self.inputs;
                Tube::new(
                    system,
                    &actions.inputs()[input],
                    trace.states(),
                    &radii[input],
                    margin,
                )
            })
            .collect()
    }

    /// The screen of every (class, input) tube against `safe`: each class's shifts are its
    /// cells' centres minus its traced start, along the invariant dimensions.
    pub(super) fn screens(
        &self,
        grid: &Grid<N>,
        tubes: &[Tube<N>],
        safe: &SafeSet<N>,
    ) -> Vec<TubeScreen<N>> {
        let classes = self.traces.len() / self.inputs;
        let shifts: Vec<[Option<Vec<f64>>; N]> = (0..classes)
            .map(|class| {
                let start = self.traces[class * self.inputs].states()[0];
                std::array::from_fn(|d| {
                    self.invariant[d].then(|| {
                        (0..grid.counts()[d])
                            .map(|i| {
                                let mut index = [0u32; N];
                                index[d] = i;
                                grid.centre(grid.cell_at(&index))[d] - start[d]
                            })
                            .collect()
                    })
                })
            })
            .collect();
        tubes
            .par_iter()
            .enumerate()
            .map(|(k, tube)| TubeScreen::new(tube, &shifts[k / self.inputs], safe))
            .collect()
    }

    /// How far `centre` (of a cell of `class`) is from its class's traced start.
    pub(super) fn shift(&self, class: usize, centre: &State<N>) -> State<N> {
        let start = self.traces[class * self.inputs].states()[0];
        std::array::from_fn(|i| {
            if self.invariant[i] {
                centre[i] - start[i]
            } else {
                0.0
            }
        })
    }
}
