//! Predecessors enumerated instead of inverted, for an abstraction whose successor blocks
//! repeat along some dimensions (a system invariant along them: the aircraft's altitude,
//! the vehicle's position).
//!
//! Cells that differ only along the repeating dimensions form a *class*. For each (class,
//! action) an *envelope* is kept: along the other dimensions the union of its usable
//! cells' block ranges (the same for all of them), along the repeating ones the union of
//! their ranges relative to the cell. The predecessors of a cell are then found from its
//! class's list of (class, action) envelopes that cover it: the source cells whose
//! relative range reaches it. Where every usable cell of a (class, action) has the same
//! relative range the envelope is exact; elsewhere (rounding moved a block edge by a cell)
//! each candidate's own block is tested. The pairs visited are exactly those of the
//! inverted lists (tested), in another order, which the sweep does not depend on; the
//! memory is per class, not per transition.

use crate::abstraction::{Abstraction, BlockStore, MAX_BLOCK_DIMS, PairId};
use crate::grid::CellId;
use rayon::prelude::*;

/// A (class, action)'s envelope: `lo` and `hi` per dimension (absolute along the other
/// dimensions, relative to the source cell along the repeating ones), and whether every
/// usable cell's block equals it.
#[derive(Clone, Copy, Debug)]
struct Envelope {
    lo: [i32; MAX_BLOCK_DIMS],
    hi: [i32; MAX_BLOCK_DIMS],
    exact: bool,
}

impl Envelope {
    const NONE: Envelope = Envelope {
        lo: [i32::MAX; MAX_BLOCK_DIMS],
        hi: [i32::MIN; MAX_BLOCK_DIMS],
        exact: true,
    };

    fn is_empty(&self) -> bool {
        self.lo[0] > self.hi[0]
    }
}

pub struct Enumerated<'a> {
    store: &'a BlockStore,
    dims: usize,
    counts: [u32; MAX_BLOCK_DIMS],
    strides: [u32; MAX_BLOCK_DIMS],
    repeats: [bool; MAX_BLOCK_DIMS],
    /// Class index strides per dimension (0 along the repeating ones).
    class_strides: [u32; MAX_BLOCK_DIMS],
    actions: u32,
    /// The cell id of each class with index 0 along the repeating dimensions.
    class_base: Vec<u32>,
    envelopes: Vec<Envelope>,
    /// Per target class, the (class, action) ids whose envelope covers it.
    offsets: Vec<u32>,
    ids: Vec<u32>,
}

impl<'a> Enumerated<'a> {
    /// The envelopes of `abs`'s usable pairs (`remaining[p] > 0`), or `None` when its
    /// blocks are not known to repeat.
    pub fn new(abs: &'a Abstraction, remaining: &[u32]) -> Option<Self> {
        let (store, along) = abs.repeating_blocks()?;
        let shape = store.shape();
        let dims = shape.dims();
        let mut counts = [1u32; MAX_BLOCK_DIMS];
        let mut strides = [0u32; MAX_BLOCK_DIMS];
        let mut repeats = [false; MAX_BLOCK_DIMS];
        let mut class_strides = [0u32; MAX_BLOCK_DIMS];
        let mut classes = 1u32;
        for d in 0..dims {
            counts[d] = shape.counts()[d];
            strides[d] = shape.strides()[d];
            repeats[d] = along.get(d).copied().unwrap_or(false);
            if !repeats[d] {
                class_strides[d] = classes;
                classes *= counts[d];
            }
        }
        let actions = abs.num_actions() as u32;
        let class_index = |class: u32, d: usize| (class / class_strides[d]) % counts[d];
        let class_base: Vec<u32> = (0..classes)
            .map(|c| {
                (0..dims)
                    .filter(|&d| !repeats[d])
                    .map(|d| class_index(c, d) * strides[d])
                    .sum()
            })
            .collect();
        // The cells of a class: its base plus every combination along the repeating dims.
        let repeating: Vec<usize> = (0..dims).filter(|&d| repeats[d]).collect();
        let per_class: u32 = repeating.iter().map(|&d| counts[d]).product();
        let envelopes: Vec<Envelope> = (0..classes)
            .into_par_iter()
            .flat_map_iter(|class| {
                let mut env = vec![Envelope::NONE; actions as usize];
                let mut first = vec![true; actions as usize];
                for k in 0..per_class {
                    let mut rest = k;
                    let mut cell = class_base[class as usize];
                    let mut offset = [0i32; MAX_BLOCK_DIMS];
                    for &d in &repeating {
                        let i = rest % counts[d];
                        rest /= counts[d];
                        cell += i * strides[d];
                        offset[d] = i as i32;
                    }
                    for a in 0..actions {
                        let p = u64::from(cell) * u64::from(actions) + u64::from(a);
                        if remaining[p as usize] == 0 {
                            continue;
                        }
                        let block = store.block(p as usize);
                        let e = &mut env[a as usize];
                        let mut same = true;
                        for (d, &shift) in offset.iter().enumerate().take(dims) {
                            let lo = block.lo(d) as i32 - shift;
                            let hi = block.hi(d) as i32 - shift;
                            same &= first[a as usize] || (lo == e.lo[d] && hi == e.hi[d]);
                            e.lo[d] = e.lo[d].min(lo);
                            e.hi[d] = e.hi[d].max(hi);
                        }
                        e.exact &= same;
                        first[a as usize] = false;
                    }
                }
                env
            })
            .collect();
        // Inverted per target class: count, then fill, in id order.
        let cover = |e: &Envelope, mut f: Box<dyn FnMut(u32) + '_>| {
            if e.is_empty() {
                return;
            }
            let mut ranges = [(0u32, 0u32); MAX_BLOCK_DIMS];
            for d in 0..dims {
                if !repeats[d] {
                    ranges[d] = (
                        e.lo[d].max(0) as u32,
                        e.hi[d].min(counts[d] as i32 - 1) as u32,
                    );
                }
            }
            odometer(dims, &repeats, &ranges, |index| {
                f((0..dims)
                    .filter(|&d| !repeats[d])
                    .map(|d| index[d] * class_strides[d])
                    .sum())
            });
        };
        let mut offsets = vec![0u32; classes as usize + 1];
        for e in &envelopes {
            cover(e, Box::new(|tc| offsets[tc as usize + 1] += 1));
        }
        for c in 0..classes as usize {
            offsets[c + 1] += offsets[c];
        }
        let mut ids = vec![0u32; offsets[classes as usize] as usize];
        let mut at = offsets.clone();
        for (id, e) in envelopes.iter().enumerate() {
            cover(
                e,
                Box::new(|tc| {
                    ids[at[tc as usize] as usize] = id as u32;
                    at[tc as usize] += 1;
                }),
            );
        }
        Some(Self {
            store,
            dims,
            counts,
            strides,
            repeats,
            class_strides,
            actions,
            class_base,
            envelopes,
            offsets,
            ids,
        })
    }

    /// Calls `f` for every usable pair with `cell` among its successors, and for pairs that
    /// are not usable whose envelope reaches it (the sweep skips those: they have no
    /// remaining successors).
    pub fn for_each(&self, cell: CellId, mut f: impl FnMut(PairId)) {
        let index = self.store.shape().index_of(cell);
        let class: u32 = (0..self.dims)
            .filter(|&d| !self.repeats[d])
            .map(|d| index[d] * self.class_strides[d])
            .sum();
        let ids = &self.ids
            [self.offsets[class as usize] as usize..self.offsets[class as usize + 1] as usize];
        for &id in ids {
            let (source, action) = (id / self.actions, id % self.actions);
            let e = &self.envelopes[id as usize];
            // Source indices along the repeating dimensions: target minus the relative range.
            let mut ranges = [(0u32, 0u32); MAX_BLOCK_DIMS];
            let mut empty = false;
            for d in 0..self.dims {
                if self.repeats[d] {
                    let lo = (index[d] as i32 - e.hi[d]).max(0);
                    let hi = (index[d] as i32 - e.lo[d]).min(self.counts[d] as i32 - 1);
                    empty |= lo > hi;
                    ranges[d] = (lo.max(0) as u32, hi.max(0) as u32);
                }
            }
            if empty {
                continue;
            }
            let base = self.class_base[source as usize];
            let inverse: [bool; MAX_BLOCK_DIMS] = std::array::from_fn(|d| !self.repeats[d]);
            odometer(self.dims, &inverse, &ranges, |s| {
                let cell_id: u32 = base
                    + (0..self.dims)
                        .filter(|&d| self.repeats[d])
                        .map(|d| s[d] * self.strides[d])
                        .sum::<u32>();
                let p = u64::from(cell_id) * u64::from(self.actions) + u64::from(action);
                if e.exact || self.store.block(p as usize).contains_index(&index) {
                    f(PairId(p));
                }
            });
        }
    }

    /// Bytes the envelopes and the per-class lists take.
    pub fn memory_bytes(&self) -> usize {
        self.envelopes.len() * std::mem::size_of::<Envelope>()
            + (self.ids.len() + self.offsets.len() + self.class_base.len()) * 4
    }
}

/// Calls `f` with every multi-index whose entries along the dimensions not `fixed` run over
/// `ranges` (inclusive); entries along `fixed` dimensions are 0 in the ranges' place.
fn odometer(
    dims: usize,
    fixed: &[bool; MAX_BLOCK_DIMS],
    ranges: &[(u32, u32); MAX_BLOCK_DIMS],
    mut f: impl FnMut(&[u32; MAX_BLOCK_DIMS]),
) {
    let mut index = [0u32; MAX_BLOCK_DIMS];
    for d in 0..dims {
        if !fixed[d] {
            index[d] = ranges[d].0;
        }
    }
    loop {
        f(&index);
        let mut d = 0;
        loop {
            if d == dims {
                return;
            }
            if !fixed[d] && index[d] < ranges[d].1 {
                index[d] += 1;
                break;
            }
            if !fixed[d] {
                index[d] = ranges[d].0;
            }
            d += 1;
        }
    }
}
