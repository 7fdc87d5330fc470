//! Whether a pair's successor set meets no obstacle cell: the test that decides which pairs
//! the synthesis may use, asked once per pair before the sweep.

use crate::abstraction::{Abstraction, BlockShape, CellBlock, MAX_BLOCK_DIMS, Successors};

/// Obstacle counts arranged so that a set's count takes a few lookups, not one per cell.
pub enum ObstacleFree {
    /// No obstacle cell: every set is free.
    Everywhere,
    /// Obstacle cells before each id: a run of ids is free when the count does not change
    /// across it (successor lists, walked run by run).
    Runs(Vec<u32>),
    /// A summed-area table over the block grid: entry `i` counts the obstacle cells whose
    /// multi-index is below `i` in every dimension, so a block's count is the alternating
    /// sum over its `2^dims` corners, whatever its size.
    Corners {
        dims: usize,
        /// Id strides of the table, whose counts are the grid's plus one.
        strides: [usize; MAX_BLOCK_DIMS],
        sums: Vec<u32>,
    },
}

impl ObstacleFree {
    pub fn new(abs: &Abstraction, obstacle: &[bool]) -> Self {
        if !obstacle.iter().any(|&o| o) {
            return ObstacleFree::Everywhere;
        }
        match abs.block_shape() {
            Some(shape) => Self::corners(shape, obstacle),
            None => {
                let mut before = Vec::with_capacity(obstacle.len() + 1);
                before.push(0u32);
                for (c, &o) in obstacle.iter().enumerate() {
                    before.push(before[c] + u32::from(o));
                }
                ObstacleFree::Runs(before)
            }
        }
    }

    fn corners(shape: &BlockShape, obstacle: &[bool]) -> Self {
        let dims = shape.dims();
        let counts = shape.counts();
        let mut strides = [0usize; MAX_BLOCK_DIMS];
        let mut size = 1usize;
        for d in 0..dims {
            strides[d] = size;
            size *= counts[d] as usize + 1;
        }
        // Each obstacle cell at index j is counted at table index j + 1, then prefix sums
        // along each dimension in turn make entry i the count below i.
        let mut sums = vec![0u32; size];
        for (cell, _) in obstacle.iter().enumerate().filter(|(_, o)| **o) {
            let index = shape.index_of(crate::grid::CellId(cell as u32));
            let at: usize = (0..dims)
                .map(|d| (index[d] as usize + 1) * strides[d])
                .sum();
            sums[at] = 1;
        }
        for d in 0..dims {
            let (stride, len) = (strides[d], counts[d] as usize + 1);
            for i in 0..size {
                if (i / stride) % len != 0 {
                    sums[i] += sums[i - stride];
                }
            }
        }
        ObstacleFree::Corners {
            dims,
            strides,
            sums,
        }
    }

    /// Whether no cell of `successors` is an obstacle.
    pub fn is_free(&self, successors: &Successors<'_>) -> bool {
        match (self, successors) {
            (ObstacleFree::Everywhere, _) => true,
            (ObstacleFree::Corners { .. }, Successors::Block(block)) => {
                block.is_empty() || self.block_count(block) == 0
            }
            (ObstacleFree::Runs(before), _) => {
                let mut free = true;
                successors.for_each_run(|first, len| {
                    free &= before[(first + len) as usize] == before[first as usize];
                });
                free
            }
            (ObstacleFree::Corners { .. }, Successors::List(_)) => {
                unreachable!("a block table is built only for an abstraction of blocks")
            }
        }
    }

    /// The obstacle cells of a non-empty block.
    fn block_count(&self, block: &CellBlock<'_>) -> u32 {
        let ObstacleFree::Corners {
            dims,
            strides,
            sums,
        } = self
        else {
            return 0;
        };
        match dims {
            1 => corner_sum::<1>(block, strides, sums),
            2 => corner_sum::<2>(block, strides, sums),
            3 => corner_sum::<3>(block, strides, sums),
            _ => corner_sum::<4>(block, strides, sums),
        }
    }
}

/// The alternating sum of the table over a block's `2^D` corners (`D` a constant, so the
/// loops unroll), in wrapping arithmetic: partial sums may leave `u32`, the result (at most
/// the grid's cell count) does not, so it is exact.
#[inline]
fn corner_sum<const D: usize>(
    block: &CellBlock<'_>,
    strides: &[usize; MAX_BLOCK_DIMS],
    sums: &[u32],
) -> u32 {
    let lo: [usize; D] = std::array::from_fn(|d| block.lo(d) as usize * strides[d]);
    let hi: [usize; D] = std::array::from_fn(|d| (block.hi(d) as usize + 1) * strides[d]);
    let mut total = 0u32;
    for corner in 0..1usize << D {
        let at: usize = (0..D)
            .map(|d| if corner >> d & 1 == 1 { hi[d] } else { lo[d] })
            .sum();
        // The corner's sign: + when its count of low ends has the parity of D.
        if (corner.count_ones() as usize) % 2 == D % 2 {
            total = total.wrapping_add(sums[at]);
        } else {
            total = total.wrapping_sub(sums[at]);
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::abstraction::BlockStore;
    use crate::geometry::Hyperbox;
    use crate::grid::Grid;
    use rand::rngs::Xoshiro256PlusPlus;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn a_block_is_free_exactly_when_none_of_its_cells_is_an_obstacle() {
        // Random obstacles on a 7 x 5 x 4 grid, random blocks, each checked cell by cell.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let grid = Grid::new(Hyperbox::new([0.0; 3], [7.0, 5.0, 4.0]).unwrap(), [1.0; 3]).unwrap();
        let shape = BlockShape::of(&grid).unwrap();
        let counts = [7u16, 5, 4];
        let (mut free, mut blocked) = (0, 0);
        for density in [0.01, 0.03, 0.1] {
            let obstacle: Vec<bool> = (0..140).map(|_| rng.random_bool(density)).collect();
            let mut bounds = Vec::new();
            for _ in 0..300 {
                let (mut lo, mut hi) = ([0u16; 3], [0u16; 3]);
                for d in 0..3 {
                    lo[d] = rng.random_range(0..counts[d]);
                    hi[d] = rng.random_range(lo[d]..counts[d]);
                }
                bounds.extend(lo);
                bounds.extend(hi);
            }
            let store = BlockStore::new(shape.clone(), bounds);
            let table = ObstacleFree::corners(&shape, &obstacle);
            for p in 0..store.num_pairs() {
                let block = Successors::Block(store.block(p));
                let expect = !block.iter().any(|c| obstacle[c.index()]);
                assert_eq!(table.is_free(&block), expect, "pair {p}");
                if expect { free += 1 } else { blocked += 1 }
            }
        }
        // Both answers were exercised.
        assert!(free > 50 && blocked > 50, "{free} free, {blocked} blocked");
    }
}
