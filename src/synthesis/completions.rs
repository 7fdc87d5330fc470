//! What the min-max Dijkstra sweep asks when a cell settles: which usable pairs it was the
//! last unsettled successor of. Two ways to count, with the same answers.

use super::enumerated::Enumerated;
use super::predecessors::Predecessors;
use crate::abstraction::{Abstraction, ActionId};
use crate::grid::CellId;
use rayon::prelude::*;

pub enum Completions {
    /// Inverted lists and a counter per pair of its successors not settled yet.
    Lists {
        preds: Predecessors,
        remaining: Vec<u32>,
        actions: u64,
    },
    /// Slices of successor blocks that repeat along invariant dimensions.
    Enumerated(Box<Enumerated>),
}

impl Completions {
    /// The counters for the usable pairs, `count(cell, action)` being a pair's successor
    /// count (0 for a pair that is not usable): slices where the blocks repeat, lists
    /// elsewhere.
    pub fn new(abs: &Abstraction, count: impl Fn(CellId, ActionId) -> u32 + Sync) -> Self {
        match Enumerated::new(abs, &count) {
            Some(e) => Completions::Enumerated(Box::new(e)),
            None => Self::lists(abs, count),
        }
    }

    /// The counters by inverted lists, whatever the blocks.
    pub fn lists(abs: &Abstraction, count: impl Fn(CellId, ActionId) -> u32 + Sync) -> Self {
        let actions = abs.num_actions();
        let mut remaining = vec![0u32; abs.num_pairs() as usize];
        remaining
            .par_chunks_mut(actions)
            .enumerate()
            .for_each(|(c, counts)| {
                for (a, n) in counts.iter_mut().enumerate() {
                    *n = count(CellId(c as u32), ActionId(a as u32));
                }
            });
        Completions::Lists {
            preds: Predecessors::new(abs, |p| remaining[p as usize] > 0),
            remaining,
            actions: actions as u64,
        }
    }

    /// Counts `cell` as settled and calls `f(cell, action)` for every usable pair whose
    /// last unsettled successor it was.
    pub fn settle(&mut self, cell: CellId, mut f: impl FnMut(CellId, ActionId)) {
        match self {
            Completions::Lists {
                preds,
                remaining,
                actions,
            } => preds.for_each(cell, |pair| {
                let count = &mut remaining[pair.0 as usize];
                *count -= 1;
                if *count == 0 {
                    let (from, action) = pair.split(*actions);
                    f(from, action);
                }
            }),
            Completions::Enumerated(e) => e.settle(cell, f),
        }
    }
}
