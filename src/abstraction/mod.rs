//! Finite abstractions: for every (cell, action) pair, the set of successor cells.

mod actions;
mod bound_scope;
mod class_traces;
pub mod growth_bound;
pub mod sampled;
mod successors;
pub mod tube;
mod tube_screen;
pub mod validated_growth_bound;
mod validated_tube;

pub use actions::{
    ActionId, ActionSet, InputGridError, InputSpacing, check_input_list, input_values,
};
pub use bound_scope::BoundScope;
pub use growth_bound::{BetweenSamplesPair, GrowthBound};
pub use sampled::{OutOfDomain, SampleStats, Sampled};
pub use successors::{
    BlockShape, BlockStore, CellBlock, MAX_BLOCK_DIMS, SuccessorIter, Successors,
};
pub use validated_growth_bound::{ValidatedGrowthBound, ValidatedStats};

use crate::grid::{CellId, Grid};
use crate::integrate::ScheduleError;
use crate::system::ControlSystem;

/// A (cell, action) pair as one 64-bit index: `cell * actions + action`. Sixty-four bits
/// because `cells * actions` passes 2^31 on fine grids.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct PairId(pub u64);

impl PairId {
    /// The cell and action of the pair, in an abstraction of `actions` actions.
    pub fn split(self, actions: u64) -> (CellId, ActionId) {
        (
            CellId((self.0 / actions) as u32),
            ActionId((self.0 % actions) as u32),
        )
    }
}

/// Why an abstraction could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AbstractionError {
    #[error(transparent)]
    Schedule(#[from] ScheduleError),
    #[error("the action set is empty")]
    NoActions,
    #[error("{0} actions are more than a 32-bit action id can name")]
    TooManyActions(usize),
    #[error("a sampled abstraction needs at least one sample per cell")]
    NoSamples,
    #[error("validated integration needs {0}")]
    NotValidatable(&'static str),
}

/// A finite abstraction: for every pair, its successor set. A pair with no successor is an
/// action that is not available in that cell.
#[derive(Clone, Debug, PartialEq)]
pub struct Abstraction {
    num_cells: usize,
    num_actions: usize,
    /// Timestep of each action, for per-timestep statistics.
    action_timestep: Vec<usize>,
    num_timesteps: usize,
    store: Store,
    num_transitions: u64,
    /// Dimensions along which successor blocks repeat, shifted with their cell (the
    /// system's invariant dimensions, for a growth-bound build that replayed them): a hint
    /// that lets the synthesis enumerate predecessors instead of inverting every set.
    repeats_along: Vec<bool>,
}

/// The successor sets of every pair, in pair order.
#[derive(Clone, Debug, PartialEq)]
enum Store {
    /// Compressed sparse rows: the successors of pair `p` are
    /// `cells[offsets[p] .. offsets[p + 1]]`, sorted and distinct (sampled abstractions).
    Lists {
        offsets: Vec<u64>,
        cells: Vec<CellId>,
    },
    /// One block of cells per pair (growth-bound abstractions).
    Blocks(BlockStore),
}

impl Abstraction {
    /// Assembles an abstraction from per-pair successor counts (pair order) and the
    /// concatenated successor lists.
    pub fn from_counts(
        num_cells: usize,
        num_actions: usize,
        action_timestep: Vec<usize>,
        counts: impl IntoIterator<Item = u32>,
        successors: Vec<CellId>,
    ) -> Self {
        let mut offsets = Vec::with_capacity(num_cells * num_actions + 1);
        let mut total = 0u64;
        offsets.push(0);
        for c in counts {
            total += u64::from(c);
            offsets.push(total);
        }
        assert_eq!(
            offsets.len(),
            num_cells * num_actions + 1,
            "one count per pair"
        );
        assert_eq!(
            total as usize,
            successors.len(),
            "counts add up to successors"
        );
        Self::with_store(
            num_cells,
            num_actions,
            action_timestep,
            Store::Lists {
                offsets,
                cells: successors,
            },
        )
    }

    /// Assembles an abstraction from one successor block per pair (pair order).
    pub fn from_blocks(
        num_cells: usize,
        num_actions: usize,
        action_timestep: Vec<usize>,
        blocks: BlockStore,
    ) -> Self {
        assert_eq!(
            blocks.num_pairs(),
            num_cells * num_actions,
            "one block per pair"
        );
        Self::with_store(
            num_cells,
            num_actions,
            action_timestep,
            Store::Blocks(blocks),
        )
    }

    fn with_store(
        num_cells: usize,
        num_actions: usize,
        action_timestep: Vec<usize>,
        store: Store,
    ) -> Self {
        let num_timesteps = action_timestep.iter().max().map_or(0, |m| m + 1);
        let num_transitions = match &store {
            Store::Lists { cells, .. } => cells.len() as u64,
            Store::Blocks(b) => (0..b.num_pairs()).map(|p| b.block(p).len() as u64).sum(),
        };
        Self {
            num_cells,
            num_actions,
            action_timestep,
            num_timesteps,
            store,
            num_transitions,
            repeats_along: Vec::new(),
        }
    }

    /// The same abstraction with the hint that its blocks repeat along `dims`.
    pub fn repeating_along(mut self, dims: &[bool]) -> Self {
        self.repeats_along = dims.to_vec();
        self
    }

    /// The dimensions along which successor blocks repeat, when stored as blocks and some
    /// do: with the block store.
    pub fn repeating_blocks(&self) -> Option<(&BlockStore, &[bool])> {
        match &self.store {
            Store::Blocks(b) if self.repeats_along.contains(&true) => {
                Some((b, &self.repeats_along))
            }
            _ => None,
        }
    }

    /// Assembles an abstraction from per-chunk results of a builder, in cell order: each
    /// chunk holds the successor counts of its pairs and their concatenated successors.
    pub fn from_chunks<const M: usize>(
        num_cells: usize,
        actions: &ActionSet<M>,
        chunks: Vec<(Vec<u32>, Vec<CellId>)>,
    ) -> Self {
        let total: usize = chunks.iter().map(|c| c.1.len()).sum();
        let mut successors = Vec::with_capacity(total);
        let mut counts = Vec::with_capacity(num_cells * actions.len());
        for (c, s) in chunks {
            counts.extend(c);
            successors.extend(s);
        }
        Self::from_counts(
            num_cells,
            actions.len(),
            Self::timesteps_of(actions),
            counts,
            successors,
        )
    }

    /// The timestep index of every action, as an abstraction records it.
    pub fn timesteps_of<const M: usize>(actions: &ActionSet<M>) -> Vec<usize> {
        actions.ids().map(|a| actions.split(a).1).collect()
    }

    /// Whether the successor sets are stored as blocks (growth-bound) or lists.
    pub fn stores_blocks(&self) -> bool {
        matches!(self.store, Store::Blocks(_))
    }

    /// The grid shape its blocks index, when the successor sets are stored as blocks.
    pub fn block_shape(&self) -> Option<&BlockShape> {
        match &self.store {
            Store::Blocks(b) => Some(b.shape()),
            Store::Lists { .. } => None,
        }
    }

    /// Cells per slab of the slowest grid dimension when sets are blocks (a range of
    /// whole slabs is what [`Successors::for_each_run_in`] takes), 1 for lists.
    pub fn slab_cells(&self) -> u32 {
        match &self.store {
            Store::Lists { .. } => 1,
            Store::Blocks(b) => b.shape().slab_cells(),
        }
    }

    pub fn num_cells(&self) -> usize {
        self.num_cells
    }

    pub fn num_actions(&self) -> usize {
        self.num_actions
    }

    pub fn num_pairs(&self) -> u64 {
        (self.num_cells * self.num_actions) as u64
    }

    pub fn pair(&self, cell: CellId, action: ActionId) -> PairId {
        PairId(cell.0 as u64 * self.num_actions as u64 + u64::from(action.0))
    }

    pub fn split(&self, pair: PairId) -> (CellId, ActionId) {
        pair.split(self.num_actions as u64)
    }

    /// The successor cells of a pair (empty: the action is unavailable there).
    pub fn successors(&self, cell: CellId, action: ActionId) -> Successors<'_> {
        self.successors_of(self.pair(cell, action))
    }

    pub fn successors_of(&self, pair: PairId) -> Successors<'_> {
        let p = pair.0 as usize;
        match &self.store {
            Store::Lists { offsets, cells } => {
                Successors::List(&cells[offsets[p] as usize..offsets[p + 1] as usize])
            }
            Store::Blocks(b) => Successors::Block(b.block(p)),
        }
    }

    pub fn is_available(&self, cell: CellId, action: ActionId) -> bool {
        !self.successors(cell, action).is_empty()
    }

    pub fn num_transitions(&self) -> u64 {
        self.num_transitions
    }

    pub fn timestep_of(&self, action: ActionId) -> usize {
        self.action_timestep[action.index()]
    }

    /// Statistics of the abstraction, overall and per timestep.
    pub fn stats(&self) -> AbstractionStats {
        let mut per_timestep = vec![TimestepStats::default(); self.num_timesteps];
        let mut max_successors = 0usize;
        for cell in 0..self.num_cells as u32 {
            for action in 0..self.num_actions as u32 {
                let succ = self.successors(CellId(cell), ActionId(action));
                if succ.is_empty() {
                    continue;
                }
                let t = &mut per_timestep[self.action_timestep[action as usize]];
                t.available_pairs += 1;
                t.transitions += succ.len() as u64;
                if succ.contains(CellId(cell)) {
                    t.self_loop_pairs += 1;
                }
                max_successors = max_successors.max(succ.len());
            }
        }
        let available_pairs = per_timestep.iter().map(|t| t.available_pairs).sum();
        let self_loop_pairs = per_timestep.iter().map(|t| t.self_loop_pairs).sum();
        AbstractionStats {
            cells: self.num_cells as u64,
            actions: self.num_actions as u64,
            available_pairs,
            transitions: self.num_transitions(),
            self_loop_pairs,
            max_successors: max_successors as u64,
            per_timestep,
        }
    }

    /// Bytes held by the successor arrays.
    pub fn memory_bytes(&self) -> usize {
        match &self.store {
            Store::Lists { offsets, cells } => {
                offsets.len() * std::mem::size_of::<u64>()
                    + cells.len() * std::mem::size_of::<CellId>()
            }
            Store::Blocks(b) => b.memory_bytes(),
        }
    }
}

/// Counts that describe an abstraction.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct AbstractionStats {
    pub cells: u64,
    pub actions: u64,
    /// Pairs whose action is available (its successor box stays in the state box).
    pub available_pairs: u64,
    pub transitions: u64,
    /// Available pairs whose successors include the cell itself (stuttering).
    pub self_loop_pairs: u64,
    pub max_successors: u64,
    pub per_timestep: Vec<TimestepStats>,
}

impl AbstractionStats {
    pub fn mean_successors(&self) -> f64 {
        if self.available_pairs == 0 {
            0.0
        } else {
            self.transitions as f64 / self.available_pairs as f64
        }
    }

    /// Share of available pairs that stutter.
    pub fn self_loop_share(&self) -> f64 {
        if self.available_pairs == 0 {
            0.0
        } else {
            self.self_loop_pairs as f64 / self.available_pairs as f64
        }
    }
}

/// The statistics of the actions of one timestep.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct TimestepStats {
    pub available_pairs: u64,
    pub transitions: u64,
    pub self_loop_pairs: u64,
}

/// Refuses action sets no builder can index: empty, or past 32-bit action ids.
pub fn check_actions<const M: usize>(actions: &ActionSet<M>) -> Result<(), AbstractionError> {
    if actions.is_empty() {
        return Err(AbstractionError::NoActions);
    }
    if u32::try_from(actions.len()).is_err() {
        return Err(AbstractionError::TooManyActions(actions.len()));
    }
    Ok(())
}

/// Reports how many cells a builder has finished; called from worker threads.
pub type Progress<'a> = &'a (dyn Fn(u64) + Sync);

/// A way of computing an abstraction of a system on a grid for an action set.
pub trait AbstractionBuilder<S, const N: usize, const M: usize>
where
    S: ControlSystem<N, M>,
{
    fn build(
        &self,
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
        progress: Progress<'_>,
    ) -> Result<Abstraction, AbstractionError>;
}
