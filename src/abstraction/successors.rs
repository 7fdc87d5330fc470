//! How an abstraction stores its successor sets, and the view a caller gets of one set.
//!
//! A growth-bound successor set is always a block of cells (the cells meeting a box), so it
//! is stored as the block's bounds, two bytes per bound: 12 bytes per pair in three
//! dimensions where the cell list averages about 200 here. Sampled sets are arbitrary and keep
//! explicit sorted lists. Both are read through [`Successors`].

use crate::grid::{CellId, CellRange, Grid};

/// Most dimensions a block store handles; higher-dimensional grids keep explicit lists.
pub const MAX_BLOCK_DIMS: usize = 4;

/// The shape of the grid a block store indexes: cells per dimension and id strides
/// (dimension 0 fastest, as in [`Grid`]).
#[derive(Clone, Debug, PartialEq)]
pub struct BlockShape {
    dims: usize,
    counts: [u32; MAX_BLOCK_DIMS],
    strides: [u32; MAX_BLOCK_DIMS],
}

impl BlockShape {
    /// The shape of `grid`, or `None` when its blocks cannot be stored in two-byte bounds
    /// (more than 65,536 cells along a dimension, more than four dimensions, or a periodic
    /// dimension).
    pub fn of<const N: usize>(grid: &Grid<N>) -> Option<Self> {
        // A block that wraps around a periodic dimension is not one interval of indices
        // there, which the block store and the predecessor passes assume.
        if N == 0
            || N > MAX_BLOCK_DIMS
            || grid.counts().iter().any(|&c| c > 1 << 16)
            || grid.periods().any()
        {
            return None;
        }
        let mut counts = [1u32; MAX_BLOCK_DIMS];
        let mut strides = [0u32; MAX_BLOCK_DIMS];
        let mut stride = 1u32;
        for d in 0..N {
            counts[d] = grid.counts()[d];
            strides[d] = stride;
            // Cell ids fit 32 bits (the grid refuses more), so the product does too.
            stride = stride.wrapping_mul(counts[d]);
        }
        Some(Self {
            dims: N,
            counts,
            strides,
        })
    }

    pub fn dims(&self) -> usize {
        self.dims
    }

    /// Cells per dimension, the first [`BlockShape::dims`] entries.
    pub fn counts(&self) -> &[u32] {
        &self.counts[..self.dims]
    }

    /// Id strides per dimension, the first [`BlockShape::dims`] entries.
    pub fn strides(&self) -> &[u32] {
        &self.strides[..self.dims]
    }

    /// Cells in one slab (the id stride of the last dimension).
    pub fn slab_cells(&self) -> u32 {
        self.strides[self.dims - 1]
    }

    pub fn index_of(&self, cell: CellId) -> [u32; MAX_BLOCK_DIMS] {
        let mut rest = cell.0;
        let mut index = [0u32; MAX_BLOCK_DIMS];
        for (k, &n) in index.iter_mut().zip(&self.counts).take(self.dims) {
            *k = rest % n;
            rest /= n;
        }
        index
    }
}

/// The successor blocks of every pair, `2 * dims` bounds per pair: `lo[0..dims]` then
/// `hi[0..dims]`, inclusive. An empty set (an unavailable action) has `lo[0] > hi[0]`.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockStore {
    shape: BlockShape,
    bounds: Vec<u16>,
}

/// Bounds of an empty block in dimension 0 (the rest are zero).
const EMPTY_LO: u16 = 1;
const EMPTY_HI: u16 = 0;

impl BlockStore {
    pub fn new(shape: BlockShape, bounds: Vec<u16>) -> Self {
        assert!(
            bounds.len().is_multiple_of(2 * shape.dims),
            "2 * dims bounds per pair"
        );
        Self { shape, bounds }
    }

    pub fn shape(&self) -> &BlockShape {
        &self.shape
    }

    pub fn num_pairs(&self) -> usize {
        self.bounds.len() / (2 * self.shape.dims)
    }

    /// Writes the bounds of a block into a builder's slot of `2 * N` bounds.
    pub fn write<const N: usize>(slot: &mut [u16], range: &CellRange<N>) {
        // Each bound is below the dimension's count, at most 65,536 (checked by
        // `BlockShape::of`), so it fits 16 bits.
        for d in 0..N {
            slot[d] = range.lo[d] as u16;
            slot[N + d] = range.hi[d] as u16;
        }
    }

    /// Writes the bounds of an empty set into a slot.
    pub fn write_empty(slot: &mut [u16]) {
        slot.fill(0);
        slot[0] = EMPTY_LO;
        slot[slot.len() / 2] = EMPTY_HI;
    }

    pub fn block(&self, pair: usize) -> CellBlock<'_> {
        let w = 2 * self.shape.dims;
        CellBlock {
            bounds: &self.bounds[pair * w..(pair + 1) * w],
            shape: &self.shape,
        }
    }

    pub fn memory_bytes(&self) -> usize {
        self.bounds.len() * std::mem::size_of::<u16>()
    }
}

/// One pair's successor block.
#[derive(Clone, Copy, Debug)]
pub struct CellBlock<'a> {
    bounds: &'a [u16],
    shape: &'a BlockShape,
}

impl CellBlock<'_> {
    /// The lowest index of the block along `d`.
    pub fn lo(&self, d: usize) -> u32 {
        u32::from(self.bounds[d])
    }

    /// The highest index of the block along `d`.
    pub fn hi(&self, d: usize) -> u32 {
        u32::from(self.bounds[self.shape.dims + d])
    }

    pub fn is_empty(&self) -> bool {
        self.bounds[0] > self.bounds[self.shape.dims]
    }

    pub fn len(&self) -> usize {
        if self.is_empty() {
            return 0;
        }
        (0..self.shape.dims)
            .map(|d| (self.hi(d) - self.lo(d) + 1) as usize)
            .product()
    }

    pub fn contains(&self, cell: CellId) -> bool {
        self.contains_index(&self.shape.index_of(cell))
    }

    /// [`CellBlock::contains`] for a cell given by its multi-index.
    pub fn contains_index(&self, index: &[u32; MAX_BLOCK_DIMS]) -> bool {
        (0..self.shape.dims).all(|d| self.lo(d) <= index[d] && index[d] <= self.hi(d))
    }

    /// Calls `f(first, len)` for each run of consecutive ids of the block (a row along
    /// dimension 0) whose slowest-dimension index is in `slabs`, in increasing id order.
    pub fn for_each_run_in(&self, slabs: (u32, u32), mut f: impl FnMut(u32, u32)) {
        let dims = self.shape.dims;
        let last = dims - 1;
        // The slab test first: a predecessor pass rejects most blocks here.
        let lo_last = self.lo(last).max(slabs.0);
        let hi_last = self.hi(last).min(slabs.1.saturating_sub(1));
        if lo_last > hi_last || self.is_empty() {
            return;
        }
        let s = &self.shape.strides;
        let (lo0, run) = (self.lo(0), self.hi(0) - self.lo(0) + 1);
        // The common dimensions written out; the odometer below covers the rest.
        match dims {
            1 => f(lo_last, hi_last - lo_last + 1),
            2 => {
                for j in lo_last..=hi_last {
                    f(lo0 + j * s[1], run);
                }
            }
            3 => {
                for k in lo_last..=hi_last {
                    let base = lo0 + k * s[2];
                    for j in self.lo(1)..=self.hi(1) {
                        f(base + j * s[1], run);
                    }
                }
            }
            _ => {
                let (mut lo, mut hi) = ([0u32; MAX_BLOCK_DIMS], [0u32; MAX_BLOCK_DIMS]);
                for d in 0..dims {
                    lo[d] = self.lo(d);
                    hi[d] = self.hi(d);
                }
                lo[last] = lo_last;
                hi[last] = hi_last;
                let mut index = lo;
                loop {
                    let first: u32 = (0..dims).map(|d| index[d] * s[d]).sum();
                    f(first, run);
                    // Odometer over dimensions 1.., dimension 1 fastest: increasing ids.
                    let mut next = false;
                    for d in 1..dims {
                        if index[d] < hi[d] {
                            index[d] += 1;
                            next = true;
                            break;
                        }
                        index[d] = lo[d];
                    }
                    if !next {
                        return;
                    }
                }
            }
        }
    }

    /// Calls `f(first, len)` for each run of consecutive ids of the block.
    pub fn for_each_run(&self, f: impl FnMut(u32, u32)) {
        self.for_each_run_in((0, u32::MAX), f);
    }
}

/// The successors of one pair: a sorted list or a block. Iterating gives increasing ids.
#[derive(Clone, Copy, Debug)]
pub enum Successors<'a> {
    List(&'a [CellId]),
    Block(CellBlock<'a>),
}

impl<'a> Successors<'a> {
    pub fn len(&self) -> usize {
        match self {
            Successors::List(s) => s.len(),
            Successors::Block(b) => b.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        match self {
            Successors::List(s) => s.is_empty(),
            Successors::Block(b) => b.is_empty(),
        }
    }

    pub fn contains(&self, cell: CellId) -> bool {
        match self {
            Successors::List(s) => s.binary_search(&cell).is_ok(),
            Successors::Block(b) => b.contains(cell),
        }
    }

    /// The smallest and the largest cell id, `None` when empty.
    pub fn first_last(&self) -> Option<(u32, u32)> {
        match self {
            Successors::List(s) => Some((s.first()?.0, s.last()?.0)),
            Successors::Block(b) => {
                if b.is_empty() {
                    return None;
                }
                let dims = b.shape.dims;
                let id = |corner: usize| -> u32 {
                    (0..dims)
                        .map(|d| u32::from(b.bounds[corner + d]) * b.shape.strides[d])
                        .sum()
                };
                Some((id(0), id(dims)))
            }
        }
    }

    /// Calls `f(first, len)` for each run of consecutive ids with `first` in
    /// `cells.0 .. cells.1`, in increasing order. For a block, `cells` must be whole slabs
    /// of the slowest dimension (a predecessor pass splits on them); a list takes any range.
    pub fn for_each_run_in(&self, cells: (u32, u32), slab_cells: u32, mut f: impl FnMut(u32, u32)) {
        match self {
            Successors::List(s) => {
                let from = s.partition_point(|c| c.0 < cells.0);
                let to = s.partition_point(|c| c.0 < cells.1);
                for c in &s[from..to] {
                    f(c.0, 1);
                }
            }
            Successors::Block(b) => {
                debug_assert!(cells.0.is_multiple_of(slab_cells));
                let slabs = (cells.0 / slab_cells, cells.1.div_ceil(slab_cells));
                b.for_each_run_in(slabs, f);
            }
        }
    }

    /// Calls `f(first, len)` for each run of consecutive ids, in increasing order.
    pub fn for_each_run(&self, mut f: impl FnMut(u32, u32)) {
        match self {
            Successors::List(s) => s.iter().for_each(|c| f(c.0, 1)),
            Successors::Block(b) => b.for_each_run(f),
        }
    }

    /// The cells in increasing order.
    pub fn iter(&self) -> SuccessorIter<'a> {
        match *self {
            Successors::List(s) => SuccessorIter::List(s.iter()),
            Successors::Block(b) => SuccessorIter::Block(BlockIter::new(b)),
        }
    }

    pub fn to_vec(&self) -> Vec<CellId> {
        self.iter().collect()
    }
}

/// Two successor sets are equal when they hold the same cells, however they are stored.
impl PartialEq for Successors<'_> {
    fn eq(&self, other: &Self) -> bool {
        self.len() == other.len() && self.iter().eq(other.iter())
    }
}

/// The cells of a [`Successors`], in increasing order.
pub enum SuccessorIter<'a> {
    List(std::slice::Iter<'a, CellId>),
    Block(BlockIter),
}

impl Iterator for SuccessorIter<'_> {
    type Item = CellId;

    fn next(&mut self) -> Option<CellId> {
        match self {
            SuccessorIter::List(s) => s.next().copied(),
            SuccessorIter::Block(b) => b.next(),
        }
    }
}

/// The cells of a block: an odometer over its multi-indices, dimension 0 fastest.
pub struct BlockIter {
    dims: usize,
    lo: [u32; MAX_BLOCK_DIMS],
    hi: [u32; MAX_BLOCK_DIMS],
    strides: [u32; MAX_BLOCK_DIMS],
    index: [u32; MAX_BLOCK_DIMS],
    done: bool,
}

impl BlockIter {
    fn new(b: CellBlock<'_>) -> Self {
        let dims = b.shape.dims;
        let (mut lo, mut hi) = ([0u32; MAX_BLOCK_DIMS], [0u32; MAX_BLOCK_DIMS]);
        for d in 0..dims {
            lo[d] = b.lo(d);
            hi[d] = b.hi(d);
        }
        Self {
            dims,
            lo,
            hi,
            strides: b.shape.strides,
            index: lo,
            done: b.is_empty(),
        }
    }
}

impl Iterator for BlockIter {
    type Item = CellId;

    fn next(&mut self) -> Option<CellId> {
        if self.done {
            return None;
        }
        let id = (0..self.dims)
            .map(|d| self.index[d] * self.strides[d])
            .sum();
        self.done = true;
        for d in 0..self.dims {
            if self.index[d] < self.hi[d] {
                self.index[d] += 1;
                self.done = false;
                break;
            }
            self.index[d] = self.lo[d];
        }
        Some(CellId(id))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Hyperbox;

    fn grid() -> Grid<3> {
        Grid::new(
            Hyperbox::new([0.0, 0.0, 0.0], [7.0, 5.0, 4.0]).unwrap(),
            [1.0, 1.0, 1.0],
        )
        .unwrap()
    }

    #[test]
    fn a_block_lists_the_cells_of_its_range_in_increasing_order() {
        let grid = grid();
        let shape = BlockShape::of(&grid).unwrap();
        let range = CellRange {
            lo: [1, 2, 0],
            hi: [3, 4, 2],
        };
        let mut bounds = vec![0u16; 12];
        BlockStore::write(&mut bounds[..6], &range);
        BlockStore::write_empty(&mut bounds[6..]);
        let store = BlockStore::new(shape, bounds);
        let block = Successors::Block(store.block(0));
        let expect: Vec<CellId> = grid.cells_in(&range).collect();
        assert_eq!(block.to_vec(), expect);
        assert_eq!(block.len(), expect.len());
        assert_eq!(
            block.first_last(),
            Some((expect[0].0, expect.last().unwrap().0))
        );
        for c in grid.cells() {
            assert_eq!(block.contains(c), expect.contains(&c), "{c:?}");
        }
        let mut runs = Vec::new();
        block.for_each_run(|first, len| runs.extend((first..first + len).map(CellId)));
        assert_eq!(runs, expect);
        // Restricted to slab 1 (ids 35..70): the same cells, those of that slab.
        let mut slab = Vec::new();
        block.for_each_run_in((35, 70), 35, |first, len| {
            slab.extend((first..first + len).map(CellId))
        });
        let in_slab: Vec<CellId> = expect
            .iter()
            .copied()
            .filter(|c| (35..70).contains(&c.0))
            .collect();
        assert_eq!(slab, in_slab);
        let empty = Successors::Block(store.block(1));
        assert_eq!((empty.is_empty(), empty.len()), (true, 0));
        assert!(empty.to_vec().is_empty());
        assert!(!empty.contains(CellId(0)) && empty.first_last().is_none());
    }

    /// Every block of a small grid, in every slab range, against the grid's own listing.
    fn blocks_match_the_grid<const N: usize>(counts: [u32; N]) {
        let grid = Grid::new(
            Hyperbox::new([0.0; N], counts.map(f64::from)).unwrap(),
            [1.0; N],
        )
        .unwrap();
        let shape = BlockShape::of(&grid).unwrap();
        let slab = shape.slab_cells();
        let mut seed = 7u64;
        let mut next = |n: u32| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) % u64::from(n)) as u32
        };
        for _ in 0..200 {
            let (mut lo, mut hi) = ([0u32; N], [0u32; N]);
            for d in 0..N {
                let (a, b) = (next(counts[d]), next(counts[d]));
                (lo[d], hi[d]) = (a.min(b), a.max(b));
            }
            let range = CellRange { lo, hi };
            let mut bounds = vec![0u16; 2 * N];
            BlockStore::write(&mut bounds, &range);
            let store = BlockStore::new(shape.clone(), bounds);
            let block = Successors::Block(store.block(0));
            let expect: Vec<CellId> = grid.cells_in(&range).collect();
            assert_eq!(block.to_vec(), expect);
            let (s0, s1) = (next(counts[N - 1]), next(counts[N - 1]) + 1);
            let cells = (s0 * slab, s1 * slab);
            let mut got = Vec::new();
            block.for_each_run_in(cells, slab, |first, len| {
                got.extend((first..first + len).map(CellId))
            });
            let want: Vec<CellId> = expect
                .iter()
                .copied()
                .filter(|c| cells.0 <= c.0 && c.0 < cells.1)
                .collect();
            assert_eq!(got, want, "{range:?} in {cells:?}");
        }
    }

    #[test]
    fn blocks_list_their_cells_in_one_to_four_dimensions() {
        blocks_match_the_grid([9]);
        blocks_match_the_grid([6, 5]);
        blocks_match_the_grid([5, 4, 6]);
        blocks_match_the_grid([3, 4, 2, 5]);
    }

    #[test]
    fn grids_too_long_for_two_byte_bounds_have_no_block_shape() {
        let long = Grid::new(Hyperbox::new([0.0], [70000.0]).unwrap(), [1.0]).unwrap();
        assert!(BlockShape::of(&long).is_none());
        let ok = Grid::new(Hyperbox::new([0.0], [65536.0]).unwrap(), [1.0]).unwrap();
        assert!(BlockShape::of(&ok).is_some());
    }
}
