//! For every cell, the usable pairs that have it as a successor: what the min-max Dijkstra
//! sweep walks when a cell settles.
//!
//! Each cell's pairs are sorted and stored as LEB128-encoded differences. The pairs of one
//! cell come from nearby cells, so most differences take one or two bytes where a pair id
//! takes four: this array is the largest of the synthesis, about the size of the
//! abstraction's successor lists it inverts.

use crate::abstraction::{Abstraction, PairId};
use crate::grid::CellId;
use rayon::prelude::*;

/// Chunks of target cells per thread: enough to balance the threads; few, because every
/// chunk visits the pairs of the slabs that reach it.
const CHUNKS_PER_THREAD: usize = 2;

/// The encoded predecessor lists of a run of target cells.
struct Chunk {
    first_cell: u32,
    /// Byte offset of each cell's list in `bytes`, one more than the chunk's cells.
    offsets: Vec<u64>,
    bytes: Vec<u8>,
}

/// The predecessor lists, in chunks of whole slabs of target cells (see
/// [`Abstraction::slab_cells`]), each chunk encoded by its own task.
pub struct Predecessors {
    cells_per_chunk: u32,
    chunks: Vec<Chunk>,
}

impl Predecessors {
    /// The predecessors through the pairs `listed(p)` (the usable ones, say). The lists do
    /// not depend on the chunking or the number of threads: each is the sorted set of its
    /// pairs.
    pub fn new(abs: &Abstraction, listed: impl Fn(u64) -> bool + Sync) -> Self {
        Self::of(abs, &Filter(listed))
    }

    /// The predecessors through the pairs of a sorted list of pair ids (a few among many:
    /// only the listed pairs are visited).
    pub fn of_pairs(abs: &Abstraction, sorted: &[u64]) -> Self {
        debug_assert!(sorted.is_sorted());
        Self::of(abs, &Sorted(sorted))
    }

    fn of(abs: &Abstraction, listed: &impl PairSource) -> Self {
        let cells = abs.num_cells() as u32;
        let slab = abs.slab_cells().max(1);
        let slabs = cells.div_ceil(slab);
        let wanted = (CHUNKS_PER_THREAD * rayon::current_num_threads()) as u32;
        let slabs_per_chunk = slabs.div_ceil(wanted.clamp(1, slabs.max(1)));
        let cells_per_chunk = slabs_per_chunk * slab;
        let actions = abs.num_actions() as u64;
        // The id range the usable successors of each slab of source cells span: a chunk
        // visits only the slabs that can reach it.
        let reach: Vec<(u32, u32)> = (0..slabs)
            .into_par_iter()
            .map(|g| {
                let (mut lo, mut hi) = (u32::MAX, 0u32);
                let (from, to) = slab_pairs(g, slab, cells, actions);
                listed.each_in(from, to, |p| {
                    if let Some((first, last)) = abs.successors_of(PairId(p)).first_last() {
                        lo = lo.min(first);
                        hi = hi.max(last);
                    }
                });
                (lo, hi)
            })
            .collect();
        let chunk_starts: Vec<u32> = (0..cells).step_by(cells_per_chunk as usize).collect();
        let chunks = chunk_starts
            .into_par_iter()
            .map(|c0| {
                let c1 = (c0 + cells_per_chunk).min(cells);
                let sources: Vec<u32> = (0..slabs)
                    .filter(|&g| {
                        let (lo, hi) = reach[g as usize];
                        lo <= hi && lo < c1 && hi >= c0
                    })
                    .collect();
                let visit = Visit {
                    abs,
                    listed,
                    sources: &sources,
                    slab,
                    cells,
                    actions,
                    range: (c0, c1),
                };
                let n = (c1 - c0) as usize;
                // Pairs are visited in increasing order, so each cell's list arrives sorted
                // and is encoded as it comes: a first pass sizes every list in bytes, the
                // second writes it.
                let mut previous = vec![0u64; n];
                let mut offsets = vec![0u64; n + 1];
                visit.run(|c, p| {
                    offsets[c + 1] += encoded_len(p - previous[c]) as u64;
                    previous[c] = p;
                });
                for i in 0..n {
                    offsets[i + 1] += offsets[i];
                }
                let mut bytes = vec![0u8; offsets[n] as usize];
                let mut at = offsets.clone();
                previous.fill(0);
                visit.run(|c, p| {
                    at[c] = encode_at(p - previous[c], &mut bytes, at[c] as usize) as u64;
                    previous[c] = p;
                });
                Chunk {
                    first_cell: c0,
                    offsets,
                    bytes,
                }
            })
            .collect();
        Self {
            cells_per_chunk,
            chunks,
        }
    }

    /// Calls `f` for each usable pair with `cell` among its successors, in increasing order.
    pub fn for_each(&self, cell: CellId, mut f: impl FnMut(PairId)) {
        let chunk = &self.chunks[(cell.0 / self.cells_per_chunk) as usize];
        let i = (cell.0 - chunk.first_cell) as usize;
        let bytes = &chunk.bytes[chunk.offsets[i] as usize..chunk.offsets[i + 1] as usize];
        let mut pair = 0u64;
        let mut at = 0;
        while at < bytes.len() {
            pair += decode(bytes, &mut at);
            f(PairId(pair));
        }
    }
}

/// What one chunk visits: the usable pairs of its source slabs, each transition into its
/// target range.
struct Visit<'a, L> {
    abs: &'a Abstraction,
    listed: &'a L,
    sources: &'a [u32],
    slab: u32,
    cells: u32,
    actions: u64,
    range: (u32, u32),
}

impl<L: PairSource> Visit<'_, L> {
    /// Calls `f(cell - range.0, pair)` for every transition into the range, in increasing
    /// pair order.
    fn run(&self, mut f: impl FnMut(usize, u64)) {
        let c0 = self.range.0;
        for &g in self.sources {
            let (from, to) = slab_pairs(g, self.slab, self.cells, self.actions);
            self.listed.each_in(from, to, |p| {
                self.abs.successors_of(PairId(p)).for_each_run_in(
                    self.range,
                    self.slab,
                    |first, len| {
                        for c in first - c0..first - c0 + len {
                            f(c as usize, p);
                        }
                    },
                );
            });
        }
    }
}

/// The pairs whose predecessor lists are built.
trait PairSource: Sync {
    /// Calls `f` with each listed pair id in `from..to`, in increasing order.
    fn each_in(&self, from: u64, to: u64, f: impl FnMut(u64));
}

/// The pairs a predicate selects, tested one by one.
struct Filter<L>(L);

impl<L: Fn(u64) -> bool + Sync> PairSource for Filter<L> {
    fn each_in(&self, from: u64, to: u64, mut f: impl FnMut(u64)) {
        (from..to).filter(|&p| (self.0)(p)).for_each(&mut f);
    }
}

/// The pairs of a sorted list.
struct Sorted<'a>(&'a [u64]);

impl PairSource for Sorted<'_> {
    fn each_in(&self, from: u64, to: u64, f: impl FnMut(u64)) {
        let start = self.0.partition_point(|&p| p < from);
        self.0[start..]
            .iter()
            .copied()
            .take_while(|&p| p < to)
            .for_each(f);
    }
}

/// The pair ids of the cells of slab `g`.
fn slab_pairs(g: u32, slab: u32, cells: u32, actions: u64) -> (u64, u64) {
    let first = u64::from(g * slab);
    let last = u64::from(((g + 1) * slab).min(cells));
    (first * actions, last * actions)
}

/// Bytes LEB128 takes for `v`.
fn encoded_len(v: u64) -> usize {
    (64 - (v | 1).leading_zeros() as usize).div_ceil(7)
}

/// LEB128: seven bits per byte, low first, the high bit set on all but the last byte.
/// Writes `v` at `out[at..]` and returns the position after it.
fn encode_at(mut v: u64, out: &mut [u8], mut at: usize) -> usize {
    while v >= 0x80 {
        out[at] = (v as u8) | 0x80;
        v >>= 7;
        at += 1;
    }
    out[at] = v as u8;
    at + 1
}

/// The value encoded at `bytes[*at..]`; moves `at` past it.
#[inline]
fn decode(bytes: &[u8], at: &mut usize) -> u64 {
    let mut v = 0u64;
    let mut shift = 0;
    loop {
        let b = bytes[*at];
        *at += 1;
        v |= u64::from(b & 0x7f) << shift;
        if b < 0x80 {
            return v;
        }
        shift += 7;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_transition_of_a_usable_pair_is_listed_once_in_order() {
        // 6 cells, 2 actions; a few hand-made lists, some large pair gaps.
        let lists: Vec<Vec<u32>> = vec![
            vec![0, 1],
            vec![5],
            vec![],
            vec![1, 2, 3],
            vec![0, 5],
            vec![4],
            vec![2],
            vec![],
            vec![0, 1, 2, 3, 4, 5],
            vec![3],
            vec![1],
            vec![5],
        ];
        let counts = lists.iter().map(|l| l.len() as u32);
        let succ = lists.iter().flatten().map(|&c| CellId(c)).collect();
        let abs = Abstraction::from_counts(6, 2, vec![0, 0], counts, succ);
        let usable: Vec<bool> = (0..12).map(|p| p != 4).collect();
        let remaining: Vec<u32> = (0..12)
            .map(|p| if usable[p] { lists[p].len() as u32 } else { 0 })
            .collect();
        let preds = Predecessors::new(&abs, |p| remaining[p as usize] > 0);
        let ids: Vec<u64> = (0..12).filter(|&p| remaining[p as usize] > 0).collect();
        let of_list = Predecessors::of_pairs(&abs, &ids);
        for c in 0..6u32 {
            let expect: Vec<u64> = (0..12u64)
                .filter(|&p| usable[p as usize] && lists[p as usize].contains(&c))
                .collect();
            for (how, preds) in [("filter", &preds), ("list", &of_list)] {
                let mut got = Vec::new();
                preds.for_each(CellId(c), |p| got.push(p.0));
                assert_eq!(got, expect, "cell {c} by {how}");
            }
        }
    }

    #[test]
    fn differences_round_trip_through_the_encoding() {
        let values = [0u64, 1, 127, 128, 300, 1 << 35, u64::MAX];
        let lens: Vec<usize> = values.iter().map(|&v| encoded_len(v)).collect();
        assert_eq!(lens, [1, 1, 1, 2, 2, 6, 10]);
        let mut bytes = vec![0u8; lens.iter().sum()];
        let mut end = 0;
        for v in values {
            end = encode_at(v, &mut bytes, end);
        }
        assert_eq!(end, bytes.len());
        let mut at = 0;
        let back: Vec<u64> = values.iter().map(|_| decode(&bytes, &mut at)).collect();
        assert_eq!(back, values);
        assert_eq!(at, bytes.len());
    }
}
