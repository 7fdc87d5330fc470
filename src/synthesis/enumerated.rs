//! Completions counted by slices, for an abstraction whose successor blocks repeat along
//! some dimensions (a system invariant along them: the aircraft's altitude, the vehicle's
//! position). No predecessor is stored per transition.
//!
//! Cells that differ only along the repeating dimensions form a *class*. For each (class,
//! action) the most common block among its usable cells, relative to the cell along the
//! repeating dimensions, is its *window*: a box `B` along the other dimensions (absolute)
//! times a range `[lo, hi]` along the repeating ones. The cells of such a block come in
//! *slices* `B x {t}`, one per index `t` along the repeating dimensions, and every source
//! cell `s` of the class whose block is the window covers the slices `t` in `s + [lo, hi]`.
//! So the sweep counts twice:
//! - per slice (class, action, t), the cells of `B x {t}` not settled yet, stored where the
//!   pair of cell (class, t) and the action is: the slices a settled cell decrements are
//!   those of nearby classes at its own `t`, a few cache lines;
//! - per pair, the slices of its window not complete yet, stored class by class and action
//!   by action, so the pairs a completed slice decrements lie side by side.
//!
//! A usable pair whose block is not its class's window (rounding moved an edge by a cell)
//! is *odd*: its transitions are counted one by one through inverted lists of the odd pairs
//! alone. A pair completes when its last successor settles in either scheme, which is all
//! the sweep uses: the values and controllers are those of inverted lists, bit for bit
//! (tested), and the completions after each settled cell are the same pairs.

use super::predecessors::Predecessors;
use crate::abstraction::{Abstraction, ActionId, BlockStore, CellBlock, MAX_BLOCK_DIMS};
use crate::grid::CellId;
use rayon::prelude::*;

/// The counter of an odd pair carries this bit: its low bits count transitions, and the
/// slices leave it alone.
const ODD: u32 = 1 << 31;

/// A (class, action)'s window: `lo` and `hi` per dimension, absolute along the other
/// dimensions, relative to the source cell along the repeating ones.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Window {
    lo: [i32; MAX_BLOCK_DIMS],
    hi: [i32; MAX_BLOCK_DIMS],
}

impl Window {
    const NONE: Window = Window {
        lo: [i32::MAX; MAX_BLOCK_DIMS],
        hi: [i32::MIN; MAX_BLOCK_DIMS],
    };

    fn is_empty(&self) -> bool {
        self.lo[0] > self.hi[0]
    }

    /// The block of a source cell with multi-index `at`, relative along `repeats`.
    fn of_block(
        block: &CellBlock<'_>,
        at: &[u32; MAX_BLOCK_DIMS],
        repeats: &[bool; MAX_BLOCK_DIMS],
        dims: usize,
    ) -> Window {
        let mut w = Window::NONE;
        for d in 0..dims {
            let shift = if repeats[d] { at[d] as i32 } else { 0 };
            w.lo[d] = block.lo(d) as i32 - shift;
            w.hi[d] = block.hi(d) as i32 - shift;
        }
        w
    }

    /// Cells of the window along the dimensions `along` (those set).
    fn extent(&self, along: &[bool; MAX_BLOCK_DIMS], dims: usize) -> u32 {
        (0..dims)
            .filter(|&d| along[d])
            .map(|d| (self.hi[d] - self.lo[d] + 1) as u32)
            .product()
    }
}

/// The grid's layout into classes and positions along the repeating dimensions.
struct Layout {
    dims: usize,
    counts: [u32; MAX_BLOCK_DIMS],
    strides: [u32; MAX_BLOCK_DIMS],
    repeats: [bool; MAX_BLOCK_DIMS],
    /// The other dimensions: `!repeats`.
    others: [bool; MAX_BLOCK_DIMS],
    /// Class index strides along the other dimensions (0 along the repeating ones).
    class_strides: [u32; MAX_BLOCK_DIMS],
    /// Position strides within a class along the repeating dimensions (0 along the others).
    position_strides: [u32; MAX_BLOCK_DIMS],
    /// The first repeating dimension, and the dimensions a row along it holds fixed (the
    /// others and itself).
    first_repeat: usize,
    row_fixed: [bool; MAX_BLOCK_DIMS],
    /// How many dimensions repeat, and the second of them when exactly two do.
    repeating: usize,
    second_repeat: Option<usize>,
    classes: u32,
    /// Cells per class: the product of the counts along the repeating dimensions.
    per_class: u32,
    /// The cell id of each class's cell at position 0.
    class_base: Vec<u32>,
}

impl Layout {
    fn new(store: &BlockStore, along: &[bool]) -> Self {
        let shape = store.shape();
        let dims = shape.dims();
        let mut counts = [1u32; MAX_BLOCK_DIMS];
        let mut strides = [0u32; MAX_BLOCK_DIMS];
        let mut repeats = [false; MAX_BLOCK_DIMS];
        let mut others = [false; MAX_BLOCK_DIMS];
        let mut class_strides = [0u32; MAX_BLOCK_DIMS];
        let mut position_strides = [0u32; MAX_BLOCK_DIMS];
        let (mut classes, mut per_class) = (1u32, 1u32);
        for d in 0..dims {
            counts[d] = shape.counts()[d];
            strides[d] = shape.strides()[d];
            repeats[d] = along.get(d).copied().unwrap_or(false);
            others[d] = !repeats[d];
            if repeats[d] {
                position_strides[d] = per_class;
                per_class *= counts[d];
            } else {
                class_strides[d] = classes;
                classes *= counts[d];
            }
        }
        let class_base = (0..classes)
            .map(|c| {
                (0..dims)
                    .filter(|&d| others[d])
                    .map(|d| (c / class_strides[d]) % counts[d] * strides[d])
                    .sum()
            })
            .collect();
        let first_repeat = (0..dims).find(|&d| repeats[d]).unwrap_or(0);
        let mut row_fixed = others;
        row_fixed[first_repeat] = true;
        let repeating = repeats.iter().filter(|&&r| r).count();
        let second_repeat = (repeating == 2)
            .then(|| (first_repeat + 1..dims).find(|&d| repeats[d]))
            .flatten();
        Self {
            dims,
            counts,
            strides,
            repeats,
            others,
            first_repeat,
            row_fixed,
            repeating,
            second_repeat,
            class_strides,
            position_strides,
            classes,
            per_class,
            class_base,
        }
    }

    /// A cell's multi-index.
    fn index_of(&self, cell: CellId) -> [u32; MAX_BLOCK_DIMS] {
        let mut index = [0u32; MAX_BLOCK_DIMS];
        for (d, i) in index.iter_mut().enumerate().take(self.dims) {
            *i = cell.0 / self.strides[d] % self.counts[d];
        }
        index
    }

    /// The class of a cell's multi-index.
    fn class_of(&self, index: &[u32; MAX_BLOCK_DIMS]) -> u32 {
        index
            .iter()
            .zip(&self.class_strides)
            .map(|(i, s)| i * s)
            .sum()
    }

    /// The cell offset from its class base of a position within the class.
    fn offset_of(&self, position: u32) -> u32 {
        (0..self.dims)
            .filter(|&d| self.repeats[d])
            .map(|d| position / self.position_strides[d] % self.counts[d] * self.strides[d])
            .sum()
    }

    /// The cell offset from its class base of a multi-index along the repeating dimensions.
    fn offset_of_index(&self, index: &[u32; MAX_BLOCK_DIMS]) -> u32 {
        (0..self.dims)
            .filter(|&d| self.repeats[d])
            .map(|d| index[d] * self.strides[d])
            .sum()
    }
}

pub struct Enumerated {
    layout: Layout,
    actions: u32,
    /// Per (class, action), its window (empty when no cell of the class uses the action).
    windows: Vec<Window>,
    /// Per target class, the (class, action) windows that cover it along the other
    /// dimensions, in (class, action) order.
    offsets: Vec<u32>,
    covers: Vec<Cover>,
    /// Per slice, its cells not settled yet, at the pair id of (class base + t, action).
    slice_left: Vec<u32>,
    /// Per pair: the window's slices not complete yet, or for an odd pair [`ODD`] plus its
    /// successors not settled yet; 0 for a pair that is not usable.
    left: Vec<u32>,
    /// The inverted lists of the odd pairs, when there are any.
    odd: Option<Predecessors>,
    odd_pairs: u64,
}

/// A (class, action) window in a target class's list, with what the sweep needs of it at
/// hand (a division per entry would cost more than its counting).
#[derive(Clone, Copy, Debug)]
struct Cover {
    /// The cell id of the class's cell at position 0.
    base: u32,
    action: u32,
    /// The index of its window.
    window: u32,
}

/// Positions of a class whose blocks choose its windows: any choice is correct (the other
/// blocks are odd), and the most common block among a few hundred spread over the class is
/// the most common of all unless the variants are nearly even.
const WINDOW_SAMPLES: u32 = 256;

impl Enumerated {
    /// The counters for `abs`'s usable pairs, `count(cell, action)` being a pair's
    /// successor count (0 for a pair that is not usable), or `None` when its blocks are not
    /// known to repeat.
    pub fn new(abs: &Abstraction, count: impl Fn(CellId, ActionId) -> u32 + Sync) -> Option<Self> {
        let (store, along) = abs.repeating_blocks()?;
        let layout = Layout::new(store, along);
        let actions = abs.num_actions() as u32;
        let own_window = |cell: u32, index: &[u32; MAX_BLOCK_DIMS], a: u32| {
            let p = u64::from(cell) * u64::from(actions) + u64::from(a);
            Window::of_block(
                &store.block(p as usize),
                index,
                &layout.repeats,
                layout.dims,
            )
        };
        // Per class and action, the most common block among the sampled positions where
        // the pair is usable (the first of equal counts, in position order: the choice does
        // not depend on the threads). An action no sampled cell may use gets no window, so
        // a solve restricted to some actions (a timestep search) does no slice work for the
        // others.
        let step = layout.per_class.div_ceil(WINDOW_SAMPLES).max(1);
        let windows: Vec<Window> = (0..layout.classes)
            .into_par_iter()
            .flat_map_iter(|class| {
                let mut seen: Vec<Vec<(Window, u32)>> = vec![Vec::new(); actions as usize];
                for position in (0..layout.per_class).step_by(step as usize) {
                    let cell = layout.class_base[class as usize] + layout.offset_of(position);
                    let index = layout.index_of(CellId(cell));
                    for a in 0..actions {
                        let p = u64::from(cell) * u64::from(actions) + u64::from(a);
                        let block = store.block(p as usize);
                        if block.is_empty() || count(CellId(cell), ActionId(a)) == 0 {
                            continue; // unavailable or not usable
                        }
                        let w = Window::of_block(&block, &index, &layout.repeats, layout.dims);
                        let variants = &mut seen[a as usize];
                        match variants.iter_mut().find(|(v, _)| *v == w) {
                            Some((_, n)) => *n += 1,
                            None => variants.push((w, 1)),
                        }
                    }
                }
                seen.into_iter().map(|variants| {
                    let mut best = (Window::NONE, 0);
                    for (w, n) in variants {
                        if n > best.1 {
                            best = (w, n);
                        }
                    }
                    best.0
                })
            })
            .collect();
        // Every slice of a window starts with the cells of `B`.
        let slice_cells: Vec<u32> = windows
            .iter()
            .map(|w| {
                if w.is_empty() {
                    0
                } else {
                    w.extent(&layout.others, layout.dims)
                }
            })
            .collect();
        // One pass over the cells fills both counters of each pair: its slices' cells not
        // settled yet, and (usable pairs) its slice count where its block is the window.
        // The other usable pairs are odd, counted by their successors.
        let a = actions as usize;
        let mut left = vec![0u32; abs.num_pairs() as usize];
        let mut slice_left = vec![0u32; abs.num_pairs() as usize];
        let odd_ids: Vec<Vec<u64>> = left
            .par_chunks_mut(a)
            .zip(slice_left.par_chunks_mut(a))
            .enumerate()
            .map(|(cell, (counters, slices))| {
                let cell = cell as u32;
                let index = layout.index_of(CellId(cell));
                let class = layout.class_of(&index);
                let class_windows = class as usize * a..(class as usize + 1) * a;
                slices.copy_from_slice(&slice_cells[class_windows.clone()]);
                let mut odd = Vec::new();
                for ((action, counter), window) in (0..actions)
                    .zip(counters.iter_mut())
                    .zip(&windows[class_windows])
                {
                    let successors = count(CellId(cell), ActionId(action));
                    if successors == 0 {
                        continue;
                    }
                    if own_window(cell, &index, action) == *window {
                        *counter = window.extent(&layout.repeats, layout.dims);
                    } else {
                        odd.push(u64::from(cell) * u64::from(actions) + u64::from(action));
                        *counter = ODD | successors;
                    }
                }
                odd
            })
            .collect();
        let mut odd_ids: Vec<u64> = odd_ids.into_iter().flatten().collect();
        // Cells are in order and each cell's pairs too, so this leaves the list as it is.
        odd_ids.sort_unstable();
        let odd_pairs = odd_ids.len() as u64;
        let odd = (odd_pairs > 0).then(|| Predecessors::of_pairs(abs, &odd_ids));
        drop(odd_ids);
        // Per target class, the ids whose window covers it: count, then fill, in id order.
        let cover = |w: &Window, f: &mut dyn FnMut(u32)| {
            if w.is_empty() {
                return;
            }
            let ranges: [(u32, u32); MAX_BLOCK_DIMS] = std::array::from_fn(|d| {
                if layout.others[d] && d < layout.dims {
                    (w.lo[d] as u32, w.hi[d] as u32)
                } else {
                    (0, 0)
                }
            });
            odometer(layout.dims, &layout.repeats, &ranges, |index| {
                f(layout.class_of(index))
            });
        };
        let mut offsets = vec![0u32; layout.classes as usize + 1];
        for w in &windows {
            cover(w, &mut |tc| offsets[tc as usize + 1] += 1);
        }
        for c in 0..layout.classes as usize {
            offsets[c + 1] += offsets[c];
        }
        let none = Cover {
            base: 0,
            action: 0,
            window: 0,
        };
        let mut covers = vec![none; offsets[layout.classes as usize] as usize];
        let mut at = offsets.clone();
        for (id, w) in windows.iter().enumerate() {
            let id = id as u32;
            let entry = Cover {
                base: layout.class_base[(id / actions) as usize],
                action: id % actions,
                window: id,
            };
            cover(w, &mut |tc| {
                covers[at[tc as usize] as usize] = entry;
                at[tc as usize] += 1;
            });
        }
        Some(Self {
            layout,
            actions,
            windows,
            offsets,
            covers,
            slice_left,
            left,
            odd,
            odd_pairs,
        })
    }

    /// Counts `cell` as settled and calls `f(cell, action)` for every usable pair whose
    /// last unsettled successor it was.
    pub fn settle(&mut self, cell: CellId, mut f: impl FnMut(CellId, ActionId)) {
        let layout = &self.layout;
        let actions = u64::from(self.actions);
        let index = layout.index_of(cell);
        let class = layout.class_of(&index);
        let offset = cell.0 - layout.class_base[class as usize];
        let covers = &self.covers
            [self.offsets[class as usize] as usize..self.offsets[class as usize + 1] as usize];
        for cover in covers {
            let (base, action) = (cover.base, u64::from(cover.action));
            let slice = (u64::from(base + offset) * actions + action) as usize;
            self.slice_left[slice] -= 1;
            if self.slice_left[slice] > 0 {
                continue;
            }
            // The slice at this cell's position is complete: the sources whose window
            // covers it are the position minus the window's range, in rows along the first
            // repeating dimension (written out for one or two repeating dimensions).
            let w = &self.windows[cover.window as usize];
            let range = |d: usize| {
                let lo = (index[d] as i32 - w.hi[d]).max(0);
                let hi = (index[d] as i32 - w.lo[d]).min(layout.counts[d] as i32 - 1);
                (lo, hi)
            };
            let d0 = layout.first_repeat;
            let (lo0, hi0) = range(d0);
            if lo0 > hi0 {
                continue;
            }
            let (lo0, len0) = (lo0 as u32, (hi0 - lo0 + 1) as u32);
            let stride0 = layout.strides[d0];
            let row = Row {
                len: len0,
                stride: stride0,
                actions,
                action: cover.action,
            };
            let left = &mut self.left;
            match layout.second_repeat {
                None if layout.repeating == 1 => {
                    row.count(left, base + lo0 * stride0, &mut f);
                }
                Some(d1) => {
                    let (lo1, hi1) = range(d1);
                    for j in lo1..=hi1 {
                        let start = base + j as u32 * layout.strides[d1] + lo0 * stride0;
                        row.count(left, start, &mut f);
                    }
                }
                None => {
                    // An empty range along any repeating dimension shows as (1, 0).
                    let ranges: [(u32, u32); MAX_BLOCK_DIMS] =
                        std::array::from_fn(|d| match layout.repeats[d].then(|| range(d)) {
                            Some((lo, hi)) if lo > hi => (1, 0),
                            Some((lo, hi)) => (lo as u32, hi as u32),
                            None => (0, 0),
                        });
                    if ranges.iter().any(|r| r.0 > r.1) {
                        continue;
                    }
                    odometer(layout.dims, &layout.row_fixed, &ranges, |s| {
                        row.count(
                            left,
                            base + layout.offset_of_index(s) + lo0 * stride0,
                            &mut f,
                        );
                    });
                }
            }
        }
        if let Some(odd) = &self.odd {
            odd.for_each(cell, |p| {
                let count = &mut self.left[p.0 as usize];
                *count -= 1;
                if *count == ODD {
                    let (from, action) = p.split(actions);
                    f(from, action);
                }
            });
        }
    }

    /// Usable pairs whose block is not their class's window, counted by their transitions.
    pub fn odd_pairs(&self) -> u64 {
        self.odd_pairs
    }

    /// Bytes the windows, per-class lists and counters take.
    pub fn memory_bytes(&self) -> usize {
        self.windows.len() * std::mem::size_of::<Window>()
            + self.covers.len() * std::mem::size_of::<Cover>()
            + (self.offsets.len()
                + self.layout.class_base.len()
                + self.slice_left.len()
                + self.left.len())
                * 4
    }
}

/// A row of source cells whose counters a completed slice decrements: `len` cells `stride`
/// ids apart, the pairs of one action.
struct Row {
    len: u32,
    stride: u32,
    actions: u64,
    action: u32,
}

impl Row {
    /// Counts one more complete slice for each usable pair of the row counted by slices
    /// (not the odd ones), and calls `f` for those it completes.
    #[inline]
    fn count(&self, left: &mut [u32], mut source: u32, f: &mut impl FnMut(CellId, ActionId)) {
        for _ in 0..self.len {
            let count =
                &mut left[(u64::from(source) * self.actions + u64::from(self.action)) as usize];
            if *count != 0 && *count & ODD == 0 {
                *count -= 1;
                if *count == 0 {
                    f(CellId(source), ActionId(self.action));
                }
            }
            source += self.stride;
        }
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
